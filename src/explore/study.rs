//! Studies built on the batch engine: evaluate an output of interest (a metric, or its ratio to
//! a baseline case at the same point) at many points of a scenario's `[space]`, streamed
//! through the engine in batches, for sensitivity indices and robustness maps.

use crate::engine::batch::InstanceSpec;
use crate::error::Error;
use crate::model::metrics::Metric;
use crate::params::ParamValues;
use crate::run::Backend;
use crate::scenario::Scenario;

use super::points::Runs;
pub use super::points::{Listed, PartOf, PointSource};
pub use super::space::points_from_unit;

/// Points per engine batch: large enough to fill a GPU, small enough to bound memory.
pub const POINTS_PER_BATCH: usize = 1 << 16;

pub use super::aggregate::Aggregate;

/// A case and the modes that decide which metrics apply to it, for messages: `case "passive"
/// (quarter car, passive control, sine road)`, or `the scenario (hydraulic drive, spool
/// demand: pressure_gain and pressure_phase_deg need demand = "pressure")` where it has no
/// named case.
pub fn describe_case(case: &str, modes: crate::model::Modes) -> String {
    use crate::model::{Demand, ModelKind};
    let what = if case.is_empty() {
        "the scenario".to_string()
    } else {
        format!("case \"{case}\"")
    };
    let model = modes.model.name().replace('_', " ");
    let details = match modes.model {
        ModelKind::QuarterCar => format!(
            "{model}, {} control, {} road",
            modes.control.name(),
            modes.road.name()
        ),
        ModelKind::HydraulicDrive => format!(
            "{model} alone, {} demand; it has no car: no body, wheel or tyre metrics{}",
            modes.demand.name(),
            if modes.demand == Demand::Spool {
                "; pressure_gain and pressure_phase_deg need demand = \"pressure\""
            } else {
                ""
            }
        ),
        ModelKind::FullCar => format!(
            "{model}, {} road; its metrics are per corner (_fl, _fr, _rl, _rr) or of the body",
            modes.road.name()
        ),
    };
    format!("{what} ({details})")
}

/// What a study measures at each point.
#[derive(Clone, Debug, PartialEq)]
pub struct Objective {
    pub metric: Metric,
    /// The case whose metric is the output (`None`: the scenario has no cases, or one).
    pub case: Option<String>,
    /// If set, the output is metric(case) / metric(baseline) at the same point — below 1 the
    /// case beats the baseline ("better than passive").
    pub baseline: Option<String>,
    /// Road realisations per point (`--seeds`): the output is the mean over seeds
    /// `road_seed … road_seed + seeds − 1` of its value at each seed (a ratio is taken seed by
    /// seed, paired), with its standard error and 95 % interval. 1: one road.
    pub seeds: usize,
    /// How a study (map, sensitivity) combines a point's values over the scenario's `[sweep]`
    /// conditions: every point is evaluated at every condition and the output is this
    /// aggregate of its values there (a robustness map over a frequency band). None: the
    /// scenario has no `[sweep]`, or the caller combines the conditions itself (optimise).
    pub over_sweep: Option<Aggregate>,
}

impl Objective {
    /// Feeds every field into a content hash, each in a stable encoding (names and numbers,
    /// not `Debug` text); the destructuring makes a new field a compile error here.
    pub fn hash_into(&self, h: &mut crate::run::shard::ContentHash) {
        let Objective {
            metric,
            case,
            baseline,
            seeds,
            over_sweep,
        } = self;
        h.str(metric.name());
        for name in [case, baseline] {
            match name {
                Some(n) => {
                    h.bytes(&[1]);
                    h.str(n);
                }
                None => h.bytes(&[0]),
            }
        }
        h.bytes(&(*seeds as u64).to_le_bytes());
        h.str(&over_sweep.map_or(String::new(), |a| a.name()));
    }

