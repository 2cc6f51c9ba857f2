//! Output files. A regular file is written to a temporary file beside its target, synced and
//! renamed onto it at the end, so that a refused, failed or interrupted run never leaves a
//! half-written result; a special file (`/dev/null`, a FIFO) is written directly, never
//! replaced. The target is checked and the temporary file created before any work starts, so a
//! bad path is an input error (exit 2) that costs nothing. SIGINT, SIGTERM and SIGHUP remove
//! the temporary files; those a SIGKILL leaves behind are removed by the next run that writes
//! the same name, once their process is gone.

use crate::error::Error;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use tempfile::NamedTempFile;

/// An output file being written.
pub struct OutputFile {
    /// As the user wrote it (for messages).
    shown: PathBuf,
    /// Where it ends up (symbolic links resolved).
    target: PathBuf,
    /// Taken by [`OutputFile::commit`].
    sink: Option<Sink>,
}

enum Sink {
    Temp(NamedTempFile),
    Direct(File),
}

fn refused(what: &str, path: &Path, problem: impl std::fmt::Display) -> Error {
    Error::input(format!("{what} {} {problem}", path.display()))
}

/// Whether two paths name one existing file (an output that does not exist yet replaces no
/// input): the check that no output is written over an input.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

impl OutputFile {
    /// Checks `path` and opens the file that will become it. `what` names the path in messages
    /// (`--out`, `the metadata file`).
    pub fn create(path: &Path, what: &str) -> Result<OutputFile, Error> {
        // `out.csv/` names a folder; Path would quietly drop the slash.
        if path
            .as_os_str()
            .to_string_lossy()
            .ends_with(std::path::MAIN_SEPARATOR)
        {
            return Err(refused(
                what,
                path,
                "ends in a path separator, so it names a folder; give the name of a file",
            ));
        }
        let name = match path.file_name() {
            Some(n) => n.to_string_lossy().into_owned(),
            None => return Err(refused(what, path, "is not a file name")),
        };
        // The one rule of outputs: never an input, never through a link, an earlier run's
        // file only with --force, locked while this run writes it.
        let claimed = super::guard::claim(path, what)?;
        match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => {
                return Err(refused(
                    what,
                    path,
                    "is a folder; give the name of a file to write",
                ))
            }
            _ if claimed == super::guard::Claimed::Special => {
                // A device, FIFO or socket: write to it, never rename over it.
                let file = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .map_err(|e| {
                        refused(what, path, format!("cannot be written: {}", short(&e)))
                    })?;
                return Ok(OutputFile {
                    shown: path.to_path_buf(),
                    target: path.to_path_buf(),
                    sink: Some(Sink::Direct(file)),
                });
            }
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(refused(
                    what,
                    path,
                    format!("cannot be written: {}", short(&e)),
                ))
            }
        }
        let target = path.to_path_buf();
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !parent.is_dir() {
            let problem = if parent.exists() {
                format!("cannot be created: {} is not a folder", parent.display())
            } else {
                format!(
                    "cannot be created: the folder {} does not exist",
                    parent.display()
                )
            };
            return Err(refused(what, path, problem));
        }
        remove_stale(&parent, &name);
        let prefix = format!(".{name}.partial-{}-", std::process::id());
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix);
        // The target's extension last: a picture library picks its format by it.
        let suffix = target
            .extension()
            .map(|e| format!(".{}", e.to_string_lossy()))
            .unwrap_or_default();
        builder.suffix(&suffix);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // As `File::create`: the process's umask decides.
            builder.permissions(std::fs::Permissions::from_mode(0o666));
        }
        let mut temp = builder.tempfile_in(&parent).map_err(|e| {
            refused(
                what,
                path,
                format!("cannot be created in {}: {}", parent.display(), short(&e)),
            )
        })?;
        // A probe write: a full disk or a quota is found now, before the computing, not when
        // the first rows are written.
        // A full disk is the machine's state, not the input's: exit 1, as any write failure.
        probe(temp.as_file_mut()).map_err(|e| {
            Error::io(
                path,
                format!("cannot be written in {}: {}", parent.display(), short(&e)),
            )
        })?;
        pending().register(temp.path());
        Ok(OutputFile {
            shown: path.to_path_buf(),
            target,
            sink: Some(Sink::Temp(temp)),
        })
    }

    /// False when the target is a special file written directly (no sidecar belongs there).
    pub fn is_regular(&self) -> bool {
        matches!(self.sink, Some(Sink::Temp(_)))
    }

    /// The path as given.
    pub fn path(&self) -> &Path {
        &self.shown
    }

    /// The file to write to.
    pub fn file(&mut self) -> &mut File {
        match self.sink.as_mut().expect("not committed") {
            Sink::Temp(t) => t.as_file_mut(),
            Sink::Direct(f) => f,
        }
    }

    /// Flushes and syncs the temporary file (a failure leaves the target untouched).
    pub fn sync(&mut self) -> Result<(), Error> {
        let shown = self.shown.clone();
        let f = self.file();
        f.flush().map_err(|e| Error::io(&shown, e))?;
        f.sync_all().map_err(|e| Error::io(&shown, e))
    }

    /// The temporary file that becomes the output (a picture drawn by a library that opens
    /// files by name), or `None` for a special file written directly.
    pub fn temp_path(&self) -> Option<&Path> {
        match self.sink.as_ref()? {
            Sink::Temp(t) => Some(t.path()),
            Sink::Direct(_) => None,
        }
    }

    /// Flushes, syncs and moves the file into place.
    pub fn commit(mut self) -> Result<(), Error> {
        let io = |e: std::io::Error| Error::io(&self.shown, e);
        match self.sink.take().expect("committed once") {
            Sink::Direct(mut f) => f.flush().map_err(io),
            Sink::Temp(mut t) => {
                t.as_file_mut().flush().map_err(io)?;
                t.as_file().sync_all().map_err(io)?;
                let temp_path = t.path().to_path_buf();
                // Something else may have appeared there meanwhile: never rename over it.
                if let Ok(m) = std::fs::symlink_metadata(&self.target) {
                    if !m.is_file() {
                        pending().unregister(&temp_path);
                        return Err(Error::io(
                            &self.shown,
                            "is no longer a regular file; the results were not written",
                        ));
                    }
                }
                let result = t.persist(&self.target);
                pending().unregister(&temp_path);
                result
                    .map(|_| ())
                    .map_err(|e| Error::io(&self.shown, e.error))
            }
        }
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if let Some(Sink::Temp(t)) = &self.sink {
            // `NamedTempFile` removes the file itself.
            pending().unregister(t.path());
        }
    }
}

