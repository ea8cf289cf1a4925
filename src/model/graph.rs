//! The equation graph: coordinates are the nodes, elements the edges. Every port resolves
//! to a linear combination of coordinates (plus, for a support, its prescribed motion).
//!
//! Sign conventions (language reference): a port's positive direction is that of its
//! displacement expression; a spring between P and Q stretches by delta = u(Q) - u(P).

use super::error::{ModelError, ModelWarning};
use crate::eval::{
    ConnectionRef, ElementDef, ElementKind, PortAccessRef, PortRef, Program, Spanned, TypedSignal,
    Value,
};
use crate::numerics::force_law::{GapSide, Law};
use crate::numerics::hash::FastMap as HashMap;
use crate::suggest::closest;
use crate::syntax::Span;
use crate::units::{format_quantity, format_sig, unit_string, Dim, Quantity};
use serde::Serialize;

mod bar;
mod beam_spring;
mod disks;
mod friction;
mod initials;
mod laws;
mod links;
mod loads;
mod mass;
pub mod member;
mod pendulum;
mod support;
mod ties;

/// Index of a coordinate of the full (unconstrained) model. Not a bare usize across stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct CoordId(pub u32);

impl CoordId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a linear combination is written in: the model's coordinates (`CoordId`), or after
/// the constraint transformation the reduced ones (`assembly::Dof`). The element families
/// (`Lin`, `Link`, `Load`, ...) are generic over it, so assembly maps the model's values
/// through T into the same types instead of mirroring each family; the two index types stay
/// distinct, so a full and a reduced index cannot be confused.
pub trait Index: Copy + Eq + Ord + std::hash::Hash + std::fmt::Debug {
    fn index(self) -> usize;
}

