//! The seven-DOF vehicle with friction dampers (docs/model.md §7 with §2): the matrices of eq. 4
//! (assembled with nalgebra in [`super::full_car`]) reduced to the scalars they are made of, one
//! per-instance record that both backends read and apply sparsely; a friction damper with its
//! own hydraulic drive at each chosen corner, passive viscous dampers elsewhere, and road inputs
//! at all four wheels. Twin of `shaders/full_car.wgsl`: same function names, same arithmetic.
//!
//! Why sparse: of the 259 entries of M⁻¹, P, K, C, K₀ and C₀ only 32 are distinct and
//! non-zero-or-one, and the dense products read every entry in each of the four right-hand sides
//! of a step. Applied from the scalars, a right-hand side is about 60 operations instead of about
//! 1 000 loads and multiply-adds. The dense form stays the definition: a test holds the sparse
//! right-hand side to [`super::full_car::rhs`] on random vehicles and states.

use super::coeffs::{Coeffs, Modes, Road};
use super::friction::{control_demand_by, friction_force, normal_force};
use super::full_car::{assemble, FullCarParams, Matrices};
use super::hydraulics::{hydraulic_rates, max_supply_pressure, spool_accel, valve_command};
use super::metrics::{CornerQuantity, FullCarSlot, Metric, MetricValues, Status, N_METRICS};
use super::modes::hydraulic_modes;
use super::quarter_car::pressures_out_of_bounds;
use super::random_road::{stage_index, stage_samples, track_start, Track};
use super::road::{bump_steps_in, road_phase_rate};
use super::weighting::{vibration_dose_value, wk_modes, wk_output, wk_rates, WK_STATES};
use super::{Forces, Mode, ModeEntry, Model, Reduce};
use crate::numerics::phase;
use crate::params::{Param, ParamValues};

/// State: q (7), q̇ (7), per corner the hydraulics (z, ż, P_A, P_s), then the ISO 2631-1 W_k
/// filters (weighting.rs) of the heave, pitch and roll accelerations: the weighting is linear,
/// so a corner's weighted acceleration is the same combination z − x_i θ + y_i φ of the three
/// filters' outputs as its acceleration is of q̈, and three filters serve the four corners.
/// The random roads are not integrated: they are functions of time (random_road.rs).
pub const N_FULL_STATES: usize = WK0 + 3 * WK_STATES;
pub type FullState = [f64; N_FULL_STATES];
pub const QD0: usize = 7;
pub const HYD0: usize = 14;
/// The first state of the heave filter (then pitch, then roll, WK_STATES each).
pub const WK0: usize = 30;

/// The per-instance vehicle record, read from the matrices of eq. 4 by [`flatten`]: the
/// diagonal of M⁻¹; the body corners' positions (x_i, y_i) from the CG, so that row i of P is
/// z_i = z − x_i θ + y_i φ; the rear axle's half track h (its contact points z_ax ± h φ_ax); and
/// per corner the suspension spring and viscous damper between body corner and contact point
/// (the damper is zero at a friction corner), the tyre's stiffness and damping to the road, and
/// the tyre's static load.
pub const INV_MASS: usize = 0;
pub const CORNER_X: usize = INV_MASS + 7;
pub const CORNER_Y: usize = CORNER_X + 4;
pub const AXLE_HALF_TRACK: usize = CORNER_Y + 4;
pub const SPRING: usize = AXLE_HALF_TRACK + 1;
pub const DAMPER: usize = SPRING + 4;
pub const TYRE_STIFFNESS: usize = DAMPER + 4;
pub const TYRE_DAMPING: usize = TYRE_STIFFNESS + 4;
/// The static load on each tyre, N (the unilateral tyre's limit and the contact test).
pub const STATIC_LOAD: usize = TYRE_DAMPING + 4;
pub const VEHICLE_STRIDE: usize = STATIC_LOAD + 4;

/// The seven-DOF car's per-corner trace signals (name, unit), each written for fl, fr, rl, rr
/// after the body's heave, pitch and roll with their accelerations and the road at the front
/// reference wheel (the driven wheel of a sine, else front left): the body acceleration above the wheel, the working space, the tyre's elastic
/// force (as `tyre_force_rms_*` takes it), the friction force and the actuator pressure.
pub const FULL_CAR_CORNER_TRACE: [(&str, &str); 6] = [
    ("body_accel", "m/s²"),
    ("body_accel_wk", "m/s²"),
    ("working_space", "m"),
    ("tyre_force", "N"),
    ("friction_force", "N"),
    ("actuator_pressure", "Pa"),
];

