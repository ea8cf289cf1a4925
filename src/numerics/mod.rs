//! Numerical building blocks that know nothing of models: no import of the crate's own
//! model, assembly or analysis types (a stage may use them; they use no stage).

pub mod banded;
pub mod classical;
pub mod dense;
pub mod expm;
pub mod hash;
pub mod lanczos;
pub mod lobpcg;
pub mod members;
pub mod roots;
pub mod sparse;
pub mod sparse_system;
pub mod taylor;
