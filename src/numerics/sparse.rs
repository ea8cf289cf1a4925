//! Sparse symmetric pencils K - sigma M and their LDL^T factorization (faer's sparse
//! simplicial LDL^T, in the natural order for a narrow band and under AMD otherwise), with
//! the inertia of D: the Sturm count.
//!
//! The factorization is LDL^T without pivoting, D diagonal (1 x 1 pivots only). By
//! Sylvester's law of inertia, P (K - sigma M) P^T = L D L^T has as many negative
//! eigenvalues as D has negative entries, and for M positive definite the eigenvalues of
//! K - sigma M below zero are in one-to-one correspondence with the eigenvalues lambda of
//! K x = lambda M x below sigma (Parlett, The Symmetric Eigenvalue Problem, sec. 3.3, the
//! spectrum slicing theorem). An indefinite matrix may have no LDL^T without pivoting; a
//! zero pivot is then reported as an error, never a silent answer.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltRegularization;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side};

/// Why a sparse factorization could not be made.
#[derive(Clone, Debug, PartialEq)]
pub enum SparseError {
    /// The symbolic analysis (ordering, fill) failed: out of memory or index overflow.
    Symbolic(String),
    /// A pivot of D was zero or not finite (column `index` of the permuted matrix).
    ZeroPivot { index: usize },
}

impl std::fmt::Display for SparseError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SparseError::Symbolic(s) => write!(f, "the sparse symbolic analysis failed: {s}"),
            SparseError::ZeroPivot { index } => {
                write!(f, "a zero pivot at step {index} of the LDL^T factorization")
            }
        }
    }
}

/// Two symmetric matrices K and M stored on one pattern (both triangles, compressed
/// columns, rows sorted, duplicates summed), so K - sigma M for any sigma is a pass over
/// the values and one symbolic analysis serves every shift.
pub struct Pencil {
    pub n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    k: Vec<f64>,
    m: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
}

/// A numeric LDL^T factorization of K - sigma M.
pub struct Factor<'a> {
    pencil: &'a Pencil,
    pub sigma: f64,
    values: Vec<f64>,
    /// Number of negative entries of D: the eigenvalues below sigma.
    pub negative: usize,
    /// The smallest |D_j| / |(K - sigma M)_jj| over the pivots: how close to singular.
    pub smallest_pivot_ratio: f64,
}

/// Up to this half-bandwidth the LDL^T keeps the natural order (see `symbolic_ldlt`).
pub const NATURAL_BAND: usize = 32;

/// The symbolic simplicial LDL^T of a symmetric pattern (both triangles, compressed
/// columns). A narrow band (a chain, a beam mesh, a tree numbered along its branches)
/// keeps its own order: its fill stays inside the band (George & Liu, Computer Solution of
/// Large Sparse Positive Definite Systems, sec. 4.2), the solves stream through memory and
/// no permutation is applied; anything wider is ordered by AMD. Simplicial: D is then one
/// entry per column, read directly for the inertia (and such patterns have small
/// supernodes anyway).
pub fn symbolic_ldlt(
    n: usize,
    col_ptr: &[usize],
    row_idx: &[usize],
) -> Result<SymbolicCholesky<usize>, SparseError> {
    let band = (0..n)
        .flat_map(|j| {
            row_idx[col_ptr[j]..col_ptr[j + 1]]
                .iter()
                .map(move |i| i.abs_diff(j))
        })
        .max()
        .unwrap_or(0);
    // The natural order as an explicit permutation: faer's `Identity` reads the pattern
    // as one triangle, and this one holds both.
    let ident: Vec<usize> = (0..n).collect();
    let ordering = if band <= NATURAL_BAND {
        SymmetricOrdering::Custom(faer::perm::PermRef::new_checked(&ident, &ident, n))
    } else {
        SymmetricOrdering::Amd
    };
    factorize_symbolic_cholesky(
        SymbolicSparseColMatRef::new_checked(n, n, col_ptr, None, row_idx),
        Side::Lower,
        ordering,
        CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SIMPLICIAL,
            ..Default::default()
        },
    )
    .map_err(|e| SparseError::Symbolic(format!("{e:?}")))
}

