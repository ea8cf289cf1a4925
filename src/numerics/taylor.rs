//! Truncated Taylor series in one variable (automatic differentiation to a fixed order).
//!
//! A `Jet` holds the normalized Taylor coefficients c_k = f^(k)(t0) / k! of a function
//! about a point, k = 0..ORDER. Arithmetic on jets is arithmetic on the series, cut at
//! ORDER: the recurrences are the standard ones of Taylor-mode differentiation (Griewank and
//! Walther, *Evaluating Derivatives*, 2nd ed., ch. 13, table 13.2). Exact to round-off, with
//! no step size to choose, so a derivative is never a difference across a jump.

/// Coefficients kept: value and four derivatives.
pub const ORDER: usize = 4;
const N: usize = ORDER + 1;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet(pub [f64; N]);

impl Jet {
    pub fn constant(v: f64) -> Jet {
        let mut c = [0.0; N];
        c[0] = v;
        Jet(c)
    }

    /// The independent variable t about t0: t0 + 1 * (t - t0).
    pub fn variable(t0: f64) -> Jet {
        let mut c = [0.0; N];
        c[0] = t0;
        c[1] = 1.0;
        Jet(c)
    }

    /// From derivatives d_k = f^(k)(t0) (missing ones zero).
    pub fn from_derivatives(d: &[f64]) -> Jet {
        let mut c = [0.0; N];
        let mut fact = 1.0;
        for (k, ck) in c.iter_mut().enumerate() {
            if k > 0 {
                fact *= k as f64;
            }
            *ck = d.get(k).copied().unwrap_or(0.0) / fact;
        }
        Jet(c)
    }

    pub fn value(&self) -> f64 {
        self.0[0]
    }

    /// f^(k)(t0), k <= ORDER.
    pub fn derivative(&self, k: usize) -> f64 {
        let fact: f64 = (1..=k).map(|i| i as f64).product();
        self.0.get(k).copied().unwrap_or(0.0) * fact
    }

    /// The jet of f' (its top coefficient is unknown, so zero).
    pub fn differentiated(&self) -> Jet {
        let mut c = [0.0; N];
        for (k, ck) in c.iter_mut().enumerate().take(ORDER) {
            *ck = (k + 1) as f64 * self.0[k + 1];
        }
        Jet(c)
    }

