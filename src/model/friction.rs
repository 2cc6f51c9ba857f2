//! The friction damper: normal force from the actuator pressure, friction force with its sign
//! made physical, and the balance control law (docs/model.md §2.1–§2.2, eqs. 2, 3, 16, 18).

use super::coeffs::{Coeffs, Control, FrictionLaw};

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

/// Karnopp's stick–slip friction force on the sprung mass (docs/model.md §2.1): inside the
/// stick band |ẋ| < v_ε the force `hold` that keeps the relative velocity where it is (the
/// relative acceleration zero) less μF_n ẋ/v_ε, which takes what velocity is left to zero at
/// the rate the smooth law's slope has (so that a stuck damper is still, not creeping at its
/// entry velocity), capped at μF_n(t − T); outside it the sliding force −μF_n(t − T) sgn(ẋ).
/// The cap is written as max/min (WGSL's clamp), which never panics.
pub fn karnopp_force(c: &Coeffs, f_n_delayed: f64, xd: f64, hold: f64) -> f64 {
    let cap = c.mu * f_n_delayed;
    if xd.abs() < c.v_eps {
        (hold - cap * xd * c.inv_v_eps).max(-cap).min(cap)
    } else {
        -cap * xd.signum()
    }
}

/// The relative velocity the control laws read: under Karnopp's law a velocity inside the
/// stick band is a stuck damper's, zero (the balance logic's x ẋ ≤ 0 then holds, as it does
/// for a damper that does not move); the velocity itself otherwise.
pub fn control_velocity(c: &Coeffs, xd: f64) -> f64 {
    if c.friction_law == FrictionLaw::Karnopp as u32 && xd.abs() < c.v_eps {
        0.0
    } else {
        xd
    }
}

/// The friction damper's normal-force demand F_n,demand under its control law
/// (docs/model.md §2.2), for a suspension of spring rate `k_s` with working space `x`, its rate
/// `xd` = ẋ_body − ẋ_wheel, the body's velocity `v_body` above the damper and the wheel's
/// `v_wheel`. Every law but `constant` scales by b = 1/μ_assumed, so that at μb = 1 the friction
/// force is what the law asks for; b = 0 switches the control off (the minimum force remains).
pub fn control_demand(c: &Coeffs, k_s: f64, x: f64, xd: f64, v_body: f64, v_wheel: f64) -> f64 {
    control_demand_by(c.control, c, k_s, x, xd, v_body, v_wheel)
}

/// The same under the law `law` (a `Control as u32`): a seven-DOF corner's own
/// ([`crate::model::Modes::corner_law`]).
pub fn control_demand_by(
    law: u32,
    c: &Coeffs,
    k_s: f64,
    x: f64,
    xd: f64,
    v_body: f64,
    v_wheel: f64,
) -> f64 {
    if law == Control::Balance as u32 {
        balance_demand(c, k_s, x, xd)
    } else if law == Control::Skyhook as u32 {
        skyhook_demand(c, v_body, xd)
    } else if law == Control::Groundhook as u32 {
        groundhook_demand(c, v_wheel, xd)
    } else if law == Control::Hybrid as u32 {
        c.hybrid_alpha * skyhook_demand(c, v_body, xd)
            + (1.0 - c.hybrid_alpha) * groundhook_demand(c, v_wheel, xd)
    } else if law == Control::Constant as u32 {
        c.f_const
    } else {
        0.0
    }
}

/// Balance logic (eq. 18): b k_s |x| on the return stroke (x ẋ ≤ 0), nothing otherwise. With
/// μb = 1 the friction force then cancels the spring force on the sprung mass.
pub fn balance_demand(c: &Coeffs, k_s: f64, x: f64, xd: f64) -> f64 {
    if x * xd <= 0.0 {
        c.b * k_s * x.abs()
    } else {
        0.0
    }
}

