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

/// Where a study's outputs come from.
pub enum Source<'a> {
    /// Simulated here: every point, or with a shard only that shard's points (whose rows are
    /// written for `frictionmap merge`, and nothing else).
    Run {
        backend: &'a Backend,
        progress: &'a dyn crate::run::Progress,
        shard: Option<crate::run::shard::Shard>,
    },
    /// Read from a table written before (`--from-samples`): the merged shards, or an earlier
    /// run's table, checked to be this study's.
    Samples(&'a Path),
}

/// Where a study's outputs came from, for its metadata.
enum Origin<'a> {
    Ran(&'a Backend),
    /// Read from this table (with its metadata).
    Read(PathBuf, super::study_files::SampleTable),
}

impl Origin<'_> {
    /// The study's metadata: run here, its own (`ran`); read back, the table's (what ran,
    /// where, on which backend, the content hash it was checked by) with this study's fields
    /// and where it was read from.
    fn metadata(
        &self,
        ran: impl FnOnce(&Backend) -> String,
        study: &[(&str, serde_json::Value)],
    ) -> String {
        match self {
            Origin::Ran(backend) => ran(backend),
            Origin::Read(file, table) => {
                // This run's provenance first, then what the table records of its own run.
                let mut m = crate::run::output::meta::provenance_fields();
                for (k, v) in &table.meta {
                    if !m.contains_key(k) && k != "merged_from" {
                        m.insert(k.clone(), v.clone());
                    }
                }
                for (k, v) in study {
                    m.insert(k.to_string(), v.clone());
                }
                m.insert(
                    "from_samples".into(),
                    serde_json::json!(file.display().to_string()),
                );
                m.insert(
                    "samples_metadata".into(),
                    serde_json::json!(table.meta_path.display().to_string()),
                );
                if let Some(from) = table.meta.get("merged_from") {
                    m.insert("samples_merged_from".into(), from.clone());
                }
                crate::run::output::meta::to_json(&m)
            }
        }
    }
}

