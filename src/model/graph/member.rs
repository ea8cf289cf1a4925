//! Continuous members (`string`, `rod`, `shaft`, `beam`): a uniform field along a length,
//! cut into finite elements whose nodes are ordinary coordinates of the graph.
//!
//! Every member is cut at its ends and at every point a port names (an attachment, a tie, a
//! load, an analysis's port); the pieces between cuts share the run's `elements` in
//! proportion to their length, at least one each (language reference §15, sketch rule 14).
//! A node owns the field (`B@d`: a translation, or a shaft's twist) and on a beam its slope
//! (`B.slope@d`, dw/dx, a rotation); an end fixed by `ends` owns none of them, so whatever
//! names it acts on ground. Each element stamps its consistent (or lumped) mass and its
//! stiffness on the nodes' displacements (`MemberElement`), and keeps its uniform
//! properties, so an analysis can replace the element by its exact dynamic stiffness.

use super::*;
use crate::eval::Section;
use crate::numerics::members::{self as num, MassMatrix, MemberKind, Uniform};
use std::sync::Arc;

/// Distinct element lengths whose matrices are kept for sharing.
const SHARED_LENGTHS: usize = 8;

/// An element length and its stiffness and mass matrices.
type SharedMatrices = (f64, Arc<[f64]>, Arc<[f64]>);

/// Positions closer than this fraction of the member's length are one point (rule 12).
const SAME_POINT: f64 = 1e-9;

/// The name of a member's node coordinate, the same text an `expect` index resolves to:
/// `B@0.5 m`, `B.slope@0.5 m`.
pub fn point_name(member: &str, slope: bool, position: f64) -> String {
    crate::eval::member_point_name(member, slope, position)
}

/// The member kinds as the model keeps them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MemberForm {
    String,
    Rod,
    Shaft,
    Beam,
}

impl MemberForm {
    pub fn word(self) -> &'static str {
        match self {
            MemberForm::String => "string",
            MemberForm::Rod => "rod",
            MemberForm::Shaft => "shaft",
            MemberForm::Beam => "beam",
        }
    }
    fn field_kind(self) -> CoordKind {
        match self {
            MemberForm::Shaft => CoordKind::Rotation,
            _ => CoordKind::Translation,
        }
    }
}

/// An end condition of a member (`ends = [fixed, free]`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    Fixed,
    Free,
    /// A beam's end with w = 0 and no moment.
    Pinned,
    /// A beam's end with zero slope and no shear.
    Sliding,
}

impl End {
    pub fn word(self) -> &'static str {
        match self {
            End::Fixed => "fixed",
            End::Free => "free",
            End::Pinned => "pinned",
            End::Sliding => "sliding",
        }
    }
    fn holds_field(self) -> bool {
        matches!(self, End::Fixed | End::Pinned)
    }
    fn holds_slope(self) -> bool {
        matches!(self, End::Fixed | End::Sliding)
    }
}

/// A node of a member's mesh: its position and its coordinates (none where `ends` fixes
/// them).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MemberNode {
    pub position: f64,
    pub field: Option<CoordId>,
    pub slope: Option<CoordId>,
    /// A cut (an end or a point a port names), not only a mesh node.
    pub cut: bool,
}

/// A uniform member, meshed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Member {
    pub name: String,
    pub span: Span,
    pub form: MemberForm,
    #[serde(skip)]
    pub uniform: Uniform,
    pub ends: [End; 2],
    /// Its nodes in order along it, ends included.
    pub nodes: Vec<MemberNode>,
    /// The member in words, for reports: `beam, EI = 2.8e3 N*m^2, 7.85 kg/m, 1 m, fixed-free`.
    pub description: String,
}

