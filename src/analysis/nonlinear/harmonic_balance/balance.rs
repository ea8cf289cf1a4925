//! The harmonic-balance residual of M q'' + r(q, q') = f0 + F(w) e^{i w t} over the model's
//! force laws, by the alternating frequency-time method: the Fourier coefficients of q give
//! q(t) and q'(t) at equally spaced times of one period, the internal forces r (linear
//! elements and laws) are evaluated there, and their coefficients come back by the discrete
//! Fourier sums. The Jacobian is the same sums over the laws' exact tangents (their duals),
//! so Newton converges quadratically and nothing is differenced.
//!
//! Unknowns, per coordinate i: z[i*(2H+1)] the constant, z[i*(2H+1) + 2h-1] the cos h w t
//! coefficient and z[i*(2H+1) + 2h] the sin h w t one, h = 1..H. The balance is Galerkin's:
//! each residual entry is the coefficient of the same term of the equation.
//!
//! Source: T. M. Cameron, J. H. Griffin, "An alternating frequency/time domain method for
//! calculating the steady-state response of nonlinear dynamic systems", J. Appl. Mech. 56
//! (1989) 149-154; M. Krack, J. Gross, *Harmonic Balance for Nonlinear Vibration Problems*,
//! Springer 2019, ch. 2-3.

use crate::analysis::nonlinear::system::NonlinearSystem;
use crate::numerics::continuation::Curve;
use crate::numerics::force_law::Dual;
use std::f64::consts::TAU;

/// The forcing at frequency w: its complex amplitude (re, im) per unit of the load's
/// distribution, in the convention f(t) = Im(X e^{i w t}) = re sin w t + im cos w t.
pub type Phasor = Box<dyn Fn(f64) -> (f64, f64)>;

pub struct Balance<'a> {
    sys: &'a NonlinearSystem,
    /// The mass matrix, row-major n x n.
    m: Vec<f64>,
    pub n: usize,
    pub harmonics: usize,
    samples: usize,
    /// cos(h theta_j), sin(h theta_j) for h = 0..=H, j = 0..samples: [j * (H+1) + h].
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// The static loads (the constant term's) and the supports' static offsets.
    f0: Vec<f64>,
    supports: Vec<f64>,
    /// The input's distribution on the coordinates and its phasor.
    dir: Vec<f64>,
    phasor: Phasor,
    /// A factor on the input (1 but while a start is raised to it).
    pub input_scale: f64,
    /// The backbone's balance: the free, undamped model (velocities held at 0 in the laws
    /// and dampers, no input), its static loads kept.
    pub conservative: bool,
    /// The tangents' sparsity: every (i, k) where K, C or a law's a a^T has an entry, the
    /// linear parts there, and each law's (position, a_r a_c) products. The Jacobian's
    /// assembly visits these alone (a chain's are 3 per row, not n).
    pattern: Vec<(usize, usize)>,
    k0: Vec<f64>,
    c0: Vec<f64>,
    law_at: Vec<Vec<(usize, f64)>>,
    // Scratch.
    q: Vec<f64>,
    v: Vec<f64>,
    r: Vec<f64>,
    stack: Vec<Dual>,
}

