//! The engine: runs a batch of instances of one model. [`batch`] lays instances out flat and
//! chooses the step ([`stability`]); [`plan`] costs a plan before anything runs; [`reference`]
//! is the one CPU RK4 driver and [`gpu`] the one GPU chunk runner, both generic over the model.

pub mod batch;
pub mod gpu;
pub mod plan;
pub mod reference;
pub mod stability;
