//! `analysis harmonic_balance` (language rule 27): the steady periodic response of a
//! nonlinear model to a harmonic input whose frequency runs over [from, to], by harmonic
//! balance (a constant and harmonics 1..N, alternating frequency-time over the force laws)
//! traced by pseudo-arclength continuation through its turning points. Each point's
//! stability comes from the Floquet multipliers of its linearized motion; the folds are
//! located on the curve, and the jumps a slow sweep makes are read from them.

mod backbone;
mod balance;
mod check;
mod floquet;
mod hill;
mod perturbation;
pub use perturbation::Perturbation;

use super::system::{dense_mass, NonlinearSystem};
use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::options;
use crate::analysis::options::{Flag, Words};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION, NAME};
use crate::analysis::results::{Curve, Node, Quantities};
use crate::analysis::structure::r#static::static_loads;
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, Takes};
use crate::model::{CoordKind, PortKind, TargetKind};
use crate::numerics::continuation::{self, End, Point, Settings};
use crate::numerics::dense::solve_complex;
use crate::units::{format_sig, Dim};
use balance::{Balance, Phasor};
use faer::Mat;

/// One point of the traced curve, as reported.
#[derive(Clone, Debug, PartialEq)]
pub struct CurvePoint {
    /// The input's frequency (rad/s).
    pub w: f64,
    /// The output's first-harmonic amplitude.
    pub amplitude: f64,
    /// The largest Floquet multiplier's modulus, and whether the point is stable.
    pub multiplier: f64,
    pub stable: bool,
    /// Whether the multiplier was computed at this point (or taken from its stretch).
    pub tested: bool,
    /// The arclength to here (the continuation's scaled units) and the rates of w and of
    /// the amplitude along it: what `amplitude[W]` interpolates between points by.
    pub s: f64,
    pub dw: f64,
    pub da: f64,
}

/// A turning point of the curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Fold {
    pub w: f64,
    pub amplitude: f64,
    /// Whether the frequency peaks here along the curve (a slow sweep up reaches it; else
    /// a sweep down does).
    pub sweep_up: bool,
}

#[derive(Clone, Debug)]
pub struct HarmonicBalanceResult {
    pub input: String,
    pub output: String,
    pub kind: CoordKind,
    pub harmonics: usize,
    pub stability: Stability,
    pub from: f64,
    pub to: f64,
    pub points: Vec<CurvePoint>,
    pub folds: Vec<Fold>,
    /// The largest stable amplitude and its frequency.
    pub peak: (f64, f64),
    /// Jump frequencies with the amplitudes at them: down from the large branch's end, up
    /// from the small branch's end (the first pair of folds along the curve).
    pub jump_down: Option<Fold>,
    pub jump_up: Option<Fold>,
    /// The free, undamped motions' frequency against amplitude: (w, A) from small A to past
    /// the peak, and the frequency at the peak's amplitude.
    pub backbone: Vec<(f64, f64)>,
    pub backbone_at_peak: Option<f64>,
    /// The time-integration checks: the drift of the motion from the peak's balanced state
    /// over 20 periods (relative to its amplitude), and the stepped sweeps' jumps.
    pub drift: Option<f64>,
    pub sweeps: Option<Sweeps>,
    /// One coordinate: the straightforward perturbation expansion at the input's own
    /// frequency.
    pub perturbation: Option<Perturbation>,
    /// Why the trace ended, when not at `to`.
    pub stopped: Option<String>,
    /// Newton steps and rejected continuation steps.
    pub steps: usize,
    pub rejected: usize,
    pub notes: Vec<String>,
}

pub struct HarmonicBalance;

/// Stepped sweeps by integration: the frequencies, the amplitudes up and down, and the
/// frequency interval of each sweep's jump (None when it made none).
#[derive(Clone, Debug)]
pub struct Sweeps {
    pub w: Vec<f64>,
    pub up: Vec<f64>,
    pub down: Vec<f64>,
    pub up_sweep_jump: Option<(f64, f64)>,
    pub down_sweep_jump: Option<(f64, f64)>,
    pub settled: bool,
}

/// How each point's stability is decided: Hill's method inside the balance (default: its
/// changes fall exactly on the balanced curve's folds), or the Floquet multipliers of the
/// approximate orbit by integrating its variational equation over a period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stability {
    Hill,
    Floquet,
}