/// Runs a sensitivity study and writes `indices.csv`, `samples.csv`, `indices.png`/`.svg` and
/// `sensitivity.meta.json` to `out_dir`; returns the study and the files written. A shard
/// writes only its rows, as `samples.csv` with `samples.meta.json`.
pub fn sensitivity(
    sc: &Scenario,
    objective: &Objective,
    settings: &Settings,
    source: Source,
    out_dir: &Path,
) -> Result<(Sensitivity, Vec<PathBuf>), Error> {
    settings.check()?;
    prepare_dir(out_dir, "--out-dir")?;
    crate::run::output::claim_in_dir(
        out_dir,
        &study_outputs(
            &source,
            out_dir,
            "samples",
            "sensitivity",
            &["indices.csv", "indices.png", "indices.svg"],
        ),
    )?;
    let mut varied: Vec<_> = sc
        .space
        .iter()
        .map(|r| (r.param, "the [space] axis"))
        .collect();
    varied.extend(sweep_varied(sc, objective));
    let warnings = sc.overridden(&varied);
    for w in &warnings {
        crate::say!("warning: {w}");
    }
    let design = crate::explore::sensitivity::design(sc, settings)?;
    let mut study_fields = vec![
        (
            "method",
            serde_json::json!(match settings.method {
                Method::Sobol => "sobol",
                Method::Morris => "morris",
            }),
        ),
        ("samples", serde_json::json!(settings.samples)),
        ("seed", serde_json::json!(settings.seed)),
    ];
    // What the design depends on (not the bootstrap, which only the analysis uses).
    let key = format!(
        "sensitivity {:?} samples {} levels {} seed {}",
        settings.method,
        settings.samples,
        if settings.method == Method::Morris {
            settings.levels
        } else {
            0
        },
        settings.seed
    );
    planning_line(design.len());
    let (work, hash) = crate::explore::shard::work_and_hash(sc, objective, &design, &key)?;
    // The same for every shard of the study and for the study unsharded: what `merge` and
    // `--from-samples` check.
    study_fields.push(("content_hash", serde_json::json!(hash)));
    let (result, origin) = match source {
        Source::Run {
            backend,
            progress,
            shard: Some(shard),
        } => {
            let range = shard.range(&work);
            let part = crate::explore::sensitivity::evaluate_part(
                sc,
                objective,
                &design,
                range.clone(),
                backend,
                progress,
            )?;
            let samples = out_dir.join("samples.csv");
            let meta = out_dir.join("samples.meta.json");
            let record = super::study_files::shard_record(shard, &range, design.len());
            let fields = study_metadata(
                sc,
                objective,
                backend,
                &part.stats,
                study_fields
                    .into_iter()
                    .chain([("shard", record)])
                    .collect(),
                &warnings,
            );
            crate::run::output::write_pair(
                &samples,
                &part.samples_csv()?,
                &meta,
                fields.as_bytes(),
            )?;
            return Ok((part, vec![samples, meta]));
        }
        Source::Run {
            backend,
            progress,
            shard: None,
        } => {
            let all = 0..design.len();
            let part = crate::explore::sensitivity::evaluate_part(
                sc, objective, &design, all, backend, progress,
            )?;
            (part.analysed(&design, settings)?, Origin::Ran(backend))
        }
        Source::Samples(file) => {
            let table =
                super::study_files::read_sample_table(file, "sensitivity.meta.json", &hash)?;
            let mut part = Sensitivity::from_samples_csv(&table.text, file, &design, objective)?;
            part.stats = super::study_files::recorded_stats(&table.meta);
            (
                part.analysed(&design, settings)?,
                Origin::Read(file.to_path_buf(), table),
            )
        }
    };
    // Nothing is written unless some index is defined.
    if !result.indices.iter().any(|r| r.value.is_finite()) {
        let values: Vec<f64> = result
            .samples
            .iter()
            .map(|s| s.2)
            .filter(|v| v.is_finite())
            .collect();
        let constant = values.windows(2).all(|w| w[0] == w[1]);
        let largest = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        return Err(Error::input(if !values.is_empty() && constant {
            format!(
                "{} is {} at every sample: it does not depend on the [space] parameters, so their indices are undefined",
                result.objective, values[0]
            )
        } else if values.len() == result.samples.len() {
            format!(
                "every index of {} is undefined: the samples' spread overflows (the largest |value| is {largest:e})",
                result.objective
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
    let samples_path = out_dir.join("samples.csv");
    // The table read back is written again only where it is not that table itself (it then
    // holds the same bytes: every value is written in shortest round-trip digits).
    let samples_table = result.samples_csv()?;
    let samples_is_input =
        matches!(&origin, Origin::Read(f, _) if crate::run::output::same_file(f, &samples_path));
    write_atomically(&out_dir.join("indices.csv"), &result.indices_csv()?)?;
    study_fields.push(("bootstrap", serde_json::json!(settings.bootstrap)));
    let meta = origin.metadata(
        |backend| {
            study_metadata(
                sc,
                objective,
                backend,
                &result.stats,
                study_fields.clone(),
                &warnings,
            )
        },
        &study_fields,
    );
    // The metadata carries samples.csv's checksum, so that --from-samples can check it.
    write_table_and_meta(
        &samples_path,
        &samples_table,
        !samples_is_input,
        &out_dir.join("sensitivity.meta.json"),
        meta.as_bytes(),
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
    // The --from-samples table itself is read, not written.
    .filter(|f| !(samples_is_input && **f == "samples.csv"))
    .map(|f| out_dir.join(f))
    .collect();
    Ok((result, written))
}

/// Says that a large study is being planned (its points hashed, then this task's points'
/// instances checked and costed before the plan line), so that a second or more before the
/// plan line is not silent.
fn planning_line(points: usize) {
    if points >= 10_000 {
        crate::say!("planning {points} points…");
    }
}

/// The files a study writes into `out_dir`, checked before it runs: a shard's table
/// (`TABLE.csv`) and its metadata, or the whole study's table (unless it is the
/// `--from-samples` input itself, which is not written again), `STUDY.meta.json` and
/// `others`.
fn study_outputs(
    source: &Source,
    out_dir: &Path,
    table: &str,
    study: &str,
    others: &[&'static str],
) -> Vec<String> {
    let csv = format!("{table}.csv");
    match source {
        Source::Run { shard: Some(_), .. } => vec![csv, format!("{table}.meta.json")],
        _ => {
            let mut v = Vec::new();
            let is_input = matches!(source, Source::Samples(f) if crate::run::output::same_file(f, &out_dir.join(&csv)));
            if !is_input {
                v.push(csv);
            }
            v.push(format!("{study}.meta.json"));
            v.extend(others.iter().map(|s| s.to_string()));
            v
        }
    }
}

/// A study's table and its metadata (which records the table's checksum): as one pair, or
/// only the metadata where the table is the `--from-samples` input itself (the same bytes).
fn write_table_and_meta(
    table: &Path,
    bytes: &[u8],
    write_table: bool,
    meta: &Path,
    meta_bytes: &[u8],
) -> Result<(), Error> {
    if write_table {
        crate::run::output::write_pair(table, bytes, meta, meta_bytes)
    } else {
        let digest = crate::run::output::digest::sha256_hex(bytes);
        write_atomically(
            meta,
            &crate::run::output::digest::with_table_digest(meta_bytes, &digest, bytes.len() as u64),
        )
    }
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
    source: Source,
    out_dir: &Path,
) -> Result<Vec<PathBuf>, Error> {
    crate::explore::map::check_steps(args.steps)?;
    prepare_dir(out_dir, "--out-dir")?;
    crate::run::output::claim_in_dir(
        out_dir,
        &study_outputs(&source, out_dir, "map", "map", &["map.png", "map.svg"]),
    )?;
    let mut varied: Vec<_> = sc
        .space
        .iter()
        .filter(|r| r.param.name() == args.x || r.param.name() == args.y)
        .map(|r| (r.param, "the map axis"))
        .collect();
    varied.extend(sweep_varied(sc, objective));
    let warnings = sc.overridden(&varied);
    for w in &warnings {
        crate::say!("warning: {w}");
    }
    let grid = crate::explore::map::grid(sc, args.x, args.y, args.steps)?;
    let mut study_fields = vec![
        ("x", serde_json::json!(grid.x.param.name())),
        ("y", serde_json::json!(grid.y.param.name())),
        ("steps", serde_json::json!(args.steps)),
    ];
    let key = format!("map x {} y {} steps {}", args.x, args.y, args.steps);
    planning_line(grid.len());
    let (work, hash) = crate::explore::shard::work_and_hash(sc, objective, &grid, &key)?;
    study_fields.push(("content_hash", serde_json::json!(hash)));
    let map_csv = out_dir.join("map.csv");
    let (map, origin) = match source {
        Source::Run {
            backend,
            progress,
            shard: Some(shard),
        } => {
            let range = shard.range(&work);
            let (cells, stats) = if range.is_empty() {
                (Vec::new(), crate::explore::study::RunStats::none())
            } else {
                crate::explore::study::evaluate_source(
                    sc,
                    objective,
                    &crate::explore::study::PartOf {
                        inner: &grid,
                        range: range.clone(),
                    },
                    backend,
                    progress,
                )?
            };
            let table = crate::explore::map::table(
                objective,
                &grid.x,
                &grid.y,
                &grid.xs,
                &grid.ys,
                range.start,
                &cells,
            )?;
            let meta = out_dir.join("map.meta.json");
            let record = super::study_files::shard_record(shard, &range, grid.len());
            let fields = study_metadata(
                sc,
                objective,
                backend,
                &stats,
                study_fields
                    .into_iter()
                    .chain([("shard", record)])
                    .collect(),
                &warnings,
            );
            crate::run::output::write_pair(&map_csv, &table, &meta, fields.as_bytes())?;
            crate::say!(
                "shard {}/{}: {} of the {} cells",
                shard.index,
                shard.count,
                cells.len(),
                grid.len()
            );
            return Ok(vec![map_csv, meta]);
        }
        Source::Run {
            backend,
            progress,
            shard: None,
        } => {
            let (cells, stats) =
                crate::explore::study::evaluate_source(sc, objective, &grid, backend, progress)?;
            (
                Map::from_cells(objective, grid, cells, stats),
                Origin::Ran(backend),
            )
        }
        Source::Samples(file) => {
            let table = super::study_files::read_sample_table(file, "map.meta.json", &hash)?;
            let cells = Map::cells_from_csv(&table.text, file, &grid, objective)?;
            let stats = super::study_files::recorded_stats(&table.meta);
            (
                Map::from_cells(objective, grid, cells, stats),
                Origin::Read(file.to_path_buf(), table),
            )
        }
    };
    let map_table = map.csv()?;
    let map_is_input =
        matches!(&origin, Origin::Read(f, _) if crate::run::output::same_file(f, &map_csv));
    let meta = origin.metadata(
        |backend| {
            study_metadata(
                sc,
                objective,
                backend,
                &map.stats,
                study_fields.clone(),
                &warnings,
            )
        },
        &study_fields,
    );
    // Refused before anything is written (exit 2 writes nothing).
    if !map.values().iter().flatten().any(|v| v.is_finite()) {
        return Err(Error::input(format!(
            "no cell of the map has a value of `{}`: every instance diverged, or the metric is undefined there{}; nothing was written",
            objective.label(),
            if objective.baseline.is_some() {
                " or the baseline's is 0 (a still road gives 0/0)"
            } else {
                ""
            }
        )));
    }
    write_table_and_meta(
        &map_csv,
        &map_table,
        !map_is_input,
        &out_dir.join("map.meta.json"),
        meta.as_bytes(),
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

/// `frictionmap sensitivity`: the command line's options to the work and its report.
pub fn sensitivity_command(args: super::args::SensitivityArgs) -> Result<(), crate::Error> {
    use crate::command::args::MethodArg;
    use crate::command::launch::{study_shard, study_with_source};
    use crate::command::terminal::{print_indices, written};
    use crate::explore::sensitivity::{Method, Settings, DEFAULT_LEVELS};

    use crate::scenario::Scenario;

    let super::args::SensitivityArgs {
        scenario,
        method,
        objective,
        samples,
        levels,
        seed,
        bootstrap,
        backend,
        out_dir,
        shards,
    } = args;
    let method = match method {
        MethodArg::Sobol => Method::Sobol,
        MethodArg::Morris => Method::Morris,
    };
    // An explicit --levels would be silently ignored by Sobol'.
    if let (Method::Sobol, Some(p)) = (method, levels) {
        return Err(crate::Error::input(format!(
            "--levels {p} is the grid of --method morris; --method sobol has no levels: leave --levels out (or use --method morris)"
        )));
    }
    let settings = Settings {
        method,
        samples: samples.unwrap_or(match method {
            Method::Sobol => 256,
            Method::Morris => 20,
        }),
        // Sobol' keeps Morris's default in the settings (and so in the content hash).
        levels: levels.unwrap_or(DEFAULT_LEVELS),
        seed,
        bootstrap,
    };
    let sc = Scenario::load(&scenario)?;
    let resolved = objective.resolve(&sc)?;
    let studied: Vec<crate::params::Param> = sc.space.iter().map(|r| r.param).collect();
    let objective = objective.over_sweep(&sc, resolved, &studied)?;
    settings.check()?;
    let mut backend = backend;
    let shard = study_shard(&shards, &mut backend)?;
    study_with_source(&out_dir, backend, &shards, shard, |source| {
        let (result, files) =
            crate::command::explore::sensitivity(&sc, &objective, &settings, source, &out_dir)?;
        if let Some(sh) = shard {
            crate::say!(
                "shard {}/{}: {} of the {} samples, from sample {}",
                sh.index,
                sh.count,
                result.samples.len(),
                settings.design_size(sc.space.len()),
                result.first_sample
            );
        } else {
            print_indices(&result.indices);
        }
        crate::say!("wrote {}", written(&files));
        Ok(())
    })
}

/// `frictionmap map`: the command line's options to the work and its report.
pub fn map_command(args: super::args::MapArgs) -> Result<(), crate::Error> {
    use crate::command::launch::{study_shard, study_with_source};
    use crate::command::terminal::written;

    use crate::scenario::Scenario;

    let super::args::MapArgs {
        scenario,
        x,
        y,
        objective,
        steps,
        backend,
        out_dir,
        shards,
    } = args;
    let sc = Scenario::load(&scenario)?;
    let resolved = objective.resolve(&sc)?;
    let (xr, yr) = crate::explore::map::axes(&sc, &x, &y)?;
    let objective = objective.over_sweep(&sc, resolved, &[xr.param, yr.param])?;
    crate::explore::map::check_steps(steps)?;
    let mut backend = backend;
    let shard = study_shard(&shards, &mut backend)?;
    study_with_source(&out_dir, backend, &shards, shard, |source| {
        let files = crate::command::explore::map(
            &sc,
            &objective,
            &crate::command::explore::MapArgs {
                x: &x,
                y: &y,
                steps,
            },
            source,
            &out_dir,
        )?;
        crate::say!("wrote {}", written(&files));
        Ok(())
    })
}
