//! Time-domain results against closed forms (capabilities §2.2, §2.9) and against each other:
//! every method converges to the exact solution at its own order.

use crate::common::{chain, get, run};

// m = 2 kg, k = 800 N/m (w_n = 20 rad/s), c = 4 N*s/m (zeta = 0.05).
const SDOF: &str = "mass m = 2 kg\nspring k = 800 N/m between ground and m\ndamper c = 4 N*s/m between ground and m\n";

fn free_exact(t: f64) -> f64 {
    // x0 = 10 mm, v0 = 0.5 m/s: x = e^(-zeta wn t) (x0 cos wd t + (v0 + zeta wn x0)/wd sin wd t)
    let (wn, z, x0, v0): (f64, f64, f64, f64) = (20.0, 0.05, 0.01, 0.5);
    let wd = wn * (1.0 - z * z).sqrt();
    (-z * wn * t).exp() * (x0 * (wd * t).cos() + (v0 + z * wn * x0) / wd * (wd * t).sin())
}

fn free_x(method: &str, step: f64) -> f64 {
    let out = run(&format!(
        "{SDOF}initial m {{ displacement = 10 mm, velocity = 0.5 m/s }}\nanalysis transient {{ until = 0.5 s, step = {step} s, method = {method}, times = [0.5 s] }}\n"
    ));
    get(&out, 0, "displacement", &["1", "m"])
}

#[test]
fn exact_method_is_exact_for_free_vibration() {
    let x = free_x("exact", 0.01);
    assert!(
        (x - free_exact(0.5)).abs() < 1e-12,
        "{x} vs {}",
        free_exact(0.5)
    );
}

#[test]
fn methods_converge_at_their_orders() {
    let exact = free_exact(0.5);
    // Error ratio when the step halves: 2^p for a method of order p.
    for (method, order, h) in [
        ("euler", 1.0, 1e-4),
        ("newmark", 2.0, 1e-3),
        ("rk4", 4.0, 4e-3),
    ] {
        let e1 = (free_x(method, h) - exact).abs();
        let e2 = (free_x(method, h / 2.0) - exact).abs();
        let p = (e1 / e2).log2();
        assert!(
            (p - order).abs() < 0.25,
            "{method}: observed order {p} ({e1} -> {e2})"
        );
    }
}

#[test]
fn undamped_runs_keep_their_energy() {
    for method in ["exact", "newmark"] {
        let out = run(&format!(
            "mass m = 2 kg\nspring k = 800 N/m between ground and m\ninitial m {{ displacement = 10 mm }}\nanalysis transient {{ until = 5 s, method = {method}, step = 1 ms }}\n"
        ));
        let drift = get(&out, 0, "energy_drift", &[]);
        assert!(drift.abs() < 1e-9, "{method}: {drift}");
    }
}

#[test]
fn free_response_closed_form_and_log_decrement() {
    let out = run(&format!("{SDOF}initial m {{ displacement = 10 mm, velocity = 0.5 m/s }}\nanalysis transient {{ until = 1 s }}\n"));
    let z: f64 = 0.05;
    let wd = 20.0 * (1.0 - z * z).sqrt();
    let a = (0.01f64.powi(2) + ((0.5 + z * 20.0 * 0.01) / wd).powi(2)).sqrt();
    assert!((get(&out, 0, "free_amplitude", &[]) - a).abs() < 1e-12);
    assert!(
        (get(&out, 0, "log_decrement", &[])
            - 2.0 * std::f64::consts::PI * z / (1.0 - z * z).sqrt())
        .abs()
            < 1e-12
    );
    assert!((get(&out, 0, "damped_frequency", &[]) - wd).abs() < 1e-12);
}

#[test]
fn long_rectangular_pulse_peaks_at_twice_the_static_deflection() {
    // Undamped: a pulse longer than half a period gives 2 F0/k (capabilities, pulse catalogue).
    let out = run("mass m = 2 kg\nspring k = 800 N/m between ground and m\nforce F = rectangular(amplitude = 100 N, duration = 1 s) on m\nanalysis transient { until = 2 s }\n");
    let peak = get(&out, 0, "peak", &["m"]);
    assert!((peak - 2.0 * 100.0 / 800.0).abs() < 1e-9, "{peak}");
}