impl Pencil {
    /// Builds the pencil from triplets (row, column, value) of K and of M, each a full
    /// symmetric matrix (both triangles given, as `Triplets::add_outer` writes them).
    pub fn new(
        n: usize,
        k: &[(u32, u32, f64)],
        m: &[(u32, u32, f64)],
    ) -> Result<Pencil, SparseError> {
        // (column, row, value in K, value in M), sorted and merged: bucketed by column
        // (a counting sort, linear in the entries), then each column's few rows sorted,
        // since one sort of all of them is most of the time of a 10^5-coordinate mesh.
        let mut start = vec![0usize; n + 1];
        for &(_, j, _) in k.iter().chain(m) {
            start[j as usize + 1] += 1;
        }
        for j in 0..n {
            start[j + 1] += start[j];
        }
        let mut all: Vec<(u32, u32, f64, f64)> = vec![(0, 0, 0.0, 0.0); k.len() + m.len()];
        let mut next = start.clone();
        for (&(i, j, v), is_k) in k
            .iter()
            .map(|e| (e, true))
            .chain(m.iter().map(|e| (e, false)))
        {
            let slot = &mut next[j as usize];
            all[*slot] = if is_k { (j, i, v, 0.0) } else { (j, i, 0.0, v) };
            *slot += 1;
        }
        for j in 0..n {
            all[start[j]..start[j + 1]].sort_unstable_by_key(|e| e.1);
        }
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::with_capacity(all.len());
        let mut kv = Vec::with_capacity(all.len());
        let mut mv = Vec::with_capacity(all.len());
        let mut last: Option<(u32, u32)> = None;
        for (j, i, a, b) in all {
            if last == Some((j, i)) {
                if let (Some(x), Some(y)) = (kv.last_mut(), mv.last_mut()) {
                    *x += a;
                    *y += b;
                }
                continue;
            }
            last = Some((j, i));
            row_idx.push(i as usize);
            kv.push(a);
            mv.push(b);
            col_ptr[j as usize + 1] += 1;
        }
        // Every diagonal entry present, so that K - sigma M has one for any sigma.
        let mut has_diag = vec![false; n];
        {
            let mut p = 0;
            for j in 0..n {
                let c = col_ptr[j + 1];
                for r in &row_idx[p..p + c] {
                    if *r == j {
                        has_diag[j] = true;
                    }
                }
                p += c;
            }
        }
        if has_diag.iter().any(|d| !d) {
            // Rebuild with explicit zero diagonals (rare: a coordinate with no stamp).
            let mut trip_k: Vec<(u32, u32, f64)> = k.to_vec();
            for (j, d) in has_diag.iter().enumerate() {
                if !d {
                    trip_k.push((j as u32, j as u32, 0.0));
                }
            }
            return Pencil::new(n, &trip_k, m);
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let symbolic = symbolic_ldlt(n, &col_ptr, &row_idx)?;
        Ok(Pencil {
            n,
            col_ptr,
            row_idx,
            k: kv,
            m: mv,
            symbolic,
        })
    }

    fn spmv(&self, vals: &[f64], x: &[f64], y: &mut [f64]) {
        // Both triangles are stored, so column j of A is row j of A: y = A x by columns.
        for (j, yj) in y.iter_mut().enumerate() {
            let mut s = 0.0;
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                s += vals[p] * x[self.row_idx[p]];
            }
            *yj = s;
        }
    }

    /// y = A x for the symmetric matrix with these values on the pattern.
    pub fn values_mul(&self, vals: &[f64], x: &[f64], y: &mut [f64]) {
        self.spmv(vals, x, y)
    }

    /// y = K x
    pub fn k_mul(&self, x: &[f64], y: &mut [f64]) {
        self.spmv(&self.k, x, y)
    }

