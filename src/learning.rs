//! `ivntr learn`: invention, selection, operators and samplers from a demonstrations file,
//! written as a model directory; and loading one back for `--approach ivntr`.

use crate::fail::Failure;
use crate::invent::{InventArgs, checkpoint_key, invent_config, read_demos, run_invention};
use crate::load;
use ivntr_compiler::ir::Domain;
use ivntr_learner::model::{LearnConfig, Model, learn_reported};
use ivntr_learner::model_file;
use std::path::Path;

/// The options of `ivntr learn`.
#[derive(clap::Args, Debug)]
pub struct LearnCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// A demonstrations file (from `ivntr demos`).
    #[arg(long)]
    pub demos: std::path::PathBuf,
    /// Output directory (replaced atomically).
    #[arg(short, long)]
    pub output: std::path::PathBuf,
    /// Skip invention: take the candidate pool of an earlier pool (`ivntr invent`) or
    /// model (`ivntr learn`) of this spec; selection, operators and samplers are learned
    /// anew from --demos.
    #[arg(long, value_name = "DIR")]
    pub reuse_pool: Option<std::path::PathBuf>,
    /// Keep exactly these pool candidates (comma-separated names, e.g. `P1,P11`) beside the
    /// given predicates instead of selecting: to try a set by hand. Its J is reported and
    /// recorded as the climb's would be.
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    pub keep: Option<Vec<String>>,
    /// Pool candidates selection may not choose (comma-separated names): to rule out one
    /// recognised as wrong for the domain and let the climb find what else does its work.
    #[arg(
        long,
        value_name = "NAMES",
        value_delimiter = ',',
        conflicts_with = "keep"
    )]
    pub exclude: Vec<String>,
    #[command(flatten)]
    pub args: crate::invent::InventArgs,
}

/// The options of `ivntr export`.
#[derive(clap::Args, Debug)]
pub struct ExportCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// The model directory (from `ivntr learn`).
    #[arg(long)]
    pub model: std::path::PathBuf,
    /// A tasks file (from `ivntr tasks`).
    #[arg(long)]
    pub tasks: std::path::PathBuf,
    /// Output directory (created if missing).
    #[arg(short, long)]
    pub output: std::path::PathBuf,
}

/// The files of a model directory.
const FILES: [&str; 4] = [
    "model.json",
    "classifiers.safetensors",
    "samplers.safetensors",
    "domain.pddl",
];

