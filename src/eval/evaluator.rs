//! AST -> Program: names resolved (in any order), units applied and checked, keys checked.
//!
//! `let`s and element keys are evaluated on demand and memoized, which gives forward
//! references for free; a name met again while it is being evaluated is a cycle, reported
//! with its chain.

use super::elements::ElementKind;
use super::error::{EvalError, EvalWarning};
use super::program::*;
use super::signal::{BinaryOpS, Func, PulseShape, Signal, TimeExpr, TypedSignal};
use crate::numerics::hash::FastMap as HashMap;
use crate::suggest::closest;
use crate::syntax::ast::{self, BinaryOp, Expr, ExprKind, Ident, Span, StatementKind};
use crate::units::{format_quantity, parse_unit, unit_string, Dim, Quantity, Ratio, UnitError};
use std::f64::consts::PI;

mod laws;

/// Standard gravity as the textbook uses it; a file may `let g = 9.80665 m/s^2`.
pub const DEFAULT_G: f64 = 9.81;

pub struct EvalOptions<'b> {
    /// Where `table("file.csv")` reads its file: the caller's, cached per session, so the
    /// evaluator touches no disk of its own.
    pub files: &'b dyn Files,
    /// Values that replace the file's `let`s: `--set NAME=EXPR`, a design study's trial.
    pub bindings: &'b [Binding<'b>],
    /// The analysis kinds and the keys of their blocks (`analysis::registry::schemas`).
    pub analyses: Vec<AnalysisSchema>,
}

/// How `table("...")` reads a file: the path as written in the model, the text or why not.
pub trait Files: Sync {
    fn read(&self, path: &str) -> Result<String, String>;
}

/// No files at all: every `table` is an error (a model evaluated without a file system).
pub struct NoFiles;

impl Files for NoFiles {
    fn read(&self, path: &str) -> Result<String, String> {
        Err(format!("no files are readable here (asked for `{path}`)"))
    }
}

/// A value for a `let` of the file, in place of the one written there.
#[derive(Clone, Debug)]
pub enum Binding<'b> {
    /// An expression evaluated in the file's scope (`--set k=2*k0`), parsed on its own;
    /// its spans point into the text the caller shows diagnostics against.
    Expr { name: &'b Ident, value: &'b Expr },
    /// A value already made (a design study's trial stiffness): no text, no parse.
    Value { name: String, value: Value },
}

pub struct Evaluation {
    pub program: Program,
    pub errors: Vec<EvalError>,
    pub warnings: Vec<EvalWarning>,
}

/// Marker: the error has been pushed already.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reported;

type R<T> = Result<T, Reported>;

#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
enum Key {
    Let(usize),
    ElementValue(usize),
    ElementParam(usize, usize),
}

enum State {
    InProgress,
    Done(R<Value>),
}

/// Memoized values: `let`s and element values by index (one per element of a large model,
/// so no hashing), element keys (few) in a map.
#[derive(Default)]
struct Memo {
    lets: Vec<Option<State>>,
    values: Vec<Option<State>>,
    params: HashMap<(usize, usize), State>,
}

impl Memo {
    fn get(&self, key: Key) -> Option<&State> {
        match key {
            Key::Let(i) => self.lets.get(i)?.as_ref(),
            Key::ElementValue(i) => self.values.get(i)?.as_ref(),
            Key::ElementParam(i, j) => self.params.get(&(i, j)),
        }
    }
    fn insert(&mut self, key: Key, state: State) {
        fn slot(v: &mut Vec<Option<State>>, i: usize, state: State) {
            if v.len() <= i {
                v.resize_with(i + 1, || None);
            }
            v[i] = Some(state);
        }
        match key {
            Key::Let(i) => slot(&mut self.lets, i, state),
            Key::ElementValue(i) => slot(&mut self.values, i, state),
            Key::ElementParam(i, j) => {
                self.params.insert((i, j), state);
            }
        }
    }
}

struct LetDef<'a> {
    name: &'a Ident,
    value: &'a Expr,
}

pub struct Evaluator<'a> {
    lets: Vec<LetDef<'a>>,
    let_index: HashMap<&'a str, usize>,
    elements: Vec<&'a ast::Element>,
    element_index: HashMap<&'a str, usize>,
    memo: Memo,
    /// The names being evaluated, outermost first (borrowed: a large model pushes one per
    /// element value).
    chain: Vec<(&'a str, Span)>,
    errors: Vec<EvalError>,
    warnings: Vec<EvalWarning>,
    opts: &'a EvalOptions<'a>,
    /// Unit runs seen so far: a large model writes the same few units thousands of times.
    unit_cache: HashMap<String, Quantity>,
    /// A chain deeper than `limits::MAX_LET_DEPTH` was reported.
    too_deep: bool,
    /// Expressions being evaluated one inside another right now (across `let`s).
    eval_depth: usize,
    /// Inside a `trial` option or a member's `initial`: `x` is the position along the
    /// member (sketch-2 rule 20), a function of x a signal in its one variable, and `t` is
    /// refused.
    x_is_position: bool,
}

const BUILTINS: &[&str] = &["pi", "g"];

pub fn evaluate<'a>(file: &'a ast::File, opts: &'a EvalOptions<'a>) -> Evaluation {
    let mut ev = Evaluator {
        lets: Vec::new(),
        let_index: HashMap::default(),
        elements: Vec::new(),
        element_index: HashMap::default(),
        memo: Memo::default(),
        chain: Vec::new(),
        errors: Vec::new(),
        warnings: Vec::new(),
        opts,
        unit_cache: HashMap::default(),
        too_deep: false,
        eval_depth: 0,
        x_is_position: false,
    };
    let program = ev.run(file);
    Evaluation {
        program,
        errors: ev.errors,
        warnings: ev.warnings,
    }
}

impl<'a> Evaluator<'a> {
    fn err<T>(&mut self, e: EvalError) -> R<T> {
        self.errors.push(e);
        Err(Reported)
    }

    // ------------------------------------------------------------------ declarations

    fn declare(&mut self, file: &'a ast::File) {
        // Sized once for every statement: growing a map of 200,000 names rehashes it
        // over and over.
        let n = file.statements.len();
        let mut first_seen: HashMap<&'a str, Span> =
            HashMap::with_capacity_and_hasher(n, Default::default());
        self.element_index.reserve(n);
        self.elements.reserve(n);
        for st in &file.statements {
            match &st.kind {
                StatementKind::Let { name, value } => {
                    if name.text == "pi" {
                        self.errors.push(EvalError::Builtin {
                            span: name.span,
                            name: name.text.clone(),
                            help:
                                "`g` is the only built-in a `let` may shadow; choose another name"
                                    .into(),
                        });
                        continue;
                    }
                    if let Some(&first) = first_seen.get(name.text.as_str()) {
                        self.errors.push(EvalError::DuplicateName {
                            span: name.span,
                            name: name.text.clone(),
                            first,
                        });
                        continue;
                    }
                    first_seen.insert(&name.text, name.span);
                    let i = self.lets.len();
                    self.lets.push(LetDef { name, value });
                    self.let_index.insert(&name.text, i);
                }
                StatementKind::Element(e) => {
                    if BUILTINS.contains(&e.name.text.as_str()) {
                        self.errors.push(EvalError::Builtin {
                            span: e.name.span,
                            name: e.name.text.clone(),
                            help: format!(
                                "an element cannot be named `{}`: in expressions it is {}; choose another name",
                                e.name.text,
                                if e.name.text == "g" { "gravity" } else { "a built-in constant" }
                            ),
                        });
                        continue;
                    }
                    if let Some(&first) = first_seen.get(e.name.text.as_str()) {
                        self.errors.push(EvalError::DuplicateName {
                            span: e.name.span,
                            name: e.name.text.clone(),
                            first,
                        });
                        continue;
                    }
                    first_seen.insert(&e.name.text, e.name.span);
                    let i = self.elements.len();
                    self.elements.push(e);
                    self.element_index.insert(&e.name.text, i);
                }
                _ => {}
            }
        }
    }

    /// The caller's bindings replace the file's `let`s: an expression takes the place of the
    /// written one (evaluated in the file's scope, on demand, like any `let`); a value is
    /// the `let`'s result from the start, so its expression is never evaluated. `g` may be
    /// bound without a `let g` in the file (it is a built-in).
    fn bind(&mut self) {
        let opts = self.opts;
        for b in opts.bindings {
            let (name, span) = match b {
                Binding::Expr { name, .. } => (name.text.as_str(), name.span),
                Binding::Value { name, .. } => (name.as_str(), Span::new(0, 0)),
            };
            let i = match (self.let_index.get(name), b) {
                (Some(&i), _) => i,
                (None, Binding::Expr { name, value }) if name.text == "g" => {
                    let i = self.lets.len();
                    self.lets.push(LetDef { name, value });
                    self.let_index.insert(&name.text, i);
                    continue;
                }
                (None, _) => {
                    let names: Vec<&str> = self.let_index.keys().copied().collect();
                    let help = closest(name, &names).map(|s| format!("did you mean `{s}`?"));
                    self.errors.push(EvalError::UnknownOverride {
                        span,
                        name: name.to_string(),
                        help,
                    });
                    continue;
                }
            };
            match b {
                Binding::Expr { value, .. } => self.lets[i].value = value,
                Binding::Value { value, .. } => {
                    self.memo
                        .insert(Key::Let(i), State::Done(Ok(value.clone())));
                }
            }
        }
    }

    fn run(&mut self, file: &'a ast::File) -> Program {
        self.declare(file);
        self.bind();
        let mut program = Program {
            title: None,
            parameters: Vec::new(),
            elements: Vec::with_capacity(self.elements.len()),
            constraints: Vec::new(),
            modal_damping: None,
            rayleigh: None,
            gravity: GravityDef {
                g: DEFAULT_G,
                set_at: None,
                along: Vec::new(),
                span: None,
            },
            initials: Vec::new(),
            analyses: Vec::new(),
            expects: Vec::new(),
            shows: Vec::new(),
        };

        for i in 0..self.lets.len() {
            if let Ok(v) = self.let_value(i) {
                program.parameters.push((self.lets[i].name.clone(), v));
            }
        }
        if let Some(&i) = self.let_index.get("g") {
            if let Ok(v) = self.let_value(i) {
                if let Ok(g) = self.bind_quantity(
                    &v,
                    Dim::new(0, 1, -2, 0),
                    "gravity `g`",
                    self.lets[i].value.span,
                ) {
                    // A mass given by its weight is W/g: g = 0 makes it infinite, a negative
                    // g a negative mass, neither of which the model stage can tell apart
                    // from a value.
                    // g is the size of gravity's acceleration; which way is down is said by
                    // `gravity along` (up positive): a negative g would turn every weight and
                    // pendulum stiffness around.
                    if g < 0.0 {
                        self.errors.push(EvalError::Domain {
                            span: self.lets[i].value.span,
                            message: "`g` is the size of gravity's acceleration, not negative (`gravity along` says which way is up)".into(),
                            label: format!(
                                "g = {}",
                                format_quantity(Quantity::new(g, Dim::new(0, 1, -2, 0)))
                            ),
                        });
                    } else if g == 0.0 && self.weight_given() {
                        self.errors.push(EvalError::Domain {
                            span: self.lets[i].value.span,
                            message: "a mass given by its weight (m = W/g) needs g > 0".into(),
                            label: format!(
                                "g = {}",
                                format_quantity(Quantity::new(g, Dim::new(0, 1, -2, 0)))
                            ),
                        });
                    }
                    program.gravity.g = g;
                    program.gravity.set_at = Some(self.lets[i].name.span);
                }
            }
        }
        for i in 0..self.elements.len() {
            if let Ok(def) = self.element_def(i) {
                program.elements.push(def);
            }
        }

        let mut counts: HashMap<AnalysisKind, usize> = HashMap::default();
        let mut damping_seen: HashMap<&'static str, Span> = HashMap::default();
        // A second title or a second analysis of one kind and label would be silently
        // replaced or shadowed (an `expect` reads the first): both are errors.
        let mut title_at: Option<Span> = None;
        let mut labels_seen: HashMap<(AnalysisKind, String), Span> = HashMap::default();
        for st in &file.statements {
            match &st.kind {
                StatementKind::Model { title } => {
                    if let Some(first) = title_at {
                        self.errors.push(EvalError::DuplicateTitle {
                            span: st.span,
                            first,
                        });
                        continue;
                    }
                    title_at = Some(st.span);
                    program.title = Some(title.clone());
                }
                StatementKind::Show { values } => {
                    let mut items = Vec::new();
                    for e in values {
                        if let Ok(v) = self.expr(e) {
                            items.push((
                                expr_text(e),
                                Spanned {
                                    value: v,
                                    span: e.span,
                                },
                            ));
                        }
                    }
                    program.shows.push(ShowDef {
                        items,
                        span: st.span,
                    });
                }
                StatementKind::Constrain { coordinate, value } => {
                    if let (Ok(coordinate), Ok(terms)) = (self.port(coordinate), self.linear(value))
                    {
                        program.constraints.push(ConstraintDef {
                            coordinate,
                            terms,
                            span: st.span,
                        });
                    }
                }
                StatementKind::Damping { block } => {
                    self.damping(block, st.span, &mut program, &mut damping_seen);
                }
                StatementKind::Gravity { along } => {
                    for p in along {
                        if let Ok(p) = self.port(p) {
                            program.gravity.along.push(p);
                        }
                    }
                    program.gravity.span = Some(st.span);
                }
                StatementKind::Initial { coordinate, block } => {
                    if let Ok(def) = self.initial(coordinate, block, st.span) {
                        program.initials.push(def);
                    }
                }
                StatementKind::Analysis { kind, label, block } => {
                    let Some(schema) = self.opts.analyses.iter().find(|s| s.word == kind.text)
                    else {
                        let words: Vec<&str> = self.opts.analyses.iter().map(|s| s.word).collect();
                        let help = closest(&kind.text, &words)
                            .map(|s| format!("did you mean `{s}`?"))
                            .or_else(|| Some(format!("the analyses are {}", words.join(", "))));
                        self.errors.push(EvalError::UnknownAnalysis {
                            span: kind.span,
                            kind: kind.text.clone(),
                            help,
                        });
                        continue;
                    };
                    let k = AnalysisKind::new(schema.word);
                    if let Some(l) = label {
                        if let Some(first) = labels_seen.get(&(k, l.clone())) {
                            self.errors.push(EvalError::DuplicateLabel {
                                span: st.span,
                                kind: schema.word.to_string(),
                                label: l.clone(),
                                first: *first,
                            });
                            continue;
                        }
                        labels_seen.insert((k, l.clone()), st.span);
                    }
                    let n = counts.entry(k).or_insert(0);
                    *n += 1;
                    let number = *n;
                    let options = self.analysis_options(schema, block);
                    program.analyses.push(AnalysisDef {
                        kind: k,
                        kind_span: kind.span,
                        label: label.clone(),
                        number,
                        options,
                        span: st.span,
                        sets_mesh: schema.sets_mesh,
                    });
                }
                StatementKind::Expect {
                    path,
                    value,
                    tolerance,
                } => {
                    if let Ok(def) = self.expect(path, value, tolerance.as_ref(), st.span) {
                        program.expects.push(def);
                    }
                }
                StatementKind::Let { .. } | StatementKind::Element(_) => {}
            }
        }
        program
    }

