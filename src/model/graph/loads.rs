//! `force` and `moment`: a time function acting on one port, by virtual work; or, `on` a
//! bare member (`on B [from D1 to D2]`), a load per unit length over a part of it.

use super::member::MemberForm;
use super::*;

impl Builder<'_> {
    /// A `force` or `moment` `on P`: its time function as a generalized load on the port.
    pub(super) fn load(&mut self, e: &ElementDef) {
        let name = e.name.text.clone();
        if let Some(ConnectionRef::On(p)) = &e.connection {
            let member = p
                .base
                .as_ref()
                .and_then(|b| self.model.members.iter().position(|m| m.name == b.text));
            match (member, &p.access) {
                (Some(b), PortAccessRef::Whole) => return self.distributed_load(e, p, b),
                _ if e.over.is_some() => {
                    self.errors.push(ModelError::BadPort {
                        span: p.span,
                        message:
                            "`from D1 to D2` is the part of a member a distributed load covers"
                                .into(),
                        label: "not a member".into(),
                        help: Some(format!(
                            "name the member itself: `{} {name} = ... on B from 0.2 m to 0.6 m`",
                            e.kind.word()
                        )),
                    });
                    return;
                }
                _ => {}
            }
        }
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
        let Some(signal) = self.signal_in(v, slot, &format!("a {}", e.kind.word()), None) else {
            return;
        };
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
            distributed: false,
        });
    }

    /// `force q = EXPR on B [from D1 to D2]` (N/m on a string, rod or beam) or `moment q =
    /// EXPR on B ...` (N*m/m on a shaft's twist or a beam's slope): one load whose
    /// generalized force is q(t) times the consistent vector of a uniform load on each
    /// element of the part (sketch-2 rule 17). Per element of length l: a beam's
    /// transverse load l (1/2, l/12, 1/2, -l/12) on (w1, theta1, w2, theta2) (the
    /// integrals of the Hermite shape functions), a distributed moment on a beam (-1, 0,
    /// 1, 0) (the integrals of their slopes), l (1/2, 1/2) on a 2-node element. The part's
    /// ends are cuts of the mesh, so its elements lie wholly inside it.
    fn distributed_load(&mut self, e: &ElementDef, p: &PortRef, b: usize) {
        let name = e.name.text.clone();
        let member = &self.model.members[b];
        let (form, length, member_name) = (member.form, member.uniform.length, member.name.clone());
        let force = e.kind == ElementKind::Force;
        let fits = match form {
            MemberForm::String | MemberForm::Rod => force,
            MemberForm::Shaft => !force,
            MemberForm::Beam => true,
        };
        if !fits {
            self.errors.push(ModelError::BadPort {
                span: p.span,
                message: format!(
                    "a distributed {} does not act on a {}",
                    e.kind.word(),
                    form.word()
                ),
                label: format!("a {}", form.word()),
                help: Some(if force {
                    "a shaft's field is its twist: load it with a distributed `moment` (N*m/m)".into()
                } else {
                    "a string's or a rod's field is a displacement: load it with a distributed `force` (N/m)".into()
                }),
            });
            return;
        }
        let (from, to) = match &e.over {
            Some((a, z)) => (a.value, z.value),
            None => (0.0, length),
        };
        let tol = 1e-9 * length;
        if !(from >= -tol && to <= length + tol && to - from > tol) {
            let span = e.over.as_ref().map_or(p.span, |(a, z)| a.span.join(z.span));
            self.errors.push(ModelError::Member {
                span,
                message: format!(
                    "a distributed load covers 0 <= D1 < D2 <= {length} m of `{}`; this is from {from} m to {to} m",
                    member_name,
                ),
                label: "outside the member".into(),
                help: None,
            });
            return;
        }
        let Some(v) = &e.value else {
            self.missing_value(e, "load per length", "200 N/m");
            return;
        };
        // N/m for a force per length; N*m/m (the dimension of a force) for a moment per length.
        let slot = if force {
            Dim::new(1, 0, -2, 0)
        } else {
            Dim::FORCE
        };
        let what = format!("a distributed {}", e.kind.word());
        let Some(signal) = self.signal_in(v, slot, &what, None) else {
            return;
        };
        let bending = form == MemberForm::Beam;
        let mut acc: std::collections::BTreeMap<CoordId, f64> = Default::default();
        for el in self
            .model
            .member_elements
            .iter()
            .filter(|el| el.member == b)
            .filter(|el| el.start >= from - tol && el.start + el.length <= to + tol)
        {
            let l = el.length;
            // A 2-node element has two DOFs: the zip stops there.
            let weights: [f64; 4] = match (bending, force) {
                (true, true) => [l / 2.0, l * l / 12.0, l / 2.0, -l * l / 12.0],
                (true, false) => [-1.0, 0.0, 1.0, 0.0],
                (false, _) => [l / 2.0, l / 2.0, 0.0, 0.0],
            };
            for (lin, wgt) in el.dofs.iter().zip(&weights) {
                for &(c, k) in &lin.terms {
                    *acc.entry(c).or_default() += k * wgt;
                }
            }
        }
        let on = Lin {
            terms: acc.into_iter().filter(|(_, k)| *k != 0.0).collect(),
            support: None,
        };
        let range = match &e.over {
            Some(_) => format!(
                "{}@{}..{} m",
                member_name,
                crate::units::format_sig(from, 6),
                crate::units::format_sig(to, 6)
            ),
            None => member_name,
        };
        self.model.edges.push(Edge {
            element: name.clone(),
            kind: e.kind.word().into(),
            from: Vec::new(),
            to: Self::coords_of(&on),
            label: format!("{name} ({}, distributed)", signal.signal.form()),
            value: None,
        });
        self.model.loads.push(Load {
            element: name,
            span: v.span,
            signal,
            // (A force on a shaft was refused above.)
            kind: if force {
                CoordKind::Translation
            } else {
                CoordKind::Rotation
            },
            on,
            port: range,
            distributed: true,
        });
    }

    /// A value as a function of its one variable in the SI unit of `slot` (a constant is
    /// one; the unit's factor folded in): a load's time function, a member's initial shape
    /// in x. Otherwise the diagnostic, with `help` if given.
    pub(super) fn signal_in(
        &mut self,
        v: &Spanned<Value>,
        slot: Dim,
        what: &str,
        help: Option<&str>,
    ) -> Option<TypedSignal> {
        let Some(signal) = v.value.as_signal() else {
            self.errors.push(ModelError::Mismatch {
                span: v.span,
                context: what.into(),
                expected: crate::eval::unit_label(slot),
                found: v.value.describe(),
                help: help.map(String::from),
            });
            return None;
        };
        let Ok(f) = Quantity::new(1.0, signal.dim).bind(slot) else {
            self.errors.push(slot_err(v.span, what, slot, signal.dim));
            return None;
        };
        let mut signal = signal;
        if f != 1.0 {
            signal.signal = crate::eval::Signal::Scaled {
                factor: f,
                signal: Box::new(signal.signal),
            };
        }
        signal.dim = slot;
        Some(signal)
    }
}
