//! Force laws of nonlinear springs and dampers: f(delta, rate), the element's tension, with
//! its exact partial derivatives (forward-mode automatic differentiation), for time
//! integration, Newton's equilibrium and the linearization. Every number is SI.

use super::taylor::Jet;
use serde::Serialize;

/// One force law.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "law", rename_all = "snake_case")]
pub enum Law {
    /// f = k delta + k3 delta^3 (hardening for k3 > 0, softening for k3 < 0).
    Cubic { k: f64, k3: f64 },
    /// A stop: f = k (delta - gap) beyond +gap, k (delta + gap) beyond -gap, 0 between; one
    /// side only when `side` says so.
    Gap { k: f64, gap: f64, side: GapSide },
    /// Any expression in delta and rate, as a tape.
    Expr(Tape),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GapSide {
    Both,
    Positive,
    Negative,
}

/// A value and its partial derivatives with respect to delta and rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    pub v: f64,
    pub dd: f64,
    pub dr: f64,
}

impl Dual {
    pub const fn constant(v: f64) -> Dual {
        Dual {
            v,
            dd: 0.0,
            dr: 0.0,
        }
    }
    fn chain(self, v: f64, dv: f64) -> Dual {
        Dual {
            v,
            dd: dv * self.dd,
            dr: dv * self.dr,
        }
    }
    fn scaled(self, s: f64) -> Dual {
        Dual {
            v: self.v * s,
            dd: self.dd * s,
            dr: self.dr * s,
        }
    }
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            dd: self.dd + o.dd,
            dr: self.dr + o.dr,
        }
    }
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            dd: self.dd * o.v + self.v * o.dd,
            dr: self.dr * o.v + self.v * o.dr,
        }
    }
    fn div(self, o: Dual) -> Dual {
        let q = self.v / o.v;
        Dual {
            v: q,
            dd: (self.dd - q * o.dd) / o.v,
            dr: (self.dr - q * o.dr) / o.v,
        }
    }
    /// self^p for a constant p: d(x^p) = p x^(p-1) dx; integer powers by `powi`, so a
    /// negative base with an integer exponent stays real.
    fn powf(self, p: f64) -> Dual {
        if p == 0.0 {
            return Dual::constant(1.0);
        }
        let (v, dv) = if p == 2.0 {
            (self.v * self.v, 2.0 * self.v)
        } else if p == 3.0 {
            let x2 = self.v * self.v;
            (x2 * self.v, 3.0 * x2)
        } else if p.fract() == 0.0 && p.abs() < 64.0 {
            let n = p as i32;
            let below = self.v.powi(n - 1);
            (below * self.v, p * below)
        } else {
            (self.v.powf(p), p * self.v.powf(p - 1.0))
        };
        self.chain(v, dv)
    }
}

/// A function a law may call.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Func1 {
    Sqrt,
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Abs,
    Heaviside,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Func2 {
    Min,
    Max,
    Atan2,
}

/// One step of a tape, on a stack of duals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Op {
    Const {
        value: f64,
    },
    Delta,
    Rate,
    Neg,
    Add,
    Sub,
    Mul,
    Div,
    /// The top to a constant power.
    Pow {
        exponent: f64,
    },
    /// The top times a constant (a unit factor).
    Scale {
        factor: f64,
    },
    Call1 {
        function: Func1,
    },
    Call2 {
        function: Func2,
    },
}

/// A law as postfix operations: evaluated with a small stack, no allocation after the first
/// call (`Tape::eval` takes the caller's stack).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Tape {
    pub ops: Vec<Op>,
}

impl Tape {
    /// f and its partials at (delta, rate); `stack` is scratch space the caller keeps
    /// (a short tape, every law a user writes, runs on a stack array instead: this is the
    /// inner loop of a nonlinear time run).
    pub fn eval_with(&self, delta: f64, rate: f64, stack: &mut Vec<Dual>) -> Dual {
        // Two sizes, so the common short law does not clear a long array on every call.
        if self.ops.len() <= 8 {
            let mut buf = [Dual::constant(0.0); 8];
            return run_tape(&self.ops, delta, rate, &mut buf);
        }
        if self.ops.len() <= 32 {
            let mut buf = [Dual::constant(0.0); 32];
            return run_tape(&self.ops, delta, rate, &mut buf);
        }
        stack.clear();
        stack.resize(self.ops.len(), Dual::constant(0.0));
        run_tape(&self.ops, delta, rate, stack)
    }

    pub fn eval(&self, delta: f64, rate: f64) -> Dual {
        self.eval_with(delta, rate, &mut Vec::with_capacity(self.ops.len()))
    }

