//! vib: an interpreter for `.vib` vibration models.
//!
//! The pipeline, one module per stage, data flowing one way (see ARCHITECTURE.md):
//! `syntax` (source -> AST) -> `eval` (parameters, units) -> `model` (the equation graph)
//! -> `assembly` (M, C, K, F) -> `analysis` -> `report`.

pub mod analysis;
pub mod assembly;
pub mod cli;
pub mod driver;
pub mod eval;
pub mod limits;
pub mod model;
pub mod numerics;
pub mod progress;
pub mod report;
pub mod suggest;
pub mod syntax;
pub mod units;
