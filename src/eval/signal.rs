//! Time functions (forcing and support motion) as evaluated values.
//!
//! A signal is built by the evaluator with every parameter already folded to a number, so
//! later stages can sample it at any time, or take its frequency-domain form, without
//! reaching back into evaluation. All numbers are SI; angular frequencies are rad/s and
//! phases rad.

use crate::numerics::roots::sign_changes;
use crate::numerics::taylor::Jet;
use crate::syntax::BinaryOp;
use crate::units::Dim;
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "form", rename_all = "snake_case")]
pub enum Signal {
    /// A constant (a plain quantity used as a load).
    Constant {
        value: f64,
    },
    /// amplitude * sin(omega t + phase)
    Harmonic {
        amplitude: f64,
        omega: f64,
        phase: f64,
    },
    /// A rotating unbalance: amplitude moment * w^2 at the analysis frequency w, a sine at
    /// its own speed otherwise.
    Unbalance {
        moment: f64,
        omega: f64,
        phase: f64,
    },
    /// An impulse: a velocity jump of magnitude/m at `at`.
    Impulse {
        magnitude: f64,
        at: f64,
    },
    Step {
        amplitude: f64,
        start: f64,
    },
    Ramp {
        slope: f64,
        start: f64,
    },
    Pulse {
        shape: PulseShape,
        amplitude: f64,
        duration: f64,
        start: f64,
    },
    /// Samples from a CSV file, linear between samples, zero outside.
    Table {
        times: Vec<f64>,
        values: Vec<f64>,
    },
    /// `shape` on one period, repeated; `harmonics` terms of its Fourier series in the
    /// frequency domain.
    Periodic {
        shape: Box<Signal>,
        period: f64,
        harmonics: u32,
    },
    Sum {
        parts: Vec<Signal>,
    },
    Scaled {
        factor: f64,
        signal: Box<Signal>,
    },
    /// Any other expression in `t`.
    Expr(Box<TimeExpr>),
    /// d^order/dt^order of a signal (a support's acceleration into the bodies it carries).
    Derivative {
        order: u8,
        signal: Box<Signal>,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PulseShape {
    Rectangular,
    Triangular,
    DecayingTriangle,
    HalfSine,
}

/// An expression in `t` with every name folded to a constant.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "node", rename_all = "snake_case")]
pub enum TimeExpr {
    Const {
        value: f64,
    },
    Time,
    Signal {
        signal: Signal,
    },
    Neg {
        arg: Box<TimeExpr>,
    },
    Binary {
        op: BinaryOpS,
        lhs: Box<TimeExpr>,
        rhs: Box<TimeExpr>,
    },
    Call {
        function: Func,
        args: Vec<TimeExpr>,
    },
}

/// Serializable mirror of the syntax's operator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BinaryOpS {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

impl From<BinaryOp> for BinaryOpS {
    fn from(o: BinaryOp) -> Self {
        match o {
            BinaryOp::Add => BinaryOpS::Add,
            BinaryOp::Sub => BinaryOpS::Sub,
            BinaryOp::Mul => BinaryOpS::Mul,
            BinaryOp::Div => BinaryOpS::Div,
            BinaryOp::Pow => BinaryOpS::Pow,
        }
    }
}

/// The built-in numeric functions of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Func {
    Sqrt,
    Sin,
    Cos,
    Tan,
    Atan2,
    Exp,
    Ln,
    Abs,
    Min,
    Max,
    Heaviside,
}

impl Func {
    pub fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "sqrt" => Func::Sqrt,
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "atan2" => Func::Atan2,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "abs" => Func::Abs,
            "min" => Func::Min,
            "max" => Func::Max,
            "heaviside" => Func::Heaviside,
            _ => return None,
        })
    }

    pub fn names() -> &'static [&'static str] {
        &[
            "sqrt",
            "sin",
            "cos",
            "tan",
            "atan2",
            "exp",
            "ln",
            "abs",
            "min",
            "max",
            "heaviside",
        ]
    }

    pub fn apply(self, a: &[f64]) -> f64 {
        let x = a.first().copied().unwrap_or(0.0);
        let y = a.get(1).copied().unwrap_or(0.0);
        match self {
            Func::Sqrt => x.sqrt(),
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Atan2 => x.atan2(y),
            Func::Exp => x.exp(),
            Func::Ln => x.ln(),
            Func::Abs => x.abs(),
            Func::Min => a.iter().copied().fold(f64::INFINITY, f64::min),
            Func::Max => a.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            // H(0) = 1, as the language reference fixes it.
            Func::Heaviside => {
                if x >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// A signal and the dimension of its values (N for a force, m for a support displacement).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TypedSignal {
    pub signal: Signal,
    #[serde(skip)]
    pub dim: Dim,
}

/// One frequency-domain component: amplitude * sin(omega t + phase), with the amplitude
/// already evaluated at the frequency the analysis asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phasor {
    pub amplitude: f64,
    pub omega: f64,
    pub phase: f64,
}

impl Signal {
    /// The signal's value at time `t` (impulses contribute nothing here: they are velocity
    /// jumps the integrators apply themselves).
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Signal::Constant { value } => *value,
            Signal::Harmonic {
                amplitude,
                omega,
                phase,
            } => amplitude * (omega * t + phase).sin(),
            Signal::Unbalance {
                moment,
                omega,
                phase,
            } => moment * omega * omega * (omega * t + phase).sin(),
            Signal::Impulse { .. } => 0.0,
            Signal::Step { amplitude, start } => {
                if t >= *start {
                    *amplitude
                } else {
                    0.0
                }
            }
            Signal::Ramp { slope, start } => {
                if t >= *start {
                    slope * (t - start)
                } else {
                    0.0
                }
            }
            Signal::Pulse {
                shape,
                amplitude,
                duration,
                start,
            } => {
                let Some(s) = pulse_time(t, *start, *duration) else {
                    return 0.0;
                };
                let u = s / duration;
                amplitude
                    * match shape {
                        PulseShape::Rectangular => 1.0,
                        PulseShape::Triangular => 1.0 - (2.0 * u - 1.0).abs(),
                        PulseShape::DecayingTriangle => 1.0 - u,
                        PulseShape::HalfSine => (std::f64::consts::PI * u).sin(),
                    }
            }
            Signal::Table { times, values } => interpolate(times, values, t),
            Signal::Periodic { shape, period, .. } => {
                if *period <= 0.0 {
                    return 0.0;
                }
                shape.at(t.rem_euclid(*period))
            }
            Signal::Sum { parts } => parts.iter().map(|p| p.at(t)).sum(),
            Signal::Scaled { factor, signal } => factor * signal.at(t),
            Signal::Expr(e) => e.at(t),
            Signal::Derivative { order, signal } => signal.derivative_of_order(*order, t),
        }
    }

    /// The harmonic components of a frequency-domain signal, each at its own frequency;
    /// `None` when any part is not frequency-domain.
    pub fn phasors(&self) -> Option<Vec<Phasor>> {
        match self {
            Signal::Harmonic {
                amplitude,
                omega,
                phase,
            } => Some(vec![Phasor {
                amplitude: *amplitude,
                omega: *omega,
                phase: *phase,
            }]),
            Signal::Unbalance {
                moment,
                omega,
                phase,
            } => Some(vec![Phasor {
                amplitude: moment * omega * omega,
                omega: *omega,
                phase: *phase,
            }]),
            Signal::Sum { parts } => {
                let mut out = Vec::new();
                for p in parts {
                    out.extend(p.phasors()?);
                }
                Some(out)
            }
            Signal::Scaled { factor, signal } => Some(
                signal
                    .phasors()?
                    .into_iter()
                    .map(|p| Phasor {
                        amplitude: p.amplitude * factor,
                        ..p
                    })
                    .collect(),
            ),
            _ => None,
        }
    }

    /// The complex amplitude (re, im) of this signal at angular frequency `w`, in the
    /// convention x(t) = Im(X e^{i w t}), i.e. amplitude * sin(w t + phase) has X =
    /// amplitude * e^{i phase}. Every frequency-domain component is evaluated at `w`: a
    /// harmonic keeps its amplitude and phase, an unbalance becomes moment * w^2.
    pub fn phasor_at(&self, w: f64) -> Option<(f64, f64)> {
        match self {
            Signal::Harmonic {
                amplitude, phase, ..
            } => Some((amplitude * phase.cos(), amplitude * phase.sin())),
            Signal::Unbalance { moment, phase, .. } => {
                let a = moment * w * w;
                Some((a * phase.cos(), a * phase.sin()))
            }
            Signal::Sum { parts } => {
                let mut acc = (0.0, 0.0);
                for p in parts {
                    let (r, i) = p.phasor_at(w)?;
                    acc.0 += r;
                    acc.1 += i;
                }
                Some(acc)
            }
            Signal::Scaled { factor, signal } => {
                let (r, i) = signal.phasor_at(w)?;
                Some((factor * r, factor * i))
            }
            _ => None,
        }
    }

    /// The impulses in the signal: (time, magnitude), each an exact velocity jump.
    pub fn impulses(&self) -> Vec<(f64, f64)> {
        match self {
            Signal::Impulse { magnitude, at } => vec![(*at, *magnitude)],
            Signal::Sum { parts } => parts.iter().flat_map(|p| p.impulses()).collect(),
            Signal::Scaled { factor, signal } => signal
                .impulses()
                .into_iter()
                .map(|(t, m)| (t, m * factor))
                .collect(),
            _ => Vec::new(),
        }
    }

    /// Every breakpoint of the signal in a run from 0 to `until`: those of `breakpoints`,
    /// the jumps and kinks inside expressions in t (found by sampling and bisection), and a
    /// periodic shape's breakpoints repeated over each period of the run.
    pub fn breakpoints_within(&self, until: f64) -> Vec<f64> {
        // A sample interval of until/20,000 resolves crossings 1e-4 of the run apart.
        const SAMPLES: usize = 20_000;
        match self {
            Signal::Expr(e) => {
                let mut out = Vec::new();
                e.breakpoints_within(until, SAMPLES, &mut out);
                out
            }
            Signal::Periodic { shape, period, .. } if *period > 0.0 => {
                let base = shape.breakpoints_within(*period);
                let repeats = ((until / period).ceil() as usize).min(100_000);
                let mut out = Vec::with_capacity(base.len() * repeats + repeats);
                for k in 0..=repeats {
                    let t0 = k as f64 * period;
                    out.push(t0);
                    out.extend(base.iter().map(|b| t0 + b));
                }
                out.retain(|t| *t <= until);
                out
            }
            Signal::Sum { parts } => parts
                .iter()
                .flat_map(|p| p.breakpoints_within(until))
                .collect(),
            Signal::Scaled { signal, .. } | Signal::Derivative { signal, .. } => {
                signal.breakpoints_within(until)
            }
            _ => self.breakpoints(),
        }
    }

    /// When the signal acts, for the forms that say so: (first time it is nonzero, last
    /// time), the last infinite for steps and ramps; `None` for signals that act at every
    /// time (harmonics, constants, expressions, tables). A sum acts from its earliest part
    /// to its latest, and is `None` when any part acts always.
    pub fn acts_within(&self) -> Option<(f64, f64)> {
        match self {
            Signal::Impulse { at, .. } => Some((*at, *at)),
            Signal::Step { start, .. } | Signal::Ramp { start, .. } => {
                Some((*start, f64::INFINITY))
            }
            Signal::Pulse {
                duration, start, ..
            } => Some((*start, start + duration)),
            Signal::Scaled { signal, .. } | Signal::Derivative { signal, .. } => {
                signal.acts_within()
            }
            Signal::Sum { parts } => parts
                .iter()
                .try_fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                    p.acts_within().map(|(c, d)| (a.min(c), b.max(d)))
                }),
            _ => None,
        }
    }

    /// Times where the signal or its slope jumps (pulse ends, steps, impulses): an
    /// integrator steps to each exactly.
    pub fn breakpoints(&self) -> Vec<f64> {
        match self {
            Signal::Impulse { at, .. } => vec![*at],
            Signal::Step { start, .. } | Signal::Ramp { start, .. } => vec![*start],
            Signal::Pulse {
                shape,
                duration,
                start,
                ..
            } => {
                let mut v = vec![*start, start + duration];
                if *shape == PulseShape::Triangular {
                    v.push(start + duration / 2.0);
                }
                v
            }
            Signal::Table { times, .. } => times.clone(),
            Signal::Sum { parts } => parts.iter().flat_map(|p| p.breakpoints()).collect(),
            Signal::Scaled { signal, .. } | Signal::Derivative { signal, .. } => {
                signal.breakpoints()
            }
            _ => Vec::new(),
        }
    }

    /// The signal's Taylor jet at `t` (value and derivatives to `taylor::ORDER`), taken on
    /// the right of `t` like `at`: a pulse's corner or a step is never differenced across.
    /// Impulses are not in it (the integrators apply them as jumps).
    pub fn jet(&self, t: f64) -> Jet {
        match self {
            Signal::Constant { value } => Jet::constant(*value),
            Signal::Harmonic {
                amplitude,
                omega,
                phase,
            } => sine_jet(*amplitude, *omega, *phase, t),
            Signal::Unbalance {
                moment,
                omega,
                phase,
            } => sine_jet(moment * omega * omega, *omega, *phase, t),
            Signal::Impulse { .. } => Jet::constant(0.0),
            Signal::Step { amplitude, start } => {
                Jet::constant(if t >= *start { *amplitude } else { 0.0 })
            }
            Signal::Ramp { slope, start } => {
                if t >= *start {
                    Jet::from_derivatives(&[slope * (t - start), *slope])
                } else {
                    Jet::constant(0.0)
                }
            }
            Signal::Pulse {
                shape,
                amplitude,
                duration,
                start,
            } => {
                let Some(s) = pulse_time(t, *start, *duration) else {
                    return Jet::constant(0.0);
                };
                let (a, d) = (*amplitude, *duration);
                match shape {
                    PulseShape::Rectangular => Jet::constant(a),
                    PulseShape::Triangular => {
                        // Rising on [0, d/2), falling from d/2 (the apex belongs to the fall).
                        let slope = if s < 0.5 * d {
                            2.0 * a / d
                        } else {
                            -2.0 * a / d
                        };
                        Jet::from_derivatives(&[self.at(t), slope])
                    }
                    PulseShape::DecayingTriangle => {
                        Jet::from_derivatives(&[a * (1.0 - s / d), -a / d])
                    }
                    PulseShape::HalfSine => sine_jet(
                        a,
                        std::f64::consts::PI / d,
                        -std::f64::consts::PI * start / d,
                        t,
                    ),
                }
            }
            Signal::Table { times, values } => table_jet(times, values, t),
            Signal::Periodic { shape, period, .. } => {
                if *period <= 0.0 {
                    return Jet::constant(0.0);
                }
                shape.jet(t.rem_euclid(*period))
            }
            Signal::Sum { parts } => parts
                .iter()
                .fold(Jet::constant(0.0), |acc, p| acc.add(&p.jet(t))),
            Signal::Scaled { factor, signal } => signal.jet(t).scale(*factor),
            Signal::Derivative { order, signal } => {
                let mut j = signal.jet(t);
                for _ in 0..*order {
                    j = j.differentiated();
                }
                j
            }
            Signal::Expr(e) => e.jet(t),
        }
    }

    /// d^order/dt^order of the signal at t, on the right of t.
    pub fn derivative_of_order(&self, order: u8, t: f64) -> f64 {
        match order {
            0 => self.at(t),
            1 => self.derivative_at(t),
            k => self.jet(t).derivative(k as usize),
        }
    }

    /// d/dt of the signal (for a support's velocity into its dampers): exact for every form
    /// (closed forms directly, the rest through its Taylor jet), on the right of t.
    pub fn derivative_at(&self, t: f64) -> f64 {
        match self {
            Signal::Constant { .. } | Signal::Step { .. } | Signal::Impulse { .. } => 0.0,
            Signal::Harmonic {
                amplitude,
                omega,
                phase,
            } => amplitude * omega * (omega * t + phase).cos(),
            Signal::Unbalance {
                moment,
                omega,
                phase,
            } => moment * omega.powi(3) * (omega * t + phase).cos(),
            Signal::Ramp { slope, start } => {
                if t >= *start {
                    *slope
                } else {
                    0.0
                }
            }
            Signal::Sum { parts } => parts.iter().map(|p| p.derivative_at(t)).sum(),
            Signal::Scaled { factor, signal } => factor * signal.derivative_at(t),
            _ => self.jet(t).derivative(1),
        }
    }

    /// Whether every coefficient of the signal, times the constant factors around it, is
    /// a finite number: `1e200 * harmonic(1e200 N, ...)` is a force of amplitude 1e400,
    /// which no later stage can use. Products inside an expression in `t` are formed only
    /// when it is sampled, so there only the constants are checked.
    pub fn coefficients_finite(&self) -> bool {
        self.finite_scaled(1.0)
    }

    fn finite_scaled(&self, f: f64) -> bool {
        let ok = |x: f64| x.is_finite() && (f * x).is_finite();
        match self {
            Signal::Constant { value } => ok(*value),
            Signal::Harmonic {
                amplitude,
                omega,
                phase,
            } => ok(*amplitude) && omega.is_finite() && phase.is_finite(),
            // The force's amplitude is moment * w^2 at the speed, and at the analysis
            // frequency in `harmonic`; at the speed it must be a number.
            Signal::Unbalance {
                moment,
                omega,
                phase,
            } => ok(*moment) && ok(moment * omega * omega) && phase.is_finite(),
            Signal::Impulse { magnitude, at } => ok(*magnitude) && at.is_finite(),
            Signal::Step { amplitude, start } => ok(*amplitude) && start.is_finite(),
            Signal::Ramp { slope, start } => ok(*slope) && start.is_finite(),
            Signal::Pulse {
                amplitude,
                duration,
                start,
                ..
            } => ok(*amplitude) && duration.is_finite() && start.is_finite(),
            Signal::Table { times, values } => {
                times.iter().all(|t| t.is_finite()) && values.iter().all(|v| ok(*v))
            }
            Signal::Periodic { shape, period, .. } => period.is_finite() && shape.finite_scaled(f),
            Signal::Sum { parts } => parts.iter().all(|p| p.finite_scaled(f)),
            Signal::Scaled { factor, signal } => ok(*factor) && signal.finite_scaled(f * factor),
            Signal::Expr(e) => e.constants_finite(),
            Signal::Derivative { signal, .. } => signal.finite_scaled(f),
        }
    }

    pub fn is_frequency_domain(&self) -> bool {
        self.phasors().is_some()
    }

    /// The value the signal settles to, for a static analysis: constants, steps and ramps'
    /// absence; `None` when the signal has no static part (harmonic, pulses).
    pub fn static_value(&self) -> Option<f64> {
        match self {
            Signal::Constant { value } => Some(*value),
            Signal::Step { amplitude, .. } => Some(*amplitude),
            Signal::Sum { parts } => {
                let vals: Vec<f64> = parts.iter().filter_map(|p| p.static_value()).collect();
                if vals.is_empty() {
                    None
                } else {
                    Some(vals.iter().sum())
                }
            }
            Signal::Scaled { factor, signal } => signal.static_value().map(|v| v * factor),
            _ => None,
        }
    }

    /// A short human name of the signal's form, for reports that list skipped inputs.
    pub fn form(&self) -> &'static str {
        match self {
            Signal::Constant { .. } => "constant",
            Signal::Harmonic { .. } => "harmonic",
            Signal::Unbalance { .. } => "unbalance",
            Signal::Impulse { .. } => "impulse",
            Signal::Step { .. } => "step",
            Signal::Ramp { .. } => "ramp",
            Signal::Pulse { .. } => "pulse",
            Signal::Table { .. } => "table",
            Signal::Periodic { .. } => "periodic",
            Signal::Sum { .. } => "sum",
            Signal::Scaled { signal, .. } => signal.form(),
            Signal::Expr(_) => "expression in t",
            Signal::Derivative { signal, .. } => signal.form(),
        }
    }
}

