//! A batch: every instance of a run laid out flat for either backend. Built from the
//! instances of a scenario by choosing (or checking) the step, computing each instance's
//! coefficients and solving its initial hydraulic equilibrium.

use crate::error::Error;
use crate::metrics::{MetricValues, Status};
use crate::model::coeffs::{self, Coeffs, Modes};
use crate::model::equilibrium::initial_state;
use crate::model::friction::history_len;
use crate::model::rhs::{State, PA};
use crate::model::vehicle::{self, flatten, full_car_initial_state, FullState, HYD0};
use crate::model::ModelKind;
use crate::params::{Param, ParamValues};
use crate::stability::{auto_dt, step_limit, StepLimit, DT_MAX};
use rayon::prelude::*;

/// One instance to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceSpec {
    /// Name of the `[[case]]` it came from, or empty.
    pub case: String,
    pub modes: Modes,
    pub params: ParamValues,
}

/// How the step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepChoice {
    /// The largest DT_MAX/n stable for every instance.
    Auto,
    /// This step; refused if some instance is not stable at it.
    Fixed(f64),
}

/// Time settings shared by every instance of a batch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    pub step: StepChoice,
    pub duration: f64,
    pub settle_time: f64,
}

/// Every instance of a run in flat arrays (the layout the GPU buffers copy).
#[derive(Clone, Debug)]
pub struct Batch {
    pub dt: f64,
    pub duration: f64,
    pub settle_time: f64,
    /// Length of every instance's frictional-memory ring.
    pub ring_len: usize,
    pub coeffs: Vec<Coeffs>,
    pub initial: Vec<State>,
    /// The seven-DOF vehicle's data (full_car batches only; `initial` is then unused).
    pub vehicle: Option<VehicleBatch>,
}

/// The full car's per-instance data: flattened matrices and 38-entry initial states.
#[derive(Clone, Debug)]
pub struct VehicleBatch {
    pub matrices: Vec<f64>,
    pub initial: Vec<crate::model::vehicle::FullState>,
}

impl VehicleBatch {
    /// The flattened matrices of instance i.
    pub fn matrices(&self, i: usize) -> &[f64] {
        let s = crate::model::vehicle::MAT_STRIDE;
        &self.matrices[i * s..(i + 1) * s]
    }
}

/// What a run returns for one instance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InstanceResult {
    pub status: Status,
    pub metrics: MetricValues,
}

impl Batch {
    pub fn len(&self) -> usize {
        self.coeffs.len()
    }
    pub fn is_empty(&self) -> bool {
        self.coeffs.is_empty()
    }
    /// Total instance-steps of the batch (each instance stops at the end of its window).
    pub fn instance_steps(&self) -> u64 {
        self.coeffs.iter().map(|c| c.k_end as u64).sum()
    }
    /// The longest instance, in steps.
    pub fn max_steps(&self) -> u64 {
        self.coeffs
            .iter()
            .map(|c| c.k_end as u64)
            .max()
            .unwrap_or(0)
    }
}

/// The step limit of every instance (dt-independent).
pub fn step_limits(instances: &[InstanceSpec], timing: &Timing) -> Vec<StepLimit> {
    instances
        .par_iter()
        .map(|s| {
            let window = coeffs::metrics_window(
                s.modes,
                &s.params,
                DT_MAX,
                timing.settle_time,
                timing.duration,
            );
            let c = coeffs::build(s.modes, &s.params, DT_MAX, window);
            if s.modes.model == ModelKind::FullCar {
                crate::stability::full_car_step_limit(
                    &c,
                    &vehicle::matrices(&s.params, s.modes.friction_mask),
                )
            } else {
                step_limit(&c)
            }
        })
        .collect()
}

/// Chooses or checks the step, then builds the batch.
pub fn prepare(instances: &[InstanceSpec], timing: &Timing) -> Result<Batch, Error> {
    let dt = choose_dt(instances, timing)?;
    build_batch(instances, timing, dt)
}

