//! The quarter car with the friction damper and its hydraulic drive (eq. 1 with eqs. 2–18), or
//! the conventional car (`control = "passive"`): state, right-hand side, stiff modes, the sums
//! record and its metrics. Twin of `shaders/quarter_car.wgsl`.

use super::coeffs::{Coeffs, Control, FrictionLaw, Modes, Road, Tyre};
use super::friction::{
    control_demand, control_velocity, friction_force, karnopp_force, normal_force,
};
use super::hydraulics::{hydraulic_rates, max_supply_pressure, spool_accel, valve_command};
use super::metrics::{Metric, MetricValues, Status, N_METRICS};
use super::modes::{hydraulic_modes, second_order_modes};
use super::random_road::{stage_index, stage_samples, track_start, Track};
use super::road::road_input;
use super::weighting::{vibration_dose_value, wk_modes, wk_output, wk_rates, WK_STATES};
use super::{Forces, Mode, ModeEntry, Model, Reduce};
use crate::params::ParamValues;

/// State vector, shared with the hydraulic drive alone (unused entries stay 0):
/// x₁, ẋ₁, x₂, ẋ₂ (car), z, ż (spool), P_A, P_s (pressures), then the body acceleration's
/// ISO 2631-1 W_k filter (weighting.rs, WK_STATES words from [`WK0`]). The random roads are not
/// integrated: they are functions of time (random_road.rs).
pub const N_STATES: usize = WK0 + WK_STATES;
pub type State = [f64; N_STATES];

pub const X1: usize = 0;
pub const V1: usize = 1;
pub const X2: usize = 2;
pub const V2: usize = 3;
pub const Z: usize = 4;
pub const ZD: usize = 5;
pub const PA: usize = 6;
pub const PS: usize = 7;
/// The first of the W_k filter's states.
pub const WK0: usize = 8;

/// What the metrics need at a step boundary, evaluated with the right-hand side (the quarter
/// car and the hydraulic drive alone).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observables {
    pub body_accel: f64,
    pub z0: f64,
    pub z0_acc: f64,
    pub friction_force: f64,
    pub q1: f64,
    pub demand_active: bool,
    /// Pressure demand (hydraulic drive) or 0.
    pub p_demand: f64,
    /// The control law's normal-force demand (eq. 18 for the balance logic), N; 0 for the
    /// passive car.
    pub friction_demand: f64,
}

/// Quarter car (eq. 1): M₁ẍ₁ = F_f − cẋ − k_s x, M₂ẍ₂ = −F_f + cẋ + k_s x − k_t(x₂ − z₀).
pub fn quarter_car_rhs(
    c: &Coeffs,
    y: &State,
    k: u64,
    stage: f64,
    random: &[f64; 3],
    f_n_delayed: f64,
) -> (State, Observables) {
    let mut dy = [0.0; N_STATES];
    let road = road_input(c, k, stage, random);
    let x = y[X1] - y[X2];
    let xd = y[V1] - y[V2];
    // Every force of the suspension but the friction, and the tyre's.
    let others =
        -c.c * xd - c.k_s * x - bump_stop_force(c, x) + reference_damper_force(c, y[V1], xd);
    let tyre = tyre_force(c, y[X2] - road.z0);
    let mut f_f = 0.0;
    let mut q1 = 0.0;
    let mut f_demand = 0.0;
    if Control::word_has_friction_damper(c.control) {
        f_f = if c.friction_law == FrictionLaw::Karnopp as u32 {
            // The force that makes ẍ₁ = ẍ₂: F + others = M₁/(M₁ + M₂)·tyre.
            karnopp_force(c, f_n_delayed, xd, c.body_share * tyre - others)
        } else {
            friction_force(c, f_n_delayed, xd)
        };
        // The control law's demand (eq. 18 for the balance logic) through the inverse static
        // characteristic (§2.2).
        f_demand = control_demand(c, c.k_s, x, control_velocity(c, xd), y[V1], y[V2]);
        let z_cmd = valve_command(c, f_demand * c.inv_a_p, y[PS]);
        let (dp_a, dp_s, q) = hydraulic_rates(c, y[Z], y[PA], y[PS]);
        dy[Z] = y[ZD];
        dy[ZD] = spool_accel(c, z_cmd, y[Z], y[ZD]);
        dy[PA] = dp_a;
        dy[PS] = dp_s;
        q1 = q;
    }
    let suspension = f_f + others;
    let a1 = suspension * c.inv_m1;
    let a2 = (-suspension + tyre) * c.inv_m2;
    dy[X1] = y[V1];
    dy[V1] = a1;
    dy[X2] = y[V2];
    dy[V2] = a2;
    wk_rates(&y[WK0..], a1, &mut dy[WK0..]);
    let obs = Observables {
        body_accel: a1,
        z0: road.z0,
        z0_acc: road.z0_acc,
        friction_force: f_f,
        q1,
        demand_active: f_demand > 0.0,
        p_demand: 0.0,
        friction_demand: f_demand,
    };
    (dy, obs)
}

