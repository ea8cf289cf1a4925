//! `analysis harmonic { frequency = w }`: the steady state at one frequency by a direct solve
//! of Z(w) X = F, Z = K - w^2 M + i (w C + K_loss). Every frequency-domain input is
//! evaluated at w (an unbalance as m e w^2); support motion enters through its elements as
//! F = (k + i w c) Y. Convention: x(t) = Im(X e^{i w t}), so a force F0 sin(w t + phase) has
//! F = F0 e^{i phase}, and x = |X| sin(w t - lag) with lag = -arg X.

use super::kernel::{recover, singular_note, solve_at, total_damping};
use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::{Assembled, Dynamic};
use crate::eval::Takes;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, Signal, Value};
use crate::model::CoordKind;
use crate::units::{format_sig, Dim};
use faer::Mat;
use std::f64::consts::PI;

#[derive(Clone, Debug, PartialEq)]
pub enum InputForm {
    Force,
    Unbalance,
    Support,
    Mixed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct OneDof {
    pub omega_n: f64,
    pub zeta: f64,
    pub r: f64,
    /// M(r, zeta) = |X| k / |F|
    pub magnification: f64,
    /// Lambda = r^2 M for an unbalance, T = |X|/|Y| for support motion.
    pub ratio: Option<(String, f64)>,
    pub transmitted_force: f64,
    /// Lag of the transmitted force behind the input, deg.
    pub transmitted_lag: f64,
    /// F_T / F for a force or unbalance input.
    pub force_transmissibility: Option<f64>,
    pub form: InputForm,
}

#[derive(Clone, Debug, PartialEq)]
pub struct FrictionResponse {
    pub element: String,
    /// Equivalent viscous coefficient, N*s/m.
    pub c_eq: f64,
    pub deflection: f64,
    /// Friction force over the input force amplitude.
    pub ratio: f64,
    pub converged: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ElementResponse {
    pub element: String,
    pub kind: CoordKind,
    /// Complex deflection u(to) - u(from) and force, as the coordinates' amplitudes.
    pub deflection: (f64, f64),
    pub force: (f64, f64),
}

#[derive(Clone, Debug, PartialEq)]
pub struct HarmonicResult {
    pub omega: f64,
    /// No `frequency` was given: the inputs' own (single) frequency was used.
    pub own_frequency: bool,
    /// With one moving support: each coordinate's motion relative to it, X - Y (complex).
    pub relative: Option<Vec<(f64, f64)>>,
    pub elements: Vec<ElementResponse>,
    pub friction: Vec<FrictionResponse>,
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    /// Complex amplitudes (re = in phase with sin(w t), im = with cos(w t)).
    pub x: Vec<(f64, f64)>,
    pub inputs: Vec<String>,
    pub skipped: Vec<String>,
    pub one_dof: Option<OneDof>,
    /// Requested times and x(t) at each, per coordinate.
    pub times: Vec<f64>,
    pub untrusted: Vec<String>,
    /// Phase reference (rad) for lags: the single input's phase on one DOF, else 0.
    pub reference_phase: f64,
    /// On one DOF, a single load whose generalized force acts against the coordinate (it
    /// drives a point that moves opposite to it): its name. The lag is measured from that
    /// generalized force.
    pub reversed_input: Option<String>,
    /// How members entered, when the model has them: exactly through their dynamic
    /// stiffness, or by their finite elements.
    pub route: Option<String>,
}

impl HarmonicResult {
    pub fn amplitude(&self, i: usize) -> f64 {
        let (a, b) = self.x[i];
        a.hypot(b)
    }
    pub fn largest(&self) -> f64 {
        (0..self.x.len()).fold(0.0f64, |m, i| m.max(self.amplitude(i)))
    }
    /// Lag behind the reference in degrees: in [0, 180] on one DOF, (-180, 180] otherwise.
    /// `None` for an amplitude printed as 0.
    pub fn lag_deg(&self, i: usize) -> Option<f64> {
        self.lag_deg_within(i, self.largest())
    }

