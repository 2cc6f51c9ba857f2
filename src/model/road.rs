//! Road and demand inputs (docs/model.md §4) and the counter-based white noise that drives the random
//! roads (random_road.rs). The noise is integer arithmetic on 32-bit words, identical on every backend.

use super::coeffs::{Coeffs, Road};
use crate::numerics::phase;

/// 32-bit integer hash (the "lowbias32" finaliser by C. Wellons): full avalanche, cheap in WGSL.
pub fn hash_u32(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// A uniform in (0, 1) from the top 24 bits of a hash (exact in f32 as in f64).
pub fn unit_uniform(h: u32) -> f64 {
    ((h >> 8) as f64 + 0.5) * (1.0 / 16_777_216.0)
}

/// One standard normal sample for (seed, stream, step) by Box–Muller, written
/// −√(−2 ln u₁)·cos(2π(u₂ − ½)) (= √(−2 ln u₁)·cos(2πu₂)) so that the cosine's argument is in
/// [−π, π], where WGSL bounds its error; u₂ − ½ is exact (u₂ is a multiple of 2⁻²⁵). `stream` tells apart
/// independent road tracks (one for the quarter car). Instances with the same seed share a road
/// realisation, so designs compare damper settings on the same road (common random numbers).
pub fn white_noise(seed: u32, stream: u32, step: u32) -> f64 {
    let key = hash_u32(seed ^ hash_u32(stream.wrapping_add(hash_u32(step))));
    let h1 = hash_u32(key ^ 0x68e3_1da4);
    let h2 = hash_u32(key ^ 0xb529_7a4d);
    let u1 = unit_uniform(h1);
    let u2 = unit_uniform(h2);
    -(-2.0 * u1.ln()).sqrt() * phase::cos_turns(u2 - 0.5)
}

/// The sine road's rate in fixed point (cycles per step as a 64-bit fraction).
pub fn road_phase_rate(c: &Coeffs) -> u64 {
    ((c.road_phase_hi as u64) << 32) | c.road_phase_lo as u64
}

/// The demand's rate in fixed point.
pub fn demand_phase_rate(c: &Coeffs) -> u64 {
    ((c.demand_phase_hi as u64) << 32) | c.demand_phase_lo as u64
}

/// cos(2π f_demand t_k) at step boundary k (the Fourier sums of the hydraulic drive).
pub fn demand_phase_cos(c: &Coeffs, k: u64) -> f64 {
    phase::cos_at(demand_phase_rate(c), k, 0.0)
}

/// sin(2π f_demand t_k) at step boundary k.
pub fn demand_phase_sin(c: &Coeffs, k: u64) -> f64 {
    phase::sin_at(demand_phase_rate(c), k, 0.0)
}

/// Steps since the bump started (the window's first step, plus `delay_steps` for a rear wheel),
/// formed in integers so that it is exact at any k.
pub fn bump_steps_in(c: &Coeffs, k: u64, delay_steps: u64) -> f64 {
    (k as i64 - c.k_start as i64 - delay_steps as i64) as f64
}

/// Road displacement z₀ and its acceleration z̈₀.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoadSample {
    pub z0: f64,
    pub z0_acc: f64,
}

/// Road input at stage time t_k + stage·dt (docs/model.md §4). `random` is the random or ISO road's
/// (z₀, ż₀, z̈₀) at that time (random_road.rs).
pub fn road_input(c: &Coeffs, k: u64, stage: f64, random: &[f64; 3]) -> RoadSample {
    let mut out = RoadSample::default();
    if c.road == Road::Sine as u32 {
        let s = phase::sin_at(road_phase_rate(c), k, stage);
        out.z0 = c.road_amp * s;
        out.z0_acc = -c.road_amp * c.road_omega * c.road_omega * s;
    } else if c.road == Road::Bump as u32 {
        // z₀ = h sin²(π f (t − t_b)) over one bump length 1/f from t_b = the window start. The
        // phase is in [0, 1]: sin(π·phase) is sin(2π·phase/2), cos(2π·phase) is taken at the
        // same angle in [−½, ½] of a cycle.
        let steps_in = bump_steps_in(c, k, 0) + stage;
        let phase = steps_in * c.bump_cycles_per_step;
        if (0.0..=1.0).contains(&phase) {
            let s = phase::sin_turns(0.5 * phase);
            out.z0 = c.bump_h * s * s;
            out.z0_acc = 2.0
                * c.bump_h
                * c.bump_omega
                * c.bump_omega
                * phase::cos_turns(phase::turns_centred(phase));
        }
    } else {
        out.z0 = random[0];
        out.z0_acc = random[2];
    }
    out
}

/// Sinusoidal demand of the hydraulic drive alone: mean + amplitude·sin(2π f t).
pub fn demand_sine(c: &Coeffs, mean: f64, amplitude: f64, k: u64, stage: f64) -> f64 {
    mean + amplitude * phase::sin_at(demand_phase_rate(c), k, stage)
}
