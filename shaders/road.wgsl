// Road and demand inputs, the counter-based white noise and the exact integer phase of periodic
// inputs (docs/model.md §4). Twin of src/model/road.rs and src/numerics/phase.rs: the same 32-bit
// integer hash and the same 64-bit fixed-point phase on every backend.

fn hash_u32(x_in: u32) -> u32 {
    var x = x_in;
    x ^= x >> 16u;
    x *= 0x7feb352du;
    x ^= x >> 15u;
    x *= 0x846ca68bu;
    x ^= x >> 16u;
    return x;
}

fn unit_uniform(h: u32) -> f32 {
    return (f32(h >> 8u) + 0.5) * (1.0 / 16777216.0);
}

// One standard normal for (seed, stream, step) by Box–Muller: −√(−2 ln u₁)·cos(2π(u₂ − ½)), the
// cosine's argument in [−π, π] (u₂ − ½ is exact).
fn white_noise(seed: u32, stream: u32, step: u32) -> f32 {
    let key = hash_u32(seed ^ hash_u32(stream + hash_u32(step)));
    let h1 = hash_u32(key ^ 0x68e31da4u);
    let h2 = hash_u32(key ^ 0xb5297a4du);
    let u1 = unit_uniform(h1);
    let u2 = unit_uniform(h2);
    return -sqrt(-2.0 * log(u1)) * cos_turns(u2 - 0.5);
}

// High word of the 64-bit product a·b, from 16-bit halves (WGSL has no 64-bit integers).
fn mul_hi(a: u32, b: u32) -> u32 {
    let a_lo = a & 0xffffu;
    let a_hi = a >> 16u;
    let b_lo = b & 0xffffu;
    let b_hi = b >> 16u;
    let lo_lo = a_lo * b_lo;
    let hi_lo = a_hi * b_lo;
    let lo_hi = a_lo * b_hi;
    let cross = (lo_lo >> 16u) + (hi_lo & 0xffffu) + lo_hi;
    return a_hi * b_hi + (hi_lo >> 16u) + (cross >> 16u);
}

// phase_word of phase.rs: (k + stage)·p modulo 2⁶⁴ as (high, low) words, p = (hi, lo) cycles
// per step as a 64-bit fraction; the half step adds p >> 1.
fn phase_word(hi: u32, lo: u32, k: u32, stage: f32) -> vec2<u32> {
    let w_lo = k * lo;
    let w_hi = k * hi + mul_hi(k, lo);
    var o = vec2<u32>(0u, 0u);
    if stage == 1.0 {
        o = vec2<u32>(hi, lo);
    } else if stage == 0.5 {
        o = vec2<u32>(hi >> 1u, (lo >> 1u) | (hi << 31u));
    }
    let s_lo = w_lo + o.y;
    let carry = select(0u, 1u, s_lo < w_lo);
    return vec2<u32>(w_hi + o.x + carry, s_lo);
}

// The phase word as a signed fraction of a cycle in [−½, ½] (phase_cycles of phase.rs; the f32
// sum rounds up to ½ from the word 0x7fffffc0_00000000).
fn phase_cycles(w: vec2<u32>) -> f32 {
    let two_m32 = 2.3283064365386963e-10;
    return (f32(bitcast<i32>(w.x)) + f32(w.y) * two_m32) * two_m32;
}

// sin(2π·phase) of the sine road at stage `stage` of step k; the argument is in [−π, π]
// (sin_turns).
fn road_sin(c: Coeffs, k: u32, stage: f32) -> f32 {
    return sin_turns(phase_cycles(phase_word(c.road_phase_hi, c.road_phase_lo, k, stage)));
}

fn road_cos(c: Coeffs, k: u32, stage: f32) -> f32 {
    return cos_turns(phase_cycles(phase_word(c.road_phase_hi, c.road_phase_lo, k, stage)));
}

fn demand_sin(c: Coeffs, k: u32, stage: f32) -> f32 {
    return sin_turns(phase_cycles(phase_word(c.demand_phase_hi, c.demand_phase_lo, k, stage)));
}

fn demand_cos(c: Coeffs, k: u32, stage: f32) -> f32 {
    return cos_turns(phase_cycles(phase_word(c.demand_phase_hi, c.demand_phase_lo, k, stage)));
}

// Steps since the bump started, formed in integers so that it is exact at any k (bump_steps_in).
fn bump_steps_in(c: Coeffs, k: u32, delay_steps: u32) -> f32 {
    return f32(i32(k) - i32(c.k_start) - i32(delay_steps));
}

