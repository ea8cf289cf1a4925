//! `modes { method = ritz, terms = N | trial = [EXPR, ...] }` and `modes { method = rayleigh,
//! trial = EXPR }` on a model with members: the Rayleigh-Ritz estimates of the lowest
//! natural frequencies from trial shapes along one member, beside the exact ones (the
//! dynamic-stiffness route).
//!
//! The Ritz space is the trial shapes on the member (`member = NAME`, or the model's only
//! one) together with every coordinate the member does not carry (a machine on a spring,
//! another member's nodes), so lumped bodies off the member take part as in Rayleigh's
//! method with a static condensation; the estimates are the roots of det(K_R - w^2 M_R) = 0
//! (course notes: K_ij = int EI phi_i'' phi_j'' dx, M_ij = int mu phi_i phi_j dx + m phi_i(x0)
//! phi_j(x0)). The member's energies are integrated along each of its finite elements by
//! 8-point Gauss-Legendre quadrature with the shapes' exact derivatives (Taylor jets), so a
//! polynomial of degree below 16 is integrated exactly; everything attached enters through
//! the assembled lumped entries and the other members' element matrices, at the coordinate
//! values the shapes give at the member's nodes. A conforming space, so each estimate is an
//! upper bound on the exact frequency of the same order.
//!
//! `terms = N`: the polynomials in x/L of degree below N + c that meet the c geometric
//! conditions the model holds on the member (a field or slope fixed at a node: the ends,
//! supports, `pin`s to ground). A user's shape must meet them too: one that does not is an
//! error naming where.

use crate::analysis::eigen::methods::{MethodReport, RitzReport};
use crate::analysis::eigen::modes::ModesResult;
use crate::analysis::error::AnalysisError;
use crate::analysis::results::Quantities;
use crate::analysis::Context;
use crate::assembly::{Assembled, Dof};
use crate::eval::{AnalysisDef, OptionValue, Spanned, Value};
use crate::model::member::MemberElement;
use crate::model::Lin;
use crate::numerics::dense;
use crate::numerics::members::MemberKind;
use crate::numerics::taylor::Jet;
use crate::syntax::Span;
use faer::Mat;

/// Terms when `method = ritz` gives neither `terms` nor `trial`.
const DEFAULT_TERMS: usize = 4;
const MAX_TERMS: usize = 12;

/// 8-point Gauss-Legendre nodes and weights on [-1, 1] (Abramowitz & Stegun, table 25.4).
const GAUSS: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// Whether `modes` takes this route: a model with members, and `method = ritz`, or
/// `method = rayleigh` with a `trial` shape (not `static`).
pub fn wanted(assembled: &Assembled, def: &AnalysisDef) -> bool {
    if assembled.member_elements.is_empty() {
        return false;
    }
    match def.option("method") {
        Some(OptionValue::Word(w)) if w.text == "ritz" => true,
        Some(OptionValue::Word(w)) if w.text == "rayleigh" => {
            matches!(
                def.option("trial"),
                Some(OptionValue::Value(_) | OptionValue::Values(_))
            )
        }
        _ => false,
    }
}

/// A shape along the member: a polynomial in x/L (coefficients, lowest first) or a user's
/// expression (a constant is a constant signal).
enum Shape {
    Polynomial(Vec<f64>),
    Given(crate::eval::signal::Signal),
}

impl Shape {
    /// The value and the first two derivatives in x at x.
    fn at(&self, x: f64, length: f64) -> [f64; 3] {
        match self {
            Shape::Polynomial(c) => {
                let xi = x / length;
                let (mut v, mut d1, mut d2) = (0.0, 0.0, 0.0);
                // Horner's rule carried to the second derivative.
                for ck in c.iter().rev() {
                    d2 = d2 * xi + d1 * 2.0;
                    d1 = d1 * xi + v;
                    v = v * xi + ck;
                }
                [v, d1 / length, d2 / (length * length)]
            }
            Shape::Given(s) => {
                let j: Jet = s.jet(x);
                [j.value(), j.derivative(1), j.derivative(2)]
            }
        }
    }
}

fn option_error(span: Span, message: String, label: &str, help: Option<String>) -> AnalysisError {
    AnalysisError::Option {
        span,
        message,
        label: label.into(),
        help,
    }
}

