//! `analysis harmonic` without `frequency`: every frequency-domain input at its own
//! frequency (a `periodic` input through its Fourier series), the steady state of each, and
//! their superposition: the bound (sum of amplitudes) and the true peak of the sum over the
//! common period when the frequencies are commensurate.

use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::frequency::kernel::{recover, singular_note, solve_at, total_damping};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::eval::{AnalysisDef, Signal};
use crate::model::CoordKind;
use crate::numerics::dense::solve_real;
use crate::units::Dim;
use std::f64::consts::PI;

/// The Fourier series of one `periodic` input: F = a0/2 + sum a_i cos(i w0 t) + b_i sin(i w0 t).
#[derive(Clone, Debug, PartialEq)]
pub struct FourierSeries {
    pub input: String,
    pub period: f64,
    pub a0: f64,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub dim: Dim,
}

impl FourierSeries {
    pub fn omega0(&self) -> f64 {
        2.0 * PI / self.period
    }
    /// c_i = sqrt(a_i^2 + b_i^2), phase kappa_i = atan2(a_i, b_i): F = a0/2 + sum c_i sin(i w0 t + kappa_i).
    pub fn c(&self, i: usize) -> (f64, f64) {
        (self.a[i].hypot(self.b[i]), self.a[i].atan2(self.b[i]))
    }
}

/// Fourier coefficients of a shape on one period, by composite Simpson's rule on a fine grid
/// (a_i = (2/T) int F cos(i w0 t) dt, b_i = (2/T) int F sin(i w0 t) dt).
pub fn fourier(shape: &Signal, period: f64, harmonics: u32) -> (f64, Vec<f64>, Vec<f64>) {
    // Integrate piece by piece between the shape's breakpoints (steps, pulse ends), sampling
    // just inside each piece, so a jump costs no accuracy.
    let mut cuts: Vec<f64> = shape
        .breakpoints()
        .into_iter()
        .filter(|b| *b > 0.0 && *b < period)
        .collect();
    cuts.push(0.0);
    cuts.push(period);
    cuts.sort_by(|a, b| a.total_cmp(b));
    cuts.dedup_by(|a, b| (*a - *b).abs() <= 1e-12 * period);
    let w0 = 2.0 * PI / period;
    let mut a0 = 0.0;
    let mut a = vec![0.0; harmonics as usize];
    let mut b = vec![0.0; harmonics as usize];
    let total = 1usize << 14;
    for seg in cuts.windows(2) {
        let (t0, t1) = (seg[0], seg[1]);
        let n = ((((t1 - t0) / period * total as f64).ceil() as usize).max(16) + 1) & !1;
        let h = (t1 - t0) / n as f64;
        let eps = 1e-12 * period;
        for k in 0..=n {
            let t = t0 + k as f64 * h;
            let weight = if k == 0 || k == n {
                1.0
            } else if k % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let wf = weight * shape.at(t.clamp(t0 + eps, t1 - eps)) * h / 3.0;
            a0 += wf;
            for i in 0..harmonics as usize {
                let wi = w0 * (i + 1) as f64;
                a[i] += wf * (wi * t).cos();
                b[i] += wf * (wi * t).sin();
            }
        }
    }
    let s = 2.0 / period;
    // Coefficients at rounding level are zeros (an odd wave's a_i, an even harmonic of a
    // square wave): clear them, so reports do not print noise.
    let scale = a
        .iter()
        .chain(&b)
        .fold((a0 * s).abs(), |m, x| m.max((x * s).abs()));
    let clean = |x: f64| {
        if (x * s).abs() <= 1e-10 * scale {
            0.0
        } else {
            x * s
        }
    };
    (
        clean(a0),
        a.iter().map(|x| clean(*x)).collect(),
        b.iter().map(|x| clean(*x)).collect(),
    )
}

/// One frequency of the input spectrum with its forcing on the reduced coordinates.
#[derive(Clone, Debug)]
pub struct Line {
    pub omega: f64,
    pub fr: Vec<f64>,
    pub fi: Vec<f64>,
    pub sources: Vec<String>,
}

