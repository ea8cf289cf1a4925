//! Numerical robustness (issue 15): models whose numbers are easy to get silently wrong —
//! repeated eigenvalues, a nearly free body, stiffness ratios of 1e12, metres and radians
//! mixed through long lever arms, thousands of coordinates — each against a closed form
//! computed here without cancellation.

use nalgebra::{DMatrix, DVector};
use vib::analysis::Node;
use vib::driver::{run_source, Options, Outcome};

fn run(text: &str) -> Outcome {
    let out = run_source("robust.vib", text, None, &Options::default());
    let errors: Vec<String> = out
        .items
        .iter()
        .filter(|i| !i.warning)
        .map(|i| format!("{:?}", i.report))
        .collect();
    assert!(errors.is_empty(), "{text}\n{errors:#?}");
    for r in &out.runs {
        assert!(r.untrusted.is_empty(), "{text}\n{:?}", r.untrusted);
    }
    out
}

fn list(out: &Outcome, run: usize, name: &str) -> Vec<f64> {
    match out.runs[run].quantities.get(name) {
        Some(Node::List { items, .. }) => items
            .iter()
            .map(|i| match i {
                Node::Value { value, .. } => *value,
                other => panic!("{name}: {other:?}"),
            })
            .collect(),
        other => panic!("{name}: {other:?}"),
    }
}

fn labelled(out: &Outcome, run: usize, name: &str, label: &str) -> f64 {
    match out.runs[run].quantities.get(name) {
        Some(Node::List {
            items,
            labels: Some(l),
        }) => match &items[l.iter().position(|x| x == label).expect("label")] {
            Node::Value { value, .. } => *value,
            other => panic!("{other:?}"),
        },
        other => panic!("{name}: {other:?}"),
    }
}

/// The mode shapes as columns, coordinates in the order of `names`.
fn shapes(out: &Outcome, run: usize, names: &[String], modes: usize) -> DMatrix<f64> {
    let node = out.runs[run].quantities.get("shape").expect("shapes");
    let Node::Matrix { cols, .. } = node else {
        panic!("not a matrix")
    };
    let idx: Vec<usize> = names
        .iter()
        .map(|n| cols.iter().position(|c| c == n).expect("column"))
        .collect();
    DMatrix::from_fn(names.len(), modes, |i, r| node.row(r).expect("row")[idx[i]])
}

