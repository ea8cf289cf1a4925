//! `transient { method = newmark }` on the sparse route: above `DENSE_LIMIT`, or with
//! `solver = sparse`, from the assembled triplets (no dense `Dynamic`: the driver builds
//! none for it). K, C and M share one compressed-column pattern (`numerics::sparse_system`);
//! each step length's K_eff = K + gamma/(beta h) C + 1/(beta h^2) M is factored once by
//! sparse LDL^T, each step is two sparse products (fused in one pass) and one solve, with
//! no allocation. Average acceleration (gamma = 1/2, beta = 1/4), and every convention of
//! the dense/banded Newmark route (`super::newmark`): loads one-sided at step ends, only a
//! breakpoint can make a step's start load differ from the last step's end, sinusoids by
//! the rotation recurrence, jumps as state jumps, the recorder and its history cap, and the
//! self-check at half the step.
//!
//! The route takes models with inertia on every coordinate, without friction, modal
//! damping or a hysteretic `loss` (each needs the dense system: its condensation or
//! first-order states, the friction contacts' constraint solves, every mode); anything else
//! is `vib::transient::sparse`, naming the route that takes it.

use super::*;
use crate::analysis::sparse_routes::{dense_help, forced};
use crate::numerics::sparse_system::{Ldlt, SymSystem};

/// The matrices' places in the `SymSystem`.
const K: usize = 0;
const C: usize = 1;
const M: usize = 2;

fn refused(ctx: &Context, def: &AnalysisDef, message: String) -> AnalysisError {
    AnalysisError::SparseTransient {
        span: def.span,
        message,
        help: dense_help(ctx.assembled, def),
    }
}

/// What keeps the model off the sparse Newmark route, if anything.
fn blocker(ctx: &Context, method: Method) -> Option<String> {
    let a = ctx.assembled;
    if method != Method::Newmark {
        return Some(format!(
            "the sparse route integrates by `method = newmark` only (`{}` needs the dense or \
             banded state matrices); add `method = newmark`",
            method.word()
        ));
    }
    if !a.frictions.is_empty() {
        return Some(
            "Coulomb friction is integrated with its contacts' constraint forces on the dense \
             system"
                .into(),
        );
    }
    if a.modal_damping.is_some() {
        return Some(
            "modal damping `damping { zeta }` is built from every mode of the dense system; \
             dampers or Rayleigh damping `damping { alpha, beta }` are sparse"
                .into(),
        );
    }
    if !a.k_loss.is_zero() {
        return Some(
            "a hysteretic `loss` becomes viscous damping at the first natural frequency, \
             found from the dense system's modes"
                .into(),
        );
    }
    if let Some(i) = a.m.first_null_diagonal() {
        return Some(format!(
            "`{}` carries no inertia: Newmark needs inertia on every coordinate (the dense \
             route condenses massless coordinates, or keeps damper-held ones as first-order \
             states for `method = exact`)",
            a.dofs[i].name
        ));
    }
    None
}

/// A sparse reduced combination's nonzeros, sorted by coordinate (what `project_lin` gives
/// when nothing is condensed).
fn lin_terms(l: &crate::model::Lin<crate::assembly::Dof>) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = l
        .terms
        .iter()
        .filter(|(_, k)| *k != 0.0)
        .map(|(d, k)| (d.index(), *k))
        .collect();
    out.sort_by_key(|(i, _)| *i);
    out
}

