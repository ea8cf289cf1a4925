//! The period of free oscillation of one conservative degree of freedom, m q'' + F(q) = 0,
//! released from rest, by quadrature of the energy integral (Landau & Lifshitz, Mechanics,
//! sec. 11): T = 2 * integral over [q_low, q_high] of sqrt(m / (2 (E - V(q)))) dq.
//!
//! Why the computation is arranged as it is:
//! * Everything is done in the distance d >= 0 from q_eq along one side, so the release
//!   amplitude is exact and no difference q - q_eq is ever rounded.
//! * E - V(q) is never formed as a difference of two potentials (that cancels to nothing near
//!   a turning point, which is exactly where the integrand is largest): it is integrated
//!   directly, as the integral of F from q to the nearer turning point.
//! * The substitution q = turning point -/+ 2 h sin^2(u/2), u in [0, pi/2], per half of the
//!   interval (h its half-width) is q = c + h sin(theta) measured from each end, so that
//!   dq = h sin(u) du cancels the inverse square root where F at the turning point is nonzero,
//!   and the distance to the turning point, 2 h sin^2(u/2), keeps full relative precision.
//! * F is only assumed piecewise smooth: adaptive Gauss-Kronrod (7-15) with global bisection
//!   resolves kinks and jumps without being told where they are, its error estimate made
//!   reliable at a kink by an end check (see `gauss_kronrod`).
//! * A result is returned only when its error estimate is within `PERIOD_TOL`. That estimate
//!   adds, to the quadrature's own, the errors of the potentials the integrand is built from,
//!   the jitter of F when q = q_eq + d is rounded (F = k (q - q_eq) with |q_eq| >> amplitude
//!   cancels), and the energy error (E and V(q*) differ by an ulp or so) times the measured
//!   sensitivity of T to it, which near a separatrix is 1e3 and more. Otherwise the estimate
//!   is returned with its error as `NotConverged`.
//! * Whether the motion oscillates at all is decided from the potential sampled at the
//!   quadrature nodes: a barrier (a maximum of V, "saddle") that the sampling does not see
//!   cannot be refused. Such a barrier would have to be narrower than the quadrature's own
//!   resolution of F.

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt;

/// One conservative degree of freedom: m q'' + F(q) = 0, F(q_eq) = 0 with F'(q_eq) > 0 (a stable equilibrium).
///
/// F'(q_eq) = 0 (a dead zone around q_eq) is accepted: only an energy at which no opposite
/// turning point exists is refused.
pub struct Oscillator<'a> {
    /// m > 0 (kg, or kg m^2 for a rotation).
    pub mass: f64,
    /// F(q): the restoring force (static loads included), SI.
    pub force: &'a dyn Fn(f64) -> f64,
    /// q_eq.
    pub equilibrium: f64,
}

/// The period of one release.
#[derive(Debug, Clone, PartialEq)]
pub struct Period {
    /// s.
    pub period: f64,
    /// 2 pi / period, rad/s.
    pub frequency: f64,
    /// (q_low, q_high): the release point and the opposite turning point, ordered.
    pub turning_points: (f64, f64),
}

/// Why a period is refused.
#[derive(Debug, Clone, PartialEq)]
pub enum PeriodError {
    /// Released at (or within 1e-12 relative of) the equilibrium: no oscillation to time (the
    /// caller may report the linear limit). Also returned when the release point is itself a
    /// neutral equilibrium at the energy of q_eq (inside a dead zone), or when the release energy
    /// is too small to represent.
    AtEquilibrium,
    /// No opposite turning point: the motion from this release escapes (the potential stays
    /// below the release energy out to `SEARCH_LIMIT` amplitudes from the equilibrium), or it
    /// reaches a saddle where F = 0 on the far side with no energy to spare (infinite period).
    /// `saddle` is that saddle, or the highest barrier the motion runs over on its way out.
    NotPeriodic { saddle: Option<f64> },
    /// The release point lies at or beyond a saddle (F points away from the equilibrium there,
    /// or a barrier at least as high as the release energy separates it from the equilibrium).
    BeyondSaddle { saddle: f64 },
    /// The quadrature did not reach its tolerance (`PERIOD_TOL` relative), or the period is
    /// more sensitive to rounding than that: near a separatrix (where an energy error of an
    /// ulp is amplified 1e3 times and more), or where F cancels (F = k (q - q_eq) with |q_eq|
    /// much larger than the amplitude). `estimate` is still the best value, and `error` its
    /// error estimate; both in s.
    NotConverged { estimate: f64, error: f64 },
    /// m <= 0, non-finite inputs, a force that is not finite or not integrable, ...
    Argument(String),
}

impl fmt::Display for PeriodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PeriodError::AtEquilibrium => write!(
                f,
                "released at rest at an equilibrium (or too close to it to resolve): there is no \
                 oscillation to time; the small-amplitude limit is the linear period"
            ),
            PeriodError::NotPeriodic { saddle: Some(s) } => write!(
                f,
                "not periodic: released from rest here, the motion has no opposite turning point; \
                 it runs over, or creeps forever towards, the saddle of the potential at q = {s}"
            ),
            PeriodError::NotPeriodic { saddle: None } => write!(
                f,
                "not periodic: released from rest here, the motion has no opposite turning point \
                 (the potential stays below the release energy out to {SEARCH_LIMIT:e} amplitudes \
                 from the equilibrium)"
            ),
            PeriodError::BeyondSaddle { saddle } => write!(
                f,
                "the release point lies at or beyond the saddle of the potential at q = {saddle}: \
                 from there the system does not swing back through the equilibrium"
            ),
            PeriodError::NotConverged { estimate, error } => write!(
                f,
                "the period could not be computed to {PERIOD_TOL:e} relative (the quadrature \
                 did not converge, or rounding is amplified, as near a separatrix): estimate \
                 {estimate} s, error estimate {error} s"
            ),
            PeriodError::Argument(msg) => write!(f, "{msg}"),
        }
    }
}

impl std::error::Error for PeriodError {}

/// |amplitude| at or below this fraction of |q_eq| counts as released at the equilibrium.
pub const AT_EQUILIBRIUM: f64 = 1e-12;
/// Relative tolerance of the period quadrature.
pub const PERIOD_TOL: f64 = 1e-12;
/// Relative tolerance of every potential integral: two orders below `PERIOD_TOL`, because the
/// period integrand is built from them and their noise must not stall the outer quadrature.
pub const POTENTIAL_TOL: f64 = 1e-14;
/// A barrier within this fraction of the release energy is a separatrix: infinite period.
pub const SEPARATRIX_TOL: f64 = 1e-12;
/// How far (in release amplitudes from q_eq) the opposite turning point is searched for.
pub const SEARCH_LIMIT: f64 = 1e6;

/// Uniform steps from q_eq to the release: they set the finest sampling of the sign of F.
const RELEASE_STEPS: usize = 64;
/// Steps per amplitude on the far side, out to `FAR_FINE_RANGE` amplitudes; then each step is
/// 1/8 of the distance reached, so that the search limit costs about a hundred steps more.
const FAR_STEPS_PER_AMPLITUDE: f64 = 32.0;
const FAR_FINE_RANGE: f64 = 4.0;
/// Panel caps. Regular cases use a few tens; a kink or jump costs one panel per halving
/// (about 50 to reach 1e-14); the caps bound the time spent on a force the quadrature cannot
/// resolve (noise-limited cases end there, with their error estimate).
const STEP_PANELS: usize = 500;
const INNER_PANELS: usize = 500;
const OUTER_PANELS: usize = 1000;
/// The relative energy step that measures how sensitive T is to an energy error, and the
/// tolerance of that second period (enough for the sensitivity to about 1 %).
const SENSITIVITY_STEP: f64 = 1e-7;
const SENSITIVITY_TOL: f64 = 1e-9;
/// A release energy below this is lost in underflow once E - V is resolved near the turning
/// points: treated as released at the equilibrium.
const ENERGY_FLOOR: f64 = f64::MIN_POSITIVE * 1e50;
/// A quadrature's error estimate cannot be driven below the rounding of its nodes' sum.
const ROUNDOFF: f64 = 50.0 * f64::EPSILON;

