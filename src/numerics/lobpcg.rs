//! The lowest eigenpairs of K x = lambda M x by LOBPCG, the locally optimal block
//! preconditioned conjugate gradient (Knyazev, SIAM J. Sci. Comput. 23(2), 2001), with the
//! basis kept M-orthonormal block by block as Hetmaniuk & Lehoucq advise (Basis selection
//! in LOBPCG, J. Comput. Phys. 218, 2006): W against X and P, P against X through the small
//! Rayleigh-Ritz coefficients.
//!
//! Why this and not shift-invert Lanczos for a fine beam mesh: shift-invert needs
//! (K - sigma M)^-1 applied exactly, and the assembled K of a mesh of n Hermite elements
//! is exact only to about eps n^4 of its lowest eigenvalue (each element's rigid-body null
//! space is lost when its entries are rounded and summed), so at 10^5 coordinates it is not
//! even positive definite. LOBPCG needs K only as a product, which the caller computes
//! element by element in strain form (accurate to about eps n), and uses the factorization
//! only as a preconditioner T ~ K^-1, where an error on a few low modes costs iterations,
//! not accuracy: the Rayleigh-Ritz step over [X, W, P] takes care of them.
//!
//! Only closures reach the matrices, so this module knows no storage and no model.

use crate::numerics::dense;
use faer::linalg::matmul::matmul;
use faer::prelude::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

#[derive(Clone, Debug, PartialEq)]
pub enum LobpcgError {
    /// Fewer than the pairs asked for met the tolerance within the iterations allowed.
    NotConverged {
        converged: usize,
        iterations: usize,
        worst: f64,
    },
    /// A block lost its rank beyond repair, or a product stopped being finite.
    Breakdown(String),
}

impl std::fmt::Display for LobpcgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LobpcgError::NotConverged {
                converged,
                iterations,
                worst,
            } => write!(
                f,
                "only {converged} eigenpairs converged in {iterations} LOBPCG iterations \
                 (largest relative residual {worst:.1e})"
            ),
            LobpcgError::Breakdown(s) => write!(f, "the LOBPCG iteration broke down: {s}"),
        }
    }
}

/// What the iteration is asked for.
#[derive(Clone, Copy, Debug)]
pub struct Settings {
    /// The pairs wanted, lowest first.
    pub count: usize,
    /// Extra vectors carried in the block: they speed the last wanted pairs and give the
    /// next eigenvalue above them (`Pairs::next`).
    pub guard: usize,
    /// A pair is converged when r^T T r <= tol^2 (|lambda| + floor) x^T M x, r = K x -
    /// lambda M x, floor a millionth of the block's largest lambda (so that a rigid-body
    /// mode, lambda = 0, has a scale): the relative error of lambda is then about tol^2.
    pub tol: f64,
    pub max_iter: usize,
}

pub struct Pairs {
    /// Rayleigh-Ritz values, ascending, `count` of them.
    pub lambdas: Vec<f64>,
    /// M-orthonormal vectors, parallel to `lambdas`.
    pub vectors: Vec<Vec<f64>>,
    /// The first guard pair: its Ritz value (an upper bound of eigenvalue count + 1) and
    /// its relative residual. None when the block has no guard.
    pub next: Option<(f64, f64)>,
    pub iterations: usize,
}

/// A guard pair is close enough to bound the next eigenvalue when its residual is below
/// this (its Ritz value is then within about its square of the eigenvalue, relatively).
const GUARD_TOL: f64 = 1e-3;
/// A residual that has not halved in `STALL` iterations is at the noise of the products;
/// below `STALL_TOL` its pair is accepted there.
const STALL: usize = 3;
const STALL_TOL: f64 = 1e-5;
/// The block has diverged when its worst wanted residual grows this much past its best.
const DIVERGED: f64 = 1e3;

/// A block operator, y_c = A x_c for every column c: the caller's K and M. One call
/// takes a thread's band of columns, and the operator chooses how to sweep them.
pub trait BlockOp: Fn(&[&[f64]], &mut [&mut [f64]]) + Sync {}
impl<F: Fn(&[&[f64]], &mut [&mut [f64]]) + Sync> BlockOp for F {}

/// A block operator from one that works a column at a time.
pub fn columns(f: impl Fn(&[f64], &mut [f64]) + Sync) -> impl BlockOp {
    move |x: &[&[f64]], y: &mut [&mut [f64]]| {
        for (xc, yc) in x.iter().zip(y.iter_mut()) {
            f(xc, yc);
        }
    }
}

/// F applied to every column of a block.
fn apply(f: &impl BlockOp, x: &Mat<f64>) -> Mat<f64> {
    let mut y = Mat::zeros(x.nrows(), x.ncols());
    apply_cols(f, x.as_ref(), y.as_mut());
    y
}

/// y = F x, the columns shared out among the threads a band each.
fn apply_cols(f: &impl BlockOp, x: MatRef<'_, f64>, y: MatMut<'_, f64>) {
    use rayon::prelude::*;
    let threads = rayon::current_num_threads().min(y.ncols()).max(1);
    if threads == 1 {
        apply_band(f, x, y);
        return;
    }
    x.par_col_partition(threads)
        .zip(y.par_col_partition_mut(threads))
        .for_each(|(xb, yb)| apply_band(f, xb, yb));
}

fn apply_band(f: &impl BlockOp, x: MatRef<'_, f64>, mut y: MatMut<'_, f64>) {
    // Every block here is a faer matrix or a band of its columns, so each column is
    // contiguous; a strided view would be copied.
    if x.row_stride() != 1 || y.row_stride() != 1 {
        let xo = x.to_owned();
        let mut yo = Mat::zeros(y.nrows(), y.ncols());
        apply_band(f, xo.as_ref(), yo.as_mut());
        y.copy_from(&yo);
        return;
    }
    let xs: Vec<&[f64]> = (0..x.ncols())
        .filter_map(|j| x.col(j).try_as_col_major().map(|c| c.as_slice()))
        .collect();
    let mut ys: Vec<&mut [f64]> = y
        .col_iter_mut()
        .filter_map(|c| c.try_as_col_major_mut().map(|c| c.as_slice_mut()))
        .collect();
    f(&xs, &mut ys);
}

