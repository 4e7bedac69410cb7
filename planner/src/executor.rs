//! Executing plans on something that acts: the [`Executor`] interface (observe the current
//! state, execute one refined action, report what happened), the simulator as one
//! ([`SimExecutor`]), a simulated robot whose moves land off target ([`DriftingExecutor`]),
//! and closed-loop execution ([`closed_loop`]): after every action, observe, evaluate the
//! abstraction on what was observed, compare with the atoms the plan expected there, and on a
//! mismatch replan from the observed state, within a budget.
//!
//! Open-loop execution — the whole refined plan sent at once, as the reference's "trivial"
//! execution monitor does — is [`open_loop`]. The paper's main real-robot failure is
//! localisation drift, the robot acting on a state it no longer is in; on a drifting robot the
//! two can be measured side by side (`ivntr execute --robot fake --drift M,DEG [--open-loop]`).

use crate::abstraction::{Abstraction, LiftedOperator};
use crate::refine::Action;
use crate::sampler::Sampler;
use crate::sesame::{Outcome, PlanError, Settings, plan};
use ivntr_compiler::abstraction::goal_holds;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::{SimError, step};
use ivntr_compiler::state::{State, Task};
use ivntr_compiler::types::FeatureKind;
use ivntr_compiler::value::ObjId;
use rand::RngExt;

/// What executing one action did.
#[derive(Clone, Debug, PartialEq)]
pub struct Executed {
    /// Whether the controller ran (its guard held); a refused action changes nothing.
    pub applied: bool,
}

/// Why executing stopped: the simulator failed, or the robot side faulted (e-stop, lost
/// lease or connection, the operator declining). A fault is never retried: execution stops,
/// and the robot side has already been brought to a safe stop. The one exception is a command
/// the safety limits refused before anything was sent (`robot::wire::REFUSED`): the robot has
/// not moved, and the closed loop may plan again.
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    /// A step failed to simulate.
    #[error("{0}")]
    Sim(#[from] SimError),
    /// The robot side faulted.
    #[error("{0}")]
    Robot(#[from] crate::robot::RobotFault),
}

impl From<ExecError> for PlanError {
    fn from(e: ExecError) -> Self {
        match e {
            ExecError::Sim(s) => PlanError::Sim(s),
            ExecError::Robot(r) => PlanError::Robot(r),
        }
    }
}

/// Something that acts in the world of a domain: the simulator, a simulated robot, a robot.
pub trait Executor {
    /// The state as observed now.
    fn observe(&mut self) -> Result<State, ExecError>;
    /// Executes one refined action.
    fn execute(&mut self, action: &Action) -> Result<Executed, ExecError>;
}

/// The simulator: each action is one controller step with the execution noise of `rng`.
pub struct SimExecutor<'d> {
    machine: Machine<'d>,
    state: State,
    rng: Rng,
}

impl<'d> SimExecutor<'d> {
    /// A simulator at `state`, drawing its noise from `rng`.
    pub fn new(domain: &'d Domain, state: State, rng: Rng) -> Self {
        SimExecutor {
            machine: Machine::new(domain),
            state,
            rng,
        }
    }
}

impl Executor for SimExecutor<'_> {
    fn observe(&mut self) -> Result<State, ExecError> {
        Ok(self.state.clone())
    }
    fn execute(&mut self, a: &Action) -> Result<Executed, ExecError> {
        let s = step(
            &mut self.machine,
            &self.state,
            a.controller,
            &a.objects,
            &a.params,
            &mut self.rng,
        )?;
        self.machine.refuel();
        self.state = s.state;
        Ok(Executed { applied: s.applied })
    }
}

/// How far a move lands off target: a step that moves poses turns everything it moved by up to
/// `degrees` about the vertical and shifts it by `metres` in a random planar direction, as one
/// rigid motion about the first pose of the first moved argument (the robot, as a spec lists
/// it), so a body, the hand it carries and a stair in that hand stay together. A relative move
/// starts from where the last one landed, so the errors accumulate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    /// The shift per move, metres.
    pub metres: f64,
    /// The largest turn per move, degrees (uniform in ±degrees).
    pub degrees: f64,
}

/// The simulator with [`Drift`] on every move: a fake robot whose odometry is imperfect and
/// whose observations are exact (it re-localises), the case closed-loop execution answers.
pub struct DriftingExecutor<'d> {
    sim: SimExecutor<'d>,
    domain: &'d Domain,
    drift: Drift,
    rng: Rng,
}

impl<'d> DriftingExecutor<'d> {
    /// The simulator `sim` with `drift`, drawn from `rng` (its own stream, so that the plan's
    /// execution noise is the simulator's whether or not there is drift).
    pub fn new(domain: &'d Domain, sim: SimExecutor<'d>, drift: Drift, rng: Rng) -> Self {
        DriftingExecutor {
            sim,
            domain,
            drift,
            rng,
        }
    }
}

