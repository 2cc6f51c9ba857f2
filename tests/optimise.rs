//! `frictionmap optimise` on the model: the best design satisfies its constraint when
//! re-simulated, beats the best point of a Sobol' design of the same budget, and its files
//! reproduce: `simulate --params best_params.csv` gives best.csv byte for byte.

mod common;

use frictionmap::explore::optimise::{
    evaluate, optimise, Aggregate, Constraint, Problem, Settings,
};
use frictionmap::explore::study::Objective;
use frictionmap::run::Backend;
use frictionmap::scenario::Scenario;

const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 4.0
settle_time = 2.0

[parameters]
road_amplitude = 0.007

[sweep]
road_frequency = [1.2, 2.0]

[space]
b = { from = 0.5, to = 5.0 }
actuator_volume = { from = 2e-5, to = 1e-3, scale = "log" }
"#;

fn scenario_text() -> String {
    format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)
}

#[test]
fn the_optimum_is_feasible_and_beats_a_sobol_design_of_the_same_budget() {
    let sc = Scenario::parse(&scenario_text(), "opt.toml").unwrap();
    let objective = Objective::resolve(&sc, "body_accel_rms", None, Some("passive")).unwrap();
    let constraint = Constraint::parse("working_space_peak<=0.011").unwrap();
    let problem = Problem::new(&sc, objective, Aggregate::Mean, vec![constraint.clone()]).unwrap();
    // Measured: 0.64358 against the Sobol' design's 0.64459 (one run, 25 generations of 6
    // after an initial design of 6). Started from the centre instead, CMA-ES settled in the
    // other basin at 0.64672 and lost.
    // The passive car reads neither design variable: refused, not searched.
    let passive = Objective::resolve(&sc, "body_accel_rms", Some("passive"), None).unwrap();
    let refused = Problem::new(&sc, passive, Aggregate::Mean, vec![]).unwrap_err();
    assert!(
        refused
            .message
            .contains("`b` in the [space] is not read by case \"passive\""),
        "{}",
        refused.message
    );
    let budget = 150;
    let settings = Settings {
        budget,
        population: None,
        seed: 3,
        concurrent: 6,
        keep: 5,
    };
    let backend = Backend::Cpu;
    let lambda0 = 6;
    let out = optimise(&sc, &problem, &settings, lambda0, &backend, &|_, _| {}).unwrap();
    assert_eq!(out.evaluations, budget);
    let best = out.best.expect("a feasible design");
    // Re-simulated on its own, the design keeps its objective and its constraint.
    let (again, _) = evaluate(&sc, &problem, std::slice::from_ref(&best.unit), &backend).unwrap();
    assert!(again[0].feasible(), "{:?}", again[0]);
    assert_eq!(again[0].objective, best.objective);
    assert!(again[0].constraint_values[0] <= 0.011);
    // A Sobol' design of the same budget, its best feasible point.
    let unit = frictionmap::explore::sobol(budget, 2, 3).unwrap();
    let (sobol, _) = evaluate(&sc, &problem, &unit, &backend).unwrap();
    let sobol_best = sobol
        .iter()
        .filter(|e| e.feasible())
        .map(|e| e.objective)
        .fold(f64::INFINITY, f64::min);
    eprintln!(
        "CMA-ES {} against the Sobol' design's {sobol_best} ({} runs, {} generations)",
        best.objective,
        out.runs,
        out.history.len()
    );
    assert!(best.objective <= sobol_best);
    // The history is the search's own: evaluations grow, the best never worsens.
    assert!(out
        .history
        .windows(2)
        .all(|w| w[1].evaluations > w[0].evaluations
            && w[1].best.partial_cmp(&w[0].best) != Some(std::cmp::Ordering::Greater)));
    assert!(
        out.history[0].sigma.is_nan(),
        "the initial Sobol' design has no σ"
    );
    // The same seed gives the same search.
    let again = optimise(&sc, &problem, &settings, lambda0, &backend, &|_, _| {}).unwrap();
    // (Debug text: the initial design's σ is NaN, which no NaN equals.)
    assert_eq!(format!("{:?}", again.history), format!("{:?}", out.history));
}

