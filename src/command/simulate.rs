//! `frictionmap simulate`: a scenario's instances through a backend, the rows to a CSV file (or
//! standard output) and the metadata sidecar beside it. Every path is checked, and the files
//! opened, before anything is computed.

use crate::engine::batch::InstanceSpec;
use crate::engine::plan::Cost;
use crate::error::Error;
use crate::explore::space::simulate_job;
use crate::run::output::{csv::write_error, meta::to_json};
use crate::run::output::{metadata_path, run_metadata, OutputFile, ResultWriter, RunRecord};
use crate::run::replicates::ReplicateWriter;
use crate::run::{run_streaming, Backend, Job, StreamSummary};
use crate::scenario::Scenario;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A checked `simulate` run, ready to go.
pub struct SimulatePlan {
    pub scenario: Scenario,
    pub job: Job,
    /// The steps and the cost of what this process runs (a shard's part, less the rows a
    /// checkpoint holds), known before anything runs.
    pub cost: Cost,
    /// Each planned instance's step, in run order, from instance `planned_from` of the job.
    pub steps: Vec<f64>,
    pub planned_from: usize,
    /// A remark on the input (kept in the metadata too).
    pub note: Option<String>,
    /// Road realisations per instance (`--seeds`; 1 without).
    pub seeds: usize,
    /// `--baseline CASE`: the case every other is paired with (FILE.paired.csv).
    pub baseline: Option<String>,
    /// The table as Parquet.
    pub parquet: bool,
    /// The whole run's content hash (the same for its shards).
    pub content_hash: String,
    /// Where this run sits in a sharded one.
    pub shard: Option<crate::run::shard::ShardRecord>,
    /// A checkpointed run's table and state (`--batch-size`, `--resume`).
    pub checkpoint: Option<super::checkpoint::Checkpoint>,
    traces: Option<TracePlan>,
    out: Option<Outputs>,
}

struct Outputs {
    csv: OutputFile,
    /// None where the CSV goes to a special file (`/dev/null`, a FIFO).
    meta: Option<OutputFile>,
    /// With `--seeds`, every replicate's own row (`FILE.seeds.csv`), beside a regular file.
    per_seed: Option<OutputFile>,
    /// With `--trace`, the time histories (`FILE.trace.csv`).
    trace: Option<OutputFile>,
    /// With `--baseline`, the paired ratios (`FILE.paired.csv`, [`crate::run::paired`]).
    paired: Option<OutputFile>,
}

/// What `simulate` was asked for beyond the scenario.
#[derive(Clone, Copy, Default)]
pub struct SimulateArgs<'a> {
    /// `--params FILE.csv`: the instances, replacing the `[sweep]`.
    pub params: Option<&'a Path>,
    /// `--out FILE.csv` (standard output without).
    pub out: Option<&'a Path>,
    /// `--seeds N`: every instance on N road realisations, summarised.
    pub seeds: Option<usize>,
    /// `--baseline CASE` (with `--seeds`): every other case's metrics as ratios to CASE's,
    /// paired seed by seed, into `FILE.paired.csv`.
    pub baseline: Option<&'a str>,
    /// `--trace I,J,…`: the instances (numbered as in the table) whose time histories are
    /// written, every `trace_every` steps.
    pub trace: &'a [usize],
    pub trace_every: u64,
    /// `--shard K/N`: this task's part of the run (crate::run::shard).
    pub shard: Option<crate::run::shard::Shard>,
    /// `--batch-size N`: instances per streamed batch, each checkpointed (super::checkpoint).
    pub batch_size: Option<usize>,
    /// `--resume`: continue the checkpoint an interrupted run left.
    pub resume: bool,
    /// `--force`: replace an existing `--out`.
    pub force: bool,
    /// `--format parquet` (or an `.parquet` --out): the table as Parquet.
    pub parquet: bool,
}