/// The Table 1 seven-DOF parameters of an instance.
pub fn full_car_params(p: &ParamValues) -> FullCarParams {
    FullCarParams {
        body_mass: p[Param::BodyMass],
        wheel_mass: p[Param::WheelMass],
        axle_mass: p[Param::AxleMass],
        pitch_inertia: p[Param::PitchInertia],
        roll_inertia: p[Param::RollInertia],
        axle_roll_inertia: p[Param::AxleRollInertia],
        front_spring_rate: p[Param::FrontSpringRate],
        rear_spring_rate: p[Param::RearSpringRate],
        damper_coefficient: p[Param::DamperCoefficient],
        tyre_stiffness: p[Param::TyreStiffness],
        tyre_damping: p[Param::TyreDamping],
        cg_to_front_axle: p[Param::CgToFrontAxle],
        cg_to_rear_axle: p[Param::CgToRearAxle],
        track: p[Param::Track],
    }
}

/// The matrices of an instance (friction corners lose their viscous damper).
pub fn matrices(p: &ParamValues, friction_mask: u8) -> Matrices {
    let corners = [0, 1, 2, 3].map(|i| friction_mask & (1 << i) != 0);
    assemble(&full_car_params(p), corners)
}

/// The vehicle record of an instance (see [`VEHICLE_STRIDE`]), read from its matrices: every
/// scalar is an entry of M, P, K, C, K₀ or C₀, so the record cannot drift from [`assemble`].
pub fn flatten(m: &Matrices) -> Vec<f64> {
    use super::full_car::{Q_AXLE_ROLL, Q_PITCH, Q_ROLL, RL};
    let mut out = vec![0.0; VEHICLE_STRIDE];
    for j in 0..7 {
        out[INV_MASS + j] = 1.0 / m.m[(j, j)];
    }
    for i in 0..4 {
        out[CORNER_X + i] = -m.p[(i, Q_PITCH)];
        out[CORNER_Y + i] = m.p[(i, Q_ROLL)];
        // K and C hold s·[[1, −1], [−1, 1]] on (i, i + 4) for each element between body
        // corner i and contact point i + 4, so −K(i, i + 4) is the element alone (K(i + 4,
        // i + 4) also holds the tyre).
        out[SPRING + i] = -m.k[(i, i + 4)];
        out[DAMPER + i] = -m.c[(i, i + 4)];
        out[TYRE_STIFFNESS + i] = m.k0[(i + 4, i)];
        out[TYRE_DAMPING + i] = m.c0[(i + 4, i)];
    }
    out[AXLE_HALF_TRACK] = m.p[(4 + RL, Q_AXLE_ROLL)];
    // Static loads: the body's weight shared between the axles by the lever rule and equally
    // between the sides (the car is symmetric), plus each front wheel's weight and half the
    // rear axle's.
    let g = super::coeffs::GRAVITY;
    let (a, b) = (out[CORNER_X], -out[CORNER_X + 2]);
    let (body, wheel, axle) = (m.m[(0, 0)], m.m[(3, 3)], m.m[(5, 5)]);
    let front = 0.5 * body * g * b / (a + b) + wheel * g;
    let rear = 0.5 * body * g * a / (a + b) + 0.5 * axle * g;
    out[STATIC_LOAD..STATIC_LOAD + 4].copy_from_slice(&[front, front, rear, rear]);
    out
}

/// Row i < 4 of P q: body corner i.
fn body_corner(v: &[f64], q: &[f64], i: usize) -> f64 {
    q[0] - v[CORNER_X + i] * q[1] + v[CORNER_Y + i] * q[2]
}

/// Row 4 + i of P q: contact point i (the front wheels, the ends of the rear axle).
fn contact_point(v: &[f64], q: &[f64], i: usize) -> f64 {
    let h = v[AXLE_HALF_TRACK];
    match i {
        0 => q[3],
        1 => q[4],
        2 => q[5] + h * q[6],
        _ => q[5] - h * q[6],
    }
}

/// The road at the four wheels, its reference-wheel values for the road metrics, and the rates
/// of the per-corner filter states.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FullCarRoad {
    pub z0: [f64; 4],
    pub z0d: [f64; 4],
    /// z₀ and z̈₀ at the reference wheel (the driven wheel, or the front left when all are).
    pub z0_ref: f64,
    pub z0_acc_ref: f64,
}

