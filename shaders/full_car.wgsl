// The seven-DOF vehicle with friction dampers (MODEL.md §7), batched like the quarter car: one
// invocation per instance, RK4 steps in the kernel, one frictional-memory ring per corner, the
// metric sums reduced in registers per dispatch. Twin of src/model/vehicle.rs (full_car_road,
// full_car_rhs, the flattened matrices) and of reference::integrate_full_car.
//
// The state and every per-corner quantity live in vec4 registers with constant component
// indices (corners fl, fr, rl, rr in x, y, z, w); the matrices are read from the storage buffer.
// Function-scope arrays written with a loop index are avoided on purpose: on lavapipe such loops
// in a kernel this size executed a single iteration. Likewise the ring fill is one flat loop: a
// nested corner × slot loop left slots unwritten on lavapipe once it passed ~8·10⁴ iterations.

@group(0) @binding(0) var<storage, read> coeffs: array<Coeffs>;
@group(0) @binding(1) var<storage, read_write> fstates: array<f32>;
@group(0) @binding(2) var<storage, read_write> fsums: array<f32>;
@group(0) @binding(3) var<storage, read_write> ring: array<f32>;
@group(0) @binding(4) var<uniform> dispatch: DispatchParams;
@group(0) @binding(5) var<storage, read> car: array<f32>;
@group(0) @binding(6) var<storage, read_write> fstatus: array<u32>;

override workgroup_size: u32 = 64u;

const BIG: f32 = 3.0e38;
// State layout (N_FULL_STATES, QD0, HYD0, ROAD0 in vehicle.rs).
const NF: u32 = 38u;
const QD0: u32 = 7u;
const HYD0: u32 = 14u;
const ROAD0: u32 = 30u;
// Flattened matrices (MINV, P, K, C, K0, C0, SPRING, MAT_STRIDE in vehicle.rs).
const M_MINV: u32 = 0u;
const M_P: u32 = 7u;
const M_K: u32 = 63u;
const M_C: u32 = 127u;
const M_K0: u32 = 191u;
const M_C0: u32 = 223u;
const M_SPRING: u32 = 255u;
const MAT_STRIDE: u32 = 259u;
// Sums layout (FULL_SUMS_STRIDE, FS_* in metrics.rs).
const SUMS_STRIDE: u32 = 48u;
const FS_COUNT: u32 = 0u;
const FS_CORNER: u32 = 1u;
const FS_DAMPER: u32 = 21u;
const FS_BOUNCE_SQ: u32 = 41u;
const FS_ROAD_SQ: u32 = 44u;
const FS_ROAD_ACC_SQ: u32 = 45u;

// q = (qa.xyzw, qb.xyz) = (z, θ, φ, z_fl, z_fr, z_ax, φ_ax); v the same for q̇; h0..h3 the
// hydraulics (z, ż, P_A, P_s) of each corner; ra = (r₀, r₁) of fl, fr; rb of rl, rr.
struct FState {
    qa: vec4<f32>,
    qb: vec4<f32>,
    va: vec4<f32>,
    vb: vec4<f32>,
    h0: vec4<f32>,
    h1: vec4<f32>,
    h2: vec4<f32>,
    h3: vec4<f32>,
    ra: vec4<f32>,
    rb: vec4<f32>,
}

struct FullObservables {
    corner_accel: vec4<f32>,
    working_space: vec4<f32>,
    working_rate: vec4<f32>,
    tyre_force: vec4<f32>,
    tyre_deflection: vec4<f32>,
    friction_force: vec4<f32>,
    q1: vec4<f32>,
    demand_active: vec4<f32>,
    qdd_body: vec3<f32>,
    z0_ref: f32,
    z0_acc_ref: f32,
}

struct FullRhsOut {
    dy: FState,
    obs: FullObservables,
}

// One corner's road: (z₀, ż₀, ṙ₀, ṙ₁) and z̈₀.
struct CornerRoad {
    v: vec4<f32>,
    acc: f32,
}

// One corner's friction damper: hydraulic rates, friction force, Q₁, demand active.
struct CornerDamper {
    dh: vec4<f32>,
    f_f: f32,
    q1: f32,
    demand_on: f32,
}

