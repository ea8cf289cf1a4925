//! The explicit classroom schemes: RK4 and Euler (the textbook's Table 4.3 scheme).

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

pub(super) fn minv_of(m: &Mat<f64>) -> Result<Mat<f64>, String> {
    let n = m.nrows();
    let llt = m
        .llt(Side::Lower)
        .map_err(|_| "the mass matrix is singular".to_string())?;
    Ok(llt.solve(Mat::<f64>::identity(n, n)))
}

pub(super) fn accel(
    minv: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    f: &[f64],
    x: &[f64],
    v: &[f64],
) -> Vec<f64> {
    let n = x.len();
    let r: Vec<f64> = (0..n)
        .map(|i| {
            f[i] - (0..n)
                .map(|j| c[(i, j)] * v[j] + k[(i, j)] * x[j])
                .sum::<f64>()
        })
        .collect();
    (0..n)
        .map(|i| (0..n).map(|j| minv[(i, j)] * r[j]).sum())
        .collect()
}

#[allow(clippy::too_many_arguments)]
pub(super) fn explicit(
    m: &Mat<f64>,
    c: &Mat<f64>,
    k: &Mat<f64>,
    inputs: &Inputs,
    grid: &[f64],
    x0: &[f64],
    v0: &[f64],
    rec: &mut Recorder,
    rk4: bool,
) -> Result<(), String> {
    let n = x0.len();
    let minv = minv_of(m)?;
    let mut x = x0.to_vec();
    let mut v = v0.to_vec();
    let eps = 1e-12 * grid.last().copied().unwrap_or(1.0).abs().max(1e-300);
    let kick = |x: &mut Vec<f64>, v: &mut Vec<f64>, t: f64, rec: &mut Recorder| {
        if let Some(j) = jump_now(inputs, t, eps) {
            rec.before_jump(x, v);
            for i in 0..n {
                x[i] += j.dx[i];
                v[i] += j.dv[i];
            }
        }
    };
    kick(&mut x, &mut v, grid[0], rec);
    {
        let a0 = accel(&minv, c, k, &inputs.force(grid[0]), &x, &v);
        rec.record(grid[0], &x, &v, &a0);
    }
    let add = |a: &[f64], b: &[f64], s: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| x + s * y).collect()
    };
    for w in grid.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        let h = t1 - t0;
        if rk4 {
            // Classical Runge-Kutta on (x, v), the force taken at t, t + h/2 and t + h.
            let fm = inputs.force(t0 + 0.5 * h);
            let k1x = v.clone();
            let k1v = accel(&minv, c, k, &inputs.force_after(t0, h), &x, &v);
            let x2 = add(&x, &k1x, 0.5 * h);
            let v2 = add(&v, &k1v, 0.5 * h);
            let k2x = v2.clone();
            let k2v = accel(&minv, c, k, &fm, &x2, &v2);
            let x3 = add(&x, &k2x, 0.5 * h);
            let v3 = add(&v, &k2v, 0.5 * h);
            let k3x = v3.clone();
            let k3v = accel(&minv, c, k, &fm, &x3, &v3);
            let x4 = add(&x, &k3x, h);
            let v4 = add(&v, &k3v, h);
            let k4x = v4.clone();
            let k4v = accel(&minv, c, k, &inputs.force_before(t1, h), &x4, &v4);
            for i in 0..n {
                x[i] += h / 6.0 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
                v[i] += h / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
            }
        } else {
            // Forward Euler: x_{i+1} = x_i + h v_i, v_{i+1} = v_i + h a_i (Table 4.3).
            let a = accel(&minv, c, k, &inputs.force_after(t0, h), &x, &v);
            for i in 0..n {
                x[i] += h * v[i];
                v[i] += h * a[i];
            }
        }
        kick(&mut x, &mut v, t1, rec);
        let an = accel(&minv, c, k, &inputs.force(t1), &x, &v);
        rec.record(t1, &x, &v, &an);
    }
    Ok(())
}
