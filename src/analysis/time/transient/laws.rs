//! A nonlinear model in the time domain (language rule 22): M x'' + C x' + K x +
//! sum_l a_l f_l(a_l . x + s_l u_l(t), a_l . x' + s_l u_l'(t)) = F(t), with K and C the
//! linear elements' alone. Integrated by adaptive Dormand-Prince 5(4) at 1e-9 relative, its
//! steps cut at every stop's contact (an event where a gap law changes branch); a run whose
//! steps collapse (a stiff model) is done again by the Rosenbrock method; `rk4` and `euler`
//! on request, at the run's step. Samples come from the method's dense output.

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;
use crate::analysis::nonlinear::system::Rows;
use crate::numerics::force_law::{Dual, Law};
use crate::numerics::ode::{
    dopri5, rk4, rosenbrock, EventAction, Events, Flow, OdeError, OdeSystem, Settings, Step,
    Summary, Tolerance,
};

/// Relative tolerance of the adaptive nonlinear integration (rule 22).
pub(super) const LAWS_RTOL: f64 = 1e-9;
/// The self-check's: the same run 100 times tighter.
pub(super) const LAWS_CHECK_RTOL: f64 = 1e-11;

/// One force law on the run's coordinates.
pub(super) struct RunLaw {
    pub a: Vec<(usize, f64)>,
    /// A moving support's share of the deflection: (its motion, coefficient).
    pub support: Option<(Signal, f64)>,
    pub law: Law,
}

impl RunLaw {
    fn state(&self, t: f64, x: &[f64], v: &[f64]) -> (f64, f64) {
        let (mut d, mut r) = (0.0, 0.0);
        for (i, c) in &self.a {
            d += c * x[*i];
            r += c * v[*i];
        }
        if let Some((sig, s)) = &self.support {
            d += s * sig.at(t);
            r += s * sig.derivative_at(t);
        }
        (d, r)
    }
}

/// y = [x, v]; y' = [v, M^-1 (F(t) - K x - C v - sum a f)].
struct Motion<'a> {
    n: usize,
    minv: Rows,
    k: Rows,
    c: Rows,
    laws: &'a [RunLaw],
    inputs: &'a Inputs,
    u: Vec<f64>,
    r: Vec<f64>,
    stack: Vec<Dual>,
    /// Dense copies for the Jacobian (stiff route only).
    minv_dense: &'a Mat<f64>,
    k_dense: &'a Mat<f64>,
    c_dense: &'a Mat<f64>,
}

impl<'a> Motion<'a> {
    fn new(
        minv: &'a Mat<f64>,
        k: &'a Mat<f64>,
        c: &'a Mat<f64>,
        laws: &'a [RunLaw],
        inputs: &'a Inputs,
    ) -> Motion<'a> {
        let n = minv.nrows();
        Motion {
            n,
            minv: Rows::from_dense(minv),
            k: Rows::from_dense(k),
            c: Rows::from_dense(c),
            laws,
            inputs,
            u: vec![0.0; inputs.signals.len()],
            r: vec![0.0; n],
            stack: Vec::new(),
            minv_dense: minv,
            k_dense: k,
            c_dense: c,
        }
    }

    fn accel(&mut self, t: f64, x: &[f64], v: &[f64], a: &mut [f64]) {
        let n = self.n;
        let mut r = std::mem::take(&mut self.r);
        self.inputs.force_into(t, &mut self.u, &mut r);
        self.k.mul_sub(x, &mut r);
        self.c.mul_sub(v, &mut r);
        for l in self.laws {
            let (d, rate) = l.state(t, x, v);
            let f = l.law.eval(d, rate, &mut self.stack).v;
            for (i, c) in &l.a {
                r[*i] -= c * f;
            }
        }
        a.iter_mut().for_each(|x| *x = 0.0);
        self.minv.mul_add(&r[..n], a);
        self.r = r;
    }
}

