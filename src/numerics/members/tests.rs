//! Unit tests of `numerics::members`, each against a closed form or an independent computation.

use super::*;
use crate::numerics::dense;
use std::f64::consts::PI;

/// xorshift64*: a deterministic generator for the random tests (Vigna 2016).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    fn log_uniform(&mut self, a: f64, b: f64) -> f64 {
        (a.ln() + (b.ln() - a.ln()) * self.next()).exp()
    }
}

fn beam(ei: f64, mu: f64, l: f64) -> Uniform {
    Uniform::new(MemberKind::Bending, ei, mu, l).unwrap()
}

fn wave(r: f64, mu: f64, l: f64) -> Uniform {
    Uniform::new(MemberKind::Wave, r, mu, l).unwrap()
}

/// omega at which the member's frequency parameter is z.
fn omega_at(m: &Uniform, z: f64) -> f64 {
    match m.kind {
        MemberKind::Wave => z / m.length * (m.rigidity / m.inertia).sqrt(),
        MemberKind::Bending => (z / m.length).powi(2) * (m.rigidity / m.inertia).sqrt(),
    }
}

/// The end matrix made dimensionless: (L^3/EI) T D T, T = diag(1, 1/L, 1, 1/L) for a
/// beam, (L/r) D for a wave member, so that entries of every member are comparable.
fn nondim(m: &Uniform, d: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let n = m.end_dofs();
    let mut out = [[0.0; 4]; 4];
    let l = m.length;
    for i in 0..n {
        for j in 0..n {
            out[i][j] = match m.kind {
                MemberKind::Wave => d[i][j] * l / m.rigidity,
                MemberKind::Bending => {
                    let ti = if i % 2 == 1 { 1.0 / l } else { 1.0 };
                    let tj = if j % 2 == 1 { 1.0 / l } else { 1.0 };
                    d[i][j] * l * l * l / m.rigidity * ti * tj
                }
            };
        }
    }
    out
}

fn max_rel(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> f64 {
    let scale = b.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    let err = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0f64, |s, (x, y)| s.max((x - y).abs()));
    err / scale
}

/// K - omega^2 M of `elements` equal consistent elements, condensed to the member's two
/// end nodes by eliminating the interior nodes one by one (a Riccati sweep: the running
/// 2d x 2d matrix on node 0 and the last node gets the next element, then the shared
/// node is eliminated).
fn condensed_fe(m: &Uniform, omega: f64, elements: usize) -> [[f64; 4]; 4] {
    if m.kind == MemberKind::Wave {
        // Linear elements converge as h^2: Richardson on two meshes leaves O(h^4).
        let coarse = condensed_mesh(m, omega, elements / 2);
        let fine = condensed_mesh(m, omega, elements);
        let mut out = [[0.0; 4]; 4];
        for i in 0..2 {
            for j in 0..2 {
                out[i][j] = (4.0 * fine[i][j] - coarse[i][j]) / 3.0;
            }
        }
        return out;
    }
    condensed_mesh(m, omega, elements)
}

fn condensed_mesh(m: &Uniform, omega: f64, elements: usize) -> [[f64; 4]; 4] {
    let d = m.dofs_per_end();
    let h = m.length / elements as f64;
    let k = fe_stiffness(m, h).unwrap();
    let ms = fe_mass(m, h, MassMatrix::Consistent).unwrap();
    let w2 = omega * omega;
    let mut a = [[0.0; 4]; 4];
    for i in 0..2 * d {
        for j in 0..2 * d {
            a[i][j] = k.get(i, j) - w2 * ms.get(i, j);
        }
    }
    let mut s = a;
    for _ in 1..elements {
        // Blocks of the 3d system on (first node, shared node, new node).
        let n3 = 3 * d;
        let mut big = vec![vec![0.0; n3]; n3];
        for i in 0..2 * d {
            for j in 0..2 * d {
                big[i][j] += s[i][j];
                big[d + i][d + j] += a[i][j];
            }
        }
        // Eliminate the shared node (indices d..2d).
        let mid: Vec<usize> = (d..2 * d).collect();
        let keep: Vec<usize> = (0..d).chain(2 * d..3 * d).collect();
        let inv = if d == 1 {
            vec![vec![1.0 / big[1][1]]]
        } else {
            let (p, q, r, t) = (big[2][2], big[2][3], big[3][2], big[3][3]);
            let det = p * t - q * r;
            vec![vec![t / det, -q / det], vec![-r / det, p / det]]
        };
        let mut next = [[0.0; 4]; 4];
        for (ii, &i) in keep.iter().enumerate() {
            for (jj, &j) in keep.iter().enumerate() {
                let mut v = big[i][j];
                for (x, &p) in mid.iter().enumerate() {
                    for (y, &q) in mid.iter().enumerate() {
                        v -= big[i][p] * inv[x][y] * big[q][j];
                    }
                }
                next[ii][jj] = v;
            }
        }
        s = next;
    }
    s
}

fn sym_count(a: &[Vec<f64>]) -> usize {
    let n = a.len();
    let m = Mat::<f64>::from_fn(n, n, |i, j| a[i][j]);
    symmetric_inertia(&m).unwrap().0
}

/// J(omega) of one member with the DOFs `free` kept (the others clamped), plus a point
/// mass on DOF `mass.0` of mass.1.
fn single_count<'a>(
    m: &'a Uniform,
    free: &[usize],
    mass: Option<(usize, f64)>,
) -> impl FnMut(f64) -> Result<usize, MemberError> + 'a {
    let free = free.to_vec();
    move |omega| {
        let d = dynamic_stiffness(m, omega)?;
        let mut a: Vec<Vec<f64>> = free
            .iter()
            .map(|&i| free.iter().map(|&j| d.get(i, j)).collect())
            .collect();
        if let Some((dof, mm)) = mass {
            if let Some(p) = free.iter().position(|&f| f == dof) {
                a[p][p] -= omega * omega * mm;
            }
        }
        Ok(clamped_count(m, omega)? + sym_count(&a))
    }
}