    fn damping(
        &mut self,
        block: &'a ast::Block,
        span: Span,
        program: &mut Program,
        seen: &mut HashMap<&'static str, Span>,
    ) {
        let has = |k: &str| block.pairs.iter().any(|p| p.key.text == k);
        let form: &'static str = if has("zeta") { "zeta" } else { "alpha, beta" };
        let allowed: &[&str] = if form == "zeta" {
            &["zeta"]
        } else {
            &["alpha", "beta"]
        };
        let Ok(pairs) = self.check_keys(block, &["zeta", "alpha", "beta"], "`damping`") else {
            return;
        };
        for (k, _) in &pairs {
            if !allowed.contains(&k.text.as_str()) {
                self.errors.push(EvalError::Argument {
                    span: k.span,
                    message: "`zeta` and `alpha`/`beta` are two damping statements".into(),
                    label: "cannot mix with the other form".into(),
                    help: Some("write `damping { zeta = ... }` and `damping { alpha = ..., beta = ... }` as two statements".into()),
                });
                return;
            }
        }
        if let Some(&first) = seen.get(form) {
            self.errors.push(EvalError::DuplicateDamping {
                span,
                form: form.into(),
                first,
            });
            return;
        }
        seen.insert(form, span);
        if form == "zeta" {
            let Some((_, e)) = pairs.first() else { return };
            let Ok(v) = self.expr(e) else { return };
            // A list written out gives each value its own span.
            let item_span = |i: usize| match &e.kind {
                ExprKind::List(items) => items.get(i).map_or(e.span, |x| x.span),
                _ => e.span,
            };
            let zeta = match &v {
                Value::List(items) => {
                    let mut out = Vec::new();
                    for q in items {
                        match q.bind(Dim::NONE) {
                            Ok(z) => out.push(z),
                            Err(_) => {
                                let _: R<()> =
                                    self.mismatch(e.span, "a damping ratio", Dim::NONE, q.dim);
                                return;
                            }
                        }
                    }
                    if let Some(i) = out.iter().position(|z| *z < 0.0) {
                        let text = match &e.kind {
                            ExprKind::List(items) => items.get(i).map(positive_text),
                            _ => None,
                        };
                        self.negative_zeta(item_span(i), out[i], text);
                        return;
                    }
                    ZetaSpec::PerMode(out)
                }
                other => match self.bind_quantity(other, Dim::NONE, "a damping ratio", e.span) {
                    Ok(z) if z < 0.0 => {
                        self.negative_zeta(e.span, z, Some(positive_text(e)));
                        return;
                    }
                    Ok(z) => ZetaSpec::All(z),
                    Err(_) => return,
                },
            };
            program.modal_damping = Some(ModalDampingDef { zeta, span });
        } else {
            let mut alpha = 0.0;
            let mut beta = 0.0;
            for (k, e) in &pairs {
                let Ok(v) = self.expr(e) else { return };
                let (slot, what) = if k.text == "alpha" {
                    (
                        Dim::new(0, 0, -1, 0),
                        "Rayleigh `alpha` (C = alpha M + beta K)",
                    )
                } else {
                    (
                        Dim::new(0, 0, 1, 0),
                        "Rayleigh `beta` (C = alpha M + beta K)",
                    )
                };
                let Ok(x) = self.bind_quantity(&v, slot, what, e.span) else {
                    return;
                };
                if x < 0.0 {
                    // C = alpha M + beta K with a negative coefficient puts energy in: it is
                    // not damping, and every time response would grow.
                    let (name, unit) = if k.text == "alpha" {
                        ("alpha", "1/s")
                    } else {
                        ("beta", "s")
                    };
                    self.errors.push(EvalError::Negative {
                        span: e.span,
                        message: format!(
                            "Rayleigh `{name}` is negative: C = alpha M + beta K would feed \
                             energy into the model"
                        ),
                        label: format!("{name} = {} {unit}", short(x)),
                        help: format!(
                            "Rayleigh coefficients are 0 or more ({name} in {unit}): write \
                             `{name} = {}`",
                            positive_text(e)
                        ),
                    });
                    return;
                }
                if k.text == "alpha" {
                    alpha = x;
                } else {
                    beta = x;
                }
            }
            program.rayleigh = Some(RayleighDef { alpha, beta, span });
        }
    }

    /// A negative damping ratio is not damping: the free motion would grow as
    /// e^(|zeta| w t). The help says how a ratio is written.
    /// `text` is the value as written without its minus sign, when it was written as one.
    fn negative_zeta(&mut self, span: Span, z: f64, text: Option<String>) {
        let positive = text.unwrap_or_else(|| short(-z));
        self.errors.push(EvalError::Negative {
            span,
            message: "a damping ratio is negative: negative damping feeds energy into the motion"
                .into(),
            label: format!("zeta = {}", short(z)),
            help: format!(
                "zeta is the fraction of critical damping, 0 or more (5 % is 0.05): write \
                 `{positive}`"
            ),
        });
    }

    fn initial(
        &mut self,
        coordinate: &ast::Port,
        block: &'a ast::Block,
        span: Span,
    ) -> R<InitialDef> {
        let coordinate = self.port(coordinate)?;
        let pairs = self.check_keys(block, &["displacement", "velocity"], "`initial`")?;
        let mut def = InitialDef {
            coordinate,
            displacement: None,
            velocity: None,
            shape: None,
            span,
        };
        // On a bare member the values are shapes along it: `x` is the position there, as
        // in a Rayleigh trial.
        let on_member = matches!(def.coordinate.access, PortAccessRef::Whole)
            && def.coordinate.base.as_ref().is_some_and(|b| {
                self.element_index.get(b.text.as_str()).is_some_and(|&i| {
                    ElementKind::from_word(&self.elements[i].kind.text)
                        .is_some_and(ElementKind::is_member)
                })
            });
        if on_member {
            let mut shape = InitialShape {
                displacement: None,
                velocity: None,
            };
            for (k, e) in pairs {
                let s = Some(Spanned {
                    value: self.with_position(true, |ev| ev.expr(e))?,
                    span: e.span,
                });
                if k.text == "displacement" {
                    shape.displacement = s;
                } else {
                    shape.velocity = s;
                }
            }
            def.shape = Some(shape);
            return Ok(def);
        }
        for (k, e) in pairs {
            let v = self.expr(e)?;
            let Value::Quantity(q) = v else {
                return self.err(EvalError::Argument {
                    span: e.span,
                    message: "an initial condition is a value".into(),
                    label: format!("this is {}", v.describe()),
                    help: None,
                });
            };
            let s = Spanned {
                value: q,
                span: e.span,
            };
            if k.text == "displacement" {
                def.displacement = Some(s);
            } else {
                def.velocity = Some(s);
            }
        }
        Ok(def)
    }

    fn analysis_options(
        &mut self,
        kind: &AnalysisSchema,
        block: &'a ast::Block,
    ) -> Vec<(Ident, OptionValue)> {
        let schema = &kind.keys;
        let names: Vec<&str> = schema.iter().map(|(k, _)| *k).collect();
        let owner = format!("`analysis {}`", kind.word);
        let Ok(pairs) = self.check_keys(block, &names, &owner) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (key, e) in pairs {
            let takes = schema
                .iter()
                .find(|(k, _)| *k == key.text)
                .map_or(Takes::Expression, |(_, t)| *t);
            let special = match takes {
                Takes::Lets => Some(self.lets_option(e).map(OptionValue::Lets)),
                Takes::Values => match &e.kind {
                    ExprKind::List(items) => Some(
                        items
                            .iter()
                            .map(|it| {
                                self.expr(it).map(|value| Spanned {
                                    value,
                                    span: it.span,
                                })
                            })
                            .collect::<R<Vec<_>>>()
                            .map(OptionValue::Values),
                    ),
                    _ => None,
                },
                Takes::Conditions => Some(self.conditions_option(e).map(OptionValue::Conditions)),
                Takes::Items => Some(self.items_option(e).map(OptionValue::Items)),
                Takes::Analyses => Some(self.analyses_option(e).map(OptionValue::Analyses)),
                Takes::Shapes => match e.as_word() {
                    Some(w) if w.text == "static" => None,
                    _ => Some(self.shapes_option(e)),
                },
                _ => None,
            };
            match special {
                Some(Ok(v)) => {
                    out.push((key.clone(), v));
                    continue;
                }
                Some(Err(_)) => continue,
                None => {}
            }
            let words = match takes {
                Takes::Name => None,
                Takes::Words(w) => Some(w),
                _ => Some(&[][..]),
            };
            if let Some(word) = e.as_word() {
                let is_param = self.let_index.contains_key(word.text.as_str());
                let accepted = match words {
                    // Any word goes through (a coordinate or element name, checked later).
                    None => !is_param || word.text == "mass" || word.text == "max",
                    Some(ws) => ws.contains(&word.text.as_str()),
                };
                if accepted {
                    if is_param {
                        self.warnings.push(EvalWarning::WordShadowsParameter {
                            span: word.span,
                            word: word.text.clone(),
                        });
                    }
                    out.push((key.clone(), OptionValue::Word(word.clone())));
                    continue;
                }
                match words {
                    Some(ws) if !ws.is_empty() && !is_param => {
                        let help = closest(&word.text, ws)
                            .map(|s| format!("did you mean `{s}`?"))
                            .or_else(|| {
                                Some(format!("`{}` is one of {}", key.text, ws.join(", ")))
                            });
                        self.errors.push(EvalError::Argument {
                            span: word.span,
                            message: format!("`{}` is not a value of `{}`", word.text, key.text),
                            label: "unknown word".into(),
                            help,
                        });
                        continue;
                    }
                    _ => {}
                }
            }
            // A key that takes any word also takes a port (`output = AB@0.3 m`, `AB.x`).
            if words.is_none() {
                let port = match &e.kind {
                    ExprKind::Port(p) => Some(self.port(p)),
                    ExprKind::Field { base, field } => match &base.kind {
                        ExprKind::Name(id) if self.element_index.contains_key(id.text.as_str()) => {
                            Some(Ok(PortRef {
                                base: Some(id.clone()),
                                access: PortAccessRef::Field(field.clone()),
                                span: e.span,
                            }))
                        }
                        // `B.slope.end`: a beam's slope at an end.
                        ExprKind::Field {
                            base: inner,
                            field: sub,
                        } => match &inner.kind {
                            ExprKind::Name(id)
                                if self.element_index.contains_key(id.text.as_str()) =>
                            {
                                Some(Ok(PortRef {
                                    base: Some(id.clone()),
                                    access: PortAccessRef::SubField(field.clone(), sub.clone()),
                                    span: e.span,
                                }))
                            }
                            _ => None,
                        },
                        _ => None,
                    },
                    _ => None,
                };
                match port {
                    Some(Ok(p)) => {
                        // A point of a member is named as the model names its coordinate
                        // (`B.end` of a 1 m beam is `B@1 m`), so the analyses find it.
                        // (The model resolves the `TARGET_KEYS` as ports itself.)
                        let point = if crate::eval::TARGET_KEYS.contains(&key.text.as_str()) {
                            None
                        } else {
                            let Ok(point) = self.member_point_of(&p, false) else {
                                continue;
                            };
                            point
                        };
                        if let Some(text) = point {
                            out.push((
                                key.clone(),
                                OptionValue::Word(Ident { text, span: p.span }),
                            ));
                            continue;
                        }
                        out.push((key.clone(), OptionValue::Port(p)));
                        continue;
                    }
                    Some(Err(_)) => continue,
                    None => {}
                }
            }
            if let Ok(v) = self.expr(e) {
                out.push((
                    key.clone(),
                    OptionValue::Value(Spanned {
                        value: v,
                        span: e.span,
                    }),
                ));
            }
        }
        out
    }

    /// `vary = k` or `vary = [k, c]`: `let`s holding numbers (rule 4 of the design rules).
    fn lets_option(&mut self, e: &Expr) -> R<Vec<Ident>> {
        let items: Vec<&Expr> = match &e.kind {
            ExprKind::List(items) => items.iter().collect(),
            _ => vec![e],
        };
        let mut names = Vec::new();
        for it in items {
            let Some(id) = it.as_word() else {
                return self.err(EvalError::Argument {
                    span: it.span,
                    message: "a design varies `let`s, named".into(),
                    label: "not a name".into(),
                    help: Some("e.g. `vary = k` or `vary = [k, c]`, with `let k = ...`".into()),
                });
            };
            if id.text == "g" || !self.let_index.contains_key(id.text.as_str()) {
                let what = if id.text == "g" {
                    "`g` is gravity, not a parameter of the model".to_string()
                } else if self.element_index.contains_key(id.text.as_str()) {
                    format!("`{}` is an element, not a `let`", id.text)
                } else {
                    format!("`{}` is not a `let` of the file", id.text)
                };
                return self.err(EvalError::Argument {
                    span: id.span,
                    message: what,
                    label: "not a parameter".into(),
                    help: Some(format!(
                        "vary a parameter: write `let {0} = ...` and use `{0}` where the value goes",
                        if id.text == "g" { "p" } else { id.text.as_str() }
                    )),
                });
            }
            let v = self.expr(it)?;
            if !matches!(v, Value::Quantity(_)) {
                return self.err(EvalError::Argument {
                    span: id.span,
                    message: format!("`{}` holds {}, not a number", id.text, v.describe()),
                    label: "not a number".into(),
                    help: Some("a design varies a `let` holding a number with its unit".into()),
                });
            }
            names.push(id.clone());
        }
        Ok(names)
    }

