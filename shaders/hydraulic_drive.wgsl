// The hydraulic drive alone, actuator blocked (Figs. 7–12): the model functions the driver
// composes (twin of src/model/hydraulic_drive.rs). Nothing is delayed, so there is no ring.

// No body, so no comfort filter (quarter_car_state.wgsl).
const HAS_WK: bool = false;

const N_RINGS: u32 = 0u;

fn hydraulic_drive_rhs(c: Coeffs, y: State, k: u32, stage: f32) -> RhsOut {
    var dy = zero_state();
    var p_demand = 0.0;
    var z_cmd: f32;
    if c.demand == DEMAND_PRESSURE {
        p_demand = demand_sine(c, c.demand_mean, c.demand_amp, k, stage);
        z_cmd = valve_command(c, p_demand, y.hyd.w);
    } else {
        z_cmd = demand_sine(c, c.spool_mean, c.spool_amp, k, stage);
    }
    let rates = hydraulic_rates(c, y.hyd.x, y.hyd.z, y.hyd.w);
    dy.hyd = vec4<f32>(y.hyd.y, spool_accel(c, z_cmd, y.hyd.x, y.hyd.y), rates.x, rates.y);
    let obs = Obs(0.0, 0.0, 0.0, 0.0, rates.z, false, p_demand);
    return RhsOut(dy, obs);
}

// No road.
const ROAD_WORDS: u32 = 0u;

struct Roads {
    unused: f32,
}

fn road_start(c: Coeffs) -> Roads {
    return Roads(0.0);
}

fn load_roads(at: u32, c: Coeffs, k: u32) -> Roads {
    return Roads(0.0);
}

fn store_roads(at: u32, r: Roads) {}

alias Inputs = f32;

fn step_inputs(c: Coeffs, k: u32, roads: ptr<function, Roads>) -> Inputs {
    return 0.0;
}

// The drive reads nothing of the data buffer.
struct InstanceData {
    unused: f32,
}

fn load_instance_data(i: u32) -> InstanceData {
    return InstanceData(0.0);
}

fn model_rhs(c: Coeffs, d: InstanceData, y: State, k: u32, stage: f32, inputs: Inputs, f_n: vec4<f32>) -> RhsOut {
    return hydraulic_drive_rhs(c, y, k, stage);
}

fn recorded_normal_forces(c: Coeffs, y: State) -> vec4<f32> {
    return vec4<f32>(0.0);
}

fn out_of_bounds(c: Coeffs, y: State, obs: Obs) -> bool {
    return pressures_out_of_bounds(c, y.hyd.z, y.hyd.w);
}

// The sums record of hydraulic_drive.rs: v0 = (count, P_A − p_ref, P_A max, hydraulic power),
// v1 = ((P_A − p_ref) cos, (P_A − p_ref) sin of the demand phase, unused, unused).
struct Partial {
    v0: vec4<f32>,
    v1: vec4<f32>,
}

fn accumulate(s: ptr<function, Partial>, c: Coeffs, y: State, obs: Obs, k: u32) {
    let pa_rel = y.hyd.z - c.p_ref;
    (*s).v0 = vec4<f32>((*s).v0.x + 1.0, (*s).v0.y + pa_rel, max((*s).v0.z, y.hyd.z), (*s).v0.w + y.hyd.w * obs.q1);
    (*s).v1 = vec4<f32>((*s).v1.x + pa_rel * demand_cos(c, k, 0.0), (*s).v1.y + pa_rel * demand_sin(c, k, 0.0), 0.0, 0.0);
}
