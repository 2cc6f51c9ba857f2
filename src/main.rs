//! The `frictionmap` command line: parse, call the library, print errors, exit with a code
//! (2 for bad input, 1 for run-time failures).

use clap::{Parser, Subcommand};
use frictionmap::explore::study::Objective;
use frictionmap::output::{
    json_string, metadata_json, metadata_path, write_atomically, PendingFile, ResultWriter,
};
use frictionmap::scenario::Scenario;
use frictionmap::simulate::{run_streaming, Backend, BackendChoice};
use frictionmap::Error;
use std::io::IsTerminal;
use std::path::PathBuf;

/// Explore the design space of a hydraulically servo-controlled friction damper in a
/// semi-active quarter-car suspension (Edge & Guglielmino 2004).
///
/// A scenario file (TOML, see scenarios/) says what to simulate: the model (quarter_car or
/// hydraulic_drive), the control (balance or passive), the road, fixed parameters, a sweep and
/// named cases. Each instance is integrated with RK4 and reduced to one CSV row of metrics.
#[derive(Parser)]
#[command(name = "frictionmap", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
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

impl BackendArg {
    fn choice(self) -> BackendChoice {
        match self {
            BackendArg::Auto => BackendChoice::Auto,
            BackendArg::Gpu => BackendChoice::Gpu,
            BackendArg::Cpu => BackendChoice::Cpu,
        }
    }
}

/// Opens the backend and says on standard error which one runs.
fn open_backend(arg: BackendArg) -> Result<Backend, Error> {
    let mut note = None;
    let backend = Backend::open(arg.choice(), &mut note)?;
    if let Some(why) = note {
        eprintln!("no GPU adapter ({why}); using the CPU reference");
    }
    eprintln!("backend: {}", backend.describe());
    Ok(backend)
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
        /// Integrator.
        #[arg(long, value_enum, default_value = "auto")]
        backend: BackendArg,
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
        scenario: PathBuf,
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
        /// Sobol': base sample N, a power of two (N·(d + 2) runs). Morris: trajectories r.
        #[arg(long)]
        samples: Option<usize>,
        /// Morris grid levels (even).
        #[arg(long, default_value_t = 4)]
        levels: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Bootstrap resamples for the confidence intervals.
        #[arg(long, default_value_t = 1000)]
        bootstrap: usize,
        #[arg(long, value_enum, default_value = "auto")]
        backend: BackendArg,
        #[arg(long, default_value = "sensitivity")]
        out_dir: PathBuf,
    },
    /// A 2-D robustness map of a metric (or its ratio to a baseline case) over two [space]
    /// ranges; writes map.csv and map.png / map.svg (with the break-even contour when a baseline
    /// is given).
    ///
    ///   frictionmap map scenarios/map_mu_b.toml --x mu --y b --metric body_accel_rms \
    ///       --baseline passive --steps 24 --out-dir map_mu_b
    Map {
        scenario: PathBuf,
        #[arg(long)]
        x: String,
        #[arg(long)]
        y: String,
        #[arg(long)]
        metric: String,
        #[arg(long)]
        baseline: Option<String>,
        #[arg(long)]
        case: Option<String>,
        /// Grid points per axis.
        #[arg(long, default_value_t = 20)]
        steps: usize,
        #[arg(long, value_enum, default_value = "auto")]
        backend: BackendArg,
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
        #[arg(long)]
        log_x: bool,
        #[arg(long)]
        log_y: bool,
    },
    /// Measure throughput (instance-steps per second) of the same semi-active batch on each
    /// backend, for several batch sizes, and print the GPU/CPU ratio.
    Bench {
        /// Batch sizes.
        #[arg(long, value_delimiter = ',', default_value = "1024,16384,131072")]
        sizes: Vec<usize>,
        /// Also run N = 1 048 576 (needs ≈ 2 GiB of memory).
        #[arg(long)]
        large: bool,
        /// RK4 steps per instance (default: about 3·10⁷ instance-steps per size, 200 to 20 000).
        #[arg(long)]
        steps: Option<u64>,
        /// Backends to measure.
        #[arg(long, value_delimiter = ',', default_value = "cpu,gpu")]
        backends: Vec<BenchBackend>,
        /// GPU workgroup size.
        #[arg(long, default_value_t = frictionmap::engine::gpu::context::DEFAULT_WORKGROUP_SIZE)]
        workgroup_size: u32,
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
    Sobol,
    Morris,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum BenchBackend {
    Cpu,
    Gpu,
}

fn bench(
    sizes: &[usize],
    steps: Option<u64>,
    backends: &[BenchBackend],
    workgroup_size: u32,
) -> Result<(), Error> {
    use frictionmap::bench::{measure, semi_active_batch, DT};
    use frictionmap::engine::gpu::{AdapterPreference, GpuContext};
    let gpu = if backends.contains(&BenchBackend::Gpu) {
        let ctx = GpuContext::with_workgroup_size(AdapterPreference::Any, workgroup_size)?;
        eprintln!("gpu adapter: {}", ctx.describe());
        Some(Backend::Gpu(Box::new(ctx)))
    } else {
        None
    };
    println!(
        "{:>9} {:>7} {:>14} {:>14} {:>9}",
        "N", "steps", "cpu steps/s", "gpu steps/s", "gpu/cpu"
    );
    for &n in sizes {
        let steps = steps.unwrap_or(((1u64 << 25) / n.max(1) as u64).clamp(200, 20_000));
        let duration = steps as f64 * DT;
        let mut cpu_rate = None;
        let mut gpu_rate = None;
        if backends.contains(&BenchBackend::Cpu) {
            cpu_rate = Some(measure(semi_active_batch(n, duration)?, &Backend::Cpu)?.per_second());
        }
        if let Some(g) = &gpu {
            gpu_rate = Some(measure(semi_active_batch(n, duration)?, g)?.per_second());
        }
        let fmt = |r: Option<f64>| r.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "–".into());
        let ratio = match (cpu_rate, gpu_rate) {
            (Some(c), Some(g)) => format!("{:.2}", g / c),
            _ => "–".into(),
        };
        println!(
            "{n:>9} {steps:>7} {:>14} {:>14} {ratio:>9}",
            fmt(cpu_rate),
            fmt(gpu_rate)
        );
    }
    Ok(())
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("error: {e}");
        std::process::exit(e.exit_code());
    }
}

