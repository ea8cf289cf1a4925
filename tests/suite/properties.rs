//! Property tests (issue 15): random valid models — chains, trees and mechanisms (a pinned
//! bar and a geared pair of disks coupled to masses) — written as .vib text and run through
//! the real pipeline (`driver::run_source`). Every reference is computed here, from the
//! model's description, not from vib's output: M and K assembled by hand from the
//! elements, a dense generalized eigen-solve (Cholesky of M, then nalgebra's symmetric
//! eigen-solver), a dense complex solve of Z(w) X = F, and the modal closed form of a free
//! vibration.
//!
//! The seed is fixed, so a failure is reproducible (proptest shrinks it to a small model
//! and prints it); the case counts keep the whole file to seconds in a debug build.

use nalgebra::{Complex, DMatrix, DVector};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use vib::analysis::Node;
use vib::driver::{run_source, Options, Outcome};

// ---------------------------------------------------------------------------------------
// The model description and its text

/// A port, as a linear form on the reference coordinates (`Spec::coords`).
#[derive(Clone, Debug)]
enum Port {
    Ground,
    /// Mass i.
    Mass(usize),
    /// The point of the bar at this distance from its end 0 (a translation).
    BarAt(f64),
    /// The point of disk 1 at this radius (a translation).
    DiskAt(f64),
}

#[derive(Clone, Debug)]
struct Bar {
    mass: f64,
    length: f64,
    pivot: f64,
    /// A torsional spring from ground to the bar's rotation (N*m/rad).
    torsion: f64,
}

#[derive(Clone, Debug)]
struct Disks {
    j1: f64,
    j2: f64,
    /// Speed of disk 1 over speed of disk 2: theta_2 = -theta_1 / ratio.
    ratio: f64,
    /// Torsional springs from ground to each disk (N*m/rad).
    t1: f64,
    t2: f64,
}

#[derive(Clone, Debug)]
struct Spec {
    masses: Vec<f64>,
    /// Translational springs (N/m) between two ports.
    springs: Vec<(Port, Port, f64)>,
    /// Translational dampers (N*s/m) between two ports.
    dampers: Vec<(Port, Port, f64)>,
    bar: Option<Bar>,
    disks: Option<Disks>,
}

/// How a description is written: the element names' prefix, the order of the statements,
/// and SI or US customary units.
#[derive(Clone, Debug, Default)]
struct Style {
    prefix: String,
    /// A permutation of the statements (identity when empty).
    order: Vec<usize>,
    us: bool,
}

// The US customary units' factors to SI (units/table.rs): lbm and in are exact by
// definition, lbf = 0.45359237 kg * 9.80665 m/s^2.
const LBM: f64 = 0.45359237;
const INCH: f64 = 0.0254;
const LBF: f64 = 4.4482216152605;