fn finite(x: MatRef<'_, f64>) -> bool {
    (0..x.ncols()).all(|j| x.col(j).iter().all(|v| v.is_finite()))
}

/// Rows per piece of a block where the work is split by rows.
const ROW_PIECE: usize = 2048;

/// The sum over pieces of rows of `piece(a_rows, b_rows, c)`, each writing a p x q
/// product into a zeroed c, the pieces shared among the threads: a product of two tall,
/// narrow blocks has too small an output for the matrix product to share out.
fn sum_by_rows(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    (p, q): (usize, usize),
    piece: impl Fn(MatRef<'_, f64>, MatRef<'_, f64>, MatMut<'_, f64>) + Sync,
) -> Mat<f64> {
    use rayon::prelude::*;
    let n = a.nrows();
    let mut c = Mat::zeros(p, q);
    if n == 0 || p == 0 || q == 0 {
        return c;
    }
    let pieces = rayon::current_num_threads()
        .min(n.div_ceil(ROW_PIECE))
        .max(1);
    let partial = |(a, b): (MatRef<'_, f64>, MatRef<'_, f64>)| {
        let mut c = Mat::zeros(p, q);
        piece(a, b, c.as_mut());
        c
    };
    if pieces == 1 {
        return partial((a, b));
    }
    let sums: Vec<Mat<f64>> = a
        .par_row_partition(pieces)
        .zip(b.par_row_partition(pieces))
        .map(partial)
        .collect();
    for part in &sums {
        c += part;
    }
    c
}

/// A^T B.
fn gram(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    sum_by_rows(a, b, (a.ncols(), b.ncols()), |a, b, c| {
        matmul(c, Accum::Replace, a.transpose(), b, 1.0, Par::Seq)
    })
}

/// A^T B for A^T B symmetric in exact arithmetic (a Gram matrix of a basis and its K or
/// M product): the upper triangle computed and mirrored.
fn gram_symmetric(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    use faer::linalg::matmul::triangular::{matmul as tri_matmul, BlockStructure};
    let p = a.ncols();
    let c = sum_by_rows(a, b, (p, p), |a, b, c| {
        tri_matmul(
            c,
            BlockStructure::TriangularUpper,
            Accum::Replace,
            a.transpose(),
            BlockStructure::Rectangular,
            b,
            BlockStructure::Rectangular,
            1.0,
            Par::Seq,
        )
    });
    Mat::from_fn(p, p, |i, j| c[(i.min(j), i.max(j))])
}

/// The columns `at ..` of `buf` set to buf[:, from .. from + c.nrows()] C, in place: each
/// row of the result needs only the same row of `buf`, so the rows are done a piece at a
/// time (in parallel), each piece's product made in a small buffer before it is written
/// back. The result may overlap the columns it is made from.
fn recombine(buf: MatMut<'_, f64>, from: usize, c: MatRef<'_, f64>, at: usize) {
    let used = c.nrows();
    use rayon::prelude::*;
    let out = c.ncols();
    if out == 0 {
        return;
    }
    buf.par_row_chunks_mut(ROW_PIECE).for_each_init(
        || Mat::<f64>::zeros(ROW_PIECE, out),
        |tmp, rows| {
            let k = rows.nrows();
            let mut t = tmp.as_mut().subrows_mut(0, k);
            matmul(
                t.rb_mut(),
                Accum::Replace,
                rows.rb().subcols(from, used),
                c,
                1.0,
                Par::Seq,
            );
            rows.subcols_mut(at, out).copy_from(t.rb());
        },
    );
}

/// dst = alpha a c (`Accum::Replace`) or dst += alpha a c (`Accum::Add`), in parallel.
fn combine(dst: MatMut<'_, f64>, a: MatRef<'_, f64>, c: MatRef<'_, f64>, alpha: f64, accum: Accum) {
    if dst.ncols() == 0 {
        return;
    }
    if a.ncols() == 0 {
        if matches!(accum, Accum::Replace) {
            let mut dst = dst;
            dst.fill(0.0);
        }
        return;
    }
    matmul(dst, accum, a, c, alpha, Par::rayon(0));
}

/// M-orthonormal vectors known beforehand (the deflated ones) with their M products.
struct Block {
    v: Mat<f64>,
    m: Mat<f64>,
}

impl Block {
    fn empty(n: usize) -> Block {
        Block {
            v: Mat::zeros(n, 0),
            m: Mat::zeros(n, 0),
        }
    }

    fn cols(&self) -> usize {
        self.v.ncols()
    }
}

/// The transformation Q that makes the columns of X orthonormal in the Gram matrix
/// G = X^T M X (singular value QR, Stathopoulos & Wu, SIAM J. Sci. Comput. 23(6), 2002):
/// with D = diag(G)^-1/2 and D G D = V Theta V^T, Q = D V Theta^-1/2, dropping the
/// directions whose Theta is below `drop` of the largest (a block that lost rank).
fn svqb(g: &Mat<f64>, drop: f64) -> Result<Mat<f64>, LobpcgError> {
    let s = g.nrows();
    if s == 0 {
        return Ok(Mat::zeros(0, 0));
    }
    let d: Vec<f64> = (0..s)
        .map(|i| {
            let v = g[(i, i)];
            if v > 0.0 && v.is_finite() {
                1.0 / v.sqrt()
            } else {
                0.0
            }
        })
        .collect();
    let scaled = Mat::from_fn(s, s, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]) * d[i] * d[j]);
    let (theta, v) = dense::symmetric_eigen(&scaled)
        .map_err(|_| LobpcgError::Breakdown("the Gram matrix has no eigen-decomposition".into()))?;
    let top = theta.iter().fold(0.0f64, |m, t| m.max(*t));
    let keep: Vec<usize> = (0..s).filter(|&k| theta[k] > drop * top).collect();
    Ok(Mat::from_fn(s, keep.len(), |i, j| {
        d[i] * v[(i, keep[j])] / theta[keep[j]].sqrt()
    }))
}

