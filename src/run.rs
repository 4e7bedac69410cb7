//! `ivntr run`: the whole pipeline per seed — oracle demonstrations, invention, selection,
//! operators and samplers, then evaluation on both distributions — with the Table I row beside
//! the paper's, a markdown report and an SVG bar chart.

use crate::fail::{Failure, write_atomic};
use crate::invent::{Budgets, InventArgs, run_invention};
use crate::load;
use crate::planning::{eval_seed, median, plan_failure, progress, solve_one};
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen;
use ivntr_learner::model::{LearnConfig, Model, learn};
use ivntr_learner::model_file;
use ivntr_planner::Settings;
use ivntr_planner::demos::Demo;
use serde_json::json;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Settings of `ivntr run`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Seeds, as `A..B` (B excluded) or a single number.
    #[arg(long, default_value = "0..5")]
    pub seeds: String,
    /// Demonstrations per seed.
    #[arg(long, default_value_t = 500)]
    pub demos: u64,
    /// Evaluation tasks per distribution and seed.
    #[arg(short, default_value_t = 50)]
    pub n: u64,
    /// Output directory for the models, report.md and success.svg (default `ivntr-run-DOMAIN`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub budgets: Budgets,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// Table I's IVNTR row (train %, test %), paper figures, by bundled domain name.
fn paper(domain: &str) -> Option<(f64, f64)> {
    match domain {
        "satellites" => Some((99.2, 93.2)),
        "blocks" => Some((100.0, 82.0)),
        "measure-mul" => Some((90.0, 88.4)),
        "climb-measure" => Some((91.6, 65.6)),
        "climb-transport" => Some((79.2, 53.2)),
        "engrave" => Some((98.4, 79.2)),
        _ => None,
    }
}

fn seeds(text: &str) -> Result<Vec<u64>, Failure> {
    let bad = || {
        Failure::user(format!(
            "--seeds `{text}`: write `A..B` (B excluded) or `N`"
        ))
    };
    if let Some((a, b)) = text.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if a >= b || b - a > 1000 {
            return Err(bad());
        }
        Ok((a..b).collect())
    } else {
        Ok(vec![text.trim().parse().map_err(|_| bad())?])
    }
}

/// One seed's figures.
struct SeedRow {
    seed: u64,
    train: f64,
    test: f64,
    learn_seconds: f64,
    median_plan_seconds: f64,
    selected: Vec<String>,
}

fn oracle_demos(
    src: &load::Source,
    domain: &Domain,
    n: u64,
    seed: u64,
    quiet: bool,
) -> Result<Vec<Demo>, Failure> {
    let tasks = taskgen::generate(domain, Dist::Train, n, seed)
        .map_err(|e| Failure::user(e.to_string()))?;
    let settings = Settings::from_domain(domain, seed);
    let bar = progress(n, quiet, &format!("seed {seed}: demos"));
    let mut out = Vec::new();
    for t in tasks {
        let (r, reached) =
            solve_one(domain, &t, &settings, seed, None).map_err(|e| plan_failure(src, e))?;
        if reached {
            out.push(Demo {
                task: t,
                states: r.states,
                actions: r.actions,
            });
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(out)
}

fn evaluate(
    src: &load::Source,
    domain: &Domain,
    model: &Model,
    dist: Dist,
    n: u64,
    seed: u64,
    quiet: bool,
) -> Result<(f64, Vec<f64>), Failure> {
    let tasks = taskgen::generate(domain, dist, n, eval_seed(seed)?)
        .map_err(|e| Failure::user(e.to_string()))?;
    let settings = Settings::from_domain(domain, seed);
    let bar = progress(n, quiet, &format!("seed {seed}: {}", dist.name()));
    let (mut solved, mut times) = (0u64, Vec::new());
    for t in &tasks {
        let (r, reached) =
            solve_one(domain, t, &settings, seed, Some(model)).map_err(|e| plan_failure(src, e))?;
        solved += reached as u64;
        times.push(r.stats.seconds);
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok((100.0 * solved as f64 / n.max(1) as f64, times))
}

/// `ivntr run`
pub fn run_cmd(spec: &str, args: &RunArgs) -> Result<(), Failure> {
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let seeds = seeds(&args.seeds)?;
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("ivntr-run-{}", domain.name)));
    std::fs::create_dir_all(&out)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", out.display())))?;
    let quiet = args.quiet || args.json;
    let mut rows = Vec::new();
    for &seed in &seeds {
        let start = std::time::Instant::now();
        let demos = oracle_demos(&src, &domain, args.demos, seed, quiet)?;
        let iargs = InventArgs {
            seed,
            max_demos: None,
            budgets: args.budgets.clone(),
            threads: None,
            json: false,
            quiet,
        };
        let (pool, _, _) = run_invention(&domain, &demos, &iargs)?;
        let model = learn(
            &domain,
            &demos,
            pool,
            &LearnConfig::for_domain(&domain, seed),
        )
        .map_err(|e| Failure::user(format!("learning failed: {e}")))?;
        let learn_seconds = start.elapsed().as_secs_f64();
        let files = model_file::encode(&domain, &model, &src.text, seed)
            .map_err(|e| Failure::user(format!("cannot encode the model: {e}")))?;
        crate::learning::write_dir(
            &out.join(format!("model-seed{seed}")),
            &[
                ("model.json", files.manifest.as_bytes()),
                ("classifiers.safetensors", &files.classifiers),
                ("samplers.safetensors", &files.samplers),
                ("domain.pddl", files.domain_pddl.as_bytes()),
            ],
        )?;
        let (train, mut t1) = evaluate(&src, &domain, &model, Dist::Train, args.n, seed, quiet)?;
        let (test, t2) = evaluate(&src, &domain, &model, Dist::Test, args.n, seed, quiet)?;
        t1.extend(t2);
        // Each selected invented predicate with the oracle predicate it agrees with best.
        let selected = model
            .predicates
            .iter()
            .filter_map(|p| match p.0 {
                ivntr_learner::model::Source::Invented(i) => Some((i, &p.1)),
                _ => None,
            })
            .map(|(i, name)| match &model.pool.predicates[i].agreement {
                Some(a) => format!("{name} ≈ {} {:.1}%", a.predicate, 100.0 * a.fraction),
                None => name.clone(),
            })
            .collect();
        let row = SeedRow {
            seed,
            train,
            test,
            learn_seconds,
            median_plan_seconds: median(t1),
            selected,
        };
        if !args.json {
            eprintln!(
                "seed {seed}: train {train:.1}%, test {test:.1}%, learned in {learn_seconds:.0} s, median plan {:.3} s",
                row.median_plan_seconds
            );
        }
        rows.push(row);
    }
    let k = rows.len().max(1) as f64;
    let mean_train = rows.iter().map(|r| r.train).sum::<f64>() / k;
    let mean_test = rows.iter().map(|r| r.test).sum::<f64>() / k;
    let drop = if mean_train > 0.0 {
        1.0 - mean_test / mean_train
    } else {
        0.0
    };
    let report = report_md(&domain.name, &rows, mean_train, mean_test, drop);
    write_atomic(&out.join("report.md"), report.as_bytes())?;
    write_atomic(
        &out.join("success.svg"),
        chart(&domain.name, &rows).as_bytes(),
    )?;
    if args.json {
        println!(
            "{}",
            json!({
                "domain": domain.name,
                "seeds": rows.iter().map(|r| json!({
                    "seed": r.seed, "train_success": r.train / 100.0, "test_success": r.test / 100.0,
                    "learn_seconds": r.learn_seconds, "median_plan_seconds": r.median_plan_seconds,
                    "selected": r.selected,
                })).collect::<Vec<_>>(),
                "mean_train_success": mean_train / 100.0,
                "mean_test_success": mean_test / 100.0,
                "paper": paper(&domain.name).map(|(a, b)| json!({"train": a / 100.0, "test": b / 100.0})),
            })
        );
    } else {
        print!("{}", table_row(&domain.name, mean_train, mean_test, drop));
        eprintln!("report: {}", out.join("report.md").display());
    }
    Ok(())
}

fn table_row(name: &str, train: f64, test: f64, drop: f64) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "| {name} | train % | test % | drop |");
    let _ = writeln!(s, "|---|---|---|---|");
    let _ = writeln!(s, "| ivntr (ours) | {train:.1} | {test:.1} | {drop:.2} |");
    if let Some((a, b)) = paper(name) {
        let _ = writeln!(
            s,
            "| IVNTR (paper, Table I) | {a:.1} | {b:.1} | {:.2} |",
            1.0 - b / a
        );
    }
    s
}