    /// Checks the objective against the scenario and fills in the case when it is implied.
    pub fn resolve(
        scenario: &Scenario,
        metric: &str,
        case: Option<&str>,
        baseline: Option<&str>,
    ) -> Result<Objective, Error> {
        let metric = Metric::from_name(metric).ok_or_else(|| {
            // The metrics of this scenario's model (with the friction damper, so that the
            // hydraulic ones are listed), not every model's.
            let modes = crate::model::Modes {
                control: crate::model::Control::Balance,
                ..scenario.modes
            };
            let names: Vec<&str> = Metric::ALL
                .iter()
                .filter(|m| m.applies(modes))
                .map(|m| m.name())
                .collect();
            let hint = crate::params::suggest(metric, names.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            Error::input(format!(
                "unknown metric `{metric}`{hint}; the metrics of a {} on this road: {}",
                scenario.modes.model.name(),
                names.join(", ")
            ))
        })?;
        let names: Vec<&str> = scenario.cases.iter().map(|c| c.name.as_str()).collect();
        let known = |n: &str, what: &str| -> Result<String, Error> {
            if names.contains(&n) {
                Ok(n.to_string())
            } else {
                Err(Error::input(format!(
                    "--{what} {n:?} is not a [[case]] of the scenario (cases: {})",
                    if names.is_empty() {
                        "none".to_string()
                    } else {
                        names.join(", ")
                    }
                )))
            }
        };
        let baseline = baseline.map(|b| known(b, "baseline")).transpose()?;
        if let (Some(c), Some(b)) = (case, &baseline) {
            if c == b {
                return Err(Error::input(format!(
                    "--case and --baseline are both \"{c}\"; the ratio would be 1 everywhere"
                )));
            }
        }
        let case = match case {
            Some(c) => Some(known(c, "case")?),
            None => {
                let others: Vec<&str> = names
                    .iter()
                    .copied()
                    .filter(|n| Some(*n) != baseline.as_deref())
                    .collect();
                match others.len() {
                    0 if baseline.is_some() => {
                        return Err(Error::input("--baseline needs another [[case]] to compare"))
                    }
                    0 => None,
                    1 => Some(others[0].to_string()),
                    _ => {
                        return Err(Error::input(format!(
                            "the scenario has several cases ({}); say which one with --case",
                            others.join(", ")
                        )))
                    }
                }
            }
        };
        let obj = Objective {
            metric,
            case,
            baseline,
            seeds: 1,
            over_sweep: None,
        };
        for inst in obj.instances(scenario, &[scenario.fixed]) {
            if !metric.applies(inst.modes) {
                return Err(Error::input(format!(
                    "metric `{}` does not apply to {}",
                    metric.name(),
                    describe_case(&inst.case, inst.modes)
                )));
            }
        }
        Ok(obj)
    }

    /// The objective evaluated on `seeds` road realisations per point (checked against the
    /// scenario: a random road in every case, `road_seed` not varied otherwise).
    pub fn with_seeds(mut self, scenario: &Scenario, seeds: Option<usize>) -> Result<Self, Error> {
        if let Some(n) = seeds {
            let sample = self.instances(scenario, &[scenario.fixed]);
            crate::run::replicates::check_seeds(
                n,
                &sample,
                scenario.varies_road_seed(true).as_deref(),
            )?;
            self.seeds = n;
        }
        Ok(self)
    }

    /// The output combined over the scenario's `[sweep]` by `aggregate` (where it has one),
    /// checked: not with `--seeds` (the seeds then belong in the `[sweep]`, as a `road_seed`
    /// list, and are aggregated with the rest), and no parameter of `studied` (the map's axes,
    /// the `[space]`) also swept.
    pub fn over_sweep(
        mut self,
        scenario: &Scenario,
        aggregate: Aggregate,
        studied: &[crate::params::Param],
    ) -> Result<Self, Error> {
        if scenario.sweep.is_empty() {
            return Ok(self);
        }
        if self.seeds > 1 {
            return Err(Error::input(
                "--seeds with a [sweep]: each point is already evaluated at every [sweep] condition; list the road_seed values in the [sweep] and they are aggregated with the rest",
            ));
        }
        if let Some(p) = studied
            .iter()
            .find(|p| scenario.sweep.iter().any(|a| a.param == **p))
        {
            return Err(Error::input(format!(
                "`{}` is both studied and a condition of the [sweep]; keep it in one",
                p.name()
            )));
        }
        self.over_sweep = Some(aggregate);
        Ok(self)
    }

    /// The column name of the output, e.g. `body_accel_rms`, `body_accel_rms/passive` or,
    /// combined over a `[sweep]`, `mean(body_accel_rms/passive)`.
    pub fn label(&self) -> String {
        let plain = match &self.baseline {
            Some(b) => format!("{}/{}", self.metric.name(), b),
            None => self.metric.name().to_string(),
        };
        match self.over_sweep {
            Some(a) => format!("{}({plain})", a.name()),
            None => plain,
        }
    }

    pub(crate) fn cases(&self) -> Vec<Option<&str>> {
        let mut v = vec![self.case.as_deref()];
        if let Some(b) = &self.baseline {
            v.push(Some(b));
        }
        v
    }

    /// The instances that evaluate `points`: for each needed case, every point.
    pub fn instances(&self, scenario: &Scenario, points: &[ParamValues]) -> Vec<InstanceSpec> {
        let all = scenario.instances_from_points(points);
        let mut out = Vec::with_capacity(points.len() * 2);
        for case in self.cases() {
            out.extend(
                all.iter()
                    .filter(|i| case.is_none_or(|c| i.case == c))
                    .cloned(),
            );
        }
        out
    }
}

/// Values of one evaluated point: the output and the raw metric of each case (with several
/// seeds, their means over the seeds, and the output's standard error and 95 % interval).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// The objective (NaN where an instance diverged or the metric is empty).
    pub value: f64,
    pub case_metric: Option<f64>,
    pub baseline_metric: Option<f64>,
    /// Standard error of `value` over the seeds (None with one seed, or where undefined).
    pub se: Option<f64>,
    /// 95 % Student-t interval of `value` over the seeds.
    pub ci95: Option<(f64, f64)>,
}

