//! The output folder of a run: its name from the scenario (one sanitized path component, so a
//! scenario file never chooses where files go), and the swap that makes a folder hold exactly one
//! complete run or none. A run is written into a fresh hidden folder beside the target
//! (`.NAME.partial-PID-K`), which replaces the target only once every file is written; an
//! existing target is replaced only when it holds nothing but the files a run writes.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Longest folder name derived from a scenario name (characters).
pub const MAX_NAME: usize = 64;

/// The folder name of a scenario `name`: ASCII letters, digits, `-`, `_` and `.` are kept, every
/// other character (path separators, spaces, non-ASCII) becomes `-`; leading `.` and `-` are
/// dropped (no hidden folder, no `..`, nothing that reads as an option), the result is cut to
/// [`MAX_NAME`] characters, and an empty result is `scenario`.
pub fn folder_name(name: &str) -> String {
    let kept: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '-'
            }
        })
        .collect();
    let trimmed: String = kept
        .trim_start_matches(['.', '-'])
        .chars()
        .take(MAX_NAME)
        .collect();
    if trimmed.is_empty() {
        "scenario".into()
    } else {
        trimmed
    }
}

/// Whether `name` is a file a run writes (so a folder holding only such files is a previous
/// run, which a new run may replace).
fn is_run_file(name: &str) -> bool {
    const FIXED: [&str; 11] = [
        "trajectory.csv",
        "fig2a-position.svg",
        "fig2b-link-errors.svg",
        "fig2c-angular-velocity.svg",
        "fig2d-force.svg",
        "fig3-snapshots.svg",
        "tensions.svg",
        "fig6-deflection.svg",
        "payload-path.svg",
        "payload-error.svg",
        "summary.json",
    ];
    FIXED.contains(&name)
        || name.starts_with("trajectory-") && name.ends_with(".csv")
        // The per-file temporaries of earlier versions of `quadcable sim`.
        || name.starts_with('.') && name.contains(".tmp.")
}

/// Why the output folder cannot be used.
#[derive(Debug)]
pub struct FolderError {
    /// The output folder.
    pub path: PathBuf,
    /// What went wrong.
    pub source: std::io::Error,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> FolderError + '_ {
    move |source| FolderError {
        path: path.to_path_buf(),
        source,
    }
}

/// The temporary folder a run writes into, beside its target; removed when dropped unless it
/// was published.
pub struct Staging {
    target: PathBuf,
    dir: PathBuf,
    published: bool,
}

fn hidden(target: &Path, tag: &str) -> Result<PathBuf, std::io::Error> {
    let name = target.file_name().ok_or_else(|| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the output folder has no name (it ends in `..` or is a root)",
        )
    })?;
    let mut hidden = OsString::from(".");
    hidden.push(name);
    hidden.push(format!(".{tag}-{}", std::process::id()));
    Ok(target.with_file_name(hidden))
}

impl Staging {
    /// Checks `target` (absent, or a folder holding only the files of a run), removes the
    /// leftovers of interrupted runs into it, and creates a fresh temporary folder beside it.
    pub fn new(target: &Path) -> Result<Staging, FolderError> {
        let err = io(target);
        if target.exists() {
            check_replaceable(target).map_err(&err)?;
        } else if let Some(parent) = target.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(&err)?;
        }
        remove_leftovers(target);
        let base = hidden(target, "partial").map_err(&err)?;
        for k in 0u32.. {
            let mut dir = base.clone().into_os_string();
            dir.push(format!("-{k}"));
            let dir = PathBuf::from(dir);
            match std::fs::create_dir(&dir) {
                Ok(()) => {
                    return Ok(Staging {
                        target: target.to_path_buf(),
                        dir,
                        published: false,
                    })
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && k < 1000 => {}
                Err(e) => return Err(err(e)),
            }
        }
        unreachable!("the loop returns")
    }

    /// The temporary folder files are written into.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The folder the files end up in.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Writes `bytes` to `name` in the temporary folder; returns the path the file will have
    /// in the target.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<PathBuf, FolderError> {
        std::fs::write(self.dir.join(name), bytes).map_err(io(&self.target))?;
        Ok(self.target.join(name))
    }

    /// Moves the complete run into place: an existing target is renamed aside, the temporary
    /// folder renamed to the target, then the old run removed (on failure the old run is put
    /// back).
    pub fn publish(mut self) -> Result<(), FolderError> {
        let err = io(&self.target);
        if self.target.exists() {
            // The target may have changed during the run.
            check_replaceable(&self.target).map_err(&err)?;
            let old = hidden(&self.target, "old").map_err(&err)?;
            let _ = std::fs::remove_dir_all(&old);
            std::fs::rename(&self.target, &old).map_err(&err)?;
            if let Err(e) = std::fs::rename(&self.dir, &self.target) {
                let _ = std::fs::rename(&old, &self.target);
                return Err(err(e));
            }
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&self.dir, &self.target).map_err(&err)?;
        }
        self.published = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.published {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// `Ok` when `target` is a folder holding nothing but the files of a run.
fn check_replaceable(target: &Path) -> Result<(), std::io::Error> {
    let refuse = |what: String| {
        std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            format!(
                "{what}: a run replaces a folder only when it holds nothing but the files of a \
                 run; choose a new or empty --out folder"
            ),
        )
    };
    if !target.is_dir() {
        return Err(refuse("exists and is not a folder".into()));
    }
    for entry in std::fs::read_dir(target)? {
        let entry = entry?;
        let name = entry.file_name();
        let text = name.to_string_lossy();
        if !entry.file_type()?.is_file() || !is_run_file(&text) {
            return Err(refuse(format!(
                "holds `{text}`, which a run does not write"
            )));
        }
    }
    Ok(())
}

/// Removes the temporary folders of interrupted runs into `target` (`.NAME.partial-PID-K`,
/// `.NAME.old-PID`) whose process is gone; those of running processes are left alone.
fn remove_leftovers(target: &Path) {
    let (Some(parent), Some(name)) = (target.parent(), target.file_name()) else {
        return;
    };
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let prefix = format!(".{}.", name.to_string_lossy());
    for entry in entries.flatten() {
        let file = entry.file_name();
        let file = file.to_string_lossy();
        let Some(rest) = file.strip_prefix(&prefix) else {
            continue;
        };
        let pid = rest
            .strip_prefix("partial-")
            .or_else(|| rest.strip_prefix("old-"))
            .and_then(|r| r.split('-').next())
            .and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid {
            if pid != std::process::id() && !alive(pid) {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
}

/// Whether a process `pid` exists (unix); elsewhere every process is assumed alive.
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(pid) = libc::pid_t::try_from(pid) else {
            return false;
        };
        // SAFETY: signal 0 only checks that the process exists; nothing is sent.
        let rc = unsafe { libc::kill(pid, 0) };
        rc == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}
