//! `analysis frf { input, output, from, to, points [, quantity, spacing, method, modes] }`:
//! the frequency response of an output port (or an element's force or deflection) to one
//! input (a force or moment per unit amplitude, or a support's motion per unit displacement).
//!
//! Two routes. `direct` solves Z(w) X = F at every frequency (exact for any damping,
//! hysteretic included). `modal` sums the undamped modes,
//! H(w) = sum_r (o . phi_r)(phi_r . f) / (w_r^2 - w^2 + i w phi_r^T C phi_r), exact with all
//! modes when the damping is proportional, and O(modes) per frequency. The default is
//! modal where it is exact, direct otherwise.

use crate::analysis::eigen::modes::{modal_damping_matrix, modal_zetas};
use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::options;
use crate::analysis::options::Words;
use crate::analysis::registry::{Analysis, Solved, EXPRESSION, NAME};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::eval::Takes;
use crate::eval::{AnalysisDef, AnalysisKey};
use crate::model::TargetKind;
use crate::model::{CoordKind, PortKind};
use crate::numerics::dense::solve_complex;
use crate::units::{format_sig, Dim};
use faer::{c64, Mat};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrfQuantity {
    Displacement,
    Velocity,
    Acceleration,
    Force,
}

impl FrfQuantity {
    pub fn word(self) -> &'static str {
        match self {
            FrfQuantity::Displacement => "displacement",
            FrfQuantity::Velocity => "velocity",
            FrfQuantity::Acceleration => "acceleration",
            FrfQuantity::Force => "force",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Peak {
    pub omega: f64,
    /// |H| at the peak, per unit input.
    pub magnitude: f64,
    /// Half-power frequencies around it, where |H| = peak / sqrt 2.
    pub half_power: Option<(f64, f64)>,
    /// zeta ~ (w2 - w1) / (2 w_peak)
    pub zeta: Option<f64>,
    /// An undamped resonance: the response is unbounded there.
    pub unbounded: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FrfResult {
    pub input: String,
    pub output: String,
    pub quantity: FrfQuantity,
    pub method: String,
    pub modes_used: Option<usize>,
    pub omegas: Vec<f64>,
    /// Response per unit input.
    pub h: Vec<c64>,
    /// |input| at each frequency, for the input's declared amplitude (None: not frequency-domain).
    pub input_amplitude: Option<Vec<f64>>,
    pub h_dim: Dim,
    pub out_dim: Dim,
    pub peaks: Vec<Peak>,
    pub natural: Vec<f64>,
    pub user_points: usize,
    pub spacing_log: bool,
}

/// How the response at one frequency is computed.
enum Evaluator {
    Direct {
        k: Mat<f64>,
        m: Mat<f64>,
        c: Mat<f64>,
        kl: Mat<f64>,
        /// Z(w)'s half-bandwidth when it is narrow: solved banded then.
        band: Option<usize>,
        /// Members' elements, replaced at each w by their exact dynamic stiffness.
        pieces: Vec<crate::model::member::MemberElement<crate::assembly::Dof>>,
    },
    Modal {
        w2: Vec<f64>,
        /// phi_r^T C phi_r
        d: Vec<f64>,
        /// o . phi_r (complex parts: constant and times i w)
        o0: Vec<c64>,
        o1: Vec<c64>,
        /// phi_r . f (parts: constant, times i w, times -w^2)
        f0: Vec<f64>,
        f1: Vec<f64>,
        f2: Vec<f64>,
        /// (o0 . phi_r)(phi_r . f0) when the input and output have no i w or w^2 parts (a
        /// force in, a displacement out: the common case), so each evaluation is one real
        /// loop.
        real_residues: Option<Vec<f64>>,
    },
}

/// Input vector f(w) = f0 + i w f1 - w^2 f2, output o(w) = o0 + i w o1, feed-through
/// d0 + i w d1. A support's motion Y drives through the springs (k_col), the dampers
/// (c_col) and the inertia of the bodies it carries (m_col: F = m_col y'' = -w^2 m_col Y).
struct Io {
    f0: Vec<f64>,
    f1: Vec<f64>,
    f2: Vec<f64>,
    o0: Vec<f64>,
    o1: Vec<f64>,
    d0: f64,
    d1: f64,
}

impl Evaluator {
    fn h(&self, io: &Io, w: f64) -> c64 {
        let iw = c64::new(0.0, w);
        let base = match self {
            Evaluator::Direct {
                k,
                m,
                c,
                kl,
                band,
                pieces,
            } => {
                let exact = crate::assembly::member_correction(pieces, w);
                let fr: Vec<f64> = io
                    .f0
                    .iter()
                    .zip(&io.f2)
                    .map(|(a, b)| a - w * w * b)
                    .collect();
                let fi: Vec<f64> = io.f1.iter().map(|x| x * w).collect();
                let (x, _) = match band {
                    Some(b) => {
                        let corr = super::kernel::BandCorrection::new(&exact, k.nrows(), *b);
                        crate::numerics::banded::solve_complex_banded(
                            k.nrows(),
                            *b,
                            |i, j| {
                                c64::new(
                                    k[(i, j)] - w * w * m[(i, j)] + corr.get(i, j),
                                    w * c[(i, j)] + kl[(i, j)],
                                )
                            },
                            &fr,
                            &fi,
                        )
                    }
                    None => {
                        let mut re = k - m * faer::Scale(w * w);
                        super::kernel::add_correction(&mut re, &exact);
                        let im = c * faer::Scale(w) + kl;
                        solve_complex(&re, &im, &fr, &fi)
                    }
                };
                x.iter()
                    .enumerate()
                    .map(|(i, xi)| c64::new(io.o0[i], w * io.o1[i]) * xi)
                    .fold(c64::new(0.0, 0.0), |a, b| a + b)
            }
            Evaluator::Modal {
                w2,
                d,
                real_residues: Some(res),
                ..
            } => {
                // sum r / (w_r^2 - w^2 + i w d_r) with real residues r.
                let mut re = 0.0;
                let mut im = 0.0;
                for r in 0..w2.len() {
                    let res = res[r];
                    let (a, b) = (w2[r] - w * w, w * d[r]);
                    let den = a * a + b * b;
                    re += res * a / den;
                    im -= res * b / den;
                }
                c64::new(re, im)
            }
            Evaluator::Modal {
                w2,
                d,
                o0,
                o1,
                f0,
                f1,
                f2,
                ..
            } => {
                let mut acc = c64::new(0.0, 0.0);
                for r in 0..w2.len() {
                    let den = c64::new(w2[r] - w * w, w * d[r]);
                    let num = (o0[r] + iw * o1[r]) * c64::new(f0[r] - w * w * f2[r], w * f1[r]);
                    acc += num / den;
                }
                acc
            }
        };
        base + c64::new(io.d0, w * io.d1)
    }
}

/// An input's forcing (f0 + i w f1 - w^2 f2), its dimension, its declared amplitude as a
/// function of w, and the support it is (if it is one).
type InputParts = (
    Vec<f64>,
    Vec<f64>,
    Vec<f64>,
    Dim,
    Option<Box<dyn Fn(f64) -> f64>>,
    Option<usize>,
);

/// `analysis frf`.
pub struct Frf;

/// `method = direct | modal`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrfMethod {
    Direct,
    Modal,
}

crate::analysis::options::option_words!(FrfMethod { "direct" => FrfMethod::Direct, "modal" => FrfMethod::Modal });

/// `spacing = linear | log` of the user's grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spacing {
    Linear,
    Log,
}

crate::analysis::options::option_words!(Spacing { "linear" => Spacing::Linear, "log" => Spacing::Log });

crate::analysis::options::option_words!(FrfQuantity {
    "displacement" => FrfQuantity::Displacement,
    "velocity" => FrfQuantity::Velocity,
    "acceleration" => FrfQuantity::Acceleration,
    "force" => FrfQuantity::Force,
});

impl Analysis for Frf {
    fn word(&self) -> &'static str {
        "frf"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("input", NAME),
            ("output", NAME),
            ("from", EXPRESSION),
            ("to", EXPRESSION),
            ("points", EXPRESSION),
            ("method", Takes::Words(FrfMethod::WORDS)),
            ("modes", EXPRESSION),
            ("quantity", Takes::Words(FrfQuantity::WORDS)),
            ("spacing", Takes::Words(Spacing::WORDS)),
        ]
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        Ok(Solved::new(r, q))
    }
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(FrfResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let dynamic = ctx.dynamic()?;
    let missing = |key: &str, example: &str| AnalysisError::Option {
        span: def.span,
        message: format!("`analysis frf` needs `{key}`"),
        label: format!("no `{key}`"),
        help: Some(example.into()),
    };
    let target = |key: &str| {
        options::target(&a.targets, def, key, || {
            missing(
                key,
                "e.g. `analysis frf { input = F, output = m2, from = 1 rad/s, to = 100 rad/s, points = 400 }`",
            )
        })
    };
    let input = target("input")?;
    let output = target("output")?;
    let quantity = options::choice(def, "quantity", FrfQuantity::Displacement)?;
    let nred = a.dofs.len();
    let n = dynamic.n();

    // Input: f(w) = f0 + i w f1 - w^2 f2 on the reduced coordinates, and its declared
    // amplitude.
    let (f0, f1, f2, in_dim, declared, input_kind): InputParts = match &input.kind {
        TargetKind::Load(i) => {
            let l = &a.loads[*i];
            let sig = l.signal.signal.clone();
            let declared: Option<Box<dyn Fn(f64) -> f64>> = if sig.is_frequency_domain() {
                Some(Box::new(move |w| {
                    sig.phasor_at(w).map_or(0.0, |(r, i)| r.hypot(i))
                }))
            } else {
                None
            };
            (
                l.on.dense(nred),
                vec![0.0; nred],
                vec![0.0; nred],
                l.signal.dim,
                declared,
                None,
            )
        }
        TargetKind::Support(i) => {
            let s = &a.supports[*i];
            let sig = s.signal.signal.clone();
            let declared: Option<Box<dyn Fn(f64) -> f64>> = if sig.is_frequency_domain() {
                Some(Box::new(move |w| {
                    sig.phasor_at(w).map_or(0.0, |(r, i)| r.hypot(i))
                }))
            } else {
                None
            };
            // F = k_col y + c_col y' + m_col y'' (assembly::Columns): a pendulum hung
            // from the support is driven by its acceleration alone.
            (
                s.columns.k.clone(),
                s.columns.c.clone(),
                s.columns.m.clone(),
                s.kind.dim(),
                declared,
                Some(*i),
            )
        }
        _ => {
            return Err(AnalysisError::Option {
                span: input.span,
                message: format!("`input = {}` names no force, moment or support", input.text),
                label: "not an input".into(),
                help: Some(
                    "the input is a `force`, `moment` or `support` element of the model".into(),
                ),
            })
        }
    };

    // Output functional o(w) = o0 + i w o1 on the reduced coordinates, plus feed-through
    // from a support input into an element's force or deflection.
    let mut d0 = 0.0;
    let mut d1 = 0.0;
    let (o0, o1, base_out_dim) = match (&output.kind, quantity) {
        (TargetKind::Port(port), q) if q != FrfQuantity::Force => {
            let lin = &port.lin;
            let kind = match port.kind {
                PortKind::Rotation => CoordKind::Rotation,
                _ => CoordKind::Translation,
            };
            if let (Some(si), Some((sj, s))) = (input_kind, lin.support) {
                if si == sj {
                    d0 = s;
                }
            }
            (lin.dense(nred), vec![0.0; nred], kind.dim())
        }
        (TargetKind::Spring(i) | TargetKind::Damper(i), q) => {
            let link = if matches!(output.kind, TargetKind::Spring(_)) {
                &a.springs[*i]
            } else {
                &a.dampers[*i]
            };
            let delta = link.delta.dense(nred);
            let s = match (input_kind, link.delta.support) {
                (Some(si), Some((sj, s))) if si == sj => s,
                _ => 0.0,
            };
            if q == FrfQuantity::Force {
                // F = (k + i w c)(delta . x + s Y)
                let (kk, cc) = if matches!(output.kind, TargetKind::Spring(_)) {
                    (link.value, 0.0)
                } else {
                    (0.0, link.value)
                };
                d0 = kk * s;
                d1 = cc * s;
                let dim = if link.kind == CoordKind::Rotation {
                    Dim::new(1, 2, -2, 0)
                } else {
                    Dim::FORCE
                };
                (
                    delta.iter().map(|x| x * kk).collect(),
                    delta.iter().map(|x| x * cc).collect(),
                    dim,
                )
            } else {
                d0 = s;
                (delta, vec![0.0; nred], link.kind.dim())
            }
        }
        _ => {
            return Err(AnalysisError::Option {
                span: output.span,
                message: format!(
                    "`quantity = force` needs an element as `output`, not `{}`",
                    output.text
                ),
                label: "a port".into(),
                help: Some("name a spring or damper, whose force is the output".into()),
            })
        }
    };
    let out_dim = match quantity {
        FrfQuantity::Velocity => base_out_dim.div(Dim::TIME),
        FrfQuantity::Acceleration => base_out_dim.div(Dim::TIME).div(Dim::TIME),
        _ => base_out_dim,
    };
    let h_dim = out_dim.div(in_dim.without_angles());

    // Project onto the dynamic coordinates.
    let pf0 = dynamic.project(&f0);
    let pf1 = dynamic.project(&f1);
    let pf2 = dynamic.project(&f2);
    let po0 = dynamic.project(&o0);
    let po1 = dynamic.project(&o1);

    // Damping and the route.
    let eig = ctx.eigen(def.span)?;
    let mut c = dynamic.c.clone();
    if let Some(md) = &a.modal_damping {
        let zetas =
            modal_zetas(&md.zeta, eig.lambdas.len()).map_err(|given| AnalysisError::Option {
                span: md.span,
                message: format!("`zeta` has {given} values for {} modes", eig.lambdas.len()),
                label: "one value per mode".into(),
                help: None,
            })?;
        c = &c + modal_damping_matrix(dynamic, eig, &zetas);
    }
    let phi = &eig.phi_full;
    let nm = eig.lambdas.len();
    let dmat = phi.transpose() * &c * phi;
    let diag_max = (0..nm).fold(0.0f64, |m, i| m.max(dmat[(i, i)].abs()));
    let mut off = 0.0f64;
    for i in 0..nm {
        for j in 0..nm {
            if i != j {
                off = off.max(dmat[(i, j)].abs());
            }
        }
    }
    let proportional = off <= 1e-9 * diag_max.max(f64::MIN_POSITIVE);
    // Members are exact only through their dynamic stiffness: the FE modes are not.
    let modal_ok = proportional
        && dynamic.first_order.is_empty()
        && dynamic.k_loss.is_none()
        && dynamic.pieces.is_empty();
    let want = match def.option("method") {
        Some(_) => Some(options::choice(def, "method", FrfMethod::Direct)?),
        None => None,
    };
    if want == Some(FrfMethod::Modal) && !modal_ok {
        return Err(AnalysisError::Option {
            span: options::span(def, "method").unwrap_or(def.span),
            message: "modal superposition of the undamped modes is not exact here".into(),
            label: "damping is not proportional (or hysteretic, or a node is damper-held)".into(),
            help: Some("use `method = direct`".into()),
        });
    }
    let modes_req = options::count(def, "modes")?;
    if let Some((k, span)) = modes_req {
        if k > nm {
            return Err(AnalysisError::CountTooLarge {
                span,
                count: k,
                dofs: nm,
                help: format!("the model has {nm} modes"),
            });
        }
    }
    let use_modal = want != Some(FrfMethod::Direct) && (modal_ok || want == Some(FrfMethod::Modal));
    let (eval, method, modes_used) = if use_modal {
        let count = modes_req.map_or(nm, |x| x.0);
        let mut w2 = Vec::new();
        let mut d = Vec::new();
        let (mut mo0, mut mo1) = (Vec::new(), Vec::new());
        let (mut mf0, mut mf1, mut mf2) = (Vec::new(), Vec::new(), Vec::new());
        for r in 0..count {
            let col = |v: &[f64]| -> f64 { (0..n).map(|i| phi[(i, r)] * v[i]).sum() };
            w2.push(eig.lambdas[r]);
            d.push(dmat[(r, r)]);
            mo0.push(c64::new(col(&po0), 0.0));
            mo1.push(c64::new(col(&po1), 0.0));
            mf0.push(col(&pf0));
            mf1.push(col(&pf1));
            mf2.push(col(&pf2));
        }
        let label = if count < nm {
            format!("modal superposition, {count} of {nm} modes")
        } else {
            format!("modal superposition, all {nm} modes (exact)")
        };
        let real_residues = (po1.iter().all(|x| *x == 0.0)
            && pf1.iter().all(|x| *x == 0.0)
            && pf2.iter().all(|x| *x == 0.0))
        .then(|| mo0.iter().zip(&mf0).map(|(o, f)| o.re * f).collect());
        (
            Evaluator::Modal {
                w2,
                d,
                o0: mo0,
                o1: mo1,
                f0: mf0,
                f1: mf1,
                f2: mf2,
                real_residues,
            },
            label,
            Some(count),
        )
    } else {
        (
            Evaluator::Direct {
                band: crate::analysis::frequency::kernel::direct_band(dynamic, &c),
                k: dynamic.k.clone(),
                m: dynamic.m.clone(),
                c: c.clone(),
                kl: dynamic
                    .k_loss
                    .clone()
                    .unwrap_or_else(|| Mat::zeros(dynamic.n(), dynamic.n())),
                pieces: dynamic.pieces.clone(),
            },
            if dynamic.pieces.is_empty() {
                "direct solve of Z(w) X = F".to_string()
            } else {
                "direct solve of Z(w) X = F, the members by their exact dynamic stiffness"
                    .to_string()
            },
            None,
        )
    };
    let io = Io {
        f0: pf0,
        f1: pf1,
        f2: pf2,
        o0: po0,
        o1: po1,
        d0,
        d1,
    };
    let scale = |w: f64, h: c64| -> c64 {
        match quantity {
            FrfQuantity::Velocity => c64::new(0.0, w) * h,
            FrfQuantity::Acceleration => h * (-w * w),
            _ => h,
        }
    };
    let hq = |w: f64| scale(w, eval.h(&io, w));

    // The grid: the user's points, plus points clustered around every natural frequency in
    // range so no resonance is missed at a coarse grid.
    let natural_all: Vec<f64> = eig.lambdas.iter().map(|l| l.max(0.0).sqrt()).collect();
    let wmax = natural_all.iter().fold(0.0f64, |m, w| m.max(*w));
    let (from, to) = match (
        options::frequency(def, "from")?,
        options::frequency(def, "to")?,
    ) {
        (Some(f), Some(t)) => (f, t),
        (f, t) => {
            let lo = natural_all
                .iter()
                .copied()
                .filter(|w| *w > 1e-6 * wmax)
                .fold(f64::INFINITY, f64::min);
            let lo = if lo.is_finite() { lo / 10.0 } else { 0.1 };
            (
                f.unwrap_or((lo, def.span)),
                t.unwrap_or(((2.0 * wmax).max(lo * 10.0), def.span)),
            )
        }
    };
    if to.0 <= from.0 || from.0 < 0.0 || to.0.is_nan() || from.0.is_nan() {
        return Err(AnalysisError::Option {
            span: to.1,
            message: "`to` must be above `from` (both non-negative)".into(),
            label: "empty range".into(),
            help: None,
        });
    }
    let spacing_log = options::choice(def, "spacing", Spacing::Linear)? == Spacing::Log;
    if spacing_log && from.0 <= 0.0 {
        return Err(AnalysisError::Option {
            span: from.1,
            message: "a log spacing needs `from` above zero".into(),
            label: "zero".into(),
            help: None,
        });
    }
    let points = options::count_from(def, "points", 2)?.map_or(400, |x| x.0);
    let mut omegas: Vec<f64> = (0..points)
        .map(|i| {
            let u = i as f64 / (points - 1) as f64;
            if spacing_log {
                from.0 * (to.0 / from.0).powf(u)
            } else {
                from.0 + (to.0 - from.0) * u
            }
        })
        .collect();
    let natural: Vec<f64> = natural_all
        .iter()
        .copied()
        .filter(|w| *w > from.0 && *w < to.0 && *w > 1e-6 * wmax)
        .collect();
    for (r, &wr) in natural_all.iter().enumerate() {
        if !(wr > from.0 && wr < to.0) || wr <= 1e-6 * wmax {
            continue;
        }
        let zeta = if wr > 0.0 {
            dmat[(r, r)] / (2.0 * wr)
        } else {
            0.0
        };
        let z = zeta.abs().max(1e-3);
        // Within a few half-power bandwidths (zeta w_r) of the resonance; the peak itself is
        // then found by search, so a handful of points suffices.
        for u in [-4.0, -2.0, -1.0, -0.5, 0.5, 1.0, 2.0, 4.0] {
            let w = wr * (1.0 + z * u);
            if w > from.0 && w < to.0 {
                omegas.push(w);
            }
        }
        if zeta > 0.0 {
            omegas.push(wr);
        }
    }
    omegas.sort_by(|a, b| a.total_cmp(b));
    omegas.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * a.abs().max(1.0));
    let mut progress = ctx.progress("frf", omegas.len());
    let h: Vec<c64> = omegas
        .iter()
        .enumerate()
        .map(|(i, &w)| {
            progress.tick(i);
            hq(w)
        })
        .collect();
    drop(progress);

    // Peaks: local maxima of |H|, refined by golden-section search, with half-power points.
    let mag = |w: f64| hq(w).norm();
    let mut peaks = Vec::new();
    for i in 1..omegas.len().saturating_sub(1) {
        let (a0, a1, a2) = (h[i - 1].norm(), h[i].norm(), h[i + 1].norm());
        if a1 > a0 && a1 >= a2 && a1.is_finite() {
            let (mut lo, mut hi) = (omegas[i - 1], omegas[i + 1]);
            // Golden-section search, one evaluation per step, to 1e-9 relative (far below
            // what a report prints or a tolerance asks).
            let g = 0.381_966_011_250_105_1;
            let (mut x1, mut x2) = (lo + g * (hi - lo), hi - g * (hi - lo));
            let (mut f1, mut f2) = (mag(x1), mag(x2));
            while hi - lo > 1e-9 * hi {
                if f1 > f2 {
                    hi = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = lo + g * (hi - lo);
                    f1 = mag(x1);
                } else {
                    lo = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = hi - g * (hi - lo);
                    f2 = mag(x2);
                }
            }
            let wp = 0.5 * (lo + hi);
            let hp = mag(wp);
            // An undamped resonance: the grid straddles a natural frequency with no damping.
            let near = natural_all
                .iter()
                .enumerate()
                .find(|(_, wr)| (**wr - wp).abs() <= 1e-6 * wp.max(1e-300) * 1e4);
            let unbounded = near
                .is_some_and(|(r, _)| dmat[(r, r)].abs() <= 1e-12 * diag_max.max(1.0))
                && (!hp.is_finite()
                    || hp > 1e6 * a1.max(1e-300)
                    || c.norm_max() == 0.0 && dynamic.k_loss.is_none());
            let half = if unbounded {
                None
            } else {
                let target = hp / std::f64::consts::SQRT_2;
                let bisect = |mut x_in: f64, mut x_out: f64| {
                    while (x_in - x_out).abs() > 1e-9 * x_in.abs() {
                        let m = 0.5 * (x_in + x_out);
                        if mag(m) > target {
                            x_in = m;
                        } else {
                            x_out = m;
                        }
                    }
                    0.5 * (x_in + x_out)
                };
                // Walk out along the grid to the first point below the half-power level.
                let left = (0..i)
                    .rev()
                    .find(|&j| h[j].norm() < target)
                    .map(|j| bisect(wp, omegas[j]));
                let right = (i + 1..omegas.len())
                    .find(|&j| h[j].norm() < target)
                    .map(|j| bisect(wp, omegas[j]));
                match (left, right) {
                    (Some(l), Some(r)) => Some((l, r)),
                    _ => None,
                }
            };
            peaks.push(Peak {
                omega: if unbounded {
                    near.map_or(wp, |(_, w)| *w)
                } else {
                    wp
                },
                magnitude: if unbounded { f64::INFINITY } else { hp },
                half_power: half,
                zeta: half.map(|(l, r)| (r - l) / (2.0 * wp)),
                unbounded,
            });
        }
    }
    let input_amplitude = declared
        .as_ref()
        .map(|f| omegas.iter().map(|&w| f(w)).collect());
    // A dense direct sweep is slow on a large model; a banded one is not.
    let dense_direct = matches!(eval, Evaluator::Direct { band: None, .. });
    if dense_direct && n > 50 && omegas.len() > 200 {
        ctx.warn(AnalysisWarning::Note {
            span: def.span,
            message: format!(
                "direct solve at {} frequencies on {n} coordinates",
                omegas.len()
            ),
            label: "this analysis".into(),
            help: Some(
                "modal superposition is much faster when damping is proportional: `method = modal`"
                    .into(),
            ),
        });
    }
    let r = FrfResult {
        input: input.text.clone(),
        output: output.text.clone(),
        quantity,
        method,
        modes_used,
        omegas,
        h,
        input_amplitude,
        h_dim,
        out_dim,
        peaks,
        natural,
        user_points: points,
        spacing_log,
    };
    let q = quantities(&r);
    let _ = format_sig;
    Ok((r, q))
}

