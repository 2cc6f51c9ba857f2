//! Output paths as a user meets them: a bad path is refused (exit 2, one line) before anything
//! runs and leaves nothing behind; a special file is written to, never replaced; an interrupted
//! run leaves no temporary file, and one a SIGKILL left is removed by the next run.

use std::os::unix::fs::FileTypeExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_frictionmap"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("frictionmap-out-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const QUICK: &str = "[simulation]\nduration = 1.0\nsettle_time = 0.5\n[sweep]\nmu = [0.1, 0.2]\n";
const SPACE: &str = "[simulation]\ncontrol = \"passive\"\nduration = 1.0\nsettle_time = 0.5\n\
                     [space]\ndamping_ratio = { from = 0.1, to = 0.5 }\nspring_rate = { from = 8000.0, to = 20000.0 }\n";

fn scenario(dir: &Path, text: &str) -> PathBuf {
    let sc = dir.join("scenario.toml");
    std::fs::write(&sc, text).unwrap();
    sc
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn expect_refused(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "exit code; stderr: {err}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "message lacks {n:?}: {err}");
    }
}

fn simulate_to(sc: &Path, out: &Path) -> Output {
    bin()
        .arg("simulate")
        .arg(sc)
        .args(["--backend", "cpu", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn bad_output_paths_are_refused_before_the_run_and_leave_nothing() {
    let dir = scratch("paths");
    let sc = scenario(&dir, QUICK);
    std::fs::create_dir(dir.join("folder")).unwrap();
    expect_refused(
        &simulate_to(&sc, &dir.join("folder")),
        &["--out", "folder", "is a folder"],
    );
    expect_refused(
        &simulate_to(&sc, &dir.join("missing/out.csv")),
        &["--out", "missing/out.csv", "does not exist"],
    );
    expect_refused(
        &simulate_to(&sc, Path::new("/proc/frictionmap-out.csv")),
        &[
            "--out /proc/frictionmap-out.csv",
            "cannot be created in /proc",
        ],
    );
    // The sidecar's name is taken by a folder: refused up front, and no CSV is left.
    std::fs::create_dir(dir.join("taken.meta.json")).unwrap();
    expect_refused(
        &simulate_to(&sc, &dir.join("taken.csv")),
        &[
            "taken.csv",
            "its metadata file",
            "taken.meta.json",
            "is a folder",
        ],
    );
    assert_eq!(
        names(&dir),
        ["folder", "scenario.toml", "taken.meta.json"],
        "nothing left behind"
    );
    // An --out-dir that is a file.
    let file = dir.join("scenario.toml");
    for cmd in [
        vec![
            "sensitivity",
            "--method",
            "morris",
            "--metric",
            "body_accel_rms",
            "--samples",
            "2",
        ],
        vec![
            "map",
            "--x",
            "damping_ratio",
            "--y",
            "spring_rate",
            "--metric",
            "body_accel_rms",
        ],
    ] {
        let sc = scenario(&dir, SPACE);
        let o = bin()
            .args(&cmd[..1])
            .arg(&sc)
            .args(&cmd[1..])
            .args(["--backend", "cpu", "--out-dir"])
            .arg(&file)
            .output()
            .unwrap();
        expect_refused(
            &o,
            &["--out-dir", "scenario.toml", "is a file, not a folder"],
        );
    }
}

#[test]
fn a_special_file_is_written_to_and_never_replaced() {
    let dir = scratch("special");
    let sc = scenario(&dir, QUICK);
    let o = simulate_to(&sc, Path::new("/dev/null"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m = std::fs::metadata("/dev/null").unwrap();
    assert!(
        m.file_type().is_char_device(),
        "/dev/null is still a device"
    );
    assert!(
        !Path::new("/dev/null.meta.json").exists(),
        "no sidecar beside a device"
    );
    // A FIFO: the rows arrive at its reader, and it is still a FIFO afterwards.
    let fifo = dir.join("rows.fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read_to_string(fifo).unwrap())
    };
    let o = simulate_to(&sc, &fifo);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = reader.join().unwrap();
    assert!(text.starts_with("instance,case,control,mu,"), "{text}");
    assert_eq!(text.lines().count(), 3);
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert_eq!(names(&dir), ["rows.fifo", "scenario.toml"]);
}

#[test]
fn a_terminated_run_leaves_no_temporary_file_and_stale_ones_are_removed() {
    let dir = scratch("kill");
    // Long enough to be running when the signal comes.
    let sc = scenario(
        &dir,
        "[simulation]\nduration = 600.0\nsettle_time = 0.5\n[sweep]\nmu = { from = 0.1, to = 0.5, steps = 64 }\n",
    );
    let out = dir.join("out.csv");
    let child = bin()
        .arg("simulate")
        .arg(&sc)
        .args(["--backend", "cpu", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let partial = |d: &Path| {
        names(d)
            .into_iter()
            .filter(|n| n.contains(".partial-"))
            .count()
    };
    let start = std::time::Instant::now();
    while partial(&dir) < 2 && start.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert_eq!(
        partial(&dir),
        2,
        "the CSV and its sidecar are being written: {:?}",
        names(&dir)
    );
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("interrupted by signal 15"), "{err}");
    assert_eq!(
        names(&dir),
        ["scenario.toml"],
        "no temporary file after SIGTERM"
    );

    // What a SIGKILL leaves (a process that no longer runs) is removed by the next run.
    let dead_pid = (4_000_000u32..)
        .find(|p| !Path::new("/proc").join(p.to_string()).exists())
        .unwrap();
    let stale = dir.join(format!(".out.csv.partial-{dead_pid}-abc123"));
    std::fs::write(&stale, "half a row").unwrap();
    let sc = scenario(&dir, QUICK);
    let o = simulate_to(&sc, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(names(&dir), ["out.csv", "out.meta.json", "scenario.toml"]);
}
