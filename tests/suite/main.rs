//! The integration tests, one binary: a module per area (listed in ARCHITECTURE.md,
//! Testing). One test crate links the library once, where one crate per file linked it
//! once each, and libtest spreads all the tests over the cores at once, so the long ones
//! run beside the rest instead of one after the other.
//!
//! `cargo test --test suite MODULE` runs one area (a name filter: `cargo test --test suite
//! crosscheck::`). Snapshots live in `tests/suite/snapshots/`, named `suite__MODULE__NAME`.

mod common;

mod bad_inputs;
mod big_results;
mod crosscheck;
mod design;
mod diagnostics;
mod elements;
mod frequency;
mod harmonic_balance;
mod large_modes;
mod limits;
mod mechanisms;
mod members;
mod methods;
mod models;
mod mutations;
mod nonlinear;
mod properties;
mod rigid_body;
mod robustness;
mod session;
mod sparse_routes;
mod tidy;
mod time;
mod transient_inputs;
mod weights_and_pivots;
