//! The `frictionmap` command line: parse the arguments, call the library, print what it returns
//! and map errors to exit codes (2 for bad input, 1 for run-time failures). Every error is
//! printed as one line that says what is wrong.

use clap::Parser;
use frictionmap::command;
use frictionmap::command::args::{specialisation, BenchBackend, Cli, Command, MethodArg};
use frictionmap::command::launch::{
    open_backend, shard_specialisation, study, study_shard, study_with_source,
};
use frictionmap::command::terminal::{self, plan_line, print_indices, progress_bar, written};
use frictionmap::explore::sensitivity::{Method, Settings, DEFAULT_LEVELS};
use frictionmap::run::bench::{open_gpu, run_bench, BenchCase, BenchPlan, BenchRow};
use frictionmap::run::Backend;
use frictionmap::scenario::Scenario;
use frictionmap::Error;
use std::path::PathBuf;

fn main() {
    // Before anything can build rayon's pool (src/run/threads.rs says why).
    if let Err(e) = frictionmap::run::threads::check_environment() {
        frictionmap::say!("error: {}", e.message);
        std::process::exit(e.exit_code());
    }
    let code = {
        // Dropped (and removed) before the process exits.
        let _runtime_dir = runtime_dir();
        match Cli::try_parse() {
            Ok(cli) => {
                let result = run(cli);
                // The output locks go with the command (their files too).
                frictionmap::run::output::guard::release_all();
                match result {
                    Ok(()) => 0,
                    Err(e) => {
                        frictionmap::say!("error: {}", e.message);
                        e.exit_code()
                    }
                }
            }
            Err(e) if !e.use_stderr() => {
                // --help and --version: printed, or exit 1 where standard output is closed or
                // full (as for every command that prints).
                match terminal::print_stdout(e.render().to_string()) {
                    Ok(()) => 0,
                    Err(err) => {
                        frictionmap::say!("error: {}", err.message);
                        1
                    }
                }
            }
            Err(e)
                if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand =>
            {
                frictionmap::say!(
                    "error: no command given; `frictionmap --help` lists them (simulate, map, sensitivity, plot, bench, params, …)"
                );
                2
            }
            Err(e) => {
                frictionmap::say!("{}", one_line(&e.render().to_string()));
                2
            }
        }
    };
    std::process::exit(code);
}