    /// `require = [...]`: each condition's right side and range evaluated now, with this
    /// run's values (a design's trial re-evaluates them with its own).
    fn conditions_option(&mut self, e: &Expr) -> R<Vec<ConditionDef>> {
        let items: Vec<&Expr> = match &e.kind {
            ExprKind::List(items) => items.iter().collect(),
            _ => vec![e],
        };
        let mut out = Vec::new();
        for it in items {
            let ExprKind::Condition(c) = &it.kind else {
                return self.err(EvalError::Argument {
                    span: it.span,
                    message: "a requirement is `PATH <= VALUE` (or `>=`, `<`, `>`, `=`)".into(),
                    label: "not a requirement".into(),
                    help: Some("e.g. `require = [harmonic.amplitude[m1] <= 2 mm]`".into()),
                });
            };
            let value = Spanned {
                value: self.expr(&c.value)?,
                span: c.value.span,
            };
            let range = match &c.range {
                None => None,
                Some(f) => {
                    if !self.let_index.contains_key(f.name.text.as_str()) {
                        return self.err(EvalError::Argument {
                            span: f.name.span,
                            message: format!("`{}` is not a `let` of the file", f.name.text),
                            label: "not a parameter".into(),
                            help: Some(format!(
                                "`for {0} in ...` runs over a `let {0} = ...` that the model uses",
                                f.name.text
                            )),
                        });
                    }
                    if c.compare == crate::syntax::Compare::Equal {
                        return self.err(EvalError::Argument {
                            span: f.span,
                            message: "an equation holds at a point, not over a range".into(),
                            label: "`for` with `=`".into(),
                            help: Some("use `<=` or `>=` over a range".into()),
                        });
                    }
                    let values = match &f.values {
                        ast::ForValues::Range { from, to } => {
                            RangeValues::Between(self.range_end(from)?, self.range_end(to)?)
                        }
                        ast::ForValues::List { items } => RangeValues::List(
                            items
                                .iter()
                                .map(|x| self.range_end(x))
                                .collect::<R<Vec<_>>>()?,
                        ),
                    };
                    Some(RangeDef {
                        name: f.name.clone(),
                        values,
                        span: f.span,
                    })
                }
            };
            out.push(ConditionDef {
                path: self.member_path(&c.path)?,
                compare: c.compare,
                value,
                range,
                span: it.span,
            });
        }
        Ok(out)
    }

    fn range_end(&mut self, e: &Expr) -> R<Spanned<Quantity>> {
        match self.expr(e)? {
            Value::Quantity(q) => Ok(Spanned {
                value: q,
                span: e.span,
            }),
            other => self.err(EvalError::Argument {
                span: e.span,
                message: "a range runs between numbers".into(),
                label: format!("this is {}", other.describe()),
                help: None,
            }),
        }
    }

    /// `show = [...]`: an item whose first name is an analysis kind, `design` or `sweep` is
    /// a result path; any other an expression evaluated now.
    fn items_option(&mut self, e: &Expr) -> R<Vec<ShowItem>> {
        let items: Vec<&Expr> = match &e.kind {
            ExprKind::List(items) => items.iter().collect(),
            _ => vec![e],
        };
        let mut out = Vec::new();
        for it in items {
            if let Some(path) = self.result_path(it) {
                out.push(ShowItem::Path(path));
                continue;
            }
            let value = self.expr(it)?;
            out.push(ShowItem::Value {
                text: expr_text(it),
                value: Spanned {
                    value,
                    span: it.span,
                },
            });
        }
        Ok(out)
    }

    /// A path whose indices name points of members (`[B@0.5 m]`, `[B.end]`,
    /// `[B.slope@(L/2)]`), with each such index replaced by the name the model gives that
    /// point's coordinate (`B@0.5 m`), so two ways of writing one point read one value.
    fn member_path(&mut self, path: &ast::Path) -> R<ast::Path> {
        let mut out = path.clone();
        for seg in out.segments.iter_mut() {
            let (port, span) = match &*seg {
                ast::PathSegment::IndexPort(p, _) => {
                    let ast::PortBase::Named(base) = &p.base else {
                        continue;
                    };
                    if !self.is_member(&base.text) {
                        continue;
                    }
                    (self.port(p)?, p.span)
                }
                ast::PathSegment::IndexName(id) => match id.text.split_once('.') {
                    Some((b, end @ ("start" | "end"))) => {
                        let ident = |text: &str| Ident {
                            text: text.into(),
                            span: id.span,
                        };
                        let port = PortRef {
                            base: Some(ident(b)),
                            access: PortAccessRef::Field(ident(end)),
                            span: id.span,
                        };
                        (port, id.span)
                    }
                    _ => continue,
                },
                _ => continue,
            };
            if let Some(text) = self.member_point_of(&port, true)? {
                *seg = ast::PathSegment::IndexName(Ident { text, span });
            }
        }
        Ok(out)
    }

    /// Whether `name` is a continuous member of the file.
    fn is_member(&self, name: &str) -> bool {
        self.element_index.get(name).is_some_and(|&i| {
            ElementKind::from_word(&self.elements[i].kind.text).is_some_and(|k| k.is_member())
        })
    }

    /// The canonical name of a member's point a port names (`B.end`, `B@0.5 m`,
    /// `B.slope@(L/2)`, `B.slope.start`), or None when the port is not on a member. A
    /// position that is not a length is an error when `strict` (an `expect` path), and
    /// None otherwise (an analysis option: the model's port check reports it).
    fn member_point_of(&mut self, p: &PortRef, strict: bool) -> R<Option<String>> {
        let Some(base) = &p.base else {
            return Ok(None);
        };
        let Some(&i) = self.element_index.get(base.text.as_str()) else {
            return Ok(None);
        };
        if !self.is_member(&base.text) {
            return Ok(None);
        }
        let (slope, x) = match &p.access {
            PortAccessRef::Field(f) if f.text == "start" || f.text == "end" => {
                (false, self.member_end(i, f)?)
            }
            PortAccessRef::SubField(f, sub)
                if f.text == "slope" && (sub.text == "start" || sub.text == "end") =>
            {
                (true, self.member_end(i, sub)?)
            }
            PortAccessRef::At(q) => (false, self.member_distance(q, strict)?),
            PortAccessRef::FieldAt(f, q) if f.text == "slope" => {
                (true, self.member_distance(q, strict)?)
            }
            _ => return Ok(None),
        };
        Ok(x.map(|x| member_point_name(&base.text, slope, x)))
    }

    /// Where `start` (0) or `end` (the length) of member `i` lies, in metres.
    fn member_end(&mut self, i: usize, end: &Ident) -> R<Option<f64>> {
        if end.text == "start" {
            return Ok(Some(0.0));
        }
        let length = Ident {
            text: "length".into(),
            span: end.span,
        };
        Ok(match self.element_property(i, &length)? {
            Value::Quantity(q) => Some(q.value),
            _ => None,
        })
    }

    /// A distance along a member in metres; one that is not a length is an error when
    /// `strict`, else None (the model's port check reports it).
    fn member_distance(&mut self, q: &Spanned<Quantity>, strict: bool) -> R<Option<f64>> {
        match q.value.bind(Dim::LENGTH) {
            Ok(x) => Ok(Some(x)),
            Err(_) if strict => self.err(EvalError::Argument {
                span: q.span,
                message: "a position along a member is a length".into(),
                label: format!("this is {}", Value::Quantity(q.value).describe()),
                help: None,
            }),
            Err(_) => Ok(None),
        }
    }

    /// `harmonic.amplitude[m1]` written as an expression, read as the result path it is.
    fn result_path(&self, e: &Expr) -> Option<ast::Path> {
        fn walk(e: &Expr, segs: &mut Vec<ast::PathSegment>) -> Option<Ident> {
            match &e.kind {
                ExprKind::Name(id) => Some(id.clone()),
                ExprKind::Field { base, field } => {
                    let root = walk(base, segs)?;
                    segs.push(ast::PathSegment::Field(field.clone()));
                    Some(root)
                }
                ExprKind::Index { base, index } => {
                    let root = walk(base, segs)?;
                    segs.push(match &index.kind {
                        ExprKind::Name(id) => ast::PathSegment::IndexName(id.clone()),
                        ExprKind::Number {
                            value, unit: None, ..
                        } if value.fract() == 0.0 && *value >= 1.0 && *value < 4e9 => {
                            ast::PathSegment::IndexNumber(*value as u32, index.span)
                        }
                        ExprKind::Str(l) => ast::PathSegment::IndexLabel(l.clone(), index.span),
                        _ => return None,
                    });
                    Some(root)
                }
                _ => None,
            }
        }
        let mut segments = Vec::new();
        let root = walk(e, &mut segments)?;
        let is_result = self.opts.analyses.iter().any(|a| a.word == root.text);
        is_result.then_some(ast::Path {
            root,
            segments,
            span: e.span,
        })
    }

    /// `analysis = harmonic`, `analysis = "run-up"`, or a list of those.
    fn analyses_option(&mut self, e: &Expr) -> R<Vec<AnalysisRef>> {
        let items: Vec<&Expr> = match &e.kind {
            ExprKind::List(items) => items.iter().collect(),
            _ => vec![e],
        };
        let mut out = Vec::new();
        for it in items {
            match &it.kind {
                ExprKind::Str(l) => out.push(AnalysisRef::Label(l.clone(), it.span)),
                ExprKind::Name(id) if self.opts.analyses.iter().any(|a| a.word == id.text) => {
                    out.push(AnalysisRef::Kind(id.clone()))
                }
                _ => {
                    let words: Vec<&str> = self.opts.analyses.iter().map(|a| a.word).collect();
                    let help = it
                        .as_word()
                        .and_then(|w| closest(&w.text, &words))
                        .map(|s| format!("did you mean `{s}`?"))
                        .or_else(|| {
                            Some(
                                "name an analysis kind (`harmonic`) or a label (`\"run-up\"`)"
                                    .into(),
                            )
                        });
                    return self.err(EvalError::Argument {
                        span: it.span,
                        message: "`analysis` names analyses by kind or by label".into(),
                        label: "not an analysis".into(),
                        help,
                    });
                }
            }
        }
        Ok(out)
    }

    fn expect(
        &mut self,
        path: &ast::Path,
        value: &Expr,
        tolerance: Option<&Expr>,
        span: Span,
    ) -> R<ExpectDef> {
        let v = self.expr(value)?;
        if let Value::Str(text) = &v {
            if let Some(t) = tolerance {
                return self.err(EvalError::Argument {
                    span: t.span,
                    message: "a text is compared exactly: it takes no tolerance".into(),
                    label: "`within` with a text".into(),
                    help: Some(format!("write `expect ... = \"{text}\"`")),
                });
            }
            return Ok(ExpectDef {
                path: self.member_path(path)?,
                expected: Spanned {
                    value: Quantity::number(0.0),
                    span: value.span,
                },
                text: Some(text.clone()),
                tolerance: Tolerance::Relative(0.0),
                tolerance_span: None,
                span,
            });
        }
        let Value::Quantity(expected) = v else {
            return self.err(EvalError::Argument {
                span: value.span,
                message: "an expected value is a number with its unit".into(),
                label: format!("this is {}", v.describe()),
                help: None,
            });
        };
        let (tol, tol_span) = match tolerance {
            None => (Tolerance::Relative(0.001), None),
            Some(t) => {
                let relative =
                    matches!(&t.kind, ExprKind::Number { unit: Some(u), .. } if u.text == "%");
                let tv = self.expr(t)?;
                let Value::Quantity(q) = tv else {
                    return self.err(EvalError::Argument {
                        span: t.span,
                        message: "a tolerance is a number".into(),
                        label: format!("this is {}", tv.describe()),
                        help: Some("write `within 1 %` or `within 0.01 mm`".into()),
                    });
                };
                if q.value < 0.0 {
                    return self.err(EvalError::Negative {
                        span: t.span,
                        message: "a tolerance is negative: no value would be within it".into(),
                        label: "negative".into(),
                        help: format!(
                            "a tolerance is a size, 0 or more: write `within {}`",
                            positive_text(t)
                        ),
                    });
                }
                if relative {
                    (Tolerance::Relative(q.value), Some(t.span))
                } else {
                    (Tolerance::Absolute(q), Some(t.span))
                }
            }
        };
        Ok(ExpectDef {
            path: self.member_path(path)?,
            expected: Spanned {
                value: expected,
                span: value.span,
            },
            text: None,
            tolerance: tol,
            tolerance_span: tol_span,
            span,
        })
    }

    /// Check a block's keys against the allowed ones: unknown (with "did you mean") and
    /// duplicate keys are errors.
    fn check_keys(
        &mut self,
        block: &'a ast::Block,
        allowed: &[&str],
        owner: &str,
    ) -> R<Vec<(&'a Ident, &'a Expr)>> {
        let mut out: Vec<(&'a Ident, &'a Expr)> = Vec::new();
        let mut ok = true;
        for p in &block.pairs {
            if !allowed.contains(&p.key.text.as_str()) {
                let help = closest(&p.key.text, allowed)
                    .map(|s| format!("did you mean `{s}`?"))
                    .or_else(|| {
                        Some(if allowed.is_empty() {
                            format!("{owner} takes no keys")
                        } else {
                            format!("the keys are {}", allowed.join(", "))
                        })
                    });
                self.errors.push(EvalError::UnknownKey {
                    span: p.key.span,
                    key: p.key.text.clone(),
                    owner: owner.to_string(),
                    help,
                });
                ok = false;
                continue;
            }
            if let Some((first, _)) = out.iter().find(|(k, _)| k.text == p.key.text) {
                self.errors.push(EvalError::DuplicateKey {
                    span: p.key.span,
                    key: p.key.text.clone(),
                    first: first.span,
                });
                ok = false;
                continue;
            }
            out.push((&p.key, &p.value));
        }
        if ok {
            Ok(out)
        } else {
            Err(Reported)
        }
    }

    // ------------------------------------------------------------------ elements

