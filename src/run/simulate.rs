//! A run: a job's instances (produced by index range, so that huge sweeps never sit in memory
//! at once) through a backend in batches, each instance at its own step (instances of one step
//! share a batch), rows streamed out in run order as each batch finishes.

use super::backend::Backend;
use super::output::csv::{Columns, Rows};
use crate::engine::batch::{
    build_batch, group_by_step, steps_checked, Batch, InstanceResult, InstanceSpec, Timing,
};
use crate::engine::plan::Cost;
use crate::error::Error;
use std::ops::Range;

/// The most instances one streamed batch may hold (`--batch-size`'s ceiling).
pub const STREAM_CHUNK: usize = 1 << 20;

/// Instances planned at a time: planning holds one chunk of instances and keeps only their
/// steps (8 bytes an instance).
pub const PLAN_CHUNK: usize = 1 << 14;

/// Instances per streamed batch unless `--batch-size` says otherwise, sized to the device: a
/// hardware GPU fills its cores with 2¹⁸ instances (an H100 runs 2.7·10⁵ threads at once); a
/// software adapter's 8-wide lanes on a few cores are as fast per instance-step at 2¹⁵, and
/// the CPU reference's threads at 2¹⁴ (benches/README.md). A batch holds its instances,
/// coefficients, states and rows, about 5 KiB an instance of the quarter car on the host: 80
/// MiB on the CPU, 160 MiB with lavapipe (whose device memory is the host's).
pub fn default_batch(backend: &Backend) -> usize {
    match backend {
        Backend::Gpu(ctx) if crate::engine::gpu::context::is_hardware(&ctx.info) => 1 << 18,
        Backend::Gpu(_) => 1 << 15,
        Backend::Cpu => 1 << 14,
    }
}

/// The instances of a run, in run order, made on demand by index range.
pub trait InstanceSource: Sync {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Instances `range` (numbered in run order); an error names the first bad instance.
    fn instances(&self, range: Range<usize>) -> Result<Vec<InstanceSpec>, Error>;
    /// Bytes the source holds for the whole run (a table's rows, a design's coordinates).
    fn held_bytes(&self) -> u64 {
        0
    }
}

