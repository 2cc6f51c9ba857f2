//! The CLI's promise (README, "What a run promises"): an output never replaces an input, is
//! never written through a link, replaces an earlier run's file only with `--force`, is locked
//! while a run writes it, and a table is checked against the checksum its metadata or
//! checkpoint records before `--resume`, `merge` or `--from-samples` use it. One test per
//! class of fault found by attacking the CLI; each checks that nothing was destroyed.

mod common;

use common::{failed, frictionmap, refused, scratch_dir, succeed};
use std::path::Path;

const SCENARIO: &str = r#"
[simulation]
model = "quarter_car"
road = "sine"
duration = 3.0
settle_time = 1.0
[sweep]
road_frequency = [1.0, 2.0, 3.0, 4.0]
"#;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn scenario(dir: &Path) -> std::path::PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(&p, SCENARIO).unwrap();
    p
}

fn simulate(sc: &Path, out: &Path) -> std::process::Command {
    let mut c = frictionmap();
    c.args(["simulate", &s(sc), "--backend", "cpu", "--out", &s(out)]);
    c
}

#[test]
fn a_checkpoint_never_truncates_an_input_or_a_file_behind_a_link() {
    let dir = scratch_dir("trust", "checkpoint");
    let sc = scenario(&dir);
    let out = dir.join("r.csv");
    let partial = dir.join("r.partial.csv");
    // The --params table where the checkpoint table would go.
    std::fs::write(&partial, "road_frequency\n1.5\n2.5\n").unwrap();
    refused(
        simulate(&sc, &out).args(["--batch-size", "2", "--params", &s(&partial)]),
        "is the --params table",
    );
    assert_eq!(
        std::fs::read_to_string(&partial).unwrap(),
        "road_frequency\n1.5\n2.5\n"
    );
    // A symbolic link to a file elsewhere, and a hard link to the scenario.
    std::fs::remove_file(&partial).unwrap();
    let elsewhere = dir.join("precious.txt");
    std::fs::write(&elsewhere, "keep me\n").unwrap();
    std::os::unix::fs::symlink(&elsewhere, &partial).unwrap();
    refused(
        simulate(&sc, &out).args(["--batch-size", "2"]),
        "symbolic link",
    );
    assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep me\n");
    std::fs::remove_file(&partial).unwrap();
    std::fs::hard_link(&sc, &partial).unwrap();
    refused(
        simulate(&sc, &out).args(["--batch-size", "2"]),
        "is the scenario",
    );
    assert_eq!(std::fs::read_to_string(&sc).unwrap(), SCENARIO);
    // A leftover table without its state: an earlier file, replaced only with --force.
    std::fs::remove_file(&partial).unwrap();
    std::fs::write(&partial, "left over\n").unwrap();
    refused(simulate(&sc, &out).args(["--batch-size", "2"]), "--force");
    assert_eq!(std::fs::read_to_string(&partial).unwrap(), "left over\n");
    succeed(simulate(&sc, &out).args(["--batch-size", "2", "--force"]));
    assert!(out.is_file() && !partial.exists());
}

#[test]
fn an_output_is_never_written_through_a_link() {
    let dir = scratch_dir("trust", "links");
    let sc = scenario(&dir);
    let elsewhere = dir.join("elsewhere.csv");
    std::fs::write(&elsewhere, "keep me\n").unwrap();
    let out = dir.join("link.csv");
    std::os::unix::fs::symlink(&elsewhere, &out).unwrap();
    for extra in [&[][..], &["--batch-size", "2"][..], &["--force"][..]] {
        refused(simulate(&sc, &out).args(extra), "symbolic link");
        assert_eq!(std::fs::read_to_string(&elsewhere).unwrap(), "keep me\n");
        assert!(out.is_symlink());
    }
    // A hard link to the scenario as --out: the same file by identity.
    let hard = dir.join("hard.csv");
    std::fs::hard_link(&sc, &hard).unwrap();
    refused(simulate(&sc, &hard).arg("--force"), "is the scenario");
    assert_eq!(std::fs::read_to_string(&sc).unwrap(), SCENARIO);
    // /dev/null is a stream, written directly.
    succeed(&mut simulate(&sc, Path::new("/dev/null")));
}

