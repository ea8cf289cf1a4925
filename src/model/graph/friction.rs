//! `friction`: Coulomb contacts, their kinetic and static forces from `force`, or `mu` and a
//! normal force (given, or the weight of the one mass they touch).

use super::*;

impl Builder<'_> {
    /// (kinetic, static, normal given): a `force`, or `mu` (and `static`) times `normal`.
    /// Without `normal`, the coefficients are kept per newton and the weight of the mass
    /// the element touches is applied once the masses are known (`friction_normals`).
    pub(super) fn friction_params(&mut self, e: &ElementDef) -> R<(f64, f64, Option<f64>)> {
        let (fk, fs, normal) = self.friction_values(e)?;
        // Static below sliding friction would break away and re-stick without end.
        if let Some(s) = e.param("static").filter(|_| fs < fk * (1.0 - 1e-12)) {
            let (shown_s, shown_k) = if e.param("force").is_some() {
                (
                    format_quantity(Quantity::new(fs, Dim::FORCE)),
                    format_quantity(Quantity::new(fk, Dim::FORCE)),
                )
            } else {
                // The coefficients as written (times `normal` when it is given).
                let per = normal.unwrap_or(1.0).max(f64::MIN_POSITIVE);
                (
                    format!("mu_s = {}", format_sig(fs / per, 4)),
                    format!("mu = {}", format_sig(fk / per, 4)),
                )
            };
            self.errors.push(ModelError::StaticBelowKinetic {
                span: s.span,
                name: e.name.text.clone(),
                fs: shown_s,
                fk: shown_k,
            });
            return Err(());
        }
        Ok((fk, fs, normal))
    }

    pub(super) fn friction_values(&mut self, e: &ElementDef) -> R<(f64, f64, Option<f64>)> {
        match (e.param("force"), e.param("mu")) {
            (Some(fv), None) => {
                let f = self.bind(fv, Dim::FORCE, "a friction force")?;
                let f = self.friction_magnitude(e, fv, f, "`force`", Dim::FORCE)?;
                // With a given force, `static` is the static friction force.
                let fs = match e.param("static") {
                    Some(s) => {
                        let x = self.bind(s, Dim::FORCE, "a static friction force")?;
                        self.friction_magnitude(e, s, x, "`static`", Dim::FORCE)?
                    }
                    None => f,
                };
                Ok((f, fs, Some(f)))
            }
            (None, Some(mv)) => {
                let mu = self.bind(mv, Dim::NONE, "a friction coefficient")?;
                let mu = self.friction_magnitude(e, mv, mu, "`mu`", Dim::NONE)?;
                let mu_s = match e.param("static") {
                    Some(s) => {
                        let x = self.bind(s, Dim::NONE, "a static friction coefficient")?;
                        self.friction_magnitude(e, s, x, "`static`", Dim::NONE)?
                    }
                    None => mu,
                };
                match e.param("normal") {
                    Some(nv) => {
                        let n = self.bind(nv, Dim::FORCE, "a normal force")?;
                        let n = self.friction_magnitude(e, nv, n, "`normal`", Dim::FORCE)?;
                        Ok((mu * n, mu_s * n, Some(n)))
                    }
                    None => Ok((mu, mu_s, None)),
                }
            }
            _ => {
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("friction `{}` needs `force` or `mu`", e.name.text),
                    label: "one of them".into(),
                    help: Some("e.g. `friction f { mu = 0.1 } between ground and m` or `{ force = 9.81 N }`".into()),
                });
                Err(())
            }
        }
    }

    /// A friction force, coefficient or normal force is a magnitude: Coulomb friction
    /// F = mu N opposes the sliding velocity, so a negative value would push along it and
    /// feed energy in (a free "decay" that grows), and a non-finite one has no meaning.
    /// Zero is allowed (no friction).
    pub(super) fn friction_magnitude(
        &mut self,
        e: &ElementDef,
        v: &Spanned<Value>,
        x: f64,
        key: &str,
        dim: Dim,
    ) -> R<f64> {
        if x >= 0.0 && x.is_finite() {
            return Ok(x);
        }
        self.errors.push(ModelError::NegativeFriction {
            span: v.span,
            name: e.name.text.clone(),
            key: key.into(),
            value: if dim == Dim::NONE {
                format_sig(x, 4)
            } else {
                format_quantity(Quantity::new(x, dim))
            },
        });
        Err(())
    }

    /// `normal` defaults to the weight of the one mass a friction element touches.
    pub(super) fn friction_normals(&mut self) {
        for i in std::mem::take(&mut self.pending_normal) {
            let f = &self.model.frictions[i];
            let coords: Vec<CoordId> = f.delta.terms.iter().map(|(c, _)| *c).collect();
            let masses: Vec<(String, f64)> = self
                .model
                .inertias
                .iter()
                .filter(|s| {
                    s.kind == CoordKind::Translation
                        && s.lin.terms.len() == 1
                        && coords.contains(&s.lin.terms[0].0)
                })
                .map(|s| (s.element.clone(), s.value))
                .collect();
            match masses.as_slice() {
                [(name, m)] => {
                    let n = m * self.model.g;
                    let f = &mut self.model.frictions[i];
                    f.kinetic *= n;
                    f.static_force *= n;
                    f.normal_note = Some(format!(
                        "normal force = weight of {name} = {} (g = {})",
                        format_quantity(Quantity::new(n, Dim::FORCE)),
                        format_quantity(Quantity::new(self.model.g, Dim::new(0, 1, -2, 0)))
                    ));
                }
                _ => {
                    let (name, span) = (f.element.clone(), f.span);
                    self.errors.push(ModelError::Missing {
                        span,
                        message: format!("friction `{name}` touches {} masses: its normal force is not the weight of one", masses.len()),
                        label: "no `normal`".into(),
                        help: Some(format!("give it: `friction {name} {{ mu = ..., normal = 100 N }}`")),
                    });
                }
            }
        }
    }
}
