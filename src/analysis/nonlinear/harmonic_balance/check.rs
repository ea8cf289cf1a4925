//! Harmonic balance checked by time integration (issue 14, item 2): the motion integrated
//! from a balanced state must stay on it, and slow stepped sweeps up and down must jump
//! where the balanced curve folds. Both integrate M q'' + r(q, q') = f0 + F(w, t) by
//! Dormand-Prince 5(4) at 1e-10 over whole forcing periods.

use super::balance::Balance;
use crate::numerics::force_law::Dual;
use crate::numerics::ode::{dopri5, Flow, NoEvents, OdeSystem, Settings, Step, Tolerance};
use faer::Mat;
use std::f64::consts::TAU;

/// The forced motion at one frequency, as y' = g(t, y), y = (q, q').
struct Forced<'a, 'b> {
    bal: &'b Balance<'a>,
    minv: &'b Mat<f64>,
    w: f64,
    /// The input's phasor at w.
    p: (f64, f64),
    r: Vec<f64>,
    stack: Vec<Dual>,
}

impl OdeSystem for Forced<'_, '_> {
    fn len(&self) -> usize {
        2 * self.bal.n
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.bal.n;
        let (q, v) = y.split_at(n);
        let (dq, dv) = dy.split_at_mut(n);
        dq.copy_from_slice(v);
        self.bal
            .system()
            .internal(q, v, self.bal.supports(), &[], &mut self.stack, &mut self.r);
        let (s, c) = (self.w * t).sin_cos();
        let (f0, dir) = self.bal.loads();
        for i in 0..n {
            // f(t) = Im(X e^{iwt}) = re sin + im cos, on the input's distribution.
            self.r[i] = f0[i] + dir[i] * (self.p.0 * s + self.p.1 * c) - self.r[i];
        }
        for (i, a) in dv.iter_mut().enumerate() {
            *a = (0..n).map(|k| self.minv[(i, k)] * self.r[k]).sum();
        }
    }
}

/// One forcing period from y at frequency w: the end state and the output's first-harmonic
/// amplitude over the period (from 64 samples of the dense output).
fn period(
    bal: &Balance,
    minv: &Mat<f64>,
    o: &[f64],
    w: f64,
    y: &[f64],
    atol: &[f64],
) -> Option<(Vec<f64>, f64)> {
    let n = bal.n;
    let mut sys = Forced {
        bal,
        minv,
        w,
        p: bal.phasor_at(w),
        r: vec![0.0; n],
        stack: Vec::new(),
    };
    let t_end = TAU / w;
    let mut settings = Settings::new(Tolerance {
        rtol: 1e-10,
        atol: atol.to_vec(),
    });
    settings.max_steps = 200_000;
    const SAMPLES: usize = 64;
    let mut next = 0;
    let (mut a, mut b) = (0.0, 0.0);
    let mut buf = vec![0.0; 2 * n];
    let mut end = Vec::new();
    dopri5(
        &mut sys,
        0.0,
        y,
        t_end,
        &settings,
        &mut NoEvents,
        &mut |s: &Step| {
            while next < SAMPLES {
                let t = t_end * next as f64 / SAMPLES as f64;
                if t > s.t1() {
                    break;
                }
                s.at(t, &mut buf);
                let x: f64 = o.iter().zip(&buf).map(|(oi, q)| oi * q).sum();
                let (sn, cs) = (w * t).sin_cos();
                a += x * cs;
                b += x * sn;
                next += 1;
            }
            if s.t1() >= t_end {
                end = s.y1().to_vec();
            }
            Flow::Continue
        },
    )
    .ok()?;
    (end.len() == 2 * n).then(|| (end, 2.0 * a.hypot(b) / SAMPLES as f64))
}

/// The absolute tolerances: each coordinate's scale, its velocity's times w.
fn tolerances(scale: &[f64], w: f64) -> Vec<f64> {
    let mut atol: Vec<f64> = scale.iter().map(|s| 1e-12 * s.max(1e-300)).collect();
    atol.extend(scale.iter().map(|s| 1e-12 * s.max(1e-300) * w));
    atol
}

/// How far the motion integrated from the balanced state z at w drifts from it over
/// `periods` periods, relative to the output's amplitude: the largest difference of the
/// coordinates at the period ends from the balanced start (the orbit repeats every period).
pub(super) fn drift(
    bal: &Balance,
    minv: &Mat<f64>,
    o: &[f64],
    z: &[f64],
    w: f64,
    scale: &[f64],
    periods: usize,
) -> Option<f64> {
    let n = bal.n;
    let mut q = vec![0.0; n];
    let mut v = vec![0.0; n];
    bal.state_at_time(z, w, 0.0, &mut q, &mut v);
    let start: Vec<f64> = q.iter().chain(&v).copied().collect();
    let amp = bal.amplitude(z, o).max(f64::MIN_POSITIVE);
    let atol = tolerances(scale, w);
    let mut y = start.clone();
    let mut worst = 0.0f64;
    for _ in 0..periods {
        let (end, _) = period(bal, minv, o, w, &y, &atol)?;
        let d = (0..n).fold(0.0f64, |m, i| m.max((end[i] - start[i]).abs()));
        worst = worst.max(d / amp);
        y = end;
    }
    Some(worst)
}

/// A stepped sweep by integration: at each frequency in turn, from the last frequency's
/// end state, whole periods until the output's amplitude settles (to 1e-6 between
/// periods, at most `most` periods). The amplitudes, and whether every frequency settled.
pub(super) fn stepped_sweep(
    bal: &Balance,
    minv: &Mat<f64>,
    o: &[f64],
    ws: &[f64],
    y0: &[f64],
    scale: &[f64],
    most: usize,
) -> Option<(Vec<f64>, bool)> {
    let mut y = y0.to_vec();
    let mut amps = Vec::with_capacity(ws.len());
    let mut settled = true;
    for &w in ws {
        let atol = tolerances(scale, w);
        let mut last = f64::NAN;
        let mut done = false;
        for _ in 0..most {
            let (end, a) = period(bal, minv, o, w, &y, &atol)?;
            y = end;
            if (a - last).abs() <= 1e-6 * a.abs().max(f64::MIN_POSITIVE) {
                done = true;
                last = a;
                break;
            }
            last = a;
        }
        settled &= done;
        amps.push(last);
    }
    Some((amps, settled))
}