/// Road inputs at stage time t_k + stage·dt (docs/model.md §4 at each wheel): under the
/// `input_wheel` alone (a four-post rig with one post moving) or under all wheels (the bump and
/// the random roads with the rear delayed, a sine in phase).
/// `random` holds the random or ISO road's (z₀, ż₀, z̈₀) under each wheel at this time
/// (random_road.rs: left track under fl and rl, right under fr and rr, the rear a wheelbase
/// later).
pub fn full_car_road(c: &Coeffs, k: u64, stage: f64, random: &[[f64; 3]; 4]) -> FullCarRoad {
    let mut out = FullCarRoad::default();
    // One driven wheel (the others stand still) or all of them; the reference is the driven
    // wheel, or the front left when all are driven.
    let all = c.input_wheel >= super::coeffs::ALL_WHEELS as u32;
    let reference = if all { 0 } else { c.input_wheel as usize };
    for (i, under_wheel) in random.iter().enumerate() {
        let mut acc = 0.0;
        if !all && i != c.input_wheel as usize {
            // Still.
        } else if c.road == Road::Sine as u32 {
            {
                let (sin, cos) = (
                    phase::sin_at(road_phase_rate(c), k, stage),
                    phase::cos_at(road_phase_rate(c), k, stage),
                );
                out.z0[i] = c.road_amp * sin;
                out.z0d[i] = c.road_amp * c.road_omega * cos;
                acc = -c.road_amp * c.road_omega * c.road_omega * sin;
            }
        } else if c.road == Road::Bump as u32 {
            let delay = if i >= 2 { c.rear_delay_steps as u64 } else { 0 };
            let phase = (bump_steps_in(c, k, delay) + stage) * c.bump_cycles_per_step;
            if (0.0..=1.0).contains(&phase) {
                // sin(π·phase) as sin(2π·phase/2), the double angle at the same angle in
                // [−½, ½] of a cycle (road_input of road.rs).
                let s = phase::sin_turns(0.5 * phase);
                let centred = phase::turns_centred(phase);
                out.z0[i] = c.bump_h * s * s;
                out.z0d[i] = c.bump_h * c.bump_omega * phase::sin_turns(centred);
                acc = 2.0 * c.bump_h * c.bump_omega * c.bump_omega * phase::cos_turns(centred);
            }
        } else {
            [out.z0[i], out.z0d[i], acc] = *under_wheel;
        }
        if i == reference {
            out.z0_ref = out.z0[i];
            out.z0_acc_ref = acc;
        }
    }
    out
}

/// What the metrics need at a step boundary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FullObservables {
    /// Body acceleration at the four corners, (P q̈)₁…₄.
    pub corner_accel: [f64; 4],
    /// The same, W_k-weighted: P applied to the heave, pitch and roll filters' outputs.
    pub corner_accel_wk: [f64; 4],
    /// The tyre's elastic force over its static load.
    pub tyre_load_ratio: [f64; 4],
    pub working_space: [f64; 4],
    pub working_rate: [f64; 4],
    /// The tyre's elastic force k_t (z_w − z₀) at each wheel. The tyre damping c₀(ż_w − ż₀) acts in
    /// the dynamics but is left out of the metric: on the ISO 8608 road ż₀ jumps at every grid
    /// point, so the elastic force is the quantity that compares across roads.
    pub tyre_force: [f64; 4],
    /// z_w − z₀ at each wheel.
    pub tyre_deflection: [f64; 4],
    /// The tyre's total load (static load − k_t(z_w − z₀)) at or below zero.
    pub contact_lost: [bool; 4],
    /// Friction force of each corner's damper (0 where there is none).
    pub friction_force: [f64; 4],
    pub q1: [f64; 4],
    pub demand_active: [bool; 4],
    /// q̈ (bounce, pitch, roll first).
    pub qdd: [f64; 7],
    pub z0_ref: f64,
    pub z0_acc_ref: f64,
}

/// The forces of the suspension elements and tyres on the eight points z = P q (f = K₀z₀ +
/// C₀ż₀ − K z − C ż, without the friction dampers), with the kinematics they came from.
pub struct PointForces {
    /// On the body corners, N.
    pub fa: [f64; 4],
    /// On the contact points, N.
    pub fb: [f64; 4],
    pub working_space: [f64; 4],
    pub working_rate: [f64; 4],
    pub tyre_deflection: [f64; 4],
}

