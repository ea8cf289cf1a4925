//! Number and unit formatting for text reports.

use super::dimension::Dim;
use super::quantity::Quantity;
use super::ratio::Ratio;

/// Significant-figure formatting: fixed notation for `1e-3 <= |x| < 1e4`
/// with trailing zeros kept (`1.000`, `35.25`, `6750`), otherwise
/// scientific (`1.336e-4`, `4.000e5`). Zero (either sign) prints as `0`,
/// NaN as `NaN`, infinities as `inf` / `-inf`. Exact ties round away from
/// zero (`12345` -> `1.235e4`), as engineers round by hand.
pub fn format_sig(x: f64, sig: usize) -> String {
    if x.is_nan() {
        return "NaN".to_string();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.to_string();
    }
    if x == 0.0 {
        return "0".to_string();
    }
    let sig = sig.max(1);
    let (digits, exp) = round_sig(x.abs(), sig);
    let mut out = String::new();
    if x < 0.0 {
        out.push('-');
    }
    let digit = |i: usize| char::from(b'0' + digits.get(i).copied().unwrap_or(0));
    // The exponent is taken after rounding, so 9999.7 (which rounds to
    // 1.000e4) goes to scientific and 0.00099996 to fixed "0.001000".
    if (-3..4).contains(&exp) {
        if exp >= 0 {
            let int_len = exp as usize + 1;
            out.extend((0..int_len).map(digit));
            if sig > int_len {
                out.push('.');
                out.extend((int_len..sig).map(digit));
            }
        } else {
            out.push_str("0.");
            out.extend(std::iter::repeat_n('0', (-exp - 1) as usize));
            out.extend((0..sig).map(digit));
        }
    } else {
        out.push(digit(0));
        if sig > 1 {
            out.push('.');
            out.extend((1..sig).map(digit));
        }
        out.push_str(&format!("e{exp}"));
    }
    out
}

/// The first `sig` decimal digits of `x > 0`, rounded half away from zero,
/// and the decimal exponent of the first one. std's formatting rounds ties
/// to even, so the digits are taken with plenty of guard digits (std prints
/// exact decimal expansions) and rounded here.
fn round_sig(x: f64, sig: usize) -> (Vec<u8>, i32) {
    let wide = format!("{:.*e}", sig + 40, x);
    let (mantissa, exp) = wide.split_once('e').unwrap_or((wide.as_str(), "0"));
    let mut exp = exp.parse::<i32>().unwrap_or(0);
    let mut digits: Vec<u8> = mantissa
        .bytes()
        .filter(u8::is_ascii_digit)
        .map(|b| b - b'0')
        .collect();
    let round_up = digits.get(sig).is_some_and(|&d| d >= 5);
    digits.truncate(sig);
    if round_up {
        let mut i = digits.len();
        loop {
            if i == 0 {
                // Every digit was 9: 9.999 -> 10.00, one decade up.
                digits.insert(0, 1);
                digits.truncate(sig);
                exp += 1;
                break;
            }
            i -= 1;
            if digits[i] == 9 {
                digits[i] = 0;
            } else {
                digits[i] += 1;
                break;
            }
        }
    }
    (digits, exp)
}

fn d(mass: i32, length: i32, time: i32, rad: i32) -> Dim {
    Dim::new(mass, length, time, rad)
}

