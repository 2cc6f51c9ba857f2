//! Helpers shared by the integration tests.
#![allow(dead_code)]

use frictionmap::engine::batch::{
    build_batch, prepare, InstanceResult, InstanceSpec, StepChoice, Timing,
};
use frictionmap::model::metrics::Metric;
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
    frictionmap::engine::reference::run_batch(&batch, &|_| {})
}

/// Runs instances on the CPU reference at a given step, without the stability check.
pub fn run_cpu_at(instances: &[InstanceSpec], timing: &Timing, dt: f64) -> Vec<InstanceResult> {
    let batch = build_batch(instances, timing, dt).expect("valid batch");
    frictionmap::engine::reference::run_batch(&batch, &|_| {})
}

pub fn metric(r: &InstanceResult, m: Metric) -> f64 {
    r.metrics[m.index()].unwrap_or_else(|| panic!("{} is empty (status {:?})", m.name(), r.status))
}

use frictionmap::engine::batch::Batch;
use frictionmap::engine::gpu::{AdapterPreference, GpuContext};
use std::f64::consts::PI;
use std::sync::OnceLock;

/// The shared GPU context of a test binary, or None (with a loud message) where no adapter
/// exists. With FRICTIONMAP_REQUIRE_GPU set (CI), a missing adapter fails the test instead.
pub fn gpu() -> Option<&'static GpuContext> {
    static GPU: OnceLock<Option<GpuContext>> = OnceLock::new();
    GPU.get_or_init(|| match GpuContext::new(AdapterPreference::Any) {
        Ok(ctx) => {
            eprintln!("GPU tests run on {}", ctx.describe());
            Some(ctx)
        }
        Err(e) => {
            if std::env::var_os("FRICTIONMAP_REQUIRE_GPU").is_some() {
                panic!("FRICTIONMAP_REQUIRE_GPU is set but no GPU adapter opened: {e}");
            }
            eprintln!("\n!!!!!!!! SKIPPING GPU TESTS: no GPU adapter ({e}) !!!!!!!!\n");
            None
        }
    })
    .as_ref()
}

/// A backend a test body runs against.
#[derive(Clone, Copy)]
pub enum Which {
    Cpu,
    Gpu(&'static GpuContext),
}

impl Which {
    pub fn name(self) -> &'static str {
        match self {
            Which::Cpu => "cpu",
            Which::Gpu(_) => "gpu",
        }
    }
    pub fn run(self, batch: &Batch) -> Vec<InstanceResult> {
        match self {
            Which::Cpu => frictionmap::engine::reference::run_batch(batch, &|_| {}),
            Which::Gpu(ctx) => {
                frictionmap::engine::gpu::runner::run_batch(ctx, batch, &|_| {}).expect("gpu run")
            }
        }
    }
}

/// Every backend available here: the CPU reference always, the GPU where an adapter opens.
pub fn backends() -> Vec<Which> {
    let mut v = vec![Which::Cpu];
    if let Some(ctx) = gpu() {
        v.push(Which::Gpu(ctx));
    }
    v
}

/// |X₁/Z₀(jω)| of the passive quarter car (docs/model.md §6).
pub fn passive_transfer(p: &frictionmap::params::ParamValues, f: f64) -> f64 {
    let (m1, m2, ks, kt) = (
        p[Param::SprungMass],
        p[Param::UnsprungMass],
        p[Param::SpringRate],
        p[Param::TyreStiffness],
    );
    let c = 2.0 * p[Param::DampingRatio] * (ks / m1).sqrt() * m1;
    let w = 2.0 * PI * f;
    // Complex arithmetic on (re, im) pairs, s = jω.
    let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let cs_k = (ks, c * w);
    let d1 = (ks - m1 * w * w, c * w);
    let d2 = (ks + kt - m2 * w * w, c * w);
    let num = (cs_k.0 * kt, cs_k.1 * kt);
    let (a, b) = (mul(d1, d2), mul(cs_k, cs_k));
    let den = (a.0 - b.0, a.1 - b.1);
    ((num.0 * num.0 + num.1 * num.1) / (den.0 * den.0 + den.1 * den.1)).sqrt()
}

