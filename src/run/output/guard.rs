//! The one rule every output of a run passes before anything is written (README, "What a run
//! promises"):
//!
//! - an output is never an input of the run: compared by identity (device and inode, so through
//!   symbolic links, hard links and `..`), against every input the command registered;
//! - an output is never written through a link: a symbolic link to a regular file, or a file
//!   with more than one name (a hard link), is refused;
//! - a file the run did not create is replaced only with `--force`;
//! - every output is locked for the whole run (an advisory `flock` on a hidden `.NAME.lock`
//!   beside it, or `.frictionmap.lock` in an output folder): a second run into it is refused
//!   with the holder's PID, and a lock left by a process that died is free again (the kernel
//!   drops a dead process's locks).
//!
//! [`crate::run::output::OutputFile`], the folder preparation and the checkpoint all call
//! [`claim`]; the commands only say which files they read ([`input`]) and whether `--force` was
//! given ([`set_force`]).

use crate::error::Error;
use std::fs::File;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// What identifies a file whatever path names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Identity {
    dev: u64,
    ino: u64,
}

fn identity(m: &std::fs::Metadata) -> Identity {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Identity {
            dev: m.dev(),
            ino: m.ino(),
        }
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        Identity { dev: 0, ino: 0 }
    }
}

fn links(m: &std::fs::Metadata) -> u64 {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        m.nlink()
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        1
    }
}

#[derive(Default)]
struct State {
    force: bool,
    /// Every input of the run: the path as given (for messages) and what it is.
    inputs: Vec<(PathBuf, String, Identity)>,
    /// Outputs this run may replace: checked by [`claim`] once (an earlier run's file only
    /// under `--force`), or written by this run.
    claimed: Vec<PathBuf>,
    /// The locks this process holds: the lock file and its open handle.
    locks: Vec<(PathBuf, File)>,
}

fn state() -> std::sync::MutexGuard<'static, State> {
    static STATE: OnceLock<Mutex<State>> = OnceLock::new();
    STATE
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

/// `--force`: outputs that exist may be replaced (never an input, never through a link).
pub fn set_force(force: bool) {
    state().force = force;
}

/// Whether `--force` was given.
pub fn force() -> bool {
    state().force
}

/// Registers a file the run reads (`what` names it in messages: "the scenario"). A path that
/// does not exist is no input yet; it is refused where it is opened.
pub fn input(path: &Path, what: &str) {
    if let Ok(m) = std::fs::metadata(path) {
        if m.is_file() {
            state()
                .inputs
                .push((path.to_path_buf(), what.to_string(), identity(&m)));
        }
    }
}

/// Where a checked output goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Claimed {
    /// A regular file (new, or one this run may replace): written beside and renamed onto.
    File,
    /// A device or a pipe (`/dev/null`, `/dev/stdout`): written directly, never replaced.
    Special,
}

/// A path as the key of the claimed list: its folder resolved, so that `a/../out.csv` and
/// `out.csv` are one output.
fn key(path: &Path) -> PathBuf {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (std::fs::canonicalize(parent), path.file_name()) {
        (Ok(p), Some(n)) => p.join(n),
        _ => path.to_path_buf(),
    }
}

/// Checks that `path` may be written by this run (the rule above) and locks it. `what` names
/// it in messages (`--out`, `the metadata file`).
pub fn claim(path: &Path, what: &str) -> Result<Claimed, Error> {
    let refuse = |why: String| Error::input(format!("{what} {} {why}", path.display()));
    let k = key(path);
    let link = std::fs::symlink_metadata(path);
    let followed = std::fs::metadata(path);
    let kind = match (&link, &followed) {
        (Err(e), _) if e.kind() == std::io::ErrorKind::NotFound => Claimed::File,
        (Err(e), _) => return Err(refuse(format!("cannot be examined: {e}"))),
        (Ok(l), Ok(f)) if l.file_type().is_symlink() && !f.is_file() && !f.is_dir() => {
            // /dev/stdout and the like: a stream, nothing to replace.
            return Ok(Claimed::Special);
        }
        (Ok(l), _) if l.file_type().is_symlink() => {
            let to = std::fs::read_link(path)
                .map(|t| format!(" (to {})", t.display()))
                .unwrap_or_default();
            return Err(refuse(format!(
                "is a symbolic link{to}; outputs are never written through a link: name the file itself, or remove the link"
            )));
        }
        (Ok(l), _) if l.is_dir() => return Ok(Claimed::File),
        (Ok(l), _) if !l.is_file() => return Ok(Claimed::Special),
        (Ok(l), _) => {
            let id = identity(l);
            let st = state();
            if let Some((p, w, _)) = st.inputs.iter().find(|(_, _, i)| *i == id) {
                return Err(refuse(format!(
                    "is {w} ({}) of this run: an output never replaces an input; choose another {}",
                    p.display(),
                    if what.contains("--out-dir") {
                        "--out-dir"
                    } else {
                        "output"
                    }
                )));
            }
            if links(l) > 1 {
                return Err(refuse(format!(
                    "has {} names (hard links): replacing it would part them; remove this name first, or choose another output",
                    links(l)
                )));
            }
            if !st.force && !st.claimed.contains(&k) {
                return Err(refuse(
                    "exists (an earlier run's file); add --force to replace it, or choose another output"
                        .to_string(),
                ));
            }
            Claimed::File
        }
    };
    lock(path, what)?;
    let mut st = state();
    if !st.claimed.contains(&k) {
        st.claimed.push(k);
    }
    Ok(kind)
}

