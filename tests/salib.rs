//! The sensitivity study's samples.csv layout, as the README documents it, reconstructs the
//! indices in SALib: `tests/python/salib_from_samples.py` reorders the block-major table into
//! SALib's sample-major one and compares `SALib.analyze.sobol` with indices.csv (to 1e-9; the
//! estimators are the same). Skipped, loudly, where Python with SALib is missing, unless
//! FRICTIONMAP_REQUIRE_PYTHON=1 (CI sets it), which makes that a failure.

mod common;

use std::process::Command;

#[test]
fn salib_reconstructs_the_indices_from_samples_csv() {
    let have = Command::new("python3")
        .args(["-c", "import SALib, numpy"])
        .status()
        .is_ok_and(|s| s.success());
    if !have {
        assert!(
            std::env::var("FRICTIONMAP_REQUIRE_PYTHON").is_err(),
            "FRICTIONMAP_REQUIRE_PYTHON is set and python3 cannot import SALib and numpy"
        );
        eprintln!("SKIPPED: python3 with SALib is missing (pip install SALib)");
        return;
    }
    let dir = common::scratch_dir("salib", "sobol");
    let scenario = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/sensitivity_hydraulics.toml");
    let out = dir.join("study");
    common::succeed(
        common::frictionmap()
            .args(["sensitivity", scenario.to_str().unwrap()])
            .args(["--method", "sobol", "--metric", "body_accel_rms"])
            .args([
                "--case",
                "friction_damper",
                "--samples",
                "16",
                "--backend",
                "cpu",
            ])
            .args(["--out-dir", out.to_str().unwrap()]),
    );
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/salib_from_samples.py");
    let o = Command::new("python3")
        .arg(&script)
        .arg(&out)
        .arg("body_accel_rms")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(text.contains("largest difference"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
