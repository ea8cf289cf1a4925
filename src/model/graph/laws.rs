//! Nonlinear springs and dampers (language rules 20 and 21): `cubic` (f = k delta + k3
//! delta^3), `gap` (a stop, one side or both), and `law = EXPR` in `delta` and `rate`.
//! Each becomes a `ForceLaw` on the element's deflection; none stamps K or C, since its
//! stiffness depends on where it is (the linear analyses take the tangent at the static
//! equilibrium).

use super::*;

impl Builder<'_> {
    /// Whether a spring or damper is nonlinear: it has a `law`, `cubic` or `gap` key (or a
    /// stop's `side`, an error without its `gap`).
    pub(super) fn is_nonlinear(e: &ElementDef) -> bool {
        !e.laws.is_empty()
            || e.param("cubic").is_some()
            || e.param("gap").is_some()
            || e.word("side").is_some()
    }

    /// The force law of a nonlinear spring or damper between ports of kind `ck`.
    pub(super) fn force_law(
        &mut self,
        e: &ElementDef,
        ck: CoordKind,
        delta: Lin,
        ends: (String, String),
    ) {
        let name = e.name.text.clone();
        let word = e.kind.word();
        let rot = ck == CoordKind::Rotation;
        let tension = if rot {
            Dim::new(1, 2, -2, 0)
        } else {
            Dim::FORCE
        };
        let deflection = if rot { Dim::RADIAN } else { Dim::LENGTH };
        let conflict = |this: &mut Self, span: Span, message: String, help: &str| {
            this.errors.push(ModelError::Law {
                span,
                message,
                label: "here".into(),
                help: Some(help.into()),
            });
        };
        let side_word = e.word("side");
        if let Some((_, law)) = e.laws.first() {
            // A law is the whole force: nothing else of a linear spring goes with it.
            let extra = [
                e.value.as_ref().map(|v| ("a value", v.span)),
                e.param("cubic").map(|v| ("`cubic`", v.span)),
                e.param("gap").map(|v| ("`gap`", v.span)),
                e.param("loss").map(|v| ("`loss`", v.span)),
                side_word.map(|w| ("`side`", w.span)),
            ];
            if let Some((what, span)) = extra.into_iter().flatten().next() {
                conflict(
                    self,
                    span,
                    format!("{word} `{name}` has a `law`, so it takes no {what}"),
                    "a law gives the whole tension; write the linear part inside it, \
                     e.g. `law = 1000 N/m * delta + 4000 N/m^3 * delta^3`",
                );
                return;
            }
            let tape = match law.value.compile(deflection, tension) {
                Ok(t) => t,
                Err(d) => {
                    self.errors.push(ModelError::Mismatch {
                        span: d.span,
                        context: d.context,
                        expected: crate::eval::unit_label(d.expected),
                        found: crate::eval::unit_label(d.found),
                        help: Some(format!(
                            "inside a law `delta` is in {} and `rate` in {}/s here (the \
                             element joins {}), and the law gives {}",
                            crate::eval::unit_label(deflection),
                            crate::eval::unit_label(deflection),
                            if rot { "rotations" } else { "translations" },
                            crate::eval::unit_label(tension),
                        )),
                    });
                    return;
                }
            };
            self.push_law(e, ck, delta, ends, Law::Expr(tape), law.span);
            return;
        }
        // `cubic` or `gap` on a spring with its linear stiffness as its value.
        let (cubic, gap) = (e.param("cubic"), e.param("gap"));
        if let (Some(_), Some(g)) = (cubic, gap) {
            conflict(
                self,
                g.span,
                format!("spring `{name}` has both `cubic` and `gap`"),
                "a spring is either a cubic spring or a stop; write a `law` for anything else",
            );
            return;
        }
        if let (Some(w), None) = (side_word, gap) {
            conflict(
                self,
                w.span,
                format!("`side` belongs to a stop, and spring `{name}` has no `gap`"),
                "e.g. `spring s = 1e5 N/m between ground and m { gap = 2 mm, side = positive }`",
            );
            return;
        }
        let slot = if rot {
            Dim::new(1, 2, -2, -1)
        } else {
            Dim::new(1, 0, -2, 0)
        };
        let Some(v) = &e.value else {
            self.missing_value(e, "stiffness", "2 kN/m");
            return;
        };
        let what = if rot {
            "a torsional stiffness"
        } else {
            "a stiffness"
        };
        let Ok(k) = self.bind(v, slot, what) else {
            return;
        };
        if let Some(loss) = e.param("loss") {
            conflict(
                self,
                loss.span,
                format!("spring `{name}` is nonlinear, and a loss factor is linear only"),
                "a loss factor is a hysteretic damping in the frequency domain; give a damper beside the spring instead",
            );
            return;
        }
        if let Some(c3) = cubic {
            let slot3 = if rot {
                Dim::new(1, 2, -2, -3)
            } else {
                Dim::new(1, -2, -2, 0)
            };
            let Ok(k3) = self.bind(c3, slot3, "a cubic stiffness") else {
                return;
            };
            self.push_law(e, ck, delta, ends, Law::Cubic { k, k3 }, v.span);
            return;
        }
        if let Some(g) = gap {
            let Ok(gv) = self.bind(g, deflection, "a gap") else {
                return;
            };
            if gv.is_nan() || gv < 0.0 {
                conflict(
                    self,
                    g.span,
                    format!("the gap of spring `{name}` is negative"),
                    "a gap is the free travel before the stop engages, 0 or more",
                );
                return;
            }
            if k <= 0.0 {
                conflict(
                    self,
                    v.span,
                    format!("the stop `{name}` needs a positive stiffness"),
                    "a stop pushes back once engaged: its stiffness is above 0",
                );
                return;
            }
            let side = match side_word.map(|w| w.text.as_str()) {
                Some("positive") => GapSide::Positive,
                Some("negative") => GapSide::Negative,
                _ => GapSide::Both,
            };
            self.push_law(e, ck, delta, ends, Law::Gap { k, gap: gv, side }, v.span);
        }
    }

    fn push_law(
        &mut self,
        e: &ElementDef,
        ck: CoordKind,
        delta: Lin,
        ends: (String, String),
        law: Law,
        span: Span,
    ) {
        if let Some(last) = self.model.edges.last_mut() {
            last.label = format!("{} (nonlinear)", e.name.text);
        }
        self.model.laws.push(ForceLaw {
            element: e.name.text.clone(),
            span,
            kind: ck,
            delta,
            law,
            word: e.kind.word(),
            from: ends.0,
            to: ends.1,
        });
    }
}
