//! A study's points made on demand by index range (a map's grid, a sensitivity design, a list)
//! and the runs that evaluate them (each point at each seed or `[sweep]` condition), so that a
//! study of 10⁶ points holds its points' coordinates, not 66 parameters each.

use super::study::Objective;
use crate::params::ParamValues;
use crate::scenario::Scenario;

/// A study's points, made on demand by index range (a map's grid, a sensitivity design), so
/// that a study of 10⁶ points holds its points' coordinates, not 66 parameters each.
pub trait PointSource: Sync {
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Points `range`, in order.
    fn points(&self, range: std::ops::Range<usize>) -> Vec<ParamValues>;
    /// Bytes the source and its study's output hold for each point until the study ends
    /// (coordinates, a table row's text), for the plan's memory figure.
    fn held_bytes_per_point(&self) -> u64 {
        0
    }
}

/// Points held in a list.
pub struct Listed<'a>(pub &'a [ParamValues]);

impl PointSource for Listed<'_> {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn points(&self, range: std::ops::Range<usize>) -> Vec<ParamValues> {
        self.0[range].to_vec()
    }
}

/// Points `range` of another source, renumbered from 0 (a shard's part).
pub struct PartOf<'a> {
    pub inner: &'a dyn PointSource,
    pub range: std::ops::Range<usize>,
}

impl PointSource for PartOf<'_> {
    fn len(&self) -> usize {
        self.range.len()
    }
    fn points(&self, r: std::ops::Range<usize>) -> Vec<ParamValues> {
        self.inner
            .points(self.range.start + r.start..self.range.start + r.end)
    }
    fn held_bytes_per_point(&self) -> u64 {
        self.inner.held_bytes_per_point()
    }
}

/// The runs of a source's points: each point at each of its seeds or `[sweep]` conditions in
/// turn ([`super::study::expanded`]), `per_point` runs a point.
pub(crate) struct Runs<'a> {
    pub(crate) scenario: &'a Scenario,
    pub(crate) objective: &'a Objective,
    pub(crate) points: &'a dyn PointSource,
    pub(crate) per_point: usize,
}

impl PointSource for Runs<'_> {
    fn len(&self) -> usize {
        self.points.len() * self.per_point
    }
    fn points(&self, r: std::ops::Range<usize>) -> Vec<ParamValues> {
        if r.is_empty() {
            return Vec::new();
        }
        let first = r.start / self.per_point;
        let last = (r.end - 1) / self.per_point;
        let points = self.points.points(first..last + 1);
        let (_, runs, _) = super::study::expanded(self.scenario, self.objective, &points)
            .expect("the conditions were read when the runs were counted");
        let skip = r.start - first * self.per_point;
        runs[skip..skip + r.len()].to_vec()
    }
    fn held_bytes_per_point(&self) -> u64 {
        self.points.held_bytes_per_point() / self.per_point as u64
    }
}