impl Index for CoordId {
    fn index(self) -> usize {
        self.0 as usize
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CoordKind {
    Translation,
    Rotation,
}

impl CoordKind {
    pub fn dim(self) -> Dim {
        match self {
            CoordKind::Translation => Dim::LENGTH,
            CoordKind::Rotation => Dim::RADIAN,
        }
    }
    pub fn word(self) -> &'static str {
        match self {
            CoordKind::Translation => "translation",
            CoordKind::Rotation => "rotation",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coordinate {
    pub name: String,
    pub kind: CoordKind,
    /// The element that owns it.
    pub owner: String,
    pub span: Span,
    /// A `node` or a massless bar: no inertia of its own.
    pub massless: bool,
}

/// A displacement: sum of coefficient * coordinate, plus coefficient * support motion.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Lin<I = CoordId> {
    pub terms: Vec<(I, f64)>,
    pub support: Option<(usize, f64)>,
}

// Not derived: a derive would ask `I: Default`, and no index has a meaningful default.
impl<I> Default for Lin<I> {
    fn default() -> Self {
        Lin {
            terms: Vec::new(),
            support: None,
        }
    }
}

impl<I: Index> Lin<I> {
    pub fn coord(c: I) -> Lin<I> {
        Lin {
            terms: vec![(c, 1.0)],
            support: None,
        }
    }
    pub fn scaled(&self, s: f64) -> Lin<I> {
        Lin {
            terms: self.terms.iter().map(|&(c, k)| (c, k * s)).collect(),
            support: self.support.map(|(i, k)| (i, k * s)),
        }
    }
    /// The combination's value for the displacements x (one per index), support left out.
    pub fn dot(&self, x: &[f64]) -> f64 {
        self.terms.iter().map(|(d, k)| k * x[d.index()]).sum()
    }
    /// The combination as a dense row of n entries.
    pub fn dense(&self, n: usize) -> Vec<f64> {
        let mut v = vec![0.0; n];
        for (d, k) in &self.terms {
            v[d.index()] += k;
        }
        v
    }
    /// self + s * other
    pub fn add_scaled(&self, other: &Lin<I>, s: f64) -> Lin<I> {
        let mut out = self.clone();
        for &(c, k) in &other.terms {
            match out.terms.iter_mut().find(|(d, _)| *d == c) {
                Some(t) => t.1 += k * s,
                None => out.terms.push((c, k * s)),
            }
        }
        out.support = match (self.support, other.support) {
            (None, None) => None,
            (Some(a), None) => Some(a),
            (None, Some((i, k))) => Some((i, k * s)),
            (Some((i, a)), Some((j, b))) if i == j => Some((i, a + b * s)),
            // Two different supports in one element's deflection: keep the first; the
            // model stage refuses this case before it gets here.
            (Some(a), Some(_)) => Some(a),
        };
        out.terms.retain(|(_, k)| *k != 0.0);
        out
    }
    pub fn is_ground(&self) -> bool {
        self.terms.is_empty() && self.support.is_none()
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PortKind {
    Ground,
    Translation,
    Rotation,
}

impl PortKind {
    fn of(k: CoordKind) -> PortKind {
        match k {
            CoordKind::Translation => PortKind::Translation,
            CoordKind::Rotation => PortKind::Rotation,
        }
    }
    pub fn word(self) -> &'static str {
        match self {
            PortKind::Ground => "ground",
            PortKind::Translation => "translation",
            PortKind::Rotation => "rotation",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Port<I = CoordId> {
    pub lin: Lin<I>,
    pub kind: PortKind,
    pub text: String,
    pub span: Span,
}

/// M += value * lin lin^T
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InertiaStamp<I = CoordId> {
    pub element: String,
    pub span: Span,
    pub value: f64,
    /// kg for a translation, kg*m^2 for a rotation
    pub kind: CoordKind,
    pub lin: Lin<I>,
    /// How the value was made, for reports (e.g. "10 kg * (2 m)^2 / 12 + ...").
    pub derivation: Option<String>,
}

/// An element acting along a deflection: a spring (K += k a a^T) or a damper (C += c a a^T).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Link<I = CoordId> {
    pub element: String,
    pub span: Span,
    pub value: f64,
    pub kind: CoordKind,
    /// delta = u(to) - u(from)
    pub delta: Lin<I>,
    /// Hysteretic loss factor (springs).
    pub loss: f64,
    pub from: String,
    pub to: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Load<I = CoordId> {
    pub element: String,
    pub span: Span,
    pub signal: TypedSignal,
    pub kind: CoordKind,
    /// The generalized force is signal * lin (virtual work).
    pub on: Lin<I>,
    pub port: String,
    /// A load per unit length over a member (its `on` is the consistent vector of the
    /// elements it covers; the exact dynamic stiffness route does not take it).
    pub distributed: bool,
}

/// A support's prescribed motion y(t). `D` is what it drives: nothing in the model (`()`);
/// after assembly, the columns through which y enters the reduced equations
/// (`assembly::Columns`), which only the reduced system defines.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Support<D = ()> {
    pub name: String,
    pub span: Span,
    pub signal: TypedSignal,
    pub kind: CoordKind,
    pub columns: D,
}

impl Support {
    /// The same support with what it drives in the reduced system.
    pub fn driving<D>(&self, columns: D) -> Support<D> {
        Support {
            name: self.name.clone(),
            span: self.span,
            signal: self.signal.clone(),
            kind: self.kind,
            columns,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Friction<I = CoordId> {
    pub element: String,
    pub span: Span,
    pub delta: Lin<I>,
    /// Kinetic friction force (N), and the static one (N): mu N, mu_s N, or a given force.
    pub kinetic: f64,
    pub static_force: f64,
    /// How the normal force was found, for reports (e.g. "weight of m = 98.1 N").
    pub normal_note: Option<String>,
}

/// A nonlinear spring or damper: its tension f(delta, rate) pulls Q with -f and P with +f,
/// as a linear spring's does (language rule 20).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForceLaw<I = CoordId> {
    pub element: String,
    pub span: Span,
    pub kind: CoordKind,
    /// delta = u(to) - u(from), a moving support's share included.
    pub delta: Lin<I>,
    pub law: Law,
    /// `spring` or `damper`, as written.
    pub word: &'static str,
    /// The ports as written (`ground` or a support at either end carries the force there).
    pub from: String,
    pub to: String,
}

impl<I> ForceLaw<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> ForceLaw<J> {
        ForceLaw {
            element: self.element.clone(),
            span: self.span,
            kind: self.kind,
            delta: f(&self.delta),
            law: self.law.clone(),
            word: self.word,
            from: self.from.clone(),
            to: self.to.clone(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Constraint {
    pub coordinate: CoordId,
    pub terms: Vec<(CoordId, f64)>,
    pub span: Span,
    /// What imposed it, for reports: `constrain`, or the element (`gear mesh`).
    pub by: String,
}

/// A massless beam used as a spring at several points (`beam_spring`): it adds
/// K_e = A^-1 on the points' displacements, A its flexibility matrix from beam theory.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BeamSpring<I = CoordId> {
    pub element: String,
    pub span: Span,
    /// The ports the beam carries (their text) and their displacements.
    pub points: Vec<(String, Lin<I>)>,
    /// Each point's position along the beam (m, from end A).
    pub positions: Vec<f64>,
    /// Influence coefficients, row-major n x n (m/N).
    pub flexibility: Vec<f64>,
    /// K_e = A^-1, row-major n x n (N/m).
    pub stiffness: Vec<f64>,
    /// The beam in words, for reports: `fixed-pinned, EI = 3.150e6 N*m^2, length 3 m`.
    pub description: String,
}

/// The weight of a body, acting at its centre of mass.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Weight {
    pub element: String,
    pub mass: f64,
    /// The displacement of the point that carries the weight.
    pub lin: Lin,
    /// Its vertical part (up positive), resolved from `gravity along`: the terms of `lin`
    /// that move the point vertically. The weight m g does work -m g up, so the
    /// generalized gravity load is -m g times these coefficients (empty without `gravity`).
    pub up: Lin,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Initial {
    pub coordinate: CoordId,
    pub displacement: f64,
    pub velocity: f64,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Model {
    pub coordinates: Vec<Coordinate>,
    pub inertias: Vec<InertiaStamp>,
    pub springs: Vec<Link>,
    pub beam_springs: Vec<BeamSpring>,
    pub dampers: Vec<Link>,
    pub frictions: Vec<Friction>,
    /// Nonlinear springs and dampers (`cubic`, `gap`, `law`).
    pub laws: Vec<ForceLaw>,
    pub loads: Vec<Load>,
    pub supports: Vec<Support>,
    pub constraints: Vec<Constraint>,
    pub weights: Vec<Weight>,
    /// Coordinates listed in `gravity along`, as written. Which terms of a weight are
    /// vertical follows from them (`Weight::up`); this list only says gravity is on.
    pub vertical: Vec<CoordId>,
    pub g: f64,
    pub g_set_in_file: bool,
    /// Masses given by weight (name, weight N), for the report's statement of g.
    pub from_weight: Vec<(String, f64)>,
    pub initials: Vec<Initial>,
    /// Continuous members, meshed, and their finite elements.
    pub members: Vec<member::Member>,
    pub member_elements: Vec<member::MemberElement>,
    /// The mesh the members were cut into.
    pub mesh: member::Mesh,
    /// Connection count per coordinate (for the dangling-node check and `vib graph`).
    pub edges: Vec<Edge>,
    pub targets: Vec<Target>,
}

/// What an analysis option such as `frf`'s `input` or `output` names.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum TargetKind<I = CoordId> {
    Port(Port<I>),
    /// Index into `Model::loads`.
    Load(usize),
    /// Index into `Model::supports`.
    Support(usize),
    /// Indices into `Model::springs` / `Model::dampers` (an element's force).
    Spring(usize),
    Damper(usize),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Target<I = CoordId> {
    /// The option's span (analyses find their targets by it).
    pub span: Span,
    pub text: String,
    pub kind: TargetKind<I>,
}

/// Each family in other coordinates: `f` maps every displacement (assembly passes the
/// constraint transformation, q = T q'), everything else is carried over as it is.
impl<I> InertiaStamp<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> InertiaStamp<J> {
        InertiaStamp {
            element: self.element.clone(),
            span: self.span,
            value: self.value,
            kind: self.kind,
            lin: f(&self.lin),
            derivation: self.derivation.clone(),
        }
    }
}

impl<I> Link<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> Link<J> {
        Link {
            element: self.element.clone(),
            span: self.span,
            value: self.value,
            kind: self.kind,
            delta: f(&self.delta),
            loss: self.loss,
            from: self.from.clone(),
            to: self.to.clone(),
        }
    }
}

impl<I> Load<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> Load<J> {
        Load {
            element: self.element.clone(),
            span: self.span,
            signal: self.signal.clone(),
            kind: self.kind,
            on: f(&self.on),
            port: self.port.clone(),
            distributed: self.distributed,
        }
    }
}

impl<I> Friction<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> Friction<J> {
        Friction {
            element: self.element.clone(),
            span: self.span,
            delta: f(&self.delta),
            kinetic: self.kinetic,
            static_force: self.static_force,
            normal_note: self.normal_note.clone(),
        }
    }
}

impl<I> BeamSpring<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> BeamSpring<J> {
        BeamSpring {
            element: self.element.clone(),
            span: self.span,
            points: self.points.iter().map(|(t, l)| (t.clone(), f(l))).collect(),
            positions: self.positions.clone(),
            flexibility: self.flexibility.clone(),
            stiffness: self.stiffness.clone(),
            description: self.description.clone(),
        }
    }
}

impl<I: Index> BeamSpring<I> {
    /// The beam's total support reaction per unit displacement of one coordinate: the sum
    /// of its point loads, sum_i (K_e f)_i, f_j the coordinate's factor in point j.
    pub fn reaction_per_unit(&self, coord: usize) -> f64 {
        let n = self.points.len();
        let f: Vec<f64> = self
            .points
            .iter()
            .map(|(_, l)| {
                l.terms
                    .iter()
                    .filter(|(d, _)| d.index() == coord)
                    .map(|(_, k)| *k)
                    .sum()
            })
            .collect();
        (0..n * n).map(|ij| self.stiffness[ij] * f[ij % n]).sum()
    }

    /// Each point's load on the beam, (K_e u)_i, as a row over the n coordinates:
    /// sum_j K_ij a_j.
    pub fn load_rows(&self, ncoords: usize) -> Vec<Vec<f64>> {
        let n = self.points.len();
        (0..n)
            .map(|i| {
                let mut row = vec![0.0; ncoords];
                for j in 0..n {
                    for (d, a) in &self.points[j].1.terms {
                        row[d.index()] += self.stiffness[i * n + j] * a;
                    }
                }
                row
            })
            .collect()
    }

    /// For the displacement x, each point's deflection u_i = a_i . x and the load it puts
    /// on the beam, (K_e u)_i (N, positive along the point's direction).
    pub fn point_loads(&self, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = self.points.len();
        let u: Vec<f64> = self.points.iter().map(|(_, a)| a.dot(x)).collect();
        let loads = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| self.stiffness[i * n + j] * u[j])
                    .sum::<f64>()
            })
            .collect();
        (u, loads)
    }
}

impl<I> Target<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> Target<J> {
        Target {
            span: self.span,
            text: self.text.clone(),
            kind: match &self.kind {
                TargetKind::Port(p) => TargetKind::Port(Port {
                    lin: f(&p.lin),
                    kind: p.kind,
                    text: p.text.clone(),
                    span: p.span,
                }),
                TargetKind::Load(i) => TargetKind::Load(*i),
                TargetKind::Support(i) => TargetKind::Support(*i),
                TargetKind::Spring(i) => TargetKind::Spring(*i),
                TargetKind::Damper(i) => TargetKind::Damper(*i),
            },
        }
    }
}

/// One edge of the graph, for `vib graph`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Edge {
    pub element: String,
    pub kind: String,
    /// The element's value, for the label (formatted only when a graph is drawn).
    #[serde(skip)]
    pub value: Option<(f64, Dim)>,
    pub from: Vec<CoordId>,
    pub to: Vec<CoordId>,
    pub label: String,
}

pub struct Built {
    pub model: Model,
    pub errors: Vec<ModelError>,
    pub warnings: Vec<ModelWarning>,
}

#[derive(Clone, Copy)]
enum Owner {
    Mass(CoordId),
    CarriedMass,
    Disk(CoordId, Option<f64>),
    /// A disk whose centre moves along one line (`motion = free`): a pulley on a cable.
    FreeDisk {
        x: CoordId,
        angle: CoordId,
        radius: Option<f64>,
    },
    /// A disk rolling without slip on a surface (`motion = rolling`): its centre's
    /// translation is the coordinate, the angle follows as (x - u_surface) / r.
    RollingDisk {
        x: CoordId,
        radius: f64,
    },
    PivotBar {
        angle: CoordId,
        pivot: f64,
        length: f64,
    },
    FreeBar {
        x: CoordId,
        angle: CoordId,
        cg: f64,
        length: f64,
    },
    Node(CoordId),
    Support(usize),
    /// A continuous member: index into `Model::members`.
    Member(usize),
    /// A pendulum hanging from a pivot (ground or a moving point): its angle, its length.
    Pendulum {
        angle: CoordId,
        length: f64,
    },
    /// An element whose declaration already failed: its ports fail silently, so one
    /// mistake is reported once.
    Broken,
    Other,
}

struct Builder<'p> {
    program: &'p Program,
    model: Model,
    /// Each element's owner, by its name (borrowed from the program: one key per element).
    owners: HashMap<&'p str, (Owner, ElementKind)>,
    errors: Vec<ModelError>,
    warnings: Vec<ModelWarning>,
    node_kinds: HashMap<CoordId, CoordKind>,
    /// Friction elements waiting for the weight of their mass as the normal force.
    pending_normal: Vec<usize>,
    /// Each pendulum's pivot displacement (ground, or the point it hangs from).
    pivots: HashMap<String, Lin>,
    /// A pendulum hung `at` another pendulum: (that pendulum's name, its angle, the
    /// distance below its pivot), so a weight's gravity stiffness reaches every pendulum up
    /// the chain.
    hung_from: HashMap<String, (String, CoordId, f64)>,
    /// Each rolling disk's surface displacement (ground, or the body it rolls on).
    surfaces: HashMap<String, Lin>,
    /// A rolling disk's inertia about its centre (and how it was found), waiting for its
    /// surface.
    rolling_inertia: HashMap<String, (f64, Option<String>)>,
    /// Per coordinate: does a positive value move the points that depend on it vertically?
    /// Resolved from `gravity along` before the pendulums, which need it (`moves_up`).
    up: Vec<bool>,
    /// Where each member is cut (m from end A), from the ports that name its points.
    cuts: HashMap<String, Vec<f64>>,
    mesh: member::Mesh,
}

