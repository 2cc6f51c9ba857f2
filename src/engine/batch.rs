//! A batch: every instance of a run laid out flat for either backend. Built from the instances
//! of a scenario by choosing (or checking) the step, computing each instance's coefficients,
//! its model's per-instance data and its initial state.

// Comparisons are written `!(x >= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::plan::{check_windows, MAX_STEPS};
use super::stability::{auto_dt, step_limit, StepLimit, DT_MAX, DT_MIN};
use crate::error::Error;
use crate::model::coeffs::{self, Coeffs, Modes};
use crate::model::friction::history_len;
use crate::model::hydraulic_drive::HydraulicDrive;
use crate::model::quarter_car::QuarterCar;
use crate::model::vehicle::FullCar;
use crate::model::{MetricValues, Model, ModelKind, Status};
use crate::params::{Param, ParamValues};
use rayon::prelude::*;

/// One instance to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct InstanceSpec {
    /// Name of the `[[case]]` it came from, or empty.
    pub case: String,
    pub modes: Modes,
    pub params: ParamValues,
}

impl InstanceSpec {
    /// What decides the instance's result at step `dt`: every mode ([`Modes::words`]), the
    /// step and every parameter its model reads ([`crate::model::read_params`]), as words.
    /// Instances with the same key give the same row (bar the case name) and are computed
    /// once; the key is the one definition of that equality (the shard balance counts an
    /// instance whose key came before as no work).
    pub fn computed_key(&self, dt: f64) -> Vec<u64> {
        let read = crate::model::read_params(self.modes, &self.params);
        let mut key: Vec<u64> = self.modes.words().to_vec();
        key.push(dt.to_bits());
        key.extend(crate::params::PARAMS.iter().map(|p| read[p.id].to_bits()));
        key
    }
}

/// How the step is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepChoice {
    /// Each instance's own largest stable DT_MAX/n, from that instance alone (so that no
    /// result depends on the instances run beside it); instances are run grouped by step.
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

/// Every instance of a run in flat arrays (the layout the GPU buffers copy). Instances of
/// different models may share a batch (each instance's coefficients name its model); the GPU
/// runs each model's instances with its own pipelines.
#[derive(Clone, Debug)]
pub struct Batch {
    pub dt: f64,
    pub duration: f64,
    pub settle_time: f64,
    /// Length of every instance's frictional-memory rings.
    pub ring_len: usize,
    pub coeffs: Vec<Coeffs>,
    /// Initial states, `state_len` words per instance (the largest state of the batch's models;
    /// shorter states are padded with zeros).
    pub initial: Vec<f64>,
    pub state_len: usize,
    /// The models' per-instance data (the full car's vehicle record), `data_len` words per instance.
    pub data: Vec<f64>,
    pub data_len: usize,
}

/// What a run returns for one instance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InstanceResult {
    pub status: Status,
    /// The step it was integrated at, s.
    pub dt: f64,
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
    /// Instance i's model.
    pub fn model(&self, i: usize) -> ModelKind {
        ModelKind::ALL[self.coeffs[i].model as usize]
    }
    /// Instance i's initial state as its model's state vector.
    pub fn initial_state<M: Model>(&self, i: usize) -> M::State {
        let mut y = M::zero_state();
        let n = y.as_ref().len();
        y.as_mut()
            .copy_from_slice(&self.initial[i * self.state_len..i * self.state_len + n]);
        y
    }
    /// Instance i's model data.
    pub fn data(&self, i: usize) -> &[f64] {
        &self.data[i * self.data_len..(i + 1) * self.data_len]
    }
    /// The sub-batch of the instances `indices`, in that order (same step and ring length).
    pub fn subset(&self, indices: &[usize]) -> Batch {
        let (s, d) = (self.state_len, self.data_len);
        Batch {
            dt: self.dt,
            duration: self.duration,
            settle_time: self.settle_time,
            ring_len: self.ring_len,
            coeffs: indices.iter().map(|&i| self.coeffs[i]).collect(),
            initial: indices
                .iter()
                .flat_map(|&i| self.initial[i * s..(i + 1) * s].iter().copied())
                .collect(),
            state_len: s,
            data: indices
                .iter()
                .flat_map(|&i| self.data[i * d..(i + 1) * d].iter().copied())
                .collect(),
            data_len: d,
        }
    }
}

/// The modes that bound one instance's step, from its model.
pub fn instance_modes(s: &InstanceSpec, c: &Coeffs) -> Vec<crate::model::ModeEntry> {
    match s.modes.model {
        ModelKind::QuarterCar => QuarterCar::modes(c, s.modes, &s.params),
        ModelKind::HydraulicDrive => HydraulicDrive::modes(c, s.modes, &s.params),
        ModelKind::FullCar => FullCar::modes(c, s.modes, &s.params),
    }
}