/// Eigenpairs already known (a free structure's rigid-body modes): M-orthonormal vectors
/// `v`, their M products `m`, and their Rayleigh quotients. The iteration works in the
/// M-orthogonal complement of `v`.
pub struct Deflation {
    pub v: Mat<f64>,
    pub m: Mat<f64>,
    pub lambdas: Vec<f64>,
}

impl Deflation {
    pub fn cols(&self) -> usize {
        self.v.ncols()
    }
}

/// A deterministic block, every component nonzero (a fixed-seed LCG).
fn random_block(n: usize, m: usize, seed: u64) -> Mat<f64> {
    let mut x = Mat::zeros(n, m);
    fill_random(x.as_mut(), seed);
    x
}

fn fill_random(mut x: MatMut<'_, f64>, seed: u64) {
    let mut state = seed;
    for j in 0..x.ncols() {
        for v in x.rb_mut().col_mut(j).iter_mut() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *v = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
    }
}

/// The eigenpairs with lambda <= `below` of a pencil whose preconditioner is T = (K +
/// tau M)^-1 with `below` far under tau (a singular K made definite by a small shift): T M
/// amplifies them by 1/tau against at most 1/lambda_elastic for the rest, so two steps of
/// T M on a random block of `width` columns leave them to about (tau/lambda_elastic)^2,
/// and a Rayleigh-Ritz step with the accurate K separates them. The caller widens the
/// block when every column comes back (the space may be larger).
pub fn near_null_space(
    n: usize,
    width: usize,
    below: f64,
    k_mul: impl BlockOp,
    m_mul: impl BlockOp,
    precond: impl Fn(MatMut<'_, f64>),
) -> Result<Deflation, LobpcgError> {
    let width = width.min(n);
    let mut v = random_block(n, width, 0x9E37_79B9_7F4A_7C15);
    for _ in 0..2 {
        let mut mv = apply(&m_mul, &v);
        precond(mv.as_mut());
        v = mv;
        // Keep the columns' scales apart from the solve's growth (1/tau per step).
        let mv = apply(&m_mul, &v);
        let q = svqb(&gram(v.as_ref(), mv.as_ref()), 1e-14)?;
        v = &v * &q;
    }
    let mv = apply(&m_mul, &v);
    let kv = apply(&k_mul, &v);
    let cols = v.ncols();
    let h = gram_symmetric(v.as_ref(), kv.as_ref());
    let g = gram_symmetric(v.as_ref(), mv.as_ref());
    let (theta, z) = small_ritz(&h, &g, cols)?;
    let keep: Vec<usize> = (0..cols).filter(|&j| theta[j] <= below).collect();
    let zk = Mat::from_fn(cols, keep.len(), |i, j| z[(i, keep[j])]);
    Ok(Deflation {
        v: &v * &zk,
        m: &mv * &zk,
        lambdas: keep.iter().map(|&j| theta[j]).collect(),
    })
}

/// The `settings.count` lowest eigenpairs of K x = lambda M x, M positive definite, K
/// symmetric positive semidefinite as applied by `k_mul`; `precond` applies T ~ K^-1 (any
/// symmetric positive definite approximation) in place to every column of a block.
/// With `deflation`, the pairs are those of the M-orthogonal complement of its vectors
/// (residuals and new directions are projected onto it, so T's large weight on those
/// directions, 1/tau for a free structure's rigid-body modes, never enters).
/// `k_mul` and `m_mul` are applied to the columns of a block in parallel.
pub fn smallest(
    n: usize,
    settings: Settings,
    deflation: Option<&Deflation>,
    k_mul: impl BlockOp,
    m_mul: impl BlockOp,
    precond: impl Fn(MatMut<'_, f64>),
) -> Result<Pairs, LobpcgError> {
    let locked = match deflation {
        Some(d) => Block {
            v: d.v.clone(),
            m: d.m.clone(),
        },
        None => Block::empty(n),
    };
    let n_free = n.saturating_sub(locked.cols());
    let count = settings.count.min(n_free);
    let m = (count + settings.guard).min(n_free);
    if count == 0 {
        return Ok(Pairs {
            lambdas: Vec::new(),
            vectors: Vec::new(),
            next: None,
            iterations: 0,
        });
    }
    // Every block of the iteration lives in these, allocated once: the basis S = [X | P |
    // W] with its K and M products, 3 m columns each. The residuals R and T R are made
    // where W and M W will be (those columns are free until then), and combinations in
    // place (`recombine`), so no iteration allocates a block (at 10^5 coordinates a fresh
    // block costs more in page faults than the products made in it).
    let mut s = Basis::new(n, 3 * m);
    let mut lambda = s.start(&locked, &k_mul, &m_mul, &precond)?;

    let mut iterations = 0;
    // Per iteration and pair: (r^T T r / x^T M x, |lambda|). The floor shrinks as the
    // block's largest Ritz value falls (every Ritz value only decreases), which alone
    // would raise a rigid-body pair's rho; the stall and divergence tests therefore read
    // the history at the current floor, never residuals measured against older ones.
    let mut history: Vec<Vec<(f64, f64)>> = Vec::new();
    loop {
        // Residuals R = K X - M X Lambda, measured in the norm of the preconditioner:
        // rho^2 = r^T T r / ((|lambda| + floor) x^T M x). T ~ K^-1 weighs a residual as
        // the energy of the correction it asks for, so the round-off of a stored vector
        // (which K amplifies by up to its largest eigenvalue: of order 1 in the 2-norm for a
        // beam mesh of 10^4 elements) does not count, and rho^2 bounds the relative error
        // of lambda.
        let floor = 1e-6 * lambda.iter().fold(0.0f64, |s, l| s.max(l.abs()));
        let at = s.x + s.p;
        let raw: Vec<(f64, f64)> = {
            let (vx, vw) = s.v.as_mut().split_at_col_mut(at);
            let (mx, mw) = s.m.as_mut().split_at_col_mut(at);
            let (mut r, mut tr) = (mw.subcols_mut(0, m), vw.subcols_mut(0, m));
            r.copy_from(s.k.as_ref().subcols(0, m));
            for (j, l) in lambda.iter().enumerate() {
                for i in 0..n {
                    r[(i, j)] -= l * mx[(i, j)];
                }
            }
            // R - M Y (Y^T R): the part of a residual in the complement of the deflated
            // vectors (in exact arithmetic all of it; in floating point the rest is noise
            // that T would amplify).
            project_along(r.rb_mut(), None, &locked);
            tr.copy_from(r.rb());
            precond(tr.rb_mut());
            (0..m)
                .map(|j| {
                    let rtr: f64 = r.rb().col(j).transpose() * tr.rb().col(j);
                    let xmx: f64 = vx.rb().col(j).transpose() * mx.rb().col(j);
                    let ratio = if xmx > 0.0 && rtr.is_finite() {
                        rtr.abs() / xmx
                    } else {
                        f64::INFINITY
                    };
                    (ratio, lambda[j].abs())
                })
                .collect()
        };
        history.push(raw);
        let rho_at = |k: usize, j: usize| {
            let (ratio, l) = history[k][j];
            let scale = l + floor;
            if scale > 0.0 {
                (ratio / scale).sqrt()
            } else {
                f64::INFINITY
            }
        };
        let now = history.len() - 1;
        let rho: Vec<f64> = (0..m).map(|j| rho_at(now, j)).collect();
        let stalled =
            |j: usize| now >= STALL && rho[j] <= STALL_TOL && rho[j] > 0.5 * rho_at(now - STALL, j);
        let done: Vec<bool> = (0..m)
            .map(|j| rho[j] <= settings.tol || stalled(j))
            .collect();
        let worst_at = |k: usize| (0..count).fold(0.0f64, |s, j| s.max(rho_at(k, j)));
        let worst = worst_at(now);
        let best = (0..=now).map(worst_at).fold(f64::INFINITY, f64::min);
        if worst > DIVERGED * best {
            return Err(LobpcgError::Breakdown(format!(
                "the residuals grew from {best:.1e} to {worst:.1e}"
            )));
        }
        let wanted_done = done[..count].iter().all(|d| *d);
        let guard_done = m == count || rho[count] <= GUARD_TOL;
        if wanted_done && guard_done {
            let next = (m > count).then(|| (lambda[count], rho[count]));
            return Ok(Pairs {
                lambdas: lambda[..count].to_vec(),
                vectors: (0..count).map(|j| s.v.col_as_slice(j).to_vec()).collect(),
                next,
                iterations,
            });
        }
        if iterations >= settings.max_iter {
            return Err(LobpcgError::NotConverged {
                converged: done[..count].iter().filter(|d| **d).count(),
                iterations,
                worst,
            });
        }
        iterations += 1;

        // W = T R on the columns still moving (soft locking: the others stay in X, and
        // take part in the Rayleigh-Ritz step, but get no new direction).
        let active: Vec<usize> = (0..m)
            .filter(|&j| !done[j] || (j >= count && rho[j] > GUARD_TOL))
            .collect();
        // W: the active columns of T R, moved left within W's columns (in order, so a
        // column is read before it is written over).
        for (c, &j) in active.iter().enumerate() {
            if c != j {
                let (left, right) = s.v.as_mut().split_at_col_mut(at + j);
                left.col_mut(at + c).copy_from(right.col(0));
            }
        }
        s.w = active.len();
        s.m_of_w(&m_mul);
        // Project, orthonormalize, and project again only where the first pass left
        // components above round-off (twice is enough: Parlett, sec. 6.9).
        s.orthonormalize_w(&locked)?;
        if s.w_left(&locked) > 1e-12 {
            s.orthonormalize_w(&locked)?;
        }
        s.k_of_w(&k_mul)?;

        // Rayleigh-Ritz over S, nearly M-orthonormal: the small generalized problem takes
        // the Gram matrix as computed, so round-off in S costs nothing. P dependent on
        // [X | W] (its Gram not definite) is dropped: a restart.
        let (h, g) = s.grams();
        let used = s.used();
        let (theta, z) = match small_ritz(&h, &g, m) {
            Ok(v) => v,
            Err(_) if s.p > 0 => {
                // Without P: the rows and columns of X and W only, Z zero on P's rows.
                let keep: Vec<usize> = (0..s.x).chain(s.x + s.p..used).collect();
                let sub = |a: &Mat<f64>| {
                    Mat::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])])
                };
                let (theta, zk) = small_ritz(&sub(&h), &sub(&g), m)?;
                let mut z = Mat::zeros(used, m);
                for (a, &i) in keep.iter().enumerate() {
                    for j in 0..m {
                        z[(i, j)] = zk[(a, j)];
                    }
                }
                (theta, z)
            }
            Err(e) => return Err(e),
        };
        // P: the new X without its old-X part (those rows of Z zeroed), made orthonormal
        // to the new X in the Gram of S.
        let nx = s.x;
        let mut y = Mat::from_fn(used, m, |i, j| if i < nx { 0.0 } else { z[(i, j)] });
        let gz = &g * &z;
        let c = gz.transpose() * &y;
        y -= &z * &c;
        let qy = svqb(&(y.transpose() * &g * &y), 1e-12)?;
        let y = &y * &qy;
        let np = y.ncols();
        // [X' | P'] = S [Z | Y]; K X' and K P' afresh rather than combined: the
        // residuals, and so the convergence test, are then those of the vectors
        // themselves, free of the cancellation a combination of large K W columns leaves
        // (combined, K P' lost the lowest eigenvalue of a fine mesh beside a heavy mass).
        let zy = Mat::from_fn(
            used,
            m + np,
            |i, j| {
                if j < m {
                    z[(i, j)]
                } else {
                    y[(i, j - m)]
                }
            },
        );
        recombine(s.v.as_mut(), 0, zy.as_ref(), 0);
        recombine(s.m.as_mut(), 0, zy.as_ref(), 0);
        apply_cols(
            &k_mul,
            s.v.as_ref().subcols(0, m + np),
            s.k.as_mut().subcols_mut(0, m + np),
        );
        s.x = m;
        s.p = np;
        s.w = 0;
        lambda = theta;
    }
}