/// [`PointForces`] at coordinates q, rates q̇ and road z₀, ż₀ under each wheel; a `unilateral`
/// tyre cannot pull (its force stops at minus the static load).
pub fn point_forces(
    v: &[f64],
    q: &[f64],
    qd: &[f64],
    z0: &[f64; 4],
    z0d: &[f64; 4],
    unilateral: bool,
    bump_stop: &dyn Fn(f64) -> f64,
) -> PointForces {
    let mut out = PointForces {
        fa: [0.0; 4],
        fb: [0.0; 4],
        working_space: [0.0; 4],
        working_rate: [0.0; 4],
        tyre_deflection: [0.0; 4],
    };
    for i in 0..4 {
        let ws = body_corner(v, q, i) - contact_point(v, q, i);
        let wsd = body_corner(v, qd, i) - contact_point(v, qd, i);
        let deflection = contact_point(v, q, i) - z0[i];
        // The suspension element pushes body corner and contact point apart; the tyre pushes
        // the contact point up from the road.
        let suspension = -v[SPRING + i] * ws - v[DAMPER + i] * wsd - bump_stop(ws);
        let tyre = -v[TYRE_STIFFNESS + i] * deflection
            - v[TYRE_DAMPING + i] * (contact_point(v, qd, i) - z0d[i]);
        out.fa[i] = suspension;
        out.fb[i] = -suspension
            + if unilateral {
                tyre.max(-v[STATIC_LOAD + i])
            } else {
                tyre
            };
        out.working_space[i] = ws;
        out.working_rate[i] = wsd;
        out.tyre_deflection[i] = deflection;
    }
    out
}

/// q̈ = M⁻¹ Pᵀ f from the forces on the body corners (fa) and contact points (fb). The columns
/// of P are bounce (1 at every body corner), pitch (−x_i), roll (y_i), the two front wheels,
/// the axle (1 at both rear contacts) and its roll (±h).
pub fn accelerations(v: &[f64], fa: &[f64; 4], fb: &[f64; 4]) -> [f64; 7] {
    let h = v[AXLE_HALF_TRACK];
    let mut g = [0.0; 7];
    for i in 0..4 {
        g[0] += fa[i];
        g[1] -= v[CORNER_X + i] * fa[i];
        g[2] += v[CORNER_Y + i] * fa[i];
    }
    g[3] = fb[0];
    g[4] = fb[1];
    g[5] = fb[2] + fb[3];
    g[6] = h * (fb[2] - fb[3]);
    std::array::from_fn(|j| v[INV_MASS + j] * g[j])
}

