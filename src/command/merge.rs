//! `frictionmap merge`: the tables of a sharded `simulate`, `map` or `sensitivity` run
//! (`--shard K/N`), checked to be one run's complete, non-overlapping set, joined in shard order
//! into the table the unsharded run writes, with a metadata file beside it. A study's merged
//! table is then analysed with `--from-samples`.

use crate::error::Error;
use crate::run::output::meta::{metadata_path, to_json};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

/// One shard's table and what its metadata says.
struct Part {
    csv: PathBuf,
    meta: Map<String, Value>,
    index: usize,
    count: usize,
    first: usize,
    end: usize,
    total: usize,
    hash: String,
    /// What the shard record counts: simulate's instances, or a study's rows.
    unit: &'static str,
}

/// The tables named: files as given, and in a folder every `*.csv` with a metadata file
/// beside it that says it is a shard (other tables there are left alone), or where it has none,
/// those of its subfolders (one per study shard).
fn inputs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, Error> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found = shard_tables_in(p)?;
            if found.is_empty() {
                // A study's shards each have a folder of their own (--out-dir): look one level
                // down.
                let mut dirs: Vec<PathBuf> = std::fs::read_dir(p)
                    .map_err(|e| Error::io(p, e))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|d| d.is_dir())
                    .collect();
                dirs.sort();
                for d in dirs {
                    found.extend(shard_tables_in(&d)?);
                }
            }
            if found.is_empty() {
                return Err(Error::input(format!(
                    "{}: no shard tables there (a FILE.csv with FILE.meta.json written by simulate, map or sensitivity --shard)",
                    p.display()
                )));
            }
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    if out.is_empty() {
        return Err(Error::input("merge: name the shard tables or their folder"));
    }
    Ok(out)
}

/// The `*.csv` files of a folder whose metadata beside them says they are shards, sorted.
fn shard_tables_in(dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|f| f.extension().is_some_and(|x| x == "csv"))
        .filter(|f| {
            crate::run::output::read_regular(
                &metadata_path(f),
                crate::run::output::MAX_METADATA_BYTES,
            )
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok())
            .is_some_and(|v| v.get("shard").is_some())
        })
        .collect();
    found.sort();
    Ok(found)
}

fn read_part(csv: &Path) -> Result<Part, Error> {
    if csv
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("parquet"))
    {
        return Err(Error::input(format!(
            "{}: merge joins CSV shards; write the shards as CSV (Parquet shards are not supported yet)",
            csv.display()
        )));
    }
    if !csv.is_file() {
        return Err(Error::input(format!(
            "{}: {}",
            csv.display(),
            if csv.exists() {
                "not a file"
            } else {
                "no such file"
            }
        )));
    }
    let meta_path = metadata_path(csv);
    let text = crate::run::output::read_regular(&meta_path, crate::run::output::MAX_METADATA_BYTES)
        .map_err(|e| {
            // A missing, unreadable or non-file metadata is the input's fault (exit 2).
            Error::input(format!(
                "{}: its metadata file {} is needed to merge it: {e}",
                csv.display(),
                meta_path.display()
            ))
        })?;
    let meta: Map<String, Value> = serde_json::from_str(&text)
        .map_err(|e| Error::input(format!("{}: not a metadata file: {e}", meta_path.display())))?;
    let not_shard = || {
        Error::input(format!(
            "{}: not a shard (its metadata has no \"shard\" record); merge takes the tables of simulate, map or sensitivity --shard K/N",
            csv.display()
        ))
    };
    let shard = meta.get("shard").ok_or_else(not_shard)?;
    // simulate's shards count instances; a study's (map, sensitivity) count its table's rows.
    let rows = shard.get("first_row").is_some();
    let field = |k: &str| -> Result<usize, Error> {
        let key = if rows {
            k.replace("instances", "rows").replace("instance", "row")
        } else {
            k.to_string()
        };
        shard
            .get(&key)
            .and_then(Value::as_u64)
            .and_then(|v| usize::try_from(v).ok())
            .ok_or_else(|| {
                Error::input(format!(
                    "{}: its shard record's `{key}` is {} where a whole number is recorded; the metadata was edited or is not the tool's",
                    meta_path.display(),
                    shard.get(&key).map_or("missing".to_string(), |v| v.to_string())
                ))
            })
    };
    let hash = meta
        .get("content_hash")
        .and_then(Value::as_str)
        .ok_or_else(|| {
            Error::input(format!(
                "{}: no content_hash string, so it cannot be checked against the other shards",
                meta_path.display()
            ))
        })?
        .to_string();
    let (index, count) = (field("index")?, field("count")?);
    let (first, end, total) = (
        field("first_instance")?,
        field("end_instance")?,
        field("total_instances")?,
    );
    if index >= count || first > end || end > total {
        return Err(Error::input(format!(
            "{}: its shard record (shard {index} of {count}, {}s {first} to {end} of {total}) does not hold together; the metadata was edited",
            meta_path.display(),
            if rows { "row" } else { "instance" }
        )));
    }
    Ok(Part {
        csv: csv.to_path_buf(),
        index,
        count,
        first,
        end,
        total,
        hash,
        meta,
        unit: if rows { "row" } else { "instance" },
    })
}

