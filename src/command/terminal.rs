//! The one place that writes to the terminal: the costed plan, progress bars (drawn only on
//! a terminal), the list of files written, sensitivity indices and benchmark rows.

use crate::engine::plan::Cost;
use crate::explore::sensitivity::IndexRow;
use crate::run::bench::BenchRow;
use crate::run::Backend;
use std::io::IsTerminal;
use std::path::PathBuf;

/// A progress bar on a terminal; elsewhere (a log file, a batch system's output) a line every
/// [`LINE_EVERY`] while the work runs.
pub fn progress_bar(total: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        let bar = indicatif::ProgressBar::hidden();
        bar.set_length(total);
        progress_lines(&bar);
        return bar;
    }
    let bar = indicatif::ProgressBar::new(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% {human_pos}/{human_len} instance-steps, ETA {eta}",
        )
        .expect("valid template"),
    );
    bar
}

/// How often a run whose standard error is not a terminal says how far it has got.
pub const LINE_EVERY: std::time::Duration = std::time::Duration::from_secs(5);

/// Says `progress: P % (done of total), T elapsed, about R left` every [`LINE_EVERY`] while
/// `bar` lives, is not finished and has started; the bar's own estimate gives R.
fn progress_lines(bar: &indicatif::ProgressBar) {
    let weak = bar.downgrade();
    let tick = std::time::Duration::from_millis(250);
    std::thread::spawn(move || {
        let mut waited = std::time::Duration::ZERO;
        loop {
            std::thread::sleep(tick);
            waited += tick;
            let Some(bar) = weak.upgrade() else { return };
            if bar.is_finished() {
                return;
            }
            if waited < LINE_EVERY {
                continue;
            }
            let (done, total) = (bar.position(), bar.length().unwrap_or(0));
            if done == 0 || total == 0 || done >= total {
                continue;
            }
            waited = std::time::Duration::ZERO;
            crate::say!(
                "progress: {:.0} % ({done} of {total}), {} elapsed, about {} left",
                100.0 * done as f64 / total as f64,
                seconds(bar.elapsed()),
                seconds(bar.eta())
            );
        }
    });
}

fn seconds(d: std::time::Duration) -> String {
    let s = d.as_secs_f64();
    if s < 120.0 {
        format!("{s:.0} s")
    } else {
        format!("{:.1} min", s / 60.0)
    }
}

/// A study's progress on standard error: the costed plan first, then a bar over its points,
/// and (where `timed` is set) what the rest will take once the first part has been timed.
pub struct StudyProgress<'a> {
    pub bar: indicatif::ProgressBar,
    pub backend: &'a Backend,
    pub timed: Option<Timed>,
}

impl crate::run::Progress for StudyProgress<'_> {
    fn planned(&self, cost: &Cost) {
        self.bar
            .suspend(|| crate::say!("{}", plan_line(cost, self.backend)));
    }
    fn advanced(&self, done: usize, total: usize) {
        self.bar.set_length(total as u64);
        self.bar.set_position(done as u64);
        if let Some(t) = &self.timed {
            t.observe(&self.bar, done as u64, total as u64);
        }
    }
}

/// How long the first part of a run must take before its rate stands for the rest.
pub const TIMED_AFTER: std::time::Duration = std::time::Duration::from_secs(2);

/// The plan line's estimate is nominal (the backend's rates); this says once, when the first
/// part of the run has taken [`TIMED_AFTER`] or more, what the rest will take at the rate this
/// backend has shown so far (its batches, its planning, its real speed).
pub struct Timed {
    started: std::time::Instant,
    said: std::sync::atomic::AtomicBool,
    /// What is counted: "points", "instance-steps".
    what: &'static str,
}

impl Timed {
    pub fn new(what: &'static str) -> Timed {
        Timed {
            started: std::time::Instant::now(),
            said: std::sync::atomic::AtomicBool::new(false),
            what,
        }
    }

    /// `done` of `total` are finished: the first time that took [`TIMED_AFTER`], say what is
    /// left.
    pub fn observe(&self, bar: &indicatif::ProgressBar, done: u64, total: u64) {
        use std::sync::atomic::Ordering;
        if done == 0 || done >= total || self.said.load(Ordering::Relaxed) {
            return;
        }
        let t = self.started.elapsed();
        if t < TIMED_AFTER || self.said.swap(true, Ordering::Relaxed) {
            return;
        }
        let rest = t.as_secs_f64() * (total - done) as f64 / done as f64;
        bar.suspend(|| {
            crate::say!(
                "timed on the first {:.0} % of the {} ({:.1} s): {} more",
                100.0 * done as f64 / total as f64,
                self.what,
                t.as_secs_f64(),
                crate::run::backend::duration_text(rest)
            )
        });
    }
}

