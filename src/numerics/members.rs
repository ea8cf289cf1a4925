//! Continuous members: strings, rods, shafts (one wave equation) and Euler-Bernoulli beams,
//! uniform along their length. Finite elements of them, their exact frequency-dependent end
//! stiffness (dynamic stiffness), the field inside at one frequency, and the Wittrick-Williams
//! count of natural frequencies with the root finder that uses it. Pure numerics: the caller
//! says what a member is; nothing here knows a model.
//!
//! DOF contract (SI throughout):
//! - `MemberKind::Wave`: one DOF per end, the field u (displacement, twist angle); end order
//!   (u1, u2); the conjugate forces are the forces (torques) applied to the member at its ends
//!   in the sense of u.
//! - `MemberKind::Bending`: two DOFs per end, order (w1, theta1, w2, theta2), theta = dw/dx
//!   with x running from end 1 to end 2; the conjugate forces are (Q1, M1, Q2, M2), the force
//!   and the moment applied to the member at each end, positive in the sense of w and theta.
//!
//! End matrices are returned as an [`EndMatrix`]: the 2x2 (Wave) or 4x4 (Bending) block in
//! that order.

// Index loops over the 2x2 and 4x4 end matrices read as the formulas they carry.
#![allow(clippy::needless_range_loop)]

use faer::Mat;
use std::fmt;

/// The relative tolerance to which [`wittrick_williams_roots`] is usually asked to converge.
pub const DEFAULT_REL_TOL: f64 = 1e-12;

/// Below this beta L (Bending) the closed forms lose digits to cancellation (1 - cos cosh is
/// ~ (beta L)^4 / 6, from terms of size 1), so their power series in (beta L)^4 are used,
/// which converge to round-off in a few terms there; above it the closed forms, scaled by
/// e^-beta L, lose at most a few ulps.
const SERIES_LIMIT: f64 = 1.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemberKind {
    /// u'' + (omega/c)^2 u = 0: a string (rigidity = tension, inertia = mass per length), a
    /// rod (EA, rho A) or a shaft in torsion (GJ, rho J).
    Wave,
    /// EI w'''' = rho A omega^2 w: an Euler-Bernoulli beam (rigidity = EI, inertia = rho A).
    Bending,
}

/// A uniform member. Construct with [`Uniform::new`] to have it checked; every function here
/// checks it again (a member built literally is accepted only if valid).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform {
    pub kind: MemberKind,
    /// T, EA, GJ or EI.
    pub rigidity: f64,
    /// Mass (or polar inertia) per unit length.
    pub inertia: f64,
    pub length: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MassMatrix {
    Consistent,
    Lumped,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MemberError {
    /// A rigidity, inertia or length (of the member or of an element) that is not finite and
    /// positive.
    BadProperty { what: &'static str, value: f64 },
    /// A frequency that is negative or not finite.
    BadFrequency(f64),
    /// End values of the wrong count for the member's kind.
    BadEnds { expected: usize, found: usize },
    /// A position outside [0, L] (or an element coordinate outside [0, 1]).
    BadPosition(f64),
    /// omega is (to round-off) a natural frequency of the member with both ends clamped: the
    /// end stiffness has a pole there and the field is not determined by the end values.
    ClampedResonance(f64),
    /// The result overflowed (an omega or property so extreme that beta L or the stiffness
    /// is beyond f64).
    Overflow,
}

impl fmt::Display for MemberError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MemberError::BadProperty { what, value } => {
                write!(
                    f,
                    "the {what} of a member must be finite and positive, not {value}"
                )
            }
            MemberError::BadFrequency(w) => {
                write!(f, "a frequency must be finite and not negative, not {w}")
            }
            MemberError::BadEnds { expected, found } => {
                write!(f, "a member needs {expected} end values, not {found}")
            }
            MemberError::BadPosition(x) => write!(f, "position {x} is outside the member"),
            MemberError::ClampedResonance(w) => write!(
                f,
                "{w} rad/s is a natural frequency of the member clamped at both ends"
            ),
            MemberError::Overflow => write!(f, "the member's end stiffness overflows"),
        }
    }
}

impl std::error::Error for MemberError {}

fn positive(what: &'static str, value: f64) -> Result<f64, MemberError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MemberError::BadProperty { what, value })
    }
}

fn frequency(omega: f64) -> Result<f64, MemberError> {
    if omega.is_finite() && omega >= 0.0 {
        Ok(omega)
    } else {
        Err(MemberError::BadFrequency(omega))
    }
}

impl Uniform {
    pub fn new(
        kind: MemberKind,
        rigidity: f64,
        inertia: f64,
        length: f64,
    ) -> Result<Self, MemberError> {
        let u = Uniform {
            kind,
            rigidity,
            inertia,
            length,
        };
        u.check()?;
        Ok(u)
    }

    pub fn check(&self) -> Result<(), MemberError> {
        positive("rigidity", self.rigidity)?;
        positive("inertia", self.inertia)?;
        positive("length", self.length)?;
        Ok(())
    }

