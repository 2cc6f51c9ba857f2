//! frictionmap: design-space exploration of a semi-active quarter-car suspension with a
//! hydraulically servo-controlled dry-friction damper (Edge & Guglielmino 2004).
//!
//! Layout:
//! - [`params`]: the one parameter table (MODEL.md §1).
//! - [`model`]: the physics (MODEL.md §2–§4) in f64, twin of the WGSL in `shaders/`.
//! - [`metrics`]: metric names and the sums both backends reduce (MODEL.md §5).
//! - [`stability`]: RK4 step limits from the linearised modes (MODEL.md §3).
//! - [`batch`]: instances laid out flat for a run; step choice; initial equilibrium.
//! - [`reference`]: the f64 CPU reference integrator (RK4, rayon).
//! - [`scenario`]: TOML scenarios, sweeps, cases and `--params` CSVs.
//! - [`simulate`]: from a scenario to results on a backend.
//! - [`output`]: CSV and metadata writers.

pub mod bench;
pub mod engine;
pub mod error;
pub mod explore;
pub mod model;
pub mod numerics;
pub mod output;
pub mod params;
pub mod plot;
pub mod scenario;
pub mod simulate;

pub use error::Error;
