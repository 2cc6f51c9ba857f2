//! The ISO 2631-1 frequency weighting W_k (vertical whole-body vibration) as an analogue filter
//! appended to a model's state, started at rest at t = 0 like the car, and integrated by the
//! same RK4 steps (docs/model.md §5). Twin of `shaders/weighting.wgsl`.
//!
//! ISO 2631-1:1997, Annex A (the parameters of the weightings' transfer functions), W_k:
//! H(s) = H_h · H_l · H_t · H_s with
//! - band limiting, high pass: H_h = s² / (s² + ω₁s/Q₁ + ω₁²), f₁ = 0.4 Hz, Q₁ = 1/√2;
//! - band limiting, low pass: H_l = ω₂² / (s² + ω₂s/Q₂ + ω₂²), f₂ = 100 Hz, Q₂ = 1/√2;
//! - acceleration–velocity transition: H_t = (1 + s/ω₃) / (1 + s/(Q₄ω₄) + s²/ω₄²),
//!   f₃ = f₄ = 12.5 Hz, Q₄ = 0.63;
//! - upward step: H_s = (1 + s/(Q₅ω₅) + s²/ω₅²) / (1 + s/(Q₆ω₆) + s²/ω₆²) · ω₅²/ω₆²,
//!   f₅ = 2.37 Hz, Q₅ = 0.91, f₆ = 3.35 Hz, Q₆ = 0.91
//!
//! (ω = 2πf; the overall gain K of W_k is 1). Realised as a cascade of the four second-order
//! sections, each in scaled coordinates p = ω²x, q = ωẋ of its denominator's state x (ẍ +
//! (ω/Q)ẋ + ω²x = input), so that all eight states are of the size of the acceleration itself:
//! ṗ = ωq, q̇ = ω(u − q/Q − p). The filter is strictly proper (the low pass), so the weighted
//! acceleration at a step boundary is a function of the filter's state alone.

use super::Mode;
use std::f64::consts::{PI, SQRT_2};

/// States of one W_k filter: (p, q) of the four sections, as p₁…p₄ then q₁…q₄.
pub const WK_STATES: usize = 8;

/// f₁ … f₆ [Hz] and Q₄, Q₅, Q₆ of W_k (ISO 2631-1:1997, Annex A).
pub const F1: f64 = 0.4;
pub const F2: f64 = 100.0;
pub const F3: f64 = 12.5;
pub const F4: f64 = 12.5;
pub const Q4: f64 = 0.63;
pub const F5: f64 = 2.37;
pub const Q5: f64 = 0.91;
pub const F6: f64 = 3.35;
pub const Q6: f64 = 0.91;
/// Q₁ = Q₂ = 1/√2 (Butterworth band limits).
pub const Q_BAND: f64 = 1.0 / SQRT_2;

fn omega(f: f64) -> f64 {
    2.0 * PI * f
}

/// The four sections' denominators: natural frequency [rad/s] and 1/Q.
fn sections() -> [(f64, f64); 4] {
    [
        (omega(F1), 1.0 / Q_BAND),
        (omega(F2), 1.0 / Q_BAND),
        (omega(F4), 1.0 / Q4),
        (omega(F6), 1.0 / Q6),
    ]
}

/// The input of section 4 (the transition's output): p₃ + (ω₄/ω₃) q₃.
fn transition_output(w: &[f64]) -> f64 {
    w[2] + (omega(F4) / omega(F3)) * w[6]
}

/// The filter's rates for input u (the unweighted acceleration) at state w (WK_STATES words),
/// written into dw.
pub fn wk_rates(w: &[f64], u: f64, dw: &mut [f64]) {
    let s = sections();
    // Each section's input: the acceleration, then the previous section's output.
    let high_pass = u - w[4] * s[0].1 - w[0];
    let inputs = [u, high_pass, w[1], transition_output(w)];
    for j in 0..4 {
        let (om, inv_q) = s[j];
        dw[j] = om * w[4 + j];
        dw[4 + j] = om * (inputs[j] - w[4 + j] * inv_q - w[j]);
    }
}