/// Whether a run into `out` writes Parquet: asked for, or named so.
pub fn wants_parquet(format: Option<&str>, out: Option<&Path>) -> Result<bool, Error> {
    match format {
        Some("parquet") => Ok(true),
        Some("csv") => Ok(false),
        Some(f) => Err(Error::input(format!(
            "--format {f:?} is not a format; expected csv or parquet"
        ))),
        None => Ok(out
            .and_then(|p| p.extension())
            .is_some_and(|e| e.eq_ignore_ascii_case("parquet"))),
    }
}

use super::trace::{plan_traces, write_traces, TracePlan};
pub use super::trace::{trace_path, MAX_TRACED, MAX_TRACE_EVERY, MAX_TRACE_ROWS};

/// An option of streamed runs (shards, checkpoints) that does not combine with `--seeds` or
/// `--trace` yet and needs `--out` (`why` it does).
fn streamed_option(args: &SimulateArgs, what: &str, why: &str) -> Result<(), Error> {
    let refuse = |other: &str| {
        Err(Error::input(format!(
            "{what} with {other} is not supported yet: run without it"
        )))
    };
    if args.seeds.is_some() {
        return refuse("--seeds");
    }
    if !args.trace.is_empty() {
        return refuse("--trace");
    }
    match args.out {
        None => Err(Error::input(format!("{what} {why}: give --out FILE.csv"))),
        Some(p) if std::fs::metadata(p).is_ok_and(|m| !m.is_file()) => Err(Error::input(format!(
            "{what} {why}: --out {} is not a regular file (a device, a pipe or a folder); name a file",
            p.display()
        ))),
        Some(_) => Ok(()),
    }
}

/// Instances from which planning may take a second (5 µs an instance on two cores for the
/// quarter car, more for the seven-DOF car), so that the caller says so first.
pub const LARGE_PLAN: usize = 20_000;

/// The batch a plan is costed at before the backend is open (a software
/// adapter's [`crate::run::default_batch`]); [`SimulatePlan::batch`] gives the backend's own.
const NOMINAL_BATCH: usize = 1 << 15;

/// The per-seed table beside a result file: `results.csv` → `results.seeds.csv`.
pub fn per_seed_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("seeds.csv")
}

/// The paired-ratio table beside a result file: `results.csv` → `results.paired.csv`.
pub fn paired_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("paired.csv")
}