impl<'a> Balance<'a> {
    pub fn new(
        sys: &'a NonlinearSystem,
        m: Vec<f64>,
        harmonics: usize,
        f0: Vec<f64>,
        supports: Vec<f64>,
        dir: Vec<f64>,
        phasor: Phasor,
    ) -> Balance<'a> {
        let n = sys.n;
        // Enough samples that a cubic law's products of H harmonics (up to 3H) are summed
        // without aliasing, with a margin for laws that are not polynomials (stops).
        let samples = (16 * (2 * harmonics + 1)).max(128);
        let h1 = harmonics + 1;
        let mut cos = vec![0.0; samples * h1];
        let mut sin = vec![0.0; samples * h1];
        for j in 0..samples {
            let theta = TAU * j as f64 / samples as f64;
            for h in 0..h1 {
                cos[j * h1 + h] = (h as f64 * theta).cos();
                sin[j * h1 + h] = (h as f64 * theta).sin();
            }
        }
        let (kd, cd) = (sys.k.dense(), sys.c.dense());
        let mut pattern: Vec<(usize, usize)> = (0..n * n)
            .filter(|&x| kd[x] != 0.0 || cd[x] != 0.0)
            .map(|x| (x / n, x % n))
            .collect();
        for l in &sys.laws {
            for (r, _) in &l.a {
                for (c, _) in &l.a {
                    pattern.push((*r, *c));
                }
            }
        }
        pattern.sort_unstable();
        pattern.dedup();
        let k0 = pattern.iter().map(|&(i, k)| kd[i * n + k]).collect();
        let c0 = pattern.iter().map(|&(i, k)| cd[i * n + k]).collect();
        let law_at = sys
            .laws
            .iter()
            .map(|l| {
                let mut v = Vec::new();
                for (r, cr) in &l.a {
                    for (c, cc) in &l.a {
                        if let Ok(p) = pattern.binary_search(&(*r, *c)) {
                            v.push((p, cr * cc));
                        }
                    }
                }
                v
            })
            .collect();
        Balance {
            sys,
            m,
            pattern,
            k0,
            c0,
            law_at,
            n,
            harmonics,
            samples,
            cos,
            sin,
            f0,
            supports,
            dir,
            phasor,
            input_scale: 1.0,
            conservative: false,
            q: vec![0.0; n],
            v: vec![0.0; n],
            r: vec![0.0; n],
            stack: Vec::new(),
        }
    }

    /// Terms per coordinate: the constant and H cosine-sine pairs.
    pub fn width(&self) -> usize {
        2 * self.harmonics + 1
    }

    /// The tangents Kt and Ct on the pattern at the scratch state (q, v): the linear parts
    /// plus each law's f_delta a a^T and f_rate a a^T.
    fn pattern_tangents(&mut self) -> (Vec<f64>, Vec<f64>) {
        let mut kt = self.k0.clone();
        let mut ct = self.c0.clone();
        for (l, at) in self.sys.laws.iter().zip(&self.law_at) {
            let f = l.law.eval(
                l.delta(&self.q, &self.supports),
                l.delta(&self.v, &[]),
                &mut self.stack,
            );
            for &(p, coef) in at {
                kt[p] += f.dd * coef;
                ct[p] += f.dr * coef;
            }
        }
        (kt, ct)
    }

    /// phi_c(theta_j) and its theta-derivative.
    fn basis(&self, j: usize, c: usize) -> (f64, f64) {
        let h1 = self.harmonics + 1;
        if c == 0 {
            return (1.0, 0.0);
        }
        let h = c.div_ceil(2);
        let (cs, sn) = (self.cos[j * h1 + h], self.sin[j * h1 + h]);
        if c % 2 == 1 {
            (cs, -(h as f64) * sn)
        } else {
            (sn, h as f64 * cs)
        }
    }

    /// The state at sample j: q and v = w dq/dtheta into the scratch.
    fn state_at(&mut self, z: &[f64], w: f64, j: usize) {
        let width = self.width();
        for i in 0..self.n {
            let (mut q, mut dq) = (0.0, 0.0);
            for c in 0..width {
                let (p, dp) = self.basis(j, c);
                q += z[i * width + c] * p;
                dq += z[i * width + c] * dp;
            }
            self.q[i] = q;
            self.v[i] = if self.conservative { 0.0 } else { w * dq };
        }
    }

    /// The state (q, q') at time t of the periodic solution z at frequency w.
    pub fn state_at_time(&self, z: &[f64], w: f64, t: f64, q: &mut [f64], v: &mut [f64]) {
        let width = self.width();
        let theta = w * t;
        for i in 0..self.n {
            let (mut x, mut dx) = (z[i * width], 0.0);
            for h in 1..=self.harmonics {
                let (a, b) = (z[i * width + 2 * h - 1], z[i * width + 2 * h]);
                let hf = h as f64;
                let (s, c) = (hf * theta).sin_cos();
                x += a * c + b * s;
                dx += hf * (-a * s + b * c);
            }
            q[i] = x;
            v[i] = w * dx;
        }
    }

    /// The first-harmonic amplitude of the functional o . q.
    pub fn amplitude(&self, z: &[f64], o: &[f64]) -> f64 {
        let width = self.width();
        let (mut a, mut b) = (0.0, 0.0);
        for (i, oi) in o.iter().enumerate() {
            a += oi * z[i * width + 1];
            b += oi * z[i * width + 2];
        }
        a.hypot(b)
    }

    /// The input's phasor at w, scaled.
    pub fn phasor_at(&self, w: f64) -> (f64, f64) {
        let (re, im) = (self.phasor)(w);
        (self.input_scale * re, self.input_scale * im)
    }

    /// The mass matrix's diagonal entry i.
    pub fn mass_at(&self, i: usize) -> f64 {
        self.m[i * self.n + i]
    }

    /// The static loads and the input's distribution.
    pub fn loads(&self) -> (&[f64], &[f64]) {
        (&self.f0, &self.dir)
    }

    pub fn system(&self) -> &NonlinearSystem {
        self.sys
    }

    pub fn supports(&self) -> &[f64] {
        &self.supports
    }

    /// The linear elements' tangents at rest plus the laws' at the static state (the
    /// linearization), for the linear starting solution: row-major K and C.
    pub fn tangents_at(&self, q: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let zeros = vec![0.0; self.n];
        (
            self.sys.tangent_k(q, &zeros, &self.supports, &[]),
            self.sys.tangent_c(q, &zeros, &self.supports, &[]),
        )
    }
}

