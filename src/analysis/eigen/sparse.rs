//! `analysis modes { count = N }` on a large model: the lowest N modes by shift-invert
//! Lanczos on the sparse LDL^T of K - sigma M (`numerics::lanczos`, `numerics::sparse`),
//! straight from the assembled triplets (no dense n x n matrix), checked by a Sturm count:
//! the inertia of K - sigma_hi M, sigma_hi just above the highest lambda returned, must be
//! N, or a mode below it was missed and the run is untrusted.
//!
//! The route takes undamped models whose every coordinate carries inertia (no Guyan
//! condensation, no first-order states) and that are held against rigid-body motion;
//! anything else keeps the dense route, and above `DENSE_LIMIT` is refused naming why.

use crate::analysis::eigen::modes::{
    energies, normalized_shape, read_normalization, DampingForm, Mode, ModesResult,
};
use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::results::Quantities;
use crate::analysis::Context;
use crate::assembly::{Assembled, DENSE_LIMIT};
use crate::eval::{AnalysisDef, OptionValue, Value};
use crate::numerics::{lanczos, sparse};

/// From this many coordinates on, `modes { count }` takes the sparse route by default.
pub const SPARSE_FROM: usize = 2000;

/// A Ritz pair is accepted when its residual in the shift-inverted operator is below this
/// fraction of its theta: the error of lambda is then second order, ~1e-20 relative.
const RITZ_TOL: f64 = 1e-10;
/// A pivot of K - sigma M below this fraction of its diagonal entry makes K singular to
/// working precision for the route (a rigid-body mode): a fixed chain of 10^5 masses has
/// its smallest pivot ratio near 1e-5, a free one near 1e-12 and below.
const SINGULAR_PIVOT: f64 = 1e-9;

/// `count`, when it is a whole number (a wrong one is reported by the dense route).
fn read_count(def: &AnalysisDef) -> Option<usize> {
    match def.option("count") {
        Some(OptionValue::Value(v)) => match &v.value {
            Value::Quantity(q) if q.dim.is_none() && q.value >= 1.0 && q.value.fract() == 0.0 => {
                Some(q.value as usize)
            }
            _ => None,
        },
        _ => None,
    }
}

fn forced(def: &AnalysisDef) -> bool {
    matches!(def.option("method"), Some(OptionValue::Word(w)) if w.text == "lanczos")
}

/// Whether this analysis asks for the sparse route: `method = lanczos`, or `count` given on
/// a model of `SPARSE_FROM` coordinates or more.
pub fn wanted(assembled: &Assembled, def: &AnalysisDef) -> bool {
    forced(def) || (read_count(def).is_some() && assembled.dofs.len() >= SPARSE_FROM)
}

/// Whether the sparse route runs (wanted, and nothing keeps the model off it): the driver
/// then builds no dense system for this analysis.
pub fn takes(assembled: &Assembled, def: &AnalysisDef) -> bool {
    wanted(assembled, def) && blocker(assembled).is_none()
}

/// What keeps the model off the sparse route, if anything.
fn blocker(a: &Assembled) -> Option<String> {
    let dm = a.m.diagonal();
    let scale = dm.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    if let Some(i) = dm
        .iter()
        .position(|x| *x <= 1e-14 * scale.max(f64::MIN_POSITIVE))
    {
        return Some(format!(
            "`{}` carries no inertia (massless coordinates are condensed densely)",
            a.dofs[i].name
        ));
    }
    if !a.dampers.is_empty() || a.rayleigh.is_some() || a.modal_damping.is_some() {
        return Some("the model is damped (the sparse route gives undamped modes only)".into());
    }
    None
}