pub struct Spectrum {
    pub lines: Vec<Line>,
    pub static_load: Option<Vec<f64>>,
    pub fourier: Vec<FourierSeries>,
    pub skipped: Vec<String>,
    pub inputs: Vec<String>,
}

impl Spectrum {
    /// One line and no static part: a plain single-frequency steady state.
    pub fn single_frequency(&self) -> Option<f64> {
        match (
            self.lines.as_slice(),
            &self.static_load,
            self.fourier.is_empty(),
        ) {
            ([l], None, true) => Some(l.omega),
            _ => None,
        }
    }
}

/// Decompose a signal into a static part and harmonic components (amplitude, omega, phase).
fn decompose(
    sig: &Signal,
    scale: f64,
    out: &mut Vec<(f64, f64, f64)>,
    stat: &mut f64,
    fourier: &mut Vec<(f64, f64, Vec<f64>, Vec<f64>)>,
) -> bool {
    match sig {
        Signal::Harmonic {
            amplitude,
            omega,
            phase,
        } => {
            out.push((amplitude * scale, *omega, *phase));
            true
        }
        Signal::Unbalance {
            moment,
            omega,
            phase,
        } => {
            out.push((moment * omega * omega * scale, *omega, *phase));
            true
        }
        Signal::Constant { value } => {
            *stat += value * scale;
            true
        }
        Signal::Sum { parts } => parts
            .iter()
            .all(|p| decompose(p, scale, out, stat, fourier)),
        Signal::Scaled { factor, signal } => decompose(signal, scale * factor, out, stat, fourier),
        Signal::Periodic {
            shape,
            period,
            harmonics,
        } => {
            let (a0, a, b) = fourier_scaled(shape, *period, *harmonics, scale);
            *stat += a0 / 2.0;
            let w0 = 2.0 * PI / period;
            for i in 0..a.len() {
                let (c, k) = (a[i].hypot(b[i]), a[i].atan2(b[i]));
                // Zero harmonics stay, so component i is harmonic i of a periodic input.
                out.push((c, w0 * (i + 1) as f64, k));
            }
            fourier.push((*period, a0, a, b));
            true
        }
        _ => false,
    }
}

fn fourier_scaled(
    shape: &Signal,
    period: f64,
    harmonics: u32,
    scale: f64,
) -> (f64, Vec<f64>, Vec<f64>) {
    let (a0, a, b) = fourier(shape, period, harmonics);
    (
        a0 * scale,
        a.iter().map(|x| x * scale).collect(),
        b.iter().map(|x| x * scale).collect(),
    )
}

