//! Checkpointed `simulate` runs (`--batch-size N`, `--resume`): the rows of every completed
//! batch are appended to `FILE.partial.csv`, flushed and synced, and `FILE.partial.json` then
//! records (atomically) the run's content hash and how many rows and bytes of it are complete.
//! A killed run leaves both; `--resume` cuts the table back to its last complete batch (a batch
//! killed while being written is dropped whole), runs only the instances after it, and at the
//! end the table is synced and renamed onto FILE: the same bytes an uninterrupted run writes.

use crate::error::Error;
use crate::run::output::csv::{ResultWriter, Rows};
use crate::run::output::digest::Running;
use crate::run::output::guard;
use crate::run::output::write_atomically;
use serde_json::{json, Value};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Where a checkpointed run keeps its table and its state.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    pub table: PathBuf,
    pub state: PathBuf,
    /// Instances a batch.
    pub batch: usize,
    /// Rows (instances) already complete in `table` (resumed), and its length in bytes there.
    pub done_rows: usize,
    pub done_bytes: u64,
    /// SHA-256 of those bytes, running on as rows are added.
    pub digest: Running,
    /// What computed the rows already there (backend, adapter, specialisation), from the
    /// checkpoint: a resumed run must be computed by the same, or its table would mix them.
    pub computed_by: Option<Value>,
}

/// What computes a run's rows, as a checkpoint records it: a table resumed on another backend,
/// adapter or specialisation would mix rows of two precisions under one metadata. The CPU
/// reference's thread count is left out (its rows do not depend on it).
pub fn computed_by(backend: &crate::run::Backend) -> Value {
    match backend {
        crate::run::Backend::Cpu => json!({
            "backend": "cpu",
            "adapter": "f64 reference",
            "specialise": "none",
        }),
        crate::run::Backend::Gpu(ctx) => json!({
            "backend": "gpu",
            "adapter": format!("{} ({} {})", ctx.info.name, ctx.info.driver, ctx.info.driver_info),
            "specialise": format!("{:?}", ctx.specialisation).to_lowercase(),
            "workgroup_size": ctx.workgroup_size,
        }),
    }
}

/// A checkpoint's file that is not as a checkpoint leaves it: an input error (exit 2), naming
/// it and saying how to start over.
fn broken(path: &Path, why: impl std::fmt::Display) -> Error {
    let (table, state) = (path.with_extension("csv"), path.with_extension("json"));
    Error::input(format!(
        "--resume: {} {why}; remove {} and {} (or run with --force instead of --resume) to start over",
        path.display(),
        table.display(),
        state.display()
    ))
}

/// What a checkpoint is of: the run's content hash and, for a shard, which one.
pub fn checkpoint_key(hash: &str, shard: Option<&crate::run::shard::ShardRecord>) -> String {
    match shard {
        Some(s) => format!("{hash}/shard-{}-of-{}", s.shard.index, s.shard.count),
        None => hash.to_string(),
    }
}

/// The largest `--batch-size`.
pub const MAX_BATCH: usize = 1 << 20;

/// `FILE.csv` → `FILE.partial.csv` and `FILE.partial.json`.
pub fn paths(out: &Path) -> (PathBuf, PathBuf) {
    (
        out.with_extension("partial.csv"),
        out.with_extension("partial.json"),
    )
}

fn nothing_to_resume(state: &Path) -> Error {
    Error::input(format!(
        "--resume: nothing to resume, {} does not exist (a checkpointed run that was stopped leaves it); run without --resume",
        state.display()
    ))
}

/// Before planning a `--resume` into `out`: a run still writing it is named first (its
/// checkpoint may not exist yet), then a missing checkpoint is refused.
pub fn check_resumable(out: &Path) -> Result<(), Error> {
    guard::lock(out, "--out")?;
    let (_, state) = paths(out);
    if std::fs::symlink_metadata(&state).is_err() {
        return Err(nothing_to_resume(&state));
    }
    Ok(())
}

