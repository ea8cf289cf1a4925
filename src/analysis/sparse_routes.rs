//! The sparse direct routes of `static` and `harmonic` (one frequency), and the choice of
//! every sparse route but the modes' (`sparse_modes.rs`): a model above `DENSE_LIMIT`, or
//! any model with `solver = sparse`, is solved from the assembled triplets on one
//! compressed-column pattern of K, C, M and K_loss (`numerics::sparse_system`), without a
//! dense `Dynamic` (the driver builds none for these analyses). `transient { method =
//! newmark }` has its own module (`transient/sparse_newmark.rs`) for the integrator's
//! private parts.
//!
//! `static` factors K by sparse LDL^T; a singular K (a pivot under `SINGULAR_PIVOT` of its
//! diagonal) is named by its rigid-body motion, found by inverse iteration, as the dense
//! route names it by its eigenvector. `harmonic` factors Z(w) = K - w^2 M + i (w C + K_loss)
//! by sparse complex LU. What a route cannot take (friction, modal damping, several
//! frequencies superposed) is a diagnostic naming the route that can, never a number the
//! route could not stand behind.

use super::error::AnalysisError;
use super::Context;
use crate::assembly::{Assembled, DENSE_LIMIT};
use crate::eval::{AnalysisDef, OptionValue};
use crate::numerics::sparse_system::SymSystem;
use crate::units::format_sig;
use faer::c64;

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

/// `solver = sparse`.
pub fn forced(def: &AnalysisDef) -> bool {
    matches!(def.option("solver"), Some(OptionValue::Word(w)) if w.text == "sparse")
}

/// Whether `harmonic` or `transient` takes a sparse route: above the dense limit, or asked.
/// The route then runs or says why not; either way no dense system is needed for it.
pub fn wanted(a: &Assembled, def: &AnalysisDef) -> bool {
    forced(def) || a.dofs.len() > DENSE_LIMIT
}

/// Where the dense route would take what a sparse route refuses.
pub fn dense_help(a: &Assembled, def: &AnalysisDef) -> String {
    let n = a.dofs.len();
    if n <= DENSE_LIMIT {
        if forced(def) {
            "leave out `solver = sparse`: the dense route takes this model".into()
        } else {
            "the dense route takes this model".into()
        }
    } else {
        format!(
            "the dense route takes it on at most {DENSE_LIMIT} coordinates (this model has {n})"
        )
    }
}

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
    if !(xkx.abs() <= 1e-8 * xdx) {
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

/// What keeps a model off the sparse harmonic route, if anything.
fn harmonic_blocker(a: &Assembled) -> Option<&'static str> {
    if !a.frictions.is_empty() {
        return Some(
            "Coulomb friction enters as equivalent viscous damping, iterated on the dense system",
        );
    }
    if a.modal_damping.is_some() {
        return Some("modal damping `damping { zeta }` is built from every mode of the dense system; dampers or Rayleigh damping `damping { alpha, beta }` are sparse");
    }
    None
}

/// Whether `harmonic` at one frequency takes the sparse route; a model it is wanted for but
/// cannot take is `vib::harmonic::sparse`, naming why and what route would.
pub fn harmonic_takes(ctx: &Context, def: &AnalysisDef) -> Result<bool, AnalysisError> {
    let a = ctx.assembled;
    if !wanted(a, def) {
        return Ok(false);
    }
    match harmonic_blocker(a) {
        Some(why) => Err(AnalysisError::SparseHarmonic {
            span: def.span,
            message: format!(
                "the harmonic response of this model cannot be solved by the sparse route: {why}"
            ),
            help: dense_help(a, def),
        }),
        None => Ok(true),
    }
}

/// The inputs at several frequencies (superposed): the sparse route solves one.
pub fn superposed_refused(a: &Assembled, def: &AnalysisDef) -> AnalysisError {
    AnalysisError::SparseHarmonic {
        span: def.span,
        message: "the inputs act at several frequencies, superposed on the dense system; the \
                  sparse route solves one frequency"
            .into(),
        help: format!(
            "give `frequency = ...` for each input's frequency in an analysis of its own, or: {}",
            dense_help(a, def)
        ),
    }
}

/// Z(w) X = F on the sparse route, F = fr + i fi on the reduced coordinates; the relative
/// residual ||Z X - F|| / (||Z|| ||X|| + ||F||) comes back too (max norms over the real and
/// imaginary parts, as the dense route's real block form).
pub fn harmonic_solve(
    a: &Assembled,
    def: &AnalysisDef,
    w: f64,
    fr: &[f64],
    fi: &[f64],
) -> Result<(Vec<c64>, f64), AnalysisError> {
    let n = a.dofs.len();
    let failed = |message: String| AnalysisError::SparseHarmonic {
        span: def.span,
        message,
        help: dense_help(a, def),
    };
    let sys = SymSystem::new(
        n,
        &[&a.k.entries, &a.c.entries, &a.m.entries, &a.k_loss.entries],
    )
    .map_err(|e| failed(e.to_string()))?;
    // Z = (K - w^2 M) + i (w C + K_loss)
    let re = sys.combine(&[1.0, 0.0, -w * w, 0.0]);
    let im = sys.combine(&[0.0, w, 0.0, 1.0]);
    let lu = sys
        .complex_lu(&re, &im)
        .map_err(|e| failed(format!("Z(w) could not be factored: {e}")))?;
    let x = lu.solve(fr, fi);
    let (xr, xi): (Vec<f64>, Vec<f64>) = x.iter().map(|z| (z.re, z.im)).unzip();
    let (mut yr, mut yi) = (vec![0.0; n], vec![0.0; n]);
    sys.mul_complex((&re, &im), (&xr, &xi), (&mut yr, &mut yi));
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let r = (0..n).fold(0.0f64, |m, i| {
        m.max((yr[i] - fr[i]).abs()).max((yi[i] - fi[i]).abs())
    });
    let scale =
        sys.max_abs(&re).max(sys.max_abs(&im)) * norm(&xr).max(norm(&xi)) + norm(fr).max(norm(fi));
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
