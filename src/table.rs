//! `ivntr table`: Table I from run directories — one column per domain (its `ivntr run`
//! directory), one row per approach that any of them ran (ours) with the paper's row beside
//! it, each cell the mean train / test success over the run's finished seeds.

use crate::fail::Failure;
use crate::run::{RunFile, SCHEMA, SeedRow, baseline_means, means};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The options of `ivntr table`.
#[derive(clap::Args, Debug)]
pub struct TableCmd {
    /// `ivntr run` output directories (without `--domains` or `--collect`): a column per
    /// domain, in the order they first name it; several runs of one domain (say one per
    /// baseline) are merged seed by seed.
    pub runs: Vec<PathBuf>,
    /// Run (or reuse) every cell of these domains, comma-separated: one `ivntr run` per
    /// domain and seed, in `-o DIR/DOMAIN/seedS`, with the approaches of `--approach` (beside
    /// IVNTR's).
    #[arg(long, value_delimiter = ',', value_name = "D,...")]
    pub domains: Vec<String>,
    /// With `--domains`: print the command of each unfinished cell, one per line (a Slurm job
    /// array's or a Kubernetes Indexed Job's tasks), instead of running them.
    #[arg(long)]
    pub jobs: bool,
    /// Assemble the table from the cells under DIR (`DIR/DOMAIN/seedS/run.json`), running
    /// nothing.
    #[arg(long, value_name = "DIR")]
    pub collect: Option<PathBuf>,
    /// The cells' settings, as `ivntr run` takes them (`-o` is the table's directory).
    #[command(flatten)]
    pub run: crate::run::RunArgs,
}

/// One domain's column: its name, seeds, and per approach (ours) the mean train and test %.
struct Column {
    domain: String,
    seeds: Vec<u64>,
    ours: Vec<(String, f64, f64)>,
    /// The approaches of `ours` measured on only some of `seeds`, with those seeds.
    partial: Vec<(String, Vec<u64>)>,
}

/// The `run.json` of a run directory.
fn run_file(dir: &Path) -> Result<RunFile, Failure> {
    let path = dir.join("run.json");
    let bytes = crate::load::read_bounded(&path, crate::load::MAX_DATA_BYTES)?;
    let file: RunFile = serde_json::from_slice(&bytes)
        .map_err(|e| Failure::user(format!("`{}`: {e}", path.display())))?;
    if file.schema != SCHEMA {
        return Err(Failure::user(format!(
            "`{}` is not an `{SCHEMA}` run (it says `{}`)",
            path.display(),
            file.schema
        )));
    }
    Ok(file)
}

/// One column from the finished seeds of one or more runs of a domain (the cells of
/// `--domains` are one run per seed, and several run directories of one domain, say one per
/// baseline, make one column); `what` names them in a message. A seed's IVNTR figures are
/// those of the first run that has the seed; its baselines are the union of the runs', the
/// first run that has a baseline for the seed giving its figures.
fn column_of(domain: String, files: &[RunFile], what: &str) -> Result<Column, Failure> {
    let mut merged: Vec<SeedRow> = Vec::new();
    for r in files.iter().flat_map(|f| f.seeds.iter()) {
        match merged.iter_mut().find(|m| m.seed == r.seed) {
            Some(m) => m.merge_baselines(r),
            None => merged.push(r.clone()),
        }
    }
    merged.sort_by_key(|r| r.seed);
    let rows: Vec<&SeedRow> = merged.iter().collect();
    if rows.is_empty() {
        return Err(Failure::user(format!("{what} has no finished seed")));
    }
    let (train, test) = means(&rows);
    let mut ours = vec![("ivntr".to_string(), train, test)];
    ours.extend(baseline_means(&rows));
    let seeds: Vec<u64> = rows.iter().map(|r| r.seed).collect();
    // Approaches measured on fewer seeds than IVNTR, and on which.
    let partial = ours
        .iter()
        .filter_map(|(a, _, _)| {
            let of: Vec<u64> = rows.iter().filter(|r| r.has(a)).map(|r| r.seed).collect();
            (of.len() < seeds.len()).then(|| (a.clone(), of))
        })
        .collect();
    Ok(Column {
        domain,
        seeds,
        ours,
        partial,
    })
}

/// The cell directory of a domain (a bundled name or a spec file, by its stem) and seed
/// under the table's directory.
fn cell_dir(table: &Path, domain: &str, seed: u64) -> PathBuf {
    table.join(cell_name(domain)).join(format!("seed{seed}"))
}

