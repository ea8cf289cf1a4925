//! The classical hand methods of a vibrations course, with every iteration kept so that a
//! textbook table can be followed line by line (Kelly, Schaum's Outline of Mechanical
//! Vibrations, ch. 5): matrix iteration on the dynamic matrix D = A M = K^-1 M for the lowest
//! mode, sweeping (deflation) for the next ones, iteration on M^-1 K for the highest mode,
//! Stodola's method, Holzer's method for chains, Dunkerley's and Rayleigh's estimates of the
//! fundamental, the characteristic polynomial, the flexibility matrix and the orthogonality
//! products.
//!
//! Everything here is dense and small (hand-sized problems); clarity of the steps matters more
//! than speed.

use faer::linalg::solvers::Solve;
use faer::{Mat, Side};

/// One iterate of a power iteration: the vector normalized so that the normalizing component
/// is 1, and that component's value before normalization (the book's scale factor, which
/// converges to the eigenvalue of the iterated matrix).
#[derive(Clone, Debug, PartialEq)]
pub struct Iterate {
    pub vector: Vec<f64>,
    pub scale: f64,
}

/// The outcome of a matrix iteration or of Stodola's method.
#[derive(Clone, Debug)]
pub struct IterationResult {
    /// Iterates 1, 2, ... (iterate 0, the start vector, is not included).
    pub iterates: Vec<Iterate>,
    /// Converged eigenvalue of the iterated matrix: 1/w^2 for D = A M, w^2 for M^-1 K.
    pub eigenvalue: f64,
    /// Natural frequency, rad/s.
    pub omega: f64,
    /// Converged mode shape, normalized like the iterates.
    pub shape: Vec<f64>,
    pub converged: bool,
    /// The sweeping matrix S used for a higher mode, if any.
    pub sweep: Option<Mat<f64>>,
    /// The swept dynamic matrix D S, if any.
    pub swept: Option<Mat<f64>>,
}

/// Which mode a matrix iteration is after.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The fundamental, by iterating D = K^-1 M.
    Lowest,
    /// The highest mode, by iterating M^-1 K.
    Highest,
    /// Mode k counted from the lowest, 1-based: modes 1..k-1 are found first and swept out.
    Mode(usize),
}

/// Start vector, normalization and stopping rule of a power iteration.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationOptions {
    /// Start vector (iterate 0); all ones when `None`.
    pub start: Option<Vec<f64>>,
    /// Index of the component set to 1 in every iterate.
    pub normalize: usize,
    pub max_iterations: usize,
    /// Relative change of the eigenvalue and of the shape below which the iteration stops.
    pub tolerance: f64,
}

impl Default for IterationOptions {
    fn default() -> Self {
        IterationOptions {
            start: None,
            normalize: 0,
            max_iterations: 200,
            tolerance: 1e-10,
        }
    }
}

/// One station of a Holzer table.
#[derive(Clone, Debug, PartialEq)]
pub struct HolzerRow {
    /// 1-based station number.
    pub station: usize,
    pub inertia: f64,
    /// Angle (or displacement) of the station, theta_1 = 1.
    pub angle: f64,
    /// w^2 J theta.
    pub inertia_torque: f64,
    /// Cumulative torque sum_{j <= i} w^2 J_j theta_j, carried by the spring to the right.
    pub torque: f64,
    /// The spring to the right of the station; `None` past the last station of a free end.
    pub stiffness: Option<f64>,
}

/// The right-hand end condition of a Holzer chain (the left end is always free).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HolzerEnd {
    Free,
    Fixed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct HolzerResult {
    /// (w, residual) at each scanned frequency.
    pub scan: Vec<(f64, f64)>,
    /// Natural frequencies found in the scanned range, ascending.
    pub roots: Vec<f64>,
    /// One station table per root.
    pub tables: Vec<Vec<HolzerRow>>,
}

// ---------------------------------------------------------------------------------------------
// Small dense helpers.

fn mat_vec(a: &Mat<f64>, x: &[f64]) -> Vec<f64> {
    (0..a.nrows())
        .map(|i| x.iter().enumerate().map(|(j, xj)| a[(i, j)] * xj).sum())
        .collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

fn check_square(name: &str, a: &Mat<f64>) -> Result<usize, String> {
    if a.nrows() != a.ncols() {
        return Err(format!("{name} is {}x{}, not square", a.nrows(), a.ncols()));
    }
    if a.nrows() == 0 {
        return Err(format!("{name} is empty"));
    }
    if (0..a.nrows()).any(|i| (0..a.ncols()).any(|j| !a[(i, j)].is_finite())) {
        return Err(format!("{name} has a non-finite entry"));
    }
    Ok(a.nrows())
}

fn check_pair(k: &Mat<f64>, m: &Mat<f64>) -> Result<usize, String> {
    let n = check_square("K", k)?;
    let nm = check_square("M", m)?;
    if n != nm {
        return Err(format!("K is {n}x{n} but M is {nm}x{nm}"));
    }
    Ok(n)
}

fn symmetric_part(a: &Mat<f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| 0.5 * (a[(i, j)] + a[(j, i)]))
}

fn is_symmetric(a: &Mat<f64>) -> bool {
    let n = a.nrows();
    let scale = (0..n)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .fold(0.0f64, |s, (i, j)| s.max(a[(i, j)].abs()));
    (0..n).all(|i| (0..i).all(|j| (a[(i, j)] - a[(j, i)]).abs() <= 1e-12 * scale))
}

/// Eigenvalues (ascending) and eigenvectors of the symmetric part of `a`.
fn sym_eigen(a: &Mat<f64>) -> Option<(Vec<f64>, Mat<f64>)> {
    let evd = symmetric_part(a).self_adjoint_eigen(Side::Lower).ok()?;
    let s = evd.S().column_vector();
    let n = a.nrows();
    let vals: Vec<f64> = (0..n).map(|i| s[i]).collect();
    let u = evd.U().to_owned();
    // Sort ascending ourselves rather than rely on the solver's order.
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&p, &q| vals[p].total_cmp(&vals[q]));
    let sorted: Vec<f64> = idx.iter().map(|&i| vals[i]).collect();
    let su = Mat::from_fn(n, n, |i, j| u[(i, idx[j])]);
    Some((sorted, su))
}

/// Smallest |eigenvalue| over largest |eigenvalue| of the symmetric part, and the eigenvector
/// of the smallest; the singularity test used throughout (mass and stiffness matrices are
/// symmetric, so this is the relative distance to singularity in the 2-norm).
fn relative_smallest(a: &Mat<f64>) -> Option<(f64, Vec<f64>)> {
    let (vals, u) = sym_eigen(a)?;
    let n = vals.len();
    let mut imin = 0;
    for (i, v) in vals.iter().enumerate() {
        if v.abs() < vals[imin].abs() {
            imin = i;
        }
    }
    let largest = max_abs(&vals);
    let rel = if largest > 0.0 {
        vals[imin].abs() / largest
    } else {
        0.0
    };
    Some((rel, (0..n).map(|i| u[(i, imin)]).collect()))
}

