//! [`RobotExecutor`]: a refined action becomes the skills its controller maps to in the robot
//! file, with targets read from the state the simulator predicts for the action; each command
//! passes the safety limits (and, if asked, the operator) before it is sent; after the action
//! the robot's report (body, hand, gripper, what it holds, where it put things) overwrites the
//! predicted state's features, and that is the observed state the closed loop compares.
//!
//! Without `live` (the default) nothing that moves is sent: the bridge is connected and
//! observed once, every command is checked and logged as a dry run, and the predicted state
//! is taken as what happened (the reference trusts "done" in dry runs too).

use super::bridge::Bridge;
use super::safety::{self, relative};
use super::wire::{Observation, RobotFault, pose_json};
use crate::executor::{ExecError, Executed, Executor};
use crate::refine::Action;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::robot::{Robot, Skill};
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::State;
use ivntr_compiler::types::FeatureKind;
use serde_json::{Map, Value, json};
use std::time::Duration;

/// When the operator is asked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfirmMode {
    /// Before every action that moves the robot, and at the goal.
    Each,
    /// Only at the end: does the goal hold? (The reference asks this on the real robot.)
    Goal,
    /// Never.
    Never,
}

/// Asks the operator a yes/no question; `false` stops (before an action) or marks the goal
/// not reached (at the end).
pub type Confirm = Box<dyn FnMut(&str) -> bool>;

/// How a robot is driven.
pub struct RobotOptions {
    /// Send motion commands; without it, a dry run.
    pub live: bool,
    /// When to ask the operator.
    pub confirm: ConfirmMode,
    /// The question asker (stdin on a terminal, a script in tests).
    pub ask: Confirm,
}

/// Extra seconds a command's answer may take beyond its own duration: the bridge's round trip
/// and its feedback polling.
const ANSWER_SLACK: f64 = 5.0;
/// Time for `hello`: connecting, authenticating, time sync, lease, power on and standing.
const HELLO_DEADLINE: Duration = Duration::from_secs(90);
/// Time for an observation.
const OBSERVE_DEADLINE: Duration = Duration::from_secs(10);

/// A robot behind a bridge.
pub struct RobotExecutor<'d> {
    domain: &'d Domain,
    robot: &'d Robot,
    bridge: Bridge,
    machine: Machine<'d>,
    rng: Rng,
    state: State,
    /// The robot's object.
    me: usize,
    options: RobotOptions,
    /// Set by a fault: nothing more is sent.
    faulted: bool,
    /// Commands sent (not counting dry ones).
    pub sent: usize,
    /// Every walk: where the body was sent and where it was observed after the action.
    pub tracks: Vec<Track>,
}

/// One walk of the body: the commanded pose and the pose observed after the action (the same
/// in a dry run), map frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// The action, `Controller(a, b)`.
    pub action: String,
    /// Where `navigate` sent the body.
    pub commanded: [f64; 7],
    /// Where the robot reported its body afterwards.
    pub observed: [f64; 7],
}

impl<'d> RobotExecutor<'d> {
    /// Connects: says hello with `config` (for a `fake` robot, [`fake_world`] of `init` goes in
    /// it), observes once and merges the observation into `init`. `rng` draws the predicted
    /// states' execution noise, as the simulator would.
    #[allow(clippy::too_many_arguments)]
    pub fn connect(
        domain: &'d Domain,
        robot: &'d Robot,
        mut bridge: Bridge,
        kind: &str,
        config: Value,
        init: State,
        rng: Rng,
        options: RobotOptions,
    ) -> Result<Self, RobotFault> {
        let me = the_robot(robot, &init)?;
        if let Err(e) = bridge.hello(kind, options.live, config, HELLO_DEADLINE) {
            bridge.shutdown();
            return Err(e);
        }
        let mut ex = RobotExecutor {
            domain,
            robot,
            bridge,
            machine: Machine::new(domain),
            rng,
            state: init,
            me,
            options,
            faulted: false,
            sent: 0,
            tracks: Vec::new(),
        };
        let seen = ex.observe_robot()?;
        ex.merge(&seen);
        Ok(ex)
    }

    /// Asks the operator whether the goal holds (with `--confirm each|goal` on a live robot);
    /// `true` when nobody is asked.
    pub fn confirm_goal(&mut self) -> bool {
        if !self.options.live || self.options.confirm == ConfirmMode::Never {
            return true;
        }
        let yes = (self.options.ask)("ivntr believes the goal holds. Does it? [y/N]");
        self.bridge.note("confirm", json!({ "goal": yes }));
        yes
    }