crate::analysis::options::option_words!(Stability { "hill" => Stability::Hill, "floquet" => Stability::Floquet });

impl Analysis for HarmonicBalance {
    fn word(&self) -> &'static str {
        "harmonic_balance"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("input", NAME),
            ("output", NAME),
            ("from", EXPRESSION),
            ("to", EXPRESSION),
            ("harmonics", EXPRESSION),
            ("stability", Takes::Words(Stability::WORDS)),
            ("check", Takes::Words(Flag::WORDS)),
        ]
    }

    fn takes_laws(&self) -> bool {
        true
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let r = run(ctx, def)?;
        let q = quantities(&r);
        let untrusted = r.stopped.iter().cloned().collect();
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

fn failed(def: &AnalysisDef, message: String) -> AnalysisError {
    AnalysisError::Failed {
        span: def.span,
        message,
    }
}

/// The most unknowns (coordinates times terms) the dense Newton takes.
const MAX_UNKNOWNS: usize = 1500;
/// A point is stable when its largest Floquet multiplier is within this of the unit circle
/// or inside it (an undamped model's are on it).
const STABLE_TOL: f64 = 1e-6;

fn run(ctx: &Context, def: &AnalysisDef) -> Result<HarmonicBalanceResult, AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    let example =
        "e.g. `analysis harmonic_balance { input = F, output = m, from = 1 rad/s, to = 20 rad/s }`";
    let missing = |key: &str| AnalysisError::Option {
        span: def.span,
        message: format!("`analysis harmonic_balance` needs `{key}`"),
        label: format!("no `{key}`"),
        help: Some(example.into()),
    };
    let target = |key: &str| options::target(&a.targets, def, key, || missing(key));
    let input = target("input")?;
    let output = target("output")?;
    let (from, from_span) = options::frequency(def, "from")?.ok_or_else(|| missing("from"))?;
    let (to, to_span) = options::frequency(def, "to")?.ok_or_else(|| missing("to"))?;
    if to.partial_cmp(&from) != Some(std::cmp::Ordering::Greater) || from <= 0.0 {
        return Err(AnalysisError::Option {
            span: if from <= 0.0 { from_span } else { to_span },
            message: "`from` and `to` are frequencies above 0, `to` above `from`".into(),
            label: "empty range".into(),
            help: None,
        });
    }
    let harmonics = options::count(def, "harmonics")?.map_or(1, |x| x.0);
    let stability = options::choice(def, "stability", Stability::Hill)?;
    let Flag(check_on) = options::choice(def, "check", Flag(true))?;
    let width = 2 * harmonics + 1;
    if n == 0 || n * width > MAX_UNKNOWNS {
        return Err(AnalysisError::Option {
            span: options::span(def, "harmonics").unwrap_or(def.kind_span),
            message: format!(
                "harmonic balance of {n} coordinates with {harmonics} harmonics has {} unknowns; it takes at most {MAX_UNKNOWNS}",
                n * width
            ),
            label: "too many unknowns".into(),
            help: Some(
                "fewer harmonics, or reduce the model to the coordinates that move".into(),
            ),
        });
    }
    // The input: a force or moment whose signal is harmonic (or an unbalance), and its own
    // frequency when it has one.
    let own_w: Option<f64>;
    let (dir, phasor, input_name): (Vec<f64>, Phasor, String) = match &input.kind {
        TargetKind::Load(i) => {
            let l = &a.loads[*i];
            let sig = l.signal.signal.clone();
            if sig.phasor_at(1.0).is_none() {
                return Err(AnalysisError::Option {
                    span: input.span,
                    message: format!(
                        "`input = {}` is not a harmonic input ({})",
                        input.text,
                        sig.form()
                    ),
                    label: "not harmonic".into(),
                    help: Some(
                        "the input is a `harmonic(...)` or `unbalance(...)` force or moment"
                            .into(),
                    ),
                });
            }
            own_w = sig
                .phasors()
                .filter(|p| p.len() == 1)
                .map(|p| p[0].omega);
            let p: Phasor = Box::new(move |w| sig.phasor_at(w).unwrap_or((0.0, 0.0)));
            (l.on.dense(n), p, l.element.clone())
        }
        _ => {
            return Err(AnalysisError::Option {
                span: input.span,
                message: format!(
                    "`input = {}` names no force or moment of the model",
                    input.text
                ),
                label: "not a force".into(),
                help: Some("harmonic balance drives the model by a harmonic `force` or `moment`; base motion through a `support` is not taken yet".into()),
            })
        }
    };
    let (o, kind) = match &output.kind {
        TargetKind::Port(port) => (
            port.lin.dense(n),
            match port.kind {
                PortKind::Rotation => CoordKind::Rotation,
                _ => CoordKind::Translation,
            },
        ),
        TargetKind::Spring(i) | TargetKind::Damper(i) => {
            let link = if matches!(output.kind, TargetKind::Spring(_)) {
                &a.springs[*i]
            } else {
                &a.dampers[*i]
            };
            (link.delta.dense(n), link.kind)
        }
        _ => {
            return Err(AnalysisError::Option {
                span: output.span,
                message: format!("`output = {}` is not a coordinate or element", output.text),
                label: "not an output".into(),
                help: Some("the output is a mass, disk or port (its motion), or a linear spring or damper (its deflection)".into()),
            })
        }
    };
    // The other loads: constants act on the constant term; anything else is left out.
    let loads = static_loads(a);
    let others: Vec<String> = a
        .loads
        .iter()
        .filter(|l| l.element != input_name && l.signal.signal.static_value().is_none())
        .map(|l| l.element.clone())
        .collect();
    let mut notes = Vec::new();
    if !others.is_empty() {
        ctx.warn(AnalysisWarning::Note {
            span: def.span,
            message: format!(
                "harmonic balance drives the model by `{}` alone: {} left out",
                input_name,
                others.join(", ")
            ),
            label: "this analysis".into(),
            help: None,
        });
    }
    if a.supports
        .iter()
        .any(|s| s.signal.signal.static_value().is_none())
    {
        ctx.warn(AnalysisWarning::Note {
            span: def.span,
            message:
                "support motion is left out of harmonic balance (only its static offset is kept)"
                    .into(),
            label: "this analysis".into(),
            help: None,
        });
    }
    let m = dense_mass(a);
    let sys = NonlinearSystem::new(a);
    if m.llt(faer::Side::Lower).is_err() {
        return Err(failed(
            def,
            "harmonic balance needs inertia on every coordinate (the mass matrix is singular); its stability is that of the motion M q'' + r = f".into(),
        ));
    }
    let m_rows: Vec<f64> = (0..n * n).map(|k| m[(k / n, k % n)]).collect();
    let mut bal = Balance::new(
        &sys,
        m_rows,
        harmonics,
        loads.f.clone(),
        loads.y.clone(),
        dir.clone(),
        phasor,
    );
    // The static state about which the first guess is linear.
    let q_eq: Vec<f64> = match &a.linearization {
        Some(Ok(l)) => l.at.clone(),
        _ => vec![0.0; n],
    };
    let (kt, ct) = bal.tangents_at(&q_eq);
    let kt = Mat::from_fn(n, n, |i, j| kt[i * n + j]);
    let ct = Mat::from_fn(n, n, |i, j| ct[i * n + j]);
    let linear = |w: f64, p: (f64, f64)| -> Vec<f64> {
        // (Kt - w^2 M + i w Ct) X = F (re + i im); q1 = Im(X e^{iwt}) = Xr sin + Xi cos.
        let a_re = Mat::from_fn(n, n, |i, j| kt[(i, j)] - w * w * m[(i, j)]);
        let a_im = Mat::from_fn(n, n, |i, j| w * ct[(i, j)]);
        let fr: Vec<f64> = dir.iter().map(|d| d * p.0).collect();
        let fi: Vec<f64> = dir.iter().map(|d| d * p.1).collect();
        let (x, _) = solve_complex(&a_re, &a_im, &fr, &fi);
        let mut z = vec![0.0; n * width];
        for i in 0..n {
            z[i * width] = q_eq[i];
            z[i * width + 1] = x[i].im;
            z[i * width + 2] = x[i].re;
        }
        z
    };
    // Scales: each coordinate's largest linear response over the range (and its static
    // offset), so the arclength weighs every unknown by its own size.
    let mut scale = vec![0.0f64; n];
    let grid = 200;
    let mut input_max = 0.0f64;
    for s in 0..=grid {
        let w = from + (to - from) * s as f64 / grid as f64;
        let p = bal.phasor_at(w);
        input_max = input_max.max(p.0.hypot(p.1));
        let z = linear(w, p);
        for i in 0..n {
            let amp = z[i * width + 1].hypot(z[i * width + 2]);
            if amp.is_finite() {
                scale[i] = scale[i].max(amp).max(q_eq[i].abs());
            }
        }
    }
    let top = scale.iter().fold(0.0f64, |m, x| m.max(*x));
    if top.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(failed(
            def,
            "the input moves nothing over the range (the linear response is zero)".into(),
        ));
    }
    // Times sqrt(n): the arclength then measures the coordinates' RMS change, so a chain's
    // curve takes as many steps as one mass's (with each coordinate at its own scale, the
    // path grew as sqrt(n) and a 100-mass chain took 1,100 points where 120 do).
    let coord_scale: Vec<f64> = scale.iter().map(|x| x.max(1e-6 * top)).collect();
    let root_n = (n as f64).sqrt();
    let y_scale: Vec<f64> = (0..n * width)
        .map(|k| coord_scale[k / width] * root_n)
        .collect();
    let kmax = (0..n).map(|i| kt[(i, i)].abs()).fold(0.0, f64::max);
    let force_scale = input_max
        .max(loads.f.iter().fold(0.0f64, |m, x| m.max(x.abs())))
        .max(kmax * top)
        .max(f64::MIN_POSITIVE);
    let settings = Settings {
        y_scale,
        lambda_scale: to - from,
        lambda_min: from,
        lambda_max: to,
        ds: 0.005,
        ds_min: 1e-9,
        ds_max: 0.02,
        y_tol: 1e-11,
        r_tol: 1e-11 * force_scale,
        max_points: 20_000,
        max_turn: 0.12,
    };
    // The start at `from`: Newton from the linear solution; failing that, from the
    // solution at a smaller input raised in steps.
    let z_lin = linear(from, bal.phasor_at(from));
    let z0 = match continuation::solve_at(&mut bal, &z_lin, from, &settings, 50) {
        Some((z, _)) => z,
        None => {
            let mut z = z_lin.clone();
            let mut ok = false;
            for step in 1..=20 {
                bal.input_scale = step as f64 / 20.0;
                match continuation::solve_at(&mut bal, &z, from, &settings, 50) {
                    Some((zz, _)) => {
                        z = zz;
                        ok = step == 20;
                    }
                    None => break,
                }
            }
            bal.input_scale = 1.0;
            if !ok {
                return Err(failed(
                    def,
                    format!(
                        "no periodic solution was found at `from` = {} rad/s by Newton from the linear response: start the range where the response is nearly linear",
                        format_sig(from, 4)
                    ),
                ));
            }
            z
        }
    };
    let trace = continuation::trace(&mut bal, &z0, from, &settings).ok_or_else(|| {
        failed(
            def,
            "the continuation could not start (a singular tangent at `from`)".into(),
        )
    })?;
    let stopped = match trace.end {
        End::Max => None,
        End::Min => Some(format!(
            "the curve turned back and left the range through `from` before reaching `to`: the response above {} rad/s lies on a branch this trace does not reach",
            format_sig(trace.points.iter().map(|p| p.lambda).fold(from, f64::max), 4)
        )),
        End::Points => Some(format!(
            "the continuation stopped after {} points before reaching `to`",
            trace.points.len()
        )),
        End::Stalled(w) => Some(format!(
            "the continuation stalled at {} rad/s (no step converged): the curve may branch or end there",
            format_sig(w, 4)
        )),
    };
    // Stability of every point.
    let minv = crate::numerics::dense::inverse(&m)
        .ok_or_else(|| failed(def, "the mass matrix is singular".into()))?;
    let mut multiplier = |p: &Point| -> Result<f64, AnalysisError> {
        match stability {
            Stability::Floquet => {
                floquet::largest_multiplier(&bal, &minv, &p.y, p.lambda).map_err(|e| {
                    failed(
                        def,
                        format!("the stability (Floquet) integration failed: {e}"),
                    )
                })
            }
            // |mu| = e^{Re s T} of the leading exponent.
            Stability::Hill => hill::largest_exponent(&mut bal, &minv, &p.y, p.lambda)
                .map(|re| (re * std::f64::consts::TAU / p.lambda).exp())
                .ok_or_else(|| {
                    failed(
                        def,
                        format!(
                            "Hill's eigenvalues failed at {} rad/s",
                            format_sig(p.lambda, 5)
                        ),
                    )
                }),
        }
    };
    // Every point is tested on a small model. On a large one (Hill's eigenproblem of order
    // 2N, or a monodromy of (2n)^2 states, at every point would take minutes) one point in
    // the middle of each stretch between folds is, and the stretch takes its verdict: the
    // stability of a branch changes at its folds (a real exponent through 0), so this
    // misses only the other bifurcations, and the report says so.
    let per_point = match stability {
        Stability::Hill => 2 * n * width <= 120,
        Stability::Floquet => n <= 12,
    };
    let mut mus = vec![f64::NAN; trace.points.len()];
    if per_point {
        for (mu, p) in mus.iter_mut().zip(&trace.points) {
            *mu = multiplier(p)?;
        }
    } else {
        let mut edges: Vec<usize> = vec![0];
        edges.extend(trace.folds.iter().map(|(i, _)| i + 1));
        edges.push(trace.points.len());
        for w in edges.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            if hi <= lo {
                continue;
            }
            let mid = (lo + hi - 1) / 2;
            let mu = multiplier(&trace.points[mid])?;
            mus[lo..hi].iter_mut().for_each(|m| *m = -mu);
            mus[mid] = mu;
        }
        notes.push(format!(
            "stability tested at one point of each stretch between folds ({} unknowns make a test at every point costly): a bifurcation other than a fold would go unseen",
            n * width
        ));
    }
    // A stretch's verdict is carried as -|mu| on its untested points (NaN-free, sign marks).
    let mut points = Vec::with_capacity(trace.points.len());
    let mut arc = 0.0;
    for (k, (p, &mu)) in trace.points.iter().zip(&mus).enumerate() {
        if k > 0 {
            arc += scaled_distance(&trace.points[k - 1], p, &settings);
        }
        let (amp, da) = amplitude_rate(&p.y, &p.tangent, &o, width, &settings.y_scale);
        points.push(CurvePoint {
            w: p.lambda,
            amplitude: amp,
            multiplier: mu.abs(),
            tested: mu >= 0.0,
            stable: mu.abs() <= 1.0 + STABLE_TOL,
            s: arc,
            dw: p.lambda_rate() * settings.lambda_scale,
            da,
        });
    }
    let folds: Vec<Fold> = trace
        .folds
        .iter()
        .map(|(i, f)| Fold {
            w: f.lambda,
            amplitude: bal.amplitude(&f.y, &o),
            sweep_up: f.lambda >= trace.points[*i].lambda,
        })
        .collect();
    // A change of stability away from every fold is a multiplier leaving the unit circle
    // through -1 or as a complex pair (period doubling, a torus), or a sign that the
    // harmonics do not resolve the motion there (the approximate orbit's multipliers, not
    // the balance's folds, then decide): either way the user should know.
    for i in 1..points.len() {
        if points[i].stable != points[i - 1].stable
            && !trace.folds.iter().any(|&(f, _)| f + 2 >= i && f <= i + 1)
        {
            notes.push(format!(
                "the stability changes between {} and {} rad/s, away from any fold: a Floquet multiplier leaves the unit circle there other than through +1 (a period-doubling or torus bifurcation), or {} not resolve the motion (raise `harmonics` to tell)",
                format_sig(points[i - 1].w, 5),
                format_sig(points[i].w, 5),
                harmonics_do(harmonics)
            ));
        }
    }
    // The peak: the largest stable amplitude, refined on the curve about the best point.
    let best = points
        .iter()
        .enumerate()
        .filter(|(_, p)| p.stable)
        .max_by(|a, b| a.1.amplitude.total_cmp(&b.1.amplitude))
        .map(|(i, _)| i);
    let peak = match best {
        Some(i) => refine_peak(&mut bal, &trace.points, i, &o, &settings)
            .unwrap_or((points[i].amplitude, points[i].w)),
        None => (f64::NAN, f64::NAN),
    };
    if best.is_none() {
        notes.push("no point of the curve is stable".into());
    }
    // The backbone, from the linear mode nearest the peak that the output sees.
    let top_amp = points.iter().fold(0.0f64, |m, p| m.max(p.amplitude));
    let mut backbone_pts = Vec::new();
    let mut backbone_at_peak = None;
    if peak.0.is_finite() && top_amp > 0.0 {
        if let Ok((lambdas, shapes)) = crate::numerics::dense::generalized_symmetric(&kt, &m) {
            let seen = |j: usize| (0..n).map(|i| o[i] * shapes[(i, j)]).sum::<f64>();
            let big = (0..lambdas.len())
                .map(|j| seen(j).abs())
                .fold(0.0f64, f64::max);
            let mode = (0..lambdas.len())
                .filter(|&j| lambdas[j] > 0.0 && seen(j).abs() > 1e-6 * big)
                .min_by(|&a, &b| {
                    let d = |j: usize| (lambdas[j].sqrt() - peak.1).abs();
                    d(a).total_cmp(&d(b))
                });
            if let Some(j) = mode {
                let s = seen(j);
                let phi: Vec<f64> = (0..n).map(|i| shapes[(i, j)] / s).collect();
                (backbone_pts, backbone_at_peak) = backbone::backbone(
                    &mut bal,
                    &o,
                    &q_eq,
                    lambdas[j].sqrt(),
                    &phi,
                    1e-3 * top_amp,
                    1.05 * top_amp,
                    peak.0,
                    &coord_scale,
                    to - from,
                )
                .unwrap_or_default();
            }
        }
        if backbone_pts.is_empty() {
            notes.push("the backbone (free, undamped motion) could not be traced".into());
        }
    }
    // The jumps: of the first pair of folds along the curve, the one with the larger
    // amplitude ends the large branch (the jump down), the other the small one (up).
    let (jump_down, jump_up) = match folds.as_slice() {
        [] => (None, None),
        [f] => {
            notes.push(format!(
                "one fold only, at {} rad/s: the curve's other turn lies outside the range",
                format_sig(f.w, 6)
            ));
            (None, None)
        }
        [f1, f2, ..] => {
            if f1.amplitude >= f2.amplitude {
                (Some(f1.clone()), Some(f2.clone()))
            } else {
                (Some(f2.clone()), Some(f1.clone()))
            }
        }
    };
    // Checks by time integration: the peak's state must repeat, and slow sweeps must jump
    // at the folds.
    let (mut drift, mut sweeps) = (None, None);
    let mut untrusted_checks = Vec::new();
    if check_on {
        if let Some(i) = best {
            let p = &trace.points[i];
            drift = check::drift(&bal, &minv, &o, &p.y, p.lambda, &coord_scale, 20);
            match drift {
                Some(d) if d > 1e-2 => notes.push(format!(
                    "integrated from the peak's balanced state, the motion leaves it by {} of its amplitude within 20 periods: {} not resolve this motion (raise `harmonics`), or it is not the stable orbit the balance says",
                    format_sig(d, 2),
                    harmonics_do(harmonics)
                )),
                None => notes.push("the integration from the peak's state failed".into()),
                _ => {}
            }
        }
        if folds.len() >= 2 {
            sweeps = sweep_check(
                &bal,
                &minv,
                &o,
                &trace.points,
                &folds,
                from,
                to,
                &coord_scale,
            );
            match &sweeps {
                Some(sw) => {
                    let near = |f: &Option<Fold>, band: Option<(f64, f64)>| match (f, band) {
                        (Some(f), Some((a, b))) => {
                            let pad = b - a;
                            f.w >= a - pad && f.w <= b + pad
                        }
                        _ => false,
                    };
                    let (up_fold, down_fold) = if jump_down.as_ref().is_some_and(|f| f.sweep_up) {
                        (&jump_down, &jump_up)
                    } else {
                        (&jump_up, &jump_down)
                    };
                    if !near(up_fold, sw.up_sweep_jump) || !near(down_fold, sw.down_sweep_jump) {
                        untrusted_checks.push("stepped sweeps by time integration do not jump at the balanced curve's folds (see the sweep lines): the balance is not the motion the model makes".to_string());
                    }
                    if !sw.settled {
                        notes.push("some sweep frequencies did not settle within 300 periods (light damping): the sweeps' amplitudes there are not steady".into());
                    }
                }
                None => notes.push("the stepped sweeps by integration failed".into()),
            }
        }
    }
    // One coordinate: the textbook's straightforward expansion at the input's frequency.
    let perturbation = match own_w {
        Some(w) if n == 1 && w > 0.0 => {
            perturbation::expand(&bal, q_eq[0], kt[(0, 0)], ct[(0, 0)], w)
        }
        _ => None,
    };
    let stopped = stopped.or_else(|| untrusted_checks.first().cloned());
    Ok(HarmonicBalanceResult {
        input: input.text.clone(),
        output: output.text.clone(),
        kind,
        harmonics,
        stability,
        from,
        to,
        points,
        folds,
        peak,
        jump_down,
        jump_up,
        backbone: backbone_pts,
        backbone_at_peak,
        drift,
        sweeps,
        perturbation,
        stopped,
        steps: trace.steps,
        rejected: trace.rejected,
        notes,
    })
}

