// The friction damper (docs/model.md §2.1–§2.2). Twin of src/model/friction.rs; the frictional
// memory (§2.5) is read by the driver (driver.wgsl), which owns the rings.

// F_n = A_p max(P_A, 0) (eq. 16 with the Heaviside of eq. 2).
fn normal_force(c: Coeffs, p_a: f32) -> f32 {
    return c.a_p * max(p_a, 0.0);
}

// sgn_ε(v) = tanh(v/v_ε), the argument clamped to ±SGN_EPS_SATURATION (20, generated from
// friction.rs), where tanh is already ±1 exactly in f32: WGSL does not bound tanh for large
// arguments, and a tanh formed from exp may give NaN past |x| ≈ 88.7.
fn sgn_eps(c: Coeffs, v: f32) -> f32 {
    return tanh(clamp(v * c.inv_v_eps, -SGN_EPS_SATURATION, SGN_EPS_SATURATION));
}

// F_f = −μ F_n(t − T) sgn_ε(ẋ) (eq. 3, sign made physical).
fn friction_force(c: Coeffs, f_n_delayed: f32, xd: f32) -> f32 {
    return -c.mu * f_n_delayed * sgn_eps(c, xd);
}

// karnopp_force of friction.rs: inside the stick band |ẋ| < v_ε the holding force less
// μF_n ẋ/v_ε, capped at μF_n(t − T); outside it the sliding force.
fn karnopp_force(c: Coeffs, f_n_delayed: f32, xd: f32, hold: f32) -> f32 {
    let cap = c.mu * f_n_delayed;
    return select(-cap * sign(xd), clamp(hold - cap * xd * c.inv_v_eps, -cap, cap), abs(xd) < c.v_eps);
}

// control_velocity of friction.rs: a velocity inside Karnopp's stick band reads as zero.
fn control_velocity(c: Coeffs, xd: f32) -> f32 {
    return select(xd, 0.0, c.friction_law == FRICTION_KARNOPP && abs(xd) < c.v_eps);
}

// control_demand of friction.rs: the normal-force demand of the control law (docs/model.md
// §2.2) for a spring of rate k_s, working space x, its rate xd, body and wheel velocities.
fn control_demand(c: Coeffs, k_s: f32, x: f32, xd: f32, v_body: f32, v_wheel: f32) -> f32 {
    return control_demand_by(c.control, c, k_s, x, xd, v_body, v_wheel);
}

// control_demand_by of friction.rs: the same under a corner's own law.
fn control_demand_by(law: u32, c: Coeffs, k_s: f32, x: f32, xd: f32, v_body: f32, v_wheel: f32) -> f32 {
    if law == CONTROL_BALANCE {
        return balance_demand(c, k_s, x, xd);
    } else if law == CONTROL_SKYHOOK {
        return skyhook_demand(c, v_body, xd);
    } else if law == CONTROL_GROUNDHOOK {
        return groundhook_demand(c, v_wheel, xd);
    } else if law == CONTROL_HYBRID {
        return c.hybrid_alpha * skyhook_demand(c, v_body, xd)
            + (1.0 - c.hybrid_alpha) * groundhook_demand(c, v_wheel, xd);
    } else if law == CONTROL_CONSTANT {
        return c.f_const;
    }
    return 0.0;
}

// Balance logic (eq. 18): b k_s |x| on the return stroke (x ẋ ≤ 0).
fn balance_demand(c: Coeffs, k_s: f32, x: f32, xd: f32) -> f32 {
    return select(0.0, c.b * k_s * abs(x), x * xd <= 0.0);
}

// Karnopp's on–off skyhook: b c_sky |ẋ_body| (at least F_min) while ẋ_body ẋ > 0, else F_min.
fn skyhook_demand(c: Coeffs, v_body: f32, xd: f32) -> f32 {
    return select(c.f_min, max(c.b * c.c_sky * abs(v_body), c.f_min), v_body * xd > 0.0);
}

// The groundhook: b c_gnd |ẋ_wheel| (at least F_min) while −ẋ_wheel ẋ > 0, else F_min.
fn groundhook_demand(c: Coeffs, v_wheel: f32, xd: f32) -> f32 {
    return select(c.f_min, max(c.b * c.c_gnd * abs(v_wheel), c.f_min), -v_wheel * xd > 0.0);
}
