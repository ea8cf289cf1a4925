//! Frequency-domain results against closed forms (capabilities §0, §2.3-2.7) and against
//! each other (direct vs modal FRF; the superposition's peak against brute-force sampling).

use crate::common;

use crate::common::{get, run};
use vib::analysis::Node;
use vib::driver::Outcome;

fn list(out: &Outcome, run: usize, name: &str) -> Vec<f64> {
    match out.runs[run].quantities.get(name) {
        Some(Node::List { items, .. }) => items
            .iter()
            .map(|n| match n {
                Node::Value { value, .. } => *value,
                _ => f64::NAN,
            })
            .collect(),
        _ => panic!("no list {name}"),
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

fn m_factor(r: f64, z: f64) -> f64 {
    1.0 / ((1.0 - r * r).powi(2) + (2.0 * z * r).powi(2)).sqrt()
}

const SDOF: &str = "mass m = 2 kg\nspring k = 800 N/m between ground and m\ndamper c = 4 N*s/m between ground and m\n";
// w_n = 20 rad/s, zeta = c / (2 sqrt(k m)) = 0.05

#[test]
fn resonance_amplitude_is_f0_over_2_zeta_k() {
    let out = run(&format!("{SDOF}force F = harmonic(amplitude = 10 N, frequency = 20 rad/s) on m\nanalysis harmonic\n"));
    let x = get(&out, 0, "amplitude", &["m"]);
    assert!(close(x, 10.0 / (2.0 * 0.05 * 800.0), 1e-12), "{x}");
    // The response lags the force by 90 degrees at resonance.
    let lag = get(&out, 0, "phase", &["m"]);
    assert!(close(lag, std::f64::consts::FRAC_PI_2, 1e-12), "{lag}");
}

#[test]
fn frf_peak_is_at_r_sqrt_one_minus_two_zeta_squared() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 10 N, frequency = 20 rad/s) on m\nanalysis frf {{ input = F, output = m, from = 1 rad/s, to = 60 rad/s, points = 40 }}\n"
    ));
    let z: f64 = 0.05;
    let wp = get(&out, 0, "peak_frequency", &["1"]);
    assert!(close(wp, 20.0 * (1.0 - 2.0 * z * z).sqrt(), 1e-9), "{wp}");
    let peak = get(&out, 0, "peak", &["1"]);
    assert!(
        close(peak, 1.0 / (2.0 * z * (1.0 - z * z).sqrt()) / 800.0, 1e-9),
        "{peak}"
    );
    // Half-power bandwidth zeta ~ (w2 - w1)/(2 w_p), a first-order estimate.
    let zhp = get(&out, 0, "peak_zeta", &["1"]);
    assert!(close(zhp, z, 0.01), "{zhp}");
}

#[test]
fn direct_and_modal_frf_agree() {
    let src = "mass m1 = 1 kg\nmass m2 = 2 kg\nmass m3 = 1.5 kg\n\
        spring k1 = 1000 N/m between ground and m1\nspring k2 = 2000 N/m between m1 and m2\nspring k3 = 1500 N/m between m2 and m3\n\
        damping { alpha = 0.5 1/s, beta = 0.002 s }\nforce F = harmonic(amplitude = 1 N, frequency = 10 rad/s) on m3\n\
        analysis frf { input = F, output = m1, from = 1 rad/s, to = 100 rad/s, points = 300, method = modal }\n\
        analysis frf { input = F, output = m1, from = 1 rad/s, to = 100 rad/s, points = 300, method = direct }\n";
    let out = run(src);
    let a = list(&out, 0, "magnitude");
    let b = list(&out, 1, "magnitude");
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert!(close(*x, *y, 1e-9), "{x} vs {y}");
    }
    let pa = list(&out, 0, "peak_frequency");
    let pb = list(&out, 1, "peak_frequency");
    assert_eq!(pa.len(), 3);
    for (x, y) in pa.iter().zip(&pb) {
        assert!(close(*x, *y, 1e-8));
    }
}

