//! What a search's answer is worth: its leading designs re-evaluated on road seeds the search
//! never saw (held-out validation, every constraint re-checked), the answer chosen among those
//! feasible there, read against references evaluated on the same roads (the baseline car, the
//! scenario's own design, the answer with its control switched off), and the diagnostics an
//! engineer checks before signing it: a variable on a bound of its range, a variable the
//! objective is flat in.
//!
//! Intervals are over road seeds: a design's objective at each seed (the problem's aggregate
//! over that seed's conditions, a ratio taken seed by seed), its mean, standard error and
//! Student-t 95 % interval ([`crate::numerics::stats::replicates`]). A difference between two
//! designs is taken seed by seed too (paired, common random roads).

use super::optimise::{evaluate_at, Evaluated, Outcome, Problem};
use crate::error::Error as ValidationError;
use crate::error::Error;
use crate::numerics::stats::{replicates, Replicates};
use crate::params::{Param, ParamValues};
use crate::run::Backend;
use crate::scenario::Scenario;

/// Fresh road seeds to validate designs on: every distinct condition of the search (its
/// `road_seed` aside) at each of `seeds` road seeds that the search never used (the next
/// after the largest it did), seed by seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Validation {
    pub seeds: Vec<f64>,
    /// Seed-major: the first seed's conditions, then the second's, …
    pub conditions: Vec<ParamValues>,
    /// Conditions per seed.
    pub per_seed: usize,
}

/// Road seeds at most one validation may take.
pub const MAX_VALIDATE_SEEDS: usize = 1000;

impl Problem {
    /// The validation of this problem's designs on `seeds` fresh road seeds; None where a case
    /// runs on a road without a seed (sine, bump: a design's values there do not depend on a
    /// road realisation, so re-evaluating it would only repeat the search).
    pub fn validation(&self, seeds: usize) -> Result<Option<Validation>, ValidationError> {
        use crate::params::Param;
        if !self.random_road {
            return Ok(None);
        }
        if !(2..=MAX_VALIDATE_SEEDS).contains(&seeds) {
            return Err(ValidationError::input(format!(
                "--validate-seeds = {seeds} is not allowed; expected 2 ≤ seeds ≤ {MAX_VALIDATE_SEEDS} (an interval needs two), or 0 for none"
            )));
        }
        let used = self
            .conditions
            .iter()
            .map(|c| c[Param::RoadSeed])
            .fold(f64::MIN, f64::max);
        let first = used + 1.0;
        let max = Param::RoadSeed.spec().max;
        if first + (seeds - 1) as f64 > max {
            return Err(ValidationError::input(format!(
                "--validate-seeds {seeds}: the fresh seeds from road_seed = {first} would reach {}, above road_seed's bound {max}",
                first + (seeds - 1) as f64
            )));
        }
        let mut distinct: Vec<ParamValues> = Vec::new();
        for c in &self.conditions {
            let mut c = *c;
            c[Param::RoadSeed] = 0.0;
            if !distinct.contains(&c) {
                distinct.push(c);
            }
        }
        let seeds: Vec<f64> = (0..seeds).map(|j| first + j as f64).collect();
        let conditions = seeds
            .iter()
            .flat_map(|&s| {
                distinct.iter().map(move |c| {
                    let mut c = *c;
                    c[Param::RoadSeed] = s;
                    c
                })
            })
            .collect();
        Ok(Some(Validation {
            seeds,
            conditions,
            per_seed: distinct.len(),
        }))
    }
}

impl Validation {
    /// A design's objective seed by seed: the problem's aggregate over each seed's conditions,
    /// or where each seed has one condition the value there.
    pub fn per_seed(&self, problem: &Problem, e: &Evaluated) -> Vec<f64> {
        if self.per_seed == 1 {
            // One condition a seed: the value there (an aggregate of one value, as mean+Ksd
            // or a share would take it, says nothing of the seed).
            return e.per_condition.clone();
        }
        e.per_condition
            .chunks(self.per_seed)
            .map(|c| problem.aggregate.of(c))
            .collect()
    }
}

/// A design evaluated on the appraisal's conditions.
#[derive(Clone, Debug)]
pub struct Checked {
    pub evaluated: Evaluated,
    /// The objective at each road seed (empty on a road without seeds).
    pub per_seed: Vec<f64>,
    /// The mean over the seeds with its interval (None without seeds).
    pub interval: Option<Replicates>,
}

/// A variable within [`NEAR_BOUND`] of an end of its range at the answer.
#[derive(Clone, Debug, PartialEq)]
pub struct OnBound {
    pub param: Param,
    pub value: f64,
    /// The end it is near: `from` (false) or `to` (true).
    pub upper: bool,
    pub bound: f64,
}

/// How the objective moves when one variable moves by [`PROBE`] of its range from the answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    pub param: Param,
    /// The unit-cube offsets probed (−0.1 and/or +0.1; one where the answer sits on a bound).
    pub offsets: Vec<f64>,
    /// The objective's change at each (probe − answer; a mean over seeds, paired).
    pub changes: Vec<f64>,
    /// The half-width of each change's 95 % interval over the seeds (0 without seeds).
    pub errors: Vec<f64>,
    /// No change exceeds its interval (with seeds), or 0.1 % of the objective (without).
    pub flat: bool,
}

