//! How a design's or a point's values over the conditions (a `[sweep]`'s points, road seeds)
//! are combined: mean, max, min, rms, a percentile, mean + k·sd, or a share above a threshold.

/// How values over the conditions (a `[sweep]`'s points, or road seeds) are combined.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Aggregate {
    Mean,
    Max,
    Min,
    Rms,
    /// The p-th percentile, 0 ≤ p ≤ 100, interpolated linearly between order statistics:
    /// numpy's default `percentile(values, p, method="linear")` (Hyndman & Fan's type 7).
    Percentile(f64),
    /// mean + k·sd, the sample standard deviation (numpy's `std(values, ddof=1)`); needs two
    /// values or more.
    MeanPlusSd(f64),
    /// The share of the values above (`above`) or below the threshold: a probability over the
    /// seeds (a chance constraint `P(M>V)<=p`).
    Share {
        above: bool,
        threshold: f64,
    },
}

impl Aggregate {
    /// The name as written in `--aggregate` and column labels: `mean`, `p95`, `mean+2sd`,
    /// `P>0.3`.
    pub fn name(self) -> String {
        match self {
            Aggregate::Mean => "mean".into(),
            Aggregate::Max => "max".into(),
            Aggregate::Min => "min".into(),
            Aggregate::Rms => "rms".into(),
            Aggregate::Percentile(p) => format!("p{p}"),
            Aggregate::MeanPlusSd(k) => format!("mean+{k}sd"),
            Aggregate::Share { above, threshold } => {
                format!("P{}{threshold}", if above { ">" } else { "<" })
            }
        }
    }

    /// `name` applied to a metric name, as a constraint or a column writes it:
    /// `max(working_space_peak)`, `P(tyre_load_ratio>0.4)`.
    pub fn apply_to(self, metric: &str) -> String {
        match self {
            Aggregate::Share { above, threshold } => {
                format!("P({metric}{}{threshold})", if above { ">" } else { "<" })
            }
            a => format!("{}({metric})", a.name()),
        }
    }

    /// Parses a name of [`Aggregate::name`]: `mean`, `max`, `min`, `rms`, `pNN` (0 ≤ NN ≤
    /// 100), `mean+Ksd` (K > 0), `P>V` or `P<V`; the message says what is allowed.
    pub fn parse(text: &str) -> Result<Aggregate, String> {
        const ALLOWED: &str = "mean, max, min, rms, pNN (a percentile, 0 ≤ NN ≤ 100, e.g. p95), mean+Ksd (e.g. mean+2sd) or P>V / P<V (the share of values above or below V)";
        let t = text.trim();
        let number = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        let parsed = match t {
            "mean" => Some(Aggregate::Mean),
            "max" => Some(Aggregate::Max),
            "min" => Some(Aggregate::Min),
            "rms" => Some(Aggregate::Rms),
            _ => None,
        };
        if let Some(a) = parsed {
            return Ok(a);
        }
        if let Some(rest) = t.strip_prefix("mean+").and_then(|r| r.strip_suffix("sd")) {
            return match number(rest) {
                Some(k) if k > 0.0 && k <= 10.0 => Ok(Aggregate::MeanPlusSd(k)),
                _ => Err(format!(
                    "`{t}`: the multiple of the standard deviation {rest:?} must be a number in (0, 10]"
                )),
            };
        }
        if let Some(rest) = t.strip_prefix('P').filter(|r| r.starts_with(['>', '<'])) {
            let above = rest.starts_with('>');
            return match number(&rest[1..]) {
                Some(threshold) => Ok(Aggregate::Share { above, threshold }),
                None => Err(format!(
                    "`{t}`: the threshold {:?} is not a finite number",
                    &rest[1..]
                )),
            };
        }
        if let Some(rest) = t.strip_prefix('p') {
            return match number(rest) {
                Some(p) if (0.0..=100.0).contains(&p) => Ok(Aggregate::Percentile(p)),
                Some(p) => Err(format!("`{t}`: the percentile {p} is outside 0 ≤ p ≤ 100")),
                None => Err(format!("`{t}` is not an aggregate; expected {ALLOWED}")),
            };
        }
        Err(format!("`{t}` is not an aggregate; expected {ALLOWED}"))
    }

    /// Values this aggregate needs at least (mean + k·sd needs a standard deviation).
    pub fn min_values(self) -> usize {
        match self {
            Aggregate::MeanPlusSd(_) => 2,
            _ => 1,
        }
    }

