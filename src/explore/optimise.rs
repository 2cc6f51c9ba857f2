//! Design optimisation: CMA-ES ([`super::cmaes`]) over a scenario's `[space]` (the design
//! variables, in the unit cube, linear or log), each candidate evaluated at every point of the
//! scenario's `[sweep]` (the operating conditions) for its case and the baseline case; a whole
//! generation is one engine batch.
//!
//! The objective is the metric of the case (or its ratio to the baseline at the same condition,
//! paired) aggregated over the conditions by an [`Aggregate`]: mean, max, min, rms, a
//! percentile `pNN`, `mean+Ksd`, or a share `P>V`. A constraint `METRIC<=VALUE` (or `>=`)
//! bounds the case's metric aggregated over the conditions: by the maximum for a peak or a
//! maximum (`*_peak`, `*_max`), by the minimum for `*_min`, by the mean otherwise;
//! `AGG(M)<=V` names the aggregate (`p95(tyre_load_ratio)<=0.4`), and `P(M>V)<=p` is a chance
//! constraint: the share of the conditions (the road seeds) on which M exceeds V is at most p.
//!
//! Constraints are handled by Deb's feasibility rules ("An efficient constraint handling method
//! for genetic algorithms", 2000), through the ranking CMA-ES uses: a feasible candidate ranks by
//! its objective; every infeasible one ranks after every feasible one of its generation, by its
//! total violation Σ max(0, g_j) / max(|limit_j|, 1e-12); a candidate that diverged or has no
//! value ranks last. The search keeps its leading designs in that order, distinct ones only,
//! for validation on road seeds it has not seen ([`Validation`]).

pub use super::appraise::{Validation, MAX_VALIDATE_SEEDS};
use super::cmaes::{Restarts, Stop};
use super::design::map_unit;
use super::front::check_budget;
pub use super::front::{optimise_front, FrontOutcome};
use crate::engine::batch::choose_steps;
use crate::error::Error;
use crate::model::metrics::Metric;
use crate::params::ParamValues;
use crate::run::Backend;
use crate::scenario::{Range, Scenario};

