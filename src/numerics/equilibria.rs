//! Equilibria of a nonlinear model with one or two coordinates (`analysis equilibria`,
//! rule 23 of the language): every root of the static residual f(q) = 0 in a box, the
//! eigenvalues of the linearization M q'' + C q' + K q = 0 about it, and its type.
//!
//! Only `std`, and nothing here knows what a model is: the caller builds f, its derivative
//! or Jacobian, and M, C, K at each root.
//!
//! What can be missed or blurred (the caller states it):
//! - 1-D: two roots inside one sample interval whose samples show no dip of |f| towards
//!   zero; a touching (even-multiplicity) root whose minimum of |f| is not a local minimum
//!   of the samples, or where |f| at the touching point exceeds 1e-14 max|f| (a near miss
//!   is no root, and a touching root is only as exact as f's rounding there allows); a
//!   root outside the box by more than the rounding of its ends; a root at a box end when
//!   the samples do not show the size of f (one or two steps); a sign change across a jump
//!   or a pole (it is no root); anything next to a sample where f is not finite; a function
//!   zero at every sample but not between them reads as a continuum (aliasing).
//! - 2-D: a root with a singular Jacobian (two zero curves tangent) converges only
//!   linearly, is located to ~sqrt(eps) of the box, and may fail the 1e-12 residual; a
//!   curve of equilibria is not detected as a continuum but shows up as many points (up to
//!   one per searched cell); cells with a non-finite corner are not searched.
//! - Eigenvalues: two closer than ~2.4e-7 relative that the characteristic polynomial
//!   cannot tell from a double root are reported as one double root.

use std::collections::HashMap;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// Samples per coordinate of the 1-D search (rule 23).
pub const STEPS_1D: usize = 2000;
/// Cells per coordinate of the 2-D search (rule 23).
pub const GRID_2D: usize = 200;
/// An eigenvalue's real or imaginary part, or the eigenvalue itself, at most this fraction
/// of max|lambda| counts as zero (rule 23).
pub const ZERO_EIGENVALUE_REL: f64 = 1e-9;

/// |f| at most this fraction of max|f| over the samples is indistinguishable from zero
/// (a continuum, a touching root, a root at a rounded box end).
const TINY_REL: f64 = 1e-14;
/// Roots closer than this fraction of the box are one root; roots this far outside the box
/// are inside it (the box ends are rounded: the f64 nearest pi lies below pi).
const MERGE_REL: f64 = 1e-9;
/// A 2-D Newton limit is a root when every |f_k| is at most this fraction of max|f_k| over
/// the grid.
const RESIDUAL_REL_2D: f64 = 1e-12;
/// Two 2-D limits this close (fraction of the box) are one root when f vanishes between
/// them too: Newton converges only linearly to a root with a singular Jacobian, so two
/// starts stop apart.
const SINGULAR_MERGE_REL: f64 = 1e-6;
/// Bounds that keep the sample arrays allocatable whatever the caller passes.
const MAX_STEPS_1D: usize = 1 << 22;
const MAX_GRID_2D: usize = 1000;
const MAX_NEWTON_2D: usize = 100;
const MAX_BISECTIONS: usize = 2000;
const EPS: f64 = f64::EPSILON;
/// A polynomial coefficient (a sum of products of the inputs) at most this multiple of eps
/// times the sum of the products' magnitudes is a rounded zero.
const ZERO_COEFF_SLACK: f64 = 16.0 * EPS;
/// A discriminant, or a characteristic polynomial at the midpoint of two close
/// eigenvalues, at most this multiple of eps times its rounding bound cannot tell a double
/// root from a split one; the split this admits is about sqrt(256 eps) ~ 2.4e-7 relative.
/// (QR's split of a critically damped mode, over 3000 random ones, reached 1.0 eps times
/// the bound: a margin of 256.)
const SNAP_SLACK: f64 = 256.0 * EPS;
/// Two QR eigenvalues closer than this fraction of max|lambda| are tested as a split double
/// root (a defective double eigenvalue comes out of QR split by ~sqrt(eps): up to 1.2e-7
/// relative in the same trial).
const CLUSTER_REL: f64 = 1e-6;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EquilibriumType {
    Center,
    Saddle,
    StableFocus,
    UnstableFocus,
    StableNode,
    UnstableNode,
    Degenerate,
}

impl EquilibriumType {
    pub fn word(self) -> &'static str {
        match self {
            EquilibriumType::Center => "center",
            EquilibriumType::Saddle => "saddle",
            EquilibriumType::StableFocus => "stable focus",
            EquilibriumType::UnstableFocus => "unstable focus",
            EquilibriumType::StableNode => "stable node",
            EquilibriumType::UnstableNode => "unstable node",
            EquilibriumType::Degenerate => "degenerate",
        }
    }
}

/// A root of f in the box, or a continuum of roots (an interval of a 1-D f that is zero on
/// it, e.g. the dead zone of a spring with a gap and no other force), reported by its ends.
#[derive(Debug, Clone, PartialEq)]
pub enum Root {
    Point(Vec<f64>),
    Continuum { from: Vec<f64>, to: Vec<f64> },
}

// ---------------------------------------------------------------------------------------
// One coordinate
// ---------------------------------------------------------------------------------------

