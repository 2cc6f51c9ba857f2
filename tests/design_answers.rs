//! Design answers an engineer can sign: `optimise` validates its leading designs on road seeds
//! the search never saw and answers with the best one feasible there (its interval, its
//! quantile, mean + 2 sd and chance-constraint values equal to the statistics of separate runs
//! computed as numpy computes them), flags a variable on a bound of its range, a variable the
//! objective is flat in, and a control law that adds nothing (the control-off reference), on
//! constructed cases whose answer is known; `simulate --seeds N --baseline CASE` writes paired
//! ratios equal to those computed from its per-seed table.

mod common;

use frictionmap::numerics::stats::replicates;
use std::path::Path;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Rows of a CSV as (header, records).
fn table(path: &Path) -> (csv::StringRecord, Vec<csv::StringRecord>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    (h, r.records().map(|r| r.unwrap()).collect())
}

/// An ISO 8608 class C road at 20 m/s, searched on two road seeds. Over b the weighted comfort
/// is best near b = 3.25 and the travel falls as b grows: with the travel bound 0.05 m, the
/// search's best on seeds 1–2 (travel 0.045 m there) reaches 0.056 m on seeds 3–18, and only
/// b ≳ 4.7 holds the bound on the fresh seeds (measured on the CPU reference).
const OVERFIT: &str = r#"
[simulation]
model = "quarter_car"
road = "iso8608"
duration = 4.0
settle_time = 1.0

[parameters]
road_class = 3
vehicle_speed = 20.0

[sweep]
road_seed = [1, 2]

[space]
b = { from = 0.5, to = 5.0 }
"#;

