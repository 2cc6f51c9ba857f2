//! A run computes instances that are equal in everything their model reads once
//! ([`InstanceSpec::computed_key`]). These tests hold that de-duplication to its definition
//! through the public run path: two instances that differ in one mode or in one parameter the
//! model reads are both computed, and every row of a batch equals the row of its instance run
//! alone, in `simulate`, `map`, `sensitivity` and `optimise`.

mod common;

use frictionmap::engine::batch::{choose_steps, InstanceSpec};
use frictionmap::model::coeffs::{ALL_WHEELS, DEFAULT_FRICTION_MASK};
use frictionmap::model::{Control, Demand, ModelKind, Modes, Road, Supply, Tyre};
use frictionmap::params::{Param, ValueKind, PARAMS};
use frictionmap::run::{run_instances, Backend};
use std::process::Command;

fn t() -> frictionmap::engine::batch::Timing {
    // A whole bump (5 Hz) and sine period (10 Hz) in the window.
    common::timing(0.4, 0.0)
}

/// Runs `batch` in one call and each instance in a call of its own; every row must be the
/// alone row bit for bit. Returns how many distinct instances the batch computed.
fn rows_equal_alone(batch: &[InstanceSpec], what: &str) -> usize {
    let t = t();
    let steps = choose_steps(batch, &t).unwrap_or_else(|e| panic!("{what}: {}", e.message));
    let together = run_instances(batch, &steps, &t, &Backend::Cpu, &|_| {}).unwrap();
    for (i, s) in batch.iter().enumerate() {
        let one = std::slice::from_ref(s);
        let alone = run_instances(one, &steps[i..=i], &t, &Backend::Cpu, &|_| {}).unwrap();
        assert_eq!(
            together.results[i], alone.results[0],
            "{what}: instance {i} ({:?}) differs from its run alone",
            s.modes
        );
    }
    together.computed
}

