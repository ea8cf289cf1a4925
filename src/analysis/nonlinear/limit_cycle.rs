//! `analysis limit_cycle` (language rule 26): a self-excited model's periodic orbit. The
//! model runs autonomous (its loads left out, with a note) from its `initial` state by
//! Dormand-Prince 5(4) at 1e-10 until two successive returns to the section v_1 = 0 (a
//! maximum of the first coordinate) agree to 1e-8 (at most 1,000 cycles); the cycle is
//! then refined by shooting: Newton on phi_T(y) - y = 0 with the phase condition v_1 = 0,
//! the monodromy matrix from the variational equations integrated beside the state. Its
//! nontrivial Floquet multipliers (the monodromy's eigenvalues but the one at 1) decide
//! stability. One coordinate also gets the averaging estimate: A with
//! integral_0^2pi h(A cos phi, -A w0 sin phi) sin phi dphi = 0 for x'' + w0^2 x = h.

use super::system::{dense_mass, FreeMotion, NonlinearSystem};
use crate::analysis::error::{AnalysisError, AnalysisWarning};
use crate::analysis::registry::{Analysis, Needs, Solved};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey};
use crate::model::CoordKind;
use crate::numerics::dense::solve_real;
use crate::numerics::ode::{
    dopri5, EventAction, Events, Flow, NoEvents, OdeSystem, Settings, Step, Tolerance,
};
use crate::units::{format_sig, Dim};
use faer::Mat;
use std::f64::consts::TAU;

#[derive(Clone, Debug)]
pub struct LimitCycleResult {
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub period: f64,
    /// (max - min) / 2 per coordinate over the cycle.
    pub amplitude: Vec<f64>,
    /// |mu| of the nontrivial Floquet multipliers, largest first.
    pub multipliers: Vec<f64>,
    pub stable: bool,
    /// Returns to the section before the cycle was taken, and Newton's iterations.
    pub cycles: usize,
    pub newton: usize,
    /// One coordinate: the averaging estimate (amplitude, period).
    pub averaged: Option<(f64, f64)>,
    /// The cycle in the first coordinate's phase plane (x, x'), for `--out`.
    pub orbit: Vec<(f64, f64)>,
}

pub struct LimitCycle;

impl Analysis for LimitCycle {
    fn word(&self) -> &'static str {
        "limit_cycle"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[]
    }

    fn takes_laws(&self) -> bool {
        true
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let r = run(ctx, def)?;
        let q = quantities(&r);
        Ok(Solved::new(r, q))
    }
}

/// The state and its monodromy Phi together: y' = f(y), Phi' = J(y) Phi.
struct Variational<'a, 'b> {
    free: &'b mut FreeMotion<'a>,
}

impl OdeSystem for Variational<'_, '_> {
    fn len(&self) -> usize {
        let m = self.free.len();
        m + m * m
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let m = self.free.len();
        let (s, phi) = y.split_at(m);
        let (ds, dphi) = dy.split_at_mut(m);
        self.free.rhs(t, s, ds);
        let jac = self.free.jacobian_at(s);
        for i in 0..m {
            for j in 0..m {
                dphi[i * m + j] = (0..m).map(|q| jac[i * m + q] * phi[q * m + j]).sum();
            }
        }
    }
}

/// Returns to the section v_c = 0 from above (a maximum of x_c).
struct Returns {
    c: usize,
    n: usize,
    /// (t, state) at each return.
    hits: Vec<(f64, Vec<f64>)>,
    converged: bool,
}

impl Events for Returns {
    fn count(&self) -> usize {
        1
    }
    fn eval(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[self.n + self.c];
    }
    fn on_event(&mut self, _which: usize, t: f64, y: &mut [f64]) -> EventAction {
        // Crossings alternate between the extremes of x_c: a cycle is two of them.
        self.hits.push((t, y.to_vec()));
        let k = self.hits.len();
        // Every other crossing is a maximum; compare each with the one two crossings back.
        if k >= 5 {
            let (a, b) = (&self.hits[k - 1], &self.hits[k - 3]);
            let dx =
                a.1.iter()
                    .zip(&b.1)
                    .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            let period = a.0 - b.0;
            let prev = b.0 - self.hits[k - 5].0;
            // Against the motion's own size now: a decaying motion's returns shrink by a
            // fixed fraction a cycle, which a fixed scale would come to call settled.
            let size = a.1.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if dx <= 1e-8 * size.max(1e-300) && (period - prev).abs() <= 1e-8 * period {
                self.converged = true;
                return EventAction::Stop;
            }
        }
        EventAction::Continue
    }
}

