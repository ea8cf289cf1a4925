//! `analysis flexibility`: the influence coefficients A = K^-1 (column j: the displacements
//! under a unit load at j), the dynamic matrix A M, det K, the characteristic polynomial
//! det(K - w^2 M), and the orthogonality products of the modes. A singular K has no
//! flexibility: the report says so and names the rigid-body mode (Kelly SP 5.23).

use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::registry::{Analysis, Solved};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::structure::matrices::entry_dim;
use crate::analysis::Context;
use crate::eval::{AnalysisDef, AnalysisKey};
use crate::model::CoordKind;
use crate::numerics::classical;
use crate::units::{format_sig, Dim};
use faer::Mat;

#[derive(Clone, Debug)]
pub struct FlexibilityResult {
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub a: Option<Mat<f64>>,
    pub dynamic_matrix: Option<Mat<f64>>,
    pub rigid_mode: Option<Vec<f64>>,
    pub det_k: f64,
    pub polynomial: Option<Vec<f64>>,
    pub mass_products: Mat<f64>,
    pub stiffness_products: Mat<f64>,
}

/// `analysis flexibility`.
pub struct Flexibility;

impl Analysis for Flexibility {
    fn word(&self) -> &'static str {
        "flexibility"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[]
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        Ok(Solved::new(r, q))
    }
}

pub fn run(
    ctx: &Context,
    def: &AnalysisDef,
) -> Result<(FlexibilityResult, Quantities), AnalysisError> {
    let dynamic = ctx.dynamic()?;
    let (coordinates, kinds) = ctx.kept_coordinates(dynamic);
    let n = dynamic.n();
    let det_k = dynamic.k.determinant();
    // With every stiffness positive, K is singular exactly when the elements leave a motion
    // free (`stiffness_nullity`, which the condensation keeps: see `rigid_body_count`);
    // then no threshold on K's eigenvalue ratio (the stiffness ratio) is asked.
    let held = !ctx.assembled.springs.iter().any(|s| s.value < 0.0)
        && crate::analysis::eigen::modes::stiffness_nullity(ctx.assembled) == 0;
    let inverse = if held {
        classical::flexibility_of_held(&dynamic.k)
    } else {
        classical::flexibility(&dynamic.k)
    };
    let (flex, rigid) = match inverse {
        Ok(f) => (Some(f), None),
        Err(mode) => {
            let parts: Vec<String> = coordinates
                .iter()
                .zip(&mode)
                .filter(|(_, x)| x.abs() > 1e-9)
                .map(|(c, x)| format!("{c} = {}", format_sig(*x, 4)))
                .collect();
            ctx.warn(AnalysisWarning::Note {
                span: def.span,
                message: format!("K is singular, so the flexibility matrix does not exist: nothing holds the motion {}", parts.join(", ")),
                label: "no K^-1".into(),
                help: Some("an unrestrained model has a rigid-body mode; hold it with a spring to ground".into()),
            });
            (None, Some(mode))
        }
    };
    let dynamic_matrix = flex.as_ref().map(|f| f * &dynamic.m);
    let polynomial = if n <= 8 {
        classical::characteristic_polynomial(&dynamic.k, &dynamic.m).ok()
    } else {
        None
    };
    let eig = ctx.eigen(def.span)?;
    let shapes: Vec<Vec<f64>> = (0..eig.phi_full.ncols())
        .map(|j| (0..n).map(|i| eig.phi_full[(i, j)]).collect())
        .collect();
    let (mp, kp) = classical::orthogonality(&dynamic.k, &dynamic.m, &shapes);
    let r = FlexibilityResult {
        coordinates,
        kinds,
        a: flex,
        dynamic_matrix,
        rigid_mode: rigid,
        det_k,
        polynomial,
        mass_products: mp,
        stiffness_products: kp,
    };
    let q = quantities(&r);
    Ok((r, q))
}

pub fn quantities(r: &FlexibilityResult) -> Quantities {
    let mut q = Quantities::default();
    let n = r.coordinates.len();
    let lab = &r.coordinates;
    q.push(
        "exists",
        Node::value(if r.a.is_some() { 1.0 } else { 0.0 }, Dim::NONE),
    );
    if let Some(a) = &r.a {
        q.push(
            "A",
            Node::matrix(lab, lab, |i, j| {
                (a[(i, j)], entry_dim('K', r.kinds[i], r.kinds[j]).recip())
            }),
        );
    }
    if let Some(d) = &r.dynamic_matrix {
        // (A M)_ij = A_ik M_kj: s^2 times the coordinate ratio.
        q.push(
            "dynamic_matrix",
            Node::matrix(lab, lab, |i, j| {
                let dim = Dim::new(0, 0, 2, 0)
                    .mul(r.kinds[i].dim().without_angles())
                    .div(r.kinds[j].dim().without_angles());
                (d[(i, j)], dim)
            }),
        );
    }
    if let Some(m) = &r.rigid_mode {
        q.push(
            "rigid_mode",
            Node::labelled_values(lab, m, &vec![Dim::NONE; n]),
        );
    }
    q.push("det_K", Node::value(r.det_k, Dim::NONE));
    if let Some(p) = &r.polynomial {
        q.push("polynomial", Node::values(p, Dim::NONE));
    }
    let prod = |m: &Mat<f64>| {
        Node::list(
            (0..m.nrows())
                .map(|i| {
                    Node::values(
                        &(0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>(),
                        Dim::NONE,
                    )
                })
                .collect(),
        )
    };
    q.push("mass_products", prod(&r.mass_products));
    q.push("stiffness_products", prod(&r.stiffness_products));
    q
}
