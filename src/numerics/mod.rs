//! Integrator mathematics shared by every model and both backends, independent of the physics:
//! the classical RK4 tableau and its stability region ([`rk4`]), and the exact integer phase of
//! periodic inputs ([`phase`]), the statistics of replicates ([`stats`]) and Welch spectra
//! ([`spectrum`]).

pub mod phase;
pub mod rk4;
pub mod spectrum;
pub mod stats;
