//! Banded symmetric matrices: chains and beams have a narrow band, so a time-stepping solve
//! costs O(n b^2) to factor and O(n b) per step instead of O(n^3) and O(n^2).

use faer::{c64, Mat};

/// The half-bandwidth of a matrix: the largest |i - j| of a nonzero entry.
pub fn bandwidth(ms: &[&Mat<f64>]) -> usize {
    let mut b = 0;
    for m in ms {
        // Per column, the first and the last nonzero: a contiguous scan from each end.
        for j in 0..m.ncols() {
            let col = m.col_as_slice(j);
            if let Some(first) = col.iter().position(|x| *x != 0.0) {
                b = b.max(j.saturating_sub(first));
            }
            if let Some(last) = col.iter().rposition(|x| *x != 0.0) {
                b = b.max(last.saturating_sub(j));
            }
        }
    }
    b
}

/// A symmetric matrix stored by its lower band, flat: row i holds columns i-b..=i in
/// b + 1 slots (the slots left of column 0 hold zeros), so every row has the same stride
/// and the per-step loops run without bounds juggling.
pub struct Band {
    n: usize,
    b: usize,
    data: Vec<f64>,
    /// 1 / L_ii once factored (a multiply per row instead of a divide in each solve).
    inv_diag: Vec<f64>,
    /// Once factored, L scaled for the two substitutions, in the row layout of `data`:
    /// forward L_ik / L_ii, backward L_ji / L_ii (stored at (j, i)). Each substitution step
    /// is then y_i = r_i / L_ii - sum of scaled terms, so the chain from one unknown to the
    /// next is a single multiply-add.
    fwd: Vec<f64>,
    bwd: Vec<f64>,
    /// A tridiagonal factor's twisted form (solved from both ends at once).
    twisted: Option<Twisted>,
    /// No entry off the diagonal (a lumped mass matrix): products are one multiply a row.
    diagonal: bool,
}

/// The twisted (two-sided) factorization of an SPD tridiagonal matrix, diagonal a_i and
/// off-diagonal b_i = A(i, i-1): top-down pivots p_i = a_i - b_i^2 / p_(i-1) for i <= k,
/// bottom-up q_i = a_i - b_(i+1)^2 / q_(i+1) for i >= k, and the twist pivot
/// g = p_k + q_k - a_k (Parlett & Dhillon, twisted factorizations). A solve runs two
/// independent elimination chains, from the top and from the bottom to row k, then two
/// back-substitutions outwards: half the serial latency of one chain through all rows.
#[derive(Clone, Debug)]
struct Twisted {
    k: usize,
    /// b_i (index i, A(i, i-1)); b_0 unused.
    b: Vec<f64>,
    /// l_i = b_i / p_(i-1) (i in 1..=k) and u_i = b_(i+1) / q_(i+1) (i in k..n-1).
    l: Vec<f64>,
    u: Vec<f64>,
    /// 1 / p_i (i < k), 1 / q_i (i > k), 1 / g at k.
    inv: Vec<f64>,
}