/// Reads the scenario (and `--params`), opens the output files and chooses the step.
/// `large(n)` is called before a plan of at least [`LARGE_PLAN`] instances is costed.
pub fn prepare(
    scenario: &Path,
    args: &SimulateArgs,
    large: &dyn Fn(usize),
) -> Result<SimulatePlan, Error> {
    let started = std::time::Instant::now();
    if args.parquet {
        let refuse = |what: &str| {
            Err(Error::input(format!(
                "Parquet output with {what} is not supported yet: write CSV (--format csv)"
            )))
        };
        if args.out.is_none() {
            return Err(Error::input(
                "Parquet is a binary file: give --out FILE.parquet (standard output takes CSV)",
            ));
        }
        if args.seeds.is_some() {
            return refuse("--seeds");
        }
        if args.batch_size.is_some() || args.resume {
            return refuse("--batch-size or --resume");
        }
    }
    if args.batch_size.is_some() || args.resume {
        streamed_option(
            args,
            "--batch-size and --resume",
            "keep a checkpoint beside the results",
        )?;
    }
    if args.shard.is_some() {
        streamed_option(
            args,
            "--shard",
            "writes a table for `frictionmap merge`, with its metadata beside it",
        )?;
    }
    if args.parquet && args.shard.is_some() {
        // merge joins CSV shards only: a Parquet shard would be computed and then refused.
        return Err(Error::input(
            "--shard writes its part for `frictionmap merge`, which joins CSV tables: give --out FILE.csv (a merged table can then be converted), not Parquet",
        ));
    }
    if args.force && args.resume {
        return Err(Error::input(
            "--force cannot be used with --resume: --force starts the run over, --resume continues it",
        ));
    }
    if let (true, Some(path)) = (args.resume, args.out) {
        super::checkpoint::check_resumable(path)?;
    }
    // A finished run's table is not replaced by accident (hours of results): only with --force,
    // or continued with --resume. Checked (and locked) before the planning, with the output
    // rule's own checks (an input or a link is refused first, with or without --force).
    if let Some(path) = args.out {
        crate::run::output::guard::input(scenario, "the scenario");
        if let Some(p) = args.params {
            crate::run::output::guard::input(p, "the --params table");
        }
        if !args.resume {
            crate::run::output::guard::claim(path, "--out")?;
        }
    }
    let sc = Scenario::load(scenario)?;
    if let Some(b) = args.baseline {
        if args.seeds.is_none() {
            return Err(Error::input(format!(
                "--baseline {b:?} pairs every case with {b:?} seed by seed: it needs --seeds N (a random road)"
            )));
        }
        let names: Vec<&str> = sc.cases.iter().map(|c| c.name.as_str()).collect();
        if !names.contains(&b) {
            return Err(Error::input(format!(
                "--baseline {b:?} is not a [[case]] of {}; its cases: {}",
                sc.source,
                if names.is_empty() {
                    "none".to_string()
                } else {
                    names.join(", ")
                }
            )));
        }
        if names.len() < 2 {
            return Err(Error::input(format!(
                "--baseline {b:?}: {} has no other case to compare with it",
                sc.source
            )));
        }
        match args.out {
            Some(p) if !std::fs::metadata(p).is_ok_and(|m| !m.is_file()) => {}
            _ => {
                return Err(Error::input(format!(
                    "--baseline {b:?} writes FILE.paired.csv beside --out FILE.csv: give --out a regular file"
                )))
            }
        }
    }
    let mut job = simulate_job(&sc, args.params)?;
    if let Some(n) = args.seeds {
        let varies = match args.params {
            Some(_) if job.columns.params.contains(&crate::params::Param::RoadSeed) => {
                Some("the --params table".to_string())
            }
            _ => sc.varies_road_seed(sc.design.is_some()),
        };
        job = crate::run::replicates::replicate(job, n, varies.as_deref())?;
    }
    let out = match args.out {
        None => None,
        Some(path) => {
            // No output may replace an input.
            let inputs = [
                (Some(scenario), "the scenario"),
                (args.params, "the --params table"),
            ];
            let mut outputs = vec![
                (path.to_path_buf(), "--out"),
                (metadata_path(path), "its metadata file"),
            ];
            if args.seeds.is_some() {
                outputs.push((per_seed_path(path), "its per-seed table"));
            }
            if args.baseline.is_some() {
                outputs.push((paired_path(path), "its paired-ratio table"));
            }
            if !args.trace.is_empty() {
                outputs.push((trace_path(path), "its trace file"));
            }
            for (input, what_in) in inputs.iter().filter_map(|(p, w)| p.map(|p| (p, *w))) {
                for (output, what_out) in &outputs {
                    if crate::run::output::same_file(input, output) {
                        return Err(Error::input(format!(
                            "--out {}: {what_out} {} is {what_in}; choose another --out",
                            path.display(),
                            output.display()
                        )));
                    }
                }
            }
            let csv = OutputFile::create(path, "--out")?;
            let beside = |file: PathBuf, what: &str| {
                OutputFile::create(&file, &format!("--out {}: its {what}", path.display()))
            };
            if !args.trace.is_empty() && !csv.is_regular() {
                return Err(Error::input(format!(
                    "--trace writes FILE.trace.csv beside --out FILE.csv, and --out {} is not a regular file",
                    path.display()
                )));
            }
            let (meta, per_seed, trace, paired) = if csv.is_regular() {
                (
                    Some(beside(metadata_path(path), "metadata file")?),
                    args.seeds
                        .map(|_| beside(per_seed_path(path), "per-seed table"))
                        .transpose()?,
                    (!args.trace.is_empty())
                        .then(|| beside(trace_path(path), "trace file"))
                        .transpose()?,
                    args.baseline
                        .map(|_| beside(paired_path(path), "paired-ratio table"))
                        .transpose()?,
                )
            } else {
                (None, None, None, None)
            };
            Some(Outputs {
                csv,
                meta,
                per_seed,
                trace,
                paired,
            })
        }
    };
    if out.is_none() && !args.trace.is_empty() {
        return Err(Error::input(
            "--trace writes FILE.trace.csv beside the results: give --out FILE.csv",
        ));
    }
    // One pass over the whole run that chooses no step: the content hash (the same for every
    // shard) and each instance's estimated work, which places this shard's part. Then only
    // this task's instances are planned: its shard, less what a checkpoint already holds.
    if job.instances.len() >= LARGE_PLAN {
        large(job.instances.len());
    }
    let total_instances = job.instances.len();
    let (work, content_hash) = crate::run::shard::work_and_hash(&job)?;
    let (job, shard) = match args.shard {
        None => (job, None),
        Some(shard) => {
            let range = shard.range(&work);
            let record = crate::run::shard::ShardRecord {
                shard,
                range: range.clone(),
                total: work.len(),
            };
            let crate::run::Job {
                instances,
                timing,
                columns,
                sample,
                warnings,
            } = job;
            let part = crate::run::Job {
                instances: Box::new(crate::run::shard::ShardSource {
                    inner: instances,
                    range,
                }),
                timing,
                columns,
                sample,
                warnings,
            };
            (part, Some(record))
        }
    };
    drop(work);
    let checkpoint = match (args.out, args.batch_size.is_some() || args.resume) {
        (Some(path), true) => {
            if !out.as_ref().is_some_and(|o| o.csv.is_regular()) {
                return Err(Error::input(format!(
                    "--batch-size and --resume need --out to name a regular file, and {} is not one",
                    path.display()
                )));
            }
            Some(super::checkpoint::plan(
                path,
                &super::checkpoint::checkpoint_key(&content_hash, shard.as_ref()),
                args.batch_size.unwrap_or(crate::run::STREAM_CHUNK),
                args.resume,
            )?)
        }
        _ => None,
    };
    let n = job.instances.len();
    let planned_from = checkpoint.as_ref().map_or(0, |cp| cp.done_rows.min(n));
    let batch = checkpoint.as_ref().map(|cp| cp.batch);
    let (cost, steps) = if planned_from == n {
        (Cost::none(), Vec::new())
    } else {
        let first = shard.as_ref().map_or(0, |s| s.range.start);
        let plan = crate::run::choose_step_in(
            &job,
            planned_from..n,
            first,
            batch.unwrap_or(NOMINAL_BATCH),
        )?;
        (plan.cost, plan.steps)
    };
    // Everything since the scenario was read: the pass over the run and this task's plan.
    // The pass held each instance's estimated work and its key's digest (about 48 bytes with
    // the set's slack), a chunk of instances with their keys (about 2 KiB each) and the
    // source, which the run holds too.
    let source = job.instances.held_bytes();
    let cost = Cost {
        planning_seconds: started.elapsed().as_secs_f64(),
        planning_bytes: source
            + 48 * total_instances as u64
            + 2048 * crate::run::PLAN_CHUNK.min(total_instances) as u64,
        held_bytes: cost.held_bytes + source,
        ..cost
    };
    // Traces run without shards and checkpoints, so their steps are the whole job's.
    let traces = plan_traces(args, &job, &steps, args.seeds.unwrap_or(1))?;
    let explicit = |p: crate::params::Param| {
        sc.overridden.contains(&p)
            || job.columns.params.contains(&p)
            || sc
                .cases
                .iter()
                .any(|c| c.overrides.iter().any(|(q, _)| *q == p))
    };
    let note = super::geometry::geometry_note(&job.sample, &explicit);
    Ok(SimulatePlan {
        scenario: sc,
        job,
        cost,
        steps,
        planned_from,
        note,
        seeds: args.seeds.unwrap_or(1),
        baseline: args.baseline.map(str::to_string),
        parquet: args.parquet,
        content_hash,
        shard,
        checkpoint,
        traces,
        out,
    })
}