pub use super::constraint::{value_name, Constraint};
pub use super::study::Aggregate;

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
    /// Further metrics of the case reported beside each design (`--report`), aggregated like
    /// the objective; they steer nothing.
    pub report: Vec<Metric>,
    /// Every case runs on a random road: its designs can be validated on fresh road seeds.
    pub random_road: bool,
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
            (0..objective.seeds)
                .map(|j| crate::run::replicates::at_seed(&scenario.fixed, j))
                .collect()
        } else {
            scenario.sweep_points()?
        };
        let aggregates = std::iter::once(("--aggregate".to_string(), aggregate)).chain(
            constraints
                .iter()
                .map(|c| (format!("--constraint {:?}", c.label()), c.aggregate)),
        );
        for (who, a) in aggregates {
            if conditions.len() < a.min_values() {
                return Err(Error::input(format!(
                    "{who}: {} needs at least {} conditions to aggregate over, and the search has {} (list road_seed values in the [sweep], or use --seeds N)",
                    a.name(),
                    a.min_values(),
                    conditions.len()
                )));
            }
        }
        let random_road = objective
            .instances(scenario, &[scenario.fixed])
            .iter()
            .all(|i| {
                matches!(
                    i.modes.road,
                    crate::model::Road::Random | crate::model::Road::Iso8608
                )
            });
        Ok(Problem {
            objective,
            aggregate,
            constraints,
            axes: scenario.space.clone(),
            conditions,
            extra_objectives: vec![],
            report: vec![],
            random_road,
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
    /// The objective's value at each condition, in the conditions' order (a ratio taken at
    /// each condition: paired).
    pub per_condition: Vec<f64>,
    /// Each constraint's aggregated value.
    pub constraint_values: Vec<f64>,
    /// The further objectives' aggregated values ([`Problem::extra_objectives`]).
    pub extra: Vec<f64>,
    /// The reported metrics' aggregated values ([`Problem::report`]).
    pub reported: Vec<f64>,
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

    /// Deb's order as a sortable key: feasible by objective, then infeasible by violation,
    /// then no value.
    pub fn rank_key(&self) -> (u8, f64) {
        if self.feasible() {
            (0, self.objective)
        } else if self.violation.is_finite() {
            (1, self.violation)
        } else {
            (2, 0.0)
        }
    }

    /// Whether `self` ranks strictly before `other` in Deb's order.
    pub fn better_than(&self, other: &Evaluated) -> bool {
        let (a, b) = (self.rank_key(), other.rank_key());
        a.0 < b.0 || (a.0 == b.0 && a.1 < b.1)
    }
}

/// Evaluates designs at the search's conditions as one batch per step group (the engine's
/// grouping).
pub fn evaluate(
    scenario: &Scenario,
    problem: &Problem,
    designs: &[Vec<f64>],
    backend: &Backend,
) -> Result<(Vec<Evaluated>, u64), Error> {
    evaluate_at(
        scenario,
        problem,
        &problem.conditions,
        designs,
        &[],
        backend,
    )
}

/// Evaluates designs at `conditions` (the search's, or a validation's fresh road seeds), each
/// design with the parameters `set` fixed on top of it (the control-off reference sets b = 0).
pub fn evaluate_at(
    scenario: &Scenario,
    problem: &Problem,
    conditions: &[ParamValues],
    designs: &[Vec<f64>],
    set: &[(crate::params::Param, f64)],
    backend: &Backend,
) -> Result<(Vec<Evaluated>, u64), Error> {
    let nc = conditions.len();
    let points: Vec<ParamValues> = designs
        .iter()
        .flat_map(|u| {
            conditions.iter().map(move |c| {
                let mut p = problem.point(u, c);
                for &(q, v) in set {
                    p[q] = v;
                }
                p
            })
        })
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
        let per_condition: Vec<f64> = (0..nc)
            .map(|c| {
                let a = metric(at(c), problem.objective.metric);
                match problem.objective.baseline {
                    Some(_) => a / metric(n + at(c), problem.objective.metric),
                    None => a,
                }
            })
            .collect();
        let objective = problem.aggregate.of(&per_condition);
        let constraint_values: Vec<f64> = problem
            .constraints
            .iter()
            .map(|k| {
                k.aggregate
                    .of(&(0..nc).map(|c| metric(at(c), k.metric)).collect::<Vec<_>>())
            })
            .collect();
        let aggregated = |ms: &[Metric]| -> Vec<f64> {
            ms.iter()
                .map(|&m| {
                    problem
                        .aggregate
                        .of(&(0..nc).map(|c| metric(at(c), m)).collect::<Vec<_>>())
                })
                .collect()
        };
        let extra = aggregated(&problem.extra_objectives);
        let reported = aggregated(&problem.report);
        let violation = problem
            .constraints
            .iter()
            .zip(&constraint_values)
            .map(|(k, &v)| k.violation(v))
            .sum::<f64>();
        out.push(Evaluated {
            unit: unit.clone(),
            objective,
            per_condition,
            constraint_values,
            extra,
            reported,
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
    /// Designs in the first run's generation (default: CMA-ES's own 4 + ⌊3 ln n⌋).
    pub population: Option<usize>,
    pub seed: u64,
    /// Designs one batch may hold: later IPOP runs start beside the first while the active
    /// runs' generations sum to at most this ([`Restarts::concurrent`]).
    pub concurrent: usize,
    /// Distinct leading designs kept for validation.
    pub keep: usize,
}

/// Designs at most one search may evaluate.
pub const MAX_BUDGET: usize = 1_000_000;

/// Designs a batch may hold by default: enough to fill the device (`fill_designs`), but no
/// more than a two-hundredth of the budget, so that concurrent runs never take from the first
/// run the generations it needs to converge (measured on the shipped sine-band problem: a run
/// of λ = 9 is still improving after 1 500 designs, so below about 5 000 designs the search
/// stays sequential IPOP; concurrency pays where the budget is large and a generation small).
pub fn default_concurrency(lambda0: usize, fill_designs: usize, budget: usize) -> usize {
    fill_designs.min(budget / 200).max(lambda0)
}

/// One generation of the history.
#[derive(Clone, Debug, PartialEq)]
pub struct Generation {
    pub generation: usize,
    pub evaluations: usize,
    /// The objective of the best design so far in Deb's order: the best feasible one, or
    /// while none is feasible the least violating one (NaN only while no design has a value).
    pub best: f64,
    /// Whether that best design is feasible.
    pub best_feasible: bool,
    /// Its total relative violation (0 when feasible).
    pub best_violation: f64,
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
    /// The leading distinct designs in Deb's order (at most [`Settings::keep`]; designs
    /// within 1 % of the range of one another in every variable count as one): the best
    /// feasible first, or the least violating when none is feasible.
    pub leaders: Vec<Evaluated>,
    pub history: Vec<Generation>,
    pub evaluations: usize,
    pub runs: usize,
    /// Each finished run's population and why it stopped.
    pub stops: Vec<(usize, Stop)>,
    pub instance_steps: u64,
}

impl Outcome {
    pub(crate) fn new(runs: usize) -> Outcome {
        Outcome {
            best: None,
            leaders: vec![],
            history: vec![],
            evaluations: 0,
            runs,
            stops: vec![],
            instance_steps: 0,
        }
    }
}

/// Designs within this distance of one another in every unit coordinate are one design for
/// the leaders (1 % of each variable's range).
const SAME_DESIGN: f64 = 0.01;

/// Takes `e` into the leading distinct designs, kept in Deb's order, at most `keep`.
fn lead(leaders: &mut Vec<Evaluated>, e: &Evaluated, keep: usize) {
    if keep == 0 || e.rank_key().0 == 2 {
        return;
    }
    let same = |a: &Evaluated| {
        a.unit
            .iter()
            .zip(&e.unit)
            .all(|(x, y)| (x - y).abs() < SAME_DESIGN)
    };
    if let Some(k) = leaders.iter().position(same) {
        if !e.better_than(&leaders[k]) {
            return;
        }
        leaders.remove(k);
    }
    let at = leaders
        .iter()
        .position(|l| e.better_than(l))
        .unwrap_or(leaders.len());
    leaders.insert(at, e.clone());
    leaders.truncate(keep);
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

/// Takes a batch into the outcome: the best feasible design so far, the leaders and a history
/// row (`sigma` NaN for the initial design).
pub(crate) fn record(outcome: &mut Outcome, evals: &[Evaluated], sigma: f64, keep: usize) {
    for e in evals {
        let better = match &outcome.best {
            None => true,
            Some(b) => e.objective < b.objective,
        };
        if e.feasible() && better {
            outcome.best = Some(e.clone());
        }
        lead(&mut outcome.leaders, e, keep.max(1));
    }
    let mut with_value: Vec<f64> = evals
        .iter()
        .map(|e| e.objective)
        .filter(|v| v.is_finite())
        .collect();
    with_value.sort_by(f64::total_cmp);
    let leader = outcome.leaders.first();
    outcome.history.push(Generation {
        generation: outcome.history.len(),
        evaluations: outcome.evaluations,
        best: leader.map_or(f64::NAN, |b| b.objective),
        best_feasible: leader.is_some_and(Evaluated::feasible),
        best_violation: leader.map_or(f64::NAN, |b| b.violation),
        median: with_value
            .get(with_value.len() / 2)
            .copied()
            .unwrap_or(f64::NAN),
        sigma,
        feasible_fraction: evals.iter().filter(|e| e.feasible()).count() as f64
            / evals.len().max(1) as f64,
    });
}

/// Every run's initial step size in the unit cube: a fifth of each variable's range, the
/// lower end of pycma's advice (σ0 a quarter to a fifth of the domain's width). Measured on the
/// shipped sine-band problem at 200 designs, seeds 1–5: median 0.6470 with 0.2 against 0.6642
/// with 0.3 (pycma with 0.3: 0.6519).
pub const SIGMA0: f64 = 0.2;

/// IPOP-CMA-ES on the problem ([`Restarts`]): an initial scrambled Sobol' design of λ₀ points,
/// the first run from its best point, restarts from random points with twice the population,
/// until `settings.budget` designs are evaluated.
pub fn optimise(
    scenario: &Scenario,
    problem: &Problem,
    settings: &Settings,
    lambda0: usize,
    backend: &Backend,
    progress: &dyn Fn(usize, usize),
) -> Result<Outcome, Error> {
    check_budget(settings.budget)?;
    let n = problem.axes.len();
    let mut outcome = Outcome::new(0);
    let lambda = lambda0.max(2);
    // The first generation is a scrambled Sobol' design of λ points over the whole space, and
    // the first run starts from its best: a run started at the centre settles in whichever basin
    // is nearest (measured on a two-basin μ–b–volume problem: 0.6467 from the centre against
    // 0.6446 for the best point of a 150-point Sobol' design).
    let mut x_first = None;
    if settings.budget >= 2 * lambda {
        let unit = super::design::sobol(lambda, n, settings.seed)?;
        let (evals, steps) = evaluate(scenario, problem, &unit, backend)?;
        outcome.evaluations += unit.len();
        outcome.instance_steps += steps;
        let f = fitness(&evals);
        if let Some(k) = (0..f.len()).min_by(|&a, &b| f[a].total_cmp(&f[b])) {
            x_first = Some(unit[k].clone());
        }
        record(&mut outcome, &evals, f64::NAN, settings.keep);
        progress(outcome.evaluations, settings.budget);
    }
    let mut search =
        Restarts::new(n, lambda, SIGMA0, settings.seed, x_first).concurrent(settings.concurrent);
    // A design resolved to 1e-4 of its range, or an objective flat to 1e-6, is as far as an
    // engineering answer needs: stop and restart with a larger population (IPOP), which spends
    // the rest of the budget looking for a better basin.
    search.tol_x = 1e-4;
    search.tol_fun = 1e-6;
    while outcome.evaluations < settings.budget {
        let mut xs = search.ask();
        let asked = xs.len();
        xs.truncate(settings.budget - outcome.evaluations);
        let (evals, steps) = evaluate(scenario, problem, &xs, backend)?;
        outcome.evaluations += xs.len();
        outcome.instance_steps += steps;
        record(&mut outcome, &evals, search.sigma(), settings.keep);
        progress(outcome.evaluations, settings.budget);
        if xs.len() < asked {
            break;
        }
        search.tell(&fitness(&evals));
    }
    outcome.runs = search.runs;
    outcome.stops = search.stops.clone();
    outcome.stops.extend(
        search
            .active_populations()
            .into_iter()
            .map(|lambda| (lambda, Stop::Budget)),
    );
    Ok(outcome)
}

#[cfg(test)]
#[path = "optimise_tests.rs"]
mod tests;
