//! Model diagnostics (`vib::model::*`): the equation graph cannot be built as written.

use crate::syntax::Span;
use miette::Diagnostic;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum ModelError {
    #[error("{what} must be positive")]
    #[diagnostic(
        code(vib::model::non_positive_mass),
        help("an inertia is positive; remove the element if it is not there")
    )]
    NonPositiveMass {
        #[label("this is {value}")]
        span: Span,
        what: String,
        value: String,
    },

    #[error("a gear ratio must be positive")]
    #[diagnostic(
        code(vib::model::non_positive_ratio),
        help("`ratio` is the first port's speed over the second's, a number above 0: e.g. `ratio = 3`, or `teeth = [20, 60]`")
    )]
    NonPositiveRatio {
        #[label("this is {value}")]
        span: Span,
        value: String,
    },

    #[error("`{name}` is not a port")]
    #[diagnostic(code(vib::model::not_a_port))]
    NotAPort {
        #[label("a {kind}, which has no coordinate")]
        span: Span,
        name: String,
        kind: String,
        #[help]
        help: Option<String>,
    },

    #[error("unknown port `{name}`")]
    #[diagnostic(code(vib::model::unknown_port))]
    UnknownPort {
        #[label("no element of that name")]
        span: Span,
        name: String,
        #[help]
        help: Option<String>,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::model::bad_port))]
    BadPort {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("`{name}` joins a translation and a rotation with no lever arm")]
    #[diagnostic(code(vib::model::mixed_kinds))]
    MixedKinds {
        #[label("{from} moves in {from_kind}, {to} in {to_kind}")]
        span: Span,
        name: String,
        from: String,
        to: String,
        from_kind: String,
        to_kind: String,
        #[help]
        help: String,
    },

    #[error("node `{name}` has {count} connection{plural}")]
    #[diagnostic(
        code(vib::model::dangling_node),
        help("a node joins at least two elements; connect it or remove it")
    )]
    DanglingNode {
        #[label("declared here")]
        span: Span,
        name: String,
        count: usize,
        plural: String,
    },

    #[error("the model has no inertia")]
    #[diagnostic(
        code(vib::model::no_inertia),
        help("add a `mass`, `disk` or `bar` with mass; springs and dampers alone do not vibrate")
    )]
    NoInertia {
        #[label("first element")]
        span: Span,
    },

    #[error("constraints form a cycle: {chain}")]
    #[diagnostic(
        code(vib::model::constraint_cycle),
        help("each `constrain` eliminates its left coordinate; one of these must be left free")
    )]
    ConstraintCycle {
        #[label("this constraint is part of the cycle")]
        span: Span,
        chain: String,
    },

    #[error("`{name}` is constrained twice")]
    #[diagnostic(code(vib::model::constrained_twice))]
    ConstrainedTwice {
        #[label("second constraint")]
        span: Span,
        name: String,
        #[label("first constraint")]
        first: Span,
    },

    #[error("`initial` on `{name}`, which {by} eliminates")]
    #[diagnostic(code(vib::model::initial_on_eliminated))]
    InitialOnEliminated {
        #[label("eliminated coordinate")]
        span: Span,
        name: String,
        by: String,
        #[help]
        help: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::model::not_available))]
    NotAvailable {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::model::member))]
    Member {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("position {value} is outside the member `{name}` (0 to {length})")]
    #[diagnostic(
        code(vib::model::outside_member),
        help("positions along a member are measured from end A (x = 0) to end B (x = length)")
    )]
    OutsideMember {
        #[label("here")]
        span: Span,
        name: String,
        value: String,
        length: String,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::model::law))]
    Law {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
        #[help]
        help: Option<String>,
    },

    #[error("{message}")]
    #[diagnostic(code(vib::model::missing))]
    Missing {
        #[label("{label}")]
        span: Span,
        message: String,
        label: String,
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

    #[error("a weight where a mass is expected")]
    #[diagnostic(code(vib::units::weight_for_mass))]
    WeightForMass {
        #[label("this is a force")]
        span: Span,
        #[help]
        help: String,
    },

    #[error("{what} needs an angle unit")]
    #[diagnostic(code(vib::units::angle_required))]
    AngleRequired {
        #[label("a plain number here")]
        span: Span,
        what: String,
        #[help]
        help: String,
    },

    #[error("position {value} is outside the bar `{name}` (0 to {length})")]
    #[diagnostic(
        code(vib::model::outside_bar),
        help("positions are measured from end A, within the bar's length")
    )]
    OutsideBar {
        #[label("here")]
        span: Span,
        name: String,
        value: String,
        length: String,
    },

    #[error("friction `{name}`: static friction {fs} is below the sliding friction {fk}")]
    #[diagnostic(
        code(vib::model::static_below_kinetic),
        help("a contact at rest holds at least what it drags with when sliding (mu_s >= mu): raise `static`, or leave it out (it defaults to the sliding value)")
    )]
    StaticBelowKinetic {
        #[label("below the sliding value")]
        span: Span,
        name: String,
        fs: String,
        fk: String,
    },

    #[error("friction `{name}`: {key} must be zero or positive, not {value}")]
    #[diagnostic(
        code(vib::model::negative_friction),
        help("friction opposes sliding with a force mu N >= 0; a negative value would push along the motion and feed energy in. Give its size (0 for no friction)")
    )]
    NegativeFriction {
        #[label("not a size >= 0")]
        span: Span,
        name: String,
        key: String,
        value: String,
    },

    #[error("the initial {key} of `{name}` is given twice")]
    #[diagnostic(
        code(vib::model::duplicate_initial),
        help("keep one; `initial` statements on one coordinate merge, each key given once")
    )]
    DuplicateInitial {
        #[label("second {key}")]
        span: Span,
        #[label("first {key}")]
        first: Span,
        name: String,
        key: String,
    },

    #[error("{kind} `{name}` ties `{body}` to itself")]
    #[diagnostic(
        code(vib::model::self_tie),
        help("a tie joins two different bodies (or a body and `ground`); between two ports of one body it only locks that body's own motion")
    )]
    SelfTie {
        #[label("both ends on `{body}`")]
        span: Span,
        kind: String,
        name: String,
        body: String,
    },

    #[error("{by} locks `{name}`: {relation}{with} leaves only {name} = 0")]
    #[diagnostic(
        code(vib::model::locked),
        help("a rigid relation that leaves a single coordinate holds it at zero: the ties and constraints contradict each other (or fix a body to ground). Remove one of them; a fixed body is simply not declared")
    )]
    Locked {
        #[label("locks `{name}`")]
        span: Span,
        by: String,
        name: String,
        relation: String,
        with: String,
        #[label(collection)]
        others: Vec<miette::LabeledSpan>,
    },

    #[error("pendulums hang in a cycle: {chain}")]
    #[diagnostic(
        code(vib::model::pendulum_cycle),
        help("hang the top pendulum of the chain from a fixed pivot (no `at`) or from a body outside the chain")
    )]
    PendulumCycle {
        #[label("hangs from {from}")]
        span: Span,
        chain: String,
        from: String,
    },
}