fn failed(def: &AnalysisDef, message: String) -> AnalysisError {
    AnalysisError::SparseModes {
        span: def.span,
        message,
    }
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(ModesResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    if let Some(why) = blocker(a) {
        if n > DENSE_LIMIT || forced(def) {
            return Err(failed(
                def,
                format!("the lowest modes cannot be found by sparse shift-invert Lanczos: {why}"),
            ));
        }
        return crate::analysis::eigen::modes::run_dense(ctx, def);
    }
    // A `count` that is not a whole number is an error, never read as the default.
    if let (Some(opt), None) = (def.option("count"), read_count(def)) {
        let span = opt.span().unwrap_or(def.span);
        return Err(AnalysisError::Option {
            span,
            message: "`count` is a whole number of modes".into(),
            label: "not a count".into(),
            help: Some("e.g. `count = 3`".into()),
        });
    }
    let Some(count) = read_count(def).or(forced(def).then_some(10.min(n))) else {
        return crate::analysis::eigen::modes::run_dense(ctx, def);
    };
    if count > n {
        return Err(AnalysisError::CountTooLarge {
            span: def.span,
            count,
            dofs: n,
            help: format!("the model has {n} degrees of freedom"),
        });
    }
    let labels: Vec<String> = a.dofs.iter().map(|d| d.name.clone()).collect();
    let kinds: Vec<_> = a.dofs.iter().map(|d| d.kind).collect();
    let normalization = read_normalization(def, &labels, &kinds)?;

    let pencil = sparse::Pencil::new(n, &a.k.entries, &a.m.entries)
        .map_err(|e| failed(def, e.to_string()))?;
    // sigma = 0: the lowest lambdas of a held structure are the largest 1 / lambda.
    let sigma = 0.0;
    let f0 = pencil.factor(sigma).map_err(|e| {
        failed(
            def,
            format!(
                "K cannot be factored ({e}): the model has a rigid-body mode, which the \
                 sparse route does not take; hold it (a support spring), or use the dense \
                 route (at most {DENSE_LIMIT} coordinates)"
            ),
        )
    })?;
    if f0.smallest_pivot_ratio < SINGULAR_PIVOT {
        return Err(failed(
            def,
            format!(
                "K is singular to working precision (a pivot {} of its diagonal): the model \
                 has a rigid-body mode, which the sparse route does not take; hold it (a \
                 support spring), or use the dense route (at most {DENSE_LIMIT} coordinates)",
                crate::units::format_sig(f0.smallest_pivot_ratio, 2)
            ),
        ));
    }
    if f0.negative > 0 {
        // A model whose every stiffness is positive has no negative eigenvalue: on a
        // member mesh they are round-off (cond K grows as (L/h)^4 for beam elements,
        // (L/h)^2 for the others), not instability.
        let all_positive = a.springs.iter().all(|s| s.value > 0.0);
        let message = if !a.member_elements.is_empty() && all_positive {
            format!(
                "K of the finite-element mesh is not positive definite in double precision \
                 ({} negative pivot{}): its elements are too short for their member (the \
                 condition of K grows as (L/h)^4 for beams); use fewer `elements`, or \
                 `method = exact`, which needs no mesh",
                f0.negative,
                if f0.negative == 1 { "" } else { "s" }
            )
        } else {
            format!(
                "K has {} negative eigenvalue{} (unstable modes), which the sparse route does \
                 not take; use the dense route (at most {DENSE_LIMIT} coordinates)",
                f0.negative,
                if f0.negative == 1 { "" } else { "s" }
            )
        };
        return Err(failed(def, message));
    }
    // The Krylov space grows until `count` pairs converge; its basis costs n per vector.
    let max_dim = (20 * count + 100).min(n);
    let pairs = lanczos::shift_invert(
        n,
        count,
        sigma,
        RITZ_TOL,
        max_dim,
        |x| f0.solve(x),
        |x, y| pencil.m_mul(x, y),
    )
    .map_err(|e| failed(def, e.to_string()))?;

    // lambda as the Rayleigh quotient of the elements' energies (as the dense route), the
    // residual ||K phi - lambda M phi|| / ((||K|| + |lambda| ||M||) ||phi||) with the
    // infinity norms (upper bounds of the 2-norms the dense route uses).
    let (nk, nm) = (pencil.k_norm(), pencil.m_norm());
    let mut lambdas = Vec::with_capacity(count);
    let mut residuals = Vec::with_capacity(count);
    let mut kp = vec![0.0; n];
    let mut mp = vec![0.0; n];
    for (l, phi) in pairs.lambdas.iter().zip(&pairs.vectors) {
        let (v, _, t) = energies(a, phi);
        let q = v / t;
        let lambda = if q.is_finite() && t > 0.0 { q } else { *l };
        pencil.k_mul(phi, &mut kp);
        pencil.m_mul(phi, &mut mp);
        let r: f64 = kp
            .iter()
            .zip(&mp)
            .map(|(k, m)| (k - lambda * m).powi(2))
            .sum::<f64>()
            .sqrt();
        let p: f64 = phi.iter().map(|x| x * x).sum::<f64>().sqrt();
        let den = (nk + lambda.abs() * nm) * p;
        residuals.push(if den > 0.0 { r / den } else { 0.0 });
        lambdas.push(lambda);
    }
    let lambda_max = lambdas.iter().fold(0.0f64, |m, x| m.max(*x));

    // The Sturm count: eigenvalues below sigma_hi, from the inertia of K - sigma_hi M.
    let mut notes = Vec::new();
    let mut sigma_hi = lambda_max * (1.0 + 1e-8) + f64::MIN_POSITIVE;
    let mut below = None;
    for _ in 0..3 {
        match pencil.factor(sigma_hi) {
            Ok(f) => {
                below = Some(f.negative);
                break;
            }
            // A zero pivot at this shift: move it a little and factor again.
            Err(_) => sigma_hi *= 1.0 + 1e-7,
        }
    }
    let route;
    match below {
        Some(b) if b == count => {
            route = format!(
                "lowest {count} mode{} by shift-invert Lanczos (sparse LDL^T, Krylov dimension \
                 {}); Sturm count {b} below {} rad^2/s^2",
                if count == 1 { "" } else { "s" },
                pairs.dim,
                crate::units::format_sig(sigma_hi, 6)
            );
        }
        Some(b) => {
            route = format!(
                "lowest {count} modes by shift-invert Lanczos; Sturm count {b} below {} rad^2/s^2",
                crate::units::format_sig(sigma_hi, 6)
            );
            notes.push(format!(
                "the Sturm count finds {b} modes below {} rad^2/s^2 where {count} were \
                 returned: a mode may be missing",
                crate::units::format_sig(sigma_hi, 6)
            ));
        }
        None => {
            route = format!("lowest {count} modes by shift-invert Lanczos; no Sturm count");
            notes.push(format!(
                "the Sturm check failed: K - sigma M could not be factored near {} rad^2/s^2",
                crate::units::format_sig(sigma_hi, 6)
            ));
        }
    }

    let norm_idx = match &normalization {
        crate::analysis::eigen::modes::Normalization::Coordinate(c) => {
            labels.iter().position(|l| l == c)
        }
        _ => None,
    };
    let mut warnings: Vec<AnalysisWarning> = Vec::new();
    let mut modes = Vec::with_capacity(count);
    for (j, phi) in pairs.vectors.iter().enumerate() {
        let lambda = lambdas[j];
        let mut mass_shape = phi.clone();
        crate::analysis::eigen::modes::sign_rule(&mut mass_shape);
        let shape = normalized_shape(
            &mass_shape,
            &normalization,
            norm_idx,
            j,
            count,
            def,
            &mut warnings,
        );
        let tied_shape = crate::analysis::eigen::modes::eliminated_rows(ctx.assembled, &shape);
        modes.push(Mode {
            omega2: lambda,
            omega: lambda.max(0.0).sqrt(),
            rigid: false,
            growth: None,
            shape,
            mass_shape,
            tied_shape,
            residual: residuals[j],
            zeta: None,
            damped: None,
        });
    }
    let loss_factors = (!a.k_loss.is_zero()).then(|| {
        modes
            .iter()
            .map(|m| {
                let e: f64 = a
                    .k_loss
                    .entries
                    .iter()
                    .map(|&(i, j, v)| v * m.mass_shape[i as usize] * m.mass_shape[j as usize])
                    .sum();
                if m.omega2 > 0.0 {
                    e / m.omega2
                } else {
                    0.0
                }
            })
            .collect()
    });
    let tied = crate::analysis::eigen::modes::tied_names(a);
    let max_residual = residuals.iter().fold(0.0f64, |m, r| m.max(*r));
    let result = ModesResult {
        coordinates: labels,
        tied,
        kinds,
        normalization,
        modes,
        damping: DampingForm::None,
        damped: Vec::new(),
        real_roots: Vec::new(),
        loss_factors,
        condensed: Vec::new(),
        first_order: Vec::new(),
        total_dofs: n,
        max_residual,
        method: None,
        route: Some(match ctx.model.mesh_description() {
            Some(mesh) => format!("{mesh}; {route}"),
            None => route,
        }),
        untrusted: notes,
    };
    ctx.warn_all(warnings);
    let q = crate::analysis::eigen::modes::quantities(&result);
    Ok((result, q))
}
