//! What a run keeps: the history (capped), the requested times, peaks between steps by Hermite interpolation, element probes (deflections and forces) and the transmitted force.

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

/// A turning point of |x| that exceeds an earlier one by at most this fraction of it is a
/// repeat of that peak (the same extremum of a periodic motion, equal up to the
/// integration's tolerance and the interpolation between samples, O((w h)^4)), so the peak
/// keeps the earlier time: "when" is the first time the peak is reached. The value is then
/// low by at most this fraction, far below the 4 figures reported.
const PEAK_REPEAT: f64 = 1e-6;

/// Offers a candidate (value, time) to a running peak: it replaces the peak when larger,
/// except that a turning point within `PEAK_REPEAT` of a peak that was itself a turning
/// point is that peak again, and the time stays the first. A NaN or infinite value always
/// replaces it (as infinity), so a run that blows up shows.
fn offer(peak: &mut (f64, f64), settled: &mut bool, (val, t): (f64, f64), turn: bool) {
    if !val.is_finite() {
        *peak = (f64::INFINITY, t);
        *settled = false;
    } else if val > peak.0 && !(*settled && val <= peak.0 * (1.0 + PEAK_REPEAT)) {
        *peak = (val, t);
        *settled = turn;
    }
}

/// (sin, cos) -> (cos, sin).
pub(super) trait SwapPair {
    fn swap_pair(self) -> Self;
}

impl SwapPair for (f64, f64) {
    fn swap_pair(self) -> Self {
        (self.1, self.0)
    }
}

pub(super) fn sparse(v: &[f64]) -> Vec<(usize, f64)> {
    v.iter()
        .enumerate()
        .filter(|(_, x)| **x != 0.0)
        .map(|(i, x)| (i, *x))
        .collect()
}

/// Springs and dampers whose force is followed through the run: F = k (d.x + s y) +
/// c (d.v + s y'), and the force into ground and supports (tension on a grounded `from`
/// end pulls the ground along +, on a grounded `to` end along -).
pub(super) struct Probe {
    pub(super) name: String,
    pub(super) kind: CoordKind,
    pub(super) k: f64,
    pub(super) c: f64,
    /// The deflection's coefficients on the dynamic coordinates, nonzeros only.
    pub(super) d: Vec<(usize, f64)>,
    pub(super) support: Option<(Signal, f64)>,
    /// +1 or -1 when the element is tied to ground or a support, 0 otherwise.
    pub(super) ground_sign: f64,
    /// A nonlinear element's force law (then F = f(d.x + s y, d.v + s y'), k and c unused).
    pub(super) law: Option<crate::numerics::force_law::Law>,
}

