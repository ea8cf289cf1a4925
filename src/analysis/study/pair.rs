//! Designs of two parameters p1, p2 (design rule 7). `minimize`/`maximize` find the extreme
//! p1 for which some p2 in its range is admissible: at a given p1 the best p2 minimizes the
//! largest normalized violation, found on a grid and refined by golden section, and p1 is
//! bisected on the sign of that violation to 1e-6 relative. `solve` with two `=` conditions
//! scans a grid for cells where both residuals change sign and runs Newton's method (a
//! difference Jacobian) from each; solutions merge within 1e-6.

use super::design::{Goal, Search};
use super::grid;
use super::Parameter;
use crate::analysis::Context;

pub(super) struct Found {
    pub value: Option<Vec<f64>>,
    pub solutions: Vec<Vec<f64>>,
}

/// p1 is bisected to this relative width; p2's golden section too (rule 7).
const REL: f64 = 1e-6;
/// A solution's residuals are within this (rule 9), and two solutions closer than this
/// are one.
const EQUAL_REL: f64 = 1e-6;

pub(super) fn search(
    ctx: &Context,
    s: &Search,
    params: &[Parameter],
    logs: &[bool],
    points: usize,
    goal: Goal,
) -> Found {
    match goal {
        Goal::Solve => Found {
            value: None,
            solutions: solve(ctx, s, params, logs, points),
        }
        .first_as_value(),
        _ => {
            let value = extreme(ctx, s, params, logs, points, goal == Goal::Maximize);
            Found {
                value,
                solutions: Vec::new(),
            }
        }
    }
}

impl Found {
    fn first_as_value(mut self) -> Found {
        self.value = self.solutions.first().cloned();
        self
    }
}

/// The best p2 at `p1`: the smallest largest-violation over p2's range, and where.
fn best_second(s: &Search, p1: f64, p2: &Parameter, log: bool, points: usize) -> (f64, f64) {
    let ys = grid::points(p2.from, p2.to, points, log);
    let vs: Vec<f64> = ys.iter().map(|&y| s.measure(&[p1, y]).violation).collect();
    let (i, &v) = vs
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .unwrap_or((0, &f64::INFINITY));
    if v <= 0.0 || !v.is_finite() || ys.len() < 3 {
        return (v, ys.get(i).copied().unwrap_or(p2.from));
    }
    let a = ys[i.saturating_sub(1)];
    let b = ys[(i + 1).min(ys.len() - 1)];
    let (y, neg) = grid::golden_max(a, b, REL, |y| -s.measure(&[p1, y]).violation);
    if -neg < v {
        (-neg, y)
    } else {
        (v, ys[i])
    }
}

fn extreme(
    ctx: &Context,
    s: &Search,
    params: &[Parameter],
    logs: &[bool],
    points: usize,
    maximize: bool,
) -> Option<Vec<f64>> {
    let (p1, p2) = (&params[0], &params[1]);
    let mut xs = grid::points(p1.from, p1.to, points, logs[0]);
    if maximize {
        xs.reverse();
    }
    let mut bar = ctx.progress("design", xs.len());
    // Walk from the favoured end: the first admissible p1 is the extreme's grid bracket.
    let mut prev: Option<f64> = None;
    for (n, &x) in xs.iter().enumerate() {
        bar.tick(n);
        let (v, y) = best_second(s, x, p2, logs[1], points);
        if v <= 0.0 {
            let Some(bad) = prev else {
                return Some(vec![x, y]);
            };
            let x = grid::boundary(x, bad, logs[0], REL, |x| {
                best_second(s, x, p2, logs[1], points).0 <= 0.0
            });
            let (_, y) = best_second(s, x, p2, logs[1], points);
            return Some(vec![x, y]);
        }
        prev = Some(x);
    }
    None
}