struct Sums7 {
    count: f32,
    acc_sq: vec4<f32>,
    acc_abs: vec4<f32>,
    ws_sq: vec4<f32>,
    ws_abs: vec4<f32>,
    tyre_sq: vec4<f32>,
    pa_rel: vec4<f32>,
    pa_max: vec4<f32>,
    fric_pow: vec4<f32>,
    hyd_pow: vec4<f32>,
    active_samples: vec4<f32>,
    body_sq: vec3<f32>,
    road_sq: f32,
    road_acc_sq: f32,
}

fn mat(i: u32, offset: u32) -> f32 {
    return car[i * MAT_STRIDE + offset];
}

fn row4(i: u32, offset: u32) -> vec4<f32> {
    return vec4<f32>(mat(i, offset), mat(i, offset + 1u), mat(i, offset + 2u), mat(i, offset + 3u));
}

fn row3(i: u32, offset: u32) -> vec4<f32> {
    return vec4<f32>(mat(i, offset), mat(i, offset + 1u), mat(i, offset + 2u), 0.0);
}

// Row r of P (8×7) times q.
fn p_row(i: u32, r: u32, qa: vec4<f32>, qb: vec4<f32>) -> f32 {
    return dot(row4(i, M_P + r * 7u), qa) + dot(row3(i, M_P + r * 7u + 4u), qb);
}

// Column j of P dotted with the eight point forces (Pᵀ f)_j.
fn p_col(i: u32, j: u32, fa: vec4<f32>, fb: vec4<f32>) -> f32 {
    let a = vec4<f32>(mat(i, M_P + j), mat(i, M_P + 7u + j), mat(i, M_P + 14u + j), mat(i, M_P + 21u + j));
    let b = vec4<f32>(mat(i, M_P + 28u + j), mat(i, M_P + 35u + j), mat(i, M_P + 42u + j), mat(i, M_P + 49u + j));
    return dot(a, fa) + dot(b, fb);
}

// Row r of f = K₀z₀ + C₀ż₀ − K z − C ż.
fn force_row(i: u32, r: u32, z0: vec4<f32>, z0d: vec4<f32>, za: vec4<f32>, zb: vec4<f32>, zda: vec4<f32>, zdb: vec4<f32>) -> f32 {
    return dot(row4(i, M_K0 + r * 4u), z0) + dot(row4(i, M_C0 + r * 4u), z0d)
        - (dot(row4(i, M_K + r * 8u), za) + dot(row4(i, M_K + r * 8u + 4u), zb))
        - (dot(row4(i, M_C + r * 8u), zda) + dot(row4(i, M_C + r * 8u + 4u), zdb));
}

fn has_damper(c: Coeffs, corner: u32) -> bool {
    return (c.friction_mask & (1u << corner)) != 0u;
}

// Left track stream 0, right track stream 1; the rear wheels see the front's noise
// rear_delay_steps later (zero before).
fn corner_noise(c: Coeffs, k: u32) -> vec4<f32> {
    let d = c.rear_delay_steps;
    let front = vec2<f32>(white_noise(c.road_seed, 0u, k), white_noise(c.road_seed, 1u, k));
    var rear = vec2<f32>(0.0);
    if k >= d {
        rear = vec2<f32>(white_noise(c.road_seed, 0u, k - d), white_noise(c.road_seed, 1u, k - d));
    }
    return vec4<f32>(front, rear);
}

// full_car_road of vehicle.rs for one corner.
fn corner_road(c: Coeffs, corner: u32, k: u32, stage: f32, noise: f32, r0: f32, r1: f32) -> CornerRoad {
    var out = CornerRoad(vec4<f32>(0.0), 0.0);
    if c.road == ROAD_SINE {
        if corner == c.input_wheel {
            let ph = 2.0 * PI * input_phase(c.road_cycles_per_step, k, stage);
            out.v = vec4<f32>(c.road_amp * sin(ph), c.road_amp * c.road_omega * cos(ph), 0.0, 0.0);
            out.acc = -c.road_amp * c.road_omega * c.road_omega * sin(ph);
        }
    } else if c.road == ROAD_BUMP {
        let delay = select(0.0, f32(c.rear_delay_steps), corner >= 2u);
        let phase = ((f32(k) - f32(c.k_start) - delay) + stage) * c.bump_cycles_per_step;
        if phase >= 0.0 && phase <= 1.0 {
            let s = sin(PI * phase);
            out.v = vec4<f32>(c.bump_h * s * s, c.bump_h * c.bump_omega * sin(2.0 * PI * phase), 0.0, 0.0);
            out.acc = 2.0 * c.bump_h * c.bump_omega * c.bump_omega * cos(2.0 * PI * phase);
        }
    } else if c.road == ROAD_RANDOM {
        let w = noise * c.noise_scale;
        let acc = c.rand_wc * c.rand_wc * (c.rand_gain * w - r0) - sqrt(2.0) * c.rand_wc * r1;
        out.v = vec4<f32>(r0, r1, r1, acc);
        out.acc = acc;
    } else {
        let w = noise * c.noise_scale;
        let zd = -c.iso_a * r0 + c.iso_b * w;
        out.v = vec4<f32>(r0, zd, zd, 0.0);
    }
    return out;
}

