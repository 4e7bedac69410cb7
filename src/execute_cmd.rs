//! `ivntr execute`: plans executed on an [`Executor`] — the simulator, an in-process robot
//! whose moves drift, or a robot behind the bridge (the fake robot or a Spot) — open loop (the
//! whole refined plan sent at once) or closed loop (observe after every action, replan on
//! divergence). Robots are driven through their robot file (`docs/robot.md`), dry run unless
//! `--live`.

use crate::fail::Failure;
use crate::load;
use ivntr_compiler::tasks_json;
use ivntr_planner::execute::execution_rng;
use ivntr_planner::executor::{
    Drift, DriftingExecutor, ExecError, Executor, Run, SimExecutor, open_loop,
};
use ivntr_planner::robot::{Bridge, BridgeCommand, ConfirmMode, RobotExecutor, RobotOptions};
use ivntr_planner::sesame::PlanError;
use serde_json::json;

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
    /// What executes: the simulator, the simulator with `--drift` in process, the fake robot
    /// behind the bridge, or a Spot behind the bridge.
    #[arg(long, value_enum, default_value_t = RobotArg::Sim)]
    pub robot: RobotArg,
    /// The drift per move of `--robot drift|fake`, `METRES,DEGREES`: each move lands shifted
    /// by METRES in a random planar direction and turned by up to DEGREES.
    #[arg(long, default_value = "0.02,1", value_name = "METRES,DEGREES")]
    pub drift: String,
    /// The robot file (default: the bundled domain's, or SPEC with the extension `.robot`).
    #[arg(long, value_name = "FILE")]
    pub robot_file: Option<std::path::PathBuf>,
    /// The Spot's address (`--robot spot`).
    #[arg(long)]
    pub host: Option<String>,
    /// A JSON object merged into the Spot's `hello` configuration: `frame` (`vision` or
    /// `odom`), `map_from_frame` (the pose of that frame in the map), `connect_timeout_s`
    /// (docs/robot.md § Running on your Spot).
    #[arg(long, value_name = "FILE")]
    pub robot_config: Option<std::path::PathBuf>,
    /// Send motion commands. Without it, a dry run: every command is checked and logged, none
    /// that moves is sent, and the predicted state is taken as what happened.
    #[arg(long)]
    pub live: bool,
    /// When to ask the operator on a live robot: before every action, at the goal, or never
    /// (default: `goal` on a Spot, as the reference asks a person to confirm "done"; `never` on
    /// the fake robot).
    #[arg(long, value_enum)]
    pub confirm: Option<ConfirmArg>,
    /// Append every command, observation and event as JSON lines to FILE.
    #[arg(long, value_name = "FILE")]
    pub log: Option<std::path::PathBuf>,
    /// A fault for the fake robot to inject, `KIND@N` (at its N-th command, from 0): drop,
    /// lease_lost, estop, timeout, grasp_fail, crash. Repeatable.
    #[arg(long, value_name = "KIND@N")]
    pub fault: Vec<String>,
    /// With `--robot fake`: a robot fault ends its task (counted as not reached) and the next
    /// task starts with a fresh fake robot, instead of ending the command.
    #[arg(long)]
    pub keep_going: bool,
    /// With `--robot fake|spot`: write `DIR/execute-task-III.svg` per task, the last observed
    /// state with every commanded body position beside where the robot was observed after it.
    #[arg(long, value_name = "DIR")]
    pub render: Option<std::path::PathBuf>,
    /// How to start the bridge (default: `python3 -m ivntr_bridge` with the repository's
    /// `bridge/` on PYTHONPATH).
    #[arg(long, value_name = "COMMAND")]
    pub bridge: Option<String>,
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
    /// The simulator, each move drifting by `--drift`, in process: a robot with imperfect
    /// odometry and exact observations.
    Drift,
    /// The fake robot behind the bridge: the robot file's skills, drift, injectable faults.
    Fake,
    /// A Boston Dynamics Spot behind the bridge (`--host`).
    Spot,
}

/// `--confirm`
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ConfirmArg {
    /// Before every action that moves the robot, and at the goal.
    Each,
    /// At the goal only.
    Goal,
    /// Never.
    Never,
}

