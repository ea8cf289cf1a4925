//! The stability of a harmonic-balance solution: the Floquet multipliers of the motion
//! linearized about it. The variational equation y' = A(t) y with
//! A(t) = [[0, I], [-M^-1 Kt(t), -M^-1 Ct(t)]], the tangents taken along the periodic
//! solution q(t) its Fourier series gives, is integrated over one period from the identity;
//! the monodromy matrix's eigenvalues are the multipliers, and the solution is stable when
//! all lie inside the unit circle (Nayfeh & Mook, *Nonlinear Oscillations*, 1979, sec. 5.2;
//! Krack & Gross 2019, sec. 5.1).

use super::balance::Balance;
use crate::numerics::ode::{
    dopri5, Flow, NoEvents, OdeError, OdeSystem, Settings, Step, Tolerance,
};
use faer::Mat;
use std::f64::consts::TAU;

struct Variational<'a, 'b> {
    bal: &'b Balance<'a>,
    minv: &'b Mat<f64>,
    z: &'b [f64],
    w: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    /// -M^-1 Kt and -M^-1 Ct at the current time, row-major.
    ak: Vec<f64>,
    ac: Vec<f64>,
}

impl OdeSystem for Variational<'_, '_> {
    fn len(&self) -> usize {
        let m = 2 * self.bal.n;
        m * m
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.bal.n;
        let m2 = 2 * n;
        self.bal
            .state_at_time(self.z, self.w, t, &mut self.q, &mut self.v);
        let sys = self.bal.system();
        let sup = self.bal.supports();
        let kt = sys.tangent_k(&self.q, &self.v, sup, &[]);
        let ct = sys.tangent_c(&self.q, &self.v, sup, &[]);
        for i in 0..n {
            for j in 0..n {
                let (mut a, mut b) = (0.0, 0.0);
                for k in 0..n {
                    a += self.minv[(i, k)] * kt[k * n + j];
                    b += self.minv[(i, k)] * ct[k * n + j];
                }
                self.ak[i * n + j] = -a;
                self.ac[i * n + j] = -b;
            }
        }
        // Y' = A Y for the 2n x 2n matrix Y (row-major): the top rows are Y's bottom rows.
        for col in 0..m2 {
            for i in 0..n {
                dy[i * m2 + col] = y[(n + i) * m2 + col];
                let mut s = 0.0;
                for k in 0..n {
                    s += self.ak[i * n + k] * y[k * m2 + col]
                        + self.ac[i * n + k] * y[(n + k) * m2 + col];
                }
                dy[(n + i) * m2 + col] = s;
            }
        }
    }
}

/// The largest modulus of the Floquet multipliers of the solution z at frequency w.
pub(super) fn largest_multiplier(
    bal: &Balance,
    minv: &Mat<f64>,
    z: &[f64],
    w: f64,
) -> Result<f64, OdeError> {
    let n = bal.n;
    let m2 = 2 * n;
    let mut sys = Variational {
        bal,
        minv,
        z,
        w,
        q: vec![0.0; n],
        v: vec![0.0; n],
        ak: vec![0.0; n * n],
        ac: vec![0.0; n * n],
    };
    let mut y0 = vec![0.0; m2 * m2];
    for i in 0..m2 {
        y0[i * m2 + i] = 1.0;
    }
    // The velocity columns grow like w times the displacement ones: absolute tolerances in
    // proportion, so neither is over- or under-resolved.
    let mut atol = vec![1e-12; m2 * m2];
    for (k, a) in atol.iter_mut().enumerate() {
        if (k / m2) >= n {
            *a *= w.max(1e-300);
        }
        if (k % m2) >= n {
            *a /= w.max(1e-300);
        }
    }
    let settings = Settings::new(Tolerance { rtol: 1e-10, atol });
    let period = TAU / w;
    let mut end = Vec::new();
    dopri5(
        &mut sys,
        0.0,
        &y0,
        period,
        &settings,
        &mut NoEvents,
        &mut |s: &Step| {
            if s.t1() >= period {
                end = s.y1().to_vec();
            }
            Flow::Continue
        },
    )?;
    if end.len() != m2 * m2 {
        return Err(OdeError::NotFinite { t: period });
    }
    let phi = Mat::<f64>::from_fn(m2, m2, |i, j| end[i * m2 + j]);
    let eig = phi
        .eigenvalues()
        .map_err(|_| OdeError::Argument("the monodromy's eigenvalues failed".into()))?;
    Ok(eig.iter().map(|e| e.re.hypot(e.im)).fold(0.0f64, f64::max))
}
