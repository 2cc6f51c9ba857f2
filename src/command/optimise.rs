//! `frictionmap optimise`: CMA-ES over a scenario's `[space]` at every `[sweep]` condition, the
//! best feasible design re-simulated into `best.csv` through `simulate --params
//! best_params.csv` (so that the user's own `simulate` reproduces it), with `summary.json` and
//! `history.csv`, all in the output folder.

use crate::error::Error;
use crate::explore::appraise::{appraise, Appraisal, Checked};
use crate::explore::cmaes::default_population;
use crate::explore::optimise::{
    default_concurrency, evaluate, optimise as search, Aggregate, Constraint, Outcome, Problem,
    Settings,
};
use crate::explore::study::Objective;
use crate::run::output::csv::format_value;
use crate::run::output::write_atomically;
use crate::run::Backend;
use crate::scenario::Scenario;
use serde_json::json;
use std::path::{Path, PathBuf};

/// What `optimise` was asked for beyond the scenario and the objective.
pub struct OptimiseArgs<'a> {
    /// NSGA-II on these further objectives (metrics of the case) besides the first; empty:
    /// CMA-ES on the first alone.
    pub extra_objectives: &'a [String],
    /// `--report`: further metrics of the case reported beside each design.
    pub report: &'a [String],
    pub aggregate: Aggregate,
    pub constraints: &'a [String],
    pub budget: usize,
    pub population: Option<usize>,
    pub seed: u64,
    /// Fresh road seeds to validate the leading designs on (0: none).
    pub validate_seeds: usize,
    /// Leading designs to validate.
    pub validate_top: usize,
    /// `--trace-best`: the answer's time histories and spectra beside the baseline's.
    pub trace_best: bool,
    /// `--shard K/N` of a multi-start search, with the base seed (`seed` is base + K).
    pub shard: Option<(crate::run::shard::Shard, u64)>,
    pub out_dir: &'a Path,
}

/// The shard record of a multi-start search's summary.
fn shard_json(args: &OptimiseArgs) -> Option<serde_json::Value> {
    args.shard.map(|(s, base)| {
        json!({
            "index": s.index,
            "count": s.count,
            "base_seed": base,
            "seed": args.seed,
        })
    })
}

/// Instances a generation should hold to fill the backend: thousands on a GPU, a few per core
/// on the CPU reference.
fn fill(backend: &Backend) -> usize {
    match backend {
        Backend::Gpu(_) => 4096,
        Backend::Cpu => 8 * rayon::current_num_threads(),
    }
}

/// The modes of the objective's case (what its metrics apply to).
fn case_modes(sc: &Scenario, objective: &Objective) -> crate::model::Modes {
    sc.instances_from_points(&[sc.fixed])
        .into_iter()
        .find(|i| objective.case.as_deref().is_none_or(|c| i.case == c))
        .map(|i| i.modes)
        .unwrap_or(sc.modes)
}

/// Checks the constraints against the scenario's case (each must be a metric of it).
pub fn constraints(
    sc: &Scenario,
    objective: &Objective,
    texts: &[String],
) -> Result<Vec<Constraint>, Error> {
    let modes = case_modes(sc, objective);
    texts
        .iter()
        .map(|t| {
            let c = Constraint::parse(t)?;
            if !c.metric.applies(modes) {
                return Err(Error::input(format!(
                    "--constraint {t:?}: `{}` does not apply to {}",
                    c.metric.name(),
                    crate::explore::study::describe_case(
                        objective.case.as_deref().unwrap_or_default(),
                        modes
                    )
                )));
            }
            Ok(c)
        })
        .collect()
}

