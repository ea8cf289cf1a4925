//! `analysis design`: the values of one `let` for which requirements on results hold
//! (`minimize`, `maximize`, `all` admissible intervals), or at which equations hold
//! (`solve`), found on a grid of trial runs and refined by bisection (design rules 4-9 of
//! the language reference). Every answer is verified by a forward run whose requirement
//! values are reported.

use super::grid;
use super::{parameters, read_path, selected, show_texts, shown, Parameter, Trial, Trials};
use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::options::{self, option_words, Words};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, ConditionDef, OptionValue, RangeValues, Takes, Value};
use crate::syntax::{Compare, Span};
use crate::units::{format_quantity, Dim, Quantity};
use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

pub struct Design;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    Minimize,
    Maximize,
    All,
    Solve,
}

option_words!(Goal {
    "minimize" => Goal::Minimize,
    "maximize" => Goal::Maximize,
    "all" => Goal::All,
    "solve" => Goal::Solve,
});

impl Goal {
    pub fn word(self) -> &'static str {
        match self {
            Goal::Minimize => "minimize",
            Goal::Maximize => "maximize",
            Goal::All => "all",
            Goal::Solve => "solve",
        }
    }
}

pub use crate::analysis::frequency::frf::Spacing;

/// Bisection of an admissibility change and of an equation's root: 1e-9 relative (rule 6).
const BISECT_REL: f64 = 1e-9;
/// An `=` holds within this relative difference (rule 9).
const EQUAL_REL: f64 = 1e-6;
/// The worst point of a `for` range is refined to this relative width (rule 5).
const RANGE_REL: f64 = 1e-6;

impl Analysis for Design {
    fn word(&self) -> &'static str {
        "design"
    }

    fn uses_session(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("vary", Takes::Lets),
            ("from", Takes::Values),
            ("to", Takes::Values),
            ("require", Takes::Conditions),
            ("goal", Takes::Words(Goal::WORDS)),
            ("points", EXPRESSION),
            ("for_points", EXPRESSION),
            ("spacing", Takes::Words(Spacing::WORDS)),
            ("analysis", Takes::Analyses),
            ("show", Takes::Items),
        ]
    }

    fn takes_friction(&self) -> bool {
        // Whatever it re-runs says for itself whether friction enters.
        true
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let trials = super::trials_of(ctx, def)?;
        let r = run(ctx, trials, def)?;
        if r.found() == 0 {
            ctx.warn(AnalysisWarning::NoSolution {
                span: def.span,
                resolution: r.resolution.clone(),
                help: "widen the range (`from`, `to`), add `points`, or relax a requirement".into(),
            });
        }
        let q = quantities(&r);
        let untrusted = r
            .verification
            .iter()
            .filter(|c| !c.holds)
            .map(|c| {
                format!(
                    "the verification run at the design value does not meet `{}`",
                    c.text
                )
            })
            .collect();
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

/// One requirement as checked at the design value.
#[derive(Clone, Debug)]
pub struct Checked {
    pub text: String,
    pub lhs: f64,
    pub rhs: f64,
    pub dim: Dim,
    pub compare: Compare,
    pub holds: bool,
    /// For a requirement over a range: the range parameter, and where its worst case is.
    pub worst_at: Option<(String, Quantity)>,
}

#[derive(Clone, Debug)]
pub struct Interval {
    pub lower: f64,
    pub upper: f64,
    pub lower_bound: bool,
    pub upper_bound: bool,
}

#[derive(Clone, Debug)]
pub struct DesignResult {
    /// One or two varied parameters.
    pub parameters: Vec<Parameter>,
    pub goal: Goal,
    pub points: usize,
    pub log: bool,
    /// "a step of 4.95 kg" or "a ratio of 1.035 between points".
    pub resolution: String,
    /// Admissible intervals of the (one) parameter.
    pub intervals: Vec<Interval>,
    /// Each solution: one value per parameter.
    pub solutions: Vec<Vec<f64>>,
    /// The optimum (minimize/maximize: with two parameters, the best second one there) or
    /// the first solution, one value per parameter.
    pub value: Option<Vec<f64>>,
    /// Where the verification run was made.
    pub verified_at: Option<Vec<f64>>,
    pub verification: Vec<Checked>,
    pub shown: Vec<(String, super::Reading)>,
    pub trials: usize,
    /// Trial diagnostics by code (rule 8).
    pub failures: Vec<(String, usize)>,
    pub requirements: Vec<String>,
}

impl DesignResult {
    /// How many answers: intervals for `all`, solutions for `solve`, 1 or 0 otherwise.
    pub fn found(&self) -> usize {
        match self.goal {
            Goal::All => self.intervals.len(),
            Goal::Solve => self.solutions.len(),
            _ => usize::from(self.value.is_some()),
        }
    }
}

/// What a trial says of the requirements at one point of the parameters.
#[derive(Clone, Debug)]
pub(super) struct Measure {
    /// The largest normalized violation of the inequalities (and of `=` outside `solve`):
    /// admissible when <= 0; infinite when a trial failed or a path has no value.
    pub violation: f64,
    /// The `=` conditions' normalized residuals (`solve`), in order; NaN without a value.
    pub residuals: Vec<f64>,
}

pub(super) struct Search<'a> {
    trials: &'a dyn Trials,
    span: Span,
    params: &'a [Parameter],
    keep: Vec<Span>,
    conditions: Vec<ConditionDef>,
    goal: Goal,
    for_points: usize,
    count: Cell<usize>,
    failures: RefCell<BTreeMap<String, usize>>,
}

