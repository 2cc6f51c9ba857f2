//! The control laws of the friction damper (docs/model.md §2.2) against the limits that must
//! hold whatever the dynamics, on every backend and on both cars: a skyhook with no gain is the
//! constant law at the minimum force, a hybrid with α = 1 the skyhook and with α = 0 the
//! groundhook, the constant law at zero force the balance law at b = 0 (both ask for nothing),
//! and without a supply, where nothing can press the pads, the car without friction. Each pair
//! asks the drive for the same force at every instant, so the pairs are bit-identical; the laws
//! themselves are checked not to give one car.

mod common;

use common::{backends, spec};
use frictionmap::engine::batch::{build_batch, prepare, InstanceResult, InstanceSpec};
use frictionmap::model::coeffs::{Supply, DEFAULT_INPUT_WHEEL};
use frictionmap::model::metrics::Metric;
use frictionmap::model::{Control, FrictionLaw, Modes, Road};
use frictionmap::params::Param;

fn modes(control: Control, full_car: bool) -> Modes {
    if full_car {
        Modes {
            control,
            ..Modes::full_car(Road::Sine, DEFAULT_INPUT_WHEEL, 0b1111)
        }
    } else {
        Modes::quarter_car(control, Road::Sine)
    }
}

/// Near the body resonance with little viscous damping, where the laws differ most.
fn law(control: Control, full_car: bool, overrides: &[(Param, f64)]) -> InstanceSpec {
    let mut all = vec![(Param::RoadFrequency, 1.5), (Param::DampingRatio, 0.05)];
    all.extend_from_slice(overrides);
    spec(modes(control, full_car), &all)
}

fn same(a: &InstanceResult, b: &InstanceResult, what: &str) {
    assert_eq!(a.status, b.status, "{what}");
    for m in Metric::ALL {
        let (x, y) = (a.metrics[m.index()], b.metrics[m.index()]);
        assert_eq!(
            x.map(f64::to_bits),
            y.map(f64::to_bits),
            "{what}: {} {x:?} against {y:?}",
            m.name()
        );
    }
}

/// The largest relative difference over the metrics both have.
fn difference(a: &InstanceResult, b: &InstanceResult) -> f64 {
    Metric::ALL
        .iter()
        .filter_map(|m| Some((a.metrics[m.index()]?, b.metrics[m.index()]?)))
        .map(|(x, y)| (x - y).abs() / x.abs().max(y.abs()).max(1e-12))
        .fold(0.0, f64::max)
}

/// The largest relative difference between the reference and the GPU over `metrics` (|cpu| at
/// least `floor`), and where: every instance's status must agree, and a metric must be empty on
/// both or on neither.
fn worst_difference(
    instances: &[InstanceSpec],
    cpu: &[InstanceResult],
    gpu: &[InstanceResult],
    metrics: &[Metric],
    floor: f64,
    what: impl Fn(&InstanceSpec) -> String,
) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for (i, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        assert_eq!(c.status, g.status, "instance {i}");
        for &m in metrics {
            let (x, y) = match (c.metrics[m.index()], g.metrics[m.index()]) {
                (Some(x), Some(y)) => (x, y),
                (None, None) => continue,
                other => panic!("instance {i} {}: {other:?}", m.name()),
            };
            let d = (x - y).abs() / x.abs().max(floor);
            if d > worst.0 {
                worst = (
                    d,
                    format!("{} {} cpu {x} gpu {y}", what(&instances[i]), m.name()),
                );
            }
        }
    }
    worst
}

