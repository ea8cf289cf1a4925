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
use crate::numerics::hash::FastMap as HashMap;
use crate::suggest::closest;
use crate::syntax::Span;
use crate::units::{format_quantity, format_sig, unit_string, Dim, Quantity};
use serde::Serialize;

mod beam_spring;
mod disks;
mod ties;

/// Index of a coordinate of the full (unconstrained) model. Not a bare usize across stages.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct CoordId(pub u32);

impl CoordId {
    pub fn index(self) -> usize {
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
#[derive(Clone, Debug, PartialEq, Default, Serialize)]
pub struct Lin {
    pub terms: Vec<(CoordId, f64)>,
    pub support: Option<(usize, f64)>,
}

impl Lin {
    pub fn coord(c: CoordId) -> Lin {
        Lin {
            terms: vec![(c, 1.0)],
            support: None,
        }
    }
    pub fn scaled(&self, s: f64) -> Lin {
        Lin {
            terms: self.terms.iter().map(|&(c, k)| (c, k * s)).collect(),
            support: self.support.map(|(i, k)| (i, k * s)),
        }
    }
    /// self + s * other
    pub fn add_scaled(&self, other: &Lin, s: f64) -> Lin {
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
pub struct Port {
    pub lin: Lin,
    pub kind: PortKind,
    pub text: String,
    pub span: Span,
}

/// M += value * lin lin^T
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InertiaStamp {
    pub element: String,
    pub span: Span,
    pub value: f64,
    /// kg for a translation, kg*m^2 for a rotation
    pub kind: CoordKind,
    pub lin: Lin,
    /// How the value was made, for reports (e.g. "10 kg * (2 m)^2 / 12 + ...").
    pub derivation: Option<String>,
}

/// An element acting along a deflection: a spring (K += k a a^T) or a damper (C += c a a^T).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Link {
    pub element: String,
    pub span: Span,
    pub value: f64,
    pub kind: CoordKind,
    /// delta = u(to) - u(from)
    pub delta: Lin,
    /// Hysteretic loss factor (springs).
    pub loss: f64,
    pub from: String,
    pub to: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Load {
    pub element: String,
    pub span: Span,
    pub signal: TypedSignal,
    pub kind: CoordKind,
    /// The generalized force is signal * lin (virtual work).
    pub on: Lin,
    pub port: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Support {
    pub name: String,
    pub span: Span,
    pub signal: TypedSignal,
    pub kind: CoordKind,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Friction {
    pub name: String,
    pub span: Span,
    pub delta: Lin,
    /// Kinetic friction force (N), and the static one (N): mu N, mu_s N, or a given force.
    pub kinetic: f64,
    pub static_force: f64,
    /// How the normal force was found, for reports (e.g. "weight of m = 98.1 N").
    pub normal_note: Option<String>,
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
pub struct BeamSpring {
    pub element: String,
    pub span: Span,
    /// The ports the beam carries (their text) and their displacements.
    pub points: Vec<(String, Lin)>,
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
    /// Connection count per coordinate (for the dangling-node check and `vib graph`).
    pub edges: Vec<Edge>,
    pub targets: Vec<Target>,
}

/// What an analysis option such as `frf`'s `input` or `output` names.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum TargetKind {
    Port(Port),
    /// Index into `Model::loads`.
    Load(usize),
    /// Index into `Model::supports`.
    Support(usize),
    /// Indices into `Model::springs` / `Model::dampers` (an element's force).
    Spring(usize),
    Damper(usize),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Target {
    /// The option's span (analyses find their targets by it).
    pub span: Span,
    pub text: String,
    pub kind: TargetKind,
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
}

type R<T> = Result<T, ()>;

pub fn build(program: &Program) -> Built {
    let mut b = Builder {
        program,
        model: Model {
            coordinates: Vec::new(),
            inertias: Vec::new(),
            springs: Vec::new(),
            beam_springs: Vec::new(),
            dampers: Vec::new(),
            frictions: Vec::new(),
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
    };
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
                ElementKind::Mass => {
                    if matches!(e.connection, Some(ConnectionRef::At(_))) {
                        Owner::CarriedMass
                    } else {
                        let c = self.new_coord(
                            name.clone(),
                            CoordKind::Translation,
                            name,
                            e.name.span,
                            false,
                        );
                        Owner::Mass(c)
                    }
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
                ElementKind::Pendulum => {
                    let c =
                        self.new_coord(name.clone(), CoordKind::Rotation, name, e.name.span, false);
                    match e
                        .param("length")
                        .map(|l| self.bind(l, Dim::LENGTH, "a pendulum's length"))
                    {
                        Some(Ok(l)) if l > 0.0 => Owner::Pendulum {
                            angle: c,
                            length: l,
                        },
                        Some(Ok(l)) => {
                            let span = e.param("length").map_or(e.name.span, |v| v.span);
                            let _ = self.positive(l, span, "a pendulum's length", Dim::LENGTH);
                            Owner::Broken
                        }
                        Some(Err(())) => Owner::Broken,
                        None => {
                            self.errors.push(ModelError::Missing {
                                span: e.name.span,
                                message: format!("`pendulum {name}` needs `length`"),
                                label: "no `length`".into(),
                                help: Some(
                                    "e.g. `pendulum P { mass = 1 kg, length = 0.5 m }`".into(),
                                ),
                            });
                            Owner::Broken
                        }
                    }
                }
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
                ElementKind::Support => {
                    let i = self.model.supports.len();
                    match &e.value {
                        Some(v) => {
                            let sig = match &v.value {
                                Value::Signal(s) => Some(s.clone()),
                                Value::Quantity(q) => Some(TypedSignal {
                                    signal: crate::eval::Signal::Constant { value: q.value },
                                    dim: q.dim,
                                }),
                                _ => None,
                            };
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
                                        s.signal = crate::eval::Signal::Scaled { factor: f, signal: Box::new(s.signal) };
                                    }
                                    s.dim = kind.dim();
                                    self.model.supports.push(Support {
                                        name: name.clone(),
                                        span: e.name.span,
                                        signal: s,
                                        kind,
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
                            help: Some(format!("e.g. `support {name} = harmonic(amplitude = 1 mm, frequency = 5 Hz)`")),
                        }),
                    }
                    if self.model.supports.len() > i {
                        Owner::Support(i)
                    } else {
                        Owner::Broken
                    }
                }
                _ => Owner::Other,
            };
            self.owners.insert(&e.name.text, (owner, e.kind));
        }
    }

    fn bar(&mut self, e: &ElementDef) -> R<Owner> {
        let name = e.name.text.clone();
        let help = "e.g. `bar AB { mass = 10 kg, length = 2 m, pivot = 0.5 m }`";
        let mv = self.need(e, "mass", help)?;
        let m = self.bind(mv, Dim::MASS, "a bar's mass")?;
        if m < 0.0 {
            self.errors.push(ModelError::NonPositiveMass {
                span: mv.span,
                what: "a bar's mass".into(),
                value: format_quantity(Quantity::new(m, Dim::MASS)),
            });
            return Err(());
        }
        let lv = self.need(e, "length", help)?;
        let l = self.bind(lv, Dim::LENGTH, "a bar's length")?;
        self.positive(l, lv.span, "a bar's length", Dim::LENGTH)?;
        let cg = match e.param("cg") {
            Some(v) => {
                let x = self.bind(v, Dim::LENGTH, "a bar's centre of mass")?;
                self.within_bar(x, v.span, &name, l)?;
                x
            }
            None => l / 2.0,
        };
        let (i_cg, i_text) = match e.param("inertia") {
            Some(v) => {
                let i = self.bind(v, KG_M2, "a bar's moment of inertia")?;
                if i < 0.0 {
                    self.positive(i, v.span, "a bar's moment of inertia", KG_M2)?;
                }
                (i, format_quantity(Quantity::new(i, KG_M2)))
            }
            None => (
                m * l * l / 12.0,
                format!(
                    "{} * ({})^2 / 12",
                    format_quantity(Quantity::new(m, Dim::MASS)),
                    format_quantity(Quantity::new(l, Dim::LENGTH))
                ),
            ),
        };
        let massless = m == 0.0 && i_cg == 0.0;
        match e.param("pivot") {
            Some(pv) => {
                let pivot = self.bind(pv, Dim::LENGTH, "a bar's pivot position")?;
                self.within_bar(pivot, pv.span, &name, l)?;
                let angle = self.new_coord(
                    name.clone(),
                    CoordKind::Rotation,
                    &name,
                    e.name.span,
                    massless,
                );
                let arm = cg - pivot;
                // Parallel-axis theorem: I_pivot = I_cg + m d^2.
                let i_pivot = i_cg + m * arm * arm;
                if i_pivot > 0.0 {
                    let derivation = if arm != 0.0 {
                        format!(
                            "{i_text} + {} * ({})^2",
                            format_quantity(Quantity::new(m, Dim::MASS)),
                            format_quantity(Quantity::new(arm.abs(), Dim::LENGTH))
                        )
                    } else {
                        i_text
                    };
                    self.model.inertias.push(InertiaStamp {
                        element: name.clone(),
                        span: e.name.span,
                        value: i_pivot,
                        kind: CoordKind::Rotation,
                        lin: Lin::coord(angle),
                        derivation: Some(derivation),
                    });
                }
                if m > 0.0 {
                    self.model.weights.push(Weight {
                        element: name.clone(),
                        mass: m,
                        lin: Lin {
                            terms: vec![(angle, arm)],
                            support: None,
                        },
                        up: Lin::default(),
                    });
                }
                Ok(Owner::PivotBar {
                    angle,
                    pivot,
                    length: l,
                })
            }
            None => {
                let x = self.new_coord(
                    format!("{name}.x"),
                    CoordKind::Translation,
                    &name,
                    e.name.span,
                    m == 0.0,
                );
                let angle = self.new_coord(
                    format!("{name}.angle"),
                    CoordKind::Rotation,
                    &name,
                    e.name.span,
                    i_cg == 0.0,
                );
                if m > 0.0 {
                    self.centre_mass(&name, e.name.span, m, x);
                }
                if i_cg > 0.0 {
                    self.rotary_inertia(&name, e.name.span, i_cg, Lin::coord(angle), Some(i_text));
                }
                Ok(Owner::FreeBar {
                    x,
                    angle,
                    cg,
                    length: l,
                })
            }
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

    fn within_bar(&mut self, x: f64, span: Span, name: &str, l: f64) -> R<()> {
        if x < -1e-12 * l || x > l * (1.0 + 1e-12) {
            self.errors.push(ModelError::OutsideBar {
                span,
                name: name.into(),
                value: format_quantity(Quantity::new(x, Dim::LENGTH)),
                length: format_quantity(Quantity::new(l, Dim::LENGTH)),
            });
            return Err(());
        }
        Ok(())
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

    /// Pendulums: a bob (or a body with its centre of mass `cg` from the pivot and its own
    /// `inertia`) hanging under gravity. T = 1/2 m (u_pivot' + cg theta')^2 + 1/2 I theta'^2;
    /// V = m g cg (1 - cos theta) ~ 1/2 m g cg theta^2, linearized about the hanging
    /// equilibrium: a torsional stiffness m g cg on the angle.
    fn pendulums(&mut self) {
        let program = self.program;
        // A pendulum hung `at` another pendulum needs that one's pivot first, whatever
        // the order they are written in: place each after the pendulum it hangs from
        // (a cycle, which the graph checks report, keeps the written order).
        let all: Vec<_> = program
            .elements
            .iter()
            .filter(|e| e.kind == ElementKind::Pendulum)
            .collect();
        let hangs_from = |e: &crate::eval::ElementDef| -> Option<String> {
            match &e.connection {
                Some(ConnectionRef::At(p)) => p
                    .base
                    .as_ref()
                    .map(|b| b.text.clone())
                    .filter(|t| all.iter().any(|o| o.name.text == *t)),
                _ => None,
            }
        };
        let mut order = Vec::with_capacity(all.len());
        let mut placed = crate::numerics::hash::FastSet::default();
        loop {
            let before = order.len();
            for e in &all {
                if !placed.contains(&e.name.text)
                    && hangs_from(e).is_none_or(|d| placed.contains(&d))
                {
                    placed.insert(e.name.text.clone());
                    order.push(*e);
                }
            }
            if order.len() == before {
                break;
            }
        }
        // What is left hangs in a cycle (itself included: `pendulum p at p@0.3 m`), or from
        // one: its pivot would be a point of a pendulum whose pivot is not known, which
        // reads as a fixed pivot. Each cycle is an error once, at the first of its
        // pendulums in the file; the pendulums left are broken, so nothing more is said.
        let unplaced: Vec<&crate::eval::ElementDef> = all
            .iter()
            .copied()
            .filter(|e| !placed.contains(&e.name.text))
            .collect();
        let mut reported: crate::numerics::hash::FastSet<String> =
            crate::numerics::hash::FastSet::default();
        for e in &unplaced {
            // Walk up from e until a pendulum repeats: the part from its first visit on
            // is the cycle (bounded: every step moves to an unplaced pendulum).
            let mut path: Vec<String> = vec![e.name.text.clone()];
            let mut at = *e;
            let cycle = loop {
                let Some(up) = hangs_from(at) else { break None };
                if let Some(i) = path.iter().position(|n| *n == up) {
                    break Some(path[i..].to_vec());
                }
                let Some(next) = unplaced.iter().find(|o| o.name.text == up) else {
                    break None;
                };
                path.push(up);
                at = next;
            };
            let Some(cycle) = cycle else { continue };
            if cycle.iter().any(|n| reported.contains(n)) {
                continue;
            }
            // Report at the member written first.
            let first = unplaced
                .iter()
                .find(|o| cycle.contains(&o.name.text))
                .copied()
                .unwrap_or(*e);
            let k = cycle
                .iter()
                .position(|n| *n == first.name.text)
                .unwrap_or(0);
            let mut chain: Vec<String> = cycle[k..]
                .iter()
                .chain(cycle[..k].iter())
                .map(|n| format!("`{n}`"))
                .collect();
            chain.push(chain[0].clone());
            let span = match &first.connection {
                Some(ConnectionRef::At(p)) => p.span,
                _ => first.connection_span.unwrap_or(first.name.span),
            };
            self.errors.push(ModelError::PendulumCycle {
                span,
                from: chain.get(1).cloned().unwrap_or_default(),
                chain: chain.join(" -> "),
            });
            reported.extend(cycle);
        }
        for e in &unplaced {
            if let Some(entry) = self.owners.get_mut(e.name.text.as_str()) {
                entry.0 = Owner::Broken;
            }
        }
        for e in order {
            let name = e.name.text.clone();
            let Some(&(Owner::Pendulum { angle, length }, _)) = self.owners.get(name.as_str())
            else {
                continue;
            };
            let pivot = match &e.connection {
                Some(ConnectionRef::At(p)) => match self.port_motion(p) {
                    Ok(port) if port.kind != PortKind::Rotation => port.lin,
                    Ok(_) => {
                        self.errors.push(ModelError::BadPort {
                            span: p.span,
                            message: "a pendulum hangs from a point that translates".into(),
                            label: "a rotation".into(),
                            help: Some(
                                "hang it from a mass, a point of a body (`AB@d`) or a support"
                                    .into(),
                            ),
                        });
                        continue;
                    }
                    Err(()) => continue,
                },
                None => Lin::default(),
                Some(_) => {
                    self.errors.push(ModelError::BadPort {
                        span: e.connection_span.unwrap_or(e.name.span),
                        message: "a pendulum hangs `at` a point, or from a fixed pivot".into(),
                        label: "not allowed here".into(),
                        help: Some(format!("write `pendulum {name} {{ ... }} at block`")),
                    });
                    continue;
                }
            };
            let mass = match e.param("mass") {
                Some(v) => match self.bind(v, Dim::MASS, "a pendulum's mass") {
                    Ok(m) if m >= 0.0 => m,
                    Ok(m) => {
                        let _ = self.positive(m, v.span, "a pendulum's mass", Dim::MASS);
                        continue;
                    }
                    Err(()) => continue,
                },
                None => 0.0,
            };
            let cg = match e.param("cg") {
                Some(v) => match self.bind(v, Dim::LENGTH, "a pendulum's centre of mass") {
                    Ok(x) => {
                        if self.within_bar(x, v.span, &name, length).is_err() {
                            continue;
                        }
                        x
                    }
                    Err(()) => continue,
                },
                None => length,
            };
            let inertia = match e.param("inertia") {
                Some(v) => match self.bind(v, KG_M2, "a pendulum's moment of inertia") {
                    Ok(i) => i,
                    Err(()) => continue,
                },
                None => 0.0,
            };
            if let Some(ConnectionRef::At(p)) = &e.connection {
                if let (Some(b), PortAccessRef::At(q)) = (&p.base, &p.access) {
                    if let (Some(&(Owner::Pendulum { angle: up, .. }, _)), Ok(d)) =
                        (self.owners.get(b.text.as_str()), q.value.bind(Dim::LENGTH))
                    {
                        self.hung_from.insert(name.clone(), (b.text.clone(), up, d));
                    }
                }
            }
            let cg_lin = pivot.add_scaled(&Lin::coord(angle), cg);
            if mass > 0.0 {
                self.point_mass(&name, e.name.span, mass, &cg_lin);
                // Its weight loads what it hangs from (the vertical terms of the pivot);
                // on the angle it acts through the gravity stiffness below instead.
                self.model.weights.push(Weight {
                    element: name.clone(),
                    mass,
                    lin: cg_lin,
                    up: Lin::default(),
                });
                self.gravity_link(&name, e.name.span, mass, &name, cg, angle);
            }
            if inertia > 0.0 {
                self.model.inertias.push(InertiaStamp {
                    element: name.clone(),
                    span: e.name.span,
                    value: inertia,
                    kind: CoordKind::Rotation,
                    lin: Lin::coord(angle),
                    derivation: None,
                });
            }
            self.pivots.insert(name, pivot);
        }
    }

    /// The gravity stiffness m g d of a mass hanging d below a pendulum's pivot.
    /// The gravity stiffness of a weight hanging under pendulum `pendulum`, d below its
    /// pivot: m g d on that pendulum's angle, and, when the pendulum itself hangs from
    /// another one, m g d' on each pendulum up the chain (V = m g sum_j d_j (1 - cos
    /// theta_j) for the weight's height under a chain of absolute angles theta_j).
    fn gravity_link(
        &mut self,
        name: &str,
        span: Span,
        mass: f64,
        pendulum: &str,
        d: f64,
        angle: CoordId,
    ) {
        let g = self.model.g;
        let (mut at, mut d, mut angle) = (pendulum.to_string(), d, angle);
        // Bounded by the number of pendulums: a cycle of pendulums is refused elsewhere.
        for _ in 0..=self.hung_from.len() {
            self.model.springs.push(Link {
                element: format!("{name} (gravity)"),
                span,
                value: mass * g * d,
                kind: CoordKind::Rotation,
                delta: Lin::coord(angle),
                loss: 0.0,
                from: "ground".into(),
                to: name.to_string(),
            });
            match self.hung_from.get(&at) {
                Some((up, up_angle, up_d)) => {
                    (at, d, angle) = (up.clone(), *up_d, *up_angle);
                }
                None => break,
            }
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
        // Called once, on whichever arm resolves the port: it takes the text.
        let port = |lin: Lin, kind: PortKind| Port {
            lin,
            kind,
            text,
            span: p.span,
        };
        match owner {
            Owner::Mass(c) => match &p.access {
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
            Owner::Broken => Err(()),
            Owner::CarriedMass | Owner::Other => {
                self.errors.push(ModelError::NotAPort {
                    span: base.span,
                    name: base.text.clone(),
                    kind: if matches!(owner, Owner::CarriedMass) { "carried mass".into() } else { ekind.word().into() },
                    help: Some(if matches!(owner, Owner::CarriedMass) {
                        "a carried mass moves with the point it is `at`; connect to that point".into()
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
            let name = e.name.text.clone();
            match e.kind {
                ElementKind::Spring | ElementKind::Damper | ElementKind::Friction => {
                    let Some(ConnectionRef::Between(a, b)) = &e.connection else {
                        self.errors.push(ModelError::Missing {
                            span: e.name.span,
                            message: format!("{} `{name}` needs its two ends", e.kind.word()),
                            label: "no `between P and Q`".into(),
                            help: Some(format!(
                                "e.g. `{} {name} = ... between ground and m1`",
                                e.kind.word()
                            )),
                        });
                        continue;
                    };
                    let (Ok(pa), Ok(pb)) = (self.port(a), self.port(b)) else {
                        continue;
                    };
                    if let (Some((i, _)), Some((j, _))) = (pa.lin.support, pb.lin.support) {
                        if i != j {
                            self.errors.push(ModelError::BadPort {
                                span: e.connection_span.unwrap_or(e.name.span),
                                message: "an element between two supports moves nothing".into(),
                                label: "both ends prescribed".into(),
                                help: None,
                            });
                            continue;
                        }
                    }
                    let Ok(kind) = self.joined_kind(e, &pa, &pb) else {
                        continue;
                    };
                    let ck = if kind == PortKind::Rotation {
                        CoordKind::Rotation
                    } else {
                        CoordKind::Translation
                    };
                    let delta = pb.lin.add_scaled(&pa.lin, -1.0);
                    self.model.edges.push(Edge {
                        element: name.clone(),
                        kind: e.kind.word().into(),
                        from: Self::coords_of(&pa.lin),
                        to: Self::coords_of(&pb.lin),
                        label: String::new(),
                        value: None,
                    });
                    match e.kind {
                        ElementKind::Spring => {
                            let slot = match ck {
                                CoordKind::Translation => Dim::new(1, 0, -2, 0),
                                CoordKind::Rotation => Dim::new(1, 2, -2, -1),
                            };
                            let Some(v) = &e.value else {
                                self.missing_value(e, "stiffness", "2 kN/m");
                                continue;
                            };
                            let Ok(k) = self.bind(v, slot, spring_what(ck)) else {
                                continue;
                            };
                            if k <= 0.0 {
                                self.warnings.push(ModelWarning::NonPositiveStiffness {
                                    span: v.span,
                                    name: name.clone(),
                                    value: format_quantity(Quantity::new(k, slot)),
                                });
                            }
                            let loss = match e.param("loss") {
                                Some(l) => match self.bind(l, Dim::NONE, "a loss factor") {
                                    Ok(x) => x,
                                    Err(()) => continue,
                                },
                                None => 0.0,
                            };
                            if let Some(last) = self.model.edges.last_mut() {
                                last.value = Some((k, slot));
                            }
                            self.model.springs.push(Link {
                                element: name.clone(),
                                span: v.span,
                                value: k,
                                kind: ck,
                                delta,
                                loss,
                                from: pa.text,
                                to: pb.text,
                            });
                        }
                        ElementKind::Damper => {
                            let slot = match ck {
                                CoordKind::Translation => Dim::new(1, 0, -1, 0),
                                CoordKind::Rotation => Dim::new(1, 2, -1, -1),
                            };
                            let Some(v) = &e.value else {
                                self.missing_value(e, "coefficient", "50 N*s/m");
                                continue;
                            };
                            let Ok(c) = self.bind(v, slot, damper_what(ck)) else {
                                continue;
                            };
                            if c < 0.0 {
                                self.warnings.push(ModelWarning::NegativeDamping {
                                    span: v.span,
                                    name: name.clone(),
                                    value: format_quantity(Quantity::new(c, slot)),
                                });
                            }
                            if let Some(last) = self.model.edges.last_mut() {
                                last.value = Some((c, slot));
                            }
                            self.model.dampers.push(Link {
                                element: name.clone(),
                                span: v.span,
                                value: c,
                                kind: ck,
                                delta,
                                loss: 0.0,
                                from: pa.text,
                                to: pb.text,
                            });
                        }
                        _ => {
                            if let Ok((kinetic, static_force, normal)) = self.friction_params(e) {
                                if let Some(last) = self.model.edges.last_mut() {
                                    last.label = format!("{name} (friction)");
                                }
                                self.model.frictions.push(Friction {
                                    name: name.clone(),
                                    span: e.name.span,
                                    delta,
                                    kinetic,
                                    static_force,
                                    normal_note: None,
                                });
                                if normal.is_none() {
                                    self.pending_normal.push(self.model.frictions.len() - 1);
                                }
                            }
                        }
                    }
                }
                ElementKind::Force | ElementKind::Moment => {
                    let Some(ConnectionRef::On(p)) = &e.connection else {
                        self.errors.push(ModelError::Missing {
                            span: e.name.span,
                            message: format!(
                                "{} `{name}` needs the port it acts on",
                                e.kind.word()
                            ),
                            label: "no `on PORT`".into(),
                            help: Some(format!("e.g. `{} {name} = ... on m1`", e.kind.word())),
                        });
                        continue;
                    };
                    let Ok(port) = self.port(p) else { continue };
                    let want = if e.kind == ElementKind::Force {
                        PortKind::Translation
                    } else {
                        PortKind::Rotation
                    };
                    if port.kind != want {
                        self.errors.push(ModelError::BadPort {
                            span: p.span,
                            message: format!("a {} acts on a {}", e.kind.word(), want.word()),
                            label: format!("this port is a {}", port.kind.word()),
                            help: Some(if e.kind == ElementKind::Force {
                                "use `moment` on a rotation, or a point of the body (`AB@d`, `J1@r`)".into()
                            } else {
                                "use `force` on a translation".into()
                            }),
                        });
                        continue;
                    }
                    if port.lin.support.is_some() {
                        self.errors.push(ModelError::BadPort {
                            span: p.span,
                            message: "a load on a support does nothing: its motion is prescribed"
                                .into(),
                            label: "a support".into(),
                            help: None,
                        });
                        continue;
                    }
                    let Some(v) = &e.value else {
                        self.missing_value(
                            e,
                            "time function",
                            "harmonic(amplitude = 100 N, frequency = 10 Hz)",
                        );
                        continue;
                    };
                    let slot = if e.kind == ElementKind::Force {
                        Dim::FORCE
                    } else {
                        Dim::new(1, 2, -2, 0)
                    };
                    let signal = match &v.value {
                        Value::Signal(s) => s.clone(),
                        Value::Quantity(q) => TypedSignal {
                            signal: crate::eval::Signal::Constant { value: q.value },
                            dim: q.dim,
                        },
                        other => {
                            self.errors.push(ModelError::Mismatch {
                                span: v.span,
                                context: format!("a {}", e.kind.word()),
                                expected: crate::eval::unit_label(slot),
                                found: other.describe(),
                                help: None,
                            });
                            continue;
                        }
                    };
                    let Ok(f) = Quantity::new(1.0, signal.dim).bind(slot) else {
                        self.errors.push(slot_err(
                            v.span,
                            &format!("a {}", e.kind.word()),
                            slot,
                            signal.dim,
                        ));
                        continue;
                    };
                    let mut signal = signal;
                    if f != 1.0 {
                        signal.signal = crate::eval::Signal::Scaled {
                            factor: f,
                            signal: Box::new(signal.signal),
                        };
                    }
                    signal.dim = slot;
                    self.model.edges.push(Edge {
                        element: name.clone(),
                        kind: e.kind.word().into(),
                        from: Vec::new(),
                        to: Self::coords_of(&port.lin),
                        label: format!("{name} ({})", signal.signal.form()),
                        value: None,
                    });
                    self.model.loads.push(Load {
                        element: name.clone(),
                        span: v.span,
                        signal,
                        kind: if e.kind == ElementKind::Force {
                            CoordKind::Translation
                        } else {
                            CoordKind::Rotation
                        },
                        on: port.lin,
                        port: port.text,
                    });
                }
                ElementKind::Mass => {
                    let m = match (&e.value, e.param("weight")) {
                        (Some(v), None) => {
                            let Ok(m) = self.bind(v, Dim::MASS, "a mass") else {
                                continue;
                            };
                            let Ok(m) = self.positive(m, v.span, "a mass", Dim::MASS) else {
                                continue;
                            };
                            m
                        }
                        (None, Some(w)) => {
                            let Ok(wv) = self.bind(w, Dim::FORCE, "a weight") else {
                                continue;
                            };
                            let Ok(wv) = self.positive(wv, w.span, "a weight", Dim::FORCE) else {
                                continue;
                            };
                            self.model.from_weight.push((name.clone(), wv));
                            wv / self.model.g
                        }
                        (Some(v), Some(_)) => {
                            self.errors.push(ModelError::BadPort {
                                span: v.span,
                                message: "a mass is given by value or by weight, not both".into(),
                                label: "value".into(),
                                help: Some("keep one".into()),
                            });
                            continue;
                        }
                        (None, None) => {
                            self.missing_value(e, "mass", "2 kg");
                            continue;
                        }
                    };
                    let lin = match (&e.connection, self.owners.get(name.as_str()).map(|o| o.0)) {
                        (Some(ConnectionRef::At(p)), _) => {
                            let Ok(port) = self.port_motion(p) else {
                                continue;
                            };
                            if port.kind != PortKind::Translation || port.lin.support.is_some() {
                                self.errors.push(ModelError::BadPort {
                                    span: p.span,
                                    message: "a carried mass rides on a point of a body".into(),
                                    label: format!(
                                        "this is a {}",
                                        if port.lin.support.is_some() {
                                            "support"
                                        } else {
                                            port.kind.word()
                                        }
                                    ),
                                    help: Some("e.g. `mass m = 2 kg at AB@0.3 m`".into()),
                                });
                                continue;
                            }
                            if let (Some(b), PortAccessRef::At(q)) = (&p.base, &p.access) {
                                if let Some(&(Owner::Pendulum { angle, .. }, _)) =
                                    self.owners.get(b.text.as_str())
                                {
                                    if let Ok(d) = q.value.bind(Dim::LENGTH) {
                                        self.gravity_link(&name, e.name.span, m, &b.text, d, angle);
                                    }
                                }
                            }
                            self.model.edges.push(Edge {
                                element: name.clone(),
                                kind: "carried mass".into(),
                                from: Vec::new(),
                                to: Self::coords_of(&port.lin),
                                label: name.clone(),
                                value: None,
                            });
                            port.lin
                        }
                        (None, Some(Owner::Mass(c))) => Lin::coord(c),
                        (Some(c), _) => {
                            let span = match c {
                                ConnectionRef::Between(p, _)
                                | ConnectionRef::On(p)
                                | ConnectionRef::At(p) => p.span,
                            };
                            self.errors.push(ModelError::BadPort {
                                span,
                                message: "a mass is free (its own coordinate) or `at` a point"
                                    .into(),
                                label: "not allowed here".into(),
                                help: Some(format!(
                                    "write `mass {name} = ...` or `mass {name} = ... at AB@d`"
                                )),
                            });
                            continue;
                        }
                        _ => continue,
                    };
                    self.model.weights.push(Weight {
                        element: name.clone(),
                        mass: m,
                        lin: lin.clone(),
                        up: Lin::default(),
                    });
                    let span = e.value.as_ref().map_or(e.name.span, |v| v.span);
                    self.point_mass(&name, span, m, &lin);
                }
                ElementKind::Pendulum
                | ElementKind::Pin
                | ElementKind::Cable
                | ElementKind::Gear => {}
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

    /// (kinetic, static, normal given): a `force`, or `mu` (and `static`) times `normal`.
    /// Without `normal`, the coefficients are kept per newton and the weight of the mass
    /// the element touches is applied once the masses are known (`friction_normals`).
    fn friction_params(&mut self, e: &ElementDef) -> R<(f64, f64, Option<f64>)> {
        let (fk, fs, normal) = self.friction_values(e)?;
        // Static below sliding friction would break away and re-stick without end.
        if let Some(s) = e.param("static").filter(|_| fs < fk * (1.0 - 1e-12)) {
            let (shown_s, shown_k) = if e.param("force").is_some() {
                (
                    format_quantity(Quantity::new(fs, Dim::FORCE)),
                    format_quantity(Quantity::new(fk, Dim::FORCE)),
                )
            } else {
                // The coefficients as written (times `normal` when it is given).
                let per = normal.unwrap_or(1.0).max(f64::MIN_POSITIVE);
                (
                    format!("mu_s = {}", format_sig(fs / per, 4)),
                    format!("mu = {}", format_sig(fk / per, 4)),
                )
            };
            self.errors.push(ModelError::StaticBelowKinetic {
                span: s.span,
                name: e.name.text.clone(),
                fs: shown_s,
                fk: shown_k,
            });
            return Err(());
        }
        Ok((fk, fs, normal))
    }

    fn friction_values(&mut self, e: &ElementDef) -> R<(f64, f64, Option<f64>)> {
        match (e.param("force"), e.param("mu")) {
            (Some(fv), None) => {
                let f = self.bind(fv, Dim::FORCE, "a friction force")?;
                let f = self.friction_magnitude(e, fv, f, "`force`", Dim::FORCE)?;
                // With a given force, `static` is the static friction force.
                let fs = match e.param("static") {
                    Some(s) => {
                        let x = self.bind(s, Dim::FORCE, "a static friction force")?;
                        self.friction_magnitude(e, s, x, "`static`", Dim::FORCE)?
                    }
                    None => f,
                };
                Ok((f, fs, Some(f)))
            }
            (None, Some(mv)) => {
                let mu = self.bind(mv, Dim::NONE, "a friction coefficient")?;
                let mu = self.friction_magnitude(e, mv, mu, "`mu`", Dim::NONE)?;
                let mu_s = match e.param("static") {
                    Some(s) => {
                        let x = self.bind(s, Dim::NONE, "a static friction coefficient")?;
                        self.friction_magnitude(e, s, x, "`static`", Dim::NONE)?
                    }
                    None => mu,
                };
                match e.param("normal") {
                    Some(nv) => {
                        let n = self.bind(nv, Dim::FORCE, "a normal force")?;
                        let n = self.friction_magnitude(e, nv, n, "`normal`", Dim::FORCE)?;
                        Ok((mu * n, mu_s * n, Some(n)))
                    }
                    None => Ok((mu, mu_s, None)),
                }
            }
            _ => {
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("friction `{}` needs `force` or `mu`", e.name.text),
                    label: "one of them".into(),
                    help: Some("e.g. `friction f { mu = 0.1 } between ground and m` or `{ force = 9.81 N }`".into()),
                });
                Err(())
            }
        }
    }

    /// A friction force, coefficient or normal force is a magnitude: Coulomb friction
    /// F = mu N opposes the sliding velocity, so a negative value would push along it and
    /// feed energy in (a free "decay" that grows), and a non-finite one has no meaning.
    /// Zero is allowed (no friction).
    fn friction_magnitude(
        &mut self,
        e: &ElementDef,
        v: &Spanned<Value>,
        x: f64,
        key: &str,
        dim: Dim,
    ) -> R<f64> {
        if x >= 0.0 && x.is_finite() {
            return Ok(x);
        }
        self.errors.push(ModelError::NegativeFriction {
            span: v.span,
            name: e.name.text.clone(),
            key: key.into(),
            value: if dim == Dim::NONE {
                format_sig(x, 4)
            } else {
                format_quantity(Quantity::new(x, dim))
            },
        });
        Err(())
    }

    /// `normal` defaults to the weight of the one mass a friction element touches.
    fn friction_normals(&mut self) {
        for i in std::mem::take(&mut self.pending_normal) {
            let f = &self.model.frictions[i];
            let coords: Vec<CoordId> = f.delta.terms.iter().map(|(c, _)| *c).collect();
            let masses: Vec<(String, f64)> = self
                .model
                .inertias
                .iter()
                .filter(|s| {
                    s.kind == CoordKind::Translation
                        && s.lin.terms.len() == 1
                        && coords.contains(&s.lin.terms[0].0)
                })
                .map(|s| (s.element.clone(), s.value))
                .collect();
            match masses.as_slice() {
                [(name, m)] => {
                    let n = m * self.model.g;
                    let f = &mut self.model.frictions[i];
                    f.kinetic *= n;
                    f.static_force *= n;
                    f.normal_note = Some(format!(
                        "normal force = weight of {name} = {} (g = {})",
                        format_quantity(Quantity::new(n, Dim::FORCE)),
                        format_quantity(Quantity::new(self.model.g, Dim::new(0, 1, -2, 0)))
                    ));
                }
                _ => {
                    let (name, span) = (f.name.clone(), f.span);
                    self.errors.push(ModelError::Missing {
                        span,
                        message: format!("friction `{name}` touches {} masses: its normal force is not the weight of one", masses.len()),
                        label: "no `normal`".into(),
                        help: Some(format!("give it: `friction {name} {{ mu = ..., normal = 100 N }}`")),
                    });
                }
            }
        }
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

    fn initials(&mut self) {
        let program = self.program;
        // Several `initial` statements on one coordinate merge (one may give the
        // displacement, another the velocity); the spans of the keys given so far, per
        // coordinate, find a key given twice, which is an error rather than the last one
        // silently winning (or, as before, a later statement dropping an earlier key).
        let mut given: HashMap<CoordId, (usize, Option<Span>, Option<Span>)> = HashMap::default();
        for i in &program.initials {
            let Ok(c) = self.single_coord(&i.coordinate, "`initial`") else {
                continue;
            };
            let coord = &self.model.coordinates[c.index()];
            let kind = coord.kind;
            if let Some(con) = self.model.constraints.iter().find(|x| x.coordinate == c) {
                let by: Vec<String> = con
                    .terms
                    .iter()
                    .map(|(d, _)| format!("`{}`", self.model.coordinates[d.index()].name))
                    .collect();
                let tie = con.by.split(',').next().unwrap_or("constrain");
                self.errors.push(ModelError::InitialOnEliminated {
                    span: i.coordinate.span,
                    name: coord.name.clone(),
                    by: if tie == "constrain" {
                        "a `constrain`".into()
                    } else {
                        format!("`{tie}`")
                    },
                    help: if tie == "constrain" {
                        format!("give the initial condition on {} instead", by.join(" or "))
                    } else {
                        format!(
                            "give the initial condition on {} instead, or write the tie's ports the other way round to keep `{}`",
                            by.join(" or "),
                            coord.name
                        )
                    },
                });
                continue;
            }
            let mut x0 = 0.0;
            let mut v0 = 0.0;
            if let Some(d) = &i.displacement {
                if kind == CoordKind::Rotation && !d.value.dim.has_angle() && d.value.value != 0.0 {
                    self.errors.push(ModelError::AngleRequired {
                        span: d.span,
                        what: format!("the initial displacement of rotation `{}`", coord.name),
                        help: "write e.g. `displacement = 2 deg` or `0.01 rad`".into(),
                    });
                    continue;
                }
                match d.value.bind(kind.dim()) {
                    Ok(x) => x0 = x,
                    Err(_) => {
                        self.errors.push(slot_err(
                            d.span,
                            "an initial displacement",
                            kind.dim(),
                            d.value.dim,
                        ));
                        continue;
                    }
                }
            }
            if let Some(v) = &i.velocity {
                let slot = kind.dim().div(Dim::TIME);
                match v.value.bind(slot) {
                    Ok(x) => v0 = x,
                    Err(_) => {
                        self.errors.push(slot_err(
                            v.span,
                            "an initial velocity",
                            slot,
                            v.value.dim,
                        ));
                        continue;
                    }
                }
            }
            let d_span = i.displacement.as_ref().map(|d| d.span);
            let v_span = i.velocity.as_ref().map(|v| v.span);
            let Some(&(at, d_first, v_first)) = given.get(&c) else {
                given.insert(c, (self.model.initials.len(), d_span, v_span));
                self.model.initials.push(Initial {
                    coordinate: c,
                    displacement: x0,
                    velocity: v0,
                    span: i.span,
                });
                continue;
            };
            let name = self.model.coordinates[c.index()].name.clone();
            let mut twice = false;
            for (key, now, first) in [
                ("displacement", d_span, d_first),
                ("velocity", v_span, v_first),
            ] {
                if let (Some(span), Some(first)) = (now, first) {
                    self.errors.push(ModelError::DuplicateInitial {
                        span,
                        first,
                        name: name.clone(),
                        key: key.into(),
                    });
                    twice = true;
                }
            }
            if twice {
                continue;
            }
            let merged = &mut self.model.initials[at];
            if d_span.is_some() {
                merged.displacement = x0;
            }
            if v_span.is_some() {
                merged.velocity = v0;
            }
            given.insert(c, (at, d_first.or(d_span), v_first.or(v_span)));
        }
    }

    /// Resolve the ports and elements that analysis options name.
    fn targets(&mut self) {
        let program = self.program;
        for a in &program.analyses {
            for (key, v) in &a.options {
                if !matches!(key.text.as_str(), "input" | "output" | "pulse") {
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
        let any_inertia = !self.model.inertias.is_empty();
        let any_body = self.program.elements.iter().any(|e| {
            matches!(
                e.kind,
                ElementKind::Mass | ElementKind::Disk | ElementKind::Bar | ElementKind::Pendulum
            )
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
