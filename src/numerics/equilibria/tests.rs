//! Unit tests of `numerics::equilibria`, each against a closed form or an independent computation.

use super::*;
use std::f64::consts::PI;

/// The positions of 1-D roots that must all be points.
fn points(roots: &[Root]) -> Vec<f64> {
    roots
        .iter()
        .map(|r| match r {
            Root::Point(x) => x[0],
            other => panic!("expected a point, got {other:?}"),
        })
        .collect()
}

fn points2(roots: &[Root]) -> Vec<[f64; 2]> {
    roots
        .iter()
        .map(|r| match r {
            Root::Point(x) => [x[0], x[1]],
            other => panic!("expected a point, got {other:?}"),
        })
        .collect()
}

fn type1(m: f64, c: f64, k: f64) -> EquilibriumType {
    classify(&linearization_eigenvalues(1, &[m], &[c], &[k]).unwrap())
}

/// The same eigenvalues to `tol`, paired by nearness rather than by position: the sort
/// by real part may order values equal to rounding either way.
fn assert_eigs(got: &[(f64, f64)], want: &[(f64, f64)], tol: f64) {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    let mut unused = want.to_vec();
    for g in got {
        let (at, dist) = unused
            .iter()
            .enumerate()
            .map(|(i, w)| (i, (g.0 - w.0).hypot(g.1 - w.1)))
            .min_by(|p, q| p.1.total_cmp(&q.1))
            .unwrap();
        assert!(dist <= tol, "{got:?} vs {want:?}");
        unused.remove(at);
    }
    // Sorted by descending real part, then imaginary part.
    for w in got.windows(2) {
        assert!(
            w[0].0 > w[1].0 || (w[0].0 == w[1].0 && w[0].1 >= w[1].1),
            "{got:?}"
        );
    }
}

#[test]
fn quadratic_spring_center_and_saddle() {
    // x'' + x - x^2 = 0.
    let r = roots_1d(&|x| x - x * x, &|x| 1.0 - 2.0 * x, -3.0, 3.0, STEPS_1D);
    let x = points(&r);
    assert_eq!(x.len(), 2, "{r:?}");
    assert!(x[0].abs() <= 1e-15 && (x[1] - 1.0).abs() <= 1e-15, "{x:?}");
    // K = f'(x) = 1 - 2x.
    assert_eq!(type1(1.0, 0.0, 1.0 - 2.0 * x[0]), EquilibriumType::Center);
    assert_eq!(type1(1.0, 0.0, 1.0 - 2.0 * x[1]), EquilibriumType::Saddle);
    assert_eq!(EquilibriumType::Center.word(), "center");
    assert_eq!(EquilibriumType::Saddle.word(), "saddle");
}

#[test]
fn duffing_double_well() {
    // x'' + 2 zeta x' - x + x^3 = 0; about +-1: y'' + 2 zeta y' + 2 y = 0.
    let f = |x: f64| -x + x * x * x;
    let df = |x: f64| -1.0 + 3.0 * x * x;
    // [-2, 2] puts all three roots on samples, [-2.9, 3.1] none.
    for (a, b) in [(-3.0, 3.0), (-2.0, 2.0), (-2.9, 3.1)] {
        let x = points(&roots_1d(&f, &df, a, b, STEPS_1D));
        assert_eq!(x.len(), 3, "{x:?} on [{a}, {b}]");
        for (xi, want) in x.iter().zip([-1.0, 0.0, 1.0]) {
            assert!((xi - want).abs() <= 1e-15, "{x:?}");
        }
        assert_eq!(type1(1.0, 0.0, df(x[1])), EquilibriumType::Saddle);
        for &xe in &[x[0], x[2]] {
            assert_eq!(type1(1.0, 2.0 * 0.5, df(xe)), EquilibriumType::StableFocus);
            assert_eq!(type1(1.0, 2.0 * 2.0, df(xe)), EquilibriumType::StableNode);
            assert_eq!(type1(1.0, 0.0, df(xe)), EquilibriumType::Center);
        }
    }
    // The node/focus threshold zeta = sqrt 2 is critical damping: a double root -sqrt 2.
    let zeta = 2f64.sqrt();
    let e = linearization_eigenvalues(1, &[1.0], &[2.0 * zeta], &[2.0]).unwrap();
    assert_eq!(e[0], e[1]);
    assert!((e[0].0 + zeta).abs() <= 1e-15 && e[0].1 == 0.0, "{e:?}");
    assert_eq!(classify(&e), EquilibriumType::StableNode);
    assert_eq!(type1(1.0, 2.0 * 1.4, 2.0), EquilibriumType::StableFocus);
    assert_eq!(type1(1.0, 2.0 * 1.42, 2.0), EquilibriumType::StableNode);
    assert_eq!(type1(1.0, -1.0, 2.0), EquilibriumType::UnstableFocus);
    assert_eq!(type1(1.0, -4.0, 2.0), EquilibriumType::UnstableNode);
}

