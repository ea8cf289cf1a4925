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
use crate::assembly::strain::StrainOperator;
use crate::assembly::{Assembled, DENSE_LIMIT};
use crate::eval::{AnalysisDef, OptionValue, Value};
use crate::numerics::{lanczos, lobpcg, sparse};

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
/// a model of `SPARSE_FROM` coordinates or more, or a member mesh (`method = fem`, which
/// lists a few modes by default) of `MESH_FROM` or more.
pub fn wanted(assembled: &Assembled, def: &AnalysisDef) -> bool {
    let n = assembled.dofs.len();
    let mesh = !assembled.member_elements.is_empty();
    forced(def) || (n >= SPARSE_FROM && read_count(def).is_some()) || (mesh && n >= MESH_FROM)
}

/// From this many coordinates on, a member mesh takes the sparse (LOBPCG) route: the dense
/// solver works on the assembled K, whose rounding (about eps n^4 of the lowest eigenvalue,
/// `Pencil::k_rounding`) already moved the first frequency of a 1,600-coordinate beam by
/// 3e-5 after the strain-form Rayleigh quotient; at 200 it is below 1e-10.
pub const MESH_FROM: usize = 200;

/// Whether the sparse route runs (wanted, and nothing keeps the model off it): the driver
/// then builds no dense system for this analysis.
pub fn takes(assembled: &Assembled, def: &AnalysisDef) -> bool {
    wanted(assembled, def) && blocker(assembled).is_none()
}

