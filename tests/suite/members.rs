//! Continuous members (issue 11): strings, rods, shafts and beams solved exactly (dynamic
//! stiffness with the Wittrick-Williams count) and by finite elements, checked against
//! closed forms computed here and against each other.
//!
//! **References.** Each closed form is the root of a frequency equation solved in this file
//! by bisection on a sign change (no code shared with vib): the classical roots (cantilever
//! beta L = 1.87510, 4.69409, 7.85476; fixed-free rod (2n - 1) pi/2; pinned beam n pi), the
//! end mass (beta tan beta = mu L / M), the end spring (tan beta = -EA beta / (k L)), the
//! cantilever with a tip mass (1 + cos b cosh b + r b (cos b sinh b - sin b cosh b) = 0) and
//! the stepped rod (A1 cos(k L1) cos(k L2) = A2 sin(k L1) sin(k L2)).
//!
//! **Tolerances.** Exact: 1e-6 relative (the roots are bracketed to working precision, so
//! anything above that is a wrong formula). FE against exact on random members: 1e-4 for
//! Hermite beam elements and 3e-3 for 2-node elements at 80 elements a member (their
//! errors are O(h^4) and O(h^2): for the fourth mode of a rod, (k h)^2 / 24 is about 1e-3).

use crate::common::{get, run};

fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let mut fa = f(a);
    assert!(fa * f(b) <= 0.0, "no sign change in [{a}, {b}]");
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fa * fm <= 0.0 {
            b = m;
        } else {
            a = m;
            fa = fm;
        }
    }
    0.5 * (a + b)
}

/// The first `n` roots of `f` above `from`, found by scanning in steps of `step`.
fn roots(f: impl Fn(f64) -> f64, from: f64, step: f64, n: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let mut a = from;
    while out.len() < n {
        let b = a + step;
        if f(a) * f(b) <= 0.0 {
            out.push(bisect(&f, a, b));
        }
        a = b;
        assert!(a < 1e3, "too few roots");
    }
    out
}

fn close(got: f64, want: f64, tol: f64, what: &str) {
    let err = ((got - want) / want).abs();
    assert!(
        err <= tol,
        "{what}: got {got}, want {want} (error {err:e} > {tol:e})"
    );
}

fn frequencies(out: &vib::driver::Outcome, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| get(out, 0, "frequency", &[&i.to_string()]))
        .collect()
}

#[test]
fn cantilever_beam_reproduces_the_classical_roots() {
    let (ei, mu, l): (f64, f64, f64) = (833.3, 3.9, 1.3);
    let out = run(&format!(
        "beam B {{ EI = {ei} N*m^2, mass_per_length = {mu} kg/m, length = {l} m, ends = [fixed, free] }}\nanalysis modes {{ method = exact, count = 3 }}\n"
    ));
    for (i, bl) in [1.875_104_07, 4.694_091_13, 7.854_757_44]
        .iter()
        .enumerate()
    {
        let beta = get(&out, 0, "beta", &[&(i + 1).to_string()]);
        close(beta, *bl, 1e-6, "cantilever beta L");
        let w = get(&out, 0, "frequency", &[&(i + 1).to_string()]);
        close(
            w,
            bl * bl / (l * l) * (ei / mu).sqrt(),
            1e-6,
            "cantilever w",
        );
    }
}

#[test]
fn rods_shafts_strings_and_pinned_beams_reproduce_their_roots() {
    use std::f64::consts::PI;
    // Fixed-free rod: beta = (2n - 1) pi / 2.
    let out = run("rod R { E = 200 GPa, density = 7800 kg/m^3, A = 3e-6 m^2, length = 2 m, ends = [fixed, free] }\nanalysis modes { count = 4 }\n");
    for n in 1..=4 {
        let b = get(&out, 0, "beta", &[&n.to_string()]);
        close(b, (2 * n - 1) as f64 * PI / 2.0, 1e-6, "fixed-free rod");
    }
    // Fixed-fixed shaft: n pi; w = n pi / L sqrt(GJ / (rho J)).
    let out = run("shaft S { GJ = 2000 N*m^2/rad, inertia_per_length = 0.01 kg*m^2/m, length = 0.8 m, ends = [fixed, fixed] }\nanalysis modes { count = 3 }\n");
    for n in 1..=3 {
        let w = get(&out, 0, "frequency", &[&n.to_string()]);
        close(
            w,
            n as f64 * PI / 0.8 * (2000.0f64 / 0.01).sqrt(),
            1e-6,
            "fixed-fixed shaft",
        );
    }
    // Fixed-fixed string: w = n pi / L sqrt(T / mu).
    let out = run("string S { tension = 500 N, mass_per_length = 0.02 kg/m, length = 0.65 m, ends = [fixed, fixed] }\nanalysis modes { count = 3 }\n");
    for n in 1..=3 {
        let w = get(&out, 0, "frequency", &[&n.to_string()]);
        close(
            w,
            n as f64 * PI / 0.65 * (500.0f64 / 0.02).sqrt(),
            1e-6,
            "string",
        );
    }
    // Pinned-pinned beam: beta L = n pi.
    let out = run("beam B { E = 70 GPa, density = 2700 kg/m^3, section = circle(d = 3 cm), length = 1.5 m, ends = [pinned, pinned] }\nanalysis modes { count = 4 }\n");
    for n in 1..=4 {
        let b = get(&out, 0, "beta", &[&n.to_string()]);
        close(b, n as f64 * PI, 1e-6, "pinned-pinned beam");
    }
}

