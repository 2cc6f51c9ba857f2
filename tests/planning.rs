//! Planning: the step limit that skips modes which cannot bind is the limit of every mode
//! walked; a shard plans only its own part and that part is the slice of the whole plan; a
//! run stays inside a memory cap far below what holding every instance would take.

// `!(x >= limit)` as the planner writes it: a NaN must fail it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod common;

use frictionmap::engine::batch::{instance_modes, InstanceSpec};
use frictionmap::engine::stability::{step_limit, StepLimit, DT_MAX, MARGIN};
use frictionmap::explore::design::SplitMix64;
use frictionmap::model::coeffs::{self, Control, Demand, Modes, Road, Supply};
use frictionmap::model::{ModeEntry, ModelKind, Tyre};
use frictionmap::numerics::rk4::step_limit_along;

/// Every mode computed and walked, the first smallest kept: the definition the planner's
/// shortcut must reproduce bit for bit.
fn every_mode_walked(entries: &[ModeEntry]) -> StepLimit {
    let mut best = StepLimit {
        dt_max: f64::INFINITY,
        rate: 0.0,
        mode: "none",
    };
    for m in ModeEntry::all(entries) {
        let h = MARGIN * step_limit_along(m.re, m.im);
        if !(h >= best.dt_max) {
            best = StepLimit {
                dt_max: if h.is_nan() { 0.0 } else { h },
                rate: (m.re * m.re + m.im * m.im).sqrt(),
                mode: m.name,
            };
        }
    }
    best
}

#[test]
fn the_step_limit_that_skips_modes_is_every_mode_walked() {
    let mut rng = SplitMix64::new(22);
    let pick = |rng: &mut SplitMix64, n: usize| (rng.next_f64() * n as f64) as usize % n;
    let mut with_deferred = 0;
    for i in 0..6000 {
        let model = match i % 10 {
            0 => ModelKind::FullCar,
            1..=3 => ModelKind::HydraulicDrive,
            _ => ModelKind::QuarterCar,
        };
        let modes = Modes {
            model,
            control: Control::ALL[pick(&mut rng, Control::ALL.len())],
            road: Road::ALL[pick(&mut rng, Road::ALL.len())],
            supply: Supply::ALL[pick(&mut rng, Supply::ALL.len())],
            demand: Demand::ALL[pick(&mut rng, Demand::ALL.len())],
            tyre: Tyre::ALL[pick(&mut rng, Tyre::ALL.len())],
            friction: frictionmap::model::FrictionLaw::Smooth,
            input_wheel: pick(&mut rng, 5) as u8,
            friction_mask: pick(&mut rng, 16) as u8,
            corner_laws: [None; 4],
        };
        let s = InstanceSpec {
            case: String::new(),
            modes,
            params: common::random_params(&mut rng),
        };
        let window = coeffs::metrics_window(s.modes, &s.params, DT_MAX, 0.0, 1.0);
        let c = coeffs::build(s.modes, &s.params, DT_MAX, window);
        let entries = instance_modes(&s, &c);
        let fast = step_limit(&entries);
        let slow = every_mode_walked(&entries);
        assert_eq!(
            (fast.dt_max.to_bits(), fast.rate.to_bits(), fast.mode),
            (slow.dt_max.to_bits(), slow.rate.to_bits(), slow.mode),
            "instance {i}: {modes:?}"
        );
        if entries.len() < ModeEntry::all(&entries).len() {
            with_deferred += 1;
        }
    }
    // The draws exercise deferred entries (the hydraulics of most instances).
    assert!(with_deferred > 1000, "{with_deferred}");
}

/// 30 instances of unequal steps (the friction damper takes smaller ones than the passive car,
/// and the passive car repeats for every μ).
const SWEEP: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 0.6
settle_time = 0.1
[parameters]
road_frequency = 4.0
[sweep]
mu = [0.2, 0.4, 0.6]
b = [1.0, 2.0, 3.0, 4.0, 5.0]
"#;