pub fn spectrum(ctx: &Context, def: &AnalysisDef) -> Result<Spectrum, AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    let mut lines: Vec<Line> = Vec::new();
    let mut stat = vec![0.0; n];
    let mut has_static = false;
    let mut fourier = Vec::new();
    let mut skipped = Vec::new();
    let mut inputs = Vec::new();
    let add_line =
        |omega: f64, fr: Vec<f64>, fi: Vec<f64>, src: &str, lines: &mut Vec<Line>| match lines
            .iter_mut()
            .find(|l| (l.omega - omega).abs() <= 1e-12 * omega.abs().max(1e-300))
        {
            Some(l) => {
                for j in 0..fr.len() {
                    l.fr[j] += fr[j];
                    l.fi[j] += fi[j];
                }
                if !l.sources.iter().any(|s| s == src) {
                    l.sources.push(src.to_string());
                }
            }
            None => lines.push(Line {
                omega,
                fr,
                fi,
                sources: vec![src.to_string()],
            }),
        };
    for l in &a.loads {
        let mut comps = Vec::new();
        let mut s0 = 0.0;
        let mut fs = Vec::new();
        if !decompose(&l.signal.signal, 1.0, &mut comps, &mut s0, &mut fs) {
            skipped.push(format!("{} ({})", l.element, l.signal.signal.form()));
            continue;
        }
        inputs.push(l.element.clone());
        let dir = l.on.dense(n);
        for (amp, w, ph) in comps {
            let fr: Vec<f64> = dir.iter().map(|d| d * amp * ph.cos()).collect();
            let fi: Vec<f64> = dir.iter().map(|d| d * amp * ph.sin()).collect();
            add_line(w, fr, fi, &l.element, &mut lines);
        }
        if s0 != 0.0 {
            has_static = true;
            for j in 0..n {
                stat[j] += dir[j] * s0;
            }
        }
        for (period, a0, av, bv) in fs {
            fourier.push(FourierSeries {
                input: l.element.clone(),
                period,
                a0,
                a: av,
                b: bv,
                dim: l.signal.dim,
            });
        }
    }
    for s in &a.supports {
        let mut comps = Vec::new();
        let mut s0 = 0.0;
        let mut fs = Vec::new();
        if !decompose(&s.signal.signal, 1.0, &mut comps, &mut s0, &mut fs) {
            skipped.push(format!("{} ({})", s.name, s.signal.signal.form()));
            continue;
        }
        inputs.push(s.name.clone());
        for (amp, w, ph) in comps {
            let (yr, yi) = (amp * ph.cos(), amp * ph.sin());
            // F = (k_col - w^2 m_col) Y + i w c_col Y
            let kw = |j: usize| s.columns.k[j] - w * w * s.columns.m[j];
            let fr: Vec<f64> = (0..n)
                .map(|j| kw(j) * yr - s.columns.c[j] * w * yi)
                .collect();
            let fi: Vec<f64> = (0..n)
                .map(|j| kw(j) * yi + s.columns.c[j] * w * yr)
                .collect();
            add_line(w, fr, fi, &s.name, &mut lines);
        }
        if s0 != 0.0 {
            has_static = true;
            for (st, kc) in stat.iter_mut().zip(&s.columns.k) {
                *st += kc * s0;
            }
        }
        for (period, a0, av, bv) in fs {
            fourier.push(FourierSeries {
                input: s.name.clone(),
                period,
                a0,
                a: av,
                b: bv,
                dim: s.signal.dim,
            });
        }
    }
    for name in &skipped {
        ctx.warn(AnalysisWarning::Note {
            span: def.span,
            message: format!(
                "`analysis harmonic` skips the input {name}: it is not a frequency-domain input"
            ),
            label: "this analysis".into(),
            help: Some(
                "harmonic(...), unbalance(...), periodic(...) and their sums are frequency-domain"
                    .into(),
            ),
        });
    }
    if lines.is_empty() && !has_static {
        return Err(AnalysisError::Option {
            span: def.span,
            message: "`analysis harmonic` has no frequency-domain input to respond to".into(),
            label: "no harmonic, unbalance or periodic input".into(),
            help: Some("add e.g. `force F = harmonic(amplitude = 100 N, frequency = 10 Hz) on m`, or give `frequency = ...`".into()),
        });
    }
    lines.sort_by(|x, y| x.omega.total_cmp(&y.omega));
    Ok(Spectrum {
        lines,
        static_load: if has_static { Some(stat) } else { None },
        fourier,
        skipped,
        inputs,
    })
}

#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    pub omega: f64,
    pub sources: Vec<String>,
    /// Complex amplitude per reduced coordinate (x = re sin + im cos).
    pub x: Vec<(f64, f64)>,
    /// One DOF: the force transmitted to ground and supports (complex).
    pub transmitted: Option<(f64, f64)>,
    /// One DOF: r and M(r, zeta) = |X| k / |F|.
    pub r: Option<f64>,
    pub magnification: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SuperposedResult {
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub components: Vec<Component>,
    /// Static part of the response (a mean load).
    pub static_x: Option<Vec<f64>>,
    pub fourier: Vec<FourierSeries>,
    pub inputs: Vec<String>,
    pub skipped: Vec<String>,
    /// Common period of the components, when they are commensurate.
    pub period: Option<f64>,
    /// Per coordinate: bound (sum of amplitudes) and true peak of |x(t)| (None without a
    /// common period), for displacement, velocity, acceleration.
    pub bound: [Vec<f64>; 3],
    pub peak: [Option<Vec<f64>>; 3],
    pub transmitted_bound: Option<f64>,
    pub transmitted_peak: Option<f64>,
    pub untrusted: Vec<String>,
    pub times: Vec<f64>,
}