    /// The tape's Taylor jet with delta = `d` and rate = 0.
    pub fn jet_at_rest(&self, d: Jet) -> Jet {
        let mut stack: Vec<Jet> = Vec::with_capacity(self.ops.len());
        let nan = Jet::constant(f64::NAN);
        for op in &self.ops {
            match *op {
                Op::Const { value } => stack.push(Jet::constant(value)),
                Op::Delta => stack.push(d),
                Op::Rate => stack.push(Jet::constant(0.0)),
                Op::Neg | Op::Scale { .. } | Op::Pow { .. } | Op::Call1 { .. } => {
                    let Some(x) = stack.last_mut() else {
                        return nan;
                    };
                    *x = match *op {
                        Op::Neg => x.scale(-1.0),
                        Op::Scale { factor } => x.scale(factor),
                        Op::Pow { exponent } => x.pow(&Jet::constant(exponent)),
                        Op::Call1 { function } => match function {
                            Func1::Sqrt => x.sqrt(),
                            Func1::Sin => x.sin_cos().0,
                            Func1::Cos => x.sin_cos().1,
                            Func1::Tan => {
                                let (s, c) = x.sin_cos();
                                s.div(&c)
                            }
                            Func1::Exp => x.exp(),
                            Func1::Ln => x.ln(),
                            Func1::Abs => x.abs(),
                            Func1::Heaviside => {
                                Jet::constant(if x.right_sign() >= 0.0 { 1.0 } else { 0.0 })
                            }
                        },
                        _ => nan,
                    };
                }
                Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Call2 { .. } => {
                    let (Some(b), Some(a)) = (stack.pop(), stack.pop()) else {
                        return nan;
                    };
                    stack.push(match *op {
                        Op::Add => a.add(&b),
                        Op::Sub => a.sub(&b),
                        Op::Mul => a.mul(&b),
                        Op::Div => a.div(&b),
                        Op::Call2 { function } => match function {
                            Func2::Min => {
                                if b.right_less(&a) {
                                    b
                                } else {
                                    a
                                }
                            }
                            Func2::Max => {
                                if a.right_less(&b) {
                                    b
                                } else {
                                    a
                                }
                            }
                            Func2::Atan2 => a.atan2(&b),
                        },
                        _ => nan,
                    });
                }
            }
        }
        if stack.len() == 1 {
            stack[0]
        } else {
            nan
        }
    }

    /// Whether the law reads `rate` (a damper-like law) and `delta`.
    pub fn reads(&self) -> (bool, bool) {
        let d = self.ops.iter().any(|o| matches!(o, Op::Delta));
        let r = self.ops.iter().any(|o| matches!(o, Op::Rate));
        (d, r)
    }
}

/// The tape on `buf` (at least as long as the tape, so no operation can overflow it).
fn run_tape(ops: &[Op], delta: f64, rate: f64, buf: &mut [Dual]) -> Dual {
    let nan = Dual::constant(f64::NAN);
    let mut top = 0usize;
    for op in ops {
        match *op {
            Op::Const { .. } | Op::Delta | Op::Rate => {
                let Some(slot) = buf.get_mut(top) else {
                    return nan;
                };
                *slot = match *op {
                    Op::Const { value } => Dual::constant(value),
                    Op::Delta => Dual {
                        v: delta,
                        dd: 1.0,
                        dr: 0.0,
                    },
                    _ => Dual {
                        v: rate,
                        dd: 0.0,
                        dr: 1.0,
                    },
                };
                top += 1;
            }
            Op::Neg | Op::Scale { .. } | Op::Pow { .. } | Op::Call1 { .. } => {
                if top == 0 {
                    return nan;
                }
                let x = &mut buf[top - 1];
                *x = match *op {
                    Op::Neg => x.scaled(-1.0),
                    Op::Scale { factor } => x.scaled(factor),
                    Op::Pow { exponent } => x.powf(exponent),
                    Op::Call1 { function } => call1(function, *x),
                    _ => nan,
                };
            }
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Call2 { .. } => {
                if top < 2 {
                    return nan;
                }
                let (a, b) = (buf[top - 2], buf[top - 1]);
                top -= 1;
                buf[top - 1] = match *op {
                    Op::Add => a.add(b),
                    Op::Sub => a.add(b.scaled(-1.0)),
                    Op::Mul => a.mul(b),
                    Op::Div => a.div(b),
                    Op::Call2 { function } => call2(function, a, b),
                    _ => nan,
                };
            }
        }
    }
    // A well-formed tape leaves one value; anything else is NaN, which every caller
    // treats as a failed evaluation.
    if top == 1 {
        buf[0]
    } else {
        nan
    }
}

