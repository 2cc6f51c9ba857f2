//! A result is a function of its instance alone: the random roads are the same function of
//! (seed, time) at every step, each instance takes its own automatic step whatever runs beside
//! it, and `map` and `simulate` give the same value at the same point.

mod common;

use common::{run_cpu_at, spec, timing};
use frictionmap::engine::batch::choose_steps;
use frictionmap::model::coeffs::{build, Coeffs};
use frictionmap::model::random_road::{grid_spacing, stage_samples, track_start};
use frictionmap::model::{Control, Modes, Road};
use frictionmap::params::{Param, ParamValues};
use frictionmap::run::{run_instances, Backend};
use std::process::Command;

fn road_coeffs(road: Road, p: &ParamValues, dt: f64) -> Coeffs {
    build(Modes::quarter_car(Control::Passive, road), p, dt, (0, 1))
}

/// The road of track 0 at every step boundary of `steps` steps of `dt`.
fn road_at_steps(c: &Coeffs, steps: u64) -> Vec<[f64; 3]> {
    let mut g = track_start(c, 0);
    (0..steps)
        .map(|k| stage_samples(c, &mut g, 0, k, false)[0])
        .collect()
}

#[test]
fn a_random_road_is_the_same_function_of_time_at_every_step() {
    for road in [Road::Random, Road::Iso8608] {
        for seed in [1.0, 17.0, 40_000.0] {
            let mut p = ParamValues::default();
            p[Param::RoadSeed] = seed;
            let dt = 5e-5;
            let coarse = road_at_steps(&road_coeffs(road, &p, dt), 40_000);
            // dt/2 and dt/3: every coarse step boundary is a fine one.
            for ratio in [2u64, 3] {
                let fine = road_at_steps(&road_coeffs(road, &p, dt / ratio as f64), 40_000 * ratio);
                let scale = coarse.iter().map(|s| s[0].abs()).fold(0.0, f64::max);
                let rate_scale = coarse.iter().map(|s| s[1].abs()).fold(0.0, f64::max);
                for (k, a) in coarse.iter().enumerate() {
                    let b = fine[k * ratio as usize];
                    // The same grid values and positions to 2⁻⁵³ of a grid step: the road
                    // agrees to rounding, not to interpolation accuracy.
                    assert!(
                        (a[0] - b[0]).abs() <= 1e-12 * scale
                            && (a[1] - b[1]).abs() <= 1e-9 * rate_scale,
                        "{road:?} seed {seed} at t = {:e} s: {a:?} at dt, {b:?} at dt/{ratio}",
                        k as f64 * dt
                    );
                }
            }
        }
    }
}

#[test]
fn a_random_road_has_its_defined_variance() {
    // The grid recursion is exact, so the road's variance at the grid points is the filter's
    // stationary variance: road_rms² for `random`; b²/(2a) for `iso8608` (ż = −a z + b w).
    // 400 s after a 5 s start-up, every 10th grid point: ≈ 4·10⁴ samples with correlation
    // times of a few grid steps; 4 % is several standard errors.
    for road in [Road::Random, Road::Iso8608] {
        let mut p = ParamValues::default();
        p[Param::RoadSeed] = 5.0;
        let h = grid_spacing(road, &p);
        let c = road_coeffs(road, &p, h);
        let samples = road_at_steps(&c, (405.0 / h) as u64);
        let start = (5.0 / h) as usize;
        let z: Vec<f64> = samples[start..].iter().step_by(10).map(|s| s[0]).collect();
        let var = z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64;
        let expected = match road {
            Road::Random => p[Param::RoadRms].powi(2),
            _ => {
                let speed = p[Param::VehicleSpeed];
                let a = 2.0 * std::f64::consts::PI * p[Param::RoadCutOn] * speed;
                let b = std::f64::consts::PI
                    * frictionmap::model::coeffs::ISO_N0
                    * (2.0 * frictionmap::model::coeffs::iso8608_gd0(p[Param::RoadClass]) * speed)
                        .sqrt();
                b * b / (2.0 * a)
            }
        };
        let rel = (var - expected).abs() / expected;
        eprintln!("{road:?}: variance {var:e} against {expected:e} ({rel:.4} off)");
        assert!(
            rel < 0.04,
            "{road:?}: variance {var:e} against {expected:e} ({rel:.3} off, {} samples)",
            z.len()
        );
    }
}

