//! The trapezoidal rule on the convolution integral of one DOF (the textbook's scheme).

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

/// The trapezoidal rule on the convolution integral of one DOF:
/// x_j = x_free(t_j) + sum_i alpha_i h_i F(t_i) g(t_j - t_i), alpha = 1/2 at the ends,
/// g(t) = e^(-zeta w t) sin(w_d t) / (m w_d) (SP 4.26). O(n^2), as the textbook's.
#[allow(clippy::too_many_arguments)]
pub(super) fn trapezoid(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
) {
    let (mm, cc, kk) = (m[(0, 0)], c[(0, 0)], k[(0, 0)]);
    let free = free_response(mm, cc, kk, x0[0], v0[0], Dim::LENGTH);
    let wn = (kk / mm).sqrt();
    let zeta = cc / (2.0 * (kk * mm).sqrt());
    let g = |t: f64| -> f64 {
        if zeta < 1.0 {
            let wd = wn * (1.0 - zeta * zeta).sqrt();
            (-zeta * wn * t).exp() * (wd * t).sin() / (mm * wd)
        } else {
            let s = wn * (zeta * zeta - 1.0).sqrt();
            if s == 0.0 {
                t * (-wn * t).exp() / mm
            } else {
                (-zeta * wn * t).exp() * (s * t).sinh() / (mm * s)
            }
        }
    };
    let gd = |t: f64| -> f64 {
        let h = 1e-7 * t.abs().max(1e-6);
        (g(t + h) - g((t - h).max(0.0))) / (t + h - (t - h).max(0.0))
    };
    let forces: Vec<f64> = grid.iter().map(|&t| inputs.force(t)[0]).collect();
    // A jump (dx, dv) at t_j superposes the free motion that starts from it.
    let jumps: Vec<(f64, FreeResponse)> = inputs
        .jumps
        .iter()
        .map(|j| {
            (
                j.t,
                free_response(mm, cc, kk, j.dx[0], j.dv[0], Dim::LENGTH),
            )
        })
        .collect();
    for (j, &tj) in grid.iter().enumerate() {
        let mut x = free.at(tj);
        let mut v = free.velocity(tj);
        for i in 0..=j {
            let w = if j == 0 {
                0.0
            } else if i == 0 {
                0.5 * (grid[1] - grid[0])
            } else if i == j {
                0.5 * (grid[j] - grid[j - 1])
            } else {
                0.5 * (grid[i + 1] - grid[i - 1])
            };
            x += w * forces[i] * g(tj - grid[i]);
            v += w * forces[i] * gd(tj - grid[i]);
        }
        for (ti, r) in &jumps {
            if *ti <= tj {
                x += r.at(tj - ti);
                v += r.velocity(tj - ti);
            }
        }
        let a = (forces[j] - cc * v - kk * x) / mm;
        rec.record(tj, &[x], &[v], &[a]);
    }
}