/// Every root of a scalar f on the closed interval [a, b], the ends included.
///
/// - Sampling: f at `steps` equal intervals (clamped to 1..=4194304). "Tiny" below means
///   |f| <= 1e-14 max|f| over the samples, with max|f| capped at 1e6 times their 98th
///   percentile of |f| (so that the samples next to a pole do not make ordinary values
///   tiny).
/// - Sign changes: refined by a safeguarded Newton iteration with `df`, falling back to
///   bisection, to two ulps (at least 1e-18 of the box near 0); kept only if f really
///   vanishes there (not a jump, not a pole).
/// - A sample that is exactly zero is a root; so is a tiny sample at a box end, which is
///   how a box end rounded from an exact root (the f64 nearest pi lies below pi) is found.
/// - Continuum: a run of two or more consecutive tiny samples, unless the run is shaped
///   like one isolated root (strictly monotone, as x^5 near 0, or strictly down then up in
///   |f| on one side of zero, as x^6). Its ends are refined by bisection on f = 0 exactly
///   if the run holds exact zeros, else on tiny; a run reaching a box end ends there.
/// - Touching roots (no sign change): at a local minimum of |f| over the samples that is at
///   most a quarter of a neighbour, or that the parabola through it and its neighbours
///   predicts to reach at least half way to zero, the zero of `df` between the neighbours
///   is located by bisection; it is a root if f is tiny there, and if f has changed sign
///   there instead, the two roots on either side (closer than a sample interval) are
///   refined.
///
/// Sorted ascending (a continuum by its start); roots closer than 1e-9 of the box merged,
/// points within that of a continuum dropped. Nothing for a non-finite or reversed
/// interval, or if f is nowhere finite. See the module comment for what can be missed.
pub fn roots_1d(
    f: &dyn Fn(f64) -> f64,
    df: &dyn Fn(f64) -> f64,
    a: f64,
    b: f64,
    steps: usize,
) -> Vec<Root> {
    if !(a.is_finite() && b.is_finite()) || a > b {
        return Vec::new();
    }
    let width = b - a;
    if !width.is_finite() {
        return Vec::new();
    }
    if width == 0.0 {
        return if f(a) == 0.0 {
            vec![Root::Point(vec![a])]
        } else {
            Vec::new()
        };
    }
    let steps = steps.clamp(1, MAX_STEPS_1D);
    // a + width * (i / steps) rather than a + i * h: the middle of a symmetric box is then
    // exactly 0, where equilibria often sit.
    let xs: Vec<f64> = (0..=steps)
        .map(|i| {
            if i == steps {
                b
            } else {
                a + width * (i as f64 / steps as f64)
            }
        })
        .collect();
    let fs: Vec<f64> = xs.iter().map(|&x| f(x)).collect();
    if !fs.iter().any(|v| v.is_finite()) {
        return Vec::new();
    }
    let tiny = TINY_REL * residual_scale(&fs);
    let small = |v: f64| v.is_finite() && v.abs() <= tiny;
    let scan = Scan {
        f,
        df,
        tiny,
        floor: 1e-18 * width,
    };

    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut intervals: Vec<(f64, f64)> = Vec::new();
    let mut in_continuum = vec![false; steps + 1];

    let mut i = 0;
    while i <= steps {
        if !small(fs[i]) {
            i += 1;
            continue;
        }
        let start = i;
        while i < steps && small(fs[i + 1]) {
            i += 1;
        }
        let end = i;
        i += 1;
        if end == start || shaped_like_isolated_root(&fs[start..=end]) {
            continue;
        }
        for flag in &mut in_continuum[start..=end] {
            *flag = true;
        }
        // Where the run has exact zeros, the continuum is where f is exactly 0 (a gap
        // spring's force is 0 in the gap, a rounding 1e-16 next to it), found from the
        // outermost exact zero; else where |f| <= tiny, from the end of the run.
        let first_zero = (start..=end).find(|&j| fs[j] == 0.0);
        let last_zero = (start..=end).rev().find(|&j| fs[j] == 0.0);
        let exact = first_zero.is_some();
        let (first, last) = (first_zero.unwrap_or(start), last_zero.unwrap_or(end));
        let from = if start > 0 && fs[start - 1].is_finite() {
            scan.zero_boundary(xs[start - 1], xs[first], exact)
        } else {
            xs[start]
        };
        let to = if end < steps && fs[end + 1].is_finite() {
            scan.zero_boundary(xs[end + 1], xs[last], exact)
        } else {
            xs[end]
        };
        intervals.push((from, to));
    }

    for i in 0..steps {
        if in_continuum[i] && in_continuum[i + 1] {
            continue;
        }
        if let Some(p) = scan.crossing(xs[i], fs[i], xs[i + 1], fs[i + 1]) {
            points.push(p);
        }
    }

    for i in 0..=steps {
        if fs[i] == 0.0 && !in_continuum[i] {
            points.push((xs[i], 0.0));
        }
    }

    for i in 0..=steps {
        let fi = fs[i];
        if in_continuum[i] || !fi.is_finite() || fi == 0.0 {
            continue;
        }
        let s = fi.signum();
        let ui = fi.abs();
        // Neighbours on the same strict side and no nearer zero: |f| has a local minimum.
        let side = |j: usize| {
            let v = fs[j] * s;
            v.is_finite() && v > 0.0 && v >= ui
        };
        let left_ok = i == 0 || side(i - 1);
        let right_ok = i == steps || side(i + 1);
        if !(left_ok && right_ok) {
            continue;
        }
        if i == 0 || i == steps {
            // One-sided: only a sample already at zero (a rounded end) is a root.
            if ui <= tiny {
                points.push((xs[i], ui));
            }
            continue;
        }
        let ul = fs[i - 1] * s;
        let ur = fs[i + 1] * s;
        // Worth a look when the parabola through the three samples, which bottoms out at
        // ui - d1^2 / (2 d2), gets at least half way to zero (d1^2 >= ui d2), or when the
        // sample is at most a quarter of a neighbour (a sharp dip: a sample next to a
        // touching root, where the parabola misses the cubic term). Not at a shallow
        // trough such as that of sin x + 2.
        let d1 = 0.5 * (ur - ul);
        let d2 = ur - 2.0 * ui + ul;
        let parabola = d2 > 0.0 && d1 * d1 >= ui * d2;
        let dip = 4.0 * ui <= ul.max(ur);
        if ui > tiny && !(parabola || dip) {
            continue;
        }
        scan.touching(
            (xs[i - 1], fs[i - 1]),
            (xs[i], fi),
            (xs[i + 1], fs[i + 1]),
            &mut points,
        );
    }

    assemble_1d(points, intervals, MERGE_REL * width)
}

/// max|f| over the finite samples, but at most 1e6 times the 98th percentile of |f| when
/// that is not zero: the few samples next to a pole (a force ~ 1/x^2) would otherwise make
/// every value of an ordinary size read as zero. A percentile rather than the median, so
/// that a dead zone with rounding noise over most of the box keeps the scale of the rest.
fn residual_scale(fs: &[f64]) -> f64 {
    let mut mags: Vec<f64> = fs
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| v.abs())
        .collect();
    if mags.is_empty() {
        return 0.0;
    }
    let fmax = mags.iter().fold(0.0f64, |m, &v| m.max(v));
    let at = (mags.len() - 1) * 49 / 50;
    let (_, q, _) = mags.select_nth_unstable_by(at, |p, q| p.total_cmp(q));
    if *q > 0.0 {
        fmax.min(1e6 * *q)
    } else {
        fmax
    }
}

/// The functions and tolerances one scan shares.
struct Scan<'a> {
    f: &'a dyn Fn(f64) -> f64,
    df: &'a dyn Fn(f64) -> f64,
    tiny: f64,
    /// The absolute resolution near x = 0, where ulps vanish.
    floor: f64,
}

