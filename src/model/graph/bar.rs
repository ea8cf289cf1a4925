//! `bar`: a rigid bar on a pivot (one angle) or free (its centre's x and its angle), its
//! inertia about the pivot by the parallel-axis theorem, its weight at the centre of mass.

use super::*;

impl Builder<'_> {
    pub(super) fn bar(&mut self, e: &ElementDef) -> R<Owner> {
        let name = e.name.text.clone();
        let help = "e.g. `bar AB { mass = 10 kg, length = 2 m, pivot = 0.5 m }`";
        let mv = self.need(e, "mass", help)?;
        let m = self.bind(mv, Dim::MASS, "a bar's mass")?;
        if m < 0.0 {
            self.errors.push(ModelError::NonPositiveMass {
                span: mv.span,
                what: "a bar's mass".into(),
                value: format_quantity(Quantity::new(m, Dim::MASS)),
            });
            return Err(());
        }
        let lv = self.need(e, "length", help)?;
        let l = self.bind(lv, Dim::LENGTH, "a bar's length")?;
        self.positive(l, lv.span, "a bar's length", Dim::LENGTH)?;
        let cg = match e.param("cg") {
            Some(v) => {
                let x = self.bind(v, Dim::LENGTH, "a bar's centre of mass")?;
                self.within_bar(x, v.span, &name, l)?;
                x
            }
            None => l / 2.0,
        };
        let (i_cg, i_text) = match e.param("inertia") {
            Some(v) => {
                let i = self.bind(v, KG_M2, "a bar's moment of inertia")?;
                if i < 0.0 {
                    self.positive(i, v.span, "a bar's moment of inertia", KG_M2)?;
                }
                (i, format_quantity(Quantity::new(i, KG_M2)))
            }
            None => (
                m * l * l / 12.0,
                format!(
                    "{} * ({})^2 / 12",
                    format_quantity(Quantity::new(m, Dim::MASS)),
                    format_quantity(Quantity::new(l, Dim::LENGTH))
                ),
            ),
        };
        let massless = m == 0.0 && i_cg == 0.0;
        match e.param("pivot") {
            Some(pv) => {
                let pivot = self.bind(pv, Dim::LENGTH, "a bar's pivot position")?;
                self.within_bar(pivot, pv.span, &name, l)?;
                let angle = self.new_coord(
                    name.clone(),
                    CoordKind::Rotation,
                    &name,
                    e.name.span,
                    massless,
                );
                let arm = cg - pivot;
                // Parallel-axis theorem: I_pivot = I_cg + m d^2.
                let i_pivot = i_cg + m * arm * arm;
                if i_pivot > 0.0 {
                    let derivation = if arm != 0.0 {
                        format!(
                            "{i_text} + {} * ({})^2",
                            format_quantity(Quantity::new(m, Dim::MASS)),
                            format_quantity(Quantity::new(arm.abs(), Dim::LENGTH))
                        )
                    } else {
                        i_text
                    };
                    self.model.inertias.push(InertiaStamp {
                        element: name.clone(),
                        span: e.name.span,
                        value: i_pivot,
                        kind: CoordKind::Rotation,
                        lin: Lin::coord(angle),
                        derivation: Some(derivation),
                    });
                }
                if m > 0.0 {
                    self.model.weights.push(Weight {
                        element: name.clone(),
                        mass: m,
                        lin: Lin {
                            terms: vec![(angle, arm)],
                            support: None,
                        },
                        up: Lin::default(),
                    });
                }
                Ok(Owner::PivotBar {
                    angle,
                    pivot,
                    length: l,
                })
            }
            None => {
                let x = self.new_coord(
                    format!("{name}.x"),
                    CoordKind::Translation,
                    &name,
                    e.name.span,
                    m == 0.0,
                );
                let angle = self.new_coord(
                    format!("{name}.angle"),
                    CoordKind::Rotation,
                    &name,
                    e.name.span,
                    i_cg == 0.0,
                );
                if m > 0.0 {
                    self.centre_mass(&name, e.name.span, m, x);
                }
                if i_cg > 0.0 {
                    self.rotary_inertia(&name, e.name.span, i_cg, Lin::coord(angle), Some(i_text));
                }
                Ok(Owner::FreeBar {
                    x,
                    angle,
                    cg,
                    length: l,
                })
            }
        }
    }

    pub(super) fn within_bar(&mut self, x: f64, span: Span, name: &str, l: f64) -> R<()> {
        if x < -1e-12 * l || x > l * (1.0 + 1e-12) {
            self.errors.push(ModelError::OutsideBar {
                span,
                name: name.into(),
                value: format_quantity(Quantity::new(x, Dim::LENGTH)),
                length: format_quantity(Quantity::new(l, Dim::LENGTH)),
            });
            return Err(());
        }
        Ok(())
    }
}
