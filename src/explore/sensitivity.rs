//! `frictionmap sensitivity`: Sobol' indices (Saltelli design) or Morris screening of an output
//! of interest over a scenario's `[space]`, evaluated as batches on the engine, written as
//! `indices.csv` and `samples.csv` (every evaluated point, so the indices can be recomputed with
//! another tool) and a bar chart.

use super::design::saltelli;
use super::morris::{morris, morris_analyze};
use super::sobol_indices::sobol_analyze;
#[cfg(doc)]
use super::study::points_from_unit;
use super::study::{evaluate_source, Objective, PartOf, PointSource};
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
/// Morris grid levels p when `--levels` is not given.
pub const DEFAULT_LEVELS: usize = 4;
/// Bootstrap resamples of the confidence intervals.
pub const MAX_BOOTSTRAP: usize = 100_000;

impl Settings {
    /// The runs of the design over d parameters: N (d + 2) for Sobol', r (d + 1) for Morris.
    pub fn design_size(&self, d: usize) -> usize {
        match self.method {
            Method::Sobol => self.samples * (d + 2),
            Method::Morris => self.samples * (d + 1),
        }
    }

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
    /// (label columns, the axes' values, value) of every evaluated point, in evaluation order.
    pub samples: Vec<(Vec<String>, Vec<f64>, f64)>,
    /// The first sample's number in the design (0 unless this is a shard's part).
    pub first_sample: usize,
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

fn require_finite_labelled(values: &[f64], label: &str) -> Result<(), Error> {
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
        label,
        bad[0]
    )))
}

/// One index of a parameter: its name in indices.csv, its value and its interval.
type IndexValue<'a> = (&'a str, f64, Option<(f64, f64)>);

/// The rows of indices.csv for one parameter.
fn index_rows(name: &str, items: &[IndexValue]) -> Vec<IndexRow> {
    items
        .iter()
        .map(|&(index, value, ci)| IndexRow {
            parameter: name.to_string(),
            index: index.into(),
            value,
            ci,
        })
        .collect()
}

/// A study's design: its points in evaluation order, each with its labels in samples.csv,
/// kept as unit-cube coordinates (`axes.len()` a point) and mapped onto the ranges point by
/// point ([`PointSource`]), so that a study of 10⁶ rows holds 8 bytes a coordinate, not 66
/// parameters a row.
pub struct Design {
    pub axes: Vec<Range>,
    pub label_columns: Vec<&'static str>,
    unit: Vec<f64>,
    fixed: ParamValues,
    kind: DesignKind,
}

enum DesignKind {
    /// Saltelli's rows A, B, AB:0 … AB:d−1, N each.
    Sobol {
        n: usize,
    },
    Morris(super::morris::MorrisDesign),
}

