//! The dense linear algebra the analyses share, on faer.

use faer::linalg::solvers::Solve;
use faer::{c64, Mat, Side};

#[derive(Debug, Clone, PartialEq)]
pub enum LinalgError {
    /// M is not positive definite; the index is the first pivot that failed.
    MassNotDefinite,
    EigenFailed,
}

/// All eigenpairs of K phi = lambda M phi with M symmetric positive definite, ascending,
/// mass-normalized (phi^T M phi = 1). The standard reduction: M = L L^T,
/// A = L^-1 K L^-T, A y = lambda y, phi = L^-T y (the route LAPACK's sygv takes).
pub fn generalized_symmetric(
    k: &Mat<f64>,
    m: &Mat<f64>,
) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    let n = k.nrows();
    if n == 0 {
        return Ok((Vec::new(), Mat::zeros(0, 0)));
    }
    // A diagonal M (point masses, disks, chains) needs no Cholesky: A = D^-1/2 K D^-1/2.
    let diagonal_m = (0..n).all(|j| (0..n).all(|i| i == j || m[(i, j)] == 0.0));
    if diagonal_m {
        if (0..n).any(|i| m[(i, i)] <= 0.0 || m[(i, i)].is_nan()) {
            return Err(LinalgError::MassNotDefinite);
        }
        let d: Vec<f64> = (0..n).map(|i| 1.0 / m[(i, i)].sqrt()).collect();
        let a = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (k[(i, j)] + k[(j, i)]) * d[i] * d[j]);
        let (lambdas, mut u) = symmetric_eigen(&a)?;
        for j in 0..n {
            for i in 0..n {
                u[(i, j)] *= d[i];
            }
        }
        return Ok((lambdas, u));
    }
    // Scale to a unit diagonal of M first (x = S y, S = diag(m_ii)^-1/2): consistent mass
    // matrices mix translations and rotations whose inertias differ by h^2 (1e-6 on a
    // fine beam mesh), and the Cholesky reduction of the unscaled pencil loses that
    // factor in every eigenvalue (a beam of 80 Hermite elements lost its first mode). The
    // scaled M is well conditioned, and the eigenvalues are unchanged.
    if (0..n).any(|i| m[(i, i)].is_nan() || m[(i, i)] <= 0.0) {
        return Err(LinalgError::MassNotDefinite);
    }
    let sc: Vec<f64> = (0..n).map(|i| 1.0 / m[(i, i)].sqrt()).collect();
    let m = Mat::<f64>::from_fn(n, n, |i, j| m[(i, j)] * sc[i] * sc[j]);
    let k = Mat::<f64>::from_fn(n, n, |i, j| k[(i, j)] * sc[i] * sc[j]);
    let llt = m
        .llt(Side::Lower)
        .map_err(|_| LinalgError::MassNotDefinite)?;
    let l = llt.L();
    // X = L^-1 K
    let mut x = k.clone();
    l.solve_lower_triangular_in_place(x.as_mut());
    // A = L^-1 X^T
    let mut a = x.transpose().to_owned();
    l.solve_lower_triangular_in_place(a.as_mut());
    // Symmetrize against rounding so the self-adjoint solver sees what it assumes.
    let at = a.transpose().to_owned();
    let a = (&a + &at) * faer::Scale(0.5);
    let (lambdas, mut phi) = symmetric_eigen(&a)?;
    l.transpose().solve_upper_triangular_in_place(phi.as_mut());
    for j in 0..n {
        for (i, s) in sc.iter().enumerate() {
            phi[(i, j)] *= s;
        }
    }
    Ok((lambdas, phi))
}

