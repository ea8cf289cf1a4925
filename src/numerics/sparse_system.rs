//! Several sparse symmetric matrices (K, C, M, the hysteretic K_loss) stored on one
//! compressed-column pattern, so that any combination a K + b C + c M is a pass over the
//! values and one symbolic analysis serves every combination; with the factorizations the
//! direct routes need:
//!
//! - `Ldlt`: faer's simplicial sparse LDL^T (natural order for a narrow band, AMD
//!   otherwise: `sparse::symbolic_ldlt`) of a real combination
//!   (K for a static solve, K + gamma/(beta h) C + 1/(beta h^2) M for a Newmark step, M for
//!   an acceleration), without pivoting, D diagonal. By Sylvester's law of inertia the
//!   signs of D are those of the matrix's eigenvalues; a zero or non-finite pivot is an
//!   error, never a silent answer. Its solve reuses one scratch buffer (no allocation).
//! - `ComplexLu`: faer's sparse LU with partial (row) pivoting under COLAMD of a complex
//!   combination Z = A + i B (the impedance K - w^2 M + i (w C + K_loss)). Z is complex
//!   symmetric, not Hermitian, so faer's LDL^T (Hermitian) does not apply; the LU works on
//!   the n x n complex matrix rather than the 2n x 2n real block form, half the unknowns
//!   and a quarter of the entries.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::cholesky::{LdltRef, SymbolicCholesky, SymbolicCholeskyRaw};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{c64, Conj, MatMut, Par, Side};

pub use super::sparse::SparseError;

pub use super::sparse::NATURAL_BAND;

/// Matrices on one pattern: both triangles, compressed columns, rows sorted, duplicates
/// summed, every diagonal entry present (explicitly zero where no matrix has one).
pub struct SymSystem {
    pub n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    /// One value array per matrix given, in the order given.
    values: Vec<Vec<f64>>,
    /// Position of the diagonal entry of each column in the value arrays.
    diag: Vec<usize>,
    /// The LDL^T symbolic analysis (AMD ordering, elimination tree), made on first use.
    symbolic: std::cell::OnceCell<Result<SymbolicCholesky<usize>, SparseError>>,
}