/// Solve A X = B by LU with partial pivoting, after checking A is not (numerically) singular.
fn solve(a: &Mat<f64>, b: &Mat<f64>, what: &str) -> Result<Mat<f64>, String> {
    match relative_smallest(a) {
        Some((rel, _)) if rel >= 1e-13 => {}
        Some(_) => return Err(format!("singular {what}")),
        None => return Err(format!("eigen-solution of {what} failed")),
    }
    let lu = a.partial_piv_lu();
    let x = lu.solve(b);
    if (0..x.nrows()).any(|i| (0..x.ncols()).any(|j| !x[(i, j)].is_finite())) {
        return Err(format!("singular {what}"));
    }
    Ok(x)
}

/// Scale `x` so that its largest-magnitude component is +1.
fn normalize_largest(mut x: Vec<f64>) -> Vec<f64> {
    let mut p = 0;
    for (i, v) in x.iter().enumerate() {
        if v.abs() > x[p].abs() {
            p = i;
        }
    }
    let s = x.get(p).copied().unwrap_or(0.0);
    if s != 0.0 {
        x.iter_mut().for_each(|v| *v /= s);
    }
    x
}

/// The natural frequencies squared of K phi = w^2 M phi, ascending, when K and M are
/// symmetric and M is positive definite (M^-1/2 K M^-1/2 via M's eigen-decomposition);
/// used only to confirm that a power iteration landed on the mode it was after.
fn pencil_w2(k: &Mat<f64>, m: &Mat<f64>) -> Option<Vec<f64>> {
    if !is_symmetric(k) || !is_symmetric(m) {
        return None;
    }
    let (mu, v) = sym_eigen(m)?;
    let top = max_abs(&mu);
    if mu.iter().any(|&x| x <= 1e-13 * top) {
        return None;
    }
    let n = mu.len();
    let w = Mat::from_fn(n, n, |i, j| v[(i, j)] / mu[j].sqrt()); // M^-1/2 = W W^T scaled
    let c = w.transpose() * k * &w;
    sym_eigen(&c).map(|(vals, _)| vals)
}

/// True when `found` (a w^2) is the `index`-th (0-based, ascending) of `reference`: nearest to
/// it, or equal to it within 1e-6 (a repeated root).
fn is_mode(found: f64, reference: &[f64], index: usize) -> bool {
    let Some(&want) = reference.get(index) else {
        return false;
    };
    if (found - want).abs() <= 1e-6 * want.abs().max(found.abs()) {
        return true;
    }
    let nearest = reference
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - found).abs().total_cmp(&(b.1 - found).abs()))
        .map(|(i, _)| i);
    nearest == Some(index)
}

/// A start vector with a component along every mode unless by accident: all ones is
/// orthogonal to every antisymmetric mode of a symmetric system (the three-mass beam's second
/// mode), so a retry needs something without symmetry.
fn generic_start(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 1.0 + 0.5 * (1.7 * (i + 1) as f64).sin())
        .collect()
}

// ---------------------------------------------------------------------------------------------
// The power iteration.

struct Run {
    iterates: Vec<Iterate>,
    eigenvalue: f64,
    shape: Vec<f64>,
    converged: bool,
}

/// x_{r+1} = apply(x_r), normalized so that component `normalize` is 1 (the power method,
/// Kelly ch. 5 "matrix iteration"); the scale factor converges to the dominant eigenvalue.
/// If the normalizing component vanishes (the mode has a node there) the largest component
/// takes over, and the eigenvalue estimate of that step is the ratio x_r . x_{r+1} / x_r . x_r.
fn power_iterate(
    apply: &dyn Fn(&[f64]) -> Vec<f64>,
    start: &[f64],
    normalize: usize,
    max_iterations: usize,
    tolerance: f64,
) -> Result<Run, String> {
    let n = start.len();
    if normalize >= n {
        return Err(format!(
            "normalizing component {normalize} is outside the {n} coordinates"
        ));
    }
    if start.iter().any(|v| !v.is_finite()) || max_abs(start) == 0.0 {
        return Err("the start vector is zero or not finite".to_string());
    }
    if max_iterations == 0 {
        return Err("max_iterations is 0".to_string());
    }
    let mut p = normalize;
    let mut x = start.to_vec();
    let mut lambda_old = f64::NAN;
    let mut iterates = Vec::new();
    let mut converged = false;
    for _ in 0..max_iterations {
        let y = apply(&x);
        let big = max_abs(&y);
        if big.is_nan() || big <= 0.0 || y.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "iterate {} vanished or blew up: the start vector has no component along the modes left",
                iterates.len() + 1
            ));
        }
        let switched = y[p].abs() <= 1e-12 * big;
        if switched {
            p = (0..n).fold(0, |b, i| if y[i].abs() > y[b].abs() { i } else { b });
        }
        let scale = y[p];
        let lambda = if switched {
            dot(&x, &y) / dot(&x, &x)
        } else {
            scale / x[p]
        };
        let v: Vec<f64> = y.iter().map(|yi| yi / scale).collect();
        let shape_change = v
            .iter()
            .zip(&x)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
            / max_abs(&v);
        let value_change = (lambda - lambda_old).abs() / lambda.abs();
        iterates.push(Iterate {
            vector: v.clone(),
            scale,
        });
        x = v;
        lambda_old = lambda;
        if value_change <= tolerance && shape_change <= tolerance {
            converged = true;
            break;
        }
    }
    Ok(Run {
        iterates,
        eigenvalue: lambda_old,
        shape: x,
        converged,
    })
}

fn start_vector(opts: &IterationOptions, n: usize) -> Result<Vec<f64>, String> {
    match &opts.start {
        Some(s) if s.len() != n => Err(format!(
            "the start vector has {} components, not {n}",
            s.len()
        )),
        Some(s) => Ok(s.clone()),
        None => Ok(vec![1.0; n]),
    }
}