#[test]
fn studies_and_plots_never_replace_their_inputs() {
    let dir = scratch_dir("trust", "inputs");
    let sc_text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/map_mu_b.toml"
    ))
    .unwrap();
    // The scenario sits in --out-dir under the name of the map's metadata.
    let out = dir.join("m");
    std::fs::create_dir_all(&out).unwrap();
    let sc = out.join("map.meta.json");
    std::fs::write(&sc, &sc_text).unwrap();
    let map = |force: bool| {
        let mut c = frictionmap();
        c.args(["map", &s(&sc), "--x", "mu", "--y", "b", "--metric"])
            .args(["body_accel_rms", "--steps", "2", "--backend", "cpu"])
            .args(["--case", "friction_damper"])
            .args(["--out-dir", &s(&out)]);
        if force {
            c.arg("--force");
        }
        c
    };
    refused(&mut map(false), "is the scenario");
    refused(&mut map(true), "is the scenario");
    assert_eq!(std::fs::read_to_string(&sc).unwrap(), sc_text);
    // plot --out STEM where the input table is STEM.svg.
    let run = dir.join("run.csv");
    succeed(&mut simulate(&scenario(&dir), &run));
    let table = dir.join("fig.svg");
    std::fs::copy(&run, &table).unwrap();
    let before = std::fs::read(&table).unwrap();
    for force in [false, true] {
        let mut c = frictionmap();
        c.args(["plot", &s(&table), "--x", "road_frequency", "--y"])
            .args(["transmissibility", "--out", &s(&dir.join("fig"))]);
        if force {
            c.arg("--force");
        }
        refused(&mut c, "is the input table");
        assert_eq!(std::fs::read(&table).unwrap(), before);
    }
    // pareto --out the input.
    refused(
        frictionmap()
            .args([
                "pareto",
                &s(&run),
                "--minimise",
                "transmissibility",
                "--force",
            ])
            .args(["--out", &s(&run)]),
        "is the input table",
    );
}

#[test]
fn an_earlier_runs_files_are_replaced_only_with_force() {
    let dir = scratch_dir("trust", "force");
    let sc = scenario(&dir);
    let out = dir.join("r.csv");
    // An existing metadata file with no table beside it.
    let meta = dir.join("r.meta.json");
    std::fs::write(&meta, "{}\n").unwrap();
    refused(&mut simulate(&sc, &out), "--force");
    assert_eq!(std::fs::read_to_string(&meta).unwrap(), "{}\n");
    succeed(simulate(&sc, &out).arg("--force"));
    // A study folder: the second map into it is refused, then replaced with --force.
    let map_sc = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/map_mu_b.toml");
    let mdir = dir.join("map");
    let map = || {
        let mut c = frictionmap();
        c.args(["map", map_sc, "--x", "mu", "--y", "b", "--metric"])
            .args(["body_accel_rms", "--steps", "2", "--backend", "cpu"])
            .args(["--case", "friction_damper"])
            .args(["--out-dir", &s(&mdir)]);
        c
    };
    succeed(&mut map());
    let first = std::fs::read(mdir.join("map.csv")).unwrap();
    refused(&mut map(), "--force");
    assert_eq!(std::fs::read(mdir.join("map.csv")).unwrap(), first);
    succeed(map().arg("--force"));
    // Two optimise shards into one folder.
    let opt_sc = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/design_sine_sweep.toml"
    );
    let odir = dir.join("opt");
    let opt = |k: usize| {
        let mut c = frictionmap();
        c.args([
            "optimise",
            opt_sc,
            "--metric",
            "body_accel_rms",
            "--budget",
            "4",
        ])
        .args(["--case", "friction_damper"])
        .args(["--backend", "cpu", "--shard", &format!("{k}/2")])
        .args(["--out-dir", &s(&odir)]);
        c
    };
    succeed(&mut opt(0));
    let summary = std::fs::read(odir.join("summary.json")).unwrap();
    refused(&mut opt(1), "--force");
    assert_eq!(std::fs::read(odir.join("summary.json")).unwrap(), summary);
    // pareto --out an existing file.
    let front = dir.join("front.csv");
    std::fs::write(&front, "mine\n").unwrap();
    refused(
        frictionmap()
            .args(["pareto", &s(&out), "--minimise", "transmissibility"])
            .args(["--out", &s(&front)]),
        "--force",
    );
    assert_eq!(std::fs::read_to_string(&front).unwrap(), "mine\n");
}

