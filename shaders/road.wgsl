// Road and demand inputs and the counter-based white noise (MODEL.md §4). Twin of
// src/model/road.rs: the same 32-bit integer hash on every backend.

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

// Fractional part of cycles_per_step·(k + stage): the phase of a periodic input in cycles.
fn input_phase(cycles_per_step: f32, k: u32, stage: f32) -> f32 {
    let cycles = cycles_per_step * (f32(k) + stage);
    return cycles - floor(cycles);
}

// (z₀, z̈₀, ṙ₀, ṙ₁) at stage time t_k + stage·dt.
fn road_input(c: Coeffs, k: u32, stage: f32, noise: f32, r0: f32, r1: f32) -> vec4<f32> {
    var out = vec4<f32>(0.0);
    if c.road == ROAD_SINE {
        let s = sin(2.0 * PI * input_phase(c.road_cycles_per_step, k, stage));
        out.x = c.road_amp * s;
        out.y = -c.road_amp * c.road_omega * c.road_omega * s;
    } else if c.road == ROAD_BUMP {
        let steps_in = (f32(k) - f32(c.k_start)) + stage;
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

// mean + amplitude·sin(2π f t) for the hydraulic drive alone.
fn demand_sine(mean: f32, amplitude: f32, cycles_per_step: f32, k: u32, stage: f32) -> f32 {
    return mean + amplitude * sin(2.0 * PI * input_phase(cycles_per_step, k, stage));
}