    /// y = M x
    pub fn m_mul(&self, x: &[f64], y: &mut [f64]) {
        self.spmv(&self.m, x, y)
    }

    fn inf_norm(&self, vals: &[f64]) -> f64 {
        (0..self.n)
            .map(|j| {
                (self.col_ptr[j]..self.col_ptr[j + 1])
                    .map(|p| vals[p].abs())
                    .sum::<f64>()
            })
            .fold(0.0, f64::max)
    }

    /// ||K||_inf (= ||K||_1 for a symmetric matrix), an upper bound of ||K||_2.
    pub fn k_norm(&self) -> f64 {
        self.inf_norm(&self.k)
    }

    pub fn m_norm(&self) -> f64 {
        self.inf_norm(&self.m)
    }

    /// How far rounding the entries of K can move its eigenvalues (in lambda units): an
    /// entrywise relative error eps moves lambda by at most eps || |D K D| || / lambda_min(D M D),
    /// D = diag(M)^-1/2; this takes the row sums of |D K D| (a bound of the 2-norm) and
    /// lambda_min(D M D) as 1/4 (a consistent mass has about 1/3 in its scaled form, a
    /// lumped one 1). For a mesh of n Hermite elements this is about eps n^4 of the lowest
    /// eigenvalue: the resolution of anything computed from the assembled K, a Sturm count
    /// included.
    pub fn k_rounding(&self) -> f64 {
        let (_, dm) = self.diagonals();
        let d: Vec<f64> = dm
            .iter()
            .map(|m| if *m > 0.0 { 1.0 / m.sqrt() } else { 0.0 })
            .collect();
        let worst = (0..self.n)
            .map(|j| {
                (self.col_ptr[j]..self.col_ptr[j + 1])
                    .map(|p| self.k[p].abs() * d[self.row_idx[p]] * d[j])
                    .sum::<f64>()
            })
            .fold(0.0, f64::max);
        4.0 * f64::EPSILON * worst
    }

    /// The diagonals of K and M.
    pub fn diagonals(&self) -> (Vec<f64>, Vec<f64>) {
        let mut dk = vec![0.0; self.n];
        let mut dm = vec![0.0; self.n];
        for j in 0..self.n {
            for p in self.col_ptr[j]..self.col_ptr[j + 1] {
                if self.row_idx[p] == j {
                    dk[j] += self.k[p];
                    dm[j] += self.m[p];
                }
            }
        }
        (dk, dm)
    }

    /// Where entry (i, j) sits in the pattern's values, if it is in the pattern.
    pub fn position(&self, i: usize, j: usize) -> Option<usize> {
        let (a, b) = (self.col_ptr[j], self.col_ptr[j + 1]);
        self.row_idx[a..b].binary_search(&i).ok().map(|p| a + p)
    }

    /// The values of K - sigma M on the pattern (to be changed further by the caller and
    /// handed to [`Pencil::negative_count`]).
    pub fn combined(&self, sigma: f64) -> Vec<f64> {
        self.k
            .iter()
            .zip(&self.m)
            .map(|(k, m)| k - sigma * m)
            .collect()
    }

