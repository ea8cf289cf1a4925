//! `law = EXPR` of a spring or damper: the expression with `delta` and `rate` bound
//! (language rule 20). Every part that reads neither is evaluated here like any value; the
//! rest stays a tree (`LawExpr`) whose units the model stage checks once it knows whether
//! `delta` is a length or an angle.

use super::{Evaluator, R};
use crate::eval::error::{EvalError, EvalWarning};
use crate::eval::law::{LawExpr, LawNode};
use crate::eval::program::Value;
use crate::eval::signal::Func;
use crate::numerics::force_law::{Func1, Func2};
use crate::syntax::ast::{BinaryOp, Expr, ExprKind};
use crate::units::Dim;

/// The names a law binds.
const LAW_VARS: [(&str, &str); 2] = [("delta", "deflection"), ("rate", "deflection rate")];

/// Whether `e` reads `delta` or `rate` anywhere.
fn reads_law_vars(e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Name(id) => LAW_VARS.iter().any(|(n, _)| *n == id.text),
        ExprKind::Neg(a) => reads_law_vars(a),
        ExprKind::Binary { lhs, rhs, .. } => reads_law_vars(lhs) || reads_law_vars(rhs),
        ExprKind::Call { args, .. } => args.iter().any(|a| reads_law_vars(&a.value)),
        ExprKind::Field { base, .. } => reads_law_vars(base),
        ExprKind::Index { base, index } => reads_law_vars(base) || reads_law_vars(index),
        ExprKind::List(items) => items.iter().any(reads_law_vars),
        ExprKind::Number { .. }
        | ExprKind::Time
        | ExprKind::Str(_)
        | ExprKind::Port(_)
        | ExprKind::Condition(_) => false,
    }
}

/// The law's form of one of the language's functions (`Func`, the one list of names): one
/// argument, or two.
fn law_function(f: Func) -> (Option<Func1>, Option<Func2>) {
    match f {
        Func::Sqrt => (Some(Func1::Sqrt), None),
        Func::Sin => (Some(Func1::Sin), None),
        Func::Cos => (Some(Func1::Cos), None),
        Func::Tan => (Some(Func1::Tan), None),
        Func::Exp => (Some(Func1::Exp), None),
        Func::Ln => (Some(Func1::Ln), None),
        Func::Abs => (Some(Func1::Abs), None),
        Func::Heaviside => (Some(Func1::Heaviside), None),
        Func::Min => (None, Some(Func2::Min)),
        Func::Max => (None, Some(Func2::Max)),
        Func::Atan2 => (None, Some(Func2::Atan2)),
    }
}

