//! The result table as CSV: one row per instance, in run order, with the columns a job
//! chooses; values written with the digits the backend's arithmetic carries.

use crate::engine::batch::{InstanceResult, InstanceSpec};
use crate::error::{Error, ErrorKind};
use crate::model::metrics::{Metric, N_METRICS};
use crate::params::{Param, PARAMS};
use crate::run::backend::Precision;
use std::io::Write;

/// The columns of a result table.
#[derive(Clone, Debug, PartialEq)]
pub struct Columns {
    pub params: Vec<Param>,
    pub metrics: Vec<Metric>,
    pub road: bool,
    pub supply: bool,
    pub demand: bool,
    pub tyre: bool,
    /// Seven-DOF vehicle: the friction-damper corners and the driven wheel.
    pub full_car: bool,
}

impl Columns {
    /// Parameters that vary between instances or were given explicitly (`extra`), in table
    /// order; every metric that applies to some instance.
    pub fn choose(instances: &[InstanceSpec], extra: &[Param]) -> Columns {
        let Some(first) = instances.first() else {
            return Columns {
                params: extra.to_vec(),
                metrics: vec![],
                road: false,
                supply: false,
                demand: false,
                tyre: false,
                full_car: false,
            };
        };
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
            tyre: instances.iter().any(|i| i.modes.tyre != first.modes.tyre),
            full_car: first.modes.model == crate::model::ModelKind::FullCar,
        }
    }

    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["instance".to_string()];
        h.extend(prefix_header(self));
        // Each instance's own step (under dt = "auto" instances may differ).
        h.push("dt".into());
        h.extend(self.metrics.iter().map(|m| m.name().to_string()));
        h.push("status".into());
        h
    }
}

/// The names of the columns that say what an instance is: case, control, the modes that vary,
/// the seven-DOF corners and the parameters (between `instance` and `dt`).
pub fn prefix_header(columns: &Columns) -> Vec<String> {
    let mut h = vec!["case".to_string(), "control".into()];
    if columns.road {
        h.push("road".into());
    }
    if columns.supply {
        h.push("supply".into());
    }
    if columns.demand {
        h.push("demand".into());
    }
    if columns.tyre {
        h.push("tyre".into());
    }
    if columns.full_car {
        h.push("friction_dampers".into());
        h.push("input_wheel".into());
    }
    h.extend(columns.params.iter().map(|p| p.name().to_string()));
    h
}

/// The `control` cell: the quarter car's law; the seven-DOF car's friction corners' law, or
/// each friction corner's (`fl:skyhook rr:groundhook`) where they differ, `passive` without
/// friction corners; empty for the drive alone.
pub fn control_cell(modes: &crate::model::Modes) -> String {
    use crate::model::coeffs::CORNERS;
    use crate::model::ModelKind;
    match modes.model {
        ModelKind::QuarterCar => modes.control.name().to_string(),
        ModelKind::HydraulicDrive => String::new(),
        ModelKind::FullCar => {
            let corners: Vec<usize> = (0..4).filter(|&i| modes.has_friction_damper(i)).collect();
            match corners.first() {
                None => crate::model::Control::Passive.name().to_string(),
                Some(&first)
                    if corners
                        .iter()
                        .all(|&i| modes.corner_law(i) == modes.corner_law(first)) =>
                {
                    modes.corner_law(first).name().to_string()
                }
                Some(_) => corners
                    .iter()
                    .map(|&i| format!("{}:{}", CORNERS[i], modes.corner_law(i).name()))
                    .collect::<Vec<_>>()
                    .join(" "),
            }
        }
    }
}

/// The cells of [`prefix_header`] for one instance.
pub fn row_prefix(inst: &InstanceSpec, columns: &Columns) -> Vec<String> {
    let mut row = vec![inst.case.clone()];
    row.push(control_cell(&inst.modes));
    if columns.road {
        row.push(inst.modes.road.name().into());
    }
    if columns.supply {
        row.push(inst.modes.supply.name().into());
    }
    if columns.demand {
        row.push(inst.modes.demand.name().into());
    }
    if columns.tyre {
        row.push(inst.modes.tyre.name().into());
    }
    if columns.full_car {
        let corners: Vec<&str> = (0..4)
            .filter(|&c| inst.modes.has_friction_damper(c))
            .map(|c| crate::model::coeffs::CORNERS[c])
            .collect();
        row.push(corners.join(" "));
        row.push(crate::model::coeffs::input_wheel_name(inst.modes.input_wheel).to_string());
    }
    row.extend(columns.params.iter().map(|&p| match p.spec().kind {
        crate::params::ValueKind::Integer => format!("{}", inst.params[p] as i64),
        crate::params::ValueKind::Real => format_value(inst.params[p]),
    }));
    row
}

