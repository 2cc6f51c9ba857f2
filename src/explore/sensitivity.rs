//! `frictionmap sensitivity`: Sobol' indices (Saltelli design) or Morris screening of an output
//! of interest over a scenario's `[space]`, evaluated as batches on the engine, written as
//! `indices.csv` and `samples.csv` (every evaluated point, so the indices can be recomputed with
//! another tool) and a bar chart.

use super::design::{saltelli, SaltelliBlock};
use super::morris::{morris, morris_analyze};
use super::sobol_indices::sobol_analyze;
use super::study::{evaluate, points_from_unit, Objective};
use crate::error::Error;
use crate::params::ParamValues;
use crate::run::output::format_value;
use crate::run::Backend;
use crate::scenario::{Range, Scenario};

/// The sensitivity methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// First-order and total Sobol' indices from a Saltelli design of N (d + 2) points.
    Sobol,
    /// Morris elementary effects from r trajectories of d + 1 points on a p-level grid.
    Morris,
}

/// Settings of a sensitivity study.
#[derive(Clone, Debug)]
pub struct Settings {
    pub method: Method,
    /// Sobol': base sample N (a power of two). Morris: trajectories r.
    pub samples: usize,
    /// Morris grid levels p (even).
    pub levels: usize,
    pub seed: u64,
    /// Bootstrap resamples for the confidence intervals.
    pub bootstrap: usize,
}

/// Sobol' base samples N (a power of two; N (d + 2) runs), as many as the sequence provides.
pub const MAX_SOBOL_SAMPLES: usize = super::design::SOBOL_MAX_POINTS;
/// Morris trajectories r (r (d + 1) runs).
pub const MAX_TRAJECTORIES: usize = 100_000;
/// Morris grid levels p.
pub const MAX_LEVELS: usize = 1000;
/// Bootstrap resamples of the confidence intervals.
pub const MAX_BOOTSTRAP: usize = 100_000;

impl Settings {
    /// Refuses sizes that cannot give indices or would not fit in memory, before anything is
    /// sampled; the message names the option, the value and the allowed range.
    pub fn check(&self) -> Result<(), Error> {
        let n = self.samples;
        match self.method {
            Method::Sobol => {
                if !(2..=MAX_SOBOL_SAMPLES).contains(&n) || !n.is_power_of_two() {
                    return Err(Error::input(format!(
                        "--samples = {n} is not allowed; Sobol' needs a power of two with 2 ≤ N ≤ {MAX_SOBOL_SAMPLES}"
                    )));
                }
            }
            Method::Morris => {
                if !(2..=MAX_TRAJECTORIES).contains(&n) {
                    return Err(Error::input(format!(
                        "--samples = {n} is not allowed; Morris needs 2 ≤ trajectories ≤ {MAX_TRAJECTORIES}"
                    )));
                }
                let p = self.levels;
                if !(2..=MAX_LEVELS).contains(&p) || !p.is_multiple_of(2) {
                    return Err(Error::input(format!(
                        "--levels = {p} is not allowed; expected an even number with 2 ≤ levels ≤ {MAX_LEVELS}"
                    )));
                }
            }
        }
        if !(1..=MAX_BOOTSTRAP).contains(&self.bootstrap) {
            return Err(Error::input(format!(
                "--bootstrap = {} is not allowed; expected 1 ≤ bootstrap ≤ {MAX_BOOTSTRAP}",
                self.bootstrap
            )));
        }
        Ok(())
    }
}

/// One row of `indices.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct IndexRow {
    pub parameter: String,
    /// `S1`, `ST`, `mu`, `mu_star` or `sigma`.
    pub index: String,
    pub value: f64,
    pub ci: Option<(f64, f64)>,
}

/// The result of a study.
#[derive(Clone, Debug)]
pub struct Sensitivity {
    pub objective: String,
    pub axes: Vec<Range>,
    pub indices: Vec<IndexRow>,
    /// (label columns, point, value) of every evaluated point, in evaluation order.
    pub samples: Vec<(Vec<String>, ParamValues, f64)>,
    pub sample_label_columns: Vec<&'static str>,
    /// With several seeds per point, each sample's standard error over its seeds (its value
    /// is then their mean); `None` with one seed.
    pub sample_se: Option<Vec<Option<f64>>>,
    /// What was run (steps, instances, distinct instances computed, time).
    pub stats: super::study::RunStats,
}

fn space(scenario: &Scenario) -> Result<Vec<Range>, Error> {
    if scenario.space.is_empty() {
        return Err(Error::input(
            "a sensitivity study needs a [space] table with at least one parameter range, \
             e.g. mu = { from = 0.2, to = 0.6 }",
        ));
    }
    Ok(scenario.space.clone())
}

fn require_finite(values: &[f64], objective: &Objective) -> Result<(), Error> {
    let bad: Vec<usize> = (0..values.len())
        .filter(|&i| !values[i].is_finite())
        .collect();
    if bad.is_empty() {
        return Ok(());
    }
    Err(Error::input(format!(
        "{} of {} points gave no value of `{}` (an instance diverged, or the baseline is 0), first at sample {}; \
         narrow the [space] or lower dt",
        bad.len(),
        values.len(),
        objective.label(),
        bad[0]
    )))
}

