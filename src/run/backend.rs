//! The integrator a run uses: the f64 CPU reference or a GPU context, opened once and reused
//! across batches, and how it is named on standard error and in the metadata sidecar.

use crate::engine::gpu::{AdapterPreference, GpuContext};
use crate::error::Error;
use serde_json::{json, Value};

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

/// The arithmetic a backend's results were computed in, which decides how many digits of
/// them mean something.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    F64,
    F32,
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

    /// The arithmetic of the results: the GPU integrates in f32.
    pub fn precision(&self) -> Precision {
        match self {
            Backend::Cpu => Precision::F64,
            Backend::Gpu(_) => Precision::F32,
        }
    }

    /// Metadata fields naming the integrator and adapter.
    pub fn metadata(&self) -> Vec<(&'static str, Value)> {
        match self {
            Backend::Cpu => vec![
                ("backend", json!("cpu")),
                ("adapter", json!(cpu_description())),
            ],
            Backend::Gpu(ctx) => vec![
                ("backend", json!("gpu")),
                ("adapter", json!(ctx.info.name)),
                ("adapter_type", json!(format!("{:?}", ctx.info.device_type))),
                ("graphics_api", json!(format!("{:?}", ctx.info.backend))),
                (
                    "driver",
                    json!(format!("{} {}", ctx.info.driver, ctx.info.driver_info)),
                ),
                ("workgroup_size", json!(ctx.workgroup_size)),
                (
                    "specialise",
                    json!(format!("{:?}", ctx.specialisation).to_lowercase()),
                ),
            ],
        }
    }

    /// Quarter-car instance-steps per second this backend sustains on a large batch, for the
    /// time estimate printed before a run: the semi-active quarter car's rate on the CPU
    /// reference per thread (benches/README.md: 8.2–9.5 × 10⁶ on 2 threads), lavapipe's per
    /// core on a real study (a 24 × 24 map with its passive baseline and four step sizes ran
    /// 1.4 × 10⁸ instance-steps in 7.1 s on 2 cores, against 5 × 10⁷ for the benchmark's one
    /// large batch), and a nominal 10⁹ for a hardware GPU, whose rate depends on the card. An
    /// estimate, not a promise.
    pub fn nominal_rate(&self) -> f64 {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        match self {
            Backend::Cpu => 4.5e6 * rayon::current_num_threads() as f64,
            Backend::Gpu(ctx) if ctx.info.device_type == wgpu::DeviceType::Cpu => 1.1e7 * cores,
            Backend::Gpu(_) => 1e9,
        }
    }

    /// The plan's estimated wall time on this backend, in words ("about 3 s", "about 2.1 h").
    pub fn estimate(&self, cost: &crate::engine::plan::Cost) -> String {
        let s = cost.seconds_at(self.nominal_rate());
        if s < 0.1 {
            return "under 0.1 s".into();
        }
        let (value, unit) = if s < 120.0 {
            (s, "s")
        } else if s < 7200.0 {
            (s / 60.0, "min")
        } else if s < 172_800.0 {
            (s / 3600.0, "h")
        } else {
            (s / 86_400.0, "days")
        };
        if value < 10.0 {
            format!("about {value:.1} {unit}")
        } else {
            format!("about {value:.0} {unit}")
        }
    }

    /// Names the integrator and adapter (name, device type, backend, driver).
    pub fn describe(&self) -> String {
        match self {
            Backend::Cpu => cpu_description(),
            Backend::Gpu(ctx) => format!(
                "gpu: {} (f32 RK4, workgroup {})",
                ctx.describe(),
                ctx.workgroup_size
            ),
        }
    }
}

fn cpu_description() -> String {
    format!(
        "cpu reference (f64 RK4, {} threads)",
        rayon::current_num_threads()
    )
}