#[test]
fn truncated_modal_frf_converges_to_the_direct_one() {
    let mut src = String::new();
    for i in 1..=20 {
        src += &format!("mass m{i} = 1 kg\n");
        let prev = if i == 1 {
            "ground".to_string()
        } else {
            format!("m{}", i - 1)
        };
        src += &format!("spring k{i} = 1000 N/m between {prev} and m{i}\n");
    }
    src += "damping { zeta = 0.02 }\nforce F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m20\n";
    src += "analysis frf { input = F, output = m20, from = 0.5 rad/s, to = 5 rad/s, points = 50, method = direct }\n";
    src += "analysis frf { input = F, output = m20, from = 0.5 rad/s, to = 5 rad/s, points = 50, modes = 5 }\n";
    src += "analysis frf { input = F, output = m20, from = 0.5 rad/s, to = 5 rad/s, points = 50, modes = 15 }\n";
    let out = run(&src);
    let exact = list(&out, 0, "magnitude");
    let err = |run: usize| {
        list(&out, run, "magnitude")
            .iter()
            .zip(&exact)
            .map(|(y, x)| ((y - x) / x).abs())
            .fold(0.0f64, f64::max)
    };
    // The truncation error (the left-out modes' static share) shrinks as modes are added.
    let (e5, e15) = (err(1), err(2));
    assert!(e15 < e5, "{e5} {e15}");
    assert!(e15 < 0.02, "{e15}");
}

#[test]
fn base_motion_transmissibility_and_relative_deflection() {
    let out = run(
        "mass m = 2 kg\nspring k = 800 N/m between y and m\ndamper c = 4 N*s/m between y and m\n\
         support y = harmonic(amplitude = 1 mm, frequency = 30 rad/s)\nanalysis harmonic\n",
    );
    let (r, z): (f64, f64) = (1.5, 0.05);
    let t = (1.0 + (2.0 * z * r).powi(2)).sqrt() * m_factor(r, z);
    assert!(close(get(&out, 0, "amplitude", &["m"]), 1e-3 * t, 1e-12));
    assert!(close(get(&out, 0, "transmissibility", &[]), t, 1e-12));
    // Relative motion across the isolator: Z = Y Lambda = Y r^2 M.
    let zrel = 1e-3 * r * r * m_factor(r, z);
    assert!(close(get(&out, 0, "deflection", &["k"]), zrel, 1e-12));
    assert!(close(get(&out, 0, "relative", &["m"]), zrel, 1e-12));
    // The force through the mount is m w^2 X.
    assert!(close(
        get(&out, 0, "transmitted_force", &[]),
        2.0 * 900.0 * 1e-3 * t,
        1e-12
    ));
}

#[test]
fn unbalance_lambda_and_transmitted_force() {
    let out = run(&format!(
        "{SDOF}force u = unbalance(mass = 0.1 kg, eccentricity = 10 mm, speed = 40 rad/s) on m\nanalysis harmonic\n"
    ));
    let (r, z): (f64, f64) = (2.0, 0.05);
    let lambda = r * r * m_factor(r, z);
    assert!(close(get(&out, 0, "lambda", &[]), lambda, 1e-12));
    assert!(close(
        get(&out, 0, "amplitude", &["m"]),
        0.1 * 0.01 / 2.0 * lambda,
        1e-12
    ));
    let t = (1.0 + (2.0 * z * r).powi(2)).sqrt() * m_factor(r, z);
    assert!(close(
        get(&out, 0, "transmitted_force", &[]),
        0.1 * 0.01 * 1600.0 * t,
        1e-12
    ));
}

