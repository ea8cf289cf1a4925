//! Built-in hardware functions: the first weeks of a vibration course turn
//! shafts, coils, beams and disks into springs and masses. Each function
//! takes named (or positional) arguments with units and returns a
//! [`Quantity`] with units, so its result can stand wherever an element
//! value can: `spring s = shaft(G = 80 GPa, d = 40 mm, length = 1.2 m)`.
//!
//! The evaluator calls [`lookup`] then [`call`]; `series` and `parallel`
//! are also reachable through [`call`] (which forwards to [`combine`]),
//! because their arguments may be linear or torsional stiffnesses and so
//! have no single parameter dimension.
//!
//! Sources named in comments:
//! - Rao, *Mechanical Vibrations* (springs in series/parallel, gear
//!   reflection, equivalent masses by the energy method);
//! - Kelly, *Schaum's Outline of Mechanical Vibrations* (the "SP" checks);
//! - Shigley, *Mechanical Engineering Design*, ch. 10 (helical spring rate);
//! - Gere & Timoshenko, *Mechanics of Materials* and Roark, *Formulas for
//!   Stress and Strain* (axial, torsion and beam deflection formulas);
//! - Meriam & Kraige, *Engineering Mechanics: Dynamics*, appendix of mass
//!   moments of inertia (rigid-body inertias, parallel-axis theorem).

use std::f64::consts::PI;

use crate::suggest::closest;
use crate::units::{Dim, Quantity};

/// Pa = N/m^2.
const MODULUS: Dim = Dim::new(1, -1, -2, 0);
const AREA: Dim = Dim::new(0, 2, 0, 0);
/// Second moment of area, m^4.
const SECOND_MOMENT: Dim = Dim::new(0, 4, 0, 0);
/// N/m.
const STIFFNESS: Dim = Dim::new(1, 0, -2, 0);
/// N*m/rad.
const TORSIONAL: Dim = Dim::new(1, 2, -2, -1);
/// kg*m^2.
const INERTIA: Dim = Dim::new(1, 2, 0, 0);

/// One argument as the evaluator hands it over: its name if given
/// (`G = 80 GPa`) and its value. Its position is its index in the slice
/// passed to [`call`]; errors report that index in [`LibError::arg`].
#[derive(Debug, Clone, PartialEq)]
pub struct LibArg {
    pub name: Option<String>,
    pub value: Quantity,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    pub name: &'static str,
    pub dim: Dim,
    pub required: bool,
    pub doc: &'static str,
}

#[derive(Debug)]
pub struct LibFn {
    pub name: &'static str,
    pub params: &'static [Param],
    pub result: Dim,
    /// One line: what it returns, the formula, its source.
    pub doc: &'static str,
    /// Computes from the bound SI values of the params, in `params` order
    /// (None = optional not given).
    pub eval: fn(&[Option<f64>]) -> Result<f64, String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct LibError {
    pub message: String,
    pub help: Option<String>,
    /// Index into the args of the offending one, if any.
    pub arg: Option<usize>,
}

impl LibError {
    fn new(message: String, help: Option<String>, arg: Option<usize>) -> LibError {
        LibError { message, help, arg }
    }
}

impl std::fmt::Display for LibError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)?;
        if let Some(h) = &self.help {
            write!(f, " (help: {h})")?;
        }
        Ok(())
    }
}

impl std::error::Error for LibError {}

/// How `series` / `parallel` combine their values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Combine {
    /// 1 / sum(1 / k_i)
    Series,
    /// sum(k_i)
    Parallel,
}

/// Boundary conditions of a massless uniform beam (axis z from 0 to L).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BeamSupport {
    /// Clamped at z = 0, free at z = L.
    Cantilever,
    /// Pinned at z = 0 and z = L.
    SimplySupported,
    /// Clamped at both ends.
    FixedFixed,
    /// Clamped at z = 0, pinned at z = L (propped cantilever).
    FixedPinned,
}

const fn req(name: &'static str, dim: Dim, doc: &'static str) -> Param {
    Param {
        name,
        dim,
        required: true,
        doc,
    }
}

const fn opt(name: &'static str, dim: Dim, doc: &'static str) -> Param {
    Param {
        name,
        dim,
        required: false,
        doc,
    }
}

const BEAM_PARAMS_CANTILEVER: &[Param] = &[
    req("E", MODULUS, "Young's modulus"),
    req("I", SECOND_MOMENT, "second moment of area of the section"),
    req("length", Dim::LENGTH, "beam length L"),
    opt(
        "at",
        Dim::LENGTH,
        "load point a from the clamp, 0 < a <= L (default: the tip)",
    ),
];

const BEAM_PARAMS_MIDSPAN: &[Param] = &[
    req("E", MODULUS, "Young's modulus"),
    req("I", SECOND_MOMENT, "second moment of area of the section"),
    req("length", Dim::LENGTH, "beam length L"),
    opt(
        "at",
        Dim::LENGTH,
        "load point a from the left end, 0 < a < L (default: midspan)",
    ),
];

const COMBINE_PARAMS: &[Param] = &[
    req("k1", Dim::NONE, "first value"),
    opt("k2", Dim::NONE, "second value (at least two are needed)"),
    opt("k3", Dim::NONE, "third value"),
    opt("k4", Dim::NONE, "fourth value"),
    opt("k5", Dim::NONE, "fifth value"),
    opt("k6", Dim::NONE, "sixth value"),
];

