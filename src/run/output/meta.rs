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
    pub summary: StreamSummary,
}

/// The sidecar's fields, in a fixed order.
pub fn run_metadata(r: &RunRecord) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert(
        "frictionmap_version".into(),
        json!(env!("CARGO_PKG_VERSION")),
    );
    m.insert("scenario".into(), json!(r.scenario));
    m.insert("model".into(), json!(r.modes.model.name()));
    m.insert("supply".into(), json!(r.modes.supply.name()));
    for (k, v) in r.backend.metadata() {
        m.insert(k.into(), v);
    }
    if let Some(note) = &r.note {
        m.insert("note".into(), json!(note));
    }
    if !r.warnings.is_empty() {
        m.insert("warnings".into(), json!(r.warnings));
    }
    let s = &r.summary;
    m.insert("dt".into(), json!(s.dt));
    m.insert("dt_largest".into(), json!(s.dt_largest));
    m.insert("duration".into(), json!(r.timing.duration));
    m.insert("settle_time".into(), json!(r.timing.settle_time));
    m.insert("instances".into(), json!(s.instances));
    m.insert("instances_computed".into(), json!(s.computed));
    m.insert("instance_steps".into(), json!(s.instance_steps));
    m.insert("diverged".into(), json!(s.diverged));
    m.insert(
        "wall_time_s".into(),
        json!((s.wall_seconds * 1e3).round() / 1e3),
    );
    m
}

/// The sidecar's text: pretty-printed JSON and a final newline.
pub fn to_json(fields: &Map<String, Value>) -> String {
    let mut s = serde_json::to_string_pretty(fields).expect("JSON values serialise");
    s.push('\n');
    s
}