/// The pose features (offset, kind) of object `o` in `state`.
fn poses(domain: &Domain, state: &State, o: usize) -> Vec<(usize, FeatureKind)> {
    let base = state.objects.offsets[o];
    domain.types[state.objects.types[o]]
        .features
        .iter()
        .filter(|f| matches!(f.kind, FeatureKind::Pose2 | FeatureKind::Pose3))
        .map(|f| (base + f.offset, f.kind))
        .collect()
}

impl Executor for DriftingExecutor<'_> {
    fn observe(&mut self) -> Result<State, ExecError> {
        self.sim.observe()
    }
    fn execute(&mut self, a: &Action) -> Result<Executed, ExecError> {
        use std::f64::consts::PI;
        let before = self.sim.state.clone();
        let done = self.sim.execute(a)?;
        let state = &mut self.sim.state;
        let moved: Vec<Vec<(usize, FeatureKind)>> = (0..state.objects.names.len())
            .map(|o| poses(self.domain, state, o))
            .filter(|features| {
                features.iter().any(|&(at, kind)| {
                    state.data[at..at + kind.width()] != before.data[at..at + kind.width()]
                })
            })
            .collect();
        let Some(first) = a
            .objects
            .iter()
            .map(|&o| poses(self.domain, state, o as usize))
            .find(|f| moved.contains(f))
            .or_else(|| moved.first().cloned())
        else {
            return Ok(done);
        };
        let heading = self.rng.random_range(-PI..PI);
        let turn = self.drift.degrees.to_radians() * self.rng.random_range(-1.0..=1.0);
        let (dx, dy) = (
            self.drift.metres * heading.cos(),
            self.drift.metres * heading.sin(),
        );
        let (c, s) = (turn.cos(), turn.sin());
        let (c0, _) = first[0];
        let (cx, cy) = (state.data[c0], state.data[c0 + 1]);
        for features in &moved {
            for &(at, kind) in features {
                let (px, py) = (state.data[at] - cx, state.data[at + 1] - cy);
                state.data[at] = cx + c * px - s * py + dx;
                state.data[at + 1] = cy + s * px + c * py + dy;
                match kind {
                    FeatureKind::Pose2 => {
                        let t = state.data[at + 2] + turn;
                        state.data[at + 2] = (t + PI).rem_euclid(2.0 * PI) - PI;
                    }
                    _ => {
                        // The turn about z, (cos t/2, 0, 0, sin t/2), times the orientation.
                        let (hw, hz) = ((turn / 2.0).cos(), (turn / 2.0).sin());
                        let q = &mut state.data[at + 3..at + 7];
                        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
                        q.copy_from_slice(&[
                            hw * w - hz * z,
                            hw * x - hz * y,
                            hw * y + hz * x,
                            hw * z + hz * w,
                        ]);
                    }
                }
            }
        }
        Ok(done)
    }
}

/// How an execution ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Whether the goal holds in the last observed state.
    pub reached: bool,
    /// Actions executed.
    pub steps: usize,
    /// Plans made after the first (closed loop only).
    pub replans: usize,
    /// Why it stopped early, if it did: no plan from an observed state, or the replanning
    /// budget spent.
    pub stopped: Option<String>,
    /// At the last divergence (closed loop), the atoms that held against the plan's state
    /// (`+P(a, b)`) and those that did not (`-P(a, b)`).
    pub diverged: Vec<String>,
}

/// Executes `actions` as they are (open loop) and checks the goal in the observed end state.
pub fn open_loop(
    domain: &Domain,
    executor: &mut dyn Executor,
    goal: &[ivntr_compiler::state::GroundAtom],
    actions: &[Action],
) -> Result<Run, ExecError> {
    for a in actions {
        executor.execute(a)?;
    }
    let mut machine = Machine::new(domain);
    let reached =
        goal_holds(&mut machine, &executor.observe()?, goal).map_err(SimError::Runtime)?;
    Ok(Run {
        reached,
        steps: actions.len(),
        replans: 0,
        stopped: None,
        diverged: Vec::new(),
    })
}

/// Every ground atom of `abstraction` in `state`, in a fixed order: what the plan expected is
/// compared with what is observed atom by atom.
fn atoms(
    abstraction: &mut dyn Abstraction,
    state: &State,
) -> Result<Vec<(usize, Vec<ObjId>)>, SimError> {
    let mut out = Vec::new();
    for p in 0..abstraction.len() {
        let types = abstraction.arg_types(p).to_vec();
        for args in ivntr_compiler::abstraction::tuples(&types, state) {
            if abstraction
                .holds(p, &args, state)
                .map_err(SimError::Runtime)?
            {
                out.push((p, args));
            }
        }
    }
    Ok(out)
}

