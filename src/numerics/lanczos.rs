//! Shift-invert Lanczos for the lowest eigenpairs of K x = lambda M x, M positive
//! definite (Ericsson & Ruhe, The spectral transformation Lanczos method, Math. Comp. 35,
//! 1980; Parlett, The Symmetric Eigenvalue Problem, ch. 13).
//!
//! The operator is A = (K - sigma M)^-1 M, self-adjoint in the M-inner product, with
//! eigenvalues theta = 1 / (lambda - sigma): the lambdas nearest sigma become the largest
//! |theta|, well separated, so Lanczos finds them in few steps. The basis is kept
//! M-orthonormal by full reorthogonalization (classical Gram-Schmidt twice, "twice is
//! enough": Parlett, sec. 6.9), affordable since the counts asked for are small; the
//! Krylov space is enlarged until `count` Ritz pairs have converged or `max_dim` is reached.
//!
//! Only closures reach the matrices: `solve` applies (K - sigma M)^-1 in place and `m_mul`
//! applies M, so this module knows no storage and no model.

use faer::{Mat, Side};

#[derive(Clone, Debug, PartialEq)]
pub enum LanczosError {
    /// Fewer than `count` pairs converged within the largest Krylov space allowed.
    NotConverged { converged: usize, dim: usize },
    /// The tridiagonal eigenproblem failed, or a vector stopped being finite.
    Breakdown(String),
}

impl std::fmt::Display for LanczosError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LanczosError::NotConverged { converged, dim } => write!(
                f,
                "only {converged} eigenpairs converged in a Krylov space of dimension {dim}"
            ),
            LanczosError::Breakdown(s) => write!(f, "the Lanczos iteration broke down: {s}"),
        }
    }
}