impl TimeExpr {
    /// The expression's Taylor jet at t, on the right of t (a kink of `abs`, `min`, `max`
    /// or a jump of `heaviside` at t itself is taken on its right side).
    pub fn jet(&self, t: f64) -> Jet {
        match self {
            TimeExpr::Const { value } => Jet::constant(*value),
            TimeExpr::Time => Jet::variable(t),
            TimeExpr::Signal { signal } => signal.jet(t),
            TimeExpr::Neg { arg } => arg.jet(t).scale(-1.0),
            TimeExpr::Binary { op, lhs, rhs } => {
                let (a, b) = (lhs.jet(t), rhs.jet(t));
                match op {
                    BinaryOpS::Add => a.add(&b),
                    BinaryOpS::Sub => a.sub(&b),
                    BinaryOpS::Mul => a.mul(&b),
                    BinaryOpS::Div => a.div(&b),
                    BinaryOpS::Pow => a.pow(&b),
                }
            }
            TimeExpr::Call { function, args } => {
                let v: Vec<Jet> = args.iter().map(|a| a.jet(t)).collect();
                let x = v.first().copied().unwrap_or(Jet::constant(0.0));
                match function {
                    Func::Sqrt => x.sqrt(),
                    Func::Sin => x.sin_cos().0,
                    Func::Cos => x.sin_cos().1,
                    Func::Tan => {
                        let (s, c) = x.sin_cos();
                        s.div(&c)
                    }
                    Func::Atan2 => x.atan2(&v.get(1).copied().unwrap_or(Jet::constant(0.0))),
                    Func::Exp => x.exp(),
                    Func::Ln => x.ln(),
                    Func::Abs => x.abs(),
                    Func::Min => v
                        .iter()
                        .copied()
                        .reduce(|a, b| if b.right_less(&a) { b } else { a })
                        .unwrap_or(x),
                    Func::Max => v
                        .iter()
                        .copied()
                        .reduce(|a, b| if a.right_less(&b) { b } else { a })
                        .unwrap_or(x),
                    // H(g) is piecewise constant; its jumps are breakpoints.
                    Func::Heaviside => Jet::constant(if x.right_sign() >= 0.0 { 1.0 } else { 0.0 }),
                }
            }
        }
    }

