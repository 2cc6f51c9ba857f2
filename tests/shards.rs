//! Shards (`simulate --shard K/N`) and `merge`: four shards merged are the unsharded table byte
//! for byte, on the CPU reference and on the GPU; the split follows the estimated work; the batch
//! systems' variables name the shard; a missing, duplicate, foreign or mixed-backend shard is
//! refused with a message naming it.

mod common;

use common::{frictionmap, refused, scratch_dir, succeed};
use std::path::{Path, PathBuf};

/// 30 instances of unequal work: the friction damper runs at a third of the passive car's step.
const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 3.0
settle_time = 1.5
[sweep]
road_frequency = [1.0, 1.5, 2.0, 3.0, 4.0]
mu = [0.2, 0.4, 0.6]
"#;

fn scenario() -> String {
    format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn meta(csv: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(csv.with_extension("meta.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Runs the scenario whole and in `n` shards on `backend`; returns the whole table and the
/// shards' tables.
fn run(dir: &Path, scenario: &Path, backend: &str, n: usize) -> (PathBuf, Vec<PathBuf>) {
    let whole = dir.join(format!("whole-{backend}.csv"));
    succeed(
        frictionmap()
            .args(["simulate", &s(scenario), "--backend", backend])
            // On the GPU shards fold only the modes (the default with --shard); so does this.
            .args(["--specialise", "modes", "--out", &s(&whole)]),
    );
    let parts: Vec<PathBuf> = (0..n)
        .map(|k| {
            let part = dir.join(format!("{backend}-shards/part{k}.csv"));
            std::fs::create_dir_all(part.parent().unwrap()).unwrap();
            succeed(
                frictionmap()
                    .args(["simulate", &s(scenario), "--backend", backend])
                    .args(["--shard", &format!("{k}/{n}"), "--out", &s(&part)]),
            );
            part
        })
        .collect();
    (whole, parts)
}

#[test]
fn merged_shards_are_the_unsharded_table_byte_for_byte() {
    let dir = scratch_dir("shards", "merge");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, scenario()).unwrap();
    let mut backends = vec!["cpu"];
    if common::gpu().is_some() {
        backends.push("gpu");
    }
    for backend in backends {
        let (whole, parts) = run(&dir, &sc, backend, 4);
        let merged = dir.join(format!("merged-{backend}.csv"));
        // The folder of shards, as an array job leaves it.
        succeed(
            frictionmap()
                .args(["merge", &s(parts[0].parent().unwrap())])
                .args(["--out", &s(&merged)]),
        );
        assert_eq!(
            std::fs::read(&whole).unwrap(),
            std::fs::read(&merged).unwrap(),
            "{backend}: merged shards against the whole run"
        );
        // Every shard carries the whole run's content hash; the ranges tile the run.
        let hash = meta(&whole)["content_hash"].clone();
        let mut next = 0;
        // Each shard's estimated work, the partition's measure (planned without choosing any
        // step, so that a shard plans only its own part): a row's steps at the largest step,
        // duration/DT_MAX, times its model's cost, where it does not repeat an earlier one (the passive car does not
        // read μ, so it is computed once per road frequency).
        let mut work = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut largest: f64 = 0.0;
        for (k, p) in parts.iter().enumerate() {
            let m = meta(p);
            assert_eq!(m["content_hash"], hash);
            assert_eq!(m["shard"]["index"], k);
            assert_eq!(m["shard"]["first_instance"], next);
            next = m["shard"]["end_instance"].as_u64().unwrap();
            let mut r = csv::Reader::from_path(p).unwrap();
            let h = r.headers().unwrap().clone();
            let col = |name: &str| h.iter().position(|c| c == name).unwrap();
            let (idt, icase, if0, imu) = (col("dt"), col("case"), col("road_frequency"), col("mu"));
            let rows: Vec<f64> = r
                .records()
                .map(|x| {
                    let x = x.unwrap();
                    let mu = if &x[icase] == "passive" { "" } else { &x[imu] };
                    let key = format!("{}/{}/{mu}", &x[icase], &x[if0]);
                    // Each row ran at its own step, at most DT_MAX.
                    assert!(x[idt].parse::<f64>().unwrap() <= 1e-4);
                    // Each step weighed by its model's cost (relative_step_cost: the passive
                    // quarter car's is half the friction damper's).
                    let cost = if &x[icase] == "passive" { 0.5 } else { 1.0 };
                    if seen.insert(key) {
                        cost * 3.0 / 1e-4
                    } else {
                        0.0
                    }
                })
                .collect();
            largest = rows.iter().copied().fold(largest, f64::max);
            work.push(rows.iter().sum::<f64>());
        }
        assert_eq!(next, 30);
        // Balanced by estimated work: the 12 passive rows that repeat an earlier one weigh
        // nothing, so the shards' instance counts differ while their work stays within one
        // instance's of a quarter each.
        let total: f64 = work.iter().sum();
        for w in &work {
            assert!(
                (w - total / 4.0).abs() <= largest,
                "{work:?} against {} (largest instance {largest})",
                total / 4.0
            );
        }
        let merged_meta = meta(&merged);
        assert!(merged_meta.get("shard").is_none());
        assert_eq!(merged_meta["instances"], 30);
        // (instance_steps counts what was computed: the whole run computes the passive car
        // once for its three values of μ, which it does not read; shards may each compute it.)
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_shards_are_refused_naming_them() {
    let dir = scratch_dir("shards", "refusals");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, scenario()).unwrap();
    let (_, parts) = run(&dir, &sc, "cpu", 4);
    let out = dir.join("merged.csv");
    let merge = |inputs: &[&PathBuf]| {
        let mut c = frictionmap();
        c.arg("merge");
        for i in inputs {
            c.arg(i);
        }
        c.args(["--out", &s(&out)]);
        c
    };
    refused(
        &mut merge(&[&parts[0], &parts[1], &parts[3]]),
        "shard 2 of 4 missing",
    );
    // A copy of shard 1 beside the original.
    let copy = dir.join("copy.csv");
    std::fs::copy(&parts[1], &copy).unwrap();
    std::fs::copy(
        parts[1].with_extension("meta.json"),
        copy.with_extension("meta.json"),
    )
    .unwrap();
    let err = refused(
        &mut merge(&[&parts[0], &parts[1], &copy, &parts[2], &parts[3]]),
        "shard 1 of 4 appears twice",
    );
    assert!(err.contains("copy.csv"), "{err}");
    // A shard of another run (a longer duration).
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        scenario().replace("duration = 3.0", "duration = 3.5"),
    )
    .unwrap();
    let foreign = dir.join("foreign.csv");
    succeed(
        frictionmap()
            .args(["simulate", &s(&other), "--backend", "cpu"])
            .args(["--shard", "2/4", "--out", &s(&foreign)]),
    );
    let err = refused(
        &mut merge(&[&parts[0], &parts[1], &foreign, &parts[3]]),
        "comes from another run",
    );
    assert!(err.contains("foreign.csv"), "{err}");
    // A table cut short.
    let cut = dir.join("cut.csv");
    let text = std::fs::read_to_string(&parts[2]).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(&cut, lines[..lines.len() - 1].join("\n") + "\n").unwrap();
    std::fs::copy(
        parts[2].with_extension("meta.json"),
        cut.with_extension("meta.json"),
    )
    .unwrap();
    refused(
        &mut merge(&[&parts[0], &parts[1], &cut, &parts[3]]),
        "the table is incomplete or was edited",
    );
    // A last row without its line end (it would be glued to the next shard's first).
    let unended = dir.join("unended.csv");
    std::fs::write(&unended, text.trim_end_matches('\n')).unwrap();
    std::fs::copy(
        parts[2].with_extension("meta.json"),
        unended.with_extension("meta.json"),
    )
    .unwrap();
    refused(
        &mut merge(&[&parts[0], &parts[1], &unended, &parts[3]]),
        // Its checksum no longer matches its metadata's.
        "the table is incomplete or was edited",
    );
    // A row blanked, and two rows swapped.
    let lines: Vec<&str> = text.lines().collect();
    for (name, edit) in [("blank", 0), ("swapped", 1)] {
        let mut l: Vec<String> = lines.iter().map(|x| x.to_string()).collect();
        if edit == 0 {
            l[2] = String::new();
        } else {
            l.swap(1, 2);
        }
        let edited = dir.join(format!("{name}.csv"));
        std::fs::write(&edited, l.join("\n") + "\n").unwrap();
        std::fs::copy(
            parts[2].with_extension("meta.json"),
            edited.with_extension("meta.json"),
        )
        .unwrap();
        refused(
            &mut merge(&[&parts[0], &parts[1], &edited, &parts[3]]),
            "the table is incomplete or was edited",
        );
    }
    // Metadata that is a pipe (reading it would block): refused, not waited on.
    let piped = dir.join("piped.csv");
    std::fs::copy(&parts[2], &piped).unwrap();
    assert!(std::process::Command::new("mkfifo")
        .arg(piped.with_extension("meta.json"))
        .status()
        .unwrap()
        .success());
    let o = merge(&[&parts[0], &parts[1], &piped, &parts[3]])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    // The input's fault, like a missing metadata file: exit 2.
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("piped.meta.json is needed to merge it: not a regular file"),
        "{err}"
    );
    // A shard record edited out of shape.
    let edited = dir.join("edited.csv");
    std::fs::copy(&parts[2], &edited).unwrap();
    let meta_text = std::fs::read_to_string(parts[2].with_extension("meta.json")).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&meta_text).unwrap();
    m["shard"]["end_instance"] = serde_json::json!(0);
    std::fs::write(edited.with_extension("meta.json"), m.to_string()).unwrap();
    refused(
        &mut merge(&[&parts[0], &parts[1], &edited, &parts[3]]),
        "does not hold together",
    );
    m["shard"]["index"] = serde_json::json!(-1);
    std::fs::write(edited.with_extension("meta.json"), m.to_string()).unwrap();
    refused(
        &mut merge(&[&parts[0], &parts[1], &edited, &parts[3]]),
        "its shard record's `index` is -1",
    );
    refused(
        &mut merge(&[&parts[0], &dir.join("nope.csv")]),
        "nope.csv: no such file",
    );
    // Never onto a device (no sidecar beside it), never over a table without --force.
    refused(
        frictionmap()
            .arg("merge")
            .args(&parts)
            .args(["--out", "/dev/null"]),
        "not a regular file",
    );
    succeed(&mut merge(&[&parts[0], &parts[1], &parts[2], &parts[3]]));
    refused(
        &mut merge(&[&parts[0], &parts[1], &parts[2], &parts[3]]),
        "add --force to replace it",
    );
    std::fs::remove_file(&out).unwrap();
    std::fs::remove_file(out.with_extension("meta.json")).unwrap();
    // An unsharded table, and a shard on another backend.
    let whole = dir.join("whole-cpu.csv");
    refused(&mut merge(&[&whole]), "not a shard");
    if common::gpu().is_some() {
        let on_gpu = dir.join("gpu2.csv");
        succeed(
            frictionmap()
                .args(["simulate", &s(&sc), "--backend", "gpu"])
                .args(["--shard", "2/4", "--out", &s(&on_gpu)]),
        );
        refused(
            &mut merge(&[&parts[0], &parts[1], &on_gpu, &parts[3]]),
            "run every shard on one backend",
        );
    }
    // The flag itself.
    for (args, needle) in [
        (vec!["--shard", "4/4"], "K = 4 is not below N = 4"),
        (vec!["--shard", "x/4"], "is not a whole number"),
        (vec!["--shard", "auto"], "neither SLURM_ARRAY_TASK_ID"),
        (
            vec!["--shard", "0/2", "--seeds", "2"],
            "--shard with --seeds",
        ),
    ] {
        let mut c = frictionmap();
        c.args(["simulate", &s(&sc), "--backend", "cpu"])
            .args(&args)
            .args(["--out", &s(&dir.join("x.csv"))])
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX");
        refused(&mut c, needle);
    }
    refused(
        frictionmap().args(["simulate", &s(&sc), "--backend", "cpu", "--shard", "0/2"]),
        "give --out FILE.csv",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_slurm_array_task_and_a_kubernetes_index_name_their_shard() {
    let dir = scratch_dir("shards", "env");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, scenario()).unwrap();
    let slurm = dir.join("slurm.csv");
    let err = succeed(
        frictionmap()
            .args(["simulate", &s(&sc), "--backend", "cpu", "--shard", "auto"])
            .args(["--out", &s(&slurm)])
            .env("SLURM_ARRAY_TASK_ID", "3")
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "4")
            .env_remove("SLURM_ARRAY_TASK_COUNT"),
    );
    assert!(err.contains("shard 2 of 4"), "{err}");
    assert_eq!(meta(&slurm)["shard"]["index"], 2);
    let k8s = dir.join("k8s.csv");
    let err = succeed(
        frictionmap()
            .args(["simulate", &s(&sc), "--backend", "cpu", "--shard", "auto/4"])
            .args(["--out", &s(&k8s)])
            .env_remove("SLURM_ARRAY_TASK_ID")
            .env("JOB_COMPLETION_INDEX", "2"),
    );
    assert!(err.contains("shard 2 of 4"), "{err}");
    // The same shard either way.
    assert_eq!(std::fs::read(&slurm).unwrap(), std::fs::read(&k8s).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped Kubernetes manifest: an Indexed Job whose pods take `--shard auto/N` with N its
/// completions, and name their tables by the index (the mapping the test above runs).
#[test]
fn the_kubernetes_manifest_shards_by_its_completion_index() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/kubernetes/indexed-job.yaml"),
    )
    .unwrap();
    let value = |key: &str| -> usize {
        text.lines()
            .find_map(|l| l.trim().strip_prefix(key))
            .unwrap_or_else(|| panic!("no {key}"))
            .trim()
            .parse()
            .unwrap()
    };
    let completions = value("completions:");
    assert!(text.contains("completionMode: Indexed"));
    assert!(
        text.contains(&format!("--shard auto/{completions}")),
        "--shard auto/N must name the Job's {completions} completions"
    );
    assert!(text.contains("part-${JOB_COMPLETION_INDEX}.csv"));
}
