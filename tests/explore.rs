//! Exploration on the simulator: Sobol' indices recomputed from samples.csv equal indices.csv, an
//! ignored parameter gets ST = 0, a map's break-even contour sits where direct simulations say,
//! and bad designs are refused with clear messages.

use frictionmap::explore::map;
use frictionmap::explore::sensitivity::{self, Method, Settings};
use frictionmap::explore::sobol_analyze;
use frictionmap::explore::study::{evaluate, Objective};
use frictionmap::plot::contour_segments;
use frictionmap::run::Backend;
use frictionmap::scenario::Scenario;
use std::process::Command;

const PASSIVE_SPACE: &str = r#"
[simulation]
model = "quarter_car"
control = "passive"
road = "sine"
duration = 2.0
settle_time = 1.0
[parameters]
road_frequency = 3.0
[space]
damping_ratio = { from = 0.1, to = 0.5 }
spring_rate = { from = 8000.0, to = 20000.0 }
k_ls = { from = 0.5, to = 2.5 }
"#;

fn parse_csv(bytes: &[u8]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_reader(bytes);
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

#[test]
fn indices_recomputed_from_samples_csv_equal_indices_csv_and_ignored_parameters_get_zero() {
    let sc = Scenario::parse(PASSIVE_SPACE, "passive_space").unwrap();
    let objective = Objective::resolve(&sc, "body_accel_rms", None, None).unwrap();
    let settings = Settings {
        method: Method::Sobol,
        samples: 32,
        levels: 4,
        seed: 7,
        bootstrap: 200,
    };
    let result = sensitivity::run(&sc, &objective, &settings, &Backend::Cpu, &|_, _| {}).unwrap();
    let (sh, samples) = parse_csv(&result.samples_csv().unwrap());
    let (ih, indices) = parse_csv(&result.indices_csv().unwrap());
    assert_eq!(
        sh,
        [
            "sample",
            "matrix",
            "damping_ratio",
            "spring_rate",
            "k_ls",
            "body_accel_rms"
        ]
    );
    assert_eq!(ih, ["parameter", "index", "value", "ci_low", "ci_high"]);
    assert_eq!(samples.len(), 32 * (3 + 2));
    // Recompute from the file alone.
    let out = |m: &str| -> Vec<f64> {
        samples
            .iter()
            .filter(|r| r[1] == m)
            .map(|r| r[5].parse().unwrap())
            .collect()
    };
    let names = ["damping_ratio", "spring_rate", "k_ls"];
    let f_ab: Vec<Vec<f64>> = names.iter().map(|n| out(&format!("AB:{n}"))).collect();
    let again = sobol_analyze(&out("A"), &out("B"), &f_ab, 200, 7).unwrap();
    let value = |p: &str, idx: &str| -> (f64, f64, f64) {
        let r = indices.iter().find(|r| r[0] == p && r[1] == idx).unwrap();
        (
            r[2].parse().unwrap(),
            r[3].parse().unwrap(),
            r[4].parse().unwrap(),
        )
    };
    for (i, n) in names.iter().enumerate() {
        assert_eq!(
            value(n, "S1"),
            (again.s1[i], again.s1_ci[i].0, again.s1_ci[i].1),
            "{n} S1"
        );
        assert_eq!(
            value(n, "ST"),
            (again.st[i], again.st_ci[i].0, again.st_ci[i].1),
            "{n} ST"
        );
    }
    // k_ls belongs to the valve, which the passive car does not have: its total index is 0.
    assert_eq!(value("k_ls", "ST").0, 0.0);
    assert!(value("damping_ratio", "ST").0 > 0.05 && value("spring_rate", "ST").0 > 0.05);
}

const MU_B_MAP: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 5.0
settle_time = 2.5
[parameters]
road_frequency = 1.4
[space]
mu = { from = 0.05, to = 0.8 }
b = { from = 0.5, to = 5.0 }
[[case]]
name = "friction_damper"
control = "balance"
damping_ratio = 0.0
[[case]]
name = "passive"
control = "passive"
damping_ratio = 0.25
"#;

#[test]
fn break_even_contour_sits_where_direct_simulations_say() {
    let sc = Scenario::parse(MU_B_MAP, "mu_b").unwrap();
    let objective = Objective::resolve(&sc, "body_accel_rms", None, Some("passive")).unwrap();
    assert_eq!(objective.case.as_deref(), Some("friction_damper"));
    let m = map::run(&sc, &objective, "mu", "b", 6, &Backend::Cpu, &|_, _| {}).unwrap();
    let segments = contour_segments(&m.xs, &m.ys, &m.values(), 1.0, false, false);
    assert!(!segments.is_empty(), "the map holds a break-even contour");
    let (dx, dy) = (m.xs[1] - m.xs[0], m.ys[1] - m.ys[0]);
    // Probe across three segments: half a cell either side along the segment's normal.
    let mut probes = Vec::new();
    for s in segments.iter().step_by((segments.len() / 3).max(1)).take(3) {
        let (mx, my) = (0.5 * (s[0].0 + s[1].0), 0.5 * (s[0].1 + s[1].1));
        let (tx, ty) = ((s[1].0 - s[0].0) / dx, (s[1].1 - s[0].1) / dy);
        let len = (tx * tx + ty * ty).sqrt();
        let (nx, ny) = (-ty / len, tx / len);
        for side in [-0.5, 0.5] {
            let mut p = sc.fixed;
            p[frictionmap::params::Param::Mu] = mx + side * nx * dx;
            p[frictionmap::params::Param::B] = my + side * ny * dy;
            probes.push(p);
        }
    }
    let (values, _) = evaluate(&sc, &objective, &probes, &Backend::Cpu, &|_, _| {}).unwrap();
    for pair in values.chunks(2) {
        let (a, b) = (pair[0].value, pair[1].value);
        assert!(
            (a - 1.0) * (b - 1.0) < 0.0,
            "ratios {a} and {b} either side of the contour straddle 1"
        );
    }
}

/// A map over a frequency band: each cell's output is the aggregate over the [sweep] of the
/// ratios a map at each frequency alone gives (the same instances, so exactly), and the
/// columns say so.
#[test]
fn a_map_over_a_sweep_aggregates_the_maps_at_each_condition() {
    use frictionmap::explore::optimise::Aggregate;
    let band = MU_B_MAP.replace(
        "road_frequency = 1.4\n",
        "road_frequency = 1.4\n[sweep]\nroad_frequency = [1.0, 2.0, 3.0]\n",
    );
    let sc = Scenario::parse(&band, "band").unwrap();
    let plain = Objective::resolve(&sc, "body_accel_rms", None, Some("passive")).unwrap();
    let params = [
        frictionmap::params::Param::Mu,
        frictionmap::params::Param::B,
    ];
    for aggregate in [Aggregate::Max, Aggregate::Mean] {
        let objective = plain.clone().over_sweep(&sc, aggregate, &params).unwrap();
        let m = map::run(&sc, &objective, "mu", "b", 3, &Backend::Cpu, &|_, _| {}).unwrap();
        let at: Vec<Vec<f64>> = [1.0, 2.0, 3.0]
            .iter()
            .map(|f| {
                let one =
                    MU_B_MAP.replace("road_frequency = 1.4", &format!("road_frequency = {f}"));
                let sc1 = Scenario::parse(&one, "one").unwrap();
                let o = Objective::resolve(&sc1, "body_accel_rms", None, Some("passive")).unwrap();
                map::run(&sc1, &o, "mu", "b", 3, &Backend::Cpu, &|_, _| {})
                    .unwrap()
                    .values()
                    .into_iter()
                    .flatten()
                    .collect()
            })
            .collect();
        let values: Vec<f64> = m.values().into_iter().flatten().collect();
        for (k, v) in values.iter().enumerate() {
            let expected = aggregate.of(&[at[0][k], at[1][k], at[2][k]]);
            assert_eq!(*v, expected, "cell {k}, {}", aggregate.name());
        }
        let (h, _) = parse_csv(&m.csv().unwrap());
        let name = aggregate.name();
        assert_eq!(
            h[2..],
            [
                format!("{name}(body_accel_rms/passive)"),
                format!("{name}(body_accel_rms):friction_damper"),
                format!("{name}(body_accel_rms):passive"),
            ]
        );
    }
    // A map axis that is also swept, --seeds with a sweep, --aggregate without one: refused.
    let swept_axis = plain.clone().over_sweep(
        &sc,
        Aggregate::Mean,
        &[frictionmap::params::Param::RoadFrequency],
    );
    assert!(swept_axis
        .unwrap_err()
        .message
        .contains("`road_frequency` is both studied and a condition of the [sweep]"));
    let with_seeds = frictionmap::explore::study::Objective {
        seeds: 4,
        ..plain.clone()
    }
    .over_sweep(&sc, Aggregate::Mean, &params);
    assert!(with_seeds
        .unwrap_err()
        .message
        .contains("list the road_seed values in the [sweep]"));
    let (code, err, _) = cli(
        &[
            "map",
            "--x",
            "mu",
            "--y",
            "b",
            "--metric",
            "body_accel_rms",
            "--baseline",
            "passive",
            "--aggregate",
            "max",
        ],
        MU_B_MAP,
        "aggregate",
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--aggregate combines the [sweep]'s conditions"),
        "{err}"
    );
    // A swept parameter asked for as a map axis is told to move, not to gain a range.
    let (code, err, _) = cli(
        &[
            "map",
            "--x",
            "mu",
            "--y",
            "road_frequency",
            "--metric",
            "body_accel_rms",
            "--baseline",
            "passive",
        ],
        &band,
        "swept-axis",
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("is a condition of the scenario's [sweep]"),
        "{err}"
    );
    // A metric's unambiguous beginning is suggested whole.
    let (code, err, _) = cli(
        &["map", "--x", "mu", "--y", "b", "--metric", "body_accel_wk"],
        MU_B_MAP,
        "prefix",
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("did you mean `body_accel_wk_rms`"), "{err}");
}

/// A case that sets a swept parameter sees one value at every condition: map and optimise say
/// so on standard error and in their metadata.
#[test]
fn a_case_that_sets_a_swept_parameter_is_warned_of() {
    let swept = MU_B_MAP.replace(
        "road_frequency = 1.4\n",
        "road_frequency = 1.4\n[sweep]\ndamping_ratio = [0.1, 0.9]\n",
    );
    let needle =
        "case `friction_damper` sets `damping_ratio` = 0, which replaces the [sweep] condition";
    let (code, err, dir) = cli(
        &[
            "map",
            "--x",
            "mu",
            "--y",
            "b",
            "--metric",
            "body_accel_rms",
            "--baseline",
            "passive",
            "--steps",
            "2",
        ],
        &swept,
        "swept-case-map",
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(needle), "{err}");
    let meta = std::fs::read_to_string(dir.join("out/map.meta.json")).unwrap();
    assert!(meta.contains(needle), "{meta}");
    let (code, err, dir) = cli(
        &[
            "optimise",
            "--metric",
            "body_accel_rms",
            "--baseline",
            "passive",
            "--budget",
            "4",
            "--population",
            "2",
        ],
        &swept,
        "swept-case-optimise",
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains(needle), "{err}");
    let summary = std::fs::read_to_string(dir.join("out/summary.json")).unwrap();
    assert!(summary.contains(needle), "{summary}");
}

fn cli(args: &[&str], scenario: &str, name: &str) -> (Option<i32>, String, std::path::PathBuf) {
    let dir =
        std::env::temp_dir().join(format!("frictionmap-explore-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let sc = dir.join("scenario.toml");
    std::fs::write(&sc, scenario).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .args(args)
        .arg(&sc)
        .arg("--backend")
        .arg("cpu")
        .arg("--out-dir")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        dir,
    )
}

#[test]
fn bad_designs_get_clear_errors() {
    let sobol = [
        "sensitivity",
        "--method",
        "sobol",
        "--metric",
        "body_accel_rms",
        "--samples",
        "100",
    ];
    let (code, err, _) = cli(&sobol, PASSIVE_SPACE, "pow2");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("100") && err.contains("power of two"), "{err}");

    let reversed = PASSIVE_SPACE.replace("from = 0.1, to = 0.5", "from = 0.5, to = 0.1");
    let (code, err, _) = cli(&sobol, &reversed, "range");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("space.damping_ratio")
            && err.contains("from = 0.5 must be smaller than to = 0.1"),
        "{err}"
    );

    let log = PASSIVE_SPACE.replace(
        "{ from = 0.1, to = 0.5 }",
        "{ from = 0.0, to = 0.5, scale = \"log\" }",
    );
    let (code, err, _) = cli(&sobol, &log, "log");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("log scale needs a positive range") && err.contains("from = 0"),
        "{err}"
    );

    let unknown = [
        "sensitivity",
        "--method",
        "morris",
        "--metric",
        "body_accel_rsm",
    ];
    let (code, err, _) = cli(&unknown, PASSIVE_SPACE, "metric");
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("unknown metric `body_accel_rsm`")
            && err.contains("did you mean `body_accel_rms`"),
        "{err}"
    );

    let hydraulic = [
        "map",
        "--x",
        "damping_ratio",
        "--y",
        "k_ls",
        "--metric",
        "actuator_pressure_mean",
    ];
    let (code, err, _) = cli(&hydraulic, PASSIVE_SPACE, "applies");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("does not apply"), "{err}");
}

