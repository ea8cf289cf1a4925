//! `analysis modes`: natural frequencies and mode shapes of K phi = w^2 M phi, the sign and
//! normalization rules of the language reference, and the damping of each mode
//! (proportional: zeta_i = phi_i^T C phi_i / (2 w_i); otherwise from the state-space
//! eigenvalues s = -zeta w +- i w sqrt(1 - zeta^2)).

use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::options::{Flag, Words};
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION, NAME};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::{Assembled, Dynamic};
use crate::eval::Takes;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, Value, ZetaSpec};
use crate::model::CoordKind;
use crate::numerics::dense::{generalized_symmetric, residuals, state_space_eigenvalues};
use crate::units::Dim;
use faer::{Mat, Side};

/// An eigenvalue of the unit-stiffness matrix S (see `rigid_body_count`) at or below this
/// fraction of its largest counts as zero. S has entries of order 1, so its computed
/// eigenvalues carry an absolute error of about n eps (about 1e-12 for the 6,000
/// coordinates of the dense limit), while the smallest nonzero one of a real structure is
/// far above: (pi/N)^2/4 = 7e-8 for a free chain of N = 6,000, (d/L)^2 for two springs d
/// apart on a bar of length L. So lines of action dependent to within about 3e-6
/// (sqrt(1e-11)) count as dependent.
const STRUCTURE_TOL: f64 = 1e-11;
/// A structural rigid-body candidate of a member mesh whose strain-form w^2 is above this
/// fraction of the first elastic one's is elastic (see `run_dense`).
const MESH_RIGID_RATIO: f64 = 1e-6;
/// Eigen-residuals above this make the result untrusted.
pub const RESIDUAL_LIMIT: f64 = 1e-8;

#[derive(Clone, Debug, PartialEq)]
pub enum Normalization {
    Mass,
    Max,
    Coordinate(String),
}

