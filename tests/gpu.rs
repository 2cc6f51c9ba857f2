//! The GPU path: WGSL layout and validation (no GPU needed), and the GPU engine held against the
//! f64 CPU reference: random instances over the whole parameter box, physics checks written once
//! and run on every backend, divergence isolation and batch splitting. On lavapipe in CI
//! (FRICTIONMAP_REQUIRE_GPU=1 makes a missing adapter a failure, not a skip).

mod common;

use common::{backends, gpu, metric, spec, Which};
use frictionmap::engine::batch::{
    build_batch, prepare, step_limits, InstanceSpec, StepChoice, Timing,
};
use frictionmap::engine::gpu::layout::{validate_shader, DispatchParams};
use frictionmap::explore::design::SplitMix64;
use frictionmap::model::coeffs::{gpu_coeff_offsets, GpuCoeffs};
use frictionmap::model::metrics::{CornerQuantity, FullCarSlot, Metric, Status};
use frictionmap::model::{Control, Demand, ModelKind, Modes, Road, Supply, Tyre};
use frictionmap::params::Param;
use std::mem::{offset_of, size_of};

/// (name, offset) of every member of a WGSL struct, and its size, from naga's layouter.
fn wgsl_layout(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let (handle, ty) = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no struct {name}"));
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => {
            let _ = handle;
            (
                members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect(),
                *span,
            )
        }
        _ => panic!("{name} is not a struct"),
    }
}

fn assert_layout(module: &naga::Module, wgsl: &str, rust: &[(&str, usize)], rust_size: usize) {
    let (members, size) = wgsl_layout(module, wgsl);
    let got: Vec<(&str, usize)> = members
        .iter()
        .map(|(n, o)| (n.as_str(), *o as usize))
        .collect();
    assert_eq!(got, rust, "member names and offsets of {wgsl}");
    assert_eq!(size as usize, rust_size, "size of {wgsl}");
}

/// The value of a `const NAME: u32` of a module.
fn wgsl_const(module: &naga::Module, name: &str) -> usize {
    let (_, c) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no const {name}"));
    match module.global_expressions[c.init] {
        naga::Expression::Literal(naga::Literal::U32(x)) => x as usize,
        ref e => panic!("{name}: {e:?}"),
    }
}

#[test]
fn every_model_module_validates_and_its_structs_match_their_rust_twins() {
    use frictionmap::engine::gpu::layout::{rings, state_words, sum_vec4s};
    macro_rules! offsets {
        ($ty:ty; $($f:ident),*) => { [$((stringify!($f), offset_of!($ty, $f))),*] };
    }
    for model in ModelKind::ALL.iter().copied() {
        let module =
            validate_shader(model).unwrap_or_else(|e| panic!("{} WGSL: {e}", model.name()));
        for entry in ["integrate", "init"] {
            assert!(
                module.entry_points.iter().any(|e| e.name == entry),
                "{}: entry point {entry}",
                model.name()
            );
        }
        assert_layout(
            &module,
            "Coeffs",
            &gpu_coeff_offsets(),
            size_of::<GpuCoeffs>(),
        );
        assert_layout(
            &module,
            "DispatchParams",
            &offsets!(DispatchParams; k0, n_steps, n_instances, ring_len, dt, row_width, one, _pad1),
            size_of::<DispatchParams>(),
        );
        // The model's partial sums hold its sums record, four slots per vec4.
        let (members, size) = wgsl_layout(&module, "Partial");
        assert_eq!(members.len(), sum_vec4s(model), "{}: Partial", model.name());
        assert_eq!(size as usize, 16 * sum_vec4s(model));
        assert_eq!(wgsl_const(&module, "N_SUM_VEC4"), sum_vec4s(model));
        assert_eq!(
            wgsl_const(&module, "STATE_WORDS"),
            state_words(model),
            "{}",
            model.name()
        );
        if model == ModelKind::FullCar {
            assert_eq!(
                wgsl_const(&module, "ALL_WHEELS"),
                frictionmap::model::coeffs::ALL_WHEELS as usize
            );
        }
        assert_eq!(
            wgsl_const(&module, "ROAD_WORDS"),
            frictionmap::engine::gpu::layout::road_words(model),
            "{}: ROAD_WORDS",
            model.name()
        );
        assert_eq!(
            wgsl_const(&module, "N_RINGS"),
            rings(model),
            "{}",
            model.name()
        );
    }
}

/// A random instance over the whole parameter box: every parameter uniform between its bounds,
/// log-uniform where the bounds span two decades or more, every model, control, road, supply
/// and demand. Two exceptions keep a 0.25 s metrics window meaningful: road and demand
/// frequencies are log-uniform in 4–200 Hz (a whole period must fit the window).
/// `unilateral`: draw the quarter car's tyre law too (else the linear tyre, with the draws of
/// the tests that set it aside unchanged).
fn random_instance(
    rng: &mut SplitMix64,
    full_car: bool,
    unilateral: bool,
    min_frequency: f64,
    laws: &[Control],
) -> InstanceSpec {
    let mut p = common::random_params(rng);
    if full_car {
        // The seven-DOF pool is the one its peak tolerance was measured on, without bump
        // stops: its body-corner peaks already drift by up to 1 % in f32 (see
        // FULL_CAR_PEAK_TOLERANCE), and a stop's impacts add to that (measured 1.9 % on a
        // corner's body_accel_min at 230 kN/m past 22 mm, its RMS within 7e-5). The seven-DOF
        // stops are held to the reference on a deterministic bump instead
        // (full_car_bump_stops_agree_with_the_reference).
        p[Param::BumpStopStiffness] = 0.0;
    }
    for f in [Param::RoadFrequency, Param::DemandFrequency] {
        p[f] = (min_frequency.ln() + rng.next_f64() * (200.0 / min_frequency).ln()).exp();
    }
    // return_pressure must stay below cracking_pressure.
    p[Param::ReturnPressure] = rng.next_f64() * 0.5 * p[Param::CrackingPressure].min(1e7);
    let pick = |rng: &mut SplitMix64, n: usize| (rng.next_f64() * n as f64) as usize % n;
    let model = if full_car {
        ModelKind::FullCar
    } else if rng.next_f64() < 0.7 {
        ModelKind::QuarterCar
    } else {
        ModelKind::HydraulicDrive
    };
    // The first draw is the two-law draw (passive or balance) the box was first measured with;
    // a longer list draws again, so the rest of each instance stays where it was.
    let first = pick(rng, 2);
    let control = match laws.len() {
        1 => laws[0],
        2 => laws[first],
        n => laws[pick(rng, n)],
    };
    let modes = Modes {
        model,
        control,
        road: Road::ALL[pick(rng, 4)],
        supply: Supply::ALL[pick(rng, 2)],
        demand: Demand::ALL[pick(rng, 2)],
        tyre: if unilateral {
            Tyre::ALL[pick(rng, 2)]
        } else {
            Tyre::Linear
        },
        // The smooth law: Karnopp's is held over the design box (tests/control_laws.rs).
        friction: frictionmap::model::FrictionLaw::Smooth,
        // A corner or all of them (coeffs::ALL_WHEELS).
        input_wheel: pick(rng, 5) as u8,
        friction_mask: pick(rng, 16) as u8,
        corner_laws: [None; 4],
    };
    InstanceSpec {
        case: String::new(),
        modes,
        params: p,
    }
}

/// GPU (f32) against CPU (f64): |gpu − cpu| ≤ RELATIVE_TOLERANCE·(|cpu| + floor/RELATIVE_TOLERANCE).
/// f32 carries 6e-8 relative error per operation; over the ≤ 1.25e5 RK4 steps of these runs
/// the state error grows to ~1e-4 relative, and the metric sums (reduced in f32 per dispatch of
/// ≤ 4096 steps, then merged) add ~1e-5: 0.5 % leaves a wide margin for the nonlinear cases.
const RELATIVE_TOLERANCE: f64 = 0.005;
/// The seven-DOF car's body-corner peaks: a peak is one sample of a signal that can carry a
/// lightly damped high-frequency mode (a wheel hop at a friction corner, which has no viscous
/// damper, while its friction is negligible). f32 rounding shifts that oscillation's phase a
/// little every step, so after 4·10⁴ steps the peak can move by a fraction of the oscillation's
/// amplitude while every RMS agrees. Examined on one instance: 0.56–0.75 % on a 4.6 m/s² peak
/// with the body acceleration RMS within 2e-5 and the road, tyre force and working space
/// within 2e-7 (parameter sensitivity ruled out: the f64 reference fed the GPU's f32-rounded
/// coefficients moves the peak by 7e-8). Over the 2 000 instances the worst peak is 0.95 %
/// (rear right, random road), the 99th percentile 5.6e-4. 1 % for these metrics, the 99th
/// percentile unchanged; a broad loss of precision still fails the percentile.
const FULL_CAR_PEAK_TOLERANCE: f64 = 0.01;
/// The seven-DOF car's signed body-corner extremes (body_accel_max_*, body_accel_min_*): the
/// same single samples, but of the smaller excursion too, which the phase drift above moves
/// further in relative terms. Measured over the same 2 000 instances: worst 1.93 % (rear left
/// minimum, −0.3128 against −0.3248 m/s², random road, no bump stop; its RMS within 7e-5), the
/// 99th percentile 5.3e-4. 2.5 % for these, the 99th percentile unchanged. Not examined beyond
/// that: an open question, like the peak's.
const FULL_CAR_EXTREME_TOLERANCE: f64 = 0.025;
/// The 99th percentile of the same relative differences: a quarter of the tolerance.
const P99_TOLERANCE: f64 = RELATIVE_TOLERANCE / 4.0;

