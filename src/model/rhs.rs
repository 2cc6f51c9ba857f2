//! Right-hand sides: the quarter car with the friction damper (eq. 1 with eqs. 2–18) and the
//! hydraulic drive alone with a blocked actuator (the bench tests of Figs. 7–12).

use super::coeffs::{Coeffs, Control, Demand, ModelKind};
use super::friction::{balance_demand, friction_force, normal_force};
use super::hydraulics::{hydraulic_rates, spool_accel, valve_command};
use super::road::{demand_sine, road_input};

/// State vector, the same for both models (unused entries stay 0):
/// x₁, ẋ₁, x₂, ẋ₂ (car), z, ż (spool), P_A, P_s (pressures), r₀, r₁ (road filter).
pub const N_STATES: usize = 10;
pub type State = [f64; N_STATES];

pub const X1: usize = 0;
pub const V1: usize = 1;
pub const X2: usize = 2;
pub const V2: usize = 3;
pub const Z: usize = 4;
pub const ZD: usize = 5;
pub const PA: usize = 6;
pub const PS: usize = 7;
pub const R0: usize = 8;
pub const R1: usize = 9;

/// What the metrics need at a step boundary, evaluated with the right-hand side.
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
}

/// Quarter car (eq. 1): M₁ẍ₁ = F_f − cẋ − k_s x, M₂ẍ₂ = −F_f + cẋ + k_s x − k_t(x₂ − z₀).
pub fn quarter_car_rhs(
    c: &Coeffs,
    y: &State,
    k: u64,
    stage: f64,
    noise: f64,
    f_n_delayed: f64,
) -> (State, Observables) {
    let mut dy = [0.0; N_STATES];
    let road = road_input(c, k, stage, noise, y[R0], y[R1]);
    let x = y[X1] - y[X2];
    let xd = y[V1] - y[V2];
    let mut f_f = 0.0;
    let mut q1 = 0.0;
    let mut f_demand = 0.0;
    if c.control == Control::Balance as u32 {
        f_f = friction_force(c, f_n_delayed, xd);
        // Balance logic (eq. 18) through the inverse static characteristic (§2.2).
        f_demand = balance_demand(c, x, xd);
        let z_cmd = valve_command(c, f_demand / c.a_p, y[PS]);
        let (dp_a, dp_s, q) = hydraulic_rates(c, y[Z], y[PA], y[PS]);
        dy[Z] = y[ZD];
        dy[ZD] = spool_accel(c, z_cmd, y[Z], y[ZD]);
        dy[PA] = dp_a;
        dy[PS] = dp_s;
        q1 = q;
    }
    let suspension = f_f - c.c * xd - c.k_s * x;
    let a1 = suspension / c.m1;
    let a2 = (-suspension - c.k_t * (y[X2] - road.z0)) / c.m2;
    dy[X1] = y[V1];
    dy[V1] = a1;
    dy[X2] = y[V2];
    dy[V2] = a2;
    dy[R0] = road.dr0;
    dy[R1] = road.dr1;
    let obs = Observables {
        body_accel: a1,
        z0: road.z0,
        z0_acc: road.z0_acc,
        friction_force: f_f,
        q1,
        demand_active: f_demand > 0.0,
        p_demand: 0.0,
    };
    (dy, obs)
}

/// Hydraulic drive alone, actuator blocked: a pressure demand through the inverse static
/// characteristic, or a spool command applied directly (MODEL.md §4).
pub fn hydraulic_drive_rhs(c: &Coeffs, y: &State, k: u64, stage: f64) -> (State, Observables) {
    let mut dy = [0.0; N_STATES];
    let mut p_demand = 0.0;
    let z_cmd = if c.demand == Demand::Pressure as u32 {
        p_demand = demand_sine(
            c.demand_mean,
            c.demand_amp,
            c.demand_cycles_per_step,
            k,
            stage,
        );
        valve_command(c, p_demand, y[PS])
    } else {
        demand_sine(
            c.spool_mean,
            c.spool_amp,
            c.demand_cycles_per_step,
            k,
            stage,
        )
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

/// The right-hand side of an instance at stage time t_k + stage·dt.
pub fn rhs(
    c: &Coeffs,
    y: &State,
    k: u64,
    stage: f64,
    noise: f64,
    f_n_delayed: f64,
) -> (State, Observables) {
    if c.model == ModelKind::QuarterCar as u32 {
        quarter_car_rhs(c, y, k, stage, noise, f_n_delayed)
    } else {
        hydraulic_drive_rhs(c, y, k, stage)
    }
}

/// Normal force recorded into the frictional-memory history at a step boundary.
pub fn recorded_normal_force(c: &Coeffs, y: &State) -> f64 {
    normal_force(c, y[PA])
}
