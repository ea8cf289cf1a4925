//! The static equilibrium of a nonlinear model: r(q) = f, r the internal forces at rest,
//! by Newton's method with a backtracking line search, the load applied in increments
//! from q = 0 (language rule 22), an increment halved when Newton does not converge in it.

use super::system::NonlinearSystem;
use crate::numerics::dense::solve_real;
use faer::Mat;

#[derive(Clone, Debug)]
pub struct Equilibrium {
    pub q: Vec<f64>,
    pub increments: usize,
    pub iterations: usize,
    /// max |r(q) - f| over the force scale.
    pub residual: f64,
}

/// Newton's iterations per increment before it is halved, and the smallest increment.
const ITERATIONS: usize = 50;
const SMALLEST_INCREMENT: f64 = 1.0 / 4096.0;
/// Converged when the residual is this small against the forces in play.
pub const TOLERANCE: f64 = 1e-12;

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// q with r(q) = f (u: the supports' static offsets, in the laws' deflections).
pub fn static_equilibrium(
    sys: &NonlinearSystem,
    f: &[f64],
    u: &[f64],
) -> Result<Equilibrium, String> {
    let n = sys.n;
    let zeros = vec![0.0; n];
    let mut stack = Vec::new();
    let mut q = vec![0.0; n];
    let mut r = vec![0.0; n];
    let residual = |q: &[f64], lambda: f64, stack: &mut Vec<_>, r: &mut Vec<f64>| {
        sys.internal(q, &zeros, u, &[], stack, r);
        for (ri, fi) in r.iter_mut().zip(f) {
            *ri -= lambda * fi;
        }
    };
    // The force scale: the loads, or the laws' forces at q = 0 (a support's offset).
    residual(&q, 1.0, &mut stack, &mut r);
    let scale = max_abs(f).max(max_abs(&r)).max(f64::MIN_POSITIVE);
    let (mut lambda, mut step) = (0.0f64, 1.0f64);
    let (mut increments, mut iterations) = (0, 0);
    while lambda < 1.0 {
        let target = (lambda + step).min(1.0);
        let start = q.clone();
        let mut converged = false;
        for _ in 0..ITERATIONS {
            iterations += 1;
            residual(&q, target, &mut stack, &mut r);
            let norm = max_abs(&r);
            if !norm.is_finite() {
                break;
            }
            if norm <= TOLERANCE * scale {
                converged = true;
                break;
            }
            let j = sys.tangent_k(&q, &zeros, u, &[]);
            let jm = Mat::from_fn(n, n, |a, b| j[a * n + b]);
            let neg: Vec<f64> = r.iter().map(|x| -x).collect();
            let (dq, res) = solve_real(&jm, &neg);
            if res.is_nan() || res >= 1e-6 || dq.iter().any(|x| !x.is_finite()) {
                // A singular tangent (a stop's dead zone, a softening spring at its limit):
                // this increment fails; a smaller one may step around it.
                break;
            }
            // Backtracking: the full Newton step, or the first half-step that lowers |r|.
            let mut alpha = 1.0;
            let mut trial = q.clone();
            loop {
                for i in 0..n {
                    trial[i] = q[i] + alpha * dq[i];
                }
                residual(&trial, target, &mut stack, &mut r);
                let t = max_abs(&r);
                if t.is_finite() && (t < (1.0 - 1e-4 * alpha) * norm || alpha < 1.0 / 64.0) {
                    break;
                }
                alpha *= 0.5;
            }
            q.copy_from_slice(&trial);
            let moved = max_abs(&dq) * alpha;
            if moved <= 1e-15 * max_abs(&q).max(f64::MIN_POSITIVE) {
                residual(&q, target, &mut stack, &mut r);
                converged = max_abs(&r) <= 1e-9 * scale;
                break;
            }
        }
        if converged {
            increments += 1;
            lambda = target;
            step = (step * 2.0).min(1.0);
        } else {
            q = start;
            step *= 0.5;
            if step < SMALLEST_INCREMENT {
                return Err(format!(
                    "Newton's method found no static equilibrium beyond {:.1} % of the static \
                     loads (the load may exceed what a softening element can hold)",
                    100.0 * lambda
                ));
            }
        }
    }
    residual(&q, 1.0, &mut stack, &mut r);
    Ok(Equilibrium {
        residual: max_abs(&r) / scale,
        q,
        increments,
        iterations,
    })
}
