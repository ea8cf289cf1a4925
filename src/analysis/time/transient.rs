//! `analysis transient { until [, step, method, hold, times, trace] }`: time histories from
//! the `initial` conditions and every input (pulses, steps, impulses, tables, expressions in
//! t, support motion).
//!
//! Methods. `exact` (default): exact discretization of z' = A z + B u over each step by the
//! matrix exponential of the augmented matrix [[A, B, 0], [0, 0, I/h], [0, 0, 0]] h, for an
//! input linear between steps (`hold = linear`), held (`constant`) or taken at the mid-step
//! (`midpoint`, the textbook's piecewise-exact recurrence); on large models with
//! proportional damping the same per mode. `newmark`: average acceleration (gamma = 1/2,
//! beta = 1/4). `rk4`, `euler` (explicit, the textbook's Table 4.3 scheme) and `trapezoid`
//! (the trapezoidal rule on the convolution integral, one DOF): the classroom schemes, whose
//! own numbers a textbook table reproduces. An impulse is an exact velocity jump M^-1 I in
//! every method.

use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::frequency::harmonic::total_damping;
use crate::analysis::options::{self, Flag, Words};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::sparse_routes::{self, SOLVER_WORDS};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, Signal};
use crate::model::CoordKind;
use crate::numerics::dense::state_space;
use crate::numerics::expm::expm;
use crate::units::{format_sig, Dim};
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use std::f64::consts::PI;

mod banded_exact;
mod check;
mod friction;
mod jumps;
mod sparse_newmark;
use banded_exact::BandedExact;
use check::{carried_exactly, curvature_step, step_difference, HOLD_TOL};
pub use check::{SelfCheck, CHECK_TOL};
use friction::{friction_adaptive, Contact, FRICTION_RTOL};
use jumps::{jump_now, Jump, JumpTerms};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    Exact,
    Newmark,
    Rk4,
    Euler,
    Trapezoid,
    /// Dormand-Prince 5(4) with step control and event location: friction runs only.
    Adaptive,
}

impl Method {
    pub fn word(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Newmark => "newmark",
            Method::Rk4 => "rk4",
            Method::Euler => "euler",
            Method::Trapezoid => "trapezoid",
            Method::Adaptive => "rk45",
        }
    }
}

// `Adaptive` is chosen for friction, never written.
crate::analysis::options::option_words!(Method {
    "exact" => Method::Exact,
    "newmark" => Method::Newmark,
    "rk4" => Method::Rk4,
    "euler" => Method::Euler,
    "trapezoid" => Method::Trapezoid,
});

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hold {
    Linear,
    Constant,
    Midpoint,
}

crate::analysis::options::option_words!(Hold {
    "linear" => Hold::Linear,
    "constant" => Hold::Constant,
    "midpoint" => Hold::Midpoint,
});