// One corner's friction damper (the loop body of full_car_rhs in vehicle.rs).
fn corner_damper(c: Coeffs, inst: u32, corner: u32, h: vec4<f32>, ws: f32, wsd: f32, f_n_delayed: f32) -> CornerDamper {
    var out = CornerDamper(vec4<f32>(0.0), 0.0, 0.0, 0.0);
    if has_damper(c, corner) {
        out.f_f = friction_force(c, f_n_delayed, wsd);
        let f_demand = balance_demand_with(c, mat(inst, M_SPRING + corner), ws, wsd);
        let z_cmd = valve_command(c, f_demand / c.a_p, h.w);
        let rates = hydraulic_rates(c, h.x, h.z, h.w);
        out.dh = vec4<f32>(h.y, spool_accel(c, z_cmd, h.x, h.y), rates.x, rates.y);
        out.q1 = rates.z;
        out.demand_on = select(0.0, 1.0, f_demand > 0.0);
    }
    return out;
}

fn full_car_rhs(c: Coeffs, inst: u32, y: FState, k: u32, stage: f32, noise: vec4<f32>, f_n: vec4<f32>) -> FullRhsOut {
    let r_fl = corner_road(c, 0u, k, stage, noise.x, y.ra.x, y.ra.y);
    let r_fr = corner_road(c, 1u, k, stage, noise.y, y.ra.z, y.ra.w);
    let r_rl = corner_road(c, 2u, k, stage, noise.z, y.rb.x, y.rb.y);
    let r_rr = corner_road(c, 3u, k, stage, noise.w, y.rb.z, y.rb.w);
    let z0 = vec4<f32>(r_fl.v.x, r_fr.v.x, r_rl.v.x, r_rr.v.x);
    let z0d = vec4<f32>(r_fl.v.y, r_fr.v.y, r_rl.v.y, r_rr.v.y);
    // z = P q and ż = P q̇ (body corners in za, contact points in zb).
    let za = vec4<f32>(p_row(inst, 0u, y.qa, y.qb), p_row(inst, 1u, y.qa, y.qb), p_row(inst, 2u, y.qa, y.qb), p_row(inst, 3u, y.qa, y.qb));
    let zb = vec4<f32>(p_row(inst, 4u, y.qa, y.qb), p_row(inst, 5u, y.qa, y.qb), p_row(inst, 6u, y.qa, y.qb), p_row(inst, 7u, y.qa, y.qb));
    let zda = vec4<f32>(p_row(inst, 0u, y.va, y.vb), p_row(inst, 1u, y.va, y.vb), p_row(inst, 2u, y.va, y.vb), p_row(inst, 3u, y.va, y.vb));
    let zdb = vec4<f32>(p_row(inst, 4u, y.va, y.vb), p_row(inst, 5u, y.va, y.vb), p_row(inst, 6u, y.va, y.vb), p_row(inst, 7u, y.va, y.vb));
    var fa = vec4<f32>(
        force_row(inst, 0u, z0, z0d, za, zb, zda, zdb),
        force_row(inst, 1u, z0, z0d, za, zb, zda, zdb),
        force_row(inst, 2u, z0, z0d, za, zb, zda, zdb),
        force_row(inst, 3u, z0, z0d, za, zb, zda, zdb),
    );
    var fb = vec4<f32>(
        force_row(inst, 4u, z0, z0d, za, zb, zda, zdb),
        force_row(inst, 5u, z0, z0d, za, zb, zda, zdb),
        force_row(inst, 6u, z0, z0d, za, zb, zda, zdb),
        force_row(inst, 7u, z0, z0d, za, zb, zda, zdb),
    );
    var obs: FullObservables;
    obs.working_space = za - zb;
    obs.working_rate = zda - zdb;
    obs.tyre_deflection = zb - z0;
    let kt = vec4<f32>(mat(inst, M_K0 + 16u), mat(inst, M_K0 + 21u), mat(inst, M_K0 + 26u), mat(inst, M_K0 + 31u));
    let ct = vec4<f32>(mat(inst, M_C0 + 16u), mat(inst, M_C0 + 21u), mat(inst, M_C0 + 26u), mat(inst, M_C0 + 31u));
    obs.tyre_force = kt * obs.tyre_deflection + ct * (zdb - z0d);
    let d0 = corner_damper(c, inst, 0u, y.h0, obs.working_space.x, obs.working_rate.x, f_n.x);
    let d1 = corner_damper(c, inst, 1u, y.h1, obs.working_space.y, obs.working_rate.y, f_n.y);
    let d2 = corner_damper(c, inst, 2u, y.h2, obs.working_space.z, obs.working_rate.z, f_n.z);
    let d3 = corner_damper(c, inst, 3u, y.h3, obs.working_space.w, obs.working_rate.w, f_n.w);
    obs.friction_force = vec4<f32>(d0.f_f, d1.f_f, d2.f_f, d3.f_f);
    obs.q1 = vec4<f32>(d0.q1, d1.q1, d2.q1, d3.q1);
    obs.demand_active = vec4<f32>(d0.demand_on, d1.demand_on, d2.demand_on, d3.demand_on);
    fa += obs.friction_force;
    fb -= obs.friction_force;
    // q̈ = M⁻¹ Pᵀ f.
    let qdda = row4(inst, M_MINV) * vec4<f32>(p_col(inst, 0u, fa, fb), p_col(inst, 1u, fa, fb), p_col(inst, 2u, fa, fb), p_col(inst, 3u, fa, fb));
    let qddb = row3(inst, M_MINV + 4u) * vec4<f32>(p_col(inst, 4u, fa, fb), p_col(inst, 5u, fa, fb), p_col(inst, 6u, fa, fb), 0.0);
    obs.qdd_body = qdda.xyz;
    obs.corner_accel = vec4<f32>(p_row(inst, 0u, qdda, qddb), p_row(inst, 1u, qdda, qddb), p_row(inst, 2u, qdda, qddb), p_row(inst, 3u, qdda, qddb));
    let reference = select(0u, c.input_wheel, c.road == ROAD_SINE);
    let refs = array<CornerRoad, 4>(r_fl, r_fr, r_rl, r_rr);
    obs.z0_ref = refs[reference].v.x;
    obs.z0_acc_ref = refs[reference].acc;
    let dy = FState(
        y.va, y.vb, qdda, qddb,
        d0.dh, d1.dh, d2.dh, d3.dh,
        vec4<f32>(r_fl.v.z, r_fl.v.w, r_fr.v.z, r_fr.v.w),
        vec4<f32>(r_rl.v.z, r_rl.v.w, r_rr.v.z, r_rr.v.w),
    );
    return FullRhsOut(dy, obs);
}

