//! Values with dimensions, and the rules for how angle kinds settle.

use std::cmp::Ordering;
use std::f64::consts::TAU;
use std::ops;

use super::dimension::Dim;
use super::ratio::Ratio;
use super::table::UnitError;

/// A value in SI base units. Angle parts stay in their own kind: a
/// quantity in `Hz` holds cycles per second, one in `rad/s` radians per
/// second; conversion between them happens only in `add`/`compare`/`bind`.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct Quantity {
    pub value: f64,
    pub dim: Dim,
}

// The inherent operator-like names are the module's contract (and
// `add`/`sub` are fallible, which `std::ops` cannot express).
#[allow(clippy::should_implement_trait)]
impl Quantity {
    pub fn new(value: f64, dim: Dim) -> Quantity {
        Quantity { value, dim }
    }

    /// Dimensionless.
    pub fn number(v: f64) -> Quantity {
        Quantity::new(v, Dim::NONE)
    }

    pub fn mul(self, o: Quantity) -> Quantity {
        Quantity::new(self.value * o.value, self.dim.mul(o.dim))
    }

    pub fn div(self, o: Quantity) -> Quantity {
        Quantity::new(self.value / o.value, self.dim.div(o.dim))
    }

    pub fn powr(self, p: Ratio) -> Quantity {
        Quantity::new(self.value.powf(p.to_f64()), self.dim.pow(p))
    }

    /// Real powers keep no exact exponent, so only pure numbers may take one.
    pub fn powf_dimensionless(self, p: f64) -> Option<Quantity> {
        if self.dim.is_none() {
            Some(Quantity::number(self.value.powf(p)))
        } else {
            None
        }
    }

    /// Any cycle exponent `e` becomes radian exponent `e`, with the value
    /// scaled by `(2 pi)^e`.
    pub fn cycles_to_radians(self) -> Quantity {
        let e = self.dim.cycle;
        if e.is_zero() {
            return self;
        }
        Quantity::new(
            self.value * TAU.powf(e.to_f64()),
            Dim {
                rad: self.dim.rad + e,
                cycle: Ratio::ZERO,
                ..self.dim
            },
        )
    }

    /// Brings both operands to a common angle kind and checks they are
    /// commensurable; returns both values and the result dimension.
    fn align(self, o: Quantity) -> Result<(f64, f64, Dim), UnitError> {
        let (a, b) = if self.dim.cycle != o.dim.cycle {
            (self.cycles_to_radians(), o.cycles_to_radians())
        } else {
            (self, o)
        };
        // Cycle exponents are equal at this point, so ignoring angles
        // only lets a difference in the radian exponent through.
        if a.dim.same_ignoring_angles(b.dim) {
            Ok((a.value, b.value, a.dim))
        } else {
            Err(UnitError::Mismatch {
                expected: self.dim,
                found: o.dim,
            })
        }
    }

    /// If the operands differ in angle kind, both have their cycles
    /// converted to radians first. The non-angle dims must then be equal;
    /// a difference only in the radian exponent is accepted (angles are
    /// dimensionless in SI) and the result keeps the left operand's dim.
    pub fn add(self, o: Quantity) -> Result<Quantity, UnitError> {
        let (a, b, dim) = self.align(o)?;
        Ok(Quantity::new(a + b, dim))
    }

    pub fn sub(self, o: Quantity) -> Result<Quantity, UnitError> {
        let (a, b, dim) = self.align(o)?;
        Ok(Quantity::new(a - b, dim))
    }

    /// Comparison under the same angle rules as `add`; `Ok(None)` when a
    /// value is NaN.
    pub fn compare(self, o: Quantity) -> Result<Option<Ordering>, UnitError> {
        let (a, b, _) = self.align(o)?;
        Ok(a.partial_cmp(&b))
    }

    pub fn neg(self) -> Quantity {
        Quantity::new(-self.value, self.dim)
    }

    /// Settles the angle exponents when a value binds to a slot:
    /// 1. a positive power of cycles converts to radians (value * (2pi)^p;
    ///    a speed or frequency squared is angular);
    /// 2. a negative power of cycles is dropped as cycles (one over a
    ///    frequency is a period: 1/(50 Hz) binds as 0.02 s);
    /// 3. then the value takes the slot's radian exponent (radians are
    ///    dimensionless: dropped where the slot has none, assumed where it has).
    ///
    /// After that the non-angle dims must equal the slot's, else
    /// `Mismatch { expected: slot, found: original dim }`.
    ///
    /// Returns the SI value in the slot's units (rad for angle slots). A
    /// slot that itself names cycles is treated as its radian equivalent
    /// and the result is expressed back in cycles.
    /// Whether a negative power of cycles is read as a period when bound to `slot`: only
    /// a time slot does (`1/(5 Hz)` is 0.2 s); everywhere else a cycle is 2 pi rad.
    pub fn cycles_are_a_period(self, slot: Dim) -> bool {
        self.dim.cycle.is_negative() && slot == Dim::TIME
    }

