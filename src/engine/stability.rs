//! Step-size limit of each instance (docs/model.md §3). The model lists the modes of its right-hand
//! side linearised at the operating points a run can reach; each mode's eigenvalue λ bounds the
//! step by RK4's stability region along λ's ray ([`crate::numerics::rk4::step_limit_along`]). A
//! margin of [`MARGIN`] covers what the linearisation leaves out (the controller's switching,
//! the delay loop).

// Comparisons are written `!(x >= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::model::{Mode, ModeEntry};
use crate::numerics::rk4::{step_limit_along, step_limit_bounds, STABLE_STEPS};

/// Fraction of RK4's stability limit a step may use.
pub const MARGIN: f64 = 0.8;

/// The default and largest step [s].
pub const DT_MAX: f64 = 1.0e-4;

/// The smallest step any plan may use [s]: 10⁷ steps per simulated second. A model whose modes
/// need less is refused rather than run for hours.
pub const DT_MIN: f64 = 1.0e-7;

/// The stiffest mode of an instance and the step it allows.
#[derive(Clone, Debug, PartialEq)]
pub struct StepLimit {
    /// Largest stable step times [`MARGIN`] [s].
    pub dt_max: f64,
    /// |λ| of the binding mode [1/s].
    pub rate: f64,
    /// What that mode is.
    pub mode: &'static str,
}

/// The binding mode of a list and the step it allows: the first mode of the smallest limit,
/// exactly as if every mode were walked. The smallest upper bound on any known mode's walk
/// ([`step_limit_bounds`]) is a ceiling on the answer: a mode whose lower bound, times the
/// margin, is strictly above it is strictly above the smallest limit, so it is never the first
/// smallest and is not walked; a deferred entry whose bound on |λ| puts every one of its modes
/// there is not even computed. A study's instance typically walks two of its dozen modes.
pub fn step_limit(entries: &[ModeEntry]) -> StepLimit {
    let ceiling = entries
        .iter()
        .filter_map(|e| match e {
            ModeEntry::Known(m) => Some(MARGIN * step_limit_bounds(m.re, m.im).1),
            ModeEntry::Deferred { .. } => None,
        })
        .fold(f64::INFINITY, f64::min);
    let mut best = StepLimit {
        dt_max: f64::INFINITY,
        rate: 0.0,
        mode: "none",
    };
    let mut consider = |m: &Mode| {
        if MARGIN * step_limit_bounds(m.re, m.im).0 > ceiling {
            return;
        }
        let h = MARGIN * step_limit_along_cached(m.re, m.im);
        // A mode that is not finite binds (h = 0 or NaN): the plan refuses it below DT_MIN.
        if !(h >= best.dt_max) {
            best = StepLimit {
                dt_max: if h.is_nan() { 0.0 } else { h },
                rate: (m.re * m.re + m.im * m.im).sqrt(),
                mode: m.name,
            };
        }
    };
    for e in entries {
        match e {
            ModeEntry::Known(m) => consider(m),
            ModeEntry::Deferred {
                rate_bound,
                compute,
            } => {
                // Every mode of the entry is real and negative with |λ| ≤ rate_bound, so its
                // walk starts at least 239 grid steps of 0.01/rate_bound out (less 10⁻⁹ for
                // rounding in the walk's own arithmetic).
                let lowest = (STABLE_STEPS - 1) as f64 * (0.01 / rate_bound) * (1.0 - 1e-9);
                if MARGIN * lowest > ceiling {
                    continue;
                }
                for m in compute() {
                    consider(&m);
                }
            }
        }
    }
    best
}

/// [`step_limit_along`] remembered per thread by the eigenvalue's bits: the walk is a pure
/// function of (re, im), so a remembered value is the computed one exactly. A study's points
/// often share their linearised modes (a μ–b map: friction does not enter them), and the walk
/// was 70 % of planning a 1000 × 1000 map. The memory is bounded (cleared past 2¹⁶ entries).
fn step_limit_along_cached(re: f64, im: f64) -> f64 {
    use std::cell::RefCell;
    use std::collections::HashMap;
    thread_local! {
        static SEEN: RefCell<HashMap<(u64, u64), f64>> = RefCell::new(HashMap::new());
    }
    SEEN.with(|seen| {
        let mut seen = seen.borrow_mut();
        if let Some(&h) = seen.get(&(re.to_bits(), im.to_bits())) {
            return h;
        }
        if seen.len() >= 1 << 16 {
            seen.clear();
        }
        let h = step_limit_along(re, im);
        seen.insert((re.to_bits(), im.to_bits()), h);
        h
    })
}

/// The `dt = "auto"` choice for a batch whose tightest limit is `dt_limit`: the largest
/// DT_MAX/n (n = 1, 2, …) not above it, so steps stay round numbers.
pub fn auto_dt(dt_limit: f64) -> f64 {
    if dt_limit >= DT_MAX {
        return DT_MAX;
    }
    let n = (DT_MAX / dt_limit).ceil();
    let mut dt = DT_MAX / n;
    if dt > dt_limit {
        dt = DT_MAX / (n + 1.0);
    }
    dt
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_dt_is_a_round_fraction_not_above_the_limit() {
        assert_eq!(auto_dt(1.0), DT_MAX);
        let dt = auto_dt(6.1e-5);
        assert!(dt <= 6.1e-5 && (dt - 5e-5).abs() < 1e-18, "{dt}");
        let dt = auto_dt(3.0e-5);
        assert!(dt <= 3.0e-5 && dt > 2.4e-5, "{dt}");
    }

    #[test]
    fn the_remembered_walk_is_the_walk() {
        // Bit for bit, on first sight and when remembered, over rays of every angle and size
        // (and a non-finite one).
        // A small linear congruential stream (this layer uses nothing above it).
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let mag = 10f64.powf(-2.0 + 12.0 * next());
            let angle = std::f64::consts::PI * (0.5 + next());
            let (re, im) = (mag * angle.cos(), mag * angle.sin());
            let once = step_limit_along(re, im);
            for _ in 0..2 {
                assert_eq!(step_limit_along_cached(re, im).to_bits(), once.to_bits());
            }
        }
        assert_eq!(
            step_limit_along_cached(f64::NAN, 0.0).to_bits(),
            step_limit_along(f64::NAN, 0.0).to_bits()
        );
    }

    #[test]
    fn a_non_finite_mode_binds() {
        let l = step_limit(&[
            Mode::new("ok", -10.0, 0.0).into(),
            Mode::new("bad", f64::NAN, 0.0).into(),
        ]);
        assert_eq!(l.mode, "bad");
        assert_eq!(l.dt_max, 0.0);
    }
}
