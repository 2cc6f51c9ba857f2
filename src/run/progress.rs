//! What a long computation tells its caller: the costed plan before anything runs, then how
//! far it has got. A plain closure `Fn(done, total)` is a `Progress` that ignores the plan.

use crate::engine::plan::Cost;

pub trait Progress: Sync {
    /// The plan, costed (step, instance-steps, memory), before any work starts.
    fn planned(&self, _cost: &Cost) {}
    /// `done` of `total` units (points or instance-steps, as the caller says) are finished.
    fn advanced(&self, _done: usize, _total: usize) {}
}

impl<F: Fn(usize, usize) + Sync> Progress for F {
    fn advanced(&self, done: usize, total: usize) {
        self(done, total)
    }
}