    /// DOFs at each end: 1 (Wave) or 2 (Bending).
    pub fn dofs_per_end(&self) -> usize {
        match self.kind {
            MemberKind::Wave => 1,
            MemberKind::Bending => 2,
        }
    }

    /// Size of the end matrices: 2 or 4.
    pub fn end_dofs(&self) -> usize {
        2 * self.dofs_per_end()
    }

    /// Wave: the wave speed sqrt(rigidity / inertia). Bending: none (dispersive).
    pub fn wave_speed(&self) -> Option<f64> {
        match self.kind {
            MemberKind::Wave => Some((self.rigidity / self.inertia).sqrt()),
            MemberKind::Bending => None,
        }
    }

    /// The dimensionless frequency of the whole member: k L = omega L / c (Wave) or
    /// beta L with beta^4 = inertia omega^2 / rigidity (Bending). Formed without squaring
    /// omega, so no overflow before the result itself is beyond f64.
    pub fn frequency_parameter(&self, omega: f64) -> Result<f64, MemberError> {
        self.check()?;
        let omega = frequency(omega)?;
        let z = match self.kind {
            MemberKind::Wave => omega * self.length * (self.inertia / self.rigidity).sqrt(),
            MemberKind::Bending => {
                self.length * (omega.sqrt() * (self.inertia / self.rigidity).sqrt().sqrt())
            }
        };
        if z.is_finite() {
            Ok(z)
        } else {
            Err(MemberError::Overflow)
        }
    }
}

/// A member's (or element's) end matrix: `size()` is 2 (Wave) or 4 (Bending); entries outside
/// the leading size x size block are zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndMatrix {
    n: usize,
    a: [[f64; 4]; 4],
}

impl EndMatrix {
    fn new(n: usize) -> Self {
        EndMatrix {
            n,
            a: [[0.0; 4]; 4],
        }
    }

    pub fn size(&self) -> usize {
        self.n
    }

    /// Rows of the 4x4 storage; only the leading `size()` rows and columns are meaningful.
    pub fn rows(&self) -> &[[f64; 4]; 4] {
        &self.a
    }

    /// Entry (i, j); zero outside the matrix.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        if i < self.n && j < self.n {
            self.a[i][j]
        } else {
            0.0
        }
    }

    /// The matrix times x (x's entries beyond `size()` are ignored, missing ones are zero).
    pub fn apply(&self, x: &[f64]) -> [f64; 4] {
        let mut y = [0.0; 4];
        for (i, yi) in y.iter_mut().enumerate().take(self.n) {
            for (j, xj) in x.iter().enumerate().take(self.n) {
                *yi += self.a[i][j] * xj;
            }
        }
        y
    }

    pub fn to_faer(&self) -> Mat<f64> {
        Mat::from_fn(self.n, self.n, |i, j| self.a[i][j])
    }

    fn symmetric_from_upper(mut self) -> Self {
        for i in 0..self.n {
            for j in 0..i {
                self.a[i][j] = self.a[j][i];
            }
        }
        self
    }
}

impl std::ops::Index<(usize, usize)> for EndMatrix {
    type Output = f64;
    fn index(&self, (i, j): (usize, usize)) -> &f64 {
        &self.a[i][j]
    }
}

/// The stiffness of one finite element of length `l` cut from the member: Wave, the 2-node
/// linear element r/l [1 -1; -1 1]; Bending, the Hermite-cubic element EI/l^3 [12 6l -12 6l;
/// 6l 4l^2 -6l 2l^2; -12 -6l 12 -6l; 6l 2l^2 -6l 4l^2] (Przemieniecki 1968, ch. 5), exact for
/// the static beam.
pub fn fe_stiffness(member: &Uniform, l: f64) -> Result<EndMatrix, MemberError> {
    member.check()?;
    let l = positive("element length", l)?;
    let r = member.rigidity;
    let mut k = EndMatrix::new(member.end_dofs());
    match member.kind {
        MemberKind::Wave => {
            let s = r / l;
            k.a[0][0] = s;
            k.a[0][1] = -s;
            k.a[1][1] = s;
        }
        MemberKind::Bending => {
            let s = r / (l * l * l);
            let upper = [
                [12.0, 6.0 * l, -12.0, 6.0 * l],
                [0.0, 4.0 * l * l, -6.0 * l, 2.0 * l * l],
                [0.0, 0.0, 12.0, -6.0 * l],
                [0.0, 0.0, 0.0, 4.0 * l * l],
            ];
            for i in 0..4 {
                for j in i..4 {
                    k.a[i][j] = s * upper[i][j];
                }
            }
        }
    }
    Ok(k.symmetric_from_upper())
}

