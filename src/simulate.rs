//! From a scenario to one result per instance: expand the instances (sweep or `--params` CSV,
//! crossed with the cases), prepare the batch (step, coefficients, equilibrium), run it on a
//! backend and lay out the result table.

use crate::batch::{prepare, Batch, InstanceResult, InstanceSpec};
use crate::error::Error;
use crate::output::Columns;
use crate::params::{Param, ParamValues};
use crate::scenario::{read_params_csv, Scenario};
use std::path::Path;

/// Which integrator runs a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// The f64 CPU reference.
    Cpu,
}

impl BackendChoice {
    pub fn name(self) -> &'static str {
        match self {
            BackendChoice::Cpu => "cpu",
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
    backend: BackendChoice,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RunOutput, Error> {
    let start = std::time::Instant::now();
    let (results, name) = match backend {
        BackendChoice::Cpu => (
            crate::reference::run_batch(&batch, progress),
            format!(
                "cpu reference (f64 RK4, {} threads)",
                rayon::current_num_threads()
            ),
        ),
    };
    Ok(RunOutput {
        batch,
        results,
        backend: name,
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
    backend: BackendChoice,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Plan, Columns, RunOutput), Error> {
    let plan = plan(scenario, params_csv)?;
    let batch = prepare(&plan.instances, &scenario.timing)?;
    let columns = columns(scenario, &plan);
    let out = run_batch(batch, backend, progress)?;
    Ok((plan, columns, out))
}
