//! The cost of a plan, computed before anything is allocated or run: the steps of every
//! instance (checked against [`MAX_STEPS`]), the memory of the rings and buffers, and the
//! estimated time on the chosen backend. A plan that cannot finish is refused with a message
//! naming the cause.

// Comparisons are written `!(x >= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::batch::{InstanceSpec, Timing};
use crate::error::Error;
use crate::model::coeffs::metrics_window;
use crate::model::{MetricValues, ModelKind};
use crate::params::Param;
use std::borrow::Borrow;

/// Most steps one instance may take: every step index and ring slot fits an i32 on the GPU
/// (the delayed-force interpolation forms k + ⌊stage − T/dt⌋ signed) and a u32 in the records.
pub const MAX_STEPS: u64 = i32::MAX as u64;

/// Most instance-steps one plan may take (about a day on a data-centre GPU at 10¹⁰/s).
pub const MAX_INSTANCE_STEPS: u64 = 1_000_000_000_000_000;

/// The metrics window of every instance at step `dt`, each checked: it must hold samples (for
/// a sine input, a whole period) and fit [`MAX_STEPS`].
pub fn check_windows<S: Borrow<InstanceSpec>>(
    instances: &[S],
    timing: &Timing,
    dt: f64,
) -> Result<Vec<(u64, u64)>, Error> {
    instances
        .iter()
        .enumerate()
        .map(|(i, s)| check_window(s.borrow(), timing, dt, &|| format!("instance {i}")))
        .collect()
}

/// One instance's metrics window at step `dt`, checked as [`check_windows`] checks it; an
/// error names the instance as `who` ("instance 35", "point 12").
pub fn check_window(
    s: &InstanceSpec,
    timing: &Timing,
    dt: f64,
    who: &dyn Fn() -> String,
) -> Result<(u64, u64), Error> {
    let (k_start, k_end) =
        metrics_window(s.modes, &s.params, dt, timing.settle_time, timing.duration);
    if k_end > MAX_STEPS || !(timing.duration / dt < MAX_STEPS as f64) {
        return Err(Error::input(format!(
            "{}: duration = {} s at dt = {dt:e} s is {:.3e} steps, more than the {MAX_STEPS} one \
             instance may take; shorten the run or raise dt",
            who(),
            timing.duration,
            timing.duration / dt
        )));
    }
    if k_end <= k_start {
        return Err(Error::input(format!(
            "{}: the metrics window [settle_time, duration) holds no whole input period ({}); make \
             duration − settle_time at least one period",
            who(),
            super::batch::describe(&s.params)
        )));
    }
    Ok((k_start, k_end))
}

/// What a plan costs.
#[derive(Clone, Debug, PartialEq)]
pub struct Cost {
    /// The smallest and the largest step of the plan's instances (each instance takes its own).
    pub dt: f64,
    pub dt_largest: f64,
    pub instances: u64,
    /// Distinct instances, those the engine computes (equal ones in a batch run once).
    pub computed: u64,
    pub instance_steps: u64,
    /// The instance-steps weighted by each model's cost per step relative to the quarter car
    /// ([`relative_step_cost`]): what a backend's quarter-car rate divides into a time.
    pub work: f64,
    /// Samples in each instance's frictional-memory ring.
    pub ring_len: u64,
    /// Bytes the engine holds at once (host and device, the largest streamed batch).
    pub peak_bytes: u64,
    /// Bytes one instance of a streamed batch takes (the largest of the plan's instances).
    pub instance_bytes: u64,
    /// Bytes held for the whole run, whatever the batch (each instance's step, the rows of a
    /// study's output): [`Cost::at_batch`] adds them to a batch's.
    pub held_bytes: u64,
    /// Seconds the planning took (measured), which an estimate of the whole run includes.
    pub planning_seconds: f64,
    /// Bytes the planning itself held at its peak (the pass over the whole run, a chunk of
    /// instances, the instances' source): the memory at once is the larger of it and a
    /// batch's.
    pub planning_bytes: u64,
}

