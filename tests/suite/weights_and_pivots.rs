//! Issue 17, "no silent wrong number": each case that printed a plausible but wrong number,
//! through the real pipeline, against a closed form derived in the test's comment. The
//! tolerance is stated with each assertion: 1e-9 relative where the route is exact (a
//! direct or modal solve of the same equations), looser only where the closed form itself
//! is rounded.

use crate::common::{get, run};
use std::f64::consts::PI;

const G: f64 = 9.81;

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

// ------------------------------------------------------------------ gravity on bodies

/// A free bar (40 kg, 2 m, centre at 1 m) on two springs at its ends, carrying a 10 kg
/// motor at 0.4 m. With u_A = x - theta, u_B = x + theta (d - cg = -1 m, +1 m), and the
/// motor's weight at d - cg = -0.6 m:
///   on x (forces)         -k_A u_A - k_B u_B - (40 + 10) g = 0
///   on theta (moments)    -k_A u_A (-1 m) - k_B u_B (1 m) - 10 g (-0.6 m) = 0
/// that is k_A u_A + k_B u_B = -490.5 N and k_A u_A - k_B u_B = -58.86 N.
/// So k_A u_A = -274.68 N, k_B u_B = -215.82 N, x = (u_A + u_B)/2 = -14.061 mm,
/// theta = (u_B - u_A)/2 = -3.270e-4 rad. The bug kept only the x term of the motor's
/// weight (x = -14.306 mm, theta = -2.044e-3 rad, 245.3 N in each spring). Listing the
/// bar's angle instead of its x says the same: its points move along one vertical line.
#[test]
fn a_carried_mass_on_a_free_bar_weighs_at_its_point() {
    let (ka, kb) = (20e3, 15e3);
    let fa = (-490.5 - 58.86) / 2.0;
    let fb = (-490.5 + 58.86) / 2.0;
    let (ua, ub) = (fa / ka, fb / kb);
    for along in ["beam.x", "beam.angle", "beam.x, beam.angle"] {
        let out = run(&format!(
            "bar beam {{ mass = 40 kg, length = 2 m }}\nmass motor = 10 kg at beam@0.4 m\n\
             spring kA = 20 kN/m between ground and beam@0 m\n\
             spring kB = 15 kN/m between ground and beam@2 m\n\
             gravity along {along}\nanalysis static\n"
        ));
        let x = get(&out, 0, "displacement", &["beam.x"]);
        let th = get(&out, 0, "displacement", &["beam.angle"]);
        assert!(close(x, (ua + ub) / 2.0, 1e-9), "{along}: x = {x}");
        assert!(close(th, (ub - ua) / 2.0, 1e-9), "{along}: angle = {th}");
        assert!(close(x, -14.061e-3, 1e-4), "{along}: x = {x}");
        assert!(close(th, -3.27e-4, 1e-9), "{along}: angle = {th}");
        // Tension positive: both springs are compressed.
        assert!(close(get(&out, 0, "force", &["kA"]), fa, 1e-9));
        assert!(close(get(&out, 0, "force", &["kB"]), fb, 1e-9));
    }
}

/// The same rule on a disk with a moving centre (`motion = free`): 2 kg, r = 0.1 m,
/// carrying 1 kg at P@0.05 m, springs at P@-0.1 m (1 kN/m) and P@0.1 m (3 kN/m), and only
/// the angle listed. u_A = x - 0.1 angle, u_B = x + 0.1 angle:
///   k_A u_A + k_B u_B = -3 g = -29.43 N
///   on the angle: 0.1 k_A u_A - 0.1 k_B u_B - 1 kg g 0.05 m = 0, k_A u_A - k_B u_B = 4.905 N
/// so k_A u_A = -12.2625 N, k_B u_B = -17.1675 N: x = -8.9925 mm, angle = 0.0327 rad.
#[test]
fn a_free_disk_with_its_angle_listed_weighs_through_its_centre_too() {
    let out = run(
        "disk P { mass = 2 kg, radius = 0.1 m, motion = free }\nmass m = 1 kg at P@0.05 m\n\
         spring kA = 1 kN/m between ground and P@-0.1 m\nspring kB = 3 kN/m between ground and P@0.1 m\n\
         gravity along P.angle\nanalysis static\n",
    );
    let (ua, ub) = (-12.2625 / 1e3, -17.1675 / 3e3);
    let x = get(&out, 0, "displacement", &["P.x"]);
    let th = get(&out, 0, "displacement", &["P.angle"]);
    assert!(close(x, (ua + ub) / 2.0, 1e-9), "x = {x}");
    assert!(close(th, (ub - ua) / 0.2, 1e-9), "angle = {th}");
}