/// A `--domains` entry as a directory name: `examples/rooms.ivn` is `rooms`.
fn cell_name(domain: &str) -> String {
    Path::new(domain)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(domain)
        .to_string()
}

/// Whether the cell's run has finished its seed with every approach of `run` (a cell asked
/// for more approaches than it has resumes, adding them without learning again).
fn finished(dir: &Path, seed: u64, run: &crate::run::RunArgs) -> bool {
    dir.join("run.json").is_file()
        && run_file(dir).is_ok_and(|f| {
            f.seeds
                .iter()
                .any(|r| r.seed == seed && run.baselines.iter().all(|b| r.has(b.name())))
        })
}

/// The columns of the cells under `table`: per domain directory (in `domains`' order, or
/// sorted when empty), every `seedS` cell's finished seeds.
fn collect(table: &Path, domains: &[String]) -> Result<Vec<Column>, Failure> {
    let names: Vec<String> = if domains.is_empty() {
        let entries = std::fs::read_dir(table)
            .map_err(|e| Failure::user(format!("cannot read `{}`: {e}", table.display())))?;
        let mut v: Vec<String> = entries
            .filter_map(Result::ok)
            .filter(|e| e.path().is_dir())
            .filter_map(|e| e.file_name().to_str().map(String::from))
            .collect();
        v.sort();
        v
    } else {
        domains.to_vec()
    };
    let mut columns = Vec::new();
    for name in names {
        let dir = table.join(&name);
        let mut files = Vec::new();
        if let Ok(entries) = std::fs::read_dir(&dir) {
            let mut cells: Vec<PathBuf> = entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.join("run.json").is_file())
                .collect();
            cells.sort();
            for c in cells {
                files.push(run_file(&c)?);
            }
        }
        let domain = files.first().map_or(name.clone(), |f| f.domain.clone());
        columns.push(column_of(domain, &files, &format!("`{}`", dir.display()))?);
    }
    if columns.is_empty() {
        return Err(Failure::user(format!(
            "`{}` holds no cells (DOMAIN/seedS/run.json)",
            table.display()
        )));
    }
    Ok(columns)
}

/// The paper's name of an approach, and its Table I figures for `domain`.
fn paper(domain: &str, approach: &str) -> (&'static str, Option<(f64, f64)>) {
    let name = ivntr_domains::paper_method_name(approach).unwrap_or("?");
    let figures = match approach {
        "ivntr" => ivntr_domains::table_i(domain).map(|r| (r.train, r.test)),
        other => ivntr_domains::table_i_baseline(domain, other).map(|r| (r.train, r.test)),
    };
    (name, figures)
}

/// A column's chart bars: per approach, ours (`gnn`) and, where Table I has it, the paper's
/// (`gnn (paper)`).
fn bars(c: &Column) -> Vec<(String, f64, f64)> {
    let mut out = Vec::new();
    for (a, train, test) in &c.ours {
        out.push((a.clone(), *train, *test));
        if let Some((pa, pb)) = paper(&c.domain, a).1 {
            out.push((format!("{a} (paper)"), pa, pb));
        }
    }
    out
}