#[test]
fn short_rectangular_pulse_follows_the_residual_spectrum() {
    // t0 < Tn/2: x_max = 2 (F0/k) sin(pi t0 / Tn).
    let tn = 2.0 * std::f64::consts::PI / 20.0;
    let t0 = 0.2 * tn;
    let out = run(&format!(
        "mass m = 2 kg\nspring k = 800 N/m between ground and m\nforce F = rectangular(amplitude = 100 N, duration = {t0} s) on m\nanalysis transient {{ until = 2 s }}\n"
    ));
    let peak = get(&out, 0, "peak", &["m"]);
    let want = 2.0 * 100.0 / 800.0 * (std::f64::consts::PI * t0 / tn).sin();
    // The peak falls between steps: cubic Hermite interpolation finds it to ~1e-6.
    assert!((peak - want).abs() < 1e-5 * want, "{peak} vs {want}");
}

#[test]
fn impulse_is_an_exact_velocity_jump() {
    // I = 2 N*s on 2 kg: v = 1 m/s, x = (I / (m w)) sin(w t), peak 0.05 m.
    for method in ["exact", "newmark", "rk4", "euler"] {
        let out = run(&format!(
            "mass m = 2 kg\nspring k = 800 N/m between ground and m\nforce hit = impulse(magnitude = 2 N*s, at = 0.1 s) on m\nanalysis transient {{ until = 1 s, method = {method}, step = 1e-5 s, times = [0.1 s, 0.2 s] }}\n"
        ));
        let x = get(&out, 0, "displacement", &["2", "m"]);
        let want = 0.05 * (20.0f64 * 0.1).sin();
        assert!((x - want).abs() < 2e-4 * 0.05, "{method}: {x} vs {want}");
    }
}

#[test]
fn ramp_is_exact_with_a_linear_hold() {
    // x = (s/k)(t - sin(w t)/w) under F = s t, undamped, from rest.
    let out = run("mass m = 2 kg\nspring k = 800 N/m between ground and m\nforce F = ramp(slope = 100 N/s) on m\nanalysis transient { until = 1 s, step = 0.05 s, times = [0.95 s] }\n");
    let t: f64 = 0.95;
    let want = 100.0 / 800.0 * (t - (20.0 * t).sin() / 20.0);
    assert!((get(&out, 0, "displacement", &["1", "m"]) - want).abs() < 1e-12);
}

#[test]
fn two_dof_step_matches_modal_superposition() {
    // D 6.3: x(t) = sum_i phi_i phi_i^T F (1 - cos w_i t) / w_i^2.
    let out = run("mass m1 = 1 kg\nmass m2 = 1 kg\nspring k1 = 100 N/m between ground and m1\nspring k2 = 100 N/m between m1 and m2\n\
         force F = step(amplitude = 10 N) on m2\nanalysis transient { until = 1 s, times = [1 s] }\n");
    let s5 = 5f64.sqrt();
    let l = [100.0 * (3.0 - s5) / 2.0, 100.0 * (3.0 + s5) / 2.0];
    let mut x = [0.0; 2];
    for lam in l {
        // (K - lam M) phi = 0 with K = 100 [[2,-1],[-1,1]]: phi = [1, 2 - lam/100], normalized.
        let phi = [1.0, 2.0 - lam / 100.0];
        let nrm = (phi[0] * phi[0] + phi[1] * phi[1]).sqrt();
        let p = [phi[0] / nrm, phi[1] / nrm];
        let q = p[1] * 10.0 * (1.0 - (lam.sqrt() * 1.0).cos()) / lam;
        x[0] += p[0] * q;
        x[1] += p[1] * q;
    }
    assert!((get(&out, 0, "displacement", &["1", "m1"]) - x[0]).abs() < 1e-12);
    assert!((get(&out, 0, "displacement", &["1", "m2"]) - x[1]).abs() < 1e-12);
}

#[test]
fn trapezoid_convolution_converges_to_the_exact_step_response() {
    let exact = |t: f64| -> f64 {
        let (wn, z): (f64, f64) = (20.0, 0.05);
        let wd = wn * (1.0 - z * z).sqrt();
        100.0 / 800.0
            * (1.0
                - (-z * wn * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()))
    };
    let mut errs = Vec::new();
    for h in [2e-3, 1e-3] {
        let out = run(&format!(
            "{SDOF}force F = step(amplitude = 100 N) on m\nanalysis transient {{ until = 0.3 s, step = {h} s, method = trapezoid, times = [0.3 s] }}\n"
        ));
        errs.push((get(&out, 0, "displacement", &["1", "m"]) - exact(0.3)).abs());
    }
    let p = (errs[0] / errs[1]).log2();
    assert!((p - 2.0).abs() < 0.3, "order {p}: {errs:?}");
}