/// The mass of one element of length `l`. Consistent: from the same shape functions as the
/// stiffness (Wave mu l/6 [2 1; 1 2]; Bending mu l/420 [156 22l 54 -13l; 22l 4l^2 13l -3l^2;
/// 54 13l 156 -22l; -13l -3l^2 -22l 4l^2], Przemieniecki 1968, ch. 11). Lumped: half the
/// element's mass at each end's translation, nothing on the slopes (so a lumped beam mass is
/// only positive semidefinite).
pub fn fe_mass(member: &Uniform, l: f64, mass: MassMatrix) -> Result<EndMatrix, MemberError> {
    member.check()?;
    let l = positive("element length", l)?;
    let mu = member.inertia;
    let mut m = EndMatrix::new(member.end_dofs());
    match (member.kind, mass) {
        (MemberKind::Wave, MassMatrix::Consistent) => {
            let s = mu * l / 6.0;
            m.a[0][0] = 2.0 * s;
            m.a[0][1] = s;
            m.a[1][1] = 2.0 * s;
        }
        (MemberKind::Wave, MassMatrix::Lumped) => {
            m.a[0][0] = 0.5 * mu * l;
            m.a[1][1] = 0.5 * mu * l;
        }
        (MemberKind::Bending, MassMatrix::Consistent) => {
            let s = mu * l / 420.0;
            let upper = [
                [156.0, 22.0 * l, 54.0, -13.0 * l],
                [0.0, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
                [0.0, 0.0, 156.0, -22.0 * l],
                [0.0, 0.0, 0.0, 4.0 * l * l],
            ];
            for i in 0..4 {
                for j in i..4 {
                    m.a[i][j] = s * upper[i][j];
                }
            }
        }
        (MemberKind::Bending, MassMatrix::Lumped) => {
            m.a[0][0] = 0.5 * mu * l;
            m.a[2][2] = 0.5 * mu * l;
        }
    }
    Ok(m.symmetric_from_upper())
}

/// The strain measures of a Hermite beam element of length l, x = (w1, theta1, w2, theta2):
/// (a, s) with a = theta2 - theta1 (the bending, the integral of the curvature) and
/// s = (theta1 + theta2)/2 - (w2 - w1)/l (the antisymmetric bending about the chord). Both
/// are exactly zero on a rigid motion w = w0 + phi x except for the round-off of (w2 - w1)/l.
pub fn beam_strains(l: f64, x: &[f64; 4]) -> (f64, f64) {
    let a = x[3] - x[1];
    let s = 0.5 * (x[1] + x[3]) - (x[2] - x[0]) / l;
    (a, s)
}

/// The element's strain energy x^T K x / 2 in strain form, U = EI/(2l) (a^2 + 12 s^2)
/// (the Hermite element's energy split into its symmetric and antisymmetric bending; the
/// same K as `fe_stiffness`). Wave: U = r (u2 - u1)^2 / (2 l), x[2], x[3] ignored.
pub fn strain_energy(member: &Uniform, l: f64, x: &[f64; 4]) -> f64 {
    match member.kind {
        MemberKind::Wave => {
            let e = x[1] - x[0];
            0.5 * member.rigidity * e * e / l
        }
        MemberKind::Bending => {
            let (a, s) = beam_strains(l, x);
            0.5 * member.rigidity / l * (a * a + 12.0 * s * s)
        }
    }
}

/// K x for one element, as the gradient of [`strain_energy`]: Bending
/// EI/l [12 s/l, 6 s - a, -12 s/l, 6 s + a]; Wave r/l (u1 - u2) [1, -1, 0, 0]. Through the
/// strains a rigid-body motion gives zero to the round-off of the strains themselves, where
/// K x summed entry by entry leaves the cancellation error of entries of size EI/l^3 |x|.
/// Pure arithmetic on a member the caller has checked.
pub fn apply_stiffness(member: &Uniform, l: f64, x: &[f64; 4]) -> [f64; 4] {
    let r = member.rigidity;
    match member.kind {
        MemberKind::Wave => {
            let f = r / l * (x[0] - x[1]);
            [f, -f, 0.0, 0.0]
        }
        MemberKind::Bending => {
            let (a, s) = beam_strains(l, x);
            let g = r / l;
            [
                g * 12.0 * s / l,
                g * (6.0 * s - a),
                -g * 12.0 * s / l,
                g * (6.0 * s + a),
            ]
        }
    }
}

/// Hermite-cubic interpolation on an element of length l: (w, dw/dx) at xi = x/l in [0, 1]
/// from nodal (w1, theta1, w2, theta2) (the shape functions of `fe_stiffness`).
pub fn hermite(l: f64, nodal: &[f64; 4], xi: f64) -> (f64, f64) {
    let x2 = xi * xi;
    let x3 = x2 * xi;
    let n = [
        1.0 - 3.0 * x2 + 2.0 * x3,
        l * (xi - 2.0 * x2 + x3),
        3.0 * x2 - 2.0 * x3,
        l * (x3 - x2),
    ];
    let dn = [
        6.0 * (x2 - xi) / l,
        1.0 - 4.0 * xi + 3.0 * x2,
        6.0 * (xi - x2) / l,
        3.0 * x2 - 2.0 * xi,
    ];
    let mut w = 0.0;
    let mut slope = 0.0;
    for i in 0..4 {
        w += n[i] * nodal[i];
        slope += dn[i] * nodal[i];
    }
    (w, slope)
}

/// Linear interpolation on a wave element of length l: (u, du/dx) at xi = x/l in [0, 1].
pub fn wave_interp(l: f64, nodal: &[f64; 2], xi: f64) -> (f64, f64) {
    (
        nodal[0] + xi * (nodal[1] - nodal[0]),
        (nodal[1] - nodal[0]) / l,
    )
}

/// sin z / z, 1 at 0.
fn sinc(z: f64) -> f64 {
    if z.abs() < 1e-4 {
        // Taylor to z^4: the next term is below 2^-53 here.
        let z2 = z * z;
        1.0 - z2 / 6.0 * (1.0 - z2 / 20.0)
    } else {
        z.sin() / z
    }
}

/// sum_{n >= 0} q^n / (4n + j)!: the power series of the Krylov-Duncan functions of the beam
/// equation (cos, cosh and their products, Timoshenko & Young 1955), for |q| <= 4, where the
/// terms fall by a factor (4n)^4 / 4 at least and 12 terms reach far below one ulp.
fn krylov(j: usize, q: f64) -> f64 {
    let mut fact = 1.0;
    for i in 2..=j {
        fact *= i as f64;
    }
    let mut term = 1.0 / fact;
    let mut sum = term;
    for n in 1..12 {
        let k = (4 * n + j) as f64;
        term *= q / (k * (k - 1.0) * (k - 2.0) * (k - 3.0));
        sum += term;
        if term.abs() <= 1e-18 * sum.abs() {
            break;
        }
    }
    sum
}

/// The six distinct entries of the beam's dimensionless dynamic stiffness
/// D~ = (L^3/EI) T D T, T = diag(1, 1/L, 1, 1/L), and the sign of 1 - cos(bL) cosh(bL).
/// Closed form (Williams & Wittrick 1970; Banerjee & Williams 1985), with lambda = beta L,
/// c, s = cos, sin lambda, C, S = cosh, sinh lambda, Delta = 1 - c C:
///   d11 = lambda^3 (c S + s C)/Delta   d12 = lambda^2 s S/Delta    d13 = -lambda^3 (S + s)/Delta
///   d14 = lambda^2 (C - c)/Delta       d22 = lambda (s C - c S)/Delta  d24 = lambda (S - s)/Delta
/// with d33 = d11, d34 = -d12, d23 = -d14, d44 = d22. Below SERIES_LIMIT each numerator and
/// Delta are summed as series in lambda^4 with their leading power divided out (so
/// lambda -> 0 gives 12, 6, -12, 6, 4, 2: the Hermite stiffness); above it numerator and
/// denominator are multiplied by 2 e^-lambda, which keeps every term O(1) for any lambda.
struct BeamEntries {
    d11: f64,
    d12: f64,
    d13: f64,
    d14: f64,
    d22: f64,
    d24: f64,
}

/// (numerators over the common denominator, the denominator Delta' with the sign of
/// 1 - cos cosh). Numerators are [n11, n12, n13, n14, n22, n24].
fn beam_parts(lambda: f64) -> ([f64; 6], f64) {
    if lambda <= SERIES_LIMIT {
        beam_parts_series(lambda)
    } else {
        beam_parts_scaled(lambda)
    }
}

fn beam_parts_series(lambda: f64) -> ([f64; 6], f64) {
    let t = lambda * lambda * lambda * lambda;
    let q = -4.0 * t;
    (
        [
            2.0 * krylov(1, q),
            2.0 * krylov(2, q),
            -2.0 * krylov(1, t),
            2.0 * krylov(2, t),
            4.0 * krylov(3, q),
            2.0 * krylov(3, t),
        ],
        4.0 * krylov(4, q),
    )
}

fn beam_parts_scaled(lambda: f64) -> ([f64; 6], f64) {
    let e = (-lambda).exp();
    let e2 = e * e;
    let (s, c) = lambda.sin_cos();
    let l2 = lambda * lambda;
    let l3 = l2 * lambda;
    (
        [
            l3 * (c * (1.0 - e2) + s * (1.0 + e2)),
            l2 * (s * (1.0 - e2)),
            -l3 * ((1.0 - e2) + 2.0 * e * s),
            l2 * ((1.0 + e2) - 2.0 * e * c),
            lambda * (s * (1.0 + e2) - c * (1.0 - e2)),
            lambda * ((1.0 - e2) - 2.0 * e * s),
        ],
        2.0 * e - c * (1.0 + e2),
    )
}

fn beam_entries(lambda: f64, omega: f64) -> Result<BeamEntries, MemberError> {
    let (n, delta) = beam_parts(lambda);
    if n.iter().any(|v| !v.is_finite()) {
        return Err(MemberError::Overflow);
    }
    if delta == 0.0 {
        return Err(MemberError::ClampedResonance(omega));
    }
    let d = BeamEntries {
        d11: n[0] / delta,
        d12: n[1] / delta,
        d13: n[2] / delta,
        d14: n[3] / delta,
        d22: n[4] / delta,
        d24: n[5] / delta,
    };
    let all = [d.d11, d.d12, d.d13, d.d14, d.d22, d.d24];
    if all.iter().all(|v| v.is_finite()) {
        Ok(d)
    } else {
        Err(MemberError::ClampedResonance(omega))
    }
}

/// The exact dynamic stiffness of the member at omega: the end forces of the harmonic
/// solution in terms of its end displacements, in the DOF order of the module.
///
/// Wave (k = omega/c): D = r k / sin(kL) [cos kL, -1; -1, cos kL], formed as
/// r/L [cos z, -1; -1, cos z] / sinc z with z = kL, exact at z -> 0 (the static r/L
/// [1 -1; -1 1]). Bending: see [`BeamEntries`]; at omega = 0 the Hermite stiffness.
///
/// At a natural frequency of the member clamped at both ends (sin kL = 0; cos bL cosh bL = 1)
/// D has a pole: `ClampedResonance` when the denominator is exactly zero or an entry is not
/// finite; next to a pole the entries are large and finite, which is what the
/// Wittrick-Williams count needs.
pub fn dynamic_stiffness(member: &Uniform, omega: f64) -> Result<EndMatrix, MemberError> {
    let z = member.frequency_parameter(omega)?;
    let r = member.rigidity;
    let len = member.length;
    let mut d = EndMatrix::new(member.end_dofs());
    match member.kind {
        MemberKind::Wave => {
            let sc = sinc(z);
            if sc == 0.0 {
                return Err(MemberError::ClampedResonance(omega));
            }
            let g = r / len / sc;
            d.a[0][0] = g * z.cos();
            d.a[0][1] = -g;
            d.a[1][1] = g * z.cos();
        }
        MemberKind::Bending => {
            let e = beam_entries(z, omega)?;
            let g = r / (len * len * len);
            let (l1, l2) = (len, len * len);
            d.a[0][0] = g * e.d11;
            d.a[0][1] = g * l1 * e.d12;
            d.a[0][2] = g * e.d13;
            d.a[0][3] = g * l1 * e.d14;
            d.a[1][1] = g * l2 * e.d22;
            d.a[1][2] = -g * l1 * e.d14;
            d.a[1][3] = g * l2 * e.d24;
            d.a[2][2] = g * e.d11;
            d.a[2][3] = -g * l1 * e.d12;
            d.a[3][3] = g * l2 * e.d22;
        }
    }
    let d = d.symmetric_from_upper();
    if d.a.iter().flatten().all(|v| v.is_finite()) {
        Ok(d)
    } else {
        Err(MemberError::Overflow)
    }
}

/// J0 of the Wittrick-Williams algorithm: the number of natural frequencies of the member
/// with both ends clamped that lie strictly below omega.
///
/// Wave: the clamped frequencies are n pi c / L, n >= 1, so J0 = ceil(kL/pi) - 1 (an exact
/// multiple is not below itself). Bending (Williams & Wittrick 1970, eq. 13):
/// J0 = i - (1 - (-1)^i sgn(1 - cosh bL cos bL))/2, i = floor(bL/pi), the sign taken from
/// the e^-bL-scaled Delta of [`dynamic_stiffness`] (no overflow for any bL). At an exact root
/// (Delta = 0) the root itself is not counted.
pub fn clamped_count(member: &Uniform, omega: f64) -> Result<usize, MemberError> {
    let z = member.frequency_parameter(omega)?;
    if z == 0.0 {
        return Ok(0);
    }
    let ratio = z / std::f64::consts::PI;
    match member.kind {
        MemberKind::Wave => Ok((ratio.ceil() as usize).saturating_sub(1)),
        MemberKind::Bending => {
            let i = ratio.floor() as usize;
            let (_, delta) = beam_parts(z);
            let odd = i % 2 == 1;
            // (-1)^i sgn(Delta) = +1 gives i, -1 gives i - 1; Delta = 0 (the root) gives the
            // count just below it, i - 1 (clamped roots lie in (i pi, (i+1) pi), i >= 1).
            let plus = delta != 0.0 && ((delta > 0.0) != odd);
            Ok(if plus { i } else { i.saturating_sub(1) })
        }
    }
}

/// The exact harmonic field at x in [0, L]: (value, d/dx) of the solution whose end values
/// are `ends` ((u1, u2) or (w1, theta1, w2, theta2)), from the closed form behind
/// [`dynamic_stiffness`]; at omega = 0 the static shape (linear, Hermite cubic).
///
/// Wave: u = (u1 sin k(L-x) + u2 sin kx) / sin kL, written with sinc so that it is exact at
/// k -> 0. Bending, bL <= SERIES_LIMIT: the initial-value solution from the nearer end, its
/// w'' and w''' from that end's forces D x, through the Krylov-Duncan series (no
/// cancellation when bL is small); bL above: w = A cos bx + B sin bx + P e^-bx + Q e^-b(L-x),
/// the four coefficients from the end values (a basis bounded by 1 on [0, L] for any bL).
pub fn field(
    member: &Uniform,
    omega: f64,
    ends: &[f64],
    x: f64,
) -> Result<(f64, f64), MemberError> {
    let z = member.frequency_parameter(omega)?;
    let n = member.end_dofs();
    if ends.len() != n {
        return Err(MemberError::BadEnds {
            expected: n,
            found: ends.len(),
        });
    }
    let len = member.length;
    if !(0.0..=len).contains(&x) {
        return Err(MemberError::BadPosition(x));
    }
    match member.kind {
        MemberKind::Wave => {
            let sl = sinc(z);
            if sl == 0.0 {
                return Err(MemberError::ClampedResonance(omega));
            }
            let k = z / len;
            let (a, b) = (len - x, x);
            // sin(k a)/sin(kL) = (a/L) sinc(k a)/sinc(kL).
            let u = (ends[0] * a * sinc(k * a) + ends[1] * b * sinc(k * b)) / (len * sl);
            let du = (-ends[0] * (k * a).cos() + ends[1] * (k * b).cos()) / (len * sl);
            Ok((u, du))
        }
        MemberKind::Bending => {
            let e = [ends[0], ends[1], ends[2], ends[3]];
            if z == 0.0 {
                return Ok(hermite(len, &e, x / len));
            }
            if z <= SERIES_LIMIT {
                beam_field_series(member, omega, z, &e, x)
            } else {
                beam_field_basis(omega, z, len, &e, x)
            }
        }
    }
}

/// The beam's field for small beta L: the initial-value solution from the nearer end.
fn beam_field_series(
    member: &Uniform,
    omega: f64,
    z: f64,
    e: &[f64; 4],
    x: f64,
) -> Result<(f64, f64), MemberError> {
    let len = member.length;
    let beta = z / len;
    let f = dynamic_stiffness(member, omega)?.apply(e);
    let ei = member.rigidity;
    // From end 1: w''(0) = -M1/EI, w'''(0) = Q1/EI; from end 2, with y = x - L:
    // w''(L) = M2/EI, w'''(L) = -Q2/EI (the end forces of the module's convention).
    let (y, w0, t0, w2, w3) = if x <= 0.5 * len {
        (x, e[0], e[1], -f[1] / ei, f[0] / ei)
    } else {
        (x - len, e[2], e[3], f[3] / ei, -f[2] / ei)
    };
    let b4 = beta * beta * beta * beta;
    let q = b4 * y * y * y * y;
    // F_j(y) = y^j sum (beta y)^{4n}/(4n+j)!, F_j' = F_{j-1}, F_0' = beta^4 F_3.
    let f0 = krylov(0, q);
    let f1 = y * krylov(1, q);
    let f2 = y * y * krylov(2, q);
    let f3 = y * y * y * krylov(3, q);
    let w = w0 * f0 + t0 * f1 + w2 * f2 + w3 * f3;
    let slope = w0 * b4 * f3 + t0 * f0 + w2 * f1 + w3 * f2;
    Ok((w, slope))
}

/// The beam's field for beta L above the series range, in the bounded basis
/// cos bx, sin bx, e^-bx, e^-b(L-x).
fn beam_field_basis(
    omega: f64,
    z: f64,
    len: f64,
    e: &[f64; 4],
    x: f64,
) -> Result<(f64, f64), MemberError> {
    let beta = z / len;
    let ex = (-z).exp();
    let (s, c) = z.sin_cos();
    let a = [
        [1.0, 0.0, 1.0, ex],
        [0.0, 1.0, -1.0, ex],
        [c, s, ex, 1.0],
        [-s, c, -ex, 1.0],
    ];
    let rhs = [e[0], e[1] / beta, e[2], e[3] / beta];
    let coef = solve4(a, rhs).ok_or(MemberError::ClampedResonance(omega))?;
    let (sx, cx) = (beta * x).sin_cos();
    let e1 = (-beta * x).exp();
    let e2 = (-beta * (len - x)).exp();
    let w = coef[0] * cx + coef[1] * sx + coef[2] * e1 + coef[3] * e2;
    let slope = beta * (-coef[0] * sx + coef[1] * cx - coef[2] * e1 + coef[3] * e2);
    if w.is_finite() && slope.is_finite() {
        Ok((w, slope))
    } else {
        Err(MemberError::ClampedResonance(omega))
    }
}

/// Gaussian elimination with partial pivoting of a 4x4 system; None when a pivot is zero or
/// the solution is not finite.
fn solve4(mut a: [[f64; 4]; 4], mut b: [f64; 4]) -> Option<[f64; 4]> {
    for k in 0..4 {
        let p = (k..4).max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))?;
        if a[p][k] == 0.0 {
            return None;
        }
        a.swap(k, p);
        b.swap(k, p);
        for i in k + 1..4 {
            let f = a[i][k] / a[k][k];
            for j in k..4 {
                a[i][j] -= f * a[k][j];
            }
            b[i] -= f * b[k];
        }
    }
    let mut x = [0.0; 4];
    for k in (0..4).rev() {
        let mut s = b[k];
        for j in k + 1..4 {
            s -= a[k][j] * x[j];
        }
        x[k] = s / a[k][k];
    }
    if x.iter().all(|v| v.is_finite()) {
        Some(x)
    } else {
        None
    }
}

