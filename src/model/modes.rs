//! Linearised modes that bound the RK4 step (docs/model.md §3): second-order mechanical modes, the
//! spool, the actuator and supply pressures at the operating points a run can reach (zero demand,
//! valve null, full opening) and the road filters. The models list theirs from these.

use super::coeffs::Coeffs;
use super::equilibrium::{bracketed_root, chamber_equilibrium};
use super::hydraulics::{max_supply_pressure, orifice_flow, relief_flow, valve_areas};
use super::{Mode, ModeEntry};

/// Eigenvalues of m s² + d s + k = 0 as (re, im).
pub fn second_order_modes(m: f64, d: f64, k: f64) -> [(f64, f64); 2] {
    let disc = d * d - 4.0 * m * k;
    if disc < 0.0 {
        let re = -d / (2.0 * m);
        let im = (-disc).sqrt() / (2.0 * m);
        [(re, im), (re, -im)]
    } else {
        let s = disc.sqrt();
        [((-d - s) / (2.0 * m), 0.0), ((-d + s) / (2.0 * m), 0.0)]
    }
}

/// Slope dq/dΔp of the blended orifice law.
fn orifice_slope(c: &Coeffs, area: f64, dp: f64) -> f64 {
    let p2 = c.p_tr * c.p_tr;
    let s = dp * dp + p2;
    c.orifice_k * area * (0.5 * dp * dp + p2) / s.powf(1.25)
}

/// Eigenvalues of the (P_A, P_s) pair linearised at spool position z and its static equilibrium.
fn pressure_modes(c: &Coeffs, z: f64) -> [f64; 2] {
    let (a1, a3) = valve_areas(c, z);
    let balance = |p_s: f64| {
        let p_a = chamber_equilibrium(c, z, p_s);
        c.q_p - orifice_flow(c, a1, p_s - p_a) - relief_flow(c, p_s)
    };
    let p_s = bracketed_root(c.p_t, max_supply_pressure(c), balance);
    let p_a = chamber_equilibrium(c, z, p_s);
    let d1 = orifice_slope(c, a1, p_s - p_a);
    let d3 = orifice_slope(c, a3, p_a - c.p_t);
    // Jacobian of (Ṗ_A, Ṗ_s); the relief slope 1/k_rv is taken as open (the stiffer case).
    let j11 = -c.bv_a * (d1 + d3);
    let j12 = c.bv_a * d1;
    let j21 = c.bv_s * d1;
    let j22 = -c.bv_s * (d1 + 1.0 / c.k_rv);
    let tr = j11 + j22;
    let det = j11 * j22 - j12 * j21;
    // j12·j21 ≥ 0, so both eigenvalues are real; det = b_A·b_s·(d₁/k_rv + d₁d₃ + d₃/k_rv) ≥ 0,
    // so both are ≤ 0. Cancellation in det could leave the smaller one a rounding error above
    // zero, a mode no step is stable for: it is held at zero (no mode), as exact arithmetic
    // gives, and as pressure_rate_bound takes for granted.
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    [0.5 * tr - disc, (0.5 * tr + disc).min(0.0)]
}

/// A bound on |λ| of both [`pressure_modes`] at spool position z from the valve's areas alone,
/// without the equilibrium's root solves. Each orifice slope is largest at Δp = 0, where it is
/// k·A/√p_tr ((½Δp² + p_tr²)/(Δp² + p_tr²)^{5/4} falls as Δp² grows); both eigenvalues are real
/// and negative (det J ≥ 0, tr J < 0), so each |λ| ≤ |tr J| = b_A(d₁ + d₃) + b_s(d₁ + 1/k_rv).
/// Infinite where p_tr = 0 (the slope has no bound); 10⁻⁶ above the exact bound for rounding.
fn pressure_rate_bound(c: &Coeffs, z: f64) -> f64 {
    let (a1, a3) = valve_areas(c, z);
    let slope_max = |area: f64| c.orifice_k * area / c.p_tr.sqrt();
    let (d1, d3) = (slope_max(a1), slope_max(a3));
    let trace = c.bv_a * (d1 + d3) + c.bv_s * (d1 + 1.0 / c.k_rv);
    if trace.is_finite() {
        trace * (1.0 + 1e-6)
    } else {
        f64::INFINITY
    }
}

/// The hydraulic drive's modes: the spool, and the pressures at the operating points (each
/// pair deferred behind [`pressure_rate_bound`]: their root solves were most of planning).
pub fn hydraulic_modes(c: &Coeffs) -> Vec<ModeEntry> {
    let mut modes: Vec<ModeEntry> = Vec::new();
    for (re, im) in second_order_modes(1.0, 2.0 * c.xi_v * c.w_n, c.w_n * c.w_n) {
        modes.push(Mode::new("spool", re, im).into());
    }
    for (name, z) in [
        ("actuator pressure at zero demand", -c.u),
        ("actuator pressure at valve null", 0.0),
        ("actuator pressure at full opening", c.u),
    ] {
        let c = *c;
        modes.push(ModeEntry::Deferred {
            rate_bound: pressure_rate_bound(&c, z),
            compute: Box::new(move || {
                pressure_modes(&c, z)
                    .iter()
                    .map(|&lam| Mode::new(name, lam, 0.0))
                    .collect()
            }),
        });
    }
    modes
}
