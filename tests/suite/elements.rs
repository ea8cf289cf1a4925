//! The element library through the real pipeline: springs from geometry, inertias,
//! pendulums with gravity stiffness, each checked against a closed form or a second route.

use crate::common::run;
use vib::analysis::Node;
use vib::driver::Outcome;

fn freq(out: &Outcome, run: usize, i: usize) -> f64 {
    match out.runs[run].quantities.get("frequency") {
        Some(Node::List { items, .. }) => match &items[i - 1] {
            Node::Value { value, .. } => *value,
            _ => f64::NAN,
        },
        _ => f64::NAN,
    }
}

fn param(out: &Outcome, name: &str) -> f64 {
    match out.program.as_ref().and_then(|p| p.parameter(name)) {
        Some(vib::eval::Value::Quantity(q)) => q.value,
        _ => f64::NAN,
    }
}

#[test]
fn coil_spring_and_static_stretch_sp_1_4() {
    let out = run(
        "let k = coil_spring(G = 80 GPa, d = 18 mm, D = 160 mm, n = 80)\nmass m = 200 kg\n\
        spring s = k between ground and m\ngravity along m\nanalysis equivalent\n",
    );
    assert!(
        (param(&out, "k") - 80e9 * 0.018f64.powi(4) / (8.0 * 80.0 * 0.16f64.powi(3))).abs() < 1e-9
    );
    let d = match out.runs[0].quantities.get("static_deflection") {
        Some(Node::Value { value, .. }) => *value,
        _ => f64::NAN,
    };
    assert!((d - 200.0 * 9.81 / param(&out, "k")).abs() < 1e-12);
}

#[test]
fn beam_springs_agree_with_their_closed_forms() {
    // SP 1.7: fixed-pinned, 81 EI/(11 a^3) at L/3 and 96 EI/(7 a^3) at L/2.
    let out = run("let ei = 210 GPa * 1.5e-5 m^4\nlet k1 = fixed_pinned_spring(E = 210 GPa, I = 1.5e-5 m^4, length = 3 m, at = 1 m)\n\
        let k2 = fixed_pinned_spring(E = 210 GPa, I = 1.5e-5 m^4, length = 3 m, at = 1.5 m)\n\
        let k3 = simply_supported_spring(E = 210 GPa, I = 1.5e-5 m^4, length = 3 m)\n\
        let k4 = cantilever_spring(E = 210 GPa, I = 1.5e-5 m^4, length = 3 m)\n");
    let ei = 210e9 * 1.5e-5;
    assert!((param(&out, "k1") / (81.0 * ei / 11.0) - 1.0).abs() < 1e-12);
    assert!((param(&out, "k2") / (96.0 * ei / (7.0 * 1.5f64.powi(3))) - 1.0).abs() < 1e-12);
    assert!((param(&out, "k3") / (48.0 * ei / 27.0) - 1.0).abs() < 1e-12);
    assert!((param(&out, "k4") / (3.0 * ei / 27.0) - 1.0).abs() < 1e-12);
}

#[test]
fn stepped_shaft_in_series_is_the_equivalent_length() {
    let out = run("let a = shaft(G = 80 GPa, d = 40 mm, length = 0.5 m)\nlet b = shaft(G = 80 GPa, d = 20 mm, length = 0.2 m)\n\
        let k = series(a, b)\nlet le = 0.5 m + 0.2 m * (40 mm / 20 mm)^4\nlet ke = shaft(G = 80 GPa, d = 40 mm, length = le)\n");
    assert!((param(&out, "k") / param(&out, "ke") - 1.0).abs() < 1e-12);
}

#[test]
fn simple_compound_and_carried_pendulums() {
    let out = run("pendulum P { mass = 1 kg, length = 1 m }\n\
        pendulum Q { mass = 2 kg, length = 1 m, cg = 0.5 m, inertia = slender_bar(mass = 2 kg, length = 1 m) }\nanalysis modes\n");
    // sqrt(g/L) and, for a uniform bar about its end, sqrt(3 g / (2 L)).
    assert!((freq(&out, 0, 1) - 9.81f64.sqrt()).abs() < 1e-9);
    assert!((freq(&out, 0, 2) - (1.5f64 * 9.81).sqrt()).abs() < 1e-9);
}