/// Absolute floor for metrics that can be near zero, in units of a scale of the same instance.
fn absolute_floor(
    m: Metric,
    cpu: &frictionmap::engine::batch::InstanceResult,
    spec: &InstanceSpec,
    dt: f64,
) -> f64 {
    let p = &spec.params;
    let get = |m: Metric| cpu.metrics[m.index()].unwrap_or(0.0).abs();
    // Absolute floors far below anything that matters for ride comfort or travel: 1e-4 m/s² of
    // body acceleration and 10 nm of working space. They only bite where a suspension locked by
    // its residual friction moves by nanometres, below the f32 resolution of x₁ − x₂.
    // At the stiff corner (steps below 2e-6 s) the f32 rounding of the pressure states, with
    // the steep friction slope acting on it, leaves a few 1e-4 m/s² of noise on the extremes of
    // a nearly still body (measured: body_accel_min −8.05e-3 against −7.85e-3 m/s², peak
    // 0.046 m/s², B/V = 7e15 Pa/m³): 1e-3 m/s² there, as for the full car.
    // A suspension locked for its whole window (working space below 1 µm, as a large minimum
    // force of the skyhook and groundhook laws holds it) leaves the same noise on its extremes
    // (measured: a groundhook car's body_accel_min −8.59e-3 against −8.95e-3 m/s² at 0.78 µm).
    let locked = get(Metric::WorkingSpacePeak) < 1e-6;
    let accel_floor = if dt < 2e-6 || locked { 1e-3 } else { 1e-4 };
    const TRAVEL_FLOOR: f64 = 1e-8;
    match m {
        // Signed extremes cross zero: 1e-4 of the peak.
        Metric::BodyAccelRms
        | Metric::BodyAccelPeak
        | Metric::BodyAccelMax
        | Metric::BodyAccelMin
        | Metric::BodyAccelWkRms => 1e-4 * get(Metric::BodyAccelPeak) + accel_floor,
        // The weighted RMS's floor scaled by the instance's own VDV/RMS ratio (its window's
        // fourth root and crest).
        Metric::BodyAccelVdv => {
            (1e-4 * get(Metric::BodyAccelPeak) + accel_floor)
                * ratio(get(Metric::BodyAccelVdv), get(Metric::BodyAccelWkRms))
        }
        Metric::WorkingSpaceRms | Metric::WorkingSpacePeak => {
            1e-4 * get(Metric::WorkingSpacePeak) + TRAVEL_FLOOR
        }
        // Pressures: 1e-4 of the supply scale (the cracking pressure), i.e. f32 rounding of P_s.
        Metric::ActuatorPressureMean | Metric::ActuatorPressurePeak | Metric::PressureAmplitude => {
            1e-4 * p[Param::CrackingPressure]
        }
        Metric::PressureGain => {
            1e-4 * p[Param::CrackingPressure] / p[Param::DemandAmplitude].max(1e-30)
        }
        // The phase of a fundamental is defined to within its amplitude's noise: 0.05° plus the
        // angle the amplitude floor subtends.
        Metric::PressurePhaseDeg => {
            0.05 + (1e-4 * p[Param::CrackingPressure] / get(Metric::PressureAmplitude).max(1e-30))
                .min(180.0)
                .to_degrees()
        }
        // A switching sample can fall either side of x·ẋ = 0 in f32: 0.2 % of the window.
        // Where the car is still for much of the window (a locked suspension, under 1 µm of
        // travel, or the bump road, after which the car rings down to rest) the sign of x·ẋ is
        // resolved only while the motion exceeds f32's resolution of the state, and the
        // samples after that fall either way on the GPU: 10 % of the window there (5.4 %
        // measured at the stiff corner). Both floors fail a disagreement beyond them.
        _ if still_fraction(m, cpu, spec) => STILL_FLOOR,
        Metric::ControlActiveFraction => 2e-3,
        // A sample at the contact threshold (total tyre load = 0) can fall either side in
        // f32, as a switching sample can: 0.2 % of the window.
        Metric::TyreContactLossFraction => 2e-3,
        // Powers: the supply's pumped power scale P_c·Q_p times 1e-4.
        Metric::FrictionPowerMean | Metric::HydraulicPowerMean => {
            1e-4 * p[Param::CrackingPressure] * p[Param::PumpFlow]
        }
        // The ratio of two RMS values: the body's floor over the road's acceleration (a nearly
        // flat bump on a stiff corner leaves 1e-7 m/s² of body motion).
        Metric::Transmissibility => accel_floor / get(Metric::RoadAccelRms).max(1e-30),
        Metric::RoadAccelRms | Metric::RoadDisplacementRms | Metric::TyreForceRms => 0.0,
        _ => full_car_floor(m, cpu, spec),
    }
}

/// a / b, or 1 where b is 0 (a floor scaled by a ratio of the instance's own metrics).
fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        1.0
    }
}

/// control_active_fraction's floor where the car is still for much of its window.
const STILL_FLOOR: f64 = 0.1;

/// Whether a corner with this peak travel is still for much of the window.
fn still(spec: &InstanceSpec, working_space_peak: f64) -> bool {
    working_space_peak < 1e-6 || spec.modes.road == Road::Bump
}

/// Whether `m` is a control_active_fraction (of the quarter car or of a corner) of a car that
/// is still for much of its window: compared against [`STILL_FLOOR`], by its worst case only
/// (its disagreements are systematic there, not the rare outliers a percentile assumes).
fn still_fraction(
    m: Metric,
    cpu: &frictionmap::engine::batch::InstanceResult,
    spec: &InstanceSpec,
) -> bool {
    use frictionmap::model::metrics::{FullCarQuantity as Q, FullCarSlot};
    let get = |m: Metric| cpu.metrics[m.index()].unwrap_or(0.0).abs();
    match m.full_car_slot() {
        Some(FullCarSlot::Corner(Q::ControlActiveFraction, i)) => {
            still(spec, get(Metric::at_corner(Q::WorkingSpacePeak, i)))
        }
        _ => m == Metric::ControlActiveFraction && still(spec, get(Metric::WorkingSpacePeak)),
    }
}