impl OdeSystem for Motion<'_> {
    fn len(&self) -> usize {
        2 * self.n
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let n = self.n;
        let (x, v) = y.split_at(n);
        let (dx, dv) = dy.split_at_mut(n);
        dx.copy_from_slice(v);
        self.accel(t, x, v, dv);
    }
    /// [[0, I], [-M^-1 Kt, -M^-1 Ct]], Kt and Ct the tangents of K, C and the laws.
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        let n = self.n;
        let (x, v) = y.split_at(n);
        let mut kt = self.k_dense.clone();
        let mut ct = self.c_dense.clone();
        for l in self.laws {
            let (d, rate) = l.state(t, x, v);
            let f = l.law.eval(d, rate, &mut self.stack);
            for (i, ci) in &l.a {
                for (j, cj) in &l.a {
                    kt[(*i, *j)] += f.dd * ci * cj;
                    ct[(*i, *j)] += f.dr * ci * cj;
                }
            }
        }
        let mk = self.minv_dense * &kt;
        let mc = self.minv_dense * &ct;
        let m2 = 2 * n;
        jac.iter_mut().for_each(|j| *j = 0.0);
        for i in 0..n {
            jac[i * m2 + n + i] = 1.0;
            for j in 0..n {
                jac[(n + i) * m2 + j] = -mk[(i, j)];
                jac[(n + i) * m2 + n + j] = -mc[(i, j)];
            }
        }
        true
    }
}

/// The stops' contacts: g = delta - kink for every kink of every law.
struct Contacts<'a> {
    kinks: Vec<(usize, f64)>,
    laws: &'a [RunLaw],
    n: usize,
    count: usize,
}

impl Events for Contacts<'_> {
    fn count(&self) -> usize {
        self.kinks.len()
    }
    fn eval(&mut self, t: f64, y: &[f64], g: &mut [f64]) {
        let (x, v) = y.split_at(self.n);
        for (gi, (l, kink)) in g.iter_mut().zip(&self.kinks) {
            *gi = self.laws[*l].state(t, x, v).0 - kink;
        }
    }
    fn on_event(&mut self, _which: usize, _t: f64, _y: &mut [f64]) -> EventAction {
        self.count += 1;
        EventAction::Continue
    }
}

/// A segment's samples, (t, state) laid out flat: one is kept per step, so a long run
/// makes hundreds of thousands, and a vector each would be an allocation each.
struct Samples {
    stride: usize,
    data: Vec<f64>,
}

impl Samples {
    fn new(states: usize) -> Samples {
        Samples {
            stride: states + 1,
            data: Vec::new(),
        }
    }
    fn clear(&mut self) {
        self.data.clear();
    }
    fn push(&mut self, t: f64, y: &[f64]) {
        self.data.push(t);
        self.data.extend_from_slice(y);
    }
    fn len(&self) -> usize {
        self.data.len() / self.stride
    }
    fn get(&self, i: usize) -> (f64, &[f64]) {
        let row = &self.data[i * self.stride..(i + 1) * self.stride];
        (row[0], &row[1..])
    }
    fn last_t(&self) -> Option<f64> {
        self.len().checked_sub(1).map(|i| self.get(i).0)
    }
    /// Repeats the last state (or `y`) at time t.
    fn repeat_last(&mut self, t: f64, y: &[f64]) {
        let start = self.data.len();
        match self.len().checked_sub(1) {
            Some(i) => {
                let from = i * self.stride + 1;
                self.data.push(t);
                self.data.extend_from_within(from..start);
            }
            None => self.push(t, y),
        }
    }
}

/// Forward Euler on the grid's steps from `from` to `to` (the classroom scheme).
fn euler(
    sys: &mut Motion,
    grid: &[f64],
    from: usize,
    to: usize,
    y0: &[f64],
    samples: &mut Samples,
) {
    samples.clear();
    let mut y = y0.to_vec();
    let mut dy = vec![0.0; y.len()];
    for i in from..to {
        let h = grid[i + 1] - grid[i];
        sys.rhs(grid[i], &y, &mut dy);
        for (yi, d) in y.iter_mut().zip(&dy) {
            *yi += h * d;
        }
        samples.push(grid[i + 1], &y);
    }
}

/// What the run did, for its notes.
pub(super) struct LawsRun {
    pub method: &'static str,
    pub accepted: usize,
    pub rejected: usize,
    pub contacts: usize,
    pub stiff_segments: usize,
}

/// A nonlinear run's equations and start: M, the linear elements' C and K, the laws, the
/// inputs and the initial state on the run's coordinates.
pub(super) struct LawsProblem<'a> {
    pub m: &'a Mat<f64>,
    pub c: &'a Mat<f64>,
    pub k: &'a Mat<f64>,
    pub laws: &'a [RunLaw],
    pub inputs: &'a Inputs,
    pub x0: &'a [f64],
    pub v0: &'a [f64],
}

