//! Unit tests of `numerics::period`, each against a closed form or an independent computation.

use super::*;

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn osc(mass: f64, force: &dyn Fn(f64) -> f64, equilibrium: f64) -> Oscillator<'_> {
    Oscillator {
        mass,
        force,
        equilibrium,
    }
}

#[test]
fn gauss_kronrod_rules_are_exact_for_their_degrees() {
    // The Kronrod extension is unique: exactness to degree 22 (Gauss part: 13) pins down
    // every abscissa and weight, so this checks the tabulated constants.
    let x = kronrod_nodes();
    for n in 0..=22 {
        let exact = if n % 2 == 0 {
            2.0 / (n as f64 + 1.0)
        } else {
            0.0
        };
        let kronrod: f64 = (0..15).map(|j| WGK[j.min(14 - j)] * x[j].powi(n)).sum();
        assert!((kronrod - exact).abs() < 1e-15, "K15 degree {n}");
        if n <= 13 {
            let gauss: f64 = (0..4)
                .map(|i| {
                    let xi = XGK[2 * i + 1];
                    let pair = if i == 3 { 1.0 } else { 2.0 };
                    WG[i] * pair * if n % 2 == 0 { xi.powi(n) } else { 0.0 }
                })
                .sum();
            assert!((gauss - exact).abs() < 1e-15, "G7 degree {n}");
        }
        if n <= 14 {
            // The end extrapolation reproduces polynomials of degree 14.
            let at_one: f64 = (0..15).map(|j| END_EXTRAPOLATION[j] * x[j].powi(n)).sum();
            assert!((at_one - 1.0).abs() < 1e-14, "end extrapolation degree {n}");
        }
    }
    let mut f = |x: f64| x.powi(14);
    assert!(gauss_kronrod(&mut f, -1.0, 1.0, 1.0, 1.0).unwrap().error > 1e-6);
}

#[test]
fn error_estimate_bounds_a_kink_or_a_jump_anywhere_in_a_panel() {
    // One panel, the kink (or jump) swept across it: the estimate must cover the error
    // everywhere, the blind ends included.
    let n = 20000;
    let mut worst_kink = f64::INFINITY;
    let mut worst_jump = f64::INFINITY;
    for i in 0..n {
        let c = (i as f64 + 0.5) / n as f64;
        let mut kink = |x: f64| (x - c).abs();
        let r = gauss_kronrod(&mut kink, 0.0, 1.0, c, 1.0 - c).unwrap();
        let exact = 0.5 * (c * c + (1.0 - c) * (1.0 - c));
        worst_kink = worst_kink.min(r.error / (r.value - exact).abs());
        let mut jump = |x: f64| if x < c { 0.0 } else { 1.0 };
        let r = gauss_kronrod(&mut jump, 0.0, 1.0, 0.0, 1.0).unwrap();
        worst_jump = worst_jump.min(r.error / (r.value - (1.0 - c)).abs());
    }
    println!("estimate / error, worst over positions: kink {worst_kink:.3}, jump {worst_jump:.3}");
    assert!(worst_kink > 1.0 && worst_jump > 1.0);
}

#[test]
fn adaptive_quadrature_handles_kinks_and_jumps() {
    let kink = |x: f64| (x - 0.3).abs();
    let q = integrate(kink, -1.0, 1.0, 1e-14, 0.0, 2000).unwrap();
    assert!(q.converged);
    let exact = 0.5 * 1.3 * 1.3 + 0.5 * 0.7 * 0.7;
    println!("kink: error {:e}", rel(q.value, exact));
    assert!(rel(q.value, exact) < 1e-14);
    let jump = |x: f64| if x < 0.123 { 1.0 } else { 2.0 };
    let q = integrate(jump, 0.0, 1.0, 1e-14, 0.0, 2000).unwrap();
    let exact = 0.123 + 2.0 * 0.877;
    println!("jump: error {:e}", rel(q.value, exact));
    assert!(q.converged && rel(q.value, exact) < 1e-14);
}

#[test]
fn elliptic_k_known_values() {
    let cases = [
        (0.0, FRAC_PI_2),
        (1.0 / 2.0_f64.sqrt(), 1.854_074_677_301_371_9),
        (0.99, 3.356_600_523_361_192_3),
    ];
    for (k, exact) in cases {
        let e = rel(elliptic_k(k), exact);
        println!("K({k}) error {e:e}");
        assert!(e < 2e-16 * 4.0, "K({k}) = {} vs {exact}", elliptic_k(k));
    }
    assert_eq!(elliptic_k(1.0), f64::INFINITY);
    assert!(elliptic_k(1.5).is_nan());
    assert!(elliptic_k(f64::NAN).is_nan());
}