/// Plans `task` from the executor's observed state and executes the plan action by action;
/// after each, the observed state's atoms must be the ones the plan's state there has, or a new
/// plan is made from the observed state, at most `replans` times. When no plan can be made from
/// an observed state (the abstraction calls it a dead end), or the replans are spent, the rest
/// of the last plan is executed as it stands, as open loop would: the abstraction's verdict on
/// a state no demonstration reached is not trusted over a plan that may still work. The goal
/// is checked in the last observed state.
#[allow(clippy::too_many_arguments)]
pub fn closed_loop(
    domain: &Domain,
    abstraction: &mut dyn Abstraction,
    operators: &[LiftedOperator],
    sampler: &mut dyn Sampler,
    executor: &mut dyn Executor,
    task: &Task,
    settings: &Settings,
    replans: usize,
) -> Result<Run, PlanError> {
    let mut run = Run {
        reached: false,
        steps: 0,
        replans: 0,
        stopped: None,
        diverged: Vec::new(),
    };
    let mut machine = Machine::new(domain);
    // The actions of the last plan not executed yet.
    let mut rest: Vec<Action> = Vec::new();
    // Actions the robot refused to execute so far.
    let mut refused = 0usize;
    loop {
        let now = Task {
            init: executor.observe()?,
            goal: task.goal.clone(),
        };
        machine.refuel();
        if goal_holds(&mut machine, &now.init, &task.goal).map_err(PlanError::from)? {
            run.reached = true;
            return Ok(run);
        }
        // After a refusal the plan is drawn again with another seed, so that a sampler offers
        // other continuous parameters from the same state.
        let mut drawn = settings.clone();
        drawn.seed = settings.seed.wrapping_add(refused as u64);
        let result = plan(domain, abstraction, operators, sampler, &now, &drawn)?;
        if result.outcome != Outcome::Solved {
            run.stopped = Some(format!(
                "no plan from an observed state ({:?}); the rest of the plan was executed as it stood",
                result.outcome
            ));
            return finish(domain, executor, &task.goal, &rest, run);
        }
        rest.clear();
        // Also at the last action: the goal may not hold in what was observed.
        let mut diverged = false;
        for (i, a) in result.actions.iter().enumerate() {
            match executor.execute(a) {
                Ok(_) => {}
                // Refused before anything was sent (a target outside the robot's safety
                // limits): the robot is where it was, so another plan may be tried.
                Err(ExecError::Robot(f)) if f.code == crate::robot::wire::REFUSED => {
                    if run.replans == replans {
                        return Err(PlanError::Robot(f));
                    }
                    run.diverged = vec![format!("refused: {}", f.message)];
                    refused += 1;
                    diverged = true;
                    break;
                }
                Err(e) => return Err(e.into()),
            }
            run.steps += 1;
            let seen = executor.observe()?;
            let expected = atoms(abstraction, &result.states[i + 1]).map_err(PlanError::from)?;
            let observed = atoms(abstraction, &seen).map_err(PlanError::from)?;
            if observed != expected {
                let show = |sign: char, (p, args): &(usize, Vec<ObjId>)| {
                    let names: Vec<&str> = args
                        .iter()
                        .map(|&o| seen.objects.names[o as usize].as_str())
                        .collect();
                    format!("{sign}{}({})", abstraction.name(*p), names.join(", "))
                };
                run.diverged = observed
                    .iter()
                    .filter(|a| !expected.contains(a))
                    .map(|a| show('+', a))
                    .chain(
                        expected
                            .iter()
                            .filter(|a| !observed.contains(a))
                            .map(|a| show('-', a)),
                    )
                    .collect();
                rest = result.actions[i + 1..].to_vec();
                diverged = true;
                break;
            }
        }
        if !diverged {
            machine.refuel();
            run.reached = goal_holds(&mut machine, &executor.observe()?, &task.goal)
                .map_err(PlanError::from)?;
            return Ok(run);
        }
        if run.replans == replans {
            run.stopped = Some(format!(
                "diverged after {replans} replans; the rest of the plan was executed as it stood"
            ));
            return finish(domain, executor, &task.goal, &rest, run);
        }
        run.replans += 1;
    }
}

/// Executes `rest` as it stands and checks the goal: the end of a closed loop that cannot plan.
fn finish(
    domain: &Domain,
    executor: &mut dyn Executor,
    goal: &[ivntr_compiler::state::GroundAtom],
    rest: &[Action],
    mut run: Run,
) -> Result<Run, PlanError> {
    let tail = open_loop(domain, executor, goal, rest).map_err(PlanError::from)?;
    run.steps += tail.steps;
    run.reached = tail.reached;
    Ok(run)
}
