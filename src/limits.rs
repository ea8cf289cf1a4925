//! The limits that keep a run inside the machine, in one place: how deep the input may
//! nest, how large a dense system may be, how many steps a run may take, and the stack the
//! pipeline runs on. Each is a diagnostic when exceeded, never a crash.

/// Brackets nested deeper than this are `vib::syntax::nesting_too_deep`.
pub const MAX_NESTING: usize = 64;

/// Expressions nested deeper than this are a syntax error (the parser recurses per level).
pub const MAX_EXPR_DEPTH: usize = 200;

/// The most operands in one chain of operators (`1 g + 1 g + ...`): a chain is one level of
/// nesting, but the tree it becomes is as deep as it is long, and evaluation recurses over it.
pub const MAX_EXPR_TERMS: usize = 1_000;

/// `let`s (and element keys) that each need the next one evaluated first, deeper than this,
/// are `vib::eval::too_deep`: evaluation is on demand and recurses once per link.
pub const MAX_LET_DEPTH: usize = 2_000;

/// The most expressions evaluated one inside another at once, counted across the `let`s an
/// expression needs (a chain of `let`s each a long sum of the next): evaluation recurses per
/// level, and this bound, not the product of the two limits above, is what the stack holds.
pub const MAX_EVAL_DEPTH: usize = 20_000;

/// The stack the pipeline runs on (a thread of its own, so a library caller's thread size
/// does not matter): MAX_EVAL_DEPTH levels of evaluation fit in it in a debug build
/// (tests/suite/limits.rs). Reserved address space, touched only as deep as a run goes.
pub const PIPELINE_STACK: usize = 512 * 1024 * 1024;

/// The largest system the dense routes build (n x n matrices).
pub const DENSE_LIMIT: usize = 6000;

/// The most steps a transient run takes (its self-check at half the step takes twice as
/// many).
pub const MAX_STEPS: usize = 5_000_000;

/// Trial runs one design or sweep may make: each re-runs the file's analyses, so this
/// bounds a study's work (201 points x 41 range points is about 8,000).
pub const MAX_TRIALS: usize = 1_000_000;