/// One finite element of a member: K and M on its end DOFs (w1, theta1, w2, theta2 for a
/// beam; u1, u2 otherwise), each DOF a combination of coordinates (empty where fixed).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MemberElement<I = CoordId> {
    /// Index into `Model::members`.
    pub member: usize,
    /// Where it starts along the member (m), and its length.
    pub start: f64,
    pub length: f64,
    /// The piece's own uniform properties (its `length` is the element's), for the
    /// analyses that put its exact dynamic stiffness in place of K and M.
    #[serde(skip)]
    pub uniform: Uniform,
    pub dofs: Vec<Lin<I>>,
    /// Row-major, `dofs.len()` square. Shared: the elements of an evenly cut piece have one
    /// length and so one matrix, and the reduced copy in `Assembled` points at the same.
    #[serde(skip)]
    pub stiffness: Arc<[f64]>,
    #[serde(skip)]
    pub mass: Arc<[f64]>,
}

impl<I> MemberElement<I> {
    pub fn map<J>(&self, f: impl Fn(&Lin<I>) -> Lin<J>) -> MemberElement<J> {
        MemberElement {
            member: self.member,
            start: self.start,
            length: self.length,
            uniform: self.uniform,
            dofs: self.dofs.iter().map(f).collect(),
            stiffness: Arc::clone(&self.stiffness),
            mass: Arc::clone(&self.mass),
        }
    }
}

/// The mesh every member of a run is cut into (the analyses' `elements`, `element_length`
/// and `mass_matrix`, one setting per run).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Mesh {
    /// Elements per member, shared among its pieces in proportion to length.
    pub per_member: usize,
    /// The longest element allowed, when `element_length` is given (m).
    pub element_length: Option<f64>,
    pub lumped: bool,
}

impl Default for Mesh {
    fn default() -> Mesh {
        Mesh {
            per_member: 10,
            element_length: None,
            lumped: false,
        }
    }
}

/// How a member reads one geometric property (A, I, J): from its own key, else its
/// section's value (given as the second argument), with the span of what gave it.
type GeometricProperty<'a, B> =
    dyn Fn(&mut B, &str, Option<f64>, Dim) -> R<Option<(f64, Span)>> + 'a;

impl crate::model::Model {
    /// The finite-element mesh in words, for the report of a route that solves on it:
    /// `finite elements: 10 Hermite beam elements on 1 member, consistent mass`. None
    /// without members.
    pub fn mesh_description(&self) -> Option<String> {
        if self.members.is_empty() {
            return None;
        }
        let n = self.member_elements.len();
        let kinds: Vec<&str> = {
            let mut k: Vec<&str> = self
                .members
                .iter()
                .map(|m| match m.form {
                    MemberForm::Beam => "Hermite-cubic beam",
                    _ => "2-node",
                })
                .collect();
            k.sort_unstable();
            k.dedup();
            k
        };
        let m = self.members.len();
        Some(format!(
            "finite elements: {n} {} element{} on {m} member{}, {} mass",
            kinds.join(" and "),
            if n == 1 { "" } else { "s" },
            if m == 1 { "" } else { "s" },
            if self.mesh.lumped {
                "lumped"
            } else {
                "consistent"
            }
        ))
    }
}