/// The same floors for the full car's per-corner and body metrics.
fn full_car_floor(
    m: Metric,
    cpu: &frictionmap::engine::batch::InstanceResult,
    spec: &InstanceSpec,
) -> f64 {
    let p = &spec.params;
    use frictionmap::model::metrics::{FullCarQuantity as Q, FullCarSlot};
    // The quarter car's floors (absolute_floor), per corner, with the acceleration floor at
    // 1e-3 m/s² (0.1 mg, still far below what a ride-comfort figure resolves): the 38-state
    // f32 integration leaves a few 1e-4 m/s² of noise on the peaks of nearly still bodies.
    const ACCEL_FLOOR: f64 = 1e-3;
    const TRAVEL_FLOOR: f64 = 1e-8;
    let get = |m: Metric| cpu.metrics[m.index()].unwrap_or(0.0).abs();
    let peak_accel = (0..4)
        .map(|i| get(Metric::at_corner(Q::BodyAccelPeak, i)))
        .fold(0.0, f64::max);
    match m.full_car_slot() {
        Some(FullCarSlot::Corner(q, i)) => match q {
            Q::BodyAccelRms
            | Q::BodyAccelPeak
            | Q::BodyAccelMax
            | Q::BodyAccelMin
            | Q::BodyAccelWkRms => 1e-4 * peak_accel + ACCEL_FLOOR,
            Q::BodyAccelVdv => {
                (1e-4 * peak_accel + ACCEL_FLOOR)
                    * ratio(
                        get(Metric::at_corner(Q::BodyAccelVdv, i)),
                        get(Metric::at_corner(Q::BodyAccelWkRms, i)),
                    )
            }
            Q::WorkingSpaceRms | Q::WorkingSpacePeak => {
                1e-4 * get(Metric::at_corner(Q::WorkingSpacePeak, i)) + TRAVEL_FLOOR
            }
            // A wheel the road does not drive (input_wheel names another) moves by what the
            // body passes on, at the rigid rear axle by nanometres: its tyre force is k_t times
            // the travel floor plus 1e-4 of the largest tyre force (measured: 3.5e-8 N on the
            // CPU against 1.2e-7 N on the GPU at a rear wheel under a front-left bump).
            Q::TyreForceRms | Q::TyreLoadRatio => {
                let peak_tyre = (0..4)
                    .map(|j| get(Metric::at_corner(Q::TyreForceRms, j)))
                    .fold(0.0, f64::max);
                let force_floor = 1e-4 * peak_tyre + p[Param::TyreStiffness] * TRAVEL_FLOOR;
                if q == Q::TyreLoadRatio {
                    // Over the corner's static load, as the ratio itself is.
                    force_floor
                        * ratio(
                            get(Metric::at_corner(Q::TyreLoadRatio, i)),
                            get(Metric::at_corner(Q::TyreForceRms, i)),
                        )
                } else {
                    force_floor
                }
            }
            Q::Transmissibility => ACCEL_FLOOR / get(Metric::RoadAccelRms).max(1e-30),
            Q::ActuatorPressureMean | Q::ActuatorPressurePeak => 1e-4 * p[Param::CrackingPressure],
            Q::FrictionPowerMean | Q::HydraulicPowerMean => {
                1e-4 * p[Param::CrackingPressure] * p[Param::PumpFlow]
            }
            // As for the quarter car; elsewhere 1 % of the window: a nearly still corner
            // crosses x·ẋ = 0 many times, each movable by f32.
            Q::ControlActiveFraction if still_fraction(m, cpu, spec) => STILL_FLOOR,
            Q::ControlActiveFraction => 1e-2,
            // A sample at the contact threshold can fall either side in f32: 0.2 % of the
            // window, as for the quarter car.
            Q::TyreContactLossFraction => 2e-3,
        },
        // Body rates: 1e-4 of the largest corner acceleration (over a 1 m lever) and the floor.
        Some(FullCarSlot::Body(_)) => 1e-4 * peak_accel + ACCEL_FLOOR,
        None => 0.0,
    }
}

/// Draws `count` instances whose step limit lies in `dt_range`, runs them in groups of similar
/// stiffness on both backends, prints the worst and 99th-percentile differences per metric and
/// asserts them.
#[allow(clippy::too_many_arguments)]
fn check_parity(
    ctx: &'static frictionmap::engine::gpu::GpuContext,
    full_car: bool,
    unilateral: bool,
    laws: &[Control],
    count: usize,
    dt_range: std::ops::Range<f64>,
    timing: Timing,
    group: usize,
) {
    let mut rng = SplitMix64::new(if full_car { 7 } else { 2024 });
    let min_frequency = 1.0 / (timing.duration - timing.settle_time);
    let mut pool: Vec<InstanceSpec> = Vec::new();
    let mut drawn = 0;
    while pool.len() < count {
        let candidates: Vec<InstanceSpec> = (0..500)
            .map(|_| random_instance(&mut rng, full_car, unilateral, min_frequency, laws))
            .collect();
        drawn += candidates.len();
        let limits = step_limits(&candidates, &timing);
        pool.extend(
            candidates
                .into_iter()
                .zip(limits)
                .filter(|(_, l)| dt_range.contains(&l.dt_max))
                .map(|(s, _)| s),
        );
    }
    pool.truncate(count);
    eprintln!("kept {count} of {drawn} draws");
    let mut limits: Vec<(f64, InstanceSpec)> = step_limits(&pool, &timing)
        .into_iter()
        .map(|l| l.dt_max)
        .zip(pool)
        .collect();
    limits.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut diffs: Vec<Vec<(f64, String)>> = vec![Vec::new(); Metric::ALL.len()];
    let mut still_diffs: Vec<(f64, String)> = Vec::new();
    let mut status_mismatch = Vec::new();
    let mut compared = 0;
    for group in limits.chunks(group) {
        let instances: Vec<InstanceSpec> = group.iter().map(|(_, s)| s.clone()).collect();
        let batch = prepare(&instances, &timing).unwrap();
        let cpu = Which::Cpu.run(&batch);
        let gpu = Which::Gpu(ctx).run(&batch);
        for (i, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
            if (c.status == Status::Ok) != (g.status == Status::Ok) {
                status_mismatch.push((batch.dt, i, c.status, g.status));
                continue;
            }
            compared += 1;
            for &m in Metric::ALL {
                if let (Some(x), Some(y)) = (c.metrics[m.index()], g.metrics[m.index()]) {
                    let floor = absolute_floor(m, c, &instances[i], batch.dt);
                    let rel = (x - y).abs() / (x.abs() + floor / RELATIVE_TOLERANCE);
                    let what = format!(
                        "{:?} {:?} {:?} dt={:e} cpu={x:e} gpu={y:e}",
                        instances[i].modes.control,
                        instances[i].modes.model,
                        instances[i].modes.road,
                        batch.dt
                    );
                    if still_fraction(m, c, &instances[i]) {
                        still_diffs.push((rel, format!("{} {what}", m.name())));
                    } else {
                        diffs[m.index()].push((rel, what));
                    }
                }
            }
        }
    }
    let mut failures = Vec::new();
    for &m in Metric::ALL {
        let mut d = diffs[m.index()].clone();
        if d.is_empty() {
            continue;
        }
        d.sort_by(|a, b| a.0.total_cmp(&b.0));
        let p99 = d[(d.len() * 99 / 100).min(d.len() - 1)].0;
        let worst = &d[d.len() - 1];
        eprintln!(
            "{:<28} n = {:>4}  worst {:.2e}  p99 {:.2e}   worst at {}",
            m.name(),
            d.len(),
            worst.0,
            p99,
            worst.1
        );
        // The worst case within the tolerance, and 99 % of the instances within a quarter of
        // it: a broad loss of precision fails even where no single instance crosses the line.
        // A 99th percentile needs 100 values; below that the worst case is the test.
        let tolerance = match m.full_car_slot() {
            Some(FullCarSlot::Corner(CornerQuantity::BodyAccelPeak, _)) => FULL_CAR_PEAK_TOLERANCE,
            Some(FullCarSlot::Corner(
                CornerQuantity::BodyAccelMax | CornerQuantity::BodyAccelMin,
                _,
            )) => FULL_CAR_EXTREME_TOLERANCE,
            _ => RELATIVE_TOLERANCE,
        };
        if worst.0 > tolerance || (d.len() >= 100 && p99 > P99_TOLERANCE) {
            failures.push(m.name());
        }
    }
    if let Some(worst) = still_diffs.iter().max_by(|a, b| a.0.total_cmp(&b.0)) {
        eprintln!(
            "{:<28} n = {:>4}  worst {:.2e}   worst at {}",
            "control_active_fraction (still car)",
            still_diffs.len(),
            worst.0,
            worst.1
        );
        if worst.0 > RELATIVE_TOLERANCE {
            failures.push("control_active_fraction (still car)");
        }
    }
    eprintln!("{compared} instances compared; status mismatches: {status_mismatch:?}");
    assert!(
        status_mismatch.is_empty(),
        "status differs: {status_mismatch:?}"
    );
    assert!(
        failures.is_empty(),
        "metrics beyond {RELATIVE_TOLERANCE} relative (worst) or {P99_TOLERANCE} (99th percentile): {failures:?}"
    );
}

#[test]
fn gpu_agrees_with_the_cpu_reference_on_random_instances() {
    let Some(ctx) = gpu() else { return };
    // Instances whose step limit is below 2e-6 s (a third of the draws: stiff corners of the
    // box) would need over 1e5 steps each here; the next test takes them, each at its own dt.
    // Every law, the viscous references included.
    check_parity(
        ctx,
        false,
        true,
        Control::ALL,
        2000,
        2e-6..f64::INFINITY,
        Timing {
            step: StepChoice::Auto,
            duration: 0.5,
            settle_time: 0.25,
        },
        250,
    );
}

#[test]
fn gpu_agrees_with_the_cpu_reference_on_the_stiff_corner_of_the_box() {
    let Some(ctx) = gpu() else { return };
    // The instances the test above sets aside: step limits from the floor DT_MIN up to 2e-6 s
    // (stiff hydraulics: a large bulk modulus over a small volume, a steep friction slope).
    // Fewer of them, each alone at its own automatic dt, over 20 ms windows (road and demand
    // frequencies from 50 Hz, so that a whole period fits). The linear tyre: the unilateral
    // one's parity is held by the test above; at these steps a car thrown off the road by a
    // 0.5 m, 50 Hz sine has body-acceleration extremes at each landing that move by up to
    // 0.8 % in f32 (measured), which is a test of f32 at an impact, not of the model.
    // The passive car and the balance logic: at these steps a switching law's extremes move
    // further (measured: a hybrid car's body_accel_min on a bump at dt = 1.3e-7 s, −0.397
    // against −0.417 m/s², 9e-3 of the peak); its parity is held at ordinary steps above.
    check_parity(
        ctx,
        false,
        false,
        &[Control::Passive, Control::Balance],
        400,
        frictionmap::engine::stability::DT_MIN..2e-6,
        Timing {
            step: StepChoice::Auto,
            duration: 0.04,
            settle_time: 0.02,
        },
        1,
    );
}

