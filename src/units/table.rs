//! The closed unit table and the parser for unit runs.
//!
//! A unit run is the text written right after a number (`12 kN/m`,
//! `1500 rpm`). Every value is converted to SI base units on reading; angle
//! units keep their kind (radian or cycle) so that `Hz` and `rad/s` stay
//! distinguishable until a value binds to a slot.
//!
//! # Units
//!
//! SI units, which take the prefixes listed below:
//!
//! | Name  | Meaning             | In SI base units      |
//! |-------|---------------------|-----------------------|
//! | `m`   | metre               | 1 m                   |
//! | `g`   | gram (`kg` = k + g) | 0.001 kg              |
//! | `s`   | second              | 1 s                   |
//! | `N`   | newton              | 1 kg m/s^2            |
//! | `Pa`  | pascal              | 1 kg/(m s^2)          |
//! | `J`   | joule               | 1 kg m^2/s^2          |
//! | `W`   | watt                | 1 kg m^2/s^3          |
//! | `Hz`  | hertz               | 1 cycle/s             |
//! | `rad` | radian              | 1 rad                 |
//!
//! SI prefixes (only on the names above; there is no hecto, deca or deci):
//!
//! | Prefix | Factor |
//! |--------|--------|
//! | `G`    | 1e9    |
//! | `M`    | 1e6    |
//! | `k`    | 1e3    |
//! | `c`    | 1e-2   |
//! | `m`    | 1e-3   |
//! | `u`    | 1e-6 (ASCII micro) |
//! | `n`    | 1e-9   |
//!
//! Other units, which take no prefixes:
//!
//! | Name    | Meaning                      | In SI base units          |
//! |---------|------------------------------|---------------------------|
//! | `tonne` | metric tonne                 | 1000 kg                   |
//! | `min`   | minute                       | 60 s                      |
//! | `h`     | hour                         | 3600 s                    |
//! | `km/h`  | kilometre per hour (whole run) | 1/3.6 m/s               |
//! | `deg`   | degree                       | pi/180 rad                |
//! | `rev`   | revolution                   | 1 cycle                   |
//! | `cycle` | cycle                        | 1 cycle                   |
//! | `rpm`   | revolutions per minute       | 1/60 cycle/s              |
//! | `r/min` | revolutions per minute (whole run) | 1/60 cycle/s        |
//! | `%`     | percent                      | 0.01                      |
//! | `gn`    | standard gravity             | 9.80665 m/s^2             |
//! | `kgf`   | kilogram-force               | 9.80665 N                 |
//! | `in`    | inch                         | 0.0254 m                  |
//! | `ft`    | foot                         | 0.3048 m                  |
//! | `lbf`   | pound-force                  | 4.4482216152605 N         |
//! | `lb`    | pound, as a force (US textbooks) | 4.4482216152605 N     |
//! | `lbm`   | pound-mass                   | 0.45359237 kg             |
//! | `kip`   | kilopound (force)            | 4448.2216152605 N         |
//! | `slug`  | slug                         | 14.5939029372 kg          |
//! | `psi`   | pound-force per square inch  | lbf/in^2 = 6894.757... Pa |
//! | `ksi`   | kilo-psi                     | 1000 psi                  |
//! | `mph`   | mile per hour                | 0.44704 m/s               |
//!
//! # Grammar of a run
//!
//! The whole run is looked up first (`r/min`, `km/h`). Otherwise it is read
//! as products and quotients of table units, left to right: `a/b*c` means
//! `(a/b)*c`. Each factor is `NAME` or `NAME^EXP`, where `EXP` is an
//! integer with an optional leading `-` (`m^-1`) or a parenthesised
//! fraction `(p/q)` with an optional `-` inside (`m^(1/2)`, `s^(-3/2)`). A
//! prefix binds into its unit before the exponent: `cm^4` is `(cm)^4`.
//! Parentheses are only for exponents: write `N*s/m/rad`, not
//! `N*s/(m*rad)`. A leading `1` is allowed as a numerator (`1/s`).
//!
//! Exact names win over prefix + name: `min` is a minute, `mm` a
//! millimetre, `ms` a millisecond, `h` an hour. `t` is not a unit (it is
//! the language's time variable).

