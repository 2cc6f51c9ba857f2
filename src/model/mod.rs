//! The physics of MODEL.md §2–§4, written once in f64 for the CPU reference. Each function has a
//! WGSL twin of the same name in `shaders/` with the same order of operations.
//!
//! - [`coeffs`]: per-instance coefficients derived from the parameter table, the flat record
//!   that both backends read (and its f32 GPU twin).
//! - [`hydraulics`]: valve, orifice law, actuator chamber, supply and the static characteristic
//!   (eqs. 7–16).
//! - [`friction`]: friction force with frictional memory and the balance control law (eqs. 3, 18).
//! - [`road`]: road and demand inputs, the counter-based white noise.
//! - [`rhs`]: the right-hand sides of the quarter car (eq. 1) and the hydraulic drive alone.
//! - [`equilibrium`]: the static hydraulic equilibrium that starts every run (MODEL.md §3).
//! - [`full_car`]: the seven-DOF ride model of eq. 4 (matrices, modes, linear response).
//! - [`vehicle`]: the seven-DOF vehicle with friction dampers, flattened for both backends.

pub mod coeffs;
pub mod equilibrium;
pub mod friction;
pub mod full_car;
pub mod hydraulics;
pub mod rhs;
pub mod road;
pub mod vehicle;

pub use coeffs::{Coeffs, Control, Demand, ModelKind, Modes, Road, Supply};
pub use rhs::{rhs, Observables, State, N_STATES};
