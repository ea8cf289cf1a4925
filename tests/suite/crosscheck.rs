//! Randomized cross-check of `analysis transient` against an independent solution: the
//! acceptance test of issue 17, "no silent wrong number".
//!
//! **Property.** For every generated model and every method (`exact`, the default, and
//! `newmark`, `rk4`, `euler`), the displacement and velocity of every coordinate at every
//! requested time agree with the reference solution within the method's tolerance, OR vib
//! says the run cannot be trusted: exit code 3 *and* an entry in the analysis' `untrusted`
//! list of the JSON report. A number that is wrong and not flagged fails the test.
//!
//! **Tolerances.** An error is measured relative to the response scale, the largest |x| (for
//! displacements) or |x'| (for velocities) of any coordinate over the whole reference run:
//! a relative error at each sample would blow up at the zero crossings, which every
//! oscillation has.
//! - `exact` with default options: 1e-4 of the scale, and it may NOT be marked untrusted.
//!   The method is an exact discretization (the matrix exponential over each step) of
//!   inputs linear between grid points, with every breakpoint on the grid and sinusoids
//!   carried exactly as oscillator states. What is left is the linear hold of a curved
//!   input between steps: a half-sine pulse held at a hundredth of its duration is off by
//!   at most (pi/100)^2/8 = 1.2e-4 of its amplitude and by (pi/100)^2/12 = 8e-5 on average,
//!   which is what the response sees. A curved input vib cannot yet step finely enough (an
//!   expression in t with its own frequency or decay time) must be stepped finely enough or
//!   found out: 1e-4 is the promise of "exact". A missed jump, a lost impulse, a sampled
//!   sinusoid or a kink between grid points shows at 1e-4 to 1e0 and above, and the
//!   reference is good to about 1e-8 of the scale, so the line is clear of both.
//! - `newmark`, `rk4`, `euler` (default step, or a step the generator picks): 1e-2 of the
//!   scale. They are approximate by design, and the user chose the method; but an answer
//!   more than 1 % of the motion's size off is wrong for any engineering use, so vib must
//!   either be that close or say it is not (an error estimate, a step refinement or a
//!   comparison with the exact solution: the test does not care which).
//!
//! **Reference.** Built here from the generated parameters, sharing no code with vib: M, C,
//! K and the support columns are assembled from the chain directly, and the state
//! (x, P) with P = M x' - c_col y(t) is integrated by an adaptive Dormand-Prince 5(4) at
//! rtol 1e-10 (within 1e-8 of the scale of a run ten times tighter), interval by interval between the inputs' breakpoints (pulse ends, step
//! starts, heaviside jumps, table rows, kinks of abs/min/max), with every input evaluated
//! on the open interval so the integrator never sees a discontinuity. With that state
//! P' = -C x' - K x + F(t) + k_col y(t) and x' = M^-1 (P + c_col y(t)): only y appears,
//! never y', so a displacement step of a support through a damper c gives its impulse
//! c Y exactly (x' jumps by c Y / m) with no special case. `reference_reproduces_closed_forms`
//! checks the reference against closed forms before anything relies on it.
//!
//! **Cases.** Four fixed cases first (known failures of issue 17, with their closed-form
//! answers), then `RANDOM_CASES` random ones from the seed `SEED`: chains of 1-3 masses
//! (0.5-50 kg, springs 1e2-1e5 N/m, dampers for zeta 0-0.3 or none) with one or two inputs
//! among harmonic forces, expressions in t, pulses, steps, ramps, tables and support motion
//! (through a spring and a damper, or a spring only). One run reports every mismatch, with
//! the model text, then fails. `VIB_CROSSCHECK_SEED` and `VIB_CROSSCHECK_CASES` override the
//! seed and the count to explore further; the committed values are the acceptance test.

use serde_json::Value;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const SEED: u64 = 0x1717_c0de_5eed;
/// The random cases cycle through every input kind as their first input: each force kind,
/// each support kind through a spring and a damper, and each through a spring only.
const RANDOM_CASES: usize = FORCE_KINDS + 2 * SUPPORT_KINDS;
/// `exact` with default options, relative to the response scale.
const EXACT_TOL: f64 = 1e-4;
/// `newmark`, `rk4`, `euler`, relative to the response scale.
const CLASSICAL_TOL: f64 = 1e-2;
/// The reference's relative tolerance per step; its global error stays near 1e-9 of the
/// scale (checked against closed forms), five decades under `EXACT_TOL`.
const REF_RTOL: f64 = 1e-10;
/// Requested times keep this far from every breakpoint of the inputs, so a state that
/// jumps there (a support step through a damper) is never asked for at the jump itself,
/// where its left and right values are both "right".
const TIME_CLEARANCE: f64 = 2e-3;

// ---------------------------------------------------------------------------------------
// Pseudo-random numbers: splitmix64, so every case is reproducible from the seed alone.

struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Log-uniform in [a, b]: parameters spanning decades are drawn evenly per decade.
    fn log_uniform(&mut self, a: f64, b: f64) -> f64 {
        (a.ln() + (b.ln() - a.ln()) * self.unit()).exp()
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// Four significant digits, so the model text is readable and the reference uses exactly
/// the number vib reads (Rust prints the shortest text that reads back to the same f64).
fn sig4(x: f64) -> f64 {
    if x == 0.0 {
        return 0.0;
    }
    let e = x.abs().log10().floor() as i32;
    // Scale by an exact power of ten on the side that keeps the rounding exact.
    if e >= 3 {
        let p = 10f64.powi(e - 3);
        (x / p).round() * p
    } else {
        let p = 10f64.powi(3 - e);
        (x * p).round() / p
    }
}

/// A time on a 0.1 ms grid: breakpoints like 0.1234 s, off any step grid vib would pick.
fn time4(t: f64) -> f64 {
    (t * 1e4).round() / 1e4
}

// ---------------------------------------------------------------------------------------
// Inputs: each knows its vib text, its value and its breakpoints.

/// What an input drives: a force (written in N) or the support's displacement (in mm).
#[derive(Clone, Copy, PartialEq, Debug)]
enum Target {
    Force,
    Support,
}

impl Target {
    fn unit(self) -> &'static str {
        match self {
            Target::Force => "N",
            Target::Support => "mm",
        }
    }
    /// The written unit in SI.
    fn si(self) -> f64 {
        match self {
            Target::Force => 1.0,
            Target::Support => 1e-3,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum PulseKind {
    Rectangular,
    Triangular,
    HalfSine,
    DecayingTriangle,
}

impl PulseKind {
    fn word(self) -> &'static str {
        match self {
            PulseKind::Rectangular => "rectangular",
            PulseKind::Triangular => "triangular",
            PulseKind::HalfSine => "half_sine",
            PulseKind::DecayingTriangle => "decaying_triangle",
        }
    }
}

/// An expression in `t`, each of a form the language reference names (section 4.3).
#[derive(Clone, Debug)]
enum Ex {
    /// A U * sin(w rad/s * t)
    Sin { amp: f64, w: f64 },
    /// A U * heaviside(t - at s): a jump vib must find inside an expression.
    Heaviside { amp: f64, at: f64 },
    /// A U * heaviside(t - from s) * heaviside(to s - t): a pulse as a product.
    Window { amp: f64, from: f64, to: f64 },
    /// A U * exp(-t/(tau s)) * sin(w rad/s * t)
    DecayingSin { amp: f64, w: f64, tau: f64 },
    /// A U * abs(sin(w rad/s * t)): kinks at every k pi / w.
    AbsSin { amp: f64, w: f64 },
    /// max(0 U, A U * sin(w rad/s * t)): half-wave rectified, kinks at every k pi / w.
    RectifiedSin { amp: f64, w: f64 },
    /// min(A U, S U/s * t): a ramp that saturates, a kink at A/S.
    Saturated { amp: f64, slope: f64 },
    /// A U * (1 - exp(-t/(tau s)))
    Rise { amp: f64, tau: f64 },
    /// A U * exp(-t/(tau s)): nonzero at t = 0, so forces only.
    Decay { amp: f64, tau: f64 },
    /// A U * heaviside(t - at s) * sin(w rad/s * (t - at s)): a sine switched on at `at`.
    DelayedSin { amp: f64, w: f64, at: f64 },
}

#[derive(Clone, Debug)]
enum Func {
    Harmonic {
        amp: f64,
        freq: f64,
        hz: bool,
        phase_deg: f64,
    },
    Step {
        amp: f64,
        start: f64,
    },
    Ramp {
        slope: f64,
        start: f64,
    },
    Pulse {
        kind: PulseKind,
        amp: f64,
        dur: f64,
        start: f64,
    },
    /// A CSV written next to the model: linear between rows, zero outside.
    Table {
        file: String,
        times: Vec<f64>,
        values: Vec<f64>,
    },
    Expr(Ex),
}

/// Every k pi / w inside (0, until): the zeros of sin(w t), where abs and max have kinks.
fn sine_zeros(w: f64, until: f64) -> Vec<f64> {
    (1..)
        .map(|k| k as f64 * PI / w)
        .take_while(|&t| t < until)
        .collect()
}

impl Func {
    /// The input's kind, for the coverage table.
    fn kind(&self) -> String {
        match self {
            Func::Harmonic { .. } => "harmonic".into(),
            Func::Step { .. } => "step".into(),
            Func::Ramp { .. } => "ramp".into(),
            Func::Pulse { kind, .. } => kind.word().into(),
            Func::Table { .. } => "table".into(),
            Func::Expr(e) => format!(
                "expr:{}",
                match e {
                    Ex::Sin { .. } => "sin",
                    Ex::Heaviside { .. } => "heaviside",
                    Ex::Window { .. } => "window",
                    Ex::DecayingSin { .. } => "exp*sin",
                    Ex::AbsSin { .. } => "abs",
                    Ex::RectifiedSin { .. } => "max",
                    Ex::Saturated { .. } => "min",
                    Ex::Rise { .. } => "1-exp",
                    Ex::Decay { .. } => "exp",
                    Ex::DelayedSin { .. } => "heaviside*sin",
                }
            ),
        }
    }

    fn text(&self, target: Target) -> String {
        let u = target.unit();
        match self {
            Func::Harmonic {
                amp,
                freq,
                hz,
                phase_deg,
            } => {
                let fu = if *hz { "Hz" } else { "rad/s" };
                if *phase_deg == 0.0 {
                    format!("harmonic(amplitude = {amp} {u}, frequency = {freq} {fu})")
                } else {
                    format!(
                        "harmonic(amplitude = {amp} {u}, frequency = {freq} {fu}, phase = {phase_deg} deg)"
                    )
                }
            }
            Func::Step { amp, start } => format!("step(amplitude = {amp} {u}, start = {start} s)"),
            Func::Ramp { slope, start } => {
                format!("ramp(slope = {slope} {u}/s, start = {start} s)")
            }
            Func::Pulse {
                kind,
                amp,
                dur,
                start,
            } => format!(
                "{}(amplitude = {amp} {u}, duration = {dur} s, start = {start} s)",
                kind.word()
            ),
            Func::Table { file, .. } => format!("table(\"{file}\")"),
            Func::Expr(e) => match e {
                Ex::Sin { amp, w } => format!("{amp} {u} * sin({w} rad/s * t)"),
                Ex::Heaviside { amp, at } => format!("{amp} {u} * heaviside(t - {at} s)"),
                Ex::Window { amp, from, to } => {
                    format!("{amp} {u} * heaviside(t - {from} s) * heaviside({to} s - t)")
                }
                Ex::DecayingSin { amp, w, tau } => {
                    format!("{amp} {u} * exp(-t/({tau} s)) * sin({w} rad/s * t)")
                }
                Ex::AbsSin { amp, w } => format!("{amp} {u} * abs(sin({w} rad/s * t))"),
                Ex::RectifiedSin { amp, w } => {
                    format!("max(0 {u}, {amp} {u} * sin({w} rad/s * t))")
                }
                Ex::Saturated { amp, slope } => format!("min({amp} {u}, {slope} {u}/s * t)"),
                Ex::Rise { amp, tau } => format!("{amp} {u} * (1 - exp(-t/({tau} s)))"),
                Ex::Decay { amp, tau } => format!("{amp} {u} * exp(-t/({tau} s))"),
                Ex::DelayedSin { amp, w, at } => {
                    format!("{amp} {u} * heaviside(t - {at} s) * sin({w} rad/s * (t - {at} s))")
                }
            },
        }
    }

    /// The CSV of a table input (units in the header, as the reference requires).
    fn csv(&self, target: Target) -> Option<(String, String)> {
        let Func::Table {
            file,
            times,
            values,
        } = self
        else {
            return None;
        };
        let col = if target == Target::Force { "F" } else { "y" };
        let mut s = format!("t [s], {col} [{}]\n", target.unit());
        for (t, v) in times.iter().zip(values) {
            let _ = writeln!(s, "{t}, {v}");
        }
        Some((file.clone(), s))
    }

    /// The value in the written unit (N or mm), by the language reference's definitions.
    fn value(&self, t: f64) -> f64 {
        let h = |x: f64| if x >= 0.0 { 1.0 } else { 0.0 };
        match self {
            Func::Harmonic {
                amp,
                freq,
                hz,
                phase_deg,
            } => {
                let w = if *hz { 2.0 * PI * freq } else { *freq };
                amp * (w * t + phase_deg * PI / 180.0).sin()
            }
            Func::Step { amp, start } => amp * h(t - start),
            Func::Ramp { slope, start } => slope * (t - start).max(0.0),
            Func::Pulse {
                kind,
                amp,
                dur,
                start,
            } => {
                let u = (t - start) / dur;
                if !(0.0..=1.0).contains(&u) {
                    return 0.0;
                }
                amp * match kind {
                    PulseKind::Rectangular => 1.0,
                    PulseKind::Triangular => 1.0 - (2.0 * u - 1.0).abs(),
                    PulseKind::HalfSine => (PI * u).sin(),
                    PulseKind::DecayingTriangle => 1.0 - u,
                }
            }
            Func::Table { times, values, .. } => {
                let last = times.len() - 1;
                if t < times[0] || t > times[last] {
                    return 0.0;
                }
                let i = (0..last).find(|&i| t <= times[i + 1]).unwrap_or(last - 1);
                let s = (t - times[i]) / (times[i + 1] - times[i]);
                values[i] + s * (values[i + 1] - values[i])
            }
            Func::Expr(e) => match *e {
                Ex::Sin { amp, w } => amp * (w * t).sin(),
                Ex::Heaviside { amp, at } => amp * h(t - at),
                Ex::Window { amp, from, to } => amp * h(t - from) * h(to - t),
                Ex::DecayingSin { amp, w, tau } => amp * (-t / tau).exp() * (w * t).sin(),
                Ex::AbsSin { amp, w } => amp * (w * t).sin().abs(),
                Ex::RectifiedSin { amp, w } => (amp * (w * t).sin()).max(0.0),
                Ex::Saturated { amp, slope } => amp.min(slope * t),
                Ex::Rise { amp, tau } => amp * (1.0 - (-t / tau).exp()),
                Ex::Decay { amp, tau } => amp * (-t / tau).exp(),
                Ex::DelayedSin { amp, w, at } => amp * h(t - at) * (w * (t - at)).sin(),
            },
        }
    }

    /// Where the value or its slope is discontinuous: the reference integrates up to each
    /// and starts afresh after it.
    fn breakpoints(&self, until: f64) -> Vec<f64> {
        match self {
            Func::Harmonic { .. } => vec![],
            Func::Step { start, .. } | Func::Ramp { start, .. } => vec![*start],
            Func::Pulse {
                kind, dur, start, ..
            } => {
                let mut v = vec![*start, start + dur];
                if *kind == PulseKind::Triangular {
                    v.push(start + dur / 2.0);
                }
                v
            }
            Func::Table { times, .. } => times.clone(),
            Func::Expr(e) => match *e {
                Ex::Sin { .. } | Ex::DecayingSin { .. } | Ex::Rise { .. } | Ex::Decay { .. } => {
                    vec![]
                }
                Ex::Heaviside { at, .. } | Ex::DelayedSin { at, .. } => vec![at],
                Ex::Window { from, to, .. } => vec![from, to],
                Ex::AbsSin { w, .. } | Ex::RectifiedSin { w, .. } => sine_zeros(w, until),
                Ex::Saturated { amp, slope } => vec![amp / slope],
            },
        }
    }
}

// ---------------------------------------------------------------------------------------
// Models: a chain of masses, springs and dampers, a support, forces, one transient run.

#[derive(Clone, Copy, PartialEq, Debug)]
enum End {
    Ground,
    Floor,
    Mass(usize),
}

/// A spring (and maybe a damper beside it) from `from` to mass `to`.
#[derive(Clone, Debug)]
struct Link {
    /// Element names are `k{tag}` and `c{tag}`.
    tag: String,
    k: f64,
    c: Option<f64>,
    from: End,
    to: usize,
}

#[derive(Clone, Debug)]
struct Model {
    masses: Vec<(String, f64)>,
    links: Vec<Link>,
    /// The motion of the support `floor`.
    support: Option<Func>,
    /// (name, mass index, time function)
    forces: Vec<(String, usize, Func)>,
    until: f64,
    times: Vec<f64>,
    /// The step of the classical methods' runs (None: vib's default).
    classical_step: Option<f64>,
}

#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Method {
    Exact,
    Newmark,
    Rk4,
    Euler,
}

const METHODS: [Method; 4] = [Method::Exact, Method::Newmark, Method::Rk4, Method::Euler];

impl Method {
    fn word(self) -> &'static str {
        match self {
            Method::Exact => "exact",
            Method::Newmark => "newmark",
            Method::Rk4 => "rk4",
            Method::Euler => "euler",
        }
    }
}

