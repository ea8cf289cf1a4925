//! The straightforward perturbation expansion of a weakly nonlinear one-coordinate model
//! at the input's own frequency, as a textbook states it (Thomson & Dahleh ch. 10, the
//! forced Duffing oscillator): x = x0 + x1 with x0 the steady response of the undamped
//! linear part m x0'' + k x0 = F(t), and x1 that of m x1'' + k x1 = -(c x0' + g(x0, x0')),
//! g the laws' remainder beyond their tangent at the static equilibrium. Damping and
//! nonlinearity are both of the first order (the ordering under which the textbook's
//! coefficients come out), so x1 carries the damping's quadrature term and the harmonics
//! the nonlinearity makes.

use super::balance::Balance;
use std::f64::consts::TAU;

/// The expansion's terms: x0's and x1's coefficients of cos h w t and sin h w t
/// (h = 0..=3), and the frequency.
#[derive(Clone, Debug, PartialEq)]
pub struct Perturbation {
    pub w: f64,
    pub x0: (f64, f64),
    /// (cos, sin) coefficient of x1 for h = 0..=3 (h = 0: the constant, its sin 0).
    pub x1: Vec<(f64, f64)>,
}

/// The expansion about the static state q_eq with tangent stiffness k and damping c, or
/// None when the frequency or one of its harmonics meets the linear natural frequency
/// (the straightforward expansion's secular terms).
pub(super) fn expand(bal: &Balance, q_eq: f64, k: f64, c: f64, w: f64) -> Option<Perturbation> {
    let m = bal.mass_at(0);
    let (re, im) = bal.phasor_at(w);
    let (_, dir) = bal.loads();
    let d = dir[0];
    // F(t) = d (re sin + im cos); x0 = F / (k - m w^2) term by term.
    let den = k - m * w * w;
    if den.abs() <= 1e-9 * k.abs().max(m * w * w) {
        return None;
    }
    let (x0c, x0s) = (d * im / den, d * re / den);
    // The first-order load -(c x0' + g(x0, x0')) by its Fourier sums over a period.
    const SAMPLES: usize = 256;
    let sys = bal.system();
    let sup = bal.supports();
    let mut r = [0.0];
    let mut r_eq = [0.0];
    sys.internal(&[q_eq], &[0.0], sup, &[], &mut Vec::new(), &mut r_eq);
    let mut coef = vec![(0.0, 0.0); 4];
    for j in 0..SAMPLES {
        let th = TAU * j as f64 / SAMPLES as f64;
        let (s, cs) = th.sin_cos();
        let x = x0c * cs + x0s * s;
        let v = w * (-x0c * s + x0s * cs);
        sys.internal(&[q_eq + x], &[v], sup, &[], &mut Vec::new(), &mut r);
        // The remainder beyond the tangent, with the static load's balance removed.
        let g = r[0] - r_eq[0] - k * x - c * v;
        let load = -(c * v + g);
        for (h, cf) in coef.iter_mut().enumerate() {
            let (sh, ch) = (h as f64 * th).sin_cos();
            let wgt = if h == 0 { 1.0 } else { 2.0 } / SAMPLES as f64;
            cf.0 += wgt * load * ch;
            cf.1 += wgt * load * sh;
        }
    }
    // A harmonic at the natural frequency is secular only if the load has it (a cubic law
    // makes no even harmonics, so w = w_n / 2 is no resonance of it).
    let size = coef
        .iter()
        .fold(0.0f64, |m, c| m.max(c.0.abs()).max(c.1.abs()));
    let mut x1 = Vec::with_capacity(4);
    for (h, (lc, ls)) in coef.into_iter().enumerate() {
        let dh = k - m * (h as f64 * w).powi(2);
        let present = lc.abs().max(ls.abs()) > 1e-12 * size;
        if !present {
            x1.push((0.0, 0.0));
        } else if dh.abs() <= 1e-9 * k.abs().max(m * w * w) {
            return None;
        } else {
            x1.push((lc / dh, ls / dh));
        }
    }
    Some(Perturbation {
        w,
        x0: (x0c, x0s),
        x1,
    })
}
