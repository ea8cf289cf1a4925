//! Evaluation diagnostics: names, units, keys (`vib::eval::*`, `vib::units::*`).

use crate::syntax::Span;
use miette::Diagnostic;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum EvalError {
    #[error("unknown name `{name}`")]
    #[diagnostic(code(vib::eval::unknown_name))]
    UnknownName {
        #[label("not a parameter, element or built-in")]
        span: Span,
        name: String,
        #[help]
        help: Option<String>,
    },

    #[error("`{name}` is declared twice")]
    #[diagnostic(
        code(vib::eval::duplicate_name),
        help("give each parameter and element its own name")
    )]
    DuplicateName {
        #[label("second declaration")]
        span: Span,
        name: String,
        #[label("first declared here")]
        first: Span,
    },

    #[error("`{name}` is built in and cannot be redefined")]
    #[diagnostic(code(vib::eval::builtin))]
    Builtin {
        #[label("here")]
        span: Span,
        name: String,
        #[help]
        help: String,
    },

    #[error("circular definition: {chain}")]
    #[diagnostic(code(vib::eval::cycle), help("break the chain: one of these must be given a value that does not depend on the others"))]
    Cycle {
        #[label("this refers back to itself")]
        span: Span,
        chain: String,
    },

    #[error("`{name}` needs {depth} definitions evaluated one inside another, more than {limit}")]
    #[diagnostic(code(vib::eval::too_deep), help("a `let` that needs the next one, which needs the next, and so on, this many times is evaluated one inside another; write the chain with fewer links, or give some of its values directly"))]
    TooDeep {
        #[label("the chain starts here")]
        span: Span,
        name: String,
        depth: usize,
        limit: usize,
    },

    #[error("evaluating `{name}` nests more than {limit} expressions one inside another, through the `let`s it needs")]
    #[diagnostic(code(vib::eval::too_deep), help("each `let` an expression names is evaluated inside it: a chain of long expressions, each needing the next, multiplies; give some of the values directly, or shorten the chain"))]
    EvalTooDeep {
        #[label("evaluated from here")]
        span: Span,
        name: String,
        limit: usize,
    },

    #[error("unknown unit `{run}`")]
    #[diagnostic(code(vib::units::unknown_unit))]
    UnknownUnit {
        #[label("not in the unit table")]
        span: Span,
        run: String,
        #[help]
        help: Option<String>,
    },

    #[error("{context}: expected {expected}, found {found}")]
    #[diagnostic(code(vib::units::mismatch))]
    Mismatch {
        #[label("this is {found}")]
        span: Span,
        context: String,
        expected: String,
        found: String,
        #[help]
        help: Option<String>,
    },

    #[error("{slot} needs an angle unit")]
    #[diagnostic(code(vib::units::angle_required))]
    AngleRequired {
        #[label("a plain number here")]
        span: Span,
        slot: String,
        #[help]
        help: String,
    },

    #[error("a weight where a mass is expected")]
    #[diagnostic(code(vib::units::weight_for_mass))]
    WeightForMass {
        #[label("this is a force")]
        span: Span,
        #[help]
        help: String,
    },

    #[error("unknown key `{key}` for {owner}")]
    #[diagnostic(code(vib::eval::unknown_key))]
    UnknownKey {
        #[label("not a key of {owner}")]
        span: Span,
        key: String,
        owner: String,
        #[help]
        help: Option<String>,
    },

    #[error("key `{key}` given twice")]
    #[diagnostic(code(vib::eval::duplicate_key))]
    DuplicateKey {
        #[label("again here")]
        span: Span,
        key: String,
        #[label("first here")]
        first: Span,
    },

    #[error("{owner} needs `{key}`")]
    #[diagnostic(code(vib::eval::missing_key))]
    MissingKey {
        #[label("missing `{key}`")]
        span: Span,
        key: String,
        owner: String,
        #[help]
        help: Option<String>,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::eval::argument))]
    Argument {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("unknown function `{name}`")]
    #[diagnostic(code(vib::eval::unknown_function))]
    UnknownFunction {
        #[label("not a function of the language")]
        span: Span,
        name: String,
        #[help]
        help: Option<String>,
    },

    #[error("`{name}` is {what}, not a value")]
    #[diagnostic(code(vib::eval::not_a_value))]
    NotAValue {
        #[label("here")]
        span: Span,
        name: String,
        what: String,
        #[help]
        help: Option<String>,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::eval::domain))]
    Domain {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
    },

    /// An arithmetic result that is not a finite number: an overflow past about 1.8e308
    /// (in SI units, or in radians for a value in cycles), or an undefined value.
    #[error("`{text}` is not a finite number")]
    #[diagnostic(code(vib::eval::not_finite))]
    NotFinite {
        #[label("{label}")]
        span: Span,
        text: String,
        label: String,
        #[help]
        help: String,
    },

    /// A value that must not be negative (a damping ratio, Rayleigh coefficient, frequency,
    /// tolerance), with what was probably meant.
    #[error("{message}")]
    #[diagnostic(code(vib::eval::negative))]
    Negative {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: String,
    },

    #[error("unknown analysis `{kind}`")]
    #[diagnostic(code(vib::eval::unknown_analysis))]
    UnknownAnalysis {
        #[label("not an analysis kind")]
        span: Span,
        kind: String,
        #[help]
        help: Option<String>,
    },

    #[error("more than one `damping {{ {form} }}` statement")]
    #[diagnostic(
        code(vib::eval::duplicate_damping),
        help("one statement of each form at most; add the values into one")
    )]
    DuplicateDamping {
        #[label("second one")]
        span: Span,
        form: String,
        #[label("first one")]
        first: Span,
    },

    #[error("a second `model` title")]
    #[diagnostic(
        code(vib::eval::duplicate_title),
        help("a file has one title; keep one `model \"...\"` line")
    )]
    DuplicateTitle {
        #[label("second title")]
        span: Span,
        #[label("first title")]
        first: Span,
    },

    #[error("two `analysis {kind}` labelled \"{label}\"")]
    #[diagnostic(
        code(vib::eval::duplicate_label),
        help("an `expect` names an analysis by its kind and label: give each its own label")
    )]
    DuplicateLabel {
        #[label("second one")]
        span: Span,
        kind: String,
        label: String,
        #[label("first one")]
        first: Span,
    },

    #[error("`--set {name}=...` names no `let` in the file")]
    #[diagnostic(code(vib::eval::unknown_override))]
    UnknownOverride {
        #[label("no such parameter")]
        span: Span,
        name: String,
        #[help]
        help: Option<String>,
    },

    #[error("cannot read `{path}`: {reason}")]
    #[diagnostic(code(vib::eval::table))]
    Table {
        #[label("this file")]
        span: Span,
        path: String,
        reason: String,
    },
}

