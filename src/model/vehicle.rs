//! The seven-DOF vehicle with friction dampers (MODEL.md §7 with §2): the matrices of eq. 4
//! (assembled with nalgebra in [`super::full_car`]) flattened into one per-instance record that
//! both backends read, a friction damper with its own hydraulic drive at each chosen corner,
//! passive viscous dampers elsewhere, and road inputs at all four wheels. Twin of
//! `shaders/full_car.wgsl`: same function names, same loops over the flattened matrices.

use super::coeffs::{Coeffs, Road};
use super::friction::{balance_demand_with, friction_force, normal_force};
use super::full_car::{assemble, FullCarParams, Matrices};
use super::hydraulics::{hydraulic_rates, spool_accel, valve_command};
use super::road::{input_phase, white_noise};
use crate::params::{Param, ParamValues};
use std::f64::consts::PI;

/// State: q (7), q̇ (7), then per corner the hydraulics (z, ż, P_A, P_s), then per corner the
/// road filter (r₀, r₁).
pub const N_FULL_STATES: usize = 38;
pub type FullState = [f64; N_FULL_STATES];
pub const QD0: usize = 7;
pub const HYD0: usize = 14;
pub const ROAD0: usize = 30;

/// Flattened per-instance record: M⁻¹ (diagonal), P (8×7), K (8×8), C (8×8), K₀ (8×4), C₀
/// (8×4), all row-major, then the suspension spring rate of each corner.
pub const MINV: usize = 0;
pub const P: usize = 7;
pub const K: usize = P + 56;
pub const C: usize = K + 64;
pub const K0: usize = C + 64;
pub const C0: usize = K0 + 32;
pub const SPRING: usize = C0 + 32;
pub const MAT_STRIDE: usize = SPRING + 4;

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

/// Flattens the matrices for both backends.
pub fn flatten(m: &Matrices, p: &ParamValues) -> Vec<f64> {
    let mut out = vec![0.0; MAT_STRIDE];
    for i in 0..7 {
        out[MINV + i] = 1.0 / m.m[(i, i)];
    }
    for r in 0..8 {
        for c in 0..7 {
            out[P + r * 7 + c] = m.p[(r, c)];
        }
        for c in 0..8 {
            out[K + r * 8 + c] = m.k[(r, c)];
            out[C + r * 8 + c] = m.c[(r, c)];
        }
        for c in 0..4 {
            out[K0 + r * 4 + c] = m.k0[(r, c)];
            out[C0 + r * 4 + c] = m.c0[(r, c)];
        }
    }
    let (front, rear) = (p[Param::FrontSpringRate], p[Param::RearSpringRate]);
    out[SPRING..SPRING + 4].copy_from_slice(&[front, front, rear, rear]);
    out
}

/// The road at the four wheels, its reference-wheel values for the road metrics, and the rates
/// of the per-corner filter states.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FullCarRoad {
    pub z0: [f64; 4],
    pub z0d: [f64; 4],
    /// z₀ and z̈₀ at the reference wheel (the driven wheel of a sine, else front left).
    pub z0_ref: f64,
    pub z0_acc_ref: f64,
    pub dr: [f64; 8],
}

/// The standard normal each corner's filter sees in step k: left track stream 0, right track
/// stream 1; the rear wheels see the front's noise `rear_delay_steps` later (zero before), so
/// the rear road is the front road delayed by wheelbase / speed, to a whole step.
pub fn corner_noise(c: &Coeffs, k: u64) -> [f64; 4] {
    let d = c.rear_delay_steps as u64;
    let front = [
        white_noise(c.road_seed, 0, k as u32),
        white_noise(c.road_seed, 1, k as u32),
    ];
    let rear = if k >= d {
        [
            white_noise(c.road_seed, 0, (k - d) as u32),
            white_noise(c.road_seed, 1, (k - d) as u32),
        ]
    } else {
        [0.0, 0.0]
    };
    [front[0], front[1], rear[0], rear[1]]
}

