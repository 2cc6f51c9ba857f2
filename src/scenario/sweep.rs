//! The `[sweep]` table: one axis per parameter, a list of values or `{ from, to, steps[, scale]
//! }`, every value checked against the parameter's bounds, and the size of the cartesian grid
//! counted before anything is expanded.

use super::keys::{as_number, check_range, checked_param, parse_scale, unknown_key};
use crate::error::Error;
use crate::params::Param;
use toml::Value;

/// Values one sweep axis may have: an axis of 10⁶ values is already a large run.
pub const MAX_AXIS_STEPS: u64 = 1_000_000;
/// Instances one scenario may expand to (cases × the sweep's grid); a run streams them, but
/// past 10⁹ it would not end.
pub const MAX_INSTANCES: u64 = 1_000_000_000;

/// One axis of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub param: Param,
    pub values: Vec<f64>,
}

/// Parses the values of a sweep axis: a list, or `{from, to, steps[, scale]}`. The range and
/// the count are checked before any value is generated.
pub(super) fn sweep_values(key: &str, p: Param, v: &Value) -> Result<Vec<f64>, Error> {
    let values = match v {
        Value::Array(items) => items
            .iter()
            .map(|x| as_number(key, x))
            .collect::<Result<Vec<_>, _>>()?,
        Value::Table(t) => {
            const KEYS: &[&str] = &["from", "to", "steps", "scale"];
            for k in t.keys() {
                if !KEYS.contains(&k.as_str()) {
                    return Err(unknown_key(&format!("{key}."), k, KEYS));
                }
            }
            let get = |name: &str| -> Result<f64, Error> {
                let v = t.get(name).ok_or_else(|| {
                    Error::input(format!(
                        "`{key}` needs `{name}` (a range is {{ from, to, steps[, scale = \"log\"] }})"
                    ))
                })?;
                as_number(&format!("{key}.{name}"), v)
            };
            let (from, to, steps) = (get("from")?, get("to")?, get("steps")?);
            let log = parse_scale(key, t)?;
            if steps.fract() != 0.0 || !(1.0..=MAX_AXIS_STEPS as f64).contains(&steps) {
                return Err(Error::input(format!(
                    "`{key}.steps` = {steps} is not allowed; expected a whole number with 1 ≤ steps ≤ {MAX_AXIS_STEPS}"
                )));
            }
            check_range(key, from, to, log)?;
            checked_param(&format!("{key}.from"), p, from)?;
            checked_param(&format!("{key}.to"), p, to)?;
            spaced(from, to, steps as usize, log)
                .into_iter()
                .map(round_sig12)
                .collect()
        }
        other => {
            return Err(Error::input(format!(
                "`{key}` = {other} has the wrong type ({}); expected a list of numbers or {{ from, to, steps }}",
                other.type_str()
            )))
        }
    };
    if values.is_empty() {
        return Err(Error::input(format!(
            "`{key}` is an empty sweep; give at least one value"
        )));
    }
    for x in &values {
        checked_param(key, p, *x)?;
    }
    Ok(values)
}

/// The number of instances of `cases` cases crossed with the sweep's grid, refused past
/// [`MAX_INSTANCES`].
pub(super) fn count_instances(cases: usize, sweep: &[Axis]) -> Result<usize, Error> {
    let count = sweep
        .iter()
        .try_fold(cases.max(1) as u64, |n, a| {
            n.checked_mul(a.values.len() as u64)
        })
        .filter(|&n| n <= MAX_INSTANCES);
    match count {
        Some(n) => Ok(n as usize),
        None => {
            let sizes: Vec<String> = sweep
                .iter()
                .map(|a| format!("{} × {}", a.values.len(), a.param.name()))
                .collect();
            Err(Error::input(format!(
                "`[sweep]` gives {} case(s) × {} instances, more than the {MAX_INSTANCES} allowed; use fewer steps",
                cases.max(1),
                sizes.join(" × ")
            )))
        }
    }
}

/// Rounds to 12 significant digits, so that 0.8 + 4·0.1 is written as 1.2, not 1.2000000000000002.
fn round_sig12(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}

/// `n` points from `from` to `to`, both included, evenly spaced on a linear or log scale.
pub fn spaced(from: f64, to: f64, n: usize, log: bool) -> Vec<f64> {
    if n == 1 {
        return vec![from];
    }
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64;
            if log {
                (from.ln() + s * (to.ln() - from.ln())).exp()
            } else {
                from + s * (to - from)
            }
        })
        .collect()
}
