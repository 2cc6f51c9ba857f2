//! The `frictionmap` command line: parse the arguments, call the library, print what it returns
//! and map errors to exit codes (2 for bad input, 1 for run-time failures). Every error is
//! printed as one line that says what is wrong.

use clap::{Parser, Subcommand};
use frictionmap::command;
use frictionmap::command::terminal::{
    self, plan_line, print_indices, progress_bar, written, StudyProgress,
};
use frictionmap::engine::gpu::layout::Specialisation;
use frictionmap::explore::sensitivity::{Method, Settings};
use frictionmap::explore::study::Objective;
use frictionmap::model::{Control, Demand, ModelKind, Road, Supply};
use frictionmap::run::bench::{open_gpu, run_bench, BenchCase, BenchPlan, BenchRow};
use frictionmap::run::output::file::remove_if_new_and_empty;
use frictionmap::run::output::prepare_dir;
use frictionmap::run::{Backend, BackendChoice};
use frictionmap::scenario::Scenario;
use frictionmap::Error;
use std::path::PathBuf;

/// Explore the design space of a hydraulically servo-controlled friction damper in a
/// semi-active car suspension (Edge & Guglielmino 2004).
#[derive(Parser)]
#[command(name = "frictionmap", version, about, long_about = long_about())]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The top-level help, with the names the scenario keys take, from the model's own tables.
fn long_about() -> String {
    format!(
        "Explore the design space of a hydraulically servo-controlled friction damper in a \
         semi-active car suspension (Edge & Guglielmino 2004).\n\n\
         A scenario file (TOML, see scenarios/) says what to simulate: the model, the control, \
         the road, the supply, fixed parameters, a sweep and named cases. Each instance is \
         integrated with RK4 and reduced to one CSV row of metrics.\n\n\
         models:   {}\n\
         controls: {} (quarter_car)\n\
         roads:    {}\n\
         supplies: {}\n\
         demands:  {} (hydraulic_drive)\n\n\
         `frictionmap params` lists the parameters.",
        ModelKind::names(),
        Control::names(),
        Road::names(),
        Supply::names(),
        Demand::names()
    )
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BackendArg {
    /// A hardware GPU, else a software Vulkan adapter (lavapipe), else the CPU reference.
    Auto,
    /// Any Vulkan adapter (WGPU_ADAPTER_NAME picks one by name); fails if there is none.
    Gpu,
    /// The f64 CPU reference integrator (all cores).
    Cpu,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum SpecialiseArg {
    /// Full where the batch has enough work to repay the longer compile, else modes.
    Auto,
    /// Fold the modes and every coefficient a batch's instances share into its GPU pipeline
    /// (fastest to run; a result then moves with what its batch shares by f32 rounding,
    /// ≤ 1e-5).
    Full,
    /// Fold only the modes (control, road, supply, demand): a result depends on its instance
    /// alone, bit for bit, whatever batch it runs in.
    Modes,
    /// One pipeline per model, every coefficient loaded per instance.
    Generic,
}

/// The integrator and, on a GPU, how its pipelines are specialised.
#[derive(clap::Args, Clone, Copy)]
struct BackendOpts {
    /// Integrator.
    #[arg(long, value_enum, default_value = "auto")]
    backend: BackendArg,
    /// GPU only: what each batch's pipeline is specialised to.
    #[arg(long, value_enum, default_value = "auto")]
    specialise: SpecialiseArg,
}

impl BackendArg {
    fn choice(self) -> BackendChoice {
        match self {
            BackendArg::Auto => BackendChoice::Auto,
            BackendArg::Gpu => BackendChoice::Gpu,
            BackendArg::Cpu => BackendChoice::Cpu,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Simulate every instance of a scenario and write one CSV row per instance.
    ///
    /// Columns: instance, case, control, every parameter that varies (or came from --params),
    /// every metric that applies, status (ok | diverged). Metrics that do not apply to an
    /// instance are empty cells. Example:
    ///
    ///   frictionmap simulate scenarios/transmissibility.toml --out transmissibility.csv
    Simulate {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// CSV of instances: a header of canonical parameter names, one row per instance.
        /// Replaces the scenario's [sweep]; missing values come from the scenario, then the
        /// defaults.
        #[arg(long, value_name = "FILE.csv")]
        params: Option<PathBuf>,
        #[command(flatten)]
        backend: BackendOpts,
        /// Output CSV (default: standard output). A metadata file FILE.meta.json is written
        /// beside it.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
    },
    /// Sobol' or Morris sensitivity of a metric (or its ratio to a baseline case) over the
    /// scenario's [space]; writes indices.csv, samples.csv and a bar chart.
    ///
    ///   frictionmap sensitivity scenarios/sensitivity_hydraulics.toml --method sobol \
    ///       --metric body_accel_rms --baseline passive --samples 256 --out-dir sens
    Sensitivity {
        /// Scenario file (TOML) with a [space] table.
        scenario: PathBuf,
        /// Sobol' indices (Saltelli design) or Morris elementary effects.
        #[arg(long, value_enum)]
        method: MethodArg,
        /// Metric of interest (see MODEL.md §5 or the simulate CSV header).
        #[arg(long)]
        metric: String,
        /// Divide by the same metric of this [[case]] at the same point.
        #[arg(long)]
        baseline: Option<String>,
        /// The [[case]] whose metric is studied (needed when there are several).
        #[arg(long)]
        case: Option<String>,
        /// Sobol': base sample N, a power of two from 2 to 65536 (N·(d + 2) runs; default
        /// 256). Morris: trajectories r, 2 to 100000 (r·(d + 1) runs; default 20).
        #[arg(long, allow_negative_numbers = true)]
        samples: Option<usize>,
        /// Morris grid levels p (even, 2 to 1000).
        #[arg(long, default_value_t = 4, allow_negative_numbers = true)]
        levels: usize,
        /// Seed of the design and of the bootstrap.
        #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
        seed: u64,
        /// Bootstrap resamples for the confidence intervals (1 to 100000).
        #[arg(long, default_value_t = 1000, allow_negative_numbers = true)]
        bootstrap: usize,
        #[command(flatten)]
        backend: BackendOpts,
        /// Folder for indices.csv, samples.csv and the chart (created if missing).
        #[arg(long, default_value = "sensitivity")]
        out_dir: PathBuf,
    },
    /// A 2-D robustness map of a metric (or its ratio to a baseline case) over two [space]
    /// ranges; writes map.csv and map.png / map.svg (with the break-even contour when a baseline
    /// is given).
    ///
    /// Example: frictionmap map scenarios/map_mu_b.toml --x mu --y b --metric body_accel_rms
    /// --baseline passive --steps 24 --out-dir map_mu_b
    Map {
        /// Scenario file (TOML) with a [space] table.
        scenario: PathBuf,
        /// Parameter on the horizontal axis (a range of the [space]).
        #[arg(long)]
        x: String,
        /// Parameter on the vertical axis (a range of the [space]).
        #[arg(long)]
        y: String,
        /// Metric of interest (see MODEL.md §5 or the simulate CSV header).
        #[arg(long)]
        metric: String,
        /// Divide by the same metric of this [[case]] at the same point (the map then shows the
        /// break-even contour, ratio = 1).
        #[arg(long)]
        baseline: Option<String>,
        /// The [[case]] whose metric is mapped (needed when there are several).
        #[arg(long)]
        case: Option<String>,
        /// Grid points per axis (2 to 1000).
        #[arg(long, default_value_t = 20, allow_negative_numbers = true)]
        steps: usize,
        #[command(flatten)]
        backend: BackendOpts,
        /// Folder for map.csv and the pictures (created if missing).
        #[arg(long, default_value = "map")]
        out_dir: PathBuf,
    },
    /// Plot a metric of a simulate CSV against a swept parameter, one line per case
    /// (PNG and SVG).
    ///
    ///   frictionmap plot transmissibility.csv --x road_frequency --y transmissibility
    Plot {
        /// A CSV written by `frictionmap simulate`.
        csv: PathBuf,
        /// Column on the horizontal axis (a parameter).
        #[arg(long)]
        x: String,
        /// Column on the vertical axis (a metric).
        #[arg(long)]
        y: String,
        /// Output file stem: STEM.png and STEM.svg (default: the CSV's name with the y column).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Logarithmic horizontal axis.
        #[arg(long)]
        log_x: bool,
        /// Logarithmic vertical axis.
        #[arg(long)]
        log_y: bool,
    },
    /// Measure throughput (instance-steps per second) of the same semi-active batch on each
    /// backend, for several batch sizes, and print the GPU/CPU ratio.
    Bench {
        /// Workloads: quarter_car_sine, quarter_car_random, hydraulic_drive, full_car.
        #[arg(long, value_delimiter = ',', default_value = "quarter_car_sine")]
        cases: Vec<String>,
        /// Every workload at N = 10³, 10⁴, 10⁵ and 10⁶ (unless --sizes is given; the CPU
        /// reference up to 10⁵).
        #[arg(long)]
        suite: bool,
        /// Print the rows as JSON (one array) on standard output instead of a table.
        #[arg(long)]
        json: bool,
        /// Batch sizes (1 to 2^24 instances each; default 1024,16384,131072).
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        sizes: Vec<usize>,
        /// Also run N = 1 048 576 (needs ≈ 2 GiB of memory).
        #[arg(long)]
        large: bool,
        /// RK4 steps per instance, 200 to 10^7 (default: about 3·10⁷ instance-steps per size,
        /// 200 to 20 000).
        #[arg(long, allow_negative_numbers = true)]
        steps: Option<u64>,
        /// Backends to measure.
        #[arg(long, value_delimiter = ',', default_value = "cpu,gpu")]
        backends: Vec<BenchBackend>,
        /// GPU workgroup size.
        #[arg(long, default_value_t = frictionmap::engine::gpu::context::DEFAULT_WORKGROUP_SIZE, allow_negative_numbers = true)]
        workgroup_size: u32,
        /// GPU only: what each batch's pipeline is specialised to.
        #[arg(long, value_enum, default_value = "full")]
        specialise: SpecialiseArg,
    },
    /// Print the metric table: name, unit, meaning.
    Metrics {
        /// Print as a Markdown table.
        #[arg(long)]
        markdown: bool,
    },
    /// Rewrite the README's generated sections (parameter and metric tables) from the tables
    /// in the code.
    Docs {
        /// The README to update.
        #[arg(long, default_value = "README.md")]
        readme: PathBuf,
    },
    /// Print the parameter table: canonical name, default, unit, physical bounds, meaning.
    Params {
        /// Print as a Markdown table.
        #[arg(long)]
        markdown: bool,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    /// First-order and total Sobol' indices.
    Sobol,
    /// Morris elementary-effects screening (μ, μ*, σ).
    Morris,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BenchBackend {
    /// The f64 CPU reference.
    Cpu,
    /// Any Vulkan adapter.
    Gpu,
}

fn main() {
    let code = {
        // Dropped (and removed) before the process exits.
        let _runtime_dir = runtime_dir();
        match Cli::try_parse() {
            Ok(cli) => match run(cli) {
                Ok(()) => 0,
                Err(e) => {
                    eprintln!("error: {}", e.message);
                    e.exit_code()
                }
            },
            Err(e) if !e.use_stderr() => {
                // --help and --version.
                let _ = e.print();
                0
            }
            Err(e) => {
                eprintln!("{}", one_line(&e.render().to_string()));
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

impl SpecialiseArg {
    fn name(self) -> &'static str {
        match self {
            SpecialiseArg::Auto => "auto",
            SpecialiseArg::Full => "full",
            SpecialiseArg::Modes => "modes",
            SpecialiseArg::Generic => "generic",
        }
    }
}

fn specialisation(arg: SpecialiseArg) -> Specialisation {
    match arg {
        SpecialiseArg::Auto => Specialisation::Auto,
        SpecialiseArg::Full => Specialisation::Full,
        SpecialiseArg::Modes => Specialisation::Modes,
        SpecialiseArg::Generic => Specialisation::Generic,
    }
}

/// Opens the backend and says on standard error which one runs.
fn open_backend(opts: BackendOpts) -> Result<Backend, Error> {
    let mut note = None;
    let mut backend = Backend::open(opts.backend.choice(), &mut note)?;
    if let Backend::Gpu(ctx) = &mut backend {
        ctx.specialisation = specialisation(opts.specialise);
    }
    if let Some(why) = note {
        eprintln!("no GPU adapter ({why}); using the CPU reference");
    }
    eprintln!("backend: {}", backend.describe());
    Ok(backend)
}

fn run(cli: Cli) -> Result<(), Error> {
    match cli.command {
        Command::Params { markdown } => {
            if markdown {
                print!("{}", frictionmap::params::table_markdown());
            } else {
                print!("{}", frictionmap::params::table_text());
            }
            Ok(())
        }
        Command::Metrics { markdown } => {
            if markdown {
                print!("{}", command::docs::metrics_markdown());
            } else {
                print!("{}", command::docs::metrics_text());
            }
            Ok(())
        }
        Command::Docs { readme } => {
            let text = frictionmap::error::read_input(&readme, "--readme", 16 << 20)?;
            let new = command::docs::regenerate_readme(&text).ok_or_else(|| {
                Error::input(format!(
                    "--readme {}: lacks the <!-- params:begin … --> / <!-- metrics:begin … --> markers",
                    readme.display()
                ))
            })?;
            frictionmap::run::output::write_atomically(&readme, new.as_bytes())?;
            eprintln!("wrote {}", readme.display());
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
                eprintln!("gpu adapter: {}", g.describe());
                Some(g)
            } else {
                None
            };
            let cpu_name = Backend::Cpu.describe();
            let gpu_name = gpu.as_ref().map(Backend::describe);
            let mut rows = Vec::new();
            if !json {
                println!("{}", terminal::BENCH_HEADER);
            }
            run_bench(&plan, gpu.as_ref(), &mut |r: BenchRow| {
                if json {
                    rows.push(terminal::bench_json(
                        &r,
                        &cpu_name,
                        gpu_name.as_deref(),
                        specialise.name(),
                    ));
                } else {
                    println!("{}", terminal::bench_row(&r));
                }
            })?;
            if json {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&rows).unwrap_or_default()
                );
            }
            if let Some(Backend::Gpu(ctx)) = &gpu {
                let (n, secs) = ctx.compile_stats();
                eprintln!("compiled {n} GPU pipelines in {secs:.2} s (not in the rates above)");
            }
            Ok(())
        }
        Command::Simulate {
            scenario,
            params,
            backend,
            out,
        } => {
            let plan = command::simulate::prepare(&scenario, params.as_deref(), out.as_deref())?;
            if let Some(note) = &plan.note {
                eprintln!("note: {note}");
            }
            let backend = open_backend(backend)?;
            eprintln!("{}", plan_line(&plan.cost, &backend));
            let bar = progress_bar(plan.cost.instance_steps);
            let report = command::simulate::run(plan, &backend, &|done| bar.set_position(done))?;
            bar.finish_and_clear();
            let s = report.summary;
            eprintln!(
                "done in {:.2} s on {}: {:.3e} instance-steps/s{}",
                s.wall_seconds,
                backend.describe(),
                s.instance_steps as f64 / s.wall_seconds,
                if s.diverged > 0 {
                    format!(", {} instances diverged", s.diverged)
                } else {
                    String::new()
                }
            );
            if !report.written.is_empty() {
                eprintln!("wrote {}", written(&report.written));
            }
            Ok(())
        }
        Command::Sensitivity {
            scenario,
            method,
            metric,
            baseline,
            case,
            samples,
            levels,
            seed,
            bootstrap,
            backend,
            out_dir,
        } => {
            let method = match method {
                MethodArg::Sobol => Method::Sobol,
                MethodArg::Morris => Method::Morris,
            };
            let settings = Settings {
                method,
                samples: samples.unwrap_or(match method {
                    Method::Sobol => 256,
                    Method::Morris => 20,
                }),
                levels,
                seed,
                bootstrap,
            };
            let sc = Scenario::load(&scenario)?;
            let objective = Objective::resolve(&sc, &metric, case.as_deref(), baseline.as_deref())?;
            settings.check()?;
            let existed = out_dir.exists();
            let result = (|| {
                prepare_dir(&out_dir, "--out-dir")?;
                let backend = open_backend(backend)?;
                let progress = StudyProgress {
                    bar: progress_bar(0),
                    backend: &backend,
                };
                let (result, files) = command::explore::sensitivity(
                    &sc, &objective, &settings, &backend, &out_dir, &progress,
                )?;
                progress.bar.finish_and_clear();
                print_indices(&result.indices);
                eprintln!("wrote {}", written(&files));
                Ok(())
            })();
            if result.is_err() {
                remove_if_new_and_empty(&out_dir, existed);
            }
            result
        }
        Command::Map {
            scenario,
            x,
            y,
            metric,
            baseline,
            case,
            steps,
            backend,
            out_dir,
        } => {
            let sc = Scenario::load(&scenario)?;
            let objective = Objective::resolve(&sc, &metric, case.as_deref(), baseline.as_deref())?;
            frictionmap::explore::map::axes(&sc, &x, &y)?;
            frictionmap::explore::map::check_steps(steps)?;
            let existed = out_dir.exists();
            let result = (|| {
                prepare_dir(&out_dir, "--out-dir")?;
                let backend = open_backend(backend)?;
                let progress = StudyProgress {
                    bar: progress_bar(0),
                    backend: &backend,
                };
                let files = command::explore::map(
                    &sc,
                    &objective,
                    &command::explore::MapArgs {
                        x: &x,
                        y: &y,
                        steps,
                    },
                    &backend,
                    &out_dir,
                    &progress,
                )?;
                progress.bar.finish_and_clear();
                eprintln!("wrote {}", written(&files));
                Ok(())
            })();
            if result.is_err() {
                remove_if_new_and_empty(&out_dir, existed);
            }
            result
        }
        Command::Plot {
            csv,
            x,
            y,
            out,
            log_x,
            log_y,
        } => {
            let stem = frictionmap::plot::plot_csv(&csv, &x, &y, out.as_deref(), log_x, log_y)?;
            eprintln!("wrote {0}.png and {0}.svg", stem.display());
            Ok(())
        }
    }
}