/// The common fundamental of frequencies whose ratios are rationals with small
/// denominators; `None` otherwise.
fn common_fundamental(ws: &[f64]) -> Option<f64> {
    let w1 = ws
        .iter()
        .copied()
        .filter(|w| *w > 0.0)
        .fold(f64::INFINITY, f64::min);
    if !w1.is_finite() {
        return None;
    }
    let mut lcm_den: u64 = 1;
    for &w in ws {
        let ratio = w / w1;
        // Continued fraction of the ratio, denominators up to 1000.
        let mut found = None;
        for q in 1..=1000u64 {
            let p = (ratio * q as f64).round();
            if (ratio * q as f64 - p).abs() <= 1e-9 * ratio.max(1.0) * q as f64 {
                found = Some(q);
                break;
            }
        }
        let q = found?;
        lcm_den = lcm(lcm_den, q);
        if lcm_den > 100_000 {
            return None;
        }
    }
    Some(w1 / lcm_den as f64)
}

fn gcd(a: u64, b: u64) -> u64 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

fn lcm(a: u64, b: u64) -> u64 {
    a / gcd(a, b) * b
}

pub fn run(
    ctx: &Context,
    def: &AnalysisDef,
    spec: Spectrum,
    times: &[f64],
) -> Result<SuperposedResult, AnalysisError> {
    let dynamic = ctx.dynamic()?;
    let a = ctx.assembled;
    let c = total_damping(ctx, def, dynamic)?;
    let nred = a.dofs.len();
    let mut untrusted = Vec::new();
    let one_dof = dynamic.n() == 1 && dynamic.first_order.is_empty();
    let (m1, k1) = if one_dof {
        (dynamic.m[(0, 0)], dynamic.k[(0, 0)])
    } else {
        (0.0, 0.0)
    };
    // Each support's harmonic components, decomposed once (a periodic support is a full
    // Fourier integration) rather than per spectral line and per element.
    // Only the one-DOF transmitted-force path below reads them.
    let support_components: Vec<Vec<(f64, f64, f64)>> = a
        .supports
        .iter()
        .filter(|_| one_dof)
        .map(|sup| {
            let (mut comps, mut s0, mut fs) = (Vec::new(), 0.0, Vec::new());
            if decompose(&sup.signal.signal, 1.0, &mut comps, &mut s0, &mut fs) {
                comps
            } else {
                Vec::new()
            }
        })
        .collect();
    let mut components = Vec::new();
    for line in &spec.lines {
        let fr = dynamic.project(&line.fr);
        let fi = dynamic.project(&line.fi);
        let (xk, resid) = solve_at(dynamic, &c, line.omega, &fr, &fi);
        if resid > 1e-8 || xk.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            untrusted.push(singular_note(line.omega, resid));
        }
        let x = recover(dynamic, &xk);
        let (transmitted, r, magnification) = if one_dof {
            let w = line.omega;
            let mut ft = (0.0, 0.0);
            let dof = dynamic.keep[0].index();
            let mut tie = |kr: f64, ki: f64, lin: &crate::model::Lin<crate::assembly::Dof>| {
                if !(lin.support.is_some() || lin.terms.len() == 1) {
                    return;
                }
                let coef: f64 = lin
                    .terms
                    .iter()
                    .filter(|(d, _)| d.index() == dof)
                    .map(|(_, k)| *k)
                    .sum();
                let mut dr = coef * x[dof].0;
                let mut di = coef * x[dof].1;
                if let Some((si, s)) = lin.support {
                    // The support's own component at this frequency.
                    for &(amp, cw, ph) in &support_components[si] {
                        if (cw - w).abs() <= 1e-12 * w.max(1e-300) {
                            dr += s * amp * ph.cos();
                            di += s * amp * ph.sin();
                        }
                    }
                }
                ft.0 += kr * dr - ki * di;
                ft.1 += kr * di + ki * dr;
            };
            for s in &a.springs {
                tie(s.value, s.value * s.loss, &s.delta);
            }
            for d in &a.dampers {
                tie(0.0, d.value * w, &d.delta);
            }
            // A beam on the one coordinate acts as a spring to ground of its reaction per
            // unit displacement.
            let on_dof = crate::model::Lin {
                terms: vec![(crate::assembly::Dof(dof as u32), 1.0)],
                support: None,
            };
            for b in &a.beam_springs {
                tie(b.reaction_per_unit(dof), 0.0, &on_dof);
            }
            if let Some(md) = &a.modal_damping {
                let z = match &md.zeta {
                    crate::eval::ZetaSpec::All(z) => *z,
                    crate::eval::ZetaSpec::PerMode(zs) => zs.first().copied().unwrap_or(0.0),
                };
                let cz = 2.0 * z * (k1.max(0.0) * m1).sqrt();
                ft.0 -= cz * w * x[dof].1;
                ft.1 += cz * w * x[dof].0;
            }
            let wn = if k1 > 0.0 && m1 > 0.0 {
                (k1 / m1).sqrt()
            } else {
                0.0
            };
            let fa = fr[0].hypot(fi[0]);
            let xa = xk[0].norm();
            (
                Some(ft),
                Some(if wn > 0.0 { w / wn } else { f64::INFINITY }),
                Some(if fa > 0.0 { xa * k1 / fa } else { 0.0 }),
            )
        } else {
            (None, None, None)
        };
        components.push(Component {
            omega: line.omega,
            sources: line.sources.clone(),
            x,
            transmitted,
            r,
            magnification,
        });
    }
    let static_x = match &spec.static_load {
        Some(f) => {
            let k = a.k.to_dense();
            let (x, resid) = solve_real(&k, f);
            if resid > 1e-8 || x.iter().any(|v| !v.is_finite()) {
                untrusted.push("the static part of the load meets a singular stiffness (an unrestrained model)".into());
            }
            Some(x)
        }
        None => None,
    };
    // Bounds and peaks.
    let ws: Vec<f64> = components.iter().map(|c| c.omega).collect();
    let w0 = common_fundamental(&ws);
    let period = w0.map(|w| 2.0 * PI / w);
    let mut bound: [Vec<f64>; 3] = [vec![0.0; nred], vec![0.0; nred], vec![0.0; nred]];
    for comp in &components {
        for (i, (re, im)) in comp.x.iter().enumerate() {
            let amp = re.hypot(*im);
            bound[0][i] += amp;
            bound[1][i] += amp * comp.omega;
            bound[2][i] += amp * comp.omega * comp.omega;
        }
    }
    if let Some(sx) = &static_x {
        for i in 0..nred {
            bound[0][i] += sx[i].abs();
        }
    }
    let sample = |i: usize, order: usize, t: f64| -> f64 {
        let mut v = if order == 0 {
            static_x.as_ref().map_or(0.0, |s| s[i])
        } else {
            0.0
        };
        for comp in &components {
            let (re, im) = comp.x[i];
            let w = comp.omega;
            let (s, c) = (w * t).sin_cos();
            // x = re sin + im cos; derivatives rotate by w.
            v += match order {
                0 => re * s + im * c,
                1 => w * (re * c - im * s),
                _ => -w * w * (re * s + im * c),
            };
        }
        v
    };
    let peak_of = |f: &dyn Fn(f64) -> f64, t_period: f64, wmax: f64| -> f64 {
        let n = ((t_period * wmax / (2.0 * PI)) * 64.0).clamp(2000.0, 2_000_000.0) as usize;
        let h = t_period / n as f64;
        let mut best = (0.0f64, 0.0f64);
        for k in 0..n {
            let t = k as f64 * h;
            let v = f(t).abs();
            if v > best.0 {
                best = (v, t);
            }
        }
        // Refine the best sample by golden section on |f| over its neighbourhood.
        let (mut lo, mut hi) = (best.1 - h, best.1 + h);
        let g = 0.381_966_011_250_105_1;
        for _ in 0..60 {
            let x1 = lo + g * (hi - lo);
            let x2 = hi - g * (hi - lo);
            if f(x1).abs() > f(x2).abs() {
                hi = x2;
            } else {
                lo = x1;
            }
        }
        best.0.max(f(0.5 * (lo + hi)).abs())
    };
    let wmax = ws.iter().copied().fold(0.0f64, f64::max);
    let mut peak: [Option<Vec<f64>>; 3] = [None, None, None];
    if let Some(tp) = period {
        for (order, slot) in peak.iter_mut().enumerate() {
            *slot = Some(
                (0..nred)
                    .map(|i| peak_of(&|t| sample(i, order, t), tp, wmax))
                    .collect(),
            );
        }
    }
    // The mean load's share of the transmitted force: every grounded spring's static force.
    let static_ft = match (&static_x, one_dof) {
        (Some(sx), true) => {
            let grounded = |lin: &crate::model::Lin<crate::assembly::Dof>| {
                lin.support.is_some() || lin.terms.len() == 1
            };
            a.springs
                .iter()
                .filter(|s| grounded(&s.delta))
                .map(|s| s.value * s.delta.dot(sx))
                .sum::<f64>()
                + a.beam_springs
                    .iter()
                    .flat_map(|b| b.load_rows(sx.len()))
                    .map(|row| row.iter().zip(sx.iter()).map(|(k, x)| k * x).sum::<f64>())
                    .sum::<f64>()
        }
        _ => 0.0,
    };
    let (transmitted_bound, transmitted_peak) = if one_dof {
        let b: f64 = static_ft.abs()
            + components
                .iter()
                .filter_map(|c| c.transmitted)
                .map(|(r, i)| r.hypot(i))
                .sum::<f64>();
        let p = period.map(|tp| {
            peak_of(
                &|t| {
                    static_ft
                        + components
                            .iter()
                            .filter_map(|c| c.transmitted.map(|ft| (c.omega, ft)))
                            .map(|(w, (re, im))| re * (w * t).sin() + im * (w * t).cos())
                            .sum::<f64>()
                },
                tp,
                wmax,
            )
        });
        (Some(b), p)
    } else {
        (None, None)
    };
    Ok(SuperposedResult {
        coordinates: a.dofs.iter().map(|d| d.name.clone()).collect(),
        kinds: a.dofs.iter().map(|d| d.kind).collect(),
        components,
        static_x,
        fourier: spec.fourier,
        inputs: spec.inputs,
        skipped: spec.skipped,
        period,
        bound,
        peak,
        transmitted_bound,
        transmitted_peak,
        untrusted,
        times: times.to_vec(),
    })
}

