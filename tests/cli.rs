//! The command line as a user meets it: every kind of bad input gets one clear message, exit
//! code 2 and no output file; good input gives deterministic CSV in input order.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_frictionmap"))
}

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("frictionmap-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const BASE: &str = "[simulation]\nmodel = \"quarter_car\"\nduration = 1.0\nsettle_time = 0.5\n";

/// Runs `simulate` on scenario text and expects a bad-input failure whose message holds every
/// one of `needles`; checks that no output file was created.
fn expect_rejected(name: &str, scenario: &str, extra: &[&str], needles: &[&str]) {
    let dir = scratch(name);
    let sc = dir.join("scenario.toml");
    std::fs::write(&sc, scenario).unwrap();
    let out = dir.join("out.csv");
    let mut cmd = bin();
    cmd.arg("simulate")
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .args(extra);
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: exit code; stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: message lacks {n:?}: {err}");
    }
    assert_eq!(
        err.matches("error:").count(),
        1,
        "{name}: one message: {err}"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(!out.exists(), "{name}: output file created");
    assert!(
        left.iter().all(|f| !f.to_string_lossy().contains("out")),
        "{name}: partial files left: {left:?}"
    );
}

#[test]
fn unknown_key_gets_a_did_you_mean() {
    let sc = format!("{BASE}[parameters]\ndamping_ration = 0.1\n");
    expect_rejected(
        "unknown",
        &sc,
        &[],
        &[
            "scenario.toml",
            "damping_ration",
            "did you mean `damping_ratio`",
        ],
    );
    let sc = format!("{BASE}settle_tme = 0.2\n");
    expect_rejected(
        "unknown-sim",
        &sc.replace("settle_time = 0.5\n", ""),
        &[],
        &["settle_tme", "did you mean `settle_time`"],
    );
}

#[test]
fn wrong_type_is_named() {
    let sc = BASE.replace("duration = 1.0", "duration = \"long\"");
    expect_rejected(
        "type",
        &sc,
        &[],
        &[
            "scenario.toml",
            "simulation.duration",
            "\"long\"",
            "expected a number",
        ],
    );
}

#[test]
fn value_outside_bounds_names_the_range() {
    let sc = format!("{BASE}[parameters]\nmu = 5.0\n");
    expect_rejected(
        "bounds",
        &sc,
        &[],
        &["scenario.toml", "`mu` = 5", "0 ≤ mu ≤ 2"],
    );
    let sc = format!("{BASE}[sweep]\nactuator_volume = [1e-4, -1e-3]\n");
    expect_rejected(
        "bounds-sweep",
        &sc,
        &[],
        &["actuator_volume", "-0.001", "outside its physical bounds"],
    );
}

#[test]
fn nan_is_refused() {
    let sc = format!("{BASE}[parameters]\nbulk_modulus = nan\n");
    expect_rejected(
        "nan",
        &sc,
        &[],
        &["bulk_modulus", "NaN", "not a finite number"],
    );
}

#[test]
fn malformed_csv_rows_are_named() {
    let dir = scratch("csvfiles");
    let bad_number = dir.join("bad_number.csv");
    std::fs::write(&bad_number, "mu,b\n0.3,2\n0.4,abc\n").unwrap();
    expect_rejected(
        "csv-number",
        BASE,
        &["--params", bad_number.to_str().unwrap()],
        &["bad_number.csv", "row 2", "`b` = \"abc\"", "not a number"],
    );
    let short = dir.join("short.csv");
    std::fs::write(&short, "mu,b\n0.3\n").unwrap();
    expect_rejected(
        "csv-short",
        BASE,
        &["--params", short.to_str().unwrap()],
        &["short.csv", "row 1"],
    );
    let unknown = dir.join("unknown.csv");
    std::fs::write(&unknown, "mu,bb\n0.3,2\n").unwrap();
    expect_rejected(
        "csv-header",
        BASE,
        &["--params", unknown.to_str().unwrap()],
        &["unknown.csv", "`bb`", "did you mean `b`"],
    );
    let bounds = dir.join("bounds.csv");
    std::fs::write(&bounds, "mu\n0.3\n-1\n").unwrap();
    expect_rejected(
        "csv-bounds",
        BASE,
        &["--params", bounds.to_str().unwrap()],
        &["bounds.csv", "row 2", "`mu` = -1", "0 ≤ mu ≤ 2"],
    );
}

#[test]
fn settle_time_must_be_below_duration() {
    let sc = BASE.replace("settle_time = 0.5", "settle_time = 1.0");
    expect_rejected(
        "settle",
        &sc,
        &[],
        &[
            "simulation.settle_time",
            "= 1",
            "settle_time < duration = 1",
        ],
    );
}

#[test]
fn empty_sweep_is_refused() {
    let sc = format!("{BASE}[sweep]\nmu = []\n");
    expect_rejected("empty-sweep", &sc, &[], &["sweep.mu", "empty sweep"]);
}

#[test]
fn too_large_explicit_dt_names_the_instances() {
    let sc = format!(
        "{}[sweep]\nbulk_modulus = [5e7, 1.6e9]\nactuator_volume = [1e-4, 1e-5]\n",
        BASE.replace("model", "dt = 1e-4\nmodel")
    );
    expect_rejected(
        "dt",
        &sc,
        &[],
        &[
            "dt = 1e-4",
            "instance 3",
            "bulk_modulus = 1600000000",
            "actuator_volume = 0.00001",
        ],
    );
}

fn run_ok(args: &[&Path]) -> (Vec<u8>, String) {
    let mut cmd = bin();
    cmd.arg("simulate").args(args);
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "stderr: {err}");
    (o.stdout, err)
}

