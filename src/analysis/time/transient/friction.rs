//! Coulomb friction in the time domain: the adaptive Dormand-Prince 5(4) stepper of
//! `numerics::ode`, whose events are every velocity reversal and breakaway.
//!
//! A friction element's deflection is delta = d^T x + s u(t): d on the model's coordinates
//! (one entry for a block on ground, two for a block on a block), s u the share of a moving
//! support (a block on a belt). While it slips its force is -F_k sgn(delta') along d, the
//! sign held as a mode between events. While it sticks, delta'' = 0 is a constraint: with r
//! the other forces (loads, springs, dampers, slipping friction) and D the stuck elements'
//! d, the holding forces lambda solve (D^T M^-1 D) lambda = -(D^T M^-1 r + s u''), and the
//! motion is a = M^-1 (r + D lambda). A stuck element breaks away when |lambda| exceeds its
//! static friction (the one exceeding most first, then the others are decided again), and
//! slips against the direction of its holding force.
//!
//! The events are one function per contact: its rate delta' while it slips (a reversal is
//! a sign change), |lambda| - F_s while it sticks (a breakaway is one). The stepper locates
//! each on its dense output and restarts there in the new mode, so no step straddles a
//! change of the equations.

use super::{jump_now, minv_of, segment_ends, Inputs, Recorder};
use crate::eval::Signal;
use crate::numerics::ode::{
    dopri5, EventAction, Events, Flow, OdeError, OdeSystem, Settings, Step, Tolerance,
};
use faer::Mat;
use std::cell::RefCell;

/// Relative tolerance of the adaptive friction integration.
pub(super) const FRICTION_RTOL: f64 = 1e-9;
/// The self-check's: the run again, 100 times tighter.
pub(super) const FRICTION_CHECK_RTOL: f64 = 1e-11;

/// Events this close together in time without the motion advancing mean the contacts
/// chatter between stick and slip: the run stops and says so.
const STALL_EVENTS: usize = 10_000;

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

/// The equations of a friction run: the linear model, its contacts, and the mode (each
/// contact's sliding direction, +1 or -1, or 0 while it sticks). The mode is shared by the
/// stepper's right-hand side and its events, which switch it.
struct Friction<'a> {
    n: usize,
    minv: Mat<f64>,
    c: &'a Mat<f64>,
    k: &'a Mat<f64>,
    inputs: &'a Inputs,
    contacts: &'a [Contact],
    /// M^-1 d of each contact.
    md: Vec<Vec<f64>>,
    dir: RefCell<Vec<f64>>,
}