/// The cost of one step of an instance relative to one step of the semi-active quarter car,
/// measured on the CPU reference (CPU time of 2·10⁴-instance designs, benches/README.md): the
/// passive quarter car integrates no hydraulics (0.46 of a step; 0.52 on lavapipe), the
/// drive has no wheel or body but the same hydraulics, spool and demand (1.0), and the
/// seven-DOF car 38 states, four corners and four rings (about 6).
pub fn relative_step_cost(modes: crate::model::Modes) -> f64 {
    match modes.model {
        ModelKind::QuarterCar if !modes.control.has_friction_damper() => 0.5,
        ModelKind::QuarterCar => 1.0,
        ModelKind::HydraulicDrive => 1.0,
        ModelKind::FullCar => 6.0,
    }
}

impl Cost {
    /// Nothing yet, at step `dt`.
    pub fn empty(dt: f64) -> Cost {
        Cost {
            dt,
            dt_largest: dt,
            instances: 0,
            computed: 0,
            instance_steps: 0,
            work: 0.0,
            ring_len: 0,
            peak_bytes: 0,
            instance_bytes: 0,
            held_bytes: 0,
            planning_seconds: 0.0,
            planning_bytes: 0,
        }
    }

    /// Nothing yet, at no step: the start of a plan whose steps come with its parts.
    pub fn none() -> Cost {
        Cost {
            dt: f64::INFINITY,
            dt_largest: 0.0,
            ..Cost::empty(0.0)
        }
    }

    /// The cost of this plan and another one run after it (streamed batches): steps add up,
    /// memory is the larger of the two. Refused past [`MAX_INSTANCE_STEPS`].
    pub fn then(self, other: Cost) -> Result<Cost, Error> {
        let instance_steps = self
            .instance_steps
            .checked_add(other.instance_steps)
            .filter(|&t| t <= MAX_INSTANCE_STEPS)
            .ok_or_else(|| too_many_steps(self.instances + other.instances))?;
        Ok(Cost {
            dt: self.dt.min(other.dt),
            dt_largest: self.dt_largest.max(other.dt_largest),
            instances: self.instances + other.instances,
            computed: self.computed + other.computed,
            instance_steps,
            work: self.work + other.work,
            ring_len: self.ring_len.max(other.ring_len),
            peak_bytes: self.peak_bytes.max(other.peak_bytes),
            instance_bytes: self.instance_bytes.max(other.instance_bytes),
            held_bytes: self.held_bytes + other.held_bytes,
            planning_seconds: self.planning_seconds + other.planning_seconds,
            planning_bytes: self.planning_bytes.max(other.planning_bytes),
        })
    }

    /// The same plan streamed in batches of `batch` instances (at most the plan's own), with
    /// what the whole run holds besides.
    pub fn at_batch(&self, batch: usize) -> Cost {
        let batch = (batch as u64).clamp(1, self.instances.max(1));
        // Every instance of a batch is held as specified; the engine's share only for the
        // distinct ones (a study's baseline repeats at every point).
        let specs = SPEC_BYTES.min(self.instance_bytes);
        let distinct = self.computed as f64 / self.instances.max(1) as f64;
        let per = specs as f64 + (self.instance_bytes - specs) as f64 * distinct;
        let running = ((per * batch as f64) as u64).saturating_add(self.held_bytes);
        Cost {
            peak_bytes: running.max(self.planning_bytes),
            ..self.clone()
        }
    }

    /// Seconds the plan takes at `rate` quarter-car instance-steps per second.
    pub fn seconds_at(&self, rate: f64) -> f64 {
        self.work / rate
    }
}

fn too_many_steps(instances: u64) -> Error {
    Error::input(format!(
        "the plan is more than {:e} instance-steps ({instances} instances); split it or raise dt",
        MAX_INSTANCE_STEPS as f64
    ))
}

/// Bytes of one instance as specified (its case, modes and every parameter).
const SPEC_BYTES: u64 = std::mem::size_of::<super::batch::InstanceSpec>() as u64;

