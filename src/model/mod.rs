//! The physics of docs/model.md §2–§7, written once in f64 for the CPU reference. Each function has a
//! WGSL twin of the same name in `shaders/` with the same order of operations.
//!
//! A model (quarter car with its drive, hydraulic drive alone, seven-DOF car) is described once
//! by the [`Model`] trait: its state, its right-hand side with the observables the metrics need,
//! its frictional-memory rings, its stiff modes (for the step limit), its sums record and how the
//! sums become metrics. The integrators in `engine/` are generic over it and know no model.
//!
//! - [`coeffs`]: per-instance coefficients derived from the parameter table (and the f32 GPU twin).
//! - [`hydraulics`]: valve, orifice law, actuator chamber, supply, static characteristic (eqs. 7–16).
//! - [`friction`]: friction force with frictional memory and the control laws (eqs. 3, 18).
//! - [`road`]: road and demand inputs, the counter-based white noise.
//! - [`random_road`]: the random and ISO 8608 roads as functions of (seed, time) alone: exact
//!   grid recursions, interpolated.
//! - [`quarter_car`], [`hydraulic_drive`], [`vehicle`]: the three models.
//! - [`equilibrium`]: the static hydraulic equilibrium that starts every run (docs/model.md §3).
//! - [`full_car`]: the linear seven-DOF ride model of eq. 4 (matrices, modes, linear response).
//! - [`weighting`]: the ISO 2631-1 W_k comfort filter appended to the car models' states.
//! - [`metrics`]: metric names, units and when they apply; the run status.

pub mod coeffs;
pub mod equilibrium;
pub mod friction;
pub mod full_car;
pub mod hydraulic_drive;
pub mod hydraulics;
pub mod metrics;
pub mod modes;
pub mod quarter_car;
pub mod random_road;
pub mod road;
pub mod vehicle;
pub mod weighting;

pub use coeffs::{Coeffs, Control, Demand, FrictionLaw, ModelKind, Modes, Road, Supply, Tyre};
pub use metrics::{Metric, MetricValues, Status};

use crate::params::ParamValues;

/// How a slot of a sums record combines samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reduce {
    Sum,
    Max,
    Min,
}

impl Reduce {
    /// The value of an empty slot.
    pub fn empty(self) -> f64 {
        match self {
            Reduce::Sum => 0.0,
            Reduce::Max => f64::NEG_INFINITY,
            Reduce::Min => f64::INFINITY,
        }
    }
}

/// Most frictional-memory rings a model has (one per friction damper).
pub const MAX_RINGS: usize = 4;

/// Delayed normal forces F_n(t − T), one per ring (unused entries 0).
pub type Forces = [f64; MAX_RINGS];

/// A linearised mode: what it is, and its eigenvalue λ = re + j·im [1/s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    pub name: &'static str,
    pub re: f64,
    pub im: f64,
}

impl Mode {
    pub fn new(name: &'static str, re: f64, im: f64) -> Mode {
        Mode { name, re, im }
    }
}

/// An entry of a model's list of modes: a mode, or modes on the closed negative real axis of
/// |λ| at most `rate_bound` that cost a root solve and are computed only where that bound
/// says they could bind ([`crate::engine::stability::step_limit`]).
pub enum ModeEntry {
    Known(Mode),
    Deferred {
        rate_bound: f64,
        compute: Box<dyn Fn() -> Vec<Mode>>,
    },
}

impl From<Mode> for ModeEntry {
    fn from(m: Mode) -> ModeEntry {
        ModeEntry::Known(m)
    }
}

impl ModeEntry {
    /// Every mode of the entries, each computed (tests, and messages that list them).
    pub fn all(entries: &[ModeEntry]) -> Vec<Mode> {
        entries
            .iter()
            .flat_map(|e| match e {
                ModeEntry::Known(m) => vec![*m],
                ModeEntry::Deferred { compute, .. } => compute(),
            })
            .collect()
    }
}

/// One model, as both integrators see it. Every method is a function of one instance only.
pub trait Model {
    /// The state vector.
    type State: Copy + Send + Sync + AsRef<[f64]> + AsMut<[f64]> + std::fmt::Debug;
    /// What the metrics need at a step boundary, from the right-hand side.
    type Obs: Copy;
    /// What a step's stages read besides the state: the random roads at its three stage times.
    type Inputs: Copy;
    /// The random roads' generators (random_road.rs), carried from step to step.
    type Roads: Copy;
    /// How many generators `Roads` holds (the GPU keeps each in 6 words between dispatches).
    const ROAD_TRACKS: usize;
    const KIND: ModelKind;
    /// Frictional-memory rings (0 where nothing is delayed).
    const N_RINGS: usize;
    /// The sums record: how each slot combines samples. The GPU keeps the same slots.
    const SUMS: &'static [Reduce];
    /// Per-instance data words besides the coefficients (the full car's vehicle record).
    const DATA_STRIDE: usize;