/// The step limit of every instance (dt-independent).
pub fn step_limits(instances: &[InstanceSpec], timing: &Timing) -> Vec<StepLimit> {
    // Equal instances (the same modes and read parameters, as a study's baseline at every
    // point) have the same limit: each distinct one is analysed once. A key's hash finds the
    // candidates; the keys themselves decide.
    use std::hash::{Hash, Hasher};
    let mut by_hash: std::collections::HashMap<u64, Vec<usize>> = Default::default();
    // The instance standing for each distinct one.
    let mut first: Vec<usize> = Vec::new();
    // Each key and its hash, on every core; the table is then filled in order.
    let keys: Vec<(Vec<u64>, u64)> = instances
        .par_iter()
        .map(|s| {
            let key = s.computed_key(0.0);
            let mut h = std::collections::hash_map::DefaultHasher::new();
            key.hash(&mut h);
            (key, h.finish())
        })
        .collect();
    let of: Vec<usize> = keys
        .iter()
        .enumerate()
        .map(|(i, (key, hash))| {
            let candidates = by_hash.entry(*hash).or_default();
            if let Some(&d) = candidates.iter().find(|&&d| keys[first[d]].0 == *key) {
                return d;
            }
            first.push(i);
            candidates.push(first.len() - 1);
            first.len() - 1
        })
        .collect();
    let limits: Vec<StepLimit> = first
        .par_iter()
        .map(|&i| step_limit_of(&instances[i], timing))
        .collect();
    of.iter().map(|&d| limits[d].clone()).collect()
}

/// The step limit of one instance: its modes' (linearised at the operating points it can
/// reach), and a random road's grid.
fn step_limit_of(s: &InstanceSpec, timing: &Timing) -> StepLimit {
    let window = coeffs::metrics_window(
        s.modes,
        &s.params,
        DT_MAX,
        timing.settle_time,
        timing.duration,
    );
    let c = coeffs::build(s.modes, &s.params, DT_MAX, window);
    let limit = step_limit(&instance_modes(s, &c));
    // The step also resolves a random road: at most 2h, its grid spacing doubled.
    match crate::model::random_road::max_step(s.modes.road, &s.params) {
        Some(h2) if !(limit.dt_max <= h2) => StepLimit {
            dt_max: h2,
            rate: 1.0 / h2,
            mode: "random road grid (dt ≤ 2h)",
        },
        _ => limit,
    }
}

/// Chooses or checks the step, then builds the batch (one step for every instance: the
/// smallest of their own steps).
pub fn prepare(instances: &[InstanceSpec], timing: &Timing) -> Result<Batch, Error> {
    let dt = choose_steps(instances, timing)?
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    build_batch(instances, timing, dt)
}

/// The instances of each step, largest step first: what a run of instances with their own
/// steps (from [`choose_steps`]) builds one batch of each. Indices keep their order within a
/// group.
pub fn group_by_step(steps: &[f64]) -> Vec<(f64, Vec<usize>)> {
    let mut groups: std::collections::BTreeMap<std::cmp::Reverse<u64>, Vec<usize>> =
        Default::default();
    for (i, dt) in steps.iter().enumerate() {
        groups
            .entry(std::cmp::Reverse(dt.to_bits()))
            .or_default()
            .push(i);
    }
    groups
        .into_iter()
        .map(|(bits, idx)| (f64::from_bits(bits.0), idx))
        .collect()
}

/// The step of every instance: under `Auto` each instance's own largest stable DT_MAX/n
/// (a function of that instance alone); a fixed step is checked against every instance and
/// given to all. Refused as [`StepCheck::verdict`] refuses.
pub fn choose_steps(instances: &[InstanceSpec], timing: &Timing) -> Result<Vec<f64>, Error> {
    let mut check = StepCheck::new("instance", timing.step);
    let steps = steps_checked(instances, timing, &mut check, &|i| i);
    check.verdict()?;
    Ok(steps)
}

/// [`choose_steps`] without the verdict: the steps, with every instance's limit added to
/// `check` under the number `number(i)` (its place in the whole run), so that a plan made in
/// parts is refused once, over all of them.
pub fn steps_checked(
    instances: &[InstanceSpec],
    timing: &Timing,
    check: &mut StepCheck,
    number: &dyn Fn(usize) -> usize,
) -> Vec<f64> {
    let limits = step_limits(instances, timing);
    check.add(instances, &limits, number);
    match timing.step {
        StepChoice::Auto => limits.iter().map(|l| auto_dt(l.dt_max)).collect(),
        StepChoice::Fixed(dt) => vec![dt; instances.len()],
    }
}

