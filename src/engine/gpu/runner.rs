//! The one GPU chunk runner, for every model: uploads coefficients, initial states and model
//! data, fills the frictional-memory rings, integrates in dispatches of a bounded number of steps
//! (many dispatches per submit), reads the metric sums back once, and reduces them to metrics on
//! the CPU with the model's own `finish`, the same as the reference. Batches larger than the
//! device's buffer or dispatch limits are split into chunks transparently.

use super::context::GpuContext;
use super::layout::{
    mode_key, rings, specialise_fn, state_words, sum_vec4s, DispatchParams, GpuCoeffs,
    Specialisation, SUM_BLOCK,
};
use crate::engine::batch::{finish, Batch, InstanceResult};
use crate::error::Error;
use crate::model::Status;
use wgpu::util::DeviceExt;

/// Instance-steps per dispatch to aim for: long enough to hide dispatch overhead, short enough
/// that no dispatch trips a display driver's watchdog (≈ 0.1 s on a slow GPU).
const STEPS_PER_DISPATCH_BUDGET: u64 = 1 << 25;
/// Instance-steps of the first submit of a chunk; later submits are sized by measurement.
const STEPS_PER_SUBMIT_BUDGET: u64 = 1 << 26;
/// Wall time a submit aims for: long enough that queuing costs nothing, short enough that the
/// progress bar moves and a device watchdog never fires.
const SUBMIT_SECONDS: f64 = 0.5;
/// Largest chunk, to bound host and device memory whatever the limits.
const MAX_CHUNK: usize = 1 << 21;

/// Bytes of each per-instance buffer of a batch (coefficients, state with compensation, sums
/// with compensation, rings, model data, status).
fn per_instance_bytes(batch: &Batch, model: crate::model::ModelKind) -> [u64; 6] {
    [
        std::mem::size_of::<GpuCoeffs>() as u64,
        4 * (2 * state_words(model) + crate::engine::gpu::layout::road_words(model)) as u64,
        32 * sum_vec4s(model) as u64,
        4 * (rings(model) * batch.ring_len) as u64,
        4 * batch.data_len as u64,
        8,
    ]
}

/// How many instances of a batch fit one chunk on this device.
pub fn chunk_capacity(ctx: &GpuContext, batch: &Batch) -> usize {
    let limit = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    let by_buffers = (0..batch.len())
        .map(|i| batch.model(i))
        .collect::<std::collections::HashSet<_>>()
        .into_iter()
        .flat_map(|m| per_instance_bytes(batch, m))
        .filter(|&b| b > 0)
        .map(|b| limit / b)
        .min()
        .unwrap_or(0) as usize;
    let wg = ctx.workgroup_size as u64;
    let max_groups = ctx.limits.max_compute_workgroups_per_dimension as u64;
    let by_dispatch = (max_groups * max_groups * wg).min(u32::MAX as u64) as usize;
    by_buffers.min(by_dispatch).clamp(1, MAX_CHUNK)
}

/// Steps per dispatch for a chunk of `n` instances: a multiple of the sums' fold block.
pub fn steps_per_dispatch(n: usize) -> u32 {
    let steps = (STEPS_PER_DISPATCH_BUDGET / n.max(1) as u64).clamp(256, 4096) as u32;
    steps / SUM_BLOCK * SUM_BLOCK
}