impl Balance<'_> {
    /// Hill's damping matrix at the solution z: the projection of 2 M d/dt + Ct(t) on the
    /// basis (row-major, N x N), the linear term of the quadratic eigenproblem
    /// (J + s D1 + s^2 D2) p = 0 whose exponents s decide stability (D2 = M on every term,
    /// J the balance's Jacobian).
    pub fn hill_damping(&mut self, z: &[f64], w: f64) -> Vec<f64> {
        let (n, width, nt) = (self.n, self.width(), self.samples);
        let size = n * width;
        let mut d1 = vec![0.0; size * size];
        let weight = |c: usize| if c == 0 { 1.0 } else { 2.0 } / nt as f64;
        let mut phi = vec![(0.0, 0.0); width];
        for j in 0..nt {
            self.state_at(z, w, j);
            for (c, p) in phi.iter_mut().enumerate() {
                *p = self.basis(j, c);
            }
            let (_, ct) = self.pattern_tangents();
            for (p, &(i, k)) in self.pattern.iter().enumerate() {
                let cik = ct[p];
                if cik == 0.0 {
                    continue;
                }
                for (c, pc) in phi.iter().enumerate() {
                    let wc = weight(c) * pc.0 * cik;
                    let row = (i * width + c) * size + k * width;
                    for (d, pd) in phi.iter().enumerate() {
                        d1[row + d] += wc * pd.0;
                    }
                }
            }
        }
        // 2 M d/dt: d/dt (a cos h wt + b sin h wt) has cos coefficient h w b and sin
        // coefficient -h w a.
        for i in 0..n {
            for k in 0..n {
                let mik = self.m[i * n + k];
                if mik == 0.0 {
                    continue;
                }
                for h in 1..=self.harmonics {
                    let hw = h as f64 * w;
                    let (ca, cb) = (2 * h - 1, 2 * h);
                    d1[(i * width + ca) * size + k * width + cb] += 2.0 * mik * hw;
                    d1[(i * width + cb) * size + k * width + ca] -= 2.0 * mik * hw;
                }
            }
        }
        d1
    }
}

