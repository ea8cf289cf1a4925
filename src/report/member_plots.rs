//! Shapes along members as SVG plots (`--out DIR`): mode shapes and static deflected
//! shapes against the position along each member, from the coordinate values a result
//! gives at the member's nodes. Between nodes a beam's field is the Hermite cubic of the
//! end values and slopes (the finite element's own interpolation; the exact route's
//! shapes are sampled at the same nodes), any other member's is linear.

use super::svg::{Plot, Scale, Series};
use crate::model::member::MemberForm;
use crate::model::Model;
use std::collections::HashMap;

/// Points drawn per element of a beam between its nodes.
const PER_ELEMENT: usize = 8;

/// One curve to draw: its legend and its value per coordinate name (a coordinate the
/// result does not name is left out of the curve; a node a fixed end holds is 0).
pub struct Curve<'a> {
    pub name: String,
    pub values: HashMap<&'a str, f64>,
}

/// One plot per member: (file suffix, plot). `normalize` scales each curve to a largest
/// magnitude of 1 on that member (mode shapes); otherwise the values are drawn as given,
/// with `y_label`.
pub fn plots(
    model: &Model,
    curves: &[Curve<'_>],
    title: &str,
    y_label: &str,
    normalize: bool,
) -> Vec<(String, Plot)> {
    let mut out = Vec::new();
    for member in &model.members {
        let bending = member.form == MemberForm::Beam;
        let value = |c: &Curve, coord: Option<crate::model::CoordId>| -> Option<f64> {
            match coord {
                None => Some(0.0),
                Some(id) => {
                    let name = model.coordinates.get(id.index())?.name.as_str();
                    c.values.get(name).copied()
                }
            }
        };
        let mut series = Vec::new();
        for c in curves {
            let mut points: Vec<(f64, f64)> = Vec::new();
            for pair in member.nodes.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let (Some(wa), Some(wb)) = (value(c, a.field), value(c, b.field)) else {
                    continue;
                };
                let slopes = if bending {
                    value(c, a.slope).zip(value(c, b.slope))
                } else {
                    None
                };
                let l = b.position - a.position;
                let steps = if slopes.is_some() { PER_ELEMENT } else { 1 };
                for k in 0..=steps {
                    if k == 0 && !points.is_empty() {
                        continue;
                    }
                    let s = k as f64 / steps as f64;
                    let w = match slopes {
                        Some((ta, tb)) => hermite(wa, ta, wb, tb, l, s),
                        None => wa + (wb - wa) * s,
                    };
                    points.push((a.position + s * l, w));
                }
            }
            if points.is_empty() {
                continue;
            }
            if normalize {
                let top = points.iter().fold(0.0f64, |m, p| m.max(p.1.abs()));
                if !(top > 0.0 && top.is_finite()) {
                    continue;
                }
                for p in &mut points {
                    p.1 /= top;
                }
            }
            series.push(Series {
                color: None,
                stroke: Default::default(),
                name: c.name.clone(),
                points,
            });
        }
        if series.is_empty() {
            continue;
        }
        out.push((
            member.name.clone(),
            Plot {
                title: format!("{title} along {}", member.name),
                x_label: format!("position along {} [m]", member.name),
                y_label: y_label.into(),
                x_scale: Scale::Linear,
                y_scale: Scale::Linear,
                series,
                markers: Vec::new(),
                dots: Vec::new(),
            },
        ));
    }
    out
}

/// The Hermite cubic with values wa, wb and slopes ta, tb at the ends of an element of
/// length l, at s = (x - x_a) / l.
fn hermite(wa: f64, ta: f64, wb: f64, tb: f64, l: f64, s: f64) -> f64 {
    let (s2, s3) = (s * s, s * s * s);
    wa * (1.0 - 3.0 * s2 + 2.0 * s3)
        + ta * l * (s - 2.0 * s2 + s3)
        + wb * (3.0 * s2 - 2.0 * s3)
        + tb * l * (s3 - s2)
}

#[cfg(test)]
mod tests {
    /// The interpolation drawn between beam nodes reproduces any cubic exactly.
    #[test]
    fn hermite_interpolation_reproduces_a_cubic() {
        let f = |x: f64| 1.0 + 2.0 * x - 3.0 * x * x + 0.5 * x * x * x;
        let df = |x: f64| 2.0 - 6.0 * x + 1.5 * x * x;
        let (xa, xb) = (0.3, 1.1);
        let l = xb - xa;
        for k in 0..=10 {
            let s = k as f64 / 10.0;
            let w = super::hermite(f(xa), df(xa), f(xb), df(xb), l, s);
            assert!((w - f(xa + s * l)).abs() < 1e-12, "{s}: {w}");
        }
    }
}
