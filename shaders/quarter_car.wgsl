// The quarter car with the friction damper (eq. 1 with eqs. 2–18), or the passive car: the
// model functions the driver composes (twin of src/model/quarter_car.rs).

const N_RINGS: u32 = 1u;
// The body acceleration's W_k filter is part of the state (quarter_car_state.wgsl).
const HAS_WK: bool = true;

fn quarter_car_rhs(c: Coeffs, y: State, k: u32, stage: f32, random: vec3<f32>, f_n_delayed: f32) -> RhsOut {
    var dy = zero_state();
    let road = road_input(c, k, stage, random);
    let x = y.car.x - y.car.z;
    let xd = y.car.y - y.car.w;
    // Every force of the suspension but the friction, and the tyre's.
    let others = -c.c * xd - c.k_s * x - bump_stop_force(c, x) + reference_damper_force(c, y.car.y, xd);
    let tyre = tyre_force(c, y.car.z - road.x);
    var f_f = 0.0;
    var q1 = 0.0;
    var f_demand = 0.0;
    if has_friction_damper_law(c.control) {
        if c.friction_law == FRICTION_KARNOPP {
            f_f = karnopp_force(c, f_n_delayed, xd, c.body_share * tyre - others);
        } else {
            f_f = friction_force(c, f_n_delayed, xd);
        }
        f_demand = control_demand(c, c.k_s, x, control_velocity(c, xd), y.car.y, y.car.w);
        let z_cmd = valve_command(c, f_demand * c.inv_a_p, y.hyd.w);
        let rates = hydraulic_rates(c, y.hyd.x, y.hyd.z, y.hyd.w);
        dy.hyd = vec4<f32>(y.hyd.y, spool_accel(c, z_cmd, y.hyd.x, y.hyd.y), rates.x, rates.y);
        q1 = rates.z;
    }
    let suspension = f_f + others;
    let a1 = suspension * c.inv_m1;
    let a2 = (-suspension + tyre) * c.inv_m2;
    dy.car = vec4<f32>(y.car.y, a1, y.car.w, a2);
    dy.wk = wk_rates(y.wk, a1);
    let obs = Obs(a1, road.x, road.y, f_f, q1, f_demand > 0.0, 0.0);
    return RhsOut(dy, obs);
}

// reference_damper_force of quarter_car.rs: the semi-active viscous reference under the
// skyhook law, or the ideal active sky damper; 0 for every other law.
fn reference_damper_force(c: Coeffs, v_body: f32, xd: f32) -> f32 {
    if c.control == CONTROL_SEMI_ACTIVE_VISCOUS {
        if v_body * xd > 0.0 {
            let force = clamp(c.c_sky * abs(v_body), c.c_min * abs(xd), c.c_max * abs(xd));
            return -sign(xd) * force;
        }
        return -c.c_min * xd;
    } else if c.control == CONTROL_SKY_DAMPER {
        return -c.c_sky * v_body;
    }
    return 0.0;
}

// bump_stop_force of quarter_car.rs: k_bs times the travel beyond the clearance either way.
fn bump_stop_force(c: Coeffs, x: f32) -> f32 {
    return c.k_bs * (max(x - c.bs_clear, 0.0) + min(x + c.bs_clear, 0.0));
}

// tyre_force of quarter_car.rs: the unilateral tyre cannot pull below the static load.
fn tyre_force(c: Coeffs, deflection: f32) -> f32 {
    let linear = -c.k_t * deflection;
    return select(linear, max(linear, -c.wheel_load), c.tyre == TYRE_UNILATERAL);
}

// The random road's generator (random_road.rs), in ROAD_WORDS words after the state and its
// compensation.
const ROAD_WORDS: u32 = 6u;

struct Roads {
    track: Track,
    // The sine road's sin(2π·phase) at the start of the next step, kept from the end of this
    // one: phase_word(k, 1) and phase_word(k + 1, 0) are the same 64-bit integer, so the value
    // is bit for bit the one a fresh evaluation gives, and a step evaluates two sines, not three.
    // Not stored: load_roads evaluates it at the dispatch's first step.
    sine_start: f32,
}

fn road_start(c: Coeffs) -> Roads {
    return Roads(track_start(c, 0u), 0.0);
}