    /// The LDL^T of the symmetric matrix with these values on the pattern (both
    /// triangles): its negative pivots count its negative eigenvalues (Sylvester's law),
    /// and it solves. A zero or non-finite pivot is an error: the caller moves off the
    /// singular point.
    pub fn factor_values(&self, vals: &[f64]) -> Result<Factor<'_>, SparseError> {
        let sym = SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        let a = SparseColMatRef::new(sym, vals);
        let mut values = vec![0.0; self.symbolic.len_val()];
        let par = Par::Seq;
        let mut mem = MemBuffer::try_new(
            self.symbolic
                .factorize_numeric_ldlt_scratch::<f64>(par, Default::default()),
        )
        .map_err(|_| SparseError::Symbolic("out of memory".into()))?;
        self.symbolic
            .factorize_numeric_ldlt(
                &mut values,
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
        let SymbolicCholeskyRaw::Simplicial(simp) = self.symbolic.raw() else {
            return Err(SparseError::Symbolic(
                "the factorization is not simplicial".into(),
            ));
        };
        let lp = simp.col_ptr();
        let mut negative = 0;
        let mut smallest = f64::INFINITY;
        let fwd: Option<Vec<usize>> = self.symbolic.perm().map(|p| p.arrays().0.to_vec());
        for j in 0..self.n {
            let d = values[lp[j]];
            if !d.is_finite() || d == 0.0 {
                return Err(SparseError::ZeroPivot { index: j });
            }
            negative += usize::from(d < 0.0);
            let orig = fwd.as_ref().map_or(j, |f| f[j]);
            let a = self.position(orig, orig).map_or(0.0, |p| vals[p].abs());
            smallest = smallest.min(if a > 0.0 { d.abs() / a } else { f64::INFINITY });
        }
        Ok(Factor {
            pencil: self,
            sigma: f64::NAN,
            values,
            negative,
            smallest_pivot_ratio: smallest,
        })
    }

    /// Factors K - sigma M = P^T L D L^T P.
    pub fn factor(&self, sigma: f64) -> Result<Factor<'_>, SparseError> {
        let mut f = self.factor_values(&self.combined(sigma))?;
        f.sigma = sigma;
        Ok(f)
    }
}

impl Factor<'_> {
    /// Solves (K - sigma M) X = B in place for every column of B at once (one pass over
    /// the factor for the block).
    pub fn solve_block(&self, b: MatMut<'_, f64>) {
        // The simplicial solve is sequential: a block of several columns is split into
        // one band of columns per thread.
        let threads = rayon::current_num_threads().min(b.ncols()).max(1);
        if threads == 1 {
            self.solve_band(b);
            return;
        }
        use rayon::prelude::*;
        b.par_col_partition_mut(threads)
            .for_each(|band| self.solve_band(band));
    }

    fn solve_band(&self, b: MatMut<'_, f64>) {
        let ldlt =
            faer::sparse::linalg::cholesky::LdltRef::new(&self.pencil.symbolic, &self.values);
        let mut mem = MemBuffer::new(
            self.pencil
                .symbolic
                .solve_in_place_scratch::<f64>(b.ncols(), Par::Seq),
        );
        ldlt.solve_in_place_with_conj(Conj::No, b, Par::Seq, MemStack::new(&mut mem));
    }

    /// Solves (K - sigma M) x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.pencil.n;
        self.solve_block(MatMut::from_column_major_slice_mut(b, n, 1));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fixed-free chain of n unit masses and unit springs.
    type Entries = Vec<(u32, u32, f64)>;

    fn chain(n: usize) -> (Entries, Entries) {
        let mut k = Vec::new();
        let mut m = Vec::new();
        for i in 0..n as u32 {
            m.push((i, i, 1.0));
            k.push((i, i, 1.0));
            if i > 0 {
                k.push((i - 1, i - 1, 1.0));
                k.push((i - 1, i, -1.0));
                k.push((i, i - 1, -1.0));
            }
        }
        (k, m)
    }

    #[test]
    fn sturm_count_matches_closed_form() {
        let n = 50;
        let (k, m) = chain(n);
        let p = Pencil::new(n, &k, &m).unwrap();
        let lam = |j: usize| {
            let s = ((2 * j - 1) as f64 * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64)).sin();
            4.0 * s * s
        };
        for j in 1..=n {
            let f = p.factor(lam(j) * (1.0 + 1e-9)).unwrap();
            assert_eq!(f.negative, j);
        }
        let f = p.factor(0.0).unwrap();
        assert_eq!(f.negative, 0);
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let mut b = vec![0.0; n];
        p.k_mul(&x, &mut b);
        f.solve(&mut b);
        for (a, b) in x.iter().zip(&b) {
            assert!((a - b).abs() < 1e-10);
        }
    }
}