/// Roots of g on (a, b) by sampling and bisection (the independent reference).
fn roots_of(g: &dyn Fn(f64) -> f64, a: f64, b: f64, samples: usize) -> Vec<f64> {
    crate::numerics::roots::sign_changes(g, a, b, samples)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------- elements

#[test]
fn element_patch_tests() {
    for (m, nulls) in [(wave(3.0, 2.0, 1.0), 1), (beam(5.0, 0.7, 1.0), 2)] {
        for l in [0.01, 0.3, 2.0, 40.0] {
            let k = fe_stiffness(&m, l).unwrap();
            let n = k.size();
            let km = k.to_faer();
            for i in 0..n {
                for j in 0..n {
                    assert_eq!(k[(i, j)], k[(j, i)]);
                }
            }
            // Eigenvalues made dimensionless so that a null one is ~1e-16 of the rest.
            let (ev, _) = dense::symmetric_eigen(&km).unwrap();
            let top = ev[n - 1];
            let zero = ev.iter().filter(|e| e.abs() <= 1e-12 * top).count();
            assert_eq!(zero, nulls, "{:?} l = {l}: {ev:?}", m.kind);
            assert!(ev.iter().all(|&e| e > -1e-12 * top));
            // The null space is the rigid motion: translation (and rotation).
            let mut rigid = vec![[1.0, 1.0, 0.0, 0.0]];
            if m.kind == MemberKind::Bending {
                rigid = vec![[1.0, 0.0, 1.0, 0.0], [0.0, 1.0, l, 1.0]];
            }
            for x in &rigid {
                let kx = k.apply(x);
                let scale = top * x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                assert!(kx.iter().all(|v| v.abs() <= 1e-14 * scale), "{kx:?}");
            }
            let mc = fe_mass(&m, l, MassMatrix::Consistent).unwrap();
            let (ev, _) = dense::symmetric_eigen(&mc.to_faer()).unwrap();
            assert!(ev[0] > 0.0, "consistent mass {ev:?}");
            let ml = fe_mass(&m, l, MassMatrix::Lumped).unwrap();
            let (ev, _) = dense::symmetric_eigen(&ml.to_faer()).unwrap();
            let zeros = ev.iter().filter(|&&e| e == 0.0).count();
            assert_eq!(zeros, if n == 4 { 2 } else { 0 });
            assert!(ev.iter().all(|&e| e >= 0.0));
            // Either mass holds the element's mass mu l under a rigid translation.
            let t = if n == 4 {
                [1.0, 0.0, 1.0, 0.0]
            } else {
                [1.0, 1.0, 0.0, 0.0]
            };
            for mm in [mc, ml] {
                let mt = mm.apply(&t);
                let total: f64 = (0..n).map(|i| t[i] * mt[i]).sum();
                assert!(rel(total, m.inertia * l) < 1e-14);
            }
        }
    }
}

#[test]
fn strain_form_equals_the_stiffness_and_kills_rigid_motion() {
    let mut rng = Rng(7);
    for _ in 0..200 {
        let ei = rng.log_uniform(1e-2, 1e9);
        let l = rng.log_uniform(1e-2, 1e2);
        let m = beam(ei, 1.0, 10.0);
        let x = [
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0) / l,
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0) / l,
        ];
        let k = fe_stiffness(&m, l).unwrap();
        let kx = k.apply(&x);
        let sx = apply_stiffness(&m, l, &x);
        let scale = ei / (l * l * l) * 12.0;
        for i in 0..4 {
            let unit = if i % 2 == 1 { l } else { 1.0 };
            assert!(
                (kx[i] - sx[i]).abs() <= 1e-13 * scale * unit,
                "{kx:?} {sx:?}"
            );
        }
        let u: f64 = (0..4).map(|i| x[i] * kx[i]).sum::<f64>() * 0.5;
        let size: f64 = (0..4).map(|i| (x[i] * kx[i]).abs()).sum();
        assert!((strain_energy(&m, l, &x) - u).abs() <= 1e-14 * size);
        // A rigid motion: the strains are round-off of (w2 - w1)/l only.
        let (w0, phi) = (rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0) / l);
        let r = [w0, phi, w0 + phi * l, phi];
        let (a, s) = beam_strains(l, &r);
        assert_eq!(a, 0.0);
        assert!(s.abs() <= 4.0 * f64::EPSILON * (phi.abs() + w0.abs() / l));
        let f = apply_stiffness(&m, l, &r);
        let bound = ei / l * 12.0 * s.abs() / l.min(1.0) * (1.0 + 1e-15);
        assert!(f.iter().all(|v| v.abs() <= bound + 1e-300), "{f:?}");
    }
    // Exactly representable rigid motion: exactly zero forces.
    let m = beam(2.0, 1.0, 1.0);
    let r = [0.25, 3.0, 1.75, 3.0];
    assert_eq!(apply_stiffness(&m, 0.5, &r), [0.0; 4]);
    let w = wave(2.0, 1.0, 1.0);
    assert_eq!(apply_stiffness(&w, 0.5, &[1.5, 1.5, 0.0, 0.0]), [0.0; 4]);
    let f = apply_stiffness(&w, 0.5, &[1.0, 0.0, 0.0, 0.0]);
    assert_eq!(f, [4.0, -4.0, 0.0, 0.0]);
}

#[test]
fn interpolation_reproduces_nodes_and_cubics() {
    let l = 0.7;
    // A cubic is represented exactly: w = 1 + 2x - 3x^2 + 0.5x^3.
    let w = |x: f64| 1.0 + 2.0 * x - 3.0 * x * x + 0.5 * x * x * x;
    let dw = |x: f64| 2.0 - 6.0 * x + 1.5 * x * x;
    let nodal = [w(0.0), dw(0.0), w(l), dw(l)];
    for i in 0..=10 {
        let xi = i as f64 / 10.0;
        let (v, s) = hermite(l, &nodal, xi);
        assert!((v - w(xi * l)).abs() < 1e-14);
        assert!((s - dw(xi * l)).abs() < 1e-13);
    }
    let (u, du) = wave_interp(2.0, &[1.0, 3.0], 0.25);
    assert_eq!((u, du), (1.5, 1.0));
}