/// Right-hand side of the vehicle (eq. 4 with the friction forces of eq. 3 at the friction
/// corners): M q̈ = PᵀK₀z₀ + PᵀC₀ż₀ − PᵀKPq − PᵀCPq̇ + G F, evaluated as forces on the eight
/// points, f = K₀z₀ + C₀ż₀ − K z − C ż with z = P q, then q̈ = M⁻¹ Pᵀ f, every product applied
/// from the vehicle record `v` (see [`VEHICLE_STRIDE`]).
pub fn full_car_rhs(
    c: &Coeffs,
    v: &[f64],
    y: &FullState,
    k: u64,
    stage: f64,
    random: &[[f64; 3]; 4],
    f_n_delayed: &[f64; 4],
) -> (FullState, FullObservables) {
    let mut dy = [0.0; N_FULL_STATES];
    let mut obs = FullObservables::default();
    let road = full_car_road(c, k, stage, random);
    let (q, qd) = (&y[..7], &y[QD0..QD0 + 7]);
    let PointForces {
        mut fa,
        mut fb,
        working_space,
        working_rate,
        tyre_deflection,
    } = point_forces(
        v,
        q,
        qd,
        &road.z0,
        &road.z0d,
        c.tyre == super::coeffs::Tyre::Unilateral as u32,
        &|ws| super::quarter_car::bump_stop_force(c, ws),
    );
    obs.working_space = working_space;
    obs.working_rate = working_rate;
    obs.tyre_deflection = tyre_deflection;
    for i in 0..4 {
        obs.tyre_force[i] = v[TYRE_STIFFNESS + i] * tyre_deflection[i];
        obs.contact_lost[i] = v[STATIC_LOAD + i] - obs.tyre_force[i] <= 0.0;
        obs.tyre_load_ratio[i] = obs.tyre_force[i] / v[STATIC_LOAD + i];
        if c.friction_mask & (1 << i) != 0 {
            let (ws, wsd) = (working_space[i], working_rate[i]);
            let h = HYD0 + 4 * i;
            let f_f = friction_force(c, f_n_delayed[i], wsd);
            let (v_body, v_wheel) = (body_corner(v, qd, i), contact_point(v, qd, i));
            // The corner's own law (control_fl …), 4 bits a corner.
            let law = (c.corner_laws >> (4 * i)) & 0xF;
            let f_demand = control_demand_by(law, c, v[SPRING + i], ws, wsd, v_body, v_wheel);
            let z_cmd = valve_command(c, f_demand * c.inv_a_p, y[h + 3]);
            let (dp_a, dp_s, q1) = hydraulic_rates(c, y[h], y[h + 2], y[h + 3]);
            dy[h] = y[h + 1];
            dy[h + 1] = spool_accel(c, z_cmd, y[h], y[h + 1]);
            dy[h + 2] = dp_a;
            dy[h + 3] = dp_s;
            fa[i] += f_f;
            fb[i] -= f_f;
            obs.friction_force[i] = f_f;
            obs.q1[i] = q1;
            obs.demand_active[i] = f_demand > 0.0;
        }
    }
    obs.qdd = accelerations(v, &fa, &fb);
    dy[..QD0].copy_from_slice(qd);
    dy[QD0..QD0 + 7].copy_from_slice(&obs.qdd);
    let mut weighted = [0.0; 3];
    for (j, w) in weighted.iter_mut().enumerate() {
        let at = WK0 + WK_STATES * j;
        wk_rates(
            &y[at..at + WK_STATES],
            obs.qdd[j],
            &mut dy[at..at + WK_STATES],
        );
        *w = wk_output(&y[at..at + WK_STATES]);
    }
    for i in 0..4 {
        obs.corner_accel[i] = body_corner(v, &obs.qdd, i);
        obs.corner_accel_wk[i] = body_corner(v, &weighted, i);
    }
    obs.z0_ref = road.z0_ref;
    obs.z0_acc_ref = road.z0_acc_ref;
    (dy, obs)
}

/// Normal forces recorded into the four frictional-memory histories.
pub fn recorded_normal_forces(c: &Coeffs, y: &FullState) -> Forces {
    [0, 1, 2, 3].map(|i| normal_force(c, y[HYD0 + 4 * i + 2]))
}

/// Initial state: car at rest, every friction damper at the static hydraulic equilibrium of its
/// control law's demand at rest (docs/model.md §3).
pub fn full_car_initial_state(c: &Coeffs) -> FullState {
    let mut y = [0.0; N_FULL_STATES];
    if c.friction_mask != 0 {
        for i in 0..4 {
            if c.friction_mask & (1 << i) != 0 {
                // The corner's own law's demand at rest.
                let corner = Coeffs {
                    control: (c.corner_laws >> (4 * i)) & 0xF,
                    ..*c
                };
                let (z, p_a, p_s) = super::equilibrium::hydraulic_equilibrium(&corner);
                let h = HYD0 + 4 * i;
                y[h] = z;
                y[h + 2] = p_a;
                y[h + 3] = p_s;
            }
        }
    }
    y
}

/// The bounds of the divergence test of docs/model.md §3 at every corner: a working space or a
/// tyre deflection beyond 1 m, a pressure outside [−P_c, 10 P_c].
pub fn full_car_out_of_bounds(c: &Coeffs, y: &FullState, obs: &FullObservables) -> bool {
    (0..4).any(|i| {
        let h = HYD0 + 4 * i;
        !(obs.working_space[i].abs() <= 1.0 && obs.tyre_deflection[i].abs() <= 1.0)
            || pressures_out_of_bounds(c, y[h + 2], y[h + 3])
    })
}

