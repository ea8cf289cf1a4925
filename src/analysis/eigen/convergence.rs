//! `analysis convergence { count = N, elements = [2, 4, 8, ...] }`: the finite-element
//! natural frequencies of a model with members at several meshes beside the exact ones
//! (the dynamic-stiffness route of `exact.rs`), their relative error and the observed
//! order of convergence between successive meshes,
//! p_j = ln(|e_(j-1)| / |e_j|) / ln(N_j / N_(j-1)).
//!
//! Each mesh is a model of its own, built and run by the caller (`study::Trials::meshed`,
//! the driver's session) from the program as evaluated: nothing is re-evaluated, and the
//! analysis never reaches back into the model stage. Rigid-body modes (w = 0 in both) have
//! no relative error: they are counted and left out, so mode i here is the i-th elastic
//! mode.

use crate::analysis::eigen::modes::{ModesResult, MASS_MATRIX_WORDS};
use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, Takes, Value};
use crate::model::member::Mesh;
use crate::syntax::Span;
use crate::units::{Dim, Quantity};

pub struct Convergence;

/// The meshes compared when `elements` is not given: halving the element length four
/// times shows the order of each mode.
pub const DEFAULT_ELEMENTS: &[usize] = &[2, 4, 8, 16, 32];
const DEFAULT_COUNT: usize = 3;
/// A relative error this small is at the round-off of the solvers: no order is read from
/// it (a ratio of two round-off errors says nothing of the elements).
const ROUND_OFF: f64 = 1e-11;

#[derive(Debug)]
pub struct ConvergenceResult {
    /// Elements per member, one mesh each, in the order given.
    pub elements: Vec<usize>,
    pub lumped: bool,
    /// The finite-element model's coordinates at each mesh.
    pub coordinates: Vec<usize>,
    /// Exact natural frequencies of the elastic modes, rad/s.
    pub exact: Vec<f64>,
    /// The rigid-body modes left out.
    pub rigid: usize,
    /// [mode][mesh]: the finite-element frequency, rad/s (None where the mesh has fewer
    /// elastic modes).
    pub fe: Vec<Vec<Option<f64>>>,
    /// [mode][mesh]: (FE - exact) / exact.
    pub error: Vec<Vec<Option<f64>>>,
    /// [mode][mesh]: the observed order from the mesh before (None for the first, and where
    /// an error is at round-off).
    pub order: Vec<Vec<Option<f64>>>,
    /// How the exact frequencies were found (the count that shows none is missed).
    pub exact_route: Option<String>,
    /// How each mesh's modes were found, where not by the dense solver.
    pub routes: Vec<Option<String>>,
}

impl Analysis for Convergence {
    fn word(&self) -> &'static str {
        "convergence"
    }

    fn uses_session(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("count", EXPRESSION),
            ("elements", EXPRESSION),
            ("mass_matrix", Takes::Words(MASS_MATRIX_WORDS)),
        ]
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q, untrusted) = run(ctx, def)?;
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

fn option_error(span: Span, message: String, label: &str, help: &str) -> AnalysisError {
    AnalysisError::Option {
        span,
        message,
        label: label.into(),
        help: Some(help.into()),
    }
}

/// The `elements` list: whole numbers from 1, strictly increasing (an order needs a finer
/// mesh after a coarser one).
fn elements(def: &AnalysisDef) -> Result<Vec<usize>, AnalysisError> {
    let Some(opt) = def.option("elements") else {
        return Ok(DEFAULT_ELEMENTS.to_vec());
    };
    let OptionValue::Value(v) = opt else {
        return Err(option_error(
            def.span,
            "`elements` is a list of element counts".into(),
            "here",
            "e.g. `elements = [2, 4, 8, 16]`",
        ));
    };
    let items: Vec<Quantity> = match &v.value {
        Value::List(items) => items.clone(),
        Value::Quantity(q) => vec![*q],
        other => {
            return Err(option_error(
                v.span,
                format!(
                    "`elements` is a list of element counts, found {}",
                    other.describe()
                ),
                "not counts",
                "e.g. `elements = [2, 4, 8, 16]`",
            ))
        }
    };
    let most = crate::limits::active().max_count.min(1_000_000) as f64;
    let mut out = Vec::with_capacity(items.len());
    for q in items {
        if !(q.dim.is_none() && q.value >= 1.0 && q.value.fract() == 0.0 && q.value <= most) {
            return Err(option_error(
                v.span,
                format!(
                    "`elements` holds whole numbers of elements per member, from 1 to {}",
                    crate::limits::grouped(most as usize)
                ),
                "not a count",
                "e.g. `elements = [2, 4, 8, 16]`",
            ));
        }
        let n = q.value as usize;
        if out.last().is_some_and(|&last| n <= last) {
            return Err(option_error(
                v.span,
                "`elements` increases from each count to the next".into(),
                "not increasing",
                "list the meshes from coarse to fine, e.g. `elements = [2, 4, 8, 16]`",
            ));
        }
        out.push(n);
    }
    if out.is_empty() {
        return Err(option_error(
            v.span,
            "`elements` lists at least one mesh".into(),
            "empty",
            "e.g. `elements = [2, 4, 8, 16]`",
        ));
    }
    Ok(out)
}