/// The files `optimise` writes into its folder (the pictures as `<stem>.png` and `.svg`).
pub const OUTPUTS: [&str; 26] = [
    "best.csv",
    "best.meta.json",
    "best_params.csv",
    "best.trace.csv",
    "best-body_accel.png",
    "best-body_accel.svg",
    "best-working_space.png",
    "best-working_space.svg",
    "best-tyre_load.png",
    "best-tyre_load.svg",
    "best-psd.png",
    "best-psd.svg",
    "best-psd.csv",
    "summary.json",
    "history.csv",
    "pareto.csv",
    "convergence.png",
    "convergence.svg",
    "front.png",
    "front.svg",
    "front-1-2.png",
    "front-1-2.svg",
    "front-1-3.png",
    "front-1-3.svg",
    "front-2-3.png",
    "front-2-3.svg",
];

use super::optimise_pictures::{draw_convergence, draw_front, picture_files};

/// Checks every file optimise may write into its folder before anything runs
/// ([`crate::run::output::claim_in_dir`]): none a folder, none an input (the scenario), none
/// through a link, none an earlier run's without `--force` (two shards' searches into one
/// folder would otherwise replace each other's results).
pub fn check_outputs(dir: &Path) -> Result<(), Error> {
    crate::run::output::claim_in_dir(dir, &OUTPUTS)
}

/// Removes outputs of an earlier run that this one does not write, so that a folder never
/// pairs a new summary with an old best design.
fn remove_stale(dir: &Path, keep: &[&str]) -> Result<(), Error> {
    for name in OUTPUTS.iter().filter(|n| !keep.contains(n)) {
        let p = dir.join(name);
        match std::fs::remove_file(&p) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(Error::io(&p, e)),
        }
    }
    Ok(())
}

/// What a search found and wrote.
pub struct Optimised {
    /// The answer: the best design feasible on validation (single-objective searches).
    pub best: Option<crate::explore::optimise::Evaluated>,
    /// The validation, references and diagnostics (single-objective searches).
    pub appraisal: Option<Appraisal>,
    pub outcome: Outcome,
    pub written: Vec<PathBuf>,
    /// The scenario's own design, evaluated like a candidate (single-objective searches).
    pub reference: Option<Reference>,
    /// Designs on the front (multi-objective searches).
    pub front_size: Option<usize>,
}

