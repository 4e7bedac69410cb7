//! How commands fail: a message for the user and the exit code it maps to.

/// A command's failure. Exit code 1 (user error); usage errors are clap's, with code 2.
#[derive(Debug)]
pub struct Failure {
    /// What to print on stderr.
    pub message: String,
    /// Whether `message` is already a rendered report (no `error:` prefix).
    pub rendered: bool,
}

impl Failure {
    /// A one-line user error.
    pub fn user(message: impl Into<String>) -> Self {
        Failure {
            message: message.into(),
            rendered: false,
        }
    }
    /// A rendered report (diagnostics).
    pub fn rendered(message: impl Into<String>) -> Self {
        Failure {
            message: message.into(),
            rendered: true,
        }
    }
}

/// Writes a file atomically: a temporary file in the same directory, then a rename, so an
/// interrupted run never leaves a half-written file behind.
pub fn write_atomic(path: &std::path::Path, contents: &[u8]) -> Result<(), Failure> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let err = |e: std::io::Error| Failure::user(format!("cannot write `{}`: {e}", path.display()));
    std::fs::write(&tmp, contents).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}