/// All eigenpairs of a symmetric A, ascending. A tridiagonal A (every chain model) goes
/// straight to the tridiagonal divide-and-conquer solver, skipping the O(n^3) reduction
/// that a dense solver spends first.
pub fn symmetric_eigen(a: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    let n = a.nrows();
    let tridiagonal = (0..n).all(|j| (0..n).all(|i| i.abs_diff(j) <= 1 || a[(i, j)] == 0.0));
    if tridiagonal && n > 2 {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::evd;
        let par = faer::get_global_parallelism();
        let diag = faer::Col::<f64>::from_fn(n, |i| a[(i, i)]);
        let sub = faer::Col::<f64>::from_fn(n, |i| if i + 1 < n { a[(i + 1, i)] } else { 0.0 });
        let mut s = faer::diag::Diag::<f64>::zeros(n);
        let mut u = Mat::<f64>::zeros(n, n);
        let mut buf = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
            n,
            evd::ComputeEigenvectors::Yes,
            par,
            Default::default(),
        ));
        evd::tridiagonal_self_adjoint_evd(
            diag.as_diagonal(),
            sub.as_diagonal(),
            s.as_mut(),
            Some(u.as_mut()),
            par,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .map_err(|_| LinalgError::EigenFailed)?;
        let sc = s.column_vector();
        let lambdas: Vec<f64> = (0..n).map(|i| sc[i]).collect();
        if backward_stable(a, &lambdas, &u, true) {
            return Ok((lambdas, u));
        }
        return reference_eigen(a);
    }
    let evd = a
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| LinalgError::EigenFailed)?;
    let s = evd.S();
    let lambdas: Vec<f64> = (0..n).map(|i| s[i]).collect();
    let u = evd.U().to_owned();
    if backward_stable(a, &lambdas, &u, false) {
        return Ok((lambdas, u));
    }
    reference_eigen(a)
}

/// Whether every pair has a residual |A u - lambda u| within 1000 n eps |A|_F, which a
/// backward-stable solver meets with room to spare. faer 0.24's dense solver misses it by
/// ten orders on some graded matrices (a beam of 80 Hermite elements, entries from 1e7 to
/// 1e16: residual 1e13, its first eigenvalue negative), so its answer is checked, not
/// trusted. The check is one matrix product, a fraction of the decomposition's cost. An
/// answer that is not finite (an overflowing model) is passed on for the caller to name.
fn backward_stable(a: &Mat<f64>, lambdas: &[f64], u: &Mat<f64>, tridiagonal: bool) -> bool {
    if !lambdas.iter().all(|l| l.is_finite()) {
        return true;
    }
    let n = a.nrows();
    let limit = 1e3 * n as f64 * f64::EPSILON * a.norm_l2();
    // A tridiagonal A (a chain) is applied by its three diagonals, O(n^2) for all pairs.
    let au = if tridiagonal {
        Mat::<f64>::from_fn(n, n, |i, j| {
            let mut v = a[(i, i)] * u[(i, j)];
            if i > 0 {
                v += a[(i, i - 1)] * u[(i - 1, j)];
            }
            if i + 1 < n {
                v += a[(i, i + 1)] * u[(i + 1, j)];
            }
            v
        })
    } else {
        a * u
    };
    (0..n).all(|j| {
        let r2: f64 = (0..n)
            .map(|i| {
                let d = au[(i, j)] - lambdas[j] * u[(i, j)];
                d * d
            })
            .sum();
        r2.sqrt() <= limit
    })
}

/// The symmetric eigen-decomposition by nalgebra's implicit QR on the tridiagonal form
/// (slower than faer's, backward stable), ascending: the fallback when faer's answer
/// fails [`backward_stable`].
fn reference_eigen(a: &Mat<f64>) -> Result<(Vec<f64>, Mat<f64>), LinalgError> {
    let n = a.nrows();
    let na = nalgebra::DMatrix::<f64>::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
    let e = nalgebra::linalg::SymmetricEigen::try_new(na, f64::EPSILON, 0)
        .ok_or(LinalgError::EigenFailed)?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
    let lambdas: Vec<f64> = order.iter().map(|&i| e.eigenvalues[i]).collect();
    let u = Mat::<f64>::from_fn(n, n, |i, j| e.eigenvectors[(i, order[j])]);
    if lambdas.iter().all(|l| l.is_finite()) {
        Ok((lambdas, u))
    } else {
        Err(LinalgError::EigenFailed)
    }
}