#[test]
fn the_laws_meet_their_limits_on_every_backend() {
    let timing = common::timing(4.0, 2.0);
    for backend in backends() {
        for full_car in [false, true] {
            let f = |c, o: &[(Param, f64)]| law(c, full_car, o);
            let instances = vec![
                f(
                    Control::Skyhook,
                    &[
                        (Param::SkyhookGain, 0.0),
                        (Param::MinimumNormalForce, 150.0),
                    ],
                ),
                f(Control::Constant, &[(Param::ConstantNormalForce, 150.0)]),
                f(Control::Hybrid, &[(Param::HybridBlend, 1.0)]),
                f(Control::Skyhook, &[]),
                f(Control::Hybrid, &[(Param::HybridBlend, 0.0)]),
                f(Control::Groundhook, &[]),
                f(Control::Constant, &[(Param::ConstantNormalForce, 0.0)]),
                f(Control::Balance, &[(Param::B, 0.0)]),
                f(Control::Balance, &[]),
                f(Control::Hybrid, &[]),
            ];
            let batch = prepare(&instances, &timing).unwrap();
            let r = backend.run(&batch);
            let car = if full_car { "full car" } else { "quarter car" };
            let at = |what: &str| format!("{} {car}: {what}", backend.name());
            same(
                &r[0],
                &r[1],
                &at("skyhook with c_sky = 0 against constant at F_min"),
            );
            same(&r[2], &r[3], &at("hybrid with α = 1 against skyhook"));
            same(&r[4], &r[5], &at("hybrid with α = 0 against groundhook"));
            same(
                &r[6],
                &r[7],
                &at("constant at 0 N against balance at b = 0"),
            );
            // The laws are five cars, not one: skyhook, groundhook, balance, hybrid, constant.
            let distinct = [3, 5, 8, 9, 1];
            for (i, &a) in distinct.iter().enumerate() {
                for &b in &distinct[i + 1..] {
                    let d = difference(&r[a], &r[b]);
                    assert!(
                        d > 1e-3,
                        "{}: instances {a} and {b} differ by {d:e} only",
                        at("")
                    );
                }
            }
        }
    }
}

/// The valve's leakage leaves a residual pressure at zero demand (P_t + (P_s − P_t)·sat_lo,
/// tests/physics.rs zero_demand_gives_the_residual_pressure), so a friction damper asked for no
/// force still rubs with μA_p P_res. Without a pump (Q_p = 0, the physical supply: no flow
/// through the relief valve) P_s = P_A = 0 from the start, nothing presses the pads, and the car
/// moves as the passive car does, bit for bit at the same step.
#[test]
fn the_constant_law_at_zero_force_without_a_supply_is_the_car_without_friction() {
    let timing = common::timing(4.0, 2.0);
    for backend in backends() {
        let no_pump = |control| {
            let mut s = law(
                control,
                false,
                &[(Param::ConstantNormalForce, 0.0), (Param::PumpFlow, 0.0)],
            );
            s.modes.supply = Supply::Physical;
            s
        };
        let instances = vec![no_pump(Control::Constant), no_pump(Control::Passive)];
        let dt = prepare(&instances[..1], &timing).unwrap().dt;
        let r = backend.run(&build_batch(&instances, &timing, dt).unwrap());
        let mut compared = 0;
        for m in Metric::ALL {
            if let Some(passive) = r[1].metrics[m.index()] {
                let friction =
                    r[0].metrics[m.index()].expect("the friction car has every passive metric");
                assert_eq!(
                    friction.to_bits(),
                    passive.to_bits(),
                    "{}: {} {friction} against the passive car's {passive}",
                    backend.name(),
                    m.name()
                );
                compared += 1;
            }
        }
        assert!(compared >= 10, "{compared} metrics compared");
        for m in [Metric::FrictionPowerMean, Metric::ActuatorPressurePeak] {
            let v = r[0].metrics[m.index()];
            assert_eq!(
                v,
                Some(0.0),
                "{}: {} {v:?}: nothing presses the pads",
                backend.name(),
                m.name()
            );
        }
    }
}

