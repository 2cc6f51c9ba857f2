//! The hydraulic drive alone with the actuator blocked (the bench tests of Figs. 7–12): a
//! pressure demand through the inverse static characteristic, or a spool command applied
//! directly (docs/model.md §4). It shares the quarter car's state layout (the car entries stay 0).
//! Twin of `shaders/hydraulic_drive.wgsl`.

use super::coeffs::{Coeffs, Demand, Modes};
use super::hydraulics::{hydraulic_rates, spool_accel, valve_command};
use super::metrics::{Metric, MetricValues, Status, N_METRICS};
use super::modes::hydraulic_modes;
use super::quarter_car::{pressures_out_of_bounds, Observables, State, N_STATES, PA, PS, Z, ZD};
use super::road::{demand_phase_cos, demand_phase_sin, demand_sine};
use super::{Forces, ModeEntry, Model, Reduce};
use crate::params::ParamValues;

/// Hydraulic drive alone, actuator blocked.
pub fn hydraulic_drive_rhs(c: &Coeffs, y: &State, k: u64, stage: f64) -> (State, Observables) {
    let mut dy = [0.0; N_STATES];
    let mut p_demand = 0.0;
    let z_cmd = if c.demand == Demand::Pressure as u32 {
        p_demand = demand_sine(c, c.demand_mean, c.demand_amp, k, stage);
        valve_command(c, p_demand, y[PS])
    } else {
        demand_sine(c, c.spool_mean, c.spool_amp, k, stage)
    };
    let (dp_a, dp_s, q1) = hydraulic_rates(c, y[Z], y[PA], y[PS]);
    dy[Z] = y[ZD];
    dy[ZD] = spool_accel(c, z_cmd, y[Z], y[ZD]);
    dy[PA] = dp_a;
    dy[PS] = dp_s;
    let obs = Observables {
        q1,
        p_demand,
        ..Observables::default()
    };
    (dy, obs)
}

// The sums record.
pub const D_COUNT: usize = 0;
/// P_A − p_ref.
pub const D_PA_REL: usize = 1;
pub const D_PA_MAX: usize = 2;
pub const D_HYDRAULIC_POWER: usize = 3;
/// (P_A − p_ref) cos and sin of the demand phase: the fundamental at demand_frequency.
pub const D_PA_COS: usize = 4;
pub const D_PA_SIN: usize = 5;
pub const DRIVE_SUMS: &[Reduce] = &[
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Max,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Sum,
];

/// Below this fraction of the demand amplitude, P_A's fundamental is no response, and its
/// phase is undefined (an empty cell, like every undefined metric).
pub const ZERO_RESPONSE_OF_DEMAND: f64 = 1e-6;
/// Below this fraction of the mean actuator pressure, likewise: 2⁻²³, f32's relative step, so
/// one f32 step of the pressure the fundamental rides on (for a demand too small to set the
/// scale, and for the GPU, whose state cannot hold less).
pub const ZERO_RESPONSE_OF_PRESSURE: f64 = f32::EPSILON as f64;

/// Whether a fundamental of `amplitude` (Pa) is no response to a demand of `demand_amp` about a
/// mean actuator pressure `p_mean`: then its phase is undefined.
///
/// Where the relief valve holds P_A still (a demand past the cracking pressure) the f64
/// reference's sums give an amplitude of exactly 0, or below 1e-12 Pa, and atan2 of them an
/// arbitrary angle (it gave 0°). The GPU's f32 sums leave a spurious fundamental there whose
/// size follows the pressure and the run, not the demand: measured at P_A ≈ 58 bar over 0.5 to
/// 2000 Hz, demand amplitudes of 1 Pa to 30 bar, hose volumes of 1e-6 to 1 m³ and windows of 0.5
/// to 11 s, 3e-9 to 2.2e-2 Pa (the largest at 0.5 Hz with a 1 m³ hose), at any angle up to 180°.
/// A millionth of the demand (0.2 Pa for the shipped 2 bar) or one f32 step of the pressure
/// (0.7 Pa at 58 bar, 30 times the largest of those) is taken as none. Genuine responses that
/// small are found only at the edge of the parameter box (actuator volumes of 1e-2 m³ and more
/// at 500 Hz and above, or a bulk modulus of 1e5 Pa: gains of 4e-10 to 8e-7), and the GPU
/// resolves their phase to 2° to 3° at best, or not at all. The same rule on both backends: the
/// phase of either is computed here, from its sums.
pub fn zero_response(amplitude: f64, demand_amp: f64, p_mean: f64) -> bool {
    amplitude < ZERO_RESPONSE_OF_DEMAND * demand_amp
        || amplitude < ZERO_RESPONSE_OF_PRESSURE * p_mean.abs()
}

