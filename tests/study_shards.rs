//! A study in shards (`sensitivity` and `map` with `--shard K/N`), joined by `merge` and
//! analysed with `--from-samples`: the merged samples are the unsharded run's table byte for
//! byte and the indices (the map) computed from them are the unsharded run's, on the CPU
//! reference and on the GPU; a shard's own table, another study's table and an edited table
//! are refused with a message naming the file.

mod common;

use common::{frictionmap, refused, scratch_dir, succeed};
use std::path::Path;

/// Three [space] parameters; the friction damper runs at a third of the passive car's step, so
/// the samples' work is unequal.
const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 1.0
settle_time = 0.5
[space]
mu = { from = 0.2, to = 0.6 }
b = { from = 1.0, to = 3.5 }
underlap = { from = 5e-5, to = 3e-4, scale = "log" }
"#;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

const SOBOL: [&str; 8] = [
    "--method",
    "sobol",
    "--metric",
    "body_accel_rms",
    "--baseline",
    "passive",
    "--samples",
    "8",
];

#[test]
fn four_sensitivity_shards_merged_give_the_unsharded_samples_and_indices() {
    let dir = scratch_dir("study_shards", "sensitivity");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let mut backends = vec!["cpu"];
    if common::gpu().is_some() {
        backends.push("gpu");
    }
    for backend in backends {
        let sens = |out: &Path| {
            let mut c = frictionmap();
            c.args(["sensitivity", &s(&sc)]).args(SOBOL).args([
                "--backend",
                backend,
                "--out-dir",
                &s(out),
            ]);
            // On the GPU a shard folds only the modes into its pipelines (--specialise full
            // would let a row's f32 digits move with its batch), so the unsharded run to
            // match is the one that does the same.
            if backend == "gpu" {
                c.args(["--specialise", "modes"]);
            }
            c
        };
        let whole = dir.join(format!("whole-{backend}"));
        succeed(&mut sens(&whole));
        let shards = dir.join(format!("shards-{backend}"));
        let mut rows = Vec::new();
        for k in 0..4 {
            let out = shards.join(k.to_string());
            succeed(sens(&out).args(["--shard", &format!("{k}/4")]));
            // A shard writes its rows and nothing of the analysis.
            assert!(!out.join("indices.csv").exists());
            let meta: serde_json::Value =
                serde_json::from_slice(&read(&out.join("samples.meta.json"))).unwrap();
            let shard = &meta["shard"];
            assert_eq!(shard["index"], k);
            assert_eq!(shard["total_rows"], 40);
            rows.push((
                shard["first_row"].as_u64().unwrap(),
                shard["end_row"].as_u64().unwrap(),
            ));
        }
        // Contiguous, covering, and each shard has some of the 40 samples.
        assert_eq!(rows[0].0, 0);
        assert_eq!(rows[3].1, 40);
        for w in rows.windows(2) {
            assert_eq!(w[0].1, w[1].0, "{rows:?}");
        }
        assert!(rows.iter().all(|(a, b)| b > a), "{rows:?}");
        let merged = dir.join(format!("merged-{backend}"));
        std::fs::create_dir_all(&merged).unwrap();
        // The folder holding one folder per shard, as an array job leaves it.
        succeed(
            frictionmap()
                .args(["merge", &s(&shards)])
                .args(["--out", &s(&merged.join("samples.csv"))]),
        );
        assert_eq!(
            read(&whole.join("samples.csv")),
            read(&merged.join("samples.csv")),
            "{backend}: merged samples differ from the unsharded run's"
        );
        succeed(sens(&merged).args(["--from-samples", &s(&merged.join("samples.csv"))]));
        assert_eq!(
            read(&whole.join("indices.csv")),
            read(&merged.join("indices.csv")),
            "{backend}: indices from the merged samples differ from the unsharded run's"
        );
        let meta: serde_json::Value =
            serde_json::from_slice(&read(&merged.join("sensitivity.meta.json"))).unwrap();
        let whole_meta: serde_json::Value =
            serde_json::from_slice(&read(&whole.join("sensitivity.meta.json"))).unwrap();
        assert_eq!(meta["content_hash"], whole_meta["content_hash"]);
        assert_eq!(meta["instances"], whole_meta["instances"]);
        assert_eq!(meta["backend"], backend);
        assert!(meta["from_samples"]
            .as_str()
            .unwrap()
            .ends_with("samples.csv"));
        assert_eq!(meta["samples_merged_from"].as_array().unwrap().len(), 4);
    }

    refused(
        frictionmap()
            .args(["sensitivity", &s(&sc)])
            .args(SOBOL)
            .args(["--specialise", "full", "--shard", "0/4"])
            .args(["--out-dir", &s(&dir.join("bad0"))]),
        "--specialise full with --shard",
    );
    // Refused, naming the file: one shard's table, another study's, an edited one.
    let cpu = |out: &str| {
        let mut c = frictionmap();
        c.args(["sensitivity", &s(&sc)]).args(SOBOL).args([
            "--backend",
            "cpu",
            "--out-dir",
            &s(&dir.join(out)),
        ]);
        c
    };
    refused(
        cpu("bad5").args(["--from-samples", "/dev/null"]),
        "not a regular file",
    );
    let part = dir.join("shards-cpu/2/samples.csv");
    let e = refused(
        cpu("bad1").args(["--from-samples", &s(&part)]),
        "this is shard 2 of 4 only",
    );
    assert!(e.contains(&s(&part)), "{e}");
    let merged = dir.join("merged-cpu/samples.csv");
    refused(
        frictionmap()
            .args(["sensitivity", &s(&sc)])
            .args(&SOBOL[..7])
            .args(["16", "--backend", "cpu", "--out-dir", &s(&dir.join("bad2"))])
            .args(["--from-samples", &s(&merged)]),
        "it comes from another study",
    );
    let edited_dir = dir.join("edited");
    std::fs::create_dir_all(&edited_dir).unwrap();
    let text = String::from_utf8(read(&merged)).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // Sample 5's mu moved: not this design's point any more.
    let mut cells: Vec<String> = lines[6].split(',').map(String::from).collect();
    cells[2] = "0.3".into();
    lines[6] = cells.join(",");
    std::fs::write(edited_dir.join("samples.csv"), lines.join("\n") + "\n").unwrap();
    std::fs::copy(
        dir.join("merged-cpu/samples.meta.json"),
        edited_dir.join("samples.meta.json"),
    )
    .unwrap();
    refused(
        cpu("bad3").args(["--from-samples", &s(&edited_dir.join("samples.csv"))]),
        // Its bytes are no longer those its metadata's checksum records.
        "was edited",
    );
    let mut lines: Vec<&str> = text.lines().collect();
    lines.truncate(30);
    std::fs::write(edited_dir.join("samples.csv"), lines.join("\n") + "\n").unwrap();
    refused(
        cpu("bad4").args(["--from-samples", &s(&edited_dir.join("samples.csv"))]),
        "the table is incomplete",
    );
    for bad in ["bad0", "bad1", "bad2", "bad3", "bad4"] {
        assert!(!dir.join(bad).join("indices.csv").exists(), "{bad}");
    }
}

