//! The sparse route of `analysis modes { count }`: shift-invert Lanczos on the sparse
//! LDL^T of K - sigma M, checked by a Sturm count, against the closed form of a uniform
//! chain and against the dense route on a varied one.

use crate::common::{chain, get, run, Lcg};
use vib::driver::{run_source, Options};

fn frequencies(out: &vib::driver::Outcome, run: usize, count: usize) -> Vec<f64> {
    (1..=count)
        .map(|j| get(out, run, "frequency", &[&j.to_string()]))
        .collect()
}

/// Uniform fixed-free chain: w_j = 2 sqrt(k/m) sin((2j - 1) pi / (2 (2n + 1))).
#[test]
fn uniform_chain_above_the_dense_limit_matches_the_closed_form() {
    let n = 7000; // above DENSE_LIMIT = 6000, so only the sparse route can answer
    let (m, k) = (1.0, 1000.0);
    let src = chain(n, |_| m, |_| k) + "analysis modes { count = 10 }\n";
    let out = run(&src);
    let w = frequencies(&out, 0, 10);
    for (j, w) in w.iter().enumerate() {
        let j = (j + 1) as f64;
        let exact = 2.0
            * (k / m).sqrt()
            * ((2.0 * j - 1.0) * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64)).sin();
        assert!(
            ((w - exact) / exact).abs() < 1e-9,
            "mode {j}: {w} vs {exact}"
        );
    }
    assert!(
        out.runs[0].untrusted.is_empty(),
        "{:?}",
        out.runs[0].untrusted
    );
    for j in 1..=10 {
        assert!(get(&out, 0, "residual", &[&j.to_string()]) < 1e-12);
    }
}

/// A varied chain forced onto the sparse route agrees with the dense route.
#[test]
fn varied_chain_sparse_agrees_with_dense() {
    let n = 1500;
    let mut rng = Lcg(0x5eed);
    let ms: Vec<f64> = (0..n).map(|_| 0.9 + 0.2 * rng.next()).collect();
    let ks: Vec<f64> = (0..n).map(|_| 900.0 + 200.0 * rng.next()).collect();
    let base = chain(n, |i| ms[i - 1], |i| ks[i - 1]);
    let src = base.clone()
        + "analysis modes { count = 10, method = lanczos }\nanalysis modes { count = 10 }\n";
    let out = run(&src);
    let sparse = frequencies(&out, 0, 10);
    let dense = frequencies(&out, 1, 10);
    for (s, d) in sparse.iter().zip(&dense) {
        assert!(((s - d) / d).abs() < 1e-9, "{s} vs {d}");
    }
    // Shapes agree too (the sign rule makes them comparable).
    for j in 1..=10 {
        for c in ["m1", "m700", "m1500"] {
            let a = get(&out, 0, "shape", &[&j.to_string(), c]);
            let b = get(&out, 1, "shape", &[&j.to_string(), c]);
            assert!(
                (a - b).abs() < 1e-7 * (1.0 + b.abs()),
                "mode {j} {c}: {a} vs {b}"
            );
        }
    }
    let text = vib::report::text::render(&out);
    assert!(text.contains("by shift-invert Lanczos"), "{text}");
    assert!(text.contains("Sturm count 10 below"), "{text}");
}

/// A free-free chain has a rigid-body mode: the sparse route refuses it, saying why.
#[test]
fn free_chain_is_refused_with_a_reason() {
    let n = 7000;
    let mut src = String::new();
    for i in 1..=n {
        src += &format!("mass m{i} = 1 kg\n");
        if i > 1 {
            src += &format!("spring k{i} = 1000 N/m between m{} and m{i}\n", i - 1);
        }
    }
    src += "analysis modes { count = 5 }\n";
    let out = run_source("t.vib", &src, None, &Options::default());
    let codes: Vec<String> = out
        .items
        .iter()
        .filter(|i| !i.warning)
        .map(|i| i.code.clone())
        .collect();
    assert!(codes.iter().any(|c| c == "vib::modes::sparse"), "{codes:?}");
    let msg: Vec<String> = out.items.iter().map(|i| format!("{}", i.report)).collect();
    assert!(msg.iter().any(|m| m.contains("rigid-body")), "{msg:?}");
}

/// A repeated eigenvalue: one start vector finds one copy, and the Sturm count (3 below
/// just above 1000 rad^2/s^2, where 2 modes were returned) marks the run untrusted.
#[test]
fn sturm_count_catches_a_missed_repeated_mode() {
    let src = "mass m1 = 1 kg\nspring k1 = 1000 N/m between ground and m1\n\
               mass m2 = 1 kg\nspring k2 = 1000 N/m between ground and m2\n\
               mass m3 = 2 kg\nspring k3 = 1000 N/m between ground and m3\n\
               analysis modes { count = 2, method = lanczos }\n";
    let out = run(src);
    let u = &out.runs[0].untrusted;
    assert!(u.iter().any(|s| s.contains("Sturm count finds 3")), "{u:?}");
}

/// `method = lanczos` with a `count` that is not a whole number is an error.
#[test]
fn lanczos_refuses_a_wrong_count() {
    let src = "mass m1 = 1 kg\nspring k1 = 1000 N/m between ground and m1\n\
               analysis modes { count = 2.5, method = lanczos }\n";
    let out = run_source("t.vib", src, None, &Options::default());
    assert!(out.items.iter().any(|i| i.code == "vib::analysis::option"));
}