impl Model {
    fn end_name(&self, e: End) -> String {
        match e {
            End::Ground => "ground".into(),
            End::Floor => "floor".into(),
            End::Mass(i) => self.masses[i].0.clone(),
        }
    }

    fn text(&self, method: Method) -> String {
        let mut s = String::new();
        for (name, m) in &self.masses {
            let _ = writeln!(s, "mass {name} = {m} kg");
        }
        if let Some(y) = &self.support {
            let _ = writeln!(s, "support floor = {}", y.text(Target::Support));
        }
        for l in &self.links {
            let (from, to) = (self.end_name(l.from), &self.masses[l.to].0);
            // Large springs in kN/m, as an engineer writes them (and the unit path with it).
            let k = if l.k >= 1e4 {
                format!("{} kN/m", l.k / 1000.0)
            } else {
                format!("{} N/m", l.k)
            };
            let _ = writeln!(s, "spring k{} = {k} between {from} and {to}", l.tag);
            if let Some(c) = l.c {
                let _ = writeln!(s, "damper c{} = {c} N*s/m between {from} and {to}", l.tag);
            }
        }
        for (name, i, f) in &self.forces {
            let _ = writeln!(
                s,
                "force {name} = {} on {}",
                f.text(Target::Force),
                self.masses[*i].0
            );
        }
        let times: Vec<String> = self.times.iter().map(|t| format!("{t} s")).collect();
        let mut opts = format!("until = {} s, times = [{}]", self.until, times.join(", "));
        if method != Method::Exact {
            let _ = write!(opts, ", method = {}", method.word());
            if let Some(h) = self.classical_step {
                let _ = write!(opts, ", step = {h} s");
            }
        }
        let _ = writeln!(s, "analysis transient {{ {opts} }}");
        s
    }

    fn csv_files(&self) -> Vec<(String, String)> {
        let support = self.support.iter().map(|y| (Target::Support, y));
        let forces = self.forces.iter().map(|(_, _, f)| (Target::Force, f));
        support
            .chain(forces)
            .filter_map(|(t, f)| f.csv(t))
            .collect()
    }

    fn inputs(&self) -> Vec<(Target, &Func)> {
        let mut v: Vec<(Target, &Func)> =
            self.support.iter().map(|y| (Target::Support, y)).collect();
        v.extend(self.forces.iter().map(|(_, _, f)| (Target::Force, f)));
        v
    }

    fn breakpoints(&self) -> Vec<f64> {
        let mut b: Vec<f64> = self
            .inputs()
            .iter()
            .flat_map(|(_, f)| f.breakpoints(self.until))
            .filter(|&t| t > 0.0 && t < self.until)
            .collect();
        b.sort_by(f64::total_cmp);
        b
    }

    /// The input kinds of the case, for the coverage table (support motion marked apart).
    fn kinds(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .support
            .iter()
            .map(|y| {
                let damped = self
                    .links
                    .iter()
                    .any(|l| l.from == End::Floor && l.c.is_some());
                format!(
                    "support {} ({})",
                    y.kind(),
                    if damped { "k+c" } else { "k" }
                )
            })
            .collect();
        v.extend(
            self.forces
                .iter()
                .map(|(_, _, f)| format!("force {}", f.kind())),
        );
        v
    }
}

// ---------------------------------------------------------------------------------------
// The reference: the chain's equations of motion integrated by Dormand-Prince 5(4).

const MAX_DOF: usize = 3;
const MAX_STATE: usize = 2 * MAX_DOF;

/// M x'' + C x' + K x = F(t) + k_col y(t) + c_col y'(t), M diagonal (point masses).
struct System<'a> {
    n: usize,
    m: [f64; MAX_DOF],
    k: [[f64; MAX_DOF]; MAX_DOF],
    c: [[f64; MAX_DOF]; MAX_DOF],
    k_col: [f64; MAX_DOF],
    c_col: [f64; MAX_DOF],
    forces: Vec<(usize, &'a Func)>,
    support: Option<&'a Func>,
}