// ---------------------------------------------------------------- dynamic stiffness

#[test]
fn series_and_closed_form_agree_where_both_hold() {
    // The two evaluations of the same entries: the series to lambda = 1, the scaled
    // closed form from there; where both are valid they must agree to the cancellation
    // of the closed form, ~eps 6/lambda^4.
    for lambda in [0.3f64, 0.6, 0.9, 1.0] {
        let (ns, ds) = beam_parts(lambda);
        let e = (-lambda).exp();
        let (s, c) = lambda.sin_cos();
        let (ch, sh) = (lambda.cosh(), lambda.sinh());
        let l2 = lambda * lambda;
        let l3 = l2 * lambda;
        let delta = 1.0 - c * ch;
        let closed = [
            l3 * (c * sh + s * ch) / delta,
            l2 * s * sh / delta,
            -l3 * (sh + s) / delta,
            l2 * (ch - c) / delta,
            lambda * (s * ch - c * sh) / delta,
            lambda * (sh - s) / delta,
        ];
        let tol = 20.0 * f64::EPSILON * 6.0 / lambda.powi(4);
        for i in 0..6 {
            assert!(rel(ns[i] / ds, closed[i]) < tol, "{lambda} {i}");
        }
        let _ = e;
    }
}

#[test]
fn dynamic_stiffness_is_continuous_across_the_series_switch() {
    // The two branches evaluated at the switch itself: the jump a caller can see.
    let (ns, ds) = beam_parts_series(SERIES_LIMIT);
    let (nc, dc) = beam_parts_scaled(SERIES_LIMIT);
    for i in 0..6 {
        assert!(rel(ns[i] / ds, nc[i] / dc) < 1e-13, "entry {i}");
    }
    for m in [
        beam(3.0, 2.0, 1.3),
        beam(1e9, 1e-3, 1e-2),
        beam(1e-2, 1e3, 1e2),
    ] {
        let w = omega_at(&m, SERIES_LIMIT);
        let z = m.frequency_parameter(w).unwrap();
        let ends = [0.3, -1.1 / m.length, 0.8, 0.4 / m.length];
        for x in [0.0, 0.2, 0.5, 0.77, 1.0] {
            let x = x * m.length;
            let a = beam_field_series(&m, w, z, &ends, x).unwrap();
            let b = beam_field_basis(w, z, m.length, &ends, x).unwrap();
            assert!((a.0 - b.0).abs() < 1e-13, "{a:?} {b:?}");
            assert!((a.1 - b.1).abs() * m.length < 1e-12, "{a:?} {b:?}");
        }
        // And through the public function on either side.
        let below = dynamic_stiffness(&m, omega_at(&m, SERIES_LIMIT * (1.0 - 1e-12))).unwrap();
        let above = dynamic_stiffness(&m, omega_at(&m, SERIES_LIMIT * (1.0 + 1e-12))).unwrap();
        let err = max_rel(&nondim(&m, below.rows()), &nondim(&m, above.rows()));
        assert!(err < 1e-10, "{err}");
    }
}

#[test]
fn static_limit_is_the_element_stiffness() {
    for m in [
        wave(3.0, 2.0, 1.3),
        beam(3.0, 2.0, 1.3),
        beam(1e9, 1e-3, 1e-2),
    ] {
        let k = fe_stiffness(&m, m.length).unwrap();
        let d0 = dynamic_stiffness(&m, 0.0).unwrap();
        assert!(max_rel(d0.rows(), k.rows()) < 4.0 * f64::EPSILON);
        // Small omega: D = K - omega^2 M_consistent + O(omega^4) (the consistent mass is
        // the first term of the dynamic stiffness's expansion, Przemieniecki 1968).
        let mc = fe_mass(&m, m.length, MassMatrix::Consistent).unwrap();
        for z in [1e-8, 1e-4, 1e-2] {
            let w = omega_at(&m, z);
            let d = dynamic_stiffness(&m, w).unwrap();
            let mut want = [[0.0; 4]; 4];
            for (i, row) in want.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = k.get(i, j) - w * w * mc.get(i, j);
                }
            }
            let err = max_rel(d.rows(), &want);
            // The next term is O(z^8) for a beam, O(z^4) for a wave member, relative.
            let next = if m.kind == MemberKind::Bending {
                z.powi(8)
            } else {
                z.powi(4)
            };
            assert!(err < 1e-15 + next, "z {z}: {err}");
        }
    }
}

#[test]
fn wave_dynamic_stiffness_is_the_closed_form() {
    let m = wave(7.0, 0.5, 2.5);
    let c = (7.0f64 / 0.5).sqrt();
    for z in [0.1, 1.0, 2.9, 4.0, 50.3, 1e3 + 0.5] {
        let w = z * c / 2.5;
        let k = w / c;
        let d = dynamic_stiffness(&m, w).unwrap();
        let g = 7.0 * k / (k * 2.5).sin();
        assert!(
            // k L recomputed from omega differs from the member's z by an ulp or
            // two, which cos z near zero (z = 1000.5) magnifies to ~1e-12.
            rel(d[(0, 0)], g * (k * 2.5).cos()) < 1e-10,
            "z {z}: {} {}",
            d[(0, 0)],
            g * (k * 2.5).cos()
        );
        assert!(rel(d[(1, 1)], g * (k * 2.5).cos()) < 1e-10);
        assert!(rel(d[(0, 1)], -g) < 1e-12);
        assert_eq!(d[(0, 1)], d[(1, 0)]);
    }
}