#[test]
fn end_masses_springs_and_disks_match_their_frequency_equations() {
    // Rod with an end mass M: beta tan beta = mu L / M.
    let (mu_l, m) = (7800.0 * 3e-6 * 2.0, 0.03);
    let want = roots(|b: f64| b * b.sin() - mu_l / m * b.cos(), 0.01, 0.01, 3);
    let out = run("rod R { E = 200 GPa, density = 7800 kg/m^3, A = 3e-6 m^2, length = 2 m, ends = [fixed, free] }\nmass tip = 0.03 kg at R.end\nanalysis modes { count = 3 }\n");
    for (i, b) in want.iter().enumerate() {
        close(
            get(&out, 0, "beta", &[&(i + 1).to_string()]),
            *b,
            1e-6,
            "rod end mass",
        );
    }
    // Rod with an end spring k: tan beta = -EA beta / (k L) (SP 7.10: EA / (k L) = 1.5).
    let ratio = 200e9 * 3e-6 / (2e5 * 2.0);
    let want = roots(|b: f64| b.sin() + ratio * b * b.cos(), 0.01, 0.01, 3);
    let out = run("rod R { E = 200 GPa, density = 7800 kg/m^3, A = 3e-6 m^2, length = 2 m, ends = [fixed, free] }\nspring k = 2e5 N/m between R.end and ground\nanalysis modes { count = 3 }\n");
    for (i, b) in want.iter().enumerate() {
        close(
            get(&out, 0, "beta", &[&(i + 1).to_string()]),
            *b,
            1e-6,
            "rod end spring",
        );
    }
    // Shaft with an end disk J_d: beta tan beta = rho J L / J_d.
    let (rj_l, jd) = (0.01 * 0.8, 0.004);
    let want = roots(|b: f64| b * b.sin() - rj_l / jd * b.cos(), 0.01, 0.01, 3);
    let out = run("shaft S { GJ = 2000 N*m^2/rad, inertia_per_length = 0.01 kg*m^2/m, length = 0.8 m, ends = [fixed, free] }\ndisk D = 0.004 kg*m^2 at S.end\nanalysis modes { count = 3 }\n");
    for (i, b) in want.iter().enumerate() {
        close(
            get(&out, 0, "beta", &[&(i + 1).to_string()]),
            *b,
            1e-6,
            "shaft end disk",
        );
    }
    // Cantilever with a tip mass, r = M / (mu L).
    let r = 10.0 / (7800.0 * 2.6e-3 * 1.0);
    let want = roots(
        |b: f64| 1.0 + b.cos() * b.cosh() + r * b * (b.cos() * b.sinh() - b.sin() * b.cosh()),
        0.01,
        0.01,
        3,
    );
    let out = run("beam B { E = 200e9 N/m^2, density = 7800 kg/m^3, A = 2.6e-3 m^2, I = 4.7e-6 m^4, length = 1 m, ends = [fixed, free] }\nmass machine = 10 kg at B.end\nanalysis modes { count = 3 }\n");
    for (i, b) in want.iter().enumerate() {
        close(
            get(&out, 0, "beta", &[&(i + 1).to_string()]),
            *b,
            1e-6,
            "cantilever tip mass",
        );
    }
}

#[test]
fn a_stepped_rod_joined_by_a_pin_matches_its_frequency_equation() {
    // Fixed at 0, free at L1 + L2, one material: A1 cos(k L1) cos(k L2) = A2 sin(k L1) sin(k L2).
    let (a1, a2, l1, l2) = (4e-4, 1e-4, 0.7, 0.5);
    let want = roots(
        |k: f64| a1 * (k * l1).cos() * (k * l2).cos() - a2 * (k * l1).sin() * (k * l2).sin(),
        0.001,
        0.001,
        3,
    );
    let c = (200e9f64 / 7800.0).sqrt();
    let src = format!(
        "rod R1 {{ E = 200 GPa, density = 7800 kg/m^3, A = {a1} m^2, length = {l1} m, ends = [fixed, free] }}\n\
         rod R2 {{ E = 200 GPa, density = 7800 kg/m^3, A = {a2} m^2, length = {l2} m }}\n\
         pin j between R1.end and R2.start\n\
         analysis modes {{ count = 3 }}\n"
    );
    let out = run(&src);
    for (i, k) in want.iter().enumerate() {
        close(frequencies(&out, 3)[i], k * c, 1e-6, "stepped rod");
    }
}

#[test]
fn harmonic_response_of_a_rod_is_its_closed_form() {
    // Fixed-free rod, tip force F sin(w t): u(L) = F tan(k L) / (EA k), k = w / c.
    let (ea, c, l, f, w) = (200e9 * 3e-6, (200e9f64 / 7800.0).sqrt(), 2.0, 100.0, 3000.0);
    let k = w / c;
    let want = (f * (k * l).tan() / (ea * k)).abs();
    let out = run(&format!(
        "rod R {{ E = 200 GPa, density = 7800 kg/m^3, A = 3e-6 m^2, length = {l} m, ends = [fixed, free] }}\n\
         force F = harmonic(amplitude = {f} N, frequency = {w} rad/s) on R.end\nanalysis harmonic\n"
    ));
    close(
        get(&out, 0, "amplitude", &["R@2 m"]),
        want,
        1e-9,
        "rod tip amplitude",
    );
}

/// A small deterministic generator (xorshift64*), so a failing case can be rerun.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    fn pick<'a>(&mut self, from: &[&'a str]) -> &'a str {
        from[((self.next() * from.len() as f64) as usize).min(from.len() - 1)]
    }
}

/// A random beam (ends drawn from fixed, pinned, sliding at the start and fixed, pinned,
/// free at the end) or rod (fixed at the start, the end drawn from `rod_ends`), with one
/// carried mass and one spring to ground at random points along it.
fn random_member(rng: &mut Rng, beam: bool, rod_ends: &[&str]) -> String {
    let l = (rng.range(0.5, 3.0) * 100.0).round() / 100.0;
    let ends = if beam {
        let a = rng.pick(&["fixed", "pinned", "sliding"]);
        let b = rng.pick(&["fixed", "pinned", "free"]);
        format!("[{a}, {b}]")
    } else {
        format!("[fixed, {}]", rng.pick(rod_ends))
    };
    let mut src = if beam {
        format!(
            "beam B {{ EI = {:.4e} N*m^2, mass_per_length = {:.4} kg/m, length = {l} m, ends = {ends} }}\n",
            rng.range(1e3, 1e6),
            rng.range(1.0, 50.0)
        )
    } else {
        format!(
            "rod B {{ EA = {:.4e} N, mass_per_length = {:.4} kg/m, length = {l} m, ends = {ends} }}\n",
            rng.range(1e6, 1e9),
            rng.range(1.0, 50.0)
        )
    };
    let at = |rng: &mut Rng| ((rng.range(0.1, 0.9) * l) * 100.0).round() / 100.0;
    src += &format!(
        "mass p = {:.3} kg at B@{} m\n",
        rng.range(0.5, 20.0),
        at(rng)
    );
    src += &format!(
        "spring s = {:.3e} N/m between ground and B@{} m\n",
        rng.range(1e3, 1e6),
        at(rng)
    );
    src
}

