//! Rigid-body modes are decided from the model's structure (the nullity of the springs'
//! deflection rows), not from a threshold on w: a soft mode beside a very stiff element is
//! reported as computed, a free model still has its rigid-body modes (issue 17).

use crate::common::{get, run};
use vib::analysis::eigen::modes::ModesResult;
use vib::driver::Outcome;

fn rigid(out: &Outcome) -> Vec<bool> {
    match out.runs[0].result::<ModesResult>() {
        Some(r) => r.modes.iter().map(|m| m.rigid).collect(),
        None => panic!("not modes"),
    }
}

fn rigid_warnings(out: &Outcome) -> usize {
    out.items
        .iter()
        .filter(|i| i.code == "vib::modes::rigid_body")
        .count()
}

fn w(out: &Outcome, mode: usize) -> f64 {
    get(out, 0, "frequency", &[&mode.to_string()])
}

/// The smaller root of det(K - lambda M) = 0 for masses m1 (on a soft spring ks to
/// ground) and m2, joined by kb: m1 m2 l^2 - (m1 kb + m2 (ks + kb)) l + ks kb = 0, in
/// the form 2c / (b + sqrt(b^2 - 4ac)) that does not cancel when kb >> ks.
fn soft_root(m1: f64, m2: f64, ks: f64, kb: f64) -> f64 {
    let (a, b, c) = (m1 * m2, m1 * kb + m2 * (ks + kb), ks * kb);
    2.0 * c / (b + (b * b - 4.0 * a * c).sqrt())
}

/// The model: the pair moves as one 2 kg mass on 1 N/m, w^2 = 0.5 (to 5e-13 for
/// the bolt's 1e-12 share: lambda = 0.5 - 0.25e-12 + ...).
#[test]
fn a_soft_mode_beside_a_bolt_is_not_rigid() {
    let out = run("mass a = 1 kg\nmass b = 1 kg\nspring soft = 1 N/m between ground and a\nspring bolt = 1e12 N/m between a and b\nanalysis modes\n");
    let w1 = w(&out, 1);
    assert!((w1 - 0.5f64.sqrt()).abs() <= 1e-6 * 0.5f64.sqrt(), "{w1}");
    assert!(
        (w1 - soft_root(1.0, 1.0, 1.0, 1e12).sqrt()).abs() <= 1e-14,
        "{w1}"
    );
    assert_eq!(rigid(&out), [false, false]);
    assert_eq!(rigid_warnings(&out), 0);
}

/// A free chain is still free: one rigid-body mode, frequency 0, warned; the elastic modes
/// of m = 1, 2, 1 kg joined by k = 1, 1 N/m are w^2 = k/m (1) and k (1/m1 + ... ) = 2.
#[test]
fn a_free_chain_keeps_its_rigid_body_mode() {
    let out = run("mass a = 1 kg\nmass b = 2 kg\nmass c = 1 kg\nspring k1 = 1 N/m between a and b\nspring k2 = 1 N/m between b and c\nanalysis modes\n");
    assert_eq!(rigid(&out), [true, false, false]);
    assert_eq!(w(&out, 1), 0.0);
    assert!((w(&out, 2) - 1.0).abs() < 1e-12, "{}", w(&out, 2));
    assert!((w(&out, 3) - 2.0f64.sqrt()).abs() < 1e-12, "{}", w(&out, 3));
    assert_eq!(rigid_warnings(&out), 1);
}

/// A free chain with a stiff bolt: still one rigid mode; the bolted pair (2 kg) against
/// c (1 kg) on 1 N/m gives w^2 = k (1/2 + 1/1) = 1.5, to the bolt's share (1e-12).
#[test]
fn a_free_chain_with_a_bolt_has_one_rigid_mode_and_its_soft_mode() {
    let out = run("mass a = 1 kg\nmass b = 1 kg\nmass c = 1 kg\nspring bolt = 1e12 N/m between a and b\nspring soft = 1 N/m between b and c\nanalysis modes\n");
    assert_eq!(rigid(&out), [true, false, false]);
    assert_eq!(w(&out, 1), 0.0);
    let w2 = w(&out, 2);
    assert!((w2 * w2 - 1.5).abs() < 1e-9, "{w2}");
    assert_eq!(rigid_warnings(&out), 1);
}