/// Writes and syncs 64 KiB into a new, empty file and empties it again.
fn probe(f: &mut File) -> std::io::Result<()> {
    use std::io::{Seek, SeekFrom};
    f.write_all(&[0u8; 1 << 16])?;
    f.sync_data()?;
    f.set_len(0)?;
    f.seek(SeekFrom::Start(0))?;
    Ok(())
}

/// Writes `bytes` to `path` (through a temporary file when it is a regular file).
/// Largest metadata or checkpoint file read: far above any the tool writes.
pub const MAX_METADATA_BYTES: u64 = 64 << 20;

/// The text of a regular file of at most `limit` bytes: a device, a pipe or a folder in its
/// place (which could block or never end) is an error, as is a larger file; a missing file is
/// `NotFound` as with `std::fs::read_to_string`.
pub fn read_regular(path: &Path, limit: u64) -> std::io::Result<String> {
    let m = std::fs::metadata(path)?;
    if !m.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a device, a pipe or a folder)",
        ));
    }
    if m.len() > limit {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} bytes, more than the {limit} such a file can hold",
                m.len()
            ),
        ));
    }
    std::fs::read_to_string(path)
}

/// A table and its metadata (with the table's SHA-256 and length added to it) as one change: both are written to temporary files beside their
/// targets and synced first, then renamed into place, the table first. Whatever fails, the
/// previous pair (or nothing) is left as it was: a failure before the renames touches
/// neither; where the metadata cannot be renamed after the table was, the previous table is
/// put back from a link kept until then (or the new one removed, where there was none), and
/// the error names the file.
pub fn write_pair(table: &Path, bytes: &[u8], meta: &Path, meta_bytes: &[u8]) -> Result<(), Error> {
    let mut t = OutputFile::create(table, "output file")?;
    let mut m = OutputFile::create(meta, "output file")?;
    t.file().write_all(bytes).map_err(|e| Error::io(table, e))?;
    let meta_bytes = super::digest::with_table_digest(
        meta_bytes,
        &super::digest::sha256_hex(bytes),
        bytes.len() as u64,
    );
    m.file()
        .write_all(&meta_bytes)
        .map_err(|e| Error::io(meta, e))?;
    commit_together(vec![t, m])
}

