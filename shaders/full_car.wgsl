// The seven-DOF vehicle with friction dampers (docs/model.md §7): the model functions the driver
// composes (driver.wgsl), one frictional-memory ring per corner. Twin of src/model/vehicle.rs
// (full_car_road, full_car_rhs, the flattened matrices, the sums record).
//
// The state and every per-corner quantity live in vec4 registers with constant component
// indices (corners fl, fr, rl, rr in x, y, z, w). The matrices of eq. 4 are applied sparsely from
// the vehicle record's 36 scalars (a constant of the pipeline where the batch shares the
// vehicle, else loaded structure-of-arrays), as in vehicle.rs.
// Function-scope arrays written with a loop index are avoided on purpose: on lavapipe such loops
// in a kernel this size executed a single iteration. Likewise the ring fill is one flat loop: a
// nested corner × slot loop left slots unwritten on lavapipe once it passed ~8·10⁴ iterations.

const N_RINGS: u32 = 4u;
// State layout (N_FULL_STATES, QD0, HYD0 in vehicle.rs).
const STATE_WORDS: u32 = 54u;
const QD0: u32 = 7u;
const HYD0: u32 = 14u;
const WK0: u32 = 30u;
// The vehicle record (INV_MASS … VEHICLE_STRIDE in vehicle.rs).
const V_INV_MASS: u32 = 0u;
const V_CORNER_X: u32 = 7u;
const V_CORNER_Y: u32 = 11u;
const V_AXLE_HALF_TRACK: u32 = 15u;
const V_SPRING: u32 = 16u;
const V_DAMPER: u32 = 20u;
const V_TYRE_STIFFNESS: u32 = 24u;
const V_TYRE_DAMPING: u32 = 28u;
const V_STATIC_LOAD: u32 = 32u;
const VEHICLE_STRIDE: u32 = 36u;
// q = (qa.xyzw, qb.xyz) = (z, θ, φ, z_fl, z_fr, z_ax, φ_ax); v the same for q̇; h0..h3 the
// hydraulics (z, ż, P_A, P_s) of each corner; w0, w1, w2 the W_k filters of the heave, pitch
// and roll accelerations (weighting.wgsl).
struct State {
    qa: vec4<f32>,
    qb: vec4<f32>,
    va: vec4<f32>,
    vb: vec4<f32>,
    h0: vec4<f32>,
    h1: vec4<f32>,
    h2: vec4<f32>,
    h3: vec4<f32>,
    w0: Wk,
    w1: Wk,
    w2: Wk,
}

struct Obs {
    corner_accel: vec4<f32>,
    corner_accel_wk: vec4<f32>,
    tyre_load_ratio: vec4<f32>,
    working_space: vec4<f32>,
    working_rate: vec4<f32>,
    tyre_force: vec4<f32>,
    tyre_deflection: vec4<f32>,
    contact_lost: vec4<f32>,
    friction_force: vec4<f32>,
    q1: vec4<f32>,
    demand_active: vec4<f32>,
    qdd_body: vec3<f32>,
    z0_ref: f32,
    z0_acc_ref: f32,
}

struct RhsOut {
    dy: State,
    obs: Obs,
}

// One corner's road: (z₀, ż₀, 0, 0) and z̈₀.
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

// An entry of the vehicle record: a constant where every instance of the batch shares the
// vehicle (VEHICLE_SHARED and SHARED_VEHICLE are generated with specialise()), else loaded.
fn veh(i: u32, offset: u32) -> f32 {
    if VEHICLE_SHARED {
        return SHARED_VEHICLE[offset];
    }
    // Structure of arrays: entry `offset` of every instance side by side, so the lanes of a
    // SIMD group (or a GPU warp) read one contiguous run.
    return data[offset * dispatch.n_instances + i];
}

fn veh4(i: u32, offset: u32) -> vec4<f32> {
    return vec4<f32>(veh(i, offset), veh(i, offset + 1u), veh(i, offset + 2u), veh(i, offset + 3u));
}

