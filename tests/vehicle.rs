//! The seven-DOF vehicle through the batch engine (model = "full_car"): free-response
//! frequencies against √eig(M⁻¹K), one-wheel sine amplitudes against the complex linear solve,
//! zero roll for symmetric cars and inputs, and bad full-car inputs.

mod common;

use frictionmap::engine::batch::{build_batch, prepare, InstanceSpec, StepChoice, Timing};
use frictionmap::engine::reference::{integrate_full_car, run_batch};
use frictionmap::model::coeffs::{build, metrics_window};
use frictionmap::model::full_car::{modes, steady_state, RR};
use frictionmap::model::full_car::{rhs as dense_rhs, Coords};
use frictionmap::model::metrics::{FullCarQuantity as Q, Metric, Status};
use frictionmap::model::vehicle::{
    accelerations, flatten, full_car_initial_state, matrices, point_forces,
};
use frictionmap::model::{Modes, Road};
use frictionmap::params::{Param, ParamValues};
use std::process::Command;

fn passive(p: &[(Param, f64)], road: Road) -> InstanceSpec {
    let mut params = ParamValues::default();
    for &(k, v) in p {
        params[k] = v;
    }
    InstanceSpec {
        case: String::new(),
        modes: Modes::full_car(road, RR as u8, 0),
        params,
    }
}

/// Both backends apply eq. 4 from the vehicle record's scalars; the assembled matrices are its
/// definition. On 2 000 random vehicles (every Table 1 parameter between its bounds, every
/// friction-corner mask) and random states, road inputs and friction forces, the sparse q̈
/// equals M⁻¹Pᵀ(K₀z₀ + C₀ż₀ − KPq − CPq̇ + [I; −I]F) to 1e-12 of the largest term, the rounding
/// of sums taken in another order.
#[test]
fn the_sparse_right_hand_side_equals_the_matrices_of_eq_4() {
    let mut vehicles = frictionmap::explore::design::SplitMix64::new(5);
    let mut rng = frictionmap::explore::design::SplitMix64::new(17);
    let mut u = |scale: f64| scale * (2.0 * rng.next_f64() - 1.0);
    let mut worst = 0.0f64;
    for n in 0..2000 {
        let p = common::random_params(&mut vehicles);
        let mask = (n % 16) as u8;
        let mats = matrices(&p, mask);
        let v = flatten(&mats);
        let q: [f64; 7] = std::array::from_fn(|_| u(0.05));
        let qd: [f64; 7] = std::array::from_fn(|_| u(0.5));
        let z0: [f64; 4] = std::array::from_fn(|_| u(0.05));
        let z0d: [f64; 4] = std::array::from_fn(|_| u(0.5));
        let friction: [f64; 4] =
            std::array::from_fn(|i| if mask & (1 << i) != 0 { u(3000.0) } else { 0.0 });
        let mut f = point_forces(&v, &q, &qd, &z0, &z0d, false, &|_| 0.0);
        for (i, &f_f) in friction.iter().enumerate() {
            f.fa[i] += f_f;
            f.fb[i] -= f_f;
        }
        let sparse = accelerations(&v, &f.fa, &f.fb);
        let (_, dense) = dense_rhs(
            &mats,
            &mats.mass_inverse(),
            &Coords::from(q),
            &Coords::from(qd),
            z0,
            z0d,
            friction,
        );
        let scale = dense.amax().max(1e-30);
        for j in 0..7 {
            let err = (sparse[j] - dense[j]).abs() / scale;
            worst = worst.max(err);
            assert!(
                err < 1e-12,
                "vehicle {n}, q̈[{j}]: sparse {} dense {}",
                sparse[j],
                dense[j]
            );
        }
        let ws = mats.working_space(&Coords::from(q));
        for (sparse_ws, dense_ws) in f.working_space.iter().zip(ws) {
            assert!((sparse_ws - dense_ws).abs() <= 1e-15 + 1e-12 * dense_ws.abs());
        }
    }
    eprintln!("largest relative difference {worst:.2e}");
}

