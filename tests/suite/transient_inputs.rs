//! Transient inputs however they are written (issue 17): expressions in t, jumps inside
//! them, support steps and pulses through dampers, a pendulum on a moving pivot, impulses
//! with friction and on damper-held nodes, and the runs that must be refused or marked
//! untrusted. Every number is a closed form (derived in the comment beside it) or an
//! independent adaptive integration (scipy DOP853 at rtol 1e-12 of the state (x, P = m x' - c y),
//! in which only y(t) appears, so a jump of y is exact); tolerances are stated per assert.

use crate::common::{get, run};
use vib::driver::{run_source, Options};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

const SDOF: &str = "mass m = 1 kg\nspring k = 100 N/m between ground and m\n";

#[test]
fn a_sine_written_as_an_expression_is_resolved_by_the_default_step() {
    // x'' + 100 x = 5 sin(25 t) from rest: x = 5/(100 - 625) (sin 25t - 2.5 sin 10t).
    let out = run(&format!(
        "{SDOF}force F = 5 N * sin(25 rad/s * t) on m\nanalysis transient {{ until = 3 s, times = [0.5 s, 1 s, 2.9 s] }}\n"
    ));
    let x = |t: f64| -5.0 / 525.0 * ((25.0 * t).sin() - 2.5 * (10.0 * t).sin());
    for (i, t) in [0.5, 1.0, 2.9].iter().enumerate() {
        let got = get(&out, 0, "displacement", &[&(i + 1).to_string(), "m"]);
        assert!(rel(got, x(*t)) < 1e-4, "x({t}) = {got}, want {}", x(*t));
    }
    // The peak of the closed form over [0, 3 s] (a 1e-6 s grid): 0.0324976 m at 2.6928 s.
    let peak = get(&out, 0, "peak", &["m"]);
    assert!(rel(peak, 0.032497597) < 1e-4, "{peak}");
    assert!(out.runs[0].untrusted.is_empty());
}

#[test]
fn a_jump_inside_an_expression_is_a_step_end() {
    // A step of 10 N at 0.1234 s: x = 0.1 (1 - cos 10 (t - 0.1234)) after it.
    let out = run(&format!(
        "{SDOF}force F = 10 N * heaviside(t - 0.1234 s) on m\nanalysis transient {{ until = 2 s, times = [0.2 s, 0.5 s, 1.3 s] }}\n"
    ));
    for (i, t) in [0.2f64, 0.5, 1.3].iter().enumerate() {
        let want = 0.1 * (1.0 - (10.0 * (t - 0.1234)).cos());
        let got = get(&out, 0, "displacement", &[&(i + 1).to_string(), "m"]);
        assert!(rel(got, want) < 1e-6, "x({t}) = {got}, want {want}");
    }
    // abs() and max() kinks are step ends too: the same step written as max(0, ...)/...
    let out = run(&format!(
        "{SDOF}force F = 10 N * (t - 0.1234 s + abs(t - 0.1234 s)) / (2 * abs(t - 0.1234 s) + 1 s) * 0 + 10 N * max(0, heaviside(t - 0.1234 s)) on m\nanalysis transient {{ until = 2 s, times = [0.5 s] }}\n"
    ));
    let got = get(&out, 0, "displacement", &["1", "m"]);
    assert!(rel(got, 0.18113097) < 1e-6, "{got}");
}

const SEAT: &str = "mass seat = 60 kg\nspring k = 30 kN/m between floor and seat\ndamper c = 600 N*s/m between floor and seat\n";

#[test]
fn a_support_step_through_a_damper_is_an_impulse_in_every_method() {
    // scipy DOP853 of (x, P = m x' - c y): x(0.1) = 7.980161e-3 m, v(0.1) = 0.1785885 m/s,
    // peak 15.39421 mm at 0.17345 s.
    for (method, step, tol) in [
        ("exact", "", 1e-6),
        ("newmark", ", step = 0.2 ms", 1e-4),
        ("rk4", ", step = 0.2 ms", 1e-6),
    ] {
        let out = run(&format!(
            "{SEAT}support floor = step(amplitude = 10 mm, start = 0.05 s)\nanalysis transient {{ until = 1.5 s, method = {method}{step}, times = [0.1 s, 0.3 s] }}\n"
        ));
        let x = get(&out, 0, "displacement", &["1", "seat"]);
        let v = get(&out, 0, "velocity", &["1", "seat"]);
        let x3 = get(&out, 0, "displacement", &["2", "seat"]);
        assert!(rel(x, 7.980161047e-3) < tol, "{method}: {x}");
        assert!(rel(v, 0.178588518) < tol, "{method}: {v}");
        assert!(rel(x3, 7.589061708e-3) < tol, "{method}: {x3}");
        let peak = get(&out, 0, "peak", &["seat"]);
        assert!(rel(peak, 0.0153942143) < 1e-4, "{method}: {peak}");
    }
}

