//! Studies: analyses that re-run other analyses with a parameter changed (`design`,
//! `sweep`). A study never re-evaluates anything itself: it asks the caller's [`Trials`]
//! (the driver's session, which holds the parse) to run the file again with values bound to
//! its `let`s, and reads the trial's results by path, as `expect` does. So a study works on
//! copies: the file's own analyses and expects keep the file's values (design rule 3).

pub mod design;
pub mod grid;
mod pair;
pub mod sweep;

use crate::analysis::error::AnalysisError;
use crate::analysis::expect::resolve_path;
use crate::analysis::Run;
use crate::eval::{AnalysisDef, AnalysisRef, OptionValue, Program, ShowItem, Value};
use crate::syntax::Span;
use crate::units::{Dim, Quantity};

/// What a study asks of its caller: the file run again with `values` in place of its
/// `let`s (after any `--set`), running only the analyses whose statements are at `keep`.
pub trait Trials: Sync {
    fn run(&self, values: &[(String, Value)], keep: &[Span]) -> Trial;
    /// `program` (already evaluated: nothing is re-evaluated) built with this member mesh,
    /// then the analyses `analyses` gives for its number of coordinates run on it, no
    /// expect checked: `analysis convergence`'s finite-element runs.
    fn meshed(
        &self,
        program: &Program,
        mesh: crate::model::member::Mesh,
        analyses: &dyn Fn(usize) -> Vec<AnalysisDef>,
    ) -> Trial;
}

/// A value read at a trial (its number and unit), or why there is none.
pub type Reading = Result<(f64, Dim), String>;

/// One trial run: the re-evaluated program (none when evaluation failed, and for a
/// `Trials::meshed` run, whose caller holds the program), the runs of the
/// kept analyses, and the codes of the errors that stopped any stage or analysis.
pub struct Trial {
    pub program: Option<Program>,
    pub runs: Vec<Run>,
    pub errors: Vec<String>,
}

impl Trial {
    /// This study's own statement as the trial evaluated it (its right sides and ranges
    /// take the trial's values).
    pub fn def(&self, span: Span) -> Option<&AnalysisDef> {
        self.program
            .as_ref()?
            .analyses
            .iter()
            .find(|a| a.span == span)
    }
}

/// The spans of the analyses a study re-runs: those named by `analysis = KIND | "label" |
/// [...]`, by default every analysis of the file that is not a study (design rule 4).
pub fn selected(ctx_program: &Program, def: &AnalysisDef) -> Result<Vec<Span>, AnalysisError> {
    // What runs the model again itself (a study, a convergence) is never re-run by a study:
    // inside a trial there is no session to ask.
    let is_study = crate::analysis::registry::uses_session;
    let Some(OptionValue::Analyses(refs)) = def.option("analysis") else {
        let keep: Vec<Span> = ctx_program
            .analyses
            .iter()
            .filter(|a| !is_study(a))
            .map(|a| a.span)
            .collect();
        if keep.is_empty() {
            return Err(AnalysisError::Design {
                span: def.span,
                message: format!("`analysis {}` has no analysis to re-run", def.kind.word()),
                label: "nothing to vary".into(),
                help: Some("add the analysis whose results the requirements name".into()),
            });
        }
        return Ok(keep);
    };
    let mut keep = Vec::new();
    for r in refs {
        let found: Vec<&AnalysisDef> = match r {
            AnalysisRef::Kind(k) => ctx_program
                .analyses
                .iter()
                .filter(|a| a.kind.word() == k.text)
                .collect(),
            AnalysisRef::Label(l, _) => ctx_program
                .analyses
                .iter()
                .filter(|a| a.label.as_deref() == Some(l.as_str()))
                .collect(),
        };
        let span = match r {
            AnalysisRef::Kind(k) => k.span,
            AnalysisRef::Label(_, s) => *s,
        };
        if found.is_empty() {
            return Err(AnalysisError::Design {
                span,
                message: "the file has no such analysis".into(),
                label: "nothing to re-run".into(),
                help: None,
            });
        }
        if let AnalysisRef::Label(l, _) = r {
            if found.len() > 1 {
                return Err(AnalysisError::Design {
                    span,
                    message: format!("{} analyses are labelled \"{l}\"", found.len()),
                    label: "which one?".into(),
                    help: Some("a study names analyses by labels unique in the file".into()),
                });
            }
        }
        for a in found {
            if is_study(a) {
                return Err(AnalysisError::Design {
                    span,
                    message: "a study never re-runs a design, a sweep or a convergence".into(),
                    label: "a study".into(),
                    help: None,
                });
            }
            if !keep.contains(&a.span) {
                keep.push(a.span);
            }
        }
    }
    Ok(keep)
}