/// GPU (f32) against the CPU reference (f64) for every law over the shipped design problems'
/// box (valve, volume, cracking pressure, gains, μ, the minimum force) on the ISO class C road
/// at 20 m/s: within the 0.5 % of tests/gpu.rs's RELATIVE_TOLERANCE (f32 over ~10⁴ RK4 steps).
/// Measured: worst 2.9e-4 here (40 designs a law, each friction law also under Karnopp's
/// friction law; skyhook's working_space_peak), 5.4e-4 over 150 designs a law (skyhook's
/// body_accel_peak).
#[test]
fn every_law_agrees_with_the_cpu_reference_over_the_design_box() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = frictionmap::explore::design::SplitMix64::new(31);
    let mut u = |lo: f64, hi: f64, log: bool| {
        let x = rng.next_f64();
        if log {
            (lo.ln() + x * (hi / lo).ln()).exp()
        } else {
            lo + x * (hi - lo)
        }
    };
    // Every law but the passive car.
    let laws: Vec<Control> = Control::ALL
        .iter()
        .copied()
        .filter(|&c| c != Control::Passive)
        .collect();
    let mut instances = Vec::new();
    for _ in 0..40 {
        let design = [
            (Param::Underlap, u(5e-6, 5e-4, true)),
            (Param::KLs, u(0.5, 2.5, false)),
            (Param::BoreDiameter, u(0.003, 0.08, true)),
            (Param::ActuatorVolume, u(2e-5, 1e-3, true)),
            (Param::CrackingPressure, u(2e6, 1.2e7, true)),
            (Param::B, u(0.0, 5.0, false)),
            (Param::Mu, u(0.05, 1.0, false)),
            (Param::SkyhookGain, u(100.0, 2e4, true)),
            (Param::GroundhookGain, u(100.0, 2e4, true)),
            (Param::HybridBlend, u(0.0, 1.0, false)),
            (Param::MinimumNormalForce, u(0.0, 500.0, false)),
            (Param::ConstantNormalForce, u(0.0, 3000.0, false)),
            (Param::SemiActiveMinDamping, u(0.0, 1000.0, false)),
            (Param::SemiActiveMaxDamping, u(1000.0, 1e4, true)),
            (Param::RoadSeed, u(1.0, 1000.0, false).round()),
            (Param::RoadClass, 3.0),
            (Param::VehicleSpeed, 20.0),
            (Param::DampingRatio, 0.0),
        ];
        for &law in &laws {
            // Each friction law also under Karnopp's friction law (docs/model.md §2.1).
            let frictions: &[FrictionLaw] = if law.has_friction_damper() {
                &[FrictionLaw::Smooth, FrictionLaw::Karnopp]
            } else {
                &[FrictionLaw::Smooth]
            };
            for &friction in frictions {
                let mut s = spec(Modes::quarter_car(law, Road::Iso8608), &design);
                s.modes.supply = Supply::Physical;
                s.modes.friction = friction;
                instances.push(s);
            }
        }
    }
    let batch = prepare(&instances, &common::timing(3.0, 1.0)).unwrap();
    let cpu = common::Which::Cpu.run(&batch);
    let gpu = common::Which::Gpu(ctx).run(&batch);
    let metrics = [
        Metric::BodyAccelRms,
        Metric::BodyAccelWkRms,
        Metric::BodyAccelPeak,
        Metric::WorkingSpacePeak,
        Metric::TyreLoadRatio,
        Metric::ActuatorPressureMean,
        Metric::HydraulicPowerMean,
    ];
    // The viscous references have no hydraulics: those metrics are empty on both.
    let worst = worst_difference(&instances, &cpu, &gpu, &metrics, 1e-9, |s| {
        format!("{:?} {:?}", s.modes.control, s.modes.friction)
    });
    eprintln!("worst {:.2e}: {}", worst.0, worst.1);
    assert!(worst.0 <= 5e-3, "worst {:.2e}: {}", worst.0, worst.1);
}

/// |X₁/Z₀(jω)| of the quarter car with an ideal sky damper between body and wheel (a force
/// −c_sky ẋ₁ on the body and +c_sky ẋ₁ on the wheel) beside its spring and damper:
/// X₁/Z₀ = k_t A / ((M₂s² + A + k_t)(M₁s² + A + c_sky s) − A(A + c_sky s)), A = cs + k_s.
fn sky_damper_transfer(p: &frictionmap::params::ParamValues, f: f64) -> f64 {
    let (m1, m2, ks, kt, c_sky) = (
        p[Param::SprungMass],
        p[Param::UnsprungMass],
        p[Param::SpringRate],
        p[Param::TyreStiffness],
        p[Param::SkyhookGain],
    );
    let c = 2.0 * p[Param::DampingRatio] * (ks / m1).sqrt() * m1;
    let w = 2.0 * std::f64::consts::PI * f;
    let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let a = (ks, c * w);
    let body = (ks - m1 * w * w, c * w + c_sky * w);
    let wheel = (ks + kt - m2 * w * w, c * w);
    let coupling = (ks, c * w + c_sky * w);
    let (x, y) = (mul(wheel, body), mul(a, coupling));
    let den = (x.0 - y.0, x.1 - y.1);
    let num = (a.0 * kt, a.1 * kt);
    ((num.0 * num.0 + num.1 * num.1) / (den.0 * den.0 + den.1 * den.1)).sqrt()
}

