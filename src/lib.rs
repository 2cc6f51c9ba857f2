//! frictionmap: design-space exploration of a semi-active quarter-car suspension with a
//! hydraulically servo-controlled dry-friction damper (Edge & Guglielmino 2004).
//!
//! Layers, each using only those above it in this list:
//! - [`params`], [`error`]: the one parameter table (MODEL.md §1); errors with data.
//! - [`model`]: the physics (MODEL.md §2–§4) in f64, twin of the WGSL in `shaders/`;
//!   [`metrics`]: metric names and the sums both backends reduce (MODEL.md §5).
//! - The engine: [`stability`] (RK4 step limits, MODEL.md §3), [`batch`] (instances laid out
//!   flat; step choice; initial equilibrium), [`reference`] (the f64 CPU integrator), [`gpu`].
//! - [`run`]: a job's instances through a backend, rows streamed to CSV and metadata files.
//! - [`scenario`]: TOML scenarios, sweeps, cases and `--params` CSVs, as jobs for [`run`].
//! - [`explore`]: designs, sensitivity studies and maps over a scenario's `[space]`.
//! - [`plot`]: pictures; [`command`]: the work of each subcommand of the command line.

pub mod batch;
pub mod command;
pub mod error;
pub mod explore;
pub mod gpu;
pub mod metrics;
pub mod model;
pub mod params;
pub mod plot;
pub mod reference;
pub mod run;
pub mod scenario;
pub mod stability;

pub use error::Error;
