//! Unit tests of `numerics::ode`, each against a closed form or an independent computation.

use super::*;

/// A system from a closure.
struct Sys<F: FnMut(f64, &[f64], &mut [f64])> {
    n: usize,
    f: F,
}

impl<F: FnMut(f64, &[f64], &mut [f64])> OdeSystem for Sys<F> {
    fn len(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        (self.f)(t, y, dy)
    }
}

fn sys<F: FnMut(f64, &[f64], &mut [f64])>(n: usize, f: F) -> Sys<F> {
    Sys { n, f }
}

fn settings(rtol: f64, atol: f64, n: usize) -> Settings {
    Settings::new(Tolerance::uniform(rtol, atol, n))
}

type Adaptive = fn(
    &mut dyn OdeSystem,
    f64,
    &[f64],
    f64,
    &Settings,
    &mut dyn Events,
    &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError>;

fn end_state(
    method: Adaptive,
    s: &mut dyn OdeSystem,
    y0: &[f64],
    t0: f64,
    t1: f64,
    set: &Settings,
) -> (Vec<f64>, Summary) {
    let mut y = y0.to_vec();
    let summary = method(s, t0, y0, t1, set, &mut NoEvents, &mut |st| {
        y.copy_from_slice(st.y1());
        Flow::Continue
    })
    .unwrap();
    (y, summary)
}

fn oscillator() -> Sys<impl FnMut(f64, &[f64], &mut [f64])> {
    sys(2, |_, y, dy| {
        dy[0] = y[1];
        dy[1] = -y[0];
    })
}

/// y' = -2 t y^2, y(0) = 1: y = 1 / (1 + t^2). Nonlinear and non-autonomous.
fn rational() -> Sys<impl FnMut(f64, &[f64], &mut [f64])> {
    sys(1, |t, y, dy| dy[0] = -2.0 * t * y[0] * y[0])
}

// 1. DP5 global error follows the tolerance.
#[test]
fn dopri5_global_error_tracks_tolerance() {
    for rtol in [1e-6, 1e-8, 1e-10] {
        let mut s = sys(1, |_, y, dy| dy[0] = -y[0]);
        let (y, sum) = end_state(
            dopri5,
            &mut s,
            &[1.0],
            0.0,
            10.0,
            &settings(rtol, 1e-300, 1),
        );
        let exact = (-10.0f64).exp();
        let rel = (y[0] - exact).abs() / exact;
        eprintln!(
            "decay rtol {rtol:e}: rel err {rel:.2e}, {} steps",
            sum.accepted
        );
        assert!(rel < 20.0 * rtol, "rtol {rtol}: {rel}");

        let mut worst = 0.0f64;
        let mut s = oscillator();
        let sum = dopri5(
            &mut s,
            0.0,
            &[1.0, 0.0],
            10.0,
            &settings(rtol, rtol, 2),
            &mut NoEvents,
            &mut |st| {
                let t = st.t1();
                let e = (st.y1()[0] - t.cos())
                    .abs()
                    .max((st.y1()[1] + t.sin()).abs());
                worst = worst.max(e);
                Flow::Continue
            },
        )
        .unwrap();
        eprintln!(
            "oscillator rtol {rtol:e}: max err {worst:.2e}, {} steps",
            sum.accepted
        );
        assert!(worst < 20.0 * rtol, "rtol {rtol}: {worst}");
    }
    let mut s = oscillator();
    let (y, _) = end_state(
        dopri5,
        &mut s,
        &[1.0, 0.0],
        0.0,
        10.0,
        &settings(1e-12, 1e-14, 2),
    );
    let err = (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs());
    eprintln!("oscillator rtol 1e-12: err {err:.2e}");
    assert!(err < 1e-10);
}

type Fixed = fn(
    &mut dyn OdeSystem,
    f64,
    &[f64],
    f64,
    usize,
    &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError>;

/// The error at t = 10 of the harmonic oscillator x'' = -x, x(0) = 1, with fixed steps.
fn oscillator_error(method: Fixed, steps: usize) -> f64 {
    let mut y = [0.0; 2];
    method(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        10.0,
        steps,
        &mut |st| {
            y.copy_from_slice(st.y1());
            Flow::Continue
        },
    )
    .unwrap();
    (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs())
}

/// The error at t = 3 of y' = -2 t y^2 with fixed steps.
fn rational_error(method: Fixed, steps: usize) -> f64 {
    let mut y = 0.0;
    method(&mut rational(), 0.0, &[1.0], 3.0, steps, &mut |st| {
        y = st.y1()[0];
        Flow::Continue
    })
    .unwrap();
    (y - 0.1).abs()
}

fn sci(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.3e}")).collect();
    parts.join(", ")
}

/// Error ratios of successive halvings of the step.
fn ratios(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|w| w[0] / w[1]).collect()
}

// 2. The DP5 formula is of order 5: halving the step divides the error by ~32.
#[test]
fn dopri5_fixed_step_is_fifth_order() {
    let errs: Vec<f64> = [40, 80, 160, 320]
        .iter()
        .map(|&m| oscillator_error(dopri5_fixed, m))
        .collect();
    let r = ratios(&errs);
    eprintln!("dp5 fixed oscillator errors {}, ratios {r:.2?}", sci(&errs));
    assert!(r.iter().all(|r| (28.0..38.0).contains(r)), "{r:?}");
    // Nonlinear and non-autonomous: the stage times are right.
    let errs: Vec<f64> = [40, 80, 160]
        .iter()
        .map(|&m| rational_error(dopri5_fixed, m))
        .collect();
    let r = ratios(&errs);
    eprintln!(
        "dp5 fixed y' = -2ty^2 errors {}, ratios {r:.2?}",
        sci(&errs)
    );
    assert!(r.iter().all(|r| (28.0..48.0).contains(r)), "{r:?}");
}