/// A clap error in one line: its message and details, without the usage block.
fn one_line(rendered: &str) -> String {
    rendered
        .lines()
        .take_while(|l| !l.starts_with("Usage:"))
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// Mesa's Vulkan loader prints "error: XDG_RUNTIME_DIR is invalid or not set" when the variable
/// is missing or not an absolute folder; give the process a private one (mode 0700) before any
/// thread or GPU instance starts.
fn runtime_dir() -> Option<tempfile::TempDir> {
    let valid = std::env::var_os("XDG_RUNTIME_DIR")
        .map(PathBuf::from)
        .is_some_and(|d| d.is_absolute() && d.is_dir());
    if valid {
        return None;
    }
    let mut builder = tempfile::Builder::new();
    builder.prefix("frictionmap-runtime-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o700));
    }
    let dir = builder.tempdir().ok()?;
    // No other thread exists yet.
    std::env::set_var("XDG_RUNTIME_DIR", dir.path());
    // Removed at exit by the guard, or by the signal handler on SIGINT/SIGTERM/SIGHUP.
    frictionmap::run::output::file::remove_on_signal(dir.path());
    Some(dir)
}

fn run(cli: Cli) -> Result<(), Error> {
    command::launch::register_inputs(&cli.command, cli.force);
    let force = cli.force;
    match cli.command {
        Command::Params { markdown } => terminal::print_stdout(if markdown {
            frictionmap::params::table_markdown()
        } else {
            frictionmap::params::table_text()
        }),
        Command::Optimise {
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
        } => {
            use frictionmap::command::args::OptimiseMethodArg;
            let shard = shard
                .map(|s| frictionmap::run::shard::Shard::parse(&s, &|k| std::env::var(k).ok()))
                .transpose()?;
            // A shard is an independent search from its own seed.
            let base_seed = seed;
            let seed = match shard {
                Some(sh) => seed.checked_add(sh.index as u64).ok_or_else(|| {
                    Error::input(format!(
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
                frictionmap::say!(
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
                        return Err(Error::input(format!(
                            "{option} belongs to the single-objective search: a front (--method nsga2) is not validated or traced; check a design of pareto.csv with simulate --seeds N --baseline CASE"
                        )));
                    }
                }
            }
            match (method, objectives.is_empty()) {
                (OptimiseMethodArg::Nsga2, true) => {
                    return Err(Error::input(
                        "--method nsga2 makes a front: name the further objectives with --objectives M2[,M3]",
                    ))
                }
                (OptimiseMethodArg::Cmaes, false) => {
                    return Err(Error::input(
                        "--objectives asks for a front: add --method nsga2 (cmaes optimises --metric alone)",
                    ))
                }
                _ => {}
            }
            let sc = Scenario::load(&scenario)?;
            if objective.aggregate.is_some()
                && sc.sweep.is_empty()
                && objective.seeds.is_none_or(|n| n <= 1)
            {
                return Err(Error::input(format!(
                    "--aggregate combines the [sweep]'s conditions (or the roads of --seeds), and {} has neither",
                    sc.source
                )));
            }
            let aggregate_over_conditions = objective.aggregate();
            let objective = objective.resolve(&sc)?;
            let args = command::optimise::OptimiseArgs {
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
            command::optimise::constraints(&sc, &objective, &constraints)?;
            command::optimise::check_outputs(&out_dir)?;
            study(&out_dir, backend, |backend, progress| {
                let done = command::optimise::optimise(
                    &scenario,
                    &sc,
                    &objective,
                    &args,
                    backend,
                    &|done, total| frictionmap::run::Progress::advanced(progress, done, total),
                )?;
                progress.bar.finish_and_clear();
                command::optimise::say_outcome(&done, constraints.is_empty());
                frictionmap::say!("wrote {}", written(&done.written));
                Ok(())
            })
        }
        Command::Rerun { meta, out } => {
            if !command::rerun::say_verdict(command::rerun::rerun(&meta, &out)?) {
                std::process::exit(1)
            }
            Ok(())
        }
        Command::Merge { inputs, out } => {
            let merged = command::merge::merge(&inputs, &out)?;
            frictionmap::say!(
                "merged {} shards, {} rows; wrote {}",
                merged.shards,
                merged.rows,
                written(&merged.written)
            );
            Ok(())
        }
        Command::Pareto {
            csv,
            minimise,
            maximise,
            out,
        } => {
            if let Some(path) = &out {
                // Checked (and locked) before the work.
                frictionmap::run::output::guard::claim(path, "--out")?;
            } else {
                terminal::check_stdout()?;
            }
            let front = command::pareto::front(&csv, &minimise, &maximise)?;
            match out {
                Some(path) => {
                    frictionmap::run::output::write_atomically(&path, &front.csv)?;
                    frictionmap::say!("wrote {}", path.display());
                }
                None => terminal::print_stdout(String::from_utf8_lossy(&front.csv))?,
            }
            frictionmap::say!(
                "{} of {} rows are non-dominated{}",
                front.kept,
                front.rows,
                if front.skipped > 0 {
                    format!(
                        " ({} rows left out: an objective empty or not a number)",
                        front.skipped
                    )
                } else {
                    String::new()
                }
            );
            Ok(())
        }
        Command::Metrics { markdown } => terminal::print_stdout(if markdown {
            command::docs::metrics_markdown()
        } else {
            command::docs::metrics_text()
        }),
        Command::Docs { readme } => {
            let text = frictionmap::error::read_input(&readme, "--readme", 16 << 20)?;
            let new = command::docs::regenerate_readme(&text).ok_or_else(|| {
                Error::input(format!(
                    "--readme {}: lacks the <!-- params:begin … --> / <!-- metrics:begin … --> markers",
                    readme.display()
                ))
            })?;
            // Rewriting the README in place is what this command is for.
            frictionmap::run::output::guard::adopt(&readme);
            frictionmap::run::output::write_atomically(&readme, new.as_bytes())?;
            frictionmap::say!("wrote {}", readme.display());
            // The model document beside it carries the same generated tables.
            let model = readme.with_file_name("docs").join("model.md");
            if model.is_file() {
                let text = frictionmap::error::read_input(&model, "docs/model.md", 16 << 20)?;
                if let Some(new) = command::docs::regenerate_readme(&text) {
                    frictionmap::run::output::guard::adopt(&model);
                    frictionmap::run::output::write_atomically(&model, new.as_bytes())?;
                    frictionmap::say!("wrote {}", model.display());
                }
            }
            Ok(())
        }
        Command::Bench {
            cases,
            suite,
            json,
            mut sizes,
            large,
            steps,
            backends,
            workgroup_size,
            specialise,
        } => {
            let cases = if suite {
                BenchCase::ALL.to_vec()
            } else {
                cases
                    .iter()
                    .map(|c| {
                        BenchCase::from_name(c).ok_or_else(|| {
                            Error::input(format!(
                                "--cases: unknown case `{c}`; expected any of {}",
                                BenchCase::ALL.map(|c| c.name()).join(", ")
                            ))
                        })
                    })
                    .collect::<Result<_, _>>()?
            };
            if sizes.is_empty() {
                sizes = if suite {
                    vec![1_000, 10_000, 100_000, 1_000_000]
                } else {
                    vec![1024, 16384, 131072]
                };
            }
            if large {
                sizes.push(1 << 20);
            }
            let plan = BenchPlan {
                cases,
                sizes,
                steps,
                cpu: backends.contains(&BenchBackend::Cpu),
                gpu: backends.contains(&BenchBackend::Gpu),
                cpu_max_size: if suite { 100_000 } else { usize::MAX },
            };
            plan.check()?;
            let gpu = if plan.gpu {
                let mut g = open_gpu(workgroup_size)?;
                if let Backend::Gpu(ctx) = &mut g {
                    ctx.specialisation = specialisation(specialise);
                }
                frictionmap::say!("gpu adapter: {}", g.describe());
                Some(g)
            } else {
                None
            };
            let cpu_name = Backend::Cpu.describe();
            let gpu_name = gpu.as_ref().map(Backend::describe);
            let mut rows = Vec::new();
            terminal::check_stdout()?;
            if !json {
                terminal::print_stdout(format!("{}\n", terminal::BENCH_HEADER))?;
            }
            let mut printed: Result<(), Error> = Ok(());
            run_bench(&plan, gpu.as_ref(), &mut |r: BenchRow| {
                if json {
                    rows.push(terminal::bench_json(
                        &r,
                        &cpu_name,
                        gpu_name.as_deref(),
                        specialise.name(),
                    ));
                } else if printed.is_ok() {
                    printed = terminal::print_stdout(format!("{}\n", terminal::bench_row(&r)));
                }
            })?;
            printed?;
            if json {
                terminal::print_stdout(format!(
                    "{}\n",
                    serde_json::to_string_pretty(&rows).unwrap_or_default()
                ))?;
            }
            if let Some(Backend::Gpu(ctx)) = &gpu {
                let (n, secs) = ctx.compile_stats();
                frictionmap::say!(
                    "compiled {n} GPU pipelines in {secs:.2} s (not in the rates above)"
                );
            }
            Ok(())
        }
        Command::Simulate {
            scenario,
            params,
            backend,
            out,
            seeds,
            baseline,
            trace,
            trace_every,
            shard,
            batch_size,
            resume,
            format,
        } => {
            let mut backend = backend;
            shard_specialisation(&mut backend, shard.is_some())?;
            let parquet = command::simulate::wants_parquet(format.as_deref(), out.as_deref())?;
            let shard = shard
                .map(|s| frictionmap::run::shard::Shard::parse(&s, &|k| std::env::var(k).ok()))
                .transpose()?;
            let args = command::simulate::SimulateArgs {
                params: params.as_deref(),
                out: out.as_deref(),
                seeds,
                baseline: baseline.as_deref(),
                trace: &trace,
                trace_every,
                shard,
                batch_size,
                resume,
                force,
                parquet,
            };
            let plan = command::simulate::prepare(&scenario, &args, &|n| {
                frictionmap::say!("planning {n} instances…")
            })?;
            if let Some(note) = &plan.note {
                frictionmap::say!("note: {note}");
            }
            for w in &plan.job.warnings {
                frictionmap::say!("warning: {w}");
            }
            if let Some(s) = &plan.shard {
                frictionmap::say!(
                    "shard {} of {}: instances {} to {} of the run's {} (content hash {})",
                    s.shard.index,
                    s.shard.count,
                    s.range.start,
                    s.range.end,
                    s.total,
                    plan.content_hash
                );
            }
            let backend = open_backend(backend)?;
            frictionmap::say!(
                "{}",
                plan_line(&plan.cost.at_batch(plan.batch(&backend)), &backend)
            );
            let bar = progress_bar(plan.cost.instance_steps);
            if let Some(cp) = &plan.checkpoint {
                if cp.done_rows > 0 {
                    frictionmap::say!(
                        "resuming: {} rows of completed batches kept from {}; running the other {}",
                        cp.done_rows,
                        cp.table.display(),
                        plan.job.instances.len().saturating_sub(cp.done_rows)
                    );
                }
            }
            let total = plan.cost.instance_steps;
            let timed = terminal::Timed::new("instance-steps");
            let report = command::simulate::run(plan, &backend, &|done| {
                bar.set_position(done);
                timed.observe(&bar, done, total);
            })?;
            bar.finish_and_clear();
            let s = report.summary;
            // Rows kept from a checkpoint were not run by this process.
            let ran = s.instances.saturating_sub(report.resumed_rows);
            frictionmap::say!(
                "done in {:.2} s on {}{}{}{}",
                s.wall_seconds,
                backend.describe(),
                if s.instance_steps > 0 && s.wall_seconds > 0.0 {
                    format!(
                        ": {:.3e} instance-steps/s",
                        s.instance_steps as f64 / s.wall_seconds
                    )
                } else {
                    String::new()
                },
                if s.computed < ran {
                    format!(
                        "; {} distinct instances of the {ran} run computed (the others equal them in every parameter their model reads)",
                        s.computed
                    )
                } else {
                    String::new()
                },
                if s.diverged > 0 {
                    format!(", {} instances diverged", s.diverged)
                } else {
                    String::new()
                }
            );
            if !report.written.is_empty() {
                frictionmap::say!("wrote {}", written(&report.written));
            }
            Ok(())
        }
        Command::Sensitivity {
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
        } => {
            let method = match method {
                MethodArg::Sobol => Method::Sobol,
                MethodArg::Morris => Method::Morris,
            };
            // An explicit --levels would be silently ignored by Sobol'.
            if let (Method::Sobol, Some(p)) = (method, levels) {
                return Err(Error::input(format!(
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
            let studied: Vec<frictionmap::params::Param> =
                sc.space.iter().map(|r| r.param).collect();
            let objective = objective.over_sweep(&sc, resolved, &studied)?;
            settings.check()?;
            let mut backend = backend;
            let shard = study_shard(&shards, &mut backend)?;
            study_with_source(&out_dir, backend, &shards, shard, |source| {
                let (result, files) =
                    command::explore::sensitivity(&sc, &objective, &settings, source, &out_dir)?;
                if let Some(sh) = shard {
                    frictionmap::say!(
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
                frictionmap::say!("wrote {}", written(&files));
                Ok(())
            })
        }
        Command::Map {
            scenario,
            x,
            y,
            objective,
            steps,
            backend,
            out_dir,
            shards,
        } => {
            let sc = Scenario::load(&scenario)?;
            let resolved = objective.resolve(&sc)?;
            let (xr, yr) = frictionmap::explore::map::axes(&sc, &x, &y)?;
            let objective = objective.over_sweep(&sc, resolved, &[xr.param, yr.param])?;
            frictionmap::explore::map::check_steps(steps)?;
            let mut backend = backend;
            let shard = study_shard(&shards, &mut backend)?;
            study_with_source(&out_dir, backend, &shards, shard, |source| {
                let files = command::explore::map(
                    &sc,
                    &objective,
                    &command::explore::MapArgs {
                        x: &x,
                        y: &y,
                        steps,
                    },
                    source,
                    &out_dir,
                )?;
                frictionmap::say!("wrote {}", written(&files));
                Ok(())
            })
        }
        Command::Plot {
            csv,
            x,
            y,
            out,
            log_x,
            log_y,
            trace,
            psd,
        } => {
            if psd && !trace {
                return Err(frictionmap::Error::input(
                    "--psd draws the spectra of a trace: add --trace (and give the trace file written by simulate --trace)",
                ));
            }
            if trace {
                let signals: Vec<String> = y.split(',').map(|s| s.trim().to_string()).collect();
                let stems = frictionmap::plot::plot_trace(&csv, &signals, out.as_deref(), psd)?;
                for stem in stems {
                    if psd {
                        frictionmap::say!("wrote {0}.png, {0}.svg and {0}.csv", stem.display());
                    } else {
                        frictionmap::say!("wrote {0}.png and {0}.svg", stem.display());
                    }
                }
                return Ok(());
            }
            let x = x.expect("clap requires --x without --trace");
            let stem = frictionmap::plot::plot_csv(&csv, &x, &y, out.as_deref(), log_x, log_y)?;
            frictionmap::say!("wrote {0}.png and {0}.svg", stem.display());
            Ok(())
        }
    }
}