    /// `lag_deg` with the largest amplitude given: a loop over the coordinates reads it
    /// once (asked per coordinate it made the phases O(n^2), a minute at 10^5 coordinates).
    pub fn lag_deg_within(&self, i: usize, largest: f64) -> Option<f64> {
        let amp = self.amplitude(i);
        if amp <= 1e-9 * largest || amp == 0.0 {
            return None;
        }
        let (a, b) = self.x[i];
        let lag = self.reference_phase - b.atan2(a);
        let mut d = lag.to_degrees().rem_euclid(360.0);
        if d > 180.0 + 1e-9 {
            d -= 360.0;
        }
        if d.abs() < 1e-9 {
            d = 0.0;
        }
        Some(d)
    }
}

/// A harmonic analysis gives one steady state, or the superposition of several inputs each
/// at its own frequency.
#[derive(Clone, Debug)]
pub enum Output {
    Single(HarmonicResult),
    Superposed(crate::analysis::frequency::superposition::SuperposedResult),
}

/// `analysis harmonic`.
pub struct Harmonic;

impl Analysis for Harmonic {
    fn word(&self) -> &'static str {
        "harmonic"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("frequency", EXPRESSION),
            ("times", EXPRESSION),
            (
                "solver",
                Takes::Words(crate::analysis::sparse_routes::SOLVER_WORDS),
            ),
        ]
    }

    /// Above the dense limit, or with `solver = sparse`, the sparse route (or its refusal)
    /// reads the triplets only.
    fn needs(&self, assembled: &Assembled, def: &AnalysisDef) -> Needs {
        if crate::analysis::sparse_routes::wanted(assembled, def) {
            Needs::Triplets
        } else {
            Needs::Dense
        }
    }