/// What `merge` wrote.
pub struct Merged {
    pub shards: usize,
    pub rows: usize,
    pub written: Vec<PathBuf>,
}

/// Checks the shards (one run: the same content hash and shard count; each shard once; all of
/// them; their instance ranges contiguous and their row counts theirs) and writes the joined
/// table to `out` and its metadata beside it.
/// The columns of the tool's tables that hold names, not numbers (the modes and status, a
/// Sobol' design's matrix).
const TEXT_COLUMNS: [&str; 10] = [
    "matrix",
    "case",
    "control",
    "status",
    "road",
    "supply",
    "demand",
    "tyre",
    "friction_dampers",
    "input_wheel",
];

/// Every cell of a shard as the tool writes it: a name in a name column; in every other column
/// an empty cell (a metric that does not apply) or a finite number, never NaN, an infinity, a
/// control character or text. A second line of defence behind the checksum, for a shard whose
/// metadata was rewritten with its table.
fn check_cells(path: &Path, text: &str) -> Result<(), Error> {
    let mut r = csv::ReaderBuilder::new().from_reader(text.as_bytes());
    let header: Vec<String> = r
        .headers()
        .map_err(|e| Error::input(format!("{}: not a table: {e}", path.display())))?
        .iter()
        .map(String::from)
        .collect();
    for (i, rec) in r.records().enumerate() {
        let rec =
            rec.map_err(|e| Error::input(format!("{}: row {}: {e}", path.display(), i + 1)))?;
        for (cell, name) in rec.iter().zip(&header) {
            let bad = if cell.chars().any(char::is_control) {
                Some("holds a control character")
            } else if TEXT_COLUMNS.contains(&name.as_str()) || cell.is_empty() {
                None
            } else {
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() => None,
                    Ok(_) => Some("is not a finite number"),
                    Err(_) => Some("is not a number"),
                }
            };
            if let Some(why) = bad {
                return Err(Error::input(format!(
                    "{}: row {}, column `{name}`: {cell:?} {why}, which the tool never writes: the table was edited",
                    path.display(),
                    i + 1
                )));
            }
        }
    }
    Ok(())
}