fn load_roads(at: u32, c: Coeffs, k: u32) -> Roads {
    var sine_start = 0.0;
    if c.road == ROAD_SINE {
        sine_start = road_sin(c, k, 0.0);
    }
    return Roads(load_track(at), sine_start);
}

fn store_roads(at: u32, r: Roads) {
    store_track(at, r.track);
}

// The road at the step's three stage times: the random and ISO roads' (z₀, ż₀, z̈₀), the sine
// road's sin(2π·phase) in x (road_input).
alias Inputs = StageRoad;

fn step_inputs(c: Coeffs, k: u32, roads: ptr<function, Roads>) -> Inputs {
    if c.road == ROAD_SINE {
        let s0 = (*roads).sine_start;
        let s1 = road_sin(c, k, 1.0);
        (*roads).sine_start = s1;
        return StageRoad(vec3<f32>(s0, 0.0, 0.0), vec3<f32>(road_sin(c, k, 0.5), 0.0, 0.0), vec3<f32>(s1, 0.0, 0.0));
    }
    if c.road >= ROAD_RANDOM {
        var g = (*roads).track;
        let s = stage_samples(c, &g, 0u, k, false);
        (*roads).track = g;
        return s;
    }
    return StageRoad(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
}

// The quarter car reads nothing of the data buffer.
struct InstanceData {
    unused: f32,
}

fn load_instance_data(i: u32) -> InstanceData {
    return InstanceData(0.0);
}

fn model_rhs(c: Coeffs, d: InstanceData, y: State, k: u32, stage: f32, inputs: Inputs, f_n: vec4<f32>) -> RhsOut {
    return quarter_car_rhs(c, y, k, stage, at_stage(inputs, stage), f_n.x);
}

fn recorded_normal_forces(c: Coeffs, y: State) -> vec4<f32> {
    return vec4<f32>(normal_force(c, y.hyd.z), 0.0, 0.0, 0.0);
}

fn out_of_bounds(c: Coeffs, y: State, obs: Obs) -> bool {
    return !(abs(y.car.x - y.car.z) <= 1.0 && abs(y.car.z - obs.z0) <= 1.0)
        || pressures_out_of_bounds(c, y.hyd.z, y.hyd.w);
}

// The sums record of quarter_car.rs, four slots a vec4: v0 = (count, accel², |accel| max,
// accel max), v1 = (accel min, z₀², z̈₀², ws²), v2 = (|ws| max, tyre², P_A − p_ref, P_A max),
// v3 = (friction power, hydraulic power, active samples, samples with the tyre load ≤ 0),
// v4 = (W_k-weighted accel², its fourth power, unused, unused).
struct Partial {
    v0: vec4<f32>,
    v1: vec4<f32>,
    v2: vec4<f32>,
    v3: vec4<f32>,
    v4: vec4<f32>,
}

fn accumulate(s: ptr<function, Partial>, c: Coeffs, y: State, obs: Obs, k: u32) {
    let a = obs.body_accel;
    let ws = y.car.x - y.car.z;
    let tyre = c.k_t * (y.car.z - obs.z0);
    (*s).v0 = vec4<f32>((*s).v0.x + 1.0, (*s).v0.y + a * a, max((*s).v0.z, abs(a)), max((*s).v0.w, a));
    (*s).v1 = vec4<f32>(min((*s).v1.x, a), (*s).v1.y + obs.z0 * obs.z0, (*s).v1.z + obs.z0_acc * obs.z0_acc, (*s).v1.w + ws * ws);
    (*s).v2 = vec4<f32>(max((*s).v2.x, abs(ws)), (*s).v2.y + tyre * tyre, (*s).v2.z + (y.hyd.z - c.p_ref), max((*s).v2.w, y.hyd.z));
    (*s).v3 = vec4<f32>(
        (*s).v3.x - obs.friction_force * (y.car.y - y.car.w),
        (*s).v3.y + y.hyd.w * obs.q1,
        (*s).v3.z + select(0.0, 1.0, obs.demand_active),
        (*s).v3.w + select(0.0, 1.0, c.wheel_load - tyre <= 0.0),
    );
    let a_w = wk_output(y.wk);
    let a_w2 = a_w * a_w;
    (*s).v4 += vec4<f32>(a_w2, a_w2 * a_w2, 0.0, 0.0);
}
