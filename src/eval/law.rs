//! A force law (`law = EXPR` of a spring or damper) as evaluation hands it on: every part
//! that does not read `delta` or `rate` already folded to a quantity, the rest kept as a
//! tree with its spans. Which unit `delta` has (m, or rad between rotations) is known only
//! once the model stage has resolved the ports, so the tree's dimensions are checked there,
//! by `LawExpr::compile`, which also turns it into the numeric tape later stages evaluate.

use crate::numerics::force_law::{Func1, Func2, Op, Tape};
use crate::syntax::Span;
use crate::units::{Dim, Quantity, Ratio};
use serde::Serialize;

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LawExpr {
    pub node: LawNode,
    #[serde(skip)]
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LawNode {
    /// A part without `delta` or `rate`, evaluated (cycles already in radians).
    Const {
        value: f64,
        #[serde(skip)]
        dim: Dim,
    },
    Delta,
    Rate,
    Neg(Box<LawExpr>),
    Add(Box<LawExpr>, Box<LawExpr>),
    Sub(Box<LawExpr>, Box<LawExpr>),
    Mul(Box<LawExpr>, Box<LawExpr>),
    Div(Box<LawExpr>, Box<LawExpr>),
    /// A power with a constant, dimensionless exponent.
    Pow(Box<LawExpr>, f64),
    Call1(Func1, Box<LawExpr>),
    Call2(Func2, Box<LawExpr>, Box<LawExpr>),
}

/// A dimension error inside a law, at the part that has it.
#[derive(Clone, Debug, PartialEq)]
pub struct LawDimError {
    pub span: Span,
    pub context: String,
    pub expected: Dim,
    pub found: Dim,
}

impl LawExpr {
    /// The tape of this law with `delta` of dimension `delta` (m or rad) and `rate` of
    /// `delta`/s, its value bound to `slot` (N, or N*m between rotations); or the first
    /// part whose dimensions do not agree.
    pub fn compile(&self, delta: Dim, slot: Dim) -> Result<Tape, LawDimError> {
        let mut ops = Vec::new();
        let dim = self.emit(delta, &mut ops)?;
        let factor = Quantity::new(1.0, dim)
            .bind(slot)
            .map_err(|_| LawDimError {
                span: self.span,
                context: "a force law gives the element's tension".into(),
                expected: slot,
                found: dim,
            })?;
        if factor != 1.0 {
            ops.push(Op::Scale { factor });
        }
        Ok(Tape { ops })
    }

    fn emit(&self, delta: Dim, ops: &mut Vec<Op>) -> Result<Dim, LawDimError> {
        let mismatch = |span: Span, context: &str, expected: Dim, found: Dim| LawDimError {
            span,
            context: context.into(),
            expected,
            found,
        };
        Ok(match &self.node {
            LawNode::Const { value, dim } => {
                ops.push(Op::Const { value: *value });
                *dim
            }
            LawNode::Delta => {
                ops.push(Op::Delta);
                delta
            }
            LawNode::Rate => {
                ops.push(Op::Rate);
                delta.div(Dim::TIME)
            }
            LawNode::Neg(a) => {
                let d = a.emit(delta, ops)?;
                ops.push(Op::Neg);
                d
            }
            LawNode::Add(a, b) | LawNode::Sub(a, b) => {
                let da = a.emit(delta, ops)?;
                let db = b.emit(delta, ops)?;
                // Angles are dimensionless in a sum, as everywhere in the language.
                if !da.same_ignoring_angles(db) {
                    return Err(mismatch(
                        b.span,
                        "the terms of a sum share one unit",
                        da,
                        db,
                    ));
                }
                ops.push(if matches!(self.node, LawNode::Add(..)) {
                    Op::Add
                } else {
                    Op::Sub
                });
                da
            }
            // A constant factor (a stiffness times the deflection, a unit) is one scaling
            // step, not a constant pushed and multiplied: the tape is the inner loop of a
            // time run.
            LawNode::Mul(a, b) => match (&a.node, &b.node) {
                (LawNode::Const { value, dim }, _) => {
                    let db = b.emit(delta, ops)?;
                    ops.push(Op::Scale { factor: *value });
                    dim.mul(db)
                }
                (_, LawNode::Const { value, dim }) => {
                    let da = a.emit(delta, ops)?;
                    ops.push(Op::Scale { factor: *value });
                    da.mul(*dim)
                }
                _ => {
                    let da = a.emit(delta, ops)?;
                    let db = b.emit(delta, ops)?;
                    ops.push(Op::Mul);
                    da.mul(db)
                }
            },
            LawNode::Div(a, b) => {
                let da = a.emit(delta, ops)?;
                if let LawNode::Const { value, dim } = &b.node {
                    ops.push(Op::Scale {
                        factor: 1.0 / value,
                    });
                    return Ok(da.div(*dim));
                }
                let db = b.emit(delta, ops)?;
                ops.push(Op::Div);
                da.div(db)
            }
            LawNode::Pow(a, p) => {
                let da = a.emit(delta, ops)?;
                ops.push(Op::Pow { exponent: *p });
                if da.is_none() {
                    Dim::NONE
                } else {
                    match super::evaluator::to_ratio(*p) {
                        Some(r) => da.pow(r),
                        None => {
                            return Err(mismatch(
                                self.span,
                                "a quantity with a unit takes only a rational exponent",
                                Dim::NONE,
                                da,
                            ))
                        }
                    }
                }
            }
            LawNode::Call1(f, a) => {
                let da = a.emit(delta, ops)?;
                let (slot, out) = match f {
                    Func1::Sin | Func1::Cos | Func1::Tan => (Some(Dim::RADIAN), Dim::NONE),
                    Func1::Exp | Func1::Ln => (Some(Dim::NONE), Dim::NONE),
                    Func1::Sqrt => (None, da.pow(Ratio::new(1, 2).unwrap_or(Ratio::ONE))),
                    Func1::Abs => (None, da),
                    Func1::Heaviside => (None, Dim::NONE),
                };
                if let Some(slot) = slot {
                    let factor = Quantity::new(1.0, da).bind(slot).map_err(|_| {
                        let what = if slot == Dim::RADIAN {
                            "the argument of a trigonometric function (an angle)"
                        } else {
                            "the argument of `exp`/`ln` (a plain number)"
                        };
                        mismatch(a.span, what, slot, da)
                    })?;
                    if factor != 1.0 {
                        ops.push(Op::Scale { factor });
                    }
                }
                ops.push(Op::Call1 { function: *f });
                out
            }
            LawNode::Call2(f, a, b) => {
                let da = a.emit(delta, ops)?;
                let db = b.emit(delta, ops)?;
                if !da.same_ignoring_angles(db) {
                    return Err(mismatch(
                        b.span,
                        "the arguments of `min`, `max` and `atan2` share one unit",
                        da,
                        db,
                    ));
                }
                ops.push(Op::Call2 { function: *f });
                if *f == Func2::Atan2 {
                    Dim::RADIAN
                } else {
                    da
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(node: LawNode) -> LawExpr {
        LawExpr {
            node,
            span: Span::new(0, 1),
        }
    }
    fn k(value: f64, dim: Dim) -> LawExpr {
        at(LawNode::Const { value, dim })
    }

    #[test]
    fn a_cubic_law_checks_in_newtons_between_translations_only() {
        // 1000 N/m * delta + 4000 N/m^3 * delta^3
        let n_per_m = Dim::FORCE.div(Dim::LENGTH);
        let n_per_m3 = Dim::FORCE.div(Dim::LENGTH.pow(Ratio::new(3, 1).unwrap_or(Ratio::ONE)));
        let law = at(LawNode::Add(
            Box::new(at(LawNode::Mul(
                Box::new(k(1000.0, n_per_m)),
                Box::new(at(LawNode::Delta)),
            ))),
            Box::new(at(LawNode::Mul(
                Box::new(k(4000.0, n_per_m3)),
                Box::new(at(LawNode::Pow(Box::new(at(LawNode::Delta)), 3.0))),
            ))),
        ));
        let tape = law.compile(Dim::LENGTH, Dim::FORCE).expect("checks");
        let f = tape.eval(0.2, 0.0);
        assert!((f.v - (200.0 + 32.0)).abs() < 1e-12);
        // Between rotations delta is in rad, and the sum no longer has one unit.
        let moment = Dim::FORCE.mul(Dim::LENGTH);
        assert!(law.compile(Dim::RADIAN, moment).is_err());
    }
}
