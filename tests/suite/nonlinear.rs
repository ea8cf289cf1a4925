//! Nonlinear springs and dampers (`cubic`, `gap`, `law`) through the real pipeline, each
//! number against a closed form or a computation made here another way, over random
//! inputs: the static equilibrium, the linearization, free and forced time histories, a
//! stop's contact force, periods and equilibria; and the diagnostics of misuse.

use crate::common::{get, run, Lcg};

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs().max(1e-300),
        "{what}: {a} vs {b} (rel {:.2e})",
        (a - b).abs() / b.abs().max(1e-300)
    );
}

/// The root of k x + k3 x^3 = f (k, k3 > 0) by bisection: one root, monotone.
fn cubic_root(k: f64, k3: f64, f: f64) -> f64 {
    let (mut lo, mut hi) = (f.min(0.0) / k - 1.0, f.max(0.0) / k + 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if k * mid + k3 * mid.powi(3) < f {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn a_cubic_spring_settles_where_its_law_balances_the_load_and_vibrates_on_its_tangent() {
    let mut r = Lcg(11);
    for case in 0..12 {
        let (m, k) = (r.uniform(0.5, 50.0), r.uniform(100.0, 1e4));
        let k3 = k * r.uniform(1.0, 1e3);
        let f = r.uniform(-2.0, 2.0) * k * 0.1;
        // The same spring written both ways: the `cubic` key and a `law`.
        for form in [
            format!("spring s = {k} N/m between ground and m {{ cubic = {k3} N/m^3 }}"),
            format!(
                "spring s between ground and m {{ law = {k} N/m * delta + {k3} N/m^3 * delta^3 }}"
            ),
        ] {
            let src = format!(
                "mass m = {m} kg\n{form}\nforce F = {f} N on m\nanalysis static\nanalysis modes\n"
            );
            let out = run(&src);
            let x = cubic_root(k, k3, f);
            close(
                get(&out, 0, "displacement", &["m"]),
                x,
                1e-10,
                "equilibrium",
            );
            close(get(&out, 0, "force", &["s"]), f, 1e-10, "tension");
            let w = ((k + 3.0 * k3 * x * x) / m).sqrt();
            close(
                get(&out, 1, "frequency", &["1"]),
                w,
                1e-10,
                &format!("case {case}: tangent"),
            );
        }
    }
}

#[test]
fn a_free_duffing_oscillator_returns_after_the_quadrature_period_and_keeps_its_energy() {
    let mut r = Lcg(5);
    for _ in 0..4 {
        let (m, k) = (r.uniform(1.0, 20.0), r.uniform(500.0, 5000.0));
        let k3 = k * r.uniform(10.0, 200.0);
        let a = r.uniform(0.02, 0.3);
        let src = format!(
            "mass m = {m} kg\nspring s between ground and m {{ law = {k} N/m * delta + {k3} N/m^3 * delta^3 }}\n\
             initial m {{ displacement = {a} m }}\nanalysis period {{ amplitudes = [{a} m] }}\n"
        );
        let out = run(&src);
        let t = get(&out, 0, "period", &["1"]);
        // The hardening Duffing's exact period: 4 K(kappa) / sqrt(w0^2 + eps A^2), with
        // kappa^2 = eps A^2 / (2 (w0^2 + eps A^2)), w0^2 = k/m, eps = k3/m (an AGM here).
        let (w2, eps) = (k / m, k3 / m);
        let kappa2 = eps * a * a / (2.0 * (w2 + eps * a * a));
        let (mut x, mut y) = (1.0f64, (1.0 - kappa2).sqrt());
        for _ in 0..40 {
            (x, y) = (0.5 * (x + y), (x * y).sqrt());
        }
        let exact = 4.0 * (std::f64::consts::PI / (2.0 * x)) / (w2 + eps * a * a).sqrt();
        close(t, exact, 1e-10, "period");
        // The time run comes back to the release point after one period.
        let run2 = run(&format!(
            "{src}analysis transient {{ until = {t} s, times = [{t} s] }}\n"
        ));
        let tr = run2.runs[1]
            .result::<vib::analysis::time::transient::TransientResult>()
            .expect("transient");
        let end = tr.samples.last().expect("a sample");
        close(end.x[0], a, 1e-7, "return");
        assert!(
            end.v[0].abs() < 1e-6 * a * w2.sqrt(),
            "at rest: {}",
            end.v[0]
        );
        assert!(tr.untrusted.is_empty(), "{:?}", tr.untrusted);
    }
}

#[test]
fn a_stop_limits_the_travel_to_its_energy_balance() {
    // A block on a soft spring between two stiff stops: at its deepest point,
    // 1/2 m v0^2 = 1/2 k x^2 + 1/2 ks (x - g)^2.
    let mut r = Lcg(3);
    for _ in 0..6 {
        let (m, k) = (r.uniform(0.5, 5.0), r.uniform(100.0, 2000.0));
        let ks = k * r.uniform(20.0, 500.0);
        let g = r.uniform(0.002, 0.02);
        let v0 = r.uniform(1.0, 3.0) * g * (k / m).sqrt() * 2.0;
        let period = std::f64::consts::TAU * (m / k).sqrt();
        let src = format!(
            "mass m = {m} kg\nspring k = {k} N/m between ground and m\n\
             spring stop = {ks} N/m between ground and m {{ gap = {g} m }}\n\
             initial m {{ velocity = {v0} m/s }}\nanalysis transient {{ until = {} s }}\n",
            0.5 * period
        );
        let out = run(&src);
        // (k + ks) x^2 - 2 ks g x + ks g^2 - m v0^2 = 0, the larger root.
        let (qa, qb, qc) = (k + ks, -2.0 * ks * g, ks * g * g - m * v0 * v0);
        let x = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        assert!(x > g, "the stop engages");
        close(get(&out, 0, "peak", &["m"]), x, 1e-7, "deepest point");
        close(
            get(&out, 0, "force_peak", &["stop"]),
            ks * (x - g),
            1e-6,
            "stop force",
        );
    }
}

#[test]
fn a_torsional_law_is_checked_in_moments_and_angles() {
    let out = run(
        "disk d = 2 kg*m^2\nspring s between ground and d { law = 500 N*m/rad * delta + 50 N*m/rad^3 * delta^3 }\n\
         moment T = 100 N*m on d\nanalysis static\n",
    );
    let x = cubic_root(500.0, 50.0, 100.0);
    close(get(&out, 0, "displacement", &["d"]), x, 1e-10, "angle");
}

#[test]
fn equilibria_of_a_two_mass_model_have_the_types_of_their_linearization() {
    // Two unit masses, each on a softening-then-hardening law -x + x^3 to ground, joined by a
    // weak spring c: the 9 equilibria of (x^3 - x + c (x - y), y^3 - y + c (y - x)) for small
    // c are near (0, +-1) combinations; at the outer four the tangent is positive definite.
    let out = run("mass a = 1 kg\nmass b = 1 kg\n\
         spring sa between ground and a { law = -1 N/m * delta + 1 N/m^3 * delta^3 }\n\
         spring sb between ground and b { law = -1 N/m * delta + 1 N/m^3 * delta^3 }\n\
         spring c = 0.05 N/m between a and b\n\
         analysis equilibria { from = -2 m, to = 2 m }\n");
    let n = get(&out, 0, "count", &[]) as usize;
    assert_eq!(n, 9);
    let r = out.runs[0]
        .result::<vib::analysis::nonlinear::equilibria::EquilibriaResult>()
        .expect("equilibria");
    for e in &r.equilibria {
        let (x, y) = (e.position[0], e.position[1]);
        // Each is a root of the residual.
        let f0 = x.powi(3) - x + 0.05 * (x - y);
        let f1 = y.powi(3) - y + 0.05 * (y - x);
        assert!(f0.abs() < 1e-10 && f1.abs() < 1e-10, "({x}, {y})");
        // The tangent K = [[3x^2 - 1 + c, -c], [-c, 3y^2 - 1 + c]] with M = I, C = 0:
        // definite -> center, indefinite -> saddle, negative definite -> saddle too
        // (lambda^2 = -mu > 0 gives real pairs of both signs).
        let (k11, k22, k12) = (3.0 * x * x - 0.95, 3.0 * y * y - 0.95, -0.05);
        let det = k11 * k22 - k12 * k12;
        let want = if det > 0.0 && k11 > 0.0 {
            "center"
        } else {
            "saddle"
        };
        assert_eq!(e.kind.word(), want, "({x}, {y})");
    }
}

#[test]
fn nonlinear_misuse_is_a_diagnostic() {
    let cases = [
        (
            "spring s = 1 kN/m between ground and m { law = 1000 N/m * delta }",
            "vib::model::law",
        ),
        (
            "spring s between ground and m { law = 1000 N/m * delta + 5 N/m * delta^3 }",
            "vib::units::mismatch",
        ),
        (
            "spring s between ground and m { law = 1000 N * delta }",
            "vib::units::mismatch",
        ),
        (
            "spring s = 1 kN/m between ground and m { cubic = 1 N/m^3, gap = 1 mm }",
            "vib::model::law",
        ),
        (
            "spring s = 1 kN/m between ground and m { side = positive }",
            "vib::model::law",
        ),
        (
            "spring s between ground and m { law = 1000 N/m * delta * sin(2 rad/s * t) }",
            "vib::eval::argument",
        ),
        (
            "spring s = 1 kN/m between ground and m { gap = -1 mm }",
            "vib::model::law",
        ),
    ];
    for (line, code) in cases {
        let src = format!("mass m = 1 kg\n{line}\nanalysis static\n");
        let out =
            vib::driver::run_source("model.vib", &src, None, &vib::driver::Options::default());
        let codes: Vec<&str> = out
            .items
            .iter()
            .filter(|i| !i.warning)
            .map(|i| i.code.as_str())
            .collect();
        assert_eq!(codes, [code], "{line}");
        assert_eq!(vib::cli::code(&out, false, false), 1, "{line}");
    }
    // A linear method on a nonlinear model names the ones that integrate laws.
    let out = vib::driver::run_source(
        "model.vib",
        "mass m = 1 kg\nspring s = 1 kN/m between ground and m { cubic = 1e5 N/m^3 }\n\
         initial m { displacement = 1 cm }\nanalysis transient { until = 1 s, method = exact }\n",
        None,
        &vib::driver::Options::default(),
    );
    let text =
        vib::report::diagnostics::render_all(&out, &vib::report::diagnostics::Style::plain());
    assert!(text.contains("does not integrate force laws"), "{text}");
}

#[test]
fn van_der_pol_cycles_match_an_independent_integration() {
    // (eps, period, amplitude) from scipy's DOP853 at rtol 1e-12 (the returns of x' = 0 from
    // above, x over the last cycle sampled 200,001 times), computed outside the project.
    let cases = [
        (0.1, 6.2871112723, 2.0001039799),
        (1.0, 6.6632868593, 2.0086198609),
        (3.0, 8.8590954997, 2.0233041417),
    ];
    for (eps, period, amplitude) in cases {
        let out = run(&format!(
            "mass m = 1 kg\nspring k = 1 N/m between ground and m\n\
             damper vdp between ground and m {{ law = -{eps} N*s/m * (1 - delta^2 / (1 m^2)) * rate }}\n\
             initial m {{ displacement = 0.5 m }}\nanalysis limit_cycle\n"
        ));
        close(get(&out, 0, "period", &[]), period, 1e-9, "period");
        close(
            get(&out, 0, "amplitude", &["m"]),
            amplitude,
            1e-8,
            "amplitude",
        );
        assert_eq!(get(&out, 0, "stable", &[]), 1.0);
        // Averaging: amplitude 2 for any eps (exactly, for the van der Pol law).
        close(
            get(&out, 0, "averaged_amplitude", &["m"]),
            2.0,
            1e-9,
            "averaging",
        );
    }
    // Liouville: the one nontrivial multiplier of a 1-DOF cycle is
    // exp(integral of the trace of the Jacobian over a period) = exp(-eps int (x^2 - 1) dt);
    // for eps = 0.1, about exp(-0.1 * 2 pi * (A^2 / 2 - 1)) = 0.533.
    let out = run("mass m = 1 kg\nspring k = 1 N/m between ground and m\n\
         damper vdp between ground and m { law = -0.1 N*s/m * (1 - delta^2 / (1 m^2)) * rate }\n\
         initial m { displacement = 0.5 m }\nanalysis limit_cycle\n");
    close(
        get(&out, 0, "floquet", &["1"]),
        (-0.2 * std::f64::consts::PI).exp(),
        2e-3,
        "multiplier",
    );
    // A damped linear oscillator has no cycle: it decays, and says so.
    let out = vib::driver::run_source(
        "model.vib",
        "mass m = 1 kg\nspring k = 1 N/m between ground and m\ndamper c = 0.1 N*s/m between ground and m\n\
         initial m { displacement = 0.5 m }\nanalysis limit_cycle\n",
        None,
        &vib::driver::Options::default(),
    );
    let text =
        vib::report::diagnostics::render_all(&out, &vib::report::diagnostics::Style::plain());
    assert!(text.contains("decays to an equilibrium"), "{text}");
}

#[test]
fn nonlinear_analyses_write_their_portraits_and_backbones_with_out() {
    let dir = std::env::temp_dir().join(format!("vib-nonlinear-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = run("pendulum P { mass = 1 kg, length = 1 m, large = true }\n\
         initial P { displacement = 1 rad }\n\
         analysis equilibria\nanalysis period { amplitudes = [0.5 rad, 1 rad, 2 rad] }\n");
    let files = vib::report::files::write(&out, &dir).expect("write");
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "equilibria.csv",
            "equilibria-phase-portrait.svg",
            "period.csv",
            "period-backbone.svg"
        ]
    );
    let csv = std::fs::read_to_string(dir.join("equilibria.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.contains(",saddle") && csv.contains(",center"), "{csv}");
    let svg = std::fs::read_to_string(dir.join("equilibria-phase-portrait.svg")).unwrap();
    // Every trajectory a polyline, the three equilibria marked.
    assert!(svg.matches("<polyline").count() > 50, "trajectories");
    assert_eq!(svg.matches("<circle").count(), 3);
    let r = out.runs[0]
        .result::<vib::analysis::nonlinear::equilibria::EquilibriaResult>()
        .expect("equilibria");
    let p = r.portrait.as_ref().expect("a portrait");
    // A conservative portrait: each trajectory keeps its energy v^2/2 + g/l (1 - cos x).
    let g = 9.81;
    for t in &p.trajectories {
        let e = |(x, v): (f64, f64)| 0.5 * v * v + g * (1.0 - x.cos());
        let (e0, e1) = (e(t[0]), e(*t.last().unwrap()));
        assert!((e1 - e0).abs() <= 1e-6 * e0.max(1.0), "{e0} {e1}");
    }
    // The separatrices through the saddles at +-pi lie on the separatrix energy 2 g / l.
    for t in &p.separatrices {
        for &(x, v) in t.iter().step_by(7) {
            let e = 0.5 * v * v + g * (1.0 - x.cos());
            assert!((e - 2.0 * g).abs() < 1e-5 * 2.0 * g, "{e}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_impact_oscillator_that_amplifies_errors_is_not_trusted() {
    // Two masses, a both-sided stop, forcing near a resonance: 64 contacts in 3.6 s. Its
    // history at rtol 1e-9 ends 0.8 % from scipy DOP853 at 1e-12 (computed outside vib), so
    // the run must not pass as accurate; the self-check at 1e-11 says so.
    let src = "mass m1 = 3.9366544780917025 kg\nmass m2 = 4.726251585268639 kg\n\
        spring s1 = 822.2607464757544 N/m between ground and m1 { cubic = 50340.303345852626 N/m^3 }\n\
        damper d1 between ground and m1 { law = 1.521895475083641 N*s/m * rate + 4.761222276455968 N*s^3/m^3 * rate^3 }\n\
        spring s2 = 1849.2857039095295 N/m between m1 and m2\n\
        spring stop = 37466.79834124708 N/m between ground and m2 { gap = 0.004661561482881033 m }\n\
        force F = harmonic(amplitude = 10.015994002884712 N, frequency = 19.376995198577887 rad/s) on m1\n\
        initial m1 { displacement = -0.007865259562683295 m }\n\
        initial m2 { displacement = 0.003503224245742377 m }\n\
        analysis transient { until = 3.647437002495573 s }\n";
    let out = vib::driver::run_source("model.vib", src, None, &vib::driver::Options::default());
    assert_eq!(vib::cli::code(&out, false, false), 3, "untrusted");
    assert!(get(&out, 0, "self_check", &[]) > 1e-3);
    // A smooth run checks to near its tolerance.
    let out = run(
        "mass m = 1 kg\nspring s = 1 N/m between ground and m { cubic = 1 N/m^3 }\n\
         damper d = 0.1 N*s/m between ground and m\n\
         force F = harmonic(amplitude = 0.5 N, frequency = 1.2 rad/s) on m\n\
         analysis transient { until = 100 s }\n",
    );
    assert!(get(&out, 0, "self_check", &[]) < 1e-7);
}

#[test]
fn nonlinear_newmark_converges_at_second_order_to_the_adaptive_run() {
    // A damped, forced cubic oscillator: Newmark with Newton at each step against the
    // adaptive DP5(4) run (its own self-check at 1e-11 makes it the reference here); the
    // error at a fixed time falls by 4 when the step is halved.
    let model = "mass m = 2 kg\nspring s = 800 N/m between ground and m { cubic = 2e5 N/m^3 }\n\
                 damper d between ground and m { law = 3 N*s/m * rate + 0.5 N*s^3/m^3 * rate^3 }\n\
                 force F = harmonic(amplitude = 40 N, frequency = 15 rad/s) on m\n\
                 initial m { displacement = 5 cm }\n";
    let at = "times = [1.3 s]";
    let reference = run(&format!(
        "{model}analysis transient {{ until = 1.3 s, {at} }}\n"
    ));
    let x_ref = get(&reference, 0, "displacement", &["1", "m"]);
    let err = |h: f64| {
        let out = run(&format!(
            "{model}analysis transient {{ until = 1.3 s, {at}, method = newmark, step = {h} s, check = false }}\n"
        ));
        (get(&out, 0, "displacement", &["1", "m"]) - x_ref).abs()
    };
    let (e1, e2) = (err(2e-3), err(1e-3));
    let ratio = e1 / e2;
    assert!(
        (3.5..4.5).contains(&ratio),
        "order 2: {e1:e} / {e2:e} = {ratio}"
    );
    // Within 1 % of the initial amplitude (5 cm) at h = 1 ms: (w h)^2 / 12 phase error a radian.
    assert!(e2 < 5e-4, "{e2}");
}
