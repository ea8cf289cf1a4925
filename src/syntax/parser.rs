//! Source -> AST. The pest grammar recognizes one statement at a time (the layout pass cut
//! them); this module turns pest's pairs into `ast` nodes with spans in file coordinates and
//! pest's errors into diagnostics in a user's words.

use super::ast::*;
use super::error::SyntaxError;
use super::layout::layout;
use crate::suggest::closest;
use pest::iterators::Pair as PPair;
use pest::Parser as _;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/vib.pest"]
struct VibParser;

// Expression trees deeper than this are refused, so evaluation can recurse safely.
pub use crate::limits::{MAX_EXPR_DEPTH, MAX_EXPR_TERMS};

/// Element kinds of the core language. A kind is a keyword only at a statement's start.
pub const ELEMENT_KINDS: &[&str] = &[
    "mass",
    "disk",
    "bar",
    "pendulum",
    "node",
    "spring",
    "damper",
    "friction",
    "force",
    "moment",
    "support",
    "pin",
    "cable",
    "gear",
    "beam_spring",
    "string",
    "rod",
    "shaft",
    "beam",
    "weld",
];

const STATEMENT_WORDS: &[&str] = &[
    "model",
    "let",
    "show",
    "constrain",
    "damping",
    "gravity",
    "initial",
    "analysis",
    "expect",
];

/// The grammar's reserved words, which name nothing: one list for the fast path of
/// `simple.rs` (which must refuse what pest refuses) and the help for a misused one.
pub(super) const RESERVED: &[&str] = &[
    "let",
    "show",
    "model",
    "initial",
    "analysis",
    "constrain",
    "damping",
    "gravity",
    "expect",
    "within",
    "along",
    "between",
    "and",
    "on",
    "at",
    "ground",
    "t",
];

pub struct Parsed {
    pub file: File,
    pub errors: Vec<SyntaxError>,
}

/// Parse a whole file. Statements with errors are left out of `file` and reported in
/// `errors`; the others are still there, so later stages can report their problems too.
pub fn parse(source: &str) -> Parsed {
    parse_at(source, 0)
}

/// `source` parsed as if it began `base` bytes into a longer text: every span is offset by
/// `base`, so text parsed on its own (a `--set` binding, an extra analysis statement) points
/// into the text its diagnostics are shown against, and the rest is never parsed again.
pub fn parse_at(source: &str, base: usize) -> Parsed {
    let lay = layout(source);
    let mut errors: Vec<SyntaxError> = lay.errors.into_iter().map(|e| e.shifted(base)).collect();
    let mut statements = Vec::with_capacity(lay.statements.len());
    for span in &lay.statements {
        let text = &lay.text[span.start..span.end];
        if let Some(s) = super::simple::element(text, base + span.start) {
            // The grammar is the definition: the tests (debug builds) read every such
            // statement with pest too and require the same AST.
            #[cfg(debug_assertions)]
            {
                let by_pest = parse_with_pest(text, base + span.start);
                debug_assert_eq!(by_pest.as_ref(), Ok(&s), "fast path differs on {text:?}");
            }
            statements.push(s);
            continue;
        }
        match VibParser::parse(Rule::statement, text) {
            Ok(mut pairs) => {
                let Some(stmt) = pairs.next() else { continue };
                let mut b = Builder {
                    offset: base + span.start,
                    text,
                    errors: Vec::new(),
                };
                if let Some(s) = b.statement(stmt) {
                    if b.errors.is_empty() {
                        statements.push(s);
                    }
                }
                errors.extend(b.errors);
            }
            Err(_) => {
                // Literal tokens in "expected ..." need pest's attempt tracking, which costs
                // (allocations per token tried): parse again with it only on an error.
                pest::set_error_detail(true);
                let again = VibParser::parse(Rule::statement, text);
                pest::set_error_detail(false);
                if let Err(e) = again {
                    errors.push(translate(&e, text, base + span.start));
                }
            }
        }
    }
    errors.sort_by_key(|e| e.span().start);
    Parsed {
        file: File { statements },
        errors,
    }
}

/// One statement through pest alone: its AST, or the number of errors (for the check that
/// `simple::element` agrees with the grammar).
#[cfg(debug_assertions)]
pub(super) fn parse_with_pest(text: &str, offset: usize) -> Result<Statement, usize> {
    let mut pairs = VibParser::parse(Rule::statement, text).map_err(|_| 1usize)?;
    let stmt = pairs.next().ok_or(0usize)?;
    let mut b = Builder {
        offset,
        text,
        errors: Vec::new(),
    };
    let s = b.statement(stmt).ok_or(0usize)?;
    if b.errors.is_empty() {
        Ok(s)
    } else {
        Err(b.errors.len())
    }
}

struct Builder<'t> {
    offset: usize,
    /// The statement's text, for messages that quote it.
    text: &'t str,
    errors: Vec<SyntaxError>,
}

type P<'a> = PPair<'a, Rule>;