#[test]
fn gpu_agrees_with_the_cpu_reference_on_random_full_cars() {
    let Some(ctx) = gpu() else { return };
    // The seven-DOF car: every parameter over the box, random friction-damper corners and
    // driven wheel, every road; 0.1 s windows keep the 38-state CPU reference quick.
    // The balance logic at the friction corners. With the switching laws the seven-DOF car at
    // the box's corners parts between f32 and f64 by up to 3× on its body accelerations
    // (measured: skyhook on a bump, groundhook on a 5e-6 s sine): on–off laws on four coupled
    // corners with extreme gains turn it into a chaotic oscillator. At ordinary hardware every
    // law agrees (tests/control_laws.rs, seven-DOF car over a moderate box).
    check_parity(
        ctx,
        true,
        false,
        &[Control::Balance],
        2000,
        5e-6..f64::INFINITY,
        Timing {
            step: StepChoice::Auto,
            duration: 0.2,
            settle_time: 0.1,
        },
        250,
    );
}

#[test]
fn physics_holds_on_every_backend() {
    for backend in backends() {
        // Passive transmissibility against the exact transfer function at three frequencies.
        let modes = Modes::quarter_car(Control::Passive, Road::Sine);
        let freqs = [0.8, 3.0, 12.0];
        let instances: Vec<InstanceSpec> = freqs
            .iter()
            .map(|&f| spec(modes, &[(Param::RoadFrequency, f)]))
            .collect();
        let batch = prepare(&instances, &common::timing(8.0, 4.0)).unwrap();
        let r = backend.run(&batch);
        for (f, r) in freqs.iter().zip(&r) {
            let e = common::passive_transfer(&common::params(&[]), *f);
            let got = metric(r, Metric::Transmissibility);
            assert!(
                (got - e).abs() / e < 0.002,
                "{}: {f} Hz: {got} vs {e}",
                backend.name()
            );
        }
        // The drive's bandwidth (Fig. 9) and the friction damper's advantage at 2 Hz (§6).
        let drive = Modes::hydraulic_drive(Demand::Pressure);
        let fd = Modes::quarter_car(Control::Balance, Road::Sine);
        let instances = vec![
            spec(drive, &[(Param::DemandFrequency, 20.0)]),
            spec(
                fd,
                &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, 2.0)],
            ),
            spec(modes, &[(Param::RoadFrequency, 2.0)]),
        ];
        let r = backend.run(&prepare(&instances, &common::timing(6.0, 3.0)).unwrap());
        let gain = metric(&r[0], Metric::PressureGain);
        assert!(
            (0.62..=0.78).contains(&gain),
            "{}: gain at 20 Hz {gain}",
            backend.name()
        );
        let (semi, passive) = (
            metric(&r[1], Metric::BodyAccelRms),
            metric(&r[2], Metric::BodyAccelRms),
        );
        assert!(
            semi < passive,
            "{}: {semi} vs {passive} m/s² at 2 Hz",
            backend.name()
        );
    }
}

/// Where the relief valve holds P_A still (a demand past the cracking pressure), the drive does
/// not respond and the phase of its fundamental is undefined: an empty cell on every backend
/// (the f64 reference's sums are exactly 0 there and gave 0°; the GPU's f32 sums leave a
/// fundamental of up to 1e-2 Pa and gave any angle up to 180°). A drive that responds keeps
/// its phase, the same on both.
#[test]
fn the_phase_of_a_drive_that_does_not_respond_is_empty_on_every_backend() {
    let drive = Modes::hydraulic_drive(Demand::Pressure);
    let mut instances = Vec::new();
    // The largest spurious fundamental measured on the GPU is at 0.5 Hz with a 1 m³ hose.
    for f in [0.5, 3.0, 37.0, 300.0, 2000.0] {
        for hose in [1e-3, 1.0] {
            for amplitude in [2e4, 2e5] {
                instances.push(spec(
                    drive,
                    &[
                        (Param::DemandMean, 80e5),
                        (Param::DemandAmplitude, amplitude),
                        (Param::DemandFrequency, f),
                        (Param::HoseVolume, hose),
                    ],
                ));
            }
        }
    }
    let saturated = instances.len();
    instances.push(spec(drive, &[(Param::DemandFrequency, 20.0)]));
    let batch = prepare(&instances, &common::timing(3.0, 1.0)).unwrap();
    let mut phases = Vec::new();
    for backend in backends() {
        let r = backend.run(&batch);
        for (i, r) in r[..saturated].iter().enumerate() {
            let p = &instances[i].params;
            assert_eq!(r.status, Status::Ok, "{}: {i}", backend.name());
            let gain = metric(r, Metric::PressureGain);
            // The reference shows the valve holds P_A still: no response at all.
            if let Which::Cpu = backend {
                assert!(gain < 1e-12, "cpu: {i}: gain {gain}");
            }
            assert_eq!(
                r.metrics[Metric::PressurePhaseDeg.index()],
                None,
                "{}: no response at {} Hz, hose {} m³, demand ± {} Pa (gain {gain:e})",
                backend.name(),
                p[Param::DemandFrequency],
                p[Param::HoseVolume],
                p[Param::DemandAmplitude]
            );
        }
        let phase = metric(&r[saturated], Metric::PressurePhaseDeg);
        assert!(
            (-90.0..-10.0).contains(&phase),
            "{}: phase at 20 Hz {phase}",
            backend.name()
        );
        phases.push(phase);
    }
    assert!(
        phases.iter().all(|p| (p - phases[0]).abs() < 0.1),
        "{phases:?}"
    );
}

#[test]
fn a_diverged_instance_is_frozen_and_never_disturbs_its_neighbours() {
    let fd = Modes::quarter_car(Control::Balance, Road::Sine);
    let good = |f: f64| spec(fd, &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, f)]);
    // Air-free oil in a tiny chamber: |λ| ≈ 1e7 1/s, far beyond RK4's limit at dt = 1e-4 s.
    let bad = spec(
        fd,
        &[
            (Param::BulkModulus, 2.0e9),
            (Param::ActuatorVolume, 1e-6),
            (Param::RoadFrequency, 2.0),
        ],
    );
    let timing = common::timing(1.0, 0.5);
    let with_bad = build_batch(&[good(2.0), bad, good(3.0)], &timing, 1e-4).unwrap();
    let without = build_batch(&[good(2.0), good(3.0)], &timing, 1e-4).unwrap();
    for backend in backends() {
        let r = backend.run(&with_bad);
        let clean = backend.run(&without);
        assert_eq!(r[0].status, Status::Ok, "{}", backend.name());
        assert!(
            matches!(r[1].status, Status::Diverged { .. }),
            "{}: {:?}",
            backend.name(),
            r[1].status
        );
        assert!(
            r[1].metrics.iter().all(|m| m.is_none()),
            "a diverged instance has empty metrics"
        );
        assert_eq!(r[2].status, Status::Ok);
        assert_eq!(
            r[0].metrics,
            clean[0].metrics,
            "{}: neighbour before",
            backend.name()
        );
        assert_eq!(
            r[2].metrics,
            clean[1].metrics,
            "{}: neighbour after",
            backend.name()
        );
    }
}

#[test]
fn split_batches_give_the_same_results() {
    let Some(ctx) = gpu() else { return };
    let modes = Modes::quarter_car(Control::Balance, Road::Random);
    let instances: Vec<InstanceSpec> = (0..20)
        .map(|i| {
            spec(
                modes,
                &[
                    (Param::DampingRatio, 0.0),
                    (Param::RoadSeed, i as f64),
                    (Param::Mu, 0.2 + 0.02 * i as f64),
                ],
            )
        })
        .collect();
    let batch = prepare(&instances, &common::timing(0.6, 0.2)).unwrap();
    let whole = frictionmap::engine::gpu::runner::run_batch(ctx, &batch, &|_| {}).unwrap();
    let split =
        frictionmap::engine::gpu::runner::run_batch_in_chunks(ctx, &batch, 7, None, &|_| {})
            .unwrap();
    assert_eq!(whole, split);
    assert!(whole.iter().all(|r| r.status == Status::Ok));
}