#[test]
fn an_instance_takes_its_own_step_whatever_runs_beside_it() {
    // A soft car alone, and beside a stiff one (a small actuator volume and a stiff oil, whose
    // pressure mode needs a far smaller step): the same step and bit-identical metrics.
    let t = timing(2.0, 0.5);
    let soft = spec(
        Modes::quarter_car(Control::Balance, Road::Random),
        &[(Param::RoadSeed, 3.0)],
    );
    let stiff = spec(
        Modes::quarter_car(Control::Balance, Road::Random),
        &[
            (Param::RoadSeed, 3.0),
            (Param::ActuatorVolume, 2e-6),
            (Param::BulkModulus, 1.4e9),
        ],
    );
    let alone = [soft.clone()];
    let together = [stiff.clone(), soft.clone()];
    let steps_alone = choose_steps(&alone, &t).unwrap();
    let steps_together = choose_steps(&together, &t).unwrap();
    assert!(
        steps_together[0] < steps_together[1],
        "the stiff car should need a smaller step: {steps_together:?}"
    );
    assert_eq!(steps_alone[0], steps_together[1]);
    let a = run_instances(&alone, &steps_alone, &t, &Backend::Cpu, &|_| {}).unwrap();
    let b = run_instances(&together, &steps_together, &t, &Backend::Cpu, &|_| {}).unwrap();
    assert_eq!(a.results[0], b.results[1]);
    assert_eq!(b.results[1].dt, steps_alone[0]);
    // And the stiff one got what it would get alone.
    let c = run_cpu_at(&[stiff], &t, steps_together[0]);
    assert_eq!(c[0], b.results[0]);
}

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch_dir("invariance", name)
}

#[test]
fn map_and_simulate_agree_at_the_same_point() {
    // A random-road map over the oil's bulk modulus and the actuator volume: its points take
    // steps from 3.3e-5 to 1e-4 s. Every point's case metric, re-run alone by `simulate
    // --params`, is the same number to the last digit written.
    let dir = scratch("map");
    let scenario = dir.join("s.toml");
    std::fs::write(
        &scenario,
        r#"
[simulation]
model = "quarter_car"
road = "random"
duration = 2.0
settle_time = 0.5

[parameters]
road_rms = 0.004
road_seed = 3

[space]
bulk_modulus = { from = 2e8, to = 1.4e9, scale = "log" }
actuator_volume = { from = 2e-5, to = 2e-4, scale = "log" }
"#
        .to_string()
            + common::FRICTION_VS_PASSIVE,
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_frictionmap");
    common::succeed(
        Command::new(bin)
            .args([
                "map",
                scenario.to_str().unwrap(),
                "--x",
                "bulk_modulus",
                "--y",
                "actuator_volume",
            ])
            .args([
                "--metric",
                "body_accel_rms",
                "--baseline",
                "passive",
                "--steps",
                "3",
            ])
            .args([
                "--backend",
                "cpu",
                "--out-dir",
                dir.join("map").to_str().unwrap(),
            ]),
    );
    let mut rows = csv::Reader::from_path(dir.join("map/map.csv")).unwrap();
    let header = rows.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (bx, vx, case) = (
        col("bulk_modulus"),
        col("actuator_volume"),
        col("body_accel_rms:friction_damper"),
    );
    let points: Vec<csv::StringRecord> = rows.records().map(|r| r.unwrap()).collect();
    assert_eq!(points.len(), 9);
    let params = dir.join("points.csv");
    let mut w = csv::Writer::from_path(&params).unwrap();
    w.write_record(["bulk_modulus", "actuator_volume"]).unwrap();
    for p in &points {
        w.write_record([&p[bx], &p[vx]]).unwrap();
    }
    w.flush().unwrap();
    let out = dir.join("simulate.csv");
    common::succeed(
        Command::new(bin)
            .args([
                "simulate",
                scenario.to_str().unwrap(),
                "--params",
                params.to_str().unwrap(),
            ])
            .args(["--backend", "cpu", "--out", out.to_str().unwrap()]),
    );
    let mut sim_rows = csv::Reader::from_path(&out).unwrap();
    let sh = sim_rows.headers().unwrap().clone();
    let scol = |name: &str| sh.iter().position(|h| h == name).unwrap();
    let (case_col, metric_col, dt_col) = (scol("case"), scol("body_accel_rms"), scol("dt"));
    let fd: Vec<csv::StringRecord> = sim_rows
        .records()
        .map(|r| r.unwrap())
        .filter(|r| &r[case_col] == "friction_damper")
        .collect();
    assert_eq!(fd.len(), 9);
    let steps: std::collections::BTreeSet<String> =
        fd.iter().map(|r| r[dt_col].to_string()).collect();
    assert!(
        steps.len() > 1,
        "the points should take different steps: {steps:?}"
    );
    for (m, s) in points.iter().zip(&fd) {
        assert_eq!(
            &m[case], &s[metric_col],
            "map and simulate at {} {}",
            &m[bx], &m[vx]
        );
    }
}

#[test]
fn what_a_model_does_not_read_does_not_change_its_result() {
    // model::reads decides which instances a run computes once: resetting every parameter an
    // instance does not read must leave its step and result bit-identical. 300 random passive
    // quarter cars over the whole box, every road.
    let mut rng = frictionmap::explore::design::SplitMix64::new(31);
    let t = timing(1.0, 0.5);
    let mut originals = Vec::new();
    let mut reset = Vec::new();
    for i in 0..300 {
        let mut p = common::random_params(&mut rng);
        // A whole sine period in the 0.5 s window.
        p[Param::RoadFrequency] = 2.0 + 38.0 * rng.next_f64();
        let road = Road::ALL[i % Road::ALL.len()];
        let modes = Modes::quarter_car(Control::Passive, road);
        let s = frictionmap::engine::batch::InstanceSpec {
            case: String::new(),
            modes,
            params: p,
        };
        let mut r = s.clone();
        r.params = frictionmap::model::read_params(modes, &s.params);
        assert_ne!(r.params, s.params);
        originals.push(s);
        reset.push(r);
    }
    let (Ok(a), Ok(b)) = (choose_steps(&originals, &t), choose_steps(&reset, &t)) else {
        panic!("steps");
    };
    assert_eq!(a, b, "a parameter that is not read changed a step");
    let ra = run_instances(&originals, &a, &t, &Backend::Cpu, &|_| {}).unwrap();
    let rb = run_instances(&reset, &b, &t, &Backend::Cpu, &|_| {}).unwrap();
    for (i, (x, y)) in ra.results.iter().zip(&rb.results).enumerate() {
        assert_eq!(x, y, "instance {i}: {:?}", originals[i].modes);
    }
    assert!(
        ra.results
            .iter()
            .filter(|r| r.status == frictionmap::model::Status::Ok)
            .count()
            > 100
    );
}

#[test]
fn a_map_computes_its_baseline_once_and_gets_what_it_would_alone() {
    // A μ–b map: the passive car is the same at every point. 2·3² instances, 3² + 1 computed;
    // every point's baseline equals the passive car run alone.
    let dir = scratch("dedup");
    let bin = env!("CARGO_BIN_EXE_frictionmap");
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/map_mu_b.toml");
    let out = dir.join("map");
    common::succeed(
        Command::new(bin)
            .args([
                "map",
                scenario,
                "--x",
                "mu",
                "--y",
                "b",
                "--metric",
                "body_accel_rms",
            ])
            .args(["--baseline", "passive", "--steps", "3", "--backend", "cpu"])
            .args(["--out-dir", out.to_str().unwrap()]),
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("map.meta.json")).unwrap()).unwrap();
    assert_eq!(meta["instances"], 18);
    assert_eq!(meta["instances_computed"], 10);
    let sc = frictionmap::scenario::Scenario::load(std::path::Path::new(scenario)).unwrap();
    let passive = sc
        .instances_from_points(&[sc.fixed])
        .into_iter()
        .find(|i| i.case == "passive")
        .unwrap();
    let steps = choose_steps(std::slice::from_ref(&passive), &sc.timing).unwrap();
    let alone = run_instances(
        std::slice::from_ref(&passive),
        &steps,
        &sc.timing,
        &Backend::Cpu,
        &|_| {},
    )
    .unwrap();
    let expected =
        alone.results[0].metrics[frictionmap::model::Metric::from_name("body_accel_rms")
            .unwrap()
            .index()]
        .unwrap();
    let mut rows = csv::Reader::from_path(out.join("map.csv")).unwrap();
    let header = rows.headers().unwrap().clone();
    let col = header
        .iter()
        .position(|h| h == "body_accel_rms:passive")
        .unwrap();
    let mut n = 0;
    for r in rows.records() {
        let r = r.unwrap();
        assert_eq!(r[col].parse::<f64>().unwrap(), expected);
        n += 1;
    }
    assert_eq!(n, 9);
}