pub struct Pairs {
    /// lambda = sigma + 1 / theta, ascending.
    pub lambdas: Vec<f64>,
    /// M-normalized eigenvectors, parallel to `lambdas`.
    pub vectors: Vec<Vec<f64>>,
    /// The Krylov dimension used.
    pub dim: usize,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The `count` eigenpairs of largest theta (lowest lambda above sigma) of
/// A = (K - sigma M)^-1 M. `tol` is the relative bound on the Ritz residual
/// ||A y - theta y||_M <= tol theta asked of each pair.
pub fn shift_invert(
    n: usize,
    count: usize,
    sigma: f64,
    tol: f64,
    max_dim: usize,
    solve: impl Fn(&mut [f64]),
    m_mul: impl Fn(&[f64], &mut [f64]),
) -> Result<Pairs, LanczosError> {
    let max_dim = max_dim.min(n).max(count.min(n));
    // A deterministic start with every component nonzero (a fixed-seed LCG), passed once
    // through A so that it lies in the range of the operator.
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut r: Vec<f64> = (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            0.5 + (state >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect();
    let mut mr = vec![0.0; n];
    m_mul(&r, &mut mr);
    solve(&mut mr);
    r = mr;
    let mut mr = vec![0.0; n];
    m_mul(&r, &mut mr);
    let nrm = dot(&r, &mr).sqrt();
    if !(nrm.is_finite() && nrm > 0.0) {
        return Err(LanczosError::Breakdown("the start vector vanished".into()));
    }
    let mut v: Vec<Vec<f64>> = vec![r.iter().map(|x| x / nrm).collect()];
    // M v_j of the newest basis vector only (the older ones are not needed again).
    let mut mvj: Vec<f64> = mr.iter().map(|x| x / nrm).collect();
    let mut alpha: Vec<f64> = Vec::new();
    let mut beta: Vec<f64> = Vec::new();
    let mut w = vec![0.0; n];
    let mut mw = vec![0.0; n];
    loop {
        let j = alpha.len();
        // w = A v_j = (K - sigma M)^-1 M v_j
        w.copy_from_slice(&mvj);
        solve(&mut w);
        let a = dot(&w, &mvj);
        alpha.push(a);
        // Full reorthogonalization against every basis vector, twice; the three-term
        // recurrence's own coefficients are part of the first pass.
        for _ in 0..2 {
            m_mul(&w, &mut mw);
            for vi in &v {
                let c = dot(vi, &mw);
                for (x, y) in w.iter_mut().zip(vi) {
                    *x -= c * y;
                }
            }
        }
        m_mul(&w, &mut mw);
        let b = dot(&w, &mw).max(0.0).sqrt();
        if !b.is_finite() || w.iter().any(|x| !x.is_finite()) {
            return Err(LanczosError::Breakdown(
                "a Lanczos vector is not finite".into(),
            ));
        }
        let m = j + 1;
        // An invariant subspace (b = 0 to rounding) or the largest space: stop there.
        let invariant = b <= 1e-14 * a.abs().max(f64::MIN_POSITIVE) || m == n;
        let check = m >= count && (m.is_multiple_of(5) || invariant || m >= max_dim);
        if check {
            let (theta, s) = tridiagonal_eigen(&alpha, &beta)?;
            // The largest theta first.
            let mut order: Vec<usize> = (0..m).collect();
            order.sort_by(|&x, &y| theta[y].total_cmp(&theta[x]));
            let top = theta[order[0]].abs();
            let converged = order
                .iter()
                .take(count)
                .filter(|&&i| {
                    let est = if invariant {
                        0.0
                    } else {
                        b * s[(m - 1, i)].abs()
                    };
                    // The residual floor: the operator is known to about eps |theta_max|.
                    est <= (tol * theta[i].abs()).max(1e3 * f64::EPSILON * top) && theta[i] > 0.0
                })
                .count();
            if converged == count {
                let mut pairs: Vec<(f64, Vec<f64>)> = order
                    .iter()
                    .take(count)
                    .map(|&i| {
                        let mut y = vec![0.0; n];
                        for (k, vk) in v.iter().enumerate() {
                            let c = s[(k, i)];
                            for (x, z) in y.iter_mut().zip(vk) {
                                *x += c * z;
                            }
                        }
                        // Renormalize in M (the basis is M-orthonormal to rounding).
                        let mut my = vec![0.0; n];
                        m_mul(&y, &mut my);
                        let ny = dot(&y, &my).sqrt();
                        for x in y.iter_mut() {
                            *x /= ny;
                        }
                        (sigma + 1.0 / theta[i], y)
                    })
                    .collect();
                pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
                let (lambdas, vectors) = pairs.into_iter().unzip();
                return Ok(Pairs {
                    lambdas,
                    vectors,
                    dim: m,
                });
            }
            if invariant || m >= max_dim {
                return Err(LanczosError::NotConverged { converged, dim: m });
            }
        }
        beta.push(b);
        for (x, y) in w.iter_mut().zip(mw.iter_mut()) {
            *x /= b;
            *y /= b;
        }
        v.push(w.clone());
        mvj.copy_from_slice(&mw);
    }
}

/// Eigenvalues and eigenvectors (columns) of the symmetric tridiagonal matrix with
/// diagonal `alpha` and off-diagonal `beta` (beta.len() = alpha.len() - 1).
fn tridiagonal_eigen(alpha: &[f64], beta: &[f64]) -> Result<(Vec<f64>, Mat<f64>), LanczosError> {
    let m = alpha.len();
    let t = Mat::<f64>::from_fn(m, m, |i, j| {
        if i == j {
            alpha[i]
        } else if i == j + 1 {
            beta[j]
        } else if j == i + 1 {
            beta[i]
        } else {
            0.0
        }
    });
    let evd = t
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| LanczosError::Breakdown(format!("{e:?}")))?;
    let s = evd.S().column_vector();
    let theta: Vec<f64> = (0..m).map(|i| s[i]).collect();
    Ok((theta, evd.U().to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagonal_pencil() {
        // K = diag(1..n), M = I: the lowest lambdas are 1, 2, 3.
        let n = 200;
        let p = shift_invert(
            n,
            3,
            0.0,
            1e-12,
            100,
            |x| {
                for (i, v) in x.iter_mut().enumerate() {
                    *v /= (i + 1) as f64;
                }
            },
            |x, y| y.copy_from_slice(x),
        )
        .unwrap();
        for (i, l) in p.lambdas.iter().enumerate() {
            assert!((l - (i + 1) as f64).abs() < 1e-10, "{l}");
        }
    }
}