impl Scan<'_> {
    /// Resolution of a root at x: two ulps, and at least `floor` (a multiple root, which
    /// Newton approaches only linearly, is then still resolved to 1e-15 of the box).
    fn tol(&self, x: f64) -> f64 {
        (2.0 * EPS * x.abs()).max(self.floor)
    }

    /// The root between two samples of strictly opposite signs, with its |f|; None if
    /// there is no sign change or it is a jump or a pole.
    fn crossing(&self, x0: f64, f0: f64, x1: f64, f1: f64) -> Option<(f64, f64)> {
        if !(f0.is_finite() && f1.is_finite()) || f0 == 0.0 || f1 == 0.0 {
            return None;
        }
        if (f0 < 0.0) == (f1 < 0.0) {
            return None;
        }
        let (lo, flo, hi, fhi) = if x0 < x1 {
            (x0, f0, x1, f1)
        } else {
            (x1, f1, x0, f0)
        };
        let (x, fx, width) = self.safeguarded_newton(lo, flo, hi, fhi);
        let afx = fx.abs();
        if afx <= self.tiny {
            return Some((x, afx));
        }
        // f left the sign of both ends well behind (else it blows up: a pole), and its
        // value there is what its slope over the final bracket explains (else it jumps).
        if afx > 0.5 * flo.abs().min(fhi.abs()) {
            return None;
        }
        let d = (self.df)(x);
        let w = width.max(x.next_up() - x);
        let continuous = if d.is_finite() {
            afx <= 4.0 * d.abs() * w
        } else {
            afx <= 1e-6 * flo.abs().min(fhi.abs())
        };
        continuous.then_some((x, afx))
    }

    /// A root in [lo, hi] (f(lo), f(hi) of opposite signs): Newton's step where it stays in
    /// the bracket and at least halves the step before last, bisection otherwise (the
    /// safeguard of Press et al., Numerical Recipes, 3rd ed., sec. 9.4, rtsafe). Returns the
    /// evaluated point of least |f|, that |f| with sign, and the final bracket width.
    fn safeguarded_newton(
        &self,
        mut lo: f64,
        mut flo: f64,
        mut hi: f64,
        fhi: f64,
    ) -> (f64, f64, f64) {
        let mut best = if flo.abs() <= fhi.abs() {
            (lo, flo)
        } else {
            (hi, fhi)
        };
        let mut x = lo + 0.5 * (hi - lo);
        let mut step_before_last = hi - lo;
        let mut last_step = step_before_last;
        for _ in 0..200 {
            let fx = (self.f)(x);
            if !fx.is_finite() {
                break;
            }
            if fx.abs() < best.1.abs() {
                best = (x, fx);
            }
            if fx == 0.0 {
                return (x, 0.0, hi - lo);
            }
            if (fx < 0.0) == (flo < 0.0) {
                lo = x;
                flo = fx;
            } else {
                hi = x;
            }
            if hi - lo <= self.tol(x) {
                break;
            }
            let d = (self.df)(x);
            let newton = x - fx / d;
            let use_newton = d.is_finite()
                && d != 0.0
                && newton > lo
                && newton < hi
                && (fx / d).abs() <= 0.5 * step_before_last.abs();
            let next = if use_newton {
                newton
            } else {
                lo + 0.5 * (hi - lo)
            };
            if next <= lo || next >= hi {
                break;
            }
            step_before_last = last_step;
            last_step = next - x;
            let tiny_step = last_step.abs() <= self.tol(next);
            x = next;
            if tiny_step {
                let fx = (self.f)(x);
                if fx.is_finite() && fx.abs() < best.1.abs() {
                    best = (x, fx);
                }
                break;
            }
        }
        (best.0, best.1, hi - lo)
    }

    /// The end of a continuum between a sample outside it and one inside, by bisection on
    /// "f is zero" (exactly, for a run of exact zeros: the dead zone of a gap spring ends
    /// where its force stops being exactly 0; else |f| <= tiny).
    fn zero_boundary(&self, mut outside: f64, mut inside: f64, exact: bool) -> f64 {
        let zero = |v: f64| {
            if exact {
                v == 0.0
            } else {
                v.is_finite() && v.abs() <= self.tiny
            }
        };
        for _ in 0..MAX_BISECTIONS {
            let mid = outside + 0.5 * (inside - outside);
            if mid == outside || mid == inside {
                break;
            }
            if zero((self.f)(mid)) {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        inside
    }

    /// A touching root near the local minimum of |f| at sample `mid`: f' vanishes between
    /// the neighbours, and f there is zero (a touching root), or of the other sign (two
    /// roots the samples stepped over), or not zero (a near miss, no root).
    fn touching(
        &self,
        left: (f64, f64),
        mid: (f64, f64),
        right: (f64, f64),
        points: &mut Vec<(f64, f64)>,
    ) {
        let gl = (self.df)(left.0);
        let gr = (self.df)(right.0);
        let mut best = (mid.0, mid.1.abs());
        if gl.is_finite() && gr.is_finite() && gl != 0.0 && gr != 0.0 && (gl < 0.0) != (gr < 0.0) {
            let xm = bisect_sign(self.df, left.0, gl, right.0);
            let fm = (self.f)(xm);
            if fm.is_finite() {
                if fm != 0.0 && (fm < 0.0) != (mid.1 < 0.0) {
                    points.extend(self.crossing(left.0, left.1, xm, fm));
                    points.extend(self.crossing(xm, fm, right.0, right.1));
                    return;
                }
                // The stationary point of f is the better estimate of a touching root
                // whenever it is itself a zero, even if a sample happens to be smaller.
                if fm.abs() <= self.tiny || fm.abs() < best.1 {
                    best = (xm, fm.abs());
                }
            }
        }
        if best.1 <= self.tiny {
            points.push(best);
        }
    }
}

/// True when a run of near-zero samples is one isolated root rather than a continuum:
/// strictly monotone (a crossing), or strictly falling then strictly rising in |f| on one
/// side of zero (a touching root).
fn shaped_like_isolated_root(run: &[f64]) -> bool {
    let increasing = run.windows(2).all(|w| w[0] < w[1]);
    let decreasing = run.windows(2).all(|w| w[0] > w[1]);
    if increasing || decreasing {
        return true;
    }
    let positive = run.iter().all(|&v| v > 0.0);
    let negative = run.iter().all(|&v| v < 0.0);
    if !(positive || negative) {
        return false;
    }
    let mag: Vec<f64> = run.iter().map(|v| v.abs()).collect();
    let mut k = 0;
    while k + 1 < mag.len() && mag[k] > mag[k + 1] {
        k += 1;
    }
    while k + 1 < mag.len() && mag[k] < mag[k + 1] {
        k += 1;
    }
    k + 1 == mag.len()
}

/// The point where g leaves the sign of g(lo) in (lo, hi], to rounding.
fn bisect_sign(g: &dyn Fn(f64) -> f64, mut lo: f64, g_lo: f64, mut hi: f64) -> f64 {
    for _ in 0..MAX_BISECTIONS {
        let mid = lo + 0.5 * (hi - lo);
        if mid == lo || mid == hi {
            break;
        }
        let gm = g(mid);
        if gm.is_finite() && gm != 0.0 && (gm < 0.0) == (g_lo < 0.0) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// Sorts and merges what a 1-D scan found: intervals that touch merge, points within tol
/// of an interval are part of it, points within tol of each other are one (the one of
/// smaller |f| stands for them).
fn assemble_1d(mut points: Vec<(f64, f64)>, mut intervals: Vec<(f64, f64)>, tol: f64) -> Vec<Root> {
    intervals.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for (from, to) in intervals {
        match merged.last_mut() {
            Some(last) if from <= last.1 + tol => last.1 = last.1.max(to),
            _ => merged.push((from, to)),
        }
    }
    points.retain(|&(x, _)| {
        !merged
            .iter()
            .any(|&(from, to)| x >= from - tol && x <= to + tol)
    });
    points.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut clusters: Vec<((f64, f64), f64)> = Vec::new();
    for p in points {
        match clusters.last_mut() {
            Some((rep, reach)) if p.0 - *reach <= tol => {
                *reach = p.0;
                if p.1 < rep.1 {
                    *rep = p;
                }
            }
            _ => clusters.push((p, p.0)),
        }
    }
    let mut out: Vec<(f64, Root)> = clusters
        .into_iter()
        .map(|((x, _), _)| (x, Root::Point(vec![x])))
        .chain(merged.into_iter().map(|(from, to)| {
            (
                from,
                Root::Continuum {
                    from: vec![from],
                    to: vec![to],
                },
            )
        }))
        .collect();
    out.sort_by(|p, q| p.0.total_cmp(&q.0));
    out.into_iter().map(|(_, r)| r).collect()
}

// ---------------------------------------------------------------------------------------
// Two coordinates
// ---------------------------------------------------------------------------------------

/// Every root of f: R^2 -> R^2 in the closed box [lo0, hi0] x [lo1, hi1] (a root at most
/// 1e-9 of the box outside it counts as inside: rounded ends).
///
/// - Sampling: f on the corners of a `grid` x `grid` grid (clamped to 1..=1000); s_k is
///   max|f_k| over the corners, capped like the 1-D max|f| (against poles).
/// - A cell is searched when, for both components, the smallest |f_k| over its corners is
///   at most twice the spread of f_k over them (f_k changes sign in the cell, or could
///   reach zero at its rate of change across it).
/// - From the cell centre, Newton's method with a backtracking line search on
///   sum (f_k / s_k)^2, and a Levenberg-Marquardt step where the Jacobian is singular to
///   rounding; its limit is a root when every |f_k| <= 1e-12 s_k.
/// - Roots closer than 1e-9 of the box are one, and so are roots closer than 1e-6 of it
///   with f vanishing at their midpoint (a root with a singular Jacobian, which Newton
///   approaches only linearly, so that different starts stop apart).
///
/// Sorted by the first coordinate, then the second. A continuum (a curve of roots) is not
/// detected: it shows up as many points, up to one per searched cell.
pub fn roots_2d(
    f: &dyn Fn([f64; 2]) -> [f64; 2],
    jac: &dyn Fn([f64; 2]) -> [f64; 4],
    lo: [f64; 2],
    hi: [f64; 2],
    grid: usize,
) -> Vec<Root> {
    if !lo.iter().chain(hi.iter()).all(|v| v.is_finite()) || lo[0] > hi[0] || lo[1] > hi[1] {
        return Vec::new();
    }
    let w = [hi[0] - lo[0], hi[1] - lo[1]];
    if !(w[0].is_finite() && w[1].is_finite()) {
        return Vec::new();
    }
    let size = w[0].max(w[1]);
    if size == 0.0 {
        return if f(lo) == [0.0, 0.0] {
            vec![Root::Point(lo.to_vec())]
        } else {
            Vec::new()
        };
    }
    let n = grid.clamp(1, MAX_GRID_2D);
    let coord = |k: usize, i: usize| {
        if i == n {
            hi[k]
        } else {
            lo[k] + w[k] * (i as f64 / n as f64)
        }
    };
    let stride = n + 1;
    let mut values = Vec::with_capacity(stride * stride);
    for i in 0..=n {
        for j in 0..=n {
            values.push(f([coord(0, i), coord(1, j)]));
        }
    }
    let finite = |v: &[f64; 2]| v[0].is_finite() && v[1].is_finite();
    if !values.iter().any(finite) {
        return Vec::new();
    }
    let scale = [0, 1].map(|k| {
        let component: Vec<f64> = values.iter().map(|v| v[k]).collect();
        residual_scale(&component).max(f64::MIN_POSITIVE)
    });
    let margin = MERGE_REL * size;
    let inside = |x: [f64; 2]| (0..2).all(|k| x[k] >= lo[k] - margin && x[k] <= hi[k] + margin);
    let solver = Newton2 {
        f,
        jac,
        scale,
        lo,
        hi,
        size,
    };

    let mut found: Vec<([f64; 2], f64)> = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let corners = [
                values[i * stride + j],
                values[(i + 1) * stride + j],
                values[i * stride + j + 1],
                values[(i + 1) * stride + j + 1],
            ];
            if !corners.iter().all(finite) {
                continue;
            }
            let may_vanish = |k: usize| {
                let mn = corners.iter().fold(f64::INFINITY, |m, v| m.min(v[k]));
                let mx = corners.iter().fold(f64::NEG_INFINITY, |m, v| m.max(v[k]));
                let amin = corners.iter().fold(f64::INFINITY, |m, v| m.min(v[k].abs()));
                amin <= 2.0 * (mx - mn)
            };
            if !(may_vanish(0) && may_vanish(1)) {
                continue;
            }
            let (x0, x1) = (coord(0, i), coord(0, i + 1));
            let (y0, y1) = (coord(1, j), coord(1, j + 1));
            let start = [x0 + 0.5 * (x1 - x0), y0 + 0.5 * (y1 - y0)];
            if let Some((x, res)) = solver.solve(start) {
                if res <= RESIDUAL_REL_2D && inside(x) {
                    found.push((x, res));
                }
            }
        }
    }

    found.sort_by(|p, q| p.1.total_cmp(&q.1));
    let tol = MERGE_REL * size;
    let wide = SINGULAR_MERGE_REL * size;
    // Roots kept so far, bucketed by cells of side `wide`: a curve of roots can give one
    // per grid cell (40000), and comparing each with all would be quadratic.
    let bucket = |x: [f64; 2]| {
        (
            ((x[0] - lo[0]) / wide).floor() as i64,
            ((x[1] - lo[1]) / wide).floor() as i64,
        )
    };
    let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut unique: Vec<[f64; 2]> = Vec::new();
    for (x, _) in found {
        let (bx, by) = bucket(x);
        // Saturating: a box of subnormal size makes the quotient infinite.
        let same = (bx.saturating_sub(1)..=bx.saturating_add(1))
            .flat_map(|i| (by.saturating_sub(1)..=by.saturating_add(1)).map(move |j| (i, j)))
            .filter_map(|key| buckets.get(&key))
            .flatten()
            .any(|&n| {
                let u = unique[n];
                let d = (x[0] - u[0]).abs().max((x[1] - u[1]).abs());
                d <= tol
                    || (d <= wide
                        && solver
                            .residual(&f([u[0] + 0.5 * (x[0] - u[0]), u[1] + 0.5 * (x[1] - u[1])]))
                            <= RESIDUAL_REL_2D)
            });
        if !same {
            buckets.entry((bx, by)).or_default().push(unique.len());
            unique.push(x);
        }
    }
    unique.sort_by(|p, q| p[0].total_cmp(&q[0]).then(p[1].total_cmp(&q[1])));
    unique
        .into_iter()
        .map(|x| Root::Point(x.to_vec()))
        .collect()
}

/// Newton's method for f: R^2 -> R^2 with the scales of the grid.
struct Newton2<'a> {
    f: &'a dyn Fn([f64; 2]) -> [f64; 2],
    jac: &'a dyn Fn([f64; 2]) -> [f64; 4],
    scale: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    size: f64,
}

