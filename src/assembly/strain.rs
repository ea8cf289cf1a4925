//! K applied in strain form: the members' elements one by one through their strains
//! (`numerics::members::apply_stiffness`), the lumped entries as assembled.
//!
//! Why: the assembled K of a fine member mesh is exact only to about eps (L/h)^4 of its
//! lowest eigenvalue (each element's rigid-body null space is lost when its entries are
//! rounded and summed), while this product is exact to about eps L/h; an eigen-solver that
//! needs K only as a product keeps that accuracy. The elements are laid out flat (each
//! element's four coordinates as ranges into one array of terms) so that a product over
//! 10^5 elements streams memory instead of chasing one allocation per coordinate.

use crate::assembly::Assembled;
use crate::numerics::members::{apply_stiffness, Uniform};

pub struct StrainOperator {
    /// The lumped elements' K entries (row, column, value).
    lumped: Vec<(u32, u32, f64)>,
    elements: Vec<(Uniform, f64)>,
    /// Element e's coordinate i (of 4; a wave element uses 2) is the combination
    /// terms[slots[4e + i] .. slots[4e + i + 1]].
    slots: Vec<u32>,
    terms: Vec<(u32, f64)>,
}

impl StrainOperator {
    pub fn new(a: &Assembled) -> StrainOperator {
        let mut slots = Vec::with_capacity(4 * a.member_elements.len() + 1);
        let mut terms = Vec::new();
        slots.push(0);
        for e in &a.member_elements {
            for i in 0..4 {
                if let Some(d) = e.dofs.get(i) {
                    terms.extend(d.terms.iter().map(|(dof, c)| (dof.index() as u32, *c)));
                }
                slots.push(terms.len() as u32);
            }
        }
        StrainOperator {
            lumped: a.k.entries[..a.lumped_entries.1].to_vec(),
            elements: a
                .member_elements
                .iter()
                .map(|e| (e.uniform, e.length))
                .collect(),
            slots,
            terms,
        }
    }

    /// Element e's four coordinates at x.
    fn gather(&self, e: usize, x: &[f64]) -> [f64; 4] {
        let mut u = [0.0; 4];
        for (i, slot) in u.iter_mut().enumerate() {
            let (a, b) = (self.slots[4 * e + i], self.slots[4 * e + i + 1]);
            for &(d, c) in &self.terms[a as usize..b as usize] {
                *slot += c * x[d as usize];
            }
        }
        u
    }

    fn scatter(&self, e: usize, f: &[f64; 4], y: &mut [f64]) {
        for (i, fi) in f.iter().enumerate() {
            let (a, b) = (self.slots[4 * e + i], self.slots[4 * e + i + 1]);
            for &(d, c) in &self.terms[a as usize..b as usize] {
                y[d as usize] += c * fi;
            }
        }
    }

    /// y = K x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for &(i, j, v) in &self.lumped {
            y[i as usize] += v * x[j as usize];
        }
        for (e, (member, l)) in self.elements.iter().enumerate() {
            let u = self.gather(e, x);
            self.scatter(e, &apply_stiffness(member, *l, &u), y);
        }
    }
}
