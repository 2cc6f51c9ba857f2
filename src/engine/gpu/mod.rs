//! The GPU batch engine: the WGSL model of `shaders/` run by wgpu, one invocation per instance.
//!
//! - [`layout`]: `#[repr(C)]` twins of the WGSL structs and each model's composed module.
//! - [`context`]: adapter choice and the device, layout and per-model pipelines, reusable.
//! - [`runner`]: buffers, chunking of large batches, the dispatch loop and the readback.

pub mod context;
pub mod layout;
pub mod runner;

pub use context::{AdapterPreference, GpuContext};
