//! Stage 4: Model -> M, C, K and the forcing, by energy: each element adds `value * a a^T`
//! on the coordinates its deflection `a` touches (T = 1/2 m u'^2, V = 1/2 k delta^2,
//! D = 1/2 c delta'^2), after the `constrain` transformation q = T q' has been applied to
//! `a` (so M' = T^T M T, K' = T^T K T exactly, and no inertia is lost).
//!
//! Matrices are kept as triplets while assembling (a 10,000-element chain never becomes a
//! dense 10,000^2 array); `dynamic` turns the system into the dense form the eigen-solvers
//! use, condensing massless spring-only coordinates statically on the way.

pub mod error;
pub mod strain;

pub use error::AssemblyError;

use crate::eval::{ModalDampingDef, RayleighDef};
use crate::model::member::MemberElement;
use crate::model::{
    BeamSpring, CoordId, CoordKind, ForceLaw, Friction, Index, InertiaStamp, Lin, Link, Load,
    Model, Support, Target,
};
use crate::syntax::Span;
use crate::units::{Dim, Quantity};
use faer::Mat;
use serde::Serialize;

/// Index of a coordinate of the reduced system (after `constrain`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Dof(pub u32);

impl Dof {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl Index for Dof {
    fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DofInfo {
    pub name: String,
    pub kind: CoordKind,
    pub massless: bool,
    pub span: Span,
}

/// A sparse symmetric matrix under assembly.
#[derive(Clone, Debug, Default)]
pub struct Triplets {
    pub n: usize,
    pub entries: Vec<(u32, u32, f64)>,
}

impl Triplets {
    pub fn new(n: usize) -> Triplets {
        Triplets {
            n,
            entries: Vec::new(),
        }
    }

    /// self += value * a a^T
    pub fn add_outer(&mut self, a: &[(Dof, f64)], value: f64) {
        for &(i, ai) in a {
            for &(j, aj) in a {
                self.entries.push((i.0, j.0, value * ai * aj));
            }
        }
    }

    /// self += value * a b^T
    pub fn add_cross(&mut self, a: &[(Dof, f64)], b: &[(Dof, f64)], value: f64) {
        for &(i, ai) in a {
            for &(j, bj) in b {
                self.entries.push((i.0, j.0, value * ai * bj));
            }
        }
    }

    pub fn to_dense(&self) -> Mat<f64> {
        let mut m = Mat::<f64>::zeros(self.n, self.n);
        for &(i, j, v) in &self.entries {
            m[(i as usize, j as usize)] += v;
        }
        m
    }

    /// The largest |i - j| over the entries: an upper bound of the half-bandwidth (an entry
    /// may sum to zero with another).
    pub fn bandwidth(&self) -> usize {
        self.entries
            .iter()
            .map(|&(i, j, _)| (i as usize).abs_diff(j as usize))
            .max()
            .unwrap_or(0)
    }

    pub fn is_zero(&self) -> bool {
        self.entries.iter().all(|e| e.2 == 0.0)
    }

    pub fn diagonal(&self) -> Vec<f64> {
        let mut d = vec![0.0; self.n];
        for &(i, j, v) in &self.entries {
            if i == j {
                d[i as usize] += v;
            }
        }
        d
    }

