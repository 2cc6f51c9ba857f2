//! The friction damper: normal force from the actuator pressure, friction force with its sign
//! made physical, and the balance control law (docs/model.md §2.1–§2.2, eqs. 2, 3, 16, 18).

use super::coeffs::{Coeffs, Control};

/// Normal force on the pads, F_n = A_p max(P_A, 0) (eq. 16 with the Heaviside of eq. 2).
pub fn normal_force(c: &Coeffs, p_a: f64) -> f64 {
    c.a_p * p_a.max(0.0)
}

/// Where sgn_ε's argument v/v_ε is clamped: |v/v_ε| ≤ 20. tanh is already ±1 exactly there in
/// f32 (from ≈ 9.01, where 1 − tanh x ≈ 2e^(−2x) falls below half an ulp of 1, 2⁻²⁵) and in f64
/// (from ≈ 19.06, 2⁻⁵⁴), so the clamp changes no result on either backend. WGSL does not bound
/// tanh for large arguments: a driver that forms it from exp overflows past |x| ≈ 44 (e^(2x)) or
/// 88.7 (e^x) and may return NaN, and ordinary bump velocities reach |v/v_ε| of several hundred.
pub const SGN_EPS_SATURATION: f64 = 20.0;

/// sgn_ε(v) = tanh(v/v_ε) (docs/model.md §3), the argument clamped to ±[`SGN_EPS_SATURATION`].
pub fn sgn_eps(c: &Coeffs, v: f64) -> f64 {
    (v * c.inv_v_eps)
        .clamp(-SGN_EPS_SATURATION, SGN_EPS_SATURATION)
        .tanh()
}

/// The bound of sgn_ε's argument as a WGSL constant, prepended to every module (friction.wgsl).
pub fn wgsl_constants() -> String {
    format!(
        "const SGN_EPS_SATURATION: f32 = {:?};\n",
        SGN_EPS_SATURATION as f32
    )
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coeffs::{build, Modes, Road};
    use crate::params::ParamValues;

    fn unit_scale() -> Coeffs {
        let modes = Modes::quarter_car(Control::Balance, Road::Sine);
        let mut c = build(modes, &ParamValues::default(), 1e-4, (0, 10));
        c.inv_v_eps = 1.0;
        c
    }

    #[test]
    fn tanh_is_already_one_at_the_clamp_in_f32_and_f64() {
        assert_eq!(SGN_EPS_SATURATION.tanh().to_bits(), 1f64.to_bits());
        assert_eq!((-SGN_EPS_SATURATION).tanh().to_bits(), (-1f64).to_bits());
        let bound = SGN_EPS_SATURATION as f32;
        assert_eq!(
            bound as f64, SGN_EPS_SATURATION,
            "the f32 bound is the same number"
        );
        assert_eq!(bound.tanh().to_bits(), 1f32.to_bits());
        assert_eq!((-bound).tanh().to_bits(), (-1f32).to_bits());
    }

    #[test]
    fn the_clamped_sgn_eps_is_bit_identical_to_tanh() {
        // x = v/v_ε (v_ε = 1) from 1e-300 to 1e300 on 20 points a decade, both signs, the bound
        // and its neighbours, and the extremes: the clamp must change no bit anywhere.
        let c = unit_scale();
        let mut xs = vec![
            0.0,
            -0.0,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for i in -6000..=6000 {
            xs.push(10f64.powf(i as f64 / 20.0));
        }
        for d in -2000..=2000 {
            xs.push(SGN_EPS_SATURATION + d as f64 * 1e-3);
        }
        xs.push(f64::from_bits(SGN_EPS_SATURATION.to_bits() - 1));
        xs.push(f64::from_bits(SGN_EPS_SATURATION.to_bits() + 1));
        for x in xs {
            for x in [x, -x] {
                assert_eq!(sgn_eps(&c, x).to_bits(), x.tanh().to_bits(), "x = {x:e}");
                let x32 = x as f32;
                let clamped = x32.clamp(-SGN_EPS_SATURATION as f32, SGN_EPS_SATURATION as f32);
                assert_eq!(
                    clamped.tanh().to_bits(),
                    x32.tanh().to_bits(),
                    "f32 x = {x32:e}"
                );
            }
        }
        assert!(
            sgn_eps(&c, f64::NAN).is_nan(),
            "NaN stays NaN (the divergence test sees it)"
        );
    }
}