    pub fn bind(self, slot: Dim) -> Result<f64, UnitError> {
        let mismatch = UnitError::Mismatch {
            expected: slot,
            found: self.dim,
        };
        let slot_cycles = slot.cycle;
        let slot_rad = slot.rad + slot_cycles;

        let mut value = self.value;
        let mut rad = self.dim.rad;
        let c = self.dim.cycle;
        // A cycle is 2 pi rad, in either power: 1/(100 Hz)^2 in a compliance is
        // 1/(2 pi 100 rad/s)^2. The one exception is a time slot, where s/cycle is a period
        // (`1/(5 Hz)` is 0.2 s), as a user means it.
        if c.is_positive() || (c.is_negative() && !self.cycles_are_a_period(slot)) {
            value *= TAU.powf(c.to_f64());
            rad = rad + c;
        }

        // Radians are dimensionless in SI: once cycles are settled, a value takes the
        // slot's radian exponent (J w^2 in kg*m^2*rad^2/s^2 is a torsional stiffness in
        // N*m/rad). Only the two angle slots that demand a unit check further, where they
        // are bound.
        let _ = (rad, slot_rad);

        if !self.dim.same_ignoring_angles(slot) {
            return Err(mismatch);
        }

        if !slot_cycles.is_zero() {
            value /= TAU.powf(slot_cycles.to_f64());
        }
        Ok(value)
    }
}

impl ops::Mul for Quantity {
    type Output = Quantity;
    fn mul(self, o: Quantity) -> Quantity {
        Quantity::mul(self, o)
    }
}

impl ops::Div for Quantity {
    type Output = Quantity;
    fn div(self, o: Quantity) -> Quantity {
        Quantity::div(self, o)
    }
}

impl ops::Neg for Quantity {
    type Output = Quantity;
    fn neg(self) -> Quantity {
        Quantity::neg(self)
    }
}

#[cfg(test)]
mod tests {
    use super::super::table::parse_unit;
    use super::*;

    fn unit(run: &str) -> Quantity {
        parse_unit(run).unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
    }

    fn rad_s() -> Dim {
        Dim::new(0, 0, -1, 1)
    }

    #[test]
    fn one_over_cycles_is_a_period_in_a_time_slot_and_radians_elsewhere() {
        let tau = std::f64::consts::TAU;
        // 1/(50 Hz) as a duration: 0.02 s.
        let period = Quantity::new(1.0, Dim::NONE).div(Quantity::new(50.0, unit("Hz").dim));
        assert!((period.bind(Dim::TIME).unwrap() - 0.02).abs() < 1e-15);
        // k/(100 Hz)^2 as a mass: k/(2 pi 100)^2 (was k/100^2, (2 pi)^2 too large).
        let hz = unit("Hz");
        let w2 = Quantity::new(100.0, hz.dim).mul(Quantity::new(100.0, hz.dim));
        let k = Quantity::new(4e4, Dim::new(1, 0, -2, 0));
        let m = k.div(w2).bind(Dim::MASS).unwrap();
        assert!((m - 4e4 / (tau * 100.0).powi(2)).abs() < 1e-12 * m);
        // A compliance 4.8/(J (100 Hz)^2) in rad/(N*m).
        let j = Quantity::new(2.0, Dim::new(1, 2, 0, 0));
        let c = Quantity::new(4.8, Dim::NONE).div(j.mul(w2));
        let slot = Dim::new(-1, -2, 2, 1);
        let got = c.bind(slot).unwrap();
        assert!((got - 4.8 / (2.0 * (tau * 100.0).powi(2))).abs() < 1e-12 * got);
    }

    #[test]
    fn rpm_binds_to_rad_per_s() {
        let one_rpm = unit("rpm");
        let v = one_rpm.bind(rad_s()).unwrap();
        assert!(close(v, TAU / 60.0));
        let v = Quantity::number(1200.0).mul(one_rpm).bind(rad_s()).unwrap();
        assert!(close(v, 125.66370614359172));
    }

    #[test]
    fn hz_binds_to_rad_per_s() {
        let v = Quantity::number(50.0)
            .mul(unit("Hz"))
            .bind(rad_s())
            .unwrap();
        assert!(close(v, 314.1592653589793));
    }