impl Hold {
    pub fn word(self) -> &'static str {
        match self {
            Hold::Linear => "linear",
            Hold::Constant => "constant",
            Hold::Midpoint => "midpoint",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

/// The closed form of a one-DOF free response.
#[derive(Clone, Debug, PartialEq)]
pub enum FreeForm {
    /// x = A e^(-s t) sin(w t + phi); s = 0 undamped.
    Oscillating {
        amplitude: f64,
        decay: f64,
        omega: f64,
        phase: f64,
    },
    /// x = e^(-w t) (c0 + c1 t)
    Critical { omega: f64, c0: f64, c1: f64 },
    /// x = A1 e^(-s1 t) + A2 e^(-s2 t)
    Overdamped { a1: f64, s1: f64, a2: f64, s2: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct FreeResponse {
    pub form: FreeForm,
    pub omega_n: f64,
    pub zeta: f64,
    pub x0: f64,
    pub v0: f64,
    pub unit: Dim,
}

/// Coulomb friction free decay of one DOF from rest (capabilities §2.2): motion about
/// +-Delta, Delta = F/k, the amplitude dropping 2 Delta each half cycle of pi/w_n, until a
/// turning point where the spring cannot overcome static friction.
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionDecay {
    pub delta: f64,
    pub turning_points: Vec<f64>,
    pub half_period: f64,
    pub rest: f64,
    pub stop_time: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TransientResult {
    /// A one-DOF standard pulse from rest: the Duhamel closed-form peak and its formula.
    pub closed_form: Option<(f64, String)>,
    /// (element, kind, peak |force|, its time) for every spring and damper.
    pub force_peaks: Vec<(String, CoordKind, f64, f64)>,
    /// Peak of the force into ground and supports, and its time.
    pub transmitted_peak: Option<(f64, f64)>,
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub method: Method,
    pub hold: Hold,
    pub step: f64,
    pub until: f64,
    pub steps: usize,
    pub peak: Vec<f64>,
    pub peak_time: Vec<f64>,
    pub samples: Vec<Sample>,
    /// Decimated history for plots and CSV: (t, x per coordinate, v per coordinate).
    pub history: Vec<(f64, Vec<f64>, Vec<f64>)>,
    pub trace: Option<Vec<Sample>>,
    pub free: Option<FreeResponse>,
    pub friction_decay: Option<FrictionDecay>,
    pub inputs: Vec<String>,
    pub notes: Vec<String>,
    pub energy_drift: Option<f64>,
    pub untrusted: Vec<String>,
    /// What set the step (given, a period, an input's content).
    pub step_reason: String,
    /// The self-check, when it was made.
    pub self_check: Option<SelfCheck>,
}

/// The forcing: F(t) = D u(t), one column per load signal, per support y, per support y'
/// (through its dampers) and per support y'' (through the bodies it carries).
struct Inputs {
    d: Mat<f64>,
    /// D's columns, nonzeros only: a load acts on a few coordinates of a large model.
    d_cols: Vec<Vec<(usize, f64)>>,
    signals: Vec<(Signal, bool)>,
    /// The state's jumps: impulses, and the jumps of supports' motion through dampers and
    /// carried inertias, one per time, summed.
    jumps: Vec<Jump>,
    breakpoints: Vec<f64>,
    names: Vec<String>,
}

impl Inputs {
    fn u(&self, t: f64) -> Vec<f64> {
        self.signals
            .iter()
            .map(|(s, deriv)| if *deriv { s.derivative_at(t) } else { s.at(t) })
            .collect()
    }
    fn force(&self, t: f64) -> Vec<f64> {
        let u = self.u(t);
        (0..self.d.nrows())
            .map(|i| (0..u.len()).map(|j| self.d[(i, j)] * u[j]).sum())
            .collect()
    }
    /// F(t) into `out`, `u` being scratch for the signal values: the per-step form.
    fn force_into(&self, t: f64, u: &mut [f64], out: &mut [f64]) {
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
    fn u_into(&self, t: f64, out: &mut [f64]) {
        for (o, (sig, deriv)) in out.iter_mut().zip(&self.signals) {
            *o = if *deriv {
                sig.derivative_at(t)
            } else {
                sig.at(t)
            };
        }
    }
    fn u_after(&self, t: f64, h: f64) -> Vec<f64> {
        self.u(t + 1e-9 * h)
    }
    fn u_before(&self, t: f64, h: f64) -> Vec<f64> {
        self.u(t - 1e-9 * h)
    }
    fn force_after(&self, t: f64, h: f64) -> Vec<f64> {
        self.force(t + 1e-9 * h)
    }
    fn force_before(&self, t: f64, h: f64) -> Vec<f64> {
        self.force(t - 1e-9 * h)
    }
}

/// Sinusoidal inputs sampled along a uniform grid without a sine per sample: from the
/// last sample at t, the next at t + h is the rotation (p, q) -> (p cos wh + q sin wh,
/// q cos wh - p sin wh) of p = sin(w t + phase), q = cos(w t + phase). Any other time
/// (a breakpoint, a cut step) is evaluated exactly and becomes the new anchor; so is every
/// 256th sample, which keeps the rotation's round-off from accumulating.
struct SineCursor {
    /// Per input: (amplitude, w, phase, p, q) for a sinusoid, None otherwise.
    sines: Vec<Option<[f64; 5]>>,
    last_t: f64,
    h: f64,
    rotation: Vec<(f64, f64)>,
    /// Samples rotated since the last exact one, taken at `anchor_t`.
    since_anchor: usize,
    anchor_t: f64,
}

impl SineCursor {
    fn new(inputs: &Inputs) -> SineCursor {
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
    fn force_into(&mut self, inputs: &Inputs, t: f64, u: &mut [f64], out: &mut [f64]) {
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

/// The larger of two (value, time) pairs by value.
trait MaxByValue {
    fn max_by_value(self, o: Self) -> Self;
}

impl MaxByValue for (f64, f64) {
    fn max_by_value(self, o: Self) -> Self {
        if o.0 > self.0 {
            o
        } else {
            self
        }
    }
}

/// (sin, cos) -> (cos, sin).
trait SwapPair {
    fn swap_pair(self) -> Self;
}

impl SwapPair for (f64, f64) {
    fn swap_pair(self) -> Self {
        (self.1, self.0)
    }
}

/// `analysis transient`.
pub struct Transient;

impl Analysis for Transient {
    fn word(&self) -> &'static str {
        "transient"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("until", EXPRESSION),
            ("step", EXPRESSION),
            ("method", Some(Method::WORDS)),
            ("hold", Some(Hold::WORDS)),
            ("times", EXPRESSION),
            ("trace", Some(Flag::WORDS)),
            ("check", Some(Flag::WORDS)),
            ("solver", Some(SOLVER_WORDS)),
        ]
    }

    fn takes_friction(&self) -> bool {
        true
    }

    /// Above the dense limit, or with `solver = sparse`, the sparse Newmark route (or its
    /// refusal) reads the triplets only.
    fn needs(&self, assembled: &Assembled, def: &AnalysisDef) -> Needs {
        if sparse_routes::wanted(assembled, def) {
            Needs::Triplets
        } else {
            Needs::Dense
        }
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        let untrusted = r.untrusted.clone();
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

pub fn run(
    ctx: &Context,
    def: &AnalysisDef,
) -> Result<(TransientResult, Quantities), AnalysisError> {
    // Above the dense limit, or with `solver = sparse`: Newmark on the sparse system.
    if sparse_routes::wanted(ctx.assembled, def) {
        return sparse_newmark::run(ctx, def);
    }
    let dynamic = ctx.dynamic()?;
    let a = ctx.assembled;
    let n = dynamic.n();
    let Prelude {
        until,
        until_span,
        method,
        hold,
        trace,
        check,
        times,
        input_breaks,
    } = prelude(ctx, def)?;
    let nonlinear = !a.frictions.is_empty();
    let (coordinates, kinds) = ctx.kept_coordinates(dynamic);

    // Damping: elements, Rayleigh, modal; a hysteretic `loss` becomes its equivalent viscous
    // damper at the first natural frequency (loss k / w1), with a warning.
    let mut c = total_damping(ctx, def, dynamic)?;
    // The undamped modes cost O(n^3): computed only when the default step, a `loss` or the
    // modal route needs them.
    // A large lumped model with narrow K and C runs `exact` banded (no eigen decomposition):
    // with `step` given that is known now; otherwise once the default step is.
    let banded_fits =
        matches!(method, Method::Exact) && n > 40 && dynamic.first_order.is_empty() && !nonlinear;
    // `step` is read once: given and positive here, checked below.
    let step_option = options::quantity(def, "step", Dim::TIME, "a time", None)?;
    let step_given = match step_option {
        Some((h, _)) if h > 0.0 => Some(h.min(until)),
        _ => None,
    };
    // The assembly's bands hold for C unless modal damping (a dense C) was added to it.
    let bands = dynamic.bands.filter(|_| a.modal_damping.is_none());
    // Tried now when `step` is given and C is final (a `loss` adds to it below).
    let tried_early = banded_fits && step_given.is_some() && dynamic.k_loss.is_none();
    let mut banded = match step_given {
        Some(h) if tried_early => BandedExact::prepare(&dynamic.m, &c, &dynamic.k, h, bands),
        _ => None,
    };
    // Exact per mode needs the modes: only when the banded route does not take the run.
    let modal_possible = banded_fits && a.dampers.is_empty() && dynamic.k_loss.is_none();
    // Without `step` the default needs w_max: on a lumped narrow-band model a bisection on
    // the inertia of the banded K - sigma M gives it in O(n b^2) (the modes cost O(n^3)).
    let wmax_banded = match bands {
        Some(b)
            if step_given.is_none()
                && dynamic.k_loss.is_none()
                && b.m == 0
                && n > 40
                && 4 * b.kc < n =>
        {
            let mdiag: Vec<f64> = (0..n).map(|i| dynamic.m[(i, i)]).collect();
            mdiag.iter().all(|x| *x > 0.0).then(|| {
                crate::numerics::banded::Band::from_dense(&dynamic.k, b.kc)
                    .largest_eigenvalue(&mdiag)
                    .max(0.0)
                    .sqrt()
            })
        }
        _ => None,
    };
    let needs_eig = (step_given.is_none() && wmax_banded.is_none())
        || dynamic.k_loss.is_some()
        || (modal_possible && step_given.is_some() && banded.is_none());
    let mut eig = if needs_eig {
        Some(ctx.eigen(def.span)?)
    } else {
        None
    };
    let wmax = wmax_banded.unwrap_or_else(|| {
        eig.as_ref().map_or(0.0, |e| {
            e.lambdas.iter().fold(0.0f64, |m, l| m.max(*l)).sqrt()
        })
    });
    if let (Some(kl), Some(eig)) = (&dynamic.k_loss, &eig) {
        let w1 = eig
            .lambdas
            .iter()
            .map(|l| l.max(0.0).sqrt())
            .find(|w| *w > 1e-6 * wmax)
            .unwrap_or(1.0);
        c = std::borrow::Cow::Owned(&*c + kl * faer::Scale(1.0 / w1));
        ctx.warn(AnalysisWarning::Note {
            span: def.span,
            message: format!(
                "a hysteretic `loss` has no time-domain form: it is replaced by its equivalent viscous damping at the first natural frequency ({} rad/s)",
                format_sig(w1, 4)
            ),
            label: "this analysis".into(),
            help: Some("loss k / w1 matches the energy lost per cycle at w1 only".into()),
        });
    }

    // Inputs.
    let nred = a.dofs.len();
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut signals = Vec::new();
    let mut impulses = Vec::new();
    let mut breakpoints = Vec::new();
    let mut names = Vec::new();
    // One name per signal column, for the report of what set the step.
    let mut input_names: Vec<String> = Vec::new();
    let (load_breaks, support_breaks) = input_breaks.split_at(a.loads.len());
    for (l, bps) in a.loads.iter().zip(load_breaks) {
        let dir = dynamic.project(&l.on.dense(nred));
        for (t, mag) in l.signal.signal.impulses() {
            impulses.push((t, dir.iter().map(|d| d * mag).collect::<Vec<f64>>()));
        }
        breakpoints.extend_from_slice(bps);
        cols.push(dir);
        signals.push((l.signal.signal.clone(), false));
        input_names.push(l.element.clone());
        names.push(l.element.clone());
    }
    // Each support's columns through its dampers and carried inertias, for its jumps.
    let mut support_jump_cols = Vec::new();
    for (s, bps) in a.supports.iter().zip(support_breaks) {
        cols.push(dynamic.project(&s.k_col));
        signals.push((s.signal.signal.clone(), false));
        input_names.push(s.name.clone());
        let c_col = dynamic.project(&s.c_col);
        if c_col.iter().any(|x| *x != 0.0) {
            cols.push(c_col.clone());
            signals.push((s.signal.signal.clone(), true));
            input_names.push(format!("{}'", s.name));
        }
        let m_col = dynamic.project(&s.m_col);
        if m_col.iter().any(|x| *x != 0.0) {
            cols.push(m_col.clone());
            input_names.push(format!("{}''", s.name));
            signals.push((
                Signal::Derivative {
                    order: 2,
                    signal: Box::new(s.signal.signal.clone()),
                },
                false,
            ));
        }
        let moves_through = c_col.iter().chain(&m_col).any(|x| *x != 0.0);
        if moves_through {
            // A jump at the start counts too: y(0-) is the signal's value before t = 0.
            let mut at = bps.clone();
            at.push(0.0);
            support_jump_cols.push((s.signal.signal.clone(), c_col, m_col, at));
        }
        breakpoints.extend(bps);
        names.push(s.name.clone());
    }
    let nu = cols.len();
    let d = Mat::<f64>::from_fn(n, nu, |i, j| cols[j][i]);
    let d_cols = cols.iter().map(|c| sparse(c)).collect();
    let mut inputs = Inputs {
        d,
        d_cols,
        signals,
        jumps: Vec::new(),
        breakpoints,
        names,
    };

    // Initial state.
    let mut x0 = vec![0.0; n];
    let mut v0 = vec![0.0; n];
    for (dof, x, v) in &a.initial {
        if let Some(p) = dynamic.keep.iter().position(|k| k == dof) {
            x0[p] = *x;
            v0[p] = *v;
        }
    }

    // Coulomb friction: the one-DOF free decay has a closed form; the rest is nonlinear
    // time integration, which this version does not have.
    // Each friction element's deflection on the dynamic coordinates.
    let deltas: Vec<Vec<(usize, f64)>> = a
        .frictions
        .iter()
        .map(|f| dynamic.project_lin(&f.delta))
        .collect();
    if nonlinear {
        let free_of_inputs = inputs.signals.is_empty();
        if n == 1 && free_of_inputs && c.norm_max() == 0.0 && v0[0] == 0.0 {
            let r = friction_decay(ctx, dynamic, x0[0], until, &coordinates, &kinds, &times);
            let q = quantities(&r);
            return Ok((r, q));
        }
        // Otherwise: adaptive integration with events; a friction model needs inertia on
        // every coordinate (the contact constraints are solved through M^-1).
        if !dynamic.first_order.is_empty() {
            return Err(AnalysisError::NotAvailable {
                span: def.kind_span,
                kind: "transient with friction and a damper-held node".into(),
                help: "Coulomb friction is integrated on models with inertia on every coordinate; give the damper-held node a mass".into(),
            });
        }
    }

    let (step, step_reason) = choose_step(step_option, wmax, &inputs, &input_names, until)?;
    let max_steps = MAX_STEPS;
    if until / step > max_steps as f64 {
        return Err(AnalysisError::Option {
            span: until_span,
            message: format!(
                "{} steps is more than {max_steps}",
                format_sig(until / step, 3)
            ),
            label: "too long for the step".into(),
            help: Some("shorten `until` or give a longer `step`".into()),
        });
    }
    let grid = time_grid(step, until, &inputs.breakpoints, &times);
    // The state's jumps: impulses, and the jumps of support motion through dampers and
    // carried inertias (its value and slope either side, taken 1e-9 of a step away).
    {
        let eps = 1e-12 * until;
        let side = 1e-9 * step;
        let mut terms = JumpTerms { terms: Vec::new() };
        for (t, f) in &impulses {
            terms.add(*t, eps, f, &vec![0.0; n]);
        }
        for (sig, c_col, m_col, at) in &support_jump_cols {
            for &tb in at {
                if !(0.0..=until).contains(&tb) {
                    continue;
                }
                let dy = sig.at(tb + side) - sig.at(tb - side);
                let dv = sig.derivative_at(tb + side) - sig.derivative_at(tb - side);
                if dy == 0.0 && dv == 0.0 {
                    continue;
                }
                let imp: Vec<f64> = c_col
                    .iter()
                    .zip(m_col)
                    .map(|(c, m)| c * dy + m * dv)
                    .collect();
                let kick: Vec<f64> = m_col.iter().map(|m| m * dy).collect();
                terms.add(tb, eps, &imp, &kick);
            }
        }
        inputs.jumps = terms
            .solve(&dynamic.m, &c, &dynamic.first_order)
            .map_err(|message| AnalysisError::Failed {
                span: def.span,
                message,
            })?;
    }
    // Otherwise the route is tried now, with the final step and C.
    if banded_fits && !tried_early {
        banded = BandedExact::prepare(&dynamic.m, &c, &dynamic.k, step, bands);
    }
    let banded = banded.and_then(|b| {
        let h_max = grid.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        b.with_inputs(&inputs, hold, h_max)
    });
    let modal_route = modal_possible && banded.is_none();
    if modal_route && eig.is_none() {
        eig = Some(ctx.eigen(def.span)?);
    }
    let first_order = !dynamic.first_order.is_empty();
    if first_order && method != Method::Exact {
        return Err(AnalysisError::Option {
            span: def.span,
            message: format!("`method = {}` needs inertia on every coordinate; a damper-held node is a first-order state", method.word()),
            label: "use the exact method".into(),
            help: Some("the default `method = exact` handles first-order states".into()),
        });
    }
    if method == Method::Trapezoid && n != 1 {
        return Err(AnalysisError::Option {
            span: def.span,
            message: "`method = trapezoid` is the convolution quadrature of a one-DOF model".into(),
            label: format!("this model has {n} coordinates"),
            help: Some("use `exact`, `newmark` or `rk4`".into()),
        });
    }

    // Each friction element on the run's coordinates (and a moving support's share); one
    // with neither acts on nothing.
    let contacts: Vec<Contact> = a
        .frictions
        .iter()
        .zip(deltas)
        .map(|(f, d)| Contact {
            d,
            support: f
                .delta
                .support
                .map(|(i, s)| (a.supports[i].signal.signal.clone(), s)),
            kinetic: f.kinetic,
            static_force: f.static_force,
        })
        .filter(|ct| !ct.d.is_empty())
        .collect();
    let mut rec = Recorder::new(n, &grid, &times, trace);
    let support_names: Vec<&str> = a.supports.iter().map(|s| s.name.as_str()).collect();
    let grounded = |port: &str| port == "ground" || support_names.contains(&port);
    for (links, spring) in [(&a.springs, true), (&a.dampers, false)] {
        for l in links.iter() {
            rec.probes.push(Probe {
                name: l.element.clone(),
                kind: l.kind,
                k: if spring { l.value } else { 0.0 },
                c: if spring { 0.0 } else { l.value },
                d: dynamic.project_lin(&l.delta),
                support: l
                    .delta
                    .support
                    .map(|(i, s)| (a.supports[i].signal.signal.clone(), s)),
                ground_sign: if grounded(&l.from) {
                    1.0
                } else if grounded(&l.to) {
                    -1.0
                } else {
                    0.0
                },
            });
        }
    }
    // A beam_spring's load at each point, (K_e u)_i: a probe of unit stiffness along
    // sum_j K_ij a_j, carried by the beam's supports into the ground.
    for b in &a.beam_springs {
        for ((text, _), row) in b.points.iter().zip(b.load_rows(nred)) {
            rec.probes.push(Probe {
                name: format!("{}.{text}", b.element),
                kind: CoordKind::Translation,
                k: 1.0,
                c: 0.0,
                d: sparse(&dynamic.project(&row)),
                support: None,
                ground_sign: 1.0,
            });
        }
    }
    // On one DOF modal damping is a dashpot to ground: its force goes into the ground too.
    if let (Some(md), 1) = (&a.modal_damping, n) {
        let z = match &md.zeta {
            crate::eval::ZetaSpec::All(z) => *z,
            crate::eval::ZetaSpec::PerMode(zs) => zs.first().copied().unwrap_or(0.0),
        };
        rec.probes.push(Probe {
            name: "damping { zeta }".into(),
            kind: kinds[0],
            k: 0.0,
            c: 2.0 * z * (dynamic.k[(0, 0)].max(0.0) * dynamic.m[(0, 0)]).sqrt(),
            d: vec![(0, 1.0)],
            support: None,
            ground_sign: 1.0,
        });
    }
    rec.force_peak = vec![(0.0, 0.0); rec.probes.len()];
    let m = &dynamic.m;
    let k = &dynamic.k;
    let mut untrusted = Vec::new();
    let mut notes = Vec::new();
    let mut self_check = None;
    // One run of the chosen route on a grid (the report's, and the self-check's at half the
    // step); the banded route's note when it ran.
    let integrate = |grid: &[f64],
                     banded: Option<BandedExact>,
                     rec: &mut Recorder|
     -> Result<Option<String>, AnalysisError> {
        match method {
            // Large lumped models with a narrow band: the banded exponential. Large models with
            // damping proportional by construction (Rayleigh, modal, none): exact per mode,
            // reconstructed in blocks; otherwise the dense state space.
            Method::Exact if banded.is_some() => {
                if let Some(mut b) = banded {
                    b.run(&inputs, grid, &x0, &v0, rec);
                    return Ok(Some(format!(
                        "exact, banded: the step's matrix exponential kept to {} diagonals either side (entries under 2^-56 of their block dropped, below round-off)",
                        b.band()
                    )));
                }
            }
            Method::Exact if modal_route && eig.is_some() => {
                let (alpha, beta) = a
                    .rayleigh
                    .as_ref()
                    .map_or((0.0, 0.0), |r| (r.alpha, r.beta));
                if let Some(eig) = &eig {
                    let zetas = match &a.modal_damping {
                        Some(md) => {
                            crate::analysis::eigen::modes::modal_zetas(&md.zeta, eig.lambdas.len())
                                .unwrap_or_else(|_| vec![0.0; eig.lambdas.len()])
                        }
                        None => vec![0.0; eig.lambdas.len()],
                    };
                    let d: Vec<f64> = eig
                        .lambdas
                        .iter()
                        .zip(&zetas)
                        .map(|(l, z)| alpha + beta * l + 2.0 * z * l.max(0.0).sqrt())
                        .collect();
                    exact_modal(eig, &d, m, &inputs, grid, hold, &x0, &v0, rec);
                }
            }
            Method::Exact => exact(
                &dynamic.first_order,
                m,
                &c,
                k,
                &inputs,
                grid,
                hold,
                &x0,
                &v0,
                rec,
            )
            .map_err(|message| AnalysisError::Failed {
                span: def.span,
                message,
            })?,
            Method::Newmark => {
                newmark(m, &c, k, bands, &inputs, grid, &x0, &v0, rec).map_err(|message| {
                    AnalysisError::Failed {
                        span: def.span,
                        message,
                    }
                })?
            }
            // `Adaptive` is never asked for (friction runs take the branch above); RK4 stands in.
            Method::Rk4 | Method::Euler | Method::Adaptive => explicit(
                m,
                &c,
                k,
                &inputs,
                grid,
                &x0,
                &v0,
                rec,
                method != Method::Euler,
            )
            .map_err(|message| AnalysisError::Failed {
                span: def.span,
                message,
            })?,
            Method::Trapezoid => trapezoid(m, &c, k, &inputs, grid, &x0, &v0, rec),
        }
        Ok(None)
    };
    if nonlinear {
        let run = friction_adaptive(m, &c, k, &inputs, &grid, &x0, &v0, &contacts, &mut rec);
        let stops = run.events;
        if let Some(t) = run.stalled_at {
            untrusted.push(format!(
                    "the friction integration stalled at t = {} s: its contacts switch between stick and slip without time advancing, so the run stops there",
                    format_sig(t, 4)
                ));
        }
        notes.push(format!(
                "Coulomb friction: adaptive Runge-Kutta (Dormand-Prince 5(4), relative tolerance {FRICTION_RTOL:e}) with event location at every velocity reversal and breakaway ({stops} event{}); a contact at rest sticks while the force it must hold is within static friction",
                if stops == 1 { "" } else { "s" }
            ));
        for f in &a.frictions {
            if let Some(n) = &f.normal_note {
                notes.push(n.clone());
            }
        }
    } else {
        let banded_note = integrate(&grid, banded, &mut rec)?;
        let banded_used = banded_note.is_some();
        notes.extend(banded_note);
        // The self-check: the same run at half the step, on the same breakpoints and
        // requested times. Its difference estimates the step's error (3/4 of it for a
        // second-order method); above CHECK_TOL the result is not trusted.
        let half = 0.5 * step;
        // The exact method with every input carried exactly by its step (straight between
        // breakpoints, or a sinusoid riding as oscillator states) is exact at every step
        // end at any step: only the peaks between steps are interpolated, by cubic Hermite,
        // whose error is under (w h)^4/384 of the peak for the fastest frequency w in the
        // response (a bound, no second run needed).
        let oscillators_ride = hold == Hold::Linear && (banded_used || !modal_route);
        let first_order_free = dynamic.first_order.is_empty();
        let carried = method == Method::Exact
            && hold == Hold::Linear
            && (banded_used || !modal_route)
            && inputs
                .signals
                .iter()
                .all(|(sig, deriv)| carried_exactly(sig, *deriv, oscillators_ride));
        // Damping can make a mode decay faster than any undamped frequency (an overdamped
        // root near c/m): on a diagonal M, max_i sum_j |c_ij| / m_ii bounds those rates
        // (Gershgorin on M^-1 C); otherwise no bound is claimed.
        // The assembly's bands spare the dense scans on a large model (the rows' nonzeros
        // lie within them).
        let (band_m, band_kc) = bands.map_or((n, n), |b| (b.m, b.kc));
        let row = |i: usize, b: usize| i.saturating_sub(b)..(i + b + 1).min(n);
        let mdiag =
            band_m == 0 || (0..n).all(|i| row(i, band_m).all(|j| i == j || m[(i, j)] == 0.0));
        let w_damp = if c.norm_max() == 0.0 {
            Some(0.0)
        } else if mdiag {
            Some(
                (0..n)
                    .map(|i| row(i, band_kc).map(|j| c[(i, j)].abs()).sum::<f64>() / m[(i, i)])
                    .fold(0.0, f64::max),
            )
        } else {
            None
        };
        // The highest undamped frequency: known when the step was chosen from it; otherwise
        // bounded by Gershgorin on M^-1 K for a diagonal M (w^2 <= max_i sum_j |k_ij| / m_ii),
        // or taken from the eigen-solution of a small model.
        let w_stiff = if wmax > 0.0 {
            Some(wmax)
        } else if mdiag {
            Some(
                (0..n)
                    .map(|i| row(i, band_kc).map(|j| k[(i, j)].abs()).sum::<f64>() / m[(i, i)])
                    .fold(0.0, f64::max)
                    .sqrt(),
            )
        } else if n <= 200 {
            ctx.eigen(def.span)
                .ok()
                .map(|e| e.lambdas.iter().fold(0.0f64, |a, l| a.max(l.abs())).sqrt())
        } else {
            None
        };
        let w_top = inputs
            .signals
            .iter()
            .filter_map(|(sig, _)| max_frequency(sig))
            .fold(
                w_stiff
                    .unwrap_or(f64::INFINITY)
                    .max(w_damp.unwrap_or(f64::INFINITY)),
                f64::max,
            );
        let hmax = grid.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        let bound = (w_top * hmax).powi(4) / 384.0;
        let proven = carried
            && first_order_free
            && w_top > 0.0
            && bound.is_finite()
            && bound <= 0.1 * CHECK_TOL;
        if check && proven {
            self_check = Some(SelfCheck::Exact { bound });
        }
        let rerun = check && !proven;
        let grid2 = if rerun {
            time_grid(half, until, &inputs.breakpoints, &times)
        } else if proven {
            Vec::new()
        } else {
            notes.push(
                "self-check skipped (`check = false`): the step's error is not estimated".into(),
            );
            Vec::new()
        };
        if rerun && grid2.len() <= 2 * MAX_STEPS {
            let banded2 = if banded_used {
                BandedExact::prepare(&dynamic.m, &c, &dynamic.k, half, bands).and_then(|b| {
                    let h_max = grid2.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
                    b.with_inputs(&inputs, hold, h_max)
                })
            } else {
                None
            };
            let mut rec2 = Recorder::new(n, &grid2, &times, false);
            integrate(&grid2, banded2, &mut rec2)?;
            let diff = step_difference(&rec, &rec2, &kinds);
            self_check = Some(SelfCheck::HalfStep {
                half,
                difference: diff,
            });
            if diff.is_nan() || diff > CHECK_TOL {
                untrusted.push(format!(
                    "the same run at half the step ({} s) differs by {} of the largest displacement or velocity (more than {CHECK_TOL:e}): the step is too long for {} and these inputs; give a shorter `step`",
                    format_sig(half, 4),
                    if diff.is_finite() { format!("{:.2e}", diff) } else { "an unbounded amount".into() },
                    method.word()
                ));
            }
        }
    }
    if rec.peak.iter().any(|p| !p.is_finite()) {
        untrusted.push(format!(
            "the {} integration diverged: the step is too long for this method",
            method.word()
        ));
    }
    // Energy balance of an undamped, unforced run.
    let energy = |x: &[f64], v: &[f64]| -> f64 {
        let mut e = 0.0;
        for i in 0..n {
            for j in 0..n {
                e += 0.5 * (v[i] * m[(i, j)] * v[j] + x[i] * k[(i, j)] * x[j]);
            }
        }
        e
    };
    // Friction dissipates energy by design: no drift to report then.
    let energy_drift =
        if c.norm_max() == 0.0 && inputs.signals.is_empty() && !nonlinear && rec.last().is_some() {
            let e0 = energy(&x0, &v0);
            rec.last().map(|(x, v)| {
                if e0 > 0.0 {
                    (energy(&x, &v) - e0) / e0
                } else {
                    0.0
                }
            })
        } else {
            None
        };
    // An undamped, unforced run keeps its energy: a drift beyond the self-check's limit is
    // the method's error (explicit Euler gains energy every step).
    if let Some(d) = energy_drift {
        if d.is_nan() || d.abs() > CHECK_TOL {
            untrusted.push(format!(
                "the energy of this undamped, unforced run drifts by {} of its initial value: the step is too long for {}",
                if d.is_finite() { format!("{d:.2e}") } else { "an unbounded amount".into() },
                method.word()
            ));
        }
    }
    let free = if n == 1 && inputs.signals.is_empty() && !first_order && !nonlinear {
        Some(free_response(
            m[(0, 0)],
            c[(0, 0)],
            k[(0, 0)],
            x0[0],
            v0[0],
            kinds[0].dim(),
        ))
    } else {
        None
    };
    let force_peaks = rec
        .probes
        .iter()
        .zip(&rec.force_peak)
        .map(|(p, (f, t))| (p.name.clone(), p.kind, *f, *t))
        .collect();
    let transmitted_peak = if rec.probes.iter().any(|p| p.ground_sign != 0.0) {
        Some(rec.transmitted_peak)
    } else {
        None
    };
    let closed_form = if n == 1
        && !nonlinear
        && x0[0] == 0.0
        && v0[0] == 0.0
        && inputs.signals.len() == 1
        && a.supports.is_empty()
    {
        duhamel_peak(
            m[(0, 0)],
            c[(0, 0)],
            k[(0, 0)],
            &inputs.signals[0].0,
            inputs.d[(0, 0)],
        )
    } else {
        None
    };
    let r = TransientResult {
        closed_form,
        force_peaks,
        transmitted_peak,
        coordinates,
        kinds,
        // Friction is always integrated by RK4 with events, whatever was asked.
        method: if nonlinear { Method::Adaptive } else { method },
        hold,
        step,
        until,
        steps: grid.len() - 1,
        peak: std::mem::take(&mut rec.peak),
        peak_time: std::mem::take(&mut rec.peak_time),
        samples: std::mem::take(&mut rec.samples),
        history: std::mem::take(&mut rec.history),
        trace: rec.trace.take(),
        free,
        friction_decay: None,
        inputs: inputs.names.clone(),
        notes,
        energy_drift,
        untrusted,
        step_reason,
        self_check,
    };
    let q = quantities(&r);
    Ok((r, q))
}

/// What every route of a transient run reads first: `until`, the method and its options,
/// the requested times, and each input (loads, then supports) checked finite in the run
/// and acting in it, with its breakpoints in the run.
pub(super) struct Prelude {
    until: f64,
    until_span: crate::syntax::Span,
    method: Method,
    hold: Hold,
    trace: bool,
    check: bool,
    times: Vec<f64>,
    input_breaks: Vec<Vec<f64>>,
}

fn prelude(ctx: &Context, def: &AnalysisDef) -> Result<Prelude, AnalysisError> {
    let a = ctx.assembled;
    let Some((until, until_span)) = options::quantity(def, "until", Dim::TIME, "a time", None)?
    else {
        return Err(AnalysisError::Option {
            span: def.span,
            message: "`analysis transient` needs `until`".into(),
            label: "how long?".into(),
            help: Some("e.g. `analysis transient { until = 2 s }`".into()),
        });
    };
    if until <= 0.0 || !until.is_finite() {
        return Err(AnalysisError::Option {
            span: until_span,
            message: "`until` is a positive time".into(),
            label: "not positive".into(),
            help: None,
        });
    }
    let method = options::choice(def, "method", Method::Exact)?;
    let hold = options::choice(def, "hold", Hold::Linear)?;
    let Flag(trace) = options::choice(def, "trace", Flag(false))?;
    // The self-check at half the step, unless the user turns it off (a long run whose step
    // is already known to be good): it costs twice the run.
    let Flag(check) = options::choice(def, "check", Flag(true))?;
    let times = crate::analysis::frequency::harmonic::times_option(def)?;
    if let Some(t) = times
        .iter()
        .find(|t| !(0.0..=until * (1.0 + 1e-12)).contains(*t))
    {
        return Err(AnalysisError::OutsideRun {
            span: options::span(def, "times").unwrap_or(def.span),
            message: format!(
                "`times` asks for the state at t = {} s, outside the run (0 s to `until` = {} s)",
                format_sig(*t, 4),
                format_sig(until, 4)
            ),
            label: "outside the run".into(),
            help: "lengthen `until`, or leave that time out".into(),
        });
    }
    // Each input once: an expression in t that overflows somewhere in the run would drive
    // it with inf or NaN (sampled on 4,096 points and either side of its breakpoints, it is
    // refused first); an input that acts only before the run or only after it would be
    // silently absent from the history while a closed form counts it.
    // Each input's breakpoints in the run (loads, then supports), found once: inside an
    // expression they are a 20,000-point search.
    let input_breaks: Vec<Vec<f64>> = a
        .loads
        .iter()
        .map(|l| &l.signal.signal)
        .chain(a.supports.iter().map(|s| &s.signal.signal))
        .map(|sig| sig.breakpoints_within(until))
        .collect();
    for ((sig, span, name), bps) in a
        .loads
        .iter()
        .map(|l| (&l.signal.signal, l.span, &l.element))
        .chain(
            a.supports
                .iter()
                .map(|s| (&s.signal.signal, s.span, &s.name)),
        )
        .zip(&input_breaks)
    {
        let side = 1e-9 * until;
        let probe = (0..=4096)
            .map(|i| until * i as f64 / 4096.0)
            .chain(bps.iter().flat_map(|b| [b - side, b + side]))
            .filter(|t| (0.0..=until).contains(t));
        if let Some(t) = probe
            .into_iter()
            .find(|t| !sig.at(*t).is_finite() || !sig.derivative_at(*t).is_finite())
        {
            return Err(AnalysisError::InputNotFinite {
                span,
                name: name.clone(),
                at: format!("{} s", format_sig(t, 4)),
            });
        }
        let Some((first, last)) = sig.acts_within() else {
            continue;
        };
        let (when, help) = if first > until {
            (
                format!(
                    "from t = {} s, after the run ends (`until` = {} s)",
                    format_sig(first, 4),
                    format_sig(until, 4)
                ),
                format!(
                    "lengthen `until` past {} s, or start the input earlier",
                    format_sig(first, 4)
                ),
            )
        } else if last < 0.0 || (first < 0.0 && first == last) {
            (
                format!("only before the run starts (t = {} s < 0)", format_sig(last, 4)),
                "the run starts at t = 0 from the `initial` state: give the input a time in the run, or its effect as an `initial` condition".to_string(),
            )
        } else {
            continue;
        };
        return Err(AnalysisError::OutsideRun {
            span,
            message: format!("the input {name} acts {when}: it never acts in this run"),
            label: "outside the run".into(),
            help,
        });
    }
    Ok(Prelude {
        until,
        until_span,
        method,
        hold,
        trace,
        check,
        times,
        input_breaks,
    })
}

/// The step: given, or chosen from the highest natural frequency `wmax` and every input;
/// with the reason the report gives.
fn choose_step(
    step_option: Option<(f64, crate::syntax::Span)>,
    wmax: f64,
    inputs: &Inputs,
    input_names: &[String],
    until: f64,
) -> Result<(f64, String), AnalysisError> {
    // The step: a twentieth of the shortest period, and short enough for every input; the
    // report says which of these set it.
    Ok(match step_option {
        Some((h, _)) if h > 0.0 => (h.min(until), "given (`step`)".to_string()),
        Some((_, span)) => {
            return Err(AnalysisError::Option {
                span,
                message: "`step` is a positive time".into(),
                label: "not positive".into(),
                help: None,
            })
        }
        None => {
            let mut best = if wmax > 0.0 {
                (
                    2.0 * PI / wmax / 20.0,
                    format!(
                        "a twentieth of the shortest natural period ({} s)",
                        format_sig(2.0 * PI / wmax, 4)
                    ),
                )
            } else {
                (until / 1000.0, "a thousandth of the run".to_string())
            };
            let mut take = |h: f64, why: String| {
                if h > 0.0 && h < best.0 {
                    best = (h, why);
                }
            };
            for ((sig, deriv), name) in inputs.signals.iter().zip(input_names.iter()) {
                let bps = sig.breakpoints();
                // A linear hold interpolates a curved pulse with error (pi h/t0)^2/8 of its
                // amplitude: 100 steps a half-sine keep that near 1e-4; straight pieces
                // are exact under the hold, so 10 a piece is plenty.
                let per_piece = if curved_pulse(sig) { 100.0 } else { 10.0 };
                for w in bps.windows(2) {
                    let dt = (w[1] - w[0]).abs();
                    if dt > 0.0 {
                        take(
                            dt / per_piece,
                            format!("{per_piece} steps a piece of the input {name}"),
                        );
                    }
                }
                // The linear hold under-reads a sinusoid by about (w h)^2/12 of its
                // amplitude: 100 steps a forcing period keep that near 3e-4 (20 left ~1 %).
                if let Some(wf) = max_frequency(sig) {
                    take(
                        2.0 * PI / wf / 100.0,
                        format!("100 steps a period of the input {name}"),
                    );
                } else if !curved_pulse(sig) {
                    // Any other input (an expression in t, a periodic shape, a support's
                    // velocity or acceleration): its own curvature, sampled.
                    let order = match sig {
                        Signal::Derivative { .. } => 0,
                        _ => u8::from(*deriv),
                    };
                    if let Some(h) = curvature_step(sig, order, until, &inputs.breakpoints) {
                        take(
                            h,
                            format!(
                                "the curvature of the input {name} ({}), for a linear-hold error under {HOLD_TOL:e} of its size",
                                sig.form()
                            ),
                        );
                    }
                }
            }
            if until / 10.0 < best.0 {
                best = (until / 10.0, "a tenth of the run".to_string());
            }
            best
        }
    })
}

// The most steps a run takes (the self-check at half the step takes twice as many).
use crate::limits::MAX_STEPS;

/// A pulse whose shape is not straight between its breakpoints.
fn curved_pulse(s: &Signal) -> bool {
    use crate::eval::signal::PulseShape;
    match s {
        Signal::Pulse { shape, .. } => *shape == PulseShape::HalfSine,
        Signal::Scaled { signal, .. } => curved_pulse(signal),
        Signal::Sum { parts } => parts.iter().any(curved_pulse),
        _ => false,
    }
}

fn max_frequency(s: &Signal) -> Option<f64> {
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
fn time_grid(h: f64, until: f64, breakpoints: &[f64], times: &[f64]) -> Vec<f64> {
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

fn sparse(v: &[f64]) -> Vec<(usize, f64)> {
    v.iter()
        .enumerate()
        .filter(|(_, x)| **x != 0.0)
        .map(|(i, x)| (i, *x))
        .collect()
}

/// The extremum of the cubic Hermite interpolant of (f, f') between two samples, when f'
/// changes sign there: (time, |value|).
pub(super) fn hermite_peak(
    t0: f64,
    f0: f64,
    d0: f64,
    t1: f64,
    f1: f64,
    d1: f64,
) -> Option<(f64, f64)> {
    let h = t1 - t0;
    if d0 * d1 >= 0.0 || h <= 0.0 {
        return None;
    }
    let (p0, m0, p1, m1) = (f0, h * d0, f1, h * d1);
    // p'(s) = a s^2 + b s + c on s in (0, 1)
    let a = 6.0 * p0 + 3.0 * m0 - 6.0 * p1 + 3.0 * m1;
    let b = -6.0 * p0 - 4.0 * m0 + 6.0 * p1 - 2.0 * m1;
    let c = m0;
    // At most two roots; a fixed array keeps this off the allocator (it runs every step).
    let mut roots = [f64::NAN; 2];
    if a.abs() < 1e-300 {
        if b != 0.0 {
            roots[0] = -c / b;
        }
    } else {
        // The cancellation-free form (Press et al., Numerical Recipes, sec. 5.6): with
        // a near zero (a turning point on an almost straight velocity) the textbook
        // (-b -+ sqrt(disc)) / 2a loses every digit of the small root to round-off.
        let disc = b * b - 4.0 * a * c;
        if disc >= 0.0 {
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            roots[0] = q / a;
            if q != 0.0 {
                roots[1] = c / q;
            }
        }
    }
    roots
        .into_iter()
        .filter(|r| *r > 0.0 && *r < 1.0)
        .map(|r| {
            let (s2, s3) = (r * r, r * r * r);
            let val = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
                + (s3 - 2.0 * s2 + r) * m0
                + (-2.0 * s3 + 3.0 * s2) * p1
                + (s3 - s2) * m1;
            (t0 + r * h, val.abs())
        })
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Springs and dampers whose force is followed through the run: F = k (d.x + s y) +
/// c (d.v + s y'), and the force into ground and supports (tension on a grounded `from`
/// end pulls the ground along +, on a grounded `to` end along -).
struct Probe {
    name: String,
    kind: CoordKind,
    k: f64,
    c: f64,
    /// The deflection's coefficients on the dynamic coordinates, nonzeros only.
    d: Vec<(usize, f64)>,
    support: Option<(Signal, f64)>,
    /// +1 or -1 when the element is tied to ground or a support, 0 otherwise.
    ground_sign: f64,
}

/// Walks the inputs' sorted breakpoints along the (increasing) step ends: only there can a
/// load jump, so elsewhere a step's end value is the next step's start value.
struct Breaks {
    at: Vec<f64>,
    next: usize,
}

impl Breaks {
    fn new(inputs: &Inputs) -> Breaks {
        let mut at = inputs.breakpoints.clone();
        at.sort_by(|a, b| a.total_cmp(b));
        Breaks { at, next: 0 }
    }

    /// Whether t (within tol) is a breakpoint; calls must come in increasing t.
    fn is_break(&mut self, t: f64, tol: f64) -> bool {
        while self.at.get(self.next).is_some_and(|b| *b < t - tol) {
            self.next += 1;
        }
        self.at
            .get(self.next)
            .is_some_and(|b| (*b - t).abs() <= tol)
    }
}

/// Collects peaks, requested samples, the decimated history and the trace.
struct Recorder {
    peak: Vec<f64>,
    peak_time: Vec<f64>,
    samples: Vec<Sample>,
    wanted: Vec<f64>,
    history: Vec<(f64, Vec<f64>, Vec<f64>)>,
    every: usize,
    count: usize,
    trace: Option<Vec<Sample>>,
    /// The next requested sample time not yet reached (`wanted` is sorted).
    next_wanted: usize,
    /// The last recorded step: its time and state (the run's final state once done).
    prev_t: Option<f64>,
    /// The last recorded (x, v) per coordinate, interleaved: copied element by element, which
    /// for a small model beats a library copy call per array and step.
    prev_xv: Vec<(f64, f64)>,
    /// The state just before a jump at the next recorded time (x(t-), v(t-)): the step that
    /// ends there is interpolated to its left limit, not across the jump.
    left: Option<(Vec<f64>, Vec<f64>)>,
    probes: Vec<Probe>,
    /// The probes laid out flat for the per-step loop, built at the first record.
    flat: Option<FlatProbes>,
    force_peak: Vec<(f64, f64)>,
    transmitted_peak: (f64, f64),
    /// Last step's (F, dF/dt) per probe, valid once `prev_t` is set.
    prev_forces: Vec<(f64, f64)>,
    prev_transmitted: (f64, f64),
    /// A progress bar for long runs (shown after a second on a terminal), ticked every
    /// 4,096 steps so a short step costs nothing for it.
    progress: crate::progress::Progress,
}

/// The probes' deflections as one compressed row set (coefficients of probe j at
/// `start[j]..start[j + 1]`) beside their k, c and ground signs: the per-step loop reads
/// contiguous arrays only.
struct FlatProbes {
    start: Vec<usize>,
    idx: Vec<usize>,
    val: Vec<f64>,
    k: Vec<f64>,
    c: Vec<f64>,
    ground: Vec<f64>,
    /// Probes whose deflection includes a support's motion (evaluated apart).
    with_support: Vec<usize>,
    /// When every deflection has at most two terms (springs and dampers between two
    /// coordinates or to ground, the usual case), the terms in fixed pairs (a missing one
    /// has coefficient 0): the force loop then has no inner loop and no branch.
    pairs: Option<Vec<([usize; 2], [f64; 2])>>,
    /// This step's (F, dF/dt) per probe.
    now: Vec<(f64, f64)>,
    /// No probe has a damping coefficient: the accelerations are not needed.
    springs_only: bool,
}

impl FlatProbes {
    fn of(probes: &[Probe]) -> FlatProbes {
        let mut f = FlatProbes {
            start: vec![0],
            idx: Vec::new(),
            val: Vec::new(),
            k: Vec::new(),
            c: Vec::new(),
            ground: Vec::new(),
            with_support: Vec::new(),
            pairs: None,
            now: vec![(0.0, 0.0); probes.len()],
            springs_only: probes.iter().all(|p| p.c == 0.0),
        };
        if probes.iter().all(|p| p.d.len() <= 2 && p.support.is_none()) {
            f.pairs = Some(
                probes
                    .iter()
                    .map(|p| match p.d.as_slice() {
                        [(i, a), (j, b)] => ([*i, *j], [*a, *b]),
                        [(i, a)] => ([*i, *i], [*a, 0.0]),
                        _ => ([0, 0], [0.0, 0.0]),
                    })
                    .collect(),
            );
        }
        for (j, p) in probes.iter().enumerate() {
            for &(i, v) in &p.d {
                f.idx.push(i);
                f.val.push(v);
            }
            f.start.push(f.idx.len());
            f.k.push(p.k);
            f.c.push(p.c);
            f.ground.push(p.ground_sign);
            if p.support.is_some() {
                f.with_support.push(j);
            }
        }
        f
    }
}

impl Recorder {
    fn new(n: usize, grid: &[f64], wanted: &[f64], trace: bool) -> Recorder {
        Recorder {
            peak: vec![0.0; n],
            peak_time: vec![0.0; n],
            samples: Vec::new(),
            wanted: {
                let mut w = wanted.to_vec();
                w.sort_by(|a, b| a.total_cmp(b));
                w
            },
            history: Vec::new(),
            // Up to 4,000 history points, fewer on a large model so the history stays
            // within ~2 million numbers (16 MB): enough for any plot.
            every: (grid.len() / (2_000_000 / (2 * n).max(1)).clamp(100, 4000)).max(1),
            count: 0,
            trace: if trace { Some(Vec::new()) } else { None },
            next_wanted: 0,
            prev_t: None,
            prev_xv: Vec::new(),
            left: None,
            probes: Vec::new(),
            flat: None,
            force_peak: Vec::new(),
            transmitted_peak: (0.0, 0.0),
            prev_forces: Vec::new(),
            prev_transmitted: (0.0, 0.0),
            progress: crate::progress::Progress::new("transient", grid.len()),
        }
    }

    /// The state just before a jump at the time about to be recorded.
    fn before_jump(&mut self, x: &[f64], v: &[f64]) {
        self.left = Some((x.to_vec(), v.to_vec()));
    }

    fn record(&mut self, t: f64, x: &[f64], v: &[f64], acc: &[f64]) {
        // A peak between two steps: where the velocity changes sign, the cubic Hermite
        // interpolant of (x, v) at both ends locates it to O(h^4).
        // One pass over the coordinates: the turning point between the steps, this step's
        // |x|, and the state kept for the next step.
        let first = self.prev_t.is_none();
        let t_prev = self.prev_t.replace(t);
        self.prev_xv.resize(x.len(), (0.0, 0.0));
        let t0 = t_prev.unwrap_or(t);
        if let Some((xl, vl)) = self.left.take() {
            // The step's end before the jump: its turning point and its end value.
            for (i, p) in self.prev_xv.iter().enumerate() {
                let (x0, v0) = *p;
                let (x1, v1) = (xl[i], vl[i]);
                let mut best = (x1.abs(), t);
                if !first && v0 * v1 < 0.0 {
                    if let Some((tp, val)) = hermite_peak(t0, x0, v0, t, x1, v1) {
                        best = best.max_by_value((val, tp));
                    }
                }
                if best.0 > self.peak[i] {
                    (self.peak[i], self.peak_time[i]) = best;
                }
            }
            // After the jump the state starts afresh at t: no interval to interpolate.
            for (p, (&xi, &vi)) in self.prev_xv.iter_mut().zip(x.iter().zip(v)) {
                *p = (xi, vi);
            }
        }
        for ((p, (&xi, &vi)), (peak, peak_t)) in self
            .prev_xv
            .iter_mut()
            .zip(x.iter().zip(v))
            .zip(self.peak.iter_mut().zip(self.peak_time.iter_mut()))
        {
            let (x0, v0) = *p;
            // The sign test first: most steps have no turning point to locate.
            if !first && v0 * vi < 0.0 {
                if let Some((tp, val)) = hermite_peak(t0, x0, v0, t, xi, vi) {
                    if val > *peak {
                        (*peak, *peak_t) = (val, tp);
                    }
                }
            }
            if xi.abs() > *peak || !xi.is_finite() {
                *peak = if xi.is_finite() {
                    xi.abs()
                } else {
                    f64::INFINITY
                };
                *peak_t = t;
            }
            *p = (xi, vi);
        }
        if !self.probes.is_empty() && self.flat.is_none() {
            self.flat = Some(FlatProbes::of(&self.probes));
            self.prev_forces = vec![(0.0, 0.0); self.probes.len()];
        }
        if let Some(fp) = &mut self.flat {
            let a = acc;
            // Pass 1, every probe's (F, dF/dt) into `now`; pass 2, their peaks.
            match &fp.pairs {
                // Springs alone (no damper probe) need no accelerations.
                Some(pairs) if fp.springs_only => {
                    for ((o, (i, p)), k) in fp.now.iter_mut().zip(pairs).zip(&fp.k) {
                        let dx = p[0] * x[i[0]] + p[1] * x[i[1]];
                        let dv = p[0] * v[i[0]] + p[1] * v[i[1]];
                        *o = (k * dx, k * dv);
                    }
                }
                Some(pairs) => {
                    for (((o, (i, p)), k), c) in fp.now.iter_mut().zip(pairs).zip(&fp.k).zip(&fp.c)
                    {
                        let dx = p[0] * x[i[0]] + p[1] * x[i[1]];
                        let dv = p[0] * v[i[0]] + p[1] * v[i[1]];
                        let da = p[0] * a[i[0]] + p[1] * a[i[1]];
                        *o = (k * dx + c * dv, k * dv + c * da);
                    }
                }
                // The general form: any number of terms, supports' motion included.
                None => {
                    let mut s = 0; // index into the support probes
                    for j in 0..fp.k.len() {
                        let (mut dx, mut dv, mut da) = (0.0, 0.0, 0.0);
                        for q in fp.start[j]..fp.start[j + 1] {
                            let (i, p) = (fp.idx[q], fp.val[q]);
                            dx += p * x[i];
                            dv += p * v[i];
                            da += p * a[i];
                        }
                        if fp.with_support.get(s) == Some(&j) {
                            s += 1;
                            if let Some((sig, sc)) = &self.probes[j].support {
                                dx += sc * sig.at(t);
                                dv += sc * sig.derivative_at(t);
                                da += sc * sig.derivative_of_order(2, t);
                            }
                        }
                        let (k, c) = (fp.k[j], fp.c[j]);
                        fp.now[j] = (k * dx + c * dv, k * dv + c * da);
                    }
                }
            }
            let mut transmitted = (0.0, 0.0);
            for ((&(f, df), &(f0, df0)), (fpeak, g)) in fp
                .now
                .iter()
                .zip(&self.prev_forces)
                .zip(self.force_peak.iter_mut().zip(&fp.ground))
            {
                let mut best = (f.abs(), t);
                if df0 * df < 0.0 {
                    if let Some((tp, val)) =
                        t_prev.and_then(|t0| hermite_peak(t0, f0, df0, t, f, df))
                    {
                        if val > best.0 {
                            best = (val, tp);
                        }
                    }
                }
                if best.0 > fpeak.0 {
                    *fpeak = best;
                }
                transmitted.0 += g * f;
                transmitted.1 += g * df;
            }
            std::mem::swap(&mut self.prev_forces, &mut fp.now);
            let mut best = (transmitted.0.abs(), t);
            if let Some(t0) = t_prev.filter(|_| !first) {
                let (f0, df0) = self.prev_transmitted;
                if let Some((tp, val)) = hermite_peak(t0, f0, df0, t, transmitted.0, transmitted.1)
                {
                    if val > best.0 {
                        best = (val, tp);
                    }
                }
            }
            if best.0 > self.transmitted_peak.0 {
                self.transmitted_peak = best;
            }
            self.prev_transmitted = transmitted;
        }
        // Steps come in increasing time, so one cursor walks the sorted requests.
        let tol = 1e-9 * t.abs().max(1e-12);
        let mut want = false;
        while let Some(&w) = self.wanted.get(self.next_wanted) {
            if w < t - tol {
                self.next_wanted += 1;
            } else {
                want = (w - t).abs() <= tol;
                break;
            }
        }
        if want {
            self.samples.push(Sample {
                t,
                x: x.to_vec(),
                v: v.to_vec(),
                a: acc.to_vec(),
            });
        }
        if self.count.is_multiple_of(self.every) {
            self.history.push((t, x.to_vec(), v.to_vec()));
        }
        if let Some(tr) = &mut self.trace {
            if tr.len() < 20_000 {
                tr.push(Sample {
                    t,
                    x: x.to_vec(),
                    v: v.to_vec(),
                    a: acc.to_vec(),
                });
            }
        }
        self.count += 1;
        if self.count.is_multiple_of(4096) {
            self.progress.tick(self.count);
        }
    }

    /// Whether `record` at t keeps a sample (a requested time): without a damper probe or a
    /// trace, the only step that reads the accelerations.
    fn wants_sample(&self, t: f64) -> bool {
        let tol = 1e-9 * t.abs().max(1e-12);
        self.wanted[self.next_wanted.min(self.wanted.len())..]
            .iter()
            .find(|w| **w >= t - tol)
            .is_some_and(|w| (w - t).abs() <= tol)
    }

    /// The state at the last recorded step.
    fn last(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.prev_t.map(|_| self.prev_xv.iter().copied().unzip())
    }
}

/// Newmark's view of M, C, K: banded (with M's Cholesky factor) when the band is narrow,
/// otherwise dense with M^-1. One value per run, so the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum System {
    Band {
        m: crate::numerics::banded::Band,
        c: crate::numerics::banded::Band,
        k: crate::numerics::banded::Band,
        m_factor: crate::numerics::banded::Band,
    },
    Dense {
        minv: Mat<f64>,
    },
}

fn minv_of(m: &Mat<f64>) -> Result<Mat<f64>, String> {
    let n = m.nrows();
    let llt = m
        .llt(Side::Lower)
        .map_err(|_| "the mass matrix is singular".to_string())?;
    Ok(llt.solve(Mat::<f64>::identity(n, n)))
}

fn accel(minv: &Mat<f64>, c: &Mat<f64>, k: &Mat<f64>, f: &[f64], x: &[f64], v: &[f64]) -> Vec<f64> {
    let n = x.len();
    let r: Vec<f64> = (0..n)
        .map(|i| {
            f[i] - (0..n)
                .map(|j| c[(i, j)] * v[j] + k[(i, j)] * x[j])
                .sum::<f64>()
        })
        .collect();
    (0..n)
        .map(|i| (0..n).map(|j| minv[(i, j)] * r[j]).sum())
        .collect()
}

/// The exact method mode by mode (proportional damping): each q_r'' + d_r q_r' + w_r^2 q_r =
/// phi_r^T F(t) advanced by its own 2x2 exact discretization; x = Phi q rebuilt a block of
/// steps at a time as one matrix product (the per-step reconstruction dominates otherwise).
#[allow(clippy::too_many_arguments)]
fn exact_modal(
    eig: &crate::analysis::eigen::modes::Eigen,
    d: &[f64],
    m: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    hold: Hold,
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) {
    let phi = &eig.phi_full;
    let (n, nm) = (phi.nrows(), phi.ncols());
    let nu = inputs.d.ncols();
    let bm = phi.transpose() * &inputs.d;
    let x0m = Mat::<f64>::from_fn(n, 1, |i, _| x0[i]);
    let v0m = Mat::<f64>::from_fn(n, 1, |i, _| v0[i]);
    let q0 = phi.transpose() * (m * &x0m);
    let qd0 = phi.transpose() * (m * &v0m);
    let mut q: Vec<f64> = (0..nm).map(|r| q0[(r, 0)]).collect();
    let mut qd: Vec<f64> = (0..nm).map(|r| qd0[(r, 0)]).collect();
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    // Mass-normalized modes: q = Phi^T M x, so a jump (dx, dv) moves q by Phi^T M dx.
    let kick = |q: &mut Vec<f64>, qd: &mut Vec<f64>, t: f64| {
        if let Some(j) = jump_now(inputs, t, eps) {
            let mdx = Mat::<f64>::from_fn(n, 1, |i, _| j.dx[i]);
            let mdv = Mat::<f64>::from_fn(n, 1, |i, _| j.dv[i]);
            let (px, pv) = (phi.transpose() * (m * &mdx), phi.transpose() * (m * &mdv));
            for r in 0..q.len() {
                q[r] += px[(r, 0)];
                qd[r] += pv[(r, 0)];
            }
        }
    };
    // Per mode and step length: Phi_r (2x2) and Gamma_1, Gamma_2 (2 x nu each), row-major.
    type ModalDiscrete = (f64, Vec<[f64; 4]>, Vec<Vec<f64>>, Vec<Vec<f64>>);
    let mut cache: Vec<ModalDiscrete> = Vec::new();
    let discretize = |cache: &mut Vec<ModalDiscrete>, h: f64| -> usize {
        if let Some(i) = cache
            .iter()
            .position(|(hh, ..)| (hh - h).abs() <= 1e-12 * h)
        {
            return i;
        }
        let size = 2 + 2 * nu;
        let mut phis = Vec::with_capacity(nm);
        let mut g1s = Vec::with_capacity(nm);
        let mut g2s = Vec::with_capacity(nm);
        for r in 0..nm {
            let mut big = Mat::<f64>::zeros(size, size);
            big[(0, 1)] = h;
            big[(1, 0)] = -eig.lambdas[r] * h;
            big[(1, 1)] = -d[r] * h;
            for j in 0..nu {
                big[(1, 2 + j)] = bm[(r, j)] * h;
                big[(2 + j, 2 + nu + j)] = 1.0;
            }
            let e = expm(&big);
            phis.push([e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]]);
            g1s.push(
                (0..2)
                    .flat_map(|i| (0..nu).map(move |j| (i, j)))
                    .map(|(i, j)| e[(i, 2 + j)])
                    .collect(),
            );
            g2s.push(
                (0..2)
                    .flat_map(|i| (0..nu).map(move |j| (i, j)))
                    .map(|(i, j)| e[(i, 2 + nu + j)])
                    .collect(),
            );
        }
        cache.push((h, phis, g1s, g2s));
        cache.len() - 1
    };
    let block = 64usize;
    let mut qx = Mat::<f64>::zeros(nm, block);
    let mut qv = Mat::<f64>::zeros(nm, block);
    let mut qa = Mat::<f64>::zeros(nm, block);
    let mut times = Vec::with_capacity(block);
    let modal_accel = |q: &[f64], qd: &[f64], u: &[f64], r: usize| -> f64 {
        let p: f64 = (0..nu).map(|j| bm[(r, j)] * u[j]).sum();
        p - eig.lambdas[r] * q[r] - d[r] * qd[r]
    };
    let flush =
        |qx: &Mat<f64>, qv: &Mat<f64>, qa: &Mat<f64>, times: &mut Vec<f64>, rec: &mut Recorder| {
            let cols = times.len();
            if cols == 0 {
                return;
            }
            let x = phi * qx.subcols(0, cols);
            let v = phi * qv.subcols(0, cols);
            let a = phi * qa.subcols(0, cols);
            for (j, t) in times.iter().enumerate() {
                let xs: Vec<f64> = (0..n).map(|i| x[(i, j)]).collect();
                let vs: Vec<f64> = (0..n).map(|i| v[(i, j)]).collect();
                let accs: Vec<f64> = (0..n).map(|i| a[(i, j)]).collect();
                rec.record(*t, &xs, &vs, &accs);
            }
            times.clear();
        };
    let push = |t: f64,
                q: &[f64],
                qd: &[f64],
                u: &[f64],
                qx: &mut Mat<f64>,
                qv: &mut Mat<f64>,
                qa: &mut Mat<f64>,
                times: &mut Vec<f64>| {
        let j = times.len();
        for r in 0..nm {
            qx[(r, j)] = q[r];
            qv[(r, j)] = qd[r];
            qa[(r, j)] = modal_accel(q, qd, u, r);
        }
        times.push(t);
    };
    kick(&mut q, &mut qd, grid[0]);
    let u0 = inputs.u(grid[0]);
    push(grid[0], &q, &qd, &u0, &mut qx, &mut qv, &mut qa, &mut times);
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        let idx = discretize(&mut cache, h);
        let (_, phis, g1s, g2s) = &cache[idx];
        let ua = match hold {
            Hold::Midpoint => inputs.u(0.5 * (t0 + t1)),
            _ => inputs.u_after(t0, h),
        };
        let ub = inputs.u_before(t1, h);
        for r in 0..nm {
            let p = &phis[r];
            let (g1, g2) = (&g1s[r], &g2s[r]);
            let mut nq = p[0] * q[r] + p[1] * qd[r];
            let mut nqd = p[2] * q[r] + p[3] * qd[r];
            for j in 0..nu {
                let (a0, a1) = match hold {
                    Hold::Linear => (
                        (g1[j] - g2[j]) * ua[j] + g2[j] * ub[j],
                        (g1[nu + j] - g2[nu + j]) * ua[j] + g2[nu + j] * ub[j],
                    ),
                    _ => (g1[j] * ua[j], g1[nu + j] * ua[j]),
                };
                nq += a0;
                nqd += a1;
            }
            q[r] = nq;
            qd[r] = nqd;
        }
        kick(&mut q, &mut qd, t1);
        if times.len() == block {
            flush(&qx, &qv, &qa, &mut times, rec);
        }
        push(t1, &q, &qd, &ub, &mut qx, &mut qv, &mut qa, &mut times);
    }
    flush(&qx, &qv, &qa, &mut times, rec);
}

#[allow(clippy::too_many_arguments)]
fn exact(
    first_order: &[usize],
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    hold: Hold,
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) -> Result<(), String> {
    let n = x0.len();
    let ss =
        state_space(m, c, k, first_order).map_err(|_| "the mass matrix is singular".to_string())?;
    let s = ss.size();
    let nu = inputs.d.ncols();
    let (na, ia, ib) = (
        ss.inertial.len(),
        ss.inertial.clone(),
        ss.first_order.clone(),
    );
    let bu = &ss.b * &inputs.d;
    // A sinusoidal input (a harmonic, an unbalance at its own speed, a harmonic support's
    // velocity) becomes two oscillator states, p = sin(w t + phase) and q = cos(w t + phase)
    // with p' = w q, q' = -w p, appended to the state: the exponential then carries it
    // exactly over any step, and no sine is evaluated per step. Only under the default
    // linear hold: `hold = constant` and `midpoint` keep the textbook's sampled input.
    let oscillators: Vec<(usize, f64, f64, f64)> = if hold == Hold::Linear {
        inputs
            .signals
            .iter()
            .enumerate()
            .filter_map(|(j, (sig, deriv))| sinusoid(sig, *deriv).map(|(a, w, ph)| (j, a, w, ph)))
            .collect()
    } else {
        Vec::new()
    };
    // The inputs still sampled at the step ends.
    let held: Vec<usize> = (0..nu)
        .filter(|j| !oscillators.iter().any(|o| o.0 == *j))
        .collect();
    let (no, nh) = (oscillators.len(), held.len());
    let sa = s + 2 * no;
    let a_aug = Mat::<f64>::from_fn(sa, sa, |i, j| {
        if i < s && j < s {
            ss.a[(i, j)]
        } else if i < s {
            // the p column of oscillator (j - s) / 2 drives like its input
            let o = (j - s) / 2;
            if (j - s) % 2 == 0 {
                bu[(i, oscillators[o].0)] * oscillators[o].1
            } else {
                0.0
            }
        } else if j >= s && (i - s) / 2 == (j - s) / 2 {
            let w = oscillators[(i - s) / 2].2;
            match ((i - s) % 2, (j - s) % 2) {
                (0, 1) => w,
                (1, 0) => -w,
                _ => 0.0,
            }
        } else {
            0.0
        }
    });
    let b_held = Mat::<f64>::from_fn(sa, nh, |i, j| if i < s { bu[(i, held[j])] } else { 0.0 });
    let set_oscillators = |z: &mut [f64], t: f64| {
        for (o, &(_, _, w, ph)) in oscillators.iter().enumerate() {
            let (sn, cs) = (w * t + ph).sin_cos();
            z[s + 2 * o] = sn;
            z[s + 2 * o + 1] = cs;
        }
    };
    let held_into = |t: f64, out: &mut [f64]| {
        for (o, &j) in out.iter_mut().zip(&held) {
            let (sig, deriv) = &inputs.signals[j];
            *o = if *deriv {
                sig.derivative_at(t)
            } else {
                sig.at(t)
            };
        }
    };
    let mut z = vec![0.0; sa];
    for (p, &i) in ia.iter().enumerate() {
        z[p] = x0[i];
        z[na + p] = v0[i];
    }
    for (p, &i) in ib.iter().enumerate() {
        z[2 * na + p] = x0[i];
    }
    set_oscillators(&mut z, grid[0]);
    // Buffers reused every step: the hot loop allocates nothing.
    let unpack = |z: &[f64], x: &mut [f64], v: &mut [f64]| {
        for (p, &i) in ia.iter().enumerate() {
            x[i] = z[p];
            v[i] = z[na + p];
        }
        for (p, &i) in ib.iter().enumerate() {
            x[i] = z[2 * na + p];
        }
    };
    // A first-order state's rate x_b' = A_b z + B_b u (its rows of the state equation):
    // reported as its velocity, which the state does not carry.
    let fo_rows: Vec<f64> = (0..ib.len())
        .flat_map(|p| (0..sa).map(move |j| (p, j)))
        .map(|(p, j)| a_aug[(2 * na + p, j)])
        .collect();
    let fo_b: Vec<f64> = (0..ib.len())
        .flat_map(|p| (0..nh).map(move |j| (p, j)))
        .map(|(p, j)| b_held[(2 * na + p, j)])
        .collect();
    let rates = |z: &[f64], u: &[f64], v: &mut [f64]| {
        for (p, &i) in ib.iter().enumerate() {
            let zr = &fo_rows[p * sa..(p + 1) * sa];
            let ur = &fo_b[p * nh..(p + 1) * nh];
            v[i] = zr.iter().zip(z).map(|(a, b)| a * b).sum::<f64>()
                + ur.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        }
    };
    let a_rows: Vec<f64> = (0..na)
        .flat_map(|p| (0..sa).map(move |j| (p, j)))
        .map(|(p, j)| a_aug[(na + p, j)])
        .collect();
    let b_rows: Vec<f64> = (0..na)
        .flat_map(|p| (0..nh).map(move |j| (p, j)))
        .map(|(p, j)| b_held[(na + p, j)])
        .collect();
    let accel_of = |z: &[f64], u: &[f64], out: &mut [f64]| {
        // z' = A z + B u; the acceleration is the v_a part.
        for (p, &i) in ia.iter().enumerate() {
            let zr = &a_rows[p * sa..(p + 1) * sa];
            let ur = &b_rows[p * nh..(p + 1) * nh];
            out[i] = zr.iter().zip(z).map(|(a, b)| a * b).sum::<f64>()
                + ur.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        }
    };
    // Discretizations by step length (a few distinct ones: the uniform step and the cuts),
    // flattened row-major: Phi (sa x sa), and the held inputs' gains at the step's start
    // and end.
    let mut cache: Vec<Discrete> = Vec::new();
    // The state's rows and the acceleration's, padded to whole SIMD lanes.
    let padded = (sa + na).div_ceil(4) * 4;
    let discretize = |cache: &mut Vec<Discrete>, last: usize, h: f64| -> usize {
        // Most steps have the last step's length: test that one first.
        if cache
            .get(last)
            .is_some_and(|d| (d.h - h).abs() <= 1e-12 * h)
        {
            return last;
        }
        if let Some(i) = cache.iter().position(|d| (d.h - h).abs() <= 1e-12 * h) {
            return i;
        }
        let size = sa + 2 * nh;
        let mut big = Mat::<f64>::zeros(size, size);
        for i in 0..sa {
            for j in 0..sa {
                big[(i, j)] = a_aug[(i, j)] * h;
            }
            for j in 0..nh {
                big[(i, sa + j)] = b_held[(i, j)] * h;
            }
        }
        for j in 0..nh {
            big[(sa + j, sa + nh + j)] = 1.0;
        }
        let e = expm(&big);
        // Linear hold: z1 = Phi z0 + (G1 - G2) u0 + G2 u1; a held input: Phi z0 + G1 u0.
        let gains = |i: usize, j: usize| {
            let (g1, g2) = (e[(i, sa + j)], e[(i, sa + nh + j)]);
            match hold {
                Hold::Linear => (g1 - g2, g2),
                _ => (g1, 0.0),
            }
        };
        // Rows sa.. give the step end's acceleration in the same pass: a1 = A_v z1 + B_v u1
        // = (A_v Phi) z0 + (A_v Ga) u0 + (A_v Gb + B_v) u1, A_v and B_v the velocity rows.
        let rows = sa + na;
        let mut phi = vec![0.0; rows * sa];
        let mut ga = vec![0.0; rows * nh];
        let mut gb = vec![0.0; rows * nh];
        for i in 0..sa {
            for j in 0..sa {
                phi[i * sa + j] = e[(i, j)];
            }
            for j in 0..nh {
                (ga[i * nh + j], gb[i * nh + j]) = gains(i, j);
            }
        }
        for p in 0..na {
            let av = &a_rows[p * sa..(p + 1) * sa];
            let r = sa + p;
            for j in 0..sa {
                phi[r * sa + j] = (0..sa).map(|l| av[l] * phi[l * sa + j]).sum();
            }
            for j in 0..nh {
                ga[r * nh + j] = (0..sa).map(|l| av[l] * ga[l * nh + j]).sum();
                gb[r * nh + j] =
                    (0..sa).map(|l| av[l] * gb[l * nh + j]).sum::<f64>() + b_rows[p * nh + j];
            }
        }
        // Stored column-major (transposed): the step is then a sum of columns scaled by the
        // state, whose rows accumulate independently (vectorizable), instead of one serial
        // dot product per row.
        // Columns padded with zero rows to a multiple of 4, so each is whole SIMD lanes.
        let transpose = |m: &[f64], cols: usize| -> Vec<f64> {
            let mut t = vec![0.0; cols * padded];
            for i in 0..rows {
                for j in 0..cols {
                    t[j * padded + i] = m[i * cols + j];
                }
            }
            t
        };
        cache.push(Discrete {
            h,
            phi: transpose(&phi, sa),
            ga: transpose(&ga, nh),
            gb: transpose(&gb, nh),
        });
        cache.len() - 1
    };
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let kick = |z: &mut Vec<f64>, t: f64, rec: &mut Recorder| -> bool {
        match jump_now(inputs, t, eps) {
            Some(j) => {
                let (mut xl, mut vl) = (vec![0.0; n], vec![0.0; n]);
                unpack(z, &mut xl, &mut vl);
                rec.before_jump(&xl, &vl);
                for (p, &i) in ia.iter().enumerate() {
                    z[p] += j.dx[i];
                    z[na + p] += j.dv[i];
                }
                for (p, &i) in ib.iter().enumerate() {
                    z[2 * na + p] += j.dx[i];
                }
                true
            }
            None => false,
        }
    };
    let (mut x, mut v, mut acc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut ua, mut ub) = (vec![0.0; nh], vec![0.0; nh]);
    kick(&mut z, grid[0], rec);
    held_into(grid[0], &mut ua);
    unpack(&z, &mut x, &mut v);
    rates(&z, &ua, &mut v);
    accel_of(&z, &ua, &mut acc);
    rec.record(grid[0], &x, &v, &acc);
    let mut znew = vec![0.0; padded];
    let has_impulses = !inputs.jumps.is_empty();
    // Without first-order states the state is [x; v] in coordinate order: record reads it
    // in place.
    let in_place = ib.is_empty() && ia.iter().enumerate().all(|(p, &i)| p == i);
    // Between breakpoints the inputs are continuous, so a step's start value is the last
    // step's end value: one evaluation per step instead of two.
    let mut breaks = Breaks::new(inputs);
    let mut carried = false;
    let mut idx = 0;
    // The state buffers carry the acceleration rows too, so the two swap every step.
    z.resize(padded, 0.0);
    for (step, w) in grid.windows(2).enumerate() {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        idx = discretize(&mut cache, idx, h);
        let Discrete { phi, ga, gb, .. } = &cache[idx];
        if nh > 0 {
            match hold {
                Hold::Midpoint => held_into(0.5 * (t0 + t1), &mut ua),
                _ if carried => std::mem::swap(&mut ua, &mut ub),
                _ => held_into(t0 + 1e-9 * h, &mut ua),
            }
        }
        let at_break = breaks.is_break(t1, 1e-9 * h);
        // At a breakpoint the step ends on the left limit; elsewhere the value is exact.
        if nh > 0 {
            held_into(if at_break { t1 - 1e-9 * h } else { t1 }, &mut ub);
        }
        carried = !at_break && !has_impulses;
        // One pass: the new state, then the acceleration at the step end (rows sa..).
        let rows = znew.len();
        for (o, p) in znew.iter_mut().zip(&phi[..rows]) {
            *o = p * z[0];
        }
        for (j, zj) in z[..sa].iter().enumerate().skip(1) {
            let col = &phi[j * rows..(j + 1) * rows];
            for (o, p) in znew.iter_mut().zip(col) {
                *o += p * zj;
            }
        }
        for j in 0..nh {
            let (ca, cb) = (&ga[j * rows..(j + 1) * rows], &gb[j * rows..(j + 1) * rows]);
            let (a, b) = (ua[j], ub[j]);
            for ((o, p), q) in znew.iter_mut().zip(ca).zip(cb) {
                *o += p * a + q * b;
            }
        }
        std::mem::swap(&mut z, &mut znew);
        for (p, &i) in ia.iter().enumerate() {
            acc[i] = z[sa + p];
        }
        // The oscillators are exact rotations up to round-off; re-anchoring them now and
        // then keeps that round-off from accumulating over millions of steps.
        if no > 0 && step % 256 == 255 {
            set_oscillators(&mut z, t1);
        }
        if has_impulses && kick(&mut z, t1, rec) {
            // A velocity jump changes the damping force, so the acceleration too.
            accel_of(&z, &ub, &mut acc);
        }
        if in_place {
            rec.record(t1, &z[..n], &z[n..2 * n], &acc);
        } else {
            unpack(&z, &mut x, &mut v);
            rates(&z, &ub, &mut v);
            rec.record(t1, &x, &v, &acc);
        }
    }
    Ok(())
}

/// A sinusoidal input as (amplitude, w, phase): amplitude sin(w t + phase). A derivative
/// input (a support's velocity) is A w sin(w t + phase + pi/2).
fn sinusoid(sig: &Signal, deriv: bool) -> Option<(f64, f64, f64)> {
    fn base(sig: &Signal) -> Option<(f64, f64, f64)> {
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

/// One step length's exact discretization, flattened column-major: Phi (with the
/// acceleration rows below the state's) and the input gains applied to the step's start and
/// end values.
struct Discrete {
    h: f64,
    phi: Vec<f64>,
    ga: Vec<f64>,
    gb: Vec<f64>,
}

#[allow(clippy::too_many_arguments)]
/// `bands`, when known from the assembly, spares the scan of the dense matrices.
fn newmark(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    bands: Option<crate::assembly::Bands>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) -> Result<(), String> {
    let n = x0.len();
    let nu = inputs.signals.len();
    // Average acceleration (Newmark gamma = 1/2, beta = 1/4): unconditionally stable,
    // second order, no numerical damping.
    let (gamma, beta) = (0.5, 0.25);
    // A narrow band (chains, beams) is solved banded: O(n b^2) once, O(n b) per step.
    let bw = bands.map_or_else(
        || crate::numerics::banded::bandwidth(&[m, c, k]),
        |b| b.m.max(b.kc),
    );
    let banded = n > 16 && 4 * bw < n;
    let sys = if banded {
        let mb = crate::numerics::banded::Band::from_dense(m, bw);
        let factor = mb
            .cholesky()
            .ok_or_else(|| "the mass matrix is singular".to_string())?;
        System::Band {
            m: mb,
            c: crate::numerics::banded::Band::from_dense(c, bw),
            k: crate::numerics::banded::Band::from_dense(k, bw),
            m_factor: factor,
        }
    } else {
        System::Dense { minv: minv_of(m)? }
    };
    // a = M^-1 (f - C v - K x), banded when the model is (a dense inverse would cost n^3).
    let accel_now = |f: &[f64], x: &[f64], v: &[f64]| -> Vec<f64> {
        match &sys {
            System::Band {
                c: cb,
                k: kb,
                m_factor,
                ..
            } => {
                let (mut cv, mut kx) = (vec![0.0; n], vec![0.0; n]);
                cb.matvec(v, &mut cv);
                kb.matvec(x, &mut kx);
                let mut r: Vec<f64> = (0..n).map(|i| f[i] - cv[i] - kx[i]).collect();
                m_factor.solve(&mut r);
                r
            }
            System::Dense { minv } => accel(minv, c, k, f, x, v),
        }
    };
    let mut x = x0.to_vec();
    let mut v = v0.to_vec();
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let kick = |x: &mut Vec<f64>, v: &mut Vec<f64>, t: f64, rec: &mut Recorder| -> bool {
        match jump_now(inputs, t, eps) {
            Some(j) => {
                rec.before_jump(x, v);
                for i in 0..n {
                    x[i] += j.dx[i];
                    v[i] += j.dv[i];
                }
                true
            }
            None => false,
        }
    };
    kick(&mut x, &mut v, grid[0], rec);
    let mut a = accel_now(&inputs.force(grid[0]), &x, &v);
    rec.record(grid[0], &x, &v, &a);
    // Small dense models keep K^-1 flat: a matrix-vector product per step is cheaper than
    // a triangular solve through a general factorization.
    const SMALL: usize = 64;
    let (mflat, cflat): (Vec<f64>, Vec<f64>) = if n <= SMALL {
        (
            (0..n * n).map(|p| m[(p / n, p % n)]).collect(),
            (0..n * n).map(|p| c[(p / n, p % n)]).collect(),
        )
    } else {
        (Vec::new(), Vec::new())
    };
    enum Factor {
        Inverse(Vec<f64>),
        Dense(faer::linalg::solvers::PartialPivLu<f64>),
        Band(crate::numerics::banded::Band),
    }
    let mut cache: Vec<(f64, Factor)> = Vec::new();
    let mut t1v = vec![0.0; n];
    let mut t2v = vec![0.0; n];
    let mut mv = vec![0.0; n];
    let mut cv = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut sol = vec![0.0; n];
    let mut u = vec![0.0; nu];
    let mut fa = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    let mut breaks = Breaks::new(inputs);
    let mut sines = SineCursor::new(inputs);
    // f1 of the last step is the load at this step's start unless a breakpoint is there.
    let mut carried = false;
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        // A load that jumps at t0 changes the starting acceleration.
        if !carried {
            inputs.force_into(t0 + 1e-9 * h, &mut u, &mut fa);
            inputs.force_into(t0 - 1e-9 * h, &mut u, &mut f1);
            if fa != f1 {
                a = accel_now(&fa, &x, &v);
            }
        }
        let idx = match cache.iter().position(|(hh, _)| (hh - h).abs() <= 1e-12 * h) {
            Some(i) => i,
            None => {
                let (wc, wm) = (gamma / (beta * h), 1.0 / (beta * h * h));
                let dense_khat = || k + c * faer::Scale(wc) + m * faer::Scale(wm);
                let banded_khat = match &sys {
                    System::Band {
                        m: mb,
                        c: cb,
                        k: kb,
                        ..
                    } => crate::numerics::banded::Band::combine(&[(kb, 1.0), (cb, wc), (mb, wm)]),
                    System::Dense { .. } => None,
                };
                let f = if let Some(khat) = banded_khat {
                    // A banded K^ that is not positive definite cannot come from SPD M, C,
                    // K; a general LU still gets the answer if it does.
                    match khat.cholesky() {
                        Some(l) => Factor::Band(l),
                        None => Factor::Dense(dense_khat().partial_piv_lu()),
                    }
                } else if n <= SMALL {
                    let khat = dense_khat();
                    let inv = khat.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
                    Factor::Inverse((0..n * n).map(|p| inv[(p / n, p % n)]).collect())
                } else {
                    Factor::Dense(dense_khat().partial_piv_lu())
                };
                cache.push((h, f));
                cache.len() - 1
            }
        };
        let at_break = breaks.is_break(t1, 1e-9 * h);
        // At a breakpoint the step ends on the left limit; elsewhere the value is exact.
        sines.force_into(
            inputs,
            if at_break { t1 - 1e-9 * h } else { t1 },
            &mut u,
            &mut f1,
        );
        // The step's coefficients once (a division per element would cost more than the
        // rest of the loop).
        let (c1, c2, c3) = (1.0 / (beta * h * h), 1.0 / (beta * h), 0.5 / beta - 1.0);
        let (d1, d2, d3) = (
            gamma / (beta * h),
            gamma / beta - 1.0,
            h * (gamma / (2.0 * beta) - 1.0),
        );
        // Zipped slices, not indices: no bounds checks, so the loops vectorize.
        for ((t1, t2), ((xi, vi), ai)) in t1v
            .iter_mut()
            .zip(t2v.iter_mut())
            .zip(x.iter().zip(v.iter()).zip(a.iter()))
        {
            *t1 = c1 * xi + c2 * vi + c3 * ai;
            *t2 = d1 * xi + d2 * vi + d3 * ai;
        }
        match &sys {
            System::Band { m: mb, c: cb, .. } => {
                mb.matvec(&t1v, &mut mv);
                cb.matvec(&t2v, &mut cv);
            }
            _ if n <= SMALL => {
                for i in 0..n {
                    let (mr, cr) = (&mflat[i * n..(i + 1) * n], &cflat[i * n..(i + 1) * n]);
                    mv[i] = mr.iter().zip(&t1v).map(|(a, b)| a * b).sum();
                    cv[i] = cr.iter().zip(&t2v).map(|(a, b)| a * b).sum();
                }
            }
            _ => {
                for i in 0..n {
                    mv[i] = (0..n).map(|j| m[(i, j)] * t1v[j]).sum();
                    cv[i] = (0..n).map(|j| c[(i, j)] * t2v[j]).sum();
                }
            }
        }
        for ((ri, fi), (mi, ci)) in r.iter_mut().zip(&f1).zip(mv.iter().zip(&cv)) {
            *ri = fi + mi + ci;
        }
        match &cache[idx].1 {
            Factor::Band(l) => l.solve(&mut r),
            Factor::Inverse(inv) => {
                for i in 0..n {
                    sol[i] = inv[i * n..(i + 1) * n]
                        .iter()
                        .zip(&r)
                        .map(|(a, b)| a * b)
                        .sum();
                }
                std::mem::swap(&mut r, &mut sol);
            }
            Factor::Dense(lu) => {
                let rhs = Mat::<f64>::from_fn(n, 1, |i, _| r[i]);
                let xs = lu.solve(&rhs);
                for (i, ri) in r.iter_mut().enumerate() {
                    *ri = xs[(i, 0)];
                }
            }
        }
        let (e1, e2) = (h * (1.0 - gamma), h * gamma);
        for (((xi, vi), ai), ri) in x.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).zip(&r) {
            let an = c1 * (ri - *xi) - c2 * *vi - c3 * *ai;
            *vi += e1 * *ai + e2 * an;
            *xi = *ri;
            *ai = an;
        }
        if kick(&mut x, &mut v, t1, rec) {
            a = accel_now(&f1, &x, &v);
        }
        carried = !at_break && inputs.jumps.is_empty();
        rec.record(t1, &x, &v, &a);
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn explicit(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
    rk4: bool,
) -> Result<(), String> {
    let n = x0.len();
    let minv = minv_of(m)?;
    let mut x = x0.to_vec();
    let mut v = v0.to_vec();
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let kick = |x: &mut Vec<f64>, v: &mut Vec<f64>, t: f64, rec: &mut Recorder| {
        if let Some(j) = jump_now(inputs, t, eps) {
            rec.before_jump(x, v);
            for i in 0..n {
                x[i] += j.dx[i];
                v[i] += j.dv[i];
            }
        }
    };
    kick(&mut x, &mut v, grid[0], rec);
    {
        let a0 = accel(&minv, c, k, &inputs.force(grid[0]), &x, &v);
        rec.record(grid[0], &x, &v, &a0);
    }
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + s * y).collect()
    };
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        if rk4 {
            // Classical Runge-Kutta on (x, v), the force taken at t, t + h/2 and t + h.
            let fm = inputs.force(t0 + 0.5 * h);
            let k1x = v.clone();
            let k1v = accel(&minv, c, k, &inputs.force_after(t0, h), &x, &v);
            let x2 = add(&x, &k1x, 0.5 * h);
            let v2 = add(&v, &k1v, 0.5 * h);
            let k2x = v2.clone();
            let k2v = accel(&minv, c, k, &fm, &x2, &v2);
            let x3 = add(&x, &k2x, 0.5 * h);
            let v3 = add(&v, &k2v, 0.5 * h);
            let k3x = v3.clone();
            let k3v = accel(&minv, c, k, &fm, &x3, &v3);
            let x4 = add(&x, &k3x, h);
            let v4 = add(&v, &k3v, h);
            let k4x = v4.clone();
            let k4v = accel(&minv, c, k, &inputs.force_before(t1, h), &x4, &v4);
            for i in 0..n {
                x[i] += h / 6.0 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
                v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
            }
        } else {
            // Forward Euler: x_{i+1} = x_i + h v_i, v_{i+1} = v_i + h a_i (Table 4.3).
            let a = accel(&minv, c, k, &inputs.force_after(t0, h), &x, &v);
            for i in 0..n {
                x[i] += h * v[i];
                v[i] += h * a[i];
            }
        }
        kick(&mut x, &mut v, t1, rec);
        let an = accel(&minv, c, k, &inputs.force(t1), &x, &v);
        rec.record(t1, &x, &v, &an);
    }
    Ok(())
}

/// The trapezoidal rule on the convolution integral of one DOF:
/// x_j = x_free(t_j) + sum_i alpha_i h_i F(t_i) g(t_j - t_i), alpha = 1/2 at the ends,
/// g(t) = e^(-zeta w t) sin(w_d t) / (m w_d) (SP 4.26). O(n^2), as the textbook's.
#[allow(clippy::too_many_arguments)]
fn trapezoid(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) {
    let (mm, cc, kk) = (m[(0, 0)], c[(0, 0)], k[(0, 0)]);
    let free = free_response(mm, cc, kk, x0[0], v0[0], Dim::LENGTH);
    let wn = (kk / mm).sqrt();
    let zeta = cc / (2.0 * (kk * mm).sqrt());
    let g = |t: f64| -> f64 {
        if zeta < 1.0 {
            let wd = wn * (1.0 - zeta * zeta).sqrt();
            (-zeta * wn * t).exp() * (wd * t).sin() / (mm * wd)
        } else {
            let s = wn * (zeta * zeta - 1.0).sqrt();
            if s == 0.0 {
                t * (-wn * t).exp() / mm
            } else {
                (-zeta * wn * t).exp() * (s * t).sinh() / (mm * s)
            }
        }
    };
    let gd = |t: f64| -> f64 {
        let h = 1e-7 * t.abs().max(1e-6);
        (g(t + h) - g((t - h).max(0.0))) / (t + h - (t - h).max(0.0))
    };
    let forces: Vec<f64> = grid.iter().map(|&t| inputs.force(t)[0]).collect();
    // A jump (dx, dv) at t_j superposes the free motion that starts from it.
    let jumps: Vec<(f64, FreeResponse)> = inputs
        .jumps
        .iter()
        .map(|j| {
            (
                j.t,
                free_response(mm, cc, kk, j.dx[0], j.dv[0], Dim::LENGTH),
            )
        })
        .collect();
    for (j, &tj) in grid.iter().enumerate() {
        let mut x = free.at(tj);
        let mut v = free.velocity(tj);
        for i in 0..=j {
            let w = if j == 0 {
                0.0
            } else if i == 0 {
                0.5 * (grid[1] - grid[0])
            } else if i == j {
                0.5 * (grid[j] - grid[j - 1])
            } else {
                0.5 * (grid[i + 1] - grid[i - 1])
            };
            x += w * forces[i] * g(tj - grid[i]);
            v += w * forces[i] * gd(tj - grid[i]);
        }
        for (ti, r) in &jumps {
            if *ti <= tj {
                x += r.at(tj - ti);
                v += r.velocity(tj - ti);
            }
        }
        let a = (forces[j] - cc * v - kk * x) / mm;
        rec.record(tj, &[x], &[v], &[a]);
    }
}

/// The peak of a one-DOF response from rest to a standard input, by the convolution
/// (Duhamel) integral in closed form (capabilities, pulse catalogue): a step F0 gives
/// (F0/k)(1 + e^(-zeta pi / sqrt(1 - zeta^2))); an undamped rectangular pulse 2 F0/k for
/// t0 >= Tn/2, else 2 (F0/k) sin(pi t0/Tn); an impulse I, undamped, I/(m w_n).
fn duhamel_peak(m: f64, c: f64, k: f64, sig: &Signal, scale: f64) -> Option<(f64, String)> {
    use crate::eval::signal::PulseShape;
    let (sig, scale) = match sig {
        Signal::Scaled { factor, signal } => (signal.as_ref(), scale * factor),
        other => (other, scale),
    };
    if m <= 0.0 || k <= 0.0 {
        return None;
    }
    let wn = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let tn = 2.0 * PI / wn;
    match sig {
        Signal::Step { amplitude, .. } if zeta < 1.0 => {
            let f0 = (amplitude * scale).abs();
            let over = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
            Some((
                f0 / k * (1.0 + over),
                "step: (F0/k)(1 + e^(-zeta pi/sqrt(1 - zeta^2)))".into(),
            ))
        }
        Signal::Pulse {
            shape: PulseShape::Rectangular,
            amplitude,
            duration,
            ..
        } if zeta == 0.0 => {
            let f0 = (amplitude * scale).abs();
            let a = duration / tn;
            if a >= 0.5 {
                Some((2.0 * f0 / k, "rectangular pulse, t0 >= Tn/2: 2 F0/k".into()))
            } else {
                Some((
                    2.0 * f0 / k * (PI * a).sin(),
                    "rectangular pulse, t0 < Tn/2: 2 (F0/k) sin(pi t0/Tn)".into(),
                ))
            }
        }
        Signal::Pulse {
            shape: shape @ (PulseShape::HalfSine | PulseShape::Triangular),
            amplitude,
            duration,
            ..
        } if zeta == 0.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            let (peak, how) = if *shape == PulseShape::HalfSine {
                (
                    half_sine_peak(wn, *duration),
                    "half-sine pulse: the larger of the in-pulse maximum and the residual \
                     2 r |cos(pi/2r)| / |1 - r^2| (F0/k), r = Tn/(2 t0)",
                )
            } else {
                (
                    triangle_peak(wn, *duration),
                    "symmetric triangular pulse: three ramps superposed (Duhamel), the larger \
                     of the in-pulse maximum and the residual amplitude",
                )
            };
            Some((f0 / k * peak, how.into()))
        }
        Signal::Pulse {
            shape: PulseShape::Rectangular,
            amplitude,
            duration,
            ..
        } if zeta > 0.0 && zeta < 1.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            Some((
                f0 / k * rectangle_damped_peak(wn, zeta, *duration),
                "rectangular pulse, damped: the step response g(t) less g(t - t0), at its \
                 first overshoot inside the pulse and its first extremum after it"
                    .into(),
            ))
        }
        Signal::Pulse {
            shape: shape @ (PulseShape::HalfSine | PulseShape::Triangular),
            amplitude,
            duration,
            ..
        } if zeta > 0.0 && zeta < 1.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            let (peak, how) = if *shape == PulseShape::HalfSine {
                (
                    half_sine_damped_peak(wn, zeta, *duration),
                    "half-sine pulse, damped: the steady harmonic X sin(W t - phi) plus the free \
                     motion that starts it from rest, then the free decay; extrema where x' = 0",
                )
            } else {
                (
                    ramps_damped_peak(
                        wn,
                        zeta,
                        *duration,
                        &[
                            (Unit::Ramp, 2.0 / duration, 0.0),
                            (Unit::Ramp, -4.0 / duration, 0.5 * duration),
                            (Unit::Ramp, 2.0 / duration, *duration),
                        ],
                    ),
                    "symmetric triangular pulse, damped: three ramps superposed (Duhamel), \
                     then the free decay; extrema where x' = 0",
                )
            };
            Some((f0 / k * peak, how.into()))
        }
        Signal::Pulse {
            shape: PulseShape::DecayingTriangle,
            amplitude,
            duration,
            ..
        } if zeta < 1.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            // F0 (1 - t/t0) = a step less a ramp, and a ramp at t0 that ends the load.
            let peak = ramps_damped_peak(
                wn,
                zeta,
                *duration,
                &[
                    (Unit::Step, 1.0, 0.0),
                    (Unit::Ramp, -1.0 / duration, 0.0),
                    (Unit::Ramp, 1.0 / duration, *duration),
                ],
            );
            Some((
                f0 / k * peak,
                "decaying triangular pulse: a step less a ramp, a ramp at t0 ending it \
                 (Duhamel), then the free decay; extrema where x' = 0"
                    .into(),
            ))
        }
        Signal::Impulse { magnitude, .. } if zeta == 0.0 => Some((
            (magnitude * scale).abs() / (m * wn),
            "impulse: I/(m w_n)".into(),
        )),
        Signal::Impulse { magnitude, .. } if zeta < 1.0 => {
            // x = I/(m w_d) e^(-zeta w_n t) sin(w_d t), largest where tan(w_d t) = w_d/(zeta w_n).
            let s = (1.0 - zeta * zeta).sqrt();
            let peak = (-zeta / s * s.atan2(zeta)).exp();
            Some((
                (magnitude * scale).abs() / (m * wn) * peak,
                "impulse, damped: (I/(m w_n)) e^(-zeta/sqrt(1 - zeta^2) atan(sqrt(1 - zeta^2)/zeta))"
                    .into(),
            ))
        }
        _ => None,
    }
}

/// Peak |x| / (F0/k) of an underdamped one-DOF system from rest under a rectangular pulse
/// F0 for 0 <= t <= t0 (Duhamel's integral as superposed steps): x = g(t) - g(t - t0),
/// g(t) = 1 - e^(-zeta w_n t) (cos w_d t + zeta/sqrt(1 - zeta^2) sin w_d t) the unit step
/// response. In the pulse g rises to its first overshoot at pi/w_d (or to t0, before it).
/// After it x' = 0 where e^(-zeta w_n t) sin w_d t = e^(-zeta w_n (t - t0)) sin w_d (t - t0),
/// i.e. tan(w_d t) = -E sin(w_d t0) / (1 - E cos(w_d t0)), E = e^(zeta w_n t0); the first
/// such t after t0 is the largest residual extremum, the motion decaying after it.
fn rectangle_damped_peak(wn: f64, zeta: f64, t0: f64) -> f64 {
    let s = (1.0 - zeta * zeta).sqrt();
    let wd = wn * s;
    let g = |t: f64| {
        if t <= 0.0 {
            0.0
        } else {
            1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / s * (wd * t).sin())
        }
    };
    let x = |t: f64| g(t) - g(t - t0);
    let inside = g((PI / wd).min(t0));
    let e = (zeta * wn * t0).exp();
    let theta = wd * t0;
    // w_d t = phi + n pi; the first root past t0.
    let phi = (-e * theta.sin()).atan2(1.0 - e * theta.cos());
    let mut t = phi / wd;
    while t <= t0 * (1.0 + 1e-12) {
        t += PI / wd;
    }
    inside.max(x(t).abs())
}

/// A unit load's response from rest in units of F0/k (k = 1, m = 1/w_n^2): a unit step or
/// a ramp of unit slope.
#[derive(Clone, Copy)]
enum Unit {
    Step,
    Ramp,
}

/// (x, x') of `unit` at u (zero for u <= 0), underdamped: with s = zeta w_n and w_d =
/// w_n sqrt(1 - zeta^2), the step gives 1 - e^(-s u)(cos w_d u + (s/w_d) sin w_d u) and the
/// ramp u - 2 zeta/w_n + e^(-s u)((2 zeta/w_n) cos w_d u + ((2 zeta^2 - 1)/w_d) sin w_d u)
/// (the particular (u - c/k) plus the free motion that starts it from rest).
fn unit_response(unit: Unit, wn: f64, zeta: f64, u: f64) -> (f64, f64) {
    if u <= 0.0 {
        return (0.0, 0.0);
    }
    let (s, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    let (e, (sn, cs)) = ((-s * u).exp(), (wd * u).sin_cos());
    // e^(-s u)(a cos + b sin) and its rate e^(-s u)((w_d b - s a) cos - (s b + w_d a) sin).
    let free = |a: f64, b: f64| {
        (
            e * (a * cs + b * sn),
            e * ((wd * b - s * a) * cs - (s * b + wd * a) * sn),
        )
    };
    match unit {
        Unit::Step => {
            let (x, v) = free(-1.0, -s / wd);
            (1.0 + x, v)
        }
        Unit::Ramp => {
            let (x, v) = free(2.0 * zeta / wn, (2.0 * zeta * zeta - 1.0) / wd);
            (u - 2.0 * zeta / wn + x, 1.0 + v)
        }
    }
}

/// The largest |x| of a one-DOF response from rest given in closed form, (x, x') on the
/// load's span [0, t0], then the free decay: inside, at every zero of x' (bracketed on a
/// grid of 64 points a damped period and a load scale, refined by bisection) and at t0;
/// after, the free motion e^(-s tau)(a cos w_d tau + b sin w_d tau) from x(t0), x'(t0) has
/// its first extremum where tan(w_d tau) = (w_d b - s a)/(s b + w_d a), and decays after it.
fn closed_form_peak(
    wn: f64,
    zeta: f64,
    t0: f64,
    scale: f64,
    xv: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let (s, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    let h = (2.0 * PI / wd).min(scale) / 64.0;
    let steps = ((t0 / h).ceil() as usize).clamp(64, 1_000_000);
    let dt = t0 / steps as f64;
    let (x1, v1) = xv(t0);
    let mut best = x1.abs();
    let mut prev = (0.0, xv(0.0).1);
    for i in 1..=steps {
        let t = i as f64 * dt;
        let (x, v) = xv(t);
        best = best.max(x.abs());
        if prev.1 * v < 0.0 {
            let (mut lo, mut hi) = (prev.0, t);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if xv(mid).1 * prev.1 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            best = best.max(xv(0.5 * (lo + hi)).0.abs());
        }
        prev = (t, v);
    }
    let (a, b) = (x1, (v1 + s * x1) / wd);
    let mut phase = (wd * b - s * a).atan2(s * b + wd * a);
    if phase < 0.0 {
        phase += PI;
    }
    let tau = phase / wd;
    let after = (-s * tau).exp() * (a * (wd * tau).cos() + b * (wd * tau).sin());
    best.max(after.abs())
}

/// Peak |x| / (F0/k) from rest under a load made of shifted steps and ramps,
/// sum weight * unit(t - shift), that vanishes after t0.
fn ramps_damped_peak(wn: f64, zeta: f64, t0: f64, parts: &[(Unit, f64, f64)]) -> f64 {
    closed_form_peak(wn, zeta, t0, t0, |t| {
        parts.iter().fold((0.0, 0.0), |(x, v), &(unit, w, shift)| {
            let (ux, uv) = unit_response(unit, wn, zeta, t - shift);
            (x + w * ux, v + w * uv)
        })
    })
}

/// Peak |x| / (F0/k) of an underdamped one-DOF system from rest under F0 sin(W t),
/// W = pi/t0, for 0 <= t <= t0: the steady harmonic X sin(W t - phi), with
/// X = 1/sqrt((1 - r^2)^2 + (2 zeta r)^2), tan phi = 2 zeta r/(1 - r^2) and r = W/w_n, plus
/// the free motion from
/// x(0) = X sin phi, x'(0) = -X W cos phi that cancels it at the start.
fn half_sine_damped_peak(wn: f64, zeta: f64, t0: f64) -> f64 {
    let w = PI / t0;
    let r = w / wn;
    let (s, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    let amp = 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt();
    let phi = (2.0 * zeta * r).atan2(1.0 - r * r);
    let a = amp * phi.sin();
    let b = (s * a - amp * w * phi.cos()) / wd;
    closed_form_peak(wn, zeta, t0, t0, |t| {
        let (e, (sn, cs)) = ((-s * t).exp(), (wd * t).sin_cos());
        (
            amp * (w * t - phi).sin() + e * (a * cs + b * sn),
            amp * w * (w * t - phi).cos() + e * ((wd * b - s * a) * cs - (s * b + wd * a) * sn),
        )
    })
}

/// Peak |x| / (F0/k) of an undamped one-DOF system from rest under a half-sine pulse
/// F0 sin(pi t / t0), 0 <= t <= t0 (Duhamel's integral; e.g. Rao, Mechanical Vibrations,
/// the half-sine shock spectrum). With W = pi/t0 and r = W/w_n = Tn/(2 t0), in the pulse
/// x = (sin W t - r sin w_n t)/(1 - r^2), whose rate vanishes where cos W t = cos w_n t,
/// i.e. t = 2 pi n/(w_n + W) or 2 pi n/|w_n - W|; after it the residual amplitude is
/// 2 r |cos(pi/(2r))| / |1 - r^2|. At r = 1, x = (sin w t - w t cos w t)/2 rises to pi/2.
fn half_sine_peak(wn: f64, t0: f64) -> f64 {
    let w = PI / t0;
    let r = w / wn;
    if (r - 1.0).abs() < 1e-9 {
        return PI / 2.0;
    }
    let x = |t: f64| ((w * t).sin() - r * (wn * t).sin()) / (1.0 - r * r);
    let mut best = x(t0).abs();
    for rate in [wn + w, (wn - w).abs()] {
        let period = 2.0 * PI / rate;
        let mut n = 1.0;
        while n * period <= t0 {
            best = best.max(x(n * period).abs());
            n += 1.0;
        }
    }
    let residual = 2.0 * r * (PI / (2.0 * r)).cos().abs() / (1.0 - r * r).abs();
    best.max(residual)
}

/// Peak |x| / (F0/k) of an undamped one-DOF system from rest under a symmetric triangular
/// pulse of duration t0 (apex F0 at t0/2). The load is three ramps, (2 F0/t0)(t - 2 (t -
/// t0/2)+ + (t - t0)+), and a ramp of slope s gives x = (s/k)(t - sin(w t)/w), so
/// x k/F0 = (2/t0)(r(t) - 2 r(t - t0/2) + r(t - t0)), r(u) = u - sin(w u)/w for u > 0.
/// On the rise x grows monotonically; on the fall its rate vanishes where
/// (2 cos b - 1) cos wt + 2 sin b sin wt = 1, b = w t0/2; after the pulse the residual
/// amplitude is sqrt(x(t0)^2 + (x'(t0)/w)^2).
fn triangle_peak(wn: f64, t0: f64) -> f64 {
    let ramp = |u: f64| {
        if u > 0.0 {
            u - (wn * u).sin() / wn
        } else {
            0.0
        }
    };
    let rate = |u: f64| if u > 0.0 { 1.0 - (wn * u).cos() } else { 0.0 };
    let half = 0.5 * t0;
    let x = |t: f64| 2.0 / t0 * (ramp(t) - 2.0 * ramp(t - half) + ramp(t - t0));
    let v = |t: f64| 2.0 / t0 * (rate(t) - 2.0 * rate(t - half) + rate(t - t0));
    let mut best = x(half).abs().max(x(t0).abs());
    let b = wn * half;
    let (p, q) = (2.0 * b.cos() - 1.0, 2.0 * b.sin());
    let r = p.hypot(q);
    if r >= 1.0 {
        let phi = q.atan2(p);
        let spread = (1.0 / r).acos();
        for base in [phi + spread, phi - spread] {
            // wt = base + 2 pi n inside the fall (half, t0).
            let first = ((wn * half - base) / (2.0 * PI)).ceil();
            let mut n = first;
            loop {
                let t = (base + 2.0 * PI * n) / wn;
                if t >= t0 {
                    break;
                }
                if t > half {
                    best = best.max(x(t).abs());
                }
                n += 1.0;
            }
        }
    }
    let residual = (x(t0).powi(2) + (v(t0) / wn).powi(2)).sqrt();
    best.max(residual)
}

pub fn free_response(m: f64, c: f64, k: f64, x0: f64, v0: f64, unit: Dim) -> FreeResponse {
    let wn = if m > 0.0 && k > 0.0 {
        (k / m).sqrt()
    } else {
        0.0
    };
    let zeta = if wn > 0.0 {
        c / (2.0 * (k * m).sqrt())
    } else {
        0.0
    };
    let form = if (zeta - 1.0).abs() < 1e-9 {
        FreeForm::Critical {
            omega: wn,
            c0: x0,
            c1: v0 + wn * x0,
        }
    } else if zeta > 1.0 {
        let r = (zeta * zeta - 1.0).sqrt();
        let (s1, s2) = (wn * (zeta - r), wn * (zeta + r));
        FreeForm::Overdamped {
            a1: (v0 + s2 * x0) / (s2 - s1),
            s1,
            a2: -(v0 + s1 * x0) / (s2 - s1),
            s2,
        }
    } else {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let decay = zeta * wn;
        let amplitude = if wd > 0.0 {
            (x0 * x0 + ((v0 + decay * x0) / wd).powi(2)).sqrt()
        } else {
            x0.abs()
        };
        let phase = (x0 * wd).atan2(v0 + decay * x0);
        FreeForm::Oscillating {
            amplitude,
            decay,
            omega: wd,
            phase,
        }
    };
    FreeResponse {
        form,
        omega_n: wn,
        zeta,
        x0,
        v0,
        unit,
    }
}

impl FreeResponse {
    pub fn at(&self, t: f64) -> f64 {
        match self.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                if omega == 0.0 {
                    self.x0 + self.v0 * t
                } else {
                    amplitude * (-decay * t).exp() * (omega * t + phase).sin()
                }
            }
            FreeForm::Critical { omega, c0, c1 } => (-omega * t).exp() * (c0 + c1 * t),
            FreeForm::Overdamped { a1, s1, a2, s2 } => a1 * (-s1 * t).exp() + a2 * (-s2 * t).exp(),
        }
    }

    pub fn velocity(&self, t: f64) -> f64 {
        match self.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                if omega == 0.0 {
                    self.v0
                } else {
                    amplitude
                        * (-decay * t).exp()
                        * (omega * (omega * t + phase).cos() - decay * (omega * t + phase).sin())
                }
            }
            FreeForm::Critical { omega, c0, c1 } => {
                (-omega * t).exp() * (c1 - omega * (c0 + c1 * t))
            }
            FreeForm::Overdamped { a1, s1, a2, s2 } => {
                -a1 * s1 * (-s1 * t).exp() - a2 * s2 * (-s2 * t).exp()
            }
        }
    }

    /// The formula with its numbers, as a textbook writes it.
    pub fn formula(&self) -> String {
        let u = crate::units::unit_string(self.unit);
        let n = |x: f64| format_sig(x, 4);
        match self.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                if omega == 0.0 {
                    format!("x(t) = {} + {} t", n(self.x0), n(self.v0))
                } else if decay == 0.0 {
                    format!(
                        "x(t) = {} {u} sin({} t + {})",
                        n(amplitude),
                        n(omega),
                        n(phase)
                    )
                } else {
                    format!(
                        "x(t) = {} {u} e^(-{} t) sin({} t + {})",
                        n(amplitude),
                        n(decay),
                        n(omega),
                        n(phase)
                    )
                }
            }
            FreeForm::Critical { omega, c0, c1 } => {
                format!("x(t) = e^(-{} t) ({} + {} t) {u}", n(omega), n(c0), n(c1))
            }
            FreeForm::Overdamped { a1, s1, a2, s2 } => format!(
                "x(t) = {} {u} e^(-{} t) + {} {u} e^(-{} t)",
                n(a1),
                n(s1),
                n(a2),
                n(s2)
            ),
        }
    }

