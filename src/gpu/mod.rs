//! The GPU batch engine: the WGSL model of `shaders/` run by wgpu, one invocation per instance.
//!
//! - [`layout`]: `#[repr(C)]` twins of the WGSL structs and the shader module.
//! - [`context`]: adapter choice and the device, pipelines and layouts, reusable across runs.
//! - [`engine`]: buffers, chunking of large batches, the dispatch loop and the readback.

pub mod context;
pub mod engine;
pub mod layout;

pub use context::{AdapterPreference, GpuContext};