/// The quarter car's trace signals (name, unit): the body and wheel motion, the road, the
/// working space, the tyre's dynamic force k_t(x₂ − z₀) (as `tyre_force_rms` takes it) and its
/// total load (which the unilateral tyre keeps ≥ 0), the friction force and the control law's
/// demand, the spool, the pressures and the valve flow.
pub const QUARTER_CAR_TRACE: [(&str, &str); 16] = [
    ("body_displacement", "m"),
    ("body_velocity", "m/s"),
    ("body_accel", "m/s²"),
    ("body_accel_wk", "m/s²"),
    ("wheel_displacement", "m"),
    ("road_displacement", "m"),
    ("road_accel", "m/s²"),
    ("working_space", "m"),
    ("tyre_force", "N"),
    ("tyre_load", "N"),
    ("friction_force", "N"),
    ("friction_demand", "N"),
    ("spool_position", "m"),
    ("actuator_pressure", "Pa"),
    ("supply_pressure", "Pa"),
    ("valve_flow", "m³/s"),
];

/// The viscous references' force on the body (docs/model.md §2.2b), 0 for every other law:
/// the ideal semi-active damper under the skyhook law, −c ẋ with c = c_sky v_b/ẋ clamped to
/// [c_min, c_max] while v_b ẋ > 0 and c_min otherwise (written without the division), or the
/// ideal active sky damper −c_sky v_b between body and wheel.
pub fn reference_damper_force(c: &Coeffs, v_body: f64, xd: f64) -> f64 {
    if c.control == Control::SemiActiveViscous as u32 {
        if v_body * xd > 0.0 {
            // WGSL's clamp, min(max(e, lo), hi), which never panics.
            let force = (c.c_sky * v_body.abs())
                .max(c.c_min * xd.abs())
                .min(c.c_max * xd.abs());
            -xd.signum() * force
        } else {
            -c.c_min * xd
        }
    } else if c.control == Control::SkyDamper as u32 {
        -c.c_sky * v_body
    } else {
        0.0
    }
}

/// The bump stops' force against travel x = x₁ − x₂ beyond the clearance either way:
/// k_bs (x − x_bs) above, k_bs (x + x_bs) below, 0 in between (docs/model.md, "Travel limits").
pub fn bump_stop_force(c: &Coeffs, x: f64) -> f64 {
    c.k_bs * ((x - c.bs_clear).max(0.0) + (x + c.bs_clear).min(0.0))
}

/// The tyre's force on the wheel about the static load, for a deflection x₂ − z₀: −k_t(x₂ − z₀)
/// for the linear tyre; the unilateral tyre cannot pull, so its force stops at −(M₁ + M₂)g,
/// where the total load reaches zero.
pub fn tyre_force(c: &Coeffs, deflection: f64) -> f64 {
    let linear = -c.k_t * deflection;
    if c.tyre == Tyre::Unilateral as u32 {
        linear.max(-c.wheel_load)
    } else {
        linear
    }
}

/// Normal force recorded into the frictional-memory history at a step boundary.
pub fn recorded_normal_force(c: &Coeffs, y: &State) -> f64 {
    normal_force(c, y[PA])
}

/// The pressure bounds of the divergence test (docs/model.md §3), shared with the hydraulic drive.
pub fn pressures_out_of_bounds(c: &Coeffs, p_a: f64, p_s: f64) -> bool {
    !(p_a >= -c.p_c && p_a <= 10.0 * c.p_c && p_s >= -c.p_c && p_s <= 10.0 * c.p_c)
}