/// A random road's generator crosses at most one grid interval per step where dt ≤ h, and one
/// advance per step serves both stages (stage_samples in road.wgsl); where an instance of the
/// pipeline's group steps up to 2h, two may. Both give the same samples: instances with dt ≤ h
/// run alone (one advance) and beside one with dt = 1.6 h (two) are bit for bit the same, and
/// the fast one agrees with the CPU reference, on the quarter car and the seven-DOF car's four
/// tracks (at 50 m/s the rear ones, lagged by 0.05 s, start inside the 0.12 s run, so both
/// paths also take the lagged tracks from before t = 0 onto the road).
#[test]
fn random_roads_crossing_one_or_two_grid_intervals_per_step_agree() {
    let Some(ctx) = gpu() else { return };
    let dt = 5e-5;
    let t = Timing {
        step: StepChoice::Fixed(dt),
        duration: 0.12,
        settle_time: 0.02,
    };
    // h = 1/(32 f_c): 1000 Hz gives dt/h = 1.6; 600 Hz 0.96; 25 Hz 0.04.
    for modes in [
        Modes::quarter_car(Control::Balance, Road::Random),
        Modes {
            model: ModelKind::FullCar,
            friction_mask: 0b0101,
            input_wheel: frictionmap::model::coeffs::ALL_WHEELS,
            ..Modes::quarter_car(Control::Balance, Road::Random)
        },
    ] {
        let at = |cutoff: f64| {
            spec(
                modes,
                &[
                    (Param::DampingRatio, 0.0),
                    (Param::RoadCutoff, cutoff),
                    (Param::RoadRms, 0.002),
                    (Param::VehicleSpeed, 50.0),
                ],
            )
        };
        let slow = [at(25.0), at(600.0)];
        let mixed = [at(25.0), at(600.0), at(1000.0)];
        let run = |instances: &[InstanceSpec]| {
            let batch = build_batch(instances, &t, dt).unwrap();
            let rates: Vec<u32> = batch.coeffs.iter().map(|c| c.road_grid_int).collect();
            let gpu = frictionmap::engine::gpu::runner::run_batch(ctx, &batch, &|_| {}).unwrap();
            (batch, rates, gpu)
        };
        let (_, slow_rates, alone) = run(&slow);
        let (batch, mixed_rates, together) = run(&mixed);
        assert_eq!(
            slow_rates,
            [0, 0],
            "{modes:?}: both step under one interval"
        );
        assert_eq!(mixed_rates[2], 1, "{modes:?}: 1.6 intervals per step");
        assert_eq!(alone[..], together[..2], "{modes:?}");
        assert!(together.iter().all(|r| r.status == Status::Ok), "{modes:?}");
        let cpu = frictionmap::engine::reference::run_batch(&batch, &|_| {});
        let (c, g) = (&cpu[2], &together[2]);
        let mut compared = 0;
        for &m in Metric::ALL {
            if let (Some(x), Some(y)) = (c.metrics[m.index()], g.metrics[m.index()]) {
                let floor = absolute_floor(m, c, &mixed[2], dt);
                assert!(
                    (x - y).abs() <= RELATIVE_TOLERANCE * (x.abs() + floor),
                    "{modes:?} {}: cpu {x:e}, gpu {y:e}",
                    m.name()
                );
                compared += 1;
            }
        }
        assert!(compared > 10, "{modes:?}: {compared} metrics");
    }
}

/// Every variant of every mode enum has its WGSL constant in every model's module, valued by its
/// discriminant (the constants are generated from the enums; this catches a missing prefix or
/// name and a module assembled without them).
#[test]
fn every_mode_variant_has_its_wgsl_constant() {
    let mut expected: Vec<(String, u32)> = Vec::new();
    let mut add = |prefix: &str, name: &str, value: u32| {
        expected.push((format!("{prefix}_{}", name.to_uppercase()), value));
    };
    for &v in ModelKind::ALL {
        add("MODEL", v.name(), v as u32);
    }
    for &v in Control::ALL {
        add("CONTROL", v.name(), v as u32);
    }
    for &v in Road::ALL {
        add("ROAD", v.name(), v as u32);
    }
    for &v in Supply::ALL {
        add("SUPPLY", v.name(), v as u32);
    }
    for &v in Demand::ALL {
        add("DEMAND", v.name(), v as u32);
    }
    for &v in Tyre::ALL {
        add("TYRE", v.name(), v as u32);
    }
    // The ones the shaders test, spelt out, so a change of naming scheme fails here too.
    for name in [
        "CONTROL_BALANCE",
        "ROAD_SINE",
        "ROAD_BUMP",
        "ROAD_RANDOM",
        "ROAD_ISO8608",
        "SUPPLY_PHYSICAL",
        "TYRE_UNILATERAL",
        "DEMAND_PRESSURE",
    ] {
        assert!(expected.iter().any(|(n, _)| n == name), "{name}");
    }
    for model in ModelKind::ALL.iter().copied() {
        let module = validate_shader(model).unwrap_or_else(|e| panic!("{}: {e}", model.name()));
        for (name, value) in &expected {
            assert_eq!(
                wgsl_const(&module, name),
                *value as usize,
                "{}: WGSL const {name}",
                model.name()
            );
        }
    }
}

#[test]
fn full_car_module_constants_match_rust() {
    let module = validate_shader(ModelKind::FullCar).expect("full-car WGSL validates");
    use frictionmap::model::vehicle as v;
    let expected: &[(&str, usize)] = &[
        ("STATE_WORDS", v::N_FULL_STATES),
        ("QD0", v::QD0),
        ("HYD0", v::HYD0),
        ("V_INV_MASS", v::INV_MASS),
        ("V_CORNER_X", v::CORNER_X),
        ("V_CORNER_Y", v::CORNER_Y),
        ("V_AXLE_HALF_TRACK", v::AXLE_HALF_TRACK),
        ("V_SPRING", v::SPRING),
        ("V_DAMPER", v::DAMPER),
        ("V_TYRE_STIFFNESS", v::TYRE_STIFFNESS),
        ("V_TYRE_DAMPING", v::TYRE_DAMPING),
        ("V_STATIC_LOAD", v::STATIC_LOAD),
        ("VEHICLE_STRIDE", v::VEHICLE_STRIDE),
        ("N_SUM_VEC4", v::FULL_SUMS_LEN / 4),
    ];
    for (name, value) in expected {
        assert_eq!(wgsl_const(&module, name), *value, "WGSL const {name}");
    }
}

/// A GPU result depends on its instance alone: the same instance run alone and at position
/// 54 321 of a batch of 100 000 others (so with other chunking and steps per dispatch: one
/// dispatch alone, five of 256 steps inside, each reloading the random road's generator and
/// recomputing the sine road's first sine) gives bit-identical metrics, on a random and a sine
/// road.
#[test]
fn one_instance_alone_and_inside_a_batch_of_100_000_is_bit_identical() {
    let Some(ctx) = gpu() else { return };
    for road in [Road::Random, Road::Sine] {
        one_instance_alone_and_inside_a_batch_of_100_000(ctx, road);
    }
}

fn one_instance_alone_and_inside_a_batch_of_100_000(
    ctx: &frictionmap::engine::gpu::GpuContext,
    road: Road,
) {
    // One target a control law (every law, the passive car included), each alone and at its
    // own place inside a batch of 100 000 that mixes every law.
    let laws = Control::ALL;
    let target = |law: Control| {
        spec(
            Modes::quarter_car(law, road),
            &[
                (Param::DampingRatio, 0.0),
                (Param::RoadSeed, 3.0),
                (Param::Mu, 0.35),
                // 25 Hz: the sine road's window of 0.05 s holds whole periods.
                (Param::RoadFrequency, 25.0),
                (Param::MinimumNormalForce, 40.0),
            ],
        )
    };
    let t = Timing {
        step: StepChoice::Fixed(5e-5),
        duration: 0.06,
        settle_time: 0.01,
    };
    let n = 100_000;
    let place = |k: usize| 54_321 + 7 * k;
    let many: Vec<InstanceSpec> = (0..n)
        .map(|i| match (0..laws.len()).find(|&k| place(k) == i) {
            Some(k) => target(laws[k]),
            None => spec(
                Modes::quarter_car(laws[i % laws.len()], road),
                &[
                    (Param::DampingRatio, 0.0),
                    (Param::RoadSeed, (i % 97) as f64),
                    (Param::Mu, 0.1 + 0.5 * (i as f64 / n as f64)),
                    (Param::RoadFrequency, 25.0),
                ],
            ),
        })
        .collect();
    let batch = build_batch(&many, &t, 5e-5).unwrap();
    let inside = frictionmap::engine::gpu::runner::run_batch(ctx, &batch, &|_| {}).unwrap();
    for (k, &law) in laws.iter().enumerate() {
        let alone = build_batch(&[target(law)], &t, 5e-5).unwrap();
        let alone = frictionmap::engine::gpu::runner::run_batch(ctx, &alone, &|_| {}).unwrap();
        assert_eq!(alone[0].status, Status::Ok, "{law:?}");
        for m in Metric::ALL {
            let (a, b) = (
                alone[0].metrics[m.index()],
                inside[place(k)].metrics[m.index()],
            );
            assert_eq!(
                a.map(f64::to_bits),
                b.map(f64::to_bits),
                "{road:?} {law:?} {}: alone {a:?}, inside {b:?}",
                m.name()
            );
        }
    }
}

