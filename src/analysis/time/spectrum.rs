//! `analysis spectrum { pulse = F [, zeta = [0, 0.1, 0.2], from = 0.1, to = 3, points = 60] }`:
//! the response (shock) spectrum of a pulse: the peak of a one-DOF system's response, over
//! all time including the residual phase after the pulse, against t0/Tn (pulse duration over
//! natural period), one curve per damping ratio (capabilities §2.9): displacement k x_max/F0
//! and transmitted force max |k x + c x'|/F0. On a one-DOF model the model's own point is
//! reported too (x_max = spectrum F0 / k).

use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Solved, EXPRESSION, NAME};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, Signal, Value};
use crate::model::TargetKind;
use crate::numerics::expm::expm;
use crate::units::Dim;
use faer::Mat;
use std::f64::consts::PI;

#[derive(Clone, Debug)]
pub struct SpectrumResult {
    pub pulse: String,
    pub duration: f64,
    pub peak_force: f64,
    pub ratios: Vec<f64>,
    pub zetas: Vec<f64>,
    /// [zeta][ratio]
    pub displacement: Vec<Vec<f64>>,
    pub force: Vec<Vec<f64>>,
    /// The model's own point: (ratio, zeta, spectrum displacement, x_max, spectrum force, F_T max).
    pub model: Option<(f64, f64, f64, f64, f64, f64)>,
}

/// The peak |k x| / F0 and |k x + c x'| / F0 of x'' + 2 zeta wn x' + wn^2 x = wn^2 f(t) / F0
/// (unit stiffness, unit F0), exact between steps for an input linear between them.
fn sdof_peaks(shape: &Signal, f0: f64, duration: f64, ratio: f64, zeta: f64) -> (f64, f64) {
    let tn = duration / ratio;
    let wn = 2.0 * PI / tn;
    let t_end = tn * (5.0f64).max(2.5 * ratio) + duration;
    let h = tn.min(duration) / 80.0;
    let a = [[0.0, 1.0], [-wn * wn, -2.0 * zeta * wn]];
    // Augmented exponential for the first-order hold (input enters x'' as wn^2 u).
    let mut big = Mat::<f64>::zeros(4, 4);
    big[(0, 1)] = a[0][1] * h;
    big[(1, 0)] = a[1][0] * h;
    big[(1, 1)] = a[1][1] * h;
    big[(1, 2)] = wn * wn * h;
    big[(2, 3)] = 1.0;
    let e = expm(&big);
    let mut cuts = shape.breakpoints();
    cuts.retain(|t| *t > 0.0 && *t < t_end);
    cuts.sort_by(|x, y| x.total_cmp(y));
    let (mut x, mut v) = (0.0f64, 0.0f64);
    let (mut px, mut pf) = (0.0f64, 0.0f64);
    let mut t = 0.0;
    let mut prev: Option<(f64, f64, f64)> = None;
    let step = |t0: f64, hh: f64, x: &mut f64, v: &mut f64| {
        // A cut step (at a breakpoint) gets its own exponential.
        let e = if (hh - h).abs() <= 1e-12 * h {
            e.clone()
        } else {
            let mut b = Mat::<f64>::zeros(4, 4);
            b[(0, 1)] = hh;
            b[(1, 0)] = -wn * wn * hh;
            b[(1, 1)] = -2.0 * zeta * wn * hh;
            b[(1, 2)] = wn * wn * hh;
            b[(2, 3)] = 1.0;
            expm(&b)
        };
        let ua = shape.at(t0 + 1e-9 * hh) / f0;
        let ub = shape.at(t0 + hh - 1e-9 * hh) / f0;
        let nx = e[(0, 0)] * *x + e[(0, 1)] * *v + (e[(0, 2)] - e[(0, 3)]) * ua + e[(0, 3)] * ub;
        let nv = e[(1, 0)] * *x + e[(1, 1)] * *v + (e[(1, 2)] - e[(1, 3)]) * ua + e[(1, 3)] * ub;
        *x = nx;
        *v = nv;
    };
    let mut ci = 0;
    while t < t_end {
        let mut hh = h.min(t_end - t);
        if ci < cuts.len() && t + hh > cuts[ci] - 1e-12 * h {
            hh = cuts[ci] - t;
            ci += 1;
            if hh <= 1e-12 * h {
                continue;
            }
        }
        step(t, hh, &mut x, &mut v);
        t += hh;
        // In units of F0/k: x (k = wn^2 with unit mass scaled out) and the force k x + c x'.
        let f = x + 2.0 * zeta / wn * v;
        px = px.max(x.abs());
        pf = pf.max(f.abs());
        if let Some((t0, x0, v0)) = prev {
            // A displacement peak between steps, by cubic interpolation of (x, x'); the
            // force is sampled at the fine step (Tn/80).
            if let Some((_, p)) =
                crate::analysis::time::transient::hermite_peak(t0, x0, v0, t, x, v)
            {
                px = px.max(p);
            }
        }
        prev = Some((t, x, v));
    }
    (px, pf)
}