/// The checkpoint of a run into `out` with content hash `hash`: fresh, or (with `resume`) the
/// one an interrupted run left, checked to be of this run.
pub fn plan(out: &Path, hash: &str, batch: usize, resume: bool) -> Result<Checkpoint, Error> {
    if !(1..=MAX_BATCH).contains(&batch) {
        return Err(Error::input(format!(
            "--batch-size = {batch} is not allowed; expected 1 ≤ instances ≤ {MAX_BATCH}"
        )));
    }
    let (table, state) = paths(out);
    let fresh = Checkpoint {
        table: table.clone(),
        state: state.clone(),
        batch,
        done_rows: 0,
        done_bytes: 0,
        digest: Running::default(),
        computed_by: None,
    };
    let saved =
        match crate::run::output::read_regular(&state, crate::run::output::MAX_METADATA_BYTES) {
            Ok(t) => Some(t),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            // A folder, a pipe or a device in its place: the user's to move.
            Err(e) => {
                return Err(Error::input(format!(
                    "the checkpoint state {} cannot be used: {e}",
                    state.display()
                )))
            }
        };
    // --force starts over: an earlier checkpoint is replaced like any earlier output.
    let saved = if guard::force() && !resume {
        None
    } else {
        saved
    };
    match (saved, resume) {
        (None, false) => {
            // The checkpoint's files are new files of this run: never an input, a link or an
            // earlier file (that only with --force).
            guard::claim(&table, "--batch-size: the checkpoint table")?;
            guard::claim(&state, "--batch-size: the checkpoint state")?;
            Ok(fresh)
        }
        (None, true) => Err(nothing_to_resume(&state)),
        (Some(_), false) => Err(Error::input(format!(
            "an interrupted run into {} left a checkpoint ({}): add --resume to continue it, or remove {} and {} to start over",
            out.display(),
            state.display(),
            state.display(),
            table.display()
        ))),
        (Some(text), true) => {
            let v: Value = serde_json::from_str(&text).map_err(|e| {
                Error::input(format!("{}: not a checkpoint: {e}", state.display()))
            })?;
            let Some(saved_hash) = v.get("content_hash").and_then(Value::as_str) else {
                return Err(broken(&state, "is not a checkpoint (no content_hash string)"));
            };
            if saved_hash != hash {
                return Err(Error::input(format!(
                    "--resume: {} is of another run (content hash {saved_hash}, this run's is {hash}): the scenario, a parameter table, the shard or the version changed; remove it and its table to start over",
                    state.display()
                )));
            }
            let count = |key: &str| {
                v.get(key).and_then(Value::as_u64).ok_or_else(|| {
                    Error::input(format!(
                        "{}: not a checkpoint: `{key}` is {} where a whole number of {key} is recorded; remove it and its table to start over",
                        state.display(),
                        v.get(key).map_or("missing".to_string(), |x| x.to_string())
                    ))
                })
            };
            let rows = count("rows")? as usize;
            let bytes = count("bytes")?;
            // The table must be a plain file of its own (not a link, not an input), as this
            // run's checkpoint left it.
            match std::fs::symlink_metadata(&table) {
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                    return Err(broken(&table, "does not exist, where its state records rows"))
                }
                Err(e) => return Err(broken(&table, e)),
                Ok(m) if !m.file_type().is_file() => {
                    return Err(broken(&table, "is not a regular file"))
                }
                Ok(_) => {}
            }
            guard::adopt(&table);
            guard::adopt(&state);
            guard::claim(&table, "--resume: the checkpoint table")?;
            guard::claim(&state, "--resume: the checkpoint state")?;
            let len = std::fs::metadata(&table).map_err(|e| broken(&table, e))?.len();
            if len < bytes {
                return Err(Error::input(format!(
                    "--resume: {} holds {len} bytes where the checkpoint records {bytes} complete; it was cut or replaced, so start over",
                    table.display()
                )));
            }
            // The complete part is the header and `rows` whole rows: as many line ends, the
            // last byte one of them (nothing at all before the header is written).
            let mut prefix = vec![0u8; bytes as usize];
            std::fs::File::open(&table)
                .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut prefix))
                .map_err(|e| broken(&table, e))?;
            let lines = prefix.iter().filter(|&&b| b == b'\n').count();
            let whole = if bytes == 0 {
                rows == 0
            } else {
                prefix.last() == Some(&b'\n') && lines == rows + 1
            };
            if !whole {
                return Err(Error::input(format!(
                    "--resume: {} records {rows} rows in the first {bytes} bytes of {}, which hold {} lines{}: the two do not belong together, so start over (remove both)",
                    state.display(),
                    table.display(),
                    lines,
                    if prefix.last().is_some_and(|&b| b != b'\n') { " and end inside a row" } else { "" }
                )));
            }
            let recorded = v
                .get("table_sha256")
                .and_then(Value::as_str)
                .ok_or_else(|| broken(&state, "records no table_sha256"))?
                .to_string();
            let mut digest = Running::default();
            digest.update(&prefix);
            let actual = digest.hex();
            if actual != recorded {
                return Err(Error::input(format!(
                    "--resume: the first {bytes} bytes of {} are not those the checkpoint recorded (SHA-256 {actual}, recorded {recorded}): the table was edited since; start over (remove {} and {})",
                    table.display(),
                    table.display(),
                    state.display()
                )));
            }
            Ok(Checkpoint {
                done_rows: rows,
                done_bytes: bytes,
                digest,
                computed_by: v.get("computed_by").cloned(),
                ..fresh
            })
        }
    }
}