/// The table as markdown.
fn render(columns: &[Column]) -> String {
    let mut approaches: Vec<String> = Vec::new();
    for c in columns {
        for (a, _, _) in &c.ours {
            if !approaches.contains(a) {
                approaches.push(a.clone());
            }
        }
    }
    let mut s = String::from("| approach |");
    for c in columns {
        let _ = write!(s, " {} |", c.domain);
    }
    s.push_str("\n|---|");
    s.push_str(&"---|".repeat(columns.len()));
    s.push('\n');
    // Table I's cells: train %, test %, and the drop 1 − test / train.
    let cell = |v: Option<(f64, f64)>| match v {
        Some((a, b)) if a > 0.0 => format!(" {a:.1} / {b:.1} / {:.2} |", 1.0 - b / a),
        Some((a, b)) => format!(" {a:.1} / {b:.1} / — |"),
        None => " — |".into(),
    };
    for a in &approaches {
        let _ = write!(s, "| {a} (ours) |");
        for c in columns {
            let v = c
                .ours
                .iter()
                .find(|(n, _, _)| n == a)
                .map(|(_, x, y)| (*x, *y));
            s.push_str(&cell(v));
        }
        s.push('\n');
        let name = paper("", a).0;
        let _ = write!(s, "| {name} (paper, Table I) |");
        for c in columns {
            s.push_str(&cell(paper(&c.domain, a).1));
        }
        s.push('\n');
    }
    s.push_str("\nCells: mean train / test success, %, and the drop 1 − test / train, over each run's finished seeds (");
    let list = |seeds: &[u64]| -> String {
        seeds
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let seeds: Vec<String> = columns
        .iter()
        .map(|c| {
            let mut text = format!("{}: {}", c.domain, list(&c.seeds));
            for (a, of) in &c.partial {
                let _ = write!(text, ", {a} only {}", list(of));
            }
            text
        })
        .collect();
    s.push_str(&seeds.join("; "));
    s.push_str(").\n");
    s
}

/// `ivntr table`
pub fn table_cmd(cmd: &TableCmd) -> Result<(), Failure> {
    let modes = [
        !cmd.runs.is_empty(),
        !cmd.domains.is_empty(),
        cmd.collect.is_some(),
    ];
    if modes.iter().filter(|&&m| m).count() != 1 {
        return Err(Failure::user(
            "give run directories, or --domains D,... -o DIR (run the cells), or --collect DIR",
        ));
    }
    if cmd.jobs && cmd.domains.is_empty() {
        return Err(Failure::user("--jobs lists the cells of --domains"));
    }
    let columns = if let Some(dir) = &cmd.collect {
        collect(dir, &[])?
    } else if !cmd.domains.is_empty() {
        let Some(table) = cmd.run.output.clone() else {
            return Err(Failure::user(
                "--domains needs -o DIR, the table's directory (cells in DIR/DOMAIN/seedS)",
            ));
        };
        if cmd.run.resume || cmd.run.force {
            return Err(Failure::user(
                "a table's cells always resume: drop --resume and --force (delete a cell's directory to recompute it)",
            ));
        }
        let seeds = crate::run::seeds(&cmd.run.seeds)?;
        if cmd.jobs {
            for d in &cmd.domains {
                for &s in &seeds {
                    if !finished(&cell_dir(&table, d, s), s, &cmd.run) {
                        println!("{}", job_line(cmd, &table, d, s));
                    }
                }
            }
            return Ok(());
        }
        let failed = run_cells(cmd, &table, &seeds);
        let names: Vec<String> = cmd.domains.iter().map(|d| cell_name(d)).collect();
        match (collect(&table, &names), failed.is_empty()) {
            (Ok(columns), true) => columns,
            (Ok(columns), false) => {
                print!("{}", render(&columns));
                return Err(cells_failed(&failed));
            }
            (Err(_), false) => return Err(cells_failed(&failed)),
            (Err(e), true) => return Err(e),
        }
    } else {
        // One column per domain, in the order the runs first name it.
        let mut by_domain: Vec<(String, Vec<RunFile>, Vec<String>)> = Vec::new();
        for dir in &cmd.runs {
            let file = run_file(dir)?;
            let what = format!("`{}`", dir.join("run.json").display());
            match by_domain.iter_mut().find(|(d, _, _)| *d == file.domain) {
                Some((_, files, whats)) => {
                    files.push(file);
                    whats.push(what);
                }
                None => by_domain.push((file.domain.clone(), vec![file], vec![what])),
            }
        }
        by_domain
            .into_iter()
            .map(|(domain, files, whats)| column_of(domain, &files, &whats.join(", ")))
            .collect::<Result<Vec<_>, _>>()?
    };
    let md = render(&columns);
    // A table of cells is kept beside them, with a chart per domain; one of run directories
    // only printed.
    if cmd.runs.is_empty()
        && let Some(table) = cmd.collect.as_ref().or(cmd.run.output.as_ref())
    {
        crate::fail::write_atomic(&table.join("table.md"), md.as_bytes())?;
        for c in &columns {
            let title = format!("{}: mean success (%), ours and Table I's", c.domain);
            let svg = crate::chart::success_chart(&title, &bars(c)).map_err(Failure::user)?;
            let name = format!("table-{}.svg", c.domain);
            crate::fail::write_atomic(&table.join(name), svg.as_bytes())?;
        }
    }
    if cmd.run.json {
        println!("{}", json(&columns));
    } else {
        print!("{md}");
    }
    Ok(())
}

/// The table as one JSON object (`--json`): per domain, its seeds and per approach the mean
/// success (fractions, as `ivntr run --json`), the seeds it was measured on, and Table I's
/// figures where the paper has them.
fn json(columns: &[Column]) -> serde_json::Value {
    let fraction = |(a, b): (f64, f64)| serde_json::json!({"train": a / 100.0, "test": b / 100.0});
    let domains: Vec<serde_json::Value> = columns
        .iter()
        .map(|c| {
            let approaches: Vec<serde_json::Value> = (c.ours.iter())
                .map(|(a, train, test)| {
                    let seeds =
                        (c.partial.iter().find(|(p, _)| p == a)).map_or(&c.seeds, |(_, of)| of);
                    serde_json::json!({
                        "approach": a,
                        "mean_train_success": train / 100.0,
                        "mean_test_success": test / 100.0,
                        "seeds": seeds,
                        "paper": paper(&c.domain, a).1.map(fraction),
                    })
                })
                .collect();
            serde_json::json!({"domain": c.domain, "seeds": c.seeds, "approaches": approaches})
        })
        .collect();
    serde_json::json!({ "domains": domains })
}

/// The error of a table whose cells `failed`.
fn cells_failed(failed: &[String]) -> Failure {
    Failure::user(format!(
        "cells failed: {}; run the same command again to retry them",
        failed.join(", ")
    ))
}

/// Runs every unfinished cell: `ivntr run DOMAIN --seeds S` into `DIR/DOMAIN/seedS`, resuming
/// an interrupted one. A failing cell is reported and the others go on; the failed ones are
/// returned.
fn run_cells(cmd: &TableCmd, table: &Path, seeds: &[u64]) -> Vec<String> {
    let mut failed = Vec::new();
    for d in &cmd.domains {
        for &s in seeds {
            let dir = cell_dir(table, d, s);
            if finished(&dir, s, &cmd.run) {
                eprintln!("{d} seed {s}: finished earlier, kept");
                continue;
            }
            let mut args = cmd.run.clone();
            args.seeds = s.to_string();
            args.output = Some(dir.clone());
            args.resume = dir.join("run.json").is_file();
            args.json = false;
            let run = crate::run::RunCmd {
                spec: d.clone(),
                args,
            };
            if let Err(f) = crate::run::run_with(&run, false) {
                eprintln!("{d} seed {s} failed: {}", f.message);
                failed.push(format!("{d} seed {s}"));
            }
        }
    }
    failed
}

/// The command of one cell, as `--jobs` prints it: this table command for one domain and seed.
fn job_line(cmd: &TableCmd, table: &Path, domain: &str, seed: u64) -> String {
    let r = &cmd.run;
    let mut v: Vec<String> = vec![
        "ivntr".into(),
        "table".into(),
        "--domains".into(),
        domain.into(),
        "--seeds".into(),
        seed.to_string(),
        "-n".into(),
        r.n.to_string(),
    ];
    let mut opt = |flag: &str, value: Option<String>| {
        if let Some(x) = value {
            v.push(flag.into());
            v.push(x);
        }
    };
    opt("--demos", r.demos.map(|x| x.to_string()));
    opt(
        "--unary-budget",
        r.budgets.unary_budget.map(|x| x.to_string()),
    );
    opt(
        "--binary-budget",
        r.budgets.binary_budget.map(|x| x.to_string()),
    );
    opt(
        "--binary-steps",
        r.budgets.binary_steps.map(|x| x.to_string()),
    );
    opt(
        "--encoder-steps",
        r.budgets.encoder_steps.map(|x| x.to_string()),
    );
    opt("--gnn-steps", r.gnn_steps.map(|x| x.to_string()));
    opt("--budget", r.budget.clone());
    opt(
        "--eval-threads",
        (r.eval_threads != 1).then(|| r.eval_threads.to_string()),
    );
    let ablations = r.ablate.ablations();
    opt(
        "--ablate",
        (!ablations.is_empty()).then(|| {
            ablations
                .list()
                .iter()
                .map(|a| a.name())
                .collect::<Vec<_>>()
                .join(",")
        }),
    );
    opt(
        "--approach",
        (!r.baselines.is_empty()).then(|| {
            r.baselines
                .iter()
                .map(|b| b.name())
                .collect::<Vec<_>>()
                .join(",")
        }),
    );
    if r.quiet {
        v.push("--quiet".into());
    }
    v.push("-o".into());
    v.push(table.display().to_string());
    v.iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `a` as one shell word.
fn shell_quote(a: &str) -> String {
    if !a.is_empty()
        && a.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./:,=".contains(c))
    {
        a.to_string()
    } else {
        format!("'{}'", a.replace('\'', "'\\''"))
    }
}