// 7. RK4 is of order 4: halving the step divides the error by ~16.
#[test]
fn rk4_is_fourth_order() {
    let errs: Vec<f64> = [50, 100, 200, 400]
        .iter()
        .map(|&m| oscillator_error(rk4, m))
        .collect();
    let r = ratios(&errs);
    eprintln!("rk4 oscillator errors {}, ratios {r:.2?}", sci(&errs));
    assert!(r.iter().all(|r| (15.0..17.5).contains(r)), "{r:?}");
    let errs: Vec<f64> = [40, 80, 160]
        .iter()
        .map(|&m| rational_error(rk4, m))
        .collect();
    let r = ratios(&errs);
    eprintln!("rk4 y' = -2ty^2 errors {}, ratios {r:.2?}", sci(&errs));
    assert!(r.iter().all(|r| (13.0..19.0).contains(r)), "{r:?}");
    let mut calls = 0;
    let sum = rk4(&mut oscillator(), 0.0, &[1.0, 0.0], 1.0, 7, &mut |_| {
        calls += 1;
        Flow::Continue
    })
    .unwrap();
    // One start slope, then three stages and the end slope per step.
    assert_eq!(
        (calls, sum.accepted, sum.rhs_evaluations),
        (7, 7, 1 + 4 * 7)
    );
}

/// RODAS4 with fixed steps, for its order.
fn rodas_fixed(
    s: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t1: f64,
    steps: usize,
    f: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    drive_fixed::<Rodas>(s, t0, y0, t1, steps, f)
}

// The RODAS4 coefficients as transcribed are of order 4: ratios of 16 on the
// oscillator; at least that (the ratios run above 16 before the asymptotic regime) for
// a nonlinear, time-dependent g, which goes through the finite-difference dg/dt.
#[test]
fn rodas_fixed_step_is_fourth_order() {
    let errs: Vec<f64> = [40, 80, 160, 320]
        .iter()
        .map(|&m| oscillator_error(rodas_fixed, m))
        .collect();
    let r = ratios(&errs);
    eprintln!(
        "rodas fixed oscillator errors {}, ratios {r:.2?}",
        sci(&errs)
    );
    assert!(r.iter().all(|r| (15.0..17.5).contains(r)), "{r:?}");
    let errs: Vec<f64> = [20, 40, 80, 160]
        .iter()
        .map(|&m| rational_error(rodas_fixed, m))
        .collect();
    let r = ratios(&errs);
    eprintln!(
        "rodas fixed y' = -2ty^2 errors {}, ratios {r:.2?}",
        sci(&errs)
    );
    assert!(r.iter().all(|r| (14.0..40.0).contains(r)), "{r:?}");
}

