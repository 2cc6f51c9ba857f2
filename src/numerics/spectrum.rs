//! Power spectral density by Welch's method (Welch 1967): the signal cut into segments of L
//! samples overlapping by half, each with its mean removed and a periodic Hann window applied,
//! their periodograms averaged. One-sided density, so that the integral over 0 … fs/2 is the
//! variance: P(f_k) = c_k |X_k|² / (fs Σ w²) with c_k = 2 except at 0 and fs/2.

use realfft::RealFftPlanner;

/// A one-sided spectral density estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    /// f_k = k fs / L, k = 0 … L/2, Hz.
    pub frequency: Vec<f64>,
    /// (unit)²/Hz.
    pub density: Vec<f64>,
    /// Segments averaged.
    pub segments: usize,
    pub segment_len: usize,
}

/// The default segment: an eighth of the signal, rounded down to an even length (at least 16),
/// so that there are 15 half-overlapping segments and signals of one duration get one
/// frequency resolution whatever their sampling rate.
pub fn default_segment(n: usize) -> usize {
    (n / 8 / 2 * 2).max(16)
}

/// Welch's estimate of `x` sampled at `fs` Hz, in segments of `segment_len` (even, ≥ 4, at most
/// the signal's length).
pub fn welch(x: &[f64], fs: f64, segment_len: usize) -> Result<Spectrum, String> {
    let l = segment_len;
    if l < 4 || !l.is_multiple_of(2) {
        return Err(format!(
            "a Welch segment of {l} samples: it needs an even length ≥ 4"
        ));
    }
    if x.len() < l {
        return Err(format!(
            "{} samples are fewer than one Welch segment of {l}",
            x.len()
        ));
    }
    if !(fs.is_finite() && fs > 0.0) {
        return Err(format!("sampling frequency {fs} Hz: it must be positive"));
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(format!("sample {i} = {} is not a finite number", x[i]));
    }
    let window: Vec<f64> = (0..l)
        .map(|i| 0.5 * (1.0 - (2.0 * std::f64::consts::PI * i as f64 / l as f64).cos()))
        .collect();
    let power: f64 = window.iter().map(|w| w * w).sum();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(l);
    let mut input = fft.make_input_vec();
    let mut output = fft.make_output_vec();
    let mut sum = vec![0.0; l / 2 + 1];
    let hop = l / 2;
    let mut segments = 0;
    let mut start = 0;
    while start + l <= x.len() {
        let seg = &x[start..start + l];
        let mean = seg.iter().sum::<f64>() / l as f64;
        for ((v, s), w) in input.iter_mut().zip(seg).zip(&window) {
            *v = (s - mean) * w;
        }
        fft.process(&mut input, &mut output)
            .map_err(|e| format!("FFT: {e}"))?;
        for (acc, c) in sum.iter_mut().zip(&output) {
            *acc += c.norm_sqr();
        }
        segments += 1;
        start += hop;
    }
    let density = sum
        .iter()
        .enumerate()
        .map(|(k, &p)| {
            let one_sided = if k == 0 || k == l / 2 { 1.0 } else { 2.0 };
            one_sided * p / (segments as f64 * fs * power)
        })
        .collect();
    Ok(Spectrum {
        frequency: (0..=l / 2).map(|k| k as f64 * fs / l as f64).collect(),
        density,
        segments,
        segment_len: l,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible standard normal (Box–Muller on a 64-bit LCG).
    fn normals(n: usize) -> Vec<f64> {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos())
            .collect()
    }

    #[test]
    fn white_noise_has_a_flat_density_that_integrates_to_its_variance() {
        let (fs, sigma) = (200.0, 0.3);
        let x: Vec<f64> = normals(1 << 16).iter().map(|v| sigma * v).collect();
        let s = welch(&x, fs, 256).unwrap();
        assert_eq!(s.segments, 511);
        // One-sided density 2σ²/fs. 511 half-overlapping Hann segments: each bin's relative
        // standard error is about √(1/(0.53 · 511)) ≈ 6 %; the band mean over 120 bins ≈ 1 %.
        let flat = 2.0 * sigma * sigma / fs;
        let band: f64 = s.density[4..124].iter().sum::<f64>() / 120.0;
        assert!((band / flat - 1.0).abs() < 0.03, "{band} against {flat}");
        let df = fs / 256.0;
        let variance: f64 = s.density.iter().sum::<f64>() * df;
        assert!(
            (variance / (sigma * sigma) - 1.0).abs() < 0.03,
            "{variance}"
        );
    }

    #[test]
    fn a_sine_puts_its_mean_square_at_its_frequency() {
        let (fs, f0, amp) = (100.0, 12.5, 2.0);
        let x: Vec<f64> = (0..8192)
            .map(|i| amp * (2.0 * std::f64::consts::PI * f0 * i as f64 / fs).sin())
            .collect();
        let s = welch(&x, fs, 512).unwrap();
        let k = s
            .density
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert_eq!(s.frequency[k], f0);
        let df = fs / 512.0;
        let power: f64 = s.density.iter().sum::<f64>() * df;
        assert!(
            (power - amp * amp / 2.0).abs() < 1e-3 * amp * amp,
            "{power}"
        );
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(welch(&[1.0; 10], 1.0, 16).is_err());
        assert!(welch(&[1.0; 10], 1.0, 5).is_err());
        assert!(welch(&[1.0; 10], 0.0, 4).is_err());
        assert!(welch(&[1.0, f64::NAN, 0.0, 0.0], 1.0, 4).is_err());
        assert_eq!(default_segment(100), 16);
        assert_eq!(default_segment(1 << 14), 2048);
        assert_eq!(default_segment(10_000), 1250);
    }
}
