//! `analysis harmonic_balance` through the real pipeline: the one-harmonic Duffing curve
//! against its closed form over random oscillators (folds, peak, backbone), many harmonics
//! against long time integrations made outside the project, a linear model against its
//! receptance, the stability against the folds, and the diagnostics of misuse.

use crate::common::{get, run, Lcg};
use vib::driver::{run_source, Options};

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(1e-300),
        "{what}: {a} vs {b} (rel {:.2e})",
        (a - b).abs() / b.abs().max(1e-300)
    );
}

/// The one-harmonic Duffing response m x'' + c x' + k x + k3 x^3 = F sin w t, x = A cos(w t
/// minus a phase): A^2 [(s - m W)^2 + c^2 W] = F^2 with s = k + 3/4 k3 A^2 and W = w^2, a
/// quadratic in W for each A. Its two roots are the curve's two sides, meeting at the peak.
struct Duffing {
    m: f64,
    c: f64,
    k: f64,
    k3: f64,
    f: f64,
}

impl Duffing {
    fn s(&self, a: f64) -> f64 {
        self.k + 0.75 * self.k3 * a * a
    }
    fn disc(&self, a: f64) -> f64 {
        let (m, c, s) = (self.m, self.c, self.s(a));
        let b = 2.0 * m * s - c * c;
        b * b - 4.0 * m * m * (s * s - self.f * self.f / (a * a))
    }
    /// The frequency on side `sign` (+1 the higher) at amplitude a, if real.
    fn w(&self, a: f64, sign: f64) -> Option<f64> {
        let d = self.disc(a);
        if d < 0.0 {
            return None;
        }
        let (m, c, s) = (self.m, self.c, self.s(a));
        let big_w = ((2.0 * m * s - c * c) + sign * d.sqrt()) / (2.0 * m * m);
        (big_w > 0.0).then(|| big_w.sqrt())
    }
    /// The peak: the largest A with a real root (the discriminant's last zero), by bisection
    /// from an amplitude where the roots are real.
    fn peak(&self) -> (f64, f64) {
        let mut lo = 1e-9 * self.f / self.k;
        let mut hi = lo;
        // Steps of 1 %: a softening curve's window of negative discriminant is narrow.
        while self.disc(hi) >= 0.0 {
            assert!(self.s(hi) > 0.0, "the spring gives way before the peak");
            lo = hi;
            hi *= 1.01;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.disc(mid) >= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (m, c, s) = (self.m, self.c, self.s(lo));
        (lo, ((2.0 * m * s - c * c) / (2.0 * m * m)).sqrt())
    }
    /// The folds: the local extrema in A of either side's frequency below the peak, each
    /// located by golden section, as (w, A).
    fn folds(&self) -> Vec<(f64, f64)> {
        let (ap, _) = self.peak();
        let mut out = Vec::new();
        for sign in [1.0, -1.0] {
            let n = 4000;
            let a_of = |i: usize| ap * (i as f64 + 0.5) / n as f64;
            let ws: Vec<Option<f64>> = (0..n).map(|i| self.w(a_of(i), sign)).collect();
            for i in 1..n - 1 {
                let (Some(p), Some(q), Some(r)) = (ws[i - 1], ws[i], ws[i + 1]) else {
                    continue;
                };
                let extremum = (q - p) * (r - q) < 0.0;
                if !extremum {
                    continue;
                }
                let hump = if q > p { 1.0 } else { -1.0 };
                let f = |a: f64| hump * self.w(a, sign).unwrap_or(f64::NAN);
                let g = 0.5 * (5f64.sqrt() - 1.0);
                let (mut lo, mut hi) = (a_of(i - 1), a_of(i + 1));
                for _ in 0..200 {
                    let x1 = hi - g * (hi - lo);
                    let x2 = lo + g * (hi - lo);
                    if f(x1) > f(x2) {
                        hi = x2;
                    } else {
                        lo = x1;
                    }
                }
                let a = 0.5 * (lo + hi);
                out.push((self.w(a, sign).unwrap_or(f64::NAN), a));
            }
        }
        out
    }
}

fn duffing_source(d: &Duffing, from: f64, to: f64, harmonics: usize) -> String {
    format!(
        "mass m = {} kg\nspring s = {} N/m between ground and m {{ cubic = {} N/m^3 }}\n\
         damper c = {} N*s/m between ground and m\n\
         force F = harmonic(amplitude = {} N, frequency = 1 rad/s) on m\n\
         analysis harmonic_balance {{ input = F, output = m, from = {from} rad/s, to = {to} rad/s, harmonics = {harmonics} }}\n",
        d.m, d.k, d.k3, d.c, d.f
    )
}

#[test]
fn one_harmonic_duffing_curves_fold_peak_and_backbone_as_their_closed_form() {
    let mut r = Lcg(14);
    let mut with_folds = 0;
    for case in 0..10 {
        let m = r.uniform(0.5, 3.0);
        let k = r.uniform(500.0, 5000.0);
        let w0 = (k / m).sqrt();
        let zeta = r.uniform(0.01, 0.05);
        let c = 2.0 * zeta * (k * m).sqrt();
        // Half the cases soften (k3 < 0, kept small enough that the spring holds over the
        // motion); the forcing sets a nonlinear shift of 5 to 30 % at the peak.
        let hardening = case % 2 == 0;
        let shift = r.uniform(0.05, 0.3);
        // The linear peak F/(c w0) meets a shift 3/8 k3 A^2 / k = shift (hardening) or the
        // softening equivalent.
        let a_lin: f64 = 1e-2;
        // A softening spring is kept milder, so its curve closes before the spring gives way.
        let k3 = (if hardening { 1.0 } else { -0.4 }) * shift * k / (0.375 * a_lin * a_lin);
        let f = c * w0 * a_lin;
        let d = Duffing { m, c, k, k3, f };
        let (from, to) = (0.5 * w0, 2.0 * w0);
        // The time-integration checks are exercised below; here the closed form alone.
        let src = duffing_source(&d, from, to, 1)
            .replace("harmonics = 1 }", "harmonics = 1, check = false }");
        let out = run(&src);
        let (ap, wp) = d.peak();
        close(get(&out, 0, "peak", &[]), ap, 1e-9, "peak amplitude");
        close(
            get(&out, 0, "peak_frequency", &[]),
            wp,
            1e-7,
            "peak frequency",
        );
        // The one-harmonic backbone: w^2 = s(A)/m.
        close(
            get(&out, 0, "backbone_frequency", &[]),
            (d.s(ap) / m).sqrt(),
            1e-9,
            "backbone at the peak",
        );
        let folds = d.folds();
        let n_folds = get(&out, 0, "folds", &[]) as usize;
        assert_eq!(n_folds, folds.len(), "case {case}: folds {folds:?}");
        if folds.len() == 2 {
            with_folds += 1;
            let (big, small) = if folds[0].1 > folds[1].1 {
                (folds[0], folds[1])
            } else {
                (folds[1], folds[0])
            };
            // A turning point located to 1e-8 (issue 14).
            close(get(&out, 0, "jump_down", &[]), big.0, 1e-8, "jump down");
            close(get(&out, 0, "jump_up", &[]), small.0, 1e-8, "jump up");
            close(
                get(&out, 0, "jump_down_amplitude", &[]),
                big.1,
                1e-6,
                "A at jump down",
            );
            close(
                get(&out, 0, "jump_up_amplitude", &[]),
                small.1,
                1e-6,
                "A at jump up",
            );
            // Hardening jumps lie above the linear frequency, softening ones below.
            assert_eq!(big.0 > w0, hardening, "case {case}");
        }
    }
    assert!(with_folds >= 6, "only {with_folds} cases had a jump");
}

#[test]
fn nine_harmonics_match_long_integrations_on_both_branches() {
    // x'' + 0.1 x' + x + 0.5 x^3 = 0.3 sin(1.4 t): two stable periodic motions. References:
    // scipy solve_ivp(DOP853, rtol 1e-12, atol 1e-14) over 200-400 forcing periods from
    // (1.0, 2.0) (upper) and (0.1, 0) (lower), the first harmonic of the last period by
    // 4096-point sums; successive periods agree to 1e-13.
    let d = Duffing {
        m: 1.0,
        c: 0.1,
        k: 1.0,
        k3: 0.5,
        f: 0.3,
    };
    // The trace from below lands on 1.4 rad/s on the large branch; from 1.4 rad/s upward it
    // starts on the small one.
    let up = run(&duffing_source(&d, 0.5, 1.4, 9));
    let low = run(&duffing_source(&d, 1.4, 3.0, 9));
    let hb_up = last_amplitude(&up);
    let hb_low = first_amplitude(&low);
    close(hb_up, 1.669665377036, 1e-9, "upper branch");
    close(hb_low, 0.322003773538, 1e-9, "lower branch");
    // The same two, read on one curve through both folds by `amplitude[W][j]` (cubic
    // Hermite between the traced points: within 1e-5 of the integrations).
    let both = run(&duffing_source(&d, 0.5, 3.0, 9));
    let at = |j: usize| {
        let r = &both.runs[0];
        let Some(vib::analysis::Node::Curve(c)) = r.quantities.get("amplitude") else {
            panic!("no amplitude curve");
        };
        c.values_at(1.4)[j]
    };
    close(at(0), 1.669665377036, 1e-5, "upper branch, by the curve");
    close(at(1), 0.322003773538, 1e-5, "lower branch, by the curve");
    // With nine harmonics the time run from the peak's balanced state stays on it.
    let drift = get(&up, 0, "check_drift", &[]);
    assert!(drift < 1e-6, "drift {drift}");
}

fn curve(
    out: &vib::driver::Outcome,
) -> &vib::analysis::nonlinear::harmonic_balance::HarmonicBalanceResult {
    out.runs[0]
        .result::<vib::analysis::nonlinear::harmonic_balance::HarmonicBalanceResult>()
        .expect("a harmonic balance result")
}

fn last_amplitude(out: &vib::driver::Outcome) -> f64 {
    curve(out).points.last().expect("points").amplitude
}

fn first_amplitude(out: &vib::driver::Outcome) -> f64 {
    curve(out).points.first().expect("points").amplitude
}

#[test]
fn a_linear_model_balances_at_its_receptance_with_no_fold() {
    // Two masses, linear: every harmonic but the first stays zero and the curve is the
    // receptance |X2 / F| F of the direct solution.
    let src = "mass m1 = 1 kg\nmass m2 = 2 kg\nspring k1 = 1000 N/m between ground and m1\n\
               spring k2 = 500 N/m between m1 and m2\ndamper c = 4 N*s/m between ground and m2\n\
               force F = harmonic(amplitude = 2 N, frequency = 1 rad/s) on m1\n\
               analysis harmonic_balance { input = F, output = m2, from = 5 rad/s, to = 50 rad/s, harmonics = 3 }\n";
    let out = run(src);
    let r = curve(&out);
    assert!(r.folds.is_empty());
    let (m1, m2, k1, k2, c) = (1.0, 2.0, 1000.0, 500.0, 4.0);
    for p in &r.points {
        let w: f64 = p.w;
        // Z = [[k1 + k2 - m1 w^2, -k2], [-k2, k2 - m2 w^2 + i c w]]; X = Z^-1 [F, 0].
        let (a, b) = (k1 + k2 - m1 * w * w, -k2);
        let (dr, di) = (k2 - m2 * w * w, c * w);
        // det = a (dr + i di) - b^2; X2 = -b F / det.
        let (det_r, det_i) = (a * dr - b * b, a * di);
        let x2 = 2.0 * b.abs() / det_r.hypot(det_i);
        close(p.amplitude, x2, 1e-9, "linear amplitude");
        assert!(p.stable, "a damped linear model is stable at {w}");
    }
}

/// The number of stability changes along a curve, and whether the report notes one away
/// from every fold.
fn stability_changes(out: &vib::driver::Outcome) -> (usize, bool) {
    let r = curve(out);
    let changes = r
        .points
        .windows(2)
        .filter(|w| w[0].stable != w[1].stable)
        .count();
    let away = r.notes.iter().any(|n| n.contains("away from any fold"));
    (changes, away)
}

#[test]
fn stability_changes_at_the_folds_by_hill_and_by_floquet_with_enough_harmonics() {
    let d = Duffing {
        m: 1.0,
        c: 0.1,
        k: 1.0,
        k3: 0.5,
        f: 0.3,
    };
    // Stable, unstable between the folds, stable again: exactly two changes, at the folds.
    // Hill's method lives in the balance, so even one harmonic changes at its folds.
    for harmonics in [1, 5] {
        let out = run(&duffing_source(&d, 0.5, 3.0, harmonics));
        assert_eq!(curve(&out).folds.len(), 2);
        assert_eq!(stability_changes(&out), (2, false), "hill, {harmonics}");
    }
    // The orbit's own Floquet multipliers agree once the harmonics resolve the motion; with
    // one harmonic at this amplitude they do not, and the report says so.
    let floquet = |h: usize| {
        duffing_source(&d, 0.5, 3.0, h).replace(
            &format!("harmonics = {h} }}"),
            &format!("harmonics = {h}, stability = floquet }}"),
        )
    };
    assert_eq!(
        stability_changes(&run(&floquet(5))),
        (2, false),
        "floquet, 5"
    );
    assert!(stability_changes(&run(&floquet(1))).1, "floquet, 1");
}

#[test]
fn harmonic_balance_misuse_is_a_diagnostic() {
    let base = "mass m = 1 kg\nspring s = 1 N/m between ground and m { cubic = 0.5 N/m^3 }\n\
                damper c = 0.1 N*s/m between ground and m\n";
    let cases = [
        (
            "force F = step(amplitude = 1 N, start = 0 s) on m\nanalysis harmonic_balance { input = F, output = m, from = 0.5 rad/s, to = 2 rad/s }",
            "not a harmonic input",
        ),
        (
            "force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = F, output = m, to = 2 rad/s }",
            "needs `from`",
        ),
        (
            "force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = F, output = m, from = 2 rad/s, to = 1 rad/s }",
            "`to` above `from`",
        ),
        (
            "force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = m, output = m, from = 0.5 rad/s, to = 2 rad/s }",
            "names no force or moment",
        ),
        (
            "force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = F, output = m, from = 0.5 rad/s, to = 2 rad/s, harmonics = 2000 }",
            "unknowns",
        ),
        (
            "force F = harmonic(amplitude = 0.1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = F, output = m, from = 0.5 rad/s, to = 2 rad/s, check = false }\nexpect harmonic_balance.amplitude[2 m] = 1 m",
            "indexed by rad/s",
        ),
        (
            "force F = harmonic(amplitude = 0.1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = F, output = m, from = 0.5 rad/s, to = 2 rad/s, check = false }\nexpect harmonic_balance.amplitude = 1 m",
            "index it by a value",
        ),
        (
            "force F = harmonic(amplitude = 0.1 N, frequency = 1 rad/s) on m\nanalysis harmonic_balance { input = F, output = m, from = 0.5 rad/s, to = 2 rad/s, check = false }\nexpect harmonic_balance.amplitude[5 rad/s] = 1 m",
            "no stable point there",
        ),
    ];
    for (tail, needle) in cases {
        let src = format!("{base}{tail}\n");
        let out = run_source("t.vib", &src, None, &Options::default());
        let text: Vec<String> = out
            .items
            .iter()
            .filter(|i| !i.warning)
            .map(|i| format!("{:?}", i.report))
            .collect();
        assert!(
            text.iter().any(|t| t.contains(needle)),
            "{needle}: {text:#?}"
        );
        assert_ne!(vib::cli::code(&out, false, false), 0, "{needle}");
    }
}

#[test]
fn a_chain_tested_once_per_stretch_alternates_at_its_folds() {
    // 10 masses with a hardening spring to ground at the free end, driven through the first
    // mode. 2 harmonics test every point (2 n (2N + 1) = 100 <= 120); 3 harmonics one point
    // per stretch between folds (140).
    let mut src = String::new();
    for i in 1..=10 {
        let from = if i == 1 {
            "ground".to_string()
        } else {
            format!("m{}", i - 1)
        };
        src += &format!("mass m{i} = 1 kg\nspring k{i} = 1000 N/m between {from} and m{i}\n");
        src += &format!("damper c{i} = 0.05 N*s/m between ground and m{i}\n");
    }
    src += "spring kc = 1 N/m between ground and m10 { cubic = 200 N/m^3 }\n";
    src += "force F = harmonic(amplitude = 0.5 N, frequency = 1 rad/s) on m10\n";
    let run_h = |h: usize| {
        run(&format!(
            "{src}analysis harmonic_balance {{ input = F, output = m10, from = 2 rad/s, to = 6 rad/s, harmonics = {h}, check = false }}\n"
        ))
    };
    let (two, three) = (run_h(2), run_h(3));
    let (a, b) = (curve(&two), curve(&three));
    assert!(a
        .notes
        .iter()
        .all(|n| !n.contains("one point of each stretch")));
    assert!(b
        .notes
        .iter()
        .any(|n| n.contains("one point of each stretch")));
    // Tested at every point, the stability changes exactly at the two folds.
    assert_eq!(a.folds.len(), 2);
    assert_eq!(stability_changes(&two), (2, false));
    // Once per stretch: stable, unstable, stable between the two folds, as every point's
    // test finds, the folds within 0.1 % of the two harmonics' ones.
    assert_eq!(b.folds.len(), 2, "{:?}", b.folds);
    for (fa, fb) in a.folds.iter().zip(&b.folds) {
        close(fb.w, fa.w, 1e-3, "fold, 3 vs 2 harmonics");
    }
    let runs: Vec<bool> = b.points.iter().fold(Vec::new(), |mut v, p| {
        if v.last() != Some(&p.stable) {
            v.push(p.stable);
        }
        v
    });
    assert_eq!(runs, vec![true, false, true]);
    close(
        get(&three, 0, "peak", &[]),
        get(&two, 0, "peak", &[]),
        2e-2,
        "peak, 3 vs 2 harmonics",
    );
}

#[test]
fn the_straightforward_expansion_matches_its_closed_form() {
    // m x'' + c x' + k x + k3 x^3 = F sin(W t), damping and nonlinearity first order:
    // x0 = X0 sin W t, X0 = F / (k - m W^2); x1 solves m x1'' + k x1 = -(c x0' + k3 x0^3)
    // = -c W X0 cos W t - k3 X0^3 (3/4 sin W t - 1/4 sin 3 W t), term by term.
    let mut r = Lcg(21);
    for _ in 0..8 {
        let m = r.uniform(0.5, 3.0);
        let k = r.uniform(500.0, 5000.0);
        let w0 = (k / m).sqrt();
        let c = r.uniform(0.5, 5.0);
        let k3 = r.uniform(-1e6, 1e6);
        let f = r.uniform(1.0, 20.0);
        // Away from w0 and w0 / 3, where the expansion's terms are secular (w0 / 2 is not:
        // a cubic makes no second harmonic).
        let big_w = w0 * [0.2, 0.5, 0.8, 1.4][(4.0 * r.next()) as usize % 4];
        let src = format!(
            "mass m = {m} kg\nspring s = {k} N/m between ground and m {{ cubic = {k3} N/m^3 }}\n\
             damper c = {c} N*s/m between ground and m\n\
             force F = harmonic(amplitude = {f} N, frequency = {big_w} rad/s) on m\n\
             analysis harmonic_balance {{ input = F, output = m, from = {} rad/s, to = {} rad/s, check = false }}\n",
            0.9 * big_w,
            1.1 * big_w
        );
        let out = run(&src);
        let x0 = f / (k - m * big_w * big_w);
        close(get(&out, 0, "perturbation_x0_sin", &[]), x0, 1e-12, "x0");
        let d1 = k - m * big_w * big_w;
        let d3 = k - 9.0 * m * big_w * big_w;
        close(
            get(&out, 0, "perturbation_x1_cos", &["1"]),
            -c * big_w * x0 / d1,
            1e-9,
            "x1 cos w t",
        );
        close(
            get(&out, 0, "perturbation_x1_sin", &["1"]),
            -0.75 * k3 * x0.powi(3) / d1,
            1e-9,
            "x1 sin w t",
        );
        close(
            get(&out, 0, "perturbation_x1_sin", &["3"]),
            0.25 * k3 * x0.powi(3) / d3,
            1e-9,
            "x1 sin 3 w t",
        );
    }
}
