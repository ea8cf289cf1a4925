//! The frequency-domain kernel every steady-state analysis shares: the total damping
//! (modal damping added to C), the impedance solve Z(w) X = F (banded where the band is
//! narrow), the note for a singular impedance, and the recovery of condensed coordinates.
//! `harmonic`, `superposition` and `frf` use it; it uses none of them.

use crate::analysis::eigen::modes::{modal_damping_matrix, modal_zetas};
use crate::analysis::error::AnalysisError;
use crate::analysis::Context;
use crate::assembly::Dynamic;
use crate::eval::AnalysisDef;
use crate::numerics::dense::solve_complex;
use crate::units::format_sig;
use faer::{c64, Mat};

/// C of the dynamic system with modal damping added: C + M Phi diag(2 zeta w) Phi^T M.
pub fn total_damping<'d>(
    ctx: &Context,
    def: &AnalysisDef,
    dynamic: &'d Dynamic,
) -> Result<std::borrow::Cow<'d, Mat<f64>>, AnalysisError> {
    // Borrowed unless modal damping adds to it: a large model's C is not copied.
    let c = std::borrow::Cow::Borrowed(&dynamic.c);
    if let Some(md) = &ctx.assembled.modal_damping {
        let eig = ctx.eigen(def.span)?;
        let zetas =
            modal_zetas(&md.zeta, eig.lambdas.len()).map_err(|given| AnalysisError::Option {
                span: md.span,
                message: format!("`zeta` has {given} values for {} modes", eig.lambdas.len()),
                label: "one value per mode".into(),
                help: None,
            })?;
        return Ok(std::borrow::Cow::Owned(
            &*c + modal_damping_matrix(dynamic, eig, &zetas),
        ));
    }
    Ok(c)
}

/// Solve Z(w) X = F on the dynamic coordinates; the relative residual comes back too.
pub fn solve_at(
    dynamic: &Dynamic,
    c: &Mat<f64>,
    w: f64,
    fr: &[f64],
    fi: &[f64],
) -> (Vec<c64>, f64) {
    // Members: their exact dynamic stiffness in place of their elements' K - w^2 M (it
    // couples only what the elements couple, so the band is unchanged).
    let exact = dynamic.member_correction(w);
    // A narrow band is solved banded, O(n b^2), reading Z only within the band.
    if let Some(band) = direct_band(dynamic, c) {
        let (k, m, kl) = (&dynamic.k, &dynamic.m, dynamic.k_loss.as_ref());
        let corr = BandCorrection::new(&exact, dynamic.n(), band);
        return crate::numerics::banded::solve_complex_banded(
            dynamic.n(),
            band,
            |i, j| {
                c64::new(
                    k[(i, j)] - w * w * m[(i, j)] + corr.get(i, j),
                    w * c[(i, j)] + kl.map_or(0.0, |l| l[(i, j)]),
                )
            },
            fr,
            fi,
        );
    }
    let mut re = &dynamic.k - &dynamic.m * faer::Scale(w * w);
    add_correction(&mut re, &exact);
    let mut im = c * faer::Scale(w);
    if let Some(kl) = &dynamic.k_loss {
        im += kl;
    }
    solve_complex(&re, &im, fr, fi)
}

/// Adds the members' correction entries (`assembly::member_correction`) to a dense Z.
pub fn add_correction(re: &mut Mat<f64>, entries: &[(usize, usize, f64)]) {
    for &(i, j, v) in entries {
        re[(i, j)] += v;
    }
}

/// The members' correction entries stored on a band of half-width b (row i, column j at
/// i (2b + 1) + j + b - i), for the banded solve that reads Z entry by entry. Every entry
/// lies in the band: it is where the element's own K stamps, which set the band.
pub struct BandCorrection {
    b: usize,
    values: Vec<f64>,
}

impl BandCorrection {
    pub fn new(entries: &[(usize, usize, f64)], n: usize, b: usize) -> BandCorrection {
        let mut values = if entries.is_empty() {
            Vec::new()
        } else {
            vec![0.0; n * (2 * b + 1)]
        };
        for &(i, j, v) in entries {
            if i.abs_diff(j) <= b {
                values[i * (2 * b + 1) + j + b - i] += v;
            }
        }
        BandCorrection { b, values }
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        if self.values.is_empty() || i.abs_diff(j) > self.b {
            return 0.0;
        }
        self.values[i * (2 * self.b + 1) + j + self.b - i]
    }
}

/// The half-bandwidth of Z(w) when the banded solve pays: the assembly's bands of M, K and
/// K_loss are known, and with `c`'s own (scanned: modal damping makes a full one) narrow.
pub fn direct_band(dynamic: &Dynamic, c: &Mat<f64>) -> Option<usize> {
    let b = dynamic.bands?;
    let n = dynamic.n();
    if n <= 16 {
        return None;
    }
    let band = b.m.max(b.kc).max(crate::numerics::banded::bandwidth(&[c]));
    (4 * band < n).then_some(band)
}

pub fn singular_note(w: f64, resid: f64) -> String {
    format!(
        "the impedance Z(w) is singular or ill-conditioned at {} rad/s (residual {}): w is at or very near an undamped natural frequency",
        format_sig(w, 4),
        format_sig(resid, 2)
    )
}

/// Complex amplitudes on every reduced coordinate (condensed ones recovered).
pub fn recover(dynamic: &Dynamic, xk: &[c64]) -> Vec<(f64, f64)> {
    // Nothing condensed: the kept coordinates are all of them, in order.
    if dynamic.condensed.is_empty() {
        return xk.iter().map(|z| (z.re, z.im)).collect();
    }
    let n = dynamic.recover.nrows();
    let mut x = vec![(0.0, 0.0); n];
    for (i, xi) in x.iter_mut().enumerate() {
        for (j, z) in xk.iter().enumerate() {
            let g = dynamic.recover[(i, j)];
            xi.0 += g * z.re;
            xi.1 += g * z.im;
        }
    }
    x
}