/// The basis S = [X | P | W] of the iteration, with its K and M products, each in one
/// buffer: the Gram matrices and the update are then one product each over the whole
/// basis.
struct Basis {
    v: Mat<f64>,
    k: Mat<f64>,
    m: Mat<f64>,
    /// Columns of X (from 0), P (after X) and W (after P).
    x: usize,
    p: usize,
    w: usize,
}

impl Basis {
    fn new(n: usize, cap: usize) -> Basis {
        Basis {
            v: Mat::zeros(n, cap),
            k: Mat::zeros(n, cap),
            m: Mat::zeros(n, cap),
            x: 0,
            p: 0,
            w: 0,
        }
    }

    fn used(&self) -> usize {
        self.x + self.p + self.w
    }

    /// The first X (m columns): a deterministic random block smoothed twice by T M, so
    /// that it starts near the low modes, in the complement of the deflated vectors, and
    /// its Ritz values. The raw block waits in P's columns, empty until the first update.
    fn start(
        &mut self,
        locked: &Block,
        k_mul: &impl BlockOp,
        m_mul: &impl BlockOp,
        precond: &impl Fn(MatMut<'_, f64>),
    ) -> Result<Vec<f64>, LobpcgError> {
        let m = self.v.ncols() / 3;
        {
            let raw = self.v.as_mut().subcols_mut(m, m);
            fill_random(raw, 0x2545_F491_4F6C_DD1D);
            apply_cols(
                m_mul,
                self.v.as_ref().subcols(m, m),
                self.m.as_mut().subcols_mut(m, m),
            );
            project_along(
                self.v.as_mut().subcols_mut(m, m),
                Some(self.m.as_mut().subcols_mut(m, m)),
                locked,
            );
        }
        // T M raw, in W's place with X and P empty.
        self.x = 0;
        self.p = 0;
        self.w = m;
        self.smooth(m, locked, m_mul, precond);
        // A second step of T M, from the first made orthonormal (two steps take a
        // clamped 10,000-element beam from 4 iterations to 3, a free one from 3 to 2).
        self.orthonormalize_w(locked)?;
        if self.w == m {
            self.smooth(0, locked, m_mul, precond);
        }
        // The smoothed columns are nearly parallel: orthonormalize before K is applied,
        // since K of a combination with large cancelling coefficients loses the accuracy
        // of K x.
        self.orthonormalize_w(locked)?;
        if self.w < m {
            // A preconditioner dominated by a few directions (a free structure's
            // rigid-body modes under a tiny shift, when not deflated) collapses the block
            // onto them: start unsmoothed.
            let (v, raw) = self.v.as_mut().split_at_col_mut(m);
            let mut v = v;
            v.copy_from(raw.rb().subcols(0, m));
            let (mv, m_raw) = self.m.as_mut().split_at_col_mut(m);
            let mut mv = mv;
            mv.copy_from(m_raw.rb().subcols(0, m));
            self.w = m;
            self.orthonormalize_w(locked)?;
            if self.w < m {
                return Err(LobpcgError::Breakdown(
                    "the starting block is rank-deficient".into(),
                ));
            }
        }
        self.k_of_w(k_mul)?;
        let (h, g) = self.grams();
        let (lambda, z) = small_ritz(&h, &g, m)?;
        for buf in [&mut self.v, &mut self.k, &mut self.m] {
            recombine(buf.as_mut(), 0, z.as_ref(), 0);
        }
        self.x = m;
        self.w = 0;
        Ok(lambda)
    }

    /// One step of T M on the start block: its m columns (from 0) set to T applied to the
    /// M products in columns `from ..` (projected off the deflated vectors), and their M
    /// products made.
    fn smooth(
        &mut self,
        from: usize,
        locked: &Block,
        m_mul: &impl BlockOp,
        precond: &impl Fn(MatMut<'_, f64>),
    ) {
        let m = self.w;
        let mut v = self.v.as_mut().subcols_mut(0, m);
        v.copy_from(self.m.as_ref().subcols(from, m));
        project_along(v.rb_mut(), None, locked);
        precond(v);
        self.m_of_w(m_mul);
    }

    /// M W into W's columns of the M products.
    fn m_of_w(&mut self, m_mul: &impl BlockOp) {
        let (at, w) = (self.x + self.p, self.w);
        apply_cols(
            m_mul,
            self.v.as_ref().subcols(at, w),
            self.m.as_mut().subcols_mut(at, w),
        );
    }

    /// K W into W's columns of the K products; W's products must be finite.
    fn k_of_w(&mut self, k_mul: &impl BlockOp) -> Result<(), LobpcgError> {
        let (at, w) = (self.x + self.p, self.w);
        apply_cols(
            k_mul,
            self.v.as_ref().subcols(at, w),
            self.k.as_mut().subcols_mut(at, w),
        );
        if !finite(self.k.as_ref().subcols(at, w)) || !finite(self.m.as_ref().subcols(at, w)) {
            return Err(LobpcgError::Breakdown("a product is not finite".into()));
        }
        Ok(())
    }

    /// One pass: W made M-orthogonal to the locked vectors and to [X | P], then
    /// M-orthonormal (SVQB, dropping what lost rank), its M product carried along.
    fn orthonormalize_w(&mut self, locked: &Block) -> Result<(), LobpcgError> {
        let (xp, w) = (self.x + self.p, self.w);
        if w == 0 {
            return Ok(());
        }
        project_along(
            self.v.as_mut().subcols_mut(xp, w),
            Some(self.m.as_mut().subcols_mut(xp, w)),
            locked,
        );
        if xp > 0 {
            let c = gram(
                self.m.as_ref().subcols(0, xp),
                self.v.as_ref().subcols(xp, w),
            );
            for buf in [&mut self.v, &mut self.m] {
                let (done, rest) = buf.as_mut().split_at_col_mut(xp);
                combine(
                    rest.subcols_mut(0, w),
                    done.rb(),
                    c.as_ref(),
                    -1.0,
                    Accum::Add,
                );
            }
        }
        let q = svqb(
            &gram(
                self.v.as_ref().subcols(xp, w),
                self.m.as_ref().subcols(xp, w),
            ),
            1e-12,
        )?;
        // W Q in place.
        for buf in [&mut self.v, &mut self.m] {
            recombine(buf.as_mut(), xp, q.as_ref(), xp);
        }
        self.w = q.ncols();
        Ok(())
    }

    /// The largest M-component of W left along the locked vectors and [X | P].
    fn w_left(&self, locked: &Block) -> f64 {
        let (xp, w) = (self.x + self.p, self.w);
        if w == 0 {
            return 0.0;
        }
        let wv = self.v.as_ref().subcols(xp, w);
        let mut left = 0.0f64;
        if locked.cols() > 0 {
            left = left.max(gram(locked.m.as_ref(), wv).norm_max());
        }
        if xp > 0 {
            left = left.max(gram(self.m.as_ref().subcols(0, xp), wv).norm_max());
        }
        left
    }

    /// S^T K S and S^T M S over the columns in use.
    fn grams(&self) -> (Mat<f64>, Mat<f64>) {
        let used = self.used();
        let v = self.v.as_ref().subcols(0, used);
        (
            gram_symmetric(v, self.k.as_ref().subcols(0, used)),
            gram_symmetric(v, self.m.as_ref().subcols(0, used)),
        )
    }
}

/// Removes from `v` (and from its M product `mv`, when given) the M-components along the
/// M-orthonormal vectors of `along`: v - Y (Y^T M v), with M Y stored, as (M Y)^T v.
fn project_along(v: MatMut<'_, f64>, mv: Option<MatMut<'_, f64>>, along: &Block) {
    if along.cols() == 0 || v.ncols() == 0 {
        return;
    }
    match mv {
        Some(mv) => {
            let c = gram(along.m.as_ref(), v.rb());
            combine(v, along.v.as_ref(), c.as_ref(), -1.0, Accum::Add);
            combine(mv, along.m.as_ref(), c.as_ref(), -1.0, Accum::Add);
        }
        // A residual: r - M Y (Y^T r).
        None => {
            let c = gram(along.v.as_ref(), v.rb());
            combine(v, along.m.as_ref(), c.as_ref(), -1.0, Accum::Add);
        }
    }
}

/// The lowest `m` pairs of the small pencil (h, g): values and g-orthonormal vectors.
///
/// The eigenvalues of (h, g) carry errors of about eps times its largest Rayleigh
/// quotient, those of (g, h) (mu = 1/lambda) of about eps over its smallest. The columns'
/// own quotients q = h_ii / g_ii bound the two: a column far up the spectrum (T R on a
/// coordinate with almost no inertia, the slope of a fine mesh beside a heavy carried
/// mass, has q = 10^20 against 10^3 wanted) swamps the lowest lambda of (h, g), and a
/// near-null column (a rigid-body mode in the block) swamps the mu of (g, h). So the
/// form whose error is smaller at the m-th lowest quotient is solved: (h, g) when
/// eps q_max < eps q_m^2 / q_min, else (g, h) scaled to a unit diagonal of h.
fn small_ritz(h: &Mat<f64>, g: &Mat<f64>, m: usize) -> Result<(Vec<f64>, Mat<f64>), LobpcgError> {
    let k = h.nrows();
    let d: Vec<f64> = (0..k).map(|i| h[(i, i)]).collect();
    let mut q: Vec<f64> = (0..k).map(|i| h[(i, i)] / g[(i, i)]).collect();
    q.sort_by(f64::total_cmp);
    let inverse = k >= m
        && m > 0
        && q.iter().all(|x| *x > 0.0 && x.is_finite())
        && q[m - 1] * (q[m - 1] / q[0]) < q[k - 1];
    if inverse && d.iter().all(|x| *x > 0.0 && x.is_finite()) {
        let d: Vec<f64> = d.iter().map(|x| 1.0 / x.sqrt()).collect();
        let hs = Mat::from_fn(k, k, |i, j| h[(i, j)] * d[i] * d[j]);
        let gs = Mat::from_fn(k, k, |i, j| g[(i, j)] * d[i] * d[j]);
        if let Ok((mu, y)) = dense::generalized_symmetric(&gs, &hs) {
            // mu ascending: the largest m, largest first, are the lowest lambda = 1/mu.
            let top: Vec<usize> = (0..k).rev().take(m).collect();
            if top.len() == m && top.iter().all(|&j| mu[j] > 0.0 && mu[j].is_finite()) {
                let lambdas: Vec<f64> = top.iter().map(|&j| 1.0 / mu[j]).collect();
                // y^T hs y = 1, so y^T gs y = mu: z = D y / sqrt(mu) has z^T g z = 1.
                let z = Mat::from_fn(k, m, |i, c| d[i] * y[(i, top[c])] / mu[top[c]].sqrt());
                if lambdas.iter().all(|l| l.is_finite()) {
                    return Ok((lambdas, z));
                }
            }
        }
    }
    let (theta, z) = dense::generalized_symmetric(h, g)
        .map_err(|_| LobpcgError::Breakdown("the Gram matrix is not positive definite".into()))?;
    if theta.len() < m || theta.iter().any(|t| !t.is_finite()) {
        return Err(LobpcgError::Breakdown(
            "the Rayleigh-Ritz problem failed".into(),
        ));
    }
    Ok((
        theta[..m].to_vec(),
        Mat::from_fn(z.nrows(), m, |i, j| z[(i, j)]),
    ))
}

/// A block preconditioner from one that works a column at a time (for the tests).
#[cfg(test)]
fn columnwise(f: impl Fn(&mut [f64])) -> impl Fn(MatMut<'_, f64>) {
    move |mut b: MatMut<'_, f64>| {
        for j in 0..b.ncols() {
            let mut col: Vec<f64> = (0..b.nrows()).map(|i| b[(i, j)]).collect();
            f(&mut col);
            for (i, v) in col.into_iter().enumerate() {
                b[(i, j)] = v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = A x by the dense matrix, a column at a time.
    fn dense_mul(a: &Mat<f64>) -> impl BlockOp {
        let a = a.clone();
        columns(move |x: &[f64], y: &mut [f64]| {
            for (i, yi) in y.iter_mut().enumerate() {
                *yi = (0..a.ncols()).map(|j| a[(i, j)] * x[j]).sum();
            }
        })
    }

    /// The preconditioner A^-1, applied densely.
    fn dense_inverse(a: &Mat<f64>) -> impl Fn(MatMut<'_, f64>) {
        let inv = crate::numerics::dense::inverse(a).unwrap();
        columnwise(move |b: &mut [f64]| {
            let x: Vec<f64> = (0..b.len())
                .map(|i| (0..b.len()).map(|j| inv[(i, j)] * b[j]).sum())
                .collect();
            b.copy_from_slice(&x);
        })
    }

    /// A fixed-fixed chain of n unit masses on unit springs: lambda_k = 4 sin^2(k pi / (2(n+1))).
    #[test]
    fn chain_lowest_modes_match_the_closed_form() {
        let n = 400;
        let k_mul = |x: &[f64], y: &mut [f64]| {
            for i in 0..n {
                let l = if i > 0 { x[i - 1] } else { 0.0 };
                let r = if i + 1 < n { x[i + 1] } else { 0.0 };
                y[i] = 2.0 * x[i] - l - r;
            }
        };
        let m_mul = |x: &[f64], y: &mut [f64]| y.copy_from_slice(x);
        // An imperfect preconditioner: the inverse of K + a shift, by the Thomas algorithm.
        let shift = 1e-3;
        let precond_one = |b: &mut [f64]| {
            let mut c = vec![0.0; n];
            let mut d = b.to_vec();
            let diag = 2.0 + shift;
            c[0] = -1.0 / diag;
            d[0] /= diag;
            for i in 1..n {
                let den = diag + c[i - 1];
                c[i] = -1.0 / den;
                d[i] = (d[i] + d[i - 1]) / den;
            }
            for i in (0..n - 1).rev() {
                d[i] -= c[i] * d[i + 1];
            }
            b.copy_from_slice(&d);
        };
        let precond = columnwise(precond_one);
        let settings = Settings {
            count: 6,
            guard: 4,
            tol: 1e-10,
            max_iter: 200,
        };
        let pairs = smallest(n, settings, None, columns(k_mul), columns(m_mul), precond).unwrap();
        for (k, l) in pairs.lambdas.iter().enumerate() {
            let s = ((k + 1) as f64 * std::f64::consts::PI / (2.0 * (n + 1) as f64)).sin();
            let exact = 4.0 * s * s;
            assert!(
                (l - exact).abs() <= 1e-10 * exact,
                "mode {k}: {l} vs {exact}"
            );
        }
        let (next, _) = pairs.next.unwrap();
        let s = (7.0 * std::f64::consts::PI / (2.0 * (n + 1) as f64)).sin();
        assert!(next >= 4.0 * s * s * (1.0 - 1e-9));
        // M-orthonormal vectors.
        for a in 0..6 {
            for b in 0..6 {
                let d: f64 = pairs.vectors[a]
                    .iter()
                    .zip(&pairs.vectors[b])
                    .map(|(p, q)| p * q)
                    .sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((d - want).abs() < 1e-9, "{a} {b}: {d}");
            }
        }
    }

    /// A free-free chain of n unit masses (K singular): lambda_k = 4 sin^2(k pi / (2n)),
    /// k = 0..n-1. Preconditioned by (K + tau I)^-1 with tau far below lambda_1, as the
    /// mesh route does for a free structure: the rigid mode is found by `near_null_space`
    /// and deflated, and the elastic ones converge in its complement.
    #[test]
    fn a_deflated_free_chain_matches_the_closed_form() {
        let n = 300;
        let tau = 1e-9;
        let k_mul = move |x: &[f64], y: &mut [f64]| {
            for i in 0..n {
                let mut v = 0.0;
                if i > 0 {
                    v += x[i] - x[i - 1];
                }
                if i + 1 < n {
                    v += x[i] - x[i + 1];
                }
                y[i] = v;
            }
        };
        let m_mul = |x: &[f64], y: &mut [f64]| y.copy_from_slice(x);
        let precond_one = move |b: &mut [f64]| {
            // Thomas algorithm on K + tau I (diagonal 1 + tau at the ends, 2 + tau inside).
            let diag = |i: usize| {
                if i == 0 || i + 1 == n {
                    1.0 + tau
                } else {
                    2.0 + tau
                }
            };
            let mut c = vec![0.0; n];
            let mut d = b.to_vec();
            c[0] = -1.0 / diag(0);
            d[0] /= diag(0);
            for i in 1..n {
                let den = diag(i) + c[i - 1];
                c[i] = -1.0 / den;
                d[i] = (d[i] + d[i - 1]) / den;
            }
            for i in (0..n - 1).rev() {
                d[i] -= c[i] * d[i + 1];
            }
            b.copy_from_slice(&d);
        };
        let d = near_null_space(
            n,
            8,
            1e-6 * tau,
            columns(k_mul),
            columns(m_mul),
            columnwise(precond_one),
        )
        .unwrap();
        assert_eq!(d.cols(), 1, "one rigid mode: {:?}", d.lambdas);
        assert!(d.lambdas[0].abs() < 1e-14, "{:?}", d.lambdas);
        let settings = Settings {
            count: 5,
            guard: 3,
            tol: 1e-9,
            max_iter: 300,
        };
        let pairs = smallest(
            n,
            settings,
            Some(&d),
            columns(k_mul),
            columns(m_mul),
            columnwise(precond_one),
        )
        .unwrap();
        for (k, l) in pairs.lambdas.iter().enumerate() {
            let s = ((k + 1) as f64 * std::f64::consts::PI / (2.0 * n as f64)).sin();
            let exact = 4.0 * s * s;
            assert!(
                (l - exact).abs() <= 1e-9 * exact,
                "mode {}: {l} vs {exact}",
                k + 1
            );
        }
    }

    /// A graded pencil: a chain whose masses alternate between 500 and 1e-16 (a heavy
    /// carried mass beside the slope inertias of a fine mesh, in one matrix), its Rayleigh
    /// quotients spread over 23 orders (the dense solver of the same pencil gives -1110
    /// for the lowest: its error is eps times the largest). The light coordinates are
    /// massless to 1e-19, so the lowest modes are those of the chain they condense to: 100
    /// masses of 500 kg on 500 N/m springs (two 1000 N/m in series), 1000 N/m to ground
    /// at the first, 500 at the last. (The beam of this case, where the grading did swamp
    /// the Rayleigh-Ritz step, is `a_fine_mesh_beside_a_heavy_mass_keeps_the_exact_frequencies`
    /// in the suite.)
    #[test]
    fn a_graded_pencil_keeps_its_lowest_eigenvalues() {
        let n = 200;
        let mass = |i: usize| if i.is_multiple_of(2) { 500.0 } else { 1e-16 };
        let mut k = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            k[(i, i)] = 2e3;
            if i + 1 < n {
                k[(i, i + 1)] = -1e3;
                k[(i + 1, i)] = -1e3;
            }
        }
        let nc = n / 2;
        let mut kc = Mat::<f64>::zeros(nc, nc);
        for i in 0..nc {
            kc[(i, i)] = if i == 0 { 1500.0 } else { 1000.0 };
            if i + 1 < nc {
                kc[(i, i + 1)] = -500.0;
                kc[(i + 1, i)] = -500.0;
            }
        }
        let mc = Mat::<f64>::from_fn(nc, nc, |i, j| if i == j { 500.0 } else { 0.0 });
        let (want, _) = dense::generalized_symmetric(&kc, &mc).unwrap();
        let m_mul = move |x: &[f64], y: &mut [f64]| {
            for i in 0..n {
                y[i] = mass(i) * x[i];
            }
        };
        // The inverse of a K perturbed as rounding perturbs an assembled one: T R then
        // has components on the light coordinates, whose Rayleigh quotients are 1e19.
        let perturbed = Mat::<f64>::from_fn(n, n, |i, j| {
            k[(i, j)]
                * if i == j {
                    1.0 + 1e-9 * (i % 7) as f64
                } else {
                    1.0
                }
        });
        let precond = dense_inverse(&perturbed);
        let settings = Settings {
            count: 4,
            guard: 3,
            tol: 1e-8,
            max_iter: 100,
        };
        let pairs = smallest(n, settings, None, dense_mul(&k), columns(m_mul), precond).unwrap();
        for (l, w) in pairs.lambdas.iter().zip(&want) {
            assert!((l - w).abs() <= 1e-9 * w, "{l} vs {w}");
        }
    }

    /// A banded K and a non-diagonal M against the dense generalized solver.
    #[test]
    fn banded_pencil_matches_the_dense_solver() {
        let n = 300;
        let kd = |i: usize| 2.0 + (i % 5) as f64 * 0.3;
        let md = |i: usize| 1.0 + (i % 3) as f64;
        let mut k = Mat::<f64>::zeros(n, n);
        let mut mm = Mat::<f64>::zeros(n, n);
        for i in 0..n {
            k[(i, i)] = kd(i) + if i > 0 { kd(i - 1) } else { 1.0 };
            mm[(i, i)] = md(i);
            if i + 1 < n {
                k[(i, i + 1)] = -kd(i);
                k[(i + 1, i)] = -kd(i);
                mm[(i, i + 1)] = 0.1;
                mm[(i + 1, i)] = 0.1;
            }
        }
        let (want, _) = dense::generalized_symmetric(&k, &mm).unwrap();
        let precond = dense_inverse(&k);
        let settings = Settings {
            count: 5,
            guard: 3,
            tol: 1e-10,
            max_iter: 100,
        };
        let pairs = smallest(n, settings, None, dense_mul(&k), dense_mul(&mm), precond).unwrap();
        for (l, w) in pairs.lambdas.iter().zip(&want) {
            assert!((l - w).abs() <= 1e-9 * w, "{l} vs {w}");
        }
    }
}
