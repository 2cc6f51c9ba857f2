//! The phase of a periodic input (sine road, pressure or spool demand) as an exact integer:
//! cycles per step as a 64-bit binary fraction p, and the phase at step k as k·p modulo 2⁶⁴.
//! Integer arithmetic wraps the same way on every backend, so the phase never loses resolution
//! however long the run (an f32 `k + 0.5` loses the half step after 2²⁴ steps), both backends see
//! the same phase, and the sine's argument is always in [−π, π).

/// 2⁶⁴ as f64.
const TWO_64: f64 = 18_446_744_073_709_551_616.0;
/// 2⁻³² as f64.
const TWO_M32: f64 = 1.0 / 4_294_967_296.0;

/// Cycles per step `f·dt` (in [0, 1)) as a 64-bit fraction of a cycle.
pub fn cycles_per_step_fixed(cycles_per_step: f64) -> u64 {
    let frac = cycles_per_step - cycles_per_step.floor();
    let v = frac * TWO_64;
    if v >= TWO_64 {
        0
    } else {
        v as u64
    }
}

/// The phase word at stage offset `stage` (0, ½ or 1 step) of step k. RK4 has no other offset
/// (asserted in rk4.rs); any other `stage` reads as 0, the same fallback as `phase_word` in
/// road.wgsl and `grid_position` on both backends, so the two backends never disagree on it.
pub fn phase_word(p: u64, k: u64, stage: f64) -> u64 {
    let offset = if stage == 1.0 {
        p
    } else if stage == 0.5 {
        p >> 1
    } else {
        0
    };
    k.wrapping_mul(p).wrapping_add(offset)
}

/// A phase word as a signed fraction of a cycle in [−½, ½), from its high and low halves the
/// way the WGSL twin `phase_cycles` forms it.
pub fn phase_cycles(word: u64) -> f64 {
    let hi = (word >> 32) as u32 as i32 as f64;
    let lo = (word & 0xffff_ffff) as f64;
    (hi + lo * TWO_M32) * TWO_M32
}

/// sin(2π·phase) of an input with `p` cycles per step at stage `stage` of step k.
pub fn sin_at(p: u64, k: u64, stage: f64) -> f64 {
    (2.0 * std::f64::consts::PI * phase_cycles(phase_word(p, k, stage))).sin()
}

/// cos(2π·phase), as [`sin_at`].
pub fn cos_at(p: u64, k: u64, stage: f64) -> f64 {
    (2.0 * std::f64::consts::PI * phase_cycles(phase_word(p, k, stage))).cos()
}

/// The two 32-bit halves (high, low) of a fixed-point rate, for the GPU record.
pub fn split(p: u64) -> (u32, u32) {
    ((p >> 32) as u32, p as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_matches_the_real_product_and_stays_in_half_open_range() {
        let cps = 2.5 * 5e-5;
        let p = cycles_per_step_fixed(cps);
        for k in [0u64, 1, 7, 1000, 123_456_789, 4_000_000_000, 40_000_000_000] {
            for stage in [0.0, 0.5, 1.0] {
                let ph = phase_cycles(phase_word(p, k, stage));
                assert!((-0.5..0.5).contains(&ph), "{ph}");
                let exact = cps * (k as f64 + stage);
                let mut d = ph - (exact - exact.round());
                d -= d.round();
                // p carries cps to 2⁻⁶⁴ (f64 rounding of cps·2⁶⁴ to 53 bits: ≤ 2⁻⁵⁴ relative).
                assert!(
                    d.abs() < 1e-15 * (1.0 + k as f64 * cps),
                    "k {k} stage {stage}: {d}"
                );
            }
        }
    }

    #[test]
    fn a_stage_other_than_half_or_one_adds_nothing_and_the_product_wraps() {
        // The fallback of road.wgsl's phase_word: only 0.5 and 1.0 add an offset.
        let p = 0xdead_beef_0123_4567u64;
        for k in [0u64, 1, 12_345, u32::MAX as u64] {
            let at_start = k.wrapping_mul(p);
            for stage in [0.0, -0.0, 0.25, 0.75, 2.0, -1.0, f64::NAN] {
                assert_eq!(phase_word(p, k, stage), at_start, "k {k} stage {stage}");
            }
            assert_eq!(phase_word(p, k, 0.5), at_start.wrapping_add(p >> 1));
            assert_eq!(phase_word(p, k, 1.0), at_start.wrapping_add(p));
        }
        // Modulo 2⁶⁴ at the top: the largest rate and step the GPU's u32 step can hold.
        let (p, k) = (u64::MAX, u32::MAX as u64);
        assert_eq!(phase_word(p, k, 1.0), (k + 1).wrapping_neg());
        assert_eq!(phase_word(p, k, 0.5), (p >> 1).wrapping_sub(k));
    }

    #[test]
    fn sine_of_the_phase_is_the_sine_of_the_time() {
        let (f, dt) = (3.7, 2e-5);
        let p = cycles_per_step_fixed(f * dt);
        for k in [0u64, 3, 999, 50_000_000] {
            let t = k as f64 * dt;
            let want = (2.0 * std::f64::consts::PI * f * t).sin();
            assert!((sin_at(p, k, 0.0) - want).abs() < 1e-9 * (1.0 + t), "k {k}");
        }
    }
}
