//! Steady-state response in the frequency domain: `harmonic` (one frequency, or every
//! input at its own frequency superposed) and `frf` sweeps.

pub mod frf;
pub mod harmonic;
pub mod kernel;
pub mod sparse_harmonic;
pub mod superposition;
