//! Output directories that never lose work: a directory is replaced only when it is empty or
//! holds an ivntr artifact of the same kind, the new one is swapped in atomically, and an
//! interrupted command leaves no temporary files behind.
//!
//! A command writes its artifact into a hidden sibling (`.NAME.tmp-PID`), then exchanges it with
//! the old directory in one `renameat2(RENAME_EXCHANGE)` call (Linux; elsewhere two renames), so
//! the path always holds either the old artifact or the new one. SIGINT, SIGTERM and SIGHUP
//! remove the temporaries being written ([`install_signal_cleanup`]); a SIGKILL cannot be
//! caught, so the next write to the same path removes the temporaries of processes that are
//! gone.

use crate::fail::Failure;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The kinds of directory artifacts ivntr writes, recognised by their manifest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `ivntr invent`: `pool.json` with schema `ivntr.pool/…`.
    Pool,
    /// `ivntr learn`: `model.json` with schema `ivntr.model/…`.
    Model,
    /// `ivntr run`: `run.json` with schema `ivntr.run/…`.
    Run,
    /// `ivntr invent --shard`: `shard.json` with schema `ivntr.shard/…`.
    Shard,
    /// `ivntr baseline`: `policy.json` with schema `ivntr.policy/…`.
    Policy,
}

impl Kind {
    fn manifest(self) -> &'static str {
        match self {
            Kind::Pool => "pool.json",
            Kind::Model => "model.json",
            Kind::Run => "run.json",
            Kind::Shard => "shard.json",
            Kind::Policy => "policy.json",
        }
    }
    fn schema_prefix(self) -> &'static str {
        match self {
            Kind::Pool => "ivntr.pool/",
            Kind::Model => "ivntr.model/",
            Kind::Run => "ivntr.run/",
            Kind::Shard => "ivntr.shard/",
            Kind::Policy => "ivntr.policy/",
        }
    }
    fn name(self) -> &'static str {
        match self {
            Kind::Pool => "a predicate pool",
            Kind::Model => "a model",
            Kind::Run => "an `ivntr run` directory",
            Kind::Shard => "an invention shard",
            Kind::Policy => "a baseline policy",
        }
    }
}

/// Whether `dir` holds an artifact of `kind` (its manifest names the kind's schema).
pub fn holds(dir: &Path, kind: Kind) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join(kind.manifest())) else {
        return false;
    };
    serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("schema")?.as_str().map(String::from))
        .is_some_and(|s| s.starts_with(kind.schema_prefix()))
}

/// Refuses to replace `dir` unless it is missing, empty, or holds an artifact of `kind`
/// (`force` overrides).
pub fn check_replaceable(dir: &Path, kind: Kind, force: bool) -> Result<(), Failure> {
    let Ok(meta) = std::fs::symlink_metadata(dir) else {
        return Ok(());
    };
    if force {
        return Ok(());
    }
    if !meta.is_dir() {
        return Err(Failure::user(format!(
            "`{}` exists and is not a directory; choose another output or pass --force to replace it",
            dir.display()
        )));
    }
    let empty = std::fs::read_dir(dir)
        .map_err(|e| Failure::user(format!("cannot read `{}`: {e}", dir.display())))?
        .next()
        .is_none();
    // A policy directory carries its model's files too (`ivntr baseline --model`): it holds a
    // model, but replacing it with one would lose the policy.
    if kind == Kind::Model && holds(dir, Kind::Policy) {
        return Err(Failure::user(format!(
            "`{}` holds a baseline policy (with its model); it was left as it is: choose another output or pass --force to replace it",
            dir.display()
        )));
    }
    if empty || holds(dir, kind) {
        return Ok(());
    }
    Err(Failure::user(format!(
        "`{}` is not empty and does not hold {} (no {} with an `{}` schema); it was left as it is: choose another output or pass --force to replace it",
        dir.display(),
        kind.name(),
        kind.manifest(),
        kind.schema_prefix().trim_end_matches('/')
    )))
}

/// Temporaries being written, removed by the signal handler.
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn remove(path: &Path) {
    if path.is_dir() {
        let _ = std::fs::remove_dir_all(path);
    } else {
        let _ = std::fs::remove_file(path);
    }
}