/// (lhs - rhs) scaled by |rhs| (by 1 when rhs is 0), signed so that > 0 violates.
fn violation(compare: Compare, lhs: f64, rhs: f64) -> f64 {
    let scale = if rhs != 0.0 { rhs.abs() } else { 1.0 };
    let v = match compare {
        Compare::AtMost | Compare::Below => (lhs - rhs) / scale,
        Compare::AtLeast | Compare::Above => (rhs - lhs) / scale,
        Compare::Equal => (lhs - rhs).abs() / scale - EQUAL_REL,
    };
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

impl Search<'_> {
    fn trial(&self, xs: &[f64], extra: Option<(&str, Value)>) -> Trial {
        self.count.set(self.count.get() + 1);
        // The estimate made before the search leaves out the bisections: past the limit
        // every further trial fails at once, and the design says it stopped.
        if self.count.get() > crate::limits::active().max_trials {
            return Trial {
                program: None,
                runs: Vec::new(),
                errors: vec!["vib::design::setup".into()],
            };
        }
        let mut values: Vec<(String, Value)> = self
            .params
            .iter()
            .zip(xs)
            .map(|(p, &x)| (p.name.clone(), p.value(x)))
            .collect();
        if let Some((n, v)) = extra {
            values.push((n.to_string(), v));
        }
        let t = self.trials.run(&values, &self.keep);
        if !t.errors.is_empty() {
            let mut f = self.failures.borrow_mut();
            for code in &t.errors {
                *f.entry(code.clone()).or_insert(0) += 1;
            }
        }
        t
    }

    /// Condition `k` at one trial: (lhs, rhs, dim), or why not.
    fn sides(&self, trial: &Trial, k: usize) -> Result<(f64, f64, Dim), String> {
        let (lhs, dim) = read_path(trial, &self.conditions[k].path)?;
        let def = trial.def(self.span).ok_or("no design")?;
        let Some(OptionValue::Conditions(cs)) = def.option("require") else {
            return Err("no require".into());
        };
        let c = cs.get(k).ok_or("no condition")?;
        let rhs = match &c.value.value {
            Value::Quantity(q) => q.bind(dim).map_err(|_| "vib::expect::unit".to_string())?,
            _ => return Err("vib::expect::unit".into()),
        };
        Ok((lhs, rhs, dim))
    }

    /// The values of a range parameter a condition runs over, in the unit of its `let`.
    fn range_values(
        &self,
        trial: &Trial,
        k: usize,
    ) -> Result<(String, Dim, Vec<f64>, bool), String> {
        let def = trial.def(self.span).ok_or("no design")?;
        let Some(OptionValue::Conditions(cs)) = def.option("require") else {
            return Err("no require".into());
        };
        let r = cs.get(k).and_then(|c| c.range.as_ref()).ok_or("no range")?;
        let program = trial.program.as_ref().ok_or("no program")?;
        let Some(Value::Quantity(like)) = program.parameter(&r.name.text) else {
            return Err(format!("`{}` is not a number", r.name.text));
        };
        let conv = |q: Quantity| {
            super::in_unit_of(q, *like).ok_or_else(|| "vib::design::unit".to_string())
        };
        match &r.values {
            RangeValues::Between(a, b) => {
                let (a, b) = (conv(a.value)?, conv(b.value)?);
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                Ok((
                    r.name.text.clone(),
                    like.dim,
                    grid::points(a, b, self.for_points, false),
                    true,
                ))
            }
            RangeValues::List(items) => Ok((
                r.name.text.clone(),
                like.dim,
                items
                    .iter()
                    .map(|q| conv(q.value))
                    .collect::<Result<_, _>>()?,
                false,
            )),
        }
    }

    /// The worst violation of condition `k` over its range at parameter value `x`, with
    /// where it is (rule 5: the grid, then golden section around each interior maximum).
    fn over_range(&self, xs: &[f64], base: &Trial, k: usize) -> (f64, Option<(String, Quantity)>) {
        let Ok((name, dim, ws, continuous)) = self.range_values(base, k) else {
            return (f64::INFINITY, None);
        };
        let compare = self.conditions[k].compare;
        let at = |w: f64| -> f64 {
            let t = self.trial(xs, Some((&name, Value::Quantity(Quantity::new(w, dim)))));
            match self.sides(&t, k) {
                Ok((l, r, _)) => violation(compare, l, r),
                Err(_) => f64::INFINITY,
            }
        };
        let vs: Vec<f64> = ws.iter().map(|&w| at(w)).collect();
        let mut worst = (f64::NEG_INFINITY, ws.first().copied().unwrap_or(0.0));
        for (i, (&w, &v)) in ws.iter().zip(&vs).enumerate() {
            if v > worst.0 {
                worst = (v, w);
            }
            if v == f64::INFINITY {
                return (v, Some((name, Quantity::new(w, dim))));
            }
            let interior = continuous && i > 0 && i + 1 < ws.len();
            if interior && v >= vs[i - 1] && v >= vs[i + 1] {
                let (wm, vm) = grid::golden_max(ws[i - 1], ws[i + 1], RANGE_REL, at);
                if vm > worst.0 {
                    worst = (vm, wm);
                }
            }
        }
        (worst.0, Some((name, Quantity::new(worst.1, dim))))
    }

    pub(super) fn measure(&self, xs: &[f64]) -> Measure {
        let base = self.trial(xs, None);
        let mut m = Measure {
            violation: f64::NEG_INFINITY,
            residuals: Vec::new(),
        };
        for (k, c) in self.conditions.iter().enumerate() {
            let equation = c.compare == Compare::Equal && self.goal == Goal::Solve;
            if c.range.is_some() {
                let (v, _) = self.over_range(xs, &base, k);
                m.violation = m.violation.max(v);
                continue;
            }
            match self.sides(&base, k) {
                Ok((l, r, _)) if equation => {
                    let scale = if r != 0.0 { r.abs() } else { 1.0 };
                    m.residuals.push((l - r) / scale);
                }
                Ok((l, r, _)) => m.violation = m.violation.max(violation(c.compare, l, r)),
                Err(_) if equation => m.residuals.push(f64::NAN),
                Err(_) => m.violation = f64::INFINITY,
            }
        }
        m
    }

    /// The first equation's residual (one-parameter `solve`).
    fn residual(&self, x: f64) -> f64 {
        self.measure(&[x])
            .residuals
            .first()
            .copied()
            .unwrap_or(f64::NAN)
    }

    /// Every requirement at `x`, for the report.
    pub(super) fn verify(&self, xs: &[f64]) -> (Vec<Checked>, Trial) {
        let base = self.trial(xs, None);
        let mut out = Vec::new();
        for (k, c) in self.conditions.iter().enumerate() {
            let text = condition_text(c);
            if c.range.is_some() {
                let (v, worst_at) = self.over_range(xs, &base, k);
                let (lhs, rhs, dim) = worst_at
                    .as_ref()
                    .and_then(|(name, w)| {
                        let t = self.trial(xs, Some((name, Value::Quantity(*w))));
                        self.sides(&t, k).ok()
                    })
                    .unwrap_or((f64::NAN, f64::NAN, Dim::NONE));
                out.push(Checked {
                    text,
                    lhs,
                    rhs,
                    dim,
                    compare: c.compare,
                    holds: v <= 0.0,
                    worst_at,
                });
                continue;
            }
            let (lhs, rhs, dim) = self
                .sides(&base, k)
                .unwrap_or((f64::NAN, f64::NAN, Dim::NONE));
            let holds = match c.compare {
                Compare::Equal => violation(Compare::Equal, lhs, rhs) <= 0.0,
                other => violation(other, lhs, rhs) <= 0.0,
            };
            out.push(Checked {
                text,
                lhs,
                rhs,
                dim,
                compare: c.compare,
                holds,
                worst_at: None,
            });
        }
        (out, base)
    }
}

