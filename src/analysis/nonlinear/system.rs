//! The internal forces of a nonlinear model on its reduced coordinates:
//! r(q, v) = K q + C v + sum_l a_l f_l(a_l . q + s_l u_l, a_l . v + s_l u_l'), with K and C the
//! linear elements' (compressed rows) and f_l each force law's tension on its deflection
//! row a_l (a moving support's share s_l u_l included). The same evaluation serves Newton's
//! equilibrium, the linearization and time integration.

use crate::assembly::{Assembled, Triplets};
use crate::numerics::force_law::{Dual, Law};
use crate::numerics::ode::OdeSystem;
use faer::linalg::solvers::Solve;
use faer::Mat;

/// A sparse matrix by compressed rows, duplicates summed.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    pub n: usize,
    start: Vec<usize>,
    cols: Vec<usize>,
    vals: Vec<f64>,
}

impl Rows {
    /// The entries of the first `upto` triplets (all of them for `usize::MAX`).
    pub fn from_triplets(t: &Triplets, upto: usize) -> Rows {
        let mut e: Vec<(u32, u32, f64)> = t.entries[..upto.min(t.entries.len())].to_vec();
        e.sort_by_key(|x| (x.0, x.1));
        let mut start = vec![0; t.n + 1];
        let mut cols = Vec::with_capacity(e.len());
        let mut vals: Vec<f64> = Vec::with_capacity(e.len());
        let mut last: Option<(u32, u32)> = None;
        for (r, c, v) in e {
            if last == Some((r, c)) {
                if let Some(x) = vals.last_mut() {
                    *x += v;
                }
                continue;
            }
            last = Some((r, c));
            cols.push(c as usize);
            vals.push(v);
            start[r as usize + 1] = cols.len();
        }
        // Rows with no entry take the end of the one before.
        for i in 1..=t.n {
            start[i] = start[i].max(start[i - 1]);
        }
        Rows {
            n: t.n,
            start,
            cols,
            vals,
        }
    }

    /// The nonzeros of a dense matrix (a condensed run's K, C and M^-1, sparse on a chain).
    pub fn from_dense(m: &Mat<f64>) -> Rows {
        let n = m.nrows();
        let mut start = Vec::with_capacity(n + 1);
        let (mut cols, mut vals) = (Vec::new(), Vec::new());
        start.push(0);
        for i in 0..n {
            for j in 0..m.ncols() {
                if m[(i, j)] != 0.0 {
                    cols.push(j);
                    vals.push(m[(i, j)]);
                }
            }
            start.push(cols.len());
        }
        Rows {
            n,
            start,
            cols,
            vals,
        }
    }

    /// y -= A x
    pub fn mul_sub(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.n) {
            let mut s = 0.0;
            for p in self.start[i]..self.start[i + 1] {
                s += self.vals[p] * x[self.cols[p]];
            }
            *yi -= s;
        }
    }

    /// y += A x
    pub fn mul_add(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate().take(self.n) {
            let mut s = 0.0;
            for p in self.start[i]..self.start[i + 1] {
                s += self.vals[p] * x[self.cols[p]];
            }
            *yi += s;
        }
    }

    pub fn is_zero(&self) -> bool {
        self.vals.iter().all(|v| *v == 0.0)
    }

    pub fn is_diagonal(&self) -> bool {
        (0..self.n).all(|i| (self.start[i]..self.start[i + 1]).all(|p| self.cols[p] == i))
    }

    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.n)
            .map(|i| {
                (self.start[i]..self.start[i + 1])
                    .filter(|&p| self.cols[p] == i)
                    .map(|p| self.vals[p])
                    .sum()
            })
            .collect()
    }

    /// Row-major dense copy (n x n).
    pub fn dense(&self) -> Vec<f64> {
        let n = self.n;
        let mut d = vec![0.0; n * n];
        for i in 0..n {
            for p in self.start[i]..self.start[i + 1] {
                d[i * n + self.cols[p]] += self.vals[p];
            }
        }
        d
    }
}