/// Eigen-residual of each pair, relative to the size of the problem:
/// |K phi - lambda M phi| / ((|K| + |lambda| |M|) |phi|), Frobenius norms. (Relative to
/// |K phi| alone it would be meaningless for a rigid-body mode, where K phi is ~0.)
pub fn residuals(k: &Mat<f64>, m: &Mat<f64>, lambdas: &[f64], phi: &Mat<f64>) -> Vec<f64> {
    let kp = k * phi;
    let mp = m * phi;
    let nk = k.norm_l2();
    let nm = m.norm_l2();
    (0..lambdas.len())
        .map(|j| {
            let mut num = 0.0f64;
            let mut p2 = 0.0f64;
            for i in 0..phi.nrows() {
                let r = kp[(i, j)] - lambdas[j] * mp[(i, j)];
                num += r * r;
                p2 += phi[(i, j)] * phi[(i, j)];
            }
            let den = (nk + lambdas[j].abs() * nm) * p2.sqrt();
            if den == 0.0 {
                0.0
            } else {
                num.sqrt() / den
            }
        })
        .collect()
}

/// Solve (A + i B) x = f for complex x, through the real block form
/// [[A, -B], [B, A]] [xr; xi] = [fr; fi]. Returns the solution and the relative residual.
pub fn solve_complex(a: &Mat<f64>, b: &Mat<f64>, fr: &[f64], fi: &[f64]) -> (Vec<c64>, f64) {
    let n = a.nrows();
    let mut big = Mat::<f64>::zeros(2 * n, 2 * n);
    let mut rhs = Mat::<f64>::zeros(2 * n, 1);
    for i in 0..n {
        for j in 0..n {
            big[(i, j)] = a[(i, j)];
            big[(i, j + n)] = -b[(i, j)];
            big[(i + n, j)] = b[(i, j)];
            big[(i + n, j + n)] = a[(i, j)];
        }
        rhs[(i, 0)] = fr[i];
        rhs[(i + n, 0)] = fi[i];
    }
    let lu = big.full_piv_lu();
    let x = lu.solve(&rhs);
    let r = &big * &x - &rhs;
    let scale = big.norm_max() * x.norm_max() + rhs.norm_max();
    let resid = if scale == 0.0 {
        0.0
    } else {
        r.norm_max() / scale
    };
    let out = (0..n).map(|i| c64::new(x[(i, 0)], x[(i + n, 0)])).collect();
    let resid = if resid.is_finite() {
        resid
    } else {
        f64::INFINITY
    };
    (out, resid)
}

/// A^-1 by LU, or None when A is singular.
pub fn inverse(a: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let x = a.full_piv_lu().solve(Mat::<f64>::identity(n, n));
    if x.norm_max().is_finite() {
        Some(x)
    } else {
        None
    }
}

/// Solve K x = f (real), with the relative residual, for a static analysis.
pub fn solve_real(k: &Mat<f64>, f: &[f64]) -> (Vec<f64>, f64) {
    let n = k.nrows();
    let mut rhs = Mat::<f64>::zeros(n, 1);
    for i in 0..n {
        rhs[(i, 0)] = f[i];
    }
    let lu = k.full_piv_lu();
    let x = lu.solve(&rhs);
    let r = k * &x - &rhs;
    let scale = k.norm_max() * x.norm_max() + rhs.norm_max();
    let resid = if scale == 0.0 {
        0.0
    } else {
        r.norm_max() / scale
    };
    (
        (0..n).map(|i| x[(i, 0)]).collect(),
        if resid.is_finite() {
            resid
        } else {
            f64::INFINITY
        },
    )
}

