//! `ivntr learn`: invention, selection, operators and samplers from a demonstrations file,
//! written as a model directory; and loading one back for `--approach ivntr`.

use crate::fail::Failure;
use crate::invent::{InventArgs, read_demos, run_invention};
use crate::load;
use ivntr_compiler::ir::Domain;
use ivntr_learner::model::{LearnConfig, Model, learn};
use ivntr_learner::model_file;
use std::path::Path;

/// The files of a model directory.
const FILES: [&str; 4] = [
    "model.json",
    "classifiers.safetensors",
    "samplers.safetensors",
    "domain.pddl",
];

/// `ivntr learn`
pub fn learn_cmd(
    spec: &str,
    demos: &Path,
    output: &Path,
    reuse_pool: Option<&Path>,
    args: &InventArgs,
) -> Result<(), Failure> {
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let parsed = read_demos(&domain, demos, args.max_demos)?;
    let start = std::time::Instant::now();
    let (pool, invent_s) = match reuse_pool {
        Some(dir) => (load_model(&src, &domain, dir)?.pool, 0.0),
        None => {
            let (pool, _, s) = run_invention(&domain, &parsed, args)?;
            (pool, s)
        }
    };
    let candidates = pool.predicates.len();
    let model = learn(
        &domain,
        &parsed,
        pool,
        &LearnConfig::for_domain(&domain, args.seed),
    )
    .map_err(|e| Failure::user(format!("learning failed: {e}")))?;
    let files = model_file::encode(&domain, &model, &src.text, args.seed)
        .map_err(|e| Failure::user(format!("cannot encode the model: {e}")))?;
    write_dir(
        output,
        &[
            (FILES[0], files.manifest.as_bytes()),
            (FILES[1], &files.classifiers),
            (FILES[2], &files.samplers),
            (FILES[3], files.domain_pddl.as_bytes()),
        ],
    )?;
    let invented: Vec<&str> = model
        .predicates
        .iter()
        .filter(|p| matches!(p.0, ivntr_learner::model::Source::Invented(_)))
        .map(|p| p.1.as_str())
        .collect();
    eprintln!(
        "{}: {} of {candidates} candidates selected ({}), {} operators; invention {invent_s:.1} s, total {:.1} s → {}",
        domain.name,
        invented.len(),
        invented.join(", "),
        model.operators.len(),
        start.elapsed().as_secs_f64(),
        output.display()
    );
    Ok(())
}

/// Writes the files into a fresh sibling directory, then swaps it in, so that an interrupted
/// run leaves either the old model or the new one, never half of one.
pub(crate) fn write_dir(output: &Path, files: &[(&str, &[u8])]) -> Result<(), Failure> {
    let name = output
        .file_name()
        .ok_or_else(|| Failure::user(format!("`{}` is not a directory name", output.display())))?
        .to_string_lossy()
        .to_string();
    let parent = output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", parent.display())))?;
    let tmp = parent.join(format!(".{name}.tmp-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let fail = |e: std::io::Error, what: &Path| {
        Failure::user(format!("cannot write `{}`: {e}", what.display()))
    };
    std::fs::create_dir(&tmp).map_err(|e| fail(e, &tmp))?;
    for (f, bytes) in files {
        let p = tmp.join(f);
        std::fs::write(&p, bytes).map_err(|e| fail(e, &p))?;
    }
    if output.exists() {
        let old = parent.join(format!(".{name}.old-{}", std::process::id()));
        std::fs::rename(output, &old).map_err(|e| fail(e, output))?;
        std::fs::rename(&tmp, output).map_err(|e| fail(e, output))?;
        let _ = std::fs::remove_dir_all(&old);
    } else {
        std::fs::rename(&tmp, output).map_err(|e| fail(e, output))?;
    }
    Ok(())
}

/// Loads a model directory for `domain`, checking it was learned from this spec.
pub fn load_model(src: &load::Source, domain: &Domain, dir: &Path) -> Result<Model, Failure> {
    let read = |f: &str| {
        std::fs::read(dir.join(f))
            .map_err(|e| Failure::user(format!("cannot read `{}`: {e}", dir.join(f).display())))
    };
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

/// `ivntr export`: the learned domain and one problem per task, init atoms from the model.
pub fn export_cmd(
    spec: &str,
    model_dir: &Path,
    tasks: &Path,
    output: &Path,
) -> Result<(), Failure> {
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let model = load_model(&src, &domain, model_dir)?;
    let text = std::fs::read_to_string(tasks)
        .map_err(|e| Failure::user(format!("cannot read `{}`: {e}", tasks.display())))?;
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
