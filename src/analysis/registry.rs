//! The analysis registry: every analysis kind is one type implementing [`Analysis`] in its
//! own file, and one line in [`ANALYSES`]. The keys of its block (its schema) go to the
//! evaluation stage through the driver, so a key or option word it does not take is a
//! diagnostic there; what it needs of the system (the dense `Dynamic`, or the triplets
//! only) tells the driver what to build; `run` returns its result and its quantities.
//! The report stage renders a result by its type (`report::text`, `report::files`).

use super::error::AnalysisError;
use super::results::Quantities;
use super::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, AnalysisSchema, Takes};
use std::any::Any;
use std::fmt::Debug;
use std::sync::Arc;

/// A key that takes an expression only.
pub const EXPRESSION: Takes = Takes::Expression;
/// A key that takes any word (a coordinate or element name, checked by the analysis) or a port.
pub const NAME: Takes = Takes::Name;

/// What an analysis reads of the assembled system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Needs {
    /// The triplets and the model only (a banded or sparse route, or no solve at all).
    Triplets,
    /// The dense dynamic system (`assembly::dynamic`): mass, damping, stiffness with the
    /// massless coordinates condensed.
    Dense,
}

/// One analysis's result value, rendered by the report stage by its concrete type.
pub trait AnalysisResult: Any + Debug + Send + Sync {
    fn as_any(&self) -> &dyn Any;
}

impl<T: Any + Debug + Send + Sync> AnalysisResult for T {
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// What a run hands back: its result, its quantities (what `expect` paths and the JSON
/// read), and why the numbers cannot be trusted, if they cannot.
pub struct Solved {
    pub result: Arc<dyn AnalysisResult>,
    pub quantities: Quantities,
    pub untrusted: Vec<String>,
}

impl Solved {
    pub fn new<R: AnalysisResult>(result: R, quantities: Quantities) -> Solved {
        Solved {
            result: Arc::new(result),
            quantities,
            untrusted: Vec::new(),
        }
    }

    pub fn untrusted(mut self, why: Vec<String>) -> Solved {
        self.untrusted = why;
        self
    }
}

/// One analysis kind.
pub trait Analysis: Sync {
    /// The word after `analysis`.
    fn word(&self) -> &'static str;
    /// The keys of its block and the words each takes.
    fn keys(&self) -> &'static [AnalysisKey];
    /// Whether it runs a nonlinear model as it is (its force laws), rather than its
    /// linearization about the static equilibrium.
    fn takes_laws(&self) -> bool {
        false
    }
    /// Whether it takes the mesh keys of a model with members (`MESH_KEYS`).
    fn takes_mesh(&self) -> bool {
        false
    }
    /// Whether it runs the model again through the caller's session (`study::Trials`): a
    /// design, a sweep, a convergence. The driver then keeps the parse for it, and no study
    /// re-runs it (inside a trial there is no session).
    fn uses_session(&self) -> bool {
        false
    }
    /// Whether Coulomb friction enters it (otherwise a warning says it is left out).
    fn takes_friction(&self) -> bool {
        false
    }
    /// What it reads of the system for this statement.
    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Dense
    }
    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError>;
}

/// The keys that set the members' mesh (one per run, `model::member::Mesh`), taken by
/// every analysis that solves a model with members.
pub const MESH_KEYS: &[AnalysisKey] = &[
    ("elements", EXPRESSION),
    ("element_length", EXPRESSION),
    (
        "mass_matrix",
        Takes::Words(super::eigen::modes::MASS_MATRIX_WORDS),
    ),
];

/// The keys of an analysis's block: its own and, if it takes them, the mesh keys.
pub fn all_keys(a: &dyn Analysis) -> Vec<AnalysisKey> {
    let mut keys = a.keys().to_vec();
    if a.takes_mesh() {
        keys.extend_from_slice(MESH_KEYS);
    }
    keys
}

/// Every analysis kind, in the order the language reference lists them.
pub static ANALYSES: &[&dyn Analysis] = &[
    &super::eigen::modes::Modes,
    &super::eigen::convergence::Convergence,
    &super::structure::matrices::Matrices,
    &super::structure::r#static::Static,
    &super::structure::equivalent::Equivalent,
    &super::frequency::harmonic::Harmonic,
    &super::frequency::frf::Frf,
    &super::time::transient::Transient,
    &super::structure::flexibility::Flexibility,
    &super::time::spectrum::Spectrum,
    &super::study::design::Design,
    &super::study::sweep::Sweep,
    &super::nonlinear::equilibria::Equilibria,
    &super::nonlinear::period::Period,
    &super::nonlinear::limit_cycle::LimitCycle,
    &super::nonlinear::harmonic_balance::HarmonicBalance,
];

/// The analysis of that word.
pub fn find(word: &str) -> Option<&'static dyn Analysis> {
    ANALYSES.iter().copied().find(|a| a.word() == word)
}

/// Whether this statement's analysis runs the model again through the session.
pub fn uses_session(def: &AnalysisDef) -> bool {
    find(def.kind.word()).is_some_and(|a| a.uses_session())
}

/// The schemas evaluation checks analysis blocks against.
pub fn schemas() -> Vec<AnalysisSchema> {
    ANALYSES
        .iter()
        .map(|a| AnalysisSchema {
            word: a.word(),
            keys: all_keys(*a),
            sets_mesh: a.takes_mesh(),
        })
        .collect()
}

/// Whether any analysis of the program needs the dense dynamic system.
pub fn needs_dense<'a>(
    assembled: &Assembled,
    defs: impl IntoIterator<Item = &'a AnalysisDef>,
) -> bool {
    defs.into_iter()
        .any(|d| find(d.kind.word()).is_some_and(|a| a.needs(assembled, d) == Needs::Dense))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_unique_and_keys_unique_within_each() {
        let mut words: Vec<&str> = ANALYSES.iter().map(|a| a.word()).collect();
        words.sort_unstable();
        let n = words.len();
        words.dedup();
        assert_eq!(words.len(), n, "two analyses share a word");
        for a in ANALYSES {
            let mut keys: Vec<&str> = all_keys(*a).iter().map(|(k, _)| *k).collect();
            keys.sort_unstable();
            let n = keys.len();
            keys.dedup();
            assert_eq!(keys.len(), n, "`{}` lists a key twice", a.word());
        }
    }
}
