//! The matrix exponential, by scaling and squaring with the degree-13 Padé approximant
//! (Higham, "The scaling and squaring method for the matrix exponential revisited", SIAM J.
//! Matrix Anal. Appl. 26 (2005), Algorithm 2.3, with its theta_13 and coefficients).

use faer::linalg::solvers::Solve;
use faer::Mat;

const B: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];
const THETA_13: f64 = 5.371920351148152;

fn norm1(a: &Mat<f64>) -> f64 {
    (0..a.ncols())
        .map(|j| (0..a.nrows()).map(|i| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

pub fn expm(a: &Mat<f64>) -> Mat<f64> {
    let n = a.nrows();
    let id = Mat::<f64>::identity(n, n);
    let nrm = norm1(a);
    let s = if nrm > THETA_13 {
        ((nrm / THETA_13).log2().ceil() as i32).max(0)
    } else {
        0
    };
    let a = a * faer::Scale(0.5f64.powi(s));
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6
        * (&a6 * faer::Scale(B[13]) + &a4 * faer::Scale(B[11]) + &a2 * faer::Scale(B[9]))
        + &a6 * faer::Scale(B[7])
        + &a4 * faer::Scale(B[5])
        + &a2 * faer::Scale(B[3])
        + &id * faer::Scale(B[1]);
    let u = &a * u_inner;
    let v = &a6 * (&a6 * faer::Scale(B[12]) + &a4 * faer::Scale(B[10]) + &a2 * faer::Scale(B[8]))
        + &a6 * faer::Scale(B[6])
        + &a4 * faer::Scale(B[4])
        + &a2 * faer::Scale(B[2])
        + &id * faer::Scale(B[0]);
    // r = (v - u)^-1 (v + u)
    let p = &v + &u;
    let q = &v - &u;
    let lu = q.partial_piv_lu();
    let mut r = lu.solve(&p);
    for _ in 0..s {
        r = &r * &r;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_generator() {
        // exp([[0, t], [-t, 0]]) = [[cos t, sin t], [-sin t, cos t]]
        let t = 7.3;
        let a = Mat::from_fn(2, 2, |i, j| [[0.0, t], [-t, 0.0]][i][j]);
        let e = expm(&a);
        assert!((e[(0, 0)] - t.cos()).abs() < 1e-12);
        assert!((e[(0, 1)] - t.sin()).abs() < 1e-12);
        assert!((e[(1, 0)] + t.sin()).abs() < 1e-12);
    }

    #[test]
    fn nilpotent() {
        let a = Mat::from_fn(2, 2, |i, j| if i == 0 && j == 1 { 3.0 } else { 0.0 });
        let e = expm(&a);
        assert!((e[(0, 1)] - 3.0).abs() < 1e-14 && (e[(0, 0)] - 1.0).abs() < 1e-14);
    }
}