/// The first-order form z' = A z + B f of M x'' + C x' + K x = f. Coordinates listed in
/// `first_order` carry no mass (a node held by a damper): they enter as first-order
/// states. State ordering: z = [x_a, v_a, x_b], a the inertial coordinates.
pub struct StateSpace {
    pub a: Mat<f64>,
    /// State derivative per unit force on each coordinate (state x n).
    pub b: Mat<f64>,
    pub inertial: Vec<usize>,
    pub first_order: Vec<usize>,
}

impl StateSpace {
    pub fn size(&self) -> usize {
        self.a.nrows()
    }
}

pub fn state_space(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    first_order: &[usize],
) -> Result<StateSpace, LinalgError> {
    let n = m.nrows();
    let ia: Vec<usize> = (0..n).filter(|i| !first_order.contains(i)).collect();
    let ib: Vec<usize> = first_order.to_vec();
    let (na, nb) = (ia.len(), ib.len());
    let sub = |x: &Mat<f64>, r: &[usize], cidx: &[usize]| {
        Mat::<f64>::from_fn(r.len(), cidx.len(), |i, j| x[(r[i], cidx[j])])
    };
    let maa = sub(m, &ia, &ia);
    let kaa = sub(k, &ia, &ia);
    let kab = sub(k, &ia, &ib);
    let kba = sub(k, &ib, &ia);
    let kbb = sub(k, &ib, &ib);
    let caa = sub(c, &ia, &ia);
    let cab = sub(c, &ia, &ib);
    let cba = sub(c, &ib, &ia);
    let cbb = sub(c, &ib, &ib);
    // x_b' = P x_a + Q x_b + S v_a + Cbb^-1 f_b
    let (p, q, s, cbb_inv) = if nb > 0 {
        let lu = cbb.full_piv_lu();
        (
            -lu.solve(&kba),
            -lu.solve(&kbb),
            -lu.solve(&cba),
            lu.solve(Mat::<f64>::identity(nb, nb)),
        )
    } else {
        (
            Mat::zeros(0, na),
            Mat::zeros(0, 0),
            Mat::zeros(0, na),
            Mat::zeros(0, 0),
        )
    };
    let llt = maa
        .llt(Side::Lower)
        .map_err(|_| LinalgError::MassNotDefinite)?;
    let minv = |x: Mat<f64>| -> Mat<f64> { llt.solve(&x) };
    // v_a' = M^-1 [ -(Kaa + Cab P) x_a - (Kab + Cab Q) x_b - (Caa + Cab S) v_a + f_a - Cab Cbb^-1 f_b ]
    let ax = minv(-(&kaa + &cab * &p));
    let axb = minv(-(&kab + &cab * &q));
    let av = minv(-(&caa + &cab * &s));
    let bfa = minv(Mat::<f64>::identity(na, na));
    let bfb = minv(-(&cab * &cbb_inv));
    let size = 2 * na + nb;
    let mut a = Mat::<f64>::zeros(size, size);
    let mut b = Mat::<f64>::zeros(size, n);
    for i in 0..na {
        a[(i, na + i)] = 1.0;
        for j in 0..na {
            a[(na + i, j)] = ax[(i, j)];
            a[(na + i, na + j)] = av[(i, j)];
            b[(na + i, ia[j])] = bfa[(i, j)];
        }
        for j in 0..nb {
            a[(na + i, 2 * na + j)] = axb[(i, j)];
            b[(na + i, ib[j])] = bfb[(i, j)];
        }
    }
    for i in 0..nb {
        for j in 0..na {
            a[(2 * na + i, j)] = p[(i, j)];
            a[(2 * na + i, na + j)] = s[(i, j)];
        }
        for j in 0..nb {
            a[(2 * na + i, 2 * na + j)] = q[(i, j)];
            b[(2 * na + i, ib[j])] = cbb_inv[(i, j)];
        }
    }
    Ok(StateSpace {
        a,
        b,
        inertial: ia,
        first_order: ib,
    })
}

