//! `frictionmap sensitivity` and `frictionmap map`: a study over a scenario's `[space]`, its
//! tables written to the output folder and drawn. The folder is checked before anything runs.

use crate::error::Error;
use crate::explore::map::Map;
use crate::explore::sensitivity::{Method, Sensitivity, Settings};
use crate::explore::study::Objective;
use crate::plot::{Axis, IndexGroup};
use crate::run::output::{prepare_dir, write_atomically};
use crate::run::Backend;
use crate::scenario::{Range, Scenario};
use std::path::{Path, PathBuf};

/// The metadata sidecar of a study, with the same fields as `simulate`'s (version, scenario,
/// model, backend and adapter, steps, window, counts, wall time) and the study's own.
fn study_metadata(
    sc: &Scenario,
    objective: &Objective,
    backend: &Backend,
    stats: &crate::explore::study::RunStats,
    study: Vec<(&str, serde_json::Value)>,
    warnings: &[String],
) -> String {
    use serde_json::json;
    let mut m = crate::run::output::meta::header_fields(&sc.source, sc.modes, backend);
    m.insert("metric".into(), json!(objective.metric.name()));
    m.insert("case".into(), json!(objective.case));
    m.insert("baseline".into(), json!(objective.baseline));
    if objective.seeds > 1 {
        m.insert("seeds".into(), json!(objective.seeds));
    }
    if let Some(a) = objective.over_sweep {
        // Each point's output is this aggregate over the [sweep]'s conditions.
        m.insert("aggregate".into(), json!(a.name()));
        m.insert(
            "conditions".into(),
            json!(sc.sweep_points().map(|c| c.len()).unwrap_or(0)),
        );
    }
    for (k, v) in study {
        m.insert(k.into(), v);
    }
    crate::run::output::meta::insert_fallback(&mut m);
    if !warnings.is_empty() {
        m.insert("warnings".into(), json!(warnings));
    }
    crate::run::output::meta::insert_run_fields(
        &mut m,
        &crate::run::output::meta::RunFields {
            dt: stats.dt,
            timing: sc.timing,
            instances: stats.instances,
            computed: stats.computed,
            instance_steps: stats.instance_steps,
            wall_seconds: stats.wall_seconds,
        },
    );
    crate::run::output::meta::to_json(&m)
}

/// The [sweep]'s parameters where the study aggregates over it: a case that sets one sees the
/// same value at every condition, which the user is warned of.
pub fn sweep_varied(
    sc: &Scenario,
    objective: &Objective,
) -> Vec<(crate::params::Param, &'static str)> {
    if objective.over_sweep.is_none() {
        return Vec::new();
    }
    sc.sweep
        .iter()
        .map(|a| (a.param, "the [sweep] condition"))
        .collect()
}

/// Runs a sensitivity study and writes `indices.csv`, `samples.csv`, `indices.png`/`.svg` and
/// `sensitivity.meta.json` to `out_dir`; returns the study and the files written.
pub fn sensitivity(
    sc: &Scenario,
    objective: &Objective,
    settings: &Settings,
    backend: &Backend,
    out_dir: &Path,
    progress: &dyn crate::run::Progress,
) -> Result<(Sensitivity, Vec<PathBuf>), Error> {
    settings.check()?;
    prepare_dir(out_dir, "--out-dir")?;
    let mut varied: Vec<_> = sc
        .space
        .iter()
        .map(|r| (r.param, "the [space] axis"))
        .collect();
    varied.extend(sweep_varied(sc, objective));
    let warnings = sc.overridden(&varied);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let result = crate::explore::sensitivity::run(sc, objective, settings, backend, progress)?;
    // Nothing is written unless some index is defined.
    if !result.indices.iter().any(|r| r.value.is_finite()) {
        let values: Vec<f64> = result
            .samples
            .iter()
            .map(|s| s.2)
            .filter(|v| v.is_finite())
            .collect();
        let constant = values.windows(2).all(|w| w[0] == w[1]);
        return Err(Error::input(if !values.is_empty() && constant {
            format!(
                "{} is {} at every sample: it does not depend on the [space] parameters, so their indices are undefined",
                result.objective, values[0]
            )
        } else {
            format!(
                "every index of {} is undefined: {} of {} samples gave no finite value",
                result.objective,
                result.samples.len() - values.len(),
                result.samples.len()
            )
        }));
    }
    write_atomically(&out_dir.join("samples.csv"), &result.samples_csv()?)?;
    write_atomically(&out_dir.join("indices.csv"), &result.indices_csv()?)?;
    write_atomically(
        &out_dir.join("sensitivity.meta.json"),
        study_metadata(
            sc,
            objective,
            backend,
            &result.stats,
            vec![
                (
                    "method",
                    serde_json::json!(match settings.method {
                        Method::Sobol => "sobol",
                        Method::Morris => "morris",
                    }),
                ),
                ("samples", serde_json::json!(settings.samples)),
                ("seed", serde_json::json!(settings.seed)),
            ],
            &warnings,
        )
        .as_bytes(),
    )?;
    let names: Vec<String> = result
        .axes
        .iter()
        .map(|a| a.param.name().to_string())
        .collect();
    let kinds: &[&str] = match settings.method {
        Method::Sobol => &["S1", "ST"],
        Method::Morris => &["mu_star"],
    };
    let groups: Vec<IndexGroup> = kinds
        .iter()
        .map(|k| {
            let rows: Vec<_> = result.indices.iter().filter(|r| r.index == *k).collect();
            let ci = rows
                .iter()
                .map(|r| r.ci.unwrap_or((f64::NAN, f64::NAN)))
                .collect();
            (k.to_string(), rows.iter().map(|r| r.value).collect(), ci)
        })
        .collect();
    crate::plot::index_bars(
        &out_dir.join("indices"),
        &names,
        &groups,
        match settings.method {
            Method::Sobol => "Sobol' index",
            Method::Morris => "Morris μ*",
        },
        &format!(
            "Sensitivity of {} ({} runs, dt = {} s)",
            result.objective,
            result.samples.len(),
            super::terminal::step_range(result.stats.dt.0, result.stats.dt.1)
        ),
    )?;
    let written = [
        "indices.csv",
        "samples.csv",
        "indices.png",
        "indices.svg",
        "sensitivity.meta.json",
    ]
    .iter()
    .map(|f| out_dir.join(f))
    .collect();
    Ok((result, written))
}