#[test]
fn two_pendulums_coupled_by_a_spring_sp_5_3() {
    // Massless rods with bobs of 1.5 kg at a = 0.4 m and 2a, a spring 500 N/m joining the rods
    // a below each pivot: w = 3.82861 and 20.9475 rad/s (textbook cases, derived).
    let out = run(
        "pendulum p1 { length = 0.4 m }\npendulum p2 { length = 0.8 m }\n\
        mass b1 = 1.5 kg at p1@0.4 m\nmass b2 = 1.5 kg at p2@0.8 m\n\
        spring k = 500 N/m between p1@0.4 m and p2@0.4 m\nanalysis modes\n",
    );
    assert!(
        (freq(&out, 0, 1) - 3.82861).abs() < 1e-4,
        "{}",
        freq(&out, 0, 1)
    );
    assert!(
        (freq(&out, 0, 2) - 20.9475).abs() < 1e-3,
        "{}",
        freq(&out, 0, 2)
    );
}

#[test]
fn pendulum_hanging_from_a_moving_block() {
    // M = [[m + mp, mp L], [mp L, mp L^2]], K = diag(k, mp g L).
    let out = run("mass block = 3 kg\nspring k = 100 N/m between ground and block\npendulum R { mass = 2 kg, length = 0.6 m } at block\nanalysis modes\n");
    let (m, mp, l, k, g): (f64, f64, f64, f64, f64) = (3.0, 2.0, 0.6, 100.0, 9.81);
    // det(K - w^2 M) = 0: a w^4 - b w^2 + c = 0
    let a = (m + mp) * mp * l * l - (mp * l).powi(2);
    let b = k * mp * l * l + (m + mp) * mp * g * l;
    let c = k * mp * g * l;
    let w1 = ((b - (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)).sqrt();
    let w2 = ((b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)).sqrt();
    assert!((freq(&out, 0, 1) - w1).abs() < 1e-9);
    assert!((freq(&out, 0, 2) - w2).abs() < 1e-9);
}

#[test]
fn rotational_nodes_take_their_kind_from_a_disk_angle_port_through_a_long_chain() {
    // Ten massless nodes between J.angle and ground, listed from the ground end so the
    // kind reaches one more node per inference pass; eleven 100 N*m/rad springs in series.
    let mut src = String::from("disk J = 0.1 kg*m^2\n");
    for i in 1..=10 {
        src += &format!("node n{i}\n");
    }
    src += "spring k11 = 100 N*m/rad between n10 and ground\n";
    for i in (1..10).rev() {
        src += &format!(
            "spring k{} = 100 N*m/rad between n{i} and n{}\n",
            i + 1,
            i + 1
        );
    }
    src += "spring k1 = 100 N*m/rad between J.angle and n1\nanalysis modes\n";
    let out = run(&src);
    let want = (100.0f64 / 11.0 / 0.1).sqrt();
    assert!(
        (freq(&out, 0, 1) - want).abs() < 1e-9 * want,
        "{}",
        freq(&out, 0, 1)
    );
}

#[test]
fn a_double_pendulum_does_not_depend_on_the_order_it_is_written_in() {
    // Equal bobs and lengths: w^2 = (2 -+ sqrt 2) g / L. Written lower-first, the lower
    // pendulum once hung from a ground pivot because the upper's pivot was not yet known.
    let upper = "pendulum p1 { mass = 1 kg, length = 1 m }\n";
    let lower = "pendulum p2 { mass = 1 kg, length = 1 m } at p1@1 m\n";
    let g = 9.81f64;
    for src in [format!("{upper}{lower}"), format!("{lower}{upper}")] {
        let out = run(&format!("{src}analysis modes\n"));
        let w1 = ((2.0 - 2f64.sqrt()) * g).sqrt();
        let w2 = ((2.0 + 2f64.sqrt()) * g).sqrt();
        assert!(
            (freq(&out, 0, 1) - w1).abs() < 1e-9 * w1,
            "{}",
            freq(&out, 0, 1)
        );
        assert!(
            (freq(&out, 0, 2) - w2).abs() < 1e-9 * w2,
            "{}",
            freq(&out, 0, 2)
        );
    }
}