#[test]
fn coulomb_free_decay() {
    // D 2.5: m = 10 kg, k = 1000 N/m, mu = 0.1 from 100 mm: 5 half cycles, rest -1.9 mm at 1.5708 s.
    let out = run("mass m = 10 kg\nspring k = 1000 N/m between ground and m\nfriction f { mu = 0.1 } between ground and m\n\
         initial m { displacement = 100 mm }\nanalysis transient { until = 3 s }\n");
    assert_eq!(get(&out, 0, "half_cycles", &[]), 5.0);
    assert!((get(&out, 0, "rest_position", &[]) + 0.0019).abs() < 1e-9);
    assert!((get(&out, 0, "stop_time", &[]) - std::f64::consts::PI / 2.0).abs() < 1e-12);
    assert!((get(&out, 0, "loss_per_cycle", &[]) - 4.0 * 0.981 / 100.0).abs() < 1e-12);
}

#[test]
fn modal_exact_on_a_large_chain_agrees_with_newmark_and_the_dense_route() {
    let chain = |n: usize, extra: &str| {
        let mut s = String::new();
        for i in 1..=n {
            s += &format!("mass m{i} = 1 kg\n");
            let prev = if i == 1 {
                "ground".to_string()
            } else {
                format!("m{}", i - 1)
            };
            s += &format!("spring k{i} = 1000 N/m between {prev} and m{i}\n");
        }
        s += "force F = step(amplitude = 1 N) on m";
        s += &format!("{n}\n{extra}");
        s
    };
    // 45 coordinates: the modal route (more than 40, proportional by construction).
    let src = chain(45, "damping { alpha = 0.1 1/s, beta = 1e-4 s }\nanalysis transient { until = 1 s, times = [1 s] }\nanalysis transient { until = 1 s, times = [1 s], method = newmark, step = 1e-4 s }\n");
    let out = run(&src);
    let a = get(&out, 0, "displacement", &["1", "m45"]);
    let b = get(&out, 1, "displacement", &["1", "m45"]);
    assert!((a - b).abs() < 1e-4 * a.abs(), "{a} vs {b}");
    // 40 coordinates: the dense state-space route; the same chain one mass shorter agrees
    // with its own Newmark run to the same accuracy.
    let src = chain(40, "damping { alpha = 0.1 1/s, beta = 1e-4 s }\nanalysis transient { until = 1 s, times = [1 s] }\nanalysis transient { until = 1 s, times = [1 s], method = newmark, step = 1e-4 s }\n");
    let out = run(&src);
    let a = get(&out, 0, "displacement", &["1", "m40"]);
    let b = get(&out, 1, "displacement", &["1", "m40"]);
    assert!((a - b).abs() < 1e-4 * a.abs(), "{a} vs {b}");
}

#[test]
fn friction_integration_with_events_agrees_with_the_closed_form_decay() {
    // The D 2.5 block with a negligible damper goes through the adaptive integrator with events;
    // it must stop where the closed form says: -1.9 mm, at 5 half periods.
    let out = run("mass m = 10 kg\nspring k = 1000 N/m between ground and m\ndamper c = 1e-9 N*s/m between ground and m\n\
        friction f { mu = 0.1 } between ground and m\ninitial m { displacement = 100 mm }\n\
        analysis transient { until = 3 s, step = 1 ms, times = [1.6 s, 3 s] }\n");
    assert!((get(&out, 0, "displacement", &["1", "m"]) + 0.0019).abs() < 1e-8);
    assert!((get(&out, 0, "displacement", &["2", "m"]) + 0.0019).abs() < 1e-8);
    assert_eq!(get(&out, 0, "velocity", &["2", "m"]), 0.0);
    // The integrator is adaptive: a coarse output step (a sixth of the period) changes
    // nothing but the sampling.
    let out = run("mass m = 10 kg\nspring k = 1000 N/m between ground and m\ndamper c = 1e-9 N*s/m between ground and m\n\
        friction f { mu = 0.1 } between ground and m\ninitial m { displacement = 100 mm }\n\
        analysis transient { until = 3 s, step = 0.1 s, times = [1.6 s, 3 s] }\n");
    assert!((get(&out, 0, "displacement", &["1", "m"]) + 0.0019).abs() < 1e-8);
    assert!((get(&out, 0, "displacement", &["2", "m"]) + 0.0019).abs() < 1e-8);
    assert!((get(&out, 0, "peak", &["m"]) - 0.1).abs() < 1e-9);
}

