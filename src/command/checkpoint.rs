//! Checkpointed `simulate` runs (`--batch-size N`, `--resume`): the rows of every completed
//! batch are appended to `FILE.partial.csv`, flushed and synced, and `FILE.partial.json` then
//! records (atomically) the run's content hash and how many rows and bytes of it are complete.
//! A killed run leaves both; `--resume` cuts the table back to its last complete batch (a batch
//! killed while being written is dropped whole), runs only the instances after it, and at the
//! end the table is synced and renamed onto FILE: the same bytes an uninterrupted run writes.

use crate::error::Error;
use crate::run::output::csv::{ResultWriter, Rows};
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
    };
    let saved =
        match crate::run::output::read_regular(&state, crate::run::output::MAX_METADATA_BYTES) {
            Ok(t) => Some(t),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(Error::io(&state, e)),
        };
    match (saved, resume) {
        (None, false) => Ok(fresh),
        (None, true) => Err(Error::input(format!(
            "--resume: nothing to resume, {} does not exist (a checkpointed run that was stopped leaves it); run without --resume",
            state.display()
        ))),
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
            let saved_hash = v.get("content_hash").and_then(Value::as_str).unwrap_or("");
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
            let len = std::fs::metadata(&table).map_err(|e| Error::io(&table, e))?.len();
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
                .map_err(|e| Error::io(&table, e))?;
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
            Ok(Checkpoint {
                done_rows: rows,
                done_bytes: bytes,
                ..fresh
            })
        }
    }
}

fn save(state: &Path, hash: &str, rows: usize, bytes: u64) -> Result<(), Error> {
    let text = serde_json::to_string_pretty(&json!({
        "content_hash": hash,
        "rows": rows,
        "bytes": bytes,
    }))
    .expect("a JSON object");
    write_atomically(state, format!("{text}\n").as_bytes())
}

/// The rows of each finished batch into the checkpoint's table, flushed and synced, then the
/// state saved.
pub struct CheckpointRows<'a> {
    rows: ResultWriter<File>,
    state: &'a Path,
    hash: &'a str,
    done: usize,
}

impl<'a> CheckpointRows<'a> {
    /// Opens the checkpoint's table (cut back to its complete rows when resuming; a fresh one
    /// gets the header) for rows numbered from `first`.
    pub fn open(
        cp: &'a Checkpoint,
        hash: &'a str,
        columns: &crate::run::output::csv::Columns,
        precision: crate::run::Precision,
        first: usize,
    ) -> Result<CheckpointRows<'a>, Error> {
        let io = |e: std::io::Error| Error::io(&cp.table, e);
        let fresh = cp.done_bytes == 0;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&cp.table)
            .map_err(io)?;
        file.set_len(cp.done_bytes).map_err(io)?;
        let mut file = file;
        use std::io::Seek;
        file.seek(std::io::SeekFrom::End(0)).map_err(io)?;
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
        save(&cp.state, hash, cp.done_rows, bytes)?;
        Ok(CheckpointRows {
            rows,
            state: &cp.state,
            hash,
            done: cp.done_rows,
        })
    }

    /// Syncs the table and moves it onto `out`; the state goes.
    pub fn finish(self, table: &Path, out: &Path) -> Result<(), Error> {
        let file = self
            .rows
            .finish()
            .map_err(|e| Error::io(table, e.to_string()))?;
        file.sync_all().map_err(|e| Error::io(table, e))?;
        drop(file);
        std::fs::rename(table, out).map_err(|e| Error::io(out, e))?;
        std::fs::remove_file(self.state).map_err(|e| Error::io(self.state, e))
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
        self.done += instances.len();
        save(self.state, self.hash, self.done, bytes)
            .map_err(|e| csv::Error::from(std::io::Error::other(e.message)))
    }
}