    /// The first coordinate whose diagonal entry is not positive against its own row: of
    /// M, a coordinate with no inertia. Against the row, not the whole matrix: one scale
    /// for all of M would compare kilograms with kilogram square metres, and the slope
    /// inertia of a fine mesh (rho A l^3 / 105 an element) with a heavy carried mass.
    pub fn first_null_diagonal(&self) -> Option<usize> {
        let d = self.diagonal();
        let mut row = vec![0.0f64; self.n];
        for &(i, j, v) in &self.entries {
            if i != j {
                row[i as usize] = row[i as usize].max(v.abs());
            }
        }
        (0..self.n).find(|&i| d[i] <= 0.0 || d[i] <= 1e-14 * row[i])
    }
}

/// What a support's motion y drives in the reduced system: F = k y + c y' + m y'', through
/// the springs and dampers it deflects and through the inertia of bodies it carries (a
/// pendulum hung from it: T = 1/2 m (a.q' + s y')^2 gives the force -m s a y''). One dense
/// column each over the reduced coordinates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Columns {
    pub k: Vec<f64>,
    pub c: Vec<f64>,
    pub m: Vec<f64>,
}

impl Support<Columns> {
    /// Whether the support's acceleration drives the model through an inertia.
    pub fn has_inertia(&self) -> bool {
        self.columns.m.iter().any(|x| *x != 0.0)
    }
}

/// The constraint transformation q_full = T q_reduced.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Transformation {
    pub full: Vec<String>,
    pub reduced: Vec<String>,
    /// One sparse row per full coordinate.
    pub rows: Vec<Vec<(Dof, f64)>>,
    pub eliminated: Vec<String>,
    /// What eliminated each (parallel to `eliminated`): `constrain`, or a tie element.
    pub by: Vec<String>,
    /// Each tie's relation as imposed, for the report (`G2 = -0.3333 * G1`).
    pub relations: Vec<String>,
    /// Indices of the eliminated full coordinates, sorted.
    #[serde(skip)]
    pub eliminated_ids: std::collections::BTreeSet<usize>,
}

/// A nonlinear model's tangent at its static equilibrium: stamped into `k` and `c` after
/// the linear elements' entries, and listed as springs and dampers after the model's own
/// (named by their elements), so the linear analyses run on it unchanged (element energies,
/// forces and probes included) and a nonlinear one reads the linear part alone
/// (`k.entries[..k_from]`, `springs[..springs_from]`).
#[derive(Clone, Debug)]
pub struct Linearization {
    /// The equilibrium on the reduced coordinates.
    pub at: Vec<f64>,
    pub k_from: usize,
    pub c_from: usize,
    /// The tangents are also linear springs and dampers, after the model's own.
    pub springs_from: usize,
    pub dampers_from: usize,
    /// Each law's tangent stiffness and damping there (df/d delta, df/d rate).
    pub tangents: Vec<(f64, f64)>,
    /// Newton's load increments and iterations, and its final residual (of the forces).
    pub increments: usize,
    pub iterations: usize,
    pub residual: f64,
}

pub struct Assembled {
    pub dofs: Vec<DofInfo>,
    /// Ports and elements named by analysis options, by the option's span.
    pub targets: Vec<Target<Dof>>,
    pub m: Triplets,
    pub c: Triplets,
    pub k: Triplets,
    /// Imaginary part of the hysteretic stiffness: sum of loss * k a a^T.
    pub k_loss: Triplets,
    pub inertias: Vec<InertiaStamp<Dof>>,
    pub springs: Vec<Link<Dof>>,
    pub beam_springs: Vec<BeamSpring<Dof>>,
    /// The members' finite elements on the reduced coordinates. Their K and M are in `k`
    /// and `m`, after every lumped element's entries (`lumped_entries`), so an analysis
    /// that replaces them by the exact dynamic stiffness can read the lumped part alone.
    pub member_elements: Vec<MemberElement<Dof>>,
    /// How many entries of `m` and `k` the lumped elements made (the members' follow).
    pub lumped_entries: (usize, usize),
    pub dampers: Vec<Link<Dof>>,
    pub loads: Vec<Load<Dof>>,
    pub supports: Vec<Support<Columns>>,
    /// Generalized gravity load, when `gravity along` names coordinates.
    pub gravity: Option<Vec<f64>>,
    pub g: f64,
    pub transformation: Option<Transformation>,
    pub modal_damping: Option<ModalDampingDef>,
    pub rayleigh: Option<RayleighDef>,
    pub has_friction: bool,
    pub friction_names: Vec<(String, Span)>,
    pub frictions: Vec<Friction<Dof>>,
    /// Nonlinear springs and dampers: in no matrix (see `model::ForceLaw`).
    pub laws: Vec<ForceLaw<Dof>>,
    /// Set by the driver on a model with laws: its linearization, or why the static
    /// equilibrium was not found.
    pub linearization: Option<Result<Linearization, String>>,
    pub initial: Vec<(Dof, f64, f64)>,
}

