//! Inputs that would crash, hang or mislead are refused before anything is allocated or run:
//! exit code 2 and one line that names the key or option, the value and the allowed range.

use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "frictionmap-refusals-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const BASE: &str = "[simulation]\nmodel = \"quarter_car\"\nduration = 1.0\nsettle_time = 0.5\n";

const SPACE: &str = "[simulation]\ncontrol = \"passive\"\nduration = 1.0\nsettle_time = 0.5\n\
                     [space]\ndamping_ratio = { from = 0.1, to = 0.5 }\nspring_rate = { from = 8000.0, to = 20000.0 }\n";

/// Runs `frictionmap ARGS` (with `{}` in an argument replaced by a scenario file holding
/// `scenario`) and expects exit code 2 and one line holding every needle.
fn refused(name: &str, scenario: &str, args: &[&str], needles: &[&str]) -> String {
    refused_with(name, scenario, &[], &[], args, needles)
}

/// [`refused`] with further input files (`{dir}` in an argument is their folder) and
/// environment variables.
fn refused_with(
    name: &str,
    scenario: &str,
    files: &[(&str, &str)],
    env: &[(&str, &str)],
    args: &[&str],
    needles: &[&str],
) -> String {
    let dir = scratch(name);
    let sc = dir.join("scenario.toml");
    std::fs::write(&sc, scenario).unwrap();
    for (f, text) in files {
        std::fs::write(dir.join(f), text).unwrap();
    }
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .args(args.iter().map(|a| {
            a.replace("{}", sc.to_str().unwrap())
                .replace("{out}", out.to_str().unwrap())
                .replace("{dir}", dir.to_str().unwrap())
        }))
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{name}: exit code; stderr: {err}");
    // A refusal found after the backend opened follows its two report lines.
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| !l.starts_with("backend: ") && !l.starts_with("plan: "))
        .collect();
    assert_eq!(lines.len(), 1, "{name}: one line: {err}");
    assert!(lines[0].starts_with("error: "), "{name}: {err}");
    for n in needles {
        assert!(lines[0].contains(n), "{name}: message lacks {n:?}: {err}");
    }
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f != "scenario.toml" && !files.iter().any(|(g, _)| f == g))
        .collect();
    assert!(left.is_empty(), "{name}: files left behind: {left:?}");
    err
}

#[test]
fn absurd_sweeps_are_refused_before_anything_is_generated() {
    for steps in ["1000000000", "9223372036854775807", "1e300"] {
        refused(
            "sweep-steps",
            &format!("{BASE}[sweep]\nmu = {{ from = 0.1, to = 0.5, steps = {steps} }}\n"),
            &["simulate", "{}", "--out", "{out}"],
            &["sweep.mu.steps", "1 ≤ steps ≤ 1000000"],
        );
    }
    // Past i64, TOML itself refuses the number, on one line that says where.
    refused(
        "sweep-u64",
        &format!("{BASE}[sweep]\nmu = {{ from = 0.1, to = 0.5, steps = 18446744073709551615 }}\n"),
        &["simulate", "{}", "--out", "{out}"],
        &["scenario.toml:6:", "invalid TOML", "too large"],
    );
    // A bound outside the parameter's range is refused before 10⁵ values are made.
    refused(
        "sweep-from",
        &format!("{BASE}[sweep]\nmu = {{ from = -1.0, to = 0.5, steps = 100000 }}\n"),
        &["simulate", "{}", "--out", "{out}"],
        &["sweep.mu.from", "-1", "0 ≤ mu ≤ 2"],
    );
    refused(
        "sweep-count",
        &format!(
            "{BASE}[sweep]\nmu = {{ from = 0.1, to = 0.5, steps = 100000 }}\nb = {{ from = 1.0, to = 3.0, steps = 100000 }}\n"
        ),
        &["simulate", "{}", "--out", "{out}"],
        &["[sweep]", "100000 × mu × 100000 × b", "1000000000 allowed"],
    );
    refused(
        "design-samples",
        &format!("{SPACE}[design]\nmethod = \"lhs\"\nsamples = 1000000000\n"),
        &["simulate", "{}", "--out", "{out}"],
        &["design.samples", "1000000000", "between 1 and 10000000"],
    );
}