impl Builder<'_> {
    fn span(&self, p: &P) -> Span {
        let s = p.as_span();
        Span::new(s.start() + self.offset, s.end() + self.offset)
    }

    fn ident(&self, p: &P) -> Ident {
        Ident {
            text: p.as_str().to_string(),
            span: self.span(p),
        }
    }

    fn statement(&mut self, p: P) -> Option<Statement> {
        let stmt = p.into_inner().next()?;
        let span = self.span(&stmt);
        let rule = stmt.as_rule();
        let mut it = stmt.into_inner();
        let kind = match rule {
            Rule::model_stmt => {
                it.next();
                let s = it.next()?;
                StatementKind::Model {
                    title: unescape(s.into_inner().next()?.as_str()),
                }
            }
            Rule::let_stmt => {
                it.next();
                let name = self.ident(&it.next()?);
                let value = self.expr(it.next()?)?;
                StatementKind::Let { name, value }
            }
            Rule::show_stmt => {
                it.next();
                let mut values = Vec::new();
                for e in it {
                    values.push(self.expr(e)?);
                }
                StatementKind::Show { values }
            }
            Rule::constrain_stmt => {
                it.next();
                let coordinate = self.port(it.next()?)?;
                let value = self.expr(it.next()?)?;
                StatementKind::Constrain { coordinate, value }
            }
            Rule::damping_stmt => {
                it.next();
                StatementKind::Damping {
                    block: self.block(it.next()?)?,
                }
            }
            Rule::gravity_stmt => {
                it.next();
                it.next();
                let mut along = Vec::new();
                for p in it {
                    along.push(self.port(p)?);
                }
                StatementKind::Gravity { along }
            }
            Rule::initial_stmt => {
                it.next();
                let coordinate = self.port(it.next()?)?;
                let block = self.block(it.next()?)?;
                StatementKind::Initial { coordinate, block }
            }
            Rule::analysis_stmt => {
                it.next();
                let kind = self.ident(&it.next()?);
                let mut label = None;
                let mut block = Block::default();
                for p in it {
                    match p.as_rule() {
                        Rule::string => label = Some(unescape(p.into_inner().next()?.as_str())),
                        Rule::block => block = self.block(p)?,
                        _ => {}
                    }
                }
                StatementKind::Analysis { kind, label, block }
            }
            Rule::expect_stmt => {
                it.next();
                let path = self.path(it.next()?)?;
                let value = self.expr(it.next()?)?;
                let tolerance = match it.next() {
                    Some(_within) => Some(self.expr(it.next()?)?),
                    None => None,
                };
                StatementKind::Expect {
                    path,
                    value,
                    tolerance,
                }
            }
            Rule::element_stmt => StatementKind::Element(self.element(it)?),
            _ => return None,
        };
        Some(Statement { kind, span })
    }

    fn element(&mut self, mut it: pest::iterators::Pairs<Rule>) -> Option<Element> {
        let kind = self.ident(&it.next()?);
        let known = ELEMENT_KINDS.contains(&kind.text.as_str());
        if !known {
            let all: Vec<&str> = ELEMENT_KINDS
                .iter()
                .chain(STATEMENT_WORDS.iter())
                .copied()
                .collect();
            let help = closest(&kind.text, &all).map(|s| format!("did you mean `{s}`?"));
            self.errors.push(SyntaxError::UnknownKind {
                span: kind.span,
                kind: kind.text.clone(),
                help,
            });
            return None;
        }
        let name = self.ident(&it.next()?);
        let mut value = None;
        let mut connection = None;
        let mut block: Option<Block> = None;
        for p in it {
            match p.as_rule() {
                Rule::expr => value = Some(self.expr(p)?),
                Rule::block => {
                    let b = self.block(p)?;
                    if block.is_some() {
                        self.errors.push(SyntaxError::TwoBlocks {
                            span: b.span.unwrap_or_default(),
                        });
                    }
                    block = Some(b);
                }
                Rule::between_conn => {
                    let span = self.span(&p);
                    let mut c = p.into_inner();
                    c.next();
                    let from = self.port(c.next()?)?;
                    c.next();
                    let to = self.port(c.next()?)?;
                    connection = Some(Connection::Between { from, to, span });
                }
                Rule::on_conn | Rule::at_conn => {
                    let span = self.span(&p);
                    let on = p.as_rule() == Rule::on_conn;
                    let mut c = p.into_inner();
                    c.next();
                    let port = self.port(c.next()?)?;
                    let range = match c.next() {
                        Some(r) if r.as_rule() == Rule::on_range => {
                            let mut r = r.into_inner();
                            r.next();
                            let from = self.expr(r.next()?)?;
                            r.next();
                            let to = self.expr(r.next()?)?;
                            Some(Box::new((from, to)))
                        }
                        _ => None,
                    };
                    connection = Some(if on {
                        Connection::On { port, range, span }
                    } else {
                        Connection::At { port, span }
                    });
                }
                _ => {}
            }
        }
        Some(Element {
            kind,
            name,
            value,
            connection,
            block: block.unwrap_or_default(),
        })
    }

    fn block(&mut self, p: P) -> Option<Block> {
        let span = self.span(&p);
        let mut pairs = Vec::new();
        for pair in p.into_inner() {
            let mut it = pair.into_inner();
            let key = self.ident(&it.next()?);
            let v = it.next()?;
            let value = if v.as_rule() == Rule::conditions {
                self.conditions(v)?
            } else {
                self.expr(v)?
            };
            pairs.push(Pair { key, value });
        }
        Some(Block {
            pairs,
            span: Some(span),
        })
    }

    fn port(&mut self, p: P) -> Option<Port> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let base_pair = it.next()?;
        let base = match base_pair.into_inner().next() {
            Some(n) if n.as_rule() == Rule::name => PortBase::Named(self.ident(&n)),
            _ => PortBase::Ground,
        };
        let mut access = PortAccess::Whole;
        for p in it {
            match p.as_rule() {
                Rule::port_at => {
                    let at = self.port_at(p)?;
                    access = match (access, at) {
                        (PortAccess::Field { field }, PortAccess::At { position, negative }) => {
                            PortAccess::FieldAt {
                                field,
                                position,
                                negative,
                            }
                        }
                        (_, at) => at,
                    };
                }
                Rule::port_field => {
                    let f = p.into_inner().next()?;
                    let id = self.ident(&f);
                    access = match access {
                        PortAccess::Field { field } => PortAccess::SubField { field, sub: id },
                        _ => PortAccess::Field { field: id },
                    };
                }
                Rule::port_trailing => {
                    self.port_trailing(&p, span.start);
                    return None;
                }
                _ => {}
            }
        }
        Some(Port { base, access, span })
    }

    /// A member port written as a path index: `B@0.5 m`, `B.slope@d`, `B.slope.end`.
    fn index_port(&mut self, p: P, span: Span) -> Option<Port> {
        let mut names = Vec::new();
        let mut at = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => names.push(self.ident(&q)),
                Rule::port_at => at = Some(self.port_at(q)?),
                _ => {}
            }
        }
        let mut names = names.into_iter();
        let base = PortBase::Named(names.next()?);
        let access = match (names.next(), names.next(), at) {
            (None, _, Some(at)) => at,
            (Some(field), _, Some(PortAccess::At { position, negative })) => PortAccess::FieldAt {
                field,
                position,
                negative,
            },
            (Some(field), Some(sub), None) => PortAccess::SubField { field, sub },
            _ => return None,
        };
        Some(Port { base, access, span })
    }

    /// `AB@L/4`: the operator applies to the port, so suggest the parenthesized position.
    fn port_trailing(&mut self, p: &P, port_start: usize) {
        let span = self.span(p);
        let whole = &self.text[(port_start - self.offset).min(self.text.len())
            ..(span.end - self.offset).min(self.text.len())];
        let help = match whole.split_once('@') {
            Some((base, pos)) => {
                let (minus, pos) = match pos.strip_prefix('-') {
                    Some(rest) => ("-", rest),
                    None => ("", pos),
                };
                format!("put a computed position in parentheses: `{base}@{minus}({pos})`")
            }
            None => "put a computed position in parentheses, e.g. `AB@(L/4)`".to_string(),
        };
        self.errors.push(SyntaxError::PortPosition { span, help });
    }

    fn port_at(&mut self, p: P) -> Option<PortAccess> {
        let mut negative = false;
        let mut position = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::port_minus => negative = true,
                Rule::port_paren => position = Some(self.expr(q.into_inner().next()?)?),
                Rule::quantity => position = Some(self.quantity(q)?),
                Rule::name => {
                    let id = self.ident(&q);
                    position = Some(Expr {
                        span: id.span,
                        kind: ExprKind::Name(id),
                    })
                }
                _ => {}
            }
        }
        Some(PortAccess::At {
            position: Box::new(position?),
            negative,
        })
    }

    /// One condition, or a bracketed list of them (an `ExprKind::List` of conditions).
    fn conditions(&mut self, p: P) -> Option<Expr> {
        let span = self.span(&p);
        let bracketed = p.as_str().starts_with('[');
        let mut items = Vec::new();
        for c in p.into_inner() {
            items.push(self.condition(c)?);
        }
        if !bracketed && items.len() == 1 {
            return items.pop();
        }
        Some(Expr {
            kind: ExprKind::List(items),
            span,
        })
    }

    fn condition(&mut self, p: P) -> Option<Expr> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let path = self.path(it.next()?)?;
        let compare = match it.next()?.as_str() {
            "<=" => Compare::AtMost,
            ">=" => Compare::AtLeast,
            "<" => Compare::Below,
            ">" => Compare::Above,
            _ => Compare::Equal,
        };
        let value = self.expr(it.next()?)?;
        let range = match it.next() {
            None => None,
            Some(f) => {
                let fspan = self.span(&f);
                let mut fi = f.into_inner();
                fi.next()?; // `for`
                let name = self.ident(&fi.next()?);
                fi.next()?; // `in`
                let over = fi.next()?;
                let values = if over.as_rule() == Rule::for_range {
                    let mut r = over.into_inner();
                    let from = self.expr(r.next()?)?;
                    let to = self.expr(r.next()?)?;
                    ForValues::Range {
                        from: Box::new(from),
                        to: Box::new(to),
                    }
                } else {
                    let mut items = Vec::new();
                    for e in over.into_inner() {
                        items.push(self.expr(e)?);
                    }
                    ForValues::List { items }
                };
                Some(ForClause {
                    name,
                    values,
                    span: fspan,
                })
            }
        };
        Some(Expr {
            kind: ExprKind::Condition(Box::new(Condition {
                path,
                compare,
                value,
                range,
            })),
            span,
        })
    }

    fn path(&mut self, p: P) -> Option<Path> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let root = self.ident(&it.next()?);
        let mut segments = Vec::new();
        for s in it {
            let inner = s.clone().into_inner().next()?;
            let ispan = self.span(&inner);
            let field = s.as_rule() == Rule::path_field;
            let seg = match inner.as_rule() {
                Rule::integer => {
                    let n: u32 = match inner.as_str().parse() {
                        Ok(n) => n,
                        Err(_) => {
                            self.errors.push(SyntaxError::BadNumber { span: ispan });
                            return None;
                        }
                    };
                    if field {
                        PathSegment::Number(n, ispan)
                    } else {
                        PathSegment::IndexNumber(n, ispan)
                    }
                }
                Rule::index_port => {
                    let text = inner.as_str().to_string();
                    PathSegment::IndexPort(self.index_port(inner, ispan)?, text)
                }
                Rule::index_quantity => {
                    let mut parts = inner.into_inner();
                    let number = parts.next()?;
                    let unit = parts.next()?;
                    let value: f64 = match number.as_str().parse() {
                        Ok(v) if f64::is_finite(v) => v,
                        _ => {
                            self.errors.push(SyntaxError::BadNumber { span: ispan });
                            return None;
                        }
                    };
                    PathSegment::IndexQuantity(value, unit.as_str().to_string(), ispan)
                }
                Rule::string => {
                    let text = unescape(inner.into_inner().next()?.as_str());
                    if field {
                        PathSegment::Label(text, ispan)
                    } else {
                        PathSegment::IndexLabel(text, ispan)
                    }
                }
                _ => {
                    let id = self.ident(&inner);
                    if field {
                        PathSegment::Field(id)
                    } else {
                        PathSegment::IndexName(id)
                    }
                }
            };
            segments.push(seg);
        }
        Some(Path {
            root,
            segments,
            span,
        })
    }

    fn quantity(&mut self, p: P) -> Option<Expr> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let num = it.next()?;
        let text = num.as_str().to_string();
        let value: f64 = match text.parse() {
            Ok(v) if f64::is_finite(v) => v,
            _ => {
                self.errors.push(SyntaxError::BadNumber {
                    span: self.span(&num),
                });
                return None;
            }
        };
        let unit = it.next().map(|u| self.ident(&u));
        Some(Expr {
            kind: ExprKind::Number { value, text, unit },
            span,
        })
    }

    /// Operator precedence over the flat `prefix* primary postfix* (infix ...)*` sequence:
    /// `^` (right) binds tighter than unary minus, which binds tighter than `* /`, then `+ -`.
    /// So `-x^2` is `-(x^2)` and `2^-1` is `2^(-1)`.
    fn expr(&mut self, p: P) -> Option<Expr> {
        let span = self.span(&p);
        // Operand: (prefix count, primary with postfixes).
        let mut operands: Vec<(Vec<Span>, Expr)> = Vec::new();
        let mut ops: Vec<(BinaryOp, Span)> = Vec::new();
        let mut prefixes: Vec<Span> = Vec::new();
        let mut current: Option<Expr> = None;
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::neg => prefixes.push(self.span(&q)),
                Rule::pos => {}
                Rule::add | Rule::sub | Rule::mul | Rule::div | Rule::pow => {
                    let op = match q.as_rule() {
                        Rule::add => BinaryOp::Add,
                        Rule::sub => BinaryOp::Sub,
                        Rule::mul => BinaryOp::Mul,
                        Rule::div => BinaryOp::Div,
                        _ => BinaryOp::Pow,
                    };
                    operands.push((std::mem::take(&mut prefixes), current.take()?));
                    ops.push((op, self.span(&q)));
                }
                Rule::field => {
                    let base = current.take()?;
                    let f = self.ident(&q.into_inner().next()?);
                    let s = base.span.join(f.span);
                    current = Some(Expr {
                        kind: ExprKind::Field {
                            base: Box::new(base),
                            field: f,
                        },
                        span: s,
                    });
                }
                Rule::index => {
                    let base = current.take()?;
                    let ispan = self.span(&q);
                    let index = self.expr(q.into_inner().next()?)?;
                    let s = base.span.join(ispan);
                    current = Some(Expr {
                        kind: ExprKind::Index {
                            base: Box::new(base),
                            index: Box::new(index),
                        },
                        span: s,
                    });
                }
                _ => current = Some(self.primary(q)?),
            }
        }
        operands.push((prefixes, current?));
        // A flat chain (`1 g + 1 g + ...`) is long, not deep; its length has a limit of its
        // own, since the tree it becomes (and every walk over it) is as deep as it is long.
        if operands.len() > MAX_EXPR_TERMS {
            self.errors.push(SyntaxError::ExprTooLong {
                span,
                limit: MAX_EXPR_TERMS,
            });
            return None;
        }
        if operands.iter().any(|(p, _)| p.len() > MAX_EXPR_DEPTH) {
            self.errors.push(SyntaxError::ExprTooDeep {
                span,
                limit: MAX_EXPR_DEPTH,
            });
            return None;
        }
        // A number right after `^` never takes a unit.
        for (i, (op, _)) in ops.iter().enumerate() {
            if *op == BinaryOp::Pow {
                if let ExprKind::Number {
                    unit: Some(u),
                    text,
                    ..
                } = &operands[i + 1].1.kind
                {
                    self.errors.push(SyntaxError::UnitAfterPower {
                        span: u.span,
                        unit: u.text.clone(),
                        help: format!(
                            "an exponent is a plain number; to multiply by a unit write `^{text} * 1 {}`",
                            u.text
                        ),
                    });
                    return None;
                }
            }
        }
        let out = climb(operands, ops);
        let (nesting, tree) = depth(&out);
        if nesting > MAX_EXPR_DEPTH {
            self.errors.push(SyntaxError::ExprTooDeep {
                span,
                limit: MAX_EXPR_DEPTH,
            });
            return None;
        }
        // Chains inside chains (through brackets and calls) make a tree deeper than any one
        // of them: that depth is what evaluation recurses over, so it has the chain's limit.
        if tree > MAX_EXPR_TERMS {
            self.errors.push(SyntaxError::ExprTooLong {
                span,
                limit: MAX_EXPR_TERMS,
            });
            return None;
        }
        Some(Expr { span, ..out })
    }

    fn primary(&mut self, q: P) -> Option<Expr> {
        let span = self.span(&q);
        Some(match q.as_rule() {
            Rule::quantity => self.quantity(q)?,
            Rule::name => {
                let id = self.ident(&q);
                Expr {
                    kind: ExprKind::Name(id),
                    span,
                }
            }
            Rule::time_var => Expr {
                kind: ExprKind::Time,
                span,
            },
            Rule::string => Expr {
                kind: ExprKind::Str(unescape(q.into_inner().next()?.as_str())),
                span,
            },
            Rule::paren => {
                let inner = self.expr(q.into_inner().next()?)?;
                Expr {
                    kind: inner.kind,
                    span,
                }
            }
            Rule::list => {
                let mut items = Vec::new();
                for e in q.into_inner() {
                    items.push(self.expr(e)?);
                }
                Expr {
                    kind: ExprKind::List(items),
                    span,
                }
            }
            Rule::call => {
                let mut it = q.into_inner();
                let function = self.ident(&it.next()?);
                let mut args = Vec::new();
                for a in it {
                    let mut ai = a.into_inner();
                    let first = ai.next()?;
                    if first.as_rule() == Rule::arg_name {
                        let name = self.ident(&first);
                        let value = self.expr(ai.next()?)?;
                        args.push(Arg {
                            name: Some(name),
                            value,
                        });
                    } else {
                        args.push(Arg {
                            name: None,
                            value: self.expr(first)?,
                        });
                    }
                }
                Expr {
                    kind: ExprKind::Call { function, args },
                    span,
                }
            }
            Rule::port_expr => {
                let mut it = q.into_inner();
                let base = PortBase::Named(self.ident(&it.next()?));
                let access = self.port_at(it.next()?)?;
                if let Some(t) = it.next() {
                    self.port_trailing(&t, span.start);
                    return None;
                }
                Expr {
                    kind: ExprKind::Port(Port { base, access, span }),
                    span,
                }
            }
            _ => return None,
        })
    }
}

