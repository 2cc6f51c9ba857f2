//! The electrohydraulic drive (docs/model.md §2.3–§2.4): underlapped 3-way valve, orifice law,
//! actuator chamber, supply hose with relief valve, and the valve's static characteristic with
//! its inverse, which turns a pressure demand into a spool command.

use super::coeffs::{Coeffs, Supply};

/// Opening areas A₁ (supply → actuator) and A₃ (actuator → tank) at spool position `z`
/// (eqs. 11 and 13 written as areas). The two sides are selected, never blended by a mask: with
/// k_ls = 1 at z_e = −u the unused side divides by zero (docs/model.md §3).
pub fn valve_areas(c: &Coeffs, z: f64) -> (f64, f64) {
    let u = c.u;
    let z_e = z.clamp(-u, u);
    // One side opens by |z_e| past the underlap, the other leaks through what is left of it:
    // open = πD(u + |z_e|) and leak = πD u²/(u + k_ls|z_e|) on either side (one division, and
    // u − k_ls·z_e for z_e < 0 is exactly u + k_ls|z_e|).
    let a = z_e.abs();
    let open = c.pi_d * (u + a);
    let leak = c.pi_d * u * u / (u + c.k_ls * a);
    if z_e >= 0.0 {
        (open, leak)
    } else {
        (leak, open)
    }
}

/// Turbulent orifice law blended smoothly to laminar below p_tr (docs/model.md §2.3):
/// q = C_q A √(2/ρ) Δp / (Δp² + p_tr²)^¼, continuous, odd and branch-free. (The WGSL twin
/// multiplies by inverseSqrt of the square root instead of dividing by two roots, within
/// 2 ulp in f32; the parity test holds the two together.)
pub fn orifice_flow(c: &Coeffs, area: f64, dp: f64) -> f64 {
    c.orifice_k * area * dp / (dp * dp + c.p_tr * c.p_tr).sqrt().sqrt()
}

/// The two orifices of the valve at once (eq. 12: Q₁ through A₁, Q₃ through A₃), with one
/// division for both: with s = (Δp² + p_tr²)^½ of each, 1/√s₁ = √s₁·s₃/(s₁s₃) and likewise
/// for s₃ (s ≤ 10⁹ Pa in any run, so s₁s₃ stays far inside f32's range on the GPU).
pub fn orifice_flows(c: &Coeffs, a1: f64, dp1: f64, a3: f64, dp3: f64) -> (f64, f64) {
    let s1 = (dp1 * dp1 + c.p_tr * c.p_tr).sqrt();
    let s3 = (dp3 * dp3 + c.p_tr * c.p_tr).sqrt();
    let inv = 1.0 / (s1 * s3);
    (
        c.orifice_k * a1 * dp1 * (s1.sqrt() * s3 * inv),
        c.orifice_k * a3 * dp3 * (s3.sqrt() * s1 * inv),
    )
}

/// Relief valve flow (eq. 9). The paper's supply keeps it always open, so it can be negative
/// (a pressure source with droop k_rv); the physical supply only lets it relieve.
pub fn relief_flow(c: &Coeffs, p_s: f64) -> f64 {
    let q = (p_s - c.p_c) * c.inv_k_rv;
    if c.supply == Supply::Physical as u32 {
        q.max(0.0)
    } else {
        q
    }
}

/// Flows through the valve and pressure rates of the actuator chamber and the supply hose
/// (eqs. 8, 10, 12): returns (Ṗ_A, Ṗ_s, Q₁).
pub fn hydraulic_rates(c: &Coeffs, z: f64, p_a: f64, p_s: f64) -> (f64, f64, f64) {
    let (a1, a3) = valve_areas(c, z);
    let (q1, q3) = orifice_flows(c, a1, p_s - p_a, a3, p_a - c.p_t);
    let dp_a = c.bv_a * (q1 - q3);
    let dp_s = c.bv_s * (c.q_p - q1 - relief_flow(c, p_s));
    (dp_a, dp_s, q1)
}

/// Spool dynamics (eq. 15); the current i = z_cmd/k_z, so k_z cancels: z̈ = ω_n²(z_cmd − z) − 2ξ_vω_n ż.
pub fn spool_accel(c: &Coeffs, z_cmd: f64, z: f64, zd: f64) -> f64 {
    c.w_n * c.w_n * (z_cmd - z) - 2.0 * c.xi_v * c.w_n * zd
}

/// Area ratio r(z) = A₁/A₃ of the pure turbulent static characteristic (docs/model.md §2.4).
pub fn area_ratio(c: &Coeffs, z: f64) -> f64 {
    let u = c.u;
    if z >= 0.0 {
        (u + z) * (u + c.k_ls * z) / (u * u)
    } else {
        u * u / ((u - z) * (u - c.k_ls * z))
    }
}

/// Static characteristic P_ss(z) at supply pressure `p_s`: the blocked-port pressure where
/// Q₁ = Q₃ with the pure turbulent law (docs/model.md §2.4).
pub fn static_pressure(c: &Coeffs, z: f64, p_s: f64) -> f64 {
    let z = z.clamp(-c.u, c.u);
    let r = area_ratio(c, z);
    c.p_t + (p_s - c.p_t) * r * r / (1.0 + r * r)
}

/// Positive root of k_ls z² + u(1 + k_ls) z + u²(1 − r) = 0 for r ≥ 1, in the rationalised form
/// 2u(r − 1) / ((1 + k_ls) + √((1 + k_ls)² + 4k_ls(r − 1))), which has no cancellation near
/// r = 1 and no division by k_ls.
fn ratio_to_opening(k_ls: f64, u: f64, r: f64) -> f64 {
    let a = 1.0 + k_ls;
    2.0 * u * (r - 1.0) / (a + (a * a + 4.0 * k_ls * (r - 1.0)).sqrt())
}

/// Inverse static characteristic Z(P; P_s) (docs/model.md §2.2, §2.4): the spool command that holds a
/// blocked actuator at `p_demand`, saturating at ∓u outside (P_ss(−u), P_ss(u)).
///
/// Never panics and never returns NaN for a finite state: the bounds are applied with max/min
/// (an `f64::clamp` panics when a diverging P_s makes them cross or NaN), and a supply at or
/// below the tank (a dead pump, P_s ≤ P_t) can hold no pressure, so any demand saturates at −u
/// instead of forming 0/0.
#[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN P_s must take the early return
pub fn valve_command(c: &Coeffs, p_demand: f64, p_s: f64) -> f64 {
    if !(p_s > c.p_t) {
        return -c.u;
    }
    // P_ss(∓u) (static_pressure at the ends: fixed fractions, precomputed in Coeffs).
    let p_lo = c.p_t + (p_s - c.p_t) * c.sat_lo;
    let p_hi = c.p_t + (p_s - c.p_t) * c.sat_hi;
    let p = p_demand.max(p_lo).min(p_hi);
    // r = √((P − P_t)/(P_s − P)). Opening toward supply for r ≥ 1, toward tank (the same
    // root of 1/r, negated) below: r or 1/r from one division, the larger side over the other.
    let (above, below) = (p - c.p_t, p_s - p);
    let z = if above >= below {
        ratio_to_opening(c.k_ls, c.u, (above / below).sqrt())
    } else {
        -ratio_to_opening(c.k_ls, c.u, (below / above).sqrt())
    };
    z.max(-c.u).min(c.u)
}

/// Highest supply pressure a run can reach: the pump's whole flow through the relief valve.
pub fn max_supply_pressure(c: &Coeffs) -> f64 {
    c.p_c + c.k_rv * c.q_p
}