impl Assembled {
    /// A moving support's share of a deflection: the support's motion and its coefficient
    /// (what a time run adds to the coordinates' part at each instant).
    pub fn support_share(&self, lin: &Lin<Dof>) -> Option<(crate::eval::Signal, f64)> {
        lin.support
            .map(|(i, s)| (self.supports[i].signal.signal.clone(), s))
    }
}

pub fn assemble(
    model: &Model,
    modal_damping: Option<&ModalDampingDef>,
    rayleigh: Option<&RayleighDef>,
) -> Assembled {
    let nfull = model.coordinates.len();
    let t = transformation(model);
    let n = t.reduced.len();
    let reduce = |lin: &Lin| -> Lin<Dof> {
        let mut acc: Vec<(Dof, f64)> = Vec::new();
        for &(c, k) in &lin.terms {
            for &(d, tk) in &t.rows[c.index()] {
                match acc.iter_mut().find(|(x, _)| *x == d) {
                    Some(e) => e.1 += k * tk,
                    None => acc.push((d, k * tk)),
                }
            }
        }
        acc.retain(|(_, k)| *k != 0.0);
        Lin {
            terms: acc,
            support: lin.support,
        }
    };
    // The reduced coordinates are the full ones not eliminated, in order.
    let dofs: Vec<DofInfo> = model
        .coordinates
        .iter()
        .enumerate()
        .filter(|(i, _)| !t.eliminated_ids.contains(i))
        .map(|(_, c)| DofInfo {
            name: c.name.clone(),
            kind: c.kind,
            massless: c.massless,
            span: c.span,
        })
        .collect();

    let nsup = model.supports.len();
    let mut m = Triplets::new(n);
    let mut inertias = Vec::new();
    let mut m_cols = vec![vec![0.0; n]; nsup];
    for s in &model.inertias {
        let s = s.map(reduce);
        m.add_outer(&s.lin.terms, s.value);
        // u = a.q + s y: T = 1/2 m (a.q' + s y')^2 gives the force -m s a y''.
        if let Some((i, sy)) = s.lin.support {
            for (d, a) in &s.lin.terms {
                m_cols[i][d.index()] -= s.value * sy * a;
            }
        }
        inertias.push(s);
    }
    let mut k_cols = vec![vec![0.0; n]; nsup];
    let mut c_cols = vec![vec![0.0; n]; nsup];
    let link = |l: &Link,
                mat: &mut Triplets,
                loss: Option<&mut Triplets>,
                cols: &mut Vec<Vec<f64>>|
     -> Link<Dof> {
        let l = l.map(reduce);
        mat.add_outer(&l.delta.terms, l.value);
        if let Some(kl) = loss {
            if l.loss != 0.0 {
                kl.add_outer(&l.delta.terms, l.value * l.loss);
            }
        }
        // delta = a.q + s y: V = 1/2 k (a.q + s y)^2 gives the force -k s a y.
        if let Some((i, s)) = l.delta.support {
            for (d, a) in &l.delta.terms {
                cols[i][d.index()] -= l.value * s * a;
            }
        }
        l
    };
    let mut k = Triplets::new(n);
    let mut k_loss = Triplets::new(n);
    let springs: Vec<Link<Dof>> = model
        .springs
        .iter()
        .map(|l| link(l, &mut k, Some(&mut k_loss), &mut k_cols))
        .collect();
    let beam_springs: Vec<BeamSpring<Dof>> = model
        .beam_springs
        .iter()
        .map(|b| {
            let b = b.map(reduce);
            let np = b.points.len();
            for i in 0..np {
                for j in 0..np {
                    k.add_cross(
                        &b.points[i].1.terms,
                        &b.points[j].1.terms,
                        b.stiffness[i * np + j],
                    );
                }
            }
            b
        })
        .collect();
    // The members' elements last, so `m` and `k` hold the lumped part first.
    let lumped_entries = (m.entries.len(), k.entries.len());
    let member_elements: Vec<MemberElement<Dof>> = model
        .member_elements
        .iter()
        .map(|el| {
            let el = el.map(reduce);
            let nd = el.dofs.len();
            for i in 0..nd {
                for j in 0..nd {
                    let (a, b) = (&el.dofs[i].terms, &el.dofs[j].terms);
                    k.add_cross(a, b, el.stiffness[i * nd + j]);
                    m.add_cross(a, b, el.mass[i * nd + j]);
                }
            }
            el
        })
        .collect();
    let mut c = Triplets::new(n);
    let dampers: Vec<Link<Dof>> = model
        .dampers
        .iter()
        .map(|l| link(l, &mut c, None, &mut c_cols))
        .collect();
    if let Some(r) = rayleigh {
        // C += alpha M + beta K (language reference: vib's alpha multiplies M).
        for &(i, j, v) in &m.entries {
            c.entries.push((i, j, r.alpha * v));
        }
        for &(i, j, v) in &k.entries {
            c.entries.push((i, j, r.beta * v));
        }
    }
    let loads = model.loads.iter().map(|l| l.map(reduce)).collect();
    let supports = model
        .supports
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.driving(Columns {
                k: k_cols[i].clone(),
                c: c_cols[i].clone(),
                m: m_cols[i].clone(),
            })
        })
        .collect();
    // Gravity: each weight m g acts downwards at its centre of mass, so it does work
    // -m g up, with `up` the vertical displacement of that point (up positive) that the
    // model stage resolved from `gravity along` (Weight::up): F_gravity = -m g T^T up.
    let gravity = if model.vertical.is_empty() {
        None
    } else {
        let mut f = vec![0.0; n];
        for w in &model.weights {
            for (d, a) in reduce(&w.up).terms {
                f[d.index()] -= w.mass * model.g * a;
            }
        }
        Some(f)
    };
    let initial = model
        .initials
        .iter()
        .filter_map(|i| {
            let row = &t.rows[i.coordinate.index()];
            match row.as_slice() {
                [(d, k)] if *k == 1.0 => Some((*d, i.displacement, i.velocity)),
                _ => None,
            }
        })
        .collect();
    let frictions = model.frictions.iter().map(|f| f.map(reduce)).collect();
    let laws = model.laws.iter().map(|f| f.map(reduce)).collect();
    let targets = model.targets.iter().map(|x| x.map(reduce)).collect();
    let transformation = if t.eliminated.is_empty() {
        None
    } else {
        Some(t)
    };
    let _ = nfull;
    Assembled {
        dofs,
        targets,
        m,
        c,
        k,
        k_loss,
        inertias,
        springs,
        beam_springs,
        member_elements,
        lumped_entries,
        dampers,
        loads,
        supports,
        gravity,
        g: model.g,
        transformation,
        modal_damping: modal_damping.cloned(),
        rayleigh: rayleigh.cloned(),
        has_friction: !model.frictions.is_empty(),
        frictions,
        laws,
        linearization: None,
        friction_names: model
            .frictions
            .iter()
            .map(|f| (f.element.clone(), f.span))
            .collect(),
        initial,
    }
}

