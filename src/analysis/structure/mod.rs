//! Analyses of the system's matrices and its static state: `matrices`, `static`,
//! `equivalent` (one-coordinate equivalents) and `flexibility` (influence coefficients).

pub mod equivalent;
pub mod flexibility;
pub mod matrices;
pub mod sparse_static;
pub mod r#static;