/// The sky damper is linear: its transmissibility is the transfer function above, on every
/// backend, at the body resonance, between the modes and past the wheel hop, to the 0.2 % the
/// passive car's transfer-function test holds (tests/gpu.rs physics_holds_on_every_backend).
/// With c_sky = 0 the formula is the passive car's (common::passive_transfer), checked too.
#[test]
fn the_sky_damper_equals_its_transfer_function_on_every_backend() {
    let p0 = common::params(&[(Param::SkyhookGain, 0.0)]);
    for f in [0.8, 3.0, 12.0] {
        let (a, b) = (
            sky_damper_transfer(&p0, f),
            common::passive_transfer(&p0, f),
        );
        assert!((a - b).abs() <= 1e-12 * b, "{f} Hz: {a} against {b}");
    }
    for backend in backends() {
        for c_sky in [800.0, 3000.0] {
            let freqs = [0.8, 1.2, 3.0, 12.0];
            let instances: Vec<InstanceSpec> = freqs
                .iter()
                .map(|&f| {
                    spec(
                        Modes::quarter_car(Control::SkyDamper, Road::Sine),
                        &[
                            (Param::RoadFrequency, f),
                            (Param::SkyhookGain, c_sky),
                            (Param::DampingRatio, 0.1),
                        ],
                    )
                })
                .collect();
            let r = backend.run(&prepare(&instances, &common::timing(8.0, 4.0)).unwrap());
            for (f, (r, s)) in freqs.iter().zip(r.iter().zip(&instances)) {
                let expected = sky_damper_transfer(&s.params, *f);
                let got = common::metric(r, Metric::Transmissibility);
                assert!(
                    (got - expected).abs() / expected < 0.002,
                    "{}: c_sky {c_sky}, {f} Hz: {got} against {expected}",
                    backend.name()
                );
            }
        }
    }
}

/// The semi-active viscous reference between equal limits is a plain damper of that rate, and
/// with no sky gain it is a plain damper at its least rate: the passive car with c = c_min, at
/// the same step, to rounding (the force is summed in another order).
#[test]
fn the_semi_active_reference_at_its_limits_is_the_passive_car() {
    let timing = common::timing(6.0, 3.0);
    let p = common::params(&[]);
    // The passive car's c = 2ξω₁M₁ at ξ = 0.25, as coeffs.rs forms it.
    let m1 = p[Param::SprungMass];
    let c_p = 2.0 * 0.25 * (p[Param::SpringRate] / m1).sqrt() * m1;
    for backend in backends() {
        for (c_min, c_max, c_sky) in [(c_p, c_p, 1500.0), (c_p, 4.0 * c_p, 0.0)] {
            for (road, f) in [(Road::Sine, 1.3), (Road::Random, 1.0)] {
                let semi = spec(
                    Modes::quarter_car(Control::SemiActiveViscous, road),
                    &[
                        (Param::DampingRatio, 0.0),
                        (Param::SemiActiveMinDamping, c_min),
                        (Param::SemiActiveMaxDamping, c_max),
                        (Param::SkyhookGain, c_sky),
                        (Param::RoadFrequency, f),
                    ],
                );
                let passive = spec(
                    Modes::quarter_car(Control::Passive, road),
                    &[(Param::DampingRatio, 0.25), (Param::RoadFrequency, f)],
                );
                let dt = prepare(std::slice::from_ref(&semi), &timing).unwrap().dt;
                let r = backend.run(&build_batch(&[semi, passive], &timing, dt).unwrap());
                // f64 rounding on the reference; on the GPU f32 over 6·10⁴ steps (1e-5).
                let tolerance = if backend.name() == "cpu" { 1e-9 } else { 1e-5 };
                for m in [
                    Metric::BodyAccelRms,
                    Metric::WorkingSpaceRms,
                    Metric::TyreForceRms,
                    Metric::BodyAccelWkRms,
                ] {
                    let (a, b) = (common::metric(&r[0], m), common::metric(&r[1], m));
                    assert!(
                        (a - b).abs() <= tolerance * b.abs(),
                        "{} {road:?} c_min {c_min} c_max {c_max} c_sky {c_sky}: {} {a} against {b}",
                        backend.name(),
                        m.name()
                    );
                }
            }
        }
    }
}