impl<'a> System<'a> {
    fn new(model: &'a Model) -> Self {
        let n = model.masses.len();
        assert!(n <= MAX_DOF);
        let mut s = System {
            n,
            m: [0.0; MAX_DOF],
            k: [[0.0; MAX_DOF]; MAX_DOF],
            c: [[0.0; MAX_DOF]; MAX_DOF],
            k_col: [0.0; MAX_DOF],
            c_col: [0.0; MAX_DOF],
            forces: model.forces.iter().map(|(_, i, f)| (*i, f)).collect(),
            support: model.support.as_ref(),
        };
        for (i, (_, m)) in model.masses.iter().enumerate() {
            s.m[i] = *m;
        }
        // Deflection x_to - u_from: the element adds value * d d^T, with d = e_to - e_from
        // for a mass at `from`; a floor end adds value * y on `to` instead.
        for l in &model.links {
            let b = l.to;
            let c = l.c.unwrap_or(0.0);
            s.k[b][b] += l.k;
            s.c[b][b] += c;
            match l.from {
                End::Mass(a) => {
                    s.k[a][a] += l.k;
                    s.k[a][b] -= l.k;
                    s.k[b][a] -= l.k;
                    s.c[a][a] += c;
                    s.c[a][b] -= c;
                    s.c[b][a] -= c;
                }
                End::Floor => {
                    s.k_col[b] += l.k;
                    s.c_col[b] += c;
                }
                End::Ground => {}
            }
        }
        s
    }

    fn y(&self, t: f64) -> f64 {
        self.support
            .map_or(0.0, |f| f.value(t) * Target::Support.si())
    }

    /// x' = M^-1 (P + c_col y).
    fn velocity(&self, t: f64, s: &[f64; MAX_STATE]) -> [f64; MAX_DOF] {
        let y = self.y(t);
        let mut v = [0.0; MAX_DOF];
        for i in 0..self.n {
            v[i] = (s[self.n + i] + self.c_col[i] * y) / self.m[i];
        }
        v
    }

    /// d/dt (x, P), with the inputs taken at `t` (already moved inside the interval).
    fn rhs(&self, t: f64, s: &[f64; MAX_STATE]) -> [f64; MAX_STATE] {
        let n = self.n;
        let y = self.y(t);
        let v = self.velocity(t, s);
        let mut d = [0.0; MAX_STATE];
        for i in 0..n {
            d[i] = v[i];
            let mut p = self.k_col[i] * y;
            for j in 0..n {
                p -= self.c[i][j] * v[j] + self.k[i][j] * s[j];
            }
            d[n + i] = p;
        }
        for (i, f) in &self.forces {
            d[n + i] += f.value(t) * Target::Force.si();
        }
        d
    }
}

struct Reference {
    /// x and x' at each requested time, per coordinate.
    x: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    /// max |x| and max |x'| over the run and all coordinates.
    x_scale: f64,
    v_scale: f64,
}

// Dormand-Prince 5(4) tableau.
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
/// The fifth-order weights less the fourth-order ones: the local error estimate.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

fn reference(model: &Model) -> Reference {
    reference_with(model, REF_RTOL)
}