impl Spec {
    /// The reference coordinates: the masses, then the bar's rotation, then disk 1's (disk
    /// 2 is eliminated by the gear).
    fn coords(&self, prefix: &str) -> Vec<String> {
        let mut c: Vec<String> = (0..self.masses.len())
            .map(|i| format!("{prefix}m{}", i + 1))
            .collect();
        if self.bar.is_some() {
            c.push(format!("{prefix}B"));
        }
        if self.disks.is_some() {
            c.push(format!("{prefix}d1"));
        }
        c
    }
    fn n(&self) -> usize {
        self.coords("").len()
    }
    fn bar_index(&self) -> usize {
        self.masses.len()
    }
    fn disk_index(&self) -> usize {
        self.masses.len() + usize::from(self.bar.is_some())
    }
    /// The port's displacement as a row on the reference coordinates.
    fn form(&self, p: &Port) -> DVector<f64> {
        let mut a = DVector::zeros(self.n());
        match p {
            Port::Ground => {}
            Port::Mass(i) => a[*i] = 1.0,
            // A point of a pinned bar moves (x - pivot) theta.
            Port::BarAt(x) => a[self.bar_index()] = x - self.bar.as_ref().map_or(0.0, |b| b.pivot),
            Port::DiskAt(r) => a[self.disk_index()] = *r,
        }
        a
    }
    /// M, C and K assembled by hand: each element's energy as value * a a^T on its
    /// deflection row a (Lagrange's equations of a linear system).
    fn matrices(&self) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let n = self.n();
        let mut m = DMatrix::zeros(n, n);
        let mut c = DMatrix::zeros(n, n);
        let mut k = DMatrix::zeros(n, n);
        for (i, mi) in self.masses.iter().enumerate() {
            m[(i, i)] = *mi;
        }
        for (p, q, v) in &self.springs {
            let a = self.form(q) - self.form(p);
            k += &a * a.transpose() * *v;
        }
        for (p, q, v) in &self.dampers {
            let a = self.form(q) - self.form(p);
            c += &a * a.transpose() * *v;
        }
        if let Some(b) = &self.bar {
            let i = self.bar_index();
            // A uniform bar about its pivot: m L^2/12 + m (L/2 - p)^2 (parallel axes).
            m[(i, i)] =
                b.mass * b.length * b.length / 12.0 + b.mass * (b.length / 2.0 - b.pivot).powi(2);
            k[(i, i)] += b.torsion;
        }
        if let Some(d) = &self.disks {
            let i = self.disk_index();
            // theta_2 = -theta_1 / ratio: disk 2's inertia and spring reflected by 1/ratio^2.
            m[(i, i)] = d.j1 + d.j2 / (d.ratio * d.ratio);
            k[(i, i)] += d.t1 + d.t2 / (d.ratio * d.ratio);
        }
        (m, c, k)
    }

    /// The statements of the model (without analyses), one per line.
    fn statements(&self, st: &Style) -> Vec<String> {
        let p = &st.prefix;
        let num = |x: f64| format!("{x:e}");
        let mass = |x: f64| {
            if st.us {
                format!("{} lbm", num(x / LBM))
            } else {
                format!("{} kg", num(x))
            }
        };
        let length = |x: f64| {
            if st.us {
                format!("{} in", num(x / INCH))
            } else {
                format!("{} m", num(x))
            }
        };
        let inertia = |x: f64| {
            if st.us {
                format!("{} lbm*in^2", num(x / (LBM * INCH * INCH)))
            } else {
                format!("{} kg*m^2", num(x))
            }
        };
        let stiffness = |x: f64| {
            if st.us {
                format!("{} lbf/in", num(x / (LBF / INCH)))
            } else {
                format!("{} N/m", num(x))
            }
        };
        let torsion = |x: f64| {
            if st.us {
                format!("{} lbf*in/rad", num(x / (LBF * INCH)))
            } else {
                format!("{} N*m/rad", num(x))
            }
        };
        let damping = |x: f64| {
            if st.us {
                format!("{} lbf*s/in", num(x / (LBF / INCH)))
            } else {
                format!("{} N*s/m", num(x))
            }
        };
        let port = |q: &Port| match q {
            Port::Ground => "ground".to_string(),
            Port::Mass(i) => format!("{p}m{}", i + 1),
            Port::BarAt(x) => format!("{p}B@{}", length(*x)),
            Port::DiskAt(r) => format!("{p}d1@{}", length(*r)),
        };
        let mut s = Vec::new();
        for (i, m) in self.masses.iter().enumerate() {
            s.push(format!("mass {p}m{} = {}", i + 1, mass(*m)));
        }
        for (i, (a, b, k)) in self.springs.iter().enumerate() {
            s.push(format!(
                "spring {p}k{} = {} between {} and {}",
                i + 1,
                stiffness(*k),
                port(a),
                port(b)
            ));
        }
        for (i, (a, b, c)) in self.dampers.iter().enumerate() {
            s.push(format!(
                "damper {p}c{} = {} between {} and {}",
                i + 1,
                damping(*c),
                port(a),
                port(b)
            ));
        }
        if let Some(b) = &self.bar {
            s.push(format!(
                "bar {p}B {{ mass = {}, length = {}, pivot = {} }}",
                mass(b.mass),
                length(b.length),
                length(b.pivot)
            ));
            s.push(format!(
                "spring {p}tb = {} between ground and {p}B",
                torsion(b.torsion)
            ));
        }
        if let Some(d) = &self.disks {
            s.push(format!("disk {p}d1 = {}", inertia(d.j1)));
            s.push(format!("disk {p}d2 = {}", inertia(d.j2)));
            s.push(format!(
                "spring {p}t1 = {} between ground and {p}d1",
                torsion(d.t1)
            ));
            s.push(format!(
                "spring {p}t2 = {} between ground and {p}d2",
                torsion(d.t2)
            ));
            s.push(format!(
                "gear {p}gr between {p}d1 and {p}d2 {{ ratio = {} }}",
                num(d.ratio)
            ));
        }
        if !st.order.is_empty() {
            s = st.order.iter().map(|&i| s[i % s.len()].clone()).collect();
        }
        s
    }

    fn text(&self, st: &Style, analyses: &str) -> String {
        let mut t = self.statements(st).join("\n");
        t.push('\n');
        t.push_str(analyses);
        t
    }
}

