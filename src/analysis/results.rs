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