/// A scenario that runs for a few seconds on the CPU reference.
const SLOW: &str = r#"
[simulation]
model = "quarter_car"
road = "random"
duration = 40.0
settle_time = 1.0
[sweep]
road_seed = { from = 1, to = 64, steps = 64 }
"#;

#[test]
fn a_second_run_into_a_locked_output_is_refused_and_a_dead_holders_lock_is_taken_over() {
    let dir = scratch_dir("trust", "lock");
    let slow = dir.join("slow.toml");
    std::fs::write(&slow, SLOW).unwrap();
    let out = dir.join("r.csv");
    let mut first = frictionmap()
        .args([
            "simulate",
            &s(&slow),
            "--backend",
            "cpu",
            "--batch-size",
            "8",
        ])
        .args(["--out", &s(&out)])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let lock = dir.join(".r.csv.lock");
    let t0 = std::time::Instant::now();
    while !lock.exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(lock.exists(), "the first run took no lock");
    let pid = first.id().to_string();
    let err = failed(
        simulate(&slow, &out).arg("--force"),
        "is being written by another frictionmap run",
    );
    assert!(err.contains(&pid), "{err}");
    // --resume while the original still runs.
    failed(
        simulate(&slow, &out).args(["--batch-size", "8", "--resume"]),
        &pid,
    );
    assert!(first.wait().unwrap().success());
    assert!(!lock.exists(), "the lock file is removed at the end");
    // A lock file left by a process that died holds no lock: the next run takes it over.
    let quick = scenario(&dir);
    let out2 = dir.join("q.csv");
    std::fs::write(dir.join(".q.csv.lock"), "999999999\n").unwrap();
    succeed(&mut simulate(&quick, &out2));
    assert!(!dir.join(".q.csv.lock").exists());
}