/// Run the power iteration and confirm against the exact pencil (when it is available) that it
/// found mode `index` (0-based ascending in w^2). With the default start a miss is retried from
/// a start without symmetry; with the caller's start it is an error, since labelling another
/// mode as the one asked for would be worse than failing.
fn iterate_checked(
    apply: &dyn Fn(&[f64]) -> Vec<f64>,
    opts: &IterationOptions,
    n: usize,
    reciprocal: bool,
    reference: Option<&[f64]>,
    index: usize,
) -> Result<Run, String> {
    let w2_of = |lambda: f64| if reciprocal { 1.0 / lambda } else { lambda };
    let start = start_vector(opts, n)?;
    let run = power_iterate(
        apply,
        &start,
        opts.normalize,
        opts.max_iterations,
        opts.tolerance,
    )?;
    let Some(reference) = reference else {
        return Ok(run);
    };
    if !run.converged || is_mode(w2_of(run.eigenvalue), reference, index) {
        return Ok(run);
    }
    let miss = |r: &Run| {
        format!(
            "the iteration converged to w^2 = {} instead of mode {} (w^2 = {}): the start vector has no component along it",
            w2_of(r.eigenvalue),
            index + 1,
            reference.get(index).copied().unwrap_or(f64::NAN)
        )
    };
    if opts.start.is_some() {
        return Err(miss(&run));
    }
    let retry = power_iterate(
        apply,
        &generic_start(n),
        opts.normalize,
        opts.max_iterations,
        opts.tolerance,
    )?;
    if retry.converged && !is_mode(w2_of(retry.eigenvalue), reference, index) {
        return Err(miss(&retry));
    }
    Ok(retry)
}

/// The M-orthogonal sweeping projector S = I - sum_j phi_j phi_j^T M / (phi_j^T M phi_j):
/// S x removes from x its components along the found modes, because phi_j^T M S x = 0 for
/// each j (the orthogonality constraint of Kelly SP 5.50, in projector form). The found
/// modes are mutually M-orthogonal, so the single-mode projectors commute and their sum is
/// the projector onto the complement.
fn sweeping_projector(m: &Mat<f64>, modes: &[Vec<f64>]) -> Result<Mat<f64>, String> {
    let n = m.nrows();
    let mut s = Mat::<f64>::identity(n, n);
    for phi in modes {
        let c = mat_vec(m, phi); // M phi (M symmetric, so phi^T M = c^T)
        let mass = dot(phi, &c);
        if mass.is_nan() || mass == 0.0 {
            return Err("a found mode has zero modal mass: cannot sweep it out".to_string());
        }
        for i in 0..n {
            for j in 0..n {
                s[(i, j)] -= phi[i] * c[j] / mass;
            }
        }
    }
    Ok(s)
}

/// The book's sweeping matrix (Kelly SP 5.50): the constraint phi_1^T M u = 0, that is
/// c . u = 0 with c = M phi_1, solved for u_1 = -(c_2 u_2 + ... + c_n u_n) / c_1, so
/// S = [[0, -c_2/c_1, ..., -c_n/c_1], identity rows below]. Entries are not finite when
/// c_1 = 0 (the constraint cannot be solved for u_1). Missing components of `phi1` count as 0.
pub fn book_sweeping_matrix(m: &Mat<f64>, phi1: &[f64]) -> Mat<f64> {
    let n = m.nrows().min(m.ncols());
    let phi: Vec<f64> = (0..n)
        .map(|i| phi1.get(i).copied().unwrap_or(0.0))
        .collect();
    let c = mat_vec(m, &phi);
    let mut s = Mat::<f64>::zeros(n, n);
    for j in 1..n {
        s[(0, j)] = -c[j] / c[0];
        s[(j, j)] = 1.0;
    }
    s
}

/// Matrix iteration on K phi = w^2 M phi (Kelly ch. 5).
///
/// * `Lowest`: iterate D = K^-1 M = A M; the scale converges to 1/w1^2. K must be invertible
///   (Err "singular stiffness: a rigid-body mode [...]" otherwise).
/// * `Highest`: iterate M^-1 K; the scale converges to w_n^2. M must be invertible.
/// * `Mode(k)`: modes 1..k-1 by lowest iteration with sweeping, then mode k by iterating D S_k
///   with S_k = I - sum_{j<k} phi_j phi_j^T M / (phi_j^T M phi_j), the projector form of the
///   book's orthogonality constraint (see [`book_sweeping_matrix`] for the book's form).
///
/// When K and M are symmetric and M is positive definite, each converged mode is checked
/// against the exact eigenvalues; see `iterate_checked` for what happens on a miss.
pub fn matrix_iteration(
    k: &Mat<f64>,
    m: &Mat<f64>,
    target: Target,
    opts: &IterationOptions,
) -> Result<IterationResult, String> {
    let n = check_pair(k, m)?;
    let reference = pencil_w2(k, m);
    let reference = reference.as_deref();
    if target == Target::Highest {
        let b = solve(
            m,
            k,
            "mass matrix: iteration on M^-1 K needs every coordinate to carry mass",
        )?;
        let apply = |x: &[f64]| mat_vec(&b, x);
        let run = iterate_checked(&apply, opts, n, false, reference, n - 1)?;
        if run.eigenvalue.is_nan() || run.eigenvalue <= 0.0 {
            return Err(format!(
                "the highest eigenvalue of M^-1 K is {}, not positive",
                run.eigenvalue
            ));
        }
        return Ok(IterationResult {
            iterates: run.iterates,
            eigenvalue: run.eigenvalue,
            omega: run.eigenvalue.sqrt(),
            shape: run.shape,
            converged: run.converged,
            sweep: None,
            swept: None,
        });
    }
    let wanted = match target {
        Target::Lowest => 1,
        Target::Mode(0) => return Err("modes are numbered from 1".to_string()),
        Target::Mode(j) if j > n => {
            return Err(format!("mode {j} asked for, but there are {n} coordinates"))
        }
        Target::Mode(j) => j,
        Target::Highest => n,
    };
    let a =
        flexibility(k).map_err(|mode| format!("singular stiffness: a rigid-body mode {mode:?}"))?;
    let d = &a * m;
    let mut found: Vec<Vec<f64>> = Vec::new();
    let mut last = None;
    for j in 0..wanted {
        let (s, ds) = if j == 0 {
            (None, d.clone())
        } else {
            let s = sweeping_projector(m, &found)?;
            let ds = &d * &s;
            (Some(s), ds)
        };
        let apply = |x: &[f64]| mat_vec(&ds, x);
        let run = iterate_checked(&apply, opts, n, true, reference, j)?;
        if run.eigenvalue.is_nan() || run.eigenvalue <= 0.0 {
            return Err(format!(
                "the eigenvalue of mode {} of D is {}, not positive",
                j + 1,
                run.eigenvalue
            ));
        }
        found.push(run.shape.clone());
        last = Some((run, s, ds));
    }
    let Some((run, s, ds)) = last else {
        return Err("no mode iterated".to_string());
    };
    let swept = s.as_ref().map(|_| ds);
    Ok(IterationResult {
        iterates: run.iterates,
        eigenvalue: run.eigenvalue,
        omega: 1.0 / run.eigenvalue.sqrt(),
        shape: run.shape,
        converged: run.converged,
        sweep: s,
        swept,
    })
}