// The sums record, one quantity for the four corners (fl, fr, rl, rr) in each group of four
// slots, so the GPU keeps each group in one vec4: accel², |accel| max, ws², |ws| max, tyre²,
// P_A − p_ref, P_A max, friction power, hydraulic power, active samples; then (bounce², pitch²,
// roll², count) and (z₀², z̈₀² of the reference wheel, unused, unused); then contact-lost
// samples, the largest and the smallest signed corner acceleration, the W_k-weighted corner
// acceleration's square and fourth power, and the square of the tyre load ratio.
pub const FULL_SUMS_LEN: usize = 72;
pub const FS_ACCEL_SQ: usize = 0;
pub const FS_ACCEL_ABS_MAX: usize = 4;
pub const FS_WS_SQ: usize = 8;
pub const FS_WS_ABS_MAX: usize = 12;
pub const FS_TYRE_SQ: usize = 16;
pub const FS_PA_REL: usize = 20;
pub const FS_PA_MAX: usize = 24;
pub const FS_FRICTION_POWER: usize = 28;
pub const FS_HYDRAULIC_POWER: usize = 32;
pub const FS_ACTIVE: usize = 36;
/// Bounce², pitch², roll² at 40, 41, 42.
pub const FS_BODY_SQ: usize = 40;
pub const FS_COUNT: usize = 43;
pub const FS_ROAD_SQ: usize = 44;
pub const FS_ROAD_ACC_SQ: usize = 45;
/// Samples with each tyre's total load at or below zero.
pub const FS_CONTACT_LOST: usize = 48;
/// The signed extremes of each corner's body acceleration.
pub const FS_ACCEL_MAX: usize = 52;
pub const FS_ACCEL_MIN: usize = 56;
pub const FS_WK_SQ: usize = 60;
pub const FS_WK_4: usize = 64;
pub const FS_TYRE_LOAD_SQ: usize = 68;

const fn full_sums() -> [Reduce; FULL_SUMS_LEN] {
    let mut r = [Reduce::Sum; FULL_SUMS_LEN];
    let mut i = 0;
    while i < 4 {
        r[FS_ACCEL_ABS_MAX + i] = Reduce::Max;
        r[FS_WS_ABS_MAX + i] = Reduce::Max;
        r[FS_PA_MAX + i] = Reduce::Max;
        r[FS_ACCEL_MAX + i] = Reduce::Max;
        r[FS_ACCEL_MIN + i] = Reduce::Min;
        i += 1;
    }
    r
}
const FULL_SUMS: [Reduce; FULL_SUMS_LEN] = full_sums();

/// The seven-DOF vehicle with friction dampers at the corners of its friction mask.
pub struct FullCar;

impl Model for FullCar {
    type State = FullState;
    type Obs = FullObservables;
    type Inputs = [[[f64; 3]; 4]; 3];
    /// fl, fr, rl, rr: the left and right tracks, and the same tracks a wheelbase later.
    type Roads = [Track; 4];
    const KIND: super::ModelKind = super::ModelKind::FullCar;
    const ROAD_TRACKS: usize = 4;
    const N_RINGS: usize = 4;
    const SUMS: &'static [Reduce] = &FULL_SUMS;
    const DATA_STRIDE: usize = VEHICLE_STRIDE;