pub(super) fn run(
    ctx: &Context,
    def: &AnalysisDef,
) -> Result<(TransientResult, Quantities), AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    let Prelude {
        until,
        until_span,
        method,
        hold,
        trace,
        check,
        times,
        input_breaks,
    } = prelude(ctx, def)?;
    if let Some(why) = blocker(ctx, method) {
        let what = if forced(def) {
            "`solver = sparse`".to_string()
        } else {
            format!(
                "this model of {n} coordinates (more than the dense limit {})",
                crate::limits::DENSE_LIMIT
            )
        };
        return Err(refused(
            ctx,
            def,
            format!("{what} cannot be integrated on the sparse route: {why}"),
        ));
    }
    let sys = SymSystem::new(n, &[&a.k.entries, &a.c.entries, &a.m.entries])
        .map_err(|e| refused(ctx, def, e.to_string()))?;
    let mut notes = Vec::new();

    // The step; without `step`, from the highest natural frequency. A lumped narrow-band
    // model gets it as the dense route does (bisection on the inertia of the banded
    // K - sigma M, the same numbers, so the same step); another lumped one by the same
    // bisection on the inertia of the sparse LDL^T (the dense route's eigenvalue, to
    // round-off).
    let step_option = options::quantity(def, "step", Dim::TIME, "a time", None)?;
    let mdiag = sys.diagonal(sys.values(M));
    let lumped = sys.is_diagonal(sys.values(M));
    let wmax = match step_option {
        Some(_) => 0.0,
        None if !lumped => {
            return Err(refused(
                ctx,
                def,
                "without `step` the sparse route needs a lumped (diagonal) mass matrix to \
                 bound the highest natural frequency; give `step`"
                    .into(),
            ))
        }
        None => {
            let kc =
                a.k.bandwidth()
                    .max(a.c.bandwidth())
                    .max(a.k_loss.bandwidth());
            let band = (n > 40 && 4 * kc < n)
                .then(|| crate::numerics::banded::Band::from_triplets(n, kc, &a.k.entries))
                .flatten();
            match band {
                Some(b) => b.largest_eigenvalue(&mdiag).max(0.0).sqrt(),
                None => largest_by_inertia(&sys, &mdiag).max(0.0).sqrt(),
            }
        }
    };

    // Inputs: F(t) = D u(t) on the reduced coordinates (nothing is condensed here).
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut signals = Vec::new();
    let mut impulses = Vec::new();
    let mut breakpoints = Vec::new();
    let mut names = Vec::new();
    let mut input_names: Vec<String> = Vec::new();
    let (load_breaks, support_breaks) = input_breaks.split_at(a.loads.len());
    for (l, bps) in a.loads.iter().zip(load_breaks) {
        let dir = l.on.dense(n);
        for (t, mag) in l.signal.signal.impulses() {
            impulses.push((t, dir.iter().map(|d| d * mag).collect::<Vec<f64>>()));
        }
        breakpoints.extend_from_slice(bps);
        cols.push(dir);
        signals.push((l.signal.signal.clone(), false));
        input_names.push(l.element.clone());
        names.push(l.element.clone());
    }
    let mut support_jump_cols = Vec::new();
    for (s, bps) in a.supports.iter().zip(support_breaks) {
        cols.push(s.columns.k.clone());
        signals.push((s.signal.signal.clone(), false));
        input_names.push(s.name.clone());
        if s.columns.c.iter().any(|x| *x != 0.0) {
            cols.push(s.columns.c.clone());
            signals.push((s.signal.signal.clone(), true));
            input_names.push(format!("{}'", s.name));
        }
        if s.columns.m.iter().any(|x| *x != 0.0) {
            cols.push(s.columns.m.clone());
            input_names.push(format!("{}''", s.name));
            signals.push((
                Signal::Derivative {
                    order: 2,
                    signal: Box::new(s.signal.signal.clone()),
                },
                false,
            ));
        }
        if s.columns.c.iter().chain(&s.columns.m).any(|x| *x != 0.0) {
            let mut at = bps.clone();
            at.push(0.0);
            support_jump_cols.push((&s.signal.signal, &s.columns.c, &s.columns.m, at));
        }
        breakpoints.extend(bps);
        names.push(s.name.clone());
    }
    let nu = cols.len();
    let d = Mat::<f64>::from_fn(n, nu, |i, j| cols[j][i]);
    let d_cols = cols.iter().map(|c| sparse(c)).collect();
    drop(cols);
    let mut inputs = Inputs {
        d,
        d_cols,
        signals,
        jumps: Vec::new(),
        breakpoints,
        names,
    };
    let mut x0 = vec![0.0; n];
    let mut v0 = vec![0.0; n];
    for (dof, x, v) in &a.initial {
        x0[dof.index()] = *x;
        v0[dof.index()] = *v;
    }
    let (step, step_reason) = choose_step(step_option, wmax, &inputs, &input_names, until)?;
    let max_steps = crate::limits::active().max_steps;
    if until / step > max_steps as f64 {
        return Err(AnalysisError::Option {
            span: until_span,
            message: format!(
                "{} steps is more than {max_steps}",
                format_sig(until / step, 3)
            ),
            label: "too long for the step".into(),
            help: Some("shorten `until` or give a longer `step`".into()),
        });
    }
    let grid = time_grid(step, until, &inputs.breakpoints, &times);

    // M's factor, for the accelerations and the jumps.
    let mut m_factor = sys
        .ldlt(sys.values(M))
        .map_err(|e| refused(ctx, def, format!("the mass matrix cannot be factored: {e}")))?;
    if m_factor.negative > 0 {
        return Err(refused(
            ctx,
            def,
            "the mass matrix is not positive definite".into(),
        ));
    }
    // The state's jumps (see `jumps::JumpTerms`): M Dx = M_s Dy, M Dv = I - C Dx.
    {
        let eps = 1e-12 * until;
        let side = 1e-9 * step;
        let mut terms = JumpTerms { terms: Vec::new() };
        for (t, f) in &impulses {
            terms.add(*t, eps, f, &vec![0.0; n]);
        }
        for (sig, c_col, m_col, at) in &support_jump_cols {
            for &tb in at {
                if !(0.0..=until).contains(&tb) {
                    continue;
                }
                let dy = sig.at(tb + side) - sig.at(tb - side);
                let dv = sig.derivative_at(tb + side) - sig.derivative_at(tb - side);
                if dy == 0.0 && dv == 0.0 {
                    continue;
                }
                let imp: Vec<f64> = c_col
                    .iter()
                    .zip(m_col.iter())
                    .map(|(c, m)| c * dy + m * dv)
                    .collect();
                let kick: Vec<f64> = m_col.iter().map(|m| m * dy).collect();
                terms.add(tb, eps, &imp, &kick);
            }
        }
        let mut jumps = Vec::with_capacity(terms.terms.len());
        let mut cdx = vec![0.0; n];
        for (t, imp, kick) in terms.terms {
            let mut dx = kick;
            m_factor.solve(&mut dx);
            sys.mul(C, &dx, &mut cdx);
            let mut dv: Vec<f64> = imp.iter().zip(&cdx).map(|(i, c)| i - c).collect();
            m_factor.solve(&mut dv);
            if dx.iter().chain(&dv).any(|x| !x.is_finite()) {
                return Err(AnalysisError::Failed {
                    span: def.span,
                    message: "a jump of the inputs could not be resolved".into(),
                });
            }
            jumps.push(Jump { t, dx, dv });
        }
        jumps.sort_by(|a, b| a.t.total_cmp(&b.t));
        inputs.jumps = jumps;
    }

    let (coordinates, kinds): (Vec<String>, Vec<CoordKind>) =
        a.dofs.iter().map(|d| (d.name.clone(), d.kind)).unzip();
    let mut rec = Recorder::new(n, &grid, &times, trace);
    rec.probes = element_probes(a, n, lin_terms, sparse);
    rec.force_peak = vec![(0.0, 0.0); rec.probes.len()];

    let mut untrusted = Vec::new();
    let mut self_check = None;
    let mut nnz_l = 0;
    let mut integrate = |grid: &[f64], rec: &mut Recorder| -> Result<(), AnalysisError> {
        newmark_sparse(
            &sys,
            &mut m_factor,
            &inputs,
            grid,
            &x0,
            &v0,
            rec,
            &mut nnz_l,
        )
        .map_err(|message| AnalysisError::Failed {
            span: def.span,
            message,
        })
    };
    integrate(&grid, &mut rec)?;
    // The self-check: the same run at half the step, on the same breakpoints and times.
    if check {
        let half = 0.5 * step;
        let grid2 = time_grid(half, until, &inputs.breakpoints, &times);
        if grid2.len() <= 2 * crate::limits::active().max_steps {
            let mut rec2 = Recorder::new(n, &grid2, &times, false);
            integrate(&grid2, &mut rec2)?;
            let diff = step_difference(&rec, &rec2, &kinds);
            let (verdict, why) = half_step_verdict(half, diff, method.word());
            self_check = Some(verdict);
            untrusted.extend(why);
        }
    } else {
        notes
            .push("self-check skipped (`check = false`): the step's error is not estimated".into());
    }
    notes.push(format!(
        "newmark, sparse: K + 2/h C + 4/h^2 M factored once per step length by sparse LDL^T \
         under AMD ({n} coordinates, {} stored entries, {} in L)",
        sys.nnz(),
        nnz_l
    ));
    if rec.peak.iter().any(|p| !p.is_finite()) {
        untrusted.push(format!(
            "the {} integration diverged: the step is too long for this method",
            method.word()
        ));
    }
    // Energy balance of an undamped, unforced run: 1/2 (v^T M v + x^T K x).
    let damped = !sys.is_zero(C);
    let energy = |x: &[f64], v: &[f64]| -> f64 {
        let (mut mv, mut kx) = (vec![0.0; n], vec![0.0; n]);
        sys.mul(M, v, &mut mv);
        sys.mul(K, x, &mut kx);
        0.5 * (v.iter().zip(&mv).map(|(a, b)| a * b).sum::<f64>()
            + x.iter().zip(&kx).map(|(a, b)| a * b).sum::<f64>())
    };
    let energy_drift = if !damped && inputs.signals.is_empty() && rec.last().is_some() {
        let e0 = energy(&x0, &v0);
        rec.last().map(|(x, v)| {
            if e0 > 0.0 {
                (energy(&x, &v) - e0) / e0
            } else {
                0.0
            }
        })
    } else {
        None
    };
    if let Some(d) = energy_drift {
        if d.is_nan() || d.abs() > CHECK_TOL {
            untrusted.push(format!(
                "the energy of this undamped, unforced run drifts by {} of its initial value: the step is too long for {}",
                if d.is_finite() { format!("{d:.2e}") } else { "an unbounded amount".into() },
                method.word()
            ));
        }
    }
    // One coordinate: the closed forms the dense route gives (the scalars are M, C, K).
    let (dk, dc) = (sys.diagonal(sys.values(K)), sys.diagonal(sys.values(C)));
    let free = (n == 1 && inputs.signals.is_empty())
        .then(|| free_response(mdiag[0], dc[0], dk[0], x0[0], v0[0], kinds[0].dim()));
    let closed_form = if n == 1
        && x0[0] == 0.0
        && v0[0] == 0.0
        && inputs.signals.len() == 1
        && a.supports.is_empty()
    {
        duhamel_peak(
            mdiag[0],
            dc[0],
            dk[0],
            &inputs.signals[0].0,
            inputs.d[(0, 0)],
        )
    } else {
        None
    };
    let force_peaks = rec
        .probes
        .iter()
        .zip(&rec.force_peak)
        .map(|(p, (f, t))| (p.name.clone(), p.kind, *f, *t))
        .collect();
    let transmitted_peak = rec
        .probes
        .iter()
        .any(|p| p.ground_sign != 0.0)
        .then_some(rec.transmitted_peak);
    let r = TransientResult {
        closed_form,
        force_peaks,
        transmitted_peak,
        coordinates,
        kinds,
        method,
        hold,
        step,
        until,
        steps: grid.len() - 1,
        peak: std::mem::take(&mut rec.peak),
        peak_time: std::mem::take(&mut rec.peak_time),
        samples: std::mem::take(&mut rec.samples),
        history: std::mem::take(&mut rec.history),
        trace: rec.trace.take(),
        free,
        friction_decay: None,
        inputs: inputs.names.clone(),
        notes,
        energy_drift,
        untrusted,
        step_reason,
        self_check,
    };
    let q = quantities(&r);
    Ok((r, q))
}