impl Evaluation {
    /// The mean of a point's evaluations at its seeds (see [`crate::numerics::stats`]): NaN and
    /// no interval if any seed gave none.
    fn over_seeds(at_seeds: &[Evaluation]) -> Evaluation {
        use crate::numerics::stats::replicates;
        let mean = |v: Vec<f64>| replicates(&v).map(|r| r.mean);
        let value = replicates(&at_seeds.iter().map(|e| e.value).collect::<Vec<_>>());
        let metric = |f: fn(&Evaluation) -> Option<f64>| {
            mean(at_seeds.iter().map(|e| f(e).unwrap_or(f64::NAN)).collect())
        };
        Evaluation {
            value: value.map_or(f64::NAN, |r| r.mean),
            case_metric: metric(|e| e.case_metric),
            baseline_metric: metric(|e| e.baseline_metric),
            se: value.and_then(|r| r.se),
            ci95: value.and_then(|r| r.ci95),
        }
    }
}

/// What a study ran: the smallest and largest step, the instances it stands for and the
/// distinct ones computed, their instance-steps and the wall time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunStats {
    pub dt: (f64, f64),
    pub instances: usize,
    pub computed: usize,
    pub instance_steps: u64,
    pub wall_seconds: f64,
}

impl RunStats {
    /// Nothing run (a shard with no points).
    pub fn none() -> RunStats {
        RunStats {
            dt: (f64::NAN, f64::NAN),
            instances: 0,
            computed: 0,
            instance_steps: 0,
            wall_seconds: 0.0,
        }
    }
}