static FUNCTIONS: &[LibFn] = &[
    // ---- springs ----
    LibFn {
        name: "coil_spring",
        params: &[
            req("G", MODULUS, "shear modulus of the wire"),
            req("d", Dim::LENGTH, "wire diameter"),
            req("D", Dim::LENGTH, "mean coil diameter"),
            req("n", Dim::NONE, "number of active coils"),
        ],
        result: STIFFNESS,
        doc: "Helical coil spring: k = G d^4 / (8 n D^3) (Shigley ch. 10; Rao ch. 1)",
        eval: eval_coil_spring,
    },
    LibFn {
        name: "rod",
        params: &[
            req("E", MODULUS, "Young's modulus"),
            opt("A", AREA, "cross-section area"),
            opt("d", Dim::LENGTH, "solid round diameter"),
            req("length", Dim::LENGTH, "rod length L"),
        ],
        result: STIFFNESS,
        doc: "Axial rod: k = E A / L, A = pi d^2 / 4 when d is given (Gere & Timoshenko, axial deformation)",
        eval: eval_rod,
    },
    LibFn {
        name: "shaft",
        params: &[
            req("G", MODULUS, "shear modulus"),
            req("d", Dim::LENGTH, "outer diameter"),
            req("length", Dim::LENGTH, "shaft length L"),
            opt("d_inner", Dim::LENGTH, "bore of a hollow shaft (default 0: solid)"),
        ],
        result: TORSIONAL,
        doc: "Torsional shaft: k_t = G J / L, J = pi (d^4 - d_inner^4) / 32 (Gere & Timoshenko, torsion)",
        eval: eval_shaft,
    },
    LibFn {
        name: "cantilever_spring",
        params: BEAM_PARAMS_CANTILEVER,
        result: STIFFNESS,
        doc: "Cantilever, load at a from the clamp: k = 3 E I / a^3 (Roark, cantilever with point load)",
        eval: eval_cantilever_spring,
    },
    LibFn {
        name: "simply_supported_spring",
        params: BEAM_PARAMS_MIDSPAN,
        result: STIFFNESS,
        doc: "Simply supported beam, load at a: k = 3 E I L / (a^2 b^2), b = L - a (Roark, simple supports)",
        eval: eval_simply_supported_spring,
    },
    LibFn {
        name: "fixed_fixed_spring",
        params: BEAM_PARAMS_MIDSPAN,
        result: STIFFNESS,
        doc: "Fixed-fixed beam, load at a: k = 3 E I L^3 / (a^3 b^3), b = L - a (Roark, both ends fixed)",
        eval: eval_fixed_fixed_spring,
    },
    LibFn {
        name: "fixed_pinned_spring",
        params: BEAM_PARAMS_MIDSPAN,
        result: STIFFNESS,
        doc: "Fixed-pinned beam, load at a: 1/k = a^3/(3EI) - R a^2 (3L - a)/(6EI), R = a^2 (3L - a)/(2L^3) (cantilever plus redundant reaction; Roark)",
        eval: eval_fixed_pinned_spring,
    },
    // ---- combinations (handled by `combine`) ----
    LibFn {
        name: "series",
        params: COMBINE_PARAMS,
        result: Dim::NONE,
        doc: "Springs (or dampers) in series: 1 / (1/k1 + 1/k2 + ...), in the unit of k1 (Rao ch. 1)",
        eval: eval_series,
    },
    LibFn {
        name: "parallel",
        params: COMBINE_PARAMS,
        result: Dim::NONE,
        doc: "Springs (or dampers) in parallel: k1 + k2 + ..., in the unit of k1 (Rao ch. 1)",
        eval: eval_parallel,
    },
    // ---- inertias about the centre of mass ----
    LibFn {
        name: "slender_bar",
        params: &[
            req("mass", Dim::MASS, "mass m"),
            req("length", Dim::LENGTH, "bar length L"),
        ],
        result: INERTIA,
        doc: "Slender bar about a perpendicular axis through its centre: m L^2 / 12 (Meriam & Kraige)",
        eval: eval_slender_bar,
    },
    LibFn {
        name: "disk_inertia",
        params: &[
            req("mass", Dim::MASS, "mass m"),
            req("radius", Dim::LENGTH, "radius r"),
        ],
        result: INERTIA,
        doc: "Uniform disk about its axis: m r^2 / 2 (Meriam & Kraige)",
        eval: eval_disk,
    },
    LibFn {
        name: "ring",
        params: &[
            req("mass", Dim::MASS, "mass m"),
            req("radius", Dim::LENGTH, "radius r"),
        ],
        result: INERTIA,
        doc: "Thin ring about its axis: m r^2 (Meriam & Kraige)",
        eval: eval_ring,
    },
    LibFn {
        name: "sphere",
        params: &[
            req("mass", Dim::MASS, "mass m"),
            req("radius", Dim::LENGTH, "radius r"),
        ],
        result: INERTIA,
        doc: "Solid sphere about a diameter: 2 m r^2 / 5 (Meriam & Kraige)",
        eval: eval_sphere,
    },
    LibFn {
        name: "rectangular_plate",
        params: &[
            req("mass", Dim::MASS, "mass m"),
            req("a", Dim::LENGTH, "side a"),
            req("b", Dim::LENGTH, "side b"),
        ],
        result: INERTIA,
        doc: "Thin rectangular plate about the axis normal to it through its centre: m (a^2 + b^2) / 12 (Meriam & Kraige)",
        eval: eval_rectangular_plate,
    },
    LibFn {
        name: "cylinder_diameter_axis",
        params: &[
            req("mass", Dim::MASS, "mass m"),
            req("radius", Dim::LENGTH, "radius r"),
            req("length", Dim::LENGTH, "length h"),
        ],
        result: INERTIA,
        doc: "Solid cylinder about a diameter through its centre: m (3 r^2 + h^2) / 12 (Meriam & Kraige)",
        eval: eval_cylinder_diameter_axis,
    },
    LibFn {
        name: "parallel_axis",
        params: &[
            req("inertia", INERTIA, "inertia about the centre of mass"),
            req("mass", Dim::MASS, "mass m"),
            req("distance", Dim::LENGTH, "distance d between the axes"),
        ],
        result: INERTIA,
        doc: "Parallel-axis theorem: I + m d^2 (Huygens-Steiner; Meriam & Kraige)",
        eval: eval_parallel_axis,
    },
    // ---- distributed mass lumped by the energy rule ----
    LibFn {
        name: "spring_effective_mass",
        params: &[req("mass", Dim::MASS, "mass of the spring")],
        result: Dim::MASS,
        doc: "Mass of a coil spring lumped at its moving end: m / 3 (Rayleigh energy method, linear shape; Rao ch. 2)",
        eval: eval_spring_effective_mass,
    },
    LibFn {
        name: "cantilever_effective_mass",
        params: &[req("mass", Dim::MASS, "mass of the beam")],
        result: Dim::MASS,
        doc: "Cantilever mass lumped at the tip: 33 m / 140 (Rayleigh energy method, static tip-load shape; Rao ch. 2)",
        eval: eval_cantilever_effective_mass,
    },
    LibFn {
        name: "simply_supported_effective_mass",
        params: &[req("mass", Dim::MASS, "mass of the beam")],
        result: Dim::MASS,
        doc: "Simply supported beam mass lumped at midspan: 17 m / 35 (Rayleigh energy method, static midspan-load shape; Rao ch. 2)",
        eval: eval_simply_supported_effective_mass,
    },
    LibFn {
        name: "fixed_fixed_effective_mass",
        params: &[req("mass", Dim::MASS, "mass of the beam")],
        result: Dim::MASS,
        doc: "Fixed-fixed beam mass lumped at midspan: 13 m / 35 (Rayleigh energy method, static midspan-load shape; Rao ch. 2)",
        eval: eval_fixed_fixed_effective_mass,
    },
    LibFn {
        name: "shaft_effective_inertia",
        params: &[req("inertia", INERTIA, "polar mass moment of the shaft")],
        result: INERTIA,
        doc: "Shaft inertia lumped at its twisting end: J / 3 (Rayleigh energy method, linear twist; Rao ch. 2)",
        eval: eval_shaft_effective_inertia,
    },
    // ---- gear reflection ----
    LibFn {
        name: "reflected_inertia",
        params: &[
            req("inertia", INERTIA, "inertia on the other shaft"),
            req("ratio", Dim::NONE, "speed ratio w_other / w_reference"),
        ],
        result: INERTIA,
        doc: "Inertia reflected to the reference shaft: J n^2, n = w_other / w_reference (equal kinetic energy; Rao ch. 1)",
        eval: eval_reflected,
    },
    LibFn {
        name: "reflected_stiffness",
        params: &[
            req("stiffness", TORSIONAL, "torsional stiffness on the other shaft"),
            req("ratio", Dim::NONE, "speed ratio w_other / w_reference"),
        ],
        result: TORSIONAL,
        doc: "Torsional stiffness reflected to the reference shaft: k n^2, n = w_other / w_reference (equal strain energy; Rao ch. 1)",
        eval: eval_reflected,
    },
];

/// Parameters that are alternatives and share one positional slot: exactly
/// one must be given, and a positional argument goes to the one whose
/// dimension it has (`rod(E, 1 cm^2, L)` or `rod(E, 10 mm, L)`).
const EXCLUSIVE: &[(&str, &[&str])] = &[("rod", &["A", "d"])];

/// Common names people type for a parameter, for the did-you-mean help when
/// spelling distance alone finds nothing.
const ALIASES: &[(&str, &str)] = &[
    ("L", "length"),
    ("l", "length"),
    ("len", "length"),
    ("h", "length"),
    ("r", "radius"),
    ("R", "radius"),
    ("m", "mass"),
    ("M", "mass"),
    ("J", "inertia"),
    ("I", "inertia"),
    ("k", "stiffness"),
    ("N", "n"),
    ("n", "ratio"),
    ("di", "d_inner"),
    ("d_i", "d_inner"),
    ("a", "at"),
    ("x", "at"),
    ("z", "at"),
    ("D", "d"),
    ("area", "A"),
];

pub fn lookup(name: &str) -> Option<&'static LibFn> {
    FUNCTIONS.iter().find(|f| f.name == name)
}

pub fn names() -> Vec<&'static str> {
    FUNCTIONS.iter().map(|f| f.name).collect()
}

/// `Some` for the two functions that [`call`] forwards to [`combine`].
pub fn combine_kind(f: &LibFn) -> Option<Combine> {
    match f.name {
        "series" => Some(Combine::Series),
        "parallel" => Some(Combine::Parallel),
        _ => None,
    }
}

/// What values a parameter may take beyond its dimension.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Sign {
    Positive,
    NonNegative,
    NonZero,
}

fn sign_rule(f: &LibFn, p: &Param) -> Sign {
    match (f.name, p.name) {
        // A zero bore is a solid shaft.
        ("shaft", "d_inner") => Sign::NonNegative,
        // A point mass has no inertia of its own; the axes may coincide.
        ("parallel_axis", "inertia") | ("parallel_axis", "distance") => Sign::NonNegative,
        // A negative ratio only says the shaft turns the other way; n^2 drops it.
        (_, "ratio") => Sign::NonZero,
        _ => Sign::Positive,
    }
}

fn unit_of(dim: Dim) -> String {
    // `Dim`'s Display writes "1" for a pure number.
    dim.to_string()
}

/// The unit as a message says it: `kg`, or "a pure number".
fn unit_words(dim: Dim) -> String {
    if dim.is_none() {
        "a pure number".to_string()
    } else {
        dim.to_string()
    }
}

/// An SI value with its unit, for messages: `-0.04 m`, `0`.
fn value_words(v: f64, dim: Dim) -> String {
    if dim.is_none() {
        format!("{v}")
    } else {
        format!("{v} {dim}")
    }
}

/// A short call template for help messages: `shaft(G = ..., d = ..., length = ...)`.
fn usage(f: &LibFn) -> String {
    let one = |p: &Param| {
        if p.dim.is_none() {
            format!("{} = ...", p.name)
        } else {
            format!("{} = ... {}", p.name, unit_of(p.dim))
        }
    };
    let mut parts: Vec<String> = Vec::new();
    for slot in positional_slots(f) {
        let members: Vec<&Param> = slot.iter().map(|&pi| &f.params[pi]).collect();
        match members.as_slice() {
            [p] if p.required => parts.push(one(p)),
            [_] => {}
            several => parts.push(
                several
                    .iter()
                    .map(|p| one(p))
                    .collect::<Vec<_>>()
                    .join(" or "),
            ),
        }
    }
    format!("{}({})", f.name, parts.join(", "))
}

