//! `mass`: a point mass owning one translation, or carried `at` a point of another body.

use super::*;

impl Builder<'_> {
    /// The port a carried inertia rides on, of the kind it needs (a translation for a
    /// mass, a rotation for a disk) and not a support; otherwise an error saying so.
    pub(super) fn carried_port(
        &mut self,
        p: &PortRef,
        kind: PortKind,
        message: &str,
        help: &str,
    ) -> R<Port> {
        let port = self.port_motion(p)?;
        if port.kind != kind || port.lin.support.is_some() {
            self.errors.push(ModelError::BadPort {
                span: p.span,
                message: message.into(),
                label: format!(
                    "this is a {}",
                    if port.lin.support.is_some() {
                        "support"
                    } else {
                        port.kind.word()
                    }
                ),
                help: Some(help.into()),
            });
            return Err(());
        }
        Ok(port)
    }

    /// A `mass` owns one translation, unless it is carried `at` a point of another body.
    pub(super) fn mass_coordinate(&mut self, e: &ElementDef) -> Owner {
        let name = &e.name.text;
        if matches!(e.connection, Some(ConnectionRef::At(_))) {
            Owner::CarriedMass
        } else {
            let c = self.new_coord(
                name.clone(),
                CoordKind::Translation,
                name,
                e.name.span,
                false,
            );
            Owner::Mass(c)
        }
    }

    /// A `mass`'s value (given, or its `weight` over g): its inertia and weight on its own
    /// coordinate, or on the point it is carried `at`.
    pub(super) fn mass(&mut self, e: &ElementDef) {
        let name = e.name.text.clone();
        let m = match (&e.value, e.param("weight")) {
            (Some(v), None) => {
                let Ok(m) = self.bind(v, Dim::MASS, "a mass") else {
                    return;
                };
                let Ok(m) = self.positive(m, v.span, "a mass", Dim::MASS) else {
                    return;
                };
                m
            }
            (None, Some(w)) => {
                let Ok(wv) = self.bind(w, Dim::FORCE, "a weight") else {
                    return;
                };
                let Ok(wv) = self.positive(wv, w.span, "a weight", Dim::FORCE) else {
                    return;
                };
                self.model.from_weight.push((name.clone(), wv));
                wv / self.model.g
            }
            (Some(v), Some(_)) => {
                self.errors.push(ModelError::BadPort {
                    span: v.span,
                    message: "a mass is given by value or by weight, not both".into(),
                    label: "value".into(),
                    help: Some("keep one".into()),
                });
                return;
            }
            (None, None) => {
                self.missing_value(e, "mass", "2 kg");
                return;
            }
        };
        let lin = match (&e.connection, self.owners.get(name.as_str()).map(|o| o.0)) {
            (Some(ConnectionRef::At(p)), _) => {
                let Ok(port) = self.carried_port(
                    p,
                    PortKind::Translation,
                    "a carried mass rides on a point of a body",
                    "e.g. `mass m = 2 kg at AB@0.3 m`",
                ) else {
                    return;
                };
                if let (Some(b), PortAccessRef::At(q)) = (&p.base, &p.access) {
                    if let Some(&(Owner::Pendulum { angle, .. }, _)) =
                        self.owners.get(b.text.as_str())
                    {
                        if let Ok(d) = q.value.bind(Dim::LENGTH) {
                            self.gravity_link(&name, e.name.span, m, &b.text, d, angle);
                        }
                    }
                }
                self.model.edges.push(Edge {
                    element: name.clone(),
                    kind: "carried mass".into(),
                    from: Vec::new(),
                    to: Self::coords_of(&port.lin),
                    label: name.clone(),
                    value: None,
                });
                port.lin
            }
            (None, Some(Owner::Mass(c))) => Lin::coord(c),
            (Some(c), _) => {
                let span = match c {
                    ConnectionRef::Between(p, _) | ConnectionRef::On(p) | ConnectionRef::At(p) => {
                        p.span
                    }
                };
                self.errors.push(ModelError::BadPort {
                    span,
                    message: "a mass is free (its own coordinate) or `at` a point".into(),
                    label: "not allowed here".into(),
                    help: Some(format!(
                        "write `mass {name} = ...` or `mass {name} = ... at AB@d`"
                    )),
                });
                return;
            }
            _ => return,
        };
        self.model.weights.push(Weight {
            element: name.clone(),
            mass: m,
            lin: lin.clone(),
            up: Lin::default(),
        });
        let span = e.value.as_ref().map_or(e.name.span, |v| v.span);
        self.point_mass(&name, span, m, &lin);
    }
}