#[test]
fn results_that_would_go_nowhere_fail_with_one_line() {
    let dir = scratch_dir("trust", "stdout");
    let sc = scenario(&dir);
    let bin = env!("CARGO_BIN_EXE_frictionmap");
    // Standard output closed: the rows would go nowhere.
    let o = std::process::Command::new("sh")
        .args([
            "-c",
            &format!("'{bin}' simulate '{}' --backend cpu >&-", s(&sc)),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("standard output"), "{err}");
    // Standard output full: an error line, no panic (exit 101).
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    if let Ok(full) = full {
        for args in [
            &["params"][..],
            &["metrics"][..],
            &["--help"][..],
            &["simulate", "--help"][..],
        ] {
            let o = std::process::Command::new(bin)
                .args(args)
                .stdout(full.try_clone().unwrap())
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
            assert!(!err.contains("panicked"), "{err}");
        }
    } else {
        eprintln!("\n!!!!!!!! SKIPPING the full-standard-output check: no /dev/full !!!!!!!!\n");
    }
}

#[test]
fn a_tampered_or_foreign_checkpoint_is_refused() {
    let dir = scratch_dir("trust", "resume");
    let sc = scenario(&dir);
    let out = dir.join("r.csv");
    let partial = dir.join("r.partial.csv");
    let state = dir.join("r.partial.json");
    // A checkpoint as a killed run leaves it: its state and table, not renamed yet.
    let leave = || {
        succeed(simulate(&sc, &out).args(["--batch-size", "2", "--force"]));
        // Recreate what a killed run leaves from the finished table's first batch.
        let text = std::fs::read_to_string(&out).unwrap();
        let lines: Vec<&str> = text.lines().take(3).collect();
        let body = format!("{}\n", lines.join("\n"));
        std::fs::write(&partial, &body).unwrap();
        let v = serde_json::json!({
            "content_hash": serde_json::from_str::<serde_json::Value>(
                &std::fs::read_to_string(dir.join("r.meta.json")).unwrap()
            ).unwrap()["content_hash"],
            "rows": 2,
            "bytes": body.len(),
            "table_sha256": sha256(body.as_bytes()),
            "computed_by": {"backend": "cpu", "adapter": "f64 reference", "specialise": "none"},
        });
        std::fs::write(&state, v.to_string()).unwrap();
        std::fs::remove_file(&out).unwrap();
        std::fs::remove_file(dir.join("r.meta.json")).unwrap();
        body
    };
    let resume = || {
        let mut c = simulate(&sc, &out);
        c.args(["--batch-size", "2", "--resume"]);
        c
    };
    // Untouched, it resumes.
    leave();
    succeed(&mut resume());
    // An edited digit, swapped rows, CRLF line ends: each refused, the checkpoint kept.
    for (what, edit) in [
        (
            "digit",
            &(|t: &str| t.replacen('1', "2", 1)) as &dyn Fn(&str) -> String,
        ),
        ("swap", &|t: &str| {
            let l: Vec<&str> = t.lines().collect();
            format!("{}\n{}\n{}\n", l[0], l[2], l[1])
        }),
        ("crlf", &|t: &str| t.replace('\n', "\r\n")),
    ] {
        let body = leave();
        let edited = edit(&body);
        assert_ne!(edited, body, "{what}");
        // The same length where the edit keeps it, so that only the checksum can tell.
        std::fs::write(&partial, &edited).unwrap();
        let o = resume().output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(
            partial.exists() && state.exists(),
            "{what}: checkpoint lost"
        );
        assert!(!out.exists(), "{what}: a table was written");
        std::fs::remove_file(&partial).unwrap();
        std::fs::remove_file(&state).unwrap();
    }
    // A checkpoint of another backend: the rest would be computed in f32.
    if common::gpu().is_some() {
        leave();
        refused(
            frictionmap()
                .args(["simulate", &s(&sc), "--backend", "gpu", "--out", &s(&out)])
                .args(["--batch-size", "2", "--resume"]),
            "one table never mixes them",
        );
        assert!(partial.exists() && state.exists());
    }
}

fn sha256(b: &[u8]) -> String {
    frictionmap::run::output::digest::sha256_hex(b)
}

#[test]
fn merge_and_from_samples_refuse_a_table_edited_after_it_was_written() {
    let dir = scratch_dir("trust", "merge");
    let sc = scenario(&dir);
    two_shards(&sc, &dir, "shard");
    let shard = dir.join("shard1.csv");
    let good = std::fs::read_to_string(&shard).unwrap();
    let merged = dir.join("merged.csv");
    // Edits the checks by shape pass: a digit, NaN and inf in a metric, a NUL byte.
    let last = good.lines().last().unwrap().to_string();
    let cells: Vec<&str> = last.split(',').collect();
    let metric = cells.len() - 2;
    let with_cell = |v: &str| {
        let mut c = cells.clone();
        c[metric] = v;
        good.replace(&last, &c.join(","))
    };
    let digit = {
        let m = cells[metric];
        let d = if m.ends_with('1') { "2" } else { "1" };
        with_cell(&format!("{}{d}", &m[..m.len() - 1]))
    };
    for (what, edited) in [
        ("digit", digit),
        ("nan", with_cell("NaN")),
        ("inf", with_cell("inf")),
        ("empty", with_cell("")),
        ("nul", good.replacen(',', "\0,", 1)),
    ] {
        std::fs::write(&shard, &edited).unwrap();
        refused(
            frictionmap()
                .args(["merge", &s(&dir.join("shard0.csv")), &s(&shard)])
                .args(["--out", &s(&merged)]),
            "was edited",
        );
        assert!(!merged.exists(), "{what}: merged anyway");
    }
    std::fs::write(&shard, &good).unwrap();
    succeed(
        frictionmap()
            .args(["merge", &s(&dir.join("shard0.csv")), &s(&shard)])
            .args(["--out", &s(&merged)]),
    );
    // A study's samples edited ×10 before --from-samples.
    let sdir = dir.join("sens");
    succeed(&mut morris(&["--out-dir", &s(&sdir)]));
    let samples = sdir.join("samples.csv");
    let text = std::fs::read_to_string(&samples).unwrap();
    let row = text.lines().nth(1).unwrap().to_string();
    let mut c: Vec<String> = row.split(',').map(String::from).collect();
    let v: f64 = c.last().unwrap().parse().unwrap();
    *c.last_mut().unwrap() = format!("{:?}", v * 10.0);
    std::fs::write(&samples, text.replace(&row, &c.join(","))).unwrap();
    refused(
        &mut morris(&[
            "--from-samples",
            &s(&samples),
            "--out-dir",
            &s(&dir.join("again")),
        ]),
        "was edited",
    );
}

/// A short Morris study of the shipped hydraulics scenario on the CPU reference.
fn morris(extra: &[&str]) -> std::process::Command {
    let sc = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/sensitivity_hydraulics.toml"
    );
    let mut c = frictionmap();
    c.args(["sensitivity", sc, "--method", "morris", "--samples", "2"])
        .args(["--metric", "body_accel_rms", "--backend", "cpu"])
        .args(["--case", "friction_damper"])
        .args(extra);
    c
}