/// One step for every instance: the smallest of their own steps under `Auto` (the tightest
/// instance's), or the fixed step, checked.
pub fn choose_dt(instances: &[InstanceSpec], timing: &Timing) -> Result<f64, Error> {
    let mut check = StepCheck::new("instance", timing.step);
    check.add(instances, &step_limits(instances, timing), &|i| i);
    check.verdict()?;
    Ok(match timing.step {
        StepChoice::Auto => auto_dt(check.tightest_limit()),
        StepChoice::Fixed(dt) => dt,
    })
}

/// What refuses a plan's steps, gathered over its parts: the tightest instance (the first of
/// the smallest limit; a NaN limit counts as the tightest) and, for a fixed step, the
/// instances it is too large for, each numbered in the whole run.
pub struct StepCheck {
    /// What an instance is called in a message ("instance", "point").
    word: &'static str,
    step: StepChoice,
    /// The tightest instance so far: its number, its limit and its parameters described.
    tightest: Option<(usize, StepLimit, String)>,
    /// With a fixed step: how many instances it is too large for, and the first few of them.
    bad: usize,
    bad_first: Vec<usize>,
    instances: usize,
}

impl StepCheck {
    pub fn new(word: &'static str, step: StepChoice) -> StepCheck {
        StepCheck {
            word,
            step,
            tightest: None,
            bad: 0,
            bad_first: Vec::new(),
            instances: 0,
        }
    }

    /// Adds `instances` and their `limits`, instance i numbered `number(i)`.
    pub fn add(
        &mut self,
        instances: &[InstanceSpec],
        limits: &[StepLimit],
        number: &dyn Fn(usize) -> usize,
    ) {
        for (i, l) in limits.iter().enumerate() {
            let best = self.tightest.as_ref().map_or(f64::INFINITY, |t| t.1.dt_max);
            // NaN limits (a model that cannot be linearised) count as the tightest.
            if !(l.dt_max >= best) {
                self.tightest = Some((number(i), l.clone(), describe(&instances[i].params)));
            }
            if let StepChoice::Fixed(dt) = self.step {
                if !(l.dt_max >= dt) {
                    self.bad += 1;
                    if self.bad_first.len() < 7 {
                        self.bad_first.push(number(i));
                    }
                }
            }
        }
        self.instances += instances.len();
    }

    /// Refused if the tightest instance so far needs a step below [`DT_MIN`] (checked after
    /// each part, before its steps are used).
    pub fn floor(&self) -> Result<(), Error> {
        let Some((tightest_i, l, described)) = &self.tightest else {
            return Err(Error::input("the run has no instances"));
        };
        if !(l.dt_max >= DT_MIN) {
            return Err(Error::input(format!(
                "{} {tightest_i} needs dt ≤ {:.3e} s ({} mode, |λ| = {:.3e} 1/s), below the floor of {DT_MIN:e} s \
                 (10⁷ steps per simulated second; no suspension study needs less): {described}",
                self.word, l.dt_max, l.mode, l.rate,
            )));
        }
        Ok(())
    }

    /// The smallest limit seen (infinite before any).
    pub fn tightest_limit(&self) -> f64 {
        self.tightest.as_ref().map_or(f64::INFINITY, |t| t.1.dt_max)
    }

    /// The refusal, if any: no step below [`DT_MIN`] is ever used (a plan that would need one
    /// is refused, naming the binding instance and mode), and a fixed step must be stable for
    /// every instance (else refused with the count, the binding instance and the first few
    /// others by number).
    pub fn verdict(&self) -> Result<(), Error> {
        self.floor()?;
        let word = self.word;
        let Some((tightest_i, l, described)) = &self.tightest else {
            return Err(Error::input("the run has no instances"));
        };
        let tightest = l.dt_max;
        let StepChoice::Fixed(dt) = self.step else {
            return Ok(());
        };
        if !(dt >= DT_MIN) {
            return Err(Error::input(format!(
                "dt = {dt:e} s is below the floor of {DT_MIN:e} s (10⁷ steps per simulated second; \
                 no suspension study needs less)"
            )));
        }
        if self.bad == 0 {
            return Ok(());
        }
        // One line: the count, the binding instance (the tightest one) with its mode and
        // parameters, and the first few others by number.
        let mut others: Vec<String> = self
            .bad_first
            .iter()
            .filter(|&&i| i != *tightest_i)
            .take(5)
            .map(|i| i.to_string())
            .collect();
        if self.bad > 6 {
            others.push(format!("… {} more", self.bad - 6));
        }
        let others = if others.is_empty() {
            String::new()
        } else {
            format!("; also {word}s {}", others.join(", "))
        };
        Err(Error::input(format!(
            "dt = {dt:e} s is too large for {} of {} {word}s (RK4 stability with margin {}): use dt ≤ {:.3e} s \
             or dt = \"auto\"; {word} {tightest_i} binds ({} mode, |λ| = {:.3e} 1/s; {described}){others}",
            self.bad,
            self.instances,
            super::stability::MARGIN,
            round_down(tightest),
            l.mode,
            l.rate,
        )))
    }
}