/// What the reference is for: under the skyhook law the semi-active damper rides better at the
/// body resonance than the passive damper of its least rate (both without other damping), by a
/// fifth at least (measured: printed).
#[test]
fn the_semi_active_skyhook_reference_rides_better_than_its_passive_floor_at_the_body_resonance() {
    let timing = common::timing(8.0, 4.0);
    let semi = spec(
        Modes::quarter_car(Control::SemiActiveViscous, Road::Sine),
        &[(Param::DampingRatio, 0.0), (Param::RoadFrequency, 1.3)],
    );
    let c_min = semi.params[Param::SemiActiveMinDamping];
    let m1 = semi.params[Param::SprungMass];
    let xi = c_min / (2.0 * (semi.params[Param::SpringRate] / m1).sqrt() * m1);
    let floor = spec(
        Modes::quarter_car(Control::Passive, Road::Sine),
        &[(Param::DampingRatio, xi), (Param::RoadFrequency, 1.3)],
    );
    let r = common::run_cpu(&[semi, floor], &timing);
    let (t_semi, t_floor) = (
        common::metric(&r[0], Metric::Transmissibility),
        common::metric(&r[1], Metric::Transmissibility),
    );
    eprintln!(
        "transmissibility at 1.3 Hz: semi-active skyhook {t_semi}, passive at c_min {t_floor}"
    );
    assert!(t_semi < 0.8 * t_floor, "{t_semi} against {t_floor}");
}

/// The same for the seven-DOF car with a friction damper at every corner, each friction law,
/// over a moderate box around the defaults (μ, b, the gains and forces), on the bump and the
/// random road. At the far corners of the whole parameter box the switching laws make the car
/// chaotic and f32 parts from f64 (tests/gpu.rs); here they agree within the 0.5 %.
#[test]
fn every_friction_law_on_the_seven_dof_car_agrees_with_the_cpu_reference() {
    let Some(ctx) = common::gpu() else { return };
    let mut rng = frictionmap::explore::design::SplitMix64::new(77);
    let mut u = |lo: f64, hi: f64| lo + rng.next_f64() * (hi - lo);
    let laws: Vec<Control> = Control::ALL
        .iter()
        .copied()
        .filter(|c| c.has_friction_damper())
        .collect();
    let mut instances = Vec::new();
    for k in 0..12 {
        let road = if k % 2 == 0 { Road::Bump } else { Road::Random };
        let design = [
            (Param::Mu, u(0.2, 0.8)),
            (Param::B, u(0.5, 5.0)),
            (Param::SkyhookGain, u(300.0, 5000.0)),
            (Param::GroundhookGain, u(300.0, 5000.0)),
            (Param::HybridBlend, u(0.0, 1.0)),
            (Param::MinimumNormalForce, u(0.0, 300.0)),
            (Param::ConstantNormalForce, u(0.0, 1500.0)),
            (Param::RoadSeed, (k + 1) as f64),
        ];
        for &law in &laws {
            instances.push(spec(
                Modes {
                    control: law,
                    ..Modes::full_car(road, frictionmap::model::coeffs::ALL_WHEELS, 0b1111)
                },
                &design,
            ));
        }
    }
    let batch = prepare(&instances, &common::timing(1.5, 0.5)).unwrap();
    let cpu = common::Which::Cpu.run(&batch);
    let gpu = common::Which::Gpu(ctx).run(&batch);
    let metrics: Vec<Metric> = Metric::ALL
        .iter()
        .copied()
        .filter(|m| {
            let n = m.name();
            [
                "body_accel_rms",
                "body_accel_wk_rms",
                "working_space_rms",
                "tyre_force_rms",
                "friction_power_mean",
            ]
            .iter()
            .any(|p| n.starts_with(p))
        })
        .collect();
    let worst = worst_difference(&instances, &cpu, &gpu, &metrics, 1e-6, |s| {
        format!("{:?} {:?}", s.modes.control, s.modes.road)
    });
    eprintln!("worst {:.2e}: {}", worst.0, worst.1);
    assert!(worst.0 <= 5e-3, "worst {:.2e}: {}", worst.0, worst.1);
}