    /// Every time in (0, until] where the expression may jump or kink: the zeros of the
    /// arguments of `heaviside` and `abs`, the crossings of the arguments of `min` and
    /// `max`, and the breakpoints of the signals inside it. Zeros are found by sampling
    /// `samples` intervals and bisecting, so two crossings closer than until/samples can be
    /// missed (the transient self-check at half the step is there for what this misses).
    pub fn breakpoints_within(&self, until: f64, samples: usize, out: &mut Vec<f64>) {
        match self {
            TimeExpr::Const { .. } | TimeExpr::Time => {}
            TimeExpr::Signal { signal } => out.extend(signal.breakpoints_within(until)),
            TimeExpr::Neg { arg } => arg.breakpoints_within(until, samples, out),
            TimeExpr::Binary { lhs, rhs, .. } => {
                lhs.breakpoints_within(until, samples, out);
                rhs.breakpoints_within(until, samples, out);
            }
            TimeExpr::Call { function, args } => {
                for a in args {
                    a.breakpoints_within(until, samples, out);
                }
                match function {
                    Func::Heaviside | Func::Abs => {
                        if let Some(g) = args.first() {
                            out.extend(sign_changes(&|t| g.at(t), 0.0, until, samples));
                        }
                    }
                    Func::Min | Func::Max => {
                        for (i, a) in args.iter().enumerate() {
                            for b in &args[i + 1..] {
                                let d = |t: f64| a.at(t) - b.at(t);
                                out.extend(sign_changes(&d, 0.0, until, samples));
                            }
                        }
                    }
                    _ => {}
                }
            }
        }
    }

