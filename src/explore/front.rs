//! Multi-objective design search: NSGA-II ([`super::nsga2`]) on a [`Problem`]'s objectives
//! under its constraints, answering with the front of every feasible design it evaluated.

use super::optimise::{
    evaluate, record, Evaluated, Generation, Outcome, Problem, Settings, MAX_BUDGET,
};
use crate::error::Error;
use crate::run::Backend;
use crate::scenario::Scenario;

/// What a multi-objective search found: the final first front (its feasible designs, or the
/// least violating where none is feasible; each flagged by [`Evaluated::feasible`]) and the
/// history (`best` and `median` of the first objective).
#[derive(Clone, Debug)]
pub struct FrontOutcome {
    pub front: Vec<Evaluated>,
    pub history: Vec<Generation>,
    pub evaluations: usize,
    pub instance_steps: u64,
}

/// Refuses a budget outside 1 ≤ designs ≤ [`MAX_BUDGET`].
pub(crate) fn check_budget(budget: usize) -> Result<(), Error> {
    if !(1..=MAX_BUDGET).contains(&budget) {
        return Err(Error::input(format!(
            "--budget = {budget} is not allowed; expected 1 ≤ designs ≤ {MAX_BUDGET}"
        )));
    }
    Ok(())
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
    check_budget(settings.budget)?;
    let mut ga = super::nsga2::Nsga2::new(problem.axes.len(), population, settings.seed);
    let mut tracker = Outcome::new(1);
    // Every feasible design evaluated that no other beats in every objective: the answer is
    // the front of the whole search, not only of its last population (which may have lost a
    // point of the front to crowding).
    let mut archive: Vec<Evaluated> = Vec::new();
    while tracker.evaluations + ga.size() <= settings.budget.max(ga.size()) {
        let xs = ga.ask();
        let (evals, steps) = evaluate(scenario, problem, &xs, backend)?;
        tracker.evaluations += xs.len();
        tracker.instance_steps += steps;
        record(&mut tracker, &evals, f64::NAN, 0);
        for e in evals
            .iter()
            .filter(|e| e.feasible() && e.objectives().iter().all(|v| v.is_finite()))
        {
            let f = e.objectives();
            if archive
                .iter()
                .any(|a| super::pareto::dominates(&a.objectives(), &f) || a.objectives() == f)
            {
                continue;
            }
            archive.retain(|a| !super::pareto::dominates(&f, &a.objectives()));
            archive.push(e.clone());
        }
        progress(tracker.evaluations.min(settings.budget), settings.budget);
        let f: Vec<Vec<f64>> = evals.iter().map(Evaluated::objectives).collect();
        let v: Vec<f64> = evals.iter().map(|e| e.violation).collect();
        ga.tell(&f, &v);
        if tracker.evaluations >= settings.budget {
            break;
        }
    }
    // The front of every feasible design evaluated, or where none was feasible the final
    // population's first front by constrained domination (the least violating), re-simulated,
    // its values from this run.
    let front: Vec<Vec<f64>> = if archive.is_empty() {
        ga.front()
            .into_iter()
            .filter(|i| i.f.iter().all(|v| *v < f64::MAX))
            .map(|i| i.x)
            .collect()
    } else {
        archive.into_iter().map(|e| e.unit).collect()
    };
    let front = if front.is_empty() {
        vec![]
    } else {
        evaluate(scenario, problem, &front, backend)?.0
    };
    Ok(FrontOutcome {
        front: front
            .into_iter()
            .filter(|e| e.objectives().iter().all(|v| v.is_finite()))
            .collect(),
        history: tracker.history,
        evaluations: tracker.evaluations,
        instance_steps: tracker.instance_steps,
    })
}
