//! Analysis diagnostics (`vib::modes::*`, `vib::analysis::*`, `vib::expect::*`).

use crate::syntax::Span;
use miette::Diagnostic;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum AnalysisError {
    #[error("`count = {count}` is more than the {dofs} degree{} of freedom", if *dofs == 1 { "" } else { "s" })]
    #[diagnostic(code(vib::modes::count_too_large))]
    CountTooLarge {
        #[label("at most {dofs}")]
        span: Span,
        count: usize,
        dofs: usize,
        #[help]
        help: String,
    },

    #[error("the mass matrix is singular: {what}")]
    #[diagnostic(code(vib::modes::singular_mass), help("give every coordinate inertia (a mass, disk or bar), or make it a `node` held by springs"))]
    SingularMass {
        #[label("this analysis")]
        span: Span,
        what: String,
    },

    /// A broken promise inside vib (an option word evaluation accepted that the analysis
    /// does not know, say): never the user's fault, and never a silently wrong number.
    #[error("internal error: {message}")]
    #[diagnostic(
        code(vib::internal),
        help("this is a bug in vib, not in the model; please report it with the file")
    )]
    Internal {
        #[label("while running this")]
        span: Span,
        message: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::design::setup))]
    Design {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::analysis::option))]
    Option {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("`analysis {kind}` is not available in this version")]
    #[diagnostic(code(vib::analysis::not_available))]
    NotAvailable {
        #[label("parsed and checked, not run")]
        span: Span,
        kind: String,
        #[help]
        help: String,
    },

    #[error("`analysis equivalent` needs a one-degree-of-freedom model; this one has {dofs}")]
    #[diagnostic(code(vib::analysis::not_one_dof))]
    NotOneDof {
        #[label("here")]
        span: Span,
        dofs: usize,
        #[help]
        help: String,
    },

    #[error("the stiffness matrix is singular: {mode}")]
    #[diagnostic(code(vib::analysis::singular_stiffness))]
    SingularStiffness {
        #[label("no static solution")]
        span: Span,
        mode: String,
        #[help]
        help: String,
    },

    /// The system could not be put in dynamic form; the cause's own code and help show.
    #[error(transparent)]
    #[diagnostic(transparent)]
    Assembly(crate::assembly::AssemblyError),

    /// An input or a requested time that lies outside the run's 0..until: what it asks for
    /// never happens in the run, so the run would answer a question that was not asked.
    #[error("{message}")]
    #[diagnostic(code(vib::transient::outside_run))]
    OutsideRun {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: String,
    },

    /// A time function that is not a finite number somewhere in the run (`exp(t / 1 ms)`
    /// overflows), found by sampling it before the run.
    #[error("the input {name} is not a finite number at t = {at}")]
    #[diagnostic(
        code(vib::transient::not_finite),
        help("an expression in t that overflows (or divides by zero) in the run cannot drive it; check its time scale")
    )]
    InputNotFinite {
        #[label("overflows in the run")]
        span: Span,
        name: String,
        at: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::modes::sparse))]
    SparseModes {
        #[label("this analysis")]
        span: Span,
        message: String,
    },

    /// The sparse static route (large or `solver = sparse`) cannot take the model.
    #[error("{message}")]
    #[diagnostic(code("vib::static::sparse"))]
    SparseStatic {
        #[label("this analysis")]
        span: Span,
        message: String,
        #[help]
        help: String,
    },

    /// The sparse harmonic route (large or `solver = sparse`) cannot take the model.
    #[error("{message}")]
    #[diagnostic(code(vib::harmonic::sparse))]
    SparseHarmonic {
        #[label("this analysis")]
        span: Span,
        message: String,
        #[help]
        help: String,
    },

    /// The sparse Newmark route (large or `solver = sparse`) cannot take the model.
    #[error("{message}")]
    #[diagnostic(code(vib::transient::sparse))]
    SparseTransient {
        #[label("this analysis")]
        span: Span,
        message: String,
        #[help]
        help: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::analysis::failed))]
    Failed {
        #[label("here")]
        span: Span,
        message: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::expect::path))]
    ExpectPath {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("expect failed: {path} = {actual}, expected {expected}{tolerance}")]
    #[diagnostic(code(vib::expect::failed))]
    ExpectFailed {
        #[label("got {actual}")]
        span: Span,
        path: String,
        actual: String,
        expected: String,
        tolerance: String,
    },

    #[error("expect compares {found} with a result in {expected}")]
    #[diagnostic(code(vib::expect::unit))]
    ExpectUnit {
        #[label("this is {found}")]
        span: Span,
        expected: String,
        found: String,
    },
}

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum AnalysisWarning {
    #[error("unrestrained: rigid-body mode {mode}")]
    #[diagnostic(
        code(vib::modes::rigid_body),
        severity(Warning),
        help("nothing holds the model against this motion; it is reported with frequency 0. Add a spring to ground if the model should be held")
    )]
    RigidBody {
        #[label("moves freely")]
        span: Span,
        mode: String,
    },

    #[error("unstable mode {number}: w^2 = {omega2} (growth rate {growth})")]
    #[diagnostic(
        code(vib::modes::unstable),
        severity(Warning),
        help("negative stiffness: the equilibrium is unstable and the motion grows as e^(s t)")
    )]
    Unstable {
        #[label("this analysis")]
        span: Span,
        number: usize,
        omega2: String,
        growth: String,
    },

    #[error("no admissible value at resolution {resolution}")]
    #[diagnostic(code(vib::analysis::no_solution), severity(Warning), help("{help}"))]
    NoSolution {
        #[label("this design")]
        span: Span,
        resolution: String,
        help: String,
    },

    #[error(
        "the model is nonlinear: the linear analyses ({analyses}) run on its linearization about the static equilibrium"
    )]
    #[diagnostic(
        code(vib::analysis::linearized),
        severity(Warning),
        help("each force law enters as its tangent stiffness (and damping) at the equilibrium `static` reports; `transient` integrates the laws themselves")
    )]
    Linearized {
        #[label("{which}")]
        span: Span,
        which: String,
        analyses: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::analysis::note), severity(Warning))]
    Note {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("`friction` makes the model nonlinear: `analysis {analyses}` leave{s} `{name}` out", s = if analyses.contains(',') { "" } else { "s" })]
    #[diagnostic(
        code(vib::analysis::friction_ignored),
        severity(Warning),
        help("`analysis harmonic` includes it as equivalent viscous damping, and `analysis transient` as Coulomb friction")
    )]
    FrictionIgnored {
        #[label("left out")]
        span: Span,
        name: String,
        analyses: String,
    },

    #[error("result not trusted: {reason}")]
    #[diagnostic(code(vib::analysis::untrusted), severity(Warning))]
    Untrusted {
        #[label("this analysis")]
        span: Span,
        reason: String,
    },
}
