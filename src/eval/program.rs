//! What evaluation hands to the model stage: every statement with its expressions reduced to
//! values with units, names checked, keys checked, spans kept.

use super::elements::ElementKind;
use super::law::LawExpr;
use super::signal::TypedSignal;
use crate::syntax::{Ident, Path, Span};
use crate::units::{Dim, Quantity};

/// An evaluated value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Quantity(Quantity),
    Signal(TypedSignal),
    /// A list whose elements share one dimension.
    List(Vec<Quantity>),
    Str(String),
    /// A cross-section (`rect`, `circle`, `tube`), for a member's `section`.
    Section(Section),
}

/// A member's cross-section: its area, its second moment of area about the bending axis and,
/// for round sections, its polar moment (m^2, m^4, m^4).
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// As written, evaluated: `rect(b = 20 mm, h = 20 mm)`.
    pub text: String,
    pub area: f64,
    pub second_moment: f64,
    /// `None` for a rectangle, whose torsion constant is not its polar moment.
    pub polar: Option<f64>,
}

impl Value {
    pub fn describe(&self) -> String {
        match self {
            // A negative power of cycles reads as a period (1/(50 Hz) is 0.02 s), as it
            // binds; a positive one stays in cycles (1200 rpm shows as 20 Hz).
            Value::Quantity(q) => {
                let mut q = *q;
                if q.dim.cycle.is_negative() {
                    q.dim.cycle = crate::units::Ratio::ZERO;
                }
                crate::units::format_quantity(q)
            }
            // "an impulse time function", "an expression in t", never "a expression in t ...".
            Value::Signal(s) => match s.signal.form() {
                "expression in t" => "an expression in t (a time function)".into(),
                f if f.starts_with(['a', 'e', 'i', 'o', 'u']) => format!("an {f} time function"),
                f => format!("a {f} time function"),
            },
            Value::List(items) => format!("a list of {}", items.len()),
            Value::Str(_) => "a string".into(),
            Value::Section(sec) => format!("a section, {}", sec.text),
        }
    }

    /// As a function of one variable (time, or a position along a member in a `trial` or
    /// an `initial` shape): a signal as it is, a quantity as a constant; None for a value
    /// that is neither.
    pub fn as_signal(&self) -> Option<TypedSignal> {
        match self {
            Value::Signal(s) => Some(s.clone()),
            Value::Quantity(q) => Some(TypedSignal {
                signal: super::signal::Signal::Constant { value: q.value },
                dim: q.dim,
            }),
            _ => None,
        }
    }

    pub fn dim(&self) -> Option<Dim> {
        match self {
            Value::Quantity(q) => Some(q.dim),
            Value::Signal(s) => Some(s.dim),
            Value::List(items) => items.first().map(|q| q.dim),
            Value::Str(_) | Value::Section(_) => None,
        }
    }
}

/// The analysis keys whose port the model resolves to a target (a load, a support, an
/// element or a port's combination of coordinates); every other key that names a point of
/// a member gets that point's coordinate name.
pub const TARGET_KEYS: &[&str] = &["input", "output", "pulse"];