/// Runs the search and writes its files.
pub fn optimise(
    scenario_path: &Path,
    sc: &Scenario,
    objective: &Objective,
    args: &OptimiseArgs,
    backend: &Backend,
    progress: &dyn Fn(usize, usize),
) -> Result<Optimised, Error> {
    let constraints = constraints(sc, objective, args.constraints)?;
    let mut problem = Problem::new(sc, objective.clone(), args.aggregate, constraints)?;
    problem.extra_objectives = extra_objectives(sc, objective, args.extra_objectives)?;
    problem.report = reported_metrics(sc, objective, args.report)?;
    if let Some(p) = args.population {
        if !(2..=100_000).contains(&p) {
            return Err(Error::input(format!(
                "--population = {p} is not allowed; expected 2 ≤ designs ≤ 100000"
            )));
        }
        if p > args.budget {
            return Err(Error::input(format!(
                "--population = {p} is more than --budget = {}: a generation cannot hold more designs than the whole search; raise --budget or lower --population",
                args.budget
            )));
        }
    }
    if !(1..=100).contains(&args.validate_top) {
        return Err(Error::input(format!(
            "--validate-top = {} is not allowed; expected 1 ≤ designs ≤ 100",
            args.validate_top
        )));
    }
    if args.trace_best && sc.modes.model != crate::model::ModelKind::QuarterCar {
        return Err(Error::input(format!(
            "--trace-best draws the quarter car's body_accel, working_space and tyre_load; {} is a {} model: trace the answer with simulate SCENARIO --params best_params.csv --trace 0 instead",
            sc.source,
            sc.modes.model.name()
        )));
    }
    let validation = if args.validate_seeds == 0 || !problem.extra_objectives.is_empty() {
        None
    } else {
        problem.validation(args.validate_seeds)?
    };
    // CMA-ES's first population, or NSGA-II's: --population, else a tenth of the budget
    // (pymoo's habit of 10 to 20 generations at these budgets), even, within 8 and 200, never
    // above the budget.
    let lambda0 = if problem.extra_objectives.is_empty() {
        args.population
            .unwrap_or_else(|| default_population(problem.axes.len()))
    } else {
        (args
            .population
            .unwrap_or_else(|| (args.budget / 10).clamp(8, 200))
            .min(args.budget)
            / 2
            * 2)
        .max(4)
    };
    let settings = Settings {
        budget: args.budget,
        population: args.population,
        seed: args.seed,
        concurrent: default_concurrency(
            lambda0,
            fill(backend).div_ceil(problem.instances_per_design()),
            args.budget,
        ),
        keep: args.validate_top,
    };
    // A case that sets a design variable is refused (Problem::new); one that sets a condition
    // sees the same value at every condition: said, and kept in summary.json.
    let conditions: Vec<_> = sc
        .sweep
        .iter()
        .map(|a| (a.param, "the [sweep] condition"))
        .collect();
    let warnings = sc.overridden(&conditions);
    for w in &warnings {
        crate::say!("warning: {w}");
    }
    let sc_warnings = warnings.len();
    // The scenario's own design first: the yardstick of the result, and the plan's size.
    let reference = reference_design(sc, &problem, backend)?;
    let planned = reference.instance_steps as f64 * settings.budget as f64;
    let estimate = backend.estimate(&crate::engine::plan::Cost {
        instance_steps: planned as u64,
        work: planned,
        ..crate::engine::plan::Cost::none()
    });
    if planned > crate::engine::plan::MAX_INSTANCE_STEPS as f64 {
        return Err(Error::input(format!(
            "--budget = {}: about {planned:.2e} instance-steps at the scenario's own design's steps, more than the {:e} one plan may take; lower --budget or shorten the scenario",
            settings.budget,
            crate::engine::plan::MAX_INSTANCE_STEPS as f64
        )));
    }
    crate::say!(
        "plan: {} designs in generations of {}, {} instances each ({} {}, {}); at the scenario's own design's steps that is about {:.2e} instance-steps, estimated {estimate} on this backend (each design takes its own step)",
        settings.budget,
        lambda0,
        problem.instances_per_design(),
        problem.conditions.len(),
        if objective.seeds > 1 {
            "road seeds"
        } else {
            "conditions"
        },
        if objective.baseline.is_some() {
            "the case and the baseline"
        } else {
            "the case"
        },
        planned,
    );
    if !problem.extra_objectives.is_empty() {
        let (outcome, written, size) = front(
            sc, &problem, &settings, lambda0, args, backend, progress, &reference,
        )?;
        return Ok(Optimised {
            best: None,
            appraisal: None,
            outcome,
            written,
            reference: None,
            front_size: Some(size),
        });
    }
    // The estimate above is nominal (the backend's rates); the first part of the search, timed,
    // says what a design costs here: its planning, its batch and the backend's real rate.
    let started = std::time::Instant::now();
    let calibrated = std::cell::Cell::new(false);
    let appraised_designs = args.validate_top + 3 + 2 * problem.axes.len();
    let appraisal_conditions = validation
        .as_ref()
        .map_or(problem.conditions.len(), |v| v.conditions.len());
    // Timed once a tenth of the budget (and at least 2 s) has run: the first generation alone
    // is the Sobol' design, cheaper than the search's converging ones (measured 34 % low).
    let calibrating = |done: usize, total: usize| {
        if !calibrated.get()
            && done > 0
            && done < total
            && done * 10 >= total
            && started.elapsed() >= super::terminal::TIMED_AFTER
        {
            calibrated.set(true);
            let per_design = started.elapsed().as_secs_f64() / done as f64;
            let search_left = per_design * (total - done) as f64;
            let appraisal = per_design * appraised_designs as f64 * appraisal_conditions as f64
                / problem.conditions.len() as f64;
            crate::say!(
                "timed on the first {done} designs ({:.1} s): {} more for the search, {} for the validation and references",
                started.elapsed().as_secs_f64(),
                crate::run::backend::duration_text(search_left),
                crate::run::backend::duration_text(appraisal)
            );
        }
        progress(done, total)
    };
    let outcome = search(sc, &problem, &settings, lambda0, backend, &calibrating)?;
    // The leading designs checked on fresh roads (or re-simulated on the search's own), the
    // answer chosen among them, the references and the diagnostics.
    let appraisal = appraise(sc, &problem, &outcome, validation, backend)?;
    let dir = args.out_dir;
    let mut written = Vec::new();
    let answer = appraisal
        .answer()
        .filter(|a| a.evaluated.feasible())
        .cloned();
    remove_stale(
        dir,
        if answer.is_some() {
            &[
                "best.csv",
                "best.meta.json",
                "best_params.csv",
                "best.trace.csv",
                "summary.json",
                "history.csv",
            ]
        } else {
            // The pictures go too, and are redrawn below where there is something to draw.
            &["summary.json", "history.csv"]
        },
    )?;

    write_history(dir, &outcome.history)?;
    written.push(dir.join("history.csv"));
    let objective_label = problem.aggregate.apply_to(&problem.objective.label());
    if let Some(stem) = draw_convergence(dir, &outcome.history, &objective_label)? {
        written.extend(picture_files(&stem));
    }

    let mut summary = crate::run::output::meta::header_fields(&sc.source, sc.modes, backend);
    summary.insert("method".into(), json!("cmaes"));
    summary.insert("metric".into(), json!(objective.metric.name()));
    summary.insert("case".into(), json!(objective.case));
    summary.insert("baseline".into(), json!(objective.baseline));
    summary.insert("aggregate".into(), json!(args.aggregate.name()));
    summary.insert("objective_label".into(), json!(objective_label));
    summary.insert("conditions".into(), json!(problem.conditions.len()));
    summary.insert("seeds".into(), json!(problem.objective.seeds));
    summary.insert("evaluations".into(), json!(outcome.evaluations));
    summary.insert("generations".into(), json!(outcome.history.len()));
    summary.insert("runs".into(), json!(outcome.runs));
    summary.insert(
        "stops".into(),
        json!(outcome
            .stops
            .iter()
            .map(|(lambda, stop)| json!({"population": lambda, "reason": stop.name()}))
            .collect::<Vec<_>>()),
    );
    summary.insert("population".into(), json!(lambda0));
    summary.insert("concurrent_designs".into(), json!(settings.concurrent));
    summary.insert("seed".into(), json!(args.seed));
    if let Some(sh) = shard_json(args) {
        summary.insert("shard".into(), sh);
    }
    summary.insert(
        "instance_steps".into(),
        json!(outcome.instance_steps + appraisal.instance_steps),
    );
    summary.insert("reference".into(), reference.json.clone());
    let mut warnings = warnings;
    let notes = appraisal_notes(sc, &problem, &appraisal, &mut warnings);
    for n in &notes {
        crate::say!("{n}");
    }
    for w in warnings.iter().skip(sc_warnings) {
        crate::say!("warning: {w}");
    }
    summary.insert("warnings".into(), json!(warnings));
    summary.insert("notes".into(), json!(notes));
    summary.insert(
        "validation".into(),
        validation_json(sc, &problem, &appraisal),
    );
    summary.insert(
        "references".into(),
        json!(appraisal
            .references
            .iter()
            .map(|r| (r.name.to_string(), reference_json(&problem, r)))
            .collect::<serde_json::Map<_, _>>()),
    );
    summary.insert("diagnostics".into(), diagnostics_json(&appraisal));
    match &answer {
        None => {
            summary.insert("feasible".into(), json!(false));
            summary.insert("design".into(), serde_json::Value::Null);
            summary.insert("objective".into(), serde_json::Value::Null);
            summary.insert(
                "constraints".into(),
                json!(problem
                    .constraints
                    .iter()
                    .map(|c| json!({"constraint": c.label()}))
                    .collect::<Vec<_>>()),
            );
            // What came closest, with each constraint's margin: where to relax.
            let least = appraisal
                .answer()
                .map(|c| &c.evaluated)
                .or(outcome.leaders.first());
            summary.insert(
                "least_violating".into(),
                least.map_or(serde_json::Value::Null, |e| evaluated_json(sc, &problem, e)),
            );
        }
        Some(best) => {
            // The answer re-simulated at the search's conditions: its objective and
            // constraints there come from this run, not from the search's memory.
            let (again, _) = evaluate(
                sc,
                &problem,
                std::slice::from_ref(&best.evaluated.unit),
                backend,
            )?;
            let again = &again[0];
            let in_search = outcome
                .leaders
                .iter()
                .find(|l| l.unit == best.evaluated.unit)
                .map_or(f64::NAN, |l| l.objective);
            // The answer as it was checked (on the validation seeds, or the search's own
            // conditions on a road without seeds): feasible there by construction.
            summary.insert("feasible".into(), json!(best.evaluated.feasible()));
            summary.insert(
                "checked_on".into(),
                json!(match appraisal.validation {
                    Some(_) => "validation",
                    None => "search_conditions",
                }),
            );
            summary.insert(
                "design".into(),
                json!(design_json(sc, &problem, &again.unit)),
            );
            summary.insert("objective".into(), json!(best.evaluated.objective));
            summary.insert("interval".into(), interval_json(&best.interval));
            summary.insert("objective_in_search".into(), json!(in_search));
            summary.insert(
                "constraints".into(),
                json!(constraints_json(
                    &problem,
                    &best.evaluated.constraint_values
                )),
            );
            // The same design re-simulated at the search's conditions: best.csv's rows.
            summary.insert(
                "on_search_conditions".into(),
                json!({
                    "objective": number(again.objective),
                    "feasible": again.feasible(),
                    "constraints": constraints_json(&problem, &again.constraint_values),
                }),
            );
            summary.insert(
                "report".into(),
                json!(problem
                    .report
                    .iter()
                    .zip(&best.evaluated.reported)
                    .map(|(m, &v)| (
                        crate::explore::optimise::value_name(problem.aggregate, m.name()),
                        number(v)
                    ))
                    .collect::<serde_json::Map<_, _>>()),
            );
            written.extend(write_best(
                scenario_path,
                sc,
                &problem,
                &again.unit,
                dir,
                args.trace_best,
                backend,
            )?);
        }
    }
    crate::run::output::meta::insert_fallback(&mut summary);
    let text = crate::run::output::meta::to_json(&summary);
    write_atomically(&dir.join("summary.json"), text.as_bytes())?;
    written.push(dir.join("summary.json"));
    Ok(Optimised {
        best: answer.map(|a| a.evaluated),
        appraisal: Some(appraisal),
        outcome,
        written,
        reference: Some(reference),
        front_size: None,
    })
}

