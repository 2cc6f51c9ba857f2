//! `frictionmap optimise`: CMA-ES over a scenario's `[space]` at every `[sweep]` condition, the
//! best feasible design re-simulated into `best.csv` through `simulate --params
//! best_params.csv` (so that the user's own `simulate` reproduces it), with `summary.json` and
//! `history.csv`, all in the output folder.

use crate::error::Error;
use crate::explore::appraise::{appraise, Appraisal};
use crate::explore::cmaes::default_population;
use crate::explore::optimise::{
    default_concurrency, evaluate, optimise as search, Aggregate, Constraint, Outcome, Problem,
    Settings,
};
use crate::explore::study::Objective;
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
pub(super) fn shard_json(args: &OptimiseArgs) -> Option<serde_json::Value> {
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

use super::optimise_files::{
    appraisal_notes, constraints_json, design_json, diagnostics_json, evaluated_json,
    interval_json, number, reference_json, validation_json, write_best, write_history,
};
pub use super::optimise_files::{reference_design, Reference};
use super::optimise_front::front;
use super::optimise_pictures::{draw_convergence, picture_files};

/// Checks every file optimise may write into its folder before anything runs
/// ([`crate::run::output::claim_in_dir`]): none a folder, none an input (the scenario), none
/// through a link, none an earlier run's without `--force` (two shards' searches into one
/// folder would otherwise replace each other's results).
pub fn check_outputs(dir: &Path) -> Result<(), Error> {
    crate::run::output::claim_in_dir(dir, &OUTPUTS)
}

/// Removes outputs of an earlier run that this one does not write, so that a folder never
/// pairs a new summary with an old best design.
pub(super) fn remove_stale(dir: &Path, keep: &[&str]) -> Result<(), Error> {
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

/// What a finished search says on standard error: the answer (or why there is none), the
/// scenario's own design; `constraints_empty`: the search had no constraint.
pub fn say_outcome(done: &Optimised, constraints_empty: bool) {
    let outcome = &done.outcome;
    match &done.best {
        _ if done.front_size.is_some() => crate::say!(
            "front of {} designs evaluated ({} generations){}",
            outcome.evaluations,
            outcome.history.len(),
            if done.front_size == Some(0) {
                ": no design is feasible with a value of every objective, so pareto.csv holds the least violating front (its feasible column 0); relax the constraints, widen the [space], or check that the objectives are defined (a ratio to a baseline of 0 is not)"
            } else {
                ""
            }
        ),
        Some(b) => crate::say!(
            "{} {:.6} after {} designs in {} runs",
            if done.appraisal.as_ref().is_some_and(|a| a.validation.is_some()) {
                "the answer, the best design feasible on the validation seeds, gives there"
            } else {
                "best feasible objective"
            },
            b.objective,
            outcome.evaluations,
            outcome.runs,
        ),
        None if constraints_empty => crate::say!(
            "no design of the {} evaluated has a value of the objective (each diverged or its metric is undefined there); summary.json has no design",
            outcome.evaluations
        ),
        None => crate::say!(
            "no feasible design in {} evaluated{}: summary.json's least_violating has the closest design and each constraint's margin; relax them or widen the [space]",
            outcome.evaluations,
            if outcome.best.is_some() { " that holds on the validation seeds" } else { "" }
        ),
    }
    if let Some(r) = &done.reference {
        if r.objective.is_finite() {
            crate::say!(
                "the scenario's own design gives {:.6}{} (summary.json: reference)",
                r.objective,
                if r.feasible { "" } else { ", infeasible" }
            );
        } else {
            crate::say!(
                "the scenario's own design has no value of the objective (it diverged, or the metric or its baseline is 0 or undefined there)"
            );
        }
    }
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

/// `frictionmap optimise`: the command line's options to the work and its report.
pub fn optimise_command(args: super::args::OptimiseArgs) -> Result<(), crate::Error> {
    use crate::command::launch::study;
    use crate::command::terminal::written;

    use crate::scenario::Scenario;

    let super::args::OptimiseArgs {
        scenario,
        objective,
        method,
        objectives,
        constraints,
        report,
        budget,
        population,
        seed,
        validate_seeds,
        validate_top,
        trace_best,
        shard,
        backend,
        out_dir,
    } = args;
    use crate::command::args::OptimiseMethodArg;
    let shard = shard
        .map(|s| crate::run::shard::Shard::parse(&s, &|k| std::env::var(k).ok()))
        .transpose()?;
    // A shard is an independent search from its own seed.
    let base_seed = seed;
    let seed = match shard {
        Some(sh) => seed.checked_add(sh.index as u64).ok_or_else(|| {
            crate::Error::input(format!(
                "--seed {seed} with --shard {}/{}: the shard's seed {seed} + {} is past {}",
                sh.index,
                sh.count,
                sh.index,
                u64::MAX
            ))
        })?,
        None => seed,
    };
    if let Some(sh) = shard {
        crate::say!(
            "shard {}/{}: an independent search from seed {seed}",
            sh.index,
            sh.count
        );
    }
    if method == OptimiseMethodArg::Nsga2 {
        for (given, option) in [
            (validate_seeds.is_some(), "--validate-seeds"),
            (validate_top.is_some(), "--validate-top"),
            (trace_best, "--trace-best"),
        ] {
            if given {
                return Err(crate::Error::input(format!(
                    "{option} belongs to the single-objective search: a front (--method nsga2) is not validated or traced; check a design of pareto.csv with simulate --seeds N --baseline CASE"
                )));
            }
        }
    }
    match (method, objectives.is_empty()) {
        (OptimiseMethodArg::Nsga2, true) => return Err(crate::Error::input(
            "--method nsga2 makes a front: name the further objectives with --objectives M2[,M3]",
        )),
        (OptimiseMethodArg::Cmaes, false) => return Err(crate::Error::input(
            "--objectives asks for a front: add --method nsga2 (cmaes optimises --metric alone)",
        )),
        _ => {}
    }
    let sc = Scenario::load(&scenario)?;
    if objective.aggregate.is_some()
        && sc.sweep.is_empty()
        && objective.seeds.is_none_or(|n| n <= 1)
    {
        return Err(crate::Error::input(format!(
            "--aggregate combines the [sweep]'s conditions (or the roads of --seeds), and {} has neither",
            sc.source
        )));
    }
    let aggregate_over_conditions = objective.aggregate();
    let objective = objective.resolve(&sc)?;
    let args = crate::command::optimise::OptimiseArgs {
        extra_objectives: &objectives,
        report: &report,
        aggregate: aggregate_over_conditions,
        constraints: &constraints,
        budget,
        population,
        seed,
        validate_seeds: validate_seeds.unwrap_or(16),
        validate_top: validate_top.unwrap_or(5),
        trace_best,
        shard: shard.map(|s| (s, base_seed)),
        out_dir: &out_dir,
    };
    // Bad constraints and output names are refused before any backend opens.
    crate::command::optimise::constraints(&sc, &objective, &constraints)?;
    crate::command::optimise::check_outputs(&out_dir)?;
    study(&out_dir, backend, |backend, progress| {
        let done = crate::command::optimise::optimise(
            &scenario,
            &sc,
            &objective,
            &args,
            backend,
            &|done, total| crate::run::Progress::advanced(progress, done, total),
        )?;
        progress.bar.finish_and_clear();
        crate::command::optimise::say_outcome(&done, constraints.is_empty());
        crate::say!("wrote {}", written(&done.written));
        Ok(())
    })
}