/// The period from rest at q(0) = q_eq + amplitude (amplitude of either sign).
///
/// The potential V(q), the integral of F from q_eq, is computed by adaptive Gauss-Kronrod
/// quadrature; the opposite turning point q* (V(q*) = V(release) on the other side of q_eq)
/// is bracketed by stepping outward and refined by safeguarded Newton (V' = F) to rounding;
/// the period integral is regularised at both turning points and integrated adaptively to
/// `PERIOD_TOL` relative, its error estimate including the errors of the potentials it is
/// built from. Barriers of V lower than the release energy are passed over, as the motion does.
pub fn period(osc: &Oscillator, amplitude: f64) -> Result<Period, PeriodError> {
    let m = osc.mass;
    let q_eq = osc.equilibrium;
    if !(m.is_finite() && m > 0.0) {
        return Err(PeriodError::Argument(format!(
            "the mass must be positive and finite (got {m})"
        )));
    }
    if !q_eq.is_finite() {
        return Err(PeriodError::Argument(format!(
            "the equilibrium position must be finite (got {q_eq})"
        )));
    }
    if !amplitude.is_finite() || !(q_eq + amplitude).is_finite() {
        return Err(PeriodError::Argument(format!(
            "the release amplitude must be finite (got {amplitude})"
        )));
    }
    if amplitude == 0.0 || amplitude.abs() <= AT_EQUILIBRIUM * q_eq.abs() {
        return Err(PeriodError::AtEquilibrium);
    }
    let f_eq = (osc.force)(q_eq);
    if !f_eq.is_finite() {
        return Err(PeriodError::Argument(format!(
            "the force is not finite at the equilibrium q = {q_eq} (F = {f_eq})"
        )));
    }

    let release = Side {
        osc,
        sigma: amplitude.signum(),
    };
    let far = Side {
        osc,
        sigma: -amplitude.signum(),
    };
    let dr = amplitude.abs();
    let (energy, energy_error) = release_energy(&release, dr)?;
    let (df, gap_error) = far_turning_point(&far, dr, energy)?;
    let timed = period_integral(m, &release, dr, &far, df, PERIOD_TOL)?;
    let t = timed.period;
    // The two halves of the integral stand for the energies V(release) and V(q*), which differ
    // by the errors of E and of the root; how much that moves T is measured, because near a
    // separatrix it is amplified by orders of magnitude.
    // The quadratures' estimates do not count the final roundings of E and of V(q*) (half an
    // ulp each, the sums being compensated): an ulp each is added.
    let energy_mismatch = (energy_error + gap_error) / energy + 2.0 * f64::EPSILON;
    if !timed.converged {
        return Err(PeriodError::NotConverged {
            estimate: t,
            error: timed.error + t * energy_mismatch,
        });
    }
    let sensitivity = energy_sensitivity(m, &release, dr, &far, df, energy, t);
    let error = timed.error + sensitivity * t * energy_mismatch;
    if error.is_nan() || error > PERIOD_TOL * t {
        return Err(PeriodError::NotConverged { estimate: t, error });
    }

    let q_release = q_eq + amplitude;
    let q_far = far.position(df);
    Ok(Period {
        period: t,
        frequency: 2.0 * PI / t,
        turning_points: (q_release.min(q_far), q_release.max(q_far)),
    })
}

/// The linear period 2 pi sqrt(m / F'(q_eq)), F' by the caller (given as `stiffness`).
/// Zero stiffness (a dead zone) gives infinity; a negative or non-finite stiffness, or a mass
/// that is not positive and finite, gives NaN.
pub fn linear_period(mass: f64, stiffness: f64) -> f64 {
    if !(mass.is_finite() && mass > 0.0 && stiffness.is_finite() && stiffness >= 0.0) {
        return f64::NAN;
    }
    if stiffness == 0.0 {
        return f64::INFINITY;
    }
    2.0 * PI * (mass / stiffness).sqrt()
}

/// Lindstedt-Poincare frequency estimate for q'' + w0^2 y + a2 y^2 + a3 y^3 = 0 (y = q - q_eq,
/// the coefficients being F's Taylor coefficients over m: w0^2 = F'(q_eq)/m, a2 = F''(q_eq)/(2m),
/// a3 = F'''(q_eq)/(6m)):  w = w0 (1 + (3 a3/(8 w0^2) - 5 a2^2/(12 w0^4)) A^2)   (Nayfeh & Mook,
/// Nonlinear Oscillations, sec. 4.1). Returned in rad/s.
///
/// It is an O(A^2) estimate. In Nayfeh & Mook A is the amplitude of the first harmonic; the
/// release displacement differs from it by a2 A^2 / (3 w0^2), so with a2 != 0 and A taken as the
/// release amplitude the estimate is off by O(A^3) (5/18 a2^3 A^3/w0^6 relative, for a3 = 0), and
/// by O(A^4) when a2 = 0. NaN when w0 is not positive and finite, or when the estimate is not
/// positive (the correction has outgrown the expansion).
pub fn lindstedt_frequency(w0: f64, a2: f64, a3: f64, amplitude: f64) -> f64 {
    if !(w0.is_finite() && w0 > 0.0) {
        return f64::NAN;
    }
    let w02 = w0 * w0;
    let w = w0
        * (1.0
            + (3.0 * a3 / (8.0 * w02) - 5.0 * a2 * a2 / (12.0 * w02 * w02))
                * amplitude
                * amplitude);
    if w > 0.0 {
        w
    } else {
        f64::NAN
    }
}

/// The complete elliptic integral of the first kind K(k) (modulus k, 0 <= k < 1) by the
/// arithmetic-geometric mean, K = pi / (2 AGM(1, sqrt(1 - k^2))) (Abramowitz & Stegun 17.6),
/// to full double precision. K is even in k; |k| = 1 gives infinity, |k| > 1 or NaN gives NaN.
pub fn elliptic_k(k: f64) -> f64 {
    let k = k.abs();
    if k.is_nan() || k > 1.0 {
        return f64::NAN;
    }
    if k == 1.0 {
        return f64::INFINITY;
    }
    // (1 - k)(1 + k) keeps k' accurate as k -> 1, where K is most sensitive to it.
    let mut a = 1.0_f64;
    let mut b = ((1.0 - k) * (1.0 + k)).sqrt();
    // The AGM converges quadratically: a handful of steps even for k' near 1e-300.
    for _ in 0..64 {
        if (a - b).abs() <= 2.0 * f64::EPSILON * a {
            break;
        }
        let next = 0.5 * (a + b);
        b = (a * b).sqrt();
        a = next;
    }
    PI / (a + b)
}

// ---------------------------------------------------------------------------------------------
// One side of the equilibrium.

/// The half-line q = q_eq + sigma d, d >= 0, on which g(d) = sigma F(q) is positive where F
/// restores, and V(q) = integral_0^d g.
struct Side<'s, 'a> {
    osc: &'s Oscillator<'a>,
    sigma: f64,
}

enum StepFailure {
    /// F was not finite at this distance.
    NonFinite(f64),
    Unconverged,
}

impl Side<'_, '_> {
    fn position(&self, d: f64) -> f64 {
        self.osc.equilibrium + self.sigma * d
    }

    fn g(&self, d: f64) -> f64 {
        self.sigma * (self.osc.force)(self.position(d))
    }

    /// The absolute rounding of the position handed to F, out to distance d: the jitter of F
    /// that no quadrature can integrate away (large when q_eq is large against the amplitude).
    fn arg_round(&self, d: f64) -> f64 {
        f64::EPSILON * (self.osc.equilibrium.abs() + d.abs())
    }

    /// integral_{d0}^{d1} g (d0 <= d1), the sampled (d, g) appended to `samples` when given.
    fn piece(
        &self,
        d0: f64,
        d1: f64,
        mut samples: Option<&mut Vec<(f64, f64)>>,
    ) -> Result<Quadrature, StepFailure> {
        let quad = integrate(
            |d| {
                let v = self.g(d);
                if let Some(s) = samples.as_deref_mut() {
                    s.push((d, v));
                }
                v
            },
            d0,
            d1,
            POTENTIAL_TOL,
            self.arg_round(d1),
            STEP_PANELS,
        )
        .map_err(StepFailure::NonFinite)?;
        if quad.converged {
            Ok(quad)
        } else {
            Err(StepFailure::Unconverged)
        }
    }

    /// `piece`, its failure turned into the refusal the user sees.
    fn piece_or_refuse(
        &self,
        d0: f64,
        d1: f64,
        samples: Option<&mut Vec<(f64, f64)>>,
    ) -> Result<Quadrature, PeriodError> {
        self.piece(d0, d1, samples)
            .map_err(|failure| self.refusal(failure, d0, d1))
    }

    fn refusal(&self, failure: StepFailure, d0: f64, d1: f64) -> PeriodError {
        match failure {
            StepFailure::NonFinite(d) => non_finite_force(self.position(d)),
            StepFailure::Unconverged => PeriodError::Argument(format!(
                "the potential (the integral of F) could not be computed to {POTENTIAL_TOL:e} \
                 relative between q = {} and q = {}: is F singular there?",
                self.position(d0),
                self.position(d1)
            )),
        }
    }