    fn element_def(&mut self, i: usize) -> R<ElementDef> {
        let e = self.elements[i];
        let kind = ElementKind::from_word(&e.kind.text).ok_or(Reported)?;
        // Most elements of a large model have no block: nothing to check, and no owner
        // text to format for a message that cannot arise.
        let keys = if e.block.pairs.is_empty() {
            Vec::new()
        } else {
            self.check_keys(&e.block, kind.keys(), &format!("`{}`", kind.word()))?
        };
        let value = match &e.value {
            Some(expr) => Some(Spanned {
                value: self.element_value(i)?,
                span: expr.span,
            }),
            None => None,
        };
        let mut params = Vec::new();
        let mut words = Vec::new();
        let mut word_lists = Vec::new();
        let mut ports = Vec::new();
        let mut laws = Vec::new();
        for (k, expr) in keys {
            if kind.law_keys().contains(&k.text.as_str()) {
                let law = self.law_expr(expr)?;
                laws.push((
                    k.clone(),
                    Spanned {
                        value: law,
                        span: expr.span,
                    },
                ));
                continue;
            }
            if let Some((_, allowed)) = kind.word_list_keys().iter().find(|(w, _)| *w == k.text) {
                let ExprKind::List(items) = &expr.kind else {
                    let example = if kind == ElementKind::Beam {
                        "[fixed, free]"
                    } else {
                        "[fixed, fixed]"
                    };
                    return self.err(EvalError::Argument {
                        span: expr.span,
                        message: format!("`{}` takes a list of words, one per end", k.text),
                        label: "not a list".into(),
                        help: Some(format!(
                            "write `{} = {example}` (end A at x = 0 first); the words are {}",
                            k.text,
                            allowed.join(", ")
                        )),
                    });
                };
                let mut list = Vec::new();
                for item in items {
                    list.push(self.element_word(k, item, allowed)?);
                }
                word_lists.push((
                    k.clone(),
                    Spanned {
                        value: list,
                        span: expr.span,
                    },
                ));
                continue;
            }
            if let Some((_, allowed)) = kind.word_keys().iter().find(|(w, _)| *w == k.text) {
                words.push((k.clone(), self.element_word(k, expr, allowed)?));
                continue;
            }
            if kind.port_keys().contains(&k.text.as_str()) {
                let list = match &expr.kind {
                    ExprKind::List(items) => items
                        .iter()
                        .map(|x| self.port_of_expr(x))
                        .collect::<Vec<_>>(),
                    _ => vec![self.port_of_expr(expr)],
                };
                let list: Vec<PortRef> = list.into_iter().collect::<R<_>>()?;
                ports.push((
                    k.clone(),
                    Spanned {
                        value: list,
                        span: expr.span,
                    },
                ));
                continue;
            }
            let idx = kind.keys().iter().position(|x| *x == k.text).unwrap_or(0);
            let v = self.memo_eval(Key::ElementParam(i, idx), &k.text, expr)?;
            params.push((
                k.clone(),
                Spanned {
                    value: v,
                    span: expr.span,
                },
            ));
        }
        let over = match &e.connection {
            Some(ast::Connection::On { range: Some(r), .. }) => {
                let mut end = |x: &Expr| -> R<Spanned<f64>> {
                    let v = self.expr(x)?;
                    let length = match &v {
                        Value::Quantity(q) => q.bind(Dim::LENGTH).ok().filter(|d| d.is_finite()),
                        _ => None,
                    };
                    match length {
                        Some(d) => Ok(Spanned {
                            value: d,
                            span: x.span,
                        }),
                        None => self.err(EvalError::Argument {
                            span: x.span,
                            message:
                                "the ends of a distributed load are positions along the member"
                                    .into(),
                            label: format!("this is {}", v.describe()),
                            help: Some("e.g. `on B from 0.2 m to 0.6 m`".into()),
                        }),
                    }
                };
                Some((end(&r.0)?, end(&r.1)?))
            }
            _ => None,
        };
        let (connection, connection_span) = match &e.connection {
            None => (None, None),
            Some(c) => {
                let span = c.span();
                let conn = match c {
                    ast::Connection::Between { from, to, .. } => {
                        ConnectionRef::Between(self.port(from)?, self.port(to)?)
                    }
                    ast::Connection::On { port, .. } => ConnectionRef::On(self.port(port)?),
                    ast::Connection::At { port, .. } => ConnectionRef::At(self.port(port)?),
                };
                (Some(conn), Some(span))
            }
        };
        Ok(ElementDef {
            kind,
            name: e.name.clone(),
            value,
            params,
            words,
            word_lists,
            ports,
            laws,
            connection,
            connection_span,
            over,
            span: e.name.span.join(e.kind.span),
        })
    }

    /// A word-valued element key (`ends = fixed_fixed`): one of `allowed`.
    fn element_word(&mut self, key: &Ident, expr: &Expr, allowed: &[&str]) -> R<Ident> {
        let help = |word: Option<&str>| {
            word.and_then(|w| closest(w, allowed))
                .map(|s| format!("did you mean `{s}`?"))
                .unwrap_or_else(|| format!("`{}` is one of {}", key.text, allowed.join(", ")))
        };
        match expr.as_word() {
            Some(w) if allowed.contains(&w.text.as_str()) => Ok(w.clone()),
            Some(w) => self.err(EvalError::Argument {
                span: w.span,
                message: format!("`{}` is not a value of `{}`", w.text, key.text),
                label: "unknown word".into(),
                help: Some(help(Some(&w.text))),
            }),
            None => self.err(EvalError::Argument {
                span: expr.span,
                message: format!("`{}` takes a word", key.text),
                label: "not a word".into(),
                help: Some(help(None)),
            }),
        }
    }

    /// A port written as a value (`points = [m1, AB@0.3 m, P.rim]`).
    fn port_of_expr(&mut self, e: &Expr) -> R<PortRef> {
        match &e.kind {
            ExprKind::Port(p) => self.port(p),
            ExprKind::Name(id) if self.element_index.contains_key(id.text.as_str()) => {
                Ok(PortRef {
                    base: Some(id.clone()),
                    access: PortAccessRef::Whole,
                    span: e.span,
                })
            }
            ExprKind::Field { base, field } => match &base.kind {
                ExprKind::Name(id) if self.element_index.contains_key(id.text.as_str()) => {
                    Ok(PortRef {
                        base: Some(id.clone()),
                        access: PortAccessRef::Field(field.clone()),
                        span: e.span,
                    })
                }
                _ => self.not_a_port(e),
            },
            _ => self.not_a_port(e),
        }
    }

    fn not_a_port(&mut self, e: &Expr) -> R<PortRef> {
        self.err(EvalError::Argument {
            span: e.span,
            message: "a port is expected here".into(),
            label: "not a port".into(),
            help: Some(
                "name a body, a node or a point of a body: `m1`, `AB@0.5 m`, `P.rim`".into(),
            ),
        })
    }

    fn element_value(&mut self, i: usize) -> R<Value> {
        let e = self.elements[i];
        match &e.value {
            Some(expr) => self.memo_eval(Key::ElementValue(i), &e.name.text, expr),
            None => Err(Reported),
        }
    }

    /// `NAME.value` and `NAME.KEY` in expressions, including the defaults a user would
    /// expect to read back (a bar's inertia and cg, a mass given by weight).
    fn element_property(&mut self, i: usize, field: &Ident) -> R<Value> {
        let e = self.elements[i];
        let kind = ElementKind::from_word(&e.kind.text).ok_or(Reported)?;
        let param = |ev: &mut Self, key: &str| -> Option<R<Value>> {
            let idx = kind.keys().iter().position(|x| *x == key)?;
            let p = e.block.pairs.iter().find(|p| p.key.text == key)?;
            Some(ev.memo_eval(Key::ElementParam(i, idx), &p.key.text, &p.value))
        };
        if field.text == "value" {
            if e.value.is_some() {
                return self.element_value(i);
            }
            if kind == ElementKind::Mass {
                if let Some(w) = param(self, "weight") {
                    let w = w?;
                    let g = self.gravity_value()?;
                    if g.value <= 0.0 {
                        // Reported at `let g` too; here for the expression that reads W/g.
                        return self.err(EvalError::Domain {
                            span: field.span,
                            message: "a mass given by its weight (m = W/g) needs g > 0".into(),
                            label: format!("g = {}", format_quantity(g)),
                        });
                    }
                    if let Value::Quantity(q) = w {
                        return Ok(Value::Quantity(q.div(g)));
                    }
                }
            }
            return self.err(EvalError::NotAValue {
                span: field.span,
                name: format!("{}.value", e.name.text),
                what: "not given".into(),
                help: Some(format!("`{}` has no `= value`", e.name.text)),
            });
        }
        let word_or_port = kind.word_keys().iter().any(|(k, _)| *k == field.text)
            || kind.word_list_keys().iter().any(|(k, _)| *k == field.text)
            || kind.port_keys().contains(&field.text.as_str());
        if word_or_port {
            return self.err(EvalError::NotAValue {
                span: field.span,
                name: format!("{}.{}", e.name.text, field.text),
                what: "a word or a port".into(),
                help: Some(format!(
                    "`{}` names a choice or a port of `{}`; it has no number",
                    field.text, e.name.text
                )),
            });
        }
        if kind.law_keys().contains(&field.text.as_str()) {
            return self.err(EvalError::NotAValue {
                span: field.span,
                name: format!("{}.{}", e.name.text, field.text),
                what: "a force law".into(),
                help: Some(format!(
                    "`{}.{}` is a function of the deflection, not a number; `static` reports its force",
                    e.name.text, field.text
                )),
            });
        }
        if let Some(v) = param(self, &field.text) {
            return v;
        }
        if let Some(v) = kind
            .schema()
            .derived(&field.text, &mut |key| param(self, key))
        {
            return v;
        }
        let mut known: Vec<&str> = kind.keys().to_vec();
        known.push("value");
        let help = closest(&field.text, &known)
            .map(|s| format!("did you mean `{}.{s}`?", e.name.text))
            .or_else(|| Some(format!("`{}` has {}", e.name.text, known.join(", "))));
        self.err(EvalError::UnknownKey {
            span: field.span,
            key: field.text.clone(),
            owner: format!("`{}`", e.name.text),
            help,
        })
    }

    /// Whether some `mass` is given by `{ weight = ... }`.
    fn weight_given(&self) -> bool {
        self.elements
            .iter()
            .any(|e| e.kind.text == "mass" && e.block.pairs.iter().any(|p| p.key.text == "weight"))
    }

    fn gravity_value(&mut self) -> R<Quantity> {
        if let Some(&i) = self.let_index.get("g") {
            if let Value::Quantity(q) = self.let_value(i)? {
                return Ok(q);
            }
            return Err(Reported);
        }
        Ok(Quantity::new(DEFAULT_G, Dim::new(0, 1, -2, 0)))
    }

    fn let_value(&mut self, i: usize) -> R<Value> {
        let d = &self.lets[i];
        let (name, expr) = (d.name, d.value);
        // A `let` is evaluated in its own scope: the `x` of a trial it is read from does not
        // reach into it.
        self.with_position(false, |ev| ev.memo_eval(Key::Let(i), &name.text, expr))
    }

    /// `f` with `x` bound to the position along a member (`on`), or not; the binding before
    /// is restored after.
    fn with_position<T>(&mut self, on: bool, f: impl FnOnce(&mut Self) -> T) -> T {
        let was = std::mem::replace(&mut self.x_is_position, on);
        let r = f(self);
        self.x_is_position = was;
        r
    }

    /// A `trial` option (`Takes::Shapes`): one expression in `x` or a list of them, each a
    /// shape along a member (x in m from its end A): `x` is bound as the one variable of a
    /// signal of dimension length.
    fn shapes_option(&mut self, e: &Expr) -> R<OptionValue> {
        let items: Vec<&Expr> = match &e.kind {
            ExprKind::List(items) => items.iter().collect(),
            _ => vec![e],
        };
        let values: Vec<Spanned<Value>> = self.with_position(true, |ev| {
            items
                .into_iter()
                .map(|it| {
                    ev.expr(it).map(|value| Spanned {
                        value,
                        span: it.span,
                    })
                })
                .collect::<R<_>>()
        })?;
        Ok(match &e.kind {
            ExprKind::List(_) => OptionValue::Values(values),
            _ => match values.into_iter().next() {
                Some(v) => OptionValue::Value(v),
                None => OptionValue::Values(Vec::new()),
            },
        })
    }

    fn memo_eval(&mut self, key: Key, name: &'a str, expr: &Expr) -> R<Value> {
        match self.memo.get(key) {
            Some(State::Done(r)) => return r.clone(),
            Some(State::InProgress) => {
                let start = self.chain.iter().position(|(n, _)| *n == name).unwrap_or(0);
                let mut names: Vec<String> = self.chain[start..]
                    .iter()
                    .map(|(n, _)| format!("`{n}`"))
                    .collect();
                names.push(format!("`{name}`"));
                let span = self.chain.get(start).map_or(expr.span, |(_, s)| *s);
                return self.err(EvalError::Cycle {
                    span,
                    chain: names.join(" -> "),
                });
            }
            None => {}
        }
        // Each link of a chain is one level of recursion: bounded, so a long chain is a
        // diagnostic and not a stack overflow (the pipeline's stack fits this many).
        if self.chain.len() >= crate::limits::MAX_LET_DEPTH {
            // One report per file: every later start on the same chain meets it again.
            if self.too_deep {
                return Err(Reported);
            }
            self.too_deep = true;
            let (first, span) = self.chain[0];
            let first = first.to_string();
            return self.err(EvalError::TooDeep {
                span,
                name: first,
                depth: self.chain.len() + 1,
                limit: crate::limits::MAX_LET_DEPTH,
            });
        }
        self.memo.insert(key, State::InProgress);
        self.chain.push((name, expr.span));
        let r = self.expr(expr);
        self.chain.pop();
        self.memo.insert(key, State::Done(r.clone()));
        r
    }

    // ------------------------------------------------------------------ ports

    fn port(&mut self, p: &ast::Port) -> R<PortRef> {
        let base = match &p.base {
            ast::PortBase::Ground => None,
            ast::PortBase::Named(id) => Some(id.clone()),
        };
        let access = match &p.access {
            ast::PortAccess::Whole => PortAccessRef::Whole,
            ast::PortAccess::Field { field } => PortAccessRef::Field(field.clone()),
            ast::PortAccess::At { position, negative } => {
                PortAccessRef::At(self.port_position(position, *negative)?)
            }
            ast::PortAccess::FieldAt {
                field,
                position,
                negative,
            } => PortAccessRef::FieldAt(field.clone(), self.port_position(position, *negative)?),
            ast::PortAccess::SubField { field, sub } => {
                PortAccessRef::SubField(field.clone(), sub.clone())
            }
        };
        Ok(PortRef {
            base,
            access,
            span: p.span,
        })
    }

