//! Integrator mathematics shared by every model and both backends, independent of the physics:
//! the classical RK4 tableau and its stability region ([`rk4`]), and the exact integer phase of
//! periodic inputs ([`phase`]), the statistics of replicates ([`stats`]), Welch spectra
//! ([`spectrum`]) and a range's unit coordinate ([`unit`]).

pub mod phase;
pub mod rk4;
pub mod spectrum;
pub mod stats;
pub mod unit;