// 1.
#[test]
fn linear_spring_is_isochronous() {
    let (m, k) = (2.5_f64, 400.0);
    let exact = 2.0 * PI * (m / k).sqrt();
    assert!(rel(linear_period(m, k), exact) < 1e-15);
    let f = move |q: f64| k * q;
    let o = osc(m, &f, 0.0);
    let mut worst = 0.0_f64;
    for a in [1e-9, 1e-3, 0.1, 1.0, 7.0, 1e3] {
        for a in [a, -a] {
            let p = period(&o, a).unwrap();
            worst = worst.max(rel(p.period, exact));
            assert!(rel(p.frequency, (k / m).sqrt()) < 1e-13);
            let (lo, hi) = p.turning_points;
            assert!(rel(lo, -a.abs()) < 1e-14 && rel(hi, a.abs()) < 1e-14);
        }
    }
    println!("linear spring, q_eq = 0: worst relative error {worst:e}");
    assert!(worst < 1e-13);

    // Off the origin F = k (q - q_eq) cancels: the position q = q_eq + y is rounded to
    // eps |q_eq|, which limits the period to about eps |q_eq| / A relative. Large
    // amplitudes are unaffected; a tiny one is refused with its estimate and an error
    // that covers the truth.
    let q_eq = 0.3;
    let f = move |q: f64| k * (q - q_eq);
    let o = osc(m, &f, q_eq);
    let mut worst = 0.0_f64;
    for a in [0.01, 0.1, 1.0, 7.0] {
        for a in [a, -a] {
            worst = worst.max(rel(period(&o, a).unwrap().period, exact));
        }
    }
    println!("linear spring, q_eq = 0.3: worst relative error {worst:e}");
    assert!(worst < 1e-13);
    for a in [1e-4, 1e-6, -1e-8] {
        match period(&o, a) {
            Ok(p) => {
                println!("q_eq = 0.3, A = {a}: error {:e}", rel(p.period, exact));
                assert!(rel(p.period, exact) < PERIOD_TOL);
            }
            Err(PeriodError::NotConverged { estimate, error }) => {
                println!(
                    "q_eq = 0.3, A = {a}: refused, estimate off by {:e}, error estimate {:e}",
                    rel(estimate, exact),
                    error / exact
                );
                assert!((estimate - exact).abs() <= error);
            }
            other => panic!("{a}: {other:?}"),
        }
    }
}

// 2.
#[test]
fn pendulum_against_elliptic_integral() {
    let (m, l, g) = (1.3, 0.7, 9.81);
    let f = move |q: f64| m * g * l * q.sin();
    let o = osc(m * l * l, &f, 0.0);
    let mut worst = 0.0_f64;
    for q0 in [0.1_f64, 1.0, 2.0, 3.0] {
        let exact = 4.0 * (l / g).sqrt() * elliptic_k((0.5 * q0).sin());
        for a in [q0, -q0] {
            let p = period(&o, a).unwrap();
            let e = rel(p.period, exact);
            println!("pendulum q0 = {a}: T = {} error {e:e}", p.period);
            worst = worst.max(e);
            assert!(rel(p.turning_points.0, -q0) < 1e-13);
            assert!(rel(p.turning_points.1, q0) < 1e-13);
        }
    }
    assert!(worst < 1e-11, "{worst:e}");
    // Over the top at pi, and released in the next well: the barrier at pi stops it.
    for (a, s) in [(3.5, PI), (-3.5, -PI), (7.0, PI)] {
        match period(&o, a) {
            Err(PeriodError::BeyondSaddle { saddle }) => {
                assert!((saddle - s).abs() < 1e-14, "{a}: {saddle}")
            }
            other => panic!("{a}: {other:?}"),
        }
    }
}

/// x'' + w0^2 x + eps x^3 = 0 from rest at A: T = 4 K(k) / sqrt(w0^2 + eps A^2),
/// k^2 = eps A^2 / (2 (w0^2 + eps A^2)) (from the energy integral with x = A cos(phi)).
fn duffing_hardening_period(w02: f64, eps: f64, a: f64) -> f64 {
    let s = w02 + eps * a * a;
    4.0 * elliptic_k((eps * a * a / (2.0 * s)).sqrt()) / s.sqrt()
}