    /// Whether every constant in the expression (and every signal in it) is finite.
    fn constants_finite(&self) -> bool {
        match self {
            TimeExpr::Const { value } => value.is_finite(),
            TimeExpr::Time => true,
            TimeExpr::Signal { signal } => signal.coefficients_finite(),
            TimeExpr::Neg { arg } => arg.constants_finite(),
            TimeExpr::Binary { lhs, rhs, .. } => lhs.constants_finite() && rhs.constants_finite(),
            TimeExpr::Call { args, .. } => args.iter().all(|a| a.constants_finite()),
        }
    }

    pub fn at(&self, t: f64) -> f64 {
        match self {
            TimeExpr::Const { value } => *value,
            TimeExpr::Time => t,
            TimeExpr::Signal { signal } => signal.at(t),
            TimeExpr::Neg { arg } => -arg.at(t),
            TimeExpr::Binary { op, lhs, rhs } => {
                let (a, b) = (lhs.at(t), rhs.at(t));
                match op {
                    BinaryOpS::Add => a + b,
                    BinaryOpS::Sub => a - b,
                    BinaryOpS::Mul => a * b,
                    BinaryOpS::Div => a / b,
                    BinaryOpS::Pow => a.powf(b),
                }
            }
            TimeExpr::Call { function, args } => {
                let v: Vec<f64> = args.iter().map(|a| a.at(t)).collect();
                function.apply(&v)
            }
        }
    }
}

