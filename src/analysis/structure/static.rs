//! `analysis static`: K x = F under the static part of the loads (constants, steps' final
//! values, gravity, a support's constant offset), and the force in every spring.

use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Needs, Solved};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::Takes;
use crate::eval::{AnalysisDef, AnalysisKey};
use crate::model::CoordKind;
use crate::numerics::dense::solve_real;
use crate::units::{format_sig, Dim};
use faer::Side;

#[derive(Clone, Debug)]
pub struct StaticResult {
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub displacement: Vec<f64>,
    /// (element, tension or torque, kind)
    pub forces: Vec<(String, f64, CoordKind)>,
    pub loads_used: Vec<String>,
    pub loads_skipped: Vec<String>,
    pub gravity: Option<f64>,
    pub untrusted: Vec<String>,
}

/// `analysis static`.
pub struct Static;

impl Analysis for Static {
    fn word(&self) -> &'static str {
        "static"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn takes_laws(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[(
            "solver",
            Takes::Words(crate::analysis::sparse_routes::SOLVER_WORDS),
        )]
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        let untrusted = r.untrusted.clone();
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

/// The static part of the loads: constants, steps' final values, gravity, a support's
/// constant offset (through the linear elements' K columns; its share in a force law's
/// deflection is `y`).
pub struct StaticLoads {
    pub f: Vec<f64>,
    /// Each support's static offset.
    pub y: Vec<f64>,
    pub used: Vec<String>,
    pub skipped: Vec<String>,
}

pub fn static_loads(a: &Assembled) -> StaticLoads {
    let n = a.dofs.len();
    let mut f = vec![0.0; n];
    let mut used = Vec::new();
    let mut skipped = Vec::new();
    for l in &a.loads {
        match l.signal.signal.static_value() {
            Some(v) => {
                for (d, c) in &l.on.terms {
                    f[d.index()] += v * c;
                }
                used.push(l.element.clone());
            }
            None => skipped.push(format!("{} ({})", l.element, l.signal.signal.form())),
        }
    }
    let mut y = vec![0.0; a.supports.len()];
    for (i, s) in a.supports.iter().enumerate() {
        if let Some(v) = s.signal.signal.static_value() {
            y[i] = v;
            for (fj, kc) in f.iter_mut().zip(&s.columns.k) {
                *fj += kc * v;
            }
            if v != 0.0 {
                used.push(s.name.clone());
            }
        }
    }
    if let Some(g) = &a.gravity {
        for (fj, gj) in f.iter_mut().zip(g) {
            *fj += gj;
        }
    }
    StaticLoads {
        f,
        y,
        used,
        skipped,
    }
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(StaticResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    let StaticLoads {
        f,
        y,
        used,
        skipped,
    } = static_loads(a);
    if !a.laws.is_empty() {
        return crate::analysis::nonlinear::static_result(ctx, def, f, y, used, skipped);
    }
    // A narrow band (a chain, a beam) is solved by banded Cholesky, O(n b^2) without a dense
    // K (a dense eigen decomposition and LU of a 7,000-DOF chain took 100 s). A K that is not
    // positive definite to 1e-10 of its diagonal (a rigid-body mode, a negative stiffness)
    // goes the dense way, which names the mode or solves the indefinite system.
    // A large model the band does not take (or `solver = sparse`): sparse LDL^T of K from
    // the triplets (`sparse_static`), which names a rigid-body mode as the dense route does.
    let sparse = crate::analysis::sparse_routes::forced(def);
    let banded = if sparse { None } else { banded_solve(&a.k, &f) };
    let (x, resid) = match banded {
        Some(solved) => solved,
        None if sparse || n >= super::sparse_static::STATIC_SPARSE_FROM => {
            super::sparse_static::static_solve(a, def, &f)?
        }
        None => dense_solve(a, def, &f)?,
    };
    let mut untrusted = Vec::new();
    if resid > 1e-8 {
        untrusted.push(format!("static solve residual {}", format_sig(resid, 2)));
    }
    let forces = spring_forces(&a.springs, &x, &y)
        .chain(a.beam_springs.iter().flat_map(|b| {
            // The load each point puts on the beam (K_e u), positive along the point.
            b.point_loads(&x)
                .1
                .into_iter()
                .zip(&b.points)
                .map(|(f, (text, _))| (format!("{}.{text}", b.element), f, CoordKind::Translation))
                .collect::<Vec<_>>()
        }))
        .collect();
    Ok(result(a, x, forces, used, skipped, untrusted))
}

/// Each linear spring's tension k (a . x + s y) (torque between rotations), y the supports'
/// static offsets.
pub fn spring_forces<'a>(
    springs: &'a [crate::model::Link<crate::assembly::Dof>],
    x: &'a [f64],
    y: &'a [f64],
) -> impl Iterator<Item = (String, f64, CoordKind)> + 'a {
    springs.iter().map(move |s| {
        let mut d = s.delta.dot(x);
        if let Some((i, c)) = s.delta.support {
            d += c * y[i];
        }
        (s.element.clone(), s.value * d, s.kind)
    })
}

/// The result of a static solution x with its element forces.
pub fn result(
    a: &Assembled,
    x: Vec<f64>,
    forces: Vec<(String, f64, CoordKind)>,
    used: Vec<String>,
    skipped: Vec<String>,
    untrusted: Vec<String>,
) -> (StaticResult, Quantities) {
    let r = StaticResult {
        coordinates: a.dofs.iter().map(|d| d.name.clone()).collect(),
        kinds: a.dofs.iter().map(|d| d.kind).collect(),
        displacement: x,
        forces,
        loads_used: used,
        loads_skipped: skipped,
        gravity: a.gravity.as_ref().map(|_| a.g),
        untrusted,
    };
    let q = quantities(&r);
    (r, q)
}

/// K x = f by banded Cholesky when K's band (from its triplets) is narrow and K is positive
/// definite; the relative residual comes back too.
fn banded_solve(k: &crate::assembly::Triplets, f: &[f64]) -> Option<(Vec<f64>, f64)> {
    let n = k.n;
    let bw = k.bandwidth();
    if n <= 16 || 4 * bw >= n {
        return None;
    }
    let band = crate::numerics::banded::Band::from_triplets(n, bw, &k.entries)?;
    let factor = band.cholesky_with(1e-10)?;
    let mut x = f.to_vec();
    factor.solve(&mut x);
    let mut kx = vec![0.0; n];
    band.matvec(&x, &mut kx);
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let r: Vec<f64> = kx.iter().zip(f).map(|(a, b)| a - b).collect();
    let (kmax, xmax) = (
        k.entries.iter().fold(0.0f64, |m, e| m.max(e.2.abs())),
        norm(&x),
    );
    let scale = kmax * xmax + norm(f);
    let resid = if scale == 0.0 { 0.0 } else { norm(&r) / scale };
    Some((
        x,
        if resid.is_finite() {
            resid
        } else {
            f64::INFINITY
        },
    ))
}

/// K x = f densely: a singular K is named by its rigid-body mode, any other solved by LU.
fn dense_solve(
    a: &crate::assembly::Assembled,
    def: &AnalysisDef,
    f: &[f64],
) -> Result<(Vec<f64>, f64), AnalysisError> {
    let n = a.dofs.len();
    let k = a.k.to_dense();
    // A singular K has a rigid-body mode: name it rather than return garbage.
    let evd = k
        .self_adjoint_eigen(Side::Lower)
        .map_err(|_| AnalysisError::Failed {
            span: def.span,
            message: "the stiffness eigen-decomposition failed".into(),
        })?;
    let s = evd.S();
    let kmax = (0..n).fold(0.0f64, |m, i| m.max(s[i].abs()));
    // Whether K is singular. With no negative stiffness, x^T K x = sum k_e (a_e . x)^2, so
    // K is singular exactly when the elements' deflection rows leave a motion free: decided
    // from the structure (`stiffness_nullity`), not from the ratio of K's eigenvalues, which
    // is the stiffness ratio (1e12 for a bolt beside a soft spring, a well-posed model that
    // a threshold of 1e-10 refused as unrestrained). The free motion is then the
    // eigenvector of the smallest eigenvalue. With a negative stiffness (a cancellation can
    // make K singular) the threshold on the eigenvalues stays.
    let negative = a.springs.iter().any(|sp| sp.value < 0.0);
    let smallest = (0..n).min_by(|&i, &j| s[i].abs().total_cmp(&s[j].abs()));
    let singular_at = if negative || kmax == 0.0 {
        (0..n).find(|&i| s[i].abs() <= 1e-10 * kmax || kmax == 0.0)
    } else if crate::analysis::eigen::modes::stiffness_nullity(a) > 0 {
        smallest
    } else {
        None
    };
    if let Some(i) = singular_at {
        let u = evd.U();
        let largest = (0..n).fold(0.0f64, |m, r| m.max(u[(r, i)].abs()));
        let parts: Vec<String> = (0..n)
            .filter(|&r| u[(r, i)].abs() > 1e-6 * largest)
            .map(|r| {
                format!(
                    "{} = {}",
                    a.dofs[r].name,
                    format_sig(u[(r, i)] / largest, 4)
                )
            })
            .collect();
        return Err(AnalysisError::SingularStiffness {
            span: def.span,
            mode: format!("nothing holds the motion {}", parts.join(", ")),
            help: "the model is unrestrained (a rigid-body mode), so the flexibility K^-1 does not exist; hold it with a spring to ground".into(),
        });
    }
    Ok(solve_real(&k, f))
}

pub fn quantities(r: &StaticResult) -> Quantities {
    let mut q = Quantities::default();
    let dims: Vec<Dim> = r.kinds.iter().map(|k| k.dim()).collect();
    q.push(
        "displacement",
        Node::labelled_values(&r.coordinates, &r.displacement, &dims),
    );
    let names: Vec<String> = r.forces.iter().map(|f| f.0.clone()).collect();
    let vals: Vec<f64> = r.forces.iter().map(|f| f.1).collect();
    let fd: Vec<Dim> = r
        .forces
        .iter()
        .map(|f| {
            if f.2 == CoordKind::Rotation {
                Dim::new(1, 2, -2, 0)
            } else {
                Dim::FORCE
            }
        })
        .collect();
    q.push("force", Node::labelled_values(&names, &vals, &fd));
    q
}
