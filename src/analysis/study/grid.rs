//! The one-dimensional searches a study makes: its grid, bisection of a change between two
//! grid points, and the golden-section search for the worst point of a range.

/// `n` values from `a` to `b`, ends included: evenly spaced, or evenly in log when `log`
/// (both ends positive).
pub fn points(a: f64, b: f64, n: usize, log: bool) -> Vec<f64> {
    if n < 2 {
        return vec![a];
    }
    (0..n)
        .map(|i| {
            if i == n - 1 {
                return b;
            }
            let s = i as f64 / (n - 1) as f64;
            if log {
                (a.ln() + s * (b.ln() - a.ln())).exp()
            } else {
                a + s * (b - a)
            }
        })
        .collect()
}

/// The midpoint of `a` and `b`, geometric when `log`.
fn mid(a: f64, b: f64, log: bool) -> f64 {
    if log && a > 0.0 && b > 0.0 {
        (a * b).sqrt()
    } else {
        0.5 * (a + b)
    }
}

/// Whether `a` and `b` agree to `rel` of their size.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) || a == b
}

/// The end of `test`'s truth next to the change between `good` (where `test` holds) and
/// `bad` (where it does not), to `rel` relative: the point returned holds.
pub fn boundary(
    mut good: f64,
    mut bad: f64,
    log: bool,
    rel: f64,
    mut test: impl FnMut(f64) -> bool,
) -> f64 {
    for _ in 0..200 {
        if close(good, bad, rel) {
            break;
        }
        let m = mid(good, bad, log);
        if m == good || m == bad {
            break;
        }
        if test(m) {
            good = m;
        } else {
            bad = m;
        }
    }
    good
}

/// A root of `f` between `a` and `b`, where `f(a)` and `f(b)` differ in sign, by
/// bisection to `rel` relative (a sign change at a pole is found too; the caller checks
/// `f` there).
pub fn root(
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    log: bool,
    rel: f64,
    mut f: impl FnMut(f64) -> f64,
) -> f64 {
    if fa == 0.0 {
        return a;
    }
    for _ in 0..200 {
        if close(a, b, rel) {
            break;
        }
        let m = mid(a, b, log);
        if m == a || m == b {
            break;
        }
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if fm.is_nan() {
            // No value at the midpoint: narrow from the side that has one.
            b = m;
            continue;
        }
        if (fm < 0.0) == (fa < 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    mid(a, b, log)
}

/// The largest value of `f` on [a, b] near an interior grid maximum, by golden section to
/// `rel` relative in the argument; returns (argument, value).
pub fn golden_max(mut a: f64, mut b: f64, rel: f64, mut f: impl FnMut(f64) -> f64) -> (f64, f64) {
    const R: f64 = 0.618_033_988_749_894_9;
    let mut c = b - R * (b - a);
    let mut d = a + R * (b - a);
    let mut fc = f(c);
    let mut fd = f(d);
    for _ in 0..200 {
        if close(a, b, rel) {
            break;
        }
        if fc >= fd || fd.is_nan() {
            b = d;
            d = c;
            fd = fc;
            c = b - R * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + R * (b - a);
            fd = f(d);
        }
    }
    if fc >= fd {
        (c, fc)
    } else {
        (d, fd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grids_include_their_ends() {
        let g = points(1.0, 1000.0, 4, true);
        assert_eq!(g[0], 1.0);
        assert_eq!(g[3], 1000.0);
        assert!((g[1] - 10.0).abs() < 1e-12);
        let l = points(0.0, 1.0, 5, false);
        assert_eq!(l, vec![0.0, 0.25, 0.5, 0.75, 1.0]);
    }

    #[test]
    fn boundary_keeps_the_holding_end() {
        // x <= sqrt(2) holds.
        let x = boundary(1.0, 2.0, false, 1e-12, |x| x * x <= 2.0);
        assert!(x * x <= 2.0);
        assert!((x - 2f64.sqrt()).abs() < 1e-11);
    }

    #[test]
    fn root_and_golden_section() {
        let r = root(0.0, 2.0, -2.0, false, 1e-13, |x| x * x - 2.0);
        assert!((r - 2f64.sqrt()).abs() < 1e-12);
        let (x, v) = golden_max(0.0, 3.0, 1e-10, |x| -(x - 1.3) * (x - 1.3) + 4.0);
        assert!((x - 1.3).abs() < 1e-6 && (v - 4.0).abs() < 1e-12, "{x} {v}");
    }
}