type R<T> = Result<T, ()>;

pub fn build(program: &Program) -> Built {
    build_with(program, None)
}

/// The model with this member mesh rather than the one its analyses give (`analysis
/// convergence` builds one per element count).
pub fn build_meshed(program: &Program, mesh: member::Mesh) -> Built {
    build_with(program, Some(mesh))
}

fn build_with(program: &Program, mesh: Option<member::Mesh>) -> Built {
    let mut b = Builder {
        program,
        model: Model {
            coordinates: Vec::new(),
            inertias: Vec::new(),
            springs: Vec::new(),
            beam_springs: Vec::new(),
            dampers: Vec::new(),
            frictions: Vec::new(),
            laws: Vec::new(),
            loads: Vec::new(),
            supports: Vec::new(),
            constraints: Vec::new(),
            weights: Vec::new(),
            vertical: Vec::new(),
            g: program.gravity.g,
            g_set_in_file: program.gravity.set_at.is_some(),
            from_weight: Vec::new(),
            initials: Vec::new(),
            edges: Vec::new(),
            targets: Vec::new(),
            members: Vec::new(),
            member_elements: Vec::new(),
            mesh: member::Mesh::default(),
        },
        owners: HashMap::default(),
        errors: Vec::new(),
        warnings: Vec::new(),
        node_kinds: HashMap::default(),
        pending_normal: Vec::new(),
        pivots: HashMap::default(),
        hung_from: HashMap::default(),
        surfaces: HashMap::default(),
        rolling_inertia: HashMap::default(),
        up: Vec::new(),
        cuts: HashMap::default(),
        mesh: member::Mesh::default(),
    };
    match mesh {
        Some(m) => b.mesh = m,
        None => b.mesh_options(),
    }
    b.member_cuts();
    b.bodies();
    b.infer_node_kinds();
    b.rolling_surfaces();
    b.gravity();
    b.pendulums();
    b.connections();
    b.friction_normals();
    b.constraints();
    b.weights_up();
    b.initials();
    b.targets();
    b.checks();
    b.model.mesh = b.mesh;
    Built {
        model: b.model,
        errors: b.errors,
        warnings: b.warnings,
    }
}

fn slot_err(span: Span, what: &str, expected: Dim, found: Dim) -> ModelError {
    if expected == Dim::MASS && found.same_ignoring_angles(Dim::FORCE) {
        return ModelError::WeightForMass {
            span,
            help: "a weight is a force: write `mass NAME { weight = ... }`, or use `lbm` for pound-mass".into(),
        };
    }
    ModelError::Mismatch {
        span,
        context: what.into(),
        expected: crate::eval::unit_label(expected),
        found: crate::eval::unit_label(found),
        help: None,
    }
}

const KG_M2: Dim = Dim::new(1, 2, 0, 0);

