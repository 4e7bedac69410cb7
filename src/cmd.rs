//! The subcommands.

use crate::fail::{Failure, write_atomic};
use crate::load;
use ivntr_compiler::ir::Dist;
use ivntr_compiler::{Severity, compile, pddl, render, taskgen, tasks_json};
use std::time::Instant;

/// The options of `ivntr check`.
#[derive(clap::Args, Debug)]
pub struct CheckCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Also check the oracle against the dynamics: execute oracle plan steps and random
    /// applicable oracle operators, and list each operator whose add or delete effects or
    /// preconditions disagree with what its controller does (exit 1 when one does).
    #[arg(long)]
    pub dynamics: bool,
    /// Also check this robot file against the spec (by default the bundled domain's, or SPEC
    /// with the extension `.robot` when it exists).
    #[arg(long, value_name = "FILE")]
    pub robot_file: Option<std::path::PathBuf>,
    /// With --dynamics: train and test tasks to draw (each).
    #[arg(long, default_value_t = 10, requires = "dynamics")]
    pub tasks: u64,
    /// With --dynamics: seed of the tasks, the planner and the random steps.
    #[arg(long, default_value_t = 0, requires = "dynamics")]
    pub seed: u64,
}

/// The options of `ivntr compile`.
#[derive(clap::Args, Debug)]
pub struct CompileCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// What to emit.
    #[arg(long, value_enum, default_value_t = crate::Emit::Pddl)]
    pub emit: crate::Emit,
    /// Output directory (created if missing); without it the domain goes to stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
    /// A tasks file (from `ivntr tasks`) to write problems for.
    #[arg(long)]
    pub tasks: Option<std::path::PathBuf>,
}

/// The options of `ivntr tasks`.
#[derive(clap::Args, Debug)]
pub struct TasksCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// Which distribution.
    #[arg(long, value_enum)]
    pub dist: crate::DistArg,
    /// How many tasks.
    #[arg(short, default_value_t = 50)]
    pub n: u64,
    /// Seed of the draws; task i uses stream i of this seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write to this file instead of stdout.
    #[arg(short, long)]
    pub output: Option<std::path::PathBuf>,
}

