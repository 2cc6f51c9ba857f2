//! The work of each subcommand, from validated arguments to the files written: what the
//! command line calls. Nothing here prints; the caller reports what each call returns.

pub mod docs;
pub mod explore;
pub mod simulate;
