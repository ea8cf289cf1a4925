//! Zeros of a function of one variable on an interval, found by sampling and bisection.

/// Every t in (a, b] where `f` changes sign (or is exactly zero) between consecutive samples
/// of a uniform grid of `samples` intervals, refined by bisection to the resolution of f64.
/// A zero that the function touches without crossing, or two crossings inside one sample
/// interval, are not found: the caller states that limit.
pub fn sign_changes(f: &dyn Fn(f64) -> f64, a: f64, b: f64, samples: usize) -> Vec<f64> {
    let mut out = Vec::new();
    if b.is_nan() || a.is_nan() || b <= a || samples == 0 {
        return out;
    }
    let h = (b - a) / samples as f64;
    let mut t0 = a;
    let mut f0 = f(a);
    for i in 1..=samples {
        let t1 = if i == samples { b } else { a + i as f64 * h };
        let f1 = f(t1);
        if f1 == 0.0 {
            out.push(t1);
        } else if f0 != 0.0 && f0.is_finite() && f1.is_finite() && f0.signum() != f1.signum() {
            out.push(bisect(f, t0, f0, t1));
        }
        t0 = t1;
        f0 = f1;
    }
    out
}

/// The crossing in (lo, hi] of a function with sign(f(lo)) = sign(f_lo) != sign(f(hi)): the
/// smallest representable time at which f has left the sign of f_lo (so a jump placed there
/// is a step end on the jump's right side).
fn bisect(f: &dyn Fn(f64) -> f64, mut lo: f64, f_lo: f64, mut hi: f64) -> f64 {
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let fm = f(mid);
        if fm != 0.0 && fm.signum() == f_lo.signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_crossings_and_exact_zeros() {
        let r = sign_changes(&|t| t - 0.1234, 0.0, 2.0, 100);
        assert_eq!(r.len(), 1);
        assert!((r[0] - 0.1234).abs() < 1e-15);
        let r = sign_changes(&|t: f64| (10.0 * t).sin(), 0.0, 1.0, 1000);
        assert_eq!(r.len(), 3);
        for (k, t) in r.iter().enumerate() {
            assert!((t - (k + 1) as f64 * std::f64::consts::PI / 10.0).abs() < 1e-14);
        }
        // A zero on a sample is found once.
        let r = sign_changes(&|t| t - 0.5, 0.0, 1.0, 10);
        assert_eq!(r, vec![0.5]);
    }
}
