//! Studies built on the batch engine: evaluate an output of interest (a metric, or its ratio to
//! a baseline case at the same point) at many points of a scenario's `[space]`, streamed
//! through the engine in batches, for sensitivity indices and robustness maps.

use crate::engine::batch::{choose_steps, InstanceSpec};
use crate::error::Error;
use crate::model::metrics::Metric;
use crate::params::ParamValues;
use crate::run::Backend;
use crate::scenario::Scenario;

pub use super::space::points_from_unit;

/// Points per engine batch: large enough to fill a GPU, small enough to bound memory.
pub const POINTS_PER_BATCH: usize = 1 << 16;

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
}

impl Objective {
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
        };
        for inst in obj.instances(scenario, &[scenario.fixed]) {
            if !metric.applies(inst.modes) {
                return Err(Error::input(format!(
                    "metric `{}` does not apply to case \"{}\" ({} model, {} control, {} road)",
                    metric.name(),
                    inst.case,
                    inst.modes.model.name(),
                    inst.modes.control.name(),
                    inst.modes.road.name()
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

    /// The column name of the output, e.g. `body_accel_rms` or `body_accel_rms/passive`.
    pub fn label(&self) -> String {
        match &self.baseline {
            Some(b) => format!("{}/{}", self.metric.name(), b),
            None => self.metric.name().to_string(),
        }
    }

    fn cases(&self) -> Vec<Option<&str>> {
        let mut v = vec![self.case.as_deref()];
        if let Some(b) = &self.baseline {
            v.push(Some(b));
        }
        v
    }

    /// The instances that evaluate `points`: for each needed case, every point.
    pub(crate) fn instances(
        &self,
        scenario: &Scenario,
        points: &[ParamValues],
    ) -> Vec<InstanceSpec> {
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

/// Evaluates the objective at every point (at each of its seeds, then their mean), in batches
/// of [`POINTS_PER_BATCH`], each instance at its own step (chosen or checked over every
/// instance first) and the plan costed; returns one evaluation per point and what was run.
/// `progress` hears the cost first, then points done after each batch.
pub fn evaluate(
    scenario: &Scenario,
    objective: &Objective,
    points: &[ParamValues],
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<(Vec<Evaluation>, RunStats), Error> {
    let n = objective.seeds;
    if n <= 1 {
        return evaluate_points(scenario, objective, points, backend, progress);
    }
    let at_seeds: Vec<ParamValues> = points
        .iter()
        .flat_map(|p| (0..n).map(move |j| crate::run::replicates::at_seed(p, j)))
        .collect();
    /// Reports points, not point-seeds.
    struct PerPoint<'a>(&'a dyn crate::run::Progress, usize);
    impl crate::run::Progress for PerPoint<'_> {
        fn planned(&self, cost: &crate::engine::plan::Cost) {
            self.0.planned(cost)
        }
        fn advanced(&self, done: usize, total: usize) {
            self.0.advanced(done / self.1, total / self.1)
        }
    }
    let (evals, stats) = evaluate_points(
        scenario,
        objective,
        &at_seeds,
        backend,
        &PerPoint(progress, n),
    )?;
    Ok((evals.chunks(n).map(Evaluation::over_seeds).collect(), stats))
}

/// [`evaluate`] at one seed per point.
fn evaluate_points(
    scenario: &Scenario,
    objective: &Objective,
    points: &[ParamValues],
    backend: &Backend,
    progress: &dyn crate::run::Progress,
) -> Result<(Vec<Evaluation>, RunStats), Error> {
    let n_cases = objective.cases().len();
    let all = objective.instances(scenario, points);
    for (i, inst) in all.iter().enumerate() {
        crate::scenario::check_consistency(&inst.params)
            .map_err(|e| e.context(format!("point {}", i % points.len())))?;
    }
    let steps = choose_steps(&all, &scenario.timing)?;
    // Cost the plan, batch by batch, before anything runs. `all` holds every point of the
    // first case, then every point of the baseline; a batch takes the same points of each.
    let memory = crate::engine::plan::available_memory();
    let n = points.len();
    let per_batch = POINTS_PER_BATCH * n_cases;
    let batch_of = |start: usize, end: usize| -> Vec<usize> {
        (0..n_cases)
            .flat_map(|c| (c * n + start)..(c * n + end))
            .collect()
    };
    let mut cost = crate::engine::plan::Cost::none();
    for start in (0..n).step_by(POINTS_PER_BATCH) {
        let end = (start + POINTS_PER_BATCH).min(n);
        let idx = batch_of(start, end);
        let instances: Vec<InstanceSpec> = idx.iter().map(|&i| all[i].clone()).collect();
        let batch_steps: Vec<f64> = idx.iter().map(|&i| steps[i]).collect();
        cost = cost.then(crate::run::cost_at_steps(
            &instances,
            &batch_steps,
            &scenario.timing,
            per_batch,
            memory,
        )?)?;
    }
    drop(all);
    progress.planned(&cost);
    let mut out = Vec::with_capacity(n);
    let mut stats = RunStats {
        dt: (
            steps.iter().copied().fold(f64::INFINITY, f64::min),
            steps.iter().copied().fold(0.0, f64::max),
        ),
        instances: steps.len(),
        computed: 0,
        instance_steps: 0,
        wall_seconds: 0.0,
    };
    for (b, chunk) in points.chunks(POINTS_PER_BATCH).enumerate() {
        let start = b * POINTS_PER_BATCH;
        let instances = objective.instances(scenario, chunk);
        let batch_steps: Vec<f64> = batch_of(start, start + chunk.len())
            .iter()
            .map(|&i| steps[i])
            .collect();
        let run = crate::run::run_instances(
            &instances,
            &batch_steps,
            &scenario.timing,
            backend,
            &|_| {},
        )?;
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
        progress.advanced(out.len(), n);
    }
    Ok((out, stats))
}