    /// The jet of an antiderivative with value `v0` at t0.
    fn integrated(&self, v0: f64) -> Jet {
        let mut c = [0.0; N];
        c[0] = v0;
        for (k, ck) in c.iter_mut().enumerate().skip(1) {
            *ck = self.0[k - 1] / k as f64;
        }
        Jet(c)
    }

    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|c| c.is_finite())
    }

    pub fn scale(&self, s: f64) -> Jet {
        Jet(self.0.map(|c| c * s))
    }

    pub fn add(&self, o: &Jet) -> Jet {
        let mut c = self.0;
        for (a, b) in c.iter_mut().zip(o.0) {
            *a += b;
        }
        Jet(c)
    }

    pub fn sub(&self, o: &Jet) -> Jet {
        self.add(&o.scale(-1.0))
    }

    pub fn mul(&self, o: &Jet) -> Jet {
        let mut c = [0.0; N];
        for (k, ck) in c.iter_mut().enumerate() {
            *ck = (0..=k).map(|i| self.0[i] * o.0[k - i]).sum();
        }
        Jet(c)
    }

    /// c = a / b: b c = a solved term by term.
    pub fn div(&self, o: &Jet) -> Jet {
        let mut c = [0.0; N];
        for k in 0..N {
            let s: f64 = (1..=k).map(|i| o.0[i] * c[k - i]).sum();
            c[k] = (self.0[k] - s) / o.0[0];
        }
        Jet(c)
    }

    /// e = exp(a): e' = a' e.
    pub fn exp(&self) -> Jet {
        let mut e = [0.0; N];
        e[0] = self.0[0].exp();
        for k in 1..N {
            e[k] = (1..=k)
                .map(|i| i as f64 * self.0[i] * e[k - i])
                .sum::<f64>()
                / k as f64;
        }
        Jet(e)
    }

    /// l = ln(a): a l' = a'.
    pub fn ln(&self) -> Jet {
        let mut l = [0.0; N];
        l[0] = self.0[0].ln();
        for k in 1..N {
            let s: f64 = (1..k).map(|i| i as f64 * l[i] * self.0[k - i]).sum();
            l[k] = (self.0[k] - s / k as f64) / self.0[0];
        }
        Jet(l)
    }

    /// (sin a, cos a): s' = a' c, c' = -a' s.
    pub fn sin_cos(&self) -> (Jet, Jet) {
        let (mut s, mut c) = ([0.0; N], [0.0; N]);
        (s[0], c[0]) = self.0[0].sin_cos();
        for k in 1..N {
            let (mut ss, mut cc) = (0.0, 0.0);
            for i in 1..=k {
                let ia = i as f64 * self.0[i];
                ss += ia * c[k - i];
                cc += ia * s[k - i];
            }
            s[k] = ss / k as f64;
            c[k] = -cc / k as f64;
        }
        (Jet(s), Jet(c))
    }

    /// r = sqrt(a): r r = a.
    pub fn sqrt(&self) -> Jet {
        let mut r = [0.0; N];
        r[0] = self.0[0].sqrt();
        for k in 1..N {
            let s: f64 = (1..k).map(|i| r[i] * r[k - i]).sum();
            r[k] = (self.0[k] - s) / (2.0 * r[0]);
        }
        Jet(r)
    }

    /// a^b. An integer constant exponent by repeated products (a may be negative); a
    /// constant real exponent as exp(b ln a); a varying one likewise.
    pub fn pow(&self, b: &Jet) -> Jet {
        let b_const = b.0[1..].iter().all(|c| *c == 0.0);
        let p = b.0[0];
        if b_const && p.fract() == 0.0 && p.abs() <= 64.0 {
            let mut acc = Jet::constant(1.0);
            for _ in 0..p.abs() as u32 {
                acc = acc.mul(self);
            }
            return if p < 0.0 {
                Jet::constant(1.0).div(&acc)
            } else {
                acc
            };
        }
        if self.0[0] == 0.0 && b_const && p > 0.0 {
            // 0^p with p > 0 non-integer: the value is 0; the derivatives are singular or 0.
            let mut c = [0.0; N];
            c[0] = 0.0;
            for (k, ck) in c.iter_mut().enumerate().skip(1) {
                *ck = if (k as f64) < p { 0.0 } else { f64::NAN };
            }
            return Jet(c);
        }
        b.mul(&self.ln()).exp()
    }

    /// atan2(y = self, x): z' = (x y' - y x') / (x^2 + y^2).
    pub fn atan2(&self, x: &Jet) -> Jet {
        let y = self;
        let num = x.mul(&y.differentiated()).sub(&y.mul(&x.differentiated()));
        let den = x.mul(x).add(&y.mul(y));
        num.div(&den).integrated(y.0[0].atan2(x.0[0]))
    }

    /// The sign of the function just to the right of t0: that of the first nonzero
    /// coefficient (0 for the zero function).
    pub fn right_sign(&self) -> f64 {
        self.0
            .iter()
            .find(|c| **c != 0.0)
            .map_or(0.0, |c| c.signum())
    }

    /// |a|, on the side of t0 where the series has the sign of its first nonzero term.
    pub fn abs(&self) -> Jet {
        if self.right_sign() < 0.0 {
            self.scale(-1.0)
        } else {
            *self
        }
    }

    /// Lexicographic order of the coefficients: which of two functions is smaller just to
    /// the right of t0 (equal values are told apart by their slopes).
    pub fn right_less(&self, o: &Jet) -> bool {
        self.sub(o).right_sign() < 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1.0)
    }

    #[test]
    fn sine_of_a_line_has_its_derivatives() {
        let t = 0.3;
        let w = 25.0;
        let (s, c) = Jet::variable(t).scale(w).sin_cos();
        let x = w * t;
        assert!(close(s.derivative(0), x.sin()));
        assert!(close(s.derivative(1), w * x.cos()));
        assert!(close(s.derivative(2), -w * w * x.sin()));
        assert!(close(s.derivative(3), -w.powi(3) * x.cos()));
        assert!(close(s.derivative(4), w.powi(4) * x.sin()));
        assert!(close(c.derivative(2), -w * w * x.cos()));
    }

    #[test]
    fn exp_ln_sqrt_div_pow_atan2_against_closed_forms() {
        let t0 = 0.7;
        let t = Jet::variable(t0);
        // d^k/dt^k e^(2t) = 2^k e^(2t)
        let e = t.scale(2.0).exp();
        for k in 0..=ORDER {
            assert!(close(
                e.derivative(k),
                2f64.powi(k as i32) * (2.0 * t0).exp()
            ));
        }
        // ln t: 1/t, -1/t^2, 2/t^3, -6/t^4
        let l = t.ln();
        let want = [
            t0.ln(),
            1.0 / t0,
            -1.0 / t0.powi(2),
            2.0 / t0.powi(3),
            -6.0 / t0.powi(4),
        ];
        for (k, w) in want.iter().enumerate() {
            assert!(close(l.derivative(k), *w), "ln {k}");
        }
        // sqrt t: t^-1/2 / 2, -t^-3/2 / 4
        let r = t.sqrt();
        assert!(close(r.derivative(1), 0.5 / t0.sqrt()));
        assert!(close(r.derivative(2), -0.25 * t0.powf(-1.5)));
        // 1/t: -1/t^2, 2/t^3
        let q = Jet::constant(1.0).div(&t);
        assert!(close(q.derivative(2), 2.0 / t0.powi(3)));
        // t^3 by products, t^2.5 by exp(ln)
        let p3 = t.pow(&Jet::constant(3.0));
        assert!(close(p3.derivative(3), 6.0));
        let p = t.pow(&Jet::constant(2.5));
        assert!(close(p.derivative(2), 2.5 * 1.5 * t0.powf(0.5)));
        // atan2(t, 1) = atan t: 1/(1+t^2), -2t/(1+t^2)^2
        let a = t.atan2(&Jet::constant(1.0));
        assert!(close(a.derivative(0), t0.atan()));
        assert!(close(a.derivative(1), 1.0 / (1.0 + t0 * t0)));
        assert!(close(a.derivative(2), -2.0 * t0 / (1.0 + t0 * t0).powi(2)));
    }

    #[test]
    fn abs_and_order_look_to_the_right() {
        // |t - 1| at t = 1: zero value, slope +1 on the right.
        let z = Jet::variable(1.0).sub(&Jet::constant(1.0));
        assert_eq!(z.abs().derivative(1), 1.0);
        assert_eq!(z.scale(-1.0).abs().derivative(1), 1.0);
        assert!(z.scale(-1.0).right_less(&z));
    }
}
