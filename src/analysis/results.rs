//! The uniform view of every analysis result: a tree of named quantities with units, indexed
//! by 1-based mode numbers or coordinate names. `expect` paths walk it; JSON prints it.

use crate::units::{unit_string, Dim};
use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Serialize, Serializer};
use std::sync::Arc;

#[derive(Clone, Debug, PartialEq)]
pub enum Node {
    Value {
        value: f64,
        dim: Dim,
    },
    Text(String),
    /// Items addressed by 1-based position, or by label when labels are given.
    List {
        items: Vec<Node>,
        labels: Option<Vec<String>>,
    },
    /// `rows` lists addressed by 1-based position, each labelled by `cols` and holding
    /// values of one unit: entry (i, j) is `values[i * cols.len() + j]`. The same tree as a
    /// `List` of labelled `List`s (paths and JSON are identical), stored as one label list
    /// and one f64 per entry: all mode shapes of 2,000 coordinates are 4 million entries,
    /// which as `Node::Value`s with a label copy each took gigabytes.
    Matrix {
        rows: usize,
        cols: Arc<[String]>,
        values: Vec<f64>,
        dim: Dim,
    },
    /// Values of one unit that a path reads as its first unless indexed: a design's
    /// solutions, where `design.value[k]` is the first and `design.value[k][j]` the j-th.
    Solutions {
        values: Vec<f64>,
        dim: Dim,
    },
    /// A curve traced along its arclength (a harmonic balance's amplitude against
    /// frequency): at each point the abscissa x and the value y with their rates along the
    /// curve, and whether the point counts (is stable). A path indexes it by a quantity of
    /// x's unit: `[W]` reads the counted values where the curve passes W, largest first (as
    /// `Solutions`), each by cubic Hermite interpolation between the points on either side.
    Curve(Arc<Curve>),
}

/// The data of `Node::Curve`.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// The arclength at each point, in the units the rates are per.
    pub s: Vec<f64>,
    pub x: Vec<f64>,
    pub dx: Vec<f64>,
    pub y: Vec<f64>,
    pub dy: Vec<f64>,
    pub counted: Vec<bool>,
    pub x_dim: Dim,
    pub dim: Dim,
}

impl Curve {
    /// The counted values where the curve passes x0, largest first: on each step between
    /// two counted points whose x brackets x0 (or may, by the Hermite cubic's bulge), the
    /// roots of x(t) = x0 on t in [0, 1] (the step's arclength as the unit), located by
    /// bisection on 16 sub-intervals, and y there.
    pub fn values_at(&self, x0: f64) -> Vec<f64> {
        let hermite = |p0: f64, m0: f64, p1: f64, m1: f64, t: f64| {
            let (t2, t3) = (t * t, t * t * t);
            (2.0 * t3 - 3.0 * t2 + 1.0) * p0
                + (t3 - 2.0 * t2 + t) * m0
                + (-2.0 * t3 + 3.0 * t2) * p1
                + (t3 - t2) * m1
        };
        let mut out = Vec::new();
        for i in 0..self.x.len().saturating_sub(1) {
            if !(self.counted[i] && self.counted[i + 1]) {
                continue;
            }
            let (xa, xb) = (self.x[i], self.x[i + 1]);
            // The rates are per unit of arclength: times the step's length, per unit of t.
            let h = self.s[i + 1] - self.s[i];
            if h.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                continue;
            }
            let fx = |t: f64| hermite(xa, h * self.dx[i], xb, h * self.dx[i + 1], t) - x0;
            let fy = |t: f64| {
                hermite(
                    self.y[i],
                    h * self.dy[i],
                    self.y[i + 1],
                    h * self.dy[i + 1],
                    t,
                )
            };
            let (lo, hi) = (xa.min(xb), xa.max(xb));
            let pad = 0.25 * (hi - lo);
            if x0 < lo - pad || x0 > hi + pad {
                continue;
            }
            const SUB: usize = 16;
            for k in 0..SUB {
                let (mut a, mut b) = (k as f64 / SUB as f64, (k + 1) as f64 / SUB as f64);
                let (mut fa, fb) = (fx(a), fx(b));
                // A root at a step's end belongs to the step it starts.
                if fb == 0.0 && (k + 1 < SUB || i + 2 < self.x.len()) {
                    continue;
                }
                if fa == 0.0 {
                    out.push(fy(a));
                    continue;
                }
                if fa * fb > 0.0 {
                    continue;
                }
                for _ in 0..100 {
                    let m = 0.5 * (a + b);
                    let fm = fx(m);
                    if fm == 0.0 || (b - a) < 1e-15 {
                        a = m;
                        b = m;
                        break;
                    }
                    if fa * fm < 0.0 {
                        b = m;
                    } else {
                        a = m;
                        fa = fm;
                    }
                }
                out.push(fy(0.5 * (a + b)));
            }
        }
        out.sort_by(|a, b| b.total_cmp(a));
        out
    }
}

