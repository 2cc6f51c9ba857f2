//! `frictionmap map`: a 2-D robustness map of an output of interest on an N × N grid over two
//! `[space]` ranges (linear or log axes), the other parameters fixed. With a baseline case the
//! output is a ratio and the map's z = 1 contour is where the friction damper and the baseline
//! break even.

use super::study::{evaluate, Evaluation, Objective};
use crate::error::Error;
use crate::params::{Param, ParamValues};
use crate::run::output::format_value;
use crate::run::Backend;
use crate::scenario::{spaced, Range, Scenario};

/// A computed map.
#[derive(Clone, Debug)]
pub struct Map {
    pub objective: Objective,
    pub x: Range,
    pub y: Range,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    /// evaluations[iy][ix]
    pub evaluations: Vec<Vec<Evaluation>>,
    /// What was run (steps, instances, distinct instances computed, time).
    pub stats: super::study::RunStats,
}

fn axis(scenario: &Scenario, p: &str, flag: &str) -> Result<Range, Error> {
    let param = Param::from_name(p).ok_or_else(|| {
        let hint = crate::params::suggest(p, crate::params::PARAMS.iter().map(|s| s.name))
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        Error::input(format!("{flag} `{p}` is not a parameter{hint}"))
    })?;
    scenario.space.iter().find(|r| r.param == param).cloned().ok_or_else(|| {
        if scenario.sweep.iter().any(|a| a.param == param) {
            return Error::input(format!(
                "{flag} `{p}` is a condition of the scenario's [sweep]; a map axis cannot also be swept: move `{p}` from the [sweep] into the [space] as {p} = {{ from = …, to = … }}"
            ));
        }
        let names: Vec<&str> = scenario.space.iter().map(|r| r.param.name()).collect();
        Error::input(format!(
            "{flag} `{p}` has no range in the scenario's [space] (it has: {}); add e.g. {p} = {{ from = …, to = … }}",
            if names.is_empty() { "nothing".to_string() } else { names.join(", ") }
        ))
    })
}

/// Grid points per axis a map may have.
pub const MAX_STEPS: usize = 1000;

/// Refuses a grid size before anything is built.
pub fn check_steps(steps: usize) -> Result<(), Error> {
    if !(2..=MAX_STEPS).contains(&steps) {
        return Err(Error::input(format!(
            "--steps = {steps} is not allowed; expected 2 ≤ steps ≤ {MAX_STEPS}"
        )));
    }
    Ok(())
}

/// Computes a map on a `steps` × `steps` grid.
/// The two ranges of the `[space]` a map spans, checked (before any backend is opened).
pub fn axes(scenario: &Scenario, x: &str, y: &str) -> Result<(Range, Range), Error> {
    let xr = axis(scenario, x, "--x")?;
    let yr = axis(scenario, y, "--y")?;
    if xr.param == yr.param {
        return Err(Error::input(format!(
            "--x and --y are both `{x}`; a map needs two parameters"
        )));
    }
    Ok((xr, yr))
}

pub fn run(
    scenario: &Scenario,
    objective: &Objective,
    x: &str,
    y: &str,
    steps: usize,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<Map, Error> {
    let (xr, yr) = axes(scenario, x, y)?;
    check_steps(steps)?;
    let xs = spaced(xr.from, xr.to, steps, xr.log);
    let ys = spaced(yr.from, yr.to, steps, yr.log);
    let mut points: Vec<ParamValues> = Vec::with_capacity(steps * steps);
    for &yv in &ys {
        for &xv in &xs {
            let mut p = scenario.fixed;
            p[xr.param] = xv;
            p[yr.param] = yv;
            points.push(p);
        }
    }
    let (evals, stats) = evaluate(scenario, objective, &points, backend, progress)?;
    let evaluations = evals.chunks(steps).map(|row| row.to_vec()).collect();
    Ok(Map {
        objective: objective.clone(),
        x: xr,
        y: yr,
        xs,
        ys,
        evaluations,
        stats,
    })
}

impl Map {
    /// z[iy][ix] of the output (NaN where there is none).
    pub fn values(&self) -> Vec<Vec<f64>> {
        self.evaluations
            .iter()
            .map(|r| r.iter().map(|e| e.value).collect())
            .collect()
    }

    /// hatch[iy][ix]: the cell's 95 % interval over the seeds contains `level` (empty without
    /// replicates).
    pub fn straddles(&self, level: f64) -> Vec<Vec<bool>> {
        if self.objective.seeds <= 1 {
            return vec![];
        }
        self.evaluations
            .iter()
            .map(|r| {
                r.iter()
                    .map(|e| e.ci95.is_some_and(|(lo, hi)| lo <= level && level <= hi))
                    .collect()
            })
            .collect()
    }

    /// `map.csv`: x, y, the output, the raw metric of each case (with several seeds, their
    /// means over the seeds, then the output's standard error and 95 % interval; over a
    /// `[sweep]`, each aggregated over its conditions like the output).
    pub fn csv(&self) -> Result<Vec<u8>, Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let err = |e: csv::Error| Error::input(format!("writing map.csv: {e}"));
        // Over a [sweep], each case's metric is aggregated like the output: max(M):case.
        let metric = match self.objective.over_sweep {
            Some(a) => format!("{}({})", a.name(), self.objective.metric.name()),
            None => self.objective.metric.name().to_string(),
        };
        let mut header = vec![
            self.x.param.name().to_string(),
            self.y.param.name().to_string(),
            self.objective.label(),
        ];
        if let Some(b) = &self.objective.baseline {
            header.push(format!(
                "{metric}:{}",
                self.objective.case.clone().unwrap_or_default()
            ));
            header.push(format!("{metric}:{b}"));
        }
        let seeds = self.objective.seeds > 1;
        if seeds {
            let label = self.objective.label();
            header.extend([
                format!("{label}_se"),
                format!("{label}_ci_low"),
                format!("{label}_ci_high"),
            ]);
        }
        w.write_record(&header).map_err(err)?;
        let cell = |v: Option<f64>| {
            v.filter(|x| x.is_finite())
                .map(format_value)
                .unwrap_or_default()
        };
        for (iy, row) in self.evaluations.iter().enumerate() {
            for (ix, e) in row.iter().enumerate() {
                let mut r = vec![
                    format_value(self.xs[ix]),
                    format_value(self.ys[iy]),
                    cell(Some(e.value)),
                ];
                if self.objective.baseline.is_some() {
                    r.push(cell(e.case_metric));
                    r.push(cell(e.baseline_metric));
                }
                if seeds {
                    r.push(cell(e.se));
                    r.push(cell(e.ci95.map(|c| c.0)));
                    r.push(cell(e.ci95.map(|c| c.1)));
                }
                w.write_record(&r).map_err(err)?;
            }
        }
        w.into_inner()
            .map_err(|e| Error::input(format!("writing map.csv: {e}")))
    }
}