/// The probes of every spring, damper and beam-spring point of the model: one description
/// of each element's output for every route. `on_coords` maps a link's deflection, and
/// `row_on_coords` a beam spring's load row on the reduced coordinates (`nred` of them), onto
/// the coordinates the route integrates (the dense route's kept ones, the sparse route's
/// all), nonzeros only.
pub(super) fn element_probes(
    a: &crate::assembly::Assembled,
    nred: usize,
    on_coords: impl Fn(&crate::model::Lin<crate::assembly::Dof>) -> Vec<(usize, f64)>,
    row_on_coords: impl Fn(&[f64]) -> Vec<(usize, f64)>,
) -> Vec<Probe> {
    let support_names: Vec<&str> = a.supports.iter().map(|s| s.name.as_str()).collect();
    let grounded = |port: &str| port == "ground" || support_names.contains(&port);
    // Tension on a grounded `from` end pulls the ground along +, on a grounded `to` end -.
    let ground_sign = |from: &str, to: &str| {
        if grounded(from) {
            1.0
        } else if grounded(to) {
            -1.0
        } else {
            0.0
        }
    };
    let mut probes = Vec::new();
    // A nonlinear model's tangents (listed after its own springs and dampers for the
    // linear analyses) are no elements of the time run: its laws are probed instead.
    let (own_springs, own_dampers) = match &a.linearization {
        Some(Ok(l)) => (l.springs_from, l.dampers_from),
        _ => (a.springs.len(), a.dampers.len()),
    };
    for (links, spring) in [
        (&a.springs[..own_springs], true),
        (&a.dampers[..own_dampers], false),
    ] {
        for l in links.iter() {
            probes.push(Probe {
                name: l.element.clone(),
                kind: l.kind,
                k: if spring { l.value } else { 0.0 },
                c: if spring { 0.0 } else { l.value },
                d: on_coords(&l.delta),
                support: a.support_share(&l.delta),
                ground_sign: ground_sign(&l.from, &l.to),
                law: None,
            });
        }
    }
    for l in &a.laws {
        probes.push(Probe {
            name: l.element.clone(),
            kind: l.kind,
            k: 0.0,
            c: 0.0,
            d: on_coords(&l.delta),
            support: a.support_share(&l.delta),
            ground_sign: ground_sign(&l.from, &l.to),
            law: Some(l.law.clone()),
        });
    }
    // A beam_spring's load at each point, (K_e u)_i: a probe of unit stiffness along
    // sum_j K_ij a_j, carried by the beam's supports into the ground.
    for b in &a.beam_springs {
        for ((text, _), row) in b.points.iter().zip(b.load_rows(nred)) {
            probes.push(Probe {
                name: format!("{}.{text}", b.element),
                kind: CoordKind::Translation,
                k: 1.0,
                c: 0.0,
                d: row_on_coords(&row),
                support: None,
                ground_sign: 1.0,
                law: None,
            });
        }
    }
    probes
}

/// Collects peaks, requested samples, the decimated history and the trace.
pub(super) struct Recorder {
    pub(super) peak: Vec<f64>,
    pub(super) peak_time: Vec<f64>,
    /// Whether each peak was found at a turning point (a completed local maximum of |x|).
    peak_settled: Vec<bool>,
    pub(super) samples: Vec<Sample>,
    pub(super) wanted: Vec<f64>,
    pub(super) history: Vec<(f64, Vec<f64>, Vec<f64>)>,
    pub(super) every: usize,
    pub(super) count: usize,
    pub(super) trace: Option<Vec<Sample>>,
    /// The next requested sample time not yet reached (`wanted` is sorted).
    pub(super) next_wanted: usize,
    /// The last recorded step: its time and state (the run's final state once done).
    pub(super) prev_t: Option<f64>,
    /// The last recorded (x, v) per coordinate, interleaved: copied element by element, which
    /// for a small model beats a library copy call per array and step.
    pub(super) prev_xv: Vec<(f64, f64)>,
    /// The state just before a jump at the next recorded time (x(t-), v(t-)): the step that
    /// ends there is interpolated to its left limit, not across the jump.
    pub(super) left: Option<(Vec<f64>, Vec<f64>)>,
    pub(super) probes: Vec<Probe>,
    /// Scratch for the force laws of probes.
    pub(super) law_stack: Vec<crate::numerics::force_law::Dual>,
    /// The probes laid out flat for the per-step loop, built at the first record.
    pub(super) flat: Option<FlatProbes>,
    pub(super) force_peak: Vec<(f64, f64)>,
    /// Whether each force peak, and the transmitted force's, was found at a turning point.
    force_settled: Vec<bool>,
    transmitted_settled: bool,
    pub(super) transmitted_peak: (f64, f64),
    /// Last step's (F, dF/dt) per probe, valid once `prev_t` is set.
    pub(super) prev_forces: Vec<(f64, f64)>,
    pub(super) prev_transmitted: (f64, f64),
    /// The caller's progress bar for long runs, ticked every 4,096 steps so a short step
    /// costs nothing for it; none for a self-check's repeat or a test.
    pub(super) progress: Option<Box<dyn crate::progress::Bar>>,
}

