//! Faults: with `--backend auto` a GPU that fails mid-run (injected with
//! FRICTIONMAP_INJECT_GPU_FAILURE) hands the remaining batches to the CPU reference, the run
//! completes with metrics within the GPU parity tolerance of the reference's, and the metadata
//! says so; with `--backend gpu` the failure is an error.

mod common;

use common::{frictionmap, scratch_dir, succeed};

/// Two step groups (the friction damper at a third of the passive car's step): two GPU batches.
const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 3.0
settle_time = 1.5
[sweep]
road_frequency = [1.0, 2.0, 4.0]
"#;

fn column(path: &std::path::Path, name: &str) -> Vec<f64> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let i = r.headers().unwrap().iter().position(|h| h == name).unwrap();
    r.records()
        .map(|x| x.unwrap()[i].parse().unwrap())
        .collect()
}

#[test]
fn a_failed_gpu_finishes_on_the_cpu_in_auto_mode() {
    if common::gpu().is_none() {
        return;
    }
    let dir = scratch_dir("faults", "fallback");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let cpu = dir.join("cpu.csv");
    succeed(frictionmap().args(["simulate", &s(&sc), "--backend", "cpu", "--out", &s(&cpu)]));
    for at in ["1", "2"] {
        let out = dir.join(format!("auto-{at}.csv"));
        let err = succeed(
            frictionmap()
                .args(["simulate", &s(&sc), "--backend", "auto", "--out", &s(&out)])
                .env("FRICTIONMAP_INJECT_GPU_FAILURE", at),
        );
        assert!(
            err.contains("the remaining batches run on the CPU reference"),
            "{err}"
        );
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.with_extension("meta.json")).unwrap(),
        )
        .unwrap();
        assert!(
            meta["fallback_to_cpu"]["reason"]
                .as_str()
                .is_some_and(|r| r.contains("injected device failure")),
            "{meta}"
        );
        // Within the GPU parity tolerance (tests/gpu.rs: 0.5 %) of the reference, every row.
        for metric in ["body_accel_rms", "working_space_peak", "body_accel_wk_rms"] {
            for (a, b) in column(&cpu, metric).iter().zip(column(&out, metric)) {
                assert!(
                    (a - b).abs() <= 0.005 * a.abs(),
                    "{metric}: {a} against {b}"
                );
            }
        }
    }
    // Asked for the GPU alone, the failure is the run's.
    let o = frictionmap()
        .args([
            "simulate",
            &s(&sc),
            "--backend",
            "gpu",
            "--out",
            &s(&dir.join("g.csv")),
        ])
        .env("FRICTIONMAP_INJECT_GPU_FAILURE", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(err.contains("injected device failure"), "{err}");
    assert!(
        !dir.join("g.csv").exists(),
        "nothing half-written at the final name"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// An output that cannot take the results (here a file-size limit, as a full disk or a quota
/// would) is found by the probe write before anything is computed.
#[test]
fn an_output_that_cannot_be_written_is_refused_before_the_computing() {
    let dir = scratch_dir("faults", "probe");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 32; trap '' XFSZ; exec \"$0\" simulate \"$1\" --backend cpu --out \"$2\"")
        .arg(env!("CARGO_BIN_EXE_frictionmap"))
        .arg(&sc)
        .arg(dir.join("r.csv"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    // A limit or a full disk is the machine's state, not a fault of the input: exit 1.
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot be written"), "{err}");
    assert!(
        !err.contains("done in"),
        "refused before the computing: {err}"
    );
    assert!(!dir.join("r.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A GPU batch that does not fit the device's memory (injected with FRICTIONMAP_INJECT_GPU_OOM:
/// any allocation above 2 instances fails) is run in halves until it fits: the table is the
/// unsplit run's byte for byte (each instance's result is its own), the user is told, and the
/// metadata counts the splits.
#[test]
fn a_batch_that_runs_out_of_gpu_memory_is_split() {
    if common::gpu().is_none() {
        return;
    }
    let dir = scratch_dir("faults", "oom");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let whole = dir.join("whole.csv");
    succeed(frictionmap().args(["simulate", &s(&sc), "--backend", "gpu", "--out", &s(&whole)]));
    let split = dir.join("split.csv");
    let err = succeed(
        frictionmap()
            .args(["simulate", &s(&sc), "--backend", "gpu", "--out", &s(&split)])
            .env("FRICTIONMAP_INJECT_GPU_OOM", "1"),
    );
    assert!(
        err.contains("running the batch of 3 instances in halves"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&split).unwrap()
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(split.with_extension("meta.json")).unwrap())
            .unwrap();
    // Each of the two groups of 3: 3 → 1 + 2, 2 → 1 + 1.
    assert_eq!(meta["gpu_out_of_memory_splits"], 4, "{meta}");
    assert!(meta.get("fallback_to_cpu").is_none(), "{meta}");
    let _ = std::fs::remove_dir_all(&dir);
}
