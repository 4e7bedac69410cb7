//! `ivntr baseline`: trains a Table I baseline policy from demonstrations and writes its
//! directory; and loading one back for `--approach gnn --model DIR` (a policy directory that
//! carries its model's files) or `--approach gnn --policy DIR --model MODEL`.

use crate::fail::Failure;
use crate::load;
use ivntr_compiler::ir::Domain;
use ivntr_learner::policy::Architecture;
use ivntr_learner::policy::policy_file;
use ivntr_learner::policy::training::{CloneConfig, Cloned, clone_behaviour};
use std::path::{Path, PathBuf};

/// The files of a policy directory.
const FILES: [&str; 2] = ["policy.json", "policy.safetensors"];

/// Which baseline `ivntr baseline` trains.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BaselineArg {
    /// A graph network cloned from the demonstrations (reference `gnn_nsrt_policy`).
    Gnn,
    /// A transformer encoder over the graph's tokens, cloned from the demonstrations
    /// (reference `transformer_nsrt_policy`).
    Transformer,
    /// A first-order state autoencoder's latent predicates (Asai 2019) as the global feature
    /// of a GNN cloned from the demonstrations (reference `fosae_policy`).
    Fosae,
    /// Predicates from a feature grammar (Silver et al., AAAI'23), selected and learned from
    /// as `ivntr learn` does: writes a model directory (`--approach grammar --model DIR`).
    Grammar,
}

/// The options of `ivntr baseline`.
#[derive(clap::Args, Debug)]
pub struct BaselineCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// The baseline to train.
    #[arg(long, value_enum)]
    pub approach: BaselineArg,
    /// A demonstrations file (from `ivntr demos`).
    #[arg(long)]
    pub demos: PathBuf,
    /// Output directory (replaced atomically).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Seed of the initial weights and the mini-batches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Use only the first N demonstrations of the file.
    #[arg(long)]
    pub max_demos: Option<usize>,
    /// Gradient steps (default 2000).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Graphs per mini-batch (default 128; the reference's is 512).
    #[arg(long)]
    pub batch: Option<usize>,
    /// Latent width (default: read off the domain's graphs, 128 to 512).
    #[arg(long)]
    pub hidden: Option<usize>,
    /// With `--approach gnn`, `transformer` or `fosae`: the model (from `ivntr learn`) whose
    /// dummy operators and samplers the policy shoots with; its files are copied into the
    /// output, so that `ivntr eval --approach gnn --model OUTPUT` needs nothing else.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Print the policy's manifest, with the training time, as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Replace the output directory even if it holds something other than an earlier policy.
    #[arg(long)]
    pub force: bool,
}

