//! Time functions (forcing and support motion) as evaluated values.
//!
//! A signal is built by the evaluator with every parameter already folded to a number, so
//! later stages can sample it at any time, or take its frequency-domain form, without
//! reaching back into evaluation. All numbers are SI; angular frequencies are rad/s and
//! phases rad.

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
                let s = t - start;
                if s < 0.0 || s > *duration || *duration <= 0.0 {
                    return 0.0;
                }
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
            Signal::Scaled { signal, .. } => signal.breakpoints(),
            _ => Vec::new(),
        }
    }

    /// d/dt of the signal (for a support's velocity into its dampers): exact for the
    /// closed forms, a central difference otherwise.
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
            _ => {
                let h = 1e-7 * t.abs().max(1e-3);
                (self.at(t + h) - self.at(t - h)) / (2.0 * h)
            }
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
        }
    }
}

impl TimeExpr {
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