/// The share of a variable's range within which the answer counts as on a bound (1 %).
pub const NEAR_BOUND: f64 = 0.01;
/// The probe step of the flatness check, a share of the variable's range.
pub const PROBE: f64 = 0.1;
/// Without road seeds, a change below this share of the objective is flat (0.1 %).
pub const FLAT_RELATIVE: f64 = 1e-3;

/// A reference evaluated beside the answer.
#[derive(Clone, Debug)]
pub struct Reference {
    /// `baseline` (the baseline case), `scenario_design` or `control_off`.
    pub name: &'static str,
    pub what: String,
    pub checked: Checked,
    /// The reference's design variables (the answer's for control_off, with `set` on top).
    pub point: ParamValues,
    /// Its objective less the answer's, seed by seed (mean, se, interval); None without seeds.
    pub versus_answer: Option<Replicates>,
    /// Per constraint: whether its metric applies to the reference (the passive car has no
    /// hydraulic power); one that does not is left out of its violation.
    pub applies: Vec<bool>,
}

/// The appraisal of a search's outcome.
#[derive(Clone, Debug)]
pub struct Appraisal {
    /// The validation's seeds, or None: the leaders were re-evaluated on the search's own
    /// conditions (a road without seeds).
    pub validation: Option<Validation>,
    /// The leaders in the search's order, checked.
    pub candidates: Vec<Checked>,
    /// The index into `candidates` of the answer: the best feasible on the check, else the
    /// least violating there.
    pub answer: Option<usize>,
    /// The search's best (feasible in the search) is infeasible on the check.
    pub search_best_failed: bool,
    pub references: Vec<Reference>,
    pub on_bounds: Vec<OnBound>,
    pub probes: Vec<Probe>,
    pub instance_steps: u64,
}

impl Appraisal {
    pub fn answer(&self) -> Option<&Checked> {
        self.answer.map(|k| &self.candidates[k])
    }
}