impl Newton2<'_> {
    fn merit(&self, v: &[f64; 2]) -> f64 {
        (v[0] / self.scale[0]).powi(2) + (v[1] / self.scale[1]).powi(2)
    }

    fn residual(&self, v: &[f64; 2]) -> f64 {
        let r = (v[0] / self.scale[0])
            .abs()
            .max((v[1] / self.scale[1]).abs());
        if r.is_nan() {
            f64::INFINITY
        } else {
            r
        }
    }

    /// The limit of damped Newton from `start` and its scaled residual; None if it leaves
    /// the neighbourhood of the box or meets a non-finite value.
    fn solve(&self, start: [f64; 2]) -> Option<([f64; 2], f64)> {
        let mut x = start;
        let mut fx = (self.f)(x);
        if !(fx[0].is_finite() && fx[1].is_finite()) {
            return None;
        }
        let mut phi = self.merit(&fx);
        for _ in 0..MAX_NEWTON_2D {
            if phi == 0.0 {
                break;
            }
            let j = (self.jac)(x);
            if !j.iter().all(|v| v.is_finite()) {
                return None;
            }
            let d = self.direction(&j, &fx)?;
            // Backtracking on the merit function (Nocedal & Wright, Numerical Optimization,
            // 2nd ed., Alg. 3.1, sufficient-decrease constant 1e-4).
            let mut t = 1.0;
            let mut next = None;
            for _ in 0..40 {
                let xn = [x[0] + t * d[0], x[1] + t * d[1]];
                let fxn = (self.f)(xn);
                if fxn[0].is_finite() && fxn[1].is_finite() {
                    let pn = self.merit(&fxn);
                    if pn <= (1.0 - 1e-4 * t) * phi {
                        next = Some((xn, fxn, pn));
                        break;
                    }
                }
                t *= 0.5;
            }
            let Some((xn, fxn, pn)) = next else {
                break;
            };
            let moved = (xn[0] - x[0]).abs().max((xn[1] - x[1]).abs());
            x = xn;
            fx = fxn;
            phi = pn;
            let far =
                (0..2).any(|k| x[k] < self.lo[k] - self.size || x[k] > self.hi[k] + self.size);
            if far {
                return None;
            }
            let resolution = (1e-15 * self.size).max(4.0 * EPS * x[0].abs().max(x[1].abs()));
            if moved <= resolution {
                break;
            }
        }
        Some((x, self.residual(&fx)))
    }

    /// The Newton step -J^-1 f by Cramer's rule, or where J is singular to rounding the
    /// Levenberg-Marquardt step (A^T A + mu I) d = -A^T r on the scaled rows
    /// (Nocedal & Wright, ch. 10), which still descends.
    fn direction(&self, j: &[f64; 4], fx: &[f64; 2]) -> Option<[f64; 2]> {
        let det = det2(j[0], j[1], j[2], j[3]);
        let det_scale = (j[0] * j[3]).abs() + (j[1] * j[2]).abs();
        if det.is_finite() && det != 0.0 && det.abs() > 1e-13 * det_scale {
            let d0 = -(j[3] * fx[0] - j[1] * fx[1]) / det;
            let d1 = -(j[0] * fx[1] - j[2] * fx[0]) / det;
            if d0.is_finite() && d1.is_finite() {
                return Some([d0, d1]);
            }
        }
        let (s0, s1) = (self.scale[0], self.scale[1]);
        let a = [j[0] / s0, j[1] / s0, j[2] / s1, j[3] / s1];
        let r = [fx[0] / s0, fx[1] / s1];
        let g = [a[0] * r[0] + a[2] * r[1], a[1] * r[0] + a[3] * r[1]];
        let n00 = a[0] * a[0] + a[2] * a[2];
        let n01 = a[0] * a[1] + a[2] * a[3];
        let n11 = a[1] * a[1] + a[3] * a[3];
        let trace = n00 + n11;
        if !(trace.is_finite() && trace > 0.0) {
            return None;
        }
        let mu = 1e-10 * trace;
        let (p00, p11) = (n00 + mu, n11 + mu);
        let det = p00 * p11 - n01 * n01;
        if !(det.is_finite() && det > 0.0) {
            return None;
        }
        let d = [
            -(p11 * g[0] - n01 * g[1]) / det,
            -(p00 * g[1] - n01 * g[0]) / det,
        ];
        (d[0].is_finite() && d[1].is_finite()).then_some(d)
    }
}