impl Node {
    pub fn value(value: f64, dim: Dim) -> Node {
        Node::Value { value, dim }
    }
    pub fn list(items: Vec<Node>) -> Node {
        Node::List {
            items,
            labels: None,
        }
    }
    pub fn labelled(labels: Vec<String>, items: Vec<Node>) -> Node {
        Node::List {
            items,
            labels: Some(labels),
        }
    }
    pub fn values(xs: &[f64], dim: Dim) -> Node {
        Node::list(xs.iter().map(|&x| Node::value(x, dim)).collect())
    }
    /// A matrix as rows labelled by `rows`, each labelled by `cols`; `entry(i, j)` gives a
    /// value and its unit (so `K[m1][m2]` is an expect path).
    pub fn matrix(
        rows: &[String],
        cols: &[String],
        entry: impl Fn(usize, usize) -> (f64, Dim),
    ) -> Node {
        Node::labelled(
            rows.to_vec(),
            (0..rows.len())
                .map(|i| {
                    Node::labelled(
                        cols.to_vec(),
                        (0..cols.len())
                            .map(|j| {
                                let (v, d) = entry(i, j);
                                Node::value(v, d)
                            })
                            .collect(),
                    )
                })
                .collect(),
        )
    }
    /// Rows of values labelled by `cols`, row-major (`values.len() == rows * cols.len()`).
    pub fn rows(cols: Arc<[String]>, values: Vec<f64>, dim: Dim) -> Node {
        let rows = if cols.is_empty() {
            0
        } else {
            values.len() / cols.len()
        };
        Node::Matrix {
            rows,
            cols,
            values,
            dim,
        }
    }
    /// Row `i` (0-based) of a `Matrix`.
    pub fn row(&self, i: usize) -> Option<&[f64]> {
        match self {
            Node::Matrix {
                rows, cols, values, ..
            } if i < *rows => values.get(i * cols.len()..(i + 1) * cols.len()),
            _ => None,
        }
    }
    pub fn labelled_values(labels: &[String], xs: &[f64], dims: &[Dim]) -> Node {
        Node::labelled(
            labels.to_vec(),
            xs.iter()
                .zip(dims)
                .map(|(&x, &d)| Node::value(x, d))
                .collect(),
        )
    }
}