/// Re-evaluates the outcome's leaders on `validation`'s fresh seeds (or the search's
/// conditions), chooses the answer, evaluates the references and probes around the answer.
pub fn appraise(
    scenario: &Scenario,
    problem: &Problem,
    outcome: &Outcome,
    validation: Option<Validation>,
    backend: &Backend,
) -> Result<Appraisal, Error> {
    let conditions: Vec<ParamValues> = match &validation {
        Some(v) => v.conditions.clone(),
        None => problem.conditions.clone(),
    };
    let mut instance_steps = 0;
    let mut check = |designs: &[Vec<f64>],
                     set: &[(Param, f64)],
                     problem: &Problem|
     -> Result<Vec<Checked>, Error> {
        if designs.is_empty() {
            return Ok(vec![]);
        }
        let (evals, steps) = evaluate_at(scenario, problem, &conditions, designs, set, backend)?;
        instance_steps += steps;
        Ok(evals
            .into_iter()
            .map(|e| {
                let per_seed = match &validation {
                    Some(v) => v.per_seed(problem, &e),
                    None => vec![],
                };
                let interval = if per_seed.is_empty() {
                    None
                } else {
                    replicates(&per_seed)
                };
                Checked {
                    evaluated: e,
                    per_seed,
                    interval,
                }
            })
            .collect())
    };
    // The leaders and the scenario's own design in one batch.
    let own: Vec<f64> = problem
        .axes
        .iter()
        .map(|a| crate::numerics::unit::unit_of(scenario.fixed[a.param], a.from, a.to, a.log))
        .collect();
    let mut designs: Vec<Vec<f64>> = outcome.leaders.iter().map(|l| l.unit.clone()).collect();
    designs.push(own.clone());
    let mut checked = check(&designs, &[], problem)?;
    let own_checked = checked.pop().expect("the scenario's design was evaluated");
    let candidates = checked;
    let answer = (0..candidates.len()).min_by(|&a, &b| {
        let (x, y) = (&candidates[a].evaluated, &candidates[b].evaluated);
        if x.better_than(y) {
            std::cmp::Ordering::Less
        } else if y.better_than(x) {
            std::cmp::Ordering::Greater
        } else {
            a.cmp(&b)
        }
    });
    let search_best_failed = outcome
        .leaders
        .first()
        .is_some_and(|l| l.feasible() && !candidates[0].evaluated.feasible());

    let mut references = vec![];
    let mut on_bounds = vec![];
    let mut probes = vec![];
    if let Some(k) = answer {
        let a = candidates[k].clone();
        let u = a.evaluated.unit.clone();
        let versus = |r: &Checked| -> Option<Replicates> {
            if a.per_seed.is_empty() {
                return None;
            }
            let d: Vec<f64> = r
                .per_seed
                .iter()
                .zip(&a.per_seed)
                .map(|(x, y)| x - y)
                .collect();
            replicates(&d)
        };
        let point_of = |unit: &[f64], set: &[(Param, f64)]| {
            let mut p = problem.point(unit, &scenario.fixed);
            for &(q, v) in set {
                p[q] = v;
            }
            p
        };
        if let Some(base) = &problem.objective.baseline {
            // The baseline case in the case's place: its ratio to itself is 1 at every seed;
            // its constraint values are its own metrics (a metric it has none of is NaN).
            let mut as_baseline = problem.clone();
            as_baseline.objective.case = Some(base.clone());
            let mut c = check(std::slice::from_ref(&u), &[], &as_baseline)?.remove(0);
            // A constraint on a metric the baseline has none of (the passive car draws no
            // hydraulic power) does not bind it: its violation counts the others alone.
            let modes = as_baseline
                .objective
                .instances(scenario, &[scenario.fixed])
                .first()
                .map(|i| i.modes);
            let applies: Vec<bool> = problem
                .constraints
                .iter()
                .map(|k| modes.is_none_or(|m| k.metric.applies(m)))
                .collect();
            let e = &mut c.evaluated;
            if e.objective.is_finite() {
                e.violation = problem
                    .constraints
                    .iter()
                    .zip(&e.constraint_values)
                    .zip(&applies)
                    .filter(|(_, &a)| a)
                    .map(|((k, &v), _)| k.violation(v))
                    .sum();
            }
            references.push(Reference {
                name: "baseline",
                what: format!(
                    "the baseline case \"{base}\" (its ratio to itself is 1 by definition)"
                ),
                versus_answer: versus(&c),
                point: point_of(&u, &[]),
                checked: c,
                applies,
            });
        }
        references.push(Reference {
            name: "scenario_design",
            what: "the scenario's own design ([parameters], else the defaults)".into(),
            versus_answer: versus(&own_checked),
            point: scenario.fixed,
            checked: own_checked,
            applies: vec![true; problem.constraints.len()],
        });
        // Every law but `constant` scales its demand by b (friction.rs control_demand): b = 0
        // leaves the hardware with the law's minimum force, the control switched off.
        let law = problem
            .objective
            .instances(scenario, &[scenario.fixed])
            .first()
            .map(|i| i.modes.control)
            .filter(|c| c.has_friction_damper() && *c != crate::model::Control::Constant);
        if let Some(law) = law {
            let set = [(Param::B, 0.0)];
            let c = check(std::slice::from_ref(&u), &set, problem)?.remove(0);
            references.push(Reference {
                name: "control_off",
                what: format!(
                    "the answer's hardware with the {} law's gain b = 0",
                    law.name()
                ),
                versus_answer: versus(&c),
                point: point_of(&u, &set),
                checked: c,
                applies: vec![true; problem.constraints.len()],
            });
        }
        for (axis, &x) in problem.axes.iter().zip(&u) {
            let value = problem.point(&u, &scenario.fixed)[axis.param];
            if x <= NEAR_BOUND || x >= 1.0 - NEAR_BOUND {
                let upper = x >= 1.0 - NEAR_BOUND;
                on_bounds.push(OnBound {
                    param: axis.param,
                    value,
                    upper,
                    bound: if upper { axis.to } else { axis.from },
                });
            }
        }
        // Probes: each variable ±10 % of its range, clamped to the range, in one batch.
        let mut probe_designs = vec![];
        let mut owners = vec![];
        for (i, &x) in u.iter().enumerate() {
            for off in [-PROBE, PROBE] {
                let y = (x + off).clamp(0.0, 1.0);
                if y != x {
                    let mut d = u.clone();
                    d[i] = y;
                    probe_designs.push(d);
                    owners.push((i, y - x));
                }
            }
        }
        let probed = check(&probe_designs, &[], problem)?;
        for (i, axis) in problem.axes.iter().enumerate() {
            let mut p = Probe {
                param: axis.param,
                offsets: vec![],
                changes: vec![],
                errors: vec![],
                flat: true,
            };
            for ((owner, off), c) in owners.iter().zip(&probed) {
                if *owner != i {
                    continue;
                }
                p.offsets.push(*off);
                match versus(c) {
                    Some(r) => {
                        let half = r.ci95.map_or(f64::INFINITY, |(lo, hi)| (hi - lo) / 2.0);
                        p.changes.push(r.mean);
                        p.errors.push(half);
                        p.flat &= r.mean.abs() <= half;
                    }
                    None => {
                        let change = c.evaluated.objective - a.evaluated.objective;
                        p.changes.push(change);
                        p.errors.push(0.0);
                        p.flat &= change.abs() <= FLAT_RELATIVE * a.evaluated.objective.abs();
                    }
                }
            }
            p.flat &= !p.changes.is_empty() && p.changes.iter().all(|c| c.is_finite());
            probes.push(p);
        }
    }
    Ok(Appraisal {
        validation,
        candidates,
        answer,
        search_best_failed,
        references,
        on_bounds,
        probes,
        instance_steps,
    })
}