// 3a. The dense-output weights b_i(theta) satisfy the eight order-4 conditions
// ([HNW I] II.2, table 2.2) at every theta: checked by feeding unit stage vectors.
#[test]
fn dopri5_dense_weights_satisfy_order_four_conditions() {
    let c = [0.0, DP_C2, DP_C3, DP_C4, DP_C5, 1.0, 1.0];
    let a: [[f64; 7]; 7] = [
        [0.0; 7],
        [DP_A21, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [DP_A31, DP_A32, 0.0, 0.0, 0.0, 0.0, 0.0],
        [DP_A41, DP_A42, DP_A43, 0.0, 0.0, 0.0, 0.0],
        [DP_A51, DP_A52, DP_A53, DP_A54, 0.0, 0.0, 0.0],
        [DP_A61, DP_A62, DP_A63, DP_A64, DP_A65, 0.0, 0.0],
        [DP_B1, 0.0, DP_B3, DP_B4, DP_B5, DP_B6, 0.0],
    ];
    // Component i of the "state" carries stage i: y0 = 0, k_j = e_j, h = 1.
    let unit: Vec<Vec<f64>> = (0..7)
        .map(|j| (0..7).map(|i| f64::from(u8::from(i == j))).collect())
        .collect();
    let y0 = vec![0.0; 7];
    let y1: Vec<f64> = (0..7).map(|i| a[6][i]).collect();
    let step = Step {
        t0: 0.0,
        t1: 1.0,
        y0: &y0,
        y1: &y1,
        h: 1.0,
        y_end: &y1,
        dense: Dense::Dopri([&unit[0], &unit[2], &unit[3], &unit[4], &unit[5], &unit[6]]),
    };
    let mut b = vec![0.0; 7];
    for k in 1..10 {
        let th = k as f64 / 10.0;
        step.at(th, &mut b);
        let sum = |f: &dyn Fn(usize) -> f64| (0..7).map(|i| b[i] * f(i)).sum::<f64>();
        let ac = |i: usize| (0..7).map(|j| a[i][j] * c[j]).sum::<f64>();
        let ac2 = |i: usize| (0..7).map(|j| a[i][j] * c[j] * c[j]).sum::<f64>();
        let aac = |i: usize| (0..7).map(|j| a[i][j] * ac(j)).sum::<f64>();
        let res = [
            sum(&|_| 1.0) - th,
            sum(&|i| c[i]) - th.powi(2) / 2.0,
            sum(&|i| c[i] * c[i]) - th.powi(3) / 3.0,
            sum(&ac) - th.powi(3) / 6.0,
            sum(&|i| c[i].powi(3)) - th.powi(4) / 4.0,
            sum(&|i| c[i] * ac(i)) - th.powi(4) / 8.0,
            sum(&ac2) - th.powi(4) / 12.0,
            sum(&aac) - th.powi(4) / 24.0,
        ];
        for (q, r) in res.iter().enumerate() {
            assert!(r.abs() < 1e-14, "theta {th}, condition {q}: {r}");
        }
    }
}

/// The largest error of the dense output inside one step of size h from the exact state
/// of the oscillator at t0 = 0.3.
fn local_dense_error(method: Fixed, h: f64) -> f64 {
    let t0 = 0.3;
    let mut worst = 0.0f64;
    method(
        &mut oscillator(),
        t0,
        &[t0.cos(), -t0.sin()],
        t0 + h,
        1,
        &mut |st| {
            let mut out = [0.0; 2];
            for k in 1..8 {
                let t = t0 + h * k as f64 / 8.0;
                st.at(t, &mut out);
                worst = worst
                    .max((out[0] - t.cos()).abs())
                    .max((out[1] + t.sin()).abs());
            }
            Flow::Continue
        },
    )
    .unwrap();
    worst
}

// 3b. Dense output orders: local error O(h^5) for DP5 (order 4), O(h^4) for RODAS4 and
// for the Hermite cubic of RK4 (order 3).
#[test]
fn dense_output_local_orders() {
    for (name, method, lo, hi) in [
        ("dopri5", dopri5_fixed as Fixed, 29.0, 35.0),
        ("rodas4", rodas_fixed, 14.0, 18.0),
        ("rk4", rk4, 14.0, 18.0),
    ] {
        let errs: Vec<f64> = [0.2, 0.1, 0.05, 0.025]
            .iter()
            .map(|&h| local_dense_error(method, h))
            .collect();
        let r = ratios(&errs);
        eprintln!("{name} dense local errors {}, ratios {r:.2?}", sci(&errs));
        assert!(r.iter().all(|r| (lo..hi).contains(r)), "{name}: {r:?}");
    }
}

// 3c. Between the steps of an adaptive run the dense output is as good as at them.
#[test]
fn dense_output_between_adaptive_steps() {
    for rtol in [1e-6, 1e-9] {
        let mut s = oscillator();
        let (mut at_ends, mut between) = (0.0f64, 0.0f64);
        dopri5(
            &mut s,
            0.0,
            &[1.0, 0.0],
            20.0,
            &settings(rtol, rtol, 2),
            &mut NoEvents,
            &mut |st| {
                let t = st.t1();
                at_ends = at_ends.max((st.y1()[0] - t.cos()).abs());
                let mut out = [0.0; 2];
                for k in 1..10 {
                    let t = st.t0() + (st.t1() - st.t0()) * k as f64 / 10.0;
                    st.at(t, &mut out);
                    between = between
                        .max((out[0] - t.cos()).abs())
                        .max((out[1] + t.sin()).abs());
                }
                Flow::Continue
            },
        )
        .unwrap();
        eprintln!("rtol {rtol:e}: at ends {at_ends:.2e}, between {between:.2e}");
        assert!(between < 20.0 * rtol, "{between}");
        assert!(between < 3.0 * at_ends + rtol);
    }
}

/// A ball dropped from 10 m bouncing with restitution e; records impact times.
struct Ball {
    e: f64,
    impacts: Vec<f64>,
    stop_after: usize,
}

impl Events for Ball {
    fn count(&self) -> usize {
        1
    }
    fn eval(&mut self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn on_event(&mut self, which: usize, t: f64, y: &mut [f64]) -> EventAction {
        assert_eq!(which, 0);
        self.impacts.push(t);
        y[1] *= -self.e;
        if self.impacts.len() >= self.stop_after {
            EventAction::Stop
        } else {
            EventAction::Continue
        }
    }
}

fn falling() -> Sys<impl FnMut(f64, &[f64], &mut [f64])> {
    sys(2, |_, y, dy| {
        dy[0] = y[1];
        dy[1] = -9.81;
    })
}

// 4. Events: impact times of a bouncing ball, for both adaptive methods.
#[test]
fn bouncing_ball_impacts() {
    for (name, method) in [("dopri5", dopri5 as Adaptive), ("rosenbrock", rosenbrock)] {
        let t1 = (20.0f64 / 9.81).sqrt();
        // First impact, Stop there.
        let mut ball = Ball {
            e: 0.9,
            impacts: vec![],
            stop_after: 1,
        };
        let mut last_step_end = 0.0;
        let mut height_there = f64::NAN;
        let mut mid_error = 0.0f64;
        let sum = method(
            &mut falling(),
            0.0,
            &[10.0, 0.0],
            100.0,
            &settings(1e-8, 1e-8, 2),
            &mut ball,
            &mut |st| {
                last_step_end = st.t1();
                height_there = st.y1()[0];
                // The cut step's dense output is the full step's, on the shorter span.
                let mut out = [0.0; 2];
                let tm = 0.5 * (st.t0() + st.t1());
                st.at(tm, &mut out);
                mid_error = mid_error.max((out[0] - (10.0 - 0.5 * 9.81 * tm * tm)).abs());
                Flow::Continue
            },
        )
        .unwrap();
        assert!(height_there.abs() < 1e-12, "{height_there}");
        assert!(mid_error < 1e-12, "{mid_error}");
        let rel = (ball.impacts[0] - t1).abs() / t1;
        eprintln!("{name}: first impact rel err {rel:.2e}");
        assert!(rel < 1e-12);
        assert!(sum.stopped_by_event);
        assert_eq!(sum.t_reached, ball.impacts[0]);
        assert_eq!(last_step_end, ball.impacts[0]);
        assert_eq!(sum.events, 1);

        // Twelve bounces: T_{k+1} = T_k + 2 e^k T_1.
        let mut ball = Ball {
            e: 0.9,
            impacts: vec![],
            stop_after: usize::MAX,
        };
        let sum = method(
            &mut falling(),
            0.0,
            &[10.0, 0.0],
            15.0,
            &settings(1e-8, 1e-8, 2),
            &mut ball,
            &mut |_| Flow::Continue,
        )
        .unwrap();
        assert!(!sum.stopped_by_event);
        assert_eq!(sum.t_reached, 15.0);
        let mut expected = t1;
        let mut worst = 0.0f64;
        for (k, &t) in ball.impacts.iter().enumerate() {
            worst = worst.max((t - expected).abs() / expected);
            expected += 2.0 * 0.9f64.powi(k as i32 + 1) * t1;
        }
        // Impacts before 15 s: all with T_k < 15.
        let mut count = 0;
        let mut tk = t1;
        while tk < 15.0 {
            count += 1;
            tk += 2.0 * 0.9f64.powi(count) * t1;
        }
        eprintln!(
            "{name}: {} impacts, worst rel err {worst:.2e}",
            ball.impacts.len()
        );
        assert_eq!(ball.impacts.len(), count as usize);
        assert!(worst < 1e-12, "{worst}");
    }
}

/// Two event functions crossing at the same instant are both reported there.
#[test]
fn simultaneous_events_both_fire() {
    struct Two(Vec<(usize, f64)>);
    impl Events for Two {
        fn count(&self) -> usize {
            2
        }
        fn eval(&mut self, t: f64, _y: &[f64], g: &mut [f64]) {
            g[0] = t - 1.0;
            g[1] = 2.0 * (t - 1.0);
        }
        fn on_event(&mut self, which: usize, t: f64, _y: &mut [f64]) -> EventAction {
            self.0.push((which, t));
            EventAction::Continue
        }
    }
    let mut ev = Two(vec![]);
    let sum = dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        3.0,
        &settings(1e-8, 1e-8, 2),
        &mut ev,
        &mut |_| Flow::Continue,
    )
    .unwrap();
    assert_eq!(ev.0.len(), 2);
    assert_eq!(sum.events, 2);
    assert_eq!((ev.0[0].0, ev.0[1].0), (0, 1));
    assert!((ev.0[0].1 - 1.0).abs() < 1e-14 && ev.0[0].1 == ev.0[1].1);
}

/// A g that is zero at the start, or stays zero, raises nothing; an event exactly at a
/// step end is caught.
#[test]
fn zeros_at_start_and_flat_g() {
    struct Flat(usize);
    impl Events for Flat {
        fn count(&self) -> usize {
            2
        }
        fn eval(&mut self, t: f64, _y: &[f64], g: &mut [f64]) {
            g[0] = 0.0;
            g[1] = t; // zero at t0 only
        }
        fn on_event(&mut self, _w: usize, _t: f64, _y: &mut [f64]) -> EventAction {
            self.0 += 1;
            EventAction::Continue
        }
    }
    let mut ev = Flat(0);
    dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        3.0,
        &settings(1e-8, 1e-8, 2),
        &mut ev,
        &mut |_| Flow::Continue,
    )
    .unwrap();
    assert_eq!(ev.0, 0);
    // t - 1.5 vanishes exactly at the end of a fixed first step of 1.5.
    struct AtEnd(Vec<f64>);
    impl Events for AtEnd {
        fn count(&self) -> usize {
            1
        }
        fn eval(&mut self, t: f64, _y: &[f64], g: &mut [f64]) {
            g[0] = t - 1.5;
        }
        fn on_event(&mut self, _w: usize, t: f64, _y: &mut [f64]) -> EventAction {
            self.0.push(t);
            EventAction::Continue
        }
    }
    let mut ev = AtEnd(vec![]);
    let mut set = settings(1e-3, 1e-3, 1);
    set.h_initial = Some(1.5);
    set.h_max = 1.5;
    dopri5(
        &mut sys(1, |_, _, dy| dy[0] = 1.0),
        0.0,
        &[0.0],
        3.0,
        &set,
        &mut ev,
        &mut |_| Flow::Continue,
    )
    .unwrap();
    assert_eq!(ev.0, vec![1.5]);
}