fn group_of(f: &LibFn, param: &str) -> Option<&'static [&'static str]> {
    EXCLUSIVE
        .iter()
        .find(|(fname, members)| *fname == f.name && members.contains(&param))
        .map(|(_, members)| *members)
}

/// Positional slots in order: one per parameter, except that the members of
/// an exclusive group share the slot of the first of them.
fn positional_slots(f: &LibFn) -> Vec<Vec<usize>> {
    let mut slots: Vec<Vec<usize>> = Vec::new();
    for (i, p) in f.params.iter().enumerate() {
        match group_of(f, p.name) {
            Some(members) if members.first() != Some(&p.name) => {
                if let Some(slot) = slots
                    .iter_mut()
                    .find(|s| s.iter().any(|&j| members.contains(&f.params[j].name)))
                {
                    slot.push(i);
                } else {
                    slots.push(vec![i]);
                }
            }
            _ => slots.push(vec![i]),
        }
    }
    slots
}

fn unknown_name(f: &LibFn, name: &str, arg: usize) -> LibError {
    let names: Vec<&str> = f.params.iter().map(|p| p.name).collect();
    // A known alias (`L` for `length`) beats spelling distance, which would
    // pair one-letter names arbitrarily (`L` is one edit from `G` and `d`).
    let suggestion = ALIASES
        .iter()
        .find(|(alias, target)| *alias == name && names.contains(target))
        .map(|(_, target)| *target)
        .or_else(|| closest(name, &names));
    let radius_for_diameter =
        (name == "r" || name == "radius") && names.contains(&"d") && !names.contains(&"radius");
    let help = match suggestion {
        _ if radius_for_diameter => format!("`{}` takes the diameter: d = 2 r", f.name),
        Some(s) => format!(
            "did you mean `{s}`? `{}` takes {}",
            f.name,
            names.join(", ")
        ),
        None => format!("`{}` takes {}", f.name, names.join(", ")),
    };
    LibError::new(
        format!("`{}` has no parameter `{name}`", f.name),
        Some(help),
        Some(arg),
    )
}

/// Matches arguments to parameters; returns, per parameter, the index of the
/// argument that fills it.
fn match_args(f: &LibFn, args: &[LibArg]) -> Result<Vec<Option<usize>>, LibError> {
    let slots = positional_slots(f);
    let mut source: Vec<Option<usize>> = vec![None; f.params.len()];
    let mut first_named: Option<usize> = None;
    let mut next_slot = 0usize;
    for (ai, arg) in args.iter().enumerate() {
        let pi = match &arg.name {
            Some(name) => {
                first_named.get_or_insert(ai);
                let Some(pi) = f.params.iter().position(|p| p.name == name) else {
                    return Err(unknown_name(f, name, ai));
                };
                if source[pi].is_some() {
                    return Err(LibError::new(
                        format!("`{name}` is given twice in `{}`", f.name),
                        Some("give each parameter once".to_string()),
                        Some(ai),
                    ));
                }
                pi
            }
            None => {
                if first_named.is_some() {
                    // Suggest the first parameter still unfilled.
                    let hint = (0..f.params.len())
                        .find(|&pi| source[pi].is_none())
                        .map(|pi| format!("name it, e.g. `{} = ...`", f.params[pi].name))
                        .unwrap_or_else(|| "name it or move it before the named ones".to_string());
                    return Err(LibError::new(
                        format!(
                            "a positional argument cannot follow a named one in `{}`",
                            f.name
                        ),
                        Some(hint),
                        Some(ai),
                    ));
                }
                let Some(slot) = slots.get(next_slot) else {
                    return Err(LibError::new(
                        format!(
                            "`{}` takes at most {} arguments, got {}",
                            f.name,
                            slots.len(),
                            args.len()
                        ),
                        Some(usage(f)),
                        Some(ai),
                    ));
                };
                next_slot += 1;
                match slot.as_slice() {
                    [only] => *only,
                    several => {
                        let fits = several
                            .iter()
                            .copied()
                            .find(|&pi| arg.value.bind(f.params[pi].dim).is_ok());
                        match fits {
                            Some(pi) => pi,
                            None => {
                                let wanted: Vec<String> = several
                                    .iter()
                                    .map(|&pi| {
                                        let p = &f.params[pi];
                                        format!("`{}` ({}, {})", p.name, p.doc, unit_of(p.dim))
                                    })
                                    .collect();
                                return Err(LibError::new(
                                    format!(
                                        "`{}` expects {} here, but got {}",
                                        f.name,
                                        wanted.join(" or "),
                                        unit_words(arg.value.dim)
                                    ),
                                    None,
                                    Some(ai),
                                ));
                            }
                        }
                    }
                }
            }
        };
        let pname = f.params[pi].name;
        if let Some(members) = group_of(f, pname) {
            let other = f
                .params
                .iter()
                .enumerate()
                .find(|(j, q)| *j != pi && members.contains(&q.name) && source[*j].is_some());
            if let Some((_, q)) = other {
                return Err(LibError::new(
                    format!(
                        "`{}` takes {}, not both `{}` and `{pname}`",
                        f.name,
                        members.join(" or "),
                        q.name
                    ),
                    Some(format!("remove one of `{}` and `{pname}`", q.name)),
                    Some(ai),
                ));
            }
        }
        source[pi] = Some(ai);
    }

    Ok(source)
}

/// Required parameters, and one member of each exclusive group, must be given.
fn check_complete(f: &LibFn, source: &[Option<usize>]) -> Result<(), LibError> {
    // `series`/`parallel` count their values in `combine`, which says so better.
    let counted_later = combine_kind(f).is_some();
    for (pi, p) in f.params.iter().enumerate() {
        if p.required && source[pi].is_none() && !counted_later {
            return Err(LibError::new(
                format!(
                    "`{}` needs `{}` ({}, {})",
                    f.name,
                    p.name,
                    p.doc,
                    unit_words(p.dim)
                ),
                Some(usage(f)),
                None,
            ));
        }
    }
    for (fname, members) in EXCLUSIVE {
        if *fname != f.name {
            continue;
        }
        let any = f
            .params
            .iter()
            .enumerate()
            .any(|(j, q)| members.contains(&q.name) && source[j].is_some());
        if !any {
            let listed: Vec<String> = members
                .iter()
                .filter_map(|m| f.params.iter().find(|q| q.name == *m))
                .map(|q| format!("`{}` ({}, {})", q.name, q.doc, unit_of(q.dim)))
                .collect();
            return Err(LibError::new(
                format!("`{}` needs one of {}", f.name, listed.join(" or ")),
                None,
                None,
            ));
        }
    }
    Ok(())
}
/// Checks between parameters that one dimension check cannot express.
/// Returns the parameter index at fault and the message.
fn check_relations(f: &LibFn, v: &[Option<f64>]) -> Result<(), (usize, String)> {
    let at = |i: usize| v.get(i).copied().flatten();
    match f.name {
        "coil_spring" => {
            if let (Some(d), Some(dd)) = (at(1), at(2)) {
                if d >= dd {
                    return Err((
                        1,
                        "the wire diameter `d` must be smaller than the mean coil diameter `D`"
                            .to_string(),
                    ));
                }
            }
        }
        "shaft" => {
            if let (Some(d), Some(di)) = (at(1), at(3)) {
                if di >= d {
                    return Err((
                        3,
                        "the bore `d_inner` must be smaller than the outer diameter `d`"
                            .to_string(),
                    ));
                }
            }
        }
        "cantilever_spring" => {
            if let (Some(l), Some(a)) = (at(2), at(3)) {
                if a > l {
                    return Err((
                        3,
                        "`at` must lie on the beam: 0 < at <= length (the clamp is at 0)"
                            .to_string(),
                    ));
                }
            }
        }
        "simply_supported_spring" | "fixed_fixed_spring" | "fixed_pinned_spring" => {
            if let (Some(l), Some(a)) = (at(2), at(3)) {
                if a >= l {
                    return Err((
                        3,
                        "`at` must lie between the supports: 0 < at < length".to_string(),
                    ));
                }
            }
        }
        _ => {}
    }
    Ok(())
}