/// Entry (row, column) of a matrix quantity, by labels.
fn entry(node: &Node, r: &str, c: &str) -> f64 {
    let pick = |n: &Node, l: &str| -> Node {
        match n {
            Node::List {
                items,
                labels: Some(ls),
            } => items[ls.iter().position(|x| x == l).expect("label")].clone(),
            other => panic!("{other:?}"),
        }
    };
    if let Node::Matrix { cols, .. } = node {
        let i = cols.iter().position(|x| x == r).expect("row");
        let j = cols.iter().position(|x| x == c).expect("column");
        return node.row(i).expect("row")[j];
    }
    match pick(&pick(node, r), c) {
        Node::Value { value, .. } => value,
        other => panic!("{other:?}"),
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

/// The two eigenvalues of K x = lambda diag(m1, m2) x for a 2x2 symmetric K, without
/// cancellation: lambda^2 m1 m2 - b lambda + det K = 0 with b = K11 m2 + K22 m1, its
/// discriminant written as the sum of squares (K11 m2 - K22 m1)^2 + 4 K12^2 m1 m2, the
/// larger root (b + sqrt(D))/(2 m1 m2) and the smaller det K / (m1 m2 lambda_large)
/// (Vieta), so a root 1e-12 of the other keeps every digit. `det` is det K as the caller
/// knows it exactly (a product of springs), not K11 K22 - K12^2 rounded.
fn two_dof(k11: f64, k12: f64, k22: f64, m1: f64, m2: f64, det: f64) -> (f64, f64) {
    let b = k11 * m2 + k22 * m1;
    let d = (k11 * m2 - k22 * m1).powi(2) + 4.0 * k12 * k12 * m1 * m2;
    let big = (b + d.sqrt()) / (2.0 * m1 * m2);
    (det / (m1 * m2 * big), big)
}

fn omega2(out: &Outcome) -> Vec<f64> {
    list(out, 0, "omega_squared")
}

/// Phi^T M Phi = I and K phi = w^2 M phi for every mode of a lumped model.
fn check_orthonormal(m: &DMatrix<f64>, k: &DMatrix<f64>, phi: &DMatrix<f64>, w2: &[f64]) {
    let n = phi.ncols();
    let orth = phi.transpose() * m * phi - DMatrix::identity(n, n);
    assert!(orth.amax() <= 1e-10, "Phi^T M Phi - I = {orth}");
    for (r, lambda) in w2.iter().enumerate().take(n) {
        let p = phi.column(r);
        let res = k * p - m * p * *lambda;
        assert!(res.norm() <= 1e-10 * k.norm() * p.norm(), "mode {r}: {res}");
    }
}

/// Repeated eigenvalues: four equal masses each on an equal spring to ground (one
/// eigenvalue four times), and a star (a hub with three equal arms: the arms moving
/// against each other with the hub still, k/m twice). The shapes vib gives for a
/// repeated eigenvalue must be an M-orthonormal basis of its eigenspace.
#[test]
fn repeated_eigenvalues_give_an_orthonormal_basis() {
    let mut text = String::new();
    for i in 1..=4 {
        text += &format!("mass m{i} = 2 kg\nspring k{i} = 50 N/m between ground and m{i}\n");
    }
    text += "analysis modes\n";
    let out = run(&text);
    let names: Vec<String> = (1..=4).map(|i| format!("m{i}")).collect();
    let w2 = omega2(&out);
    for x in &w2 {
        assert!(rel(*x, 25.0) <= 1e-14, "{w2:?}");
    }
    let m = DMatrix::from_diagonal_element(4, 4, 2.0);
    let k = DMatrix::from_diagonal_element(4, 4, 50.0);
    check_orthonormal(&m, &k, &shapes(&out, 0, &names, 4), &w2);

    // The star: hub h (3 kg) on 40 N/m to ground, arms a1..a3 (1 kg) on 10 N/m to the hub.
    let text = "mass h = 3 kg\nspring kh = 40 N/m between ground and h\n\
                mass a1 = 1 kg\nmass a2 = 1 kg\nmass a3 = 1 kg\n\
                spring s1 = 10 N/m between h and a1\nspring s2 = 10 N/m between h and a2\n\
                spring s3 = 10 N/m between h and a3\nanalysis modes\n";
    let out = run(text);
    let names: Vec<String> = ["h", "a1", "a2", "a3"].map(String::from).to_vec();
    let w2 = omega2(&out);
    let mut m = DMatrix::zeros(4, 4);
    let mut k = DMatrix::zeros(4, 4);
    m[(0, 0)] = 3.0;
    k[(0, 0)] = 40.0;
    for i in 1..4 {
        m[(i, i)] = 1.0;
        k[(0, 0)] += 10.0;
        k[(i, i)] += 10.0;
        k[(0, i)] -= 10.0;
        k[(i, 0)] -= 10.0;
    }
    let twice = w2.iter().filter(|x| rel(**x, 10.0) <= 1e-13).count();
    assert_eq!(twice, 2, "{w2:?}");
    let phi = shapes(&out, 0, &names, 4);
    check_orthonormal(&m, &k, &phi, &w2);
    // The two repeated shapes leave the hub still.
    for r in 0..4 {
        if rel(w2[r], 10.0) <= 1e-13 {
            assert!(phi[(0, r)].abs() <= 1e-12, "{phi}");
        }
    }
}

/// A nearly free body: two 1 kg masses joined by 1 N/m, held to ground by 1e-12 N/m. The
/// low mode (w^2 ~ 5e-13) is 12 orders under the other; a solve that loses it to
/// round-off of the stiff part (about 1e-16 of K) would be wrong in the third digit.
#[test]
fn near_rigid_body_mode_keeps_its_digits() {
    let text = "mass m1 = 1 kg\nmass m2 = 1 kg\n\
                spring ks = 1e-12 N/m between ground and m1\n\
                spring k = 1 N/m between m1 and m2\nanalysis modes\n";
    let out = run(text);
    let w2 = omega2(&out);
    // K = [[1 + 1e-12, -1], [-1, 1]], det K = 1e-12 (the product ks k).
    let (small, big) = two_dof(1.0 + 1e-12, -1.0, 1.0, 1.0, 1.0, 1e-12);
    assert!(rel(w2[0], small) <= 1e-9, "{} vs {small}", w2[0]);
    assert!(rel(w2[1], big) <= 1e-12, "{} vs {big}", w2[1]);
    // Not a rigid-body mode: the model is held, however softly.
    assert!(list(&out, 0, "frequency")[0] > 0.0);
    let names = ["m1", "m2"].map(String::from).to_vec();
    let m = DMatrix::identity(2, 2);
    let k = DMatrix::from_row_slice(2, 2, &[1.0 + 1e-12, -1.0, -1.0, 1.0]);
    check_orthonormal(&m, &k, &shapes(&out, 0, &names, 2), &w2);
}

/// Stiffness ratios of 1e12: a mass on a 1e12 N/m spring to ground carrying another on
/// 1 N/m; and two masses glued by 1e12 N/m on a 1 N/m spring. Modes, and the static
/// deflection under a load (x = F/k + F/k_s: the soft spring's share must not be lost).
#[test]
fn stiffness_ratio_of_1e12() {
    let text = "mass m1 = 1 kg\nmass m2 = 1 kg\n\
                spring ks = 1e12 N/m between ground and m1\n\
                spring k = 1 N/m between m1 and m2\n\
                force F = 1 N on m2\nanalysis modes\nanalysis static\nanalysis flexibility\n";
    let out = run(text);
    let w2 = omega2(&out);
    let (small, big) = two_dof(1e12 + 1.0, -1.0, 1.0, 1.0, 1.0, 1e12);
    assert!(rel(w2[0], small) <= 1e-12, "{} vs {small}", w2[0]);
    assert!(rel(w2[1], big) <= 1e-12, "{} vs {big}", w2[1]);
    let x1 = labelled(&out, 1, "displacement", "m1");
    let x2 = labelled(&out, 1, "displacement", "m2");
    assert!(rel(x1, 1e-12) <= 1e-12, "{x1}");
    assert!(rel(x2, 1.0 + 1e-12) <= 1e-14, "{x2}");
    // K^-1 = [[1/ks, 1/ks], [1/ks, 1/ks + 1/k]]: K is not singular, its eigenvalues are
    // 1e12 apart because its springs are.
    let q = &out.runs[2].quantities;
    assert!(matches!(q.get("exists"), Some(Node::Value { value, .. }) if *value == 1.0));
    let a = q.get("A").expect("A");
    for (r, c, want) in [
        ("m1", "m1", 1e-12),
        ("m1", "m2", 1e-12),
        ("m2", "m2", 1.0 + 1e-12),
    ] {
        let got = entry(a, r, c);
        assert!(rel(got, want) <= 1e-12, "A[{r}][{c}] = {got}, not {want}");
    }

    // Glued: m1 (2 kg) on 1 N/m to ground, m2 (3 kg) on 1e12 N/m to m1. The low mode is the
    // pair as one 5 kg body, w^2 = 1/5 to within 1e-12.
    let text = "mass m1 = 2 kg\nmass m2 = 3 kg\n\
                spring k = 1 N/m between ground and m1\n\
                spring kg = 1e12 N/m between m1 and m2\nanalysis modes\n";
    let out = run(text);
    let w2 = omega2(&out);
    let (small, big) = two_dof(1e12 + 1.0, -1e12, 1e12, 2.0, 3.0, 1e12);
    assert!(rel(w2[0], small) <= 1e-12, "{} vs {small}", w2[0]);
    assert!(rel(w2[1], big) <= 1e-12, "{} vs {big}", w2[1]);
    assert!(rel(small, 0.2) <= 1e-11);
}

/// Metres and radians mixed through a lever arm of 1,000 m: a light pinned bar (J = 1e-3
/// kg times (2000 m)^2 / 12 about its centre) with a spring from its end to a mass. K has entries
/// of 1 N/m, 1,000 N and 1e6 N*m/rad; the frequencies and a static deflection must not
/// depend on that spread.
#[test]
fn metres_and_radians_with_a_long_lever() {
    let text = "mass m = 1 kg\n\
                bar B { mass = 1e-3 kg, length = 2000 m, pivot = 1000 m }\n\
                spring k1 = 1 N/m between B@2000 m and m\n\
                spring k2 = 1 N/m between ground and m\n\
                force F = 1 N on m\nanalysis modes\nanalysis static\n";
    let out = run(text);
    let j = 1e-3 * 2000.0f64.powi(2) / 12.0;
    // Coordinates (x, theta): the spring's deflection is x - 1000 theta.
    let (k11, k12, k22) = (2.0, -1000.0, 1e6);
    // det K = k1 k2 L^2 (the product of the two springs and the arm squared).
    let (small, big) = two_dof(k11, k12, k22, 1.0, j, 1e6);
    let w2 = omega2(&out);
    assert!(rel(w2[0], small) <= 1e-12, "{} vs {small}", w2[0]);
    assert!(rel(w2[1], big) <= 1e-12, "{} vs {big}", w2[1]);
    let names = ["m", "B"].map(String::from).to_vec();
    let m = DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, j]));
    let k = DMatrix::from_row_slice(2, 2, &[k11, k12, k12, k22]);
    check_orthonormal(&m, &k, &shapes(&out, 0, &names, 2), &w2);
    // Static: K x = (1, 0): x = 1 m, theta = 1e-3 rad (the bar turns with the spring
    // unstretched, so only k2 carries the load).
    let x = labelled(&out, 1, "displacement", "m");
    let th = labelled(&out, 1, "displacement", "B");
    assert!(rel(x, 1.0) <= 1e-12, "{x}");
    assert!(rel(th, 1e-3) <= 1e-12, "{th}");
}

