//! Results as CSV (one row per instance, in input order) and the sidecar metadata file. Files
//! are written to a temporary name beside the target and renamed at the end, so a failed run
//! never leaves a half-written result.

use crate::engine::batch::{InstanceResult, InstanceSpec};
use crate::error::Error;
use crate::model::metrics::{Metric, N_METRICS};
use crate::params::{Param, PARAMS};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The columns of a result table.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    pub params: Vec<Param>,
    pub metrics: Vec<Metric>,
    pub road: bool,
    pub supply: bool,
    pub demand: bool,
    /// Seven-DOF vehicle: the friction-damper corners and the driven wheel.
    pub full_car: bool,
}

impl Columns {
    /// Parameters that vary between instances or were given explicitly (`extra`), in table
    /// order; every metric that applies to some instance.
    pub fn choose(instances: &[InstanceSpec], extra: &[Param]) -> Columns {
        let first = &instances[0];
        let params = PARAMS
            .iter()
            .map(|s| s.id)
            .filter(|&p| {
                extra.contains(&p) || instances.iter().any(|i| i.params[p] != first.params[p])
            })
            .collect();
        let metrics = Metric::ALL
            .iter()
            .copied()
            .filter(|m| instances.iter().any(|i| m.applies(i.modes)))
            .collect();
        Columns {
            params,
            metrics,
            road: instances.iter().any(|i| i.modes.road != first.modes.road),
            supply: instances
                .iter()
                .any(|i| i.modes.supply != first.modes.supply),
            demand: instances
                .iter()
                .any(|i| i.modes.demand != first.modes.demand),
            full_car: first.modes.model == crate::model::ModelKind::FullCar,
        }
    }

    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["instance".to_string(), "case".into(), "control".into()];
        if self.road {
            h.push("road".into());
        }
        if self.supply {
            h.push("supply".into());
        }
        if self.demand {
            h.push("demand".into());
        }
        if self.full_car {
            h.push("friction_dampers".into());
            h.push("input_wheel".into());
        }
        h.extend(self.params.iter().map(|p| p.name().to_string()));
        h.extend(self.metrics.iter().map(|m| m.name().to_string()));
        h.push("status".into());
        h
    }
}

/// Formats a value so that it reads back to the same f64 (shortest round-trip form).
pub fn format_value(v: f64) -> String {
    format!("{v:?}")
}

/// Writes the result table row by row, so long runs stream to disk batch by batch.
pub struct ResultWriter<W: Write> {
    out: csv::Writer<W>,
    columns: Columns,
    next_row: usize,
}

impl<W: Write> ResultWriter<W> {
    /// Starts the table with its header.
    pub fn new(w: W, columns: &Columns) -> Result<ResultWriter<W>, csv::Error> {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(columns.header())?;
        Ok(ResultWriter {
            out,
            columns: columns.clone(),
            next_row: 0,
        })
    }

    /// Appends the rows of the next instances.
    pub fn write(
        &mut self,
        instances: &[InstanceSpec],
        results: &[InstanceResult],
    ) -> Result<(), csv::Error> {
        debug_assert_eq!(N_METRICS, Metric::ALL.len());
        let columns = &self.columns;
        for (inst, res) in instances.iter().zip(results) {
            let mut row = vec![self.next_row.to_string(), inst.case.clone()];
            self.next_row += 1;
            row.push(if inst.modes.model == crate::model::ModelKind::QuarterCar {
                inst.modes.control.name().to_string()
            } else {
                String::new()
            });
            if columns.road {
                row.push(inst.modes.road.name().into());
            }
            if columns.supply {
                row.push(inst.modes.supply.name().into());
            }
            if columns.demand {
                row.push(inst.modes.demand.name().into());
            }
            if columns.full_car {
                let corners: Vec<&str> = (0..4)
                    .filter(|&c| inst.modes.has_friction_damper(c))
                    .map(|c| crate::model::coeffs::CORNERS[c])
                    .collect();
                row.push(corners.join(" "));
                row.push(if inst.modes.road == crate::model::Road::Sine {
                    crate::model::coeffs::CORNERS[inst.modes.input_wheel as usize].to_string()
                } else {
                    String::new()
                });
            }
            row.extend(columns.params.iter().map(|&p| match p.spec().kind {
                crate::params::ValueKind::Integer => format!("{}", inst.params[p] as i64),
                crate::params::ValueKind::Real => format_value(inst.params[p]),
            }));
            row.extend(
                columns
                    .metrics
                    .iter()
                    .map(|&m| res.metrics[m.index()].map(format_value).unwrap_or_default()),
            );
            row.push(res.status.name().into());
            self.out.write_record(&row)?;
        }
        Ok(())
    }

    /// Flushes and returns the sink.
    pub fn finish(self) -> Result<W, csv::Error> {
        self.out
            .into_inner()
            .map_err(|e| csv::Error::from(e.into_error()))
    }
}

/// Writes a whole result table.
pub fn write_csv<W: Write>(
    w: W,
    columns: &Columns,
    instances: &[InstanceSpec],
    results: &[InstanceResult],
) -> Result<(), csv::Error> {
    let mut writer = ResultWriter::new(w, columns)?;
    writer.write(instances, results)?;
    writer.finish()?;
    Ok(())
}

/// A file written under a temporary name beside `path` and renamed onto it by
/// [`PendingFile::commit`]; dropped without a commit, it is removed.
pub struct PendingFile {
    path: PathBuf,
    tmp: PathBuf,
    committed: bool,
}

impl PendingFile {
    pub fn create(path: &Path) -> Result<(PendingFile, std::fs::File), Error> {
        let tmp = temp_name(path);
        let f = std::fs::File::create(&tmp).map_err(|e| Error::io(path, e))?;
        Ok((
            PendingFile {
                path: path.to_path_buf(),
                tmp,
                committed: false,
            },
            f,
        ))
    }
    pub fn commit(mut self) -> Result<(), Error> {
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))?;
        self.committed = true;
        Ok(())
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    let tmp = temp_name(path);
    let result = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

/// The sidecar metadata of a result file: `results.csv` → `results.meta.json`.
pub fn metadata_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("meta.json")
}

/// Minimal JSON string escaping.
pub fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// Metadata as `key: value` pairs of already-encoded JSON values.
pub fn metadata_json(fields: &[(&str, String)]) -> String {
    let body: Vec<String> = fields
        .iter()
        .map(|(k, v)| format!("  {}: {}", json_string(k), v))
        .collect();
    format!("{{\n{}\n}}\n", body.join(",\n"))
}