/// The `zeta` option: damping ratios, plain numbers of at least 0 (default 0, 0.1, 0.2,
/// 0.3, 0.5). A negative ratio is not damping (the response would grow without bound and
/// its "peak" would be wherever the integration stopped), a dimensioned value or a word is
/// no ratio: each is an error, never read as some default.
fn zeta_option(def: &AnalysisDef) -> Result<Vec<f64>, AnalysisError> {
    let v = match def.option("zeta") {
        None => return Ok(vec![0.0, 0.1, 0.2, 0.3, 0.5]),
        Some(OptionValue::Value(v)) => v,
        Some(_) => {
            return Err(AnalysisError::Option {
                span: crate::analysis::options::span(def, "zeta").unwrap_or(def.span),
                message: "`zeta` is a list of damping ratios".into(),
                label: "not a value".into(),
                help: Some("e.g. `zeta = [0, 0.05, 0.1]`".into()),
            })
        }
    };
    let items = match &v.value {
        Value::List(items) => items.clone(),
        Value::Quantity(q) => vec![*q],
        other => {
            return Err(AnalysisError::Option {
                span: v.span,
                message: format!(
                    "`zeta` is a list of damping ratios, found {}",
                    other.describe()
                ),
                label: "not damping ratios".into(),
                help: Some("e.g. `zeta = [0, 0.05, 0.1]`".into()),
            })
        }
    };
    let mut zetas = Vec::with_capacity(items.len());
    for q in items {
        let Ok(z) = q.bind(Dim::NONE) else {
            return Err(AnalysisError::Option {
                span: v.span,
                message: format!(
                    "`zeta` is a list of damping ratios (plain numbers), found {}",
                    crate::eval::unit_label(q.dim)
                ),
                label: "not a damping ratio".into(),
                help: Some("e.g. `zeta = [0, 0.05, 0.1]` or `[0, 5 %, 10 %]`".into()),
            });
        };
        if z < 0.0 {
            return Err(AnalysisError::Option {
                span: v.span,
                message: format!(
                    "`zeta` has the negative damping ratio {}: negative damping feeds energy \
                     into the motion",
                    crate::units::format_sig(z, 4)
                ),
                label: "a negative damping ratio".into(),
                help: Some(
                    "zeta is the fraction of critical damping, 0 or more (5 % is 0.05): e.g. \
                     `zeta = [0, 0.1]`"
                        .into(),
                ),
            });
        }
        zetas.push(z);
    }
    if zetas.is_empty() {
        return Err(AnalysisError::Option {
            span: v.span,
            message: "`zeta` is empty: the spectrum has no curve".into(),
            label: "no damping ratio".into(),
            help: Some("e.g. `zeta = [0, 0.1]`".into()),
        });
    }
    Ok(zetas)
}

/// The pulse's duration (first to last breakpoint) and peak |F|.
fn pulse_extent(s: &Signal) -> Option<(f64, f64)> {
    let mut b = s.breakpoints();
    if b.len() < 2 {
        return None;
    }
    b.sort_by(|x, y| x.total_cmp(y));
    let (t0, t1) = (b[0], b[b.len() - 1]);
    if t0.abs() > 1e-12 || t1 <= 0.0 {
        return None;
    }
    let n = 20_000;
    let peak = (0..=n)
        .map(|i| s.at(t1 * i as f64 / n as f64).abs())
        .fold(0.0, f64::max);
    Some((t1, peak))
}

/// `analysis spectrum`.
pub struct Spectrum;

impl Analysis for Spectrum {
    fn word(&self) -> &'static str {
        "spectrum"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("pulse", NAME),
            ("zeta", EXPRESSION),
            ("from", EXPRESSION),
            ("to", EXPRESSION),
            ("points", EXPRESSION),
        ]
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        Ok(Solved::new(r, q))
    }
}