/// "1 harmonic does" or "N harmonics do", for the notes that blame too few of them.
fn harmonics_do(h: usize) -> String {
    if h == 1 {
        "1 harmonic does".into()
    } else {
        format!("{h} harmonics do")
    }
}

/// The distance between two points in the continuation's scaled variables.
fn scaled_distance(a: &Point, b: &Point, s: &Settings) -> f64 {
    let mut d: f64 =
        a.y.iter()
            .zip(&b.y)
            .zip(&s.y_scale)
            .map(|((x, y), sc)| ((x - y) / sc).powi(2))
            .sum();
    d += ((a.lambda - b.lambda) / s.lambda_scale).powi(2);
    d.sqrt()
}

/// The output's first-harmonic amplitude at z and its rate along the unit tangent (whose
/// components are per scaled unknown).
fn amplitude_rate(z: &[f64], t: &[f64], o: &[f64], width: usize, y_scale: &[f64]) -> (f64, f64) {
    let (mut a, mut b, mut da, mut db) = (0.0, 0.0, 0.0, 0.0);
    for (i, oi) in o.iter().enumerate() {
        let (ca, cb) = (i * width + 1, i * width + 2);
        a += oi * z[ca];
        b += oi * z[cb];
        da += oi * t[ca] * y_scale[ca];
        db += oi * t[cb] * y_scale[cb];
    }
    let amp = a.hypot(b);
    let rate = if amp > 0.0 {
        (a * da + b * db) / amp
    } else {
        0.0
    };
    (amp, rate)
}