#[test]
fn exact_and_finite_elements_agree_on_random_members() {
    let mut rng = Rng(0x11_bea_u64 * 7919);
    let mut failures = Vec::new();
    for case in 0..24 {
        let beam = case % 2 == 0;
        let src = random_member(&mut rng, beam, &["fixed", "free"]);
        let exact = run(&format!(
            "{src}analysis modes {{ method = exact, count = 4 }}\n"
        ));
        let fem = run(&format!(
            "{src}analysis modes {{ method = fem, count = 4, elements = 80 }}\n"
        ));
        let tol = if beam { 1e-4 } else { 3e-3 };
        // FE frequencies bound the exact ones from above (consistent mass).
        fe_against_exact(&mut failures, case, &src, &exact, &fem, tol, 1e-9);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The first four FE frequencies within `tol` of the exact ones and not below them by
/// more than `below` (relative); each miss is pushed with the model.
fn fe_against_exact(
    failures: &mut Vec<String>,
    case: usize,
    src: &str,
    exact: &vib::driver::Outcome,
    fem: &vib::driver::Outcome,
    tol: f64,
    below: f64,
) {
    let (we, wf) = (frequencies(exact, 4), frequencies(fem, 4));
    for i in 0..4 {
        let err = ((wf[i] - we[i]) / we[i]).abs();
        if err > tol || wf[i] < we[i] * (1.0 - below) {
            failures.push(format!(
                "case {case}, mode {}: exact {} fem {} (error {err:e})\n{src}",
                i + 1,
                we[i],
                wf[i]
            ));
        }
    }
}

#[test]
fn member_ports_name_one_coordinate_however_they_are_written() {
    let model =
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 2 m, ends = [fixed, free] }\n\
                 let L = 2 m\n\
                 mass p = 1 kg at B@(L/2)\n\
                 analysis modes { count = 2 }\n";
    let out = run(model);
    let v = |c: &str| get(&out, 0, "shape", &["1", c]);
    let checks = format!(
        "expect modes.shape[1][B@(L/2)] = {} within 1e-9\n\
         expect modes.shape[1][B.end] = {} within 1e-9\n\
         expect modes.shape[1][B.slope.end] = {} within 1e-9\n\
         expect modes.shape[1][B.slope@(L/5)] = {} within 1e-9\n",
        v("B@1 m"),
        v("B@2 m"),
        v("B.slope@2 m"),
        v("B.slope@0.4 m")
    );
    let out = run(&format!("{model}{checks}"));
    assert_eq!(out.expects.len(), 4);
    assert!(out.expects.iter().all(|e| e.passed), "{:?}", out.expects);
}

// ------------------------------------------------------------------ diagnostics

fn diagnose(src: &str) -> (Vec<String>, String, i32) {
    let out = vib::driver::run_source("model.vib", src, None, &vib::driver::Options::default());
    let codes = out.items.iter().map(|i| i.code.clone()).collect();
    let text =
        vib::report::diagnostics::render_all(&out, &vib::report::diagnostics::Style::plain());
    (codes, text, vib::cli::code(&out, false, false))
}

#[test]
fn member_mistakes_are_diagnostics_that_point_at_the_text() {
    let cases = [
        (
            "beam_end_word_on_a_rod",
            "rod R { EA = 1e6 N, mass_per_length = 1 kg/m, length = 1 m, ends = [pinned, free] }\nanalysis modes\n",
            "vib::model::member",
        ),
        (
            "two_sources_of_one_rigidity",
            "beam B { EI = 1 N*m^2, E = 200 GPa, I = 1e-8 m^4, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\nanalysis modes\n",
            "vib::model::member",
        ),
        (
            "a_port_outside_the_member",
            "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\nmass m = 1 kg at B@1.2 m\nanalysis modes\n",
            "vib::model::outside_member",
        ),
        (
            "a_rectangle_on_a_shaft",
            "shaft S { G = 80 GPa, density = 7850 kg/m^3, section = rect(b = 1 cm, h = 2 cm), length = 1 m, ends = [fixed, free] }\nanalysis modes\n",
            "vib::model::member",
        ),
        (
            "ends_not_a_list",
            "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = fixed }\nanalysis modes\n",
            "vib::eval::argument",
        ),
        (
            "two_meshes_in_one_run",
            "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\nanalysis modes { elements = 4 }\nanalysis matrices { elements = 8 }\n",
            "vib::model::member",
        ),
    ];
    for (name, src, code) in cases {
        let (codes, text, exit) = diagnose(src);
        assert_eq!(codes, [code], "{name}: {text}");
        assert_eq!(exit, 1, "{name}");
        insta::assert_snapshot!(name, text);
    }
}

#[test]
fn the_sparse_exact_route_gives_the_dense_one() {
    // Exact results do not depend on the mesh: 10 pieces go through the dense D(w), 200
    // (400 coordinates) through its sparse factor and inverse iteration for the shapes.
    // Short pieces make D ill-conditioned (entries ~ EI/h^3 beside w^2 m): at 200 pieces
    // the roots move by ~1e-8 (the dense route at 150 pieces by ~2e-9), hence 1e-7.
    let model = "beam B { EI = 2.5e3 N*m^2, mass_per_length = 4 kg/m, length = 2 m, ends = [fixed, pinned] }\n\
                 mass p = 3 kg at B@1.5 m\n\
                 spring s = 4e4 N/m between ground and B@0.5 m\n";
    let dense = run(&format!(
        "{model}analysis modes {{ count = 4, elements = 10 }}\n"
    ));
    let sparse = run(&format!(
        "{model}analysis modes {{ count = 4, elements = 200 }}\n"
    ));
    for i in 1..=4 {
        let s = i.to_string();
        close(
            get(&sparse, 0, "frequency", &[&s]),
            get(&dense, 0, "frequency", &[&s]),
            1e-7,
            "frequency",
        );
        for c in ["B@1.5 m", "B@0.5 m", "B.slope@2 m", "B.slope@0.5 m"] {
            let (a, b) = (
                get(&sparse, 0, "shape", &[&s, c]),
                get(&dense, 0, "shape", &[&s, c]),
            );
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1e-3),
                "mode {i} at {c}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn a_pin_to_ground_is_an_intermediate_support() {
    // Two equal spans, pinned at both ends and in the middle: the first mode is one span's
    // pinned-pinned (beta l = pi), the second its pinned-clamped (beta l = 3.926602).
    let out = run("beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 2 m, ends = [pinned, pinned] }\n\
                   pin mid between ground and B@1 m\n\
                   analysis modes { count = 2 }\n");
    let w = frequencies(&out, 2);
    close(
        w[0],
        std::f64::consts::PI.powi(2),
        1e-6,
        "two spans, mode 1",
    );
    close(w[1], 3.926_602_312_f64.powi(2), 1e-6, "two spans, mode 2");
}

#[test]
fn free_members_have_their_rigid_body_modes_at_zero() {
    // Free-free beam: two rigid-body modes, then beta L = 4.730041, 7.853205; free-free
    // rod: one, then n pi. The count finds rigid roots only to ~sqrt(eps) of the scale;
    // they must come out as 0 and named rigid (the structure says how many there are).
    let out = run("beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m }\nanalysis modes { count = 4 }\n");
    let w = frequencies(&out, 4);
    assert_eq!((w[0], w[1]), (0.0, 0.0), "{w:?}");
    close(w[2], 4.730_040_745_f64.powi(2), 1e-6, "free-free beam 1");
    close(w[3], 7.853_204_624_f64.powi(2), 1e-6, "free-free beam 2");
    let out = run("rod R { EA = 1e6 N, mass_per_length = 2 kg/m, length = 1 m }\nanalysis modes { count = 2 }\n");
    let w = frequencies(&out, 2);
    assert_eq!(w[0], 0.0, "{w:?}");
    close(
        w[1],
        std::f64::consts::PI * (1e6f64 / 2.0).sqrt(),
        1e-6,
        "free-free rod",
    );
}

#[test]
fn rayleigh_on_a_member_is_the_static_deflection_quotient() {
    // Pinned-pinned beam, trial = deflection under its own (uniform) weight: the classical
    // quotient is sqrt(3024/31)/L^2 sqrt(EI/mu) = 9.87666, an upper bound on pi^2. vib takes
    // it on the finite-element system (the load M r is the consistent uniform load, so the
    // nodal deflections are exact; between nodes the trial is the Hermite interpolant,
    // within 2e-4 of the quartic's quotient at 10 elements). By default 5 modes are listed.
    let out = run("beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [pinned, pinned] }\n\
                   analysis modes { method = rayleigh }\n");
    let est = get(&out, 0, "estimate", &[]);
    close(est, (3024.0f64 / 31.0).sqrt(), 2e-4, "Rayleigh quotient");
    assert!(est > std::f64::consts::PI.powi(2), "{est}");
    assert!(out.runs[0].quantities.get("frequency").is_some());
    let w = frequencies(&out, 5);
    close(w[0], std::f64::consts::PI.powi(2), 1e-5, "FE mode 1");
}

/// The route line of the first analysis's report.
fn route(out: &vib::driver::Outcome) -> String {
    let text = vib::report::text::render(out);
    text.lines()
        .find(|l| l.contains("finite elements:"))
        .unwrap_or_default()
        .to_string()
}

/// A fine mesh (item 6 of issue 11): the assembled K of 5,000 Hermite elements is exact
/// only to about eps n^4 = 1e-2 of its lowest eigenvalue, so shift-invert on it drifts; the
/// LOBPCG route applies K in strain form and must give the closed form (the mesh's own
/// error is (h/L)^4, 1e-15) to 1e-10, every pair checked by a Sturm count.
#[test]
fn a_fine_beam_mesh_keeps_the_closed_form() {
    let out = run(
        "beam B { E = 210 GPa, density = 7850 kg/m^3, section = rect(b = 20 mm, h = 20 mm),\n\
                   length = 1 m, ends = [fixed, free] }\n\
                   analysis modes { method = fem, elements = 5000, count = 4 }\n",
    );
    let ei = 210e9 * 0.02f64.powi(4) / 12.0;
    let mu = 7850.0 * 0.02 * 0.02;
    let w = frequencies(&out, 4);
    for (i, b) in [
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
        10.995_540_734_875_467,
    ]
    .iter()
    .enumerate()
    {
        close(
            w[i],
            b * b * (ei / mu).sqrt(),
            1e-10,
            &format!("mode {}", i + 1),
        );
    }
    let r = route(&out);
    assert!(
        r.contains("LOBPCG") && r.contains("Sturm count 4 below"),
        "{r}"
    );
    assert!(
        out.runs[0].untrusted.is_empty(),
        "{:?}",
        out.runs[0].untrusted
    );
}

/// A fine mesh beside a heavy carried mass: the slope inertia of an element (rho A l^3 /
/// 105, 1e-16 kg m^2 at 20,000 elements) is 1e-19 of the 500 kg mass, which (1) a scale of
/// the whole M took for "carries no inertia", refusing the sparse route, and (2) gave the
/// Rayleigh-Ritz step columns whose quotients (1e20) swamped the lowest eigenvalue (600
/// rad^2/s^2) in (h, g): mode 2 drifted 0.3 % below its value and the block never
/// converged. Against the exact route, which has no mesh: the FE error at this mesh is
/// below 1e-12.
#[test]
fn a_fine_mesh_beside_a_heavy_mass_keeps_the_exact_frequencies() {
    for (ends, mass, elements) in [("fixed, free", 500.0, 20000), ("free, free", 50.0, 5000)] {
        let src = format!(
            "beam B {{ E = 210 GPa, density = 7850 kg/m^3, section = rect(b = 20 mm, h = 20 mm),\n\
                   length = 1 m, ends = [{ends}] }}\n\
             mass T = {mass} kg at B@0.3 m\n"
        );
        let exact = run(&format!(
            "{src}analysis modes {{ method = exact, count = 6 }}\n"
        ));
        let fem = run(&format!(
            "{src}analysis modes {{ method = fem, elements = {elements}, count = 6 }}\n"
        ));
        assert!(route(&fem).contains("LOBPCG"), "{}", route(&fem));
        let (want, got) = (frequencies(&exact, 6), frequencies(&fem, 6));
        for i in 0..6 {
            if want[i] == 0.0 {
                assert_eq!(got[i], 0.0, "{ends}, mode {}: {got:?}", i + 1);
            } else {
                close(got[i], want[i], 1e-10, &format!("{ends}, mode {}", i + 1));
            }
        }
    }
}

/// Random members with carried masses and springs, meshed finely enough for the sparse
/// route, against the exact route: Hermite elements at 1,200 a member are exact to
/// (h/L)^4 ~ 1e-12 on the first modes, 2-node elements to (k h)^2 / 24 ~ 1e-6. The exact
/// route's own floor is about 1e-9 here: its D(w) at low beta l is K - w^2 M to within
/// terms of w^4, and the count's sign change moves by eps times the ratio of the pieces'
/// clamped frequencies to w (a transfer-matrix solution of case 1 in scipy, 9.464160376729755
/// rad/s, sides with the mesh: exact 9.464160385, mesh 9.4641603767). So: 2e-9, and FE
/// above exact to that floor.
#[test]
fn the_mesh_route_agrees_with_the_exact_route_on_random_members() {
    let mut rng = Rng(0x10b_9c6_u64 * 104_729);
    let mut failures = Vec::new();
    for case in 0..8 {
        let beam = case % 4 != 3;
        let src = random_member(&mut rng, beam, &["free"]);
        let elements = if beam { 1200 } else { 2400 };
        let exact = run(&format!(
            "{src}analysis modes {{ method = exact, count = 4 }}\n"
        ));
        let fem = run(&format!(
            "{src}analysis modes {{ method = fem, count = 4, elements = {elements} }}\n"
        ));
        // Lanczos on the assembled K where it resolves the spectrum, LOBPCG where not:
        // either way with its Sturm count.
        let r = route(&fem);
        if !(r.contains("LOBPCG") || r.contains("Lanczos")) || !r.contains("Sturm count 4 below") {
            failures.push(format!("case {case}: route {r}"));
        }
        let tol = if beam { 2e-9 } else { 2e-5 };
        fe_against_exact(&mut failures, case, &src, &exact, &fem, tol, 2e-9);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// A free-free beam meshed for the sparse route: its factor needs a shift (K is singular),
/// and its two rigid-body modes come out as zero, then beta L = 4.730041, 7.853205.
#[test]
fn a_free_mesh_on_the_sparse_route_has_its_rigid_modes_at_zero() {
    let out = run(
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m }\n\
                   analysis modes { method = fem, elements = 1500, count = 4 }\n",
    );
    let w = frequencies(&out, 4);
    assert_eq!((w[0], w[1]), (0.0, 0.0), "{w:?}");
    close(
        w[2],
        4.730_040_744_862_704_f64.powi(2),
        1e-10,
        "free-free beam 1",
    );
    close(
        w[3],
        7.853_204_624_095_838_f64.powi(2),
        1e-10,
        "free-free beam 2",
    );
    assert!(route(&out).contains("LOBPCG"), "{}", route(&out));
    // A coarser one, whose preconditioner shift is tiny beside the elastic modes: the two
    // rigid modes are found first and deflated.
    let out = run(
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m }\n\
                   analysis modes { method = fem, elements = 150, count = 4 }\n",
    );
    let w = frequencies(&out, 4);
    assert_eq!((w[0], w[1]), (0.0, 0.0), "{w:?}");
    close(
        w[2],
        4.730_040_744_862_704_f64.powi(2),
        1e-9,
        "free-free beam 1, 150 elements",
    );
    let warned = out.items.iter().filter(|i| i.warning).count();
    assert!(warned >= 1, "the rigid-body modes are named");
}

/// A free-free mesh at every count from 1 to 8, with and without a carried mass (found by
/// `analysis convergence`, which asks a free beam for two or four modes: the rigid-body
/// directions, weighted 1/tau by the preconditioner, stalled the elastic residuals and the
/// block broke down). Plain: the two rigid modes at 0, then cos b cosh b = 1 solved here,
/// to the mesh's own error (beta h)^4 / 1440 in w, doubled, and from above; with a mass at
/// 0.3 m: against the exact route to the same bound.
#[test]
fn a_free_mesh_gives_every_count_of_modes() {
    let betas = roots(|b: f64| b.cos() - 1.0 / b.cosh(), 1.0, 0.05, 6);
    let beam = "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m }\n";
    for count in 1..=8 {
        let out = run(&format!(
            "{beam}analysis modes {{ method = fem, elements = 300, count = {count} }}\n"
        ));
        assert!(route(&out).contains("LOBPCG"), "{}", route(&out));
        let w = frequencies(&out, count);
        for (i, wi) in w.iter().enumerate() {
            if i < 2 {
                assert_eq!(*wi, 0.0, "count {count}, mode {}: {w:?}", i + 1);
            } else {
                let b = betas[i - 2];
                let mesh = (b / 300.0).powi(4) / 720.0 + 1e-11;
                close(*wi, b * b, mesh, &format!("count {count}, mode {}", i + 1));
                assert!(*wi >= b * b * (1.0 - 1e-12), "from above: {wi} < {}", b * b);
            }
        }
    }
    let carried = format!("{beam}mass m = 0.2 kg at B@0.3 m\n");
    let exact = run(&format!(
        "{carried}analysis modes {{ method = exact, count = 8 }}\n"
    ));
    let want = frequencies(&exact, 8);
    for count in [1, 2, 3, 6, 8] {
        let out = run(&format!(
            "{carried}analysis modes {{ method = fem, elements = 300, count = {count} }}\n"
        ));
        let w = frequencies(&out, count);
        for (i, wi) in w.iter().enumerate() {
            if i < 2 {
                assert_eq!((*wi, want[i]), (0.0, 0.0), "count {count}, mode {}", i + 1);
            } else {
                // w = (beta L)^2 here (EI = mu = L = 1): the mesh's error as above.
                let mesh = (want[i].sqrt() / 300.0).powi(4) / 720.0 + 1e-11;
                close(
                    *wi,
                    want[i],
                    mesh,
                    &format!("carried mass, count {count}, mode {}", i + 1),
                );
            }
        }
    }
}

/// The exact route asked only for a free beam's rigid-body modes: every root asked for is
/// at the round-off of the count (about 1e-4 rad/s here), so "near zero" cannot be judged
/// against the highest root asked for; they must still come out as 0 and rigid.
#[test]
fn the_exact_route_names_rigid_modes_when_they_are_all_that_is_asked() {
    for count in [1, 2] {
        let out = run(&format!(
            "beam B {{ E = 210 GPa, density = 7850 kg/m^3, section = rect(b = 20 mm, h = 20 mm), length = 1 m }}\n\
             analysis modes {{ method = exact, count = {count} }}\n"
        ));
        let w = frequencies(&out, count);
        assert!(w.iter().all(|w| *w == 0.0), "count {count}: {w:?}");
    }
}

/// Equal pinned spans welded over their supports: the lowest 10 modes crowd in the band
/// between one span's pinned-pinned and clamped-clamped frequencies (pi^2 and 22.373 times
/// sqrt(EI/mu)/l^2), which LOBPCG converges slowly; a mesh whose assembled K resolves its spectrum takes shift-invert Lanczos, and
/// the first frequency must still be the closed form, to the mesh's own error (100 Hermite
/// elements a span: about (pi h/l)^4 / 1440 = 7e-10 in w, from above).
#[test]
fn crowded_modes_of_equal_spans_take_lanczos_and_keep_the_closed_form() {
    let spans = 10;
    let mut src = String::new();
    for i in 1..=spans {
        src += &format!("beam B{i} {{ EI = 1e4 N*m^2, mass_per_length = 4 kg/m, length = 1 m }}\n");
        src += &format!("pin s{i} between ground and B{i}.start\n");
        if i < spans {
            src += &format!("weld w{i} between B{i}.end and B{}.start\n", i + 1);
        }
    }
    src += &format!("pin s{} between ground and B{spans}.end\n", spans + 1);
    src += "analysis modes { method = fem, elements = 100, count = 10 }\n";
    let out = run(&src);
    let w = frequencies(&out, 10);
    let w1 = std::f64::consts::PI.powi(2) * (1e4f64 / 4.0).sqrt();
    close(w[0], w1, 1e-9, "first span mode");
    assert!(w[0] >= w1, "{} below the closed form {w1}", w[0]);
    assert!(w[9] < 22.373 / 9.8696 * w1 && w[9] > w[0], "{w:?}");
    let r = route(&out);
    assert!(
        r.contains("Lanczos") && r.contains("Sturm count 10 below"),
        "{r}"
    );
}

/// `analysis convergence` on a free-free beam: the two rigid-body modes are left out (mode
/// 1 is the first elastic one, beta L = 4.730041), every mesh's error is positive (Hermite
/// elements with consistent mass converge from above) and the finest pair of meshes shows
/// order 4; with lumped mass a rod's errors are negative and of order 2. The one-element
/// cantilever is the 2 x 2 problem (12 - 6; -6 4) against (156 -22; -22 4)/420 solved here.
#[test]
fn convergence_leaves_out_rigid_modes_and_shows_the_order() {
    let out = run(
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m }\n\
                   analysis convergence { count = 2, elements = [4, 8, 16, 32] }\n",
    );
    let two_pi = 2.0 * std::f64::consts::PI;
    close(
        get(&out, 0, "exact", &["1"]) * two_pi,
        4.730_040_745_f64.powi(2),
        1e-6,
        "first elastic mode",
    );
    for j in 1..=4 {
        let e = get(&out, 0, "error", &["1", &j.to_string()]);
        assert!(e > 0.0, "mesh {j}: error {e}");
    }
    let p = get(&out, 0, "order", &["1", "4"]);
    assert!((p - 4.0).abs() < 0.05, "order {p}");
    let out = run(
        "rod R { EA = 1 N, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\n\
                   analysis convergence { count = 1, elements = [8, 16], mass_matrix = lumped }\n",
    );
    assert!(get(&out, 0, "error", &["1", "2"]) < 0.0);
    let p = get(&out, 0, "order", &["1", "2"]);
    assert!((p - 2.0).abs() < 0.02, "order {p}");
    // One cantilever element: the lowest root of its 2 x 2 pencil.
    let out = run(
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\n\
                   analysis convergence { count = 1, elements = [1] }\n",
    );
    close(
        get(&out, 0, "frequency", &["1", "1"]) * two_pi,
        one_element_cantilever().0,
        1e-12,
        "one element",
    );
}

/// The lowest root of det(K - lambda M) = 0 for one Hermite cantilever element with
/// EI = mu = L = 1: K = (12, -6; -6, 4), M = (156, -22; -22, 4)/420 on the tip's (w, theta).
fn one_element_cantilever() -> (f64, f64) {
    let (k, m): ([f64; 3], [f64; 3]) = (
        [12.0, -6.0, 4.0],
        [156.0 / 420.0, -22.0 / 420.0, 4.0 / 420.0],
    );
    let a = m[0] * m[2] - m[1] * m[1];
    let b = -(k[0] * m[2] + k[2] * m[0] - 2.0 * k[1] * m[1]);
    let c = k[0] * k[2] - k[1] * k[1];
    let d = (b * b - 4.0 * a * c).sqrt();
    (((-b - d) / (2.0 * a)).sqrt(), ((-b + d) / (2.0 * a)).sqrt())
}

/// Rayleigh's quotient of a trial shape (SP 11.12): a pinned beam carrying m at midspan,
/// the uniform-load deflection x (L^3 - 2 L x^2 + x^3) as the shape, gives
/// 96 sqrt(42 EI / (3968 mu L^4 + 7875 m L^3)) (a polynomial: the quadrature is exact, so
/// to round-off). Ritz with `terms = 2` on a cantilever spans the cubics with w = w' = 0 at
/// the root, the same space as one Hermite element: 3.533 and 34.81, solved here.
/// Ritz with the exact modes sin(k pi x / L) of a pinned beam gives them back.
#[test]
fn rayleigh_and_ritz_trial_shapes_match_their_closed_forms() {
    for r in [0.0, 0.5, 1.0, 2.0] {
        let mass = if r > 0.0 {
            format!("mass m = {r} kg at B@0.5 m\n")
        } else {
            String::new()
        };
        let out = run(&format!(
            "beam B {{ EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [pinned, pinned] }}\n{mass}\
             analysis modes {{ method = rayleigh, trial = x * (1 m^3 - 2 m * x^2 + x^3) }}\n"
        ));
        let want = 96.0 * (42.0f64 / (3968.0 + 7875.0 * r)).sqrt();
        close(
            get(&out, 0, "estimate", &[]),
            want,
            1e-12,
            &format!("SP 11.12, m = {r}"),
        );
        assert!(get(&out, 0, "estimate", &[]) >= get(&out, 0, "exact", &[]));
    }
    let out = run(
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\n\
                   analysis modes { method = ritz, terms = 2, count = 2 }\n",
    );
    let (w1, w2) = one_element_cantilever();
    close(
        get(&out, 0, "estimate", &["1"]),
        w1,
        1e-11,
        "Ritz 2 terms, mode 1",
    );
    close(
        get(&out, 0, "estimate", &["2"]),
        w2,
        1e-11,
        "Ritz 2 terms, mode 2",
    );
    let out = run("beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 2 m, ends = [pinned, pinned] }\n\
                   analysis modes { method = ritz, count = 2, trial = [sin(pi * x / B.length), sin(2 * pi * x / B.length)] }\n");
    for k in 1..=2 {
        let want = (k as f64 * std::f64::consts::PI / 2.0).powi(2);
        close(
            get(&out, 0, "estimate", &[&k.to_string()]),
            want,
            1e-10,
            "exact modes as trials",
        );
    }
}

/// Rayleigh-Ritz on random members (each with a carried mass and a spring to ground, the
/// generator of the exact-against-FE test): every estimate is an upper bound on the exact
/// frequency of the same order, and adding terms never raises one (the spaces are nested).
/// A machine on a spring off a pinned beam is a coordinate of the Ritz space.
#[test]
fn ritz_estimates_are_upper_bounds_that_fall_with_more_terms() {
    let mut rng = Rng(0x5eed_u64 * 104_729);
    let mut failures = Vec::new();
    for case in 0..16 {
        let beam = case % 2 == 0;
        let src = random_member(&mut rng, beam, &["free", "fixed"]);
        let est = |terms: usize| {
            let out = run(&format!(
                "{src}analysis modes {{ method = ritz, terms = {terms}, count = 3 }}\n"
            ));
            (1..=3)
                .map(|i| {
                    (
                        get(&out, 0, "estimate", &[&i.to_string()]),
                        get(&out, 0, "exact", &[&i.to_string()]),
                    )
                })
                .collect::<Vec<_>>()
        };
        let (a, b) = (est(5), est(8));
        for i in 0..3 {
            let ((e5, x), (e8, _)) = (a[i], b[i]);
            if e5 < x * (1.0 - 1e-9) || e8 < x * (1.0 - 1e-9) || e8 > e5 * (1.0 + 1e-9) {
                failures.push(format!(
                    "case {case} mode {}: 5 terms {e5}, 8 terms {e8}, exact {x}\n{src}",
                    i + 1
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    let machine = "beam B { EI = 2e5 N*m^2, mass_per_length = 20 kg/m, length = 3 m, ends = [pinned, pinned] }\n\
                   mass machine = 50 kg\n\
                   spring mount = 4e5 N/m between B@1.5 m and machine\n";
    let out = run(&format!(
        "{machine}analysis modes {{ method = ritz, terms = 6, count = 2 }}\n"
    ));
    for i in ["1", "2"] {
        let (e, x) = (get(&out, 0, "estimate", &[i]), get(&out, 0, "exact", &[i]));
        assert!(
            e >= x * (1.0 - 1e-12) && e <= x * 1.01,
            "mode {i}: {e} vs {x}"
        );
    }
}

/// The deflection at x of a pinned-pinned beam (length l, EI) under a unit load at a
/// (the classical influence function), integrated over [a, b] by composite Simpson.
fn pinned_beam_partial_load(l: f64, ei: f64, q: f64, a: f64, b: f64, x: f64) -> f64 {
    let g = |s: f64| {
        let (p, r) = (s, l - s);
        if x <= p {
            r * x * (l * l - r * r - x * x) / (6.0 * ei * l)
        } else {
            p * (l - x) * (l * l - p * p - (l - x).powi(2)) / (6.0 * ei * l)
        }
    };
    // The kink of g at s = x: integrate on each side of it.
    let simpson = |lo: f64, hi: f64| {
        if hi <= lo {
            return 0.0;
        }
        let n = 2000;
        let h = (hi - lo) / n as f64;
        let mut sum = g(lo) + g(hi);
        for i in 1..n {
            sum += g(lo + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        sum * h / 3.0
    };
    let mid = x.clamp(a, b);
    q * (simpson(a, mid) + simpson(mid, b))
}

/// Distributed loads (sketch-2 rule 17): the consistent nodal loads of Hermite and 2-node
/// elements make the static nodal deflections exact, so each is checked to round-off
/// against a closed form: a cantilever under a uniform load (tip q L^4 / 8EI, slope
/// q L^3 / 6EI), random partial loads on pinned beams against the influence function
/// integrated here, a rod (q L^2 / 2EA) and a shaft with a torque over half its length.
/// The harmonic steady state of a pinned beam under a uniform harmonic load against
/// w(L/2) = -q/(mu w^2) (1 - 1/(2 cos(beta L/2)) - 1/(2 cosh(beta L/2))): on its elements
/// (the exact route does not take a distributed load, and the report says so).
#[test]
fn distributed_loads_match_closed_forms() {
    let out = run(
        "beam B { EI = 2 N*m^2, mass_per_length = 1 kg/m, length = 1.5 m, ends = [fixed, free] }\n\
                   force q = 3 N/m on B\nanalysis static\n",
    );
    close(
        get(&out, 0, "displacement", &["B@1.5 m"]),
        3.0 * 1.5f64.powi(4) / 16.0,
        1e-12,
        "cantilever tip",
    );
    close(
        get(&out, 0, "displacement", &["B.slope@1.5 m"]),
        3.0 * 1.5f64.powi(3) / 12.0,
        1e-12,
        "cantilever slope",
    );
    let mut rng = Rng(0xd157_u64 * 6151);
    for case in 0..12 {
        let l = (rng.range(1.0, 4.0) * 100.0).round() / 100.0;
        // Rounded as written in the file, so the reference sees the same numbers.
        let ei: f64 = format!("{:.6e}", rng.range(1e3, 1e5)).parse().unwrap();
        let q: f64 = format!("{:.6}", rng.range(-500.0, 500.0)).parse().unwrap();
        let a = (rng.range(0.0, 0.5) * l * 100.0).round() / 100.0;
        let b = (rng.range(0.55, 1.0) * l * 100.0).round() / 100.0;
        let out = run(&format!(
            "beam B {{ EI = {ei:e} N*m^2, mass_per_length = 3 kg/m, length = {l} m, ends = [pinned, pinned] }}\n\
             force q = {q} N/m on B from {a} m to {b} m\nanalysis static\n"
        ));
        for x in [a, b] {
            if x <= 0.0 || x >= l {
                continue;
            }
            let want = pinned_beam_partial_load(l, ei, q, a, b, x);
            let got = get(&out, 0, "displacement", &[&format!("B@{x} m")]);
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1e-12),
                "case {case} at {x}: {got} vs {want}"
            );
        }
    }
    let out = run("rod R { EA = 4 N, mass_per_length = 1 kg/m, length = 2 m, ends = [fixed, free] }\n\
                   force q = 3 N/m on R\n\
                   shaft S { GJ = 2 N*m^2, inertia_per_length = 1 kg*m, length = 1 m, ends = [fixed, free] }\n\
                   moment tq = 6 N*m/m on S from 0.5 m to 1 m\nanalysis static\n");
    close(
        get(&out, 0, "displacement", &["R@2 m"]),
        1.5,
        1e-12,
        "rod tip",
    );
    close(
        get(&out, 0, "displacement", &["S@0.5 m"]),
        0.75,
        1e-12,
        "shaft at 0.5 m",
    );
    close(
        get(&out, 0, "displacement", &["S@1 m"]),
        1.125,
        1e-12,
        "shaft tip",
    );
    let out = run("beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [pinned, pinned] }\n\
                   force q = harmonic(amplitude = 2 N/m, frequency = 5 rad/s) on B\n\
                   analysis harmonic { elements = 100 }\n");
    let beta = 5f64.sqrt();
    let want =
        -2.0 / 25.0 * (1.0 - 1.0 / (2.0 * (beta / 2.0).cos()) - 1.0 / (2.0 * (beta / 2.0).cosh()));
    close(
        get(&out, 0, "amplitude", &["B@0.5 m"]),
        want,
        1e-8,
        "harmonic midspan",
    );
    let text = vib::report::text::render(&out);
    assert!(text.contains("not exact: a distributed load"), "{text}");
}

/// Shapes along members (`--out`): a pinned beam's first mode drawn from its nodes (the
/// Hermite cubic of values and slopes between them) is sin(pi x / L) to the mesh's
/// interpolation error, pinned ends at 0; `files::write` names one plot per member and
/// analysis; a static deflected shape is drawn as computed (the pinned beam under a
/// uniform load: 5 q L^4 / 384 EI at midspan).
#[test]
fn member_shapes_are_drawn_along_each_member() {
    let src = "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 2 m, ends = [pinned, pinned] }\n\
               force q = 3 N/m on B\nanalysis modes { method = fem, elements = 20, count = 2 }\nanalysis static\n";
    let out = run(src);
    let model = out.model.as_ref().unwrap();
    let r = out.runs[0]
        .result::<vib::analysis::eigen::modes::ModesResult>()
        .unwrap();
    let curve = vib::report::member_plots::Curve {
        name: "mode 1".into(),
        values: r
            .coordinates
            .iter()
            .map(String::as_str)
            .zip(r.modes[0].shape.iter().copied())
            .collect(),
    };
    let plots = vib::report::member_plots::plots(model, &[curve], "modes", "shape", true);
    assert_eq!(plots.len(), 1);
    let points = &plots[0].1.series[0].points;
    assert!(points.len() > 100, "{}", points.len());
    let sign = points[points.len() / 2].1.signum();
    for (x, y) in points {
        let want = (std::f64::consts::PI * x / 2.0).sin();
        assert!((sign * y - want).abs() < 1e-4, "at {x}: {y} vs {want}");
    }
    let dir = std::env::temp_dir().join(format!("vib-member-plots-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let files = vib::report::files::write(&out, &dir).expect("write");
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "modes.csv",
            "modes-B-shapes.svg",
            "static.csv",
            "static-B.svg"
        ]
    );
    let svg = std::fs::read_to_string(dir.join("static-B.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("<polyline"));
    let _ = std::fs::remove_dir_all(&dir);
    let mid = get(&out, 1, "displacement", &["B@1 m"]);
    close(mid, 5.0 * 3.0 * 16.0 / 384.0, 1e-12, "midspan deflection");
}

/// Free response from an initial shape (issue 11, item 5): a pinned beam (EI = mu = L = 1)
/// released from rest in its deflected shape under a uniform load, w0 = x - 2 x^3 + x^4
/// (midspan 0.3125 m), follows w(x, t) = sum b_n sin(n pi x) cos((n pi)^2 t), the b_n =
/// 2 int w0 sin(n pi x) dx found here by Simpson's rule (they fall as 1/n^5). 80 Hermite
/// elements interpolate w0 to (h/L)^4 and their low frequencies are the beam's to
/// (n pi h)^4 / 1440; the exact integrator takes steps of 10 ms without error. So the
/// midspan response agrees to 1e-6 of the initial midspan deflection.
#[test]
fn a_member_released_from_an_initial_shape_follows_its_modal_expansion() {
    let out = run("beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [pinned, pinned] }\n\
                   initial B { displacement = x * (1 m^3 - 2 m * x^2 + x^3) / (1 m^3) }\n\
                   analysis transient { until = 0.4 s, step = 0.01 s, times = [0 s, 0.05 s, 0.13 s, 0.4 s], elements = 80 }\n");
    let pi = std::f64::consts::PI;
    let w0 = |x: f64| x - 2.0 * x.powi(3) + x.powi(4);
    let b: Vec<f64> = (1..=41)
        .map(|n| {
            let k = 4000;
            let h = 1.0 / k as f64;
            let f = |x: f64| 2.0 * w0(x) * (n as f64 * pi * x).sin();
            let mut sum = f(0.0) + f(1.0);
            for i in 1..k {
                sum += f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            sum * h / 3.0
        })
        .collect();
    let series = |x: f64, t: f64| -> f64 {
        b.iter()
            .enumerate()
            .map(|(i, bn)| {
                let n = (i + 1) as f64;
                bn * (n * pi * x).sin() * ((n * pi).powi(2) * t).cos()
            })
            .sum()
    };
    for (j, t) in [0.0, 0.05, 0.13, 0.4].iter().enumerate() {
        let got = get(&out, 0, "displacement", &[&(j + 1).to_string(), "B@0.5 m"]);
        let want = series(0.5, *t);
        assert!(
            (got - want).abs() < 1e-6 * 0.3125,
            "t = {t}: {got} vs {want}"
        );
    }
    // Not admissible: a shape that is not 0 at a pinned end.
    let out = vib::driver::run_source(
        "t.vib",
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [pinned, pinned] }\n\
         initial B { displacement = 1 cm }\nanalysis transient { until = 0.1 s }\n",
        None,
        &vib::driver::Options::default(),
    );
    assert!(out.runs.is_empty());
    assert!(out.items.iter().any(
        |i| i.code == "vib::model::member" && i.report.to_string().contains("is not 0 at 0 m")
    ));
    // Nor one whose slope is not 0 at a clamped end (the mesh has no slope there to hold it).
    let out = vib::driver::run_source(
        "t.vib",
        "beam B { EI = 1 N*m^2, mass_per_length = 1 kg/m, length = 1 m, ends = [fixed, free] }\n\
         initial B { displacement = x * (1 cm) / (1 m) }\nanalysis transient { until = 0.1 s }\n",
        None,
        &vib::driver::Options::default(),
    );
    assert!(out.runs.is_empty());
    assert!(out
        .items
        .iter()
        .any(|i| i.report.to_string().contains("in slope")));
}
