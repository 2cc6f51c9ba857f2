//! Design optimisation: CMA-ES ([`super::cmaes`]) over a scenario's `[space]` (the design
//! variables, in the unit cube, linear or log), each candidate evaluated at every point of the
//! scenario's `[sweep]` (the operating conditions) for its case and the baseline case; a whole
//! generation is one engine batch.
//!
//! The objective is the metric of the case (or its ratio to the baseline at the same condition)
//! aggregated over the conditions (mean, max or RMS). A constraint `METRIC<=VALUE` (or `>=`)
//! bounds the case's metric aggregated over the conditions: by the maximum for a peak or a
//! maximum (`*_peak`, `*_max`), by the minimum for `*_min`, by the mean otherwise; `max(M)`,
//! `mean(M)`, `min(M)` or `rms(M)` name the aggregate explicitly.
//!
//! Constraints are handled by Deb's feasibility rules ("An efficient constraint handling method
//! for genetic algorithms", 2000), through the ranking CMA-ES uses: a feasible candidate ranks by
//! its objective; every infeasible one ranks after every feasible one of its generation, by its
//! total violation Σ max(0, g_j) / max(|limit_j|, 1e-12); a candidate that diverged or has no
//! value ranks last. The best design is the best *feasible* one evaluated; if none was feasible
//! the run says so and reports no design.

use super::cmaes::{default_population, Cmaes};
use super::design::map_unit;
use crate::engine::batch::choose_steps;
use crate::error::Error;
use crate::model::metrics::Metric;
use crate::params::ParamValues;
use crate::run::Backend;
use crate::scenario::{Range, Scenario};

