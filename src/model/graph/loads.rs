//! `force` and `moment`: a time function acting on one port, by virtual work.

use super::*;

impl Builder<'_> {
    /// A `force` or `moment` `on P`: its time function as a generalized load on the port.
    pub(super) fn load(&mut self, e: &ElementDef) {
        let name = e.name.text.clone();
        let Some(ConnectionRef::On(p)) = &e.connection else {
            self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("{} `{name}` needs the port it acts on", e.kind.word()),
                label: "no `on PORT`".into(),
                help: Some(format!("e.g. `{} {name} = ... on m1`", e.kind.word())),
            });
            return;
        };
        let Ok(port) = self.port(p) else { return };
        let want = if e.kind == ElementKind::Force {
            PortKind::Translation
        } else {
            PortKind::Rotation
        };
        if port.kind != want {
            self.errors.push(ModelError::BadPort {
                span: p.span,
                message: format!("a {} acts on a {}", e.kind.word(), want.word()),
                label: format!("this port is a {}", port.kind.word()),
                help: Some(if e.kind == ElementKind::Force {
                    "use `moment` on a rotation, or a point of the body (`AB@d`, `J1@r`)".into()
                } else {
                    "use `force` on a translation".into()
                }),
            });
            return;
        }
        if port.lin.support.is_some() {
            self.errors.push(ModelError::BadPort {
                span: p.span,
                message: "a load on a support does nothing: its motion is prescribed".into(),
                label: "a support".into(),
                help: None,
            });
            return;
        }
        let Some(v) = &e.value else {
            self.missing_value(
                e,
                "time function",
                "harmonic(amplitude = 100 N, frequency = 10 Hz)",
            );
            return;
        };
        let slot = if e.kind == ElementKind::Force {
            Dim::FORCE
        } else {
            Dim::new(1, 2, -2, 0)
        };
        let signal = match &v.value {
            Value::Signal(s) => s.clone(),
            Value::Quantity(q) => TypedSignal {
                signal: crate::eval::Signal::Constant { value: q.value },
                dim: q.dim,
            },
            other => {
                self.errors.push(ModelError::Mismatch {
                    span: v.span,
                    context: format!("a {}", e.kind.word()),
                    expected: crate::eval::unit_label(slot),
                    found: other.describe(),
                    help: None,
                });
                return;
            }
        };
        let Ok(f) = Quantity::new(1.0, signal.dim).bind(slot) else {
            self.errors.push(slot_err(
                v.span,
                &format!("a {}", e.kind.word()),
                slot,
                signal.dim,
            ));
            return;
        };
        let mut signal = signal;
        if f != 1.0 {
            signal.signal = crate::eval::Signal::Scaled {
                factor: f,
                signal: Box::new(signal.signal),
            };
        }
        signal.dim = slot;
        self.model.edges.push(Edge {
            element: name.clone(),
            kind: e.kind.word().into(),
            from: Vec::new(),
            to: Self::coords_of(&port.lin),
            label: format!("{name} ({})", signal.signal.form()),
            value: None,
        });
        self.model.loads.push(Load {
            element: name.clone(),
            span: v.span,
            signal,
            kind: if e.kind == ElementKind::Force {
                CoordKind::Translation
            } else {
                CoordKind::Rotation
            },
            on: port.lin,
            port: port.text,
        });
    }
}