#[test]
fn dynamic_stiffness_equals_a_condensed_fine_mesh() {
    // 400 Hermite elements (errors ~ (bL/400)^4), 4000 linear ones (~ (kL/4000)^2/12).
    let cases = [
        (beam(3.0, 2.0, 1.3), vec![0.5, 2.0, 3.3, 6.0, 9.0, 12.5]),
        (wave(3.0, 2.0, 1.3), vec![0.5, 2.0, 4.0, 7.5, 11.0]),
    ];
    for (m, zs) in cases {
        for z in zs {
            let w = omega_at(&m, z);
            let d = dynamic_stiffness(&m, w).unwrap();
            let elements = if m.kind == MemberKind::Bending {
                400
            } else {
                4000
            };
            let fe = condensed_fe(&m, w, elements);
            let err = max_rel(&nondim(&m, &fe), &nondim(&m, d.rows()));
            assert!(err < 1e-5, "{:?} z {z}: {err}", m.kind);
        }
    }
}

#[test]
fn large_beta_l_neither_overflows_nor_loses_the_closed_form() {
    let m = beam(2.0, 3.0, 1.0);
    for z in [20.0, 100.0, 200.0, 500.0] {
        let w = omega_at(&m, z);
        let d = dynamic_stiffness(&m, w).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                assert!(d[(i, j)].is_finite());
                assert_eq!(d[(i, j)], d[(j, i)]);
            }
        }
        if z <= 200.0 {
            // The unscaled closed form is still within f64 here.
            let (s, c) = z.sin_cos();
            let (ch, sh) = (z.cosh(), z.sinh());
            let delta = 1.0 - c * ch;
            let g = 2.0;
            let d11 = g * z.powi(3) * (c * sh + s * ch) / delta;
            let d13 = -g * z.powi(3) * (sh + s) / delta;
            let d22 = g * z * (s * ch - c * sh) / delta;
            let d14 = g * z * z * (ch - c) / delta;
            assert!(rel(d[(0, 0)], d11) < 1e-12, "{z}");
            assert!(rel(d[(0, 2)], d13) < 1e-12, "{z}");
            assert!(rel(d[(1, 1)], d22) < 1e-12, "{z}");
            assert!(rel(d[(0, 3)], d14) < 1e-12, "{z}");
        }
    }
    // omega so large that beta L is still finite but beta^3 L^3 EI / L^3 is not.
    let huge = dynamic_stiffness(&beam(1e9, 1e-3, 1e2), 1e300);
    assert_eq!(huge, Err(MemberError::Overflow));
    assert!(clamped_count(&beam(1e9, 1e-3, 1e2), 1e300).is_ok());
}

#[test]
fn random_members_symmetric_static_limit_and_fe_agreement() {
    let mut rng = Rng(0x5eed);
    for case in 0..60 {
        let kind = if case % 2 == 0 {
            MemberKind::Bending
        } else {
            MemberKind::Wave
        };
        let m = Uniform::new(
            kind,
            rng.log_uniform(1e-2, 1e9),
            rng.log_uniform(1e-3, 1e3),
            rng.log_uniform(1e-2, 1e2),
        )
        .unwrap();
        // A frequency parameter away from the clamped poles (where both the exact and
        // the FE matrix blow up and their difference means nothing).
        let z = loop {
            let z = rng.uniform(0.01, 12.0);
            let near_pole = match kind {
                MemberKind::Wave => ((z / PI).round() * PI - z).abs() < 0.2,
                MemberKind::Bending => {
                    z > 4.0 && (((z / PI) - 0.5).round() * PI + 0.5 * PI - z).abs() < 0.2
                }
            };
            if !near_pole {
                break z;
            }
        };
        let w = omega_at(&m, z);
        let d = dynamic_stiffness(&m, w).unwrap();
        let n = m.end_dofs();
        for i in 0..n {
            for j in 0..n {
                assert_eq!(d[(i, j)], d[(j, i)]);
            }
        }
        let k = fe_stiffness(&m, m.length).unwrap();
        let d_small = dynamic_stiffness(&m, w * 1e-9).unwrap();
        assert!(max_rel(d_small.rows(), k.rows()) < 1e-12, "case {case}");
        let elements = if kind == MemberKind::Bending {
            400
        } else {
            4000
        };
        let fe = condensed_fe(&m, w, elements);
        let err = max_rel(&nondim(&m, &fe), &nondim(&m, d.rows()));
        assert!(err < 1e-5, "case {case} {m:?} z {z}: {err}");
    }
}

// ---------------------------------------------------------------- counts and roots

#[test]
fn clamped_count_matches_the_frequency_equation() {
    // cos bL cosh bL = 1, scaled by 2 e^-bL so that it stays O(1): 2e - c (1 + e^2).
    let g = |z: f64| {
        let e = (-z).exp();
        2.0 * e - z.cos() * (1.0 + e * e)
    };
    let roots: Vec<f64> = roots_of(&g, 0.5, 210.0, 200_000);
    assert!(rel(roots[0], 4.730040744862704) < 1e-12);
    assert!(rel(roots[1], 7.853204624095838) < 1e-12);
    let m = beam(2.0, 3.0, 1.7);
    let mut rng = Rng(99);
    for _ in 0..3000 {
        let z = rng.uniform(0.0, 205.0);
        if roots.iter().any(|r| (r - z).abs() < 1e-9 * r) {
            continue;
        }
        let want = roots.iter().filter(|&&r| r < z).count();
        assert_eq!(clamped_count(&m, omega_at(&m, z)).unwrap(), want, "z {z}");
    }
    // Beyond the table: the count grows as bL/pi with no overflow.
    let big = clamped_count(&m, omega_at(&m, 1e4)).unwrap();
    assert!(big.abs_diff((1e4 / PI) as usize) <= 1);
    // Wave: n pi c / L, an exact multiple not counted.
    let w = wave(1.0, 1.0, PI);
    for n in 1..6usize {
        let z = w.frequency_parameter(n as f64).unwrap();
        if z / PI == n as f64 {
            assert_eq!(clamped_count(&w, n as f64).unwrap(), n - 1);
        }
        assert_eq!(clamped_count(&w, n as f64 + 1e-9).unwrap(), n);
        assert_eq!(clamped_count(&w, n as f64 - 1e-9).unwrap(), n - 1);
    }
    assert_eq!(clamped_count(&w, 0.0).unwrap(), 0);
}