    /// The position of `P@d`, signed (`P@-d`), in its own units.
    fn port_position(&mut self, position: &Expr, negative: bool) -> R<Spanned<Quantity>> {
        let v = self.expr(position)?;
        let Value::Quantity(mut q) = v else {
            return self.err(EvalError::Argument {
                span: position.span,
                message: "a position is a length".into(),
                label: format!("this is {}", v.describe()),
                help: None,
            });
        };
        if negative {
            q = q.neg();
        }
        Ok(Spanned {
            value: q,
            span: position.span,
        })
    }

    /// A `constrain` right side: a sum of coefficient * port, where a bare element name or a
    /// point is a port and everything else must evaluate to a coefficient.
    fn linear(&mut self, e: &Expr) -> R<Vec<(Quantity, PortRef)>> {
        match &e.kind {
            ExprKind::Name(id) if self.element_index.contains_key(id.text.as_str()) => Ok(vec![(
                Quantity::number(1.0),
                PortRef {
                    base: Some(id.clone()),
                    access: PortAccessRef::Whole,
                    span: e.span,
                },
            )]),
            ExprKind::Field { base, field }
                if matches!(&base.kind, ExprKind::Name(id) if self.element_index.contains_key(id.text.as_str()))
                    && matches!(field.text.as_str(), "x" | "angle" | "rim") =>
            {
                let ExprKind::Name(id) = &base.kind else {
                    return Err(Reported);
                };
                Ok(vec![(
                    Quantity::number(1.0),
                    PortRef {
                        base: Some(id.clone()),
                        access: PortAccessRef::Field(field.clone()),
                        span: e.span,
                    },
                )])
            }
            ExprKind::Port(p) => Ok(vec![(Quantity::number(1.0), self.port(p)?)]),
            ExprKind::Neg(a) => Ok(self
                .linear(a)?
                .into_iter()
                .map(|(c, p)| (c.neg(), p))
                .collect()),
            ExprKind::Binary { op, lhs, rhs } => match op {
                BinaryOp::Add | BinaryOp::Sub => {
                    let mut l = self.linear(lhs)?;
                    let r = self.linear(rhs)?;
                    for (c, p) in r {
                        l.push((if *op == BinaryOp::Sub { c.neg() } else { c }, p));
                    }
                    Ok(l)
                }
                BinaryOp::Mul => {
                    let lp = self.mentions_port(lhs);
                    let rp = self.mentions_port(rhs);
                    match (lp, rp) {
                        (true, true) => self.err(EvalError::Argument {
                            span: e.span,
                            message: "a constraint is linear in the coordinates".into(),
                            label: "a product of two coordinates".into(),
                            help: None,
                        }),
                        (true, false) => {
                            let c = self.coefficient(rhs)?;
                            Ok(self
                                .linear(lhs)?
                                .into_iter()
                                .map(|(k, p)| (k.mul(c), p))
                                .collect())
                        }
                        _ => {
                            let c = self.coefficient(lhs)?;
                            Ok(self
                                .linear(rhs)?
                                .into_iter()
                                .map(|(k, p)| (c.mul(k), p))
                                .collect())
                        }
                    }
                }
                BinaryOp::Div if !self.mentions_port(rhs) => {
                    let c = self.coefficient(rhs)?;
                    Ok(self
                        .linear(lhs)?
                        .into_iter()
                        .map(|(k, p)| (k.div(c), p))
                        .collect())
                }
                _ => self.err(EvalError::Argument {
                    span: e.span,
                    message: "a constraint is a linear combination of coordinates".into(),
                    label: "not linear in the coordinates".into(),
                    help: Some(
                        "write it as a sum of coefficient * coordinate, e.g. `0.1 m * P`".into(),
                    ),
                }),
            },
            _ => self.err(EvalError::Argument {
                span: e.span,
                message: "a constraint's right side names coordinates".into(),
                label: "no coordinate here".into(),
                help: Some("e.g. `constrain J2 = -J1/3` or `constrain x = 0.1 m * P`".into()),
            }),
        }
    }