/// The W_k-weighted acceleration at state w: the upward step's output, H_s = (s² + (ω₅/Q₅)s +
/// ω₅²)/(s² + (ω₆/Q₆)s + ω₆²) applied as ẍ₄ + (ω₅/Q₅)ẋ₄ + ω₅²x₄ = (u₄ − q₄/Q₆ − p₄) +
/// (ω₅/(ω₆Q₅)) q₄ + (ω₅/ω₆)² p₄.
pub fn wk_output(w: &[f64]) -> f64 {
    let ratio = omega(F5) / omega(F6);
    let u4 = transition_output(w);
    (u4 - w[7] * (1.0 / Q6) - w[3]) + (ratio / Q5) * w[7] + ratio * ratio * w[3]
}

/// The filter's eigenvalues (the roots of its four denominators), for the step limit.
pub fn wk_modes() -> Vec<Mode> {
    let mut out = Vec::new();
    for (om, inv_q) in sections() {
        for (re, im) in super::modes::second_order_modes(1.0, om * inv_q, om * om) {
            out.push(Mode::new("comfort weighting filter", re, im));
        }
    }
    out
}

/// |W_k(j2πf)| from the standard's transfer function (the definition the realisation is tested
/// against).
pub fn wk_magnitude(f: f64) -> f64 {
    use nalgebra::Complex;
    let s = Complex::new(0.0, omega(f));
    let one = Complex::new(1.0, 0.0);
    let (w1, w2, w3, w4, w5, w6) = (
        omega(F1),
        omega(F2),
        omega(F3),
        omega(F4),
        omega(F5),
        omega(F6),
    );
    let hh = s * s / (s * s + s * (w1 / Q_BAND) + w1 * w1);
    let hl = Complex::new(w2 * w2, 0.0) / (s * s + s * (w2 / Q_BAND) + w2 * w2);
    let ht = (one + s / w3) / (one + s / (Q4 * w4) + s * s / (w4 * w4));
    let hs = (one + s / (Q5 * w5) + s * s / (w5 * w5)) / (one + s / (Q6 * w6) + s * s / (w6 * w6))
        * (w5 * w5 / (w6 * w6));
    (hh * hl * ht * hs).norm()
}