/// The arguments of a map.
pub struct MapArgs<'a> {
    pub x: &'a str,
    pub y: &'a str,
    /// Grid points per axis.
    pub steps: usize,
}

/// Computes a map and writes `map.csv`, `map.png`/`.svg` and `map.meta.json` to `out_dir`;
/// returns the files written.
pub fn map(
    sc: &Scenario,
    objective: &Objective,
    args: &MapArgs,
    backend: &Backend,
    out_dir: &Path,
    progress: &dyn crate::run::Progress,
) -> Result<Vec<PathBuf>, Error> {
    crate::explore::map::check_steps(args.steps)?;
    prepare_dir(out_dir, "--out-dir")?;
    let mut varied: Vec<_> = sc
        .space
        .iter()
        .filter(|r| r.param.name() == args.x || r.param.name() == args.y)
        .map(|r| (r.param, "the map axis"))
        .collect();
    varied.extend(sweep_varied(sc, objective));
    let warnings = sc.overridden(&varied);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let map: Map =
        crate::explore::map::run(sc, objective, args.x, args.y, args.steps, backend, progress)?;
    write_atomically(&out_dir.join("map.csv"), &map.csv()?)?;
    write_atomically(
        &out_dir.join("map.meta.json"),
        study_metadata(
            sc,
            objective,
            backend,
            &map.stats,
            vec![
                ("x", serde_json::json!(map.x.param.name())),
                ("y", serde_json::json!(map.y.param.name())),
                ("steps", serde_json::json!(args.steps)),
            ],
            &warnings,
        )
        .as_bytes(),
    )?;
    let axis = |r: &Range| Axis {
        label: format!("{} [{}]", r.param.name(), r.param.spec().unit),
        log: r.log,
    };
    let plain = match &objective.baseline {
        Some(b) => format!("{} / {b}", objective.metric.name()),
        None => format!("{} [{}]", objective.metric.name(), objective.metric.unit()),
    };
    let z_label = match objective.over_sweep {
        Some(a) => format!("{}({plain}) over the [sweep]", a.name()),
        None => plain,
    };
    if !map.values().iter().flatten().any(|v| v.is_finite()) {
        return Err(Error::input(format!(
            "no cell of the map has a value of `{}`: every instance diverged, or the metric is undefined there{}; {} holds the raw metrics",
            objective.label(),
            if objective.baseline.is_some() {
                " or the baseline's is 0 (a still road gives 0/0)"
            } else {
                ""
            },
            out_dir.join("map.csv").display()
        )));
    }
    let level = objective.baseline.as_ref().map(|_| 1.0);
    let hatch = level.map(|l| map.straddles(l)).unwrap_or_default();
    let seeds = if objective.seeds > 1 {
        format!(", mean of {} seeds", objective.seeds)
    } else {
        String::new()
    };
    crate::plot::heatmap_hatched(
        &out_dir.join("map"),
        &map.xs,
        &map.ys,
        &map.values(),
        &hatch,
        &axis(&map.x),
        &axis(&map.y),
        &z_label,
        level,
        &format!("{} of {}{seeds}", objective.label(), sc.source),
    )?;
    Ok(["map.csv", "map.png", "map.svg", "map.meta.json"]
        .iter()
        .map(|f| out_dir.join(f))
        .collect())
}