/// Eigenvalues of the first-order form of M x'' + C x' + K x = 0 (see `state_space`).
pub fn state_space_eigenvalues(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    first_order: &[usize],
) -> Result<Vec<c64>, LinalgError> {
    let ss = state_space(m, c, k, first_order)?;
    ss.a.eigenvalues().map_err(|_| LinalgError::EigenFailed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fine_hermite_beam_mesh_keeps_its_first_mode() {
        // Cantilever, EI = mu = L = 1, 160 consistent Hermite elements: entries of the
        // reduced pencil span 1e7 to 1e16 when scaled, where faer 0.24's dense solver alone
        // returned a negative first eigenvalue. lambda_1 = 1.875104^4 (FE error ~1e-12).
        use crate::numerics::members::{fe_mass, fe_stiffness, MassMatrix, MemberKind, Uniform};
        let ne = 160;
        let h = 1.0 / ne as f64;
        let beam = Uniform::new(MemberKind::Bending, 1.0, 1.0, 1.0).unwrap();
        let ke = fe_stiffness(&beam, h).unwrap();
        let me = fe_mass(&beam, h, MassMatrix::Consistent).unwrap();
        let n = 2 * ne;
        let mut k = Mat::<f64>::zeros(n, n);
        let mut m = Mat::<f64>::zeros(n, n);
        for e in 0..ne {
            for a in 0..4 {
                for b in 0..4 {
                    // Global DOF 2 e + a - 2: the clamped node's two DOFs dropped.
                    let (i, j) = (2 * e + a, 2 * e + b);
                    if i < 2 || j < 2 {
                        continue;
                    }
                    k[(i - 2, j - 2)] += ke.get(a, b);
                    m[(i - 2, j - 2)] += me.get(a, b);
                }
            }
        }
        let (l, _) = generalized_symmetric(&k, &m).unwrap();
        let want = 1.875_104_068_711_961f64.powi(4);
        assert!((l[0] - want).abs() < 1e-6 * want, "{} vs {want}", l[0]);
    }

    #[test]
    fn two_dof_chain() {
        // k = [[2,-1],[-1,1]], m = I: lambda = (3 -+ sqrt 5)/2
        let k = Mat::from_fn(2, 2, |i, j| [[2.0, -1.0], [-1.0, 1.0]][i][j]);
        let m = Mat::<f64>::identity(2, 2);
        let (l, phi) = generalized_symmetric(&k, &m).unwrap();
        assert!((l[0] - (3.0 - 5f64.sqrt()) / 2.0).abs() < 1e-12);
        assert!((l[1] - (3.0 + 5f64.sqrt()) / 2.0).abs() < 1e-12);
        let r = residuals(&k, &m, &l, &phi);
        assert!(r.iter().all(|x| *x < 1e-12));
    }

    #[test]
    fn state_space_of_a_damped_oscillator() {
        // m = 1, c = 2 zeta w, k = w^2 with w = 10, zeta = 0.1: s = -1 +- i 9.9499
        let m = Mat::from_fn(1, 1, |_, _| 1.0);
        let c = Mat::from_fn(1, 1, |_, _| 2.0);
        let k = Mat::from_fn(1, 1, |_, _| 100.0);
        let ev = state_space_eigenvalues(&m, &c, &k, &[]).unwrap();
        assert_eq!(ev.len(), 2);
        for e in ev {
            assert!((e.re + 1.0).abs() < 1e-10);
            assert!((e.im.abs() - 99f64.sqrt()).abs() < 1e-10);
        }
    }

    #[test]
    fn complex_solve() {
        // (1 + i) x = 2 -> x = 1 - i
        let a = Mat::from_fn(1, 1, |_, _| 1.0);
        let b = Mat::from_fn(1, 1, |_, _| 1.0);
        let (x, r) = solve_complex(&a, &b, &[2.0], &[0.0]);
        assert!((x[0].re - 1.0).abs() < 1e-14 && (x[0].im + 1.0).abs() < 1e-14);
        assert!(r < 1e-14);
    }
}
