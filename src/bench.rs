//! Throughput measurement shared by `frictionmap bench` and `benches/`: the same semi-active
//! batch on each backend, reported in instance-steps per second.

use crate::engine::batch::{prepare, Batch, InstanceSpec, StepChoice, Timing};
use crate::error::Error;
use crate::model::{Control, Modes, Road};
use crate::params::{Param, ParamValues};
use crate::simulate::{run_batch, Backend};

/// The step of the benchmark batch [s] (the default semi-active car's automatic step).
pub const DT: f64 = 5e-5;

/// `n` semi-active quarter cars (friction damper replacing the viscous one, b = 2) on 7 mm sine
/// roads spread over 4.2 Hz from 0.8 Hz (or from 1/duration, so that every window holds a whole
/// period), simulated for `duration` seconds at dt = 5e-5 s.
pub fn semi_active_batch(n: usize, duration: f64) -> Result<Batch, Error> {
    let f_lo = (1.0 / duration).max(0.8);
    let modes = Modes::quarter_car(Control::Balance, Road::Sine);
    let instances: Vec<InstanceSpec> = (0..n)
        .map(|i| {
            let mut p = ParamValues::default();
            p[Param::DampingRatio] = 0.0;
            p[Param::RoadFrequency] = f_lo + 4.2 * (i as f64 + 0.5) / n as f64;
            InstanceSpec {
                case: String::new(),
                modes,
                params: p,
            }
        })
        .collect();
    let timing = Timing {
        step: StepChoice::Fixed(DT),
        duration,
        settle_time: 0.0,
    };
    prepare(&instances, &timing)
}

/// One measurement.
#[derive(Clone, Debug)]
pub struct Throughput {
    pub backend: String,
    pub instances: usize,
    pub instance_steps: u64,
    pub seconds: f64,
}

impl Throughput {
    pub fn per_second(&self) -> f64 {
        self.instance_steps as f64 / self.seconds
    }
}

/// Runs `batch` once on `backend` and times it (preparation excluded).
pub fn measure(batch: Batch, backend: &Backend) -> Result<Throughput, Error> {
    let instances = batch.len();
    let steps = batch.instance_steps();
    let out = run_batch(batch, backend, &|_| {})?;
    Ok(Throughput {
        backend: out.backend,
        instances,
        instance_steps: steps,
        seconds: out.wall_seconds,
    })
}