    /// The all-zero state.
    fn zero_state() -> Self::State;
    /// Per-instance data (flattened, `DATA_STRIDE` words).
    fn instance_data(modes: Modes, p: &ParamValues) -> Vec<f64>;
    /// The state at t = 0 (docs/model.md §3).
    fn initial_state(c: &Coeffs, data: &[f64]) -> Self::State;
    /// The pressure the sums are taken relative to (the initial P_A), so they stay small.
    fn reference_pressure(c: &Coeffs, y0: &Self::State) -> f64;
    /// The modes that bound the step (docs/model.md §3).
    fn modes(c: &Coeffs, modes: Modes, p: &ParamValues) -> Vec<ModeEntry>;
    /// The random roads' generators at t = 0.
    fn road_start(c: &Coeffs) -> Self::Roads;
    /// The step's inputs, advancing the generators (times only grow).
    fn step_inputs(c: &Coeffs, k: u64, roads: &mut Self::Roads) -> Self::Inputs;
    /// The right-hand side at stage time t_k + stage·dt, with the observables.
    #[allow(clippy::too_many_arguments)]
    fn rhs(
        c: &Coeffs,
        data: &[f64],
        y: &Self::State,
        k: u64,
        stage: f64,
        inputs: &Self::Inputs,
        f_n: &Forces,
    ) -> (Self::State, Self::Obs);
    /// The normal forces recorded into the rings at a step boundary.
    fn recorded_normal_forces(c: &Coeffs, y: &Self::State) -> Forces;
    /// The run-time divergence test of docs/model.md §3 (the driver also tests finiteness).
    fn out_of_bounds(c: &Coeffs, y: &Self::State, obs: &Self::Obs) -> bool;
    /// Adds the sample at step k to the sums record.
    fn accumulate(s: &mut [f64], c: &Coeffs, y: &Self::State, obs: &Self::Obs, k: u64);
    /// Turns the sums of an instance into metric values.
    fn finish(c: &Coeffs, s: &[f64], status: Status) -> MetricValues;
    /// The signals of a time history (`simulate --trace`): name and unit, in order.
    fn trace_signals() -> Vec<(String, &'static str)>;
    /// The trace signals at a step boundary, from the state and the right-hand side's
    /// observables there (the same samples the metrics are reduced from), appended to `out`.
    fn trace(c: &Coeffs, data: &[f64], y: &Self::State, obs: &Self::Obs, out: &mut Vec<f64>);
}

/// The unit of a trace signal of any model (`simulate --trace`), or `None` for another name.
pub fn trace_unit(name: &str) -> Option<&'static str> {
    [
        quarter_car::QuarterCar::trace_signals(),
        hydraulic_drive::HydraulicDrive::trace_signals(),
        vehicle::FullCar::trace_signals(),
    ]
    .into_iter()
    .flatten()
    .find(|(n, _)| n == name)
    .map(|(_, u)| u)
}

/// Whether an instance of `modes` can read parameter `p`. Conservative: true except for the
/// passive quarter car, which reads only the quarter car's own parameters and its road's (no
/// friction, hydraulics or demand; its step limit comes from the same). Instances equal in
/// every parameter they read give the same result, so a run computes them once (the baseline
/// of a μ–b map is the same passive car at every point). A test holds this on random instances:
/// resetting what is not read leaves the result bit-identical.
pub fn reads(modes: Modes, p: crate::params::Param) -> bool {
    use crate::params::{Group, Param};
    if modes.model != ModelKind::QuarterCar || modes.control != Control::Passive {
        return true;
    }
    match p.spec().group {
        Group::QuarterCar => true,
        Group::RoadInput => match modes.road {
            Road::Sine => matches!(p, Param::RoadAmplitude | Param::RoadFrequency),
            Road::Bump => matches!(p, Param::BumpHeight | Param::BumpFrequency),
            Road::Random => matches!(p, Param::RoadRms | Param::RoadCutoff | Param::RoadSeed),
            Road::Iso8608 => matches!(
                p,
                Param::RoadClass | Param::VehicleSpeed | Param::RoadCutOn | Param::RoadSeed
            ),
        },
        _ => false,
    }
}

/// The parameters of an instance with every one it does not read ([`reads`]) at its default:
/// equal for instances that must give equal results.
pub fn read_params(modes: Modes, p: &crate::params::ParamValues) -> crate::params::ParamValues {
    let mut out = crate::params::ParamValues::default();
    for s in crate::params::PARAMS {
        if reads(modes, s.id) {
            out[s.id] = p[s.id];
        }
    }
    out
}

/// An empty sums record of a model.
pub fn empty_sums(reduce: &[Reduce]) -> Vec<f64> {
    reduce.iter().map(|r| r.empty()).collect()
}
