//! The metadata sidecar of a result file (`results.csv` → `results.meta.json`): what produced
//! the rows (version, scenario, model, backend and adapter, step, window, counts, wall time).

use crate::engine::batch::Timing;
use crate::model::Modes;
use crate::run::backend::Backend;
use crate::run::simulate::StreamSummary;
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};

/// The sidecar path of a result file: `results.csv` → `results.meta.json`.
pub fn metadata_path(csv_path: &Path) -> PathBuf {
    csv_path.with_extension("meta.json")
}

/// What a finished `simulate` run records.
pub struct RunRecord<'a> {
    /// Where the scenario was read from.
    pub scenario: &'a str,
    pub modes: Modes,
    /// A remark on the input worth keeping with the results (e.g. implausible geometry).
    pub note: Option<String>,
    /// Values of the input a later source replaced.
    pub warnings: &'a [String],
    pub backend: &'a Backend,
    pub timing: Timing,
    /// Road realisations per instance (1 without `--seeds`).
    pub seeds: usize,
    pub summary: StreamSummary,
    /// The content hash of the whole run (crate::run::shard::work_and_hash).
    pub content_hash: &'a str,
    /// Where this table sits in a sharded run.
    pub shard: Option<&'a crate::run::shard::ShardRecord>,
}

/// The host this process runs on (its kernel's host name, else $HOSTNAME, else "unknown").
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The fields every sidecar opens with (`simulate`'s, `map`'s, `sensitivity`'s, `optimise`'s):
/// version and git revision, the command line that made it (what `frictionmap rerun` runs
/// again), the host, the scenario, model, supply, backend and adapter.
pub fn header_fields(scenario: &str, modes: Modes, backend: &Backend) -> Map<String, Value> {
    let mut m = provenance_fields();
    m.insert("scenario".into(), json!(scenario));
    m.insert("model".into(), json!(modes.model.name()));
    m.insert("supply".into(), json!(modes.supply.name()));
    for (k, v) in backend.metadata() {
        m.insert(k.into(), v);
    }
    m
}

/// What made a file, wherever its numbers came from: version and git revision, the command
/// line, its folder and the host.
pub fn provenance_fields() -> Map<String, Value> {
    let mut m = Map::new();
    m.insert(
        "frictionmap_version".into(),
        json!(env!("CARGO_PKG_VERSION")),
    );
    m.insert(
        "git_revision".into(),
        json!(env!("FRICTIONMAP_GIT_REVISION")),
    );
    let args: Vec<String> = std::env::args().skip(1).collect();
    m.insert("command_line".into(), json!(args));
    m.insert(
        "working_directory".into(),
        json!(std::env::current_dir()
            .map(|d| d.display().to_string())
            .unwrap_or_default()),
    );
    m.insert("host".into(), json!(host_name()));
    m
}

/// Records a move to the CPU during the run (crate::run::fallback), and how often a GPU batch
/// was split to fit the device's memory, in a sidecar.
pub fn insert_fallback(m: &mut Map<String, Value>) {
    let splits = crate::engine::gpu::runner::out_of_memory_splits();
    if splits > 0 {
        m.insert("gpu_out_of_memory_splits".into(), json!(splits));
    }
    if let Some(reason) = crate::run::fallback::failure() {
        m.insert(
            "fallback_to_cpu".into(),
            json!({
                "reason": reason,
                "note": "the GPU failed during the run; the batches from the failed one on ran on the f64 CPU reference",
            }),
        );
    }
}

/// What every sidecar says of the run itself.
pub struct RunFields {
    /// The smallest and largest step.
    pub dt: (f64, f64),
    pub timing: Timing,
    pub instances: usize,
    /// Distinct instances computed.
    pub computed: usize,
    pub instance_steps: u64,
    pub wall_seconds: f64,
}

/// Adds the [`RunFields`] to a sidecar.
pub fn insert_run_fields(m: &mut Map<String, Value>, f: &RunFields) {
    m.insert("dt".into(), json!(f.dt.0));
    m.insert("dt_largest".into(), json!(f.dt.1));
    m.insert("duration".into(), json!(f.timing.duration));
    m.insert("settle_time".into(), json!(f.timing.settle_time));
    m.insert("instances".into(), json!(f.instances));
    m.insert("instances_computed".into(), json!(f.computed));
    m.insert("instance_steps".into(), json!(f.instance_steps));
    m.insert(
        "wall_time_s".into(),
        json!((f.wall_seconds * 1e3).round() / 1e3),
    );
}

/// The sidecar's fields, in a fixed order.
pub fn run_metadata(r: &RunRecord) -> Map<String, Value> {
    let mut m = header_fields(r.scenario, r.modes, r.backend);
    if let Some(note) = &r.note {
        m.insert("note".into(), json!(note));
    }
    if !r.warnings.is_empty() {
        m.insert("warnings".into(), json!(r.warnings));
    }
    let s = &r.summary;
    insert_run_fields(
        &mut m,
        &RunFields {
            dt: (s.dt, s.dt_largest),
            timing: r.timing,
            instances: s.instances,
            computed: s.computed,
            instance_steps: s.instance_steps,
            wall_seconds: s.wall_seconds,
        },
    );
    m.insert("diverged".into(), json!(s.diverged));
    insert_fallback(&mut m);
    if r.seeds > 1 {
        // `instances` counts every replicate; the table has one row per `seeds` of them.
        m.insert("seeds".into(), json!(r.seeds));
    }
    // The same for every shard of one run and for the run unsharded: what `merge` checks.
    m.insert("content_hash".into(), json!(r.content_hash));
    if let Some(sh) = r.shard {
        m.insert(
            "shard".into(),
            json!({
                "index": sh.shard.index,
                "count": sh.shard.count,
                "first_instance": sh.range.start,
                "end_instance": sh.range.end,
                "total_instances": sh.total,
            }),
        );
    }
    m
}

/// The sidecar's text: pretty-printed JSON and a final newline.
pub fn to_json(fields: &Map<String, Value>) -> String {
    let mut s = serde_json::to_string_pretty(fields).expect("JSON values serialise");
    s.push('\n');
    s
}