impl Curve for Balance<'_> {
    fn len(&self) -> usize {
        self.n * self.width()
    }

    fn eval(
        &mut self,
        z: &[f64],
        w: f64,
        res: &mut [f64],
        mut jac: Option<&mut [f64]>,
        mut dl: Option<&mut [f64]>,
    ) -> bool {
        let (n, width, nt) = (self.n, self.width(), self.samples);
        let size = n * width;
        res.iter_mut().for_each(|x| *x = 0.0);
        if let Some(j) = jac.as_deref_mut() {
            j.iter_mut().for_each(|x| *x = 0.0);
        }
        if let Some(d) = dl.as_deref_mut() {
            d.iter_mut().for_each(|x| *x = 0.0);
        }
        let weight = |c: usize| if c == 0 { 1.0 } else { 2.0 } / nt as f64;
        let mut phi = vec![(0.0, 0.0); width];
        for j in 0..nt {
            self.state_at(z, w, j);
            for (c, p) in phi.iter_mut().enumerate() {
                *p = self.basis(j, c);
            }
            self.sys.internal(
                &self.q,
                &self.v,
                &self.supports,
                &[],
                &mut self.stack,
                &mut self.r,
            );
            for i in 0..n {
                let ri = self.r[i];
                for (c, p) in phi.iter().enumerate() {
                    res[i * width + c] += weight(c) * ri * p.0;
                }
            }
            if jac.is_none() && dl.is_none() {
                continue;
            }
            let (kt, ct) = self.pattern_tangents();
            if let Some(jm) = jac.as_deref_mut() {
                for (p, &(i, k)) in self.pattern.iter().enumerate() {
                    let cik = if self.conservative { 0.0 } else { w * ct[p] };
                    let kik = kt[p];
                    if kik == 0.0 && cik == 0.0 {
                        continue;
                    }
                    for (c, pc) in phi.iter().enumerate() {
                        let wc = weight(c) * pc.0;
                        let row = (i * width + c) * size + k * width;
                        for (d, pd) in phi.iter().enumerate() {
                            jm[row + d] += wc * (kik * pd.0 + cik * pd.1);
                        }
                    }
                }
            }
            if let Some(dm) = dl.as_deref_mut().filter(|_| !self.conservative) {
                // d/dw of r(q, w dq/dtheta) = Ct dq/dtheta = Ct v / w.
                let mut s = vec![0.0; n];
                for (p, &(i, k)) in self.pattern.iter().enumerate() {
                    s[i] += ct[p] * self.v[k] / w.max(f64::MIN_POSITIVE);
                }
                for (i, si) in s.iter().enumerate() {
                    for (c, pc) in phi.iter().enumerate() {
                        dm[i * width + c] += weight(c) * si * pc.0;
                    }
                }
            }
        }
        // Inertia: the coefficient of M q'' is -h^2 w^2 M times the harmonic's.
        for h in 1..=self.harmonics {
            let hw2 = (h * h) as f64 * w * w;
            for part in [2 * h - 1, 2 * h] {
                for i in 0..n {
                    let mut mz = 0.0;
                    for k in 0..n {
                        let mik = self.m[i * n + k];
                        if mik == 0.0 {
                            continue;
                        }
                        mz += mik * z[k * width + part];
                        if let Some(jm) = jac.as_deref_mut() {
                            jm[(i * width + part) * size + k * width + part] -= hw2 * mik;
                        }
                    }
                    res[i * width + part] -= hw2 * mz;
                    if let Some(dm) = dl.as_deref_mut() {
                        dm[i * width + part] -= 2.0 * (h * h) as f64 * w * mz;
                    }
                }
            }
        }
        // Loads: the static ones on the constant term, the input on the first harmonic.
        // The input's amplitude may depend on w (an unbalance's m e w^2): its derivative by
        // a central difference of that known, smooth signal (not of a force law).
        let on = if self.conservative { 0.0 } else { 1.0 };
        let (re, im) = self.phasor_at(w);
        let (re, im) = (on * re, on * im);
        let (dre, dim) = if dl.is_some() {
            let dw = 1e-6 * w.abs().max(1e-12);
            let (rp, ip) = self.phasor_at(w + dw);
            let (rm, imm) = self.phasor_at(w - dw);
            (on * (rp - rm) / (2.0 * dw), on * (ip - imm) / (2.0 * dw))
        } else {
            (0.0, 0.0)
        };
        for i in 0..n {
            res[i * width] -= self.f0[i];
            if self.harmonics > 0 {
                res[i * width + 1] -= im * self.dir[i];
                res[i * width + 2] -= re * self.dir[i];
                if let Some(dm) = dl.as_deref_mut() {
                    dm[i * width + 1] -= dim * self.dir[i];
                    dm[i * width + 2] -= dre * self.dir[i];
                }
            }
        }
        res.iter().all(|x| x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::nonlinear::system::Rows;
    use crate::assembly::Triplets;

    /// A single coordinate with linear k and c and no laws.
    fn linear(k: f64, c: f64) -> NonlinearSystem {
        let mut kt = Triplets::new(1);
        kt.entries.push((0, 0, k));
        let mut ct = Triplets::new(1);
        ct.entries.push((0, 0, c));
        NonlinearSystem {
            n: 1,
            k: Rows::from_triplets(&kt, usize::MAX),
            c: Rows::from_triplets(&ct, usize::MAX),
            laws: Vec::new(),
        }
    }

    #[test]
    fn a_linear_oscillator_balances_at_its_receptance() {
        // m x'' + c x' + k x = F sin w t: x = Im(F/(k - m w^2 + i c w) e^{iwt}).
        let (m, c, k, f, w) = (2.0, 3.0, 500.0, 7.0, 11.0);
        let sys = linear(k, c);
        let mut b = Balance::new(
            &sys,
            vec![m],
            3,
            vec![0.0],
            Vec::new(),
            vec![1.0],
            Box::new(move |_| (f, 0.0)),
        );
        let den = (k - m * w * w).powi(2) + (c * w).powi(2);
        // X = F (k - m w^2 - i c w) / den; Im(X e^{iwt}) = Re X sin + Im X cos.
        let (xr, xi) = (f * (k - m * w * w) / den, -f * c * w / den);
        let mut z = vec![0.0; 7];
        z[1] = xi;
        z[2] = xr;
        let mut r = vec![0.0; 7];
        let mut jac = vec![0.0; 49];
        let mut dl = vec![0.0; 7];
        assert!(b.eval(&z, w, &mut r, Some(&mut jac), Some(&mut dl)));
        assert!(r.iter().all(|x| x.abs() < 1e-12), "{r:?}");
        // The Jacobian of a linear system is its dynamic stiffness per harmonic.
        let h2 = |h: f64| k - h * h * m * w * w;
        assert!((jac[0] - k).abs() < 1e-9);
        assert!((jac[7 + 1] - h2(1.0)).abs() < 1e-9 && (jac[7 + 2] - c * w).abs() < 1e-9);
        assert!((jac[2 * 7 + 1] + c * w).abs() < 1e-9);
        assert!((jac[5 * 7 + 5] - h2(3.0)).abs() < 1e-9);
        // d/dw: -2 m w on the inertia, +c on the damping coupling.
        let expect1 = -2.0 * m * w * xi + c * xr;
        assert!((dl[1] - expect1).abs() < 1e-8, "{} vs {expect1}", dl[1]);
        assert_eq!(b.amplitude(&z, &[1.0]), xr.hypot(xi));
    }
}
