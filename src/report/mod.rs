//! Stage 6: reports. Text, JSON and DOT from the analyses' result values; diagnostics
//! rendered with miette.

pub mod diagnostics;
pub mod dot;
pub mod files;
pub mod json;
pub mod member_plots;
mod nonlinear_text;
pub mod svg;
pub mod table;
pub mod text;
