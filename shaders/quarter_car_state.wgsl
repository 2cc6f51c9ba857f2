// The state layout shared by the quarter car and the hydraulic drive alone (quarter_car.rs):
// car = (x₁, ẋ₁, x₂, ẋ₂), hyd = (z, ż, P_A, P_s); eight words in the state buffer.

const STATE_WORDS: u32 = 8u;

struct State {
    car: vec4<f32>,
    hyd: vec4<f32>,
}

fn zero_state() -> State {
    return State(vec4<f32>(0.0), vec4<f32>(0.0));
}

fn load_state(at: u32) -> State {
    return State(
        vec4<f32>(states[at], states[at + 1u], states[at + 2u], states[at + 3u]),
        vec4<f32>(states[at + 4u], states[at + 5u], states[at + 6u], states[at + 7u]),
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
}

// a + h·b
fn state_axpy(a: State, h: f32, b: State) -> State {
    return State(a.car + h * b.car, a.hyd + h * b.hyd);
}

// h·a
fn state_scale(a: State, h: f32) -> State {
    return State(h * a.car, h * a.hyd);
}

fn state_finite(y: State) -> bool {
    return finite4(y.car) && finite4(y.hyd);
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