fn prec(op: BinaryOp) -> (u8, bool) {
    // (binding power, right associative)
    match op {
        BinaryOp::Add | BinaryOp::Sub => (1, false),
        BinaryOp::Mul | BinaryOp::Div => (2, false),
        BinaryOp::Pow => (4, true),
    }
}

/// Unary minus sits between `* /` and `^`.
const NEG_POWER: u8 = 3;

fn climb(operands: Vec<(Vec<Span>, Expr)>, ops: Vec<(BinaryOp, Span)>) -> Expr {
    // Shunting-yard with prefix operators attached to their operand: an operand's minus
    // signs apply after every `^` to its right has been applied.
    let mut out: Vec<Expr> = Vec::new();
    let mut stack: Vec<StackOp> = Vec::new();
    let operands = operands.into_iter();
    let mut ops = ops.into_iter();
    for (prefixes, e) in operands {
        for p in prefixes {
            stack.push(StackOp::Neg(p));
        }
        out.push(e);
        let Some((op, _)) = ops.next() else { break };
        let (bp, right) = prec(op);
        while let Some(top) = stack.last() {
            let top_bp = match top {
                StackOp::Bin(o) => prec(*o).0,
                StackOp::Neg(_) => NEG_POWER,
            };
            if top_bp > bp || (top_bp == bp && !right) {
                apply(&mut out, stack.pop());
            } else {
                break;
            }
        }
        stack.push(StackOp::Bin(op));
    }
    while let Some(top) = stack.pop() {
        apply(&mut out, Some(top));
    }
    out.pop().unwrap_or(Expr {
        kind: ExprKind::Number {
            value: 0.0,
            text: "0".into(),
            unit: None,
        },
        span: Span::default(),
    })
}

