//! Which analyses take a sparse route: a model above `DENSE_LIMIT`, or any model with
//! `solver = sparse`, is solved from the assembled triplets on one compressed-column pattern
//! of K, C, M and K_loss (`numerics::sparse_system`), without a dense `Dynamic` (the driver
//! builds none for these analyses): `static` (`structure/sparse_static.rs`, also from
//! `STATIC_SPARSE_FROM` coordinates where the band does not take it), `harmonic` at one
//! frequency (`frequency/sparse_harmonic.rs`) and `transient { method = newmark }`
//! (`time/transient/sparse_newmark.rs`); the lowest modes have their own rule
//! (`eigen/sparse.rs`). What a route cannot take is a diagnostic naming the route that can,
//! never a number the route could not stand behind.

use crate::assembly::{Assembled, DENSE_LIMIT};
use crate::eval::{AnalysisDef, OptionValue};

/// The words of the `solver` key.
pub const SOLVER_WORDS: &[&str] = &["sparse"];

/// `solver = sparse`.
pub fn forced(def: &AnalysisDef) -> bool {
    matches!(def.option("solver"), Some(OptionValue::Word(w)) if w.text == "sparse")
}

/// Whether `harmonic` or `transient` takes a sparse route: above the dense limit, or asked.
/// The route then runs or says why not; either way no dense system is needed for it.
pub fn wanted(a: &Assembled, def: &AnalysisDef) -> bool {
    forced(def) || a.dofs.len() > DENSE_LIMIT
}

/// Where the dense route would take what a sparse route refuses.
pub fn dense_help(a: &Assembled, def: &AnalysisDef) -> String {
    let n = a.dofs.len();
    if n <= DENSE_LIMIT {
        if forced(def) {
            "leave out `solver = sparse`: the dense route takes this model".into()
        } else {
            "the dense route takes this model".into()
        }
    } else {
        format!(
            "the dense route takes it on at most {DENSE_LIMIT} coordinates (this model has {n})"
        )
    }
}