pub fn merge(paths: &[PathBuf], out: &Path) -> Result<Merged, Error> {
    // The merged table has its metadata beside it, so it must be a file of its own (never a
    // device, a pipe or a folder, beside which no sidecar belongs).
    if std::fs::metadata(out).is_ok_and(|m| !m.is_file()) {
        return Err(Error::input(format!(
            "--out {}: not a regular file; merge writes a table and its metadata beside it, so name a file",
            out.display()
        )));
    }
    let files = inputs(paths)?;
    for f in &files {
        crate::run::output::guard::input(f, "a shard table");
        crate::run::output::guard::input(&metadata_path(f), "a shard's metadata");
    }
    // Checked (and locked) now, before the shards are read: an earlier table only with
    // --force, never an input, never through a link.
    crate::run::output::guard::claim(out, "--out")?;
    crate::run::output::guard::claim(&metadata_path(out), "--out's metadata")?;
    for f in &files {
        if crate::run::output::same_file(f, out)
            || crate::run::output::same_file(&metadata_path(f), out)
        {
            return Err(Error::input(format!(
                "--out {} is one of the inputs; choose another file",
                out.display()
            )));
        }
    }
    let mut parts: Vec<Part> = files
        .iter()
        .map(|f| read_part(f))
        .collect::<Result<_, _>>()?;
    let first = &parts[0];
    let (hash, count, total) = (first.hash.clone(), first.count, first.total);
    for p in &parts[1..] {
        if p.hash == hash && p.total != total {
            return Err(Error::input(format!(
                "{} says the run has {} {}s and {} says {total}: one of their metadata files was edited",
                p.csv.display(),
                p.total,
                p.unit,
                parts[0].csv.display()
            )));
        }
        if p.hash != hash {
            return Err(Error::input(format!(
                "{} comes from another run than {} (content hash {} against {}): a different scenario, parameters, version or step; merge the shards of one run",
                p.csv.display(),
                parts[0].csv.display(),
                p.hash,
                hash
            )));
        }
        let field = |q: &Part, key: &str| {
            q.meta
                .get(key)
                .and_then(Value::as_str)
                .unwrap_or("")
                .to_string()
        };
        let backend = |q: &Part| field(q, "backend");
        if backend(p) != backend(&parts[0]) {
            return Err(Error::input(format!(
                "{} ran on the {} backend and {} on the {}: their digits differ (f32 against f64); run every shard on one backend",
                p.csv.display(),
                backend(p),
                parts[0].csv.display(),
                backend(&parts[0])
            )));
        }
        if field(p, "specialise") != field(&parts[0], "specialise") {
            return Err(Error::input(format!(
                "{} ran with --specialise {} and {} with {}: their f32 digits can differ; run every shard alike",
                p.csv.display(),
                field(p, "specialise"),
                parts[0].csv.display(),
                field(&parts[0], "specialise")
            )));
        }
        if p.count != count {
            return Err(Error::input(format!(
                "{} is shard {} of {}, but {} is of {count}: the run was split differently",
                p.csv.display(),
                p.index,
                p.count,
                parts[0].csv.display()
            )));
        }
    }
    parts.sort_by_key(|p| p.index);
    for w in parts.windows(2) {
        if w[0].index == w[1].index {
            return Err(Error::input(format!(
                "shard {} of {count} appears twice: {} and {}",
                w[0].index,
                w[0].csv.display(),
                w[1].csv.display()
            )));
        }
    }
    let missing: Vec<String> = (0..count)
        .filter(|k| !parts.iter().any(|p| p.index == *k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        return Err(Error::input(format!(
            "shard{} {} of {count} missing (0 … {} are needed); {} given",
            if missing.len() == 1 { "" } else { "s" },
            missing.join(", "),
            count - 1,
            parts.len()
        )));
    }
    let mut joined: Vec<u8> = Vec::new();
    let mut header: Option<String> = None;
    let mut next = 0;
    let mut rows = 0;
    for p in &parts {
        if p.first != next {
            return Err(Error::input(format!(
                "{}: shard {} starts at {} {} where {next} was expected; the shards overlap or leave a gap",
                p.csv.display(),
                p.index,
                p.unit,
                p.first
            )));
        }
        next = p.end;
        let bytes = std::fs::read(&p.csv).map_err(|e| Error::io(&p.csv, e))?;
        crate::run::output::digest::verify_table(
            &p.csv.display().to_string(),
            &bytes,
            &p.meta,
            &metadata_path(&p.csv),
        )?;
        let text = String::from_utf8(bytes).map_err(|_| {
            Error::input(format!(
                "{}: not UTF-8 text, so not a table frictionmap wrote",
                p.csv.display()
            ))
        })?;
        check_cells(&p.csv, &text)?;
        let (head, body) = text.split_once('\n').ok_or_else(|| {
            Error::input(format!("{}: empty, not a result table", p.csv.display()))
        })?;
        match &header {
            None => header = Some(head.to_string()),
            Some(h) if h != head => {
                return Err(Error::input(format!(
                    "{}: its columns differ from {}'s",
                    p.csv.display(),
                    parts[0].csv.display()
                )))
            }
            Some(_) => {}
        }
        if !body.is_empty() && !body.ends_with('\n') {
            return Err(Error::input(format!(
                "{}: its last row has no line end: the table was cut or edited",
                p.csv.display()
            )));
        }
        // Every row whole and in its place: no blank line, and where the table numbers its
        // rows (simulate's `instance`, sensitivity's `sample`), the numbers of this shard's.
        let numbered = matches!(head.split(',').next(), Some("instance" | "sample"));
        for (j, line) in body.lines().enumerate() {
            let expected = p.first + j;
            let bad = if line.is_empty() {
                Some("is blank".to_string())
            } else if numbered && line.split(',').next() != Some(expected.to_string().as_str()) {
                Some(format!(
                    "is numbered {:?} where {expected} belongs",
                    line.split(',').next().unwrap_or_default()
                ))
            } else {
                None
            };
            if let Some(why) = bad {
                return Err(Error::input(format!(
                    "{}: line {} {why}: the table was edited, so it is not the shard's",
                    p.csv.display(),
                    j + 2
                )));
            }
        }
        let n = body.lines().count();
        if n != p.end - p.first {
            return Err(Error::input(format!(
                "{}: {n} rows where shard {} holds {}s {} to {} ({} rows): the table is incomplete or was edited",
                p.csv.display(),
                p.index,
                p.unit,
                p.first,
                p.end,
                p.end - p.first
            )));
        }
        if joined.is_empty() {
            joined.extend_from_slice(head.as_bytes());
            joined.push(b'\n');
        }
        joined.extend_from_slice(body.as_bytes());
        rows += n;
    }
    if next != total {
        return Err(Error::input(format!(
            "the shards end at {} {next} of {total}",
            parts[0].unit
        )));
    }
    // The merged run's metadata: the first shard's, without its shard record, with the counts
    // and times summed over the shards and the tables it was joined from.
    // Made by this merge: its own provenance (version, command line, folder, host), and the
    // command the first shard ran.
    let mut meta = crate::run::output::meta::provenance_fields();
    for (k, v) in &parts[0].meta {
        if k == "command_line" {
            meta.insert("shard_command_line".into(), v.clone());
        } else if !meta.contains_key(k) && k != "shard" {
            meta.insert(k.clone(), v.clone());
        }
    }
    for key in [
        "instances",
        "instances_computed",
        "instance_steps",
        "diverged",
    ] {
        let sum: u64 = parts
            .iter()
            .filter_map(|p| p.meta.get(key).and_then(Value::as_u64))
            .sum();
        if meta.contains_key(key) {
            meta.insert(key.into(), json!(sum));
        }
    }
    for (key, smallest) in [("dt", true), ("dt_largest", false)] {
        let values = parts
            .iter()
            .filter_map(|p| p.meta.get(key).and_then(Value::as_f64));
        let v = if smallest {
            values.fold(f64::INFINITY, f64::min)
        } else {
            values.fold(0.0, f64::max)
        };
        if meta.contains_key(key) && v.is_finite() {
            meta.insert(key.into(), json!(v));
        }
    }
    if meta.contains_key("wall_time_s") {
        let wall: f64 = parts
            .iter()
            .filter_map(|p| p.meta.get("wall_time_s").and_then(Value::as_f64))
            .sum();
        meta.insert("wall_time_s".into(), json!((wall * 1e3).round() / 1e3));
    }
    meta.insert(
        "merged_from".into(),
        json!(parts
            .iter()
            .map(|p| p.csv.display().to_string())
            .collect::<Vec<_>>()),
    );
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e).context("--out"))?;
    }
    let meta_out = metadata_path(out);
    crate::run::output::write_pair(out, &joined, &meta_out, to_json(&meta).as_bytes())?;
    Ok(Merged {
        shards: parts.len(),
        rows,
        written: vec![out.to_path_buf(), meta_out],
    })
}