#[test]
fn hysteretic_loss_factor() {
    let out = run(
        "mass m = 2 kg\nspring k = 800 N/m between ground and m { loss = 0.1 }\n\
         force F = harmonic(amplitude = 10 N, frequency = 16 rad/s) on m\nanalysis harmonic\n",
    );
    let r: f64 = 0.8;
    let x = 10.0 / 800.0 / ((1.0 - r * r).powi(2) + 0.01).sqrt();
    assert!(close(get(&out, 0, "amplitude", &["m"]), x, 1e-12));
}

#[test]
fn coulomb_friction_by_equivalent_damping() {
    let out = run("mass m = 10 kg\nspring k = 1e5 N/m between ground and m\nfriction f { mu = 0.2 } between ground and m\n\
         force F = harmonic(amplitude = 200 N, frequency = 120 rad/s) on m\nanalysis harmonic\n");
    let p = 0.2 * 10.0 * 9.81 / 200.0;
    let r: f64 = 1.2;
    let x =
        200.0 / 1e5 * (1.0 - (4.0 * p / std::f64::consts::PI).powi(2)).sqrt() / (1.0 - r * r).abs();
    assert!(
        close(get(&out, 0, "amplitude", &["m"]), x, 1e-9),
        "{} vs {x}",
        get(&out, 0, "amplitude", &["m"])
    );
    assert!(close(get(&out, 0, "friction_ratio", &["f"]), p, 1e-12));
}

#[test]
fn coulomb_friction_past_pi_over_4_is_not_trusted() {
    let out = run("mass m = 10 kg\nspring k = 1e5 N/m between ground and m\nfriction f { force = 180 N } between ground and m\n\
         force F = harmonic(amplitude = 200 N, frequency = 120 rad/s) on m\nanalysis harmonic\n");
    assert!(!out.runs[0].untrusted.is_empty());
    assert_eq!(vib::cli::code(&out, false, false), 3);
}

#[test]
fn superposition_bound_and_peak() {
    let out = run(&format!(
        "{SDOF}force F1 = harmonic(amplitude = 10 N, frequency = 10 rad/s) on m\n\
         force F2 = harmonic(amplitude = 5 N, frequency = 30 rad/s, phase = 30 deg) on m\nanalysis harmonic\n"
    ));
    let x1 = 10.0 / 800.0 * m_factor(0.5, 0.05);
    let x2 = 5.0 / 800.0 * m_factor(1.5, 0.05);
    let bound = get(&out, 0, "bound", &["m"]);
    assert!(close(bound, x1 + x2, 1e-12));
    assert!(close(
        get(&out, 0, "period", &[]),
        2.0 * std::f64::consts::PI / 10.0,
        1e-12
    ));
    // The true peak, by brute force from the two components' closed forms.
    let lag = |r: f64, z: f64| (2.0 * z * r).atan2(1.0 - r * r);
    let mut best: f64 = 0.0;
    for i in 0..200_000 {
        let t = i as f64 * (2.0 * std::f64::consts::PI / 10.0) / 200_000.0;
        let v = x1 * (10.0 * t - lag(0.5, 0.05)).sin()
            + x2 * (30.0 * t + 30f64.to_radians() - lag(1.5, 0.05)).sin();
        best = best.max(v.abs());
    }
    let peak = get(&out, 0, "peak", &["m"]);
    assert!(close(peak, best, 1e-6), "{peak} vs {best}");
    assert!(peak < bound);
}

#[test]
fn incommensurate_frequencies_give_only_the_bound() {
    let out = run(&format!(
        "{SDOF}force F1 = harmonic(amplitude = 10 N, frequency = 10 rad/s) on m\n\
         force F2 = harmonic(amplitude = 5 N, frequency = 14.1421356237 rad/s) on m\nanalysis harmonic\n"
    ));
    assert!(out.runs[0].quantities.get("peak").is_none());
    assert!(out.runs[0].quantities.get("bound").is_some());
}