    fn takes_friction(&self) -> bool {
        true
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        Ok(match run(ctx, def)? {
            (Output::Single(r), q) => {
                let untrusted = r.untrusted.clone();
                Solved::new(r, q).untrusted(untrusted)
            }
            (Output::Superposed(r), q) => {
                let untrusted = r.untrusted.clone();
                Solved::new(r, q).untrusted(untrusted)
            }
        })
    }
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(Output, Quantities), AnalysisError> {
    let times = crate::analysis::options::times(def)?;
    let Some(opt) = def.option("frequency") else {
        // Each input at its own frequency: one frequency is the single solve at it, several
        // are superposed.
        let spec = crate::analysis::frequency::superposition::spectrum(ctx, def)?;
        if let Some(w) = spec.single_frequency() {
            let mut r = single(ctx, def, w, times)?;
            r.own_frequency = true;
            let q = quantities(&r);
            return Ok((Output::Single(r), q));
        }
        if crate::analysis::sparse_routes::wanted(ctx.assembled, def) {
            return Err(super::sparse_harmonic::superposed_refused(
                ctx.assembled,
                def,
            ));
        }
        let r = crate::analysis::frequency::superposition::run(ctx, def, spec, &times)?;
        let q = crate::analysis::frequency::superposition::quantities(&r);
        return Ok((Output::Superposed(r), q));
    };
    let OptionValue::Value(v) = opt else {
        return Err(AnalysisError::Option {
            span: def.span,
            message: "`frequency` is a value such as `50 rad/s`, `10 Hz` or `1200 rpm`".into(),
            label: "a word".into(),
            help: None,
        });
    };
    let slot = Dim::new(0, 0, -1, 1);
    let w = match &v.value {
        Value::Quantity(q) => q.bind(slot).map_err(|_| AnalysisError::Option {
            span: v.span,
            message: format!(
                "`frequency` is a frequency, found {}",
                crate::eval::unit_label(q.dim)
            ),
            label: "not a frequency".into(),
            help: Some("e.g. `frequency = 50 rad/s`, `10 Hz` or `1200 rpm`".into()),
        })?,
        other => {
            return Err(AnalysisError::Option {
                span: v.span,
                message: format!("`frequency` is a value, found {}", other.describe()),
                label: "not a frequency".into(),
                help: None,
            })
        }
    };
    // A negative frequency is the same motion at +w with the phase turned by pi: as an
    // option it describes nothing a user means, so it is refused rather than folded.
    if w < 0.0 || !w.is_finite() {
        return Err(AnalysisError::Option {
            span: v.span,
            message: "`frequency` is a positive frequency".into(),
            label: "negative".into(),
            help: Some("e.g. `frequency = 50 rad/s`".into()),
        });
    }
    let r = single(ctx, def, w, times)?;
    let q = quantities(&r);
    Ok((Output::Single(r), q))
}

/// Coulomb friction under harmonic load, by equivalent viscous damping: each element gets
/// c_eq = 4 F / (pi w D), D its deflection amplitude (equal energy dissipated per cycle),
/// found by fixed-point iteration. On one DOF the result is valid only for a force ratio
/// p = F / F0 below pi/4 (capabilities: X = (F0/k) sqrt(1 - (4p/pi)^2) / |1 - r^2|); beyond
/// it the block sticks and slips and no steady harmonic motion exists.
fn coulomb(
    ctx: &Context,
    dynamic: &Dynamic,
    c0: &Mat<f64>,
    w: f64,
    fr: &[f64],
    fi: &[f64],
    input_amp: f64,
) -> (Vec<FrictionResponse>, Mat<f64>, Vec<String>) {
    let a = ctx.assembled;
    let dirs: Vec<Vec<f64>> = a
        .frictions
        .iter()
        .map(|f| dynamic.project(&f.delta.dense(a.dofs.len())))
        .collect();
    let mut notes = Vec::new();
    let one_dof = dynamic.n() == 1;
    let mut out = Vec::new();
    let total_f: f64 = a.frictions.iter().map(|f| f.kinetic).sum();
    let ratio = if input_amp > 0.0 {
        total_f / input_amp
    } else {
        f64::INFINITY
    };
    if one_dof && ratio >= std::f64::consts::FRAC_PI_4 {
        notes.push(format!(
            "Coulomb friction: the force ratio F/F0 = {} is not below pi/4 = 0.7854, so the block sticks and slips; the equivalent-damping steady state does not exist (a transient run is the check)",
            format_sig(ratio, 4)
        ));
        for f in &a.frictions {
            out.push(FrictionResponse {
                element: f.element.clone(),
                c_eq: f64::INFINITY,
                deflection: 0.0,
                ratio,
                converged: false,
            });
        }
        return (out, c0.clone(), notes);
    }
    let n = dynamic.n();
    let mut ceq = vec![0.0; a.frictions.len()];
    let mut c = c0.clone();
    let mut converged = false;
    let mut defl = vec![0.0; a.frictions.len()];
    for _ in 0..500 {
        let (x, _) = solve_at(dynamic, &c, w, fr, fi);
        let mut change = 0.0f64;
        for (j, f) in a.frictions.iter().enumerate() {
            let d = &dirs[j];
            let re: f64 = (0..n).map(|i| d[i] * x[i].re).sum();
            let im: f64 = (0..n).map(|i| d[i] * x[i].im).sum();
            let amp = re.hypot(im);
            defl[j] = amp;
            let target = if amp > 0.0 {
                4.0 * f.kinetic / (std::f64::consts::PI * w * amp)
            } else {
                1e12
            };
            // Relaxed update: the plain fixed point can oscillate near the limit.
            let next = 0.5 * ceq[j] + 0.5 * target;
            change = change.max((next - ceq[j]).abs() / next.abs().max(1e-300));
            ceq[j] = next;
        }
        c = c0.clone();
        for (j, d) in dirs.iter().enumerate() {
            for p in 0..n {
                for q in 0..n {
                    c[(p, q)] += ceq[j] * d[p] * d[q];
                }
            }
        }
        if change < 1e-12 {
            converged = true;
            break;
        }
    }
    if !converged {
        notes.push("Coulomb friction: the equivalent-damping iteration did not converge".into());
    }
    for (j, f) in a.frictions.iter().enumerate() {
        out.push(FrictionResponse {
            element: f.element.clone(),
            c_eq: ceq[j],
            deflection: defl[j],
            ratio: if input_amp > 0.0 {
                f.kinetic / input_amp
            } else {
                f64::INFINITY
            },
            converged,
        });
    }
    (out, c, notes)
}

/// The steady state at one frequency w.
pub fn single(
    ctx: &Context,
    def: &AnalysisDef,
    w: f64,
    times: Vec<f64>,
) -> Result<HarmonicResult, AnalysisError> {
    // Above the dense limit (or with `solver = sparse`) Z(w) is factored sparse from the
    // triplets: no dense system is built.
    let sparse = super::sparse_harmonic::harmonic_takes(ctx, def)?;
    let dynamic = if sparse { None } else { Some(ctx.dynamic()?) };
    let a = ctx.assembled;
    let n = dynamic.map_or(a.dofs.len(), |d| d.n());
    let nred = a.dofs.len();

    // Forcing at w, on the reduced coordinates.
    let mut fr = vec![0.0; nred];
    let mut fi = vec![0.0; nred];
    let mut inputs = Vec::new();
    let mut skipped = Vec::new();
    let mut forms = Vec::new();
    let mut phases = Vec::new();
    let mut reversed = Vec::new();
    for l in &a.loads {
        match l.signal.signal.phasor_at(w) {
            Some((re, im)) => {
                for (d, c) in &l.on.terms {
                    fr[d.index()] += re * c;
                    fi[d.index()] += im * c;
                }
                inputs.push(l.element.clone());
                forms.push(
                    if matches!(strip(&l.signal.signal), Signal::Unbalance { .. }) {
                        InputForm::Unbalance
                    } else {
                        InputForm::Force
                    },
                );
                // On one DOF the lag is measured from the generalized force, which a load on
                // a point moving against the coordinate (a negative coefficient) reverses.
                let sign = match l.on.terms.as_slice() {
                    [(_, c)] if *c < 0.0 => -1.0,
                    _ => 1.0,
                };
                if sign < 0.0 {
                    reversed.push(l.element.clone());
                }
                phases.push((sign * im).atan2(sign * re));
            }
            None => skipped.push(format!("{} ({})", l.element, l.signal.signal.form())),
        }
    }
    let mut support_amp = 0.0;
    for s in &a.supports {
        match s.signal.signal.phasor_at(w) {
            Some((yr, yi)) => {
                // F = k_col Y + c_col (i w Y) + m_col (-w^2 Y)
                for j in 0..nred {
                    let kw = s.columns.k[j] - w * w * s.columns.m[j];
                    fr[j] += kw * yr - s.columns.c[j] * w * yi;
                    fi[j] += kw * yi + s.columns.c[j] * w * yr;
                }
                inputs.push(s.name.clone());
                forms.push(InputForm::Support);
                phases.push(yi.atan2(yr));
                support_amp = yr.hypot(yi);
            }
            None => skipped.push(format!("{} ({})", s.name, s.signal.signal.form())),
        }
    }
    for (name, span) in skipped.iter().zip(std::iter::repeat(def.span)) {
        ctx.warn(AnalysisWarning::Note {
            span,
            message: format!(
                "`analysis harmonic` skips the input {name}: it is not a frequency-domain input"
            ),
            label: "this analysis".into(),
            help: Some("harmonic(...), unbalance(...) and their sums are frequency-domain".into()),
        });
    }
    let mut untrusted = Vec::new();
    // The solve, and what the one-DOF figures read of the system: (m, k, c, the coordinate).
    let (x, xk, friction, scalars) = match dynamic {
        Some(dynamic) => {
            let fkr = dynamic.project(&fr);
            let fki = dynamic.project(&fi);
            let mut c = total_damping(ctx, def, dynamic)?;
            let friction = if a.frictions.is_empty() {
                Vec::new()
            } else {
                let input_amp = fkr
                    .iter()
                    .zip(&fki)
                    .map(|(r, i)| r.hypot(*i))
                    .fold(0.0f64, f64::max);
                let (f, c_eq, notes) = coulomb(ctx, dynamic, &c, w, &fkr, &fki, input_amp);
                c = std::borrow::Cow::Owned(c_eq);
                untrusted.extend(notes);
                f
            };
            let (xk, resid) = solve_at(dynamic, &c, w, &fkr, &fki);
            // A small residual does not make the answer trustworthy at an undamped
            // resonance: there Z(w) is singular to rounding and the amplitude is set by w's
            // last bits. The response at w (1 + 1e-12) tells: a change of more than 1e-3 is
            // a sensitivity beyond 1e9.
            let sensitive = || {
                let (xs, _) = solve_at(dynamic, &c, w * (1.0 + 1e-12), &fkr, &fki);
                let size: f64 = xk.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
                let change: f64 = xk
                    .iter()
                    .zip(&xs)
                    .map(|(a, b)| (a - b).norm_sqr())
                    .sum::<f64>()
                    .sqrt();
                size > 0.0 && (change.is_nan() || change > 1e-3 * size)
            };
            if resid > 1e-8
                || xk.iter().any(|z| !z.re.is_finite() || !z.im.is_finite())
                || sensitive()
            {
                untrusted.push(singular_note(w, resid));
            }
            let x = recover(dynamic, &xk);
            let scalars = (n == 1 && dynamic.first_order.is_empty()).then(|| {
                (
                    dynamic.m[(0, 0)],
                    dynamic.k[(0, 0)],
                    c[(0, 0)],
                    dynamic.keep[0].index(),
                )
            });
            (x, xk, friction, scalars)
        }
        None => {
            let (xk, resid) = super::sparse_harmonic::harmonic_solve(a, def, w, &fr, &fi)?;
            if resid > 1e-8 || xk.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
                untrusted.push(singular_note(w, resid));
            }
            let x: Vec<(f64, f64)> = xk.iter().map(|z| (z.re, z.im)).collect();
            // Nothing is condensed on this route: one coordinate is the system; a massless
            // one is a first-order state, which the dense route gives no one-DOF figures.
            let (dm, dk, dc) = (a.m.diagonal(), a.k.diagonal(), a.c.diagonal());
            let scalars = (n == 1 && dm[0] > 0.0).then(|| (dm[0], dk[0], dc[0], 0usize));
            (x, xk, Vec::new(), scalars)
        }
    };
    let fa_of = |i: usize| fr[i].hypot(fi[i]);
    // Base motion: the motion relative to the one moving support, for coordinates of its kind.
    let moving: Vec<(usize, (f64, f64))> = a
        .supports
        .iter()
        .enumerate()
        .filter_map(|(i, s)| s.signal.signal.phasor_at(w).map(|y| (i, y)))
        .collect();
    let relative = match moving.as_slice() {
        [(i, (yr, yi))] => Some(
            x.iter()
                .zip(&a.dofs)
                .map(|((xr, xi), d)| {
                    if d.kind == a.supports[*i].kind {
                        (xr - yr, xi - yi)
                    } else {
                        (*xr, *xi)
                    }
                })
                .collect(),
        ),
        _ => None,
    };
    // Each spring's and damper's deflection and force: (k + i w c)(delta . x + s Y).
    let mut elements = Vec::new();
    for (links, is_spring) in [(&a.springs, true), (&a.dampers, false)] {
        for l in links.iter() {
            let mut dr: f64 = l.delta.terms.iter().map(|(d, k)| k * x[d.index()].0).sum();
            let mut di: f64 = l.delta.terms.iter().map(|(d, k)| k * x[d.index()].1).sum();
            if let Some((si, sk)) = l.delta.support {
                if let Some((yr, yi)) = a.supports[si].signal.signal.phasor_at(w) {
                    dr += sk * yr;
                    di += sk * yi;
                }
            }
            let (kr, ki) = if is_spring {
                (l.value, l.value * l.loss)
            } else {
                (0.0, l.value * w)
            };
            elements.push(ElementResponse {
                element: l.element.clone(),
                kind: l.kind,
                deflection: (dr, di),
                force: (kr * dr - ki * di, kr * di + ki * dr),
            });
        }
    }
    // A beam_spring's load at each of its points: (K_e u)_i, u_i the point's deflection,
    // for the in-phase and the quadrature parts.
    if !a.beam_springs.is_empty() {
        let (xr, xi): (Vec<f64>, Vec<f64>) = x.iter().copied().unzip();
        for b in &a.beam_springs {
            let ((ur, fr), (ui, fi)) = (b.point_loads(&xr), b.point_loads(&xi));
            for (i, (text, _)) in b.points.iter().enumerate() {
                elements.push(ElementResponse {
                    element: format!("{}.{text}", b.element),
                    kind: CoordKind::Translation,
                    deflection: (ur[i], ui[i]),
                    force: (fr[i], fi[i]),
                });
            }
        }
    }
    let one_dof = if let Some((m, k, cc, dof)) = scalars {
        let omega_n = if k > 0.0 && m > 0.0 {
            (k / m).sqrt()
        } else {
            0.0
        };
        let zeta = if k > 0.0 && m > 0.0 {
            cc / (2.0 * (k * m).sqrt())
        } else {
            0.0
        };
        let r = if omega_n > 0.0 {
            w / omega_n
        } else {
            f64::INFINITY
        };
        let xa = xk[0].norm();
        // The one kept coordinate's force: G^T f is f at it when nothing is condensed; with
        // condensed coordinates the dense route's projection.
        let fa = match dynamic {
            Some(d) => {
                let (pr, pi) = (d.project(&fr), d.project(&fi));
                pr[0].hypot(pi[0])
            }
            None => fa_of(dof),
        };
        let form = if forms.iter().all(|f| *f == InputForm::Force) {
            InputForm::Force
        } else if forms.iter().all(|f| *f == InputForm::Unbalance) {
            InputForm::Unbalance
        } else if forms.iter().all(|f| *f == InputForm::Support) {
            InputForm::Support
        } else {
            InputForm::Mixed
        };
        let magnification = if fa > 0.0 { xa * k / fa } else { 0.0 };
        let ratio = match form {
            InputForm::Unbalance => Some(("Lambda = r^2 M".to_string(), r * r * magnification)),
            // X/Y is a transmissibility only when the coordinate moves like the support.
            InputForm::Support
                if support_amp > 0.0 && a.supports.iter().any(|s| s.kind == a.dofs[dof].kind) =>
            {
                Some(("T = X/Y".to_string(), xa / support_amp))
            }
            _ => None,
        };
        // Force through every element tied to ground or a support: (k + i w c)(x - y).
        let mut ft = (0.0, 0.0);
        // A beam's supports carry the sum of the loads at its points.
        for b in &a.beam_springs {
            let s = b.reaction_per_unit(dof);
            ft.0 += s * x[dof].0;
            ft.1 += s * x[dof].1;
        }
        // (kr + i ki): a spring's k (1 + i loss), a damper's i w c.
        let mut tie = |kr: f64, ki: f64, lin: &crate::model::Lin<crate::assembly::Dof>| {
            let grounded = lin.support.is_some() || lin.terms.len() == 1;
            if !grounded {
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
                if let Some((yr, yi)) = a.supports[si].signal.signal.phasor_at(w) {
                    dr += s * yr;
                    di += s * yi;
                }
            }
            // The element's force (kr + i ki)(dr + i di) is what its ground end carries.
            ft.0 += kr * dr - ki * di;
            ft.1 += kr * di + ki * dr;
        };
        for s in &a.springs {
            tie(s.value, s.value * s.loss, &s.delta);
        }
        for d in &a.dampers {
            tie(0.0, d.value * w, &d.delta);
        }
        for (f, fr) in a.frictions.iter().zip(&friction) {
            if fr.c_eq.is_finite() {
                tie(0.0, fr.c_eq * w, &f.delta);
            }
        }
        if let Some(md) = &a.modal_damping {
            let z = match &md.zeta {
                crate::eval::ZetaSpec::All(z) => *z,
                crate::eval::ZetaSpec::PerMode(zs) => zs.first().copied().unwrap_or(0.0),
            };
            let cz = 2.0 * z * (k.max(0.0) * m).sqrt();
            let (xr, xi) = x[dof];
            ft.0 -= cz * w * xi;
            ft.1 += cz * w * xr;
        }
        let input_phase = if phases.len() == 1 { phases[0] } else { 0.0 };
        let mut tlag = (input_phase - ft.1.atan2(ft.0))
            .to_degrees()
            .rem_euclid(360.0);
        if tlag > 180.0 + 1e-9 {
            tlag -= 360.0;
        }
        let force_ratio = if fa > 0.0 && form != InputForm::Support {
            Some(ft.0.hypot(ft.1) / fa)
        } else {
            None
        };
        Some(OneDof {
            omega_n,
            zeta,
            r,
            magnification,
            ratio,
            transmitted_force: ft.0.hypot(ft.1),
            transmitted_lag: tlag,
            force_transmissibility: force_ratio,
            form,
        })
    } else {
        None
    };
    let reference_phase = if one_dof.is_some() && phases.len() == 1 {
        phases[0]
    } else {
        0.0
    };
    let reversed_input = if one_dof.is_some() && phases.len() == 1 {
        reversed.pop()
    } else {
        None
    };
    let r = HarmonicResult {
        omega: w,
        own_frequency: false,
        relative,
        elements,
        friction,
        coordinates: a.dofs.iter().map(|d| d.name.clone()).collect(),
        kinds: a.dofs.iter().map(|d| d.kind).collect(),
        x,
        inputs,
        skipped,
        one_dof,
        times,
        untrusted,
        reference_phase,
        reversed_input,
        route: members_route(ctx, dynamic),
    };
    Ok(r)
}

