//! The element registry as evaluation sees it: one `ElementType` per kind (its word, the keys
//! of its block, which of them take a word or a port, the defaults `NAME.KEY` reads back),
//! one line each in `ELEMENTS`. What an element builds in the equation graph (its
//! coordinates, ports and stamps) lives in the model stage, which dispatches on the same
//! `ElementKind`; this stage names no model code.

use super::evaluator::Reported;
use super::program::Value;
use crate::units::Quantity;

/// A key whose value is a word from a fixed list.
pub type WordKey = (&'static str, &'static [&'static str]);

/// Reads a given key of the element's block, evaluated (`None` if not given).
pub type Given<'g> = dyn FnMut(&str) -> Option<Result<Value, Reported>> + 'g;

/// One element kind's schema.
pub trait ElementType: Sync {
    /// The word that starts its statement, and its handle.
    fn kind(&self) -> ElementKind;
    fn word(&self) -> &'static str;
    /// The keys its block may hold.
    fn keys(&self) -> &'static [&'static str] {
        &[]
    }
    /// Keys whose value is a word from a fixed list, not an expression.
    fn word_keys(&self) -> &'static [WordKey] {
        &[]
    }
    /// Keys whose value is a list of words from a fixed list (`ends = [fixed, free]`).
    fn word_list_keys(&self) -> &'static [WordKey] {
        &[]
    }
    /// Keys whose value is a force law in `delta` and `rate`, not a value (`law`).
    fn law_keys(&self) -> &'static [&'static str] {
        &[]
    }
    /// Keys whose value is a port, or a list of ports, not an expression.
    fn port_keys(&self) -> &'static [&'static str] {
        &[]
    }
    /// `NAME.KEY` for a key the block leaves out but the element derives (a bar's `cg` and
    /// `inertia`): the same default the model stage builds with, so a read-back agrees with
    /// the model. `None`: not derived (an unknown key, reported by the caller).
    fn derived(&self, _key: &str, _given: &mut Given) -> Option<Result<Value, Reported>> {
        None
    }
}

/// An element kind: a handle on its registry entry, matched where the model stage builds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ElementKind {
    Mass,
    Disk,
    Bar,
    Pendulum,
    Node,
    Spring,
    Damper,
    Friction,
    Force,
    Moment,
    Support,
    Pin,
    Cable,
    Gear,
    BeamSpring,
    String,
    Rod,
    Shaft,
    Beam,
    Weld,
}

/// Every element kind, one line each, in the order the syntax stage lists them
/// (`syntax::ELEMENT_KINDS`, checked by a test below).
pub static ELEMENTS: &[&dyn ElementType] = &[
    &Mass,
    &Disk,
    &Bar,
    &Pendulum,
    &Node,
    &Spring,
    &Damper,
    &Friction,
    &Force,
    &Moment,
    &Support,
    &Pin,
    &Cable,
    &Gear,
    &BeamSpring,
    &String,
    &Rod,
    &Shaft,
    &Beam,
    &Weld,
];

impl ElementKind {
    pub fn from_word(w: &str) -> Option<ElementKind> {
        ELEMENTS.iter().find(|e| e.word() == w).map(|e| e.kind())
    }

    /// Its registry entry. Every kind has one (a test checks it), so the fallback is never
    /// taken; it keeps this total without a panic.
    pub fn schema(self) -> &'static dyn ElementType {
        ELEMENTS
            .iter()
            .copied()
            .find(|e| e.kind() == self)
            .unwrap_or(&Node)
    }

    pub fn word(self) -> &'static str {
        self.schema().word()
    }

    pub fn keys(self) -> &'static [&'static str] {
        self.schema().keys()
    }

    pub fn word_keys(self) -> &'static [WordKey] {
        self.schema().word_keys()
    }

    pub fn port_keys(self) -> &'static [&'static str] {
        self.schema().port_keys()
    }

    pub fn law_keys(self) -> &'static [&'static str] {
        self.schema().law_keys()
    }

    pub fn word_list_keys(self) -> &'static [WordKey] {
        self.schema().word_list_keys()
    }

    /// A continuous member (string, rod, shaft, beam).
    pub fn is_member(self) -> bool {
        matches!(
            self,
            ElementKind::String | ElementKind::Rod | ElementKind::Shaft | ElementKind::Beam
        )
    }
}

/// The end words of a member; `pinned` and `sliding` are a beam's only (the model stage says
/// so), `clamped` is `fixed`.
pub const END_WORDS: &[&str] = &["fixed", "clamped", "free", "pinned", "sliding"];