use std::f64::consts::PI;

use super::dimension::Dim;
use super::quantity::Quantity;
use super::ratio::Ratio;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// `part` is the factor that failed (`k` in `mm*k`).
    #[error("unknown unit `{run}`")]
    Unknown { run: String, part: String },
    #[error("malformed unit `{run}`")]
    Malformed { run: String, reason: String },
    #[error("dimension mismatch: expected {expected}, found {found}")]
    Mismatch { expected: Dim, found: Dim },
}

struct Entry {
    name: &'static str,
    /// Size in SI base units is `factor * 10^pow10`; the decimal part is
    /// kept apart so prefixed units (`mm`, `kg`, `cm^4`) come out as the
    /// correctly rounded power of ten instead of accumulating error.
    factor: f64,
    pow10: i32,
    dim: Dim,
    prefixable: bool,
}

const fn si(name: &'static str, pow10: i32, dim: Dim) -> Entry {
    Entry {
        name,
        factor: 1.0,
        pow10,
        dim,
        prefixable: true,
    }
}

const fn other(name: &'static str, factor: f64, dim: Dim) -> Entry {
    Entry {
        name,
        factor,
        pow10: 0,
        dim,
        prefixable: false,
    }
}

const LBF: f64 = 4.4482216152605;
const INCH: f64 = 0.0254;
const GN: f64 = 9.80665;
const PSI: f64 = LBF / (INCH * INCH);

const PRESSURE: Dim = Dim::new(1, -1, -2, 0);
const ENERGY: Dim = Dim::new(1, 2, -2, 0);
const POWER: Dim = Dim::new(1, 2, -3, 0);
const VELOCITY: Dim = Dim::new(0, 1, -1, 0);
const ACCEL: Dim = Dim::new(0, 1, -2, 0);
const FREQUENCY: Dim = Dim::with_cycle(0, 0, -1, 0, 1);

const TABLE: &[Entry] = &[
    si("m", 0, Dim::LENGTH),
    si("g", -3, Dim::MASS),
    si("s", 0, Dim::TIME),
    si("N", 0, Dim::FORCE),
    si("Pa", 0, PRESSURE),
    si("J", 0, ENERGY),
    si("W", 0, POWER),
    si("Hz", 0, FREQUENCY),
    si("rad", 0, Dim::RADIAN),
    other("tonne", 1000.0, Dim::MASS),
    other("min", 60.0, Dim::TIME),
    other("h", 3600.0, Dim::TIME),
    other("deg", PI / 180.0, Dim::RADIAN),
    other("rev", 1.0, Dim::CYCLE),
    other("cycle", 1.0, Dim::CYCLE),
    other("rpm", 1.0 / 60.0, FREQUENCY),
    other("%", 0.01, Dim::NONE),
    other("gn", GN, ACCEL),
    other("kgf", GN, Dim::FORCE),
    other("in", INCH, Dim::LENGTH),
    other("ft", 0.3048, Dim::LENGTH),
    other("lbf", LBF, Dim::FORCE),
    other("lb", LBF, Dim::FORCE),
    other("lbm", 0.45359237, Dim::MASS),
    other("kip", 1000.0 * LBF, Dim::FORCE),
    other("slug", 14.5939029372, Dim::MASS),
    other("psi", PSI, PRESSURE),
    other("ksi", 1000.0 * PSI, PRESSURE),
    other("mph", 0.44704, VELOCITY),
];

/// Runs that are only valid as a whole (`r` alone is not a unit).
const WHOLE_RUNS: &[Entry] = &[
    other("r/min", 1.0 / 60.0, FREQUENCY),
    other("km/h", 1.0 / 3.6, VELOCITY),
];