#[test]
fn validation_on_fresh_seeds_rejects_an_overfitted_optimum_and_its_interval_is_that_of_separate_runs(
) {
    let dir = common::scratch_dir("design_answers", "validation");
    let sc = dir.join("iso.toml");
    std::fs::write(&sc, format!("{OVERFIT}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let out = dir.join("out");
    let err = common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args(["--baseline", "passive", "--budget", "60"])
            .args(["--constraint", "max(working_space_peak)<=0.05"])
            // Never binding: their values on the fresh seeds are checked below.
            .args(["--constraint", "p90(working_space_peak)<=1"])
            .args(["--constraint", "mean+2sd(working_space_peak)<=1"])
            .args(["--constraint", "P(working_space_peak>0.045)<=1"])
            .args(["--validate-top", "100", "--backend", "cpu"])
            .args(["--out-dir", &s(&out)]),
    );
    let summary = json(&out.join("summary.json"));
    let v = &summary["validation"];
    // Fresh seeds: the next 16 after the search's largest (2).
    let seeds: Vec<f64> = v["seeds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(seeds, (3..=18).map(f64::from).collect::<Vec<_>>());
    assert_eq!(v["search_best_failed"], true, "{v}");
    assert!(
        err.contains("the search's best design failed validation"),
        "{err}"
    );
    let rank = v["answer_search_rank"].as_u64().unwrap();
    assert!(rank > 1, "the answer is another design: {v}");
    let candidates = v["candidates"].as_array().unwrap();
    let answer = &candidates[rank as usize - 1];
    assert_eq!(answer["feasible"], true);
    // Every leader ranked before the answer fails on the fresh seeds.
    for c in &candidates[..rank as usize - 1] {
        assert_eq!(c["feasible"], false, "{c}");
    }
    let b = answer["design"]["b"].as_f64().unwrap();
    assert_eq!(summary["design"]["b"].as_f64().unwrap(), b);

    // The answer run on its own at each fresh seed (one simulate run): the ratio seed by seed,
    // its mean, standard error and 95 % interval.
    let params = dir.join("fresh.csv");
    let rows: String = seeds.iter().map(|s| format!("{b},{s}\n")).collect();
    std::fs::write(&params, format!("b,road_seed\n{rows}")).unwrap();
    let fresh = dir.join("fresh_out.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--params", &s(&params)])
            .args(["--backend", "cpu", "--out", &s(&fresh)]),
    );
    let (h, recs) = table(&fresh);
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let of = |case: &str, m: &str| -> Vec<f64> {
        recs.iter()
            .filter(|r| &r[col("case")] == case)
            .map(|r| r[col(m)].parse().unwrap())
            .collect()
    };
    let (fd, passive) = (
        of("friction_damper", "body_accel_rms"),
        of("passive", "body_accel_rms"),
    );
    let ratios: Vec<f64> = fd.iter().zip(&passive).map(|(a, p)| a / p).collect();
    let r = replicates(&ratios).unwrap();
    let interval = &answer["interval"];
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    assert!(
        close(interval["mean"].as_f64().unwrap(), r.mean),
        "{interval} against {r:?}"
    );
    assert!(close(interval["se"].as_f64().unwrap(), r.se.unwrap()));
    let (lo, hi) = r.ci95.unwrap();
    assert!(close(interval["ci95"][0].as_f64().unwrap(), lo));
    assert!(close(interval["ci95"][1].as_f64().unwrap(), hi));
    // The constraint re-checked on the fresh seeds is the max over the separate runs.
    let peak = of("friction_damper", "working_space_peak")
        .into_iter()
        .fold(f64::MIN, f64::max);
    let checked = answer["constraints"][0]["value"].as_f64().unwrap();
    assert!(close(checked, peak), "{checked} against {peak}");
    assert!(close(
        answer["constraints"][0]["margin"].as_f64().unwrap(),
        0.05 - peak
    ));
    // The quantile, the safety margin and the chance constraint over the separate runs, as
    // numpy computes them: np.percentile(x, 90) (method "linear": position 0.9 (n − 1)
    // between order statistics), x.mean() + 2 * x.std(ddof=1), np.mean(x > 0.045).
    let mut x = of("friction_damper", "working_space_peak");
    x.sort_by(f64::total_cmp);
    let h = 0.9 * (x.len() - 1) as f64;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    let p90 = x[lo] + frac * (x[lo + 1] - x[lo]);
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let share = x.iter().filter(|&&v| v > 0.045).count() as f64 / n;
    for (k, want) in [(1, p90), (2, mean + 2.0 * sd), (3, share)] {
        let got = answer["constraints"][k]["value"].as_f64().unwrap();
        assert!(
            close(got, want),
            "{}: {got} against {want}",
            answer["constraints"][k]["constraint"]
        );
    }
    assert!(
        share > 0.0 && share < 1.0,
        "the threshold splits the seeds: {share}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A 1.4 Hz or 8 Hz sine road, the balance gain b and a bump height (which a sine road never
/// reads) as the design variables.
fn sine(frequency: f64, amplitude: f64, b_to: f64) -> String {
    format!(
        r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 3.0
settle_time = 1.5

[parameters]
road_amplitude = {amplitude}
road_frequency = {frequency}

[space]
b = {{ from = 0.5, to = {b_to} }}
bump_height = {{ from = 0.01, to = 0.05 }}
{}"#,
        common::FRICTION_VS_PASSIVE
    )
}

fn optimise_cpu(dir: &Path, name: &str, scenario: String) -> (serde_json::Value, String) {
    let sc = dir.join(format!("{name}.toml"));
    std::fs::write(&sc, scenario).unwrap();
    let out = dir.join(name);
    let err = common::succeed(
        common::frictionmap()
            .args(["optimise", &s(&sc), "--metric", "body_accel_rms"])
            .args([
                "--baseline",
                "passive",
                "--budget",
                "40",
                "--backend",
                "cpu",
            ])
            .args(["--out-dir", &s(&out)]),
    );
    (json(&out.join("summary.json")), err)
}

#[test]
fn bounds_flat_variables_and_a_useless_control_law_are_flagged_where_the_answer_is_known() {
    let dir = common::scratch_dir("design_answers", "diagnostics");
    // At the body resonance more friction is better all the way to b = 1.5: the answer sits on
    // the upper bound, and is flagged.
    let (summary, err) = optimise_cpu(&dir, "resonance", sine(1.4, 0.007, 1.5));
    let on = &summary["diagnostics"]["on_bounds"];
    assert_eq!(on.as_array().unwrap().len(), 1, "{on}");
    assert_eq!(
        (on[0]["variable"].as_str(), on[0]["bound"].as_str()),
        (Some("b"), Some("to"))
    );
    assert!(
        err.contains("within 1 % of its [space] bound to = 1.5"),
        "{err}"
    );
    // The sine road never reads the bump height: exactly flat, and said.
    let flat = |summary: &serde_json::Value| -> Vec<String> {
        summary["diagnostics"]["probes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["flat"] == true)
            .map(|p| p["variable"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(flat(&summary), ["bump_height"]);
    for p in summary["diagnostics"]["probes"][1]["changes"]
        .as_array()
        .unwrap()
    {
        assert_eq!(p.as_f64(), Some(0.0));
    }
    // The control matters here: control off (b = 0) is far worse, and no warning says
    // otherwise.
    let off = &summary["references"]["control_off"];
    assert_eq!(off["design"]["b"], 0.0);
    assert!(off["objective"].as_f64().unwrap() > summary["objective"].as_f64().unwrap() + 0.1);
    assert!(!err.contains("adds nothing measurable"), "{err}");

    // At 8 Hz with b ≤ 2 the balance law's demand never opens the valve past its cracking
    // pressure: every b gives the car of b = 0, bit for bit. The objective is flat in b, and
    // the control-off reference equals the answer exactly.
    let (summary, err) = optimise_cpu(&dir, "useless", sine(8.0, 0.002, 2.0));
    assert_eq!(flat(&summary), ["b", "bump_height"]);
    let off = &summary["references"]["control_off"];
    assert_eq!(
        off["objective"],
        summary["validation"]["candidates"][0]["objective"]
    );
    assert!(
        err.contains("the control law adds nothing measurable here"),
        "{err}"
    );
    assert!(summary["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("adds nothing measurable")));
    // The baseline's reference is the passive car itself: ratio 1.
    assert_eq!(summary["references"]["baseline"]["objective"], 1.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn paired_ratios_to_a_baseline_are_those_of_the_per_seed_table() {
    let dir = common::scratch_dir("design_answers", "paired");
    let sc = dir.join("road.toml");
    std::fs::write(
        &sc,
        format!(
            r#"
[simulation]
model = "quarter_car"
road = "iso8608"
duration = 3.0
settle_time = 1.0

[parameters]
road_class = 3
vehicle_speed = 20.0

[sweep]
b = [1.0, 3.0]
{}"#,
            common::FRICTION_VS_PASSIVE
        ),
    )
    .unwrap();
    let out = dir.join("r.csv");
    let err = common::succeed(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--seeds", "5", "--baseline", "passive"])
            .args(["--backend", "cpu", "--out", &s(&out)]),
    );
    assert!(err.contains("r.paired.csv"), "{err}");
    let (h, per_seed) = table(&dir.join("r.seeds.csv"));
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (ph, paired) = table(&dir.join("r.paired.csv"));
    let pcol = |n: &str| ph.iter().position(|c| c == n).unwrap();
    assert_eq!(paired.len(), 2, "one row per design of the friction damper");
    for row in &paired {
        assert_eq!(&row[pcol("case")], "friction_damper");
        assert_eq!(&row[pcol("baseline")], "passive");
        let b = &row[pcol("b")];
        for metric in ["body_accel_wk_rms", "working_space_peak", "tyre_load_ratio"] {
            let of = |case: &str| -> Vec<(String, f64)> {
                per_seed
                    .iter()
                    .filter(|r| &r[col("case")] == case && &r[col("b")] == b)
                    .map(|r| {
                        (
                            r[col("road_seed")].to_string(),
                            r[col(metric)].parse().unwrap(),
                        )
                    })
                    .collect()
            };
            let (fd, base) = (of("friction_damper"), of("passive"));
            assert_eq!(fd.len(), 5);
            let ratios: Vec<f64> = fd
                .iter()
                .zip(&base)
                .map(|((sa, a), (sb, p))| {
                    assert_eq!(sa, sb, "paired on the same road");
                    a / p
                })
                .collect();
            let r = replicates(&ratios).unwrap();
            let got = |c: &str| row[pcol(&format!("{metric}_{c}"))].parse::<f64>().unwrap();
            assert_eq!(got("ratio"), r.mean, "{metric}");
            assert_eq!(got("ratio_se"), r.se.unwrap());
            assert_eq!(got("ratio_ci_low"), r.ci95.unwrap().0);
            assert_eq!(got("ratio_ci_high"), r.ci95.unwrap().1);
        }
        // A metric the passive car has none of has no ratio.
        assert_eq!(&row[pcol("hydraulic_power_mean_ratio")], "");
    }
    for (args, needle) in [
        (
            vec!["--seeds", "3", "--baseline", "pasive"],
            "is not a [[case]]",
        ),
        (
            vec!["--seeds", "3", "--baseline", "passive"],
            "give --out a regular file",
        ),
    ] {
        common::refused(
            common::frictionmap()
                .args(["simulate", &s(&sc), "--backend", "cpu"])
                .args(&args)
                .args(if needle.contains("regular") {
                    vec![]
                } else {
                    vec!["--out".to_string(), s(&dir.join("x.csv"))]
                }),
            needle,
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without a terminal, a run says how far it has got every few seconds and, once its first
/// part is timed, what the rest will take on this backend.
#[test]
fn a_long_run_without_a_terminal_reports_progress() {
    let dir = common::scratch_dir("design_answers", "progress");
    let scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/map_mu_b.toml");
    let started = std::time::Instant::now();
    let err = common::succeed(
        common::frictionmap()
            .args(["map", &s(&scenario), "--x", "mu", "--y", "b"])
            .args(["--metric", "body_accel_rms", "--case", "friction_damper"])
            .args(["--steps", "16", "--backend", "cpu"])
            .args(["--out-dir", &s(&dir.join("map"))]),
    );
    let took = started.elapsed();
    eprintln!("the map took {took:?}");
    // Lines come every 5 s and the timing after 2 s; a machine fast enough to finish sooner
    // has nothing to report.
    if took >= std::time::Duration::from_secs(7) {
        assert!(err.contains("progress: "), "{err}");
        assert!(err.contains("timed on the first"), "{err}");
    }
    if took >= std::time::Duration::from_secs(3) {
        assert!(err.contains("timed on the first"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The new options refuse what they cannot do, naming the option and the value, before any
/// work.
#[test]
fn the_design_options_refuse_bad_input_before_any_work() {
    let dir = common::scratch_dir("design_answers", "refusals");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, sine(1.4, 0.007, 1.5)).unwrap();
    let full = dir.join("full.toml");
    std::fs::write(
        &full,
        "[simulation]\nmodel = \"full_car\"\nroad = \"sine\"\nduration = 1.0\nsettle_time = 0.5\n[space]\nb = { from = 1.0, to = 3.0 }\n",
    )
    .unwrap();
    let base = |scenario: &Path, metric: &str| {
        let mut c = common::frictionmap();
        c.args(["optimise", &s(scenario), "--metric", metric])
            .args(["--backend", "cpu", "--budget", "8"])
            .args(["--out-dir", &s(&dir.join("out"))]);
        c
    };
    let fd = ["--baseline", "passive"];
    for (args, needle) in [
        (vec!["--aggregate", "p>0.4"], "`p>0.4` is not an aggregate"),
        (vec!["--aggregate", "p101"], "outside 0 ≤ p ≤ 100"),
        (
            vec!["--constraint", "P((working_space_peak>0.01))<=0.5"],
            "one pair of parentheses",
        ),
        (
            vec!["--constraint", "max(P(working_space_peak>0.01))<=0.5"],
            "one pair of parentheses",
        ),
        (
            vec!["--report", "working_space_peak,"],
            "an empty metric name",
        ),
        (vec!["--validate-top", "0"], "--validate-top = 0"),
        (
            vec![
                "--method",
                "nsga2",
                "--objectives",
                "hydraulic_power_mean",
                "--validate-seeds",
                "4",
            ],
            "--validate-seeds belongs to the single-objective search",
        ),
        (
            vec![
                "--method",
                "nsga2",
                "--objectives",
                "hydraulic_power_mean",
                "--trace-best",
            ],
            "--trace-best belongs to the single-objective search",
        ),
    ] {
        common::refused(base(&sc, "body_accel_rms").args(fd).args(&args), needle);
    }
    common::refused(
        base(&full, "body_accel_rms_rr").arg("--trace-best"),
        "--trace-best draws the quarter car's",
    );
    assert!(!dir.join("out").join("summary.json").exists());
    // simulate --baseline without --seeds says what it needs.
    common::refused(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--baseline", "passive"])
            .args(["--out", &s(&dir.join("r.csv"))]),
        "it needs --seeds N",
    );
    let _ = std::fs::remove_dir_all(&dir);
}