/// Stodola's method (Kelly SP 5.25): assume deflections x, load each mass with its inertia
/// force w^2 M x, compute the deflections under those loads with the flexibility matrix,
/// x' = w^2 A (M x), and repeat with x' until the shape repeats; at convergence x'_p = x_p at
/// the normalizing component p gives w^2 = x_p / (A M x)_p, i.e. 1/scale. It is the lowest
/// matrix iteration with w^2 factored out of the loads, so the iterates are the same.
pub fn stodola(
    a: &Mat<f64>,
    m: &Mat<f64>,
    opts: &IterationOptions,
) -> Result<IterationResult, String> {
    let n = check_pair(a, m)?;
    let apply = |x: &[f64]| {
        let loads = mat_vec(m, x); // inertia loads per unit w^2
        mat_vec(a, &loads) // deflections under them
    };
    // The exact frequencies, to confirm the fundamental was found: from K = A^-1 if A inverts.
    let reference = solve(a, &Mat::<f64>::identity(n, n), "flexibility matrix")
        .ok()
        .and_then(|k| pencil_w2(&symmetric_part(&k), m));
    let run = iterate_checked(&apply, opts, n, true, reference.as_deref(), 0)?;
    if run.eigenvalue.is_nan() || run.eigenvalue <= 0.0 {
        return Err(format!(
            "the converged deflection ratio is {}, not positive",
            run.eigenvalue
        ));
    }
    Ok(IterationResult {
        iterates: run.iterates,
        eigenvalue: run.eigenvalue,
        omega: 1.0 / run.eigenvalue.sqrt(),
        shape: run.shape,
        converged: run.converged,
        sweep: None,
        swept: None,
    })
}

// ---------------------------------------------------------------------------------------------
// Holzer.

/// Holzer's recurrence (Kelly ch. 5, Holzer's method) at frequency w, from the free left end
/// theta_1 = 1, T_0 = 0: T_i = T_{i-1} + w^2 J_i theta_i, theta_{i+1} = theta_i - T_i / k_i.
/// Returns the station table and the residual: the torque past the last station (free right
/// end) or the angle beyond the last spring (fixed right end).
fn holzer_table(
    inertias: &[f64],
    stiffnesses: &[f64],
    right: HolzerEnd,
    w: f64,
) -> (Vec<HolzerRow>, f64) {
    let w2 = w * w;
    let mut theta = 1.0;
    let mut torque = 0.0;
    let mut rows = Vec::with_capacity(inertias.len());
    for (i, &j) in inertias.iter().enumerate() {
        let inertia_torque = w2 * j * theta;
        torque += inertia_torque;
        let k = stiffnesses.get(i).copied();
        rows.push(HolzerRow {
            station: i + 1,
            inertia: j,
            angle: theta,
            inertia_torque,
            torque,
            stiffness: k,
        });
        if let Some(k) = k {
            theta -= torque / k;
        }
    }
    let residual = match right {
        HolzerEnd::Free => torque,
        HolzerEnd::Fixed => theta,
    };
    (rows, residual)
}

/// Holzer's method for a chain J_1 -k_1- J_2 - ... - J_n, left end free. A free right end
/// takes n-1 stiffnesses, a fixed one n (the last spring to ground). The residual is scanned at
/// `points` + 1 equally spaced w from `w_from` to `w_to`; each sign change is refined by
/// bisection to 1e-12 relative. An exactly zero residual at a scan point is a root (w = 0 for
/// a free-free chain, which carries no torque at rest).
pub fn holzer(
    inertias: &[f64],
    stiffnesses: &[f64],
    right: HolzerEnd,
    w_from: f64,
    w_to: f64,
    points: usize,
) -> Result<HolzerResult, String> {
    let n = inertias.len();
    if n == 0 {
        return Err("Holzer needs at least one inertia".to_string());
    }
    let springs = match right {
        HolzerEnd::Free => n - 1,
        HolzerEnd::Fixed => n,
    };
    if stiffnesses.len() != springs {
        return Err(format!(
            "{n} inertias with a {} right end need {springs} stiffnesses, not {}",
            if right == HolzerEnd::Free {
                "free"
            } else {
                "fixed"
            },
            stiffnesses.len()
        ));
    }
    if inertias.iter().any(|j| !(j.is_finite() && *j >= 0.0)) {
        return Err("inertias must be finite and not negative".to_string());
    }
    if stiffnesses.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
        return Err("stiffnesses must be finite and positive".to_string());
    }
    if !(w_from.is_finite() && w_to.is_finite() && w_from >= 0.0 && w_to > w_from) {
        return Err(format!(
            "the scan needs 0 <= w_from < w_to, not {w_from} .. {w_to}"
        ));
    }
    if points == 0 {
        return Err("the scan needs at least 1 step".to_string());
    }
    let residual = |w: f64| holzer_table(inertias, stiffnesses, right, w).1;
    let scan: Vec<(f64, f64)> = (0..=points)
        .map(|i| {
            let w = if i == points {
                w_to
            } else {
                w_from + (w_to - w_from) * i as f64 / points as f64
            };
            (w, residual(w))
        })
        .collect();
    let mut roots = Vec::new();
    for (i, &(w, r)) in scan.iter().enumerate() {
        if r == 0.0 {
            roots.push(w);
            continue;
        }
        let Some(&(w1, r1)) = scan.get(i + 1) else {
            break;
        };
        if r1 == 0.0 || (r > 0.0) == (r1 > 0.0) {
            continue;
        }
        // Bisection keeps the bracket [lo, hi] with opposite signs at its ends.
        let (mut lo, mut hi, mut rlo) = (w, w1, r);
        for _ in 0..200 {
            if hi - lo <= 1e-12 * hi.abs().max(lo.abs()) {
                break;
            }
            let mid = 0.5 * (lo + hi);
            let rm = residual(mid);
            if rm == 0.0 {
                lo = mid;
                hi = mid;
                break;
            }
            if (rm > 0.0) == (rlo > 0.0) {
                lo = mid;
                rlo = rm;
            } else {
                hi = mid;
            }
        }
        roots.push(0.5 * (lo + hi));
    }
    let tables = roots
        .iter()
        .map(|&w| holzer_table(inertias, stiffnesses, right, w).0)
        .collect();
    Ok(HolzerResult {
        scan,
        roots,
        tables,
    })
}

// ---------------------------------------------------------------------------------------------
// Estimates of the fundamental.

/// Dunkerley's formula 1/w1^2 ~ sum_i a_ii m_i (Kelly ch. 5): the trace of D = A M is the sum
/// of all 1/w_i^2, so dropping the higher modes' terms overestimates 1/w1^2 and the estimate is
/// a lower bound on w1. For a non-diagonal M, trace(A M) is used (it reduces to sum a_ii m_i
/// for a diagonal M). Returns NaN when the matrices do not match or the trace is not positive.
pub fn dunkerley(a: &Mat<f64>, m: &Mat<f64>) -> f64 {
    if check_pair(a, m).is_err() {
        return f64::NAN;
    }
    let n = a.nrows();
    let trace: f64 = (0..n)
        .map(|i| (0..n).map(|j| a[(i, j)] * m[(j, i)]).sum::<f64>())
        .sum();
    if trace > 0.0 {
        1.0 / trace.sqrt()
    } else {
        f64::NAN
    }
}