/// Names engineers use, checked before the base-unit fallback. Order only
/// matters for readability; each dimension appears once.
fn preferred() -> [(Dim, &'static str); 27] {
    [
        (d(1, 0, 0, 0), "kg"),
        (d(0, 1, 0, 0), "m"),
        (d(0, 0, 1, 0), "s"),
        (d(0, 0, 0, 1), "rad"),
        (Dim::CYCLE, "cycle"),
        (d(1, 1, -2, 0), "N"),
        (d(1, 0, -2, 0), "N/m"),
        (d(1, 2, -2, -1), "N*m/rad"),
        (d(1, 2, -2, 0), "N*m"),
        (d(1, 0, -1, 0), "N*s/m"),
        (d(1, 2, -1, -1), "N*m*s/rad"),
        (d(1, 2, 0, 0), "kg*m^2"),
        (d(1, 1, 0, 0), "kg*m"),
        (d(1, -1, -2, 0), "Pa"),
        (d(0, 0, -1, 1), "rad/s"),
        (d(0, 0, -2, 1), "rad/s^2"),
        (d(0, 1, -1, 0), "m/s"),
        (d(0, 1, -2, 0), "m/s^2"),
        (Dim::with_cycle(0, 0, -1, 0, 1), "Hz"),
        (d(0, 0, -1, 0), "1/s"),
        (d(0, 0, -2, 2), "rad^2/s^2"),
        (d(-1, 0, 2, 0), "m/N"),
        (d(-1, -2, 2, 1), "rad/N/m"),
        (d(1, 1, -1, 0), "N*s"),
        (d(1, 1, -2, -1), "N/rad"),
        (d(1, 2, -3, 0), "W"),
        (d(1, 0, -1, -1), "N*s/m/rad"),
    ]
}

fn push_factor(out: &mut String, name: &str, exp: Ratio) {
    out.push_str(name);
    if exp == Ratio::ONE {
        return;
    }
    if exp.is_integer() {
        out.push('^');
        out.push_str(&exp.to_string());
    } else {
        // Written the way parse_unit reads it back.
        out.push_str(&format!("^({exp})"));
    }
}

/// A readable unit string for a dimension, preferring the names engineers
/// use (`N*m/rad`, `Pa`, `Hz`), else a canonical product of base units,
/// positive exponents first then one `/` per negative one
/// (`kg*m/s^3`, `1/m/s`), so the result parses back with `parse_unit`.
/// Dimensionless is the empty string.
pub fn unit_string(dim: Dim) -> String {
    if dim.is_none() {
        return String::new();
    }
    if let Some((_, name)) = preferred().into_iter().find(|(d, _)| *d == dim) {
        return name.to_string();
    }
    let parts = [
        ("kg", dim.mass),
        ("m", dim.length),
        ("s", dim.time),
        ("rad", dim.rad),
        ("cycle", dim.cycle),
    ];
    let mut out = String::new();
    for &(name, e) in parts.iter().filter(|(_, e)| e.is_positive()) {
        if !out.is_empty() {
            out.push('*');
        }
        push_factor(&mut out, name, e);
    }
    if out.is_empty() {
        out.push('1');
    }
    for &(name, e) in parts.iter().filter(|(_, e)| e.is_negative()) {
        out.push('/');
        push_factor(&mut out, name, -e);
    }
    out
}

/// The SI value (which is the value in `unit_string`'s unit) to 4
/// significant figures, then a space and the unit unless dimensionless:
/// `35.25 rad/s`, `6750 N*m/rad`, `0.3594`.
pub fn format_quantity(q: Quantity) -> String {
    let number = format_sig(q.value, 4);
    let unit = unit_string(q.dim);
    if unit.is_empty() {
        number
    } else {
        format!("{number} {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::super::table::parse_unit;
    use super::*;

    #[test]
    fn sig_figs() {
        let cases: &[(f64, &str)] = &[
            (35.25, "35.25"),
            (0.3594, "0.3594"),
            (1.0, "1.000"),
            (224.2, "224.2"),
            (224.24, "224.2"),
            (6750.0, "6750"),
            (0.0001336, "1.336e-4"),
            (400000.0, "4.000e5"),
            (12345.0, "1.235e4"),
            (-0.1484, "-0.1484"),
            (0.0, "0"),
            (-0.0, "0"),
            (0.001, "0.001000"),
            (9999.7, "1.000e4"),
            (9.9996, "10.00"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
            (f64::NEG_INFINITY, "-inf"),
            (-2.5e-7, "-2.500e-7"),
        ];
        for &(x, want) in cases {
            assert_eq!(format_sig(x, 4), want, "{x}");
        }
        assert_eq!(format_sig(1.23456, 2), "1.2");
        assert_eq!(format_sig(1.23456, 0), "1");
        assert_eq!(format_sig(6750.0, 2), "6800");
        assert_eq!(format_sig(0.125, 2), "0.13");
        assert_eq!(format_sig(-0.125, 2), "-0.13");
        assert_eq!(format_sig(9.96, 2), "10");
        assert_eq!(format_sig(99.96, 3), "100");
        assert_eq!(format_sig(1.0e300, 4), "1.000e300");
        assert_eq!(format_sig(5e-324, 4), "4.941e-324");
        assert_eq!(format_sig(0.1 + 0.2, 4), "0.3000");
    }

    #[test]
    fn preferred_names() {
        let cases: &[(Dim, &str)] = &[
            (Dim::NONE, ""),
            (Dim::MASS, "kg"),
            (Dim::LENGTH, "m"),
            (Dim::TIME, "s"),
            (Dim::RADIAN, "rad"),
            (Dim::FORCE, "N"),
            (d(1, 0, -2, 0), "N/m"),
            (d(1, 2, -2, -1), "N*m/rad"),
            (d(1, 2, -2, 0), "N*m"),
            (d(1, 0, -1, 0), "N*s/m"),
            (d(1, 2, -1, -1), "N*m*s/rad"),
            (d(1, 2, 0, 0), "kg*m^2"),
            (d(1, 1, 0, 0), "kg*m"),
            (d(1, -1, -2, 0), "Pa"),
            (d(0, 0, -1, 1), "rad/s"),
            (d(0, 0, -2, 1), "rad/s^2"),
            (d(0, 1, -1, 0), "m/s"),
            (d(0, 1, -2, 0), "m/s^2"),
            (Dim::with_cycle(0, 0, -1, 0, 1), "Hz"),
            (d(0, 0, -1, 0), "1/s"),
            (d(0, 0, -2, 2), "rad^2/s^2"),
            (d(-1, 0, 2, 0), "m/N"),
            (d(-1, -2, 2, 1), "rad/N/m"),
            (d(1, 1, -1, 0), "N*s"),
            (d(1, 1, -2, -1), "N/rad"),
        ];
        for &(dim, want) in cases {
            assert_eq!(unit_string(dim), want, "{dim:?}");
        }
    }

    #[test]
    fn preferred_names_match_their_dims() {
        for (dim, name) in preferred() {
            assert_eq!(parse_unit(name).unwrap().dim, dim, "{name}");
        }
    }

    #[test]
    fn fallback() {
        assert_eq!(unit_string(d(1, 1, -3, 0)), "kg*m/s^3");
        assert_eq!(unit_string(d(0, -1, -1, 0)), "1/m/s");
        assert_eq!(unit_string(d(0, 4, 0, 0)), "m^4");
        assert_eq!(unit_string(Dim::with_cycle(0, 0, -2, 0, 1)), "cycle/s^2");
        let half = Ratio::new(1, 2).unwrap();
        let s = unit_string(Dim::TIME.pow(half).div(Dim::LENGTH));
        assert_eq!(s, "s^(1/2)/m");
        for dim in [
            d(1, 1, -3, 0),
            d(0, -1, -1, 0),
            d(2, -3, 5, -2),
            Dim::TIME.pow(Ratio::new(-3, 2).unwrap()),
        ] {
            assert_eq!(parse_unit(&unit_string(dim)).unwrap().dim, dim);
        }
    }

    #[test]
    fn quantities() {
        let q = |v: f64, dim: Dim| format_quantity(Quantity::new(v, dim));
        assert_eq!(q(35.25, d(0, 0, -1, 1)), "35.25 rad/s");
        assert_eq!(q(6750.0, d(1, 2, -2, -1)), "6750 N*m/rad");
        assert_eq!(q(0.3594, Dim::NONE), "0.3594");
        assert_eq!(q(2.0e-5, Dim::LENGTH), "2.000e-5 m");
    }
}