// ---------------------------------------------------------------------------------------
// Generators

fn stiff() -> impl Strategy<Value = f64> {
    10.0..1000.0f64
}

fn heavy() -> impl Strategy<Value = f64> {
    0.5..5.0f64
}

/// A chain: m1 on a spring to ground, each next mass on a spring to the one before, and
/// (sometimes) the last one held to ground too.
fn chain() -> impl Strategy<Value = Spec> {
    (1usize..=6)
        .prop_flat_map(|n| {
            (
                prop::collection::vec(heavy(), n),
                prop::collection::vec(stiff(), n),
                prop::option::of(stiff()),
            )
        })
        .prop_map(|(masses, ks, end)| {
            let n = masses.len();
            let mut springs: Vec<(Port, Port, f64)> = (0..n)
                .map(|i| {
                    let from = if i == 0 {
                        Port::Ground
                    } else {
                        Port::Mass(i - 1)
                    };
                    (from, Port::Mass(i), ks[i])
                })
                .collect();
            if let Some(k) = end {
                springs.push((Port::Mass(n - 1), Port::Ground, k));
            }
            Spec {
                masses,
                springs,
                dampers: Vec::new(),
                bar: None,
                disks: None,
            }
        })
}

/// A tree: m1 on a spring to ground, every other mass hung from a random earlier one (or
/// from ground), and a few extra springs closing loops.
fn tree() -> impl Strategy<Value = Spec> {
    (2usize..=7)
        .prop_flat_map(|n| {
            (
                prop::collection::vec(heavy(), n),
                prop::collection::vec((0.0..1.0f64, stiff()), n),
                prop::collection::vec((0usize..8, 0usize..8, stiff()), 0..3),
            )
        })
        .prop_map(|(masses, parents, extra)| {
            let n = masses.len();
            let mut springs = Vec::new();
            for (i, (u, k)) in parents.iter().enumerate() {
                // Parent 0 is ground; i is mass i - 1.
                let parent = (u * (i + 1) as f64) as usize;
                let from = if parent == 0 {
                    Port::Ground
                } else {
                    Port::Mass(parent - 1)
                };
                springs.push((from, Port::Mass(i), *k));
            }
            for (a, b, k) in extra {
                let (a, b) = (a % n, b % n);
                if a != b {
                    springs.push((Port::Mass(a), Port::Mass(b), k));
                }
            }
            Spec {
                masses,
                springs,
                dampers: Vec::new(),
                bar: None,
                disks: None,
            }
        })
}