/// The scenario's two simulate shards, `STEM0.csv` and `STEM1.csv` in `dir`.
fn two_shards(sc: &Path, dir: &Path, stem: &str) {
    for k in 0..2 {
        succeed(
            simulate(sc, &dir.join(format!("{stem}{k}.csv"))).args(["--shard", &format!("{k}/2")]),
        );
    }
}

/// A small tmpfs as root: a full disk, for real. Elsewhere the test says loudly that it did
/// not run.
#[test]
fn a_failed_replacement_on_a_full_disk_leaves_the_previous_pair() {
    let dir = scratch_dir("trust", "full");
    let mnt = dir.join("disk");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=1m", "tmpfs", &s(&mnt)])
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!(
            "\n!!!!!!!! SKIPPING the full-disk test: cannot mount a tmpfs (not root?) !!!!!!!!\n"
        );
        return;
    }
    let result = std::panic::catch_unwind(|| {
        let sc = scenario(&dir);
        two_shards(&sc, &dir, "p");
        let merged = mnt.join("merged.csv");
        let merge = || {
            let mut c = frictionmap();
            c.args(["merge", &s(&dir.join("p0.csv")), &s(&dir.join("p1.csv"))])
                .args(["--out", &s(&merged), "--force"]);
            c
        };
        succeed(&mut merge());
        let table = std::fs::read(&merged).unwrap();
        let meta = std::fs::read(mnt.join("merged.meta.json")).unwrap();
        // Fill the disk to the last byte.
        let filler = mnt.join("filler");
        let mut f = std::fs::File::create(&filler).unwrap();
        let block = vec![0u8; 4096];
        while std::io::Write::write_all(&mut f, &block).is_ok() {}
        let _ = std::io::Write::write_all(&mut f, &[0u8]);
        drop(f);
        let o = merge().output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("merged"), "the message names the file: {err}");
        assert_eq!(std::fs::read(&merged).unwrap(), table, "the previous table");
        assert_eq!(
            std::fs::read(mnt.join("merged.meta.json")).unwrap(),
            meta,
            "the previous metadata"
        );
    });
    let _ = std::process::Command::new("umount").arg(&mnt).status();
    if let Err(e) = result {
        std::panic::resume_unwind(e);
    }
}

