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
mod tests;