#[test]
fn wittrick_williams_driver_on_a_known_count() {
    let roots = [0.5, 1.0, 2.0, 2.0, 3.5, 10.0, 10.0, 10.0, 1e3];
    let evaluations = std::cell::Cell::new(0usize);
    let count = |w: f64| -> Result<usize, ()> {
        evaluations.set(evaluations.get() + 1);
        Ok(roots.iter().filter(|&&r| r < w).count())
    };
    for hint in [1e-6, 1.0, 7.0, 1e6] {
        evaluations.set(0);
        let found = wittrick_williams_roots(count, roots.len(), hint, 1e-12).unwrap();
        assert_eq!(found.len(), roots.len());
        for (f, r) in found.iter().zip(&roots) {
            assert!(rel(*f, *r) < 2e-12, "{found:?}");
        }
        // A naive bisection would spend ~40 per root plus the doublings.
        assert!(
            evaluations.get() < 40 * roots.len(),
            "{}",
            evaluations.get()
        );
    }
    // A count that never reaches n.
    let capped =
        |w: f64| -> Result<usize, ()> { Ok(roots.iter().filter(|&&r| r < w).count().min(3)) };
    assert!(matches!(
        wittrick_williams_roots(capped, 5, 1.0, 1e-12),
        Err(RootsError::NoBracket { count: 3, .. })
    ));
    // The count's own error comes back.
    let failing = |_: f64| -> Result<usize, &'static str> { Err("no") };
    assert_eq!(
        wittrick_williams_roots(failing, 2, 1.0, 1e-12),
        Err(RootsError::Count("no"))
    );
    assert_eq!(wittrick_williams_roots(count, 0, 1.0, 1e-12), Ok(vec![]));
}

/// omega for each beta L of a beam.
fn beam_omegas(m: &Uniform, zs: &[f64]) -> Vec<f64> {
    zs.iter().map(|&z| omega_at(m, z)).collect()
}

#[test]
fn single_beam_frequencies() {
    let m = beam(2.0, 3.0, 1.7);
    let hint = omega_at(&m, 1.0);
    // Cantilever: clamp (w1, theta1). 1 + cos cosh = 0.
    let g = |z: f64| 1.0 + z.cos() * z.cosh();
    let exact = roots_of(&g, 0.5, 12.0, 10_000);
    let found = wittrick_williams_roots(single_count(&m, &[2, 3], None), 3, hint, 1e-12).unwrap();
    for ((f, z), printed) in found.iter().zip(&exact).zip([1.875104, 4.694091, 7.854757]) {
        assert!(rel(*f, omega_at(&m, *z)) < 1e-11, "{found:?}");
        assert!(rel(*z, printed) < 1e-6);
    }
    // Pinned-pinned: w1 = w2 = 0, slopes free: n pi.
    let found = wittrick_williams_roots(single_count(&m, &[1, 3], None), 4, hint, 1e-12).unwrap();
    let want = beam_omegas(&m, &[PI, 2.0 * PI, 3.0 * PI, 4.0 * PI]);
    for (f, w) in found.iter().zip(&want) {
        assert!(rel(*f, *w) < 1e-11, "{found:?}");
    }
    // Free-free: two rigid-body zeros, then the clamped-clamped values.
    let found =
        wittrick_williams_roots(single_count(&m, &[0, 1, 2, 3], None), 4, hint, 1e-12).unwrap();
    let want = beam_omegas(&m, &[4.730040744862704, 7.853204624095838]);
    assert!(
        found[0] < 1e-6 * want[0] && found[1] < 1e-6 * want[0],
        "{found:?}"
    );
    assert!(
        // A free-free root is a pole of the member's D (cos cosh = 1 for both), where
        // the count changes through D ~ R / Delta: its sign is resolved only to
        // sqrt(eps) there. (In a model the member is cut into pieces, whose poles lie
        // far above the first modes.)
        rel(found[2], want[0]) < 1e-7 && rel(found[3], want[1]) < 1e-7,
        "{found:?} {want:?}"
    );
    // Cantilever with a tip mass equal to the beam's mass, r = 1:
    // 1 + cos cosh + r z (cos sinh - sin cosh) = 0 (Blevins 1979, table 8-8).
    let tip = m.inertia * m.length;
    let g = |z: f64| 1.0 + z.cos() * z.cosh() + z * (z.cos() * z.sinh() - z.sin() * z.cosh());
    let exact = roots_of(&g, 0.5, 9.0, 10_000);
    let found =
        wittrick_williams_roots(single_count(&m, &[2, 3], Some((2, tip))), 3, hint, 1e-12).unwrap();
    for ((f, z), printed) in found.iter().zip(&exact).zip([1.2479, 4.0311, 7.1341]) {
        assert!(rel(*f, omega_at(&m, *z)) < 1e-11, "{found:?} {exact:?}");
        assert!(rel(*z, printed) < 1e-4);
    }
}

#[test]
fn fixed_free_rod_frequencies() {
    let m = wave(2.1e11 * 1e-4, 7850.0 * 1e-4, 3.0);
    let c = m.wave_speed().unwrap();
    let found = wittrick_williams_roots(single_count(&m, &[1], None), 5, 1.0, 1e-12).unwrap();
    for (i, f) in found.iter().enumerate() {
        let want = (2 * i + 1) as f64 * PI / 2.0 * c / 3.0;
        assert!(rel(*f, want) < 1e-11, "{found:?}");
    }
}

