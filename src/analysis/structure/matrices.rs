//! `analysis matrices`: M, C, K on the reduced coordinates, with units per entry, and the
//! constraint transformation T.

use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Needs, Solved};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, Takes};
use crate::model::CoordKind;
use crate::units::{Dim, Ratio};
use faer::Mat;

#[derive(Clone, Debug)]
pub struct MatricesResult {
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub m: Mat<f64>,
    pub c: Mat<f64>,
    pub k: Mat<f64>,
    pub k_loss: Option<Mat<f64>>,
    /// (full coordinate names, reduced names, T) after `constrain`.
    pub t: Option<(Vec<String>, Vec<String>, Mat<f64>)>,
    pub full_kinds: Vec<CoordKind>,
    pub notes: Vec<String>,
}

fn kdim(k: CoordKind) -> Dim {
    k.dim()
}

/// Units of M_ij, C_ij, K_ij between coordinates of kinds a and b: energy over the two
/// coordinate units (times s^2 or s). A rotation-rotation entry keeps one `/rad`
/// (N*m/rad), as engineers write torsional stiffness; mixed entries drop it (N).
pub fn entry_dim(which: char, a: CoordKind, b: CoordKind) -> Dim {
    let energy = Dim::new(1, 2, -2, 0);
    let mut d = energy
        .div(kdim(a).without_angles())
        .div(kdim(b).without_angles());
    let rot = (a == CoordKind::Rotation) as i32 + (b == CoordKind::Rotation) as i32;
    let t = match which {
        'M' => 2,
        'C' => 1,
        _ => 0,
    };
    d = d.mul(Dim::new(0, 0, t, 0));
    if which != 'M' && rot == 2 {
        d.rad = Ratio::int(-1);
    }
    d
}

/// `analysis matrices`.
pub struct Matrices;

impl Analysis for Matrices {
    fn word(&self) -> &'static str {
        "matrices"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[("method", Takes::Words(&["fem"]))]
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        Ok(Solved::new(r, q))
    }
}

pub fn run(
    ctx: &Context,
    _def: &AnalysisDef,
) -> Result<(MatricesResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let coordinates: Vec<String> = a.dofs.iter().map(|d| d.name.clone()).collect();
    let kinds: Vec<CoordKind> = a.dofs.iter().map(|d| d.kind).collect();
    let m = a.m.to_dense();
    let c = a.c.to_dense();
    let k = a.k.to_dense();
    let k_loss = if a.k_loss.is_zero() {
        None
    } else {
        Some(a.k_loss.to_dense())
    };
    let mut full_kinds = Vec::new();
    let t = a.transformation.as_ref().map(|t| {
        let mut mat = Mat::<f64>::zeros(t.full.len(), t.reduced.len());
        for (i, row) in t.rows.iter().enumerate() {
            for (d, v) in row {
                mat[(i, d.index())] += v;
            }
        }
        full_kinds = ctx.model.coordinates.iter().map(|c| c.kind).collect();
        (t.full.clone(), t.reduced.clone(), mat)
    });
    let mut notes = Vec::new();
    if let Some(md) = &a.modal_damping {
        let z = match &md.zeta {
            crate::eval::ZetaSpec::All(z) => crate::units::format_sig(*z, 4),
            crate::eval::ZetaSpec::PerMode(zs) => format!(
                "[{}]",
                zs.iter()
                    .map(|z| crate::units::format_sig(*z, 4))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        notes.push(format!(
            "modal damping (zeta = {z}) acts per mode and is not in C"
        ));
    }
    if let Some(r) = &a.rayleigh {
        notes.push(format!(
            "C includes Rayleigh damping alpha M + beta K (alpha = {} 1/s, beta = {} s)",
            crate::units::format_sig(r.alpha, 4),
            crate::units::format_sig(r.beta, 4)
        ));
    }
    let massless: Vec<&str> = a
        .dofs
        .iter()
        .filter(|d| d.massless)
        .map(|d| d.name.as_str())
        .collect();
    if !massless.is_empty() {
        notes.push(format!(
            "massless coordinates (condensed or first-order in dynamic analyses): {}",
            massless.join(", ")
        ));
    }
    let r = MatricesResult {
        coordinates,
        kinds,
        m,
        c,
        k,
        k_loss,
        t,
        full_kinds,
        notes,
    };
    let q = quantities(&r);
    Ok((r, q))
}

fn matrix_node(which: char, labels: &[String], kinds: &[CoordKind], m: &Mat<f64>) -> Node {
    Node::matrix(labels, labels, |i, j| {
        (m[(i, j)], entry_dim(which, kinds[i], kinds[j]))
    })
}

pub fn quantities(r: &MatricesResult) -> Quantities {
    let mut q = Quantities::default();
    q.push("M", matrix_node('M', &r.coordinates, &r.kinds, &r.m));
    q.push("C", matrix_node('C', &r.coordinates, &r.kinds, &r.c));
    q.push("K", matrix_node('K', &r.coordinates, &r.kinds, &r.k));
    if let Some(kl) = &r.k_loss {
        q.push("K_loss", matrix_node('K', &r.coordinates, &r.kinds, kl));
    }
    if let Some((full, reduced, t)) = &r.t {
        let kinds_red: Vec<CoordKind> = reduced
            .iter()
            .map(|n| {
                r.coordinates
                    .iter()
                    .position(|c| c == n)
                    .map_or(CoordKind::Translation, |i| r.kinds[i])
            })
            .collect();
        q.push(
            "T",
            Node::matrix(full, reduced, |i, j| {
                let d = r
                    .full_kinds
                    .get(i)
                    .copied()
                    .unwrap_or(CoordKind::Translation)
                    .dim()
                    .without_angles()
                    .div(kinds_red[j].dim().without_angles());
                (t[(i, j)], d)
            }),
        );
    }
    q
}