/// The hydraulic drive alone.
pub struct HydraulicDrive;

impl Model for HydraulicDrive {
    type State = State;
    type Obs = Observables;
    type Inputs = ();
    type Roads = ();
    const KIND: super::ModelKind = super::ModelKind::HydraulicDrive;
    const ROAD_TRACKS: usize = 0;
    const N_RINGS: usize = 0;
    const SUMS: &'static [Reduce] = DRIVE_SUMS;
    const DATA_STRIDE: usize = 0;

    fn zero_state() -> State {
        [0.0; N_STATES]
    }
    fn instance_data(_: Modes, _: &ParamValues) -> Vec<f64> {
        Vec::new()
    }
    fn initial_state(c: &Coeffs, _: &[f64]) -> State {
        super::equilibrium::initial_state(c)
    }
    fn reference_pressure(_: &Coeffs, y0: &State) -> f64 {
        y0[PA]
    }
    fn modes(c: &Coeffs, _: Modes, _: &ParamValues) -> Vec<ModeEntry> {
        hydraulic_modes(c)
    }
    fn road_start(_: &Coeffs) {}
    fn step_inputs(_: &Coeffs, _: u64, _: &mut ()) {}
    fn rhs(
        c: &Coeffs,
        _: &[f64],
        y: &State,
        k: u64,
        stage: f64,
        _: &(),
        _: &Forces,
    ) -> (State, Observables) {
        hydraulic_drive_rhs(c, y, k, stage)
    }
    fn recorded_normal_forces(_: &Coeffs, _: &State) -> Forces {
        [0.0; 4]
    }
    fn out_of_bounds(c: &Coeffs, y: &State, _: &Observables) -> bool {
        pressures_out_of_bounds(c, y[PA], y[PS])
    }
    fn accumulate(s: &mut [f64], c: &Coeffs, y: &State, obs: &Observables, k: u64) {
        let pa_rel = y[PA] - c.p_ref;
        s[D_COUNT] += 1.0;
        s[D_PA_REL] += pa_rel;
        s[D_PA_MAX] = s[D_PA_MAX].max(y[PA]);
        s[D_HYDRAULIC_POWER] += y[PS] * obs.q1;
        s[D_PA_COS] += pa_rel * demand_phase_cos(c, k);
        s[D_PA_SIN] += pa_rel * demand_phase_sin(c, k);
    }
    fn finish(c: &Coeffs, s: &[f64], status: Status) -> MetricValues {
        let mut out: MetricValues = [None; N_METRICS];
        let n = s[D_COUNT];
        if status != Status::Ok || n == 0.0 {
            return out;
        }
        let modes = c.modes();
        let a_cos = 2.0 * s[D_PA_COS] / n;
        let a_sin = 2.0 * s[D_PA_SIN] / n;
        let amplitude = (a_cos * a_cos + a_sin * a_sin).sqrt();
        for &m in Metric::ALL {
            if !m.applies(modes) {
                continue;
            }
            let v = match m {
                Metric::ActuatorPressureMean => Some(c.p_ref + s[D_PA_REL] / n),
                Metric::ActuatorPressurePeak => Some(s[D_PA_MAX]),
                Metric::HydraulicPowerMean => Some(s[D_HYDRAULIC_POWER] / n),
                Metric::PressureAmplitude => Some(amplitude),
                Metric::PressureGain => (c.demand_amp > 0.0).then(|| amplitude / c.demand_amp),
                Metric::PressurePhaseDeg => (c.demand_amp > 0.0
                    && !zero_response(amplitude, c.demand_amp, c.p_ref + s[D_PA_REL] / n))
                .then(|| {
                    // P_A ≈ A sin(ωt + φ): the sine sum is A cos φ, the cosine sum A sin φ.
                    let deg = a_cos.atan2(a_sin).to_degrees();
                    if deg <= -180.0 {
                        deg + 360.0
                    } else {
                        deg
                    }
                }),
                _ => None,
            };
            out[m.index()] = v.filter(|x| x.is_finite());
        }
        out
    }
    fn trace_signals() -> Vec<(String, &'static str)> {
        [
            ("pressure_demand", "Pa"),
            ("spool_position", "m"),
            ("actuator_pressure", "Pa"),
            ("supply_pressure", "Pa"),
            ("valve_flow", "m³/s"),
        ]
        .iter()
        .map(|(n, u)| (n.to_string(), *u))
        .collect()
    }
    fn trace(_c: &Coeffs, _data: &[f64], y: &State, obs: &Observables, out: &mut Vec<f64>) {
        out.extend([obs.p_demand, y[Z], y[PA], y[PS], obs.q1]);
    }
}