/// Moves several outputs into place as one change (a table, its metadata and its sidecars):
/// every file is synced before any is renamed, and the previous file at each target is kept
/// under a second name (a hard link) until all are in place. If one rename fails, those done
/// are undone (the previous file put back, or the new one removed where there was none), so
/// the previous set is left as it was, and the error names the file.
pub fn commit_together(mut files: Vec<OutputFile>) -> Result<(), Error> {
    for f in files.iter_mut() {
        f.sync()?;
    }
    let previous: Vec<Option<PathBuf>> = files
        .iter()
        .map(|f| {
            if !f.is_regular() || !f.target.is_file() {
                return None;
            }
            let backup = f.target.with_file_name(format!(
                ".{}.previous-{}",
                f.target.file_name().unwrap_or_default().to_string_lossy(),
                std::process::id()
            ));
            let _ = std::fs::remove_file(&backup);
            std::fs::hard_link(&f.target, &backup).ok()?;
            remove_on_signal(&backup);
            Some(backup)
        })
        .collect();
    let targets: Vec<(PathBuf, bool)> = files
        .iter()
        .map(|f| (f.target.clone(), f.is_regular()))
        .collect();
    let forget = |previous: &[Option<PathBuf>]| {
        for b in previous.iter().flatten() {
            let _ = std::fs::remove_file(b);
            forget_on_signal(b);
        }
    };
    for (i, f) in files.into_iter().enumerate() {
        if let Err(e) = f.commit() {
            for (j, (target, regular)) in targets.iter().enumerate().take(i) {
                if !regular {
                    continue;
                }
                match &previous[j] {
                    Some(b) => {
                        let _ = std::fs::rename(b, target);
                    }
                    None => {
                        let _ = std::fs::remove_file(target);
                    }
                }
            }
            forget(&previous);
            return Err(e);
        }
    }
    forget(&previous);
    Ok(())
}

/// Writes `bytes` to `path` (through a temporary file when it is a regular file).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let mut out = OutputFile::create(path, "output file")?;
    out.file()
        .write_all(bytes)
        .map_err(|e| Error::io(path, e))?;
    out.commit()
}

/// Checks an output folder (`--out-dir`), creates it if it is missing and locks it for the run
/// (a second run into it is refused while this one goes on).
pub fn prepare_dir(dir: &Path, what: &str) -> Result<(), Error> {
    match std::fs::symlink_metadata(dir) {
        Ok(m) if m.file_type().is_symlink() && dir.is_dir() => {}
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(refused(what, dir, "is a file, not a folder")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => std::fs::create_dir_all(dir)
            .map_err(|e| refused(what, dir, format!("cannot be created: {}", short(&e))))?,
        Err(e) => return Err(refused(what, dir, short(&e))),
    }
    // A folder that exists may still refuse files (/proc/self, a read-only mount): find out
    // now, before anything runs, with a file that is removed at once.
    tempfile::Builder::new()
        .prefix(".frictionmap-probe-")
        .tempfile_in(dir)
        .map(drop)
        .map_err(|e| refused(what, dir, format!("cannot hold new files: {}", short(&e))))?;
    super::guard::lock(dir, what)
}

/// Checks, before anything runs, the files a command will write into its `--out-dir`
/// ([`super::guard::claim`]: none an input, none through a link, none an earlier run's
/// without `--force`), and locks them.
pub fn claim_in_dir(dir: &Path, names: &[impl AsRef<str>]) -> Result<(), Error> {
    let names: Vec<&str> = names.iter().map(|n| n.as_ref()).collect();
    for name in names {
        let p = dir.join(name);
        if p.is_dir() {
            return Err(Error::input(format!(
                "--out-dir {}: {name} there is a folder, where this command writes a file of that name",
                dir.display()
            )));
        }
        super::guard::claim(&p, &format!("--out-dir {}: its", dir.display()))?;
    }
    Ok(())
}

/// Removes `dir` if it is empty and did not exist before (`existed`): a refused or failed study
/// leaves no folder it created behind.
pub fn remove_if_new_and_empty(dir: &Path, existed: bool) {
    if !existed {
        super::guard::release_all();
        // Fails, harmlessly, where the folder holds anything.
        let _ = std::fs::remove_dir(dir);
    }
}

/// An I/O error without the temporary path that `tempfile` appends.
fn short(e: &std::io::Error) -> String {
    let s = e.to_string();
    match s.find(" at path ") {
        Some(i) => s[..i].to_string(),
        None => s,
    }
}

/// Removes `.NAME.partial-PID…` (temporary) and `.NAME.previous-PID` (kept while a set of
/// outputs is replaced) files in `dir` whose process no longer runs.
fn remove_stale(dir: &Path, name: &str) {
    for kind in ["partial", "previous"] {
        remove_stale_of(dir, &format!(".{name}.{kind}-"));
    }
}

fn remove_stale_of(dir: &Path, prefix: &str) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let file = file.to_string_lossy();
        let Some(rest) = file.strip_prefix(prefix) else {
            continue;
        };
        let digits: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
        if let Ok(pid) = digits.parse::<u32>() {
            if pid != std::process::id() && !process_alive(pid) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}

/// Whether a process runs (where this cannot be known, it is assumed to run). A killed process
/// that nobody has reaped yet (a zombie, state Z or X in /proc/PID/stat, as under a container's
/// init that does not reap) writes nothing more: it counts as gone.
fn process_alive(pid: u32) -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    match std::fs::read_to_string(Path::new("/proc").join(pid.to_string()).join("stat")) {
        Ok(stat) => {
            // "PID (COMMAND) STATE …": the command may hold spaces and parentheses.
            let state = stat
                .rsplit_once(") ")
                .and_then(|(_, rest)| rest.chars().next());
            !matches!(state, Some('Z') | Some('X'))
        }
        Err(_) => Path::new("/proc").join(pid.to_string()).exists(),
    }
}

