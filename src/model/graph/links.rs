//! Elements between two ports: `spring` (K += k a a^T, with its `loss`), `damper`
//! (C += c a a^T), and `friction` (a Coulomb contact on the same deflection).

use super::*;

impl Builder<'_> {
    /// A spring, damper or friction `between P and Q`: its deflection u(Q) - u(P), its edge,
    /// and its stamp (K or C) or its contact.
    pub(super) fn two_ended(&mut self, e: &ElementDef) {
        let name = e.name.text.clone();
        let Some(ConnectionRef::Between(a, b)) = &e.connection else {
            self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("{} `{name}` needs its two ends", e.kind.word()),
                label: "no `between P and Q`".into(),
                help: Some(format!(
                    "e.g. `{} {name} = ... between ground and m1`",
                    e.kind.word()
                )),
            });
            return;
        };
        let (Ok(pa), Ok(pb)) = (self.port(a), self.port(b)) else {
            return;
        };
        if let (Some((i, _)), Some((j, _))) = (pa.lin.support, pb.lin.support) {
            if i != j {
                self.errors.push(ModelError::BadPort {
                    span: e.connection_span.unwrap_or(e.name.span),
                    message: "an element between two supports moves nothing".into(),
                    label: "both ends prescribed".into(),
                    help: None,
                });
                return;
            }
        }
        let Ok(kind) = self.joined_kind(e, &pa, &pb) else {
            return;
        };
        let ck = if kind == PortKind::Rotation {
            CoordKind::Rotation
        } else {
            CoordKind::Translation
        };
        let delta = pb.lin.add_scaled(&pa.lin, -1.0);
        self.model.edges.push(Edge {
            element: name.clone(),
            kind: e.kind.word().into(),
            from: Self::coords_of(&pa.lin),
            to: Self::coords_of(&pb.lin),
            label: String::new(),
            value: None,
        });
        if matches!(e.kind, ElementKind::Spring | ElementKind::Damper) && Self::is_nonlinear(e) {
            self.force_law(e, ck, delta, (pa.text, pb.text));
            return;
        }
        match e.kind {
            ElementKind::Spring => {
                let slot = match ck {
                    CoordKind::Translation => Dim::new(1, 0, -2, 0),
                    CoordKind::Rotation => Dim::new(1, 2, -2, -1),
                };
                let Some(v) = &e.value else {
                    self.missing_value(e, "stiffness", "2 kN/m");
                    return;
                };
                let Ok(k) = self.bind(v, slot, spring_what(ck)) else {
                    return;
                };
                if k <= 0.0 {
                    self.warnings.push(ModelWarning::NonPositiveStiffness {
                        span: v.span,
                        name: name.clone(),
                        value: format_quantity(Quantity::new(k, slot)),
                    });
                }
                let loss = match e.param("loss") {
                    Some(l) => match self.bind(l, Dim::NONE, "a loss factor") {
                        Ok(x) => x,
                        Err(()) => return,
                    },
                    None => 0.0,
                };
                if let Some(last) = self.model.edges.last_mut() {
                    last.value = Some((k, slot));
                }
                self.model.springs.push(Link {
                    element: name.clone(),
                    span: v.span,
                    value: k,
                    kind: ck,
                    delta,
                    loss,
                    from: pa.text,
                    to: pb.text,
                });
            }
            ElementKind::Damper => {
                let slot = match ck {
                    CoordKind::Translation => Dim::new(1, 0, -1, 0),
                    CoordKind::Rotation => Dim::new(1, 2, -1, -1),
                };
                let Some(v) = &e.value else {
                    self.missing_value(e, "coefficient", "50 N*s/m");
                    return;
                };
                let Ok(c) = self.bind(v, slot, damper_what(ck)) else {
                    return;
                };
                if c < 0.0 {
                    self.warnings.push(ModelWarning::NegativeDamping {
                        span: v.span,
                        name: name.clone(),
                        value: format_quantity(Quantity::new(c, slot)),
                    });
                }
                if let Some(last) = self.model.edges.last_mut() {
                    last.value = Some((c, slot));
                }
                self.model.dampers.push(Link {
                    element: name.clone(),
                    span: v.span,
                    value: c,
                    kind: ck,
                    delta,
                    loss: 0.0,
                    from: pa.text,
                    to: pb.text,
                });
            }
            _ => {
                if let Ok((kinetic, static_force, normal)) = self.friction_params(e) {
                    if let Some(last) = self.model.edges.last_mut() {
                        last.label = format!("{name} (friction)");
                    }
                    self.model.frictions.push(Friction {
                        element: name.clone(),
                        span: e.name.span,
                        delta,
                        kinetic,
                        static_force,
                        normal_note: None,
                    });
                    if normal.is_none() {
                        self.pending_normal.push(self.model.frictions.len() - 1);
                    }
                }
            }
        }
    }
}