/// A free bar (x and angle) on one spring at its end: one rigid-body mode (rotation about
/// the spring's point) and w^2 = k (1/m + (L/2)^2 / J) = 4 k / m with J = m L^2 / 12.
#[test]
fn a_free_bar_on_one_spring_has_one_rigid_mode() {
    let out = run("bar AB { mass = 2 kg, length = 1 m }\nspring k = 100 N/m between ground and AB@1 m\nanalysis modes\n");
    assert_eq!(rigid(&out), [true, false]);
    let w2 = w(&out, 2);
    assert!((w2 * w2 - 200.0).abs() < 1e-10 * 200.0, "{w2}");
    assert_eq!(rigid_warnings(&out), 1);
}

/// Gravity stiffnesses count as springs: a pendulum on a free cart has one rigid mode (the
/// pair sliding) and w^2 = (g/L) (1 + m/M) (Thomson, the pendulum on a free cart).
#[test]
fn a_pendulum_on_a_free_cart_has_one_rigid_mode() {
    let out = run(
        "mass cart = 3 kg\npendulum P { mass = 1 kg, length = 0.5 m } at cart\nanalysis modes\n",
    );
    assert_eq!(rigid(&out), [true, false]);
    let w2 = w(&out, 2);
    let exact = 9.81 / 0.5 * (1.0 + 1.0 / 3.0);
    assert!((w2 * w2 - exact).abs() < 1e-10 * exact, "{w2}");
}

/// Stiffness ratios 1e6..1e14, with masses and the soft spring drawn at random (a fixed-seed
/// LCG): the soft mode against its closed form to 1e-12 (the Rayleigh quotient from the
/// springs' energies is accurate to a few eps; the dense solver's own w^2 is off by about
/// eps * kb / ks, 1e-2 at 1e14). Once through a massless node (Guyan condensation), with the
/// bolt split in two in series, kb = kb1 kb2 / (kb1 + kb2).
#[test]
fn soft_modes_beside_stiff_ones_match_the_closed_form() {
    let mut seed: u64 = 17;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..12 {
        let ratio = 10f64.powf(6.0 + 8.0 * uniform());
        let m1 = 0.5 + uniform();
        let m2 = 0.5 + uniform();
        let ks = 0.1 + 10.0 * uniform();
        let kb = ks * ratio;
        let exact = soft_root(m1, m2, ks, kb).sqrt();
        let direct = format!("mass a = {m1:e} kg\nmass b = {m2:e} kg\nspring soft = {ks:e} N/m between ground and a\nspring bolt = {kb:e} N/m between a and b\nanalysis modes\n");
        let through_node = format!("mass a = {m1:e} kg\nmass b = {m2:e} kg\nnode n\nspring soft = {ks:e} N/m between ground and a\nspring bolt1 = {:e} N/m between a and n\nspring bolt2 = {:e} N/m between n and b\nanalysis modes\n", 2.0 * kb, 2.0 * kb);
        for src in [direct, through_node] {
            let out = run(&src);
            let w1 = w(&out, 1);
            assert!(
                (w1 - exact).abs() <= 1e-12 * exact,
                "ratio {ratio:e}: {w1} vs {exact}\n{src}"
            );
            assert_eq!(rigid(&out), [false, false], "{src}");
        }
    }
}

/// +k and -k on one mass cancel to K = 0 exactly: no element is missing (the structure
/// holds the mass), so the mode is not rigid; w^2 = 0 is reported as computed.
#[test]
fn a_cancelling_negative_spring_is_reported_as_computed() {
    let out = run("mass m = 1 kg\nspring k1 = 5 N/m between ground and m\nspring k2 = -5 N/m between ground and m\nanalysis modes\n");
    assert_eq!(rigid(&out), [false]);
    assert_eq!(get(&out, 0, "omega_squared", &["1"]), 0.0);
    assert_eq!(rigid_warnings(&out), 0);
}