/// The time into a pulse at t, when t is within it (its ends included).
fn pulse_time(t: f64, start: f64, duration: f64) -> Option<f64> {
    let s = t - start;
    (duration > 0.0 && (0.0..=duration).contains(&s)).then_some(s)
}

/// amplitude * sin(omega t + phase) and its derivatives.
fn sine_jet(amplitude: f64, omega: f64, phase: f64, t: f64) -> Jet {
    let (s, c) = (omega * t + phase).sin_cos();
    let mut d = [0.0; crate::numerics::taylor::ORDER + 1];
    let mut w = amplitude;
    for (k, dk) in d.iter_mut().enumerate() {
        // d^k/dt^k sin(x) cycles sin, cos, -sin, -cos.
        *dk = w * [s, c, -s, -c][k % 4];
        w *= omega;
    }
    Jet::from_derivatives(&d)
}

/// A table's linear piece on the right of t.
fn table_jet(times: &[f64], values: &[f64], t: f64) -> Jet {
    if times.is_empty() || t < times[0] || t > times[times.len() - 1] {
        return Jet::constant(0.0);
    }
    let i = times.partition_point(|&x| x <= t);
    if i == 0 || i >= times.len() {
        return Jet::constant(interpolate(times, values, t));
    }
    let (t0, t1) = (times[i - 1], times[i]);
    let slope = if t1 > t0 {
        (values[i] - values[i - 1]) / (t1 - t0)
    } else {
        0.0
    };
    Jet::from_derivatives(&[interpolate(times, values, t), slope])
}

