//! `analysis harmonic` at one frequency on the sparse route (above `DENSE_LIMIT`, or
//! `solver = sparse`): Z(w) = K - w^2 M + i (w C + K_loss) from the triplets by sparse
//! complex LU (`numerics::sparse_system`). Nothing is condensed: a massless coordinate's
//! row is exact in the frequency domain as it stands (its Guyan condensation is the same
//! elimination), and a damper-held one is just a row of i w C. Friction (equivalent damping
//! iterated on the dense system), modal damping (every mode) and several frequencies
//! superposed are refused, naming the route that takes them.

use crate::analysis::error::AnalysisError;
use crate::analysis::sparse_routes::{dense_help, wanted};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::AnalysisDef;
use crate::numerics::sparse_system::SymSystem;
use faer::c64;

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
