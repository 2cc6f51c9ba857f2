//! Integrator mathematics shared by every model and both backends, independent of the physics:
//! the classical RK4 tableau and its stability region ([`rk4`]), and the exact integer phase of
//! periodic inputs ([`phase`]), and the statistics of replicates ([`stats`]).

pub mod phase;
pub mod rk4;
pub mod stats;
