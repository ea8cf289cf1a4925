//! `pendulum`: a body hanging under gravity from ground or a moving point; its gravity
//! stiffness m g d as a named spring, linearized about hanging.

use super::*;

impl Builder<'_> {
    /// `pendulum NAME { length, ... }`: its angle, the one coordinate it owns. Its inertia and
    /// gravity stiffness follow once its pivot is known (`pendulums`).
    pub(super) fn pendulum(&mut self, e: &ElementDef) -> Owner {
        let name = &e.name.text;
        let c = self.new_coord(name.clone(), CoordKind::Rotation, name, e.name.span, false);
        match e
            .param("length")
            .map(|l| self.bind(l, Dim::LENGTH, "a pendulum's length"))
        {
            Some(Ok(l)) if l > 0.0 => Owner::Pendulum {
                angle: c,
                length: l,
            },
            Some(Ok(l)) => {
                let span = e.param("length").map_or(e.name.span, |v| v.span);
                let _ = self.positive(l, span, "a pendulum's length", Dim::LENGTH);
                Owner::Broken
            }
            Some(Err(())) => Owner::Broken,
            None => {
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("`pendulum {name}` needs `length`"),
                    label: "no `length`".into(),
                    help: Some("e.g. `pendulum P { mass = 1 kg, length = 0.5 m }`".into()),
                });
                Owner::Broken
            }
        }
    }

    /// Pendulums: a bob (or a body with its centre of mass `cg` from the pivot and its own
    /// `inertia`) hanging under gravity. T = 1/2 m (u_pivot' + cg theta')^2 + 1/2 I theta'^2;
    /// V = m g cg (1 - cos theta) ~ 1/2 m g cg theta^2, linearized about the hanging
    /// equilibrium: a torsional stiffness m g cg on the angle.
    pub(super) fn pendulums(&mut self) {
        let program = self.program;
        // A pendulum hung `at` another pendulum needs that one's pivot first, whatever
        // the order they are written in: place each after the pendulum it hangs from
        // (a cycle, which the graph checks report, keeps the written order).
        let all: Vec<_> = program
            .elements
            .iter()
            .filter(|e| e.kind == ElementKind::Pendulum)
            .collect();
        let hangs_from = |e: &crate::eval::ElementDef| -> Option<String> {
            match &e.connection {
                Some(ConnectionRef::At(p)) => p
                    .base
                    .as_ref()
                    .map(|b| b.text.clone())
                    .filter(|t| all.iter().any(|o| o.name.text == *t)),
                _ => None,
            }
        };
        let mut order = Vec::with_capacity(all.len());
        let mut placed = crate::numerics::hash::FastSet::default();
        loop {
            let before = order.len();
            for e in &all {
                if !placed.contains(&e.name.text)
                    && hangs_from(e).is_none_or(|d| placed.contains(&d))
                {
                    placed.insert(e.name.text.clone());
                    order.push(*e);
                }
            }
            if order.len() == before {
                break;
            }
        }
        // What is left hangs in a cycle (itself included: `pendulum p at p@0.3 m`), or from
        // one: its pivot would be a point of a pendulum whose pivot is not known, which
        // reads as a fixed pivot. Each cycle is an error once, at the first of its
        // pendulums in the file; the pendulums left are broken, so nothing more is said.
        let unplaced: Vec<&crate::eval::ElementDef> = all
            .iter()
            .copied()
            .filter(|e| !placed.contains(&e.name.text))
            .collect();
        let mut reported: crate::numerics::hash::FastSet<String> =
            crate::numerics::hash::FastSet::default();
        for e in &unplaced {
            // Walk up from e until a pendulum repeats: the part from its first visit on
            // is the cycle (bounded: every step moves to an unplaced pendulum).
            let mut path: Vec<String> = vec![e.name.text.clone()];
            let mut at = *e;
            let cycle = loop {
                let Some(up) = hangs_from(at) else { break None };
                if let Some(i) = path.iter().position(|n| *n == up) {
                    break Some(path[i..].to_vec());
                }
                let Some(next) = unplaced.iter().find(|o| o.name.text == up) else {
                    break None;
                };
                path.push(up);
                at = next;
            };
            let Some(cycle) = cycle else { continue };
            if cycle.iter().any(|n| reported.contains(n)) {
                continue;
            }
            // Report at the member written first.
            let first = unplaced
                .iter()
                .find(|o| cycle.contains(&o.name.text))
                .copied()
                .unwrap_or(*e);
            let k = cycle
                .iter()
                .position(|n| *n == first.name.text)
                .unwrap_or(0);
            let mut chain: Vec<String> = cycle[k..]
                .iter()
                .chain(cycle[..k].iter())
                .map(|n| format!("`{n}`"))
                .collect();
            chain.push(chain[0].clone());
            let span = match &first.connection {
                Some(ConnectionRef::At(p)) => p.span,
                _ => first.connection_span.unwrap_or(first.name.span),
            };
            self.errors.push(ModelError::PendulumCycle {
                span,
                from: chain.get(1).cloned().unwrap_or_default(),
                chain: chain.join(" -> "),
            });
            reported.extend(cycle);
        }
        for e in &unplaced {
            if let Some(entry) = self.owners.get_mut(e.name.text.as_str()) {
                entry.0 = Owner::Broken;
            }
        }
        for e in order {
            let name = e.name.text.clone();
            let Some(&(Owner::Pendulum { angle, length }, _)) = self.owners.get(name.as_str())
            else {
                continue;
            };
            let pivot = match &e.connection {
                Some(ConnectionRef::At(p)) => match self.port_motion(p) {
                    Ok(port) if port.kind != PortKind::Rotation => port.lin,
                    Ok(_) => {
                        self.errors.push(ModelError::BadPort {
                            span: p.span,
                            message: "a pendulum hangs from a point that translates".into(),
                            label: "a rotation".into(),
                            help: Some(
                                "hang it from a mass, a point of a body (`AB@d`) or a support"
                                    .into(),
                            ),
                        });
                        continue;
                    }
                    Err(()) => continue,
                },
                None => Lin::default(),
                Some(_) => {
                    self.errors.push(ModelError::BadPort {
                        span: e.connection_span.unwrap_or(e.name.span),
                        message: "a pendulum hangs `at` a point, or from a fixed pivot".into(),
                        label: "not allowed here".into(),
                        help: Some(format!("write `pendulum {name} {{ ... }} at block`")),
                    });
                    continue;
                }
            };
            let mass = match e.param("mass") {
                Some(v) => match self.bind(v, Dim::MASS, "a pendulum's mass") {
                    Ok(m) if m >= 0.0 => m,
                    Ok(m) => {
                        let _ = self.positive(m, v.span, "a pendulum's mass", Dim::MASS);
                        continue;
                    }
                    Err(()) => continue,
                },
                None => 0.0,
            };
            let cg = match e.param("cg") {
                Some(v) => match self.bind(v, Dim::LENGTH, "a pendulum's centre of mass") {
                    Ok(x) => {
                        if self.within_bar(x, v.span, &name, length).is_err() {
                            continue;
                        }
                        x
                    }
                    Err(()) => continue,
                },
                None => length,
            };
            let inertia = match e.param("inertia") {
                Some(v) => match self.bind(v, KG_M2, "a pendulum's moment of inertia") {
                    Ok(i) => i,
                    Err(()) => continue,
                },
                None => 0.0,
            };
            if let Some(ConnectionRef::At(p)) = &e.connection {
                if let (Some(b), PortAccessRef::At(q)) = (&p.base, &p.access) {
                    if let (Some(&(Owner::Pendulum { angle: up, .. }, _)), Ok(d)) =
                        (self.owners.get(b.text.as_str()), q.value.bind(Dim::LENGTH))
                    {
                        self.hung_from.insert(name.clone(), (b.text.clone(), up, d));
                    }
                }
            }
            let cg_lin = pivot.add_scaled(&Lin::coord(angle), cg);
            let large = e.word("large").is_some_and(|w| w.text == "true");
            if large && !self.large_pendulum(e, &pivot, mass, cg, angle) {
                continue;
            }
            if mass > 0.0 {
                self.point_mass(&name, e.name.span, mass, &cg_lin);
                // Its weight loads what it hangs from (the vertical terms of the pivot);
                // on the angle it acts through the gravity stiffness below instead.
                self.model.weights.push(Weight {
                    element: name.clone(),
                    mass,
                    lin: cg_lin,
                    up: Lin::default(),
                });
                if !large {
                    self.gravity_link(&name, e.name.span, mass, &name, cg, angle);
                }
            }
            if inertia > 0.0 {
                self.model.inertias.push(InertiaStamp {
                    element: name.clone(),
                    span: e.name.span,
                    value: inertia,
                    kind: CoordKind::Rotation,
                    lin: Lin::coord(angle),
                    derivation: None,
                });
            }
            self.pivots.insert(name, pivot);
        }
    }

    /// `large = true` (language rule 21): the full restoring moment m g d sin(theta) as a
    /// force law on the angle, in place of its linearization m g d theta. Exact for a
    /// pendulum on a fixed pivot that carries nothing; one that hangs from a moving point or
    /// carries elements at its points (whose motion is then d sin(theta) across and
    /// d (1 - cos(theta)) up) is refused, since those motions are not yet exact here.
    fn large_pendulum(
        &mut self,
        e: &ElementDef,
        pivot: &Lin,
        mass: f64,
        cg: f64,
        angle: CoordId,
    ) -> bool {
        let name = &e.name.text;
        let refers = |p: &PortRef| p.base.as_ref().is_some_and(|b| b.text == *name);
        let carried = self.program.elements.iter().find(|o| {
            o.name.text != *name
                && match &o.connection {
                    Some(ConnectionRef::Between(a, b)) => refers(a) || refers(b),
                    Some(ConnectionRef::On(p)) | Some(ConnectionRef::At(p)) => refers(p),
                    None => false,
                }
        });
        let span = e.word("large").map_or(e.name.span, |w| w.span);
        if !pivot.terms.is_empty() || pivot.support.is_some() {
            self.errors.push(ModelError::NotAvailable {
                span,
                message: format!("the large-angle pendulum `{name}` hangs from a moving point"),
                label: "large = true".into(),
                help: Some("a large-angle pendulum swings about a fixed pivot in this version; hang it from ground, or leave `large` out for the linearized pendulum".into()),
            });
            return false;
        }
        if let Some(o) = carried {
            self.errors.push(ModelError::NotAvailable {
                span,
                message: format!(
                    "the large-angle pendulum `{name}` carries `{}`",
                    o.name.text
                ),
                label: "large = true".into(),
                help: Some("a large-angle pendulum carries nothing in this version (the motion of its points is not linear in the angle); leave `large` out for the linearized pendulum".into()),
            });
            return false;
        }
        if mass > 0.0 {
            use crate::numerics::force_law::{Func1, Op, Tape};
            // M = m g d sin(theta): the moment of the weight about the pivot.
            let tape = Tape {
                ops: vec![
                    Op::Const {
                        value: mass * self.model.g * cg,
                    },
                    Op::Delta,
                    Op::Call1 {
                        function: Func1::Sin,
                    },
                    Op::Mul,
                ],
            };
            self.model.laws.push(ForceLaw {
                element: format!("{name} (gravity)"),
                span: e.name.span,
                kind: CoordKind::Rotation,
                delta: Lin::coord(angle),
                law: Law::Expr(tape),
                word: "pendulum",
                from: "ground".into(),
                to: name.clone(),
            });
        }
        true
    }

    /// The gravity stiffness m g d of a mass hanging d below a pendulum's pivot.
    /// The gravity stiffness of a weight hanging under pendulum `pendulum`, d below its
    /// pivot: m g d on that pendulum's angle, and, when the pendulum itself hangs from
    /// another one, m g d' on each pendulum up the chain (V = m g sum_j d_j (1 - cos
    /// theta_j) for the weight's height under a chain of absolute angles theta_j).
    pub(super) fn gravity_link(
        &mut self,
        name: &str,
        span: Span,
        mass: f64,
        pendulum: &str,
        d: f64,
        angle: CoordId,
    ) {
        let g = self.model.g;
        let (mut at, mut d, mut angle) = (pendulum.to_string(), d, angle);
        // Bounded by the number of pendulums: a cycle of pendulums is refused elsewhere.
        for _ in 0..=self.hung_from.len() {
            self.model.springs.push(Link {
                element: format!("{name} (gravity)"),
                span,
                value: mass * g * d,
                kind: CoordKind::Rotation,
                delta: Lin::coord(angle),
                loss: 0.0,
                from: "ground".into(),
                to: name.to_string(),
            });
            match self.hung_from.get(&at) {
                Some((up, up_angle, up_d)) => {
                    (at, d, angle) = (up.clone(), *up_d, *up_angle);
                }
                None => break,
            }
        }
    }
}