/// A mechanism: one to three masses, a pinned bar with springs from points along it to
/// the masses (lever arms), and a geared pair of disks, one with a spring from a point of
/// its rim to a mass. Every mass is also held to ground.
fn mechanism() -> impl Strategy<Value = Spec> {
    (1usize..=3)
        .prop_flat_map(|n| {
            (
                prop::collection::vec((heavy(), stiff()), n),
                (heavy(), 0.5..3.0f64, 0.0..1.0f64, stiff()),
                prop::collection::vec((0.0..1.0f64, 0usize..3, stiff()), 1..4),
                (0.05..0.5f64, 0.05..0.5f64, 0.5..4.0f64, stiff(), stiff()),
                (0.05..0.5f64, 0usize..3, stiff()),
            )
        })
        .prop_map(
            |(ms, (bm, len, piv, bt), arms, (j1, j2, ratio, t1, t2), rim)| {
                let n = ms.len();
                let masses: Vec<f64> = ms.iter().map(|x| x.0).collect();
                let mut springs: Vec<(Port, Port, f64)> = ms
                    .iter()
                    .enumerate()
                    .map(|(i, x)| (Port::Ground, Port::Mass(i), x.1))
                    .collect();
                for (x, i, k) in arms {
                    springs.push((Port::BarAt(x * len), Port::Mass(i % n), k));
                }
                springs.push((Port::DiskAt(rim.0), Port::Mass(rim.1 % n), rim.2));
                Spec {
                    masses,
                    springs,
                    dampers: Vec::new(),
                    bar: Some(Bar {
                        mass: bm,
                        length: len,
                        pivot: piv * len,
                        torsion: bt,
                    }),
                    disks: Some(Disks {
                        j1,
                        j2,
                        ratio,
                        t1,
                        t2,
                    }),
                }
            },
        )
}

fn any_model() -> impl Strategy<Value = Spec> {
    prop_oneof![chain(), tree(), mechanism()]
}

/// A model with dampers: between random masses and from a mass to ground.
fn damped() -> impl Strategy<Value = Spec> {
    (
        any_model(),
        prop::collection::vec((0usize..8, 0usize..8, 0.1..5.0f64), 1..4),
    )
        .prop_map(|(mut s, ds)| {
            let n = s.masses.len();
            for (a, b, c) in ds {
                // A damper from a mass to itself is no element: ground instead.
                let (a, b) = (a % (n + 1), b % n);
                let from = if a == n || a == b {
                    Port::Ground
                } else {
                    Port::Mass(a)
                };
                let to = Port::Mass(b);
                s.dampers.push((from, to, c));
            }
            s
        })
}

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x00f0_55ed),
        failure_persistence: None,
        ..Config::default()
    }
}

// ---------------------------------------------------------------------------------------
// Running models and reading results