/// Dense K and M of a cantilever chain of members (node 0 clamped), `per` consistent
/// elements per member, plus spring-mass absorbers (k, m) on the w of nodes given.
fn chain_fe(
    members: &[Uniform],
    per: usize,
    absorbers: &[(usize, f64, f64)],
) -> (Mat<f64>, Mat<f64>) {
    let d = members[0].dofs_per_end();
    let nodes = members.len() * per; // free nodes 1..=nodes
    let n = nodes * d + absorbers.len();
    let mut k = Mat::<f64>::zeros(n, n);
    let mut mm = Mat::<f64>::zeros(n, n);
    for (mi, mem) in members.iter().enumerate() {
        let h = mem.length / per as f64;
        let ke = fe_stiffness(mem, h).unwrap();
        let me = fe_mass(mem, h, MassMatrix::Consistent).unwrap();
        for e in 0..per {
            let first = mi * per + e; // node index of the element's first node
            for a in 0..2 * d {
                for b in 0..2 * d {
                    let na = first + a / d;
                    let nb = first + b / d;
                    if na == 0 || nb == 0 {
                        continue;
                    }
                    let (i, j) = ((na - 1) * d + a % d, (nb - 1) * d + b % d);
                    k[(i, j)] += ke.get(a, b);
                    mm[(i, j)] += me.get(a, b);
                }
            }
        }
    }
    for (ai, &(node, ka, ma)) in absorbers.iter().enumerate() {
        let i = (node * per - 1) * d;
        let j = nodes * d + ai;
        k[(i, i)] += ka;
        k[(j, j)] += ka;
        k[(i, j)] -= ka;
        k[(j, i)] -= ka;
        mm[(j, j)] += ma;
    }
    (k, mm)
}

/// The W-W count of the same chain from the members' dynamic stiffness (one node per
/// member end).
fn chain_count(
    members: &[Uniform],
    absorbers: &[(usize, f64, f64)],
    omega: f64,
) -> Result<usize, String> {
    let d = members[0].dofs_per_end();
    let nodes = members.len();
    let n = nodes * d + absorbers.len();
    let mut a = Mat::<f64>::zeros(n, n);
    let mut j0 = 0;
    for (mi, mem) in members.iter().enumerate() {
        let dm = dynamic_stiffness(mem, omega).map_err(|e| e.to_string())?;
        j0 += clamped_count(mem, omega).map_err(|e| e.to_string())?;
        for p in 0..2 * d {
            for q in 0..2 * d {
                let (np, nq) = (mi + p / d, mi + q / d);
                if np == 0 || nq == 0 {
                    continue;
                }
                a[((np - 1) * d + p % d, (nq - 1) * d + q % d)] += dm.get(p, q);
            }
        }
    }
    for (ai, &(node, ka, ma)) in absorbers.iter().enumerate() {
        let i = (node - 1) * d;
        let j = nodes * d + ai;
        a[(i, i)] += ka;
        a[(j, j)] += ka - omega * omega * ma;
        a[(i, j)] -= ka;
        a[(j, i)] -= ka;
    }
    let (neg, _, _) = symmetric_inertia(&a).map_err(|e| e.to_string())?;
    Ok(j0 + neg)
}

/// The lowest `count` FE frequencies at two meshes, Richardson-extrapolated for the
/// h^4 convergence of Hermite (and of the h^2 of linear) elements.
fn fe_reference(
    members: &[Uniform],
    per: usize,
    absorbers: &[(usize, f64, f64)],
    count: usize,
) -> Vec<f64> {
    let order = if members[0].kind == MemberKind::Bending {
        4
    } else {
        2
    };
    // Each eigenvalue as the Rayleigh quotient of its vector: the dense solve's own
    // eigenvalues of these stiff pencils (cond K ~ n^4) are good to about 1e-6 only,
    // their quotients to the square of the vectors' error.
    let solve = |per: usize| -> Vec<f64> {
        let (k, m) = chain_fe(members, per, absorbers);
        let (_, v) = dense::generalized_symmetric(&k, &m).unwrap();
        (0..count)
            .map(|c| {
                let x = v.col(c);
                let kx = &k * x;
                let mx = &m * x;
                let (mut num, mut den) = (0.0, 0.0);
                for i in 0..x.nrows() {
                    num += x[i] * kx[i];
                    den += x[i] * mx[i];
                }
                (num / den).sqrt()
            })
            .collect()
    };
    let coarse = solve(per);
    let fine = solve(2 * per);
    let r = 2f64.powi(order);
    coarse
        .iter()
        .zip(&fine)
        .map(|(c, f)| (r * f - c) / (r - 1.0))
        .collect()
}

#[test]
fn two_different_beams_against_a_fine_mesh() {
    let members = [beam(1.0, 1.0, 1.0), beam(0.3, 2.0, 0.7)];
    let reference = fe_reference(&members, 40, &[], 6);
    let found = wittrick_williams_roots(|w| chain_count(&members, &[], w), 6, 1.0, 1e-12).unwrap();
    for (f, r) in found.iter().zip(&reference) {
        // The reference is a dense FE solve of a pencil with cond K ~ 1e9 at 80
        // elements a member: good to ~1e-7 (a finer mesh only adds round-off).
        assert!(rel(*f, *r) < 1e-6, "{found:?}\n{reference:?}");
    }
}

#[test]
fn twenty_member_chain_with_absorbers_timed() {
    // A cantilever of 20 beam members (properties varying along it) carrying a
    // spring-mass absorber at every node: 40 + 20 = 60 DOFs.
    let members: Vec<Uniform> = (0..20)
        .map(|i| {
            beam(
                1.0 + 0.05 * i as f64,
                1.0 + 0.02 * i as f64,
                0.05 + 0.001 * i as f64,
            )
        })
        .collect();
    let absorbers: Vec<(usize, f64, f64)> = (1..=20).map(|i| (i, 50.0 + i as f64, 0.01)).collect();
    let start = std::time::Instant::now();
    let evaluations = std::cell::Cell::new(0usize);
    let found = wittrick_williams_roots(
        |w| {
            evaluations.set(evaluations.get() + 1);
            chain_count(&members, &absorbers, w)
        },
        10,
        1.0,
        1e-12,
    )
    .unwrap();
    let elapsed = start.elapsed();
    println!(
        "20 members + 20 absorbers (60 DOF), 10 frequencies: {:.3} ms, {} counts",
        elapsed.as_secs_f64() * 1e3,
        evaluations.get()
    );
    let reference = fe_reference(&members, 4, &absorbers, 10);
    for (f, r) in found.iter().zip(&reference) {
        // Elements of 1.25 cm under a 0.01 kg absorber: the dense FE reference's pencil
        // has cond ~ 1e12 and is good to a few 1e-6 only. (The roots were checked
        // against an independent FE solve in LAPACK at 8 elements a member: within
        // 1e-7 for every mode listed.)
        assert!(rel(*f, *r) < 1e-5, "{found:?}\n{reference:?}");
    }
}

