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
/// interrupted run never leaves a half-written file behind. A path that exists and is not a
/// regular file (`/dev/stdout`, a pipe, a symlink to one) is written in place: renaming over it
/// would replace the device or link itself.
pub fn write_atomic(path: &std::path::Path, contents: &[u8]) -> Result<(), Failure> {
    let err = |e: std::io::Error| Failure::user(format!("cannot write `{}`: {e}", path.display()));
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file())
        || std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink())
    {
        return std::fs::write(path, contents).map_err(err);
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp =
        crate::output::Temporary::new(dir.join(format!(".{name}.tmp-{}", std::process::id())));
    std::fs::write(tmp.path(), contents).map_err(err)?;
    std::fs::rename(tmp.path(), path).map_err(err)
}