impl Friction<'_> {
    fn dot_d(&self, j: usize, y: &[f64]) -> f64 {
        self.contacts[j].d.iter().map(|(i, a)| a * y[*i]).sum()
    }

    /// D^T M^-1 D over the stuck contacts: the couplings of their constraints.
    fn gram(&self, stuck: &[usize]) -> Vec<Vec<f64>> {
        stuck
            .iter()
            .map(|&i| stuck.iter().map(|&j| self.dot_d(i, &self.md[j])).collect())
            .collect()
    }

    /// The other forces: loads, springs, dampers and the slipping contacts.
    fn residual(&self, t: f64, x: &[f64], v: &[f64], dir: &[f64]) -> Vec<f64> {
        let (n, k, c) = (self.n, self.k, self.c);
        let f = self.inputs.force(t);
        let mut r: Vec<f64> = (0..n)
            .map(|i| {
                f[i] - (0..n)
                    .map(|q| k[(i, q)] * x[q] + c[(i, q)] * v[q])
                    .sum::<f64>()
            })
            .collect();
        for (ct, dj) in self.contacts.iter().zip(dir) {
            for (i, a) in &ct.d {
                r[*i] -= ct.kinetic * dj * a;
            }
        }
        r
    }

    fn stuck(dir: &[f64]) -> Vec<usize> {
        (0..dir.len()).filter(|j| dir[*j] == 0.0).collect()
    }

    /// The stuck contacts' holding forces for the residual r.
    fn holding(&self, t: f64, r: &[f64], stuck: &[usize]) -> Vec<f64> {
        let b = stuck
            .iter()
            .map(|&j| {
                let free: f64 = self.md[j].iter().zip(r).map(|(a, b)| a * b).sum();
                -(free + self.contacts[j].support_accel(t))
            })
            .collect();
        solve_small(self.gram(stuck), b)
    }

    fn accel(&self, t: f64, x: &[f64], v: &[f64], dir: &[f64], out: &mut [f64]) {
        let mut r = self.residual(t, x, v, dir);
        let stuck = Self::stuck(dir);
        if !stuck.is_empty() {
            for (&j, l) in stuck.iter().zip(self.holding(t, &r, &stuck)) {
                for (i, a) in &self.contacts[j].d {
                    r[*i] += l * a;
                }
            }
        }
        for (i, o) in out.iter_mut().enumerate().take(self.n) {
            *o = (0..self.n).map(|q| self.minv[(i, q)] * r[q]).sum();
        }
    }

    /// Velocities consistent with the stuck contacts: v -= M^-1 D (D^T M^-1 D)^-1 (rates),
    /// the smallest change in kinetic energy that zeroes them (it removes the event
    /// location's residue).
    fn project(&self, t: f64, v: &mut [f64], dir: &[f64]) {
        let stuck = Self::stuck(dir);
        if stuck.is_empty() {
            return;
        }
        let b = stuck.iter().map(|&j| self.contacts[j].rate(t, v)).collect();
        for (&j, y) in stuck.iter().zip(solve_small(self.gram(&stuck), b)) {
            for (vi, mdi) in v.iter_mut().zip(&self.md[j]) {
                *vi -= mdi * y;
            }
        }
    }

    /// How far each stuck contact's holding force exceeds static friction (> 0: it slips),
    /// as (contact, holding force, excess).
    fn excesses(&self, t: f64, x: &[f64], v: &[f64], dir: &[f64]) -> Vec<(usize, f64, f64)> {
        let stuck = Self::stuck(dir);
        if stuck.is_empty() {
            return Vec::new();
        }
        let r = self.residual(t, x, v, dir);
        stuck
            .iter()
            .zip(self.holding(t, &r, &stuck))
            .map(|(&j, l)| {
                let fs = self.contacts[j].static_force;
                (j, l, l.abs() - fs * (1.0 + 1e-12))
            })
            .collect()
    }

    /// Stick or slip for the contacts at rest (relative rate zero or already stuck): all
    /// start stuck, then `release` decides.
    fn decide(&self, t: f64, x: &[f64], v: &[f64], dir: &mut [f64]) {
        for (j, ct) in self.contacts.iter().enumerate() {
            if dir[j] != 0.0 && ct.rate(t, v) == 0.0 {
                dir[j] = 0.0;
            }
        }
        self.release(t, x, v, dir);
    }

    /// The stuck contact whose holding force exceeds static friction most slips (against
    /// its holding force), and the rest are decided again, until every stuck one holds.
    fn release(&self, t: f64, x: &[f64], v: &[f64], dir: &mut [f64]) {
        loop {
            let worst = self
                .excesses(t, x, v, dir)
                .into_iter()
                .filter(|e| e.2 > 0.0)
                .max_by(|a, b| {
                    let ra = a.2 / self.contacts[a.0].static_force.max(1e-300);
                    let rb = b.2 / self.contacts[b.0].static_force.max(1e-300);
                    ra.total_cmp(&rb)
                });
            match worst {
                Some((j, l, _)) => dir[j] = if l > 0.0 { -1.0 } else { 1.0 },
                None => break,
            }
        }
    }

    /// Decides the mode afresh at (t, y), projecting the velocities onto the stuck set.
    fn settle(&self, t: f64, y: &mut [f64]) {
        let mut dir = self.dir.borrow_mut();
        let (x, v) = y.split_at_mut(self.n);
        self.decide(t, x, v, &mut dir);
        self.project(t, v, &dir);
    }

    /// The mode after contact `which`'s event at (t, y): a slipping contact has come to
    /// rest relative to its surface and sticks unless it must slip back; a stuck one's
    /// holding force has reached static friction, so it slips against that force (the
    /// event is located on or just past the crossing, where the excess is within rounding
    /// of zero and could not decide it). The others are decided again after it.
    fn switch(&self, which: usize, t: f64, y: &mut [f64]) {
        let mut dir = self.dir.borrow_mut();
        let (x, v) = y.split_at_mut(self.n);
        if dir[which] != 0.0 {
            dir[which] = 0.0;
            self.project(t, v, &dir);
        } else if let Some(&(_, l, _)) = self.excesses(t, x, v, &dir).iter().find(|e| e.0 == which)
        {
            dir[which] = if l > 0.0 { -1.0 } else { 1.0 };
        }
        self.release(t, x, v, &mut dir);
        self.project(t, v, &dir);
    }
}

/// y = (x, v), y' = (v, a) in the current mode.
struct FrictionOde<'a, 'b>(&'b Friction<'a>);