impl SuperposedResult {
    /// x(t) of coordinate i, the steady state of all components.
    pub fn at(&self, i: usize, t: f64) -> f64 {
        let mut v = self.static_x.as_ref().map_or(0.0, |s| s[i]);
        for c in &self.components {
            let (re, im) = c.x[i];
            v += re * (c.omega * t).sin() + im * (c.omega * t).cos();
        }
        v
    }
}

pub fn quantities(r: &SuperposedResult) -> Quantities {
    let mut q = Quantities::default();
    let w = Dim::new(0, 0, -1, 1);
    let dims: Vec<Dim> = r.kinds.iter().map(|k| k.dim()).collect();
    let vd: Vec<Dim> = dims.iter().map(|d| d.div(Dim::TIME)).collect();
    let ad: Vec<Dim> = vd.iter().map(|d| d.div(Dim::TIME)).collect();
    q.push(
        "component_frequency",
        Node::values(&r.components.iter().map(|c| c.omega).collect::<Vec<_>>(), w),
    );
    q.push(
        "component_amplitude",
        Node::list(
            r.components
                .iter()
                .map(|c| {
                    Node::labelled_values(
                        &r.coordinates,
                        &c.x.iter().map(|(a, b)| a.hypot(*b)).collect::<Vec<_>>(),
                        &dims,
                    )
                })
                .collect(),
        ),
    );
    q.push(
        "component_phase",
        Node::list(
            r.components
                .iter()
                .map(|c| {
                    Node::labelled_values(
                        &r.coordinates,
                        &c.x.iter().map(|(a, b)| -b.atan2(*a)).collect::<Vec<_>>(),
                        &vec![Dim::RADIAN; dims.len()],
                    )
                })
                .collect(),
        ),
    );
    if r.components.iter().all(|c| c.r.is_some()) {
        q.push(
            "frequency_ratio",
            Node::values(
                &r.components
                    .iter()
                    .map(|c| c.r.unwrap_or(0.0))
                    .collect::<Vec<_>>(),
                Dim::NONE,
            ),
        );
        q.push(
            "magnification",
            Node::values(
                &r.components
                    .iter()
                    .map(|c| c.magnification.unwrap_or(0.0))
                    .collect::<Vec<_>>(),
                Dim::NONE,
            ),
        );
    }
    if let Some(sx) = &r.static_x {
        q.push("static", Node::labelled_values(&r.coordinates, sx, &dims));
    }
    q.push(
        "bound",
        Node::labelled_values(&r.coordinates, &r.bound[0], &dims),
    );
    q.push(
        "velocity_bound",
        Node::labelled_values(&r.coordinates, &r.bound[1], &vd),
    );
    q.push(
        "acceleration_bound",
        Node::labelled_values(&r.coordinates, &r.bound[2], &ad),
    );
    if let Some(p) = &r.peak[0] {
        q.push("peak", Node::labelled_values(&r.coordinates, p, &dims));
    }
    if let Some(p) = &r.peak[1] {
        q.push(
            "velocity_peak",
            Node::labelled_values(&r.coordinates, p, &vd),
        );
    }
    if let Some(p) = &r.peak[2] {
        q.push(
            "acceleration_peak",
            Node::labelled_values(&r.coordinates, p, &ad),
        );
    }
    if let Some(tp) = r.period {
        q.push("period", Node::value(tp, Dim::TIME));
    }
    let fd = if r.kinds.first() == Some(&CoordKind::Rotation) {
        Dim::new(1, 2, -2, 0)
    } else {
        Dim::FORCE
    };
    if let Some(b) = r.transmitted_bound {
        q.push("transmitted_force_bound", Node::value(b, fd));
    }
    if let Some(p) = r.transmitted_peak {
        q.push("transmitted_force_peak", Node::value(p, fd));
    }
    if let Some(f) = r.fourier.first() {
        q.push("fourier_a0", Node::value(f.a0, f.dim));
        q.push("fourier_a", Node::values(&f.a, f.dim));
        q.push("fourier_b", Node::values(&f.b, f.dim));
        q.push(
            "fourier_c",
            Node::values(&(0..f.a.len()).map(|i| f.c(i).0).collect::<Vec<_>>(), f.dim),
        );
        q.push(
            "fourier_phase",
            Node::values(
                &(0..f.a.len()).map(|i| f.c(i).1).collect::<Vec<_>>(),
                Dim::RADIAN,
            ),
        );
        q.push("fundamental_frequency", Node::value(f.omega0(), w));
    }
    if !r.times.is_empty() {
        let rows: Vec<Node> = r
            .times
            .iter()
            .map(|&t| {
                let vals: Vec<f64> = (0..r.coordinates.len()).map(|i| r.at(i, t)).collect();
                Node::labelled_values(&r.coordinates, &vals, &dims)
            })
            .collect();
        q.push("x", Node::list(rows));
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_wave_fourier() {
        // +-5000 N square wave of period 0.04 s: b_i = 20000/(pi i) for odd i (SP 3.42).
        let shape = Signal::Sum {
            parts: vec![
                Signal::Step {
                    amplitude: 5000.0,
                    start: 0.0,
                },
                Signal::Step {
                    amplitude: -10000.0,
                    start: 0.02,
                },
            ],
        };
        let (a0, a, b) = fourier(&shape, 0.04, 5);
        assert!(a0.abs() < 1.0);
        assert!(a.iter().all(|x| x.abs() < 1.0));
        assert!((b[0] - 20000.0 / PI).abs() < 1.0, "{}", b[0]);
        assert!(b[1].abs() < 1.0);
        assert!((b[2] - 20000.0 / (3.0 * PI)).abs() < 1.0);
    }

    #[test]
    fn fundamental_of_commensurate_frequencies() {
        let w = common_fundamental(&[10.0, 15.0, 25.0]).unwrap();
        assert!((w - 5.0).abs() < 1e-12);
        assert!(common_fundamental(&[1.0, std::f64::consts::SQRT_2]).is_none());
    }
}
