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
use crate::analysis::frequency::kernel::total_damping;
use crate::analysis::options::{self, Flag, Words};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::sparse_routes::{self, SOLVER_WORDS};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::Takes;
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
mod closed_forms;
mod exact;
mod explicit;
mod friction;
mod inputs;
mod jumps;
mod laws;
mod newmark;
mod recorder;
mod sparse_newmark;
mod trapezoid;
use banded_exact::BandedExact;
use check::{
    carried_exactly, curvature_step, half_step_verdict, step_difference, tighter_verdict, HOLD_TOL,
};
pub use check::{SelfCheck, CHECK_TOL};
use closed_forms::*;
use exact::*;
use explicit::*;
use friction::{friction_adaptive, Contact, FrictionProblem, FRICTION_CHECK_RTOL, FRICTION_RTOL};
use inputs::*;
use jumps::{jump_now, Jump, JumpTerms};
use laws::{laws_newmark, laws_run, LawsProblem, RunLaw, LAWS_CHECK_RTOL, LAWS_RTOL};
use newmark::*;
use recorder::*;
use trapezoid::*;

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

/// `analysis transient`.
pub struct Transient;

impl Analysis for Transient {
    fn word(&self) -> &'static str {
        "transient"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn takes_laws(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("until", EXPRESSION),
            ("step", EXPRESSION),
            ("method", Takes::Words(Method::WORDS)),
            ("hold", Takes::Words(Hold::WORDS)),
            ("times", EXPRESSION),
            ("trace", Takes::Words(Flag::WORDS)),
            ("check", Takes::Words(Flag::WORDS)),
            ("solver", Takes::Words(SOLVER_WORDS)),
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
    // Above the dense limit, or with `solver = sparse`: Newmark on the sparse system (of
    // linear models only: it has no force laws).
    if sparse_routes::wanted(ctx.assembled, def) {
        if !ctx.assembled.laws.is_empty() {
            return Err(AnalysisError::NotAvailable {
                span: def.kind_span,
                kind: format!(
                    "transient of a nonlinear model of {} coordinates on the sparse route",
                    ctx.assembled.dofs.len()
                ),
                help: "force laws are integrated on the dense route (up to the dense limit, without `solver = sparse`)".into(),
            });
        }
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
    let friction = !a.frictions.is_empty();
    let has_laws = !a.laws.is_empty();
    let nonlinear = friction || has_laws;
    if has_laws {
        laws_preflight(def, a, dynamic, friction)?;
    }
    // A nonlinear run is adaptive unless a fixed-step scheme is named.
    let laws_fixed = match options::word(def, "method") {
        Some("rk4") if has_laws => Some(Method::Rk4),
        Some("euler") if has_laws => Some(Method::Euler),
        Some("newmark") if has_laws => Some(Method::Newmark),
        _ => None,
    };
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
        cols.push(dynamic.project(&s.columns.k));
        signals.push((s.signal.signal.clone(), false));
        input_names.push(s.name.clone());
        let c_col = dynamic.project(&s.columns.c);
        if c_col.iter().any(|x| *x != 0.0) {
            cols.push(c_col.clone());
            signals.push((s.signal.signal.clone(), true));
            input_names.push(format!("{}'", s.name));
        }
        let m_col = dynamic.project(&s.columns.m);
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
    if friction {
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
    let max_steps = crate::limits::active().max_steps;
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
            support: a.support_share(&f.delta),
            kinetic: f.kinetic,
            static_force: f.static_force,
        })
        .filter(|ct| !ct.d.is_empty())
        .collect();
    let mut rec = Recorder::new(n, &grid, &times, trace);
    rec.progress = Some(ctx.progress("transient", grid.len()));
    rec.probes = element_probes(
        a,
        nred,
        |d| dynamic.project_lin(d),
        |row| sparse(&dynamic.project(row)),
    );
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
            law: None,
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
    if has_laws {
        // The linear elements' K and C: the tangents the linearization stamped are taken
        // out again (the laws act as themselves).
        let mut k_lin = k.clone();
        let mut c_lin = c.clone().into_owned();
        let run_laws: Vec<RunLaw> = a
            .laws
            .iter()
            .map(|l| RunLaw {
                a: dynamic.project_lin(&l.delta),
                support: a.support_share(&l.delta),
                law: l.law.clone(),
            })
            .collect();
        if let Some(Ok(lin)) = &a.linearization {
            for (l, (kt, ct)) in run_laws.iter().zip(&lin.tangents) {
                for (i, ci) in &l.a {
                    for (j, cj) in &l.a {
                        k_lin[(*i, *j)] -= kt * ci * cj;
                        c_lin[(*i, *j)] -= ct * ci * cj;
                    }
                }
            }
        }
        let problem = LawsProblem {
            m,
            c: &c_lin,
            k: &k_lin,
            laws: &run_laws,
            inputs: &inputs,
            x0: &x0,
            v0: &v0,
        };
        if laws_fixed == Some(Method::Newmark) {
            let newton = |grid: &[f64], rec: &mut Recorder| {
                laws_newmark(&problem, grid, rec).map_err(|message| AnalysisError::Failed {
                    span: def.span,
                    message,
                })
            };
            let iterations = newton(&grid, &mut rec)?;
            notes.push(format!(
                "nonlinear: Newmark average acceleration with Newton iterations on the force laws at every step ({iterations} iterations over {} steps)",
                grid.len() - 1
            ));
            if check {
                let half = 0.5 * step;
                let grid2 = time_grid(half, until, &inputs.breakpoints, &times);
                let mut rec2 = Recorder::new(n, &grid2, &times, false);
                newton(&grid2, &mut rec2)?;
                let diff = step_difference(&rec, &rec2, &kinds);
                let (verdict, why) = half_step_verdict(half, diff, "newmark on these laws");
                self_check = Some(verdict);
                untrusted.extend(why);
            }
        }
        if laws_fixed != Some(Method::Newmark) {
            let run =
                laws_run(&problem, &grid, laws_fixed, LAWS_RTOL, &mut rec).map_err(|message| {
                    AnalysisError::Failed {
                        span: def.span,
                        message,
                    }
                })?;
            // The self-check of an adaptive run: the same run 100 times tighter. The tolerance
            // bounds each step's error, not the run's: a motion that amplifies errors (impacts,
            // chaos) can end far from the exact one, and this difference says how far.
            if laws_fixed.is_none() && check {
                let mut rec2 = Recorder::new(n, &grid, &times, false);
                laws_run(&problem, &grid, None, LAWS_CHECK_RTOL, &mut rec2).map_err(|message| {
                    AnalysisError::Failed {
                        span: def.span,
                        message,
                    }
                })?;
                let (verdict, why) = tighter_verdict(&rec, &rec2, &kinds, LAWS_CHECK_RTOL);
                self_check = Some(verdict);
                untrusted.extend(why);
            } else if laws_fixed.is_none() {
                notes.push(
                    "self-check skipped (`check = false`): the run's error is not estimated".into(),
                );
            }
            notes.push(match laws_fixed {
                None => format!(
                    "nonlinear: adaptive Runge-Kutta ({}, relative tolerance {LAWS_RTOL:e}), {} steps ({} rejected){}{}; samples from its dense output",
                    run.method,
                    run.accepted,
                    run.rejected,
                    if run.contacts > 0 {
                        format!(", steps cut at {} stop contact{}", run.contacts, if run.contacts == 1 { "" } else { "s" })
                    } else {
                        String::new()
                    },
                    if run.stiff_segments > 0 {
                        format!(", {} stiff stretch{} redone by the Rosenbrock method (RODAS)", run.stiff_segments, if run.stiff_segments == 1 { "" } else { "es" })
                    } else {
                        String::new()
                    },
                ),
                Some(_) => format!("nonlinear: {} at the step, on the force laws themselves", run.method),
            });
        }
        let zeros = vec![0.0; n];
        let energy = |x: &[f64], v: &[f64]| -> f64 {
            let mut e = 0.0;
            for i in 0..n {
                for j in 0..n {
                    e += 0.5 * (v[i] * m[(i, j)] * v[j] + x[i] * k_lin[(i, j)] * x[j]);
                }
            }
            let mut stack = Vec::new();
            for l in &run_laws {
                let d: f64 = l.a.iter().map(|(i, c)| c * x[*i]).sum();
                e += l.law.energy(d, &mut stack);
            }
            e
        };
        let conservative = c_lin.norm_max() == 0.0
            && inputs.signals.is_empty()
            && run_laws
                .iter()
                .all(|l| !l.law.reads_rate() && l.support.is_none());
        if conservative {
            if let Some((x, v)) = rec.last() {
                let e0 = energy(&x0, &v0);
                let scale = e0.abs().max(energy(&zeros, &zeros).abs());
                if scale > 0.0 {
                    let drift = (energy(&x, &v) - e0) / scale;
                    notes.push(format!(
                        "conservative: the energy at the end differs from the initial by {} of it",
                        format_sig(drift, 2)
                    ));
                    if drift.is_nan() || drift.abs() > 1e-6 {
                        untrusted.push(format!(
                            "the energy of this conservative run drifts by {} of its initial value",
                            format_sig(drift, 2)
                        ));
                    }
                }
            }
        }
    } else if friction {
        let problem = FrictionProblem {
            m,
            c: &c,
            k,
            inputs: &inputs,
            contacts: &contacts,
            x0: &x0,
            v0: &v0,
        };
        let failed = |message| AnalysisError::Failed {
            span: def.span,
            message,
        };
        let run = friction_adaptive(&problem, &grid, FRICTION_RTOL, &mut rec).map_err(failed)?;
        let stops = run.events;
        if let Some(t) = run.stalled_at {
            untrusted.push(format!(
                    "the friction integration stalled at t = {} s: its contacts switch between stick and slip without time advancing, so the run stops there",
                    format_sig(t, 4)
                ));
        } else if check {
            // The same self-check as the force laws' adaptive runs: stick-slip can amplify
            // errors (a breakaway decided a hair earlier), and the rerun says by how much.
            let mut rec2 = Recorder::new(n, &grid, &times, false);
            friction_adaptive(&problem, &grid, FRICTION_CHECK_RTOL, &mut rec2).map_err(failed)?;
            let (verdict, why) = tighter_verdict(&rec, &rec2, &kinds, FRICTION_CHECK_RTOL);
            self_check = Some(verdict);
            untrusted.extend(why);
        } else {
            notes.push(
                "self-check skipped (`check = false`): the run's error is not estimated".into(),
            );
        }
        notes.push(format!(
                "Coulomb friction: adaptive Runge-Kutta (Dormand-Prince 5(4), relative tolerance {FRICTION_RTOL:e}), {} steps ({} rejected), with event location at every velocity reversal and breakaway ({stops} event{}); a contact at rest sticks while the force it must hold is within static friction",
                run.accepted,
                run.rejected,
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
        if rerun && grid2.len() <= 2 * crate::limits::active().max_steps {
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
            let (verdict, why) = half_step_verdict(half, diff, method.word());
            self_check = Some(verdict);
            untrusted.extend(why);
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
        method: match laws_fixed {
            Some(m) => m,
            None if nonlinear => Method::Adaptive,
            None => method,
        },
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

/// A nonlinear transient's conditions: no friction beside the laws, inertia on every
/// coordinate (a law cannot be condensed out as a linear spring can), and a method that
/// integrates the laws (rule 22: `exact` and `trapezoid` are linear only).
fn laws_preflight(
    def: &AnalysisDef,
    a: &Assembled,
    dynamic: &crate::assembly::Dynamic,
    friction: bool,
) -> Result<(), AnalysisError> {
    if friction {
        return Err(AnalysisError::NotAvailable {
            span: def.kind_span,
            kind: "transient with both friction and force laws".into(),
            help: "a model has either Coulomb friction or nonlinear springs and dampers in the time domain in this version; model the friction by a `law` (e.g. `law = 2 N * tanh-like ...`) or drop one".into(),
        });
    }
    if !dynamic.first_order.is_empty() || dynamic.keep.len() != a.dofs.len() {
        return Err(AnalysisError::NotAvailable {
            span: def.kind_span,
            kind: "transient of a nonlinear model with massless coordinates".into(),
            help: "a force law is integrated on models with inertia on every coordinate; give the massless node a small mass".into(),
        });
    }
    match options::word(def, "method") {
        Some(w @ ("exact" | "trapezoid")) => Err(AnalysisError::Option {
            span: options::span(def, "method").unwrap_or(def.span),
            message: format!("`method = {w}` does not integrate force laws"),
            label: "linear only".into(),
            help: Some(
                "leave `method` out (adaptive Dormand-Prince 5(4)), or use `rk4` or `euler`".into(),
            ),
        }),
        _ => Ok(()),
    }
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
    let times = crate::analysis::options::times(def)?;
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
        Some(SelfCheck::Tighter { difference, .. }) => {
            q.push("self_check", Node::value(difference, Dim::NONE))
        }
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