/// The options of `ivntr layout`.
#[derive(clap::Args, Debug)]
pub struct LayoutCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// Print as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `ivntr check`, and with `dynamics` the oracle checked against the controllers
/// (`ivntr check --dynamics`, `ivntr_planner::dynamics`).
pub fn check(cmd: &CheckCmd) -> Result<(), Failure> {
    let options = ivntr_planner::dynamics::Options {
        tasks: cmd.tasks,
        seed: cmd.seed,
        ..Default::default()
    };
    let (spec, json, dynamics) = (
        cmd.spec.as_str(),
        cmd.json,
        cmd.dynamics.then_some(&options),
    );
    let src = load::source(spec)?;
    let start = Instant::now();
    let out = compile(&src.text, &ivntr_domains::natives());
    let elapsed = start.elapsed();
    let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
    let warnings = out.diagnostics.len() - errors;
    let dyn_start = Instant::now();
    let report = match (&out.domain, dynamics) {
        (Some(d), Some(options)) => Some(ivntr_planner::dynamics::check(d, options)),
        _ => None,
    };
    let dyn_elapsed = dyn_start.elapsed();
    if json {
        let diags: Vec<serde_json::Value> = out
            .diagnostics
            .iter()
            .map(|d| {
                let s = d.primary_span();
                let (line, col) = line_col(&src.text, s.start);
                serde_json::json!({
                    "severity": if d.severity == Severity::Error { "error" } else { "warning" },
                    "code": d.code,
                    "message": d.message,
                    "line": line, "column": col, "start": s.start, "end": s.end,
                    "help": d.help,
                })
            })
            .collect();
        let obj = serde_json::json!({
            "file": src.file,
            "ok": errors == 0,
            "errors": errors,
            "warnings": warnings,
            "diagnostics": diags,
            "seconds": elapsed.as_secs_f64(),
        });
        let mut obj = obj;
        if let Some(r) = &report {
            obj["dynamics"] = serde_json::to_value(r)
                .map_err(|e| Failure::user(format!("cannot encode the report: {e}")))?;
            obj["dynamics"]["seconds"] = dyn_elapsed.as_secs_f64().into();
        }
        println!("{obj}");
    } else if !out.diagnostics.is_empty() {
        eprint!(
            "{}",
            render(&out.diagnostics, &src.file, &src.text, load::style())
        );
    }
    match out.domain {
        Some(d) => {
            if !json {
                println!(
                    "ok: {} ({}) — {} types, {} predicates, {} controllers, {} oracle operators; {warnings} warning{} — {:.2} ms",
                    d.name,
                    src.file,
                    d.types.len(),
                    d.predicates.len(),
                    d.controllers.len(),
                    d.operators.len(),
                    if warnings == 1 { "" } else { "s" },
                    elapsed.as_secs_f64() * 1e3
                );
            }
            // The robot file beside the spec (or the bundled one), checked against it.
            if let Some(rsrc) = load::robot_source(spec, cmd.robot_file.as_deref())? {
                let (_, robot) = load::robot(spec, cmd.robot_file.as_deref(), &d)?;
                if !json {
                    println!(
                        "ok: robot {} ({}) — {} controllers mapped to {} skills, {} map regions",
                        robot.name,
                        rsrc.file,
                        robot.skills.len(),
                        robot.skills.iter().map(Vec::len).sum::<usize>(),
                        robot.safety.regions.len()
                    );
                }
            }
            let Some(r) = report else { return Ok(()) };
            if !json {
                println!("{r} — {:.1} s", dyn_elapsed.as_secs_f64());
                // Runtime errors with a place in the spec, drawn against it.
                for f in r.findings.iter().filter(|f| f.span.is_some()) {
                    let (start, end) = f.span.unwrap_or_default();
                    let diag = ivntr_compiler::Diagnostic::error(
                        "runtime::error",
                        format!(
                            "{} task {}, {}: {}",
                            f.dist.name(),
                            f.task,
                            f.context,
                            f.message
                        ),
                        ivntr_grammar::ast::Span { start, end },
                        "while evaluating this",
                    );
                    eprint!("{}", render(&[diag], &src.file, &src.text, load::style()));
                }
            }
            if r.is_clean() {
                Ok(())
            } else if json {
                Err(Failure::rendered(String::new()))
            } else {
                Err(Failure::rendered(if r.discrepancies() > 0 {
                    format!(
                        "error: the oracle of {} disagrees with its dynamics (report above)",
                        src.file
                    )
                } else {
                    format!(
                        "error: the dynamics check of {} met runtime errors (above)",
                        src.file
                    )
                }))
            }
        }
        None if json => Err(Failure::rendered(String::new())),
        None => Err(Failure::rendered(format!(
            "error: {errors} error{} in {}",
            if errors == 1 { "" } else { "s" },
            src.file
        ))),
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

/// `ivntr compile --emit pddl`
pub fn compile_pddl(cmd: &CompileCmd) -> Result<(), Failure> {
    let (spec, output, tasks) = (
        cmd.spec.as_str(),
        cmd.output.as_deref(),
        cmd.tasks.as_deref(),
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let domain_text = pddl::domain_pddl(&domain);
    let Some(dir) = output else {
        if tasks.is_some() {
            return Err(Failure::user(
                "--tasks writes one problem file per task; give an output directory with -o DIR",
            ));
        }
        print!("{domain_text}");
        return Ok(());
    };
    let tasks = match tasks {
        Some(path) => {
            let text = crate::load::read_text(path)?;
            tasks_json::parse(&domain, &text)
                .map_err(|e| Failure::user(format!("{}: {e}", path.display())))?
        }
        None => Vec::new(),
    };
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", dir.display())))?;
    write_atomic(&dir.join("domain.pddl"), domain_text.as_bytes())?;
    for (i, t) in tasks.iter().enumerate() {
        let name = format!("{}-{i:03}", domain.name);
        let text = pddl::problem_pddl(&domain, t, &name).map_err(|e| runtime_failure(&src, &e))?;
        write_atomic(&dir.join(format!("problem-{i:03}.pddl")), text.as_bytes())?;
    }
    eprintln!(
        "wrote {} (domain.pddl{})",
        dir.display(),
        if tasks.is_empty() {
            String::new()
        } else {
            format!(
                " and {} problem{}",
                tasks.len(),
                if tasks.len() == 1 { "" } else { "s" }
            )
        }
    );
    Ok(())
}

/// A runtime error of the spec's expressions, drawn against the spec.
pub fn runtime_failure(src: &load::Source, e: &ivntr_compiler::eval::RuntimeError) -> Failure {
    let d = ivntr_compiler::Diagnostic::error(
        "runtime::error",
        e.message.clone(),
        e.span,
        "while evaluating this",
    );
    Failure::rendered(render(&[d], &src.file, &src.text, load::style()))
}

/// `ivntr tasks`
pub fn tasks(cmd: &TasksCmd) -> Result<(), Failure> {
    let (spec, dist, n, seed, output) = (
        cmd.spec.as_str(),
        Dist::from(cmd.dist),
        cmd.n,
        cmd.seed,
        cmd.output.as_deref(),
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let tasks = taskgen::generate(&domain, dist, n, crate::planning::eval_seed(seed)?).map_err(
        |e| match &e {
            taskgen::TaskGenError::Runtime { task, error } => {
                let mut f = runtime_failure(&src, error);
                f.message = format!("task {task}:\n{}", f.message);
                f
            }
            other => Failure::user(other.to_string()),
        },
    )?;
    let file = tasks_json::to_file(&domain, &tasks, Some(dist), Some(seed));
    let mut text = serde_json::to_string_pretty(&file)
        .map_err(|e| Failure::user(format!("cannot encode tasks: {e}")))?;
    text.push('\n');
    match output {
        Some(path) => write_atomic(path, text.as_bytes()),
        None => {
            print!("{text}");
            Ok(())
        }
    }
}

/// `ivntr layout`
pub fn layout(cmd: &LayoutCmd) -> Result<(), Failure> {
    let (spec, json) = (cmd.spec.as_str(), cmd.json);
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    if json {
        let types: Vec<serde_json::Value> = domain
            .types
            .iter()
            .map(|t| {
                let unobserved: Vec<&str> = t
                    .features
                    .iter()
                    .filter(|f| !f.observed)
                    .map(|f| f.name.as_str())
                    .collect();
                serde_json::json!({
                    "type": t.name, "width": t.width, "columns": t.columns(),
                    "unobserved": unobserved,
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({ "domain": domain.name, "types": types })
        );
        return Ok(());
    }
    for t in &domain.types {
        println!(
            "{} ({} float{})",
            t.name,
            t.width,
            if t.width == 1 { "" } else { "s" }
        );
        for f in &t.features {
            println!(
                "  [{:>3}..{:>3})  {:<20} {:?}{}",
                f.offset,
                f.offset + f.kind.width(),
                f.name,
                f.kind,
                if f.observed {
                    ""
                } else {
                    "  (unobserved: no network reads it)"
                }
            );
        }
    }
    Ok(())
}