/// A free bar pinned to ground at end A is a bar pivoted there (one coordinate). Bar
/// 40 kg, 2 m; motor 10 kg at 0.4 m; spring 15 kN/m at 2 m; the bar's x listed. About A,
/// the weights' moment is 40 g 1 m + 10 g 0.4 m = 431.64 N*m against k L^2 = 60 kN*m/rad:
/// angle = 7.194e-3 rad, and the centre moves x = 1 m * angle. `equivalent` reports the
/// static deflection of the kept coordinate (whichever of x and angle the pin keeps, the
/// number is 7.194e-3 in m or rad). The bug counted the motor's weight with arm 1 m.
#[test]
fn equivalent_static_deflection_of_a_pinned_free_bar_with_a_carried_mass() {
    let out = run(
        "bar beam { mass = 40 kg, length = 2 m }\nmass motor = 10 kg at beam@0.4 m\n\
         pin A between ground and beam@0 m\nspring kB = 15 kN/m between ground and beam@2 m\n\
         gravity along beam.x\nanalysis equivalent\nanalysis static\n",
    );
    let want = (40.0 * G * 1.0 + 10.0 * G * 0.4) / (15e3 * 4.0);
    let d = get(&out, 0, "static_deflection", &[]);
    assert!(close(d, want, 1e-9), "{d} vs {want}");
    // The pivoted bar, the same hardware, agrees.
    let pivoted = run(
        "bar beam { mass = 40 kg, length = 2 m, pivot = 0 m }\nmass motor = 10 kg at beam@0.4 m\n\
         spring kB = 15 kN/m between ground and beam@2 m\n\
         gravity along beam\nanalysis static\n",
    );
    let th = get(&pivoted, 0, "displacement", &["beam"]);
    assert!(close(th, -want, 1e-9), "{th} vs {}", -want);
}

/// A pendulum (1 kg, 0.5 m) hung from a block (3 kg) on a vertical spring (300 N/m), the
/// block's coordinate listed as vertical. Linearized about hanging, the bob moves with
/// the block vertically and swings horizontally: T = 1/2 (M + m) y'^2 + 1/2 m L^2 theta'^2,
/// no coupling. So the static deflection is (M + m) g / k = -0.1308 m (the bob's weight
/// loads the block; it was left out), the angle stays 0, and the modes are sqrt(k/(M+m)) =
/// 8.660 rad/s and sqrt(g/L) = 4.429 rad/s (the coupling of a horizontal pivot was used).
#[test]
fn a_pendulum_on_a_vertically_moving_block() {
    let out = run(
        "mass block = 3 kg\nspring k = 300 N/m between ground and block\n\
         pendulum p { mass = 1 kg, length = 0.5 m } at block\n\
         gravity along block\nanalysis static\nanalysis modes\n",
    );
    let y = get(&out, 0, "displacement", &["block"]);
    assert!(close(y, -4.0 * G / 300.0, 1e-9), "{y}");
    assert!(get(&out, 0, "displacement", &["p"]).abs() < 1e-12);
    let w1 = get(&out, 1, "frequency", &["1"]);
    let w2 = get(&out, 1, "frequency", &["2"]);
    assert!(close(w1, (G / 0.5f64).sqrt(), 1e-9), "{w1}");
    assert!(close(w2, (300.0f64 / 4.0).sqrt(), 1e-9), "{w2}");
}

// ------------------------------------------------------------------ pivot motion

/// A pendulum (L = 0.6 m) hung from a support moving Y sin(w t) horizontally:
/// m L^2 theta'' + m g L theta = -m L y'', so theta / Y = w^2 / (g - w^2 L).
fn swing_per_unit(w: f64) -> f64 {
    w * w / (G - w * w * 0.6)
}

#[test]
fn a_pendulum_on_a_moving_support_harmonic() {
    let out = run(
        "support top = harmonic(amplitude = 5 mm, frequency = 0.5 Hz)\n\
         pendulum p { mass = 0.5 kg, length = 0.6 m } at top\nanalysis harmonic\n",
    );
    let want = 5e-3 * swing_per_unit(PI);
    let got = get(&out, 0, "amplitude", &["p"]);
    assert!(close(got, want, 1e-9), "{got} vs {want}");
    assert!(close(got, 0.01269, 1e-3), "{got}");
}

/// `analysis frf { input = top }`: the support's acceleration is the whole input (no
/// spring or damper touches it), H(w) = w^2 / (g - w^2 L) at every frequency evaluated,
/// by both routes. The input lacked -w^2 m_col: H was 0.
#[test]
fn a_pendulum_on_a_moving_support_frf_modal_and_direct() {
    for method in ["modal", "direct"] {
        let out = run(&format!(
            "support top = harmonic(amplitude = 5 mm, frequency = 0.5 Hz)\n\
             pendulum p {{ mass = 0.5 kg, length = 0.6 m }} at top\n\
             analysis frf {{ input = top, output = p, from = 0.5 rad/s, to = 12 rad/s, points = 40, method = {method} }}\n"
        ));
        let Some(r) = out.runs[0].result::<vib::analysis::frequency::frf::FrfResult>() else {
            panic!("not an frf run")
        };
        assert!(r.omegas.len() >= 40);
        for (w, h) in r.omegas.iter().zip(&r.h) {
            let want = swing_per_unit(*w);
            assert!(close(h.re, want, 1e-8), "{method} w = {w}: {h} vs {want}");
            assert!(h.im.abs() <= 1e-12 * want.abs(), "{method} w = {w}: {h}");
        }
    }
}

