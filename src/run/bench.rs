//! Throughput measurement shared by `frictionmap bench` and `benches/`: the same semi-active
//! batch on each backend, reported in instance-steps per second.

use crate::engine::batch::{prepare, Batch, InstanceSpec, StepChoice, Timing};
use crate::engine::gpu::{AdapterPreference, GpuContext};
use crate::error::Error;
use crate::model::{Control, Modes, Road};
use crate::params::{Param, ParamValues};
use crate::run::backend::Backend;
use crate::run::simulate::run_batch;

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

/// A benchmark workload: one model, control and input, built for any size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchCase {
    /// The semi-active quarter car on sine roads ([`semi_active_batch`]).
    QuarterCarSine,
    /// The same car on the filtered-white-noise road, a seed per instance.
    QuarterCarRandom,
    /// The same car on the ISO 8608 road (its default class and speed), a seed per instance.
    QuarterCarIso,
    /// The hydraulic drive alone under a sine pressure demand spread over 5–50 Hz.
    HydraulicDrive,
    /// The seven-DOF car with one friction damper (rear right) on a one-wheel sine.
    FullCar,
}

impl BenchCase {
    pub const ALL: [BenchCase; 5] = [
        BenchCase::QuarterCarSine,
        BenchCase::QuarterCarRandom,
        BenchCase::QuarterCarIso,
        BenchCase::HydraulicDrive,
        BenchCase::FullCar,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BenchCase::QuarterCarSine => "quarter_car_sine",
            BenchCase::QuarterCarRandom => "quarter_car_random",
            BenchCase::QuarterCarIso => "quarter_car_iso",
            BenchCase::HydraulicDrive => "hydraulic_drive",
            BenchCase::FullCar => "full_car",
        }
    }

    pub fn from_name(s: &str) -> Option<BenchCase> {
        BenchCase::ALL.into_iter().find(|c| c.name() == s)
    }

    /// Instance-steps per measurement: a few seconds on the slowest backend measured.
    fn budget(self) -> u64 {
        match self {
            BenchCase::FullCar => 1 << 22,
            _ => 1 << 25,
        }
    }

    /// `n` instances of the case for `steps` steps each, at the case's automatic step.
    pub fn batch(self, n: usize, steps: u64) -> Result<Batch, Error> {
        if self == BenchCase::QuarterCarSine {
            return semi_active_batch(n, steps as f64 * DT);
        }
        let make = |duration: f64| -> Vec<InstanceSpec> {
            (0..n)
                .map(|i| {
                    let u = (i as f64 + 0.5) / n as f64;
                    let mut p = ParamValues::default();
                    let modes = match self {
                        BenchCase::QuarterCarRandom | BenchCase::QuarterCarIso => {
                            p[Param::DampingRatio] = 0.0;
                            p[Param::RoadSeed] = (i % (1 << 24)) as f64;
                            let road = if self == BenchCase::QuarterCarIso {
                                Road::Iso8608
                            } else {
                                Road::Random
                            };
                            Modes::quarter_car(Control::Balance, road)
                        }
                        BenchCase::HydraulicDrive => {
                            p[Param::DemandFrequency] = (1.0 / duration).max(5.0) + 45.0 * u;
                            Modes::hydraulic_drive(crate::model::Demand::Pressure)
                        }
                        _ => {
                            p[Param::RoadFrequency] = (1.0 / duration).max(0.8) + 4.2 * u;
                            Modes::full_car(Road::Sine, 3, 1 << 3)
                        }
                    };
                    InstanceSpec {
                        case: String::new(),
                        modes,
                        params: p,
                    }
                })
                .collect()
        };
        let auto = Timing {
            step: StepChoice::Auto,
            duration: 1.0,
            settle_time: 0.0,
        };
        let dt = crate::engine::batch::choose_dt(&make(1.0)[..n.min(16)], &auto)?;
        let duration = steps as f64 * dt;
        let timing = Timing {
            step: StepChoice::Fixed(dt),
            duration,
            settle_time: 0.0,
        };
        prepare(&make(duration), &timing)
    }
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

/// The largest batch `bench` builds (2^24 instances, ≈ 8 GiB of coefficients).
pub const MAX_INSTANCES: usize = 1 << 24;
/// Steps per instance: at least 200 (so every window holds a whole road period), at most 10^7.
pub const MIN_STEPS: u64 = 200;
pub const MAX_STEPS: u64 = 10_000_000;
/// Instance-steps of one measurement (≈ a day on the CPU reference).
pub const MAX_INSTANCE_STEPS: u64 = 1_000_000_000_000;