/// A member's property that its block leaves out but its other keys give (`B.A` from its
/// `section`, `B.EI` from `E` and `I`): the same rule the model stage builds with (a key
/// given beside a section overrides the section's value).
fn member_derived(key: &str, given: &mut Given) -> Option<Result<Value, Reported>> {
    let q = |v: f64, dim: crate::units::Dim| Some(Ok(Value::Quantity(Quantity::new(v, dim))));
    let mut read = |k: &str| -> Option<Result<f64, Reported>> {
        match given(k)? {
            Ok(Value::Quantity(x)) => Some(Ok(x.value)),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        }
    };
    let section =
        |given: &mut Given, pick: fn(&super::program::Section) -> Option<f64>| match given(
            "section",
        )? {
            Ok(Value::Section(s)) => pick(&s).map(Ok),
            Ok(_) => None,
            Err(e) => Some(Err(e)),
        };
    use crate::units::Dim;
    let l2 = Dim::new(0, 2, 0, 0);
    let l4 = Dim::new(0, 4, 0, 0);
    macro_rules! get {
        ($e:expr) => {
            match $e {
                Some(Ok(v)) => v,
                Some(Err(e)) => return Some(Err(e)),
                None => return None,
            }
        };
    }
    match key {
        "A" => {
            let a = get!(section(given, |s| Some(s.area)));
            q(a, l2)
        }
        "I" => {
            let i = get!(section(given, |s| Some(s.second_moment)));
            q(i, l4)
        }
        "J" => {
            let j = get!(section(given, |s| s.polar));
            q(j, l4)
        }
        "EI" | "EA" | "GJ" | "mass_per_length" | "inertia_per_length" => {
            let (modulus, prop, dim) = match key {
                "EI" => ("E", "I", Dim::new(1, 3, -2, 0)),
                "EA" => ("E", "A", Dim::FORCE),
                "GJ" => ("G", "J", Dim::new(1, 3, -2, 0)),
                "mass_per_length" => ("density", "A", Dim::new(1, -1, 0, 0)),
                _ => ("density", "J", Dim::new(1, 1, 0, 0)),
            };
            let m = get!(read(modulus));
            let p = match read(prop) {
                Some(Ok(p)) => p,
                Some(Err(e)) => return Some(Err(e)),
                None => get!(member_derived(prop, given).map(|r| r.map(|v| match v {
                    Value::Quantity(x) => x.value,
                    _ => f64::NAN,
                }))),
            };
            q(m * p, dim)
        }
        _ => None,
    }
}

/// Defines a unit type for a kind with its word and handle; the rest of its `ElementType`
/// (keys, derived values) follows in its own `impl` below when it has any.
macro_rules! element {
    ($ty:ident, $word:literal $(, $item:item)*) => {
        pub struct $ty;
        impl ElementType for $ty {
            fn kind(&self) -> ElementKind {
                ElementKind::$ty
            }
            fn word(&self) -> &'static str {
                $word
            }
            $($item)*
        }
    };
}