/// Evaluates the objective at every point (at each of its seeds, then their mean), in batches
/// of the device's size, each instance at its own step and the plan costed batch by batch
/// first; returns one evaluation per point and what was run. `progress` hears the cost
/// first, then the instance-steps done (of the plan's), within a batch and after each.
pub fn evaluate(
    scenario: &Scenario,
    objective: &Objective,
    points: &[ParamValues],
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<(Vec<Evaluation>, RunStats), Error> {
    evaluate_source(scenario, objective, &Listed(points), backend, progress)
}

/// [`evaluate`] over points made on demand.
pub fn evaluate_source(
    scenario: &Scenario,
    objective: &Objective,
    points: &dyn PointSource,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<(Vec<Evaluation>, RunStats), Error> {
    // The objective each run takes and how many runs stand for a point.
    let (plain, _, per_point) = expanded(scenario, objective, &[])?;
    let runs = Runs {
        scenario,
        objective,
        points,
        per_point,
    };
    let (evals, stats) = evaluate_points(
        scenario,
        &plain,
        &runs,
        per_point,
        backend,
        &PerPoint(progress, per_point),
    )?;
    let evals = match objective.over_sweep {
        Some(aggregate) => evals
            .chunks(per_point)
            .map(|at| over_conditions(aggregate, at))
            .collect(),
        None if per_point > 1 => evals
            .chunks(per_point)
            .map(Evaluation::over_seeds)
            .collect(),
        None => evals,
    };
    Ok((evals, stats))
}

/// A point's evaluations at the `[sweep]` conditions combined by `aggregate`: the output, and
/// the case's and the baseline's metric each the same way (no interval: the conditions are
/// not replicates).
fn over_conditions(aggregate: Aggregate, at: &[Evaluation]) -> Evaluation {
    let combine = |v: Vec<Option<f64>>| {
        let v: Option<Vec<f64>> = v.into_iter().collect();
        v.map(|v| aggregate.of(&v)).filter(|x| x.is_finite())
    };
    Evaluation {
        value: aggregate.of(&at.iter().map(|e| e.value).collect::<Vec<_>>()),
        case_metric: combine(at.iter().map(|e| e.case_metric).collect()),
        baseline_metric: combine(at.iter().map(|e| e.baseline_metric).collect()),
        se: None,
        ci95: None,
    }
}

/// Each point at seeds 0 … n − 1 in turn.
fn seed_expanded(points: &[ParamValues], n: usize) -> Vec<ParamValues> {
    points
        .iter()
        .flat_map(|p| (0..n).map(move |j| crate::run::replicates::at_seed(p, j)))
        .collect()
}

/// What [`evaluate`] runs for `points`: the objective each run takes, the points it runs (each
/// point at each of its seeds, or at each `[sweep]` condition, in turn) and how many of them
/// stand for one point.
pub(crate) fn expanded(
    scenario: &Scenario,
    objective: &Objective,
    points: &[ParamValues],
) -> Result<(Objective, Vec<ParamValues>, usize), Error> {
    if objective.over_sweep.is_some() {
        let conditions = scenario.sweep_points()?;
        let expanded = points
            .iter()
            .flat_map(|p| {
                conditions.iter().map(move |c| {
                    let mut q = *p;
                    for a in &scenario.sweep {
                        q[a.param] = c[a.param];
                    }
                    q
                })
            })
            .collect();
        let plain = Objective {
            over_sweep: None,
            ..objective.clone()
        };
        return Ok((plain, expanded, conditions.len()));
    }
    if objective.seeds > 1 {
        return Ok((
            objective.clone(),
            seed_expanded(points, objective.seeds),
            objective.seeds,
        ));
    }
    Ok((objective.clone(), points.to_vec(), 1))
}

/// Progress in points where each point is evaluated `.1` times in a row (at its seeds, or at
/// its conditions).
struct PerPoint<'a>(&'a dyn crate::run::Progress, usize);

impl crate::run::Progress for PerPoint<'_> {
    fn planned(&self, cost: &crate::engine::plan::Cost) {
        self.0.planned(cost)
    }
    fn advanced(&self, done: usize, total: usize) {
        self.0.advanced(done / self.1, total / self.1)
    }
}

/// An error at row `row` (0 = the header) of a table read from `file`.
pub(crate) fn row_error(file: &std::path::Path, row: usize, why: String) -> Error {
    Error::input(format!("{}: row {}: {why}", file.display(), row + 1))
}

/// The rows below the header of a study's table read back from `file` (`--from-samples`), whose
/// header must be `header`: else an error naming the file and both column lists. `what` names
/// the table where the file is empty ("a map table"), `ours` introduces the expected columns
/// ("this map's are") and `hint` says what may differ.
pub(crate) fn rows_under_header<'a>(
    text: &'a str,
    file: &std::path::Path,
    header: &[String],
    what: &str,
    ours: &str,
    hint: &str,
) -> Result<csv::StringRecordsIntoIter<&'a [u8]>, Error> {
    let mut records = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes())
        .into_records();
    let head = records
        .next()
        .ok_or_else(|| Error::input(format!("{}: empty, not {what}", file.display())))?
        .map_err(|e| row_error(file, 0, e.to_string()))?;
    if head.iter().ne(header.iter().map(String::as_str)) {
        return Err(Error::input(format!(
            "{}: its columns are {:?}, but {ours} {:?} ({hint})",
            file.display(),
            head.iter().collect::<Vec<_>>(),
            header
        )));
    }
    Ok(records)
}

/// The instances that evaluate `runs` (every run of the first case, then every run of the
/// baseline), each checked, with their steps; an error names the point (numbered from
/// `first_point`), `per_point` runs standing for one.
pub(crate) fn checked_instances(
    scenario: &Scenario,
    objective: &Objective,
    runs: &[ParamValues],
    per_point: usize,
    first_point: usize,
    check: &mut crate::engine::batch::StepCheck,
) -> Result<(Vec<InstanceSpec>, Vec<f64>), Error> {
    let all = objective.instances(scenario, runs);
    let point = |i: usize| first_point + (i % runs.len().max(1)) / per_point;
    for (i, inst) in all.iter().enumerate() {
        crate::scenario::check_consistency(&inst.params)
            .map_err(|e| e.context(format!("point {}", point(i))))?;
    }
    let steps = crate::engine::batch::steps_checked(&all, &scenario.timing, check, &point);
    check.floor()?;
    for (i, (s, &dt)) in all.iter().zip(&steps).enumerate() {
        crate::engine::plan::check_window(s, &scenario.timing, dt, &|| {
            format!("point {}", point(i))
        })?;
    }
    Ok((all, steps))
}