// ---------------------------------------------------------------- fields

#[test]
fn field_meets_the_end_values() {
    for m in [
        beam(3.0, 2.0, 1.3),
        beam(1e9, 1e-3, 1e-2),
        wave(3.0, 2.0, 1.3),
    ] {
        let ends4 = [0.3, -1.1 / m.length, 0.8, 0.4 / m.length];
        let ends = &ends4[..m.end_dofs()];
        for z in [0.0, 0.2, 0.99, 1.01, 3.0, 10.0, 50.3, 200.0] {
            let w = omega_at(&m, z);
            let (a0, s0) = field(&m, w, ends, 0.0).unwrap();
            let (a1, s1) = field(&m, w, ends, m.length).unwrap();
            let l = m.length;
            // Slopes are compared in units of 1/L, with bL the amplification of the
            // basis' derivative.
            let tol = 1e-12 * (1.0 + z);
            if m.kind == MemberKind::Bending {
                assert!((a0 - ends[0]).abs() < tol, "z {z}: {a0}");
                assert!((s0 - ends[1]).abs() * l < tol * (1.0 + z), "z {z}: {s0}");
                assert!((a1 - ends[2]).abs() < tol, "z {z}: {a1}");
                assert!((s1 - ends[3]).abs() * l < tol * (1.0 + z), "z {z}: {s1}");
            } else {
                assert!((a0 - ends[0]).abs() < tol && (a1 - ends[1]).abs() < tol);
                let _ = (s0, s1);
            }
        }
    }
}

#[test]
fn static_field_is_the_element_shape() {
    let m = beam(3.0, 2.0, 1.3);
    let ends = [0.3, -1.1, 0.8, 0.4];
    for x in [0.0, 0.4, 1.0, 1.3] {
        assert_eq!(
            field(&m, 0.0, &ends, x).unwrap(),
            hermite(1.3, &ends, x / 1.3)
        );
        // A tiny omega is the cubic plus O((bL)^4).
        let (w, s) = field(&m, omega_at(&m, 1e-5), &ends, x).unwrap();
        let (hw, hs) = hermite(1.3, &ends, x / 1.3);
        assert!((w - hw).abs() < 1e-14 && (s - hs).abs() < 1e-13, "{x}");
    }
    let w = wave(3.0, 2.0, 1.3);
    let (u, du) = field(&w, 0.0, &[1.0, 3.0], 0.65).unwrap();
    assert!((u - 2.0).abs() < 1e-15 && (du - 2.0 / 1.3).abs() < 1e-15);
}

#[test]
fn field_equals_a_fine_mesh_harmonic_solution() {
    // Prescribed end values, the interior solved from (K - omega^2 M) x = 0 on 200
    // Hermite elements (nodal error ~ (bL/200)^4).
    let m = beam(3.0, 2.0, 1.3);
    let ends = [0.3, -1.1, 0.8, 0.4];
    let per = 200;
    let h = m.length / per as f64;
    let ke = fe_stiffness(&m, h).unwrap();
    let me = fe_mass(&m, h, MassMatrix::Consistent).unwrap();
    for z in [0.5, 2.5, 6.0, 9.4] {
        let w = omega_at(&m, z);
        let n = 2 * (per + 1);
        let mut a = Mat::<f64>::zeros(n, n);
        for e in 0..per {
            for p in 0..4 {
                for q in 0..4 {
                    a[(2 * e + p, 2 * e + q)] += ke.get(p, q) - w * w * me.get(p, q);
                }
            }
        }
        let fixed = [0, 1, n - 2, n - 1];
        let free: Vec<usize> = (2..n - 2).collect();
        let af = Mat::<f64>::from_fn(free.len(), free.len(), |i, j| a[(free[i], free[j])]);
        let rhs = Mat::<f64>::from_fn(free.len(), 1, |i, _| {
            -fixed
                .iter()
                .zip(&ends)
                .map(|(&f, v)| a[(free[i], f)] * v)
                .sum::<f64>()
        });
        use faer::linalg::solvers::Solve;
        let x = af.partial_piv_lu().solve(&rhs);
        let mut nodal = vec![0.0; n];
        for (i, &f) in free.iter().enumerate() {
            nodal[f] = x[(i, 0)];
        }
        for (&f, v) in fixed.iter().zip(&ends) {
            nodal[f] = *v;
        }
        let scale = nodal.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for e in [1, 37, 100, 163, 199] {
            for xi in [0.0, 0.5] {
                let el = [
                    nodal[2 * e],
                    nodal[2 * e + 1],
                    nodal[2 * e + 2],
                    nodal[2 * e + 3],
                ];
                let (fw, fs) = hermite(h, &el, xi);
                let x = (e as f64 + xi) * h;
                let (ew, es) = field(&m, w, &ends, x).unwrap();
                assert!((fw - ew).abs() < 1e-6 * scale, "z {z} x {x}: {fw} {ew}");
                assert!(
                    (fs - es).abs() * m.length < 1e-5 * scale * (1.0 + z),
                    "z {z} x {x}"
                );
            }
        }
    }
    // Wave: the closed form itself.
    let m = wave(3.0, 2.0, 1.3);
    let k = 4.0 / 1.3;
    let w = k * m.wave_speed().unwrap();
    for x in [0.0, 0.3, 0.9, 1.3] {
        let (u, du) = field(&m, w, &[0.5, -0.25], x).unwrap();
        let s = (k * 1.3).sin();
        let want = (0.5 * (k * (1.3 - x)).sin() - 0.25 * (k * x).sin()) / s;
        let dwant = k * (-0.5 * (k * (1.3 - x)).cos() - 0.25 * (k * x).cos()) / s;
        assert!((u - want).abs() < 1e-14 && (du - dwant).abs() < 1e-13);
    }
}