element!(
    Mass,
    "mass",
    fn keys(&self) -> &'static [&'static str] {
        &["weight"]
    }
);
element!(
    Disk,
    "disk",
    fn keys(&self) -> &'static [&'static str] {
        &["radius", "mass", "motion", "surface"]
    },
    fn word_keys(&self) -> &'static [WordKey] {
        &[("motion", &["turning", "free", "rolling"])]
    },
    fn port_keys(&self) -> &'static [&'static str] {
        &["surface"]
    }
);
element!(
    Bar,
    "bar",
    fn keys(&self) -> &'static [&'static str] {
        &["mass", "length", "pivot", "inertia", "cg"]
    },
    fn derived(&self, key: &str, given: &mut Given) -> Option<Result<Value, Reported>> {
        // The model's defaults (`model::graph::Builder::bar`): the centre of mass at
        // mid-length, the inertia about it m l^2 / 12.
        match key {
            "cg" => {
                let l = given("length")?;
                match l {
                    Ok(Value::Quantity(l)) => {
                        Some(Ok(Value::Quantity(l.mul(Quantity::number(0.5)))))
                    }
                    Ok(_) => None,
                    Err(e) => Some(Err(e)),
                }
            }
            "inertia" => {
                // Both read before either is looked at, as a user would see both errors.
                let (m, l) = (given("mass"), given("length"));
                match (m?, l?) {
                    (Err(e), _) | (_, Err(e)) => Some(Err(e)),
                    (Ok(Value::Quantity(m)), Ok(Value::Quantity(l))) => Some(Ok(Value::Quantity(
                        m.mul(l).mul(l).mul(Quantity::number(1.0 / 12.0)),
                    ))),
                    _ => None,
                }
            }
            _ => None,
        }
    }
);
element!(
    Pendulum,
    "pendulum",
    fn keys(&self) -> &'static [&'static str] {
        &["mass", "length", "cg", "inertia", "large"]
    },
    fn word_keys(&self) -> &'static [WordKey] {
        &[("large", &["true", "false"])]
    }
);
element!(Node, "node");
element!(
    Spring,
    "spring",
    fn keys(&self) -> &'static [&'static str] {
        &["loss", "cubic", "gap", "side", "law"]
    },
    fn word_keys(&self) -> &'static [WordKey] {
        &[("side", &["positive", "negative"])]
    },
    fn law_keys(&self) -> &'static [&'static str] {
        &["law"]
    }
);
element!(
    Damper,
    "damper",
    fn keys(&self) -> &'static [&'static str] {
        &["law"]
    },
    fn law_keys(&self) -> &'static [&'static str] {
        &["law"]
    }
);
element!(
    Friction,
    "friction",
    fn keys(&self) -> &'static [&'static str] {
        &["force", "mu", "static", "normal"]
    }
);
element!(Force, "force");
element!(Moment, "moment");
element!(Support, "support");
element!(Pin, "pin");
element!(Cable, "cable");
element!(
    Gear,
    "gear",
    fn keys(&self) -> &'static [&'static str] {
        &["ratio", "teeth", "sense"]
    },
    fn word_keys(&self) -> &'static [WordKey] {
        &[("sense", &["opposite", "same"])]
    }
);
element!(
    BeamSpring,
    "beam_spring",
    fn keys(&self) -> &'static [&'static str] {
        &["E", "I", "EI", "length", "ends", "points", "at"]
    },
    fn word_keys(&self) -> &'static [WordKey] {
        &[(
            "ends",
            &[
                "cantilever",
                "simply_supported",
                "fixed_fixed",
                "fixed_pinned",
            ],
        )]
    },
    fn port_keys(&self) -> &'static [&'static str] {
        &["points"]
    }
);

element!(
    String,
    "string",
    fn keys(&self) -> &'static [&'static str] {
        &["tension", "mass_per_length", "length", "ends"]
    },
    fn word_list_keys(&self) -> &'static [WordKey] {
        &[("ends", END_WORDS)]
    }
);
element!(
    Rod,
    "rod",
    fn keys(&self) -> &'static [&'static str] {
        &[
            "E",
            "density",
            "A",
            "section",
            "EA",
            "mass_per_length",
            "length",
            "ends",
        ]
    },
    fn word_list_keys(&self) -> &'static [WordKey] {
        &[("ends", END_WORDS)]
    },
    fn derived(&self, key: &str, given: &mut Given) -> Option<Result<Value, Reported>> {
        member_derived(key, given)
    }
);
element!(
    Shaft,
    "shaft",
    fn keys(&self) -> &'static [&'static str] {
        &[
            "G",
            "density",
            "J",
            "section",
            "GJ",
            "inertia_per_length",
            "length",
            "ends",
        ]
    },
    fn word_list_keys(&self) -> &'static [WordKey] {
        &[("ends", END_WORDS)]
    },
    fn derived(&self, key: &str, given: &mut Given) -> Option<Result<Value, Reported>> {
        member_derived(key, given)
    }
);
element!(
    Beam,
    "beam",
    fn keys(&self) -> &'static [&'static str] {
        &[
            "E",
            "density",
            "A",
            "I",
            "section",
            "EI",
            "mass_per_length",
            "length",
            "ends",
        ]
    },
    fn word_list_keys(&self) -> &'static [WordKey] {
        &[("ends", END_WORDS)]
    },
    fn derived(&self, key: &str, given: &mut Given) -> Option<Result<Value, Reported>> {
        member_derived(key, given)
    }
);
element!(Weld, "weld");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_registry_is_the_syntax_stages_list_and_every_kind_has_its_entry() {
        let words: Vec<&str> = ELEMENTS.iter().map(|e| e.word()).collect();
        assert_eq!(words, crate::syntax::ELEMENT_KINDS);
        for e in ELEMENTS {
            assert_eq!(e.kind().schema().word(), e.word());
            assert_eq!(ElementKind::from_word(e.word()), Some(e.kind()));
            for (k, _) in e.word_keys() {
                assert!(e.keys().contains(k), "{}: word key {k} not a key", e.word());
            }
            for (k, _) in e.word_list_keys() {
                assert!(
                    e.keys().contains(k),
                    "{}: word list key {k} not a key",
                    e.word()
                );
            }
            for k in e.port_keys() {
                assert!(e.keys().contains(k), "{}: port key {k} not a key", e.word());
            }
        }
    }
}
