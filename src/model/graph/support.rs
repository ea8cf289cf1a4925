//! `support`: ground moving as a prescribed time function; its ports are its motion.

use super::*;

impl Builder<'_> {
    /// `support NAME = MOTION`: a prescribed motion y(t), a translation or a rotation by its
    /// unit (a rotation in cycles or degrees brought to radians).
    pub(super) fn support(&mut self, e: &ElementDef) -> Owner {
        let name = &e.name.text;
        let i = self.model.supports.len();
        match &e.value {
            Some(v) => {
                let sig = v.value.as_signal();
                let kind = sig.as_ref().and_then(|s| {
                    let one = Quantity::new(1.0, s.dim);
                    if one.bind(Dim::LENGTH).is_ok() && !s.dim.without_angles().is_none() {
                        Some(CoordKind::Translation)
                    } else if one.bind(Dim::RADIAN).is_ok() {
                        Some(CoordKind::Rotation)
                    } else {
                        None
                    }
                });
                match (sig, kind) {
                    (Some(mut s), Some(kind)) => {
                        // Bring a rotation in cycles or degrees to radians.
                        let f = Quantity::new(1.0, s.dim).bind(kind.dim()).unwrap_or(1.0);
                        if f != 1.0 {
                            s.signal = crate::eval::Signal::Scaled {
                                factor: f,
                                signal: Box::new(s.signal),
                            };
                        }
                        s.dim = kind.dim();
                        self.model.supports.push(Support {
                            name: name.clone(),
                            span: e.name.span,
                            signal: s,
                            kind,
                            columns: (),
                        });
                    }
                    (s, _) => {
                        self.errors.push(ModelError::Mismatch {
                            span: v.span,
                            context: "a support's motion".into(),
                            expected: "a displacement (`m`) or a rotation (`rad`)".into(),
                            found: s.map_or("not a time function".into(), |s| crate::eval::unit_label(s.dim)),
                            help: Some("e.g. `support base = harmonic(amplitude = 2 mm, frequency = 10 Hz)`".into()),
                        });
                    }
                }
            }
            None => self.errors.push(ModelError::Missing {
                span: e.name.span,
                message: format!("support `{name}` needs its motion"),
                label: "no value".into(),
                help: Some(format!(
                    "e.g. `support {name} = harmonic(amplitude = 1 mm, frequency = 5 Hz)`"
                )),
            }),
        }
        if self.model.supports.len() > i {
            Owner::Support(i)
        } else {
            Owner::Broken
        }
    }
}
