//! `expect PATH = EXPR [within TOL]`: walk a result path and compare.

use crate::analysis::error::AnalysisError;
use crate::analysis::results::Node;
use crate::analysis::Run;
use crate::eval::{AnalysisKind, ElementDef, ExpectDef, Program, Tolerance, Value};
use crate::suggest::closest;
use crate::syntax::{Path, PathSegment, Span};
use crate::units::{format_quantity, format_sig, Dim, Quantity};
use serde::Serialize;

#[derive(Clone, Debug, Serialize)]
pub struct ExpectOutcome {
    pub path: String,
    pub actual: f64,
    pub expected: f64,
    /// Unit of actual and expected (SI).
    pub unit: String,
    pub tolerance: String,
    pub passed: bool,
    #[serde(skip)]
    pub span: Span,
    #[serde(skip)]
    pub dim: Dim,
    /// A text result: (actual, expected).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub text: Option<(String, String)>,
}

impl ExpectOutcome {
    /// The actual value as a report shows it: a quantity, or a text in quotes.
    pub fn actual_shown(&self) -> String {
        match &self.text {
            Some((a, _)) => format!("\"{a}\""),
            None => format_quantity(Quantity::new(self.actual, self.dim)),
        }
    }
    pub fn expected_shown(&self) -> String {
        match &self.text {
            Some((_, e)) => format!("\"{e}\""),
            None => format_quantity(Quantity::new(self.expected, self.dim)),
        }
    }
    /// ` within 1 %`, or nothing for a text (compared exactly).
    pub fn within_shown(&self) -> String {
        match &self.text {
            Some(_) => String::new(),
            None => format!(" within {}", self.tolerance),
        }
    }
}