fn scenario_file(dir: &std::path::Path, text: &str) -> std::path::PathBuf {
    let path = dir.join("s.toml");
    std::fs::write(&path, format!("{text}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    path
}

/// The data rows of a CSV table (its header left out).
fn rows(path: &std::path::Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(str::to_string)
        .collect()
}

#[test]
fn a_simulate_shard_plans_the_slice_of_the_whole_plan() {
    use frictionmap::command::simulate::{prepare, run, SimulateArgs};
    use frictionmap::run::shard::Shard;
    use frictionmap::run::Backend;
    let dir = common::scratch_dir("planning", "simulate-shards");
    let sc = scenario_file(&dir, SWEEP);
    let whole_csv = dir.join("whole.csv");
    let whole = prepare(
        &sc,
        &SimulateArgs {
            out: Some(&whole_csv),
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap();
    let n = whole.job.instances.len();
    assert_eq!(n, 30);
    let whole_instances = whole.job.instances.instances(0..n).unwrap();
    let whole_steps = whole.steps.clone();
    let whole_hash = whole.content_hash.clone();
    assert!(
        whole_steps.iter().any(|&dt| dt != whole_steps[0]),
        "the instances take different steps"
    );
    run(whole, &Backend::Cpu, &|_| {}).unwrap();
    let whole_rows = rows(&whole_csv);
    // Several counts, one of them above the number of instances (empty shards).
    for count in [1, 3, 7, 41] {
        let mut covered = 0;
        for index in 0..count {
            let out = dir.join(format!("part-{count}-{index}.csv"));
            let plan = prepare(
                &sc,
                &SimulateArgs {
                    out: Some(&out),
                    shard: Some(Shard { index, count }),
                    ..Default::default()
                },
                &|_| {},
            )
            .unwrap();
            let range = plan.shard.as_ref().unwrap().range.clone();
            assert_eq!(range.start, covered, "{index}/{count}");
            covered = range.end;
            assert_eq!(plan.content_hash, whole_hash, "{index}/{count}");
            // The same instances with the same steps, each step bit for bit.
            let m = plan.job.instances.len();
            assert_eq!(m, range.len());
            assert_eq!(
                plan.job.instances.instances(0..m).unwrap(),
                whole_instances[range.clone()].to_vec(),
                "{index}/{count}"
            );
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                bits(&plan.steps),
                bits(&whole_steps[range.clone()]),
                "{index}/{count}"
            );
            if m == 0 {
                // Nothing to plan or run: an empty shard costs nothing.
                assert_eq!(plan.cost.instances, 0);
                continue;
            }
            assert_eq!(plan.cost.instances, m as u64);
            // The same rows.
            run(plan, &Backend::Cpu, &|_| {}).unwrap();
            assert_eq!(rows(&out), whole_rows[range].to_vec(), "{index}/{count}");
        }
        assert_eq!(covered, n, "{count} shards cover the run");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Two [space] axes and a baseline: the study shards' points.
const SPACE: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 0.6
settle_time = 0.1
[parameters]
road_frequency = 4.0
[space]
mu = { from = 0.2, to = 0.6 }
b = { from = 1.0, to = 5.0 }
"#;

#[test]
fn a_study_shard_evaluates_the_slice_of_the_whole_study() {
    use frictionmap::explore::sensitivity::{design, Method, Settings};
    use frictionmap::explore::study::{evaluate_source, Objective, PartOf, PointSource};
    use frictionmap::run::shard::Shard;
    use frictionmap::run::Backend;
    let sc = frictionmap::scenario::Scenario::parse(
        &format!("{SPACE}{}", common::FRICTION_VS_PASSIVE),
        "s.toml",
    )
    .unwrap();
    let objective = Objective::resolve(&sc, "body_accel_rms", None, Some("passive")).unwrap();
    let grid = frictionmap::explore::map::grid(&sc, "mu", "b", 5).unwrap();
    let sobol = design(
        &sc,
        &Settings {
            method: Method::Sobol,
            samples: 4,
            levels: 4,
            seed: 1,
            bootstrap: 10,
        },
    )
    .unwrap();
    let quiet = |_: usize, _: usize| {};
    let studies: [(&str, &dyn PointSource); 2] = [("map", &grid), ("sensitivity", &sobol)];
    for (name, points) in studies {
        let n = points.len();
        let (whole, _) = evaluate_source(&sc, &objective, points, &Backend::Cpu, &quiet).unwrap();
        let (work, hash) =
            frictionmap::explore::shard::work_and_hash(&sc, &objective, points, name).unwrap();
        for count in [1, 3, 7, n + 5] {
            let mut covered = 0;
            for index in 0..count {
                let range = Shard { index, count }.range(&work);
                assert_eq!(range.start, covered, "{name} {index}/{count}");
                covered = range.end;
                if range.is_empty() {
                    continue;
                }
                let part = PartOf {
                    inner: points,
                    range: range.clone(),
                };
                let (evals, _) =
                    evaluate_source(&sc, &objective, &part, &Backend::Cpu, &quiet).unwrap();
                // Bit for bit: the CPU reference, each instance at its own step.
                let bits = |e: &[frictionmap::explore::study::Evaluation]| {
                    e.iter().map(|e| e.value.to_bits()).collect::<Vec<_>>()
                };
                assert_eq!(bits(&evals), bits(&whole[range]), "{name} {index}/{count}");
            }
            assert_eq!(covered, n, "{name}: {count} shards cover the study");
        }
        // The hash covers every point: another design gives another one.
        let (_, other) = frictionmap::explore::shard::work_and_hash(
            &sc,
            &objective,
            &PartOf {
                inner: points,
                range: 0..n - 1,
            },
            name,
        )
        .unwrap();
        assert_ne!(hash, other, "{name}");
    }
}

/// Runs `args` under a cap on the process's data segment and private writable mappings
/// (RLIMIT_DATA, which the allocator's heap and mmaps count against); `None` where the cap
/// cannot be set here.
fn run_capped(args: &[&str], cap_bytes: u64) -> Option<std::process::Output> {
    use std::os::unix::process::CommandExt;
    let mut cmd = common::frictionmap();
    cmd.args(args);
    // SAFETY: setrlimit is async-signal-safe and touches nothing of the parent's state; it
    // runs in the child between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            let limit = libc::rlimit {
                rlim_cur: cap_bytes,
                rlim_max: cap_bytes,
            };
            if libc::setrlimit(libc::RLIMIT_DATA, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    match cmd.output() {
        Ok(out) => Some(out),
        Err(e) => {
            eprintln!(
                "SKIPPED: RLIMIT_DATA cannot be set here ({e}); the memory caps are not tested"
            );
            None
        }
    }
}

/// Holding every instance (as runs did before they streamed) took 888 MB for 10⁵ instances
/// and 2.9 GB for a 1000 × 1000 map (about 270 MB at 300 × 300); streamed, a run holds a batch
/// (2¹⁴ instances on the CPU reference, about 80 MiB) and its output's rows. Both runs below
/// pass at 100 MiB and fail at 80 MiB on the project's machine: the cap leaves them 44 % over
/// what they need.
const MEMORY_CAP: u64 = 144 << 20;

#[test]
fn a_large_simulate_and_map_run_inside_a_memory_cap() {
    let dir = common::scratch_dir("planning", "memory-cap");
    // 10⁵ design points and a 300 × 300 map at 10 ms windows: a second or two of work each.
    let short = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 0.01
settle_time = 0.0
[parameters]
road_frequency = 100.0
[space]
mu = { from = 0.2, to = 0.6 }
b = { from = 1.0, to = 5.0 }
"#;
    let designed = dir.join("design.toml");
    std::fs::write(
        &designed,
        format!("{short}[design]\nmethod = \"lhs\"\nsamples = 100000\nseed = 1\n"),
    )
    .unwrap();
    let mapped = scenario_file(&dir, short);
    let table = dir.join("design.csv");
    let out_dir = dir.join("map");
    let runs: [(&str, Vec<&str>); 2] = [
        (
            "simulate of 10⁵ instances",
            vec![
                "simulate",
                designed.to_str().unwrap(),
                "--backend",
                "cpu",
                "--out",
                table.to_str().unwrap(),
            ],
        ),
        (
            "300 × 300 map",
            vec![
                "map",
                mapped.to_str().unwrap(),
                "--x",
                "mu",
                "--y",
                "b",
                "--metric",
                "body_accel_rms",
                "--baseline",
                "passive",
                "--case",
                "friction_damper",
                "--steps",
                "300",
                "--backend",
                "cpu",
                "--out-dir",
                out_dir.to_str().unwrap(),
            ],
        ),
    ];
    for (what, args) in &runs {
        let Some(out) = run_capped(args, MEMORY_CAP) else {
            return;
        };
        assert!(
            out.status.success(),
            "{what} under {} MiB: {}",
            MEMORY_CAP >> 20,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(rows(&table).len(), 100_000);
    assert_eq!(rows(&out_dir.join("map.csv")).len(), 90_000);
    // The cap bites: the same run with a tenth of it fails.
    let _ = std::fs::remove_file(&table);
    if let Some(out) = run_capped(&runs[0].1, MEMORY_CAP / 10) {
        assert!(
            !out.status.success(),
            "a {} MiB cap did not stop the run, so the cap tests nothing",
            (MEMORY_CAP / 10) >> 20
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
