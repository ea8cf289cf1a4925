//! Eigen-solutions: the natural frequencies and mode shapes (`modes`), dense for every
//! pair or sparse for the lowest few of a large model, and the classical approximate
//! methods beside them (`modes { method = ... }`).

pub mod convergence;
pub mod exact;
pub mod methods;
pub mod modes;
pub mod ritz;
pub mod sparse;
