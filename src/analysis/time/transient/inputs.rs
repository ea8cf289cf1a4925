//! The inputs of a run: each load and support signal with its coefficients, the sinusoids carried by rotation, and the step grid with every breakpoint and requested time on it.

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

/// The forcing: F(t) = D u(t), one column per load signal, per support y, per support y'
/// (through its dampers) and per support y'' (through the bodies it carries).
pub(super) struct Inputs {
    pub(super) d: Mat<f64>,
    /// D's columns, nonzeros only: a load acts on a few coordinates of a large model.
    pub(super) d_cols: Vec<Vec<(usize, f64)>>,
    pub(super) signals: Vec<(Signal, bool)>,
    /// The state's jumps: impulses, and the jumps of supports' motion through dampers and
    /// carried inertias, one per time, summed.
    pub(super) jumps: Vec<Jump>,
    pub(super) breakpoints: Vec<f64>,
    pub(super) names: Vec<String>,
}

impl Inputs {
    pub(super) fn u(&self, t: f64) -> Vec<f64> {
        self.signals
            .iter()
            .map(|(s, deriv)| if *deriv { s.derivative_at(t) } else { s.at(t) })
            .collect()
    }
    pub(super) fn force(&self, t: f64) -> Vec<f64> {
        let u = self.u(t);
        (0..self.d.nrows())
            .map(|i| (0..u.len()).map(|j| self.d[(i, j)] * u[j]).sum())
            .collect()
    }
    /// F(t) into `out`, `u` being scratch for the signal values: the per-step form.
    pub(super) fn force_into(&self, t: f64, u: &mut [f64], out: &mut [f64]) {
        self.u_into(t, u);
        out.iter_mut().for_each(|o| *o = 0.0);
        for (col, uj) in self.d_cols.iter().zip(u.iter()) {
            for (i, dij) in col {
                out[*i] += dij * uj;
            }
        }
    }
    /// The one-sided values at a step's ends: a pulse that ends at t1 is on just before t1
    /// and off just after, so a step must see it so (or a jump would leak into the next).
    pub(super) fn u_into(&self, t: f64, out: &mut [f64]) {
        for (o, (sig, deriv)) in out.iter_mut().zip(&self.signals) {
            *o = if *deriv {
                sig.derivative_at(t)
            } else {
                sig.at(t)
            };
        }
    }
    pub(super) fn u_after(&self, t: f64, h: f64) -> Vec<f64> {
        self.u(t + 1e-9 * h)
    }
    pub(super) fn u_before(&self, t: f64, h: f64) -> Vec<f64> {
        self.u(t - 1e-9 * h)
    }
    pub(super) fn force_after(&self, t: f64, h: f64) -> Vec<f64> {
        self.force(t + 1e-9 * h)
    }
    pub(super) fn force_before(&self, t: f64, h: f64) -> Vec<f64> {
        self.force(t - 1e-9 * h)
    }
}

/// Sinusoidal inputs sampled along a uniform grid without a sine per sample: from the
/// last sample at t, the next at t + h is the rotation (p, q) -> (p cos wh + q sin wh,
/// q cos wh - p sin wh) of p = sin(w t + phase), q = cos(w t + phase). Any other time
/// (a breakpoint, a cut step) is evaluated exactly and becomes the new anchor; so is every
/// 256th sample, which keeps the rotation's round-off from accumulating.
pub(super) struct SineCursor {
    /// Per input: (amplitude, w, phase, p, q) for a sinusoid, None otherwise.
    pub(super) sines: Vec<Option<[f64; 5]>>,
    pub(super) last_t: f64,
    pub(super) h: f64,
    pub(super) rotation: Vec<(f64, f64)>,
    /// Samples rotated since the last exact one, taken at `anchor_t`.
    pub(super) since_anchor: usize,
    pub(super) anchor_t: f64,
}

impl SineCursor {
    pub(super) fn new(inputs: &Inputs) -> SineCursor {
        SineCursor {
            sines: inputs
                .signals
                .iter()
                .map(|(sig, deriv)| sinusoid(sig, *deriv).map(|(a, w, ph)| [a, w, ph, 0.0, 1.0]))
                .collect(),
            last_t: f64::NAN,
            h: f64::NAN,
            rotation: Vec::new(),
            since_anchor: 0,
            anchor_t: f64::NAN,
        }
    }

    /// F(t) into `out` (`u` scratch for the signal values), like `Inputs::force_into`.
    pub(super) fn force_into(&mut self, inputs: &Inputs, t: f64, u: &mut [f64], out: &mut [f64]) {
        let dt = t - self.last_t;
        // Grid times carry round-off of order 1e-16 t, far above 1e-12 h late in a long run:
        // a step within 1e-9 of the last length is the same step.
        let regular = (dt - self.h).abs() <= 1e-9 * self.h.abs();
        let next = regular && self.since_anchor < 256;
        if !next {
            // An anchor: the step length from the whole run since the last anchor when the
            // steps were regular (its round-off shrinks with the baseline), else this step's.
            self.h = if regular && self.since_anchor > 0 {
                (t - self.anchor_t) / (self.since_anchor + 1) as f64
            } else {
                dt
            };
            let h = self.h;
            self.rotation = self
                .sines
                .iter()
                .map(|s| s.map_or((1.0, 0.0), |s| (s[1] * h).sin_cos()).swap_pair())
                .collect();
            self.anchor_t = t;
        }
        for (j, (o, (sig, deriv))) in u.iter_mut().zip(&inputs.signals).enumerate() {
            *o = match &mut self.sines[j] {
                Some(s) if next => {
                    let (cs, sn) = self.rotation[j];
                    let (p, q) = (s[3], s[4]);
                    (s[3], s[4]) = (p * cs + q * sn, q * cs - p * sn);
                    s[0] * s[3]
                }
                Some(s) => {
                    (s[3], s[4]) = (s[1] * t + s[2]).sin_cos();
                    s[0] * s[3]
                }
                None if *deriv => sig.derivative_at(t),
                None => sig.at(t),
            };
        }
        self.since_anchor = if next { self.since_anchor + 1 } else { 0 };
        self.last_t = t;
        out.iter_mut().for_each(|o| *o = 0.0);
        for (col, uj) in inputs.d_cols.iter().zip(u.iter()) {
            for (i, dij) in col {
                out[*i] += dij * uj;
            }
        }
    }
}