fn recorded_normal_forces(c: Coeffs, y: FState) -> vec4<f32> {
    return vec4<f32>(normal_force(c, y.h0.z), normal_force(c, y.h1.z), normal_force(c, y.h2.z), normal_force(c, y.h3.z));
}

// full_car_diverged in vehicle.rs; every comparison fails on NaN.
fn full_car_diverged(c: Coeffs, y: FState, obs: FullObservables) -> bool {
    let big = vec4<f32>(BIG);
    let finite = all(abs(y.qa) <= big) && all(abs(y.qb) <= big) && all(abs(y.va) <= big) && all(abs(y.vb) <= big)
        && all(abs(y.h0) <= big) && all(abs(y.h1) <= big) && all(abs(y.h2) <= big) && all(abs(y.h3) <= big)
        && all(abs(y.ra) <= big) && all(abs(y.rb) <= big);
    let pa = vec4<f32>(y.h0.z, y.h1.z, y.h2.z, y.h3.z);
    let ps = vec4<f32>(y.h0.w, y.h1.w, y.h2.w, y.h3.w);
    let lo = vec4<f32>(-c.p_c);
    let hi = vec4<f32>(10.0 * c.p_c);
    let ok = finite && all(abs(obs.working_space) <= vec4<f32>(1.0)) && all(abs(obs.tyre_deflection) <= vec4<f32>(1.0))
        && all(pa >= lo) && all(pa <= hi) && all(ps >= lo) && all(ps <= hi);
    return !ok;
}