    /// The aggregate of `values`; NaN if any is not finite or there are fewer than
    /// [`Aggregate::min_values`].
    pub fn of(self, values: &[f64]) -> f64 {
        if values.len() < self.min_values() || values.iter().any(|v| !v.is_finite()) {
            return f64::NAN;
        }
        let n = values.len() as f64;
        let mean = || values.iter().sum::<f64>() / n;
        match self {
            Aggregate::Mean => mean(),
            Aggregate::Max => values.iter().copied().fold(f64::MIN, f64::max),
            Aggregate::Min => values.iter().copied().fold(f64::MAX, f64::min),
            Aggregate::Rms => (values.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
            Aggregate::Percentile(p) => {
                let mut s = values.to_vec();
                s.sort_by(f64::total_cmp);
                let h = (s.len() - 1) as f64 * p / 100.0;
                let lo = h.floor() as usize;
                let hi = (lo + 1).min(s.len() - 1);
                s[lo] + (h - lo as f64) * (s[hi] - s[lo])
            }
            Aggregate::MeanPlusSd(k) => {
                let m = mean();
                let var = values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0);
                m + k * var.sqrt()
            }
            Aggregate::Share { above, threshold } => {
                values
                    .iter()
                    .filter(|&&v| if above { v > threshold } else { v < threshold })
                    .count() as f64
                    / n
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Aggregate;

    #[test]
    fn aggregates_equal_numpys() {
        // numpy 2.4: x = [0.31, 0.47, 0.12, 0.55, 0.29, 0.61, 0.38, 0.44, 0.52, 0.19, 0.33];
        // np.percentile(x, p, method="linear") for p = 0, 5, 50, 90, 95, 99.5, 100;
        // x.mean() + 2 * x.std(ddof=1); np.mean(x > 0.4); np.mean(x < 0.3).
        let x = [
            0.31, 0.47, 0.12, 0.55, 0.29, 0.61, 0.38, 0.44, 0.52, 0.19, 0.33,
        ];
        for (p, numpy) in [
            (0.0, 0.12),
            (5.0, 0.155),
            (50.0, 0.38),
            (90.0, 0.55),
            (95.0, 0.5800000000000001),
            (99.5, 0.607),
            (100.0, 0.61),
        ] {
            let got = Aggregate::Percentile(p).of(&x);
            assert!(
                (got - numpy).abs() < 1e-15,
                "p{p}: {got} against numpy's {numpy}"
            );
        }
        let got = Aggregate::MeanPlusSd(2.0).of(&x);
        assert!((got - 0.6875014066810463).abs() < 1e-15, "{got}");
        let above = Aggregate::Share {
            above: true,
            threshold: 0.4,
        };
        assert_eq!(above.of(&x), 0.45454545454545453);
        let below = Aggregate::Share {
            above: false,
            threshold: 0.3,
        };
        assert_eq!(below.of(&x), 0.2727272727272727);
        // One value has no standard deviation.
        assert!(Aggregate::MeanPlusSd(2.0).of(&[1.0]).is_nan());
    }

    #[test]
    fn aggregate_names_parse_back_and_bad_ones_say_what_is_allowed() {
        for a in [
            Aggregate::Mean,
            Aggregate::Max,
            Aggregate::Min,
            Aggregate::Rms,
            Aggregate::Percentile(95.0),
            Aggregate::Percentile(99.9),
            Aggregate::MeanPlusSd(2.0),
            Aggregate::MeanPlusSd(1.5),
            Aggregate::Share {
                above: true,
                threshold: 0.4,
            },
            Aggregate::Share {
                above: false,
                threshold: -3.0,
            },
        ] {
            assert_eq!(Aggregate::parse(&a.name()), Ok(a), "{}", a.name());
        }
        for (bad, needle) in [
            ("p101", "outside 0 ≤ p ≤ 100"),
            ("p-1", "outside 0 ≤ p ≤ 100"),
            ("mean+0sd", "(0, 10]"),
            ("mean+xsd", "(0, 10]"),
            ("P>x", "not a finite number"),
            ("median", "expected mean, max"),
            ("", "expected mean, max"),
        ] {
            let e = Aggregate::parse(bad).unwrap_err();
            assert!(e.contains(needle), "{bad}: {e}");
        }
    }
}