// 3.
#[test]
fn hardening_spring_of_the_examples() {
    let f = |q: f64| 1000.0 * q + 4000.0 * q.powi(3);
    let o = osc(20.0, &f, 0.0);
    let p = period(&o, 0.2).unwrap();
    let exact = duffing_hardening_period(50.0, 200.0, 0.2);
    println!(
        "hardening: T = {:.17} (closed form {exact:.17}, error {:e}), linear {:.17}",
        p.period,
        rel(p.period, exact),
        linear_period(20.0, 1000.0)
    );
    assert!(rel(p.period, 0.8398) < 2e-3);
    assert!(rel(p.period, exact) < 1e-12);
    assert!(rel(linear_period(20.0, 1000.0), 0.8886) < 2e-4);
    assert!(rel(p.turning_points.0, -0.2) < 1e-14);
}

// 4.
#[test]
fn softening_duffing_up_to_the_saddle() {
    let f = |x: f64| x - 0.1 * x.powi(3);
    let o = osc(1.0, &f, 0.0);
    // The same energy integral with the opposite sign of eps: T = 4 K(k) / sqrt(1 - r),
    // r = eps A^2 / 2, k^2 = r / (1 - r) (K of a negative parameter, A & S 17.4.17).
    let exact = |a: f64| {
        let r = 0.1 * a * a / 2.0;
        4.0 * elliptic_k((r / (1.0 - r)).sqrt()) / (1.0 - r).sqrt()
    };
    let mut last = 0.0;
    for a in [0.5, 1.0, 2.0, 3.0, 3.1, 3.15, 3.155, 3.16, 3.162] {
        // Near the separatrix the period is ill-conditioned: an energy error is amplified
        // 1.6e3 times at A = 3.155 (1e-4 below the saddle's energy), 1.4e4 times at 3.16,
        // 2.5e5 times at 3.162; with the ulps of E and V(q*) that is past 1e-12, and the
        // honest answer is the estimate with its error.
        let t = match period(&o, a) {
            Ok(p) => {
                let e = rel(p.period, exact(a));
                println!("softening A = {a}: T = {} error {e:e}", p.period);
                assert!(e < 1e-11, "{a}: {e:e}");
                p.period
            }
            Err(PeriodError::NotConverged { estimate, error }) => {
                println!(
                    "softening A = {a}: refused, estimate {estimate} off by {:e}, error \
                     estimate {:e}",
                    rel(estimate, exact(a)),
                    error / estimate
                );
                assert!(a > 3.15, "{a}");
                assert!((estimate - exact(a)).abs() <= error);
                estimate
            }
            other => panic!("{a}: {other:?}"),
        };
        assert!(t > last);
        last = t;
    }
    for a in [3.2, -3.2, 5.0] {
        match period(&o, a) {
            Err(PeriodError::BeyondSaddle { saddle }) => {
                assert!(rel(saddle.abs(), 10.0_f64.sqrt()) < 1e-14);
                assert_eq!(saddle.signum(), a.signum());
            }
            other => panic!("{a}: {other:?}"),
        }
    }
}

/// The time from rest at q0 to the next return to rest on the release side, by RK4 with
/// step dt, the last step cut by bisection at v = 0.
fn rk4_period(f: &dyn Fn(f64) -> f64, m: f64, q0: f64, dt: f64) -> f64 {
    let step = |(q, v): (f64, f64), h: f64| {
        let acc = |q: f64| -f(q) / m;
        let (k1q, k1v) = (v, acc(q));
        let (k2q, k2v) = (v + 0.5 * h * k1v, acc(q + 0.5 * h * k1q));
        let (k3q, k3v) = (v + 0.5 * h * k2v, acc(q + 0.5 * h * k2q));
        let (k4q, k4v) = (v + h * k3v, acc(q + h * k3q));
        (
            q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q),
            v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        )
    };
    // Released on the positive side the velocity first goes negative; the period ends
    // when it comes back from positive through zero.
    let s = q0.signum();
    let mut state = (q0, 0.0);
    let mut t = 0.0;
    let mut half = false;
    loop {
        let next = step(state, dt);
        if !half && s * next.1 > 0.0 && t > 0.0 {
            half = true;
        }
        if half && s * next.1 <= 0.0 {
            let (mut lo, mut hi) = (0.0, dt);
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if s * step(state, mid).1 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return t + 0.5 * (lo + hi);
        }
        state = next;
        t += dt;
    }
}

