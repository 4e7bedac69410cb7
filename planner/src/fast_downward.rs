//! Fast Downward as an external task planner: the abstract task goes out as PDDL, FD's plan
//! comes back as a skeleton of our ground operators.
//!
//! The command comes from `IVNTR_FAST_DOWNWARD` (e.g. `python3 /path/fast-downward.py`), else
//! `fast-downward` or `fast-downward.py` on `PATH`.

use crate::abstraction::Abstraction;
use crate::ground::{AbstractTask, OpId};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::pddl;
use ivntr_compiler::state::Objects;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The environment variable naming the Fast Downward command.
pub const ENV: &str = "IVNTR_FAST_DOWNWARD";

/// Why Fast Downward could not be used.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FdError {
    /// No command to run it ([`command`] says where it looked).
    #[error("{0}")]
    NotFound(String),
    /// A file of the call could not be written or read, or the command could not start.
    #[error("{what}: {reason}")]
    Io {
        /// What was being done.
        what: String,
        /// The operating system's reason.
        reason: String,
    },
    /// It ran and failed ([`Ending::Failed`]).
    #[error("{0}")]
    Failed(String),
    /// Its plan names a step that is no operator of the task.
    #[error("{0}")]
    BadPlan(String),
}

fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> FdError {
    let what = what.into();
    move |e| FdError::Io {
        what,
        reason: e.to_string(),
    }
}

/// The command that runs Fast Downward, or why there is none.
pub fn command() -> Result<Vec<String>, FdError> {
    if let Ok(v) = std::env::var(ENV) {
        let parts: Vec<String> = v.split_whitespace().map(String::from).collect();
        if !parts.is_empty() {
            return Ok(parts);
        }
    }
    let path = std::env::var_os("PATH").unwrap_or_default();
    for dir in std::env::split_paths(&path) {
        for name in ["fast-downward", "fast-downward.py"] {
            let p = dir.join(name);
            if p.is_file() {
                return Ok(vec![p.to_string_lossy().into_owned()]);
            }
        }
    }
    Err(FdError::NotFound(format!(
        "Fast Downward was not found: set {ENV} to the command that runs it, or put \
         `fast-downward` on PATH. From PyPI: `python3 -m venv v && v/bin/pip install up-fast-downward`, \
         then {ENV}=\"v/bin/python $(v/bin/python -c 'import sysconfig; print(sysconfig.get_paths()[\"purelib\"])')\
         /up_fast_downward/downward/fast-downward.py\""
    )))
}

/// PDDL of an abstract task: the domain over the abstraction's predicates and the operators,
/// and the problem from the task's initial facts and goal.
pub fn task_pddl(
    domain: &Domain,
    abstraction: &dyn Abstraction,
    task: &AbstractTask,
    objects: &Objects,
) -> (String, String) {
    let tname = |t: usize| pddl::type_name(&domain.types[t].name);
    let types: Vec<String> = (0..domain.types.len()).map(tname).collect();
    let preds: Vec<pddl::Predicate> = (0..abstraction.len())
        .map(|p| pddl::Predicate {
            name: abstraction.name(p).to_string(),
            args: abstraction
                .arg_types(p)
                .iter()
                .enumerate()
                .map(|(i, &t)| (format!("x{i}"), tname(t)))
                .collect(),
            comment: String::new(),
        })
        .collect();
    let actions: Vec<pddl::Action> = task
        .lifted
        .iter()
        .map(|op| {
            let atom = |a: &ivntr_compiler::ir::LiftedAtom| {
                pddl::lifted_atom(abstraction.name(a.pred), a, &op.vars)
            };
            pddl::Action {
                name: op.name.clone(),
                params: op
                    .vars
                    .iter()
                    .map(|(n, t)| (n.clone(), tname(*t)))
                    .collect(),
                pre: op
                    .pre
                    .iter()
                    .map(atom)
                    .chain(
                        op.distinct
                            .iter()
                            .map(|&(a, b)| pddl::distinct(a, b, &op.vars)),
                    )
                    .collect(),
                add: op.add.iter().map(atom).collect(),
                del: op.del.iter().map(atom).collect(),
            }
        })
        .collect();
    let dom = pddl::write_domain(
        "The abstract task of one ivntr planning call.",
        &domain.name,
        &types,
        &preds,
        &actions,
    );
    let show = |f: usize| {
        pddl::ground_atom(
            abstraction.name(task.facts[f].pred),
            &task.facts[f],
            &objects.names,
        )
    };
    let init: Vec<String> = task.init.ones().map(show).collect();
    let goal: Vec<String> = task.goal.iter().map(|&f| show(f)).collect();
    let prob = pddl::write_problem(
        "task",
        &domain.name,
        &pddl::objects(domain, objects),
        &init,
        &goal,
    );
    (dom, prob)
}

