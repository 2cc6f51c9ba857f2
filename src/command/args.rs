//! The command line's arguments (clap): every subcommand, option and help line. `main.rs`
//! parses them and dispatches; what each subcommand does lives beside this file.

use crate::engine::gpu::layout::Specialisation;
use crate::model::{Control, Demand, ModelKind, Road, Supply};
use crate::run::BackendChoice;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// Explore the design space of a hydraulically servo-controlled friction damper in a
/// semi-active car suspension (Edge & Guglielmino 2004).
#[derive(Parser)]
#[command(name = "frictionmap", version, about, long_about = long_about())]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// Replace output files that exist (an earlier run's table, metadata, pictures, a study's
    /// files); without it such a run is refused before anything runs. Never replaces an input
    /// of the run, never writes through a symbolic or hard link, never into an output another
    /// run is writing.
    #[arg(long, global = true)]
    pub force: bool,
}

/// The top-level help, with the names the scenario keys take, from the model's own tables.
pub fn long_about() -> String {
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
pub enum BackendArg {
    /// A hardware GPU, else a software Vulkan adapter (lavapipe), else the CPU reference.
    Auto,
    /// Any Vulkan adapter (WGPU_ADAPTER_NAME picks one by name); fails if there is none.
    Gpu,
    /// The f64 CPU reference integrator (all cores).
    Cpu,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SpecialiseArg {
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

/// What a study evaluates at every point: a metric of one case, or its ratio to a baseline
/// case at the same point (map and sensitivity).
#[derive(clap::Args, Clone)]
pub struct ObjectiveArgs {
    /// Metric of interest (`frictionmap metrics` lists them).
    #[arg(long)]
    pub metric: String,
    /// Divide by the same metric of this [[case]] at the same point (a map then draws the
    /// break-even contour, ratio = 1).
    #[arg(long)]
    pub baseline: Option<String>,
    /// The [[case]] whose metric is studied (needed when there are several).
    #[arg(long)]
    pub case: Option<String>,
    /// Evaluate every point on N road realisations (road_seed, road_seed + 1, …; 2 to 1000;
    /// random and iso8608 roads) and study their mean (a ratio is taken seed by seed). The
    /// tables gain the standard error and the 95 % Student-t interval; a ratio map hatches
    /// the cells whose interval contains 1. optimise: each design's objective is the mean over
    /// the N roads, and each constraint aggregates over them as over a [sweep]'s conditions.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub seeds: Option<usize>,
    /// How the output is combined over the scenario's [sweep] conditions (optimise: also over
    /// --seeds): every point (every candidate design) is evaluated at each of them, e.g. a
    /// whole frequency band or several road seeds. mean, max, min, rms, pNN (a percentile,
    /// numpy's linear method, e.g. p95), mean+Ksd (sample sd, e.g. mean+2sd), or P>V / P<V
    /// (the share of the conditions above or below V) [default: mean].
    #[arg(long, value_parser = parse_aggregate, value_name = "AGG")]
    pub aggregate: Option<crate::explore::study::Aggregate>,
}

/// A study split over the tasks of an array job, or analysed from their merged rows.
#[derive(clap::Args, Clone)]
pub struct StudyShardArgs {
    /// Evaluate only shard K of N of the study's points (0 ≤ K < N): contiguous parts of equal
    /// counts, decided from the scenario and the settings alone (only this shard's points are
    /// planned). Writes only this shard's
    /// rows (sensitivity: samples.csv with samples.meta.json; map: map.csv with map.meta.json)
    /// to --out-dir; join the shards' tables with `frictionmap merge`, then analyse once with
    /// --from-samples. `auto` and `auto/N` as for simulate (Slurm, Kubernetes).
    #[arg(
        long,
        value_name = "K/N",
        allow_hyphen_values = true,
        conflicts_with = "from_samples"
    )]
    pub shard: Option<String>,
    /// Compute the study from the rows of FILE instead of simulating: the merged table of a
    /// sharded run (or an earlier run's table). FILE's metadata must carry this study's
    /// content hash (the same scenario, objective and design settings).
    #[arg(long, value_name = "FILE.csv")]
    pub from_samples: Option<PathBuf>,
}

/// The integrator and, on a GPU, how its pipelines are specialised.
#[derive(clap::Args, Clone, Copy)]
pub struct BackendOpts {
    /// Integrator.
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: BackendArg,
    /// GPU only: what each batch's pipeline is specialised to.
    #[arg(long, value_enum, default_value = "auto")]
    pub specialise: SpecialiseArg,
}

impl BackendArg {
    pub fn choice(self) -> BackendChoice {
        match self {
            BackendArg::Auto => BackendChoice::Auto,
            BackendArg::Gpu => BackendChoice::Gpu,
            BackendArg::Cpu => BackendChoice::Cpu,
        }
    }
}

#[derive(Subcommand)]
pub enum Command {
    /// Simulate every instance of a scenario and write one CSV row per instance.
    ///
    /// Columns: instance, case, control, every parameter that varies (or came from --params),
    /// every metric that applies, status (ok | diverged). Metrics that do not apply to an
    /// instance are empty cells. Example:
    ///
    ///   frictionmap simulate scenarios/transmissibility.toml --out transmissibility.csv
    Simulate(SimulateArgs),
    /// Join the tables of a sharded run (simulate, map or sensitivity --shard K/N) into the
    /// table the unsharded run writes, after checking that they are one run's shards (the same
    /// content hash), each once, all of them. Takes the tables, or a folder holding them (or
    /// holding one folder per shard). A study's merged table is analysed with --from-samples.
    Merge {
        /// The shard tables (FILE.csv, each with FILE.meta.json beside it), or folders of them.
        /// Example: frictionmap merge shards --out merged/samples.csv
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The merged table (its metadata is written beside it).
        #[arg(long, value_name = "FILE.csv")]
        out: PathBuf,
    },
    /// Run the command recorded in an output's metadata again (the same subcommand and options,
    /// from the folder it was run in, by this binary), into --out instead, and say whether the
    /// result is reproduced: for simulate, the same content hash and the same table byte for
    /// byte (exit 1 where not).
    Rerun {
        /// A metadata file (FILE.meta.json beside a simulate table; map.meta.json, …).
        meta: PathBuf,
        /// Where the run writes now: a file for simulate, a folder for map, sensitivity and
        /// optimise.
        #[arg(long)]
        out: PathBuf,
    },
    /// Sobol' or Morris sensitivity of a metric (or its ratio to a baseline case) over the
    /// scenario's [space]; writes indices.csv, samples.csv and a bar chart.
    ///
    ///   frictionmap sensitivity scenarios/sensitivity_hydraulics.toml --method sobol \
    ///       --metric body_accel_rms --baseline passive --samples 256 --out-dir sens
    Sensitivity(SensitivityArgs),
    /// A 2-D robustness map of a metric (or its ratio to a baseline case) over two [space]
    /// ranges; writes map.csv and map.png / map.svg (with the break-even contour when a baseline
    /// is given).
    ///
    /// Example: frictionmap map scenarios/map_mu_b.toml --x mu --y b --metric body_accel_rms
    /// --baseline passive --steps 24 --out-dir map_mu_b
    Map(MapArgs),
    /// Optimise the design variables of the scenario's [space] with CMA-ES (IPOP restarts):
    /// the objective is --metric of --case (or its ratio to --baseline at the same condition)
    /// aggregated over every [sweep] point; each generation is one batch. On a random road the
    /// leading designs are then validated on fresh road seeds (--validate-seeds) and the answer
    /// is the best design feasible there, with its 95 % interval, beside the baseline, the
    /// scenario's own design and the control switched off (b = 0), and warnings for a variable
    /// on a bound or flat. Writes best.csv (the answer re-simulated at every condition, every
    /// case), best_params.csv (so that `simulate SCENARIO --params best_params.csv` reproduces
    /// best.csv), summary.json, history.csv and convergence.png/.svg; with --method nsga2,
    /// pareto.csv and front.png/.svg instead of the best design. Example:
    /// `frictionmap optimise scenarios/design_sine_sweep.toml --metric body_accel_wk_rms --baseline passive --constraint 'working_space_peak<=0.02' --budget 600`
    Optimise(OptimiseArgs),
    /// Plot a metric of a simulate CSV against a swept parameter, one line per case
    /// (PNG and SVG); or, with --trace, the time histories of a `simulate --trace` file.
    ///
    ///   frictionmap plot transmissibility.csv --x road_frequency --y transmissibility
    ///
    ///   frictionmap plot run.trace.csv --trace --y body_accel,working_space
    ///
    ///   frictionmap plot run.trace.csv --trace --psd --y road_displacement,working_space
    Plot(PlotArgs),
    /// Measure throughput (instance-steps per second) of the same semi-active batch on each
    /// backend, for several batch sizes, and print the GPU/CPU ratio.
    Bench(BenchArgs),
    /// The non-dominated rows of a results table (a simulate CSV, map.csv, samples.csv): the
    /// rows no other row beats in every objective, all columns kept, in input order. Rows with
    /// an empty or non-numeric objective are left out and counted.
    ///
    ///   frictionmap pareto results.csv --minimise body_accel_rms,hydraulic_power_mean
    Pareto(ParetoArgs),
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

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OptimiseMethodArg {
    /// CMA-ES on one objective (IPOP restarts).
    Cmaes,
    /// NSGA-II on two or three objectives.
    Nsga2,
}

/// `--aggregate`'s value ([`crate::explore::study::Aggregate::parse`]).
fn parse_aggregate(text: &str) -> Result<crate::explore::study::Aggregate, String> {
    crate::explore::study::Aggregate::parse(text)
}

impl ObjectiveArgs {
    /// The objective checked against the scenario (the metric, case and baseline it names,
    /// and `--seeds`).
    pub fn resolve(
        &self,
        scenario: &crate::scenario::Scenario,
    ) -> Result<crate::explore::study::Objective, crate::Error> {
        crate::explore::study::Objective::resolve(
            scenario,
            &self.metric,
            self.case.as_deref(),
            self.baseline.as_deref(),
        )?
        .with_seeds(scenario, self.seeds)
    }

    /// The aggregate over the [sweep] (mean unless given).
    pub fn aggregate(&self) -> crate::explore::optimise::Aggregate {
        self.aggregate
            .unwrap_or(crate::explore::optimise::Aggregate::Mean)
    }

    /// A map's or a sensitivity study's objective combined over the scenario's [sweep];
    /// `--aggregate` without a [sweep] is refused (there is nothing to combine).
    pub fn over_sweep(
        &self,
        scenario: &crate::scenario::Scenario,
        objective: crate::explore::study::Objective,
        studied: &[crate::params::Param],
    ) -> Result<crate::explore::study::Objective, crate::Error> {
        if self.aggregate.is_some() && scenario.sweep.is_empty() {
            return Err(crate::Error::input(format!(
                "--aggregate combines the [sweep]'s conditions, and {} has no [sweep]",
                scenario.source
            )));
        }
        objective.over_sweep(scenario, self.aggregate(), studied)
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum MethodArg {
    /// First-order and total Sobol' indices.
    Sobol,
    /// Morris elementary-effects screening (μ, μ*, σ).
    Morris,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BenchBackend {
    /// The f64 CPU reference.
    Cpu,
    /// Any Vulkan adapter.
    Gpu,
}

impl SpecialiseArg {
    pub fn name(self) -> &'static str {
        match self {
            SpecialiseArg::Auto => "auto",
            SpecialiseArg::Full => "full",
            SpecialiseArg::Modes => "modes",
            SpecialiseArg::Generic => "generic",
        }
    }
}

/// The engine's specialisation an argument names.
pub fn specialisation(arg: SpecialiseArg) -> Specialisation {
    match arg {
        SpecialiseArg::Auto => Specialisation::Auto,
        SpecialiseArg::Full => Specialisation::Full,
        SpecialiseArg::Modes => Specialisation::Modes,
        SpecialiseArg::Generic => Specialisation::Generic,
    }
}

/// The options of `simulate` (its help is the variant's).
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// CSV of instances: a header of canonical parameter names, one row per instance.
    /// Replaces the scenario's [sweep]; missing values come from the scenario, then the
    /// defaults.
    #[arg(long, value_name = "FILE.csv")]
    pub params: Option<PathBuf>,
    #[command(flatten)]
    pub backend: BackendOpts,
    /// Output CSV (default: standard output). A metadata file FILE.meta.json is written
    /// beside it.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
    /// Evaluate every instance on N road realisations (road_seed, road_seed + 1, …; 2 to
    /// 1000; random and iso8608 roads). Each row then holds the mean of every metric over
    /// the seeds with METRIC_se, METRIC_ci_low and METRIC_ci_high (standard error, 95 %
    /// Student-t interval); every replicate's own row goes to FILE.seeds.csv.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub seeds: Option<usize>,
    /// With --seeds: pair every other case with this [[case]] seed by seed (the same road
    /// realisation) and write FILE.paired.csv: per instance, every metric's ratio to the
    /// baseline's (METRIC_ratio), its standard error and 95 % interval over the seeds.
    #[arg(long, value_name = "CASE")]
    pub baseline: Option<String>,
    /// Write the time histories of these instances (numbers of the `instance` column, e.g.
    /// 0,3) to FILE.trace.csv beside --out: t, window (1 inside the metrics window) and the
    /// model's signals (body and wheel motion, road, working space, tyre force and load,
    /// friction force and demand, spool, pressures, flow). Integrated by the f64 reference
    /// at the instance's own step; with --seeds, the first seed. Draw with `frictionmap
    /// plot FILE.trace.csv --trace`.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "I,J,…",
        allow_negative_numbers = true
    )]
    pub trace: Vec<usize>,
    /// Keep every Nth step of a trace (1 to 10^6).
    #[arg(
        long,
        default_value_t = 1,
        value_name = "N",
        requires = "trace",
        allow_negative_numbers = true
    )]
    pub trace_every: u64,
    /// Run only shard K of N of the instances (0 ≤ K < N): contiguous parts balanced by
    /// estimated work (steps at the largest step times the model's cost; repeats of an
    /// earlier instance count nothing), decided from the scenario alone without planning
    /// the other shards, for the tasks of an array job; join the tables with `frictionmap merge`. `auto` takes K and N from a Slurm
    /// array task (SLURM_ARRAY_TASK_ID, _MIN, _MAX or _COUNT), `auto/N` K from a
    /// Kubernetes Indexed Job (JOB_COMPLETION_INDEX). Needs --out.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Stream the instances in batches of N (1 to 2^20) and checkpoint after each: its rows
    /// go to FILE.partial.csv, flushed and synced, and FILE.partial.json records how far
    /// the run got, so that a run killed at any point can continue with --resume. At the
    /// end the table is renamed onto --out. Needs --out.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub batch_size: Option<usize>,
    /// Continue the run that left FILE.partial.json from its last complete batch; the
    /// table comes out byte for byte as an uninterrupted run's. The scenario must be the
    /// same (the checkpoint records the run's content hash).
    #[arg(long)]
    pub resume: bool,
    /// The table's format: csv, or parquet (typed columns, units in the file's metadata,
    /// a row group per streamed batch). Default: parquet for an --out ending in .parquet,
    /// else csv.
    #[arg(long, value_name = "csv|parquet")]
    pub format: Option<String>,
}

