//! The classical methods through the real pipeline, against Kelly's tables (SP 5.26, 5.52,
//! 5.44) and the flexibility analysis (SP 5.21, 5.23).

use crate::common::{get, run};

const SP526: &str =
    "mass m1 = 2 kg\nmass m2 = 2 kg\nmass m3 = 1 kg\nspring k1 = 2 N/m between ground and m1\n\
    spring k2 = 1 N/m between m1 and m2\nspring k3 = 1 N/m between m2 and m3\n";

#[test]
fn matrix_iteration_reproduces_the_book_table() {
    let out = run(&format!("{SP526}analysis modes {{ method = iteration }}\n"));
    assert!((get(&out, 0, "iterate", &["1", "m2"]) - 2.2).abs() < 1e-12);
    assert!((get(&out, 0, "iterate", &["1", "m3"]) - 2.6).abs() < 1e-12);
    assert!((get(&out, 0, "scale", &["1"]) - 2.5).abs() < 1e-12);
    assert!((get(&out, 0, "scale", &["2"]) - 4.5).abs() < 1e-12);
    assert!((get(&out, 0, "estimate", &[]) - 0.4370).abs() < 1e-4);
    assert!((get(&out, 0, "estimate_shape", &["m3"]) - 3.236).abs() < 1e-3);
}

#[test]
fn highest_mode_iteration() {
    let out = run(
        "mass m1 = 1 kg\nmass m2 = 2 kg\nmass m3 = 2 kg\nspring k1 = 1 N/m between ground and m1\n\
        spring k2 = 2 N/m between m1 and m2\nspring k3 = 1 N/m between m2 and m3\n\
        analysis modes { method = highest, start = [1, 0, 0] }\n",
    );
    assert!((get(&out, 0, "iterate", &["2", "m2"]) + 0.4091).abs() < 1e-4);
    assert!((get(&out, 0, "eigenvalue", &[]) - 3.87083).abs() < 1e-4);
    assert!((get(&out, 0, "estimate", &[]) - 1.967).abs() < 1e-3);
}

#[test]
fn holzer_finds_the_free_free_rotor_frequencies() {
    let out = run(
        "disk A = 2.5 kg*m^2\ndisk B = 4.5 kg*m^2\ndisk C = 2.8 kg*m^2\n\
        spring ab = shaft(G = 80 GPa, d = 60 mm, length = 0.6 m) between A and B\n\
        spring bc = shaft(G = 100 GPa, d = 80 mm, length = 1 m) between B and C\n\
        analysis modes { method = holzer }\n",
    );
    let r1 = get(&out, 0, "holzer_root", &["2"]);
    let r2 = get(&out, 0, "holzer_root", &["3"]);
    assert!((r1 - 288.24).abs() < 0.3, "{r1}");
    assert!((r2 - 505.42).abs() < 0.5, "{r2}");
    assert!((get(&out, 0, "frequency", &["2"]) - r1).abs() < 1e-6 * r1);
}

#[test]
fn dunkerley_below_rayleigh_above() {
    let out = run(&format!(
        "{SP526}analysis modes {{ method = dunkerley }}\nanalysis modes {{ method = rayleigh }}\n"
    ));
    let exact = get(&out, 0, "frequency", &["1"]);
    assert!(get(&out, 0, "estimate", &[]) < exact);
    assert!(get(&out, 1, "estimate", &[]) > exact);
}

#[test]
fn flexibility_and_the_singular_case() {
    let out = run("mass m1 = 2 kg\nmass m2 = 4 kg\nmass m3 = 4 kg\nspring k1 = 1000 N/m between ground and m1\n\
        spring k2 = 2000 N/m between m1 and m2\nspring k3 = 1000 N/m between m2 and m3\nanalysis flexibility\n");
    assert!((get(&out, 0, "A", &["m3", "m3"]) - 0.0025).abs() < 1e-15);
    assert!((get(&out, 0, "A", &["m2", "m1"]) - 0.001).abs() < 1e-15);
    // SP 5.23: unrestrained, K singular: no flexibility, det K = 0, the rigid-body mode named.
    let out = run("mass x1 = 1 kg\ndisk P = 1 kg*m^2\nmass x2 = 1 kg\nspring a = 1000 N/m between x1 and P@0.1 m\n\
        spring b = 1000 N/m between P@0.2 m and x2\nanalysis flexibility\n");
    assert_eq!(get(&out, 0, "exists", &[]), 0.0);
    assert!(get(&out, 0, "det_K", &[]).abs() < 1e-6);
    assert!((get(&out, 0, "rigid_mode", &["x2"]) - 0.2).abs() < 1e-9);
}
