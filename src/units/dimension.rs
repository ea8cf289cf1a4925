//! Physical dimensions as rational exponents of mass, length, time and the
//! two angle kinds.
//!
//! Radians and cycles are kept apart (rather than folding angles into
//! "dimensionless" as SI does) so that `Hz` and `rad/s` can be told apart
//! and converted with the exact factor 2 pi at the point where it matters.

use std::fmt;
use std::ops;

use super::format::unit_string;
use super::ratio::Ratio;

#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Default)]
pub struct Dim {
    pub mass: Ratio,
    pub length: Ratio,
    pub time: Ratio,
    pub rad: Ratio,
    pub cycle: Ratio,
}

const fn dim5(mass: i32, length: i32, time: i32, rad: i32, cycle: i32) -> Dim {
    Dim {
        mass: Ratio::int(mass),
        length: Ratio::int(length),
        time: Ratio::int(time),
        rad: Ratio::int(rad),
        cycle: Ratio::int(cycle),
    }
}

// The inherent `mul`/`div` names are part of the module's contract; the
// operator traits are implemented as well and delegate to them.
#[allow(clippy::should_implement_trait)]
impl Dim {
    pub const NONE: Dim = dim5(0, 0, 0, 0, 0);
    pub const MASS: Dim = dim5(1, 0, 0, 0, 0);
    pub const LENGTH: Dim = dim5(0, 1, 0, 0, 0);
    pub const TIME: Dim = dim5(0, 0, 1, 0, 0);
    pub const RADIAN: Dim = dim5(0, 0, 0, 1, 0);
    pub const CYCLE: Dim = dim5(0, 0, 0, 0, 1);
    /// Cycles per second.
    pub const HERTZ: Dim = dim5(0, 0, -1, 0, 1);
    /// kg m s^-2
    pub const FORCE: Dim = dim5(1, 1, -2, 0, 0);

    /// Integer convenience constructor; the cycle exponent is 0.
    pub const fn new(mass: i32, length: i32, time: i32, rad: i32) -> Dim {
        dim5(mass, length, time, rad, 0)
    }

    /// Full integer constructor including the cycle exponent.
    pub const fn with_cycle(mass: i32, length: i32, time: i32, rad: i32, cycle: i32) -> Dim {
        dim5(mass, length, time, rad, cycle)
    }

    fn zip(self, o: Dim, f: impl Fn(Ratio, Ratio) -> Ratio) -> Dim {
        Dim {
            mass: f(self.mass, o.mass),
            length: f(self.length, o.length),
            time: f(self.time, o.time),
            rad: f(self.rad, o.rad),
            cycle: f(self.cycle, o.cycle),
        }
    }

    pub fn mul(self, o: Dim) -> Dim {
        self.zip(o, |a, b| a + b)
    }

    pub fn div(self, o: Dim) -> Dim {
        self.zip(o, |a, b| a - b)
    }

    pub fn pow(self, p: Ratio) -> Dim {
        self.zip(Dim::NONE, |a, _| a * p)
    }

    pub fn recip(self) -> Dim {
        self.zip(Dim::NONE, |a, _| -a)
    }

    /// All five exponents zero.
    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }

    /// Radian or cycle exponent nonzero.
    pub fn has_angle(self) -> bool {
        !self.rad.is_zero() || !self.cycle.is_zero()
    }

    pub fn without_angles(self) -> Dim {
        Dim {
            rad: Ratio::ZERO,
            cycle: Ratio::ZERO,
            ..self
        }
    }

    pub fn same_ignoring_angles(self, o: Dim) -> bool {
        self.without_angles() == o.without_angles()
    }
}

impl ops::Mul for Dim {
    type Output = Dim;
    fn mul(self, o: Dim) -> Dim {
        Dim::mul(self, o)
    }
}

impl ops::Div for Dim {
    type Output = Dim;
    fn div(self, o: Dim) -> Dim {
        Dim::div(self, o)
    }
}

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = unit_string(*self);
        if s.is_empty() {
            // An empty string would read badly inside error messages.
            f.write_str("1")
        } else {
            f.write_str(&s)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn algebra() {
        let accel = Dim::LENGTH.div(Dim::TIME).div(Dim::TIME);
        assert_eq!(Dim::MASS.mul(accel), Dim::FORCE);
        assert_eq!(Dim::FORCE, Dim::new(1, 1, -2, 0));
        assert_eq!(Dim::TIME.recip(), Dim::new(0, 0, -1, 0));
        let half = Ratio::new(1, 2).unwrap();
        assert_eq!(Dim::LENGTH.pow(Ratio::int(2)).pow(half), Dim::LENGTH);
        assert_eq!(Dim::LENGTH * Dim::LENGTH / Dim::LENGTH, Dim::LENGTH);
    }

    #[test]
    fn angle_predicates() {
        assert!(Dim::NONE.is_none());
        assert!(!Dim::RADIAN.is_none());
        assert!(Dim::RADIAN.has_angle());
        assert!(Dim::CYCLE.has_angle());
        assert!(!Dim::FORCE.has_angle());
        let hz = Dim::CYCLE.div(Dim::TIME);
        let rad_s = Dim::RADIAN.div(Dim::TIME);
        assert!(hz.same_ignoring_angles(rad_s));
        assert_eq!(hz.without_angles(), Dim::TIME.recip());
        assert!(!hz.same_ignoring_angles(Dim::TIME));
        assert_eq!(Dim::with_cycle(0, 0, -1, 0, 1), hz);
    }

    #[test]
    fn display() {
        assert_eq!(Dim::FORCE.to_string(), "N");
        assert_eq!(Dim::NONE.to_string(), "1");
    }
}
