//! `analysis period { amplitudes = [...] }` (language rule 25): the period of free
//! oscillation of one coordinate released from rest at each amplitude from its stable
//! static equilibrium. A conservative model by exact quadrature of the energy integral
//! (`numerics::period`); a damped one by integration, the period being the time from
//! release to the next zero velocity on the release side. The Lindstedt-Poincare estimate
//! w0 (1 + (3 a3 / (8 w0^2) - 5 a2^2 / (12 w0^4)) A^2) beside it, from the exact Taylor
//! coefficients of the restoring force at the equilibrium.

use super::equilibrium::static_equilibrium;
use super::system::{FreeMotion, NonlinearSystem};
use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::structure::r#static::static_loads;
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, Value};
use crate::model::CoordKind;
use crate::numerics::ode::{dopri5, EventAction, Events, Flow, Settings, Tolerance};
use crate::numerics::period::{lindstedt_frequency, period, Oscillator, PeriodError};
use crate::numerics::taylor::Jet;
use crate::units::{format_sig, Dim};
use std::f64::consts::TAU;

#[derive(Clone, Debug)]
pub struct PeriodResult {
    pub coordinate: String,
    pub kind: CoordKind,
    pub equilibrium: f64,
    pub linear_period: f64,
    pub amplitudes: Vec<f64>,
    pub periods: Vec<f64>,
    pub lindstedt: Vec<f64>,
    /// How the periods were found.
    pub method: String,
    pub notes: Vec<String>,
    pub untrusted: Vec<String>,
}

pub struct Period;

