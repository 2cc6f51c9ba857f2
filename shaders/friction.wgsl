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

// Balance logic (eq. 18): b k_s |x| on the return stroke (x ẋ ≤ 0).
fn balance_demand(c: Coeffs, x: f32, xd: f32) -> f32 {
    return select(0.0, balance_demand_with(c, c.k_s, x, xd), c.control == CONTROL_BALANCE);
}

// The balance law for a suspension spring of rate k_s (a corner of the full car).
fn balance_demand_with(c: Coeffs, k_s: f32, x: f32, xd: f32) -> f32 {
    return select(0.0, c.b * k_s * abs(x), x * xd <= 0.0);
}