pub fn run(
    ctx: &Context,
    def: &AnalysisDef,
) -> Result<(SpectrumResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let span = match def.option("pulse") {
        Some(OptionValue::Word(w)) => w.span,
        _ => {
            return Err(AnalysisError::Option {
                span: def.span,
                message: "`analysis spectrum` needs `pulse`, a force of the model".into(),
                label: "no `pulse`".into(),
                help: Some("e.g. `force F = half_sine(amplitude = 1 kN, duration = 0.1 s) on m` and `analysis spectrum { pulse = F }`".into()),
            })
        }
    };
    let target = a.targets.iter().find(|t| t.span == span);
    let load = match target.map(|t| &t.kind) {
        Some(TargetKind::Load(i)) => &a.loads[*i],
        _ => {
            return Err(AnalysisError::Option {
                span,
                message: "`pulse` names a force or moment element".into(),
                label: "not a load".into(),
                help: None,
            })
        }
    };
    let Some((duration, peak)) = pulse_extent(&load.signal.signal) else {
        return Err(AnalysisError::Option {
            span,
            message: format!("`{}` is not a pulse that starts at 0 and ends", load.element),
            label: "no duration".into(),
            help: Some("a spectrum is of a pulse: rectangular, triangular, half_sine, decaying_triangle, or steps and ramps that end".into()),
        });
    };
    if peak <= 0.0 {
        return Err(AnalysisError::Option {
            span,
            message: "the pulse is zero".into(),
            label: "no force".into(),
            help: None,
        });
    }
    let zetas = zeta_option(def)?;
    let ratio = |key: &str, default: f64| -> Result<f64, AnalysisError> {
        Ok(
            crate::analysis::options::quantity(def, key, Dim::NONE, "a ratio t0/Tn", None)?
                .map_or(default, |r| r.0),
        )
    };
    let (from, to) = (ratio("from", 0.1)?, ratio("to", 3.0)?);
    let points = crate::analysis::options::count_from(def, "points", 2)?.map_or(60, |p| p.0);
    if !(from > 0.0 && to > from) {
        return Err(AnalysisError::Option {
            span: def.span,
            message: "`from` and `to` are ratios t0/Tn with 0 < from < to".into(),
            label: "empty range".into(),
            help: None,
        });
    }
    let ratios: Vec<f64> = (0..points)
        .map(|i| from + (to - from) * i as f64 / (points - 1) as f64)
        .collect();
    let sig = load.signal.signal.clone();
    let mut displacement = Vec::new();
    let mut force = Vec::new();
    let mut progress = ctx.progress("spectrum", zetas.len() * ratios.len());
    for (zi, &z) in zetas.iter().enumerate() {
        let (d, f): (Vec<f64>, Vec<f64>) = ratios
            .iter()
            .enumerate()
            .map(|(ri, &r)| {
                progress.tick(zi * ratios.len() + ri);
                sdof_peaks(&sig, peak, duration, r, z)
            })
            .unzip();
        displacement.push(d);
        force.push(f);
    }
    drop(progress);
    let model = ctx
        .dynamic()
        .ok()
        .filter(|d| d.n() == 1 && d.first_order.is_empty())
        .and_then(|d| {
            let (m, k) = (d.m[(0, 0)], d.k[(0, 0)]);
            let c = crate::analysis::frequency::kernel::total_damping(ctx, def, d).ok()?[(0, 0)];
            if k <= 0.0 || m <= 0.0 {
                return None;
            }
            let wn = (k / m).sqrt();
            let z = c / (2.0 * (k * m).sqrt());
            let r = duration * wn / (2.0 * PI);
            let (sd, sf) = sdof_peaks(&sig, peak, duration, r, z);
            Some((r, z, sd, sd * peak / k, sf, sf * peak))
        });
    let r = SpectrumResult {
        pulse: load.element.clone(),
        duration,
        peak_force: peak,
        ratios,
        zetas,
        displacement,
        force,
        model,
    };
    let q = quantities(&r);
    Ok((r, q))
}

pub fn quantities(r: &SpectrumResult) -> Quantities {
    let mut q = Quantities::default();
    q.push("duration", Node::value(r.duration, Dim::TIME));
    q.push("peak_force", Node::value(r.peak_force, Dim::FORCE));
    q.push("ratio", Node::values(&r.ratios, Dim::NONE));
    q.push("zeta", Node::values(&r.zetas, Dim::NONE));
    q.push(
        "displacement",
        Node::list(
            r.displacement
                .iter()
                .map(|d| Node::values(d, Dim::NONE))
                .collect(),
        ),
    );
    q.push(
        "force",
        Node::list(r.force.iter().map(|d| Node::values(d, Dim::NONE)).collect()),
    );
    if let Some((ratio, z, sd, xmax, sf, fmax)) = r.model {
        q.push("model_ratio", Node::value(ratio, Dim::NONE));
        q.push("model_zeta", Node::value(z, Dim::NONE));
        q.push("model_displacement", Node::value(sd, Dim::NONE));
        q.push("model_peak", Node::value(xmax, Dim::LENGTH));
        q.push("model_force", Node::value(sf, Dim::NONE));
        q.push("model_force_peak", Node::value(fmax, Dim::FORCE));
    }
    q
}
