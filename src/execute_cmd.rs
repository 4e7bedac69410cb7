//! `ivntr execute`: plans executed on an [`Executor`] — the simulator, or a fake robot whose
//! moves drift — open loop (the whole refined plan sent at once) or closed loop (observe after
//! every action, replan on divergence). The Spot bridge is not built yet; `--robot` takes the
//! simulator and the fake robot.

use crate::fail::Failure;
use crate::load;
use ivntr_compiler::tasks_json;
use ivntr_planner::execute::execution_rng;
use ivntr_planner::executor::{Drift, DriftingExecutor, Executor, Run, SimExecutor, open_loop};

/// The options of `ivntr execute`.
#[derive(clap::Args, Debug)]
pub struct ExecuteCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// A tasks file (from `ivntr tasks`).
    #[arg(long)]
    pub tasks: std::path::PathBuf,
    /// Only this task (0-based).
    #[arg(long)]
    pub task: Option<usize>,
    /// What executes: the simulator, or a fake robot (the simulator with `--drift`).
    #[arg(long, value_enum, default_value_t = RobotArg::Sim)]
    pub robot: RobotArg,
    /// The fake robot's drift per move, `METRES,DEGREES`: each move lands shifted by METRES
    /// in a random planar direction and turned by up to DEGREES.
    #[arg(long, default_value = "0.02,1", value_name = "METRES,DEGREES")]
    pub drift: String,
    /// Send the whole refined plan at once, as the reference does, instead of observing
    /// after every action and replanning when the observed state diverges.
    #[arg(long)]
    pub open_loop: bool,
    /// Closed loop: how many times a task may be replanned.
    #[arg(long, default_value_t = 10)]
    pub replans: usize,
    /// Seed of planning, execution noise and drift.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub args: crate::planning::PlanArgs,
}

/// `--robot`
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotArg {
    /// The simulator, with its own execution noise.
    Sim,
    /// The simulator, each move drifting by `--drift`: a robot with imperfect odometry and
    /// exact observations.
    Fake,
}

fn drift(text: &str) -> Result<Drift, Failure> {
    let bad = || {
        Failure::user(format!(
            "--drift `{text}`: expected METRES,DEGREES, two non-negative numbers (e.g. 0.02,1)"
        ))
    };
    let (m, d) = text.split_once(',').ok_or_else(bad)?;
    let parse = |s: &str| {
        s.trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= 0.0)
    };
    Ok(Drift {
        metres: parse(m).ok_or_else(bad)?,
        degrees: parse(d).ok_or_else(bad)?,
    })
}

/// `ivntr execute`
pub fn execute_cmd(cmd: &ExecuteCmd) -> Result<(), Failure> {
    let src = load::source(&cmd.spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let drift = drift(&cmd.drift)?;
    let text = load::read_text(&cmd.tasks)?;
    let tasks = tasks_json::parse(&domain, &text)
        .map_err(|e| Failure::user(format!("`{}`: {e}", cmd.tasks.display())))?;
    let chosen: Vec<usize> = match cmd.task {
        Some(i) if i < tasks.len() => vec![i],
        Some(i) => {
            return Err(Failure::user(format!(
                "--task {i}: the file has {} tasks",
                tasks.len()
            )));
        }
        None => (0..tasks.len()).collect(),
    };
    let mut approach = cmd.args.approach(&src, &domain)?;
    let settings = cmd.args.settings(&domain, cmd.seed)?;
    let mut runs: Vec<(usize, Run)> = Vec::new();
    for &i in &chosen {
        let task = &tasks[i];
        let sim = SimExecutor::new(
            &domain,
            task.init.clone(),
            execution_rng(cmd.seed, i as u64),
        );
        let mut drift_rng = execution_rng(cmd.seed, i as u64);
        // Its own stream: the plan's execution noise is the same with and without drift.
        drift_rng.set_stream(ivntr_planner::execute::EXECUTION_STREAM - 1);
        let mut executor: Box<dyn Executor + '_> = match cmd.robot {
            RobotArg::Sim => Box::new(sim),
            RobotArg::Fake => Box::new(DriftingExecutor::new(&domain, sim, drift, drift_rng)),
        };
        let run = if cmd.open_loop {
            let (planned, _) = approach
                .solve(task, &settings, i as u64)
                .map_err(|e| crate::planning::plan_failure(&src, e))?;
            if planned.outcome == ivntr_planner::Outcome::Solved {
                open_loop(&domain, executor.as_mut(), &task.goal, &planned.actions)
                    .map_err(|e| Failure::user(format!("task {i}: {e}")))?
            } else {
                Run {
                    reached: false,
                    steps: 0,
                    replans: 0,
                    stopped: Some(format!("no plan: {:?}", planned.outcome)),
                    diverged: Vec::new(),
                }
            }
        } else {
            approach
                .closed_loop(executor.as_mut(), task, &settings, cmd.replans)
                .ok_or_else(|| {
                    Failure::user(format!(
                        "--approach {} does not plan bilevel; execute it with --open-loop",
                        approach.name()
                    ))
                })?
                .map_err(|e| crate::planning::plan_failure(&src, e))?
        };
        if !cmd.json {
            println!(
                "task {i}: {} after {} steps, {} replans{}{}",
                if run.reached {
                    "goal reached"
                } else {
                    "goal not reached"
                },
                run.steps,
                run.replans,
                run.stopped
                    .as_deref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default(),
                if run.diverged.is_empty() {
                    String::new()
                } else {
                    format!("; last divergence: {}", run.diverged.join(" "))
                }
            );
        }
        runs.push((i, run));
    }
    let reached = runs.iter().filter(|(_, r)| r.reached).count();
    let mode = if cmd.open_loop {
        "open loop"
    } else {
        "closed loop"
    };
    let robot = match cmd.robot {
        RobotArg::Sim => "simulator".to_string(),
        RobotArg::Fake => format!(
            "fake robot, drift {} m and {}° per move",
            drift.metres, drift.degrees
        ),
    };
    if cmd.json {
        let tasks: Vec<serde_json::Value> = runs
            .iter()
            .map(|(i, r)| {
                serde_json::json!({
                    "task": i, "reached": r.reached, "steps": r.steps,
                    "replans": r.replans, "stopped": r.stopped, "diverged": r.diverged,
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({
                "domain": domain.name, "approach": approach.name(), "mode": mode,
                "robot": robot, "solved": reached, "tasks": tasks,
            })
        );
    } else {
        println!(
            "{} {} on the {robot}, {mode}: {reached}/{} goals reached",
            domain.name,
            approach.name(),
            runs.len()
        );
    }
    Ok(())
}
