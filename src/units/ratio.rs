//! Exact rational numbers for dimension exponents (`m^(1/2)`, `s^-2`).

use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

/// A reduced fraction `num/den` with `den > 0`.
///
/// Fields are private so the normal form (lowest terms, positive
/// denominator) always holds, which lets the derived `Eq`/`Hash` compare
/// values rather than representations.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub struct Ratio {
    num: i32,
    den: i32,
}

// Manual, not derived: a derived default would be 0/0, breaking the
// invariant and making `Ratio::default() != Ratio::ZERO`.
impl Default for Ratio {
    fn default() -> Ratio {
        Ratio::ZERO
    }
}

fn gcd(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        let t = a % b;
        a = b;
        b = t;
    }
    a
}

impl Ratio {
    pub const ZERO: Ratio = Ratio { num: 0, den: 1 };
    pub const ONE: Ratio = Ratio { num: 1, den: 1 };

    /// `None` if `den == 0`.
    pub fn new(num: i32, den: i32) -> Option<Ratio> {
        if den == 0 {
            None
        } else {
            Some(Ratio::from_wide(num as i128, den as i128))
        }
    }

    pub const fn int(n: i32) -> Ratio {
        Ratio { num: n, den: 1 }
    }

    pub fn num(self) -> i32 {
        self.num
    }

    pub fn den(self) -> i32 {
        self.den
    }

    pub fn is_zero(self) -> bool {
        self.num == 0
    }

    pub fn is_positive(self) -> bool {
        self.num > 0
    }

    pub fn is_negative(self) -> bool {
        self.num < 0
    }

    pub fn is_integer(self) -> bool {
        self.den == 1
    }

    pub fn abs(self) -> Ratio {
        if self.num < 0 {
            -self
        } else {
            self
        }
    }

    pub fn to_f64(self) -> f64 {
        self.num as f64 / self.den as f64
    }

    /// Normalizes a wide intermediate. i128 holds every sum/product of two
    /// i32 fractions exactly, so only the final fit into i32 can lose
    /// anything; there we approximate rather than panic, since exponents
    /// that large are nonsense input anyway.
    fn from_wide(num: i128, den: i128) -> Ratio {
        if den == 0 {
            return Ratio::ZERO;
        }
        let (mut num, mut den) = if den < 0 { (-num, -den) } else { (num, den) };
        let g = gcd(num.unsigned_abs(), den.unsigned_abs()) as i128;
        if g > 1 {
            num /= g;
            den /= g;
        }
        // i32::MIN is excluded so that negation can never overflow.
        let limit = i32::MAX as i128;
        if num.abs() > limit || den > limit {
            let scale = num.abs().max(den) / limit + 1;
            num /= scale;
            den = (den / scale).max(1);
            let g = gcd(num.unsigned_abs(), den.unsigned_abs()).max(1) as i128;
            num /= g;
            den /= g;
        }
        Ratio {
            num: num as i32,
            den: den as i32,
        }
    }
}

impl From<i32> for Ratio {
    fn from(n: i32) -> Ratio {
        Ratio::from_wide(n as i128, 1)
    }
}

impl Add for Ratio {
    type Output = Ratio;
    fn add(self, o: Ratio) -> Ratio {
        let (a, b, c, d) = (
            self.num as i128,
            self.den as i128,
            o.num as i128,
            o.den as i128,
        );
        Ratio::from_wide(a * d + c * b, b * d)
    }
}

impl Sub for Ratio {
    type Output = Ratio;
    fn sub(self, o: Ratio) -> Ratio {
        self + (-o)
    }
}

impl Mul for Ratio {
    type Output = Ratio;
    fn mul(self, o: Ratio) -> Ratio {
        Ratio::from_wide(
            self.num as i128 * o.num as i128,
            self.den as i128 * o.den as i128,
        )
    }
}

impl Neg for Ratio {
    type Output = Ratio;
    fn neg(self) -> Ratio {
        Ratio::from_wide(-(self.num as i128), self.den as i128)
    }
}

impl fmt::Display for Ratio {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.den == 1 {
            write!(f, "{}", self.num)
        } else {
            write!(f, "{}/{}", self.num, self.den)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(n: i32, d: i32) -> Ratio {
        Ratio::new(n, d).unwrap()
    }

    #[test]
    fn normalizes() {
        assert_eq!(r(2, 4), r(1, 2));
        assert_eq!(r(1, -2), r(-1, 2));
        assert_eq!(r(-3, -6), r(1, 2));
        assert_eq!(r(0, -5), Ratio::ZERO);
        assert_eq!(r(-1, 2).den(), 2);
        assert_eq!(r(-1, 2).num(), -1);
        assert!(Ratio::new(1, 0).is_none());
        assert_eq!(Ratio::default(), Ratio::ZERO);
    }

    #[test]
    fn arithmetic() {
        assert_eq!(r(1, 2) + r(1, 3), r(5, 6));
        assert_eq!(r(1, 2) - r(1, 2), Ratio::ZERO);
        assert_eq!(r(2, 3) * r(3, 4), r(1, 2));
        assert_eq!(-r(1, 2), r(-1, 2));
        assert_eq!(Ratio::int(3) * r(1, 3), Ratio::ONE);
        assert!((r(1, 4).to_f64() - 0.25).abs() < 1e-15);
    }

    #[test]
    fn predicates() {
        assert!(Ratio::ZERO.is_zero());
        assert!(r(1, 2).is_positive());
        assert!(r(-1, 2).is_negative());
        assert!(!Ratio::ZERO.is_positive() && !Ratio::ZERO.is_negative());
    }

    #[test]
    fn display() {
        assert_eq!(Ratio::int(2).to_string(), "2");
        assert_eq!(Ratio::int(-1).to_string(), "-1");
        assert_eq!(r(1, 2).to_string(), "1/2");
        assert_eq!(r(-1, 2).to_string(), "-1/2");
    }

    #[test]
    fn absurd_sizes_do_not_panic() {
        let big = Ratio::int(i32::MAX);
        let _ = big + big;
        let _ = big * big;
        let _ = -Ratio::int(i32::MIN);
        let _ = Ratio::new(i32::MIN, -1);
        let tiny = r(1, i32::MAX);
        let _ = tiny * tiny;
        let _ = tiny + r(1, i32::MAX - 1);
        assert!((big + big).is_positive());
    }
}