// ---------------------------------------------------------------------------------------
// Eigenvalues of the linearization
// ---------------------------------------------------------------------------------------

/// Eigenvalues (re, im), in 1/s, of the linearization M q'' + C q' + K q = 0 (n = 1 or 2;
/// M, C, K row-major n x n; M invertible): the eigenvalues of the state matrix
/// [[0, I], [-M^-1 K, -M^-1 C]], i.e. the roots of det(lambda^2 M + lambda C + K), sorted by
/// descending real part, then descending imaginary part; a real or imaginary part with
/// |.| <= 1e-9 max|lambda| is set to exactly 0.
///
/// n = 1: the quadratic formula in its cancellation-free form with Kahan's discriminant.
/// n = 2 undamped (C = 0 exactly): lambda^2 = s with s the roots of det(s M + K), so a
/// conservative system's imaginary eigenvalues have real part exactly 0. n = 2 damped:
/// balancing, Hessenberg reduction and Francis double-shift QR on the 4 x 4 state matrix,
/// each simple eigenvalue then polished by Newton on det(lambda^2 M + lambda C + K).
/// In both: a zero eigenvalue's multiplicity is the number of trailing coefficients of
/// det(lambda^2 M + lambda C + K) that vanish to rounding (det K, ...), and those
/// eigenvalues are set exactly 0; a double root that rounding split (a discriminant, or
/// the polynomial at the midpoint of two eigenvalues closer than 1e-6 max|lambda|, within
/// rounding of zero; a split up to ~2.4e-7 relative) is reported as a double root, refined as
/// the root of the derivative of the polynomial: a critically damped mode is a node.
///
/// Err on n other than 1 or 2, wrong lengths, non-finite input, or M singular to rounding.
pub fn linearization_eigenvalues(
    n: usize,
    m: &[f64],
    c: &[f64],
    k: &[f64],
) -> Result<Vec<(f64, f64)>, String> {
    if n != 1 && n != 2 {
        return Err(format!(
            "equilibria: linearization of {n} coordinates (only 1 or 2)"
        ));
    }
    for (name, v) in [("mass", m), ("damping", c), ("stiffness", k)] {
        if v.len() != n * n {
            return Err(format!(
                "equilibria: {name} matrix has {} entries, {} expected",
                v.len(),
                n * n
            ));
        }
        if !v.iter().all(|x| x.is_finite()) {
            return Err(format!("equilibria: {name} matrix is not finite"));
        }
    }
    let eig = if n == 1 {
        if m[0] == 0.0 {
            return Err("equilibria: the mass is zero".to_string());
        }
        let r = quadratic_roots([m[0], c[0], k[0]], [m[0].abs(), c[0].abs(), k[0].abs()]);
        r.to_vec()
    } else {
        two_dof_eigenvalues(m, c, k)?
    };
    finish_eigenvalues(eig)
}

/// The type by rule 23, from eigenvalues as `linearization_eigenvalues` returns them (it
/// applies the 1e-9 zero test itself, so unrounded eigenvalues classify the same).
///
/// A zero eigenvalue (|lambda| <= 1e-9 max|lambda|, or all zero), or no eigenvalues, or a
/// non-finite one: degenerate. Real parts of both signs: saddle. All real parts zero:
/// center. All negative: stable focus if any eigenvalue is complex, else stable node; all
/// positive likewise unstable. The case the rule leaves open, some real parts zero and the
/// rest of one sign (a mode without damping beside a damped one), is not hyperbolic, so
/// the linearization does not decide it: degenerate.
pub fn classify(eigenvalues: &[(f64, f64)]) -> EquilibriumType {
    if eigenvalues.is_empty()
        || !eigenvalues
            .iter()
            .all(|(re, im)| re.is_finite() && im.is_finite())
    {
        return EquilibriumType::Degenerate;
    }
    let smax = eigenvalues
        .iter()
        .fold(0.0f64, |s, (re, im)| s.max(re.hypot(*im)));
    if smax == 0.0 {
        return EquilibriumType::Degenerate;
    }
    let thr = ZERO_EIGENVALUE_REL * smax;
    if eigenvalues.iter().any(|(re, im)| re.hypot(*im) <= thr) {
        return EquilibriumType::Degenerate;
    }
    let positive = eigenvalues.iter().any(|(re, _)| *re > thr);
    let negative = eigenvalues.iter().any(|(re, _)| *re < -thr);
    let zero = eigenvalues.iter().any(|(re, _)| re.abs() <= thr);
    let complex = eigenvalues.iter().any(|(_, im)| im.abs() > thr);
    match (positive, negative, zero) {
        (true, true, _) => EquilibriumType::Saddle,
        (false, false, _) => EquilibriumType::Center,
        (false, true, false) if complex => EquilibriumType::StableFocus,
        (false, true, false) => EquilibriumType::StableNode,
        (true, false, false) if complex => EquilibriumType::UnstableFocus,
        (true, false, false) => EquilibriumType::UnstableNode,
        _ => EquilibriumType::Degenerate,
    }
}

/// Zeroes the parts the rule counts as zero, and sorts.
fn finish_eigenvalues(eig: Vec<Cx>) -> Result<Vec<(f64, f64)>, String> {
    if !eig.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
        return Err("equilibria: the eigenvalues overflowed".to_string());
    }
    let smax = eig.iter().fold(0.0f64, |s, z| s.max(z.abs()));
    let thr = ZERO_EIGENVALUE_REL * smax;
    // + 0.0 turns -0.0 into 0.0, so that a printed zero has no sign.
    let clean = |v: f64| if v.abs() <= thr { 0.0 } else { v + 0.0 };
    let mut out: Vec<(f64, f64)> = eig.iter().map(|z| (clean(z.re), clean(z.im))).collect();
    out.sort_by(|p, q| q.0.total_cmp(&p.0).then(q.1.total_cmp(&p.1)));
    Ok(out)
}

