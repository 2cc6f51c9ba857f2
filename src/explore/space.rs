//! A scenario's `[space]` sampled: unit-cube designs mapped onto the space's ranges over the
//! fixed values, and the `[design]` that `simulate` runs instead of a sweep.

use super::design::{self, map_unit};
use crate::error::Error;
use crate::params::ParamValues;
use crate::run::Job;
use crate::scenario::{check_consistency, DesignMethod, DesignSpec, Range, Scenario};

/// Maps unit-cube points onto the scenario's fixed values with the `[space]` axes varied.
pub fn points_from_unit(
    scenario: &Scenario,
    axes: &[Range],
    unit: &[Vec<f64>],
) -> Vec<ParamValues> {
    unit.iter()
        .map(|u| {
            let mut p = scenario.fixed;
            for (axis, &x) in axes.iter().zip(u) {
                p[axis.param] = map_unit(x, axis.from, axis.to, axis.log);
            }
            p
        })
        .collect()
}

/// The run of a `[design]` over the `[space]`: its unit-cube points, kept as coordinates and
/// mapped point by point as the run reaches them (every point is checked first).
pub fn design_job(scenario: &Scenario, d: &DesignSpec) -> Result<Job, Error> {
    use rayon::prelude::*;
    let unit = design_unit(scenario, d)?;
    // Every point checked on every core; the first bad one (in order) is named.
    let point = |u: &[f64]| {
        let mut p = scenario.fixed;
        for (axis, &x) in scenario.space.iter().zip(u) {
            p[axis.param] = map_unit(x, axis.from, axis.to, axis.log);
        }
        p
    };
    if let Some(i) = unit
        .par_iter()
        .position_first(|u| check_consistency(&point(u)).is_err())
    {
        return Err(check_consistency(&point(&unit[i]))
            .expect_err("the point was just refused")
            .context(format!("design point {i}")));
    }
    let flat: Vec<f64> = unit.into_iter().flatten().collect();
    Ok(scenario.job_at_unit(scenario.space.clone(), flat))
}

/// A `[design]`'s points in the unit cube (its size was checked when it was parsed).
fn design_unit(scenario: &Scenario, d: &DesignSpec) -> Result<Vec<Vec<f64>>, Error> {
    let dims = scenario.space.len();
    Ok(match d.method {
        DesignMethod::Grid => design::grid(d.samples, dims)
            .map_err(|e| e.context(format!("design.samples = {}", d.samples)))?,
        DesignMethod::Random => design::random(d.samples, dims, d.seed),
        DesignMethod::Lhs => design::lhs(d.samples, dims, d.seed),
        DesignMethod::Sobol => design::sobol(d.samples, dims, d.seed)
            .map_err(|e| e.context(format!("design.samples = {}", d.samples)))?,
    })
}

/// The run of a scenario: its `[design]`'s points (when it has one and no `--params` CSV
/// replaces them), else its sweep or CSV rows.
pub fn simulate_job(
    scenario: &Scenario,
    params_csv: Option<&std::path::Path>,
) -> Result<Job, Error> {
    match (&scenario.design, params_csv) {
        (Some(d), None) => design_job(scenario, d),
        _ => scenario.job(params_csv),
    }
}