#[test]
fn pendulum_includes_the_inverted_positions_at_the_box_ends() {
    // sin(pi as f64) = 1.2e-16: the f64 nearest pi lies below pi, so the inverted
    // pendulum is a rounded end sample with |f| <= 1e-14 max|f|.
    for steps in [STEPS_1D, 7, 3] {
        let x = points(&roots_1d(&f64::sin, &f64::cos, -PI, PI, steps));
        assert_eq!(x, vec![-PI, 0.0, PI], "steps {steps}");
    }
    // Inside a wider box the same three are sign changes.
    let x = points(&roots_1d(&f64::sin, &f64::cos, -4.0, 4.0, STEPS_1D));
    assert_eq!(x.len(), 3);
    assert!((x[0] + PI).abs() <= 4.5e-16 && x[1].abs() <= 1e-300 && (x[2] - PI).abs() <= 4.5e-16);
    let x = points(&roots_1d(&f64::sin, &f64::cos, -PI, PI, STEPS_1D));
    // m l^2 q'' + m g l sin q = 0: K = m g l cos q.
    let t: Vec<_> = x.iter().map(|&q| type1(1.0, 0.0, 9.81 * q.cos())).collect();
    assert_eq!(
        t,
        vec![
            EquilibriumType::Saddle,
            EquilibriumType::Center,
            EquilibriumType::Saddle
        ]
    );
}

fn dead_zone(k: f64, g: f64, load: f64) -> impl Fn(f64) -> f64 {
    move |x: f64| {
        let spring = if x > g {
            k * (x - g)
        } else if x < -g {
            k * (x + g)
        } else {
            0.0
        };
        spring - load
    }
}

fn dead_zone_slope(k: f64, g: f64) -> impl Fn(f64) -> f64 {
    move |x: f64| if x.abs() > g { k } else { 0.0 }
}