    /// Brings the robot to a safe stop and closes the bridge (also done on drop).
    pub fn close(&mut self) {
        self.bridge.shutdown();
    }

    /// A fault: the bridge is told to stop the robot and exit at once, so the lease is
    /// returned before the error reaches the user.
    fn fault(&mut self, e: RobotFault) -> ExecError {
        self.faulted = true;
        self.bridge
            .note("fault", json!({ "code": e.code, "message": e.message }));
        self.bridge.shutdown();
        ExecError::Robot(e)
    }

    fn observe_robot(&mut self) -> Result<Observation, RobotFault> {
        let m = match self.bridge.request("observe", Map::new(), OBSERVE_DEADLINE) {
            Ok(m) => m,
            Err(e) => {
                self.faulted = true;
                self.bridge.shutdown();
                return Err(e);
            }
        };
        Observation::parse(&m).ok_or_else(|| {
            self.faulted = true;
            self.bridge.shutdown();
            RobotFault::new(
                "bridge_protocol",
                "the observation lacks a body pose or has a malformed pose",
            )
        })
    }

    fn offset(&self, o: usize, at: usize) -> usize {
        self.state.objects.offsets[o] + at
    }

    fn read7(state: &State, at: usize) -> [f64; 7] {
        let mut p = [0.0; 7];
        p.copy_from_slice(&state.data[at..at + 7]);
        p
    }

    /// Overwrites the robot's own features, the held flags and the poses of objects the robot
    /// put down with what it reports. A held object keeps the pose the domain gives it: how a
    /// carried object sits is the spec's model, not something the robot measures.
    fn merge(&mut self, seen: &Observation) {
        let body = self.offset(self.me, self.robot.body);
        self.state.data[body..body + 7].copy_from_slice(&seen.body);
        if let (Some(h), Some(p)) = (self.robot.hand, seen.hand) {
            let at = self.offset(self.me, h);
            self.state.data[at..at + 7].copy_from_slice(&p);
        }
        if let (Some(g), Some(x)) = (self.robot.gripper, seen.gripper) {
            let at = self.offset(self.me, g);
            self.state.data[at] = x;
        }
        if let Some(flag) = &self.robot.held {
            for o in 0..self.state.objects.names.len() {
                let t = &self.domain.types[self.state.objects.types[o]];
                if let Some(f) = t.feature(flag) {
                    let held = seen.held.as_deref() == Some(self.state.objects.names[o].as_str());
                    let at = self.state.objects.offsets[o] + f.offset;
                    self.state.data[at] = if held { 1.0 } else { 0.0 };
                }
            }
        }
        for (name, p) in &seen.objects {
            if seen.held.as_deref() == Some(name.as_str()) {
                continue;
            }
            let Some(o) = self.state.objects.names.iter().position(|n| n == name) else {
                continue;
            };
            if let Some(at) = first_pose(self.domain, &self.state, o) {
                self.state.data[at..at + 7].copy_from_slice(p);
            }
        }
    }

