//! Mechanisms through the real pipeline: gears, cables over pulleys, pin joints, disks with
//! a moving centre and rolling disks, and the multi-point beam spring. Each is checked
//! against a closed form or a second route that does not use the new element.

use crate::common::{get, run};

fn freqs(src: &str, n: usize) -> Vec<f64> {
    let out = run(src);
    (1..=n)
        .map(|i| get(&out, 0, "frequency", &[&i.to_string()]))
        .collect()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1e-300)
}

/// Motor - shaft - pinion, meshing with a gear - shaft - load, against the same train with
/// the gear side reflected onto the motor shaft by hand (J n^2, k n^2, n = w_gear / w_pinion
/// = 1/3), through the library's `reflected_inertia` and `reflected_stiffness`.
#[test]
fn gear_mesh_equals_the_reflected_single_shaft_model() {
    let train = |mesh: &str| {
        format!(
            "disk motor = 0.5 kg*m^2\ndisk pinion = 0.01 kg*m^2 {{ radius = 50 mm }}\n\
             disk wheel = 0.05 kg*m^2 {{ radius = 150 mm }}\ndisk load = 2 kg*m^2\n\
             spring s1 = 1000 N*m/rad between motor and pinion\n\
             spring s2 = 4000 N*m/rad between wheel and load\n{mesh}\nanalysis modes\n"
        )
    };
    let reflected = "disk motor = 0.5 kg*m^2\n\
        disk pinion = 0.01 kg*m^2 + reflected_inertia(inertia = 0.05 kg*m^2, ratio = 1/3)\n\
        disk load = reflected_inertia(inertia = 2 kg*m^2, ratio = 1/3)\n\
        spring s1 = 1000 N*m/rad between motor and pinion\n\
        spring s2 = reflected_stiffness(stiffness = 4000 N*m/rad, ratio = 1/3) between pinion and load\n\
        analysis modes\n";
    let want = freqs(reflected, 3);
    for mesh in [
        "gear mesh between pinion and wheel { ratio = 3 }",
        "gear mesh between pinion and wheel { teeth = [20, 60] }",
        "gear mesh between pinion and wheel",
        "gear mesh between pinion and wheel { ratio = 3, sense = same }",
    ] {
        let got = freqs(&train(mesh), 3);
        assert!(got[0].abs() < 1e-6, "{mesh}: rigid-body mode {got:?}");
        for i in 1..3 {
            assert!(close(got[i], want[i], 1e-9), "{mesh}: {got:?} vs {want:?}");
        }
    }
}

/// A block hanging on a cable wound on a pulley (J, r), a spring k on the pulley's rim:
/// m_eq = m + J / r^2, k_eq = k (SP 3.12's reduction, written as hardware).
#[test]
fn cable_over_a_pulley_gives_m_plus_j_over_r_squared() {
    let out = run(
        "disk P = 0.1 kg*m^2 { radius = 0.1 m }\nmass block = 10 kg\n\
        cable c between block and P@-0.1 m\nspring k = 1.6e5 N/m between ground and P.rim\n\
        analysis equivalent\n",
    );
    let m = get(&out, 0, "mass", &[]);
    let k = get(&out, 0, "stiffness", &[]);
    assert!(close(m, 10.0 + 0.1 / 0.01, 1e-12), "{m}");
    assert!(close(k, 1.6e5, 1e-12), "{k}");
}

/// A free bar pinned to ground at end A is a bar pivoted at A.
#[test]
fn pin_to_ground_is_a_pivot() {
    let springs = "spring kB = 3 kN/m between ground and AB@2 m\nspring kM = 1 kN/m between ground and AB@1.5 m\nanalysis modes\n";
    let pivoted = freqs(
        &format!("bar AB {{ mass = 10 kg, length = 2 m, pivot = 0 m }}\n{springs}"),
        1,
    );
    let pinned = freqs(
        &format!(
            "bar AB {{ mass = 10 kg, length = 2 m }}\npin A between ground and AB@0 m\n{springs}"
        ),
        1,
    );
    assert!(
        close(pinned[0], pivoted[0], 1e-9),
        "{pinned:?} vs {pivoted:?}"
    );
    // Closed form: I_A = m L^2 / 3, k_t = kB L^2 + kM (1.5 m)^2.
    let w = ((3000.0f64 * 4.0 + 1000.0 * 2.25) / (10.0 * 4.0 / 3.0)).sqrt();
    assert!(close(pivoted[0], w, 1e-12));
}