// 5. Energy of the undamped Duffing oscillator.
#[test]
fn duffing_energy_is_conserved() {
    let mut s = sys(2, |_, y, dy| {
        dy[0] = y[1];
        dy[1] = -y[0] - y[0].powi(3);
    });
    let energy = |y: &[f64]| 0.5 * y[1] * y[1] + 0.5 * y[0] * y[0] + 0.25 * y[0].powi(4);
    let y0 = [1.0, 0.0];
    let e0 = energy(&y0);
    let mut worst = 0.0f64;
    let sum = dopri5(
        &mut s,
        0.0,
        &y0,
        100.0,
        &settings(1e-10, 1e-10, 2),
        &mut NoEvents,
        &mut |st| {
            worst = worst.max((energy(st.y1()) - e0).abs() / e0);
            Flow::Continue
        },
    )
    .unwrap();
    eprintln!("duffing: energy drift {worst:.2e}, {} steps", sum.accepted);
    assert!(worst < 1e-8);
}

/// A forced, damped oscillator x'' + 2 zeta w x' + w^2 x = cos(W t) from rest, against
/// its closed form (steady response plus the decaying free motion): exercises the
/// time dependence, which RODAS4 takes through its finite-difference dg/dt.
#[test]
fn forced_oscillator_closed_form() {
    let (w, zeta, big_w) = (2.0f64, 0.05, 1.5);
    let mut s = sys(2, move |t, y, dy| {
        dy[0] = y[1];
        dy[1] = (big_w * t).cos() - 2.0 * zeta * w * y[1] - w * w * y[0];
    });
    let amp = 1.0 / ((w * w - big_w * big_w).powi(2) + (2.0 * zeta * w * big_w).powi(2)).sqrt();
    let phi = (2.0 * zeta * w * big_w).atan2(w * w - big_w * big_w);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let a = -amp * phi.cos();
    let b = (-amp * big_w * phi.sin() + zeta * w * a) / wd;
    let exact = |t: f64| {
        amp * (big_w * t - phi).cos()
            + (-zeta * w * t).exp() * (a * (wd * t).cos() + b * (wd * t).sin())
    };
    for (name, method) in [("dopri5", dopri5 as Adaptive), ("rosenbrock", rosenbrock)] {
        let mut worst = 0.0f64;
        let sum = method(
            &mut s,
            0.0,
            &[0.0, 0.0],
            20.0,
            &settings(1e-8, 1e-8, 2),
            &mut NoEvents,
            &mut |st| {
                let mut out = [0.0; 2];
                for k in 1..=4 {
                    let t = st.t0() + (st.t1() - st.t0()) * f64::from(k) / 4.0;
                    st.at(t, &mut out);
                    worst = worst.max((out[0] - exact(t)).abs());
                }
                Flow::Continue
            },
        )
        .unwrap();
        eprintln!(
            "forced oscillator, {name}: max err {worst:.2e} (amplitude {amp:.3}), {} steps",
            sum.accepted
        );
        assert!(worst < 1e-6 * amp, "{name}: {worst}");
    }
}

