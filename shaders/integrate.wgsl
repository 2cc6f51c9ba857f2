// The batch integrator: one invocation per instance, a bounded number of RK4 steps per dispatch
// with the time loop inside the kernel, state and stages in registers, the frictional-memory
// ring in global memory (structure of arrays), metric sums reduced in registers and merged into
// global memory once per dispatch. Twin of src/reference.rs and src/metrics.rs.

@group(0) @binding(0) var<storage, read> coeffs: array<Coeffs>;
@group(0) @binding(1) var<storage, read_write> states: array<InstanceState>;
@group(0) @binding(2) var<storage, read_write> sums: array<Sums>;
@group(0) @binding(3) var<storage, read_write> ring: array<f32>;
@group(0) @binding(4) var<uniform> dispatch: DispatchParams;

override workgroup_size: u32 = 64u;

const BIG: f32 = 3.0e38;

fn empty_sums() -> Sums {
    return Sums(0u, 0u, 0.0, 0.0, -BIG, BIG, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -BIG, 0.0, 0.0, 0.0, 0.0);
}

// Sums::accumulate: the sample at step k.
fn accumulate(s: ptr<function, Sums>, c: Coeffs, y: State, obs: Observables, k: u32) {
    let a = obs.body_accel;
    let ws = y.car.x - y.car.z;
    let tyre = c.k_t * (y.car.z - obs.z0);
    let pa_rel = y.hyd.z - c.p_ref;
    let phase = 2.0 * PI * input_phase(c.demand_cycles_per_step, k, 0.0);
    (*s).count += 1u;
    (*s).accel_sq += a * a;
    (*s).accel_abs_max = max((*s).accel_abs_max, abs(a));
    (*s).accel_max = max((*s).accel_max, a);
    (*s).accel_min = min((*s).accel_min, a);
    (*s).road_sq += obs.z0 * obs.z0;
    (*s).road_acc_sq += obs.z0_acc * obs.z0_acc;
    (*s).ws_sq += ws * ws;
    (*s).ws_abs_max = max((*s).ws_abs_max, abs(ws));
    (*s).tyre_sq += tyre * tyre;
    (*s).pa_rel += pa_rel;
    (*s).pa_max = max((*s).pa_max, y.hyd.z);
    (*s).friction_power += -obs.friction_force * (y.car.y - y.car.w);
    (*s).hydraulic_power += y.hyd.w * obs.q1;
    (*s).active_samples += select(0u, 1u, obs.demand_active);
    (*s).pa_cos += pa_rel * cos(phase);
    (*s).pa_sin += pa_rel * sin(phase);
}

// Sums::merge: adds this dispatch's partial sums to the instance's running sums.
fn merge(a: Sums, b: Sums) -> Sums {
    var m = a;
    m.count += b.count;
    m.active_samples += b.active_samples;
    m.accel_sq += b.accel_sq;
    m.accel_abs_max = max(a.accel_abs_max, b.accel_abs_max);
    m.accel_max = max(a.accel_max, b.accel_max);
    m.accel_min = min(a.accel_min, b.accel_min);
    m.road_sq += b.road_sq;
    m.road_acc_sq += b.road_acc_sq;
    m.ws_sq += b.ws_sq;
    m.ws_abs_max = max(a.ws_abs_max, b.ws_abs_max);
    m.tyre_sq += b.tyre_sq;
    m.pa_rel += b.pa_rel;
    m.pa_max = max(a.pa_max, b.pa_max);
    m.friction_power += b.friction_power;
    m.hydraulic_power += b.hydraulic_power;
    m.pa_cos += b.pa_cos;
    m.pa_sin += b.pa_sin;
    return m;
}

// The run-time divergence test of MODEL.md §3 (is_diverged in src/reference.rs). WGSL has no
// isnan: every comparison is written so that NaN fails it.
fn is_diverged(c: Coeffs, y: State, z0: f32) -> bool {
    let finite = all(abs(y.car) <= vec4<f32>(BIG)) && all(abs(y.hyd) <= vec4<f32>(BIG))
        && all(abs(y.road) <= vec2<f32>(BIG));
    let in_bounds = abs(y.car.x - y.car.z) <= 1.0 && abs(y.car.z - z0) <= 1.0
        && y.hyd.z >= -c.p_c && y.hyd.z <= 10.0 * c.p_c
        && y.hyd.w >= -c.p_c && y.hyd.w <= 10.0 * c.p_c;
    return !(finite && in_bounds);
}