/// The plan in one line: instances, step, instance-steps, memory and the estimated time.
pub fn plan_line(cost: &Cost, backend: &Backend) -> String {
    if cost.instances == 0 {
        return format!(
            "plan: 0 instances (nothing to run here); planned in {:.3} s",
            cost.planning_seconds
        );
    }
    format!(
        "plan: {} instances, dt = {} s, {} instance-steps, {:.1} MiB at once; planned in {:.3} s, estimated {} more on this backend",
        cost.instances,
        step_range(cost.dt, cost.dt_largest),
        cost.instance_steps,
        (cost.peak_bytes + backend.resident_bytes()) as f64 / (1u64 << 20) as f64,
        cost.planning_seconds,
        backend.estimate(cost),
    )
}

/// A run's steps: "5e-5", or "2.5e-5 to 5e-5" where instances took their own.
pub fn step_range(smallest: f64, largest: f64) -> String {
    use crate::run::output::short_float;
    if largest > smallest {
        format!("{} to {}", short_float(smallest), short_float(largest))
    } else {
        short_float(smallest)
    }
}

/// File names as a list: "a", "a and b", "a, b and c".
pub fn written(paths: &[PathBuf]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
        None => String::new(),
    }
}

/// The header of `frictionmap bench`'s table.
pub const BENCH_HEADER: &str = "        N   steps    cpu steps/s    gpu steps/s   gpu/cpu";

/// One row of `frictionmap bench`'s table.
pub fn bench_row(r: &BenchRow) -> String {
    let fmt = |r: Option<f64>| r.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "–".into());
    let ratio = r
        .ratio()
        .map(|v| format!("{v:.2}"))
        .unwrap_or_else(|| "–".into());
    format!(
        "{:<18} {:>9} {:>7} {:>14} {:>14} {ratio:>9}",
        r.case.name(),
        r.instances,
        r.steps,
        fmt(r.cpu),
        fmt(r.gpu)
    )
}

/// Sensitivity indices, one per line, with their bootstrap interval where there is one.
pub fn print_indices(rows: &[IndexRow]) {
    for r in rows {
        match r.ci {
            Some((lo, hi)) => crate::say!(
                "{:<26} {:<8} {:>9.4}  [{:.4}, {:.4}]",
                r.parameter,
                r.index,
                r.value,
                lo,
                hi
            ),
            None => crate::say!("{:<26} {:<8} {:>9.4}", r.parameter, r.index, r.value),
        }
    }
}

/// One row of `frictionmap bench --json`: the workload, the size and each backend's rate with
/// the adapter it was measured on.
pub fn bench_json(
    r: &BenchRow,
    cpu: &str,
    gpu: Option<&str>,
    specialisation: &str,
) -> serde_json::Value {
    serde_json::json!({
        "case": r.case.name(),
        "specialisation": specialisation,
        "instances": r.instances,
        "steps": r.steps,
        "cpu": r.cpu.map(|v| serde_json::json!({"adapter": cpu, "instance_steps_per_second": v})),
        "gpu": r.gpu.map(|v| serde_json::json!({"adapter": gpu, "instance_steps_per_second": v})),
        "gpu_over_cpu": r.ratio(),
    })
}

/// Refuses to run a command whose results go to standard output when standard output is
/// closed (`>&-`): the standard library drops writes to a closed descriptor without an error,
/// so the results would go nowhere and the run would exit 0.
pub fn check_stdout() -> Result<(), crate::Error> {
    #[cfg(unix)]
    {
        use std::os::fd::AsFd;
        let closed = || {
            crate::Error::io(
                std::path::Path::new("standard output"),
                "is closed; the results would go nowhere: give --out FILE or open it",
            )
        };
        if std::io::stdout().as_fd().try_clone_to_owned().is_err() {
            return Err(closed());
        }
        // The runtime reopens a descriptor 0–2 that was closed at start-up on /dev/null,
        // read-write; a shell's `>/dev/null` opens it write-only. That one is closed output.
        if cfg!(target_os = "linux") {
            let target = std::fs::read_link("/proc/self/fd/1").ok();
            let flags = std::fs::read_to_string("/proc/self/fdinfo/1")
                .ok()
                .and_then(|t| {
                    t.lines()
                        .find_map(|l| l.strip_prefix("flags:"))
                        .and_then(|f| u32::from_str_radix(f.trim(), 8).ok())
                });
            // O_ACCMODE = 3, O_RDWR = 2.
            if target.as_deref() == Some(std::path::Path::new("/dev/null"))
                && flags.is_some_and(|f| f & 3 == 2)
            {
                return Err(closed());
            }
        }
    }
    Ok(())
}

/// Writes `text` to standard output and flushes it; a closed, full or broken standard output
/// is an error (exit 1, one line), never a panic or a silent loss.
pub fn print_stdout(text: impl AsRef<str>) -> Result<(), crate::Error> {
    use std::io::Write;
    check_stdout()?;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_ref().as_bytes())
        .and_then(|_| out.flush())
        .map_err(|e| crate::Error::io(std::path::Path::new("standard output"), e))
}
