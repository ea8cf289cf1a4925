//! vib: an interpreter for `.vib` vibration models.
//!
//! The pipeline, one module per stage, data flowing one way (see ARCHITECTURE.md):
//! `syntax` (source -> AST) -> `eval` (parameters, units) -> `model` (the equation graph)
//! -> `assembly` (M, C, K, F) -> `analysis` -> `report`.

pub mod suggest;
pub mod units;
pub mod eval;
pub mod model;
pub mod assembly;
pub mod analysis;
pub mod report;
pub mod driver;
pub mod cli;
pub mod syntax;
