//! The exact discretization: the matrix exponential of the augmented system over each step, dense or per mode.

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

/// One step length's exact discretization, flattened column-major: Phi (with the
/// acceleration rows below the state's) and the input gains applied to the step's start and
/// end values.
pub(super) struct Discrete {
    pub(super) h: f64,
    pub(super) phi: Vec<f64>,
    pub(super) ga: Vec<f64>,
    pub(super) gb: Vec<f64>,
}

/// Newmark's view of M, C, K: banded (with M's Cholesky factor) when the band is narrow,
/// otherwise dense with M^-1. One value per run, so the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
pub(super) enum System {
    Band {
        m: crate::numerics::banded::Band,
        c: crate::numerics::banded::Band,
        k: crate::numerics::banded::Band,
        m_factor: crate::numerics::banded::Band,
    },
    Dense {
        minv: Mat<f64>,
    },
}

/// The exact method mode by mode (proportional damping): each q_r'' + d_r q_r' + w_r^2 q_r =
/// phi_r^T F(t) advanced by its own 2x2 exact discretization; x = Phi q rebuilt a block of
/// steps at a time as one matrix product (the per-step reconstruction dominates otherwise).
#[allow(clippy::too_many_arguments)]
pub(super) fn exact_modal(
    eig: &crate::analysis::eigen::modes::Eigen,
    d: &[f64],
    m: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    hold: Hold,
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) {
    let phi = &eig.phi_full;
    let (n, nm) = (phi.nrows(), phi.ncols());
    let nu = inputs.d.ncols();
    let bm = phi.transpose() * &inputs.d;
    let x0m = Mat::<f64>::from_fn(n, 1, |i, _| x0[i]);
    let v0m = Mat::<f64>::from_fn(n, 1, |i, _| v0[i]);
    let q0 = phi.transpose() * (m * &x0m);
    let qd0 = phi.transpose() * (m * &v0m);
    let mut q: Vec<f64> = (0..nm).map(|r| q0[(r, 0)]).collect();
    let mut qd: Vec<f64> = (0..nm).map(|r| qd0[(r, 0)]).collect();
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    // Mass-normalized modes: q = Phi^T M x, so a jump (dx, dv) moves q by Phi^T M dx.
    let kick = |q: &mut Vec<f64>, qd: &mut Vec<f64>, t: f64| {
        if let Some(j) = jump_now(inputs, t, eps) {
            let mdx = Mat::<f64>::from_fn(n, 1, |i, _| j.dx[i]);
            let mdv = Mat::<f64>::from_fn(n, 1, |i, _| j.dv[i]);
            let (px, pv) = (phi.transpose() * (m * &mdx), phi.transpose() * (m * &mdv));
            for r in 0..q.len() {
                q[r] += px[(r, 0)];
                qd[r] += pv[(r, 0)];
            }
        }
    };
    // Per mode and step length: Phi_r (2x2) and Gamma_1, Gamma_2 (2 x nu each), row-major.
    type ModalDiscrete = (f64, Vec<[f64; 4]>, Vec<Vec<f64>>, Vec<Vec<f64>>);
    let mut cache: Vec<ModalDiscrete> = Vec::new();
    let discretize = |cache: &mut Vec<ModalDiscrete>, h: f64| -> usize {
        if let Some(i) = cache
            .iter()
            .position(|(hh, ..)| (hh - h).abs() <= 1e-12 * h)
        {
            return i;
        }
        let size = 2 + 2 * nu;
        let mut phis = Vec::with_capacity(nm);
        let mut g1s = Vec::with_capacity(nm);
        let mut g2s = Vec::with_capacity(nm);
        for r in 0..nm {
            let mut big = Mat::<f64>::zeros(size, size);
            big[(0, 1)] = h;
            big[(1, 0)] = -eig.lambdas[r] * h;
            big[(1, 1)] = -d[r] * h;
            for j in 0..nu {
                big[(1, 2 + j)] = bm[(r, j)] * h;
                big[(2 + j, 2 + nu + j)] = 1.0;
            }
            let e = expm(&big);
            phis.push([e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]]);
            g1s.push(
                (0..2)
                    .flat_map(|i| (0..nu).map(move |j| (i, j)))
                    .map(|(i, j)| e[(i, 2 + j)])
                    .collect(),
            );
            g2s.push(
                (0..2)
                    .flat_map(|i| (0..nu).map(move |j| (i, j)))
                    .map(|(i, j)| e[(i, 2 + nu + j)])
                    .collect(),
            );
        }
        cache.push((h, phis, g1s, g2s));
        cache.len() - 1
    };
    let block = 64usize;
    let mut qx = Mat::<f64>::zeros(nm, block);
    let mut qv = Mat::<f64>::zeros(nm, block);
    let mut qa = Mat::<f64>::zeros(nm, block);
    let mut times = Vec::with_capacity(block);
    let modal_accel = |q: &[f64], qd: &[f64], u: &[f64], r: usize| -> f64 {
        let p: f64 = (0..nu).map(|j| bm[(r, j)] * u[j]).sum();
        p - eig.lambdas[r] * q[r] - d[r] * qd[r]
    };
    let flush =
        |qx: &Mat<f64>, qv: &Mat<f64>, qa: &Mat<f64>, times: &mut Vec<f64>, rec: &mut Recorder| {
            let cols = times.len();
            if cols == 0 {
                return;
            }
            let x = phi * qx.subcols(0, cols);
            let v = phi * qv.subcols(0, cols);
            let a = phi * qa.subcols(0, cols);
            for (j, t) in times.iter().enumerate() {
                let xs: Vec<f64> = (0..n).map(|i| x[(i, j)]).collect();
                let vs: Vec<f64> = (0..n).map(|i| v[(i, j)]).collect();
                let accs: Vec<f64> = (0..n).map(|i| a[(i, j)]).collect();
                rec.record(*t, &xs, &vs, &accs);
            }
            times.clear();
        };
    let push = |t: f64,
                q: &[f64],
                qd: &[f64],
                u: &[f64],
                qx: &mut Mat<f64>,
                qv: &mut Mat<f64>,
                qa: &mut Mat<f64>,
                times: &mut Vec<f64>| {
        let j = times.len();
        for r in 0..nm {
            qx[(r, j)] = q[r];
            qv[(r, j)] = qd[r];
            qa[(r, j)] = modal_accel(q, qd, u, r);
        }
        times.push(t);
    };
    kick(&mut q, &mut qd, grid[0]);
    let u0 = inputs.u(grid[0]);
    push(grid[0], &q, &qd, &u0, &mut qx, &mut qv, &mut qa, &mut times);
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        let idx = discretize(&mut cache, h);
        let (_, phis, g1s, g2s) = &cache[idx];
        let ua = match hold {
            Hold::Midpoint => inputs.u(0.5 * (t0 + t1)),
            _ => inputs.u_after(t0, h),
        };
        let ub = inputs.u_before(t1, h);
        for r in 0..nm {
            let p = &phis[r];
            let (g1, g2) = (&g1s[r], &g2s[r]);
            let mut nq = p[0] * q[r] + p[1] * qd[r];
            let mut nqd = p[2] * q[r] + p[3] * qd[r];
            for j in 0..nu {
                let (a0, a1) = match hold {
                    Hold::Linear => (
                        (g1[j] - g2[j]) * ua[j] + g2[j] * ub[j],
                        (g1[nu + j] - g2[nu + j]) * ua[j] + g2[nu + j] * ub[j],
                    ),
                    _ => (g1[j] * ua[j], g1[nu + j] * ua[j]),
                };
                nq += a0;
                nqd += a1;
            }
            q[r] = nq;
            qd[r] = nqd;
        }
        kick(&mut q, &mut qd, t1);
        if times.len() == block {
            flush(&qx, &qv, &qa, &mut times, rec);
        }
        push(t1, &q, &qd, &ub, &mut qx, &mut qv, &mut qa, &mut times);
    }
    flush(&qx, &qv, &qa, &mut times, rec);
}

