// The batch driver, written once for every model (twin of src/engine/reference.rs): one
// invocation per instance, a bounded number of classical RK4 steps per dispatch with the time
// loop inside the kernel, the frictional-memory rings in global memory, the compensated state
// update, the metric sums and the divergence test. The model's module (quarter_car.wgsl,
// hydraulic_drive.wgsl, full_car.wgsl) supplies State, Obs, Partial and the functions
// load_state, store_state, zero_state, state_axpy, state_scale, state_finite, step_inputs,
// model_rhs, recorded_normal_forces, out_of_bounds and accumulate, InstanceData with
// load_instance_data (what model_rhs reads of the data buffer, loaded once per dispatch), and
// Roads (ROAD_WORDS words: the random roads' generators; load_roads(at, c, k0) may also set
// what a dispatch recomputes at its first step k0) with road_start, load_roads,
// store_roads and step_inputs, which advances them; the sums' empty_partial,
// fold_partial and init_sums and the RK4 tableau are generated from the Rust tables.
//
// Nothing here depends on how many instances share the batch or how the steps are cut into
// dispatches: the state's compensation and the sums (with their compensation) live in global
// memory between dispatches, and the sums are folded at absolute step multiples of SUM_BLOCK,
// which every dispatch boundary is.

@group(0) @binding(0) var<storage, read> coeffs: array<Coeffs>;
// Per instance (INSTANCE_WORDS): the state (STATE_WORDS), its Kahan compensation (STATE_WORDS),
// then the random roads' generators (ROAD_WORDS).
@group(0) @binding(1) var<storage, read_write> states: array<f32>;

const INSTANCE_WORDS: u32 = 2u * STATE_WORDS + ROAD_WORDS;
// Per instance: the sums record (N_SUM_VEC4 vec4), then their compensation.
@group(0) @binding(2) var<storage, read_write> sums: array<vec4<f32>>;
// Slot s of ring `which` of instance i at ring[(s · N_RINGS + which) · n_instances + i].
@group(0) @binding(3) var<storage, read_write> ring: array<f32>;
@group(0) @binding(4) var<uniform> dispatch: DispatchParams;
// The model's per-instance data (the full car's matrices).
@group(0) @binding(5) var<storage, read> data: array<f32>;
// Per instance: status (0 running or ok, 1 diverged) and the step it diverged at.
@group(0) @binding(6) var<storage, read_write> status: array<u32>;

override workgroup_size: u32 = 64u;

fn instance_index(gid: vec3<u32>) -> u32 {
    return gid.y * dispatch.row_width + gid.x;
}

// The ring slot that holds the sample of step k (ring_slot of friction.rs): k mod ring_len.
// Computed once per dispatch; inside the time loop slots move by ±1 or by a few steps from the
// current one, with a compare instead of an integer division (which 8-wide SIMD on a CPU
// adapter does lane by lane).
fn ring_slot(k: u32) -> u32 {
    return k % dispatch.ring_len;
}

// The slot of step j, from the slot of step k ≥ j, for k − j < ring_len.
fn slot_before(slot_k: u32, k: u32, j: u32) -> u32 {
    let s = i32(slot_k) - i32(k - j);
    return u32(select(s, s + i32(dispatch.ring_len), s < 0));
}

// The slot after slot s.
fn next_slot(s: u32) -> u32 {
    return select(s + 1u, 0u, s + 1u == dispatch.ring_len);
}

fn ring_at(i: u32, slot: u32, which: u32) -> u32 {
    return (slot * N_RINGS + which) * dispatch.n_instances + i;
}

// The recorded normal forces of step j (every ring, one lane each), 0 ≤ j ≤ k.
fn sample(i: u32, k: u32, slot_k: u32, j: u32) -> vec4<f32> {
    let s = slot_before(slot_k, k, j);
    if N_RINGS == 1u {
        return vec4<f32>(ring[ring_at(i, s, 0u)], 0.0, 0.0, 0.0);
    }
    return vec4<f32>(ring[ring_at(i, s, 0u)], ring[ring_at(i, s, 1u)], ring[ring_at(i, s, 2u)], ring[ring_at(i, s, 3u)]);
}

// Step j clamped to the samples that exist at step k: F_n(0) stands for every time before
// t = 0 (the ring starts filled with it) and the newest sample (step k) for every later one.
fn clamped_step(j: i32, k: u32) -> u32 {
    return u32(clamp(j, 0, i32(k)));
}

// The four samples every delayed query of step k falls between: steps m − 1 … m + 2 with
// m = k − ⌊T/dt⌋ (clamped), since the stages reach back T − stage·dt with stage ∈ [0, 1].
struct Window {
    a: vec4<f32>,
    b: vec4<f32>,
    c: vec4<f32>,
    d: vec4<f32>,
}

