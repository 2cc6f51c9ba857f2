//! The files of a sharded study: a shard's table with its metadata (the shard record and the
//! study's content hash), and the checks that a table given to `--from-samples` is this
//! study's and complete.

use crate::error::Error;
use crate::run::output::meta::metadata_path;
use crate::run::shard::Shard;
use serde_json::{json, Map, Value};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Where a study's shard sits: the rows (points) of the whole study it holds.
pub fn shard_record(shard: Shard, rows: &Range<usize>, total: usize) -> Value {
    json!({
        "index": shard.index,
        "count": shard.count,
        "first_row": rows.start,
        "end_row": rows.end,
        "total_rows": total,
    })
}

/// A table given to `--from-samples`, read with its metadata: FILE.meta.json beside it, or
/// (an unsharded study's table) `fallback_meta` in its folder. Refused, naming the file, if
/// the metadata is missing, says it is one shard, or carries another study's content hash.
pub struct SampleTable {
    pub text: String,
    pub meta: Map<String, Value>,
    pub meta_path: PathBuf,
}

pub fn read_sample_table(
    file: &Path,
    fallback_meta: &str,
    content_hash: &str,
) -> Result<SampleTable, Error> {
    if std::fs::metadata(file).is_ok_and(|m| !m.is_file()) {
        return Err(Error::input(format!(
            "--from-samples {}: not a regular file; give the table that merge or an earlier run wrote",
            file.display()
        )));
    }
    let beside = metadata_path(file);
    let fallback = file.with_file_name(fallback_meta);
    if !beside.exists() && !fallback.exists() && file.exists() {
        return Err(Error::input(format!(
            "--from-samples {}: neither {} nor {} exists; its metadata is needed to check that it is this study's",
            file.display(),
            beside.display(),
            fallback.display()
        )));
    }
    let meta_path = if beside.exists() { beside } else { fallback };
    let bytes = std::fs::read(file).map_err(|e| Error::io(file, e).context("--from-samples"))?;
    let meta_text =
        crate::run::output::read_regular(&meta_path, crate::run::output::MAX_METADATA_BYTES)
            .map_err(|e| {
                Error::io(&meta_path, e).context(format!(
            "--from-samples {}: its metadata file is needed to check that it is this study's",
            file.display()
        ))
            })?;
    let meta: Map<String, Value> = serde_json::from_str(&meta_text)
        .map_err(|e| Error::input(format!("{}: not a metadata file: {e}", meta_path.display())))?;
    if let Some(s) = meta.get("shard") {
        return Err(Error::input(format!(
            "--from-samples {}: this is shard {} of {} only; join the shards first with `frictionmap merge DIR… --out FILE` and give the merged table",
            file.display(),
            s.get("index").unwrap_or(&Value::Null),
            s.get("count").unwrap_or(&Value::Null)
        )));
    }
    match meta.get("content_hash").and_then(Value::as_str) {
        Some(h) if h == content_hash => {}
        Some(h) => {
            return Err(Error::input(format!(
                "--from-samples {}: it comes from another study (content hash {h}, this one's {content_hash}): a different scenario, objective, design settings, step or version",
                file.display()
            )))
        }
        None => {
            return Err(Error::input(format!(
                "--from-samples {}: {} has no content_hash, so it cannot be checked against this study",
                file.display(),
                meta_path.display()
            )))
        }
    }
    crate::run::output::digest::verify_table(
        &format!("--from-samples {}", file.display()),
        &bytes,
        &meta,
        &meta_path,
    )?;
    let text = String::from_utf8(bytes).map_err(|_| {
        Error::input(format!(
            "--from-samples {}: not UTF-8 text, so not a table frictionmap wrote",
            file.display()
        ))
    })?;
    Ok(SampleTable {
        text,
        meta,
        meta_path,
    })
}

/// What the sample table's metadata says was run (its summed counts after a merge).
pub fn recorded_stats(meta: &Map<String, Value>) -> crate::explore::study::RunStats {
    let f = |k: &str| meta.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    let u = |k: &str| meta.get(k).and_then(Value::as_u64).unwrap_or(0);
    crate::explore::study::RunStats {
        dt: (f("dt"), f("dt_largest")),
        instances: u("instances") as usize,
        computed: u("instances_computed") as usize,
        instance_steps: u("instance_steps"),
        wall_seconds: f("wall_time_s"),
    }
}