/// Why [`wittrick_williams_roots`] stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum RootsError<E> {
    /// The counting function failed.
    Count(E),
    /// Doubling omega from the hint never reached n roots: the count at the last omega
    /// tried.
    NoBracket { omega: f64, count: usize },
}

impl<E: fmt::Display> fmt::Display for RootsError<E> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RootsError::Count(e) => e.fmt(f),
            RootsError::NoBracket { omega, count } => write!(
                f,
                "only {count} natural frequencies lie below {omega} rad/s; no bracket for more"
            ),
        }
    }
}

impl<E: fmt::Debug + fmt::Display> std::error::Error for RootsError<E> {}

/// The first n roots (natural frequencies, ascending, repeated by multiplicity) of a
/// Wittrick-Williams count J(omega), the number of natural frequencies strictly below omega,
/// nondecreasing in omega, J(0) = 0 assumed (not evaluated).
///
/// The upper bracket starts at `omega_hint` (1 if not finite and positive) and doubles until
/// J >= n (at most 2100 doublings, which spans f64: `NoBracket` beyond). Then one bisection
/// tree serves every root (Williams & Wittrick 1971 bisect root by root; sharing is the
/// obvious economy): root r is bracketed by (lo_r, hi_r) with J(lo_r) <= r < J(hi_r), and
/// each evaluation J(mid) = j moves lo_r up for every r >= j and hi_r down for every r < j,
/// so the evaluations spent separating low roots also narrow the high ones. A root is done
/// when hi - lo <= rel_tol hi (rel_tol is raised to 4 ulps at least), or when hi falls below
/// 1e-12 of the first bracket's top (a rigid-body zero, or a root the count cannot resolve
/// relatively; returned as the bracket's midpoint, ~0). Each root is the midpoint of its
/// final bracket.
pub fn wittrick_williams_roots<E>(
    mut count: impl FnMut(f64) -> Result<usize, E>,
    n: usize,
    omega_hint: f64,
    rel_tol: f64,
) -> Result<Vec<f64>, RootsError<E>> {
    if n == 0 {
        return Ok(Vec::new());
    }
    let tol = if rel_tol.is_finite() && rel_tol > 4.0 * f64::EPSILON {
        rel_tol
    } else {
        4.0 * f64::EPSILON
    };
    let mut top = if omega_hint.is_finite() && omega_hint > 0.0 {
        omega_hint
    } else {
        1.0
    };
    // lo[r], hi[r] with J(lo[r]) <= r < J(hi[r]).
    let mut lo = vec![0.0f64; n];
    let mut hi = vec![f64::INFINITY; n];
    let mut doublings = 0;
    loop {
        let j = count(top).map_err(RootsError::Count)?;
        narrow(&mut lo, &mut hi, top, j);
        if j >= n {
            break;
        }
        doublings += 1;
        let next = 2.0 * top;
        if doublings > 2100 || !next.is_finite() {
            return Err(RootsError::NoBracket {
                omega: top,
                count: j,
            });
        }
        top = next;
    }
    let floor = 1e-12 * top;
    let mut roots = Vec::with_capacity(n);
    for r in 0..n {
        loop {
            let (a, b) = (lo[r], hi[r]);
            if b - a <= tol * b || b <= floor {
                break;
            }
            let mid = 0.5 * (a + b);
            if mid <= a || mid >= b {
                break;
            }
            let j = count(mid).map_err(RootsError::Count)?;
            narrow(&mut lo[r..], &mut hi[r..], mid, j.saturating_sub(r));
        }
        roots.push(0.5 * (lo[r] + hi[r]));
    }
    Ok(roots)
}