    #[test]
    fn period_from_frequency() {
        let f = Quantity::number(50.0).mul(unit("Hz"));
        let v = Quantity::number(1.0).div(f).bind(Dim::TIME).unwrap();
        assert!(close(v, 0.02));
    }

    #[test]
    fn squared_speed_is_angular() {
        let w = Quantity::number(1500.0).mul(unit("rpm"));
        let w2 = w.mul(w);
        let v = w2.bind(Dim::new(0, 0, -2, 2)).unwrap();
        assert!(close(v, (1500.0 * TAU / 60.0).powi(2)));
        // Into a slot without angles the radians are dropped after conversion.
        let v = w2.mul(unit("kg")).bind(Dim::new(1, 0, -2, 0)).unwrap();
        assert!(close(v, (1500.0 * TAU / 60.0).powi(2)));
    }

    #[test]
    fn degrees_to_radians() {
        let v = Quantity::number(30.0)
            .mul(unit("deg"))
            .bind(Dim::RADIAN)
            .unwrap();
        assert!(close(v, 0.5235987755982988));
    }

    #[test]
    fn torsional_stiffness_slot() {
        let slot = Dim::new(1, 2, -2, -1);
        let gj_over_l = Quantity::number(6750.0).mul(unit("N*m"));
        assert!(close(gj_over_l.bind(slot).unwrap(), 6750.0));
        let per_rad = Quantity::number(6750.0).mul(unit("N*m/rad"));
        assert!(close(per_rad.bind(slot).unwrap(), 6750.0));
        let linear = unit("N/m");
        assert_eq!(
            linear.bind(slot),
            Err(UnitError::Mismatch {
                expected: slot,
                found: linear.dim
            })
        );
    }

    #[test]
    fn radians_assumed_and_dropped() {
        let per_s = unit("1/s");
        assert!(close(per_s.bind(rad_s()).unwrap(), 1.0));
        let w = unit("rad/s");
        assert!(close(w.bind(Dim::new(0, 0, -1, 0)).unwrap(), 1.0));
        // Radians are dimensionless: a torsional J w^2 binds to N*m/rad.
        assert!(unit("rad^2/s").bind(rad_s()).is_ok());
        assert!(unit("m").bind(Dim::TIME).is_err());
    }

    #[test]
    fn cycle_slot() {
        let hz = Dim::with_cycle(0, 0, -1, 0, 1);
        let v = Quantity::number(TAU).mul(unit("rad/s")).bind(hz).unwrap();
        assert!(close(v, 1.0));
        assert!(close(unit("Hz").bind(hz).unwrap(), 1.0));
    }

    #[test]
    fn add_mixed_angle_kinds() {
        let sum = unit("rad/s").add(unit("Hz")).unwrap();
        assert!(close(sum.value, 1.0 + TAU));
        assert_eq!(sum.dim, rad_s());
        let hz2 = unit("Hz").add(unit("Hz")).unwrap();
        assert_eq!(hz2.dim, unit("Hz").dim);
        assert!(close(hz2.value, 2.0));
        // Differing only in radians: accepted, keeps the left dim.
        let k = unit("N*m/rad").add(unit("N*m")).unwrap();
        assert_eq!(k.dim, Dim::new(1, 2, -2, -1));
        let d = unit("m").sub(unit("mm")).unwrap();
        assert!(close(d.value, 0.999));
        assert_eq!(
            unit("m").add(unit("s")),
            Err(UnitError::Mismatch {
                expected: Dim::LENGTH,
                found: Dim::TIME
            })
        );
    }

    #[test]
    fn compare() {
        assert_eq!(
            unit("Hz").compare(unit("rad/s")).unwrap(),
            Some(Ordering::Greater)
        );
        assert_eq!(
            unit("m").compare(unit("mm")).unwrap(),
            Some(Ordering::Greater)
        );
        assert!(unit("m").compare(unit("kg")).is_err());
    }

    #[test]
    fn powers() {
        let a = unit("m^2").powr(Ratio::new(1, 2).unwrap());
        assert_eq!(a.dim, Dim::LENGTH);
        assert!(close(a.value, 1.0));
        let n = Quantity::number(4.0).powf_dimensionless(0.5).unwrap();
        assert!(close(n.value, 2.0));
        assert!(unit("m").powf_dimensionless(0.5).is_none());
        let c = Quantity::number(1.0).div(unit("Hz")).cycles_to_radians();
        assert_eq!(c.dim, Dim::new(0, 0, 1, -1));
        assert!(close(c.value, 1.0 / TAU));
        assert_eq!(-unit("m"), Quantity::new(-1.0, Dim::LENGTH));
    }
}
