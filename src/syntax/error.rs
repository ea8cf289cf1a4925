//! Syntax diagnostics (`vib::syntax::*`): what the user wrote that is not the language.

use super::ast::Span;
use miette::{Diagnostic, SourceSpan};
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum SyntaxError {
    #[error("unexpected {found}")]
    #[diagnostic(code(vib::syntax::unexpected))]
    Unexpected {
        #[label("expected {expected}")]
        span: Span,
        found: String,
        expected: String,
        #[help]
        help: Option<String>,
    },

    #[error("string not closed on its line")]
    #[diagnostic(
        code(vib::syntax::unterminated_string),
        help("strings are on one line; close it with `\"` (write `\\\"` for a quote inside)")
    )]
    UnterminatedString {
        #[label("this string")]
        span: Span,
    },

    #[error("brackets nested more than {limit} deep")]
    #[diagnostic(
        code(vib::syntax::too_deep),
        help("split the expression with `let` names")
    )]
    TooDeep {
        #[label("too deep here")]
        span: Span,
        limit: usize,
    },

    #[error("expression nested more than {limit} levels deep")]
    #[diagnostic(
        code(vib::syntax::too_deep),
        help("split the expression with `let` names")
    )]
    ExprTooDeep {
        #[label("this expression")]
        span: Span,
        limit: usize,
    },

    #[error("`{found}` does not close `{open}`")]
    #[diagnostic(code(vib::syntax::mismatched_bracket))]
    MismatchedBracket {
        #[label("found `{found}`")]
        span: Span,
        found: char,
        open: char,
        #[label("this `{open}` is still open")]
        open_span: Span,
    },

    #[error("`{found}` closes nothing")]
    #[diagnostic(code(vib::syntax::unmatched_close))]
    UnmatchedClose {
        #[label("no opening bracket for this")]
        span: Span,
        found: char,
    },

    #[error("`{open}` is never closed")]
    #[diagnostic(
        code(vib::syntax::unclosed),
        help("close it before the end of the statement")
    )]
    Unclosed {
        #[label("opened here")]
        span: Span,
        open: char,
    },

    #[error("non-ASCII character outside a string or comment")]
    #[diagnostic(
        code(vib::syntax::non_ascii),
        help("names, numbers and units are ASCII: write `u` for micro, `deg` for degrees, `*` for a product")
    )]
    NonAscii {
        #[label("here")]
        span: Span,
    },

    #[error("unknown element kind `{kind}`")]
    #[diagnostic(code(vib::syntax::unknown_kind))]
    UnknownKind {
        #[label("not a statement or element kind")]
        span: Span,
        kind: String,
        #[help]
        help: Option<String>,
    },

    #[error("an operator right after a bare `@` position")]
    #[diagnostic(code(vib::syntax::port_position))]
    PortPosition {
        #[label("this applies to the whole port, not the position")]
        span: Span,
        #[help]
        help: String,
    },

    #[error("a number after `^` takes no unit")]
    #[diagnostic(code(vib::syntax::unit_after_power))]
    UnitAfterPower {
        #[label("unit `{unit}` here")]
        span: Span,
        unit: String,
        #[help]
        help: String,
    },

    #[error("two `{{ }}` blocks on one statement")]
    #[diagnostic(code(vib::syntax::two_blocks), help("put every key in one block"))]
    TwoBlocks {
        #[label("second block")]
        span: Span,
    },

    #[error("number out of range")]
    #[diagnostic(code(vib::syntax::bad_number))]
    BadNumber {
        #[label("this number")]
        span: Span,
    },
}

impl SyntaxError {
    pub fn span(&self) -> Span {
        match self {
            SyntaxError::Unexpected { span, .. }
            | SyntaxError::UnterminatedString { span }
            | SyntaxError::TooDeep { span, .. }
            | SyntaxError::ExprTooDeep { span, .. }
            | SyntaxError::MismatchedBracket { span, .. }
            | SyntaxError::UnmatchedClose { span, .. }
            | SyntaxError::Unclosed { span, .. }
            | SyntaxError::NonAscii { span }
            | SyntaxError::UnknownKind { span, .. }
            | SyntaxError::PortPosition { span, .. }
            | SyntaxError::UnitAfterPower { span, .. }
            | SyntaxError::TwoBlocks { span }
            | SyntaxError::BadNumber { span } => *span,
        }
    }

    /// The same error `by` bytes further on: for text parsed on its own that the caller
    /// shows after other text (a `--set` binding after the file).
    pub fn shifted(mut self, by: usize) -> SyntaxError {
        let shift = |s: &mut Span| *s = Span::new(s.start + by, s.end + by);
        match &mut self {
            SyntaxError::MismatchedBracket {
                span, open_span, ..
            } => {
                shift(span);
                shift(open_span);
            }
            SyntaxError::Unexpected { span, .. }
            | SyntaxError::UnterminatedString { span }
            | SyntaxError::TooDeep { span, .. }
            | SyntaxError::ExprTooDeep { span, .. }
            | SyntaxError::UnmatchedClose { span, .. }
            | SyntaxError::Unclosed { span, .. }
            | SyntaxError::NonAscii { span }
            | SyntaxError::UnknownKind { span, .. }
            | SyntaxError::PortPosition { span, .. }
            | SyntaxError::UnitAfterPower { span, .. }
            | SyntaxError::TwoBlocks { span }
            | SyntaxError::BadNumber { span } => shift(span),
        }
        self
    }
}

// miette labels take anything convertible to SourceSpan; keep our own Span in the AST.
impl From<&Span> for SourceSpan {
    fn from(s: &Span) -> Self {
        (s.start, s.len()).into()
    }
}