    /// The commands of `action` towards `next`, each checked against the safety limits, with
    /// the duration it is given.
    fn commands(
        &self,
        action: &Action,
        next: &State,
    ) -> Result<Vec<Map<String, Value>>, RobotFault> {
        let s = &self.robot.safety;
        let skills = &self.robot.skills[action.controller];
        let cur = &self.state;
        let body_at = self.offset(self.me, self.robot.body);
        let hand_at = self.robot.hand.map(|h| self.offset(self.me, h));
        // Where the robot will be when each command starts, as the commands are planned.
        let mut body = Self::read7(cur, body_at);
        let mut hand = hand_at.map(|h| Self::read7(cur, h));
        let next_body = Self::read7(next, body_at);
        let mut out = Vec::new();
        for skill in skills {
            let mut m = Map::new();
            m.insert("skill".into(), skill.name().into());
            let object = |o: usize| action.objects[o] as usize;
            let duration = match *skill {
                Skill::Navigate { .. } => {
                    let t = safety::walk(s, &body, &next_body)?;
                    m.insert("pose".into(), pose_json(&next_body));
                    // The hand moves with the body.
                    if let Some(h) = &mut hand {
                        *h = safety::pose(
                            &(safety::iso(&next_body) * safety::iso(&relative(&body, h))),
                        );
                    }
                    body = next_body;
                    t
                }
                Skill::MoveHand { .. } | Skill::Stow { .. } => {
                    let (Some(at), Some(from)) = (hand_at, hand) else {
                        return Err(RobotFault::new(
                            "robot_file",
                            format!(
                                "`{}` needs the robot file to observe the hand",
                                skill.name()
                            ),
                        ));
                    };
                    let target = Self::read7(next, at);
                    let reach = matches!(skill, Skill::MoveHand { .. });
                    let t = safety::hand(s, &body, &from, &target, reach)?;
                    m.insert("pose".into(), pose_json(&relative(&body, &target)));
                    hand = Some(target);
                    t
                }
                Skill::Gripper { .. } => {
                    let Some(g) = self.robot.gripper else {
                        return Err(RobotFault::new(
                            "robot_file",
                            "`gripper` needs the robot file to observe the gripper",
                        ));
                    };
                    let at = self.offset(self.me, g);
                    m.insert("open".into(), next.data[at].clamp(0.0, 1.0).into());
                    safety::short(s)?
                }
                Skill::Grasp { object: o, .. } => {
                    let o = object(o);
                    let (Some(at), Some(h)) = (first_pose(self.domain, next, o), hand_at) else {
                        return Err(RobotFault::new(
                            "robot_file",
                            "`grasp` needs an object pose and an observed hand",
                        ));
                    };
                    m.insert("object".into(), next.objects.names[o].clone().into());
                    let in_hand = relative(&Self::read7(next, h), &Self::read7(next, at));
                    m.insert("object_in_hand".into(), pose_json(&in_hand));
                    safety::short(s)?
                }
                Skill::Release { object: o, .. } => {
                    let o = object(o);
                    let Some(at) = first_pose(self.domain, next, o) else {
                        return Err(RobotFault::new(
                            "robot_file",
                            "`release` needs an object pose",
                        ));
                    };
                    // Only what is held is released: a controller that moves and puts down
                    // "if holding" maps to a release that may have nothing to do.
                    if !self.holds(o) {
                        continue;
                    }
                    m.insert("object".into(), next.objects.names[o].clone().into());
                    m.insert(
                        "object_in_body".into(),
                        pose_json(&relative(&body, &Self::read7(next, at))),
                    );
                    safety::short(s)?
                }
                Skill::Capture { object: o, .. } => {
                    m.insert(
                        "object".into(),
                        next.objects.names[object(o)].clone().into(),
                    );
                    safety::short(s)?
                }
            };
            m.insert("duration_s".into(), duration.into());
            out.push(m);
        }
        Ok(out)
    }

    /// Whether the robot holds object `o`, by the `held` flag of the last observed state.
    fn holds(&self, o: usize) -> bool {
        let Some(flag) = &self.robot.held else {
            return true;
        };
        let t = &self.domain.types[self.state.objects.types[o]];
        t.feature(flag)
            .is_some_and(|f| self.state.data[self.state.objects.offsets[o] + f.offset] > 0.5)
    }

    fn describe(&self, a: &Action) -> String {
        let names: Vec<&str> = a
            .objects
            .iter()
            .map(|&o| self.state.objects.names[o as usize].as_str())
            .collect();
        format!(
            "{}({})",
            self.domain.controllers[a.controller].name,
            names.join(", ")
        )
    }
}

/// The first `pose3` feature of object `o`, as an offset into `state`.
fn first_pose(domain: &Domain, state: &State, o: usize) -> Option<usize> {
    domain.types[state.objects.types[o]]
        .features
        .iter()
        .find(|f| f.kind == FeatureKind::Pose3)
        .map(|f| state.objects.offsets[o] + f.offset)
}

/// The one object of the robot file's robot type in `state`.
fn the_robot(robot: &Robot, state: &State) -> Result<usize, RobotFault> {
    let mine: Vec<usize> = (0..state.objects.names.len())
        .filter(|&o| state.objects.types[o] == robot.robot_type)
        .collect();
    match mine.as_slice() {
        [o] => Ok(*o),
        _ => Err(RobotFault::new(
            "bridge_start",
            format!(
                "the task has {} objects of the robot's type; a robot executes tasks with exactly one",
                mine.len()
            ),
        )),
    }
}