#[test]
fn a_rectangular_support_pulse_through_a_damper_stays_bounded() {
    // scipy: x(0.1) = 7.980161e-3, x(0.3) = -6.958206e-3 m, peak 14.60917 mm at the pulse's
    // end (0.15 s), where the velocity jumps by -c Y / m = -0.1 m/s.
    for method in ["exact", "newmark", "rk4"] {
        let step = if method == "exact" {
            ""
        } else {
            ", step = 0.2 ms"
        };
        let out = run(&format!(
            "{SEAT}support floor = rectangular(amplitude = 10 mm, duration = 0.1 s, start = 0.05 s)\nanalysis transient {{ until = 1.5 s, method = {method}{step}, times = [0.1 s, 0.3 s] }}\n"
        ));
        let x = get(&out, 0, "displacement", &["1", "seat"]);
        let x3 = get(&out, 0, "displacement", &["2", "seat"]);
        assert!(rel(x, 7.980161047e-3) < 1e-4, "{method}: {x}");
        assert!(rel(x3, -6.958206044e-3) < 1e-4, "{method}: {x3}");
        let peak = get(&out, 0, "peak", &["seat"]);
        assert!(rel(peak, 0.0146091713) < 1e-4, "{method}: {peak}");
        let t = get(&out, 0, "peak_time", &["seat"]);
        assert!((t - 0.15).abs() < 1e-9, "{method}: peak at {t}");
    }
}

const PENDULUM: &str = "pendulum p { mass = 0.5 kg, length = 0.6 m } at top\n";

#[test]
fn a_pendulum_on_a_moving_pivot_is_driven_by_its_acceleration() {
    // theta'' + (g/L) theta = -y''/L. A harmonic pivot Y sin(w t) from rest:
    // theta = A (sin w t - (w/w_n) sin w_n t), A = (w^2 Y / L) / (w_n^2 - w^2).
    let out = run(&format!(
        "support top = harmonic(amplitude = 5 mm, frequency = 0.5 Hz)\n{PENDULUM}analysis transient {{ until = 4 s, times = [1 s, 3 s] }}\n"
    ));
    let (y, l, g): (f64, f64, f64) = (0.005, 0.6, 9.81);
    let (w, wn) = (std::f64::consts::PI, (g / l).sqrt());
    let a = w * w * y / l / (wn * wn - w * w);
    for (i, t) in [1.0f64, 3.0].iter().enumerate() {
        let want = a * ((w * t).sin() - w / wn * (wn * t).sin());
        let got = get(&out, 0, "displacement", &[&(i + 1).to_string(), "p"]);
        assert!(rel(got, want) < 1e-4, "theta({t}) = {got}, want {want}");
    }
    // A step of the pivot: the bob stays where it was, so the angle jumps to -Y/L and swings
    // about the new vertical: theta = -(Y/L) cos w_n (t - t0).
    let out = run(&format!(
        "support top = step(amplitude = 5 mm, start = 0.5 s)\n{PENDULUM}analysis transient {{ until = 2 s, times = [0.5 s, 1 s, 1.5 s] }}\n"
    ));
    for (i, t) in [0.5f64, 1.0, 1.5].iter().enumerate() {
        let want = -y / l * (wn * (t - 0.5)).cos();
        let got = get(&out, 0, "displacement", &[&(i + 1).to_string(), "p"]);
        assert!(rel(got, want) < 1e-9, "theta({t}) = {got}, want {want}");
    }
}

#[test]
fn an_impulse_under_friction_is_a_velocity_jump() {
    // 1 N*s on 2 kg at 0.1 s: v = 0.5 m/s, then x = -D + D cos(w s) + (v/w) sin(w s), with
    // s = t - 0.1, w = 10 rad/s and D = mu m g / k = 9.81 mm, while it slides forward.
    let out = run("mass m = 2 kg\nspring k = 200 N/m between ground and m\nfriction f between ground and m { mu = 0.1 }\nforce F = impulse(magnitude = 1 N*s, at = 0.1 s) on m\ngravity along m\nanalysis transient { until = 1 s, times = [0.2 s] }\n");
    let d = 0.1 * 2.0 * 9.81 / 200.0;
    let want = -d + d * 1f64.cos() + 0.05 * 1f64.sin();
    let got = get(&out, 0, "displacement", &["1", "m"]);
    assert!(rel(got, want) < 1e-7, "{got} vs {want}");
}

