//! From a scenario to one result per instance: expand the instances (sweep or `--params` CSV,
//! crossed with the cases), prepare the batch (step, coefficients, equilibrium), run it on a
//! backend and lay out the result table.

use crate::engine::batch::{prepare, Batch, InstanceResult, InstanceSpec};
use crate::engine::gpu::{AdapterPreference, GpuContext};
use crate::error::Error;
use crate::output::Columns;
use crate::params::{Param, ParamValues};
use crate::scenario::{read_params_csv, Scenario};
use std::path::Path;

/// Which integrator the user asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// A hardware GPU, else a software adapter (lavapipe), else the CPU reference.
    Auto,
    /// Any GPU adapter (hardware or software); an error where there is none.
    Gpu,
    /// The f64 CPU reference.
    Cpu,
}

impl BackendChoice {
    pub fn name(self) -> &'static str {
        match self {
            BackendChoice::Auto => "auto",
            BackendChoice::Gpu => "gpu",
            BackendChoice::Cpu => "cpu",
        }
    }
}

/// An opened backend, reusable across batches.
pub enum Backend {
    Cpu,
    Gpu(Box<GpuContext>),
}

impl Backend {
    /// Opens the backend a choice names. For `Auto`, `fallback_note` receives why the GPU was
    /// not used when it falls back to the CPU.
    pub fn open(
        choice: BackendChoice,
        fallback_note: &mut Option<String>,
    ) -> Result<Backend, Error> {
        match choice {
            BackendChoice::Cpu => Ok(Backend::Cpu),
            BackendChoice::Gpu => Ok(Backend::Gpu(Box::new(GpuContext::new(
                AdapterPreference::Any,
            )?))),
            BackendChoice::Auto => match GpuContext::new(AdapterPreference::Any) {
                Ok(ctx) => Ok(Backend::Gpu(Box::new(ctx))),
                Err(e) => {
                    *fallback_note = Some(e.message);
                    Ok(Backend::Cpu)
                }
            },
        }
    }

    /// Metadata fields (JSON-encoded values) naming the integrator and adapter.
    pub fn metadata(&self) -> Vec<(&'static str, String)> {
        use crate::output::json_string;
        match self {
            Backend::Cpu => vec![
                ("backend", json_string("cpu")),
                (
                    "adapter",
                    json_string(&format!(
                        "cpu reference (f64 RK4, {} threads)",
                        rayon::current_num_threads()
                    )),
                ),
            ],
            Backend::Gpu(ctx) => vec![
                ("backend", json_string("gpu")),
                ("adapter", json_string(&ctx.info.name)),
                (
                    "adapter_type",
                    json_string(&format!("{:?}", ctx.info.device_type)),
                ),
                (
                    "graphics_api",
                    json_string(&format!("{:?}", ctx.info.backend)),
                ),
                (
                    "driver",
                    json_string(&format!("{} {}", ctx.info.driver, ctx.info.driver_info)),
                ),
                ("workgroup_size", ctx.workgroup_size.to_string()),
            ],
        }
    }

    /// Names the integrator and adapter (name, device type, backend, driver).
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu => format!(
                "cpu reference (f64 RK4, {} threads)",
                rayon::current_num_threads()
            ),
            Backend::Gpu(ctx) => format!(
                "gpu: {} (f32 RK4, workgroup {})",
                ctx.describe(),
                ctx.workgroup_size
            ),
        }
    }
}

/// The instances of a run and the parameters that must appear as columns.
pub struct Plan {
    pub instances: Vec<InstanceSpec>,
    pub explicit_params: Vec<Param>,
}

/// Expands a scenario, or its cases crossed with the rows of a `--params` CSV (which replaces
/// the sweep).
pub fn plan(scenario: &Scenario, params_csv: Option<&Path>) -> Result<Plan, Error> {
    match params_csv {
        None => Ok(Plan {
            instances: scenario.instances()?,
            explicit_params: vec![],
        }),
        Some(path) => {
            let base: ParamValues = scenario.fixed;
            let (columns, rows) = read_params_csv(path, &base)?;
            Ok(Plan {
                instances: scenario.instances_from_points(&rows),
                explicit_params: columns,
            })
        }
    }
}

