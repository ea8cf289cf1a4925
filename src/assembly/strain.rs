//! K applied in strain form: the members' elements one by one through their strains
//! (`numerics::members::apply_stiffness`), the lumped entries as assembled.
//!
//! Why: the assembled K of a fine member mesh is exact only to about eps (L/h)^4 of its
//! lowest eigenvalue (each element's rigid-body null space is lost when its entries are
//! rounded and summed), while this product is exact to about eps L/h; an eigen-solver that
//! needs K only as a product keeps that accuracy. The elements are laid out flat (each
//! element's four coordinates as indices and factors, or, where a constraint ties one to
//! several, as ranges into one array of terms) so that a product over 10^5 elements
//! streams memory instead of chasing one allocation per coordinate.

use crate::assembly::Assembled;
use crate::numerics::members::{apply_stiffness, Uniform};

pub struct StrainOperator {
    /// The lumped elements' K entries (row, column, value).
    lumped: Vec<(u32, u32, f64)>,
    /// The elements whose every coordinate is one reduced coordinate times a factor (or
    /// none, where held): the common case, gathered without indirection.
    simple: Vec<Simple>,
    /// The others (a coordinate tied to several by a constraint): element e's coordinate
    /// i (of 4; a wave element uses 2) is the combination terms[slots[4e + i] ..
    /// slots[4e + i + 1]].
    general: Vec<(Uniform, f64)>,
    slots: Vec<u32>,
    terms: Vec<(u32, f64)>,
}

struct Simple {
    member: Uniform,
    length: f64,
    /// Reduced coordinate and factor of each of the four; `HELD` where there is none.
    index: [u32; 4],
    factor: [f64; 4],
}

const HELD: u32 = u32::MAX;

impl StrainOperator {
    pub fn new(a: &Assembled) -> StrainOperator {
        let mut simple = Vec::with_capacity(a.member_elements.len());
        let mut general = Vec::new();
        let mut slots = vec![0];
        let mut terms = Vec::new();
        for e in &a.member_elements {
            let one_each = (0..4).all(|i| e.dofs.get(i).is_none_or(|d| d.terms.len() <= 1));
            if one_each {
                let mut index = [HELD; 4];
                let mut factor = [0.0; 4];
                for i in 0..4 {
                    if let Some(&(dof, c)) = e.dofs.get(i).and_then(|d| d.terms.first()) {
                        index[i] = dof.index() as u32;
                        factor[i] = c;
                    }
                }
                simple.push(Simple {
                    member: e.uniform,
                    length: e.length,
                    index,
                    factor,
                });
                continue;
            }
            for i in 0..4 {
                if let Some(d) = e.dofs.get(i) {
                    terms.extend(d.terms.iter().map(|(dof, c)| (dof.index() as u32, *c)));
                }
                slots.push(terms.len() as u32);
            }
            general.push((e.uniform, e.length));
        }
        StrainOperator {
            lumped: a.k.entries[..a.lumped_entries.1].to_vec(),
            simple,
            general,
            slots,
            terms,
        }
    }

    /// y = K x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for &(i, j, v) in &self.lumped {
            y[i as usize] += v * x[j as usize];
        }
        for e in &self.simple {
            let mut u = [0.0; 4];
            for i in 0..4 {
                if e.index[i] != HELD {
                    u[i] = e.factor[i] * x[e.index[i] as usize];
                }
            }
            let f = apply_stiffness(&e.member, e.length, &u);
            for i in 0..4 {
                if e.index[i] != HELD {
                    y[e.index[i] as usize] += e.factor[i] * f[i];
                }
            }
        }
        for (e, (member, l)) in self.general.iter().enumerate() {
            let ranges: [std::ops::Range<usize>; 4] = std::array::from_fn(|i| {
                self.slots[4 * e + i] as usize..self.slots[4 * e + i + 1] as usize
            });
            let mut u = [0.0; 4];
            for (slot, r) in u.iter_mut().zip(&ranges) {
                for &(d, c) in &self.terms[r.clone()] {
                    *slot += c * x[d as usize];
                }
            }
            let f = apply_stiffness(member, *l, &u);
            for (fi, r) in f.iter().zip(&ranges) {
                for &(d, c) in &self.terms[r.clone()] {
                    y[d as usize] += c * fi;
                }
            }
        }
    }
}