/// Runs every instance of `batch`; `progress` gets the instance-steps done so far.
pub fn run_batch(
    ctx: &GpuContext,
    batch: &Batch,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<InstanceResult>, Error> {
    run_batch_in_chunks(ctx, batch, chunk_capacity(ctx, batch), None, progress)
}

/// [`run_batch`] with a given specialisation (None: the context's).
pub fn run_batch_specialised(
    ctx: &GpuContext,
    batch: &Batch,
    how: Option<Specialisation>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<InstanceResult>, Error> {
    run_batch_in_chunks(ctx, batch, chunk_capacity(ctx, batch), how, progress)
}

/// `Auto` made definite for one group.
fn resolve(how: Specialisation, group: &Batch) -> Specialisation {
    match how {
        Specialisation::Auto if super::layout::full_specialisation_pays(group.instance_steps()) => {
            Specialisation::Full
        }
        Specialisation::Auto => Specialisation::Modes,
        other => other,
    }
}

/// Builds (or finds in the cache) every pipeline `batch` will run with, so that a timed run
/// that follows compiles nothing.
pub fn compile_for(ctx: &GpuContext, batch: &Batch) -> Result<(), Error> {
    for (_, groups) in chunk_groups(batch, chunk_capacity(ctx, batch)) {
        for idx in &groups {
            let sub = batch.subset(idx);
            let model = sub.model(0);
            let how = resolve(ctx.specialisation, &sub);
            let gpu: Vec<GpuCoeffs> = sub.coeffs.iter().map(|c| c.to_gpu()).collect();
            let data: Vec<f32> = sub.data.iter().map(|&v| v as f32).collect();
            ctx.pipelines_for(model, &specialise_fn(model, &gpu, &data, sub.data_len, how))?;
        }
    }
    Ok(())
}

/// The chunks of a batch (at most `capacity` instances each) and, in each, the groups of
/// instances that share a pipeline (one model, one set of modes), in a fixed order.
fn chunk_groups(batch: &Batch, capacity: usize) -> Vec<(std::ops::Range<usize>, Vec<Vec<usize>>)> {
    (0..batch.len())
        .step_by(capacity.max(1))
        .map(|start| {
            let end = (start + capacity.max(1)).min(batch.len());
            let mut groups: std::collections::BTreeMap<[u32; 6], Vec<usize>> = Default::default();
            for i in start..end {
                groups
                    .entry(mode_key(&batch.coeffs[i]))
                    .or_default()
                    .push(i);
            }
            (start..end, groups.into_values().collect())
        })
        .collect()
}

/// [`run_batch`] with at most `capacity` instances per chunk (≤ the device's capacity). Each
/// chunk runs group by group: the instances of one model and one set of modes share a
/// pipeline specialised to them.
pub fn run_batch_in_chunks(
    ctx: &GpuContext,
    batch: &Batch,
    capacity: usize,
    how: Option<Specialisation>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<InstanceResult>, Error> {
    let capacity = capacity.clamp(1, chunk_capacity(ctx, batch));
    let mut results = Vec::with_capacity(batch.len());
    let mut done_before = 0u64;
    for (chunk, groups) in chunk_groups(batch, capacity) {
        let mut chunk_results = vec![None; chunk.len()];
        let mut done_in_chunk = 0u64;
        for idx in &groups {
            let sub = batch.subset(idx);
            let before = done_before + done_in_chunk;
            let results = run_splitting(ctx, &sub, how, &|d| progress(before + d))?;
            done_in_chunk += sub.instance_steps();
            for (&i, r) in idx.iter().zip(results) {
                chunk_results[i - chunk.start] = Some(r);
            }
        }
        done_before += batch.coeffs[chunk]
            .iter()
            .map(|c| c.k_end as u64)
            .sum::<u64>();
        results.extend(chunk_results.into_iter().flatten());
    }
    Ok(results)
}

/// Times a batch was split because the device ran out of memory (for the metadata).
static OUT_OF_MEMORY_SPLITS: std::sync::atomic::AtomicUsize =
    std::sync::atomic::AtomicUsize::new(0);

/// How many times this process split a GPU batch that did not fit the device's memory.
pub fn out_of_memory_splits() -> usize {
    OUT_OF_MEMORY_SPLITS.load(std::sync::atomic::Ordering::SeqCst)
}

/// Runs one group (one model, one set of modes); where the device cannot allocate its
/// buffers, runs each half instead, down to one instance. Every instance's result is its own,
/// so the split changes no digit.
fn run_splitting(
    ctx: &GpuContext,
    sub: &Batch,
    how: Option<Specialisation>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<InstanceResult>, Error> {
    let model = sub.model(0);
    let spec = resolve(how.unwrap_or(ctx.specialisation), sub);
    match run_chunk(ctx, sub, model, spec, progress) {
        Err(e) if e.kind == crate::error::ErrorKind::GpuOutOfMemory && sub.len() > 1 => {
            if OUT_OF_MEMORY_SPLITS.fetch_add(1, std::sync::atomic::Ordering::SeqCst) == 0 {
                crate::say!(
                    "warning: {}; running the batch of {} instances in halves (the metadata records how often)",
                    e.message,
                    sub.len()
                );
            }
            let half = sub.len() / 2;
            let first: Vec<usize> = (0..half).collect();
            let second: Vec<usize> = (half..sub.len()).collect();
            let a = sub.subset(&first);
            let b = sub.subset(&second);
            let done_a = a.instance_steps();
            let mut out = run_splitting(ctx, &a, how, progress)?;
            out.extend(run_splitting(ctx, &b, how, &|d| progress(done_a + d))?);
            Ok(out)
        }
        other => other,
    }
}

/// The instances above which an allocation is made to fail, for the test of the split
/// (`FRICTIONMAP_INJECT_GPU_OOM=N`).
fn injected_memory_limit() -> Option<usize> {
    std::env::var("FRICTIONMAP_INJECT_GPU_OOM")
        .ok()
        .and_then(|v| v.trim().parse::<usize>().ok())
}

/// A storage buffer holding `contents` (at least 4 bytes: wgpu refuses empty bindings).
fn storage_buffer(ctx: &GpuContext, label: &str, contents: &[u8]) -> wgpu::Buffer {
    let padded;
    let contents = if contents.is_empty() {
        padded = [0u8; 4];
        &padded[..]
    } else {
        contents
    };
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
        })
}

fn read_back<T: bytemuck::Pod>(ctx: &GpuContext, buffer: &wgpu::Buffer) -> Result<Vec<T>, Error> {
    let size = buffer.size();
    let staging = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut enc = ctx
        .device
        .create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("readback"),
        });
    enc.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    ctx.queue.submit([enc.finish()]);
    let slice = staging.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| Error::gpu(format!("waiting for the readback: {e}")))?;
    rx.recv()
        .map_err(|e| Error::gpu(format!("readback lost: {e}")))?
        .map_err(|e| Error::gpu(format!("mapping the readback: {e}")))?;
    let view = slice
        .get_mapped_range()
        .map_err(|e| Error::gpu(format!("reading the readback: {e}")))?;
    let out = bytemuck::cast_slice::<u8, T>(&view).to_vec();
    drop(view);
    staging.unmap();
    Ok(out)
}

