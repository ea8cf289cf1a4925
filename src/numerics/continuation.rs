//! Pseudo-arclength continuation of a curve of solutions of R(y, lambda) = 0, y in R^N:
//! Euler predictor along the unit tangent, Newton corrector on the extended system with
//! the arclength condition, step control by Newton's effort and the tangent's turn, the
//! folds (turning points in lambda) located on the curve, and the curve landed on the
//! ends of the lambda range.
//!
//! Source: E. L. Allgower, K. Georg, *Introduction to Numerical Continuation Methods*,
//! SIAM 2003, ch. 2 (the predictor-corrector scheme and the tangent's orientation) and
//! H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue problems"
//! (1977), for the pseudo-arclength condition T . (Y - Y_pred) = 0. All work is in scaled
//! variables Y = (y / y_scale, lambda / lambda_scale), so the arclength mixes displacements
//! and a frequency on equal terms.

use faer::linalg::solvers::Solve;
use faer::Mat;

/// A system R(y, lambda) = 0 along which a curve is traced.
pub trait Curve {
    /// N, the number of unknowns in y.
    fn len(&self) -> usize;
    /// True when there are no unknowns.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// R(y, lambda) into `r` (len N); with `jac`, dR/dy into it (row-major N x N); with
    /// `dl`, dR/dlambda (len N). False when R is not finite there.
    fn eval(
        &mut self,
        y: &[f64],
        lambda: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dl: Option<&mut [f64]>,
    ) -> bool;
}

/// How the curve is traced.
#[derive(Clone, Debug)]
pub struct Settings {
    /// The size of each unknown (> 0) and of lambda: the scaled arclength's units.
    pub y_scale: Vec<f64>,
    pub lambda_scale: f64,
    /// The range of lambda: the trace starts inside it and ends where the curve leaves it.
    pub lambda_min: f64,
    pub lambda_max: f64,
    /// Scaled arclength steps: the first, and their bounds.
    pub ds: f64,
    pub ds_min: f64,
    pub ds_max: f64,
    /// Newton converges when the scaled correction is below this and the residual is below
    /// `r_tol`.
    pub y_tol: f64,
    pub r_tol: f64,
    /// The most points kept before the trace stops.
    pub max_points: usize,
    /// The largest turn of the tangent between two points (radians): a sharper one is a
    /// rejected step, so the curve's bends are resolved.
    pub max_turn: f64,
}

/// One point of the curve with its unit tangent in scaled variables (last entry lambda's).
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub y: Vec<f64>,
    pub lambda: f64,
    pub tangent: Vec<f64>,
    /// Newton's iterations at this point.
    pub newton: usize,
}

impl Point {
    /// d lambda / ds, scaled: its sign says which way the curve runs in lambda.
    pub fn lambda_rate(&self) -> f64 {
        self.tangent.last().copied().unwrap_or(0.0)
    }
}

/// Why a trace ended.
#[derive(Clone, Debug, PartialEq)]
pub enum End {
    /// The curve reached lambda_max (its last point is exactly there).
    Max,
    /// The curve turned back and left through lambda_min (its last point is there).
    Min,
    /// `max_points` points were traced.
    Points,
    /// No step down to ds_min converged, at this lambda.
    Stalled(f64),
}

/// A traced curve: its points in order, the folds located between them (each after the
/// point of that index), and why it ended.
#[derive(Clone, Debug)]
pub struct Trace {
    pub points: Vec<Point>,
    pub folds: Vec<(usize, Point)>,
    pub end: End,
    /// Newton solves, accepted and rejected steps, for the report.
    pub steps: usize,
    pub rejected: usize,
}

/// Newton at fixed lambda from `y0`: the solution and its iterations, or None when it does
/// not converge in `max_iter`.
pub fn solve_at(
    curve: &mut dyn Curve,
    y0: &[f64],
    lambda: f64,
    s: &Settings,
    max_iter: usize,
) -> Option<(Vec<f64>, usize)> {
    let n = curve.len();
    let mut y = y0.to_vec();
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    for it in 1..=max_iter {
        if !curve.eval(&y, lambda, &mut r, Some(&mut jac), None) {
            return None;
        }
        let b: Vec<f64> = r.iter().map(|x| -x).collect();
        let dy = solve_linear(n, &jac, &b)?;
        let mut step = 0.0f64;
        for i in 0..n {
            y[i] += dy[i];
            step = step.max((dy[i] / s.y_scale[i]).abs());
        }
        if !step.is_finite() {
            return None;
        }
        let res = max_abs(&r);
        if step <= s.y_tol && res <= s.r_tol.max(f64::MIN_POSITIVE) * 1e3 {
            if !curve.eval(&y, lambda, &mut r, None, None) {
                return None;
            }
            if max_abs(&r) <= s.r_tol {
                return Some((y, it));
            }
        }
    }
    None
}