/// The roots of a2 x^2 + a1 x + a0 (a2 != 0), given the magnitude bounds of the
/// coefficients (their value if exact, the sum of the magnitudes of the products they
/// were summed from otherwise). The discriminant (a1/2)^2 - a2 a0 is Kahan's, exact to
/// rounding even when it cancels (W. Kahan, "On the cost of floating-point computation
/// without extra-precise arithmetic", 2004); one root is q / a2 and the other a0 / q with
/// q = -(a1/2 + sign(a1/2) sqrt(disc)), free of cancellation (Numerical Recipes, 3rd ed.,
/// sec. 5.6). A discriminant within rounding of zero is zero: a double root.
fn quadratic_roots(coef: [f64; 3], bound: [f64; 3]) -> [Cx; 2] {
    // Exact power-of-two scalings keep the squares from overflowing: x = sigma y with
    // sigma ~ the size of the roots makes the coefficients of y comparable, then all three
    // are scaled near 1 (m = 1e-300, k = 1e300 still gives +-1e300 i).
    let pow2 = |e: f64| 2f64.powi(e.round().clamp(-1022.0, 1023.0) as i32);
    let [a0, b0, c0] = coef;
    let sigma = if a0 != 0.0 && c0 != 0.0 {
        pow2(0.5 * (c0.abs().log2() - a0.abs().log2()))
    } else if a0 != 0.0 && b0 != 0.0 {
        pow2(b0.abs().log2() - a0.abs().log2())
    } else {
        1.0
    };
    let coef = [a0 * sigma * sigma, b0 * sigma, c0];
    let bound = [bound[0] * sigma * sigma, bound[1] * sigma, bound[2]];
    let roots = scaled_quadratic_roots(coef, bound);
    roots.map(|r| r.scale(sigma))
}

fn scaled_quadratic_roots(coef: [f64; 3], bound: [f64; 3]) -> [Cx; 2] {
    let big = coef.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let scale = if big > 0.0 && big.is_finite() {
        2f64.powi(-(big.log2().floor() as i32))
    } else {
        1.0
    };
    let [a, b, c] = coef.map(|v| v * scale);
    let [ba, bb, bc] = bound.map(|v| v * scale);
    let h = 0.5 * b;
    let w = a * c;
    let mut disc = h.mul_add(h, -w) - a.mul_add(c, -w);
    if disc.abs() <= SNAP_SLACK * (0.25 * bb * bb + ba * bc) {
        disc = 0.0;
    }
    if disc == 0.0 {
        // Both roots from one expression, so that a double root is two equal numbers.
        let r = Cx::real(-h / a);
        [r, r]
    } else if disc > 0.0 {
        let q = -(h + disc.sqrt().copysign(h));
        [Cx::real(q / a), Cx::real(c / q)]
    } else {
        let re = -h / a;
        let im = (-disc).sqrt() / a.abs();
        [Cx::new(re, im), Cx::new(re, -im)]
    }
}

/// a d - b c with one rounding, by Kahan's fused-multiply-add trick (analysed by
/// Jeannerod, Louvet and Muller, Math. Comp. 82 (2013)): det K = 0 comes out 0.
fn det2(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = b * c;
    let e = (-b).mul_add(c, w);
    a.mul_add(d, -w) + e
}

/// A sum of signed products and the sum of their magnitudes (its rounding bound).
fn products(terms: &[(f64, f64, f64)]) -> (f64, f64) {
    terms.iter().fold((0.0, 0.0), |(s, b), &(sign, x, y)| {
        (s + sign * x * y, b + (x * y).abs())
    })
}

fn two_dof_eigenvalues(m: &[f64], c: &[f64], k: &[f64]) -> Result<Vec<Cx>, String> {
    let (m00, m01, m10, m11) = (m[0], m[1], m[2], m[3]);
    let (c00, c01, c10, c11) = (c[0], c[1], c[2], c[3]);
    let (k00, k01, k10, k11) = (k[0], k[1], k[2], k[3]);
    // det(lambda^2 M + lambda C + K) = sum a_i lambda^i, expanded by hand.
    let det_m = det2(m00, m01, m10, m11);
    let b4 = (m00 * m11).abs() + (m01 * m10).abs();
    if det_m == 0.0 || det_m.abs() <= ZERO_COEFF_SLACK * b4 || !det_m.is_finite() {
        return Err("equilibria: the mass matrix is singular".to_string());
    }
    let (a3, b3) = products(&[
        (1.0, m00, c11),
        (1.0, c00, m11),
        (-1.0, m01, c10),
        (-1.0, c01, m10),
    ]);
    let (a2, b2) = products(&[
        (1.0, m00, k11),
        (1.0, c00, c11),
        (1.0, k00, m11),
        (-1.0, m01, k10),
        (-1.0, c01, c10),
        (-1.0, k01, m10),
    ]);
    let (a1, b1) = products(&[
        (1.0, c00, k11),
        (1.0, k00, c11),
        (-1.0, c01, k10),
        (-1.0, k01, c10),
    ]);
    let a0 = det2(k00, k01, k10, k11);
    let b0 = (k00 * k11).abs() + (k01 * k10).abs();
    let mut coef = [a0, a1, a2, a3, det_m];
    let bound = [b0, b1, b2, b3, b4];
    let zeros = coef[..4]
        .iter()
        .zip(&bound)
        .take_while(|(a, b)| a.abs() <= ZERO_COEFF_SLACK * **b)
        .count();
    for a in &mut coef[..zeros] {
        *a = 0.0;
    }

    if c.iter().all(|&v| v == 0.0) {
        // det(s M + K) = a4 s^2 + a2 s + a0 with s = lambda^2.
        let s = quadratic_roots([coef[4], coef[2], coef[0]], [b4, b2, b0]);
        let mut out = Vec::with_capacity(4);
        for si in s {
            let r = si.sqrt();
            out.push(r);
            out.push(-r);
        }
        return Ok(out);
    }

    let inv = [m11 / det_m, -m01 / det_m, -m10 / det_m, m00 / det_m];
    let mul = |x: &[f64]| {
        [
            inv[0] * x[0] + inv[1] * x[2],
            inv[0] * x[1] + inv[1] * x[3],
            inv[2] * x[0] + inv[3] * x[2],
            inv[2] * x[1] + inv[3] * x[3],
        ]
    };
    let mk = mul(k);
    let mc = mul(c);
    #[rustfmt::skip]
    let mut a = vec![
        0.0, 0.0, 1.0, 0.0,
        0.0, 0.0, 0.0, 1.0,
        -mk[0], -mk[1], -mc[0], -mc[1],
        -mk[2], -mk[3], -mc[2], -mc[3],
    ];
    if !a.iter().all(|v| v.is_finite()) {
        return Err("equilibria: M^-1 K or M^-1 C overflowed".to_string());
    }
    let mut eig = real_eigenvalues(&mut a, 4)?;

    // The zeros the polynomial has exactly are exact; QR leaves a defective double zero
    // (no stiffness and no damping along one direction) split by sqrt(eps).
    let mut fixed = [false; 4];
    if zeros > 0 {
        let mut order: Vec<usize> = (0..eig.len()).collect();
        order.sort_by(|&i, &j| eig[i].abs().total_cmp(&eig[j].abs()));
        for &i in order.iter().take(zeros) {
            eig[i] = Cx::ZERO;
            fixed[i] = true;
        }
    }
    snap_double_roots(&mut eig, &coef, &bound, &mut fixed);
    polish(&mut eig, &coef, &fixed);
    Ok(eig)
}