// (z₀, z̈₀) at stage time t_k + stage·dt (road_input of road.rs); `sampled` is the step's sample
// there: the random or ISO road's (z₀, ż₀, z̈₀), or the sine road's sin(2π·phase) in x.
fn road_input(c: Coeffs, k: u32, stage: f32, sampled: vec3<f32>) -> vec2<f32> {
    var out = vec2<f32>(0.0);
    if c.road == ROAD_SINE {
        let s = sampled.x;
        out.x = c.road_amp * s;
        out.y = -c.road_amp * c.road_omega * c.road_omega * s;
    } else if c.road == ROAD_BUMP {
        let steps_in = bump_steps_in(c, k, 0u) + stage;
        let phase = steps_in * c.bump_cycles_per_step;
        // phase ∈ [0, 1]: sin(π·phase) as sin(2π·phase/2), cos(2π·phase) at the same angle in
        // [−½, ½] of a cycle.
        if phase >= 0.0 && phase <= 1.0 {
            let s = sin_turns(0.5 * phase);
            out.x = c.bump_h * s * s;
            out.y = 2.0 * c.bump_h * c.bump_omega * c.bump_omega * cos_turns(turns_centred(phase));
        }
    } else {
        out = vec2<f32>(sampled.x, sampled.z);
    }
    return out;
}

// mean + amplitude·sin(2π f t) for the hydraulic drive alone (demand_sine of road.rs).
fn demand_sine(c: Coeffs, mean: f32, amplitude: f32, k: u32, stage: f32) -> f32 {
    return mean + amplitude * demand_sin(c, k, stage);
}

// The random roads as functions of (seed, time) alone (random_road.rs): an exact recursion on a
// grid of their own, interpolated (cubic Hermite for `random`, linear for `iso8608`).

// One track's generator: grid interval j and the road state (z, ż) at both its ends.
struct Track {
    j: u32,
    a: vec2<f32>,
    b: vec2<f32>,
}

// A grid position: interval j and the fraction tau into it; before t = 0 when `before`.
struct GridPosition {
    j: u32,
    tau: f32,
    before: bool,
}

// Adds two 96-bit numbers (x, y, z words = integer, high, low), modulo 2⁹⁶.
fn add96(a: vec3<u32>, b: vec3<u32>) -> vec3<u32> {
    let lo = a.z + b.z;
    let c0 = select(0u, 1u, lo < a.z);
    let hi1 = a.y + b.y;
    let c1 = select(0u, 1u, hi1 < a.y);
    let hi = hi1 + c0;
    let c2 = select(0u, 1u, hi < hi1);
    return vec3<u32>(a.x + b.x + c1 + c2, hi, lo);
}

// grid_position of random_road.rs: (k + stage)·(dt/h) − lag in 32.64 fixed point, formed in
// integers so that it does not depend on how time was cut into steps.
fn grid_position(c: Coeffs, k: u32, stage: f32, lagged: bool) -> GridPosition {
    let rate = vec3<u32>(c.road_grid_int, c.road_grid_hi, c.road_grid_lo);
    // k·rate modulo 2⁹⁶ from 32 × 32 → 64-bit partial products.
    let p_lo = vec2<u32>(mul_hi(k, rate.z), k * rate.z);
    let p_hi = vec2<u32>(mul_hi(k, rate.y), k * rate.y);
    var pos = add96(vec3<u32>(k * rate.x + p_hi.x, p_hi.y, p_lo.y), vec3<u32>(0u, p_lo.x, 0u));
    if stage == 1.0 {
        pos = add96(pos, rate);
    } else if stage == 0.5 {
        pos = add96(pos, vec3<u32>(rate.x >> 1u, (rate.y >> 1u) | (rate.x << 31u), (rate.z >> 1u) | (rate.y << 31u)));
    }
    var before = false;
    if lagged {
        let lag = vec3<u32>(c.road_lag_int, c.road_lag_hi, c.road_lag_lo);
        // pos − lag, and whether it went below zero (a borrow out of the top word).
        let neg = vec3<u32>(~lag.x, ~lag.y, ~lag.z);
        let d = add96(add96(pos, neg), vec3<u32>(0u, 0u, 1u));
        before = pos.x < lag.x || (pos.x == lag.x && (pos.y < lag.y || (pos.y == lag.y && pos.z < lag.z)));
        pos = d;
    }
    return GridPosition(pos.x, f32(pos.y) * 2.3283064365386963e-10, before);
}

// x_{m+1} = Φ x_m + L n_m for the noise streams of `track`.
fn road_next(c: Coeffs, x: vec2<f32>, track: u32, m: u32) -> vec2<f32> {
    let n0 = white_noise(c.road_seed, 2u * track, m);
    let n1 = select(0.0, white_noise(c.road_seed, 2u * track + 1u, m), c.road == ROAD_RANDOM);
    return vec2<f32>(
        c.road_phi00 * x.x + c.road_phi01 * x.y + c.road_l00 * n0,
        c.road_phi10 * x.x + c.road_phi11 * x.y + c.road_l10 * n0 + c.road_l11 * n1,
    );
}

fn track_start(c: Coeffs, track: u32) -> Track {
    return Track(0u, vec2<f32>(0.0), road_next(c, vec2<f32>(0.0), track, 0u));
}

// The road (z, ż, z̈) at a grid position, advancing the generator to it where `may_advance`.
fn road_sample(c: Coeffs, g: ptr<function, Track>, track: u32, pos: GridPosition, may_advance: bool) -> vec3<f32> {
    if pos.before {
        return vec3<f32>(0.0);
    }
    if may_advance {
        road_advance(c, g, track, pos);
    }
    return road_between(c, (*g).a, (*g).b, pos.tau);
}