/// Rayleigh's quotient w^2 = x^T K x / x^T M x (Kelly ch. 5), an upper bound on w1 for any x
/// and exact for the mode. With `shape = None` x is the static deflection under the weights,
/// x = K^-1 M 1 (per unit g), which gives the book's w^2 = g sum m_i y_i / sum m_i y_i^2.
/// Returns w and the shape used (the given one, or the static deflection as computed).
pub fn rayleigh(
    k: &Mat<f64>,
    m: &Mat<f64>,
    shape: Option<&[f64]>,
) -> Result<(f64, Vec<f64>), String> {
    let n = check_pair(k, m)?;
    let x = match shape {
        Some(s) if s.len() != n => {
            return Err(format!("the shape has {} components, not {n}", s.len()))
        }
        Some(s) => s.to_vec(),
        None => {
            let weights = Mat::from_fn(n, 1, |i, _| (0..n).map(|j| m[(i, j)]).sum::<f64>());
            let y = solve(
                k,
                &weights,
                "stiffness: the static deflection needs an invertible K",
            )?;
            (0..n).map(|i| y[(i, 0)]).collect()
        }
    };
    let num = dot(&x, &mat_vec(k, &x));
    let den = dot(&x, &mat_vec(m, &x));
    if den.is_nan() || den <= 0.0 {
        return Err("the shape has no kinetic energy (x^T M x is not positive)".to_string());
    }
    let w2 = num / den;
    if w2.is_nan() || w2 < 0.0 {
        return Err(format!(
            "Rayleigh's quotient is {w2}, not a square frequency"
        ));
    }
    Ok((w2.sqrt(), x))
}

// ---------------------------------------------------------------------------------------------
// Characteristic polynomial, flexibility, orthogonality.

/// Determinant by Gaussian elimination with partial pivoting.
fn determinant(a: &Mat<f64>) -> f64 {
    let n = a.nrows();
    let mut u = a.clone();
    let mut det = 1.0;
    for c in 0..n {
        let p = (c..n).fold(c, |b, r| {
            if u[(r, c)].abs() > u[(b, c)].abs() {
                r
            } else {
                b
            }
        });
        if u[(p, c)] == 0.0 {
            return 0.0;
        }
        if p != c {
            for j in 0..n {
                let t = u[(c, j)];
                u[(c, j)] = u[(p, j)];
                u[(p, j)] = t;
            }
            det = -det;
        }
        det *= u[(c, c)];
        for r in c + 1..n {
            let f = u[(r, c)] / u[(c, c)];
            for j in c..n {
                u[(r, j)] -= f * u[(c, j)];
            }
        }
    }
    det
}

/// det(K - lambda M) as coefficients in lambda = w^2, highest power first (n <= 8).
///
/// Chosen method: Faddeev-LeVerrier on B = M^-1 K (exact recurrence, no interpolation nodes to
/// pick), times det M: det(K - lambda M) = det M det(B - lambda I) = (-1)^n det M p(lambda),
/// with p(lambda) = det(lambda I - B) = lambda^n + c_{n-1} lambda^{n-1} + ... + c_0 from
/// M_1 = I, c_{n-k} = -tr(B M_k) / k, M_{k+1} = B M_k + c_{n-k} I (Faddeev & Faddeeva,
/// Computational Methods of Linear Algebra). The recurrence loses accuracy for large n,
/// hence the bound.
pub fn characteristic_polynomial(k: &Mat<f64>, m: &Mat<f64>) -> Result<Vec<f64>, String> {
    let n = check_pair(k, m)?;
    if n > 8 {
        return Err(format!(
            "the characteristic polynomial is offered up to 8 coordinates, not {n}"
        ));
    }
    let b = solve(
        m,
        k,
        "mass matrix: the characteristic polynomial is formed from M^-1 K",
    )?;
    let det_m = determinant(m);
    let mut c = vec![0.0; n + 1]; // c[i] multiplies lambda^(n - i): highest power first
    c[0] = 1.0;
    let mut mk = Mat::<f64>::identity(n, n);
    for (step, ci) in c.iter_mut().enumerate().skip(1) {
        let bm = &b * &mk;
        let trace: f64 = (0..n).map(|i| bm[(i, i)]).sum();
        *ci = -trace / step as f64;
        mk = bm;
        for i in 0..n {
            mk[(i, i)] += *ci;
        }
    }
    let sign = if n % 2 == 0 { 1.0 } else { -1.0 };
    Ok(c.iter().map(|ci| sign * det_m * ci).collect())
}

/// The flexibility matrix A = K^-1 (Kelly ch. 5: a_ij is the deflection at i under a unit load
/// at j). When K is singular — its smallest eigenvalue below 1e-10 of its largest in magnitude
/// — there is a rigid-body mode and it is returned as Err: the null vector of K scaled so its
/// largest component is +1.
pub fn flexibility(k: &Mat<f64>) -> Result<Mat<f64>, Vec<f64>> {
    let n = k.nrows();
    if n == 0 || k.ncols() != n {
        return Err(Vec::new());
    }
    let Some((rel, null)) = relative_smallest(k) else {
        return Err(Vec::new());
    };
    if rel < 1e-10 {
        return Err(normalize_largest(null));
    }
    let a = k.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    if (0..n).any(|i| (0..n).any(|j| !a[(i, j)].is_finite())) {
        return Err(normalize_largest(null));
    }
    Ok(a)
}

/// K^-1 for a K its caller knows to be nonsingular from its structure (every stiffness
/// positive and no motion left free by the elements' deflection rows), so no threshold on
/// the ratio of its eigenvalues applies: that ratio is the stiffness ratio (1e12 for a stiff
/// support beside a soft spring), not a sign of singularity. A non-finite inverse still
/// comes back as Err with K's null-most vector.
pub fn flexibility_of_held(k: &Mat<f64>) -> Result<Mat<f64>, Vec<f64>> {
    let n = k.nrows();
    if n == 0 || k.ncols() != n {
        return Err(Vec::new());
    }
    let a = k.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
    if (0..n).any(|i| (0..n).any(|j| !a[(i, j)].is_finite())) {
        return Err(relative_smallest(k)
            .map(|(_, null)| normalize_largest(null))
            .unwrap_or_default());
    }
    Ok(a)
}