/// Newton steps on det(lambda^2 M + lambda C + K) for each simple eigenvalue, kept while
/// they reduce |P| and stay well inside the gap to the nearest other eigenvalue: QR's
/// error is eps ||A|| times the eigenvalue's condition, which two close eigenvalues of the
/// non-normal state matrix raise (1.4e-13 for two 2.6e-3 apart, 8e-15 once polished).
/// A real polynomial keeps a real iterate real and a conjugate pair conjugate.
fn polish(eig: &mut [Cx], coef: &[f64; 5], fixed: &[bool; 4]) {
    let deriv = [coef[1], 2.0 * coef[2], 3.0 * coef[3], 4.0 * coef[4]];
    for i in 0..eig.len() {
        if fixed[i] {
            continue;
        }
        let gap = (0..eig.len())
            .filter(|&j| j != i)
            .map(|j| (eig[j] - eig[i]).abs())
            .fold(f64::INFINITY, f64::min);
        let start = eig[i];
        let mut z = start;
        let mut p = horner(coef, z);
        for _ in 0..3 {
            let dp = horner(&deriv, z);
            if dp == Cx::ZERO {
                break;
            }
            let zn = z - p / dp;
            let pn = horner(coef, zn);
            let ok = zn.re.is_finite()
                && zn.im.is_finite()
                && (zn - start).abs() <= 0.1 * gap
                && pn.abs() < p.abs();
            if !ok {
                break;
            }
            z = zn;
            p = pn;
        }
        eig[i] = z;
    }
}