/// Road inputs at stage time t_k + stage·dt (MODEL.md §4 at each wheel; the one-wheel sine of
/// the rig tests on `input_wheel`; the bump and the random roads under all wheels, the rear
/// delayed).
pub fn full_car_road(c: &Coeffs, k: u64, stage: f64, noise: &[f64; 4], r: &[f64]) -> FullCarRoad {
    let mut out = FullCarRoad::default();
    let reference = if c.road == Road::Sine as u32 {
        c.input_wheel as usize
    } else {
        0
    };
    for i in 0..4 {
        let (r0, r1) = (r[2 * i], r[2 * i + 1]);
        let mut acc = 0.0;
        if c.road == Road::Sine as u32 {
            if i == c.input_wheel as usize {
                let ph = 2.0 * PI * input_phase(c.road_cycles_per_step, k, stage);
                out.z0[i] = c.road_amp * ph.sin();
                out.z0d[i] = c.road_amp * c.road_omega * ph.cos();
                acc = -c.road_amp * c.road_omega * c.road_omega * ph.sin();
            }
        } else if c.road == Road::Bump as u32 {
            let delay = if i >= 2 {
                c.rear_delay_steps as f64
            } else {
                0.0
            };
            let phase = ((k as f64 - c.k_start as f64 - delay) + stage) * c.bump_cycles_per_step;
            if (0.0..=1.0).contains(&phase) {
                let s = (PI * phase).sin();
                out.z0[i] = c.bump_h * s * s;
                out.z0d[i] = c.bump_h * c.bump_omega * (2.0 * PI * phase).sin();
                acc = 2.0 * c.bump_h * c.bump_omega * c.bump_omega * (2.0 * PI * phase).cos();
            }
        } else if c.road == Road::Random as u32 {
            let w = noise[i] * c.noise_scale;
            acc = c.rand_wc * c.rand_wc * (c.rand_gain * w - r0) - 2f64.sqrt() * c.rand_wc * r1;
            out.z0[i] = r0;
            out.z0d[i] = r1;
            out.dr[2 * i] = r1;
            out.dr[2 * i + 1] = acc;
        } else {
            let w = noise[i] * c.noise_scale;
            out.z0[i] = r0;
            out.z0d[i] = -c.iso_a * r0 + c.iso_b * w;
            out.dr[2 * i] = out.z0d[i];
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
    pub working_space: [f64; 4],
    pub working_rate: [f64; 4],
    /// Tyre force k_t (z_w − z₀) + c₀ (ż_w − ż₀) at each wheel.
    pub tyre_force: [f64; 4],
    /// z_w − z₀ at each wheel.
    pub tyre_deflection: [f64; 4],
    /// Friction force of each corner's damper (0 where there is none).
    pub friction_force: [f64; 4],
    pub q1: [f64; 4],
    pub demand_active: [bool; 4],
    /// q̈ (bounce, pitch, roll first).
    pub qdd: [f64; 7],
    pub z0_ref: f64,
    pub z0_acc_ref: f64,
}

/// Right-hand side of the vehicle (eq. 4 with the friction forces of eq. 3 at the friction
/// corners): M q̈ = PᵀK₀z₀ + PᵀC₀ż₀ − PᵀKPq − PᵀCPq̇ + G F, evaluated as forces on the eight
/// points, f = K₀z₀ + C₀ż₀ − K z − C ż with z = P q, then q̈ = M⁻¹ Pᵀ f.
pub fn full_car_rhs(
    c: &Coeffs,
    m: &[f64],
    y: &FullState,
    k: u64,
    stage: f64,
    noise: &[f64; 4],
    f_n_delayed: &[f64; 4],
) -> (FullState, FullObservables) {
    let mut dy = [0.0; N_FULL_STATES];
    let mut obs = FullObservables::default();
    let road = full_car_road(c, k, stage, noise, &y[ROAD0..ROAD0 + 8]);
    let mut z = [0.0; 8];
    let mut zd = [0.0; 8];
    for r in 0..8 {
        for j in 0..7 {
            z[r] += m[P + r * 7 + j] * y[j];
            zd[r] += m[P + r * 7 + j] * y[QD0 + j];
        }
    }
    let mut f = [0.0; 8];
    for r in 0..8 {
        let mut acc = 0.0;
        for i in 0..4 {
            acc += m[K0 + r * 4 + i] * road.z0[i] + m[C0 + r * 4 + i] * road.z0d[i];
        }
        for j in 0..8 {
            acc -= m[K + r * 8 + j] * z[j] + m[C + r * 8 + j] * zd[j];
        }
        f[r] = acc;
    }
    for i in 0..4 {
        let ws = z[i] - z[i + 4];
        let wsd = zd[i] - zd[i + 4];
        obs.working_space[i] = ws;
        obs.working_rate[i] = wsd;
        obs.tyre_deflection[i] = z[i + 4] - road.z0[i];
        obs.tyre_force[i] = m[K0 + (i + 4) * 4 + i] * obs.tyre_deflection[i]
            + m[C0 + (i + 4) * 4 + i] * (zd[i + 4] - road.z0d[i]);
        if c.friction_mask & (1 << i) != 0 {
            let h = HYD0 + 4 * i;
            let f_f = friction_force(c, f_n_delayed[i], wsd);
            let f_demand = balance_demand_with(c, m[SPRING + i], ws, wsd);
            let z_cmd = valve_command(c, f_demand / c.a_p, y[h + 3]);
            let (dp_a, dp_s, q1) = hydraulic_rates(c, y[h], y[h + 2], y[h + 3]);
            dy[h] = y[h + 1];
            dy[h + 1] = spool_accel(c, z_cmd, y[h], y[h + 1]);
            dy[h + 2] = dp_a;
            dy[h + 3] = dp_s;
            f[i] += f_f;
            f[i + 4] -= f_f;
            obs.friction_force[i] = f_f;
            obs.q1[i] = q1;
            obs.demand_active[i] = f_demand > 0.0;
        }
    }
    for j in 0..7 {
        let mut g = 0.0;
        for r in 0..8 {
            g += m[P + r * 7 + j] * f[r];
        }
        dy[j] = y[QD0 + j];
        dy[QD0 + j] = m[MINV + j] * g;
        obs.qdd[j] = dy[QD0 + j];
    }
    for i in 0..4 {
        let mut a = 0.0;
        for j in 0..7 {
            a += m[P + i * 7 + j] * obs.qdd[j];
        }
        obs.corner_accel[i] = a;
    }
    dy[ROAD0..ROAD0 + 8].copy_from_slice(&road.dr);
    obs.z0_ref = road.z0_ref;
    obs.z0_acc_ref = road.z0_acc_ref;
    (dy, obs)
}

/// Normal forces recorded into the four frictional-memory histories.
pub fn recorded_normal_forces(c: &Coeffs, y: &FullState) -> [f64; 4] {
    [0, 1, 2, 3].map(|i| normal_force(c, y[HYD0 + 4 * i + 2]))
}

/// Initial state: car at rest, every friction damper at the static hydraulic equilibrium of zero
/// demand (MODEL.md §3).
pub fn full_car_initial_state(c: &Coeffs) -> FullState {
    let mut y = [0.0; N_FULL_STATES];
    if c.friction_mask != 0 {
        let (z, p_a, p_s) = super::equilibrium::hydraulic_equilibrium(c);
        for i in 0..4 {
            if c.friction_mask & (1 << i) != 0 {
                let h = HYD0 + 4 * i;
                y[h] = z;
                y[h + 2] = p_a;
                y[h + 3] = p_s;
            }
        }
    }
    y
}

/// The divergence test of MODEL.md §3 at every corner: a non-finite state, a working space or a
/// tyre deflection beyond 1 m, a pressure outside [−P_c, 10 P_c].
pub fn full_car_diverged(c: &Coeffs, y: &FullState, obs: &FullObservables) -> bool {
    if y.iter().any(|v| !v.is_finite()) {
        return true;
    }
    (0..4).any(|i| {
        let h = HYD0 + 4 * i;
        obs.working_space[i].abs() > 1.0
            || obs.tyre_deflection[i].abs() > 1.0
            || y[h + 2] < -c.p_c
            || y[h + 2] > 10.0 * c.p_c
            || y[h + 3] < -c.p_c
            || y[h + 3] > 10.0 * c.p_c
    })
}