#[test]
fn forced_stick_slip_does_not_depend_on_the_output_step() {
    // A harmonically forced block that sticks and breaks away 16 times in 10 s: reversals
    // and breakaways are located as events, so the state at 10 s is the same at a coarse
    // and a fine output step.
    let model = |step: &str| {
        format!("mass m = 10 kg\nspring k = 1000 N/m between ground and m\nfriction f {{ mu = 0.1 }} between ground and m\n\
            force F = harmonic(amplitude = 30 N, frequency = 5 rad/s) on m\n\
            analysis transient {{ until = 10 s, times = [10 s], step = {step} }}\n")
    };
    let coarse = run(&model("0.05 s"));
    let fine = run(&model("1e-3 s"));
    let (a, b) = (
        get(&coarse, 0, "displacement", &["1", "m"]),
        get(&fine, 0, "displacement", &["1", "m"]),
    );
    assert!(a.abs() > 1e-3, "{a}");
    assert!((a - b).abs() < 1e-6 * a.abs(), "{a} vs {b}");
}

#[test]
fn closed_form_peaks_are_reported_beside_the_numerical_ones() {
    // A damped step: (F0/k)(1 + e^(-zeta pi / sqrt(1 - zeta^2))).
    let out = run(&format!(
        "{SDOF}force F = step(amplitude = 100 N) on m\nanalysis transient {{ until = 2 s }}\n"
    ));
    let z: f64 = 0.05;
    let want = 100.0 / 800.0 * (1.0 + (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp());
    assert!((get(&out, 0, "closed_form_peak", &[]) - want).abs() < 1e-12);
    assert!((get(&out, 0, "peak", &["m"]) - want).abs() < 1e-5 * want);
}

/// The Duhamel closed-form peak of an undamped SDOF (m = 2 kg, k = 800 N/m, Tn = 0.314 s)
/// under a 100 N pulse of the given shape, against the exact run's numerical peak.
fn pulse_peaks(shape: &str, ratio: f64, options: &str) -> (f64, f64) {
    let tn = 2.0 * std::f64::consts::PI / 20.0;
    let out = run(&format!(
        "mass m = 2 kg\nspring k = 800 N/m between ground and m\nforce F = {shape}(amplitude = 100 N, duration = {} s) on m\nanalysis transient {{ until = 1.5 s{options} }}\n",
        ratio * tn
    ));
    (
        get(&out, 0, "closed_form_peak", &[]),
        get(&out, 0, "peak", &["m"]),
    )
}

#[test]
fn half_sine_closed_form_agrees_with_the_exact_run() {
    // Pulses shorter and longer than Tn/2, and the classical worst case t0/Tn = 0.8 (peak
    // about 1.77 F0/k); a fine step, since the linear hold only approximates the curve.
    for ratio in [0.2, 0.8, 2.0] {
        let (closed, numerical) = pulse_peaks("half_sine", ratio, ", step = 1e-5 s");
        assert!(
            (closed - numerical).abs() < 1e-5 * closed,
            "t0/Tn = {ratio}: {closed} vs {numerical}"
        );
        if ratio == 0.8 {
            assert!((closed / (100.0 / 800.0) - 1.768).abs() < 5e-3);
        }
    }
}

#[test]
fn triangular_closed_form_agrees_with_the_exact_run() {
    // The linear hold is exact for a triangle (its apex is a breakpoint), so at the default
    // step the two agree to the Hermite peak location between steps (~1e-6).
    for ratio in [0.3, 1.0, 2.5] {
        let (closed, numerical) = pulse_peaks("triangular", ratio, "");
        assert!(
            (closed - numerical).abs() < 1e-5 * closed,
            "t0/Tn = {ratio}: {closed} vs {numerical}"
        );
    }
}

#[test]
fn banded_newmark_handles_jumps_and_impulses_like_the_exact_route() {
    // A 30-mass chain (Newmark's banded path) hit by a rectangular pulse and an impulse:
    // the load jumps restart the acceleration through the banded mass solve.
    let mut s = String::new();
    for i in 1..=30 {
        s += &format!("mass m{i} = 1 kg\n");
        let prev = if i == 1 {
            "ground".to_string()
        } else {
            format!("m{}", i - 1)
        };
        s += &format!("spring k{i} = 1000 N/m between {prev} and m{i}\n");
    }
    s += "damping { alpha = 0.1 1/s, beta = 1e-4 s }\n";
    s += "force P = rectangular(amplitude = 5 N, duration = 0.2 s) on m30\n";
    s += "force hit = impulse(magnitude = 0.5 N*s, at = 0.3 s) on m15\n";
    s += "analysis transient { until = 1 s, times = [0.25 s, 1 s] }\n";
    s += "analysis transient { until = 1 s, times = [0.25 s, 1 s], method = newmark, step = 1e-4 s }\n";
    let out = run(&s);
    for (t, m) in [("1", "m30"), ("2", "m30"), ("2", "m15")] {
        let a = get(&out, 0, "displacement", &[t, m]);
        let b = get(&out, 1, "displacement", &[t, m]);
        let scale = get(&out, 0, "peak", &[m]);
        assert!(
            a.abs() > 1e-2 * scale,
            "sample {t} {m}: {a} is too small to compare"
        );
        assert!((a - b).abs() < 1e-3 * scale, "sample {t} {m}: {a} vs {b}");
    }
}

/// Under the default linear hold, `exact` carries a harmonic load as oscillator states, so
/// it is exact at any step: undamped, from rest, x(t) = (F0/k)/(1 - r^2) (sin w t -
/// r sin w_n t) (Rao eq. 3.x, the total response), here with steps of a third of the
/// forcing period.
#[test]
fn exact_method_is_exact_for_a_harmonic_load_at_a_coarse_step() {
    let (m, k, f0, w): (f64, f64, f64, f64) = (2.0, 800.0, 10.0, 13.0);
    let wn = (k / m).sqrt();
    let r = w / wn;
    let want = |t: f64| f0 / k / (1.0 - r * r) * ((w * t).sin() - r * (wn * t).sin());
    let h = 2.0 * std::f64::consts::PI / w / 3.0;
    let out = run(&format!(
        "mass m = 2 kg\nspring k = 800 N/m between ground and m\n\
         force F = harmonic(amplitude = 10 N, frequency = 13 rad/s) on m\n\
         analysis transient {{ until = 3 s, step = {h} s, times = [1 s, 3 s] }}\n"
    ));
    for (i, t) in [(1, 1.0), (2, 3.0)] {
        let x = get(&out, 0, "displacement", &[&i.to_string(), "m"]);
        assert!(
            (x - want(t)).abs() < 1e-12,
            "x({t}) = {x}, want {}",
            want(t)
        );
    }
}

/// The closed-form and the numerical peak of m = 2 kg, k = 800 N/m (Tn = 0.314 s) with a
/// dashpot c under `load`, run by `exact` at `step`.
fn damped_peaks(c: f64, load: &str, until: f64, step: f64) -> (f64, f64) {
    let out = run(&format!(
        "mass m = 2 kg\nspring k = 800 N/m between ground and m\ndamper d = {c} N*s/m between ground and m\n\
         force F = {load} on m\nanalysis transient {{ until = {until} s, step = {step} s }}\n"
    ));
    (
        get(&out, 0, "closed_form_peak", &[]),
        get(&out, 0, "peak", &["m"]),
    )
}

/// Damped closed forms (rectangular pulse and impulse) against exact runs of the same
/// model with a damper: the exact route is exact for a rectangle (held constant between
/// breakpoints) and for an impulse (a velocity jump), so the two agree to the Hermite
/// location of the peak between steps.
#[test]
fn damped_rectangle_and_impulse_closed_forms_agree_with_the_exact_run() {
    let tn = 2.0 * std::f64::consts::PI / 20.0;
    for (c, ratio) in [
        (4.0, 0.2),
        (4.0, 0.45),
        (16.0, 0.3),
        (16.0, 1.5),
        (40.0, 0.7),
    ] {
        let load = format!(
            "rectangular(amplitude = 100 N, duration = {} s)",
            ratio * tn
        );
        let (closed, numerical) = damped_peaks(c, &load, 1.5, 1e-4);
        assert!(
            (closed - numerical).abs() < 1e-7 * closed,
            "c = {c}, t0/Tn = {ratio}: {closed} vs {numerical}"
        );
    }
    for c in [4.0, 16.0, 40.0] {
        let load = "impulse(magnitude = 3 N*s, at = 0.01 s)";
        let (closed, numerical) = damped_peaks(c, load, 1.0, 1e-4);
        assert!(
            (closed - numerical).abs() < 1e-7 * closed,
            "impulse, c = {c}: {closed} vs {numerical}"
        );
    }
}

/// A uniform fixed-free chain of 50 masses (m = 1 kg, k = 1000 N/m), Rayleigh damping and a
/// 1 N step on the free end: large and lumped, so `exact` runs the banded exponential. The
/// reference is the closed modal solution: phi_j(i) = sin(i theta_j), theta_j =
/// (2j - 1) pi / (2n + 1), w_j^2 = 4 k/m sin^2(theta_j / 2), each mode's damped step response.
#[test]
fn banded_exact_matches_the_closed_modal_solution_of_a_uniform_chain() {
    let n = 50usize;
    let (m, k, alpha, beta) = (1.0f64, 1000.0f64, 0.1f64, 1e-4f64);
    let mut src = chain(n, |_| m, |_| k);
    src += &format!("damping {{ alpha = {alpha} 1/s, beta = {beta} s }}\nforce F = step(amplitude = 1 N) on m{n}\n");
    src += "analysis transient { until = 2 s, step = 1 ms, times = [0.5 s, 2 s] }\n";
    let out = run(&src);
    let Some(r) = out.runs[0].result::<vib::analysis::time::transient::TransientResult>() else {
        panic!("not a transient run")
    };
    assert!(
        r.notes.iter().any(|s| s.starts_with("exact, banded")),
        "{:?}",
        r.notes
    );
    let reference = |i: usize, t: f64| -> f64 {
        (1..=n)
            .map(|j| {
                let th = (2 * j - 1) as f64 * std::f64::consts::PI / (2 * n + 1) as f64;
                let phi = |p: usize| (p as f64 * th).sin();
                let mu: f64 = (1..=n).map(|p| m * phi(p) * phi(p)).sum();
                let lam = 4.0 * k / m * (th / 2.0).sin().powi(2);
                let s = (alpha + beta * lam) / 2.0;
                let wd = (lam - s * s).sqrt();
                let q = phi(n) / mu / lam
                    * (1.0 - (-s * t).exp() * ((wd * t).cos() + s / wd * (wd * t).sin()));
                phi(i) * q
            })
            .sum()
    };
    for (sample, t) in [("1", 0.5), ("2", 2.0)] {
        for i in [1, 25, n] {
            let name = format!("m{i}");
            let x = get(&out, 0, "displacement", &[sample, &name]);
            let xr = reference(i, t);
            // 1e-10 of the end's static deflection n/k = 0.05 m: round-off, not truncation.
            assert!((x - xr).abs() < 5e-12, "{name} at {t} s: {x} vs {xr}");
        }
    }
}

/// A block on a belt (a support moving at 0.1 m/s), held by a spring: kinetic friction 2 N,
/// static 3 N. From rest it slips, m x'' = -k x + F_k, x = (F_k/k)(1 - cos wt), until its
/// speed meets the belt's (sin wt = 1/2); then sticks and rides the belt until k x = F_s;
/// then slips again about F_k/k from x = F_s/k at the belt's speed: the amplitude is
/// sqrt((F_s - F_k)^2/k^2 + (v/w)^2), the peak F_k/k + that, a quarter of the phase later.
#[test]
fn a_block_on_a_moving_belt_sticks_and_slips_as_the_closed_form_says() {
    let out = run("mass m = 1 kg\nspring k = 100 N/m between ground and m\n\
        support belt = ramp(slope = 0.1 m/s)\n\
        friction f { force = 2 N, static = 3 N } between belt and m\n\
        analysis transient { until = 1.5 s, step = 1 ms }\n");
    let (k, fk, fs, vb, w) = (100.0f64, 2.0f64, 3.0f64, 0.1f64, 10.0f64);
    let t_stick = (0.5f64).asin() / w;
    let x_stick = fk / k * (1.0 - (w * t_stick).cos());
    let t_break = t_stick + (fs / k - x_stick) / vb;
    let (a, b) = (fs / k - fk / k, vb / w);
    let amplitude = (a * a + b * b).sqrt();
    let t_peak = t_break + (b / a).atan() / w;
    let peak = get(&out, 0, "peak", &["m"]);
    let at = get(&out, 0, "peak_time", &["m"]);
    assert!((peak - (fk / k + amplitude)).abs() < 1e-8, "{peak}");
    assert!((at - t_peak).abs() < 1e-6, "{at} vs {t_peak}");
}

/// A block (m2 = 1 kg) on a block (m1 = 2 kg, k = 200 N/m to ground), 1 N of friction
/// between them. From 10 mm the force the contact must hold, m2 k x0 / (m1 + m2) = 0.67 N,
/// is within it: they move as one, x1 = x0 cos(sqrt(k / (m1 + m2)) t). From 50 mm it is not:
/// m1 slips about F/k, x1 = F/k + (x0 - F/k) cos(sqrt(k/m1) t), while friction alone
/// decelerates m2, x2 = -F t^2 / (2 m2), until their speeds meet (after 0.2 s).
#[test]
fn friction_between_two_blocks_holds_or_slips_as_the_closed_forms_say() {
    let model = |x0: &str| {
        run(&format!(
            "mass m1 = 2 kg\nmass m2 = 1 kg\nspring k = 200 N/m between ground and m1\n\
             friction f {{ force = 1 N }} between m1 and m2\ninitial m1 {{ displacement = {x0} }}\n\
             analysis transient {{ until = 1 s, step = 1 ms, times = [0.2 s, 1 s] }}\n"
        ))
    };
    let out = model("10 mm");
    let w = (200.0f64 / 3.0).sqrt();
    for (sample, t) in [("1", 0.2), ("2", 1.0)] {
        let x1 = get(&out, 0, "displacement", &[sample, "m1"]);
        let v2 = get(&out, 0, "velocity", &[sample, "m2"]);
        let (xr, vr) = (0.01 * (w * t).cos(), -0.01 * w * (w * t).sin());
        assert!((x1 - xr).abs() < 1e-10, "{x1} vs {xr}");
        assert!((v2 - vr).abs() < 1e-9, "{v2} vs {vr}");
    }
    let out = model("50 mm");
    let x1 = get(&out, 0, "displacement", &["1", "m1"]);
    let x2 = get(&out, 0, "displacement", &["1", "m2"]);
    assert!((x1 - (0.005 + 0.045 * 2.0f64.cos())).abs() < 1e-10, "{x1}");
    assert!((x2 + 0.02).abs() < 1e-10, "{x2}");
}

/// The damped half-sine, symmetric triangular and decaying triangular closed forms against
/// the exact run (a step of 1e-5 s, so the linear hold's error on the half-sine's curve is
/// ~1e-9; the triangles are exact under it), over light to heavy damping and short to long
/// pulses; and the undamped decaying triangle too.
#[test]
fn damped_half_sine_and_triangle_closed_forms_agree_with_the_exact_run() {
    let tn = 2.0 * std::f64::consts::PI / 20.0;
    for shape in ["half_sine", "triangular", "decaying_triangle"] {
        for c in [0.0, 4.0, 16.0, 40.0] {
            if c == 0.0 && shape != "decaying_triangle" {
                continue;
            }
            for ratio in [0.2, 0.8, 2.0] {
                let load = format!("{shape}(amplitude = 100 N, duration = {} s)", ratio * tn);
                let (closed, numerical) = damped_peaks(c, &load, 1.5, 1e-5);
                assert!(
                    (closed - numerical).abs() < 1e-7 * closed,
                    "{shape}, c = {c}, t0/Tn = {ratio}: {closed} vs {numerical}"
                );
            }
        }
    }
}

/// The half-bandwidths the assembly reads from its triplets (so banded solvers skip the
/// scan of the dense matrices) bound what a scan of those matrices finds, for every model in
/// the repository; and they are absent when coordinates are condensed.
#[test]
fn the_assemblys_bands_bound_the_dense_matrices() {
    let mut checked = 0;
    for dir in ["models/examples", "models/textbook"] {
        for entry in std::fs::read_dir(dir).expect("models directory") {
            let path = entry.expect("entry").path();
            let src = std::fs::read_to_string(&path).expect("model");
            let out = vib::driver::run_source(
                &path.to_string_lossy(),
                &src,
                Some(std::path::Path::new(dir)),
                &vib::driver::Options::default(),
            );
            let Some(a) = &out.assembled else { continue };
            let Ok(d) = vib::assembly::dynamic(a) else {
                continue;
            };
            let scan = vib::numerics::banded::bandwidth;
            match d.bands {
                Some(b) => {
                    assert!(d.condensed.is_empty(), "{}", path.display());
                    assert!(scan(&[&d.m]) <= b.m, "{}", path.display());
                    let mut kc = vec![&d.k, &d.c];
                    kc.extend(d.k_loss.as_ref());
                    assert!(scan(&kc) <= b.kc, "{}", path.display());
                    checked += 1;
                }
                None => assert!(!d.condensed.is_empty(), "{}", path.display()),
            }
        }
    }
    assert!(checked > 50, "{checked}");
}

/// `analysis static` on long chains (the banded Cholesky route) against closed forms: a
/// uniform chain of 60 springs k from ground with F on its end stretches each spring by F/k,
/// x_i = i F/k; a chain whose springs alternate 1 and 3 kN/m gives the sum of F/k_j; and with
/// a negative spring (K indefinite but not singular) the dense route solves it.
#[test]
fn static_on_long_chains_matches_the_series_sums() {
    let statics = |ks: &[f64]| {
        let mut s = chain(ks.len(), |_| 1.0, |i| ks[i - 1]);
        s += &format!("force F = 2 N on m{}\nanalysis static\n", ks.len());
        run(&s)
    };
    let uniform = vec![1000.0; 60];
    let out = statics(&uniform);
    for i in [1usize, 30, 60] {
        let x = get(&out, 0, "displacement", &[&format!("m{i}")]);
        assert!((x - i as f64 * 2.0 / 1000.0).abs() < 1e-14, "m{i}: {x}");
    }
    let alternating: Vec<f64> = (0..60)
        .map(|i| if i % 2 == 0 { 1000.0 } else { 3000.0 })
        .collect();
    let out = statics(&alternating);
    let want: f64 = alternating.iter().map(|k| 2.0 / k).sum();
    let x = get(&out, 0, "displacement", &["m60"]);
    assert!((x - want).abs() < 1e-14, "{x} vs {want}");
    assert!((get(&out, 0, "force", &["k37"]) - 2.0).abs() < 1e-12);
    // A -1500 N/m spring from m30 to ground outweighs the chain's 1000/30 N/m there: K is
    // indefinite (the banded Cholesky declines) but invertible, and the dense LU solves it.
    let mut s = chain(30, |_| 1.0, |_| 1000.0);
    s += "spring neg = -1500 N/m between ground and m30\nforce F = 2 N on m30\nanalysis static\n";
    let out = run(&s);
    // m30 sees the chain's 1000/30 N/m in parallel with -1500 N/m: k_eq = -1466.67 N/m.
    let k_eq = 1000.0 / 30.0 - 1500.0;
    let x = get(&out, 0, "displacement", &["m30"]);
    assert!((x - 2.0 / k_eq).abs() < 1e-12, "{x} vs {}", 2.0 / k_eq);
}

/// Without `step`, a lumped narrow-band model's default step (a twentieth of the shortest
/// period) comes from w_max by bisection on the inertia of K - sigma M, not from all the
/// modes: against the closed form of a uniform fixed-free chain of 60 masses,
/// w_max = 2 sqrt(k/m) sin((2n - 1) pi / (2 (2n + 1))), for `exact` and `newmark`.
#[test]
fn default_step_of_a_long_chain_comes_from_its_highest_frequency() {
    let n = 60usize;
    let mut s = chain(n, |_| 2.0, |_| 800.0);
    s += &format!("force F = step(amplitude = 1 N) on m{n}\n");
    s += "analysis transient { until = 5 s }\nanalysis transient { until = 5 s, method = newmark }\n";
    let out = run(&s);
    let th = (2 * n - 1) as f64 * std::f64::consts::PI / (2 * (2 * n + 1)) as f64;
    let wmax = 2.0 * (800.0f64 / 2.0).sqrt() * th.sin();
    let want = 2.0 * std::f64::consts::PI / wmax / 20.0;
    for run_index in [0, 1] {
        let h = get(&out, run_index, "step", &[]);
        assert!((h - want).abs() < 1e-13 * want, "{h} vs {want}");
    }
}