fn load_window(i: u32, k: u32, slot_k: u32, c: Coeffs) -> Window {
    if N_RINGS == 0u {
        return Window(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0));
    }
    let m = i32(k) - i32(c.delay_whole);
    return Window(
        sample(i, k, slot_k, clamped_step(m - 1, k)),
        sample(i, k, slot_k, clamped_step(m, k)),
        sample(i, k, slot_k, clamped_step(m + 1, k)),
        sample(i, k, slot_k, clamped_step(m + 2, k)),
    );
}

// The window of step k + 1 from that of step k, with one load (the newest sample it needs,
// m + 3, is at most k + 1 once ⌊T/dt⌋ ≥ 2: it was just recorded). For shorter delays the
// clamps move with k, and the window is loaded whole.
fn advance_window(w: Window, i: u32, k1: u32, slot_k1: u32, c: Coeffs) -> Window {
    if c.delay_whole < 2u {
        return load_window(i, k1, slot_k1, c);
    }
    let m1 = i32(k1) - i32(c.delay_whole);
    return Window(w.b, w.c, w.d, sample(i, k1, slot_k1, clamped_step(m1 + 2, k1)));
}

// F_n(t_k + stage·dt − T) of every ring (delayed_normal_force of friction.rs): linear
// interpolation between step samples, F_n(0) before t = 0, the newest sample (step k) for later
// queries. T/dt comes split into whole steps and a fraction so the fraction is exact in f32.
// The query lies between steps m + ⌊stage − frac⌋ and the one after, both in the window.
fn delayed_forces(w: Window, stage: f32, c: Coeffs) -> vec4<f32> {
    if N_RINGS == 0u {
        return vec4<f32>(0.0);
    }
    let offset = stage - c.delay_frac;
    let whole = floor(offset);
    let frac = offset - whole;
    // whole ∈ {−1, 0, 1}: the pair (a, b), (b, c) or (c, d).
    let h0 = select(select(w.a, w.b, whole >= 0.0), w.c, whole >= 1.0);
    let h1 = select(select(w.b, w.c, whole >= 0.0), w.d, whole >= 1.0);
    return h0 + (h1 - h0) * frac;
}

fn record_forces(i: u32, slot: u32, f: vec4<f32>) {
    if N_RINGS >= 1u {
        ring[ring_at(i, slot, 0u)] = f.x;
    }
    if N_RINGS == 4u {
        ring[ring_at(i, slot, 1u)] = f.y;
        ring[ring_at(i, slot, 2u)] = f.z;
        ring[ring_at(i, slot, 3u)] = f.w;
    }
}

// One Kahan step of a vec4 of sums (or states): returns (new total, new compensation); the true
// sum is total − compensation. `one` is the opaque 1.0 that keeps the compiler from folding it
// away. Where dt is small an f32 increment of a state can fall below half an ulp of it (a
// pressure of 5e7 Pa has an ulp of 4 Pa) and would be lost without it.
fn kahan_total(total: vec4<f32>, comp: vec4<f32>, v: vec4<f32>, one: f32) -> vec4<f32> {
    return total + (v - comp);
}

fn kahan_comp(total: vec4<f32>, comp: vec4<f32>, v: vec4<f32>, one: f32) -> vec4<f32> {
    let yc = v - comp;
    let t = total + yc;
    return (t * one - total) - yc;
}

// Max, min or compensated sum of a vec4 of the sums record, lane by lane (kind 0 sum, 1 max,
// 2 min), written back to global memory.
fn fold4(at: u32, v: vec4<f32>, kind: vec4<u32>) {
    let total = sums[at];
    let comp = sums[at + N_SUM_VEC4];
    let one = dispatch.one;
    let is_sum = kind == vec4<u32>(0u);
    let extreme = select(min(total, v), max(total, v), kind == vec4<u32>(1u));
    sums[at] = select(extreme, kahan_total(total, comp, v, one), is_sum);
    sums[at + N_SUM_VEC4] = select(comp, kahan_comp(total, comp, v, one), is_sum);
}

// Fills every ring slot with F_n(0) (docs/model.md §2.5: F_n(0) before t = 0), empties the sums and
// zeroes the state's compensation. One flat loop over the slots: on lavapipe a nested loop
// over rings × slots left slots unwritten once it passed ~8·10⁴ iterations.
@compute @workgroup_size(workgroup_size)
fn init(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = instance_index(gid);
    if i >= dispatch.n_instances {
        return;
    }
    let base = i * INSTANCE_WORDS;
    let c = specialise(coeffs[i]);
    let f0 = recorded_normal_forces(c, load_state(base));
    let n = dispatch.n_instances;
    for (var s = 0u; s < dispatch.ring_len * N_RINGS; s++) {
        let which = s % max(N_RINGS, 1u);
        let f = select(select(select(f0.x, f0.y, which == 1u), f0.z, which == 2u), f0.w, which == 3u);
        ring[s * n + i] = f;
    }
    store_state(base + STATE_WORDS, zero_state());
    store_roads(base + 2u * STATE_WORDS, road_start(c));
    init_sums(i * 2u * N_SUM_VEC4);
    status[2u * i] = 0u;
    status[2u * i + 1u] = 0u;
}

