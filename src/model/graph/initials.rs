//! `initial`: the initial displacement and velocity of coordinates, for the transient
//! analyses; on a bare member, shapes along it sampled at its nodes.

use super::*;

/// Per coordinate given an initial condition: its place in `Model::initials` and the spans
/// of the displacement and velocity given so far.
type InitialsGiven = HashMap<CoordId, (usize, Option<Span>, Option<Span>)>;

impl Builder<'_> {
    pub(super) fn initials(&mut self) {
        let program = self.program;
        // Several `initial` statements on one coordinate merge (one may give the
        // displacement, another the velocity); the spans of the keys given so far, per
        // coordinate, find a key given twice, which is an error rather than the last one
        // silently winning (or, as before, a later statement dropping an earlier key).
        let mut given: InitialsGiven = HashMap::default();
        for i in &program.initials {
            if let Some(shape) = &i.shape {
                self.member_initial(i, shape, &mut given);
                continue;
            }
            let Ok(c) = self.single_coord(&i.coordinate, "`initial`") else {
                continue;
            };
            let coord = &self.model.coordinates[c.index()];
            let kind = coord.kind;
            if let Some(con) = self.model.constraints.iter().find(|x| x.coordinate == c) {
                let by: Vec<String> = con
                    .terms
                    .iter()
                    .map(|(d, _)| format!("`{}`", self.model.coordinates[d.index()].name))
                    .collect();
                let tie = con.by.split(',').next().unwrap_or("constrain");
                self.errors.push(ModelError::InitialOnEliminated {
                    span: i.coordinate.span,
                    name: coord.name.clone(),
                    by: if tie == "constrain" {
                        "a `constrain`".into()
                    } else {
                        format!("`{tie}`")
                    },
                    help: if tie == "constrain" {
                        format!("give the initial condition on {} instead", by.join(" or "))
                    } else {
                        format!(
                            "give the initial condition on {} instead, or write the tie's ports the other way round to keep `{}`",
                            by.join(" or "),
                            coord.name
                        )
                    },
                });
                continue;
            }
            let mut x0 = 0.0;
            let mut v0 = 0.0;
            if let Some(d) = &i.displacement {
                if kind == CoordKind::Rotation && !d.value.dim.has_angle() && d.value.value != 0.0 {
                    self.errors.push(ModelError::AngleRequired {
                        span: d.span,
                        what: format!("the initial displacement of rotation `{}`", coord.name),
                        help: "write e.g. `displacement = 2 deg` or `0.01 rad`".into(),
                    });
                    continue;
                }
                match d.value.bind(kind.dim()) {
                    Ok(x) => x0 = x,
                    Err(_) => {
                        self.errors.push(slot_err(
                            d.span,
                            "an initial displacement",
                            kind.dim(),
                            d.value.dim,
                        ));
                        continue;
                    }
                }
            }
            if let Some(v) = &i.velocity {
                let slot = kind.dim().div(Dim::TIME);
                match v.value.bind(slot) {
                    Ok(x) => v0 = x,
                    Err(_) => {
                        self.errors.push(slot_err(
                            v.span,
                            "an initial velocity",
                            slot,
                            v.value.dim,
                        ));
                        continue;
                    }
                }
            }
            let d_span = i.displacement.as_ref().map(|d| d.span);
            let v_span = i.velocity.as_ref().map(|v| v.span);
            self.record_initial(c, (x0, d_span), (v0, v_span), i.span, &mut given);
        }
    }

    /// One coordinate's initial displacement and velocity, each with the span of the key
    /// that gave it (None: not given here). Several statements on one coordinate merge;
    /// a key given twice is `vib::model::duplicate_initial` at both (false).
    fn record_initial(
        &mut self,
        c: CoordId,
        (x0, d_span): (f64, Option<Span>),
        (v0, v_span): (f64, Option<Span>),
        span: Span,
        given: &mut InitialsGiven,
    ) -> bool {
        let Some(&(at, d_first, v_first)) = given.get(&c) else {
            given.insert(c, (self.model.initials.len(), d_span, v_span));
            self.model.initials.push(Initial {
                coordinate: c,
                displacement: x0,
                velocity: v0,
                span,
            });
            return true;
        };
        let name = self.model.coordinates[c.index()].name.clone();
        let mut twice = false;
        for (key, now, first) in [
            ("displacement", d_span, d_first),
            ("velocity", v_span, v_first),
        ] {
            if let (Some(span), Some(first)) = (now, first) {
                self.errors.push(ModelError::DuplicateInitial {
                    span,
                    first,
                    name: name.clone(),
                    key: key.into(),
                });
                twice = true;
            }
        }
        if twice {
            return false;
        }
        let merged = &mut self.model.initials[at];
        if d_span.is_some() {
            merged.displacement = x0;
        }
        if v_span.is_some() {
            merged.velocity = v0;
        }
        given.insert(c, (at, d_first.or(d_span), v_first.or(v_span)));
        true
    }

    /// `initial B { displacement = EXPR, velocity = EXPR }` on a member: each shape (a
    /// function of the position x, or a constant) sampled at the member's nodes, its value
    /// on the field coordinates and, on a beam, its derivative on the slopes. A node the
    /// model holds at 0 (a fixed end, a support) must have a shape of 0 there; a node tied
    /// to another port takes that port's value (not set here).
    fn member_initial(
        &mut self,
        i: &crate::eval::InitialDef,
        shape: &crate::eval::InitialShape,
        given: &mut InitialsGiven,
    ) {
        let Some(b) = i
            .coordinate
            .base
            .as_ref()
            .and_then(|n| self.model.members.iter().position(|m| m.name == n.text))
        else {
            return;
        };
        let member = self.model.members[b].clone();
        let field_kind = if member.form == member::MemberForm::Shaft {
            CoordKind::Rotation
        } else {
            CoordKind::Translation
        };
        // Each shape as (value and slope at x, in SI), after its dimension is checked.
        // (the shape in SI, the span of its key).
        type Shape = (crate::eval::Signal, Span);
        let mut sample = |v: &Option<Spanned<Value>>,
                          slot: Dim,
                          what: &str|
         -> Result<Option<Shape>, ()> {
            let Some(v) = v else { return Ok(None) };
            let help = "a function of the position `x` along the member, e.g. `1 cm * sin(pi * x / B.length)`";
            match self.signal_in(v, slot, what, Some(help)) {
                Some(s) => Ok(Some((s.signal, v.span))),
                None => Err(()),
            }
        };
        let Ok(disp) = sample(&shape.displacement, field_kind.dim(), "an initial shape") else {
            return;
        };
        let Ok(vel) = sample(
            &shape.velocity,
            field_kind.dim().div(Dim::TIME),
            "an initial velocity shape",
        ) else {
            return;
        };
        let d_span = disp.as_ref().map(|(_, s)| *s);
        let v_span = vel.as_ref().map(|(_, s)| *s);
        // The value and the slope at x.
        let at = |f: &Option<Shape>, x: f64| {
            f.as_ref().map_or((0.0, 0.0), |(sig, _)| {
                let j = sig.jet(x);
                (j.value(), j.derivative(1))
            })
        };
        let scale = member
            .nodes
            .iter()
            .map(|n| {
                at(&disp, n.position)
                    .0
                    .abs()
                    .max(at(&vel, n.position).0.abs())
            })
            .fold(0.0f64, f64::max);
        for node in &member.nodes {
            let (w, dw) = at(&disp, node.position);
            let (v, dv) = at(&vel, node.position);
            let slots = [(node.field, w, v, false), (node.slope, dw, dv, true)];
            for (coord, x0, v0, is_slope) in slots {
                if is_slope && member.form != member::MemberForm::Beam {
                    continue;
                }
                // Held at 0 by `ends` (no coordinate) or by a support (eliminated with no
                // terms): the shape, or on a slope its derivative, must vanish there; a
                // node tied to another port takes that port's value.
                let held = match coord {
                    None => Some("its end holds it"),
                    Some(c) => match self.model.constraints.iter().find(|x| x.coordinate == c) {
                        Some(con) if con.terms.is_empty() => Some("a support holds it"),
                        Some(_) => continue,
                        None => None,
                    },
                };
                if let Some(why) = held {
                    let size = if is_slope { member.uniform.length } else { 1.0 };
                    if x0.abs().max(v0.abs()) * size > 1e-9 * scale.max(1e-300) {
                        self.errors.push(ModelError::Member {
                            span: d_span.or(v_span).unwrap_or(i.span),
                            message: format!(
                                "the initial shape of `{}` is not 0 at {} m{}, where {why}",
                                member.name,
                                node.position,
                                if is_slope { " in slope" } else { "" }
                            ),
                            label: "not admissible".into(),
                            help: Some("an initial shape meets the member's ends and supports: e.g. `sin(pi * x / B.length)` on a pinned beam".into()),
                        });
                        return;
                    }
                    continue;
                }
                let Some(c) = coord else { continue };
                if !self.record_initial(c, (x0, d_span), (v0, v_span), i.span, given) {
                    return;
                }
            }
        }
    }
}
