//! `frictionmap rerun META.json --out PATH`: runs the command recorded in an output's metadata
//! again (the same subcommand and options, from the same working directory), writing to PATH
//! instead, and says whether the result is reproduced: for `simulate`, the same content hash
//! (the same resolved inputs) and the same table byte for byte; for `map`, `sensitivity` and
//! `optimise`, the same result files byte for byte (the map, the indices and samples, the
//! history, best design and front) and, for `optimise`, the same answer in `summary.json`
//! (design, objective, constraints, validation, references, diagnostics).

use crate::error::Error;
use crate::run::output::meta::metadata_path;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The subcommands whose outputs can be rerun, with the option that names their output.
const RERUNNABLE: [(&str, &str); 4] = [
    ("simulate", "--out"),
    ("map", "--out-dir"),
    ("sensitivity", "--out-dir"),
    ("optimise", "--out-dir"),
];

/// What a rerun found.
pub enum Rerun {
    /// `simulate`: the same content hash and the same table.
    Identical { rows: usize },
    /// `simulate`: the same inputs, a different table (another backend or adapter, f32).
    Differs { original: PathBuf, again: PathBuf },
    /// `simulate`: the inputs changed since (the scenario, a parameter table, the version).
    InputsChanged { original: String, again: String },
    /// A study (`map`, `sensitivity`, `optimise`): run again into the folder `out`, its result
    /// files compared with the original folder's: `same` byte for byte (or, for summary.json,
    /// the same answer), `differ` not, `missing` in one folder but not the other (said which).
    Study {
        out: PathBuf,
        same: Vec<String>,
        differ: Vec<String>,
        missing: Vec<String>,
    },
}

/// A study's result files, compared byte for byte by a rerun.
fn result_files(sub: &str) -> &'static [&'static str] {
    match sub {
        "map" => &["map.csv"],
        "sensitivity" => &["indices.csv", "samples.csv"],
        "optimise" => &["history.csv", "best_params.csv", "best.csv", "pareto.csv"],
        _ => &[],
    }
}

/// The keys of optimise's summary.json that hold its answer (the rest is provenance: times,
/// hosts, versions).
const ANSWER_KEYS: [&str; 9] = [
    "design",
    "objective",
    "feasible",
    "constraints",
    "validation",
    "references",
    "diagnostics",
    "least_violating",
    "front_size",
];

/// Compares a study's rerun folder with the original one.
fn compare_study(sub: &str, original: &Path, again: &Path) -> Rerun {
    let mut same = vec![];
    let mut differ = vec![];
    let mut missing = vec![];
    for name in result_files(sub) {
        match (
            std::fs::read(original.join(name)),
            std::fs::read(again.join(name)),
        ) {
            (Ok(a), Ok(b)) if a == b => same.push(name.to_string()),
            (Ok(_), Ok(_)) => differ.push(name.to_string()),
            (Ok(_), Err(_)) => missing.push(format!("{name} (not written again)")),
            // Written again, but the original folder no longer has it: nothing to compare.
            (Err(_), Ok(_)) => missing.push(format!("{name} (gone from the original folder)")),
            (Err(_), Err(_)) => {}
        }
    }
    if sub == "optimise" {
        let read = |d: &Path| -> Option<Value> {
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).ok()?).ok()
        };
        if let (Some(a), Some(b)) = (read(original), read(again)) {
            let answer = |v: &Value| -> Vec<Option<Value>> {
                ANSWER_KEYS.iter().map(|k| v.get(*k).cloned()).collect()
            };
            if answer(&a) == answer(&b) {
                same.push("summary.json (its answer)".into());
            } else {
                differ.push("summary.json (its answer)".into());
            }
        }
    }
    Rerun::Study {
        out: again.to_path_buf(),
        same,
        differ,
        missing,
    }
}