/// The options of `sensitivity` (its help is the variant's).
#[derive(clap::Args)]
pub struct SensitivityArgs {
    /// Scenario file (TOML) with a [space] table.
    pub scenario: PathBuf,
    /// Sobol' indices (Saltelli design) or Morris elementary effects.
    #[arg(long, value_enum)]
    pub method: MethodArg,
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// Sobol': base sample N, a power of two from 2 to 65536 (N·(d + 2) runs; default
    /// 256). Morris: trajectories r, 2 to 100000 (r·(d + 1) runs; default 20).
    #[arg(long, allow_negative_numbers = true)]
    pub samples: Option<usize>,
    /// Morris grid levels p (even, 2 to 1000; default 4). Morris only: refused with
    /// --method sobol, which has no grid.
    #[arg(long, allow_negative_numbers = true)]
    pub levels: Option<usize>,
    /// Seed of the design and of the bootstrap.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// Bootstrap resamples for the confidence intervals (1 to 100000).
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true)]
    pub bootstrap: usize,
    #[command(flatten)]
    pub backend: BackendOpts,
    /// Folder for indices.csv, samples.csv and the chart (created if missing).
    #[arg(long, default_value = "sensitivity")]
    pub out_dir: PathBuf,
    #[command(flatten)]
    pub shards: StudyShardArgs,
}