/// The same search on the GPU (f32) and on the CPU reference (f64) from the same seed: the
/// designs each reaches, re-simulated on the reference, have objectives within the GPU parity
/// tolerance of each other (tests/gpu.rs: 0.5 % relative on a metric; here a mean of ratios).
/// Measured on lavapipe: both searches took the same path to the same design, 0.6438836 re-
/// simulated (0.6438835 in f32 in the GPU's own search).
#[test]
fn gpu_and_cpu_searches_from_one_seed_reach_designs_of_the_same_objective() {
    if common::gpu().is_none() {
        return;
    }
    let gpu = Backend::open(frictionmap::run::BackendChoice::Gpu, &mut None).unwrap();
    let sc = Scenario::parse(&scenario_text(), "opt.toml").unwrap();
    let objective = Objective::resolve(&sc, "body_accel_rms", None, Some("passive")).unwrap();
    let constraint = Constraint::parse("working_space_peak<=0.011").unwrap();
    let problem = Problem::new(&sc, objective, Aggregate::Mean, vec![constraint]).unwrap();
    let settings = Settings {
        budget: 90,
        population: None,
        seed: 5,
        concurrent: 6,
        keep: 5,
    };
    let run = |backend: &Backend| {
        optimise(&sc, &problem, &settings, 6, backend, &|_, _| {})
            .unwrap()
            .best
            .expect("a feasible design")
    };
    let (on_gpu, on_cpu) = (run(&gpu), run(&Backend::Cpu));
    let resimulated = |unit: &[f64]| {
        let (e, _) = evaluate(&sc, &problem, &[unit.to_vec()], &Backend::Cpu).unwrap();
        assert!(e[0].feasible(), "{:?}", e[0]);
        e[0].objective
    };
    let (g, c) = (resimulated(&on_gpu.unit), resimulated(&on_cpu.unit));
    eprintln!(
        "GPU search {g} (in its own search {}), CPU search {c}",
        on_gpu.objective
    );
    assert!((g - c).abs() <= 0.005 * c, "GPU {g} against CPU {c}");
    // The GPU's own value of its design is within the parity tolerance of the reference's.
    assert!((on_gpu.objective - g).abs() <= 0.005 * g);
}