fn empty_sums7() -> Sums7 {
    let z = vec4<f32>(0.0);
    return Sums7(0.0, z, z, z, z, z, z, vec4<f32>(-BIG), z, z, z, vec3<f32>(0.0), 0.0, 0.0);
}

// full_sums_accumulate in metrics.rs, vectorised over the corners.
fn full_accumulate(s: ptr<function, Sums7>, c: Coeffs, y: FState, obs: FullObservables) {
    let pa = vec4<f32>(y.h0.z, y.h1.z, y.h2.z, y.h3.z);
    let ps = vec4<f32>(y.h0.w, y.h1.w, y.h2.w, y.h3.w);
    (*s).count += 1.0;
    (*s).acc_sq += obs.corner_accel * obs.corner_accel;
    (*s).acc_abs = max((*s).acc_abs, abs(obs.corner_accel));
    (*s).ws_sq += obs.working_space * obs.working_space;
    (*s).ws_abs = max((*s).ws_abs, abs(obs.working_space));
    (*s).tyre_sq += obs.tyre_force * obs.tyre_force;
    (*s).pa_rel += pa - vec4<f32>(c.p_ref);
    (*s).pa_max = max((*s).pa_max, pa);
    (*s).fric_pow += -obs.friction_force * obs.working_rate;
    (*s).hyd_pow += ps * obs.q1;
    (*s).active_samples += obs.demand_active;
    (*s).body_sq += obs.qdd_body * obs.qdd_body;
    (*s).road_sq += obs.z0_ref * obs.z0_ref;
    (*s).road_acc_sq += obs.z0_acc_ref * obs.z0_acc_ref;
}

fn instance_index(gid: vec3<u32>) -> u32 {
    return gid.y * dispatch.row_width + gid.x;
}

fn load_state(i: u32) -> FState {
    let b = i * NF;
    let s = b + HYD0;
    let r = b + ROAD0;
    return FState(
        vec4<f32>(fstates[b], fstates[b + 1u], fstates[b + 2u], fstates[b + 3u]),
        vec4<f32>(fstates[b + 4u], fstates[b + 5u], fstates[b + 6u], 0.0),
        vec4<f32>(fstates[b + 7u], fstates[b + 8u], fstates[b + 9u], fstates[b + 10u]),
        vec4<f32>(fstates[b + 11u], fstates[b + 12u], fstates[b + 13u], 0.0),
        vec4<f32>(fstates[s], fstates[s + 1u], fstates[s + 2u], fstates[s + 3u]),
        vec4<f32>(fstates[s + 4u], fstates[s + 5u], fstates[s + 6u], fstates[s + 7u]),
        vec4<f32>(fstates[s + 8u], fstates[s + 9u], fstates[s + 10u], fstates[s + 11u]),
        vec4<f32>(fstates[s + 12u], fstates[s + 13u], fstates[s + 14u], fstates[s + 15u]),
        vec4<f32>(fstates[r], fstates[r + 1u], fstates[r + 2u], fstates[r + 3u]),
        vec4<f32>(fstates[r + 4u], fstates[r + 5u], fstates[r + 6u], fstates[r + 7u]),
    );
}

fn store4(at: u32, v: vec4<f32>, n: u32) {
    fstates[at] = v.x;
    if n > 1u { fstates[at + 1u] = v.y; }
    if n > 2u { fstates[at + 2u] = v.z; }
    if n > 3u { fstates[at + 3u] = v.w; }
}

fn store_state(i: u32, y: FState) {
    let b = i * NF;
    store4(b, y.qa, 4u);
    store4(b + 4u, y.qb, 3u);
    store4(b + 7u, y.va, 4u);
    store4(b + 11u, y.vb, 3u);
    store4(b + HYD0, y.h0, 4u);
    store4(b + HYD0 + 4u, y.h1, 4u);
    store4(b + HYD0 + 8u, y.h2, 4u);
    store4(b + HYD0 + 12u, y.h3, 4u);
    store4(b + ROAD0, y.ra, 4u);
    store4(b + ROAD0 + 4u, y.rb, 4u);
}

fn axpy7(y: FState, h: f32, d: FState) -> FState {
    return FState(y.qa + h * d.qa, y.qb + h * d.qb, y.va + h * d.va, y.vb + h * d.vb,
        y.h0 + h * d.h0, y.h1 + h * d.h1, y.h2 + h * d.h2, y.h3 + h * d.h3, y.ra + h * d.ra, y.rb + h * d.rb);
}

