// GPU-facing records. Each struct has a #[repr(C)] Rust twin with the same field order; a test
// checks sizes and member offsets with naga's layouter (tests/gpu_layout.rs).

// Per-instance coefficients: twin of `GpuCoeffs` (src/model/coeffs.rs), units there.
struct Coeffs {
    model: u32,
    control: u32,
    road: u32,
    supply: u32,
    demand: u32,
    road_seed: u32,
    k_start: u32,
    k_end: u32,
    input_wheel: u32,
    friction_mask: u32,
    rear_delay_steps: u32,
    m1: f32,
    m2: f32,
    k_s: f32,
    c: f32,
    k_t: f32,
    mu: f32,
    b: f32,
    delay_steps: f32,
    v_eps: f32,
    a_p: f32,
    q_p: f32,
    p_c: f32,
    k_rv: f32,
    bv_a: f32,
    bv_s: f32,
    orifice_k: f32,
    k_ls: f32,
    u: f32,
    pi_d: f32,
    p_t: f32,
    p_tr: f32,
    w_n: f32,
    xi_v: f32,
    road_amp: f32,
    road_cycles_per_step: f32,
    road_omega: f32,
    bump_h: f32,
    bump_cycles_per_step: f32,
    bump_omega: f32,
    noise_scale: f32,
    rand_wc: f32,
    rand_gain: f32,
    iso_a: f32,
    iso_b: f32,
    demand_mean: f32,
    demand_amp: f32,
    demand_cycles_per_step: f32,
    spool_mean: f32,
    spool_amp: f32,
    p_ref: f32,
}

// Running sums of the metrics window: twin of `GpuSums` (src/gpu/layout.rs) and of `Sums`
// (src/metrics.rs). Counts are integers so they stay exact past 2^24 samples.
struct Sums {
    count: u32,
    active_samples: u32,
    accel_sq: f32,
    accel_abs_max: f32,
    accel_max: f32,
    accel_min: f32,
    road_sq: f32,
    road_acc_sq: f32,
    ws_sq: f32,
    ws_abs_max: f32,
    tyre_sq: f32,
    pa_rel: f32,
    pa_max: f32,
    friction_power: f32,
    hydraulic_power: f32,
    pa_cos: f32,
    pa_sin: f32,
}

// The integrator state of one instance between dispatches: twin of `GpuState`.
// car = (x₁, ẋ₁, x₂, ẋ₂), hyd = (z, ż, P_A, P_s), road = (r₀, r₁); status 0 = running/ok,
// 1 = diverged at step `diverged_step`.
struct InstanceState {
    car: vec4<f32>,
    hyd: vec4<f32>,
    road: vec2<f32>,
    status: u32,
    diverged_step: u32,
}

// What one dispatch does: twin of `DispatchParams`. Bound with a dynamic offset, one per dispatch.
struct DispatchParams {
    k0: u32,
    n_steps: u32,
    n_instances: u32,
    ring_len: u32,
    dt: f32,
    row_width: u32,
    // Always 1.0. Multiplying by a value the shader compiler cannot see through keeps it from
    // folding the compensated update ((a + b) − a) − b to zero.
    one: f32,
    _pad1: u32,
}

// The state vector in registers (same order as the CPU's `State`).
struct State {
    car: vec4<f32>,
    hyd: vec4<f32>,
    road: vec2<f32>,
}

// What the metrics need at a step boundary (twin of `Observables`).
struct Observables {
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
    obs: Observables,
}

const PI: f32 = 3.14159265358979;
const MODEL_QUARTER_CAR: u32 = 0u;
const CONTROL_BALANCE: u32 = 1u;
const ROAD_SINE: u32 = 0u;
const ROAD_BUMP: u32 = 1u;
const ROAD_RANDOM: u32 = 2u;
const SUPPLY_PHYSICAL: u32 = 1u;
const DEMAND_PRESSURE: u32 = 0u;