fn failed(def: &AnalysisDef, message: String) -> AnalysisError {
    AnalysisError::Failed {
        span: def.span,
        message,
    }
}

fn run(ctx: &Context, def: &AnalysisDef) -> Result<LimitCycleResult, AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    if n == 0 || n > 50 {
        return Err(AnalysisError::Option {
            span: def.kind_span,
            message: format!(
                "`analysis limit_cycle` takes models of 1 to 50 coordinates; this one has {n}"
            ),
            label: "too many coordinates".into(),
            help: Some(
                "a limit cycle of a large model: run `analysis transient` and read its peaks"
                    .into(),
            ),
        });
    }
    if !a.loads.is_empty() || !a.supports.is_empty() {
        ctx.warn(AnalysisWarning::Note {
            span: def.span,
            message: "a limit cycle is of the autonomous model: its loads and support motion are left out".into(),
            label: "this analysis".into(),
            help: None,
        });
    }
    let m = dense_mass(a);
    let sys = NonlinearSystem::new(a);
    let mut free = FreeMotion::new(&sys, &m, vec![0.0; n], &[]).ok_or_else(|| {
        failed(
            def,
            "a limit cycle needs inertia on every coordinate (the mass matrix is singular)".into(),
        )
    })?;
    // Without damping every orbit near a center is periodic: a family, no isolated cycle.
    if sys.is_conservative() {
        return Err(AnalysisError::Option {
            span: def.kind_span,
            message: "the model is conservative (no damping, no law in `rate`): its periodic orbits form a family, and none is an isolated limit cycle".into(),
            label: "no self-excitation".into(),
            help: Some("`analysis period` gives the period of the orbit from each amplitude".into()),
        });
    }
    let mut y0 = vec![0.0; 2 * n];
    for (dof, x, v) in &a.initial {
        y0[dof.index()] = *x;
        y0[n + dof.index()] = *v;
    }
    let scale0 = y0.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    if scale0 == 0.0 {
        return Err(AnalysisError::Option {
            span: def.span,
            message:
                "`analysis limit_cycle` starts from the `initial` state, and the model is at rest"
                    .into(),
            label: "no initial state".into(),
            help: Some("e.g. `initial m { displacement = 0.5 m }`".into()),
        });
    }
    // The linear period about rest sets the time scale and the run's length.
    let k0: Vec<f64> = sys.tangent_k(&vec![0.0; n], &vec![0.0; n], &[], &[]);
    let w0 = (0..n)
        .map(|i| (k0[i * n + i].abs() / m[(i, i)].max(f64::MIN_POSITIVE)).sqrt())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let linear = TAU / w0;
    // Phase 1: integrate until successive returns agree.
    let c = 0;
    let mut returns = Returns {
        c,
        n,
        hits: Vec::new(),
        converged: false,
    };
    let tol = Tolerance {
        rtol: 1e-10,
        atol: vec![1e-12 * scale0.max(1e-300); 2 * n]
            .into_iter()
            .enumerate()
            .map(|(i, a)| if i < n { a } else { a * w0 })
            .collect(),
    };
    let mut settings = Settings::new(tol);
    settings.max_steps = 20_000_000;
    let mut grown = scale0;
    let mut on_step = |s: &Step| {
        grown = s.y1().iter().fold(grown, |g, x| g.max(x.abs()));
        if grown > 1e8 * scale0 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    };
    let t_max = 2000.0 * linear;
    let summary = dopri5(
        &mut free,
        0.0,
        &y0,
        t_max,
        &settings,
        &mut returns,
        &mut on_step,
    )
    .map_err(|e| failed(def, format!("the integration to the cycle failed: {e}")))?;
    if grown > 1e8 * scale0
        || summary.t_reached < t_max && !returns.converged && !summary.stopped_by_event
    {
        return Err(failed(def, format!(
            "the motion diverges (it grew past {} times its initial size by t = {} s): no limit cycle",
            format_sig(1e8, 2),
            format_sig(summary.t_reached, 4)
        )));
    }
    let hits = &returns.hits;
    let last = hits
        .last()
        .map(|h| h.1.iter().fold(0.0f64, |s, x| s.max(x.abs())))
        .unwrap_or(0.0);
    // Returns that agree because the motion has died away are an equilibrium, not a cycle
    // (a damped linear model's returns also keep one period).
    if last < 1e-6 * scale0 {
        return Err(failed(def, "the motion decays to an equilibrium: the model has no limit cycle from this initial state".into()));
    }
    if !returns.converged {
        if hits.len() < 2 {
            return Err(failed(def, "the motion decays to an equilibrium: the model has no limit cycle from this initial state".into()));
        }
        return Err(failed(def, format!(
            "the returns did not settle to 1e-8 within 1,000 cycles (t = {} s); the motion may be quasi-periodic or chaotic",
            format_sig(summary.t_reached, 4)
        )));
    }
    let k = hits.len();
    let mut z = hits[k - 1].1.clone();
    let mut period = hits[k - 1].0 - hits[k - 3].0;
    let cycles = k / 2;
    // Phase 2: shooting.
    let m2 = 2 * n;
    let mut newton = 0;
    let mut phi_t = Mat::<f64>::identity(m2, m2);
    for _ in 0..12 {
        newton += 1;
        let mut start = z.clone();
        for i in 0..m2 {
            for j in 0..m2 {
                start.push(if i == j { 1.0 } else { 0.0 });
            }
        }
        let mut var = Variational { free: &mut free };
        let mut atol = vec![1e-13 * scale0; m2];
        atol.extend(std::iter::repeat_n(1e-11, m2 * m2));
        let mut s2 = Settings::new(Tolerance { rtol: 1e-11, atol });
        s2.max_steps = 20_000_000;
        let mut end = Vec::new();
        dopri5(
            &mut var,
            0.0,
            &start,
            period,
            &s2,
            &mut NoEvents,
            &mut |s: &Step| {
                if s.t1() >= period {
                    end = s.y1().to_vec();
                }
                Flow::Continue
            },
        )
        .map_err(|e| failed(def, format!("the shooting integration failed: {e}")))?;
        if end.len() != m2 + m2 * m2 {
            return Err(failed(def, "the shooting integration ended early".into()));
        }
        let (yt, phi) = end.split_at(m2);
        phi_t = Mat::from_fn(m2, m2, |i, j| phi[i * m2 + j]);
        let mut f_end = vec![0.0; m2];
        free.rhs(0.0, yt, &mut f_end);
        // [[Phi - I, f(y_T)], [e_c^T (on v_c), 0]] [dz; dT] = [z - y_T; -v_c(z)]
        let size = m2 + 1;
        let mat = Mat::from_fn(size, size, |i, j| {
            if i < m2 && j < m2 {
                phi_t[(i, j)] - if i == j { 1.0 } else { 0.0 }
            } else if i < m2 {
                f_end[i]
            } else if j == n + c {
                1.0
            } else {
                0.0
            }
        });
        let mut rhs: Vec<f64> = (0..m2).map(|i| z[i] - yt[i]).collect();
        rhs.push(-z[n + c]);
        let (d, _) = solve_real(&mat, &rhs);
        if d.iter().any(|x| !x.is_finite()) {
            return Err(failed(
                def,
                "the shooting Newton step is singular (the cycle is not isolated)".into(),
            ));
        }
        for i in 0..m2 {
            z[i] += d[i];
        }
        period += d[m2];
        let change = d[..m2].iter().fold(0.0f64, |s, x| s.max(x.abs()));
        if change <= 1e-12 * scale0.max(last) && d[m2].abs() <= 1e-12 * period {
            break;
        }
    }
    // Shooting refines the cycle it starts on; one that moved far from it (towards an
    // equilibrium, or another orbit) is not the cycle the integration settled on.
    let refined = z.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if refined.is_nan() || refined <= 0.5 * last || refined >= 2.0 * last {
        return Err(failed(
            def,
            "the shooting refinement left the orbit the integration settled on (the cycle is not isolated, or not attracting from this state)".into(),
        ));
    }
    // Floquet multipliers: the monodromy's eigenvalues, the trivial one (nearest 1) out.
    let eig = phi_t
        .eigenvalues()
        .map_err(|_| failed(def, "the monodromy matrix's eigenvalues failed".into()))?;
    let trivial = (0..eig.len()).min_by(|&i, &j| {
        let d = |k: usize| (eig[k].re - 1.0).hypot(eig[k].im);
        d(i).total_cmp(&d(j))
    });
    let mut mus: Vec<f64> = (0..eig.len())
        .filter(|&i| Some(i) != trivial)
        .map(|i| eig[i].re.hypot(eig[i].im))
        .collect();
    mus.sort_by(|a, b| b.total_cmp(a));
    let stable = mus.iter().all(|m| *m < 1.0 - 1e-6);
    // The cycle's extent: one period from z with every velocity's zero located.
    let mut extent = Extent {
        n,
        lo: z[..n].to_vec(),
        hi: z[..n].to_vec(),
    };
    let mut s3 = Settings::new(Tolerance {
        rtol: 1e-11,
        atol: vec![1e-13 * scale0; m2],
    });
    s3.max_steps = 20_000_000;
    let mut orbit = vec![(z[0], z[n])];
    let mut buf = vec![0.0; m2];
    dopri5(
        &mut free,
        0.0,
        &z,
        period,
        &s3,
        &mut extent,
        &mut |s: &Step| {
            for k in 1..=8 {
                s.at(s.t0() + (s.t1() - s.t0()) * k as f64 / 8.0, &mut buf);
                orbit.push((buf[0], buf[n]));
            }
            Flow::Continue
        },
    )
    .map_err(|e| failed(def, format!("the cycle's integration failed: {e}")))?;
    let amplitude: Vec<f64> = extent
        .lo
        .iter()
        .zip(&extent.hi)
        .map(|(l, h)| 0.5 * (h - l))
        .collect();
    let averaged = if n == 1 {
        averaging(&sys, m[(0, 0)], k0[0], amplitude[0])
    } else {
        None
    };
    Ok(LimitCycleResult {
        coordinates: a.dofs.iter().map(|d| d.name.clone()).collect(),
        kinds: a.dofs.iter().map(|d| d.kind).collect(),
        period,
        amplitude,
        multipliers: mus,
        stable,
        cycles,
        newton,
        averaged,
        orbit,
    })
}