impl Twisted {
    fn of(a: &Band) -> Option<Twisted> {
        let n = a.n;
        if a.b != 1 || n < 4 {
            return None;
        }
        let diag: Vec<f64> = (0..n).map(|i| a.data[i * 2 + 1]).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| if i > 0 { a.data[i * 2] } else { 0.0 })
            .collect();
        let k = n / 2;
        let mut p = vec![0.0; n];
        let mut q = vec![0.0; n];
        let (mut l, mut u) = (vec![0.0; n], vec![0.0; n]);
        p[0] = diag[0];
        for i in 1..=k {
            l[i] = b[i] / p[i - 1];
            p[i] = diag[i] - b[i] * l[i];
        }
        q[n - 1] = diag[n - 1];
        for i in (k..n - 1).rev() {
            u[i] = b[i + 1] / q[i + 1];
            q[i] = diag[i] - b[i + 1] * u[i];
        }
        let g = p[k] + q[k] - diag[k];
        let ok = p[..k]
            .iter()
            .chain(&q[k + 1..])
            .all(|x| *x > 0.0 && x.is_finite())
            && g > 0.0
            && g.is_finite();
        if !ok {
            return None;
        }
        let inv: Vec<f64> = (0..n)
            .map(|i| match i.cmp(&k) {
                std::cmp::Ordering::Less => 1.0 / p[i],
                std::cmp::Ordering::Greater => 1.0 / q[i],
                std::cmp::Ordering::Equal => 1.0 / g,
            })
            .collect();
        Some(Twisted { k, b, l, u, inv })
    }

    fn solve(&self, r: &mut [f64]) {
        let n = r.len();
        let k = self.k;
        // Eliminate towards row k from both ends at once: r_i -= l_i r_(i-1) (top, i < k)
        // and r_i -= u_i r_(i+1) (bottom, i > k), two independent chains.
        let (mut top, mut bot) = (r[0], r[n - 1]);
        let steps = (k - 1).max(n - 2 - k);
        for s in 1..=steps {
            let i = s;
            if i < k {
                top = r[i] - self.l[i] * top;
                r[i] = top;
            }
            let j = n - 1 - s;
            if j > k {
                bot = r[j] - self.u[j] * bot;
                r[j] = bot;
            }
        }
        let xk = (r[k] - self.l[k] * r[k - 1] - self.u[k] * r[k + 1]) * self.inv[k];
        r[k] = xk;
        // Back out from row k in both directions: x_i = (r_i - b_(i+1) x_(i+1)) / p_i above,
        // x_i = (r_i - b_i x_(i-1)) / q_i below.
        let (mut up, mut down) = (xk, xk);
        let steps = k.max(n - 1 - k);
        for s in 1..=steps {
            if s <= k {
                let i = k - s;
                up = (r[i] - self.b[i + 1] * up) * self.inv[i];
                r[i] = up;
            }
            let j = k + s;
            if j < n {
                down = (r[j] - self.b[j] * down) * self.inv[j];
                r[j] = down;
            }
        }
    }
}

impl Band {
    pub fn from_dense(m: &Mat<f64>, b: usize) -> Band {
        let n = m.nrows();
        let w = b + 1;
        let mut data = vec![0.0; n * w];
        for i in 0..n {
            for j in i.saturating_sub(b)..=i {
                data[i * w + (j + b - i)] = m[(i, j)];
            }
        }
        let diagonal = (0..n).all(|i| (0..b).all(|p| data[i * w + p] == 0.0));
        Band {
            n,
            b,
            data,
            inv_diag: Vec::new(),
            fwd: Vec::new(),
            bwd: Vec::new(),
            twisted: None,
            diagonal,
        }
    }

    /// sum of w * A over same-shaped bands (K + c1 C + c2 M without dense temporaries).
    pub fn combine(parts: &[(&Band, f64)]) -> Option<Band> {
        let (first, _) = parts.first()?;
        let mut data = vec![0.0; first.data.len()];
        for (b, w) in parts {
            if b.n != first.n || b.b != first.b {
                return None;
            }
            for (d, x) in data.iter_mut().zip(&b.data) {
                *d += w * x;
            }
        }
        let w = first.b + 1;
        let diagonal = (0..first.n).all(|i| (0..first.b).all(|p| data[i * w + p] == 0.0));
        Some(Band {
            n: first.n,
            b: first.b,
            data,
            inv_diag: Vec::new(),
            fwd: Vec::new(),
            bwd: Vec::new(),
            twisted: None,
            diagonal,
        })
    }

    /// Entry (i, j) with i >= j; zero outside the band.
    fn get(&self, i: usize, j: usize) -> f64 {
        if i - j > self.b {
            0.0
        } else {
            self.data[i * (self.b + 1) + (j + self.b - i)]
        }
    }