    fn mentions_port(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Name(id) => self.element_index.contains_key(id.text.as_str()),
            ExprKind::Port(_) => true,
            ExprKind::Field { base, field } => {
                matches!(field.text.as_str(), "x" | "angle" | "rim") && self.mentions_port(base)
            }
            ExprKind::Neg(a) => self.mentions_port(a),
            ExprKind::Binary { lhs, rhs, .. } => self.mentions_port(lhs) || self.mentions_port(rhs),
            _ => false,
        }
    }

    fn coefficient(&mut self, e: &Expr) -> R<Quantity> {
        match self.expr(e)? {
            Value::Quantity(q) => Ok(q),
            v => self.err(EvalError::Argument {
                span: e.span,
                message: "a coefficient is a number with its unit".into(),
                label: format!("this is {}", v.describe()),
                help: None,
            }),
        }
    }

    // ------------------------------------------------------------------ expressions

    /// The value of an expression. Every value is checked finite where it is made, so an
    /// overflow is reported at the product that overflows, not later as an infinite mass or
    /// a frequency of `inf` (issue 17: no silent wrong number).
    pub fn expr(&mut self, e: &Expr) -> R<Value> {
        // Bounded, so a chain of long `let`s is a diagnostic and not a stack overflow.
        if self.eval_depth >= crate::limits::MAX_EVAL_DEPTH {
            if self.too_deep {
                return Err(Reported);
            }
            self.too_deep = true;
            let (name, span) = self
                .chain
                .first()
                .map_or(("this expression".to_string(), e.span), |(n, s)| {
                    (n.to_string(), *s)
                });
            return self.err(EvalError::EvalTooDeep {
                span,
                name,
                limit: crate::limits::MAX_EVAL_DEPTH,
            });
        }
        self.eval_depth += 1;
        let v = self.expr_value(e);
        self.eval_depth -= 1;
        self.check_finite(e, v?)
    }

    /// `v` if it is finite: a quantity's value in SI units and in radians (a value in
    /// cycles binds to its slot as (2 pi)^p times itself, which must not overflow either),
    /// each element of a list, every coefficient of a time function.
    fn check_finite(&mut self, e: &Expr, v: Value) -> R<Value> {
        let bad_quantity = |q: &Quantity| -> Option<String> {
            if q.value.is_nan() {
                Some("undefined: not a number".into())
            } else if q.value.is_infinite() {
                Some("overflows: beyond about 1.8e308 in SI units".into())
            } else if !q.cycles_to_radians().value.is_finite() {
                Some("overflows in radians (1 cycle = 2 pi rad)".into())
            } else {
                None
            }
        };
        let bad = match &v {
            Value::Quantity(q) => bad_quantity(q),
            Value::List(items) => items
                .iter()
                .find_map(bad_quantity)
                .map(|l| format!("a list element {l}")),
            Value::Signal(s) => (!s.signal.coefficients_finite())
                .then(|| "a coefficient of this time function overflows".to_string()),
            _ => None,
        };
        match bad {
            None => Ok(v),
            Some(label) => self.err(EvalError::NotFinite {
                span: e.span,
                text: expr_text(e),
                label,
                help: "vib computes in SI units (kg, m, s, N, rad) in double precision, whose \
                       largest number is about 1.8e308: check the exponents and units here"
                    .into(),
            }),
        }
    }

    fn expr_value(&mut self, e: &Expr) -> R<Value> {
        match &e.kind {
            ExprKind::Condition(_) => self.err(EvalError::Argument {
                span: e.span,
                message: "a comparison is a requirement, not a value".into(),
                label: "a requirement".into(),
                help: Some("requirements go in `analysis design { require = [...] }`".into()),
            }),
            ExprKind::Number { value, unit, .. } => match unit {
                None => Ok(Value::Quantity(Quantity::number(*value))),
                Some(u) => {
                    let scale = self.unit(u, &e.kind)?;
                    Ok(Value::Quantity(Quantity::new(
                        value * scale.value,
                        scale.dim,
                    )))
                }
            },
            ExprKind::Name(id) if self.x_is_position && id.text == "x" => {
                if self.let_index.contains_key("x") || self.element_index.contains_key("x") {
                    self.warnings
                        .push(EvalWarning::TrialShadows { span: id.span });
                }
                Ok(Value::Signal(TypedSignal {
                    signal: Signal::Expr(Box::new(TimeExpr::Time)),
                    dim: Dim::LENGTH,
                }))
            }
            ExprKind::Name(id) => self.name(id),
            ExprKind::Time if self.x_is_position => self.err(EvalError::Argument {
                span: e.span,
                message: "a trial shape is a function of the position `x`, not of time".into(),
                label: "time".into(),
                help: Some("e.g. `trial = x^2 * (3 - x / B.length)`".into()),
            }),
            ExprKind::Time => Ok(Value::Signal(TypedSignal {
                signal: Signal::Expr(Box::new(TimeExpr::Time)),
                dim: Dim::TIME,
            })),
            ExprKind::Str(s) => Ok(Value::Str(s.clone())),
            ExprKind::Neg(a) => match self.expr(a)? {
                Value::Quantity(q) => Ok(Value::Quantity(q.neg())),
                Value::Signal(s) => Ok(Value::Signal(TypedSignal {
                    signal: Signal::Scaled {
                        factor: -1.0,
                        signal: Box::new(s.signal),
                    },
                    dim: s.dim,
                })),
                Value::List(items) => Ok(Value::List(items.into_iter().map(|q| q.neg()).collect())),
                v => self.not_numeric(a.span, &v),
            },
            ExprKind::Binary { op, lhs, rhs } => self.binary(e, *op, lhs, rhs),
            ExprKind::Call { function, args } => self.call(e, function, args),
            ExprKind::Field { base, field } => match &base.kind {
                ExprKind::Name(id) => {
                    if let Some(&i) = self.element_index.get(id.text.as_str()) {
                        self.element_property(i, field)
                    } else {
                        let _ = self.name(id)?;
                        self.err(EvalError::Argument {
                            span: field.span,
                            message: format!("`{}` has no properties", id.text),
                            label: "only elements have `.` properties".into(),
                            help: None,
                        })
                    }
                }
                _ => self.err(EvalError::Argument {
                    span: field.span,
                    message: "a `.` property belongs to an element name".into(),
                    label: "here".into(),
                    help: None,
                }),
            },
            ExprKind::Index { base, index } => {
                let b = self.expr(base)?;
                let i = self.expr(index)?;
                let Value::List(items) = b else {
                    return self.err(EvalError::Argument {
                        span: base.span,
                        message: "only a list can be indexed".into(),
                        label: format!("this is {}", b.describe()),
                        help: None,
                    });
                };
                let n = match i {
                    Value::Quantity(q) if q.dim.is_none() && q.value.fract() == 0.0 => q.value,
                    _ => -1.0,
                };
                if n < 1.0 || n as usize > items.len() {
                    return self.err(EvalError::Argument {
                        span: index.span,
                        message: format!("index out of range 1..{}", items.len()),
                        label: "this index".into(),
                        help: Some("lists are indexed from 1".into()),
                    });
                }
                Ok(Value::Quantity(items[n as usize - 1]))
            }
            ExprKind::List(items) => {
                let mut out: Vec<Quantity> = Vec::new();
                for it in items {
                    let v = self.expr(it)?;
                    let Value::Quantity(q) = v else {
                        return self.err(EvalError::Argument {
                            span: it.span,
                            message: "list elements are values".into(),
                            label: format!("this is {}", v.describe()),
                            help: None,
                        });
                    };
                    if let Some(first) = out.first() {
                        if q.add(*first).is_err() {
                            return self.err(EvalError::Mismatch {
                                span: it.span,
                                context: "list elements share one dimension".into(),
                                expected: unit_label(first.dim),
                                found: unit_label(q.dim),
                                help: None,
                            });
                        }
                    }
                    out.push(q);
                }
                Ok(Value::List(out))
            }
            ExprKind::Port(p) => self.err(EvalError::NotAValue {
                span: p.span,
                name: "a point".into(),
                what: "a port".into(),
                help: Some(
                    "points name places on a body; they are used in connections and `constrain`"
                        .into(),
                ),
            }),
        }
    }

    fn unit(&mut self, u: &Ident, number: &ExprKind) -> R<Quantity> {
        if let Some(q) = self.unit_cache.get(&u.text) {
            return Ok(*q);
        }
        let num = match number {
            ExprKind::Number { text, .. } => text.as_str(),
            _ => "2",
        };
        match parse_unit(&u.text) {
            Ok(q) => {
                self.unit_cache.insert(u.text.clone(), q);
                Ok(q)
            }
            Err(UnitError::Unknown { run, part }) => {
                let is_name = |s: &str| {
                    BUILTINS.contains(&s)
                        || self.let_index.contains_key(s)
                        || self.element_index.contains_key(s)
                };
                let help = if is_name(&run) {
                    Some(format!(
                        "there is no implicit multiplication: write `{num}*{run}`"
                    ))
                } else if part != run && is_name(&part) {
                    let cut = run.rfind(&part).unwrap_or(0);
                    let unit_part = run[..cut].trim_end_matches(['*', '/']);
                    let op = run[..cut].chars().last().unwrap_or('*');
                    Some(format!(
                        "a unit is one run without spaces: write `{num} {unit_part} {op} {part}`"
                    ))
                } else {
                    let names = crate::units::unit_names();
                    closest(&part, &names).map(|s| format!("did you mean `{s}`?"))
                };
                self.err(EvalError::UnknownUnit {
                    span: u.span,
                    run,
                    help,
                })
            }
            Err(UnitError::Malformed { run, reason }) => self.err(EvalError::UnknownUnit {
                span: u.span,
                run,
                help: Some(if reason.contains("paren") {
                    "parentheses in a unit only as `^(1/2)`; write `N*s/m/rad`, not `N*s/(m*rad)`"
                        .into()
                } else {
                    reason
                }),
            }),
            Err(UnitError::Mismatch { .. }) => Err(Reported),
        }
    }

    fn name(&mut self, id: &Ident) -> R<Value> {
        if let Some(&i) = self.let_index.get(id.text.as_str()) {
            return self.let_value(i);
        }
        match id.text.as_str() {
            "pi" => return Ok(Value::Quantity(Quantity::number(PI))),
            "g" => {
                return Ok(Value::Quantity(Quantity::new(
                    DEFAULT_G,
                    Dim::new(0, 1, -2, 0),
                )))
            }
            _ => {}
        }
        if let Some(&i) = self.element_index.get(id.text.as_str()) {
            let e = self.elements[i];
            let has_value = e.value.is_some();
            return self.err(EvalError::NotAValue {
                span: id.span,
                name: id.text.clone(),
                what: format!("a {}", e.kind.text),
                help: Some(if has_value {
                    format!("write `{}.value` for its main value", id.text)
                } else {
                    format!("use one of its keys, e.g. `{}.length`", id.text)
                }),
            });
        }
        let mut names: Vec<&str> = self.let_index.keys().copied().collect();
        names.extend(self.element_index.keys().copied());
        names.extend(BUILTINS);
        let help = closest(&id.text, &names).map(|s| format!("did you mean `{s}`?"));
        self.err(EvalError::UnknownName {
            span: id.span,
            name: id.text.clone(),
            help,
        })
    }

    fn not_numeric<T>(&mut self, span: Span, v: &Value) -> R<T> {
        self.err(EvalError::Argument {
            span,
            message: "not a number".into(),
            label: format!("this is {}", v.describe()),
            help: None,
        })
    }

    fn binary(&mut self, e: &Expr, op: BinaryOp, lhs: &Expr, rhs: &Expr) -> R<Value> {
        let a = self.expr(lhs)?;
        let b = self.expr(rhs)?;
        if op == BinaryOp::Div {
            self.warn_unit_on_denominator(e, lhs, rhs);
        }
        if op == BinaryOp::Mul {
            self.warn_two_pi(e, lhs, rhs, &a, &b);
        }
        match (a, b) {
            (Value::Quantity(x), Value::Quantity(y)) => {
                self.quantity_op(e, op, x, y, lhs, rhs).map(Value::Quantity)
            }
            (Value::List(xs), Value::Quantity(y))
                if matches!(op, BinaryOp::Mul | BinaryOp::Div) =>
            {
                Ok(Value::List(
                    xs.into_iter()
                        .map(|x| {
                            if op == BinaryOp::Mul {
                                x.mul(y)
                            } else {
                                x.div(y)
                            }
                        })
                        .collect(),
                ))
            }
            (Value::Quantity(x), Value::List(ys)) if op == BinaryOp::Mul => {
                Ok(Value::List(ys.into_iter().map(|y| x.mul(y)).collect()))
            }
            (
                a @ (Value::Signal(_) | Value::Quantity(_)),
                b @ (Value::Signal(_) | Value::Quantity(_)),
            ) => self.signal_op(e, op, a, b, lhs, rhs).map(Value::Signal),
            (a, b) => {
                let bad = if matches!(a, Value::Quantity(_) | Value::Signal(_)) {
                    (rhs.span, b)
                } else {
                    (lhs.span, a)
                };
                self.not_numeric(bad.0, &bad.1)
            }
        }
    }

    fn quantity_op(
        &mut self,
        e: &Expr,
        op: BinaryOp,
        x: Quantity,
        y: Quantity,
        lhs: &Expr,
        rhs: &Expr,
    ) -> R<Quantity> {
        match op {
            BinaryOp::Add | BinaryOp::Sub => {
                let r = if op == BinaryOp::Add {
                    x.add(y)
                } else {
                    x.sub(y)
                };
                match r {
                    Ok(q) => Ok(q),
                    Err(_) => self.err(EvalError::Mismatch {
                        span: rhs.span,
                        context: format!("both sides of `{}` need one dimension", op.symbol()),
                        expected: unit_label(x.dim),
                        found: unit_label(y.dim),
                        help: Some(format!(
                            "the left side `{}` is {}",
                            expr_text(lhs),
                            unit_label(x.dim)
                        )),
                    }),
                }
            }
            BinaryOp::Mul => Ok(x.mul(y)),
            BinaryOp::Div => {
                if y.value == 0.0 {
                    return self.err(EvalError::Domain {
                        span: rhs.span,
                        message: "division by zero".into(),
                        label: "this is zero".into(),
                    });
                }
                Ok(x.div(y))
            }
            BinaryOp::Pow => self.power(e, x, y, rhs),
        }
    }

    fn power(&mut self, e: &Expr, x: Quantity, y: Quantity, rhs: &Expr) -> R<Quantity> {
        let Ok(p) = y.bind(Dim::NONE) else {
            return self.mismatch(rhs.span, "an exponent", Dim::NONE, y.dim);
        };
        if x.dim.is_none() {
            let v = x.value.powf(p);
            if !v.is_finite() {
                return self.err(EvalError::Domain {
                    span: e.span,
                    message: "power out of range".into(),
                    label: "not a finite number".into(),
                });
            }
            return Ok(Quantity::number(v));
        }
        match to_ratio(p) {
            Some(r) if x.value < 0.0 && !r.is_integer() => self.err(EvalError::Domain {
                span: e.span,
                message: "a negative quantity to a fractional power".into(),
                label: format!("{} to the power {}", format_quantity(x), p),
            }),
            Some(r) => Ok(x.powr(r)),
            None => self.err(EvalError::Domain {
                span: rhs.span,
                message: "a quantity with a unit takes only a rational exponent".into(),
                label: "this exponent".into(),
            }),
        }
    }

    fn signal_op(
        &mut self,
        e: &Expr,
        op: BinaryOp,
        a: Value,
        b: Value,
        lhs: &Expr,
        rhs: &Expr,
    ) -> R<TypedSignal> {
        let as_sig = |v: Value| -> TypedSignal {
            match v {
                Value::Signal(s) => s,
                Value::Quantity(q) => TypedSignal {
                    signal: Signal::Constant { value: q.value },
                    dim: q.dim,
                },
                _ => TypedSignal {
                    signal: Signal::Constant { value: 0.0 },
                    dim: Dim::NONE,
                },
            }
        };
        match op {
            BinaryOp::Add | BinaryOp::Sub => {
                let (sa, sb) = (as_sig(a), as_sig(b));
                let (qa, qb) = (Quantity::new(1.0, sa.dim), Quantity::new(1.0, sb.dim));
                let Ok(sum_dim) = qa.add(qb) else {
                    return self.err(EvalError::Mismatch {
                        span: rhs.span,
                        context: format!("both sides of `{}` need one dimension", op.symbol()),
                        expected: unit_label(sa.dim),
                        found: unit_label(sb.dim),
                        help: None,
                    });
                };
                // Angle kinds may differ (cycles vs radians): bring both to radians.
                let fa = Quantity::new(1.0, sa.dim).cycles_to_radians().value;
                let fb = Quantity::new(1.0, sb.dim).cycles_to_radians().value;
                let dim = if fa != 1.0 || fb != 1.0 {
                    Quantity::new(1.0, sum_dim.dim).cycles_to_radians().dim
                } else {
                    sum_dim.dim
                };
                let scale = |s: Signal, f: f64| {
                    if f == 1.0 {
                        s
                    } else {
                        Signal::Scaled {
                            factor: f,
                            signal: Box::new(s),
                        }
                    }
                };
                let mut parts = Vec::new();
                for (s, f, neg) in [(sa.signal, fa, false), (sb.signal, fb, op == BinaryOp::Sub)] {
                    let s = scale(s, if neg { -f } else { f });
                    match s {
                        Signal::Sum { parts: inner } => parts.extend(inner),
                        other => parts.push(other),
                    }
                }
                Ok(TypedSignal {
                    signal: Signal::Sum { parts },
                    dim,
                })
            }
            BinaryOp::Mul | BinaryOp::Div => {
                // A constant factor keeps the signal's form (a scaled harmonic is harmonic).
                match (&a, &b) {
                    (Value::Quantity(q), Value::Signal(s)) if op == BinaryOp::Mul => {
                        return Ok(TypedSignal {
                            signal: Signal::Scaled {
                                factor: q.value,
                                signal: Box::new(s.signal.clone()),
                            },
                            dim: q.dim.mul(s.dim),
                        })
                    }
                    (Value::Signal(s), Value::Quantity(q)) => {
                        if op == BinaryOp::Div && q.value == 0.0 {
                            return self.err(EvalError::Domain {
                                span: rhs.span,
                                message: "division by zero".into(),
                                label: "this is zero".into(),
                            });
                        }
                        let (factor, dim) = if op == BinaryOp::Mul {
                            (q.value, s.dim.mul(q.dim))
                        } else {
                            (1.0 / q.value, s.dim.div(q.dim))
                        };
                        return Ok(TypedSignal {
                            signal: Signal::Scaled {
                                factor,
                                signal: Box::new(s.signal.clone()),
                            },
                            dim,
                        });
                    }
                    _ => {}
                }
                let (sa, sb) = (as_sig(a), as_sig(b));
                let dim = if op == BinaryOp::Mul {
                    sa.dim.mul(sb.dim)
                } else {
                    sa.dim.div(sb.dim)
                };
                Ok(TypedSignal {
                    signal: Signal::Expr(Box::new(TimeExpr::Binary {
                        op: op.into(),
                        lhs: Box::new(to_texpr(sa.signal)),
                        rhs: Box::new(to_texpr(sb.signal)),
                    })),
                    dim,
                })
            }
            BinaryOp::Pow => {
                let Value::Quantity(p) = b else {
                    return self.err(EvalError::Argument {
                        span: rhs.span,
                        message: "an exponent cannot depend on `t`".into(),
                        label: "depends on time".into(),
                        help: None,
                    });
                };
                let sa = as_sig(a);
                let Ok(pv) = p.bind(Dim::NONE) else {
                    return self.mismatch(rhs.span, "an exponent", Dim::NONE, p.dim);
                };
                let dim = if sa.dim.is_none() {
                    Dim::NONE
                } else {
                    match to_ratio(pv) {
                        Some(r) => sa.dim.pow(r),
                        None => {
                            return self.err(EvalError::Domain {
                                span: e.span,
                                message: "a quantity with a unit takes only a rational exponent"
                                    .into(),
                                label: "this exponent".into(),
                            })
                        }
                    }
                };
                let _ = lhs;
                Ok(TypedSignal {
                    signal: Signal::Expr(Box::new(TimeExpr::Binary {
                        op: BinaryOpS::Pow,
                        lhs: Box::new(to_texpr(sa.signal)),
                        rhs: Box::new(TimeExpr::Const { value: pv }),
                    })),
                    dim,
                })
            }
        }
    }

    fn warn_unit_on_denominator(&mut self, e: &Expr, lhs: &Expr, rhs: &Expr) {
        if let (
            ExprKind::Number {
                unit: None,
                text: num,
                ..
            },
            ExprKind::Number {
                unit: Some(u),
                text: den,
                ..
            },
        ) = (&lhs.kind, &rhs.kind)
        {
            // Only the unparenthesized form `1/2 m` surprises; `1/(2 m)` says what it means
            // (a parenthesized operand's span runs past its unit, to the `)`).
            if u.span.end == rhs.span.end && e.span.len() == lhs.span.len() + 1 + rhs.span.len() {
                let d = format!("{den} {}", u.text);
                self.warnings.push(EvalWarning::UnitOnDenominator {
                    span: e.span,
                    text: format!("{num}/{den} {}", u.text),
                    denominator: d.clone(),
                    text_paren: format!("{num}/({d})"),
                    help: format!(
                        "a unit belongs to the number it follows; for {num}/{den} of a {} write `({num}/{den}) * 1 {}`",
                        u.text, u.text
                    ),
                });
            }
        }
    }

    fn warn_two_pi(&mut self, e: &Expr, lhs: &Expr, rhs: &Expr, a: &Value, b: &Value) {
        let cycles = |v: &Value| v.dim().is_some_and(|d| d.cycle.is_positive());
        if (mentions_pi(lhs) && cycles(b)) || (mentions_pi(rhs) && cycles(a)) {
            self.warnings
                .push(EvalWarning::TwoPiCycles { span: e.span });
        }
    }

    fn mismatch<T>(&mut self, span: Span, what: &str, expected: Dim, found: Dim) -> R<T> {
        let help = if expected == Dim::MASS && found.same_ignoring_angles(Dim::FORCE) {
            return self.err(EvalError::WeightForMass {
                span,
                help: "a weight is a force: write `mass NAME { weight = ... }`, or use `lbm` for pound-mass".into(),
            });
        } else {
            None
        };
        self.err(EvalError::Mismatch {
            span,
            context: what.to_string(),
            expected: unit_label(expected),
            found: unit_label(found),
            help,
        })
    }

    /// Bind a value to a slot of the given dimension, as the units rules say.
    fn bind_quantity(&mut self, v: &Value, slot: Dim, what: &str, span: Span) -> R<f64> {
        match v {
            Value::Quantity(q) => match q.bind(slot) {
                Ok(x) => Ok(x),
                Err(_) => self.mismatch(span, what, slot, q.dim),
            },
            other => self.err(EvalError::Argument {
                span,
                message: format!("{what} is a value"),
                label: format!("this is {}", other.describe()),
                help: None,
            }),
        }
    }

    // ------------------------------------------------------------------ calls

    fn call(&mut self, e: &Expr, function: &Ident, args: &[ast::Arg]) -> R<Value> {
        if let Some(f) = Func::from_name(&function.text) {
            return self.numeric_call(e, f, function, args);
        }
        if let Some(f) = super::library::lookup(&function.text) {
            return self.library_call(e, f, args);
        }
        match function.text.as_str() {
            "rect" | "circle" | "tube" => self.section(e, function, args),
            "harmonic" => self.harmonic(e, args),
            "unbalance" => self.unbalance(e, args),
            "impulse" => {
                let a = self.args(e, "impulse", args, &["magnitude", "at"], 1)?;
                let m = self.arg_value(&a, 0)?;
                let at = self.opt_time(&a, 1, 0.0)?;
                let (mag, dim) = (m.value, m.dim);
                Ok(sig(
                    Signal::Impulse { magnitude: mag, at },
                    dim.div(Dim::TIME),
                ))
            }
            "step" => {
                let a = self.args(e, "step", args, &["amplitude", "start"], 1)?;
                let amp = self.arg_value(&a, 0)?;
                let start = self.opt_time(&a, 1, 0.0)?;
                Ok(sig(
                    Signal::Step {
                        amplitude: amp.value,
                        start,
                    },
                    amp.dim,
                ))
            }
            "ramp" => {
                let a = self.args(e, "ramp", args, &["slope", "start"], 1)?;
                let s = self.arg_value(&a, 0)?;
                let start = self.opt_time(&a, 1, 0.0)?;
                Ok(sig(
                    Signal::Ramp {
                        slope: s.value,
                        start,
                    },
                    s.dim.mul(Dim::TIME),
                ))
            }
            "rectangular" | "triangular" | "decaying_triangle" | "half_sine" => {
                let shape = match function.text.as_str() {
                    "rectangular" => PulseShape::Rectangular,
                    "triangular" => PulseShape::Triangular,
                    "decaying_triangle" => PulseShape::DecayingTriangle,
                    _ => PulseShape::HalfSine,
                };
                let a = self.args(
                    e,
                    &function.text,
                    args,
                    &["amplitude", "duration", "start"],
                    2,
                )?;
                let amp = self.arg_value(&a, 0)?;
                let duration = self.opt_time(&a, 1, 0.0)?;
                let start = self.opt_time(&a, 2, 0.0)?;
                if duration <= 0.0 {
                    let span = a[1].map_or(e.span, |x| x.span);
                    return self.err(EvalError::Domain {
                        span,
                        message: "a pulse duration is positive".into(),
                        label: "not positive".into(),
                    });
                }
                Ok(sig(
                    Signal::Pulse {
                        shape,
                        amplitude: amp.value,
                        duration,
                        start,
                    },
                    amp.dim,
                ))
            }
            "table" => self.table(e, args),
            "periodic" => {
                let a = self.args(e, "periodic", args, &["shape", "period", "harmonics"], 3)?;
                let Some(shape_e) = a[0] else {
                    return Err(Reported);
                };
                let shape = match self.expr(shape_e)? {
                    Value::Signal(s) => s,
                    Value::Quantity(q) => TypedSignal {
                        signal: Signal::Constant { value: q.value },
                        dim: q.dim,
                    },
                    v => return self.not_numeric(shape_e.span, &v),
                };
                let period = self.opt_time(&a, 1, 0.0)?;
                let h = self.arg_value(&a, 2)?;
                if period <= 0.0 {
                    return self.err(EvalError::Domain {
                        span: a[1].map_or(e.span, |x| x.span),
                        message: "a period is positive".into(),
                        label: "not positive".into(),
                    });
                }
                // 100,000 in production; a run may be held to fewer (the fuzzer's limits).
                let most = crate::limits::active().max_harmonics;
                if !h.dim.is_none()
                    || h.value < 1.0
                    || h.value.fract() != 0.0
                    || h.value > most as f64
                {
                    return self.err(EvalError::Argument {
                        span: a[2].map_or(e.span, |x| x.span),
                        message: format!(
                            "`harmonics` is a whole number of terms, 1 to {}",
                            crate::limits::grouped(most)
                        ),
                        label: "not a count".into(),
                        help: Some("e.g. `harmonics = 15`".into()),
                    });
                }
                Ok(sig(
                    Signal::Periodic {
                        shape: Box::new(shape.signal),
                        period,
                        harmonics: h.value as u32,
                    },
                    shape.dim,
                ))
            }
            _ => {
                let mut names: Vec<&str> = Func::names().to_vec();
                names.extend([
                    "harmonic",
                    "unbalance",
                    "impulse",
                    "step",
                    "ramp",
                    "rectangular",
                    "triangular",
                    "decaying_triangle",
                    "half_sine",
                    "table",
                    "periodic",
                ]);
                names.extend(super::library::names());
                let help = closest(&function.text, &names).map(|s| format!("did you mean `{s}`?"));
                self.err(EvalError::UnknownFunction {
                    span: function.span,
                    name: function.text.clone(),
                    help,
                })
            }
        }
    }

    /// A function of the element library (springs from geometry, inertias, series and
    /// parallel): every argument is a value with its unit.
    fn library_call(
        &mut self,
        e: &Expr,
        f: &'static super::library::LibFn,
        args: &[ast::Arg],
    ) -> R<Value> {
        let mut lib_args = Vec::with_capacity(args.len());
        for a in args {
            match self.expr(&a.value)? {
                Value::Quantity(q) => lib_args.push(super::library::LibArg {
                    name: a.name.as_ref().map(|n| n.text.clone()),
                    value: q,
                }),
                v => {
                    return self.err(EvalError::Argument {
                        span: a.value.span,
                        message: format!("`{}` takes values, not time functions", f.name),
                        label: format!("this is {}", v.describe()),
                        help: None,
                    })
                }
            }
        }
        match super::library::call(f, &lib_args) {
            Ok(q) => Ok(Value::Quantity(q)),
            Err(err) => {
                let span = err.arg.and_then(|i| args.get(i)).map_or(e.span, |a| {
                    a.name
                        .as_ref()
                        .map_or(a.value.span, |n| n.span.join(a.value.span))
                });
                self.err(EvalError::Argument {
                    span,
                    message: format!("`{}`: {}", f.name, err.message),
                    label: "here".into(),
                    help: err.help,
                })
            }
        }
    }

    /// Match named and positional arguments to parameter names; the first `required` are
    /// required.
    fn args<'e>(
        &mut self,
        e: &Expr,
        fname: &str,
        args: &'e [ast::Arg],
        names: &[&str],
        required: usize,
    ) -> R<Vec<Option<&'e Expr>>> {
        let mut out: Vec<Option<&'e Expr>> = vec![None; names.len()];
        let mut positional = 0usize;
        let mut named_seen = false;
        for a in args {
            match &a.name {
                Some(n) => {
                    named_seen = true;
                    match names.iter().position(|x| *x == n.text) {
                        Some(i) if out[i].is_none() => out[i] = Some(&a.value),
                        Some(_) => {
                            return self.err(EvalError::Argument {
                                span: n.span,
                                message: format!("`{}` given twice", n.text),
                                label: "again here".into(),
                                help: None,
                            })
                        }
                        None => {
                            let help = closest(&n.text, names)
                                .map(|s| format!("did you mean `{s}`?"))
                                .or_else(|| Some(format!("`{fname}` takes {}", names.join(", "))));
                            return self.err(EvalError::UnknownKey {
                                span: n.span,
                                key: n.text.clone(),
                                owner: format!("`{fname}`"),
                                help,
                            });
                        }
                    }
                }
                None => {
                    if named_seen {
                        return self.err(EvalError::Argument {
                            span: a.value.span,
                            message: "a positional argument after a named one".into(),
                            label: "name this argument".into(),
                            help: Some(format!("`{fname}` takes {}", names.join(", "))),
                        });
                    }
                    if positional >= names.len() {
                        return self.err(EvalError::Argument {
                            span: a.value.span,
                            message: format!("`{fname}` takes at most {} arguments", names.len()),
                            label: "one too many".into(),
                            help: Some(format!("`{fname}` takes {}", names.join(", "))),
                        });
                    }
                    out[positional] = Some(&a.value);
                    positional += 1;
                }
            }
        }
        for (i, n) in names.iter().enumerate().take(required) {
            if out[i].is_none() {
                return self.err(EvalError::MissingKey {
                    span: e.span,
                    key: n.to_string(),
                    owner: format!("`{fname}`"),
                    help: Some(format!(
                        "`{fname}({})`",
                        names
                            .iter()
                            .map(|n| format!("{n} = ..."))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )),
                });
            }
        }
        Ok(out)
    }

    /// `rect(b, h)`, `circle(d)`, `tube(d, d_inner)`: a member's section. A rectangle bends
    /// about the axis across `h` (I = b h^3 / 12); round sections also have the polar J.
    fn section(&mut self, e: &Expr, function: &Ident, args: &[ast::Arg]) -> R<Value> {
        let names: &[&str] = match function.text.as_str() {
            "rect" => &["b", "h"],
            "circle" => &["d"],
            _ => &["d", "d_inner"],
        };
        let a = self.args(e, &function.text, args, names, names.len())?;
        let mut v = Vec::new();
        for (i, n) in names.iter().enumerate() {
            let q = self.arg_value(&a, i)?;
            let span = a[i].map_or(e.span, |x| x.span);
            let x = match q.bind(Dim::LENGTH) {
                Ok(x) => x,
                Err(_) => {
                    return self.err(EvalError::Argument {
                        span,
                        message: format!("`{n}` of `{}` is a length", function.text),
                        label: format!("this is {}", Value::Quantity(q).describe()),
                        help: None,
                    })
                }
            };
            let inner_may_be_zero = *n == "d_inner";
            if !(x > 0.0 || (inner_may_be_zero && x == 0.0)) {
                return self.err(EvalError::Domain {
                    span,
                    message: format!("`{n}` of `{}` must be positive", function.text),
                    label: format!("{n} = {}", format_quantity(q)),
                });
            }
            v.push(x);
        }
        let pi = std::f64::consts::PI;
        let mm = |x: f64| format_quantity(Quantity::new(x, Dim::LENGTH));
        let sec = match function.text.as_str() {
            "rect" => Section {
                text: format!("rect(b = {}, h = {})", mm(v[0]), mm(v[1])),
                area: v[0] * v[1],
                second_moment: v[0] * v[1].powi(3) / 12.0,
                polar: None,
            },
            "circle" => Section {
                text: format!("circle(d = {})", mm(v[0])),
                area: pi * v[0] * v[0] / 4.0,
                second_moment: pi * v[0].powi(4) / 64.0,
                polar: Some(pi * v[0].powi(4) / 32.0),
            },
            _ => {
                if v[1] >= v[0] {
                    let span = a[1].map_or(e.span, |x| x.span);
                    return self.err(EvalError::Domain {
                        span,
                        message: "a tube's `d_inner` must be less than its `d`".into(),
                        label: format!("d_inner = {}, d = {}", mm(v[1]), mm(v[0])),
                    });
                }
                let (d4, i4) = (v[0].powi(4), v[1].powi(4));
                Section {
                    text: format!("tube(d = {}, d_inner = {})", mm(v[0]), mm(v[1])),
                    area: pi * (v[0] * v[0] - v[1] * v[1]) / 4.0,
                    second_moment: pi * (d4 - i4) / 64.0,
                    polar: Some(pi * (d4 - i4) / 32.0),
                }
            }
        };
        Ok(Value::Section(sec))
    }

    fn arg_value(&mut self, a: &[Option<&Expr>], i: usize) -> R<Quantity> {
        let Some(e) = a.get(i).copied().flatten() else {
            return Err(Reported);
        };
        match self.expr(e)? {
            Value::Quantity(q) => Ok(q),
            v => self.err(EvalError::Argument {
                span: e.span,
                message: "this argument is a value, not a time function".into(),
                label: format!("this is {}", v.describe()),
                help: None,
            }),
        }
    }

    fn opt_time(&mut self, a: &[Option<&Expr>], i: usize, default: f64) -> R<f64> {
        let Some(e) = a.get(i).copied().flatten() else {
            return Ok(default);
        };
        let q = self.arg_value(a, i)?;
        match q.bind(Dim::TIME) {
            Ok(x) => Ok(x),
            Err(_) => self.mismatch(e.span, "a time", Dim::TIME, q.dim),
        }
    }

    fn harmonic(&mut self, e: &Expr, args: &[ast::Arg]) -> R<Value> {
        let a = self.args(e, "harmonic", args, &["amplitude", "frequency", "phase"], 2)?;
        let amp = self.arg_value(&a, 0)?;
        let omega = self.frequency_arg(&a, 1)?;
        let phase = self.phase_arg(&a, 2)?;
        Ok(sig(
            Signal::Harmonic {
                amplitude: amp.value,
                omega,
                phase,
            },
            amp.dim,
        ))
    }

    fn unbalance(&mut self, e: &Expr, args: &[ast::Arg]) -> R<Value> {
        let has = |n: &str| {
            args.iter()
                .any(|a| a.name.as_ref().is_some_and(|x| x.text == n))
        };
        let (moment, speed_i, phase_i, a) = if has("moment") {
            let a = self.args(e, "unbalance", args, &["moment", "speed", "phase"], 2)?;
            let m = self.arg_value(&a, 0)?;
            let span = a[0].map_or(e.span, |x| x.span);
            let mv = match m.bind(Dim::new(1, 1, 0, 0)) {
                Ok(v) => v,
                Err(_) => {
                    return self.mismatch(
                        span,
                        "an unbalance moment (mass * eccentricity)",
                        Dim::new(1, 1, 0, 0),
                        m.dim,
                    )
                }
            };
            (mv, 1, 2, a)
        } else {
            let a = self.args(
                e,
                "unbalance",
                args,
                &["mass", "eccentricity", "speed", "phase"],
                3,
            )?;
            let m = self.arg_value(&a, 0)?;
            let ecc = self.arg_value(&a, 1)?;
            let ms = a[0].map_or(e.span, |x| x.span);
            let es = a[1].map_or(e.span, |x| x.span);
            let mv = match m.bind(Dim::MASS) {
                Ok(v) => v,
                Err(_) => return self.mismatch(ms, "an unbalance mass", Dim::MASS, m.dim),
            };
            let ev = match ecc.bind(Dim::LENGTH) {
                Ok(v) => v,
                Err(_) => return self.mismatch(es, "an eccentricity", Dim::LENGTH, ecc.dim),
            };
            (mv * ev, 2, 3, a)
        };
        let omega = self.frequency_arg(&a, speed_i)?;
        let phase = self.phase_arg(&a, phase_i)?;
        Ok(sig(
            Signal::Unbalance {
                moment,
                omega,
                phase,
            },
            Dim::FORCE,
        ))
    }

    fn frequency_arg(&mut self, a: &[Option<&Expr>], i: usize) -> R<f64> {
        let q = self.arg_value(a, i)?;
        let span = a[i].map_or(Span::default(), |x| x.span);
        let slot = Dim::new(0, 0, -1, 1);
        match q.bind(slot) {
            // A sine of negative frequency is the sine of the positive one, mirrored:
            // A sin(-w t + phi) = A sin(w t + 180 deg - phi). A frequency or a speed is a
            // size, so a negative one is refused and the equivalent form offered.
            Ok(w) if w < 0.0 => {
                let text = a[i].map_or(String::new(), positive_text);
                self.err(EvalError::Negative {
                    span,
                    message: "a frequency is negative".into(),
                    label: format!("{} rad/s", short(w)),
                    help: format!(
                        "a frequency or speed is 0 or more: write `{text}`; \
                         A sin(-w t + phase) is the motion A sin(w t + 180 deg - phase)"
                    ),
                })
            }
            Ok(w) => Ok(w),
            Err(_) => self.mismatch(span, "a frequency", slot, q.dim),
        }
    }

    fn phase_arg(&mut self, a: &[Option<&Expr>], i: usize) -> R<f64> {
        let Some(e) = a.get(i).copied().flatten() else {
            return Ok(0.0);
        };
        let q = self.arg_value(a, i)?;
        if !q.dim.has_angle() && q.value != 0.0 {
            return self.err(EvalError::AngleRequired {
                span: e.span,
                slot: "a phase".into(),
                help: format!("write `{} deg` or `{} rad`", expr_text(e), expr_text(e)),
            });
        }
        match q.bind(Dim::RADIAN) {
            Ok(x) => Ok(x),
            Err(_) => self.mismatch(e.span, "a phase", Dim::RADIAN, q.dim),
        }
    }

    fn numeric_call(&mut self, e: &Expr, f: Func, function: &Ident, args: &[ast::Arg]) -> R<Value> {
        let arity = match f {
            Func::Atan2 => 2..=2,
            Func::Min | Func::Max => 1..=usize::MAX,
            _ => 1..=1,
        };
        if !arity.contains(&args.len()) {
            return self.err(EvalError::Argument {
                span: e.span,
                message: format!(
                    "`{}` takes {}",
                    function.text,
                    match f {
                        Func::Atan2 => "2 arguments",
                        Func::Min | Func::Max => "1 or more arguments",
                        _ => "1 argument",
                    }
                ),
                label: format!("{} given", args.len()),
                help: None,
            });
        }
        let mut vals = Vec::new();
        let mut any_signal = false;
        for a in args {
            let v = self.expr(&a.value)?;
            if matches!(v, Value::Signal(_)) {
                any_signal = true;
            }
            vals.push((v, a.value.span));
        }
        // Settle each argument's dimension and the result's.
        let mut dims = Vec::new();
        for (v, span) in &vals {
            match v.dim() {
                Some(d) => dims.push(d),
                None => return self.not_numeric(*span, v),
            }
        }
        let (arg_slot, out_dim): (Option<Dim>, Dim) = match f {
            Func::Sin | Func::Cos | Func::Tan => (Some(Dim::RADIAN), Dim::NONE),
            Func::Exp | Func::Ln => (Some(Dim::NONE), Dim::NONE),
            Func::Sqrt => (None, dims[0].pow(Ratio::new(1, 2).unwrap_or(Ratio::ONE))),
            Func::Abs => (None, dims[0]),
            Func::Heaviside => (None, Dim::NONE),
            Func::Atan2 | Func::Min | Func::Max => {
                for (i, d) in dims.iter().enumerate().skip(1) {
                    if Quantity::new(1.0, dims[0])
                        .add(Quantity::new(1.0, *d))
                        .is_err()
                    {
                        return self.err(EvalError::Mismatch {
                            span: vals[i].1,
                            context: format!(
                                "the arguments of `{}` share one dimension",
                                function.text
                            ),
                            expected: unit_label(dims[0]),
                            found: unit_label(*d),
                            help: None,
                        });
                    }
                }
                (
                    None,
                    if f == Func::Atan2 {
                        Dim::RADIAN
                    } else {
                        dims[0]
                    },
                )
            }
        };
        // Scale factors that bring each argument to its slot (cycles to radians, etc.).
        let mut factors = Vec::new();
        for (i, d) in dims.iter().enumerate() {
            let factor = match arg_slot {
                Some(slot) => match Quantity::new(1.0, *d).bind(slot) {
                    Ok(x) => x,
                    Err(_) => {
                        let what = match f {
                            Func::Sin | Func::Cos | Func::Tan => {
                                "the argument of a trigonometric function (an angle)"
                            }
                            _ => "the argument of `exp`/`ln` (a plain number)",
                        };
                        return self.mismatch(vals[i].1, what, slot, *d);
                    }
                },
                None if matches!(f, Func::Atan2 | Func::Min | Func::Max) => {
                    Quantity::new(1.0, *d).cycles_to_radians().value
                        / Quantity::new(1.0, dims[0]).cycles_to_radians().value
                }
                None => 1.0,
            };
            factors.push(factor);
        }
        if any_signal {
            let args: Vec<TimeExpr> = vals
                .into_iter()
                .zip(&factors)
                .map(|((v, _), &k)| {
                    let t = match v {
                        Value::Signal(s) => to_texpr(s.signal),
                        Value::Quantity(q) => TimeExpr::Const { value: q.value },
                        _ => TimeExpr::Const { value: 0.0 },
                    };
                    if k == 1.0 {
                        t
                    } else {
                        TimeExpr::Binary {
                            op: BinaryOpS::Mul,
                            lhs: Box::new(TimeExpr::Const { value: k }),
                            rhs: Box::new(t),
                        }
                    }
                })
                .collect();
            return Ok(sig(
                Signal::Expr(Box::new(TimeExpr::Call { function: f, args })),
                out_dim,
            ));
        }
        let xs: Vec<f64> = vals
            .iter()
            .zip(&factors)
            .map(|((v, _), k)| match v {
                Value::Quantity(q) => q.value * k,
                _ => 0.0,
            })
            .collect();
        let domain_ok = match f {
            Func::Sqrt => xs[0] >= 0.0,
            Func::Ln => xs[0] > 0.0,
            _ => true,
        };
        if !domain_ok {
            return self.err(EvalError::Domain {
                span: vals[0].1,
                message: format!(
                    "`{}` of a {} number",
                    function.text,
                    if xs[0] == 0.0 { "zero" } else { "negative" }
                ),
                label: format!("this is {}", format_quantity(Quantity::new(xs[0], dims[0]))),
            });
        }
        let y = f.apply(&xs);
        if !y.is_finite() {
            return self.err(EvalError::Domain {
                span: e.span,
                message: format!("`{}` gives no finite number here", function.text),
                label: "here".into(),
            });
        }
        // min/max keep the first argument's angle kind; the values were brought to it.
        let y = if matches!(f, Func::Min | Func::Max) {
            y / Quantity::new(1.0, dims[0]).cycles_to_radians().value
                * Quantity::new(1.0, dims[0]).cycles_to_radians().value
        } else {
            y
        };
        Ok(Value::Quantity(Quantity::new(y, out_dim)))
    }

    fn table(&mut self, e: &Expr, args: &[ast::Arg]) -> R<Value> {
        let a = self.args(e, "table", args, &["file"], 1)?;
        let Some(pe) = a[0] else { return Err(Reported) };
        let Value::Str(path) = self.expr(pe)? else {
            return self.err(EvalError::Argument {
                span: pe.span,
                message: "`table` takes a file name in quotes".into(),
                label: "not a string".into(),
                help: Some("e.g. `table(\"force.csv\")`".into()),
            });
        };
        let text = match self.opts.files.read(&path) {
            Ok(t) => t,
            Err(reason) => {
                return self.err(EvalError::Table {
                    span: pe.span,
                    path,
                    reason,
                })
            }
        };
        match read_table(&text) {
            Ok((times, values, dim)) => Ok(sig(Signal::Table { times, values }, dim)),
            Err(reason) => self.err(EvalError::Table {
                span: pe.span,
                path,
                reason,
            }),
        }
    }
}