// The sums record: slot indices and how each slot combines samples.
pub const S_COUNT: usize = 0;
pub const S_ACCEL_SQ: usize = 1;
pub const S_ACCEL_ABS_MAX: usize = 2;
pub const S_ACCEL_MAX: usize = 3;
pub const S_ACCEL_MIN: usize = 4;
pub const S_ROAD_SQ: usize = 5;
pub const S_ROAD_ACC_SQ: usize = 6;
pub const S_WS_SQ: usize = 7;
pub const S_WS_ABS_MAX: usize = 8;
pub const S_TYRE_SQ: usize = 9;
/// P_A − p_ref.
pub const S_PA_REL: usize = 10;
pub const S_PA_MAX: usize = 11;
pub const S_FRICTION_POWER: usize = 12;
pub const S_HYDRAULIC_POWER: usize = 13;
pub const S_ACTIVE: usize = 14;
/// Samples with the total tyre load (M₁ + M₂)g − k_t(x₂ − z₀) at or below zero.
pub const S_CONTACT_LOST: usize = 15;
/// The W_k-weighted body acceleration's square and fourth power.
pub const S_WK_SQ: usize = 16;
pub const S_WK_4: usize = 17;
pub const QUARTER_CAR_SUMS: &[Reduce] = &[
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Max,
    Reduce::Max,
    Reduce::Min,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Max,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Max,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Sum,
    Reduce::Sum,
];

/// The quarter car.
pub struct QuarterCar;