/// A long run loses no resolution on the GPU: 1 000 s of a 2.5 Hz sine at dt = 2e-5 s
/// (5·10⁷ steps, past 2²⁴ where an f32 step count or sum would fail) agrees with the f64
/// reference within 1e-4 relative on the RMS metrics, as short runs do.
#[test]
fn a_1000_second_run_agrees_with_the_cpu_as_closely_as_a_short_one() {
    let Some(ctx) = gpu() else { return };
    let modes = Modes::quarter_car(Control::Balance, Road::Sine);
    let instances: Vec<InstanceSpec> = [1.4, 2.5, 4.0]
        .iter()
        .map(|&f| {
            spec(
                modes,
                &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, f)],
            )
        })
        .collect();
    let t = Timing {
        step: StepChoice::Fixed(2e-5),
        duration: 1000.0,
        settle_time: 10.0,
    };
    let batch = build_batch(&instances, &t, 2e-5).unwrap();
    let cpu = frictionmap::engine::reference::run_batch(&batch, &|_| {});
    let gpu = frictionmap::engine::gpu::runner::run_batch(ctx, &batch, &|_| {}).unwrap();
    for (i, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
        for m in [
            Metric::BodyAccelRms,
            Metric::WorkingSpaceRms,
            Metric::TyreForceRms,
            Metric::FrictionPowerMean,
            Metric::ActuatorPressureMean,
        ] {
            let (x, y) = (metric(c, m), metric(g, m));
            let rel = (x - y).abs() / x.abs();
            eprintln!(
                "1000 s, instance {i}: {} cpu {x:.6e} gpu {y:.6e} rel {rel:.2e}",
                m.name()
            );
            assert!(rel <= 1e-4, "{}: cpu {x}, gpu {y}, rel {rel:.2e}", m.name());
        }
    }
}