/// What keeps the model off the sparse route, if anything.
fn blocker(a: &Assembled) -> Option<String> {
    if let Some(i) = a.m.first_null_diagonal() {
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
    // A mesh has as many modes as it has nodes, most of them the mesh's own: a few by
    // default, as the dense and exact routes list.
    let default = if a.member_elements.is_empty() {
        forced(def).then_some(10.min(n))
    } else {
        Some(crate::analysis::eigen::exact::DEFAULT_COUNT.min(n))
    };
    let Some(count) = read_count(def).or(default) else {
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
    // One factor of K serves the route's choice, Lanczos, and LOBPCG's first try.
    let f0 = pencil.factor(0.0);
    // A member mesh: K in strain form for the residuals (and LOBPCG), and how finely the
    // assembled K resolves eigenvalues; a lumped model's assembled K is exact.
    let mesh =
        (!a.member_elements.is_empty()).then(|| (StrainOperator::new(a), pencil.k_rounding()));
    let found = match &mesh {
        Some((strain, rounding)) if !assembled_k_suffices(&pencil, &f0, *rounding) => {
            mesh_pairs(strain, *rounding, def, &pencil, f0, count)?
        }
        _ => lanczos_pairs(def, &pencil, f0, count)?,
    };
    let k_mul = |x: &[f64], y: &mut [f64]| match &mesh {
        Some((strain, _)) => strain.mul(x, y),
        None => pencil.k_mul(x, y),
    };

    // lambda as the Rayleigh quotient of the elements' energies (as the dense route), the
    // residual ||K phi - lambda M phi|| / ((||K|| + |lambda| ||M||) ||phi||) with K phi in
    // strain form and the infinity norms (upper bounds of the 2-norms the dense route uses).
    let (nk, nm) = (pencil.k_norm(), pencil.m_norm());
    // Each mode on its own: the modes in parallel.
    let pairs: Vec<(f64, f64)> = {
        use rayon::prelude::*;
        found
            .lambdas
            .par_iter()
            .zip(&found.vectors)
            .map(|(l, phi)| {
                let (v, _, t) = energies(a, phi);
                let q = v / t;
                let lambda = if q.is_finite() && t > 0.0 { q } else { *l };
                let mut kp = vec![0.0; n];
                let mut mp = vec![0.0; n];
                k_mul(phi, &mut kp);
                pencil.m_mul(phi, &mut mp);
                let r: f64 = kp
                    .iter()
                    .zip(&mp)
                    .map(|(k, m)| (k - lambda * m).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let p: f64 = phi.iter().map(|x| x * x).sum::<f64>().sqrt();
                let den = (nk + lambda.abs() * nm) * p;
                (lambda, if den > 0.0 { r / den } else { 0.0 })
            })
            .collect()
    };
    let (lambdas, residuals): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
    let lambda_max = lambdas.iter().fold(0.0f64, |m, x| m.max(*x));
    // A rigid-body mode of a mesh (the LOBPCG route takes free structures) is a zero
    // eigenvalue to the round-off of the strains: reported as 0.
    let rigid_below = found.rigid_below;
    let mut notes = Vec::new();
    let rounding = mesh.as_ref().map_or(0.0, |(_, r)| *r);
    // Only rigid-body modes asked for: a count at 0 (where they all are, to round-off)
    // resolves nothing.
    let sturm = if lambda_max <= rigid_below {
        "no Sturm count: every mode asked for is a rigid-body mode".to_string()
    } else {
        sturm_count(&pencil, count, lambda_max, found.next, rounding, &mut notes)
    };
    let route = format!("{}; {sturm}", found.route);

    let norm_idx = match &normalization {
        crate::analysis::eigen::modes::Normalization::Coordinate(c) => {
            labels.iter().position(|l| l == c)
        }
        _ => None,
    };
    let mut warnings: Vec<AnalysisWarning> = Vec::new();
    let mut modes = Vec::with_capacity(count);
    for (j, phi) in found.vectors.iter().enumerate() {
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
        let rigid = lambda <= rigid_below;
        modes.push(Mode {
            omega2: if rigid { 0.0 } else { lambda },
            omega: if rigid { 0.0 } else { lambda.max(0.0).sqrt() },
            rigid,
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
    // Rigid-body modes (a free mesh) are named as the dense route names them.
    ctx.modes_warnings(def, &result);
    let q = crate::analysis::eigen::modes::quantities(&result);
    Ok((result, q))
}

/// The pairs one route found, before the common Rayleigh quotients and the Sturm count.
struct Found {
    lambdas: Vec<f64>,
    vectors: Vec<Vec<f64>>,
    /// What found them, for the report's route line.
    route: String,
    /// An upper bound of eigenvalue count + 1 (a Ritz value), when the route gives one.
    next: Option<f64>,
    /// A lambda at or below this is a rigid-body mode.
    rigid_below: f64,
}

/// A member mesh goes to shift-invert Lanczos on the assembled K when that K resolves its
/// lowest eigenvalue to `ASSEMBLED_K_RESOLVES` of it (`Pencil::k_rounding`, a bound well
/// above the actual rounding): Lanczos then converges in few steps however clustered the
/// spectrum (the lowest 10 modes of 100 equal spans lie within 2 %, where LOBPCG needs 20
/// iterations), and the strain-form Rayleigh quotient of its vectors is exact. The first
/// eigenvalue is estimated by three steps of inverse iteration on the factor (an upper
/// bound). A finer mesh, or a factor that is not definite, takes LOBPCG.
const ASSEMBLED_K_RESOLVES: f64 = 1e-3;

fn assembled_k_suffices(
    pencil: &sparse::Pencil,
    f0: &Result<sparse::Factor<'_>, sparse::SparseError>,
    rounding: f64,
) -> bool {
    let Ok(f0) = f0 else {
        return false;
    };
    if f0.negative > 0 || f0.smallest_pivot_ratio < SINGULAR_PIVOT {
        return false;
    }
    let n = pencil.n;
    let mut x = vec![1.0; n];
    let mut mx = vec![0.0; n];
    let mut kx = vec![0.0; n];
    let mut estimate = f64::INFINITY;
    for _ in 0..3 {
        pencil.m_mul(&x, &mut mx);
        f0.solve(&mut mx);
        std::mem::swap(&mut x, &mut mx);
        pencil.k_mul(&x, &mut kx);
        pencil.m_mul(&x, &mut mx);
        let (num, den): (f64, f64) = x
            .iter()
            .zip(kx.iter().zip(&mx))
            .fold((0.0, 0.0), |(a, b), (xi, (ki, mi))| {
                (a + xi * ki, b + xi * mi)
            });
        if den.is_nan() || den <= 0.0 || !num.is_finite() {
            return false;
        }
        estimate = num / den;
    }
    estimate > 0.0 && rounding <= ASSEMBLED_K_RESOLVES * estimate
}

/// Shift-invert Lanczos at sigma = 0 on the LDL^T of K: the route of lumped models, whose
/// assembled K is as exact as its entries. A held structure only.
/// `f0` is the factor of K (sigma = 0: the lowest lambdas of a held structure are the
/// largest 1 / lambda).
fn lanczos_pairs(
    def: &AnalysisDef,
    pencil: &sparse::Pencil,
    f0: Result<sparse::Factor<'_>, sparse::SparseError>,
    count: usize,
) -> Result<Found, AnalysisError> {
    let n = pencil.n;
    let sigma = 0.0;
    let f0 = f0.map_err(|e| {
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
        return Err(failed(
            def,
            format!(
                "K has {} negative eigenvalue{} (unstable modes), which the sparse route does \
                 not take; use the dense route (at most {DENSE_LIMIT} coordinates)",
                f0.negative,
                if f0.negative == 1 { "" } else { "s" }
            ),
        ));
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
    Ok(Found {
        lambdas: pairs.lambdas,
        vectors: pairs.vectors,
        route: format!(
            "lowest {count} mode{} by shift-invert Lanczos (sparse LDL^T, Krylov dimension {})",
            if count == 1 { "" } else { "s" },
            pairs.dim
        ),
        next: None,
        rigid_below: f64::NEG_INFINITY,
    })
}

/// LOBPCG tolerance on the relative residual of each pair in the preconditioner's norm
/// (`lobpcg::Settings::tol`): the eigenvalue is then converged to about its square.
const MESH_TOL: f64 = 1e-7;
/// Vectors carried beside the `count` wanted: they speed the last ones and bound the next
/// eigenvalue for the Sturm count.
const MESH_GUARD: usize = 3;
const MESH_MAX_ITER: usize = 400;

/// A member mesh: LOBPCG with K applied in strain form (`assembly::strain`) and the
/// sparse LDL^T of the assembled K - sigma M only as its preconditioner, since the
/// assembled K of a fine mesh is not accurate enough to invert (see `numerics::lobpcg`).
/// sigma = 0 (the factor `f0`) when that factor is positive definite and not near
/// singular; otherwise sigma = -tau, tau from a millionth of the rounding of K upwards,
/// which also admits free structures (their rigid-body modes come out as zero eigenvalues).
fn mesh_pairs<'p>(
    strain: &StrainOperator,
    rounding: f64,
    def: &AnalysisDef,
    pencil: &'p sparse::Pencil,
    f0: Result<sparse::Factor<'p>, sparse::SparseError>,
    count: usize,
) -> Result<Found, AnalysisError> {
    let n = pencil.n;
    // The smallest shift that makes the factor definite preconditions the lowest modes
    // best (those below tau converge as lambda / tau): from 0, then up from a millionth of
    // the rounding bound, which overstates the actual rounding by orders of magnitude.
    let usable = |f: &sparse::Factor<'_>| f.negative == 0 && f.smallest_pivot_ratio >= 1e-14;
    let mut factor = f0.ok().filter(usable);
    let mut tau = 0.0;
    for k in 1..10 {
        if factor.is_some() {
            break;
        }
        tau = rounding.max(f64::MIN_POSITIVE) * 10f64.powi(k - 7);
        factor = pencil.factor(-tau).ok().filter(usable);
    }
    let Some(factor) = factor else {
        return Err(failed(
            def,
            "no shift of K + tau M up to 100 times its rounding is positive definite, so \
             the mesh has no preconditioner; K has negative stiffness (a negative spring?)"
                .into(),
        ));
    };
    // A singular K (a free structure, a mechanism) needed a shift: its near-null space is
    // found first and deflated. Left in the block, T's weight 1/tau on those directions
    // would swamp the residuals of the elastic pairs with round-off (a free beam of 300
    // elements stalled there and broke down).
    let deflation = if tau > 0.0 {
        let mut width = (count + MESH_GUARD + 3).max(6);
        loop {
            let d = lobpcg::near_null_space(
                n,
                width,
                1e-6 * tau,
                lobpcg::columns(|x, y| strain.mul(x, y)),
                lobpcg::columns(|x, y| pencil.m_mul(x, y)),
                |b| factor.solve_block(b),
            )
            .map_err(|e| failed(def, e.to_string()))?;
            if d.cols() < width || width >= n {
                break Some(d);
            }
            width = (2 * width).min(n);
        }
    } else {
        None
    };
    let rigid = deflation.as_ref().map_or(0, |d| d.cols());
    let settings = lobpcg::Settings {
        count: count.saturating_sub(rigid).max(1),
        guard: MESH_GUARD,
        tol: MESH_TOL,
        max_iter: MESH_MAX_ITER,
    };
    let pairs = lobpcg::smallest(
        n,
        settings,
        deflation.as_ref(),
        lobpcg::columns(|x, y| strain.mul(x, y)),
        lobpcg::columns(|x, y| pencil.m_mul(x, y)),
        |b| factor.solve_block(b),
    )
    .map_err(|e| failed(def, e.to_string()))?;
    let iterations = pairs.iterations;
    // The deflated pairs first (their lambdas are about 0), then the iteration's, `count`
    // in all; the bound on the next eigenvalue is the guard's, or the iteration's first
    // pair when the deflated ones were all that was asked.
    let mut lambdas: Vec<f64> = Vec::with_capacity(count);
    let mut vectors: Vec<Vec<f64>> = Vec::with_capacity(count);
    if let Some(d) = &deflation {
        for j in 0..rigid.min(count) {
            lambdas.push(d.lambdas[j]);
            vectors.push(d.v.col_as_slice(j).to_vec());
        }
    }
    let from_iteration = count - lambdas.len();
    let next = if rigid > count {
        None
    } else if from_iteration == 0 {
        pairs.lambdas.first().map(|l| (*l, 0.0))
    } else {
        pairs.next
    };
    lambdas.extend(pairs.lambdas.iter().take(from_iteration));
    vectors.extend(pairs.vectors.into_iter().take(from_iteration));
    let top = lambdas
        .iter()
        .chain(next.iter().map(|(l, _)| l))
        .fold(0.0f64, |m, l| m.max(l.abs()));
    let preconditioner = if tau == 0.0 {
        "the sparse LDL^T of K".to_string()
    } else {
        format!(
            "the sparse LDL^T of K + {} M",
            crate::units::format_sig(tau, 2)
        )
    };
    let deflated = if rigid > 0 {
        format!(
            "; {rigid} near-null direction{} of K found first and deflated",
            if rigid == 1 { "" } else { "s" }
        )
    } else {
        String::new()
    };
    Ok(Found {
        lambdas,
        vectors,
        route: format!(
            "lowest {count} mode{} by LOBPCG (K applied element by element in strain form, \
             {preconditioner} as preconditioner{deflated}; {iterations} iterations)",
            if count == 1 { "" } else { "s" },
        ),
        next: next.filter(|(_, r)| *r <= 1e-3).map(|(lambda, _)| lambda),
        // Every deflated pair is rigid (its lambda is below a millionth of the shift).
        rigid_below: if rigid > 0 {
            (1e-10 * top).max(1e-6 * tau)
        } else {
            1e-10 * top
        },
    })
}

/// The Sturm count: the eigenvalues below sigma_hi, from the inertia of K - sigma_hi M,
/// must be `count`, or a mode below the last returned was missed (a note: untrusted).
/// Given the next eigenvalue's bound, sigma_hi is midway to it; the count is then made only
/// if the assembled K resolves eigenvalues (`rounding`, `Pencil::k_rounding`) to a tenth of
/// that half gap, and otherwise the route says why there is none. Without a bound, sigma_hi
/// is just above the last eigenvalue.
fn sturm_count(
    pencil: &sparse::Pencil,
    count: usize,
    lambda_max: f64,
    next: Option<f64>,
    rounding: f64,
    notes: &mut Vec<String>,
) -> String {
    let mut sigma_hi = lambda_max * (1.0 + 1e-8) + f64::MIN_POSITIVE;
    if let Some(next) = next.filter(|x| *x > lambda_max * (1.0 + 1e-6)) {
        let half = 0.5 * (next - lambda_max);
        if rounding > 0.1 * half {
            return format!(
                "no Sturm count: the assembled K resolves eigenvalues only to about {} \
                 rad^2/s^2 at this mesh, more than a tenth of the gap above mode {count}",
                crate::units::format_sig(rounding, 2)
            );
        }
        sigma_hi = lambda_max + half;
    }
    let sigma_text = crate::units::format_sig(sigma_hi, 6);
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
    match below {
        Some(b) if b == count => format!("Sturm count {b} below {sigma_text} rad^2/s^2"),
        Some(b) => {
            notes.push(format!(
                "the Sturm count finds {b} modes below {sigma_text} rad^2/s^2 where {count} \
                 were returned: a mode may be missing"
            ));
            format!("Sturm count {b} below {sigma_text} rad^2/s^2")
        }
        None => {
            notes.push(format!(
                "the Sturm check failed: K - sigma M could not be factored near {sigma_text} \
                 rad^2/s^2"
            ));
            "no Sturm count".into()
        }
    }
}