// Steps k0 .. k0 + n_steps (stopping at the instance's own k_end) of classical RK4.
@compute @workgroup_size(workgroup_size)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = instance_index(gid);
    if i >= dispatch.n_instances {
        return;
    }
    if status[2u * i] != 0u {
        return;
    }
    // What every instance of the batch shares is a constant of the pipeline (specialise).
    let c = specialise(coeffs[i]);
    let d = load_instance_data(i);
    let dt = dispatch.dt;
    let one = dispatch.one;
    let base = i * INSTANCE_WORDS;
    let sums_at = i * 2u * N_SUM_VEC4;
    var y = load_state(base);
    var comp = load_state(base + STATE_WORDS);
    var roads = load_roads(base + 2u * STATE_WORDS, c, dispatch.k0);
    var part = empty_partial();
    var diverged = false;
    var diverged_step = 0u;
    let k_stop = min(dispatch.k0 + dispatch.n_steps, c.k_end);
    var slot_k = ring_slot(dispatch.k0);
    var window = load_window(i, dispatch.k0, slot_k, c);
    // The steps run block by block (absolute step multiples of SUM_BLOCK), and the block's sums
    // are folded after its inner loop: inside the per-step loop the fold's condition is per
    // instance to the compiler (the loop can break per instance), so an 8-wide CPU adapter
    // executed the fold's 20 masked loads and stores lane by lane at every step.
    var k = dispatch.k0;
    while k < k_stop && !diverged {
        let block_end = min(k_stop, (k / SUM_BLOCK + 1u) * SUM_BLOCK);
        for (; k < block_end; k++) {
            if !state_finite(y) {
                diverged = true;
                diverged_step = k;
                break;
            }
            let inputs = step_inputs(c, k, &roads);
            // Stages 2 and 3 read the memory at the same time.
            let f_n0 = delayed_forces(window, 0.0, c);
            let f_nh = delayed_forces(window, RK4_C1, c);
            let f_n1 = delayed_forces(window, RK4_C3, c);
            let r1 = model_rhs(c, d, y, k, 0.0, inputs, f_n0);
            if out_of_bounds(c, y, r1.obs) {
                diverged = true;
                diverged_step = k;
                break;
            }
            if k >= c.k_start {
                accumulate(&part, c, y, r1.obs, k);
            }
            let k1 = r1.dy;
            let k2 = model_rhs(c, d, state_axpy(y, RK4_C1 * dt, k1), k, RK4_C1, inputs, f_nh).dy;
            let k3 = model_rhs(c, d, state_axpy(y, RK4_C2 * dt, k2), k, RK4_C2, inputs, f_nh).dy;
            let k4 = model_rhs(c, d, state_axpy(y, RK4_C3 * dt, k3), k, RK4_C3, inputs, f_n1).dy;
            let w1 = dt * RK4_B0;
            let w2 = dt * RK4_B1;
            let incr = state_axpy(state_axpy(state_axpy(state_scale(k1, w1), w2, k2), w2, k3), w1, k4);
            // Compensated (Kahan) update of the states that need it (state_compensated_add of
            // the model's file). The f64 reference needs no compensation.
            let sum = state_compensated_add(y, incr, comp, one);
            y = sum.y;
            comp = sum.comp;
            slot_k = next_slot(slot_k);
            record_forces(i, slot_k, recorded_normal_forces(c, y));
            if N_RINGS > 0u {
                window = advance_window(window, i, k + 1u, slot_k, c);
            }
        }
        if !diverged && (k % SUM_BLOCK) == 0u {
            fold_partial(sums_at, part);
            part = empty_partial();
        }
    }
    // The rest of a block is folded where the instance ends or diverges; a dispatch that ends
    // on a block boundary has folded already (an extra fold of an empty block would move the
    // compensation between total and remainder and so depend on where dispatches are cut).
    if k_stop > dispatch.k0 && ((k_stop % SUM_BLOCK) != 0u || diverged) {
        fold_partial(sums_at, part);
    }
    store_state(base, y);
    store_state(base + STATE_WORDS, comp);
    store_roads(base + 2u * STATE_WORDS, roads);
    if diverged {
        status[2u * i] = 1u;
        status[2u * i + 1u] = diverged_step;
    }
}