    /// The end of the restoring stretch in [lo, hi], where g(lo) > 0 > g(hi): a maximum of V
    /// (a saddle), by bisection on the sign of F to the resolution of f64. A stretch of F = 0 at
    /// the top of V gives its start; V is the same all along it.
    fn saddle_between(&self, mut lo: f64, mut hi: f64) -> f64 {
        for _ in 0..2100 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.g(mid) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

fn non_finite_force(q: f64) -> PeriodError {
    PeriodError::Argument(format!("the force F(q) is not finite at q = {q}"))
}

/// Finds the maxima of V along increasing d from the sign of g: a maximum lies between the
/// last restoring sample and the next anti-restoring one. Zero samples (a stretch of F = 0)
/// are neither.
#[derive(Default)]
struct BarrierTracker {
    last_restoring: Option<f64>,
}

impl BarrierTracker {
    fn feed(&mut self, d: f64, g: f64) -> Option<(f64, f64)> {
        if g > 0.0 {
            self.last_restoring = Some(d);
            None
        } else if g < 0.0 {
            self.last_restoring.take().map(|lo| (lo, d))
        } else {
            None
        }
    }
}

/// A running sum that carries the rounding error of each addition along (Neumaier's
/// compensated summation), so that a potential summed over hundreds of steps keeps the
/// precision of one: near a separatrix the period amplifies an energy error by 1e4 and more.
#[derive(Clone, Copy, Default)]
struct Sum {
    hi: f64,
    lo: f64,
}

impl Sum {
    fn add(self, x: f64) -> Sum {
        let hi = self.hi + x;
        let rounding = if self.hi.abs() >= x.abs() {
            (self.hi - hi) + x
        } else {
            (x - hi) + self.hi
        };
        Sum {
            hi,
            lo: self.lo + rounding,
        }
    }

    fn value(self) -> f64 {
        self.hi + self.lo
    }
}

/// A point of V along a side, with the error estimate of V there.
#[derive(Clone, Copy)]
struct Knot {
    d: f64,
    v: Sum,
    error: f64,
}

/// Known points of V along a side, increasing in d; V at any farther d is integrated from the
/// nearest one below it.
struct Potential {
    knots: Vec<Knot>,
}

impl Potential {
    fn new() -> Potential {
        Potential {
            knots: vec![Knot {
                d: 0.0,
                v: Sum::default(),
                error: 0.0,
            }],
        }
    }

    fn below(&self, d: f64) -> Knot {
        *self
            .knots
            .iter()
            .rev()
            .find(|k| k.d <= d)
            .unwrap_or(&self.knots[0])
    }

    fn at(&self, side: &Side, d: f64) -> Result<f64, PeriodError> {
        let k = self.below(d);
        Ok(k.v.add(side.piece_or_refuse(k.d, d, None)?.value).value())
    }
}

/// The release energy E = V(release) and its error estimate, after checking that the motion
/// from rest there does swing back through q_eq: F restores at the release and no barrier
/// between q_eq and the release is as high as E.
fn release_energy(side: &Side, dr: f64) -> Result<(f64, f64), PeriodError> {
    let mut samples = Vec::with_capacity(RELEASE_STEPS * 17);
    let mut potential = Potential::new();
    let (mut v, mut error) = (Sum::default(), 0.0);
    for i in 0..RELEASE_STEPS {
        let d0 = dr * i as f64 / RELEASE_STEPS as f64;
        let d1 = if i + 1 == RELEASE_STEPS {
            dr
        } else {
            dr * (i + 1) as f64 / RELEASE_STEPS as f64
        };
        let piece = side.piece_or_refuse(d0, d1, Some(&mut samples))?;
        v = v.add(piece.value);
        error += piece.error;
        potential.knots.push(Knot { d: d1, v, error });
    }
    let energy = v.value();
    let g_release = side.g(dr);
    let q_release = side.position(dr);
    if !g_release.is_finite() {
        return Err(non_finite_force(q_release));
    }
    if !energy.is_finite() {
        return Err(PeriodError::Argument(format!(
            "the potential energy at the release q = {q_release} overflows"
        )));
    }

    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    samples.push((dr, g_release));
    let mut tracker = BarrierTracker::default();
    let mut nearest_saddle = None;
    let mut blocking = None;
    for &(d, g) in &samples {
        if let Some((lo, hi)) = tracker.feed(d, g) {
            let ds = side.saddle_between(lo, hi);
            nearest_saddle = Some(ds);
            if potential.at(side, ds)? >= energy - SEPARATRIX_TOL * energy.abs() {
                blocking = Some(ds);
            }
        }
    }
    if let (true, Some(ds)) = (g_release < 0.0, nearest_saddle) {
        return Err(PeriodError::BeyondSaddle {
            saddle: side.position(ds),
        });
    }
    if let Some(ds) = blocking {
        return Err(PeriodError::BeyondSaddle {
            saddle: side.position(ds),
        });
    }
    if energy <= 0.0 {
        if energy == 0.0 || g_release == 0.0 {
            // At rest where F = 0 at the level of q_eq (inside a dead zone), or an energy lost to
            // underflow: nothing moves that can be timed.
            return Err(PeriodError::AtEquilibrium);
        }
        return Err(PeriodError::Argument(format!(
            "the potential at the release q = {q_release} is below that at q_eq = {}: q_eq is not \
             the bottom of the well the release lies in (is F(q_eq) = 0 with F'(q_eq) > 0?)",
            side.osc.equilibrium
        )));
    }
    if energy < ENERGY_FLOOR {
        return Err(PeriodError::AtEquilibrium);
    }
    // At rest on a (numerical) top or plateau of V above q_eq: an equilibrium of its own.
    // (F pushing outward with no barrier seen cannot reach here: V would fall below 0.)
    if g_release * dr <= SEPARATRIX_TOL * energy {
        return Err(PeriodError::BeyondSaddle { saddle: q_release });
    }
    Ok((energy, error))
}

/// The distance from q_eq of the opposite turning point, V = E, on `side`, and the error
/// estimate of V - E there (beyond that of E).
fn far_turning_point(side: &Side, dr: f64, energy: f64) -> Result<(f64, f64), PeriodError> {
    let fine = dr / FAR_STEPS_PER_AMPLITUDE;
    let limit = SEARCH_LIMIT * dr;
    let mut potential = Potential::new();
    let mut tracker = BarrierTracker::default();
    // The highest barrier passed over, as (V, d).
    let mut crossed: Option<(f64, f64)> = None;
    // Halved after a step that could not be integrated (a singularity of F ahead), regrown
    // after each one that could.
    let mut shrink = 1.0_f64;
    let escaped = |crossed: Option<(f64, f64)>| PeriodError::NotPeriodic {
        saddle: crossed.map(|(_, ds)| side.position(ds)),
    };
    let bracket = loop {
        let here = *potential.knots.last().unwrap_or(&potential.knots[0]);
        let d = here.d;
        if d >= limit {
            return Err(escaped(crossed));
        }
        let nominal = if d < FAR_FINE_RANGE * dr {
            fine
        } else {
            d / 8.0
        };
        let h = nominal * shrink;
        let d1 = d + h;
        let mut samples = Vec::new();
        let step = side.piece(d, d1, Some(&mut samples)).and_then(|p| {
            let g1 = side.g(d1);
            if g1.is_finite() {
                Ok((p, g1))
            } else {
                Err(StepFailure::NonFinite(d1))
            }
        });
        let (piece, g1) = match step {
            Ok(ok) => {
                shrink = (2.0 * shrink).min(1.0);
                ok
            }
            Err(failure) => {
                if 0.5 * h > 4.0 * f64::EPSILON * (d1 + dr) {
                    shrink *= 0.5;
                    continue;
                }
                // F blows up right ahead. Past a barrier, with F pushing outward, that is the
                // escape running away; otherwise the model is broken there.
                if let (StepFailure::NonFinite(_), Some(_)) = (&failure, crossed) {
                    if tracker.last_restoring.is_none() {
                        return Err(escaped(crossed));
                    }
                }
                return Err(side.refusal(failure, d, d1));
            }
        };
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        samples.push((d1, g1));
        let mut blocked = None;
        for &(d_sample, g) in &samples {
            if let Some((lo, hi)) = tracker.feed(d_sample, g) {
                let ds = side.saddle_between(lo, hi);
                let vs = potential.at(side, ds)?;
                if (vs - energy).abs() <= SEPARATRIX_TOL * energy {
                    return Err(PeriodError::NotPeriodic {
                        saddle: Some(side.position(ds)),
                    });
                }
                if vs > energy {
                    // Every knot lies below E, so the turning point is between the last knot
                    // before this barrier and the barrier, and it is the only crossing there
                    // (a lower barrier in between is passed over).
                    blocked = Some((potential.below(ds), ds, vs));
                    break;
                }
                if crossed.is_none_or(|(cv, _)| vs > cv) {
                    crossed = Some((vs, ds));
                }
            }
        }
        if let Some(b) = blocked {
            break b;
        }
        let v1 = here.v.add(piece.value);
        if v1.value() >= energy {
            break (here, d1, v1.value());
        }
        potential.knots.push(Knot {
            d: d1,
            v: v1,
            error: here.error + piece.error,
        });
    };
    let (knot, d1, v1) = bracket;
    let (df, error) = refine_turning_point(side, knot, energy, d1, v1 - energy)?;
    let g_far = side.g(df);
    if !g_far.is_finite() {
        return Err(non_finite_force(side.position(df)));
    }
    // V reaches E with no slope: an equilibrium at the turning point, approached forever.
    if g_far * (dr + df) <= SEPARATRIX_TOL * energy {
        return Err(PeriodError::NotPeriodic {
            saddle: Some(side.position(df)),
        });
    }
    Ok((df, error))
}

/// The root of G(d) = V(d) - E in [knot.d, d1], G(knot.d) < 0 <= G(d1) = gap1, by Newton
/// (G' = g) safeguarded by bisection (F = 0 stretches, flat V), to rounding; with the error
/// estimate of G at the root.
fn refine_turning_point(
    side: &Side,
    knot: Knot,
    energy: f64,
    d1: f64,
    gap1: f64,
) -> Result<(f64, f64), PeriodError> {
    let (d0, gap0) = (knot.d, (knot.v.hi - energy) + knot.v.lo);
    let (mut lo, mut hi) = (d0, d1);
    let mut error = knot.error;
    if gap1 == 0.0 {
        return Ok((d1, error));
    }
    // Regula falsi start: exact for a linear F, and inside the bracket.
    let mut x = (d0 + (d1 - d0) * (-gap0 / (gap1 - gap0))).clamp(d0, d1);
    if !(x > lo && x < hi) {
        x = 0.5 * (lo + hi);
    }
    for _ in 0..300 {
        let piece = side.piece_or_refuse(d0, x, None)?;
        let gx = gap0 + piece.value;
        error = knot.error + piece.error + gx.abs();
        if gx == 0.0 {
            return Ok((x, error));
        }
        if gx < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let slope = side.g(x);
        let newton = x - gx / slope;
        let next = if slope > 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - x).abs() <= 2.0 * f64::EPSILON * x.abs() || !(next > lo && next < hi) {
            return Ok((next.clamp(lo, hi), error));
        }
        x = next;
    }
    Ok((0.5 * (lo + hi), error))
}

enum InnerFailure {
    NonFinite(f64),
    EnergyExceeded(f64),
}

/// A period with its error estimate, from the quadrature and from the potentials inside it.
struct Timed {
    period: f64,
    error: f64,
    converged: bool,
}

/// T = 2 integral_{q_low}^{q_high} sqrt(m / (2 (E - V))) dq with the turning points at
/// distances `dr` (release side) and `df` (far side) from q_eq, to relative tolerance `tol`.
fn period_integral(
    m: f64,
    release: &Side,
    dr: f64,
    far: &Side,
    df: f64,
    tol: f64,
) -> Result<Timed, PeriodError> {
    let h = 0.5 * (dr + df);
    let sides = [(release, dr), (far, df)];
    let mut failure: Option<InnerFailure> = None;
    // (u, error of the integrand there caused by the errors of E - V), for its integral.
    let mut inner: Vec<(f64, f64)> = Vec::new();
    // As u -> 0, E - V -> g(turning point) delta and the integrand tends to
    // sqrt(m h / g(turning point)) for each side.
    let at_turning_points: f64 = sides
        .iter()
        .map(|(side, dt)| (m * h / side.g(*dt)).sqrt())
        .sum();
    let integrand = |u: f64| -> f64 {
        if u == 0.0 {
            inner.push((0.0, 0.0));
            return at_turning_points;
        }
        let s = (0.5 * u).sin();
        let delta = 2.0 * h * s * s;
        let (mut sum, mut err) = (0.0, 0.0);
        for (side, dt) in sides {
            // E - V at distance delta inward of the turning point: the integral of F from
            // there to the turning point, so that it keeps its relative precision however
            // small it is.
            let arg_round = side.arg_round(dt + delta);
            match integrate(
                |t| side.g(dt - t),
                0.0,
                delta,
                POTENTIAL_TOL,
                arg_round,
                INNER_PANELS,
            ) {
                Ok(quad) if quad.value > 0.0 => {
                    let term = h * u.sin() * m.sqrt() / (2.0 * quad.value).sqrt();
                    sum += term;
                    // E - V enters as its inverse square root: half its relative error.
                    err += 0.5 * term * quad.error / quad.value;
                }
                Ok(_) => {
                    failure = Some(InnerFailure::EnergyExceeded(side.position(dt - delta)));
                    return f64::NAN;
                }
                Err(t) => {
                    failure = Some(InnerFailure::NonFinite(side.position(dt - t)));
                    return f64::NAN;
                }
            }
        }
        inner.push((u, err));
        sum
    };
    let outer = integrate(integrand, 0.0, FRAC_PI_2, tol, 0.0, OUTER_PANELS);
    let quad = match outer {
        Ok(quad) => quad,
        Err(_) => {
            return Err(match failure {
                Some(InnerFailure::NonFinite(q)) => non_finite_force(q),
                Some(InnerFailure::EnergyExceeded(q)) => PeriodError::Argument(format!(
                    "the potential reaches the release energy at q = {q}, between the turning \
                     points, although the sampled force showed no barrier there: F has structure \
                     finer than the quadrature resolves"
                )),
                None => PeriodError::Argument(
                    "the period integrand overflows (mass too large for the force?)".to_string(),
                ),
            })
        }
    };
    inner.sort_by(|a, b| a.0.total_cmp(&b.0));
    let inner_error: f64 = inner
        .windows(2)
        .map(|w| 0.5 * (w[1].0 - w[0].0) * (w[0].1 + w[1].1))
        .sum();
    let t = 2.0 * quad.value;
    if !t.is_finite() {
        return Err(PeriodError::Argument("the period overflows".to_string()));
    }
    Ok(Timed {
        period: t,
        error: 2.0 * (quad.error + inner_error),
        converged: quad.converged,
    })
}

/// (E / T) |dT/dE| for a mismatch of the far half's energy: the far turning point is moved
/// inward by the relative energy `SENSITIVITY_STEP` and the period recomputed (to a looser
/// tolerance: only the size of the change matters). About 1 for a regular well, large near a
/// separatrix; 1 / `SENSITIVITY_STEP` when even that step meets a barrier.
fn energy_sensitivity(
    m: f64,
    release: &Side,
    dr: f64,
    far: &Side,
    df: f64,
    energy: f64,
    t: f64,
) -> f64 {
    let unknown = 1.0 / SENSITIVITY_STEP;
    let df2 = df - SENSITIVITY_STEP * energy / far.g(df);
    if !(df2 > 0.0 && df2 < df) {
        return unknown;
    }
    let de = match far.piece(df2, df, None) {
        Ok(q) if q.value > 0.0 => q.value,
        _ => return unknown,
    };
    match period_integral(m, release, dr, far, df2, SENSITIVITY_TOL) {
        Ok(p) if p.converged => ((p.period - t) / t).abs() / (de / energy),
        _ => unknown,
    }
}

// ---------------------------------------------------------------------------------------------
// Adaptive Gauss-Kronrod quadrature.

/// Kronrod 15-point abscissae on [-1, 1], descending to 0; the odd entries are the Gauss
/// 7-point abscissae (Kronrod 1965; the values tabulated in Piessens et al., QUADPACK, 1983).
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];
/// Kronrod 15-point weights, for `XGK`.
const WGK: [f64; 8] = [
    0.022_935_322_010_529_225,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_18,
    0.140_653_259_715_525_92,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_83,
];
/// Gauss 7-point weights, for XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// The 15 Kronrod abscissae in ascending order.
const fn kronrod_nodes() -> [f64; 15] {
    let mut x = [0.0; 15];
    let mut i = 0;
    while i < 7 {
        x[i] = -XGK[i];
        x[14 - i] = XGK[i];
        i += 1;
    }
    x
}

