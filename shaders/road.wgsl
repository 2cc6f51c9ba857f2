// Road and demand inputs, the counter-based white noise and the exact integer phase of periodic
// inputs (MODEL.md §4). Twin of src/model/road.rs and src/numerics/phase.rs: the same 32-bit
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

// One standard normal for (seed, stream, step) by Box–Muller.
fn white_noise(seed: u32, stream: u32, step: u32) -> f32 {
    let key = hash_u32(seed ^ hash_u32(stream + hash_u32(step)));
    let h1 = hash_u32(key ^ 0x68e31da4u);
    let h2 = hash_u32(key ^ 0xb5297a4du);
    let u1 = unit_uniform(h1);
    let u2 = unit_uniform(h2);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * PI * u2);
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

// The phase word as a signed fraction of a cycle in [−½, ½) (phase_cycles of phase.rs).
fn phase_cycles(w: vec2<u32>) -> f32 {
    let two_m32 = 2.3283064365386963e-10;
    return (f32(bitcast<i32>(w.x)) + f32(w.y) * two_m32) * two_m32;
}

// sin(2π·phase) of the sine road at stage `stage` of step k; the argument is in [−π, π).
fn road_sin(c: Coeffs, k: u32, stage: f32) -> f32 {
    return sin(2.0 * PI * phase_cycles(phase_word(c.road_phase_hi, c.road_phase_lo, k, stage)));
}

fn road_cos(c: Coeffs, k: u32, stage: f32) -> f32 {
    return cos(2.0 * PI * phase_cycles(phase_word(c.road_phase_hi, c.road_phase_lo, k, stage)));
}

fn demand_sin(c: Coeffs, k: u32, stage: f32) -> f32 {
    return sin(2.0 * PI * phase_cycles(phase_word(c.demand_phase_hi, c.demand_phase_lo, k, stage)));
}

fn demand_cos(c: Coeffs, k: u32, stage: f32) -> f32 {
    return cos(2.0 * PI * phase_cycles(phase_word(c.demand_phase_hi, c.demand_phase_lo, k, stage)));
}

// Steps since the bump started, formed in integers so that it is exact at any k (bump_steps_in).
fn bump_steps_in(c: Coeffs, k: u32, delay_steps: u32) -> f32 {
    return f32(i32(k) - i32(c.k_start) - i32(delay_steps));
}

// (z₀, z̈₀, ṙ₀, ṙ₁) at stage time t_k + stage·dt (road_input of road.rs).
fn road_input(c: Coeffs, k: u32, stage: f32, noise: f32, r0: f32, r1: f32) -> vec4<f32> {
    var out = vec4<f32>(0.0);
    if c.road == ROAD_SINE {
        let s = road_sin(c, k, stage);
        out.x = c.road_amp * s;
        out.y = -c.road_amp * c.road_omega * c.road_omega * s;
    } else if c.road == ROAD_BUMP {
        let steps_in = bump_steps_in(c, k, 0u) + stage;
        let phase = steps_in * c.bump_cycles_per_step;
        if phase >= 0.0 && phase <= 1.0 {
            let s = sin(PI * phase);
            out.x = c.bump_h * s * s;
            out.y = 2.0 * c.bump_h * c.bump_omega * c.bump_omega * cos(2.0 * PI * phase);
        }
    } else if c.road == ROAD_RANDOM {
        let w = noise * c.noise_scale;
        let acc = c.rand_wc * c.rand_wc * (c.rand_gain * w - r0) - sqrt(2.0) * c.rand_wc * r1;
        out = vec4<f32>(r0, acc, r1, acc);
    } else {
        let w = noise * c.noise_scale;
        out.x = r0;
        out.z = -c.iso_a * r0 + c.iso_b * w;
    }
    return out;
}

// mean + amplitude·sin(2π f t) for the hydraulic drive alone (demand_sine of road.rs).
fn demand_sine(c: Coeffs, mean: f32, amplitude: f32, k: u32, stage: f32) -> f32 {
    return mean + amplitude * demand_sin(c, k, stage);
}