/// Marks a file this run created as its own (it may replace it again without `--force`), as a
/// checkpoint's state file is after it has been checked to be this run's.
pub fn adopt(path: &Path) {
    let k = key(path);
    let mut st = state();
    if !st.claimed.contains(&k) {
        st.claimed.push(k);
    }
}

/// The hidden lock file of an output: `.NAME.lock` beside a file, `.frictionmap.lock` in a
/// folder.
fn lock_path(path: &Path) -> PathBuf {
    if path.is_dir() {
        return path.join(".frictionmap.lock");
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    parent.join(format!(".{name}.lock"))
}

/// Locks an output (a file or a folder) until the process ends or [`release_all`]: a second
/// run into it is refused (exit 1, with the holder's PID).
pub fn lock(path: &Path, what: &str) -> Result<(), Error> {
    let lp = lock_path(path);
    let lk = key(&lp);
    if state().locks.iter().any(|(p, _)| *p == lk) {
        return Ok(());
    }
    let parent_missing = lp
        .parent()
        .is_some_and(|p| !p.as_os_str().is_empty() && !p.is_dir());
    if parent_missing {
        // The folder's own check names the problem.
        return Ok(());
    }
    let fail =
        |e: std::io::Error| Error::io(path, format!("cannot take its lock {}: {e}", lp.display()));
    for _ in 0..8 {
        if std::fs::symlink_metadata(&lp).is_ok_and(|m| !m.is_file()) {
            return Err(Error::input(format!(
                "{what} {}: its lock {} is not a regular file; remove it",
                path.display(),
                lp.display()
            )));
        }
        let mut f = match std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lp)
        {
            Ok(f) => f,
            // A folder that takes no new file (read-only, /proc): the output cannot be
            // created there either, and its own check names the reason.
            Err(_) => return Ok(()),
        };
        match f.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = f.read_to_string(&mut text);
                let holder = text.trim();
                return Err(Error::busy(format!(
                    "{what} {} is being written by another frictionmap run{}; wait for it to finish, or choose another output",
                    path.display(),
                    if holder.is_empty() {
                        String::new()
                    } else {
                        format!(" (PID {holder})")
                    }
                )));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(fail(e)),
        }
        // The holder before us may have removed the file between our open and our lock: the
        // lock is then on a name nobody else sees. Take it again on the file there now.
        let here = std::fs::metadata(&lp).map(|m| identity(&m)).ok();
        let ours = f.metadata().map(|m| identity(&m)).ok();
        if here.is_none() || here != ours {
            continue;
        }
        let _ = f.set_len(0);
        let _ = f.write_all(format!("{}\n", std::process::id()).as_bytes());
        let _ = f.flush();
        super::file::remove_on_signal(&lp);
        state().locks.push((lk, f));
        return Ok(());
    }
    Err(fail(std::io::Error::other(
        "it kept being replaced by other runs",
    )))
}

/// Removes this process's lock files and releases the locks (at the end of a command).
pub fn release_all() {
    let locks = std::mem::take(&mut state().locks);
    for (p, f) in locks {
        // Removed while still held, so no other run can take the old file meanwhile.
        let _ = std::fs::remove_file(&p);
        super::file::forget_on_signal(&p);
        drop(f);
    }
}