/// Match args to params, bind each to its dimension, check signs and
/// relations, evaluate, and return the result with the function's unit.
/// `series` and `parallel` are forwarded to [`combine`].
pub fn call(f: &LibFn, args: &[LibArg]) -> Result<Quantity, LibError> {
    let source = match_args(f, args)?;

    if let Some(kind) = combine_kind(f) {
        let given: Vec<usize> = source.iter().flatten().copied().collect();
        let values: Vec<Quantity> = given.iter().map(|&ai| args[ai].value).collect();
        return combine(kind, &values).map_err(|mut e| {
            e.arg = e.arg.and_then(|vi| given.get(vi).copied());
            e
        });
    }

    let mut bound: Vec<Option<f64>> = vec![None; f.params.len()];
    for (pi, p) in f.params.iter().enumerate() {
        let Some(ai) = source[pi] else { continue };
        let q = args[ai].value;
        let v = q.bind(p.dim).map_err(|_| {
            let help = if q.dim.is_none() && !p.dim.is_none() {
                Some(format!(
                    "add a unit of {} (or a prefixed one): `{} = {} ...`",
                    unit_of(p.dim),
                    p.name,
                    q.value
                ))
            } else {
                None
            };
            LibError::new(
                format!(
                    "`{}` of `{}` ({}) expects {}, but got {}",
                    p.name,
                    f.name,
                    p.doc,
                    unit_words(p.dim),
                    unit_words(q.dim)
                ),
                help,
                Some(ai),
            )
        })?;
        let ok = v.is_finite()
            && match sign_rule(f, p) {
                Sign::Positive => v > 0.0,
                Sign::NonNegative => v >= 0.0,
                Sign::NonZero => v != 0.0,
            };
        if !ok {
            let rule = match sign_rule(f, p) {
                Sign::Positive => "greater than zero",
                Sign::NonNegative => "zero or more",
                Sign::NonZero => "nonzero",
            };
            return Err(LibError::new(
                format!(
                    "`{}` of `{}` ({}) must be finite and {rule}, got {}",
                    p.name,
                    f.name,
                    p.doc,
                    value_words(v, p.dim)
                ),
                None,
                Some(ai),
            ));
        }
        bound[pi] = Some(v);
    }

    check_complete(f, &source)?;
    check_relations(f, &bound)
        .map_err(|(pi, msg)| LibError::new(format!("`{}`: {msg}", f.name), None, source[pi]))?;

    let value =
        (f.eval)(&bound).map_err(|msg| LibError::new(format!("{}: {msg}", f.name), None, None))?;
    if !value.is_finite() {
        return Err(LibError::new(
            format!("`{}` gives a value that is not finite", f.name),
            Some("check the arguments' magnitudes".to_string()),
            None,
        ));
    }
    Ok(Quantity::new(value, f.result))
}

/// Springs (or dampers) in series, 1/sum(1/k_i), or in parallel, sum k_i
/// (Rao ch. 1). All values must share the first one's dimension (N*m and
/// N*m/rad count as one, since radians are dimensionless); the result has
/// that dimension. Errors carry the index into `values`.
pub fn combine(kind: Combine, values: &[Quantity]) -> Result<Quantity, LibError> {
    let name = match kind {
        Combine::Series => "series",
        Combine::Parallel => "parallel",
    };
    let Some(first) = values.first() else {
        return Err(LibError::new(
            format!("`{name}` needs at least two values"),
            Some(format!("`{name}(k1, k2, ...)`")),
            None,
        ));
    };
    if values.len() < 2 {
        return Err(LibError::new(
            format!("`{name}` needs at least two values, got one"),
            Some("a single spring needs no combination: use it directly".to_string()),
            Some(0),
        ));
    }
    let dim = first.dim;
    let mut si = Vec::with_capacity(values.len());
    for (i, q) in values.iter().enumerate() {
        let v = q.bind(dim).map_err(|_| {
            LibError::new(
                format!(
                    "`{name}` combines values of one kind: value {} is {} but the first is {}",
                    i + 1,
                    unit_words(q.dim),
                    unit_words(dim)
                ),
                Some(
                    "give all values in one kind of unit, e.g. all N/m or all N*m/rad".to_string(),
                ),
                Some(i),
            )
        })?;
        if !(v.is_finite() && v > 0.0) {
            return Err(LibError::new(
                format!(
                    "value {} of `{name}` must be finite and greater than zero, got {}",
                    i + 1,
                    value_words(v, dim)
                ),
                None,
                Some(i),
            ));
        }
        si.push(v);
    }
    let value = match kind {
        Combine::Series => series_of(&si),
        Combine::Parallel => si.iter().sum(),
    };
    Ok(Quantity::new(value, dim))
}

// Series springs carry one force and add deflections (Rao ch. 1).
fn series_of(k: &[f64]) -> f64 {
    1.0 / k.iter().map(|k| 1.0 / k).sum::<f64>()
}

// ---------------------------------------------------------------------------
// Beam deflection influence coefficients.

/// Deflection at `at` per unit load at `load_at`, m/N, of a massless uniform
/// beam of length `l` with modulus `e` and second moment `i` (SI floats).
/// Positions are measured from z = 0 (the clamp, for the cantilever and the
/// fixed-pinned beam) and must lie in [0, l]; outside that, or for a
/// non-positive `e`, `i` or `l`, the result is NaN.
///
/// Formulas (Roark, *Formulas for Stress and Strain*, beam tables; Gere &
/// Timoshenko, appendix of beam deflections), with a = load_at, b = l - a:
/// - simply supported: y(z) = b z (L^2 - b^2 - z^2) / (6 E I L), z <= a,
///   mirrored for z > a;
/// - cantilever: y(z) = z^2 (3a - z) / (6 E I) for z <= a,
///   a^2 (3z - a) / (6 E I) for z >= a;
/// - fixed-fixed: y(z) = b^2 z^2 (3aL - 3az - bz) / (6 E I L^3), z <= a,
///   mirrored for z > a;
/// - fixed-pinned: the cantilever minus the redundant prop reaction
///   R = y_c(L; a) / y_c(L; L) = a^2 (3L - a) / (2 L^3) acting at L.
pub fn beam_flexibility(
    support: BeamSupport,
    e: f64,
    i: f64,
    l: f64,
    load_at: f64,
    at: f64,
) -> f64 {
    let valid =
        e > 0.0 && i > 0.0 && l > 0.0 && (0.0..=l).contains(&load_at) && (0.0..=l).contains(&at);
    if !valid {
        return f64::NAN;
    }
    let ei = e * i;
    match support {
        BeamSupport::Cantilever => cantilever_flex(ei, load_at, at),
        BeamSupport::SimplySupported => {
            // Mirror so the point lies on the unloaded-side segment z <= a.
            let (a, z) = if at <= load_at {
                (load_at, at)
            } else {
                (l - load_at, l - at)
            };
            let b = l - a;
            b * z * (l * l - b * b - z * z) / (6.0 * ei * l)
        }
        BeamSupport::FixedFixed => {
            let (a, z) = if at <= load_at {
                (load_at, at)
            } else {
                (l - load_at, l - at)
            };
            let b = l - a;
            b * b * z * z * (3.0 * a * l - 3.0 * a * z - b * z) / (6.0 * ei * l.powi(3))
        }
        BeamSupport::FixedPinned => {
            // Superposition: cantilever under the unit load, less the prop
            // reaction R (which makes the deflection at L vanish) times the
            // cantilever's response to a unit load at L.
            let r = reaction_fixed_pinned(l, load_at);
            cantilever_flex(ei, load_at, at) - r * cantilever_flex(ei, l, at)
        }
    }
}

/// Cantilever clamped at 0: deflection at z per unit load at a (Roark).
fn cantilever_flex(ei: f64, a: f64, z: f64) -> f64 {
    if z <= a {
        z * z * (3.0 * a - z) / (6.0 * ei)
    } else {
        a * a * (3.0 * z - a) / (6.0 * ei)
    }
}

/// Prop reaction at L of a fixed-pinned beam for a unit load at a:
/// R = a^2 (3L - a) / (2 L^3), from y_c(L; a) = R L^3 / (3 E I).
fn reaction_fixed_pinned(l: f64, a: f64) -> f64 {
    a * a * (3.0 * l - a) / (2.0 * l.powi(3))
}

// ---------------------------------------------------------------------------
// Evaluators. `call` guarantees required values are present and positive;
// these still return Err rather than panic if called otherwise.

fn get(v: &[Option<f64>], i: usize, name: &str) -> Result<f64, String> {
    v.get(i)
        .copied()
        .flatten()
        .ok_or_else(|| format!("missing `{name}`"))
}

// Shigley ch. 10: spring rate of a helical compression spring, k = d^4 G / (8 D^3 N).
fn eval_coil_spring(v: &[Option<f64>]) -> Result<f64, String> {
    let g = get(v, 0, "G")?;
    let d = get(v, 1, "d")?;
    let dd = get(v, 2, "D")?;
    let n = get(v, 3, "n")?;
    Ok(g * d.powi(4) / (8.0 * n * dd.powi(3)))
}

// Gere & Timoshenko, axial deformation delta = P L / (E A), so k = E A / L.
fn eval_rod(v: &[Option<f64>]) -> Result<f64, String> {
    let e = get(v, 0, "E")?;
    let l = get(v, 3, "length")?;
    let area = match (v.get(1).copied().flatten(), v.get(2).copied().flatten()) {
        (Some(a), None) => a,
        (None, Some(d)) => PI * d * d / 4.0,
        _ => return Err("give exactly one of `A` and `d`".to_string()),
    };
    Ok(e * area / l)
}

// Gere & Timoshenko, torsion of circular shafts: phi = T L / (G J), J = pi (d^4 - d_i^4) / 32.
fn eval_shaft(v: &[Option<f64>]) -> Result<f64, String> {
    let g = get(v, 0, "G")?;
    let d = get(v, 1, "d")?;
    let l = get(v, 2, "length")?;
    let di = v.get(3).copied().flatten().unwrap_or(0.0);
    if di >= d {
        return Err("the bore `d_inner` must be smaller than `d`".to_string());
    }
    let j = PI * (d.powi(4) - di.powi(4)) / 32.0;
    Ok(g * j / l)
}

