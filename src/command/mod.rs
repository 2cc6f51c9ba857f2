//! The work of each subcommand, from validated arguments to the files written: what the
//! command line calls. Nothing prints but `terminal`, which formats what the calls return.

pub mod args;
pub mod bench;
pub mod checkpoint;
pub mod docs;
pub mod explore;
pub mod geometry;
pub mod launch;
pub mod merge;
pub mod optimise;
mod optimise_files;
mod optimise_front;
mod optimise_pictures;
pub mod pareto;
pub mod plot;
pub mod rerun;
pub mod simulate;
pub mod study_files;
pub mod terminal;
pub mod trace;