/// The largest amplitude on the curve near point i: golden-section search on the arclength
/// from point i-1 over the two steps around i.
fn refine_peak(
    bal: &mut Balance,
    pts: &[Point],
    i: usize,
    o: &[f64],
    s: &Settings,
) -> Option<(f64, f64)> {
    if i == 0 || i + 1 >= pts.len() {
        return None;
    }
    let from = &pts[i - 1];
    let span = scaled_distance(from, &pts[i], s) + scaled_distance(&pts[i], &pts[i + 1], s);
    let mut f = |sigma: f64| -> Option<(f64, f64)> {
        let p = continuation::correct(bal, from, sigma, s)?;
        Some((bal.amplitude(&p.y, o), p.lambda))
    };
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut lo, mut hi) = (0.0, span);
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let mut f1 = f(x1)?;
    let mut f2 = f(x2)?;
    for _ in 0..60 {
        if (hi - lo) <= 1e-10 * span {
            break;
        }
        if f1.0 > f2.0 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1)?;
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2)?;
        }
    }
    let best = if f1.0 > f2.0 { f1 } else { f2 };
    // Only a maximum inside the bracket refines the point; at its ends it is the point's.
    (best.0 >= bal.amplitude(&pts[i].y, o)).then_some(best)
}

fn quantities(r: &HarmonicBalanceResult) -> Quantities {
    let mut q = Quantities::default();
    let d = r.kind.dim();
    let rad_s = Dim::new(0, 0, -1, 1);
    q.push(
        "amplitude",
        Node::Curve(std::sync::Arc::new(Curve {
            s: r.points.iter().map(|p| p.s).collect(),
            x: r.points.iter().map(|p| p.w).collect(),
            dx: r.points.iter().map(|p| p.dw).collect(),
            y: r.points.iter().map(|p| p.amplitude).collect(),
            dy: r.points.iter().map(|p| p.da).collect(),
            counted: r.points.iter().map(|p| p.stable).collect(),
            x_dim: rad_s,
            dim: d,
        })),
    );
    q.push("peak", Node::value(r.peak.0, d));
    q.push("peak_frequency", Node::value(r.peak.1, rad_s));
    if let Some(f) = &r.jump_down {
        q.push("jump_down", Node::value(f.w, rad_s));
        q.push("jump_down_amplitude", Node::value(f.amplitude, d));
    }
    if let Some(f) = &r.jump_up {
        q.push("jump_up", Node::value(f.w, rad_s));
        q.push("jump_up_amplitude", Node::value(f.amplitude, d));
    }
    if let Some(w) = r.backbone_at_peak {
        q.push("backbone_frequency", Node::value(w, rad_s));
    }
    if let Some(d) = r.drift {
        q.push("check_drift", Node::value(d, Dim::NONE));
    }
    if let Some(sw) = &r.sweeps {
        if let Some((a, b)) = sw.up_sweep_jump {
            q.push("sweep_up_jump", Node::value(0.5 * (a + b), rad_s));
        }
        if let Some((a, b)) = sw.down_sweep_jump {
            q.push("sweep_down_jump", Node::value(0.5 * (a + b), rad_s));
        }
    }
    if let Some(p) = &r.perturbation {
        // perturbation.x1_cos[h] / x1_sin[h], h = 1..=3 (the constant as x1_constant).
        let take = |f: fn(&(f64, f64)) -> f64| {
            Node::list(p.x1[1..].iter().map(|c| Node::value(f(c), d)).collect())
        };
        q.push("perturbation_frequency", Node::value(p.w, rad_s));
        q.push("perturbation_x0_cos", Node::value(p.x0.0, d));
        q.push("perturbation_x0_sin", Node::value(p.x0.1, d));
        q.push("perturbation_x1_constant", Node::value(p.x1[0].0, d));
        q.push("perturbation_x1_cos", take(|c| c.0));
        q.push("perturbation_x1_sin", take(|c| c.1));
    }
    q.push("folds", Node::value(r.folds.len() as f64, Dim::NONE));
    q.push(
        "fold_frequency",
        Node::list(r.folds.iter().map(|f| Node::value(f.w, rad_s)).collect()),
    );
    q.push("points", Node::value(r.points.len() as f64, Dim::NONE));
    q
}