/// Generated attacks on the outputs: every command that writes, every kind of thing at the
/// output path (an input by name, by hard link, by symbolic link, through `..`; a link to a
/// file elsewhere; an earlier file; a folder; a FIFO; nothing), with and without --force.
/// Counted by class; the classes that lose data or write through a link must stay at zero:
/// an input or a linked file changed, a panic (exit 101), a hang, an exit 0 onto a link.
#[test]
fn generated_output_paths_never_lose_an_input() {
    let dir = scratch_dir("trust", "fuzz");
    let sc = scenario(&dir);
    let table = dir.join("table.csv");
    succeed(&mut simulate(&sc, &table));
    let precious = dir.join("precious.txt");
    std::fs::write(&precious, "keep me\n").unwrap();
    let snapshot = |p: &Path| std::fs::read(p).unwrap();
    let (sc0, table0, precious0) = (snapshot(&sc), snapshot(&table), snapshot(&precious));
    let kinds = [
        "scenario",
        "hardlink",
        "symlink_in",
        "dotdot",
        "symlink_out",
        "earlier",
        "folder",
        "fifo",
        "new",
    ];
    let commands = ["simulate", "simulate_batch", "pareto", "plot", "merge"];
    let mut counts = std::collections::BTreeMap::<String, usize>::new();
    let mut n = 0;
    for (ci, command) in commands.iter().enumerate() {
        for (ki, kind) in kinds.iter().enumerate() {
            for force in [false, true] {
                // plot appends .png and .svg to its stem: only a picture name can be an
                // input there, through a link.
                if *command == "plot" && ["scenario", "dotdot"].contains(kind) {
                    continue;
                }
                n += 1;
                let case = dir.join(format!("c{ci}-{ki}-{force}"));
                std::fs::create_dir_all(&case).unwrap();
                let target = case.join(if *command == "plot" {
                    "out.png"
                } else {
                    "out.csv"
                });
                match *kind {
                    "scenario" => {}
                    "hardlink" => std::fs::hard_link(&sc, &target).unwrap(),
                    "symlink_in" => std::os::unix::fs::symlink(&table, &target).unwrap(),
                    "symlink_out" => std::os::unix::fs::symlink(&precious, &target).unwrap(),
                    "earlier" => std::fs::write(&target, "an earlier file\n").unwrap(),
                    "folder" => std::fs::create_dir(&target).unwrap(),
                    "fifo" => {
                        let ok = std::process::Command::new("mkfifo")
                            .arg(&target)
                            .status()
                            .is_ok_and(|s| s.success());
                        if !ok {
                            continue;
                        }
                    }
                    _ => {}
                }
                // The command's own input, through `..`: simulate reads the scenario, the
                // others the table.
                let own = if command.starts_with("simulate") {
                    "s.toml"
                } else {
                    "table.csv"
                };
                let out = match *kind {
                    "scenario" => sc.clone(),
                    "dotdot" => case.join("..").join(own),
                    _ => target.clone(),
                };
                let mut c = frictionmap();
                match *command {
                    "simulate" => {
                        c.args(["simulate", &s(&sc), "--backend", "cpu", "--out", &s(&out)])
                    }
                    "simulate_batch" => c
                        .args(["simulate", &s(&sc), "--backend", "cpu", "--batch-size", "2"])
                        .args(["--out", &s(&out)]),
                    "pareto" => c
                        .args(["pareto", &s(&table), "--minimise", "transmissibility"])
                        .args(["--out", &s(&out)]),
                    "plot" => c
                        .args(["plot", &s(&table), "--x", "road_frequency", "--y"])
                        .args(["transmissibility", "--out", &s(&case.join("out"))]),
                    _ => c.args(["merge", &s(&table), "--out", &s(&out)]),
                };
                if force {
                    c.arg("--force");
                }
                // A FIFO output with no reader would block a writer: the run must not open
                // it for writing before it is sure to write (a reader drains it meanwhile).
                let drain = (*kind == "fifo").then(|| {
                    let t = target.clone();
                    std::thread::spawn(move || std::fs::read(t).ok())
                });
                let mut child = c
                    .stdout(std::process::Stdio::null())
                    .stderr(std::process::Stdio::piped())
                    .spawn()
                    .unwrap();
                let t0 = std::time::Instant::now();
                let status = loop {
                    if let Some(st) = child.try_wait().unwrap() {
                        break Some(st);
                    }
                    if t0.elapsed().as_secs() > 60 {
                        let _ = child.kill();
                        break None;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(10));
                };
                if let Some(d) = drain {
                    // Whether or not the run opened it, a writer now lets a waiting reader end
                    // (O_NONBLOCK: where the reader is gone already, the open fails at once).
                    use std::os::unix::fs::OpenOptionsExt;
                    let _ = std::fs::OpenOptions::new()
                        .write(true)
                        .custom_flags(0o4000)
                        .open(&target);
                    let _ = d.join();
                }
                let code = status.and_then(|s| s.code());
                let class = match code {
                    None => "hang".to_string(),
                    Some(101) => "panic".to_string(),
                    Some(c) => format!("exit {c}"),
                };
                *counts.entry(class).or_default() += 1;
                let what = format!("{command} onto {kind} (force {force}): {code:?}");
                assert_eq!(snapshot(&sc), sc0, "{what}: the scenario changed");
                assert_eq!(snapshot(&table), table0, "{what}: the input table changed");
                assert_eq!(
                    snapshot(&precious),
                    precious0,
                    "{what}: a linked file changed"
                );
                assert!(code.is_some() && code != Some(101), "{what}");
                if [
                    "scenario",
                    "hardlink",
                    "symlink_in",
                    "dotdot",
                    "symlink_out",
                ]
                .contains(kind)
                {
                    assert_ne!(code, Some(0), "{what}: written onto an input or a link");
                }
                if *kind == "earlier" && !force {
                    assert_ne!(
                        code,
                        Some(0),
                        "{what}: an earlier file replaced without --force"
                    );
                    assert_eq!(
                        std::fs::read_to_string(&target).unwrap(),
                        "an earlier file\n"
                    );
                }
            }
        }
    }
    eprintln!("{n} generated output attacks: {counts:?}");
    assert!(counts.get("exit 0").copied().unwrap_or(0) > 0);
}

