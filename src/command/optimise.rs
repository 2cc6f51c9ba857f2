//! `frictionmap optimise`: CMA-ES over a scenario's `[space]` at every `[sweep]` condition, the
//! best feasible design re-simulated into `best.csv` through `simulate --params
//! best_params.csv` (so that the user's own `simulate` reproduces it), with `summary.json` and
//! `history.csv`, all in the output folder.

use crate::error::Error;
use crate::explore::optimise::{
    default_lambda, evaluate, optimise as search, Aggregate, Constraint, Outcome, Problem, Settings,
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
    pub aggregate: Aggregate,
    pub constraints: &'a [String],
    pub budget: usize,
    pub population: Option<usize>,
    pub seed: u64,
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
pub const OUTPUTS: [&str; 16] = [
    "best.csv",
    "best.meta.json",
    "best_params.csv",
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
    let settings = Settings {
        budget: args.budget,
        population: args.population,
        seed: args.seed,
    };
    let lambda0 = settings.population.unwrap_or_else(|| {
        default_lambda(
            problem.axes.len(),
            problem.instances_per_design(),
            fill(backend),
            settings.budget,
        )
    });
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
            outcome,
            written,
            reference: None,
            front_size: Some(size),
        });
    }
    let outcome = search(sc, &problem, &settings, lambda0, backend, progress)?;
    let dir = args.out_dir;
    let mut written = Vec::new();
    remove_stale(
        dir,
        if outcome.best.is_some() {
            &[
                "best.csv",
                "best.meta.json",
                "best_params.csv",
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
    let objective_label = format!("{}({})", args.aggregate.name(), problem.objective.label());
    if let Some(stem) = draw_convergence(dir, &outcome.history, &objective_label)? {
        written.extend(picture_files(&stem));
    }

    let names: Vec<&str> = problem.axes.iter().map(|a| a.param.name()).collect();
    let mut summary = crate::run::output::meta::header_fields(&sc.source, sc.modes, backend);
    summary.insert("method".into(), json!("cmaes"));
    summary.insert("metric".into(), json!(objective.metric.name()));
    summary.insert("case".into(), json!(objective.case));
    summary.insert("baseline".into(), json!(objective.baseline));
    summary.insert("aggregate".into(), json!(args.aggregate.name()));
    summary.insert("conditions".into(), json!(problem.conditions.len()));
    summary.insert("seeds".into(), json!(problem.objective.seeds));
    summary.insert("evaluations".into(), json!(outcome.evaluations));
    summary.insert("generations".into(), json!(outcome.history.len()));
    summary.insert("runs".into(), json!(outcome.runs));
    summary.insert("population".into(), json!(lambda0));
    summary.insert("seed".into(), json!(args.seed));
    if let Some(sh) = shard_json(args) {
        summary.insert("shard".into(), sh);
    }
    summary.insert("instance_steps".into(), json!(outcome.instance_steps));
    summary.insert("reference".into(), reference.json.clone());
    if !warnings.is_empty() {
        summary.insert("warnings".into(), json!(warnings));
    }
    match &outcome.best {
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
        }
        Some(best) => {
            // The best design re-simulated on its own: its objective and constraints come from
            // this run, not from the search's memory.
            let (again, _) = evaluate(sc, &problem, std::slice::from_ref(&best.unit), backend)?;
            let again = &again[0];
            let point = problem.point(&best.unit, &sc.fixed);
            let design: serde_json::Map<String, serde_json::Value> = problem
                .axes
                .iter()
                .map(|a| (a.param.name().to_string(), json!(point[a.param])))
                .collect();
            summary.insert("feasible".into(), json!(again.feasible()));
            summary.insert("design".into(), json!(design));
            summary.insert("objective".into(), json!(again.objective));
            summary.insert("objective_in_search".into(), json!(best.objective));
            summary.insert(
                "constraints".into(),
                json!(problem
                    .constraints
                    .iter()
                    .zip(&again.constraint_values)
                    .map(|(c, &v)| json!({
                        "constraint": c.label(),
                        "value": v,
                        "satisfied": c.violation(v) == 0.0,
                    }))
                    .collect::<Vec<_>>()),
            );

            // best_params.csv: one row per condition, the design variables and the swept
            // parameters, so that `simulate SCENARIO --params best_params.csv` reproduces
            // best.csv.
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
                let p = problem.point(&best.unit, c);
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
            written.push(params_path.clone());
            let best_csv = dir.join("best.csv");
            let plan = super::simulate::prepare(
                scenario_path,
                &super::simulate::SimulateArgs {
                    params: Some(&params_path),
                    out: Some(&best_csv),
                    // The folder's files are this run's: an earlier run's best.csv goes.
                    force: true,
                    ..Default::default()
                },
                &|_| {},
            )?;
            let report = super::simulate::run(plan, backend, &|_| {})?;
            written.extend(report.written);
        }
    }
    crate::run::output::meta::insert_fallback(&mut summary);
    let text = crate::run::output::meta::to_json(&summary);
    write_atomically(&dir.join("summary.json"), text.as_bytes())?;
    written.push(dir.join("summary.json"));
    Ok(Optimised {
        outcome,
        written,
        reference: Some(reference),
        front_size: None,
    })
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

/// `history.csv`: generation, evaluations, best, median, sigma, feasible_fraction (an empty
/// cell where a value is undefined: no feasible design yet, the initial design's σ).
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

/// The further objectives of `--objectives`, each a metric of the case.
fn extra_objectives(
    sc: &Scenario,
    objective: &Objective,
    names: &[String],
) -> Result<Vec<crate::model::metrics::Metric>, Error> {
    let modes = case_modes(sc, objective);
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
            let m = crate::model::metrics::Metric::from_name(n).ok_or_else(|| {
                let hint = crate::params::suggest(
                    n,
                    crate::model::metrics::Metric::ALL.iter().map(|m| m.name()),
                )
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
                Error::input(format!("--objectives: `{n}` is not a metric{hint}"))
            })?;
            if !m.applies(modes) || m == objective.metric {
                return Err(Error::input(format!(
                    "--objectives: `{n}` {}",
                    if m == objective.metric {
                        "is already the --metric".to_string()
                    } else {
                        format!(
                            "does not apply to {}",
                            crate::explore::study::describe_case(
                                objective.case.as_deref().unwrap_or_default(),
                                modes
                            )
                        )
                    }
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
    let population = (lambda0.min(settings.budget) / 2 * 2).max(4);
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
    let mut header: Vec<String> = problem
        .axes
        .iter()
        .map(|a| a.param.name().to_string())
        .collect();
    header.push(format!(
        "{}({})",
        problem.aggregate.name(),
        problem.objective.label()
    ));
    header.extend(
        problem
            .extra_objectives
            .iter()
            .map(|m| format!("{}({})", problem.aggregate.name(), m.name())),
    );
    header.extend(problem.constraints.iter().map(|c| c.label()));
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
        row.extend(e.constraint_values.iter().map(|v| format_value(*v)));
        w.write_record(&row).map_err(err)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| Error::input(format!("writing pareto.csv: {e}")))?;
    write_atomically(&dir.join("pareto.csv"), &bytes)?;
    let mut summary = crate::run::output::meta::header_fields(&sc.source, sc.modes, backend);
    summary.insert("method".into(), json!("nsga2"));
    summary.insert(
        "objectives".into(),
        json!(
            header[problem.axes.len()..problem.axes.len() + 1 + problem.extra_objectives.len()]
                .to_vec()
        ),
    );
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
    summary.insert("front_size".into(), json!(out.front.len()));
    summary.insert("reference".into(), reference.json.clone());
    summary.insert("feasible".into(), json!(!out.front.is_empty()));
    summary.insert("instance_steps".into(), json!(out.instance_steps));
    let text = crate::run::output::meta::to_json(&summary);
    write_atomically(&dir.join("summary.json"), text.as_bytes())?;
    let mut written: Vec<PathBuf> = ["pareto.csv", "history.csv", "summary.json"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    let first = header[problem.axes.len()].clone();
    if let Some(stem) = draw_convergence(dir, &out.history, &first)? {
        written.extend(picture_files(&stem));
    }
    let objectives = 1 + problem.extra_objectives.len();
    let names = header[problem.axes.len()..problem.axes.len() + objectives].to_vec();
    let points: Vec<Vec<f64>> = out
        .front
        .iter()
        .map(crate::explore::optimise::Evaluated::objectives)
        .collect();
    for stem in draw_front(dir, &names, &points)? {
        written.extend(picture_files(&stem));
    }
    let size = out.front.len();
    let outcome = Outcome {
        best: None,
        history: out.history,
        evaluations: out.evaluations,
        runs: 1,
        instance_steps: out.instance_steps,
    };
    Ok((outcome, written, size))
}
