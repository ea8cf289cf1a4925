//! The sparse routes of `static`, `harmonic` (one frequency) and `transient { method =
//! newmark }` (`analysis::sparse_routes`, `analysis/transient/sparse_newmark.rs`): forced
//! with `solver = sparse` on random chains and trees of a few hundred coordinates, every
//! reported number against the dense route's to 1e-9 of the largest of its quantity; above
//! the dense limit against closed forms; and the refusals' diagnostics.

use crate::common::{chain, get, run, Lcg};
use vib::analysis::Node;
use vib::driver::{run_source, Options, Outcome};

/// A random tree of n masses hung from ground at m1: each m_i (i > 1) joined by a spring
/// (and, one time in three, a damper) to a parent among the `reach` before it (reach 1 is
/// a chain; a large reach makes the band wide, so the dense route solves densely).
fn tree(n: usize, reach: usize, seed: u64) -> String {
    let mut r = Lcg(seed);
    let mut s = String::new();
    for i in 1..=n {
        let parent = if i == 1 {
            "ground".to_string()
        } else {
            let lo = i.saturating_sub(reach).max(1);
            let p = lo + ((i - lo) as f64 * r.next()) as usize;
            format!("m{}", p.min(i - 1))
        };
        s += &format!(
            "mass m{i} = {:.6} kg\nspring k{i} = {:.6} N/m between {parent} and m{i}\n",
            r.uniform(0.5, 2.0),
            r.uniform(500.0, 1500.0)
        );
        if r.next() < 1.0 / 3.0 {
            s += &format!(
                "damper c{i} = {:.6} N*s/m between {parent} and m{i}\n",
                r.uniform(0.1, 5.0)
            );
        }
    }
    s
}

/// Every number of every run of `a` against `b`'s, relative to the largest magnitude of
/// its quantity; texts equal.
fn agree(a: &Outcome, b: &Outcome, tol: f64) {
    fn flat(node: &Node, out: &mut Vec<Result<f64, String>>) {
        match node {
            Node::Value { value, .. } => out.push(Ok(*value)),
            Node::Text(t) => out.push(Err(t.clone())),
            Node::List { items, .. } => items.iter().for_each(|i| flat(i, out)),
            Node::Matrix { values, .. } | Node::Solutions { values, .. } => {
                out.extend(values.iter().map(|v| Ok(*v)))
            }
            Node::Curve(c) => out.extend(c.y.iter().map(|v| Ok(*v))),
        }
    }
    assert_eq!(a.runs.len(), b.runs.len());
    for (ra, rb) in a.runs.iter().zip(&b.runs) {
        assert_eq!(ra.quantities.names(), rb.quantities.names(), "{}", ra.title);
        assert_eq!(ra.untrusted, rb.untrusted, "{}", ra.title);
        for name in ra.quantities.names() {
            let (mut xa, mut xb) = (Vec::new(), Vec::new());
            flat(ra.quantities.get(name).unwrap(), &mut xa);
            flat(rb.quantities.get(name).unwrap(), &mut xb);
            assert_eq!(xa.len(), xb.len(), "{name}");
            let scale = xa
                .iter()
                .chain(&xb)
                .filter_map(|v| v.as_ref().ok())
                .fold(0.0f64, |m, v| m.max(v.abs()));
            for (i, (p, q)) in xa.iter().zip(&xb).enumerate() {
                match (p, q) {
                    (Ok(p), Ok(q)) => assert!(
                        (p - q).abs() <= tol * scale,
                        "{} {name}[{i}]: {p} vs {q} (scale {scale})",
                        ra.title
                    ),
                    (p, q) => assert_eq!(p, q, "{} {name}[{i}]", ra.title),
                }
            }
        }
    }
}

fn sparse(src: &str) -> String {
    src.replace("analysis static\n", "analysis static { solver = sparse }\n")
        .replace(
            "analysis harmonic { frequency",
            "analysis harmonic { solver = sparse, frequency",
        )
        .replace("method = newmark", "method = newmark, solver = sparse")
}

fn codes(out: &Outcome) -> Vec<String> {
    out.items
        .iter()
        .filter(|i| !i.warning)
        .map(|i| i.code.clone())
        .collect()
}

