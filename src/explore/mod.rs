//! Design-space exploration. The maths is independent of the simulator: sampling designs in
//! the unit hypercube ([`design`]), Sobol' variance-based indices ([`sobol_indices`]) and
//! Morris elementary-effects screening ([`morris`](mod@morris)) work on plain points and output
//! values, so they apply to any function of the sample (and are tested on analytic ones). The
//! studies built on the batch engine: [`study`] (evaluate an output of interest at many points),
//! [`sensitivity`] and [`map`](mod@map); [`space`] samples a scenario's `[space]`. [`cmaes`] is
//! the batch ask/tell optimiser (with IPOP restarts) that design optimisation is built on.
//! [`shard`](mod@shard) splits a study's points among the tasks of an array job.

pub mod aggregate;
pub mod appraise;
pub mod cmaes;
pub mod constraint;
pub mod design;
pub mod front;
pub mod map;
pub mod morris;
pub mod nsga2;
pub mod optimise;
pub mod pareto;
pub mod points;
pub mod sensitivity;
pub mod shard;
pub mod sobol_indices;
pub mod space;
pub mod study;

pub use design::{
    grid, lhs, map_unit, random, saltelli, sobol, SaltelliBlock, SaltelliDesign, SaltelliRow,
};
pub use morris::{morris, morris_analyze, MorrisDesign, MorrisIndices, MorrisStep};
pub use sobol_indices::{sobol_analyze, SobolIndices};
