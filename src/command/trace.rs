//! `simulate --trace`: which instances' time histories a run writes (checked against the run
//! and the size limits) and writing them, integrated by the f64 reference.

use super::simulate::{naming, SimulateArgs};
use crate::engine::batch::InstanceSpec;
use crate::error::Error;
use crate::run::output::{csv::format_value, csv::write_error, OutputFile};
use crate::run::Job;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Instances one run may trace.
pub const MAX_TRACED: usize = 100;
/// Samples (rows) the traces of one run may hold together.
pub const MAX_TRACE_ROWS: u64 = 2_000_000;
/// The largest decimation.
pub const MAX_TRACE_EVERY: u64 = 1_000_000;

/// The trace file beside a result file: `results.csv` → `results.trace.csv`.
pub fn trace_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("trace.csv")
}

/// The instances to trace, each with its step, checked against the run and the size limits.
pub(super) struct TracePlan {
    /// (row number in the table, the instance integrated, its step)
    pub(super) instances: Vec<(usize, InstanceSpec, f64)>,
    pub(super) every: u64,
}

pub(super) fn plan_traces(
    args: &SimulateArgs,
    job: &Job,
    steps: &[f64],
    seeds: usize,
) -> Result<Option<TracePlan>, Error> {
    if args.trace.is_empty() {
        return Ok(None);
    }
    let every = args.trace_every;
    if !(1..=MAX_TRACE_EVERY).contains(&every) {
        return Err(Error::input(format!(
            "--trace-every = {every} is not allowed; expected 1 ≤ steps ≤ {MAX_TRACE_EVERY}"
        )));
    }
    if args.trace.len() > MAX_TRACED {
        return Err(Error::input(format!(
            "--trace names {} instances; at most {MAX_TRACED} can be traced in one run",
            args.trace.len()
        )));
    }
    let rows = job.instances.len() / seeds;
    let mut instances = Vec::new();
    let mut samples = 0u64;
    for (n, &i) in args.trace.iter().enumerate() {
        // Each instance's history once: a second copy would repeat its rows in the file.
        if args.trace[..n].contains(&i) {
            return Err(Error::input(format!(
                "--trace names instance {i} twice; list each instance once"
            )));
        }
        if i >= rows {
            return Err(Error::input(if rows == 1 {
                format!("--trace {i}: the run has one instance, numbered 0")
            } else {
                format!(
                    "--trace {i}: the run has {rows} instances, numbered 0 to {}",
                    rows - 1
                )
            }));
        }
        // With replicates the trace is of the first seed.
        let j = i * seeds;
        let spec = job.instances.instances(j..j + 1)?.remove(0);
        let batch =
            crate::engine::batch::build_batch(std::slice::from_ref(&spec), &job.timing, steps[j])?;
        samples += (batch.coeffs[0].k_end as u64).div_ceil(every);
        instances.push((i, spec, steps[j]));
    }
    if samples > MAX_TRACE_ROWS {
        return Err(Error::input(format!(
            "--trace would write {samples} samples (at most {MAX_TRACE_ROWS}); raise --trace-every to at least {}",
            (samples * every).div_ceil(MAX_TRACE_ROWS)
        )));
    }
    Ok(Some(TracePlan { instances, every }))
}

/// Integrates the traced instances on the f64 reference and writes their histories: instance,
/// case, t, window (1 inside the metrics window), then the model's signals.
pub(super) fn write_traces(
    plan: &TracePlan,
    timing: &crate::engine::batch::Timing,
    out: &mut OutputFile,
) -> Result<(), Error> {
    let shown = out.path().to_path_buf();
    let mut w = csv::Writer::from_writer(std::io::BufWriter::new(out.file()));
    let fail = |e: csv::Error| naming(write_error(e), &shown);
    let mut header_written = false;
    for (i, spec, dt) in &plan.instances {
        let batch = crate::engine::batch::build_batch(std::slice::from_ref(spec), timing, *dt)?;
        let trace = crate::engine::reference::trace_instance(&batch, 0, plan.every);
        if !header_written {
            let mut h = vec![
                "instance".to_string(),
                "case".into(),
                "t".into(),
                "window".into(),
            ];
            h.extend(trace.signals.iter().map(|(n, _)| n.clone()));
            w.write_record(&h).map_err(fail)?;
            header_written = true;
        }
        let n = trace.signals.len();
        for (r, (&k, &inside)) in trace.steps.iter().zip(&trace.in_window).enumerate() {
            let mut row = vec![
                i.to_string(),
                spec.case.clone(),
                format_value(k as f64 * trace.dt),
                if inside { "1" } else { "0" }.to_string(),
            ];
            row.extend(
                trace.values[r * n..(r + 1) * n]
                    .iter()
                    .map(|&v| format_value(v)),
            );
            w.write_record(&row).map_err(fail)?;
        }
    }
    w.into_inner()
        .map_err(|e| Error::io(&shown, e.into_error()))?
        .flush()
        .map_err(|e| Error::io(&shown, e))
}