/// The orthogonality products phi_i^T M phi_j and phi_i^T K phi_j for all pairs (Kelly ch. 5:
/// zero off the diagonal for distinct modes; the diagonals are the modal masses and
/// stiffnesses). Shapes shorter than K's order count their missing components as 0; extra
/// components are ignored.
pub fn orthogonality(k: &Mat<f64>, m: &Mat<f64>, shapes: &[Vec<f64>]) -> (Mat<f64>, Mat<f64>) {
    let n = k.nrows().min(k.ncols()).min(m.nrows()).min(m.ncols());
    let fitted: Vec<Vec<f64>> = shapes
        .iter()
        .map(|s| (0..n).map(|i| s.get(i).copied().unwrap_or(0.0)).collect())
        .collect();
    let mphi: Vec<Vec<f64>> = fitted.iter().map(|s| mat_vec(m, s)).collect();
    let kphi: Vec<Vec<f64>> = fitted.iter().map(|s| mat_vec(k, s)).collect();
    let r = shapes.len();
    let pm = Mat::from_fn(r, r, |i, j| dot(&fitted[i], &mphi[j]));
    let pk = Mat::from_fn(r, r, |i, j| dot(&fitted[i], &kphi[j]));
    (pm, pk)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mat(rows: &[&[f64]]) -> Mat<f64> {
        Mat::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
    }

    fn diag(d: &[f64]) -> Mat<f64> {
        Mat::from_fn(d.len(), d.len(), |i, j| if i == j { d[i] } else { 0.0 })
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn assert_vec(got: &[f64], want: &[f64], tol: f64) {
        assert_eq!(got.len(), want.len());
        for (g, w) in got.iter().zip(want) {
            assert!(close(*g, *w, tol), "{got:?} vs {want:?}");
        }
    }

    fn assert_mat(got: &Mat<f64>, want: &Mat<f64>, tol: f64) {
        assert_eq!((got.nrows(), got.ncols()), (want.nrows(), want.ncols()));
        for i in 0..got.nrows() {
            for j in 0..got.ncols() {
                assert!(
                    close(got[(i, j)], want[(i, j)], tol),
                    "({i},{j}): {:?} vs {:?}",
                    got,
                    want
                );
            }
        }
    }

    /// SP 5.26: ground -2k- 2m -k- 2m -k- m, k = m = 1.
    fn sp526() -> (Mat<f64>, Mat<f64>, Mat<f64>) {
        let k = mat(&[&[3.0, -1.0, 0.0], &[-1.0, 2.0, -1.0], &[0.0, -1.0, 1.0]]);
        let m = diag(&[2.0, 2.0, 1.0]);
        let a = mat(&[&[0.5, 0.5, 0.5], &[0.5, 1.5, 1.5], &[0.5, 1.5, 2.5]]);
        (k, m, a)
    }

    /// SP 5.50: three masses m/4 at the quarter points of a simply supported beam, L = EI = 1.
    fn sp550() -> (Mat<f64>, Mat<f64>) {
        let a = Mat::from_fn(3, 3, |i, j| {
            [[9.0, 11.0, 7.0], [11.0, 16.0, 11.0], [7.0, 11.0, 9.0]][i][j] / 768.0
        });
        (a, diag(&[0.25, 0.25, 0.25]))
    }

    #[test]
    fn sp526_flexibility_and_dynamic_matrix() {
        let (k, m, a_book) = sp526();
        let a = flexibility(&k).unwrap();
        assert_mat(&a, &a_book, 1e-12);
        let d = &a * &m;
        assert_mat(
            &d,
            &mat(&[&[1.0, 1.0, 0.5], &[1.0, 3.0, 1.5], &[1.0, 3.0, 2.5]]),
            1e-12,
        );
    }

    #[test]
    fn sp526_lowest_iteration_table() {
        let (k, m, _) = sp526();
        let r = matrix_iteration(&k, &m, Target::Lowest, &IterationOptions::default()).unwrap();
        let it = &r.iterates;
        assert_vec(&it[0].vector, &[1.0, 2.2, 2.6], 1e-12);
        assert!(close(it[0].scale, 2.5, 1e-12));
        // The book prints 2 decimals, truncated (2.5556 -> 2.55).
        assert_vec(&it[1].vector, &[1.0, 2.55, 3.13], 0.01);
        assert!(close(it[1].scale, 4.5, 0.005));
        assert_vec(&it[2].vector, &[1.0, 2.61, 3.22], 0.01);
        assert!(close(it[2].scale, 5.12, 0.005));
        assert!(r.converged);
        assert!(close(r.omega, 0.4370, 5e-5), "{}", r.omega);
        assert_vec(&r.shape, &[1.0, 2.618, 3.236], 5e-4);
        // Exactly: 1/w1^2 = 3 + sqrt 5, shape [1, phi^2, 2 phi] with phi the golden ratio.
        assert!(close(r.eigenvalue, 3.0 + 5f64.sqrt(), 1e-8));
        assert!(r.sweep.is_none() && r.swept.is_none());
    }

    #[test]
    fn sp525_stodola_matches_matrix_iteration() {
        let (k, m, a) = sp526();
        let s = stodola(&a, &m, &IterationOptions::default()).unwrap();
        let r = matrix_iteration(&k, &m, Target::Lowest, &IterationOptions::default()).unwrap();
        for i in 0..2 {
            assert_vec(&s.iterates[i].vector, &r.iterates[i].vector, 1e-12);
            assert!(close(s.iterates[i].scale, r.iterates[i].scale, 1e-12));
        }
        assert!(s.converged);
        assert!(close(s.omega, r.omega, 1e-10));
        assert!(close(s.omega, 0.4370, 5e-5));
        assert_vec(&s.shape, &r.shape, 1e-8);
    }

    #[test]
    fn sp552_highest_mode_by_iterating_m_inverse_k() {
        let m = diag(&[1.0, 2.0, 2.0]);
        let k = mat(&[&[3.0, -2.0, 0.0], &[-2.0, 3.0, -1.0], &[0.0, -1.0, 1.0]]);
        let opts = IterationOptions {
            start: Some(vec![1.0, 0.0, 0.0]),
            ..Default::default()
        };
        let r = matrix_iteration(&k, &m, Target::Highest, &opts).unwrap();
        let it = &r.iterates;
        assert_vec(&it[0].vector, &[1.0, -0.3333, 0.0], 5e-5);
        assert!(close(it[0].scale, 3.0, 1e-12));
        assert_vec(&it[1].vector, &[1.0, -0.4091, 0.0455], 5e-5);
        assert!(close(it[1].scale, 3.667, 5e-4));
        assert_vec(&it[2].vector, &[1.0, -0.4285, 0.0595], 1e-4);
        assert!(close(it[2].scale, 3.818, 5e-4));
        assert!(r.converged);
        assert!(close(r.eigenvalue, 3.87083, 5e-5), "{}", r.eigenvalue);
        assert_vec(&r.shape, &[1.0, -0.43542, 0.06458], 5e-5);
        assert!(close(r.omega, 1.967, 5e-4));
    }

    #[test]
    #[allow(clippy::approx_constant)] // the book's 4-digit 0.7071, on purpose
    fn sp550_book_sweeping_matrix_and_swept_iteration() {
        let (a, m) = sp550();
        let phi1 = [0.7071, 1.0, 0.7071];
        let s = book_sweeping_matrix(&m, &phi1);
        assert_mat(
            &s,
            &mat(&[&[0.0, -1.414, -1.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0]]),
            5e-4,
        );
        // The book multiplies by S rounded to 3 decimals (-1.414); with that S its Q follows
        // to 3 decimals, and with the unrounded S (-1.41423) to within 3e-3.
        let q_book = mat(&[&[0.0, -1.726, -2.0], &[0.0, 0.446, 0.0], &[0.0, 1.102, 2.0]]);
        let s_rounded = Mat::from_fn(3, 3, |i, j| (s[(i, j)] * 1000.0).round() / 1000.0);
        let times3072 = |q: Mat<f64>| Mat::from_fn(3, 3, |i, j| 3072.0 * q[(i, j)]);
        assert_mat(&times3072(&(&a * &m) * &s_rounded), &q_book, 5e-4);
        let q = &(&a * &m) * &s;
        assert_mat(&times3072(q.clone()), &q_book, 3e-3);
        // Iterate the book's Q from [0, 0, 1] normalized to the last component (Stodola's
        // step x' = Q x is the plain power iteration, so use it on Q with M = I).
        let opts = IterationOptions {
            start: Some(vec![0.0, 0.0, 1.0]),
            normalize: 2,
            ..Default::default()
        };
        let r = stodola(&q, &Mat::<f64>::identity(3, 3), &opts);
        // Q is singular (a swept mode), so there is no reference to check against: Ok.
        let r = r.unwrap();
        assert!(r.converged);
        assert_vec(&r.shape, &[-1.0, 0.0, 1.0], 1e-3);
        assert!(close(r.eigenvalue * 3072.0, 2.0, 1e-3));
        assert!(close(r.omega, 39.19, 5e-3), "{}", r.omega);
    }

    #[test]
    fn sp550_second_mode_by_sweeping_through_matrix_iteration() {
        let (a, m) = sp550();
        let k = flexibility(&a).unwrap(); // K = A^-1
                                          // The default start (all ones) is symmetric and so has no component along the
                                          // antisymmetric second mode: the check against the exact pencil forces the retry.
        let r = matrix_iteration(&k, &m, Target::Mode(2), &IterationOptions::default()).unwrap();
        assert!(r.converged);
        assert!(close(r.omega, 39.19, 5e-3), "{}", r.omega);
        assert!(close(r.omega, 1536f64.sqrt(), 1e-6));
        assert!(close(r.eigenvalue * 3072.0, 2.0, 1e-8));
        // Normalized to the first component: [1, 0, -1].
        assert_vec(&r.shape, &[1.0, 0.0, -1.0], 1e-8);
        let s = r.sweep.unwrap();
        // The projector removes the first mode: S phi1 = 0 and S is idempotent.
        let phi1 = [1.0, 2f64.sqrt(), 1.0];
        assert_vec(&mat_vec(&s, &phi1), &[0.0, 0.0, 0.0], 1e-8);
        assert_mat(&(&s * &s), &s, 1e-8);
        let swept = r.swept.unwrap();
        assert_mat(&swept, &(&(&a * &m) * &s), 1e-8);
        // Why the retry is needed: from all ones the plain iteration of D S settles on the
        // third (symmetric) mode instead.
        let apply = |x: &[f64]| mat_vec(&swept, x);
        let plain = power_iterate(&apply, &[1.0; 3], 0, 200, 1e-10).unwrap();
        assert!(plain.converged);
        assert!(
            (1.0 / plain.eigenvalue - 1536.0).abs() > 100.0,
            "{}",
            1.0 / plain.eigenvalue
        );
        // Given the same start as the book, [0, 0, 1], it also lands on mode 2.
        let opts = IterationOptions {
            start: Some(vec![0.0, 0.0, 1.0]),
            normalize: 2,
            ..Default::default()
        };
        let r = matrix_iteration(&k, &m, Target::Mode(2), &opts).unwrap();
        assert!(close(r.omega, 1536f64.sqrt(), 1e-6));
        assert_vec(&r.shape, &[-1.0, 0.0, 1.0], 1e-8);
    }

    #[test]
    fn third_mode_by_sweeping_two_and_highest_agree() {
        let (k, m, _) = sp526();
        let r3 = matrix_iteration(&k, &m, Target::Mode(3), &IterationOptions::default()).unwrap();
        let rh = matrix_iteration(&k, &m, Target::Highest, &IterationOptions::default()).unwrap();
        assert!(close(r3.omega, rh.omega, 1e-8), "{} {}", r3.omega, rh.omega);
        let exact = pencil_w2(&k, &m).unwrap();
        assert!(close(rh.omega, exact[2].sqrt(), 1e-8));
    }

    #[test]
    fn user_start_orthogonal_to_the_target_is_an_error_not_a_mislabel() {
        let (a, m) = sp550();
        let k = flexibility(&a).unwrap();
        let opts = IterationOptions {
            start: Some(vec![1.0, 1.0, 1.0]),
            ..Default::default()
        };
        let e = matrix_iteration(&k, &m, Target::Mode(2), &opts).unwrap_err();
        assert!(e.contains("no component"), "{e}");
    }

    #[test]
    fn bad_targets_and_inputs_are_errors() {
        let (k, m, _) = sp526();
        let d = IterationOptions::default();
        assert!(matrix_iteration(&k, &m, Target::Mode(0), &d).is_err());
        assert!(matrix_iteration(&k, &m, Target::Mode(4), &d).is_err());
        let short = IterationOptions {
            start: Some(vec![1.0]),
            ..Default::default()
        };
        assert!(matrix_iteration(&k, &m, Target::Lowest, &short).is_err());
        let outside = IterationOptions {
            normalize: 3,
            ..Default::default()
        };
        assert!(matrix_iteration(&k, &m, Target::Lowest, &outside).is_err());
        // Free-free chain: singular K.
        let kf = mat(&[&[1.0, -1.0], &[-1.0, 1.0]]);
        let e = matrix_iteration(&kf, &diag(&[1.0, 1.0]), Target::Lowest, &d).unwrap_err();
        assert!(e.contains("singular stiffness: a rigid-body mode"), "{e}");
    }

    #[test]
    fn holzer_two_disks_free_free() {
        let r = holzer(&[0.5, 1.5], &[3000.0], HolzerEnd::Free, 0.0, 200.0, 200).unwrap();
        assert_eq!(r.roots.len(), 2);
        assert_eq!(r.roots[0], 0.0);
        let exact = (3000.0f64 * 2.0 / 0.75).sqrt();
        assert!(close(r.roots[1], exact, 1e-9 * exact), "{}", r.roots[1]);
        assert!(close(exact, 89.443, 5e-4));
        // The table at the root: theta_2 = 1 - w^2 J1 / k and the torque past station 2 ~ 0.
        let t = &r.tables[1];
        assert_eq!(t.len(), 2);
        assert!(close(t[1].angle, 1.0 - 8000.0 * 0.5 / 3000.0, 1e-8));
        assert!(t[1].torque.abs() < 1e-6);
        assert_eq!(t[0].stiffness, Some(3000.0));
        assert_eq!(t[1].stiffness, None);
        assert_eq!(r.scan.len(), 201);
    }

    #[test]
    fn holzer_sp544_three_rotors() {
        let r = holzer(
            &[2.5, 4.5, 2.8],
            &[1.6965e5, 4.0212e5],
            HolzerEnd::Free,
            0.0,
            700.0,
            700,
        )
        .unwrap();
        assert_eq!(r.roots.len(), 3, "{:?}", r.roots);
        assert_eq!(r.roots[0], 0.0);
        assert!(close(r.roots[1], 288.24, 0.001 * 288.24), "{}", r.roots[1]);
        assert!(close(r.roots[2], 505.42, 0.001 * 505.42), "{}", r.roots[2]);
        // Cross-check against the eigenvalues of the same chain as K, M.
        let (k1, k2) = (1.6965e5, 4.0212e5);
        let k = mat(&[&[k1, -k1, 0.0], &[-k1, k1 + k2, -k2], &[0.0, -k2, k2]]);
        let w2 = pencil_w2(&k, &diag(&[2.5, 4.5, 2.8])).unwrap();
        assert!(close(r.roots[1], w2[1].sqrt(), 1e-6 * r.roots[1]));
        assert!(close(r.roots[2], w2[2].sqrt(), 1e-6 * r.roots[2]));
    }

    #[test]
    fn holzer_fixed_end_single_mass() {
        // J -k- ground: w = sqrt(k/J), the angle beyond the spring vanishes there.
        let r = holzer(&[2.0], &[50.0], HolzerEnd::Fixed, 0.0, 10.0, 10).unwrap();
        assert_eq!(r.roots.len(), 1);
        assert!(close(r.roots[0], 5.0, 1e-10));
        assert!(holzer(&[2.0], &[], HolzerEnd::Fixed, 0.0, 10.0, 10).is_err());
        assert!(holzer(&[2.0, 1.0], &[1.0, 1.0], HolzerEnd::Free, 0.0, 10.0, 10).is_err());
    }

    #[test]
    fn dunkerley_below_rayleigh_above_sp526() {
        let (k, m, a) = sp526();
        let w1 = 1.0 / (3.0 + 5f64.sqrt()).sqrt();
        let wd = dunkerley(&a, &m);
        // trace(A M) = 1 + 3 + 2.5 = 6.5
        assert!(close(wd, 1.0 / 6.5f64.sqrt(), 1e-12));
        assert!(wd < w1);
        let (wr, x) = rayleigh(&k, &m, None).unwrap();
        // The static deflection is iterate 1 of the matrix iteration: 0.4418, 1.1 % high.
        assert!(wr > w1 && wr < w1 * 1.02, "{wr} vs {w1}");
        // The static deflection under weights (g = 1): A M 1 = row sums of D.
        assert_vec(&x, &[2.5, 5.5, 6.5], 1e-12);
        let exact = [1.0, (3.0 + 5f64.sqrt()) / 2.0, 1.0 + 5f64.sqrt()];
        let (we, _) = rayleigh(&k, &m, Some(&exact)).unwrap();
        assert!(close(we, w1, 1e-12));
        assert!(dunkerley(&a, &Mat::<f64>::zeros(2, 2)).is_nan());
    }

    #[test]
    fn sp524_characteristic_polynomial() {
        let (mass, kk) = (5.0, 2000.0);
        let k = mat(&[&[2.0 * kk, -kk], &[-kk, 2.0 * kk]]);
        let m = diag(&[mass, mass]);
        let c = characteristic_polynomial(&k, &m).unwrap();
        assert_vec(&c, &[25.0, -40000.0, 1.2e7], 1e-6);
        // An odd order keeps the sign of det(K - lambda M): 1x1 gives [-m, k].
        let c1 = characteristic_polynomial(&mat(&[&[7.0]]), &mat(&[&[2.0]])).unwrap();
        assert_vec(&c1, &[-2.0, 7.0], 1e-12);
        // SP 5.26, cubic: check against det(K - lambda M) at a few lambdas.
        let (k3, m3, _) = sp526();
        let c3 = characteristic_polynomial(&k3, &m3).unwrap();
        for lambda in [0.0, 0.3, 1.7, 4.0] {
            let p = c3.iter().fold(0.0, |acc, ci| acc * lambda + ci);
            let direct = determinant(&Mat::from_fn(3, 3, |i, j| k3[(i, j)] - lambda * m3[(i, j)]));
            assert!(close(p, direct, 1e-10), "{p} vs {direct}");
        }
    }

    #[test]
    fn sp521_flexibility() {
        let kk = 1000.0;
        let k = mat(&[
            &[3.0 * kk, -2.0 * kk, 0.0],
            &[-2.0 * kk, 3.0 * kk, -kk],
            &[0.0, -kk, kk],
        ]);
        let a = flexibility(&k).unwrap();
        let want = Mat::from_fn(3, 3, |i, j| {
            [[1.0, 1.0, 1.0], [1.0, 1.5, 1.5], [1.0, 1.5, 2.5]][i][j] / kk
        });
        assert_mat(&a, &want, 1e-15);
    }

    #[test]
    fn sp523_singular_stiffness_gives_the_rigid_body_mode() {
        let k = mat(&[
            &[1000.0, -100.0, 0.0],
            &[-100.0, 50.0, -200.0],
            &[0.0, -200.0, 1000.0],
        ]);
        let mode = flexibility(&k).unwrap_err();
        assert_vec(&mode, &[0.1, 1.0, 0.2], 1e-10);
    }

    #[test]
    fn orthogonality_of_sp526_modes() {
        let (k, m, _) = sp526();
        let shapes: Vec<Vec<f64>> = (1..=3)
            .map(|j| {
                matrix_iteration(&k, &m, Target::Mode(j), &IterationOptions::default())
                    .unwrap()
                    .shape
            })
            .collect();
        let (pm, pk) = orthogonality(&k, &m, &shapes);
        for i in 0..3 {
            assert!(pm[(i, i)] > 0.0);
            for j in 0..3 {
                if i != j {
                    assert!(
                        pm[(i, j)].abs() < 1e-7 * pm[(i, i)],
                        "M {i} {j}: {}",
                        pm[(i, j)]
                    );
                    assert!(
                        pk[(i, j)].abs() < 1e-7 * pk[(i, i)],
                        "K {i} {j}: {}",
                        pk[(i, j)]
                    );
                }
            }
        }
        // Modal stiffness over modal mass is w^2.
        let w2 = pencil_w2(&k, &m).unwrap();
        for i in 0..3 {
            assert!(close(pk[(i, i)] / pm[(i, i)], w2[i], 1e-8 * w2[i].max(1.0)));
        }
    }
}
