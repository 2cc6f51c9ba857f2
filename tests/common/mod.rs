//! Helpers shared by the integration tests.
#![allow(dead_code)]

use frictionmap::batch::{build_batch, prepare, InstanceResult, InstanceSpec, StepChoice, Timing};
use frictionmap::metrics::Metric;
use frictionmap::model::Modes;
use frictionmap::params::{Param, ParamValues};

/// Parameters: the defaults with some overrides.
pub fn params(overrides: &[(Param, f64)]) -> ParamValues {
    let mut p = ParamValues::default();
    for &(k, v) in overrides {
        p[k] = v;
    }
    p
}

pub fn spec(modes: Modes, overrides: &[(Param, f64)]) -> InstanceSpec {
    InstanceSpec {
        case: String::new(),
        modes,
        params: params(overrides),
    }
}

pub fn timing(duration: f64, settle_time: f64) -> Timing {
    Timing {
        step: StepChoice::Auto,
        duration,
        settle_time,
    }
}

/// Runs instances on the CPU reference with the automatic step.
pub fn run_cpu(instances: &[InstanceSpec], timing: &Timing) -> Vec<InstanceResult> {
    let batch = prepare(instances, timing).expect("valid batch");
    frictionmap::reference::run_batch(&batch, &|_| {})
}

/// Runs instances on the CPU reference at a given step, without the stability check.
pub fn run_cpu_at(instances: &[InstanceSpec], timing: &Timing, dt: f64) -> Vec<InstanceResult> {
    let batch = build_batch(instances, timing, dt).expect("valid batch");
    frictionmap::reference::run_batch(&batch, &|_| {})
}

pub fn metric(r: &InstanceResult, m: Metric) -> f64 {
    r.metrics[m as usize].unwrap_or_else(|| panic!("{} is empty (status {:?})", m.name(), r.status))
}