fn axpy(y: State, h: f32, d: State) -> State {
    return State(y.car + h * d.car, y.hyd + h * d.hyd, y.road + h * d.road);
}

fn instance_index(gid: vec3<u32>) -> u32 {
    return gid.y * dispatch.row_width + gid.x;
}

// Fills every ring slot of every instance with F_n(0) (MODEL.md §2.5: F_n(0) before t = 0).
@compute @workgroup_size(workgroup_size)
fn init_ring(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = instance_index(gid);
    if i >= dispatch.n_instances {
        return;
    }
    let st = states[i];
    let f0 = normal_force(coeffs[i], st.hyd.z);
    for (var s = 0u; s < dispatch.ring_len; s++) {
        ring[s * dispatch.n_instances + i] = f0;
    }
    sums[i] = empty_sums();
}

// Steps k0 .. k0 + n_steps (stopping at the instance's own k_end) of classical RK4.
@compute @workgroup_size(workgroup_size)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = instance_index(gid);
    if i >= dispatch.n_instances {
        return;
    }
    var st = states[i];
    if st.status != 0u {
        return;
    }
    let c = coeffs[i];
    let dt = dispatch.dt;
    let noisy = c.model == MODEL_QUARTER_CAR && c.road >= ROAD_RANDOM;
    var y = State(st.car, st.hyd, st.road);
    var s = empty_sums();
    var comp = State(vec4<f32>(0.0), vec4<f32>(0.0), vec2<f32>(0.0));
    let k_stop = min(dispatch.k0 + dispatch.n_steps, c.k_end);
    for (var k = dispatch.k0; k < k_stop; k++) {
        // One standard normal per step, held over all four stages.
        let noise = select(0.0, white_noise(c.road_seed, 0u, k), noisy);
        // RK4 stage offsets 0, ½, ½, 1: stages 2 and 3 read the history at the same time.
        let f_n0 = delayed_normal_force(i, k, 0.0, c.delay_steps);
        let f_nh = delayed_normal_force(i, k, 0.5, c.delay_steps);
        let f_n1 = delayed_normal_force(i, k, 1.0, c.delay_steps);
        let r1 = rhs(c, y, k, 0.0, noise, f_n0);
        if is_diverged(c, y, r1.obs.z0) {
            st.status = 1u;
            st.diverged_step = k;
            break;
        }
        if k >= c.k_start {
            accumulate(&s, c, y, r1.obs, k);
        }
        let k1 = r1.dy;
        let k2 = rhs(c, axpy(y, 0.5 * dt, k1), k, 0.5, noise, f_nh).dy;
        let k3 = rhs(c, axpy(y, 0.5 * dt, k2), k, 0.5, noise, f_nh).dy;
        let k4 = rhs(c, axpy(y, dt, k3), k, 1.0, noise, f_n1).dy;
        let w1 = dt * (1.0 / 6.0);
        let w2 = dt * (1.0 / 3.0);
        let incr = State(
            w1 * k1.car + w2 * k2.car + w2 * k3.car + w1 * k4.car,
            w1 * k1.hyd + w2 * k2.hyd + w2 * k3.hyd + w1 * k4.hyd,
            w1 * k1.road + w2 * k2.road + w2 * k3.road + w1 * k4.road,
        );
        // Compensated (Kahan) update: where dt is small an f32 increment can fall below half an
        // ulp of the state (a pressure of 5e7 Pa has an ulp of 4 Pa) and would be lost, so the
        // state would stagnate. The f64 reference needs no compensation.
        let yc = State(incr.car - comp.car, incr.hyd - comp.hyd, incr.road - comp.road);
        let t = State(y.car + yc.car, y.hyd + yc.hyd, y.road + yc.road);
        let one = dispatch.one;
        comp = State((t.car * one - y.car) - yc.car, (t.hyd * one - y.hyd) - yc.hyd, (t.road * one - y.road) - yc.road);
        y = t;
        ring[((k + 1u) % dispatch.ring_len) * dispatch.n_instances + i] = recorded_normal_force(c, y);
    }
    st.car = y.car;
    st.hyd = y.hyd;
    st.road = y.road;
    states[i] = st;
    sums[i] = merge(sums[i], s);
}