pub use super::study::Aggregate;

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
    /// Parses `METRIC<=VALUE`, `METRIC>=VALUE`, or `AGG(METRIC)<=VALUE`.
    pub fn parse(text: &str) -> Result<Constraint, Error> {
        let bad = |why: String| {
            Error::input(format!(
                "--constraint {text:?}: {why}; write e.g. 'working_space_peak<=0.03' or 'mean(hydraulic_power_mean)<=300'"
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
            Some((agg, rest)) if rest.ends_with(')') => (
                Some(Aggregate::from_name(agg.trim()).ok_or_else(|| {
                    bad(format!("`{agg}` is not an aggregate (mean, max, min, rms)"))
                })?),
                rest[..rest.len() - 1].trim(),
            ),
            Some(_) => return Err(bad("an unclosed parenthesis".into())),
            None => (None, lhs),
        };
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
            "{}({}){}{}",
            self.aggregate.name(),
            self.metric.name(),
            if self.upper { "<=" } else { ">=" },
            self.limit
        )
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

/// What is optimised.
#[derive(Clone, Debug)]
pub struct Problem {
    pub objective: super::study::Objective,
    pub aggregate: Aggregate,
    pub constraints: Vec<Constraint>,
    /// The design variables: the `[space]` ranges.
    pub axes: Vec<Range>,
    /// The operating conditions: the `[sweep]` points (the fixed values alone without one), or
    /// with `--seeds N` the fixed values on the N road realisations.
    pub conditions: Vec<ParamValues>,
    /// Further objectives of a multi-objective search: metrics of the case, each aggregated
    /// like the first.
    pub extra_objectives: Vec<Metric>,
}

impl Problem {
    /// Checks the problem against the scenario: a `[space]`, no design variable also swept.
    pub fn new(
        scenario: &Scenario,
        objective: super::study::Objective,
        aggregate: Aggregate,
        constraints: Vec<Constraint>,
    ) -> Result<Problem, Error> {
        if scenario.space.is_empty() {
            return Err(Error::input(format!(
                "{}: optimise needs a [space] table: the design variables and their ranges",
                scenario.source
            )));
        }
        if let Some(a) = scenario
            .sweep
            .iter()
            .find(|a| scenario.space.iter().any(|r| r.param == a.param))
        {
            return Err(Error::input(format!(
                "`{}` is both a design variable ([space]) and a condition ([sweep]); keep it in one",
                a.param.name()
            )));
        }
        if let Some(r) = scenario
            .space
            .iter()
            .find(|r| r.param.spec().kind == crate::params::ValueKind::Integer)
        {
            return Err(Error::input(format!(
                "`{}` is a whole number and optimise searches continuous variables; put it in the [sweep] as a list instead",
                r.param.name()
            )));
        }
        if let Some((case, p)) = scenario.cases.iter().find_map(|c| {
            c.overrides
                .iter()
                .find(|(p, _)| scenario.space.iter().any(|r| r.param == *p))
                .map(|(p, _)| (c.name.clone(), *p))
        }) {
            return Err(Error::input(format!(
                "[[case]] \"{case}\" sets `{}`, a design variable of the [space]: the search could not move it there; remove it from the case",
                p.name()
            )));
        }
        // A design variable the case never reads cannot move its objective or its constraints
        // (the passive car reads no hydraulic parameter): the search would wander along it.
        if let Some(case) = objective.instances(scenario, &[scenario.fixed]).first() {
            if let Some(r) = scenario
                .space
                .iter()
                .find(|r| !crate::model::reads(case.modes, r.param))
            {
                return Err(Error::input(format!(
                    "`{}` in the [space] is not read by case \"{}\" ({} control): it cannot change the objective; remove it or optimise another case",
                    r.param.name(),
                    case.case,
                    case.modes.control.name()
                )));
            }
        }
        // With --seeds, the conditions are the road realisations (road_seed, road_seed + 1, …,
        // as map and sensitivity take them) and the objective is the mean of its values on
        // them, a ratio taken seed by seed; each constraint aggregates over the seeds as over a
        // [sweep]'s conditions.
        let conditions = if objective.seeds > 1 {
            if !scenario.sweep.is_empty() {
                return Err(Error::input(
                    "--seeds with a [sweep]: each design is already evaluated at every [sweep] condition; list the road_seed values in the [sweep] and they are aggregated with the rest",
                ));
            }
            if aggregate != Aggregate::Mean {
                return Err(Error::input(format!(
                    "--seeds {} averages the objective over the roads; --aggregate {} combines a [sweep]'s conditions",
                    objective.seeds,
                    aggregate.name()
                )));
            }
            (0..objective.seeds)
                .map(|j| crate::run::replicates::at_seed(&scenario.fixed, j))
                .collect()
        } else {
            scenario.sweep_points()?
        };
        Ok(Problem {
            objective,
            aggregate,
            constraints,
            axes: scenario.space.clone(),
            conditions,
            extra_objectives: vec![],
        })
    }

    /// The parameter point of a design (unit-cube coordinates) at a condition.
    pub fn point(&self, unit: &[f64], condition: &ParamValues) -> ParamValues {
        let mut p = *condition;
        for (axis, &u) in self.axes.iter().zip(unit) {
            p[axis.param] = map_unit(u, axis.from, axis.to, axis.log);
        }
        p
    }

    /// Instances per design: every condition, for the case and the baseline.
    pub fn instances_per_design(&self) -> usize {
        self.conditions.len()
            * if self.objective.baseline.is_some() {
                2
            } else {
                1
            }
    }
}

/// One evaluated design.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluated {
    pub unit: Vec<f64>,
    /// The objective aggregated over the conditions (NaN where undefined).
    pub objective: f64,
    /// Each constraint's aggregated value.
    pub constraint_values: Vec<f64>,
    /// The further objectives' aggregated values ([`Problem::extra_objectives`]).
    pub extra: Vec<f64>,
    /// Σ of the constraints' relative violations (0: feasible).
    pub violation: f64,
}

impl Evaluated {
    /// The objective, then the further objectives: the point a front is drawn in.
    pub fn objectives(&self) -> Vec<f64> {
        std::iter::once(self.objective)
            .chain(self.extra.iter().copied())
            .collect()
    }

    pub fn feasible(&self) -> bool {
        self.violation == 0.0 && self.objective.is_finite()
    }
}

/// Evaluates designs as one batch per step group (the engine's grouping).
pub fn evaluate(
    scenario: &Scenario,
    problem: &Problem,
    designs: &[Vec<f64>],
    backend: &Backend,
) -> Result<(Vec<Evaluated>, u64), Error> {
    let nc = problem.conditions.len();
    let points: Vec<ParamValues> = designs
        .iter()
        .flat_map(|u| problem.conditions.iter().map(|c| problem.point(u, c)))
        .collect();
    for p in &points {
        crate::scenario::check_consistency(p)?;
    }
    // Every point for the case, then every point for the baseline.
    let instances = problem.objective.instances(scenario, &points);
    let steps = choose_steps(&instances, &scenario.timing)?;
    let run = crate::run::run_instances(&instances, &steps, &scenario.timing, backend, &|_| {})?;
    let n = points.len();
    let metric = |k: usize, m: Metric| run.results[k].metrics[m.index()].unwrap_or(f64::NAN);
    let mut out = Vec::with_capacity(designs.len());
    for (d, unit) in designs.iter().enumerate() {
        let at = |c: usize| d * nc + c;
        let values: Vec<f64> = (0..nc)
            .map(|c| {
                let a = metric(at(c), problem.objective.metric);
                match problem.objective.baseline {
                    Some(_) => a / metric(n + at(c), problem.objective.metric),
                    None => a,
                }
            })
            .collect();
        let objective = problem.aggregate.of(&values);
        let constraint_values: Vec<f64> = problem
            .constraints
            .iter()
            .map(|k| {
                k.aggregate
                    .of(&(0..nc).map(|c| metric(at(c), k.metric)).collect::<Vec<_>>())
            })
            .collect();
        let extra: Vec<f64> = problem
            .extra_objectives
            .iter()
            .map(|&m| {
                problem
                    .aggregate
                    .of(&(0..nc).map(|c| metric(at(c), m)).collect::<Vec<_>>())
            })
            .collect();
        let violation = problem
            .constraints
            .iter()
            .zip(&constraint_values)
            .map(|(k, &v)| k.violation(v))
            .sum::<f64>();
        out.push(Evaluated {
            unit: unit.clone(),
            objective,
            constraint_values,
            extra,
            violation: if objective.is_finite() {
                violation
            } else {
                f64::INFINITY
            },
        });
    }
    Ok((out, run.instance_steps))
}

/// The search's settings.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// Designs to evaluate in all.
    pub budget: usize,
    /// Designs per generation (default: enough to fill the backend, see [`default_lambda`]).
    pub population: Option<usize>,
    pub seed: u64,
}

