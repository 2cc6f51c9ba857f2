//! Step-size limit of each instance (MODEL.md §3). The right-hand side is linearised at the
//! operating points a run can reach, every mode's eigenvalue λ is found, and the largest h with
//! |R(hλ)| ≤ 1 for RK4's stability polynomial R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 is taken
//! (on the negative real axis that is |λ|h ≤ 2.785). A margin of [`MARGIN`] covers what the
//! linearisation leaves out (the controller's switching, the delay loop).

use crate::model::coeffs::{Coeffs, Control, ModelKind, Road};
use crate::model::equilibrium::{bracketed_root, chamber_equilibrium};
use crate::model::hydraulics::{max_supply_pressure, relief_flow, valve_areas};

/// Fraction of RK4's stability limit a step may use.
pub const MARGIN: f64 = 0.8;

/// The default and largest step [s].
pub const DT_MAX: f64 = 1.0e-4;

/// The stiffest mode of an instance and the step it allows.
#[derive(Clone, Debug, PartialEq)]
pub struct StepLimit {
    /// Largest stable step times [`MARGIN`] [s].
    pub dt_max: f64,
    /// |λ| of the binding mode [1/s].
    pub rate: f64,
    /// What that mode is.
    pub mode: &'static str,
}

/// |R(z)| for classical RK4 at z = re + j·im.
fn rk4_amplification(re: f64, im: f64) -> f64 {
    // R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 by Horner in complex arithmetic.
    let coef = [1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0];
    let (mut pr, mut pi) = (0.0, 0.0);
    for a in coef {
        let (nr, ni) = (pr * re - pi * im + a, pr * im + pi * re);
        pr = nr;
        pi = ni;
    }
    (pr * pr + pi * pi).sqrt()
}

