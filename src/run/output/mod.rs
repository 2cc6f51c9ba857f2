//! What a run writes: the result table ([`csv`]), its metadata sidecar ([`meta`]) and the
//! files they go to ([`file`]).

pub mod csv;
pub mod file;
pub mod meta;

pub use self::csv::{format_result, format_value, Columns, ResultWriter};
pub use file::{prepare_dir, write_atomically, OutputFile};
pub use meta::{metadata_path, run_metadata, RunRecord};