/// The stepped sweeps up and down by integration, over 40 frequencies across the range and
/// 20 more across the folds (their span and half of it each side), each from the last
/// state. Each sweep's jump is the step at the edge of the hysteresis band (where the two
/// sweeps disagree): the up-sweep's at its upper edge, the down-sweep's at its lower.
#[allow(clippy::too_many_arguments)]
fn sweep_check(
    bal: &Balance,
    minv: &Mat<f64>,
    o: &[f64],
    pts: &[Point],
    folds: &[Fold],
    from: f64,
    to: f64,
    scale: &[f64],
) -> Option<Sweeps> {
    let (lo, hi) = folds
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), f| {
            (a.min(f.w), b.max(f.w))
        });
    let span = (hi - lo).max(1e-6 * (to - from));
    let mut ws: Vec<f64> = (0..40)
        .map(|k| from + (to - from) * k as f64 / 39.0)
        .collect();
    ws.extend((0..=20).map(|k| lo - 0.5 * span + 2.0 * span * k as f64 / 20.0));
    ws.retain(|w| *w >= from && *w <= to);
    ws.sort_by(|a, b| a.total_cmp(b));
    ws.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * (to - from));
    let n = bal.n;
    let start = |p: &Point| {
        let mut q = vec![0.0; n];
        let mut v = vec![0.0; n];
        bal.state_at_time(&p.y, p.lambda, 0.0, &mut q, &mut v);
        q.into_iter().chain(v).collect::<Vec<f64>>()
    };
    let (first, last) = (pts.first()?, pts.last()?);
    let (up, s1) = check::stepped_sweep(bal, minv, o, &ws, &start(first), scale, 300)?;
    let rev: Vec<f64> = ws.iter().rev().copied().collect();
    let (mut down, s2) = check::stepped_sweep(bal, minv, o, &rev, &start(last), scale, 300)?;
    down.reverse();
    let top = up.iter().chain(&down).fold(0.0f64, |m, a| m.max(*a));
    let differ: Vec<usize> = (0..ws.len())
        .filter(|&k| (up[k] - down[k]).abs() > 1e-2 * top)
        .collect();
    let (up_sweep_jump, down_sweep_jump) = match (differ.first(), differ.last()) {
        (Some(&a), Some(&b)) => (
            (b + 1 < ws.len()).then(|| (ws[b], ws[b + 1])),
            (a > 0).then(|| (ws[a - 1], ws[a])),
        ),
        _ => (None, None),
    };
    Some(Sweeps {
        w: ws,
        up,
        down,
        up_sweep_jump,
        down_sweep_jump,
        settled: s1 && s2,
    })
}