pub fn condition_text(c: &ConditionDef) -> String {
    let mut s = format!(
        "{} {} {}",
        c.path.text(),
        c.compare.symbol(),
        match &c.value.value {
            Value::Quantity(q) => format_quantity(*q),
            other => other.describe(),
        }
    );
    if let Some(r) = &c.range {
        match &r.values {
            RangeValues::Between(a, b) => {
                s += &format!(
                    " for {} in {} .. {}",
                    r.name.text,
                    format_quantity(a.value),
                    format_quantity(b.value)
                )
            }
            RangeValues::List(items) => {
                s += &format!(
                    " for {} in [{}]",
                    r.name.text,
                    items
                        .iter()
                        .map(|q| format_quantity(q.value))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            }
        }
    }
    s
}

fn run(
    ctx: &Context,
    trials: &dyn Trials,
    def: &AnalysisDef,
) -> Result<DesignResult, AnalysisError> {
    let program = ctx.program;
    let params = parameters(program, def)?;
    let goal_given = matches!(def.option("goal"), Some(OptionValue::Word(_)));
    if !goal_given {
        return Err(AnalysisError::Design {
            span: def.span,
            message: "`analysis design` needs a `goal`".into(),
            label: "no `goal`".into(),
            help: Some("`goal = minimize`, `maximize`, `all` or `solve`".into()),
        });
    }
    let goal = options::choice(def, "goal", Goal::All)?;
    if params.len() > 2 {
        return Err(AnalysisError::Design {
            span: params[2].span,
            message: "a design varies one or two parameters".into(),
            label: "a third parameter".into(),
            help: Some("hold the others, or sweep one with `analysis sweep`".into()),
        });
    }
    if params.len() == 2 && goal == Goal::All {
        return Err(AnalysisError::Design {
            span: options::span(def, "goal").unwrap_or(def.span),
            message: "`goal = all` takes one varied parameter".into(),
            label: "two parameters".into(),
            help: Some("with two, ask for `minimize`, `maximize` or `solve`".into()),
        });
    }
    let Some(OptionValue::Conditions(conditions)) = def.option("require") else {
        return Err(AnalysisError::Design {
            span: def.span,
            message: "`analysis design` needs `require`".into(),
            label: "no requirement".into(),
            help: Some("e.g. `require = [harmonic.amplitude[m1] <= 2 mm]`".into()),
        });
    };
    for c in conditions {
        if let Some(r) = &c.range {
            if params.iter().any(|p| p.name == r.name.text) {
                return Err(AnalysisError::Design {
                    span: r.name.span,
                    message: format!("`{}` is a varied parameter", r.name.text),
                    label: "varied and ranged".into(),
                    help: Some("a `for` range runs over another `let`".into()),
                });
            }
        }
    }
    let equations = conditions
        .iter()
        .filter(|c| c.compare == Compare::Equal)
        .count();
    if goal == Goal::Solve && equations != params.len() {
        return Err(AnalysisError::Design {
            span: conditions.first().map_or(def.span, |c| c.span),
            message: format!(
                "`goal = solve` takes one `=` condition per varied parameter: {equations} for {}",
                params.len()
            ),
            label: "equations".into(),
            help: Some("write the equation as `PATH = VALUE`".into()),
        });
    }
    let keep = selected(program, def)?;
    let two = params.len() == 2;
    let default_points = if two { 41 } else { 201 };
    let points = options::count_from(def, "points", 2)?.map_or(default_points, |(n, _)| n);
    let for_points = options::count_from(def, "for_points", 2)?.map_or(41, |(n, _)| n);
    let ranged = conditions.iter().filter(|c| c.range.is_some()).count();
    let per_point = 1 + ranged * (for_points + 60);
    // Two parameters: a grid of points x points (solve), or points (p1) x (points + 40)
    // (the inner search over p2) with the bisection of p1.
    let grid_size = if two {
        points.saturating_mul(points + 40)
    } else {
        points
    };
    let estimate = grid_size.saturating_mul(per_point);
    if estimate > crate::limits::active().max_trials {
        return Err(AnalysisError::Design {
            span: options::span(def, "points").unwrap_or(def.span),
            message: format!(
                "this design would make about {estimate} trial runs (limit {})",
                crate::limits::active().max_trials
            ),
            label: "too many trials".into(),
            help: Some("lower `points` or `for_points`".into()),
        });
    }
    let p = &params[0];
    let log_of = |p: &Parameter| p.from > 0.0 && p.to / p.from >= 100.0;
    let given = match def.option("spacing") {
        Some(OptionValue::Word(_)) => Some(options::choice(def, "spacing", Spacing::Linear)?),
        _ => None,
    };
    let logs: Vec<bool> = params
        .iter()
        .map(|p| given.map_or(log_of(p), |s| s == Spacing::Log))
        .collect();
    if let Some(bad) = params.iter().zip(&logs).find(|(p, &l)| l && p.from <= 0.0) {
        return Err(super::log_needs_positive(def, bad.0));
    }
    let log = logs[0];
    let search = Search {
        trials,
        span: def.span,
        params: &params,
        keep,
        conditions: conditions.clone(),
        goal,
        for_points,
        count: Cell::new(0),
        failures: RefCell::new(BTreeMap::new()),
    };
    let resolution = params
        .iter()
        .zip(&logs)
        .map(|(p, &log)| {
            let n = (points - 1) as f64;
            let step = if log {
                format!(
                    "a ratio of {} between grid points",
                    crate::units::format_sig((p.to / p.from).powf(1.0 / n), 4)
                )
            } else {
                format!(
                    "a step of {}",
                    format_quantity(p.quantity((p.to - p.from) / n))
                )
            };
            if two {
                format!("{step} in {}", p.name)
            } else {
                step
            }
        })
        .collect::<Vec<_>>()
        .join(", ");
    let mut intervals = Vec::new();
    let mut solutions: Vec<Vec<f64>> = Vec::new();
    let value: Option<Vec<f64>>;
    if two {
        let found = super::pair::search(ctx, &search, &params, &logs, points, goal);
        value = found.value;
        solutions = found.solutions;
    } else {
        let xs = grid::points(p.from, p.to, points, log);
        let mut bar = ctx.progress("design", xs.len());
        let ms: Vec<Measure> = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                bar.tick(i);
                search.measure(&[x])
            })
            .collect();
        drop(bar);
        let admissible = |x: f64| search.measure(&[x]).violation <= 0.0;
        if goal == Goal::Solve {
            let r = |i: usize| ms[i].residuals.first().copied().unwrap_or(f64::NAN);
            for i in 0..xs.len() {
                let (ri, mi) = (r(i), ms[i].violation);
                if ri == 0.0 && mi <= 0.0 {
                    solutions.push(vec![xs[i]]);
                    continue;
                }
                if i + 1 == xs.len() {
                    break;
                }
                let rn = r(i + 1);
                if ri.is_nan() || rn.is_nan() || rn == 0.0 || (ri < 0.0) == (rn < 0.0) {
                    continue;
                }
                let x = grid::root(xs[i], xs[i + 1], ri, log, BISECT_REL, |x| {
                    search.residual(x)
                });
                let m = search.measure(&[x]);
                let res = m.residuals.first().copied().unwrap_or(f64::NAN);
                // A sign change through a pole, or a root where an inequality fails, is
                // no solution.
                if res.abs() <= EQUAL_REL && m.violation <= 0.0 {
                    solutions.push(vec![x]);
                }
            }
            solutions
                .dedup_by(|a, b| (a[0] - b[0]).abs() <= EQUAL_REL * a[0].abs().max(b[0].abs()));
        } else {
            let mut i = 0;
            while i < xs.len() {
                if ms[i].violation > 0.0 {
                    i += 1;
                    continue;
                }
                let lower_bound = i == 0;
                let lower = if lower_bound {
                    xs[0]
                } else {
                    grid::boundary(xs[i], xs[i - 1], log, BISECT_REL, admissible)
                };
                let mut j = i;
                while j + 1 < xs.len() && ms[j + 1].violation <= 0.0 {
                    j += 1;
                }
                let upper_bound = j + 1 == xs.len();
                let upper = if upper_bound {
                    xs[j]
                } else {
                    grid::boundary(xs[j], xs[j + 1], log, BISECT_REL, admissible)
                };
                intervals.push(Interval {
                    lower,
                    upper,
                    lower_bound,
                    upper_bound,
                });
                i = j + 1;
            }
        }
        value = match goal {
            Goal::Minimize => intervals.first().map(|iv| vec![iv.lower]),
            Goal::Maximize => intervals.last().map(|iv| vec![iv.upper]),
            Goal::Solve => solutions.first().cloned(),
            Goal::All => None,
        };
    }
    let verified_at = value
        .clone()
        .or_else(|| intervals.first().map(|iv| vec![iv.lower]));
    let (verification, shown_values) = match &verified_at {
        Some(xs) => {
            let (checks, trial) = search.verify(xs);
            let texts = show_texts(def);
            let shown_values = texts
                .iter()
                .enumerate()
                .map(|(k, t)| (t.clone(), shown(&trial, def.span, k)))
                .collect();
            (checks, shown_values)
        }
        None => (Vec::new(), Vec::new()),
    };
    if search.count.get() > crate::limits::active().max_trials {
        return Err(AnalysisError::Design {
            span: def.span,
            message: format!(
                "this design stopped after {} trial runs (the limit)",
                crate::limits::active().max_trials
            ),
            label: "too many trials".into(),
            help: Some("lower `points` or `for_points`, or narrow the range".into()),
        });
    }
    let failures: Vec<(String, usize)> = search.failures.borrow().clone().into_iter().collect();
    Ok(DesignResult {
        parameters: params.clone(),
        goal,
        points,
        log,
        resolution,
        intervals,
        solutions,
        value,
        verified_at,
        verification,
        shown: shown_values,
        trials: search.count.get(),
        failures,
        requirements: conditions.iter().map(condition_text).collect(),
    })
}

