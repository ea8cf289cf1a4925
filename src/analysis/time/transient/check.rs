//! What a transient result is checked by, and what sets its step: the self-check at half
//! the step (or the proof that the exact method is exact for the run's inputs), and the
//! step an input's curvature allows under the linear hold.

use super::{sinusoid, Recorder};
use crate::eval::Signal;
use crate::model::CoordKind;

/// How a transient result was checked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SelfCheck {
    /// The same run at half the step, and the largest relative difference.
    HalfStep { half: f64, difference: f64 },
    /// Exact at every step end (the exact method, every input carried exactly by its step);
    /// the bound (w h)^4/384 on the interpolated peaks.
    Exact { bound: f64 },
    /// An adaptive nonlinear run repeated at a tighter tolerance, and the largest relative
    /// difference (a motion that amplifies errors, an impact oscillator's, shows here).
    Tighter { rtol: f64, difference: f64 },
}

/// The half-step self-check's verdict on a difference `diff` between a run and its rerun at
/// `half` the step: the check, and why the run is untrusted when the difference is beyond
/// `CHECK_TOL` (the method named by `method`).
pub(super) fn half_step_verdict(half: f64, diff: f64, method: &str) -> (SelfCheck, Option<String>) {
    let why = (diff.is_nan() || diff > CHECK_TOL).then(|| {
        format!(
            "the same run at half the step ({} s) differs by {} of the largest displacement or velocity (more than {CHECK_TOL:e}): the step is too long for {method} and these inputs; give a shorter `step`",
            crate::units::format_sig(half, 4),
            if diff.is_finite() { format!("{diff:.2e}") } else { "an unbounded amount".into() },
        )
    });
    (
        SelfCheck::HalfStep {
            half,
            difference: diff,
        },
        why,
    )
}

/// The tighter-tolerance self-check of an adaptive run: the difference between the run `a`
/// and its rerun `b` at `rtol`, over the peaks, the requested samples and the end state (the
/// two runs' own steps differ, so the grid's last point is the one state both always hold),
/// and why the run is untrusted when it is beyond `CHECK_TOL`.
pub(super) fn tighter_verdict(
    a: &Recorder,
    b: &Recorder,
    kinds: &[CoordKind],
    rtol: f64,
) -> (SelfCheck, Option<String>) {
    let mut diff = step_difference(a, b, kinds);
    if let (Some((xa, va)), Some((xb, vb))) = (a.last(), b.last()) {
        let xs = a.peak.iter().fold(0.0f64, |m, p| m.max(p.abs()));
        let vs = a
            .history
            .iter()
            .flat_map(|(_, _, v)| v.iter())
            .chain(&va)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let rel = |d: f64, s: f64| if s > 0.0 { d.abs() / s } else { 0.0 };
        for i in 0..xa.len() {
            diff = diff.max(rel(xa[i] - xb[i], xs)).max(rel(va[i] - vb[i], vs));
        }
    }
    let why = (diff.is_nan() || diff > CHECK_TOL).then(|| {
        format!(
            "the same run at relative tolerance {rtol:e} differs by {} of the largest displacement or velocity (more than {CHECK_TOL:e}): this motion amplifies the integration's errors (impacts, sensitive dependence, stick-slip), so its history is not known to that accuracy",
            if diff.is_finite() { format!("{diff:.2e}") } else { "an unbounded amount".into() },
        )
    });
    (
        SelfCheck::Tighter {
            rtol,
            difference: diff,
        },
        why,
    )
}

/// Whether the exact method carries an input exactly over any step: straight between its
/// breakpoints under the linear hold (constants, steps, ramps, straight pulses, tables, and
/// their velocities and accelerations, whose jumps are state jumps), or a sinusoid riding
/// as oscillator states (`oscillators`: the route has them).
pub(super) fn carried_exactly(sig: &Signal, deriv: bool, oscillators: bool) -> bool {
    use crate::eval::signal::PulseShape;
    if oscillators && sinusoid(sig, deriv).is_some() {
        return true;
    }
    fn straight(sig: &Signal) -> bool {
        match sig {
            Signal::Constant { .. }
            | Signal::Step { .. }
            | Signal::Ramp { .. }
            | Signal::Impulse { .. }
            | Signal::Table { .. } => true,
            Signal::Pulse { shape, .. } => *shape != PulseShape::HalfSine,
            Signal::Scaled { signal, .. } | Signal::Derivative { signal, .. } => straight(signal),
            Signal::Sum { parts } => parts.iter().all(straight),
            _ => false,
        }
    }
    straight(sig)
}

/// The self-check's threshold: a run whose peaks or requested states change by more than
/// this fraction of the largest peak when the step is halved is not trusted.
pub const CHECK_TOL: f64 = 1e-3;