/// The options of `map` (its help is the variant's).
#[derive(clap::Args)]
pub struct MapArgs {
    /// Scenario file (TOML) with a [space] table.
    pub scenario: PathBuf,
    /// Parameter on the horizontal axis (a range of the [space]).
    #[arg(long)]
    pub x: String,
    /// Parameter on the vertical axis (a range of the [space]).
    #[arg(long)]
    pub y: String,
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// Grid points per axis (2 to 1000).
    #[arg(long, default_value_t = 20, allow_negative_numbers = true)]
    pub steps: usize,
    #[command(flatten)]
    pub backend: BackendOpts,
    /// Folder for map.csv and the pictures (created if missing).
    #[arg(long, default_value = "map")]
    pub out_dir: PathBuf,
    #[command(flatten)]
    pub shards: StudyShardArgs,
}

/// The options of `optimise` (its help is the variant's).
#[derive(clap::Args)]
pub struct OptimiseArgs {
    /// Scenario file (TOML) with a [space] table (the design variables) and optionally a
    /// [sweep] (the conditions).
    pub scenario: PathBuf,
    #[command(flatten)]
    pub objective: ObjectiveArgs,
    /// cmaes: one best design (CMA-ES with IPOP restarts). nsga2: a front (NSGA-II) over
    /// --metric and --objectives.
    #[arg(long, value_enum, default_value = "cmaes")]
    pub method: OptimiseMethodArg,
    /// With --method nsga2: the one or two further metrics of the case besides --metric
    /// (with --baseline, its ratio), e.g. hydraulic_power_mean,working_space_rms, each
    /// aggregated like --metric; writes pareto.csv (the final front, re-simulated) instead
    /// of best.csv.
    #[arg(long, value_delimiter = ',', value_name = "M2[,M3]")]
    pub objectives: Vec<String>,
    /// A bound on a metric of the case over the conditions: 'METRIC<=VALUE' or
    /// 'METRIC>=VALUE' (the max over the conditions for *_peak and *_max, the min for
    /// *_min, else the mean; 'AGG(METRIC)<=VALUE' names it: mean, max, min, rms, pNN such
    /// as p95, mean+Ksd such as mean+2sd), or the chance constraint 'P(METRIC>V)<=p' (the
    /// share of the conditions, e.g. road seeds, on which METRIC exceeds V). Repeat for
    /// several. An infeasible design is never reported as best.
    #[arg(long = "constraint", value_name = "'METRIC<=VALUE'")]
    pub constraints: Vec<String>,
    /// Further metrics of the case to report beside each design (pareto.csv's columns,
    /// summary.json's answer), aggregated like --metric; they steer nothing.
    #[arg(long, value_delimiter = ',', value_name = "M[,M…]")]
    pub report: Vec<String>,
    /// Designs to evaluate in all (1 to 10^6); each costs one instance per condition and
    /// case.
    #[arg(long, default_value_t = 200, allow_negative_numbers = true)]
    pub budget: usize,
    /// Designs per generation of the first run (default: CMA-ES's 4 + ⌊3 ln n⌋ for n
    /// design variables); each IPOP restart doubles it. Where a generation cannot fill the
    /// device and the budget is large (over 50 × the population), the next restarts run
    /// beside the first in the same batches.
    #[arg(long, allow_negative_numbers = true)]
    pub population: Option<usize>,
    /// Seed of the search.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    pub seed: u64,
    /// On a random road: re-evaluate the leading designs (--validate-top) and the
    /// references on N fresh road seeds, disjoint from the search's (the next after the
    /// largest it used), every constraint re-checked; the answer is the best design
    /// feasible there, with its 95 % interval over the seeds. 0: no validation
    /// [default: 16].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub validate_seeds: Option<usize>,
    /// Also write the answer's time histories at the first condition beside the
    /// baseline's (best.trace.csv; best-body_accel, best-working_space, best-tyre_load
    /// .png/.svg) and the spectra of its body acceleration (best-psd.png/.svg/.csv).
    #[arg(long)]
    pub trace_best: bool,
    /// The distinct leading designs of the search to validate (1 to 100) [default: 5].
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub validate_top: Option<usize>,
    /// Run shard K of N of a multi-start search (0 ≤ K < N; `auto`, `auto/N` as for
    /// simulate): an independent search from seed --seed + K into this task's --out-dir,
    /// recorded in its summary.json; the best of the N shards' results is the answer.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    #[command(flatten)]
    pub backend: BackendOpts,
    /// Folder for the results (created if missing).
    #[arg(long, default_value = "optimise")]
    pub out_dir: PathBuf,
}