pub fn quantities(r: &FrfResult) -> Quantities {
    let mut q = Quantities::default();
    let w = Dim::new(0, 0, -1, 1);
    q.push("frequency", Node::values(&r.omegas, w));
    q.push(
        "magnitude",
        Node::values(&r.h.iter().map(|h| h.norm()).collect::<Vec<_>>(), r.h_dim),
    );
    q.push(
        "phase",
        Node::values(
            &r.h.iter().map(|h| -h.im.atan2(h.re)).collect::<Vec<_>>(),
            Dim::RADIAN,
        ),
    );
    q.push(
        "real",
        Node::values(&r.h.iter().map(|h| h.re).collect::<Vec<_>>(), r.h_dim),
    );
    q.push(
        "imag",
        Node::values(&r.h.iter().map(|h| h.im).collect::<Vec<_>>(), r.h_dim),
    );
    if let Some(a) = &r.input_amplitude {
        q.push(
            "amplitude",
            Node::values(
                &r.h.iter()
                    .zip(a)
                    .map(|(h, f)| h.norm() * f)
                    .collect::<Vec<_>>(),
                r.out_dim,
            ),
        );
    }
    q.push("natural_frequency", Node::values(&r.natural, w));
    q.push(
        "peak_frequency",
        Node::values(&r.peaks.iter().map(|p| p.omega).collect::<Vec<_>>(), w),
    );
    q.push(
        "peak",
        Node::values(
            &r.peaks.iter().map(|p| p.magnitude).collect::<Vec<_>>(),
            r.h_dim,
        ),
    );
    // The largest |H| in the range (a refined peak, or an end point): what a requirement
    // on a whole frequency band reads (design rules, `frf.max`).
    let largest = r
        .omegas
        .iter()
        .zip(r.h.iter().map(|h| h.norm()))
        .chain(r.peaks.iter().map(|p| (&p.omega, p.magnitude)))
        .fold(None::<(f64, f64)>, |best, (&w, m)| match best {
            Some((_, bm)) if bm >= m || m.is_nan() => best,
            _ => Some((w, m)),
        });
    if let Some((wmax, hmax)) = largest {
        q.push("max", Node::value(hmax, r.h_dim));
        q.push("max_frequency", Node::value(wmax, w));
    }
    q.push(
        "bandwidth",
        Node::values(
            &r.peaks
                .iter()
                .map(|p| p.half_power.map_or(f64::NAN, |(l, h)| h - l))
                .collect::<Vec<_>>(),
            w,
        ),
    );
    q.push(
        "peak_zeta",
        Node::values(
            &r.peaks
                .iter()
                .map(|p| p.zeta.unwrap_or(f64::NAN))
                .collect::<Vec<_>>(),
            Dim::NONE,
        ),
    );
    q
}
