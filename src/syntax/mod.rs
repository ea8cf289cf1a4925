//! Stage 1: source text -> AST with spans (`layout` cuts statements, `parser` builds nodes).

pub mod ast;
pub mod error;
pub mod layout;
pub mod parser;

pub use ast::*;
pub use error::SyntaxError;
pub use parser::{parse, parse_at, Parsed, ELEMENT_KINDS};