/// The fixed-free uniform chain's closed form: n masses m on springs k, the first to
/// ground, w_r^2 = 4 k/m sin^2((2r - 1) pi / (2 (2n + 1))) (Rao, 6.14: the string of beads).
fn chain_w2(n: usize, r: usize) -> f64 {
    let s = ((2 * r - 1) as f64 * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64)).sin();
    4.0 * s * s
}

fn chain_text(n: usize) -> String {
    let mut s = String::with_capacity(n * 64);
    for i in 1..=n {
        let from = if i == 1 {
            "ground".to_string()
        } else {
            format!("m{}", i - 1)
        };
        s += &format!("mass m{i} = 1 kg\nspring k{i} = 1 N/m between {from} and m{i}\n");
    }
    s
}

/// Thousands of coordinates: every mode of a 1,000-mass chain by the dense route, and the
/// lowest ten of a 3,000-mass chain by the sparse route, against the closed form; the
/// static tip deflection of the 3,000-mass chain (n F/k).
#[test]
fn thousands_of_coordinates() {
    let n = 1000;
    let out = run(&(chain_text(n) + "analysis modes\n"));
    let w2 = omega2(&out);
    assert_eq!(w2.len(), n);
    for (r, x) in w2.iter().enumerate() {
        let exact = chain_w2(n, r + 1);
        assert!(rel(*x, exact) <= 1e-9, "mode {}: {x} vs {exact}", r + 1);
    }
    let res = list(&out, 0, "residual");
    assert!(
        res.iter().all(|r| *r < 1e-10),
        "{:?}",
        res.iter().fold(0.0f64, |a, b| a.max(*b))
    );
    // The first 40 shapes M-orthonormal (M = I).
    let names: Vec<String> = (1..=n).map(|i| format!("m{i}")).collect();
    let phi = shapes(&out, 0, &names, 40);
    let orth = phi.transpose() * &phi - DMatrix::identity(40, 40);
    assert!(orth.amax() <= 1e-10, "{}", orth.amax());

    let n = 3000;
    let out = run(&(chain_text(n)
        + &format!("force F = 1 N on m{n}\nanalysis modes {{ count = 10 }}\nanalysis static\n")));
    let w2 = omega2(&out);
    assert_eq!(w2.len(), 10);
    for (r, x) in w2.iter().enumerate() {
        let exact = chain_w2(n, r + 1);
        assert!(rel(*x, exact) <= 1e-9, "mode {}: {x} vs {exact}", r + 1);
    }
    let tip = labelled(&out, 1, "displacement", &format!("m{n}"));
    assert!(rel(tip, n as f64) <= 1e-12, "{tip}");
}