/// The caller's trials: a study run without a session to re-run the file is vib's bug.
pub fn trials_of<'a>(
    ctx: &crate::analysis::Context<'a>,
    def: &AnalysisDef,
) -> Result<&'a dyn Trials, AnalysisError> {
    ctx.trials().ok_or_else(|| AnalysisError::Internal {
        span: def.kind_span,
        message: format!(
            "`analysis {}` ran without a session to re-run the file",
            def.kind.word()
        ),
    })
}

/// A log spacing over a range that does not stay above 0 is refused.
pub fn log_needs_positive(def: &AnalysisDef, p: &Parameter) -> AnalysisError {
    AnalysisError::Design {
        span: crate::analysis::options::span(def, "spacing").unwrap_or(p.span),
        message: "a log spacing needs a range above 0".into(),
        label: "log from a value <= 0".into(),
        help: Some("start `from` above 0, or use `spacing = linear`".into()),
    }
}

/// A varied parameter: its `let`, the unit its file value is written in (trial values are
/// given in it, so a speed in rpm stays one), and the range.
#[derive(Clone, Debug)]
pub struct Parameter {
    pub name: String,
    pub dim: Dim,
    pub from: f64,
    pub to: f64,
    pub span: Span,
}

impl Parameter {
    pub fn quantity(&self, x: f64) -> Quantity {
        Quantity::new(x, self.dim)
    }
    pub fn value(&self, x: f64) -> Value {
        Value::Quantity(self.quantity(x))
    }
}

/// `q` in the unit of `like` (the parameter's file value): equal dimensions as they are;
/// cycles and radians settled through SI when they differ (`from = 35 rad/s` for a `let`
/// in rpm).
pub fn in_unit_of(q: Quantity, like: Quantity) -> Option<f64> {
    if q.dim == like.dim {
        return Some(q.value);
    }
    let a = q.cycles_to_radians();
    let b = like.cycles_to_radians();
    if !a.dim.same_ignoring_angles(b.dim) || like.value == 0.0 && b.value != 0.0 {
        return None;
    }
    // b.value / like.value is the factor from the let's unit to SI.
    let factor = if like.value != 0.0 {
        b.value / like.value
    } else {
        Quantity::new(1.0, like.dim).cycles_to_radians().value
    };
    Some(a.value / factor)
}