/// A kink of abs or heaviside at 0 takes the mean of the two one-sided slopes, so the
/// linearization at a kink is the central difference (language rule 22).
fn call1(f: Func1, x: Dual) -> Dual {
    match f {
        Func1::Sqrt => {
            let s = x.v.sqrt();
            x.chain(s, 0.5 / s)
        }
        Func1::Sin => x.chain(x.v.sin(), x.v.cos()),
        Func1::Cos => x.chain(x.v.cos(), -x.v.sin()),
        Func1::Tan => {
            let t = x.v.tan();
            x.chain(t, 1.0 + t * t)
        }
        Func1::Exp => {
            let e = x.v.exp();
            x.chain(e, e)
        }
        Func1::Ln => x.chain(x.v.ln(), 1.0 / x.v),
        Func1::Abs => {
            let s = if x.v > 0.0 {
                1.0
            } else if x.v < 0.0 {
                -1.0
            } else {
                0.0
            };
            x.chain(x.v.abs(), s)
        }
        // H(0) = 1 as the language fixes it; its derivative is 0 away from the jump.
        Func1::Heaviside => Dual::constant(if x.v >= 0.0 { 1.0 } else { 0.0 }),
    }
}

fn call2(f: Func2, a: Dual, b: Dual) -> Dual {
    match f {
        Func2::Min | Func2::Max => {
            let pick_a = if f == Func2::Min {
                a.v < b.v
            } else {
                a.v > b.v
            };
            if a.v == b.v {
                Dual {
                    v: a.v,
                    dd: 0.5 * (a.dd + b.dd),
                    dr: 0.5 * (a.dr + b.dr),
                }
            } else if pick_a {
                a
            } else {
                b
            }
        }
        Func2::Atan2 => {
            // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
            let r2 = a.v * a.v + b.v * b.v;
            Dual {
                v: a.v.atan2(b.v),
                dd: (b.v * a.dd - a.v * b.dd) / r2,
                dr: (b.v * a.dr - a.v * b.dr) / r2,
            }
        }
    }
}

impl Law {
    /// The tension and its partials at (delta, rate). At a stop's contact point (|delta| =
    /// gap) the slope is the mean of the two sides: the central difference rule 22 names.
    pub fn eval(&self, delta: f64, rate: f64, stack: &mut Vec<Dual>) -> Dual {
        match self {
            Law::Cubic { k, k3 } => Dual {
                v: k * delta + k3 * delta * delta * delta,
                dd: k + 3.0 * k3 * delta * delta,
                dr: 0.0,
            },
            Law::Gap { k, gap, side } => {
                let pos = *side != GapSide::Negative;
                let neg = *side != GapSide::Positive;
                let (v, dd) = if pos && delta > *gap {
                    (k * (delta - gap), *k)
                } else if neg && delta < -gap {
                    (k * (delta + gap), *k)
                } else if (pos && delta == *gap) || (neg && delta == -gap) {
                    (0.0, 0.5 * k)
                } else {
                    (0.0, 0.0)
                };
                Dual { v, dd, dr: 0.0 }
            }
            Law::Expr(t) => t.eval_with(delta, rate, stack),
        }
    }

    /// The deflections at which the law changes branch (a stop's contacts): the events a
    /// time integration locates so that no step straddles a kink.
    pub fn kinks(&self) -> Vec<f64> {
        match self {
            Law::Gap { gap, side, .. } => match side {
                GapSide::Both => vec![-gap, *gap],
                GapSide::Positive => vec![*gap],
                GapSide::Negative => vec![-gap],
            },
            _ => Vec::new(),
        }
    }

    /// The Taylor jet in delta about `delta` at rest (rate = 0): exact higher derivatives
    /// (the Lindstedt-Poincare coefficients need f'' and f'''). A stop's jet is its branch's
    /// on the right of `delta`.
    pub fn jet_at_rest(&self, delta: f64) -> Jet {
        let d = Jet::variable(delta);
        match self {
            Law::Cubic { k, k3 } => d.scale(*k).add(&d.mul(&d).mul(&d).scale(*k3)),
            Law::Gap { k, gap, side } => {
                let pos = *side != GapSide::Negative;
                let neg = *side != GapSide::Positive;
                if pos && delta >= *gap {
                    d.sub(&Jet::constant(*gap)).scale(*k)
                } else if neg && delta < -gap {
                    d.add(&Jet::constant(*gap)).scale(*k)
                } else {
                    Jet::constant(0.0)
                }
            }
            Law::Expr(t) => t.jet_at_rest(d),
        }
    }

    /// Whether the law depends on the rate (a damper-like law).
    pub fn reads_rate(&self) -> bool {
        match self {
            Law::Expr(t) => t.reads().1,
            _ => false,
        }
    }