#[test]
fn bench_sizes_and_steps_are_bounded() {
    let bench = |name: &str, args: &[&str], needles: &[&str]| {
        let mut a = vec!["bench", "--backends", "cpu"];
        a.extend(args);
        refused(name, "", &a, needles);
    };
    bench(
        "bench-steps0",
        &["--steps", "0"],
        &["--steps = 0", "200 ≤ steps ≤ 10000000"],
    );
    bench(
        "bench-size0",
        &["--sizes", "0"],
        &["--sizes", "0 instances", "1 ≤ size ≤ 16777216"],
    );
    bench(
        "bench-size-huge",
        &["--sizes", "18446744073709551615"],
        &["--sizes", "18446744073709551615", "1 ≤ size ≤ 16777216"],
    );
    bench(
        "bench-work",
        &["--sizes", "16777216", "--steps", "10000000"],
        &["--sizes 16777216", "--steps 10000000", "at most 1e12"],
    );
}

#[test]
fn study_sizes_are_bounded() {
    let sens = |name: &str, method: &str, args: &[&str], needles: &[&str]| {
        let mut a = vec![
            "sensitivity",
            "{}",
            "--method",
            method,
            "--metric",
            "body_accel_rms",
            "--backend",
            "cpu",
            "--out-dir",
            "{out}",
        ];
        a.extend(args);
        refused(name, SPACE, &a, needles);
    };
    sens(
        "morris-samples",
        "morris",
        &["--samples", "1000000000"],
        &["--samples = 1000000000", "2 ≤ trajectories ≤ 100000"],
    );
    sens(
        "morris-levels",
        "morris",
        &["--levels", "3"],
        &["--levels = 3", "even", "2 ≤ levels ≤ 1000"],
    );
    sens(
        "sobol-samples",
        "sobol",
        &["--samples", "1048576"],
        &["--samples = 1048576", "power of two", "2 ≤ N ≤ 65536"],
    );
    for b in ["0", "1000000000000"] {
        sens(
            "bootstrap",
            "sobol",
            &["--samples", "8", "--bootstrap", b],
            &[&format!("--bootstrap = {b}"), "1 ≤ bootstrap ≤ 100000"],
        );
    }
    refused(
        "map-steps",
        SPACE,
        &[
            "map",
            "{}",
            "--x",
            "damping_ratio",
            "--y",
            "spring_rate",
            "--metric",
            "body_accel_rms",
            "--steps",
            "1000000000",
            "--out-dir",
            "{out}",
        ],
        &["--steps = 1000000000", "2 ≤ steps ≤ 1000"],
    );
}

#[test]
fn toml_and_usage_errors_are_one_line_that_says_what_is_wrong() {
    let err = refused(
        "toml",
        "[simulation]\nmodel \"quarter_car\"\n",
        &["simulate", "{}", "--out", "{out}"],
        &["scenario.toml:2:7: invalid TOML: "],
    );
    assert!(
        err.len() > "error: scenario.toml:2:7: invalid TOML: ".len() + 20,
        "{err}"
    );
    refused(
        "usage",
        "",
        &["simulate", "{}", "--frobnicate"],
        &["unexpected argument '--frobnicate'"],
    );
    refused(
        "usage-missing",
        SPACE,
        &["sensitivity", "{}", "--metric", "body_accel_rms"],
        &["required", "--method"],
    );
}

#[test]
fn a_fixed_step_error_is_one_line_naming_the_binding_instance() {
    refused(
        "dt",
        &format!(
            "{}[sweep]\nbulk_modulus = [5e7, 1.6e9]\nactuator_volume = [1e-4, 1e-5]\n",
            BASE.replace("model", "dt = 1e-4\nmodel")
        ),
        &["simulate", "{}", "--out", "{out}"],
        &[
            "dt = 1e-4 s is too large",
            "of 4 instances",
            "use dt ≤",
            "instance 3 binds",
            "bulk_modulus = 1600000000",
        ],
    );
}