/// `KIND@N` of `--fault`.
fn fault(text: &str) -> Result<serde_json::Value, Failure> {
    const KINDS: &[&str] = &[
        "drop",
        "lease_lost",
        "estop",
        "timeout",
        "grasp_fail",
        "crash",
    ];
    let bad = || {
        Failure::user(format!(
            "--fault `{text}`: expected KIND@N with KIND one of {} and N a command index",
            KINDS.join(", ")
        ))
    };
    let (kind, at) = text.split_once('@').ok_or_else(bad)?;
    let at: u64 = at.trim().parse().map_err(|_| bad())?;
    if !KINDS.contains(&kind) {
        return Err(bad());
    }
    Ok(json!({ "kind": kind, "at": at }))
}

/// How to start the bridge: `--bridge`, else `python3 -m ivntr_bridge` with this repository's
/// `bridge/` on PYTHONPATH.
fn bridge_command(given: Option<&str>) -> Result<BridgeCommand, Failure> {
    if let Some(text) = given {
        let mut words = text.split_whitespace().map(str::to_string);
        let program = words
            .next()
            .ok_or_else(|| Failure::user("--bridge is empty"))?;
        return Ok(BridgeCommand {
            program,
            args: words.collect(),
            env: Vec::new(),
        });
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bridge");
    let path = match std::env::var("PYTHONPATH") {
        Ok(p) if !p.is_empty() => format!("{}:{p}", dir.display()),
        _ => dir.display().to_string(),
    };
    Ok(BridgeCommand {
        program: "python3".into(),
        args: vec!["-m".into(), "ivntr_bridge".into()],
        env: vec![("PYTHONPATH".into(), path)],
    })
}

/// Asks on the terminal; anything but `y`/`yes` is no, and so is a closed stdin.
fn ask_stdin(question: &str) -> bool {
    use std::io::Write;
    eprint!("{question} ");
    let _ = std::io::stderr().flush();
    let mut line = String::new();
    match std::io::stdin().read_line(&mut line) {
        Ok(n) if n > 0 => matches!(line.trim().to_ascii_lowercase().as_str(), "y" | "yes"),
        _ => false,
    }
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
    let faults = cmd
        .fault
        .iter()
        .map(|f| fault(f))
        .collect::<Result<Vec<_>, _>>()?;
    let bridged = matches!(cmd.robot, RobotArg::Fake | RobotArg::Spot);
    if cmd.render.is_some() && !bridged {
        return Err(Failure::user(
            "--render draws a robot's commanded and observed poses: use --robot fake|spot (or `ivntr plan --render` for the simulator)",
        ));
    }
    if !faults.is_empty() && cmd.robot != RobotArg::Fake {
        return Err(Failure::user("--fault is for --robot fake"));
    }
    if cmd.keep_going && cmd.robot != RobotArg::Fake {
        return Err(Failure::user(
            "--keep-going is for --robot fake: a real robot stops at its first fault",
        ));
    }
    let robot = if bridged {
        Some(load::robot(&cmd.spec, cmd.robot_file.as_deref(), &domain)?.1)
    } else {
        None
    };
    let host = match (cmd.robot, &cmd.host) {
        (RobotArg::Spot, Some(h)) => Some(h.clone()),
        (RobotArg::Spot, None) => {
            return Err(Failure::user("--robot spot needs --host ADDRESS"));
        }
        _ => None,
    };
    let bridge_cmd = bridge_command(cmd.bridge.as_deref())?;
    let spot_config: serde_json::Map<String, serde_json::Value> = match &cmd.robot_config {
        Some(p) if cmd.robot == RobotArg::Spot => {
            let text = load::read_text(p)?;
            match serde_json::from_str(&text) {
                Ok(serde_json::Value::Object(m)) => m,
                _ => {
                    return Err(Failure::user(format!(
                        "--robot-config `{}`: expected a JSON object",
                        p.display()
                    )));
                }
            }
        }
        Some(_) => return Err(Failure::user("--robot-config is for --robot spot")),
        None => serde_json::Map::new(),
    };
    let mut log = match &cmd.log {
        Some(p) => Some(
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(p)
                .map_err(|e| Failure::user(format!("--log `{}`: {e}", p.display())))?,
        ),
        None => None,
    };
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
        None if cmd.robot == RobotArg::Spot && tasks.len() > 1 => {
            return Err(Failure::user(format!(
                "the file has {} tasks; a Spot executes one at a time: pick it with --task",
                tasks.len()
            )));
        }
        None => (0..tasks.len()).collect(),
    };
    let mut approach = cmd.args.approach(&src, &domain)?;
    let mut settings = cmd.args.settings(&domain, cmd.seed)?;
    // Plans for a robot keep its body inside the map: its safety check would refuse the rest.
    if let Some(r) = &robot {
        settings.stay_in = ivntr_planner::robot::safety::StayIn::of(r);
    }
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
        let mut robot_ex = None;
        let mut executor: Box<dyn Executor + '_> = match (cmd.robot, &robot) {
            (RobotArg::Sim, _) => Box::new(sim),
            (RobotArg::Drift, _) => Box::new(DriftingExecutor::new(&domain, sim, drift, drift_rng)),
            (_, Some(r)) => {
                let task_log = match &mut log {
                    Some(f) => Some(
                        f.try_clone()
                            .map_err(|e| Failure::user(format!("--log: {e}")))?,
                    ),
                    None => None,
                };
                let bridge = Bridge::spawn(&bridge_cmd, task_log).map_err(robot_failure)?;
                let (kind, config) = if cmd.robot == RobotArg::Fake {
                    let world = ivntr_planner::robot::executor::fake_world(&domain, r, &task.init)
                        .map_err(robot_failure)?;
                    let config = json!({
                        "seed": cmd.seed.wrapping_mul(1_000_003).wrapping_add(i as u64),
                        "drift_m": drift.metres, "drift_deg": drift.degrees,
                        "faults": faults, "world": world,
                    });
                    ("fake", config)
                } else {
                    let mut config = json!({ "host": host });
                    for (k, v) in &spot_config {
                        config[k] = v.clone();
                    }
                    ("spot", config)
                };
                let options = RobotOptions {
                    live: cmd.live,
                    confirm: match cmd.confirm {
                        Some(ConfirmArg::Each) => ConfirmMode::Each,
                        Some(ConfirmArg::Goal) => ConfirmMode::Goal,
                        Some(ConfirmArg::Never) => ConfirmMode::Never,
                        None if cmd.robot == RobotArg::Spot => ConfirmMode::Goal,
                        None => ConfirmMode::Never,
                    },
                    ask: Box::new(ask_stdin),
                };
                let ex = RobotExecutor::connect(
                    &domain,
                    r,
                    bridge,
                    kind,
                    config,
                    task.init.clone(),
                    execution_rng(cmd.seed, i as u64),
                    options,
                )
                .map_err(robot_failure)?;
                robot_ex = Some(ex);
                Box::new(Borrowed(robot_ex.as_mut().expect("just set")))
            }
            (_, None) => unreachable!("a bridged robot has its robot file"),
        };
        let run = if cmd.open_loop {
            // Planned from what the executor observes at the start: a robot's body is where it
            // is, not where the tasks file says (the same state in the simulator).
            let start = ivntr_compiler::state::Task {
                init: executor
                    .observe()
                    .map_err(|e| Failure::user(format!("task {i}: {e}")))?,
                goal: task.goal.clone(),
            };
            let (planned, _) = approach
                .solve(&start, &settings, i as u64)
                .map_err(|e| crate::planning::plan_failure(&src, e))?;
            if planned.outcome == ivntr_planner::Outcome::Solved {
                match open_loop(&domain, executor.as_mut(), &task.goal, &planned.actions) {
                    Ok(run) => run,
                    Err(ExecError::Robot(f)) if cmd.keep_going => faulted(f),
                    Err(ExecError::Robot(f)) => return Err(robot_failure(f)),
                    Err(e) => return Err(Failure::user(format!("task {i}: {e}"))),
                }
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
            let closed = approach
                .closed_loop(executor.as_mut(), task, &settings, cmd.replans)
                .ok_or_else(|| {
                    Failure::user(format!(
                        "--approach {} does not plan bilevel; execute it with --open-loop",
                        approach.name()
                    ))
                })?;
            match closed {
                Ok(run) => run,
                Err(PlanError::Robot(f)) if cmd.keep_going => faulted(f),
                Err(PlanError::Robot(f)) => return Err(robot_failure(f)),
                Err(e) => return Err(crate::planning::plan_failure(&src, e)),
            }
        };
        drop(executor);
        let mut run = run;
        if let Some(ex) = &mut robot_ex {
            if run.reached && !ex.confirm_goal() {
                run.reached = false;
                run.stopped = Some("the operator did not confirm the goal".into());
            }
            ex.close();
            if let Some(dir) = &cmd.render {
                render_tracks(&domain, dir, i, ex)?;
            }
        }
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
    let dry = if bridged && !cmd.live {
        ", dry run"
    } else {
        ""
    };
    let robot = match cmd.robot {
        RobotArg::Sim => "simulator".to_string(),
        RobotArg::Drift => format!(
            "simulator with drift {} m and {}° per move",
            drift.metres, drift.degrees
        ),
        RobotArg::Fake => format!(
            "fake robot, drift {} m and {}° per move{dry}",
            drift.metres, drift.degrees
        ),
        RobotArg::Spot => format!("Spot at {}{dry}", host.as_deref().unwrap_or("")),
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

/// A robot fault as the command's failure: what stopped, and that the robot was stopped.
fn robot_failure(f: ivntr_planner::robot::RobotFault) -> Failure {
    Failure::user(format!(
        "{f}\nthe robot side was told to stop safely (power off, lease returned) and execution ended"
    ))
}

/// A borrowed executor as a boxed one, so the robot executor stays reachable after the run
/// (for the goal confirmation and the shutdown).
struct Borrowed<'a, 'd>(&'a mut RobotExecutor<'d>);

impl Executor for Borrowed<'_, '_> {
    fn observe(&mut self) -> Result<ivntr_compiler::state::State, ExecError> {
        self.0.observe()
    }
    fn execute(
        &mut self,
        a: &ivntr_planner::refine::Action,
    ) -> Result<ivntr_planner::executor::Executed, ExecError> {
        self.0.execute(a)
    }
}

/// A task a fault ended, with `--keep-going`.
fn faulted(f: ivntr_planner::robot::RobotFault) -> Run {
    Run {
        reached: false,
        steps: 0,
        replans: 0,
        stopped: Some(f.to_string()),
        diverged: Vec::new(),
    }
}

/// `DIR/execute-task-III.svg`: the last observed state, each commanded body position beside
/// the observed one, and the mean distance between them in the caption.
fn render_tracks(
    domain: &ivntr_compiler::ir::Domain,
    dir: &std::path::Path,
    index: usize,
    ex: &mut RobotExecutor<'_>,
) -> Result<(), Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", dir.display())))?;
    let tracks: Vec<crate::render::TrackXy> = ex
        .tracks
        .iter()
        .map(|t| {
            (
                [t.commanded[0], t.commanded[1]],
                [t.observed[0], t.observed[1]],
            )
        })
        .collect();
    let off: Vec<f64> = tracks
        .iter()
        .map(|(c, o)| ((c[0] - o[0]).powi(2) + (c[1] - o[1]).powi(2)).sqrt())
        .collect();
    let mean = off.iter().sum::<f64>() / off.len().max(1) as f64;
    let caption = format!(
        "task {index}: {} walks, commanded (blue ×) and observed (orange •) body positions, {:.3} m apart on average",
        tracks.len(),
        mean
    );
    let state = ex.observe().map_err(|e| Failure::user(e.to_string()))?;
    let path = dir.join(format!("execute-task-{index:03}.svg"));
    crate::fail::write_atomic(
        &path,
        crate::render::svg_tracks(domain, &state, &caption, &tracks).as_bytes(),
    )
}
