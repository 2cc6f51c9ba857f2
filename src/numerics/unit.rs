//! A range's unit coordinate and back: how a design's points in [0, 1]ᵈ land on a scenario's
//! `[space]` ranges, linearly or uniformly in the logarithm (used by the scenario's design
//! runs and by the exploration layer's designs alike).

/// The inverse of [`map_unit`]: the unit coordinate of `v` on the range (outside [0, 1] for a
/// value outside it; NaN on a log range with an end or `v` ≤ 0).
pub fn unit_of(v: f64, from: f64, to: f64, log: bool) -> f64 {
    if log {
        if from <= 0.0 || to <= 0.0 || v <= 0.0 {
            return f64::NAN;
        }
        (v.ln() - from.ln()) / (to.ln() - from.ln())
    } else {
        (v - from) / (to - from)
    }
}

/// Maps a unit coordinate `u` in [0, 1] onto the range `from`..`to`, linearly or, with `log`,
/// uniformly in the logarithm (then both ends must be > 0; see `explore::design::check_range`).
///
/// `u = 0` gives exactly `from` and `u = 1` exactly `to`. A log range with an end ≤ 0
/// gives NaN rather than panicking.
pub fn map_unit(u: f64, from: f64, to: f64, log: bool) -> f64 {
    if u == 0.0 {
        return from;
    }
    if u == 1.0 {
        return to;
    }
    if log {
        if from <= 0.0 || to <= 0.0 {
            return f64::NAN;
        }
        let (lo, hi) = (from.ln(), to.ln());
        (lo + u * (hi - lo)).exp()
    } else {
        from + u * (to - from)
    }
}
