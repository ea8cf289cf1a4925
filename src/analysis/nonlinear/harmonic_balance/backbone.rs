//! The backbone: the free, undamped periodic motions of the model (its nonlinear normal
//! mode), frequency against the output's amplitude, by the same harmonic balance. The
//! motion of a conservative model through a turning point is even in time, so the ansatz
//! keeps the constant and cosine terms only (the sine residuals vanish identically); the
//! frequency is an unknown, and the output's first-harmonic amplitude A, fixed by one more
//! equation, is the continuation parameter. It starts at a small amplitude on the linear
//! mode nearest the forced curve's peak.

use super::balance::Balance;
use crate::numerics::continuation::{self, Curve, Settings};

/// The backbone's (w, A) points and its frequency at a given amplitude.
pub(super) type Traced = (Vec<(f64, f64)>, Option<f64>);

struct Backbone<'a, 'b> {
    bal: &'b mut Balance<'a>,
    /// The output functional on the coordinates.
    o: Vec<f64>,
    // Scratch of the full balance.
    z: Vec<f64>,
    r: Vec<f64>,
    jac: Vec<f64>,
    dl: Vec<f64>,
}

impl Backbone<'_, '_> {
    /// The reduced unknowns' positions in the full vector: each coordinate's constant and
    /// cosine terms.
    fn kept(&self) -> Vec<usize> {
        let width = self.bal.width();
        let mut k = Vec::new();
        for i in 0..self.bal.n {
            k.push(i * width);
            for h in 1..=self.bal.harmonics {
                k.push(i * width + 2 * h - 1);
            }
        }
        k
    }
}

impl Curve for Backbone<'_, '_> {
    fn len(&self) -> usize {
        self.bal.n * (self.bal.harmonics + 1) + 1
    }

    fn eval(
        &mut self,
        y: &[f64],
        a: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dl: Option<&mut [f64]>,
    ) -> bool {
        let kept = self.kept();
        let nk = kept.len();
        let full = self.bal.len();
        let w = y[nk];
        self.z.iter_mut().for_each(|x| *x = 0.0);
        for (j, &k) in kept.iter().enumerate() {
            self.z[k] = y[j];
        }
        let want = jac.is_some();
        let ok = self.bal.eval(
            &self.z,
            w,
            &mut self.r,
            want.then_some(&mut self.jac[..]),
            want.then_some(&mut self.dl[..]),
        );
        if !ok {
            return false;
        }
        let width = self.bal.width();
        for (j, &k) in kept.iter().enumerate() {
            r[j] = self.r[k];
        }
        // The amplitude condition: o . (cos 1 terms) = A.
        let cos1: f64 = self
            .o
            .iter()
            .enumerate()
            .map(|(i, oi)| oi * self.z[i * width + 1])
            .sum();
        r[nk] = cos1 - a;
        let m = nk + 1;
        if let Some(jm) = jac {
            jm.iter_mut().for_each(|x| *x = 0.0);
            for (row, &kr) in kept.iter().enumerate() {
                for (col, &kc) in kept.iter().enumerate() {
                    jm[row * m + col] = self.jac[kr * full + kc];
                }
                jm[row * m + nk] = self.dl[kr];
            }
            for (i, oi) in self.o.iter().enumerate() {
                if let Some(col) = kept.iter().position(|&k| k == i * width + 1) {
                    jm[nk * m + col] = *oi;
                }
            }
        }
        if let Some(d) = dl {
            d.iter_mut().for_each(|x| *x = 0.0);
            d[nk] = -1.0;
        }
        true
    }
}

/// The backbone from amplitude `a_min` to `a_max` of the output o, starting from the mode
/// (frequency w0, shape phi with o . phi = 1) about the static state q_eq: (w, A) pairs,
/// and the frequency at amplitude `at` solved on it (not interpolated); None when it
/// cannot be traced.
#[allow(clippy::too_many_arguments)]
pub(super) fn backbone(
    bal: &mut Balance,
    o: &[f64],
    q_eq: &[f64],
    w0: f64,
    phi: &[f64],
    a_min: f64,
    a_max: f64,
    at: f64,
    coord_scale: &[f64],
    w_scale: f64,
) -> Option<Traced> {
    let n = bal.n;
    let full = bal.len();
    let harmonics = bal.harmonics;
    bal.conservative = true;
    let mut bb = Backbone {
        bal,
        o: o.to_vec(),
        z: vec![0.0; full],
        r: vec![0.0; full],
        jac: vec![0.0; full * full],
        dl: vec![0.0; full],
    };
    let nk = n * (harmonics + 1);
    let mut y0 = vec![0.0; nk + 1];
    let mut y_scale = Vec::with_capacity(nk + 1);
    // Times sqrt(n), as the forced curve's: the arclength is the coordinates' RMS change.
    let root_n = (n as f64).sqrt();
    for i in 0..n {
        let base = i * (harmonics + 1);
        y0[base] = q_eq[i];
        y0[base + 1] = a_min * phi[i];
        for _ in 0..=harmonics {
            y_scale.push(coord_scale[i] * root_n);
        }
    }
    y0[nk] = w0;
    y_scale.push(w_scale);
    let force = 1e-11 * coord_scale.iter().fold(0.0f64, |m, x| m.max(*x));
    let settings = Settings {
        y_scale,
        lambda_scale: a_max,
        lambda_min: 0.5 * a_min,
        lambda_max: a_max,
        ds: 0.01,
        ds_min: 1e-9,
        ds_max: 0.03,
        y_tol: 1e-11,
        // The residual is a force: against the stiffness times the size, as the forced
        // curve's tolerance is.
        r_tol: force.max(f64::MIN_POSITIVE) * stiffness_scale(&mut bb, &y0, a_min),
        max_points: 5_000,
        max_turn: 0.12,
    };
    let out = (|| {
        let (y, _) = continuation::solve_at(&mut bb, &y0, a_min, &settings, 50)?;
        let tr = continuation::trace(&mut bb, &y, a_min, &settings)?;
        let pts: Vec<(f64, f64)> = tr.points.iter().map(|p| (p.y[nk], p.lambda)).collect();
        // The frequency at `at`: Newton at that amplitude from the bracketing points' secant.
        let at_w = tr.points.windows(2).find_map(|w| {
            let (p, q) = (&w[0], &w[1]);
            if (p.lambda - at) * (q.lambda - at) > 0.0 || p.lambda == q.lambda {
                return None;
            }
            let f = (at - p.lambda) / (q.lambda - p.lambda);
            let guess: Vec<f64> = p.y.iter().zip(&q.y).map(|(a, b)| a + f * (b - a)).collect();
            continuation::solve_at(&mut bb, &guess, at, &settings, 30).map(|(y, _)| y[nk])
        });
        Some((pts, at_w))
    })();
    bb.bal.conservative = false;
    out
}

/// The largest diagonal of the backbone's Jacobian at its start: a stiffness, for the
/// residual tolerance.
fn stiffness_scale(bb: &mut Backbone, y: &[f64], a: f64) -> f64 {
    let m = bb.len();
    let mut r = vec![0.0; m];
    let mut jac = vec![0.0; m * m];
    if !bb.eval(y, a, &mut r, Some(&mut jac), None) {
        return 1.0;
    }
    (0..m - 1)
        .map(|i| jac[i * m + i].abs())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE)
}