#[test]
fn an_impulse_on_a_damper_held_node_moves_it() {
    // A massless node on a spring k and a damper c: c x' + k x = I delta(t - t0), so
    // x = (I/c) e^(-k (t - t0)/c) after the impulse. (The mass beside it keeps the model
    // dynamic.)
    let out = run("mass m = 1 kg\nspring k0 = 100 N/m between ground and m\nnode n\nspring k = 50 N/m between ground and n\ndamper c = 10 N*s/m between ground and n\nforce F = impulse(magnitude = 0.2 N*s, at = 0.1 s) on n\nanalysis transient { until = 1 s, times = [0.3 s] }\n");
    let want = 0.02 * (-50.0f64 * 0.2 / 10.0).exp();
    let got = get(&out, 0, "displacement", &["1", "n"]);
    assert!(rel(got, want) < 1e-9, "{got} vs {want}");
    // Its velocity is its rate -k x / c (it was reported as 0: the state has no velocity).
    let v = get(&out, 0, "velocity", &["1", "n"]);
    assert!(rel(v, -5.0 * want) < 1e-9, "{v} vs {}", -5.0 * want);
    // A support step through its damper moves it at once by the step: c (x' - y') + k x = 0.
    let out = run("mass m = 1 kg\nspring k0 = 100 N/m between ground and m\nnode n\nsupport floor = step(amplitude = 10 mm, start = 0.1 s)\ndamper c = 10 N*s/m between floor and n\nspring k = 50 N/m between ground and n\nanalysis transient { until = 1 s, times = [0.3 s] }\n");
    let want = 0.01 * (-50.0f64 * 0.2 / 10.0).exp();
    let got = get(&out, 0, "displacement", &["1", "n"]);
    assert!(rel(got, want) < 1e-9, "{got} vs {want}");
}

fn outcome(src: &str) -> vib::driver::Outcome {
    run_source("t.vib", src, None, &Options::default())
}

#[test]
fn a_diverged_or_too_coarse_run_is_untrusted() {
    // Explicit Euler on w_n = 10 rad/s at h = 0.05 s grows every step (|1 + i w h| > 1).
    let out = outcome(&format!(
        "{SDOF}initial m {{ displacement = 1 mm }}\nanalysis transient {{ until = 2 s, method = euler, step = 0.05 s }}\n"
    ));
    assert!(!out.runs[0].untrusted.is_empty());
    assert_eq!(vib::cli::code(&out, false, false), 3);
    // A step longer than the run: one step of 1 s cannot place the peaks of periods 1.0 s
    // and 0.39 s.
    let out = outcome("mass m1 = 1 kg\nmass m2 = 1 kg\nspring k1 = 40 N/m between ground and m1\nspring k2 = 100 N/m between m1 and m2\nforce F = step(amplitude = 1 N, start = 0 s) on m2\nanalysis transient { until = 1 s, step = 2 s }\n");
    assert!(!out.runs[0].untrusted.is_empty());
    // The same model with the default step passes its self-check.
    let out = outcome("mass m1 = 1 kg\nmass m2 = 1 kg\nspring k1 = 40 N/m between ground and m1\nspring k2 = 100 N/m between m1 and m2\nforce F = step(amplitude = 1 N, start = 0 s) on m2\nanalysis transient { until = 1 s }\n");
    assert!(
        out.runs[0].untrusted.is_empty(),
        "{:?}",
        out.runs[0].untrusted
    );
}

#[test]
fn inputs_and_times_outside_the_run_are_errors() {
    let code = |src: &str| {
        let out = outcome(src);
        out.items.iter().map(|i| i.code.clone()).collect::<Vec<_>>()
    };
    let outside = vec!["vib::transient::outside_run".to_string()];
    assert_eq!(
        code(&format!("{SDOF}force F = impulse(magnitude = 1 N*s, at = -1 s) on m\nanalysis transient {{ until = 1 s }}\n")),
        outside
    );
    assert_eq!(
        code(&format!("{SDOF}force F = step(amplitude = 10 N, start = 5 s) on m\nanalysis transient {{ until = 1 s }}\n")),
        outside
    );
    assert_eq!(
        code(&format!("{SDOF}force F = step(amplitude = 10 N, start = 0 s) on m\nanalysis transient {{ until = 1 s, times = [0.5 s, 2 s] }}\n")),
        outside
    );
}

#[test]
fn an_input_that_overflows_in_the_run_is_an_error() {
    // e^(t / 1 ms) passes f64's largest value after about 0.71 s.
    let out = outcome(&format!(
        "{SDOF}force F = 1 N * exp(t / 1 ms) on m\nanalysis transient {{ until = 1 s }}\n"
    ));
    let codes: Vec<String> = out.items.iter().map(|i| i.code.clone()).collect();
    assert_eq!(codes, ["vib::transient::not_finite"]);
}