/// One force law on the reduced coordinates.
#[derive(Clone, Debug)]
pub struct LawTerm {
    pub element: String,
    pub a: Vec<(usize, f64)>,
    /// (support index, coefficient) of a moving support's share of the deflection.
    pub support: Option<(usize, f64)>,
    pub law: Law,
}

impl LawTerm {
    pub fn delta(&self, q: &[f64], u: &[f64]) -> f64 {
        let own: f64 = self.a.iter().map(|(i, c)| c * q[*i]).sum();
        own + self
            .support
            .map_or(0.0, |(s, c)| c * u.get(s).copied().unwrap_or(0.0))
    }
}

/// The model's internal forces: linear K and C plus the laws.
#[derive(Clone, Debug)]
pub struct NonlinearSystem {
    pub n: usize,
    pub k: Rows,
    pub c: Rows,
    pub laws: Vec<LawTerm>,
}

impl NonlinearSystem {
    /// From the assembled model: K and C of the linear elements only (a linearized
    /// assembly's tangent stamps, which follow them, are left out).
    pub fn new(a: &Assembled) -> NonlinearSystem {
        let (k_upto, c_upto) = match &a.linearization {
            Some(Ok(l)) => (l.k_from, l.c_from),
            _ => (usize::MAX, usize::MAX),
        };
        NonlinearSystem {
            n: a.dofs.len(),
            k: Rows::from_triplets(&a.k, k_upto),
            c: Rows::from_triplets(&a.c, c_upto),
            laws: a
                .laws
                .iter()
                .map(|l| LawTerm {
                    element: l.element.clone(),
                    a: l.delta.terms.iter().map(|(d, c)| (d.index(), *c)).collect(),
                    support: l.delta.support,
                    law: l.law.clone(),
                })
                .collect(),
        }
    }

    /// No damping of any kind: no C and no law that reads the rate. Its free motion keeps
    /// its energy (a center is a center; periods come from the energy integral; there is no
    /// isolated limit cycle).
    pub fn is_conservative(&self) -> bool {
        self.c.is_zero() && self.laws.iter().all(|l| !l.law.reads_rate())
    }

    /// r = K q + C v + sum a f(delta, rate); u and w are the supports' displacements and
    /// velocities (empty when none moves).
    pub fn internal(
        &self,
        q: &[f64],
        v: &[f64],
        u: &[f64],
        w: &[f64],
        stack: &mut Vec<Dual>,
        r: &mut [f64],
    ) {
        r.iter_mut().for_each(|x| *x = 0.0);
        self.k.mul_add(q, r);
        self.c.mul_add(v, r);
        for l in &self.laws {
            let f = l.law.eval(l.delta(q, u), l.delta(v, w), stack).v;
            for (i, c) in &l.a {
                r[*i] += c * f;
            }
        }
    }

    /// Each law's tension and its partials at the state.
    pub fn tensions(&self, q: &[f64], v: &[f64], u: &[f64], w: &[f64]) -> Vec<Dual> {
        let mut stack = Vec::new();
        self.laws
            .iter()
            .map(|l| l.law.eval(l.delta(q, u), l.delta(v, w), &mut stack))
            .collect()
    }

    /// The tangent damping C + sum f_rate a a^T (row-major, dense) at (q, v).
    pub fn tangent_c(&self, q: &[f64], v: &[f64], u: &[f64], w: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut j = self.c.dense();
        for (l, f) in self.laws.iter().zip(self.tensions(q, v, u, w)) {
            for (r, cr) in &l.a {
                for (c, cc) in &l.a {
                    j[r * n + c] += f.dr * cr * cc;
                }
            }
        }
        j
    }

    /// The potential energy at rest: 1/2 q^T K q plus each law's energy on its deflection
    /// (laws that read the rate count with rate 0).
    pub fn potential(&self, q: &[f64], u: &[f64]) -> f64 {
        let mut kq = vec![0.0; self.n];
        self.k.mul_add(q, &mut kq);
        let mut stack = Vec::new();
        0.5 * q.iter().zip(&kq).map(|(a, b)| a * b).sum::<f64>()
            + self
                .laws
                .iter()
                .map(|l| l.law.energy(l.delta(q, u), &mut stack))
                .sum::<f64>()
    }