/// The world a fake robot starts in: the robot's body, hand and gripper, and every other
/// object's first `pose3` feature, from `state`.
pub fn fake_world(domain: &Domain, robot: &Robot, state: &State) -> Result<Value, RobotFault> {
    let me = the_robot(robot, state)?;
    let at = |f: usize| state.objects.offsets[me] + f;
    let p = |a: usize| pose_json(&state.data[a..a + 7]);
    let mut objects = Map::new();
    for o in 0..state.objects.names.len() {
        if o == me {
            continue;
        }
        let t = &domain.types[state.objects.types[o]];
        if let Some(f) = t.features.iter().find(|f| f.kind == FeatureKind::Pose3) {
            objects.insert(
                state.objects.names[o].clone(),
                p(state.objects.offsets[o] + f.offset),
            );
        }
    }
    let hand = robot.hand.map(|h| p(at(h)));
    let body = p(at(robot.body));
    Ok(json!({
        "body": body,
        "hand": hand.unwrap_or_else(|| body.clone()),
        "gripper": robot.gripper.map(|g| state.data[at(g)]).unwrap_or(1.0),
        "objects": objects,
    }))
}

impl Executor for RobotExecutor<'_> {
    fn observe(&mut self) -> Result<State, ExecError> {
        Ok(self.state.clone())
    }

    fn execute(&mut self, a: &Action) -> Result<Executed, ExecError> {
        if self.faulted {
            return Err(ExecError::Robot(RobotFault::new(
                "faulted",
                "the robot side faulted earlier; nothing more is sent",
            )));
        }
        self.machine.refuel();
        let predicted = step(
            &mut self.machine,
            &self.state,
            a.controller,
            &a.objects,
            &a.params,
            &mut self.rng,
        )?;
        let what = self.describe(a);
        if !predicted.applied {
            // The guard fails on the observed state: the controller would do nothing, so the
            // robot is not asked to.
            self.bridge
                .note("not_applicable", json!({ "action": what }));
            return Ok(Executed { applied: false });
        }
        let commands = match self.commands(a, &predicted.state) {
            Ok(c) => c,
            Err(e) => {
                // Nothing was sent: the robot is unchanged and stays usable (the closed loop
                // plans again; anything else stops and shuts the bridge down on close).
                self.bridge.note(
                    "refused",
                    json!({ "action": what, "code": e.code, "message": e.message }),
                );
                return Err(ExecError::Robot(e));
            }
        };
        let commanded = commands
            .iter()
            .rev()
            .filter(|c| c.get("skill").and_then(Value::as_str) == Some("navigate"))
            .find_map(|c| c.get("pose").and_then(super::wire::pose));
        let body_at = self.offset(self.me, self.robot.body);
        if !self.options.live {
            self.bridge
                .note("dry_run", json!({ "action": what, "commands": commands }));
            self.state = predicted.state;
            if let Some(c) = commanded {
                self.tracks.push(Track {
                    action: what,
                    commanded: c,
                    observed: Self::read7(&self.state, body_at),
                });
            }
            return Ok(Executed { applied: true });
        }
        let moves = self.robot.skills[a.controller].iter().any(Skill::moves);
        if moves && self.options.confirm == ConfirmMode::Each {
            let yes = (self.options.ask)(&format!("execute {what}? [y/N]"));
            self.bridge
                .note("confirm", json!({ "action": what, "yes": yes }));
            if !yes {
                return Err(self.fault(RobotFault::new(
                    "declined",
                    format!("the operator declined {what}"),
                )));
            }
        }
        let predicted_state = predicted.state;
        for c in commands {
            let duration = c.get("duration_s").and_then(Value::as_f64).unwrap_or(0.0);
            let deadline = Duration::from_secs_f64(duration + ANSWER_SLACK);
            match self.bridge.request("command", c, deadline) {
                Ok(_) => self.sent += 1,
                Err(e) => return Err(self.fault(e)),
            }
        }
        // The prediction carries the features the robot does not report (a measurement, a
        // flag); the observation overwrites the rest.
        let before = std::mem::replace(&mut self.state, predicted_state);
        let seen = self.observe_robot().map_err(ExecError::Robot)?;
        self.merge(&seen);
        if let Some(c) = commanded {
            self.tracks.push(Track {
                action: what,
                commanded: c,
                observed: seen.body,
            });
        }
        // A grasp that did not take leaves its object as it was, not where the prediction
        // carried it (in the hand).
        for skill in &self.robot.skills[a.controller] {
            if let Skill::Grasp { object, .. } = *skill {
                let o = a.objects[object] as usize;
                if seen.held.as_deref() != Some(self.state.objects.names[o].as_str()) {
                    let start = self.state.objects.offsets[o];
                    let width = self.domain.types[self.state.objects.types[o]].width;
                    self.state.data[start..start + width]
                        .copy_from_slice(&before.data[start..start + width]);
                }
            }
        }
        Ok(Executed { applied: true })
    }
}
