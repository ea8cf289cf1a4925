//! Disks: turning about a fixed centre (the core `disk`), with a moving centre
//! (`motion = free`: a pulley hanging in a cable loop) and rolling without slip
//! (`motion = rolling`).
//!
//! A moving disk's points are at a signed offset d across its line of motion, positive on
//! the side a positive rotation carries forward: `NAME@d` moves x + d * angle. Rolling
//! without slip holds the contact point (d = -r) to the surface: x - r * angle = u_s, so
//! angle = (x - u_s) / r, the centre moves x and the top point 2x - u_s.

use super::*;

impl Builder<'_> {
    /// `disk NAME = J [{ radius }]`: one rotation about a fixed centre.
    pub(super) fn turning_disk(&mut self, e: &ElementDef) -> Owner {
        let name = e.name.text.clone();
        if e.port_list("surface").is_some() || e.param("mass").is_some() {
            let key = if e.param("mass").is_some() {
                "mass"
            } else {
                "surface"
            };
            self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("`disk {name}` turns about a fixed centre, so `{key}` does nothing"),
                label: "no `motion`".into(),
                help: Some(
                    "a disk whose centre moves takes `motion = free` (a pulley on a cable) or `motion = rolling`".into(),
                ),
            });
        }
        let c = self.new_coord(name.clone(), CoordKind::Rotation, &name, e.name.span, false);
        let radius = e
            .param("radius")
            .and_then(|r| self.bind(r, Dim::LENGTH, "a disk radius").ok());
        if let Some(v) = &e.value {
            if let Ok(j) = self.bind(v, KG_M2, "a disk's moment of inertia") {
                if self
                    .positive(j, v.span, "a disk's moment of inertia", KG_M2)
                    .is_ok()
                {
                    self.rotary_inertia(&name, v.span, j, Lin::coord(c), None);
                }
            }
        } else {
            self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("disk `{name}` needs its moment of inertia"),
                label: "no value".into(),
                help: Some(format!("e.g. `disk {name} = 0.5 kg*m^2`")),
            });
        }
        Owner::Disk(c, radius)
    }

    /// `disk NAME = J at PORT`: a rotary inertia carried by a rotation port (a shaft's
    /// point, a beam's slope, a bar's angle); it owns no coordinate.
    pub(super) fn carried_disk(&mut self, e: &ElementDef) {
        let name = e.name.text.clone();
        let Some(ConnectionRef::At(p)) = &e.connection else {
            return;
        };
        let Some(v) = &e.value else {
            self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("disk `{name}` needs its moment of inertia"),
                label: "no value".into(),
                help: Some(format!("e.g. `disk {name} = 0.5 kg*m^2 at S.end`")),
            });
            return;
        };
        let Ok(j) = self.bind(v, KG_M2, "a disk's moment of inertia") else {
            return;
        };
        if self
            .positive(j, v.span, "a disk's moment of inertia", KG_M2)
            .is_err()
        {
            return;
        }
        let Ok(port) = self.carried_port(
            p,
            PortKind::Rotation,
            "a carried disk turns with a rotation of a body",
            "e.g. `disk D = 0.2 kg*m^2 at S.end` on a shaft, or `at B.slope.end` on a beam",
        ) else {
            return;
        };
        self.model.edges.push(Edge {
            element: name.clone(),
            kind: "carried disk".into(),
            from: Vec::new(),
            to: Self::coords_of(&port.lin),
            label: name.clone(),
            value: None,
        });
        self.rotary_inertia(&name, v.span, j, port.lin, None);
    }

    /// `disk NAME [= J] { mass, radius, motion = free | rolling }`. The centre's mass and
    /// the inertia about the centre (default m r^2 / 2, a uniform disk) are separate terms
    /// of the kinetic energy: 1/2 m x'^2 + 1/2 J angle'^2.
    pub(super) fn moving_disk(&mut self, e: &ElementDef) -> R<Owner> {
        let name = e.name.text.clone();
        let rolling = e.word("motion").is_some_and(|w| w.text == "rolling");
        let help = if rolling {
            "e.g. `disk W { mass = 5 kg, radius = 0.1 m, motion = rolling }`"
        } else {
            "e.g. `disk P = 0.02 kg*m^2 { mass = 2 kg, radius = 0.1 m, motion = free }`"
        };
        let mv = self.need(e, "mass", help)?;
        let m = self.bind(mv, Dim::MASS, "a disk's mass")?;
        if m < 0.0 {
            self.positive(m, mv.span, "a disk's mass", Dim::MASS)?;
        }
        let radius = match e.param("radius") {
            Some(r) => {
                let r_val = self.bind(r, Dim::LENGTH, "a disk radius")?;
                Some(self.positive(r_val, r.span, "a disk radius", Dim::LENGTH)?)
            }
            None if rolling => {
                self.need(e, "radius", help)?;
                None
            }
            None => None,
        };
        if !rolling {
            if let Some(s) = e.port_list("surface") {
                self.errors.push(ModelError::BadPort {
                    span: s.span,
                    message: "only a rolling disk has a surface".into(),
                    label: "`motion = free`".into(),
                    help: Some("write `motion = rolling` for a disk that rolls on it".into()),
                });
                return Err(());
            }
        }
        let (j, derivation) = match (&e.value, radius) {
            (Some(v), _) => {
                let j = self.bind(v, KG_M2, "a disk's moment of inertia")?;
                if j < 0.0 {
                    self.positive(j, v.span, "a disk's moment of inertia", KG_M2)?;
                }
                (j, None)
            }
            (None, Some(r)) => (
                m * r * r / 2.0,
                Some(format!(
                    "{} * ({})^2 / 2 (uniform disk)",
                    format_quantity(Quantity::new(m, Dim::MASS)),
                    format_quantity(Quantity::new(r, Dim::LENGTH))
                )),
            ),
            (None, None) => {
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("disk `{name}` needs its moment of inertia, or a radius"),
                    label: "no value".into(),
                    help: Some(
                        "give `disk NAME = 0.02 kg*m^2 { ... }`, or a `radius` for a uniform disk (m r^2 / 2)".into(),
                    ),
                });
                return Err(());
            }
        };
        let x_name = if rolling {
            name.clone()
        } else {
            format!("{name}.x")
        };
        let x = self.new_coord(x_name, CoordKind::Translation, &name, e.name.span, m == 0.0);
        if m > 0.0 {
            self.centre_mass(&name, e.name.span, m, x);
        }
        if rolling {
            let r = radius.unwrap_or(1.0);
            // The rotational term needs the surface's motion, resolved once every body
            // has its coordinates (`rolling_surfaces`).
            self.rolling_inertia.insert(name.clone(), (j, derivation));
            return Ok(Owner::RollingDisk { x, radius: r });
        }
        let angle = self.new_coord(
            format!("{name}.angle"),
            CoordKind::Rotation,
            &name,
            e.name.span,
            j == 0.0,
        );
        if j > 0.0 {
            self.rotary_inertia(&name, e.name.span, j, Lin::coord(angle), derivation);
        }
        Ok(Owner::FreeDisk { x, angle, radius })
    }

    /// A rolling disk's angle, (x - u_surface) / r, and the inertia on it.
    pub(super) fn rolling_surfaces(&mut self) {
        let program = self.program;
        for e in &program.elements {
            // Only a disk can roll: the common element is passed over without a lookup.
            if e.kind != ElementKind::Disk {
                continue;
            }
            let Some(&(Owner::RollingDisk { x, radius }, _)) =
                self.owners.get(e.name.text.as_str())
            else {
                continue;
            };
            let surface = match e.port_list("surface") {
                None => Lin::default(),
                Some(list) => {
                    let [p] = list.value.as_slice() else {
                        self.errors.push(ModelError::BadPort {
                            span: list.span,
                            message: "a disk rolls on one surface".into(),
                            label: "a list".into(),
                            help: Some("name one body, e.g. `surface = cart`".into()),
                        });
                        continue;
                    };
                    let Ok(port) = self.port(p) else { continue };
                    if port.lin.support.is_some() || port.kind == PortKind::Rotation {
                        self.errors.push(ModelError::BadPort {
                            span: p.span,
                            message: "a disk rolls on ground or on a translating body".into(),
                            label: if port.kind == PortKind::Rotation {
                                "a rotation".into()
                            } else {
                                "a support".into()
                            },
                            help: Some(if port.kind == PortKind::Rotation {
                                "name a translating body or a point of one, e.g. `surface = cart`".into()
                            } else {
                                "rolling on a moving support is not available: put a mass on the support through a stiff spring and roll on the mass".into()
                            }),
                        });
                        continue;
                    }
                    if port.lin.terms.iter().any(|(c, _)| *c == x) {
                        self.errors.push(ModelError::BadPort {
                            span: p.span,
                            message: format!("`{}` cannot roll on itself", e.name.text),
                            label: "the disk".into(),
                            help: None,
                        });
                        continue;
                    }
                    self.model.edges.push(Edge {
                        element: e.name.text.clone(),
                        kind: "rolls on".into(),
                        from: Self::coords_of(&port.lin),
                        to: vec![x],
                        label: format!("{} rolls on {}", e.name.text, port.text),
                        value: None,
                    });
                    port.lin
                }
            };
            let angle = Lin::coord(x)
                .add_scaled(&surface, -1.0)
                .scaled(1.0 / radius);
            if let Some((j, derivation)) = self.rolling_inertia.remove(&e.name.text) {
                if j > 0.0 {
                    self.rotary_inertia(&e.name.text, e.name.span, j, angle.clone(), derivation);
                }
            }
            self.surfaces.insert(e.name.text.clone(), surface);
        }
    }

    /// The ports of a disk whose centre moves.
    pub(super) fn moving_disk_port(
        &mut self,
        p: &PortRef,
        owner: Owner,
        port: impl FnOnce(Lin, PortKind) -> Port,
    ) -> R<Port> {
        let base = p
            .base
            .as_ref()
            .map_or("ground", |b| b.text.as_str())
            .to_string();
        let (x, angle, radius, rolling) = match owner {
            Owner::FreeDisk { x, angle, radius } => (x, Lin::coord(angle), radius, false),
            Owner::RollingDisk { x, radius } => {
                let surface = self.surfaces.get(&base).cloned().unwrap_or_default();
                let angle = Lin::coord(x)
                    .add_scaled(&surface, -1.0)
                    .scaled(1.0 / radius);
                (x, angle, Some(radius), true)
            }
            _ => return Err(()),
        };
        let point = |d: f64| Lin::coord(x).add_scaled(&angle, d);
        let ports = if rolling {
            format!("a rolling disk's ports are `{base}` (the centre), `{base}.angle`, `{base}.top`, `{base}.contact` and `{base}@d` (d across the line of motion)")
        } else {
            format!("a free disk's ports are `{base}.x` (the centre), `{base}.angle`, `{base}.rim` and `{base}@d` (d across the line of motion)")
        };
        match &p.access {
            // Refused (and reported) before the owner is looked at.
            PortAccessRef::FieldAt(..) | PortAccessRef::SubField(..) => Err(()),
            PortAccessRef::Whole if rolling => Ok(port(Lin::coord(x), PortKind::Translation)),
            PortAccessRef::Whole => {
                self.errors.push(ModelError::BadPort {
                    span: p.span,
                    message: format!("`{base}` has two coordinates"),
                    label: "which one?".into(),
                    help: Some(format!(
                        "write `{base}.x` (the centre), `{base}.angle`, or a point `{base}@d`"
                    )),
                });
                Err(())
            }
            PortAccessRef::Field(f) if f.text == "x" || f.text == "centre" => {
                Ok(port(Lin::coord(x), PortKind::Translation))
            }
            PortAccessRef::Field(f) if f.text == "angle" => Ok(port(angle, PortKind::Rotation)),
            PortAccessRef::Field(f)
                if f.text == "rim" || (rolling && (f.text == "top" || f.text == "contact")) =>
            {
                match radius {
                    Some(r) => {
                        let d = if f.text == "contact" { -r } else { r };
                        Ok(port(point(d), PortKind::Translation))
                    }
                    None => {
                        self.errors.push(ModelError::BadPort {
                            span: f.span,
                            message: format!("`{base}.rim` needs the disk's radius"),
                            label: "no radius".into(),
                            help: Some(format!(
                                "give the disk a `radius`, or write `{base}@0.1 m`"
                            )),
                        });
                        Err(())
                    }
                }
            }
            PortAccessRef::At(q) => {
                let d = self.position(q)?;
                Ok(port(point(d), PortKind::Translation))
            }
            PortAccessRef::Field(f) => {
                self.errors.push(ModelError::BadPort {
                    span: f.span,
                    message: format!("`{base}` has no port `.{}`", f.text),
                    label: "unknown port".into(),
                    help: Some(ports),
                });
                Err(())
            }
        }
    }
}