/// Words one instance needs on the host and the device (coefficients, state, compensation,
/// road generators, sums and their compensation, model data, rings), at `ring_len` samples per
/// ring.
fn bytes_per_instance(model: ModelKind, ring_len: u64) -> u64 {
    let (state, road, sums, data, rings) = match model {
        ModelKind::QuarterCar => (8, 6, 20, 0, 1),
        ModelKind::HydraulicDrive => (8, 0, 8, 0, 0),
        ModelKind::FullCar => (30, 24, 48, crate::model::vehicle::VEHICLE_STRIDE as u64, 4),
    };
    let coeffs = std::mem::size_of::<crate::model::Coeffs>() as u64;
    // The batch's instances as specified and their copy for the engine's step group, besides
    // the coefficients, states, data and results (measured: 5.1 KiB an instance of a
    // quarter-car batch of 2¹⁵ on the CPU reference, of which this accounts for all but 3 %).
    let host =
        2 * SPEC_BYTES + coeffs + 8 * (state + data) + std::mem::size_of::<MetricValues>() as u64;
    let device = coeffs / 2 + 4 * (2 * state + road + 2 * sums + data + 2) + 4 * rings * ring_len;
    host + device
}

/// The cost of running `instances` at step `dt`, streamed in batches of at most `batch`
/// instances; refused where the steps overflow or the memory exceeds `memory_limit` bytes.
pub fn cost<S: Borrow<InstanceSpec>>(
    instances: &[S],
    timing: &Timing,
    dt: f64,
    batch: usize,
    memory_limit: u64,
) -> Result<Cost, Error> {
    let windows = check_windows(instances, timing, dt)?;
    let instance_steps = windows
        .iter()
        .try_fold(0u64, |acc, w| acc.checked_add(w.1))
        .filter(|&t| t <= MAX_INSTANCE_STEPS)
        .ok_or_else(|| too_many_steps(instances.len() as u64))?;
    let work = windows
        .iter()
        .zip(instances)
        .map(|(w, s)| w.1 as f64 * relative_step_cost(s.borrow().modes))
        .sum();
    let max_delay = instances
        .iter()
        .map(|s| s.borrow().params[Param::FrictionDelay])
        .fold(0.0, f64::max);
    let ring_len = (max_delay / dt).ceil() + 2.0;
    if !(ring_len <= MAX_STEPS as f64) {
        return Err(Error::input(format!(
            "friction_delay = {max_delay} s at dt = {dt:e} s needs a frictional-memory ring of {ring_len:e} samples \
             per instance; raise dt"
        )));
    }
    let ring_len = ring_len as u64;
    let model = instances
        .first()
        .map(|s| s.borrow().modes.model)
        .unwrap_or(ModelKind::QuarterCar);
    let per = bytes_per_instance(model, ring_len);
    // A streamed batch of `batch` instances at once, whichever chunk of the plan this is.
    let peak_bytes = per.saturating_mul(batch.max(1) as u64);
    if peak_bytes > memory_limit {
        return Err(Error::input(format!(
            "the run needs about {:.1} GiB at once ({} instances per batch × {:.1} KiB, rings of {ring_len} samples), \
             more than the {:.1} GiB available; raise dt, shorten friction_delay or run fewer instances",
            peak_bytes as f64 / (1u64 << 30) as f64,
            batch,
            per as f64 / 1024.0,
            memory_limit as f64 / (1u64 << 30) as f64
        )));
    }
    Ok(Cost {
        dt,
        dt_largest: dt,
        instances: instances.len() as u64,
        computed: instances.len() as u64,
        instance_steps,
        work,
        ring_len,
        peak_bytes,
        instance_bytes: per,
        // Each instance's step, kept until the end.
        held_bytes: 8 * instances.len() as u64,
        planning_seconds: 0.0,
        planning_bytes: 0,
    })
}

/// Memory a run may use: what the machine reports available (Linux `MemAvailable`), else 8 GiB.
pub fn available_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(8 << 30)
}