/// Van der Pol, mu = 1000, with its Jacobian.
struct VanDerPol {
    mu: f64,
    analytic: bool,
}

impl OdeSystem for VanDerPol {
    fn len(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        dy[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
    }
    fn jacobian(&mut self, _t: f64, y: &[f64], jac: &mut [f64]) -> bool {
        if self.analytic {
            jac.copy_from_slice(&[
                0.0,
                1.0,
                -2.0 * self.mu * y[0] * y[1] - 1.0,
                self.mu * (1.0 - y[0] * y[0]),
            ]);
        }
        self.analytic
    }
    fn time_derivative(&mut self, _t: f64, _y: &[f64], d: &mut [f64]) -> bool {
        d.fill(0.0);
        self.analytic
    }
}

// 6a. Stiff van der Pol: DP5 detects stiffness; RODAS4 solves it in few steps, and its
// answer converges to y1(3000) = -1.51060693674, the value on which RODAS4 at rtol
// 1e-12 (48,763 steps) and DP5 at rtol 1e-12 (1.7 million steps) agree to 6e-12.
#[test]
fn van_der_pol_stiff() {
    const Y1_3000: f64 = -1.510_606_936_74;
    let y0 = [2.0, 0.0];
    let vdp = |analytic| VanDerPol {
        mu: 1000.0,
        analytic,
    };
    // DP5 on a stretch of the slow branch: every step bound by stability, not accuracy.
    let (_, dp) = end_state(
        dopri5,
        &mut vdp(true),
        &y0,
        0.0,
        30.0,
        &settings(1e-6, 1e-6, 2),
    );
    let (_, ro) = end_state(
        rosenbrock,
        &mut vdp(true),
        &y0,
        0.0,
        30.0,
        &settings(1e-6, 1e-6, 2),
    );
    eprintln!(
        "[0, 30] at rtol 1e-6: dopri5 {} steps, stiff {}; rosenbrock {} steps",
        dp.accepted, dp.stiffness_detected, ro.accepted
    );
    assert!(dp.stiffness_detected);
    assert!(!ro.stiffness_detected);
    assert!(ro.accepted * 100 < dp.accepted);

    for (rtol, analytic, max_steps, max_err) in [
        (1e-7, true, 5000, 5e-6),
        (1e-7, false, 5000, 5e-6),
        (1e-10, true, 20_000, 1e-8),
    ] {
        let (y, sum) = end_state(
            rosenbrock,
            &mut vdp(analytic),
            &y0,
            0.0,
            3000.0,
            &settings(rtol, rtol, 2),
        );
        let err = (y[0] - Y1_3000).abs();
        eprintln!(
            "rosenbrock [0, 3000], rtol {rtol:e}, analytic jacobian {analytic}: {} steps, \
             {} jacobians, {} rhs, y1 = {:.12}, error {err:.2e}",
            sum.accepted, sum.jacobians, sum.rhs_evaluations, y[0]
        );
        assert!(sum.accepted < max_steps);
        assert!(err < max_err);
    }
}

// 6b. Robertson's kinetics to t = 40 against the reference of Hairer & Wanner's test set.
#[test]
fn robertson() {
    let mut s = sys(3, |_, y, dy| {
        dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        dy[2] = 3e7 * y[1] * y[1];
        dy[1] = -dy[0] - dy[2];
    });
    let mut set = settings(1e-8, 1e-12, 3);
    set.tol.atol[1] = 1e-14;
    let (y, sum) = end_state(rosenbrock, &mut s, &[1.0, 0.0, 0.0], 0.0, 40.0, &set);
    let reference = [
        0.715_827_068_719_313_7,
        0.918_553_476_452_940_2e-5,
        0.284_163_745_745_843,
    ];
    let rel: Vec<f64> = (0..3)
        .map(|i| (y[i] - reference[i]).abs() / reference[i])
        .collect();
    eprintln!(
        "robertson: {y:?}, rel err {rel:?}, {} steps, {} jacobians",
        sum.accepted, sum.jacobians
    );
    assert!(rel.iter().all(|&r| r < 1e-6), "{rel:?}");
    assert!(sum.accepted < 1000);
}

// 8. Failures are errors.
#[test]
fn failures_are_reported() {
    // NaN in the rhs past t = 1.
    let mut s = sys(1, |t, _, dy| dy[0] = if t > 1.0 { f64::NAN } else { 1.0 });
    let r = dopri5(
        &mut s,
        0.0,
        &[0.0],
        2.0,
        &settings(1e-8, 1e-8, 1),
        &mut NoEvents,
        &mut |_| Flow::Continue,
    );
    eprintln!("NaN past t = 1: {r:?}");
    match r {
        Err(OdeError::NotFinite { t }) => {
            assert!((t - 1.0).abs() < 1e-9 && t <= 1.0, "t = {t}")
        }
        other => panic!("{other:?}"),
    }
    let r = rosenbrock(
        &mut s,
        0.0,
        &[0.0],
        2.0,
        &settings(1e-8, 1e-8, 1),
        &mut NoEvents,
        &mut |_| Flow::Continue,
    );
    assert!(matches!(r, Err(OdeError::NotFinite { .. })), "{r:?}");
    let r = rk4(&mut s, 0.0, &[0.0], 2.0, 10, &mut |_| Flow::Continue);
    assert!(matches!(r, Err(OdeError::NotFinite { .. })), "{r:?}");
    // NaN everywhere.
    let mut s = sys(1, |_, _, dy| dy[0] = f64::NAN);
    let r = dopri5(
        &mut s,
        0.0,
        &[0.0],
        2.0,
        &settings(1e-8, 1e-8, 1),
        &mut NoEvents,
        &mut |_| Flow::Continue,
    );
    assert_eq!(r, Err(OdeError::NotFinite { t: 0.0 }));
    // NaN initial state.
    let r = dopri5(
        &mut oscillator(),
        0.0,
        &[f64::NAN, 0.0],
        2.0,
        &settings(1e-8, 1e-8, 2),
        &mut NoEvents,
        &mut |_| Flow::Continue,
    );
    assert_eq!(r, Err(OdeError::NotFinite { t: 0.0 }));
    // A step budget.
    let mut set = settings(1e-10, 1e-10, 2);
    set.max_steps = 10;
    let r = dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        100.0,
        &set,
        &mut NoEvents,
        &mut |_| Flow::Continue,
    );
    assert!(
        matches!(r, Err(OdeError::TooManySteps { max_steps: 10, .. })),
        "{r:?}"
    );
    // Finite-time blow-up y' = y^2, y(0) = 1 at t = 1.
    let mut s = sys(1, |_, y, dy| dy[0] = y[0] * y[0]);
    let r = dopri5(
        &mut s,
        0.0,
        &[1.0],
        2.0,
        &settings(1e-8, 1e-8, 1),
        &mut NoEvents,
        &mut |_| Flow::Continue,
    );
    eprintln!("y' = y^2 from y(0) = 1: {r:?}");
    match r {
        Err(OdeError::StepCollapsed { t, .. }) | Err(OdeError::NotFinite { t }) => {
            assert!((t - 1.0).abs() < 1e-3, "{t}")
        }
        other => panic!("{other:?}"),
    }
    // An event function that turns NaN.
    struct Bad;
    impl Events for Bad {
        fn count(&self) -> usize {
            1
        }
        fn eval(&mut self, t: f64, _y: &[f64], g: &mut [f64]) {
            g[0] = if t > 0.5 { f64::NAN } else { 1.0 };
        }
        fn on_event(&mut self, _w: usize, _t: f64, _y: &mut [f64]) -> EventAction {
            EventAction::Continue
        }
    }
    let r = dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        2.0,
        &settings(1e-8, 1e-8, 2),
        &mut Bad,
        &mut |_| Flow::Continue,
    );
    assert!(
        matches!(r, Err(OdeError::NotFinite { t }) if t <= 0.5),
        "{r:?}"
    );
    // Arguments.
    let arg = |r: Result<Summary, OdeError>| matches!(r, Err(OdeError::Argument(_)));
    let run = |y0: &[f64], t1: f64, set: &Settings| {
        dopri5(
            &mut oscillator(),
            0.0,
            y0,
            t1,
            set,
            &mut NoEvents,
            &mut |_| Flow::Continue,
        )
    };
    assert!(arg(run(&[1.0], 1.0, &settings(1e-6, 1e-6, 2))));
    assert!(arg(run(&[1.0, 0.0], 1.0, &settings(1e-6, 1e-6, 3))));
    assert!(arg(run(&[1.0, 0.0], -1.0, &settings(1e-6, 1e-6, 2))));
    assert!(arg(run(&[1.0, 0.0], f64::NAN, &settings(1e-6, 1e-6, 2))));
    assert!(arg(run(&[1.0, 0.0], 1.0, &settings(0.0, 1e-6, 2))));
    assert!(arg(run(&[1.0, 0.0], 1.0, &settings(1e-6, 0.0, 2))));
    assert!(arg(run(&[1.0, 0.0], 1.0, &settings(1e-6, f64::NAN, 2))));
    let mut bad_h = settings(1e-6, 1e-6, 2);
    bad_h.h_initial = Some(-1.0);
    assert!(arg(run(&[1.0, 0.0], 1.0, &bad_h)));
    assert!(arg(rk4(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        1.0,
        0,
        &mut |_| Flow::Continue
    )));
    // Display is plain English.
    let msg = OdeError::TooManySteps {
        t: 1.0,
        max_steps: 5,
    }
    .to_string();
    assert!(msg.contains("more than 5"));
}

