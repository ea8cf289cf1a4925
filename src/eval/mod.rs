//! Stage 2: AST -> Program. Parameters and element keys evaluated with units, names and keys
//! checked, forward references resolved, cycles reported.

pub mod elements;
pub mod error;
pub mod evaluator;
pub mod law;
pub mod library;
pub mod program;
pub mod signal;

pub use elements::{ElementKind, ElementType, ELEMENTS};
pub use error::{EvalError, EvalWarning};
pub use evaluator::{
    evaluate, expr_text, unit_label, Binding, EvalOptions, Evaluation, Files, NoFiles, DEFAULT_G,
};
pub use law::{LawDimError, LawExpr, LawNode};
pub use program::*;
pub use signal::{Phasor, Signal, TypedSignal};