/// The recorded command line with its output option pointed at `out`.
fn with_output(args: &[String], flag: &str, out: &Path) -> Vec<String> {
    let mut v = Vec::with_capacity(args.len() + 2);
    let mut i = 0;
    let mut replaced = false;
    while i < args.len() {
        let a = &args[i];
        if a == flag {
            v.push(a.clone());
            v.push(out.display().to_string());
            i += 2;
            replaced = true;
            continue;
        }
        if let Some(_rest) = a.strip_prefix(&format!("{flag}=")) {
            v.push(format!("{flag}={}", out.display()));
            replaced = true;
        } else {
            v.push(a.clone());
        }
        i += 1;
    }
    if !replaced {
        v.push(flag.to_string());
        v.push(out.display().to_string());
    }
    v
}

pub fn rerun(meta_path: &Path, out: &Path) -> Result<Rerun, Error> {
    let text = crate::run::output::read_regular(meta_path, crate::run::output::MAX_METADATA_BYTES)
        .map_err(|e| Error::io(meta_path, e))?;
    let meta: Value = serde_json::from_str(&text)
        .map_err(|e| Error::input(format!("{}: not a metadata file: {e}", meta_path.display())))?;
    let args: Vec<String> = meta
        .get("command_line")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .map(String::from)
                .collect()
        })
        .ok_or_else(|| {
            Error::input(format!(
                "{}: it records no command line (written by an older version, or not by frictionmap)",
                meta_path.display()
            ))
        })?;
    if args.is_empty() {
        return Err(Error::input(format!(
            "{}: its command_line is not a list of words (written by an older version, or not by frictionmap)",
            meta_path.display()
        )));
    }
    let sub = args.first().map(String::as_str).unwrap_or("");
    let (_, flag) = RERUNNABLE
        .iter()
        .find(|(name, _)| *name == sub)
        .ok_or_else(|| {
            Error::input(format!(
                "{}: its command `{sub}` is not one rerun repeats (simulate, map, sensitivity, optimise)",
                meta_path.display()
            ))
        })?;
    let recorded_dir = meta.get("working_directory").and_then(Value::as_str);
    let dir = recorded_dir
        .map(PathBuf::from)
        .filter(|d| d.is_dir())
        .ok_or_else(|| {
            Error::input(format!(
                "{}: the folder it was run from, {}, is gone; the recorded command names its inputs relative to it",
                meta_path.display(),
                recorded_dir.map_or("(not recorded)".to_string(), |d| format!("{d:?}"))
            ))
        })?;
    // The output as the user named it, made absolute here (the run starts in `dir`).
    let out = if out.is_absolute() {
        out.to_path_buf()
    } else {
        std::env::current_dir()
            .map_err(|e| Error::io(Path::new("."), e))?
            .join(out)
    };
    // The rerun never writes over what it compares with: the original table or folder.
    let original_dir = meta_path
        .parent()
        .map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        })
        .unwrap_or(Path::new("."));
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    };
    if sub == "simulate" {
        if out.exists() && !out.is_file() {
            return Err(Error::input(format!(
                "rerun --out {}: not a regular file; rerun writes the table and its metadata to compare them: name a new file",
                out.display()
            )));
        }
        if same(&metadata_path(&out), meta_path) {
            return Err(Error::input(format!(
                "rerun --out {}: that is the table {} describes; name a new file, so that the two can be compared",
                out.display(),
                meta_path.display()
            )));
        }
    } else if same(&out, original_dir) {
        return Err(Error::input(format!(
            "rerun --out {}: that is the folder of {}; name a new folder, so that the two can be compared",
            out.display(),
            meta_path.display()
        )));
    }
    if out.exists() && !crate::run::output::guard::force() {
        return Err(Error::input(format!(
            "rerun --out {}: it exists; name a new {} or add --force",
            out.display(),
            if sub == "simulate" { "file" } else { "folder" }
        )));
    }
    // A resumed run is run again whole: its table is an uninterrupted run's, byte for byte.
    let args: Vec<String> = args.iter().filter(|a| *a != "--resume").cloned().collect();
    let mut again = with_output(&args, flag, &out);
    // `rerun --force` may replace --out, as the run it starts may.
    if crate::run::output::guard::force() && !again.iter().any(|a| a == "--force") {
        again.push("--force".into());
    }
    let exe = std::env::current_exe().map_err(|e| Error::io(Path::new("frictionmap"), e))?;
    let status = std::process::Command::new(&exe)
        .args(&again)
        .current_dir(&dir)
        .status()
        .map_err(|e| Error::io(&exe, e))?;
    if !status.success() {
        return Err(Error::input(format!(
            "the recorded command failed when run again (exit {}): frictionmap {}",
            status
                .code()
                .map_or("by a signal".into(), |c| c.to_string()),
            again.join(" ")
        )));
    }
    if sub != "simulate" {
        return Ok(compare_study(sub, original_dir, &out));
    }
    let hash_of = |m: &Value| {
        m.get("content_hash")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string()
    };
    let new_meta: Value = std::fs::read_to_string(metadata_path(&out))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(Value::Null);
    let (h0, h1) = (hash_of(&meta), hash_of(&new_meta));
    if h0 != h1 {
        return Ok(Rerun::InputsChanged {
            original: h0,
            again: h1,
        });
    }
    // The original table as its metadata describes it: its checksum, not a file found by
    // name (FILE.csv and FILE.parquet share FILE.meta.json, so a name can point at another
    // table).
    let recorded = meta
        .get("table_sha256")
        .and_then(Value::as_str)
        .ok_or_else(|| {
            Error::input(format!(
                "{}: records no table_sha256 (written by an earlier version), so whether the table is reproduced cannot be told",
                meta_path.display()
            ))
        })?;
    let b = std::fs::read(&out).map_err(|e| Error::io(&out, e))?;
    if crate::run::output::digest::sha256_hex(&b) == recorded {
        Ok(Rerun::Identical {
            rows: b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1),
        })
    } else {
        Ok(Rerun::Differs {
            original: meta_path.to_path_buf(),
            again: out,
        })
    }
}

