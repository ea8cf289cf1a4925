//! Rigid ties between two ports: `pin` (two points of bodies move together), `cable` (an
//! inextensible cable, assumed taut) and `gear` (a mesh: the pitch points move together,
//! so theta_Q = -theta_P / n). Each is one linear relation among the coordinates, which
//! eliminates one coordinate through the constraint transformation q_full = T q, exactly
//! like `constrain`: no inertia is lost, and the driven side's inertia and stiffness reach
//! the kept coordinates multiplied by the square of the ratio (reflection through a gear
//! train, Rao ch. 1).

use super::*;

impl Builder<'_> {
    /// After the `constrain` statements: each tie's relation is written in the coordinates
    /// still free, and eliminates one of them (the second port's, where it can).
    pub(super) fn ties(&mut self) {
        let program = self.program;
        for e in &program.elements {
            if !matches!(
                e.kind,
                ElementKind::Pin | ElementKind::Cable | ElementKind::Gear | ElementKind::Weld
            ) {
                continue;
            }
            if self.tie(e).is_ok() && e.kind == ElementKind::Weld {
                let _ = self.weld_slopes(e);
            }
        }
    }

    fn tie(&mut self, e: &ElementDef) -> R<()> {
        let name = e.name.text.clone();
        let kind = e.kind.word();
        let Some(ConnectionRef::Between(a, b)) = &e.connection else {
            self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("{kind} `{name}` needs the two ports it ties"),
                label: "no `between P and Q`".into(),
                help: Some(match e.kind {
                    ElementKind::Gear => {
                        format!("e.g. `gear {name} between G1 and G2 {{ ratio = 3 }}`")
                    }
                    ElementKind::Cable => format!("e.g. `cable {name} between block and drum.rim`"),
                    _ => format!("e.g. `pin {name} between AB@2 m and CD@0 m`"),
                }),
            });
            return Err(());
        };
        if let Some(v) = &e.value {
            self.errors.push(ModelError::BadPort {
                span: v.span,
                message: format!("a {kind} takes no value"),
                label: "not allowed here".into(),
                help: Some(match e.kind {
                    ElementKind::Gear => {
                        "give the ratio as a key: `{ ratio = 3 }` or `{ teeth = [20, 60] }`".into()
                    }
                    _ => format!("a {kind} is rigid; an elastic one is a `spring`"),
                }),
            });
            return Err(());
        }
        self.tie_ports(e, a, b)
    }

    /// A `weld` also makes two beam points' slopes equal (a rigid joint); between points that
    /// are not both on beams (or ground) it is a `pin`.
    fn weld_slopes(&mut self, e: &ElementDef) -> R<()> {
        let Some(ConnectionRef::Between(a, b)) = &e.connection else {
            return Ok(());
        };
        let slope_of = |s: &Self, p: &PortRef| -> Option<Option<PortRef>> {
            let Some(base) = &p.base else {
                return Some(None);
            };
            let beam = matches!(
                s.owners.get(base.text.as_str()),
                Some(&(Owner::Member(i), _)) if s.model.members[i].form == super::member::MemberForm::Beam
            );
            if !beam {
                return None;
            }
            let slope = crate::syntax::Ident {
                text: "slope".into(),
                span: p.span,
            };
            let access = match &p.access {
                PortAccessRef::At(q) => PortAccessRef::FieldAt(slope, q.clone()),
                PortAccessRef::Field(f) => PortAccessRef::SubField(slope, f.clone()),
                _ => return None,
            };
            Some(Some(PortRef {
                base: p.base.clone(),
                access,
                span: p.span,
            }))
        };
        let (Some(sa), Some(sb)) = (slope_of(self, a), slope_of(self, b)) else {
            return Ok(());
        };
        let ground = |p: &PortRef| PortRef {
            base: None,
            access: PortAccessRef::Whole,
            span: p.span,
        };
        let sa = sa.unwrap_or_else(|| ground(a));
        let sb = sb.unwrap_or_else(|| ground(b));
        self.tie_ports(e, &sa, &sb)
    }

    fn tie_ports(&mut self, e: &ElementDef, a: &PortRef, b: &PortRef) -> R<()> {
        let name = e.name.text.clone();
        let kind = e.kind.word();
        let pa = self.port(a)?;
        let pb = self.port(b)?;
        // Both ends on one body: the relation is between that body's own coordinates (a
        // gear on itself, theta = -theta / n, locks it; two points of one bar pinned
        // together lock its rotation), never a joint between two bodies.
        if let (Some(x), Some(y)) = (&a.base, &b.base) {
            if x.text == y.text {
                self.errors.push(ModelError::SelfTie {
                    span: e.connection_span.unwrap_or(e.name.span),
                    kind: kind.into(),
                    name: name.clone(),
                    body: x.text.clone(),
                });
                return Err(());
            }
        }
        for p in [&pa, &pb] {
            if p.lin.support.is_some() {
                self.errors.push(ModelError::NotAvailable {
                    span: p.span,
                    message: format!("a {kind} to a moving support is not available"),
                    label: "a support".into(),
                    help: Some(format!(
                        "drive the body through a stiff spring from `{}`, or make the body's motion the support itself",
                        p.text
                    )),
                });
                return Err(());
            }
        }
        let port_kind = self.joined_kind(e, &pa, &pb)?;
        // relation: u(Q) - s u(P) = 0
        let (s, note) = match e.kind {
            ElementKind::Gear => {
                if port_kind != PortKind::Rotation {
                    let p = if pa.kind != PortKind::Rotation {
                        &pa
                    } else {
                        &pb
                    };
                    self.errors.push(ModelError::BadPort {
                        span: p.span,
                        message: "a gear meshes two rotations".into(),
                        label: format!("this is a {}", p.kind.word()),
                        help: Some("name the two gears (disks); a rack on a pinion is `pin rack between P.rim and block`".into()),
                    });
                    return Err(());
                }
                let n = self.gear_ratio(e, a, b)?;
                let same = e.word("sense").is_some_and(|w| w.text == "same");
                let s = if same { 1.0 / n } else { -1.0 / n };
                (
                    s,
                    format!(
                        "ratio {}, {} sense",
                        crate::units::format_quantity(Quantity::new(n, Dim::NONE)),
                        if same { "same" } else { "opposite" }
                    ),
                )
            }
            _ => (1.0, String::new()),
        };
        let relation = pb.lin.add_scaled(&pa.lin, -s);
        let (resolved, through) = self.resolve_traced(&relation);
        let q_side = self.resolve_constraints(&pb.lin);
        let scale = relation
            .terms
            .iter()
            .map(|(_, k)| k.abs())
            .fold(0.0, f64::max);
        let live: Vec<(CoordId, f64)> = resolved
            .terms
            .iter()
            .copied()
            .filter(|(_, k)| k.abs() > 1e-12 * scale)
            .collect();
        let pick = |among: &dyn Fn(CoordId) -> bool| {
            live.iter()
                .filter(|(c, _)| among(*c))
                .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
                .copied()
        };
        let in_q = |c: CoordId| q_side.terms.iter().any(|(d, _)| *d == c);
        let written = if s == 1.0 {
            format!("{} = {}", pb.text, pa.text)
        } else {
            format!(
                "{} = {} * {}",
                pb.text,
                crate::units::format_quantity(Quantity::new(s, Dim::NONE)),
                pa.text
            )
        };
        let Some((left, coef)) = pick(&in_q).or_else(|| pick(&|_| true)) else {
            self.warnings.push(ModelWarning::RedundantTie {
                span: e.name.span,
                name: name.clone(),
                relation: written,
            });
            return Ok(());
        };
        // One coordinate left: the relation reads coef * left = 0, which holds the body
        // still. Written that way (a pin from ground to a mass), or reached through the
        // constraints before it (b = 2 a with a pin b = a: a = b = 0), it locks the system
        // rather than joining two motions, and every coordinate a chain of such relations
        // eliminates would be reported as "0 coordinates" with nothing to say why.
        // Except a pin from ground to a point of a member: that is an intermediate
        // support (sketch-2, Members), and holds the point's field at zero.
        let on_member = |b: &Self, p: &PortRef| {
            p.base
                .as_ref()
                .and_then(|n| b.owners.get(n.text.as_str()))
                .is_some_and(|o| matches!(o.0, Owner::Member(_)))
        };
        let grounded = |p: &PortRef| p.base.is_none();
        let support_pin = kind == "pin"
            && ((grounded(a) && on_member(self, b)) || (grounded(b) && on_member(self, a)));
        if live.len() == 1 && !support_pin {
            self.locked(
                e.name.span,
                &format!("{kind} `{name}`"),
                left,
                &written,
                &through,
            );
            return Err(());
        }
        let terms: Vec<(CoordId, f64)> = live
            .iter()
            .filter(|(c, _)| *c != left)
            .map(|&(c, k)| (c, -k / coef))
            .collect();
        self.model.edges.push(Edge {
            element: name.clone(),
            kind: kind.into(),
            from: Self::coords_of(&pa.lin),
            to: Self::coords_of(&pb.lin),
            label: format!("{kind} {name}"),
            value: None,
        });
        self.model.constraints.push(Constraint {
            coordinate: left,
            terms,
            span: e.name.span,
            by: if live.len() == 1 {
                // The support pin: `left` = 0.
                format!("{kind} {name} (a support)")
            } else if note.is_empty() {
                format!("{kind} {name}")
            } else {
                format!("{kind} {name}, {note}")
            },
        });
        Ok(())
    }

    /// n = speed of P / speed of Q: `ratio`, or `teeth = [N_P, N_Q]` (n = N_Q / N_P), or
    /// the two disks' radii (n = r_Q / r_P).
    fn gear_ratio(&mut self, e: &ElementDef, a: &PortRef, b: &PortRef) -> R<f64> {
        let given = e.param("ratio").is_some() as u8 + e.param("teeth").is_some() as u8;
        if given > 1 {
            let span = e.param("teeth").map_or(e.name.span, |v| v.span);
            self.errors.push(ModelError::Missing {
                span,
                message: format!("`gear {}` takes `ratio` or `teeth`, not both", e.name.text),
                label: "second way to give the ratio".into(),
                help: Some("keep one".into()),
            });
            return Err(());
        }
        if let Some(v) = e.param("ratio") {
            let n = self.bind(v, Dim::NONE, "a gear ratio")?;
            if n.is_nan() || n <= 0.0 {
                self.errors.push(ModelError::NonPositiveRatio {
                    span: v.span,
                    value: crate::units::format_sig(n, 4),
                });
                return Err(());
            }
            return Ok(n);
        }
        if let Some(v) = e.param("teeth") {
            let counts: Vec<f64> = match &v.value {
                Value::List(items)
                    if items.len() == 2 && items.iter().all(|q| q.dim == Dim::NONE) =>
                {
                    items.iter().map(|q| q.value).collect()
                }
                _ => {
                    self.errors.push(ModelError::Mismatch {
                        span: v.span,
                        context: "a gear's teeth".into(),
                        expected: "two tooth counts `[N1, N2]`".into(),
                        found: v.value.describe(),
                        help: Some(
                            "e.g. `teeth = [20, 60]` (the first port's gear, then the second's)"
                                .into(),
                        ),
                    });
                    return Err(());
                }
            };
            for &c in &counts {
                self.positive(c, v.span, "a tooth count", Dim::NONE)?;
            }
            return Ok(counts[1] / counts[0]);
        }
        let radius = |s: &Self, p: &PortRef| -> Option<f64> {
            let base = p.base.as_ref()?;
            match s.owners.get(base.text.as_str()) {
                Some((Owner::Disk(_, r), _)) => *r,
                Some((Owner::FreeDisk { radius, .. }, _)) => *radius,
                Some((Owner::RollingDisk { radius, .. }, _)) => Some(*radius),
                _ => None,
            }
        };
        match (radius(self, a), radius(self, b)) {
            (Some(ra), Some(rb)) => Ok(rb / ra),
            _ => {
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("`gear {}` needs its ratio", e.name.text),
                    label: "no `ratio`".into(),
                    help: Some("give `ratio = 3` (the first gear turns 3 times as fast as the second), `teeth = [20, 60]`, or a `radius` on both disks".into()),
                });
                Err(())
            }
        }
    }

    /// A relation that leaves one coordinate, `coordinate` = 0: the error names what
    /// imposed it and every constraint it was resolved through.
    pub(super) fn locked(
        &mut self,
        span: Span,
        by: &str,
        coordinate: CoordId,
        written: &str,
        through: &[usize],
    ) {
        let others: Vec<miette::LabeledSpan> = through
            .iter()
            .map(|&i| {
                let c = &self.model.constraints[i];
                miette::LabeledSpan::new_with_span(
                    Some(format!(
                        "with this ({} = ...)",
                        self.model.coordinates[c.coordinate.index()].name
                    )),
                    c.span,
                )
            })
            .collect();
        let with = if through.is_empty() {
            String::new()
        } else {
            let names: Vec<String> = through
                .iter()
                .map(|&i| {
                    let c = &self.model.constraints[i];
                    let by = c.by.split(',').next().unwrap_or("constrain");
                    if by == "constrain" {
                        format!(
                            "`constrain {}`",
                            self.model.coordinates[c.coordinate.index()].name
                        )
                    } else {
                        format!("`{by}`")
                    }
                })
                .collect();
            format!(", with {},", names.join(", "))
        };
        self.errors.push(ModelError::Locked {
            span,
            by: by.into(),
            name: self.model.coordinates[coordinate.index()].name.clone(),
            relation: written.into(),
            with,
            others,
        });
    }

    /// A displacement written in coordinates no constraint eliminates.
    pub(super) fn resolve_constraints(&self, lin: &Lin) -> Lin {
        self.resolve_traced(lin).0
    }

    /// As `resolve_constraints`, with the indices (into `Model::constraints`) of the
    /// constraints substituted, in the order first used.
    pub(super) fn resolve_traced(&self, lin: &Lin) -> (Lin, Vec<usize>) {
        let by_left: HashMap<CoordId, usize> = self
            .model
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| (c.coordinate, i))
            .collect();
        let mut used = Vec::new();
        let mut out = lin.clone();
        // Each step replaces one eliminated coordinate by its constraint's terms; chains are
        // acyclic here (cycles were removed), so this ends. The guard only bounds a bug.
        let mut guard = 64 * (self.model.constraints.len() + 1) * (lin.terms.len() + 1);
        while let Some(&(c, k)) = out.terms.iter().find(|(c, _)| by_left.contains_key(c)) {
            if guard == 0 {
                break;
            }
            guard -= 1;
            out.terms.retain(|(d, _)| *d != c);
            let Some(&i) = by_left.get(&c) else { break };
            if !used.contains(&i) {
                used.push(i);
            }
            let sub = Lin {
                terms: self.model.constraints[i].terms.clone(),
                support: None,
            };
            out = out.add_scaled(&sub, k);
        }
        (out, used)
    }
}