/// How the members of the model enter the steady state: exactly when the dense solve
/// carries their dynamic stiffness (nothing condensed), else by their finite elements.
pub fn members_route(ctx: &Context, dynamic: Option<&crate::assembly::Dynamic>) -> Option<String> {
    let mesh = ctx.model.mesh_description()?;
    match dynamic {
        Some(d) if !d.pieces.is_empty() => Some(format!(
            "exact: the dynamic stiffness of {} uniform piece{} of the members with the lumped elements (no modal truncation)",
            d.pieces.len(),
            if d.pieces.len() == 1 { "" } else { "s" }
        )),
        Some(d) if d.condensed.is_empty() => Some(format!(
            "{mesh} (not exact: a distributed load enters by its elements' consistent nodal loads, so the members enter by their elements)"
        )),
        Some(_) => Some(format!(
            "{mesh} (not exact: massless coordinates are condensed, so the members enter by their elements)"
        )),
        None => Some(format!("{mesh} (the sparse route solves on the elements)")),
    }
}

fn strip(s: &Signal) -> &Signal {
    match s {
        Signal::Scaled { signal, .. } => strip(signal),
        other => other,
    }
}

pub fn quantities(r: &HarmonicResult) -> Quantities {
    let mut q = Quantities::default();
    let dims: Vec<Dim> = r.kinds.iter().map(|k| k.dim()).collect();
    let largest = r.largest();
    let amps: Vec<f64> = (0..r.x.len())
        .map(|i| {
            let a = r.amplitude(i);
            if a <= 1e-9 * largest {
                0.0
            } else {
                a
            }
        })
        .collect();
    q.push("frequency", Node::value(r.omega, Dim::new(0, 0, -1, 1)));
    q.push(
        "amplitude",
        Node::labelled_values(&r.coordinates, &amps, &dims),
    );
    let phases: Vec<Node> = (0..r.x.len())
        .map(|i| match r.lag_deg_within(i, largest) {
            Some(d) => Node::value(d * PI / 180.0, Dim::RADIAN),
            None => Node::Text("none".into()),
        })
        .collect();
    q.push("phase", Node::labelled(r.coordinates.clone(), phases));
    q.push(
        "in_phase",
        Node::labelled_values(
            &r.coordinates,
            &r.x.iter().map(|z| z.0).collect::<Vec<_>>(),
            &dims,
        ),
    );
    q.push(
        "quadrature",
        Node::labelled_values(
            &r.coordinates,
            &r.x.iter().map(|z| z.1).collect::<Vec<_>>(),
            &dims,
        ),
    );
    let vdims: Vec<Dim> = dims.iter().map(|d| d.div(Dim::TIME)).collect();
    let adims: Vec<Dim> = dims
        .iter()
        .map(|d| d.div(Dim::TIME).div(Dim::TIME))
        .collect();
    q.push(
        "velocity",
        Node::labelled_values(
            &r.coordinates,
            &amps.iter().map(|a| a * r.omega).collect::<Vec<_>>(),
            &vdims,
        ),
    );
    q.push(
        "acceleration",
        Node::labelled_values(
            &r.coordinates,
            &amps
                .iter()
                .map(|a| a * r.omega * r.omega)
                .collect::<Vec<_>>(),
            &adims,
        ),
    );
    if let Some(o) = &r.one_dof {
        q.push(
            "natural_frequency",
            Node::value(o.omega_n, Dim::new(0, 0, -1, 1)),
        );
        q.push("zeta", Node::value(o.zeta, Dim::NONE));
        q.push("frequency_ratio", Node::value(o.r, Dim::NONE));
        q.push("magnification", Node::value(o.magnification, Dim::NONE));
        if let Some((name, v)) = &o.ratio {
            let key = if name.starts_with("Lambda") {
                "lambda"
            } else {
                "transmissibility"
            };
            q.push(key, Node::value(*v, Dim::NONE));
        }
        let fd = if r.kinds.first() == Some(&CoordKind::Rotation) {
            Dim::new(1, 2, -2, 0)
        } else {
            Dim::FORCE
        };
        q.push("transmitted_force", Node::value(o.transmitted_force, fd));
        q.push(
            "transmitted_phase",
            Node::value(o.transmitted_lag.to_radians(), Dim::RADIAN),
        );
        if let Some(tr) = o.force_transmissibility {
            q.push("force_transmissibility", Node::value(tr, Dim::NONE));
            // Percent isolation 100 (1 - T_R).
            q.push("isolation", Node::value(1.0 - tr, Dim::NONE));
        }
    }
    if let Some(rel) = &r.relative {
        let amps: Vec<f64> = rel.iter().map(|(a, b)| a.hypot(*b)).collect();
        q.push(
            "relative",
            Node::labelled_values(&r.coordinates, &amps, &dims),
        );
        q.push(
            "relative_velocity",
            Node::labelled_values(
                &r.coordinates,
                &amps.iter().map(|a| a * r.omega).collect::<Vec<_>>(),
                &vdims,
            ),
        );
        q.push(
            "relative_acceleration",
            Node::labelled_values(
                &r.coordinates,
                &amps
                    .iter()
                    .map(|a| a * r.omega * r.omega)
                    .collect::<Vec<_>>(),
                &adims,
            ),
        );
    }
    let names: Vec<String> = r.elements.iter().map(|e| e.element.clone()).collect();
    let ddims: Vec<Dim> = r.elements.iter().map(|e| e.kind.dim()).collect();
    let fdims: Vec<Dim> = r
        .elements
        .iter()
        .map(|e| {
            if e.kind == CoordKind::Rotation {
                Dim::new(1, 2, -2, 0)
            } else {
                Dim::FORCE
            }
        })
        .collect();
    q.push(
        "deflection",
        Node::labelled_values(
            &names,
            &r.elements
                .iter()
                .map(|e| e.deflection.0.hypot(e.deflection.1))
                .collect::<Vec<_>>(),
            &ddims,
        ),
    );
    q.push(
        "element_force",
        Node::labelled_values(
            &names,
            &r.elements
                .iter()
                .map(|e| e.force.0.hypot(e.force.1))
                .collect::<Vec<_>>(),
            &fdims,
        ),
    );
    if !r.friction.is_empty() {
        let names: Vec<String> = r.friction.iter().map(|f| f.element.clone()).collect();
        q.push(
            "friction_damping",
            Node::labelled_values(
                &names,
                &r.friction.iter().map(|f| f.c_eq).collect::<Vec<_>>(),
                &vec![Dim::new(1, 0, -1, 0); names.len()],
            ),
        );
        q.push(
            "friction_ratio",
            Node::labelled_values(
                &names,
                &r.friction.iter().map(|f| f.ratio).collect::<Vec<_>>(),
                &vec![Dim::NONE; names.len()],
            ),
        );
    }
    if !r.times.is_empty() {
        let rows: Vec<Node> = r
            .times
            .iter()
            .map(|&t| {
                let vals: Vec<f64> =
                    r.x.iter()
                        .map(|(a, b)| a * (r.omega * t).sin() + b * (r.omega * t).cos())
                        .collect();
                Node::labelled_values(&r.coordinates, &vals, &dims)
            })
            .collect();
        q.push("x", Node::list(rows));
    }
    q
}