const PREFIXES: &[(&str, i32)] = &[
    ("G", 9),
    ("M", 6),
    ("k", 3),
    ("c", -2),
    ("m", -3),
    ("u", -6),
    ("n", -9),
];

/// Correctly rounded `10^n`; `powi` would accumulate rounding error for
/// negative exponents.
fn pow10(n: i32) -> f64 {
    format!("1e{n}")
        .parse::<f64>()
        .unwrap_or_else(|_| 10f64.powi(n))
}

struct Factor {
    factor: f64,
    pow10: i32,
    dim: Dim,
}

fn lookup(name: &str, first: bool) -> Option<Factor> {
    if first && name == "1" {
        return Some(Factor {
            factor: 1.0,
            pow10: 0,
            dim: Dim::NONE,
        });
    }
    if let Some(e) = TABLE.iter().find(|e| e.name == name) {
        return Some(Factor {
            factor: e.factor,
            pow10: e.pow10,
            dim: e.dim,
        });
    }
    PREFIXES.iter().find_map(|&(p, exp)| {
        let rest = name.strip_prefix(p)?;
        let e = TABLE.iter().find(|e| e.prefixable && e.name == rest)?;
        Some(Factor {
            factor: e.factor,
            pow10: e.pow10 + exp,
            dim: e.dim,
        })
    })
}

struct Parser<'a> {
    run: &'a str,
    pos: usize,
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<char> {
        self.run[self.pos..].chars().next()
    }

    fn bump(&mut self) -> Option<char> {
        let c = self.peek()?;
        self.pos += c.len_utf8();
        Some(c)
    }

    fn take_while(&mut self, f: impl Fn(char) -> bool) -> &'a str {
        let start = self.pos;
        while let Some(c) = self.peek() {
            if !f(c) {
                break;
            }
            self.pos += c.len_utf8();
        }
        &self.run[start..self.pos]
    }

    fn malformed(&self, reason: impl Into<String>) -> UnitError {
        UnitError::Malformed {
            run: self.run.to_string(),
            reason: reason.into(),
        }
    }

    fn paren_error(&self) -> UnitError {
        self.malformed(
            "parentheses are only allowed around exponents, as in m^(1/2); \
             write N*s/m/rad, not N*s/(m*rad)",
        )
    }

    fn int(&self, text: &str) -> Result<i32, UnitError> {
        let digits = text.strip_prefix('-').unwrap_or(text);
        if digits.is_empty() || !digits.chars().all(|c| c.is_ascii_digit()) {
            return Err(self.malformed(format!("bad exponent `{text}`")));
        }
        text.parse::<i32>()
            .map_err(|_| self.malformed(format!("exponent `{text}` is too large")))
    }

    /// Called just after `^`.
    fn exponent(&mut self) -> Result<Ratio, UnitError> {
        if self.peek() == Some('(') {
            self.bump();
            let inner = self.take_while(|c| c != ')');
            if self.bump() != Some(')') {
                return Err(self.malformed("unclosed `(` in exponent"));
            }
            let (p, q) = match inner.split_once('/') {
                Some((p, q)) => (self.int(p)?, self.int(q)?),
                None => (self.int(inner)?, 1),
            };
            Ratio::new(p, q).ok_or_else(|| self.malformed("zero denominator in exponent"))
        } else {
            let start = self.pos;
            if self.peek() == Some('-') {
                self.bump();
            }
            self.take_while(|c| c.is_ascii_digit());
            let text = &self.run[start..self.pos];
            self.int(text).map(Ratio::int)
        }
    }
}