/// The probes' deflections as one compressed row set (coefficients of probe j at
/// `start[j]..start[j + 1]`) beside their k, c and ground signs: the per-step loop reads
/// contiguous arrays only.
pub(super) struct FlatProbes {
    pub(super) start: Vec<usize>,
    pub(super) idx: Vec<usize>,
    pub(super) val: Vec<f64>,
    pub(super) k: Vec<f64>,
    pub(super) c: Vec<f64>,
    pub(super) ground: Vec<f64>,
    /// Probes whose deflection includes a support's motion (evaluated apart).
    pub(super) with_support: Vec<usize>,
    /// When every deflection has at most two terms (springs and dampers between two
    /// coordinates or to ground, the usual case), the terms in fixed pairs (a missing one
    /// has coefficient 0): the force loop then has no inner loop and no branch.
    pub(super) pairs: Option<Vec<([usize; 2], [f64; 2])>>,
    /// This step's (F, dF/dt) per probe.
    pub(super) now: Vec<(f64, f64)>,
    /// No probe has a damping coefficient: the accelerations are not needed.
    pub(super) springs_only: bool,
}

impl FlatProbes {
    pub(super) fn of(probes: &[Probe]) -> FlatProbes {
        let mut f = FlatProbes {
            start: vec![0],
            idx: Vec::new(),
            val: Vec::new(),
            k: Vec::new(),
            c: Vec::new(),
            ground: Vec::new(),
            with_support: Vec::new(),
            pairs: None,
            now: vec![(0.0, 0.0); probes.len()],
            springs_only: probes.iter().all(|p| p.c == 0.0),
        };
        if probes
            .iter()
            .all(|p| p.d.len() <= 2 && p.support.is_none() && p.law.is_none())
        {
            f.pairs = Some(
                probes
                    .iter()
                    .map(|p| match p.d.as_slice() {
                        [(i, a), (j, b)] => ([*i, *j], [*a, *b]),
                        [(i, a)] => ([*i, *i], [*a, 0.0]),
                        _ => ([0, 0], [0.0, 0.0]),
                    })
                    .collect(),
            );
        }
        for (j, p) in probes.iter().enumerate() {
            for &(i, v) in &p.d {
                f.idx.push(i);
                f.val.push(v);
            }
            f.start.push(f.idx.len());
            f.k.push(p.k);
            f.c.push(p.c);
            f.ground.push(p.ground_sign);
            if p.support.is_some() {
                f.with_support.push(j);
            }
        }
        f
    }
}

impl Recorder {
    pub(super) fn new(n: usize, grid: &[f64], wanted: &[f64], trace: bool) -> Recorder {
        Recorder {
            peak: vec![0.0; n],
            peak_time: vec![0.0; n],
            peak_settled: vec![false; n],
            samples: Vec::new(),
            wanted: {
                let mut w = wanted.to_vec();
                w.sort_by(|a, b| a.total_cmp(b));
                w
            },
            history: Vec::new(),
            // Up to 4,000 history points, fewer on a large model so the history stays
            // within ~2 million numbers (16 MB): enough for any plot.
            every: (grid.len() / (2_000_000 / (2 * n).max(1)).clamp(100, 4000)).max(1),
            count: 0,
            trace: if trace { Some(Vec::new()) } else { None },
            next_wanted: 0,
            prev_t: None,
            prev_xv: Vec::new(),
            left: None,
            probes: Vec::new(),
            law_stack: Vec::new(),
            flat: None,
            force_peak: Vec::new(),
            force_settled: Vec::new(),
            transmitted_settled: false,
            transmitted_peak: (0.0, 0.0),
            prev_forces: Vec::new(),
            prev_transmitted: (0.0, 0.0),
            progress: None,
        }
    }

    /// The state just before a jump at the time about to be recorded.
    pub(super) fn before_jump(&mut self, x: &[f64], v: &[f64]) {
        self.left = Some((x.to_vec(), v.to_vec()));
    }