/// `0.1000` -> `0.1`: a tolerance reads as the user wrote it.
fn trim(s: String) -> String {
    if s.contains('e') || !s.contains('.') {
        return s;
    }
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

pub fn path_text(e: &ExpectDef) -> String {
    e.path.text()
}

fn path_err(span: Span, message: String, label: &str, help: Option<String>) -> AnalysisError {
    AnalysisError::ExpectPath {
        span,
        message,
        label: label.into(),
        help,
    }
}

/// The value an expect's path names.
/// The value a result path names, in `runs` (the analyses of `program` that ran), or a
/// parameter's or an element's value: the walk every `expect` and every design
/// requirement takes.
pub fn resolve_path(
    program: &Program,
    runs: &[Run],
    path: &Path,
) -> Result<(f64, Dim), AnalysisError> {
    match resolve_any(program, runs, path)? {
        Resolved::Number(v, d) => Ok((v, d)),
        Resolved::Text(t) => Err(path_err(
            path.span,
            format!("this result is `{t}`, not a number"),
            "no value",
            Some(format!("compare it with a text: `= \"{t}\"`")),
        )),
    }
}

/// What a path names: a number with its unit, or a text (an equilibrium's type).
pub enum Resolved {
    Number(f64, Dim),
    Text(String),
}

pub fn resolve_any(
    program: &Program,
    runs: &[Run],
    path: &Path,
) -> Result<Resolved, AnalysisError> {
    let root = &path.root;
    let mut segs = path.segments.iter().peekable();
    if let Some(kind) = super::registry::find(&root.text).map(|a| AnalysisKind::new(a.word())) {
        let of_kind: Vec<&crate::eval::AnalysisDef> =
            program.analyses.iter().filter(|a| a.kind == kind).collect();
        if of_kind.is_empty() {
            return Err(path_err(
                root.span,
                format!("the file has no `analysis {}`", root.text),
                "no such analysis",
                Some(format!("add `analysis {}`", root.text)),
            ));
        }
        let chosen = match segs.peek() {
            Some(PathSegment::Number(n, span)) => {
                let span = *span;
                let n = *n as usize;
                segs.next();
                of_kind
                    .iter()
                    .find(|a| a.number == n)
                    .copied()
                    .ok_or_else(|| {
                        path_err(
                            span,
                            format!("there is no `{}` analysis number {n}", root.text),
                            "out of range",
                            Some(format!("the file has {} of them", of_kind.len())),
                        )
                    })?
            }
            Some(PathSegment::Label(l, span)) => {
                let span = *span;
                let l = l.clone();
                segs.next();
                of_kind
                    .iter()
                    .find(|a| a.label.as_deref() == Some(l.as_str()))
                    .copied()
                    .ok_or_else(|| {
                        path_err(
                            span,
                            format!("no `{}` analysis is labelled \"{l}\"", root.text),
                            "unknown label",
                            None,
                        )
                    })?
            }
            _ if of_kind.len() > 1 => {
                return Err(path_err(
                    root.span,
                    format!("the file has {} `{}` analyses", of_kind.len(), root.text),
                    "which one?",
                    Some(format!(
                        "write `{0}.1.…` (by number) or `{0}.\"label\".…`",
                        root.text
                    )),
                ))
            }
            _ => of_kind[0],
        };
        let Some(run) = runs.iter().find(|r| r.def.span == chosen.span) else {
            return Err(path_err(
                root.span,
                format!("`analysis {}` has no result (it failed)", root.text),
                "no result",
                None,
            ));
        };
        let Some(PathSegment::Field(q)) = segs.next() else {
            return Err(path_err(
                path.span,
                "a result path names a quantity".into(),
                "after the analysis",
                Some(format!(
                    "e.g. `{}.{}`",
                    root.text,
                    run.quantities.names().first().unwrap_or(&"frequency")
                )),
            ));
        };
        let Some(node) = run.quantities.get(&q.text) else {
            let names = run.quantities.names();
            return Err(path_err(
                q.span,
                format!("`{}` reports no `{}`", run.title, q.text),
                "unknown quantity",
                closest(&q.text, &names)
                    .map(|s| format!("did you mean `{s}`?"))
                    .or_else(|| Some(format!("it reports {}", names.join(", ")))),
            ));
        };
        let mut at = At::Node(node);
        for seg in segs {
            at = match at {
                At::Node(Node::Solutions { values, dim }) => {
                    let i = pick(seg, values.len(), None, path)?;
                    At::Value(values[i], *dim)
                }
                At::Node(Node::Curve(c)) => {
                    let x = curve_index(seg, c, path)?;
                    At::Picked(c.values_at(x), c.dim)
                }
                At::Picked(values, dim) => {
                    let i = pick(seg, values.len(), None, path)?;
                    At::Value(values[i], dim)
                }
                At::Node(Node::List { items, labels }) => {
                    let i = pick(seg, items.len(), labels.as_deref(), path)?;
                    match items.get(i) {
                        Some(n) => At::Node(n),
                        None => At::Value(f64::NAN, Dim::NONE),
                    }
                }
                At::Node(Node::Matrix {
                    rows,
                    cols,
                    values,
                    dim,
                }) => {
                    // A matrix's rows are numbered (modes), its columns named.
                    let i = pick(seg, *rows, None, path)?;
                    At::Row {
                        cols,
                        values: values
                            .get(i * cols.len()..(i + 1) * cols.len())
                            .unwrap_or(&[]),
                        dim: *dim,
                    }
                }
                At::Row { cols, values, dim } => {
                    let j = pick(seg, cols.len(), Some(cols), path)?;
                    At::Value(values.get(j).copied().unwrap_or(f64::NAN), dim)
                }
                At::Node(Node::Value { .. } | Node::Text(_)) | At::Value(..) => {
                    let span = seg_span(seg).unwrap_or(path.span);
                    return Err(path_err(
                        span,
                        "this quantity takes no more indices".into(),
                        "one index too many",
                        None,
                    ));
                }
            };
        }
        let needs_index = |n: usize| {
            Err(path_err(
                path.span,
                format!("this names a list of {n}; add an index"),
                "needs an index",
                Some("e.g. `[1]` or `[m1]`".into()),
            ))
        };
        return match at {
            At::Node(Node::Value { value, dim }) => Ok(Resolved::Number(*value, *dim)),
            At::Value(value, dim) => Ok(Resolved::Number(value, dim)),
            At::Node(Node::Solutions { values, dim }) => match values.first() {
                Some(v) => Ok(Resolved::Number(*v, *dim)),
                None => Err(path_err(
                    path.span,
                    "there is no solution to read".into(),
                    "none found",
                    None,
                )),
            },
            At::Picked(values, dim) => match values.first() {
                Some(v) => Ok(Resolved::Number(*v, dim)),
                None => Err(path_err(
                    path.span,
                    "the curve has no stable point there".into(),
                    "none at this value",
                    Some("the curve's stable branches do not pass this value: see the report's table".into()),
                )),
            },
            At::Node(Node::Curve(c)) => Err(path_err(
                path.span,
                format!("this names a curve of {} points; index it by a value", c.x.len()),
                "needs a value",
                Some(format!("e.g. `[{} {}]`", crate::units::format_sig(c.x.get(c.x.len() / 2).copied().unwrap_or(1.0), 4), crate::units::unit_string(c.x_dim))),
            )),
            At::Node(Node::Text(t)) => Ok(Resolved::Text(t.clone())),
            At::Node(Node::List { items, .. }) => needs_index(items.len()),
            At::Node(Node::Matrix { rows, .. }) => needs_index(*rows),
            At::Row { cols, .. } => needs_index(cols.len()),
        };
    }
    // A parameter, or an element's property.
    if let Some(v) = program.parameter(&root.text) {
        if !path.segments.is_empty() {
            return Err(path_err(
                path.span,
                format!("`{}` is a parameter: it has no fields", root.text),
                "here",
                None,
            ));
        }
        return value_of(v, root.span).map(|(v, d)| Resolved::Number(v, d));
    }
    if let Some(el) = program.elements.iter().find(|x| x.name.text == root.text) {
        let Some(PathSegment::Field(f)) = path.segments.first() else {
            return Err(path_err(
                root.span,
                format!("`{}` is an element", root.text),
                "here",
                Some(format!("write `{}.value`", root.text)),
            ));
        };
        return element_field(el, &f.text, f.span).map(|(v, d)| Resolved::Number(v, d));
    }
    let mut names: Vec<&str> = super::registry::ANALYSES.iter().map(|a| a.word()).collect();
    names.extend(program.parameters.iter().map(|(n, _)| n.text.as_str()));
    names.extend(program.elements.iter().map(|x| x.name.text.as_str()));
    Err(path_err(
        root.span,
        format!("`{}` is not an analysis, parameter or element", root.text),
        "unknown",
        closest(&root.text, &names).map(|s| format!("did you mean `{s}`?")),
    ))
}

/// Where a walk along a result path stands: a node, a row of a `Node::Matrix` (which has
/// no node of its own), or one of its entries.
enum At<'a> {
    Node(&'a Node),
    Row {
        cols: &'a [String],
        values: &'a [f64],
        dim: Dim,
    },
    Value(f64, Dim),
    /// The values a curve has at an indexed abscissa, largest first.
    Picked(Vec<f64>, Dim),
}

/// The 0-based position an index segment names in a list of `len` items, labelled or not.
fn pick(
    seg: &PathSegment,
    len: usize,
    labels: Option<&[String]>,
    path: &Path,
) -> Result<usize, AnalysisError> {
    match seg {
        PathSegment::IndexNumber(n, span) => {
            let i = *n as usize;
            if i == 0 || i > len {
                return Err(path_err(
                    *span,
                    format!("index {i} is out of range 1..{len}"),
                    "out of range",
                    Some("modes and rows are numbered from 1".into()),
                ));
            }
            Ok(i - 1)
        }
        PathSegment::IndexName(id) => {
            let Some(labels) = labels else {
                return Err(path_err(
                    id.span,
                    "this list is indexed by number".into(),
                    "not a number",
                    Some("e.g. `[1]`".into()),
                ));
            };
            match labels.iter().position(|l| *l == id.text) {
                Some(i) => Ok(i),
                None => Err(path_err(
                    id.span,
                    format!("`{}` is not one of {}", id.text, labels.join(", ")),
                    "unknown name",
                    closest(&id.text, labels).map(|s| format!("did you mean `{s}`?")),
                )),
            }
        }
        other => {
            let span = seg_span(other).unwrap_or(path.span);
            Err(path_err(
                span,
                "an index is a number or a coordinate name".into(),
                "here",
                None,
            ))
        }
    }
}

/// The abscissa a quantity index names on a curve, in SI units of the curve's abscissa.
fn curve_index(
    seg: &PathSegment,
    c: &super::results::Curve,
    path: &Path,
) -> Result<f64, AnalysisError> {
    let want = crate::units::unit_string(c.x_dim);
    let PathSegment::IndexQuantity(v, unit, span) = seg else {
        let span = seg_span(seg).unwrap_or(path.span);
        return Err(path_err(
            span,
            "a curve is indexed by a value on it".into(),
            "not a value",
            Some(format!("e.g. `[1.5 {want}]`")),
        ));
    };
    let q = crate::units::parse_unit(unit).map_err(|_| {
        path_err(
            *span,
            format!("`{unit}` is not a unit"),
            "unknown unit",
            None,
        )
    })?;
    // A frequency in Hz or rpm is cycles: the curve's abscissa is in rad/s.
    let q = crate::units::Quantity::new(v * q.value, q.dim).cycles_to_radians();
    if !q.dim.same_ignoring_angles(c.x_dim) {
        return Err(path_err(
            *span,
            format!("this curve is indexed by {want}, not {unit}"),
            "wrong unit",
            Some(format!("e.g. `[1.5 {want}]`")),
        ));
    }
    Ok(q.value)
}

fn seg_span(s: &PathSegment) -> Option<Span> {
    match s {
        PathSegment::Field(f) | PathSegment::IndexName(f) => Some(f.span),
        PathSegment::IndexQuantity(_, _, s) => Some(*s),
        PathSegment::IndexPort(p, _) => Some(p.span),
        PathSegment::Number(_, s)
        | PathSegment::Label(_, s)
        | PathSegment::IndexNumber(_, s)
        | PathSegment::IndexLabel(_, s) => Some(*s),
    }
}

fn value_of(v: &Value, span: Span) -> Result<(f64, Dim), AnalysisError> {
    match v {
        Value::Quantity(q) => Ok((q.value, q.dim)),
        other => Err(path_err(
            span,
            format!("this is {}, not a number", other.describe()),
            "no value",
            None,
        )),
    }
}

fn element_field(el: &ElementDef, field: &str, span: Span) -> Result<(f64, Dim), AnalysisError> {
    if field == "value" {
        if let Some(v) = &el.value {
            return value_of(&v.value, span);
        }
    }
    match el.param(field) {
        Some(v) => value_of(&v.value, span),
        None => Err(path_err(
            span,
            format!("`{}` has no `{field}`", el.name.text),
            "unknown",
            None,
        )),
    }
}

/// Check every `expect`; path and unit problems are errors, a failed comparison an outcome.
pub fn check(program: &Program, runs: &[Run]) -> (Vec<ExpectOutcome>, Vec<AnalysisError>) {
    let mut outcomes = Vec::new();
    let mut errors = Vec::new();
    for e in &program.expects {
        let resolved = match resolve_any(program, runs, &e.path) {
            Ok(x) => x,
            Err(err) => {
                errors.push(err);
                continue;
            }
        };
        // A text result (rule 24) holds on exact equality with the expected text.
        let (actual, dim) = match (resolved, &e.text) {
            (Resolved::Text(actual), Some(expected)) => {
                outcomes.push(ExpectOutcome {
                    path: path_text(e),
                    actual: f64::NAN,
                    expected: f64::NAN,
                    unit: String::new(),
                    tolerance: String::new(),
                    passed: actual == *expected,
                    span: e.span,
                    dim: Dim::NONE,
                    text: Some((actual, expected.clone())),
                });
                continue;
            }
            (Resolved::Text(actual), None) => {
                errors.push(path_err(
                    e.expected.span,
                    format!("this result is the text `{actual}`, not a number"),
                    "a number",
                    Some(format!("write `expect {} = \"{actual}\"`", path_text(e))),
                ));
                continue;
            }
            (Resolved::Number(_, d), Some(_)) => {
                errors.push(path_err(
                    e.expected.span,
                    format!(
                        "this result is a number ({}), not a text",
                        crate::eval::unit_label(d)
                    ),
                    "a text here",
                    None,
                ));
                continue;
            }
            (Resolved::Number(v, d), None) => (v, d),
        };
        // The expected value binds to the result's unit as any slot does.
        let expected = match e.expected.value.bind(dim) {
            Ok(x) => x,
            Err(_) => {
                errors.push(AnalysisError::ExpectUnit {
                    span: e.expected.span,
                    expected: crate::eval::unit_label(dim),
                    found: crate::eval::unit_label(e.expected.value.dim),
                });
                continue;
            }
        };
        let (passed, tol_text) = match &e.tolerance {
            Tolerance::Relative(r) => (
                (actual - expected).abs() <= r * expected.abs() || actual == expected,
                format!("{} %", trim(format_sig(r * 100.0, 4))),
            ),
            Tolerance::Absolute(q) => match q.bind(dim).or_else(|_| {
                if q.dim.is_none() {
                    Ok(q.value)
                } else {
                    Err(())
                }
                .map_err(|_| ())
            }) {
                Ok(t) => (
                    (actual - expected).abs() <= t.abs(),
                    format_quantity(Quantity::new(t.abs(), dim)),
                ),
                Err(_) => {
                    errors.push(AnalysisError::ExpectUnit {
                        span: e.tolerance_span.unwrap_or(e.span),
                        expected: crate::eval::unit_label(dim),
                        found: crate::eval::unit_label(q.dim),
                    });
                    continue;
                }
            },
        };
        let passed = passed && actual.is_finite() == expected.is_finite();
        outcomes.push(ExpectOutcome {
            path: path_text(e),
            actual,
            expected,
            unit: crate::units::unit_string(dim),
            tolerance: tol_text,
            passed,
            span: e.span,
            dim,
            text: None,
        });
    }
    (outcomes, errors)
}