#[test]
fn the_files_reproduce_and_an_impossible_constraint_reports_no_design() {
    let dir = common::scratch_dir("optimise", "files");
    let sc = dir.join("opt.toml");
    std::fs::write(&sc, scenario_text()).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let out = dir.join("out");
    common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args([
                "--baseline",
                "passive",
                "--budget",
                "24",
                "--population",
                "6",
            ])
            .args([
                "--constraint",
                "working_space_peak<=0.011",
                "--backend",
                "cpu",
            ])
            .args(["--out-dir", &s(&out)]),
    );
    for f in [
        "best.csv",
        "best_params.csv",
        "summary.json",
        "history.csv",
        "convergence.png",
        "convergence.svg",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"feasible\": true") && summary.contains("\"evaluations\": 24"),
        "{summary}"
    );
    best_params_reproduce_best(&sc, &out, &dir.join("again.csv"));
    let history = std::fs::read_to_string(out.join("history.csv")).unwrap();
    assert_eq!(history.lines().count(), 1 + 4, "{history}");

    // The reference: the scenario's own design (the defaults b = 2, V_t = 1e-4 m³), whose
    // objective is the mean over the sweep of the ratio in the scenario's own simulate run.
    let json: serde_json::Value = serde_json::from_str(&summary).unwrap();
    let reference = &json["reference"];
    assert_eq!(reference["design"]["b"], 2.0);
    assert_eq!(reference["design"]["actuator_volume"], 1e-4);
    let plain = dir.join("plain.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--backend", "cpu"])
            .args(["--out", &s(&plain)]),
    );
    let mut rdr = csv::Reader::from_path(&plain).unwrap();
    let h = rdr.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (icase, iacc) = (col("case"), col("body_accel_rms"));
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    let value = |case: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| &r[icase] == case)
            .map(|r| r[iacc].parse().unwrap())
            .collect()
    };
    let (fd, passive) = (value("friction_damper"), value("passive"));
    let mean = fd.iter().zip(&passive).map(|(a, b)| a / b).sum::<f64>() / fd.len() as f64;
    let got = reference["objective"].as_f64().unwrap();
    assert!(
        (got / mean - 1.0).abs() < 1e-6,
        "reference {got} against {mean}"
    );

    // No design can keep the travel under a micrometre: none is reported, and the earlier
    // run's best design in the same folder is gone.
    let none = out.clone();
    common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args([
                "--budget",
                "12",
                "--population",
                "6",
                "--case",
                "friction_damper",
            ])
            .args([
                "--constraint",
                "working_space_peak<=1e-6",
                "--backend",
                "cpu",
            ])
            // The folder holds the run before: replaced only with --force.
            .args(["--out-dir", &s(&none), "--force"]),
    );
    let summary = std::fs::read_to_string(none.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"feasible\": false") && summary.contains("\"design\": null"),
        "{summary}"
    );
    assert!(!none.join("best.csv").exists());

    let fd = "friction_damper";
    for (args, needle) in [
        (
            vec!["--case", fd, "--constraint", "working_space_peek<=1"],
            "did you mean",
        ),
        (vec!["--case", fd, "--budget", "0"], "--budget = 0"),
        (vec!["--case", fd, "--population", "1"], "--population = 1"),
        (
            vec![
                "--constraint",
                "actuator_pressure_mean<=1e5",
                "--case",
                "passive",
            ],
            "does not apply",
        ),
        (
            vec!["--case", "passive", "--baseline", "passive"],
            "both \"passive\"",
        ),
        (
            vec![
                "--case",
                fd,
                "--method",
                "nsga2",
                "--objectives",
                "hydraulic_power_mean",
                "--budget",
                "2",
            ],
            "too small for a front",
        ),
    ] {
        common::refused(
            common::frictionmap()
                .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
                .args(["--backend", "cpu", "--out-dir", &s(&dir.join("bad"))])
                .args(&args),
            needle,
        );
    }
    // A scenario the outputs would overwrite, a whole-number design variable, a case that
    // pins a design variable: refused before anything runs, no file written.
    let trap = dir.join("trap");
    std::fs::create_dir_all(&trap).unwrap();
    std::fs::write(trap.join("summary.json"), scenario_text()).unwrap();
    let seeded = scenario_text().replace(
        "b = { from = 0.5, to = 5.0 }",
        "road_seed = { from = 0, to = 9 }",
    );
    std::fs::write(dir.join("seeded.toml"), seeded).unwrap();
    let pinned = scenario_text().replace("damping_ratio = 0.0", "damping_ratio = 0.0\nb = 2.0");
    std::fs::write(dir.join("pinned.toml"), pinned).unwrap();
    for (scenario, out_dir, needle) in [
        (trap.join("summary.json"), trap.clone(), "is the scenario"),
        (dir.join("seeded.toml"), dir.join("o1"), "whole number"),
        (
            dir.join("pinned.toml"),
            dir.join("o2"),
            "a design variable of the [space]",
        ),
    ] {
        common::refused(
            common::frictionmap()
                .args([
                    "optimise",
                    &s(&scenario),
                    "--metric",
                    "body_accel_rms",
                    "--case",
                    fd,
                ])
                .args([
                    "--budget",
                    "8",
                    "--backend",
                    "cpu",
                    "--out-dir",
                    &s(&out_dir),
                ]),
            needle,
        );
    }
    assert_eq!(
        std::fs::read_to_string(trap.join("summary.json")).unwrap(),
        scenario_text()
    );
    assert!(!dir.join("o1").exists() && !dir.join("o2").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_two_objective_front_is_non_dominated_and_feasible() {
    let dir = common::scratch_dir("optimise", "front");
    let sc = dir.join("opt.toml");
    std::fs::write(&sc, scenario_text()).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let out = dir.join("out");
    common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args(["--baseline", "passive", "--method", "nsga2"])
            .args(["--objectives", "hydraulic_power_mean"])
            .args(["--budget", "40", "--population", "8", "--backend", "cpu"])
            .args(["--constraint", "working_space_peak<=0.011"])
            .args(["--out-dir", &s(&out)]),
    );
    let text = std::fs::read_to_string(out.join("pareto.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "b,actuator_volume,mean_body_accel_rms_over_passive,mean_hydraulic_power_mean,max_working_space_peak,feasible"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(!rows.is_empty());
    for a in &rows {
        assert!(a[4] <= 0.011 && a[5] == 1.0, "feasible: {a:?}");
        for b in &rows {
            let dominates = b[2] <= a[2] && b[3] <= a[3] && (b[2] < a[2] || b[3] < a[3]);
            assert!(!dominates, "{b:?} dominates {a:?}");
        }
    }
    // The pictures: the front of two objectives and the convergence of the first.
    let nonempty = |name: &str| std::fs::metadata(out.join(name)).is_ok_and(|m| m.len() > 0);
    for name in [
        "front.png",
        "front.svg",
        "convergence.png",
        "convergence.svg",
    ] {
        assert!(nonempty(name), "{name}");
    }
    let svg = std::fs::read_to_string(out.join("front.svg")).unwrap();
    assert!(svg.contains("non-dominated designs"), "the front's legend");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"method\": \"nsga2\"")
            && summary.contains(&format!("\"front_size\": {}", rows.len())),
        "{summary}"
    );
    // Three objectives into the same folder: pairwise panels, and the two-objective picture
    // of the run before is gone.
    common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args(["--baseline", "passive", "--method", "nsga2"])
            .args(["--objectives", "hydraulic_power_mean,working_space_peak"])
            .args(["--budget", "16", "--population", "8", "--backend", "cpu"])
            .args(["--out-dir", &s(&out), "--force"]),
    );
    for name in ["front-1-2.svg", "front-1-3.svg", "front-2-3.png"] {
        assert!(nonempty(name), "{name}");
    }
    assert!(!out.join("front.png").exists() && !out.join("front.svg").exists());
    for (args, needle) in [
        (
            vec!["--method", "nsga2", "--objectives", "hydraulic_power_meen"],
            "did you mean",
        ),
        (
            vec!["--method", "nsga2", "--objectives", "body_accel_rms"],
            "already the --metric",
        ),
        (
            vec!["--method", "nsga2", "--objectives", "a,b,c"],
            "two or three objectives",
        ),
        (vec!["--method", "nsga2"], "name the further objectives"),
        (
            vec![
                "--method",
                "nsga2",
                "--objectives",
                "hydraulic_power_mean,hydraulic_power_mean",
            ],
            "names `hydraulic_power_mean` twice",
        ),
        (
            vec!["--population", "50", "--budget", "3"],
            "is more than --budget = 3",
        ),
        (
            vec!["--objectives", "hydraulic_power_mean"],
            "add --method nsga2",
        ),
    ] {
        common::refused(
            common::frictionmap()
                .args([
                    "optimise",
                    &s(&sc),
                    "--metric",
                    "body_accel_rms",
                    "--case",
                    "friction_damper",
                ])
                .args(["--backend", "cpu", "--out-dir", &s(&dir.join("bad"))])
                .args(&args),
            needle,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `optimise --shard K/N` is an independent search from seed --seed + K: shard 1 of 2 finds
/// exactly what an unsharded run from that seed finds, and its summary records the shard.
#[test]
fn an_optimise_shard_is_the_search_from_its_own_seed() {
    let dir = common::scratch_dir("optimise", "shard");
    let sc = dir.join("opt.toml");
    std::fs::write(&sc, scenario_text()).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let run = |out: &str, extra: &[&str]| {
        let out = dir.join(out);
        common::succeed(
            common::frictionmap()
                .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
                .args([
                    "--baseline",
                    "passive",
                    "--budget",
                    "16",
                    "--population",
                    "8",
                ])
                .args(["--backend", "cpu", "--out-dir", &s(&out)])
                .args(extra),
        );
        let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let shard = run("shard1", &["--seed", "5", "--shard", "1/2"]);
    let alone = run("seed6", &["--seed", "6"]);
    assert_eq!(shard["seed"], 6);
    assert_eq!(shard["shard"]["index"], 1);
    assert_eq!(shard["shard"]["count"], 2);
    assert_eq!(shard["shard"]["base_seed"], 5);
    assert_eq!(shard["design"], alone["design"]);
    assert_eq!(shard["objective"], alone["objective"]);
    assert!(shard["objective"].as_f64().is_some(), "{shard}");
    let other = run("shard0", &["--seed", "5", "--shard", "0/2"]);
    assert_eq!(other["seed"], 5);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--seeds N`: every design is evaluated on N road realisations and its objective is the mean
/// over them of its value on each (a ratio taken seed by seed), the same number N separate
/// single-seed runs of that design give; a constraint aggregates over the seeds. With a
/// [sweep] the seeds belong in it, and a road without a seed has none to vary: both refused.
#[test]
fn with_seeds_each_design_is_the_mean_of_its_single_seed_runs() {
    let dir = common::scratch_dir("optimise", "seeds");
    let text = format!(
        "[simulation]\nmodel = \"quarter_car\"\nroad = \"random\"\nduration = 2.0\nsettle_time = 1.0\n\
         [parameters]\nroad_seed = 5\n[space]\nb = {{ from = 0.5, to = 5.0 }}\n{}",
        common::FRICTION_VS_PASSIVE
    );
    let sc = dir.join("opt.toml");
    std::fs::write(&sc, &text).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let out = dir.join("out");
    common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args(["--baseline", "passive", "--seeds", "3"])
            .args(["--budget", "8", "--population", "4"])
            .args(["--constraint", "working_space_peak<=1"])
            .args(["--backend", "cpu", "--out-dir", &s(&out)]),
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["seeds"], 3, "{summary}");
    assert_eq!(summary["conditions"], 3, "{summary}");
    let b = summary["design"]["b"].as_f64().expect("a design");
    // The answer on the search's roads (best.csv's), against the design on each road alone.
    let objective = summary["on_search_conditions"]["objective"]
        .as_f64()
        .unwrap();
    // The design on each road alone, through simulate.
    let mut ratios = Vec::new();
    let mut peaks = Vec::new();
    for seed in 5..8 {
        let params = dir.join(format!("p{seed}.csv"));
        std::fs::write(&params, format!("b,road_seed\n{b},{seed}\n")).unwrap();
        let table = dir.join(format!("s{seed}.csv"));
        common::succeed(
            common::frictionmap()
                .args(["simulate", &s(&sc), "--params", &s(&params)])
                .args(["--backend", "cpu", "--out", &s(&table)]),
        );
        let mut rdr = csv::Reader::from_path(&table).unwrap();
        let h = rdr.headers().unwrap().clone();
        let col = |n: &str| h.iter().position(|c| c == n).unwrap();
        let (icase, iacc, ipeak) = (
            col("case"),
            col("body_accel_rms"),
            col("working_space_peak"),
        );
        let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
        let of = |case: &str, i: usize| -> f64 {
            rows.iter().find(|r| &r[icase] == case).unwrap()[i]
                .parse()
                .unwrap()
        };
        ratios.push(of("friction_damper", iacc) / of("passive", iacc));
        peaks.push(of("friction_damper", ipeak));
    }
    let mean = ratios.iter().sum::<f64>() / 3.0;
    assert!(
        (objective / mean - 1.0).abs() < 1e-12,
        "objective {objective} against the mean {mean} of {ratios:?}"
    );
    // The seeds differ, or the test would not tell a mean from one road.
    assert!(
        ratios[0] != ratios[1] && ratios[1] != ratios[2],
        "{ratios:?}"
    );
    let peak = summary["on_search_conditions"]["constraints"][0]["value"]
        .as_f64()
        .unwrap();
    let worst = peaks.iter().copied().fold(f64::MIN, f64::max);
    assert!(
        (peak / worst - 1.0).abs() < 1e-12,
        "{peak} against {peaks:?}"
    );
    // best_params.csv holds the design on each road, and simulate reproduces best.csv from it.
    let best_params = std::fs::read_to_string(out.join("best_params.csv")).unwrap();
    assert_eq!(
        best_params.lines().next(),
        Some("b,road_seed"),
        "{best_params}"
    );
    assert_eq!(best_params.lines().count(), 4, "{best_params}");
    best_params_reproduce_best(&sc, &out, &dir.join("again.csv"));

    let refuse = |text: &str, needle: &str| {
        let sc = dir.join("refused.toml");
        std::fs::write(&sc, text).unwrap();
        common::refused(
            common::frictionmap()
                .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
                .args(["--baseline", "passive", "--seeds", "3", "--budget", "8"])
                .args(["--backend", "cpu", "--out-dir", &s(&dir.join("refused"))]),
            needle,
        );
    };
    refuse(
        &text.replace("[space]", "[sweep]\nvehicle_speed = [10.0, 20.0]\n[space]"),
        "--seeds with a [sweep]",
    );
    refuse(
        &text.replace("\"random\"", "\"sine\""),
        "--seeds needs a random road",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `simulate SCENARIO --params best_params.csv` writes best.csv byte for byte (on the CPU
/// reference, into `again`).
fn best_params_reproduce_best(
    sc: &std::path::Path,
    out: &std::path::Path,
    again: &std::path::Path,
) {
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    common::succeed(
        common::frictionmap()
            .args([
                "simulate",
                &s(sc),
                "--params",
                &s(&out.join("best_params.csv")),
            ])
            .args(["--backend", "cpu", "--out", &s(again)]),
    );
    assert_eq!(
        std::fs::read(again).unwrap(),
        std::fs::read(out.join("best.csv")).unwrap()
    );
}
