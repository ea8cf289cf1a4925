//! Helpers shared by the integration tests: run a model through the real pipeline and
//! read a number out of a run's quantity tree.

use vib::analysis::Node;
use vib::driver::{run_source, Options, Outcome};

/// Run `src` through the whole pipeline; any error (not a warning) fails the test.
pub fn run(src: &str) -> Outcome {
    let out = run_source("t.vib", src, None, &Options::default());
    let errors: Vec<String> = out
        .items
        .iter()
        .filter(|i| !i.warning)
        .map(|i| format!("{:?}", i.report))
        .collect();
    assert!(errors.is_empty(), "{errors:#?}");
    out
}

/// The value at a path of the n-th run: `get(&out, 0, "amplitude", &["m"])`. A path step
/// is a label, or a 1-based index into an unlabelled list.
pub fn get(out: &Outcome, run: usize, name: &str, idx: &[&str]) -> f64 {
    let mut node = out.runs[run]
        .quantities
        .get(name)
        .unwrap_or_else(|| panic!("no {name}"));
    if let Node::Matrix { cols, .. } = node {
        // A matrix (mode shapes): a 1-based row number, then a column label.
        let [row, col] = idx else {
            panic!("a matrix takes a row and a column")
        };
        let i: usize = row.parse().expect("row number");
        let j = cols
            .iter()
            .position(|x| x == col)
            .unwrap_or_else(|| panic!("no {col}"));
        return node.row(i - 1).expect("row")[j];
    }
    if let Node::Solutions { values, .. } = node {
        // Read as its first unless indexed (`estimate`, `estimate[2]`).
        let i: usize = idx.first().map_or(1, |i| i.parse().expect("index"));
        return values[i - 1];
    }
    for i in idx {
        node = match node {
            Node::List { items, labels } => match labels {
                Some(l) => {
                    &items[l
                        .iter()
                        .position(|x| x == i)
                        .unwrap_or_else(|| panic!("no {i}"))]
                }
                None => &items[i.parse::<usize>().expect("index") - 1],
            },
            _ => panic!("not a list"),
        };
    }
    match node {
        Node::Value { value, .. } => *value,
        other => panic!("{other:?}"),
    }
}

/// The source of a chain grounded at m1: `mass m{i} = mass(i) kg` and
/// `spring k{i} = stiffness(i) N/m` between m{i-1} (ground for i = 1) and m{i}, i = 1..=n.
pub fn chain(n: usize, mass: impl Fn(usize) -> f64, stiffness: impl Fn(usize) -> f64) -> String {
    let mut s = String::new();
    for i in 1..=n {
        let from = if i == 1 {
            "ground".to_string()
        } else {
            format!("m{}", i - 1)
        };
        s += &format!(
            "mass m{i} = {} kg\nspring k{i} = {} N/m between {from} and m{i}\n",
            mass(i),
            stiffness(i)
        );
    }
    s
}

/// A small linear congruential generator (Knuth's MMIX constants): the suite's random
/// models are the same on every machine and every run.
pub struct Lcg(pub u64);

impl Lcg {
    /// Uniform on [0, 1), from the top 53 bits.
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform on [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}
