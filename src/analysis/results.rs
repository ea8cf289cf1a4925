//! The uniform view of every analysis result: a tree of named quantities with units, indexed
//! by 1-based mode numbers or coordinate names. `expect` paths walk it; JSON prints it.

use crate::units::{unit_string, Dim};
use serde::ser::{SerializeMap, SerializeSeq};
use serde::{Serialize, Serializer};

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
            Node::Value { value, dim } => {
                let mut m = s.serialize_map(Some(2))?;
                // JSON has no NaN or infinity: those become null.
                if value.is_finite() {
                    m.serialize_entry("value", value)?;
                } else {
                    m.serialize_entry("value", &Option::<f64>::None)?;
                }
                m.serialize_entry("unit", &unit_string(*dim))?;
                m.end()
            }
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
                for (l, i) in labels.iter().zip(items) {
                    m.serialize_entry(l, i)?;
                }
                m.end()
            }
        }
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
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}
