//! `beam_spring`: a massless uniform beam used as a spring at several points. Its
//! flexibility matrix A (A_ij: deflection at point i per unit load at point j, from the
//! beam deflection formulas of `eval::library::beam_flexibility`) couples the points; the
//! element adds K_e = A^-1 on their displacements (the stiffness matrix is the inverse of
//! the flexibility matrix of the same points: Rao ch. 6, influence coefficients).

use super::*;
use crate::eval::library::{beam_flexibility, BeamSupport};

impl Builder<'_> {
    pub(super) fn beam_spring(&mut self, e: &ElementDef) -> R<()> {
        let name = e.name.text.clone();
        let example = "e.g. `beam_spring B { E = 210 GPa, I = 1.5e-5 m^4, length = 3 m, ends = simply_supported, points = [m1, m2], at = [1 m, 2 m] }`";
        if let Some(span) = e.connection_span {
            self.errors.push(ModelError::BadPort {
                span,
                message: "a beam_spring names its points in its block".into(),
                label: "not allowed here".into(),
                help: Some(example.into()),
            });
            return Err(());
        }
        if let Some(v) = &e.value {
            self.errors.push(ModelError::BadPort {
                span: v.span,
                message: "a beam_spring takes no value: its stiffness comes from E, I and the ends"
                    .into(),
                label: "not allowed here".into(),
                help: Some(example.into()),
            });
            return Err(());
        }
        let ei = self.bending_stiffness(e, example)?;
        let lv = self.need(e, "length", example)?;
        let l = self.bind(lv, Dim::LENGTH, "a beam's length")?;
        self.positive(l, lv.span, "a beam's length", Dim::LENGTH)?;
        let Some(ends) = e.word("ends") else {
            self.need(
                e,
                "ends",
                "`ends` is cantilever, simply_supported, fixed_fixed or fixed_pinned",
            )?;
            return Err(());
        };
        let support = match ends.text.as_str() {
            "cantilever" => BeamSupport::Cantilever,
            "simply_supported" => BeamSupport::SimplySupported,
            "fixed_fixed" => BeamSupport::FixedFixed,
            _ => BeamSupport::FixedPinned,
        };
        let Some(points) = e.port_list("points") else {
            self.need(e, "points", example)?;
            return Err(());
        };
        let at = self.need(e, "at", example)?;
        let positions: Vec<(f64, Span)> = match &at.value {
            Value::List(items) => {
                let mut out = Vec::new();
                for q in items {
                    match q.bind(Dim::LENGTH) {
                        Ok(x) => out.push((x, at.span)),
                        Err(_) => {
                            self.errors.push(slot_err(
                                at.span,
                                "a position along a beam",
                                Dim::LENGTH,
                                q.dim,
                            ));
                            return Err(());
                        }
                    }
                }
                out
            }
            Value::Quantity(_) => vec![(
                self.bind(at, Dim::LENGTH, "a position along a beam")?,
                at.span,
            )],
            other => {
                self.errors.push(ModelError::Mismatch {
                    span: at.span,
                    context: "a beam's points".into(),
                    expected: "a list of positions `[1 m, 2 m]`".into(),
                    found: other.describe(),
                    help: None,
                });
                return Err(());
            }
        };
        if positions.len() != points.value.len() {
            self.errors.push(ModelError::Missing {
                span: at.span,
                message: format!(
                    "`beam_spring {name}` has {} point{} and {} position{}",
                    points.value.len(),
                    if points.value.len() == 1 { "" } else { "s" },
                    positions.len(),
                    if positions.len() == 1 { "" } else { "s" }
                ),
                label: "one position per point".into(),
                help: Some(
                    "`at` gives each point's distance from end A, in the order of `points`".into(),
                ),
            });
            return Err(());
        }
        let mut lins = Vec::new();
        for p in &points.value {
            let port = self.port(p)?;
            if port.kind != PortKind::Translation || port.lin.support.is_some() {
                self.errors.push(ModelError::BadPort {
                    span: p.span,
                    message: "a beam's point is a translating body or a point of one".into(),
                    label: match port.kind {
                        PortKind::Ground => "ground".into(),
                        PortKind::Rotation => "a rotation".into(),
                        PortKind::Translation => "a support".into(),
                    },
                    help: Some(if port.lin.support.is_some() {
                        "a beam on a moving support is not available".into()
                    } else {
                        "the beam's own supports are set by `ends`; list the masses it carries"
                            .into()
                    }),
                });
                return Err(());
            }
            if lins.iter().any(|(_, l): &(String, Lin)| *l == port.lin) {
                self.errors.push(ModelError::BadPort {
                    span: p.span,
                    message: format!("`{}` is listed twice", port.text),
                    label: "again".into(),
                    help: Some("a body sits at one point of the beam".into()),
                });
                return Err(());
            }
            lins.push((port.text.clone(), port.lin));
        }
        for &(x, span) in &positions {
            if !(0.0..=l).contains(&x) {
                self.errors.push(ModelError::OutsideBar {
                    span,
                    name: name.clone(),
                    value: format_quantity(Quantity::new(x, Dim::LENGTH)),
                    length: format_quantity(Quantity::new(l, Dim::LENGTH)),
                });
                return Err(());
            }
        }
        let n = positions.len();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] =
                    beam_flexibility(support, ei, 1.0, l, positions[j].0, positions[i].0);
            }
        }
        for (i, (text, _)) in lins.iter().enumerate() {
            if a[i * n + i].is_nan() || a[i * n + i] <= 0.0 {
                self.errors.push(ModelError::BadPort {
                    span: at.span,
                    message: format!(
                        "`{text}` is at {} of a {} beam, where it cannot move",
                        format_quantity(Quantity::new(positions[i].0, Dim::LENGTH)),
                        ends.text.replace('_', "-")
                    ),
                    label: "at a support".into(),
                    help: Some(
                        "a point on a support is held: leave it out, or move it along the beam"
                            .into(),
                    ),
                });
                return Err(());
            }
        }
        let Some(k) = nalgebra::DMatrix::from_row_slice(n, n, &a).try_inverse() else {
            self.errors.push(ModelError::BadPort {
                span: at.span,
                message: "two of the beam's points are at one position".into(),
                label: "positions".into(),
                help: Some("put bodies at one point on the beam as one body".into()),
            });
            return Err(());
        };
        let stiffness: Vec<f64> = (0..n * n).map(|x| k[(x / n, x % n)]).collect();
        let mut touched: Vec<CoordId> = lins.iter().flat_map(|(_, l)| Self::coords_of(l)).collect();
        touched.sort();
        touched.dedup();
        self.model.edges.push(Edge {
            element: name.clone(),
            kind: "beam_spring".into(),
            from: Vec::new(),
            to: touched,
            label: format!("{name} (beam)"),
            value: None,
        });
        self.model.beam_springs.push(BeamSpring {
            element: name,
            span: e.name.span,
            points: lins,
            positions: positions.iter().map(|p| p.0).collect(),
            flexibility: a,
            stiffness,
            description: format!(
                "{} beam, EI = {} N*m^2, length {}",
                ends.text.replace('_', "-"),
                crate::units::format_sig(ei, 4),
                format_quantity(Quantity::new(l, Dim::LENGTH))
            ),
        });
        Ok(())
    }

    /// EI from `EI`, or from `E` and `I`.
    fn bending_stiffness(&mut self, e: &ElementDef, example: &str) -> R<f64> {
        let nm2 = Dim::new(1, 3, -2, 0);
        if let Some(v) = e.param("EI") {
            if let Some(other) = e.param("E").or(e.param("I")) {
                self.errors.push(ModelError::Missing {
                    span: other.span,
                    message: "give `EI`, or `E` and `I`, not both".into(),
                    label: "second way to give EI".into(),
                    help: None,
                });
                return Err(());
            }
            let ei = self.bind(v, nm2, "a beam's bending stiffness EI")?;
            return self.positive(ei, v.span, "a beam's bending stiffness", nm2);
        }
        let ev = self.need(e, "E", example)?;
        let ee = self.bind(ev, Dim::new(1, -1, -2, 0), "a beam's Young's modulus")?;
        self.positive(ee, ev.span, "a Young's modulus", Dim::new(1, -1, -2, 0))?;
        let iv = self.need(e, "I", example)?;
        let i = self.bind(iv, Dim::new(0, 4, 0, 0), "a beam's second moment of area")?;
        self.positive(i, iv.span, "a second moment of area", Dim::new(0, 4, 0, 0))?;
        Ok(ee * i)
    }
}