#[test]
fn three_map_shards_merged_draw_the_unsharded_map() {
    let dir = scratch_dir("study_shards", "map");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let map = |out: &Path| {
        let mut c = frictionmap();
        c.args(["map", &s(&sc), "--x", "mu", "--y", "b", "--steps", "5"])
            .args(["--metric", "body_accel_rms", "--baseline", "passive"])
            .args(["--backend", "cpu", "--out-dir", &s(out)]);
        c
    };
    let whole = dir.join("whole");
    succeed(&mut map(&whole));
    let parts: Vec<String> = (0..3)
        .map(|k| {
            let out = dir.join(format!("shard{k}"));
            succeed(map(&out).args(["--shard", &format!("{k}/3")]));
            assert!(!out.join("map.png").exists());
            s(&out.join("map.csv"))
        })
        .collect();
    let merged = dir.join("merged");
    std::fs::create_dir_all(&merged).unwrap();
    succeed(
        frictionmap()
            .arg("merge")
            .args(&parts)
            .args(["--out", &s(&merged.join("map.csv"))]),
    );
    assert_eq!(read(&whole.join("map.csv")), read(&merged.join("map.csv")));
    // The analysis goes to a folder of its own: in the merged folder its map.meta.json would
    // replace the merged table's metadata, an input of the run (refused).
    refused(
        map(&merged).args(["--from-samples", &s(&merged.join("map.csv"))]),
        "an output never replaces an input",
    );
    let drawn = dir.join("drawn");
    succeed(map(&drawn).args(["--from-samples", &s(&merged.join("map.csv"))]));
    assert_eq!(read(&whole.join("map.csv")), read(&drawn.join("map.csv")));
    // The same picture, drawn from the same numbers.
    assert_eq!(read(&whole.join("map.svg")), read(&drawn.join("map.svg")));
    refused(
        frictionmap()
            .args(["map", &s(&sc), "--x", "mu", "--y", "b", "--steps", "6"])
            .args(["--metric", "body_accel_rms", "--baseline", "passive"])
            .args(["--out-dir", &s(&dir.join("bad"))])
            .args(["--from-samples", &s(&merged.join("map.csv"))]),
        "it comes from another study",
    );
}