/// A seven-DOF corner's own law (`control_fl` …): four corners naming a law are the car under
/// that law, bit for bit, on every backend; a car with skyhook in front and groundhook behind is
/// neither uniform car; and each corner starts at the hydraulic equilibrium of its own law's
/// demand at rest, the quarter car's under that law.
#[test]
fn seven_dof_corners_take_their_own_laws() {
    use frictionmap::model::coeffs::{build, ALL_WHEELS};
    let full = |control, corner_laws| Modes {
        control,
        corner_laws,
        ..Modes::full_car(Road::Bump, ALL_WHEELS, 0b1111)
    };
    let sky = Some(Control::Skyhook);
    let ground = Some(Control::Groundhook);
    for backend in backends() {
        let instances: Vec<InstanceSpec> = [
            full(Control::Skyhook, [None; 4]),
            full(Control::Balance, [sky; 4]),
            full(Control::Skyhook, [sky, sky, ground, ground]),
            full(Control::Groundhook, [None; 4]),
        ]
        .into_iter()
        .map(|m| spec(m, &[(Param::DampingRatio, 0.05)]))
        .collect();
        let r = backend.run(&prepare(&instances, &common::timing(2.0, 0.5)).unwrap());
        same(
            &r[0],
            &r[1],
            &format!("{}: skyhook named at every corner", backend.name()),
        );
        for uniform in [0, 3] {
            let d = difference(&r[2], &r[uniform]);
            assert!(
                d > 1e-3,
                "{}: the mixed car against {uniform}: {d:e}",
                backend.name()
            );
        }
    }
    // The rest state: a constant-law front left corner at the constant law's equilibrium, the
    // balance corners at the balance law's (zero demand), each the quarter car's under that law.
    let p = common::params(&[]);
    let c = build(
        full(
            Control::Balance,
            [Some(Control::Constant), None, None, None],
        ),
        &p,
        1e-4,
        (0, 10),
    );
    let y = frictionmap::model::vehicle::full_car_initial_state(&c);
    let quarter = |law| {
        let q = build(Modes::quarter_car(law, Road::Sine), &p, 1e-4, (0, 10));
        frictionmap::model::equilibrium::initial_state(&q)[frictionmap::model::quarter_car::PA]
    };
    let hyd = frictionmap::model::vehicle::HYD0;
    assert_eq!(y[hyd + 2], quarter(Control::Constant), "front left P_A");
    for i in 1..4 {
        assert_eq!(
            y[hyd + 4 * i + 2],
            quarter(Control::Balance),
            "corner {i} P_A"
        );
    }
    assert!(
        y[hyd + 2] > 1.5 * y[hyd + 6],
        "{} against {}",
        y[hyd + 2],
        y[hyd + 6]
    );
}

/// The corner keys on the command line's path: a `[simulation]` corner law and a case's own,
/// refused on the quarter car and for a law without a friction damper.
#[test]
fn corner_laws_are_read_and_refused_where_they_do_not_apply() {
    let dir = common::scratch_dir("control_laws", "corners");
    let base = "[simulation]\nduration = 1.0\nsettle_time = 0.5\n";
    let ok = dir.join("ok.toml");
    std::fs::write(
        &ok,
        format!(
            "{}model = \"full_car\"\nroad = \"bump\"\nfriction_dampers = [\"fl\", \"fr\", \"rl\", \"rr\"]\ncontrol_fl = \"skyhook\"\n\
             [[case]]\nname = \"a\"\n[[case]]\nname = \"b\"\ncontrol_rr = \"groundhook\"\n",
            base
        ),
    )
    .unwrap();
    let out = dir.join("ok.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", ok.to_str().unwrap(), "--out"])
            .arg(&out),
    );
    let table = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = table.lines().skip(1).collect();
    assert_eq!(rows.len(), 2, "{table}");
    // instance, case, control, then the metrics: the control cells name each corner's law.
    let cells = |r: &str| r.split(',').map(str::to_string).collect::<Vec<_>>();
    let (a, b) = (cells(rows[0]), cells(rows[1]));
    assert_eq!(
        a[2], "fl:skyhook fr:balance rl:balance rr:balance",
        "{table}"
    );
    assert_eq!(
        b[2], "fl:skyhook fr:balance rl:balance rr:groundhook",
        "{table}"
    );
    assert_ne!(
        a[3..],
        b[3..],
        "the case with its own rear-right law is another car"
    );
    for (sim, needle) in [
        (
            "control_fl = \"skyhook\"\n",
            "applies to model = \"full_car\" only",
        ),
        (
            "model = \"full_car\"\ncontrol_fl = \"passive\"\n",
            "does not apply to model = \"full_car\"",
        ),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, format!("{base}{sim}")).unwrap();
        common::refused(
            common::frictionmap()
                .args(["simulate", path.to_str().unwrap(), "--out"])
                .arg(dir.join("bad.csv")),
            needle,
        );
    }
}