#[test]
fn free_response_frequencies_equal_the_undamped_eigenvalues() {
    let spec = passive(
        &[(Param::DamperCoefficient, 0.0), (Param::TyreDamping, 0.0)],
        Road::Sine,
    );
    let mats = matrices(&spec.params, 0);
    let flat = flatten(&mats);
    let all = modes(&mats);
    // The lowest (body) and highest (axle roll) modes, and one wheel hop in between.
    for mode in [&all[0], &all[3], &all[6]] {
        let f = mode.frequency;
        let dt = 1.0 / (f * 400.0);
        let periods = 30.0;
        let mut p = spec.params;
        p[Param::RoadAmplitude] = 0.0;
        let n = (periods / (f * dt)).round() as u64;
        let mut c = build(spec.modes, &p, dt, (0, n));
        c.k_end = n as u32;
        let mut y0 = full_car_initial_state(&c);
        let scale = 0.01 / mode.shape.amax();
        for (y, s) in y0.iter_mut().zip(mode.shape.iter()) {
            *y = scale * s;
        }
        let j = mode.shape.iamax();
        let mut trace = Vec::new();
        let (_, status) = integrate_full_car(&c, &flat, dt, 4, &y0, |k, y, _| {
            trace.push((k as f64 * dt, y[j]))
        });
        assert_eq!(status, Status::Ok);
        // Zero crossings by linear interpolation; frequency from the first to the last.
        let mut crossings = Vec::new();
        for w in trace.windows(2) {
            let ((t0, a), (t1, b)) = (w[0], w[1]);
            if a > 0.0 && b <= 0.0 || a < 0.0 && b >= 0.0 {
                crossings.push(t0 + (t1 - t0) * a / (a - b));
            }
        }
        let measured =
            (crossings.len() - 1) as f64 / (2.0 * (crossings[crossings.len() - 1] - crossings[0]));
        let rel = (measured - f).abs() / f;
        assert!(
            rel < 0.005,
            "mode at {f:.4} Hz: simulated {measured:.4} Hz ({:.2e})",
            rel
        );
    }
}

#[test]
fn one_wheel_sine_amplitudes_equal_the_complex_linear_solve() {
    // All four viscous dampers: the slowest transient decays at 0.86 1/s, so 16 s of settling
    // leave e^(−13.8) ≈ 1e-6 of it.
    let freqs = [0.5, 1.2, 2.5, 5.0, 10.0, 15.0];
    let instances: Vec<InstanceSpec> = freqs
        .iter()
        .map(|&f| passive(&[(Param::RoadFrequency, f)], Road::Sine))
        .collect();
    let timing = Timing {
        step: StepChoice::Auto,
        duration: 20.0,
        settle_time: 16.0,
    };
    let batch = prepare(&instances, &timing).unwrap();
    let mats = matrices(&instances[0].params, 0);
    let a = instances[0].params[Param::RoadAmplitude];
    for backend in common::backends() {
        let results = backend.run(&batch);
        for (f, r) in freqs.iter().zip(&results) {
            let w = 2.0 * std::f64::consts::PI * f;
            let q = steady_state(&mats, RR, w);
            let pz = |row: usize| -> nalgebra::Complex<f64> {
                (0..7).map(|j| q[j] * mats.p[(row, j)]).sum()
            };
            // Body corner rr is z4 (row 3), its wheel end z8 (row 7).
            let accel_rms = a * w * w * pz(3).norm() / 2f64.sqrt();
            let ws_rms = a * (pz(3) - pz(7)).norm() / 2f64.sqrt();
            let got_a = r.metrics[Metric::at_corner(Q::BodyAccelRms, RR).index()].unwrap();
            let got_w = r.metrics[Metric::at_corner(Q::WorkingSpaceRms, RR).index()].unwrap();
            assert!(
                (got_a - accel_rms).abs() / accel_rms < 0.003,
                "{f} Hz: body accel rms {got_a} vs {accel_rms}"
            );
            assert!(
                (got_w - ws_rms).abs() / ws_rms < 0.003,
                "{} {f} Hz: working space rms {got_w} vs {ws_rms}",
                backend.name()
            );
        }
    }
}