impl OdeSystem for FrictionOde<'_, '_> {
    fn len(&self) -> usize {
        2 * self.0.n
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.0.n;
        let (x, v) = y.split_at(n);
        let (dx, dv) = dy.split_at_mut(n);
        dx.copy_from_slice(v);
        self.0.accel(t, x, v, &self.0.dir.borrow(), dv);
    }
}

/// The reversals and breakaways, and the stall watch.
struct FrictionEvents<'a, 'b> {
    f: &'b Friction<'a>,
    count: usize,
    /// The time of the last event and how many came within `near` of it in a row.
    last: f64,
    repeats: usize,
    near: f64,
    stalled_at: Option<f64>,
}

impl Events for FrictionEvents<'_, '_> {
    fn count(&self) -> usize {
        self.f.contacts.len()
    }
    fn eval(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        let f = self.f;
        let (x, v) = y.split_at(f.n);
        let dir = f.dir.borrow();
        for (j, gj) in g.iter_mut().enumerate() {
            if dir[j] != 0.0 {
                *gj = f.contacts[j].rate(t, v);
            }
        }
        for (j, _, excess) in f.excesses(t, x, v, &dir) {
            g[j] = excess;
        }
    }
    fn on_event(&mut self, which: usize, t: f64, y: &mut [f64]) -> EventAction {
        self.count += 1;
        if t - self.last <= self.near {
            self.repeats += 1;
            if self.repeats >= STALL_EVENTS {
                self.stalled_at = Some(t);
                return EventAction::Stop;
            }
        } else {
            self.repeats = 0;
        }
        self.last = t;
        self.f.switch(which, t, y);
        EventAction::Continue
    }
}

/// What a friction run did: its events (reversals and breakaways), its steps, and the time
/// it stalled at, if its events stopped time advancing (contacts chattering between stick
/// and slip).
pub(super) struct FrictionRun {
    pub events: usize,
    pub accepted: usize,
    pub rejected: usize,
    pub stalled_at: Option<f64>,
}

/// The run's equations and start.
pub(super) struct FrictionProblem<'a> {
    pub m: &'a Mat<f64>,
    pub c: &'a Mat<f64>,
    pub k: &'a Mat<f64>,
    pub inputs: &'a Inputs,
    pub contacts: &'a [Contact],
    pub x0: &'a [f64],
    pub v0: &'a [f64],
}