impl SymSystem {
    /// Builds the system from triplets (row, column, value), each list a full symmetric
    /// matrix of order n (both triangles given, as `Triplets::add_outer` writes them).
    pub fn new(n: usize, matrices: &[&[(u32, u32, f64)]]) -> Result<SymSystem, SparseError> {
        let count = matrices.len();
        let total: usize = matrices.iter().map(|m| m.len()).sum::<usize>() + n;
        // (column, row, which matrix, value), sorted by position then merged; the explicit
        // diagonal zeros (which = count) make every diagonal entry present.
        let mut all: Vec<(u32, u32, usize, f64)> = Vec::with_capacity(total);
        for (w, m) in matrices.iter().enumerate() {
            for &(i, j, v) in m.iter() {
                if i as usize >= n || j as usize >= n {
                    return Err(SparseError::Symbolic(format!(
                        "entry ({i}, {j}) outside a matrix of order {n}"
                    )));
                }
                all.push((j, i, w, v));
            }
        }
        all.extend((0..n as u32).map(|j| (j, j, count, 0.0)));
        all.sort_unstable_by_key(|e| (e.0, e.1));
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(all.len());
        let mut values: Vec<Vec<f64>> = vec![Vec::with_capacity(all.len()); count];
        let mut diag = vec![0usize; n];
        let mut last: Option<(u32, u32)> = None;
        for (j, i, w, v) in all {
            if last != Some((j, i)) {
                last = Some((j, i));
                if i == j {
                    diag[j as usize] = row_idx.len();
                }
                row_idx.push(i as usize);
                for vals in values.iter_mut() {
                    vals.push(0.0);
                }
                col_ptr[j as usize + 1] += 1;
            }
            if w < count {
                if let Some(x) = values[w].last_mut() {
                    *x += v;
                }
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        Ok(SymSystem {
            n,
            col_ptr,
            row_idx,
            values,
            diag,
            symbolic: std::cell::OnceCell::new(),
        })
    }

    /// Number of stored entries (both triangles).
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// The values of sum_k coef[k] A_k on the pattern.
    pub fn combine(&self, coef: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.nnz()];
        for (vals, c) in self.values.iter().zip(coef) {
            if *c != 0.0 {
                for (o, v) in out.iter_mut().zip(vals) {
                    *o += c * v;
                }
            }
        }
        out
    }

    /// The values of matrix `which` (in the order given to `new`).
    pub fn values(&self, which: usize) -> &[f64] {
        &self.values[which]
    }

    /// Whether matrix `which` has no nonzero entry.
    pub fn is_zero(&self, which: usize) -> bool {
        self.values[which].iter().all(|v| *v == 0.0)
    }

    /// y = A x for values `vals` on the pattern. Both triangles are stored, so column j of
    /// A is row j: y_j = sum over column j.
    pub fn mul_values(&self, vals: &[f64], x: &[f64], y: &mut [f64]) {
        for (j, yj) in y.iter_mut().enumerate() {
            let (p0, p1) = (self.col_ptr[j], self.col_ptr[j + 1]);
            *yj = self.row_idx[p0..p1]
                .iter()
                .zip(&vals[p0..p1])
                .map(|(i, v)| v * x[*i])
                .sum();
        }
    }

    /// y = A_which x
    pub fn mul(&self, which: usize, x: &[f64], y: &mut [f64]) {
        self.mul_values(&self.values[which], x, y)
    }

    /// y = f + A x + B u for two value arrays on the pattern, in one pass.
    pub fn mul2_add(
        &self,
        f: &[f64],
        (a, x): (&[f64], &[f64]),
        (b, u): (&[f64], &[f64]),
        y: &mut [f64],
    ) {
        for (j, (yj, fj)) in y.iter_mut().zip(f).enumerate() {
            let (p0, p1) = (self.col_ptr[j], self.col_ptr[j + 1]);
            let mut s = 0.0;
            for p in p0..p1 {
                let i = self.row_idx[p];
                s += a[p] * x[i] + b[p] * u[i];
            }
            *yj = fj + s;
        }
    }

    /// y = f + A x + B u + C w for three value arrays on the pattern, in one pass: the
    /// right side of a Newmark step without intermediate products.
    #[allow(clippy::too_many_arguments)]
    pub fn mul3_add(
        &self,
        f: &[f64],
        (a, x): (&[f64], &[f64]),
        (b, u): (&[f64], &[f64]),
        (c, w): (&[f64], &[f64]),
        y: &mut [f64],
    ) {
        for (j, (yj, fj)) in y.iter_mut().zip(f).enumerate() {
            let (p0, p1) = (self.col_ptr[j], self.col_ptr[j + 1]);
            let mut s = *fj;
            for p in p0..p1 {
                let i = self.row_idx[p];
                s += a[p] * x[i] + b[p] * u[i] + c[p] * w[i];
            }
            *yj = s;
        }
    }

    /// The diagonal of values `vals`.
    pub fn diagonal(&self, vals: &[f64]) -> Vec<f64> {
        self.diag.iter().map(|&p| vals[p]).collect()
    }

    /// Whether values `vals` are diagonal (no nonzero off the diagonal).
    pub fn is_diagonal(&self, vals: &[f64]) -> bool {
        (0..self.n).all(|j| {
            (self.col_ptr[j]..self.col_ptr[j + 1]).all(|p| self.row_idx[p] == j || vals[p] == 0.0)
        })
    }

    /// max_j sum_i |a_ij| (the 1-norm = the infinity norm of a symmetric matrix), an upper
    /// bound of the 2-norm.
    pub fn norm1(&self, vals: &[f64]) -> f64 {
        (0..self.n)
            .map(|j| {
                vals[self.col_ptr[j]..self.col_ptr[j + 1]]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }

    /// max_j sum_i |a_ij| / d_j: Gershgorin's bound on the eigenvalues of D^-1 A for a
    /// positive diagonal D (Golub & Van Loan, Matrix Computations, thm. 7.2.1).
    pub fn gershgorin(&self, vals: &[f64], d: &[f64]) -> f64 {
        (0..self.n)
            .map(|j| {
                vals[self.col_ptr[j]..self.col_ptr[j + 1]]
                    .iter()
                    .map(|v| v.abs())
                    .sum::<f64>()
                    / d[j]
            })
            .fold(0.0, f64::max)
    }

    /// vals_jj += d_j for every column j (a diagonal shift on the pattern).
    pub fn add_diagonal(&self, vals: &mut [f64], d: &[f64]) {
        for (p, dj) in self.diag.iter().zip(d) {
            vals[*p] += dj;
        }
    }

    /// The largest |entry| of values `vals`.
    pub fn max_abs(&self, vals: &[f64]) -> f64 {
        vals.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    fn symbolic_ref(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    fn symbolic(&self) -> Result<&SymbolicCholesky<usize>, SparseError> {
        self.symbolic
            .get_or_init(|| super::sparse::symbolic_ldlt(self.n, &self.col_ptr, &self.row_idx))
            .as_ref()
            .map_err(|e| e.clone())
    }

    /// The LDL^T factorization of the symmetric matrix with values `vals` on the pattern.
    pub fn ldlt(&self, vals: &[f64]) -> Result<Ldlt<'_>, SparseError> {
        let symbolic = self.symbolic()?;
        let a = SparseColMatRef::new(self.symbolic_ref(), vals);
        let mut factor = vec![0.0; symbolic.len_val()];
        let par = Par::Seq;
        let mut mem = MemBuffer::try_new(
            symbolic.factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| SparseError::Symbolic("out of memory".into()))?;
        symbolic
            .factorize_numeric_ldlt(
                &mut factor,
                a,
                Side::Lower,
                LdltRegularization::default(),
                par,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .map_err(|e| match e {
                faer::linalg::cholesky::ldlt::factor::LdltError::ZeroPivot { index } => {
                    SparseError::ZeroPivot { index }
                }
            })?;
        let SymbolicCholeskyRaw::Simplicial(simp) = symbolic.raw() else {
            return Err(SparseError::Symbolic(
                "the factorization is not simplicial".into(),
            ));
        };
        // In the simplicial layout the first stored entry of column j of L is D_j.
        let lp = simp.col_ptr();
        let fwd: Option<Vec<usize>> = symbolic.perm().map(|p| p.arrays().0.to_vec());
        let mut negative = 0;
        let mut smallest = f64::INFINITY;
        for j in 0..self.n {
            let d = factor[lp[j]];
            if !d.is_finite() || d == 0.0 {
                return Err(SparseError::ZeroPivot { index: j });
            }
            if d < 0.0 {
                negative += 1;
            }
            let orig = fwd.as_ref().map_or(j, |f| f[j]);
            let a = vals[self.diag[orig]].abs();
            smallest = smallest.min(if a > 0.0 { d.abs() / a } else { f64::INFINITY });
        }
        let scratch = MemBuffer::try_new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq))
            .map_err(|_| SparseError::Symbolic("out of memory".into()))?;
        Ok(Ldlt {
            symbolic,
            n: self.n,
            factor,
            scratch,
            negative,
            smallest_pivot_ratio: smallest,
        })
    }

    /// The LU factorization of Z = A + i B, A and B value arrays on the pattern.
    pub fn complex_lu(&self, re: &[f64], im: &[f64]) -> Result<ComplexLu, SparseError> {
        let sym = SymbolicSparseColMat::new_checked(
            self.n,
            self.n,
            self.col_ptr.clone(),
            None,
            self.row_idx.clone(),
        );
        let vals: Vec<c64> = re.iter().zip(im).map(|(a, b)| c64::new(*a, *b)).collect();
        let z = SparseColMat::new(sym, vals);
        let lu = z
            .sp_lu()
            .map_err(|e| SparseError::Symbolic(format!("the sparse LU failed: {e:?}")))?;
        Ok(ComplexLu { n: self.n, lu })
    }

    /// y = (A + i B) x for complex x = (xr, xi): (yr, yi) = (A xr - B xi, A xi + B xr).
    pub fn mul_complex(
        &self,
        (re, im): (&[f64], &[f64]),
        (xr, xi): (&[f64], &[f64]),
        (yr, yi): (&mut [f64], &mut [f64]),
    ) {
        for j in 0..self.n {
            let (mut sr, mut si) = (0.0, 0.0);
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                let i = self.row_idx[p];
                sr += re[p] * xr[i] - im[p] * xi[i];
                si += re[p] * xi[i] + im[p] * xr[i];
            }
            yr[j] = sr;
            yi[j] = si;
        }
    }
}

/// A numeric LDL^T factorization P A P^T = L D L^T.
pub struct Ldlt<'a> {
    symbolic: &'a SymbolicCholesky<usize>,
    n: usize,
    factor: Vec<f64>,
    scratch: MemBuffer,
    /// Number of negative entries of D: the negative eigenvalues of A.
    pub negative: usize,
    /// The smallest |D_j| / |A_jj| over the pivots: how close to singular A is.
    pub smallest_pivot_ratio: f64,
}

impl Ldlt<'_> {
    /// Entries stored in the factor (L's and D's).
    pub fn nnz(&self) -> usize {
        self.factor.len()
    }