/// The dispatches of one chunk: a DispatchParams per dispatch (index 0 for the init kernel)
/// at the uniform offset alignment, bound with dynamic offsets.
struct DispatchPlan {
    params: Vec<DispatchParams>,
    stride: usize,
    groups: (u32, u32),
    per_dispatch: u32,
    uniform: wgpu::Buffer,
}

impl DispatchPlan {
    fn new(ctx: &GpuContext, coeffs: &[crate::model::Coeffs], batch: &Batch) -> DispatchPlan {
        let n = coeffs.len();
        let total_steps = coeffs.iter().map(|c| c.k_end).max().unwrap_or(0);
        let per_dispatch = steps_per_dispatch(n);
        let wg = ctx.workgroup_size as usize;
        let groups = n.div_ceil(wg);
        let max_groups = ctx.limits.max_compute_workgroups_per_dimension as usize;
        let gx = groups.min(max_groups);
        let gy = groups.div_ceil(gx);
        let base = DispatchParams {
            k0: 0,
            n_steps: 0,
            n_instances: n as u32,
            ring_len: batch.ring_len as u32,
            dt: batch.dt as f32,
            row_width: (gx * wg) as u32,
            one: 1.0,
            _pad1: 0,
        };
        let mut params = vec![base];
        let mut k0 = 0u32;
        while k0 < total_steps {
            let steps = per_dispatch.min(total_steps - k0);
            params.push(DispatchParams {
                k0,
                n_steps: steps,
                ..base
            });
            k0 += steps;
        }
        let size = std::mem::size_of::<DispatchParams>();
        let stride = (ctx.device.limits().min_uniform_buffer_offset_alignment as usize).max(size);
        let mut bytes = vec![0u8; stride * params.len()];
        for (i, p) in params.iter().enumerate() {
            bytes[i * stride..i * stride + size].copy_from_slice(bytemuck::bytes_of(p));
        }
        let uniform = ctx
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("dispatch params"),
                contents: &bytes,
                usage: wgpu::BufferUsages::UNIFORM,
            });
        DispatchPlan {
            params,
            stride,
            groups: (gx as u32, gy as u32),
            per_dispatch,
            uniform,
        }
    }

    /// The bind group of a chunk: storage buffers at their bindings, DispatchParams at 4.
    fn bind_group(
        &self,
        ctx: &GpuContext,
        layout: &wgpu::BindGroupLayout,
        label: &str,
        storage: &[(u32, &wgpu::Buffer)],
    ) -> wgpu::BindGroup {
        let mut entries: Vec<wgpu::BindGroupEntry> = storage
            .iter()
            .map(|&(binding, buffer)| wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        entries.push(self.uniform_entry(4));
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(label),
            layout,
            entries: &entries,
        })
    }

    fn uniform_entry(&self, binding: u32) -> wgpu::BindGroupEntry<'_> {
        wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                buffer: &self.uniform,
                offset: 0,
                size: wgpu::BufferSize::new(std::mem::size_of::<DispatchParams>() as u64),
            }),
        }
    }

    /// Submits every dispatch, many per submit, with the next submit queued while the device
    /// runs the current one (the host waits for submit k only after queuing k + 1). The number
    /// of dispatches per submit adapts to the adapter: it starts from an instance-step budget
    /// and is rescaled from each finished submit's wall time toward [`SUBMIT_SECONDS`].
    /// Progress is reported as each submit finishes. Where dispatches are cut is fixed by the
    /// plan, so none of this changes a result.
    fn run(
        &self,
        ctx: &GpuContext,
        init: &wgpu::ComputePipeline,
        integrate: &wgpu::ComputePipeline,
        bind_group: &wgpu::BindGroup,
        coeffs: &[crate::model::Coeffs],
        progress: &dyn Fn(u64),
    ) -> Result<(), Error> {
        let n = coeffs.len() as u64;
        let mut per_submit =
            (STEPS_PER_SUBMIT_BUDGET / (n * self.per_dispatch as u64)).max(1) as usize;
        let wait = |index: wgpu::SubmissionIndex| {
            ctx.device
                .poll(wgpu::PollType::Wait {
                    submission_index: Some(index),
                    timeout: None,
                })
                .map(drop)
                .map_err(|e| Error::gpu(format!("waiting for the integrator: {e}")))
        };
        let report = |last: usize| {
            let k_done = self.params[last - 1].k0 + self.params[last - 1].n_steps;
            progress(coeffs.iter().map(|c| c.k_end.min(k_done) as u64).sum());
        };
        // (submission, its last dispatch + 1, its dispatches, when it was queued)
        let mut in_flight: Option<(wgpu::SubmissionIndex, usize, usize, std::time::Instant)> = None;
        let mut last_done = std::time::Instant::now();
        let mut next = 0usize;
        while next < self.params.len() {
            let last = (next + per_submit).min(self.params.len());
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("integrate"),
                });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("integrate"),
                    timestamp_writes: None,
                });
                for d in next..last {
                    pass.set_pipeline(if d == 0 { init } else { integrate });
                    pass.set_bind_group(0, bind_group, &[(d * self.stride) as u32]);
                    pass.dispatch_workgroups(self.groups.0, self.groups.1, 1);
                }
            }
            let queued = std::time::Instant::now();
            let index = ctx.queue.submit([enc.finish()]);
            if let Some((prev, prev_last, prev_count, prev_queued)) =
                in_flight.replace((index, last, last - next, queued))
            {
                wait(prev)?;
                report(prev_last);
                // The previous submit started once it was queued and the one before it had
                // finished (about when the last wait returned), and has just ended.
                let started = prev_queued.max(last_done);
                last_done = std::time::Instant::now();
                let secs = (last_done - started).as_secs_f64().max(1e-4);
                let scaled = (prev_count as f64 * SUBMIT_SECONDS / secs).round() as usize;
                per_submit = scaled.clamp(1, 4 * prev_count.max(1));
            }
            next = last;
        }
        if let Some((index, last, _, _)) = in_flight {
            wait(index)?;
            report(last);
        }
        Ok(())
    }
}