fn quantities(r: &DesignResult) -> Quantities {
    let p = &r.parameters[0];
    let mut q = Quantities::default();
    q.push("count", Node::value(r.found() as f64, Dim::NONE));
    let found: Vec<Vec<f64>> = match r.goal {
        Goal::Solve => r.solutions.clone(),
        _ => r.value.clone().into_iter().collect(),
    };
    if !found.is_empty() {
        q.push(
            "value",
            Node::labelled(
                r.parameters.iter().map(|p| p.name.clone()).collect(),
                r.parameters
                    .iter()
                    .enumerate()
                    .map(|(i, p)| Node::Solutions {
                        values: found.iter().map(|s| s[i]).collect(),
                        dim: p.dim,
                    })
                    .collect(),
            ),
        );
    }
    if !r.intervals.is_empty() {
        q.push(
            "lower",
            Node::values(
                &r.intervals.iter().map(|i| i.lower).collect::<Vec<_>>(),
                p.dim,
            ),
        );
        q.push(
            "upper",
            Node::values(
                &r.intervals.iter().map(|i| i.upper).collect::<Vec<_>>(),
                p.dim,
            ),
        );
        q.push(
            "interval",
            Node::list(
                r.intervals
                    .iter()
                    .map(|i| {
                        Node::labelled(
                            vec![p.name.clone()],
                            vec![Node::values(&[i.lower, i.upper], p.dim)],
                        )
                    })
                    .collect(),
            ),
        );
    }
    if !r.shown.is_empty() {
        q.push(
            "shown",
            Node::list(
                r.shown
                    .iter()
                    .map(|(_, v)| match v {
                        Ok((x, d)) => Node::value(*x, *d),
                        Err(why) => Node::Text(format!("failed: {why}")),
                    })
                    .collect(),
            ),
        );
    }
    if !r.verification.is_empty() {
        q.push(
            "requirement",
            Node::list(
                r.verification
                    .iter()
                    .map(|c| Node::value(c.lhs, c.dim))
                    .collect(),
            ),
        );
    }
    q
}