#[test]
fn symmetric_car_on_a_symmetric_road_does_not_roll() {
    let timing = Timing {
        step: StepChoice::Auto,
        duration: 2.0,
        settle_time: 0.2,
    };
    let bump = |mask: u8| {
        let mut p = ParamValues::default();
        p[Param::VehicleSpeed] = 10.0;
        InstanceSpec {
            case: String::new(),
            modes: Modes::full_car(Road::Bump, frictionmap::model::coeffs::ALL_WHEELS, mask),
            params: p,
        }
    };
    // Passive, both rear friction dampers, all four: left-right symmetric every time.
    let instances = vec![bump(0), bump(0b1100), bump(0b1111)];
    let batch = prepare(&instances, &timing).unwrap();
    for r in common::backends().into_iter().flat_map(|b| b.run(&batch)) {
        assert_eq!(r.status, Status::Ok);
        let roll = r.metrics[Metric::RollAccelRms.index()].unwrap();
        assert!(roll < 1e-12, "roll acceleration RMS {roll}");
        let (l, rt) = (
            r.metrics[Metric::at_corner(Q::WorkingSpaceRms, 2).index()].unwrap(),
            r.metrics[Metric::at_corner(Q::WorkingSpaceRms, 3).index()].unwrap(),
        );
        assert!(
            (l - rt).abs() <= 1e-12 * l,
            "rear working spaces {l} and {rt}"
        );
        assert!(
            r.metrics[Metric::BounceAccelRms.index()].unwrap() > 0.1,
            "the bump moves the car"
        );
    }
    // A friction damper at one rear corner only breaks the symmetry: the body rolls.
    let one = build_batch(&[bump(0b1000)], &timing, batch.dt).unwrap();
    let r = &run_batch(&one, &|_| {})[0];
    assert!(r.metrics[Metric::RollAccelRms.index()].unwrap() > 1e-3);
    // The friction metrics exist at that corner only.
    let pa = |corner| r.metrics[Metric::at_corner(Q::ActuatorPressureMean, corner).index()];
    assert!(pa(3).is_some() && pa(0).is_none() && pa(2).is_none());
    let window = metrics_window(instances[0].modes, &instances[0].params, batch.dt, 0.2, 2.0);
    assert!(window.1 > window.0);
}

#[test]
fn bad_full_car_inputs_get_clear_errors() {
    let cases: &[(&str, &[&str])] = &[
        (
            "friction_dampers = [\"xx\"]",
            &[
                "simulation.friction_dampers",
                "\"xx\" is not a corner",
                "fl | fr | rl | rr",
            ],
        ),
        (
            "friction_dampers = [\"rr\", \"rr\"]",
            &["names corner", "twice"],
        ),
        (
            "friction_dampers = \"rr\"",
            &["wrong type", "list of corners"],
        ),
        (
            "input_wheel = \"back\"",
            &[
                "simulation.input_wheel",
                "\"back\"",
                "fl | fr | rl | rr | all",
            ],
        ),
        (
            "control = \"passive\"",
            &["does not apply to model = \"full_car\"", "friction_dampers"],
        ),
    ];
    for (line, needles) in cases {
        let err = rejected(&format!(
            "[simulation]\nmodel = \"full_car\"\n{line}\nduration = 1.0\nsettle_time = 0.5\n"
        ));
        for n in *needles {
            assert!(err.contains(n), "{line}: message lacks {n:?}: {err}");
        }
    }
    // The full car's keys are refused on the quarter car.
    let err = rejected("[simulation]\nmodel = \"quarter_car\"\nfriction_dampers = [\"rr\"]\n");
    assert!(
        err.contains("applies to model = \"full_car\" only"),
        "{err}"
    );
}