/// The modes that differ from `base` in exactly one field, one list per field.
fn one_field_changes(base: Modes) -> Vec<(&'static str, Vec<Modes>)> {
    let mut out: Vec<(&'static str, Vec<Modes>)> = Vec::new();
    let with = |f: &dyn Fn(&mut Modes)| {
        let mut m = base;
        f(&mut m);
        m
    };
    out.push((
        "control",
        Control::ALL
            .iter()
            .map(|&v| with(&|m| m.control = v))
            .collect(),
    ));
    out.push((
        "road",
        Road::ALL.iter().map(|&v| with(&|m| m.road = v)).collect(),
    ));
    out.push((
        "supply",
        Supply::ALL
            .iter()
            .map(|&v| with(&|m| m.supply = v))
            .collect(),
    ));
    out.push((
        "demand",
        Demand::ALL
            .iter()
            .map(|&v| with(&|m| m.demand = v))
            .collect(),
    ));
    out.push((
        "tyre",
        Tyre::ALL.iter().map(|&v| with(&|m| m.tyre = v)).collect(),
    ));
    if base.model == ModelKind::FullCar {
        out.push((
            "input_wheel",
            (0..=ALL_WHEELS)
                .map(|v| with(&|m| m.input_wheel = v))
                .collect(),
        ));
        out.push((
            "friction_mask",
            [0u8, 1, 6, DEFAULT_FRICTION_MASK, 15]
                .iter()
                .map(|&v| with(&|m| m.friction_mask = v))
                .collect(),
        ));
    }
    out
}

#[test]
fn instances_that_differ_in_one_mode_are_each_computed() {
    // Every field of Modes, every value, on each model: a pair that differs in one field is
    // two instances, whatever the field (the tyre law was once left out of the key, and a
    // unilateral tyre got the linear one's row).
    let bases = [
        Modes::quarter_car(Control::Passive, Road::Bump),
        Modes::quarter_car(Control::Balance, Road::Bump),
        Modes::hydraulic_drive(Demand::Pressure),
        Modes::full_car(Road::Bump, ALL_WHEELS, DEFAULT_FRICTION_MASK),
    ];
    let mut p = common::params(&[(Param::BumpHeight, 0.05), (Param::RoadFrequency, 10.0)]);
    p[Param::BumpFrequency] = 5.0;
    let mut pairs = 0;
    p[Param::RoadFrequency] = 10.0;
    for base in bases {
        for (field, variants) in one_field_changes(base) {
            for &v in &variants {
                if v == base {
                    continue;
                }
                let a = InstanceSpec {
                    case: "a".into(),
                    modes: base,
                    params: p,
                };
                let b = InstanceSpec {
                    modes: v,
                    ..a.clone()
                };
                let what = format!("{:?} against {field} of {v:?}", base);
                assert_eq!(rows_equal_alone(&[a, b], &what), 2, "{what}: merged");
                pairs += 1;
            }
        }
    }
    // The pairs above: 4 models' control (every other law), road, supply, demand and tyre
    // changes, and the full car's wheels and dampers.
    assert_eq!(
        pairs,
        4 * (Control::ALL.len() - 1 + 3 + 1 + 1 + 1) + 4 + 4,
        "pairs"
    );
}

/// A value of `p` inside its bounds other than the default.
fn other_value(p: &frictionmap::params::ParamSpec) -> f64 {
    let d = p.default;
    let v = match p.kind {
        ValueKind::Integer => {
            if d + 1.0 <= p.max {
                d + 1.0
            } else {
                d - 1.0
            }
        }
        ValueKind::Real => {
            let up = if d == 0.0 {
                1e-3 * p.max.min(1.0)
            } else {
                d * 1.1
            };
            if up <= p.max && up >= p.min {
                up
            } else {
                d * 0.9
            }
        }
    };
    assert!(v != d && p.check(v).is_ok(), "{}: {v}", p.name);
    v
}

#[test]
fn instances_that_differ_in_one_read_parameter_are_each_computed() {
    // Every parameter, on a model that reads it (model::reads): the friction-damper quarter
    // car reads every parameter (conservatively), the passive one its own and its road's.
    let mut checked = 0;
    for road in Road::ALL {
        for control in Control::ALL {
            let modes = Modes::quarter_car(*control, *road);
            for spec in PARAMS {
                if !frictionmap::model::reads(modes, spec.id) {
                    continue;
                }
                if control.has_friction_damper() && *road != Road::Bump {
                    // Each parameter once on the friction damper (the bump road), and the
                    // road parameters on every road.
                    if spec.group != frictionmap::params::Group::RoadInput {
                        continue;
                    }
                }
                let a = common::spec(
                    modes,
                    &[
                        (Param::BumpHeight, 0.05),
                        (Param::BumpFrequency, 5.0),
                        (Param::RoadFrequency, 10.0),
                    ],
                );
                let mut b = a.clone();
                b.params[spec.id] = other_value(spec);
                let what = format!("{} of {:?}", spec.name, modes);
                let Ok(steps) = choose_steps(&[a.clone(), b.clone()], &t()) else {
                    // A changed value the step cannot serve within its limits is refused
                    // for the pair and alone alike; nothing is merged.
                    continue;
                };
                assert_eq!(steps.len(), 2);
                assert_eq!(rows_equal_alone(&[a, b], &what), 2, "{what}: merged");
                checked += 1;
            }
        }
    }
    assert!(checked >= PARAMS.len(), "{checked} parameters checked");
}

#[test]
fn random_batches_with_near_copies_give_every_instance_its_own_row() {
    // Random instances over the whole box, each followed by copies that differ in one random
    // mode or parameter (and exact copies, which must merge): every row is the alone row.
    let mut rng = frictionmap::explore::design::SplitMix64::new(2024);
    let mut batch = Vec::new();
    for i in 0..24 {
        let road = Road::ALL[i % Road::ALL.len()];
        let control = Control::ALL[(i / 4) % 2];
        let mut modes = Modes::quarter_car(control, road);
        modes.tyre = Tyre::ALL[(i / 8) % 2];
        let mut p = common::random_params(&mut rng);
        p[Param::RoadFrequency] = 2.0 + 30.0 * rng.next_f64();
        let s = InstanceSpec {
            case: format!("c{i}"),
            modes,
            params: p,
        };
        let mut copy = s.clone();
        copy.case = "copy".into();
        let mut tyre = s.clone();
        tyre.modes.tyre = match s.modes.tyre {
            Tyre::Linear => Tyre::Unilateral,
            Tyre::Unilateral => Tyre::Linear,
        };
        let mut param = s.clone();
        let spec = &PARAMS[(rng.next_f64() * PARAMS.len() as f64) as usize % PARAMS.len()];
        param.params[spec.id] = common::random_value(&mut rng, spec);
        batch.extend([s, copy, tyre, param]);
    }
    // Instances the automatic step refuses (a corner of the box) leave the batch.
    let t = t();
    batch.retain(|s| choose_steps(std::slice::from_ref(s), &t).is_ok());
    assert!(batch.len() > 60, "{} instances left", batch.len());
    let computed = rows_equal_alone(&batch, "random batch");
    assert!(computed < batch.len(), "exact copies are computed once");
}

fn scratch(name: &str) -> std::path::PathBuf {
    common::scratch_dir("dedup", name)
}

/// A bump scenario with two cases that differ only in the tyre law, or with one of them.
fn tyre_scenario(dir: &std::path::Path, cases: &[&str], space: bool) -> std::path::PathBuf {
    let mut text = String::from(
        "[simulation]\nmodel = \"quarter_car\"\ncontrol = \"passive\"\nroad = \"bump\"\nduration = 1.0\nsettle_time = 0.0\n\n[parameters]\nbump_height = 0.05\n\n",
    );
    if space {
        text.push_str("[space]\nspring_rate = { from = 10000, to = 14000 }\ndamping_ratio = { from = 0.2, to = 0.4 }\n\n");
    }
    for c in cases {
        text.push_str(&format!("[[case]]\nname = \"{c}\"\ntyre = \"{c}\"\n\n"));
    }
    let path = dir.join(format!("{}-{space}.toml", cases.join("-")));
    std::fs::write(&path, text).unwrap();
    path
}

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_frictionmap"))
}