fn report_md(name: &str, rows: &[SeedRow], train: f64, test: f64, drop: f64) -> String {
    let mut s = format!("# ivntr run: {name}\n\n");
    s.push_str(&table_row(name, train, test, drop));
    s.push_str("\n| seed | train % | test % | learn s | median plan s | invented predicates selected |\n|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.1} | {:.0} | {:.3} | {} |",
            r.seed,
            r.train,
            r.test,
            r.learn_seconds,
            r.median_plan_seconds,
            r.selected.join(", ")
        );
    }
    s.push_str("\n![success per distribution](success.svg)\n\nPlans are executed in the simulator and the goal checked; evaluation tasks of seed S are drawn with seed S + 10000.\n");
    s
}

/// A bar chart of train and test success per seed, as SVG.
fn chart(name: &str, rows: &[SeedRow]) -> String {
    let (w, h, pad) = (120 + 90 * rows.len().max(1), 260, 40);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<text x=\"{pad}\" y=\"20\">{name}: success per seed (%)</text>\n"
    );
    let base = h - pad;
    let scale = (h - 2 * pad - 10) as f64 / 100.0;
    let _ = writeln!(
        s,
        "<line x1=\"{pad}\" y1=\"{base}\" x2=\"{}\" y2=\"{base}\" stroke=\"black\"/>",
        w - 10
    );
    for (i, r) in rows.iter().enumerate() {
        let x = pad + 20 + 90 * i;
        for (j, (v, color)) in [(r.train, "#4c78a8"), (r.test, "#f58518")]
            .iter()
            .enumerate()
        {
            let bh = (v * scale).round() as usize;
            let _ = writeln!(
                s,
                "<rect x=\"{}\" y=\"{}\" width=\"30\" height=\"{bh}\" fill=\"{color}\"/><text x=\"{}\" y=\"{}\">{v:.0}</text>",
                x + 32 * j,
                base - bh,
                x + 32 * j,
                base - bh - 3
            );
        }
        let _ = writeln!(
            s,
            "<text x=\"{x}\" y=\"{}\">seed {}</text>",
            base + 16,
            r.seed
        );
    }
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"30\" width=\"10\" height=\"10\" fill=\"#4c78a8\"/><text x=\"{}\" y=\"40\">train</text><rect x=\"{}\" y=\"30\" width=\"10\" height=\"10\" fill=\"#f58518\"/><text x=\"{}\" y=\"40\">test</text>",
        w - 110,
        w - 96,
        w - 60,
        w - 46
    );
    s.push_str("</svg>\n");
    s
}