    fn zero_state() -> FullState {
        [0.0; N_FULL_STATES]
    }
    fn instance_data(modes: Modes, p: &ParamValues) -> Vec<f64> {
        flatten(&matrices(p, modes.friction_mask))
    }
    fn initial_state(c: &Coeffs, _: &[f64]) -> FullState {
        full_car_initial_state(c)
    }
    fn reference_pressure(c: &Coeffs, y0: &FullState) -> f64 {
        (0..4)
            .find(|&i| c.friction_mask & (1 << i) != 0)
            .map(|i| y0[HYD0 + 4 * i + 2])
            .unwrap_or(0.0)
    }
    /// The eigenvalues of the linear vehicle's state matrix [[0, I], [−M⁻¹PᵀKP, −M⁻¹PᵀCP]]
    /// (nalgebra), the friction slope of each friction corner acting on that corner's
    /// working-space inverse mass (W M⁻¹ Wᵀ)ᵢᵢ, the road filter and the hydraulics.
    fn modes(c: &Coeffs, modes: Modes, p: &ParamValues) -> Vec<ModeEntry> {
        use nalgebra::SMatrix;
        // With the bump stops engaged each suspension is k_s + k_bs stiff: the step must hold
        // there too.
        let mut stiff = *p;
        stiff[Param::FrontSpringRate] += c.k_bs;
        stiff[Param::RearSpringRate] += c.k_bs;
        let m = matrices(&stiff, modes.friction_mask);
        let minv = m.mass_inverse();
        let mut a = SMatrix::<f64, 14, 14>::zeros();
        let ak = -(minv * m.stiffness());
        let ac = -(minv * m.damping());
        for i in 0..7 {
            a[(i, 7 + i)] = 1.0;
            for j in 0..7 {
                a[(7 + i, j)] = ak[(i, j)];
                a[(7 + i, 7 + j)] = ac[(i, j)];
            }
        }
        let mut out: Vec<ModeEntry> = a
            .complex_eigenvalues()
            .iter()
            .map(|l| Mode::new("vehicle", l.re, l.im).into())
            .collect();
        let slope = c.mu * c.a_p * max_supply_pressure(c) / c.v_eps;
        for i in 0..4 {
            if c.friction_mask & (1 << i) != 0 {
                let inv_mass: f64 = (0..7)
                    .map(|j| (m.p[(i, j)] - m.p[(i + 4, j)]).powi(2) * minv[(j, j)])
                    .sum();
                out.push(Mode::new("friction slope", -slope * inv_mass, 0.0).into());
            }
        }
        if c.friction_mask != 0 {
            out.extend(hydraulic_modes(c));
        }
        out.extend(wk_modes().into_iter().map(ModeEntry::from));
        out
    }
    fn road_start(c: &Coeffs) -> [Track; 4] {
        [0, 1, 0, 1].map(|track| track_start(c, track))
    }
    fn step_inputs(c: &Coeffs, k: u64, roads: &mut [Track; 4]) -> [[[f64; 3]; 4]; 3] {
        let mut out = [[[0.0; 3]; 4]; 3];
        if c.road == Road::Random as u32 || c.road == Road::Iso8608 as u32 {
            for (corner, g) in roads.iter_mut().enumerate() {
                let s = stage_samples(c, g, (corner % 2) as u32, k, corner >= 2);
                for (stage, v) in s.into_iter().enumerate() {
                    out[stage][corner] = v;
                }
            }
        }
        out
    }
    fn rhs(
        c: &Coeffs,
        data: &[f64],
        y: &FullState,
        k: u64,
        stage: f64,
        road: &[[[f64; 3]; 4]; 3],
        f_n: &Forces,
    ) -> (FullState, FullObservables) {
        full_car_rhs(c, data, y, k, stage, &road[stage_index(stage)], f_n)
    }
    fn recorded_normal_forces(c: &Coeffs, y: &FullState) -> Forces {
        recorded_normal_forces(c, y)
    }
    fn out_of_bounds(c: &Coeffs, y: &FullState, obs: &FullObservables) -> bool {
        full_car_out_of_bounds(c, y, obs)
    }
    fn accumulate(s: &mut [f64], c: &Coeffs, y: &FullState, obs: &FullObservables, _k: u64) {
        s[FS_COUNT] += 1.0;
        for i in 0..4 {
            let a = obs.corner_accel[i];
            let ws = obs.working_space[i];
            s[FS_ACCEL_SQ + i] += a * a;
            s[FS_ACCEL_ABS_MAX + i] = s[FS_ACCEL_ABS_MAX + i].max(a.abs());
            s[FS_ACCEL_MAX + i] = s[FS_ACCEL_MAX + i].max(a);
            s[FS_ACCEL_MIN + i] = s[FS_ACCEL_MIN + i].min(a);
            s[FS_WS_SQ + i] += ws * ws;
            s[FS_WS_ABS_MAX + i] = s[FS_WS_ABS_MAX + i].max(ws.abs());
            s[FS_TYRE_SQ + i] += obs.tyre_force[i] * obs.tyre_force[i];
            let h = HYD0 + 4 * i;
            s[FS_PA_REL + i] += y[h + 2] - c.p_ref;
            s[FS_PA_MAX + i] = s[FS_PA_MAX + i].max(y[h + 2]);
            s[FS_FRICTION_POWER + i] += -obs.friction_force[i] * obs.working_rate[i];
            s[FS_HYDRAULIC_POWER + i] += y[h + 3] * obs.q1[i];
            s[FS_ACTIVE + i] += if obs.demand_active[i] { 1.0 } else { 0.0 };
            s[FS_CONTACT_LOST + i] += if obs.contact_lost[i] { 1.0 } else { 0.0 };
            let a_w2 = obs.corner_accel_wk[i] * obs.corner_accel_wk[i];
            s[FS_WK_SQ + i] += a_w2;
            s[FS_WK_4 + i] += a_w2 * a_w2;
            s[FS_TYRE_LOAD_SQ + i] += obs.tyre_load_ratio[i] * obs.tyre_load_ratio[i];
        }
        for j in 0..3 {
            s[FS_BODY_SQ + j] += obs.qdd[j] * obs.qdd[j];
        }
        s[FS_ROAD_SQ] += obs.z0_ref * obs.z0_ref;
        s[FS_ROAD_ACC_SQ] += obs.z0_acc_ref * obs.z0_acc_ref;
    }
    fn finish(c: &Coeffs, s: &[f64], status: Status) -> MetricValues {
        let mut out: MetricValues = [None; N_METRICS];
        let n = s[FS_COUNT];
        if status != Status::Ok || n == 0.0 {
            return out;
        }
        let modes = c.modes();
        let rms = |v: f64| (v / n).sqrt();
        let road_acc = rms(s[FS_ROAD_ACC_SQ]);
        for &m in Metric::ALL {
            if !m.applies(modes) {
                continue;
            }
            let v = match m.full_car_slot() {
                Some(FullCarSlot::Corner(q, i)) => match q {
                    CornerQuantity::BodyAccelRms => Some(rms(s[FS_ACCEL_SQ + i])),
                    CornerQuantity::BodyAccelPeak => Some(s[FS_ACCEL_ABS_MAX + i]),
                    CornerQuantity::BodyAccelMax => Some(s[FS_ACCEL_MAX + i]),
                    CornerQuantity::BodyAccelMin => Some(s[FS_ACCEL_MIN + i]),
                    CornerQuantity::BodyAccelWkRms => Some(rms(s[FS_WK_SQ + i])),
                    CornerQuantity::BodyAccelVdv => {
                        Some(vibration_dose_value(s[FS_WK_4 + i], c.dt))
                    }
                    CornerQuantity::TyreLoadRatio => Some(rms(s[FS_TYRE_LOAD_SQ + i])),
                    CornerQuantity::WorkingSpaceRms => Some(rms(s[FS_WS_SQ + i])),
                    CornerQuantity::WorkingSpacePeak => Some(s[FS_WS_ABS_MAX + i]),
                    CornerQuantity::TyreForceRms => Some(rms(s[FS_TYRE_SQ + i])),
                    CornerQuantity::Transmissibility => {
                        (road_acc > 0.0).then(|| rms(s[FS_ACCEL_SQ + i]) / road_acc)
                    }
                    CornerQuantity::ActuatorPressureMean => Some(c.p_ref + s[FS_PA_REL + i] / n),
                    CornerQuantity::ActuatorPressurePeak => Some(s[FS_PA_MAX + i]),
                    CornerQuantity::FrictionPowerMean => Some(s[FS_FRICTION_POWER + i] / n),
                    CornerQuantity::HydraulicPowerMean => Some(s[FS_HYDRAULIC_POWER + i] / n),
                    CornerQuantity::ControlActiveFraction => Some(s[FS_ACTIVE + i] / n),
                    CornerQuantity::TyreContactLossFraction => Some(s[FS_CONTACT_LOST + i] / n),
                },
                Some(FullCarSlot::Body(j)) => Some(rms(s[FS_BODY_SQ + j])),
                None => match m {
                    Metric::RoadDisplacementRms => Some(rms(s[FS_ROAD_SQ])),
                    Metric::RoadAccelRms => Some(road_acc),
                    _ => None,
                },
            };
            out[m.index()] = v.filter(|x| x.is_finite());
        }
        out
    }
    fn trace_signals() -> Vec<(String, &'static str)> {
        let mut v: Vec<(String, &'static str)> = [
            ("heave", "m"),
            ("pitch", "rad"),
            ("roll", "rad"),
            ("heave_accel", "m/s²"),
            ("pitch_accel", "rad/s²"),
            ("roll_accel", "rad/s²"),
            ("road_displacement", "m"),
            ("road_accel", "m/s²"),
        ]
        .iter()
        .map(|(n, u)| (n.to_string(), *u))
        .collect();
        for (name, unit) in FULL_CAR_CORNER_TRACE {
            for corner in super::coeffs::CORNERS {
                v.push((format!("{name}_{corner}"), unit));
            }
        }
        v
    }
    fn trace(_c: &Coeffs, _data: &[f64], y: &FullState, obs: &FullObservables, out: &mut Vec<f64>) {
        out.extend([y[0], y[1], y[2], obs.qdd[0], obs.qdd[1], obs.qdd[2]]);
        out.extend([obs.z0_ref, obs.z0_acc_ref]);
        out.extend(obs.corner_accel);
        out.extend(obs.corner_accel_wk);
        out.extend(obs.working_space);
        out.extend(obs.tyre_force);
        out.extend(obs.friction_force);
        out.extend((0..4).map(|i| y[HYD0 + 4 * i + 2]));
    }
}