fn column(path: &std::path::Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let i = r
        .headers()
        .unwrap()
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("{}: no column {name}", path.display()));
    r.records()
        .map(|x| x.unwrap()[i].parse::<f64>().unwrap())
        .collect()
}

#[test]
fn simulate_gives_a_tyre_case_its_own_row_in_a_batch() {
    // The reported fault: on a 50 mm bump the unilateral case carried the linear one's
    // body_accel_min (−8.80 against −7.66 alone).
    let dir = scratch("simulate");
    let both = tyre_scenario(&dir, &["linear", "unilateral"], false);
    let alone = tyre_scenario(&dir, &["unilateral"], false);
    for backend in ["cpu", "gpu"] {
        if backend == "gpu" && common::gpu().is_none() {
            continue;
        }
        let run = |scenario: &std::path::Path, out: &str| {
            let out = dir.join(format!("{backend}-{out}.csv"));
            let err = common::succeed(bin().args(["simulate", scenario.to_str().unwrap()]).args([
                "--backend",
                backend,
                "--specialise",
                "modes",
                "--out",
                out.to_str().unwrap(),
            ]));
            (column(&out, "body_accel_min"), err)
        };
        let (b, err) = run(&both, "both");
        let (a, _) = run(&alone, "alone");
        assert!(!err.contains("1 distinct instances"), "{err}");
        assert_eq!(b[1], a[0], "{backend}: the unilateral row in the batch");
        assert_ne!(b[0], b[1], "{backend}: the two tyre laws give one row");
    }
}