fn rk4_increment(w1: f32, w2: f32, a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, d: vec4<f32>) -> vec4<f32> {
    return w1 * a + w2 * b + w2 * c + w1 * d;
}

// Compensated (Kahan) update of one vec4 of the state; returns (new value, new compensation).
struct Kahan {
    y: vec4<f32>,
    comp: vec4<f32>,
}

fn kahan(y: vec4<f32>, comp: vec4<f32>, incr: vec4<f32>, one: f32) -> Kahan {
    let yc = incr - comp;
    let t = y + yc;
    return Kahan(t, (t * one - y) - yc);
}

// The merged sums in the layout of metrics.rs (FS_*), written once per dispatch.
fn write_sums(i: u32, s: Sums7) {
    let b = i * SUMS_STRIDE;
    fsums[b + FS_COUNT] += s.count;
    let corner_sum = array<vec4<f32>, 5>(s.acc_sq, s.acc_abs, s.ws_sq, s.ws_abs, s.tyre_sq);
    let damper_sum = array<vec4<f32>, 5>(s.pa_rel, s.pa_max, s.fric_pow, s.hyd_pow, s.active_samples);
    for (var corner = 0u; corner < 4u; corner++) {
        for (var q = 0u; q < 5u; q++) {
            let at = b + FS_CORNER + 5u * corner + q;
            let v = corner_sum[q][corner];
            fsums[at] = select(fsums[at] + v, max(fsums[at], v), q == 1u || q == 3u);
            let ad = b + FS_DAMPER + 5u * corner + q;
            let w = damper_sum[q][corner];
            fsums[ad] = select(fsums[ad] + w, max(fsums[ad], w), q == 1u);
        }
    }
    fsums[b + FS_BOUNCE_SQ] += s.body_sq.x;
    fsums[b + FS_BOUNCE_SQ + 1u] += s.body_sq.y;
    fsums[b + FS_BOUNCE_SQ + 2u] += s.body_sq.z;
    fsums[b + FS_ROAD_SQ] += s.road_sq;
    fsums[b + FS_ROAD_ACC_SQ] += s.road_acc_sq;
}

@compute @workgroup_size(workgroup_size)
fn init_full_car(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = instance_index(gid);
    if i >= dispatch.n_instances {
        return;
    }
    let f0 = recorded_normal_forces(coeffs[i], load_state(i));
    let n = dispatch.n_instances;
    for (var s = 0u; s < dispatch.ring_len; s++) {
        ring[(s * 4u) * n + i] = f0.x;
        ring[(s * 4u + 1u) * n + i] = f0.y;
        ring[(s * 4u + 2u) * n + i] = f0.z;
        ring[(s * 4u + 3u) * n + i] = f0.w;
    }
    for (var j = 0u; j < SUMS_STRIDE; j++) {
        fsums[i * SUMS_STRIDE + j] = 0.0;
    }
    for (var corner = 0u; corner < 4u; corner++) {
        fsums[i * SUMS_STRIDE + FS_DAMPER + 5u * corner + 1u] = -BIG;
    }
    fstatus[2u * i] = 0u;
    fstatus[2u * i + 1u] = 0u;
}

