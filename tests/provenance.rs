//! Provenance: every simulate metadata file names the version, git revision, command line,
//! working folder, host and content hash; `frictionmap rerun` runs the recorded command again
//! and says whether it reproduced the table (and refuses what it cannot rerun).

mod common;

use common::{frictionmap, refused, scratch_dir, succeed};

const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 3.0
settle_time = 1.5
[sweep]
road_frequency = [1.0, 2.0]
"#;

#[test]
fn metadata_records_the_run_and_rerun_reproduces_it() {
    let dir = scratch_dir("provenance", "rerun");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let first = dir.join("first.csv");
    // Run from the scratch folder with a relative scenario path, as a user would.
    succeed(frictionmap().current_dir(&dir).args([
        "simulate",
        "s.toml",
        "--backend",
        "cpu",
        "--out",
        "first.csv",
    ]));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("first.meta.json")).unwrap())
            .unwrap();
    assert_eq!(
        meta["command_line"],
        serde_json::json!([
            "simulate",
            "s.toml",
            "--backend",
            "cpu",
            "--out",
            "first.csv"
        ])
    );
    assert_eq!(
        std::path::Path::new(meta["working_directory"].as_str().unwrap())
            .canonicalize()
            .unwrap(),
        dir.canonicalize().unwrap()
    );
    for key in [
        "git_revision",
        "host",
        "content_hash",
        "frictionmap_version",
    ] {
        assert!(
            meta[key].as_str().is_some_and(|v| !v.is_empty()),
            "{key}: {meta}"
        );
    }
    // From elsewhere, into another file: the same table.
    let again = dir.join("again.csv");
    let err = succeed(frictionmap().args([
        "rerun",
        dir.join("first.meta.json").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]));
    assert!(err.contains("reproduced"), "{err}");
    assert_eq!(
        std::fs::read(&first).unwrap(),
        std::fs::read(&again).unwrap()
    );
    // The scenario changed since: not reproduced, and said why (exit 1).
    std::fs::write(
        &sc,
        format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)
            .replace("duration = 3.0", "duration = 4.0"),
    )
    .unwrap();
    let o = frictionmap()
        .args([
            "rerun",
            dir.join("first.meta.json").to_str().unwrap(),
            "--out",
            dir.join("changed.csv").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("the inputs changed since"), "{err}");
    // What rerun cannot use.
    let bare = dir.join("bare.meta.json");
    std::fs::write(&bare, "{\"frictionmap_version\": \"0.0.1\"}").unwrap();
    refused(
        frictionmap().args(["rerun", bare.to_str().unwrap(), "--out", "x.csv"]),
        "records no command line",
    );
    let merge = dir.join("merge.meta.json");
    std::fs::write(
        &merge,
        format!(
            "{{\"command_line\": [\"merge\", \"a\"], \"working_directory\": {:?}}}",
            dir.display().to_string()
        ),
    )
    .unwrap();
    refused(
        frictionmap().args(["rerun", merge.to_str().unwrap(), "--out", "x.csv"]),
        "is not one rerun repeats",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `rerun` of a study folder says reproduced or not: a map, a sensitivity study and an
/// optimisation run again into another folder give the same result files byte for byte (and
/// optimise the same answer in summary.json); a result file changed since is named, exit 1.
#[test]
fn rerun_of_a_study_gives_a_verdict() {
    let dir = scratch_dir("provenance", "study");
    let sc = dir.join("s.toml");
    std::fs::write(
        &sc,
        format!(
            "{}\n[space]\nb = {{ from = 1.0, to = 3.0 }}\nmu = {{ from = 0.2, to = 0.6 }}\n{}",
            SCENARIO.replace("[sweep]\nroad_frequency = [1.0, 2.0]\n", ""),
            common::FRICTION_VS_PASSIVE
        ),
    )
    .unwrap();
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let fd = ["--case", "friction_damper", "--backend", "cpu"];
    let runs: [(&str, Vec<&str>, &str, &str); 3] = [
        (
            "map",
            vec!["--x", "b", "--y", "mu", "--steps", "3"],
            "map.meta.json",
            "map.csv",
        ),
        (
            "sensitivity",
            vec!["--method", "sobol", "--samples", "8"],
            "sensitivity.meta.json",
            "indices.csv",
        ),
        (
            "optimise",
            vec!["--budget", "12", "--population", "6"],
            "summary.json",
            "history.csv",
        ),
    ];
    for (sub, args, meta, result) in runs {
        let first = dir.join(format!("{sub}-1"));
        succeed(
            frictionmap()
                .args([sub, &s(&sc), "--metric", "body_accel_rms"])
                .args(fd)
                .args(&args)
                .args(["--out-dir", &s(&first)]),
        );
        let err = succeed(frictionmap().args([
            "rerun",
            &s(&first.join(meta)),
            "--out",
            &s(&dir.join(format!("{sub}-2"))),
        ]));
        assert!(
            err.contains("reproduced:") && err.contains(result),
            "{sub}: {err}"
        );
        // The original folder itself is never the rerun's output.
        refused(
            frictionmap()
                .args(["rerun", &s(&first.join(meta)), "--out", &s(&first)])
                .arg("--force"),
            "that is the folder of",
        );
        // A result file gone from the original folder: nothing to compare it with, said.
        let gone = dir.join(format!("{sub}-gone"));
        succeed(
            frictionmap()
                .args([sub, &s(&sc), "--metric", "body_accel_rms"])
                .args(fd)
                .args(&args)
                .args(["--out-dir", &s(&gone)]),
        );
        std::fs::remove_file(gone.join(result)).unwrap();
        let o = frictionmap()
            .args(["rerun", &s(&gone.join(meta))])
            .args(["--out", &s(&dir.join(format!("{sub}-gone-again")))])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{sub}: {err}");
        assert!(
            err.contains("gone from the original folder"),
            "{sub}: {err}"
        );
        // A result changed since: not reproduced, and named.
        let mut bytes = std::fs::read(first.join(result)).unwrap();
        bytes.extend_from_slice(b"\n");
        std::fs::write(first.join(result), bytes).unwrap();
        let o = frictionmap()
            .args(["rerun", &s(&first.join(meta))])
            .args(["--out", &s(&dir.join(format!("{sub}-3")))])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{sub}: {err}");
        assert!(
            err.contains("not reproduced in") && err.contains(&format!("{result} differ")),
            "{sub}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