// 5.
#[test]
fn asymmetric_quadratic_force() {
    let f = |q: f64| q + q * q;
    let v = |q: f64| q * q / 2.0 + q * q * q / 3.0;
    let o = osc(1.0, &f, 0.0);
    for a in [0.3, -0.3] {
        let p = period(&o, a).unwrap();
        let far = if a > 0.0 {
            p.turning_points.0
        } else {
            p.turning_points.1
        };
        assert!(far * a < 0.0);
        let e_v = rel(v(far), v(a));
        let brute = rk4_period(&f, 1.0, a, 1e-3);
        let e_t = rel(p.period, brute);
        println!(
            "quadratic A = {a}: q* = {far}, |V(q*)/V(A) - 1| = {e_v:e}, T = {} vs RK4 {brute}: {e_t:e}",
            p.period
        );
        assert!(e_v < 1e-14);
        assert!(e_t < 1e-10);
    }
    // Over the saddle at -1 (V = 1/6 < V(0.6) = 0.252): it never comes back.
    match period(&o, 0.6) {
        Err(PeriodError::NotPeriodic { saddle: Some(s) }) => assert!((s + 1.0).abs() < 1e-14),
        other => panic!("{other:?}"),
    }
    // Released past the saddle on its own side.
    match period(&o, -1.2) {
        Err(PeriodError::BeyondSaddle { saddle }) => assert!((saddle + 1.0).abs() < 1e-14),
        other => panic!("{other:?}"),
    }
}

// 6.
#[test]
fn gap_spring_dead_zone() {
    let (k, g, m) = (1000.0, 0.01, 1.0);
    let f = move |q: f64| {
        if q > g {
            k * (q - g)
        } else if q < -g {
            k * (q + g)
        } else {
            0.0
        }
    };
    let o = osc(m, &f, 0.0);
    let w = (k / m).sqrt();
    for a in [0.05_f64, -0.05, 0.0101, 0.5] {
        let v_max = w * (a.abs() - g);
        let exact = 4.0 * (g / v_max + FRAC_PI_2 / w);
        let p = period(&o, a).unwrap();
        let e = rel(p.period, exact);
        println!(
            "gap A = {a}: T = {} (closed form {exact}) error {e:e}",
            p.period
        );
        assert!(e < 1e-10, "{a}: {e:e}");
    }
    // At rest inside the gap: nothing moves.
    assert_eq!(period(&o, 0.005), Err(PeriodError::AtEquilibrium));
    assert_eq!(period(&o, -0.01), Err(PeriodError::AtEquilibrium));
}

#[test]
fn asymmetric_gap_spring() {
    // Different stiffnesses beyond the gap on each side: half a harmonic cycle on each
    // side, and two crossings of the gap at the speed sqrt(2E/m).
    let (k1, k2, g, m) = (800.0, 50.0, 0.02, 3.0);
    let f = move |q: f64| {
        if q > g {
            k1 * (q - g)
        } else if q < -g {
            k2 * (q + g)
        } else {
            0.0
        }
    };
    let o = osc(m, &f, 0.0);
    for a in [0.03_f64, 0.2, -0.1, -1.0] {
        let k = if a > 0.0 { k1 } else { k2 };
        let v = (k * (a.abs() - g).powi(2) / m).sqrt();
        let exact = PI * (m / k1).sqrt() + PI * (m / k2).sqrt() + 4.0 * g / v;
        let p = period(&o, a).unwrap();
        let e = rel(p.period, exact);
        println!("asymmetric gap A = {a}: T = {} error {e:e}", p.period);
        assert!(e < 1e-11, "{a}: {e:e}");
    }
}