#[test]
fn reruns_and_refusals_name_what_is_true() {
    let dir = scratch_dir("trust", "rerun");
    let sc = scenario(&dir);
    // --out at the scenario, without --force: refused as the scenario, not as "exists".
    refused(&mut simulate(&sc, &sc), "is the scenario");
    // A Parquet run whose stem also has a CSV of the same rows: rerun into a CSV compares
    // with the table the metadata describes (the Parquet file's checksum), so it does not
    // claim a byte-for-byte reproduction.
    let pq = dir.join("y.parquet");
    succeed(&mut simulate(&sc, &pq));
    let csv = dir.join("y.csv");
    succeed(frictionmap().current_dir(&dir).args([
        "simulate",
        "s.toml",
        "--backend",
        "cpu",
        "--out",
        "y2.csv",
    ]));
    std::fs::copy(dir.join("y2.csv"), &csv).unwrap();
    let o = frictionmap()
        .args([
            "rerun",
            &s(&dir.join("y.meta.json")),
            "--out",
            &s(&dir.join("y3.csv")),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("not reproduced"), "{err}");
    // And the same format reproduces.
    succeed(frictionmap().args([
        "rerun",
        &s(&dir.join("y.meta.json")),
        "--out",
        &s(&dir.join("y4.parquet")),
    ]));
    // A Parquet shard is refused before any work (merge joins CSV shards).
    let err = refused(
        simulate(&sc, &dir.join("sh.parquet")).args(["--shard", "0/2"]),
        "--shard",
    );
    assert!(!err.contains("done in"), "{err}");
    assert!(!dir.join("sh.parquet").exists() && !dir.join("sh.meta.json").exists());
    // --force with --batch-size starts over past a checkpoint left behind.
    let out = dir.join("r.csv");
    std::fs::write(dir.join("r.partial.csv"), "stale\n").unwrap();
    std::fs::write(dir.join("r.partial.json"), "{\"stale\": true}\n").unwrap();
    refused(simulate(&sc, &out).args(["--batch-size", "2"]), "--resume");
    succeed(simulate(&sc, &out).args(["--batch-size", "2", "--force"]));
    assert!(out.is_file() && !dir.join("r.partial.json").exists());
}

#[test]
fn attacks_found_by_the_second_round_stay_closed() {
    let dir = scratch_dir("trust", "round2");
    let sc = scenario(&dir);
    // A FIFO as the scenario, with no writer: refused at once (it would block in open()).
    let fifo = dir.join("f.toml");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let t0 = std::time::Instant::now();
    refused(&mut simulate(&fifo, &dir.join("o.csv")), "[simulation]");
    assert!(t0.elapsed().as_secs() < 30);
    // A shard whose metadata was rewritten with its edited table (a forged checksum): its
    // cells are still checked.
    two_shards(&sc, &dir, "p");
    let p1 = dir.join("p1.csv");
    let text = std::fs::read_to_string(&p1).unwrap();
    let last = text.lines().last().unwrap().to_string();
    let mut cells: Vec<&str> = last.split(',').collect();
    let n = cells.len();
    cells[n - 2] = "NaN";
    let edited = text.replace(&last, &cells.join(","));
    std::fs::write(&p1, &edited).unwrap();
    let meta_path = dir.join("p1.meta.json");
    let mut meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&meta_path).unwrap()).unwrap();
    meta["table_sha256"] = sha256(edited.as_bytes()).into();
    meta["table_bytes"] = (edited.len() as u64).into();
    std::fs::write(&meta_path, meta.to_string()).unwrap();
    let merged = dir.join("m.csv");
    refused(
        frictionmap().args([
            "merge",
            &s(&dir.join("p0.csv")),
            &s(&p1),
            "--out",
            &s(&merged),
        ]),
        "is not a finite number",
    );
    assert!(!merged.exists());
    // sensitivity --from-samples of an unsharded study into its own folder, with --force:
    // its sensitivity.meta.json is the table's metadata, an input.
    let sdir = dir.join("sens");
    let sens = |extra: &[&str]| {
        let mut c = morris(&["--out-dir", &s(&sdir)]);
        c.args(extra);
        c
    };
    succeed(&mut sens(&[]));
    let before = std::fs::read(sdir.join("sensitivity.meta.json")).unwrap();
    refused(
        &mut sens(&["--from-samples", &s(&sdir.join("samples.csv")), "--force"]),
        "an output never replaces an input",
    );
    assert_eq!(
        std::fs::read(sdir.join("sensitivity.meta.json")).unwrap(),
        before
    );
}

