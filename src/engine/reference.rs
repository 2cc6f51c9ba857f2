//! The CPU reference integrator: f64, fixed-step classical RK4 (docs/model.md §3), generic over the
//! [`Model`]: one instance at a time with its own frictional-memory rings, instances in parallel
//! over all cores with rayon. Deterministic: each instance depends only on its own coefficients,
//! so the same batch gives bit-identical results whatever the thread count. The GPU is held
//! against it.

use super::batch::{Batch, InstanceResult};
use crate::model::friction::{delayed_normal_force, ring_slot};
use crate::model::hydraulic_drive::HydraulicDrive;
use crate::model::quarter_car::{Observables, QuarterCar, State};
use crate::model::vehicle::{FullCar, FullObservables, FullState};
use crate::model::{empty_sums, Coeffs, Forces, Model, ModelKind, Status, MAX_RINGS};
use crate::numerics::rk4;
use rayon::prelude::*;

/// Integrates one instance of model `M` from `y0` over steps 0..k_end, calling
/// `observe(k, y, obs)` at every step boundary k (before the step from t_k), and returns the
/// final state and the status. The state is tested for finiteness before the right-hand side
/// sees it, and against the model's bounds after, so no state however wild reaches the physics
/// unchecked or ends other than as `Diverged`.
pub fn integrate_model<M: Model>(
    c: &Coeffs,
    data: &[f64],
    dt: f64,
    ring_len: usize,
    y0: &M::State,
    mut observe: impl FnMut(u64, &M::State, &M::Obs),
) -> (M::State, Status) {
    let mut y = *y0;
    let f0 = M::recorded_normal_forces(c, &y);
    let rings = M::N_RINGS;
    let len = ring_len.max(1);
    let mut history: Vec<Vec<f64>> = (0..rings).map(|j| vec![f0[j]; len]).collect();
    let mut roads = M::road_start(c);
    for k in 0..c.k_end as u64 {
        if y.as_ref().iter().any(|v| !v.is_finite()) {
            return (y, Status::Diverged { step: k });
        }
        let inputs = M::step_inputs(c, k, &mut roads);
        let mut slopes = [M::zero_state(); 4];
        let mut stage_y = y;
        for s in 0..4 {
            if s > 0 {
                let (yi, prev) = (y.as_ref(), slopes[s - 1].as_ref());
                for (i, v) in stage_y.as_mut().iter_mut().enumerate() {
                    *v = yi[i] + dt * rk4::C[s] * prev[i];
                }
            }
            let mut f_n: Forces = [0.0; MAX_RINGS];
            for (j, h) in history.iter().enumerate() {
                f_n[j] = delayed_normal_force(h, k, rk4::C[s], c.delay_steps);
            }
            let (dy, obs) = M::rhs(c, data, &stage_y, k, rk4::C[s], &inputs, &f_n);
            if s == 0 {
                if M::out_of_bounds(c, &y, &obs) {
                    return (y, Status::Diverged { step: k });
                }
                observe(k, &y, &obs);
            }
            slopes[s] = dy;
        }
        let ys = y.as_mut();
        for (i, v) in ys.iter_mut().enumerate() {
            *v += dt
                * (rk4::B[0] * slopes[0].as_ref()[i]
                    + rk4::B[1] * slopes[1].as_ref()[i]
                    + rk4::B[2] * slopes[2].as_ref()[i]
                    + rk4::B[3] * slopes[3].as_ref()[i]);
        }
        if rings > 0 {
            let f = M::recorded_normal_forces(c, &y);
            let slot = ring_slot(k + 1, len);
            for (j, h) in history.iter_mut().enumerate() {
                h[slot] = f[j];
            }
        }
    }
    (y, Status::Ok)
}

/// Integrates one quarter-car or hydraulic-drive instance (they share the state layout).
pub fn integrate(
    c: &Coeffs,
    dt: f64,
    ring_len: usize,
    y0: &State,
    observe: impl FnMut(u64, &State, &Observables),
) -> (State, Status) {
    if c.model == ModelKind::HydraulicDrive as u32 {
        integrate_model::<HydraulicDrive>(c, &[], dt, ring_len, y0, observe)
    } else {
        integrate_model::<QuarterCar>(c, &[], dt, ring_len, y0, observe)
    }
}