#[test]
fn params_csv_rows_come_back_in_order_and_runs_are_deterministic() {
    let dir = scratch("params");
    let sc = dir.join("scenario.toml");
    std::fs::write(
        &sc,
        format!("{BASE}[parameters]\nroad_frequency = 3.0\n[sweep]\nmu = [0.1, 0.2]\n"),
    )
    .unwrap();
    let csv_in = dir.join("instances.csv");
    std::fs::write(&csv_in, "mu,b\n0.5,1\n0.2,3\n0.35,2\n").unwrap();
    let out = dir.join("result.csv");
    let _ = run_ok(&[
        &sc,
        Path::new("--params"),
        &csv_in,
        Path::new("--out"),
        &out,
    ]);
    let first = std::fs::read(&out).unwrap();
    let text = String::from_utf8(first.clone()).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..5], &["instance", "case", "control", "mu", "b"]);
    assert_eq!(*header.last().unwrap(), "status");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3, "the CSV replaces the sweep");
    assert_eq!((rows[0][3], rows[1][3], rows[2][3]), ("0.5", "0.2", "0.35"));
    assert!(rows.iter().all(|r| *r.last().unwrap() == "ok"));
    let meta = std::fs::read_to_string(dir.join("result.meta.json")).unwrap();
    assert!(
        meta.contains("\"instances\": 3") && meta.contains("\"dt\""),
        "{meta}"
    );
    // The same input gives byte-identical output, here through standard output.
    let (stdout, err) = run_ok(&[&sc, Path::new("--params"), &csv_in]);
    assert_eq!(stdout, first);
    assert!(
        !String::from_utf8_lossy(&stdout).contains("instances,"),
        "only CSV on stdout"
    );
    assert!(
        err.contains("dt ="),
        "the chosen step is reported on stderr: {err}"
    );
}

#[test]
fn params_command_prints_the_table() {
    let o = bin().arg("params").output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    for name in [
        "sprung_mass",
        "underlap",
        "k_ls",
        "road_cut_on",
        "spool_amplitude",
    ] {
        assert!(text.contains(name), "{name} missing");
    }
}

#[test]
fn every_shipped_scenario_loads_and_expands() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let sc = frictionmap::scenario::Scenario::load(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let instances = sc
            .instances()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(!instances.is_empty(), "{}", path.display());
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(
            text.starts_with('#'),
            "{} opens with a comment saying what it mirrors",
            path.display()
        );
        n += 1;
    }
    assert!(n >= 12, "{n} scenarios");
}

#[test]
fn a_design_samples_the_space_and_streams_rows_in_order() {
    let dir = scratch("design");
    let sc = dir.join("scenario.toml");
    std::fs::write(
        &sc,
        format!("{BASE}[space]\nmu = {{ from = 0.2, to = 0.6 }}\nactuator_volume = {{ from = 3e-5, to = 1e-3, scale = \"log\" }}\n[design]\nmethod = \"lhs\"\nsamples = 6\nseed = 3\n"),
    )
    .unwrap();
    let (stdout, _) = run_ok(&[&sc, Path::new("--backend"), Path::new("cpu")]);
    let text = String::from_utf8(stdout).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[3..5], &["mu", "actuator_volume"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 6);
    // Latin hypercube: each of the 6 strata of mu holds exactly one point.
    let mut strata: Vec<usize> = rows
        .iter()
        .map(|r| ((r[3].parse::<f64>().unwrap() - 0.2) / 0.4 * 6.0) as usize)
        .collect();
    strata.sort();
    assert_eq!(strata, [0, 1, 2, 3, 4, 5]);
    assert!(rows.iter().enumerate().all(|(i, r)| r[0] == i.to_string()));
}

/// A value replaced by a later source (precedence: defaults < [parameters] < [sweep] or
/// --params columns < [[case]]) is said on standard error and kept in the metadata; a run
/// where nothing is replaced says nothing.
#[test]
fn a_silently_replaced_value_is_warned_about() {
    let dir = scratch("overridden");
    let run = |scenario: &str, extra: &[&str]| {
        let sc = dir.join("s.toml");
        std::fs::write(&sc, scenario).unwrap();
        let out = dir.join("out.csv");
        let o = bin()
            .args([
                "simulate",
                sc.to_str().unwrap(),
                "--backend",
                "cpu",
                "--force",
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let meta = std::fs::read_to_string(dir.join("out.meta.json")).unwrap();
        (String::from_utf8_lossy(&o.stderr).to_string(), meta)
    };
    let (err, meta) = run(
        &format!("{BASE}[parameters]\ndamping_ratio = 0.1\n[sweep]\ndamping_ratio = [0.1, 0.2]\n"),
        &[],
    );
    let expected =
        "`damping_ratio` = 0.1 of [parameters] is replaced by the [sweep] axis `damping_ratio`";
    assert!(err.contains(&format!("warning: {expected}")), "{err}");
    assert!(meta.contains(expected), "{meta}");
    let params = dir.join("p.csv");
    std::fs::write(&params, "damping_ratio\n0.3\n").unwrap();
    let (err, meta) = run(
        &format!(
            "{BASE}[[case]]\nname = \"passive\"\ncontrol = \"passive\"\ndamping_ratio = 0.25\n"
        ),
        &["--params", params.to_str().unwrap()],
    );
    let expected = "case `passive` sets `damping_ratio` = 0.25, which replaces the --params column `damping_ratio` for its instances";
    assert!(err.contains(expected), "{err}");
    assert!(meta.contains(expected), "{meta}");
    let (err, meta) = run(&format!("{BASE}[sweep]\nmu = [0.2, 0.3]\n"), &[]);
    assert!(!err.contains("warning"), "{err}");
    assert!(!meta.contains("warnings"), "{meta}");
}