/// Points of a study per engine batch on `backend`: a batch of the device's size
/// ([`crate::run::default_batch`]) over the objective's cases, at most [`POINTS_PER_BATCH`].
fn points_per_batch(backend: &Backend, cases: usize) -> usize {
    (crate::run::default_batch(backend) / cases.max(1)).clamp(1, POINTS_PER_BATCH)
}

/// [`evaluate`] at one seed per point: planned batch by batch (its instances made, checked,
/// given their steps and costed, then dropped: only the steps are kept), the plan reported,
/// then run batch by batch from the same points.
fn evaluate_points(
    scenario: &Scenario,
    objective: &Objective,
    points: &dyn PointSource,
    per_point: usize,
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<(Vec<Evaluation>, RunStats), Error> {
    let started = std::time::Instant::now();
    let n_cases = objective.cases().len();
    let memory = crate::engine::plan::available_memory();
    let n = points.len();
    // Whole points to a batch, so that an error names the point.
    let per_batch = (points_per_batch(backend, n_cases) / per_point).max(1) * per_point;
    let ranges = || {
        (0..n)
            .step_by(per_batch)
            .map(move |s| s..(s + per_batch).min(n))
    };
    let mut cost = crate::engine::plan::Cost::none();
    let mut batch_steps: Vec<Vec<f64>> = Vec::new();
    // The steps are refused once, over every batch, each instance named by its point.
    let mut check = crate::engine::batch::StepCheck::new("point", scenario.timing.step);
    for range in ranges() {
        let chunk = points.points(range.clone());
        let (instances, steps) = checked_instances(
            scenario,
            objective,
            &chunk,
            per_point,
            range.start / per_point,
            &mut check,
        )?;
        cost = cost.then(crate::run::cost_at_steps(
            &instances,
            &steps,
            &scenario.timing,
            per_batch * n_cases,
            memory,
        )?)?;
        batch_steps.push(steps);
    }
    check.verdict()?;
    let mut cost = cost.at_batch(per_batch * n_cases);
    // A study also holds each run's evaluation until the end, and what its source says.
    let held =
        n as u64 * (std::mem::size_of::<Evaluation>() as u64 + points.held_bytes_per_point());
    cost.held_bytes += held;
    cost.peak_bytes += held;
    cost.planning_seconds = started.elapsed().as_secs_f64();
    progress.planned(&cost);
    let all_steps = || batch_steps.iter().flatten().copied();
    let mut out = Vec::with_capacity(n);
    let mut stats = RunStats {
        dt: (
            all_steps().fold(f64::INFINITY, f64::min),
            all_steps().fold(0.0, f64::max),
        ),
        instances: all_steps().count(),
        computed: 0,
        instance_steps: 0,
        wall_seconds: 0.0,
    };
    // Progress in instance-steps, within a batch too (a study is often one batch).
    let total_steps = cost.instance_steps.max(1);
    let mut steps_before = 0u64;
    for (range, batch_steps) in ranges().zip(&batch_steps) {
        let chunk = points.points(range);
        let instances = objective.instances(scenario, &chunk);
        let run =
            crate::run::run_instances(&instances, batch_steps, &scenario.timing, backend, &|d| {
                progress.advanced((steps_before + d) as usize, total_steps as usize)
            })?;
        steps_before += run.instance_steps;
        stats.computed += run.computed;
        stats.instance_steps += run.instance_steps;
        stats.wall_seconds += run.wall_seconds;
        let m = objective.metric.index();
        for j in 0..chunk.len() {
            let case_metric = run.results[j].metrics[m];
            let baseline_metric = (n_cases == 2)
                .then(|| run.results[chunk.len() + j].metrics[m])
                .flatten();
            let value = match (case_metric, objective.baseline.is_some(), baseline_metric) {
                (Some(a), false, _) => a,
                (Some(a), true, Some(b)) if b != 0.0 => a / b,
                _ => f64::NAN,
            };
            out.push(Evaluation {
                value,
                case_metric,
                baseline_metric,
                se: None,
                ci95: None,
            });
        }
        progress.advanced(steps_before.min(total_steps) as usize, total_steps as usize);
    }
    Ok((out, stats))
}