/// Integrates one full-car instance (`m`: its vehicle record, [`crate::model::vehicle::flatten`]).
pub fn integrate_full_car(
    c: &Coeffs,
    m: &[f64],
    dt: f64,
    ring_len: usize,
    y0: &FullState,
    observe: impl FnMut(u64, &FullState, &FullObservables),
) -> (FullState, Status) {
    integrate_model::<FullCar>(c, m, dt, ring_len, y0, observe)
}

/// Runs instance i of a batch of model `M` and reduces its metrics.
fn run_instance_of<M: Model>(batch: &Batch, i: usize) -> InstanceResult {
    let c = &batch.coeffs[i];
    let y0 = batch.initial_state::<M>(i);
    let mut sums = empty_sums(M::SUMS);
    let (_, status) = integrate_model::<M>(
        c,
        batch.data(i),
        batch.dt,
        batch.ring_len,
        &y0,
        |k, y, obs| {
            if k >= c.k_start as u64 {
                M::accumulate(&mut sums, c, y, obs, k);
            }
        },
    );
    InstanceResult {
        status,
        dt: batch.dt,
        metrics: M::finish(c, &sums, status),
    }
}

/// The time history of one instance, integrated by the reference at its batch's step.
#[derive(Clone, Debug)]
pub struct Trace {
    /// Signal names and units, in column order ([`Model::trace_signals`]).
    pub signals: Vec<(String, &'static str)>,
    /// The step index of each recorded sample (t = k·dt).
    pub steps: Vec<u64>,
    /// Whether each sample lies in the metrics window (the samples the metrics reduce).
    pub in_window: Vec<bool>,
    /// The samples, `signals.len()` values per recorded step.
    pub values: Vec<f64>,
    pub dt: f64,
    pub status: Status,
}

fn trace_of<M: Model>(batch: &Batch, i: usize, every: u64) -> Trace {
    let c = &batch.coeffs[i];
    let y0 = batch.initial_state::<M>(i);
    let data = batch.data(i);
    let signals = M::trace_signals();
    let mut trace = Trace {
        signals,
        steps: vec![],
        in_window: vec![],
        values: vec![],
        dt: batch.dt,
        status: Status::Ok,
    };
    let (_, status) = integrate_model::<M>(c, data, batch.dt, batch.ring_len, &y0, |k, y, obs| {
        if k % every == 0 {
            trace.steps.push(k);
            trace.in_window.push(k >= c.k_start as u64);
            M::trace(c, data, y, obs, &mut trace.values);
        }
    });
    trace.status = status;
    trace
}

/// Records instance i of a batch every `every` steps from t = 0 (every sample the metrics see
/// when `every` is 1), on the f64 reference.
pub fn trace_instance(batch: &Batch, i: usize, every: u64) -> Trace {
    let every = every.max(1);
    match batch.model(i) {
        ModelKind::QuarterCar => trace_of::<QuarterCar>(batch, i, every),
        ModelKind::HydraulicDrive => trace_of::<HydraulicDrive>(batch, i, every),
        ModelKind::FullCar => trace_of::<FullCar>(batch, i, every),
    }
}

/// Runs one instance of a batch.
pub fn run_instance(batch: &Batch, i: usize) -> InstanceResult {
    match batch.model(i) {
        ModelKind::QuarterCar => run_instance_of::<QuarterCar>(batch, i),
        ModelKind::HydraulicDrive => run_instance_of::<HydraulicDrive>(batch, i),
        ModelKind::FullCar => run_instance_of::<FullCar>(batch, i),
    }
}

/// Runs every instance of a batch in parallel; `progress` is called with the number of
/// instance-steps finished so far (from worker threads).
pub fn run_batch(batch: &Batch, progress: &(dyn Fn(u64) + Sync)) -> Vec<InstanceResult> {
    let done = std::sync::atomic::AtomicU64::new(0);
    (0..batch.len())
        .into_par_iter()
        .map(|i| {
            let r = run_instance(batch, i);
            let steps = batch.coeffs[i].k_end as u64;
            let total = done.fetch_add(steps, std::sync::atomic::Ordering::Relaxed) + steps;
            progress(total);
            r
        })
        .collect()
}
