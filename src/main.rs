//! The `frictionmap` command line: parse, call the library, print errors, exit with a code
//! (2 for bad input, 1 for run-time failures).

use clap::{Parser, Subcommand};
use frictionmap::output::{json_string, metadata_json, metadata_path, write_atomically, write_csv};
use frictionmap::scenario::Scenario;
use frictionmap::simulate::{run_batch, Backend, BackendChoice};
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
        #[arg(long, default_value_t = frictionmap::gpu::context::DEFAULT_WORKGROUP_SIZE)]
        workgroup_size: u32,
    },
    /// Print the parameter table: canonical name, default, unit, physical bounds, meaning.
    Params {
        /// Print as a Markdown table.
        #[arg(long)]
        markdown: bool,
    },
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
    use frictionmap::gpu::{AdapterPreference, GpuContext};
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
        Command::Params { markdown } => {
            if markdown {
                print!("{}", frictionmap::params::table_markdown());
            } else {
                print!("{}", frictionmap::params::table_text());
            }
            Ok(())
        }
        Command::Simulate {
            scenario,
            params,
            backend,
            out,
        } => {
            let sc = Scenario::load(&scenario)?;
            let bar = std::sync::Mutex::new(None::<indicatif::ProgressBar>);
            let progress = |done: u64| {
                if let Some(b) = bar.lock().unwrap().as_ref() {
                    b.set_position(done);
                }
            };
            let plan = frictionmap::simulate::plan(&sc, params.as_deref())?;
            let batch = frictionmap::batch::prepare(&plan.instances, &sc.timing)?;
            eprintln!(
                "{} instances, dt = {:e} s, {} steps each at most",
                batch.len(),
                batch.dt,
                batch.max_steps()
            );
            let backend = open_backend(backend)?;
            *bar.lock().unwrap() = Some(progress_bar(batch.instance_steps()));
            let columns = frictionmap::simulate::columns(&sc, &plan);
            let output = run_batch(batch, &backend, &progress)?;
            if let Some(b) = bar.lock().unwrap().take() {
                b.finish_and_clear();
            }
            let diverged = output
                .results
                .iter()
                .filter(|r| r.status != frictionmap::metrics::Status::Ok)
                .count();
            eprintln!(
                "done in {:.2} s on {}: {:.3e} instance-steps/s{}",
                output.wall_seconds,
                output.backend,
                output.batch.instance_steps() as f64 / output.wall_seconds,
                if diverged > 0 {
                    format!(", {diverged} instances diverged")
                } else {
                    String::new()
                }
            );
            let mut csv_bytes = Vec::new();
            write_csv(&mut csv_bytes, &columns, &plan.instances, &output.results)
                .map_err(|e| Error::input(format!("writing CSV: {e}")))?;
            match out {
                None => {
                    use std::io::Write;
                    std::io::stdout()
                        .write_all(&csv_bytes)
                        .map_err(|e| Error::input(format!("stdout: {e}")))?;
                }
                Some(path) => {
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
                    fields.extend([
                        ("dt", format!("{:e}", output.batch.dt)),
                        ("duration", format!("{:?}", sc.timing.duration)),
                        ("settle_time", format!("{:?}", sc.timing.settle_time)),
                        ("instances", output.batch.len().to_string()),
                        ("instance_steps", output.batch.instance_steps().to_string()),
                        ("diverged", diverged.to_string()),
                        ("wall_time_s", format!("{:.3}", output.wall_seconds)),
                    ]);
                    let meta = metadata_json(&fields);
                    write_atomically(&path, &csv_bytes)?;
                    write_atomically(&metadata_path(&path), meta.as_bytes())?;
                    eprintln!(
                        "wrote {} and {}",
                        path.display(),
                        metadata_path(&path).display()
                    );
                }
            }
            Ok(())
        }
    }
}