/// Evaluation warnings: the file means something, possibly not what was meant.
#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum EvalWarning {
    #[error("inside `trial`, `x` is the position along the member")]
    #[diagnostic(
        code(vib::eval::trial_shadows),
        severity(Warning),
        help("the parameter or element `x` is not read here; rename it to read it in a trial")
    )]
    TrialShadows {
        #[label("the position, not the parameter")]
        span: Span,
    },

    #[error("inside `law`, `{name}` is the element's own {what}")]
    #[diagnostic(
        code(vib::eval::law_shadows),
        severity(Warning),
        help("the parameter or element `{name}` is not read here; rename it to read it in a law")
    )]
    LawShadows {
        #[label("the element's {what}, not the parameter")]
        span: Span,
        name: String,
        what: String,
    },

    #[error("`2*pi` times a value in cycles counts 2 pi twice")]
    #[diagnostic(
        code(vib::units::two_pi_hz),
        severity(Warning),
        help("Hz and rpm are cycles: vib turns them into rad/s where a slot needs it; drop the `2*pi`")
    )]
    TwoPiCycles {
        #[label("this product")]
        span: Span,
    },

    #[error("`{text}` divides by the quantity `{denominator}`")]
    #[diagnostic(code(vib::units::unit_binds_to_number), severity(Warning))]
    UnitOnDenominator {
        #[label("reads as {text_paren}")]
        span: Span,
        text: String,
        denominator: String,
        text_paren: String,
        #[help]
        help: String,
    },

    #[error("`{word}` is read as the option word, not the parameter `{word}`")]
    #[diagnostic(
        code(vib::eval::word_shadows_parameter),
        severity(Warning),
        help("rename the parameter to avoid the confusion")
    )]
    WordShadowsParameter {
        #[label("option word")]
        span: Span,
        word: String,
    },
}