fn solve(
    ctx: &Context,
    s: &Search,
    params: &[Parameter],
    logs: &[bool],
    points: usize,
) -> Vec<Vec<f64>> {
    let xs = grid::points(params[0].from, params[0].to, points, logs[0]);
    let ys = grid::points(params[1].from, params[1].to, points, logs[1]);
    let mut bar = ctx.progress("design", xs.len());
    let mut r = Vec::with_capacity(xs.len());
    for (i, &x) in xs.iter().enumerate() {
        bar.tick(i);
        r.push(
            ys.iter()
                .map(|&y| {
                    let m = s.measure(&[x, y]);
                    (
                        m.residuals.first().copied().unwrap_or(f64::NAN),
                        m.residuals.get(1).copied().unwrap_or(f64::NAN),
                    )
                })
                .collect::<Vec<_>>(),
        );
    }
    drop(bar);
    let changes = |vals: [f64; 4]| {
        let finite: Vec<f64> = vals.into_iter().filter(|v| v.is_finite()).collect();
        finite.len() >= 2 && finite.iter().any(|&v| v <= 0.0) && finite.iter().any(|&v| v >= 0.0)
    };
    let mut out: Vec<Vec<f64>> = Vec::new();
    for i in 0..xs.len().saturating_sub(1) {
        for j in 0..ys.len().saturating_sub(1) {
            let c = [r[i][j], r[i + 1][j], r[i][j + 1], r[i + 1][j + 1]];
            if !changes(c.map(|v| v.0)) || !changes(c.map(|v| v.1)) {
                continue;
            }
            let start = [0.5 * (xs[i] + xs[i + 1]), 0.5 * (ys[j] + ys[j + 1])];
            let Some(sol) = newton(s, params, start) else {
                continue;
            };
            let same = |a: &Vec<f64>| {
                a.iter()
                    .zip(&sol)
                    .all(|(u, v)| (u - v).abs() <= EQUAL_REL * u.abs().max(v.abs()))
            };
            if !out.iter().any(same) {
                out.push(sol);
            }
        }
    }
    out.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    out
}

/// Newton's method on the two residuals from `x`, the Jacobian by forward differences;
/// a point in range where both residuals are within `EQUAL_REL` and the inequalities hold.
fn newton(s: &Search, params: &[Parameter], mut x: [f64; 2]) -> Option<Vec<f64>> {
    let res = |x: [f64; 2]| {
        let m = s.measure(&x);
        let r = [
            m.residuals.first().copied().unwrap_or(f64::NAN),
            m.residuals.get(1).copied().unwrap_or(f64::NAN),
        ];
        (r, m.violation)
    };
    for _ in 0..40 {
        let (r, v) = res(x);
        if !r[0].is_finite() || !r[1].is_finite() {
            return None;
        }
        if r[0].abs().max(r[1].abs()) <= 1e-12 {
            return (v <= 0.0).then(|| x.to_vec());
        }
        let mut jac = [[0.0; 2]; 2];
        for k in 0..2 {
            let h = 1e-7 * x[k].abs().max(1e-7 * (params[k].to - params[k].from).abs());
            let mut xh = x;
            xh[k] += h;
            let (rh, _) = res(xh);
            jac[0][k] = (rh[0] - r[0]) / h;
            jac[1][k] = (rh[1] - r[1]) / h;
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let dx = [
            (jac[1][1] * r[0] - jac[0][1] * r[1]) / det,
            (-jac[1][0] * r[0] + jac[0][0] * r[1]) / det,
        ];
        let next = [x[0] - dx[0], x[1] - dx[1]];
        let inside = |k: usize, v: f64| {
            let (a, b) = (params[k].from, params[k].to);
            v >= a - 1e-9 * a.abs().max(b.abs()) && v <= b + 1e-9 * a.abs().max(b.abs())
        };
        if !inside(0, next[0]) || !inside(1, next[1]) {
            return None;
        }
        let small = (0..2).all(|k| dx[k].abs() <= 1e-14 * next[k].abs());
        x = next;
        if small {
            break;
        }
    }
    let (r, v) = res(x);
    (r[0].abs().max(r[1].abs()) <= EQUAL_REL && v <= 0.0).then(|| x.to_vec())
}
