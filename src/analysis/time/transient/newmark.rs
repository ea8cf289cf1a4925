//! Newmark average acceleration (gamma = 1/2, beta = 1/4), dense or banded.

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

#[allow(clippy::too_many_arguments)]
/// `bands`, when known from the assembly, spares the scan of the dense matrices.
pub(super) fn newmark(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    bands: Option<crate::assembly::Bands>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) -> Result<(), String> {
    let n = x0.len();
    let nu = inputs.signals.len();
    // Average acceleration (Newmark gamma = 1/2, beta = 1/4): unconditionally stable,
    // second order, no numerical damping.
    let (gamma, beta) = (0.5, 0.25);
    // A narrow band (chains, beams) is solved banded: O(n b^2) once, O(n b) per step.
    let bw = bands.map_or_else(
        || crate::numerics::banded::bandwidth(&[m, c, k]),
        |b| b.m.max(b.kc),
    );
    let banded = n > 16 && 4 * bw < n;
    let sys = if banded {
        let mb = crate::numerics::banded::Band::from_dense(m, bw);
        let factor = mb
            .cholesky()
            .ok_or_else(|| "the mass matrix is singular".to_string())?;
        System::Band {
            m: mb,
            c: crate::numerics::banded::Band::from_dense(c, bw),
            k: crate::numerics::banded::Band::from_dense(k, bw),
            m_factor: factor,
        }
    } else {
        System::Dense { minv: minv_of(m)? }
    };
    // a = M^-1 (f - C v - K x), banded when the model is (a dense inverse would cost n^3).
    let accel_now = |f: &[f64], x: &[f64], v: &[f64]| -> Vec<f64> {
        match &sys {
            System::Band {
                c: cb,
                k: kb,
                m_factor,
                ..
            } => {
                let (mut cv, mut kx) = (vec![0.0; n], vec![0.0; n]);
                cb.matvec(v, &mut cv);
                kb.matvec(x, &mut kx);
                let mut r: Vec<f64> = (0..n).map(|i| f[i] - cv[i] - kx[i]).collect();
                m_factor.solve(&mut r);
                r
            }
            System::Dense { minv } => accel(minv, c, k, f, x, v),
        }
    };
    let mut x = x0.to_vec();
    let mut v = v0.to_vec();
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let kick = |x: &mut Vec<f64>, v: &mut Vec<f64>, t: f64, rec: &mut Recorder| -> bool {
        match jump_now(inputs, t, eps) {
            Some(j) => {
                rec.before_jump(x, v);
                for i in 0..n {
                    x[i] += j.dx[i];
                    v[i] += j.dv[i];
                }
                true
            }
            None => false,
        }
    };
    kick(&mut x, &mut v, grid[0], rec);
    let mut a = accel_now(&inputs.force(grid[0]), &x, &v);
    rec.record(grid[0], &x, &v, &a);
    // Small dense models keep K^-1 flat: a matrix-vector product per step is cheaper than
    // a triangular solve through a general factorization.
    const SMALL: usize = 64;
    let (mflat, cflat): (Vec<f64>, Vec<f64>) = if n <= SMALL {
        (
            (0..n * n).map(|p| m[(p / n, p % n)]).collect(),
            (0..n * n).map(|p| c[(p / n, p % n)]).collect(),
        )
    } else {
        (Vec::new(), Vec::new())
    };
    enum Factor {
        Inverse(Vec<f64>),
        Dense(faer::linalg::solvers::PartialPivLu<f64>),
        Band(crate::numerics::banded::Band),
    }
    let mut cache: Vec<(f64, Factor)> = Vec::new();
    let mut t1v = vec![0.0; n];
    let mut t2v = vec![0.0; n];
    let mut mv = vec![0.0; n];
    let mut cv = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut sol = vec![0.0; n];
    let mut u = vec![0.0; nu];
    let mut fa = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    let mut breaks = Breaks::new(inputs);
    let mut sines = SineCursor::new(inputs);
    // f1 of the last step is the load at this step's start unless a breakpoint is there.
    let mut carried = false;
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        // A load that jumps at t0 changes the starting acceleration.
        if !carried {
            inputs.force_into(t0 + 1e-9 * h, &mut u, &mut fa);
            inputs.force_into(t0 - 1e-9 * h, &mut u, &mut f1);
            if fa != f1 {
                a = accel_now(&fa, &x, &v);
            }
        }
        let idx = match cache.iter().position(|(hh, _)| (hh - h).abs() <= 1e-12 * h) {
            Some(i) => i,
            None => {
                let (wc, wm) = (gamma / (beta * h), 1.0 / (beta * h * h));
                let dense_khat = || k + c * faer::Scale(wc) + m * faer::Scale(wm);
                let banded_khat = match &sys {
                    System::Band {
                        m: mb,
                        c: cb,
                        k: kb,
                        ..
                    } => crate::numerics::banded::Band::combine(&[(kb, 1.0), (cb, wc), (mb, wm)]),
                    System::Dense { .. } => None,
                };
                let f = if let Some(khat) = banded_khat {
                    // A banded K^ that is not positive definite cannot come from SPD M, C,
                    // K; a general LU still gets the answer if it does.
                    match khat.cholesky() {
                        Some(l) => Factor::Band(l),
                        None => Factor::Dense(dense_khat().partial_piv_lu()),
                    }
                } else if n <= SMALL {
                    let khat = dense_khat();
                    let inv = khat.partial_piv_lu().solve(Mat::<f64>::identity(n, n));
                    Factor::Inverse((0..n * n).map(|p| inv[(p / n, p % n)]).collect())
                } else {
                    Factor::Dense(dense_khat().partial_piv_lu())
                };
                cache.push((h, f));
                cache.len() - 1
            }
        };
        let at_break = breaks.is_break(t1, 1e-9 * h);
        // At a breakpoint the step ends on the left limit; elsewhere the value is exact.
        sines.force_into(
            inputs,
            if at_break { t1 - 1e-9 * h } else { t1 },
            &mut u,
            &mut f1,
        );
        // The step's coefficients once (a division per element would cost more than the
        // rest of the loop).
        let (c1, c2, c3) = (1.0 / (beta * h * h), 1.0 / (beta * h), 0.5 / beta - 1.0);
        let (d1, d2, d3) = (
            gamma / (beta * h),
            gamma / beta - 1.0,
            h * (gamma / (2.0 * beta) - 1.0),
        );
        // Zipped slices, not indices: no bounds checks, so the loops vectorize.
        for ((t1, t2), ((xi, vi), ai)) in t1v
            .iter_mut()
            .zip(t2v.iter_mut())
            .zip(x.iter().zip(v.iter()).zip(a.iter()))
        {
            *t1 = c1 * xi + c2 * vi + c3 * ai;
            *t2 = d1 * xi + d2 * vi + d3 * ai;
        }
        match &sys {
            System::Band { m: mb, c: cb, .. } => {
                mb.matvec(&t1v, &mut mv);
                cb.matvec(&t2v, &mut cv);
            }
            _ if n <= SMALL => {
                for i in 0..n {
                    let (mr, cr) = (&mflat[i * n..(i + 1) * n], &cflat[i * n..(i + 1) * n]);
                    mv[i] = mr.iter().zip(&t1v).map(|(a, b)| a * b).sum();
                    cv[i] = cr.iter().zip(&t2v).map(|(a, b)| a * b).sum();
                }
            }
            _ => {
                for i in 0..n {
                    mv[i] = (0..n).map(|j| m[(i, j)] * t1v[j]).sum();
                    cv[i] = (0..n).map(|j| c[(i, j)] * t2v[j]).sum();
                }
            }
        }
        for ((ri, fi), (mi, ci)) in r.iter_mut().zip(&f1).zip(mv.iter().zip(&cv)) {
            *ri = fi + mi + ci;
        }
        match &cache[idx].1 {
            Factor::Band(l) => l.solve(&mut r),
            Factor::Inverse(inv) => {
                for i in 0..n {
                    sol[i] = inv[i * n..(i + 1) * n]
                        .iter()
                        .zip(&r)
                        .map(|(a, b)| a * b)
                        .sum();
                }
                std::mem::swap(&mut r, &mut sol);
            }
            Factor::Dense(lu) => {
                let rhs = Mat::<f64>::from_fn(n, 1, |i, _| r[i]);
                let xs = lu.solve(&rhs);
                for (i, ri) in r.iter_mut().enumerate() {
                    *ri = xs[(i, 0)];
                }
            }
        }
        let (e1, e2) = (h * (1.0 - gamma), h * gamma);
        for (((xi, vi), ai), ri) in x.iter_mut().zip(v.iter_mut()).zip(a.iter_mut()).zip(&r) {
            let an = c1 * (ri - *xi) - c2 * *vi - c3 * *ai;
            *vi += e1 * *ai + e2 * an;
            *xi = *ri;
            *ai = an;
        }
        if kick(&mut x, &mut v, t1, rec) {
            a = accel_now(&f1, &x, &v);
        }
        carried = !at_break && inputs.jumps.is_empty();
        rec.record(t1, &x, &v, &a);
    }
    Ok(())
}