/// `ivntr learn`
pub fn learn_cmd(cmd: &LearnCmd) -> Result<(), Failure> {
    let (spec, demos, output, reuse_pool, args) = (
        cmd.spec.as_str(),
        cmd.demos.as_path(),
        cmd.output.as_path(),
        cmd.reuse_pool.as_deref(),
        &cmd.args,
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    crate::output::check_replaceable(output, crate::output::Kind::Model, args.force)?;
    let (parsed, bytes) = read_demos(&domain, demos, args.max_demos)?;
    let start = std::time::Instant::now();
    let mut checkpoint = None;
    let (pool, invent_s) = match reuse_pool {
        Some(dir) => (load_pool(&src, &domain, dir)?, 0.0),
        None => {
            let cfg = invent_config(&domain, args)?;
            let c = checkpoint.insert(crate::checkpoint::Checkpoint::open(
                &crate::checkpoint::beside(output),
                &domain,
                &checkpoint_key(&src.text, &bytes, &cfg),
            )?);
            let (pool, _, s) = run_invention(&domain, &parsed, &cfg, args.quiet, c)?;
            if c.resumed > 0 {
                eprintln!("resumed {} finished groups from the checkpoint", c.resumed);
            }
            (pool, s)
        }
    };
    let candidates = pool.predicates.len();
    let mut cfg = learn_config(&domain, args);
    cfg.keep = cmd.keep.clone();
    cfg.exclude = cmd.exclude.clone();
    let (model, report) = learn_reported(&domain, &parsed, pool, &cfg)
        .map_err(|e| Failure::user(format!("learning failed: {e}")))?;
    let stages = report.stages;
    let files = model_file::encode(&domain, &model, &src.text, args.seed)
        .map_err(|e| Failure::user(format!("cannot encode the model: {e}")))?;
    write_model(output, &files, args.force)?;
    if let Some(c) = checkpoint {
        c.remove();
    }
    let invented: Vec<&str> = model
        .predicates
        .iter()
        .filter(|p| matches!(p.0, ivntr_learner::model::Source::Invented(_)))
        .map(|p| p.1.as_str())
        .collect();
    eprintln!(
        "{}: {} of {candidates} candidates selected ({}), {} operators; invention {invent_s:.1} s, atoms {:.1} s, feasibility {:.1} s, selection {:.1} s, operators {:.1} s, samplers {:.1} s, repair {:.1} s, total {:.1} s → {}",
        domain.name,
        invented.len(),
        invented.join(", "),
        model.operators.len(),
        stages.atoms,
        stages.feasibility,
        stages.selection,
        stages.operators,
        stages.samplers,
        stages.repair,
        start.elapsed().as_secs_f64(),
        output.display()
    );
    for line in report
        .rehearsal_lines()
        .into_iter()
        .chain(report.repair_lines())
    {
        eprintln!("{line}");
    }
    for a in &report.advice {
        eprintln!("warning: {a}");
    }
    if args.json {
        println!(
            "{}",
            learn_json(&files.manifest, invent_s, &stages, start, &report.advice)?
        );
    }
    Ok(())
}

/// `ivntr learn --json`: the model's manifest (`model.json`) with the stages' wall times
/// (`seconds`, reported, never decided on) and the advice (`advice`) added.
fn learn_json(
    manifest: &str,
    invention: f64,
    stages: &ivntr_learner::model::Stages,
    start: std::time::Instant,
    advice: &[ivntr_learner::advice::Advice],
) -> Result<String, Failure> {
    let bad = |e: serde_json::Error| Failure::user(format!("cannot encode the report: {e}"));
    let mut v: serde_json::Value = serde_json::from_str(manifest).map_err(bad)?;
    if let Some(o) = v.as_object_mut() {
        o.insert(
            "seconds".into(),
            serde_json::json!({
                "invention": invention,
                "atoms": stages.atoms,
                "feasibility": stages.feasibility,
                "selection": stages.selection,
                "operators": stages.operators,
                "samplers": stages.samplers,
                "repair": stages.repair,
                "total": start.elapsed().as_secs_f64(),
            }),
        );
        o.insert(
            "advice".into(),
            advice.iter().map(|a| a.to_string()).collect(),
        );
    }
    serde_json::to_string_pretty(&v).map_err(bad)
}

/// Model-learning settings for the spec: its defaults, with `--threads` for selection too,
/// `--ablate` and `--rehearse`.
pub(crate) fn learn_config(domain: &Domain, args: &InventArgs) -> LearnConfig {
    let mut cfg = LearnConfig::for_domain(domain, args.seed).ablate(&args.ablate.ablations());
    cfg.rehearse = args.rehearse;
    if let Some(t) = args.threads {
        cfg.select.threads = t.max(1);
    }
    cfg
}

/// Writes a model directory, replacing an earlier model there atomically; a directory that
/// holds anything else is refused unless `force`.
pub(crate) fn write_model(
    output: &Path,
    files: &model_file::ModelFiles,
    force: bool,
) -> Result<(), Failure> {
    crate::output::replace_dir(
        output,
        &[
            (FILES[0], files.manifest.as_bytes()),
            (FILES[1], &files.classifiers),
            (FILES[2], &files.samplers),
            (FILES[3], files.domain_pddl.as_bytes()),
        ],
        crate::output::Kind::Model,
        force,
    )
}

/// The files of a model directory, as they are on disk, after checking that the directory
/// loads for `domain` (a policy directory carries its model's files beside its own, so that
/// `--model DIR` alone names everything a cloned baseline plans with).
pub(crate) fn model_files(
    src: &load::Source,
    domain: &Domain,
    dir: &Path,
) -> Result<Vec<(&'static str, Vec<u8>)>, Failure> {
    load_model(src, domain, dir)?;
    FILES
        .iter()
        .map(|&f| Ok((f, load::read_bounded(&dir.join(f), load::MAX_DATA_BYTES)?)))
        .collect()
}

/// Loads a model directory for `domain`, checking it was learned from this spec.
pub fn load_model(src: &load::Source, domain: &Domain, dir: &Path) -> Result<Model, Failure> {
    let read = |f: &str| load::read_bounded(&dir.join(f), load::MAX_DATA_BYTES);
    let manifest = String::from_utf8(read(FILES[0])?)
        .map_err(|_| Failure::user(format!("`{}` is not UTF-8", dir.join(FILES[0]).display())))?;
    model_file::decode(
        domain,
        &src.text,
        &manifest,
        &read(FILES[1])?,
        &read(FILES[2])?,
    )
    .map_err(|e| Failure::user(format!("`{}`: {e}", dir.display())))
}

/// The candidate pool of a pool directory (from `ivntr invent`) or of a model directory.
pub fn load_pool(
    src: &load::Source,
    domain: &Domain,
    dir: &Path,
) -> Result<ivntr_learner::pool::Pool, Failure> {
    if crate::output::holds(dir, crate::output::Kind::Pool) {
        let read = |f: &str| load::read_bounded(&dir.join(f), load::MAX_DATA_BYTES);
        let manifest = String::from_utf8(read("pool.json")?).map_err(|_| {
            Failure::user(format!(
                "`{}` is not UTF-8",
                dir.join("pool.json").display()
            ))
        })?;
        return ivntr_learner::pool_file::read(
            domain,
            &src.text,
            &manifest,
            &read("pool.safetensors")?,
        )
        .map_err(|e| Failure::user(format!("`{}`: {e}", dir.display())));
    }
    load_model(src, domain, dir).map(|m| m.pool)
}

/// `ivntr export`: the learned domain and one problem per task, init atoms from the model.
pub fn export_cmd(cmd: &ExportCmd) -> Result<(), Failure> {
    let (spec, model_dir, tasks, output) = (
        cmd.spec.as_str(),
        cmd.model.as_path(),
        cmd.tasks.as_path(),
        cmd.output.as_path(),
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let model = load_model(&src, &domain, model_dir)?;
    let text = load::read_text(tasks)?;
    let tasks = ivntr_compiler::tasks_json::parse(&domain, &text)
        .map_err(|e| Failure::user(format!("{}: {e}", tasks.display())))?;
    std::fs::create_dir_all(output)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", output.display())))?;
    crate::fail::write_atomic(
        &output.join("domain.pddl"),
        model_file::domain_pddl(&domain, &model).as_bytes(),
    )?;
    for (i, t) in tasks.iter().enumerate() {
        let name = format!("{}-learned-{i:03}", domain.name);
        let text = model_file::problem_pddl(&domain, &model, t, &name)
            .map_err(|e| Failure::user(format!("task {i}: {e}")))?;
        crate::fail::write_atomic(
            &output.join(format!("problem-{i:03}.pddl")),
            text.as_bytes(),
        )?;
    }
    eprintln!(
        "wrote {} (domain.pddl and {} problems)",
        output.display(),
        tasks.len()
    );
    Ok(())
}