/// The unit tangent at (y, lambda) oriented along `along` (scaled; None: lambda rising).
fn tangent(
    curve: &mut dyn Curve,
    y: &[f64],
    lambda: f64,
    s: &Settings,
    along: Option<&[f64]>,
) -> Option<Vec<f64>> {
    let n = curve.len();
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    let mut dl = vec![0.0; n];
    if !curve.eval(y, lambda, &mut r, Some(&mut jac), Some(&mut dl)) {
        return None;
    }
    // [J D, dR/dl ls; c^T] t = [0; 1] with c the previous tangent (or e_lambda): a
    // regular system at regular points and at simple folds alike.
    let c: Vec<f64> = match along {
        Some(t) => t.to_vec(),
        None => {
            let mut e = vec![0.0; n + 1];
            e[n] = 1.0;
            e
        }
    };
    let a = bordered(n, &jac, &dl, &c, s);
    let mut b = vec![0.0; n + 1];
    b[n] = 1.0;
    let mut t = solve_linear(n + 1, &a, &b)?;
    let norm = t.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !norm.is_finite() || norm == 0.0 {
        return None;
    }
    let dot: f64 = t.iter().zip(&c).map(|(a, b)| a * b).sum();
    let sign = if dot < 0.0 { -1.0 } else { 1.0 };
    t.iter_mut().for_each(|x| *x *= sign / norm);
    Some(t)
}

/// The corrector from the predictor Y_p = Y(from) + ds T: Newton on R = 0 with
/// T . (Y - Y_p) = 0. The new point with its tangent, or None.
pub fn correct(curve: &mut dyn Curve, from: &Point, ds: f64, s: &Settings) -> Option<Point> {
    let n = curve.len();
    let t = &from.tangent;
    let mut y: Vec<f64> = (0..n)
        .map(|i| from.y[i] + ds * t[i] * s.y_scale[i])
        .collect();
    let mut lambda = from.lambda + ds * t[n] * s.lambda_scale;
    let yp = y.clone();
    let lp = lambda;
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    let mut dl = vec![0.0; n];
    let mut last_step = f64::INFINITY;
    for it in 1..=10 {
        if !curve.eval(&y, lambda, &mut r, Some(&mut jac), Some(&mut dl)) {
            return None;
        }
        let arc: f64 = (0..n)
            .map(|i| t[i] * (y[i] - yp[i]) / s.y_scale[i])
            .sum::<f64>()
            + t[n] * (lambda - lp) / s.lambda_scale;
        let a = bordered(n, &jac, &dl, t, s);
        let b: Vec<f64> = (0..=n).map(|i| if i < n { -r[i] } else { -arc }).collect();
        let d = solve_linear(n + 1, &a, &b)?;
        let mut step = 0.0f64;
        for i in 0..n {
            y[i] += d[i] * s.y_scale[i];
            step = step.max(d[i].abs());
        }
        lambda += d[n] * s.lambda_scale;
        step = step.max(d[n].abs());
        if !step.is_finite() || (it > 3 && step > 0.5 * last_step.max(1e-300) && step > 1e-6) {
            // Not finite, or not contracting: a shorter step will do better.
            return None;
        }
        last_step = step;
        if step <= s.y_tol {
            if !curve.eval(&y, lambda, &mut r, None, None) || max_abs(&r) > s.r_tol {
                continue;
            }
            let tangent = tangent(curve, &y, lambda, s, Some(t))?;
            return Some(Point {
                y,
                lambda,
                tangent,
                newton: it,
            });
        }
    }
    None
}

/// Traces the curve from a solution (y0, lambda0) inside the range, towards rising lambda.
pub fn trace(curve: &mut dyn Curve, y0: &[f64], lambda0: f64, s: &Settings) -> Option<Trace> {
    let first = Point {
        y: y0.to_vec(),
        lambda: lambda0,
        tangent: tangent(curve, y0, lambda0, s, None)?,
        newton: 0,
    };
    let mut points = vec![first];
    let mut folds = Vec::new();
    let mut ds = s.ds.clamp(s.ds_min, s.ds_max);
    let (mut steps, mut rejected) = (0, 0);
    let cos_max = s.max_turn.cos();
    let end = loop {
        if points.len() >= s.max_points {
            break End::Points;
        }
        let Some(last) = points.last().cloned() else {
            break End::Points;
        };
        steps += 1;
        let next = correct(curve, &last, ds, s).filter(|p| {
            let turn: f64 = p
                .tangent
                .iter()
                .zip(&last.tangent)
                .map(|(a, b)| a * b)
                .sum();
            turn >= cos_max || ds <= s.ds_min
        });
        let Some(p) = next else {
            rejected += 1;
            ds *= 0.5;
            if ds < s.ds_min {
                break End::Stalled(last.lambda);
            }
            continue;
        };
        // Leaving the range: land exactly on its end from the secant between the points.
        let over = if p.lambda > s.lambda_max {
            Some((s.lambda_max, End::Max))
        } else if p.lambda < s.lambda_min {
            Some((s.lambda_min, End::Min))
        } else {
            None
        };
        if let Some((edge, end)) = over {
            let f = (edge - last.lambda) / (p.lambda - last.lambda);
            let guess: Vec<f64> = last
                .y
                .iter()
                .zip(&p.y)
                .map(|(a, b)| a + f * (b - a))
                .collect();
            if let Some((y, it)) = solve_at(curve, &guess, edge, s, 30) {
                if let Some(t) = tangent(curve, &y, edge, s, Some(&p.tangent)) {
                    points.push(Point {
                        y,
                        lambda: edge,
                        tangent: t,
                        newton: it,
                    });
                    break end;
                }
            }
            // The landing failed from this far: a shorter step lands closer.
            rejected += 1;
            ds *= 0.5;
            if ds < s.ds_min {
                break End::Stalled(last.lambda);
            }
            continue;
        }
        if p.lambda_rate() * last.lambda_rate() < 0.0 {
            if let Some(fold) = locate_fold(curve, &last, ds, s) {
                folds.push((points.len() - 1, fold));
            }
        }
        // Step control: Newton's effort says how far the predictor can reach.
        ds = match p.newton {
            0..=2 => ds * 1.6,
            3 => ds * 1.25,
            4 => ds,
            _ => ds * 0.6,
        }
        .clamp(s.ds_min, s.ds_max);
        points.push(p);
    };
    Some(Trace {
        points,
        folds,
        end,
        steps,
        rejected,
    })
}