/// `x` rounded down to four significant digits, so that the bound a message suggests, typed
/// back as printed, is stable.
fn round_down(x: f64) -> f64 {
    if !(x > 0.0) || !x.is_finite() {
        return x;
    }
    let unit = 10f64.powi(x.log10().floor() as i32 - 3);
    // Below the exact bound by a rounding error at most, so the printed digits are ≤ x.
    ((x / unit) * (1.0 - 1e-12)).floor() * unit
}

/// One instance's model data, initial state and reference pressure (which it stores in `c`).
fn lay_out<M: Model>(s: &InstanceSpec, c: &mut Coeffs) -> (Vec<f64>, Vec<f64>) {
    let data = M::instance_data(s.modes, &s.params);
    let y = M::initial_state(c, &data);
    c.p_ref = M::reference_pressure(c, &y);
    (y.as_ref().to_vec(), data)
}

/// State words and data words of a model.
fn sizes(model: ModelKind) -> (usize, usize) {
    match model {
        ModelKind::QuarterCar => (QuarterCar::zero_state().len(), QuarterCar::DATA_STRIDE),
        ModelKind::HydraulicDrive => (
            HydraulicDrive::zero_state().len(),
            HydraulicDrive::DATA_STRIDE,
        ),
        ModelKind::FullCar => (FullCar::zero_state().len(), FullCar::DATA_STRIDE),
    }
}

/// Builds a batch at a given step without the stability check (tests of the integrator itself).
/// Step counts and ring lengths are checked against [`MAX_STEPS`] before anything is allocated.
pub fn build_batch(instances: &[InstanceSpec], timing: &Timing, dt: f64) -> Result<Batch, Error> {
    if instances.is_empty() {
        return Err(Error::input("the run has no instances"));
    }
    let windows = check_windows(instances, timing, dt)?;
    let max_delay = instances
        .iter()
        .map(|s| s.params[Param::FrictionDelay])
        .fold(0.0, f64::max);
    let ring_len = history_len(max_delay / dt);
    if ring_len as u64 > MAX_STEPS {
        return Err(Error::input(format!(
            "friction_delay = {max_delay} s at dt = {dt:e} s needs a frictional-memory ring of {ring_len} samples \
             per instance, more than {MAX_STEPS}; raise dt"
        )));
    }
    let mut coeffs: Vec<Coeffs> = instances
        .iter()
        .zip(&windows)
        .map(|(s, &w)| coeffs::build(s.modes, &s.params, dt, w))
        .collect();
    let (state_len, data_len) = instances
        .iter()
        .map(|s| sizes(s.modes.model))
        .fold((0, 0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    let laid: Vec<(Vec<f64>, Vec<f64>)> = instances
        .par_iter()
        .zip(coeffs.par_iter_mut())
        .map(|(s, c)| match s.modes.model {
            ModelKind::QuarterCar => lay_out::<QuarterCar>(s, c),
            ModelKind::HydraulicDrive => lay_out::<HydraulicDrive>(s, c),
            ModelKind::FullCar => lay_out::<FullCar>(s, c),
        })
        .collect();
    let mut initial = vec![0.0; instances.len() * state_len];
    let mut data = vec![0.0; instances.len() * data_len];
    for (i, (y, d)) in laid.iter().enumerate() {
        initial[i * state_len..i * state_len + y.len()].copy_from_slice(y);
        data[i * data_len..i * data_len + d.len()].copy_from_slice(d);
    }
    Ok(Batch {
        dt,
        duration: timing.duration,
        settle_time: timing.settle_time,
        ring_len,
        coeffs,
        initial,
        state_len,
        data,
        data_len,
    })
}

/// A short description of the parameters that differ from the defaults, for messages.
pub fn describe(p: &ParamValues) -> String {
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

/// Turns an instance's sums into metric values with its model's `finish`.
pub fn finish(model: ModelKind, c: &Coeffs, sums: &[f64], status: Status) -> MetricValues {
    match model {
        ModelKind::QuarterCar => QuarterCar::finish(c, sums, status),
        ModelKind::HydraulicDrive => HydraulicDrive::finish(c, sums, status),
        ModelKind::FullCar => FullCar::finish(c, sums, status),
    }
}