impl Serialize for Node {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Node::Value { value, dim } => ValueEntry {
                value: *value,
                unit: &unit_string(*dim),
            }
            .serialize(s),
            Node::Text(t) => s.serialize_str(t),
            Node::List {
                items,
                labels: None,
            } => {
                let mut q = s.serialize_seq(Some(items.len()))?;
                for i in items {
                    q.serialize_element(i)?;
                }
                q.end()
            }
            Node::List {
                items,
                labels: Some(labels),
            } => {
                let mut m = s.serialize_map(Some(items.len()))?;
                for k in sorted_unique(labels) {
                    m.serialize_entry(&labels[k], &items[k])?;
                }
                m.end()
            }
            Node::Matrix {
                rows,
                cols,
                values,
                dim,
            } => {
                // The key order and the unit text are the same for every row: once.
                let order = sorted_unique(cols);
                let unit = unit_string(*dim);
                let mut q = s.serialize_seq(Some(*rows))?;
                for i in 0..*rows {
                    q.serialize_element(&MatrixRow {
                        cols,
                        order: &order,
                        values: &values[i * cols.len()..(i + 1) * cols.len()],
                        unit: &unit,
                    })?;
                }
                q.end()
            }
            Node::Solutions { values, dim } => {
                let unit = unit_string(*dim);
                let mut q = s.serialize_seq(Some(values.len()))?;
                for v in values {
                    q.serialize_element(&ValueEntry {
                        value: *v,
                        unit: &unit,
                    })?;
                }
                q.end()
            }
            // The curve's points: x, y and whether each counts.
            Node::Curve(c) => {
                let (xu, yu) = (unit_string(c.x_dim), unit_string(c.dim));
                let mut q = s.serialize_seq(Some(c.x.len()))?;
                for i in 0..c.x.len() {
                    q.serialize_element(&CurvePoint {
                        x: ValueEntry {
                            value: c.x[i],
                            unit: &xu,
                        },
                        y: ValueEntry {
                            value: c.y[i],
                            unit: &yu,
                        },
                        counted: c.counted[i],
                    })?;
                }
                q.end()
            }
        }
    }
}

/// The positions of `keys` in key order, the last of equal keys kept: the order and the
/// choice `serde_json::Map` (a sorted map) makes, so a result streamed to the JSON writer
/// reads exactly as it did when it went through a `serde_json::Value` first.
pub fn sorted_unique<K: Ord>(keys: &[K]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..keys.len()).collect();
    // Stable: equal keys stay in insertion order, and the last of them is kept.
    order.sort_by(|&a, &b| keys[a].cmp(&keys[b]));
    let mut out: Vec<usize> = Vec::with_capacity(order.len());
    for k in order {
        match out.last_mut() {
            Some(last) if keys[*last] == keys[k] => *last = k,
            _ => out.push(k),
        }
    }
    out
}

/// `{ "unit": ..., "value": ... }`, keys in sorted order.
struct ValueEntry<'a> {
    value: f64,
    unit: &'a str,
}

impl Serialize for ValueEntry<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(2))?;
        m.serialize_entry("unit", self.unit)?;
        // JSON has no NaN or infinity: those become null.
        if self.value.is_finite() {
            m.serialize_entry("value", &self.value)?;
        } else {
            m.serialize_entry("value", &Option::<f64>::None)?;
        }
        m.end()
    }
}

/// A curve's point in JSON: `{ "counted": .., "x": {..}, "y": {..} }`.
struct CurvePoint<'a> {
    x: ValueEntry<'a>,
    y: ValueEntry<'a>,
    counted: bool,
}

impl Serialize for CurvePoint<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(3))?;
        m.serialize_entry("counted", &self.counted)?;
        m.serialize_entry("x", &self.x)?;
        m.serialize_entry("y", &self.y)?;
        m.end()
    }
}

struct MatrixRow<'a> {
    cols: &'a [String],
    order: &'a [usize],
    values: &'a [f64],
    unit: &'a str,
}

impl Serialize for MatrixRow<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.order.len()))?;
        for &j in self.order {
            m.serialize_entry(
                &self.cols[j],
                &ValueEntry {
                    value: self.values[j],
                    unit: self.unit,
                },
            )?;
        }
        m.end()
    }
}

/// Named quantities in report order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Quantities(pub Vec<(String, Node)>);

impl Quantities {
    pub fn push(&mut self, name: &str, node: Node) {
        self.0.push((name.to_string(), node));
    }
    pub fn get(&self, name: &str) -> Option<&Node> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
    pub fn names(&self) -> Vec<&str> {
        self.0.iter().map(|(n, _)| n.as_str()).collect()
    }
}

impl Serialize for Quantities {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let names: Vec<&str> = self.0.iter().map(|(n, _)| n.as_str()).collect();
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for k in sorted_unique(&names) {
            m.serialize_entry(&self.0[k].0, &self.0[k].1)?;
        }
        m.end()
    }
}