/// Runs every instance of a batch of one model and one set of modes with a pipeline
/// specialised to what they share.
fn run_chunk(
    ctx: &GpuContext,
    batch: &Batch,
    model: crate::model::ModelKind,
    how: Specialisation,
    progress: &dyn Fn(u64),
) -> Result<Vec<InstanceResult>, Error> {
    let range = 0..batch.len();
    let coeffs = &batch.coeffs[range.clone()];
    let n = coeffs.len();
    let words = state_words(model);
    let per_instance = 2 * words + crate::engine::gpu::layout::road_words(model);
    let gpu_coeffs: Vec<GpuCoeffs> = coeffs.iter().map(|c| c.to_gpu()).collect();

    // Each instance's state, then its (zero) compensation and its road generators (set by
    // the init kernel).
    let mut states = vec![0.0f32; n * per_instance];
    for (j, i) in range.clone().enumerate() {
        for w in 0..words {
            states[j * per_instance + w] = batch.initial[i * batch.state_len + w] as f32;
        }
    }
    let data: Vec<f32> = batch.data[range.start * batch.data_len..range.end * batch.data_len]
        .iter()
        .map(|&v| v as f32)
        .collect();
    // The device reads the model data structure-of-arrays: word w of instance i at w·n + i.
    let stride = crate::engine::gpu::layout::data_words(model);
    let mut data_soa = vec![0.0f32; stride * n];
    for i in 0..n {
        for w in 0..stride {
            data_soa[w * n + i] = data[i * batch.data_len + w];
        }
    }
    let pipelines = ctx.pipelines_for(
        model,
        &specialise_fn(model, &gpu_coeffs, &data, batch.data_len, how),
    )?;
    let zeros = |label: &str, bytes: usize| {
        ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes.max(4) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    };
    let n_vec4 = sum_vec4s(model);
    if injected_memory_limit().is_some_and(|limit| n > limit) {
        return Err(Error::gpu_out_of_memory(format!(
            "the device could not allocate {n} instances' buffers (injected: FRICTIONMAP_INJECT_GPU_OOM)"
        )));
    }
    // An allocation the device cannot make is reported, not fatal: the caller splits the batch.
    let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let coeff_buf = storage_buffer(ctx, "coeffs", bytemuck::cast_slice(&gpu_coeffs));
    let state_buf = storage_buffer(ctx, "states", bytemuck::cast_slice(&states));
    let data_buf = storage_buffer(ctx, "model data", bytemuck::cast_slice(&data_soa));
    let sums_buf = zeros("sums", n * 2 * n_vec4 * 16);
    let ring_buf = zeros("rings", n * rings(model) * batch.ring_len * 4);
    let status_buf = zeros("status", n * 2 * 4);
    if let Some(e) = pollster::block_on(scope.pop()) {
        return Err(Error::gpu_out_of_memory(format!(
            "the device could not allocate {n} instances' buffers: {e}"
        )));
    }
    let plan = DispatchPlan::new(ctx, coeffs, batch);
    let bind_group = plan.bind_group(
        ctx,
        &ctx.layout,
        model.name(),
        &[
            (0, &coeff_buf),
            (1, &state_buf),
            (2, &sums_buf),
            (3, &ring_buf),
            (5, &data_buf),
            (6, &status_buf),
        ],
    );
    plan.run(
        ctx,
        &pipelines.init,
        &pipelines.integrate,
        &bind_group,
        coeffs,
        progress,
    )?;
    let sums: Vec<f32> = read_back(ctx, &sums_buf)?;
    let status: Vec<u32> = read_back(ctx, &status_buf)?;
    let slots = 4 * n_vec4;
    Ok(coeffs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let st = if status[2 * i] == 0 {
                Status::Ok
            } else {
                Status::Diverged {
                    step: status[2 * i + 1] as u64,
                }
            };
            // The running sum is total − compensation (Kahan), formed in f64.
            let base = i * 2 * slots;
            let s: Vec<f64> = (0..slots)
                .map(|j| sums[base + j] as f64 - sums[base + slots + j] as f64)
                .collect();
            InstanceResult {
                status: st,
                dt: batch.dt,
                metrics: finish(model, c, &s, st),
            }
        })
        .collect())
}
