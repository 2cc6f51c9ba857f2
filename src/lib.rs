//! frictionmap: design-space exploration of a semi-active quarter-car suspension with a
//! hydraulically servo-controlled dry-friction damper (Edge & Guglielmino 2004).
//!
//! Layers, each using only those above it in this list:
//! - [`params`], [`error`]: the one parameter table (docs/model.md §1); errors with data.
//! - [`numerics`]: the RK4 tableau and stability region, the fixed-point phase of inputs.
//! - [`model`]: the physics (docs/model.md §2–§7) in f64, twin of the WGSL in `shaders/`: the
//!   `Model` interface and its three models, their sums records and metrics.
//! - [`engine`]: a batch of one or more models' instances run by the one CPU RK4 driver
//!   (`engine::reference`) or the one GPU chunk runner (`engine::gpu`), the step choice and
//!   the plan's cost.
//! - [`run`]: a job's instances through a backend, rows streamed to CSV and metadata files.
//! - [`scenario`]: TOML scenarios, sweeps, cases and `--params` CSVs, as jobs for [`run`].
//! - [`explore`]: designs, sensitivity studies and maps over a scenario's `[space]`.
//! - [`plot`]: pictures; [`command`]: the work of each subcommand of the command line.

/// `eprintln!` that never panics: a line on standard error that cannot be written (a batch
/// system's log file on a full disk, a closed pipe) is dropped and the run goes on to write its
/// results, where `eprintln!` would panic and lose them.
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod command;
pub mod engine;
pub mod error;
pub mod explore;
pub mod model;
pub mod numerics;
pub mod params;
pub mod plot;
pub mod run;
pub mod scenario;

pub use error::Error;