impl Design {
    /// Rows of the design.
    pub fn len(&self) -> usize {
        self.unit.len() / self.axes.len().max(1)
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Row i's point: the fixed values with each axis at its coordinate (the arithmetic of
    /// [`points_from_unit`]).
    pub fn point(&self, i: usize) -> ParamValues {
        let d = self.axes.len();
        let mut p = self.fixed;
        for (axis, &x) in self.axes.iter().zip(&self.unit[i * d..(i + 1) * d]) {
            p[axis.param] = super::design::map_unit(x, axis.from, axis.to, axis.log);
        }
        p
    }
    /// Row i's values of the axes, in the axes' order (its columns in samples.csv).
    pub fn coordinates(&self, i: usize) -> Vec<f64> {
        let p = self.point(i);
        self.axes.iter().map(|a| p[a.param]).collect()
    }
    /// Row i's labels in samples.csv: its matrix (`A`, `B`, `AB:<parameter>`), or its
    /// trajectory and step.
    pub fn labels(&self, i: usize) -> Vec<String> {
        match &self.kind {
            DesignKind::Sobol { n } => vec![match i / n {
                0 => "A".to_string(),
                1 => "B".to_string(),
                k => format!("AB:{}", self.axes[k - 2].param.name()),
            }],
            DesignKind::Morris(m) => {
                let (t, step) = m.label(i);
                vec![t.to_string(), step.to_string()]
            }
        }
    }
}

impl PointSource for Design {
    fn len(&self) -> usize {
        Design::len(self)
    }
    fn points(&self, range: std::ops::Range<usize>) -> Vec<ParamValues> {
        range.map(|i| self.point(i)).collect()
    }
    /// The design's coordinates (8 bytes each), the sample kept for samples.csv (its labels
    /// and coordinates, two small vectors) and its row as text (about 12 characters a
    /// number).
    fn held_bytes_per_point(&self) -> u64 {
        let d = self.axes.len() as u64;
        8 * d + (100 + 8 * d) + (40 + 12 * d)
    }
}

/// The design of a study (the same for every shard of it: it depends on the scenario and the
/// settings alone).
pub fn design(scenario: &Scenario, settings: &Settings) -> Result<Design, Error> {
    settings.check()?;
    let axes = space(scenario)?;
    let d = axes.len();
    match settings.method {
        Method::Sobol => {
            let design = saltelli(settings.samples, d, settings.seed)?;
            let mut unit = Vec::with_capacity(design.len() * d);
            for r in design.rows() {
                unit.extend_from_slice(r.point);
            }
            Ok(Design {
                axes,
                label_columns: vec!["matrix"],
                unit,
                fixed: scenario.fixed,
                kind: DesignKind::Sobol { n: design.n() },
            })
        }
        Method::Morris => {
            let design = morris(settings.samples, d, settings.levels, settings.seed)?;
            let unit = design.points.iter().flatten().copied().collect();
            Ok(Design {
                axes,
                label_columns: vec!["trajectory", "step"],
                unit,
                fixed: scenario.fixed,
                kind: DesignKind::Morris(design),
            })
        }
    }
}

/// Runs a study.
pub fn run(
    scenario: &Scenario,
    objective: &Objective,
    settings: &Settings,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<Sensitivity, Error> {
    let design = design(scenario, settings)?;
    let part = evaluate_part(
        scenario,
        objective,
        &design,
        0..design.len(),
        backend,
        progress,
    )?;
    part.analysed(&design, settings)
}

/// Evaluates the samples `range` of a design (a shard's part, or all of them) without
/// computing indices: `indices` is empty.
pub fn evaluate_part(
    scenario: &Scenario,
    objective: &Objective,
    design: &Design,
    range: std::ops::Range<usize>,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<Sensitivity, Error> {
    let part = PartOf {
        inner: design,
        range: range.clone(),
    };
    let (evals, stats) = if range.is_empty() {
        (Vec::new(), super::study::RunStats::none())
    } else {
        evaluate_source(scenario, objective, &part, backend, progress)?
    };
    let samples = range
        .clone()
        .zip(&evals)
        .map(|(i, e)| (design.labels(i), design.coordinates(i), e.value))
        .collect();
    Ok(Sensitivity {
        objective: objective.label(),
        axes: design.axes.clone(),
        indices: Vec::new(),
        samples,
        first_sample: range.start,
        sample_label_columns: design.label_columns.clone(),
        sample_se: (objective.seeds > 1).then(|| evals.iter().map(|e| e.se).collect()),
        stats,
    })
}

impl Sensitivity {
    /// The indices of a study whose samples are all here (in the design's order).
    pub fn analysed(mut self, design: &Design, settings: &Settings) -> Result<Sensitivity, Error> {
        if self.first_sample != 0 || self.samples.len() != design.len() {
            return Err(Error::input(format!(
                "the indices need all {} samples of the design; {} are here, from sample {}",
                design.len(),
                self.samples.len(),
                self.first_sample
            )));
        }
        let values: Vec<f64> = self.samples.iter().map(|s| s.2).collect();
        require_finite_labelled(&values, &self.objective)?;
        let names: Vec<String> = design
            .axes
            .iter()
            .map(|a| a.param.name().to_string())
            .collect();
        let mut indices = Vec::new();
        match &design.kind {
            DesignKind::Sobol { n } => {
                // Rows A, B, then AB:i for each input, N each (the length was checked above).
                let n = *n;
                let f_a = values[..n].to_vec();
                let f_b = values[n..2 * n].to_vec();
                let f_ab: Vec<Vec<f64>> = values[2 * n..].chunks(n).map(<[f64]>::to_vec).collect();
                let idx = sobol_analyze(&f_a, &f_b, &f_ab, settings.bootstrap, settings.seed)?;
                for (i, name) in names.iter().enumerate() {
                    indices.extend(index_rows(
                        name,
                        &[
                            ("S1", idx.s1[i], Some(idx.s1_ci[i])),
                            ("ST", idx.st[i], Some(idx.st_ci[i])),
                        ],
                    ));
                }
            }
            DesignKind::Morris(d) => {
                let idx = morris_analyze(d, &values, settings.bootstrap, settings.seed)?;
                for (i, name) in names.iter().enumerate() {
                    indices.extend(index_rows(
                        name,
                        &[
                            ("mu", idx.mu[i], None),
                            ("mu_star", idx.mu_star[i], Some(idx.mu_star_ci[i])),
                            ("sigma", idx.sigma[i], None),
                        ],
                    ));
                }
            }
        }
        self.indices = indices;
        Ok(self)
    }

    /// The samples of a design read back from its samples.csv (a merged table of shards, or
    /// an unsharded run's): every row must be the design's, in order, with the same labels and
    /// parameter values as this scenario and these settings give; the outputs are read as
    /// written (shortest round-trip digits, so exactly).
    pub fn from_samples_csv(
        text: &str,
        file: &std::path::Path,
        design: &Design,
        objective: &Objective,
    ) -> Result<Sensitivity, Error> {
        let expected = Sensitivity {
            objective: objective.label(),
            axes: design.axes.clone(),
            indices: Vec::new(),
            samples: Vec::new(),
            first_sample: 0,
            sample_label_columns: design.label_columns.clone(),
            sample_se: (objective.seeds > 1).then(Vec::new),
            stats: super::study::RunStats::none(),
        };
        let header = expected.samples_header();
        let at = |row: usize, why: String| super::study::row_error(file, row, why);
        let rows = super::study::rows_under_header(
            text,
            file,
            &header,
            "a samples table",
            "this study's samples have",
            "another metric, case, baseline, seeds or [space]?",
        )?;
        let value_col = 1 + design.label_columns.len() + design.axes.len();
        let mut samples = Vec::with_capacity(design.len());
        let mut se = Vec::new();
        for (i, rec) in rows.enumerate() {
            let rec = rec.map_err(|e| at(i + 1, e.to_string()))?;
            if i >= design.len() {
                return Err(at(
                    i + 1,
                    format!(
                        "the design has {} samples; the table has more",
                        design.len()
                    ),
                ));
            }
            let mut want = vec![i.to_string()];
            want.extend(design.labels(i));
            let point = design.point(i);
            want.extend(design.axes.iter().map(|a| format_value(point[a.param])));
            if rec.len() != header.len()
                || rec
                    .iter()
                    .take(value_col)
                    .ne(want.iter().map(String::as_str))
            {
                return Err(at(
                    i + 1,
                    format!(
                        "{:?} is not sample {i} of this design ({:?}): another scenario, method, --samples, --levels or --seed",
                        rec.iter().take(value_col).collect::<Vec<_>>(),
                        want
                    ),
                ));
            }
            let number = |col: usize| -> Result<Option<f64>, Error> {
                let cell = &rec[col];
                if cell.is_empty() {
                    return Ok(None);
                }
                cell.parse::<f64>()
                    .map(Some)
                    .map_err(|_| at(i + 1, format!("{}: {cell:?} is not a number", header[col])))
            };
            // The indices need every sample's output, a finite number.
            let value = number(value_col)?
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    at(
                        i + 1,
                        format!(
                            "{}: {:?} is not a finite output; the indices need every sample's (an unsharded run refuses the same study)",
                            header[value_col],
                            &rec[value_col]
                        ),
                    )
                })?;
            samples.push((design.labels(i), design.coordinates(i), value));
            if objective.seeds > 1 {
                se.push(number(value_col + 1)?);
            }
        }
        if samples.len() != design.len() {
            return Err(Error::input(format!(
                "{}: {} samples where the design has {}: the table is incomplete",
                file.display(),
                samples.len(),
                design.len()
            )));
        }
        Ok(Sensitivity {
            samples,
            sample_se: expected.sample_se.map(|_| se),
            ..expected
        })
    }
}

impl Sensitivity {
    /// `indices.csv`: parameter,index,value,ci_low,ci_high (an undefined value or bound is an
    /// empty cell).
    pub fn indices_csv(&self) -> Result<Vec<u8>, Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let err = |e: csv::Error| Error::input(format!("writing indices.csv: {e}"));
        w.write_record(["parameter", "index", "value", "ci_low", "ci_high"])
            .map_err(err)?;
        for r in &self.indices {
            let cell = |v: f64| {
                if v.is_finite() {
                    format_value(v)
                } else {
                    String::new()
                }
            };
            let (lo, hi) = r.ci.map(|(a, b)| (cell(a), cell(b))).unwrap_or_default();
            w.write_record([r.parameter.clone(), r.index.clone(), cell(r.value), lo, hi])
                .map_err(err)?;
        }
        w.into_inner()
            .map_err(|e| Error::input(format!("writing indices.csv: {e}")))
    }

    /// The columns of samples.csv.
    pub fn samples_header(&self) -> Vec<String> {
        let mut header = vec!["sample".to_string()];
        header.extend(self.sample_label_columns.iter().map(|s| s.to_string()));
        header.extend(self.axes.iter().map(|a| a.param.name().to_string()));
        header.push(self.objective.clone());
        if self.sample_se.is_some() {
            header.push(format!("{}_se", self.objective));
        }
        header
    }

    /// `samples.csv`: sample (its number in the design), the design's labels (matrix, or
    /// trajectory and step), the space parameters, the output.
    pub fn samples_csv(&self) -> Result<Vec<u8>, Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let err = |e: csv::Error| Error::input(format!("writing samples.csv: {e}"));
        w.write_record(self.samples_header()).map_err(err)?;
        for (i, (labels, p, v)) in self.samples.iter().enumerate() {
            let mut row = vec![(self.first_sample + i).to_string()];
            row.extend(labels.iter().cloned());
            row.extend(p.iter().map(|&x| format_value(x)));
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