impl InstanceSource for Vec<InstanceSpec> {
    fn len(&self) -> usize {
        self.as_slice().len()
    }
    fn instances(&self, range: Range<usize>) -> Result<Vec<InstanceSpec>, Error> {
        Ok(self[range].to_vec())
    }
    fn held_bytes(&self) -> u64 {
        std::mem::size_of_val(self.as_slice()) as u64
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
    /// Values of the input that a later source replaces (see `Scenario::overridden`), one line
    /// each.
    pub warnings: Vec<String>,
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
    let on_gpu = match backend {
        Backend::Cpu => None,
        Backend::Gpu(_) if super::fallback::fell_back() => None,
        Backend::Gpu(ctx) => Some(
            super::fallback::injected()
                .and_then(|_| crate::engine::gpu::runner::run_batch(ctx, &batch, progress)),
        ),
    };
    let (results, described) = match on_gpu {
        Some(Ok(r)) => (r, backend.describe()),
        Some(Err(e)) => {
            // Lost device, failed submission, out of memory: the CPU finishes (auto mode).
            super::fallback::take_over(e)?;
            (
                crate::engine::reference::run_batch(&batch, progress),
                Backend::Cpu.describe(),
            )
        }
        None => (
            crate::engine::reference::run_batch(&batch, progress),
            Backend::Cpu.describe(),
        ),
    };
    Ok(RunOutput {
        batch,
        results,
        backend: described,
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

fn chunks(n: usize) -> impl Iterator<Item = Range<usize>> {
    (0..n)
        .step_by(PLAN_CHUNK)
        .map(move |s| s..(s + PLAN_CHUNK).min(n))
}

/// What a run of instances at their own steps returns.
pub struct GroupedOutput {
    /// One result per instance, in the instances' order.
    pub results: Vec<InstanceResult>,
    pub backend: String,
    /// Distinct instances computed (instances equal in what their model reads run once).
    pub computed: usize,
    /// Instance-steps computed.
    pub instance_steps: u64,
    pub wall_seconds: f64,
}

/// Runs instances each at its own step (`steps`, one per instance, from [`choose_steps`]): one
/// batch per distinct step, results put back in the instances' order. Instances equal in every
/// parameter their model reads ([`crate::model::read_params`]) at the same step are computed
/// once. `progress` gets the instance-steps done over all the groups.
pub fn run_instances(
    instances: &[InstanceSpec],
    steps: &[f64],
    timing: &Timing,
    backend: &Backend,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<GroupedOutput, Error> {
    // The distinct instances, in first-seen order, and which one each instance is.
    let mut seen: std::collections::HashMap<Vec<u64>, usize> = Default::default();
    let mut distinct: Vec<usize> = Vec::new();
    let of: Vec<usize> = instances
        .iter()
        .zip(steps)
        .enumerate()
        .map(|(i, (s, &dt))| {
            *seen.entry(s.computed_key(dt)).or_insert_with(|| {
                distinct.push(i);
                distinct.len() - 1
            })
        })
        .collect();
    let unique_steps: Vec<f64> = distinct.iter().map(|&i| steps[i]).collect();
    let mut results: Vec<Option<InstanceResult>> = vec![None; distinct.len()];
    let mut out = GroupedOutput {
        results: Vec::new(),
        backend: backend.describe(),
        computed: distinct.len(),
        instance_steps: 0,
        wall_seconds: 0.0,
    };
    let mut done = 0u64;
    for (dt, idx) in group_by_step(&unique_steps) {
        let group: Vec<InstanceSpec> = idx
            .iter()
            .map(|&u| instances[distinct[u]].clone())
            .collect();
        let batch = build_batch(&group, timing, dt)?;
        drop(group);
        let steps_of_group = batch.instance_steps();
        let run = run_batch(batch, backend, &|d| progress(done + d))?;
        done += steps_of_group;
        out.instance_steps += steps_of_group;
        out.wall_seconds += run.wall_seconds;
        out.backend = run.backend;
        for (&i, r) in idx.iter().zip(run.results) {
            results[i] = Some(r);
        }
    }
    out.results = of
        .iter()
        .map(|&u| results[u].expect("every distinct instance belongs to one step group"))
        .collect();
    Ok(out)
}

/// The cost of running `instances` at their own `steps`, group by group, streamed in batches
/// of at most `batch` instances.
pub fn cost_at_steps(
    instances: &[InstanceSpec],
    steps: &[f64],
    timing: &Timing,
    batch: usize,
    memory: u64,
) -> Result<Cost, Error> {
    use rayon::prelude::*;
    let mut total = Cost::none();
    for (dt, idx) in group_by_step(steps) {
        // The engine computes equal instances of a batch once ([`run_instances`]): their
        // steps and work are counted once, the instances all (by the keys' digests: a
        // collision could only miscount the estimate).
        let digests: Vec<u128> = idx
            .par_iter()
            .map(|&i| super::shard::key_digest(&instances[i].computed_key(dt)))
            .collect();
        let mut seen = super::shard::SeenKeys::default();
        let group: Vec<&InstanceSpec> = idx
            .iter()
            .zip(digests)
            .filter(|&(_, d)| seen.insert(d))
            .map(|(&i, _)| &instances[i])
            .collect();
        let mut cost = crate::engine::plan::cost(&group, timing, dt, batch, memory)?;
        let repeats = (idx.len() - group.len()) as u64;
        cost.instances += repeats;
        cost.held_bytes += 8 * repeats;
        total = total.then(cost)?;
    }
    Ok(total)
}

/// The steps of a job (each instance's own largest stable one under `auto`; a fixed step is
/// checked against every instance) and the cost of the whole plan at those steps, chunk by
/// chunk, before anything runs: every window against the step ceiling, the rings and buffers
/// of a streamed batch against the memory there is, the total steps.
pub struct Plan {
    pub cost: Cost,
    /// One step per instance of the job, in run order.
    pub steps: Vec<f64>,
}

/// Plans a job (see [`Plan`]) to run in streamed batches of `batch` instances, a chunk of
/// [`PLAN_CHUNK`] instances at a time (only the steps are kept).
pub fn choose_step(job: &Job, batch: usize) -> Result<Plan, Error> {
    choose_step_in(job, 0..job.instances.len(), 0, batch)
}

/// Plans the job's instances `part` only (a shard's, or what a checkpoint has not done): the
/// steps are those of the same instances in the whole plan, each being its instance's own. A
/// refusal numbers an instance in the whole run, whose instance `first` the job's first is (a
/// shard's job starts at its part).
pub fn choose_step_in(
    job: &Job,
    part: Range<usize>,
    first: usize,
    batch: usize,
) -> Result<Plan, Error> {
    let n = part.len();
    if n == 0 {
        return Err(Error::input("the run has no instances"));
    }
    let started = std::time::Instant::now();
    let memory = crate::engine::plan::available_memory();
    let batch = batch.clamp(1, n);
    // The steps are refused once, over the whole part, with every instance named by its
    // number in the run.
    let mut check = crate::engine::batch::StepCheck::new("instance", job.timing.step);
    let mut steps = Vec::with_capacity(n);
    let mut total = Cost::none();
    for range in chunks(n) {
        let range = part.start + range.start..part.start + range.end;
        let start = range.start;
        let instances = job.instances.instances(range)?;
        let chunk_steps =
            steps_checked(&instances, &job.timing, &mut check, &|i| first + start + i);
        check.floor()?;
        // Every window, each instance named by its number in the run.
        for (i, (s, &dt)) in instances.iter().zip(&chunk_steps).enumerate() {
            crate::engine::plan::check_window(s, &job.timing, dt, &|| {
                format!("instance {}", first + start + i)
            })?;
        }
        total = total.then(cost_at_steps(
            &instances,
            &chunk_steps,
            &job.timing,
            batch,
            memory,
        )?)?;
        steps.extend(chunk_steps);
    }
    check.verdict()?;
    total.planning_seconds = started.elapsed().as_secs_f64();
    Ok(Plan { cost: total, steps })
}

/// What a streamed run reports.
#[derive(Clone, Copy, Debug)]
pub struct StreamSummary {
    /// The smallest and the largest step of the run's instances.
    pub dt: f64,
    pub dt_largest: f64,
    pub instances: usize,
    /// Distinct instances computed (see [`run_instances`]).
    pub computed: usize,
    pub instance_steps: u64,
    pub diverged: usize,
    pub wall_seconds: f64,
}

/// Runs a job in batches of [`default_batch`], each instance at its step of `steps` (from
/// [`choose_step`]), writing each batch's rows as it finishes. `progress` gets instance-steps
/// done.
pub fn run_streaming(
    job: &Job,
    steps: &[f64],
    backend: &Backend,
    writer: &mut dyn Rows,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamSummary, Error> {
    run_streaming_in(
        job,
        steps,
        backend,
        writer,
        progress,
        default_batch(backend),
    )
}

/// [`run_streaming`] in batches of `batch` instances (each handed to `writer` as it finishes).
pub fn run_streaming_in(
    job: &Job,
    steps: &[f64],
    backend: &Backend,
    writer: &mut dyn Rows,
    progress: &(dyn Fn(u64) + Sync),
    batch: usize,
) -> Result<StreamSummary, Error> {
    let mut summary = StreamSummary {
        dt: steps.iter().copied().fold(f64::INFINITY, f64::min),
        dt_largest: steps.iter().copied().fold(0.0, f64::max),
        instances: 0,
        computed: 0,
        instance_steps: 0,
        diverged: 0,
        wall_seconds: 0.0,
    };
    let n = job.instances.len();
    let batch = batch.max(1);
    for range in (0..n).step_by(batch).map(|s| s..(s + batch).min(n)) {
        let chunk_steps = &steps[range.clone()];
        let chunk = job.instances.instances(range)?;
        let before = summary.instance_steps;
        let out = run_instances(&chunk, chunk_steps, &job.timing, backend, &|d| {
            progress(before + d)
        })?;
        summary.instance_steps += out.instance_steps;
        summary.instances += chunk.len();
        summary.computed += out.computed;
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
