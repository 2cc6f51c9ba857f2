//! Initial state (docs/model.md §3): car at rest, spool at its command, and P_A, P_s at the static
//! equilibrium of the hydraulics (Ṗ_A = Ṗ_s = 0) with the same blended orifice law as the
//! dynamics. Where the demand is non-zero the command depends on P_s, so z, P_A and P_s are
//! solved jointly: an outer root on P_s, an inner one on P_A.

use super::coeffs::{Coeffs, Control, Demand, ModelKind};
use super::friction::control_demand;
use super::hydraulics::{
    max_supply_pressure, orifice_flow, relief_flow, valve_areas, valve_command,
};
use super::quarter_car::{State, N_STATES, PA, PS, Z};

/// Root of a function with a sign change on [lo, hi] by the Illinois variant of regula falsi
/// (superlinear, never leaves the bracket).
pub fn bracketed_root(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let mut f_lo = f(lo);
    let mut f_hi = f(hi);
    if f_lo == 0.0 {
        return lo;
    }
    if f_hi == 0.0 || f_lo.signum() == f_hi.signum() {
        return hi;
    }
    let mut side = 0i32;
    for _ in 0..200 {
        let x = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
        let x = if x.is_finite() && x > lo && x < hi {
            x
        } else {
            0.5 * (lo + hi)
        };
        let fx = f(x);
        if fx == 0.0 || (hi - lo).abs() <= 1e-14 * (lo.abs() + hi.abs()) {
            return x;
        }
        if fx.signum() == f_hi.signum() {
            hi = x;
            f_hi = fx;
            if side == 1 {
                f_lo *= 0.5;
            }
            side = 1;
        } else {
            lo = x;
            f_lo = fx;
            if side == -1 {
                f_hi *= 0.5;
            }
            side = -1;
        }
    }
    0.5 * (lo + hi)
}

/// The spool command at t = 0 for a given supply pressure.
fn initial_command(c: &Coeffs, p_s: f64) -> f64 {
    if c.model == ModelKind::HydraulicDrive as u32 {
        if c.demand == Demand::Pressure as u32 {
            valve_command(c, c.demand_mean, p_s)
        } else {
            c.spool_mean
        }
    } else {
        // The car starts at rest (x = ẋ = 0): the law's demand at rest, zero for the balance
        // logic, the minimum force for the skyhook and groundhook laws, the constant law's force.
        let at_rest = control_demand(c, c.k_s, 0.0, 0.0, 0.0, 0.0);
        valve_command(c, at_rest * c.inv_a_p, p_s)
    }
}

/// Blocked-port chamber pressure where Q₁ = Q₃ at spool position `z` and supply `p_s`.
pub fn chamber_equilibrium(c: &Coeffs, z: f64, p_s: f64) -> f64 {
    let (a1, a3) = valve_areas(c, z);
    bracketed_root(c.p_t, p_s, |p_a| {
        orifice_flow(c, a1, p_s - p_a) - orifice_flow(c, a3, p_a - c.p_t)
    })
}

/// Joint static equilibrium (z, P_A, P_s) of the hydraulics.
pub fn hydraulic_equilibrium(c: &Coeffs) -> (f64, f64, f64) {
    let supply_balance = |p_s: f64| {
        let z = initial_command(c, p_s);
        let p_a = chamber_equilibrium(c, z, p_s);
        let (a1, _) = valve_areas(c, z);
        c.q_p - orifice_flow(c, a1, p_s - p_a) - relief_flow(c, p_s)
    };
    let p_s = bracketed_root(c.p_t, max_supply_pressure(c), supply_balance);
    let z = initial_command(c, p_s);
    (z, chamber_equilibrium(c, z, p_s), p_s)
}

/// The initial state of an instance.
pub fn initial_state(c: &Coeffs) -> State {
    let mut y = [0.0; N_STATES];
    let hydraulics_simulated =
        c.model == ModelKind::HydraulicDrive as u32 || Control::word_has_friction_damper(c.control);
    if hydraulics_simulated {
        let (z, p_a, p_s) = hydraulic_equilibrium(c);
        y[Z] = z;
        y[PA] = p_a;
        y[PS] = p_s;
    }
    y
}
