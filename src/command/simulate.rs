//! `frictionmap simulate`: a scenario's instances through a backend, the rows to a CSV file (or
//! standard output) and the metadata sidecar beside it. Every path is checked, and the files
//! opened, before anything is computed.

use crate::engine::batch::InstanceSpec;
use crate::engine::plan::Cost;
use crate::error::Error;
use crate::explore::space::simulate_job;
use crate::model::ModelKind;
use crate::params::Param;
use crate::run::output::{csv::write_error, meta::to_json};
use crate::run::output::{metadata_path, run_metadata, OutputFile, ResultWriter, RunRecord};
use crate::run::{choose_step, run_streaming, Backend, Job, StreamSummary};
use crate::scenario::Scenario;
use std::io::Write;
use std::path::{Path, PathBuf};

/// A checked `simulate` run, ready to go.
pub struct SimulatePlan {
    pub scenario: Scenario,
    pub job: Job,
    /// The steps and the cost of the whole plan, known before anything runs.
    pub cost: Cost,
    /// Each instance's step, in run order.
    pub steps: Vec<f64>,
    /// A remark on the input (kept in the metadata too).
    pub note: Option<String>,
    out: Option<Outputs>,
}

struct Outputs {
    csv: OutputFile,
    /// None where the CSV goes to a special file (`/dev/null`, a FIFO).
    meta: Option<OutputFile>,
}

/// Instances from which costing a plan takes long enough (seconds) that the caller is told
/// first.
pub const LARGE_PLAN: usize = 100_000;

/// Reads the scenario (and `--params`), opens the output files and chooses the step.
/// `large(n)` is called before a plan of at least [`LARGE_PLAN`] instances is costed.
pub fn prepare(
    scenario: &Path,
    params: Option<&Path>,
    out: Option<&Path>,
    large: &dyn Fn(usize),
) -> Result<SimulatePlan, Error> {
    let sc = Scenario::load(scenario)?;
    let job = simulate_job(&sc, params)?;
    if job.instances.len() >= LARGE_PLAN {
        large(job.instances.len());
    }
    let out = match out {
        None => None,
        Some(path) => {
            let csv = OutputFile::create(path, "--out")?;
            let meta = if csv.is_regular() {
                Some(OutputFile::create(
                    &metadata_path(path),
                    &format!("--out {}: its metadata file", path.display()),
                )?)
            } else {
                None
            };
            Some(Outputs { csv, meta })
        }
    };
    let crate::run::Plan { cost, steps } = choose_step(&job)?;
    let note = geometry_note(&job.sample);
    Ok(SimulatePlan {
        scenario: sc,
        job,
        cost,
        steps,
        note,
        out,
    })
}

/// What a finished run wrote.
pub struct SimulateReport {
    pub summary: StreamSummary,
    /// The files written (none for standard output).
    pub written: Vec<PathBuf>,
}