/// The Lagrange basis of the 15 Kronrod abscissae evaluated at x = 1: sum_j L[j] f(x_j) is
/// the value at the end of the panel of the degree-14 interpolant of the nodes (and, mirrored,
/// at x = -1).
const fn lagrange_at_one() -> [f64; 15] {
    let x = kronrod_nodes();
    let mut l = [0.0; 15];
    let mut j = 0;
    while j < 15 {
        let mut p = 1.0;
        let mut k = 0;
        while k < 15 {
            if k != j {
                p *= (1.0 - x[k]) / (x[j] - x[k]);
            }
            k += 1;
        }
        l[j] = p;
        j += 1;
    }
    l
}

const END_EXTRAPOLATION: [f64; 15] = lagrange_at_one();

#[derive(Clone, Copy)]
struct Rule {
    value: f64,
    error: f64,
    abs: f64,
    /// max - min of f over the panel's samples.
    spread: f64,
}

/// The K15 value and its error estimate on [a, b], given f(a) and f(b); Err(x) where f is not
/// finite.
///
/// The estimate is |K15 - G7| plus an end check. |K15 - G7| alone is unreliable where f has a
/// kink: it vanishes wherever the two rules' errors, as functions of the kink's position,
/// cross (over a sweep of kink positions it underestimates in 14 % of them, by up to 160
/// times), and no Gauss-type node sees the last 0.85 % of the panel at either end, where
/// bisection puts kinks. The end check extrapolates the degree-14 interpolant of the 15 nodes
/// to both ends and compares it with f there: for one kink anywhere in the panel,
/// 2 h (|miss at a| + |miss at b|) is at least 1.07 times the K15 error (at least 2.2 times
/// for a jump; the minimum over all positions, see the test), while for smooth f it is of the
/// size of |K15 - G7| itself.
fn gauss_kronrod<F: FnMut(f64) -> f64>(
    f: &mut F,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
) -> Result<Rule, f64> {
    let mut eval = |x: f64| finite(f, x);
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    // Ascending node order, as `kronrod_nodes`.
    let mut fx = [0.0; 15];
    fx[7] = eval(c)?;
    for (i, &x) in XGK.iter().take(7).enumerate() {
        fx[i] = eval(c - h * x)?;
        fx[14 - i] = eval(c + h * x)?;
    }
    let mut kronrod = WGK[7] * fx[7];
    let mut gauss = WG[3] * fx[7];
    let mut abs = WGK[7] * fx[7].abs();
    for (i, &w) in WGK.iter().take(7).enumerate() {
        let pair = fx[i] + fx[14 - i];
        kronrod += w * pair;
        abs += w * (fx[i].abs() + fx[14 - i].abs());
        if i % 2 == 1 {
            gauss += WG[i / 2] * pair;
        }
    }
    let (mut at_b, mut at_a) = (0.0, 0.0);
    let (mut lo, mut hi) = (fa.min(fb), fa.max(fb));
    for (j, &l) in END_EXTRAPOLATION.iter().enumerate() {
        at_b += l * fx[j];
        at_a += l * fx[14 - j];
        lo = lo.min(fx[j]);
        hi = hi.max(fx[j]);
    }
    // The extrapolation sums 15 values with weights of total size 3.8: misses below that
    // many roundings of the largest value are no evidence of anything.
    let noise = 8.0 * f64::EPSILON * lo.abs().max(hi.abs());
    let miss = |f_end: f64, extrapolated: f64| ((f_end - extrapolated).abs() - noise).max(0.0);
    let end_miss = 2.0 * h.abs() * (miss(fb, at_b) + miss(fa, at_a));
    Ok(Rule {
        value: kronrod * h,
        error: ((kronrod - gauss) * h).abs() + end_miss,
        abs: abs * h.abs(),
        spread: hi - lo,
    })
}