// ---------------------------------------------------------------- errors

#[test]
fn invalid_input_is_an_error() {
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(Uniform::new(MemberKind::Bending, bad, 1.0, 1.0).is_err());
        assert!(Uniform::new(MemberKind::Wave, 1.0, bad, 1.0).is_err());
        assert!(Uniform::new(MemberKind::Wave, 1.0, 1.0, bad).is_err());
        let m = Uniform {
            kind: MemberKind::Bending,
            rigidity: 1.0,
            inertia: 1.0,
            length: bad,
        };
        assert!(dynamic_stiffness(&m, 1.0).is_err());
        assert!(fe_stiffness(&beam(1.0, 1.0, 1.0), bad).is_err());
        assert!(fe_mass(&beam(1.0, 1.0, 1.0), bad, MassMatrix::Lumped).is_err());
    }
    let m = beam(1.0, 1.0, 1.0);
    for w in [-1.0, f64::NAN, f64::INFINITY] {
        assert!(dynamic_stiffness(&m, w).is_err());
        assert!(clamped_count(&m, w).is_err());
        assert!(field(&m, w, &[0.0; 4], 0.5).is_err());
    }
    assert_eq!(
        field(&m, 1.0, &[0.0; 2], 0.5),
        Err(MemberError::BadEnds {
            expected: 4,
            found: 2
        })
    );
    assert_eq!(
        field(&m, 1.0, &[0.0; 4], 1.5),
        Err(MemberError::BadPosition(1.5))
    );
    // Next to a pole: large and finite.
    let w = wave(1.0, 1.0, 1.0);
    let d = dynamic_stiffness(&w, PI * (1.0 + 1e-12)).unwrap();
    assert!(d[(0, 1)].abs() > 1e11 && d[(0, 1)].is_finite());
}

// ---------------------------------------------------------------- inertia

#[test]
fn inertia_of_small_cases() {
    let m = |rows: &[&[f64]]| Mat::<f64>::from_fn(rows.len(), rows.len(), |i, j| rows[i][j]);
    assert_eq!(
        symmetric_inertia(&m(&[&[0.0, 1.0], &[1.0, 0.0]])).unwrap(),
        (1, 0, 1)
    );
    assert_eq!(
        symmetric_inertia(&m(&[&[0.0, 0.0], &[0.0, 0.0]])).unwrap(),
        (0, 2, 0)
    );
    assert_eq!(
        symmetric_inertia(&m(&[
            &[1e9, 0.0, 0.0],
            &[0.0, -1e-9, 0.0],
            &[0.0, 0.0, 1e-2]
        ]))
        .unwrap(),
        (1, 0, 2)
    );
    // Rank one, x x^T with x = (1, 2, 3): one positive, two zero.
    let x = [1.0, 2.0, 3.0];
    let r1 = Mat::<f64>::from_fn(3, 3, |i, j| x[i] * x[j]);
    assert_eq!(symmetric_inertia(&r1).unwrap(), (0, 2, 1));
    assert_eq!(
        symmetric_inertia(&Mat::<f64>::zeros(0, 0)).unwrap(),
        (0, 0, 0)
    );
    let mut bad = Mat::<f64>::identity(2, 2);
    bad[(1, 0)] = f64::NAN;
    assert_eq!(symmetric_inertia(&bad), Err(InertiaError::NotFinite));
    assert!(matches!(
        symmetric_inertia(&Mat::<f64>::zeros(2, 3)),
        Err(InertiaError::NotSquare { .. })
    ));
}

#[test]
fn inertia_matches_the_eigenvalues_of_random_matrices() {
    let mut rng = Rng(12345);
    for case in 0..300 {
        let n = 1 + case % 40;
        // A random orthogonal Q (the eigenvectors of a random symmetric matrix) and chosen
        // eigenvalues: exact zeros (made ~1e-16 by the rounding of Q diag Q^T), both signs,
        // magnitudes 1e-3..1e3.
        let r = Mat::<f64>::from_fn(n, n, |_, _| rng.uniform(-1.0, 1.0));
        let s = &r + r.transpose();
        let (_, q) = dense::symmetric_eigen(&s).unwrap();
        let lams: Vec<f64> = (0..n)
            .map(|_| {
                let u = rng.next();
                if case % 3 == 0 && u < 0.3 {
                    0.0
                } else {
                    let mag = rng.log_uniform(1e-3, 1e3);
                    if u < 0.65 {
                        -mag
                    } else {
                        mag
                    }
                }
            })
            .collect();
        let a = Mat::<f64>::from_fn(n, n, |i, j| {
            (0..n).map(|k| q[(i, k)] * lams[k] * q[(j, k)]).sum::<f64>()
        });
        let a = Mat::<f64>::from_fn(n, n, |i, j| 0.5 * (a[(i, j)] + a[(j, i)]));
        let (ev, _) = dense::symmetric_eigen(&a).unwrap();
        let tol = 1e-9 * 1e3;
        let want = (
            ev.iter().filter(|&&e| e < -tol).count(),
            ev.iter().filter(|&&e| e.abs() <= tol).count(),
            ev.iter().filter(|&&e| e > tol).count(),
        );
        let want_exact = (
            lams.iter().filter(|&&e| e < 0.0).count(),
            lams.iter().filter(|&&e| e == 0.0).count(),
            lams.iter().filter(|&&e| e > 0.0).count(),
        );
        assert_eq!(want, want_exact, "case {case}");
        let got = symmetric_inertia(&a).unwrap();
        if want_exact.1 == 0 {
            assert_eq!(got, want, "case {case} n {n}");
        } else {
            // A rounded zero eigenvalue is zero or of either sign; never a wrong count
            // of the definite ones.
            assert!(
                got.0 >= want.0 && got.2 >= want.2,
                "case {case}: {got:?} {want:?}"
            );
            assert!(
                got.0 <= want.0 + want.1 && got.2 <= want.2 + want.1,
                "case {case}"
            );
        }
    }
}
