//! The `[space]` table (parameter ranges for the exploration commands) and the `[design]`
//! table (how `simulate` samples that space instead of a sweep): parsed and checked here,
//! sampled by the exploration layer.

use super::keys::{
    as_choice, as_number, check_range, checked_param, lookup_param, parse_scale, unknown_key,
};
use super::sweep::Axis;
use crate::error::Error;
use crate::params::Param;
use toml::Table;

/// Points a `[design]` may have (every point is held in memory while it is sampled).
pub const MAX_DESIGN_POINTS: u64 = 10_000_000;

/// A range of a design space (`[space]`, used by the exploration commands).
#[derive(Clone, Debug, PartialEq)]
pub struct Range {
    pub param: Param,
    pub from: f64,
    pub to: f64,
    pub log: bool,
}

/// How `simulate` samples the `[space]` (`[design]` table): instead of a sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DesignMethod {
    /// A cartesian grid with `samples` points per axis.
    Grid,
    Random,
    /// Latin hypercube.
    Lhs,
    /// Owen-scrambled Sobol' sequence.
    Sobol,
}

/// A `[design]` table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DesignSpec {
    pub method: DesignMethod,
    pub samples: usize,
    pub seed: u64,
}

/// Parses the `[space]` table.
pub(super) fn parse_space(t: &Table) -> Result<Vec<Range>, Error> {
    let mut space = Vec::new();
    for (k, v) in t {
        let key = format!("space.{k}");
        let p = lookup_param("space.", k)?;
        let t = v.as_table().ok_or_else(|| {
            Error::input(format!(
                "`{key}` must be {{ from, to[, scale = \"log\"] }}, found {}",
                v.type_str()
            ))
        })?;
        for kk in t.keys() {
            if !["from", "to", "scale"].contains(&kk.as_str()) {
                return Err(unknown_key(
                    &format!("{key}."),
                    kk,
                    &["from", "to", "scale"],
                ));
            }
        }
        let get = |name: &str| -> Result<f64, Error> {
            let v = t
                .get(name)
                .ok_or_else(|| Error::input(format!("`{key}` needs `{name}`")))?;
            as_number(&format!("{key}.{name}"), v)
        };
        let (from, to) = (get("from")?, get("to")?);
        let log = parse_scale(&key, t)?;
        check_range(&key, from, to, log)?;
        checked_param(&key, p, from)?;
        checked_param(&key, p, to)?;
        space.push(Range {
            param: p,
            from,
            to,
            log,
        });
    }
    Ok(space)
}

/// Parses the `[design]` table.
pub(super) fn parse_design(
    t: &Table,
    space: &[Range],
    sweep: &[Axis],
) -> Result<DesignSpec, Error> {
    for k in t.keys() {
        if !["method", "samples", "seed"].contains(&k.as_str()) {
            return Err(unknown_key("design.", k, &["method", "samples", "seed"]));
        }
    }
    let method = match t.get("method") {
        Some(v) => as_choice(
            "design.method",
            v,
            |s| match s {
                "grid" => Some(DesignMethod::Grid),
                "random" => Some(DesignMethod::Random),
                "lhs" => Some(DesignMethod::Lhs),
                "sobol" => Some(DesignMethod::Sobol),
                _ => None,
            },
            "grid | random | lhs | sobol",
        )?,
        None => {
            return Err(Error::input(
                "`[design]` needs `method` (grid | random | lhs | sobol)",
            ))
        }
    };
    let whole = |key: &str, default: Option<f64>, min: f64, max: f64| -> Result<f64, Error> {
        let v = match (t.get(key), default) {
            (Some(v), _) => as_number(&format!("design.{key}"), v)?,
            (None, Some(d)) => d,
            (None, None) => return Err(Error::input(format!("`[design]` needs `{key}`"))),
        };
        if v.fract() != 0.0 || v < min || v > max {
            return Err(Error::input(format!(
                "`design.{key}` = {v} must be a whole number between {min} and {max}"
            )));
        }
        Ok(v)
    };
    let samples = whole("samples", None, 1.0, MAX_DESIGN_POINTS as f64)? as usize;
    let points = match method {
        DesignMethod::Grid => u32::try_from(space.len())
            .ok()
            .and_then(|d| (samples as u64).checked_pow(d)),
        _ => Some(samples as u64),
    };
    if points.is_none_or(|n| n > MAX_DESIGN_POINTS) {
        return Err(Error::input(format!(
            "`design.samples` = {samples} gives {} points{}; expected at most {MAX_DESIGN_POINTS}",
            points.map_or("too many".to_string(), |n| n.to_string()),
            if method == DesignMethod::Grid {
                format!(" (a grid of samples^{} over the [space])", space.len())
            } else {
                String::new()
            }
        )));
    }
    let seed = whole("seed", Some(1.0), 0.0, 1e9)? as u64;
    if space.is_empty() {
        return Err(Error::input(
            "`[design]` samples the [space] table, which is missing or empty",
        ));
    }
    if !sweep.is_empty() {
        return Err(Error::input(
            "a scenario takes either [sweep] or [design], not both",
        ));
    }
    Ok(DesignSpec {
        method,
        samples,
        seed,
    })
}