impl SimulatePlan {
    /// Instances per streamed batch on `backend`: the checkpoint's, else the device's own.
    pub fn batch(&self, backend: &Backend) -> usize {
        self.checkpoint
            .as_ref()
            .map_or_else(|| crate::run::default_batch(backend), |cp| cp.batch)
    }
}

/// What a finished run wrote.
pub struct SimulateReport {
    /// Rows of completed batches a resumed run took from its checkpoint.
    pub resumed_rows: usize,
    pub summary: StreamSummary,
    /// The files written (none for standard output).
    pub written: Vec<PathBuf>,
}

/// Streams the plan's rows into `out` (and the per-seed rows into `per_seed`), flushed;
/// errors name `shown`.
fn stream<W: Write, S: Write>(
    plan: &SimulatePlan,
    backend: &Backend,
    out: W,
    per_seed: Option<S>,
    shown: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamSummary, Error> {
    let columns = &plan.job.columns;
    let precision = backend.precision();
    let written = |e: csv::Error| naming(write_error(e), shown);
    let flushed = |w: &mut dyn Write| w.flush().map_err(|e| Error::io(shown, e));
    if plan.seeds > 1 {
        let mut writer =
            ReplicateWriter::new(out, per_seed, columns, precision, plan.seeds).map_err(written)?;
        let summary = run_streaming(&plan.job, &plan.steps, backend, &mut writer, progress)
            .map_err(|e| naming(e, shown))?;
        let (mut out, per_seed) = writer.finish().map_err(written)?;
        flushed(&mut out)?;
        if let Some(mut s) = per_seed {
            flushed(&mut s)?;
        }
        Ok(summary)
    } else {
        let first = plan.shard.as_ref().map_or(0, |s| s.range.start);
        let mut writer = ResultWriter::new(out, columns, precision)
            .map_err(written)?
            .starting_at(first);
        let summary = run_streaming(&plan.job, &plan.steps, backend, &mut writer, progress)
            .map_err(|e| naming(e, shown))?;
        flushed(&mut writer.finish().map_err(written)?)?;
        Ok(summary)
    }
}

/// [`stream`] as Parquet (always into a file: the format is binary).
fn stream_parquet<W: Write + Send>(
    plan: &SimulatePlan,
    backend: &Backend,
    out: W,
    shown: &Path,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamSummary, Error> {
    let written = |e: csv::Error| naming(write_error(e), shown);
    let first = plan.shard.as_ref().map_or(0, |s| s.range.start);
    let mut writer =
        crate::run::output::parquet::ParquetRows::new(out, &plan.job.columns, backend.precision())
            .map_err(written)?
            .starting_at(first);
    let summary = run_streaming(&plan.job, &plan.steps, backend, &mut writer, progress)
        .map_err(|e| naming(e, shown))?;
    writer
        .finish()
        .map_err(written)?
        .flush()
        .map_err(|e| Error::io(shown, e))?;
    Ok(summary)
}

/// Runs the plan and writes its files; `progress` gets instance-steps done.
pub fn run(
    plan: SimulatePlan,
    backend: &Backend,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<SimulateReport, Error> {
    match &plan.out {
        None => {
            super::terminal::check_stdout()?;
            let stdout = std::io::stdout();
            let summary = stream(
                &plan,
                backend,
                std::io::BufWriter::new(stdout.lock()),
                None::<std::io::Sink>,
                Path::new("standard output"),
                progress,
            )?;
            Ok(SimulateReport {
                resumed_rows: 0,
                summary,
                written: vec![],
            })
        }
        Some(_) => {
            let mut plan = plan;
            let Outputs {
                mut csv,
                meta,
                mut per_seed,
                trace,
                mut paired,
            } = plan.out.take().expect("matched Some");
            let shown = csv.path().to_path_buf();
            let mut resumed_rows = 0;
            let summary = match plan.checkpoint.clone() {
                None if plan.parquet => stream_parquet(
                    &plan,
                    backend,
                    std::io::BufWriter::new(csv.file()),
                    &shown,
                    progress,
                )?,
                None => stream(
                    &plan,
                    backend,
                    std::io::BufWriter::new(csv.file()),
                    per_seed.as_mut().map(|f| std::io::BufWriter::new(f.file())),
                    &shown,
                    progress,
                )?,
                Some(cp) => {
                    // The table builds up in the checkpoint instead of the temporary file,
                    // which goes unused; the instances of completed batches are not run again.
                    resumed_rows = cp.done_rows;
                    let key =
                        super::checkpoint::checkpoint_key(&plan.content_hash, plan.shard.as_ref());
                    let first = plan.shard.as_ref().map_or(0, |s| s.range.start);
                    let mut rows = super::checkpoint::CheckpointRows::open(
                        &cp,
                        &key,
                        &plan.job.columns,
                        backend,
                        first,
                    )?;
                    let n = plan.job.instances.len();
                    let source = std::mem::replace(
                        &mut plan.job.instances,
                        Box::new(Vec::<InstanceSpec>::new()),
                    );
                    let rest = crate::run::Job {
                        instances: Box::new(crate::run::shard::ShardSource {
                            inner: source,
                            range: cp.done_rows.min(n)..n,
                        }),
                        timing: plan.job.timing,
                        columns: plan.job.columns.clone(),
                        sample: Vec::new(),
                        warnings: Vec::new(),
                    };
                    let mut summary = crate::run::run_streaming_in(
                        &rest,
                        &plan.steps,
                        backend,
                        &mut rows,
                        progress,
                        cp.batch,
                    )
                    .map_err(|e| naming(e, &cp.table))?;
                    summary.instances += cp.done_rows;
                    rows.finish(&cp.table)?;
                    // The finished checkpoint table becomes the output's temporary file (a
                    // second name for it), so that it goes into place with its metadata as one
                    // change; the checkpoint stays until then, resumable if that fails.
                    if let Some(temp) = csv.temp_path() {
                        let temp = temp.to_path_buf();
                        std::fs::remove_file(&temp)
                            .and_then(|_| std::fs::hard_link(&cp.table, &temp))
                            .map_err(|e| Error::io(&shown, e))?;
                    }
                    summary
                }
            };
            let mut written = vec![shown.clone()];
            if let Some(f) = &per_seed {
                written.push(f.path().to_path_buf());
            }
            if let (Some(file), Some(seeds), Some(baseline)) =
                (&mut paired, &per_seed, plan.baseline.as_deref())
            {
                // The per-seed table as written (its temporary file until the commit below).
                let source = seeds.temp_path().unwrap_or(seeds.path()).to_path_buf();
                let bytes = std::fs::read(&source).map_err(|e| Error::io(&source, e))?;
                let table = crate::run::paired::paired_table(&bytes, baseline, plan.seeds)?;
                file.file()
                    .write_all(&table)
                    .map_err(|e| Error::io(file.path(), e))?;
                written.push(file.path().to_path_buf());
            }
            let trace = match (trace, &plan.traces) {
                (Some(mut file), Some(tp)) => {
                    write_traces(tp, &plan.job.timing, &mut file)?;
                    written.push(file.path().to_path_buf());
                    Some(file)
                }
                _ => None,
            };
            let record = RunRecord {
                scenario: &plan.scenario.source,
                modes: plan.scenario.modes,
                note: plan.note.clone(),
                warnings: &plan.job.warnings,
                backend,
                timing: plan.job.timing,
                seeds: plan.seeds,
                summary,
                content_hash: &plan.content_hash,
                shard: plan.shard.as_ref(),
            };
            if let Some(mut meta) = meta {
                let mut fields = run_metadata(&record);
                // The table's checksum, from its bytes as written (merge and --resume check
                // it).
                let table = csv
                    .temp_path()
                    .map_or_else(|| shown.clone(), Path::to_path_buf);
                crate::run::output::digest::record_file(&mut fields, &table)
                    .map_err(|e| Error::io(&table, e))?;
                let text = to_json(&fields);
                meta.file()
                    .write_all(text.as_bytes())
                    .map_err(|e| Error::io(meta.path(), e))?;
                written.push(meta.path().to_path_buf());
                // The table, its sidecars and its metadata as one change.
                let mut files = vec![csv];
                files.extend(per_seed.into_iter().chain(trace).chain(paired));
                files.push(meta);
                crate::run::output::commit_together(files)?;
            } else {
                csv.commit()?;
            }
            if let Some(cp) = &plan.checkpoint {
                // In place: the checkpoint goes.
                for f in [&cp.table, &cp.state] {
                    std::fs::remove_file(f).map_err(|e| Error::io(f, e))?;
                }
            }
            Ok(SimulateReport {
                resumed_rows,
                summary,
                written,
            })
        }
    }
}

/// An I/O error while writing the results, named by the file it was writing.
pub(super) fn naming(e: Error, path: &Path) -> Error {
    if e.kind == crate::error::ErrorKind::Io {
        e.context(path.display())
    } else {
        e
    }
}

/// `frictionmap simulate`: the command line's options to the work and its report.
pub fn simulate_command(args: super::args::SimulateArgs, force: bool) -> Result<(), crate::Error> {
    use crate::command::launch::{open_backend, shard_specialisation};
    use crate::command::terminal::{self, plan_line, progress_bar, written};

    let super::args::SimulateArgs {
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
    } = args;
    let mut backend = backend;
    shard_specialisation(&mut backend, shard.is_some())?;
    let parquet = crate::command::simulate::wants_parquet(format.as_deref(), out.as_deref())?;
    let shard = shard
        .map(|s| crate::run::shard::Shard::parse(&s, &|k| std::env::var(k).ok()))
        .transpose()?;
    let args = crate::command::simulate::SimulateArgs {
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
    let plan = crate::command::simulate::prepare(&scenario, &args, &|n| {
        crate::say!("planning {n} instances…")
    })?;
    if let Some(note) = &plan.note {
        crate::say!("note: {note}");
    }
    for w in &plan.job.warnings {
        crate::say!("warning: {w}");
    }
    if let Some(s) = &plan.shard {
        crate::say!(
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
    crate::say!(
        "{}",
        plan_line(&plan.cost.at_batch(plan.batch(&backend)), &backend)
    );
    let bar = progress_bar(plan.cost.instance_steps);
    if let Some(cp) = &plan.checkpoint {
        if cp.done_rows > 0 {
            crate::say!(
                "resuming: {} rows of completed batches kept from {}; running the other {}",
                cp.done_rows,
                cp.table.display(),
                plan.job.instances.len().saturating_sub(cp.done_rows)
            );
        }
    }
    let total = plan.cost.instance_steps;
    let timed = terminal::Timed::new("instance-steps");
    let report = crate::command::simulate::run(plan, &backend, &|done| {
        bar.set_position(done);
        timed.observe(&bar, done, total);
    })?;
    bar.finish_and_clear();
    let s = report.summary;
    // Rows kept from a checkpoint were not run by this process.
    let ran = s.instances.saturating_sub(report.resumed_rows);
    crate::say!(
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
        crate::say!("wrote {}", written(&report.written));
    }
    Ok(())
}
