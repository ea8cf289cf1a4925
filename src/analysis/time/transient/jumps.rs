//! The state's jumps: impulses, and the jumps of support motion through dampers and
//! carried inertias, solved once per run and applied by every integrator.

use super::Inputs;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// A jump of the state at one time: x(t+) = x(t-) + dx, v(t+) = v(t-) + dv, on the run's
/// coordinates (dv is zero on first-order states, which have no velocity state).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Jump {
    pub(super) t: f64,
    pub(super) dx: Vec<f64>,
    pub(super) dv: Vec<f64>,
}

/// The state's jump at time t (the grid holds every jump time exactly). The state reported
/// at t is the one just after the jump, as x(0+) of an impact.
pub(super) fn jump_now(inputs: &Inputs, t: f64, eps: f64) -> Option<&Jump> {
    inputs.jumps.iter().find(|j| (j.t - t).abs() <= eps)
}

/// The jumps of the state that impulses and the jumps of support motion cause.
///
/// Integrating M x'' + C x' + K x = F + K_s y + C_s y' + M_s y'' + I delta(t - t_j) once
/// and twice across t_j, with a support jump Dy and a slope jump Dy' there:
/// M Dx = M_s Dy, and M Dv + C Dx = C_s Dy + M_s Dy' + I. So a displacement step of a
/// support through a damper is the impulse C_s Dy; through a carried inertia (a pendulum
/// on it) it moves the coordinates at once. First-order states (massless, damper-held)
/// take their share through C: C_bb Dx_b = (rhs)_b - C_ba Dx_a.
pub(super) struct JumpTerms {
    /// (time, generalized impulse I + C_s Dy + M_s Dy', M_s Dy), on the run's coordinates.
    pub(super) terms: Vec<(f64, Vec<f64>, Vec<f64>)>,
}

impl JumpTerms {
    pub(super) fn add(&mut self, t: f64, eps: f64, impulse: &[f64], kick: &[f64]) {
        let n = impulse.len();
        let i = match self.terms.iter().position(|(ti, ..)| (ti - t).abs() <= eps) {
            Some(i) => i,
            None => {
                self.terms.push((t, vec![0.0; n], vec![0.0; n]));
                self.terms.len() - 1
            }
        };
        let (_, a, b) = &mut self.terms[i];
        for (x, y) in a.iter_mut().zip(impulse) {
            *x += y;
        }
        for (x, y) in b.iter_mut().zip(kick) {
            *x += y;
        }
    }

    /// The state jumps, solved through M_aa (and C_bb for first-order states).
    pub(super) fn solve(
        self,
        m: &Mat<f64>,
        c: &Mat<f64>,
        first_order: &[usize],
    ) -> Result<Vec<Jump>, String> {
        if self.terms.is_empty() {
            return Ok(Vec::new());
        }
        let n = m.nrows();
        let ia: Vec<usize> = (0..n).filter(|i| !first_order.contains(i)).collect();
        let ib = first_order;
        let maa = Mat::<f64>::from_fn(ia.len(), ia.len(), |i, j| m[(ia[i], ia[j])]);
        let llt = maa
            .llt(Side::Lower)
            .map_err(|_| "the mass matrix is singular".to_string())?;
        let cbb = Mat::<f64>::from_fn(ib.len(), ib.len(), |i, j| c[(ib[i], ib[j])]);
        let lu = cbb.partial_piv_lu();
        let mut out = Vec::with_capacity(self.terms.len());
        for (t, imp, kick) in self.terms {
            let mut dx = vec![0.0; n];
            let ka = Mat::<f64>::from_fn(ia.len(), 1, |i, _| kick[ia[i]]);
            let xa = llt.solve(&ka);
            for (p, &i) in ia.iter().enumerate() {
                dx[i] = xa[(p, 0)];
            }
            if !ib.is_empty() {
                let rb = Mat::<f64>::from_fn(ib.len(), 1, |p, _| {
                    imp[ib[p]] - ia.iter().map(|&j| c[(ib[p], j)] * dx[j]).sum::<f64>()
                });
                let xb = lu.solve(&rb);
                for (p, &i) in ib.iter().enumerate() {
                    dx[i] = xb[(p, 0)];
                }
            }
            let ra = Mat::<f64>::from_fn(ia.len(), 1, |p, _| {
                imp[ia[p]] - (0..n).map(|j| c[(ia[p], j)] * dx[j]).sum::<f64>()
            });
            let va = llt.solve(&ra);
            let mut dv = vec![0.0; n];
            for (p, &i) in ia.iter().enumerate() {
                dv[i] = va[(p, 0)];
            }
            if dx.iter().chain(&dv).any(|x| !x.is_finite()) {
                return Err("a jump of the inputs could not be resolved (a singular damping block of a first-order state)".into());
            }
            out.push(Jump { t, dx, dv });
        }
        out.sort_by(|a, b| a.t.total_cmp(&b.t));
        Ok(out)
    }
}
