//! Coulomb friction in the time domain: adaptive Dormand-Prince 5(4) with event location at
//! every velocity reversal and breakaway.
//!
//! A friction element's deflection is delta = d^T x + s u(t): d on the model's coordinates
//! (one entry for a block on ground, two for a block on a block), s u the share of a moving
//! support (a block on a belt). While it slips its force is -F_k sgn(delta') along d, the
//! sign frozen over a step. While it sticks, delta'' = 0 is a constraint: with r the other
//! forces (loads, springs, dampers, slipping friction) and D the stuck elements' d, the
//! holding forces lambda solve (D^T M^-1 D) lambda = -(D^T M^-1 r + s u''), and the motion is
//! a = M^-1 (r + D lambda). A stuck element breaks away when |lambda| exceeds its static
//! friction (the one exceeding most first, then the others are decided again), and slips
//! against the direction of its holding force. A step in which a slipping element's
//! delta' changes sign, or a stuck one's |lambda| crosses F_s, is cut at the event by
//! bisection on the sub-step.

use super::{jump_now, minv_of, Inputs, Recorder};
use crate::eval::Signal;
use faer::Mat;

/// Relative tolerance of the adaptive friction integration.
pub(super) const FRICTION_RTOL: f64 = 1e-9;

/// One friction element on the run's coordinates.
pub(super) struct Contact {
    /// The deflection's coefficients on the coordinates.
    pub d: Vec<(usize, f64)>,
    /// A moving support's share of the deflection: (its motion, coefficient).
    pub support: Option<(Signal, f64)>,
    pub kinetic: f64,
    pub static_force: f64,
}

impl Contact {
    fn rate(&self, t: f64, v: &[f64]) -> f64 {
        let own: f64 = self.d.iter().map(|(i, a)| a * v[*i]).sum();
        own + self
            .support
            .as_ref()
            .map_or(0.0, |(sig, s)| s * sig.derivative_at(t))
    }

    /// s u''(t) by a central difference of the support's velocity (zero without a support).
    fn support_accel(&self, t: f64) -> f64 {
        self.support.as_ref().map_or(0.0, |(sig, s)| {
            let h = 1e-6 * t.abs().max(1e-3);
            s * (sig.derivative_at(t + h) - sig.derivative_at(t - h)) / (2.0 * h)
        })
    }
}

/// Solves W y = b for the Gram matrix W = D^T M^-1 D (symmetric, positive semidefinite) by
/// elimination in order: a Schur diagonal that vanishes marks a contact whose constraint
/// repeats the earlier ones' (its row and column vanish with it); its unknown is 0.
fn solve_small(mut w: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let s = b.len();
    let scale = (0..s).map(|i| w[i][i].abs()).fold(0.0f64, f64::max);
    let mut live = vec![true; s];
    for col in 0..s {
        if w[col][col] <= 1e-12 * scale {
            live[col] = false;
            continue;
        }
        for r in col + 1..s {
            let f = w[r][col] / w[col][col];
            if f != 0.0 {
                let (top, rest) = w.split_at_mut(r);
                for (a, p) in rest[0][col..].iter_mut().zip(&top[col][col..]) {
                    *a -= f * p;
                }
                b[r] -= f * b[col];
            }
        }
    }
    let mut y = vec![0.0; s];
    for col in (0..s).rev() {
        if live[col] {
            let rest: f64 = (col + 1..s).map(|q| w[col][q] * y[q]).sum();
            y[col] = (b[col] - rest) / w[col][col];
        }
    }
    y
}

/// Whether an event (a reversal, a breakaway) has happened by time t in state (x, v).
type Event<'a> = &'a dyn Fn(f64, &[f64], &[f64]) -> bool;

/// What a friction run did: its events (reversals and breakaways), and the time it stalled
/// at, if its steps stopped advancing (contacts chattering between stick and slip).
pub(super) struct FrictionRun {
    pub events: usize,
    pub stalled_at: Option<f64>,
}

