//! Replicates (`--seeds N`): the mean, standard error and 95 % interval of N road
//! realisations equal those computed from N separate runs, a map's values (and so its
//! break-even contour) are those means, and bad requests are refused with one clear message.

mod common;

use frictionmap::numerics::stats::replicates;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch_dir("replicates", name)
}

/// A table as rows of column → cell.
fn table(path: &Path) -> Vec<HashMap<String, String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            h.iter()
                .zip(rec.iter())
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

fn num(row: &HashMap<String, String>, col: &str) -> f64 {
    row.get(col)
        .unwrap_or_else(|| panic!("no column {col}: {row:?}"))
        .parse()
        .unwrap_or_else(|_| panic!("{col} = {:?} is not a number", row[col]))
}

const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "random"
duration = 3.0
settle_time = 0.5

[parameters]
road_rms = 0.003
road_cutoff = 10.0
road_seed = 7

[space]
mu = { from = 0.1, to = 0.5 }
b = { from = 1.0, to = 3.0 }
"#;

/// The scenario with its two cases.
fn scenario() -> String {
    format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)
}

const SEEDS: usize = 4;

#[test]
fn replicates_summarise_the_separate_runs_and_a_map_draws_their_mean() {
    let dir = scratch("summary");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, scenario()).unwrap();
    let s = |p: &Path| p.to_str().unwrap().to_string();
    // Two points of the μ–b plane, every one on SEEDS roads.
    let points = dir.join("points.csv");
    std::fs::write(&points, "mu,b\n0.1,1.0\n0.5,3.0\n").unwrap();
    let out = dir.join("seeds.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--params", &s(&points)])
            .args([
                "--seeds",
                &SEEDS.to_string(),
                "--backend",
                "cpu",
                "--out",
                &s(&out),
            ]),
    );
    // The same instances with road_seed = 7 … 10 as explicit rows, one run.
    let separate = dir.join("separate.csv");
    let mut rows = String::from("mu,b,road_seed\n");
    for (mu, b) in [("0.1", "1.0"), ("0.5", "3.0")] {
        for k in 0..SEEDS {
            rows += &format!("{mu},{b},{}\n", 7 + k);
        }
    }
    std::fs::write(&separate, rows).unwrap();
    let alone = dir.join("alone.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--params", &s(&separate)])
            .args(["--backend", "cpu", "--out", &s(&alone)]),
    );
    let summary = table(&out);
    let per_seed = table(&dir.join("seeds.seeds.csv"));
    let alone = table(&alone);
    assert_eq!(summary.len(), 4, "2 points × 2 cases");
    assert_eq!(per_seed.len(), 4 * SEEDS);
    assert_eq!(alone.len(), 4 * SEEDS);
    let meta = std::fs::read_to_string(dir.join("seeds.meta.json")).unwrap();
    assert!(
        meta.contains("\"seeds\": 4") && meta.contains("\"instances\": 16"),
        "{meta}"
    );
    for (i, row) in summary.iter().enumerate() {
        assert_eq!(row["road_seed"], "7");
        assert_eq!(row["seeds"], SEEDS.to_string());
        // Instance i of the summary is rows i·N … i·N + N − 1 of the separate run: the same
        // case, point and seeds 7 … 10.
        let group = &alone[i * SEEDS..(i + 1) * SEEDS];
        for (k, r) in group.iter().enumerate() {
            assert_eq!((&r["case"], &r["mu"]), (&row["case"], &row["mu"]));
            assert_eq!(r["road_seed"], (7 + k).to_string());
            let seeded = &per_seed[i * SEEDS + k];
            assert_eq!(seeded["road_seed"], r["road_seed"]);
            assert_eq!(seeded["instance"], i.to_string());
            assert_eq!(seeded["body_accel_rms"], r["body_accel_rms"]);
        }
        for metric in ["body_accel_rms", "working_space_rms", "tyre_force_rms"] {
            let values: Vec<f64> = group.iter().map(|r| num(r, metric)).collect();
            let want = replicates(&values).unwrap();
            let (lo, hi) = want.ci95.unwrap();
            // Both sides are f64 sums of the same numbers written to round-trip.
            for (col, v) in [
                (metric.to_string(), want.mean),
                (format!("{metric}_se"), want.se.unwrap()),
                (format!("{metric}_ci_low"), lo),
                (format!("{metric}_ci_high"), hi),
            ] {
                let got = num(row, &col);
                assert!(
                    (got - v).abs() <= 1e-12 * v.abs(),
                    "{col} of instance {i}: {got} against {v} from the separate runs"
                );
            }
        }
    }

    // A 2 × 2 map over the same two corners: each cell's ratio is the mean over the seeds of
    // the seed-by-seed ratio, with that mean's interval; the contour is drawn from these.
    common::succeed(
        common::frictionmap()
            .args(["map", &s(&sc), "--x", "mu", "--y", "b", "--steps", "2"])
            .args(["--metric", "body_accel_rms", "--baseline", "passive"])
            .args(["--seeds", &SEEDS.to_string(), "--backend", "cpu"])
            .args(["--out-dir", &s(&dir.join("map"))]),
    );
    let cells = table(&dir.join("map/map.csv"));
    let label = "body_accel_rms/passive";
    for (mu, b) in [("0.1", "1.0"), ("0.5", "3.0")] {
        let cell = cells
            .iter()
            .find(|c| {
                num(c, "mu") == mu.parse::<f64>().unwrap()
                    && num(c, "b") == b.parse::<f64>().unwrap()
            })
            .unwrap();
        let of = |case: &str| -> Vec<f64> {
            alone
                .iter()
                .filter(|r| r["case"] == case && r["mu"] == mu && r["b"] == b)
                .map(|r| num(r, "body_accel_rms"))
                .collect()
        };
        let ratios: Vec<f64> = of("friction_damper")
            .iter()
            .zip(of("passive"))
            .map(|(a, p)| a / p)
            .collect();
        let want = replicates(&ratios).unwrap();
        let (lo, hi) = want.ci95.unwrap();
        for (col, v) in [
            (label.to_string(), want.mean),
            (format!("{label}_se"), want.se.unwrap()),
            (format!("{label}_ci_low"), lo),
            (format!("{label}_ci_high"), hi),
        ] {
            let got = num(cell, &col);
            assert!(
                (got - v).abs() <= 1e-12 * v.abs(),
                "map {col} at μ = {mu}, b = {b}: {got} against {v}"
            );
        }
    }
    let meta = std::fs::read_to_string(dir.join("map/map.meta.json")).unwrap();
    assert!(meta.contains("\"seeds\": 4"), "{meta}");
    let svg = std::fs::read_to_string(dir.join("map/map.svg")).unwrap();
    assert!(
        svg.contains("mean of 4 seeds"),
        "the map says it shows a mean"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `simulate` and expects exit code 2 with one message holding every needle.
fn refused(dir: &Path, scenario: &str, extra: &[&str], needles: &[&str]) {
    let sc = dir.join("bad.toml");
    std::fs::write(&sc, scenario).unwrap();
    let out = dir.join("bad.csv");
    let o = common::frictionmap()
        .args([
            "simulate",
            sc.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(extra)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
    assert_eq!(err.matches("error:").count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{extra:?}: message lacks {n:?}: {err}");
    }
    assert!(!out.exists(), "no output for a refused run");
}

#[test]
fn impossible_replicates_are_refused_by_name() {
    let dir = scratch("refused");
    refused(
        &dir,
        SCENARIO,
        &["--seeds", "1"],
        &["--seeds = 1", "2 ≤ seeds ≤ 1000"],
    );
    refused(&dir, &scenario(), &["--seeds", "1001"], &["--seeds = 1001"]);
    refused(&dir, &scenario(), &["--seeds", "-3"], &["--seeds"]);
    let sine = scenario().replace("road = \"random\"", "road = \"sine\"");
    refused(
        &dir,
        &sine,
        &["--seeds", "3"],
        &["random road", "road = \"sine\""],
    );
    let swept = format!("{}\n[sweep]\nroad_seed = [1, 2]\n", scenario());
    refused(
        &dir,
        &swept,
        &["--seeds", "3"],
        &["road_seed", "the [sweep]"],
    );
    let high = scenario().replace("road_seed = 7", "road_seed = 16777214");
    refused(&dir, &high, &["--seeds", "3"], &["16777216", "bound"]);
    let cased = scenario().replace(
        "damping_ratio = 0.25",
        "damping_ratio = 0.25\nroad_seed = 2",
    );
    refused(&dir, &cased, &["--seeds", "3"], &["[[case]] \"passive\""]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sensitivity_study_on_replicates_reports_each_sample_s_standard_error() {
    let dir = scratch("sensitivity");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, scenario()).unwrap();
    let out = dir.join("sens");
    common::succeed(
        common::frictionmap()
            .args(["sensitivity", sc.to_str().unwrap(), "--method", "morris"])
            .args(["--samples", "2", "--metric", "body_accel_rms"])
            .args([
                "--case",
                "friction_damper",
                "--seeds",
                "3",
                "--backend",
                "cpu",
            ])
            .args(["--out-dir", out.to_str().unwrap()]),
    );
    let samples = table(&out.join("samples.csv"));
    assert_eq!(samples.len(), 2 * 3, "r (d + 1) points");
    for s in &samples {
        let (v, se) = (num(s, "body_accel_rms"), num(s, "body_accel_rms_se"));
        assert!(
            v > 0.0 && se > 0.0 && se < v,
            "mean {v}, standard error {se}"
        );
    }
    let meta = std::fs::read_to_string(out.join("sensitivity.meta.json")).unwrap();
    assert!(
        meta.contains("\"seeds\": 3") && meta.contains("\"instances\": 18"),
        "{meta}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
