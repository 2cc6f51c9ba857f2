//! The phase of a periodic input (sine road, pressure or spool demand) as an exact integer:
//! cycles per step as a 64-bit binary fraction p, and the phase at step k as k·p modulo 2⁶⁴.
//! Integer arithmetic wraps the same way on every backend, so the phase never loses resolution
//! however long the run (an f32 `k + 0.5` loses the half step after 2²⁴ steps), both backends see
//! the same phase, and the sine's argument is always in [−π, π] ([`sin_turns`]).
//!
//! Every sine and cosine of the model goes through [`sin_turns`] and [`cos_turns`], twins of the
//! WGSL functions of the same names (types.wgsl): WGSL bounds the error of `sin` and `cos` only
//! for arguments in [−π, π], so each caller hands them a fraction of a cycle in [−½, ½].

use std::f64::consts::PI;

/// 2⁶⁴ as f64.
const TWO_64: f64 = 18_446_744_073_709_551_616.0;
/// 2⁻³² as f64.
const TWO_M32: f64 = 1.0 / 4_294_967_296.0;

/// The largest f32 not above π (3.1415925…, bits 0x40490fda): the f32 nearest π, 3.1415927…, lies
/// above it.
pub const PI_INSIDE_F32: f32 = f32::from_bits(0x4049_0fda);

/// sin(2π·x) for a fraction of a cycle x ∈ [−½, ½], its argument clamped to [−π, π]. In f64 the
/// clamp never acts (2π·½ rounds to the f64 π, below π); the WGSL twin clamps to
/// [`PI_INSIDE_F32`], since 2π·½ in f32 rounds to 3.1415927, above π.
pub fn sin_turns(x: f64) -> f64 {
    (2.0 * PI * x).clamp(-PI, PI).sin()
}

/// cos(2π·x), as [`sin_turns`].
pub fn cos_turns(x: f64) -> f64 {
    (2.0 * PI * x).clamp(-PI, PI).cos()
}

/// A fraction of a cycle x ∈ [0, 1] as the same angle in [−½, ½]: x − 1 above ½ (exact, by
/// Sterbenz's lemma), x otherwise.
pub fn turns_centred(x: f64) -> f64 {
    if x > 0.5 {
        x - 1.0
    } else {
        x
    }
}

/// The bound of [`sin_turns`]'s argument as a WGSL constant, prepended to every module.
pub fn wgsl_constants() -> String {
    format!("const PI_INSIDE: f32 = {PI_INSIDE_F32:?};\n")
}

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

/// A phase word as a signed fraction of a cycle in [−½, ½], from its high and low halves the
/// way the WGSL twin `phase_cycles` forms it. Exactly ½ where the word lies within half an ulp
/// of it and the sum rounds up (f64: from 2⁶³ − 2⁹; f32: from 2⁶³ − 2³⁸).
pub fn phase_cycles(word: u64) -> f64 {
    let hi = (word >> 32) as u32 as i32 as f64;
    let lo = (word & 0xffff_ffff) as f64;
    (hi + lo * TWO_M32) * TWO_M32
}

/// sin(2π·phase) of an input with `p` cycles per step at stage `stage` of step k.
pub fn sin_at(p: u64, k: u64, stage: f64) -> f64 {
    sin_turns(phase_cycles(phase_word(p, k, stage)))
}

/// cos(2π·phase), as [`sin_at`].
pub fn cos_at(p: u64, k: u64, stage: f64) -> f64 {
    cos_turns(phase_cycles(phase_word(p, k, stage)))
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
    fn the_phase_reaches_plus_half_and_its_angle_stays_in_minus_pi_to_pi() {
        // The comment once said [−½, ½): the top words round up to ½ exactly, in f64 and in f32.
        assert_eq!(phase_cycles(u64::MAX >> 1), 0.5);
        assert_eq!(phase_cycles(1 << 63), -0.5);
        assert_eq!(phase_cycles((1 << 63) - (1 << 9)), 0.5);
        assert!(phase_cycles((1 << 63) - (1 << 9) - 1) < 0.5);
        // The WGSL phase_cycles in f32: f32(hi) is 2³¹ from hi = 2³¹ − 64 (a tie, to even).
        let f32_cycles = |hi: u32| (hi as i32 as f32 + 0.0f32) * (TWO_M32 as f32);
        assert_eq!(f32_cycles(0x7fff_ffc0), 0.5);
        assert!(f32_cycles(0x7fff_ffbf) < 0.5);
        // Where 2π·x leaves [−π, π] in f32 and not in f64.
        let half = std::hint::black_box(0.5);
        assert!((2.0 * std::f32::consts::PI * half as f32) as f64 > PI);
        assert!(2.0 * PI * half <= PI);
        assert!((PI_INSIDE_F32 as f64) < PI);
        assert!(f32::from_bits(PI_INSIDE_F32.to_bits() + 1) as f64 > PI);
        // The f64 clamp never acts: sin_turns is the plain sin(2πx) on the whole range.
        for i in -1000..=1000 {
            for x in [
                i as f64 / 2000.0,
                (i as f64 / 2000.0).next_down(),
                0.5,
                -0.5,
            ] {
                let x = x.clamp(-0.5, 0.5);
                assert_eq!(
                    sin_turns(x).to_bits(),
                    (2.0 * PI * x).sin().to_bits(),
                    "{x}"
                );
                assert_eq!(
                    cos_turns(x).to_bits(),
                    (2.0 * PI * x).cos().to_bits(),
                    "{x}"
                );
            }
        }
    }

    #[test]
    fn centred_turns_are_the_same_angle_exactly() {
        for i in 0..=4096 {
            let x = i as f64 / 4096.0;
            for x in [x, x.next_up().min(1.0), x.next_down().max(0.0)] {
                let r = turns_centred(x);
                assert!((-0.5..=0.5).contains(&r), "{x}: {r}");
                // Exact: adding the cycle back gives x bit for bit.
                let back = if x > 0.5 { r + 1.0 } else { r };
                assert_eq!(back.to_bits(), x.to_bits(), "{x}");
                assert!((cos_turns(r) - (2.0 * PI * x).cos()).abs() < 1e-15, "{x}");
                assert!((sin_turns(r) - (2.0 * PI * x).sin()).abs() < 1e-15, "{x}");
            }
        }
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