/// The parameters of `vary` with `from`/`to` (one value each, or a list of one per
/// parameter), checked against the `let`s they replace.
pub fn parameters(program: &Program, def: &AnalysisDef) -> Result<Vec<Parameter>, AnalysisError> {
    let study = def.kind.word();
    let Some(OptionValue::Lets(names)) = def.option("vary") else {
        return Err(AnalysisError::Design {
            span: def.span,
            message: format!("`analysis {study}` needs `vary`"),
            label: "no `vary`".into(),
            help: Some("e.g. `vary = k, from = 1e4 N/m, to = 1e6 N/m`".into()),
        });
    };
    let ends = |key: &str| -> Result<Vec<(Quantity, Span)>, AnalysisError> {
        let missing = || AnalysisError::Design {
            span: def.span,
            message: format!("`analysis {study}` needs `{key}`"),
            label: format!("no `{key}`"),
            help: Some("e.g. `from = 1 kg, to = 100 kg`".into()),
        };
        let not_number = |span: Span, v: &Value| AnalysisError::Design {
            span,
            message: format!("`{key}` is a value of the varied parameter"),
            label: format!("this is {}", v.describe()),
            help: None,
        };
        let one = |v: &Value, span: Span| match v {
            Value::Quantity(q) => Ok((*q, span)),
            other => Err(not_number(span, other)),
        };
        match def.option(key) {
            None => Err(missing()),
            Some(OptionValue::Value(v)) => match &v.value {
                Value::List(items) => Ok(items.iter().map(|q| (*q, v.span)).collect()),
                other => Ok(vec![one(other, v.span)?]),
            },
            Some(OptionValue::Values(vs)) => vs.iter().map(|v| one(&v.value, v.span)).collect(),
            Some(other) => Err(not_number(
                other.span().unwrap_or(def.span),
                &Value::Str(String::new()),
            )),
        }
    };
    let from = ends("from")?;
    let to = ends("to")?;
    for (key, list) in [("from", &from), ("to", &to)] {
        if list.len() != names.len() {
            return Err(AnalysisError::Design {
                span: list.first().map_or(def.span, |x| x.1),
                message: format!(
                    "`{key}` has {} value(s) for {} varied parameter(s)",
                    list.len(),
                    names.len()
                ),
                label: "one per parameter".into(),
                help: Some("with `vary = [a, b]`, write `from = [a0, b0], to = [a1, b1]`".into()),
            });
        }
    }
    let mut out = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let Some(Value::Quantity(like)) = program.parameter(&name.text) else {
            return Err(AnalysisError::Design {
                span: name.span,
                message: format!("`{}` is not a `let` holding a number", name.text),
                label: "not a parameter".into(),
                help: None,
            });
        };
        let convert = |(q, span): (Quantity, Span)| {
            in_unit_of(q, *like).ok_or_else(|| AnalysisError::Design {
                span,
                message: format!(
                    "`{}` is {}, this is {}",
                    name.text,
                    crate::eval::unit_label(like.dim),
                    crate::eval::unit_label(q.dim)
                ),
                label: "wrong unit".into(),
                help: Some("`from` and `to` have the unit of the `let` they replace".into()),
            })
        };
        let a = convert(from[i])?;
        let b = convert(to[i])?;
        if a.partial_cmp(&b) != Some(std::cmp::Ordering::Less) {
            return Err(AnalysisError::Design {
                span: to[i].1,
                message: format!("`to` is not above `from` for `{}`", name.text),
                label: "empty range".into(),
                help: None,
            });
        }
        out.push(Parameter {
            name: name.text.clone(),
            dim: like.dim,
            from: a,
            to: b,
            span: name.span,
        });
    }
    Ok(out)
}

/// The value a path names in a trial, as `expect` reads it.
pub fn read_path(trial: &Trial, path: &crate::syntax::Path) -> Reading {
    let Some(program) = &trial.program else {
        return Err(trial.errors.first().cloned().unwrap_or_default());
    };
    resolve_path(program, &trial.runs, path).map_err(|e| {
        use miette::Diagnostic;
        e.code().map(|c| c.to_string()).unwrap_or_default()
    })
}

/// One `show` item's value at a trial: a path read from its results, an expression as the
/// trial evaluated it (`Err` with the reason when it cannot be had).
pub fn shown(trial: &Trial, span: Span, k: usize) -> Reading {
    let Some(def) = trial.def(span) else {
        return Err(trial.errors.first().cloned().unwrap_or_default());
    };
    let Some(OptionValue::Items(items)) = def.option("show") else {
        return Err("no show".into());
    };
    match items.get(k) {
        Some(ShowItem::Path(p)) => read_path(trial, p),
        Some(ShowItem::Value { value, .. }) => match &value.value {
            Value::Quantity(q) => {
                let q = if q.dim.cycle.is_positive() {
                    q.cycles_to_radians()
                } else {
                    *q
                };
                Ok((q.value, q.dim))
            }
            other => Err(format!("{} is not a number", other.describe())),
        },
        None => Err("no such item".into()),
    }
}

/// The text of each `show` item, as written.
pub fn show_texts(def: &AnalysisDef) -> Vec<String> {
    match def.option("show") {
        Some(OptionValue::Items(items)) => items
            .iter()
            .map(|i| match i {
                ShowItem::Path(p) => p.text(),
                ShowItem::Value { text, .. } => text.clone(),
            })
            .collect(),
        _ => Vec::new(),
    }
}