#[test]
fn help_lists_every_model_control_road_supply_and_demand_and_every_option_has_a_line() {
    let help = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success());
        String::from_utf8(o.stdout).unwrap()
    };
    let top = help(&["--help"]);
    use frictionmap::model::{Control, Demand, ModelKind, Road, Supply};
    let names: Vec<&str> = ModelKind::ALL
        .iter()
        .map(|m| m.name())
        .chain(Control::ALL.iter().map(|c| c.name()))
        .chain(Road::ALL.iter().map(|r| r.name()))
        .chain(Supply::ALL.iter().map(|s| s.name()))
        .chain(Demand::ALL.iter().map(|d| d.name()))
        .collect();
    for n in names {
        assert!(top.contains(n), "--help lacks {n}: {top}");
    }
    for cmd in ["simulate", "sensitivity", "map", "plot", "bench", "params"] {
        let text = help(&[cmd, "--help"]);
        // `--help` puts an option's help after it on the same line or on the lines below,
        // indented further.
        let lines: Vec<&str> = text.lines().collect();
        let indent = |l: &str| l.len() - l.trim_start().len();
        for (i, line) in lines.iter().enumerate() {
            let t = line.trim_start();
            let is_arg = t.starts_with("--")
                || t.starts_with('<')
                || (t.starts_with('-') && t.chars().nth(2) == Some(','));
            if !is_arg || indent(line) > 6 {
                continue;
            }
            let same_line = line.trim().split_once("  ").is_some();
            let below = lines
                .get(i + 1)
                .is_some_and(|n| !n.trim().is_empty() && indent(n) > indent(line));
            assert!(
                same_line || below,
                "`{cmd} --help`: option without a help line: {line}"
            );
        }
    }
}

/// What an attack with generated bad input found: each refusal is one line, names the cause,
/// and leaves nothing behind (no output folder it created, no half-written tables).
#[test]
fn bad_outputs_and_values_found_by_generated_input_are_refused_cleanly() {
    // A path that names a folder.
    refused(
        "out-slash",
        BASE,
        &["simulate", "{}", "--backend", "cpu", "--out", "{out}/"],
        &["ends in a path separator", "names a folder"],
    );
    // A map whose axis is not in the [space]: the output folder is not created.
    refused(
        "map-axis",
        SPACE,
        &[
            "map",
            "{}",
            "--x",
            "mux",
            "--y",
            "spring_rate",
            "--metric",
            "body_accel_rms",
            "--out-dir",
            "{out}",
        ],
        &["--x `mux`", "did you mean `mu`"],
    );
    // A Sobol' study of a metric the space does not move: no NaN tables are written.
    refused(
        "sobol-constant",
        SPACE,
        &[
            "sensitivity",
            "{}",
            "--method",
            "sobol",
            "--metric",
            "road_accel_rms",
            "--samples",
            "4",
            "--backend",
            "cpu",
            "--out-dir",
            "{out}",
        ],
        &["road_accel_rms", "at every sample", "indices are undefined"],
    );
    // A TOML error names the line it is on.
    refused(
        "toml-duplicate",
        "[simulation]\nduration = 1.0\nduration = 2.0\n",
        &["simulate", "{}", "--out", "{out}"],
        &["scenario.toml:3:1", "duplicate key", "duration = 2.0"],
    );
    // A value with a newline is echoed escaped, on one line.
    refused(
        "newline",
        "[simulation]\nmodel = \"quarter_car\\n\"\n",
        &["simulate", "{}", "--out", "{out}"],
        &["simulation.model", "\\n"],
    );
    // A NaN range says what is allowed.
    refused(
        "nan-range",
        "[simulation]\n[space]\nmu = { from = 0.1, to = nan }\n",
        &[
            "map",
            "{}",
            "--x",
            "mu",
            "--y",
            "b",
            "--metric",
            "body_accel_rms",
            "--out-dir",
            "{out}",
        ],
        &["space.mu", "finite", "0 ≤ mu ≤ 2"],
    );
    // A negative count names its option.
    refused(
        "negative",
        SPACE,
        &[
            "map",
            "{}",
            "--x",
            "damping_ratio",
            "--y",
            "spring_rate",
            "--metric",
            "body_accel_rms",
            "--steps",
            "-1",
            "--out-dir",
            "{out}",
        ],
        &["--steps", "'-1'"],
    );
    // A picture in a folder that does not exist.
    let dir = scratch("plot-missing");
    let csv = dir.join("t.csv");
    std::fs::write(&csv, "road_frequency,body_accel_rms\n1,0.5\n2,0.6\n").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .args([
            "plot",
            csv.to_str().unwrap(),
            "--x",
            "road_frequency",
            "--y",
            "body_accel_rms",
            "--out",
        ])
        .arg(dir.join("missing").join("pl"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("pl.png") && err.contains("missing"), "{err}");
    // No command at all.
    let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: no command given"), "{err}");
}

/// A runnable scenario: a 10 Hz sine (five periods in the window), two instances.
const RUNS: &str = "[simulation]\nmodel = \"quarter_car\"\nduration = 1.0\nsettle_time = 0.5\n\
                    [parameters]\nroad_frequency = 10.0\n[sweep]\nmu = [0.2, 0.4]\n";

/// Runs `frictionmap ARGS` on `scenario` (`{}` its file, `{out}` a path beside it) with `env`
/// and expects success; returns its output path.
fn accepted(name: &str, scenario: &str, env: &[(&str, &str)], args: &[&str]) -> PathBuf {
    let dir = scratch(name);
    let sc = dir.join("scenario.toml");
    std::fs::write(&sc, scenario).unwrap();
    let out = dir.join("out.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_frictionmap"))
        .args(args.iter().map(|a| {
            a.replace("{}", sc.to_str().unwrap())
                .replace("{out}", out.to_str().unwrap())
        }))
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{name}: {err}");
    out
}

