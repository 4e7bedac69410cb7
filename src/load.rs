//! Finding, reading and compiling the spec a command names.

use crate::fail::Failure;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::{Diagnostic, Style, compile, render};
use std::io::IsTerminal;
use std::path::Path;

/// A spec's text and where it came from.
pub struct Source {
    /// Name shown in diagnostics.
    pub file: String,
    /// The text.
    pub text: String,
}

/// Resolves SPEC: a path to an `.ivn` file, or the name of a bundled domain.
pub fn source(spec: &str) -> Result<Source, Failure> {
    let path = Path::new(spec);
    // A directory that shares a bundled domain's name (`-o satellites` of an earlier run) does
    // not hide the domain; any other existing path is read, and a directory is an error there.
    if path.is_file() || (path.exists() && ivntr_domains::find(spec).is_none()) {
        let bytes = read_bounded(path, MAX_SPEC_BYTES)?;
        let text = String::from_utf8(bytes).map_err(|e| {
            Failure::user(format!(
                "`{spec}` is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ))
        })?;
        return Ok(Source {
            file: spec.to_string(),
            text,
        });
    }
    if let Some(b) = ivntr_domains::find(spec) {
        return Ok(Source {
            file: b.file.to_string(),
            text: b.source.to_string(),
        });
    }
    let names: Vec<&str> = ivntr_domains::BUNDLED.iter().map(|b| b.name).collect();
    let hint = ivntr_compiler::diagnostic::did_you_mean(spec, names.iter().copied())
        .unwrap_or_else(|| format!("bundled domains: {}", names.join(", ")));
    Err(Failure::user(format!(
        "`{spec}` is neither a file nor a bundled domain; {hint}"
    )))
}

/// The largest data file (tasks, demonstrations) a command reads: 1 GiB. Parsing needs a few
/// times the file's size in memory; past this a command stops with a message instead of
/// running the machine out of memory.
pub const MAX_DATA_BYTES: u64 = 1 << 30;

/// The largest spec file read (the parser itself stops at 256 KiB, with a diagnostic).
pub const MAX_SPEC_BYTES: u64 = 64 << 20;

/// Reads a file of at most `max` bytes; a larger one is a clear error, read no further than
/// `max + 1` bytes (so a pipe or a growing file cannot exhaust memory either).
pub fn read_bounded(path: &Path, max: u64) -> Result<Vec<u8>, Failure> {
    use std::io::Read;
    let too_big = |n: String| {
        Failure::user(format!(
            "`{}` is {n}; ivntr reads files of at most {} MiB",
            path.display(),
            max >> 20
        ))
    };
    let file = std::fs::File::open(path)
        .map_err(|e| Failure::user(format!("cannot read `{}`: {e}", path.display())))?;
    if let Ok(m) = file.metadata()
        && m.is_file()
        && m.len() > max
    {
        return Err(too_big(format!("{} MiB", m.len() >> 20)));
    }
    let mut bytes = Vec::new();
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Failure::user(format!("cannot read `{}`: {e}", path.display())))?;
    if bytes.len() as u64 > max {
        return Err(too_big("larger than that".into()));
    }
    Ok(bytes)
}

/// Reads a UTF-8 data file of at most [`MAX_DATA_BYTES`].
pub fn read_text(path: &Path) -> Result<String, Failure> {
    String::from_utf8(read_bounded(path, MAX_DATA_BYTES)?)
        .map_err(|_| Failure::user(format!("`{}` is not UTF-8 text", path.display())))
}

/// How to draw diagnostics on stderr.
pub fn style() -> Style {
    if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        Style::Color
    } else {
        Style::Plain
    }
}

/// Compiles a source; prints warnings; fails with the rendered errors.
pub fn domain(src: &Source) -> Result<(Domain, Vec<Diagnostic>), Failure> {
    let out = compile(&src.text, &ivntr_domains::natives());
    let warnings: Vec<Diagnostic> = out
        .diagnostics
        .iter()
        .filter(|d| !d.is_error())
        .cloned()
        .collect();
    match out.domain {
        Some(d) => Ok((d, warnings)),
        None => {
            let errors = out.diagnostics.iter().filter(|d| d.is_error()).count();
            let text = render(&out.diagnostics, &src.file, &src.text, style());
            Err(Failure::rendered(format!(
                "{text}\n{}: {errors} error{} in {}",
                "error",
                if errors == 1 { "" } else { "s" },
                src.file
            )))
        }
    }
}

/// Compiles and prints any warnings to stderr.
pub fn domain_quiet_warnings(src: &Source) -> Result<Domain, Failure> {
    let (d, warnings) = domain(src)?;
    if !warnings.is_empty() {
        eprint!("{}", render(&warnings, &src.file, &src.text, style()));
    }
    Ok(d)
}

/// The robot file for SPEC, if there is one: `file` when given; else the bundled domain's own;
/// else the spec's path with the extension `.robot`, when that file exists.
pub fn robot_source(spec: &str, file: Option<&Path>) -> Result<Option<Source>, Failure> {
    if let Some(p) = file {
        return Ok(Some(Source {
            file: p.display().to_string(),
            text: read_text(p)?,
        }));
    }
    if let Some(b) = ivntr_domains::find(spec).filter(|_| !Path::new(spec).is_file()) {
        return Ok(b.robot.map(|text| Source {
            file: format!("robots/{}.robot", b.name),
            text: text.to_string(),
        }));
    }
    let p = Path::new(spec).with_extension("robot");
    if !p.is_file() {
        return Ok(None);
    }
    Ok(Some(Source {
        file: p.display().to_string(),
        text: read_text(&p)?,
    }))
}

/// The robot file for SPEC ([`robot_source`]), compiled against `domain`; a missing file and
/// errors are failures (rendered), warnings are printed.
pub fn robot(
    spec: &str,
    file: Option<&Path>,
    domain: &Domain,
) -> Result<(Source, ivntr_compiler::robot::Robot), Failure> {
    let Some(src) = robot_source(spec, file)? else {
        return Err(Failure::user(format!(
            "`{spec}` has no robot file (`{}` does not exist); give one with --robot-file (docs/robot.md)",
            Path::new(spec).with_extension("robot").display()
        )));
    };
    let compiled = ivntr_compiler::robot::compile_robot(&src.text, domain);
    let (errors, warnings): (Vec<_>, Vec<_>) =
        compiled.diagnostics.into_iter().partition(|d| d.is_error());
    if !warnings.is_empty() {
        eprint!("{}", render(&warnings, &src.file, &src.text, style()));
    }
    match compiled.robot {
        Some(r) if errors.is_empty() => Ok((src, r)),
        _ => Err(Failure::rendered(render(
            &errors,
            &src.file,
            &src.text,
            style(),
        ))),
    }
}