/// One evaluation J(omega) = j applied to brackets numbered from 0 (the caller offsets j by
/// the index of its first bracket): roots below j are below omega, the others at or above.
fn narrow(lo: &mut [f64], hi: &mut [f64], omega: f64, j: usize) {
    for r in 0..lo.len() {
        if r < j {
            if omega < hi[r] {
                hi[r] = omega;
            }
        } else if omega > lo[r] {
            lo[r] = omega;
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum InertiaError {
    NotSquare { rows: usize, cols: usize },
    NotFinite,
}

impl fmt::Display for InertiaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InertiaError::NotSquare { rows, cols } => {
                write!(f, "the inertia of a {rows}x{cols} matrix is not defined")
            }
            InertiaError::NotFinite => write!(f, "the matrix has an entry that is not finite"),
        }
    }
}

impl std::error::Error for InertiaError {}

/// (negative, zero, positive) eigenvalue counts of the symmetric A (its lower triangle is
/// read), by Sylvester's law of inertia on P A P^T = L B L^T, faer's Bunch-Kaufman
/// factorization with rook pivoting (Ashcraft, Grimes & Lewis 1998: bounded L), B
/// block-diagonal with 1x1 and 2x2 blocks whose eigenvalues have the signs of A's.
///
/// A pivot (an eigenvalue of a block) counts as zero when its magnitude is below
/// 8 n eps times its row's (|L| |B| |L|^T) diagonal, the scale of the cancellation that
/// formed it (the backward error bound of the factorization, Higham 2002, ch. 11): its sign
/// there is round-off. Every other pivot's sign is counted as it is, however small, so a
/// badly scaled A (stiffnesses of 1e9 beside 1e-2) keeps its small eigenvalues' signs.
pub fn symmetric_inertia(a: &Mat<f64>) -> Result<(usize, usize, usize), InertiaError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::lblt::factor::{
        cholesky_in_place, cholesky_in_place_scratch, LbltParams, PivotingStrategy,
    };
    let n = a.nrows();
    if a.ncols() != n {
        return Err(InertiaError::NotSquare {
            rows: n,
            cols: a.ncols(),
        });
    }
    for j in 0..n {
        for i in j..n {
            if !a[(i, j)].is_finite() {
                return Err(InertiaError::NotFinite);
            }
        }
    }
    if n == 0 {
        return Ok((0, 0, 0));
    }
    let mut f = Mat::<f64>::from_fn(n, n, |i, j| if i >= j { a[(i, j)] } else { 0.0 });
    let mut sub = faer::diag::Diag::<f64>::zeros(n);
    let mut perm = vec![0usize; n];
    let mut perm_inv = vec![0usize; n];
    let mut params: faer::Spec<LbltParams, f64> = Default::default();
    params.pivoting = PivotingStrategy::Rook;
    let par = faer::Par::Seq;
    let mut mem = MemBuffer::new(cholesky_in_place_scratch::<usize, f64>(n, par, params));
    cholesky_in_place(
        f.as_mut(),
        sub.as_mut(),
        &mut perm,
        &mut perm_inv,
        par,
        MemStack::new(&mut mem),
        params,
    );
    let sub = sub.column_vector();
    // Each block's eigenvalues and their magnitude bound, block by block.
    let mut eig = vec![0.0f64; n];
    let mut absb = vec![0.0f64; n];
    let mut k = 0;
    while k < n {
        if sub[k] == 0.0 || k + 1 == n {
            eig[k] = f[(k, k)];
            absb[k] = eig[k].abs();
            k += 1;
        } else {
            let (p, q, b) = (f[(k, k)], f[(k + 1, k + 1)], sub[k]);
            let (e1, e2) = sym2_eigenvalues(p, q, b);
            eig[k] = e1;
            eig[k + 1] = e2;
            let m = e1.abs().max(e2.abs());
            absb[k] = m;
            absb[k + 1] = m;
            k += 2;
        }
    }
    let eps = 8.0 * n as f64 * f64::EPSILON;
    let (mut neg, mut zero, mut pos) = (0, 0, 0);
    k = 0;
    while k < n {
        let width = if sub[k] != 0.0 && k + 1 < n { 2 } else { 1 };
        // The (|L| |B| |L|^T) diagonal over the block's rows (L has a unit diagonal, stored
        // strictly below the diagonal of f).
        let mut scale = 0.0f64;
        for row in k..k + width {
            let mut s = absb[row];
            for (j, b) in absb.iter().enumerate().take(k) {
                let l = f[(row, j)];
                s += l * l * b;
            }
            scale = scale.max(s);
        }
        for &e in &eig[k..k + width] {
            if e.abs() <= eps * scale {
                zero += 1;
            } else if e < 0.0 {
                neg += 1;
            } else {
                pos += 1;
            }
        }
        k += width;
    }
    Ok((neg, zero, pos))
}

/// Eigenvalues of [[p, b], [b, q]], larger magnitude first computed without cancellation and
/// the other from the determinant.
fn sym2_eigenvalues(p: f64, q: f64, b: f64) -> (f64, f64) {
    let mean = 0.5 * (p + q);
    let half = 0.5 * (p - q);
    let rad = half.hypot(b);
    let big = if mean >= 0.0 { mean + rad } else { mean - rad };
    if big == 0.0 {
        return (0.0, 0.0);
    }
    let det = p * q - b * b;
    (big, det / big)
}

#[cfg(test)]
mod tests;
