//! Running: a job's instances through a backend (the CPU reference or the GPU), rows out. This
//! layer knows the engine below it and nothing above: the scenario layer hands it instances,
//! their timing and the table's columns.

pub mod backend;
pub mod bench;
pub mod fallback;
pub mod output;
pub mod paired;
pub mod progress;
pub mod replicates;
pub mod shard;
pub mod simulate;
pub mod threads;

pub use backend::{Backend, BackendChoice, Precision};
pub use progress::Progress;
pub use simulate::{
    choose_step, choose_step_in, cost_at_steps, default_batch, run_batch, run_instances,
    run_streaming, run_streaming_in, GroupedOutput, InstanceSource, Job, Plan, RunOutput,
    StreamSummary, PLAN_CHUNK, STREAM_CHUNK,
};