/// Every coordinate's extremes over a run, located where its velocity vanishes.
struct Extent {
    n: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Events for Extent {
    fn count(&self) -> usize {
        self.n
    }
    fn eval(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&y[self.n..2 * self.n]);
    }
    fn on_event(&mut self, which: usize, _t: f64, y: &mut [f64]) -> EventAction {
        let x = y[which];
        self.lo[which] = self.lo[which].min(x);
        self.hi[which] = self.hi[which].max(x);
        EventAction::Continue
    }
}

/// The averaging estimate for one coordinate: x'' + w0^2 x = h(x, x') with
/// h = -(r(x, x') - k0 x)/m; the cycle's A solves P(A) = integral h(A cos p, -A w0 sin p)
/// sin p dp = 0 (the averaged amplitude equation A' = -P(A) / (2 pi w0)), and its frequency
/// w0 - Q(A) / (2 pi A w0) with Q the same integral against cos p. The root nearest the
/// integrated amplitude is taken; none is `None`.
fn averaging(sys: &NonlinearSystem, m: f64, k0: f64, near: f64) -> Option<(f64, f64)> {
    if k0.is_nan() || m.is_nan() || k0 <= 0.0 || m <= 0.0 {
        return None;
    }
    let w0 = (k0 / m).sqrt();
    let h = |x: f64, v: f64| {
        let mut r = [0.0];
        sys.internal(&[x], &[v], &[], &[], &mut Vec::new(), &mut r);
        -(r[0] - k0 * x) / m
    };
    // The trapezoid rule on a period is spectrally accurate for these smooth integrands.
    const POINTS: usize = 512;
    let integral = |a: f64, weight: fn(f64) -> f64| -> f64 {
        (0..POINTS)
            .map(|i| {
                let p = TAU * i as f64 / POINTS as f64;
                h(a * p.cos(), -a * w0 * p.sin()) * weight(p)
            })
            .sum::<f64>()
            * TAU
            / POINTS as f64
    };
    let p = |a: f64| integral(a, f64::sin);
    let roots = crate::numerics::roots::sign_changes(&p, 1e-6 * near, 4.0 * near, 4000);
    let a = roots
        .into_iter()
        .filter(|a| *a > 1e-6 * near)
        .min_by(|x, y| (x - near).abs().total_cmp(&(y - near).abs()))?;
    let w = w0 - integral(a, f64::cos) / (TAU * a * w0);
    Some((a, TAU / w))
}

fn quantities(r: &LimitCycleResult) -> Quantities {
    let mut q = Quantities::default();
    let dims: Vec<Dim> = r.kinds.iter().map(|k| k.dim()).collect();
    q.push("period", Node::value(r.period, Dim::TIME));
    q.push(
        "amplitude",
        Node::labelled_values(&r.coordinates, &r.amplitude, &dims),
    );
    q.push(
        "stable",
        Node::value(if r.stable { 1.0 } else { 0.0 }, Dim::NONE),
    );
    q.push(
        "floquet",
        Node::list(
            r.multipliers
                .iter()
                .map(|m| Node::value(*m, Dim::NONE))
                .collect(),
        ),
    );
    if let Some((a, t)) = r.averaged {
        q.push(
            "averaged_amplitude",
            Node::labelled_values(&r.coordinates[..1], &[a], &dims[..1]),
        );
        q.push("averaged_period", Node::value(t, Dim::TIME));
    }
    q
}