impl Analysis for Period {
    fn word(&self) -> &'static str {
        "period"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[("amplitudes", EXPRESSION)]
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
        let untrusted = r.untrusted.clone();
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

fn failed(def: &AnalysisDef, message: String) -> AnalysisError {
    AnalysisError::Failed {
        span: def.span,
        message,
    }
}

fn run(ctx: &Context, def: &AnalysisDef) -> Result<PeriodResult, AnalysisError> {
    let a = ctx.assembled;
    if a.dofs.len() != 1 {
        return Err(AnalysisError::Option {
            span: def.kind_span,
            message: format!(
                "`analysis period` times the oscillation of one coordinate; this model has {}",
                a.dofs.len()
            ),
            label: "one coordinate only".into(),
            help: Some("use `analysis transient` for a model of several coordinates".into()),
        });
    }
    let dof = &a.dofs[0];
    let mass: f64 = a.m.entries.iter().map(|e| e.2).sum();
    if mass.is_nan() || mass <= 0.0 {
        return Err(failed(def, format!("`{}` carries no inertia", dof.name)));
    }
    let loads = static_loads(a);
    let sys = NonlinearSystem::new(a);
    let eq = static_equilibrium(&sys, &loads.f, &loads.y).map_err(|why| failed(def, why))?;
    let q_eq = eq.q[0];
    let f0 = loads.f[0];
    let zero = [0.0];
    let force = |q: f64| -> f64 {
        let mut r = [0.0];
        sys.internal(&[q], &zero, &loads.y, &[], &mut Vec::new(), &mut r);
        r[0] - f0
    };
    // F's Taylor coefficients at the equilibrium, exactly: the linear part, plus each law's
    // jet in its deflection, rescaled by its coefficient (delta = c q + s y).
    let linear: f64 = sys.k.diagonal()[0];
    let mut coeff = [linear, 0.0, 0.0];
    for l in &sys.laws {
        let c = l.a.first().map_or(0.0, |x| x.1);
        let d0 = l.delta(&[q_eq], &loads.y);
        let j: Jet = l.law.jet_at_rest(d0);
        for (k, ck) in coeff.iter_mut().enumerate() {
            *ck += c * j.0[k + 1] * c.powi(k as i32 + 1);
        }
    }
    let stiffness = coeff[0];
    if stiffness.is_nan() || stiffness <= 0.0 {
        return Err(failed(
            def,
            format!(
                "the static equilibrium of `{}` is not stable (its stiffness there is {}), so there is no oscillation about it to time",
                dof.name,
                format_sig(stiffness, 4)
            ),
        ));
    }
    let w0 = (stiffness / mass).sqrt();
    let (a2, a3) = (coeff[1] / mass, coeff[2] / mass);
    let amplitudes = amplitudes(ctx, def, dof.kind, q_eq)?;
    let conservative = sys.is_conservative();
    let mut periods = Vec::new();
    let (mut notes, mut untrusted) = (Vec::new(), Vec::new());
    for &amp in &amplitudes {
        let t = if conservative {
            let osc = Oscillator {
                mass,
                force: &force,
                equilibrium: q_eq,
            };
            match period(&osc, amp) {
                Ok(p) => p.period,
                // Near a separatrix rounding alone rules out 1e-12: the estimate comes with
                // its error bound, stated, and trusted while it is small.
                Err(PeriodError::NotConverged { estimate, error }) if estimate > 0.0 => {
                    let rel = error / estimate;
                    let text = format!(
                        "the period from {} is known to {} relative (the release is near a separatrix, where rounding limits the quadrature)",
                        shown(amp, dof.kind),
                        format_sig(rel, 2)
                    );
                    if rel > 1e-8 {
                        untrusted.push(text);
                    } else {
                        notes.push(text);
                    }
                    estimate
                }
                Err(e) => return Err(failed(def, format!("from {}: {e}", shown(amp, dof.kind)))),
            }
        } else {
            integrated_period(&sys, mass, f0, &loads.y, q_eq, amp, TAU / w0)
                .map_err(|e| failed(def, format!("from {}: {e}", shown(amp, dof.kind))))?
        };
        periods.push(t);
    }
    let lindstedt = amplitudes
        .iter()
        .map(|&amp| lindstedt_frequency(w0, a2, a3, amp))
        .collect();
    Ok(PeriodResult {
        coordinate: dof.name.clone(),
        kind: dof.kind,
        equilibrium: q_eq,
        linear_period: TAU / w0,
        amplitudes,
        periods,
        lindstedt,
        notes,
        untrusted,
        method: if conservative {
            "conservative: exact quadrature of the energy integral T = 2 integral dq / sqrt(2 (E - V(q)) / m) between the turning points".into()
        } else {
            "damped: integrated (Dormand-Prince 5(4), relative tolerance 1e-10) from release to the next zero velocity on the release side".into()
        },
    })
}

fn shown(x: f64, kind: CoordKind) -> String {
    crate::units::format_quantity(crate::units::Quantity::new(x, kind.dim()))
}

/// The release amplitudes: `amplitudes`, or the `initial` displacement (from the
/// equilibrium) when there is none.
fn amplitudes(
    ctx: &Context,
    def: &AnalysisDef,
    kind: CoordKind,
    q_eq: f64,
) -> Result<Vec<f64>, AnalysisError> {
    let slot = kind.dim();
    let bad = |span| AnalysisError::Option {
        span,
        message: format!(
            "`amplitudes` is a list of release displacements ({})",
            crate::eval::unit_label(slot)
        ),
        label: "not displacements".into(),
        help: Some("e.g. `amplitudes = [5 cm, 10 cm, 20 cm]`".into()),
    };
    match def.option("amplitudes") {
        Some(OptionValue::Value(v)) => {
            let items = match &v.value {
                Value::List(items) => items.clone(),
                Value::Quantity(q) => vec![*q],
                _ => return Err(bad(v.span)),
            };
            let out: Vec<f64> = items
                .iter()
                .map(|q| q.bind(slot).map_err(|_| bad(v.span)))
                .collect::<Result<_, _>>()?;
            if out.is_empty() {
                return Err(bad(v.span));
            }
            Ok(out)
        }
        Some(_) => Err(bad(def.span)),
        None => match ctx.assembled.initial.first() {
            Some((_, x, _)) if *x != q_eq => Ok(vec![x - q_eq]),
            _ => Err(AnalysisError::Option {
                span: def.span,
                message: "`analysis period` needs `amplitudes`, or an `initial` displacement"
                    .into(),
                label: "from where?".into(),
                help: Some("e.g. `analysis period { amplitudes = [20 cm] }`".into()),
            }),
        },
    }
}

/// The velocity's zeros: the first is the far turning point, the second the return.
struct Returns {
    seen: usize,
}

impl Events for Returns {
    fn count(&self) -> usize {
        1
    }
    fn eval(&mut self, _t: f64, s: &[f64], g: &mut [f64]) {
        g[0] = s[1];
    }
    fn on_event(&mut self, _which: usize, _t: f64, _s: &mut [f64]) -> EventAction {
        self.seen += 1;
        if self.seen >= 2 {
            EventAction::Stop
        } else {
            EventAction::Continue
        }
    }
}

fn integrated_period(
    sys: &NonlinearSystem,
    mass: f64,
    f0: f64,
    y: &[f64],
    q_eq: f64,
    amp: f64,
    linear: f64,
) -> Result<f64, String> {
    let m = faer::Mat::from_fn(1, 1, |_, _| mass);
    let mut free = FreeMotion::new(sys, &m, vec![f0], y)
        .ok_or_else(|| "the coordinate carries no inertia".to_string())?;
    let start = [q_eq + amp, 0.0];
    let scale = amp.abs().max(1e-300);
    let tol = Tolerance {
        rtol: 1e-10,
        atol: vec![1e-12 * scale, 1e-12 * scale * TAU / linear],
    };
    let settings = Settings::new(tol);
    let mut returns = Returns { seen: 0 };
    let summary = dopri5(
        &mut free,
        0.0,
        &start,
        100.0 * linear,
        &settings,
        &mut returns,
        &mut |_| Flow::Continue,
    )
    .map_err(|e| e.to_string())?;
    if summary.stopped_by_event {
        Ok(summary.t_reached)
    } else {
        Err("the motion did not return to rest on the release side within 100 linear periods (it decays without oscillating, or drifts away)".into())
    }
}

fn quantities(r: &PeriodResult) -> Quantities {
    let mut q = Quantities::default();
    let list = |v: &[f64], d: Dim| Node::list(v.iter().map(|x| Node::value(*x, d)).collect());
    let freqs: Vec<f64> = r.periods.iter().map(|t| TAU / t).collect();
    q.push("period", list(&r.periods, Dim::TIME));
    q.push("frequency", list(&freqs, Dim::new(0, 0, -1, 1)));
    q.push(
        "lindstedt_frequency",
        list(&r.lindstedt, Dim::new(0, 0, -1, 1)),
    );
    q.push("amplitude", list(&r.amplitudes, r.kind.dim()));
    q.push("linear_period", Node::value(r.linear_period, Dim::TIME));
    q.push("equilibrium", Node::value(r.equilibrium, r.kind.dim()));
    q
}