fn progress_bar(total: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% {human_pos}/{human_len} instance-steps, ETA {eta}",
        )
        .expect("valid template"),
    );
    bar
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
        Command::Bench {
            sizes,
            large,
            steps,
            backends,
            workgroup_size,
        } => {
            let mut sizes = sizes;
            if large {
                sizes.push(1 << 20);
            }
            bench(&sizes, steps, &backends, workgroup_size)
        }
        Command::Simulate {
            scenario,
            params,
            backend,
            out,
        } => simulate(&scenario, params.as_deref(), backend, out),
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
            use frictionmap::explore::sensitivity::{run, Method, Settings};
            let sc = Scenario::load(&scenario)?;
            let objective = Objective::resolve(&sc, &metric, case.as_deref(), baseline.as_deref())?;
            let method = match method {
                MethodArg::Sobol => Method::Sobol,
                MethodArg::Morris => Method::Morris,
            };
            let samples = samples.unwrap_or(match method {
                Method::Sobol => 256,
                Method::Morris => 20,
            });
            let settings = Settings {
                method,
                samples,
                levels,
                seed,
                bootstrap,
            };
            let backend = open_backend(backend)?;
            let bar = points_bar();
            let result = run(&sc, &objective, &settings, &backend, &|d, t| {
                update(&bar, d, t)
            })?;
            bar.finish_and_clear();
            std::fs::create_dir_all(&out_dir).map_err(|e| Error::io(&out_dir, e))?;
            write_atomically(&out_dir.join("samples.csv"), &result.samples_csv()?)?;
            write_atomically(&out_dir.join("indices.csv"), &result.indices_csv()?)?;
            let names: Vec<String> = result
                .axes
                .iter()
                .map(|a| a.param.name().to_string())
                .collect();
            let kinds: &[&str] = match method {
                Method::Sobol => &["S1", "ST"],
                Method::Morris => &["mu_star"],
            };
            let groups: Vec<frictionmap::plot::IndexGroup> = kinds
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
            frictionmap::plot::index_bars(
                &out_dir.join("indices"),
                &names,
                &groups,
                if method == Method::Sobol {
                    "Sobol' index"
                } else {
                    "Morris μ*"
                },
                &format!(
                    "Sensitivity of {} ({} runs, dt = {:e} s)",
                    result.objective,
                    result.samples.len(),
                    result.dt
                ),
            )?;
            print_indices(&result.indices);
            eprintln!(
                "wrote {0}/indices.csv, {0}/samples.csv, {0}/indices.png and {0}/indices.svg",
                out_dir.display()
            );
            Ok(())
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
            let backend = open_backend(backend)?;
            let bar = points_bar();
            let map = frictionmap::explore::map::run(
                &sc,
                &objective,
                &x,
                &y,
                steps,
                &backend,
                &|d, t| update(&bar, d, t),
            )?;
            bar.finish_and_clear();
            std::fs::create_dir_all(&out_dir).map_err(|e| Error::io(&out_dir, e))?;
            write_atomically(&out_dir.join("map.csv"), &map.csv()?)?;
            let axis = |r: &frictionmap::scenario::Range| frictionmap::plot::Axis {
                label: format!("{} [{}]", r.param.name(), r.param.spec().unit),
                log: r.log,
            };
            let z_label = match &objective.baseline {
                Some(b) => format!("{} / {b}", objective.metric.name()),
                None => format!("{} [{}]", objective.metric.name(), objective.metric.unit()),
            };
            frictionmap::plot::heatmap(
                &out_dir.join("map"),
                &map.xs,
                &map.ys,
                &map.values(),
                &axis(&map.x),
                &axis(&map.y),
                &z_label,
                objective.baseline.as_ref().map(|_| 1.0),
                &format!("{} of {}", objective.label(), sc.source),
            )?;
            eprintln!(
                "wrote {0}/map.csv, {0}/map.png and {0}/map.svg",
                out_dir.display()
            );
            Ok(())
        }
        Command::Plot {
            csv,
            x,
            y,
            out,
            log_x,
            log_y,
        } => plot_csv(&csv, &x, &y, out, log_x, log_y),
    }
}