enum StackOp {
    Bin(BinaryOp),
    Neg(Span),
}

fn apply(out: &mut Vec<Expr>, op: Option<StackOp>) {
    match op {
        Some(StackOp::Bin(op)) => {
            let (Some(rhs), Some(lhs)) = (out.pop(), out.pop()) else {
                return;
            };
            let span = lhs.span.join(rhs.span);
            out.push(Expr {
                kind: ExprKind::Binary {
                    op,
                    lhs: Box::new(lhs),
                    rhs: Box::new(rhs),
                },
                span,
            });
        }
        Some(StackOp::Neg(s)) => {
            let Some(e) = out.pop() else { return };
            let span = s.join(e.span);
            out.push(Expr {
                kind: ExprKind::Neg(Box::new(e)),
                span,
            });
        }
        None => {}
    }
}

/// How deeply an expression nests: each operand, argument, index or sign is a level, but a
/// chain of operators of one precedence (`a + b - c + d`) is one level however long.
fn depth(e: &Expr) -> (usize, usize) {
    // Iterative, so a pathological tree cannot overflow here either.
    let mut max = 0;
    let mut tree = 0;
    let mut todo = vec![(e, 1usize, 1usize)];
    while let Some((e, d, t)) = todo.pop() {
        max = max.max(d);
        tree = tree.max(t);
        match &e.kind {
            ExprKind::Neg(a) => todo.push((a, d + 1, t + 1)),
            ExprKind::Binary { op, lhs, rhs } => {
                let level = |c: &Expr| match &c.kind {
                    ExprKind::Binary { op: o, .. } if prec(*o).0 == prec(*op).0 => d,
                    _ => d + 1,
                };
                todo.push((lhs, level(lhs), t + 1));
                todo.push((rhs, level(rhs), t + 1));
            }
            ExprKind::Call { args, .. } => {
                for a in args {
                    todo.push((&a.value, d + 1, t + 1));
                }
            }
            ExprKind::Field { base, .. } => todo.push((base, d + 1, t + 1)),
            ExprKind::Index { base, index } => {
                todo.push((base, d + 1, t + 1));
                todo.push((index, d + 1, t + 1));
            }
            ExprKind::List(items) => {
                for i in items {
                    todo.push((i, d + 1, t + 1));
                }
            }
            _ => {}
        }
    }
    (max, tree)
}