/// Runs the plan and writes its files; `progress` gets instance-steps done.
pub fn run(
    plan: SimulatePlan,
    backend: &Backend,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<SimulateReport, Error> {
    let columns = &plan.job.columns;
    let precision = backend.precision();
    match plan.out {
        None => {
            let stdout = std::io::stdout();
            let mut writer =
                ResultWriter::new(std::io::BufWriter::new(stdout.lock()), columns, precision)
                    .map_err(write_error)?;
            let summary = run_streaming(&plan.job, &plan.steps, backend, &mut writer, progress)
                .map_err(|e| naming(e, Path::new("standard output")))?;
            writer
                .finish()
                .map_err(|e| naming(write_error(e), Path::new("standard output")))?
                .flush()
                .map_err(|e| Error::io(Path::new("standard output"), e))?;
            Ok(SimulateReport {
                summary,
                written: vec![],
            })
        }
        Some(Outputs { mut csv, meta }) => {
            let shown = csv.path().to_path_buf();
            let mut writer =
                ResultWriter::new(std::io::BufWriter::new(csv.file()), columns, precision)
                    .map_err(write_error)?;
            let summary = run_streaming(&plan.job, &plan.steps, backend, &mut writer, progress)
                .map_err(|e| naming(e, &shown))?;
            writer
                .finish()
                .map_err(|e| naming(write_error(e), &shown))?
                .flush()
                .map_err(|e| Error::io(&shown, e))?;
            let mut written = vec![shown];
            let record = RunRecord {
                scenario: &plan.scenario.source,
                modes: plan.scenario.modes,
                note: plan.note.clone(),
                warnings: &plan.job.warnings,
                backend,
                timing: plan.job.timing,
                summary,
            };
            if let Some(mut meta) = meta {
                let text = to_json(&run_metadata(&record));
                meta.file()
                    .write_all(text.as_bytes())
                    .map_err(|e| Error::io(meta.path(), e))?;
                written.push(meta.path().to_path_buf());
                csv.commit()?;
                meta.commit()?;
            } else {
                csv.commit()?;
            }
            Ok(SimulateReport { summary, written })
        }
    }
}

/// An I/O error while writing the results, named by the file it was writing.
fn naming(e: Error, path: &Path) -> Error {
    if e.kind == crate::error::ErrorKind::Io {
        e.context(path.display())
    } else {
        e
    }
}

/// Plausible seven-DOF geometry: the wheelbase [m] and the front axle's share of the static
/// load (b / (a + b)).
const WHEELBASE: (f64, f64) = (2.0, 3.5);
const FRONT_SHARE: (f64, f64) = (0.35, 0.65);

/// A note when a full car's CG distances give an implausible wheelbase or load split.
pub fn geometry_note(sample: &[InstanceSpec]) -> Option<String> {
    sample
        .iter()
        .filter(|i| i.modes.model == ModelKind::FullCar)
        .find_map(|i| {
            let a = i.params[Param::CgToFrontAxle];
            let b = i.params[Param::CgToRearAxle];
            let (wheelbase, front) = (a + b, b / (a + b));
            let plausible = (WHEELBASE.0..=WHEELBASE.1).contains(&wheelbase)
                && (FRONT_SHARE.0..=FRONT_SHARE.1).contains(&front);
            (!plausible).then(|| {
                format!(
                    "full_car: cg_to_front_axle = {a} m and cg_to_rear_axle = {b} m give a {wheelbase:.2} m wheelbase \
                     with {:.0} % of the static load on the front axle (a saloon has {}–{} m and {:.0}–{:.0} %); kept as given",
                    front * 100.0,
                    WHEELBASE.0,
                    WHEELBASE.1,
                    FRONT_SHARE.0 * 100.0,
                    FRONT_SHARE.1 * 100.0
                )
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::coeffs::{Control, Demand, Modes, Road, Supply};
    use crate::params::ParamValues;

    fn car(a: f64, b: f64, model: ModelKind) -> InstanceSpec {
        let mut params = ParamValues::default();
        params[Param::CgToFrontAxle] = a;
        params[Param::CgToRearAxle] = b;
        InstanceSpec {
            case: String::new(),
            modes: Modes {
                model,
                control: Control::Balance,
                road: Road::Sine,
                supply: Supply::Paper,
                demand: Demand::Pressure,
                tyre: crate::model::Tyre::Linear,
                input_wheel: 3,
                friction_mask: 8,
            },
            params,
        }
    }

    #[test]
    fn the_geometry_note_appears_only_for_an_implausible_full_car() {
        let note = geometry_note(&[car(1.025, 3.204, ModelKind::FullCar)]).unwrap();
        assert!(note.contains("4.23 m wheelbase"), "{note}");
        // Plausible: a 2.7 m wheelbase with 56 % on the front axle.
        assert_eq!(geometry_note(&[car(1.2, 1.5, ModelKind::FullCar)]), None);
        // A plausible wheelbase with nearly all the load on one axle.
        assert!(geometry_note(&[car(0.3, 2.5, ModelKind::FullCar)]).is_some());
        assert_eq!(
            geometry_note(&[car(1.025, 3.204, ModelKind::QuarterCar)]),
            None
        );
    }
}