#[allow(clippy::too_many_arguments)]
pub(super) fn exact(
    first_order: &[usize],
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    hold: Hold,
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) -> Result<(), String> {
    let n = x0.len();
    let ss =
        state_space(m, c, k, first_order).map_err(|_| "the mass matrix is singular".to_string())?;
    let s = ss.size();
    let nu = inputs.d.ncols();
    let (na, ia, ib) = (
        ss.inertial.len(),
        ss.inertial.clone(),
        ss.first_order.clone(),
    );
    let bu = &ss.b * &inputs.d;
    // A sinusoidal input (a harmonic, an unbalance at its own speed, a harmonic support's
    // velocity) becomes two oscillator states, p = sin(w t + phase) and q = cos(w t + phase)
    // with p' = w q, q' = -w p, appended to the state: the exponential then carries it
    // exactly over any step, and no sine is evaluated per step. Only under the default
    // linear hold: `hold = constant` and `midpoint` keep the textbook's sampled input.
    let oscillators: Vec<(usize, f64, f64, f64)> = if hold == Hold::Linear {
        inputs
            .signals
            .iter()
            .enumerate()
            .filter_map(|(j, (sig, deriv))| sinusoid(sig, *deriv).map(|(a, w, ph)| (j, a, w, ph)))
            .collect()
    } else {
        Vec::new()
    };
    // The inputs still sampled at the step ends.
    let held: Vec<usize> = (0..nu)
        .filter(|j| !oscillators.iter().any(|o| o.0 == *j))
        .collect();
    let (no, nh) = (oscillators.len(), held.len());
    let sa = s + 2 * no;
    let a_aug = Mat::<f64>::from_fn(sa, sa, |i, j| {
        if i < s && j < s {
            ss.a[(i, j)]
        } else if i < s {
            // the p column of oscillator (j - s) / 2 drives like its input
            let o = (j - s) / 2;
            if (j - s) % 2 == 0 {
                bu[(i, oscillators[o].0)] * oscillators[o].1
            } else {
                0.0
            }
        } else if j >= s && (i - s) / 2 == (j - s) / 2 {
            let w = oscillators[(i - s) / 2].2;
            match ((i - s) % 2, (j - s) % 2) {
                (0, 1) => w,
                (1, 0) => -w,
                _ => 0.0,
            }
        } else {
            0.0
        }
    });
    let b_held = Mat::<f64>::from_fn(sa, nh, |i, j| if i < s { bu[(i, held[j])] } else { 0.0 });
    let set_oscillators = |z: &mut [f64], t: f64| {
        for (o, &(_, _, w, ph)) in oscillators.iter().enumerate() {
            let (sn, cs) = (w * t + ph).sin_cos();
            z[s + 2 * o] = sn;
            z[s + 2 * o + 1] = cs;
        }
    };
    let held_into = |t: f64, out: &mut [f64]| {
        for (o, &j) in out.iter_mut().zip(&held) {
            let (sig, deriv) = &inputs.signals[j];
            *o = if *deriv {
                sig.derivative_at(t)
            } else {
                sig.at(t)
            };
        }
    };
    let mut z = vec![0.0; sa];
    for (p, &i) in ia.iter().enumerate() {
        z[p] = x0[i];
        z[na + p] = v0[i];
    }
    for (p, &i) in ib.iter().enumerate() {
        z[2 * na + p] = x0[i];
    }
    set_oscillators(&mut z, grid[0]);
    // Buffers reused every step: the hot loop allocates nothing.
    let unpack = |z: &[f64], x: &mut [f64], v: &mut [f64]| {
        for (p, &i) in ia.iter().enumerate() {
            x[i] = z[p];
            v[i] = z[na + p];
        }
        for (p, &i) in ib.iter().enumerate() {
            x[i] = z[2 * na + p];
        }
    };
    // A first-order state's rate x_b' = A_b z + B_b u (its rows of the state equation):
    // reported as its velocity, which the state does not carry.
    let fo_rows: Vec<f64> = (0..ib.len())
        .flat_map(|p| (0..sa).map(move |j| (p, j)))
        .map(|(p, j)| a_aug[(2 * na + p, j)])
        .collect();
    let fo_b: Vec<f64> = (0..ib.len())
        .flat_map(|p| (0..nh).map(move |j| (p, j)))
        .map(|(p, j)| b_held[(2 * na + p, j)])
        .collect();
    let rates = |z: &[f64], u: &[f64], v: &mut [f64]| {
        for (p, &i) in ib.iter().enumerate() {
            let zr = &fo_rows[p * sa..(p + 1) * sa];
            let ur = &fo_b[p * nh..(p + 1) * nh];
            v[i] = zr.iter().zip(z).map(|(a, b)| a * b).sum::<f64>()
                + ur.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        }
    };
    let a_rows: Vec<f64> = (0..na)
        .flat_map(|p| (0..sa).map(move |j| (p, j)))
        .map(|(p, j)| a_aug[(na + p, j)])
        .collect();
    let b_rows: Vec<f64> = (0..na)
        .flat_map(|p| (0..nh).map(move |j| (p, j)))
        .map(|(p, j)| b_held[(na + p, j)])
        .collect();
    let accel_of = |z: &[f64], u: &[f64], out: &mut [f64]| {
        // z' = A z + B u; the acceleration is the v_a part.
        for (p, &i) in ia.iter().enumerate() {
            let zr = &a_rows[p * sa..(p + 1) * sa];
            let ur = &b_rows[p * nh..(p + 1) * nh];
            out[i] = zr.iter().zip(z).map(|(a, b)| a * b).sum::<f64>()
                + ur.iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        }
    };
    // Discretizations by step length (a few distinct ones: the uniform step and the cuts),
    // flattened row-major: Phi (sa x sa), and the held inputs' gains at the step's start
    // and end.
    let mut cache: Vec<Discrete> = Vec::new();
    // The state's rows and the acceleration's, padded to whole SIMD lanes.
    let padded = (sa + na).div_ceil(4) * 4;
    let discretize = |cache: &mut Vec<Discrete>, last: usize, h: f64| -> usize {
        // Most steps have the last step's length: test that one first.
        if cache
            .get(last)
            .is_some_and(|d| (d.h - h).abs() <= 1e-12 * h)
        {
            return last;
        }
        if let Some(i) = cache.iter().position(|d| (d.h - h).abs() <= 1e-12 * h) {
            return i;
        }
        let size = sa + 2 * nh;
        let mut big = Mat::<f64>::zeros(size, size);
        for i in 0..sa {
            for j in 0..sa {
                big[(i, j)] = a_aug[(i, j)] * h;
            }
            for j in 0..nh {
                big[(i, sa + j)] = b_held[(i, j)] * h;
            }
        }
        for j in 0..nh {
            big[(sa + j, sa + nh + j)] = 1.0;
        }
        let e = expm(&big);
        // Linear hold: z1 = Phi z0 + (G1 - G2) u0 + G2 u1; a held input: Phi z0 + G1 u0.
        let gains = |i: usize, j: usize| {
            let (g1, g2) = (e[(i, sa + j)], e[(i, sa + nh + j)]);
            match hold {
                Hold::Linear => (g1 - g2, g2),
                _ => (g1, 0.0),
            }
        };
        // Rows sa.. give the step end's acceleration in the same pass: a1 = A_v z1 + B_v u1
        // = (A_v Phi) z0 + (A_v Ga) u0 + (A_v Gb + B_v) u1, A_v and B_v the velocity rows.
        let rows = sa + na;
        let mut phi = vec![0.0; rows * sa];
        let mut ga = vec![0.0; rows * nh];
        let mut gb = vec![0.0; rows * nh];
        for i in 0..sa {
            for j in 0..sa {
                phi[i * sa + j] = e[(i, j)];
            }
            for j in 0..nh {
                (ga[i * nh + j], gb[i * nh + j]) = gains(i, j);
            }
        }
        for p in 0..na {
            let av = &a_rows[p * sa..(p + 1) * sa];
            let r = sa + p;
            for j in 0..sa {
                phi[r * sa + j] = (0..sa).map(|l| av[l] * phi[l * sa + j]).sum();
            }
            for j in 0..nh {
                ga[r * nh + j] = (0..sa).map(|l| av[l] * ga[l * nh + j]).sum();
                gb[r * nh + j] =
                    (0..sa).map(|l| av[l] * gb[l * nh + j]).sum::<f64>() + b_rows[p * nh + j];
            }
        }
        // Stored column-major (transposed): the step is then a sum of columns scaled by the
        // state, whose rows accumulate independently (vectorizable), instead of one serial
        // dot product per row.
        // Columns padded with zero rows to a multiple of 4, so each is whole SIMD lanes.
        let transpose = |m: &[f64], cols: usize| -> Vec<f64> {
            let mut t = vec![0.0; cols * padded];
            for i in 0..rows {
                for j in 0..cols {
                    t[j * padded + i] = m[i * cols + j];
                }
            }
            t
        };
        cache.push(Discrete {
            h,
            phi: transpose(&phi, sa),
            ga: transpose(&ga, nh),
            gb: transpose(&gb, nh),
        });
        cache.len() - 1
    };
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let kick = |z: &mut Vec<f64>, t: f64, rec: &mut Recorder| -> bool {
        match jump_now(inputs, t, eps) {
            Some(j) => {
                let (mut xl, mut vl) = (vec![0.0; n], vec![0.0; n]);
                unpack(z, &mut xl, &mut vl);
                rec.before_jump(&xl, &vl);
                for (p, &i) in ia.iter().enumerate() {
                    z[p] += j.dx[i];
                    z[na + p] += j.dv[i];
                }
                for (p, &i) in ib.iter().enumerate() {
                    z[2 * na + p] += j.dx[i];
                }
                true
            }
            None => false,
        }
    };
    let (mut x, mut v, mut acc) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut ua, mut ub) = (vec![0.0; nh], vec![0.0; nh]);
    kick(&mut z, grid[0], rec);
    held_into(grid[0], &mut ua);
    unpack(&z, &mut x, &mut v);
    rates(&z, &ua, &mut v);
    accel_of(&z, &ua, &mut acc);
    rec.record(grid[0], &x, &v, &acc);
    let mut znew = vec![0.0; padded];
    let has_impulses = !inputs.jumps.is_empty();
    // Without first-order states the state is [x; v] in coordinate order: record reads it
    // in place.
    let in_place = ib.is_empty() && ia.iter().enumerate().all(|(p, &i)| p == i);
    // Between breakpoints the inputs are continuous, so a step's start value is the last
    // step's end value: one evaluation per step instead of two.
    let mut breaks = Breaks::new(inputs);
    let mut carried = false;
    let mut idx = 0;
    // The state buffers carry the acceleration rows too, so the two swap every step.
    z.resize(padded, 0.0);
    for (step, w) in grid.windows(2).enumerate() {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        idx = discretize(&mut cache, idx, h);
        let Discrete { phi, ga, gb, .. } = &cache[idx];
        if nh > 0 {
            match hold {
                Hold::Midpoint => held_into(0.5 * (t0 + t1), &mut ua),
                _ if carried => std::mem::swap(&mut ua, &mut ub),
                _ => held_into(t0 + 1e-9 * h, &mut ua),
            }
        }
        let at_break = breaks.is_break(t1, 1e-9 * h);
        // At a breakpoint the step ends on the left limit; elsewhere the value is exact.
        if nh > 0 {
            held_into(if at_break { t1 - 1e-9 * h } else { t1 }, &mut ub);
        }
        carried = !at_break && !has_impulses;
        // One pass: the new state, then the acceleration at the step end (rows sa..).
        let rows = znew.len();
        for (o, p) in znew.iter_mut().zip(&phi[..rows]) {
            *o = p * z[0];
        }
        for (j, zj) in z[..sa].iter().enumerate().skip(1) {
            let col = &phi[j * rows..(j + 1) * rows];
            for (o, p) in znew.iter_mut().zip(col) {
                *o += p * zj;
            }
        }
        for j in 0..nh {
            let (ca, cb) = (&ga[j * rows..(j + 1) * rows], &gb[j * rows..(j + 1) * rows]);
            let (a, b) = (ua[j], ub[j]);
            for ((o, p), q) in znew.iter_mut().zip(ca).zip(cb) {
                *o += p * a + q * b;
            }
        }
        std::mem::swap(&mut z, &mut znew);
        for (p, &i) in ia.iter().enumerate() {
            acc[i] = z[sa + p];
        }
        // The oscillators are exact rotations up to round-off; re-anchoring them now and
        // then keeps that round-off from accumulating over millions of steps.
        if no > 0 && step % 256 == 255 {
            set_oscillators(&mut z, t1);
        }
        if has_impulses && kick(&mut z, t1, rec) {
            // A velocity jump changes the damping force, so the acceleration too.
            accel_of(&z, &ub, &mut acc);
        }
        if in_place {
            rec.record(t1, &z[..n], &z[n..2 * n], &acc);
        } else {
            unpack(&z, &mut x, &mut v);
            rates(&z, &ub, &mut v);
            rec.record(t1, &x, &v, &acc);
        }
    }
    Ok(())
}