/// E I, L and the load point (defaulted) of a beam spring, checked to lie on the beam.
fn beam_inputs(
    v: &[Option<f64>],
    default_at: f64,
    tip_allowed: bool,
) -> Result<(f64, f64, f64, f64), String> {
    let e = get(v, 0, "E")?;
    let i = get(v, 1, "I")?;
    let l = get(v, 2, "length")?;
    let a = v.get(3).copied().flatten().unwrap_or(default_at * l);
    let inside = a > 0.0 && (a < l || (tip_allowed && a <= l));
    if !inside {
        return Err("`at` must lie on the beam, away from the supports".to_string());
    }
    Ok((e, i, l, a))
}

// From the cantilever deflection under a point load at a: y(a) = a^3 / (3 E I) (Roark).
fn eval_cantilever_spring(v: &[Option<f64>]) -> Result<f64, String> {
    let (e, i, _l, a) = beam_inputs(v, 1.0, true)?;
    Ok(3.0 * e * i / a.powi(3))
}

// From y(a) = a^2 b^2 / (3 E I L), the simply supported beam's deflection under its load (Roark).
fn eval_simply_supported_spring(v: &[Option<f64>]) -> Result<f64, String> {
    let (e, i, l, a) = beam_inputs(v, 0.5, false)?;
    let b = l - a;
    Ok(3.0 * e * i * l / (a * a * b * b))
}

// From y(a) = a^3 b^3 / (3 E I L^3), the fixed-fixed beam's deflection under its load (Roark).
fn eval_fixed_fixed_spring(v: &[Option<f64>]) -> Result<f64, String> {
    let (e, i, l, a) = beam_inputs(v, 0.5, false)?;
    let b = l - a;
    Ok(3.0 * e * i * l.powi(3) / (a.powi(3) * b.powi(3)))
}

// Cantilever plus the redundant prop reaction (Roark, propped cantilever):
// 1/k = a^3/(3EI) - R a^2 (3L - a)/(6EI), R = a^2 (3L - a)/(2L^3).
fn eval_fixed_pinned_spring(v: &[Option<f64>]) -> Result<f64, String> {
    let (e, i, l, a) = beam_inputs(v, 0.5, false)?;
    let ei = e * i;
    let r = reaction_fixed_pinned(l, a);
    let flex = a.powi(3) / (3.0 * ei) - r * a * a * (3.0 * l - a) / (6.0 * ei);
    Ok(1.0 / flex)
}