#[test]
fn square_wave_fourier_coefficients() {
    // +-5000 N, period 0.04 s: b_i = 20000/(pi i) for odd i, a_i = 0 (SP 3.42).
    let out = run("mass m = 1 kg\nspring k = 1e6 N/m between ground and m\n\
         force F = periodic(shape = 5000 N * heaviside(0.02 s - t) - 5000 N * heaviside(t - 0.02 s), period = 0.04 s, harmonics = 5) on m\n\
         analysis harmonic\n");
    let b = list(&out, 0, "fourier_b");
    let a = list(&out, 0, "fourier_a");
    for i in 0..5 {
        let want = if i % 2 == 0 {
            20000.0 / (std::f64::consts::PI * (i + 1) as f64)
        } else {
            0.0
        };
        assert!((b[i] - want).abs() < 1.0, "b{} = {}", i + 1, b[i]);
        assert!(a[i].abs() < 1.0, "a{} = {}", i + 1, a[i]);
    }
    assert!(get(&out, 0, "fourier_a0", &[]).abs() < 1.0);
}

#[test]
fn one_input_without_frequency_is_the_single_solve() {
    let a = run(&format!("{SDOF}force F = harmonic(amplitude = 10 N, frequency = 15 rad/s) on m\nanalysis harmonic\n"));
    let b = run(&format!("{SDOF}force F = harmonic(amplitude = 10 N, frequency = 15 rad/s) on m\nanalysis harmonic {{ frequency = 15 rad/s }}\n"));
    assert_eq!(
        get(&a, 0, "amplitude", &["m"]),
        get(&b, 0, "amplitude", &["m"])
    );
}