/// Designs at most one search may evaluate.
pub const MAX_BUDGET: usize = 1_000_000;

/// The default population: enough designs that a generation holds `fill` instances (a GPU
/// wants thousands), but no more than a tenth of the budget, so that the search gets at least
/// ten generations to adapt; never below CMA-ES's own 4 + ⌊3 ln n⌋.
pub fn default_lambda(n: usize, instances_per_design: usize, fill: usize, budget: usize) -> usize {
    fill.div_ceil(instances_per_design.max(1))
        .min(budget / 10)
        .max(default_population(n))
}

/// One generation of the history.
#[derive(Clone, Debug, PartialEq)]
pub struct Generation {
    pub generation: usize,
    pub evaluations: usize,
    /// The best feasible objective so far (NaN: none yet).
    pub best: f64,
    /// The median objective of this generation's candidates with one.
    pub median: f64,
    pub sigma: f64,
    pub feasible_fraction: f64,
}

/// What a search found.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The best feasible design (None: no evaluated design was feasible).
    pub best: Option<Evaluated>,
    pub history: Vec<Generation>,
    pub evaluations: usize,
    pub runs: usize,
    pub instance_steps: u64,
}

/// Ranks a generation by Deb's rules as CMA-ES fitness: feasible by objective, then infeasible
/// by violation after the worst feasible, non-finite last.
fn fitness(gen: &[Evaluated]) -> Vec<f64> {
    let worst = gen
        .iter()
        .filter(|e| e.feasible())
        .map(|e| e.objective)
        .fold(f64::MIN, f64::max);
    let base = if worst == f64::MIN { 0.0 } else { worst };
    gen.iter()
        .map(|e| {
            if e.feasible() {
                e.objective
            } else if e.violation.is_finite() {
                base + 1.0 + base.abs() + e.violation
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

/// What a multi-objective search found: the final front of feasible designs (empty if none was
/// feasible) and the history (`best` and `median` of the first objective).
#[derive(Clone, Debug)]
pub struct FrontOutcome {
    pub front: Vec<Evaluated>,
    pub history: Vec<Generation>,
    pub evaluations: usize,
    pub instance_steps: u64,
}

/// NSGA-II on the problem's objectives (the first, then [`Problem::extra_objectives`]) under
/// its constraints, `population` designs a generation, until `settings.budget` designs are
/// evaluated.
pub fn optimise_front(
    scenario: &Scenario,
    problem: &Problem,
    settings: &Settings,
    population: usize,
    backend: &Backend,
    progress: &dyn Fn(usize, usize),
) -> Result<FrontOutcome, Error> {
    if !(1..=MAX_BUDGET).contains(&settings.budget) {
        return Err(Error::input(format!(
            "--budget = {} is not allowed; expected 1 ≤ designs ≤ {MAX_BUDGET}",
            settings.budget
        )));
    }
    let mut ga = super::nsga2::Nsga2::new(problem.axes.len(), population, settings.seed);
    let mut tracker = Outcome {
        best: None,
        history: vec![],
        evaluations: 0,
        runs: 1,
        instance_steps: 0,
    };
    while tracker.evaluations + ga.size() <= settings.budget.max(ga.size()) {
        let xs = ga.ask();
        let (evals, steps) = evaluate(scenario, problem, &xs, backend)?;
        tracker.evaluations += xs.len();
        tracker.instance_steps += steps;
        record(&mut tracker, &evals, f64::NAN);
        progress(tracker.evaluations.min(settings.budget), settings.budget);
        let f: Vec<Vec<f64>> = evals.iter().map(Evaluated::objectives).collect();
        let v: Vec<f64> = evals.iter().map(|e| e.violation).collect();
        ga.tell(&f, &v);
        if tracker.evaluations >= settings.budget {
            break;
        }
    }
    let front = ga
        .front()
        .into_iter()
        .filter(|i| i.violation == 0.0 && i.f.iter().all(|v| *v < f64::MAX))
        .map(|i| i.x)
        .collect::<Vec<_>>();
    // The front re-simulated, its values from this run.
    let front = if front.is_empty() {
        vec![]
    } else {
        evaluate(scenario, problem, &front, backend)?.0
    };
    Ok(FrontOutcome {
        front: front.into_iter().filter(|e| e.feasible()).collect(),
        history: tracker.history,
        evaluations: tracker.evaluations,
        instance_steps: tracker.instance_steps,
    })
}

/// Takes a generation into the outcome: the best feasible design so far and a history row
/// (`sigma` NaN for the initial design).
fn record(outcome: &mut Outcome, evals: &[Evaluated], sigma: f64) {
    for e in evals {
        let better = match &outcome.best {
            None => true,
            Some(b) => e.objective < b.objective,
        };
        if e.feasible() && better {
            outcome.best = Some(e.clone());
        }
    }
    let mut with_value: Vec<f64> = evals
        .iter()
        .map(|e| e.objective)
        .filter(|v| v.is_finite())
        .collect();
    with_value.sort_by(f64::total_cmp);
    outcome.history.push(Generation {
        generation: outcome.history.len(),
        evaluations: outcome.evaluations,
        best: outcome.best.as_ref().map_or(f64::NAN, |b| b.objective),
        median: with_value
            .get(with_value.len() / 2)
            .copied()
            .unwrap_or(f64::NAN),
        sigma,
        feasible_fraction: evals.iter().filter(|e| e.feasible()).count() as f64
            / evals.len().max(1) as f64,
    });
}

/// IPOP-CMA-ES on the problem: runs from random starts, each with twice the population of the
/// last, until `settings.budget` designs are evaluated.
pub fn optimise(
    scenario: &Scenario,
    problem: &Problem,
    settings: &Settings,
    lambda0: usize,
    backend: &Backend,
    progress: &dyn Fn(usize, usize),
) -> Result<Outcome, Error> {
    if !(1..=MAX_BUDGET).contains(&settings.budget) {
        return Err(Error::input(format!(
            "--budget = {} is not allowed; expected 1 ≤ designs ≤ {MAX_BUDGET}",
            settings.budget
        )));
    }
    let n = problem.axes.len();
    let mut starts = super::design::SplitMix64::new(settings.seed ^ 0x005E_ED0F_0971_A15E);
    let mut outcome = Outcome {
        best: None,
        history: vec![],
        evaluations: 0,
        runs: 0,
        instance_steps: 0,
    };
    let mut lambda = lambda0.max(2);
    // The first generation is a scrambled Sobol' design of λ points over the whole space, and
    // the first run starts from its best: a run started at the centre settles in whichever basin
    // is nearest (measured on a two-basin μ–b–volume problem: 0.6467 from the centre against
    // 0.6446 for the best point of a 150-point Sobol' design).
    let mut x_first = vec![0.5; n];
    if settings.budget >= 2 * lambda {
        let unit = super::design::sobol(lambda, n, settings.seed)?;
        let (evals, steps) = evaluate(scenario, problem, &unit, backend)?;
        outcome.evaluations += unit.len();
        outcome.instance_steps += steps;
        let f = fitness(&evals);
        if let Some(k) = (0..f.len()).min_by(|&a, &b| f[a].total_cmp(&f[b])) {
            x_first = unit[k].clone();
        }
        record(&mut outcome, &evals, f64::NAN);
        progress(outcome.evaluations, settings.budget);
    }
    while outcome.evaluations < settings.budget {
        // The first run starts at the design's best point, the restarts anywhere.
        let x0: Vec<f64> = if outcome.runs == 0 {
            x_first.clone()
        } else {
            (0..n).map(|_| starts.next_f64()).collect()
        };
        let mut es = Cmaes::new(
            &x0,
            0.3,
            lambda,
            settings.seed.wrapping_add(outcome.runs as u64),
        );
        // A design resolved to 1e-4 of its range, or an objective flat to 1e-6, is as far as
        // an engineering answer needs: stop and restart with a larger population (IPOP), which
        // spends the rest of the budget looking for a better basin.
        es.tol_x = 1e-4;
        es.tol_fun = 1e-6;
        outcome.runs += 1;
        loop {
            let mut xs = es.ask();
            xs.truncate(settings.budget - outcome.evaluations);
            let (evals, steps) = evaluate(scenario, problem, &xs, backend)?;
            outcome.evaluations += xs.len();
            outcome.instance_steps += steps;
            record(&mut outcome, &evals, es.sigma());
            progress(outcome.evaluations, settings.budget);
            if xs.len() < es.population() || outcome.evaluations >= settings.budget {
                break;
            }
            if es.tell(&fitness(&evals)).is_some() {
                break;
            }
        }
        lambda *= 2;
    }
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraints_parse_with_their_implied_aggregates() {
        let c = Constraint::parse("working_space_peak<=0.03").unwrap();
        assert_eq!(
            (c.aggregate, c.upper, c.limit),
            (Aggregate::Max, true, 0.03)
        );
        let c = Constraint::parse("hydraulic_power_mean <= 300").unwrap();
        assert_eq!(c.aggregate, Aggregate::Mean);
        let c = Constraint::parse("rms(body_accel_rms)>=0.1").unwrap();
        assert_eq!((c.aggregate, c.upper), (Aggregate::Rms, false));
        assert_eq!(c.violation(0.05), 0.5);
        assert_eq!(c.violation(0.2), 0.0);
        assert_eq!(c.violation(f64::NAN), f64::INFINITY);
        for bad in [
            "working_space_peak",
            "working_space_peek<=1",
            "working_space_peak<=x",
            "avg(working_space_peak)<=1",
            "max(working_space_peak<=1",
            "working_space_peak<=inf",
        ] {
            assert!(Constraint::parse(bad).is_err(), "{bad}");
        }
        let e = Constraint::parse("working_space_peek<=1").unwrap_err();
        assert!(
            e.message.contains("did you mean `working_space_peak`?"),
            "{}",
            e.message
        );
    }

    #[test]
    fn aggregates_and_feasibility_ranking() {
        assert_eq!(Aggregate::Mean.of(&[1.0, 3.0]), 2.0);
        assert_eq!(Aggregate::Max.of(&[1.0, 3.0]), 3.0);
        assert_eq!(Aggregate::Rms.of(&[3.0, 4.0]), (12.5f64).sqrt());
        assert!(Aggregate::Mean.of(&[1.0, f64::NAN]).is_nan());
        let e = |objective: f64, violation: f64| Evaluated {
            unit: vec![],
            objective,
            constraint_values: vec![],
            extra: vec![],
            violation,
        };
        // Feasible by objective, then infeasible by violation, then no value.
        let gen = [
            e(5.0, 0.0),
            e(1.0, 0.2),
            e(2.0, 0.0),
            e(0.5, 0.1),
            e(f64::NAN, f64::INFINITY),
        ];
        let f = fitness(&gen);
        let mut order: Vec<usize> = (0..5).collect();
        order.sort_by(|&a, &b| f[a].total_cmp(&f[b]));
        assert_eq!(order, vec![2, 0, 3, 1, 4]);
    }
}