fn unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\\' {
            if let Some(n) = chars.next() {
                out.push(n);
            }
        } else {
            out.push(c);
        }
    }
    out
}

// ------------------------------------------------------------------ pest errors, translated

fn describe(rule: Rule) -> Option<&'static str> {
    use Rule::*;
    Some(match rule {
        expr | primary | quantity | number | call | paren | list | string | port_expr
        | time_var | neg | pos => "an expression",
        add | sub | mul | div | pow => "an operator",
        name | ident | kind => "a name",
        unit => "a unit",
        port | port_base => "a port (`ground`, a name, `AB.x` or `AB@position`)",
        port_at => "a position after `@` (a number with its unit, a name, or `( )`)",
        path => "a result path such as `modes.frequency[1]`",
        block => "`{`",
        pair | arg_name => "`KEY = VALUE`",
        between_conn => "`between`",
        on_conn => "`on`",
        on_range => "`from D1 to D2`",
        kw_from => "`from`",
        kw_to => "`to`",
        at_conn => "`at`",
        kw_model => "`model`",
        kw_let => "`let`",
        kw_and => "`and`",
        kw_along => "`along`",
        kw_within => "`within`",
        EOI => "the end of the statement",
        integer => "a whole number",
        _ => return None,
    })
}

fn translate(e: &pest::error::Error<Rule>, text: &str, offset: usize) -> SyntaxError {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<String> = Vec::new();
    let mut push = |s: String| {
        if !expected.contains(&s) {
            expected.push(s);
        }
    };
    if let pest::error::ErrorVariant::ParsingError { positives, .. } = &e.variant {
        for r in positives {
            if let Some(d) = describe(*r) {
                push(d.to_string());
            }
        }
    }
    if let Some(attempts) = e.parse_attempts() {
        for t in attempts.expected_tokens() {
            // Literal tokens print as themselves; character ranges and built-ins do not help.
            let token = t.to_string();
            if token.trim().is_empty()
                || token.contains("..")
                || token == "BUILTIN_RULE"
                || token == "_"
            {
                continue;
            }
            push(format!("`{token}`"));
        }
    }
    // Tokens that only start an expression say nothing beyond "an expression".
    if expected.iter().any(|e| e == "an expression") {
        expected.retain(|e| {
            !matches!(
                e.as_str(),
                "`\"`" | "`(`" | "`[`" | "`+`" | "`-`" | "`t`" | "a name"
            )
        });
    }
    if expected.iter().any(|e| e == "an operator") {
        expected.retain(|e| !matches!(e.as_str(), "`*`" | "`/`" | "`^`" | "`+`" | "`-`" | "`%`"));
    }
    let at_statement_start = text[..pos.min(text.len())].trim().is_empty();
    if at_statement_start || expected.is_empty() {
        expected.retain(|s| s != "a name");
        if at_statement_start {
            expected = vec!["a statement (`let`, `analysis`, an element kind, ...)".into()];
        }
    }
    // Keep the message short: the first few alternatives.
    expected.truncate(4);
    let expected = match expected.len() {
        0 => "something else here".to_string(),
        1 => expected.remove(0),
        _ => {
            let last = expected.pop().unwrap_or_default();
            format!("{} or {}", expected.join(", "), last)
        }
    };
    let rest = &text[pos.min(text.len())..];
    let (found, len) = token_at(rest);
    let mut help = None;
    let before = &text[..pos.min(text.len())];
    if rest.starts_with('.')
        && rest[1..].starts_with(|c: char| c.is_ascii_digit())
        && !before.ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
    {
        let digits: String = rest[1..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        help = Some(format!(
            "a number needs a digit before its point: write `0.{digits}`"
        ));
    }
    let trimmed = before.trim_end();
    if trimmed.ends_with('.')
        && trimmed[..trimmed.len() - 1].ends_with(|c: char| c.is_ascii_digit())
    {
        // `5. kg`: the point was read as a property access; point at the number.
        let num_start = trimmed[..trimmed.len() - 1]
            .rfind(|c: char| !(c.is_ascii_digit() || c == '.'))
            .map_or(0, |i| i + 1);
        let number = &trimmed[num_start..trimmed.len() - 1];
        return SyntaxError::Unexpected {
            span: Span::new(offset + num_start, offset + trimmed.len()),
            found: format!("`{number}.`"),
            expected: "a digit after the point".into(),
            help: Some(format!(
                "a number needs digits after its point: write `{number}.0` or `{number}`"
            )),
        };
    }
    if rest.starts_with('_') && text[..pos].ends_with(|c: char| c.is_ascii_digit()) {
        help = Some("numbers have no `_` separators".into());
    }
    let word = found.trim_matches('`');
    if RESERVED.contains(&word) && (expected.contains("a name") || expected.contains("a port")) {
        help = Some(format!(
            "`{word}` is a reserved word and cannot name things; choose another name"
        ));
    }
    // `5000 N*heaviside(...)`: the unit run swallowed a function name.
    if rest.starts_with('(') {
        let run: String = before
            .chars()
            .rev()
            .take_while(|c| c.is_ascii_alphanumeric() || matches!(c, '*' | '/' | '^' | '%'))
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        if let Some(cut) = run.rfind(['*', '/']) {
            let (unit, func) = (&run[..cut], &run[cut + 1..]);
            if !unit.is_empty()
                && !func.is_empty()
                && unit.starts_with(|c: char| c.is_ascii_alphabetic() || c == '%')
            {
                let op = &run[cut..cut + 1];
                help = Some(format!("a unit is one run without spaces, so `{run}` reads as a unit: write `{unit} {op} {func}(...)` with spaces"));
            }
        }
    }
    if let Some(inner) = rest.strip_prefix('{') {
        // `{ key = ... }` at the start of a statement is a block put on the next line; `{{{{`
        // or `{}` there is no block at all, and the help about the line would mislead.
        let key_follows = inner
            .trim_start()
            .starts_with(|c: char| c.is_ascii_alphabetic() || c == '_');
        help = Some(if pos == 0 && !key_follows {
            "a statement starts with a word (`let`, `mass`, `analysis`, ...); a `{ }` block holds the keys of the statement it ends".into()
        } else {
            "a `{` block opens on its statement's own line, after the statement".into()
        });
    }
    SyntaxError::Unexpected {
        span: Span::new(offset + pos, offset + pos + len),
        found,
        expected,
        help,
    }
}

fn token_at(rest: &str) -> (String, usize) {
    let Some(c) = rest.chars().next() else {
        return ("end of statement".into(), 0);
    };
    if c == '\n' {
        return ("end of line".into(), 1);
    }
    let word: String = rest
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_' || *c == '.')
        .collect();
    if !word.is_empty() {
        let w = word.trim_end_matches('.').to_string();
        let n = w.len().max(1);
        return (format!("`{w}`"), n);
    }
    (format!("`{c}`"), c.len_utf8())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok(src: &str) -> File {
        let p = parse(src);
        assert!(p.errors.is_empty(), "{src}: {:?}", p.errors);
        p.file
    }

    fn expr(src: &str) -> String {
        let f = ok(&format!("let x = {src}"));
        match &f.statements[0].kind {
            StatementKind::Let { value, .. } => show(value),
            _ => unreachable!(),
        }
    }

    fn show(e: &Expr) -> String {
        match &e.kind {
            ExprKind::Number { text, unit, .. } => match unit {
                Some(u) => format!("{text}[{}]", u.text),
                None => text.clone(),
            },
            ExprKind::Name(n) => n.text.clone(),
            ExprKind::Time => "t".into(),
            ExprKind::Neg(a) => format!("(-{})", show(a)),
            ExprKind::Binary { op, lhs, rhs } => {
                format!("({} {} {})", show(lhs), op.symbol(), show(rhs))
            }
            ExprKind::Call { function, args } => format!(
                "{}({})",
                function.text,
                args.iter()
                    .map(|a| match &a.name {
                        Some(n) => format!("{}={}", n.text, show(&a.value)),
                        None => show(&a.value),
                    })
                    .collect::<Vec<_>>()
                    .join(",")
            ),
            ExprKind::Field { base, field } => format!("{}.{}", show(base), field.text),
            ExprKind::Port(p) => match &p.access {
                PortAccess::At { position, negative } => {
                    format!("@{}{}", if *negative { "-" } else { "" }, show(position))
                }
                _ => "port".into(),
            },
            _ => "?".into(),
        }
    }

    #[test]
    fn units_bind_to_their_number() {
        assert_eq!(expr("2 kN/m"), "2[kN/m]");
        assert_eq!(expr("2 N * m"), "(2[N] * m)");
        assert_eq!(expr("100 kg * g"), "(100[kg] * g)");
        assert_eq!(expr("1/(50 Hz)"), "(1 / 50[Hz])");
        assert_eq!(expr("1/2 m"), "(1 / 2[m])");
        assert_eq!(expr("20mm"), "20[mm]");
        assert_eq!(expr("1.5e-5 m^4"), "1.5e-5[m^4]");
        assert_eq!(expr("9.81 m/s^2"), "9.81[m/s^2]");
        assert_eq!(expr("20mm*k"), "20[mm*k]");
    }

    #[test]
    fn precedence() {
        assert_eq!(expr("-x^2"), "(-(x ^ 2))");
        assert_eq!(expr("2^-1"), "(2 ^ (-1))");
        assert_eq!(expr("a - b - c"), "((a - b) - c)");
        assert_eq!(expr("a^b^c"), "(a ^ (b ^ c))");
        assert_eq!(
            expr("G * pi * d^4 / 32 / 1.2 m"),
            "((((G * pi) * (d ^ 4)) / 32) / 1.2[m])"
        );
        assert_eq!(expr("-a*b"), "((-a) * b)");
    }

    #[test]
    fn calls_with_reserved_argument_names() {
        assert_eq!(
            expr("impulse(magnitude = 2 N*s, at = 0.1 s)"),
            "impulse(magnitude=2[N*s],at=0.1[s])"
        );
    }

    #[test]
    fn reserved_words_end_a_unit() {
        let f = ok("spring k1 = 3 between ground and m1");
        assert!(
            matches!(&f.statements[0].kind, StatementKind::Element(e) if e.connection.is_some())
        );
        ok("expect modes.frequency[1] = 35.25 rad/s within 0.1 %");
        ok("expect x.value = 3 within 1 %");
    }

    #[test]
    fn ports() {
        ok("spring kA = 2 kN/m between ground and AB@0 m");
        ok("spring kA = 2 kN/m between AB@-0.1 m and AB@(L/4)");
        ok("mass m = 2 kg at AB@a");
        ok("constrain p = P@0.2 m");
        ok("constrain J2 = -J1/3");
        let p = parse("spring k = 1 N/m between ground and AB@L/4");
        assert!(
            matches!(p.errors[0], SyntaxError::PortPosition { .. }),
            "{:?}",
            p.errors
        );
    }

    #[test]
    fn blocks_on_several_lines() {
        let f = ok("bar AB {\n  mass = 10 kg,\n  length = 2 m\n  pivot = 0.5 m,\n}");
        match &f.statements[0].kind {
            StatementKind::Element(e) => assert_eq!(e.block.pairs.len(), 3),
            _ => unreachable!(),
        }
        ok("friction f { mu = 0.1 } between ground and m");
    }

    #[test]
    fn several_errors_in_one_run() {
        let p = parse("let a = \nlet b = 2 +\nmas m = 1 kg\n");
        assert_eq!(p.errors.len(), 3, "{:?}", p.errors);
        assert!(
            matches!(&p.errors[2], SyntaxError::UnknownKind { help: Some(h), .. } if h.contains("mass"))
        );
    }

    #[test]
    fn numbers_are_strict() {
        assert!(!parse("let a = .5").errors.is_empty());
        assert!(!parse("let a = 5.").errors.is_empty());
        assert!(!parse("let a = 1_000").errors.is_empty());
    }

    #[test]
    fn deep_prefix_chains_are_refused() {
        let src = format!("let a = {}1", "-".repeat(10_000));
        assert!(matches!(
            parse(&src).errors[0],
            SyntaxError::ExprTooDeep { .. }
        ));
        // A flat chain is long, not deep: refused for its length past the limit only.
        let src = format!("let a = 1{}", "+1".repeat(10_000));
        assert!(matches!(
            parse(&src).errors[0],
            SyntaxError::ExprTooLong { .. }
        ));
        assert!(parse(&format!("let a = 1{}", "+1".repeat(500)))
            .errors
            .is_empty());
    }
}