/// The support moving as the sum of two harmonics (5 mm at 0.5 Hz, 2 mm at 1 Hz): each
/// drives theta_i = Y_i w_i^2 / (g - w_i^2 L) (undamped: in phase or opposite), so the
/// bound is |theta_1| + |theta_2| and the peak over the common period (2 s) is
/// max |theta_1 sin(w_1 t) + theta_2 sin(w_2 t)|, found here by sampling.
#[test]
fn a_pendulum_on_a_support_moving_as_a_sum_of_harmonics() {
    let out = run(
        "support top = harmonic(amplitude = 5 mm, frequency = 0.5 Hz) + harmonic(amplitude = 2 mm, frequency = 1 Hz)\n\
         pendulum p { mass = 0.5 kg, length = 0.6 m } at top\nanalysis harmonic\n",
    );
    let (w1, w2) = (PI, 2.0 * PI);
    let (t1, t2) = (5e-3 * swing_per_unit(w1), 2e-3 * swing_per_unit(w2));
    let bound = get(&out, 0, "bound", &["p"]);
    assert!(close(bound, t1.abs() + t2.abs(), 1e-9), "{bound}");
    let mut best: f64 = 0.0;
    for i in 0..200_000 {
        let t = i as f64 * 2.0 / 200_000.0;
        best = best.max((t1 * (w1 * t).sin() + t2 * (w2 * t).sin()).abs());
    }
    let peak = get(&out, 0, "peak", &["p"]);
    assert!(close(peak, best, 1e-6), "{peak} vs {best}");
}

/// A pendulum (m = 2 kg, L = 0.6 m) hung from a block (M = 3 kg, k = 100 N/m), a force
/// F sin(w t) on the block. With q = (x, theta):
///   M = [[M + m, m L], [m L, m L^2]], K = [[k, 0], [0, m g L]],
/// (K - w^2 M) X = (F, 0), solved here by Cramer's rule, against `harmonic` at 5 rad/s and
/// against `frf` (both routes) at every frequency it evaluates.
#[test]
fn a_pendulum_on_a_moving_block_against_the_two_by_two() {
    let (mb, m, l, k) = (3.0, 2.0, 0.6, 100.0);
    let x_of = |w: f64| {
        let a = k - w * w * (mb + m);
        let b = -w * w * m * l;
        let d = m * G * l - w * w * m * l * l;
        let det = a * d - b * b;
        (d / det, -b / det) // per newton
    };
    let model = "mass block = 3 kg\nspring k = 100 N/m between ground and block\n\
        pendulum p { mass = 2 kg, length = 0.6 m } at block\n\
        force F = harmonic(amplitude = 10 N, frequency = 5 rad/s) on block\n";
    let out = run(&format!("{model}analysis harmonic\n"));
    let (x, th) = x_of(5.0);
    assert!(close(
        get(&out, 0, "amplitude", &["block"]),
        10.0 * x.abs(),
        1e-9
    ));
    assert!(close(
        get(&out, 0, "amplitude", &["p"]),
        10.0 * th.abs(),
        1e-9
    ));
    for method in ["modal", "direct"] {
        let out = run(&format!(
            "{model}analysis frf {{ input = F, output = p, from = 1 rad/s, to = 20 rad/s, points = 30, method = {method} }}\n"
        ));
        let Some(r) = out.runs[0].result::<vib::analysis::frequency::frf::FrfResult>() else {
            panic!("not an frf run")
        };
        for (w, h) in r.omegas.iter().zip(&r.h) {
            let want = x_of(*w).1;
            assert!(close(h.re, want, 1e-8), "{method} w = {w}: {h} vs {want}");
        }
    }
}

// ------------------------------------------------------------------ initial conditions

/// `initial m { displacement }` and `initial m { velocity }` written apart merge: x(t) =
/// x0 cos(w t) + v0 / w sin(w t), w = sqrt(100 / 1) = 10 rad/s, by the exact integrator
/// (1e-9 relative). The second statement used to drop the first's displacement.
#[test]
fn two_initial_statements_on_one_coordinate_merge() {
    let out = run("mass m = 1 kg\nspring k = 100 N/m between ground and m\n\
         initial m { displacement = 1 mm }\ninitial m { velocity = 0.1 m/s }\n\
         analysis transient { until = 0.3 s, method = exact, times = [0.1 s, 0.3 s] }\n");
    for (i, t) in [(1, 0.1f64), (2, 0.3)] {
        let want = 1e-3 * (10.0 * t).cos() + 0.1 / 10.0 * (10.0 * t).sin();
        let got = get(&out, 0, "displacement", &[&i.to_string(), "m"]);
        assert!(close(got, want, 1e-9), "t = {t}: {got} vs {want}");
    }
}