impl Builder<'_> {
    /// The mesh the analyses ask for: each of `elements`, `element_length` and
    /// `mass_matrix` may be given by several analyses, but with one value.
    pub(super) fn mesh_options(&mut self) {
        let program = self.program;
        let mut seen: [Option<(String, Span)>; 3] = [None, None, None];
        for a in program.analyses.iter().filter(|a| a.sets_mesh) {
            for (i, key) in ["elements", "element_length", "mass_matrix"]
                .iter()
                .enumerate()
            {
                let Some(v) = a.option(key) else { continue };
                let (text, span) = match v {
                    crate::eval::OptionValue::Word(w) => (w.text.clone(), w.span),
                    crate::eval::OptionValue::Value(v) => match &v.value {
                        Value::Quantity(q) => (format!("{}", q.value), v.span),
                        other => (other.describe(), v.span),
                    },
                    _ => continue,
                };
                if let Some((first, _)) = &seen[i] {
                    if *first != text {
                        self.errors.push(ModelError::Member {
                            span,
                            message: format!(
                                "a second `{key}` ({text}) where another analysis gives {first}"
                            ),
                            label: "a second mesh".into(),
                            help: Some(format!(
                                "one mesh serves every analysis of a run in this version: give `{key}` once (or the same value), and run a second file for another mesh"
                            )),
                        });
                    }
                    continue;
                }
                match (*key, v) {
                    ("elements", crate::eval::OptionValue::Value(v)) => match &v.value {
                        Value::Quantity(q)
                            if q.dim == Dim::NONE
                                && q.value >= 1.0
                                && q.value.fract() == 0.0
                                && q.value <= 1e6 =>
                        {
                            self.mesh.per_member = q.value as usize;
                        }
                        _ => self.errors.push(ModelError::Member {
                            span: v.span,
                            message: "`elements` is a whole number of elements per member".into(),
                            label: "not a count from 1".into(),
                            help: Some("e.g. `elements = 20`".into()),
                        }),
                    },
                    ("element_length", crate::eval::OptionValue::Value(v)) => match &v.value {
                        Value::Quantity(q) => match q.bind(Dim::LENGTH) {
                            Ok(h) if h > 0.0 => self.mesh.element_length = Some(h),
                            _ => self.errors.push(ModelError::Member {
                                span: v.span,
                                message: "`element_length` is a positive length".into(),
                                label: "not a positive length".into(),
                                help: Some("e.g. `element_length = 5 cm`".into()),
                            }),
                        },
                        other => self.errors.push(ModelError::Member {
                            span: v.span,
                            message: "`element_length` is a positive length".into(),
                            label: format!("this is {}", other.describe()),
                            help: None,
                        }),
                    },
                    ("mass_matrix", crate::eval::OptionValue::Word(w)) => {
                        self.mesh.lumped = w.text == "lumped";
                    }
                    _ => {}
                }
                seen[i] = Some((text, span));
            }
        }
    }

    /// Before any body: where each member is cut, from every port that names a point of it.
    pub(super) fn member_cuts(&mut self) {
        let program = self.program;
        // A set, not a scan of the elements per port: a large model has many of both.
        let members: std::collections::HashSet<&str> = program
            .elements
            .iter()
            .filter(|e| e.kind.is_member())
            .map(|e| e.name.text.as_str())
            .collect();
        if members.is_empty() {
            return;
        }
        let mut ports: Vec<&PortRef> = Vec::new();
        for e in &program.elements {
            match &e.connection {
                Some(ConnectionRef::Between(a, b)) => ports.extend([a, b]),
                Some(ConnectionRef::On(p)) | Some(ConnectionRef::At(p)) => ports.push(p),
                None => {}
            }
            for (_, list) in &e.ports {
                ports.extend(list.value.iter());
            }
        }
        for a in &program.analyses {
            for (_, v) in &a.options {
                if let crate::eval::OptionValue::Port(p) = v {
                    ports.push(p);
                }
            }
        }
        // The ends of a distributed load's part of a member.
        for e in &program.elements {
            if let (Some(ConnectionRef::On(p)), Some((a, z))) = (&e.connection, &e.over) {
                if let Some(base) = p
                    .base
                    .as_ref()
                    .filter(|b| members.contains(b.text.as_str()))
                {
                    let cuts = self.cuts.entry(base.text.clone()).or_default();
                    cuts.push(a.value);
                    cuts.push(z.value);
                }
            }
        }
        for p in ports {
            let Some(base) = &p.base else { continue };
            if !members.contains(base.text.as_str()) {
                continue;
            }
            let q = match &p.access {
                PortAccessRef::At(q) | PortAccessRef::FieldAt(_, q) => q,
                _ => continue,
            };
            if let Ok(x) = q.value.bind(Dim::LENGTH) {
                self.cuts.entry(base.text.clone()).or_default().push(x);
            }
        }
    }

    /// Pass 1 for a member: its properties, its ends, its mesh (nodes and their coordinates)
    /// and its elements.
    pub(super) fn member(&mut self, e: &ElementDef) -> R<Owner> {
        let form = match e.kind {
            ElementKind::String => MemberForm::String,
            ElementKind::Rod => MemberForm::Rod,
            ElementKind::Shaft => MemberForm::Shaft,
            _ => MemberForm::Beam,
        };
        let name = e.name.text.clone();
        if let Some(v) = &e.value {
            self.errors.push(ModelError::Member {
                span: v.span,
                message: format!("a {} takes no value", form.word()),
                label: "not allowed here".into(),
                help: Some(format!(
                    "give its properties in a block: `{} {name} {{ ... }}`",
                    form.word()
                )),
            });
            return Err(());
        }
        if let Some(span) = e.connection_span {
            self.errors.push(ModelError::Member {
                span,
                message: format!("a {} takes no connection", form.word()),
                label: "not allowed here".into(),
                help: Some(format!(
                    "attach things to its points instead: `spring k between ground and {name}@0.5 m`, `mass m = 2 kg at {name}.end`"
                )),
            });
            return Err(());
        }
        let length_v = self.need(e, "length", "e.g. `length = 1 m`")?;
        let length = self.bind(length_v, Dim::LENGTH, "a member's length")?;
        self.positive(length, length_v.span, "a member's length", Dim::LENGTH)?;
        let (rigidity, inertia) = self.member_properties(e, form)?;
        let ends = self.member_ends(e, form)?;
        let uniform = match Uniform::new(
            match form {
                MemberForm::Beam => MemberKind::Bending,
                _ => MemberKind::Wave,
            },
            rigidity,
            inertia,
            length,
        ) {
            Ok(u) => u,
            Err(err) => {
                self.errors.push(ModelError::Member {
                    span: e.name.span,
                    message: format!("`{name}`: {err}"),
                    label: "here".into(),
                    help: None,
                });
                return Err(());
            }
        };
        // The cuts: both ends and every point named, each once.
        let mut cuts: Vec<f64> = vec![0.0, length];
        for &x in self.cuts.get(&name).map(|v| v.as_slice()).unwrap_or(&[]) {
            if (-SAME_POINT * length..=length * (1.0 + SAME_POINT)).contains(&x) {
                cuts.push(x.clamp(0.0, length));
            }
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup_by(|b, a| (*b - *a).abs() <= SAME_POINT * length);
        if let Some(last) = cuts.last_mut() {
            *last = length;
        }
        // Each piece its share of the elements, at least one; `element_length` splits
        // further so no element is longer.
        let mut positions: Vec<(f64, bool)> = Vec::new();
        for w in cuts.windows(2) {
            let piece = w[1] - w[0];
            let mut n = ((self.mesh.per_member as f64) * piece / length)
                .round()
                .max(1.0);
            if let Some(h) = self.mesh.element_length {
                n = n.max((piece / h * (1.0 - 1e-12)).ceil());
            }
            let n = n as usize;
            positions.push((w[0], true));
            for j in 1..n {
                positions.push((w[0] + piece * j as f64 / n as f64, false));
            }
        }
        positions.push((length, true));
        let index = self.model.members.len();
        let mut nodes = Vec::with_capacity(positions.len());
        let last = positions.len() - 1;
        let kind = form.field_kind();
        for (i, &(x, cut)) in positions.iter().enumerate() {
            let end = if i == 0 {
                Some(ends[0])
            } else if i == last {
                Some(ends[1])
            } else {
                None
            };
            let field = if end.is_some_and(End::holds_field) {
                None
            } else {
                Some(self.new_coord(point_name(&name, false, x), kind, &name, e.name.span, false))
            };
            let slope = if form != MemberForm::Beam || end.is_some_and(End::holds_slope) {
                None
            } else {
                Some(self.new_coord(
                    point_name(&name, true, x),
                    CoordKind::Rotation,
                    &name,
                    e.name.span,
                    false,
                ))
            };
            nodes.push(MemberNode {
                position: x,
                field,
                slope,
                cut,
            });
        }
        let mass_kind = if self.mesh.lumped {
            MassMatrix::Lumped
        } else {
            MassMatrix::Consistent
        };
        let mut shared: Vec<SharedMatrices> = Vec::new();
        for w in nodes.windows(2) {
            let l = w[1].position - w[0].position;
            let lin = |c: Option<CoordId>| c.map(Lin::coord).unwrap_or_default();
            let dofs = match form {
                MemberForm::Beam => vec![
                    lin(w[0].field),
                    lin(w[0].slope),
                    lin(w[1].field),
                    lin(w[1].slope),
                ],
                _ => vec![lin(w[0].field), lin(w[1].field)],
            };
            let nd = dofs.len();
            // The lengths of an evenly cut piece, a + piece j / n apart, take only a few
            // distinct values (equal to the last bit): each pair of matrices is made once
            // and shared.
            let reuse = shared.iter().find(|(l0, _, _)| l0.to_bits() == l.to_bits());
            let (stiffness, mass) = if let Some((_, k, m)) = reuse {
                (Arc::clone(k), Arc::clone(m))
            } else {
                let (k, m) = match (
                    num::fe_stiffness(&uniform, l),
                    num::fe_mass(&uniform, l, mass_kind),
                ) {
                    (Ok(k), Ok(m)) => (k, m),
                    (Err(err), _) | (_, Err(err)) => {
                        self.errors.push(ModelError::Member {
                            span: e.name.span,
                            message: format!("`{name}`: an element of it: {err}"),
                            label: "here".into(),
                            help: Some(
                                "its mesh is too fine for its length; give fewer `elements`".into(),
                            ),
                        });
                        return Err(());
                    }
                };
                let flat = |a: &num::EndMatrix| -> Arc<[f64]> {
                    (0..nd * nd).map(|ij| a.get(ij / nd, ij % nd)).collect()
                };
                let (k, m) = (flat(&k), flat(&m));
                if shared.len() == SHARED_LENGTHS {
                    shared.remove(0);
                }
                shared.push((l, Arc::clone(&k), Arc::clone(&m)));
                (k, m)
            };
            let coords: Vec<CoordId> = dofs.iter().flat_map(Self::coords_of).collect();
            self.model.edges.push(Edge {
                element: name.clone(),
                kind: form.word().into(),
                value: None,
                from: coords.iter().take(nd / 2).copied().collect(),
                to: coords.iter().skip(nd / 2).copied().collect(),
                label: format!("{} {name}", form.word()),
            });
            self.model.member_elements.push(MemberElement {
                member: index,
                start: w[0].position,
                length: l,
                uniform: Uniform {
                    length: l,
                    ..uniform
                },
                dofs,
                stiffness,
                mass,
            });
        }
        let description = format!(
            "{}, {} = {}, {} = {}, length {}, ends {}-{}",
            form.word(),
            match form {
                MemberForm::String => "tension",
                MemberForm::Rod => "EA",
                MemberForm::Shaft => "GJ",
                MemberForm::Beam => "EI",
            },
            format_quantity(Quantity::new(rigidity, rigidity_dim(form))),
            match form {
                MemberForm::Shaft => "inertia per length",
                _ => "mass per length",
            },
            format_quantity(Quantity::new(inertia, inertia_dim(form))),
            format_quantity(Quantity::new(length, Dim::LENGTH)),
            ends[0].word(),
            ends[1].word(),
        );
        self.model.members.push(Member {
            name,
            span: e.name.span,
            form,
            uniform,
            ends,
            nodes,
            description,
        });
        Ok(Owner::Member(index))
    }

    /// Stiffness from one source and inertia from one (sketch rule 13): a property given
    /// beside a `section` overrides it, with a warning; two sources are an error.
    fn member_properties(&mut self, e: &ElementDef, form: MemberForm) -> R<(f64, f64)> {
        let name = e.name.text.clone();
        let section: Option<(Section, Span)> = match e.param("section") {
            Some(v) => match &v.value {
                Value::Section(s) => Some((s.clone(), v.span)),
                other => {
                    self.errors.push(ModelError::Member {
                        span: v.span,
                        message: "`section` is a cross-section".into(),
                        label: format!("this is {}", other.describe()),
                        help: Some(
                            "`rect(b = 20 mm, h = 30 mm)`, `circle(d = 25 mm)` or `tube(d = 50 mm, d_inner = 40 mm)`".into(),
                        ),
                    });
                    return Err(());
                }
            },
            None => None,
        };
        // A geometric property: given (overriding the section's, with a warning), or the
        // section's.
        let geometric =
            |b: &mut Self, key: &str, from: Option<f64>, dim: Dim| -> R<Option<(f64, Span)>> {
                match e.param(key) {
                    Some(v) => {
                        let x = b.bind(v, dim, &format!("a member's `{key}`"))?;
                        b.positive(x, v.span, &format!("a member's `{key}`"), dim)?;
                        if section.is_some() {
                            b.warnings.push(ModelWarning::SectionOverride {
                                span: v.span,
                                name: name.clone(),
                                key: key.into(),
                            });
                        }
                        Ok(Some((x, v.span)))
                    }
                    None => Ok(from.zip(section.as_ref().map(|s| s.1))),
                }
            };
        let l2 = Dim::new(0, 2, 0, 0);
        let l4 = Dim::new(0, 4, 0, 0);
        let sec = section.as_ref().map(|s| &s.0);
        let (modulus, prop, direct, prop_value, prop_dim) = match form {
            MemberForm::String => ("", "", "tension", None, Dim::NONE),
            MemberForm::Rod => ("E", "A", "EA", sec.map(|s| s.area), l2),
            MemberForm::Shaft => ("G", "J", "GJ", sec.and_then(|s| s.polar), l4),
            MemberForm::Beam => ("E", "I", "EI", sec.map(|s| s.second_moment), l4),
        };
        let rigidity = self.one_source(
            e,
            direct,
            rigidity_dim(form),
            modulus,
            prop,
            prop_value,
            prop_dim,
            &geometric,
        )?;
        let (mass_key, mass_prop, mass_value, mass_dim) = match form {
            MemberForm::Shaft => ("inertia_per_length", "J", sec.and_then(|s| s.polar), l4),
            _ => ("mass_per_length", "A", sec.map(|s| s.area), l2),
        };
        let density = if form == MemberForm::String {
            ""
        } else {
            "density"
        };
        let inertia = self.one_source(
            e,
            mass_key,
            inertia_dim(form),
            density,
            mass_prop,
            mass_value,
            mass_dim,
            &geometric,
        )?;
        Ok((rigidity, inertia))
    }

    /// A property from its direct key (`EI`), or from a modulus times a geometric property
    /// (`E` with `I` or the section's). Exactly one of the two.
    #[allow(clippy::too_many_arguments)]
    fn one_source(
        &mut self,
        e: &ElementDef,
        direct: &str,
        direct_dim: Dim,
        modulus: &str,
        prop: &str,
        prop_from_section: Option<f64>,
        prop_dim: Dim,
        geometric: &GeometricProperty<'_, Self>,
    ) -> R<f64> {
        let name = &e.name.text;
        let word = e.kind.word();
        let given_direct = e.param(direct);
        let given_modulus = if modulus.is_empty() {
            None
        } else {
            e.param(modulus)
        };
        match (given_direct, given_modulus) {
            (Some(_), Some(m)) => {
                self.errors.push(ModelError::Member {
                    span: m.span,
                    message: format!("`{name}` gives both `{direct}` and `{modulus}`"),
                    label: "a second source".into(),
                    help: Some(format!(
                        "give `{direct}` alone, or `{modulus}` with `{prop}` (or a `section`)"
                    )),
                });
                Err(())
            }
            (Some(d), None) => {
                let x = self.bind(d, direct_dim, &format!("a {word}'s `{direct}`"))?;
                self.positive(x, d.span, &format!("a {word}'s `{direct}`"), direct_dim)?;
                Ok(x)
            }
            (None, Some(m)) => {
                let mdim = direct_dim.div(prop_dim);
                let mv = self.bind(m, mdim, &format!("a {word}'s `{modulus}`"))?;
                self.positive(mv, m.span, &format!("a {word}'s `{modulus}`"), mdim)?;
                match geometric(self, prop, prop_from_section, prop_dim)? {
                    Some((p, _)) => Ok(mv * p),
                    None => {
                        let rect = e.param("section").is_some_and(
                            |s| matches!(&s.value, Value::Section(x) if x.polar.is_none()),
                        );
                        self.errors.push(ModelError::Member {
                            span: e.name.span,
                            message: format!("`{name}` has `{modulus}` but no `{prop}`"),
                            label: format!("no `{prop}`"),
                            help: Some(if rect && prop == "J" {
                                "a rectangle's torsion constant is not its polar moment: give `J` beside the section".into()
                            } else {
                                format!("give `{prop}`, or a `section`, or `{direct}` directly")
                            }),
                        });
                        Err(())
                    }
                }
            }
            (None, None) => {
                let help = if modulus.is_empty() {
                    format!("e.g. `{direct} = 100 N`")
                } else {
                    format!("give `{direct}`, or `{modulus}` with `{prop}` or a `section`")
                };
                self.errors.push(ModelError::Missing {
                    span: e.name.span,
                    message: format!("`{word} {name}` needs `{direct}`"),
                    label: format!("no `{direct}`"),
                    help: Some(help),
                });
                Err(())
            }
        }
    }

    fn member_ends(&mut self, e: &ElementDef, form: MemberForm) -> R<[End; 2]> {
        let Some(list) = e.word_list("ends") else {
            return Ok([End::Free, End::Free]);
        };
        if list.value.len() != 2 {
            self.errors.push(ModelError::Member {
                span: list.span,
                message: format!("`ends` names {} ends; a member has two", list.value.len()),
                label: "one word per end".into(),
                help: Some("e.g. `ends = [fixed, free]`: end A (x = 0) first".into()),
            });
            return Err(());
        }
        let mut out = [End::Free, End::Free];
        for (i, w) in list.value.iter().enumerate() {
            out[i] = match w.text.as_str() {
                "fixed" | "clamped" => End::Fixed,
                "free" => End::Free,
                "pinned" | "sliding" if form != MemberForm::Beam => {
                    self.errors.push(ModelError::Member {
                        span: w.span,
                        message: format!("`{}` is an end of a beam", w.text),
                        label: format!("not an end of a {}", form.word()),
                        help: Some(format!("a {}'s ends are `fixed` or `free`", form.word())),
                    });
                    return Err(());
                }
                "pinned" => End::Pinned,
                _ => End::Sliding,
            };
        }
        Ok(out)
    }

    /// A port of member `index`: `B@d`, `B.start`, `B.end`, a beam's `B.slope@d`,
    /// `B.slope.start`, `B.slope.end`. A point that is not a node of the mesh (named only
    /// after the mesh was cut) is an error naming the nodes.
    pub(super) fn member_port(&mut self, index: usize, p: &PortRef) -> R<(Lin, PortKind)> {
        let m = &self.model.members[index];
        let name = m.name.clone();
        let length = m.uniform.length;
        let form = m.form;
        let ends_help = || {
            if form == MemberForm::Beam {
                format!("a beam's ports are `{name}@d`, `{name}.start`, `{name}.end`, `{name}.slope@d`, `{name}.slope.start` and `{name}.slope.end`")
            } else {
                format!(
                    "a {}'s ports are `{name}@d`, `{name}.start` and `{name}.end`",
                    form.word()
                )
            }
        };
        let end_of = |w: &str| match w {
            "start" => Some(0.0),
            "end" => Some(length),
            _ => None,
        };
        let no_port = |b: &mut Self, f: &crate::syntax::Ident| {
            b.errors.push(ModelError::BadPort {
                span: f.span,
                message: format!("`{name}` has no port `.{}`", f.text),
                label: "unknown port".into(),
                help: Some(ends_help()),
            });
            Err(())
        };
        let (slope, at, span) = match &p.access {
            PortAccessRef::Whole => {
                self.errors.push(ModelError::BadPort {
                    span: p.span,
                    message: format!("`{name}` is a member: name a point of it"),
                    label: "which point?".into(),
                    help: Some(ends_help()),
                });
                return Err(());
            }
            PortAccessRef::Field(f) => match end_of(&f.text) {
                Some(x) => (false, x, f.span),
                None => return no_port(self, f),
            },
            PortAccessRef::At(q) => (false, self.position(q)?, q.span),
            PortAccessRef::FieldAt(f, q) if f.text == "slope" => (true, self.position(q)?, q.span),
            PortAccessRef::SubField(f, g) if f.text == "slope" && end_of(&g.text).is_some() => {
                (true, end_of(&g.text).unwrap_or(0.0), g.span)
            }
            PortAccessRef::FieldAt(f, _) | PortAccessRef::SubField(f, _) => {
                return no_port(self, f)
            }
        };
        if slope && form != MemberForm::Beam {
            self.errors.push(ModelError::BadPort {
                span: p.span,
                message: format!("a {} has no slope", form.word()),
                label: "a beam's port".into(),
                help: Some(ends_help()),
            });
            return Err(());
        }
        if !(-SAME_POINT * length..=length * (1.0 + SAME_POINT)).contains(&at) {
            self.errors.push(ModelError::OutsideMember {
                span,
                name,
                value: format_quantity(Quantity::new(at, Dim::LENGTH)),
                length: format_quantity(Quantity::new(length, Dim::LENGTH)),
            });
            return Err(());
        }
        let m = &self.model.members[index];
        let Some(node) = m
            .nodes
            .iter()
            .find(|n| (n.position - at).abs() <= SAME_POINT * length)
        else {
            let nodes: Vec<String> = m
                .nodes
                .iter()
                .map(|n| format_quantity(Quantity::new(n.position, Dim::LENGTH)))
                .collect();
            self.errors.push(ModelError::BadPort {
                span,
                message: format!("`{}` is not a node of `{name}`", p.text()),
                label: "between nodes".into(),
                help: Some(format!("its nodes are at {}", nodes.join(", "))),
            });
            return Err(());
        };
        let (coord, kind) = if slope {
            (node.slope, PortKind::Rotation)
        } else {
            (node.field, PortKind::of(form.field_kind()))
        };
        match coord {
            Some(c) => Ok((Lin::coord(c), kind)),
            None => {
                self.warnings.push(ModelWarning::FixedEnd {
                    span: p.span,
                    port: p.text(),
                });
                Ok((Lin::default(), kind))
            }
        }
    }
}

pub(super) fn rigidity_dim(form: MemberForm) -> Dim {
    match form {
        MemberForm::String | MemberForm::Rod => Dim::FORCE,
        // EI in N*m^2; GJ in N*m^2 (a torque per unit twist per length, times length).
        MemberForm::Shaft | MemberForm::Beam => Dim::new(1, 3, -2, 0),
    }
}

pub(super) fn inertia_dim(form: MemberForm) -> Dim {
    match form {
        MemberForm::Shaft => Dim::new(1, 1, 0, 0),
        _ => Dim::new(1, -1, 0, 0),
    }
}