// The vehicle: the scalars of eq. 4 that body_corner, contact_point, point_forces and
// accelerations of vehicle.rs read, loaded once per dispatch by the driver.
struct InstanceData {
    inv_mass_a: vec4<f32>,
    inv_mass_b: vec4<f32>,
    corner_x: vec4<f32>,
    corner_y: vec4<f32>,
    half_track: f32,
    spring: vec4<f32>,
    damper: vec4<f32>,
    tyre_k: vec4<f32>,
    tyre_c: vec4<f32>,
    static_load: vec4<f32>,
}

fn load_instance_data(i: u32) -> InstanceData {
    return InstanceData(
        veh4(i, V_INV_MASS),
        vec4<f32>(veh(i, V_INV_MASS + 4u), veh(i, V_INV_MASS + 5u), veh(i, V_INV_MASS + 6u), 0.0),
        veh4(i, V_CORNER_X),
        veh4(i, V_CORNER_Y),
        veh(i, V_AXLE_HALF_TRACK),
        veh4(i, V_SPRING),
        veh4(i, V_DAMPER),
        veh4(i, V_TYRE_STIFFNESS),
        veh4(i, V_TYRE_DAMPING),
        veh4(i, V_STATIC_LOAD),
    );
}

// Rows 0–3 of P q: the body corners z − x_i θ + y_i φ.
fn body_corners(v: InstanceData, qa: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(qa.x) - v.corner_x * qa.y + v.corner_y * qa.z;
}

// Rows 4–7 of P q: the front wheels and the ends of the rear axle z_ax ± h φ_ax.
fn contact_points(v: InstanceData, qa: vec4<f32>, qb: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(qa.w, qb.x, qb.y + v.half_track * qb.z, qb.y - v.half_track * qb.z);
}

// coeffs::ALL_WHEELS: input_wheel = "all".
const ALL_WHEELS: u32 = 4u;

fn has_damper(c: Coeffs, corner: u32) -> bool {
    return (c.friction_mask & (1u << corner)) != 0u;
}

// The random roads' generators (random_road.rs): the left and right tracks under the front
// wheels and the same tracks a wheelbase later under the rear, 6 words each after the state
// and its compensation.
const ROAD_WORDS: u32 = 24u;

struct Roads {
    fl: Track,
    fr: Track,
    rl: Track,
    rr: Track,
}

fn road_start(c: Coeffs) -> Roads {
    return Roads(track_start(c, 0u), track_start(c, 1u), track_start(c, 0u), track_start(c, 1u));
}

fn load_roads(at: u32, c: Coeffs, k: u32) -> Roads {
    return Roads(load_track(at), load_track(at + 6u), load_track(at + 12u), load_track(at + 18u));
}

fn store_roads(at: u32, r: Roads) {
    store_track(at, r.fl);
    store_track(at + 6u, r.fr);
    store_track(at + 12u, r.rl);
    store_track(at + 18u, r.rr);
}

// The random roads under each wheel at the step's three stage times.
struct Inputs {
    fl: StageRoad,
    fr: StageRoad,
    rl: StageRoad,
    rr: StageRoad,
}

