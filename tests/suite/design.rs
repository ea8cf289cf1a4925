//! `analysis design` and `analysis sweep` against closed forms, on models drawn at random:
//! the tuned absorber's smallest mass, an isolator's largest stiffness, the stiffness that
//! puts a natural frequency at a target, the band where an amplitude stays under a limit,
//! and the least damping that keeps a resonance under a limit over a speed range (the
//! reference found by a brute-force scan written here, not by vib).

use vib::analysis::study::design::DesignResult;
use vib::analysis::study::sweep::SweepResult;
use vib::driver::{run_source, Options, Outcome};

/// A small deterministic generator (xorshift), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn run(src: &str) -> Outcome {
    let out = run_source("d.vib", src, None, &Options::default());
    let diags: Vec<String> = out
        .items
        .iter()
        .map(|i| format!("{:?}", i.report))
        .collect();
    assert_eq!(out.errors(), 0, "{src}\n{diags:#?}");
    out
}

fn design(out: &Outcome) -> &DesignResult {
    out.runs
        .iter()
        .find_map(|r| r.result::<DesignResult>())
        .expect("a design result")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn tuned_absorber_smallest_mass_is_f0_over_limit_w2() {
    let mut rng = Rng(0x5eed_0001);
    for case in 0..8 {
        let m1 = rng.range(50.0, 500.0);
        let k1 = rng.range(1e5, 1e6);
        let f0 = rng.range(100.0, 2000.0);
        let w = rng.range(20.0, 80.0);
        let limit = rng.range(1.0, 5.0) * 1e-3;
        // Tuned (k2 = ma w^2), the absorber's amplitude is F0 / k2 (Den Hartog).
        let want = f0 / (limit * w * w);
        let src = format!(
            "let w = {w} rad/s\nlet ma = 10 kg\nmass m1 = {m1} kg\nmass m2 = ma\n\
             spring k1 = {k1} N/m between ground and m1\nspring k2 = ma * w^2 between m1 and m2\n\
             force F = harmonic(amplitude = {f0} N, frequency = w) on m1\nanalysis harmonic\n\
             analysis design {{ vary = ma, from = {} kg, to = {} kg, require = [harmonic.amplitude[m2] <= {limit} m], goal = minimize }}\n",
            want / 20.0,
            want * 30.0
        );
        let out = run(&src);
        let d = design(&out);
        let got = d.value.as_ref().expect("an admissible mass")[0];
        assert!(rel(got, want) < 1e-8, "case {case}: {got} vs {want}");
        assert!(d.verification.iter().all(|c| c.holds), "case {case}");
        assert!(out.runs.iter().all(|r| r.untrusted.is_empty()));
    }
}

#[test]
fn isolator_largest_stiffness_under_a_transmitted_force() {
    let mut rng = Rng(0x5eed_0002);
    for case in 0..8 {
        let m = rng.range(20.0, 400.0);
        let me = rng.range(0.05, 1.0);
        let w = rng.range(50.0, 200.0);
        let f0 = me * w * w;
        let ft = f0 * rng.range(0.05, 0.8);
        // Undamped, above resonance: F_T = F0 k / (m w^2 - k) <= F_T,max.
        let want = ft * m * w * w / (f0 + ft);
        let src = format!(
            "let w = {w} rad/s\nlet k = 1e4 N/m\nmass machine = {m} kg\n\
             spring isolator = k between ground and machine\n\
             force u = unbalance(moment = {me} kg*m, speed = w) on machine\n\
             analysis harmonic {{ frequency = w }}\n\
             analysis design {{ vary = k, from = {} N/m, to = {} N/m, require = [harmonic.transmitted_force <= {ft} N], goal = maximize }}\n",
            want / 50.0,
            m * w * w * 0.999
        );
        let d_out = run(&src);
        let d = design(&d_out);
        let got = d.value.as_ref().expect("an admissible stiffness")[0];
        assert!(rel(got, want) < 1e-8, "case {case}: {got} vs {want}");
        assert_eq!(d.intervals.len(), 1);
        assert!(
            d.intervals[0].lower_bound,
            "case {case}: soft end is the range bound"
        );
    }
}

#[test]
fn solve_puts_a_natural_frequency_at_its_target() {
    let mut rng = Rng(0x5eed_0003);
    for case in 0..6 {
        let m1 = rng.range(1.0, 10.0);
        let m2 = rng.range(1.0, 10.0);
        let k2 = rng.range(100.0, 1000.0);
        let target = rng.range(3.0, 8.0);
        // w1 of ground-k1-m1-k2-m2 equals `target` where det(K - target^2 M) = 0:
        // (k1 + k2 - m1 s)(k2 - m2 s) = k2^2, linear in k1.
        let s = target * target;
        let want = k2 * k2 / (k2 - m2 * s) - k2 + m1 * s;
        if !(want > 0.0 && k2 - m2 * s > 0.0) {
            continue;
        }
        let src = format!(
            "let k1 = 100 N/m\nmass a = {m1} kg\nmass b = {m2} kg\n\
             spring s1 = k1 between ground and a\nspring s2 = {k2} N/m between a and b\n\
             analysis modes\n\
             analysis design {{ vary = k1, from = 1 N/m, to = 1e5 N/m, require = [modes.frequency[1] = {target} rad/s], goal = solve }}\n\
             expect design.count = 1\n"
        );
        let out = run(&src);
        let d = design(&out);
        assert_eq!(d.solutions.len(), 1, "case {case}");
        assert!(
            rel(d.solutions[0][0], want) < 1e-8,
            "case {case}: {:?} vs {want}",
            d.solutions[0]
        );
        assert_eq!(out.failed_expects(), 0);
    }
}

#[test]
fn all_finds_the_band_where_a_two_mass_machine_stays_under_a_limit() {
    // |X1| = F |k2 - m2 w^2| / |(k1 + k2 - m1 w^2)(k2 - m2 w^2) - k2^2|: its crossings of
    // the limit found here by a fine scan and bisection, independently of vib.
    let (m1, m2, k1, k2, f0, lim) = (200.0, 100.0, 4e5, 2.5e5, 500.0, 2e-3);
    let x1 = |w: f64| {
        let s = w * w;
        f0 * (k2 - m2 * s).abs() / ((k1 + k2 - m1 * s) * (k2 - m2 * s) - k2 * k2).abs()
    };
    let cross = |mut a: f64, mut b: f64| {
        let below_a = x1(a) <= lim;
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if (x1(m) <= lim) == below_a {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let (lo, hi) = (cross(35.0, 45.0), cross(55.0, 65.0));
    let src = "let w = 50 rad/s\nmass machine = 200 kg\nmass absorber = 100 kg\n\
        spring k1 = 4e5 N/m between ground and machine\nspring k2 = 2.5e5 N/m between machine and absorber\n\
        force F = harmonic(amplitude = 500 N, frequency = w) on machine\nanalysis harmonic { frequency = w }\n\
        analysis design { vary = w, from = 35 rad/s, to = 65 rad/s, require = [harmonic.amplitude[machine] <= 2 mm], goal = all }\n";
    let out = run(src);
    let d = design(&out);
    assert_eq!(d.intervals.len(), 1);
    assert!(
        rel(d.intervals[0].lower, lo) < 1e-8,
        "{} vs {lo}",
        d.intervals[0].lower
    );
    assert!(
        rel(d.intervals[0].upper, hi) < 1e-8,
        "{} vs {hi}",
        d.intervals[0].upper
    );
}

#[test]
fn least_damping_over_a_speed_range() {
    // X(w) = F / sqrt((k - m w^2)^2 + (c w)^2) <= L for every w in [a, b] around w_n.
    let mut rng = Rng(0x5eed_0004);
    for case in 0..3 {
        let m = rng.range(1.0, 5.0);
        let k = rng.range(1e3, 5e3);
        let wn = (k / m).sqrt();
        let f = rng.range(1.0, 10.0);
        let lim = f / k * rng.range(2.0, 8.0);
        let (a, b) = (0.8 * wn, 1.2 * wn);
        let worst = |c: f64| {
            (0..=20_000)
                .map(|i| a + (b - a) * i as f64 / 20_000.0)
                .map(|w| f / ((k - m * w * w).powi(2) + (c * w).powi(2)).sqrt())
                .fold(0.0f64, f64::max)
        };
        let (mut lo, mut hi) = (0.0, 10.0 * (k * m).sqrt());
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if worst(mid) <= lim {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let src = format!(
            "let w = {wn} rad/s\nlet c = 1 N*s/m\nmass m = {m} kg\nspring s = {k} N/m between ground and m\n\
             damper d = c between ground and m\nforce F = harmonic(amplitude = {f} N, frequency = w) on m\n\
             analysis harmonic {{ frequency = w }}\n\
             analysis design {{ vary = c, from = 0.01 N*s/m, to = {} N*s/m, points = 41, for_points = 21,\n\
               require = [harmonic.amplitude[m] <= {lim} m for w in {a} rad/s .. {b} rad/s], goal = minimize }}\n",
            10.0 * (k * m).sqrt()
        );
        let out = run(&src);
        let d = design(&out);
        let got = d.value.as_ref().expect("a damping")[0];
        // The scan's grid of 20,001 speeds bounds the reference's own error.
        assert!(rel(got, hi) < 1e-5, "case {case}: {got} vs {hi}");
    }
}

#[test]
fn sweep_tabulates_paths_and_expressions() {
    let src = "let k = 100 N/m\nmass m = 1 kg\nspring s = k between ground and m\nanalysis modes\n\
        analysis sweep { vary = k, from = 100 N/m, to = 400 N/m, points = 4, show = [modes.frequency[1], 2 * k] }\n\
        expect sweep.shown[4][1] = 20 rad/s\nexpect sweep.value[2] = 200 N/m\n";
    let out = run(src);
    let s = out
        .runs
        .iter()
        .find_map(|r| r.result::<SweepResult>())
        .expect("a sweep");
    assert_eq!(s.values, vec![100.0, 200.0, 300.0, 400.0]);
    for (x, row) in s.values.iter().zip(&s.rows) {
        let (w, _) = row[0].clone().expect("a frequency");
        assert!(rel(w, x.sqrt()) < 1e-12);
        let (k2, _) = row[1].clone().expect("a value");
        assert!(rel(k2, 2.0 * x) < 1e-12);
    }
    assert_eq!(out.failed_expects(), 0);
}

#[test]
fn a_design_leaves_the_files_own_analyses_alone() {
    // Rule 3: the harmonic analysis reports with the file's stiffness, whatever the design
    // found.
    let src = "let k = 5.2e5 N/m\nlet w = 1200 rpm\nmass machine = 150 kg\nspring isolator = k between ground and machine\n\
        force u = unbalance(moment = 0.45 kg*m, speed = w) on machine\nanalysis harmonic { frequency = w }\n\
        analysis design { vary = k, from = 1e4 N/m, to = 2e6 N/m, require = [harmonic.transmitted_force <= 1000 N], goal = maximize }\n\
        expect harmonic.transmitted_force = 1999 N within 0.1 %\n";
    let out = run(src);
    assert_eq!(out.failed_expects(), 0);
    assert!(design(&out).value.as_ref().expect("a stiffness")[0] < 3e5);
}

fn codes(src: &str) -> Vec<String> {
    let out = run_source("d.vib", src, None, &Options::default());
    out.items.iter().map(|i| i.code.clone()).collect()
}

#[test]
fn design_mistakes_are_diagnostics() {
    let base =
        "let k = 100 N/m\nmass m = 1 kg\nspring s = k between ground and m\nanalysis modes\n";
    let cases = [
        // An element is not a parameter.
        ("analysis design { vary = s, from = 1 N/m, to = 2 N/m, require = [modes.frequency[1] <= 1 rad/s], goal = minimize }", "vib::eval::argument"),
        // No goal.
        ("analysis design { vary = k, from = 1 N/m, to = 2 N/m, require = [modes.frequency[1] <= 1 rad/s] }", "vib::design::setup"),
        // A range with `=`.
        ("let w = 1 rad/s\nanalysis design { vary = k, from = 1 N/m, to = 2 N/m, require = [modes.frequency[1] = 1 rad/s for w in 1 rad/s .. 2 rad/s], goal = solve }", "vib::eval::argument"),
        // From in the wrong unit.
        ("analysis design { vary = k, from = 1 kg, to = 2 N/m, require = [modes.frequency[1] <= 1 rad/s], goal = minimize }", "vib::design::setup"),
        // A goal word that is not one.
        ("analysis design { vary = k, from = 1 N/m, to = 2 N/m, require = [modes.frequency[1] <= 1 rad/s], goal = smallest }", "vib::eval::argument"),
        // A comparison outside `require`.
        ("analysis design { vary = k, from = 1 N/m, to = 2 N/m, show = [modes.frequency[1] <= 1 rad/s], goal = all, require = [modes.frequency[1] <= 1 rad/s] }", "vib::eval::argument"),
    ];
    for (extra, code) in cases {
        let src = format!("{base}{extra}\n");
        let got = codes(&src);
        assert!(got.iter().any(|c| c == code), "{extra}: {got:?}");
    }
    // Nothing admissible: a warning, count 0, and the run still ends.
    let src = format!("{base}analysis design {{ vary = k, from = 1 N/m, to = 2 N/m, require = [modes.frequency[1] >= 100 rad/s], goal = minimize }}\nexpect design.count = 0\n");
    let out = run_source("d.vib", &src, None, &Options::default());
    assert!(out
        .items
        .iter()
        .any(|i| i.code == "vib::analysis::no_solution"));
    assert_eq!(out.failed_expects(), 0);
}

#[test]
fn two_parameter_solve_identifies_both_springs_from_two_frequencies() {
    // Ground - k1 - m1 - k2 - m2: w1, w2 from the 2x2 eigenproblem of the true springs;
    // the design must find the true pair among its solutions, and every solution must
    // reproduce both frequencies.
    let mut rng = Rng(0x5eed_0005);
    for case in 0..3 {
        let (m1, m2) = (rng.range(1.0, 5.0), rng.range(1.0, 5.0));
        let (k1, k2) = (rng.range(200.0, 800.0), rng.range(200.0, 800.0));
        // det([k1 + k2 - m1 s, -k2; -k2, k2 - m2 s]) = 0.
        let (a, b, c) = (m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2);
        let disc = (b * b - 4.0 * a * c).sqrt();
        let (s1, s2) = ((-b - disc) / (2.0 * a), (-b + disc) / (2.0 * a));
        let (w1, w2) = (s1.sqrt(), s2.sqrt());
        let src = format!(
            "let k1 = 100 N/m\nlet k2 = 100 N/m\nmass a = {m1} kg\nmass b = {m2} kg\n\
             spring s1 = k1 between ground and a\nspring s2 = k2 between a and b\nanalysis modes\n\
             analysis design {{ vary = [k1, k2], from = [100 N/m, 100 N/m], to = [1000 N/m, 1000 N/m],\n\
               require = [modes.frequency[1] = {w1} rad/s, modes.frequency[2] = {w2} rad/s], goal = solve }}\n"
        );
        let out = run(&src);
        let d = design(&out);
        assert!(!d.solutions.is_empty(), "case {case}");
        assert!(
            d.solutions
                .iter()
                .any(|s| rel(s[0], k1) < 1e-7 && rel(s[1], k2) < 1e-7),
            "case {case}: {:?} vs {k1}, {k2}",
            d.solutions
        );
        assert!(d.verification.iter().all(|c| c.holds), "case {case}");
    }
}

#[test]
fn two_parameter_minimize_takes_the_best_second_parameter() {
    // s = a + b >= 10 with b <= 4: the least a is 6, where b = 4.
    let src = "let a = 1\nlet b = 1\nlet s = a + b\nmass m = 1 kg\nspring k = 1 N/m between ground and m\nanalysis modes\n\
        analysis design { vary = [a, b], from = [0, 0], to = [20, 4], require = [s >= 10], goal = minimize }\n\
        expect design.value[a] = 6 within 1e-5\nexpect design.value[b] = 4 within 1e-5\n";
    let out = run(src);
    assert_eq!(out.failed_expects(), 0, "{:?}", design(&out).value);
}

#[test]
fn min_max_design_finds_den_hartogs_optimal_absorber_damping() {
    // Minimize the bound L with the damping c free: the smallest L some c keeps frf.max
    // under is the min-max peak, and the best c there the optimal damping. With the
    // absorber tuned to f = 1/(1 + mu), Den Hartog's fixed points bound the peak below by
    // sqrt(1 + 2/mu)/k1 (the optimum sits within 1 % above it) and his optimal damping is
    // zeta = c/(2 m2 w_p) = sqrt(3 mu / (8 (1 + mu)^3)) (an approximation, within 5 %).
    // One mass ratio keeps the debug-build test short; the bound holds for any.
    #[allow(clippy::single_element_loop)]
    for mu in [0.25f64] {
        let (m1, k1) = (100.0f64, 1e5f64);
        let src = format!(
            "let mu = {mu}\nlet m1 = {m1} kg\nlet k1 = {k1} N/m\nlet wa = sqrt(k1 / m1) / (1 + mu)\n\
             let c = 100 N*s/m\nlet L = 1e-4 m/N\nmass machine = m1\nmass absorber = mu * m1\n\
             spring s1 = k1 between ground and machine\nspring s2 = mu * m1 * wa^2 between machine and absorber\n\
             damper d2 = c between machine and absorber\n\
             force F = harmonic(amplitude = 1 N, frequency = 30 rad/s) on machine\n\
             analysis frf {{ input = F, output = machine, from = 20 rad/s, to = 45 rad/s, points = 15 }}\n\
             analysis design {{ vary = [L, c], from = [1e-5 m/N, 10 N*s/m], to = [2e-4 m/N, 2000 N*s/m], points = 7,\n\
               require = [frf.max <= L], goal = minimize, show = [c / (2 * mu * m1 * sqrt(k1 / m1))] }}\n"
        );
        let out = run(&src);
        let d = design(&out);
        let v = d.value.as_ref().expect("an optimum");
        let floor = (1.0 + 2.0 / mu).sqrt() / k1;
        assert!(
            v[0] >= floor * (1.0 - 1e-6) && v[0] <= floor * 1.01,
            "mu {mu}: peak {} vs {floor}",
            v[0]
        );
        let zeta = d.shown[0].1.clone().expect("zeta").0;
        let den_hartog = (3.0 * mu / (8.0 * (1.0 + mu).powi(3))).sqrt();
        assert!(
            rel(zeta, den_hartog) < 0.05,
            "mu {mu}: zeta {zeta} vs {den_hartog}"
        );
    }
}
