//! A study's shards (`map` and `sensitivity` with `--shard K/N`): its points split into
//! contiguous parts of equal counts, each part's rows written by one task of an array job,
//! joined by `frictionmap merge` and analysed once with `--from-samples`. The content hash
//! ties the shards, their merged table and the analysis to one study.
//!
//! A point's output is a function of its own instances (each at its own step, or at the
//! fixed step), so evaluating a part of the points gives exactly the rows the whole study
//! gives for them.

use super::study::{expanded, Objective, PointSource};
use crate::error::Error;
use crate::run::shard::ContentHash;
use crate::scenario::Scenario;

/// Points hashed (and expanded to their runs) at a time.
const HASH_CHUNK: usize = 1 << 14;

/// Each point's share of the work (one each: every point runs the same cases, seeds and
/// conditions, so the shards split on counts, each a contiguous run of points, with no step
/// chosen for any point outside it) and the study's content hash: the tool's version, `study`
/// (the command and the settings its design depends on), the objective, the timing, every case
/// the objective runs (its name, modes and overrides: an instance is its case's modes and
/// overrides on a run's parameters) and every run's parameters (each point at each seed or
/// condition), in run order. A plain pass over the points, a fraction of a second for 10⁶:
/// every shard makes it and then plans its own points only.
pub fn work_and_hash(
    scenario: &Scenario,
    objective: &Objective,
    points: &dyn PointSource,
    study: &str,
) -> Result<(Vec<f64>, String), Error> {
    let mut h = ContentHash::new();
    h.bytes(study.as_bytes());
    objective.hash_into(&mut h);
    h.timing(&scenario.timing);
    let cases = scenario.case_list();
    for name in objective.cases() {
        for case in cases.iter().filter(|c| name.is_none_or(|n| c.name == n)) {
            case.hash_into(&mut h, scenario.modes);
        }
    }
    let n = points.len();
    for start in (0..n).step_by(HASH_CHUNK) {
        let chunk = points.points(start..(start + HASH_CHUNK).min(n));
        let (_, runs, _) = expanded(scenario, objective, &chunk)?;
        for r in &runs {
            for &v in &r.0 {
                h.f64(v);
            }
        }
    }
    Ok((vec![1.0; n], h.finish()))
}