/// The step limits of a batch are each instance's own: analysing each distinct instance once
/// (equal modes and read parameters) gives every instance the limit it has alone, also where
/// copies differ in parameters their model does not read (the passive car's hydraulics, the
/// drive's car).
#[test]
fn each_instance_has_its_own_step_limit_in_any_batch() {
    use frictionmap::engine::batch::{step_limits, InstanceSpec};
    use frictionmap::model::Demand;
    let mut rng = frictionmap::explore::design::SplitMix64::new(11);
    let all_modes = [
        Modes::quarter_car(Control::Passive, Road::Sine),
        Modes::quarter_car(Control::Balance, Road::Sine),
        Modes::quarter_car(Control::Passive, Road::Random),
        Modes::quarter_car(Control::Balance, Road::Iso8608),
        Modes::hydraulic_drive(Demand::Pressure),
        Modes::full_car(Road::Sine, 0, 1),
    ];
    let t = timing(1.0, 0.5);
    let mut batch = Vec::new();
    for i in 0..120 {
        let modes = all_modes[i % all_modes.len()];
        let params = common::random_params(&mut rng);
        let spec = InstanceSpec {
            case: String::new(),
            modes,
            params,
        };
        // A copy with every parameter the model does not read drawn again.
        let mut copy = spec.clone();
        let other = common::random_params(&mut rng);
        for p in frictionmap::params::PARAMS {
            if !frictionmap::model::reads(modes, p.id) {
                copy.params[p.id] = other[p.id];
            }
        }
        batch.push(spec);
        batch.push(copy);
    }
    let together = step_limits(&batch, &t);
    for (s, l) in batch.iter().zip(&together) {
        let alone = &step_limits(std::slice::from_ref(s), &t)[0];
        assert_eq!(l, alone, "{:?}", s.modes);
    }
}