fn interpolate(times: &[f64], values: &[f64], t: f64) -> f64 {
    if times.is_empty() || t < times[0] || t > times[times.len() - 1] {
        return 0.0;
    }
    let i = times.partition_point(|&x| x <= t);
    if i == 0 {
        return values[0];
    }
    if i >= times.len() {
        return values[values.len() - 1];
    }
    let (t0, t1) = (times[i - 1], times[i]);
    let (v0, v1) = (values[i - 1], values[i]);
    if t1 == t0 {
        v1
    } else {
        v0 + (v1 - v0) * (t - t0) / (t1 - t0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_phasor_is_amplitude_and_phase() {
        let s = Signal::Harmonic {
            amplitude: 2.0,
            omega: 10.0,
            phase: std::f64::consts::FRAC_PI_2,
        };
        let (r, i) = s.phasor_at(99.0).unwrap();
        assert!(r.abs() < 1e-12 && (i - 2.0).abs() < 1e-12);
        assert!((s.at(0.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn unbalance_is_reevaluated_at_the_analysis_frequency() {
        let s = Signal::Unbalance {
            moment: 0.01,
            omega: 100.0,
            phase: 0.0,
        };
        assert!((s.phasor_at(50.0).unwrap().0 - 25.0).abs() < 1e-12);
    }

    #[test]
    fn pulses_and_tables() {
        let p = Signal::Pulse {
            shape: PulseShape::Triangular,
            amplitude: 4.0,
            duration: 2.0,
            start: 1.0,
        };
        assert_eq!(p.at(2.0), 4.0);
        assert_eq!(p.at(1.5), 2.0);
        assert_eq!(p.at(3.5), 0.0);
        let t = Signal::Table {
            times: vec![0.0, 1.0],
            values: vec![0.0, 10.0],
        };
        assert_eq!(t.at(0.25), 2.5);
    }
}