/// Every specialisation a scenario can reach compiles: for every model, every combination of
/// the modes its pipelines are keyed on, and (full specialisation) every corner layout and
/// driven wheel of the full car, the composed module parses and validates with naga. No GPU
/// needed.
#[test]
fn every_reachable_specialisation_validates() {
    use frictionmap::engine::gpu::layout::{
        specialise_fn, specialised_source, validate_source, Specialisation,
    };
    let mut checked = 0;
    for model in ModelKind::ALL.iter().copied() {
        for control in Control::ALL {
            for road in Road::ALL {
                for supply in Supply::ALL {
                    for (demand, tyre) in Demand::ALL
                        .iter()
                        .flat_map(|d| Tyre::ALL.iter().map(move |t| (d, *t)))
                    {
                        for wheel in 0..=frictionmap::model::coeffs::ALL_WHEELS {
                            for mask in 0..16u8 {
                                // The corners matter to the full car alone, the tyre to the
                                // quarter car.
                                if model != ModelKind::FullCar && (wheel > 0 || mask > 0) {
                                    continue;
                                }
                                if model != ModelKind::QuarterCar && tyre != Tyre::Linear {
                                    continue;
                                }
                                // Karnopp's law where it applies: a quarter car's friction
                                // damper.
                                let karnopp =
                                    model == ModelKind::QuarterCar && control.has_friction_damper();
                                for &friction in &frictionmap::model::FrictionLaw::ALL
                                    [..if karnopp { 2 } else { 1 }]
                                {
                                    let modes = Modes {
                                        model,
                                        control: *control,
                                        road: *road,
                                        supply: *supply,
                                        demand: *demand,
                                        tyre,
                                        friction,
                                        input_wheel: wheel,
                                        friction_mask: mask,
                                        corner_laws: [None; 4],
                                    };
                                    let batch = build_batch(
                                        &[spec(modes, &[])],
                                        &Timing {
                                            step: StepChoice::Auto,
                                            duration: 1.0,
                                            settle_time: 0.5,
                                        },
                                        2e-5,
                                    )
                                    .unwrap();
                                    let gpu: Vec<GpuCoeffs> =
                                        batch.coeffs.iter().map(|c| c.to_gpu()).collect();
                                    let data: Vec<f32> =
                                        batch.data.iter().map(|&v| v as f32).collect();
                                    let hows: &[Specialisation] = if wheel == 0 && mask < 2 {
                                        &[Specialisation::Modes, Specialisation::Full]
                                    } else {
                                        &[Specialisation::Full]
                                    };
                                    for &how in hows {
                                        let source = specialised_source(
                                            model,
                                            &specialise_fn(model, &gpu, &data, batch.data_len, how),
                                        );
                                        validate_source(&source)
                                            .unwrap_or_else(|e| panic!("{modes:?} {how:?}: {e}"));
                                        checked += 1;
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    eprintln!("{checked} specialised modules validate");
    assert!(checked > 1000);
}

/// A specialised pipeline is an optimisation, never another model: the same random batch run
/// with the generic pipelines, with pipelines specialised to the modes and with pipelines
/// specialised to everything the batch shares gives the same status everywhere and metrics
/// within 1e-5 relative (f32 rounding of constants folded at compile time: the compiler may
/// form a reciprocal once where the generic code divides).
#[test]
fn specialised_and_generic_pipelines_agree() {
    use frictionmap::engine::gpu::layout::Specialisation;
    use frictionmap::engine::gpu::runner::run_batch_specialised;
    let Some(ctx) = gpu() else { return };
    let mut rng = SplitMix64::new(77);
    let t = Timing {
        step: StepChoice::Auto,
        duration: 0.3,
        settle_time: 0.15,
    };
    // Groups sharing everything but two parameters, as a map's batch does, in every mode.
    let mut worst = (0.0f64, String::new());
    let mut compared = 0;
    for full_car in [false, true] {
        for _ in 0..6 {
            // Every law the car takes (the seven-DOF car: the friction laws).
            let laws: Vec<Control> = Control::ALL
                .iter()
                .copied()
                .filter(|c| !full_car || c.has_friction_damper())
                .collect();
            let base = random_instance(&mut rng, full_car, false, 1.0 / 0.15, &laws);
            let mut group = Vec::new();
            for k in 0..64 {
                let mut s = base.clone();
                s.params[Param::Mu] *= 0.6 + 0.8 * (k as f64 / 63.0);
                s.params[Param::B] *= 0.5 + (k % 8) as f64 / 8.0;
                group.push(s);
            }
            let Ok(batch) = prepare(&group, &t) else {
                continue;
            };
            if batch.dt < 2e-6 {
                continue;
            }
            let run = |how| run_batch_specialised(ctx, &batch, Some(how), &|_| {}).unwrap();
            let generic = run(Specialisation::Generic);
            for how in [Specialisation::Modes, Specialisation::Full] {
                let other = run(how);
                for (i, (g, o)) in generic.iter().zip(&other).enumerate() {
                    assert_eq!(g.status, o.status, "{how:?} #{i} {:?}", base.modes);
                    for &m in Metric::ALL {
                        if let (Some(x), Some(y)) = (g.metrics[m.index()], o.metrics[m.index()]) {
                            let floor = absolute_floor(m, g, &group[i], batch.dt);
                            let rel = (x - y).abs() / (x.abs() + floor);
                            if rel > worst.0 {
                                worst = (
                                    rel,
                                    format!("{how:?} {} {:?} {x:e} {y:e}", m.name(), base.modes),
                                );
                            }
                            compared += 1;
                        }
                    }
                }
            }
        }
    }
    eprintln!(
        "{compared} metric values compared; largest difference {:.2e} ({})",
        worst.0, worst.1
    );
    assert!(compared > 1000);
    assert!(
        worst.0 <= 1e-5,
        "specialised and generic differ by {:.2e}: {}",
        worst.0,
        worst.1
    );
}

/// Bump stops engaged hard on a deterministic bump (no random road, so no chaos from the road):
/// the quarter car and the seven-DOF car with stops at every corner, friction dampers at the
/// rear, on the GPU against the reference. RMS values within RELATIVE_TOLERANCE; peaks within
/// FULL_CAR_PEAK_TOLERANCE (one sample each, see there).
#[test]
fn full_car_bump_stops_agree_with_the_reference() {
    let Some(ctx) = gpu() else { return };
    let stops = [
        (Param::BumpStopStiffness, 5e5),
        (Param::BumpStopClearance, 0.02),
        (Param::BumpHeight, 0.08),
        (Param::BumpFrequency, 4.0),
        (Param::VehicleSpeed, 10.0),
    ];
    let instances = vec![
        spec(Modes::quarter_car(Control::Balance, Road::Bump), &stops),
        spec(Modes::quarter_car(Control::Passive, Road::Bump), &stops),
        spec(
            Modes::full_car(Road::Bump, frictionmap::model::coeffs::ALL_WHEELS, 0b1100),
            &stops,
        ),
    ];
    let t = common::timing(2.0, 0.5);
    let batch = prepare(&instances, &t).unwrap();
    let cpu = Which::Cpu.run(&batch);
    let gpu = Which::Gpu(ctx).run(&batch);
    let mut engaged = 0;
    for (i, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
        assert_eq!(c.status, Status::Ok, "instance {i}");
        assert_eq!(g.status, Status::Ok, "instance {i}");
        let names: Vec<&str> = if i < 2 {
            vec![
                "body_accel_rms",
                "working_space_rms",
                "working_space_peak",
                "body_accel_peak",
            ]
        } else {
            vec![
                "body_accel_rms_rr",
                "working_space_rms_rr",
                "working_space_peak_rr",
                "working_space_peak_fl",
                "body_accel_peak_rr",
                "bounce_accel_rms",
            ]
        };
        for name in names {
            let m = Metric::from_name(name).unwrap();
            let (x, y) = (metric(c, m), metric(g, m));
            if name.starts_with("working_space_peak") && x > 0.02 {
                engaged += 1;
            }
            let tolerance = if name.contains("peak") {
                FULL_CAR_PEAK_TOLERANCE
            } else {
                RELATIVE_TOLERANCE
            };
            assert!(
                (x - y).abs() <= tolerance * x.abs(),
                "instance {i} {name}: cpu {x:e} gpu {y:e}"
            );
        }
    }
    assert!(
        engaged >= 3,
        "the stops should be reached ({engaged} peaks past them)"
    );
}

/// The value of a constant expression of a module (an f32 literal, a named constant or a
/// negation of one), in a function's arena or the module's.
fn const_f32(
    module: &naga::Module,
    arena: &naga::Arena<naga::Expression>,
    h: naga::Handle<naga::Expression>,
) -> Option<f32> {
    match arena[h] {
        naga::Expression::Literal(naga::Literal::F32(v)) => Some(v),
        naga::Expression::Constant(c) => {
            const_f32(module, &module.global_expressions, module.constants[c].init)
        }
        naga::Expression::Unary {
            op: naga::UnaryOperator::Negate,
            expr,
        } => const_f32(module, arena, expr).map(|v| -v),
        _ => None,
    }
}

/// WGSL bounds the error of sin and cos only in [−π, π] and does not bound tanh for large
/// arguments, so every sin, cos and tanh of every model's module takes its argument straight
/// from a clamp to ±PI_INSIDE (the largest f32 below π) or ±SGN_EPS_SATURATION (20, where tanh
/// is already ±1 in f32). Read from naga's IR, so no GPU is needed and no call can slip past;
/// it fails for an unclamped call such as the old `tanh(v * c.inv_v_eps)`.
#[test]
fn every_sin_cos_and_tanh_takes_a_clamped_argument() {
    use frictionmap::model::friction::SGN_EPS_SATURATION;
    use frictionmap::numerics::phase::PI_INSIDE_F32;
    use naga::{Expression, MathFunction};
    for model in ModelKind::ALL.iter().copied() {
        let module = validate_shader(model).unwrap_or_else(|e| panic!("{}: {e}", model.name()));
        let functions = module
            .functions
            .iter()
            .map(|(_, f)| f)
            .chain(module.entry_points.iter().map(|e| &e.function));
        let mut seen = [0usize; 3];
        for f in functions {
            let fname = f.name.clone().unwrap_or_default();
            for (_, e) in f.expressions.iter() {
                let Expression::Math { fun, arg, .. } = *e else {
                    continue;
                };
                let (bound, slot) = match fun {
                    MathFunction::Sin => (PI_INSIDE_F32, 0),
                    MathFunction::Cos => (PI_INSIDE_F32, 1),
                    MathFunction::Tanh => (SGN_EPS_SATURATION as f32, 2),
                    _ => continue,
                };
                seen[slot] += 1;
                let Expression::Math {
                    fun: MathFunction::Clamp,
                    arg1: Some(lo),
                    arg2: Some(hi),
                    ..
                } = f.expressions[arg]
                else {
                    panic!(
                        "{}: {fun:?} in {fname} takes an unclamped argument",
                        model.name()
                    );
                };
                let lo = const_f32(&module, &f.expressions, lo);
                let hi = const_f32(&module, &f.expressions, hi);
                assert_eq!(
                    (lo, hi),
                    (Some(-bound), Some(bound)),
                    "{}: the clamp of {fun:?} in {fname}",
                    model.name()
                );
            }
        }
        // Every module reads the sine of a phase and draws Box–Muller normals; the cars have
        // friction.
        assert!(seen[0] > 0 && seen[1] > 0, "{}: {seen:?}", model.name());
        if model != ModelKind::HydraulicDrive {
            assert!(seen[2] > 0, "{}: no tanh seen", model.name());
        }
    }
}

/// Runs the quarter car module's functions on the GPU, one case per invocation: each case is
/// (kind, a, b, c, d) and gives two words (WGSL in `probe` below). `c` is the record the
/// functions read.
fn run_probe(
    ctx: &frictionmap::engine::gpu::GpuContext,
    c: &GpuCoeffs,
    cases: &[[u32; 5]],
) -> Vec<[u32; 2]> {
    use wgpu::util::DeviceExt;
    const PROBE: &str = r#"
@group(0) @binding(7) var<storage, read> probe_cases: array<vec4<u32>>;
@group(0) @binding(8) var<storage, read_write> probe_out: array<vec2<u32>>;

@compute @workgroup_size(1)
fn probe(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let kind = probe_cases[2u * i].x;
    let a = probe_cases[2u * i + 1u];
    let c = coeffs[0];
    var r = vec2<u32>(0u);
    switch kind {
        case 0u: { r = phase_word(a.x, a.y, a.z, bitcast<f32>(a.w)); }
        case 1u: { r.x = bitcast<u32>(phase_cycles(a.xy)); }
        case 2u: {
            r = vec2<u32>(bitcast<u32>(sin_turns(bitcast<f32>(a.x))), bitcast<u32>(cos_turns(bitcast<f32>(a.x))));
        }
        case 3u: { r.x = bitcast<u32>(white_noise(a.x, a.y, a.z)); }
        case 4u: { r.x = bitcast<u32>(sgn_eps(c, bitcast<f32>(a.x))); }
        case 5u: { r = bitcast<vec2<u32>>(road_input(c, a.x, bitcast<f32>(a.y), vec3<f32>(0.0))); }
        default: {}
    }
    probe_out[i] = r;
}
"#;
    let source = frictionmap::engine::gpu::layout::shader_source(ModelKind::QuarterCar) + PROBE;
    frictionmap::engine::gpu::layout::validate_source(&source).expect("probe module validates");
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("probe"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("probe"),
        layout: None,
        module: &module,
        entry_point: Some("probe"),
        compilation_options: Default::default(),
        cache: None,
    });
    let words: Vec<u32> = cases
        .iter()
        .flat_map(|k| [k[0], 0, 0, 0, k[1], k[2], k[3], k[4]])
        .collect();
    let storage = |label, contents: &[u8]| {
        device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents,
            usage: wgpu::BufferUsages::STORAGE,
        })
    };
    let coeffs = storage("coeffs", bytemuck::bytes_of(c));
    let input = storage("cases", bytemuck::cast_slice(&words));
    let size = (cases.len() * 8) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("out"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("staging"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: coeffs.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 7,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 8,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(cases.len() as u32, 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &staging, 0, size);
    ctx.queue.submit([encoder.finish()]);
    let slice = staging.slice(..);
    let (tx, rx) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    rx.recv().expect("map").expect("map");
    let view = slice.get_mapped_range().expect("readback");
    let out: Vec<u32> = bytemuck::cast_slice(&view).to_vec();
    drop(view);
    out.chunks(2).map(|w| [w[0], w[1]]).collect()
}

/// The WGSL input functions against their CPU twins, including the edges the range reduction
/// is about: phase_word bit for bit at every stage (the fallback for a stage other than ½ and 1
/// adds nothing on both backends; with the old Rust fallback stages 0.25, 0.75, 2 and −1
/// differ) and across the 2⁶⁴ wrap; phase_cycles at ±½; sin_turns and cos_turns over [−½, ½];
/// Box–Muller normals; sgn_ε finite and ±1 at velocity ratios up to an overflow to infinity;
/// and the bump at the ends and the middle of its phase.
#[test]
fn input_functions_agree_with_their_cpu_twins_at_the_edges_of_their_ranges() {
    use frictionmap::model::coeffs::build;
    use frictionmap::model::road::{road_input, white_noise};
    use frictionmap::numerics::phase;
    let Some(ctx) = gpu() else { return };
    // 2⁻¹¹: WGSL's bound on the absolute error of sin and cos in [−π, π], the only accuracy
    // a device promises (lavapipe does far better); each tolerance below derives from it.
    let trig = 2f64.powi(-11);

    // phase_word and phase_cycles.
    let mut rng = SplitMix64::new(7);
    let stages = [0.0f32, 0.25, 0.5, 0.75, 1.0, 2.0, -1.0];
    let mut words: Vec<(u64, u32, f32)> = vec![
        (u64::MAX, u32::MAX, 1.0),
        (u64::MAX, u32::MAX, 0.5),
        (1 << 63, 3, 0.5),
        (0xffff_ffff, 0xffff_ffff, 1.0),
    ];
    for _ in 0..300 {
        let (p, k) = (rng.next_u64(), rng.next_u64() as u32);
        words.extend(stages.iter().map(|&s| (p, k, s)));
    }
    let cases: Vec<[u32; 5]> = words
        .iter()
        .map(|&(p, k, s)| {
            let (hi, lo) = phase::split(p);
            [0, hi, lo, k, s.to_bits()]
        })
        .collect();
    let got = run_probe(ctx, &GpuCoeffs::default(), &cases);
    for (&(p, k, s), g) in words.iter().zip(&got) {
        let (hi, lo) = phase::split(phase::phase_word(p, k as u64, s as f64));
        assert_eq!(*g, [hi, lo], "phase_word({p:#x}, {k}, {s})");
    }
    let phase_words = [
        0u64,
        1,
        1 << 63,
        u64::MAX,
        u64::MAX >> 1,
        0x7fff_ffc0_0000_0000,
        0x7fff_ffbf_ffff_ffff,
    ];
    let mut all = phase_words.to_vec();
    all.extend((0..500).map(|_| rng.next_u64()));
    let cases: Vec<[u32; 5]> = all
        .iter()
        .map(|&w| [1, (w >> 32) as u32, w as u32, 0, 0])
        .collect();
    let got = run_probe(ctx, &GpuCoeffs::default(), &cases);
    for (&w, g) in all.iter().zip(&got) {
        let gpu_cycles = f32::from_bits(g[0]) as f64;
        assert!((-0.5..=0.5).contains(&gpu_cycles), "{w:#x}: {gpu_cycles}");
        // Two f32 roundings of sums below 2³¹ in units of 2⁻³²: at most 2⁻²⁴ of a cycle.
        let d = (gpu_cycles - phase::phase_cycles(w)).abs();
        assert!(
            d <= 2f64.powi(-24),
            "phase_cycles({w:#x}): {gpu_cycles} off by {d:e}"
        );
    }
    assert_eq!(
        f32::from_bits(got[4][0]),
        0.5,
        "u64::MAX >> 1 rounds up to ½"
    );
    assert_eq!(f32::from_bits(got[2][0]), -0.5);
    assert_eq!(
        f32::from_bits(got[5][0]),
        0.5,
        "the f32 sum rounds up from 2⁶³ − 2³⁸"
    );
    assert!(f32::from_bits(got[6][0]) < 0.5);

    // sin_turns and cos_turns over [−½, ½], the ends and their neighbours included.
    let mut xs: Vec<f32> = (-2000..=2000).map(|i| i as f32 / 4000.0).collect();
    xs.extend([
        0.5f32.next_down(),
        (-0.5f32).next_up(),
        0.25,
        -0.25,
        1e-30,
        -1e-30,
    ]);
    let cases: Vec<[u32; 5]> = xs.iter().map(|x| [2, x.to_bits(), 0, 0, 0]).collect();
    let got = run_probe(ctx, &GpuCoeffs::default(), &cases);
    for (&x, g) in xs.iter().zip(&got) {
        let (s, c) = (f32::from_bits(g[0]) as f64, f32::from_bits(g[1]) as f64);
        let x = x as f64;
        // The f32 argument's own rounding (≤ 2.4e-7) comes on top of the device's 2⁻¹¹.
        let tol = trig + 3e-7;
        assert!(
            (s - phase::sin_turns(x)).abs() <= tol,
            "sin_turns({x}) = {s}"
        );
        assert!(
            (c - phase::cos_turns(x)).abs() <= tol,
            "cos_turns({x}) = {c}"
        );
    }

    // Box–Muller: |n| ≤ √(−2 ln 2⁻²⁵) = 5.9, so the cosine's 2⁻¹¹ costs at most 2.9e-3; the
    // radius (log and sqrt in f32) adds far less. A lost sign flip would be off by 2|n|.
    let draws: Vec<[u32; 5]> = (0..4000)
        .map(|_| {
            let r = rng.next_u64();
            [
                3,
                r as u32 % 1000,
                (r >> 32) as u32 % 8,
                (r >> 40) as u32,
                0,
            ]
        })
        .collect();
    let got = run_probe(ctx, &GpuCoeffs::default(), &draws);
    for (d, g) in draws.iter().zip(&got) {
        let n = f32::from_bits(g[0]) as f64;
        let want = white_noise(d[1], d[2], d[3]);
        assert!(
            (n - want).abs() <= 3e-3,
            "white_noise{:?} = {n}, CPU {want}",
            &d[1..4]
        );
    }

    // sgn_ε at v_ε = 2.5 mm/s (1/v_ε = 400): finite and ±1 at every ratio past the clamp, up
    // to v·(1/v_ε) overflowing to ±inf; close to the f64 tanh below it (f32 rounding of the
    // ratio and of tanh: 1e-6).
    let modes = Modes::quarter_car(Control::Balance, Road::Bump);
    let params = frictionmap::params::ParamValues::default();
    let coeffs = build(modes, &params, 1e-4, (0, 1000));
    let mut gpu_coeffs = coeffs.to_gpu();
    gpu_coeffs.inv_v_eps = 400.0;
    let velocities: Vec<f32> = [
        1e-6f32,
        1e-3,
        0.01,
        0.05,
        0.2,
        1.0,
        10.0,
        1e10,
        1e30,
        3e38,
        f32::MAX,
    ]
    .iter()
    .flat_map(|&v| [v, -v])
    .collect();
    let cases: Vec<[u32; 5]> = velocities
        .iter()
        .map(|v| [4, v.to_bits(), 0, 0, 0])
        .collect();
    let got = run_probe(ctx, &gpu_coeffs, &cases);
    for (&v, g) in velocities.iter().zip(&got) {
        let s = f32::from_bits(g[0]);
        assert!(s.is_finite(), "sgn_eps({v:e}) = {s}");
        let want = (v as f64 * 400.0).tanh();
        assert!(
            (s as f64 - want).abs() <= 1e-6,
            "sgn_eps({v:e}) = {s}, f64 {want}"
        );
    }

    // The bump over its whole phase, at the stage offsets, and just outside it.
    let per = 1.0 / coeffs.bump_cycles_per_step;
    assert!(per > 100.0, "{per} steps a bump");
    let n = per.round() as u32;
    let mut cases: Vec<[u32; 5]> = Vec::new();
    for k in (0..=n + 1)
        .step_by(((n / 64) as usize).max(1))
        .chain([n - 1, n, n + 1])
    {
        for stage in [0.0f32, 0.5, 1.0] {
            cases.push([5, k, stage.to_bits(), 0, 0]);
        }
    }
    let mut c_bump = coeffs;
    c_bump.k_start = 0;
    let got = run_probe(ctx, &c_bump.to_gpu(), &cases);
    let (h, w) = (coeffs.bump_h, coeffs.bump_omega);
    for (case, g) in cases.iter().zip(&got) {
        let (k, stage) = (case[1] as u64, f32::from_bits(case[2]) as f64);
        let want = road_input(&c_bump, k, stage, &[0.0; 3]);
        let (z, acc) = (f32::from_bits(g[0]) as f64, f32::from_bits(g[1]) as f64);
        // z = h s² with |s| ≤ 1: 2h·2⁻¹¹ from s; z̈ = 2hω² cos: 2hω²·2⁻¹¹; f32 rounding of the
        // phase (1e-7 of a cycle) on top.
        assert!(
            (z - want.z0).abs() <= 2.0 * h * (trig + 1e-6),
            "bump z at {k}+{stage}: {z}, CPU {}",
            want.z0
        );
        let acc_tol = 2.0 * h * w * w * (trig + 1e-6);
        assert!(
            (acc - want.z0_acc).abs() <= acc_tol,
            "bump z'' at {k}+{stage}: {acc}, CPU {}",
            want.z0_acc
        );
    }
}