fn save(
    state: &Path,
    hash: &str,
    rows: usize,
    bytes: u64,
    sha256: &str,
    by: &Value,
) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(&json!({
        "content_hash": hash,
        "rows": rows,
        "bytes": bytes,
        "table_sha256": sha256,
        "computed_by": by,
    }))
    .expect("a JSON object");
    write_atomically(state, format!("{text}\n").as_bytes())
}

/// The rows of each finished batch into the checkpoint's table, flushed and synced, then the
/// state saved.
pub struct CheckpointRows<'a> {
    rows: ResultWriter<File>,
    state: &'a Path,
    table: &'a Path,
    hash: &'a str,
    done: usize,
    bytes: u64,
    digest: Running,
    by: Value,
}

impl<'a> CheckpointRows<'a> {
    /// Opens the checkpoint's table (cut back to its complete rows when resuming; a fresh one
    /// gets the header) for rows numbered from `first`.
    pub fn open(
        cp: &'a Checkpoint,
        hash: &'a str,
        columns: &crate::run::output::csv::Columns,
        backend: &crate::run::Backend,
        first: usize,
    ) -> Result<CheckpointRows<'a>, Error> {
        let io = |e: std::io::Error| Error::io(&cp.table, e);
        let by = computed_by(backend);
        if let Some(saved) = &cp.computed_by {
            if *saved != by {
                return Err(Error::input(format!(
                    "--resume: the rows in {} were computed by {saved}, and this run would compute the rest by {by}: one table never mixes them; resume with the same --backend and --specialise, or start over",
                    cp.table.display()
                )));
            }
        } else if cp.done_bytes > 0 {
            return Err(broken(&cp.state, "does not record what computed its rows"));
        }
        let fresh = cp.done_bytes == 0;
        let file = if fresh {
            // A new file, never one that is there (checked by `plan`, replaced only with
            // --force): created exclusively, so no link is followed.
            match std::fs::remove_file(&cp.table) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(io(e)),
            }
            std::fs::OpenOptions::new()
                .create_new(true)
                .write(true)
                .open(&cp.table)
                .map_err(io)?
        } else {
            std::fs::OpenOptions::new()
                .write(true)
                .open(&cp.table)
                .map_err(io)?
        };
        file.set_len(cp.done_bytes).map_err(io)?;
        let mut file = file;
        use std::io::Seek;
        file.seek(std::io::SeekFrom::End(0)).map_err(io)?;
        let precision = backend.precision();
        let mut rows = if fresh {
            ResultWriter::new(file, columns, precision)
                .map_err(|e| Error::io(&cp.table, e.to_string()))?
        } else {
            ResultWriter::continuing(file, columns, precision)
        }
        .starting_at(first + cp.done_rows);
        let f = rows.flush().map_err(io)?;
        f.sync_data().map_err(io)?;
        let bytes = f.metadata().map_err(io)?.len();
        let mut digest = cp.digest.clone();
        digest
            .update_from_file(&cp.table, cp.done_bytes, bytes)
            .map_err(io)?;
        save(&cp.state, hash, cp.done_rows, bytes, &digest.hex(), &by)?;
        Ok(CheckpointRows {
            rows,
            state: &cp.state,
            table: &cp.table,
            hash,
            done: cp.done_rows,
            bytes,
            digest,
            by,
        })
    }

    /// Syncs the finished table (the caller moves it into place, then removes the checkpoint).
    pub fn finish(self, table: &Path) -> Result<(), Error> {
        let file = self
            .rows
            .finish()
            .map_err(|e| Error::io(table, e.to_string()))?;
        file.sync_all().map_err(|e| Error::io(table, e))
    }
}

impl Rows for CheckpointRows<'_> {
    fn write(
        &mut self,
        instances: &[crate::engine::batch::InstanceSpec],
        results: &[crate::engine::batch::InstanceResult],
    ) -> Result<(), csv::Error> {
        self.rows.write(instances, results)?;
        let f = self.rows.flush()?;
        f.sync_data()?;
        let bytes = f.metadata()?.len();
        self.digest
            .update_from_file(self.table, self.bytes, bytes)?;
        self.bytes = bytes;
        self.done += instances.len();
        save(
            self.state,
            self.hash,
            self.done,
            bytes,
            &self.digest.hex(),
            &self.by,
        )
        .map_err(|e| csv::Error::from(std::io::Error::other(e.message)))
    }
}
