//! Assembly diagnostics (`vib::assembly::*`).

use miette::Diagnostic;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum AssemblyError {
    #[error("massless coordinates with nothing to hold them: {}", names.join(", "))]
    #[diagnostic(
        code(vib::assembly::unheld_massless),
        help("a node or massless bar needs springs that fix its position once the bodies are held; connect it to ground or a body")
    )]
    UnheldMassless { names: Vec<String> },

    #[error("{n} coordinates is more than the dense solvers take ({limit})")]
    #[diagnostic(
        code(vib::assembly::too_large),
        help("split the model, or reduce it; sparse eigen-solution is not in this version")
    )]
    TooLarge { n: usize, limit: usize },
}