    /// The potential energy at deflection delta when the law does not read the rate:
    /// integral of f from 0 to delta (closed forms for the cubic and the stop; 16-point
    /// Gauss-Legendre on [0, delta] for an expression, split at 0 of no use since f is
    /// smooth or its kinks are few).
    pub fn energy(&self, delta: f64, stack: &mut Vec<Dual>) -> f64 {
        match self {
            Law::Cubic { k, k3 } => 0.5 * k * delta * delta + 0.25 * k3 * delta.powi(4),
            Law::Gap { k, gap, side } => {
                let pos = *side != GapSide::Negative;
                let neg = *side != GapSide::Positive;
                if pos && delta > *gap {
                    0.5 * k * (delta - gap).powi(2)
                } else if neg && delta < -gap {
                    0.5 * k * (delta + gap).powi(2)
                } else {
                    0.0
                }
            }
            Law::Expr(t) => {
                // Composite Gauss-Legendre (3 points on 64 panels): exact to round-off for
                // polynomials to degree 5 and accurate for the smooth laws users write.
                const X: [f64; 3] = [-0.774_596_669_241_483_4, 0.0, 0.774_596_669_241_483_4];
                const W: [f64; 3] = [5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0];
                let panels = 64;
                let h = delta / panels as f64;
                let mut sum = 0.0;
                for p in 0..panels {
                    let mid = (p as f64 + 0.5) * h;
                    for (x, w) in X.iter().zip(&W) {
                        sum += w * t.eval_with(mid + 0.5 * h * x, 0.0, stack).v;
                    }
                }
                0.5 * h * sum
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tape(ops: &[Op]) -> Tape {
        Tape { ops: ops.to_vec() }
    }

    #[test]
    fn a_tape_gives_the_law_and_its_exact_partials() {
        // f = 2000 delta + 6000 delta^3 + 0.5 rate |rate|
        let t = tape(&[
            Op::Const { value: 2000.0 },
            Op::Delta,
            Op::Mul,
            Op::Const { value: 6000.0 },
            Op::Delta,
            Op::Pow { exponent: 3.0 },
            Op::Mul,
            Op::Add,
            Op::Const { value: 0.5 },
            Op::Rate,
            Op::Mul,
            Op::Rate,
            Op::Call1 {
                function: Func1::Abs,
            },
            Op::Mul,
            Op::Add,
        ]);
        let (d, r) = (-0.03, -1.5);
        let f = t.eval(d, r);
        let exact = 2000.0 * d + 6000.0 * d * d * d + 0.5 * r * r.abs();
        assert!((f.v - exact).abs() < 1e-12 * exact.abs());
        assert!((f.dd - (2000.0 + 18000.0 * d * d)).abs() < 1e-9);
        assert!((f.dr - r.abs()).abs() < 1e-12);
        assert_eq!(t.reads(), (true, true));
    }

    #[test]
    fn a_stop_has_its_branches_and_the_mean_slope_at_contact() {
        let l = Law::Gap {
            k: 1000.0,
            gap: 0.01,
            side: GapSide::Both,
        };
        let s = &mut Vec::new();
        assert_eq!(l.eval(0.005, 0.0, s).v, 0.0);
        assert!((l.eval(0.02, 0.0, s).v - 10.0).abs() < 1e-12);
        assert!((l.eval(-0.02, 0.0, s).v + 10.0).abs() < 1e-12);
        assert_eq!(l.eval(0.01, 0.0, s).dd, 500.0);
        let one = Law::Gap {
            k: 1000.0,
            gap: 0.01,
            side: GapSide::Positive,
        };
        assert_eq!(one.eval(-0.02, 0.0, s).v, 0.0);
        assert_eq!(one.kinks(), vec![0.01]);
    }

    #[test]
    fn energy_is_the_integral_of_the_law() {
        let s = &mut Vec::new();
        let cubic = Law::Cubic {
            k: 1000.0,
            k3: 4000.0,
        };
        let e = cubic.energy(0.2, s);
        assert!((e - (500.0 * 0.04 + 1000.0 * 0.0016)).abs() < 1e-12);
        let t = Law::Expr(tape(&[
            Op::Const { value: 1000.0 },
            Op::Delta,
            Op::Mul,
            Op::Const { value: 4000.0 },
            Op::Delta,
            Op::Pow { exponent: 3.0 },
            Op::Mul,
            Op::Add,
        ]));
        assert!((t.energy(0.2, s) - e).abs() < 1e-12 * e);
        assert!((t.energy(-0.2, s) - e).abs() < 1e-12 * e);
    }

    #[test]
    fn a_malformed_tape_is_nan_not_a_panic() {
        let t = tape(&[Op::Add]);
        assert!(t.eval(1.0, 0.0).v.is_nan());
        assert!(tape(&[]).eval(1.0, 0.0).v.is_nan());
    }
}
