//! A run: a job's instances (produced by index range, so that huge sweeps never sit in memory
//! at once) through a backend in batches, one step for all of them, rows streamed out as each
//! batch finishes.

use super::backend::Backend;
use super::output::csv::{Columns, ResultWriter};
use crate::engine::batch::{build_batch, choose_dt, Batch, InstanceResult, InstanceSpec, Timing};
use crate::engine::plan::Cost;
use crate::error::Error;
use std::ops::Range;

/// Instances per engine batch when streaming a run (bounds memory for designs of 10⁶ points).
pub const STREAM_CHUNK: usize = 1 << 20;

/// The instances of a run, in run order, made on demand by index range.
pub trait InstanceSource: Sync {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Instances `range` (numbered in run order); an error names the first bad instance.
    fn instances(&self, range: Range<usize>) -> Result<Vec<InstanceSpec>, Error>;
}

impl InstanceSource for Vec<InstanceSpec> {
    fn len(&self) -> usize {
        self.as_slice().len()
    }
    fn instances(&self, range: Range<usize>) -> Result<Vec<InstanceSpec>, Error> {
        Ok(self[range].to_vec())
    }
}

/// What to run: the instances, their timing and the columns of the result table.
pub struct Job {
    pub instances: Box<dyn InstanceSource>,
    pub timing: Timing,
    pub columns: Columns,
    /// A few instances that show every value each parameter and mode takes (for notes on the
    /// input, without expanding the whole job).
    pub sample: Vec<InstanceSpec>,
}

/// A finished batch.
pub struct RunOutput {
    pub batch: Batch,
    pub results: Vec<InstanceResult>,
    /// Describes the integrator and adapter that produced the results.
    pub backend: String,
    pub wall_seconds: f64,
}

/// Runs a prepared batch on a backend.
pub fn run_batch(
    batch: Batch,
    backend: &Backend,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RunOutput, Error> {
    let start = std::time::Instant::now();
    let results = match backend {
        Backend::Cpu => crate::engine::reference::run_batch(&batch, progress),
        Backend::Gpu(ctx) => crate::engine::gpu::runner::run_batch(ctx, &batch, progress)?,
    };
    Ok(RunOutput {
        batch,
        results,
        backend: backend.describe(),
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

fn chunks(n: usize) -> impl Iterator<Item = Range<usize>> {
    (0..n)
        .step_by(STREAM_CHUNK)
        .map(move |s| s..(s + STREAM_CHUNK).min(n))
}

/// The step of a job (the largest stable one for `auto`; a fixed step is checked against every
/// instance) and the cost of the whole plan at that step, chunk by chunk, before anything runs:
/// every window against the step ceiling, the rings and buffers of a streamed batch against
/// the memory there is, the total steps.
pub fn choose_step(job: &Job) -> Result<Cost, Error> {
    let n = job.instances.len();
    if n == 0 {
        return Err(Error::input("the run has no instances"));
    }
    let mut dt = f64::INFINITY;
    for range in chunks(n) {
        let (start, end) = (range.start, range.end);
        let instances = job.instances.instances(range)?;
        // `auto` is DT_MAX / n, monotone in the tightest limit: the smallest over chunks is
        // the step of the whole run.
        let chunk_dt = choose_dt(&instances, &job.timing).map_err(|e| {
            if start == 0 {
                e
            } else {
                e.context(format!("instances {start}..{end} (numbered from {start})"))
            }
        })?;
        dt = dt.min(chunk_dt);
    }
    let memory = crate::engine::plan::available_memory();
    let mut total = Cost::empty(dt);
    for range in chunks(n) {
        let instances = job.instances.instances(range)?;
        total = total.then(crate::engine::plan::cost(
            &instances,
            &job.timing,
            dt,
            STREAM_CHUNK,
            memory,
        )?)?;
    }
    Ok(total)
}

/// What a streamed run reports.
#[derive(Clone, Copy, Debug)]
pub struct StreamSummary {
    pub dt: f64,
    pub instances: usize,
    pub instance_steps: u64,
    pub diverged: usize,
    pub wall_seconds: f64,
}

/// Runs a job in batches of [`STREAM_CHUNK`] at one step `dt` (from [`choose_step`]), writing
/// each batch's rows as it finishes. `progress` gets instance-steps done.
pub fn run_streaming<W: std::io::Write>(
    job: &Job,
    dt: f64,
    backend: &Backend,
    writer: &mut ResultWriter<W>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamSummary, Error> {
    let mut summary = StreamSummary {
        dt,
        instances: 0,
        instance_steps: 0,
        diverged: 0,
        wall_seconds: 0.0,
    };
    for range in chunks(job.instances.len()) {
        let chunk = job.instances.instances(range)?;
        let batch = build_batch(&chunk, &job.timing, dt)?;
        let before = summary.instance_steps;
        summary.instance_steps += batch.instance_steps();
        let out = run_batch(batch, backend, &|d| progress(before + d))?;
        summary.instances += chunk.len();
        summary.diverged += out
            .results
            .iter()
            .filter(|r| r.status != crate::model::metrics::Status::Ok)
            .count();
        summary.wall_seconds += out.wall_seconds;
        writer
            .write(&chunk, &out.results)
            .map_err(super::output::csv::write_error)?;
    }
    Ok(summary)
}