/// A number to six significant figures, for messages.
fn short(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e6) {
        format!("{v:.5e}")
    } else {
        format!("{}", (v * 1e6).round() / 1e6)
    }
}

/// A design's variables by name.
fn design_json(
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

fn number(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else {
        serde_json::Value::Null
    }
}

/// Each constraint's value, margin (inside the limit by, negative: violated by) and verdict.
fn constraints_json(problem: &Problem, values: &[f64]) -> Vec<serde_json::Value> {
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

fn evaluated_json(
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

fn interval_json(r: &Option<crate::numerics::stats::Replicates>) -> serde_json::Value {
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

fn checked_json(sc: &Scenario, problem: &Problem, c: &Checked) -> serde_json::Value {
    let mut v = evaluated_json(sc, problem, &c.evaluated);
    v["per_seed"] = json!(c.per_seed.iter().map(|&x| number(x)).collect::<Vec<_>>());
    v["interval"] = interval_json(&c.interval);
    v
}

/// The validation block: the seeds, each leading design on them, which is the answer.
fn validation_json(sc: &Scenario, problem: &Problem, a: &Appraisal) -> serde_json::Value {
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

fn reference_json(problem: &Problem, r: &crate::explore::appraise::Reference) -> serde_json::Value {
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

fn diagnostics_json(a: &Appraisal) -> serde_json::Value {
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
fn appraisal_notes(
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
            notes.push(if ans.evaluated.feasible() {
                format!(
                    "validated on {} fresh road seeds ({} to {}): {feasible} of the {} leading designs feasible; the answer (search rank {}) gives {}",
                    v.seeds.len(),
                    v.seeds[0],
                    v.seeds[v.seeds.len() - 1],
                    a.candidates.len(),
                    k + 1,
                    fmt(ans),
                )
            } else {
                format!(
                    "validated on {} fresh road seeds ({} to {}): none of the {} leading designs is feasible there, so there is no answer; the least violating (search rank {}) gives {} (summary.json's least_violating has each constraint's margin)",
                    v.seeds.len(),
                    v.seeds[0],
                    v.seeds[v.seeds.len() - 1],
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
                        "with the control off (b = 0) the answer's hardware does as well or better ({}): the balance law adds nothing measurable here",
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
                        "with the control off (b = 0) the answer's hardware rides as well or better ({}) but fails {}: the balance law buys feasibility at a cost in the objective",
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
fn write_best(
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

fn reference_design(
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

/// `history.csv`: generation, evaluations, best (the best design so far in Deb's order: the
/// best feasible, or while none is the least violating), best_feasible (1/0), best_violation,
/// median, sigma, feasible_fraction (an empty cell where a value is undefined: no design with
/// a value yet, the initial design's σ).
fn write_history(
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

/// The column names of the objectives: `mean_body_accel_wk_rms_over_passive`,
/// `mean_hydraulic_power_mean`.
fn objective_names(problem: &Problem) -> Vec<String> {
    std::iter::once(problem.objective.label().replace('/', "_over_"))
        .chain(
            problem
                .extra_objectives
                .iter()
                .map(|m| m.name().to_string()),
        )
        .map(|m| crate::explore::optimise::value_name(problem.aggregate, &m))
        .collect()
}

/// What the front's pictures mark beside the front: the scenario's own design, the baseline
/// car (a point where each objective is defined for it, else its line ratio = 1), and each
/// constraint on a metric that is also an objective, as its limit line.
fn front_marks(
    sc: &Scenario,
    problem: &Problem,
    backend: &Backend,
) -> Result<super::optimise_pictures::Marks, Error> {
    let own: Vec<f64> = problem
        .axes
        .iter()
        .map(|a| crate::numerics::unit::unit_of(sc.fixed[a.param], a.from, a.to, a.log))
        .collect();
    let (e, _) = evaluate(sc, problem, std::slice::from_ref(&own), backend)?;
    let mut points = vec![("the scenario's design".to_string(), e[0].objectives())];
    let mut lines = vec![];
    if let Some(base) = &problem.objective.baseline {
        let mut as_baseline = problem.clone();
        as_baseline.objective.case = Some(base.clone());
        let (b, _) = evaluate(sc, &as_baseline, std::slice::from_ref(&own), backend)?;
        let f = b[0].objectives();
        if f.iter().all(|v| v.is_finite()) {
            points.push((format!("{base} (baseline)"), f));
        } else {
            // The ratio objective is 1 for the baseline by definition.
            lines.push((format!("{base} (baseline): ratio 1"), 0, 1.0));
        }
    }
    for c in &problem.constraints {
        if let Some(k) = problem
            .extra_objectives
            .iter()
            .position(|&m| m == c.metric && problem.aggregate == c.aggregate)
        {
            lines.push((format!("limit {}", c.label()), k + 1, c.limit));
        }
    }
    Ok(super::optimise_pictures::Marks { points, lines })
}

/// `name` as a metric of the objective's case, for option `option` (`--report`,
/// `--objectives`): unknown names get the nearest one, a metric the case has none of says so.
fn case_metric(
    sc: &Scenario,
    objective: &Objective,
    option: &str,
    name: &str,
) -> Result<crate::model::metrics::Metric, Error> {
    use crate::model::metrics::Metric;
    let modes = case_modes(sc, objective);
    let m = Metric::from_name(name).ok_or_else(|| {
        let hint = crate::params::suggest(name, Metric::ALL.iter().map(|m| m.name()))
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default();
        Error::input(format!("{option}: `{name}` is not a metric{hint}"))
    })?;
    if !m.applies(modes) {
        return Err(Error::input(format!(
            "{option}: `{name}` does not apply to {}",
            crate::explore::study::describe_case(
                objective.case.as_deref().unwrap_or_default(),
                modes
            )
        )));
    }
    Ok(m)
}

/// The metrics of `--report`, each a metric of the case.
fn reported_metrics(
    sc: &Scenario,
    objective: &Objective,
    names: &[String],
) -> Result<Vec<crate::model::metrics::Metric>, Error> {
    names
        .iter()
        .map(|n| {
            let n = n.trim();
            if n.is_empty() {
                return Err(Error::input(
                    "--report: an empty metric name (a stray comma?); write e.g. --report working_space_peak,tyre_load_ratio",
                ));
            }
            case_metric(sc, objective, "--report", n)
        })
        .collect()
}

/// The further objectives of `--objectives`, each a metric of the case.
fn extra_objectives(
    sc: &Scenario,
    objective: &Objective,
    names: &[String],
) -> Result<Vec<crate::model::metrics::Metric>, Error> {
    if names.len() > 2 {
        return Err(Error::input(format!(
            "--objectives names {} further objectives; a front takes two or three objectives in all",
            names.len()
        )));
    }
    if let Some(n) = names
        .iter()
        .enumerate()
        .find_map(|(i, n)| names[..i].contains(n).then_some(n))
    {
        return Err(Error::input(format!(
            "--objectives names `{n}` twice; each objective once"
        )));
    }
    names
        .iter()
        .map(|n| {
            let m = case_metric(sc, objective, "--objectives", n)?;
            if m == objective.metric {
                return Err(Error::input(format!(
                    "--objectives: `{n}` is already the --metric"
                )));
            }
            Ok(m)
        })
        .collect()
}

/// The multi-objective search: NSGA-II, its final front re-simulated into `pareto.csv` (the
/// design variables, each objective, each constraint's value), with `summary.json` and
/// `history.csv`.
#[allow(clippy::too_many_arguments)]
fn front(
    sc: &Scenario,
    problem: &Problem,
    settings: &Settings,
    lambda0: usize,
    args: &OptimiseArgs,
    backend: &Backend,
    progress: &dyn Fn(usize, usize),
    reference: &Reference,
) -> Result<(Outcome, Vec<PathBuf>, usize), Error> {
    if settings.budget < 4 {
        return Err(Error::input(format!(
            "--budget = {} is too small for a front: NSGA-II needs a population of at least 4 designs",
            settings.budget
        )));
    }
    // An even population within the budget.
    let population = lambda0;
    let out = crate::explore::optimise::optimise_front(
        sc, problem, settings, population, backend, progress,
    )?;
    let dir = args.out_dir;
    // Every picture is removed here and redrawn below: one of another number of objectives
    // (or of a run with no front) is stale.
    remove_stale(dir, &["pareto.csv", "summary.json", "history.csv"])?;
    write_history(dir, &out.history)?;
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::input(format!("writing pareto.csv: {e}"));
    // Value columns are named after the aggregate and the metric (`mean_hydraulic_power_mean`,
    // `max_working_space_peak`), the ratio's `/` as `_over_`; `feasible` says whether the
    // design meets every constraint (the front holds the least violating designs where none
    // does).
    let names = objective_names(problem);
    let mut header: Vec<String> = problem
        .axes
        .iter()
        .map(|a| a.param.name().to_string())
        .collect();
    header.extend(names.iter().cloned());
    // A constraint or reported value that is already a column (the same metric and
    // aggregate as an objective) is not repeated.
    let mut keep_constraint = vec![];
    for c in &problem.constraints {
        let name = c.value_name();
        keep_constraint.push(!header.contains(&name));
        if !header.contains(&name) {
            header.push(name);
        }
    }
    let mut keep_report = vec![];
    for m in &problem.report {
        let name = crate::explore::optimise::value_name(problem.aggregate, m.name());
        keep_report.push(!header.contains(&name));
        if !header.contains(&name) {
            header.push(name);
        }
    }
    header.push("feasible".into());
    w.write_record(&header).map_err(err)?;
    for e in &out.front {
        let p = problem.point(&e.unit, &sc.fixed);
        let mut row: Vec<String> = problem
            .axes
            .iter()
            .map(|a| format_value(p[a.param]))
            .collect();
        row.push(format_value(e.objective));
        row.extend(e.extra.iter().map(|v| format_value(*v)));
        let kept = |values: &[f64], keep: &[bool]| -> Vec<String> {
            values
                .iter()
                .zip(keep)
                .filter(|(_, &k)| k)
                .map(|(v, _)| format_value(*v))
                .collect()
        };
        row.extend(kept(&e.constraint_values, &keep_constraint));
        row.extend(kept(&e.reported, &keep_report));
        row.push(u8::from(e.feasible()).to_string());
        w.write_record(&row).map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::input(format!("writing pareto.csv: {e}")))?;
    write_atomically(&dir.join("pareto.csv"), &bytes)?;
    let mut summary = crate::run::output::meta::header_fields(&sc.source, sc.modes, backend);
    summary.insert("method".into(), json!("nsga2"));
    summary.insert("objectives".into(), json!(names));
    summary.insert(
        "constraints".into(),
        json!(problem
            .constraints
            .iter()
            .map(|c| c.label())
            .collect::<Vec<_>>()),
    );
    summary.insert("conditions".into(), json!(problem.conditions.len()));
    summary.insert("seeds".into(), json!(problem.objective.seeds));
    summary.insert("evaluations".into(), json!(out.evaluations));
    summary.insert("generations".into(), json!(out.history.len()));
    summary.insert("population".into(), json!(population));
    summary.insert("seed".into(), json!(args.seed));
    if let Some(sh) = shard_json(args) {
        summary.insert("shard".into(), sh);
    }
    let feasible = out.front.iter().filter(|e| e.feasible()).count();
    summary.insert("front_size".into(), json!(feasible));
    summary.insert(
        "notes".into(),
        json!([format!(
            "a front is not validated on fresh road seeds{}: to sign one of its designs, run it with simulate --seeds N --baseline CASE, or optimise with that design's neighbourhood as the [space]",
            if problem.random_road { "" } else { " (this road has none)" }
        )]),
    );
    summary.insert("front_rows".into(), json!(out.front.len()));
    summary.insert("reference".into(), reference.json.clone());
    summary.insert("feasible".into(), json!(feasible > 0));
    summary.insert("instance_steps".into(), json!(out.instance_steps));
    let text = crate::run::output::meta::to_json(&summary);
    write_atomically(&dir.join("summary.json"), text.as_bytes())?;
    let mut written: Vec<PathBuf> = ["pareto.csv", "history.csv", "summary.json"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    let first = names[0].clone();
    if let Some(stem) = draw_convergence(dir, &out.history, &first)? {
        written.extend(picture_files(&stem));
    }
    let points: Vec<Vec<f64>> = out
        .front
        .iter()
        .filter(|e| e.feasible())
        .map(crate::explore::optimise::Evaluated::objectives)
        .collect();
    let marks = front_marks(sc, problem, backend)?;
    for stem in draw_front(dir, &names, &points, &marks)? {
        written.extend(picture_files(&stem));
    }
    let size = feasible;
    let outcome = Outcome {
        best: None,
        leaders: vec![],
        history: out.history,
        evaluations: out.evaluations,
        runs: 1,
        stops: vec![],
        instance_steps: out.instance_steps,
    };
    Ok((outcome, written, size))
}