#[derive(Debug, Clone, PartialEq, Error, Diagnostic)]
pub enum ModelWarning {
    #[error("spring `{name}` has stiffness {value}: the model may be unstable")]
    #[diagnostic(
        code(vib::model::non_positive_stiffness),
        severity(Warning),
        help("a zero or negative spring adds no restoring force; check its sign (the modes report flags an unstable mode)")
    )]
    NonPositiveStiffness {
        #[label("not positive")]
        span: Span,
        name: String,
        value: String,
    },

    #[error("damper `{name}` has a negative coefficient {value}")]
    #[diagnostic(
        code(vib::model::negative_damping),
        severity(Warning),
        help("a negative damper feeds energy in")
    )]
    NegativeDamping {
        #[label("negative")]
        span: Span,
        name: String,
        value: String,
    },

    #[error("`{name}` gives `{key}` beside its `section`: the given value is used")]
    #[diagnostic(
        code(vib::model::section_override),
        severity(Warning),
        help("a property given beside a section overrides the section's; leave one out to silence this")
    )]
    SectionOverride {
        #[label("overrides the section's {key}")]
        span: Span,
        name: String,
        key: String,
    },

    #[error("`{port}` is held by the member's `ends`: what acts there moves nothing")]
    #[diagnostic(
        code(vib::model::fixed_end),
        severity(Warning),
        help("an element at a fixed end moves nothing; attach it elsewhere, or free that end")
    )]
    FixedEnd {
        #[label("a fixed end")]
        span: Span,
        port: String,
    },

    #[error("`{name}` ties nothing new: the coordinates already satisfy {relation}")]
    #[diagnostic(
        code(vib::model::redundant_tie),
        severity(Warning),
        help("other ties or constraints already make these two points move together; this one is left out")
    )]
    RedundantTie {
        #[label("redundant")]
        span: Span,
        name: String,
        relation: String,
    },
}
