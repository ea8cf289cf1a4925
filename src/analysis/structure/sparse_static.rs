//! `analysis static` on the sparse route (above `STATIC_SPARSE_FROM` coordinates where the
//! banded Cholesky declines, or `solver = sparse`): K x = F by the sparse LDL^T of K from
//! the triplets (`numerics::sparse_system`). A singular K (a pivot under `SINGULAR_PIVOT` of
//! its diagonal) is named by its rigid-body motion, found by inverse iteration, as the dense
//! route names it by its eigenvector.

use crate::analysis::error::AnalysisError;
use crate::analysis::sparse_routes::dense_help;
use crate::assembly::Assembled;
use crate::eval::AnalysisDef;
use crate::numerics::sparse_system::SymSystem;
use crate::units::format_sig;

/// From this many coordinates on, `static` takes the sparse route when the banded one
/// declines (a wide band, or a K not positive definite): a dense eigen decomposition of K
/// costs seconds there.
pub const STATIC_SPARSE_FROM: usize = 2000;

/// A pivot of the LDL^T of K below this fraction of its diagonal entry makes K singular to
/// working precision (a rigid-body mode): as the banded route's Cholesky floor and the
/// dense route's eigenvalue test (1e-10 of the largest).
const SINGULAR_PIVOT: f64 = 1e-10;

/// The most coordinates a rigid-body motion is spelled out with (a free chain of 10^5
/// masses moves all of them).
const MOTION_PARTS: usize = 12;

/// The static solve K x = f on the sparse route: the displacement and the relative
/// residual ||K x - f|| / (||K|| ||x|| + ||f||) (max norms, as the dense route).
pub fn static_solve(
    a: &Assembled,
    def: &AnalysisDef,
    f: &[f64],
) -> Result<(Vec<f64>, f64), AnalysisError> {
    let n = a.dofs.len();
    let failed = |message: String| AnalysisError::SparseStatic {
        span: def.span,
        message,
        help: dense_help(a, def),
    };
    let sys = SymSystem::new(n, &[&a.k.entries]).map_err(|e| failed(e.to_string()))?;
    let kv = sys.values(0);
    let factor = sys
        .ldlt(kv)
        .ok()
        .filter(|fac| fac.smallest_pivot_ratio >= SINGULAR_PIVOT);
    let Some(mut factor) = factor else {
        return Err(rigid_body(a, def, &sys));
    };
    let mut x = f.to_vec();
    factor.solve(&mut x);
    let mut kx = vec![0.0; n];
    sys.mul(0, &x, &mut kx);
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let r = kx
        .iter()
        .zip(f)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let scale = sys.max_abs(kv) * norm(&x) + norm(f);
    let resid = if scale == 0.0 { 0.0 } else { r / scale };
    Ok((
        x,
        if resid.is_finite() {
            resid
        } else {
            f64::INFINITY
        },
    ))
}

/// K is singular (or its LDL^T without pivoting broke down): the motion nothing holds, by
/// inverse iteration on K + s D (D = |diag K|, s = 1e-13: the null direction grows by
/// (lambda_2 + s) / s per solve, 10^3 and more even for a free chain of 10^5 masses, whose
/// lambda_2 / d is near 1e-10); named like the dense route's rigid-body eigenvector. A
/// Rayleigh quotient that is not small means K is not singular but indefinite, which the
/// sparse LDL^T without pivoting cannot factor: the dense route can.
fn rigid_body(a: &Assembled, def: &AnalysisDef, sys: &SymSystem) -> AnalysisError {
    let n = a.dofs.len();
    let kv = sys.values(0);
    let dk = sys.diagonal(kv);
    let dmax = dk.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let d: Vec<f64> = dk
        .iter()
        .map(|x| {
            if x.abs() > 0.0 {
                x.abs()
            } else {
                dmax.max(1.0)
            }
        })
        .collect();
    let mut shifted = kv.to_vec();
    let shift: Vec<f64> = d.iter().map(|x| 1e-13 * x).collect();
    sys.add_diagonal(&mut shifted, &shift);
    let indefinite = AnalysisError::SparseStatic {
        span: def.span,
        message: "K is indefinite (a negative stiffness) and its sparse LDL^T without pivoting \
                  meets a zero pivot"
            .into(),
        help: dense_help(a, def),
    };
    let Ok(mut factor) = sys.ldlt(&shifted) else {
        return indefinite;
    };
    // A start with every coordinate in it, not symmetric about any of them.
    let mut x: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * (i as f64).sin()).collect();
    for _ in 0..6 {
        let mut y: Vec<f64> = x.iter().zip(&d).map(|(x, d)| x * d).collect();
        factor.solve(&mut y);
        let big = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !(big.is_finite() && big > 0.0) {
            return indefinite;
        }
        x = y.iter().map(|v| v / big).collect();
    }
    let mut kx = vec![0.0; n];
    sys.mul(0, &x, &mut kx);
    let xkx: f64 = x.iter().zip(&kx).map(|(a, b)| a * b).sum();
    let xdx: f64 = x.iter().zip(&d).map(|(a, b)| a * a * b).sum();
    // Not small (or not a number): K is not singular along x.
    if xkx.is_nan() || xkx.abs() > 1e-8 * xdx {
        return indefinite;
    }
    let largest = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let moving: Vec<usize> = (0..n).filter(|&r| x[r].abs() > 1e-6 * largest).collect();
    let mut parts: Vec<String> = moving
        .iter()
        .take(MOTION_PARTS)
        .map(|&r| format!("{} = {}", a.dofs[r].name, format_sig(x[r] / largest, 4)))
        .collect();
    if moving.len() > MOTION_PARTS {
        parts.push(format!("and {} more", moving.len() - MOTION_PARTS));
    }
    AnalysisError::SingularStiffness {
        span: def.span,
        mode: format!("nothing holds the motion {}", parts.join(", ")),
        help: "the model is unrestrained (a rigid-body mode), so the flexibility K^-1 does not exist; hold it with a spring to ground".into(),
    }
}
