//! Runs a batch on the GPU: uploads coefficients and initial states, fills the frictional-memory
//! rings, integrates in dispatches of a bounded number of steps (many dispatches per submit),
//! reads states and metric sums back once, and reduces them to metrics on the CPU with the same
//! `finish` as the reference. Batches larger than the device's buffer or dispatch limits are
//! split into chunks transparently.

use super::context::GpuContext;
use super::layout::{DispatchParams, GpuCoeffs, GpuState, GpuSums};
use crate::batch::{Batch, InstanceResult};
use crate::error::Error;
use crate::metrics::{finish, Status};
use wgpu::util::DeviceExt;

/// Instance-steps per dispatch to aim for: long enough to hide dispatch overhead, short enough
/// that no dispatch trips a display driver's watchdog (≈ 0.1 s on a slow GPU).
const STEPS_PER_DISPATCH_BUDGET: u64 = 1 << 25;
/// Instance-steps per submit: the progress bar advances once per submit.
const STEPS_PER_SUBMIT_BUDGET: u64 = 1 << 28;
/// Largest chunk, to bound host and device memory whatever the limits.
const MAX_CHUNK: usize = 1 << 21;

/// How many instances of a batch fit one chunk on this device.
pub fn chunk_capacity(ctx: &GpuContext, batch: &Batch) -> usize {
    let limit = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
    let ring_len = batch.ring_len as u64;
    let per_instance: Vec<u64> = if batch.vehicle.is_some() {
        vec![
            std::mem::size_of::<GpuCoeffs>() as u64,
            4 * crate::model::vehicle::N_FULL_STATES as u64,
            4 * crate::metrics::FULL_SUMS_STRIDE as u64,
            4 * 4 * ring_len,
            4 * crate::model::vehicle::MAT_STRIDE as u64,
        ]
    } else {
        vec![
            std::mem::size_of::<GpuCoeffs>() as u64,
            std::mem::size_of::<GpuState>() as u64,
            std::mem::size_of::<GpuSums>() as u64,
            4 * ring_len,
        ]
    };
    let by_buffers = per_instance.iter().map(|b| limit / b).min().unwrap_or(0) as usize;
    let wg = ctx.workgroup_size as u64;
    let max_groups = ctx.limits.max_compute_workgroups_per_dimension as u64;
    let by_dispatch = (max_groups * max_groups * wg).min(u32::MAX as u64) as usize;
    by_buffers.min(by_dispatch).clamp(1, MAX_CHUNK)
}

/// Steps per dispatch for a chunk of `n` instances.
pub fn steps_per_dispatch(n: usize) -> u32 {
    (STEPS_PER_DISPATCH_BUDGET / n.max(1) as u64).clamp(64, 4096) as u32
}

/// Runs every instance of `batch`; `progress` gets the instance-steps done so far.
pub fn run_batch(
    ctx: &GpuContext,
    batch: &Batch,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<InstanceResult>, Error> {
    run_batch_in_chunks(ctx, batch, chunk_capacity(ctx, batch), progress)
}

/// [`run_batch`] with at most `capacity` instances per chunk (≤ the device's capacity).
pub fn run_batch_in_chunks(
    ctx: &GpuContext,
    batch: &Batch,
    capacity: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<InstanceResult>, Error> {
    let capacity = capacity.clamp(1, chunk_capacity(ctx, batch));
    let mut results = Vec::with_capacity(batch.len());
    let mut done_before = 0u64;
    let mut start = 0;
    while start < batch.len() {
        let end = (start + capacity).min(batch.len());
        let chunk_results = if batch.vehicle.is_some() {
            run_full_car_chunk(ctx, batch, start..end, &|d| progress(done_before + d))?
        } else {
            run_chunk(ctx, batch, start..end, &|d| progress(done_before + d))?
        };
        done_before += batch.coeffs[start..end]
            .iter()
            .map(|c| c.k_end as u64)
            .sum::<u64>();
        results.extend(chunk_results);
        start = end;
    }
    Ok(results)
}

fn storage_buffer(ctx: &GpuContext, label: &str, contents: &[u8]) -> wgpu::Buffer {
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

    /// Submits every dispatch, many per submit, reporting progress after each submit.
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
        let per_submit = (STEPS_PER_SUBMIT_BUDGET / (n * self.per_dispatch as u64)).max(1) as usize;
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
            ctx.queue.submit([enc.finish()]);
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| Error::gpu(format!("waiting for the integrator: {e}")))?;
            let k_done = self.params[last - 1].k0 + self.params[last - 1].n_steps;
            progress(coeffs.iter().map(|c| c.k_end.min(k_done) as u64).sum());
            next = last;
        }
        Ok(())
    }
}

