//! Traces (`simulate --trace`): the time history is the run's own samples, so its RMS and peak
//! over the metrics window are the run's metrics; the Welch spectrum of a random road's trace
//! (`plot --trace --psd`) is the road's defined spectrum within the estimator's error.

mod common;

use frictionmap::model::random_road::spectral_density;
use frictionmap::model::Road;
use frictionmap::params::{Param, ParamValues};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    common::scratch_dir("traces", name)
}

/// Column → values of a CSV.
fn columns(path: &Path) -> HashMap<String, Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    let mut cols: HashMap<String, Vec<String>> =
        h.iter().map(|k| (k.to_string(), vec![])).collect();
    for rec in r.records() {
        for (k, v) in h.iter().zip(rec.unwrap().iter()) {
            cols.get_mut(k).unwrap().push(v.to_string());
        }
    }
    cols
}

fn nums(cols: &HashMap<String, Vec<String>>, name: &str) -> Vec<f64> {
    cols.get(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .iter()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// The vibration dose value (Σ a⁴ dt)^¼ of `signal` of instance `i` over the window.
fn window_vdv(trace: &HashMap<String, Vec<String>>, i: usize, signal: &str, dt: f64) -> f64 {
    let values = nums(trace, signal);
    let mut sum = 0.0;
    for (k, v) in values.iter().enumerate() {
        if trace["instance"][k] == i.to_string() && trace["window"][k] == "1" {
            let v2 = v * v;
            sum += v2 * v2;
        }
    }
    (sum * dt).powf(0.25)
}

/// RMS and peak of `signal` of instance `i` over the samples marked in the window.
fn window_stats(trace: &HashMap<String, Vec<String>>, i: usize, signal: &str) -> (f64, f64) {
    let values = nums(trace, signal);
    let (mut sq, mut peak, mut n) = (0.0, 0.0_f64, 0usize);
    for (k, v) in values.iter().enumerate() {
        if trace["instance"][k] == i.to_string() && trace["window"][k] == "1" {
            sq += v * v;
            peak = peak.max(v.abs());
            n += 1;
        }
    }
    assert!(n > 100, "instance {i} has {n} window samples");
    ((sq / n as f64).sqrt(), peak)
}

fn close(a: f64, b: f64, what: &str) {
    // The same f64 samples summed in the same order, each side printed to round-trip.
    assert!(
        (a - b).abs() <= 1e-12 * b.abs(),
        "{what}: trace {a} against metric {b}"
    );
}

#[test]
fn a_trace_holds_the_samples_the_metrics_are_made_of() {
    let dir = scratch("metrics");
    let sc = dir.join("s.toml");
    std::fs::write(
        &sc,
        r#"
[simulation]
model = "quarter_car"
road = "random"
duration = 3.0
settle_time = 1.0
[parameters]
road_rms = 0.004
road_cutoff = 12.0
"#
        .to_string()
            + common::FRICTION_VS_PASSIVE,
    )
    .unwrap();
    let out = dir.join("r.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", sc.to_str().unwrap(), "--backend", "cpu"])
            .args(["--trace", "0,1", "--out", out.to_str().unwrap()]),
    );
    let rows = columns(&out);
    let trace = columns(&dir.join("r.trace.csv"));
    for i in 0..2 {
        for (signal, rms_metric, peak_metric) in [
            ("body_accel", "body_accel_rms", Some("body_accel_peak")),
            (
                "working_space",
                "working_space_rms",
                Some("working_space_peak"),
            ),
            ("tyre_force", "tyre_force_rms", None),
            ("road_displacement", "road_displacement_rms", None),
            ("body_accel_wk", "body_accel_wk_rms", None),
        ] {
            let (rms, peak) = window_stats(&trace, i, signal);
            close(
                rms,
                nums(&rows, rms_metric)[i],
                &format!("{rms_metric} of {i}"),
            );
            if let Some(p) = peak_metric {
                close(peak, nums(&rows, p)[i], &format!("{p} of {i}"));
            }
        }
    }
    // The trace starts at t = 0, one row per step, and marks the window from settle_time.
    let t = nums(&trace, "t");
    let dt: f64 = rows["dt"][0].parse().unwrap();
    for i in 0..2 {
        // Each instance at its own step.
        let dt_i: f64 = rows["dt"][i].parse().unwrap();
        close(
            window_vdv(&trace, i, "body_accel_wk", dt_i),
            nums(&rows, "body_accel_vdv")[i],
            &format!("body_accel_vdv of {i}"),
        );
        // The tyre's load ratio is its force over the static load (M₁ + M₂)g.
        use frictionmap::params::{Param, ParamValues};
        let defaults = ParamValues::default();
        let m = defaults[Param::SprungMass] + defaults[Param::UnsprungMass];
        let (tyre, _) = window_stats(&trace, i, "tyre_force");
        close(
            tyre / (m * frictionmap::model::coeffs::GRAVITY),
            nums(&rows, "tyre_load_ratio")[i],
            "tyre_load_ratio",
        );
    }
    assert_eq!(t[0], 0.0);
    assert!((t[1] - dt).abs() < 1e-15);
    let first_in = trace["window"].iter().position(|w| w == "1").unwrap();
    assert!(
        (t[first_in] - 1.0).abs() <= dt,
        "window opens at {}",
        t[first_in]
    );

    // The seven-DOF car: per-corner signals against per-corner metrics.
    let full = dir.join("full.toml");
    std::fs::write(
        &full,
        r#"
[simulation]
model = "full_car"
road = "random"
duration = 2.0
settle_time = 0.5
friction_dampers = ["rr"]
[parameters]
road_rms = 0.003
road_cutoff = 10.0
"#,
    )
    .unwrap();
    let out = dir.join("full.csv");
    common::succeed(
        common::frictionmap()
            .args(["simulate", full.to_str().unwrap(), "--backend", "cpu"])
            .args(["--trace", "0", "--out", out.to_str().unwrap()]),
    );
    let rows = columns(&out);
    let trace = columns(&dir.join("full.trace.csv"));
    for corner in ["fl", "rr"] {
        for (signal, metric) in [
            ("body_accel", "body_accel_rms"),
            ("body_accel_wk", "body_accel_wk_rms"),
            ("working_space", "working_space_rms"),
            ("tyre_force", "tyre_force_rms"),
        ] {
            let (rms, _) = window_stats(&trace, 0, &format!("{signal}_{corner}"));
            close(rms, nums(&rows, &format!("{metric}_{corner}"))[0], metric);
        }
        let dt: f64 = rows["dt"][0].parse().unwrap();
        close(
            window_vdv(&trace, 0, &format!("body_accel_wk_{corner}"), dt),
            nums(&rows, &format!("body_accel_vdv_{corner}"))[0],
            "body_accel_vdv",
        );
        // The signed extremes (Fig. 24's overshoot and undershoot at a corner).
        let a = nums(&trace, &format!("body_accel_{corner}"));
        let inside = |k: &usize| trace["window"][*k] == "1";
        let max = (0..a.len())
            .filter(inside)
            .map(|k| a[k])
            .fold(f64::MIN, f64::max);
        let min = (0..a.len())
            .filter(inside)
            .map(|k| a[k])
            .fold(f64::MAX, f64::min);
        close(
            max,
            nums(&rows, &format!("body_accel_max_{corner}"))[0],
            "max",
        );
        close(
            min,
            nums(&rows, &format!("body_accel_min_{corner}"))[0],
            "min",
        );
        assert!(min < 0.0 && max > 0.0);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_spectrum_of_a_random_road_trace_is_its_defined_spectrum() {
    let dir = scratch("psd");
    for (road, extra) in [
        ("random", "road_rms = 0.004\nroad_cutoff = 4.0\n"),
        (
            "iso8608",
            "road_class = 3\nvehicle_speed = 15.0\nroad_cut_on = 0.02\n",
        ),
    ] {
        let sc = dir.join(format!("{road}.toml"));
        // A passive car, so that the step is long; 16 × 20 s windows of road.
        std::fs::write(
            &sc,
            format!(
                "[simulation]\nmodel = \"quarter_car\"\nroad = \"{road}\"\ncontrol = \"passive\"\n\
                 duration = 322.0\nsettle_time = 2.0\n[parameters]\ndamping_ratio = 0.25\n{extra}"
            ),
        )
        .unwrap();
        let out = dir.join(format!("{road}.csv"));
        common::succeed(
            common::frictionmap()
                .args(["simulate", sc.to_str().unwrap(), "--backend", "cpu"])
                .args(["--trace", "0", "--trace-every", "4"])
                .args(["--out", out.to_str().unwrap()]),
        );
        let trace = dir.join(format!("{road}.trace.csv"));
        common::succeed(
            common::frictionmap()
                .args(["plot", trace.to_str().unwrap(), "--trace", "--psd"])
                .args(["--y", "road_displacement"]),
        );
        let psd = columns(&dir.join(format!("{road}.trace-psd.csv")));
        let (f, d) = (nums(&psd, "frequency"), nums(&psd, "density"));
        let mut p = ParamValues::default();
        for line in extra.lines() {
            let (k, v) = line.split_once(" = ").unwrap();
            p[Param::from_name(k).unwrap()] = v.parse().unwrap();
        }
        let road_kind = if road == "random" {
            Road::Random
        } else {
            Road::Iso8608
        };
        // Bands of 16 bins (df = 1/40 Hz) from 0.2 to 6 Hz. Welch with 15 half-overlapping
        // Hann segments: a bin's relative standard error is about 1/√(15 · 0.95) ≈ 26 %, a
        // band of 16 bins (about 10 independent) about 8 %; 30 % is beyond 3.5 σ. The ISO road's
        // linear interpolation on its 0.05 m grid (h = 3.3 ms here) changes its spectrum by
        // under 1 % below 6 Hz.
        let mut worst: f64 = 0.0;
        let mut ratios = Vec::new();
        let bins: Vec<usize> = (0..f.len())
            .filter(|&k| f[k] >= 0.2 && f[k] <= 6.0)
            .collect();
        for band in bins.chunks(16).filter(|b| b.len() == 16) {
            let estimate: f64 = band.iter().map(|&k| d[k]).sum::<f64>() / 16.0;
            let defined: f64 = band
                .iter()
                .map(|&k| spectral_density(road_kind, &p, f[k]).unwrap())
                .sum::<f64>()
                / 16.0;
            let ratio = estimate / defined;
            worst = worst.max((ratio - 1.0).abs());
            ratios.push(ratio);
            assert!(
                (ratio - 1.0).abs() < 0.30,
                "{road}: {:.2}–{:.2} Hz: Welch {estimate:e} against defined {defined:e}",
                f[band[0]],
                f[band[15]]
            );
        }
        // The mean over the 14 bands has a standard error of about 8 %/√14 ≈ 2 %: a scale error
        // (a factor 2 in the one-sided convention, a wrong g or b) shows here first.
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        assert!(
            ratios.len() >= 12 && (mean - 1.0).abs() < 0.07,
            "{road}: mean ratio {mean}"
        );
        eprintln!(
            "{road}: worst band {:.1} % off, mean ratio {mean:.3}",
            100.0 * worst
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn impossible_traces_are_refused_with_one_message_and_no_file() {
    let dir = scratch("refused");
    let sc = dir.join("s.toml");
    std::fs::write(
        &sc,
        "[simulation]\nmodel = \"quarter_car\"\nduration = 2.0\nsettle_time = 1.0\n",
    )
    .unwrap();
    let out = dir.join("r.csv");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    for (args, needle) in [
        (
            vec!["--trace", "1", "--out", &s(&out)],
            "one instance, numbered 0",
        ),
        (vec!["--trace", "0"], "give --out FILE.csv"),
        (
            vec!["--trace", "0", "--trace-every", "0", "--out", &s(&out)],
            "--trace-every = 0",
        ),
        (vec!["--trace-every", "3", "--out", &s(&out)], "--trace"),
        (
            vec!["--trace", "0", "--out", "/dev/null"],
            "not a regular file",
        ),
        (vec!["--trace", "-1", "--out", &s(&out)], "--trace"),
    ] {
        let err = common::refused(
            common::frictionmap().arg("simulate").arg(&sc).args(&args),
            needle,
        );
        assert_eq!(err.matches("error").count(), 1, "{args:?}: {err}");
        assert!(
            !out.exists() && !dir.join("r.trace.csv").exists(),
            "{args:?}"
        );
    }
    let long = dir.join("long.toml");
    std::fs::write(
        &long,
        "[simulation]\nmodel = \"quarter_car\"\nduration = 400.0\nsettle_time = 1.0\n",
    )
    .unwrap();
    common::refused(
        common::frictionmap().args(["simulate", &s(&long), "--trace", "0", "--out", &s(&out)]),
        "raise --trace-every to at least",
    );

    // plot --trace: a missing signal is named with a suggestion; --psd needs one unit.
    common::succeed(common::frictionmap().args([
        "simulate",
        &s(&sc),
        "--trace",
        "0",
        "--out",
        &s(&out),
    ]));
    let trace = dir.join("r.trace.csv");
    for (args, needle) in [
        (vec!["--y", "body_acel"], "did you mean `body_accel`?"),
        (vec!["--psd", "--y", "body_accel,working_space"], "one unit"),
        (vec!["--x", "t", "--y", "body_accel"], "--x"),
    ] {
        common::refused(
            common::frictionmap()
                .args(["plot", &s(&trace), "--trace"])
                .args(&args),
            needle,
        );
    }
    common::succeed(common::frictionmap().args([
        "plot",
        &s(&trace),
        "--trace",
        "--y",
        "body_accel,friction_force",
    ]));
    for f in ["r.trace-body_accel.png", "r.trace-friction_force.svg"] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // A trace whose time or values are unusable for a spectrum: one message naming the row or
    // the signal.
    let text = std::fs::read_to_string(&trace).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<String> = lines[1500].split(',').map(String::from).collect();
    cells[2] = "nan".into();
    lines[1500] = cells.join(",");
    let bad_t = dir.join("bad_t.csv");
    std::fs::write(&bad_t, lines.join("\n")).unwrap();
    let huge = dir.join("huge.csv");
    let mut h = String::from("instance,case,t,window,body_accel\n");
    for i in 0..400 {
        let sign = if i % 2 == 0 { "" } else { "-" };
        h += &format!(
            "0,a,{},{},{sign}1e155\n",
            i as f64 * 1e-3,
            u8::from(i >= 100)
        );
    }
    std::fs::write(&huge, h).unwrap();
    for (file, needle) in [(&bad_t, "row 1500: t = NaN"), (&huge, "overflows")] {
        common::refused(
            common::frictionmap().args(["plot", &s(file), "--trace", "--psd", "--y", "body_accel"]),
            needle,
        );
    }
    // No output replaces an input: a --params table named like the trace file.
    let params = dir.join("p.trace.csv");
    std::fs::write(&params, "mu\n0.3\n").unwrap();
    common::refused(
        common::frictionmap()
            .args(["simulate", &s(&sc), "--params", &s(&params), "--trace", "0"])
            .args(["--out", &s(&dir.join("p.csv"))]),
        "is the --params table",
    );
    assert_eq!(std::fs::read_to_string(&params).unwrap(), "mu\n0.3\n");
    let _ = std::fs::remove_dir_all(&dir);
}