/// Removes `path` (a file or a folder of this process's own) if a termination signal arrives
/// before [`forget_on_signal`]. Starts the thread that waits for the signals.
pub fn remove_on_signal(path: &Path) {
    pending().register(path);
}

/// Undoes [`remove_on_signal`].
pub fn forget_on_signal(path: &Path) {
    pending().unregister(path);
}

/// The temporary files of this process, removed when a termination signal arrives.
struct Pending(Mutex<Vec<PathBuf>>);

impl Pending {
    fn register(&self, p: &Path) {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push(p.to_path_buf());
    }
    fn unregister(&self, p: &Path) {
        self.0
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .retain(|q| q != p);
    }
}

fn pending() -> &'static Pending {
    static PENDING: OnceLock<Pending> = OnceLock::new();
    PENDING.get_or_init(|| {
        install_signal_cleanup();
        Pending(Mutex::new(Vec::new()))
    })
}

#[cfg(unix)]
fn install_signal_cleanup() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            for p in pending().0.lock().unwrap_or_else(|e| e.into_inner()).iter() {
                if p.is_dir() {
                    let _ = std::fs::remove_dir_all(p);
                } else {
                    let _ = std::fs::remove_file(p);
                }
            }
            let _ = std::io::Write::write_all(
                &mut std::io::stderr(),
                format!(
                    "\ninterrupted by signal {sig}: no output was replaced and the temporary files are removed (a `simulate` run with --batch-size continues from its last batch with --resume)\n"
                )
                .as_bytes(),
            );
            // Die of the signal as if it had not been caught.
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            std::process::exit(128 + sig);
        }
    });
}

#[cfg(not(unix))]
fn install_signal_cleanup() {}

#[cfg(test)]
mod commit_tests {
    use super::*;

    #[test]
    fn a_set_whose_last_rename_fails_leaves_the_previous_files() {
        let dir = std::env::temp_dir().join(format!("frictionmap-commit-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let (table, meta, side) = (
            dir.join("t.csv"),
            dir.join("t.meta.json"),
            dir.join("s.csv"),
        );
        std::fs::write(&table, "old table\n").unwrap();
        std::fs::write(&meta, "old meta\n").unwrap();
        for p in [&table, &meta] {
            crate::run::output::guard::adopt(p);
        }
        let mut files = Vec::new();
        for (p, text) in [
            (&table, "new table\n"),
            (&side, "new side\n"),
            (&meta, "new meta\n"),
        ] {
            let mut f = OutputFile::create(p, "test output").unwrap();
            f.file().write_all(text.as_bytes()).unwrap();
            files.push(f);
        }
        // The metadata's target turns into a folder before the set moves: its rename fails
        // after the table's and the side file's are done.
        std::fs::remove_file(&meta).unwrap();
        std::fs::create_dir(&meta).unwrap();
        let e = commit_together(files).unwrap_err();
        assert!(e.message.contains("t.meta.json"), "{}", e.message);
        assert_eq!(std::fs::read_to_string(&table).unwrap(), "old table\n");
        assert!(!side.exists(), "a file new to the set is removed again");
        // Nothing hidden is left beside them.
        let hidden: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.') && !n.ends_with(".lock"))
            .collect();
        assert!(hidden.is_empty(), "{hidden:?}");
        // And without the fault the set moves whole.
        std::fs::remove_dir(&meta).unwrap();
        let mut files = Vec::new();
        for (p, text) in [(&table, "new table\n"), (&meta, "new meta\n")] {
            let mut f = OutputFile::create(p, "test output").unwrap();
            f.file().write_all(text.as_bytes()).unwrap();
            files.push(f);
        }
        commit_together(files).unwrap();
        assert_eq!(std::fs::read_to_string(&table).unwrap(), "new table\n");
        assert_eq!(std::fs::read_to_string(&meta).unwrap(), "new meta\n");
        crate::run::output::guard::release_all();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
