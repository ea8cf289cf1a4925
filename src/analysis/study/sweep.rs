//! `analysis sweep`: result paths and expressions tabulated against one `let` (design rule
//! 10): each point is a trial run of the analyses the shown paths name.

use super::grid;
use super::{parameters, selected, show_texts, shown, Parameter, Trials};
use crate::analysis::error::AnalysisError;
use crate::analysis::options::{self, Words};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, ShowItem, Takes};

pub use crate::analysis::frequency::frf::Spacing;

pub struct Sweep;

#[derive(Clone, Debug)]
pub struct SweepResult {
    pub parameter: Parameter,
    pub values: Vec<f64>,
    /// Log-spaced points.
    pub log: bool,
    pub items: Vec<String>,
    /// `rows[j][k]`: item k at point j, or why it has no value there.
    pub rows: Vec<Vec<super::Reading>>,
}

impl Analysis for Sweep {
    fn word(&self) -> &'static str {
        "sweep"
    }

    fn uses_session(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("vary", Takes::Lets),
            ("from", Takes::Values),
            ("to", Takes::Values),
            ("points", EXPRESSION),
            ("spacing", Takes::Words(Spacing::WORDS)),
            ("analysis", Takes::Analyses),
            ("show", Takes::Items),
        ]
    }

    fn takes_friction(&self) -> bool {
        true
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let trials = super::trials_of(ctx, def)?;
        let r = run(ctx, trials, def)?;
        let mut q = Quantities::default();
        q.push("value", Node::values(&r.values, r.parameter.dim));
        q.push(
            "shown",
            Node::list(
                r.rows
                    .iter()
                    .map(|row| {
                        Node::list(
                            row.iter()
                                .map(|v| match v {
                                    Ok((x, d)) => Node::value(*x, *d),
                                    Err(why) => Node::Text(format!("failed: {why}")),
                                })
                                .collect(),
                        )
                    })
                    .collect(),
            ),
        );
        Ok(Solved::new(r, q))
    }
}

fn run(
    ctx: &Context,
    trials: &dyn Trials,
    def: &AnalysisDef,
) -> Result<SweepResult, AnalysisError> {
    let program = ctx.program;
    let params = parameters(program, def)?;
    if params.len() != 1 {
        return Err(AnalysisError::Design {
            span: params.get(1).map_or(def.span, |p| p.span),
            message: "a sweep varies one parameter".into(),
            label: "a second parameter".into(),
            help: Some("sweep one `let`; write a second sweep for the other".into()),
        });
    }
    let p = params[0].clone();
    let Some((points, _)) = options::count_from(def, "points", 2)? else {
        return Err(AnalysisError::Design {
            span: def.span,
            message: "`analysis sweep` needs `points`".into(),
            label: "no `points`".into(),
            help: Some("e.g. `points = 21`".into()),
        });
    };
    let Some(OptionValue::Items(items)) = def.option("show") else {
        return Err(AnalysisError::Design {
            span: def.span,
            message: "`analysis sweep` needs `show`".into(),
            label: "nothing to show".into(),
            help: Some("e.g. `show = [harmonic.amplitude[m1]]`".into()),
        });
    };
    for it in items {
        if let ShowItem::Path(path) = it {
            if matches!(path.root.text.as_str(), "design" | "sweep") {
                return Err(AnalysisError::Design {
                    span: path.span,
                    message: "a sweep shows the results of analyses that are not studies".into(),
                    label: "a study's result".into(),
                    help: Some("vary the design's own range instead".into()),
                });
            }
        }
    }
    if points > crate::limits::active().max_trials {
        return Err(AnalysisError::Design {
            span: options::span(def, "points").unwrap_or(def.span),
            message: format!(
                "a sweep makes at most {} trial runs",
                crate::limits::active().max_trials
            ),
            label: "too many points".into(),
            help: None,
        });
    }
    // By default the analyses whose kinds the shown paths name (rule 10).
    let keep = if def.option("analysis").is_some() {
        selected(program, def)?
    } else {
        let kinds: Vec<&str> = items
            .iter()
            .filter_map(|i| match i {
                ShowItem::Path(p) => Some(p.root.text.as_str()),
                ShowItem::Value { .. } => None,
            })
            .collect();
        program
            .analyses
            .iter()
            .filter(|a| kinds.contains(&a.kind.word()))
            .map(|a| a.span)
            .collect()
    };
    let spacing = options::choice(def, "spacing", Spacing::Linear)?;
    let log = spacing == Spacing::Log;
    if log && p.from <= 0.0 {
        return Err(super::log_needs_positive(def, &p));
    }
    let values = grid::points(p.from, p.to, points, log);
    let texts = show_texts(def);
    let mut bar = ctx.progress("sweep", values.len());
    let rows = values
        .iter()
        .enumerate()
        .map(|(j, &x)| {
            bar.tick(j);
            let t = trials.run(&[(p.name.clone(), p.value(x))], &keep);
            (0..texts.len()).map(|k| shown(&t, def.span, k)).collect()
        })
        .collect();
    Ok(SweepResult {
        parameter: p,
        values,
        log,
        items: texts,
        rows,
    })
}