    /// Logarithmic decrement 2 pi zeta / sqrt(1 - zeta^2) (underdamped).
    pub fn log_decrement(&self) -> Option<f64> {
        if self.zeta > 0.0 && self.zeta < 1.0 {
            Some(2.0 * PI * self.zeta / (1.0 - self.zeta * self.zeta).sqrt())
        } else {
            None
        }
    }
}

fn friction_decay(
    ctx: &Context,
    dynamic: &crate::assembly::Dynamic,
    x0: f64,
    until: f64,
    coordinates: &[String],
    kinds: &[CoordKind],
    times: &[f64],
) -> TransientResult {
    let a = ctx.assembled;
    let m = dynamic.m[(0, 0)];
    let k = dynamic.k[(0, 0)];
    // The friction force acting on the coordinate: the element force times its lever factor.
    let fk: f64 = a
        .frictions
        .iter()
        .map(|f| f.kinetic * f.delta.terms.iter().map(|(_, c)| c.abs()).sum::<f64>())
        .sum();
    let fs: f64 = a
        .frictions
        .iter()
        .map(|f| f.static_force * f.delta.terms.iter().map(|(_, c)| c.abs()).sum::<f64>())
        .sum();
    let wn = (k / m).sqrt();
    let half = PI / wn;
    let delta = fk / k;
    let mut turning = vec![x0];
    let mut xt = x0;
    let mut t = 0.0;
    let mut history = vec![(0.0, vec![x0], vec![0.0])];
    // Motion starts only if the spring overcomes static friction.
    while (k * xt).abs() > fs && turning.len() < 100_000 {
        // Moving towards the origin: friction opposes the velocity, so the motion is a half
        // cosine about the centre c = sign(x) * Delta.
        let centre = xt.signum() * delta;
        let next = 2.0 * centre - xt;
        for s in 1..=20 {
            let tau = half * s as f64 / 20.0;
            let x = centre + (xt - centre) * (wn * tau).cos();
            let v = -(xt - centre) * wn * (wn * tau).sin();
            if t + tau <= until {
                history.push((t + tau, vec![x], vec![v]));
            }
        }
        t += half;
        xt = next;
        turning.push(xt);
        if (xt - centre).abs() < 1e-15 {
            break;
        }
    }
    let peak = turning.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let samples = times
        .iter()
        .map(|&tq| {
            // Locate the half cycle containing tq.
            let i = ((tq / half).floor() as usize).min(turning.len().saturating_sub(1));
            let (x, v) = if i + 1 < turning.len() {
                let xt = turning[i];
                let centre = xt.signum() * delta;
                let tau = tq - i as f64 * half;
                (
                    centre + (xt - centre) * (wn * tau).cos(),
                    -(xt - centre) * wn * (wn * tau).sin(),
                )
            } else {
                (*turning.last().unwrap_or(&x0), 0.0)
            };
            Sample {
                t: tq,
                x: vec![x],
                v: vec![v],
                a: vec![0.0],
            }
        })
        .collect();
    let rest = *turning.last().unwrap_or(&x0);
    TransientResult {
        closed_form: None,
        force_peaks: Vec::new(),
        transmitted_peak: None,
        coordinates: coordinates.to_vec(),
        kinds: kinds.to_vec(),
        method: Method::Exact,
        hold: Hold::Linear,
        step: half / 20.0,
        until,
        steps: history.len(),
        peak: vec![peak],
        peak_time: vec![0.0],
        samples,
        history,
        trace: None,
        free: None,
        friction_decay: Some(FrictionDecay {
            delta,
            turning_points: turning,
            half_period: half,
            rest,
            stop_time: t,
        }),
        inputs: Vec::new(),
        notes: a
            .frictions
            .iter()
            .filter_map(|f| f.normal_note.clone())
            .collect(),
        energy_drift: None,
        untrusted: Vec::new(),
        step_reason: "given by the closed form (no time stepping)".into(),
        self_check: None,
    }
}