    /// Solves A x = b in place; no allocation (the scratch is the factor's own).
    pub fn solve(&mut self, b: &mut [f64]) {
        let ldlt = LdltRef::new(self.symbolic, &self.factor);
        let rhs = MatMut::from_column_major_slice_mut(b, self.n, 1);
        ldlt.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.scratch));
    }
}

/// A sparse LU factorization of a complex matrix.
pub struct ComplexLu {
    n: usize,
    lu: faer::sparse::linalg::solvers::Lu<usize, c64>,
}

impl ComplexLu {
    /// Solves Z x = b for b = (br, bi); returns x.
    pub fn solve(&self, br: &[f64], bi: &[f64]) -> Vec<c64> {
        let mut rhs = faer::Mat::<c64>::from_fn(self.n, 1, |i, _| c64::new(br[i], bi[i]));
        self.lu.solve_in_place(rhs.as_mut());
        (0..self.n).map(|i| rhs[(i, 0)]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type Entries = Vec<(u32, u32, f64)>;

    /// A fixed-free chain: unit springs, masses 1 + i/n, dampers 0.1 between neighbours.
    fn chain(n: usize) -> (Entries, Entries, Entries) {
        let (mut k, mut m, mut c) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n as u32 {
            m.push((i, i, 1.0 + i as f64 / n as f64));
            k.push((i, i, 1.0));
            if i > 0 {
                k.push((i - 1, i - 1, 1.0));
                k.push((i - 1, i, -1.0));
                k.push((i, i - 1, -1.0));
                c.push((i - 1, i - 1, 0.1));
                c.push((i - 1, i, -0.1));
                c.push((i, i - 1, -0.1));
                c.push((i, i, 0.1));
            }
        }
        (k, c, m)
    }

    fn dense(n: usize, e: &[(u32, u32, f64)]) -> Vec<Vec<f64>> {
        let mut a = vec![vec![0.0; n]; n];
        for &(i, j, v) in e {
            a[i as usize][j as usize] += v;
        }
        a
    }

    #[test]
    fn products_match_dense() {
        let n = 30;
        let (k, c, m) = chain(n);
        let s = SymSystem::new(n, &[&k, &c, &m]).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
        let mut y = vec![0.0; n];
        let vals = s.combine(&[1.0, 2.0, 3.0]);
        s.mul_values(&vals, &x, &mut y);
        let (kd, cd, md) = (dense(n, &k), dense(n, &c), dense(n, &m));
        for i in 0..n {
            let want: f64 = (0..n)
                .map(|j| (kd[i][j] + 2.0 * cd[i][j] + 3.0 * md[i][j]) * x[j])
                .sum();
            assert!((y[i] - want).abs() < 1e-12);
        }
        let f = vec![1.0; n];
        let mut z = vec![0.0; n];
        s.mul3_add(
            &f,
            (s.values(0), &x),
            (s.values(1), &x),
            (s.values(2), &x),
            &mut z,
        );
        for i in 0..n {
            assert!(
                (z[i]
                    - (1.0 + {
                        let mut t = 0.0;
                        for j in 0..n {
                            t += (kd[i][j] + cd[i][j] + md[i][j]) * x[j];
                        }
                        t
                    }))
                .abs()
                    < 1e-12
            );
        }
        assert!(s.is_diagonal(s.values(2)));
        assert!(!s.is_diagonal(s.values(0)));
    }

    #[test]
    fn ldlt_solves_and_counts_inertia() {
        let n = 40;
        let (k, c, m) = chain(n);
        let s = SymSystem::new(n, &[&k, &c, &m]).unwrap();
        let x: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64).cos()).collect();
        let vals = s.combine(&[1.0, 0.5, 4.0]);
        let mut b = vec![0.0; n];
        s.mul_values(&vals, &x, &mut b);
        let mut f = s.ldlt(&vals).unwrap();
        assert_eq!(f.negative, 0);
        f.solve(&mut b);
        for (a, b) in x.iter().zip(&b) {
            assert!((a - b).abs() < 1e-10, "{a} {b}");
        }
        // K - 10 M is indefinite: every lambda of the chain is below 4 / min(m) = 4.
        let f = s.ldlt(&s.combine(&[1.0, 0.0, -10.0])).unwrap();
        assert_eq!(f.negative, n);
    }