/// The fold between `from` and its step `ds` (where the tangent's lambda component changes
/// sign): the corrected point at the arclength sigma in (0, ds) where it vanishes, by
/// Illinois regula falsi on sigma. Near a fold lambda is quadratic in sigma, so a sigma
/// known to 1e-9 of the step puts lambda far closer than that.
pub fn locate_fold(curve: &mut dyn Curve, from: &Point, ds: f64, s: &Settings) -> Option<Point> {
    let end = correct(curve, from, ds, s)?;
    let (mut a, mut fa) = (0.0, from.lambda_rate());
    let (mut b, mut fb) = (ds, end.lambda_rate());
    if fa * fb > 0.0 {
        return None;
    }
    let mut best = end;
    // Which end the last two iterates replaced (Illinois: halve the other end's value when
    // the same end is replaced twice running).
    let mut last = 0i8;
    for _ in 0..80 {
        if (b - a).abs() <= 1e-12 * ds.abs() || fb == 0.0 {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        let p = correct(curve, from, c, s)?;
        let fc = p.lambda_rate();
        best = p;
        if fc * fb > 0.0 {
            b = c;
            fb = fc;
            if last == 1 {
                fa *= 0.5;
            }
            last = 1;
        } else {
            a = c;
            fa = fc;
            if last == -1 {
                fb *= 0.5;
            }
            last = -1;
        }
        if fc.abs() < 1e-14 {
            break;
        }
    }
    Some(best)
}

/// [J D, dR/dlambda ls; c^T], row-major (n+1) x (n+1): the scaled Jacobian bordered by the
/// lambda column and the row c (a tangent).
fn bordered(n: usize, jac: &[f64], dl: &[f64], c: &[f64], s: &Settings) -> Vec<f64> {
    let m = n + 1;
    let mut a = vec![0.0; m * m];
    for i in 0..n {
        for j in 0..n {
            a[i * m + j] = jac[i * n + j] * s.y_scale[j];
        }
        a[i * m + n] = dl[i] * s.lambda_scale;
    }
    a[n * m..(n + 1) * m].copy_from_slice(&c[..m]);
    a
}

/// Orders up to which a dense LU is the cheaper; above it a matrix with few nonzeros (a
/// balance of a chain couples each coordinate with its neighbours only) goes to sparse LU.
const DENSE_ORDER: usize = 120;

/// A x = b for the row-major m x m matrix a: dense LU with partial pivoting, or sparse LU
/// when m is large and a is at most a fifth full. None when the solution is not finite.
pub fn solve_linear(m: usize, a: &[f64], b: &[f64]) -> Option<Vec<f64>> {
    let nnz = if m > DENSE_ORDER {
        a.iter().filter(|x| **x != 0.0).count()
    } else {
        m * m
    };
    let x: Vec<f64> = if nnz * 5 <= m * m {
        use faer::sparse::{SparseColMat, Triplet};
        let mut entries = Vec::with_capacity(nnz);
        for i in 0..m {
            for j in 0..m {
                let v = a[i * m + j];
                if v != 0.0 {
                    entries.push(Triplet::new(i, j, v));
                }
            }
        }
        let sp = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &entries).ok()?;
        let lu = sp.sp_lu().ok()?;
        let mut rhs = Mat::<f64>::from_fn(m, 1, |i, _| b[i]);
        lu.solve_in_place(rhs.as_mut());
        (0..m).map(|i| rhs[(i, 0)]).collect()
    } else {
        let am = Mat::<f64>::from_fn(m, m, |i, j| a[i * m + j]);
        let bm = Mat::<f64>::from_fn(m, 1, |i, _| b[i]);
        let x = am.partial_piv_lu().solve(&bm);
        (0..m).map(|i| x[(i, 0)]).collect()
    };
    x.iter().all(|v| v.is_finite()).then_some(x)
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

#[cfg(test)]
mod tests;