/// Runs `simulate` on scenario text, expects exit code 2 and returns the message.
fn rejected(scenario: &str) -> String {
    let dir = std::env::temp_dir().join(format!("frictionmap-vehicle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = dir.join("bad.toml");
    std::fs::write(&sc, scenario).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .arg("simulate")
        .arg(&sc)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{scenario}: {err}");
    err
}

/// The seven-DOF car's tyres: the unilateral law is the linear one while every wheel keeps its
/// load, and on a bump that throws the wheels off it counts the loss at each corner, on both
/// backends alike.
#[test]
fn full_car_tyres_leave_the_road_only_on_a_hard_bump() {
    use frictionmap::model::Tyre;
    let run = |tyre, bump: f64| {
        let mut s = passive(&[(Param::BumpHeight, bump)], Road::Bump);
        s.modes.input_wheel = frictionmap::model::coeffs::ALL_WHEELS;
        s.modes.tyre = tyre;
        s
    };
    let t = common::timing(1.5, 0.5);
    let gentle = common::run_cpu(
        &[run(Tyre::Linear, 0.005), run(Tyre::Unilateral, 0.005)],
        &t,
    );
    assert_eq!(gentle[0].metrics, gentle[1].metrics);
    let hard = [run(Tyre::Linear, 0.12), run(Tyre::Unilateral, 0.12)];
    let cpu = common::run_cpu(&hard, &t);
    for (k, r) in cpu.iter().enumerate() {
        let lost: Vec<f64> = (0..4)
            .map(|i| common::metric(r, Metric::at_corner(Q::TyreContactLossFraction, i)))
            .collect();
        eprintln!("tyre {k}: contact lost {lost:?}");
        assert!(lost.iter().all(|&f| f > 0.0), "{lost:?}");
    }
    assert_ne!(cpu[0].metrics, cpu[1].metrics);
    if let Some(ctx) = common::gpu() {
        let batch = frictionmap::engine::batch::prepare(&hard, &t).unwrap();
        let gpu = common::Which::Gpu(ctx).run(&batch);
        for (c, g) in cpu.iter().zip(&gpu) {
            for i in 0..4 {
                let m = Metric::at_corner(Q::TyreContactLossFraction, i);
                let (a, b) = (common::metric(c, m), common::metric(g, m));
                // A sample at the threshold can fall either side in f32: 0.2 % of the window.
                assert!((a - b).abs() <= 2e-3, "{}: cpu {a} gpu {b}", m.name());
                let m = Metric::at_corner(Q::BodyAccelRms, i);
                let (a, b) = (common::metric(c, m), common::metric(g, m));
                assert!((a - b).abs() <= 5e-3 * a, "{}: cpu {a} gpu {b}", m.name());
            }
        }
    }
}

/// `input_wheel` on the bump and random roads: one driven wheel (a four-post rig with one post
/// moving) leaves the others still; unset, they all follow the road; a sine drives the rear
/// right unless told otherwise.
#[test]
fn the_input_wheel_is_applied_on_every_road() {
    use frictionmap::scenario::Scenario;
    let modes_of = |road: &str, wheel: &str| {
        let text = format!(
            "[simulation]\nmodel = \"full_car\"\nroad = \"{road}\"\n{wheel}\nduration = 1.0\nsettle_time = 0.5\n"
        );
        let sc = Scenario::parse(&text, "t.toml").unwrap();
        sc.instances_from_points(&[sc.fixed])[0].modes.input_wheel
    };
    use frictionmap::model::coeffs::ALL_WHEELS;
    assert_eq!(modes_of("sine", ""), RR as u8);
    assert_eq!(modes_of("random", ""), ALL_WHEELS);
    assert_eq!(modes_of("bump", ""), ALL_WHEELS);
    assert_eq!(modes_of("random", "input_wheel = \"fl\""), 0);
    assert_eq!(modes_of("sine", "input_wheel = \"all\""), ALL_WHEELS);

    // On the road: the driven corner's tyre works, the others' tyres only carry the body's
    // motion (and, at the rear left, the rigid axle's), which needs less tyre force than a road
    // under them.
    let run = |road: Road, wheel: u8| {
        let mut s = passive(&[(Param::RoadRms, 0.004), (Param::BumpHeight, 0.02)], road);
        s.modes.input_wheel = wheel;
        s
    };
    let t = common::timing(3.0, 1.0);
    for road in [Road::Random, Road::Iso8608, Road::Bump] {
        let r = common::run_cpu(&[run(road, RR as u8), run(road, ALL_WHEELS)], &t);
        let tyre = |i: usize, corner: &str| {
            common::metric(
                &r[i],
                Metric::from_name(&format!("tyre_force_rms_{corner}")).unwrap(),
            )
        };
        for (corner, share) in [("fl", 0.3), ("fr", 0.3), ("rl", 0.8)] {
            assert!(
                tyre(0, corner) < share * tyre(1, corner),
                "{road:?}: {corner} {} with rr driven against {} with all",
                tyre(0, corner),
                tyre(1, corner)
            );
        }
        assert!(tyre(0, "rr") > 0.3 * tyre(1, "rr"), "{road:?}: rr driven");
    }
}