/// A number in six significant figures without trailing zeros (`-0.05`, `1e-3`), for a
/// message that repeats a value back.
fn short(x: f64) -> String {
    let s = crate::units::format_sig(x, 6);
    let (mantissa, exp) = match s.find('e') {
        Some(i) => s.split_at(i),
        None => (s.as_str(), ""),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa.trim_end_matches('0').trim_end_matches('.')
    } else {
        mantissa
    };
    format!("{mantissa}{exp}")
}

/// An expression as written, without its leading minus (`-5 %` -> `5 %`); any other
/// expression (a name holding a negative value) negated as `-(...)`.
fn positive_text(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Neg(inner) => expr_text(inner),
        ExprKind::Number { .. } => expr_text(e).trim_start_matches('-').to_string(),
        _ => format!("-({})", expr_text(e)),
    }
}

fn sig(signal: Signal, dim: Dim) -> Value {
    Value::Signal(TypedSignal { signal, dim })
}

fn to_texpr(s: Signal) -> TimeExpr {
    match s {
        Signal::Constant { value } => TimeExpr::Const { value },
        Signal::Expr(e) => *e,
        other => TimeExpr::Signal { signal: other },
    }
}

/// p as a small fraction, when it is one (the exponents a unit can take).
pub(super) fn to_ratio(p: f64) -> Option<Ratio> {
    for den in 1..=12 {
        let n = p * den as f64;
        if (n - n.round()).abs() < 1e-9 && n.abs() < 1e6 {
            return Ratio::new(n.round() as i32, den);
        }
    }
    None
}