/// Replaces each pair of close eigenvalues that the characteristic polynomial cannot tell
/// from a double root by that double root (the root of P' near their midpoint). QR finds a
/// semisimple double eigenvalue to rounding but splits a defective one (a critically damped
/// mode) by ~sqrt(eps), often into a complex pair that would read as a focus.
fn snap_double_roots(eig: &mut [Cx], coef: &[f64; 5], bound: &[f64; 5], fixed: &mut [bool; 4]) {
    let smax = eig.iter().fold(0.0f64, |s, z| s.max(z.abs()));
    if smax == 0.0 {
        return;
    }
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..eig.len() {
        for j in i + 1..eig.len() {
            if eig[i] == Cx::ZERO || eig[j] == Cx::ZERO {
                continue;
            }
            let d = (eig[i] - eig[j]).abs();
            if d <= CLUSTER_REL * smax {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|p, q| p.0.total_cmp(&q.0));
    let deriv = [coef[1], 2.0 * coef[2], 3.0 * coef[3], 4.0 * coef[4]];
    let deriv2 = [2.0 * coef[2], 6.0 * coef[3], 12.0 * coef[4]];
    let mut used = vec![false; eig.len()];
    for (d, i, j) in pairs {
        if used[i] || used[j] {
            continue;
        }
        let mut z = (eig[i] + eig[j]).scale(0.5);
        // A conjugate pair's midpoint is real; keep it exactly real so Newton stays real.
        if eig[i].im == -eig[j].im {
            z.im = 0.0;
        }
        let p = horner(coef, z).abs();
        let rounding = horner_abs(bound, z.abs());
        if p > SNAP_SLACK * rounding {
            continue;
        }
        let start = z;
        let mut dp = horner(&deriv, z);
        for _ in 0..30 {
            let ddp = horner(&deriv2, z);
            if ddp == Cx::ZERO {
                break;
            }
            let step = dp / ddp;
            let zn = z - step;
            let dpn = horner(&deriv, zn);
            if !(zn.re.is_finite() && zn.im.is_finite())
                || (zn - start).abs() > d
                || dpn.abs() >= dp.abs()
            {
                break;
            }
            z = zn;
            dp = dpn;
            if step.abs() <= 2.0 * EPS * z.abs() {
                break;
            }
        }
        eig[i] = z;
        eig[j] = z;
        used[i] = true;
        used[j] = true;
        fixed[i] = true;
        fixed[j] = true;
    }
}

/// sum coef[i] z^i by Horner's rule.
fn horner(coef: &[f64], z: Cx) -> Cx {
    coef.iter()
        .rev()
        .fold(Cx::ZERO, |acc, &a| acc * z + Cx::real(a))
}

/// sum bound[i] r^i: the scale of the rounding of the polynomial at |z| = r.
fn horner_abs(bound: &[f64], r: f64) -> f64 {
    bound.iter().rev().fold(0.0, |acc, &b| acc * r + b)
}

/// All eigenvalues of a small real n x n matrix (row-major, overwritten): balancing,
/// Householder reduction to Hessenberg form, Francis double-shift QR.
fn real_eigenvalues(a: &mut [f64], n: usize) -> Result<Vec<Cx>, String> {
    balance(a, n);
    hessenberg(a, n);
    hessenberg_eigenvalues(a, n)
}

/// Diagonal similarity by powers of two that evens out row and column norms (Parlett and
/// Reinsch, Numer. Math. 13 (1969); the scaling step of LAPACK's dgebal). The state matrix
/// of a stiff model has entries ~omega^2 beside ones; QR's error is eps times the norm, so
/// unbalanced it would be eps omega relative to the eigenvalues ~omega.
fn balance(a: &mut [f64], n: usize) {
    const RADIX: f64 = 2.0;
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in (0..n).filter(|&j| j != i) {
                c += a[j * n + i].abs();
                r += a[i * n + j].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g && f < 1e150 {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c >= g && f > 1e-150 {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 0..n {
                    a[i * n + j] /= f;
                    a[j * n + i] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
}

/// Reduction to upper Hessenberg form by Householder reflections (Golub and Van Loan,
/// Matrix Computations, 4th ed., Alg. 7.4.2); only the eigenvalues are wanted, so the
/// reflections are not accumulated.
fn hessenberg(a: &mut [f64], n: usize) {
    for k in 0..n.saturating_sub(2) {
        let big = (k + 1..n).fold(0.0f64, |m, i| m.max(a[i * n + k].abs()));
        if big == 0.0 {
            continue;
        }
        let mut v = vec![0.0; n];
        for i in k + 1..n {
            v[i] = a[i * n + k] / big;
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let alpha = if v[k + 1] >= 0.0 { -norm } else { norm };
        v[k + 1] -= alpha;
        let vtv: f64 = v.iter().map(|x| x * x).sum();
        if vtv == 0.0 {
            continue;
        }
        let beta = 2.0 / vtv;
        for j in k..n {
            let p = beta * (k + 1..n).map(|i| v[i] * a[i * n + j]).sum::<f64>();
            for i in k + 1..n {
                a[i * n + j] -= p * v[i];
            }
        }
        for i in 0..n {
            let p = beta * (k + 1..n).map(|j| a[i * n + j] * v[j]).sum::<f64>();
            for j in k + 1..n {
                a[i * n + j] -= p * v[j];
            }
        }
        a[(k + 1) * n + k] = alpha * big;
        for i in k + 2..n {
            a[i * n + k] = 0.0;
        }
    }
}

/// The eigenvalues of an upper Hessenberg matrix (overwritten) by Francis double-shift QR
/// steps with deflation at negligible subdiagonals (Golub and Van Loan, Alg. 7.5.1-7.5.2),
/// and an exceptional shift every tenth step of one window to break cycles (the ad hoc
/// shift of LAPACK's dlahqr).
fn hessenberg_eigenvalues(h: &mut [f64], n: usize) -> Result<Vec<Cx>, String> {
    let norm = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut out = Vec::with_capacity(n);
    let mut end = n;
    let mut its = 0;
    while end > 0 {
        let m = end - 1;
        let mut l = m;
        while l > 0 {
            let s = h[(l - 1) * n + l - 1].abs() + h[l * n + l].abs();
            let s = if s == 0.0 { norm } else { s };
            if h[l * n + l - 1].abs() <= EPS * s {
                h[l * n + l - 1] = 0.0;
                break;
            }
            l -= 1;
        }
        if l == m {
            out.push(Cx::real(h[m * n + m]));
            end -= 1;
            its = 0;
            continue;
        }
        if l + 1 == m {
            let pair = eigenvalues_2x2(
                h[(m - 1) * n + m - 1],
                h[(m - 1) * n + m],
                h[m * n + m - 1],
                h[m * n + m],
            );
            out.extend(pair);
            end -= 2;
            its = 0;
            continue;
        }
        its += 1;
        if its > 100 {
            return Err("equilibria: the eigenvalue iteration did not converge".to_string());
        }
        francis_step(h, n, l, m, its);
    }
    Ok(out)
}

/// One implicit double-shift step on the window l..=m (at least 3 x 3) of a Hessenberg h.
fn francis_step(h: &mut [f64], n: usize, l: usize, m: usize, its: usize) {
    let at = |r: usize, c: usize| r * n + c;
    let (s, t) = if its.is_multiple_of(10) {
        let e = h[at(m, m - 1)].abs() + h[at(m - 1, m - 2)].abs();
        let d = h[at(m, m)] + 0.75 * e;
        (2.0 * d, d * d + 0.4375 * e * e)
    } else {
        let (p, q) = (h[at(m - 1, m - 1)], h[at(m, m)]);
        (p + q, p * q - h[at(m - 1, m)] * h[at(m, m - 1)])
    };
    // The first column of (H - s1 I)(H - s2 I), s1 + s2 = s, s1 s2 = t.
    let h00 = h[at(l, l)];
    let h10 = h[at(l + 1, l)];
    let mut x = h00 * h00 + h[at(l, l + 1)] * h10 - s * h00 + t;
    let mut y = h10 * (h00 + h[at(l + 1, l + 1)] - s);
    let mut z = h10 * h[at(l + 2, l + 1)];
    for k in l..=m - 2 {
        if let Some((v, beta)) = reflector(&[x, y, z]) {
            let first = if k > l { k - 1 } else { l };
            for j in first..=m {
                let p =
                    beta * (v[0] * h[at(k, j)] + v[1] * h[at(k + 1, j)] + v[2] * h[at(k + 2, j)]);
                h[at(k, j)] -= p * v[0];
                h[at(k + 1, j)] -= p * v[1];
                h[at(k + 2, j)] -= p * v[2];
            }
            if k > l {
                h[at(k + 1, k - 1)] = 0.0;
                h[at(k + 2, k - 1)] = 0.0;
            }
            for i in l..=(k + 3).min(m) {
                let p =
                    beta * (h[at(i, k)] * v[0] + h[at(i, k + 1)] * v[1] + h[at(i, k + 2)] * v[2]);
                h[at(i, k)] -= p * v[0];
                h[at(i, k + 1)] -= p * v[1];
                h[at(i, k + 2)] -= p * v[2];
            }
        }
        x = h[at(k + 1, k)];
        y = h[at(k + 2, k)];
        if k + 3 <= m {
            z = h[at(k + 3, k)];
        }
    }
    if let Some((v, beta)) = reflector(&[x, y]) {
        for j in m - 2..=m {
            let p = beta * (v[0] * h[at(m - 1, j)] + v[1] * h[at(m, j)]);
            h[at(m - 1, j)] -= p * v[0];
            h[at(m, j)] -= p * v[1];
        }
        h[at(m, m - 2)] = 0.0;
        for i in l..=m {
            let p = beta * (h[at(i, m - 1)] * v[0] + h[at(i, m)] * v[1]);
            h[at(i, m - 1)] -= p * v[0];
            h[at(i, m)] -= p * v[1];
        }
    }
}

/// The Householder vector v and beta = 2 / v^T v with (I - beta v v^T) x = (alpha, 0, ...);
/// None for x = 0. x is scaled first (the reflection does not depend on its length).
fn reflector<const N: usize>(x: &[f64; N]) -> Option<([f64; N], f64)> {
    let big = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if big == 0.0 || !big.is_finite() {
        return None;
    }
    let mut v = x.map(|e| e / big);
    let norm = v.iter().map(|e| e * e).sum::<f64>().sqrt();
    v[0] -= if v[0] >= 0.0 { -norm } else { norm };
    let vtv: f64 = v.iter().map(|e| e * e).sum();
    (vtv > 0.0).then(|| (v, 2.0 / vtv))
}

/// The eigenvalues of [[a, b], [c, d]], a real pair without cancellation or a conjugate pair.
fn eigenvalues_2x2(a: f64, b: f64, c: f64, d: f64) -> [Cx; 2] {
    let p = 0.5 * (a - d);
    let bc = b * c;
    let disc = p * p + bc;
    if disc >= 0.0 {
        let zq = p + disc.sqrt().copysign(p);
        if zq == 0.0 {
            return [Cx::real(d), Cx::real(d)];
        }
        [Cx::real(d + zq), Cx::real(d - bc / zq)]
    } else {
        let re = d + p;
        let im = (-disc).sqrt();
        [Cx::new(re, im), Cx::new(re, -im)]
    }
}

/// The few complex operations the eigenvalue code needs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Cx {
    re: f64,
    im: f64,
}

impl Cx {
    const ZERO: Cx = Cx { re: 0.0, im: 0.0 };

    fn new(re: f64, im: f64) -> Cx {
        Cx { re, im }
    }

    fn real(re: f64) -> Cx {
        Cx { re, im: 0.0 }
    }

    fn abs(self) -> f64 {
        self.re.hypot(self.im)
    }

    fn scale(self, s: f64) -> Cx {
        Cx::new(self.re * s, self.im * s)
    }

    /// The principal square root without cancellation (Numerical Recipes, 3rd ed.,
    /// sec. 5.5); a negative real number gets real part exactly 0.
    fn sqrt(self) -> Cx {
        if self.im == 0.0 {
            return if self.re >= 0.0 {
                Cx::real(self.re.sqrt())
            } else {
                Cx::new(0.0, (-self.re).sqrt())
            };
        }
        let t = (0.5 * (self.re.abs() + self.abs())).sqrt();
        if self.re >= 0.0 {
            Cx::new(t, self.im / (2.0 * t))
        } else {
            Cx::new(self.im.abs() / (2.0 * t), t.copysign(self.im))
        }
    }
}

impl Add for Cx {
    type Output = Cx;
    fn add(self, o: Cx) -> Cx {
        Cx::new(self.re + o.re, self.im + o.im)
    }
}

impl Sub for Cx {
    type Output = Cx;
    fn sub(self, o: Cx) -> Cx {
        Cx::new(self.re - o.re, self.im - o.im)
    }
}

impl Neg for Cx {
    type Output = Cx;
    fn neg(self) -> Cx {
        Cx::new(-self.re, -self.im)
    }
}

impl Mul for Cx {
    type Output = Cx;
    fn mul(self, o: Cx) -> Cx {
        Cx::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
}

impl Div for Cx {
    type Output = Cx;
    /// Smith's algorithm (Comm. ACM 5 (1962)), which avoids overflow in |o|^2.
    fn div(self, o: Cx) -> Cx {
        if o.re.abs() >= o.im.abs() {
            let r = o.im / o.re;
            let d = o.re + o.im * r;
            Cx::new((self.re + self.im * r) / d, (self.im - self.re * r) / d)
        } else {
            let r = o.re / o.im;
            let d = o.re * r + o.im;
            Cx::new((self.re * r + self.im) / d, (self.im * r - self.re) / d)
        }
    }
}

#[cfg(test)]
mod tests;