/// The options of `bench` (its help is the variant's).
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Workloads: quarter_car_sine, quarter_car_random, quarter_car_iso, hydraulic_drive,
    /// full_car.
    #[arg(long, value_delimiter = ',', default_value = "quarter_car_sine")]
    pub cases: Vec<String>,
    /// Every workload at N = 10³, 10⁴, 10⁵ and 10⁶ (unless --sizes is given; the CPU
    /// reference up to 10⁵).
    #[arg(long)]
    pub suite: bool,
    /// Print the rows as JSON (one array) on standard output instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Batch sizes (1 to 2^24 instances each; default 1024,16384,131072).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub sizes: Vec<usize>,
    /// Also run N = 1 048 576 (needs ≈ 2 GiB of memory).
    #[arg(long)]
    pub large: bool,
    /// RK4 steps per instance, 200 to 10^7 (default: about 3·10⁷ instance-steps per size,
    /// 200 to 20 000).
    #[arg(long, allow_negative_numbers = true)]
    pub steps: Option<u64>,
    /// Backends to measure.
    #[arg(long, value_delimiter = ',', default_value = "cpu,gpu")]
    pub backends: Vec<BenchBackend>,
    /// GPU workgroup size.
    #[arg(long, default_value_t = crate::engine::gpu::context::DEFAULT_WORKGROUP_SIZE, allow_negative_numbers = true)]
    pub workgroup_size: u32,
    /// GPU only: what each batch's pipeline is specialised to.
    #[arg(long, value_enum, default_value = "full")]
    pub specialise: SpecialiseArg,
}

