//! A study's shards (`map` and `sensitivity` with `--shard K/N`): its points split into
//! contiguous parts balanced by work, each part's rows written by one task of an array job,
//! joined by `frictionmap merge` and analysed once with `--from-samples`. The content hash
//! ties the shards, their merged table and the analysis to one study.
//!
//! A point's output is a function of its own instances (each at its own step, or at the
//! fixed step), so evaluating a part of the points gives exactly the rows the whole study
//! gives for them.

use super::study::{checked_instances, expanded, Objective};
use crate::error::Error;
use crate::params::ParamValues;
use crate::run::shard::{instance_work, ContentHash};
use crate::scenario::Scenario;

/// Each point's work (instance-steps weighted by the model's step cost, over every instance
/// that evaluates it: each case, seed and condition, an instance that equals an earlier one
/// counting nothing) and the study's content hash: the tool's
/// version, `study` (the command and the settings its design depends on), the objective, the
/// timing and every instance with its step, in run order.
pub fn work_and_hash(
    scenario: &Scenario,
    objective: &Objective,
    points: &[ParamValues],
    study: &str,
) -> Result<(Vec<f64>, String), Error> {
    let (plain, runs, per_point) = expanded(scenario, objective, points)?;
    let (instances, steps) = checked_instances(scenario, &plain, &runs, per_point)?;
    let each = instance_work(
        &instances,
        &steps,
        &scenario.timing,
        &mut Default::default(),
    );
    // `instances` holds every run of the first case, then every run of the baseline.
    let n_runs = runs.len();
    let cases = instances.len() / n_runs.max(1);
    let work = (0..points.len())
        .map(|i| {
            (0..cases)
                .flat_map(|c| (i * per_point..(i + 1) * per_point).map(move |r| c * n_runs + r))
                .map(|j| each[j])
                .sum()
        })
        .collect();
    let mut h = ContentHash::new();
    h.bytes(study.as_bytes());
    objective.hash_into(&mut h);
    h.timing(&scenario.timing);
    for (s, &dt) in instances.iter().zip(&steps) {
        h.instance(s, dt);
    }
    Ok((work, h.finish()))
}