/// The largest difference between two runs' peaks and requested states, relative to the
/// largest peak (displacements) or the largest velocity met (velocities) of the coordinates
/// of the same kind (translations and rotations apart).
pub(super) fn step_difference(a: &Recorder, b: &Recorder, kinds: &[CoordKind]) -> f64 {
    let scale = |kind: CoordKind| {
        a.peak
            .iter()
            .zip(&b.peak)
            .zip(kinds)
            .filter(|(_, k)| **k == kind)
            .map(|((x, y), _)| x.abs().max(y.abs()))
            .fold(0.0, f64::max)
    };
    // One scale per kind (two at most), looked up per coordinate.
    let per_kind = |f: &dyn Fn(CoordKind) -> f64| {
        let (t, r) = (f(CoordKind::Translation), f(CoordKind::Rotation));
        kinds
            .iter()
            .map(|k| if *k == CoordKind::Translation { t } else { r })
            .collect::<Vec<f64>>()
    };
    let scales = per_kind(&scale);
    let rel = |d: f64, i: usize| {
        if !d.is_finite() || !scales[i].is_finite() {
            f64::INFINITY
        } else if scales[i] > 0.0 {
            d.abs() / scales[i]
        } else {
            0.0
        }
    };
    let mut worst = 0.0f64;
    for (i, (x, y)) in a.peak.iter().zip(&b.peak).enumerate() {
        worst = worst.max(rel(x - y, i));
    }
    // Velocities against the largest velocity of their kind in the kept history and the
    // samples: a stiff mode of small displacement can carry most of the velocity, and its
    // phase error shows there first.
    let vscale = |kind: CoordKind| {
        let hist = a.history.iter().map(|(_, _, v)| v);
        let samp = a.samples.iter().chain(&b.samples).map(|s| &s.v);
        hist.chain(samp)
            .flat_map(|v| v.iter().zip(kinds).filter(|(_, k)| **k == kind))
            .map(|(v, _)| v.abs())
            .fold(0.0, f64::max)
    };
    let vscales = per_kind(&vscale);
    for (sa, sb) in a.samples.iter().zip(&b.samples) {
        for (i, (x, y)) in sa.x.iter().zip(&sb.x).enumerate() {
            worst = worst.max(rel(x - y, i));
        }
        for (i, (x, y)) in sa.v.iter().zip(&sb.v).enumerate() {
            let d = x - y;
            worst = worst.max(if !d.is_finite() {
                f64::INFINITY
            } else if vscales[i] > 0.0 {
                d.abs() / vscales[i]
            } else {
                0.0
            });
        }
    }
    worst
}

/// The relative error a linear hold may make on a sampled input: h^2 max|u''| / 12 <= this
/// times max|u| (for a sinusoid, its amplitude under-read (w h)^2/12).
pub(super) const HOLD_TOL: f64 = 1e-5;

/// The longest step for which a linear hold of u = d^order sig/dt^order errs by at most
/// `HOLD_TOL` of u's size: h = sqrt(12 HOLD_TOL max|u| / max|u''|), the maxima sampled on
/// each piece between breakpoints (one-sided, so a jump is not a curvature). A piece whose
/// samples are too sparse for the step they imply is sampled again at a quarter of it.
/// `None` when the input is straight between breakpoints.
pub(super) fn curvature_step(
    sig: &Signal,
    order: u8,
    until: f64,
    breakpoints: &[f64],
) -> Option<f64> {
    let mut edges: Vec<f64> = breakpoints
        .iter()
        .copied()
        .filter(|t| *t > 0.0 && *t < until)
        .collect();
    edges.push(0.0);
    edges.push(until);
    edges.sort_by(|a, b| a.total_cmp(b));
    edges.dedup();
    // The sampling budget: enough to resolve a few hundred thousand steps' worth of
    // content, bounded so a long run with many pieces stays quick.
    const BUDGET: usize = 400_000;
    let per_piece = (BUDGET / (4 * edges.len())).clamp(8, 256);
    let (o, o2) = (order as usize, order as usize + 2);
    let scan = |a: f64, b: f64, samples: usize, peak: &mut (f64, f64)| {
        for i in 0..samples {
            let t = a + (i as f64 + 0.5) / samples as f64 * (b - a);
            let j = sig.jet(t);
            let (u, u2) = (j.derivative(o), j.derivative(o2));
            if u.is_finite() && u2.is_finite() {
                peak.0 = peak.0.max(u.abs());
                peak.1 = peak.1.max(u2.abs());
            }
        }
    };
    let mut peak = (0.0f64, 0.0f64);
    let mut spent = 0;
    for w in edges.windows(2) {
        scan(w[0], w[1], per_piece, &mut peak);
        spent += per_piece;
    }
    if peak.1 == 0.0 || peak.0 == 0.0 {
        return None;
    }
    let step_of = |p: (f64, f64)| (12.0 * HOLD_TOL * p.0 / p.1).sqrt();
    // Refine where the samples were coarser than a quarter of the implied step.
    for w in edges.windows(2) {
        let h = step_of(peak);
        let spacing = (w[1] - w[0]) / per_piece as f64;
        if spacing > 0.25 * h && spent < 4 * BUDGET {
            let more = (((w[1] - w[0]) / (0.25 * h)).ceil() as usize).min(4 * BUDGET - spent);
            scan(w[0], w[1], more, &mut peak);
            spent += more;
        }
    }
    Some(step_of(peak))
}
