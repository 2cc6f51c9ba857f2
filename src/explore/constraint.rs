//! A constraint of a design search: a bound on a metric of the case aggregated over the
//! conditions (`working_space_peak<=0.02`, `p95(tyre_load_ratio)<=0.4`), or a chance constraint
//! on the share of the conditions (`P(tyre_load_ratio>0.4)<=0.05`).

use super::study::Aggregate;
use crate::error::Error;
use crate::model::metrics::Metric;

/// A bound on a metric of the case aggregated over the conditions.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    pub metric: Metric,
    pub aggregate: Aggregate,
    /// true: value ≤ limit; false: value ≥ limit.
    pub upper: bool,
    pub limit: f64,
}

impl Constraint {
    /// Parses `METRIC<=VALUE`, `METRIC>=VALUE`, `AGG(METRIC)<=VALUE` or the chance constraint
    /// `P(METRIC>V)<=p` (`P(METRIC<V)`, `>=` likewise).
    pub fn parse(text: &str) -> Result<Constraint, Error> {
        let bad = |why: String| {
            Error::input(format!(
                "--constraint {text:?}: {why}; write e.g. 'working_space_peak<=0.03', 'p95(tyre_load_ratio)<=0.4', 'mean+2sd(hydraulic_power_mean)<=300' or 'P(tyre_load_ratio>0.4)<=0.05'"
            ))
        };
        let (lhs, rhs, upper) = if let Some((l, r)) = text.split_once("<=") {
            (l, r, true)
        } else if let Some((l, r)) = text.split_once(">=") {
            (l, r, false)
        } else {
            return Err(bad("no <= or >=".into()));
        };
        let limit: f64 = rhs
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| bad(format!("the limit {:?} is not a finite number", rhs.trim())))?;
        let lhs = lhs.trim();
        let (aggregate, name) = match lhs.split_once('(') {
            Some((agg, rest)) if rest.ends_with(')') => {
                let inner = rest[..rest.len() - 1].trim();
                if inner.contains(['(', ')']) {
                    return Err(bad(format!(
                        "`{lhs}`: one pair of parentheses, around the metric (AGG(METRIC)) or the event (P(METRIC>V)); a chance constraint is not taken inside another aggregate"
                    )));
                }
                if agg.trim() == "P" {
                    let at = inner.find(['>', '<']).ok_or_else(|| {
                        bad(format!(
                            "`P({inner})` needs a threshold: P(METRIC>V) or P(METRIC<V)"
                        ))
                    })?;
                    let aggregate =
                        Aggregate::parse(&format!("P{}", &inner[at..])).map_err(&bad)?;
                    if !(0.0..=1.0).contains(&limit) {
                        return Err(bad(format!(
                            "a probability's limit must lie in 0 ≤ p ≤ 1, not {limit}"
                        )));
                    }
                    (Some(aggregate), inner[..at].trim())
                } else {
                    (Some(Aggregate::parse(agg).map_err(&bad)?), inner)
                }
            }
            Some(_) => return Err(bad("an unclosed parenthesis".into())),
            None => (None, lhs),
        };
        if let Some(Aggregate::Share { .. }) = aggregate {
        } else if name.contains(['<', '>']) {
            return Err(bad(format!("`{name}`: a threshold belongs in P(METRIC>V)")));
        }
        let metric = Metric::from_name(name).ok_or_else(|| {
            let hint = crate::params::suggest(name, Metric::ALL.iter().map(|m| m.name()))
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            bad(format!("`{name}` is not a metric{hint}"))
        })?;
        let aggregate = aggregate.unwrap_or_else(|| implied_aggregate(metric));
        Ok(Constraint {
            metric,
            aggregate,
            upper,
            limit,
        })
    }

    /// The signed margin of an aggregated value: how far inside the limit it is (negative:
    /// violated by that much), in the metric's units.
    pub fn margin(&self, value: f64) -> f64 {
        if self.upper {
            self.limit - value
        } else {
            value - self.limit
        }
    }

    /// The column name of the aggregated value: `max_working_space_peak`,
    /// `p95_tyre_load_ratio`, `share_tyre_load_ratio_above_0.4`.
    pub fn value_name(&self) -> String {
        value_name(self.aggregate, self.metric.name())
    }

    /// The violation of an aggregated value, relative to the limit (0 when satisfied; ∞ when
    /// there is no value).
    pub fn violation(&self, value: f64) -> f64 {
        if !value.is_finite() {
            return f64::INFINITY;
        }
        let g = if self.upper {
            value - self.limit
        } else {
            self.limit - value
        };
        g.max(0.0) / self.limit.abs().max(1e-12)
    }

    pub fn label(&self) -> String {
        format!(
            "{}{}{}",
            self.aggregate.apply_to(self.metric.name()),
            if self.upper { "<=" } else { ">=" },
            self.limit
        )
    }
}

/// A column name for `metric` aggregated by `aggregate`, letters, digits, `_` and `.` only.
pub fn value_name(aggregate: Aggregate, metric: &str) -> String {
    match aggregate {
        Aggregate::Share { above, threshold } => format!(
            "share_{metric}_{}_{threshold}",
            if above { "above" } else { "below" }
        ),
        Aggregate::MeanPlusSd(k) => format!("mean_plus_{k}sd_{metric}"),
        a => format!("{}_{metric}", a.name()),
    }
}

/// A metric's aggregate over the conditions when the constraint does not say: the maximum of a
/// peak or maximum, the minimum of a minimum, else the mean.
fn implied_aggregate(m: Metric) -> Aggregate {
    let name = m.name();
    if name.contains("_peak") || name.contains("_max") {
        Aggregate::Max
    } else if name.contains("_min") {
        Aggregate::Min
    } else {
        Aggregate::Mean
    }
}