/// f(x), or Err(x) when it is not finite.
fn finite<F: FnMut(f64) -> f64>(f: &mut F, x: f64) -> Result<f64, f64> {
    let y = f(x);
    if y.is_finite() {
        Ok(y)
    } else {
        Err(x)
    }
}

struct Panel {
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
    rule: Rule,
}

impl PartialEq for Panel {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Panel {}
impl PartialOrd for Panel {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Panel {
    fn cmp(&self, other: &Self) -> Ordering {
        self.rule.error.total_cmp(&other.rule.error)
    }
}

/// The result of `integrate`.
#[derive(Debug, Clone, Copy)]
pub struct Quadrature {
    pub value: f64,
    /// The sum of the panels' error estimates.
    pub error: f64,
    /// Whether `error` met the tolerance, or the noise floor below which no rule can go.
    pub converged: bool,
}

/// integral_a^b f by globally adaptive G7-K15 (with the end check of `gauss_kronrod`): the
/// panel with the largest error estimate is bisected until the total error is within rel_tol
/// of the value, or down to the noise floor, or until `max_panels` panels.
/// Err(x) when f is not finite at a node x.
///
/// The noise floor is the rounding of the sum (a few eps of the integral of |f|) and, when
/// f(x) is a force evaluated at a position rounded to about `arg_round` (absolute), the
/// jitter that rounding causes: about arg_round times the variation of f over each panel.
/// The returned error is the estimate either way: the caller sees what was reached.
pub fn integrate<F: FnMut(f64) -> f64>(
    mut f: F,
    a: f64,
    b: f64,
    rel_tol: f64,
    arg_round: f64,
    max_panels: usize,
) -> Result<Quadrature, f64> {
    if a == b {
        return Ok(Quadrature {
            value: 0.0,
            error: 0.0,
            converged: true,
        });
    }
    let fa = finite(&mut f, a)?;
    let fb = finite(&mut f, b)?;
    let first = gauss_kronrod(&mut f, a, b, fa, fb)?;
    let mut heap = BinaryHeap::new();
    heap.push(Panel {
        a,
        b,
        fa,
        fb,
        rule: first,
    });
    let jitter = 2.0 * arg_round.abs();
    let (mut value, mut error, mut abs, mut spread) =
        (first.value, first.error, first.abs, first.spread);
    let met = |value: f64, error: f64, abs: f64, spread: f64| {
        error
            <= (rel_tol * value.abs())
                .max(ROUNDOFF * abs)
                .max(jitter * spread)
    };
    let totals = |heap: &BinaryHeap<Panel>| {
        let (v, e, s, w) = heap
            .iter()
            .fold((Sum::default(), 0.0, 0.0, 0.0), |(v, e, s, w), p| {
                (
                    v.add(p.rule.value),
                    e + p.rule.error,
                    s + p.rule.abs,
                    w + p.rule.spread,
                )
            });
        (v.value(), e, s, w)
    };
    let mut converged = false;
    loop {
        if met(value, error, abs, spread) {
            // The running totals drift by cancellation: confirm on fresh sums.
            (value, error, abs, spread) = totals(&heap);
            if met(value, error, abs, spread) {
                converged = true;
                break;
            }
        }
        if heap.len() >= max_panels {
            break;
        }
        let Some(worst) = heap.pop() else { break };
        let mid = 0.5 * (worst.a + worst.b);
        if !(mid > worst.a.min(worst.b) && mid < worst.a.max(worst.b)) {
            heap.push(worst);
            break;
        }
        let fm = finite(&mut f, mid)?;
        let left = gauss_kronrod(&mut f, worst.a, mid, worst.fa, fm)?;
        let right = gauss_kronrod(&mut f, mid, worst.b, fm, worst.fb)?;
        value += left.value + right.value - worst.rule.value;
        error += left.error + right.error - worst.rule.error;
        abs += left.abs + right.abs - worst.rule.abs;
        spread += left.spread + right.spread - worst.rule.spread;
        heap.push(Panel {
            a: worst.a,
            b: mid,
            fa: worst.fa,
            fb: fm,
            rule: left,
        });
        heap.push(Panel {
            a: mid,
            b: worst.b,
            fa: fm,
            fb: worst.fb,
            rule: right,
        });
    }
    let (value, error, _, _) = totals(&heap);
    Ok(Quadrature {
        value,
        error,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    fn osc(mass: f64, force: &dyn Fn(f64) -> f64, equilibrium: f64) -> Oscillator<'_> {
        Oscillator {
            mass,
            force,
            equilibrium,
        }
    }

    #[test]
    fn gauss_kronrod_rules_are_exact_for_their_degrees() {
        // The Kronrod extension is unique: exactness to degree 22 (Gauss part: 13) pins down
        // every abscissa and weight, so this checks the tabulated constants.
        let x = kronrod_nodes();
        for n in 0..=22 {
            let exact = if n % 2 == 0 {
                2.0 / (n as f64 + 1.0)
            } else {
                0.0
            };
            let kronrod: f64 = (0..15).map(|j| WGK[j.min(14 - j)] * x[j].powi(n)).sum();
            assert!((kronrod - exact).abs() < 1e-15, "K15 degree {n}");
            if n <= 13 {
                let gauss: f64 = (0..4)
                    .map(|i| {
                        let xi = XGK[2 * i + 1];
                        let pair = if i == 3 { 1.0 } else { 2.0 };
                        WG[i] * pair * if n % 2 == 0 { xi.powi(n) } else { 0.0 }
                    })
                    .sum();
                assert!((gauss - exact).abs() < 1e-15, "G7 degree {n}");
            }
            if n <= 14 {
                // The end extrapolation reproduces polynomials of degree 14.
                let at_one: f64 = (0..15).map(|j| END_EXTRAPOLATION[j] * x[j].powi(n)).sum();
                assert!((at_one - 1.0).abs() < 1e-14, "end extrapolation degree {n}");
            }
        }
        let mut f = |x: f64| x.powi(14);
        assert!(gauss_kronrod(&mut f, -1.0, 1.0, 1.0, 1.0).unwrap().error > 1e-6);
    }

    #[test]
    fn error_estimate_bounds_a_kink_or_a_jump_anywhere_in_a_panel() {
        // One panel, the kink (or jump) swept across it: the estimate must cover the error
        // everywhere, the blind ends included.
        let n = 20000;
        let mut worst_kink = f64::INFINITY;
        let mut worst_jump = f64::INFINITY;
        for i in 0..n {
            let c = (i as f64 + 0.5) / n as f64;
            let mut kink = |x: f64| (x - c).abs();
            let r = gauss_kronrod(&mut kink, 0.0, 1.0, c, 1.0 - c).unwrap();
            let exact = 0.5 * (c * c + (1.0 - c) * (1.0 - c));
            worst_kink = worst_kink.min(r.error / (r.value - exact).abs());
            let mut jump = |x: f64| if x < c { 0.0 } else { 1.0 };
            let r = gauss_kronrod(&mut jump, 0.0, 1.0, 0.0, 1.0).unwrap();
            worst_jump = worst_jump.min(r.error / (r.value - (1.0 - c)).abs());
        }
        println!(
            "estimate / error, worst over positions: kink {worst_kink:.3}, jump {worst_jump:.3}"
        );
        assert!(worst_kink > 1.0 && worst_jump > 1.0);
    }

    #[test]
    fn adaptive_quadrature_handles_kinks_and_jumps() {
        let kink = |x: f64| (x - 0.3).abs();
        let q = integrate(kink, -1.0, 1.0, 1e-14, 0.0, 2000).unwrap();
        assert!(q.converged);
        let exact = 0.5 * 1.3 * 1.3 + 0.5 * 0.7 * 0.7;
        println!("kink: error {:e}", rel(q.value, exact));
        assert!(rel(q.value, exact) < 1e-14);
        let jump = |x: f64| if x < 0.123 { 1.0 } else { 2.0 };
        let q = integrate(jump, 0.0, 1.0, 1e-14, 0.0, 2000).unwrap();
        let exact = 0.123 + 2.0 * 0.877;
        println!("jump: error {:e}", rel(q.value, exact));
        assert!(q.converged && rel(q.value, exact) < 1e-14);
    }

    #[test]
    fn elliptic_k_known_values() {
        let cases = [
            (0.0, FRAC_PI_2),
            (1.0 / 2.0_f64.sqrt(), 1.854_074_677_301_371_9),
            (0.99, 3.356_600_523_361_192_3),
        ];
        for (k, exact) in cases {
            let e = rel(elliptic_k(k), exact);
            println!("K({k}) error {e:e}");
            assert!(e < 2e-16 * 4.0, "K({k}) = {} vs {exact}", elliptic_k(k));
        }
        assert_eq!(elliptic_k(1.0), f64::INFINITY);
        assert!(elliptic_k(1.5).is_nan());
        assert!(elliptic_k(f64::NAN).is_nan());
    }

    // 1.
    #[test]
    fn linear_spring_is_isochronous() {
        let (m, k) = (2.5_f64, 400.0);
        let exact = 2.0 * PI * (m / k).sqrt();
        assert!(rel(linear_period(m, k), exact) < 1e-15);
        let f = move |q: f64| k * q;
        let o = osc(m, &f, 0.0);
        let mut worst = 0.0_f64;
        for a in [1e-9, 1e-3, 0.1, 1.0, 7.0, 1e3] {
            for a in [a, -a] {
                let p = period(&o, a).unwrap();
                worst = worst.max(rel(p.period, exact));
                assert!(rel(p.frequency, (k / m).sqrt()) < 1e-13);
                let (lo, hi) = p.turning_points;
                assert!(rel(lo, -a.abs()) < 1e-14 && rel(hi, a.abs()) < 1e-14);
            }
        }
        println!("linear spring, q_eq = 0: worst relative error {worst:e}");
        assert!(worst < 1e-13);

        // Off the origin F = k (q - q_eq) cancels: the position q = q_eq + y is rounded to
        // eps |q_eq|, which limits the period to about eps |q_eq| / A relative. Large
        // amplitudes are unaffected; a tiny one is refused with its estimate and an error
        // that covers the truth.
        let q_eq = 0.3;
        let f = move |q: f64| k * (q - q_eq);
        let o = osc(m, &f, q_eq);
        let mut worst = 0.0_f64;
        for a in [0.01, 0.1, 1.0, 7.0] {
            for a in [a, -a] {
                worst = worst.max(rel(period(&o, a).unwrap().period, exact));
            }
        }
        println!("linear spring, q_eq = 0.3: worst relative error {worst:e}");
        assert!(worst < 1e-13);
        for a in [1e-4, 1e-6, -1e-8] {
            match period(&o, a) {
                Ok(p) => {
                    println!("q_eq = 0.3, A = {a}: error {:e}", rel(p.period, exact));
                    assert!(rel(p.period, exact) < PERIOD_TOL);
                }
                Err(PeriodError::NotConverged { estimate, error }) => {
                    println!(
                        "q_eq = 0.3, A = {a}: refused, estimate off by {:e}, error estimate {:e}",
                        rel(estimate, exact),
                        error / exact
                    );
                    assert!((estimate - exact).abs() <= error);
                }
                other => panic!("{a}: {other:?}"),
            }
        }
    }

    // 2.
    #[test]
    fn pendulum_against_elliptic_integral() {
        let (m, l, g) = (1.3, 0.7, 9.81);
        let f = move |q: f64| m * g * l * q.sin();
        let o = osc(m * l * l, &f, 0.0);
        let mut worst = 0.0_f64;
        for q0 in [0.1_f64, 1.0, 2.0, 3.0] {
            let exact = 4.0 * (l / g).sqrt() * elliptic_k((0.5 * q0).sin());
            for a in [q0, -q0] {
                let p = period(&o, a).unwrap();
                let e = rel(p.period, exact);
                println!("pendulum q0 = {a}: T = {} error {e:e}", p.period);
                worst = worst.max(e);
                assert!(rel(p.turning_points.0, -q0) < 1e-13);
                assert!(rel(p.turning_points.1, q0) < 1e-13);
            }
        }
        assert!(worst < 1e-11, "{worst:e}");
        // Over the top at pi, and released in the next well: the barrier at pi stops it.
        for (a, s) in [(3.5, PI), (-3.5, -PI), (7.0, PI)] {
            match period(&o, a) {
                Err(PeriodError::BeyondSaddle { saddle }) => {
                    assert!((saddle - s).abs() < 1e-14, "{a}: {saddle}")
                }
                other => panic!("{a}: {other:?}"),
            }
        }
    }

    /// x'' + w0^2 x + eps x^3 = 0 from rest at A: T = 4 K(k) / sqrt(w0^2 + eps A^2),
    /// k^2 = eps A^2 / (2 (w0^2 + eps A^2)) (from the energy integral with x = A cos(phi)).
    fn duffing_hardening_period(w02: f64, eps: f64, a: f64) -> f64 {
        let s = w02 + eps * a * a;
        4.0 * elliptic_k((eps * a * a / (2.0 * s)).sqrt()) / s.sqrt()
    }

    // 3.
    #[test]
    fn hardening_spring_of_the_examples() {
        let f = |q: f64| 1000.0 * q + 4000.0 * q.powi(3);
        let o = osc(20.0, &f, 0.0);
        let p = period(&o, 0.2).unwrap();
        let exact = duffing_hardening_period(50.0, 200.0, 0.2);
        println!(
            "hardening: T = {:.17} (closed form {exact:.17}, error {:e}), linear {:.17}",
            p.period,
            rel(p.period, exact),
            linear_period(20.0, 1000.0)
        );
        assert!(rel(p.period, 0.8398) < 2e-3);
        assert!(rel(p.period, exact) < 1e-12);
        assert!(rel(linear_period(20.0, 1000.0), 0.8886) < 2e-4);
        assert!(rel(p.turning_points.0, -0.2) < 1e-14);
    }

    // 4.
    #[test]
    fn softening_duffing_up_to_the_saddle() {
        let f = |x: f64| x - 0.1 * x.powi(3);
        let o = osc(1.0, &f, 0.0);
        // The same energy integral with the opposite sign of eps: T = 4 K(k) / sqrt(1 - r),
        // r = eps A^2 / 2, k^2 = r / (1 - r) (K of a negative parameter, A & S 17.4.17).
        let exact = |a: f64| {
            let r = 0.1 * a * a / 2.0;
            4.0 * elliptic_k((r / (1.0 - r)).sqrt()) / (1.0 - r).sqrt()
        };
        let mut last = 0.0;
        for a in [0.5, 1.0, 2.0, 3.0, 3.1, 3.15, 3.155, 3.16, 3.162] {
            // Near the separatrix the period is ill-conditioned: an energy error is amplified
            // 1.6e3 times at A = 3.155 (1e-4 below the saddle's energy), 1.4e4 times at 3.16,
            // 2.5e5 times at 3.162; with the ulps of E and V(q*) that is past 1e-12, and the
            // honest answer is the estimate with its error.
            let t = match period(&o, a) {
                Ok(p) => {
                    let e = rel(p.period, exact(a));
                    println!("softening A = {a}: T = {} error {e:e}", p.period);
                    assert!(e < 1e-11, "{a}: {e:e}");
                    p.period
                }
                Err(PeriodError::NotConverged { estimate, error }) => {
                    println!(
                        "softening A = {a}: refused, estimate {estimate} off by {:e}, error \
                         estimate {:e}",
                        rel(estimate, exact(a)),
                        error / estimate
                    );
                    assert!(a > 3.15, "{a}");
                    assert!((estimate - exact(a)).abs() <= error);
                    estimate
                }
                other => panic!("{a}: {other:?}"),
            };
            assert!(t > last);
            last = t;
        }
        for a in [3.2, -3.2, 5.0] {
            match period(&o, a) {
                Err(PeriodError::BeyondSaddle { saddle }) => {
                    assert!(rel(saddle.abs(), 10.0_f64.sqrt()) < 1e-14);
                    assert_eq!(saddle.signum(), a.signum());
                }
                other => panic!("{a}: {other:?}"),
            }
        }
    }

    /// The time from rest at q0 to the next return to rest on the release side, by RK4 with
    /// step dt, the last step cut by bisection at v = 0.
    fn rk4_period(f: &dyn Fn(f64) -> f64, m: f64, q0: f64, dt: f64) -> f64 {
        let step = |(q, v): (f64, f64), h: f64| {
            let acc = |q: f64| -f(q) / m;
            let (k1q, k1v) = (v, acc(q));
            let (k2q, k2v) = (v + 0.5 * h * k1v, acc(q + 0.5 * h * k1q));
            let (k3q, k3v) = (v + 0.5 * h * k2v, acc(q + 0.5 * h * k2q));
            let (k4q, k4v) = (v + h * k3v, acc(q + h * k3q));
            (
                q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q),
                v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
            )
        };
        // Released on the positive side the velocity first goes negative; the period ends
        // when it comes back from positive through zero.
        let s = q0.signum();
        let mut state = (q0, 0.0);
        let mut t = 0.0;
        let mut half = false;
        loop {
            let next = step(state, dt);
            if !half && s * next.1 > 0.0 && t > 0.0 {
                half = true;
            }
            if half && s * next.1 <= 0.0 {
                let (mut lo, mut hi) = (0.0, dt);
                for _ in 0..100 {
                    let mid = 0.5 * (lo + hi);
                    if s * step(state, mid).1 > 0.0 {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return t + 0.5 * (lo + hi);
            }
            state = next;
            t += dt;
        }
    }

    // 5.
    #[test]
    fn asymmetric_quadratic_force() {
        let f = |q: f64| q + q * q;
        let v = |q: f64| q * q / 2.0 + q * q * q / 3.0;
        let o = osc(1.0, &f, 0.0);
        for a in [0.3, -0.3] {
            let p = period(&o, a).unwrap();
            let far = if a > 0.0 {
                p.turning_points.0
            } else {
                p.turning_points.1
            };
            assert!(far * a < 0.0);
            let e_v = rel(v(far), v(a));
            let brute = rk4_period(&f, 1.0, a, 1e-3);
            let e_t = rel(p.period, brute);
            println!(
                "quadratic A = {a}: q* = {far}, |V(q*)/V(A) - 1| = {e_v:e}, T = {} vs RK4 {brute}: {e_t:e}",
                p.period
            );
            assert!(e_v < 1e-14);
            assert!(e_t < 1e-10);
        }
        // Over the saddle at -1 (V = 1/6 < V(0.6) = 0.252): it never comes back.
        match period(&o, 0.6) {
            Err(PeriodError::NotPeriodic { saddle: Some(s) }) => assert!((s + 1.0).abs() < 1e-14),
            other => panic!("{other:?}"),
        }
        // Released past the saddle on its own side.
        match period(&o, -1.2) {
            Err(PeriodError::BeyondSaddle { saddle }) => assert!((saddle + 1.0).abs() < 1e-14),
            other => panic!("{other:?}"),
        }
    }

    // 6.
    #[test]
    fn gap_spring_dead_zone() {
        let (k, g, m) = (1000.0, 0.01, 1.0);
        let f = move |q: f64| {
            if q > g {
                k * (q - g)
            } else if q < -g {
                k * (q + g)
            } else {
                0.0
            }
        };
        let o = osc(m, &f, 0.0);
        let w = (k / m).sqrt();
        for a in [0.05_f64, -0.05, 0.0101, 0.5] {
            let v_max = w * (a.abs() - g);
            let exact = 4.0 * (g / v_max + FRAC_PI_2 / w);
            let p = period(&o, a).unwrap();
            let e = rel(p.period, exact);
            println!(
                "gap A = {a}: T = {} (closed form {exact}) error {e:e}",
                p.period
            );
            assert!(e < 1e-10, "{a}: {e:e}");
        }
        // At rest inside the gap: nothing moves.
        assert_eq!(period(&o, 0.005), Err(PeriodError::AtEquilibrium));
        assert_eq!(period(&o, -0.01), Err(PeriodError::AtEquilibrium));
    }

    #[test]
    fn asymmetric_gap_spring() {
        // Different stiffnesses beyond the gap on each side: half a harmonic cycle on each
        // side, and two crossings of the gap at the speed sqrt(2E/m).
        let (k1, k2, g, m) = (800.0, 50.0, 0.02, 3.0);
        let f = move |q: f64| {
            if q > g {
                k1 * (q - g)
            } else if q < -g {
                k2 * (q + g)
            } else {
                0.0
            }
        };
        let o = osc(m, &f, 0.0);
        for a in [0.03_f64, 0.2, -0.1, -1.0] {
            let k = if a > 0.0 { k1 } else { k2 };
            let v = (k * (a.abs() - g).powi(2) / m).sqrt();
            let exact = PI * (m / k1).sqrt() + PI * (m / k2).sqrt() + 4.0 * g / v;
            let p = period(&o, a).unwrap();
            let e = rel(p.period, exact);
            println!("asymmetric gap A = {a}: T = {} error {e:e}", p.period);
            assert!(e < 1e-11, "{a}: {e:e}");
        }
    }

    #[test]
    fn a_barrier_on_the_far_side_blocks_or_is_passed_over() {
        // V = q^2/2 + 0.3 exp(-(q+1)^2/0.02): a barrier 0.82 high at q = -1.037, a dip
        // behind it. Released with less energy the motion turns in front of it; with more it
        // runs over it, through the dip, and turns beyond.
        let f = |q: f64| q - 30.0 * (q + 1.0) * (-(q + 1.0).powi(2) / 0.02).exp();
        let v = |q: f64| q * q / 2.0 + 0.3 * (-(q + 1.0).powi(2) / 0.02).exp();
        let o = osc(1.0, &f, 0.0);
        for (a, in_front) in [(1.2, true), (1.4, false)] {
            let p = period(&o, a).unwrap();
            let q_star = p.turning_points.0;
            let brute = rk4_period(&f, 1.0, a, 1e-4);
            let e_t = rel(p.period, brute);
            println!(
                "barrier A = {a}: q* = {q_star}, V error {:e}, T = {} vs RK4 {brute}: {e_t:e}",
                rel(v(q_star), v(a)),
                p.period
            );
            assert_eq!(q_star > -1.037, in_front);
            assert!(rel(v(q_star), v(a)) < 1e-14);
            assert!(e_t < 1e-9);
        }
    }

    #[test]
    fn preloaded_spring_with_a_jump_in_force() {
        // F = k q + F0 sign(q): on each side a harmonic motion about -+F0/k, of amplitude
        // A + b (b = F0/k), reaching q = 0 after arccos(b / (A + b)) / w.
        let (k, f0, m) = (50.0, 3.0, 2.0);
        let f = move |q: f64| {
            k * q
                + if q > 0.0 {
                    f0
                } else if q < 0.0 {
                    -f0
                } else {
                    0.0
                }
        };
        let o = osc(m, &f, 0.0);
        let (w, b) = ((k / m).sqrt(), f0 / k);
        for a in [0.01_f64, 0.3, -2.0] {
            let exact = 4.0 * (b / (a.abs() + b)).acos() / w;
            let p = period(&o, a).unwrap();
            let e = rel(p.period, exact);
            println!("preload A = {a}: T = {} error {e:e}", p.period);
            assert!(e < 1e-10, "{a}: {e:e}");
        }
    }

    #[test]
    fn force_with_a_pole_beyond_the_turning_point() {
        // F = q / (1 - q): V = -q - ln(1 - q) rises without bound towards the pole at q = 1,
        // and the outward steps must not step over it.
        let f = |q: f64| q / (1.0 - q);
        let o = osc(1.0, &f, 0.0);
        let v = |q: f64| -q - (-q).ln_1p();
        let p = period(&o, -5.0).unwrap();
        let q_star = p.turning_points.1;
        let brute = rk4_period(&f, 1.0, -5.0, 2e-5);
        let e_v = rel(v(q_star), v(-5.0));
        let e_t = rel(p.period, brute);
        println!(
            "pole A = -5: q* = {q_star}, V error {e_v:e}, T = {} vs RK4 {brute}: {e_t:e}",
            p.period
        );
        assert!(q_star < 1.0 && q_star > 0.98);
        assert!(e_v < 1e-13);
        assert!(e_t < 1e-9);
        // 1 - q* = 1.6e-8: F there jitters by 1e-8 relative with the rounding of q; the
        // answer is a period or a refusal with its estimate, never a wrong number.
        match period(&o, -20.0) {
            Ok(p) => assert!(p.turning_points.1 < 1.0),
            Err(PeriodError::NotConverged { estimate, error }) => {
                println!("pole A = -20: refused, estimate {estimate} error {error:e}");
                assert!(estimate.is_finite() && error < 1e-6 * estimate);
            }
            other => panic!("{other:?}"),
        }
    }

    // 7.
    #[test]
    fn lindstedt_error_shrinks_like_a_to_the_fourth() {
        let f = |q: f64| 1000.0 * q + 4000.0 * q.powi(3);
        let o = osc(20.0, &f, 0.0);
        let (w0, a2, a3) = ((50.0_f64).sqrt(), 0.0, 24000.0 / 6.0 / 20.0);
        let diff = |a: f64| {
            let exact = period(&o, a).unwrap().frequency;
            (lindstedt_frequency(w0, a2, a3, a) - exact) / exact
        };
        // Exact: w / w0 = 1 + 3x/8 - 21x^2/256 + ..., x = a3 A^2 / w0^2 (from the closed form).
        let mut prev: Option<f64> = None;
        for a in [0.04, 0.02, 0.01, 0.005] {
            let d = diff(a);
            let x = a3 * a * a / (w0 * w0);
            println!(
                "Lindstedt A = {a}: relative difference {d:e}, / x^2 = {:.6} (21/256 = {:.6}){}",
                d / (x * x),
                21.0 / 256.0,
                prev.map_or(String::new(), |p| format!(
                    ", ratio to the previous {:.4}",
                    p / d
                ))
            );
            if let Some(p) = prev {
                assert!((p / d - 16.0).abs() < 1.0, "{}", p / d);
            }
            assert!((d / (x * x) / (21.0 / 256.0) - 1.0).abs() < 0.05);
            prev = Some(d);
        }
    }

    #[test]
    fn lindstedt_quadratic_term() {
        // F = q + q^2: w0 = 1, a2 = 1, a3 = 0. With the release amplitude r the estimate
        // misses +5/18 r^3 (the first harmonic's amplitude is r + r^2/3), which confirms the
        // -5/12 coefficient: a wrong one would leave an r^2 error.
        let f = |q: f64| q + q * q;
        let o = osc(1.0, &f, 0.0);
        for r in [0.02, 0.01, 0.005, -0.005] {
            let exact = period(&o, r).unwrap().frequency;
            let d = (lindstedt_frequency(1.0, 1.0, 0.0, r) - exact) / exact;
            println!(
                "Lindstedt quadratic r = {r}: difference / r^3 = {:.5}",
                d / r.powi(3)
            );
            assert!((d / r.powi(3) / (5.0 / 18.0) - 1.0).abs() < 0.1);
        }
    }

    #[test]
    fn refusals_carry_reasons() {
        let f = |q: f64| q;
        let o = osc(1.0, &f, 0.0);
        assert_eq!(period(&o, 0.0), Err(PeriodError::AtEquilibrium));
        assert_eq!(period(&o, 1e-300), Err(PeriodError::AtEquilibrium));
        let o2 = osc(1.0, &f, 1.0);
        assert_eq!(period(&o2, 1e-13), Err(PeriodError::AtEquilibrium));
        for bad in [f64::NAN, f64::INFINITY] {
            assert!(matches!(period(&o, bad), Err(PeriodError::Argument(_))));
        }
        for m in [0.0, -1.0, f64::NAN] {
            assert!(matches!(
                period(&osc(m, &f, 0.0), 1.0),
                Err(PeriodError::Argument(_))
            ));
        }
        let nan_force = |q: f64| if q < -0.5 { f64::NAN } else { q };
        match period(&osc(1.0, &nan_force, 0.0), 1.0) {
            Err(PeriodError::Argument(msg)) => assert!(msg.contains("not finite"), "{msg}"),
            other => panic!("{other:?}"),
        }
        // q_eq at the top of the potential.
        let inverted = |q: f64| -q;
        assert!(matches!(
            period(&osc(1.0, &inverted, 0.0), 1.0),
            Err(PeriodError::Argument(_))
        ));
        // A force that fades: V tends to 1 - no turning point for E >= 1.
        let fading = |q: f64| {
            if q >= 0.0 {
                q
            } else {
                q / (1.0 + q * q).powf(1.5)
            }
        };
        assert_eq!(
            period(&osc(1.0, &fading, 0.0), 2.0),
            Err(PeriodError::NotPeriodic { saddle: None })
        );
        assert!(period(&osc(1.0, &fading, 0.0), 1.0).is_ok());
        for e in [
            PeriodError::AtEquilibrium,
            PeriodError::NotPeriodic { saddle: None },
            PeriodError::NotPeriodic { saddle: Some(1.0) },
            PeriodError::BeyondSaddle { saddle: 1.0 },
            PeriodError::NotConverged {
                estimate: 1.0,
                error: 0.1,
            },
            PeriodError::Argument("x".into()),
        ] {
            assert!(!e.to_string().is_empty());
        }
        // Released exactly on top of the pendulum's saddle: it stays there.
        let pendulum = |q: f64| q.sin();
        match period(&osc(1.0, &pendulum, 0.0), PI) {
            Err(PeriodError::BeyondSaddle { saddle }) => assert_eq!(saddle, PI),
            other => panic!("{other:?}"),
        }
        // A one-sided spring: nothing holds it on the other side.
        let one_sided = |q: f64| if q > 0.0 { q } else { 0.0 };
        assert_eq!(
            period(&osc(1.0, &one_sided, 0.0), 1.0),
            Err(PeriodError::NotPeriodic { saddle: None })
        );
        assert!(linear_period(1.0, -1.0).is_nan());
        assert_eq!(linear_period(1.0, 0.0), f64::INFINITY);
        assert!(lindstedt_frequency(0.0, 0.0, 0.0, 1.0).is_nan());
    }
}
