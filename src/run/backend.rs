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

    /// Semi-active quarter-car instance-steps per second this backend sustains on a real study,
    /// for the time estimate printed before a run: on the CPU reference per thread (5.4 × 10⁶
    /// on 2 threads for 2·10⁴ to 10⁶ instances of a design over μ, b and the actuator volume,
    /// against 8.2–9.5 × 10⁶ for the benchmark's batch of default instances), lavapipe's per
    /// core (4.7–5.0 × 10⁷ on 2 cores for 2·10⁵ instances of the same design, 21–22 s with
    /// Mesa's shader cache warm or disabled), and a nominal 10⁹ for a
    /// hardware GPU, whose rate depends on the card (benches/README.md). An estimate, not a
    /// promise.
    pub fn nominal_rate(&self) -> f64 {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
        match self {
            Backend::Cpu => 2.8e6 * rayon::current_num_threads() as f64,
            Backend::Gpu(ctx) if ctx.info.device_type == wgpu::DeviceType::Cpu => 2.4e7 * cores,
            Backend::Gpu(_) => 1e9,
        }
    }

    /// Bytes the process holds before any batch (the program, its threads, the adapter's
    /// driver and its compiled pipelines), measured as the peak resident set of small runs
    /// (benches/README.md).
    pub fn resident_bytes(&self) -> u64 {
        match self {
            Backend::Cpu => 8 << 20,
            Backend::Gpu(ctx) if ctx.info.device_type == wgpu::DeviceType::Cpu => 100 << 20,
            Backend::Gpu(_) => 300 << 20,
        }
    }

    /// The plan's estimated wall time on this backend, in words ("about 3 s", "about 2.1 h").
    pub fn estimate(&self, cost: &crate::engine::plan::Cost) -> String {
        duration_text(cost.seconds_at(self.nominal_rate()))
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

/// An estimated duration in words: "under 0.1 s", "about 4.2 s", "about 12 min".
pub fn duration_text(s: f64) -> String {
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
