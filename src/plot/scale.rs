//! Axis scales: one plotters coordinate type for linear, logarithmic and categorical axes, with
//! its own tick choice (plotters' log axis gives no ticks on ranges under a decade), and padded
//! data ranges.

use std::ops::Range;

use plotters::coord::ranged1d::{
    KeyPointHint, KeyPointWeight, NoDefaultFormatting, ValueFormatter,
};
use plotters::prelude::*;

#[derive(Clone, Debug)]
pub(super) struct Scale {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) log: bool,
    /// Labelled ticks.
    pub(super) ticks: Vec<(f64, String)>,
    /// Unlabelled ticks (grid lines, short tick marks).
    pub(super) minor: Vec<f64>,
}

impl Scale {
    /// A numeric axis over [lo, hi] (lo < hi, both positive when `log`), about `target` ticks.
    pub(super) fn numeric(lo: f64, hi: f64, log: bool, target: usize) -> Scale {
        let (ticks, minor) = if log {
            log_ticks(lo, hi, target)
        } else {
            linear_ticks(lo, hi, target)
        };
        Scale {
            lo,
            hi,
            log,
            ticks,
            minor,
        }
    }

    /// Categories 0..n, one unlabelled tick at the centre of each (labels are drawn separately).
    pub(super) fn categories(n: usize) -> Scale {
        Scale {
            lo: 0.0,
            hi: n as f64,
            log: false,
            ticks: (0..n).map(|i| (i as f64 + 0.5, String::new())).collect(),
            minor: Vec::new(),
        }
    }

    fn fwd(&self, v: f64) -> f64 {
        if self.log {
            v.ln()
        } else {
            v
        }
    }

    /// Position of `v` as a fraction of the axis (0 at `lo`, 1 at `hi`).
    pub(super) fn fraction(&self, v: f64) -> f64 {
        let (a, b) = (self.fwd(self.lo), self.fwd(self.hi));
        let t = (self.fwd(v) - a) / (b - a);
        if t.is_nan() {
            0.0
        } else {
            t.clamp(-2.0, 3.0)
        }
    }

    fn label_of(&self, v: f64) -> String {
        self.ticks
            .iter()
            .min_by(|a, b| {
                (a.0 - v)
                    .abs()
                    .partial_cmp(&(b.0 - v).abs())
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|t| t.1.clone())
            .unwrap_or_default()
    }

    pub(super) fn widest_label(&self, root_measure: impl Fn(&str) -> u32) -> u32 {
        self.ticks
            .iter()
            .map(|t| root_measure(&t.1))
            .max()
            .unwrap_or(0)
    }
}

impl Ranged for Scale {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let t = self.fraction(*value);
        limit.0 + ((limit.1 - limit.0) as f64 * t).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.max_num_points() == 0 {
            return Vec::new();
        }
        let mut points: Vec<f64> = self.ticks.iter().map(|t| t.0).collect();
        if let KeyPointWeight::Any = hint.weight() {
            points.extend(self.minor.iter().copied());
        }
        points
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Scale {
    fn format_ext(&self, value: &f64) -> String {
        self.label_of(*value)
    }
}

fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// Fixed-point text for `v` with `decimals` digits, without a "-0".
fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Fewest decimals (≤ 12) that write multiples of `step` exactly.
fn decimals_for(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let scaled = step * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(12)
}

/// Nice step (1, 2, 2.5 or 5 × 10^k) of about `span / target`.
fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * mag)
}

fn linear_ticks(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, Vec<f64>) {
    let step = nice_step(hi - lo, target);
    let k0 = (lo / step - 1e-9).ceil() as i64;
    let k1 = (hi / step + 1e-9).floor() as i64;
    let values: Vec<f64> = (k0..=k1).map(|k| k as f64 * step).collect();
    let biggest = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let labels: Vec<String> = if biggest >= 1e5 || (biggest > 0.0 && biggest < 1e-3) {
        let e = biggest.log10().floor() as i32;
        let scale = 10f64.powi(e);
        let d = decimals_for(step / scale);
        values
            .iter()
            .map(|&v| {
                if v.abs() < step * 1e-6 {
                    "0".to_string()
                } else {
                    format!("{}×10{}", fixed(v / scale, d), superscript(e))
                }
            })
            .collect()
    } else {
        let d = decimals_for(step);
        values.iter().map(|&v| fixed(v, d)).collect()
    };
    let sub = if (step / 10f64.powf(step.log10().floor()) - 2.0).abs() < 1e-9 {
        4
    } else {
        5
    };
    let minor_step = step / sub as f64;
    let m0 = (lo / minor_step - 1e-9).ceil() as i64;
    let m1 = (hi / minor_step + 1e-9).floor() as i64;
    let minor = (m0..=m1)
        .filter(|m| m.rem_euclid(sub) != 0)
        .map(|m| m as f64 * minor_step)
        .collect();
    (values.into_iter().zip(labels).collect(), minor)
}

