//! `optimise --method nsga2`: the front of comfort against further objectives, its
//! `pareto.csv`, summary and pictures with their reference marks.

use super::optimise::{remove_stale, shard_json, OptimiseArgs};
use super::optimise_files::write_history;
use super::optimise_files::Reference;
use super::optimise_pictures::{draw_convergence, draw_front, picture_files};
use crate::error::Error;
use crate::explore::optimise::{evaluate, Outcome, Problem, Settings};
use crate::run::output::csv::format_value;
use crate::run::output::write_atomically;
use crate::run::Backend;
use crate::scenario::Scenario;
use serde_json::json;
use std::path::PathBuf;

/// The column names of the objectives: `mean_body_accel_wk_rms_over_passive`,
/// `mean_hydraulic_power_mean`.
pub(super) fn objective_names(problem: &Problem) -> Vec<String> {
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
pub(super) fn front_marks(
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

/// The multi-objective search: NSGA-II, its final front re-simulated into `pareto.csv` (the
/// design variables, each objective, each constraint's value), with `summary.json` and
/// `history.csv`.
#[allow(clippy::too_many_arguments)]
pub(super) fn front(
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