@compute @workgroup_size(workgroup_size)
fn integrate_full_car(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = instance_index(gid);
    if i >= dispatch.n_instances {
        return;
    }
    if fstatus[2u * i] != 0u {
        return;
    }
    let c = coeffs[i];
    let dt = dispatch.dt;
    let one = dispatch.one;
    let noisy = c.road >= ROAD_RANDOM;
    let len = dispatch.ring_len;
    var y = load_state(i);
    let zero = vec4<f32>(0.0);
    var comp = FState(zero, zero, zero, zero, zero, zero, zero, zero, zero, zero);
    var s = empty_sums7();
    var status = 0u;
    var diverged_step = 0u;
    let k_stop = min(dispatch.k0 + dispatch.n_steps, c.k_end);
    for (var k = dispatch.k0; k < k_stop; k++) {
        let noise = select(vec4<f32>(0.0), corner_noise(c, k), noisy);
        let f_n0 = vec4<f32>(
            delayed_normal_force_ring(i, k, 0.0, c.delay_steps, 4u, 0u), delayed_normal_force_ring(i, k, 0.0, c.delay_steps, 4u, 1u),
            delayed_normal_force_ring(i, k, 0.0, c.delay_steps, 4u, 2u), delayed_normal_force_ring(i, k, 0.0, c.delay_steps, 4u, 3u));
        let f_nh = vec4<f32>(
            delayed_normal_force_ring(i, k, 0.5, c.delay_steps, 4u, 0u), delayed_normal_force_ring(i, k, 0.5, c.delay_steps, 4u, 1u),
            delayed_normal_force_ring(i, k, 0.5, c.delay_steps, 4u, 2u), delayed_normal_force_ring(i, k, 0.5, c.delay_steps, 4u, 3u));
        let f_n1 = vec4<f32>(
            delayed_normal_force_ring(i, k, 1.0, c.delay_steps, 4u, 0u), delayed_normal_force_ring(i, k, 1.0, c.delay_steps, 4u, 1u),
            delayed_normal_force_ring(i, k, 1.0, c.delay_steps, 4u, 2u), delayed_normal_force_ring(i, k, 1.0, c.delay_steps, 4u, 3u));
        let r1 = full_car_rhs(c, i, y, k, 0.0, noise, f_n0);
        if full_car_diverged(c, y, r1.obs) {
            status = 1u;
            diverged_step = k;
            break;
        }
        if k >= c.k_start {
            full_accumulate(&s, c, y, r1.obs);
        }
        let k1 = r1.dy;
        let k2 = full_car_rhs(c, i, axpy7(y, 0.5 * dt, k1), k, 0.5, noise, f_nh).dy;
        let k3 = full_car_rhs(c, i, axpy7(y, 0.5 * dt, k2), k, 0.5, noise, f_nh).dy;
        let k4 = full_car_rhs(c, i, axpy7(y, dt, k3), k, 1.0, noise, f_n1).dy;
        let w1 = dt * (1.0 / 6.0);
        let w2 = dt * (1.0 / 3.0);
        // Compensated update, as in the quarter car's kernel.
        let u_qa = kahan(y.qa, comp.qa, rk4_increment(w1, w2, k1.qa, k2.qa, k3.qa, k4.qa), one);
        let u_qb = kahan(y.qb, comp.qb, rk4_increment(w1, w2, k1.qb, k2.qb, k3.qb, k4.qb), one);
        let u_va = kahan(y.va, comp.va, rk4_increment(w1, w2, k1.va, k2.va, k3.va, k4.va), one);
        let u_vb = kahan(y.vb, comp.vb, rk4_increment(w1, w2, k1.vb, k2.vb, k3.vb, k4.vb), one);
        let u_h0 = kahan(y.h0, comp.h0, rk4_increment(w1, w2, k1.h0, k2.h0, k3.h0, k4.h0), one);
        let u_h1 = kahan(y.h1, comp.h1, rk4_increment(w1, w2, k1.h1, k2.h1, k3.h1, k4.h1), one);
        let u_h2 = kahan(y.h2, comp.h2, rk4_increment(w1, w2, k1.h2, k2.h2, k3.h2, k4.h2), one);
        let u_h3 = kahan(y.h3, comp.h3, rk4_increment(w1, w2, k1.h3, k2.h3, k3.h3, k4.h3), one);
        let u_ra = kahan(y.ra, comp.ra, rk4_increment(w1, w2, k1.ra, k2.ra, k3.ra, k4.ra), one);
        let u_rb = kahan(y.rb, comp.rb, rk4_increment(w1, w2, k1.rb, k2.rb, k3.rb, k4.rb), one);
        y = FState(u_qa.y, u_qb.y, u_va.y, u_vb.y, u_h0.y, u_h1.y, u_h2.y, u_h3.y, u_ra.y, u_rb.y);
        comp = FState(u_qa.comp, u_qb.comp, u_va.comp, u_vb.comp, u_h0.comp, u_h1.comp, u_h2.comp, u_h3.comp, u_ra.comp, u_rb.comp);
        let f = recorded_normal_forces(c, y);
        let slot = (k + 1u) % len;
        let n = dispatch.n_instances;
        ring[(slot * 4u) * n + i] = f.x;
        ring[(slot * 4u + 1u) * n + i] = f.y;
        ring[(slot * 4u + 2u) * n + i] = f.z;
        ring[(slot * 4u + 3u) * n + i] = f.w;
    }
    store_state(i, y);
    write_sums(i, s);
    fstatus[2u * i] = status;
    fstatus[2u * i + 1u] = diverged_step;
}