/// `ivntr baseline`
pub fn baseline_cmd(cmd: &BaselineCmd) -> Result<(), Failure> {
    let src = load::source(&cmd.spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    if cmd.approach == BaselineArg::Grammar {
        return grammar_cmd(cmd, &src, &domain);
    }
    crate::output::check_replaceable(&cmd.output, crate::output::Kind::Policy, cmd.force)?;
    // Checked before training, so that a wrong path costs no training time.
    let model_files = match &cmd.model {
        Some(dir) => crate::learning::model_files(&src, &domain, dir)?,
        None => Vec::new(),
    };
    let (demos, _) = crate::invent::read_demos(&domain, &cmd.demos, cmd.max_demos)?;
    let arch = match cmd.approach {
        BaselineArg::Gnn => Architecture::Gnn,
        BaselineArg::Fosae => Architecture::Fosae,
        _ => Architecture::Transformer,
    };
    let mut cfg = CloneConfig::new(arch, cmd.seed);
    if let Some(s) = cmd.steps {
        cfg.steps = s;
    }
    if let Some(b) = cmd.batch {
        cfg.batch = b.max(1);
    }
    if let Some(h) = cmd.hidden {
        if !(1..=policy_file::MAX_HIDDEN).contains(&h) {
            return Err(Failure::user(format!(
                "--hidden must be 1 to {}",
                policy_file::MAX_HIDDEN
            )));
        }
        cfg.hidden = Some(h);
    }
    let start = std::time::Instant::now();
    let cloned = clone_behaviour(&domain, &demos, &cfg)
        .map_err(|e| Failure::user(format!("training the {} failed: {e}", arch.name())))?;
    let seconds = start.elapsed().as_secs_f64();
    let files = policy_file::encode(&domain, &cloned, &src.text, cmd.seed)
        .map_err(|e| Failure::user(format!("cannot encode the policy: {e}")))?;
    write_policy(&cmd.output, &files, &model_files, cmd.force)?;
    let r = &cloned.report;
    let sae = match (&cloned.sae, &r.sae) {
        (Some(a), Some(t)) => format!(
            " and {} latent bits ({} units of {}, reconstruction loss {:.4}, {:.1}% of the bits change from one state to the next)",
            a.sizes().latent(),
            a.sizes().units,
            a.sizes().predicates,
            t.loss,
            100.0 * t.bit_changes
        ),
        _ => String::new(),
    };
    eprintln!(
        "{}: {} (L = {}{sae}) on {} examples ({} held out), {} steps; kept step {}, held-out loss {:.4}, controller accuracy {:.1}%; {seconds:.1} s → {}",
        domain.name,
        arch.name(),
        cloned.net.sizes().hidden,
        r.examples,
        r.validation,
        r.steps,
        r.best_step,
        r.loss,
        100.0 * r.controller_accuracy,
        cmd.output.display()
    );
    if cmd.json {
        print_report(&files.manifest, seconds)?;
    }
    Ok(())
}

/// `ivntr baseline --approach grammar`: the grammar's pool, then selection, operators and
/// samplers as `ivntr learn`, into a model directory.
fn grammar_cmd(cmd: &BaselineCmd, src: &load::Source, domain: &Domain) -> Result<(), Failure> {
    if cmd.steps.is_some() || cmd.batch.is_some() || cmd.hidden.is_some() {
        return Err(Failure::user(
            "--steps, --batch and --hidden size the GNN, Transformer and FOSAE; the grammar trains no network",
        ));
    }
    if cmd.model.is_some() {
        return Err(Failure::user(
            "--model names the samplers of the GNN, Transformer and FOSAE; the grammar learns its own model",
        ));
    }
    crate::output::check_replaceable(&cmd.output, crate::output::Kind::Model, cmd.force)?;
    let (demos, _) = crate::invent::read_demos(domain, &cmd.demos, cmd.max_demos)?;
    let start = std::time::Instant::now();
    let transitions = ivntr_learner::transitions::Transitions::from_demos(&demos, cmd.seed);
    let fail = |e: ivntr_learner::classifier::Error| {
        Failure::user(format!("learning from the grammar failed: {e}"))
    };
    let pool = ivntr_learner::grammar::enumerate(domain, &transitions, &Default::default())
        .map_err(fail)?;
    let candidates = pool.predicates.len();
    let cfg = ivntr_learner::model::LearnConfig::for_domain(domain, cmd.seed);
    let (model, _) =
        ivntr_learner::model::learn_reported(domain, &demos, pool, &cfg).map_err(fail)?;
    let seconds = start.elapsed().as_secs_f64();
    let files = ivntr_learner::model_file::encode(domain, &model, &src.text, cmd.seed)
        .map_err(|e| Failure::user(format!("cannot encode the model: {e}")))?;
    crate::learning::write_model(&cmd.output, &files, cmd.force)?;
    let selected: Vec<&str> = model
        .predicates
        .iter()
        .filter(|(s, _, _)| matches!(s, ivntr_learner::model::Source::Invented(_)))
        .map(|(_, n, _)| n.as_str())
        .collect();
    eprintln!(
        "{}: grammar, {candidates} candidates, selected {} [{}]; {seconds:.1} s → {}",
        domain.name,
        selected.len(),
        selected.join(", "),
        cmd.output.display()
    );
    if cmd.json {
        print_report(&files.manifest, seconds)?;
    }
    Ok(())
}

/// Writes a policy directory: the policy's files and, when given, its model's (see
/// [`crate::learning::model_files`]).
pub(crate) fn write_policy(
    output: &Path,
    files: &policy_file::PolicyFiles,
    model_files: &[(&'static str, Vec<u8>)],
    force: bool,
) -> Result<(), Failure> {
    let mut all: Vec<(&str, &[u8])> = vec![
        (FILES[0], files.manifest.as_bytes()),
        (FILES[1], &files.weights),
    ];
    all.extend(model_files.iter().map(|(n, b)| (*n, b.as_slice())));
    crate::output::replace_dir(output, &all, crate::output::Kind::Policy, force)
}

/// Whether `dir` is a policy directory that carries its model's files.
pub(crate) fn carries_model(dir: &Path) -> bool {
    crate::output::holds(dir, crate::output::Kind::Policy)
        && crate::output::holds(dir, crate::output::Kind::Model)
}

/// `--json`: the manifest as written, with the training time added.
fn print_report(manifest: &str, seconds: f64) -> Result<(), Failure> {
    let bad = |e: serde_json::Error| Failure::user(format!("cannot encode the report: {e}"));
    let mut v: serde_json::Value = serde_json::from_str(manifest).map_err(bad)?;
    if let Some(o) = v.as_object_mut() {
        o.insert("seconds".into(), serde_json::json!(seconds));
    }
    println!("{}", serde_json::to_string_pretty(&v).map_err(bad)?);
    Ok(())
}

/// Loads a policy directory for `domain`, checking it was trained from this spec and is of
/// architecture `arch`.
pub fn load_policy(
    src: &load::Source,
    domain: &Domain,
    dir: &Path,
    arch: Architecture,
) -> Result<Cloned, Failure> {
    let read = |f: &str| load::read_bounded(&dir.join(f), load::MAX_DATA_BYTES);
    let manifest = String::from_utf8(read(FILES[0])?)
        .map_err(|_| Failure::user(format!("`{}` is not UTF-8", dir.join(FILES[0]).display())))?;
    let cloned = policy_file::decode(domain, &src.text, &manifest, &read(FILES[1])?)
        .map_err(|e| Failure::user(format!("`{}`: {e}", dir.display())))?;
    let found = cloned.architecture();
    if found != arch {
        return Err(Failure::user(format!(
            "`{}` holds a {} policy, not a {} one",
            dir.display(),
            found.name(),
            arch.name()
        )));
    }
    Ok(cloned)
}