#[test]
fn morris_from_the_command_line_writes_indices_samples_and_a_chart() {
    let args = [
        "sensitivity",
        "--method",
        "morris",
        "--metric",
        "transmissibility",
        "--samples",
        "4",
    ];
    let (code, err, dir) = cli(&args, PASSIVE_SPACE, "morris");
    assert_eq!(code, Some(0), "{err}");
    let (h, rows) = parse_csv(&std::fs::read(dir.join("out/samples.csv")).unwrap());
    assert_eq!(&h[..3], ["sample", "trajectory", "step"]);
    assert_eq!(rows.len(), 4 * (3 + 1));
    let (_, idx) = parse_csv(&std::fs::read(dir.join("out/indices.csv")).unwrap());
    let k_ls: Vec<&Vec<String>> = idx.iter().filter(|r| r[0] == "k_ls").collect();
    assert_eq!(
        k_ls.iter().map(|r| r[1].as_str()).collect::<Vec<_>>(),
        ["mu", "mu_star", "sigma"]
    );
    assert!(
        k_ls.iter().all(|r| r[2].parse::<f64>().unwrap() == 0.0),
        "k_ls has no effect on the passive car"
    );
    for f in ["indices.png", "indices.svg"] {
        assert!(
            std::fs::metadata(dir.join("out").join(f)).unwrap().len() > 1000,
            "{f}"
        );
    }
}