/// Karnopp's on–off skyhook: a damper to the sky pushes the body by −c_sky ẋ_body, which the
/// suspension's friction (always −sgn(ẋ)) can give only while ẋ_body ẋ > 0: b c_sky |ẋ_body| then,
/// at least F_min; F_min otherwise.
pub fn skyhook_demand(c: &Coeffs, v_body: f64, xd: f64) -> f64 {
    if v_body * xd > 0.0 {
        (c.b * c.c_sky * v_body.abs()).max(c.f_min)
    } else {
        c.f_min
    }
}

/// The groundhook: a damper to the ground pushes the wheel by −c_gnd ẋ_wheel; the friction on
/// the wheel is +sgn(ẋ), so while −ẋ_wheel ẋ > 0: b c_gnd |ẋ_wheel|, at least F_min; F_min
/// otherwise.
pub fn groundhook_demand(c: &Coeffs, v_wheel: f64, xd: f64) -> f64 {
    if -v_wheel * xd > 0.0 {
        (c.b * c.c_gnd * v_wheel.abs()).max(c.f_min)
    } else {
        c.f_min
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

    /// Each law's demand by hand at the defaults (b = 2, k_s = 12 kN/m, c_sky = c_gnd =
    /// 1 500 N·s/m, α = 0.5, F_c = 300 N) and F_min = 50 N: on and off on each side of its
    /// switching condition, the floor where the on-state demand is below it.
    #[test]
    fn each_law_demands_what_it_says() {
        let mut p = ParamValues::default();
        p[crate::params::Param::MinimumNormalForce] = 50.0;
        let law =
            |control: Control| build(Modes::quarter_car(control, Road::Sine), &p, 1e-4, (0, 10));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
        let demand = |control, x, xd, vb, vw| {
            let c = law(control);
            control_demand(&c, c.k_s, x, xd, vb, vw)
        };
        // Balance (eq. 18): b k_s |x| on the return stroke only.
        assert!(close(
            demand(Control::Balance, 0.01, -0.2, 0.0, 0.0),
            2.0 * 12000.0 * 0.01
        ));
        assert_eq!(demand(Control::Balance, 0.01, 0.2, 0.0, 0.0), 0.0);
        // Skyhook: on while ẋ_body ẋ > 0.
        assert!(close(
            demand(Control::Skyhook, 0.0, 0.1, 0.3, 0.2),
            2.0 * 1500.0 * 0.3
        ));
        assert!(close(
            demand(Control::Skyhook, 0.0, -0.1, -0.3, -0.2),
            2.0 * 1500.0 * 0.3
        ));
        assert_eq!(demand(Control::Skyhook, 0.0, -0.1, 0.3, 0.4), 50.0);
        assert_eq!(
            demand(Control::Skyhook, 0.0, 0.1, 0.01, -0.09),
            50.0,
            "floor: 30 N < 50 N"
        );
        // Groundhook: on while −ẋ_wheel ẋ > 0 (the wheel moving towards the body).
        assert!(close(
            demand(Control::Groundhook, 0.0, 0.1, -0.1, -0.2),
            2.0 * 1500.0 * 0.2
        ));
        assert_eq!(demand(Control::Groundhook, 0.0, 0.1, 0.3, 0.2), 50.0);
        // Hybrid: the blend of the two.
        let (sky, ground) = (2.0 * 1500.0 * 0.3, 50.0);
        assert!(close(
            demand(Control::Hybrid, 0.0, 0.1, 0.3, 0.2),
            0.5 * sky + 0.5 * ground
        ));
        // Constant: whatever the motion; passive: nothing.
        for (x, xd, vb, vw) in [(0.0, 0.0, 0.0, 0.0), (0.02, -0.3, 0.5, 0.8)] {
            assert_eq!(demand(Control::Constant, x, xd, vb, vw), 300.0);
            assert_eq!(demand(Control::Passive, x, xd, vb, vw), 0.0);
        }
    }
}