/// The name of a member's point, the coordinate the model gives its node and the text an
/// `expect` index naming that point resolves to: `B@0.5 m`, `B.slope@0.5 m`. The position
/// is kept to 9 significant figures, so two ways of writing one point give one name.
pub fn member_point_name(member: &str, slope: bool, position: f64) -> String {
    let x: f64 = format!("{position:.8e}").parse().unwrap_or(position);
    let x = if x == 0.0 { 0.0 } else { x };
    if slope {
        format!("{member}.slope@{x} m")
    } else {
        format!("{member}@{x} m")
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Spanned<T> {
    pub value: T,
    pub span: Span,
}

/// A port with its position evaluated.
#[derive(Clone, Debug, PartialEq)]
pub struct PortRef {
    /// `None` is `ground`.
    pub base: Option<Ident>,
    pub access: PortAccessRef,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum PortAccessRef {
    Whole,
    Field(Ident),
    /// Signed position (the `-` of `P@-0.1 m` already applied), in its own units.
    At(Spanned<Quantity>),
    /// A member's field at a point: `B.slope@0.5 m`.
    FieldAt(Ident, Spanned<Quantity>),
    /// A member's field at an end: `B.slope.end`.
    SubField(Ident, Ident),
}

impl PortRef {
    pub fn text(&self) -> String {
        let base = self.base.as_ref().map_or("ground", |b| b.text.as_str());
        match &self.access {
            PortAccessRef::Whole => base.to_string(),
            PortAccessRef::Field(f) => format!("{base}.{}", f.text),
            PortAccessRef::At(q) => format!("{base}@{}", crate::units::format_quantity(q.value)),
            PortAccessRef::FieldAt(f, q) => format!(
                "{base}.{}@{}",
                f.text,
                crate::units::format_quantity(q.value)
            ),
            PortAccessRef::SubField(f, g) => format!("{base}.{}.{}", f.text, g.text),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ConnectionRef {
    Between(PortRef, PortRef),
    On(PortRef),
    At(PortRef),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ElementDef {
    pub kind: ElementKind,
    pub name: Ident,
    pub value: Option<Spanned<Value>>,
    pub params: Vec<(Ident, Spanned<Value>)>,
    /// Keys of `ElementType::word_keys`, with the word given.
    pub words: Vec<(Ident, Ident)>,
    /// Keys of `ElementType::word_list_keys`, with the words given in order, and the span
    /// of the list.
    pub word_lists: Vec<(Ident, Spanned<Vec<Ident>>)>,
    /// Keys of `ElementType::port_keys`: the ports named (one, or a list), and the span of
    /// the whole value.
    pub ports: Vec<(Ident, Spanned<Vec<PortRef>>)>,
    /// Keys of `ElementType::law_keys` (`law`): force laws in `delta` and `rate`.
    pub laws: Vec<(Ident, Spanned<LawExpr>)>,
    pub connection: Option<ConnectionRef>,
    pub connection_span: Option<Span>,
    /// `on B from D1 to D2`: the part of a member a distributed load covers (m from its
    /// end A), each end with its span.
    pub over: Option<(Spanned<f64>, Spanned<f64>)>,
    pub span: Span,
}

impl ElementDef {
    pub fn param(&self, key: &str) -> Option<&Spanned<Value>> {
        self.params
            .iter()
            .find(|(k, _)| k.text == key)
            .map(|(_, v)| v)
    }

    pub fn word(&self, key: &str) -> Option<&Ident> {
        self.words
            .iter()
            .find(|(k, _)| k.text == key)
            .map(|(_, w)| w)
    }

    pub fn word_list(&self, key: &str) -> Option<&Spanned<Vec<Ident>>> {
        self.word_lists
            .iter()
            .find(|(k, _)| k.text == key)
            .map(|(_, w)| w)
    }

    pub fn port_list(&self, key: &str) -> Option<&Spanned<Vec<PortRef>>> {
        self.ports
            .iter()
            .find(|(k, _)| k.text == key)
            .map(|(_, p)| p)
    }
}

/// `constrain COORD = sum of coefficient * port`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintDef {
    pub coordinate: PortRef,
    pub terms: Vec<(Quantity, PortRef)>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ZetaSpec {
    All(f64),
    PerMode(Vec<f64>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ModalDampingDef {
    pub zeta: ZetaSpec,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RayleighDef {
    /// 1/s
    pub alpha: f64,
    /// s
    pub beta: f64,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct InitialDef {
    pub coordinate: PortRef,
    pub displacement: Option<Spanned<Quantity>>,
    pub velocity: Option<Spanned<Quantity>>,
    /// `initial B { ... }` on a bare member: the initial field and its rate along it, each
    /// a function of the position `x` (a signal in x) or a constant.
    pub shape: Option<InitialShape>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct InitialShape {
    pub displacement: Option<Spanned<Value>>,
    pub velocity: Option<Spanned<Value>>,
}

/// What the value of one key of an analysis block may be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Takes {
    /// An expression only.
    Expression,
    /// Any word (a coordinate or element name, checked by the analysis), a port, or an
    /// expression.
    Name,
    /// One of these words.
    Words(&'static [&'static str]),
    /// The names of one or more `let`s holding numbers (a design's `vary`).
    Lets,
    /// One value, or a list of values each of its own dimension (a two-parameter design's
    /// `from` and `to`).
    Values,
    /// Requirements `PATH OP EXPR [for NAME in RANGE]` (a design's `require`).
    Conditions,
    /// Result paths or expressions, of any dimension (`show`).
    Items,
    /// Analyses by kind or by label, one or a list (a design's `analysis`).
    Analyses,
    /// `static`, or shapes along a member: one expression in the position `x`, or a list
    /// (a Rayleigh or Ritz `trial`).
    Shapes,
}

impl Takes {
    /// The words of a `Words` key.
    pub fn words(self) -> Option<&'static [&'static str]> {
        match self {
            Takes::Words(w) => Some(w),
            _ => None,
        }
    }
}

/// One key of an analysis block and what its value may be.
pub type AnalysisKey = (&'static str, Takes);

/// What evaluation needs to know of an analysis kind: its word and the keys of its block.
/// The analyses own these (`analysis::registry`); the driver hands them in through
/// `EvalOptions`, so this stage names no analysis.
#[derive(Clone, Debug)]
pub struct AnalysisSchema {
    pub word: &'static str,
    pub keys: Vec<AnalysisKey>,
    /// Whether its `elements`, `element_length` and `mass_matrix` set the run's member
    /// mesh (`analysis convergence` has an `elements` list of its own).
    pub sets_mesh: bool,
}

/// An analysis kind, by the word after `analysis` (one of the schemas evaluation was given).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AnalysisKind(&'static str);

impl AnalysisKind {
    pub fn new(word: &'static str) -> AnalysisKind {
        AnalysisKind(word)
    }

    pub fn word(self) -> &'static str {
        self.0
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum OptionValue {
    Word(Ident),
    /// A port named by a key that takes one (`output = AB@0.3 m`).
    Port(PortRef),
    Value(Spanned<Value>),
    /// `Takes::Lets`: the `let`s named, each holding a number.
    Lets(Vec<Ident>),
    /// `Takes::Values` given as a list: one value each, dimensions free.
    Values(Vec<Spanned<Value>>),
    /// `Takes::Conditions`.
    Conditions(Vec<ConditionDef>),
    /// `Takes::Items`.
    Items(Vec<ShowItem>),
    /// `Takes::Analyses`.
    Analyses(Vec<AnalysisRef>),
}

impl OptionValue {
    /// Where the value is written (the first item's place for a list of names or refs).
    pub fn span(&self) -> Option<Span> {
        match self {
            OptionValue::Word(w) => Some(w.span),
            OptionValue::Port(p) => Some(p.span),
            OptionValue::Value(v) => Some(v.span),
            OptionValue::Lets(ids) => ids.first().map(|i| i.span),
            OptionValue::Values(vs) => vs.first().map(|v| v.span),
            OptionValue::Conditions(cs) => cs.first().map(|c| c.span),
            OptionValue::Items(items) => items.first().map(|i| match i {
                ShowItem::Path(p) => p.span,
                ShowItem::Value { value, .. } => value.span,
            }),
            OptionValue::Analyses(rs) => rs.first().map(|r| match r {
                AnalysisRef::Kind(k) => k.span,
                AnalysisRef::Label(_, s) => *s,
            }),
        }
    }
}

/// A requirement with its right side evaluated: `path compare value [for name in range]`.
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionDef {
    pub path: Path,
    pub compare: crate::syntax::Compare,
    pub value: Spanned<Value>,
    pub range: Option<RangeDef>,
    pub span: Span,
}

/// `for NAME in A .. B` (every value between) or `for NAME in [..]` (exactly those).
#[derive(Clone, Debug, PartialEq)]
pub struct RangeDef {
    pub name: Ident,
    pub values: RangeValues,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum RangeValues {
    Between(Spanned<Quantity>, Spanned<Quantity>),
    List(Vec<Spanned<Quantity>>),
}

/// One item of a `show` list: a result path, or a value with the text it was written as.
#[derive(Clone, Debug, PartialEq)]
pub enum ShowItem {
    Path(Path),
    Value { text: String, value: Spanned<Value> },
}

/// An analysis named by its kind (`harmonic`) or its label (`"run-up"`).
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisRef {
    Kind(Ident),
    Label(String, Span),
}

#[derive(Clone, Debug, PartialEq)]
pub struct AnalysisDef {
    pub kind: AnalysisKind,
    pub kind_span: Span,
    pub label: Option<String>,
    /// 1-based among the analyses of this kind, in file order.
    pub number: usize,
    pub options: Vec<(Ident, OptionValue)>,
    pub span: Span,
    /// Its schema's `sets_mesh`: the model stage reads the mesh keys of these only.
    pub sets_mesh: bool,
}

impl AnalysisDef {
    pub fn option(&self, key: &str) -> Option<&OptionValue> {
        self.options
            .iter()
            .find(|(k, _)| k.text == key)
            .map(|(_, v)| v)
    }

    /// A short name for reports: `modes`, `modes 2`, `harmonic "run-up"`.
    pub fn title(&self, several: bool) -> String {
        match (&self.label, several) {
            (Some(l), _) => format!("{} \"{l}\"", self.kind.word()),
            (None, true) => format!("{} {}", self.kind.word(), self.number),
            (None, false) => self.kind.word().to_string(),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Tolerance {
    /// Fraction of the expected value.
    Relative(f64),
    /// In the result's unit.
    Absolute(Quantity),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ExpectDef {
    pub path: Path,
    pub expected: Spanned<Quantity>,
    /// `expect PATH = "TEXT"`: a text result compared exactly (rule 24); `expected` is
    /// then unused.
    pub text: Option<String>,
    pub tolerance: Tolerance,
    pub tolerance_span: Option<Span>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShowDef {
    pub items: Vec<(String, Spanned<Value>)>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GravityDef {
    /// m/s^2
    pub g: f64,
    /// Where `let g` set it, if it did.
    pub set_at: Option<Span>,
    pub along: Vec<PortRef>,
    pub span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    pub title: Option<String>,
    pub parameters: Vec<(Ident, Value)>,
    pub elements: Vec<ElementDef>,
    pub constraints: Vec<ConstraintDef>,
    pub modal_damping: Option<ModalDampingDef>,
    pub rayleigh: Option<RayleighDef>,
    pub gravity: GravityDef,
    pub initials: Vec<InitialDef>,
    pub analyses: Vec<AnalysisDef>,
    pub expects: Vec<ExpectDef>,
    pub shows: Vec<ShowDef>,
}

impl Program {
    pub fn parameter(&self, name: &str) -> Option<&Value> {
        self.parameters
            .iter()
            .find(|(n, _)| n.text == name)
            .map(|(_, v)| v)
    }
}