#[test]
fn a_barrier_on_the_far_side_blocks_or_is_passed_over() {
    // V = q^2/2 + 0.3 exp(-(q+1)^2/0.02): a barrier 0.82 high at q = -1.037, a dip
    // behind it. Released with less energy the motion turns in front of it; with more it
    // runs over it, through the dip, and turns beyond.
    let f = |q: f64| q - 30.0 * (q + 1.0) * (-(q + 1.0).powi(2) / 0.02).exp();
    let v = |q: f64| q * q / 2.0 + 0.3 * (-(q + 1.0).powi(2) / 0.02).exp();
    let o = osc(1.0, &f, 0.0);
    for (a, in_front) in [(1.2, true), (1.4, false)] {
        let p = period(&o, a).unwrap();
        let q_star = p.turning_points.0;
        let brute = rk4_period(&f, 1.0, a, 1e-4);
        let e_t = rel(p.period, brute);
        println!(
            "barrier A = {a}: q* = {q_star}, V error {:e}, T = {} vs RK4 {brute}: {e_t:e}",
            rel(v(q_star), v(a)),
            p.period
        );
        assert_eq!(q_star > -1.037, in_front);
        assert!(rel(v(q_star), v(a)) < 1e-14);
        assert!(e_t < 1e-9);
    }
}

#[test]
fn preloaded_spring_with_a_jump_in_force() {
    // F = k q + F0 sign(q): on each side a harmonic motion about -+F0/k, of amplitude
    // A + b (b = F0/k), reaching q = 0 after arccos(b / (A + b)) / w.
    let (k, f0, m) = (50.0, 3.0, 2.0);
    let f = move |q: f64| {
        k * q
            + if q > 0.0 {
                f0
            } else if q < 0.0 {
                -f0
            } else {
                0.0
            }
    };
    let o = osc(m, &f, 0.0);
    let (w, b) = ((k / m).sqrt(), f0 / k);
    for a in [0.01_f64, 0.3, -2.0] {
        let exact = 4.0 * (b / (a.abs() + b)).acos() / w;
        let p = period(&o, a).unwrap();
        let e = rel(p.period, exact);
        println!("preload A = {a}: T = {} error {e:e}", p.period);
        assert!(e < 1e-10, "{a}: {e:e}");
    }
}

#[test]
fn force_with_a_pole_beyond_the_turning_point() {
    // F = q / (1 - q): V = -q - ln(1 - q) rises without bound towards the pole at q = 1,
    // and the outward steps must not step over it.
    let f = |q: f64| q / (1.0 - q);
    let o = osc(1.0, &f, 0.0);
    let v = |q: f64| -q - (-q).ln_1p();
    let p = period(&o, -5.0).unwrap();
    let q_star = p.turning_points.1;
    let brute = rk4_period(&f, 1.0, -5.0, 2e-5);
    let e_v = rel(v(q_star), v(-5.0));
    let e_t = rel(p.period, brute);
    println!(
        "pole A = -5: q* = {q_star}, V error {e_v:e}, T = {} vs RK4 {brute}: {e_t:e}",
        p.period
    );
    assert!(q_star < 1.0 && q_star > 0.98);
    assert!(e_v < 1e-13);
    assert!(e_t < 1e-9);
    // 1 - q* = 1.6e-8: F there jitters by 1e-8 relative with the rounding of q; the
    // answer is a period or a refusal with its estimate, never a wrong number.
    match period(&o, -20.0) {
        Ok(p) => assert!(p.turning_points.1 < 1.0),
        Err(PeriodError::NotConverged { estimate, error }) => {
            println!("pole A = -20: refused, estimate {estimate} error {error:e}");
            assert!(estimate.is_finite() && error < 1e-6 * estimate);
        }
        other => panic!("{other:?}"),
    }
}

// 7.
#[test]
fn lindstedt_error_shrinks_like_a_to_the_fourth() {
    let f = |q: f64| 1000.0 * q + 4000.0 * q.powi(3);
    let o = osc(20.0, &f, 0.0);
    let (w0, a2, a3) = ((50.0_f64).sqrt(), 0.0, 24000.0 / 6.0 / 20.0);
    let diff = |a: f64| {
        let exact = period(&o, a).unwrap().frequency;
        (lindstedt_frequency(w0, a2, a3, a) - exact) / exact
    };
    // Exact: w / w0 = 1 + 3x/8 - 21x^2/256 + ..., x = a3 A^2 / w0^2 (from the closed form).
    let mut prev: Option<f64> = None;
    for a in [0.04, 0.02, 0.01, 0.005] {
        let d = diff(a);
        let x = a3 * a * a / (w0 * w0);
        println!(
            "Lindstedt A = {a}: relative difference {d:e}, / x^2 = {:.6} (21/256 = {:.6}){}",
            d / (x * x),
            21.0 / 256.0,
            prev.map_or(String::new(), |p| format!(
                ", ratio to the previous {:.4}",
                p / d
            ))
        );
        if let Some(p) = prev {
            assert!((p / d - 16.0).abs() < 1.0, "{}", p / d);
        }
        assert!((d / (x * x) / (21.0 / 256.0) - 1.0).abs() < 0.05);
        prev = Some(d);
    }
}