#[test]
fn dead_zone_is_one_continuum() {
    for (g, a, b) in [(0.5, -2.0, 2.0), (0.123456789, -2.0, 2.0), (0.3, -1.7, 2.3)] {
        let r = roots_1d(
            &dead_zone(3.0, g, 0.0),
            &dead_zone_slope(3.0, g),
            a,
            b,
            STEPS_1D,
        );
        assert_eq!(r.len(), 1, "{r:?}");
        let Root::Continuum { from, to } = &r[0] else {
            panic!("{r:?}")
        };
        assert!(
            (from[0] + g).abs() <= 1e-15 && (to[0] - g).abs() <= 1e-15,
            "{r:?}"
        );
        // Its linearization has k = 0: a zero eigenvalue.
        assert_eq!(type1(1.0, 0.0, 0.0), EquilibriumType::Degenerate);
        assert_eq!(type1(1.0, 0.3, 0.0), EquilibriumType::Degenerate);
    }
    // A load takes the mass out of the gap: one point, x = g + P / k.
    let x = points(&roots_1d(
        &dead_zone(3.0, 0.5, 0.6),
        &dead_zone_slope(3.0, 0.5),
        -2.0,
        2.0,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 1);
    assert!((x[0] - 0.7).abs() <= 1e-15, "{x:?}");
    // No force at all: the whole box.
    let r = roots_1d(&|_| 0.0, &|_| 0.0, -1.0, 1.0, STEPS_1D);
    assert_eq!(
        r,
        vec![Root::Continuum {
            from: vec![-1.0],
            to: vec![1.0]
        }]
    );
    // A continuum running off the box ends at the box.
    let r = roots_1d(
        &dead_zone(3.0, 0.5, 0.0),
        &dead_zone_slope(3.0, 0.5),
        0.0,
        2.0,
        100,
    );
    assert_eq!(
        r,
        vec![Root::Continuum {
            from: vec![0.0],
            to: vec![0.5]
        }]
    );
}

#[test]
fn touching_double_root_is_found() {
    let f = |x: f64| (x - 0.5) * (x - 0.5) * (x + 1.0);
    let df = |x: f64| (x - 0.5) * (3.0 * x + 1.5);
    for (a, b) in [(-3.0, 3.0), (-2.9, 3.1), (-1.7, 2.0)] {
        let x = points(&roots_1d(&f, &df, a, b, STEPS_1D));
        assert_eq!(x.len(), 2, "{x:?} on [{a}, {b}]");
        assert!((x[0] + 1.0).abs() <= 1e-15, "{x:?}");
        assert!((x[1] - 0.5).abs() <= 1e-15, "{x:?}");
    }
    // A near miss is no root.
    let r = roots_1d(
        &|x| (x - 0.5) * (x - 0.5) + 1e-6,
        &|x| 2.0 * (x - 0.5),
        -3.0,
        3.0,
        STEPS_1D,
    );
    assert!(r.is_empty(), "{r:?}");
    // Two roots inside one sample interval (h = 0.003): the dip between them is seen.
    let f2 = |x: f64| (x - 0.5) * (x - 0.5001);
    let df2 = |x: f64| 2.0 * x - 1.0001;
    let x = points(&roots_1d(&f2, &df2, -3.0, 3.0, STEPS_1D));
    assert_eq!(x.len(), 2, "{x:?}");
    assert!(
        (x[0] - 0.5).abs() <= 1e-15 && (x[1] - 0.5001).abs() <= 1e-15,
        "{x:?}"
    );
    // Flat isolated roots are points, not continua.
    let x = points(&roots_1d(
        &|x: f64| x.powi(5),
        &|x: f64| 5.0 * x.powi(4),
        -1.3,
        1.7,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 1);
    assert!(x[0].abs() <= 1e-15, "{x:?}");
    let x = points(&roots_1d(
        &|x: f64| x.powi(6),
        &|x: f64| 6.0 * x.powi(5),
        -1.3,
        1.7,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 1);
    assert!(x[0].abs() <= 1e-15, "{x:?}");
}

#[test]
fn more_touching_and_multiple_roots() {
    // A pure cubic spring (no linear term): a triple root, resolved although Newton
    // approaches it only linearly.
    let x = points(&roots_1d(
        &|x: f64| x * x * x,
        &|x: f64| 3.0 * x * x,
        -3.1,
        2.9,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 1);
    assert!(x[0].abs() <= 1e-15, "{x:?}");
    // The double root written as an expanded polynomial, whose rounding is not zero.
    let x = points(&roots_1d(
        &|x: f64| x * x * x - 0.75 * x + 0.25,
        &|x: f64| 3.0 * x * x - 0.75,
        -3.0,
        3.0,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 2, "{x:?}");
    assert!(
        (x[0] + 1.0).abs() <= 1e-15 && (x[1] - 0.5).abs() <= 1e-15,
        "{x:?}"
    );
    // A sample 6e-6 from a touching root, whose parabola through the samples misses the
    // cubic term (found only by the sharp-dip test).
    let (a, b) = (-0.018006003013040273, 2.1059092675227875);
    let f = move |x: f64| (x - a) * (x - a) * (x - b);
    let df = move |x: f64| 2.0 * (x - a) * (x - b) + (x - a) * (x - a);
    let x = points(&roots_1d(&f, &df, -3.0, 3.0, STEPS_1D));
    assert_eq!(x.len(), 2, "{x:?}");
    assert!(
        (x[0] - a).abs() <= 1e-15 && (x[1] - b).abs() <= 1e-15,
        "{x:?}"
    );
    // Many touching roots: sin^2(300 x) has 573 in [-3, 3].
    let r = roots_1d(
        &|x: f64| (300.0 * x).sin().powi(2),
        &|x: f64| 300.0 * (600.0 * x).sin(),
        -3.0,
        3.0,
        STEPS_1D,
    );
    let x = points(&r);
    assert_eq!(x.len(), 573);
    for (j, xj) in x.iter().enumerate() {
        let want = (j as f64 - 286.0) * PI / 300.0;
        assert!((xj - want).abs() <= 1e-14, "{j}: {xj} vs {want}");
    }
}

#[test]
fn jumps_and_poles_are_not_roots() {
    let step = |x: f64| if x < 0.3 { -1.0 } else { 1.0 };
    assert!(roots_1d(&step, &|_| 0.0, -1.0, 1.0, STEPS_1D).is_empty());
    // Roots on both branches, and a sign change across the jump at 0.3 that is none.
    let jump = |x: f64| if x < 0.3 { x + 1.0 } else { x - 2.0 };
    let x = points(&roots_1d(&jump, &|_| 1.0, -3.0, 3.0, STEPS_1D));
    assert_eq!(x.len(), 2, "{x:?}");
    assert!(
        (x[0] + 1.0).abs() <= 1e-15 && (x[1] - 2.0).abs() <= 1e-15,
        "{x:?}"
    );
    let x = points(&roots_1d(
        &f64::tan,
        &|x: f64| 1.0 / x.cos().powi(2),
        1.0,
        5.0,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 1, "{x:?}");
    assert!((x[0] - PI).abs() <= 4.5e-16);
    assert!(roots_1d(
        &|x| 1.0 / (x - 0.3),
        &|x| -1.0 / ((x - 0.3) * (x - 0.3)),
        -1.0,
        1.0,
        2000
    )
    .is_empty());
}

#[test]
fn never_panics_on_bad_input() {
    let f = |x: f64| x - 0.25;
    let df = |_: f64| 1.0;
    assert!(roots_1d(&|_| f64::NAN, &df, -1.0, 1.0, STEPS_1D).is_empty());
    assert!(roots_1d(&f, &df, 1.0, -1.0, STEPS_1D).is_empty());
    assert!(roots_1d(&f, &df, f64::NAN, 1.0, STEPS_1D).is_empty());
    assert!(roots_1d(&f, &df, f64::NEG_INFINITY, 1.0, STEPS_1D).is_empty());
    assert!(roots_1d(&f, &df, -f64::MAX, f64::MAX, STEPS_1D).is_empty());
    assert_eq!(points(&roots_1d(&f, &df, -1.0, 1.0, 0)), vec![0.25]);
    assert_eq!(points(&roots_1d(&f, &df, 0.25, 0.25, 10)), vec![0.25]);
    assert!(roots_1d(&f, &df, 0.5, 0.5, 10).is_empty());
    // NaN on part of the range, and a NaN derivative.
    let g = |x: f64| if x < 0.0 { f64::NAN } else { x - 0.5 };
    assert_eq!(
        points(&roots_1d(&g, &|_| f64::NAN, -1.0, 1.0, 100)),
        vec![0.5]
    );
    let sq = |x: f64| x.sqrt() - 0.5;
    let x = points(&roots_1d(
        &sq,
        &|x: f64| 0.5 / x.sqrt(),
        -1.0,
        1.0,
        STEPS_1D,
    ));
    assert_eq!(x.len(), 1);
    assert!((x[0] - 0.25).abs() <= 1e-15);
    let big = roots_1d(&f, &df, -1.0, 1.0, usize::MAX);
    assert_eq!(points(&big), vec![0.25]);

    let f2 = |x: [f64; 2]| [x[0] - 0.1, x[1] + 0.2];
    let j2 = |_: [f64; 2]| [1.0, 0.0, 0.0, 1.0];
    assert!(roots_2d(&|_| [f64::NAN; 2], &j2, [-1.0; 2], [1.0; 2], GRID_2D).is_empty());
    assert!(roots_2d(&f2, &|_| [f64::NAN; 4], [-1.0; 2], [1.0; 2], 20).is_empty());
    assert!(roots_2d(&f2, &j2, [1.0; 2], [-1.0; 2], GRID_2D).is_empty());
    assert!(roots_2d(&f2, &j2, [f64::NAN; 2], [1.0; 2], GRID_2D).is_empty());
    assert_eq!(
        points2(&roots_2d(&f2, &j2, [-1.0; 2], [1.0; 2], 0)),
        vec![[0.1, -0.2]]
    );
    assert_eq!(
        points2(&roots_2d(&f2, &j2, [0.1, -0.2], [0.1, -0.2], 5)),
        vec![[0.1, -0.2]]
    );
    assert!(roots_2d(&f2, &j2, [0.0; 2], [0.0; 2], 5).is_empty());
    // A box flat in one coordinate still finds a root on it.
    assert_eq!(
        points2(&roots_2d(&f2, &j2, [0.1, -1.0], [0.1, 1.0], 50)),
        vec![[0.1, -0.2]]
    );
    assert_eq!(
        points2(&roots_2d(&f2, &j2, [-1.0; 2], [1.0; 2], usize::MAX)),
        vec![[0.1, -0.2]]
    );

    for (n, m, c, k) in [
        (3, vec![1.0; 9], vec![0.0; 9], vec![1.0; 9]),
        (0, vec![], vec![], vec![]),
        (1, vec![0.0], vec![1.0], vec![1.0]),
        (1, vec![1.0], vec![f64::NAN], vec![1.0]),
        (2, vec![1.0, 0.0, 0.0, 1.0], vec![0.0; 4], vec![1.0; 3]),
        (2, vec![1.0, 2.0, 2.0, 4.0], vec![0.0; 4], vec![1.0; 4]),
        (
            2,
            vec![1.0, 0.0, 0.0, 1.0],
            vec![0.0; 4],
            vec![f64::INFINITY; 4],
        ),
    ] {
        assert!(
            linearization_eigenvalues(n, &m, &c, &k).is_err(),
            "{n} {m:?}"
        );
    }
    assert_eq!(classify(&[]), EquilibriumType::Degenerate);
    assert_eq!(classify(&[(f64::NAN, 0.0)]), EquilibriumType::Degenerate);
    assert_eq!(
        classify(&[(0.0, 0.0), (0.0, 0.0)]),
        EquilibriumType::Degenerate
    );
}

/// The root of g(y) = f0(2y + y^3, y) by bisection on a dense grid: the second equation
/// -x + 2y + y^3 = 0 solved for x.
fn reference_two_masses() -> [f64; 2] {
    let x_of = |y: f64| 2.0 * y + y * y * y;
    let g = |y: f64| {
        let x = x_of(y);
        2.0 * x - y + x * x * x - 0.5
    };
    let n = 100_000;
    let mut sol = None;
    for i in 0..n {
        let (y0, y1) = (
            -2.0 + 4.0 * i as f64 / n as f64,
            -2.0 + 4.0 * (i + 1) as f64 / n as f64,
        );
        if g(y0) * g(y1) <= 0.0 {
            let (mut lo, mut hi) = (y0, y1);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if g(lo) * g(mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            assert!(sol.is_none(), "g is monotone");
            sol = Some(0.5 * (lo + hi));
        }
    }
    let y = sol.unwrap();
    [x_of(y), y]
}

#[test]
fn two_masses_against_elimination() {
    let f = |q: [f64; 2]| {
        let [x, y] = q;
        [2.0 * x - y + x * x * x - 0.5, -x + 2.0 * y + y * y * y]
    };
    let jac = |q: [f64; 2]| {
        let [x, y] = q;
        [2.0 + 3.0 * x * x, -1.0, -1.0, 2.0 + 3.0 * y * y]
    };
    let want = reference_two_masses();
    for (lo, hi) in [([-2.0, -2.0], [2.0, 2.0]), ([-1.3, -2.7], [3.1, 1.9])] {
        let r = points2(&roots_2d(&f, &jac, lo, hi, GRID_2D));
        assert_eq!(r.len(), 1, "{r:?}");
        let err = (r[0][0] - want[0]).abs().max((r[0][1] - want[1]).abs());
        assert!(err <= 1e-15, "{r:?} vs {want:?}: {err:e}");
        let e = linearization_eigenvalues(2, &[1.0, 0.0, 0.0, 1.0], &[0.0; 4], &jac(r[0])).unwrap();
        assert_eq!(classify(&e), EquilibriumType::Center);
        assert!(e.iter().all(|z| z.0 == 0.0));
    }
}

#[test]
fn nine_roots_with_their_types() {
    let f = |q: [f64; 2]| [q[0].powi(3) - q[0], q[1].powi(3) - q[1]];
    let jac = |q: [f64; 2]| [3.0 * q[0] * q[0] - 1.0, 0.0, 0.0, 3.0 * q[1] * q[1] - 1.0];
    // [-2, 2] puts every root on a grid corner, the other box none.
    for (lo, hi) in [([-2.0, -2.0], [2.0, 2.0]), ([-2.1, -1.93], [1.9, 2.07])] {
        let r = points2(&roots_2d(&f, &jac, lo, hi, GRID_2D));
        assert_eq!(r.len(), 9, "{r:?}");
        let mut k = 0;
        for x in [-1.0, 0.0, 1.0] {
            for y in [-1.0, 0.0, 1.0] {
                assert!(
                    (r[k][0] - x).abs() <= 1e-15 && (r[k][1] - y).abs() <= 1e-15,
                    "{r:?}"
                );
                // M = I, C = 0, K = diag(3x^2 - 1, 3y^2 - 1): -1 gives lambda = +-1, 2
                // gives +-i sqrt 2; a centre only where both stiffnesses are positive.
                let e = linearization_eigenvalues(2, &[1.0, 0.0, 0.0, 1.0], &[0.0; 4], &jac(r[k]))
                    .unwrap();
                let want = if x != 0.0 && y != 0.0 {
                    EquilibriumType::Center
                } else {
                    EquilibriumType::Saddle
                };
                assert_eq!(classify(&e), want, "{:?}: {e:?}", r[k]);
                k += 1;
            }
        }
    }
    // Damped (C = 0.2 I): the centres become stable foci, the saddles stay.
    let e = linearization_eigenvalues(
        2,
        &[1.0, 0.0, 0.0, 1.0],
        &[0.2, 0.0, 0.0, 0.2],
        &jac([1.0, -1.0]),
    )
    .unwrap();
    assert_eq!(classify(&e), EquilibriumType::StableFocus);
    let e = linearization_eigenvalues(
        2,
        &[1.0, 0.0, 0.0, 1.0],
        &[0.2, 0.0, 0.0, 0.2],
        &jac([0.0, -1.0]),
    )
    .unwrap();
    assert_eq!(classify(&e), EquilibriumType::Saddle);
}

#[test]
fn two_dimensional_pendulums_at_the_box_corners() {
    // Two uncoupled pendulums on [-pi, pi]^2: nine equilibria, four on the corners.
    let f = |q: [f64; 2]| [q[0].sin(), q[1].sin()];
    let jac = |q: [f64; 2]| [q[0].cos(), 0.0, 0.0, q[1].cos()];
    let r = points2(&roots_2d(&f, &jac, [-PI, -PI], [PI, PI], GRID_2D));
    assert_eq!(r.len(), 9, "{r:?}");
    assert_eq!(r[0], [-PI, -PI]);
    assert_eq!(r[8], [PI, PI]);
    assert_eq!(r[4], [0.0, 0.0]);
}

#[test]
fn singular_roots_in_two_dimensions_are_reported_once() {
    // A circle touching the line x = 1: the Jacobian is singular at (1, 0), Newton
    // converges linearly, and rounding limits the root to ~sqrt(eps).
    let f = |q: [f64; 2]| [q[0] * q[0] + q[1] * q[1] - 1.0, q[0] - 1.0];
    let jac = |q: [f64; 2]| [2.0 * q[0], 2.0 * q[1], 1.0, 0.0];
    let r = points2(&roots_2d(&f, &jac, [-2.0, -2.0], [2.0, 2.0], GRID_2D));
    assert_eq!(r.len(), 1, "{r:?}");
    assert!(
        (r[0][0] - 1.0).abs() <= 1e-15 && r[0][1].abs() <= 1e-7,
        "{r:?}"
    );
    // A curve of roots is not a continuum in 2-D: it comes out as points along it.
    let r = points2(&roots_2d(
        &|q: [f64; 2]| [q[0] - q[1], 2.0 * (q[0] - q[1])],
        &|_| [1.0, -1.0, 2.0, -2.0],
        [-2.0, -2.0],
        [2.0, 2.0],
        GRID_2D,
    ));
    assert!(r.len() > 100 && r.iter().all(|p| (p[0] - p[1]).abs() <= 1e-12));
}

#[test]
fn one_dof_eigenvalues() {
    // m = 1, c = 0.2, k = 4: -0.1 +- i sqrt(4 - 0.01).
    let e = linearization_eigenvalues(1, &[1.0], &[0.2], &[4.0]).unwrap();
    let im = (4.0f64 - 0.01).sqrt();
    assert_eigs(&e, &[(-0.1, im), (-0.1, -im)], 1e-15);
    assert_eq!(classify(&e), EquilibriumType::StableFocus);
    // The same scaled by m = 3.
    let e = linearization_eigenvalues(1, &[3.0], &[0.6], &[12.0]).unwrap();
    assert_eigs(&e, &[(-0.1, im), (-0.1, -im)], 1e-15);
    // Critically damped: -1 double, a node.
    let e = linearization_eigenvalues(1, &[1.0], &[2.0], &[1.0]).unwrap();
    assert_eq!(e, vec![(-1.0, 0.0), (-1.0, 0.0)]);
    assert_eq!(classify(&e), EquilibriumType::StableNode);
    // Overdamped with widely separated roots: the small one without cancellation.
    // l = -(1/c)(1 + 1/c^2 + 2/c^4 + ...) and -c - l for c = 1e4.
    let e = linearization_eigenvalues(1, &[1.0], &[1e4], &[1.0]).unwrap();
    let small = -1e-4 * (1.0 + 1e-8 + 2e-16);
    assert!((e[0].0 / small - 1.0).abs() <= 1e-15, "{e:?}");
    assert!((e[1].0 / (-1e4 - small) - 1.0).abs() <= 1e-15, "{e:?}");
    // A root below 1e-9 max|lambda| is zero by the rule: degenerate.
    let e = linearization_eigenvalues(1, &[1.0], &[1e8], &[1.0]).unwrap();
    assert_eq!(e, vec![(0.0, 0.0), (-1e8, 0.0)]);
    // Undamped: real part exactly 0.
    let e = linearization_eigenvalues(1, &[2.0], &[0.0], &[8.0]).unwrap();
    assert_eq!(e, vec![(0.0, 2.0), (0.0, -2.0)]);
    assert_eq!(
        linearization_eigenvalues(1, &[1.0], &[0.0], &[-4.0]).unwrap(),
        vec![(2.0, 0.0), (-2.0, 0.0)]
    );
    // Huge and tiny coefficients do not overflow.
    let e = linearization_eigenvalues(1, &[1e-300], &[0.0], &[1e300]).unwrap();
    assert_eq!(e.len(), 2);
    assert!((e[0].1 / 1e300 - 1.0).abs() <= 1e-15, "{e:?}");
}

#[test]
fn two_dof_chain_undamped() {
    let id = [1.0, 0.0, 0.0, 1.0];
    let k = [2.0, -1.0, -1.0, 2.0];
    let e = linearization_eigenvalues(2, &id, &[0.0; 4], &k).unwrap();
    let s3 = 3f64.sqrt();
    assert_eigs(&e, &[(0.0, s3), (0.0, 1.0), (0.0, -1.0), (0.0, -s3)], 1e-15);
    assert!(e.iter().all(|z| z.0 == 0.0));
    assert_eq!(classify(&e), EquilibriumType::Center);
    // Two identical oscillators: semisimple double pairs, still exact centres.
    let e = linearization_eigenvalues(2, &id, &[0.0; 4], &[2.0, 0.0, 0.0, 2.0]).unwrap();
    let s2 = 2f64.sqrt();
    assert_eigs(&e, &[(0.0, s2), (0.0, s2), (0.0, -s2), (0.0, -s2)], 1e-15);
    assert_eq!(classify(&e), EquilibriumType::Center);
    // A stiff chain (omega ~ 1e4 rad/s) and a rotated symmetric one with a full mass.
    let e = linearization_eigenvalues(2, &id, &[0.0; 4], &[2e8, -1e8, -1e8, 2e8]).unwrap();
    assert_eigs(
        &e,
        &[(0.0, 1e4 * s3), (0.0, 1e4), (0.0, -1e4), (0.0, -1e4 * s3)],
        1e-15 * 1e4 * 2.0,
    );
    let e = linearization_eigenvalues(2, &[2.0, 1.0, 1.0, 2.0], &[0.0; 4], &[3.0, 0.5, 0.5, 1.0])
        .unwrap();
    assert_eq!(classify(&e), EquilibriumType::Center);
    // No stiffness along (1, -1): a double zero, degenerate.
    let e = linearization_eigenvalues(2, &id, &[0.0; 4], &[1.0, 1.0, 1.0, 1.0]).unwrap();
    assert_eigs(&e, &[(0.0, s2), (0.0, 0.0), (0.0, 0.0), (0.0, -s2)], 1e-15);
    assert_eq!(classify(&e), EquilibriumType::Degenerate);
    let e = linearization_eigenvalues(2, &id, &[0.0; 4], &[0.1, 0.3, 0.3, 0.9]).unwrap();
    assert_eq!(classify(&e), EquilibriumType::Degenerate);
}

/// The roots of sum a_i z^i by the Weierstrass (Durand-Kerner) iteration: the reference
/// of another route than QR.
fn durand_kerner(a: &[f64]) -> Vec<Cx> {
    let n = a.len() - 1;
    let lead = a[n];
    let mut z: Vec<Cx> = (0..n)
        .map(|k| {
            let mut p = Cx::real(1.0);
            for _ in 0..k {
                p = p * Cx::new(0.4, 0.9);
            }
            p
        })
        .collect();
    for _ in 0..2000 {
        for i in 0..n {
            let mut den = Cx::real(lead);
            for j in 0..n {
                if j != i {
                    den = den * (z[i] - z[j]);
                }
            }
            z[i] = z[i] - horner(a, z[i]) / den;
        }
    }
    z
}

fn sorted(mut z: Vec<Cx>) -> Vec<(f64, f64)> {
    z.sort_by(|p, q| q.re.total_cmp(&p.re).then(q.im.total_cmp(&p.im)));
    z.into_iter().map(|z| (z.re, z.im)).collect()
}

#[test]
fn damped_two_dof_against_durand_kerner() {
    let m = [1.0, 0.0, 0.0, 2.0];
    let c = [0.3, -0.1, -0.1, 0.2];
    let k = [3.0, -1.0, -1.0, 2.0];
    let e = linearization_eigenvalues(2, &m, &c, &k).unwrap();
    // det(l^2 M + l C + K), expanded separately.
    let poly = [
        3.0 * 2.0 - 1.0,
        0.3 * 2.0 + 3.0 * 0.2 - 2.0 * 0.1,
        1.0 * 2.0 + 0.3 * 0.2 + 3.0 * 2.0 - 0.01,
        1.0 * 0.2 + 0.3 * 2.0,
        2.0,
    ];
    let want = sorted(durand_kerner(&poly));
    let scale = want.iter().fold(0.0f64, |s, z| s.max(z.0.hypot(z.1)));
    assert_eigs(&e, &want, 1e-14 * scale);
    assert_eq!(classify(&e), EquilibriumType::StableFocus);
    // Proportional damping C = 0.1 K on the chain: the modal closed form.
    let id = [1.0, 0.0, 0.0, 1.0];
    let kc = [2.0, -1.0, -1.0, 2.0];
    let e = linearization_eigenvalues(2, &id, &kc.map(|v| 0.1 * v), &kc).unwrap();
    let mode = |w2: f64| {
        let re = -0.05 * w2;
        (re, (w2 - re * re).sqrt())
    };
    let (r1, i1) = mode(1.0);
    let (r3, i3) = mode(3.0);
    assert_eigs(&e, &[(r1, i1), (r1, -i1), (r3, i3), (r3, -i3)], 1e-15);
    // A stiff damped chain (omega ~ 1e4): still accurate relative to the eigenvalues.
    let e = linearization_eigenvalues(2, &id, &kc.map(|v| 1e3 * v), &kc.map(|v| 1e8 * v)).unwrap();
    let (r1, i1) = (-0.5e3, (1e8f64 - 0.25e6).sqrt());
    let (r3, i3) = (-1.5e3, (3e8f64 - 2.25e6).sqrt());
    assert_eigs(&e, &[(r1, i1), (r1, -i1), (r3, i3), (r3, -i3)], 1e-14 * 2e4);
}

#[test]
fn repeated_roots_of_a_damped_chain() {
    let id = [1.0, 0.0, 0.0, 1.0];
    let k = [2.0, -1.0, -1.0, 2.0];
    // C = 2 I: mode 1 (omega 1) critically damped, -1 double; mode 2: -1 +- i sqrt 2.
    let e = linearization_eigenvalues(2, &id, &[2.0, 0.0, 0.0, 2.0], &k).unwrap();
    let s2 = 2f64.sqrt();
    assert_eigs(
        &e,
        &[(-1.0, s2), (-1.0, 0.0), (-1.0, 0.0), (-1.0, -s2)],
        1e-14,
    );
    assert_eq!(classify(&e), EquilibriumType::StableFocus);
    // C = a I + b K critically damping both modes (a + b = 2, a + 3b = 2 sqrt 3):
    // -1 double and -sqrt 3 double, a node.
    let s3 = 3f64.sqrt();
    let b = s3 - 1.0;
    let a = 3.0 - s3;
    let c = [a + 2.0 * b, -b, -b, a + 2.0 * b];
    let e = linearization_eigenvalues(2, &id, &c, &k).unwrap();
    assert_eigs(
        &e,
        &[(-1.0, 0.0), (-1.0, 0.0), (-s3, 0.0), (-s3, 0.0)],
        1e-14,
    );
    assert_eq!(classify(&e), EquilibriumType::StableNode);
    // Two identical critically damped oscillators: -1 four times.
    let e = linearization_eigenvalues(2, &id, &[2.0, 0.0, 0.0, 2.0], &id).unwrap();
    assert_eigs(&e, &[(-1.0, 0.0); 4], 1e-7);
    assert_eq!(classify(&e), EquilibriumType::StableNode);
    // Damping but no stiffness along one direction: a simple zero; none in either, a
    // double (defective) zero.
    let e =
        linearization_eigenvalues(2, &id, &[1.0, 0.0, 0.0, 1.0], &[1.0, 0.0, 0.0, 0.0]).unwrap();
    assert_eq!(classify(&e), EquilibriumType::Degenerate);
    let e =
        linearization_eigenvalues(2, &id, &[0.5, 0.5, 0.5, 0.5], &[1.0, 1.0, 1.0, 1.0]).unwrap();
    assert_eq!(e.iter().filter(|z| **z == (0.0, 0.0)).count(), 2, "{e:?}");
    assert_eq!(classify(&e), EquilibriumType::Degenerate);
}

#[test]
fn classification_rule() {
    use EquilibriumType::*;
    assert_eq!(classify(&[(0.0, 1.0), (0.0, -1.0)]), Center);
    // Zeroed real parts count as 0: a weakly damped focus is a centre by the rule.
    assert_eq!(classify(&[(-1e-12, 1.0), (-1e-12, -1.0)]), Center);
    assert_eq!(classify(&[(1.0, 0.0), (-1.0, 0.0)]), Saddle);
    assert_eq!(
        classify(&[(1.0, 0.0), (0.0, 2.0), (0.0, -2.0), (-1.0, 0.0)]),
        Saddle
    );
    assert_eq!(classify(&[(-1.0, 0.0), (-2.0, 0.0)]), StableNode);
    assert_eq!(classify(&[(1.0, 0.0), (2.0, 0.0)]), UnstableNode);
    assert_eq!(classify(&[(1.0, 1.0), (1.0, -1.0)]), UnstableFocus);
    assert_eq!(
        classify(&[(-1.0, 1.0), (-1.0, -1.0), (-3.0, 0.0), (-4.0, 0.0)]),
        StableFocus
    );
    assert_eq!(classify(&[(0.0, 0.0), (-1.0, 0.0)]), Degenerate);
    assert_eq!(classify(&[(1e-10, 0.0), (-1.0, 0.0)]), Degenerate);
    // Undamped mode beside a damped one: not hyperbolic.
    let e = linearization_eigenvalues(
        2,
        &[1.0, 0.0, 0.0, 1.0],
        &[0.1, 0.0, 0.0, 0.0],
        &[1.0, 0.0, 0.0, 4.0],
    )
    .unwrap();
    assert_eq!(classify(&e), Degenerate);
    let words: Vec<_> = [
        Center,
        Saddle,
        StableFocus,
        UnstableFocus,
        StableNode,
        UnstableNode,
        Degenerate,
    ]
    .iter()
    .map(|t| t.word())
    .collect();
    assert_eq!(
        words,
        [
            "center",
            "saddle",
            "stable focus",
            "unstable focus",
            "stable node",
            "unstable node",
            "degenerate"
        ]
    );
}

#[test]
fn qr_on_companion_matrices() {
    // Companion matrix of sum a_i z^i (monic), last row -a_0 .. -a_{n-1}.
    let companion = |a: &[f64]| {
        let n = a.len() - 1;
        let mut m = vec![0.0; n * n];
        for i in 0..n - 1 {
            m[i * n + i + 1] = 1.0;
        }
        for j in 0..n {
            m[(n - 1) * n + j] = -a[j] / a[n];
        }
        m
    };
    // (z - 1)(z - 2)(z - 3)(z - 4)
    let mut m = companion(&[24.0, -50.0, 35.0, -10.0, 1.0]);
    let e = sorted(real_eigenvalues(&mut m, 4).unwrap());
    assert_eigs(&e, &[(4.0, 0.0), (3.0, 0.0), (2.0, 0.0), (1.0, 0.0)], 1e-12);
    // (z^2 + 1)(z^2 + 2z + 5) = z^4 + 2z^3 + 6z^2 + 2z + 5
    let mut m = companion(&[5.0, 2.0, 6.0, 2.0, 1.0]);
    let e = sorted(real_eigenvalues(&mut m, 4).unwrap());
    assert_eigs(
        &e,
        &[(0.0, 1.0), (0.0, -1.0), (-1.0, 2.0), (-1.0, -2.0)],
        1e-13,
    );
    // A 5 x 5 (roots 1..5) exercises more than one Francis step per window.
    let mut m = companion(&[-120.0, 274.0, -225.0, 85.0, -15.0, 1.0]);
    let e = sorted(real_eigenvalues(&mut m, 5).unwrap());
    assert_eigs(
        &e,
        &[(5.0, 0.0), (4.0, 0.0), (3.0, 0.0), (2.0, 0.0), (1.0, 0.0)],
        1e-10,
    );
}