    pub(super) fn record(&mut self, t: f64, x: &[f64], v: &[f64], acc: &[f64]) {
        // A peak between two steps: where the velocity changes sign, the cubic Hermite
        // interpolant of (x, v) at both ends locates it to O(h^4).
        // One pass over the coordinates: the turning point between the steps, this step's
        // |x|, and the state kept for the next step.
        let first = self.prev_t.is_none();
        let t_prev = self.prev_t.replace(t);
        self.prev_xv.resize(x.len(), (0.0, 0.0));
        let t0 = t_prev.unwrap_or(t);
        if let Some((xl, vl)) = self.left.take() {
            // The step's end before the jump: its turning point and its end value.
            for (i, p) in self.prev_xv.iter().enumerate() {
                let (x0, v0) = *p;
                let (x1, v1) = (xl[i], vl[i]);
                let mut best = (self.peak[i], self.peak_time[i]);
                let settled = &mut self.peak_settled[i];
                if !first && v0 * v1 < 0.0 {
                    if let Some((tp, val)) = hermite_peak(t0, x0, v0, t, x1, v1) {
                        offer(&mut best, settled, (val, tp), true);
                    }
                }
                offer(&mut best, settled, (x1.abs(), t), false);
                (self.peak[i], self.peak_time[i]) = best;
            }
            // After the jump the state starts afresh at t: no interval to interpolate.
            for (p, (&xi, &vi)) in self.prev_xv.iter_mut().zip(x.iter().zip(v)) {
                *p = (xi, vi);
            }
        }
        for ((p, (&xi, &vi)), ((peak, peak_t), settled)) in
            self.prev_xv.iter_mut().zip(x.iter().zip(v)).zip(
                self.peak
                    .iter_mut()
                    .zip(self.peak_time.iter_mut())
                    .zip(self.peak_settled.iter_mut()),
            )
        {
            let (x0, v0) = *p;
            let mut best = (*peak, *peak_t);
            // The sign test first: most steps have no turning point to locate.
            if !first && v0 * vi < 0.0 {
                if let Some(turn) = hermite_peak(t0, x0, v0, t, xi, vi) {
                    offer(&mut best, settled, (turn.1, turn.0), true);
                }
            }
            offer(&mut best, settled, (xi.abs(), t), false);
            (*peak, *peak_t) = best;
            *p = (xi, vi);
        }
        if !self.probes.is_empty() && self.flat.is_none() {
            self.flat = Some(FlatProbes::of(&self.probes));
            self.prev_forces = vec![(0.0, 0.0); self.probes.len()];
        }
        if let Some(fp) = &mut self.flat {
            let a = acc;
            // Pass 1, every probe's (F, dF/dt) into `now`; pass 2, their peaks.
            match &fp.pairs {
                // Springs alone (no damper probe) need no accelerations.
                Some(pairs) if fp.springs_only => {
                    for ((o, (i, p)), k) in fp.now.iter_mut().zip(pairs).zip(&fp.k) {
                        let dx = p[0] * x[i[0]] + p[1] * x[i[1]];
                        let dv = p[0] * v[i[0]] + p[1] * v[i[1]];
                        *o = (k * dx, k * dv);
                    }
                }
                Some(pairs) => {
                    for (((o, (i, p)), k), c) in fp.now.iter_mut().zip(pairs).zip(&fp.k).zip(&fp.c)
                    {
                        let dx = p[0] * x[i[0]] + p[1] * x[i[1]];
                        let dv = p[0] * v[i[0]] + p[1] * v[i[1]];
                        let da = p[0] * a[i[0]] + p[1] * a[i[1]];
                        *o = (k * dx + c * dv, k * dv + c * da);
                    }
                }
                // The general form: any number of terms, supports' motion included.
                None => {
                    let mut s = 0; // index into the support probes
                    for j in 0..fp.k.len() {
                        let (mut dx, mut dv, mut da) = (0.0, 0.0, 0.0);
                        for q in fp.start[j]..fp.start[j + 1] {
                            let (i, p) = (fp.idx[q], fp.val[q]);
                            dx += p * x[i];
                            dv += p * v[i];
                            da += p * a[i];
                        }
                        if fp.with_support.get(s) == Some(&j) {
                            s += 1;
                            if let Some((sig, sc)) = &self.probes[j].support {
                                dx += sc * sig.at(t);
                                dv += sc * sig.derivative_at(t);
                                da += sc * sig.derivative_of_order(2, t);
                            }
                        }
                        if let Some(law) = &self.probes[j].law {
                            // dF/dt = f_delta delta' + f_rate delta''.
                            let f = law.eval(dx, dv, &mut self.law_stack);
                            fp.now[j] = (f.v, f.dd * dv + f.dr * da);
                            continue;
                        }
                        let (k, c) = (fp.k[j], fp.c[j]);
                        fp.now[j] = (k * dx + c * dv, k * dv + c * da);
                    }
                }
            }
            let mut transmitted = (0.0, 0.0);
            self.force_settled.resize(fp.now.len(), false);
            for ((&(f, df), &(f0, df0)), ((fpeak, settled), g)) in
                fp.now.iter().zip(&self.prev_forces).zip(
                    self.force_peak
                        .iter_mut()
                        .zip(self.force_settled.iter_mut())
                        .zip(&fp.ground),
                )
            {
                if df0 * df < 0.0 {
                    if let Some((tp, val)) =
                        t_prev.and_then(|t0| hermite_peak(t0, f0, df0, t, f, df))
                    {
                        offer(fpeak, settled, (val, tp), true);
                    }
                }
                offer(fpeak, settled, (f.abs(), t), false);
                transmitted.0 += g * f;
                transmitted.1 += g * df;
            }
            std::mem::swap(&mut self.prev_forces, &mut fp.now);
            if let Some(t0) = t_prev.filter(|_| !first) {
                let (f0, df0) = self.prev_transmitted;
                if let Some((tp, val)) = hermite_peak(t0, f0, df0, t, transmitted.0, transmitted.1)
                {
                    offer(
                        &mut self.transmitted_peak,
                        &mut self.transmitted_settled,
                        (val, tp),
                        true,
                    );
                }
            }
            offer(
                &mut self.transmitted_peak,
                &mut self.transmitted_settled,
                (transmitted.0.abs(), t),
                false,
            );
            self.prev_transmitted = transmitted;
        }
        // Steps come in increasing time, so one cursor walks the sorted requests.
        let tol = 1e-9 * t.abs().max(1e-12);
        let mut want = false;
        while let Some(&w) = self.wanted.get(self.next_wanted) {
            if w < t - tol {
                self.next_wanted += 1;
            } else {
                want = (w - t).abs() <= tol;
                break;
            }
        }
        if want {
            self.samples.push(Sample {
                t,
                x: x.to_vec(),
                v: v.to_vec(),
                a: acc.to_vec(),
            });
        }
        if self.count.is_multiple_of(self.every) {
            self.history.push((t, x.to_vec(), v.to_vec()));
        }
        if let Some(tr) = &mut self.trace {
            if tr.len() < 20_000 {
                tr.push(Sample {
                    t,
                    x: x.to_vec(),
                    v: v.to_vec(),
                    a: acc.to_vec(),
                });
            }
        }
        self.count += 1;
        if self.count.is_multiple_of(4096) {
            if let Some(p) = &mut self.progress {
                p.tick(self.count);
            }
        }
    }

    /// Whether `record` at t keeps a sample (a requested time): without a damper probe or a
    /// trace, the only step that reads the accelerations.
    pub(super) fn wants_sample(&self, t: f64) -> bool {
        let tol = 1e-9 * t.abs().max(1e-12);
        self.wanted[self.next_wanted.min(self.wanted.len())..]
            .iter()
            .find(|w| **w >= t - tol)
            .is_some_and(|w| (w - t).abs() <= tol)
    }

    /// The state at the last recorded step.
    pub(super) fn last(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.prev_t.map(|_| self.prev_xv.iter().copied().unzip())
    }
}