/// The vibration dose value (ISO 2631-1 §6.3.2) of a weighted signal: (∫ a_w⁴ dt)^¼, from the
/// sum of a_w⁴ over samples dt apart.
pub fn vibration_dose_value(sum_fourth_powers: f64, dt: f64) -> f64 {
    (sum_fourth_powers * dt).powf(0.25)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Complex, SMatrix, SVector};

    /// The realisation's frequency response C (jωI − A)⁻¹ B, with A, B, C read from the rate
    /// and output functions by unit states and inputs (both are linear).
    fn realised_magnitude(f: f64) -> f64 {
        let mut a = SMatrix::<Complex<f64>, 8, 8>::zeros();
        let mut b = SVector::<Complex<f64>, 8>::zeros();
        let mut c = SMatrix::<Complex<f64>, 1, 8>::zeros();
        let mut dw = [0.0; 8];
        for j in 0..8 {
            let mut e = [0.0; 8];
            e[j] = 1.0;
            wk_rates(&e, 0.0, &mut dw);
            for i in 0..8 {
                a[(i, j)] = Complex::new(dw[i], 0.0);
            }
            c[(0, j)] = Complex::new(wk_output(&e), 0.0);
        }
        wk_rates(&[0.0; 8], 1.0, &mut dw);
        for i in 0..8 {
            b[i] = Complex::new(dw[i], 0.0);
        }
        let jw = SMatrix::<Complex<f64>, 8, 8>::identity() * Complex::new(0.0, omega(f));
        let x = (jw - a)
            .lu()
            .solve(&b)
            .expect("jωI − A is regular off the poles");
        (c * x)[(0, 0)].norm()
    }

    /// ISO 2631-1:1997 Table 3: W_k × 1000 at the one-third-octave band centres 0.1–400 Hz.
    const TABLE_3_WK: [(f64, f64); 37] = [
        (0.1, 31.2),
        (0.125, 48.6),
        (0.16, 79.0),
        (0.2, 121.0),
        (0.25, 182.0),
        (0.315, 263.0),
        (0.4, 352.0),
        (0.5, 418.0),
        (0.63, 459.0),
        (0.8, 477.0),
        (1.0, 482.0),
        (1.25, 484.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (3.15, 804.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (12.5, 902.0),
        (16.0, 768.0),
        (20.0, 636.0),
        (25.0, 513.0),
        (31.5, 405.0),
        (40.0, 314.0),
        (50.0, 246.0),
        (63.0, 186.0),
        (80.0, 132.0),
        (100.0, 88.7),
        (125.0, 54.0),
        (160.0, 28.5),
        (200.0, 15.2),
        (250.0, 7.9),
        (315.0, 3.98),
        (400.0, 1.95),
    ];

    /// The table's values have three significant figures: half a unit in the third is at most
    /// 0.5 % of a value ≥ 100 (in units of its first digit); the largest deviation measured
    /// is 0.28 % (80 Hz).
    const TABLE_TOLERANCE: f64 = 0.005;

    #[test]
    fn the_realised_filter_matches_the_standards_table() {
        for (f, tabulated) in TABLE_3_WK {
            let expected = tabulated / 1000.0;
            for (what, got) in [
                ("transfer function", wk_magnitude(f)),
                ("state-space realisation", realised_magnitude(f)),
            ] {
                let err = (got / expected - 1.0).abs();
                assert!(
                    err <= TABLE_TOLERANCE,
                    "{what} at {f} Hz: {got:.5} against the table's {expected} ({:.3} %)",
                    100.0 * err
                );
            }
            // The realisation is the transfer function itself, not merely close to the table.
            assert!((realised_magnitude(f) / wk_magnitude(f) - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn modes_are_the_sections_poles_and_stable() {
        let modes = wk_modes();
        assert_eq!(modes.len(), 8);
        for m in &modes {
            assert!(m.re < 0.0, "{m:?}");
        }
        let fastest = modes
            .iter()
            .map(|m| (m.re * m.re + m.im * m.im).sqrt())
            .fold(0.0, f64::max);
        assert!((fastest - omega(F2)).abs() < 1e-9 * omega(F2));
    }

    /// A sine of amplitude A at f through the filter (RK4, started at rest): once the start
    /// has died away, the weighted signal is |W_k(f)| A sin(…), whose VDV over a whole number
    /// of periods T is |W_k(f)| A (3T/8)^¼ and whose RMS is |W_k(f)| A/√2.
    #[test]
    fn vdv_and_rms_of_a_weighted_sine_match_the_closed_form() {
        for f in [0.8f64, 2.0, 5.0, 12.0] {
            let amplitude = 1.7;
            let dt: f64 = 1.0e-4;
            let settle: f64 = 20.0; // the 0.4 Hz high pass decays as e^(−1.78 t)
            let periods: f64 = (10.0 * f).round();
            let window = periods / f;
            let steps = ((settle + window) / dt).round() as u64;
            let k_start = (settle / dt).round() as u64;
            let input = |t: f64| amplitude * (omega(f) * t).sin();
            let mut w = [0.0; 8];
            let (mut sum2, mut sum4, mut n) = (0.0, 0.0, 0.0);
            for k in 0..steps {
                let t = k as f64 * dt;
                if k >= k_start {
                    let a = wk_output(&w);
                    sum2 += a * a;
                    sum4 += a.powi(4);
                    n += 1.0;
                }
                let rates = |w: &[f64; 8], t: f64| {
                    let mut d = [0.0; 8];
                    wk_rates(w, input(t), &mut d);
                    d
                };
                let axpy = |h: f64, d: &[f64; 8]| std::array::from_fn(|i| w[i] + h * d[i]);
                let k1 = rates(&w, t);
                let k2 = rates(&axpy(0.5 * dt, &k1), t + 0.5 * dt);
                let k3 = rates(&axpy(0.5 * dt, &k2), t + 0.5 * dt);
                let k4 = rates(&axpy(dt, &k3), t + dt);
                for i in 0..8 {
                    w[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
                }
            }
            let weighted = wk_magnitude(f) * amplitude;
            let vdv = vibration_dose_value(sum4, dt);
            let vdv_exact = weighted * (3.0 * window / 8.0).powf(0.25);
            let rms = (sum2 / n).sqrt();
            // Sampling a sine at 10⁴/f points a period sums its powers exactly up to rounding;
            // what is left is the decayed start (e^(−1.78·20) ≈ 3e-16) and RK4's phase error.
            assert!(
                (vdv / vdv_exact - 1.0).abs() < 1e-6,
                "{f} Hz: VDV {vdv} against {vdv_exact}"
            );
            assert!(
                (rms / (weighted / SQRT_2) - 1.0).abs() < 1e-6,
                "{f} Hz: RMS {rms} against {}",
                weighted / SQRT_2
            );
        }
    }
}