/// Integrates from the initial state over the grid, recording at every grid time; the state
/// jumps of impulses at their times.
pub(super) fn laws_run(
    p: &LawsProblem,
    grid: &[f64],
    fixed: Option<Method>,
    rtol: f64,
    rec: &mut Recorder,
) -> Result<LawsRun, String> {
    let LawsProblem {
        m,
        c,
        k,
        laws,
        inputs,
        x0,
        v0,
    } = *p;
    let n = x0.len();
    let minv = minv_of(m)?;
    let mut sys = Motion::new(&minv, k, c, laws, inputs);
    // Absolute tolerances: the displacement scale is the largest of the initial state and
    // the static deflection under the largest input force (so a run from rest does not ask
    // for a zero absolute error); the velocity scale that times the fastest linear
    // frequency.
    let kmax = (0..n).map(|i| k[(i, i)].abs()).fold(0.0, f64::max);
    let kt_max = laws
        .iter()
        .map(|l| {
            let f = l.law.eval(0.0, 0.0, &mut Vec::new());
            f.dd.abs() * l.a.iter().map(|(_, c)| c * c).sum::<f64>()
        })
        .fold(kmax, f64::max)
        .max(f64::MIN_POSITIVE);
    let fmax = grid
        .iter()
        .step_by((grid.len() / 256).max(1))
        .map(|&t| inputs.force(t).iter().fold(0.0f64, |a, b| a.max(b.abs())))
        .fold(0.0, f64::max);
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let xs = norm(x0).max(fmax / kt_max).max(1e-12);
    let wmax = (0..n)
        .map(|i| (k[(i, i)].abs().max(kt_max) / m[(i, i)].abs().max(f64::MIN_POSITIVE)).sqrt())
        .fold(0.0, f64::max);
    let vs = norm(v0).max(xs * wmax).max(1e-12);
    let mut atol = vec![rtol * xs; n];
    atol.extend(std::iter::repeat_n(rtol * vs, n));
    let tol = Tolerance { rtol, atol };
    let mut kinks = Vec::new();
    for (i, l) in laws.iter().enumerate() {
        for kk in l.law.kinks() {
            kinks.push((i, kk));
        }
    }
    let mut contacts = Contacts {
        kinks,
        laws,
        n,
        count: 0,
    };
    let mut y: Vec<f64> = x0.iter().chain(v0).copied().collect();
    let (mut accepted, mut rejected, mut stiff_segments) = (0, 0, 0);
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let jump = |t: f64, y: &mut [f64], rec: &mut Recorder| {
        if let Some(j) = jump_now(inputs, t, eps) {
            rec.before_jump(&y[..n], &y[n..]);
            for i in 0..n {
                y[i] += j.dx[i];
                y[n + i] += j.dv[i];
            }
        }
    };
    let mut acc = vec![0.0; n];
    let mut record = |sys: &mut Motion, t: f64, y: &[f64], rec: &mut Recorder| {
        sys.accel(t, &y[..n], &y[n..], &mut acc);
        rec.record(t, &y[..n], &y[n..], &acc);
    };
    let Some(&t_first) = grid.first() else {
        return Err("the run has no time grid".into());
    };
    jump(t_first, &mut y, rec);
    record(&mut sys, t_first, &y, rec);
    // Segments between the inputs' kinks and jumps: no step straddles one.
    let cuts = segment_ends(grid, inputs, eps);
    let mut from = 0;
    let method = match fixed {
        Some(Method::Rk4) => "rk4",
        Some(Method::Euler) => "euler",
        _ => "Dormand-Prince 5(4)",
    };
    let mut h_next: Option<f64> = None;
    // The samples of a segment, kept until it succeeds (a stiff retry redoes it).
    let mut samples = Samples::new(2 * n);
    for &to in &cuts {
        let (t0, t1) = (grid[from], grid[to]);
        let wanted = &grid[from + 1..=to];
        let run = |scheme: u8,
                   sys: &mut Motion,
                   contacts: &mut Contacts,
                   samples: &mut Samples,
                   h0: Option<f64>|
         -> Result<Summary, OdeError> {
            samples.clear();
            let mut next = 0;
            let mut buf = vec![0.0; 2 * n];
            let mut on_step = |s: &Step| -> Flow {
                while next < wanted.len() && wanted[next] <= s.t1() * (1.0 + 1e-14) + 1e-300 {
                    let t = wanted[next].min(s.t1());
                    s.at(t, &mut buf);
                    samples.push(wanted[next], &buf);
                    next += 1;
                }
                // Every step's end is recorded too, so the peaks (a stop's contact force
                // above all, over in a fraction of the grid's step) are found between the
                // method's own steps, which its error control and the contact events keep
                // short where the motion turns.
                let t1 = s.t1();
                if samples
                    .last_t()
                    .is_none_or(|l| t1 - l > 1e-13 * t1.abs().max(1e-300))
                    && next < wanted.len()
                {
                    samples.push(t1, s.y1());
                }
                Flow::Continue
            };
            let mut settings = Settings::new(Tolerance {
                rtol: tol.rtol,
                atol: tol.atol.clone(),
            });
            settings.h_initial = h0;
            settings.max_steps = 5_000_000;
            let out = match scheme {
                0 => dopri5(sys, t0, &y, t1, &settings, contacts, &mut on_step),
                1 => rosenbrock(sys, t0, &y, t1, &settings, contacts, &mut on_step),
                _ => {
                    let steps = (to - from).max(1);
                    rk4(sys, t0, &y, t1, steps, &mut on_step)
                }
            }?;
            // A last sample the dense output did not reach (t1 itself, by round-off).
            while next < wanted.len() {
                samples.repeat_last(wanted[next], &y);
                next += 1;
            }
            Ok(out)
        };
        let summary = match fixed {
            Some(Method::Rk4) => run(2, &mut sys, &mut contacts, &mut samples, None)
                .map_err(|e| format!("the RK4 run failed: {e}"))?,
            Some(Method::Euler) => {
                euler(&mut sys, grid, from, to, &y, &mut samples);
                Summary {
                    accepted: to - from,
                    rejected: 0,
                    rhs_evaluations: to - from,
                    jacobians: 0,
                    events: 0,
                    t_reached: t1,
                    stopped_by_event: false,
                    stiffness_detected: false,
                    h_last: 0.0,
                }
            }
            _ => match run(0, &mut sys, &mut contacts, &mut samples, h_next) {
                Ok(s) if !s.stiffness_detected => s,
                // Stiff (the explicit steps collapse, or stay at the stability limit): the
                // segment again by the linearly implicit method.
                Ok(_)
                | Err(OdeError::StepCollapsed { .. })
                | Err(OdeError::TooManySteps { .. }) => {
                    stiff_segments += 1;
                    run(1, &mut sys, &mut contacts, &mut samples, None)
                        .map_err(|e| format!("the stiff (Rosenbrock) integration failed: {e}"))?
                }
                Err(e) => return Err(format!("the adaptive integration failed: {e}")),
            },
        };
        accepted += summary.accepted;
        rejected += summary.rejected;
        if summary.h_last > 0.0 && summary.h_last.is_finite() {
            h_next = Some(summary.h_last);
        }
        // Every sample but the segment's end as it is; the end (the next segment's start)
        // after the jump an input makes there, the state before it kept by the recorder.
        let last = samples.len().saturating_sub(1);
        for i in 0..samples.len() {
            let (t, s) = samples.get(i);
            if i == last {
                y.copy_from_slice(s);
                jump(t, &mut y, rec);
                record(&mut sys, t, &y, rec);
            } else {
                record(&mut sys, t, s, rec);
            }
        }
        from = to;
    }
    Ok(LawsRun {
        method,
        accepted,
        rejected,
        contacts: contacts.count,
        stiff_segments,
    })
}