#[test]
fn a_params_csv_with_an_unterminated_quote_is_refused_naming_its_line() {
    // The open quote swallowed the rest of the file into one field: "0.4\n0.5" trimmed was
    // read as the row `0.4` and the next, or as a number where it was one line.
    for (text, line) in [
        ("mu\n0.3\n\"0.4\n0.5\n", "line 3"),
        ("mu\n0.3\n\"0.4\n", "line 3"),
        ("\"mu\n0.3\n", "line 1"),
        ("mu,b\r\n0.3,2\r\n0.4,\"2\r\n", "line 3"),
    ] {
        refused_with(
            "params-quote",
            RUNS,
            &[("p.csv", text)],
            &[],
            &[
                "simulate",
                "{}",
                "--params",
                "{dir}/p.csv",
                "--backend",
                "cpu",
                "--out",
                "{out}",
            ],
            &["p.csv: ", line, "unterminated quote"],
        );
    }
    // A closed quoted field, and a quote inside an unquoted one, are CSV.
    let dir = scratch("params-quote-ok");
    let csv = dir.join("p.csv");
    std::fs::write(&csv, "mu,b\n\"0.3\",2\n0.4,\"2.5\"\n").unwrap();
    accepted(
        "params-quote-ok-run",
        RUNS,
        &[],
        &[
            "simulate",
            "{}",
            "--params",
            csv.to_str().unwrap(),
            "--backend",
            "cpu",
            "--out",
            "{out}",
        ],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn levels_with_sobol_is_refused_and_morris_keeps_its_default() {
    for levels in ["4", "6"] {
        refused(
            "sobol-levels",
            SPACE,
            &[
                "sensitivity",
                "{}",
                "--method",
                "sobol",
                "--levels",
                levels,
                "--metric",
                "body_accel_rms",
                "--samples",
                "4",
                "--backend",
                "cpu",
                "--out-dir",
                "{out}",
            ],
            &[
                &format!("--levels {levels}"),
                "--method sobol has no levels",
            ],
        );
    }
    // Morris without --levels takes its default grid of 4 levels, as before: the same design
    // as an explicit --levels 4, not that of 6.
    let morris = |name: &str, levels: &[&str]| {
        let mut args = vec![
            "sensitivity",
            "{}",
            "--method",
            "morris",
            "--samples",
            "2",
            "--metric",
            "body_accel_rms",
            "--backend",
            "cpu",
            "--out-dir",
            "{out}",
        ];
        args.extend(levels);
        let out = accepted(
            name,
            &format!("{SPACE}[parameters]\nroad_frequency = 10.0\n"),
            &[],
            &args,
        );
        std::fs::read_to_string(out.join("samples.csv")).unwrap()
    };
    let default = morris("morris-default", &[]);
    assert_eq!(default, morris("morris-4", &["--levels", "4"]));
    assert_ne!(default, morris("morris-6", &["--levels", "6"]));
}

#[test]
fn pareto_on_a_column_without_a_number_is_refused_naming_it() {
    let table = "instance,case,body_accel_rms,pressure_phase_deg\n0,passive,0.5,\n1,semi,0.4,\n";
    for (column, first) in [("case", "\"passive\""), ("pressure_phase_deg", "\"\"")] {
        refused_with(
            "pareto-text",
            "",
            &[("t.csv", table)],
            &[],
            &[
                "pareto",
                "{dir}/t.csv",
                "--minimise",
                &format!("body_accel_rms,{column}"),
            ],
            &[
                "t.csv",
                &format!("column `{column}` has no numeric value in any of its 2 rows"),
                &format!("row 1: {first}"),
            ],
        );
    }
}

#[test]
fn a_trace_listing_an_instance_twice_is_refused() {
    for list in ["0,0", "0,1,0", "1,1"] {
        let repeated = if list == "1,1" { "1" } else { "0" };
        refused(
            "trace-twice",
            RUNS,
            &[
                "simulate",
                "{}",
                "--backend",
                "cpu",
                "--out",
                "{out}",
                "--trace",
                list,
            ],
            &["--trace", &format!("instance {repeated} twice")],
        );
    }
}

#[test]
fn an_empty_scenario_is_refused() {
    for text in ["", "\n  \n\t\n", "# nothing here yet\n\n# [simulation]\n"] {
        refused(
            "empty-scenario",
            text,
            &["simulate", "{}", "--backend", "cpu", "--out", "{out}"],
            &["scenario.toml", "is empty", "no [simulation] table"],
        );
    }
}

#[test]
fn a_case_name_with_a_control_character_is_refused() {
    for (escaped, code) in [
        ("\\n", "U+000A"),
        ("\\r", "U+000D"),
        ("\\t", "U+0009"),
        ("\\u0000", "U+0000"),
        ("\\u001b", "U+001B"),
        ("\\u007f", "U+007F"),
        ("\\u0085", "U+0085"),
    ] {
        refused(
            "case-control",
            &format!("{RUNS}[[case]]\nname = \"ok\"\n[[case]]\nname = \"semi{escaped}active\"\n"),
            &["simulate", "{}", "--backend", "cpu", "--out", "{out}"],
            &["case[2].name", "control character", code, "at byte 4"],
        );
    }
}

#[test]
fn a_thread_count_that_is_not_a_whole_number_up_to_1024_is_refused_at_start_up() {
    // "x" first: rayon ignored it, so the run went ahead; 100000 ran a minute, then panicked.
    for (value, shown) in [
        ("x", "\"x\""),
        ("-1", "\"-1\""),
        ("4.5", "\"4.5\""),
        (" 2", "\" 2\""),
        ("1025", "1025"),
        ("100000", "100000"),
    ] {
        refused_with(
            "rayon-threads",
            RUNS,
            &[],
            &[("RAYON_NUM_THREADS", value)],
            &["simulate", "{}", "--backend", "cpu", "--out", "{out}"],
            &[
                &format!("RAYON_NUM_THREADS={shown} is not allowed"),
                "1 ≤ RAYON_NUM_THREADS ≤ 1024",
            ],
        );
    }
    refused_with(
        "rayon-cpus",
        RUNS,
        &[],
        &[("RAYON_RS_NUM_CPUS", "many")],
        &["simulate", "{}", "--backend", "cpu", "--out", "{out}"],
        &["RAYON_RS_NUM_CPUS=\"many\"", "1 ≤ RAYON_RS_NUM_CPUS ≤ 1024"],
    );
    // Unset, empty, 0 (rayon's default) and a count in range run.
    for value in ["", "0", "3"] {
        accepted(
            "rayon-ok",
            RUNS,
            &[("RAYON_NUM_THREADS", value)],
            &["simulate", "{}", "--backend", "cpu", "--out", "{out}"],
        );
    }
}
