use super::*;

/// The unit circle y^2 + lambda^2 = 1: folds at lambda = +-1.
struct Circle;

impl Curve for Circle {
    fn len(&self) -> usize {
        1
    }
    fn eval(
        &mut self,
        y: &[f64],
        l: f64,
        r: &mut [f64],
        jac: Option<&mut [f64]>,
        dl: Option<&mut [f64]>,
    ) -> bool {
        r[0] = y[0] * y[0] + l * l - 1.0;
        if let Some(j) = jac {
            j[0] = 2.0 * y[0];
        }
        if let Some(d) = dl {
            d[0] = 2.0 * l;
        }
        true
    }
}

fn settings(lo: f64, hi: f64) -> Settings {
    Settings {
        y_scale: vec![1.0],
        lambda_scale: 1.0,
        lambda_min: lo,
        lambda_max: hi,
        ds: 0.05,
        ds_min: 1e-8,
        ds_max: 0.1,
        y_tol: 1e-12,
        r_tol: 1e-13,
        max_points: 10_000,
        max_turn: 0.3,
    }
}

#[test]
fn a_circle_turns_at_its_fold_and_leaves_through_the_start() {
    let s = settings(-0.9, 2.0);
    let y0 = -(1.0f64 - 0.25).sqrt();
    let tr = trace(&mut Circle, &[y0], -0.5, &s).expect("traced");
    assert_eq!(tr.end, End::Min);
    assert_eq!(tr.folds.len(), 1, "{:?}", tr.folds);
    let fold = &tr.folds[0].1;
    assert!((fold.lambda - 1.0).abs() < 1e-12, "{}", fold.lambda);
    assert!(fold.y[0].abs() < 1e-5, "{}", fold.y[0]);
    // Every point on the circle, the last exactly at the range's start, on the upper half.
    for p in &tr.points {
        assert!((p.y[0] * p.y[0] + p.lambda * p.lambda - 1.0).abs() < 1e-12);
    }
    let last = tr.points.last().expect("points");
    assert_eq!(last.lambda, -0.9);
    assert!(last.y[0] > 0.0);
    // The steps stay within the turn limit: about 2 pi * 0.75 / 0.3 points at least.
    assert!(tr.points.len() > 15, "{}", tr.points.len());
}

#[test]
fn a_curve_that_reaches_the_end_lands_on_it() {
    // y = lambda^3 - lambda: no fold in y's direction (lambda is a good parameter).
    struct Cubic;
    impl Curve for Cubic {
        fn len(&self) -> usize {
            1
        }
        fn eval(
            &mut self,
            y: &[f64],
            l: f64,
            r: &mut [f64],
            jac: Option<&mut [f64]>,
            dl: Option<&mut [f64]>,
        ) -> bool {
            r[0] = y[0] - (l * l * l - l);
            if let Some(j) = jac {
                j[0] = 1.0;
            }
            if let Some(d) = dl {
                d[0] = -(3.0 * l * l - 1.0);
            }
            true
        }
    }
    let s = settings(-2.0, 1.5);
    let tr = trace(&mut Cubic, &[0.0], -1.0, &s).expect("traced");
    assert_eq!(tr.end, End::Max);
    assert!(tr.folds.is_empty());
    let last = tr.points.last().expect("points");
    assert_eq!(last.lambda, 1.5);
    assert!((last.y[0] - (1.5f64.powi(3) - 1.5)).abs() < 1e-12);
}

#[test]
fn newton_at_fixed_lambda_fails_without_a_solution() {
    let s = settings(-2.0, 2.0);
    assert!(solve_at(&mut Circle, &[0.5], 1.5, &s, 30).is_none());
    let (y, _) = solve_at(&mut Circle, &[0.5], 0.6, &s, 30).expect("solved");
    assert!((y[0] - 0.8).abs() < 1e-13);
}