#[test]
fn frf_writes_csv_and_svg_only_with_out() {
    let dir = std::env::temp_dir().join(format!("vib-frf-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 10 N, frequency = 20 rad/s) on m\nanalysis frf {{ input = F, output = m, from = 1 rad/s, to = 60 rad/s, points = 40, spacing = log }}\n"
    ));
    assert!(!dir.exists());
    let files = vib::report::files::write(&out, &dir).expect("write");
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
        .collect();
    assert_eq!(names, ["frf.csv", "frf.svg", "frf-phase.svg"]);
    let csv = std::fs::read_to_string(dir.join("frf.csv")).unwrap();
    assert!(csv.starts_with("w [rad/s],f [Hz],|H| [m/N]"));
    let svg = std::fs::read_to_string(dir.join("frf.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn superposed_steady_state_matches_a_long_transient_run() {
    // Two harmonic forces on a damped one-DOF system: after the transient has decayed
    // (zeta w_n t = 0.05 * 20 * 40 = 40 time constants), the time history equals the sum of
    // the per-frequency steady states.
    let out = run(&format!(
        "{SDOF}force F1 = harmonic(amplitude = 10 N, frequency = 10 rad/s) on m\n\
         force F2 = harmonic(amplitude = 5 N, frequency = 30 rad/s, phase = 30 deg) on m\n\
         analysis harmonic {{ times = [40 s, 40.1 s, 40.2 s] }}\n\
         analysis transient {{ until = 40.2 s, step = 0.2 ms, times = [40 s, 40.1 s, 40.2 s] }}\n"
    ));
    for j in ["1", "2", "3"] {
        let steady = get(&out, 0, "x", &[j, "m"]);
        let transient = get(&out, 1, "displacement", &[j, "m"]);
        // The exact method holds the load linear between steps: h^2 w^2 / 12 ~ 3e-6 here.
        assert!(
            (steady - transient).abs() < 5e-6 * steady.abs(),
            "t[{j}]: {steady} vs {transient}"
        );
    }
}

/// A moment on a pulley that moves the one coordinate (a block on its cable) against its
/// positive direction: the one-DOF lag is measured from the generalized force, so it is the
/// closed form atan2(c w, k - m w^2) in 0..180 deg, not that plus 180.
#[test]
fn one_dof_lag_is_measured_from_a_reversed_generalized_force() {
    let out = common::run(
        "disk P = 0.1 kg*m^2 { radius = 0.1 m }\nmass block = 10 kg\n\
         cable c between block and P@-0.1 m\nspring k = 1.6e5 N/m between ground and P.rim\n\
         damper d = 400 N*s/m between ground and block\n\
         moment M = harmonic(amplitude = 100 N*m, frequency = 70 rad/s) on P\nanalysis harmonic\n",
    );
    let lag = get(&out, 0, "phase", &["block"]);
    let w = 70.0f64;
    let want = (400.0 * w).atan2(1.6e5 - 20.0 * w * w);
    assert!((lag - want).abs() < 1e-12, "{lag} vs {want}");
}

/// A 40-mass chain with two dashpots (damping not proportional, so the direct solve runs,
/// banded since Z(w) is tridiagonal): H = x_40 / F_40 at every evaluated frequency against
/// an independent complex Thomas solve of (K - w^2 M + i w C) x = e_40 written here.
#[test]
fn banded_direct_frf_matches_an_independent_tridiagonal_solve() {
    let n = 40usize;
    let mut s = common::chain(n, |_| 1.0, |i| 1000.0 + 10.0 * (i % 3) as f64);
    s += "damper d1 = 2 N*s/m between m10 and m11\ndamper d2 = 5 N*s/m between ground and m1\n";
    s += &format!("force F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m{n}\n");
    s += &format!(
        "analysis frf {{ input = F, output = m{n}, from = 1 rad/s, to = 60 rad/s, points = 60 }}\n"
    );
    let out = run(&s);
    let Some(r) = out.runs[0].result::<vib::analysis::frequency::frf::FrfResult>() else {
        panic!("not an frf run")
    };
    assert!(r.method.starts_with("direct"), "{}", r.method);
    let k = |i: usize| 1000.0 + 10.0 * (i % 3) as f64; // spring i joins m(i-1) and m(i)
    for (w, h) in r.omegas.iter().zip(&r.h) {
        // Tridiagonal Z: diagonal d_i, off-diagonal e_i between i and i+1 (1-based masses).
        let c = |i: usize, j: usize| -> f64 {
            match (i.min(j), i.max(j)) {
                (1, 1) => 5.0,
                (10, 10) | (11, 11) => 2.0,
                (10, 11) => -2.0,
                _ => 0.0,
            }
        };
        let diag = |i: usize| {
            let kk = k(i) + if i < n { k(i + 1) } else { 0.0 };
            (kk - w * w, w * c(i, i))
        };
        let off = |i: usize| (-k(i + 1), w * c(i, i + 1));
        type C = (f64, f64);
        let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
        let div = |a: C, b: C| {
            let d = b.0 * b.0 + b.1 * b.1;
            ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
        };
        let sub = |a: C, b: C| (a.0 - b.0, a.1 - b.1);
        // Thomas: forward sweep (no pivoting; Z is far from singular off resonance and the
        // check only needs an independent route).
        let mut cp = vec![(0.0, 0.0); n + 1];
        let mut dp = vec![(0.0, 0.0); n + 1];
        let mut den = diag(1);
        cp[1] = div(off(1), den);
        dp[1] = div(if n == 1 { (1.0, 0.0) } else { (0.0, 0.0) }, den);
        for i in 2..=n {
            den = sub(diag(i), mul(off(i - 1), cp[i - 1]));
            if i < n {
                cp[i] = div(off(i), den);
            }
            let rhs = if i == n { (1.0, 0.0) } else { (0.0, 0.0) };
            dp[i] = div(sub(rhs, mul(off(i - 1), dp[i - 1])), den);
        }
        let x_n = dp[n];
        let err = ((h.re - x_n.0).powi(2) + (h.im - x_n.1).powi(2)).sqrt();
        let size = (x_n.0 * x_n.0 + x_n.1 * x_n.1).sqrt();
        assert!(err < 1e-9 * size, "w = {w}: {h} vs {x_n:?}");
    }
}