/// Elastic frequencies (rad/s), lowest first, and the number of rigid-body modes.
fn elastic(r: &ModesResult) -> (Vec<f64>, usize) {
    let rigid = r.modes.iter().filter(|m| m.rigid).count();
    let w = r
        .modes
        .iter()
        .filter(|m| !m.rigid)
        .map(|m| m.omega)
        .collect();
    (w, rigid)
}

type Output = (ConvergenceResult, Quantities, Vec<String>);

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<Output, AnalysisError> {
    if ctx.assembled.member_elements.is_empty() {
        return Err(AnalysisError::Option {
            span: def.kind_span,
            message: "`analysis convergence` compares the finite elements of members with \
                      their exact solution, and the model has no member"
                .into(),
            label: "no member".into(),
            help: Some(
                "declare a `string`, `rod`, `shaft` or `beam`; a lumped model's modes are exact"
                    .into(),
            ),
        });
    }
    let count = crate::analysis::options::count(def, "count")?.map_or(DEFAULT_COUNT, |(n, _)| n);
    let meshes = elements(def)?;
    let lumped = crate::analysis::options::word(def, "mass_matrix") == Some("lumped");
    let trials = crate::analysis::study::trials_of(ctx, def)?;
    let mut untrusted = Vec::new();

    // The exact route on this run's model (it does not depend on the mesh: each piece's
    // dynamic stiffness is exact), asked for more modes when some are rigid.
    let mut ask = count;
    let (exact, rigid, exact_route) = loop {
        let (r, _) =
            crate::analysis::eigen::exact::run(ctx, &super::modes_statement(def, "exact", ask))?;
        untrusted.extend(r.untrusted.iter().cloned());
        let (w, rigid) = elastic(&r);
        if w.len() >= count || ask >= count + rigid {
            break (
                w.into_iter().take(count).collect::<Vec<f64>>(),
                rigid,
                r.route.clone(),
            );
        }
        ask = count + rigid;
    };

    // A coarse mesh has fewer modes than asked: it is asked for what it has.
    let fe_modes = |n: usize| {
        vec![super::modes_statement(
            def,
            "fem",
            (count + rigid).min(n.max(1)),
        )]
    };
    let mut fe = vec![vec![None; meshes.len()]; exact.len()];
    let mut coordinates = Vec::with_capacity(meshes.len());
    let mut routes = Vec::with_capacity(meshes.len());
    for (j, &n) in meshes.iter().enumerate() {
        let mesh = Mesh {
            per_member: n,
            element_length: None,
            lumped,
        };
        let trial = trials.meshed(ctx.program, mesh, &fe_modes);
        let result = trial.runs.first().and_then(|r| {
            untrusted.extend(r.untrusted.iter().map(|u| format!("{n} elements: {u}")));
            r.result::<ModesResult>()
        });
        let Some(r) = result else {
            let why = if trial.errors.is_empty() {
                "no result".to_string()
            } else {
                trial.errors.join(", ")
            };
            return Err(AnalysisError::Failed {
                span: def.span,
                message: format!(
                    "the finite-element modes with {n} elements per member failed ({why})"
                ),
            });
        };
        coordinates.push(r.total_dofs);
        routes.push(r.route.clone());
        let (w, _) = elastic(r);
        for (i, wi) in w.into_iter().take(exact.len()).enumerate() {
            fe[i][j] = Some(wi);
        }
    }

    let error: Vec<Vec<Option<f64>>> = fe
        .iter()
        .zip(&exact)
        .map(|(row, &we)| row.iter().map(|w| w.map(|w| (w - we) / we)).collect())
        .collect();
    let order: Vec<Vec<Option<f64>>> = error
        .iter()
        .map(|row| {
            (0..meshes.len())
                .map(|j| {
                    let (a, b) = (row[j.checked_sub(1)?]?.abs(), row[j]?.abs());
                    (a > ROUND_OFF && b > ROUND_OFF)
                        .then(|| (a / b).ln() / (meshes[j] as f64 / meshes[j - 1] as f64).ln())
                })
                .collect()
        })
        .collect();

    let hz = |w: f64| w / (2.0 * std::f64::consts::PI);
    let grid = |rows: &[Vec<Option<f64>>], f: &dyn Fn(f64) -> f64, dim: Dim| {
        Node::list(
            rows.iter()
                .map(|row| {
                    Node::list(
                        row.iter()
                            .map(|v| match v {
                                Some(x) => Node::value(f(*x), dim),
                                None => Node::Text("none".into()),
                            })
                            .collect(),
                    )
                })
                .collect(),
        )
    };
    let mut q = Quantities::default();
    q.push(
        "exact",
        Node::values(
            &exact.iter().map(|w| hz(*w)).collect::<Vec<_>>(),
            Dim::HERTZ,
        ),
    );
    q.push("frequency", grid(&fe, &hz, Dim::HERTZ));
    q.push("error", grid(&error, &|x| x, Dim::NONE));
    q.push("order", grid(&order, &|x| x, Dim::NONE));
    q.push(
        "elements",
        Node::values(
            &meshes.iter().map(|n| *n as f64).collect::<Vec<_>>(),
            Dim::NONE,
        ),
    );
    let result = ConvergenceResult {
        elements: meshes,
        lumped,
        coordinates,
        exact,
        rigid,
        fe,
        error,
        order,
        exact_route,
        routes,
    };
    Ok((result, q, untrusted))
}
