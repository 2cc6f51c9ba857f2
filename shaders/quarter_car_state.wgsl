// The state layout shared by the quarter car and the hydraulic drive alone (quarter_car.rs):
// car = (x₁, ẋ₁, x₂, ẋ₂), hyd = (z, ż, P_A, P_s), wk = the body acceleration's W_k filter
// (weighting.wgsl); sixteen words in the state buffer. The model's file says whether it has the
// filter (HAS_WK): the hydraulic drive alone has no body, and its filter words stay zero
// without costing a step anything.

const STATE_WORDS: u32 = 16u;

struct State {
    car: vec4<f32>,
    hyd: vec4<f32>,
    wk: Wk,
}

fn zero_state() -> State {
    return State(vec4<f32>(0.0), vec4<f32>(0.0), wk_zero());
}

fn load_state(at: u32) -> State {
    var wk = wk_zero();
    if HAS_WK {
        wk = wk_load(at + 8u);
    }
    return State(
        vec4<f32>(states[at], states[at + 1u], states[at + 2u], states[at + 3u]),
        vec4<f32>(states[at + 4u], states[at + 5u], states[at + 6u], states[at + 7u]),
        wk,
    );
}

fn store_state(at: u32, y: State) {
    states[at] = y.car.x;
    states[at + 1u] = y.car.y;
    states[at + 2u] = y.car.z;
    states[at + 3u] = y.car.w;
    states[at + 4u] = y.hyd.x;
    states[at + 5u] = y.hyd.y;
    states[at + 6u] = y.hyd.z;
    states[at + 7u] = y.hyd.w;
    if HAS_WK {
        wk_store(at + 8u, y.wk);
    }
}

// a + h·b
fn state_axpy(a: State, h: f32, b: State) -> State {
    var wk = wk_zero();
    if HAS_WK {
        wk = wk_axpy(a.wk, h, b.wk);
    }
    return State(a.car + h * b.car, a.hyd + h * b.hyd, wk);
}

// A state and its Kahan compensation.
struct Compensated {
    y: State,
    comp: State,
}

// y + incr with the car and the hydraulics compensated (kahan_total of driver.wgsl) and the
// filter not (wk_add says why; its compensation stays zero).
fn state_compensated_add(y: State, incr: State, comp: State, one: f32) -> Compensated {
    var wk = wk_zero();
    if HAS_WK {
        wk = wk_add(y.wk, incr.wk);
    }
    return Compensated(
        State(kahan_total(y.car, comp.car, incr.car, one), kahan_total(y.hyd, comp.hyd, incr.hyd, one), wk),
        State(kahan_comp(y.car, comp.car, incr.car, one), kahan_comp(y.hyd, comp.hyd, incr.hyd, one), wk_zero()),
    );
}

// h·a
fn state_scale(a: State, h: f32) -> State {
    var wk = wk_zero();
    if HAS_WK {
        wk = wk_scale(a.wk, h);
    }
    return State(h * a.car, h * a.hyd, wk);
}

fn state_finite(y: State) -> bool {
    return finite4(y.car) && finite4(y.hyd) && (!HAS_WK || wk_finite(y.wk));
}

// What the metrics need at a step boundary (twin of `Observables`).
struct Obs {
    body_accel: f32,
    z0: f32,
    z0_acc: f32,
    friction_force: f32,
    q1: f32,
    demand_active: bool,
    p_demand: f32,
}

struct RhsOut {
    dy: State,
    obs: Obs,
}

// The pressure bounds of the divergence test (pressures_out_of_bounds in quarter_car.rs).
fn pressures_out_of_bounds(c: Coeffs, p_a: f32, p_s: f32) -> bool {
    return !(p_a >= -c.p_c && p_a <= 10.0 * c.p_c && p_s >= -c.p_c && p_s <= 10.0 * c.p_c);
}