fn run(text: &str) -> Outcome {
    let out = run_source("property.vib", text, None, &Options::default());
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

/// The values of a list quantity (`frequency`, `real`, ...) of run `run`.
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

/// A labelled quantity (`amplitude`, `in_phase`) at one label.
fn at(node: &Node, label: &str) -> f64 {
    match node {
        Node::List {
            items,
            labels: Some(l),
        } => {
            let i = l
                .iter()
                .position(|x| x == label)
                .unwrap_or_else(|| panic!("no {label} in {l:?}"));
            match &items[i] {
                Node::Value { value, .. } => *value,
                other => panic!("{other:?}"),
            }
        }
        other => panic!("{other:?}"),
    }
}

/// Row `i` (0-based) of a matrix quantity, by column label.
fn row(node: &Node, i: usize, labels: &[String]) -> DVector<f64> {
    if let Node::List { items, .. } = node {
        // A list of labelled lists (a transient's states at the requested times).
        return DVector::from_iterator(labels.len(), labels.iter().map(|l| at(&items[i], l)));
    }
    let Node::Matrix { cols, .. } = node else {
        panic!("not a matrix")
    };
    let r = node.row(i).expect("row");
    DVector::from_iterator(
        labels.len(),
        labels.iter().map(|l| {
            let j = cols
                .iter()
                .position(|c| c == l)
                .unwrap_or_else(|| panic!("no {l} in {cols:?}"));
            r[j]
        }),
    )
}

/// vib's assembled M, C or K in the reference coordinates' order (found by name).
fn assembled(out: &Outcome, t: &vib::assembly::Triplets, names: &[String]) -> DMatrix<f64> {
    let a = out.assembled.as_ref().expect("assembled");
    let pos: Vec<usize> = a
        .dofs
        .iter()
        .map(|d| {
            names
                .iter()
                .position(|x| *x == d.name)
                .unwrap_or_else(|| panic!("coordinate {} not in {names:?}", d.name))
        })
        .collect();
    assert_eq!(pos.len(), names.len());
    let mut m = DMatrix::zeros(names.len(), names.len());
    for &(i, j, v) in &t.entries {
        m[(pos[i as usize], pos[j as usize])] += v;
    }
    m
}

/// The reference eigen-solution of K phi = lambda M phi: M = L L^T, the symmetric
/// L^-1 K L^-T by nalgebra's symmetric QR, phi = L^-T y (so Phi^T M Phi = I). Ascending.
fn eigen(m: &DMatrix<f64>, k: &DMatrix<f64>) -> (Vec<f64>, DMatrix<f64>) {
    let l = m.clone().cholesky().expect("M positive definite").l();
    let li = l.clone().try_inverse().expect("L invertible");
    let a = &li * k * li.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let e = a.symmetric_eigen();
    let mut idx: Vec<usize> = (0..e.eigenvalues.len()).collect();
    idx.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
    let lam: Vec<f64> = idx.iter().map(|&i| e.eigenvalues[i]).collect();
    let phi = li.transpose() * e.eigenvectors.select_columns(&idx);
    (lam, phi)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

// ---------------------------------------------------------------------------------------
// The properties

proptest! {
    #![proptest_config(config(48))]

    /// M and K as vib assembles them are the hand-assembled ones; symmetric, M positive
    /// definite, K positive semidefinite. Every eigenpair satisfies K phi = w^2 M phi, the
    /// shapes are M-orthonormal, and the frequencies are the reference solve's.
    #[test]
    fn matrices_and_eigenpairs(spec in any_model()) {
        let names = spec.coords("");
        let out = run(&spec.text(&Style::default(), "analysis modes\n"));
        let (m, _, k) = spec.matrices();
        let a = out.assembled.as_ref().expect("assembled");
        let (vm, vk) = (assembled(&out, &a.m, &names), assembled(&out, &a.k, &names));
        let (sm, sk) = (max_abs(&m), max_abs(&k));
        prop_assert!(max_abs(&(&vm - &m)) <= 1e-12 * sm, "M {vm} vs {m}");
        prop_assert!(max_abs(&(&vk - &k)) <= 1e-12 * sk, "K {vk} vs {k}");
        prop_assert!(max_abs(&(&vm - vm.transpose())) <= 1e-14 * sm);
        prop_assert!(max_abs(&(&vk - vk.transpose())) <= 1e-14 * sk);
        let mev = vm.clone().symmetric_eigen().eigenvalues;
        let kev = vk.clone().symmetric_eigen().eigenvalues;
        prop_assert!(mev.iter().all(|&x| x > 0.0), "M eigenvalues {mev}");
        prop_assert!(kev.iter().all(|&x| x >= -1e-12 * sk), "K eigenvalues {kev}");

        let (lam, _) = eigen(&m, &k);
        let w = list(&out, 0, "frequency");
        let shapes = out.runs[0].quantities.get("shape").expect("shapes");
        prop_assert_eq!(w.len(), names.len());
        let mut phi = DMatrix::zeros(names.len(), names.len());
        for (r, wr) in w.iter().enumerate() {
            prop_assert!(rel(wr * wr, lam[r]) <= 1e-9, "w^2 {} vs {}", wr * wr, lam[r]);
            let p = row(shapes, r, &names);
            let res = &k * &p - &m * &p * (wr * wr);
            prop_assert!(
                res.norm() <= 1e-9 * (k.norm() * p.norm()),
                "mode {}: residual {} of {}", r + 1, res.norm(), k.norm() * p.norm()
            );
            phi.set_column(r, &p);
        }
        let orth = phi.transpose() * &m * &phi - DMatrix::identity(names.len(), names.len());
        prop_assert!(max_abs(&orth) <= 1e-10, "Phi^T M Phi - I = {orth}");
    }

    /// The frequencies do not depend on the statements' order, the elements' names, or on
    /// whether the model is written in SI or in US customary units (lbm, in, lbf): the
    /// same to 1e-12 relative.
    #[test]
    fn invariant_under_order_names_and_units(
        spec in any_model(),
        keys in prop::collection::vec(any::<u32>(), 40),
    ) {
        let base = list(&run(&spec.text(&Style::default(), "analysis modes\n")), 0, "frequency");
        let count = spec.statements(&Style::default()).len();
        let mut order: Vec<usize> = (0..count).collect();
        order.sort_by_key(|&i| keys[i % keys.len()].wrapping_mul(i as u32 + 1));
        let styles = [
            Style { order, ..Style::default() },
            Style { prefix: "renamed_".into(), ..Style::default() },
            Style { us: true, ..Style::default() },
        ];
        for st in &styles {
            let text = spec.text(st, "analysis modes\n");
            let w = list(&run(&text), 0, "frequency");
            prop_assert_eq!(w.len(), base.len());
            for (a, b) in w.iter().zip(&base) {
                prop_assert!(rel(*a, *b) <= 1e-12, "{st:?}: {a} vs {b}\n{text}");
            }
        }
    }

    /// `harmonic` at one frequency is the direct complex solve (K - w^2 M + i w C) X = F of
    /// the hand-assembled matrices: x = Im(X e^{i w t}) = in_phase sin(w t) + quadrature
    /// cos(w t).
    #[test]
    fn harmonic_is_the_direct_complex_solve(
        spec in damped(),
        on in 0usize..8,
        w in 0.1..40.0f64,
        f0 in 0.1..10.0f64,
    ) {
        let names = spec.coords("");
        let target = on % spec.masses.len();
        let text = spec.text(
            &Style::default(),
            &format!(
                "force F = harmonic(amplitude = {f0:e} N, frequency = {w:e} rad/s) on m{}\n\
                 analysis harmonic\n",
                target + 1
            ),
        );
        let out = run(&text);
        let (m, c, k) = spec.matrices();
        let n = names.len();
        let z = DMatrix::from_fn(n, n, |i, j| {
            Complex::new(k[(i, j)] - w * w * m[(i, j)], w * c[(i, j)])
        });
        let mut f = DVector::from_element(n, Complex::new(0.0, 0.0));
        f[target] = Complex::new(f0, 0.0);
        let x = z.lu().solve(&f).expect("Z(w) invertible");
        let scale = x.iter().fold(0.0f64, |a, v| a.max(v.norm()));
        let q = &out.runs[0].quantities;
        let (ip, qu) = (q.get("in_phase").expect("in_phase"), q.get("quadrature").expect("quadrature"));
        for (i, name) in names.iter().enumerate() {
            let (re, im) = (at(ip, name), at(qu, name));
            prop_assert!(
                (re - x[i].re).abs() <= 1e-9 * scale && (im - x[i].im).abs() <= 1e-9 * scale,
                "{name}: {re} + {im} i vs {}\n{text}", x[i]
            );
        }
    }

    /// FRF by modal superposition equals the direct solve at every grid point, on an
    /// undamped-mode basis with Rayleigh (proportional) damping.
    #[test]
    fn frf_modal_equals_direct(
        spec in any_model(),
        on in 0usize..8,
        out_at in 0usize..8,
        alpha in 0.01..0.5f64,
        beta in 1e-4..5e-3f64,
    ) {
        let n = spec.masses.len();
        let (input, output) = (on % n + 1, out_at % n + 1);
        let analyses = |method: &str| format!(
            "damping {{ alpha = {alpha:e} 1/s, beta = {beta:e} s }}\n\
             force F = 1 N on m{input}\n\
             analysis frf {{ input = F, output = m{output}, from = 0.2 rad/s, \
             to = 60 rad/s, points = 40, method = {method} }}\n"
        );
        let modal = run(&spec.text(&Style::default(), &analyses("modal")));
        let direct = run(&spec.text(&Style::default(), &analyses("direct")));
        let (fm, fd) = (list(&modal, 0, "frequency"), list(&direct, 0, "frequency"));
        prop_assert_eq!(&fm, &fd);
        let (rm, im) = (list(&modal, 0, "real"), list(&modal, 0, "imag"));
        let (rd, id) = (list(&direct, 0, "real"), list(&direct, 0, "imag"));
        // An output the input does not reach has H = 0 exactly by the direct solve and
        // round-off of the modal sum: the floor is the compliance of the stiffest spring
        // (1/1000 m/N), the size of a mode's share.
        let scale = rd.iter().chain(&id).fold(1e-3f64, |a, v| a.max(v.abs()));
        for i in 0..fm.len() {
            prop_assert!(
                (rm[i] - rd[i]).abs() <= 1e-9 * scale && (im[i] - id[i]).abs() <= 1e-9 * scale,
                "at {} rad/s: {} + {} i vs {} + {} i", fm[i], rm[i], im[i], rd[i], id[i]
            );
        }
    }
}

proptest! {
    #![proptest_config(config(16))]

    /// `transient { method = exact }` of a free vibration from initial conditions equals the
    /// modal closed form: with Rayleigh damping C = alpha M + beta K each mode is a damped
    /// oscillator, zeta_r = alpha/(2 w_r) + beta w_r/2, and
    /// q_r(t) = e^{-zeta w t} (q0 cos(w_d t) + (v0 + zeta w q0)/w_d sin(w_d t))
    /// (Rao, Mechanical Vibrations, 2.6.2), q0 = phi_r^T M x0, v0 = phi_r^T M v0.
    #[test]
    fn transient_exact_is_the_modal_closed_form(
        spec in any_model(),
        damped in any::<bool>(),
        alpha in 0.0..0.2f64,
        beta in 0.0..1e-3f64,
        x0 in prop::collection::vec(-0.01..0.01f64, 3),
        v0 in prop::collection::vec(-0.1..0.1f64, 3),
    ) {
        let names = spec.coords("");
        let n = spec.masses.len();
        let (alpha, beta) = if damped { (alpha, beta) } else { (0.0, 0.0) };
        let (m, _, k) = spec.matrices();
        let (lam, phi) = eigen(&m, &k);
        let w_min = lam[0].sqrt();
        let times = [0.3 / w_min, 1.7 / w_min, 4.0 / w_min];
        let mut text = String::new();
        if damped {
            text += &format!("damping {{ alpha = {alpha:e} 1/s, beta = {beta:e} s }}\n");
        }
        let mut xs = DVector::zeros(names.len());
        let mut vs = DVector::zeros(names.len());
        for i in 0..n.min(3) {
            xs[i] = x0[i];
            vs[i] = v0[i];
            text += &format!(
                "initial m{} {{ displacement = {:e} m, velocity = {:e} m/s }}\n",
                i + 1, x0[i], v0[i]
            );
        }
        text += &format!(
            "analysis transient {{ until = {:e} s, times = [{:e} s, {:e} s, {:e} s], method = exact }}\n",
            times[2], times[0], times[1], times[2]
        );
        let out = run(&spec.text(&Style::default(), &text));
        let disp = out.runs[0].quantities.get("displacement").expect("displacement");
        let q0 = phi.transpose() * &m * &xs;
        let qv = phi.transpose() * &m * &vs;
        let scale = xs.amax().max(vs.amax() / w_min).max(1e-12);
        for (j, &t) in times.iter().enumerate() {
            let mut x = DVector::zeros(names.len());
            for r in 0..names.len() {
                let w = lam[r].sqrt();
                let z = alpha / (2.0 * w) + beta * w / 2.0;
                prop_assume!(z < 1.0);
                let wd = w * (1.0 - z * z).sqrt();
                let q = (-z * w * t).exp()
                    * (q0[r] * (wd * t).cos() + (qv[r] + z * w * q0[r]) / wd * (wd * t).sin());
                x += phi.column(r) * q;
            }
            let got = row(disp, j, &names);
            prop_assert!(
                (&got - &x).amax() <= 1e-8 * scale,
                "t = {t}: {got} vs {x}"
            );
        }
    }
}