#[test]
fn lindstedt_quadratic_term() {
    // F = q + q^2: w0 = 1, a2 = 1, a3 = 0. With the release amplitude r the estimate
    // misses +5/18 r^3 (the first harmonic's amplitude is r + r^2/3), which confirms the
    // -5/12 coefficient: a wrong one would leave an r^2 error.
    let f = |q: f64| q + q * q;
    let o = osc(1.0, &f, 0.0);
    for r in [0.02, 0.01, 0.005, -0.005] {
        let exact = period(&o, r).unwrap().frequency;
        let d = (lindstedt_frequency(1.0, 1.0, 0.0, r) - exact) / exact;
        println!(
            "Lindstedt quadratic r = {r}: difference / r^3 = {:.5}",
            d / r.powi(3)
        );
        assert!((d / r.powi(3) / (5.0 / 18.0) - 1.0).abs() < 0.1);
    }
}

#[test]
fn refusals_carry_reasons() {
    let f = |q: f64| q;
    let o = osc(1.0, &f, 0.0);
    assert_eq!(period(&o, 0.0), Err(PeriodError::AtEquilibrium));
    assert_eq!(period(&o, 1e-300), Err(PeriodError::AtEquilibrium));
    let o2 = osc(1.0, &f, 1.0);
    assert_eq!(period(&o2, 1e-13), Err(PeriodError::AtEquilibrium));
    for bad in [f64::NAN, f64::INFINITY] {
        assert!(matches!(period(&o, bad), Err(PeriodError::Argument(_))));
    }
    for m in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            period(&osc(m, &f, 0.0), 1.0),
            Err(PeriodError::Argument(_))
        ));
    }
    let nan_force = |q: f64| if q < -0.5 { f64::NAN } else { q };
    match period(&osc(1.0, &nan_force, 0.0), 1.0) {
        Err(PeriodError::Argument(msg)) => assert!(msg.contains("not finite"), "{msg}"),
        other => panic!("{other:?}"),
    }
    // q_eq at the top of the potential.
    let inverted = |q: f64| -q;
    assert!(matches!(
        period(&osc(1.0, &inverted, 0.0), 1.0),
        Err(PeriodError::Argument(_))
    ));
    // A force that fades: V tends to 1 - no turning point for E >= 1.
    let fading = |q: f64| {
        if q >= 0.0 {
            q
        } else {
            q / (1.0 + q * q).powf(1.5)
        }
    };
    assert_eq!(
        period(&osc(1.0, &fading, 0.0), 2.0),
        Err(PeriodError::NotPeriodic { saddle: None })
    );
    assert!(period(&osc(1.0, &fading, 0.0), 1.0).is_ok());
    for e in [
        PeriodError::AtEquilibrium,
        PeriodError::NotPeriodic { saddle: None },
        PeriodError::NotPeriodic { saddle: Some(1.0) },
        PeriodError::BeyondSaddle { saddle: 1.0 },
        PeriodError::NotConverged {
            estimate: 1.0,
            error: 0.1,
        },
        PeriodError::Argument("x".into()),
    ] {
        assert!(!e.to_string().is_empty());
    }
    // Released exactly on top of the pendulum's saddle: it stays there.
    let pendulum = |q: f64| q.sin();
    match period(&osc(1.0, &pendulum, 0.0), PI) {
        Err(PeriodError::BeyondSaddle { saddle }) => assert_eq!(saddle, PI),
        other => panic!("{other:?}"),
    }
    // A one-sided spring: nothing holds it on the other side.
    let one_sided = |q: f64| if q > 0.0 { q } else { 0.0 };
    assert_eq!(
        period(&osc(1.0, &one_sided, 0.0), 1.0),
        Err(PeriodError::NotPeriodic { saddle: None })
    );
    assert!(linear_period(1.0, -1.0).is_nan());
    assert_eq!(linear_period(1.0, 0.0), f64::INFINITY);
    assert!(lindstedt_frequency(0.0, 0.0, 0.0, 1.0).is_nan());
}