/// Two bars pinned end to end (the second hangs on the first's tip) against the same
/// linkage written with `constrain`.
#[test]
fn pin_joint_between_two_bars_matches_constrain() {
    let common = "bar AB { mass = 4 kg, length = 1 m, pivot = 0 m }\n\
        bar CD { mass = 2 kg, length = 1 m, pivot = 1 m }\n\
        spring k1 = 2 kN/m between ground and AB@0.5 m\n\
        spring k2 = 1 kN/m between ground and CD@0.5 m\nanalysis modes\n";
    let pinned = freqs(&format!("{common}pin B between AB@1 m and CD@0 m\n"), 1);
    // CD@0 m moves (0 - 1 m) CD and AB@1 m moves 1 m AB, so CD = -AB.
    let constrained = freqs(&format!("{common}constrain CD = -AB\n"), 1);
    assert!(
        close(pinned[0], constrained[0], 1e-12),
        "{pinned:?} {constrained:?}"
    );
}

/// A uniform cylinder rolling without slip, springs at its centre and at its top:
/// w^2 = (k1 + 4 k2) / (m + J / r^2) = (k1 + 4 k2) / (3 m / 2).
#[test]
fn rolling_cylinder_with_springs_at_centre_and_top() {
    let f = freqs(
        "disk W { mass = 10 kg, radius = 0.2 m, motion = rolling }\n\
         spring k1 = 3000 N/m between ground and W\n\
         spring k2 = 1000 N/m between ground and W.top\nanalysis modes\n",
        1,
    );
    assert!(close(f[0], (7000.0f64 / 15.0).sqrt(), 1e-12), "{f:?}");
    // A given inertia replaces m r^2 / 2: a thin ring (J = m r^2), m_eq = 2 m.
    let ring = freqs(
        "disk W = 0.4 kg*m^2 { mass = 10 kg, radius = 0.2 m, motion = rolling }\n\
         spring k1 = 3000 N/m between ground and W.centre\nanalysis modes\n",
        1,
    );
    assert!(close(ring[0], (3000.0f64 / 20.0).sqrt(), 1e-12), "{ring:?}");
}

/// A cylinder rolling on a cart: T = 1/2 M xc'^2 + 1/2 m x'^2 + 1/2 J ((x - xc)/r)'^2, so
/// M = [[M + J/r^2, -J/r^2], [-J/r^2, m + J/r^2]], K = diag(K, k); the two roots of
/// det(K - w^2 M) = 0.
#[test]
fn cylinder_rolling_on_a_cart() {
    let (mc, kc, m, k, r) = (20.0f64, 8000.0f64, 5.0f64, 2000.0f64, 0.1f64);
    let j = m * r * r / 2.0;
    let f = freqs(
        "mass cart = 20 kg\nspring K = 8000 N/m between ground and cart\n\
         disk C { mass = 5 kg, radius = 0.1 m, motion = rolling, surface = cart }\n\
         spring k = 2000 N/m between ground and C\nanalysis modes\n",
        2,
    );
    let (m11, m12, m22) = (mc + j / (r * r), -j / (r * r), m + j / (r * r));
    // det = (K - l m11)(k - l m22) - l^2 m12^2 = a l^2 + b l + c
    let a = m11 * m22 - m12 * m12;
    let b = -(kc * m22 + k * m11);
    let c = kc * k;
    let disc = (b * b - 4.0 * a * c).sqrt();
    let l1 = (-b - disc) / (2.0 * a);
    let l2 = (-b + disc) / (2.0 * a);
    assert!(close(f[0], l1.sqrt(), 1e-10), "{f:?} vs {}", l1.sqrt());
    assert!(close(f[1], l2.sqrt(), 1e-10), "{f:?} vs {}", l2.sqrt());
}

