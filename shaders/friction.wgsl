// The friction damper (MODEL.md §2.1–§2.2, §2.5). Twin of src/model/friction.rs.

// F_n = A_p max(P_A, 0) (eq. 16 with the Heaviside of eq. 2).
fn normal_force(c: Coeffs, p_a: f32) -> f32 {
    return c.a_p * max(p_a, 0.0);
}

// sgn_ε(v) = tanh(v/v_ε).
fn sgn_eps(c: Coeffs, v: f32) -> f32 {
    return tanh(v / c.v_eps);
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

// F_n(t_k + stage·dt − T) from instance i's ring (slot s at ring[s * n_instances + i]): linear
// interpolation between step samples, F_n(0) before t = 0, the newest sample (step k) for later
// queries. Integer and fractional parts are kept apart so the fraction stays exact at large k.
fn delayed_normal_force(i: u32, k: u32, stage: f32, delay_steps: f32) -> f32 {
    return delayed_normal_force_ring(i, k, stage, delay_steps, 1u, 0u);
}

// The same from interleaved rings: slot s of ring `which` at ring[(s · rings + which) · n + i]
// (the full car keeps one ring per corner).
fn delayed_normal_force_ring(i: u32, k: u32, stage: f32, delay_steps: f32, rings: u32, which: u32) -> f32 {
    let offset = stage - delay_steps;
    let whole = floor(offset);
    let j_raw = i32(k) + i32(whole);
    let before_start = j_raw < 0;
    let after_newest = j_raw >= i32(k);
    let j = select(select(j_raw, i32(k), after_newest), 0, before_start);
    let frac = select(offset - whole, 0.0, before_start || after_newest);
    let next = min(j + 1, i32(k));
    let len = dispatch.ring_len;
    let n = dispatch.n_instances;
    let h0 = ring[((u32(j) % len) * rings + which) * n + i];
    let h1 = ring[((u32(next) % len) * rings + which) * n + i];
    return h0 + (h1 - h0) * frac;
}