    fn set(&mut self, i: usize, j: usize, v: f64) {
        let w = self.b + 1;
        self.data[i * w + (j + self.b - i)] = v;
    }

    /// y = A x for the symmetric A.
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        let (n, b, w) = (self.n, self.b, self.b + 1);
        if self.diagonal {
            for (i, (yi, xi)) in y.iter_mut().zip(x).enumerate().take(n) {
                *yi = self.data[i * w + b] * xi;
            }
            return;
        }
        if b == 1 && n >= 3 {
            // Tridiagonal (chains): each row reads its neighbours; no scatter. Row i is
            // (l_i, d_i) at data[2i..2i+2] and its upper neighbour's coefficient is l_(i+1),
            // so data[2i..2i+3] meets x[i-1..i+2]: windows, without bounds checks.
            let d = &self.data;
            y[0] = d[1] * x[0] + d[2] * x[1];
            for (yi, (xw, dw)) in y[1..n - 1]
                .iter_mut()
                .zip(x.windows(3).zip(d[2..].windows(3).step_by(2)))
            {
                *yi = dw[0] * xw[0] + dw[1] * xw[1] + dw[2] * xw[2];
            }
            y[n - 1] = d[2 * (n - 1)] * x[n - 2] + d[2 * (n - 1) + 1] * x[n - 1];
            return;
        }
        y.iter_mut().for_each(|yi| *yi = 0.0);
        for i in 0..n {
            let row = &self.data[i * w..(i + 1) * w];
            let lo = i.saturating_sub(b);
            let off = lo + b - i;
            let mut acc = row[b] * x[i];
            for (k, a) in row[off..b].iter().enumerate() {
                let j = lo + k;
                acc += a * x[j];
                y[j] += a * x[i];
            }
            y[i] += acc;
        }
    }

    /// The lower band of a symmetric matrix given as (row, column, value) triplets with
    /// both orientations of each off-diagonal pair (as the assembly's energy stamps are),
    /// duplicates summed. None when an entry lies outside the band b or the two triangles
    /// differ (the matrix is not symmetric after all).
    pub fn from_triplets(n: usize, b: usize, entries: &[(u32, u32, f64)]) -> Option<Band> {
        let w = b + 1;
        let mut data = vec![0.0; n * w];
        let mut upper = vec![0.0; n * w];
        for &(i, j, v) in entries {
            let (i, j) = (i as usize, j as usize);
            if i >= n || j >= n || i.abs_diff(j) > b {
                return None;
            }
            if j <= i {
                data[i * w + (j + b - i)] += v;
            } else {
                upper[j * w + (i + b - j)] += v;
            }
        }
        let scale = data.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for i in 0..n {
            for p in 0..b {
                let (lo, up) = (data[i * w + p], upper[i * w + p]);
                if (lo - up).abs() > 1e-12 * scale {
                    return None;
                }
            }
        }
        let diagonal = (0..n).all(|i| (0..b).all(|p| data[i * w + p] == 0.0));
        Some(Band {
            n,
            b,
            data,
            inv_diag: Vec::new(),
            fwd: Vec::new(),
            bwd: Vec::new(),
            twisted: None,
            diagonal,
        })
    }

    /// How many eigenvalues of A x = lambda D x (D diagonal, positive) lie below sigma: the
    /// negative pivots of the LDL^T factorization of A - sigma D (Sylvester's law of
    /// inertia; the Sturm count of the tridiagonal case). A zero pivot is nudged to a
    /// round-off-sized negative one, which counts sigma as above a double eigenvalue's
    /// share only in the measure-zero case of an exact hit.
    pub fn count_below(&self, d: &[f64], sigma: f64) -> usize {
        let (n, b, w) = (self.n, self.b, self.b + 1);
        let scale = self
            .data
            .iter()
            .fold(0.0f64, |m, x| m.max(x.abs()))
            .max(d.iter().fold(0.0f64, |m, x| m.max((sigma * x).abs())))
            .max(f64::MIN_POSITIVE);
        // L (unit lower, by its band) and the pivots, row by row.
        let mut l = vec![0.0; n * w];
        let mut piv = vec![0.0; n];
        let mut negative = 0;
        for i in 0..n {
            let lo = i.saturating_sub(b);
            for j in lo..i {
                // (A - sigma D)_ij - sum_k L_ik piv_k L_jk, then / piv_j
                let mut s = self.data[i * w + (j + b - i)];
                for k in i.saturating_sub(b).max(j.saturating_sub(b))..j {
                    s -= l[i * w + (k + b - i)] * piv[k] * l[j * w + (k + b - j)];
                }
                l[i * w + (j + b - i)] = s / piv[j];
            }
            let mut s = self.data[i * w + b] - sigma * d[i];
            for k in lo..i {
                let lik = l[i * w + (k + b - i)];
                s -= lik * lik * piv[k];
            }
            if s == 0.0 || !s.is_finite() {
                s = -f64::EPSILON * scale;
            }
            piv[i] = s;
            if s < 0.0 {
                negative += 1;
            }
        }
        negative
    }

    /// The largest eigenvalue of A x = lambda D x (A symmetric, D diagonal and positive) by
    /// bisection on `count_below` between Gershgorin bounds, to 1e-15 of its size.
    pub fn largest_eigenvalue(&self, d: &[f64]) -> f64 {
        let (n, b, w) = (self.n, self.b, self.b + 1);
        // Row sums of |D^-1/2 A D^-1/2| bound |lambda|.
        let mut bound = 0.0f64;
        for i in 0..n {
            let mut r = 0.0;
            for j in i.saturating_sub(b)..(i + b + 1).min(n) {
                let a = if j <= i {
                    self.data[i * w + (j + b - i)]
                } else {
                    self.data[j * w + (i + b - j)]
                };
                r += a.abs() / (d[i] * d[j]).sqrt();
            }
            bound = bound.max(r);
        }
        let (mut lo, mut hi) = (-bound, bound * (1.0 + 1e-12) + f64::MIN_POSITIVE);
        for _ in 0..200 {
            if hi - lo <= 1e-15 * hi.abs().max(lo.abs()) {
                break;
            }
            let mid = 0.5 * (lo + hi);
            if self.count_below(d, mid) == n {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// The banded Cholesky factor L (A = L L^T), or None when A is not positive definite.
    pub fn cholesky(&self) -> Option<Band> {
        self.cholesky_with(0.0)
    }

    /// Cholesky, also None when a pivot falls to `floor` times its column's diagonal or
    /// below: A is then singular to working precision (a rigid-body mode leaves a last
    /// pivot of round-off size) or nearly so.
    pub fn cholesky_with(&self, floor: f64) -> Option<Band> {
        let (n, b) = (self.n, self.b);
        let mut l = Band {
            n,
            b,
            data: vec![0.0; self.data.len()],
            inv_diag: vec![0.0; n],
            fwd: Vec::new(),
            bwd: Vec::new(),
            twisted: Twisted::of(self),
            diagonal: false,
        };
        for j in 0..n {
            let lo = j.saturating_sub(b);
            let mut s = self.get(j, j);
            for k in lo..j {
                let v = l.get(j, k);
                s -= v * v;
            }
            if s <= floor * self.get(j, j).abs() || s <= 0.0 || !s.is_finite() {
                return None;
            }
            let d = s.sqrt();
            l.set(j, j, d);
            l.inv_diag[j] = 1.0 / d;
            for i in j + 1..(j + b + 1).min(n) {
                let ilo = i.saturating_sub(b);
                let mut s = self.get(i, j);
                for k in ilo.max(lo)..j {
                    s -= l.get(i, k) * l.get(j, k);
                }
                l.set(i, j, s / d);
            }
        }
        let w = b + 1;
        l.fwd = l.data.clone();
        l.bwd = l.data.clone();
        for i in 0..n {
            for j in i.saturating_sub(b)..i {
                let p = i * w + (j + b - i);
                l.fwd[p] = l.data[p] * l.inv_diag[i];
                l.bwd[p] = l.data[p] * l.inv_diag[j];
            }
        }
        Some(l)
    }

    /// Solve L L^T x = r in place, self being the factor L.
    pub fn solve(&self, r: &mut [f64]) {
        let (n, b, w) = (self.n, self.b, self.b + 1);
        if let Some(t) = &self.twisted {
            t.solve(r);
            return;
        }
        if b == 1 {
            // Tridiagonal: the unknown just found stays in a register, so the chain from
            // one row to the next is one multiply-add (no store and reload).
            let mut prev = 0.0;
            for (i, ri) in r.iter_mut().enumerate().take(n) {
                prev = *ri * self.inv_diag[i] - self.fwd[i * w] * prev;
                *ri = prev;
            }
            prev = 0.0;
            for i in (0..n).rev() {
                let l = if i + 1 < n {
                    self.bwd[(i + 1) * w]
                } else {
                    0.0
                };
                prev = r[i] * self.inv_diag[i] - l * prev;
                r[i] = prev;
            }
            return;
        }
        // Forward, L y = r: y_i = r_i / L_ii - sum_k (L_ik / L_ii) y_k.
        for i in 0..n {
            let lo = i.saturating_sub(b);
            let row = &self.fwd[i * w + (lo + b - i)..i * w + b];
            let mut s = r[i] * self.inv_diag[i];
            for (v, yk) in row.iter().zip(&r[lo..i]) {
                s -= v * yk;
            }
            r[i] = s;
        }
        // Backward, L^T x = y: x_i = y_i / L_ii - sum_{j > i} (L_ji / L_ii) x_j, the L_ji
        // down column i (one per later row).
        for i in (0..n).rev() {
            let hi = (i + b).min(n - 1);
            let mut s = r[i] * self.inv_diag[i];
            // Farthest first, so x_{i+1}, the one just found, enters last.
            for j in (i + 1..=hi).rev() {
                s -= self.bwd[j * w + (i + b - j)] * r[j];
            }
            r[i] = s;
        }
    }
}

/// Z x = f + i g for Z (entry (i, j) from `z`, read only within the half-bandwidth `band`;
/// the dynamic stiffness
/// K - w^2 M + i (w C + K_loss) of a chain or a beam), by banded Gaussian elimination with
/// partial pivoting in complex arithmetic: O(n b^2), where the dense route forms and
/// factors a 2n x 2n real matrix, O(n^3). A row swap within the band lets a row reach 2b
/// columns right of the diagonal, so each row keeps its own column range. The relative
/// residual comes back too (infinite for a singular Z).
pub fn solve_complex_banded(
    n: usize,
    band: usize,
    z: impl Fn(usize, usize) -> c64,
    fr: &[f64],
    fi: &[f64],
) -> (Vec<c64>, f64) {
    // Row i: (first column, entries); the first column moves right as columns are eliminated.
    let mut rows: Vec<(usize, Vec<c64>)> = (0..n)
        .map(|i| {
            let lo = i.saturating_sub(band);
            let hi = (i + band + 1).min(n);
            (lo, (lo..hi).map(|j| z(i, j)).collect())
        })
        .collect();
    let mut rhs: Vec<c64> = fr.iter().zip(fi).map(|(r, i)| c64::new(*r, *i)).collect();
    let at = |row: &(usize, Vec<c64>), j: usize| -> c64 {
        if j >= row.0 && j < row.0 + row.1.len() {
            row.1[j - row.0]
        } else {
            c64::new(0.0, 0.0)
        }
    };
    let scale = (0..n)
        .flat_map(|i| rows[i].1.iter().map(|x| x.norm()))
        .fold(0.0f64, f64::max);
    let mut singular = false;
    for j in 0..n {
        let last = (j + band + 1).min(n);
        let (p, best) = (j..last)
            .map(|r| (r, at(&rows[r], j).norm()))
            .fold((j, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        if !(best > 1e-300 && best > f64::EPSILON * 1e-3 * scale) {
            singular = true;
            break;
        }
        rows.swap(j, p);
        rhs.swap(j, p);
        let (top, rest) = rows.split_at_mut(j + 1);
        let pivot_row = &top[j];
        let piv = at(pivot_row, j);
        for (r, row) in rest.iter_mut().take(last - j - 1).enumerate() {
            let l = at(row, j) / piv;
            if l == c64::new(0.0, 0.0) {
                continue;
            }
            // row -= l pivot_row, over columns j.. of both; the result starts at j + 1.
            let end = (row.0 + row.1.len()).max(pivot_row.0 + pivot_row.1.len());
            let new: Vec<c64> = (j + 1..end)
                .map(|c| at(row, c) - l * at(pivot_row, c))
                .collect();
            *row = (j + 1, new);
            let rj = rhs[j];
            rhs[j + 1 + r] -= l * rj;
        }
    }
    if singular {
        return (vec![c64::new(f64::NAN, f64::NAN); n], f64::INFINITY);
    }
    // Back substitution on the upper rows.
    let mut x = vec![c64::new(0.0, 0.0); n];
    for i in (0..n).rev() {
        let row = &rows[i];
        let mut s = rhs[i];
        for (k, v) in row.1.iter().enumerate() {
            let c = row.0 + k;
            if c > i {
                s -= v * x[c];
            }
        }
        x[i] = s / at(row, i);
    }
    // The residual on the original band.
    let mut rmax = 0.0f64;
    let mut fmax = 0.0f64;
    let mut xmax = 0.0f64;
    for i in 0..n {
        let lo = i.saturating_sub(band);
        let r = x[lo..(i + band + 1).min(n)]
            .iter()
            .enumerate()
            .fold(c64::new(-fr[i], -fi[i]), |r, (k, xj)| r + z(i, lo + k) * xj);
        rmax = rmax.max(r.norm());
        fmax = fmax.max(c64::new(fr[i], fi[i]).norm());
        xmax = xmax.max(x[i].norm());
    }
    let denom = scale * xmax + fmax;
    let resid = if denom == 0.0 { 0.0 } else { rmax / denom };
    (
        x,
        if resid.is_finite() {
            resid
        } else {
            f64::INFINITY
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Sturm count and the largest eigenvalue of a chain K x = lambda M x against the
    /// closed form of a uniform fixed-free chain, 4 k/m sin^2((2j - 1) pi / (2 (2n + 1))),
    /// and against a banded (b = 2) matrix's dense eigenvalues.
    #[test]
    fn sturm_count_and_largest_eigenvalue() {
        let n = 50;
        let (k, m) = (1000.0, 2.0);
        let a = Mat::<f64>::from_fn(n, n, |i, j| match (i.abs_diff(j), i == n - 1) {
            (0, false) => 2.0 * k,
            (0, true) => k,
            (1, _) => -k,
            _ => 0.0,
        });
        let band = Band::from_dense(&a, 1);
        let d = vec![m; n];
        let lam = |j: usize| {
            let th = (2 * j - 1) as f64 * std::f64::consts::PI / (2 * (2 * n + 1)) as f64;
            4.0 * k / m * th.sin().powi(2)
        };
        let top = band.largest_eigenvalue(&d);
        assert!((top - lam(n)).abs() < 1e-12 * lam(n), "{top} vs {}", lam(n));
        // Between the 10th and 11th eigenvalues: 10 below.
        assert_eq!(band.count_below(&d, 0.5 * (lam(10) + lam(11))), 10);
        assert_eq!(band.count_below(&d, 0.0), 0);
        // A pentadiagonal SPD matrix against faer's dense eigenvalues.
        let p = Mat::<f64>::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => 6.0 + (i % 3) as f64,
            1 => -2.0,
            2 => 0.5,
            _ => 0.0,
        });
        let dense = p.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        let want = dense.iter().copied().fold(f64::MIN, f64::max);
        let got = Band::from_dense(&p, 2).largest_eigenvalue(&vec![1.0; n]);
        assert!((got - want).abs() < 1e-12 * want, "{got} vs {want}");
    }

    /// The banded complex solve against the dense one on a damped chain's dynamic stiffness
    /// near and between resonances, and on a pentadiagonal matrix that needs row swaps.
    #[test]
    fn banded_complex_solve_matches_the_dense_one() {
        let n = 40;
        for (b, w) in [(1usize, 3.0f64), (1, 31.62), (2, 17.0)] {
            let a = Mat::<f64>::from_fn(n, n, |i, j| match i.abs_diff(j) {
                0 => 2000.0 + 10.0 * (i % 4) as f64 - w * w,
                1 => -1000.0,
                2 if b == 2 => 300.0,
                _ => 0.0,
            });
            let c = Mat::<f64>::from_fn(n, n, |i, j| {
                if i == j && (i == 0 || i == 17) {
                    5.0 * w
                } else {
                    0.0
                }
            });
            let fr: Vec<f64> = (0..n).map(|i| if i == n - 1 { 1.0 } else { 0.0 }).collect();
            let fi: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64).sin()).collect();
            let (xb, rb) =
                solve_complex_banded(n, b, |i, j| c64::new(a[(i, j)], c[(i, j)]), &fr, &fi);
            let (xd, _) = crate::numerics::dense::solve_complex(&a, &c, &fr, &fi);
            let scale = xd.iter().fold(0.0f64, |m, x| m.max(x.norm()));
            for (p, q) in xb.iter().zip(&xd) {
                assert!((p - q).norm() < 1e-10 * scale, "b {b} w {w}: {p} vs {q}");
            }
            assert!(rb < 1e-13, "{rb}");
        }
        // A singular Z (a free-free chain at w = 0) is reported, not solved.
        let free = Mat::<f64>::from_fn(5, 5, |i, j| match (i.abs_diff(j), i) {
            (0, 0) | (0, 4) => 1.0,
            (0, _) => 2.0,
            (1, _) => -1.0,
            _ => 0.0,
        });
        let (_, r) = solve_complex_banded(
            5,
            1,
            |i, j| c64::new(free[(i, j)], 0.0),
            &[1.0; 5],
            &[0.0; 5],
        );
        assert!(r.is_infinite());
    }

    /// Triplets with both orientations (and a duplicate) give the band of the dense sum; an
    /// unsymmetric pair or an entry outside the band is refused; a singular matrix fails
    /// the floored Cholesky though its last pivot is a positive round-off.
    #[test]
    fn band_from_triplets_and_the_floored_cholesky() {
        let t = [
            (0u32, 0u32, 2.0),
            (1, 1, 2.0),
            (2, 2, 1.0),
            (0, 1, -1.0),
            (1, 0, -1.0),
            (1, 2, -0.5),
            (2, 1, -0.5),
            (1, 2, -0.5),
            (2, 1, -0.5),
            (2, 2, 1.0),
        ];
        let b = Band::from_triplets(3, 1, &t).unwrap();
        let dense = Mat::<f64>::from_fn(3, 3, |i, j| {
            [[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 2.0]][i][j]
        });
        let d = Band::from_dense(&dense, 1);
        assert_eq!(b.data, d.data);
        assert!(Band::from_triplets(3, 1, &[(0, 1, 1.0), (1, 0, 2.0)]).is_none());
        assert!(Band::from_triplets(3, 1, &[(0, 2, 1.0), (2, 0, 1.0)]).is_none());
        // A free-free chain, K = [[1, -1, 0], [-1, 2, -1], [0, -1, 1]] (singular).
        let free = [
            (0u32, 0u32, 1.0),
            (1, 1, 2.0),
            (2, 2, 1.0),
            (0, 1, -1.0),
            (1, 0, -1.0),
            (1, 2, -1.0),
            (2, 1, -1.0),
        ];
        let f = Band::from_triplets(3, 1, &free).unwrap();
        assert!(f.cholesky_with(1e-10).is_none());
        assert!(b.cholesky_with(1e-10).is_some());
    }

    #[test]
    fn tridiagonal_solve_matches_dense() {
        let n = 6;
        let a = Mat::<f64>::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => 4.0 + i as f64,
            1 => -1.0,
            _ => 0.0,
        });
        let band = Band::from_dense(&a, bandwidth(&[&a]));
        let l = band.cholesky().unwrap();
        let x: Vec<f64> = (0..n).map(|i| (i as f64).sin() + 1.0).collect();
        let mut r = vec![0.0; n];
        band.matvec(&x, &mut r);
        l.solve(&mut r);
        for i in 0..n {
            assert!((r[i] - x[i]).abs() < 1e-12);
        }
    }

    /// The twisted tridiagonal solve, for odd and even sizes and a chain-like matrix
    /// (varied springs, a weak ground spring): against the matrix product of the answer.
    #[test]
    fn twisted_tridiagonal_solve_recovers_x() {
        for n in [4usize, 5, 7, 10, 101, 2000] {
            let k = |i: usize| 900.0 + 200.0 * ((i * 7919) % 1000) as f64 / 1000.0;
            let a = Mat::<f64>::from_fn(n, n, |i, j| {
                if i == j {
                    k(i) + if i + 1 < n { k(i + 1) } else { 0.0 } + 5.0
                } else if i.abs_diff(j) == 1 {
                    -k(i.max(j))
                } else {
                    0.0
                }
            });
            let band = Band::from_dense(&a, 1);
            let l = band.cholesky().unwrap();
            assert!(l.twisted.is_some());
            let x: Vec<f64> = (0..n).map(|i| (0.3 * i as f64).sin() + 1.5).collect();
            let mut r = vec![0.0; n];
            band.matvec(&x, &mut r);
            l.solve(&mut r);
            let err = r
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-9, "n = {n}: {err}");
        }
    }

    #[test]
    fn wider_band_matches_dense() {
        // A pentadiagonal SPD matrix (a beam's band): matvec and solve against dense faer.
        let n = 9;
        let a = Mat::<f64>::from_fn(n, n, |i, j| match i.abs_diff(j) {
            0 => 10.0 + i as f64,
            1 => -2.0,
            2 => 0.5,
            _ => 0.0,
        });
        let band = Band::from_dense(&a, bandwidth(&[&a]));
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).cos()).collect();
        let mut y = vec![0.0; n];
        band.matvec(&x, &mut y);
        for i in 0..n {
            let want: f64 = (0..n).map(|j| a[(i, j)] * x[j]).sum();
            assert!((y[i] - want).abs() < 1e-12);
        }
        let l = band.cholesky().unwrap();
        l.solve(&mut y);
        for i in 0..n {
            assert!((y[i] - x[i]).abs() < 1e-12);
        }
        // K + 2 A as bands equals the dense sum.
        let sum = Band::combine(&[(&band, 1.0), (&band, 2.0)]).unwrap();
        for i in 0..n {
            for j in 0..=i {
                assert!((sum.get(i, j) - 3.0 * a[(i, j)]).abs() < 1e-12);
            }
        }
        assert!(Band::combine(&[(&band, 1.0), (&Band::from_dense(&a, 1), 1.0)]).is_none());
        let not_spd = Mat::<f64>::from_fn(3, 3, |i, j| if i == j { -1.0 } else { 0.0 });
        assert!(Band::from_dense(&not_spd, 0).cholesky().is_none());
    }
}