/// Parse one unit run (the characters right after a number, e.g. `kN/m`,
/// `N*m/rad`, `kg*m^2`, `m^-1`, `m^(1/2)`, `%`, `r/min`, `km/h`,
/// `N*s/m/rad`). Returns the size of one such unit in SI base units with
/// its dimension: `mm` is `{0.001, LENGTH}`, `Hz` is `{1, cycle/s}`,
/// `rpm` is `{1/60, cycle/s}`. See the module docs for the grammar.
pub fn parse_unit(run: &str) -> Result<Quantity, UnitError> {
    if let Some(e) = WHOLE_RUNS.iter().find(|e| e.name == run) {
        return Ok(Quantity::new(e.factor * pow10(e.pow10), e.dim));
    }
    let mut p = Parser { run, pos: 0 };
    if run.is_empty() {
        return Err(p.malformed("empty unit"));
    }

    let mut factor = 1.0f64;
    let mut dec = 0i32;
    let mut dim = Dim::NONE;
    let mut divide = false;
    let mut first = true;
    loop {
        let name =
            p.take_while(|c| !matches!(c, '*' | '/' | '^' | '(' | ')') && !c.is_whitespace());
        if name.is_empty() {
            return Err(match p.peek() {
                Some('(' | ')') => p.paren_error(),
                None => p.malformed("missing unit after the last operator"),
                Some(c) => p.malformed(format!("expected a unit name before `{c}`")),
            });
        }
        let exp = if p.peek() == Some('^') {
            p.bump();
            p.exponent()?
        } else {
            Ratio::ONE
        };
        let f = lookup(name, first).ok_or_else(|| UnitError::Unknown {
            run: run.to_string(),
            part: name.to_string(),
        })?;

        let (f_value, f_dec) = if exp.is_integer() {
            (f.factor.powi(exp.num()), f.pow10.saturating_mul(exp.num()))
        } else {
            ((f.factor * pow10(f.pow10)).powf(exp.to_f64()), 0)
        };
        let f_dim = f.dim.pow(exp);
        if divide {
            factor /= f_value;
            dec = dec.saturating_sub(f_dec);
            dim = dim.div(f_dim);
        } else {
            factor *= f_value;
            dec = dec.saturating_add(f_dec);
            dim = dim.mul(f_dim);
        }

        match p.bump() {
            None => break,
            Some('*') => divide = false,
            Some('/') => divide = true,
            Some('(' | ')') => return Err(p.paren_error()),
            Some(c) => return Err(p.malformed(format!("unexpected `{c}`"))),
        }
        first = false;
    }
    Ok(Quantity::new(factor * pow10(dec), dim))
}

/// Every name of the closed unit table, for "did you mean" suggestions and
/// the docs: the plain names, the whole-run names, and `kg` (a prefixed
/// name, but the one engineers reach for first).
pub fn unit_names() -> Vec<&'static str> {
    let mut names: Vec<&'static str> = TABLE.iter().map(|e| e.name).collect();
    names.extend(WHOLE_RUNS.iter().map(|e| e.name));
    names.push("kg");
    names
}