/// Runs a chunk of a full-car batch with the seven-DOF kernel (`shaders/full_car.wgsl`).
fn run_full_car_chunk(
    ctx: &GpuContext,
    batch: &Batch,
    range: std::ops::Range<usize>,
    progress: &dyn Fn(u64),
) -> Result<Vec<InstanceResult>, Error> {
    use crate::metrics::{full_car_finish, FullSums, FULL_SUMS_LEN, FULL_SUMS_STRIDE};
    use crate::model::vehicle::MAT_STRIDE;
    let pipelines = ctx.full_car_pipelines()?;
    let vehicle = batch.vehicle.as_ref().expect("full-car batch");
    let coeffs = &batch.coeffs[range.clone()];
    let n = coeffs.len();
    if coeffs.iter().any(|c| c.k_end >= 1 << 24) {
        return Err(Error::input(
            "the GPU's full-car sums count samples in f32, exact to 2^24 steps; shorten the run or raise dt",
        ));
    }
    let gpu_coeffs: Vec<GpuCoeffs> = coeffs.iter().map(|c| c.to_gpu()).collect();
    let states: Vec<f32> = vehicle.initial[range.clone()]
        .iter()
        .flat_map(|y| y.iter().map(|&v| v as f32))
        .collect();
    let matrices: Vec<f32> = vehicle.matrices[range.start * MAT_STRIDE..range.end * MAT_STRIDE]
        .iter()
        .map(|&v| v as f32)
        .collect();
    let coeff_buf = storage_buffer(ctx, "coeffs", bytemuck::cast_slice(&gpu_coeffs));
    let state_buf = storage_buffer(ctx, "full-car states", bytemuck::cast_slice(&states));
    let car_buf = storage_buffer(ctx, "full-car matrices", bytemuck::cast_slice(&matrices));
    let zeros = |label: &str, bytes: usize| {
        ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: bytes as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        })
    };
    let sums_buf = zeros("full-car sums", n * FULL_SUMS_STRIDE * 4);
    let ring_buf = zeros("full-car rings", n * 4 * batch.ring_len * 4);
    let status_buf = zeros("full-car status", n * 2 * 4);
    let plan = DispatchPlan::new(ctx, coeffs, batch);
    let bind_group = plan.bind_group(
        ctx,
        &pipelines.layout,
        "full-car batch",
        &[
            (0, &coeff_buf),
            (1, &state_buf),
            (2, &sums_buf),
            (3, &ring_buf),
            (5, &car_buf),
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
            let mut s: FullSums = [0.0; FULL_SUMS_LEN];
            for (j, v) in s.iter_mut().enumerate() {
                *v = sums[i * FULL_SUMS_STRIDE + j] as f64;
            }
            InstanceResult {
                status: st,
                metrics: full_car_finish(c, &s, st),
            }
        })
        .collect())
}

fn run_chunk(
    ctx: &GpuContext,
    batch: &Batch,
    range: std::ops::Range<usize>,
    progress: &dyn Fn(u64),
) -> Result<Vec<InstanceResult>, Error> {
    let coeffs = &batch.coeffs[range.clone()];
    let n = coeffs.len();
    let gpu_coeffs: Vec<GpuCoeffs> = coeffs.iter().map(|c| c.to_gpu()).collect();
    let states: Vec<GpuState> = batch.initial[range]
        .iter()
        .map(|y| GpuState {
            car: [y[0] as f32, y[1] as f32, y[2] as f32, y[3] as f32],
            hyd: [y[4] as f32, y[5] as f32, y[6] as f32, y[7] as f32],
            road: [y[8] as f32, y[9] as f32],
            status: 0,
            diverged_step: 0,
        })
        .collect();
    let coeff_buf = storage_buffer(ctx, "coeffs", bytemuck::cast_slice(&gpu_coeffs));
    let state_buf = storage_buffer(ctx, "states", bytemuck::cast_slice(&states));
    let sums_buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("sums"),
        size: (n * std::mem::size_of::<GpuSums>()) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let ring_buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("ring"),
        size: (n * batch.ring_len * 4) as u64,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });

    let plan = DispatchPlan::new(ctx, coeffs, batch);
    let bind_group = plan.bind_group(
        ctx,
        &ctx.layout,
        "batch",
        &[
            (0, &coeff_buf),
            (1, &state_buf),
            (2, &sums_buf),
            (3, &ring_buf),
        ],
    );
    plan.run(
        ctx,
        &ctx.init_ring,
        &ctx.integrate,
        &bind_group,
        coeffs,
        progress,
    )?;

    let states: Vec<GpuState> = read_back(ctx, &state_buf)?;
    let sums: Vec<GpuSums> = read_back(ctx, &sums_buf)?;
    Ok(coeffs
        .iter()
        .zip(states.iter().zip(&sums))
        .map(|(c, (st, s))| {
            let status = if st.status == 0 {
                Status::Ok
            } else {
                Status::Diverged {
                    step: st.diverged_step as u64,
                }
            };
            InstanceResult {
                status,
                metrics: finish(c, &s.to_sums(), status),
            }
        })
        .collect())
}