/// Trivial problems: a zero-length interval, no components, a callback that stops.
#[test]
fn trivial_runs() {
    let mut calls = 0;
    let sum = dopri5(
        &mut oscillator(),
        1.0,
        &[1.0, 0.0],
        1.0,
        &settings(1e-6, 1e-6, 2),
        &mut NoEvents,
        &mut |_| {
            calls += 1;
            Flow::Continue
        },
    )
    .unwrap();
    assert_eq!((calls, sum.accepted, sum.t_reached), (0, 0, 1.0));
    for method in [dopri5, rosenbrock] {
        let sum = method(
            &mut sys(0, |_, _, _| {}),
            0.0,
            &[],
            5.0,
            &settings(1e-6, 1e-6, 0),
            &mut NoEvents,
            &mut |_| Flow::Continue,
        )
        .unwrap();
        assert_eq!(sum.t_reached, 5.0);
        assert!(sum.accepted < 20);
    }
    let sum = rk4(&mut sys(0, |_, _, _| {}), 0.0, &[], 5.0, 3, &mut |_| {
        Flow::Continue
    })
    .unwrap();
    assert_eq!(sum.accepted, 3);
    let mut n = 0;
    let sum = dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        10.0,
        &settings(1e-6, 1e-6, 2),
        &mut NoEvents,
        &mut |st| {
            n += 1;
            if st.t1() > 2.0 {
                Flow::Stop
            } else {
                Flow::Continue
            }
        },
    )
    .unwrap();
    assert!(sum.t_reached > 2.0 && sum.t_reached < 10.0);
    assert_eq!(sum.accepted, n);
    // The last step lands on t_end exactly.
    let mut last = 0.0;
    dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        0.1 + 0.2,
        &settings(1e-6, 1e-6, 2),
        &mut NoEvents,
        &mut |st| {
            last = st.t1();
            Flow::Continue
        },
    )
    .unwrap();
    assert_eq!(last, 0.1 + 0.2);
    // h_last continues where the controller was, not at the sliver that landed.
    let mut lengths = vec![];
    let sum = dopri5(
        &mut oscillator(),
        0.0,
        &[1.0, 0.0],
        10.0,
        &settings(1e-6, 1e-6, 2),
        &mut NoEvents,
        &mut |st| {
            lengths.push(st.t1() - st.t0());
            Flow::Continue
        },
    )
    .unwrap();
    let typical = lengths[lengths.len() / 2];
    eprintln!("h_last {} (a typical step {typical})", sum.h_last);
    assert!(sum.h_last > 0.5 * typical && sum.h_last < 10.0 * typical);
}

