//! Checkpoint and resume (`simulate --batch-size N`, `--resume`): a run killed with SIGKILL at
//! several points, once with a half-written row after its last complete batch, and resumed
//! each time, writes the table of an uninterrupted run byte for byte, without running the
//! completed batches again; nothing ever appears at the final name before the end; a checkpoint
//! of another run, a missing one, or one left unresumed is refused.

mod common;

use common::{frictionmap, refused, scratch_dir, succeed};
use std::path::Path;

/// 30 instances, about half a second on the CPU reference: fifteen batches of two.
const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 12.0
settle_time = 2.0
[sweep]
road_frequency = [1.0, 1.5, 2.0, 3.0, 4.0]
mu = [0.2, 0.4, 0.6]
"#;

fn rows_done(state: &Path) -> usize {
    std::fs::read_to_string(state)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["rows"].as_u64())
        .unwrap_or(0) as usize
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

#[test]
fn a_killed_run_resumes_to_the_uninterrupted_table() {
    let dir = scratch_dir("resume", "kill");
    let sc = dir.join("s.toml");
    std::fs::write(&sc, format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE)).unwrap();
    let whole = dir.join("whole.csv");
    succeed(frictionmap().args(["simulate", &s(&sc), "--backend", "cpu", "--out", &s(&whole)]));
    let out = dir.join("r.csv");
    let state = dir.join("r.partial.json");
    let table = dir.join("r.partial.csv");
    let run = |resume: bool| {
        let mut c = frictionmap();
        c.args(["simulate", &s(&sc), "--backend", "cpu", "--batch-size", "2"])
            .args(["--out", &s(&out)]);
        if resume {
            c.arg("--resume");
        }
        c
    };
    let mut kept = Vec::new();
    let mut zombies = Vec::new();
    // Killed after 2, then 10, then 20 rows: each run resumes the one before.
    for (k, target) in [2usize, 10, 20].into_iter().enumerate() {
        let mut child = run(k > 0)
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let finished = loop {
            if rows_done(&state) >= target {
                break false;
            }
            if child.try_wait().unwrap().is_some() {
                break true;
            }
            std::thread::sleep(std::time::Duration::from_millis(2));
        };
        child.kill().ok(); // SIGKILL
        if k == 1 && !finished {
            // Left unreaped, as a container's init may leave it: a zombie until the end, which
            // must not keep its temporary files alive.
            let stat = format!("/proc/{}/stat", child.id());
            while !std::fs::read_to_string(&stat).is_ok_and(|t| t.contains(") Z")) {
                std::thread::sleep(std::time::Duration::from_millis(2));
            }
            zombies.push(child);
        } else {
            child.wait().unwrap();
        }
        if finished {
            break;
        }
        assert!(!out.exists(), "nothing at the final name before the end");
        kept.push(rows_done(&state));
        if k == 1 {
            // A batch killed while being written: a half row after the complete ones.
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new()
                .append(true)
                .open(&table)
                .unwrap();
            f.write_all(b"12,friction_damper,0.4,1.").unwrap();
        }
    }
    assert!(
        !kept.is_empty(),
        "the run finished before it could be killed"
    );
    let err = succeed(&mut run(true));
    let last = *kept.last().unwrap();
    assert!(
        err.contains(&format!("resuming: {last} rows of completed batches kept")),
        "{err}"
    );
    // The checkpoint is read before the planning, and only the rest of the 30 is planned.
    assert!(
        err.contains(&format!("plan: {} instances,", 30 - last)),
        "the resumed run plans only the {} instances left: {err}",
        30 - last
    );
    assert_eq!(
        std::fs::read(&whole).unwrap(),
        std::fs::read(&out).unwrap(),
        "resumed after kills at {kept:?} rows"
    );
    assert!(!state.exists() && !table.exists(), "the checkpoint is gone");
    // The resumed run's metadata reruns (whole, without --resume) to the same table.
    let again = dir.join("again.csv");
    let err =
        succeed(frictionmap().args(["rerun", &s(&dir.join("r.meta.json")), "--out", &s(&again)]));
    assert!(err.contains("reproduced"), "{err}");
    // And so are the killed runs' hidden temporary files.
    let hidden: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') && n.contains(".partial-"))
        .collect();
    assert!(hidden.is_empty(), "left behind: {hidden:?}");
    for mut z in zombies {
        z.wait().unwrap();
    }
    eprintln!("killed at {kept:?} rows; {last} reused by the last resume");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn checkpoints_that_do_not_fit_are_refused() {
    let dir = scratch_dir("resume", "refusals");
    let sc = dir.join("s.toml");
    let text = format!("{SCENARIO}{}", common::FRICTION_VS_PASSIVE);
    std::fs::write(&sc, &text).unwrap();
    let out = dir.join("r.csv");
    let cmd = |extra: &[&str]| {
        let mut c = frictionmap();
        c.args(["simulate", &s(&sc), "--backend", "cpu", "--out", &s(&out)])
            .args(extra);
        c
    };
    refused(&mut cmd(&["--resume"]), "nothing to resume");
    refused(
        &mut cmd(&["--batch-size", "0"]),
        "--batch-size = 0 is not allowed",
    );
    refused(
        &mut cmd(&["--batch-size", "2", "--seeds", "2"]),
        "with --seeds",
    );
    // A checkpoint left behind (as a killed run leaves it).
    std::fs::write(
        dir.join("r.partial.json"),
        "{\"content_hash\": \"0000000000000000\", \"rows\": 0, \"bytes\": 0}",
    )
    .unwrap();
    std::fs::write(dir.join("r.partial.csv"), "").unwrap();
    refused(
        &mut cmd(&["--batch-size", "2"]),
        "add --resume to continue it",
    );
    refused(
        &mut cmd(&["--batch-size", "2", "--resume"]),
        "is of another run",
    );
    // A checkpoint of this run (its content hash, from a finished run's metadata) whose counts
    // do not fit its table: rows that are not whole lines there, or not numbers.
    let probe = dir.join("probe.csv");
    succeed(
        frictionmap()
            .args(["simulate", &s(&sc), "--backend", "cpu"])
            .args(["--out", &s(&probe)]),
    );
    let hash = serde_json::from_str::<serde_json::Value>(
        &std::fs::read_to_string(dir.join("probe.meta.json")).unwrap(),
    )
    .unwrap()["content_hash"]
        .clone();
    std::fs::write(dir.join("r.partial.csv"), "a,b\n1,2\n3,4\n").unwrap();
    for (rows, bytes, needle) in [
        ("5", "12", "the two do not belong together"),
        ("1", "7", "end inside a row"),
        ("-1", "12", "`rows` is -1"),
        ("\"2\"", "12", "`rows` is \"2\""),
    ] {
        std::fs::write(
            dir.join("r.partial.json"),
            format!("{{\"content_hash\": {hash}, \"rows\": {rows}, \"bytes\": {bytes}}}"),
        )
        .unwrap();
        refused(&mut cmd(&["--batch-size", "2", "--resume"]), needle);
    }
    // A finished run's table is replaced only with --force.
    std::fs::remove_file(dir.join("r.partial.json")).unwrap();
    std::fs::remove_file(dir.join("r.partial.csv")).unwrap();
    succeed(&mut cmd(&[]));
    let first = std::fs::read(&out).unwrap();
    std::fs::write(&out, "kept\n").unwrap();
    let e = refused(&mut cmd(&[]), "exists (an earlier run's file); add --force");
    assert!(e.contains(&s(&out)), "{e}");
    assert_eq!(std::fs::read(&out).unwrap(), b"kept\n");
    succeed(&mut cmd(&["--force"]));
    assert_eq!(std::fs::read(&out).unwrap(), first);
    refused(&mut cmd(&["--force", "--resume"]), "cannot be used with");
    let _ = std::fs::remove_dir_all(&dir);
}