pub fn quantities(r: &TransientResult) -> Quantities {
    let mut q = Quantities::default();
    let dims: Vec<Dim> = r.kinds.iter().map(|k| k.dim()).collect();
    let vd: Vec<Dim> = dims.iter().map(|d| d.div(Dim::TIME)).collect();
    let ad: Vec<Dim> = vd.iter().map(|d| d.div(Dim::TIME)).collect();
    q.push("step", Node::value(r.step, Dim::TIME));
    match r.self_check {
        Some(SelfCheck::HalfStep { difference, .. }) => {
            q.push("self_check", Node::value(difference, Dim::NONE))
        }
        Some(SelfCheck::Exact { bound }) => q.push("self_check", Node::value(bound, Dim::NONE)),
        None => {}
    }
    q.push(
        "peak",
        Node::labelled_values(&r.coordinates, &r.peak, &dims),
    );
    q.push(
        "peak_time",
        Node::labelled_values(&r.coordinates, &r.peak_time, &vec![Dim::TIME; dims.len()]),
    );
    q.push(
        "time",
        Node::values(
            &r.samples.iter().map(|s| s.t).collect::<Vec<_>>(),
            Dim::TIME,
        ),
    );
    q.push(
        "displacement",
        Node::list(
            r.samples
                .iter()
                .map(|s| Node::labelled_values(&r.coordinates, &s.x, &dims))
                .collect(),
        ),
    );
    q.push(
        "velocity",
        Node::list(
            r.samples
                .iter()
                .map(|s| Node::labelled_values(&r.coordinates, &s.v, &vd))
                .collect(),
        ),
    );
    q.push(
        "acceleration",
        Node::list(
            r.samples
                .iter()
                .map(|s| Node::labelled_values(&r.coordinates, &s.a, &ad))
                .collect(),
        ),
    );
    if let Some(f) = &r.free {
        let hz = Dim::new(0, 0, -1, 0);
        q.push(
            "natural_frequency",
            Node::value(f.omega_n, Dim::new(0, 0, -1, 1)),
        );
        q.push("zeta", Node::value(f.zeta, Dim::NONE));
        match f.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                q.push("free_amplitude", Node::value(amplitude, f.unit));
                q.push("free_phase", Node::value(phase, Dim::RADIAN));
                q.push("decay_rate", Node::value(decay, hz));
                q.push(
                    "damped_frequency",
                    Node::value(omega, Dim::new(0, 0, -1, 1)),
                );
                if let Some(d) = f.log_decrement() {
                    q.push("log_decrement", Node::value(d, Dim::NONE));
                    // Cycles for the amplitude to fall to 1 % and the 2 % settling time.
                    q.push(
                        "cycles_to_1_percent",
                        Node::value((100f64).ln() / d, Dim::NONE),
                    );
                }
                if decay > 0.0 {
                    q.push("settling_time", Node::value(4.0 / decay, Dim::TIME));
                }
            }
            FreeForm::Critical { omega, .. } => {
                q.push("decay_rate", Node::value(omega, hz));
            }
            FreeForm::Overdamped { a1, s1, a2, s2 } => {
                q.push("root", Node::values(&[s1, s2], hz));
                q.push("coefficient", Node::values(&[a1, a2], f.unit));
            }
        }
    }
    if let Some(fd) = &r.friction_decay {
        let d = dims.first().copied().unwrap_or(Dim::LENGTH);
        q.push("loss_per_half_cycle", Node::value(2.0 * fd.delta, d));
        q.push("loss_per_cycle", Node::value(4.0 * fd.delta, d));
        q.push(
            "half_cycles",
            Node::value((fd.turning_points.len() - 1) as f64, Dim::NONE),
        );
        q.push("turning_point", Node::values(&fd.turning_points, d));
        q.push("rest_position", Node::value(fd.rest, d));
        q.push("stop_time", Node::value(fd.stop_time, Dim::TIME));
    }
    if let Some(e) = r.energy_drift {
        q.push("energy_drift", Node::value(e, Dim::NONE));
    }
    if let Some((p, _)) = &r.closed_form {
        q.push(
            "closed_form_peak",
            Node::value(*p, dims.first().copied().unwrap_or(Dim::LENGTH)),
        );
    }
    if !r.force_peaks.is_empty() {
        let names: Vec<String> = r.force_peaks.iter().map(|f| f.0.clone()).collect();
        let fd: Vec<Dim> = r
            .force_peaks
            .iter()
            .map(|f| {
                if f.1 == CoordKind::Rotation {
                    Dim::new(1, 2, -2, 0)
                } else {
                    Dim::FORCE
                }
            })
            .collect();
        q.push(
            "force_peak",
            Node::labelled_values(
                &names,
                &r.force_peaks.iter().map(|f| f.2).collect::<Vec<_>>(),
                &fd,
            ),
        );
        q.push(
            "force_peak_time",
            Node::labelled_values(
                &names,
                &r.force_peaks.iter().map(|f| f.3).collect::<Vec<_>>(),
                &vec![Dim::TIME; names.len()],
            ),
        );
    }
    if let Some((f, t)) = r.transmitted_peak {
        let fd = if r.kinds.first() == Some(&CoordKind::Rotation) {
            Dim::new(1, 2, -2, 0)
        } else {
            Dim::FORCE
        };
        q.push("transmitted_force_peak", Node::value(f, fd));
        q.push("transmitted_force_peak_time", Node::value(t, Dim::TIME));
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rotation recurrence against sin itself: along a uniform grid of 10^5 steps, and
    /// at an off-grid time (evaluated directly and anchoring the recurrence again).
    #[test]
    fn sine_cursor_follows_the_sine_along_a_grid() {
        let inputs = Inputs {
            d: Mat::<f64>::from_fn(1, 1, |_, _| 1.0),
            d_cols: vec![vec![(0, 1.0)]],
            signals: vec![(
                Signal::Harmonic {
                    amplitude: 3.0,
                    omega: 7.0,
                    phase: 0.4,
                },
                false,
            )],
            jumps: Vec::new(),
            breakpoints: Vec::new(),
            names: vec!["F".into()],
        };
        let mut cursor = SineCursor::new(&inputs);
        let (mut u, mut f) = (vec![0.0], vec![0.0]);
        let h = 1e-3;
        let mut worst = 0.0f64;
        for i in 0..100_000 {
            let t = i as f64 * h;
            cursor.force_into(&inputs, t, &mut u, &mut f);
            worst = worst.max((f[0] - 3.0 * (7.0 * t + 0.4).sin()).abs());
        }
        // The reference itself rounds w t + phase (about 700 here) to ~1e-13.
        assert!(worst < 2e-12, "{worst}");
        cursor.force_into(&inputs, 123.4567, &mut u, &mut f);
        assert!((f[0] - 3.0 * (7.0f64 * 123.4567 + 0.4).sin()).abs() < 1e-13);
    }

    #[test]
    fn the_grid_cuts_off_grid_breakpoints_and_keeps_on_grid_ones() {
        let g = time_grid(0.1, 1.0, &[0.25, 0.3], &[0.5, 0.95]);
        // 11 uniform points, plus 0.25 and 0.95; 0.3 and 0.5 are already there.
        assert_eq!(g.len(), 13);
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        assert!(g.iter().any(|t| (*t - 0.25).abs() < 1e-15));
        assert!(g.iter().any(|t| (*t - 0.95).abs() < 1e-15));
        assert_eq!(*g.last().unwrap(), 1.0);
    }

    #[test]
    fn the_break_cursor_walks_forward() {
        let inputs = Inputs {
            d: Mat::<f64>::zeros(1, 0),
            d_cols: Vec::new(),
            signals: Vec::new(),
            jumps: Vec::new(),
            breakpoints: vec![0.5, 0.2],
            names: Vec::new(),
        };
        let mut b = Breaks::new(&inputs);
        let hits: Vec<bool> = [0.1, 0.2, 0.3, 0.5, 0.6]
            .iter()
            .map(|t| b.is_break(*t, 1e-12))
            .collect();
        assert_eq!(hits, [false, true, false, true, false]);
    }

    #[test]
    fn half_sine_peak_matches_the_shock_spectrum() {
        // Against a brute-force sampling of the same piecewise closed form: in the pulse,
        // then free vibration from x(t0), v(t0) (w_n = 1 rad/s, Tn = 2 pi).
        let tn = 2.0 * PI;
        for ratio in [0.1, 0.3, 0.5, 0.8, 1.0, 2.0, 5.0] {
            let t0 = ratio * tn;
            let (w, r) = (PI / t0, PI / t0);
            let in_pulse = |t: f64| {
                if (r - 1.0).abs() < 1e-12 {
                    0.5 * (t.sin() - t * t.cos())
                } else {
                    ((w * t).sin() - r * t.sin()) / (1.0 - r * r)
                }
            };
            let mut peak: f64 = 0.0;
            let nsamp = 200_000;
            for i in 0..=nsamp {
                peak = peak.max(in_pulse(t0 * i as f64 / nsamp as f64).abs());
            }
            let h = 1e-6;
            let (x0, v0) = (in_pulse(t0), (in_pulse(t0) - in_pulse(t0 - h)) / h);
            peak = peak.max((x0 * x0 + v0 * v0).sqrt());
            let got = half_sine_peak(1.0, t0);
            assert!(
                (got - peak).abs() < 1e-5 * peak,
                "t0/Tn = {ratio}: {got} vs {peak}"
            );
        }
        // The classical maximum of the half-sine spectrum: about 1.77 near t0/Tn = 0.8.
        assert!((half_sine_peak(1.0, 0.8 * tn) - 1.768).abs() < 5e-3);
    }

    #[test]
    fn triangle_peak_matches_brute_force_sampling() {
        // The same superposition sampled densely in the pulse, plus the residual amplitude.
        let tn = 2.0 * PI;
        for ratio in [0.1, 0.4, 0.75, 1.0, 1.6, 3.3, 10.0] {
            let t0 = ratio * tn;
            let ramp = |u: f64| if u > 0.0 { u - u.sin() } else { 0.0 };
            let x = |t: f64| 2.0 / t0 * (ramp(t) - 2.0 * ramp(t - t0 / 2.0) + ramp(t - t0));
            let mut peak: f64 = 0.0;
            let nsamp = 400_000;
            for i in 0..=nsamp {
                peak = peak.max(x(t0 * i as f64 / nsamp as f64).abs());
            }
            let h = 1e-6;
            let (x0, v0) = (x(t0), (x(t0 + h) - x(t0 - h)) / (2.0 * h));
            peak = peak.max((x0 * x0 + v0 * v0).sqrt());
            let got = triangle_peak(1.0, t0);
            assert!(
                (got - peak).abs() < 1e-6 * peak,
                "t0/Tn = {ratio}: {got} vs {peak}"
            );
        }
        // A long pulse follows the load quasi-statically: the peak tends to F0/k.
        assert!((triangle_peak(1.0, 200.0 * tn) - 1.0).abs() < 0.01);
    }

    #[test]
    fn a_turning_point_between_samples_is_located() {
        // x = sin t sampled around its maximum at pi/2: the cubic's peak is within O(h^4).
        let (t0, t1) = (1.4, 1.7);
        let (tp, val) = hermite_peak(t0, t0.sin(), t0.cos(), t1, t1.sin(), t1.cos()).unwrap();
        assert!((tp - std::f64::consts::FRAC_PI_2).abs() < 1e-3, "{tp}");
        assert!((val - 1.0).abs() < 1e-4, "{val}");
        assert!(hermite_peak(0.0, 0.0, 1.0, 0.1, 0.1, 1.0).is_none());
    }
}