/// Resolve the constraints in dependency order into q_full = T q_reduced. The model stage
/// has already refused cycles and double constraints.
fn transformation(model: &Model) -> Transformation {
    let nfull = model.coordinates.len();
    let mut eliminated = vec![None; nfull];
    for (i, c) in model.constraints.iter().enumerate() {
        eliminated[c.coordinate.index()] = Some(i);
    }
    let mut reduced = Vec::new();
    let mut index = vec![None; nfull];
    for (i, c) in model.coordinates.iter().enumerate() {
        if eliminated[i].is_none() {
            index[i] = Some(Dof(reduced.len() as u32));
            reduced.push(c.name.clone());
        }
    }
    let mut rows: Vec<Option<Vec<(Dof, f64)>>> = (0..nfull)
        .map(|i| index[i].map(|d| vec![(d, 1.0)]))
        .collect();
    // Substitute until every row is expressed in free coordinates; without cycles this
    // ends in at most `constraints` rounds.
    for _ in 0..=model.constraints.len() {
        let mut progress = false;
        for c in &model.constraints {
            let i = c.coordinate.index();
            if rows[i].is_some() {
                continue;
            }
            if c.terms.iter().all(|(d, _)| rows[d.index()].is_some()) {
                let mut acc: Vec<(Dof, f64)> = Vec::new();
                for &(d, k) in &c.terms {
                    for &(r, tk) in rows[d.index()].as_deref().unwrap_or(&[]) {
                        match acc.iter_mut().find(|(x, _)| *x == r) {
                            Some(e) => e.1 += k * tk,
                            None => acc.push((r, k * tk)),
                        }
                    }
                }
                rows[i] = Some(acc);
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
    Transformation {
        full: model.coordinates.iter().map(|c| c.name.clone()).collect(),
        reduced,
        rows: rows.into_iter().map(|r| r.unwrap_or_default()).collect(),
        by: model.constraints.iter().map(|c| c.by.clone()).collect(),
        relations: model
            .constraints
            .iter()
            .map(|c| {
                let name = |id: CoordId| model.coordinates[id.index()].name.as_str();
                let rhs: Vec<String> = c
                    .terms
                    .iter()
                    .map(|&(d, k)| {
                        format!(
                            "{} * {}",
                            crate::units::format_quantity(Quantity::new(k, Dim::NONE)),
                            name(d)
                        )
                    })
                    .collect();
                format!(
                    "{} = {}",
                    name(c.coordinate),
                    if rhs.is_empty() {
                        "0".to_string()
                    } else {
                        rhs.join(" + ").replace("+ -", "- ")
                    }
                )
            })
            .collect(),
        eliminated: model
            .constraints
            .iter()
            .map(|c| model.coordinates[c.coordinate.index()].name.clone())
            .collect(),
        eliminated_ids: model
            .constraints
            .iter()
            .map(|c| c.coordinate.index())
            .collect(),
    }
}

// Above this many coordinates the dense solvers are not used.
pub use crate::limits::DENSE_LIMIT;

/// The system the dynamic analyses solve: massless spring-only coordinates condensed out
/// (Guyan, exact for them since they carry no inertia), everything dense.
pub struct Dynamic {
    /// Indices (into `Assembled::dofs`) of the coordinates kept.
    pub keep: Vec<Dof>,
    /// Names of the condensed coordinates.
    pub condensed: Vec<String>,
    /// Positions in `keep` of massless coordinates touched by a damper (first-order states).
    pub first_order: Vec<usize>,
    pub m: Mat<f64>,
    pub c: Mat<f64>,
    pub k: Mat<f64>,
    /// The hysteretic stiffness, when any element has a `loss`.
    pub k_loss: Option<Mat<f64>>,
    /// x_reduced = G x_kept (identity rows for kept coordinates); empty (0 x 0) when
    /// nothing is condensed, G being the identity then.
    pub recover: Mat<f64>,
    /// Upper bounds of the half-bandwidths of M, and of K, C and k_loss together, read from
    /// the triplets when nothing is condensed (the kept coordinates are then the reduced
    /// ones in order), so banded solvers need not scan the dense n x n matrices for them.
    pub bands: Option<Bands>,
    /// The members' elements, when none of their coordinates was condensed (the kept
    /// coordinates are then the reduced ones in order): what `member_correction` turns
    /// into the exact dynamic stiffness.
    pub pieces: Vec<MemberElement<Dof>>,
}

impl Dynamic {
    /// `member_correction` of this system's pieces.
    pub fn member_correction(&self, w: f64) -> Vec<(usize, usize, f64)> {
        member_correction(&self.pieces, w)
    }
}

/// D_e(w) - (K_e - w^2 M_e) of each member element, as entries (row, column, value; to be
/// summed) on the coordinates its DOFs name: added to K - w^2 M, they make the impedance
/// exact along every member (no discretization error). Empty without members. At a
/// piece's own clamped frequency (a pole of its D) w is moved by 1e-10 relative, far
/// inside any frequency resolution a report shows. Only the entries the element stamps
/// are touched, so a frequency point costs O(elements), not a dense n x n matrix.
pub fn member_correction(pieces: &[MemberElement<Dof>], w: f64) -> Vec<(usize, usize, f64)> {
    let mut out = Vec::new();
    for p in pieces {
        let mut d = None;
        let mut wt = w;
        for _ in 0..8 {
            match crate::numerics::members::dynamic_stiffness(&p.uniform, wt) {
                Ok(x) => {
                    d = Some(x);
                    break;
                }
                Err(_) => wt = wt * (1.0 + 1e-10) + 1e-300,
            }
        }
        let Some(d) = d else { continue };
        let nd = p.dofs.len();
        for i in 0..nd {
            for j in 0..nd {
                let v = d.get(i, j) - p.stiffness[i * nd + j] + w * w * p.mass[i * nd + j];
                if v == 0.0 {
                    continue;
                }
                for &(a, ka) in &p.dofs[i].terms {
                    for &(b, kb) in &p.dofs[j].terms {
                        out.push((a.index(), b.index(), v * ka * kb));
                    }
                }
            }
        }
    }
    out
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bands {
    pub m: usize,
    pub kc: usize,
}

impl Dynamic {
    pub fn n(&self) -> usize {
        self.keep.len()
    }

    /// A reduced linear combination on the kept coordinates, nonzeros only: G^T a. Without
    /// condensation this is a selection, done without an n-vector.
    pub fn project_lin(&self, a: &Lin<Dof>) -> Vec<(usize, f64)> {
        if self.condensed.is_empty() {
            // `keep` is every reduced coordinate in order, so position = index.
            let mut out: Vec<(usize, f64)> = a
                .terms
                .iter()
                .filter(|(_, k)| *k != 0.0)
                .map(|(d, k)| (d.index(), *k))
                .collect();
            out.sort_by_key(|(i, _)| *i);
            return out;
        }
        let nred = self.recover.nrows();
        self.project(&a.dense(nred))
            .into_iter()
            .enumerate()
            .filter(|(_, x)| *x != 0.0)
            .collect()
    }

    /// A reduced-coordinate load vector expressed on the kept coordinates: G^T f.
    pub fn project(&self, f: &[f64]) -> Vec<f64> {
        let n = self.n();
        // Without condensation G only selects the kept coordinates: no product needed.
        if self.condensed.is_empty() {
            return self.keep.iter().map(|d| f[d.index()]).collect();
        }
        let mut out = vec![0.0; n];
        for (i, fi) in f.iter().enumerate() {
            if *fi != 0.0 {
                for (j, o) in out.iter_mut().enumerate() {
                    *o += self.recover[(i, j)] * fi;
                }
            }
        }
        out
    }
}

pub fn dynamic(a: &Assembled) -> Result<Dynamic, AssemblyError> {
    let n = a.dofs.len();
    if n > DENSE_LIMIT {
        return Err(AssemblyError::TooLarge {
            n,
            limit: DENSE_LIMIT,
        });
    }
    let mdiag = a.m.diagonal();
    let cdiag = a.c.diagonal();
    let scale = mdiag.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    let cscale = cdiag.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    let mut keep = Vec::new();
    let mut cond = Vec::new();
    let mut first_order = Vec::new();
    for (i, d) in a.dofs.iter().enumerate() {
        let massless = mdiag[i] <= 1e-14 * scale.max(f64::MIN_POSITIVE);
        if massless {
            if cdiag[i] > 1e-14 * cscale && cscale > 0.0 {
                first_order.push(keep.len());
                keep.push(Dof(i as u32));
            } else {
                cond.push(i);
            }
        } else {
            keep.push(Dof(i as u32));
        }
        let _ = d;
    }
    let mf = a.m.to_dense();
    let cf = a.c.to_dense();
    // Damper-held massless coordinates move as C_bb x_b' = ...: C_bb must be invertible,
    // or they are not held at all (e.g. two nodes joined only to each other).
    if !first_order.is_empty() {
        let idx: Vec<usize> = first_order.iter().map(|&p| keep[p].index()).collect();
        let cbb = Mat::<f64>::from_fn(idx.len(), idx.len(), |i, j| cf[(idx[i], idx[j])]);
        let svd = cbb.singular_values().unwrap_or_default();
        let smax = svd.first().copied().unwrap_or(0.0);
        let smin = svd.last().copied().unwrap_or(0.0);
        if smax == 0.0 || smin <= 1e-12 * smax {
            return Err(AssemblyError::UnheldMassless {
                names: idx.iter().map(|&i| a.dofs[i].name.clone()).collect(),
            });
        }
    }
    let kf = a.k.to_dense();
    let klf = (!a.k_loss.is_zero()).then(|| a.k_loss.to_dense());
    let nk = keep.len();
    // G = I without condensation: left empty (n x n of zeros would be written for nothing).
    let mut recover = Mat::<f64>::zeros(0, 0);
    if !cond.is_empty() {
        recover = Mat::<f64>::zeros(n, nk);
        for (j, d) in keep.iter().enumerate() {
            recover[(d.index(), j)] = 1.0;
        }
        // x_b = -Kbb^-1 Kba x_a
        let nb = cond.len();
        let mut kbb = Mat::<f64>::zeros(nb, nb);
        let mut kba = Mat::<f64>::zeros(nb, nk);
        for (p, &i) in cond.iter().enumerate() {
            for (q, &j) in cond.iter().enumerate() {
                kbb[(p, q)] = kf[(i, j)];
            }
            for (q, d) in keep.iter().enumerate() {
                kba[(p, q)] = kf[(i, d.index())];
            }
        }
        let lu = kbb.as_ref().full_piv_lu();
        let x = faer::linalg::solvers::Solve::solve(&lu, kba.as_ref());
        // Check the solve: a singular Kbb leaves a massless coordinate unheld.
        let resid = &kbb * &x - &kba;
        // A small residual is not enough: nodes held only by each other (a singular Kbb with
        // no coupling to the bodies, Kba = 0) solve exactly to x = 0 and would reach the
        // eigen-solver as a singular mass matrix. Full pivoting puts |U_ii| in falling order,
        // so a last pivot at rounding level beside the first is a singular Kbb (the bound is
        // near machine precision, so a stiffness ratio of 1e12 between springs still passes).
        let u = lu.U();
        let pivots = (0..nb.min(u.nrows()).min(u.ncols())).map(|i| u[(i, i)].abs());
        let (pmax, pmin) = pivots.fold((0.0f64, f64::INFINITY), |(hi, lo), p| {
            (hi.max(p), lo.min(p))
        });
        let singular = pmin.is_nan() || pmin <= 64.0 * f64::EPSILON * pmax;
        let bad = !x.as_ref().norm_max().is_finite()
            || resid.norm_max() > 1e-8 * (kba.norm_max() + 1.0) * (kbb.norm_max() + 1.0);
        if bad || singular || kbb.norm_max() == 0.0 {
            return Err(AssemblyError::UnheldMassless {
                names: cond.iter().map(|&i| a.dofs[i].name.clone()).collect(),
            });
        }
        for (p, &i) in cond.iter().enumerate() {
            for q in 0..nk {
                recover[(i, q)] = -x[(p, q)];
            }
        }
    }
    // Without condensation G is a selection of every coordinate: skip the O(n^3) products.
    let project = |full: Mat<f64>| -> Mat<f64> {
        if cond.is_empty() {
            full
        } else {
            recover.transpose() * &full * &recover
        }
    };
    let bands = cond.is_empty().then(|| Bands {
        m: a.m.bandwidth(),
        kc: a
            .k
            .bandwidth()
            .max(a.c.bandwidth())
            .max(a.k_loss.bandwidth()),
    });
    // A distributed load enters as its consistent nodal loads, which are the finite
    // elements' own: with it, the elements are not replaced by their exact stiffness.
    let pieces = if cond.is_empty() && !a.loads.iter().any(|l| l.distributed) {
        a.member_elements.clone()
    } else {
        Vec::new()
    };
    Ok(Dynamic {
        pieces,
        bands,
        keep,
        condensed: cond.iter().map(|&i| a.dofs[i].name.clone()).collect(),
        first_order,
        m: project(mf),
        c: project(cf),
        k: project(kf),
        k_loss: klf.map(project),
        recover,
    })
}
