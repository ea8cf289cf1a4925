//! Nonlinear models (force laws: `cubic`, `gap`, `law`): their internal forces, the static
//! equilibrium, and the linearization the linear analyses run on (language rule 22).

pub mod equilibria;
pub mod equilibrium;
pub mod harmonic_balance;
pub mod limit_cycle;
pub mod period;
pub mod system;

use crate::analysis::error::AnalysisError;
use crate::analysis::results::Quantities;
use crate::analysis::structure::r#static::{self, static_loads, StaticResult};
use crate::analysis::Context;
use crate::assembly::{Assembled, Linearization};
use crate::eval::AnalysisDef;
use crate::model::{CoordKind, Link};
use crate::units::format_sig;
use system::NonlinearSystem;

/// Stamps a nonlinear model's tangent at its static equilibrium after the linear entries
/// of K and C, so every linear analysis runs on the linearization; records where it is,
/// or why no equilibrium was found (the linear analyses then fail with that reason).
pub fn linearize(a: &mut Assembled) {
    if a.laws.is_empty() || a.linearization.is_some() {
        return;
    }
    let loads = static_loads(a);
    let sys = NonlinearSystem::new(a);
    let eq = match equilibrium::static_equilibrium(&sys, &loads.f, &loads.y) {
        Ok(eq) => eq,
        Err(why) => {
            a.linearization = Some(Err(why));
            return;
        }
    };
    let (k_from, c_from) = (a.k.entries.len(), a.c.entries.len());
    let (springs_from, dampers_from) = (a.springs.len(), a.dampers.len());
    let zeros = vec![0.0; sys.n];
    let mut tangents = Vec::with_capacity(a.laws.len());
    let (mut springs, mut dampers) = (Vec::new(), Vec::new());
    for (law, f) in a
        .laws
        .iter()
        .zip(sys.tensions(&eq.q, &zeros, &loads.y, &[]))
    {
        tangents.push((f.dd, f.dr));
        let link = |value: f64| Link {
            element: law.element.clone(),
            span: law.span,
            value,
            kind: law.kind,
            delta: law.delta.clone(),
            loss: 0.0,
            from: String::new(),
            to: String::new(),
        };
        if f.dd != 0.0 {
            a.k.add_outer(&law.delta.terms, f.dd);
            springs.push(link(f.dd));
        }
        if f.dr != 0.0 {
            a.c.add_outer(&law.delta.terms, f.dr);
            dampers.push(link(f.dr));
        }
    }
    a.springs.append(&mut springs);
    a.dampers.append(&mut dampers);
    a.linearization = Some(Ok(Linearization {
        at: eq.q,
        k_from,
        c_from,
        springs_from,
        dampers_from,
        tangents,
        increments: eq.increments,
        iterations: eq.iterations,
        residual: eq.residual,
    }));
}

/// The reason a linear analysis cannot run on a nonlinear model, if it cannot.
pub fn not_linearized(a: &Assembled, def: &AnalysisDef) -> Option<AnalysisError> {
    match &a.linearization {
        Some(Err(why)) => Some(AnalysisError::Failed {
            span: def.span,
            message: format!(
                "the model is nonlinear and is linearized about its static equilibrium: {why}"
            ),
        }),
        _ => None,
    }
}

/// `analysis static` of a nonlinear model: the equilibrium under the static loads.
pub fn static_result(
    ctx: &Context,
    def: &AnalysisDef,
    f: Vec<f64>,
    y: Vec<f64>,
    used: Vec<String>,
    skipped: Vec<String>,
) -> Result<(StaticResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let sys = NonlinearSystem::new(a);
    // The driver's linearization solved this very equilibrium (the same static loads):
    // its answer, or its reason, is this analysis's.
    let (x, residual) = match &a.linearization {
        Some(Ok(l)) => (l.at.clone(), l.residual),
        Some(Err(why)) => {
            return Err(AnalysisError::Failed {
                span: def.span,
                message: why.clone(),
            })
        }
        None => {
            let eq = equilibrium::static_equilibrium(&sys, &f, &y).map_err(|why| {
                AnalysisError::Failed {
                    span: def.span,
                    message: why,
                }
            })?;
            (eq.q, eq.residual)
        }
    };
    let mut untrusted = Vec::new();
    if residual > 1e-9 {
        untrusted.push(format!(
            "nonlinear static residual {}",
            format_sig(residual, 2)
        ));
    }
    let zeros = vec![0.0; sys.n];
    let own = match &a.linearization {
        Some(Ok(l)) => l.springs_from,
        _ => a.springs.len(),
    };
    let forces = r#static::spring_forces(&a.springs[..own], &x, &y)
        .chain(
            a.laws
                .iter()
                .zip(sys.tensions(&x, &zeros, &y, &[]))
                .filter(|(l, _)| l.word == "spring")
                .map(|(l, t)| (l.element.clone(), t.v, l.kind)),
        )
        .collect::<Vec<(String, f64, CoordKind)>>();
    Ok(r#static::result(a, x, forces, used, skipped, untrusted))
}
