//! Replicate statistics: the mean of N independent replicates (road realisations), its standard
//! error and the two-sided 95 % Student-t interval, with the t quantile computed exactly from
//! the closed-form t distribution function for integer degrees of freedom.

/// The mean of replicates with its standard error and 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Replicates {
    pub n: usize,
    pub mean: f64,
    /// s / √n, with s the sample standard deviation (n − 1 in the denominator); `None` for
    /// n = 1.
    pub se: Option<f64>,
    /// mean ∓ t₀.₉₇₅(n − 1) · se; `None` for n = 1.
    pub ci95: Option<(f64, f64)>,
}

/// The mean, standard error and 95 % interval of `values`; `None` when there are none or one is
/// not finite (a diverged replicate leaves the mean undefined rather than biased).
pub fn replicates(values: &[f64]) -> Option<Replicates> {
    if values.is_empty() || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Some(Replicates {
            n,
            mean,
            se: None,
            ci95: None,
        });
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let se = (var / n as f64).sqrt();
    let half = t_quantile_975(n - 1) * se;
    Some(Replicates {
        n,
        mean,
        se: Some(se),
        ci95: Some((mean - half, mean + half)),
    })
}

/// P(|T| < t) for Student's t with `dof` ≥ 1 degrees of freedom, by the finite series of
/// Abramowitz & Stegun 26.7.3 (odd ν) and 26.7.4 (even ν), in θ = atan(t / √ν).
pub fn t_two_sided(t: f64, dof: usize) -> f64 {
    assert!(
        dof >= 1,
        "the t distribution needs at least one degree of freedom"
    );
    let theta = (t.abs() / (dof as f64).sqrt()).atan();
    let (s, c) = theta.sin_cos();
    let c2 = c * c;
    if !dof.is_multiple_of(2) {
        // (2/π)(θ + sinθ (cosθ + (2/3)cos³θ + … + (2·4⋯(ν−3))/(1·3⋯(ν−2)) cos^{ν−2}θ))
        let mut sum = 0.0;
        if dof > 1 {
            let mut term = c;
            sum = term;
            let mut k = 3;
            while k < dof {
                term *= c2 * (k - 1) as f64 / k as f64;
                sum += term;
                k += 2;
            }
        }
        2.0 / std::f64::consts::PI * (theta + s * sum)
    } else {
        // sinθ (1 + (1/2)cos²θ + (1·3)/(2·4)cos⁴θ + … + (1·3⋯(ν−3))/(2·4⋯(ν−2)) cos^{ν−2}θ)
        let mut term = 1.0;
        let mut sum = 1.0;
        let mut k = 2;
        while k < dof {
            term *= c2 * (k - 1) as f64 / k as f64;
            sum += term;
            k += 2;
        }
        s * sum
    }
}

/// The 0.975 quantile of Student's t with `dof` degrees of freedom (12.706 for 1, 1.960 as
/// ν → ∞), by bisection on [`t_two_sided`] to 1e-12.
pub fn t_quantile_975(dof: usize) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, 1.0e3_f64);
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if t_two_sided(mid, dof) < 0.95 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_t_quantile_matches_the_tables() {
        // Two-sided 95 % points of Student's t (any statistics table, e.g. NIST/SEMATECH
        // e-Handbook §1.3.6.7.2).
        for (dof, t) in [
            (1, 12.706),
            (2, 4.303),
            (3, 3.182),
            (4, 2.776),
            (5, 2.571),
            (9, 2.262),
            (10, 2.228),
            (29, 2.045),
            (30, 2.042),
            (100, 1.984),
        ] {
            let q = t_quantile_975(dof);
            assert!((q - t).abs() < 6e-4, "ν = {dof}: {q} against {t}");
        }
        assert!((t_quantile_975(100_000) - 1.959_964).abs() < 1e-4);
    }

    #[test]
    fn the_interval_is_the_textbook_one() {
        let r = replicates(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(r.mean, 2.5);
        // s² = 5/3, se = √(5/12)
        let se = (5.0_f64 / 12.0).sqrt();
        assert!((r.se.unwrap() - se).abs() < 1e-15);
        let (lo, hi) = r.ci95.unwrap();
        assert!((hi - 2.5 - 3.182_446 * se).abs() < 1e-5 && (2.5 - lo - (hi - 2.5)).abs() < 1e-12);
        let one = replicates(&[0.7]).unwrap();
        assert_eq!((one.mean, one.se, one.ci95), (0.7, None, None));
        assert_eq!(replicates(&[1.0, f64::NAN]), None);
        assert_eq!(replicates(&[]), None);
    }
}
