//! Numerical building blocks that know nothing of models: no import of the crate's own
//! model, assembly or analysis types (a stage may use them; they use no stage).

pub mod banded;
pub mod classical;
pub mod continuation;
pub mod dense;
pub mod equilibria;
pub mod expm;
pub mod force_law;
pub mod hash;
pub mod lanczos;
pub mod lobpcg;
pub mod members;
pub mod ode;
pub mod period;
pub mod roots;
pub mod sparse;
pub mod sparse_system;
pub mod taylor;