impl Model for QuarterCar {
    type State = State;
    type Obs = Observables;
    type Inputs = [[f64; 3]; 3];
    type Roads = Track;
    const KIND: super::ModelKind = super::ModelKind::QuarterCar;
    const ROAD_TRACKS: usize = 1;
    const N_RINGS: usize = 1;
    const SUMS: &'static [Reduce] = QUARTER_CAR_SUMS;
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
        let mut modes: Vec<ModeEntry> = Vec::new();
        // With the bump stops engaged the suspension is k_s + k_bs stiff: the step must hold
        // there too.
        let k_suspension = c.k_s + c.k_bs;
        // A viscous reference adds its largest damping (c_max, or the sky damper's c_sky).
        let damping = c.c
            + if c.control == Control::SemiActiveViscous as u32 {
                c.c_max
            } else if c.control == Control::SkyDamper as u32 {
                c.c_sky
            } else {
                0.0
            };
        for (re, im) in second_order_modes(c.m1, damping, k_suspension) {
            modes.push(Mode::new("body bounce", re, im).into());
        }
        for (re, im) in second_order_modes(c.m2, damping, k_suspension + c.k_t) {
            modes.push(Mode::new("wheel hop", re, im).into());
        }
        let damper = Control::word_has_friction_damper(c.control);
        if damper {
            // Largest friction slope μA_pP_s/v_ε acting on the relative mass M₁M₂/(M₁+M₂).
            let m_rel = c.m1 * c.m2 / (c.m1 + c.m2);
            let slope = c.mu * c.a_p * max_supply_pressure(c) / c.v_eps;
            modes.push(Mode::new("friction slope", -slope / m_rel, 0.0).into());
        }
        if damper {
            modes.extend(hydraulic_modes(c));
        }
        modes.extend(wk_modes().into_iter().map(ModeEntry::from));
        modes
    }
    fn road_start(c: &Coeffs) -> Track {
        track_start(c, 0)
    }
    fn step_inputs(c: &Coeffs, k: u64, road: &mut Track) -> [[f64; 3]; 3] {
        // The random roads at the step's three stage times (random_road.rs).
        if c.road == Road::Random as u32 || c.road == Road::Iso8608 as u32 {
            stage_samples(c, road, 0, k, false)
        } else {
            [[0.0; 3]; 3]
        }
    }
    fn rhs(
        c: &Coeffs,
        _: &[f64],
        y: &State,
        k: u64,
        stage: f64,
        road: &[[f64; 3]; 3],
        f_n: &Forces,
    ) -> (State, Observables) {
        quarter_car_rhs(c, y, k, stage, &road[stage_index(stage)], f_n[0])
    }
    fn recorded_normal_forces(c: &Coeffs, y: &State) -> Forces {
        [recorded_normal_force(c, y), 0.0, 0.0, 0.0]
    }
    fn out_of_bounds(c: &Coeffs, y: &State, obs: &Observables) -> bool {
        !((y[X1] - y[X2]).abs() <= 1.0 && (y[X2] - obs.z0).abs() <= 1.0)
            || pressures_out_of_bounds(c, y[PA], y[PS])
    }
    fn accumulate(s: &mut [f64], c: &Coeffs, y: &State, obs: &Observables, _k: u64) {
        let a = obs.body_accel;
        let ws = y[X1] - y[X2];
        let tyre = c.k_t * (y[X2] - obs.z0);
        s[S_COUNT] += 1.0;
        s[S_ACCEL_SQ] += a * a;
        s[S_ACCEL_ABS_MAX] = s[S_ACCEL_ABS_MAX].max(a.abs());
        s[S_ACCEL_MAX] = s[S_ACCEL_MAX].max(a);
        s[S_ACCEL_MIN] = s[S_ACCEL_MIN].min(a);
        s[S_ROAD_SQ] += obs.z0 * obs.z0;
        s[S_ROAD_ACC_SQ] += obs.z0_acc * obs.z0_acc;
        s[S_WS_SQ] += ws * ws;
        s[S_WS_ABS_MAX] = s[S_WS_ABS_MAX].max(ws.abs());
        s[S_TYRE_SQ] += tyre * tyre;
        s[S_PA_REL] += y[PA] - c.p_ref;
        s[S_PA_MAX] = s[S_PA_MAX].max(y[PA]);
        s[S_FRICTION_POWER] += -obs.friction_force * (y[V1] - y[V2]);
        s[S_HYDRAULIC_POWER] += y[PS] * obs.q1;
        s[S_ACTIVE] += if obs.demand_active { 1.0 } else { 0.0 };
        // The load the road would have to pull with (the linear tyre's deflection force), so
        // that both tyres say how often contact is, or would be, lost.
        s[S_CONTACT_LOST] += if c.wheel_load - tyre <= 0.0 { 1.0 } else { 0.0 };
        let a_w = wk_output(&y[WK0..]);
        let a_w2 = a_w * a_w;
        s[S_WK_SQ] += a_w2;
        s[S_WK_4] += a_w2 * a_w2;
    }
    fn finish(c: &Coeffs, s: &[f64], status: Status) -> MetricValues {
        let mut out: MetricValues = [None; N_METRICS];
        let n = s[S_COUNT];
        if status != Status::Ok || n == 0.0 {
            return out;
        }
        let modes = c.modes();
        let rms = |v: f64| (v / n).sqrt();
        let body_rms = rms(s[S_ACCEL_SQ]);
        let road_acc_rms = rms(s[S_ROAD_ACC_SQ]);
        for &m in Metric::ALL {
            if !m.applies(modes) {
                continue;
            }
            let v = match m {
                Metric::BodyAccelRms => Some(body_rms),
                Metric::BodyAccelPeak => Some(s[S_ACCEL_ABS_MAX]),
                Metric::BodyAccelMax => Some(s[S_ACCEL_MAX]),
                Metric::BodyAccelMin => Some(s[S_ACCEL_MIN]),
                Metric::BodyAccelWkRms => Some(rms(s[S_WK_SQ])),
                Metric::BodyAccelVdv => Some(vibration_dose_value(s[S_WK_4], c.dt)),
                Metric::RoadAccelRms => Some(road_acc_rms),
                Metric::RoadDisplacementRms => Some(rms(s[S_ROAD_SQ])),
                Metric::Transmissibility => (road_acc_rms > 0.0).then(|| body_rms / road_acc_rms),
                Metric::WorkingSpaceRms => Some(rms(s[S_WS_SQ])),
                Metric::WorkingSpacePeak => Some(s[S_WS_ABS_MAX]),
                Metric::TyreForceRms => Some(rms(s[S_TYRE_SQ])),
                Metric::TyreLoadRatio => Some(rms(s[S_TYRE_SQ]) / c.wheel_load),
                Metric::ActuatorPressureMean => Some(c.p_ref + s[S_PA_REL] / n),
                Metric::ActuatorPressurePeak => Some(s[S_PA_MAX]),
                Metric::FrictionPowerMean => Some(s[S_FRICTION_POWER] / n),
                Metric::HydraulicPowerMean => Some(s[S_HYDRAULIC_POWER] / n),
                Metric::ControlActiveFraction => Some(s[S_ACTIVE] / n),
                Metric::TyreContactLossFraction => Some(s[S_CONTACT_LOST] / n),
                _ => None,
            };
            out[m.index()] = v.filter(|x| x.is_finite());
        }
        out
    }
    fn trace_signals() -> Vec<(String, &'static str)> {
        QUARTER_CAR_TRACE
            .iter()
            .map(|(n, u)| (n.to_string(), *u))
            .collect()
    }
    fn trace(c: &Coeffs, _data: &[f64], y: &State, obs: &Observables, out: &mut Vec<f64>) {
        let deflection = y[X2] - obs.z0;
        out.extend([
            y[X1],
            y[V1],
            obs.body_accel,
            wk_output(&y[WK0..]),
            y[X2],
            obs.z0,
            obs.z0_acc,
            y[X1] - y[X2],
            c.k_t * deflection,
            c.wheel_load + tyre_force(c, deflection),
            obs.friction_force,
            obs.friction_demand,
            y[Z],
            y[PA],
            y[PS],
            obs.q1,
        ]);
    }
}