/// A Rosenbrock matrix I/(h gamma) - J that is singular at the first step size (J = 4,
/// h gamma = 1/4) costs a rejection, not the run.
#[test]
fn singular_rosenbrock_matrix_is_a_rejection() {
    struct Growth;
    impl OdeSystem for Growth {
        fn len(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = 4.0 * y[0];
        }
        fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut [f64]) -> bool {
            jac[0] = 4.0;
            true
        }
    }
    let mut e = [1.0 / (1.0 * RO_GAMMA) - 4.0];
    assert!(!lu_factor(&mut e, 1, &mut [0]));
    let mut s = Growth;
    let mut set = settings(1e-8, 1e-8, 1);
    set.h_initial = Some(1.0);
    let (y, sum) = end_state(rosenbrock, &mut s, &[1.0], 0.0, 1.0, &set);
    assert!(sum.rejected >= 1);
    assert!((y[0] - 4f64.exp()).abs() < 1e-6 * 4f64.exp(), "{}", y[0]);
}

#[test]
fn lu_solves_and_detects_singularity() {
    let n = 4;
    let a = [
        0.0, 2.0, 1.0, -1.0, 1.0, 1.0, 0.0, 3.0, -2.0, 0.5, 4.0, 1.0, 3.0, -1.0, 2.0, 0.0,
    ];
    let x = [1.0, -2.0, 0.5, 3.0];
    let mut b: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| a[i * n + j] * x[j]).sum())
        .collect();
    let mut lu = a.to_vec();
    let mut piv = vec![0; n];
    assert!(lu_factor(&mut lu, n, &mut piv));
    lu_solve(&lu, n, &piv, &mut b);
    for i in 0..n {
        assert!((b[i] - x[i]).abs() < 1e-14);
    }
    let mut sing = vec![1.0, 2.0, 2.0, 4.0];
    assert!(!lu_factor(&mut sing, 2, &mut [0, 0]));
}