/// Says a rerun's verdict on standard error; true when the result was reproduced.
pub fn say_verdict(r: Rerun) -> bool {
    match r {
        Rerun::Identical { rows } => {
            crate::say!(
                "reproduced: the same inputs and the same table, {rows} rows, byte for byte"
            );
            true
        }
        Rerun::Study {
            out,
            same,
            differ,
            missing,
        } => {
            if same.is_empty() && differ.is_empty() && missing.is_empty() {
                crate::say!(
                        "not reproduced: ran again into {}, but neither folder holds a result file to compare",
                        out.display()
                    );
                return false;
            }
            if differ.is_empty() && missing.is_empty() {
                crate::say!(
                    "reproduced: {} the same byte for byte in {}",
                    same.join(", "),
                    out.display()
                );
                return true;
            }
            crate::say!(
                    "not reproduced in {}: {}{}{} (the same inputs give the same bytes on one backend and adapter: the original ran elsewhere, the scenario or the version changed, or a result file was changed since)",
                    out.display(),
                    if differ.is_empty() { String::new() } else { format!("{} differ", differ.join(", ")) },
                    if !differ.is_empty() && !missing.is_empty() { "; " } else { "" },
                    if missing.is_empty() { String::new() } else { format!("{} missing", missing.join(", ")) },
                );
            if !same.is_empty() {
                crate::say!("the same: {}", same.join(", "));
            }
            false
        }
        Rerun::Differs { original, again } => {
            crate::say!(
                    "not reproduced: the same inputs, but {} differs from the table {} describes (its SHA-256; the same inputs give the same bytes on one backend, adapter and format: the original ran on another backend, adapter or GPU specialisation, or was written as another format)",
                    again.display(),
                    original.display()
                );
            false
        }
        Rerun::InputsChanged { original, again } => {
            crate::say!(
                    "not reproduced: the inputs changed since (content hash {original} then, {again} now): the scenario, a parameter table or the version differs"
                );
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_output_option_is_replaced_or_added() {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let out = Path::new("/x/new.csv");
        assert_eq!(
            with_output(&s(&["simulate", "a.toml", "--out", "r.csv"]), "--out", out),
            s(&["simulate", "a.toml", "--out", "/x/new.csv"])
        );
        assert_eq!(
            with_output(&s(&["simulate", "a.toml", "--out=r.csv"]), "--out", out),
            s(&["simulate", "a.toml", "--out=/x/new.csv"])
        );
        assert_eq!(
            with_output(&s(&["simulate", "a.toml"]), "--out", out),
            s(&["simulate", "a.toml", "--out", "/x/new.csv"])
        );
    }
}
