//! Banded symmetric matrices: chains and beams have a narrow band, so a time-stepping solve
//! costs O(n b^2) to factor and O(n b) per step instead of O(n^3) and O(n^2).

use faer::Mat;

/// The half-bandwidth of a matrix: the largest |i - j| of a nonzero entry.
pub fn bandwidth(ms: &[&Mat<f64>]) -> usize {
    let mut b = 0;
    for m in ms {
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                if m[(i, j)] != 0.0 {
                    b = b.max(i.abs_diff(j));
                }
            }
        }
    }
    b
}

/// A symmetric matrix stored by its lower band: row i holds columns i-b..=i.
pub struct Band {
    n: usize,
    b: usize,
    rows: Vec<Vec<f64>>,
}

impl Band {
    pub fn from_dense(m: &Mat<f64>, b: usize) -> Band {
        let n = m.nrows();
        let rows = (0..n)
            .map(|i| {
                let lo = i.saturating_sub(b);
                (lo..=i).map(|j| m[(i, j)]).collect()
            })
            .collect();
        Band { n, b, rows }
    }

    fn get(&self, i: usize, j: usize) -> f64 {
        // i >= j, within the band
        let lo = i.saturating_sub(self.b);
        if j < lo {
            0.0
        } else {
            self.rows[i][j - lo]
        }
    }

    /// y = A x for the symmetric A.
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        for yi in y.iter_mut() {
            *yi = 0.0;
        }
        for i in 0..self.n {
            let lo = i.saturating_sub(self.b);
            for (k, a) in self.rows[i].iter().enumerate() {
                let j = lo + k;
                y[i] += a * x[j];
                if j != i {
                    y[j] += a * x[i];
                }
            }
        }
    }

    /// The banded Cholesky factor L (A = L L^T), or None when A is not positive definite.
    pub fn cholesky(&self) -> Option<Band> {
        let (n, b) = (self.n, self.b);
        let mut l = Band {
            n,
            b,
            rows: (0..n)
                .map(|i| vec![0.0; i - i.saturating_sub(b) + 1])
                .collect(),
        };
        for j in 0..n {
            let lo = j.saturating_sub(b);
            let mut s = self.get(j, j);
            for k in lo..j {
                let v = l.get(j, k);
                s -= v * v;
            }
            if s <= 0.0 || !s.is_finite() {
                return None;
            }
            let d = s.sqrt();
            let jl = j - lo;
            l.rows[j][jl] = d;
            for i in j + 1..(j + b + 1).min(n) {
                let ilo = i.saturating_sub(b);
                let mut s = self.get(i, j);
                for k in ilo.max(lo)..j {
                    s -= l.get(i, k) * l.get(j, k);
                }
                l.rows[i][j - ilo] = s / d;
            }
        }
        Some(l)
    }

    /// Solve L L^T x = r in place, self being the factor L.
    pub fn solve(&self, r: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let lo = i.saturating_sub(self.b);
            let mut s = r[i];
            for (k, v) in self.rows[i][..i - lo].iter().enumerate() {
                s -= v * r[lo + k];
            }
            r[i] = s / self.rows[i][i - lo];
        }
        for i in (0..n).rev() {
            let lo = i.saturating_sub(self.b);
            r[i] /= self.rows[i][i - lo];
            let xi = r[i];
            for (k, v) in self.rows[i][..i - lo].iter().enumerate() {
                r[lo + k] -= v * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