/// Integrates from the initial state over the grid, recording at every grid time; the state
/// jumps of impulses at their times, and no step straddles an input's breakpoint.
pub(super) fn friction_adaptive(
    p: &FrictionProblem,
    grid: &[f64],
    rtol: f64,
    rec: &mut Recorder,
) -> Result<FrictionRun, String> {
    let FrictionProblem {
        m,
        c,
        k,
        inputs,
        contacts,
        x0,
        v0,
    } = *p;
    let n = x0.len();
    let minv = minv_of(m)?;
    let md: Vec<Vec<f64>> = contacts
        .iter()
        .map(|ct| {
            (0..n)
                .map(|i| ct.d.iter().map(|(q, a)| minv[(i, *q)] * a).sum())
                .collect()
        })
        .collect();
    let (Some(&t_first), Some(&t_last)) = (grid.first(), grid.last()) else {
        return Err("the run has no time grid".into());
    };
    let f = Friction {
        n,
        minv,
        c,
        k,
        inputs,
        contacts,
        md,
        dir: RefCell::new(
            contacts
                .iter()
                .map(|ct| {
                    let r = ct.rate(t_first, v0);
                    if r == 0.0 {
                        0.0
                    } else {
                        r.signum()
                    }
                })
                .collect(),
        ),
    };
    // Absolute tolerances: the displacement scale is the largest of the initial state, the
    // static deflection under the largest friction or input force (so a run from rest does
    // not ask for a zero absolute error); the velocity scale that times the fastest
    // frequency, or a support's speed.
    let kmax = (0..n)
        .map(|i| k[(i, i)].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let samples = || grid.iter().step_by((grid.len() / 256).max(1));
    let fmax = contacts
        .iter()
        .map(|f| f.kinetic.abs().max(f.static_force.abs()))
        .chain(samples().map(|&t| inputs.force(t).iter().fold(0.0f64, |a, b| a.max(b.abs()))))
        .fold(0.0, f64::max);
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let xs = norm(x0).max(fmax / kmax).max(1e-300);
    let wmax = (0..n)
        .map(|i| (k[(i, i)].abs() / m[(i, i)].abs().max(1e-300)).sqrt())
        .fold(0.0, f64::max);
    let mut vs = norm(v0).max(xs * wmax).max(1e-300);
    for ct in contacts {
        if let Some((sig, s)) = &ct.support {
            for &t in samples() {
                vs = vs.max((s * sig.derivative_at(t)).abs());
            }
        }
    }
    let mut atol = vec![rtol * xs; n];
    atol.extend(std::iter::repeat_n(rtol * vs, n));
    let mut settings = Settings::new(Tolerance { rtol, atol });
    settings.max_steps = 5_000_000;
    // No step longer than the grid's: while a contact sticks the state stands still, so the
    // error control would let the step grow without bound, and a breakaway whose holding
    // force rises past static friction and falls back within one step (a harmonic load's
    // peak) would go unseen between the step's ends.
    settings.h_max = grid
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);

    let mut y: Vec<f64> = x0.iter().chain(v0).copied().collect();
    let eps = 1e-12 * t_last.abs().max(1e-300);
    // A jump of the state (an impulse, a support's step through a damper): no friction force
    // can hold an impulse, so a contact that moves after it slips the way it moves.
    let jump = |t: f64, y: &mut [f64], rec: &mut Recorder| {
        if let Some(j) = jump_now(inputs, t, eps) {
            rec.before_jump(&y[..n], &y[n..]);
            for i in 0..n {
                y[i] += j.dx[i];
                y[n + i] += j.dv[i];
            }
            let mut dir = f.dir.borrow_mut();
            for (d, ct) in dir.iter_mut().zip(contacts) {
                let r = ct.rate(t, &y[n..]);
                if r != 0.0 {
                    *d = r.signum();
                }
            }
        }
    };
    let mut acc = vec![0.0; n];
    let mut record = |t: f64, y: &[f64], rec: &mut Recorder| {
        f.accel(t, &y[..n], &y[n..], &f.dir.borrow(), &mut acc);
        rec.record(t, &y[..n], &y[n..], &acc);
    };
    jump(t_first, &mut y, rec);
    f.settle(t_first, &mut y);
    record(t_first, &y, rec);
    // Segments between the inputs' breakpoints and jumps: no step straddles one.
    let cuts = segment_ends(grid, inputs, eps);
    let mut events = FrictionEvents {
        f: &f,
        count: 0,
        last: f64::NEG_INFINITY,
        repeats: 0,
        near: 1e-12 * (t_last - t_first).abs().max(1e-300),
        stalled_at: None,
    };
    let (mut accepted, mut rejected) = (0, 0);
    let mut from = 0;
    let mut buf = vec![0.0; 2 * n];
    let mut y_end = y.clone();
    for &to in &cuts {
        let (t0, t1) = (grid[from], grid[to]);
        // The grid's times inside the segment are recorded from the dense output of the step
        // that holds them, in that step's mode; the segment's end after its jump, below.
        let wanted = &grid[from + 1..to];
        let mut next = 0;
        let mut on_step = |s: &Step| -> Flow {
            while next < wanted.len() && wanted[next] <= s.t1() {
                s.at(wanted[next], &mut buf);
                record(wanted[next], &buf, rec);
                next += 1;
            }
            y_end.copy_from_slice(s.y1());
            Flow::Continue
        };
        let summary = dopri5(
            &mut FrictionOde(&f),
            t0,
            &y,
            t1,
            &settings,
            &mut events,
            &mut on_step,
        );
        let summary = match summary {
            Ok(s) => s,
            Err(OdeError::TooManySteps { t, .. }) | Err(OdeError::StepCollapsed { t, .. }) => {
                events.stalled_at = Some(t);
                break;
            }
            Err(e) => return Err(format!("the friction integration failed: {e}")),
        };
        accepted += summary.accepted;
        rejected += summary.rejected;
        if events.stalled_at.is_some() {
            break;
        }
        // A sample the dense output did not reach (by round-off at the segment's end).
        while next < wanted.len() {
            record(wanted[next], &y_end, rec);
            next += 1;
        }
        y.copy_from_slice(&y_end);
        if jump_now(inputs, t1, eps).is_some() {
            jump(t1, &mut y, rec);
        }
        // The loads may change at a breakpoint: a stuck contact may break away there.
        f.settle(t1, &mut y);
        record(t1, &y, rec);
        from = to;
    }
    Ok(FrictionRun {
        events: events.count,
        accepted,
        rejected,
        stalled_at: events.stalled_at,
    })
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
