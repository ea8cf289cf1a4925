//! Stability of a harmonic-balance solution by Hill's method: a perturbation p(t) e^{s t},
//! p periodic on the same basis, satisfies (J + s D1 + s^2 D2) p = 0 with J the balance's
//! Jacobian, D1 the projection of 2 M d/dt + Ct(t) and D2 that of M. Of its 2N exponents
//! s (N unknowns) the 2n with the smallest |Im s| are the Floquet exponents (the others
//! repeat them shifted by multiples of i w, up to truncation); the solution is stable when
//! all have Re s < 0. The method lives inside the balance's own approximation, so its
//! stability changes exactly where the balanced curve folds (a real exponent through 0).
//!
//! Source: M. Krack, J. Gross, *Harmonic Balance for Nonlinear Vibration Problems*,
//! Springer 2019, sec. 5.2 (the quadratic eigenproblem and the selection by |Im s|);
//! G. von Groll, D. J. Ewins, J. Sound Vib. 241 (2001) 223-233.

use super::balance::Balance;
use crate::numerics::continuation::Curve;
use faer::Mat;

/// The largest real part of the selected Floquet exponents of the solution z at frequency
/// w, or None when the eigenvalues could not be computed.
pub(super) fn largest_exponent(
    bal: &mut Balance,
    minv: &Mat<f64>,
    z: &[f64],
    w: f64,
) -> Option<f64> {
    let (n, width) = (bal.n, bal.width());
    let size = n * width;
    let mut r = vec![0.0; size];
    let mut jac = vec![0.0; size * size];
    if !bal.eval(z, w, &mut r, Some(&mut jac), None) {
        return None;
    }
    let d1 = bal.hill_damping(z, w);
    // D2^-1 = M^-1 on every term: (M^-1 X)[(i, c), :] = sum_k Minv_ik X[(k, c), :].
    let minv_times = |x: &[f64], row: usize, col: usize| -> f64 {
        let (i, c) = (row / width, row % width);
        (0..n)
            .map(|k| minv[(i, k)] * x[(k * width + c) * size + col])
            .sum()
    };
    let big = 2 * size;
    let a = Mat::<f64>::from_fn(big, big, |row, col| {
        if row < size {
            if col == row + size {
                1.0
            } else {
                0.0
            }
        } else if col < size {
            -minv_times(&jac, row - size, col)
        } else {
            -minv_times(&d1, row - size, col - size)
        }
    });
    let eig = a.eigenvalues().ok()?;
    let mut s: Vec<(f64, f64)> = eig.iter().map(|e| (e.re, e.im)).collect();
    if s.iter().any(|(re, im)| !re.is_finite() || !im.is_finite()) {
        return None;
    }
    s.sort_by(|x, y| x.1.abs().total_cmp(&y.1.abs()));
    Some(
        s.iter()
            .take(2 * n)
            .map(|x| x.0)
            .fold(f64::NEG_INFINITY, f64::max),
    )
}