/// Installs the SIGINT/SIGTERM/SIGHUP handler: remove the temporaries being written, then exit
/// with status 130. Outputs already swapped in stay; the ones being written never appear.
pub fn install_signal_cleanup() {
    let _ = ctrlc::set_handler(|| {
        // Holding the lock waits for a swap in progress to finish.
        let pending = PENDING.lock().unwrap_or_else(|p| p.into_inner());
        for p in pending.iter() {
            remove(p);
        }
        eprintln!("interrupted; the outputs being written were discarded");
        std::process::exit(130);
    });
}

/// A temporary path registered for removal on a signal; dropping it unregisters it (and removes
/// what is left there).
pub struct Temporary(PathBuf);

impl Temporary {
    /// Registers `path`.
    pub fn new(path: PathBuf) -> Self {
        PENDING
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(path.clone());
        Temporary(path)
    }
    /// The path.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        let mut pending = PENDING.lock().unwrap_or_else(|p| p.into_inner());
        pending.retain(|p| *p != self.0);
        remove(&self.0);
    }
}

/// Runs `f` with the signal handler held off, so that a swap completes before an exit.
fn uninterrupted<T>(f: impl FnOnce() -> T) -> T {
    let _guard = PENDING.lock().unwrap_or_else(|p| p.into_inner());
    f()
}

/// The hidden temporary sibling of `path` for this process: `.NAME.tmp-PID`.
pub fn temporary_sibling(path: &Path) -> Result<PathBuf, Failure> {
    let name = path
        .file_name()
        .ok_or_else(|| Failure::user(format!("`{}` has no file name", path.display())))?
        .to_string_lossy()
        .to_string();
    Ok(parent_of(path).join(format!(".{name}.tmp-{}", std::process::id())))
}

fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Removes the temporaries of `path` left by processes that no longer run (a SIGKILL).
pub fn remove_stale_temporaries(path: &Path) {
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().to_string()) else {
        return;
    };
    let prefix = format!(".{name}.tmp-");
    let Ok(entries) = std::fs::read_dir(parent_of(path)) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().to_string();
        let Some(pid) = file
            .strip_prefix(&prefix)
            .and_then(|p| p.parse::<u32>().ok())
        else {
            continue;
        };
        if pid != std::process::id() && !process_alive(pid) {
            remove(&e.path());
        }
    }
}

#[cfg(target_os = "linux")]
fn process_alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

#[cfg(not(target_os = "linux"))]
fn process_alive(_pid: u32) -> bool {
    // Without /proc we cannot tell; keep the temporary.
    true
}

/// Exchanges two existing paths atomically where the OS can (Linux `RENAME_EXCHANGE`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let ca = CString::new(a.as_os_str().as_bytes())?;
    let cb = CString::new(b.as_os_str().as_bytes())?;
    // SAFETY: both are valid NUL-terminated paths; renameat2 reads them and nothing else.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

/// Writes `files` as the directory `output`, replacing an earlier artifact of `kind` there
/// atomically (see the module docs); refuses a foreign directory unless `force`.
pub fn replace_dir(
    output: &Path,
    files: &[(&str, &[u8])],
    kind: Kind,
    force: bool,
) -> Result<(), Failure> {
    check_replaceable(output, kind, force)?;
    let parent = parent_of(output);
    std::fs::create_dir_all(parent)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", parent.display())))?;
    remove_stale_temporaries(output);
    let tmp = Temporary::new(temporary_sibling(output)?);
    remove(tmp.path());
    let fail = |e: std::io::Error, what: &Path| {
        Failure::user(format!("cannot write `{}`: {e}", what.display()))
    };
    std::fs::create_dir(tmp.path()).map_err(|e| fail(e, tmp.path()))?;
    for (f, bytes) in files {
        let p = tmp.path().join(f);
        write_synced(&p, bytes).map_err(|e| fail(e, &p))?;
    }
    uninterrupted(|| -> Result<(), Failure> {
        if std::fs::symlink_metadata(output).is_ok() {
            if exchange(tmp.path(), output).is_err() {
                // Not atomic: the old directory is moved aside first.
                let old = parent.join(format!(
                    ".{}.old-{}",
                    output.file_name().unwrap_or_default().to_string_lossy(),
                    std::process::id()
                ));
                std::fs::rename(output, &old).map_err(|e| fail(e, output))?;
                std::fs::rename(tmp.path(), output).map_err(|e| fail(e, output))?;
                remove(&old);
            }
            // After an exchange the temporary holds the old artifact; dropping it removes it.
        } else {
            std::fs::rename(tmp.path(), output).map_err(|e| fail(e, output))?;
        }
        Ok(())
    })
}

/// Writes a file and flushes it to disk before it is renamed into place.
fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}