/// Label of a tick m × 10^k on a log axis.
fn log_label(m: u32, k: i32) -> String {
    if (-3..=4).contains(&k) {
        fixed(m as f64 * 10f64.powi(k), (-k).max(0) as usize)
    } else if m == 1 {
        format!("10{}", superscript(k))
    } else {
        format!("{m}×10{}", superscript(k))
    }
}

fn log_ticks(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, Vec<f64>) {
    let k0 = lo.log10().floor() as i32 - 1;
    let k1 = hi.log10().ceil() as i32 + 1;
    let inside = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let pick = |mantissas: &[u32]| -> Vec<(u32, i32)> {
        (k0..=k1)
            .flat_map(|k| mantissas.iter().map(move |&m| (m, k)))
            .filter(|&(m, k)| inside(m as f64 * 10f64.powi(k)))
            .collect()
    };
    let all: Vec<(u32, i32)> = pick(&[1, 2, 3, 4, 5, 6, 7, 8, 9]);
    let value = |(m, k): (u32, i32)| m as f64 * 10f64.powi(k);
    let as_ticks = |set: &[(u32, i32)]| -> Vec<(f64, String)> {
        set.iter()
            .map(|&(m, k)| (value((m, k)), log_label(m, k)))
            .collect()
    };
    let minor_except = |major: &[(u32, i32)]| -> Vec<f64> {
        all.iter()
            .filter(|p| !major.contains(p))
            .map(|&p| value(p))
            .collect()
    };

    let decades = pick(&[1]);
    if decades.len() >= 3 {
        // Powers of ten, thinned to about `target + 2` labels.
        let stride = decades.len().div_ceil(target + 2).max(1);
        let major: Vec<(u32, i32)> = decades
            .iter()
            .copied()
            .filter(|&(_, k)| k.rem_euclid(stride as i32) == 0)
            .collect();
        let minor = if stride == 1 {
            minor_except(&major)
        } else {
            decades
                .iter()
                .filter(|p| !major.contains(p))
                .map(|&p| value(p))
                .collect()
        };
        return (as_ticks(&major), minor);
    }
    // Two decades or less: 1-2-5 or 1-3 sequences when they give enough but not too many
    // labels, else the powers of ten alone.
    for mantissas in [&[1, 2, 5][..], &[1, 3][..]] {
        let major = pick(mantissas);
        if major.len() >= 3 && major.len() <= target {
            return (as_ticks(&major), minor_except(&major));
        }
    }
    if decades.len() == 2 {
        return (as_ticks(&decades), minor_except(&decades));
    }
    if all.len() >= 3 && all.len() <= 8 {
        return (as_ticks(&all), Vec::new());
    }
    // Less than a factor of about 3: linear ticks placed on the log axis.
    linear_ticks(lo, hi, target.min(5))
}

/// Axis range around the finite values `vals`, padded by `pad` of the span (in log space on log
/// axes); a single value gets a span around it.
pub(super) fn padded_range(vals: impl Iterator<Item = f64>, log: bool, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        let u = if log { v.ln() } else { v };
        lo = lo.min(u);
        hi = hi.max(u);
    }
    if lo > hi {
        // No finite value (callers check for at least one).
        (lo, hi) = (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let half = if log {
            2f64.ln()
        } else if lo == 0.0 {
            1.0
        } else {
            0.1 * lo.abs()
        };
        (lo, hi) = (lo - half, hi + half);
    } else {
        let p = pad * (hi - lo);
        (lo, hi) = (lo - p, hi + p);
    }
    if log {
        (lo.exp(), hi.exp())
    } else {
        (lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers() {
        let (t, _) = linear_ticks(0.0, 1.0, 5);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let (t, _) = log_ticks(1e-5, 1e-2, 6);
        let labels: Vec<&str> = t.iter().map(|t| t.1.as_str()).collect();
        assert_eq!(labels, ["10⁻⁵", "10⁻⁴", "0.001", "0.01"]);
        let (t, _) = log_ticks(0.0021, 0.0089, 6);
        assert!(t.len() >= 3, "{t:?}");
        let (t, _) = linear_ticks(-2e-6, 3e-6, 5);
        assert!(t.iter().any(|t| t.1 == "1×10⁻⁶"), "{t:?}");
    }
}