    #[test]
    fn wide_band_is_ordered_and_solved() {
        // A star: every coordinate tied to coordinate 0 (band n - 1 > NATURAL_BAND, so AMD).
        let n = 80;
        let mut k = Vec::new();
        for i in 1..n as u32 {
            k.extend([(0, 0, 1.0), (0, i, -1.0), (i, 0, -1.0), (i, i, 2.0)]);
        }
        k.push((0, 0, 1.0));
        let s = SymSystem::new(n, &[&k]).unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
        let mut b = vec![0.0; n];
        s.mul(0, &x, &mut b);
        let mut f = s.ldlt(s.values(0)).unwrap();
        assert_eq!(f.negative, 0);
        f.solve(&mut b);
        for (a, b) in x.iter().zip(&b) {
            assert!((a - b).abs() < 1e-10, "{a} {b}");
        }
    }

    #[test]
    fn singular_is_reported() {
        // A free-free pair: K = [[1, -1], [-1, 1]] is singular.
        let k = vec![(0, 0, 1.0), (0, 1, -1.0), (1, 0, -1.0), (1, 1, 1.0)];
        let s = SymSystem::new(2, &[&k]).unwrap();
        match s.ldlt(s.values(0)) {
            Err(SparseError::ZeroPivot { .. }) => {}
            Ok(f) => assert!(f.smallest_pivot_ratio < 1e-12),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn complex_lu_solves_impedance() {
        let n = 50;
        let (k, c, m) = chain(n);
        let s = SymSystem::new(n, &[&k, &c, &m]).unwrap();
        let w = 1.3;
        let re = s.combine(&[1.0, 0.0, -w * w]);
        let im = s.combine(&[0.0, w, 0.0]);
        let lu = s.complex_lu(&re, &im).unwrap();
        let br: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let bi: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
        let x = lu.solve(&br, &bi);
        let xr: Vec<f64> = x.iter().map(|z| z.re).collect();
        let xi: Vec<f64> = x.iter().map(|z| z.im).collect();
        let (mut yr, mut yi) = (vec![0.0; n], vec![0.0; n]);
        s.mul_complex((&re, &im), (&xr, &xi), (&mut yr, &mut yi));
        for i in 0..n {
            assert!((yr[i] - br[i]).abs() < 1e-10 && (yi[i] - bi[i]).abs() < 1e-10);
        }
    }

    #[test]
    fn entry_outside_is_an_error() {
        let k = vec![(0, 5, 1.0)];
        assert!(SymSystem::new(2, &[&k]).is_err());
    }
}