/// Runs a study.
pub fn run(
    scenario: &Scenario,
    objective: &Objective,
    settings: &Settings,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<Sensitivity, Error> {
    settings.check()?;
    let axes = space(scenario)?;
    let d = axes.len();
    let names: Vec<String> = axes.iter().map(|a| a.param.name().to_string()).collect();
    match settings.method {
        Method::Sobol => {
            let design = saltelli(settings.samples, d, settings.seed)?;
            let rows: Vec<(Vec<String>, Vec<f64>)> = design
                .rows()
                .map(|r| {
                    let label = match r.block {
                        SaltelliBlock::A => "A".to_string(),
                        SaltelliBlock::B => "B".to_string(),
                        SaltelliBlock::Ab(i) => format!("AB:{}", names[i]),
                    };
                    (vec![label], r.point.to_vec())
                })
                .collect();
            let unit: Vec<Vec<f64>> = rows.iter().map(|r| r.1.clone()).collect();
            let points = points_from_unit(scenario, &axes, &unit);
            let (evals, stats) = evaluate(scenario, objective, &points, backend, progress)?;
            let values: Vec<f64> = evals.iter().map(|e| e.value).collect();
            require_finite(&values, objective)?;
            let (f_a, f_b, f_ab) = design.split_outputs(&values)?;
            let idx = sobol_analyze(&f_a, &f_b, &f_ab, settings.bootstrap, settings.seed)?;
            let mut indices = Vec::new();
            for (i, name) in names.iter().enumerate() {
                indices.push(IndexRow {
                    parameter: name.clone(),
                    index: "S1".into(),
                    value: idx.s1[i],
                    ci: Some(idx.s1_ci[i]),
                });
                indices.push(IndexRow {
                    parameter: name.clone(),
                    index: "ST".into(),
                    value: idx.st[i],
                    ci: Some(idx.st_ci[i]),
                });
            }
            let samples = rows
                .into_iter()
                .zip(points)
                .zip(values)
                .map(|((r, p), v)| (r.0, p, v))
                .collect();
            Ok(Sensitivity {
                objective: objective.label(),
                axes,
                indices,
                samples,
                sample_label_columns: vec!["matrix"],
                sample_se: (objective.seeds > 1).then(|| evals.iter().map(|e| e.se).collect()),
                stats,
            })
        }
        Method::Morris => {
            let design = morris(settings.samples, d, settings.levels, settings.seed)?;
            let points = points_from_unit(scenario, &axes, &design.points);
            let (evals, stats) = evaluate(scenario, objective, &points, backend, progress)?;
            let values: Vec<f64> = evals.iter().map(|e| e.value).collect();
            require_finite(&values, objective)?;
            let idx = morris_analyze(&design, &values, settings.bootstrap, settings.seed)?;
            let mut indices = Vec::new();
            for (i, name) in names.iter().enumerate() {
                indices.push(IndexRow {
                    parameter: name.clone(),
                    index: "mu".into(),
                    value: idx.mu[i],
                    ci: None,
                });
                indices.push(IndexRow {
                    parameter: name.clone(),
                    index: "mu_star".into(),
                    value: idx.mu_star[i],
                    ci: Some(idx.mu_star_ci[i]),
                });
                indices.push(IndexRow {
                    parameter: name.clone(),
                    index: "sigma".into(),
                    value: idx.sigma[i],
                    ci: None,
                });
            }
            let samples = design
                .labels()
                .zip(points)
                .zip(values)
                .map(|((t, p), v)| (vec![t.0.to_string(), t.1.to_string()], p, v))
                .collect();
            Ok(Sensitivity {
                objective: objective.label(),
                axes,
                indices,
                samples,
                sample_label_columns: vec!["trajectory", "step"],
                sample_se: (objective.seeds > 1).then(|| evals.iter().map(|e| e.se).collect()),
                stats,
            })
        }
    }
}

impl Sensitivity {
    /// `indices.csv`: parameter,index,value,ci_low,ci_high.
    pub fn indices_csv(&self) -> Result<Vec<u8>, Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let err = |e: csv::Error| Error::input(format!("writing indices.csv: {e}"));
        w.write_record(["parameter", "index", "value", "ci_low", "ci_high"])
            .map_err(err)?;
        for r in &self.indices {
            let (lo, hi) =
                r.ci.map(|(a, b)| (format_value(a), format_value(b)))
                    .unwrap_or_default();
            w.write_record([
                r.parameter.clone(),
                r.index.clone(),
                format_value(r.value),
                lo,
                hi,
            ])
            .map_err(err)?;
        }
        w.into_inner()
            .map_err(|e| Error::input(format!("writing indices.csv: {e}")))
    }

    /// `samples.csv`: sample, the design's labels (matrix, or trajectory and step), the space
    /// parameters, the output.
    pub fn samples_csv(&self) -> Result<Vec<u8>, Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let err = |e: csv::Error| Error::input(format!("writing samples.csv: {e}"));
        let mut header = vec!["sample".to_string()];
        header.extend(self.sample_label_columns.iter().map(|s| s.to_string()));
        header.extend(self.axes.iter().map(|a| a.param.name().to_string()));
        header.push(self.objective.clone());
        if self.sample_se.is_some() {
            header.push(format!("{}_se", self.objective));
        }
        w.write_record(&header).map_err(err)?;
        for (i, (labels, p, v)) in self.samples.iter().enumerate() {
            let mut row = vec![i.to_string()];
            row.extend(labels.iter().cloned());
            row.extend(self.axes.iter().map(|a| format_value(p[a.param])));
            row.push(format_value(*v));
            if let Some(se) = &self.sample_se {
                row.push(se[i].map(format_value).unwrap_or_default());
            }
            w.write_record(&row).map_err(err)?;
        }
        w.into_inner()
            .map_err(|e| Error::input(format!("writing samples.csv: {e}")))
    }
}