/// The step for a run: `Auto` takes the largest DT_MAX/n stable for every instance; a fixed
/// step is refused, with the offending instances named, if some instance is not stable at it.
pub fn choose_dt(instances: &[InstanceSpec], timing: &Timing) -> Result<f64, Error> {
    if instances.is_empty() {
        return Err(Error::input("the run has no instances"));
    }
    let limits = step_limits(instances, timing);
    let tightest = limits
        .iter()
        .map(|l| l.dt_max)
        .fold(f64::INFINITY, f64::min);
    match timing.step {
        StepChoice::Auto => Ok(auto_dt(tightest)),
        StepChoice::Fixed(dt) => {
            let bad: Vec<usize> = (0..limits.len())
                .filter(|&i| limits[i].dt_max < dt)
                .collect();
            if bad.is_empty() {
                return Ok(dt);
            }
            let mut msg = format!(
                "dt = {dt:e} s is too large for {} of {} instances (RK4 stability with margin {}); \
                 the batch needs dt ≤ {tightest:.3e} s, or use dt = \"auto\":",
                bad.len(),
                limits.len(),
                crate::stability::MARGIN
            );
            for &i in bad.iter().take(5) {
                let l = &limits[i];
                msg.push_str(&format!(
                    "\n  instance {i}: {} mode |λ| = {:.3e} 1/s needs dt ≤ {:.3e} s ({})",
                    l.mode,
                    l.rate,
                    l.dt_max,
                    describe(&instances[i].params)
                ));
            }
            if bad.len() > 5 {
                msg.push_str(&format!("\n  … and {} more", bad.len() - 5));
            }
            Err(Error::input(msg))
        }
    }
}

/// Builds a batch at a given step without the stability check (tests of the integrator itself).
pub fn build_batch(instances: &[InstanceSpec], timing: &Timing, dt: f64) -> Result<Batch, Error> {
    let max_delay = instances
        .iter()
        .map(|s| s.params[Param::FrictionDelay])
        .fold(0.0, f64::max);
    let coeffs: Vec<Coeffs> = instances
        .iter()
        .map(|s| {
            let window =
                coeffs::metrics_window(s.modes, &s.params, dt, timing.settle_time, timing.duration);
            coeffs::build(s.modes, &s.params, dt, window)
        })
        .collect();
    for (i, c) in coeffs.iter().enumerate() {
        if c.k_end <= c.k_start {
            return Err(Error::input(format!(
                "instance {i}: the metrics window [settle_time, duration) holds no whole input period \
                 ({}); make duration − settle_time at least one period",
                describe(&instances[i].params)
            )));
        }
    }
    let mut coeffs = coeffs;
    let full_car = instances
        .iter()
        .any(|s| s.modes.model == ModelKind::FullCar);
    if full_car
        && instances
            .iter()
            .any(|s| s.modes.model != ModelKind::FullCar)
    {
        return Err(Error::input(
            "a batch cannot mix full_car with the other models",
        ));
    }
    let (initial, vehicle) = if full_car {
        let initial: Vec<FullState> = coeffs.par_iter().map(full_car_initial_state).collect();
        for (c, y) in coeffs.iter_mut().zip(&initial) {
            c.p_ref = (0..4)
                .find(|&i| c.friction_mask & (1 << i) != 0)
                .map(|i| y[HYD0 + 4 * i + 2])
                .unwrap_or(0.0);
        }
        let matrices = instances
            .par_iter()
            .flat_map_iter(|s| {
                flatten(
                    &vehicle::matrices(&s.params, s.modes.friction_mask),
                    &s.params,
                )
            })
            .collect();
        (
            vec![[0.0; crate::model::rhs::N_STATES]; coeffs.len()],
            Some(VehicleBatch { matrices, initial }),
        )
    } else {
        let initial: Vec<State> = coeffs.par_iter().map(initial_state).collect();
        for (c, y) in coeffs.iter_mut().zip(&initial) {
            c.p_ref = y[PA];
        }
        (initial, None)
    };
    Ok(Batch {
        dt,
        duration: timing.duration,
        settle_time: timing.settle_time,
        ring_len: history_len(max_delay / dt),
        coeffs,
        initial,
        vehicle,
    })
}

/// A short description of the parameters that differ from the defaults, for messages.
fn describe(p: &ParamValues) -> String {
    let d = ParamValues::default();
    let parts: Vec<String> = crate::params::PARAMS
        .iter()
        .filter(|s| p[s.id] != d[s.id])
        .map(|s| format!("{} = {}", s.name, p[s.id]))
        .collect();
    if parts.is_empty() {
        "all defaults".into()
    } else {
        parts.join(", ")
    }
}
