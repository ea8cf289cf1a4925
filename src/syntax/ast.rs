//! The abstract syntax tree: what the file says, with a span on every node. Nothing here is
//! evaluated; units are kept as the text the user wrote.

use serde::Serialize;

/// Byte range in the source file. Every diagnostic downstream points at one of these.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Default)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Span {
        Span { start, end }
    }
    pub fn join(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
    pub fn len(self) -> usize {
        self.end.saturating_sub(self.start)
    }
    pub fn is_empty(self) -> bool {
        self.len() == 0
    }
}

impl From<Span> for miette::SourceSpan {
    fn from(s: Span) -> Self {
        (s.start, s.len()).into()
    }
}

/// A name as written, with where it was written.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ident {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct File {
    pub statements: Vec<Statement>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Statement {
    pub kind: StatementKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "statement", rename_all = "snake_case")]
pub enum StatementKind {
    Model {
        title: String,
    },
    Let {
        name: Ident,
        value: Expr,
    },
    Show {
        values: Vec<Expr>,
    },
    Element(Element),
    Constrain {
        coordinate: Port,
        value: Expr,
    },
    Damping {
        block: Block,
    },
    Gravity {
        along: Vec<Port>,
    },
    Initial {
        coordinate: Port,
        block: Block,
    },
    Analysis {
        kind: Ident,
        label: Option<String>,
        block: Block,
    },
    Expect {
        path: Path,
        value: Expr,
        tolerance: Option<Expr>,
    },
}

/// `KIND NAME [= EXPR] [between P and Q | on P | at P] [{ ... }]`
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Element {
    pub kind: Ident,
    pub name: Ident,
    pub value: Option<Expr>,
    pub connection: Option<Connection>,
    pub block: Block,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "form", rename_all = "snake_case")]
pub enum Connection {
    Between {
        from: Port,
        to: Port,
        span: Span,
    },
    /// `on PORT [from D1 to D2]`: the range is a distributed load's part of a member.
    On {
        port: Port,
        range: Option<Box<(Expr, Expr)>>,
        span: Span,
    },
    At {
        port: Port,
        span: Span,
    },
}

impl Connection {
    pub fn span(&self) -> Span {
        match self {
            Connection::Between { span, .. }
            | Connection::On { span, .. }
            | Connection::At { span, .. } => *span,
        }
    }
}

/// A `{ KEY = VALUE, ... }` block; empty when the statement has none.
#[derive(Clone, Debug, PartialEq, Serialize, Default)]
pub struct Block {
    pub pairs: Vec<Pair>,
    pub span: Option<Span>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pair {
    pub key: Ident,
    pub value: Expr,
}

/// A port as written: `ground`, `m1`, `AB.x`, `AB@0.3 m`, `P@-r`, `AB@(L/4)`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Port {
    pub base: PortBase,
    pub access: PortAccess,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "base", content = "name", rename_all = "snake_case")]
pub enum PortBase {
    Ground,
    Named(Ident),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "access", rename_all = "snake_case")]
pub enum PortAccess {
    Whole,
    Field {
        field: Ident,
    },
    At {
        position: Box<Expr>,
        negative: bool,
    },
    /// A field at a point of a member: `B.slope@0.5 m`.
    FieldAt {
        field: Ident,
        position: Box<Expr>,
        negative: bool,
    },
    /// A field of a field: `B.slope.end`.
    SubField {
        field: Ident,
        sub: Ident,
    },
}

impl Path {
    /// The path as written (`harmonic."run-up".amplitude[m1]`).
    pub fn text(&self) -> String {
        let mut s = self.root.text.clone();
        for seg in &self.segments {
            match seg {
                PathSegment::Field(f) => s += &format!(".{}", f.text),
                PathSegment::Number(n, _) => s += &format!(".{n}"),
                PathSegment::Label(l, _) => s += &format!(".\"{l}\""),
                PathSegment::IndexNumber(n, _) => s += &format!("[{n}]"),
                PathSegment::IndexName(id) => s += &format!("[{}]", id.text),
                PathSegment::IndexLabel(l, _) => s += &format!("[\"{l}\"]"),
                PathSegment::IndexPort(_, text) => s += &format!("[{text}]"),
                PathSegment::IndexQuantity(v, u, _) => s += &format!("[{v} {u}]"),
            }
        }
        s
    }
}

/// `modes.2.shape[1][m2]`: a root word, then fields and indices.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Path {
    pub root: Ident,
    pub segments: Vec<PathSegment>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "segment", content = "value", rename_all = "snake_case")]
pub enum PathSegment {
    Field(Ident),
    Number(u32, Span),
    Label(String, Span),
    IndexNumber(u32, Span),
    IndexName(Ident),
    IndexLabel(String, Span),
    /// A member's port as an index (`[B@0.5 m]`, `[B.slope.end]`), with its text as written.
    IndexPort(Port, String),
    /// A quantity as an index (`[0.671 rad/s]`): its number and unit as written.
    IndexQuantity(f64, String, Span),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl BinaryOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Pow => "^",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "expr", rename_all = "snake_case")]
pub enum ExprKind {
    /// A number with the unit run that followed it, as written (`2 kN/m`).
    Number {
        value: f64,
        text: String,
        unit: Option<Ident>,
    },
    Name(Ident),
    /// The time variable `t` of a time function.
    Time,
    Str(String),
    Neg(Box<Expr>),
    Binary {
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    Call {
        function: Ident,
        args: Vec<Arg>,
    },
    Field {
        base: Box<Expr>,
        field: Ident,
    },
    Index {
        base: Box<Expr>,
        index: Box<Expr>,
    },
    List(Vec<Expr>),
    /// A point of a body inside an expression (`P@0.2 m` in a `constrain`).
    Port(Port),
    /// A requirement of a design, `PATH OP EXPR [for NAME in RANGE]`: only a block's pair
    /// value holds one (alone, or as an item of a list).
    Condition(Box<Condition>),
}

/// The comparison of a requirement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Compare {
    AtMost,
    AtLeast,
    Below,
    Above,
    Equal,
}

impl Compare {
    pub fn symbol(self) -> &'static str {
        match self {
            Compare::AtMost => "<=",
            Compare::AtLeast => ">=",
            Compare::Below => "<",
            Compare::Above => ">",
            Compare::Equal => "=",
        }
    }
}

/// `harmonic.amplitude[m1] <= 2 mm for w in 35 rad/s .. 65 rad/s`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Condition {
    pub path: Path,
    pub compare: Compare,
    pub value: Expr,
    pub range: Option<ForClause>,
}

/// `for NAME in A .. B` or `for NAME in [A, B, ...]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForClause {
    pub name: Ident,
    pub values: ForValues,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "over", rename_all = "snake_case")]
pub enum ForValues {
    Range { from: Box<Expr>, to: Box<Expr> },
    List { items: Vec<Expr> },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arg {
    pub name: Option<Ident>,
    pub value: Expr,
}

impl Expr {
    /// The bare word this expression is, if it is one (`method = exact`).
    pub fn as_word(&self) -> Option<&Ident> {
        match &self.kind {
            ExprKind::Name(id) => Some(id),
            _ => None,
        }
    }
}