#[test]
fn studies_give_a_tyre_case_against_its_baseline_its_own_value() {
    // map, sensitivity and optimise with --case unilateral --baseline linear: the ratio is
    // the quotient of each case run alone, not 1 (what merging the two cases gave).
    let dir = scratch("studies");
    let both = tyre_scenario(&dir, &["linear", "unilateral"], true);
    let metric = "body_accel_min";
    let ratio = format!("{metric}/linear");
    let common_args = [
        "--metric",
        metric,
        "--case",
        "unilateral",
        "--baseline",
        "linear",
        "--backend",
        "cpu",
    ];
    // map: 3×3 points, each against simulate at that point.
    let map = dir.join("map");
    common::succeed(
        bin()
            .args(["map", both.to_str().unwrap(), "--x", "spring_rate"])
            .args(["--y", "damping_ratio", "--steps", "3"])
            .args(common_args)
            .args(["--out-dir", map.to_str().unwrap()]),
    );
    let values = column(&map.join("map.csv"), &ratio);
    assert_eq!(values.len(), 9);
    // sensitivity: a few Morris trajectories.
    let sens = dir.join("sens");
    common::succeed(
        bin()
            .args(["sensitivity", both.to_str().unwrap(), "--method", "morris"])
            .args(["--samples", "2"])
            .args(common_args)
            .args(["--out-dir", sens.to_str().unwrap()]),
    );
    let samples = sens.join("samples.csv");
    let sampled = column(&samples, &ratio);
    // optimise: a short search; its best design's objective.
    let opt = dir.join("opt");
    common::succeed(
        bin()
            .args(["optimise", both.to_str().unwrap(), "--budget", "8"])
            .args(common_args)
            .args(["--out-dir", opt.to_str().unwrap()]),
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(opt.join("summary.json")).unwrap()).unwrap();
    let best = summary["objective"]
        .as_f64()
        .unwrap_or_else(|| panic!("no objective in {summary}"));
    // Each value against the two cases simulated alone at the same design.
    let check = |params: &[(&str, f64)], got: f64, what: &str| {
        let rows = dir.join("point.csv");
        let mut text = params.iter().map(|p| p.0).collect::<Vec<_>>().join(",");
        text.push('\n');
        text.push_str(
            &params
                .iter()
                .map(|p| format!("{:?}", p.1))
                .collect::<Vec<_>>()
                .join(","),
        );
        text.push('\n');
        std::fs::write(&rows, text).unwrap();
        let mut value = [0.0; 2];
        for (k, case) in ["linear", "unilateral"].iter().enumerate() {
            let one = tyre_scenario(&dir, &[case], false);
            let out = dir.join(format!("point-{case}.csv"));
            common::succeed(
                bin()
                    .args(["simulate", one.to_str().unwrap(), "--backend", "cpu"])
                    .args(["--params", rows.to_str().unwrap(), "--force"])
                    .args(["--out", out.to_str().unwrap()]),
            );
            value[k] = column(&out, metric)[0];
        }
        let expected = value[1] / value[0];
        assert!(
            (got - expected).abs() <= 1e-12 * expected.abs(),
            "{what}: {got} where the cases alone give {expected}"
        );
        assert!(
            (got - 1.0).abs() > 1e-3,
            "{what}: {got}: the tyre laws merged"
        );
    };
    let springs = column(&map.join("map.csv"), "spring_rate");
    let dampings = column(&map.join("map.csv"), "damping_ratio");
    for i in [0, 4, 8] {
        check(
            &[("spring_rate", springs[i]), ("damping_ratio", dampings[i])],
            values[i],
            &format!("map point {i}"),
        );
    }
    let s_springs = column(&samples, "spring_rate");
    let s_dampings = column(&samples, "damping_ratio");
    check(
        &[
            ("spring_rate", s_springs[0]),
            ("damping_ratio", s_dampings[0]),
        ],
        sampled[0],
        "sensitivity sample 0",
    );
    let best_params = opt.join("best_params.csv");
    let b_spring = column(&best_params, "spring_rate")[0];
    let b_damping = column(&best_params, "damping_ratio")[0];
    check(
        &[("spring_rate", b_spring), ("damping_ratio", b_damping)],
        best,
        "optimise's best",
    );
}