/// Newmark average acceleration on the force laws (gamma = 1/2, beta = 1/4; Chopra,
/// Dynamics of Structures, sec. 5.7, the Newton-Raphson form of table 5.7.1): at each step
/// the residual M a + C v + K x + sum a_l f_l(x, v) - F(t) = 0 in the end displacement, with
/// a = 4/h^2 (x - x_n) - 4/h v_n - a_n and v = v_n + h/2 (a_n + a), solved by Newton on the
/// tangent 4/h^2 M + 2/h (C + C_t) + K + K_t until the correction is 1e-10 of the motion.
/// Dense: a classroom method for small models.
pub(super) fn laws_newmark(
    p: &LawsProblem,
    grid: &[f64],
    rec: &mut Recorder,
) -> Result<usize, String> {
    let LawsProblem {
        m,
        c,
        k,
        laws,
        inputs,
        x0,
        v0,
    } = *p;
    let n = x0.len();
    let minv = minv_of(m)?;
    let mut sys = Motion::new(&minv, k, c, laws, inputs);
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let (mut x, mut v) = (x0.to_vec(), v0.to_vec());
    let Some(&t0) = grid.first() else {
        return Err("the run has no time grid".into());
    };
    let jump = |t: f64, x: &mut [f64], v: &mut [f64], rec: &mut Recorder| {
        if let Some(j) = jump_now(inputs, t, eps) {
            rec.before_jump(x, v);
            for i in 0..n {
                x[i] += j.dx[i];
                v[i] += j.dv[i];
            }
        }
    };
    jump(t0, &mut x, &mut v, rec);
    let mut a = vec![0.0; n];
    sys.accel(t0, &x, &v, &mut a);
    rec.record(t0, &x, &v, &a);
    let mut iterations = 0;
    let mut f = vec![0.0; n];
    let mut u = vec![0.0; inputs.signals.len()];
    let mut stack = Vec::new();
    for w in grid.windows(2) {
        let (t, h) = (w[1], w[1] - w[0]);
        inputs.force_into(t, &mut u, &mut f);
        // The start: the step of the last acceleration (a predictor).
        let mut xn: Vec<f64> = (0..n)
            .map(|i| x[i] + h * v[i] + 0.5 * h * h * a[i])
            .collect();
        let scale = xn
            .iter()
            .chain(&x)
            .fold(0.0f64, |s, q| s.max(q.abs()))
            .max(1e-300);
        let mut converged = false;
        let (mut an, mut vn) = (vec![0.0; n], vec![0.0; n]);
        for _ in 0..50 {
            iterations += 1;
            for i in 0..n {
                an[i] = 4.0 / (h * h) * (xn[i] - x[i]) - 4.0 / h * v[i] - a[i];
                vn[i] = v[i] + 0.5 * h * (a[i] + an[i]);
            }
            // r = M a + C v + K x + laws - F, and its tangent in x.
            let mut r: Vec<f64> = (0..n)
                .map(|i| {
                    (0..n)
                        .map(|j| m[(i, j)] * an[j] + c[(i, j)] * vn[j] + k[(i, j)] * xn[j])
                        .sum::<f64>()
                        - f[i]
                })
                .collect();
            let mut jac = Mat::<f64>::from_fn(n, n, |i, j| {
                4.0 / (h * h) * m[(i, j)] + 2.0 / h * c[(i, j)] + k[(i, j)]
            });
            for l in laws {
                let (d, rate) = l.state(t, &xn, &vn);
                let fl = l.law.eval(d, rate, &mut stack);
                let slope = fl.dd + 2.0 / h * fl.dr;
                for (p, cp) in &l.a {
                    r[*p] += cp * fl.v;
                    for (q, cq) in &l.a {
                        jac[(*p, *q)] += slope * cp * cq;
                    }
                }
            }
            let neg: Vec<f64> = r.iter().map(|x| -x).collect();
            let (dx, _) = crate::numerics::dense::solve_real(&jac, &neg);
            if dx.iter().any(|d| !d.is_finite()) {
                return Err(format!(
                    "Newmark's Newton iteration broke down at t = {} s (a singular tangent)",
                    format_sig(t, 4)
                ));
            }
            for (q, d) in xn.iter_mut().zip(&dx) {
                *q += d;
            }
            if dx.iter().fold(0.0f64, |s, d| s.max(d.abs())) <= 1e-10 * scale {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(format!(
                "Newmark's Newton iteration did not converge at t = {} s; give a shorter `step`",
                format_sig(t, 4)
            ));
        }
        for i in 0..n {
            an[i] = 4.0 / (h * h) * (xn[i] - x[i]) - 4.0 / h * v[i] - a[i];
            vn[i] = v[i] + 0.5 * h * (a[i] + an[i]);
        }
        x = xn;
        v = vn;
        a = an;
        if jump_now(inputs, t, eps).is_some() {
            jump(t, &mut x, &mut v, rec);
            sys.accel(t, &x, &v, &mut a);
        }
        rec.record(t, &x, &v, &a);
    }
    Ok(iterations)
}