    /// The tangent stiffness K + sum f_delta a a^T (row-major, dense) at (q, v).
    pub fn tangent_k(&self, q: &[f64], v: &[f64], u: &[f64], w: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut j = self.k.dense();
        for (l, f) in self.laws.iter().zip(self.tensions(q, v, u, w)) {
            for (r, cr) in &l.a {
                for (c, cc) in &l.a {
                    j[r * n + c] += f.dd * cr * cc;
                }
            }
        }
        j
    }
}

/// The assembled mass matrix, dense.
pub fn dense_mass(a: &Assembled) -> Mat<f64> {
    let n = a.dofs.len();
    let mut m = Mat::<f64>::zeros(n, n);
    for &(i, j, v) in &a.m.entries {
        m[(i as usize, j as usize)] += v;
    }
    m
}

/// The free motion under constant loads, M x'' + r(x, x') = f, as y' = g(y) with y = [x, v]
/// (the supports held at their static offsets `y`); `sign` = -1 runs it backwards in time.
/// What `equilibria` traces its portrait with, `period` times a damped release with, and
/// `limit_cycle` integrates and shoots with.
pub struct FreeMotion<'a> {
    sys: &'a NonlinearSystem,
    minv: Mat<f64>,
    f: Vec<f64>,
    supports: &'a [f64],
    pub sign: f64,
    r: Vec<f64>,
}

impl<'a> FreeMotion<'a> {
    /// `None` when M is singular (a coordinate without inertia).
    pub fn new(
        sys: &'a NonlinearSystem,
        m: &Mat<f64>,
        f: Vec<f64>,
        supports: &'a [f64],
    ) -> Option<FreeMotion<'a>> {
        let n = sys.n;
        let minv = m
            .llt(faer::Side::Lower)
            .ok()?
            .solve(Mat::<f64>::identity(n, n));
        Some(FreeMotion {
            sys,
            minv,
            f,
            supports,
            sign: 1.0,
            r: vec![0.0; n],
        })
    }

    /// x'' = M^-1 (f - r(x, v)) (forward in time).
    pub fn accel(&mut self, x: &[f64], v: &[f64], a: &mut [f64]) {
        let n = self.sys.n;
        self.sys
            .internal(x, v, self.supports, &[], &mut Vec::new(), &mut self.r);
        for (ri, fi) in self.r.iter_mut().zip(&self.f) {
            *ri = fi - *ri;
        }
        for (i, ai) in a.iter_mut().enumerate().take(n) {
            *ai = (0..n).map(|j| self.minv[(i, j)] * self.r[j]).sum::<f64>();
        }
    }

    /// [[0, I], [-M^-1 Kt, -M^-1 Ct]] (row-major, 2n x 2n, forward in time).
    pub fn jacobian_at(&self, y: &[f64]) -> Vec<f64> {
        let n = self.sys.n;
        let (x, v) = y.split_at(n);
        let kt = self.sys.tangent_k(x, v, self.supports, &[]);
        let ct = self.sys.tangent_c(x, v, self.supports, &[]);
        let m2 = 2 * n;
        let mut jac = vec![0.0; m2 * m2];
        for i in 0..n {
            jac[i * m2 + n + i] = 1.0;
            for j in 0..n {
                let (mut a, mut b) = (0.0, 0.0);
                for q in 0..n {
                    a += self.minv[(i, q)] * kt[q * n + j];
                    b += self.minv[(i, q)] * ct[q * n + j];
                }
                jac[(n + i) * m2 + j] = -a;
                jac[(n + i) * m2 + n + j] = -b;
            }
        }
        jac
    }
}

impl OdeSystem for FreeMotion<'_> {
    fn len(&self) -> usize {
        2 * self.sys.n
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.sys.n;
        let (x, v) = y.split_at(n);
        let (dx, dv) = dy.split_at_mut(n);
        dx.copy_from_slice(v);
        self.accel(x, v, dv);
        if self.sign != 1.0 {
            for d in dy.iter_mut() {
                *d *= self.sign;
            }
        }
    }
}