/// Largest h with |R(hλ)| ≤ 1 along the ray of λ = re + j·im (re ≤ 0).
pub fn rk4_step_limit(re: f64, im: f64) -> f64 {
    let mag = (re * re + im * im).sqrt();
    if mag == 0.0 {
        return f64::INFINITY;
    }
    // Walk out along the ray to the first unstable point, then bisect the boundary.
    let mut lo = 0.0;
    let mut hi = 0.0;
    let step = 0.01 / mag;
    for i in 1..=400 {
        let h = i as f64 * step;
        if rk4_amplification(h * re, h * im) > 1.0 + 1e-12 {
            hi = h;
            break;
        }
        lo = h;
    }
    if hi == 0.0 {
        return lo;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if rk4_amplification(mid * re, mid * im) > 1.0 + 1e-12 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

/// Eigenvalues of m s² + d s + k = 0 as (re, im) of the upper root, and the lower real root.
fn second_order_modes(m: f64, d: f64, k: f64) -> [(f64, f64); 2] {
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
        c.q_p - crate::model::hydraulics::orifice_flow(c, a1, p_s - p_a) - relief_flow(c, p_s)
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
    // j12·j21 ≥ 0, so both eigenvalues are real.
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    [0.5 * tr - disc, 0.5 * tr + disc]
}

/// Modes of the road filter and of the hydraulic drive (spool, pressures at the operating
/// points), as (name, re λ, im λ).
fn road_and_hydraulic_modes(
    c: &Coeffs,
    road: bool,
    hydraulics: bool,
) -> Vec<(&'static str, f64, f64)> {
    let mut modes = Vec::new();
    if road && c.road == Road::Random as u32 {
        for (re, im) in second_order_modes(1.0, 2f64.sqrt() * c.rand_wc, c.rand_wc * c.rand_wc) {
            modes.push(("road filter", re, im));
        }
    } else if road && c.road == Road::Iso8608 as u32 {
        modes.push(("road filter", -c.iso_a, 0.0));
    }
    if hydraulics {
        for (re, im) in second_order_modes(1.0, 2.0 * c.xi_v * c.w_n, c.w_n * c.w_n) {
            modes.push(("spool", re, im));
        }
        for (name, z) in [
            ("actuator pressure at zero demand", -c.u),
            ("actuator pressure at valve null", 0.0),
            ("actuator pressure at full opening", c.u),
        ] {
            for lam in pressure_modes(c, z) {
                modes.push((name, lam, 0.0));
            }
        }
    }
    modes
}

/// The binding mode of a list and the step it allows.
fn tightest(modes: Vec<(&'static str, f64, f64)>) -> StepLimit {
    let mut best = StepLimit {
        dt_max: f64::INFINITY,
        rate: 0.0,
        mode: "none",
    };
    for (name, re, im) in modes {
        let h = MARGIN * rk4_step_limit(re, im);
        if h < best.dt_max {
            best = StepLimit {
                dt_max: h,
                rate: (re * re + im * im).sqrt(),
                mode: name,
            };
        }
    }
    best
}

/// The step limit of one quarter-car or hydraulic-drive instance.
pub fn step_limit(c: &Coeffs) -> StepLimit {
    let mut modes: Vec<(&'static str, f64, f64)> = Vec::new();
    let car = c.model == ModelKind::QuarterCar as u32;
    let hydraulics = !car || c.control == Control::Balance as u32;
    if car {
        for (re, im) in second_order_modes(c.m1, c.c, c.k_s) {
            modes.push(("body bounce", re, im));
        }
        for (re, im) in second_order_modes(c.m2, c.c, c.k_s + c.k_t) {
            modes.push(("wheel hop", re, im));
        }
        if c.control == Control::Balance as u32 {
            // Largest friction slope μA_pP_s/v_ε acting on the relative mass M₁M₂/(M₁+M₂).
            let m_rel = c.m1 * c.m2 / (c.m1 + c.m2);
            let slope = c.mu * c.a_p * max_supply_pressure(c) / c.v_eps;
            modes.push(("friction slope", -slope / m_rel, 0.0));
        }
    }
    modes.extend(road_and_hydraulic_modes(c, car, hydraulics));
    tightest(modes)
}

/// The step limit of a full-car instance: the eigenvalues of the linear vehicle's state matrix
/// [[0, I], [−M⁻¹PᵀKP, −M⁻¹PᵀCP]] (nalgebra), the friction slope of each friction corner acting
/// on that corner's working-space inverse mass (W M⁻¹ Wᵀ)ᵢᵢ, the road filter and the hydraulics.
pub fn full_car_step_limit(c: &Coeffs, m: &crate::model::full_car::Matrices) -> StepLimit {
    use nalgebra::SMatrix;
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
    let mut modes: Vec<(&'static str, f64, f64)> = a
        .complex_eigenvalues()
        .iter()
        .map(|l| ("vehicle", l.re, l.im))
        .collect();
    let slope = c.mu * c.a_p * max_supply_pressure(c) / c.v_eps;
    for i in 0..4 {
        if c.friction_mask & (1 << i) != 0 {
            let inv_mass: f64 = (0..7)
                .map(|j| (m.p[(i, j)] - m.p[(i + 4, j)]).powi(2) * minv[(j, j)])
                .sum();
            modes.push(("friction slope", -slope * inv_mass, 0.0));
        }
    }
    modes.extend(road_and_hydraulic_modes(c, true, c.friction_mask != 0));
    tightest(modes)
}

/// The `dt = "auto"` choice for a batch whose tightest limit is `dt_limit`: the largest
/// DT_MAX/n (n = 1, 2, …) not above it, so steps stay round numbers.
pub fn auto_dt(dt_limit: f64) -> f64 {
    if dt_limit >= DT_MAX {
        return DT_MAX;
    }
    let n = (DT_MAX / dt_limit).ceil();
    let mut dt = DT_MAX / n;
    if dt > dt_limit {
        dt = DT_MAX / (n + 1.0);
    }
    dt
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_real_axis_limit_is_2_785() {
        let h = rk4_step_limit(-1.0, 0.0);
        assert!((h - 2.785293563).abs() < 1e-6, "{h}");
        let h = rk4_step_limit(0.0, -1.0);
        assert!((h - 2.0 * 2f64.sqrt()).abs() < 1e-6, "{h}");
    }

    #[test]
    fn auto_dt_is_a_round_fraction_not_above_the_limit() {
        assert_eq!(auto_dt(1.0), DT_MAX);
        let dt = auto_dt(6.1e-5);
        assert!(dt <= 6.1e-5 && (dt - 5e-5).abs() < 1e-18, "{dt}");
        let dt = auto_dt(3.0e-5);
        assert!(dt <= 3.0e-5 && dt > 2.4e-5, "{dt}");
    }
}