/// A finished run.
pub struct RunOutput {
    pub batch: Batch,
    pub results: Vec<InstanceResult>,
    /// Describes the integrator and adapter that produced the results.
    pub backend: String,
    pub wall_seconds: f64,
}

/// Runs a prepared batch on a backend.
pub fn run_batch(
    batch: Batch,
    backend: &Backend,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RunOutput, Error> {
    let start = std::time::Instant::now();
    let results = match backend {
        Backend::Cpu => crate::engine::reference::run_batch(&batch, progress),
        Backend::Gpu(ctx) => crate::engine::gpu::runner::run_batch(ctx, &batch, progress)?,
    };
    Ok(RunOutput {
        batch,
        results,
        backend: backend.describe(),
        wall_seconds: start.elapsed().as_secs_f64(),
    })
}

/// The result table's columns for a plan.
pub fn columns(scenario: &Scenario, plan: &Plan) -> Columns {
    let mut explicit = plan.explicit_params.clone();
    explicit.extend(scenario.case_params());
    Columns::choose(&plan.instances, &explicit)
}

/// Plans, prepares and runs a scenario.
pub fn simulate(
    scenario: &Scenario,
    params_csv: Option<&Path>,
    backend: &Backend,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Plan, Columns, RunOutput), Error> {
    let plan = plan(scenario, params_csv)?;
    let batch = prepare(&plan.instances, &scenario.timing)?;
    let columns = columns(scenario, &plan);
    let out = run_batch(batch, backend, progress)?;
    Ok((plan, columns, out))
}

/// Instances per engine batch when streaming a run (bounds memory for designs of 10⁶ points).
pub const STREAM_CHUNK: usize = 1 << 20;

/// What a streamed run reports.
pub struct StreamSummary {
    pub dt: f64,
    pub instances: usize,
    pub instance_steps: u64,
    pub diverged: usize,
    pub wall_seconds: f64,
}

/// Runs a plan in batches of [`STREAM_CHUNK`] at one step `dt` (from [`crate::engine::batch::choose_dt`]),
/// writing each batch's rows as it finishes. `progress` gets instance-steps done.
pub fn run_streaming<W: std::io::Write>(
    scenario: &Scenario,
    plan: &Plan,
    dt: f64,
    backend: &Backend,
    writer: &mut crate::output::ResultWriter<W>,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<StreamSummary, Error> {
    let mut summary = StreamSummary {
        dt,
        instances: 0,
        instance_steps: 0,
        diverged: 0,
        wall_seconds: 0.0,
    };
    for chunk in plan.instances.chunks(STREAM_CHUNK) {
        let batch = crate::engine::batch::build_batch(chunk, &scenario.timing, dt)?;
        let before = summary.instance_steps;
        summary.instance_steps += batch.instance_steps();
        let out = run_batch(batch, backend, &|d| progress(before + d))?;
        summary.instances += chunk.len();
        summary.diverged += out
            .results
            .iter()
            .filter(|r| r.status != crate::model::metrics::Status::Ok)
            .count();
        summary.wall_seconds += out.wall_seconds;
        writer
            .write(chunk, &out.results)
            .map_err(|e| Error::input(format!("writing results: {e}")))?;
    }
    Ok(summary)
}

/// Total instance-steps of a plan at step `dt` (for the progress bar), without building it.
pub fn plan_instance_steps(scenario: &Scenario, plan: &Plan, dt: f64) -> u64 {
    plan.instances
        .iter()
        .map(|s| {
            crate::model::coeffs::metrics_window(
                s.modes,
                &s.params,
                dt,
                scenario.timing.settle_time,
                scenario.timing.duration,
            )
            .1
        })
        .sum()
}
