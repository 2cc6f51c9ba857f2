//! The files `optimise` writes beside its pictures: summary.json's answer, validation,
//! references and diagnostics (with the sentences said on standard error), history.csv, and
//! best_params.csv with best.csv.

use super::optimise_pictures::picture_files;
use crate::error::Error;
use crate::explore::appraise::{Appraisal, Checked};
use crate::explore::optimise::{evaluate, Aggregate, Problem};
use crate::run::output::csv::format_value;
use crate::run::output::write_atomically;
use crate::run::Backend;
use crate::scenario::Scenario;
use serde_json::json;
use std::path::{Path, PathBuf};

/// A number to six significant figures, for messages.
pub(super) fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:.5e}")
    } else {
        format!("{}", (v * 1e6).round() / 1e6)
    }
}

/// A design's variables by name.
pub(super) fn design_json(
    sc: &Scenario,
    problem: &Problem,
    unit: &[f64],
) -> serde_json::Map<String, serde_json::Value> {
    let point = problem.point(unit, &sc.fixed);
    problem
        .axes
        .iter()
        .map(|a| (a.param.name().to_string(), json!(point[a.param])))
        .collect()
}

pub(super) fn number(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// Each constraint's value, margin (inside the limit by, negative: violated by) and verdict.
pub(super) fn constraints_json(problem: &Problem, values: &[f64]) -> Vec<serde_json::Value> {
    problem
        .constraints
        .iter()
        .zip(values)
        .map(|(c, &v)| {
            json!({
                "constraint": c.label(),
                "value": number(v),
                "margin": number(c.margin(v)),
                "satisfied": c.violation(v) == 0.0,
            })
        })
        .collect()
}

pub(super) fn evaluated_json(
    sc: &Scenario,
    problem: &Problem,
    e: &crate::explore::optimise::Evaluated,
) -> serde_json::Value {
    json!({
        "design": design_json(sc, problem, &e.unit),
        "objective": number(e.objective),
        "violation": number(e.violation),
        "feasible": e.feasible(),
        "constraints": constraints_json(problem, &e.constraint_values),
    })
}

pub(super) fn interval_json(r: &Option<crate::numerics::stats::Replicates>) -> serde_json::Value {
    match r {
        None => serde_json::Value::Null,
        Some(r) => json!({
            "n": r.n,
            "mean": number(r.mean),
            "se": r.se.map_or(serde_json::Value::Null, number),
            "ci95": r.ci95.map_or(serde_json::Value::Null, |(lo, hi)| json!([number(lo), number(hi)])),
        }),
    }
}

pub(super) fn checked_json(sc: &Scenario, problem: &Problem, c: &Checked) -> serde_json::Value {
    let mut v = evaluated_json(sc, problem, &c.evaluated);
    v["per_seed"] = json!(c.per_seed.iter().map(|&x| number(x)).collect::<Vec<_>>());
    v["interval"] = interval_json(&c.interval);
    v
}

/// The validation block: the seeds, each leading design on them, which is the answer.
pub(super) fn validation_json(
    sc: &Scenario,
    problem: &Problem,
    a: &Appraisal,
) -> serde_json::Value {
    json!({
        "on": match &a.validation {
            Some(_) => "fresh road seeds, disjoint from the search's",
            None => "the search's own conditions (the road has no seed: nothing to hold out)",
        },
        "seeds": a.validation.as_ref().map(|v| v.seeds.clone()),
        "conditions_per_seed": a.validation.as_ref().map(|v| v.per_seed),
        "candidates": a.candidates.iter().enumerate().map(|(k, c)| {
            let mut v = checked_json(sc, problem, c);
            v["search_rank"] = json!(k + 1);
            v
        }).collect::<Vec<_>>(),
        "answer_search_rank": a.answer.map(|k| k + 1),
        "search_best_failed": a.search_best_failed,
    })
}

pub(super) fn reference_json(
    problem: &Problem,
    r: &crate::explore::appraise::Reference,
) -> serde_json::Value {
    // The baseline car reads none of the design variables: it has no design to show.
    let design: serde_json::Map<String, serde_json::Value> = if r.name == "baseline" {
        Default::default()
    } else {
        problem
            .axes
            .iter()
            .map(|a| a.param)
            .chain(
                (r.name == "control_off")
                    .then_some(crate::params::Param::B)
                    .filter(|b| !problem.axes.iter().any(|a| a.param == *b)),
            )
            .map(|p| (p.name().to_string(), json!(r.point[p])))
            .collect()
    };
    let constraints: Vec<serde_json::Value> =
        constraints_json(problem, &r.checked.evaluated.constraint_values)
            .into_iter()
            .zip(&r.applies)
            .map(|(mut c, &applies)| {
                if !applies {
                    c["satisfied"] = serde_json::Value::Null;
                    c["applies"] = json!(false);
                }
                c
            })
            .collect();
    json!({
        "what": r.what,
        "design": design,
        "objective": number(r.checked.evaluated.objective),
        "feasible": r.checked.evaluated.feasible(),
        "constraints": constraints,
        "interval": interval_json(&r.checked.interval),
        "minus_answer": interval_json(&r.versus_answer),
    })
}

pub(super) fn diagnostics_json(a: &Appraisal) -> serde_json::Value {
    json!({
        "on_bounds": a.on_bounds.iter().map(|b| json!({
            "variable": b.param.name(),
            "value": b.value,
            "bound": if b.upper { "to" } else { "from" },
            "at": b.bound,
        })).collect::<Vec<_>>(),
        "probes": a.probes.iter().map(|p| json!({
            "variable": p.param.name(),
            "offsets": p.offsets,
            "changes": p.changes.iter().map(|&x| number(x)).collect::<Vec<_>>(),
            "errors": p.errors.iter().map(|&x| number(x)).collect::<Vec<_>>(),
            "flat": p.flat,
        })).collect::<Vec<_>>(),
    })
}

/// The appraisal in sentences for standard error and summary.json's `notes`; the
/// bound warnings join `warnings`.
pub(super) fn appraisal_notes(
    sc: &Scenario,
    problem: &Problem,
    a: &Appraisal,
    warnings: &mut Vec<String>,
) -> Vec<String> {
    let mut notes = vec![];
    let fmt = |c: &Checked| match &c.interval {
        Some(r) => match r.ci95 {
            Some((lo, hi)) => format!(
                "{:.6} (95 % interval {lo:.6} to {hi:.6} over {} seeds)",
                c.evaluated.objective, r.n
            ),
            None => format!("{:.6}", c.evaluated.objective),
        },
        None => format!("{:.6}", c.evaluated.objective),
    };
    match (&a.validation, a.answer()) {
        (_, None) => {}
        (Some(v), Some(ans)) => {
            let k = a.answer.unwrap_or(0);
            let feasible = a.candidates.iter().filter(|c| c.evaluated.feasible()).count();
            let seeds = format!(
                "validated on {} fresh road seeds ({} to {})",
                v.seeds.len(),
                v.seeds[0],
                v.seeds[v.seeds.len() - 1]
            );
            notes.push(if ans.evaluated.feasible() {
                format!(
                    "{seeds}: {feasible} of the {} leading designs feasible; the answer (search rank {}) gives {}",
                    a.candidates.len(),
                    k + 1,
                    fmt(ans),
                )
            } else {
                format!(
                    "{seeds}: none of the {} leading designs is feasible there, so there is no answer; the least violating (search rank {}) gives {} (summary.json's least_violating has each constraint's margin)",
                    a.candidates.len(),
                    k + 1,
                    fmt(ans),
                )
            });
        }
        (None, Some(_)) if problem.random_road => notes.push(
            "--validate-seeds 0: the leading designs were re-simulated on the search's own road seeds only (nothing held out)".into(),
        ),
        (None, Some(_)) => notes.push(
            "the road has no seed: the leading designs were re-simulated on the search's own conditions (nothing to hold out)".into(),
        ),
    }
    if a.validation.is_some()
        && problem
            .constraints
            .iter()
            .any(|c| matches!(c.aggregate, Aggregate::Max | Aggregate::Min))
    {
        notes.push(format!(
            "a max or min over road seeds grows with their number: the validation takes it over {} conditions, the search over {}; a percentile (p90), mean+Ksd or P(M>V) limit does not grow so",
            a.validation.as_ref().map_or(0, |v| v.conditions.len()),
            problem.conditions.len()
        ));
    }
    if a.search_best_failed {
        let c = &a.candidates[0];
        let broken: Vec<String> = problem
            .constraints
            .iter()
            .zip(&c.evaluated.constraint_values)
            .filter(|(k, &v)| k.violation(v) > 0.0)
            .map(|(k, &v)| format!("{} is {v:.6}", k.aggregate.apply_to(k.metric.name())))
            .collect();
        notes.push(format!(
            "the search's best design failed validation: on the fresh seeds {}; the answer is another design",
            broken.join(", ")
        ));
    }
    if let Some(ans) = a.answer() {
        for r in &a.references {
            let vs = match &r.versus_answer {
                Some(d) => match d.ci95 {
                    Some((lo, hi)) => format!(", {:+.6} against the answer (its objective less the answer's; 95 % interval {lo:+.6} to {hi:+.6}, paired by seed)", d.mean),
                    None => String::new(),
                },
                None => format!(", {:+.6} against the answer (its objective less the answer's)", r.checked.evaluated.objective - ans.evaluated.objective),
            };
            notes.push(format!(
                "reference {}: {}{}{}",
                r.name,
                fmt(&r.checked),
                if r.checked.evaluated.feasible() {
                    ""
                } else {
                    ", infeasible"
                },
                vs
            ));
            if r.name == "control_off" {
                let no_gain = match &r.versus_answer {
                    Some(d) => d.ci95.is_some_and(|(lo, _)| lo <= 0.0),
                    None => {
                        r.checked.evaluated.objective
                            <= ans.evaluated.objective
                                * (1.0 + crate::explore::appraise::FLAT_RELATIVE)
                    }
                };
                if no_gain && r.checked.evaluated.feasible() {
                    warnings.push(format!(
                        "with the control off (b = 0) the answer's hardware does as well or better ({}): the control law adds nothing measurable here",
                        fmt(&r.checked)
                    ));
                } else if no_gain {
                    let broken: Vec<String> = problem
                        .constraints
                        .iter()
                        .zip(&r.checked.evaluated.constraint_values)
                        .filter(|(k, &v)| k.violation(v) > 0.0)
                        .map(|(k, _)| k.label())
                        .collect();
                    notes.push(format!(
                        "with the control off (b = 0) the answer's hardware rides as well or better ({}) but fails {}: the control law buys feasibility at a cost in the objective",
                        fmt(&r.checked),
                        broken.join(", ")
                    ));
                }
            }
        }
    }
    for b in &a.on_bounds {
        warnings.push(format!(
            "`{}` = {} at the answer is within 1 % of its [space] bound {} = {}: the optimum may lie beyond; widen the range",
            b.param.name(),
            short(b.value),
            if b.upper { "to" } else { "from" },
            b.bound
        ));
    }
    let flat: Vec<&str> = a
        .probes
        .iter()
        .filter(|p| p.flat)
        .map(|p| p.param.name())
        .collect();
    if !flat.is_empty() {
        notes.push(format!(
            "the objective is flat in {} around the answer (±10 % of the range moves it by less than {}): choose {} on other grounds",
            flat.join(", "),
            if a.validation.is_some() { "its 95 % interval over the seeds" } else { "0.1 %" },
            if flat.len() == 1 { "it" } else { "them" }
        ));
    }
    let _ = sc;
    notes
}

/// best_params.csv (one row per condition, the design variables and the swept parameters, so
/// that `simulate SCENARIO --params best_params.csv` reproduces best.csv) and best.csv.
pub(super) fn write_best(
    scenario_path: &Path,
    sc: &Scenario,
    problem: &Problem,
    unit: &[f64],
    dir: &Path,
    trace_best: bool,
    backend: &Backend,
) -> Result<Vec<PathBuf>, Error> {
    let names: Vec<&str> = problem.axes.iter().map(|a| a.param.name()).collect();
    // With --seeds, the conditions are the roads: road_seed is their column.
    let mut varied: Vec<crate::params::Param> = sc.sweep.iter().map(|a| a.param).collect();
    if problem.objective.seeds > 1 {
        varied.push(crate::params::Param::RoadSeed);
    }
    let mut params = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::input(format!("writing best_params.csv: {e}"));
    params
        .write_record(names.iter().copied().chain(varied.iter().map(|p| p.name())))
        .map_err(err)?;
    for c in &problem.conditions {
        let p = problem.point(unit, c);
        params
            .write_record(
                problem
                    .axes
                    .iter()
                    .map(|a| a.param)
                    .chain(varied.iter().copied())
                    .map(|q| format_value(p[q])),
            )
            .map_err(err)?;
    }
    let params = params
        .into_inner()
        .map_err(|e| Error::input(format!("writing best_params.csv: {e}")))?;
    let params_path = dir.join("best_params.csv");
    write_atomically(&params_path, &params)?;
    let mut written = vec![params_path.clone()];
    let best_csv = dir.join("best.csv");
    // With --trace-best: the case's and the baseline's instances at the first condition
    // (best.csv is case-major: each case's conditions in turn).
    let cases = sc.case_list();
    let nc = problem.conditions.len();
    let traced: Vec<usize> = problem
        .objective
        .cases()
        .into_iter()
        .filter_map(|c| {
            cases
                .iter()
                .position(|k| c.is_none_or(|c| k.name == c))
                .map(|k| k * nc)
        })
        .collect();
    let plan = super::simulate::prepare(
        scenario_path,
        &super::simulate::SimulateArgs {
            params: Some(&params_path),
            out: Some(&best_csv),
            trace: if trace_best { &traced } else { &[] },
            trace_every: 1,
            // The folder's files are this run's: an earlier run's best.csv goes.
            force: true,
            ..Default::default()
        },
        &|_| {},
    )?;
    let report = super::simulate::run(plan, backend, &|_| {})?;
    written.extend(report.written);
    if trace_best {
        let trace = super::simulate::trace_path(&best_csv);
        let stem = dir.join("best");
        let signals = ["body_accel", "working_space", "tyre_load"].map(String::from);
        for stem in crate::plot::plot_trace(&trace, &signals, Some(&stem), false)? {
            written.extend(picture_files(&stem));
        }
        for stem in crate::plot::plot_trace(&trace, &signals[..1], Some(&stem), true)? {
            written.extend(picture_files(&stem));
            written.push(stem.with_extension("csv"));
        }
    }
    Ok(written)
}

/// `history.csv`: generation, evaluations, best (the best design so far in Deb's order: the
/// best feasible, or while none is the least violating), best_feasible (1/0), best_violation,
/// median, sigma, feasible_fraction (an empty cell where a value is undefined: no design with
/// a value yet, the initial design's σ).
pub(super) fn write_history(
    dir: &Path,
    generations: &[crate::explore::optimise::Generation],
) -> Result<(), Error> {
    let mut history = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::input(format!("writing history.csv: {e}"));
    history
        .write_record([
            "generation",
            "evaluations",
            "best",
            "best_feasible",
            "best_violation",
            "median",
            "sigma",
            "feasible_fraction",
        ])
        .map_err(err)?;
    for g in generations {
        let cell = |v: f64| {
            if v.is_finite() {
                format_value(v)
            } else {
                String::new()
            }
        };
        history
            .write_record([
                g.generation.to_string(),
                g.evaluations.to_string(),
                cell(g.best),
                if g.best.is_finite() {
                    u8::from(g.best_feasible).to_string()
                } else {
                    String::new()
                },
                cell(g.best_violation),
                cell(g.median),
                cell(g.sigma),
                format_value(g.feasible_fraction),
            ])
            .map_err(err)?;
    }
    let history = history
        .into_inner()
        .map_err(|e| Error::input(format!("writing history.csv: {e}")))?;
    write_atomically(&dir.join("history.csv"), &history)
}

/// The scenario's own design (the `[parameters]` values of the design variables, else the
/// model's defaults: for the shipped scenarios the paper's) evaluated like a candidate, so the
/// optimum can be read against it.
pub struct Reference {
    pub objective: f64,
    pub feasible: bool,
    pub json: serde_json::Value,
    /// What evaluating it took (every condition, case and baseline).
    pub instance_steps: u64,
}

pub fn reference_design(
    sc: &Scenario,
    problem: &Problem,
    backend: &Backend,
) -> Result<Reference, Error> {
    let unit: Vec<f64> = problem
        .axes
        .iter()
        .map(|a| crate::explore::design::unit_of(sc.fixed[a.param], a.from, a.to, a.log))
        .collect();
    let (e, instance_steps) = evaluate(sc, problem, std::slice::from_ref(&unit), backend)?;
    let e = &e[0];
    let design: serde_json::Map<String, serde_json::Value> = problem
        .axes
        .iter()
        .map(|a| (a.param.name().to_string(), json!(sc.fixed[a.param])))
        .collect();
    let objective = if e.objective.is_finite() {
        json!(e.objective)
    } else {
        serde_json::Value::Null
    };
    Ok(Reference {
        instance_steps,
        objective: e.objective,
        feasible: e.feasible(),
        json: json!({
            "design": design,
            "objective": objective,
            "feasible": e.feasible(),
            "constraints": problem
                .constraints
                .iter()
                .zip(&e.constraint_values)
                .map(|(c, &v)| json!({
                    "constraint": c.label(),
                    "value": if v.is_finite() { json!(v) } else { serde_json::Value::Null },
                    "satisfied": c.violation(v) == 0.0,
                }))
                .collect::<Vec<_>>(),
        }),
    })
}