#[test]
fn a_log_that_cannot_be_written_loses_no_result() {
    // A batch system's log file on a full disk (/dev/full), or a log read by a pipe that closed:
    // the lines are dropped, the run still writes its table (it panicked and lost it before).
    let dir = scratch_dir("trust", "unwritable-log");
    let sc = scenario(&dir);
    let out = dir.join("full.csv");
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full");
    let Ok(full) = full else {
        eprintln!("SKIPPED: no /dev/full here");
        return;
    };
    let status = frictionmap()
        .args(["simulate", &s(&sc), "--backend", "cpu", "--shard", "1/3"])
        .args(["--out", &s(&out)])
        .stderr(full)
        .status()
        .unwrap();
    assert!(status.success(), "{status}");
    let rows = std::fs::read_to_string(&out).unwrap();
    assert!(rows.lines().count() > 1, "{rows}");
    assert!(dir.join("full.meta.json").exists());
}

#[test]
fn a_scenario_beside_its_table_of_the_same_name_is_run_again() {
    // run.toml → run.csv and run.meta.json: the scenario has no metadata, so run.meta.json is
    // the output's own (replaced with --force), not an input's.
    let dir = scratch_dir("trust", "same-stem");
    let sc = dir.join("run.toml");
    std::fs::write(&sc, SCENARIO).unwrap();
    let out = dir.join("run.csv");
    succeed(&mut simulate(&sc, &out));
    let first = std::fs::read(&out).unwrap();
    succeed(simulate(&sc, &out).arg("--force"));
    assert_eq!(std::fs::read(&out).unwrap(), first);
}