/// The options of `plot` (its help is the variant's).
#[derive(clap::Args)]
pub struct PlotArgs {
    /// A CSV written by `frictionmap simulate` (or its FILE.trace.csv with --trace).
    pub csv: PathBuf,
    /// Column on the horizontal axis (a parameter); not with --trace (time).
    #[arg(long, required_unless_present_any = ["trace", "psd"], conflicts_with = "trace")]
    pub x: Option<String>,
    /// Column on the vertical axis (a metric); with --trace, one or more signals,
    /// comma-separated.
    #[arg(long)]
    pub y: String,
    /// Output file stem: STEM.png and STEM.svg (default: the CSV's name with the y column).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Logarithmic horizontal axis.
    #[arg(long, conflicts_with = "trace")]
    pub log_x: bool,
    /// Logarithmic vertical axis.
    #[arg(long, conflicts_with = "trace")]
    pub log_y: bool,
    /// The CSV is a trace: draw each --y signal against time, one line per instance, into
    /// STEM-SIGNAL.png/.svg.
    #[arg(long)]
    pub trace: bool,
    /// With --trace: the Welch spectral density (Hann window, half-overlapping segments of
    /// an eighth of the window) of each --y signal over the metrics
    /// window, on log–log axes, into STEM-psd.png/.svg/.csv. Signals of one unit only, e.g.
    /// road_displacement against working_space.
    #[arg(long)]
    pub psd: bool,
}

/// The options of `pareto` (its help is the variant's).
#[derive(clap::Args)]
pub struct ParetoArgs {
    /// A CSV with a header.
    pub csv: PathBuf,
    /// Columns to minimise, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub minimise: Vec<String>,
    /// Columns to maximise, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub maximise: Vec<String>,
    /// Output CSV (default: standard output).
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}