fn mentions_pi(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Name(id) => id.text == "pi",
        ExprKind::Binary {
            op: BinaryOp::Mul,
            lhs,
            rhs,
        } => mentions_pi(lhs) || mentions_pi(rhs),
        _ => false,
    }
}

/// A unit as a user reads it: `N/m`, or `a plain number`.
pub fn unit_label(d: Dim) -> String {
    if d.is_none() {
        "a plain number".into()
    } else {
        format!("`{}`", unit_string(d))
    }
}

/// The text an expression was written as, rebuilt (for messages).
pub fn expr_text(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number { text, unit, .. } => match unit {
            Some(u) => format!("{text} {}", u.text),
            None => text.clone(),
        },
        ExprKind::Name(id) => id.text.clone(),
        ExprKind::Time => "t".into(),
        ExprKind::Str(s) => format!("\"{s}\""),
        ExprKind::Neg(a) => format!("-{}", expr_text(a)),
        ExprKind::Binary { op, lhs, rhs } => {
            // Parentheses only where precedence needs them: `c/(2*mu*m1*wa)`.
            let prec = |op: BinaryOp| match op {
                BinaryOp::Add | BinaryOp::Sub => 1,
                BinaryOp::Mul | BinaryOp::Div => 2,
                BinaryOp::Pow => 3,
            };
            let wrap = |x: &Expr, right: bool| {
                let needs = match &x.kind {
                    ExprKind::Binary { op: inner, .. } => {
                        let (pi, po) = (prec(*inner), prec(*op));
                        pi < po
                            || (pi == po && right && matches!(op, BinaryOp::Sub | BinaryOp::Div))
                            || (pi == po && !right && *op == BinaryOp::Pow)
                    }
                    // `(50 rad/s)^2`, not `50 rad/s^2`: a unit run would swallow the power.
                    ExprKind::Number { unit: Some(_), .. } | ExprKind::Neg(_) => {
                        *op == BinaryOp::Pow && !right
                    }
                    _ => false,
                };
                if needs {
                    format!("({})", expr_text(x))
                } else {
                    expr_text(x)
                }
            };
            let sep = if matches!(op, BinaryOp::Add | BinaryOp::Sub) {
                " "
            } else {
                ""
            };
            format!(
                "{}{sep}{}{sep}{}",
                wrap(lhs, false),
                op.symbol(),
                wrap(rhs, true)
            )
        }
        ExprKind::Call { function, args } => format!(
            "{}({})",
            function.text,
            args.iter()
                .map(|a| match &a.name {
                    Some(n) => format!("{} = {}", n.text, expr_text(&a.value)),
                    None => expr_text(&a.value),
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
        ExprKind::Field { base, field } => format!("{}.{}", expr_text(base), field.text),
        ExprKind::Index { base, index } => format!("{}[{}]", expr_text(base), expr_text(index)),
        ExprKind::List(items) => format!(
            "[{}]",
            items.iter().map(expr_text).collect::<Vec<_>>().join(", ")
        ),
        ExprKind::Port(p) => match &p.base {
            ast::PortBase::Ground => "ground".into(),
            ast::PortBase::Named(n) => format!("{}@…", n.text),
        },
        ExprKind::Condition(c) => format!(
            "{} {} {}",
            c.path.text(),
            c.compare.symbol(),
            expr_text(&c.value)
        ),
    }
}

/// A CSV with a header naming units in brackets: `t [s], F [N]`.
fn read_table(text: &str) -> Result<(Vec<f64>, Vec<f64>, Dim), String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().ok_or("the file is empty")?;
    let cols: Vec<&str> = header.split(',').collect();
    if cols.len() != 2 {
        return Err("the header has two columns, e.g. `t [s], F [N]`".into());
    }
    let unit_of = |c: &str| -> Result<Quantity, String> {
        let open = c
            .find('[')
            .ok_or(format!("column `{}` has no unit in [ ]", c.trim()))?;
        // The closing bracket after the opening one (a stray `]` before `[` must not
        // make an inverted slice).
        let close = c[open + 1..]
            .find(']')
            .map(|i| open + 1 + i)
            .ok_or(format!("column `{}` has no closing ]", c.trim()))?;
        parse_unit(c[open + 1..close].trim()).map_err(|e| e.to_string())
    };
    let tu = unit_of(cols[0])?;
    let vu = unit_of(cols[1])?;
    if tu.dim != Dim::TIME {
        return Err("the first column is time".into());
    }
    let mut times = Vec::new();
    let mut values = Vec::new();
    for (n, l) in lines.enumerate() {
        let parts: Vec<&str> = l.split(',').collect();
        if parts.len() != 2 {
            return Err(format!("row {} has {} columns", n + 2, parts.len()));
        }
        let t: f64 = parts[0]
            .trim()
            .parse()
            .map_err(|_| format!("row {}: not a number", n + 2))?;
        let v: f64 = parts[1]
            .trim()
            .parse()
            .map_err(|_| format!("row {}: not a number", n + 2))?;
        let t = t * tu.value;
        if times.last().is_some_and(|&p| t < p) {
            return Err(format!("row {}: times must increase", n + 2));
        }
        times.push(t);
        values.push(v * vu.value);
    }
    if times.is_empty() {
        return Err("the file has no rows".into());
    }
    Ok((times, values, vu.dim))
}

#[cfg(test)]
mod tests {
    use super::read_table;

    #[test]
    fn table_headers_are_read_or_refused_without_panicking() {
        let (t, v, _) = read_table("t [s], F [N]\n0, 1\n0.5, 2\n").unwrap();
        assert_eq!((t, v), (vec![0.0, 0.5], vec![1.0, 2.0]));
        // A `]` before the `[` once made an inverted slice.
        let e = read_table("t [s], F] [N\n0, 1\n").unwrap_err();
        assert!(e.contains("no closing ]"), "{e}");
        assert!(read_table("t [s], F\n0, 1\n").is_err());
    }
}