/// The friction run.
#[allow(clippy::too_many_arguments)]
pub(super) fn friction_adaptive(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    contacts: &[Contact],
    rec: &mut Recorder,
) -> FrictionRun {
    let n = x0.len();
    let Ok(minv) = minv_of(m) else {
        return FrictionRun {
            events: 0,
            stalled_at: None,
        };
    };
    // M^-1 d of each contact, and the couplings d_i^T M^-1 d_j.
    let md: Vec<Vec<f64>> = contacts
        .iter()
        .map(|ct| {
            (0..n)
                .map(|i| ct.d.iter().map(|(q, a)| minv[(i, *q)] * a).sum())
                .collect()
        })
        .collect();
    let dot_d = |j: usize, y: &[f64]| -> f64 { contacts[j].d.iter().map(|(i, a)| a * y[*i]).sum() };
    // D^T M^-1 D over the stuck contacts: the couplings of their constraints.
    let gram = |stuck: &[usize]| -> Vec<Vec<f64>> {
        stuck
            .iter()
            .map(|&i| stuck.iter().map(|&j| dot_d(i, &md[j])).collect())
            .collect()
    };
    // The other forces: loads, springs, dampers and the slipping contacts.
    let residual = |t: f64, x: &[f64], v: &[f64], dir: &[f64]| -> Vec<f64> {
        let f = inputs.force(t);
        let mut r: Vec<f64> = (0..n)
            .map(|i| {
                f[i] - (0..n)
                    .map(|q| k[(i, q)] * x[q] + c[(i, q)] * v[q])
                    .sum::<f64>()
            })
            .collect();
        for (ct, dj) in contacts.iter().zip(dir) {
            for (i, a) in &ct.d {
                r[*i] -= ct.kinetic * dj * a;
            }
        }
        r
    };
    let stuck_of =
        |dir: &[f64]| -> Vec<usize> { (0..contacts.len()).filter(|j| dir[*j] == 0.0).collect() };
    // The stuck contacts' holding forces for the residual r.
    let holding = |t: f64, r: &[f64], stuck: &[usize]| -> Vec<f64> {
        let w = gram(stuck);
        let b = stuck
            .iter()
            .map(|&j| {
                let free: f64 = md[j].iter().zip(r).map(|(a, b)| a * b).sum();
                -(free + contacts[j].support_accel(t))
            })
            .collect();
        solve_small(w, b)
    };
    let accel = |t: f64, x: &[f64], v: &[f64], dir: &[f64]| -> Vec<f64> {
        let mut r = residual(t, x, v, dir);
        let stuck = stuck_of(dir);
        if !stuck.is_empty() {
            for (&j, l) in stuck.iter().zip(holding(t, &r, &stuck)) {
                for (i, a) in &contacts[j].d {
                    r[*i] += l * a;
                }
            }
        }
        (0..n)
            .map(|i| (0..n).map(|q| minv[(i, q)] * r[q]).sum())
            .collect()
    };
    // Velocities consistent with the stuck contacts: v -= M^-1 D (D^T M^-1 D)^-1 (rates), the
    // smallest change in kinetic energy that zeroes them (it removes the bisection's residue).
    let project = |t: f64, v: &mut [f64], dir: &[f64]| {
        let stuck = stuck_of(dir);
        if stuck.is_empty() {
            return;
        }
        let w = gram(&stuck);
        let b = stuck.iter().map(|&j| contacts[j].rate(t, v)).collect();
        for (&j, y) in stuck.iter().zip(solve_small(w, b)) {
            for (vi, mdi) in v.iter_mut().zip(&md[j]) {
                *vi -= mdi * y;
            }
        }
    };
    // How far each stuck contact's holding force exceeds static friction (> 0: it slips).
    let excesses = |t: f64, x: &[f64], v: &[f64], dir: &[f64]| -> Vec<(usize, f64, f64)> {
        let stuck = stuck_of(dir);
        if stuck.is_empty() {
            return Vec::new();
        }
        let r = residual(t, x, v, dir);
        stuck
            .iter()
            .zip(holding(t, &r, &stuck))
            .map(|(&j, l)| {
                let fs = contacts[j].static_force;
                (j, l, l.abs() - fs * (1.0 + 1e-12))
            })
            .collect()
    };
    // Stick or slip for the contacts at rest (relative rate zero or already stuck): all
    // start stuck; the one whose holding force exceeds static friction most slips (against
    // its holding force), and the rest are decided again, until every stuck one holds.
    let decide = |t: f64, x: &[f64], v: &[f64], dir: &mut Vec<f64>| {
        for (j, ct) in contacts.iter().enumerate() {
            if dir[j] != 0.0 && ct.rate(t, v) == 0.0 {
                dir[j] = 0.0;
            }
        }
        loop {
            let worst = excesses(t, x, v, dir)
                .into_iter()
                .filter(|e| e.2 > 0.0)
                .max_by(|a, b| {
                    let ra = a.2 / contacts[a.0].static_force.max(1e-300);
                    let rb = b.2 / contacts[b.0].static_force.max(1e-300);
                    ra.total_cmp(&rb)
                });
            match worst {
                Some((j, l, _)) => dir[j] = if l > 0.0 { -1.0 } else { 1.0 },
                None => break,
            }
        }
    };
    // One Dormand-Prince 5(4) step (Dormand & Prince 1980; the tableau of Hairer, Norsett
    // & Wanner, Solving ODEs I, table 5.2): the 5th-order state and the embedded error
    // estimate (5th minus 4th order) of x and v.
    let dp45 = |t: f64, h: f64, x: &[f64], v: &[f64], dir: &[f64]| {
        const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
        const A: [[f64; 6]; 7] = [
            [0.0; 6],
            [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
            [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
            [
                19372.0 / 6561.0,
                -25360.0 / 2187.0,
                64448.0 / 6561.0,
                -212.0 / 729.0,
                0.0,
                0.0,
            ],
            [
                9017.0 / 3168.0,
                -355.0 / 33.0,
                46732.0 / 5247.0,
                49.0 / 176.0,
                -5103.0 / 18656.0,
                0.0,
            ],
            [
                35.0 / 384.0,
                0.0,
                500.0 / 1113.0,
                125.0 / 192.0,
                -2187.0 / 6784.0,
                11.0 / 84.0,
            ],
        ];
        // The 5th-order weights repeat the last stage's row: the method is "first same as
        // last", its seventh stage being the derivative at the step's end.
        const B5: [f64; 7] = [A[6][0], A[6][1], A[6][2], A[6][3], A[6][4], A[6][5], 0.0];
        const B4: [f64; 7] = [
            5179.0 / 57600.0,
            0.0,
            7571.0 / 16695.0,
            393.0 / 640.0,
            -92097.0 / 339200.0,
            187.0 / 2100.0,
            1.0 / 40.0,
        ];
        let mut kx: Vec<Vec<f64>> = Vec::with_capacity(7);
        let mut kv: Vec<Vec<f64>> = Vec::with_capacity(7);
        for s in 0..7 {
            let xs: Vec<f64> = (0..n)
                .map(|i| x[i] + h * (0..s).map(|q| A[s][q] * kx[q][i]).sum::<f64>())
                .collect();
            let vs: Vec<f64> = (0..n)
                .map(|i| v[i] + h * (0..s).map(|q| A[s][q] * kv[q][i]).sum::<f64>())
                .collect();
            kv.push(accel(t + C[s] * h, &xs, &vs, dir));
            kx.push(vs);
        }
        let combine = |y: &[f64], k: &[Vec<f64>], b: &[f64; 7]| -> Vec<f64> {
            (0..n)
                .map(|i| y[i] + h * (0..7).map(|s| b[s] * k[s][i]).sum::<f64>())
                .collect()
        };
        let (nx, mut nv) = (combine(x, &kx, &B5), combine(v, &kv, &B5));
        let err = |k: &[Vec<f64>]| -> Vec<f64> {
            (0..n)
                .map(|i| h * (0..7).map(|s| (B5[s] - B4[s]) * k[s][i]).sum::<f64>())
                .collect()
        };
        let (ex, ev) = (err(&kx), err(&kv));
        project(t + h, &mut nv, dir);
        (nx, nv, ex, ev)
    };
    // Error norm of a step: each component against atol + rtol |y|, the absolute part
    // scaled by the largest displacement and velocity met so far.
    let norm = |x: &[f64], v: &[f64], ex: &[f64], ev: &[f64], xs: f64, vs: f64| -> f64 {
        let (ax, av) = (FRICTION_RTOL * xs, FRICTION_RTOL * vs);
        let mut e: f64 = 0.0;
        for i in 0..n {
            e = e.max(ex[i].abs() / (ax + FRICTION_RTOL * x[i].abs()));
            e = e.max(ev[i].abs() / (av + FRICTION_RTOL * v[i].abs()));
        }
        e
    };
    let mut x = x0.to_vec();
    let mut v = v0.to_vec();
    // Sliding direction of each contact (+1, -1), or 0 when stuck.
    let mut dir: Vec<f64> = contacts
        .iter()
        .map(|ct| {
            let r = ct.rate(grid[0], &v);
            if r == 0.0 {
                0.0
            } else {
                r.signum()
            }
        })
        .collect();
    let mut events = 0;
    // A jump of the state (an impulse, a support's step through a damper): no friction force
    // can hold an impulse, so a contact that moves after it slips the way it moves.
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let jump =
        |t: f64, x: &mut Vec<f64>, v: &mut Vec<f64>, dir: &mut Vec<f64>, rec: &mut Recorder| {
            if let Some(j) = jump_now(inputs, t, eps) {
                rec.before_jump(x, v);
                for i in 0..n {
                    x[i] += j.dx[i];
                    v[i] += j.dv[i];
                }
                for (d, ct) in dir.iter_mut().zip(contacts) {
                    let r = ct.rate(t, v);
                    if r != 0.0 {
                        *d = r.signum();
                    }
                }
            }
        };
    jump(grid[0], &mut x, &mut v, &mut dir, rec);
    decide(grid[0], &x, &v, &mut dir);
    {
        let a0 = accel(grid[0], &x, &v, &dir);
        rec.record(grid[0], &x, &v, &a0);
    }
    let scale = |x: &[f64], v: &[f64], xs: &mut f64, vs: &mut f64| {
        for i in 0..n {
            *xs = xs.max(x[i].abs());
            *vs = vs.max(v[i].abs());
        }
    };
    // The static deflection under the largest friction force sets a floor for the
    // displacement scale, so a run from rest does not demand a zero absolute error; a
    // support's speed sets one for the velocity.
    let kmax = (0..n)
        .map(|i| k[(i, i)].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let fmax = contacts
        .iter()
        .map(|f| f.kinetic.abs().max(f.static_force.abs()))
        .fold(0.0, f64::max);
    let (mut xs, mut vs) = ((fmax / kmax).max(1e-300), 1e-300);
    scale(&x, &v, &mut xs, &mut vs);
    let wmax = (0..n)
        .map(|i| (k[(i, i)].abs() / m[(i, i)].abs().max(1e-300)).sqrt())
        .fold(0.0, f64::max);
    vs = vs.max(xs * wmax);
    for ct in contacts {
        if let Some((sig, s)) = &ct.support {
            for &t in grid.iter().step_by((grid.len() / 64).max(1)) {
                vs = vs.max((s * sig.derivative_at(t)).abs());
            }
        }
    }
    let mut h_try = f64::INFINITY;
    for w in grid.windows(2) {
        let (mut t, t1) = (w[0], w[1]);
        let mut guard = 0;
        while t < t1 - 1e-15 * t1.abs().max(1.0) {
            guard += 1;
            // Events that do not let time advance would spin here: stop, and say so (the
            // state would otherwise be recorded at t1 though it stands at t).
            if guard > 20_000 {
                return FrictionRun {
                    events,
                    stalled_at: Some(t),
                };
            }
            let h = h_try.min(t1 - t);
            let (nx, nv, ex, ev) = dp45(t, h, &x, &v, &dir);
            let e = norm(&nx, &nv, &ex, &ev, xs, vs);
            // Step control (Hairer, Norsett & Wanner II.4): factor 0.9 e^(-1/5) within [0.2, 5].
            let grow = if e > 0.0 {
                (0.9 * e.powf(-0.2)).clamp(0.2, 5.0)
            } else {
                5.0
            };
            if !e.is_finite() || e > 1.0 {
                h_try = h * grow.min(0.9);
                if h_try <= 1e-14 * t1.abs().max(1e-300) {
                    // No step length meets the tolerance: take it and let the recorder see it.
                    h_try = h;
                } else {
                    continue;
                }
            } else {
                h_try = h * grow;
            }
            // A reversal inside the step: the first slipping contact whose rate changes sign.
            let crossing = contacts
                .iter()
                .zip(&dir)
                .position(|(ct, d)| *d != 0.0 && ct.rate(t + h, &nv).signum() != *d);
            // A stuck contact that breaks away inside the step: located like a reversal, so
            // the slip starts on time whatever the step.
            let breaks = |tt: f64, xx: &[f64], vv: &[f64]| {
                excesses(tt, xx, vv, &dir).into_iter().any(|e| e.2 > 0.0)
            };
            // The event's time within the step, by bisection on the sub-step: the state at
            // the first sub-step (to 2^-60 of the step) at which `happened` holds.
            let locate = |happened: Event| {
                let (mut lo, mut hi) = (0.0f64, h);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    let (mx, mv, _, _) = dp45(t, mid, &x, &v, &dir);
                    if happened(t + mid, &mx, &mv) {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                let (ex, ev, _, _) = dp45(t, hi, &x, &v, &dir);
                (hi, ex, ev)
            };
            if crossing.is_none() && breaks(t + h, &nx, &nv) {
                let (dt, bx, bv) = locate(&breaks);
                x = bx;
                v = bv;
                t += dt;
                events += 1;
                decide(t, &x, &v, &mut dir);
                scale(&x, &v, &mut xs, &mut vs);
                continue;
            }
            match crossing {
                None => {
                    x = nx;
                    v = nv;
                    t += h;
                }
                Some(j) => {
                    let (dt, ex, ev) =
                        locate(&|tt, _, vv| contacts[j].rate(tt, vv).signum() != dir[j]);
                    x = ex;
                    v = ev;
                    t += dt;
                    events += 1;
                    dir[j] = 0.0;
                    project(t, &mut v, &dir);
                    decide(t, &x, &v, &mut dir);
                }
            }
            scale(&x, &v, &mut xs, &mut vs);
            // A stuck contact breaks away when the force it must hold exceeds static friction.
            if dir.contains(&0.0) {
                decide(t, &x, &v, &mut dir);
            }
        }
        if jump_now(inputs, t1, eps).is_some() {
            jump(t1, &mut x, &mut v, &mut dir, rec);
            decide(t1, &x, &v, &mut dir);
        }
        let acc = accel(t1, &x, &v, &dir);
        rec.record(t1, &x, &v, &acc);
    }
    FrictionRun {
        events,
        stalled_at: None,
    }
}

#[cfg(test)]
mod tests {
    use super::solve_small;

    #[test]
    fn small_solve_drops_a_repeated_constraint() {
        let y = solve_small(vec![vec![2.0, 1.0], vec![1.0, 3.0]], vec![3.0, 5.0]);
        assert!((y[0] - 0.8).abs() < 1e-14 && (y[1] - 1.4).abs() < 1e-14);
        // Two contacts on the same relative motion: one carries it, the other 0.
        let y = solve_small(vec![vec![1.0, 1.0], vec![1.0, 1.0]], vec![2.0, 2.0]);
        assert!((y[0] + y[1] - 2.0).abs() < 1e-14, "{y:?}");
    }
}