// Advances the generator to the interval of `pos` (not before t = 0). At most one interval from
// one stage sample to the next: the step is at most 2h (random_road::max_step, part of every
// instance's step limit). An `if`, not a loop: in the seven-DOF kernel on lavapipe a loop whose
// lanes advanced by different counts lost some lanes' advances.
fn road_advance(c: Coeffs, g: ptr<function, Track>, track: u32, pos: GridPosition) {
    var j = (*g).j;
    var a = (*g).a;
    var b = (*g).b;
    if !pos.before && j < pos.j {
        j += 1u;
        a = b;
        b = road_next(c, b, track, j);
    }
    *g = Track(j, a, b);
}

// The road at fraction t of the interval from grid point a to grid point b: cubic Hermite for
// `random`, linear for `iso8608` (between of random_road.rs).
fn road_between(c: Coeffs, a: vec2<f32>, b: vec2<f32>, t: f32) -> vec3<f32> {
    let h = c.road_h;
    let inv_h = c.road_inv_h;
    let za = a.x;
    let zb = b.x;
    if c.road == ROAD_ISO8608 {
        return vec3<f32>(za + t * (zb - za), (zb - za) * inv_h, 0.0);
    }
    let va = a.y;
    let vb = b.y;
    let t2 = t * t;
    let t3 = t2 * t;
    let z = (2.0 * t3 - 3.0 * t2 + 1.0) * za + (t3 - 2.0 * t2 + t) * h * va + (-2.0 * t3 + 3.0 * t2) * zb
        + (t3 - t2) * h * vb;
    let zd = ((6.0 * t2 - 6.0 * t) * za + (-6.0 * t2 + 6.0 * t) * zb) * inv_h + (3.0 * t2 - 4.0 * t + 1.0) * va
        + (3.0 * t2 - 2.0 * t) * vb;
    let zdd = (((12.0 * t - 6.0) * za + (-12.0 * t + 6.0) * zb) * inv_h + (6.0 * t - 4.0) * va + (6.0 * t - 2.0) * vb) * inv_h;
    return vec3<f32>(z, zd, zdd);
}

// One track's road at the three stage times of step k (0, ½, 1).
struct StageRoad {
    s0: vec3<f32>,
    sh: vec3<f32>,
    s1: vec3<f32>,
}

// The generator already holds stage 0's interval: it is stage 1's of the step before, the same
// integer position (random_road.rs tests this), so stage 0 never advances it. On an 8-wide CPU
// adapter an advance (two noise draws: most of a random road's cost) is paid by every lane
// whenever one lane takes it, so advances are what to save:
// - where every instance of the pipeline steps at most one grid interval (dt ≤ h,
//   ROAD_CROSSINGS_PER_STEP = 1, generated from the group's rates), one advance to stage 1's
//   interval serves both stages, and stage ½ reads whichever of the two intervals holds it;
// - else stages ½ and 1 may each advance once.
// Either way every sample is the same interpolation between the same grid points, bit for bit.
fn stage_samples(c: Coeffs, g: ptr<function, Track>, track: u32, k: u32, lagged: bool) -> StageRoad {
    let p0 = grid_position(c, k, 0.0, lagged);
    let ph = grid_position(c, k, 0.5, lagged);
    let p1 = grid_position(c, k, 1.0, lagged);
    let s0 = road_sample(c, g, track, p0, false);
    if ROAD_CROSSINGS_PER_STEP == 1u {
        let before = *g;
        road_advance(c, g, track, p1);
        // Stage ½ lies in the interval stage 0 started in or in stage 1's.
        let old = ph.j == before.j;
        var sh = road_between(c, select((*g).a, before.a, old), select((*g).b, before.b, old), ph.tau);
        sh = select(sh, vec3<f32>(0.0), ph.before);
        let s1 = road_sample(c, g, track, p1, false);
        return StageRoad(s0, sh, s1);
    }
    let sh = road_sample(c, g, track, ph, true);
    let s1 = road_sample(c, g, track, p1, true);
    return StageRoad(s0, sh, s1);
}

// The sample of a stage (0, ½ or 1).
fn at_stage(s: StageRoad, stage: f32) -> vec3<f32> {
    return select(select(s.sh, s.s0, stage == 0.0), s.s1, stage == 1.0);
}

// A Track in 6 words of the instance's road record: j as two exact 16-bit halves (a u32 bit
// pattern stored as an f32 would be a denormal for small j, which a device may flush to zero),
// then a and b.
fn load_track(at: u32) -> Track {
    let j = (u32(states[at]) << 16u) | u32(states[at + 1u]);
    return Track(j, vec2<f32>(states[at + 2u], states[at + 3u]), vec2<f32>(states[at + 4u], states[at + 5u]));
}

fn store_track(at: u32, g: Track) {
    states[at] = f32(g.j >> 16u);
    states[at + 1u] = f32(g.j & 0xffffu);
    states[at + 2u] = g.a.x;
    states[at + 3u] = g.a.y;
    states[at + 4u] = g.b.x;
    states[at + 5u] = g.b.y;
}
