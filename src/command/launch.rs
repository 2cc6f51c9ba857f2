//! How a command starts: its backend opened (and named on standard error), its output folder
//! prepared and removed again if the run fails having made it, and a shard's `--shard` parsed
//! with the specialisation that keeps its rows the unsharded run's.

use super::args::{
    specialisation, BackendOpts, Command, MapArgs, ParetoArgs, PlotArgs, SensitivityArgs,
    SpecialiseArg, StudyShardArgs,
};
use super::explore::Source;
use super::terminal::{progress_bar, StudyProgress};
use crate::error::Error;
use crate::run::output::file::remove_if_new_and_empty;
use crate::run::output::prepare_dir;
use crate::run::shard::Shard;
use crate::run::Backend;
use std::path::{Path, PathBuf};

/// Runs `work` on a prepared `out_dir`; a folder this run created is removed again if it fails
/// with nothing in it.
fn in_out_dir(out_dir: &Path, work: impl FnOnce() -> Result<(), Error>) -> Result<(), Error> {
    let existed = out_dir.exists();
    let result = prepare_dir(out_dir, "--out-dir").and_then(|_| work());
    if result.is_err() {
        remove_if_new_and_empty(out_dir, existed);
    }
    result
}

/// Runs a study that writes into `out_dir`: prepares the folder, opens the backend and makes
/// the progress reporter.
pub fn study(
    out_dir: &Path,
    backend: BackendOpts,
    work: impl FnOnce(&Backend, &StudyProgress) -> Result<(), Error>,
) -> Result<(), Error> {
    in_out_dir(out_dir, || {
        let backend = open_backend(backend)?;
        // optimise times its first generation itself (it also estimates its validation).
        let progress = StudyProgress {
            bar: progress_bar(0),
            backend: &backend,
            timed: None,
        };
        work(&backend, &progress)
    })
}

/// [`study`] for map and sensitivity: simulated (every point, or `shard`'s), or read from
/// `--from-samples` without opening a backend.
pub fn study_with_source(
    out_dir: &Path,
    backend: BackendOpts,
    shards: &StudyShardArgs,
    shard: Option<Shard>,
    work: impl FnOnce(Source) -> Result<(), Error>,
) -> Result<(), Error> {
    in_out_dir(out_dir, || {
        if let Some(file) = &shards.from_samples {
            // Nothing is simulated: no backend is opened.
            return work(Source::Samples(file));
        }
        let backend = open_backend(backend)?;
        let progress = StudyProgress {
            bar: progress_bar(0),
            backend: &backend,
            timed: Some(super::terminal::Timed::new("instance-steps")),
        };
        let done = work(Source::Run {
            backend: &backend,
            progress: &progress,
            shard,
        });
        progress.bar.finish_and_clear();
        done
    })
}

/// On a GPU a shard's pipelines fold only the modes (`--specialise modes`): with `full` a
/// result moves by f32 rounding with what its batch shares, so a shard's rows would differ from
/// the same rows run beside other instances.
pub fn shard_specialisation(opts: &mut BackendOpts, sharded: bool) -> Result<(), Error> {
    if !sharded {
        return Ok(());
    }
    match opts.specialise {
        SpecialiseArg::Auto => opts.specialise = SpecialiseArg::Modes,
        SpecialiseArg::Full => {
            return Err(Error::input(
                "--specialise full with --shard: a shard's digits would depend on which instances share its batch, so its rows would not be the unsharded run's; use --specialise modes (the default with --shard) or generic",
            ))
        }
        SpecialiseArg::Modes | SpecialiseArg::Generic => {}
    }
    Ok(())
}

/// A study's `--shard`, parsed (with `auto` from the batch system's environment), and the
/// backend's specialisation made fit for it.
pub fn study_shard(
    shards: &StudyShardArgs,
    backend: &mut BackendOpts,
) -> Result<Option<Shard>, Error> {
    let shard = shards
        .shard
        .as_deref()
        .map(|s| Shard::parse(s, &|k| std::env::var(k).ok()))
        .transpose()?;
    shard_specialisation(backend, shard.is_some())?;
    Ok(shard)
}

/// Opens the backend and says on standard error which one runs.
pub fn open_backend(opts: BackendOpts) -> Result<Backend, Error> {
    let mut note = None;
    let choice = opts.backend.choice();
    // With auto, a GPU that fails mid-run hands the remaining batches to the CPU.
    crate::run::fallback::allow(choice == crate::run::BackendChoice::Auto);
    let mut backend = Backend::open(choice, &mut note)?;
    if let Backend::Gpu(ctx) = &mut backend {
        ctx.specialisation = specialisation(opts.specialise);
    }
    if let Some(why) = note {
        crate::say!("no GPU adapter ({why}); using the CPU reference");
    }
    crate::say!("backend: {}", backend.describe());
    Ok(backend)
}

/// The files a command reads, named as in its messages: no output of the run may be one of
/// them ([`crate::run::output::guard`]). `merge` registers its shards itself, once it
/// has found them in the folders it is given.
fn inputs(command: &Command) -> Vec<(PathBuf, &'static str)> {
    let mut v: Vec<(PathBuf, &'static str)> = Vec::new();
    match command {
        Command::Simulate(a) => {
            v.push((a.scenario.clone(), SCENARIO));
            if let Some(p) = &a.params {
                v.push((p.clone(), "the --params table"));
            }
        }
        Command::Map(MapArgs {
            scenario, shards, ..
        })
        | Command::Sensitivity(SensitivityArgs {
            scenario, shards, ..
        }) => {
            v.push((scenario.clone(), SCENARIO));
            if let Some(f) = &shards.from_samples {
                v.push((f.clone(), "the --from-samples table"));
                // The metadata read with it: FILE.meta.json beside it (registered below with
                // every input's), else the study's own in its folder (an unsharded study's
                // table), as --from-samples reads them.
                if !crate::run::output::metadata_path(f).exists() {
                    for name in ["sensitivity.meta.json", "map.meta.json"] {
                        v.push((
                            f.with_file_name(name),
                            "the metadata of the --from-samples table",
                        ));
                    }
                }
            }
        }
        Command::Optimise(a) => v.push((a.scenario.clone(), SCENARIO)),
        Command::Plot(PlotArgs { csv, .. }) | Command::Pareto(ParetoArgs { csv, .. }) => {
            v.push((csv.clone(), "the input table"))
        }
        Command::Rerun { meta, .. } => v.push((meta.clone(), "the metadata file")),
        _ => {}
    }
    v
}

/// What a scenario input is called in a refusal.
const SCENARIO: &str = "the scenario";

/// Registers every file `command` reads with the output rule (and a table's metadata beside
/// it, which is read too), and whether `--force` was given: before anything is written.
pub fn register_inputs(command: &Command, force: bool) {
    crate::run::output::guard::set_force(force);
    for (path, what) in inputs(command) {
        crate::run::output::guard::input(&path, what);
        // A table's metadata is read with it (merge, --from-samples, plot); a scenario has
        // none, and `X.toml` beside an output `X.csv` shares the name X.meta.json with the
        // output's own metadata, which is no input.
        if what != SCENARIO {
            let meta = crate::run::output::metadata_path(&path);
            crate::run::output::guard::input(&meta, "the metadata of an input table");
        }
    }
}