/// What `frictionmap bench` measures.
#[derive(Clone, Debug)]
pub struct BenchPlan {
    pub cases: Vec<BenchCase>,
    pub sizes: Vec<usize>,
    /// Steps per instance (default: about 3·10⁷ instance-steps per size, 200 to 20 000).
    pub steps: Option<u64>,
    pub cpu: bool,
    pub gpu: bool,
    /// The CPU reference is measured up to this size (its rate is flat in N, and the suite's
    /// million-instance batches would take minutes on it).
    pub cpu_max_size: usize,
}

/// One line of the benchmark table.
#[derive(Clone, Copy, Debug)]
pub struct BenchRow {
    pub case: BenchCase,
    pub instances: usize,
    pub steps: u64,
    pub cpu: Option<f64>,
    pub gpu: Option<f64>,
}

impl BenchRow {
    /// GPU over CPU throughput, where both were measured.
    pub fn ratio(&self) -> Option<f64> {
        Some(self.gpu? / self.cpu?)
    }
}

impl BenchPlan {
    /// The steps for a batch of `n` instances of `case`.
    pub fn steps_for(&self, case: BenchCase, n: usize) -> u64 {
        self.steps
            .unwrap_or((case.budget() / n.max(1) as u64).clamp(MIN_STEPS, 20_000))
    }

    /// Refuses sizes and steps that cannot run (or would not end), before anything is built.
    pub fn check(&self) -> Result<(), Error> {
        if self.cases.is_empty() {
            return Err(Error::input("--cases is empty; give at least one case"));
        }
        if self.sizes.is_empty() {
            return Err(Error::input(
                "--sizes is empty; give at least one batch size",
            ));
        }
        if let Some(s) = self.steps {
            if !(MIN_STEPS..=MAX_STEPS).contains(&s) {
                return Err(Error::input(format!(
                    "--steps = {s} is not allowed; expected {MIN_STEPS} ≤ steps ≤ {MAX_STEPS}"
                )));
            }
        }
        for &n in &self.sizes {
            if !(1..=MAX_INSTANCES).contains(&n) {
                return Err(Error::input(format!(
                    "--sizes: {n} instances is not allowed; expected 1 ≤ size ≤ {MAX_INSTANCES} (2^24)"
                )));
            }
            let steps = self.steps_for(BenchCase::QuarterCarSine, n);
            let total = (n as u64).saturating_mul(steps);
            if total > MAX_INSTANCE_STEPS {
                return Err(Error::input(format!(
                    "--sizes {n} with --steps {steps} gives {total:.3e} instance-steps; expected at most {:.0e}",
                    MAX_INSTANCE_STEPS as f64
                )));
            }
        }
        Ok(())
    }
}

/// Opens the GPU for a benchmark with a given workgroup size.
pub fn open_gpu(workgroup_size: u32) -> Result<Backend, Error> {
    let ctx = GpuContext::with_workgroup_size(AdapterPreference::Any, workgroup_size)?;
    Ok(Backend::Gpu(Box::new(ctx)))
}

/// Measures every size on the CPU (if asked) and on `gpu` (if given); `row` receives each line
/// as it is measured.
pub fn run_bench(
    plan: &BenchPlan,
    gpu: Option<&Backend>,
    row: &mut dyn FnMut(BenchRow),
) -> Result<(), Error> {
    plan.check()?;
    for &case in &plan.cases {
        for &n in &plan.sizes {
            let steps = plan.steps_for(case, n);
            let gpu = match gpu {
                Some(g) => {
                    // The batch's pipelines are compiled first, so that compiling is not timed
                    // (it is reported on its own).
                    let batch = case.batch(n, steps)?;
                    if let Backend::Gpu(ctx) = g {
                        crate::engine::gpu::runner::compile_for(ctx, &batch)?;
                    }
                    Some(measure(batch, g)?.per_second())
                }
                None => None,
            };
            // The GPU is measured first: right after a CPU measurement, lavapipe's first
            // short batch ran up to 5× slower than alone (the rayon pool's threads still
            // held both cores), while the CPU reference is not slowed after lavapipe.
            let cpu = if plan.cpu && n <= plan.cpu_max_size {
                Some(measure(case.batch(n, steps)?, &Backend::Cpu)?.per_second())
            } else {
                None
            };
            row(BenchRow {
                case,
                instances: n,
                steps,
                cpu,
                gpu,
            });
        }
    }
    Ok(())
}