fn points_bar() -> indicatif::ProgressBar {
    progress_bar(0)
}

fn update(bar: &indicatif::ProgressBar, done: usize, total: usize) {
    bar.set_length(total as u64);
    bar.set_position(done as u64);
}

fn print_indices(rows: &[frictionmap::explore::sensitivity::IndexRow]) {
    for r in rows {
        match r.ci {
            Some((lo, hi)) => eprintln!(
                "{:<26} {:<8} {:>9.4}  [{:.4}, {:.4}]",
                r.parameter, r.index, r.value, lo, hi
            ),
            None => eprintln!("{:<26} {:<8} {:>9.4}", r.parameter, r.index, r.value),
        }
    }
}

fn simulate(
    scenario: &std::path::Path,
    params: Option<&std::path::Path>,
    backend: BackendArg,
    out: Option<PathBuf>,
) -> Result<(), Error> {
    let sc = Scenario::load(scenario)?;
    let plan = frictionmap::simulate::plan(&sc, params)?;
    let dt = frictionmap::engine::batch::choose_dt(&plan.instances, &sc.timing)?;
    let total_steps = frictionmap::simulate::plan_instance_steps(&sc, &plan, dt);
    eprintln!(
        "{} instances, dt = {dt:e} s, {total_steps} instance-steps",
        plan.instances.len()
    );
    if sc.modes.model == frictionmap::model::ModelKind::FullCar {
        eprintln!(
            "note: the Table 1 CG distances give a {:.2} m wheelbase (implausible for a small saloon), kept as given",
            sc.fixed[frictionmap::params::Param::CgToFrontAxle] + sc.fixed[frictionmap::params::Param::CgToRearAxle]
        );
    }
    let backend = open_backend(backend)?;
    let columns = frictionmap::simulate::columns(&sc, &plan);
    let bar = progress_bar(total_steps);
    let progress = |done: u64| bar.set_position(done);
    let csv_err = |e: csv::Error| Error::input(format!("writing results: {e}"));
    let summary = match &out {
        None => {
            let stdout = std::io::stdout();
            let mut writer = ResultWriter::new(std::io::BufWriter::new(stdout.lock()), &columns)
                .map_err(csv_err)?;
            let summary = run_streaming(&sc, &plan, dt, &backend, &mut writer, &progress)?;
            writer.finish().map_err(csv_err)?;
            summary
        }
        Some(path) => {
            let (pending, file) = PendingFile::create(path)?;
            let mut writer =
                ResultWriter::new(std::io::BufWriter::new(file), &columns).map_err(csv_err)?;
            let summary = run_streaming(&sc, &plan, dt, &backend, &mut writer, &progress)?;
            writer
                .finish()
                .map_err(csv_err)?
                .into_inner()
                .map_err(|e| Error::io(path, e.error()))?
                .sync_all()
                .map_err(|e| Error::io(path, e))?;
            pending.commit()?;
            summary
        }
    };
    bar.finish_and_clear();
    eprintln!(
        "done in {:.2} s on {}: {:.3e} instance-steps/s{}",
        summary.wall_seconds,
        backend.describe(),
        summary.instance_steps as f64 / summary.wall_seconds,
        if summary.diverged > 0 {
            format!(", {} instances diverged", summary.diverged)
        } else {
            String::new()
        }
    );
    if let Some(path) = out {
        let mut fields = vec![
            (
                "frictionmap_version",
                json_string(env!("CARGO_PKG_VERSION")),
            ),
            ("scenario", json_string(&sc.source)),
            ("model", json_string(sc.modes.model.name())),
            ("supply", json_string(sc.modes.supply.name())),
        ];
        fields.extend(backend.metadata());
        if sc.modes.model == frictionmap::model::ModelKind::FullCar {
            fields.push((
                "note",
                json_string(
                    "full_car: the Table 1 CG distances (1.025 m, 3.204 m) give a 4.2 m wheelbase, implausible for \
                     a small saloon; they are kept as given, as the parameters cg_to_front_axle and cg_to_rear_axle",
                ),
            ));
        }
        fields.extend([
            ("dt", format!("{dt:e}")),
            ("duration", format!("{:?}", sc.timing.duration)),
            ("settle_time", format!("{:?}", sc.timing.settle_time)),
            ("instances", summary.instances.to_string()),
            ("instance_steps", summary.instance_steps.to_string()),
            ("diverged", summary.diverged.to_string()),
            ("wall_time_s", format!("{:.3}", summary.wall_seconds)),
        ]);
        write_atomically(&metadata_path(&path), metadata_json(&fields).as_bytes())?;
        eprintln!(
            "wrote {} and {}",
            path.display(),
            metadata_path(&path).display()
        );
    }
    Ok(())
}

/// `frictionmap plot`: one line per case of `y` against `x`.
fn plot_csv(
    csv_path: &std::path::Path,
    x: &str,
    y: &str,
    out: Option<PathBuf>,
    log_x: bool,
    log_y: bool,
) -> Result<(), Error> {
    let stem = frictionmap::plot::plot_csv(csv_path, x, y, out.as_deref(), log_x, log_y)?;
    eprintln!("wrote {0}.png and {0}.svg", stem.display());
    Ok(())
}