impl Normalization {
    pub fn describe(&self) -> String {
        match self {
            Normalization::Mass => "mass-normalized (phi^T M phi = 1, SI units)".into(),
            Normalization::Max => "largest component 1".into(),
            Normalization::Coordinate(c) => format!("{c} = 1"),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// w^2 in rad^2/s^2 (negative for an unstable mode).
    pub omega2: f64,
    /// w in rad/s; 0 for a rigid-body mode and for an unstable one.
    pub omega: f64,
    pub rigid: bool,
    /// Growth rate sqrt(-w^2) of an unstable mode, 1/s.
    pub growth: Option<f64>,
    /// Shape in the requested normalization, one entry per coordinate.
    pub shape: Vec<f64>,
    /// Mass-normalized shape (sign rule applied).
    pub mass_shape: Vec<f64>,
    /// The shape on the coordinates a tie or `constrain` eliminated (`ModesResult::tied`),
    /// from the kept ones through q_full = T q, in the same normalization.
    pub tied_shape: Vec<f64>,
    pub residual: f64,
    pub zeta: Option<f64>,
    pub damped: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DampedMode {
    pub omega_n: f64,
    pub zeta: f64,
    pub omega_d: f64,
    pub decay: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum DampingForm {
    None,
    /// Damping that the undamped modes diagonalize; the string says where it came from.
    Proportional(String),
    /// Non-proportional: from the state-space eigenvalues.
    General,
}

#[derive(Clone, Debug)]
pub struct ModesResult {
    pub coordinates: Vec<String>,
    /// Coordinates eliminated by a tie or `constrain`, shown after the others.
    pub tied: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub normalization: Normalization,
    pub modes: Vec<Mode>,
    pub damping: DampingForm,
    pub damped: Vec<DampedMode>,
    /// Real (non-oscillating) roots of the state-space problem, 1/s.
    pub real_roots: Vec<f64>,
    pub loss_factors: Option<Vec<f64>>,
    pub condensed: Vec<String>,
    pub first_order: Vec<String>,
    pub total_dofs: usize,
    pub max_residual: f64,
    /// A classical method asked for with `method = ...`, beside the exact solution.
    pub method: Option<crate::analysis::eigen::methods::MethodReport>,
    /// How the modes were found, when not by the dense solver of every mode.
    pub route: Option<String>,
    /// Why the result cannot be trusted (beside a large residual), if it cannot.
    pub untrusted: Vec<String>,
}

/// The undamped eigen-solution of the dynamic system, shared by the analyses that need
/// modes (modal damping in `harmonic`).
pub struct Eigen {
    /// Positions (in the dynamic system) of the inertial coordinates the modes live on.
    pub inertial: Vec<usize>,
    pub lambdas: Vec<f64>,
    /// Mass-normalized shapes on the inertial coordinates, columns.
    pub phi: Mat<f64>,
    pub residuals: Vec<f64>,
    /// Shapes recovered on every coordinate of the dynamic system (first-order ones
    /// condensed statically for the undamped problem).
    pub phi_full: Mat<f64>,
    /// Whether the first-order coordinates were condensed statically (their stiffness
    /// block solved); when it is singular they are held at 0 for the undamped problem.
    pub first_order_condensed: bool,
}

pub fn undamped(dynamic: &Dynamic) -> Result<Eigen, String> {
    let n = dynamic.n();
    let inertial: Vec<usize> = (0..n)
        .filter(|i| !dynamic.first_order.contains(i))
        .collect();
    let fo = &dynamic.first_order;
    let na = inertial.len();
    let sub = |x: &Mat<f64>, r: &[usize], c: &[usize]| {
        Mat::<f64>::from_fn(r.len(), c.len(), |i, j| x[(r[i], c[j])])
    };
    let m = sub(&dynamic.m, &inertial, &inertial);
    let mut k = sub(&dynamic.k, &inertial, &inertial);
    // For the conservative problem a damper-held massless coordinate is held by springs
    // alone: condense it statically (K_aa - K_ab K_bb^-1 K_ba).
    let mut back = Mat::<f64>::zeros(fo.len(), na);
    let mut first_order_condensed = false;
    if !fo.is_empty() {
        let kab = sub(&dynamic.k, &inertial, fo);
        let kbb = sub(&dynamic.k, fo, fo);
        let kba = sub(&dynamic.k, fo, &inertial);
        let lu = kbb.full_piv_lu();
        let x = faer::linalg::solvers::Solve::solve(&lu, kba.as_ref());
        if x.norm_max().is_finite() {
            k = &k - &kab * &x;
            back = -x;
            first_order_condensed = true;
        }
    }
    let (lambdas, phi) = generalized_symmetric(&k, &m)
        .map_err(|_| "a combination of coordinates carries no inertia".to_string())?;
    let res = residuals(&k, &m, &lambdas, &phi);
    let mut phi_full = Mat::<f64>::zeros(n, na);
    for (p, &i) in inertial.iter().enumerate() {
        for j in 0..na {
            phi_full[(i, j)] = phi[(p, j)];
        }
    }
    if !fo.is_empty() {
        let b = &back * &phi;
        for (p, &i) in fo.iter().enumerate() {
            for j in 0..na {
                phi_full[(i, j)] = b[(p, j)];
            }
        }
    }
    Ok(Eigen {
        inertial,
        lambdas,
        phi,
        residuals: res,
        phi_full,
        first_order_condensed,
    })
}

/// The number of rigid-body modes of the model, from its structure alone.
///
/// K = sum_e k_e a_e a_e^T over the springs (gravity stiffnesses are springs too) and
/// sum_ij K_ij a_i a_j^T over each beam spring, whose K_e (the inverse of a flexibility
/// matrix) is positive definite. With positive stiffnesses, x^T K x = sum_e k_e (a_e . x)^2,
/// so null(K) = {x : a_e . x = 0 for every row a_e}: the nullity of the stacked deflection
/// rows, which does not depend on how stiff each element is. A 1e12 N/m bolt beside a
/// 1 N/m spring gives the same count as two equal springs, where a threshold on w (which
/// the bolt's w sets the scale of) calls the soft mode rigid.
///
/// The rows are those of the reduced coordinates, before condensation. The eigen-solver sees
/// the Schur complement K_aa - K_ab K_bb^-1 K_ba of the condensed coordinates b (Guyan, and
/// the damper-held massless ones for the undamped problem), and for a symmetric K with
/// K_bb nonsingular, rank K = rank K_bb + rank(Schur complement) (Guttman's rank
/// additivity), so both have the same nullity. K_bb nonsingular is the precondition of the
/// condensation: the assembly refuses an unheld massless coordinate, and `undamped` holds
/// the first-order coordinates at 0 when their block cannot be solved; their columns are
/// then left out here, as the solver leaves them out.
///
/// Negative stiffnesses break x^T K x = sum of squares: the rows' null space is still in
/// null(K), so the count is a lower bound, and a null vector made by a cancellation of
/// values (+k and -k on one coordinate) is reported as computed.
pub fn rigid_body_count(assembled: &Assembled, dynamic: &Dynamic, eig: &Eigen) -> usize {
    let nred = assembled.dofs.len();
    // Columns: reduced coordinates, less first-order ones held at 0 by the solver.
    let mut col: Vec<Option<usize>> = (0..nred).map(Some).collect();
    if !eig.first_order_condensed {
        for &p in &dynamic.first_order {
            col[dynamic.keep[p].index()] = None;
        }
    }
    let mut n = 0;
    for c in col.iter_mut().flatten() {
        *c = n;
        n += 1;
    }
    row_nullity(assembled, &col, n)
}

/// The nullity of K on all the reduced coordinates, from the structure alone (as
/// `rigid_body_count`: the nullity of the elastic elements' deflection rows). With no
/// negative stiffness it is exactly the nullity of K, however far apart the stiffnesses
/// are; with one it is a lower bound.
pub fn stiffness_nullity(assembled: &Assembled) -> usize {
    let n = assembled.dofs.len();
    let col: Vec<Option<usize>> = (0..n).map(Some).collect();
    row_nullity(assembled, &col, n)
}

/// The nullity of the stacked deflection rows on the columns `col` (a reduced coordinate's
/// column, or `None` for one left out), `n` of them.
fn row_nullity(assembled: &Assembled, col: &[Option<usize>], n: usize) -> usize {
    if n == 0 {
        return 0;
    }
    let mut rows: Vec<Vec<(usize, f64)>> = Vec::new();
    let mut push = |terms: &[(crate::assembly::Dof, f64)]| {
        let r: Vec<(usize, f64)> = terms
            .iter()
            .filter_map(|(d, a)| col[d.index()].map(|j| (j, *a)))
            .filter(|(_, a)| *a != 0.0 && a.is_finite())
            .collect();
        if !r.is_empty() {
            rows.push(r);
        }
    };
    for s in &assembled.springs {
        // A spring of zero stiffness adds nothing to K (the model warns about it).
        if s.value != 0.0 && s.value.is_finite() {
            push(&s.delta.terms);
        }
    }
    for b in &assembled.beam_springs {
        if b.stiffness.iter().any(|x| *x != 0.0) {
            for (_, p) in &b.points {
                push(&p.terms);
            }
        }
    }
    // A member's element: its strains, whose null space is exactly its rigid motion
    // (u2 - u1; a beam's a = theta2 - theta1 and s = (theta1 + theta2)/2 - (w2 - w1)/l).
    for e in &assembled.member_elements {
        let d = &e.dofs;
        if d.len() == 2 {
            push(&d[1].add_scaled(&d[0], -1.0).terms);
        } else {
            push(&d[3].add_scaled(&d[1], -1.0).terms);
            let s = d[1]
                .scaled(0.5)
                .add_scaled(&d[3], 0.5)
                .add_scaled(&d[2], -1.0 / e.length)
                .add_scaled(&d[0], 1.0 / e.length);
            push(&s.terms);
        }
    }
    // Scale: each column to a largest entry of 1 (a coordinate's unit, m or rad, and a
    // lever arm's size do not change the rank), then each row likewise, so S = sum r r^T
    // has entries of order 1 and its eigenvalues are comparable with one tolerance. (The
    // largest entry rather than the 2-norm: its square cannot underflow.)
    let mut cmax = vec![0.0f64; n];
    for r in &rows {
        for &(j, a) in r {
            cmax[j] = cmax[j].max(a.abs());
        }
    }
    for r in rows.iter_mut() {
        for (j, a) in r.iter_mut() {
            *a /= cmax[*j];
        }
        // (A row whose entries all underflowed against their columns' largest is a zero
        // row, and stays one.)
        let rmax = r.iter().fold(0.0f64, |m, (_, a)| m.max(a.abs()));
        if rmax > 0.0 {
            for (_, a) in r.iter_mut() {
                *a /= rmax;
            }
        }
    }
    let tridiagonal = rows.iter().all(|r| {
        r.iter()
            .all(|(i, _)| r.iter().all(|(j, _)| i.abs_diff(*j) <= 1))
    });
    let mu = if tridiagonal {
        // A chain: S is tridiagonal; its eigenvalues alone cost O(n^2), not O(n^3).
        let mut diag = vec![0.0f64; n];
        let mut sub = vec![0.0f64; n];
        for r in &rows {
            for &(i, a) in r {
                for &(j, b) in r {
                    if i == j {
                        diag[i] += a * b;
                    } else if i == j + 1 {
                        sub[j] += a * b;
                    }
                }
            }
        }
        tridiagonal_eigenvalues(&diag, &sub)
    } else {
        let mut s = Mat::<f64>::zeros(n, n);
        for r in &rows {
            for &(i, a) in r {
                for &(j, b) in r {
                    s[(i, j)] += a * b;
                }
            }
        }
        s.self_adjoint_eigenvalues(Side::Lower).ok()
    };
    let Some(mu) = mu else {
        // The eigenvalue solver failed (it does not on a finite symmetric matrix): count
        // nothing as rigid, so every mode is reported as computed.
        return 0;
    };
    let largest = mu.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    mu.iter()
        .filter(|x| x.abs() <= STRUCTURE_TOL * largest || largest == 0.0)
        .count()
}

/// The eigenvalues of the symmetric tridiagonal matrix with diagonal `diag` and
/// subdiagonal `sub` (sub[i] = A(i + 1, i); the last entry unused), without eigenvectors.
fn tridiagonal_eigenvalues(diag: &[f64], sub: &[f64]) -> Option<Vec<f64>> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd;
    let n = diag.len();
    let par = faer::get_global_parallelism();
    let d = faer::Col::<f64>::from_fn(n, |i| diag[i]);
    let e = faer::Col::<f64>::from_fn(n, |i| if i + 1 < n { sub[i] } else { 0.0 });
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut buf = MemBuffer::new(evd::self_adjoint_evd_scratch::<f64>(
        n,
        evd::ComputeEigenvectors::No,
        par,
        Default::default(),
    ));
    evd::tridiagonal_self_adjoint_evd(
        d.as_diagonal(),
        e.as_diagonal(),
        s.as_mut(),
        None,
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .ok()?;
    let sc = s.column_vector();
    Some((0..n).map(|i| sc[i]).collect())
}

/// The modal damping matrix C = M Phi diag(2 zeta_i w_i) Phi^T M on the inertial
/// coordinates of the dynamic system (zero rows for first-order ones).
pub fn modal_damping_matrix(dynamic: &Dynamic, eig: &Eigen, zetas: &[f64]) -> Mat<f64> {
    let n = dynamic.n();
    let na = eig.inertial.len();
    let m = Mat::<f64>::from_fn(na, na, |i, j| dynamic.m[(eig.inertial[i], eig.inertial[j])]);
    let mphi = &m * &eig.phi;
    let d = Mat::<f64>::from_fn(na, na, |i, j| {
        if i == j {
            2.0 * zetas.get(i).copied().unwrap_or(0.0) * eig.lambdas[i].max(0.0).sqrt()
        } else {
            0.0
        }
    });
    let ca = &mphi * &d * mphi.transpose();
    let mut c = Mat::<f64>::zeros(n, n);
    for i in 0..na {
        for j in 0..na {
            c[(eig.inertial[i], eig.inertial[j])] = ca[(i, j)];
        }
    }
    c
}

/// zeta per mode from a `damping { zeta }` statement.
pub fn modal_zetas(spec: &ZetaSpec, count: usize) -> Result<Vec<f64>, usize> {
    match spec {
        ZetaSpec::All(z) => Ok(vec![*z; count]),
        ZetaSpec::PerMode(zs) if zs.len() == count => Ok(zs.clone()),
        ZetaSpec::PerMode(zs) => Err(zs.len()),
    }
}

/// The sign rule: the largest-magnitude component of the mass-normalized shape is positive
/// (on a tie, within rounding, the first of them).
pub(crate) fn sign_rule(v: &mut [f64]) {
    let max = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if let Some(x) = v.iter().find(|x| x.abs() >= max * (1.0 - 1e-9)) {
        if *x < 0.0 {
            for y in v.iter_mut() {
                *y = -*y;
            }
        }
    }
}

/// A shape on the dynamic coordinates carried to the reduced coordinates (before
/// condensation): x_reduced = G x_kept.
fn reduced_shape(assembled: &Assembled, dynamic: &Dynamic, shape: &[f64]) -> Vec<f64> {
    let nred = assembled.dofs.len();
    let mut xr = vec![0.0; nred];
    if dynamic.condensed.is_empty() {
        for (d, v) in dynamic.keep.iter().zip(shape) {
            xr[d.index()] = *v;
        }
    } else {
        for (i, x) in xr.iter_mut().enumerate() {
            *x = (0..shape.len())
                .map(|j| dynamic.recover[(i, j)] * shape[j])
                .sum();
        }
    }
    xr
}

/// w^2 of each mode as the Rayleigh quotient of its shape, from the elements' energies:
/// w^2 = sum_e k_e (a_e . x)^2 / sum_s m_s (b_s . x)^2 on the reduced coordinates (beam
/// springs: sum_ij K_ij u_i u_j), x the shape recovered through the condensation (where
/// the quotient of the condensed problem equals the full one, the condensed coordinates
/// carrying no inertia).
///
/// The dense solver's w^2 carries an absolute error of about eps times the largest w^2
/// (Weyl's theorem for a backward-stable solver; Golub & Van Loan, Matrix Computations,
/// sec. 8.1), so next to a 1e12 N/m bolt a 1 N/m spring's w^2 = 0.5 is off by ~1e-4. Its
/// shape is accurate to about eps times the largest w^2 over the gap to the next mode
/// (here the bolt's mode, so to about eps), and the Rayleigh quotient's error is second
/// order in the shape's, |rho - lambda| <= |r|^2 / gap (Parlett, The Symmetric Eigenvalue
/// Problem, the Rayleigh quotient bounds); the energies never add a soft element's stamp to
/// a stiff one's, as K_ii = 1e12 + 1 does. So the quotient is as accurate as the solver's
/// value for every mode, and far more accurate for a soft mode beside stiff ones (measured:
/// to 2e-16 at stiffness ratios up to 1e16). Where it is not finite (an overflow on the
/// way), the solver's value is kept.
///
/// Each w^2 comes with its scale, the same quotient of the energies' magnitudes
/// (sum |k| (a . phi)^2 / ...): below the smallest normal double (2.2e-308) every element's
/// energy has underflowed, and w^2 = 0 is then no result, where a scale above it with
/// w^2 = 0 is a true cancellation (+k and -k on one coordinate).
fn energy_lambdas(assembled: &Assembled, dynamic: &Dynamic, eig: &Eigen) -> Vec<(f64, f64)> {
    let n = dynamic.n();
    (0..eig.lambdas.len())
        .map(|j| {
            let shape: Vec<f64> = (0..n).map(|i| eig.phi_full[(i, j)]).collect();
            let x = reduced_shape(assembled, dynamic, &shape);
            let (v, size, t) = energies(assembled, &x);
            let (q, scale) = (v / t, size / t);
            if q.is_finite() && scale.is_finite() && t > 0.0 {
                (q, scale)
            } else {
                (eig.lambdas[j], eig.lambdas[j].abs())
            }
        })
        .collect()
}

/// The elements' energies of a shape x on the reduced coordinates: sum_e k_e (a_e . x)^2
/// (beam springs: sum_ij K_ij u_i u_j), the same sum of magnitudes, and
/// sum_s m_s (b_s . x)^2 (see `energy_lambdas`).
pub(crate) fn energies(assembled: &Assembled, x: &[f64]) -> (f64, f64, f64) {
    let (mut v, mut size) = (0.0, 0.0);
    for s in &assembled.springs {
        let d = s.delta.dot(x);
        v += s.value * d * d;
        size += (s.value * d * d).abs();
    }
    for b in &assembled.beam_springs {
        let np = b.points.len();
        let u: Vec<f64> = b.points.iter().map(|(_, a)| a.dot(x)).collect();
        for i in 0..np {
            for k in 0..np {
                let e = b.stiffness[i * np + k] * u[i] * u[k];
                v += e;
                size += e.abs();
            }
        }
    }
    let mut t: f64 = assembled
        .inertias
        .iter()
        .map(|s| {
            let d = s.lin.dot(x);
            s.value * d * d
        })
        .sum();
    // Members: 2 U in strain form (exact zero on rigid motion), and x^T M_e x.
    for e in &assembled.member_elements {
        let mut u = [0.0; 4];
        for (i, d) in e.dofs.iter().enumerate() {
            u[i] = d.dot(x);
        }
        let w = 2.0 * crate::numerics::members::strain_energy(&e.uniform, e.length, &u);
        v += w;
        size += w.abs();
        let nd = e.dofs.len();
        for i in 0..nd {
            for k in 0..nd {
                t += e.mass[i * nd + k] * u[i] * u[k];
            }
        }
    }
    (v, size, t)
}

/// A shape on the dynamic coordinates carried to the coordinates the constraints
/// eliminated: x_reduced = G x_kept, then each eliminated row of T (in `eliminated_ids`
/// order).
fn tied_rows(ctx: &Context, dynamic: &crate::assembly::Dynamic, shape: &[f64]) -> Vec<f64> {
    if ctx.assembled.transformation.is_none() {
        return Vec::new();
    }
    eliminated_rows(ctx.assembled, &reduced_shape(ctx.assembled, dynamic, shape))
}

/// A shape on the reduced coordinates carried to the coordinates the constraints
/// eliminated (each eliminated row of T, in `eliminated_ids` order).
pub(super) fn eliminated_rows(a: &Assembled, xr: &[f64]) -> Vec<f64> {
    let Some(t) = &a.transformation else {
        return Vec::new();
    };
    t.eliminated_ids
        .iter()
        .map(|&i| t.rows[i].iter().map(|(d, k)| k * xr[d.index()]).sum())
        .collect()
}

/// The names of the coordinates the constraints eliminated, in `eliminated_ids` order.
pub(super) fn tied_names(a: &Assembled) -> Vec<String> {
    a.transformation
        .as_ref()
        .map(|t| {
            t.eliminated_ids
                .iter()
                .map(|&i| t.full[i].clone())
                .collect()
        })
        .unwrap_or_default()
}

/// Reads `normalize`: `mass` (the default), `max`, or a coordinate of the modes.
pub(crate) fn read_normalization(
    def: &AnalysisDef,
    labels: &[String],
    kinds: &[CoordKind],
) -> Result<Normalization, AnalysisError> {
    let mut normalization = Normalization::Mass;
    // `normalize = AB.x` names a coordinate with a dot in it.
    let as_word;
    let opt = match def.option("normalize") {
        Some(OptionValue::Port(p)) => {
            as_word = OptionValue::Word(crate::syntax::Ident {
                text: p.text(),
                span: p.span,
            });
            Some(&as_word)
        }
        other => other,
    };
    if let Some(opt) = opt {
        match opt {
            OptionValue::Word(w) if w.text == "mass" => normalization = Normalization::Mass,
            OptionValue::Word(w) if w.text == "max" => {
                let has_t = kinds.contains(&CoordKind::Translation);
                let has_r = kinds.contains(&CoordKind::Rotation);
                if has_t && has_r {
                    let t = labels
                        .iter()
                        .zip(kinds)
                        .find(|(_, k)| **k == CoordKind::Translation)
                        .map(|(l, _)| l.clone())
                        .unwrap_or_default();
                    return Err(AnalysisError::Option {
                        span: w.span,
                        message: "`normalize = max` compares translations with rotations".into(),
                        label: "mixed coordinate kinds".into(),
                        help: Some(format!(
                            "name a coordinate to scale to 1, e.g. `normalize = {t}`"
                        )),
                    });
                }
                normalization = Normalization::Max;
            }
            OptionValue::Word(w) => {
                if !labels.contains(&w.text) {
                    let help = crate::suggest::closest(&w.text, labels)
                        .map(|s| format!("did you mean `{s}`?"))
                        .or_else(|| {
                            Some(format!(
                                "`normalize` is `mass`, `max` or one of {}",
                                labels.join(", ")
                            ))
                        });
                    return Err(AnalysisError::Option {
                        span: w.span,
                        message: format!("`{}` is not a coordinate of the modes", w.text),
                        label: "unknown coordinate".into(),
                        help,
                    });
                }
                normalization = Normalization::Coordinate(w.text.clone());
            }
            OptionValue::Port(_) => {}
            // `normalize` is a `Takes::Name` key, which holds none of the others.
            OptionValue::Lets(_)
            | OptionValue::Values(_)
            | OptionValue::Conditions(_)
            | OptionValue::Items(_)
            | OptionValue::Analyses(_) => {}
            OptionValue::Value(v) => {
                return Err(AnalysisError::Option {
                    span: v.span,
                    message: "`normalize` is `mass`, `max` or a coordinate name".into(),
                    label: "a value".into(),
                    help: None,
                })
            }
        }
    }
    Ok(normalization)
}

/// A mass-normalized shape (sign rule applied) in the requested normalization; a mode
/// that does not move the normalizing coordinate stays mass-normalized, with a note.
#[allow(clippy::too_many_arguments)]
pub(crate) fn normalized_shape(
    mass_shape: &[f64],
    normalization: &Normalization,
    norm_idx: Option<usize>,
    j: usize,
    count: usize,
    def: &AnalysisDef,
    warnings: &mut Vec<AnalysisWarning>,
) -> Vec<f64> {
    match normalization {
        Normalization::Mass => mass_shape.to_vec(),
        Normalization::Max => {
            let m = mass_shape
                .iter()
                .fold(0.0f64, |a, x| if x.abs() > a.abs() { *x } else { a });
            mass_shape.iter().map(|x| x / m).collect()
        }
        Normalization::Coordinate(c) => {
            let i = norm_idx.unwrap_or(0);
            let v = mass_shape[i];
            let largest = mass_shape.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            if v.abs() <= 1e-9 * largest {
                if j < count {
                    warnings.push(AnalysisWarning::Note {
                        span: def.span,
                        message: format!(
                            "mode {} does not move `{c}`; it is shown mass-normalized",
                            j + 1
                        ),
                        label: "this analysis".into(),
                        help: Some("normalize by another coordinate to see it scaled".into()),
                    });
                }
                mass_shape.to_vec()
            } else {
                mass_shape.iter().map(|x| x / v).collect()
            }
        }
    }
}

/// `analysis modes`.
pub struct Modes;

/// The words of `modes { method = ... }`: the exact solution, the classical methods beside
/// it (`eigen::methods`), and the sparse route forced.
pub const METHOD_WORDS: &[&str] = &[
    "eigen",
    "iteration",
    "stodola",
    "highest",
    "holzer",
    "dunkerley",
    "rayleigh",
    "ritz",
    "lanczos",
    "exact",
    "fem",
];

/// `mass_matrix = ...` of an analysis on a model with members.
pub const MASS_MATRIX_WORDS: &[&str] = &["consistent", "lumped"];

impl Analysis for Modes {
    fn word(&self) -> &'static str {
        "modes"
    }

    fn takes_mesh(&self) -> bool {
        true
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[
            ("count", EXPRESSION),
            ("normalize", NAME),
            ("method", Takes::Words(METHOD_WORDS)),
            ("mode", EXPRESSION),
            ("start", EXPRESSION),
            ("trace", Takes::Words(Flag::WORDS)),
            ("from", EXPRESSION),
            ("to", EXPRESSION),
            ("points", EXPRESSION),
            ("trial", Takes::Shapes),
            ("terms", EXPRESSION),
            ("member", NAME),
        ]
    }

    fn needs(&self, assembled: &Assembled, def: &AnalysisDef) -> Needs {
        if crate::analysis::eigen::ritz::wanted(assembled, def)
            || crate::analysis::eigen::exact::wanted(assembled, def)
        {
            return Needs::Triplets;
        }
        if crate::analysis::eigen::sparse::takes(assembled, def) {
            Needs::Triplets
        } else {
            Needs::Dense
        }
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let (r, q) = run(ctx, def)?;
        let mut untrusted = r.untrusted.clone();
        if r.max_residual > RESIDUAL_LIMIT {
            untrusted.push(format!(
                "eigen-residual {} exceeds {}",
                crate::units::format_sig(r.max_residual, 2),
                RESIDUAL_LIMIT
            ));
        }
        Ok(Solved::new(r, q).untrusted(untrusted))
    }
}

pub fn run(ctx: &Context, def: &AnalysisDef) -> Result<(ModesResult, Quantities), AnalysisError> {
    if crate::analysis::eigen::ritz::wanted(ctx.assembled, def) {
        return crate::analysis::eigen::ritz::run(ctx, def);
    }
    if crate::analysis::eigen::exact::wanted(ctx.assembled, def) {
        return crate::analysis::eigen::exact::run(ctx, def);
    }
    if crate::analysis::eigen::sparse::wanted(ctx.assembled, def) {
        return crate::analysis::eigen::sparse::run(ctx, def);
    }
    run_dense(ctx, def)
}

/// Every mode, by the dense generalized eigensolver on the dynamic system.
pub fn run_dense(
    ctx: &Context,
    def: &AnalysisDef,
) -> Result<(ModesResult, Quantities), AnalysisError> {
    let dynamic = ctx.dynamic()?;
    let eig = ctx.eigen(def.span)?;
    // An eigenvalue or a shape that is not finite is no result (1e300 N/m on 1e-300 kg:
    // k/m overflows in the reduction M^-1/2 K M^-1/2): refuse it rather than print inf.
    if eig.lambdas.iter().any(|l| !l.is_finite()) || !eig.phi_full.norm_max().is_finite() {
        return Err(AnalysisError::Failed {
            span: def.span,
            message: "the eigen-solution is not finite: a stiffness over a mass beyond about \
                      1.8e308 1/s^2 overflows it; check the units of the masses and stiffnesses"
                .into(),
        });
    }
    let (labels, kinds) = ctx.kept_coordinates(dynamic);
    let n_modes = eig.lambdas.len();
    let (lambdas, scales): (Vec<f64>, Vec<f64>) = energy_lambdas(ctx.assembled, dynamic, eig)
        .into_iter()
        .unzip();

    // Options.
    // A mesh has as many modes as it has nodes, most of them the mesh's own: a model with
    // members lists 5 by default (sketch-2 rule 15), as the exact route does.
    let mut count = if ctx.model.members.is_empty() {
        n_modes
    } else {
        n_modes.min(crate::analysis::eigen::exact::DEFAULT_COUNT)
    };
    if let Some(opt) = def.option("count") {
        let (v, span) = match opt {
            OptionValue::Value(v) => (&v.value, v.span),
            OptionValue::Port(p) => {
                return Err(AnalysisError::Option {
                    span: p.span,
                    message: "`count` is a whole number".into(),
                    label: "a port".into(),
                    help: None,
                })
            }
            other => {
                return Err(AnalysisError::Option {
                    span: other.span().unwrap_or(def.span),
                    message: "`count` is a whole number".into(),
                    label: "a word".into(),
                    help: None,
                })
            }
        };
        let c = match v {
            Value::Quantity(q) if q.dim.is_none() && q.value >= 1.0 && q.value.fract() == 0.0 => {
                q.value as usize
            }
            _ => {
                return Err(AnalysisError::Option {
                    span,
                    message: "`count` is a whole number of modes".into(),
                    label: "not a count".into(),
                    help: Some("e.g. `count = 3`".into()),
                })
            }
        };
        if c > n_modes {
            return Err(AnalysisError::CountTooLarge {
                span,
                count: c,
                dofs: n_modes,
                help: format!(
                    "the model has {n_modes} degree{} of freedom{}",
                    if n_modes == 1 { "" } else { "s" },
                    if dynamic.n() != n_modes {
                        " with inertia"
                    } else {
                        ""
                    }
                ),
            });
        }
        count = c;
    }
    let normalization = read_normalization(def, &labels, &kinds)?;

    // The r modes of smallest |w^2| are the rigid-body ones, r from the structure; every
    // other mode is reported as computed, however small its w.
    let mut n_rigid = rigid_body_count(ctx.assembled, dynamic, eig).min(n_modes);
    let mut by_size: Vec<usize> = (0..n_modes).collect();
    by_size.sort_by(|&i, &j| lambdas[i].abs().total_cmp(&lambdas[j].abs()));
    // On a member mesh the structural count can overcount: the unit-stiffness matrix of a
    // mesh of N elements has its smallest nonzero eigenvalue near N^-4 (1e-12 at 800
    // elements), below STRUCTURE_TOL, so a beam held by one soft spring looks free. The
    // strain-form quotient of a candidate settles it: a rigid mode's is round-off (about
    // 1e-8 of the first elastic mode's at the dense limit), an elastic one's is its w^2.
    if !ctx.assembled.member_elements.is_empty() {
        while n_rigid > 0
            && n_rigid < n_modes
            && lambdas[by_size[n_rigid - 1]].abs()
                > MESH_RIGID_RATIO * lambdas[by_size[n_rigid]].abs()
        {
            n_rigid -= 1;
        }
    }
    let mut is_rigid = vec![false; n_modes];
    for &j in &by_size[..n_rigid] {
        is_rigid[j] = true;
    }
    // An elastic mode whose every energy underflowed (1e-300 N/m on 1e300 kg: w^2 = 1e-600)
    // would print w = 0 as if computed: refuse it, as an overflow is.
    if let Some(j) = (0..n_modes).find(|&j| !is_rigid[j] && scales[j] < f64::MIN_POSITIVE) {
        return Err(AnalysisError::Failed {
            span: def.span,
            message: format!(
                "the eigen-solution underflows: w^2 of mode {} is below the smallest double \
                 (about 2.2e-308 rad^2/s^2), a stiffness over a mass too small to compute; \
                 check the units of the masses and stiffnesses",
                j + 1
            ),
        });
    }
    let norm_idx = match &normalization {
        Normalization::Coordinate(c) => labels.iter().position(|l| l == c),
        _ => None,
    };
    let mut modes = Vec::new();
    let mut warnings = Vec::new();
    for j in 0..n_modes {
        let lambda = lambdas[j];
        let omega_abs = lambda.abs().sqrt();
        let rigid = is_rigid[j];
        let growth = if !rigid && lambda < 0.0 {
            Some(omega_abs)
        } else {
            None
        };
        let mut mass_shape: Vec<f64> = (0..dynamic.n()).map(|i| eig.phi_full[(i, j)]).collect();
        sign_rule(&mut mass_shape);
        let shape = normalized_shape(
            &mass_shape,
            &normalization,
            norm_idx,
            j,
            count,
            def,
            &mut warnings,
        );
        let tied_shape = tied_rows(ctx, dynamic, &shape);
        modes.push(Mode {
            tied_shape,
            omega2: if rigid { 0.0 } else { lambda },
            omega: if rigid || growth.is_some() {
                0.0
            } else {
                omega_abs
            },
            rigid,
            growth,
            shape,
            mass_shape,
            residual: eig.residuals[j],
            zeta: None,
            damped: None,
        });
    }

    // Damping.
    let mut c_total = dynamic.c.clone();
    let mut sources = Vec::new();
    if !ctx.assembled.dampers.is_empty() {
        sources.push("dampers".to_string());
    }
    if ctx.assembled.rayleigh.is_some() {
        sources.push("Rayleigh damping".to_string());
    }
    if let Some(md) = &ctx.assembled.modal_damping {
        let zetas = modal_zetas(&md.zeta, n_modes).map_err(|given| AnalysisError::Option {
            span: md.span,
            message: format!(
                "`zeta` has {given} value{} for {n_modes} mode{}",
                if given == 1 { "" } else { "s" },
                if n_modes == 1 { "" } else { "s" }
            ),
            label: "one value per mode".into(),
            help: Some("give one zeta for every mode, or a single value for all".into()),
        })?;
        c_total = &c_total + modal_damping_matrix(dynamic, eig, &zetas);
        sources.push("modal damping".to_string());
    }
    let damped_any = c_total.norm_max() > 0.0;
    let mut damping = DampingForm::None;
    let mut damped = Vec::new();
    let mut real_roots = Vec::new();
    if damped_any {
        let cphi = &c_total * &eig.phi_full;
        let d = eig.phi_full.transpose() * &cphi;
        let diag_max = (0..n_modes).fold(0.0f64, |m, i| m.max(d[(i, i)].abs()));
        let mut off = 0.0f64;
        for i in 0..n_modes {
            for j in 0..n_modes {
                if i != j {
                    off = off.max(d[(i, j)].abs());
                }
            }
        }
        let proportional =
            dynamic.first_order.is_empty() && off <= 1e-9 * diag_max.max(f64::MIN_POSITIVE);
        if proportional {
            damping = DampingForm::Proportional(sources.join(" and "));
            for (i, mode) in modes.iter_mut().enumerate() {
                if mode.omega > 0.0 {
                    let z = d[(i, i)] / (2.0 * mode.omega);
                    mode.zeta = Some(z);
                    mode.damped = Some(if z < 1.0 {
                        mode.omega * (1.0 - z * z).sqrt()
                    } else {
                        0.0
                    });
                } else if mode.rigid {
                    mode.zeta = Some(0.0);
                    mode.damped = Some(0.0);
                }
            }
        } else {
            damping = DampingForm::General;
            let ev =
                state_space_eigenvalues(&dynamic.m, &c_total, &dynamic.k, &dynamic.first_order)
                    .map_err(|_| AnalysisError::Failed {
                        span: def.span,
                        message: "the state-space eigenvalue problem failed".into(),
                    })?;
            let scale = ev.iter().fold(0.0f64, |m, e| m.max(e.norm()));
            for e in &ev {
                if e.im > 1e-9 * scale {
                    let wn = e.norm();
                    damped.push(DampedMode {
                        omega_n: wn,
                        zeta: -e.re / wn,
                        omega_d: e.im,
                        decay: -e.re,
                    });
                } else if e.im.abs() <= 1e-9 * scale {
                    real_roots.push(e.re);
                }
            }
            damped.sort_by(|a, b| a.omega_d.total_cmp(&b.omega_d));
            real_roots.sort_by(|a, b| b.total_cmp(a));
            // Rigid-body roots (s = 0) are not damping information.
            real_roots.retain(|r| r.abs() > 1e-9 * scale.max(1.0));
        }
    }
    let loss_factors = dynamic.k_loss.as_ref().map(|kl| {
        modes
            .iter()
            .enumerate()
            .map(|(j, m)| {
                let p = eig.phi_full.col(j);
                let q = kl * p;
                let e: f64 = (0..p.nrows()).map(|i| p[i] * q[i]).sum();
                if m.omega2 > 0.0 {
                    e / m.omega2
                } else {
                    0.0
                }
            })
            .collect()
    });

    let max_residual = eig.residuals.iter().fold(0.0f64, |a, b| a.max(*b));
    modes.truncate(count);
    let tied = tied_names(ctx.assembled);
    let result = ModesResult {
        coordinates: labels,
        tied,
        kinds,
        normalization,
        modes,
        damping,
        damped,
        real_roots,
        loss_factors,
        condensed: dynamic.condensed.clone(),
        first_order: dynamic
            .first_order
            .iter()
            .map(|&i| ctx.assembled.dofs[dynamic.keep[i].index()].name.clone())
            .collect(),
        total_dofs: dynamic.n(),
        max_residual,
        method: None,
        route: ctx.model.mesh_description(),
        untrusted: Vec::new(),
    };
    let mut result = result;
    let mut extra = None;
    if let Some(OptionValue::Word(w)) = def.option("method") {
        if w.text != "eigen" && w.text != "fem" {
            let exact: Vec<f64> = lambdas.iter().map(|l| l.max(0.0).sqrt()).collect();
            let (report, q) = crate::analysis::eigen::methods::run(
                ctx,
                def,
                &w.text,
                &exact,
                &result.coordinates,
            )?;
            result.method = Some(report);
            extra = Some(q);
        }
    }
    ctx.warn_all(warnings);
    ctx.modes_warnings(def, &result);
    let mut q = quantities(&result);
    if let Some(extra) = extra {
        q.0.extend(extra.0);
    }
    Ok((result, q))
}

pub fn quantities(r: &ModesResult) -> Quantities {
    let mut q = Quantities::default();
    let w: Vec<f64> = r.modes.iter().map(|m| m.omega).collect();
    let rad_s = Dim::new(0, 0, -1, 1);
    q.push("frequency", Node::values(&w, rad_s));
    q.push(
        "frequency_hz",
        Node::values(
            &w.iter()
                .map(|w| w / (2.0 * std::f64::consts::PI))
                .collect::<Vec<_>>(),
            Dim::with_cycle(0, 0, -1, 0, 1),
        ),
    );
    q.push(
        "period",
        Node::values(
            &w.iter()
                .map(|w| {
                    if *w > 0.0 {
                        2.0 * std::f64::consts::PI / w
                    } else {
                        f64::INFINITY
                    }
                })
                .collect::<Vec<_>>(),
            Dim::TIME,
        ),
    );
    q.push(
        "omega_squared",
        Node::values(
            &r.modes.iter().map(|m| m.omega2).collect::<Vec<_>>(),
            Dim::new(0, 0, -2, 2),
        ),
    );
    // Kept coordinates, then the tied ones, so `modes.shape[i][wheel]` reaches either.
    // One row per mode in one matrix, the names once: a Node per entry was 4 million
    // nodes and label copies for 2,000 coordinates.
    let names: std::sync::Arc<[String]> = r.coordinates.iter().chain(&r.tied).cloned().collect();
    let mut values = Vec::with_capacity(r.modes.len() * names.len());
    for m in &r.modes {
        let row = m.shape.iter().chain(&m.tied_shape).copied();
        // A row shorter than the names (no tied shape) reads 0 there, as the text does.
        values.extend(row.chain(std::iter::repeat(0.0)).take(names.len()));
    }
    q.push(
        "shape",
        Node::Matrix {
            rows: r.modes.len(),
            cols: names,
            values,
            dim: Dim::NONE,
        },
    );
    q.push(
        "residual",
        Node::values(
            &r.modes.iter().map(|m| m.residual).collect::<Vec<_>>(),
            Dim::NONE,
        ),
    );
    if r.modes.iter().any(|m| m.growth.is_some()) {
        q.push(
            "growth_rate",
            Node::values(
                &r.modes
                    .iter()
                    .map(|m| m.growth.unwrap_or(0.0))
                    .collect::<Vec<_>>(),
                Dim::new(0, 0, -1, 0),
            ),
        );
    }
    match r.damping {
        DampingForm::General => {
            q.push(
                "zeta",
                Node::values(
                    &r.damped.iter().map(|d| d.zeta).collect::<Vec<_>>(),
                    Dim::NONE,
                ),
            );
            q.push(
                "damped_frequency",
                Node::values(
                    &r.damped.iter().map(|d| d.omega_d).collect::<Vec<_>>(),
                    rad_s,
                ),
            );
            q.push(
                "decay_rate",
                Node::values(
                    &r.damped.iter().map(|d| d.decay).collect::<Vec<_>>(),
                    Dim::new(0, 0, -1, 0),
                ),
            );
            q.push(
                "damped_natural_frequency",
                Node::values(
                    &r.damped.iter().map(|d| d.omega_n).collect::<Vec<_>>(),
                    rad_s,
                ),
            );
            if !r.real_roots.is_empty() {
                q.push(
                    "real_root",
                    Node::values(&r.real_roots, Dim::new(0, 0, -1, 0)),
                );
            }
        }
        _ => {
            let z: Vec<f64> = r.modes.iter().map(|m| m.zeta.unwrap_or(0.0)).collect();
            let wd: Vec<f64> = r
                .modes
                .iter()
                .map(|m| m.damped.unwrap_or(m.omega))
                .collect();
            let decay: Vec<f64> = r
                .modes
                .iter()
                .map(|m| m.zeta.unwrap_or(0.0) * m.omega)
                .collect();
            q.push("zeta", Node::values(&z, Dim::NONE));
            q.push("damped_frequency", Node::values(&wd, rad_s));
            q.push("decay_rate", Node::values(&decay, Dim::new(0, 0, -1, 0)));
        }
    }
    if let Some(l) = &r.loss_factors {
        q.push(
            "loss_factor",
            Node::values(&l[..r.modes.len().min(l.len())], Dim::NONE),
        );
    }
    q
}