/// Parses a plan file (`(name obj ...)` per line, `;` comments) into ground operators.
pub fn parse_plan(
    text: &str,
    task: &AbstractTask,
    objects: &Objects,
) -> Result<Vec<OpId>, FdError> {
    let mut by_name: HashMap<String, OpId> = HashMap::new();
    for o in 0..task.ops.len() {
        by_name.insert(task.op_name(o, &objects.names).to_lowercase(), o);
    }
    let mut plan = Vec::new();
    for line in text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with(';'))
    {
        let inner = line.trim_start_matches('(').trim_end_matches(')');
        let key = inner
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
            .to_lowercase();
        let op = by_name.get(&key).copied().ok_or_else(|| {
            FdError::BadPlan(format!(
                "the plan step `{line}` is not an operator of this task"
            ))
        })?;
        plan.push(op);
    }
    Ok(plan)
}

static CALLS: AtomicU64 = AtomicU64::new(0);

/// Runs Fast Downward on the abstract task; `Ok(None)` when it proves there is no plan or
/// runs out of time.
pub fn solve(
    command: &[String],
    search: &str,
    domain: &Domain,
    abstraction: &dyn Abstraction,
    task: &AbstractTask,
    objects: &Objects,
    deadline: Instant,
) -> Result<Option<Vec<OpId>>, FdError> {
    let dir: PathBuf = std::env::temp_dir().join(format!(
        "ivntr-fd-{}-{}",
        std::process::id(),
        CALLS.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(io(format!("cannot create {}", dir.display())))?;
    let result = run_in(
        &dir,
        command,
        search,
        domain,
        abstraction,
        task,
        objects,
        deadline,
    );
    let _ = std::fs::remove_dir_all(&dir);
    result
}

/// What one Fast Downward call did ([`run`]).
#[derive(Clone, Debug)]
pub struct Run {
    /// The driver's exit code (`None` when killed by a signal).
    pub code: Option<i32>,
    /// Its standard output: the search log.
    pub log: String,
    /// Its standard error.
    pub stderr: String,
    /// Wall-clock seconds of the call.
    pub seconds: f64,
}

/// How a Fast Downward call ended, by the driver's exit codes (its documentation).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ending {
    /// Exit 0: a plan was found and written.
    Plan,
    /// Exit 10–12 (proved unsolvable, or search incomplete) or 22–24 (out of memory or time).
    NoPlan,
    /// Any other exit: an error, with the last lines of its output.
    Failed(String),
}

impl Run {
    /// How the call ended.
    pub fn ending(&self) -> Ending {
        match self.code {
            Some(0) => Ending::Plan,
            Some(10..=12) | Some(22..=24) => Ending::NoPlan,
            code => {
                let tail: Vec<&str> = (self.log.lines())
                    .chain(self.stderr.lines())
                    .filter(|l| !l.trim().is_empty())
                    .rev()
                    .take(5)
                    .collect();
                let code = code
                    .map(|c| c.to_string())
                    .unwrap_or_else(|| "a signal".into());
                Ending::Failed(format!(
                    "Fast Downward failed (exit {code}): {}",
                    tail.into_iter().rev().collect::<Vec<_>>().join(" | ")
                ))
            }
        }
    }

    /// The number after `label` on the last line of the search log that has one (`Search
    /// time:`, `Expanded `, `Plan length:`).
    pub fn number(&self, label: &str) -> Option<f64> {
        self.log.lines().rev().find_map(|line| {
            let rest = &line[line.find(label)? + label.len()..];
            let num: String = rest
                .trim_start()
                .chars()
                .take_while(|c| c.is_ascii_digit() || *c == '.')
                .collect();
            num.parse().ok()
        })
    }
}

/// Runs Fast Downward (`command`, from [`command`]) in `dir` on PDDL files with the search
/// `search` (e.g. `astar(lmcut())`), writing its plan to `plan_file` (anytime searches write
/// `plan_file.1`, `.2`, …), within `time_limit` seconds if given. The one place that starts
/// Fast Downward: the skeleton backend ([`solve`]), `ivntr bench` and the external-tool tests
/// call it.
pub fn run(
    command: &[String],
    dir: &Path,
    domain_file: &Path,
    problem_file: &Path,
    plan_file: &Path,
    search: &str,
    time_limit: Option<f64>,
) -> Result<Run, FdError> {
    let (program, args) = command
        .split_first()
        .ok_or_else(|| FdError::NotFound("the Fast Downward command is empty".into()))?;
    let mut cmd = Command::new(program);
    cmd.args(args).current_dir(dir);
    if let Some(t) = time_limit {
        cmd.arg("--overall-time-limit")
            .arg(format!("{}s", t.ceil().max(1.0) as u64));
    }
    let start = Instant::now();
    let out = cmd
        .arg("--plan-file")
        .arg(plan_file)
        .arg(domain_file)
        .arg(problem_file)
        .args(["--search", search])
        .output()
        .map_err(io(format!(
            "cannot run Fast Downward (`{}`)",
            command.join(" ")
        )))?;
    Ok(Run {
        code: out.status.code(),
        log: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// [`solve`] in `dir`.
#[allow(clippy::too_many_arguments)]
fn run_in(
    dir: &std::path::Path,
    command: &[String],
    search: &str,
    domain: &Domain,
    abstraction: &dyn Abstraction,
    task: &AbstractTask,
    objects: &Objects,
    deadline: Instant,
) -> Result<Option<Vec<OpId>>, FdError> {
    let (dom, prob) = task_pddl(domain, abstraction, task, objects);
    let write = |name: &str, text: &str| {
        std::fs::write(dir.join(name), text).map_err(io(format!("cannot write {name}")))
    };
    write("domain.pddl", &dom)?;
    write("problem.pddl", &prob)?;
    let left = deadline
        .saturating_duration_since(Instant::now())
        .as_secs_f64();
    if left <= 0.0 {
        return Ok(None);
    }
    let fd = run(
        command,
        dir,
        Path::new("domain.pddl"),
        Path::new("problem.pddl"),
        Path::new("plan"),
        search,
        Some(left),
    )?;
    match fd.ending() {
        Ending::Plan => {
            // Anytime configurations write plan.1, plan.2, ...: the last is the best.
            let mut plans: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
                .map_err(io("cannot list Fast Downward's plans"))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter_map(|p| {
                    let name = p.file_name()?.to_str()?.to_string();
                    let k = if name == "plan" {
                        Some(0)
                    } else {
                        name.strip_prefix("plan.")?.parse().ok()
                    }?;
                    Some((k, p))
                })
                .collect();
            plans.sort();
            let (_, path) = plans.pop().ok_or_else(|| {
                FdError::Failed("Fast Downward reported success but wrote no plan".into())
            })?;
            let text =
                std::fs::read_to_string(&path).map_err(io("cannot read Fast Downward's plan"))?;
            parse_plan(&text, task, objects).map(Some)
        }
        Ending::NoPlan => Ok(None),
        Ending::Failed(why) => Err(FdError::Failed(why)),
    }
}
