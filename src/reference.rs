//! The CPU reference integrator: f64, fixed-step classical RK4 (MODEL.md §3), one instance at a
//! time with its own frictional-memory ring, instances in parallel over all cores with rayon.
//! Deterministic: each instance depends only on its own coefficients, so the same batch gives
//! bit-identical results whatever the thread count. The GPU engine is held against it.

use crate::batch::{Batch, InstanceResult};
use crate::metrics::{finish, full_car_finish, full_sums_accumulate, full_sums_new, Status, Sums};
use crate::model::coeffs::{Coeffs, Road};
use crate::model::friction::delayed_normal_force;
use crate::model::rhs::{recorded_normal_force, rhs, Observables, State, N_STATES, PA, PS, X1, X2};
use crate::model::road::white_noise;
use crate::model::vehicle::{
    corner_noise, full_car_diverged, full_car_rhs, recorded_normal_forces, FullObservables,
    FullState, N_FULL_STATES,
};
use rayon::prelude::*;

/// Classical RK4 tableau (Butcher 1964): stage offsets c_i and weights b_i.
const RK4_C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const RK4_B: [f64; 4] = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];

/// The run-time divergence test of MODEL.md §3, applied to the state at every step boundary.
pub fn is_diverged(c: &Coeffs, y: &State, z0: f64) -> bool {
    y.iter().any(|v| !v.is_finite())
        || (y[X1] - y[X2]).abs() > 1.0
        || (y[X2] - z0).abs() > 1.0
        || y[PA] < -c.p_c
        || y[PA] > 10.0 * c.p_c
        || y[PS] < -c.p_c
        || y[PS] > 10.0 * c.p_c
}

/// Integrates one instance from `y0` over steps 0..k_end, calling `observe(k, y, obs)` at every
/// step boundary k (before the step from t_k), and returns the final state and the status.
pub fn integrate(
    c: &Coeffs,
    dt: f64,
    ring_len: usize,
    y0: &State,
    mut observe: impl FnMut(u64, &State, &Observables),
) -> (State, Status) {
    let mut y = *y0;
    let mut history = vec![recorded_normal_force(c, &y); ring_len];
    let noisy = c.road == Road::Random as u32 || c.road == Road::Iso8608 as u32;
    for k in 0..c.k_end as u64 {
        // One standard normal per step, held over all four stages (MODEL.md §4).
        let noise = if noisy {
            white_noise(c.road_seed, 0, k as u32)
        } else {
            0.0
        };
        let mut slopes = [[0.0; N_STATES]; 4];
        let mut stage_y = y;
        for s in 0..4 {
            if s > 0 {
                for i in 0..N_STATES {
                    stage_y[i] = y[i] + dt * RK4_C[s] * slopes[s - 1][i];
                }
            }
            let f_n = delayed_normal_force(&history, k, RK4_C[s], c.delay_steps);
            let (dy, obs) = rhs(c, &stage_y, k, RK4_C[s], noise, f_n);
            if s == 0 {
                if is_diverged(c, &y, obs.z0) {
                    return (y, Status::Diverged { step: k });
                }
                observe(k, &y, &obs);
            }
            slopes[s] = dy;
        }
        for i in 0..N_STATES {
            y[i] += dt
                * (RK4_B[0] * slopes[0][i]
                    + RK4_B[1] * slopes[1][i]
                    + RK4_B[2] * slopes[2][i]
                    + RK4_B[3] * slopes[3][i]);
        }
        history[((k + 1) % ring_len as u64) as usize] = recorded_normal_force(c, &y);
    }
    (y, Status::Ok)
}

/// Integrates one full-car instance (`m`: its flattened matrices) over steps 0..k_end with a
/// frictional-memory ring per corner, calling `observe(k, y, obs)` at every step boundary.
pub fn integrate_full_car(
    c: &Coeffs,
    m: &[f64],
    dt: f64,
    ring_len: usize,
    y0: &FullState,
    mut observe: impl FnMut(u64, &FullState, &FullObservables),
) -> (FullState, Status) {
    let mut y = *y0;
    let f0 = recorded_normal_forces(c, &y);
    let mut history: Vec<Vec<f64>> = (0..4).map(|i| vec![f0[i]; ring_len]).collect();
    let noisy = c.road == Road::Random as u32 || c.road == Road::Iso8608 as u32;
    for k in 0..c.k_end as u64 {
        let noise = if noisy { corner_noise(c, k) } else { [0.0; 4] };
        let mut slopes = [[0.0; N_FULL_STATES]; 4];
        let mut stage_y = y;
        for s in 0..4 {
            if s > 0 {
                for i in 0..N_FULL_STATES {
                    stage_y[i] = y[i] + dt * RK4_C[s] * slopes[s - 1][i];
                }
            }
            let f_n =
                [0, 1, 2, 3].map(|j| delayed_normal_force(&history[j], k, RK4_C[s], c.delay_steps));
            let (dy, obs) = full_car_rhs(c, m, &stage_y, k, RK4_C[s], &noise, &f_n);
            if s == 0 {
                if full_car_diverged(c, &y, &obs) {
                    return (y, Status::Diverged { step: k });
                }
                observe(k, &y, &obs);
            }
            slopes[s] = dy;
        }
        for i in 0..N_FULL_STATES {
            y[i] += dt
                * (RK4_B[0] * slopes[0][i]
                    + RK4_B[1] * slopes[1][i]
                    + RK4_B[2] * slopes[2][i]
                    + RK4_B[3] * slopes[3][i]);
        }
        let f = recorded_normal_forces(c, &y);
        let slot = ((k + 1) % ring_len as u64) as usize;
        for j in 0..4 {
            history[j][slot] = f[j];
        }
    }
    (y, Status::Ok)
}

/// Runs one instance of a batch and reduces its metrics.
pub fn run_instance(batch: &Batch, i: usize) -> InstanceResult {
    let c = &batch.coeffs[i];
    if let Some(v) = &batch.vehicle {
        let m = v.matrices(i);
        let mut sums = full_sums_new();
        let (_, status) = integrate_full_car(
            c,
            m,
            batch.dt,
            batch.ring_len,
            &v.initial[i],
            |k, y, obs| {
                if k >= c.k_start as u64 {
                    full_sums_accumulate(&mut sums, c, y, obs);
                }
            },
        );
        return InstanceResult {
            status,
            metrics: full_car_finish(c, &sums, status),
        };
    }
    let y0 = &batch.initial[i];
    let mut sums = Sums::new();
    let (_, status) = integrate(c, batch.dt, batch.ring_len, y0, |k, y, obs| {
        if k >= c.k_start as u64 {
            sums.accumulate(c, y, obs, k);
        }
    });
    InstanceResult {
        status,
        metrics: finish(c, &sums, status),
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