/// A block hanging from the centre of a pulley in a cable loop: the left strand is tied to
/// the ceiling, the right one to a spring k. The centre moves x, the right strand 2x, so
/// w^2 = 4 k / (m_block + m_pulley + J / r^2).
#[test]
fn block_on_a_moving_pulley() {
    let f = freqs(
        "disk P = 0.005 kg*m^2 { mass = 1 kg, radius = 0.1 m, motion = free }\n\
         mass block = 4 kg\ncable left between ground and P@-0.1 m\n\
         cable hanger between P.x and block\n\
         spring k = 500 N/m between ground and P.rim\nanalysis modes\n",
        1,
    );
    let w = (4.0f64 * 500.0 / (4.0 + 1.0 + 0.005 / 0.01)).sqrt();
    assert!(close(f[0], w, 1e-12), "{f:?} vs {w}");
}

/// A one-point beam_spring is the library's point spring of the same beam (a second route:
/// the library evaluates the deflection formula at the load point itself).
#[test]
fn one_point_beam_spring_equals_the_library_spring() {
    for (ends, lib) in [
        ("cantilever", "cantilever_spring"),
        ("simply_supported", "simply_supported_spring"),
        ("fixed_fixed", "fixed_fixed_spring"),
        ("fixed_pinned", "fixed_pinned_spring"),
    ] {
        for at in ["0.7 m", "1.9 m"] {
            let src = format!(
                "mass m = 3 kg\nbeam_spring B {{ E = 210 GPa, I = 2e-6 m^4, length = 2.5 m, ends = {ends}, points = [m], at = [{at}] }}\n\
                 let k = {lib}(E = 210 GPa, I = 2e-6 m^4, length = 2.5 m, at = {at})\n\
                 analysis equivalent\nexpect equivalent.stiffness = k within 1e-12 %\n"
            );
            let out = run(&src);
            assert!(
                out.failed_expects() == 0 && out.expects.len() == 1,
                "{ends} at {at}"
            );
        }
    }
}

/// Three masses on a cantilever: the flexibility matrix is the cantilever's influence
/// coefficients a_ij = z_i^2 (3 z_j - z_i) / (6 EI), z_i <= z_j (Roark), inverted.
#[test]
fn cantilever_flexibility_matrix() {
    let out = run("mass a = 1 kg\nmass b = 1 kg\nmass c = 1 kg\n\
        beam_spring B { EI = 6 N*m^2, length = 3 m, ends = cantilever, points = [a, b, c], at = [1 m, 2 m, 3 m] }\n\
        analysis flexibility\n");
    let z = [1.0f64, 2.0, 3.0];
    let names = ["a", "b", "c"];
    for i in 0..3 {
        for j in 0..3 {
            let (lo, hi) = if z[i] <= z[j] {
                (z[i], z[j])
            } else {
                (z[j], z[i])
            };
            let want = lo * lo * (3.0 * hi - lo) / 36.0;
            let got = get(&out, 0, "A", &[names[i], names[j]]);
            assert!(close(got, want, 1e-10), "A[{i}][{j}] = {got}, want {want}");
        }
    }
}

/// Mode shapes reach the coordinates a tie eliminated: the wheel turns -1/3 of the pinion
/// in every mode (and `modes.shape[i][wheel]` is an expect path).
#[test]
fn mode_shapes_include_tied_coordinates() {
    let out = run(
        "disk motor = 0.5 kg*m^2\ndisk pinion = 0.01 kg*m^2\ndisk wheel = 0.05 kg*m^2\n\
        disk load = 2 kg*m^2\nspring s1 = 1000 N*m/rad between motor and pinion\n\
        spring s2 = 4000 N*m/rad between wheel and load\n\
        gear mesh between pinion and wheel { ratio = 3 }\nanalysis modes\n",
    );
    for i in ["1", "2", "3"] {
        let p = get(&out, 0, "shape", &[i, "pinion"]);
        let w = get(&out, 0, "shape", &[i, "wheel"]);
        assert!(
            (w + p / 3.0).abs() < 1e-12 * p.abs().max(1.0),
            "mode {i}: {w} vs {p}"
        );
    }
}
