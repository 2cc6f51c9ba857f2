//! `frictionmap map`: a 2-D robustness map of an output of interest on an N × N grid over two
//! `[space]` ranges (linear or log axes), the other parameters fixed. With a baseline case the
//! output is a ratio and the map's z = 1 contour is where the friction damper and the baseline
//! break even.

use super::study::{evaluate_source, Evaluation, Objective, PointSource};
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

/// A map's grid: its axes, their values and the fixed values it varies them over; its points
/// row by row (y outer, x inner), made on demand ([`PointSource`]).
pub struct Grid {
    pub x: Range,
    pub y: Range,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub fixed: ParamValues,
}

impl Grid {
    /// Cells of the grid.
    pub fn len(&self) -> usize {
        self.xs.len() * self.ys.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

impl PointSource for Grid {
    fn len(&self) -> usize {
        Grid::len(self)
    }
    fn points(&self, range: std::ops::Range<usize>) -> Vec<ParamValues> {
        let steps = self.xs.len();
        range
            .map(|c| {
                let mut p = self.fixed;
                p[self.x.param] = self.xs[c % steps];
                p[self.y.param] = self.ys[c / steps];
                p
            })
            .collect()
    }
    /// A row of map.csv as text (two coordinates, the output, two metrics, about 70
    /// characters).
    fn held_bytes_per_point(&self) -> u64 {
        70
    }
}

/// The `steps` × `steps` grid of a map (the same for every shard of it).
pub fn grid(scenario: &Scenario, x: &str, y: &str, steps: usize) -> Result<Grid, Error> {
    let (xr, yr) = axes(scenario, x, y)?;
    check_steps(steps)?;
    let xs = spaced(xr.from, xr.to, steps, xr.log);
    let ys = spaced(yr.from, yr.to, steps, yr.log);
    Ok(Grid {
        x: xr,
        y: yr,
        xs,
        ys,
        fixed: scenario.fixed,
    })
}

/// Computes a map on a `steps` × `steps` grid.
pub fn run(
    scenario: &Scenario,
    objective: &Objective,
    x: &str,
    y: &str,
    steps: usize,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<Map, Error> {
    let g = grid(scenario, x, y, steps)?;
    let (evals, stats) = evaluate_source(scenario, objective, &g, backend, progress)?;
    Ok(Map::from_cells(objective, g, evals, stats))
}

impl Map {
    /// The map of a grid from its cells' evaluations, row by row.
    pub fn from_cells(
        objective: &Objective,
        g: Grid,
        cells: Vec<Evaluation>,
        stats: super::study::RunStats,
    ) -> Map {
        let steps = g.xs.len();
        Map {
            objective: objective.clone(),
            evaluations: cells.chunks(steps).map(|row| row.to_vec()).collect(),
            x: g.x,
            y: g.y,
            xs: g.xs,
            ys: g.ys,
            stats,
        }
    }

    /// The cells of a map read back from its map.csv (a merged table of shards, or an earlier
    /// run's): every row must be the grid's, in order; the values are read as written
    /// (shortest round-trip digits, so exactly), an empty cell as none.
    pub fn cells_from_csv(
        text: &str,
        file: &std::path::Path,
        g: &Grid,
        objective: &Objective,
    ) -> Result<Vec<Evaluation>, Error> {
        let header = header(objective, &g.x, &g.y);
        let at = |row: usize, why: String| super::study::row_error(file, row, why);
        let records = super::study::rows_under_header(
            text,
            file,
            &header,
            "a map table",
            "this map's are",
            "another metric, case, baseline, seeds or axes?",
        )?;
        let steps = g.xs.len();
        let mut cells = Vec::with_capacity(g.len());
        for (c, rec) in records.enumerate() {
            let rec = rec.map_err(|e| at(c + 1, e.to_string()))?;
            if c >= g.len() {
                return Err(at(
                    c + 1,
                    format!("the grid has {} cells; the table has more", g.len()),
                ));
            }
            let want = [format_value(g.xs[c % steps]), format_value(g.ys[c / steps])];
            if rec.len() != header.len() || rec.iter().take(2).ne(want.iter().map(String::as_str)) {
                return Err(at(
                    c + 1,
                    format!(
                        "{:?} is not cell {c} of this grid ({want:?}): another scenario or --steps",
                        rec.iter().take(2).collect::<Vec<_>>()
                    ),
                ));
            }
            let number = |col: usize| -> Result<Option<f64>, Error> {
                let cell = &rec[col];
                if cell.is_empty() {
                    return Ok(None);
                }
                cell.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .map(Some)
                    .ok_or_else(|| {
                        at(
                            c + 1,
                            format!(
                                "{}: {cell:?} is not a finite number (an undefined cell is empty)",
                                header[col]
                            ),
                        )
                    })
            };
            let mut col = 3;
            let mut next = || -> Result<Option<f64>, Error> {
                col += 1;
                number(col - 1)
            };
            let value = number(2)?.unwrap_or(f64::NAN);
            let (case_metric, baseline_metric) = if objective.baseline.is_some() {
                (next()?, next()?)
            } else {
                (None, None)
            };
            let (se, ci95) = if objective.seeds > 1 {
                let se = next()?;
                let lo = next()?;
                let hi = next()?;
                (se, lo.zip(hi))
            } else {
                (None, None)
            };
            // A plain ratio is the two metrics' quotient, exactly as it was written.
            if objective.seeds <= 1 && objective.over_sweep.is_none() {
                if let (Some(a), Some(b)) = (case_metric, baseline_metric) {
                    let q = a / b;
                    if b != 0.0
                        && (q.is_finite() != value.is_finite()
                            || (q.is_finite() && q.to_bits() != value.to_bits()))
                    {
                        return Err(at(
                            c + 1,
                            format!(
                                "{} = {value} is not {a} / {b}: the table was edited",
                                header[2]
                            ),
                        ));
                    }
                }
            }
            cells.push(Evaluation {
                value,
                case_metric,
                baseline_metric,
                se,
                ci95,
            });
        }
        if cells.len() != g.len() {
            return Err(Error::input(format!(
                "{}: {} cells where the grid has {}: the table is incomplete",
                file.display(),
                cells.len(),
                g.len()
            )));
        }
        Ok(cells)
    }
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
        let cells: Vec<Evaluation> = self.evaluations.iter().flatten().copied().collect();
        table(
            &self.objective,
            &self.x,
            &self.y,
            &self.xs,
            &self.ys,
            0,
            &cells,
        )
    }
}

/// The columns of map.csv.
fn header(objective: &Objective, x: &Range, y: &Range) -> Vec<String> {
    // Over a [sweep], each case's metric is aggregated like the output: max(M):case.
    let metric = match objective.over_sweep {
        Some(a) => format!("{}({})", a.name(), objective.metric.name()),
        None => objective.metric.name().to_string(),
    };
    let mut header = vec![
        x.param.name().to_string(),
        y.param.name().to_string(),
        objective.label(),
    ];
    if let Some(b) = &objective.baseline {
        header.push(format!(
            "{metric}:{}",
            objective.case.clone().unwrap_or_default()
        ));
        header.push(format!("{metric}:{b}"));
    }
    if objective.seeds > 1 {
        let label = objective.label();
        header.extend([
            format!("{label}_se"),
            format!("{label}_ci_low"),
            format!("{label}_ci_high"),
        ]);
    }
    header
}

/// map.csv's header and the rows of cells `first …` (row by row over the grid of `xs` and
/// `ys`): the whole map, or a shard's part of it.
pub fn table(
    objective: &Objective,
    x: &Range,
    y: &Range,
    xs: &[f64],
    ys: &[f64],
    first: usize,
    cells: &[Evaluation],
) -> Result<Vec<u8>, Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::input(format!("writing map.csv: {e}"));
    w.write_record(header(objective, x, y)).map_err(err)?;
    let cell = |v: Option<f64>| {
        v.filter(|x| x.is_finite())
            .map(format_value)
            .unwrap_or_default()
    };
    let steps = xs.len();
    for (j, e) in cells.iter().enumerate() {
        let c = first + j;
        let mut r = vec![
            format_value(xs[c % steps]),
            format_value(ys[c / steps]),
            cell(Some(e.value)),
        ];
        if objective.baseline.is_some() {
            r.push(cell(e.case_metric));
            r.push(cell(e.baseline_metric));
        }
        if objective.seeds > 1 {
            r.push(cell(e.se));
            r.push(cell(e.ci95.map(|c| c.0)));
            r.push(cell(e.ci95.map(|c| c.1)));
        }
        w.write_record(&r).map_err(err)?;
    }
    w.into_inner()
        .map_err(|e| Error::input(format!("writing map.csv: {e}")))
}
