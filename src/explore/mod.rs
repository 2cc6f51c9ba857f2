//! Design-space exploration maths, independent of the simulator: sampling designs in the
//! unit hypercube ([`design`]), Sobol' variance-based indices ([`sobol_indices`]) and
//! Morris elementary-effects screening ([`morris`](mod@morris)). Every function works on
//! plain points and output values, so it applies to any function of the sample.

pub mod design;
pub mod morris;
pub mod sobol_indices;

pub use design::{
    grid, lhs, map_unit, random, saltelli, sobol, SaltelliBlock, SaltelliDesign, SaltelliRow,
};
pub use morris::{morris, morris_analyze, MorrisDesign, MorrisIndices, MorrisStep};
pub use sobol_indices::{sobol_analyze, SobolIndices};