/// Where a run's rows go as each batch finishes.
pub trait Rows {
    /// Appends the rows of the next instances.
    fn write(
        &mut self,
        instances: &[InstanceSpec],
        results: &[InstanceResult],
    ) -> Result<(), csv::Error>;
}

/// Formats a value so that it reads back to the same f64 (shortest round-trip form).
pub fn format_value(v: f64) -> String {
    format!("{v:?}")
}

/// Formats a computed value with the digits its arithmetic carries: the shortest form that
/// reads back to the same f64, or for f32 results to the same f32 (`234183.33`, not
/// `234183.328125`).
pub fn format_result(v: f64, precision: Precision) -> String {
    match precision {
        Precision::F64 => format_value(v),
        Precision::F32 => format!("{:?}", v as f32),
    }
}

/// A failure to write the result table (a full disk, a closed pipe): a run-time error.
pub fn write_error(e: csv::Error) -> Error {
    Error {
        kind: ErrorKind::Io,
        message: format!("writing the results: {e}").replace('\n', "\\n"),
    }
}

/// Writes the result table row by row, so long runs stream to disk batch by batch.
pub struct ResultWriter<W: Write> {
    out: csv::Writer<W>,
    columns: Columns,
    precision: Precision,
    next_row: usize,
    /// Consecutive rows that share an instance number (the replicates of one instance).
    rows_per_instance: usize,
}

impl<W: Write> ResultWriter<W> {
    /// Starts the table with its header; metrics are written with the digits of `precision`.
    pub fn new(
        w: W,
        columns: &Columns,
        precision: Precision,
    ) -> Result<ResultWriter<W>, csv::Error> {
        Self::grouped(w, columns, precision, 1)
    }

    /// As [`ResultWriter::new`], numbering each `rows_per_instance` consecutive rows as one
    /// instance.
    pub fn grouped(
        w: W,
        columns: &Columns,
        precision: Precision,
        rows_per_instance: usize,
    ) -> Result<ResultWriter<W>, csv::Error> {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(columns.header())?;
        Ok(ResultWriter {
            out,
            columns: columns.clone(),
            precision,
            next_row: 0,
            rows_per_instance: rows_per_instance.max(1),
        })
    }

    /// As [`ResultWriter::new`] without the header: rows appended to a table that has it.
    pub fn continuing(w: W, columns: &Columns, precision: Precision) -> ResultWriter<W> {
        ResultWriter {
            out: csv::Writer::from_writer(w),
            columns: columns.clone(),
            precision,
            next_row: 0,
            rows_per_instance: 1,
        }
    }

    /// Writes out what is buffered and returns the sink (to sync it).
    pub fn flush(&mut self) -> std::io::Result<&W> {
        self.out.flush()?;
        Ok(self.out.get_ref())
    }

    /// Numbers the rows from instance `first` on (a shard of a larger run).
    pub fn starting_at(mut self, first: usize) -> ResultWriter<W> {
        self.next_row = first * self.rows_per_instance;
        self
    }

    /// Flushes and returns the sink.
    pub fn finish(self) -> Result<W, csv::Error> {
        self.out
            .into_inner()
            .map_err(|e| csv::Error::from(e.into_error()))
    }
}

impl<W: Write> Rows for ResultWriter<W> {
    fn write(
        &mut self,
        instances: &[InstanceSpec],
        results: &[InstanceResult],
    ) -> Result<(), csv::Error> {
        debug_assert_eq!(N_METRICS, Metric::ALL.len());
        let columns = &self.columns;
        let precision = self.precision;
        for (inst, res) in instances.iter().zip(results) {
            let mut row = vec![(self.next_row / self.rows_per_instance).to_string()];
            row.extend(row_prefix(inst, columns));
            self.next_row += 1;
            row.push(format_value(res.dt));
            row.extend(columns.metrics.iter().map(|&m| {
                res.metrics[m.index()]
                    .map(|v| format_result(v, precision))
                    .unwrap_or_default()
            }));
            row.push(res.status.name().into());
            self.out.write_record(&row)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_carry_the_digits_of_their_arithmetic() {
        // An f32 result widened to f64 prints past its seventh digit as noise.
        let gpu = 234183.33_f32 as f64;
        assert_eq!(format_value(gpu), "234183.328125");
        assert_eq!(format_result(gpu, Precision::F32), "234183.33");
        assert_eq!(format_result(0.1, Precision::F64), "0.1");
        let cpu = 234183.328125_f64 + 1e-9;
        assert_eq!(
            format_result(cpu, Precision::F64).parse::<f64>().unwrap(),
            cpu
        );
    }
}