fn reference_with(model: &Model, rtol: f64) -> Reference {
    let sys = System::new(model);
    let n = sys.n;
    let dim = 2 * n;
    // Intervals end at every breakpoint and every requested time, so the integrator lands
    // on each exactly.
    let mut ends: Vec<f64> = model.breakpoints();
    ends.extend(model.times.iter().copied());
    ends.push(model.until);
    ends.sort_by(f64::total_cmp);
    ends.dedup_by(|a, b| (*a - *b).abs() < 1e-12);

    // From rest: x = 0, x' = 0, and y(0) = 0 for every generated support, so P(0) = 0.
    let mut s = [0.0; MAX_STATE];
    let mut t = 0.0;
    let mut h: f64 = 1e-4;
    let (mut x_max, mut p_max) = (0.0f64, 0.0f64);
    let mut x_scale = 0.0f64;
    let mut v_scale = 0.0f64;
    let mut out_x = vec![Vec::new(); model.times.len()];
    let mut out_v = vec![Vec::new(); model.times.len()];
    let mut steps = 0usize;
    for &b in &ends {
        let a = t;
        if b <= a {
            continue;
        }
        // The inputs are evaluated strictly inside (a, b): at an end they take the limit
        // from inside, so a jump at a breakpoint belongs to the next interval.
        let eps = 1e-13;
        let inside = |tt: f64| tt.clamp(a + eps, b - eps);
        let f = |tt: f64, st: &[f64; MAX_STATE]| sys.rhs(inside(tt), st);
        let v0 = sys.velocity(inside(a), &s);
        v_scale = v0[..n].iter().fold(v_scale, |m, v| m.max(v.abs()));
        let mut k = [[0.0; MAX_STATE]; 7];
        k[0] = f(t, &s);
        while t < b {
            let mut hh = h.min(b - t);
            // Land on b exactly rather than leave a sliver.
            let landing = t + hh >= b - 1e-12 * b.max(1.0);
            if landing {
                hh = b - t;
            }
            let mut stage = [0.0; MAX_STATE];
            for i in 1..7 {
                for j in 0..dim {
                    let mut acc = s[j];
                    for (l, kl) in k.iter().enumerate().take(i) {
                        acc += hh * A[i][l] * kl[j];
                    }
                    stage[j] = acc;
                }
                k[i] = f(t + C[i] * hh, &stage);
            }
            // Stage 7 is the fifth-order solution itself (FSAL).
            let ynew = stage;
            let mut err = 0.0;
            for j in 0..dim {
                let e: f64 = (0..7).map(|i| E[i] * k[i][j]).sum::<f64>() * hh;
                let group = if j < n { x_max } else { p_max };
                let sc = rtol * s[j].abs().max(ynew[j].abs()).max(group) + 1e-300;
                err += (e / sc).powi(2);
            }
            let err = (err / dim as f64).sqrt();
            steps += 1;
            assert!(steps < 5_000_000, "reference: too many steps");
            if err <= 1.0 {
                t = if landing { b } else { t + hh };
                s = ynew;
                k[0] = k[6];
                for j in 0..n {
                    x_max = x_max.max(s[j].abs());
                    p_max = p_max.max(s[n + j].abs());
                }
                x_scale = x_max;
                v_scale = k[6][..n].iter().fold(v_scale, |m, v| m.max(v.abs()));
            }
            let factor = if err == 0.0 {
                5.0
            } else {
                (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
            };
            h = hh * factor;
        }
        if let Some(i) = model.times.iter().position(|&tr| (tr - b).abs() < 1e-12) {
            let v = sys.velocity(inside(b), &s);
            out_x[i] = s[..n].to_vec();
            out_v[i] = v[..n].to_vec();
        }
    }
    Reference {
        x: out_x,
        v: out_v,
        x_scale,
        v_scale,
    }
}

// ---------------------------------------------------------------------------------------
// Running vib: the real binary, `--format json`, as a user runs it.

struct VibRun {
    code: i32,
    untrusted: Vec<String>,
    x: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
}

fn run_vib(path: &Path, model: &Model) -> Result<VibRun, String> {
    let out = Command::new(env!("CARGO_BIN_EXE_vib"))
        .arg("run")
        .arg(path)
        .args(["--format", "json"])
        .env("VIB_NO_PROGRESS", "1")
        .output()
        .map_err(|e| format!("cannot start vib: {e}"))?;
    let code = out.status.code().unwrap_or(-1);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    if code != 0 && code != 3 {
        return Err(format!("vib exited {code}:\n{stderr}"));
    }
    let doc: Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| format!("vib's JSON does not parse: {e}\n{stderr}"))?;
    let analysis = &doc["analyses"][0];
    let untrusted: Vec<String> = analysis["untrusted"]
        .as_array()
        .ok_or("no `untrusted` list in the JSON")?
        .iter()
        .map(|u| u.as_str().unwrap_or("?").to_string())
        .collect();
    let q = &analysis["quantities"];
    // A non-finite value serializes as null: read it as NaN, a mismatch unless flagged.
    let table = |name: &str| -> Result<Vec<Vec<f64>>, String> {
        let rows = q[name]
            .as_array()
            .ok_or(format!("no `{name}` in the quantities"))?;
        if rows.len() != model.times.len() {
            return Err(format!(
                "`{name}` has {} rows for {} times",
                rows.len(),
                model.times.len()
            ));
        }
        Ok(rows
            .iter()
            .map(|r| {
                model
                    .masses
                    .iter()
                    .map(|(m, _)| r[m]["value"].as_f64().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect())
    };
    Ok(VibRun {
        code,
        untrusted,
        x: table("displacement")?,
        v: table("velocity")?,
    })
}

// ---------------------------------------------------------------------------------------
// The check of one run.

/// An error beyond the tolerance, or not a number (vib's JSON writes a non-finite value as
/// null): either is a wrong answer.
fn outside(rel: f64, tol: f64) -> bool {
    rel.is_nan() || rel > tol
}

/// The largest error of a run against the reference, relative to the response scale.
fn worst_error(run: &VibRun, r: &Reference) -> f64 {
    let pairs = run.x.iter().flatten().zip(r.x.iter().flatten());
    let x = pairs.map(|(a, b)| (a - b).abs() / r.x_scale);
    let pairs = run.v.iter().flatten().zip(r.v.iter().flatten());
    let v = pairs.map(|(a, b)| (a - b).abs() / r.v_scale);
    // NaN (a non-finite value of vib's) wins, so it is never reported as a small error.
    x.chain(v).fold(0.0, |m, e| {
        if e.is_nan() || m.is_nan() {
            f64::NAN
        } else {
            m.max(e)
        }
    })
}

enum Verdict {
    Pass,
    /// Flagged, so not silent: accepted for the classical methods.
    Untrusted(String),
    Fail(String),
}

fn check(method: Method, run: &Result<VibRun, String>, model: &Model, r: &Reference) -> Verdict {
    let run = match run {
        Ok(run) => run,
        Err(e) => return Verdict::Fail(e.clone()),
    };
    // The exit code and the JSON must tell the same story.
    let flagged = !run.untrusted.is_empty();
    if flagged != (run.code == 3) {
        return Verdict::Fail(format!(
            "exit code {} but untrusted = {:?}",
            run.code, run.untrusted
        ));
    }
    if flagged {
        let why = run.untrusted.join("; ");
        return if method == Method::Exact {
            // The default method on a small linear model has no excuse.
            Verdict::Fail(format!("marked untrusted: {why}"))
        } else {
            Verdict::Untrusted(why)
        };
    }
    let tol = if method == Method::Exact {
        EXACT_TOL
    } else {
        CLASSICAL_TOL
    };
    let mut lines = String::new();
    for (j, &t) in model.times.iter().enumerate() {
        for (i, (name, _)) in model.masses.iter().enumerate() {
            for (what, got, want, scale) in [
                ("x", run.x[j][i], r.x[j][i], r.x_scale),
                ("v", run.v[j][i], r.v[j][i], r.v_scale),
            ] {
                let rel = (got - want).abs() / scale;
                if outside(rel, tol) {
                    let _ = writeln!(
                        lines,
                        "    {what}({name}, t = {t} s): vib {got:.7e}, reference {want:.7e}, error {rel:.2e} of the scale {scale:.4e} (tolerance {tol:e})"
                    );
                }
            }
        }
    }
    if lines.is_empty() {
        Verdict::Pass
    } else {
        Verdict::Fail(lines)
    }
}

// ---------------------------------------------------------------------------------------
// The generator.

/// The input kinds, in the order the generator cycles through them: 0 harmonic, 1 step,
/// 2 ramp, 3-6 the pulses, 7 table, 8-17 the expressions in t (17, `exp(-t/tau)`, is
/// nonzero at t = 0 and so drives forces only).
const FORCE_KINDS: usize = 18;
const SUPPORT_KINDS: usize = 17;

fn random_func(rng: &mut Rng, target: Target, until: f64, file: &str) -> Func {
    let kinds = match target {
        Target::Force => FORCE_KINDS,
        Target::Support => SUPPORT_KINDS,
    };
    let kind = rng.below(kinds);
    func_of_kind(rng, kind, target, until, file)
}

fn func_of_kind(rng: &mut Rng, kind: usize, target: Target, until: f64, file: &str) -> Func {
    let support = target == Target::Support;
    let amp = match target {
        Target::Force => {
            sig4(rng.log_uniform(1.0, 500.0)) * if rng.chance(0.3) { -1.0 } else { 1.0 }
        }
        Target::Support => sig4(rng.uniform(1.0, 20.0)),
    };
    // A support starts from y = 0 (a nonzero y(0) would be an initial offset the run does
    // not define), so its pulses and steps start after 0; a force may start at 0.
    let start = |rng: &mut Rng| {
        if !support && rng.chance(0.15) {
            0.0
        } else {
            time4(rng.uniform(0.01, 0.5 * until))
        }
    };
    let w = |rng: &mut Rng| sig4(rng.log_uniform(3.0, 150.0));
    let tau = |rng: &mut Rng| time4(rng.uniform(0.05, 0.5));
    let later = |rng: &mut Rng| time4(rng.uniform(0.01, 0.5 * until));
    let pulse = |rng: &mut Rng, kind| Func::Pulse {
        kind,
        amp,
        dur: time4(rng.log_uniform(0.02, 0.5)),
        start: start(rng),
    };
    let a = amp.abs();
    match kind {
        0 => {
            let hz = rng.chance(0.3);
            let freq = if hz {
                sig4(rng.log_uniform(0.5, 25.0))
            } else {
                w(rng)
            };
            let phase_deg = if support {
                0.0
            } else {
                [0.0, 30.0, 90.0, -45.0][rng.below(4)]
            };
            Func::Harmonic {
                amp,
                freq,
                hz,
                phase_deg,
            }
        }
        1 => Func::Step {
            amp,
            start: start(rng),
        },
        2 => Func::Ramp {
            slope: sig4(amp * rng.uniform(0.5, 5.0)),
            start: start(rng),
        },
        3 => pulse(rng, PulseKind::Rectangular),
        4 => pulse(rng, PulseKind::Triangular),
        5 => pulse(rng, PulseKind::HalfSine),
        6 => pulse(rng, PulseKind::DecayingTriangle),
        7 => {
            let rows = 3 + rng.below(4);
            let mut times = vec![start(rng)];
            for _ in 1..rows {
                let last = *times.last().unwrap_or(&0.0);
                times.push(time4(last + rng.uniform(0.02, 0.3)));
            }
            // Rows that start or end off zero: jumps at the first and last rows.
            let values = (0..rows)
                .map(|r| {
                    if (r == 0 || r == rows - 1) && rng.chance(0.5) {
                        0.0
                    } else {
                        sig4(rng.uniform(-1.0, 1.0) * amp)
                    }
                })
                .collect();
            Func::Table {
                file: file.into(),
                times,
                values,
            }
        }
        8 => Func::Expr(Ex::Sin { amp: a, w: w(rng) }),
        9 => Func::Expr(Ex::Heaviside {
            amp: a,
            at: later(rng),
        }),
        10 => {
            let from = later(rng);
            Func::Expr(Ex::Window {
                amp: a,
                from,
                to: time4(from + rng.log_uniform(0.02, 0.5)),
            })
        }
        11 => Func::Expr(Ex::DecayingSin {
            amp: a,
            w: w(rng),
            tau: tau(rng),
        }),
        12 => Func::Expr(Ex::AbsSin { amp: a, w: w(rng) }),
        13 => Func::Expr(Ex::RectifiedSin { amp: a, w: w(rng) }),
        14 => Func::Expr(Ex::Saturated {
            amp: a,
            slope: sig4(a / rng.uniform(0.05, 0.5 * until)),
        }),
        15 => Func::Expr(Ex::Rise {
            amp: a,
            tau: tau(rng),
        }),
        16 => Func::Expr(Ex::DelayedSin {
            amp: a,
            w: w(rng),
            at: later(rng),
        }),
        _ => Func::Expr(Ex::Decay {
            amp: a,
            tau: tau(rng),
        }),
    }
}

fn random_model(rng: &mut Rng, case: usize) -> Model {
    let n = 1 + rng.below(MAX_DOF);
    let masses: Vec<(String, f64)> = (0..n)
        .map(|i| (format!("m{}", i + 1), sig4(rng.log_uniform(0.5, 50.0))))
        .collect();
    let until = (rng.uniform(1.0, 3.0) * 10.0).round() / 10.0;
    // The first input cycles through every kind (see `RANDOM_CASES`); a second one, in
    // two cases of five, is any kind; at most one of them moves the support.
    let primary = case % RANDOM_CASES;
    let mut support = None;
    let mut support_damped = None;
    let mut forces = Vec::new();
    let floor_csv = format!("random{case}-floor.csv");
    if primary < FORCE_KINDS {
        let f = func_of_kind(
            rng,
            primary,
            Target::Force,
            until,
            &format!("random{case}-F1.csv"),
        );
        forces.push(("F1".to_string(), rng.below(n), f));
    } else {
        let kind = (primary - FORCE_KINDS) % SUPPORT_KINDS;
        support = Some(func_of_kind(rng, kind, Target::Support, until, &floor_csv));
        support_damped = Some(primary < FORCE_KINDS + SUPPORT_KINDS);
    }
    if rng.chance(0.4) {
        if support.is_none() && rng.chance(0.35) {
            support = Some(random_func(rng, Target::Support, until, &floor_csv));
        } else {
            let f = random_func(rng, Target::Force, until, &format!("random{case}-F2.csv"));
            forces.push(("F2".to_string(), rng.below(n), f));
        }
    }
    // The chain: its base is the ground, or the floor when the support carries it; a
    // support not at the base pulls on the last mass, the ground still holding the first.
    let support_at_base = support.is_some() && rng.chance(0.7);
    let damped = rng.chance(0.7);
    let mut links = Vec::new();
    // The support's own link has a damper as its case demands, or in three of five.
    let support_p = support_damped.map_or(0.6, |d| if d { 1.0 } else { 0.0 });
    let damper = |rng: &mut Rng, k: f64, m: f64, p: f64| -> Option<f64> {
        rng.chance(p)
            .then(|| sig4(2.0 * rng.uniform(0.01, 0.3) * (k * m).sqrt()))
    };
    for (i, &(_, mass)) in masses.iter().enumerate() {
        let from = match i {
            0 if support_at_base => End::Floor,
            0 => End::Ground,
            _ => End::Mass(i - 1),
        };
        let k = sig4(rng.log_uniform(1e2, 1e5));
        // The support's own link: a spring and a damper, or a spring only.
        let c = if from == End::Floor {
            damper(rng, k, mass, support_p)
        } else if damped {
            damper(rng, k, mass, 0.7)
        } else {
            None
        };
        links.push(Link {
            tag: format!("{}", i + 1),
            k,
            c,
            from,
            to: i,
        });
    }
    if support.is_some() && !support_at_base {
        let k = sig4(rng.log_uniform(1e2, 1e5));
        let c = damper(rng, k, masses[n - 1].1, support_p);
        links.push(Link {
            tag: "f".into(),
            k,
            c,
            from: End::Floor,
            to: n - 1,
        });
    }
    let mut model = Model {
        masses,
        links,
        support,
        forces,
        until,
        times: Vec::new(),
        classical_step: None,
    };
    // 3-5 requested times inside the run, clear of every breakpoint.
    let breaks = model.breakpoints();
    let want = 3 + rng.below(3);
    let mut times: Vec<f64> = Vec::new();
    while times.len() < want {
        let t = time4(rng.uniform(0.05, 0.98) * until);
        let clear = breaks
            .iter()
            .chain(&times)
            .all(|b| (t - b).abs() >= TIME_CLEARANCE);
        if clear {
            times.push(t);
        }
    }
    times.sort_by(f64::total_cmp);
    model.times = times;
    // Half the cases run the classical methods at vib's default step, half at a step the
    // user picks: a tenth to a hundredth of the shortest period (bounded by Gershgorin:
    // w_max^2 <= max_i sum_j |K_ij| / m_i), and at most 20,000 steps, which keeps the
    // debug build's runs short.
    if rng.chance(0.5) {
        let sys = System::new(&model);
        let w2 = (0..sys.n)
            .map(|i| (0..sys.n).map(|j| sys.k[i][j].abs()).sum::<f64>() / sys.m[i])
            .fold(0.0, f64::max);
        let per_period = [10.0, 30.0, 100.0][rng.below(3)];
        let h = (2.0 * PI / w2.sqrt() / per_period).max(until / 20_000.0);
        model.classical_step = Some(sig4(h));
    }
    model
}

// ---------------------------------------------------------------------------------------
// The four known failures of issue 17, with their closed-form answers.

fn sdof(name: &str, m: f64, k: f64) -> (Vec<(String, f64)>, Vec<Link>) {
    (
        vec![(name.into(), m)],
        vec![Link {
            tag: String::new(),
            k,
            c: None,
            from: End::Ground,
            to: 0,
        }],
    )
}

/// The seat of issue 17: 60 kg on k = 30 kN/m and c = 600 N*s/m to the floor.
fn seat(y: Func) -> Model {
    Model {
        masses: vec![("seat".into(), 60.0)],
        links: vec![Link {
            tag: String::new(),
            k: 30e3,
            c: Some(600.0),
            from: End::Floor,
            to: 0,
        }],
        support: Some(y),
        forces: vec![],
        until: 1.5,
        times: vec![0.1, 0.3],
        classical_step: None,
    }
}

/// x and x' of the seat after a floor step of Y at t = 0 (tau = t - start), through k and
/// c: X/Y = (c s + k)/(m s^2 + c s + k) = 1/s - m s/(m s^2 + c s + k), so
/// x = Y (1 - e^(-a tau) (cos wd tau - (a/wd) sin wd tau)),
/// x' = Y e^(-a tau) (2 a cos wd tau + ((wd^2 - a^2)/wd) sin wd tau), x'(0+) = c Y / m.
fn seat_step(tau: f64, amp: f64) -> (f64, f64) {
    if tau < 0.0 {
        return (0.0, 0.0);
    }
    let (m, k, c): (f64, f64, f64) = (60.0, 30e3, 600.0);
    let a = c / (2.0 * m);
    let wd = (k / m - a * a).sqrt();
    let e = (-a * tau).exp();
    let (s, co) = (wd * tau).sin_cos();
    (
        amp * (1.0 - e * (co - a / wd * s)),
        amp * e * (2.0 * a * co + (wd * wd - a * a) / wd * s),
    )
}

struct Fixed {
    what: &'static str,
    model: Model,
    /// The closed form: (x, x') of the one coordinate at t.
    exact: fn(f64) -> (f64, f64),
}

fn fixed_cases() -> Vec<Fixed> {
    let (masses, links) = sdof("m", 1.0, 100.0);
    let harmonic_expr = Model {
        masses: masses.clone(),
        links: links.clone(),
        support: None,
        forces: vec![("F".into(), 0, Func::Expr(Ex::Sin { amp: 5.0, w: 25.0 }))],
        until: 3.0,
        times: vec![0.5, 1.0, 2.9],
        classical_step: None,
    };
    let heaviside_expr = Model {
        forces: vec![(
            "F".into(),
            0,
            Func::Expr(Ex::Heaviside {
                amp: 10.0,
                at: 0.1234,
            }),
        )],
        until: 2.0,
        times: vec![0.2, 0.5, 1.3],
        ..harmonic_expr.clone()
    };
    vec![
        Fixed {
            what: "an expression sin(w t) force: sampled, not carried exactly",
            model: harmonic_expr,
            // Undamped from rest under F sin(w t): x = F/(k - m w^2) (sin w t - (w/wn) sin wn t).
            exact: |t| {
                let (w, wn, a) = (25.0, 10.0, 5.0 / (100.0 - 625.0));
                (
                    a * ((w * t).sin() - w / wn * (wn * t).sin()),
                    a * w * ((w * t).cos() - (wn * t).cos()),
                )
            },
        },
        Fixed {
            what: "a heaviside jump inside an expression, off the step grid",
            model: heaviside_expr,
            // x = F/k (1 - cos wn (t - t0)) after t0.
            exact: |t| {
                let tau = t - 0.1234;
                if tau < 0.0 {
                    (0.0, 0.0)
                } else {
                    (0.1 * (1.0 - (10.0 * tau).cos()), (10.0 * tau).sin())
                }
            },
        },
        Fixed {
            what: "a support step through a damper: the impulse c Y",
            model: seat(Func::Step {
                amp: 10.0,
                start: 0.05,
            }),
            exact: |t| seat_step(t - 0.05, 0.01),
        },
        Fixed {
            what: "a rectangular support pulse through a damper",
            model: seat(Func::Pulse {
                kind: PulseKind::Rectangular,
                amp: 10.0,
                dur: 0.1,
                start: 0.05,
            }),
            // A step up at 0.05 s and a step down at 0.15 s.
            exact: |t| {
                let (x1, v1) = seat_step(t - 0.05, 0.01);
                let (x2, v2) = seat_step(t - 0.15, 0.01);
                (x1 - x2, v1 - v2)
            },
        },
    ]
}

// ---------------------------------------------------------------------------------------
// The tests.

#[test]
fn reference_reproduces_closed_forms() {
    // The values issue 17 states, to their printed digits, from the closed forms.
    let fixed = fixed_cases();
    let stated: [(usize, f64, f64, Option<f64>); 6] = [
        (0, 0.5, -0.022200, None),
        (1, 0.2, 0.027931, None),
        (1, 0.5, 0.181131, None),
        (1, 1.3, 0.030356, None),
        (2, 0.1, 7.980e-3, Some(0.1786)),
        (3, 0.1, 7.980e-3, None),
    ];
    for (c, t, x, v) in stated {
        let (xe, ve) = (fixed[c].exact)(t);
        assert!(
            (xe - x).abs() <= 5e-7,
            "case {}: x({t}) = {xe} vs {x}",
            c + 1
        );
        if let Some(v) = v {
            assert!(
                (ve - v).abs() <= 5e-5,
                "case {}: v({t}) = {ve} vs {v}",
                c + 1
            );
        }
    }

    let close = |what: &str,
                 r: &Reference,
                 exact: &dyn Fn(f64) -> Vec<(f64, f64)>,
                 times: &[f64]| {
        for (j, &t) in times.iter().enumerate() {
            for (i, (x, v)) in exact(t).into_iter().enumerate() {
                let ex = (r.x[j][i] - x).abs() / r.x_scale;
                let ev = (r.v[j][i] - v).abs() / r.v_scale;
                assert!(
                    ex < 1e-8 && ev < 1e-8,
                    "{what}, t = {t}, coordinate {i}: reference ({}, {}) vs closed form ({x}, {v}): {ex:e}, {ev:e}",
                    r.x[j][i],
                    r.v[j][i]
                );
            }
        }
    };

    // Undamped one-DOF under a step force: x = F/k (1 - cos wn t).
    let (masses, links) = sdof("m", 2.0, 800.0);
    let times: Vec<f64> = (1..=20).map(|i| 0.0731 * i as f64).collect();
    let step = Model {
        masses,
        links,
        support: None,
        forces: vec![(
            "F".into(),
            0,
            Func::Step {
                amp: 100.0,
                start: 0.0,
            },
        )],
        until: 1.5,
        times: times.clone(),
        classical_step: None,
    };
    let r = reference(&step);
    close(
        "step force",
        &r,
        &|t| {
            vec![(
                0.125 * (1.0 - (20.0 * t).cos()),
                0.125 * 20.0 * (20.0 * t).sin(),
            )]
        },
        &times,
    );
    assert!((r.x_scale - 0.25).abs() < 1e-6, "scale {}", r.x_scale);

    // The four cases of issue 17 at many times, the seat's before and after each jump.
    for (c, f) in fixed.iter().enumerate() {
        let mut m = f.model.clone();
        m.times = (1..40)
            .map(|i| time4(m.until * i as f64 / 40.0 + 0.0013))
            .collect();
        let r = reference(&m);
        let exact = f.exact;
        close(
            &format!("fixed case {}", c + 1),
            &r,
            &|t| vec![exact(t)],
            &m.times,
        );
    }

    // Two DOF, a step on m2: x = sum_i phi_i phi_i^T F (1 - cos w_i t) / w_i^2, which
    // checks the chain's assembly.
    let two = Model {
        masses: vec![("m1".into(), 1.0), ("m2".into(), 1.0)],
        links: vec![
            Link {
                tag: "1".into(),
                k: 100.0,
                c: None,
                from: End::Ground,
                to: 0,
            },
            Link {
                tag: "2".into(),
                k: 100.0,
                c: None,
                from: End::Mass(0),
                to: 1,
            },
        ],
        support: None,
        forces: vec![(
            "F".into(),
            1,
            Func::Step {
                amp: 10.0,
                start: 0.0,
            },
        )],
        until: 1.0,
        times: vec![0.25, 0.5, 1.0],
        classical_step: None,
    };
    let r = reference(&two);
    let modal = |t: f64| {
        let s5 = 5f64.sqrt();
        let mut xv = vec![(0.0, 0.0); 2];
        for lam in [100.0 * (3.0 - s5) / 2.0, 100.0 * (3.0 + s5) / 2.0] {
            let phi = [1.0, 2.0 - lam / 100.0];
            let nrm2 = phi[0] * phi[0] + phi[1] * phi[1];
            let w = f64::sqrt(lam);
            let q = phi[1] * 10.0 / nrm2 / lam;
            for i in 0..2 {
                xv[i].0 += phi[i] * q * (1.0 - (w * t).cos());
                xv[i].1 += phi[i] * q * w * (w * t).sin();
            }
        }
        xv
    };
    close("two-DOF step", &r, &modal, &[0.25, 0.5, 1.0]);

    // A tenfold tighter tolerance moves the reference by less than 1e-7 of the scale
    // (a thousandth of EXACT_TOL) on random cases: it has converged. The cases are drawn
    // from the kinds with jumps and kinks (support pulses and tables through dampers).
    let mut rng = Rng(SEED ^ 0xdead_beef);
    let mut worst = 0.0f64;
    for case in [FORCE_KINDS + 3, FORCE_KINDS + 7, 12] {
        let m = random_model(&mut rng, case);
        let (fine, r) = (reference_with(&m, REF_RTOL / 10.0), reference(&m));
        for j in 0..m.times.len() {
            for i in 0..m.masses.len() {
                let e = ((fine.x[j][i] - r.x[j][i]).abs() / r.x_scale)
                    .max((fine.v[j][i] - r.v[j][i]).abs() / r.v_scale);
                worst = worst.max(e);
                assert!(
                    e < 1e-7,
                    "reference not converged ({e:e}):\n{}",
                    m.text(Method::Exact)
                );
            }
        }
    }
    println!("reference: within {worst:.1e} of the scale of one 10 times finer");
}

struct Case {
    label: String,
    /// The file names' stem: `random7-exact.vib`, `random7-F1.csv`.
    stem: String,
    model: Model,
    /// The closed form (x, x') of a fixed case's one coordinate.
    exact: Option<fn(f64) -> (f64, f64)>,
}

/// The tallies of one input kind under one method.
#[derive(Default)]
struct Tally {
    pass: usize,
    untrusted: usize,
    fail: usize,
}

#[test]
fn transient_agrees_with_reference_or_says_untrusted() {
    let started = Instant::now();
    let seed = std::env::var("VIB_CROSSCHECK_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(SEED);
    let count = std::env::var("VIB_CROSSCHECK_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(RANDOM_CASES);
    let dir: PathBuf = std::env::temp_dir().join(format!("vib-crosscheck-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");

    // (label, model, closed form for the fixed cases)
    let mut cases: Vec<Case> = fixed_cases()
        .into_iter()
        .enumerate()
        .map(|(i, f)| Case {
            label: format!("fixed case {}: {}", i + 1, f.what),
            stem: format!("fixed{}", i + 1),
            model: f.model,
            exact: Some(f.exact),
        })
        .collect();
    let mut rng = Rng(seed);
    for case in 0..count {
        cases.push(Case {
            label: format!("random case {case} (seed {seed:#x})"),
            stem: format!("random{case}"),
            model: random_model(&mut rng, case),
            exact: None,
        });
    }

    let mut report = String::new();
    // One line per failing run, before the details: stem, method, worst error, inputs.
    let mut index = String::new();
    let mut failures = 0usize;
    let mut tallies: BTreeMap<String, BTreeMap<Method, Tally>> = BTreeMap::new();
    // Why vib flagged the runs it flagged, to see that the flags mean something.
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    let mut reference_time = 0.0;
    for Case {
        label,
        stem,
        model,
        exact,
    } in &cases
    {
        for (file, text) in model.csv_files() {
            std::fs::write(dir.join(file), text).expect("write csv");
        }
        let clock = Instant::now();
        let r = reference(model);
        reference_time += clock.elapsed().as_secs_f64();
        let mut case_report = String::new();
        if let Some(exact) = exact {
            // The reference must reproduce the closed form: otherwise nothing below means
            // anything.
            for (j, &t) in model.times.iter().enumerate() {
                let (x, v) = exact(t);
                assert!(
                    (r.x[j][0] - x).abs() < 1e-8 * r.x_scale
                        && (r.v[j][0] - v).abs() < 1e-8 * r.v_scale,
                    "{label}: the reference misses the closed form at {t} s"
                );
            }
        }
        for method in METHODS {
            let path = dir.join(format!("{stem}-{}.vib", method.word()));
            let text = model.text(method);
            std::fs::write(&path, &text).expect("write model");
            let run = run_vib(&path, model);
            let mut verdict = check(method, &run, model, &r);
            // The fixed cases' closed forms, at 1e-4 of each value as issue 17 states them.
            if let (Some(exact), Method::Exact, Ok(run)) = (exact, method, &run) {
                let mut lines = String::new();
                for (j, &t) in model.times.iter().enumerate() {
                    let (x, v) = exact(t);
                    for (what, got, want) in [("x", run.x[j][0], x), ("v", run.v[j][0], v)] {
                        let rel = (got - want).abs() / want.abs();
                        if outside(rel, EXACT_TOL) {
                            let _ = writeln!(
                                lines,
                                "    {what}(t = {t} s): vib {got:.7e}, closed form {want:.7e}, error {rel:.2e} of the value"
                            );
                        }
                    }
                }
                if !lines.is_empty() {
                    verdict = Verdict::Fail(match verdict {
                        Verdict::Fail(s) => format!("{s}  against the closed form:\n{lines}"),
                        _ => format!("  against the closed form:\n{lines}"),
                    });
                }
            }
            for kind in model.kinds() {
                let t = tallies.entry(kind).or_default().entry(method).or_default();
                match &verdict {
                    Verdict::Pass => t.pass += 1,
                    Verdict::Untrusted(_) => t.untrusted += 1,
                    Verdict::Fail(_) => t.fail += 1,
                }
            }
            if let Verdict::Untrusted(why) = &verdict {
                *reasons
                    .entry(format!("{}: {why}", method.word()))
                    .or_default() += 1;
            }
            if let Verdict::Fail(why) = verdict {
                failures += 1;
                let worst = match &run {
                    Ok(run) if run.untrusted.is_empty() => format!("{:.2e}", worst_error(run, &r)),
                    Ok(_) => "untrusted".into(),
                    Err(_) => "no result".into(),
                };
                let _ = writeln!(
                    index,
                    "  {stem:<9} {:<8} {worst:>10}  {}",
                    method.word(),
                    model.kinds().join(", ")
                );
                let step = match (method, model.classical_step) {
                    (Method::Exact, _) | (_, None) => String::new(),
                    (_, Some(h)) => format!(", step = {h} s"),
                };
                let _ = writeln!(
                    case_report,
                    "  method = {}{step}:\n{}",
                    method.word(),
                    why.trim_end()
                );
            }
        }
        if !case_report.is_empty() {
            let mut listing = String::new();
            for line in model.text(Method::Exact).lines() {
                let _ = writeln!(listing, "    | {line}");
            }
            for (file, text) in model.csv_files() {
                let _ = writeln!(listing, "    {file}:");
                for line in text.lines() {
                    let _ = writeln!(listing, "    | {line}");
                }
            }
            let _ = writeln!(
                report,
                "{label}\n{listing}  response scale: |x| {:.4e} m, |x'| {:.4e} m/s\n{case_report}",
                r.x_scale, r.v_scale
            );
        }
    }

    // Coverage: each input kind under each method, pass / untrusted / fail.
    let mut coverage = format!(
        "{:<34} {}\n",
        "input kind (cases x methods)",
        METHODS.map(|m| format!("{:>14}", m.word())).join("")
    );
    for (kind, per) in &tallies {
        let _ = write!(coverage, "{kind:<34} ");
        for m in METHODS {
            let t = per
                .get(&m)
                .map_or((0, 0, 0), |t| (t.pass, t.untrusted, t.fail));
            let _ = write!(coverage, "{:>14}", format!("{}/{}/{}", t.0, t.1, t.2));
        }
        coverage.push('\n');
    }
    for (why, n) in &reasons {
        let _ = writeln!(coverage, "untrusted x{n}: {why}");
    }
    println!(
        "cross-check: {} cases x {} methods, {failures} failing runs, {:.1} s ({reference_time:.1} s in the reference)\n(pass/untrusted/fail)\n{coverage}",
        cases.len(),
        METHODS.len(),
        started.elapsed().as_secs_f64()
    );
    if failures == 0 {
        let _ = std::fs::remove_dir_all(&dir);
    }
    assert!(
        failures == 0,
        "{failures} runs give a wrong number and do not say so (models kept in {}):\n{index}\n{report}",
        dir.display()
    );
}
