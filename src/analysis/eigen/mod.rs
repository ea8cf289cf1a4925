//! Eigen-solutions: the natural frequencies and mode shapes (`modes`), dense for every
//! pair or sparse for the lowest few of a large model, and the classical approximate
//! methods beside them (`modes { method = ... }`).

pub mod convergence;
pub mod exact;
pub mod methods;
pub mod modes;
pub mod ritz;
pub mod sparse;

use crate::eval::{AnalysisDef, AnalysisKind, OptionValue, Spanned, Value};
use crate::syntax::ast::Ident;
use crate::units::{Dim, Quantity};

/// A `modes { method = METHOD, count = N }` statement made by an analysis that runs
/// `modes` itself (never written in the file: `convergence`'s exact and finite-element
/// runs, Ritz's exact values); it carries the asking statement's spans, so whatever fails
/// points at that.
pub fn modes_statement(def: &AnalysisDef, method: &str, count: usize) -> AnalysisDef {
    let key = |text: &str| Ident {
        text: text.into(),
        span: def.span,
    };
    AnalysisDef {
        kind: AnalysisKind::new("modes"),
        kind_span: def.kind_span,
        label: None,
        number: 1,
        options: vec![
            (key("method"), OptionValue::Word(key(method))),
            (
                key("count"),
                OptionValue::Value(Spanned {
                    value: Value::Quantity(Quantity::new(count as f64, Dim::NONE)),
                    span: def.span,
                }),
            ),
        ],
        span: def.span,
        sets_mesh: false,
    }
}