/// The member the shapes live on: `member = NAME`, or the only one.
fn member_index(ctx: &Context, def: &AnalysisDef) -> Result<usize, AnalysisError> {
    let members = &ctx.model.members;
    match def.option("member") {
        Some(OptionValue::Word(w)) => {
            members
                .iter()
                .position(|m| m.name == w.text)
                .ok_or_else(|| {
                    option_error(
                        w.span,
                        format!("no member named `{}`", w.text),
                        "not a member",
                        Some(format!(
                            "the members are {}",
                            members
                                .iter()
                                .map(|m| format!("`{}`", m.name))
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    )
                })
        }
        Some(_) => Err(option_error(
            def.span,
            "`member` names a member".into(),
            "here",
            None,
        )),
        None if members.len() == 1 => Ok(0),
        None => Err(option_error(
            def.kind_span,
            format!(
                "the model has {} members: the trial shapes need one to live on",
                members.len()
            ),
            "which member?",
            Some(format!(
                "add `member = {}` (the others take part through their finite elements)",
                members[0].name
            )),
        )),
    }
}

/// The fixed DOFs of the member's elements: (position, derivative order) where the model
/// holds the field (0) or the slope (1) at zero.
fn held(elements: &[&MemberElement<Dof>], bending: bool) -> Vec<(f64, usize)> {
    let mut out: Vec<(f64, usize)> = Vec::new();
    for e in elements {
        for (p, lin) in e.dofs.iter().enumerate() {
            if !lin.terms.is_empty() {
                continue;
            }
            let (x, order) = dof_position(e, p, bending);
            if !out
                .iter()
                .any(|(y, o)| *o == order && (y - x).abs() <= 1e-12 * (1.0 + x.abs()))
            {
                out.push((x, order));
            }
        }
    }
    out
}

/// Where element DOF `p` sits and what it is: (x, 0) a field value, (x, 1) a slope.
fn dof_position(e: &MemberElement<Dof>, p: usize, bending: bool) -> (f64, usize) {
    if bending {
        let x = if p < 2 { e.start } else { e.start + e.length };
        (x, p % 2)
    } else {
        (if p == 0 { e.start } else { e.start + e.length }, 0)
    }
}

/// The polynomials of degree below `terms + c` in x/L meeting the c conditions: a basis of
/// the null space of the conditions' rows (from the symmetric eigenproblem of C^T C, whose
/// null vectors are orthonormal coefficient vectors).
fn polynomials(
    terms: usize,
    conditions: &[(f64, usize)],
    length: f64,
) -> Result<Vec<Shape>, String> {
    let c = conditions.len();
    let deg = terms + c;
    let mut cm = Mat::<f64>::zeros(c.max(1), deg);
    for (r, &(x, order)) in conditions.iter().enumerate() {
        let xi = x / length;
        for k in 0..deg {
            cm[(r, k)] = match order {
                0 => xi.powi(k as i32),
                _ if k == 0 => 0.0,
                _ => k as f64 * xi.powi(k as i32 - 1),
            };
        }
    }
    let ctc = cm.transpose() * &cm;
    let (vals, vecs) = dense::symmetric_eigen(&ctc).map_err(|e| format!("{e:?}"))?;
    let top = vals.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1.0);
    let null: Vec<usize> = (0..deg).filter(|&k| vals[k].abs() <= 1e-10 * top).collect();
    if null.len() < terms {
        return Err(format!(
            "the {c} geometric conditions leave {} polynomial terms, fewer than the {terms} asked for",
            null.len()
        ));
    }
    Ok(null
        .into_iter()
        .take(terms)
        .map(|k| Shape::Polynomial((0..deg).map(|i| vecs[(i, k)]).collect()))
        .collect())
}

/// The shapes the statement gives, with what to call them in the report.
fn shapes(
    def: &AnalysisDef,
    conditions: &[(f64, usize)],
    length: f64,
    method: &str,
) -> Result<(Vec<Shape>, String, Vec<Span>), AnalysisError> {
    let given: Option<Vec<&Spanned<Value>>> = match def.option("trial") {
        Some(OptionValue::Value(v)) => Some(vec![v]),
        Some(OptionValue::Values(vs)) => Some(vs.iter().collect()),
        _ => None,
    };
    if let Some(given) = given {
        if def.option("terms").is_some() {
            return Err(option_error(
                crate::analysis::options::span(def, "terms").unwrap_or(def.span),
                "`terms` and `trial` are two ways to give the shapes: give one".into(),
                "a second source",
                None,
            ));
        }
        if method == "rayleigh" && given.len() != 1 {
            return Err(option_error(
                given.first().map_or(def.span, |v| v.span),
                "Rayleigh's quotient takes one trial shape".into(),
                "several",
                Some("`method = ritz, trial = [...]` takes several".into()),
            ));
        }
        let mut out = Vec::new();
        let mut spans = Vec::new();
        for v in given {
            let Some(s) = v.value.as_signal() else {
                return Err(option_error(
                    v.span,
                    format!(
                        "a trial shape is an expression in `x`, found {}",
                        v.value.describe()
                    ),
                    "not a shape",
                    Some("e.g. `trial = x^2`".into()),
                ));
            };
            out.push(Shape::Given(s.signal));
            spans.push(v.span);
        }
        let what = format!(
            "{} given trial shape{}",
            out.len(),
            if out.len() == 1 { "" } else { "s" }
        );
        return Ok((out, what, spans));
    }
    let terms = match crate::analysis::options::count(def, "terms")? {
        Some((n, span)) if n > MAX_TERMS => {
            return Err(option_error(
                span,
                format!("`terms` is at most {MAX_TERMS}: polynomials of higher degree are ill-conditioned as a basis"),
                "too many",
                Some("refine with `method = fem` instead".into()),
            ))
        }
        Some((n, _)) => n,
        None => DEFAULT_TERMS,
    };
    let shapes = polynomials(terms, conditions, length).map_err(|m| AnalysisError::Failed {
        span: def.span,
        message: format!("the Ritz polynomials: {m}"),
    })?;
    let what = format!(
        "{terms} polynomial{} in x/L meeting the {} geometric condition{}",
        if terms == 1 { "" } else { "s" },
        conditions.len(),
        if conditions.len() == 1 { "" } else { "s" }
    );
    Ok((shapes, what, Vec::new()))
}

/// y += A x for the lumped triplets (the first `upto` entries) and every element of the
/// other members, on the coordinate block `x` (columns).
fn apply_rest(a: &Assembled, mass: bool, member: usize, x: &Mat<f64>) -> Mat<f64> {
    let (t, upto) = if mass {
        (&a.m, a.lumped_entries.0)
    } else {
        (&a.k, a.lumped_entries.1)
    };
    let mut y = Mat::<f64>::zeros(x.nrows(), x.ncols());
    for &(i, j, v) in &t.entries[..upto] {
        let (i, j) = (i as usize, j as usize);
        for c in 0..x.ncols() {
            y[(i, c)] += v * x[(j, c)];
        }
    }
    let value = |lin: &Lin<Dof>, c: usize| -> f64 {
        lin.terms.iter().map(|(d, w)| w * x[(d.index(), c)]).sum()
    };
    for e in a.member_elements.iter().filter(|e| e.member != member) {
        let n = e.dofs.len();
        let mat = if mass { &e.mass } else { &e.stiffness };
        for c in 0..x.ncols() {
            let u: Vec<f64> = e.dofs.iter().map(|l| value(l, c)).collect();
            for p in 0..n {
                let f: f64 = (0..n).map(|r| mat[p * n + r] * u[r]).sum();
                for (d, w) in &e.dofs[p].terms {
                    y[(d.index(), c)] += w * f;
                }
            }
        }
    }
    y
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(ModesResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let method = crate::analysis::options::word(def, "method").unwrap_or("ritz");
    let b = member_index(ctx, def)?;
    let member = &ctx.model.members[b];
    let length = member.uniform.length;
    let bending = member.uniform.kind == MemberKind::Bending;
    let elements: Vec<&MemberElement<Dof>> =
        a.member_elements.iter().filter(|e| e.member == b).collect();
    let conditions = held(&elements, bending);
    let (shapes, what, spans) = shapes(def, &conditions, length, method)?;
    let nt = shapes.len();
    let n = a.dofs.len();

    // Every DOF of the member's elements: its combination of coordinates, where it is,
    // and each shape's value there (a slope for a beam's rotation DOFs), computed once.
    let nodal: Vec<(&Lin<Dof>, f64, usize, Vec<f64>)> = elements
        .iter()
        .flat_map(|e| e.dofs.iter().enumerate().map(move |(p, lin)| (e, p, lin)))
        .map(|(e, p, lin)| {
            let (x, order) = dof_position(e, p, bending);
            let values = shapes.iter().map(|s| s.at(x, length)[order]).collect();
            (lin, x, order, values)
        })
        .collect();
    // The Ritz basis in coordinates: the shapes first (every coordinate a member DOF names
    // alone takes the shape's value there over its weight), then a unit vector per
    // coordinate off the member.
    let mut on_member = vec![false; n];
    let mut shape_cols = Mat::<f64>::zeros(n, nt);
    for (lin, _, _, values) in &nodal {
        if let [(d, w)] = lin.terms.as_slice() {
            for (s, v) in values.iter().enumerate() {
                shape_cols[(d.index(), s)] = v / w;
            }
        }
        for (d, _) in &lin.terms {
            on_member[d.index()] = true;
        }
    }
    // Every DOF of the member must then hold the shape's value: a shape that is not 0
    // where the model holds the field (or slope) at 0, or that breaks a tie between two of
    // its points, is not admissible.
    let size = |order: usize| if order == 1 { length } else { 1.0 };
    for s in 0..nt {
        let scale = nodal
            .iter()
            .map(|(_, _, order, values)| values[s].abs() * size(*order))
            .fold(0.0f64, f64::max);
        for (lin, x, order, values) in &nodal {
            let want = values[s];
            let got: f64 = lin
                .terms
                .iter()
                .map(|(d, w)| w * shape_cols[(d.index(), s)])
                .sum();
            if !want.is_finite() || ((want - got) * size(*order)).abs() > 1e-8 * scale.max(1e-300) {
                let what = if *order == 1 { "slope" } else { "value" };
                return Err(option_error(
                    spans.get(s).copied().unwrap_or(def.span),
                    format!(
                        "trial shape {} is not admissible: its {what} at {} m is {} where the model {}",
                        s + 1,
                        crate::units::format_sig(*x, 6),
                        crate::units::format_sig(want, 4),
                        if lin.terms.is_empty() {
                            format!("holds `{}`'s {what} at 0 (a fixed end or a support)", member.name)
                        } else {
                            "ties it to another point".to_string()
                        }
                    ),
                    "not admissible",
                    Some("a Rayleigh-Ritz shape meets every geometric condition: `terms = N` builds polynomials that do".into()),
                ));
            }
        }
    }
    let off: Vec<usize> = (0..n).filter(|&i| !on_member[i]).collect();
    let nr = nt + off.len();
    let v = Mat::<f64>::from_fn(n, nr, |i, c| {
        if c < nt {
            shape_cols[(i, c)]
        } else if off[c - nt] == i {
            1.0
        } else {
            0.0
        }
    });
    let kv = apply_rest(a, false, b, &v);
    let mv = apply_rest(a, true, b, &v);
    let mut kr = v.transpose() * &kv;
    let mut mr = v.transpose() * &mv;
    // The member's own energies, by quadrature on each of its elements.
    let order = if bending { 2 } else { 1 };
    for e in &elements {
        let (rigidity, inertia) = (e.uniform.rigidity, e.uniform.inertia);
        for &(g, w) in &GAUSS {
            let x = e.start + 0.5 * e.length * (1.0 + g);
            let wx = 0.5 * e.length * w;
            let vals: Vec<[f64; 3]> = shapes.iter().map(|s| s.at(x, length)).collect();
            for i in 0..nt {
                for j in 0..nt {
                    kr[(i, j)] += wx * rigidity * vals[i][order] * vals[j][order];
                    mr[(i, j)] += wx * inertia * vals[i][0] * vals[j][0];
                }
            }
        }
    }
    let symmetric = |m: &Mat<f64>| Mat::from_fn(nr, nr, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let (kr, mr) = (symmetric(&kr), symmetric(&mr));
    let finite = (0..nr).all(|i| (0..nr).all(|j| kr[(i, j)].is_finite() && mr[(i, j)].is_finite()));
    let solved = if finite {
        dense::generalized_symmetric(&kr, &mr).ok()
    } else {
        None
    };
    let Some((lambdas, _)) = solved else {
        return Err(AnalysisError::Failed {
            span: def.span,
            message: format!(
                "the Rayleigh-Ritz mass matrix of the {what} is not positive definite: a shape is zero along `{}` or a combination of the others",
                member.name
            ),
        });
    };

    let count = crate::analysis::options::count(def, "count")?
        .map_or(crate::analysis::eigen::exact::DEFAULT_COUNT, |(n, _)| n);
    // Rayleigh's quotient estimates the first mode only (the coordinates off the member
    // only condense onto its shape); Ritz every mode its space resolves, up to `count`.
    let shown = if method == "rayleigh" {
        1
    } else {
        count.min(lambdas.len())
    };
    let estimates: Vec<f64> = lambdas[..shown].iter().map(|l| l.max(0.0).sqrt()).collect();
    let (mut result, _) =
        crate::analysis::eigen::exact::run(ctx, &super::modes_statement(def, "exact", count))?;
    let exacts: Vec<f64> = (0..shown)
        .map(|i| result.modes.get(i).map_or(f64::NAN, |m| m.omega))
        .collect();
    let report = MethodReport {
        method: method.to_string(),
        coordinates: result.coordinates.clone(),
        iteration: None,
        iterated: None,
        holzer: None,
        estimate: estimates.first().copied().unwrap_or(f64::NAN),
        exact: exacts.first().copied().unwrap_or(f64::NAN),
        mode: 1,
        trace: false,
        book_sweep: None,
        ritz: Some(RitzReport {
            member: member.name.clone(),
            basis: what,
            extra: off.len(),
            estimates,
            exacts,
        }),
    };
    let extra = crate::analysis::eigen::methods::quantities(&report);
    result.method = Some(report);
    let mut quantities = crate::analysis::eigen::modes::quantities(&result);
    quantities.0.extend(extra.0);
    Ok((result, quantities))
}