/// What a spring's or damper's value is, for a unit mismatch: fixed words, so the common
/// case (no mismatch) formats nothing per element.
fn spring_what(k: CoordKind) -> &'static str {
    match k {
        CoordKind::Translation => "a translation spring's stiffness",
        CoordKind::Rotation => "a rotation spring's stiffness",
    }
}

fn damper_what(k: CoordKind) -> &'static str {
    match k {
        CoordKind::Translation => "a translation damper's coefficient",
        CoordKind::Rotation => "a rotation damper's coefficient",
    }
}

impl Builder<'_> {
    fn new_coord(
        &mut self,
        name: String,
        kind: CoordKind,
        owner: &str,
        span: Span,
        massless: bool,
    ) -> CoordId {
        let id = CoordId(self.model.coordinates.len() as u32);
        self.model.coordinates.push(Coordinate {
            name,
            kind,
            owner: owner.to_string(),
            span,
            massless,
        });
        id
    }

    fn bind(&mut self, v: &Spanned<Value>, slot: Dim, what: &str) -> R<f64> {
        match &v.value {
            Value::Quantity(q) => match q.bind(slot) {
                Ok(x) => Ok(x),
                Err(_) => {
                    self.errors.push(slot_err(v.span, what, slot, q.dim));
                    Err(())
                }
            },
            other => {
                self.errors.push(ModelError::Mismatch {
                    span: v.span,
                    context: what.into(),
                    expected: crate::eval::unit_label(slot),
                    found: other.describe(),
                    help: None,
                });
                Err(())
            }
        }
    }

    fn need<'a>(&mut self, e: &'a ElementDef, key: &str, help: &str) -> R<&'a Spanned<Value>> {
        match e.param(key) {
            Some(v) => Ok(v),
            None => {
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("`{} {}` needs `{key}`", e.kind.word(), e.name.text),
                    label: format!("no `{key}`"),
                    help: Some(help.into()),
                });
                Err(())
            }
        }
    }

    fn positive(&mut self, v: f64, span: Span, what: &str, dim: Dim) -> R<f64> {
        if v > 0.0 {
            Ok(v)
        } else {
            self.errors.push(ModelError::NonPositiveMass {
                span,
                what: what.into(),
                value: format_quantity(Quantity::new(v, dim)),
            });
            Err(())
        }
    }

    /// Pass 1: every element that owns coordinates gets them, with its inertia.
    fn bodies(&mut self) {
        let program = self.program;
        for e in &program.elements {
            let name = &e.name.text;
            let owner = match e.kind {
                ElementKind::Mass => self.mass_coordinate(e),
                ElementKind::Disk if matches!(e.connection, Some(ConnectionRef::At(_))) => {
                    Owner::CarriedMass
                }
                ElementKind::Disk => match e.word("motion").map(|w| w.text.as_str()) {
                    Some("free") | Some("rolling") => match self.moving_disk(e) {
                        Ok(o) => o,
                        Err(()) => Owner::Broken,
                    },
                    _ => self.turning_disk(e),
                },
                ElementKind::Bar => match self.bar(e) {
                    Ok(o) => o,
                    Err(()) => Owner::Broken,
                },
                ElementKind::Pendulum => self.pendulum(e),
                ElementKind::Node => {
                    // Kind settled once connections are known; translation until then.
                    let c = self.new_coord(
                        name.clone(),
                        CoordKind::Translation,
                        name,
                        e.name.span,
                        true,
                    );
                    Owner::Node(c)
                }
                ElementKind::Support => self.support(e),
                k if k.is_member() => match self.member(e) {
                    Ok(o) => o,
                    Err(()) => Owner::Broken,
                },
                _ => Owner::Other,
            };
            self.owners.insert(&e.name.text, (owner, e.kind));
        }
    }

    /// A body's mass at its centre, which translates as x: m on x, and its weight there.
    fn centre_mass(&mut self, name: &str, span: Span, m: f64, x: CoordId) {
        self.model.inertias.push(InertiaStamp {
            element: name.to_string(),
            span,
            value: m,
            kind: CoordKind::Translation,
            lin: Lin::coord(x),
            derivation: None,
        });
        self.model.weights.push(Weight {
            element: name.to_string(),
            mass: m,
            lin: Lin::coord(x),
            up: Lin::default(),
        });
    }

    /// A point mass m moving as `lin`: M += m lin lin^T when the point moves along one
    /// line. A point of a pendulum hung from a vertically moving pivot moves in two
    /// directions at once: vertically with the pivot's vertical terms v, horizontally
    /// with the rest h (the angles, linearized about hanging). The two are orthogonal, so
    /// T = 1/2 m (h'^2 + v'^2): one stamp on each, and no coupling between the pivot's
    /// vertical motion and the swing.
    fn point_mass(&mut self, name: &str, span: Span, m: f64, lin: &Lin) {
        let (v, h) = self.split_up(lin);
        for part in [h, v] {
            if part.is_ground() {
                continue;
            }
            self.model.inertias.push(InertiaStamp {
                element: name.to_string(),
                span,
                value: m,
                kind: CoordKind::Translation,
                lin: part,
                derivation: None,
            });
        }
    }

    /// (vertical part, the rest) of a displacement: its terms split by `up`. The support
    /// term, which `gravity along` cannot name, stays with the rest.
    fn split_up(&self, lin: &Lin) -> (Lin, Lin) {
        let is_up = |c: &CoordId| self.up.get(c.index()).copied().unwrap_or(false);
        let v = Lin {
            terms: lin
                .terms
                .iter()
                .filter(|(c, _)| is_up(c))
                .copied()
                .collect(),
            support: None,
        };
        let h = Lin {
            terms: lin
                .terms
                .iter()
                .filter(|(c, _)| !is_up(c))
                .copied()
                .collect(),
            support: lin.support,
        };
        (v, h)
    }

    /// A moment of inertia J on the rotation `lin`.
    fn rotary_inertia(
        &mut self,
        name: &str,
        span: Span,
        j: f64,
        lin: Lin,
        derivation: Option<String>,
    ) {
        self.model.inertias.push(InertiaStamp {
            element: name.to_string(),
            span,
            value: j,
            kind: CoordKind::Rotation,
            lin,
            derivation,
        });
    }

    /// A node's kind comes from what connects to it.
    fn infer_node_kinds(&mut self) {
        let program = self.program;
        // Only a `node` has a kind to infer: a model without one has nothing to do here
        // (and a large one would look up both ends of every element for nothing).
        if !program.elements.iter().any(|e| e.kind == ElementKind::Node) {
            return;
        }
        // Each pass that changes anything fixes one more node, so this ends; a chain of
        // nodes declared in an unhelpful order may need as many passes as it has nodes.
        loop {
            let mut changed = false;
            for e in &program.elements {
                if let Some(ConnectionRef::Between(a, b)) = &e.connection {
                    let ka = self.peek_kind(a);
                    let kb = self.peek_kind(b);
                    for (p, other) in [(a, kb), (b, ka)] {
                        if let (Some(c), Some(k)) = (self.node_of(p), other) {
                            if let std::collections::hash_map::Entry::Vacant(v) =
                                self.node_kinds.entry(c)
                            {
                                v.insert(k);
                                changed = true;
                            }
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        for (c, k) in self.node_kinds.clone() {
            self.model.coordinates[c.index()].kind = k;
        }
    }

    fn node_of(&self, p: &PortRef) -> Option<CoordId> {
        let b = p.base.as_ref()?;
        match self.owners.get(b.text.as_str()) {
            Some((Owner::Node(c), _)) if matches!(p.access, PortAccessRef::Whole) => Some(*c),
            _ => None,
        }
    }

    fn peek_kind(&self, p: &PortRef) -> Option<CoordKind> {
        let b = p.base.as_ref()?;
        let (owner, _) = self.owners.get(b.text.as_str())?;
        match (owner, &p.access) {
            (Owner::Node(c), PortAccessRef::Whole) => self.node_kinds.get(c).copied(),
            (Owner::Mass(_), _) => Some(CoordKind::Translation),
            // As `port` resolves them: the disk and its `.angle` turn, `.rim` and `@r` move.
            (Owner::Disk(..), PortAccessRef::Whole) => Some(CoordKind::Rotation),
            (Owner::Disk(..), PortAccessRef::Field(f)) if f.text == "angle" => {
                Some(CoordKind::Rotation)
            }
            (Owner::Disk(..), _) => Some(CoordKind::Translation),
            (Owner::PivotBar { .. } | Owner::FreeBar { .. }, PortAccessRef::At(_)) => {
                Some(CoordKind::Translation)
            }
            (Owner::PivotBar { .. }, _) => Some(CoordKind::Rotation),
            (Owner::FreeBar { .. }, PortAccessRef::Field(f)) if f.text == "x" => {
                Some(CoordKind::Translation)
            }
            (Owner::FreeBar { .. }, _) => Some(CoordKind::Rotation),
            (Owner::FreeDisk { .. } | Owner::RollingDisk { .. }, PortAccessRef::Field(f))
                if f.text == "angle" =>
            {
                Some(CoordKind::Rotation)
            }
            (Owner::FreeDisk { .. }, PortAccessRef::Whole) => None,
            (Owner::FreeDisk { .. } | Owner::RollingDisk { .. }, _) => Some(CoordKind::Translation),
            (Owner::Support(i), _) => self.model.supports.get(*i).map(|s| s.kind),
            (Owner::Pendulum { .. }, PortAccessRef::At(_)) => Some(CoordKind::Translation),
            (Owner::Pendulum { .. }, _) => Some(CoordKind::Rotation),
            _ => None,
        }
    }

    fn position(&mut self, q: &Spanned<Quantity>) -> R<f64> {
        match q.value.bind(Dim::LENGTH) {
            Ok(x) => Ok(x),
            Err(_) => {
                self.errors.push(slot_err(
                    q.span,
                    "a position on a body",
                    Dim::LENGTH,
                    q.value.dim,
                ));
                Err(())
            }
        }
    }

    /// Resolve a port to its displacement along one line: what a spring, damper,
    /// friction element, force, tie, constraint or analysis output acts along. A point
    /// of a pendulum hung from a vertically moving point moves in two directions (the
    /// pivot's vertical motion and the horizontal swing, `point_mass`); their sum is
    /// no displacement along any line, so such a point is refused here.
    fn port(&mut self, p: &PortRef) -> R<Port> {
        let port = self.port_motion(p)?;
        // `split_up` without building the two parts: is there a vertical term, and a
        // horizontal term or a support?
        let is_up = |c: CoordId| self.up.get(c.index()).copied().unwrap_or(false);
        let vertical = port.lin.terms.iter().any(|&(c, _)| is_up(c));
        let rest = port.lin.support.is_some() || port.lin.terms.iter().any(|&(c, _)| !is_up(c));
        if vertical && rest {
            self.errors.push(ModelError::NotAvailable {
                span: p.span,
                message: format!("`{}` moves both vertically and horizontally", port.text),
                label: "a point of a pendulum on a vertically moving pivot".into(),
                help: Some(
                    "an element here would act along no single line: attach it to the pivot's body, or to a pendulum whose pivot moves horizontally"
                        .into(),
                ),
            });
            return Err(());
        }
        Ok(port)
    }

    /// Resolve a port to its whole motion, in whatever directions: for what rides on the
    /// point (a carried mass, a pendulum's pivot), whose inertia is split by direction.
    fn port_motion(&mut self, p: &PortRef) -> R<Port> {
        let text = p.text();
        let Some(base) = &p.base else {
            return Ok(Port {
                lin: Lin::default(),
                kind: PortKind::Ground,
                text,
                span: p.span,
            });
        };
        let Some(&(owner, ekind)) = self.owners.get(base.text.as_str()) else {
            // Sorted: `owners` is a hash map, and a tie between two names must not be
            // settled by its order (the suggestion changed from run to run).
            let mut names: Vec<&str> = self.owners.keys().copied().collect();
            names.sort_unstable();
            let help = closest(&base.text, &names).map(|s| format!("did you mean `{s}`?"));
            let is_param = self.program.parameter(&base.text).is_some();
            self.errors.push(ModelError::UnknownPort {
                span: base.span,
                name: base.text.clone(),
                help: if is_param {
                    Some(format!(
                        "`{}` is a parameter; a port is `ground`, a body, a node or a support",
                        base.text
                    ))
                } else {
                    help
                },
            });
            return Err(());
        };
        let bad_field = |s: &mut Self, f: &crate::syntax::Ident, allowed: &str| {
            s.errors.push(ModelError::BadPort {
                span: f.span,
                message: format!("`{}` has no port `.{}`", base.text, f.text),
                label: "unknown port".into(),
                help: Some(allowed.into()),
            });
        };
        if let PortAccessRef::FieldAt(f, _) | PortAccessRef::SubField(f, _) = &p.access {
            if !matches!(owner, Owner::Member(_)) {
                self.errors.push(ModelError::BadPort {
                    span: f.span,
                    message: format!("`{}.{}` is a member's port", base.text, f.text),
                    label: "not a member".into(),
                    help: Some(format!(
                        "`.{}@d` and `.{}.end` are ports of a beam; `{}` is a {}",
                        f.text,
                        f.text,
                        base.text,
                        ekind.word()
                    )),
                });
                return Err(());
            }
        }
        // Called once, on whichever arm resolves the port: it takes the text.
        let port = |lin: Lin, kind: PortKind| Port {
            lin,
            kind,
            text,
            span: p.span,
        };
        match owner {
            Owner::Mass(c) => match &p.access {
                // Refused (and reported) before the owner is looked at.
                PortAccessRef::FieldAt(..) | PortAccessRef::SubField(..) => Err(()),
                PortAccessRef::Whole => Ok(port(Lin::coord(c), PortKind::Translation)),
                PortAccessRef::Field(f) => {
                    bad_field(
                        self,
                        f,
                        &format!("a mass is a port itself: write `{}`", base.text),
                    );
                    Err(())
                }
                PortAccessRef::At(q) => {
                    self.errors.push(ModelError::BadPort {
                        span: q.span,
                        message: format!("a point mass `{}` has no points", base.text),
                        label: "no `@` on a mass".into(),
                        help: Some(format!("write `{}`", base.text)),
                    });
                    Err(())
                }
            },
            Owner::Disk(c, radius) => match &p.access {
                // Refused (and reported) before the owner is looked at.
                PortAccessRef::FieldAt(..) | PortAccessRef::SubField(..) => Err(()),
                PortAccessRef::Whole => Ok(port(Lin::coord(c), PortKind::Rotation)),
                PortAccessRef::At(q) => {
                    let r = self.position(q)?;
                    Ok(port(
                        Lin {
                            terms: vec![(c, r)],
                            support: None,
                        },
                        PortKind::Translation,
                    ))
                }
                PortAccessRef::Field(f) if f.text == "rim" => match radius {
                    Some(r) => Ok(port(
                        Lin {
                            terms: vec![(c, r)],
                            support: None,
                        },
                        PortKind::Translation,
                    )),
                    None => {
                        self.errors.push(ModelError::BadPort {
                            span: f.span,
                            message: format!("`{}.rim` needs the disk's radius", base.text),
                            label: "no radius".into(),
                            help: Some(format!(
                                "give `disk {} = ... {{ radius = ... }}`, or write `{}@0.1 m`",
                                base.text, base.text
                            )),
                        });
                        Err(())
                    }
                },
                PortAccessRef::Field(f) if f.text == "angle" => {
                    Ok(port(Lin::coord(c), PortKind::Rotation))
                }
                PortAccessRef::Field(f) => {
                    bad_field(
                        self,
                        f,
                        &format!("a disk's ports are `{0}`, `{0}.rim` and `{0}@r`", base.text),
                    );
                    Err(())
                }
            },
            Owner::PivotBar {
                angle,
                pivot,
                length,
            } => match &p.access {
                // Refused (and reported) before the owner is looked at.
                PortAccessRef::FieldAt(..) | PortAccessRef::SubField(..) => Err(()),
                PortAccessRef::Whole => Ok(port(Lin::coord(angle), PortKind::Rotation)),
                PortAccessRef::Field(f) if f.text == "angle" => {
                    Ok(port(Lin::coord(angle), PortKind::Rotation))
                }
                PortAccessRef::At(q) => {
                    let d = self.position(q)?;
                    self.within_bar(d, q.span, &base.text, length)?;
                    Ok(port(
                        Lin {
                            terms: vec![(angle, d - pivot)],
                            support: None,
                        },
                        PortKind::Translation,
                    ))
                }
                PortAccessRef::Field(f) => {
                    bad_field(self, f, &format!("a pivoted bar turns about its pivot: its ports are `{0}` (the angle) and `{0}@d`", base.text));
                    Err(())
                }
            },
            Owner::FreeBar {
                x,
                angle,
                cg,
                length,
            } => match &p.access {
                // Refused (and reported) before the owner is looked at.
                PortAccessRef::FieldAt(..) | PortAccessRef::SubField(..) => Err(()),
                PortAccessRef::Whole => {
                    self.errors.push(ModelError::BadPort {
                        span: p.span,
                        message: format!("`{}` has two coordinates", base.text),
                        label: "which one?".into(),
                        help: Some(format!(
                            "write `{0}.x`, `{0}.angle`, or a point `{0}@d`",
                            base.text
                        )),
                    });
                    Err(())
                }
                PortAccessRef::Field(f) if f.text == "x" => {
                    Ok(port(Lin::coord(x), PortKind::Translation))
                }
                PortAccessRef::Field(f) if f.text == "angle" => {
                    Ok(port(Lin::coord(angle), PortKind::Rotation))
                }
                PortAccessRef::At(q) => {
                    let d = self.position(q)?;
                    self.within_bar(d, q.span, &base.text, length)?;
                    Ok(port(
                        Lin {
                            terms: vec![(x, 1.0), (angle, d - cg)],
                            support: None,
                        },
                        PortKind::Translation,
                    ))
                }
                PortAccessRef::Field(f) => {
                    bad_field(
                        self,
                        f,
                        &format!(
                            "a free bar's ports are `{0}.x`, `{0}.angle` and `{0}@d`",
                            base.text
                        ),
                    );
                    Err(())
                }
            },
            Owner::Node(c) => match &p.access {
                PortAccessRef::Whole => {
                    let k = self.model.coordinates[c.index()].kind;
                    Ok(port(Lin::coord(c), PortKind::of(k)))
                }
                _ => {
                    self.errors.push(ModelError::BadPort {
                        span: p.span,
                        message: format!("node `{}` is a single point", base.text),
                        label: "no `.` or `@` on a node".into(),
                        help: Some(format!("write `{}`", base.text)),
                    });
                    Err(())
                }
            },
            Owner::Support(i) => {
                let kind = self.model.supports[i].kind;
                Ok(port(
                    Lin {
                        terms: Vec::new(),
                        support: Some((i, 1.0)),
                    },
                    PortKind::of(kind),
                ))
            }
            Owner::Pendulum { angle, length } => match &p.access {
                // Refused (and reported) before the owner is looked at.
                PortAccessRef::FieldAt(..) | PortAccessRef::SubField(..) => Err(()),
                PortAccessRef::Whole => Ok(port(Lin::coord(angle), PortKind::Rotation)),
                PortAccessRef::Field(f) if f.text == "angle" => {
                    Ok(port(Lin::coord(angle), PortKind::Rotation))
                }
                PortAccessRef::At(q) => {
                    let d = self.position(q)?;
                    self.within_bar(d, q.span, &base.text, length)?;
                    let pivot = self.pivots.get(&base.text).cloned().unwrap_or_default();
                    Ok(port(
                        pivot.add_scaled(&Lin::coord(angle), d),
                        PortKind::Translation,
                    ))
                }
                PortAccessRef::Field(f) => {
                    bad_field(self, f, &format!("a pendulum's ports are `{0}` (the angle) and `{0}@d`, d below the pivot", base.text));
                    Err(())
                }
            },
            Owner::FreeDisk { .. } | Owner::RollingDisk { .. } => {
                self.moving_disk_port(p, owner, port)
            }
            Owner::Member(i) => {
                let (lin, kind) = self.member_port(i, p)?;
                Ok(port(lin, kind))
            }
            Owner::Broken => Err(()),
            Owner::CarriedMass | Owner::Other => {
                self.errors.push(ModelError::NotAPort {
                    span: base.span,
                    name: base.text.clone(),
                    kind: if matches!(owner, Owner::CarriedMass) { format!("carried {}", ekind.word()) } else { ekind.word().into() },
                    help: Some(if matches!(owner, Owner::CarriedMass) {
                        format!("a carried {} moves with the point it is `at`; connect to that point", ekind.word())
                    } else {
                        "ports are `ground`, masses, disks, bars (and their points), nodes and supports".into()
                    }),
                });
                Err(())
            }
        }
    }

    /// The kind of a two-ended element's ports: one kind, or either with ground. Joining
    /// ground to ground, or a translation to a rotation, is an error.
    fn joined_kind(&mut self, e: &ElementDef, pa: &Port, pb: &Port) -> R<PortKind> {
        let name = e.name.text.clone();
        let kind = match (pa.kind, pb.kind) {
            (PortKind::Ground, PortKind::Ground) => {
                self.errors.push(ModelError::BadPort {
                    span: e.connection_span.unwrap_or(e.name.span),
                    message: format!("`{name}` joins ground to ground"),
                    label: "both ends fixed".into(),
                    help: None,
                });
                return Err(());
            }
            (PortKind::Ground, k) | (k, PortKind::Ground) => k,
            (x, y) if x == y => x,
            (x, y) => {
                let (rot, trans) = if x == PortKind::Rotation {
                    (pa, pb)
                } else {
                    (pb, pa)
                };
                self.errors.push(ModelError::MixedKinds {
                    span: e.connection_span.unwrap_or(e.name.span),
                    name: name.clone(),
                    from: pa.text.clone(),
                    to: pb.text.clone(),
                    from_kind: x.word().into(),
                    to_kind: y.word().into(),
                    help: format!(
                        "attach `{}` to a point of the rotating body at its lever arm, e.g. `{}@0.1 m`, so its rotation moves the point",
                        trans.text, rot.text.split(['.', '@']).next().unwrap_or("J")
                    ),
                });
                return Err(());
            }
        };
        Ok(kind)
    }

    fn coords_of(lin: &Lin) -> Vec<CoordId> {
        lin.terms.iter().map(|(c, _)| *c).collect()
    }

    /// Pass 2: the edges.
    fn connections(&mut self) {
        let program = self.program;
        for e in &program.elements {
            match e.kind {
                ElementKind::Spring | ElementKind::Damper | ElementKind::Friction => {
                    self.two_ended(e)
                }
                ElementKind::Force | ElementKind::Moment => self.load(e),
                ElementKind::Mass => self.mass(e),
                ElementKind::Disk if matches!(e.connection, Some(ConnectionRef::At(_))) => {
                    self.carried_disk(e)
                }
                ElementKind::Pendulum
                | ElementKind::Pin
                | ElementKind::Cable
                | ElementKind::Gear
                | ElementKind::Weld => {}
                k if k.is_member() => {}
                ElementKind::BeamSpring => {
                    let _ = self.beam_spring(e);
                }
                _ => {
                    if let Some(c) = &e.connection {
                        if !matches!(e.kind, ElementKind::Mass) {
                            let span = e.connection_span.unwrap_or(e.name.span);
                            let _ = c;
                            self.errors.push(ModelError::BadPort {
                                span,
                                message: format!("a {} takes no connection", e.kind.word()),
                                label: "not allowed here".into(),
                                help: None,
                            });
                        }
                    }
                }
            }
        }
    }

    fn missing_value(&mut self, e: &ElementDef, what: &str, example: &str) {
        self.errors.push(ModelError::Missing {
            span: e.name.span,
            message: format!("{} `{}` needs its {what}", e.kind.word(), e.name.text),
            label: "no value".into(),
            help: Some(format!(
                "e.g. `{} {} = {example} ...`",
                e.kind.word(),
                e.name.text
            )),
        });
    }

    fn single_coord(&mut self, p: &PortRef, what: &str) -> R<CoordId> {
        let port = self.port(p)?;
        match (port.lin.terms.as_slice(), port.lin.support) {
            ([(c, k)], None) if *k == 1.0 => Ok(*c),
            _ => {
                self.errors.push(ModelError::BadPort {
                    span: p.span,
                    message: format!("{what} names one coordinate"),
                    label: "not a coordinate".into(),
                    help: Some("a coordinate is a mass, a disk, a pivoted bar, `AB.x`, `AB.angle` or a node".into()),
                });
                Err(())
            }
        }
    }

    fn constraints(&mut self) {
        let program = self.program;
        let mut seen: HashMap<CoordId, Span> = HashMap::default();
        for c in &program.constraints {
            let Ok(left) = self.single_coord(&c.coordinate, "the left side of `constrain`") else {
                continue;
            };
            let left_kind = self.model.coordinates[left.index()].kind;
            let mut lin = Lin::default();
            let mut ok = true;
            for (coef, p) in &c.terms {
                let Ok(port) = self.port(p) else {
                    ok = false;
                    continue;
                };
                if port.lin.support.is_some() || port.kind == PortKind::Ground {
                    self.errors.push(ModelError::BadPort {
                        span: p.span,
                        message: "a constraint ties coordinates".into(),
                        label: format!("this is {}", if port.kind == PortKind::Ground { "ground" } else { "a support" }),
                        help: Some("a fixed coordinate is simply not declared; a moving one is a `support`".into()),
                    });
                    ok = false;
                    continue;
                }
                let port_dim = if port.kind == PortKind::Rotation {
                    Dim::RADIAN
                } else {
                    Dim::LENGTH
                };
                let term = Quantity::new(coef.value, coef.dim.mul(port_dim));
                match term.bind(left_kind.dim()) {
                    Ok(k) => lin = lin.add_scaled(&port.lin, k),
                    Err(_) => {
                        self.errors.push(slot_err(
                            p.span,
                            &format!(
                                "a term of the constraint on `{}`",
                                self.model.coordinates[left.index()].name
                            ),
                            left_kind.dim(),
                            term.dim,
                        ));
                        ok = false;
                    }
                }
            }
            if !ok {
                continue;
            }
            if lin.terms.is_empty() {
                // Every term cancelled (`constrain b = a - a`): b = 0 holds b still.
                let name = self.model.coordinates[left.index()].name.clone();
                self.locked(
                    c.span,
                    &format!("`constrain {name}`"),
                    left,
                    "its terms cancel, which",
                    &[],
                );
                continue;
            }
            if let Some(&first) = seen.get(&left) {
                self.errors.push(ModelError::ConstrainedTwice {
                    span: c.span,
                    name: self.model.coordinates[left.index()].name.clone(),
                    first,
                });
                continue;
            }
            if lin.terms.iter().any(|(x, _)| *x == left) {
                self.errors.push(ModelError::ConstraintCycle {
                    span: c.span,
                    chain: format!("`{0}` -> `{0}`", self.model.coordinates[left.index()].name),
                });
                continue;
            }
            seen.insert(left, c.span);
            self.model.edges.push(Edge {
                element: format!("constrain {}", self.model.coordinates[left.index()].name),
                kind: "constraint".into(),
                from: vec![left],
                to: Self::coords_of(&lin),
                label: "constrain".into(),
                value: None,
            });
            self.model.constraints.push(Constraint {
                coordinate: left,
                terms: lin.terms,
                span: c.span,
                by: "constrain".into(),
            });
        }
        self.constraint_cycles();
        self.ties();
    }

    fn constraint_cycles(&mut self) {
        let by_left: HashMap<CoordId, usize> = self
            .model
            .constraints
            .iter()
            .enumerate()
            .map(|(i, c)| (c.coordinate, i))
            .collect();
        let n = self.model.constraints.len();
        let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
        let mut bad = vec![false; n];
        for start in 0..n {
            if state[start] != 0 {
                continue;
            }
            // Iterative DFS keeping the path, so the cycle can be named.
            let mut path: Vec<(usize, usize)> = vec![(start, 0)];
            state[start] = 1;
            while let Some(&mut (node, ref mut next)) = path.last_mut() {
                let terms = &self.model.constraints[node].terms;
                if *next < terms.len() {
                    let dep = terms[*next].0;
                    *next += 1;
                    if let Some(&j) = by_left.get(&dep) {
                        if state[j] == 1 {
                            let from = path.iter().position(|(x, _)| *x == j).unwrap_or(0);
                            let mut names: Vec<String> = path[from..]
                                .iter()
                                .map(|(x, _)| {
                                    format!(
                                        "`{}`",
                                        self.model.coordinates
                                            [self.model.constraints[*x].coordinate.index()]
                                        .name
                                    )
                                })
                                .collect();
                            names.push(names[0].clone());
                            if !bad[j] {
                                self.errors.push(ModelError::ConstraintCycle {
                                    span: self.model.constraints[j].span,
                                    chain: names.join(" -> "),
                                });
                            }
                            for (x, _) in &path[from..] {
                                bad[*x] = true;
                            }
                        } else if state[j] == 0 {
                            state[j] = 1;
                            path.push((j, 0));
                        }
                    }
                } else {
                    state[node] = 2;
                    path.pop();
                }
            }
        }
        if bad.iter().any(|b| *b) {
            let mut i = 0;
            self.model.constraints.retain(|_| {
                let keep = !bad[i];
                i += 1;
                keep
            });
        }
    }

    /// `gravity along`: which coordinates move points vertically (`up`). A weight acts
    /// through the vertical displacement of the point that carries it, whatever
    /// coordinates that involves:
    /// - a listed coordinate moves vertically (a mass, a node, a pivoted bar's or a
    ///   turning disk's angle, whose points then move arm * angle vertically);
    /// - a free bar's points move x + (d - cg) angle along one line, and so do a free
    ///   disk's (x + d angle): listing either coordinate makes that line vertical, so both
    ///   are vertical;
    /// - a pendulum's angle never is: linearized about hanging, its points swing
    ///   horizontally, and its weight acts on the angle through the gravity stiffness
    ///   m g cg. Listing it is an error rather than a second, wrong, gravity load.
    fn gravity(&mut self) {
        let program = self.program;
        self.up = vec![false; self.model.coordinates.len()];
        for p in &program.gravity.along {
            let Ok(c) = self.single_coord(p, "`gravity along`") else {
                continue;
            };
            let owner = self.model.coordinates[c.index()].owner.clone();
            match self.owners.get(owner.as_str()).map(|o| o.0) {
                Some(Owner::Pendulum { .. }) => {
                    self.errors.push(ModelError::BadPort {
                        span: p.span,
                        message: format!("`gravity along` names the angle of pendulum `{owner}`"),
                        label: "a pendulum's angle swings horizontally".into(),
                        help: Some(format!(
                            "a pendulum's weight already acts on its angle through the gravity stiffness `{owner} (gravity)`; list the vertical coordinates of what it hangs from, if any"
                        )),
                    });
                    continue;
                }
                Some(Owner::FreeBar { x, angle, .. } | Owner::FreeDisk { x, angle, .. }) => {
                    self.up[x.index()] = true;
                    self.up[angle.index()] = true;
                }
                _ => self.up[c.index()] = true,
            }
            self.model.vertical.push(c);
        }
    }

    /// Each weight's vertical part, once every weight is known (carried masses come with
    /// the connections).
    fn weights_up(&mut self) {
        if self.model.vertical.is_empty() {
            return;
        }
        let ups: Vec<Lin> = self
            .model
            .weights
            .iter()
            .map(|w| self.split_up(&w.lin).0)
            .collect();
        for (w, up) in self.model.weights.iter_mut().zip(ups) {
            w.up = up;
        }
    }

    /// Resolve the ports and elements that analysis options name.
    fn targets(&mut self) {
        let program = self.program;
        for a in &program.analyses {
            for (key, v) in &a.options {
                if !crate::eval::TARGET_KEYS.contains(&key.text.as_str()) {
                    continue;
                }
                let (pref, span) = match v {
                    crate::eval::OptionValue::Word(w) => (
                        PortRef {
                            base: Some(w.clone()),
                            access: PortAccessRef::Whole,
                            span: w.span,
                        },
                        w.span,
                    ),
                    crate::eval::OptionValue::Port(p) => (p.clone(), p.span),
                    crate::eval::OptionValue::Value(v) => {
                        self.errors.push(ModelError::BadPort {
                            span: v.span,
                            message: format!("`{}` names an element or a port", key.text),
                            label: "a value".into(),
                            help: Some(
                                "e.g. `input = F`, `output = m2` or `output = AB@0.3 m`".into(),
                            ),
                        });
                        continue;
                    }
                    // Only `Takes::Name` keys get here, which hold none of the others.
                    _ => continue,
                };
                let text = pref.text();
                let name = pref
                    .base
                    .as_ref()
                    .map(|b| b.text.clone())
                    .unwrap_or_default();
                let whole = matches!(pref.access, PortAccessRef::Whole);
                let find = |v: &[Link]| v.iter().position(|l| l.element == name);
                let kind = if whole && self.model.loads.iter().any(|l| l.element == name) {
                    TargetKind::Load(
                        self.model
                            .loads
                            .iter()
                            .position(|l| l.element == name)
                            .unwrap_or(0),
                    )
                } else if whole && self.model.supports.iter().any(|l| l.name == name) {
                    TargetKind::Support(
                        self.model
                            .supports
                            .iter()
                            .position(|l| l.name == name)
                            .unwrap_or(0),
                    )
                } else if let (true, Some(i)) = (whole, find(&self.model.springs)) {
                    TargetKind::Spring(i)
                } else if let (true, Some(i)) = (whole, find(&self.model.dampers)) {
                    TargetKind::Damper(i)
                } else {
                    match self.port(&pref) {
                        Ok(p) => TargetKind::Port(p),
                        Err(()) => continue,
                    }
                };
                self.model.targets.push(Target { span, text, kind });
            }
        }
    }

    fn checks(&mut self) {
        // Dangling nodes: a node joins at least two elements (a constraint counts as one).
        let mut count = vec![0usize; self.model.coordinates.len()];
        // One buffer for every edge's coordinates (an edge per element of a large model).
        let mut touched: Vec<CoordId> = Vec::new();
        for e in &self.model.edges {
            touched.clear();
            touched.extend(e.from.iter().chain(e.to.iter()).copied());
            touched.sort();
            touched.dedup();
            for c in &touched {
                count[c.index()] += 1;
            }
        }
        for (i, c) in self.model.coordinates.iter().enumerate() {
            // The count first: only a coordinate joined less than twice needs its owner.
            if count[i] < 2
                && matches!(self.owners.get(c.owner.as_str()), Some((Owner::Node(_), _)))
            {
                self.errors.push(ModelError::DanglingNode {
                    span: c.span,
                    name: c.name.clone(),
                    count: count[i],
                    plural: if count[i] == 1 {
                        String::new()
                    } else {
                        "s".into()
                    },
                });
            }
        }
        let any_inertia = !self.model.inertias.is_empty() || !self.model.member_elements.is_empty();
        // A member is a body too: one that failed has said why already.
        let any_body = self.program.elements.iter().any(|e| {
            matches!(
                e.kind,
                ElementKind::Mass | ElementKind::Disk | ElementKind::Bar | ElementKind::Pendulum
            ) || e.kind.is_member()
        });
        if !any_inertia
            && !self.program.elements.is_empty()
            && (!any_body || self.errors.is_empty())
        {
            self.errors.push(ModelError::NoInertia {
                span: self.program.elements[0].name.span,
            });
        }
        let _ = unit_string;
    }
}
