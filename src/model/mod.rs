//! Stage 3: Program -> Model, the equation graph. Coordinates are nodes; each element is an
//! edge whose ports are linear combinations of coordinates.

pub mod error;
pub mod graph;

pub use error::{ModelError, ModelWarning};
pub use graph::*;