fn message(out: &Outcome) -> String {
    out.items
        .iter()
        .filter(|i| !i.warning)
        .map(|i| {
            let help = i.report.help().map(|h| h.to_string()).unwrap_or_default();
            format!("{} ({help})", i.report)
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn static_sparse_agrees_with_dense_on_random_trees() {
    for (seed, reach) in [(1, 1), (2, 4), (3, 300)] {
        let n = 300;
        let src = tree(n, reach, seed)
            + "force F = 3 N on m300\nforce G = step(amplitude = -2 N, start = 1 s) on m150\n\
               gravity along m7, m8\nanalysis static\n";
        agree(&run(&src), &run(&sparse(&src)), 1e-9);
    }
}

#[test]
fn harmonic_sparse_agrees_with_dense_on_random_trees() {
    for (seed, reach) in [(4, 1), (5, 3), (6, 250)] {
        let n = 250;
        let src = tree(n, reach, seed)
            + "spring kl = 800 N/m between m3 and m9 { loss = 0.05 }\n\
               damping { alpha = 0.05 1/s, beta = 2e-4 s }\n\
               force F = harmonic(amplitude = 1 N, frequency = 3 rad/s) on m250\n\
               force G = harmonic(amplitude = 2 N, frequency = 3 rad/s, phase = 30 deg) on m40\n\
               analysis harmonic { frequency = 3 rad/s, times = [0.1 s] }\n\
               analysis harmonic { frequency = 31 rad/s }\n";
        agree(&run(&src), &run(&sparse(&src)), 1e-9);
    }
}

#[test]
fn newmark_sparse_agrees_with_dense_on_random_trees() {
    for (seed, reach) in [(7, 1), (8, 3), (9, 200)] {
        let n = 200;
        let src = tree(n, reach, seed)
            + "force F = harmonic(amplitude = 1 N, frequency = 3 rad/s) on m200\n\
               force G = step(amplitude = 2 N, start = 0.05 s) on m100\n\
               force J = impulse(magnitude = 0.01 N*s, at = 0.1 s) on m50\n\
               initial m3 { displacement = 1 mm, velocity = 2 mm/s }\n\
               analysis transient { until = 0.3 s, step = 1 ms, method = newmark, times = [0.1 s, 0.25 s] }\n\
               analysis transient { until = 0.2 s, method = newmark, check = false }\n";
        agree(&run(&src), &run(&sparse(&src)), 1e-9);
    }
}

/// One coordinate: the one-DOF figures (magnification, transmissibility, the free
/// response's closed form) come from the sparse system's scalars too.
#[test]
fn one_dof_figures_on_the_sparse_route() {
    let src = "mass m = 2 kg\nspring k = 800 N/m between ground and m\n\
               damper c = 4 N*s/m between ground and m\n\
               force F = harmonic(amplitude = 1 N, frequency = 15 rad/s) on m\n\
               analysis harmonic { frequency = 15 rad/s }\n";
    agree(&run(src), &run(&sparse(src)), 1e-12);
    let src = "mass m = 2 kg\nspring k = 800 N/m between ground and m\n\
               damper c = 4 N*s/m between ground and m\ninitial m { displacement = 1 cm }\n\
               analysis transient { until = 1 s, step = 1 ms, method = newmark }\n";
    agree(&run(src), &run(&sparse(src)), 1e-9);
}

/// A uniform fixed-free chain above the dense limit, tip load F: x_i = F i / k.
#[test]
fn static_tip_load_above_the_dense_limit() {
    let (n, k, f) = (7000, 1000.0, 5.0);
    let base = chain(n, |_| 1.0, |_| k) + &format!("force F = {f} N on m{n}\n");
    for analysis in ["analysis static\n", "analysis static { solver = sparse }\n"] {
        let out = run(&(base.clone() + analysis));
        for i in [1, 10, 3333, n] {
            let x = get(&out, 0, "displacement", &[&format!("m{i}")]);
            let exact = f * i as f64 / k;
            assert!(
                (x - exact).abs() <= 1e-9 * exact,
                "{analysis} m{i}: {x} vs {exact}"
            );
        }
        assert!(out.runs[0].untrusted.is_empty());
    }
}

/// A wide-band model above the dense limit (every mass also tied to m1): the banded route
/// declines, the sparse one answers; against the closed form of its tip-loaded chain part.
#[test]
fn static_wide_band_above_the_dense_limit() {
    let n = 6500;
    // m1 held by a spring; m_i hangs from m_1 only (a star): x_1 = F / k1, x_i = x_1 + F_i / k_i.
    let mut src = String::from("mass m1 = 1 kg\nspring k1 = 2000 N/m between ground and m1\n");
    for i in 2..=n {
        src += &format!("mass m{i} = 1 kg\nspring k{i} = 1000 N/m between m1 and m{i}\n");
    }
    src += &format!("force F = 4 N on m{n}\nanalysis static\n");
    let out = run(&src);
    let x1 = get(&out, 0, "displacement", &["m1"]);
    let xn = get(&out, 0, "displacement", &[&format!("m{n}")]);
    assert!((x1 - 4.0 / 2000.0).abs() < 1e-12, "{x1}");
    assert!((xn - (4.0 / 2000.0 + 4.0 / 1000.0)).abs() < 1e-12, "{xn}");
}

/// Above the dense limit, harmonic at one frequency: a uniform fixed-free chain with a tip
/// force, x_i = A sin(i theta), 2 - 2 cos theta = w^2 m / k, and the tip equation
/// A (k (sin n theta - sin (n - 1) theta) - w^2 m sin n theta) = F.
#[test]
fn harmonic_chain_above_the_dense_limit_matches_the_closed_form() {
    let (n, m, k, f, w) = (7000usize, 1.0, 1000.0, 1.0, 3.0);
    let src = chain(n, |_| m, |_| k)
        + &format!(
            "force F = harmonic(amplitude = {f} N, frequency = {w} rad/s) on m{n}\n\
             analysis harmonic {{ frequency = {w} rad/s }}\n"
        );
    let out = run(&src);
    let theta = (1.0 - w * w * m / (2.0 * k)).acos();
    let nf = n as f64;
    let amp = f
        / (k * ((nf * theta).sin() - ((nf - 1.0) * theta).sin()) - w * w * m * (nf * theta).sin());
    let largest = (1..=n)
        .map(|i| (amp * (i as f64 * theta).sin()).abs())
        .fold(0.0, f64::max);
    for i in [1, 2, 100, 4321, n - 1, n] {
        let exact = amp * (i as f64 * theta).sin();
        let x = get(&out, 0, "in_phase", &[&format!("m{i}")]);
        assert!(
            (x - exact).abs() <= 1e-8 * largest,
            "m{i}: {x} vs {exact} (largest {largest})"
        );
    }
    assert!(
        out.runs[0].untrusted.is_empty(),
        "{:?}",
        out.runs[0].untrusted
    );
}

/// Above the dense limit: a 3-mass system beside a separate 6,998-mass chain at rest. The
/// sparse routes must give the 3 masses what the dense route gives the 3-mass model alone,
/// and leave the chain at rest: harmonic and Newmark in one file (no dense system built).
#[test]
fn large_model_sparse_routes_agree_with_the_dense_small_part() {
    let small = "mass a1 = 1 kg\nmass a2 = 2 kg\nmass a3 = 1.5 kg\n\
                 spring ka1 = 1000 N/m between ground and a1\n\
                 spring ka2 = 2000 N/m between a1 and a2\n\
                 spring ka3 = 1500 N/m between a2 and a3\n\
                 damper ca1 = 5 N*s/m between ground and a1\n\
                 force F = harmonic(amplitude = 10 N, frequency = 7 rad/s) on a3\n\
                 force G = step(amplitude = 1 N, start = 0.2 s) on a2\n\
                 initial a1 { displacement = 1 mm }\n";
    let analyses = "analysis harmonic { frequency = 7 rad/s }\n\
                    analysis transient { until = 0.5 s, step = 1 ms, method = newmark, times = [0.25 s, 0.5 s] }\n";
    let dense = run(&(small.to_string() + analyses));
    let rest = 6998;
    let big = small.to_string() + &chain(rest, |_| 1.0, |_| 1000.0) + analyses;
    let out = run(&big);
    assert!(out.runs.iter().all(|r| r.untrusted.is_empty()));
    for name in ["a1", "a2", "a3"] {
        for q in ["amplitude", "in_phase", "quadrature"] {
            let (x, y) = (get(&dense, 0, q, &[name]), get(&out, 0, q, &[name]));
            assert!(
                (x - y).abs() <= 1e-12 * x.abs().max(1e-300),
                "{q} {name}: {x} vs {y}"
            );
        }
        let (x, y) = (
            get(&dense, 1, "peak", &[name]),
            get(&out, 1, "peak", &[name]),
        );
        assert!((x - y).abs() <= 1e-9 * x.abs(), "peak {name}: {x} vs {y}");
        for t in ["1", "2"] {
            // The 1-based sample number (0.25 s, 0.5 s).
            for q in ["displacement", "velocity"] {
                let (x, y) = (get(&dense, 1, q, &[t, name]), get(&out, 1, q, &[t, name]));
                assert!(
                    (x - y).abs() <= 1e-9 * x.abs(),
                    "{q} {t} {name}: {x} vs {y}"
                );
            }
        }
    }
    assert_eq!(get(&out, 1, "peak", &[&format!("m{rest}")]), 0.0);
    assert_eq!(get(&out, 0, "amplitude", &["m5"]), 0.0);
    // The self-check's velocity scale reads the kept history, whose decimation depends on
    // the model's size: comparable, not equal.
    let (x, y) = (
        get(&dense, 1, "self_check", &[]),
        get(&out, 1, "self_check", &[]),
    );
    assert!(
        (x - y).abs() <= 1e-2 * x.abs() && y < 1e-3,
        "self-check {x} vs {y}"
    );
}

/// Above the dense limit, undamped and unforced: Newmark's average acceleration keeps the
/// energy of a linear system exactly (to round-off), so the drift is tiny.
#[test]
fn newmark_energy_is_kept_above_the_dense_limit() {
    let n = 6100;
    let src = chain(n, |_| 1.0, |i| 1000.0 + i as f64)
        + "initial m1 { displacement = 1 cm }\ninitial m6100 { velocity = 1 m/s }\n\
           analysis transient { until = 0.2 s, step = 1 ms, method = newmark, check = false }\n";
    let out = run(&src);
    let Some(r) = out.runs[0].result::<vib::analysis::time::transient::TransientResult>() else {
        panic!("not a transient run")
    };
    let drift = r.energy_drift.expect("an energy drift");
    assert!(drift.abs() < 1e-10, "{drift}");
}

fn refused(src: &str, code: &str, words: &[&str]) {
    let out = run_source("t.vib", src, None, &Options::default());
    assert_eq!(codes(&out), vec![code.to_string()], "{}", message(&out));
    let text = message(&out);
    for w in words {
        assert!(text.contains(w), "`{w}` not in {text}");
    }
}

#[test]
fn refusals_name_the_route_that_would_work() {
    let big = chain(6001, |_| 1.0, |_| 1000.0) + "force F = 1 N on m6001\n";
    // The exact method above the dense limit.
    refused(
        &(big.clone() + "analysis transient { until = 1 s, step = 1 ms }\n"),
        "vib::transient::sparse",
        &["method = newmark", "at most 6000"],
    );
    let small = chain(20, |_| 1.0, |_| 1000.0) + "force F = 1 N on m20\n";
    // Friction.
    refused(
        &(small.clone()
            + "friction fr { force = 0.1 N } between ground and m3\n\
               analysis transient { until = 1 s, step = 1 ms, method = newmark, solver = sparse }\n"),
        "vib::transient::sparse",
        &["friction", "leave out `solver = sparse`"],
    );
    // A massless coordinate.
    refused(
        &(small.clone()
            + "node x1\nspring kx = 500 N/m between m20 and x1\nspring ky = 500 N/m between x1 and ground\n\
               analysis transient { until = 1 s, step = 1 ms, method = newmark, solver = sparse }\n"),
        "vib::transient::sparse",
        &["`x1` carries no inertia"],
    );
    // Modal damping in harmonic and transient.
    refused(
        &(small.clone()
            + "damping { zeta = 0.02 }\nforce H = harmonic(amplitude = 1 N, frequency = 2 rad/s) on m1\n\
               analysis harmonic { frequency = 2 rad/s, solver = sparse }\n"),
        "vib::harmonic::sparse",
        &["modal damping", "Rayleigh"],
    );
    // Several frequencies superposed.
    refused(
        &(big.clone()
            + "force H = harmonic(amplitude = 1 N, frequency = 2 rad/s) on m1\n\
               force P = harmonic(amplitude = 1 N, frequency = 5 rad/s) on m2\n\
               analysis harmonic\n"),
        "vib::harmonic::sparse",
        &["several frequencies", "frequency = ..."],
    );
    // Harmonic friction.
    refused(
        &(small
            + "friction fr { force = 0.1 N } between ground and m3\n\
               force H = harmonic(amplitude = 1 N, frequency = 2 rad/s) on m1\n\
               analysis harmonic { frequency = 2 rad/s, solver = sparse }\n"),
        "vib::harmonic::sparse",
        &["Coulomb friction"],
    );
}

/// A free chain (nothing to ground): the sparse static route names the rigid-body motion
/// as the dense route does, its long list cut short.
#[test]
fn singular_stiffness_is_named_on_the_sparse_route() {
    let mut src = String::from("mass m1 = 1 kg\n");
    for i in 2..=7000 {
        src += &format!(
            "mass m{i} = 1 kg\nspring k{i} = 1000 N/m between m{} and m{i}\n",
            i - 1
        );
    }
    src += "force F = 1 N on m7000\nanalysis static\n";
    let out = run_source("t.vib", &src, None, &Options::default());
    assert_eq!(codes(&out), vec!["vib::analysis::singular_stiffness"]);
    let text = message(&out);
    assert!(
        text.contains("m1 = 1") && text.contains("and 6988 more"),
        "{text}"
    );
    // A small one, forced, against the dense route's wording.
    let src = "mass a = 1 kg\nmass b = 2 kg\nspring k = 100 N/m between a and b\n\
               force F = 1 N on b\nanalysis static { solver = sparse }\n";
    let out = run_source("t.vib", src, None, &Options::default());
    assert_eq!(codes(&out), vec!["vib::analysis::singular_stiffness"]);
    let text = message(&out);
    assert!(
        text.contains("nothing holds the motion a = 1") && text.contains("b = 1"),
        "{text}"
    );
}
