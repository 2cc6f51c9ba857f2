//! The friction damper: normal force from the actuator pressure, friction force with its sign
//! made physical, and the balance control law (docs/model.md §2.1–§2.2, eqs. 2, 3, 16, 18).

use super::coeffs::{Coeffs, Control};

/// Normal force on the pads, F_n = A_p max(P_A, 0) (eq. 16 with the Heaviside of eq. 2).
pub fn normal_force(c: &Coeffs, p_a: f64) -> f64 {
    c.a_p * p_a.max(0.0)
}

/// sgn_ε(v) = tanh(v/v_ε) (docs/model.md §3).
pub fn sgn_eps(c: &Coeffs, v: f64) -> f64 {
    (v * c.inv_v_eps).tanh()
}

/// Friction force on the sprung mass, F_f = −μ F_n(t − T) sgn_ε(ẋ) (eq. 3 with the physical
/// sign: it always opposes the relative velocity).
pub fn friction_force(c: &Coeffs, f_n_delayed: f64, xd: f64) -> f64 {
    -c.mu * f_n_delayed * sgn_eps(c, xd)
}

/// Balance logic (eq. 18): demand b k_s |x| on the return stroke (x ẋ ≤ 0), nothing otherwise.
/// With μb = 1 the friction force then cancels the spring force on the sprung mass.
pub fn balance_demand(c: &Coeffs, x: f64, xd: f64) -> f64 {
    if c.control == Control::Balance as u32 {
        balance_demand_with(c, c.k_s, x, xd)
    } else {
        0.0
    }
}

/// The balance law for a suspension spring of rate `k_s` (a corner of the full car).
pub fn balance_demand_with(c: &Coeffs, k_s: f64, x: f64, xd: f64) -> f64 {
    if x * xd <= 0.0 {
        c.b * k_s * x.abs()
    } else {
        0.0
    }
}

/// Reads the frictional-memory history at stage offset `stage` (0, ½ or 1 step) of step `k`:
/// F_n(t_k + stage·dt − T) by linear interpolation between step-boundary samples, F_n(0) before
/// t = 0 and the newest sample (step k) for queries later than it (docs/model.md §2.5). The integer and
/// fractional parts are kept apart so that f32 on the GPU keeps the fraction exact at large k.
pub fn delayed_normal_force(history: &[f64], k: u64, stage: f64, delay_steps: f64) -> f64 {
    let offset = stage - delay_steps;
    let whole = offset.floor();
    let mut frac = offset - whole;
    let mut j = k as i64 + whole as i64;
    if j < 0 {
        j = 0;
        frac = 0.0;
    }
    if j >= k as i64 {
        j = k as i64;
        frac = 0.0;
    }
    let next = (j + 1).min(k as i64);
    let h0 = history[ring_slot(j as u64, history.len())];
    let h1 = history[ring_slot(next as u64, history.len())];
    h0 + (h1 - h0) * frac
}

/// The ring slot that holds the sample of step k (k ≥ 0): slot = k mod ring length. The one
/// ring rule of the CPU driver; `ring_slot` in `shaders/driver.wgsl` is its twin.
pub fn ring_slot(k: u64, ring_len: usize) -> usize {
    (k % ring_len as u64) as usize
}

/// Ring length that holds every sample a delay of `max_delay_steps` can reach (docs/model.md §2.5).
pub fn history_len(max_delay_steps: f64) -> usize {
    max_delay_steps.ceil() as usize + 2
}