/// Every parameter drawn uniformly between its bounds, log-uniform where they span two
/// decades or more (integers uniform over their whole values): the random box of the parity
/// and robustness tests.
pub fn random_params(rng: &mut frictionmap::explore::design::SplitMix64) -> ParamValues {
    let mut p = ParamValues::default();
    for s in frictionmap::params::PARAMS {
        if !BUMP_STOPS.contains(&s.id) && !LAW_GAINS.contains(&s.id) {
            p[s.id] = random_value(rng, s);
        }
    }
    // The parameters of the laws after the balance logic (the friction laws' and the viscous
    // references'), also from a stream of
    // their own, for the same reason (they came after the tolerances were measured).
    let mut laws = frictionmap::explore::design::SplitMix64::new(p[Param::B].to_bits());
    for s in frictionmap::params::PARAMS {
        if LAW_GAINS.contains(&s.id) {
            p[s.id] = random_value(&mut laws, s);
        }
    }
    // The bump stops from a stream of their own, so that the other draws are those the
    // tolerances were measured on: none for half the instances, else a rubber stop of 10–300
    // kN/m engaging past 20–100 mm. Not the whole box: a stiff stop a few millimetres from
    // rest turns the car into an impact oscillator whose f32 and f64 paths part like a
    // switching one's (measured: 230 kN/m at 5.9 mm on a random road moved a seven-DOF
    // corner's hydraulic power by 0.92 % while its pressures agreed to 8e-5). Such stops are
    // held to the reference on a deterministic bump in tests/physics.rs.
    let mut own = frictionmap::explore::design::SplitMix64::new(p[Param::Mu].to_bits());
    if own.next_f64() < 0.5 {
        let log = |u: f64, lo: f64, hi: f64| (lo.ln() + u * (hi / lo).ln()).exp();
        p[Param::BumpStopStiffness] = log(own.next_f64(), 1e4, 3e5);
        p[Param::BumpStopClearance] = log(own.next_f64(), 0.02, 0.1);
    }
    p
}

/// The control laws' parameters, drawn apart by [`random_params`].
pub const LAW_GAINS: [Param; 7] = [
    Param::SkyhookGain,
    Param::GroundhookGain,
    Param::HybridBlend,
    Param::MinimumNormalForce,
    Param::ConstantNormalForce,
    Param::SemiActiveMinDamping,
    Param::SemiActiveMaxDamping,
];

/// The bump-stop parameters, drawn apart by [`random_params`].
pub const BUMP_STOPS: [Param; 2] = [Param::BumpStopStiffness, Param::BumpStopClearance];

/// One parameter drawn between its bounds: uniform, log-uniform where the bounds span two
/// decades or more, whole numbers for integer parameters.
pub fn random_value(
    rng: &mut frictionmap::explore::design::SplitMix64,
    s: &frictionmap::params::ParamSpec,
) -> f64 {
    use frictionmap::params::ValueKind;
    let u = rng.next_f64();
    match s.kind {
        ValueKind::Integer => (s.min + (u * (s.max - s.min + 1.0)).floor()).min(s.max),
        ValueKind::Real if s.min > 0.0 && s.max / s.min >= 100.0 => {
            (s.min.ln() + u * (s.max / s.min).ln()).exp()
        }
        ValueKind::Real => s.min + u * (s.max - s.min),
    }
}

/// The `[[case]]` tables of most comparisons: the friction damper (no viscous damper, as in the
/// paper's car tests) against the conventional car.
pub const FRICTION_VS_PASSIVE: &str = r#"
[[case]]
name = "friction_damper"
control = "balance"
damping_ratio = 0.0

[[case]]
name = "passive"
control = "passive"
damping_ratio = 0.25
"#;

/// The `frictionmap` binary of this build.
pub fn frictionmap() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_frictionmap"))
}

/// A fresh scratch folder for one test of `binary`.
pub fn scratch_dir(binary: &str, name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "frictionmap-{binary}-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs a command that must succeed; returns its standard error (shown if it fails).
pub fn succeed(cmd: &mut std::process::Command) -> String {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{err}");
    err
}

/// Runs a command that must fail at run time (exit 1: a file, the disk, an output another run
/// holds) with a message holding `needle`; returns the standard error.
pub fn failed(cmd: &mut std::process::Command, needle: &str) -> String {
    exits_with(cmd, 1, needle)
}

fn exits_with(cmd: &mut std::process::Command, code: i32, needle: &str) -> String {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(code), "{cmd:?}: {err}");
    assert!(
        err.contains(needle),
        "{cmd:?}: message lacks {needle:?}: {err}"
    );
    err
}

/// Runs a command that must be refused as bad input: exit code 2 and a message holding
/// `needle` (shown with the arguments if not); returns the standard error.
pub fn refused(cmd: &mut std::process::Command, needle: &str) -> String {
    exits_with(cmd, 2, needle)
}