/// The largest eigenvalue of K x = lambda M x (M = diag(d), positive) by bisection on the
/// inertia of the sparse LDL^T of K - sigma M (Sylvester; Parlett, The Symmetric Eigenvalue
/// Problem, sec. 3.3) between Gershgorin's bounds, to 1e-15 of its size, as
/// `Band::largest_eigenvalue` does on a band. A shift whose LDL^T without pivoting meets a
/// zero pivot is moved by 1e-13 of the bracket.
fn largest_by_inertia(sys: &SymSystem, d: &[f64]) -> f64 {
    let n = sys.n;
    let bound = sys.gershgorin(sys.values(K), d);
    let (mut lo, mut hi) = (-bound, bound * (1.0 + 1e-12) + f64::MIN_POSITIVE);
    for _ in 0..200 {
        if hi - lo <= 1e-15 * hi.abs().max(lo.abs()) {
            break;
        }
        let mut mid = 0.5 * (lo + hi);
        let mut below = None;
        for _ in 0..4 {
            match sys.ldlt(&sys.combine(&[1.0, 0.0, -mid])) {
                Ok(f) => {
                    below = Some(f.negative);
                    break;
                }
                Err(_) => mid += 1e-13 * (hi - lo),
            }
        }
        match below {
            Some(b) if b == n => hi = mid,
            Some(_) => lo = mid,
            // No factorization near mid: the bracket's upper end stands (a safe step).
            None => break,
        }
    }
    hi
}