/// A pulse whose shape is not straight between its breakpoints.
pub(super) fn curved_pulse(s: &Signal) -> bool {
    use crate::eval::signal::PulseShape;
    match s {
        Signal::Pulse { shape, .. } => *shape == PulseShape::HalfSine,
        Signal::Scaled { signal, .. } => curved_pulse(signal),
        Signal::Sum { parts } => parts.iter().any(curved_pulse),
        _ => false,
    }
}

pub(super) fn max_frequency(s: &Signal) -> Option<f64> {
    match s {
        Signal::Harmonic { omega, .. } | Signal::Unbalance { omega, .. } => Some(*omega),
        Signal::Sum { parts } => parts.iter().filter_map(max_frequency).reduce(f64::max),
        Signal::Scaled { signal, .. } => max_frequency(signal),
        Signal::Periodic {
            period, harmonics, ..
        } => Some(2.0 * PI / period * *harmonics as f64),
        _ => None,
    }
}

/// Uniform steps from 0 to `until`, with every breakpoint and requested time inserted
/// exactly (a step that would cross one is cut there).
pub(super) fn time_grid(h: f64, until: f64, breakpoints: &[f64], times: &[f64]) -> Vec<f64> {
    let n = (until / h - 1e-9).ceil().max(1.0) as usize;
    let mut grid: Vec<f64> = (0..=n).map(|i| (i as f64 * h).min(until)).collect();
    let eps = h * 1e-9;
    let uniform = grid.len();
    for &b in breakpoints.iter().chain(times) {
        // A time already on the uniform grid needs no cut (the common case: round times).
        let nearest = (b / h).round() * h;
        if b > 0.0 && b < until && (b - nearest).abs() > eps {
            grid.push(b);
        }
    }
    if grid.len() > uniform {
        grid.sort_by(|a, b| a.total_cmp(b));
    }
    grid.dedup_by(|a, b| (*a - *b).abs() <= eps);
    if let Some(last) = grid.last_mut() {
        *last = until;
    }
    grid
}

/// The grid indices that end the adaptive routes' segments: every input breakpoint and
/// state jump on the grid, and the grid's end. No adaptive step straddles one (a load's
/// kink or jump would cost the error control its order there).
pub(super) fn segment_ends(grid: &[f64], inputs: &Inputs, eps: f64) -> Vec<usize> {
    (1..grid.len())
        .filter(|&i| {
            let t = grid[i];
            i + 1 == grid.len()
                || inputs
                    .breakpoints
                    .iter()
                    .any(|b| (b - t).abs() <= 1e-12 * t.abs().max(1e-300))
                || inputs.jumps.iter().any(|j| (j.t - t).abs() <= eps)
        })
        .collect()
}

/// Walks the inputs' sorted breakpoints along the (increasing) step ends: only there can a
/// load jump, so elsewhere a step's end value is the next step's start value.
pub(super) struct Breaks {
    pub(super) at: Vec<f64>,
    pub(super) next: usize,
}

impl Breaks {
    pub(super) fn new(inputs: &Inputs) -> Breaks {
        let mut at = inputs.breakpoints.clone();
        at.sort_by(|a, b| a.total_cmp(b));
        Breaks { at, next: 0 }
    }

    /// Whether t (within tol) is a breakpoint; calls must come in increasing t.
    pub(super) fn is_break(&mut self, t: f64, tol: f64) -> bool {
        while self.at.get(self.next).is_some_and(|b| *b < t - tol) {
            self.next += 1;
        }
        self.at
            .get(self.next)
            .is_some_and(|b| (*b - t).abs() <= tol)
    }
}

/// A sinusoidal input as (amplitude, w, phase): amplitude sin(w t + phase). A derivative
/// input (a support's velocity) is A w sin(w t + phase + pi/2).
pub(super) fn sinusoid(sig: &Signal, deriv: bool) -> Option<(f64, f64, f64)> {
    pub(super) fn base(sig: &Signal) -> Option<(f64, f64, f64)> {
        match sig {
            Signal::Harmonic {
                amplitude,
                omega,
                phase,
            } => Some((*amplitude, *omega, *phase)),
            Signal::Unbalance {
                moment,
                omega,
                phase,
            } => Some((moment * omega * omega, *omega, *phase)),
            Signal::Scaled { factor, signal } => base(signal).map(|(a, w, p)| (factor * a, w, p)),
            _ => None,
        }
    }
    let (a, w, p) = base(sig)?;
    Some(if deriv {
        (a * w, w, p + PI / 2.0)
    } else {
        (a, w, p)
    })
}
