//! Response in time: `transient` integration and pulse `spectrum`s.

pub mod spectrum;
pub mod transient;