fn step_inputs(c: Coeffs, k: u32, roads: ptr<function, Roads>) -> Inputs {
    let zero = StageRoad(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
    if c.road < ROAD_RANDOM {
        return Inputs(zero, zero, zero, zero);
    }
    var fl = (*roads).fl;
    var fr = (*roads).fr;
    var rl = (*roads).rl;
    var rr = (*roads).rr;
    let out = Inputs(
        stage_samples(c, &fl, 0u, k, false),
        stage_samples(c, &fr, 1u, k, false),
        stage_samples(c, &rl, 0u, k, true),
        stage_samples(c, &rr, 1u, k, true),
    );
    *roads = Roads(fl, fr, rl, rr);
    return out;
}

// full_car_road of vehicle.rs for one corner.
fn corner_road(c: Coeffs, corner: u32, k: u32, stage: f32, random: vec3<f32>) -> CornerRoad {
    var out = CornerRoad(vec4<f32>(0.0), 0.0);
    let all = c.input_wheel >= ALL_WHEELS;
    if !all && corner != c.input_wheel {
        // Still.
    } else if c.road == ROAD_SINE {
        {
            let sn = road_sin(c, k, stage);
            out.v = vec4<f32>(c.road_amp * sn, c.road_amp * c.road_omega * road_cos(c, k, stage), 0.0, 0.0);
            out.acc = -c.road_amp * c.road_omega * c.road_omega * sn;
        }
    } else if c.road == ROAD_BUMP {
        let delay = select(0u, c.rear_delay_steps, corner >= 2u);
        let phase = (bump_steps_in(c, k, delay) + stage) * c.bump_cycles_per_step;
        if phase >= 0.0 && phase <= 1.0 {
            // sin(π·phase) as sin(2π·phase/2), the double angle at the same angle in [−½, ½]
            // of a cycle (road_input of road.wgsl).
            let s = sin_turns(0.5 * phase);
            let centred = turns_centred(phase);
            out.v = vec4<f32>(c.bump_h * s * s, c.bump_h * c.bump_omega * sin_turns(centred), 0.0, 0.0);
            out.acc = 2.0 * c.bump_h * c.bump_omega * c.bump_omega * cos_turns(centred);
        }
    } else {
        out.v = vec4<f32>(random.x, random.y, 0.0, 0.0);
        out.acc = random.z;
    }
    return out;
}

// One corner's friction damper (the loop body of full_car_rhs in vehicle.rs).
fn corner_damper(c: Coeffs, spring: f32, corner: u32, h: vec4<f32>, ws: f32, wsd: f32, v_body: f32, v_wheel: f32, f_n_delayed: f32) -> CornerDamper {
    var out = CornerDamper(vec4<f32>(0.0), 0.0, 0.0, 0.0);
    if has_damper(c, corner) {
        out.f_f = friction_force(c, f_n_delayed, wsd);
        let law = (c.corner_laws >> (4u * corner)) & 15u;
        let f_demand = control_demand_by(law, c, spring, ws, wsd, v_body, v_wheel);
        let z_cmd = valve_command(c, f_demand * c.inv_a_p, h.w);
        let rates = hydraulic_rates(c, h.x, h.z, h.w);
        out.dh = vec4<f32>(h.y, spool_accel(c, z_cmd, h.x, h.y), rates.x, rates.y);
        out.q1 = rates.z;
        out.demand_on = select(0.0, 1.0, f_demand > 0.0);
    }
    return out;
}

fn model_rhs(c: Coeffs, v: InstanceData, y: State, k: u32, stage: f32, inputs: Inputs, f_n: vec4<f32>) -> RhsOut {
    let r_fl = corner_road(c, 0u, k, stage, at_stage(inputs.fl, stage));
    let r_fr = corner_road(c, 1u, k, stage, at_stage(inputs.fr, stage));
    let r_rl = corner_road(c, 2u, k, stage, at_stage(inputs.rl, stage));
    let r_rr = corner_road(c, 3u, k, stage, at_stage(inputs.rr, stage));
    let z0 = vec4<f32>(r_fl.v.x, r_fr.v.x, r_rl.v.x, r_rr.v.x);
    let z0d = vec4<f32>(r_fl.v.y, r_fr.v.y, r_rl.v.y, r_rr.v.y);
    // z = P q and ż = P q̇ (body corners in za, contact points in zb).
    let za = body_corners(v, y.qa);
    let zb = contact_points(v, y.qa, y.qb);
    let zda = body_corners(v, y.va);
    let zdb = contact_points(v, y.va, y.vb);
    var obs: Obs;
    obs.working_space = za - zb;
    obs.working_rate = zda - zdb;
    obs.tyre_deflection = zb - z0;
    // f = K₀z₀ + C₀ż₀ − K z − C ż on the body corners (fa) and contact points (fb): the
    // suspension element pushes them apart, the tyre pushes the contact point up from the road.
    // The bump stops (bump_stop_force of quarter_car.rs at each corner).
    let ws = obs.working_space;
    let clear = vec4<f32>(c.bs_clear);
    let stops = c.k_bs * (max(ws - clear, vec4<f32>(0.0)) + min(ws + clear, vec4<f32>(0.0)));
    let suspension = -v.spring * ws - v.damper * obs.working_rate - stops;
    var fa = suspension;
    // The unilateral tyre cannot pull: its force stops at minus the static load.
    let tyre = -v.tyre_k * obs.tyre_deflection - v.tyre_c * (zdb - z0d);
    var fb = -suspension + select(tyre, max(tyre, -v.static_load), c.tyre == TYRE_UNILATERAL);
    // The tyre's elastic force only (as vehicle.rs: on the ISO road ż₀ jumps at its grid points).
    obs.tyre_force = v.tyre_k * obs.tyre_deflection;
    obs.contact_lost = select(vec4<f32>(0.0), vec4<f32>(1.0), v.static_load - obs.tyre_force <= vec4<f32>(0.0));
    obs.tyre_load_ratio = obs.tyre_force / v.static_load;
    let d0 = corner_damper(c, v.spring.x, 0u, y.h0, obs.working_space.x, obs.working_rate.x, zda.x, zdb.x, f_n.x);
    let d1 = corner_damper(c, v.spring.y, 1u, y.h1, obs.working_space.y, obs.working_rate.y, zda.y, zdb.y, f_n.y);
    let d2 = corner_damper(c, v.spring.z, 2u, y.h2, obs.working_space.z, obs.working_rate.z, zda.z, zdb.z, f_n.z);
    let d3 = corner_damper(c, v.spring.w, 3u, y.h3, obs.working_space.w, obs.working_rate.w, zda.w, zdb.w, f_n.w);
    obs.friction_force = vec4<f32>(d0.f_f, d1.f_f, d2.f_f, d3.f_f);
    obs.q1 = vec4<f32>(d0.q1, d1.q1, d2.q1, d3.q1);
    obs.demand_active = vec4<f32>(d0.demand_on, d1.demand_on, d2.demand_on, d3.demand_on);
    fa += obs.friction_force;
    fb -= obs.friction_force;
    // q̈ = M⁻¹ Pᵀ f: the columns of P are bounce, pitch (−x_i), roll (y_i), the front wheels,
    // the axle and its roll (±h).
    let g_body = vec4<f32>(dot(fa, vec4<f32>(1.0)), -dot(v.corner_x, fa), dot(v.corner_y, fa), fb.x);
    let g_rest = vec4<f32>(fb.y, fb.z + fb.w, v.half_track * (fb.z - fb.w), 0.0);
    let qdda = v.inv_mass_a * g_body;
    let qddb = v.inv_mass_b * g_rest;
    obs.qdd_body = qdda.xyz;
    obs.corner_accel = body_corners(v, qdda);
    let weighted = vec4<f32>(wk_output(y.w0), wk_output(y.w1), wk_output(y.w2), 0.0);
    obs.corner_accel_wk = body_corners(v, weighted);
    let reference = select(c.input_wheel, 0u, c.input_wheel >= ALL_WHEELS);
    let refs = array<CornerRoad, 4>(r_fl, r_fr, r_rl, r_rr);
    obs.z0_ref = refs[reference].v.x;
    obs.z0_acc_ref = refs[reference].acc;
    let dy = State(
        y.va, y.vb, qdda, qddb,
        d0.dh, d1.dh, d2.dh, d3.dh,
        wk_rates(y.w0, qdda.x), wk_rates(y.w1, qdda.y), wk_rates(y.w2, qdda.z),
    );
    return RhsOut(dy, obs);
}

fn recorded_normal_forces(c: Coeffs, y: State) -> vec4<f32> {
    return vec4<f32>(normal_force(c, y.h0.z), normal_force(c, y.h1.z), normal_force(c, y.h2.z), normal_force(c, y.h3.z));
}

// full_car_out_of_bounds in vehicle.rs.
fn out_of_bounds(c: Coeffs, y: State, obs: Obs) -> bool {
    let pa = vec4<f32>(y.h0.z, y.h1.z, y.h2.z, y.h3.z);
    let ps = vec4<f32>(y.h0.w, y.h1.w, y.h2.w, y.h3.w);
    let lo = vec4<f32>(-c.p_c);
    let hi = vec4<f32>(10.0 * c.p_c);
    let ok = all(abs(obs.working_space) <= vec4<f32>(1.0)) && all(abs(obs.tyre_deflection) <= vec4<f32>(1.0))
        && all(pa >= lo) && all(pa <= hi) && all(ps >= lo) && all(ps <= hi);
    return !ok;
}

fn state_finite(y: State) -> bool {
    return finite4(y.qa) && finite4(y.qb) && finite4(y.va) && finite4(y.vb) && finite4(y.h0) && finite4(y.h1)
        && finite4(y.h2) && finite4(y.h3) && wk_finite(y.w0) && wk_finite(y.w1) && wk_finite(y.w2);
}

fn zero_state() -> State {
    let z = vec4<f32>(0.0);
    return State(z, z, z, z, z, z, z, z, wk_zero(), wk_zero(), wk_zero());
}

fn load_state(b: u32) -> State {
    let s = b + HYD0;
    return State(
        vec4<f32>(states[b], states[b + 1u], states[b + 2u], states[b + 3u]),
        vec4<f32>(states[b + 4u], states[b + 5u], states[b + 6u], 0.0),
        vec4<f32>(states[b + 7u], states[b + 8u], states[b + 9u], states[b + 10u]),
        vec4<f32>(states[b + 11u], states[b + 12u], states[b + 13u], 0.0),
        vec4<f32>(states[s], states[s + 1u], states[s + 2u], states[s + 3u]),
        vec4<f32>(states[s + 4u], states[s + 5u], states[s + 6u], states[s + 7u]),
        vec4<f32>(states[s + 8u], states[s + 9u], states[s + 10u], states[s + 11u]),
        vec4<f32>(states[s + 12u], states[s + 13u], states[s + 14u], states[s + 15u]),
        wk_load(b + WK0),
        wk_load(b + WK0 + 8u),
        wk_load(b + WK0 + 16u),
    );
}

fn store4(at: u32, v: vec4<f32>, n: u32) {
    states[at] = v.x;
    if n > 1u { states[at + 1u] = v.y; }
    if n > 2u { states[at + 2u] = v.z; }
    if n > 3u { states[at + 3u] = v.w; }
}

fn store_state(b: u32, y: State) {
    store4(b, y.qa, 4u);
    store4(b + 4u, y.qb, 3u);
    store4(b + 7u, y.va, 4u);
    store4(b + 11u, y.vb, 3u);
    store4(b + HYD0, y.h0, 4u);
    store4(b + HYD0 + 4u, y.h1, 4u);
    store4(b + HYD0 + 8u, y.h2, 4u);
    store4(b + HYD0 + 12u, y.h3, 4u);
    wk_store(b + WK0, y.w0);
    wk_store(b + WK0 + 8u, y.w1);
    wk_store(b + WK0 + 16u, y.w2);
}

// a + h·b
fn state_axpy(a: State, h: f32, b: State) -> State {
    return State(a.qa + h * b.qa, a.qb + h * b.qb, a.va + h * b.va, a.vb + h * b.vb,
        a.h0 + h * b.h0, a.h1 + h * b.h1, a.h2 + h * b.h2, a.h3 + h * b.h3,
        wk_axpy(a.w0, h, b.w0), wk_axpy(a.w1, h, b.w1), wk_axpy(a.w2, h, b.w2));
}

// A state and its Kahan compensation.
struct Compensated {
    y: State,
    comp: State,
}

// y + incr with the mechanics and the hydraulics compensated (kahan_total of driver.wgsl) and
// the filters not (wk_add says why; their compensation stays zero).
fn state_compensated_add(y: State, incr: State, comp: State, one: f32) -> Compensated {
    return Compensated(
        State(kahan_total(y.qa, comp.qa, incr.qa, one), kahan_total(y.qb, comp.qb, incr.qb, one),
            kahan_total(y.va, comp.va, incr.va, one), kahan_total(y.vb, comp.vb, incr.vb, one),
            kahan_total(y.h0, comp.h0, incr.h0, one), kahan_total(y.h1, comp.h1, incr.h1, one),
            kahan_total(y.h2, comp.h2, incr.h2, one), kahan_total(y.h3, comp.h3, incr.h3, one),
            wk_add(y.w0, incr.w0), wk_add(y.w1, incr.w1), wk_add(y.w2, incr.w2)),
        State(kahan_comp(y.qa, comp.qa, incr.qa, one), kahan_comp(y.qb, comp.qb, incr.qb, one),
            kahan_comp(y.va, comp.va, incr.va, one), kahan_comp(y.vb, comp.vb, incr.vb, one),
            kahan_comp(y.h0, comp.h0, incr.h0, one), kahan_comp(y.h1, comp.h1, incr.h1, one),
            kahan_comp(y.h2, comp.h2, incr.h2, one), kahan_comp(y.h3, comp.h3, incr.h3, one),
            wk_zero(), wk_zero(), wk_zero()),
    );
}

// h·a
fn state_scale(a: State, h: f32) -> State {
    return State(h * a.qa, h * a.qb, h * a.va, h * a.vb, h * a.h0, h * a.h1, h * a.h2, h * a.h3,
        wk_scale(a.w0, h), wk_scale(a.w1, h), wk_scale(a.w2, h));
}

// The sums record of vehicle.rs, one quantity of the four corners a vec4 (FS_* there).
struct Partial {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
    v4: vec4<f32>,
    v5: vec4<f32>,
    v6: vec4<f32>,
    v7: vec4<f32>,
    v8: vec4<f32>,
    v9: vec4<f32>,
    v10: vec4<f32>,
    v11: vec4<f32>,
    v12: vec4<f32>,
    v13: vec4<f32>,
    v14: vec4<f32>,
    v15: vec4<f32>,
    v16: vec4<f32>,
    v17: vec4<f32>,
}

fn accumulate(s: ptr<function, Partial>, c: Coeffs, y: State, obs: Obs, k: u32) {
    let pa = vec4<f32>(y.h0.z, y.h1.z, y.h2.z, y.h3.z);
    let ps = vec4<f32>(y.h0.w, y.h1.w, y.h2.w, y.h3.w);
    (*s).v0 += obs.corner_accel * obs.corner_accel;
    (*s).v1 = max((*s).v1, abs(obs.corner_accel));
    (*s).v2 += obs.working_space * obs.working_space;
    (*s).v3 = max((*s).v3, abs(obs.working_space));
    (*s).v4 += obs.tyre_force * obs.tyre_force;
    (*s).v5 += pa - vec4<f32>(c.p_ref);
    (*s).v6 = max((*s).v6, pa);
    (*s).v7 += -obs.friction_force * obs.working_rate;
    (*s).v8 += ps * obs.q1;
    (*s).v9 += obs.demand_active;
    (*s).v10 += vec4<f32>(obs.qdd_body * obs.qdd_body, 1.0);
    (*s).v11 += vec4<f32>(obs.z0_ref * obs.z0_ref, obs.z0_acc_ref * obs.z0_acc_ref, 0.0, 0.0);
    (*s).v12 += obs.contact_lost;
    (*s).v13 = max((*s).v13, obs.corner_accel);
    (*s).v14 = min((*s).v14, obs.corner_accel);
    let a_w2 = obs.corner_accel_wk * obs.corner_accel_wk;
    (*s).v15 += a_w2;
    (*s).v16 += a_w2 * a_w2;
    (*s).v17 += obs.tyre_load_ratio * obs.tyre_load_ratio;
}