/// Newmark's average acceleration on the sparse system, step for step the recurrence of
/// `super::newmark` (Newmark 1959; Chopra, Dynamics of Structures, table 5.4.2):
/// K_eff x1 = f1 + M (c1 x + c2 v + c3 a) + C (d1 x + d2 v + d3 a), then a1 and v1.
#[allow(clippy::too_many_arguments)]
fn newmark_sparse(
    sys: &SymSystem,
    m_factor: &mut Ldlt<'_>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
    nnz_l: &mut usize,
) -> Result<(), String> {
    let n = x0.len();
    let nu = inputs.signals.len();
    let (gamma, beta) = (0.5, 0.25);
    let (kv, cv_vals, mv_vals) = (sys.values(K), sys.values(C), sys.values(M));
    // a = M^-1 (f - C v - K x): at the start, after a jump or a load's jump only.
    let mut accel_now = |f: &[f64], x: &[f64], v: &[f64]| -> Vec<f64> {
        let (mut cv, mut kx) = (vec![0.0; n], vec![0.0; n]);
        sys.mul_values(cv_vals, v, &mut cv);
        sys.mul_values(kv, x, &mut kx);
        let mut r: Vec<f64> = (0..n).map(|i| f[i] - cv[i] - kx[i]).collect();
        m_factor.solve(&mut r);
        r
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
    // Per step length: K_eff's factor.
    let mut cache: Vec<(f64, Ldlt<'_>)> = Vec::new();
    let mut t1v = vec![0.0; n];
    let mut t2v = vec![0.0; n];
    let mut r = vec![0.0; n];
    let mut u = vec![0.0; nu];
    let mut fa = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    let mut breaks = Breaks::new(inputs);
    let mut sines = SineCursor::new(inputs);
    let mut carried = false;
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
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
                let khat = sys.combine(&[1.0, wc, wm]);
                let f = sys
                    .ldlt(&khat)
                    .map_err(|e| format!("K + 2/h C + 4/h^2 M cannot be factored: {e}"))?;
                cache.push((h, f));
                cache.len() - 1
            }
        };
        let at_break = breaks.is_break(t1, 1e-9 * h);
        sines.force_into(
            inputs,
            if at_break { t1 - 1e-9 * h } else { t1 },
            &mut u,
            &mut f1,
        );
        let (c1, c2, c3) = (1.0 / (beta * h * h), 1.0 / (beta * h), 0.5 / beta - 1.0);
        let (d1, d2, d3) = (
            gamma / (beta * h),
            gamma / beta - 1.0,
            h * (gamma / (2.0 * beta) - 1.0),
        );
        for ((t1, t2), ((xi, vi), ai)) in t1v
            .iter_mut()
            .zip(t2v.iter_mut())
            .zip(x.iter().zip(v.iter()).zip(a.iter()))
        {
            *t1 = c1 * xi + c2 * vi + c3 * ai;
            *t2 = d1 * xi + d2 * vi + d3 * ai;
        }
        // r = f1 + M t1 + C t2 in one pass over the pattern.
        sys.mul2_add(&f1, (mv_vals, &t1v), (cv_vals, &t2v), &mut r);
        cache[idx].1.solve(&mut r);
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
    *nnz_l = cache.first().map_or(0, |(_, f)| f.nnz());
    Ok(())
}