/// The whole run is a valid unit.
pub fn is_unit(name: &str) -> bool {
    parse_unit(name).is_ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
    }

    fn check(run: &str, value: f64, dim: Dim) {
        let q = parse_unit(run).unwrap_or_else(|e| panic!("{run}: {e}"));
        assert!(close(q.value, value), "{run}: {} != {value}", q.value);
        assert_eq!(q.dim, dim, "{run}");
    }

    #[test]
    fn every_table_entry() {
        let hz = Dim::with_cycle(0, 0, -1, 0, 1);
        let cases: &[(&str, f64, Dim)] = &[
            ("m", 1.0, Dim::LENGTH),
            ("g", 1e-3, Dim::MASS),
            ("s", 1.0, Dim::TIME),
            ("N", 1.0, Dim::FORCE),
            ("Pa", 1.0, Dim::new(1, -1, -2, 0)),
            ("J", 1.0, Dim::new(1, 2, -2, 0)),
            ("W", 1.0, Dim::new(1, 2, -3, 0)),
            ("Hz", 1.0, hz),
            ("rad", 1.0, Dim::RADIAN),
            ("tonne", 1000.0, Dim::MASS),
            ("min", 60.0, Dim::TIME),
            ("h", 3600.0, Dim::TIME),
            ("km/h", 1.0 / 3.6, Dim::new(0, 1, -1, 0)),
            ("deg", PI / 180.0, Dim::RADIAN),
            ("rev", 1.0, Dim::CYCLE),
            ("cycle", 1.0, Dim::CYCLE),
            ("rpm", 1.0 / 60.0, hz),
            ("r/min", 1.0 / 60.0, hz),
            ("%", 0.01, Dim::NONE),
            ("gn", 9.80665, Dim::new(0, 1, -2, 0)),
            ("kgf", 9.80665, Dim::FORCE),
            ("in", 0.0254, Dim::LENGTH),
            ("ft", 0.3048, Dim::LENGTH),
            ("lbf", 4.4482216152605, Dim::FORCE),
            ("lb", 4.4482216152605, Dim::FORCE),
            ("lbm", 0.45359237, Dim::MASS),
            ("kip", 4448.2216152605, Dim::FORCE),
            ("slug", 14.5939029372, Dim::MASS),
            ("psi", 6894.757293168361, Dim::new(1, -1, -2, 0)),
            ("ksi", 6894757.293168361, Dim::new(1, -1, -2, 0)),
            ("mph", 0.44704, Dim::new(0, 1, -1, 0)),
        ];
        for &(run, value, dim) in cases {
            check(run, value, dim);
        }
        // Every listed name is covered above, so the table and the docs agree.
        for name in unit_names() {
            if name != "kg" {
                assert!(cases.iter().any(|c| c.0 == name), "untested {name}");
            }
        }
    }

    #[test]
    fn prefixes() {
        check("kg", 1.0, Dim::MASS);
        check("mg", 1e-6, Dim::MASS);
        check("Gg", 1e6, Dim::MASS);
        check("mm", 1e-3, Dim::LENGTH);
        check("cm", 1e-2, Dim::LENGTH);
        check("um", 1e-6, Dim::LENGTH);
        check("nm", 1e-9, Dim::LENGTH);
        check("km", 1e3, Dim::LENGTH);
        check("ms", 1e-3, Dim::TIME);
        check("kN", 1e3, Dim::FORCE);
        check("MPa", 1e6, Dim::new(1, -1, -2, 0));
        check("GPa", 1e9, Dim::new(1, -1, -2, 0));
        check("kJ", 1e3, Dim::new(1, 2, -2, 0));
        check("MW", 1e6, Dim::new(1, 2, -3, 0));
        check("kHz", 1e3, Dim::with_cycle(0, 0, -1, 0, 1));
        check("mrad", 1e-3, Dim::RADIAN);
        assert_eq!(parse_unit("mm").unwrap().value, 0.001);
        assert_eq!(parse_unit("kg").unwrap().value, 1.0);
    }

    #[test]
    fn exact_names_win() {
        check("min", 60.0, Dim::TIME);
        check("h", 3600.0, Dim::TIME);
        check("kgf", 9.80665, Dim::FORCE);
        check("gn", 9.80665, Dim::new(0, 1, -2, 0));
        check("ksi", 6894757.293168361, Dim::new(1, -1, -2, 0));
    }

    #[test]
    fn no_prefix_on_other_units() {
        for run in ["kmin", "kpsi", "mdeg", "krpm", "kft", "hm", "dm", "t", "r"] {
            assert!(!is_unit(run), "{run}");
        }
    }

    #[test]
    fn compound_runs() {
        check("kN/m", 1e3, Dim::new(1, 0, -2, 0));
        check("N*m/rad", 1.0, Dim::new(1, 2, -2, -1));
        check("kg*m^2", 1.0, Dim::new(1, 2, 0, 0));
        check("cm^4", 1e-8, Dim::new(0, 4, 0, 0));
        assert_eq!(parse_unit("cm^4").unwrap().value, 1e-8);
        check("m^-1", 1.0, Dim::new(0, -1, 0, 0));
        check("mm^-1", 1e3, Dim::new(0, -1, 0, 0));
        let half = Ratio::new(1, 2).unwrap();
        check("s^(1/2)", 1.0, Dim::TIME.pow(half));
        check("ms^(1/2)", 1e-3f64.sqrt(), Dim::TIME.pow(half));
        check("m^(-3/2)", 1.0, Dim::LENGTH.pow(Ratio::new(-3, 2).unwrap()));
        check("m^(2)", 1.0, Dim::new(0, 2, 0, 0));
        check("N*s/m/rad", 1.0, Dim::new(1, 0, -1, -1));
        check("N*m*s/rad", 1.0, Dim::new(1, 2, -1, -1));
        // Left to right: a/b*c = (a/b)*c.
        check("m/s*kg", 1.0, Dim::new(1, 1, -1, 0));
        check("km/h", 1.0 / 3.6, Dim::new(0, 1, -1, 0));
        check("km/min", 1000.0 / 60.0, Dim::new(0, 1, -1, 0));
        check("1/s", 1.0, Dim::new(0, 0, -1, 0));
        check("lbf/in", 4.4482216152605 / 0.0254, Dim::new(1, 0, -2, 0));
        check("g/cm^3", 1000.0, Dim::new(1, -3, 0, 0));
        check("rpm/s", 1.0 / 60.0, Dim::with_cycle(0, 0, -2, 0, 1));
        check("%/s", 0.01, Dim::new(0, 0, -1, 0));
        check("rad/s^2", 1.0, Dim::new(0, 0, -2, 1));
        check("m^0", 1.0, Dim::NONE);
    }

    #[test]
    fn unknown_parts() {
        assert_eq!(
            parse_unit("mm*k"),
            Err(UnitError::Unknown {
                run: "mm*k".into(),
                part: "k".into()
            })
        );
        let part = |run: &str| match parse_unit(run) {
            Err(UnitError::Unknown { part, .. }) => part,
            other => panic!("{run}: {other:?}"),
        };
        assert_eq!(part("t"), "t");
        assert_eq!(part("kg*m2"), "m2");
        assert_eq!(part("N/foo^2"), "foo");
        assert_eq!(part("m*1"), "1");
        assert_eq!(part("r/s"), "r");
        assert_eq!(part("µm"), "µm");
    }

    #[test]
    fn malformed_runs() {
        for run in [
            "",
            "N*s/(m*rad)",
            "(N)",
            "m(2)",
            "N**m",
            "N/",
            "/s",
            "m^",
            "m^x",
            "m^(1/0)",
            "m^(1/2",
            "m^(a/b)",
            "m^--1",
            "m^1.5",
            "m^99999999999",
            "N m",
            "m)",
        ] {
            assert!(
                matches!(parse_unit(run), Err(UnitError::Malformed { .. })),
                "{run}: {:?}",
                parse_unit(run)
            );
        }
    }

    #[test]
    fn names_and_validity() {
        let names = unit_names();
        for n in ["m", "g", "kg", "Hz", "rpm", "r/min", "km/h", "%", "psi"] {
            assert!(names.contains(&n), "{n}");
            assert!(is_unit(n), "{n}");
        }
        assert!(!names.contains(&"mm"));
        assert!(is_unit("N*m/rad"));
        assert!(!is_unit("N*s/(m*rad)"));
        // Hz stays in cycles until it binds.
        let hz = parse_unit("Hz").unwrap();
        assert!((hz.cycles_to_radians().value - TAU).abs() < 1e-12);
    }

    #[test]
    fn error_messages() {
        let e = parse_unit("mm*k").unwrap_err();
        assert_eq!(e.to_string(), "unknown unit `mm*k`");
        let e = UnitError::Mismatch {
            expected: Dim::new(1, 2, -2, -1),
            found: Dim::new(1, 0, -2, 0),
        };
        assert_eq!(
            e.to_string(),
            "dimension mismatch: expected N*m/rad, found N/m"
        );
    }
}