/// A chain of N unit masses between walls, unit springs: the closed form by modes,
/// x_i(t) = sum_k a_k sin(k pi i/(N+1)) cos(w_k t), w_k = 2 sin(k pi / (2 (N+1))).
fn chain_run(masses: usize, rtol: f64) -> (f64, Summary, f64) {
    let n = masses;
    let mut s = sys(2 * n, move |_, y, dy| {
        let (x, v) = y.split_at(n);
        let (dx, dv) = dy.split_at_mut(n);
        dx.copy_from_slice(v);
        for i in 0..n {
            let left = if i > 0 { x[i - 1] } else { 0.0 };
            let right = if i + 1 < n { x[i + 1] } else { 0.0 };
            dv[i] = left - 2.0 * x[i] + right;
        }
    });
    let mut y0 = vec![0.01; n];
    y0.extend(vec![0.0; n]);
    let t_end = 10.0;
    let start = std::time::Instant::now();
    let (y, sum) = end_state(
        dopri5,
        &mut s,
        &y0,
        0.0,
        t_end,
        &settings(rtol, rtol * 1e-2, 2 * n),
    );
    let elapsed = start.elapsed().as_secs_f64();
    let m = (n + 1) as f64;
    let pi = std::f64::consts::PI;
    let mut worst = 0.0f64;
    let amp: Vec<f64> = (1..=n)
        .map(|k| {
            (2.0 / m)
                * (1..=n)
                    .map(|i| 0.01 * (k as f64 * pi * i as f64 / m).sin())
                    .sum::<f64>()
        })
        .collect();
    for i in 1..=n {
        let x: f64 = (1..=n)
            .map(|k| {
                let w = 2.0 * (k as f64 * pi / (2.0 * m)).sin();
                amp[k - 1] * (k as f64 * pi * i as f64 / m).sin() * (w * t_end).cos()
            })
            .sum();
        worst = worst.max((y[i - 1] - x).abs());
    }
    (worst, sum, elapsed)
}

#[test]
fn chain_of_masses_matches_modes() {
    let (err, sum, _) = chain_run(200, 1e-9);
    eprintln!(
        "chain of 200: max err {err:.2e} (amplitude 0.01), {} steps",
        sum.accepted
    );
    assert!(err < 1e-9);
    assert_eq!(sum.rhs_evaluations, 6 * (sum.accepted + sum.rejected) + 2);
}

/// Timings for the report: `--ignored --nocapture` in an optimized build. Each run is
/// repeated and the fastest kept, the usual guard against a busy machine.
#[test]
#[ignore]
fn timings() {
    let runs = 7;
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..runs {
        let (err, sum, secs) = chain_run(1000, 1e-9);
        best = best.min(secs);
        last = Some((err, sum));
    }
    let (err, sum) = last.unwrap();
    eprintln!(
        "chain of 1000 masses (2000 states), 10 s, rtol 1e-9: {:.3} ms, {} accepted, \
         {} rejected, {} rhs, max err {err:.2e} (amplitude 0.01)",
        best * 1e3,
        sum.accepted,
        sum.rejected,
        sum.rhs_evaluations
    );
    let t_end = 1000.0 * 2.0 * std::f64::consts::PI / 1.2;
    for (name, method) in [("dopri5", dopri5 as Adaptive), ("rosenbrock", rosenbrock)] {
        let mut best = f64::INFINITY;
        let mut last = None;
        for _ in 0..runs {
            let mut s = sys(2, |t, y, dy| {
                dy[0] = y[1];
                dy[1] = 0.5 * (1.2 * t).cos() - 0.1 * y[1] - y[0] - y[0].powi(3);
            });
            let start = std::time::Instant::now();
            let mut x = 0.0;
            let sum = method(
                &mut s,
                0.0,
                &[0.0, 0.0],
                t_end,
                &settings(1e-9, 1e-9, 2),
                &mut NoEvents,
                &mut |st| {
                    x = st.y1()[0];
                    Flow::Continue
                },
            )
            .unwrap();
            best = best.min(start.elapsed().as_secs_f64());
            last = Some((x, sum));
        }
        let (x, sum) = last.unwrap();
        eprintln!(
            "forced Duffing, 1000 periods, rtol 1e-9, {name}: {:.3} ms, {} accepted, \
             {} rejected, {} rhs, x(end) = {x:.10}",
            best * 1e3,
            sum.accepted,
            sum.rejected,
            sum.rhs_evaluations,
        );
    }
}