impl Evaluator<'_> {
    /// The law of an element's `law` key.
    pub(super) fn law_expr(&mut self, e: &Expr) -> R<LawExpr> {
        if !reads_law_vars(e) {
            return self.law_constant(e);
        }
        let node = match &e.kind {
            ExprKind::Name(id) => {
                let Some((_, what)) = LAW_VARS.iter().find(|(n, _)| *n == id.text) else {
                    return self.law_constant(e);
                };
                if self.let_index.contains_key(id.text.as_str())
                    || self.element_index.contains_key(id.text.as_str())
                {
                    self.warnings.push(EvalWarning::LawShadows {
                        span: id.span,
                        name: id.text.clone(),
                        what: (*what).into(),
                    });
                }
                if id.text == "delta" {
                    LawNode::Delta
                } else {
                    LawNode::Rate
                }
            }
            ExprKind::Neg(a) => LawNode::Neg(Box::new(self.law_expr(a)?)),
            ExprKind::Binary { op, lhs, rhs } => {
                if *op == BinaryOp::Pow {
                    if reads_law_vars(rhs) {
                        return self.err(EvalError::Argument {
                            span: rhs.span,
                            message: "an exponent in a law is a constant".into(),
                            label: "reads `delta` or `rate`".into(),
                            help: Some("e.g. `delta^3`, or `exp(delta / 1 mm)`".into()),
                        });
                    }
                    let p = self.law_constant(rhs)?;
                    let LawNode::Const { value, dim } = p.node else {
                        return Err(super::Reported);
                    };
                    if !dim.same_ignoring_angles(Dim::NONE) {
                        return self.mismatch(rhs.span, "an exponent", Dim::NONE, dim);
                    }
                    LawNode::Pow(Box::new(self.law_expr(lhs)?), value)
                } else {
                    let (a, b) = (Box::new(self.law_expr(lhs)?), Box::new(self.law_expr(rhs)?));
                    match op {
                        BinaryOp::Add => LawNode::Add(a, b),
                        BinaryOp::Sub => LawNode::Sub(a, b),
                        BinaryOp::Mul => LawNode::Mul(a, b),
                        _ => LawNode::Div(a, b),
                    }
                }
            }
            ExprKind::Call { function, args } => {
                let (one, two) = Func::from_name(&function.text).map_or((None, None), law_function);
                if args.iter().any(|a| a.name.is_some()) {
                    return self.err(EvalError::Argument {
                        span: e.span,
                        message: format!("`{}` takes its arguments in order", function.text),
                        label: "a named argument".into(),
                        help: None,
                    });
                }
                match (one, two) {
                    (Some(f), _) if args.len() == 1 => {
                        LawNode::Call1(f, Box::new(self.law_expr(&args[0].value)?))
                    }
                    (_, Some(Func2::Atan2)) if args.len() == 2 => LawNode::Call2(
                        Func2::Atan2,
                        Box::new(self.law_expr(&args[0].value)?),
                        Box::new(self.law_expr(&args[1].value)?),
                    ),
                    // min and max of several: folded pairwise, left to right.
                    (_, Some(f)) if f != Func2::Atan2 && !args.is_empty() => {
                        let mut acc = self.law_expr(&args[0].value)?;
                        for a in &args[1..] {
                            let b = self.law_expr(&a.value)?;
                            acc = LawExpr {
                                node: LawNode::Call2(f, Box::new(acc), Box::new(b)),
                                span: e.span,
                            };
                        }
                        return Ok(acc);
                    }
                    (Some(_), _) | (_, Some(_)) => {
                        return self.err(EvalError::Argument {
                            span: e.span,
                            message: format!(
                                "`{}` takes {} here",
                                function.text,
                                if two == Some(Func2::Atan2) {
                                    "2 arguments"
                                } else if two.is_some() {
                                    "1 or more arguments"
                                } else {
                                    "1 argument"
                                }
                            ),
                            label: format!("{} given", args.len()),
                            help: None,
                        })
                    }
                    (None, None) => {
                        return self.err(EvalError::Argument {
                            span: function.span,
                            message: format!(
                                "`{}` cannot take `delta` or `rate` in a law",
                                function.text
                            ),
                            label: "not a function of the deflection".into(),
                            help: Some(
                                "a law combines `delta` and `rate` with + - * / ^ and sqrt, \
                                 sin, cos, tan, exp, ln, abs, heaviside, min, max, atan2"
                                    .into(),
                            ),
                        })
                    }
                }
            }
            _ => {
                return self.err(EvalError::Argument {
                    span: e.span,
                    message: "a law is an expression in `delta` and `rate`".into(),
                    label: "not a number".into(),
                    help: Some("e.g. `law = 1000 N/m * delta + 4000 N/m^3 * delta^3`".into()),
                })
            }
        };
        Ok(LawExpr { node, span: e.span })
    }

    /// A part of a law without `delta` or `rate`: an ordinary value, which must be a
    /// constant (a law may not use `t`, rule 20).
    fn law_constant(&mut self, e: &Expr) -> R<LawExpr> {
        match self.expr(e)? {
            Value::Quantity(q) => {
                let q = q.cycles_to_radians();
                Ok(LawExpr {
                    node: LawNode::Const {
                        value: q.value,
                        dim: q.dim,
                    },
                    span: e.span,
                })
            }
            Value::Signal(_) => self.err(EvalError::Argument {
                span: e.span,
                message: "a force law may not depend on time".into(),
                label: "a function of `t`".into(),
                help: Some(
                    "a law reads only `delta` and `rate`; a time-varying force is a `force` element"
                        .into(),
                ),
            }),
            v => self.not_numeric(e.span, &v),
        }
    }
}
