// The electrohydraulic drive (docs/model.md §2.3–§2.4). Twin of src/model/hydraulics.rs: same
// function names, same order of operations.

// Opening areas (A₁, A₃) at spool position z (eqs. 11, 13). The sides are selected, never
// blended by a mask (k_ls = 1 at z_e = −u would give inf · 0).
fn valve_areas(c: Coeffs, z: f32) -> vec2<f32> {
    let u = c.u;
    let z_e = clamp(z, -u, u);
    // open = πD(u + |z_e|), leak = πD u²/(u + k_ls|z_e|) on either side: one division.
    let a = abs(z_e);
    let open = c.pi_d * (u + a);
    let leak = c.pi_d * u * u / (u + c.k_ls * a);
    return select(vec2<f32>(leak, open), vec2<f32>(open, leak), z_e >= 0.0);
}

// The turbulent orifice law blended to laminar below p_tr, q = C_q A √(2/ρ) Δp / (Δp² + p_tr²)^¼,
// for both orifices at once (orifice_flows of hydraulics.rs): one division for the two, since
// 1/√s₁ = √s₁·s₃/(s₁s₃) with s = (Δp² + p_tr²)^½ (s ≤ 10⁹ Pa, so s₁s₃ fits f32).
fn orifice_flows(c: Coeffs, a1: f32, dp1: f32, a3: f32, dp3: f32) -> vec2<f32> {
    let s1 = sqrt(dp1 * dp1 + c.p_tr * c.p_tr);
    let s3 = sqrt(dp3 * dp3 + c.p_tr * c.p_tr);
    let inv = 1.0 / (s1 * s3);
    return vec2<f32>(c.orifice_k * a1 * dp1 * (sqrt(s1) * s3 * inv), c.orifice_k * a3 * dp3 * (sqrt(s3) * s1 * inv));
}

// Relief valve flow (eq. 9); the physical supply only relieves.
fn relief_flow(c: Coeffs, p_s: f32) -> f32 {
    let q = (p_s - c.p_c) * c.inv_k_rv;
    return select(q, max(q, 0.0), c.supply == SUPPLY_PHYSICAL);
}

// (Ṗ_A, Ṗ_s, Q₁) from eqs. 8, 10, 12.
fn hydraulic_rates(c: Coeffs, z: f32, p_a: f32, p_s: f32) -> vec3<f32> {
    let a = valve_areas(c, z);
    let q = orifice_flows(c, a.x, p_s - p_a, a.y, p_a - c.p_t);
    let q1 = q.x;
    let q3 = q.y;
    let dp_a = c.bv_a * (q1 - q3);
    let dp_s = c.bv_s * (c.q_p - q1 - relief_flow(c, p_s));
    return vec3<f32>(dp_a, dp_s, q1);
}

// Spool dynamics (eq. 15).
fn spool_accel(c: Coeffs, z_cmd: f32, z: f32, zd: f32) -> f32 {
    return c.w_n * c.w_n * (z_cmd - z) - 2.0 * c.xi_v * c.w_n * zd;
}

// Area ratio r(z) = A₁/A₃ of the turbulent static characteristic (§2.4).
fn area_ratio(c: Coeffs, z: f32) -> f32 {
    let u = c.u;
    let pos = (u + z) * (u + c.k_ls * z) / (u * u);
    let neg = u * u / ((u - z) * (u - c.k_ls * z));
    return select(neg, pos, z >= 0.0);
}

// Static characteristic P_ss(z) at supply pressure p_s.
fn static_pressure(c: Coeffs, z_in: f32, p_s: f32) -> f32 {
    let z = clamp(z_in, -c.u, c.u);
    let r = area_ratio(c, z);
    return c.p_t + (p_s - c.p_t) * r * r / (1.0 + r * r);
}

// Positive root of k_ls z² + u(1 + k_ls) z + u²(1 − r) = 0, rationalised (no cancellation).
fn ratio_to_opening(k_ls: f32, u: f32, r: f32) -> f32 {
    let a = 1.0 + k_ls;
    return 2.0 * u * (r - 1.0) / (a + sqrt(a * a + 4.0 * k_ls * (r - 1.0)));
}

// Inverse static characteristic Z(P; P_s), saturating at ∓u; a supply at or below the tank
// holds no pressure, so the command is −u rather than 0/0.
fn valve_command(c: Coeffs, p_demand: f32, p_s: f32) -> f32 {
    if !(p_s > c.p_t) {
        return -c.u;
    }
    // P_ss(∓u): fixed fractions of the supply's span, precomputed in Coeffs.
    let p_lo = c.p_t + (p_s - c.p_t) * c.sat_lo;
    let p_hi = c.p_t + (p_s - c.p_t) * c.sat_hi;
    let p = min(max(p_demand, p_lo), p_hi);
    // r = √((P − P_t)/(P_s − P)), or 1/r toward the tank: one division, the larger side over
    // the other, and one root.
    let above = p - c.p_t;
    let below = p_s - p;
    let toward_supply = above >= below;
    let ratio = sqrt(select(below, above, toward_supply) / select(above, below, toward_supply));
    let root = ratio_to_opening(c.k_ls, c.u, ratio);
    let z = select(-root, root, toward_supply);
    return min(max(z, -c.u), c.u);
}