fn given(v: &[Option<f64>]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

fn eval_series(v: &[Option<f64>]) -> Result<f64, String> {
    let k = given(v);
    if k.len() < 2 {
        return Err("needs at least two values".to_string());
    }
    Ok(series_of(&k))
}

fn eval_parallel(v: &[Option<f64>]) -> Result<f64, String> {
    let k = given(v);
    if k.len() < 2 {
        return Err("needs at least two values".to_string());
    }
    Ok(k.iter().sum())
}

// Meriam & Kraige, mass moments of inertia table: slender rod about its centre, m L^2 / 12.
fn eval_slender_bar(v: &[Option<f64>]) -> Result<f64, String> {
    let m = get(v, 0, "mass")?;
    let l = get(v, 1, "length")?;
    Ok(m * l * l / 12.0)
}

// Meriam & Kraige: thin or thick uniform disk about its axis, m r^2 / 2.
fn eval_disk(v: &[Option<f64>]) -> Result<f64, String> {
    let m = get(v, 0, "mass")?;
    let r = get(v, 1, "radius")?;
    Ok(m * r * r / 2.0)
}

// Meriam & Kraige: thin circular ring about its axis, m r^2.
fn eval_ring(v: &[Option<f64>]) -> Result<f64, String> {
    let m = get(v, 0, "mass")?;
    let r = get(v, 1, "radius")?;
    Ok(m * r * r)
}

// Meriam & Kraige: solid sphere about a diameter, 2 m r^2 / 5.
fn eval_sphere(v: &[Option<f64>]) -> Result<f64, String> {
    let m = get(v, 0, "mass")?;
    let r = get(v, 1, "radius")?;
    Ok(2.0 * m * r * r / 5.0)
}

// Meriam & Kraige: thin rectangular plate about the normal axis, m (a^2 + b^2) / 12
// (perpendicular-axis theorem on the two in-plane m a^2/12 and m b^2/12).
fn eval_rectangular_plate(v: &[Option<f64>]) -> Result<f64, String> {
    let m = get(v, 0, "mass")?;
    let a = get(v, 1, "a")?;
    let b = get(v, 2, "b")?;
    Ok(m * (a * a + b * b) / 12.0)
}

// Meriam & Kraige: solid circular cylinder about a central diameter, m (3 r^2 + h^2) / 12.
fn eval_cylinder_diameter_axis(v: &[Option<f64>]) -> Result<f64, String> {
    let m = get(v, 0, "mass")?;
    let r = get(v, 1, "radius")?;
    let h = get(v, 2, "length")?;
    Ok(m * (3.0 * r * r + h * h) / 12.0)
}

// Parallel-axis (Huygens-Steiner) theorem: I_O = I_G + m d^2.
fn eval_parallel_axis(v: &[Option<f64>]) -> Result<f64, String> {
    let i = get(v, 0, "inertia")?;
    let m = get(v, 1, "mass")?;
    let d = get(v, 2, "distance")?;
    Ok(i + m * d * d)
}

// Rayleigh's energy method (Rao ch. 2): the kinetic energy of the distributed
// mass with the static deflection shape equals that of m_eff at the reference
// point. Linear shape (spring, shaft twist): integral of (z/L)^2 = 1/3.
fn eval_spring_effective_mass(v: &[Option<f64>]) -> Result<f64, String> {
    Ok(get(v, 0, "mass")? / 3.0)
}

// Tip-load cantilever shape z^2 (3L - z) / (2 L^3): the mean of its square is 33/140.
fn eval_cantilever_effective_mass(v: &[Option<f64>]) -> Result<f64, String> {
    Ok(33.0 * get(v, 0, "mass")? / 140.0)
}

// Midspan-load simply supported shape (3 L^2 z - 4 z^3) / L^3: mean square 17/35.
fn eval_simply_supported_effective_mass(v: &[Option<f64>]) -> Result<f64, String> {
    Ok(17.0 * get(v, 0, "mass")? / 35.0)
}

// Midspan-load fixed-fixed shape 4 z^2 (3L - 4z) / L^3 (z <= L/2): mean square 13/35.
fn eval_fixed_fixed_effective_mass(v: &[Option<f64>]) -> Result<f64, String> {
    Ok(13.0 * get(v, 0, "mass")? / 35.0)
}

// Linear twist along the shaft, as for the spring: J / 3 (Rao ch. 2).
fn eval_shaft_effective_inertia(v: &[Option<f64>]) -> Result<f64, String> {
    Ok(get(v, 0, "inertia")? / 3.0)
}

// Gear reflection (Rao ch. 1): equal kinetic energy 1/2 J w_o^2 = 1/2 (J n^2) w_ref^2,
// equal strain energy 1/2 k theta_o^2 = 1/2 (k n^2) theta_ref^2, n = w_o / w_ref.
fn eval_reflected(v: &[Option<f64>]) -> Result<f64, String> {
    let x = get(v, 0, "value")?;
    let n = get(v, 1, "ratio")?;
    Ok(x * n * n)
}

// ---------------------------------------------------------------------------

/// A markdown table of every function (name, parameters with units, result,
/// formula and source) for docs/language.md.
pub fn reference_table() -> String {
    let mut out = String::from(
        "| Function | Parameters | Result | Formula and source |\n|---|---|---|---|\n",
    );
    for f in FUNCTIONS {
        let combining = combine_kind(f).is_some();
        let params: Vec<String> = f
            .params
            .iter()
            .map(|p| {
                let unit = if combining {
                    "any one unit".to_string()
                } else {
                    unit_of(p.dim)
                };
                let mut s = format!("`{}` {unit}", p.name);
                if group_of(f, p.name).is_some() {
                    s.push_str(" (one of A, d)");
                } else if !p.required {
                    s.push_str(" (optional)");
                }
                s
            })
            .collect();
        let result = if combining {
            "unit of `k1`".to_string()
        } else {
            unit_of(f.result)
        };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            f.name,
            params.join(", "),
            result,
            f.doc.replace('|', "\\|")
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::parse_unit;

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * a.abs().max(b.abs())
    }

    fn q(v: f64, unit: &str) -> Quantity {
        Quantity::number(v).mul(parse_unit(unit).unwrap())
    }

    fn named(name: &str, v: f64, unit: &str) -> LibArg {
        LibArg {
            name: Some(name.to_string()),
            value: q(v, unit),
        }
    }

    fn pos(v: f64, unit: &str) -> LibArg {
        LibArg {
            name: None,
            value: q(v, unit),
        }
    }

    fn run(name: &str, args: &[LibArg]) -> Result<Quantity, LibError> {
        call(lookup(name).unwrap(), args)
    }

    fn value(name: &str, args: &[LibArg]) -> f64 {
        run(name, args).unwrap().value
    }

    const E: f64 = 210e9;
    const I: f64 = 1.5e-5;

    fn beam(name: &str, l: f64, at: Option<f64>) -> f64 {
        let mut args = vec![
            named("E", E, "Pa"),
            named("I", I, "m^4"),
            named("length", l, "m"),
        ];
        if let Some(a) = at {
            args.push(named("at", a, "m"));
        }
        value(name, &args)
    }

    #[test]
    fn table_is_consistent() {
        let all = names();
        for n in &all {
            let f = lookup(n).unwrap();
            assert!(!f.doc.contains('\n'));
            assert!(f.params.iter().all(|p| !p.doc.is_empty()));
        }
        let mut sorted = all.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), all.len(), "duplicate function names");
        assert!(lookup("pendulum_stiffness").is_none());
        let table = reference_table();
        assert_eq!(table.lines().count(), all.len() + 2);
        for line in table.lines() {
            // 4 columns: 5 unescaped bars.
            assert_eq!(line.matches('|').count() - line.matches("\\|").count(), 5);
        }
        assert!(table
            .contains("| `shaft` | `G` Pa, `d` m, `length` m, `d_inner` m (optional) | N*m/rad |"));
    }

    #[test]
    fn coil_spring_kelly_sp_1_4() {
        let k = run(
            "coil_spring",
            &[
                named("G", 80.0, "GPa"),
                named("d", 18.0, "mm"),
                named("D", 0.16, "m"),
                named("n", 80.0, "1"),
            ],
        )
        .unwrap();
        assert_eq!(k.dim, STIFFNESS);
        assert!(close(k.value, 3.20e3, 2e-3), "{}", k.value);
        assert!(close(
            k.value,
            80e9 * 0.018f64.powi(4) / (8.0 * 80.0 * 0.16f64.powi(3)),
            1e-12
        ));
        // Positional, in order.
        let kp = value(
            "coil_spring",
            &[
                pos(80e9, "Pa"),
                pos(0.018, "m"),
                pos(0.16, "m"),
                pos(80.0, "1"),
            ],
        );
        assert!(close(kp, k.value, 1e-12));
    }

    #[test]
    fn coil_spring_wire_thicker_than_coil() {
        let e = run(
            "coil_spring",
            &[
                named("G", 80e9, "Pa"),
                named("d", 0.2, "m"),
                named("D", 0.1, "m"),
                named("n", 5.0, "1"),
            ],
        )
        .unwrap_err();
        assert_eq!(e.arg, Some(1));
    }

    #[test]
    fn rod_area_or_diameter() {
        let by_area = value("rod", &[pos(200e9, "Pa"), pos(1e-4, "m^2"), pos(2.0, "m")]);
        assert!(close(by_area, 200e9 * 1e-4 / 2.0, 1e-12));
        let d = 0.01;
        let by_d = value("rod", &[pos(200e9, "Pa"), pos(d, "m"), pos(2.0, "m")]);
        assert!(close(by_d, 200e9 * PI * d * d / 4.0 / 2.0, 1e-12));
        let named_d = value(
            "rod",
            &[
                named("E", 200e9, "Pa"),
                named("d", 10.0, "mm"),
                named("length", 2.0, "m"),
            ],
        );
        assert!(close(named_d, by_d, 1e-12));
        // Both, or neither.
        let both = run(
            "rod",
            &[
                pos(200e9, "Pa"),
                pos(1e-4, "m^2"),
                named("d", 0.01, "m"),
                named("length", 2.0, "m"),
            ],
        )
        .unwrap_err();
        assert_eq!(both.arg, Some(2));
        assert!(both.message.contains("not both"), "{}", both.message);
        let neither =
            run("rod", &[named("E", 200e9, "Pa"), named("length", 2.0, "m")]).unwrap_err();
        assert!(neither.message.contains("one of"), "{}", neither.message);
        // A positional value that is neither an area nor a length.
        let wrong = run("rod", &[pos(200e9, "Pa"), pos(3.0, "kg"), pos(2.0, "m")]).unwrap_err();
        assert_eq!(wrong.arg, Some(1));
    }

    #[test]
    fn shaft_kelly_sp_5_32() {
        let k = run(
            "shaft",
            &[
                named("G", 80.0, "GPa"),
                named("d", 60.0, "mm"),
                named("length", 0.6, "m"),
            ],
        )
        .unwrap();
        assert_eq!(k.dim, TORSIONAL);
        assert!(close(k.value, 1.6965e5, 1e-4), "{}", k.value);
    }

    #[test]
    fn hollow_shaft() {
        let (g, d, di, l) = (80e9, 0.05, 0.03, 1.2);
        let k = value(
            "shaft",
            &[pos(g, "Pa"), pos(d, "m"), pos(l, "m"), pos(di, "m")],
        );
        assert!(close(
            k,
            g * PI * (d.powi(4) - di.powi(4)) / 32.0 / l,
            1e-12
        ));
        // Hollow = solid minus the solid core (J is additive over the section).
        let solid = |d: f64| value("shaft", &[pos(g, "Pa"), pos(d, "m"), pos(l, "m")]);
        assert!(close(k, solid(d) - solid(di), 1e-12));
        let zero_bore = value(
            "shaft",
            &[pos(g, "Pa"), pos(d, "m"), pos(l, "m"), pos(0.0, "m")],
        );
        assert!(close(zero_bore, solid(d), 1e-12));
        let bad = run(
            "shaft",
            &[pos(g, "Pa"), pos(d, "m"), pos(l, "m"), pos(d, "m")],
        )
        .unwrap_err();
        assert_eq!(bad.arg, Some(3));
    }

    #[test]
    fn stepped_shaft_by_series_equals_equivalent_length() {
        // Rao ch. 1 / Kelly: a stepped shaft is springs in series; referred to
        // diameter d_e its equivalent length is L_e = sum L_i (d_e / d_i)^4.
        let g = 80e9;
        let steps = [(0.04, 0.5), (0.06, 0.8), (0.03, 0.3)];
        let parts: Vec<Quantity> = steps
            .iter()
            .map(|&(d, l)| run("shaft", &[pos(g, "Pa"), pos(d, "m"), pos(l, "m")]).unwrap())
            .collect();
        let k = combine(Combine::Series, &parts).unwrap();
        assert_eq!(k.dim, TORSIONAL);
        let de: f64 = 0.04;
        let le: f64 = steps.iter().map(|&(d, l)| l * (de / d).powi(4)).sum();
        let je = PI * de.powi(4) / 32.0;
        assert!(close(k.value, g * je / le, 1e-12));
        // The same through `call("series", ...)`.
        let args: Vec<LibArg> = parts
            .iter()
            .map(|&value| LibArg { name: None, value })
            .collect();
        let via_call = run("series", &args).unwrap();
        assert_eq!(via_call, k);
    }

    #[test]
    fn combine_rules() {
        let k = |v: f64| q(v, "N/m");
        let s = combine(Combine::Series, &[k(100.0), k(300.0)]).unwrap();
        assert!(close(s.value, 75.0, 1e-12));
        assert_eq!(s.dim, STIFFNESS);
        let p = combine(Combine::Parallel, &[k(100.0), k(300.0), k(50.0)]).unwrap();
        assert!(close(p.value, 450.0, 1e-12));
        // N*m and N*m/rad are one kind.
        let t = combine(Combine::Parallel, &[q(10.0, "N*m/rad"), q(5.0, "N*m")]).unwrap();
        assert!(close(t.value, 15.0, 1e-12));
        assert_eq!(t.dim, TORSIONAL);
        // Mixed kinds, too few, non-positive.
        let e = combine(Combine::Series, &[k(1.0), q(1.0, "N*m/rad")]).unwrap_err();
        assert_eq!(e.arg, Some(1));
        assert!(combine(Combine::Series, &[k(1.0)]).is_err());
        assert!(combine(Combine::Parallel, &[]).is_err());
        assert_eq!(
            combine(Combine::Series, &[k(1.0), k(0.0)]).unwrap_err().arg,
            Some(1)
        );
        // Through call: named k's, and the arg index maps back to the args.
        let r = run(
            "parallel",
            &[named("k1", 1.0, "N/m"), named("k3", 2.0, "N/m")],
        )
        .unwrap();
        assert!(close(r.value, 3.0, 1e-12));
        let e = run(
            "series",
            &[pos(1.0, "N/m"), pos(2.0, "N/m"), pos(3.0, "kg")],
        )
        .unwrap_err();
        assert_eq!(e.arg, Some(2));
        let e = run("series", &[pos(1.0, "N/m")]).unwrap_err();
        assert!(e.message.contains("at least two"), "{}", e.message);
        assert_eq!(
            combine_kind(lookup("series").unwrap()),
            Some(Combine::Series)
        );
        assert_eq!(combine_kind(lookup("shaft").unwrap()), None);
        // The raw evaluators agree.
        let f = lookup("series").unwrap();
        assert!(close(
            (f.eval)(&[Some(100.0), Some(300.0), None]).unwrap(),
            75.0,
            1e-12
        ));
    }

    #[test]
    fn fixed_pinned_kelly_sp_1_7() {
        let ei = E * I;
        let k1 = beam("fixed_pinned_spring", 3.0, Some(1.0));
        assert!(close(k1, 81.0 * ei / 11.0, 1e-12));
        assert!(close(k1, 2.32e7, 2e-3), "{k1}");
        let k2 = beam("fixed_pinned_spring", 3.0, Some(1.5));
        assert!(close(k2, 96.0 * ei / (7.0 * 1.5f64.powi(3)), 1e-12));
        assert!(close(k2, 1.28e7, 2e-3), "{k2}");
        // Default is midspan.
        assert_eq!(beam("fixed_pinned_spring", 3.0, None), k2);
    }

    #[test]
    fn beam_springs_closed_forms_and_defaults() {
        let (l, ei) = (2.0, E * I);
        // Tabulated tip / midspan values.
        assert!(close(
            beam("cantilever_spring", l, None),
            3.0 * ei / l.powi(3),
            1e-12
        ));
        assert!(close(
            beam("simply_supported_spring", l, None),
            48.0 * ei / l.powi(3),
            1e-12
        ));
        assert!(close(
            beam("fixed_fixed_spring", l, None),
            192.0 * ei / l.powi(3),
            1e-12
        ));
        assert!(close(
            beam("fixed_pinned_spring", l, None),
            768.0 * ei / (7.0 * l.powi(3)),
            1e-12
        ));
        // Off-centre closed forms.
        let (a, b) = (0.5, 1.5);
        assert!(close(
            beam("cantilever_spring", l, Some(a)),
            3.0 * ei / a.powi(3),
            1e-12
        ));
        assert!(close(
            beam("simply_supported_spring", l, Some(a)),
            3.0 * ei * l / (a * a * b * b),
            1e-12
        ));
        assert!(close(
            beam("fixed_fixed_spring", l, Some(a)),
            3.0 * ei * l.powi(3) / (a.powi(3) * b.powi(3)),
            1e-12
        ));
        assert_eq!(
            run(
                "cantilever_spring",
                &[pos(E, "Pa"), pos(I, "m^4"), pos(l, "m")]
            )
            .unwrap()
            .dim,
            STIFFNESS
        );
    }

    #[test]
    fn beam_springs_match_flexibility() {
        let l = 2.5;
        let cases = [
            ("cantilever_spring", BeamSupport::Cantilever),
            ("simply_supported_spring", BeamSupport::SimplySupported),
            ("fixed_fixed_spring", BeamSupport::FixedFixed),
            ("fixed_pinned_spring", BeamSupport::FixedPinned),
        ];
        for (name, support) in cases {
            for frac in [0.1, 0.3, 0.5, 0.77, 0.95] {
                let a = frac * l;
                let k = beam(name, l, Some(a));
                let flex = beam_flexibility(support, E, I, l, a, a);
                assert!(
                    close(k, 1.0 / flex, 1e-10),
                    "{name} at {a}: {k} vs {}",
                    1.0 / flex
                );
            }
        }
        let tip = beam_flexibility(BeamSupport::Cantilever, E, I, l, l, l);
        assert!(close(
            beam("cantilever_spring", l, Some(l)),
            1.0 / tip,
            1e-12
        ));
    }

    #[test]
    fn flexibility_reciprocity() {
        let l = 3.0;
        let pts = [0.0, 0.2, 0.7, 1.0, 1.5, 2.1, 2.9, 3.0];
        for support in [
            BeamSupport::Cantilever,
            BeamSupport::SimplySupported,
            BeamSupport::FixedFixed,
            BeamSupport::FixedPinned,
        ] {
            for &p in &pts {
                for &r in &pts {
                    let apq = beam_flexibility(support, E, I, l, p, r);
                    let aqp = beam_flexibility(support, E, I, l, r, p);
                    // Absolute scale L^3/(EI): at a support both are zero up to round-off.
                    assert!(
                        (apq - aqp).abs() <= 1e-12 * l.powi(3) / (E * I),
                        "{support:?} {p} {r}: {apq} {aqp}"
                    );
                }
            }
        }
    }

    #[test]
    fn flexibility_boundary_conditions() {
        let l = 2.0;
        for z in [0.5, 1.0, 1.7] {
            // Zero deflection at the supports for any load point.
            assert_eq!(
                beam_flexibility(BeamSupport::Cantilever, E, I, l, z, 0.0),
                0.0
            );
            assert_eq!(
                beam_flexibility(BeamSupport::SimplySupported, E, I, l, z, 0.0),
                0.0
            );
            assert!(beam_flexibility(BeamSupport::SimplySupported, E, I, l, z, l).abs() < 1e-20);
            assert!(beam_flexibility(BeamSupport::FixedFixed, E, I, l, z, l).abs() < 1e-20);
            assert!(beam_flexibility(BeamSupport::FixedPinned, E, I, l, z, l).abs() < 1e-20);
        }
        assert!(beam_flexibility(BeamSupport::Cantilever, E, I, l, 1.0, 2.5).is_nan());
        assert!(beam_flexibility(BeamSupport::Cantilever, -E, I, l, 1.0, 1.0).is_nan());
    }

    fn matrix(support: BeamSupport, l: f64, pts: &[f64]) -> Vec<Vec<f64>> {
        pts.iter()
            .map(|&p| {
                pts.iter()
                    .map(|&r| beam_flexibility(support, E, I, l, r, p))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn simply_supported_quarter_points() {
        let l = 4.0;
        let m = matrix(
            BeamSupport::SimplySupported,
            l,
            &[l / 4.0, l / 2.0, 3.0 * l / 4.0],
        );
        let expected = [[9.0, 11.0, 7.0], [11.0, 16.0, 11.0], [7.0, 11.0, 9.0]];
        let scale = l.powi(3) / (768.0 * E * I);
        for (row, erow) in m.iter().zip(expected.iter()) {
            for (x, e) in row.iter().zip(erow.iter()) {
                assert!(close(*x, e * scale, 1e-12), "{x} vs {}", e * scale);
            }
        }
    }

    #[test]
    fn fixed_fixed_third_points() {
        let l = 3.0;
        let m = matrix(BeamSupport::FixedFixed, l, &[l / 3.0, 2.0 * l / 3.0]);
        let expected = [[16.0, 11.0], [11.0, 16.0]];
        let scale = l.powi(3) / (4374.0 * E * I);
        for (row, erow) in m.iter().zip(expected.iter()) {
            for (x, e) in row.iter().zip(erow.iter()) {
                assert!(close(*x, e * scale, 1e-12), "{x} vs {}", e * scale);
            }
        }
    }

    #[test]
    fn inertias() {
        let (m, r, l) = (5.0, 0.1, 1.2);
        let check = |name: &str, args: &[LibArg], want: f64| {
            let got = run(name, args).unwrap();
            assert_eq!(got.dim, INERTIA, "{name}");
            assert!(
                close(got.value, want, 1e-12),
                "{name}: {} vs {want}",
                got.value
            );
        };
        check(
            "disk_inertia",
            &[named("mass", m, "kg"), named("radius", r, "m")],
            0.025,
        );
        check(
            "ring",
            &[named("mass", m, "kg"), named("radius", r, "m")],
            m * r * r,
        );
        check(
            "sphere",
            &[named("mass", m, "kg"), named("radius", r, "m")],
            0.4 * m * r * r,
        );
        check(
            "slender_bar",
            &[pos(m, "kg"), pos(l, "m")],
            m * l * l / 12.0,
        );
        check(
            "rectangular_plate",
            &[pos(m, "kg"), pos(0.3, "m"), pos(0.4, "m")],
            m * 0.25 / 12.0,
        );
        check(
            "cylinder_diameter_axis",
            &[pos(m, "kg"), pos(r, "m"), pos(l, "m")],
            m * (3.0 * r * r + l * l) / 12.0,
        );
        // Second routes: a long thin cylinder tends to the slender bar; a bar
        // about its end is m L^2 / 3 by the parallel-axis theorem.
        let thin = value(
            "cylinder_diameter_axis",
            &[pos(m, "kg"), pos(1e-6, "m"), pos(l, "m")],
        );
        assert!(close(thin, m * l * l / 12.0, 1e-9));
        let ic = value("slender_bar", &[pos(m, "kg"), pos(l, "m")]);
        let end = value(
            "parallel_axis",
            &[
                named("inertia", ic, "kg*m^2"),
                named("mass", m, "kg"),
                named("distance", l / 2.0, "m"),
            ],
        );
        assert!(close(end, m * l * l / 3.0, 1e-12));
        // A point mass: zero own inertia is allowed.
        let point = value(
            "parallel_axis",
            &[pos(0.0, "kg*m^2"), pos(2.0, "kg"), pos(0.5, "m")],
        );
        assert!(close(point, 0.5, 1e-12));
        // A square plate is the sum of two slender-bar terms (perpendicular axes).
        let plate = value(
            "rectangular_plate",
            &[pos(m, "kg"), pos(l, "m"), pos(l, "m")],
        );
        assert!(close(plate, 2.0 * ic, 1e-12));
    }

    /// Rayleigh's energy rule with the static shape from `beam_flexibility`:
    /// m_eff / m = mean over the beam of (y(z) / y(ref))^2, by Simpson's rule.
    fn rayleigh_fraction(support: BeamSupport, reference: f64) -> f64 {
        let (l, n) = (1.0, 2000);
        let y0 = beam_flexibility(support, E, I, l, reference, reference);
        let h = l / n as f64;
        let mut sum = 0.0;
        for j in 0..=n {
            let z = j as f64 * h;
            let w = if j == 0 || j == n {
                1.0
            } else if j % 2 == 1 {
                4.0
            } else {
                2.0
            };
            let y = beam_flexibility(support, E, I, l, reference, z) / y0;
            sum += w * y * y;
        }
        sum * h / 3.0 / l
    }

    #[test]
    fn effective_masses() {
        let m = 7.0;
        let eff = |name: &str| {
            let r = run(name, &[named("mass", m, "kg")]).unwrap();
            assert_eq!(r.dim, Dim::MASS);
            r.value / m
        };
        assert!(close(eff("spring_effective_mass"), 1.0 / 3.0, 1e-12));
        assert!(close(eff("cantilever_effective_mass"), 33.0 / 140.0, 1e-12));
        assert!(close(
            eff("simply_supported_effective_mass"),
            17.0 / 35.0,
            1e-12
        ));
        assert!(close(eff("fixed_fixed_effective_mass"), 13.0 / 35.0, 1e-12));
        // Second route: integrate the static shapes.
        assert!(close(
            rayleigh_fraction(BeamSupport::Cantilever, 1.0),
            33.0 / 140.0,
            1e-9
        ));
        assert!(close(
            rayleigh_fraction(BeamSupport::SimplySupported, 0.5),
            17.0 / 35.0,
            1e-9
        ));
        assert!(close(
            rayleigh_fraction(BeamSupport::FixedFixed, 0.5),
            13.0 / 35.0,
            1e-9
        ));
        let j = run("shaft_effective_inertia", &[pos(0.9, "kg*m^2")]).unwrap();
        assert_eq!(j.dim, INERTIA);
        assert!(close(j.value, 0.3, 1e-12));
    }

    #[test]
    fn gear_reflection() {
        let j = run("reflected_inertia", &[pos(0.2, "kg*m^2"), pos(3.0, "1")]).unwrap();
        assert_eq!(j.dim, INERTIA);
        assert!(close(j.value, 1.8, 1e-12));
        let k = run(
            "reflected_stiffness",
            &[named("stiffness", 1000.0, "N*m"), named("ratio", -0.5, "1")],
        )
        .unwrap();
        assert_eq!(k.dim, TORSIONAL);
        assert!(close(k.value, 250.0, 1e-12));
        let zero = run("reflected_inertia", &[pos(0.2, "kg*m^2"), pos(0.0, "1")]).unwrap_err();
        assert_eq!(zero.arg, Some(1));
    }

    #[test]
    fn unknown_name_suggests() {
        let e = run(
            "shaft",
            &[
                named("G", 80e9, "Pa"),
                named("d", 0.04, "m"),
                named("lenght", 1.2, "m"),
            ],
        )
        .unwrap_err();
        assert_eq!(e.arg, Some(2));
        assert!(e.message.contains("lenght"), "{}", e.message);
        assert!(
            e.help
                .as_deref()
                .unwrap_or("")
                .contains("did you mean `length`"),
            "{:?}",
            e.help
        );
        // Alias: L for length.
        let e = run(
            "shaft",
            &[
                named("G", 80e9, "Pa"),
                named("d", 0.04, "m"),
                named("L", 1.2, "m"),
            ],
        )
        .unwrap_err();
        assert!(
            e.help.as_deref().unwrap_or("").contains("`length`"),
            "{:?}",
            e.help
        );
        // Case: g for G.
        let e = run("shaft", &[named("g", 80e9, "Pa")]).unwrap_err();
        assert!(
            e.help.as_deref().unwrap_or("").contains("`G`"),
            "{:?}",
            e.help
        );
        // r where a diameter is wanted.
        let e = run("shaft", &[named("G", 80e9, "Pa"), named("r", 0.03, "m")]).unwrap_err();
        assert!(
            e.help.as_deref().unwrap_or("").contains("d = 2 r"),
            "{:?}",
            e.help
        );
    }

    #[test]
    fn missing_duplicate_positional_after_named() {
        let missing = run("shaft", &[named("G", 80e9, "Pa"), named("d", 0.04, "m")]).unwrap_err();
        assert!(missing.message.contains("`length`"), "{}", missing.message);
        assert_eq!(missing.arg, None);
        assert!(missing.help.as_deref().unwrap_or("").starts_with("shaft("));

        let dup = run(
            "disk_inertia",
            &[
                named("mass", 1.0, "kg"),
                named("mass", 2.0, "kg"),
                named("radius", 0.1, "m"),
            ],
        )
        .unwrap_err();
        assert_eq!(dup.arg, Some(1));
        assert!(dup.message.contains("twice"));
        // Positional then the same by name is a duplicate too.
        let dup2 = run("disk_inertia", &[pos(1.0, "kg"), named("mass", 2.0, "kg")]).unwrap_err();
        assert_eq!(dup2.arg, Some(1));

        let after = run("disk_inertia", &[named("mass", 1.0, "kg"), pos(0.1, "m")]).unwrap_err();
        assert_eq!(after.arg, Some(1));
        assert!(after.message.contains("positional"));

        let many = run(
            "disk_inertia",
            &[pos(1.0, "kg"), pos(0.1, "m"), pos(3.0, "m")],
        )
        .unwrap_err();
        assert_eq!(many.arg, Some(2));
    }

    #[test]
    fn wrong_unit_and_sign() {
        let e = run(
            "disk_inertia",
            &[named("mass", 1.0, "m"), named("radius", 0.1, "m")],
        )
        .unwrap_err();
        assert_eq!(e.arg, Some(0));
        assert!(
            e.message.contains("`mass`") && e.message.contains("kg"),
            "{}",
            e.message
        );
        let e = run("shaft", &[pos(80e9, "1"), pos(0.04, "m"), pos(1.0, "m")]).unwrap_err();
        assert!(
            e.help.as_deref().unwrap_or("").contains("Pa"),
            "{:?}",
            e.help
        );
        // Linear stiffness where a torsional one is wanted.
        let e = run("reflected_stiffness", &[pos(1000.0, "N/m"), pos(2.0, "1")]).unwrap_err();
        assert!(e.message.contains("N*m/rad"), "{}", e.message);
        // Non-positive length, mass, modulus.
        for bad in [
            vec![pos(80e9, "Pa"), pos(0.04, "m"), pos(0.0, "m")],
            vec![pos(80e9, "Pa"), pos(-0.04, "m"), pos(1.0, "m")],
            vec![pos(-80e9, "Pa"), pos(0.04, "m"), pos(1.0, "m")],
            vec![pos(f64::NAN, "Pa"), pos(0.04, "m"), pos(1.0, "m")],
        ] {
            let e = run("shaft", &bad).unwrap_err();
            assert!(e.message.contains("greater than zero"), "{}", e.message);
            assert!(e.arg.is_some());
        }
        assert_eq!(
            run("disk_inertia", &[pos(-1.0, "kg"), pos(0.1, "m")])
                .unwrap_err()
                .arg,
            Some(0)
        );
    }

    #[test]
    fn at_outside_the_beam() {
        let args = |name: &str, at: f64| {
            run(
                name,
                &[
                    pos(E, "Pa"),
                    pos(I, "m^4"),
                    pos(2.0, "m"),
                    named("at", at, "m"),
                ],
            )
        };
        for name in [
            "simply_supported_spring",
            "fixed_fixed_spring",
            "fixed_pinned_spring",
        ] {
            for at in [0.0, -0.5, 2.0, 2.5] {
                let e = args(name, at).unwrap_err();
                assert_eq!(e.arg, Some(3), "{name} at {at}: {}", e.message);
            }
            assert!(args(name, 1.2).is_ok());
        }
        // The cantilever's free tip is allowed; beyond it or at the clamp is not.
        assert!(args("cantilever_spring", 2.0).is_ok());
        assert_eq!(args("cantilever_spring", 2.1).unwrap_err().arg, Some(3));
        assert_eq!(args("cantilever_spring", 0.0).unwrap_err().arg, Some(3));
        // The raw evaluator guards too.
        let f = lookup("fixed_fixed_spring").unwrap();
        assert!((f.eval)(&[Some(E), Some(I), Some(2.0), Some(3.0)]).is_err());
        assert!((f.eval)(&[Some(E), None, Some(2.0), None]).is_err());
    }

    #[test]
    fn error_display() {
        let e = LibError::new("bad".to_string(), Some("fix".to_string()), None);
        assert_eq!(e.to_string(), "bad (help: fix)");
    }
}
