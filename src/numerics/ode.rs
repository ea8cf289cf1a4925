//! Time integration of first-order systems y' = g(t, y), the form a caller gives
//! M q'' + f(q, q', t) = F(t): adaptive Dormand-Prince 5(4) for non-stiff models, the
//! stiffly accurate Rosenbrock method RODAS4 for stiff ones, and classical fixed-step RK4.
//! Every method hands each accepted step to the caller with its continuous extension; the
//! adaptive two also locate events (sign changes of caller functions) on it.
//!
//! Failures are values, never panics: a bad argument, a state or rate that stops being
//! finite, a step that collapses and a step budget that runs out each have an `OdeError`.
//!
//! Sources (cited below by the short names):
//! - [HNW I]  E. Hairer, S. P. Norsett, G. Wanner, *Solving Ordinary Differential
//!   Equations I*, 2nd ed., Springer 1993.
//! - [HNW II] E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
//!   Springer 1996.
//! - [DP80]   J. R. Dormand, P. J. Prince, "A family of embedded Runge-Kutta formulae",
//!   J. Comput. Appl. Math. 6 (1980) 19-26.
//! - [Sh86]   L. F. Shampine, "Some practical Runge-Kutta formulas", Math. Comp. 46 (1986)
//!   135-150.
//! - [Gu94]   K. Gustafsson, "Control-theoretic techniques for stepsize selection in implicit
//!   Runge-Kutta methods", ACM TOMS 20 (1994) 496-517.
//! - [DJ71]   M. Dowell, P. Jarratt, "A modified regula falsi method for computing the root
//!   of an equation", BIT 11 (1971) 168-174 (the Illinois method).
//! - [GVL]    G. H. Golub, C. F. Van Loan, *Matrix Computations*, 4th ed., 2013, Alg. 3.4.1.

use std::fmt;

// ---------------------------------------------------------------------------------------
// The public interface
// ---------------------------------------------------------------------------------------

/// A first-order system y' = g(t, y).
pub trait OdeSystem {
    /// Number of components of y.
    fn len(&self) -> usize;
    /// True when the system has no components.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// dy = g(t, y).
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]);
    /// The Jacobian dg/dy at (t, y), row-major n x n, into `jac` (len n*n). Return false when
    /// the system does not provide one (then the implicit method builds it by finite
    /// differences of `rhs`).
    fn jacobian(&mut self, _t: f64, _y: &[f64], _jac: &mut [f64]) -> bool {
        false
    }
    /// The partial derivative dg/dt at (t, y) into `dgdt` (len n). Return false when the
    /// system does not provide it (then the Rosenbrock method takes a one-sided difference
    /// in t, two extra `rhs` calls per attempted step). An autonomous system may fill zeros
    /// and return true.
    fn time_derivative(&mut self, _t: f64, _y: &[f64], _dgdt: &mut [f64]) -> bool {
        false
    }
}

/// Event functions: the integrator locates every sign change of each g_i(t, y) inside a step.
pub trait Events {
    fn count(&self) -> usize;
    fn eval(&mut self, t: f64, y: &[f64], g: &mut [f64]);
    /// Called at a located event (which = the index whose sign changed; t and y at the event,
    /// y may be modified, e.g. a velocity reset). Return what to do next.
    fn on_event(&mut self, which: usize, t: f64, y: &mut [f64]) -> EventAction;
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventAction {
    Continue,
    Stop,
}

/// No events.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoEvents;

impl Events for NoEvents {
    fn count(&self) -> usize {
        0
    }
    fn eval(&mut self, _t: f64, _y: &[f64], _g: &mut [f64]) {}
    fn on_event(&mut self, _which: usize, _t: f64, _y: &mut [f64]) -> EventAction {
        EventAction::Continue
    }
}

/// Error tolerances: a step is accepted when every component i of its error estimate is
/// within atol_i + rtol * max(|y0_i|, |y1_i|) (the maximum norm).
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerance {
    pub rtol: f64,
    /// Per component (len n), each > 0; +infinity leaves a component uncontrolled.
    pub atol: Vec<f64>,
}

impl Tolerance {
    /// The same absolute tolerance for all n components.
    pub fn uniform(rtol: f64, atol: f64, n: usize) -> Tolerance {
        Tolerance {
            rtol,
            atol: vec![atol; n],
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    pub tol: Tolerance,
    /// None: chosen automatically ([HNW I], II.4, "Starting step size").
    pub h_initial: Option<f64>,
    /// f64::INFINITY for none.
    pub h_max: f64,
    /// Accepted + rejected steps; exceeding it is an error.
    pub max_steps: usize,
}

impl Settings {
    /// Automatic first step, no step limit, a budget of a million steps.
    pub fn new(tol: Tolerance) -> Settings {
        Settings {
            tol,
            h_initial: None,
            h_max: f64::INFINITY,
            max_steps: 1_000_000,
        }
    }
}

/// An accepted step with its dense output.
#[derive(Clone, Copy)]
pub struct Step<'a> {
    t0: f64,
    t1: f64,
    y0: &'a [f64],
    y1: &'a [f64],
    // The polynomial lives on the step as the method took it, [t0, t0 + h] from y0 to
    // y_end; a step cut short at an event keeps it and ends earlier (t1 < t0 + h).
    h: f64,
    y_end: &'a [f64],
    dense: Dense<'a>,
}

#[derive(Clone, Copy)]
enum Dense<'a> {
    /// Dormand-Prince stage derivatives k1, k3, k4, k5, k6, k7 (k2 has zero weight).
    Dopri([&'a [f64]; 6]),
    /// RODAS4 stage increments u1..u5.
    Rodas([&'a [f64]; 5]),
    /// Slopes at both ends, for cubic Hermite interpolation.
    Hermite(&'a [f64], &'a [f64]),
}

impl Step<'_> {
    pub fn t0(&self) -> f64 {
        self.t0
    }
    pub fn t1(&self) -> f64 {
        self.t1
    }
    pub fn y0(&self) -> &[f64] {
        self.y0
    }
    pub fn y1(&self) -> &[f64] {
        self.y1
    }

    /// The state at t in [t0, t1] by the method's continuous extension (for DP5(4) the
    /// 4th-order dense output of Hairer-Norsett-Wanner / Shampine, "Some practical
    /// Runge-Kutta formulas", 1986). A t outside [t0, t1] is clamped to it (the polynomial
    /// is not an extrapolation); a NaN t gives NaN. `out` should have length n.
    pub fn at(&self, t: f64, out: &mut [f64]) {
        if t.is_nan() {
            out.iter_mut().for_each(|o| *o = f64::NAN);
        } else if t >= self.t1 {
            // The end states exactly, not the polynomial's rounding of them.
            copy_into(out, self.y1);
        } else if t <= self.t0 {
            copy_into(out, self.y0);
        } else {
            self.polynomial((t - self.t0) / self.h, out);
        }
    }

    fn polynomial(&self, th: f64, out: &mut [f64]) {
        let n = self.y0.len().min(out.len());
        let (y0, y1, h, out) = (&self.y0[..n], &self.y_end[..n], self.h, &mut out[..n]);
        let th1 = 1.0 - th;
        match self.dense {
            Dense::Dopri(k) => {
                let [k1, k3, k4, k5, k6, k7] = k.map(|k| &k[..n]);
                // [HNW I] II.6, the dense output of DOPRI5 ([Sh86]) in nested form:
                // y0 + th (D + th1 (r3 + th (r4 + th1 r5))), D = y1 - y0, r3 = h k1 - D,
                // r4 = D - h k7 - r3, r5 = h sum d_i k_i. No extra rhs call: k7 is FSAL.
                for (i, o) in out.iter_mut().enumerate() {
                    let d = y1[i] - y0[i];
                    let r3 = h * k1[i] - d;
                    let r4 = d - h * k7[i] - r3;
                    let r5 = h
                        * (DP_D1 * k1[i]
                            + DP_D3 * k3[i]
                            + DP_D4 * k4[i]
                            + DP_D5 * k5[i]
                            + DP_D6 * k6[i]
                            + DP_D7 * k7[i]);
                    *o = y0[i] + th * (d + th1 * (r3 + th * (r4 + th1 * r5)));
                }
            }
            Dense::Rodas(u) => {
                let [u1, u2, u3, u4, u5] = u.map(|u| &u[..n]);
                // The third-order continuous extension of RODAS4 ([HNW II] VI.4; the
                // coefficients of Hairer & Wanner's RODAS code): (1-s) y0 + s (y1 +
                // (1-s) (c2 + s c3)), c2 = sum d2j u_j, c3 = sum d3j u_j.
                for (i, o) in out.iter_mut().enumerate() {
                    let c2 = RO_D21 * u1[i]
                        + RO_D22 * u2[i]
                        + RO_D23 * u3[i]
                        + RO_D24 * u4[i]
                        + RO_D25 * u5[i];
                    let c3 = RO_D31 * u1[i]
                        + RO_D32 * u2[i]
                        + RO_D33 * u3[i]
                        + RO_D34 * u4[i]
                        + RO_D35 * u5[i];
                    *o = th1 * y0[i] + th * (y1[i] + th1 * (c2 + th * c3));
                }
            }
            Dense::Hermite(f0, f1) => {
                let (f0, f1) = (&f0[..n], &f1[..n]);
                // Cubic Hermite interpolation of end values and slopes ([HNW I] II.6):
                // basis h00 = (1+2s)(1-s)^2, h10 = s(1-s)^2, h01 = s^2(3-2s), h11 = -s^2(1-s).
                let h00 = (1.0 + 2.0 * th) * th1 * th1;
                let h10 = th * th1 * th1 * h;
                let h01 = th * th * (3.0 - 2.0 * th);
                let h11 = -th * th * th1 * h;
                for (i, o) in out.iter_mut().enumerate() {
                    *o = h00 * y0[i] + h10 * f0[i] + h01 * y1[i] + h11 * f1[i];
                }
            }
        }
    }
}

fn copy_into(out: &mut [f64], v: &[f64]) {
    for (o, x) in out.iter_mut().zip(v) {
        *o = *x;
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub accepted: usize,
    pub rejected: usize,
    pub rhs_evaluations: usize,
    /// 0 for explicit methods.
    pub jacobians: usize,
    pub events: usize,
    /// End time, or where an event/callback stopped it.
    pub t_reached: f64,
    pub stopped_by_event: bool,
    /// DP5: Hairer's stiffness test (h*|lambda| estimate >= 3.25 fifteen times).
    pub stiffness_detected: bool,
    /// The step size to continue with (e.g. as the next run's `h_initial`): the controller's
    /// proposal after the last accepted step, not shortened by the landing on t_end; for
    /// the fixed-step methods the step itself; 0 when no step was taken.
    pub h_last: f64,
}

impl Summary {
    fn start(t0: f64) -> Summary {
        Summary {
            accepted: 0,
            rejected: 0,
            rhs_evaluations: 0,
            jacobians: 0,
            events: 0,
            t_reached: t0,
            stopped_by_event: false,
            stiffness_detected: false,
            h_last: 0.0,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum OdeError {
    /// The step fell below ~ 1e-14 |t| without meeting the tolerance (at time t). A Rosenbrock
    /// matrix that stays singular as h shrinks ends here too.
    StepCollapsed {
        t: f64,
        h: f64,
    },
    TooManySteps {
        t: f64,
        max_steps: usize,
    },
    /// The state, the right-hand side, the Jacobian or an event function became NaN or
    /// infinite; t is the last time the integration reached with all of them finite (the
    /// failure lies in the step after it).
    NotFinite {
        t: f64,
    },
    /// A bad argument: lengths that do not match, t_end < t0, a non-positive tolerance.
    Argument(String),
}

impl fmt::Display for OdeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OdeError::StepCollapsed { t, h } => write!(
                f,
                "the time step shrank to {h:e} at t = {t} without meeting the error \
                 tolerance: the model may have a singularity or discontinuity there, or the \
                 tolerance is tighter than double precision can deliver"
            ),
            OdeError::TooManySteps { t, max_steps } => write!(
                f,
                "more than {max_steps} time steps were needed (stopped at t = {t}): the \
                 model may be stiff (try the Rosenbrock method), or the interval too long \
                 for the step budget"
            ),
            OdeError::NotFinite { t } => write!(
                f,
                "the state or its rate of change became NaN or infinite just after t = {t}"
            ),
            OdeError::Argument(msg) => write!(f, "invalid integration argument: {msg}"),
        }
    }
}

impl std::error::Error for OdeError {}

/// Adaptive Dormand-Prince 5(4) (FSAL, PI step control, dense output, events).
/// Calls `on_step` for every accepted step (after events in it are handled; the step passed
/// then ends at the event). Integrates from t0 to t_end exactly (the last step lands on t_end).
///
/// At an event: `on_step` gets the step cut at the event, then `on_event` is called for
/// each index that changed sign there (several when they coincide to the location
/// tolerance, in index order). A `Flow::Stop` from `on_step` ends the run before
/// `on_event`. A change of sign caused by `on_event` editing y is not an event.
pub fn dopri5(
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    settings: &Settings,
    events: &mut dyn Events,
    on_step: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    drive::<Dopri>(sys, t0, y0, t_end, settings, events, on_step)
}

/// A linearly implicit (Rosenbrock) method for stiff systems, with embedded error estimate,
/// step control, dense output and the same events as `dopri5`.
///
/// The method is RODAS4 ([HNW II] VI.4): six stages, order 4 with an embedded order-3
/// solution, L-stable and stiffly accurate, with a third-order continuous extension. Its
/// coefficients are those of the RODAS code of Hairer & Wanner (METH = 1 there), in the
/// transformed form of [HNW II] IV.7 that needs no matrix-vector product. One Jacobian per
/// accepted step (the system's, or finite differences of `rhs`); one LU per attempt.
pub fn rosenbrock(
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    settings: &Settings,
    events: &mut dyn Events,
    on_step: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    drive::<Rodas>(sys, t0, y0, t_end, settings, events, on_step)
}

/// Classical fixed-step RK4 (the classroom method): `steps` equal steps from t0 to t_end; the
/// Step passed to on_step has cubic Hermite dense output from the end states and slopes.
pub fn rk4(
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    steps: usize,
    on_step: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    drive_fixed::<Rk4>(sys, t0, y0, t_end, steps, on_step)
}

/// The Dormand-Prince 5th-order formula with `steps` equal steps and no error control (its
/// embedded estimate is not used); the dense output is that of `dopri5`. For convergence
/// studies and for runs that must be step-for-step reproducible.
pub fn dopri5_fixed(
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    steps: usize,
    on_step: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    drive_fixed::<Dopri>(sys, t0, y0, t_end, steps, on_step)
}

// ---------------------------------------------------------------------------------------
// Coefficients
// ---------------------------------------------------------------------------------------

// Dormand-Prince 5(4), [DP80] table 2, as [HNW I] II.5, table 5.2. The 7th stage is the
// 5th-order solution itself (FSAL), so its derivative starts the next step.
const DP_C2: f64 = 1.0 / 5.0;
const DP_C3: f64 = 3.0 / 10.0;
const DP_C4: f64 = 4.0 / 5.0;
const DP_C5: f64 = 8.0 / 9.0;
const DP_A21: f64 = 1.0 / 5.0;
const DP_A31: f64 = 3.0 / 40.0;
const DP_A32: f64 = 9.0 / 40.0;
const DP_A41: f64 = 44.0 / 45.0;
const DP_A42: f64 = -56.0 / 15.0;
const DP_A43: f64 = 32.0 / 9.0;
const DP_A51: f64 = 19372.0 / 6561.0;
const DP_A52: f64 = -25360.0 / 2187.0;
const DP_A53: f64 = 64448.0 / 6561.0;
const DP_A54: f64 = -212.0 / 729.0;
const DP_A61: f64 = 9017.0 / 3168.0;
const DP_A62: f64 = -355.0 / 33.0;
const DP_A63: f64 = 46732.0 / 5247.0;
const DP_A64: f64 = 49.0 / 176.0;
const DP_A65: f64 = -5103.0 / 18656.0;
const DP_B1: f64 = 35.0 / 384.0;
const DP_B3: f64 = 500.0 / 1113.0;
const DP_B4: f64 = 125.0 / 192.0;
const DP_B5: f64 = -2187.0 / 6784.0;
const DP_B6: f64 = 11.0 / 84.0;
// b - b_hat, the 5th- minus the 4th-order weights ([DP80] table 2).
const DP_E1: f64 = 71.0 / 57600.0;
const DP_E3: f64 = -71.0 / 16695.0;
const DP_E4: f64 = 71.0 / 1920.0;
const DP_E5: f64 = -17253.0 / 339200.0;
const DP_E6: f64 = 22.0 / 525.0;
const DP_E7: f64 = -1.0 / 40.0;
// Shampine's dense output ([Sh86]; [HNW I] II.6), in the nested form used by `Step::at`.
const DP_D1: f64 = -12715105075.0 / 11282082432.0;
const DP_D3: f64 = 87487479700.0 / 32700410799.0;
const DP_D4: f64 = -10690763975.0 / 1880347072.0;
const DP_D5: f64 = 701980252875.0 / 199316789632.0;
const DP_D6: f64 = -1453857185.0 / 822651844.0;
const DP_D7: f64 = 69997945.0 / 29380423.0;

// RODAS4 in the transformed variables u_i = sum_j gamma_ij k_j ([HNW II] IV.7): stage i
// solves (I/(h gamma) - J) u_i = g(t + c_i h, y + sum a_ij u_j) + sum (c_ij / h) u_j
// + h d_i g_t. Values from the coefficient table of Hairer & Wanner's RODAS (METH = 1).
// Stages 5 and 6 sit at t + h and the argument of stage 6 is the embedded solution
// (stiffly accurate), so y1 = y + sum a5j u_j + u5 + u6 and u6 is the error estimate.
const RO_GAMMA: f64 = 0.25;
const RO_C2: f64 = 0.386;
const RO_C3: f64 = 0.21;
const RO_C4: f64 = 0.63;
const RO_D1: f64 = 0.25;
const RO_D2: f64 = -0.1043;
const RO_D3: f64 = 0.1035;
const RO_D4: f64 = -0.036_200_000_000_000_23;
const RO_A21: f64 = 1.544;
const RO_A31: f64 = 0.946_678_528_081_582_6;
const RO_A32: f64 = 0.255_701_169_898_328_4;
const RO_A41: f64 = 3.314_825_187_068_521;
const RO_A42: f64 = 2.896_124_015_972_201;
const RO_A43: f64 = 0.998_641_913_997_781_7;
const RO_A51: f64 = 1.221_224_509_226_641;
const RO_A52: f64 = 6.019_134_481_288_629;
const RO_A53: f64 = 12.537_083_329_320_87;
const RO_A54: f64 = -0.687_886_036_105_895;
const RO_C21: f64 = -5.6688;
const RO_C31: f64 = -2.430_093_356_833_875;
const RO_C32: f64 = -0.206_359_915_709_191_5;
const RO_C41: f64 = -0.107_352_905_815_137_5;
const RO_C42: f64 = -9.594_562_251_023_355;
const RO_C43: f64 = -20.470_286_148_096_16;
const RO_C51: f64 = 7.496_443_313_967_647;
const RO_C52: f64 = -10.246_804_314_643_52;
const RO_C53: f64 = -33.999_903_528_199_05;
const RO_C54: f64 = 11.708_908_932_061_6;
const RO_C61: f64 = 8.083_246_795_921_522;
const RO_C62: f64 = -7.981_132_988_064_893;
const RO_C63: f64 = -31.521_594_328_743_71;
const RO_C64: f64 = 16.319_305_431_231_36;
const RO_C65: f64 = -6.058_818_238_834_054;
const RO_D21: f64 = 10.126_235_083_445_86;
const RO_D22: f64 = -7.487_995_877_610_167;
const RO_D23: f64 = -34.800_918_615_557_47;
const RO_D24: f64 = -7.992_771_707_568_823;
const RO_D25: f64 = 1.025_137_723_295_662;
const RO_D31: f64 = -0.676_280_339_280_125_3;
const RO_D32: f64 = 6.087_714_651_680_015;
const RO_D33: f64 = 16.430_843_208_924_78;
const RO_D34: f64 = 24.767_225_114_183_86;
const RO_D35: f64 = -6.594_389_125_716_872;

// ---------------------------------------------------------------------------------------
// Shared machinery
// ---------------------------------------------------------------------------------------

/// The system with its calls counted for the Summary.
struct Counted<'a> {
    sys: &'a mut dyn OdeSystem,
    rhs: usize,
    jacobians: usize,
}

impl Counted<'_> {
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.rhs += 1;
        self.sys.rhs(t, y, dy);
    }
}

/// The outcome of one attempted step.
enum Attempt {
    /// The scaled error norm.
    Done(f64),
    /// A stage or the result was not finite: worth retrying with a smaller step.
    NotFinite,
    /// The Rosenbrock matrix could not be factored: worth retrying with a smaller step.
    Singular,
    /// Something at the step's start point itself is not finite: no step size helps.
    Fatal,
}

/// A one-step method with its stage storage, allocated once.
trait Scheme {
    fn new(n: usize) -> Self;
    /// The order p in the starting-step heuristic's h ~ (0.01 / |y''|)^(1/(p+1)): the
    /// method's order, as in [HNW I] II.4.
    const ORDER: i32;
    fn controller() -> Controller;
    /// Prepare to step from (t, y) anew: start, or after an event changed the state.
    /// False when the rate there is not finite.
    fn restart(&mut self, sys: &mut Counted, t: f64, y: &[f64]) -> bool;
    /// The derivative at the start point (valid after `restart`/`accept`) and two scratch
    /// vectors, for the starting-step heuristic.
    fn start_buffers(&mut self) -> (&[f64], &mut [f64], &mut [f64]);
    fn attempt(
        &mut self,
        sys: &mut Counted,
        t: f64,
        t1: f64,
        y: &[f64],
        y_new: &mut [f64],
        tol: &Tolerance,
    ) -> Attempt;
    /// The last attempt is accepted and the next step starts from (t1, y1). False when the
    /// rate there is not finite.
    fn accept(&mut self, sys: &mut Counted, t1: f64, y1: &[f64]) -> bool;
    fn dense(&self) -> Dense<'_>;
    /// Called once per accepted step (y1 its end state): true once the method judges the
    /// problem stiff.
    fn stiff(&mut self, _y1: &[f64]) -> bool {
        false
    }
}

/// The error norm: the max over i of |e_i| / sc_i, sc_i = atol_i + rtol * max(|y0_i|, |y1_i|)
/// (the scale of [HNW I] II.4, (4.10); the maximum norm, as MATLAB's ode45 measures it).
/// The max rather than the RMS of (4.11): in a model of thousands of coordinates where
/// the motion is local (one stop's contact, say), the RMS lets the few active components
/// run up to sqrt(n) times over their tolerance before it notices; the max holds every
/// component to its own, at the price of somewhat shorter steps for smooth global motion.
/// The values are finite here (checked first), so plain comparisons suffice; four lanes
/// let the loop vectorize.
fn max_norm(w: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 4];
    let (w4, tail) = w.as_chunks::<4>();
    for c in w4 {
        for (m, x) in lanes.iter_mut().zip(c) {
            let a = x.abs();
            if a > *m {
                *m = a;
            }
        }
    }
    tail.iter()
        .chain(&lanes)
        .fold(0.0, |m: f64, x| if x.abs() > m { x.abs() } else { m })
}

/// Root mean square from a sum of squares over n components (the norm (4.11) of [HNW I]
/// II.4, used by the starting-step heuristic as there).
fn rms(sum_sq: f64, n: usize) -> f64 {
    if n == 0 {
        0.0
    } else {
        (sum_sq / n as f64).sqrt()
    }
}

/// sum (a_i - b_i)^2 in four interleaved partial sums: independent accumulators let the
/// loop vectorize, where a single one would fix the summation order and serialize it.
fn sum_sq_diff(a: &[f64], b: &[f64]) -> f64 {
    let mut lanes = [0.0; 4];
    let (a4, a_tail) = a.as_chunks::<4>();
    let (b4, b_tail) = b[..a.len()].as_chunks::<4>();
    for (ca, cb) in a4.iter().zip(b4) {
        for ((s, x), y) in lanes.iter_mut().zip(ca).zip(cb) {
            *s += (x - y) * (x - y);
        }
    }
    let tail: f64 = a_tail
        .iter()
        .zip(b_tail)
        .map(|(x, y)| (x - y) * (x - y))
        .sum();
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3]) + tail
}

/// The smallest step tried before giving up: 1e-14 relative to t (about 45 rounding units,
/// where the error estimate is noise), with an absolute floor that only matters at t = 0.
fn min_step(t: f64) -> f64 {
    (1e-14 * t.abs()).max(1e-300)
}

/// Starting step size, [HNW I] II.4, "Starting step size" (a)-(f): an explicit Euler step
/// of size h0 = 0.01 |y0| / |f0| probes the second derivative, and h = min(100 h0, h1) with
/// h1 = (0.01 / max(|f0|, |f'|))^(1/(p+1)). Costs one rhs call.
fn initial_step(
    sys: &mut Counted,
    t: f64,
    y: &[f64],
    bufs: (&[f64], &mut [f64], &mut [f64]),
    tol: &Tolerance,
    order: i32,
    cap: f64,
) -> f64 {
    let (f0, y1, f1) = bufs;
    let n = y.len();
    if n == 0 {
        return cap;
    }
    let scale = |i: usize| tol.atol[i] + tol.rtol * y[i].abs();
    let (mut d0, mut d1) = (0.0, 0.0);
    for i in 0..n {
        let sc = scale(i);
        d0 += (y[i] / sc).powi(2);
        d1 += (f0[i] / sc).powi(2);
    }
    let (d0, d1) = (rms(d0, n), rms(d1, n));
    let h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    let h0 = h0.min(cap);
    for (i, v) in y1.iter_mut().enumerate() {
        *v = y[i] + h0 * f0[i];
    }
    sys.rhs(t + h0, y1, f1);
    let mut d2 = 0.0;
    for i in 0..n {
        d2 += ((f1[i] - f0[i]) / scale(i)).powi(2);
    }
    let d2 = rms(d2, n) / h0;
    if !d2.is_finite() {
        // The probe left the model's domain: start from the cautious guess and let the
        // step control take over.
        return h0;
    }
    let dmax = d1.max(d2);
    let h1 = if dmax <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / dmax).powf(1.0 / f64::from(order + 1))
    };
    (100.0 * h0).min(h1).min(cap)
}

/// Step size control. The explicit method uses the PI controller ([HNW II] IV.2,
/// "PI step size control", after Gustafsson, Lundh & Soderlind 1988) with Hairer's DOPRI5
/// parameters beta = 0.04, alpha = 1/5 - 0.75 beta; the Rosenbrock method uses the
/// predictive controller of [Gu94] as in [HNW II] IV.8 and Hairer's RODAS.
struct Controller {
    predictive: bool,
    /// Exponent of err in the elementary controller: 1/(p+1) (PI: alpha).
    expo: f64,
    beta: f64,
    safe: f64,
    min_ratio: f64,
    max_ratio: f64,
    err_old: f64,
    h_old: f64,
    has_old: bool,
    rejected: bool,
}

impl Controller {
    fn pi(beta: f64, expo: f64, min_ratio: f64, max_ratio: f64) -> Controller {
        Controller {
            predictive: false,
            expo,
            beta,
            safe: 0.9,
            min_ratio,
            max_ratio,
            err_old: 1e-4,
            h_old: 0.0,
            has_old: false,
            rejected: false,
        }
    }

    fn predictive(expo: f64, min_ratio: f64, max_ratio: f64) -> Controller {
        Controller {
            predictive: true,
            ..Controller::pi(0.0, expo, min_ratio, max_ratio)
        }
    }

    fn clamp(&self, ratio: f64) -> f64 {
        // max/min rather than clamp: a NaN ratio falls to the lower limit, never panics.
        ratio.max(self.min_ratio).min(self.max_ratio)
    }

    /// The next step after an accepted step h with error err <= 1.
    fn accept(&mut self, h: f64, err: f64) -> f64 {
        let mut ratio;
        if self.predictive {
            ratio = self.clamp(self.safe / err.powf(self.expo));
            if self.has_old {
                // [Gu94]: h_new = safe h (h / h_old) (err_old / err^2)^(1/(p+1)), which
                // damps the step oscillation of the elementary rule; the smaller wins.
                let g = (self.h_old / h) * (err * err / self.err_old).powf(self.expo) / self.safe;
                ratio = ratio.min(self.clamp(1.0 / g));
            }
            self.h_old = h;
            self.err_old = err.max(1e-2);
            self.has_old = true;
        } else {
            // h_new = h * safe * err^-alpha * err_old^beta ([HNW II] IV.2).
            let fac = err.powf(self.expo) / self.err_old.powf(self.beta);
            ratio = self.clamp(self.safe / fac);
            self.err_old = err.max(1e-4);
        }
        if self.rejected {
            // Right after a rejection, growing again invites a rejection loop.
            ratio = ratio.min(1.0);
        }
        self.rejected = false;
        h * ratio
    }

    /// The retry after a step h rejected with error err > 1.
    fn reject(&mut self, h: f64, err: f64) -> f64 {
        self.rejected = true;
        h * (self.safe / err.powf(self.expo))
            .max(self.min_ratio)
            .min(1.0)
    }

    fn failed(&mut self) {
        self.rejected = true;
    }

    /// Forget the error history: after an event the state may have jumped.
    fn reset(&mut self) {
        self.err_old = 1e-4;
        self.has_old = false;
        self.rejected = false;
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// 1 when x is NaN or infinite (exponent bits all set), else 0. Integer arithmetic, so
/// OR-ing it over a stage loop keeps that loop vectorized (a floating-point accumulator
/// would pin the summation order and serialize it).
#[inline]
fn nonfinite(x: f64) -> u64 {
    const EXPONENT: u64 = 0x7ff0_0000_0000_0000;
    ((x.to_bits() & EXPONENT) + (1 << 52)) >> 63
}

fn check_problem(n: usize, t0: f64, y0: &[f64], t_end: f64) -> Result<(), OdeError> {
    if y0.len() != n {
        return Err(OdeError::Argument(format!(
            "the initial state has {} components but the system has {n}",
            y0.len()
        )));
    }
    if !t0.is_finite() || !t_end.is_finite() {
        return Err(OdeError::Argument(format!(
            "the start and end times must be finite (got {t0} and {t_end})"
        )));
    }
    if t_end < t0 {
        return Err(OdeError::Argument(format!(
            "the end time {t_end} is before the start time {t0}"
        )));
    }
    if !all_finite(y0) {
        return Err(OdeError::NotFinite { t: t0 });
    }
    Ok(())
}

fn check_settings(n: usize, s: &Settings) -> Result<(), OdeError> {
    let tol = &s.tol;
    // Below ~10 rounding units the error estimate is rounding noise (Hairer's codes refuse
    // such tolerances too).
    if !(tol.rtol.is_finite() && tol.rtol >= 10.0 * f64::EPSILON) {
        return Err(OdeError::Argument(format!(
            "the relative tolerance must be at least {:e} and finite (got {})",
            10.0 * f64::EPSILON,
            tol.rtol
        )));
    }
    if tol.atol.len() != n {
        return Err(OdeError::Argument(format!(
            "{} absolute tolerances for a system of {n} components",
            tol.atol.len()
        )));
    }
    if let Some((i, a)) = tol
        .atol
        .iter()
        .enumerate()
        .find(|(_, a)| a.is_nan() || **a <= 0.0)
    {
        return Err(OdeError::Argument(format!(
            "absolute tolerance {i} must be positive (got {a})"
        )));
    }
    if s.h_max.is_nan() || s.h_max <= 0.0 {
        return Err(OdeError::Argument(format!(
            "the maximum step must be positive (got {})",
            s.h_max
        )));
    }
    if let Some(h) = s.h_initial {
        if !(h > 0.0 && h.is_finite()) {
            return Err(OdeError::Argument(format!(
                "the initial step must be positive and finite (got {h})"
            )));
        }
    }
    Ok(())
}

/// Whether the step h from t is the one that lands on t_end, adjusting h. A step that would
/// leave a sliver of at most 1% is stretched to land (as Hairer's codes do) unless that
/// breaks h_max, in which case the rest is split in two equal steps; the landing step then
/// ends at t_end exactly, not at t + h.
fn land(t: f64, h: &mut f64, t_end: f64, h_max: f64) -> bool {
    let rest = t_end - t;
    if t + 1.01 * *h < t_end {
        false
    } else if rest <= h_max {
        *h = rest;
        true
    } else {
        *h = 0.5 * rest;
        false
    }
}

/// The adaptive driver shared by DP5 and RODAS4: step control, landing on t_end, events,
/// callbacks and the failure rules.
fn drive<S: Scheme>(
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    settings: &Settings,
    events: &mut dyn Events,
    on_step: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    let n = sys.len();
    check_problem(n, t0, y0, t_end)?;
    check_settings(n, settings)?;
    let mut summary = Summary::start(t0);
    if t_end == t0 {
        return Ok(summary);
    }
    let tol = &settings.tol;
    let mut sys = Counted {
        sys,
        rhs: 0,
        jacobians: 0,
    };
    let mut scheme = S::new(n);
    let mut ctl = S::controller();
    let mut y = y0.to_vec();
    let mut y_new = vec![0.0; n];
    let mut y_event = vec![0.0; n];
    let mut t = t0;
    if !scheme.restart(&mut sys, t, &y) {
        return Err(OdeError::NotFinite { t });
    }
    let cap = settings.h_max.min(t_end - t0);
    let mut h = match settings.h_initial {
        Some(h) => h.min(cap),
        None => initial_step(&mut sys, t, &y, scheme.start_buffers(), tol, S::ORDER, cap),
    };
    let mut watch = EventWatch::new(events, n, t, &y)?;
    summary.t_reached = t_end;
    while t < t_end {
        h = h.max(min_step(t));
        let (h_wanted, rejected_before) = (h, summary.rejected);
        let mut last = land(t, &mut h, t_end, settings.h_max);
        let (t1, err) = loop {
            if summary.accepted + summary.rejected >= settings.max_steps {
                return Err(OdeError::TooManySteps {
                    t,
                    max_steps: settings.max_steps,
                });
            }
            let t1 = if last { t_end } else { t + h };
            let not_finite = match scheme.attempt(&mut sys, t, t1, &y, &mut y_new, tol) {
                Attempt::Done(err) if err <= 1.0 => break (t1, err),
                Attempt::Done(err) => {
                    h = ctl.reject(t1 - t, err);
                    false
                }
                // A trial point outside the model's domain, or h at an eigenvalue of J:
                // both go away with a smaller step if they go away at all.
                Attempt::NotFinite => {
                    h = 0.25 * (t1 - t);
                    ctl.failed();
                    true
                }
                Attempt::Singular => {
                    h = 0.5 * (t1 - t);
                    ctl.failed();
                    false
                }
                Attempt::Fatal => return Err(OdeError::NotFinite { t }),
            };
            summary.rejected += 1;
            if h < min_step(t) {
                return Err(if not_finite {
                    OdeError::NotFinite { t }
                } else {
                    OdeError::StepCollapsed { t, h }
                });
            }
            last = land(t, &mut h, t_end, settings.h_max);
        };
        summary.accepted += 1;
        let h_taken = t1 - t;
        let h_next = ctl.accept(h_taken, err).min(settings.h_max);
        // The step to continue with: the controller's proposal, but not less than the step
        // the controller wanted before the landing step was shortened to end at t_end
        // (unless that step failed), as Hairer's codes return it.
        summary.h_last = if t1 == t_end && summary.rejected == rejected_before {
            h_next.max(h_wanted.min(settings.h_max))
        } else {
            h_next
        };
        if scheme.stiff(&y_new) {
            summary.stiffness_detected = true;
        }
        let full = Step {
            t0: t,
            t1,
            y0: &y,
            y1: &y_new,
            h: h_taken,
            y_end: &y_new,
            dense: scheme.dense(),
        };
        match watch.scan(&full, events, &mut y_event)? {
            None => {
                if on_step(&full) == Flow::Stop {
                    summary.t_reached = t1;
                    break;
                }
                if t1 < t_end && !scheme.accept(&mut sys, t1, &y_new) {
                    return Err(OdeError::NotFinite { t: t1 });
                }
                std::mem::swap(&mut y, &mut y_new);
                t = t1;
                watch.advance();
            }
            Some(te) => {
                let cut = Step {
                    t1: te,
                    y1: &y_event,
                    ..full
                };
                if on_step(&cut) == Flow::Stop {
                    summary.t_reached = te;
                    break;
                }
                let mut stop = false;
                for which in (0..watch.m).filter(|&i| watch.fired[i]) {
                    summary.events += 1;
                    if events.on_event(which, te, &mut y_event) == EventAction::Stop {
                        stop = true;
                        break;
                    }
                }
                if stop {
                    summary.t_reached = te;
                    summary.stopped_by_event = true;
                    break;
                }
                y.copy_from_slice(&y_event);
                t = te;
                if !all_finite(&y) {
                    return Err(OdeError::NotFinite { t });
                }
                if t < t_end {
                    // The state may have jumped and the rhs may switch branch here: the
                    // FSAL derivative and the error history of the old branch are void.
                    if !scheme.restart(&mut sys, t, &y) {
                        return Err(OdeError::NotFinite { t });
                    }
                    watch.rearm(events, t, &y)?;
                    ctl.reset();
                }
            }
        }
        h = h_next;
    }
    summary.rhs_evaluations = sys.rhs;
    summary.jacobians = sys.jacobians;
    Ok(summary)
}

/// Equal steps, no error control, no events.
fn drive_fixed<S: Scheme>(
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    steps: usize,
    on_step: &mut dyn FnMut(&Step) -> Flow,
) -> Result<Summary, OdeError> {
    let n = sys.len();
    check_problem(n, t0, y0, t_end)?;
    let mut summary = Summary::start(t0);
    if t_end == t0 {
        return Ok(summary);
    }
    if steps == 0 {
        return Err(OdeError::Argument(
            "a fixed-step run over a nonzero interval needs at least one step".into(),
        ));
    }
    let mut sys = Counted {
        sys,
        rhs: 0,
        jacobians: 0,
    };
    let mut scheme = S::new(n);
    let mut y = y0.to_vec();
    let mut y_new = vec![0.0; n];
    let h = (t_end - t0) / steps as f64;
    // The error estimate is computed and ignored: a unit scale keeps it finite.
    let unit = Tolerance::uniform(1.0, 1.0, n);
    let mut t = t0;
    if !scheme.restart(&mut sys, t, &y) {
        return Err(OdeError::NotFinite { t });
    }
    summary.t_reached = t_end;
    for k in 1..=steps {
        // t0 + k h rather than a running sum: no drift over many steps.
        let t1 = if k == steps { t_end } else { t0 + k as f64 * h };
        match scheme.attempt(&mut sys, t, t1, &y, &mut y_new, &unit) {
            Attempt::Done(_) => {}
            Attempt::NotFinite | Attempt::Fatal => return Err(OdeError::NotFinite { t }),
            Attempt::Singular => return Err(OdeError::StepCollapsed { t, h }),
        }
        summary.accepted += 1;
        summary.h_last = t1 - t;
        let step = Step {
            t0: t,
            t1,
            y0: &y,
            y1: &y_new,
            h: t1 - t,
            y_end: &y_new,
            dense: scheme.dense(),
        };
        if on_step(&step) == Flow::Stop {
            summary.t_reached = t1;
            break;
        }
        if k < steps && !scheme.accept(&mut sys, t1, &y_new) {
            return Err(OdeError::NotFinite { t: t1 });
        }
        std::mem::swap(&mut y, &mut y_new);
        t = t1;
    }
    summary.rhs_evaluations = sys.rhs;
    summary.jacobians = sys.jacobians;
    Ok(summary)
}

// ---------------------------------------------------------------------------------------
// Events
// ---------------------------------------------------------------------------------------

/// The sign bookkeeping of the event functions between steps.
struct EventWatch {
    m: usize,
    /// Values at the current step's start: the reference sign of armed indices.
    g0: Vec<f64>,
    g1: Vec<f64>,
    /// Values at the look-ahead point of a fresh restart.
    g_look: Vec<f64>,
    /// Scratch, and the values at a located event.
    g_tmp: Vec<f64>,
    /// Indices with no usable reference sign at the step start: just fired, or exactly
    /// zero there. Their sign is read a little after the start, so a zero at the start is
    /// not reported again and a g that stays at 0 raises nothing.
    fresh: Vec<bool>,
    /// The search interval start and the value there, per index, for the current step
    /// (value 0 when the index has no sign change in it).
    ref_t: Vec<f64>,
    ref_g: Vec<f64>,
    fired: Vec<bool>,
    y_tmp: Vec<f64>,
}

impl EventWatch {
    fn new(events: &mut dyn Events, n: usize, t: f64, y: &[f64]) -> Result<EventWatch, OdeError> {
        let m = events.count();
        let mut w = EventWatch {
            m,
            g0: vec![0.0; m],
            g1: vec![0.0; m],
            g_look: vec![0.0; m],
            g_tmp: vec![0.0; m],
            fresh: vec![false; m],
            ref_t: vec![0.0; m],
            ref_g: vec![0.0; m],
            fired: vec![false; m],
            y_tmp: vec![0.0; if m > 0 { n } else { 0 }],
        };
        w.rearm(events, t, y)?;
        Ok(w)
    }

    /// Reference signs at a (re)start point; the indices that just fired start fresh.
    fn rearm(&mut self, events: &mut dyn Events, t: f64, y: &[f64]) -> Result<(), OdeError> {
        if self.m == 0 {
            return Ok(());
        }
        events.eval(t, y, &mut self.g0);
        if !all_finite(&self.g0) {
            return Err(OdeError::NotFinite { t });
        }
        for ((fresh, fired), g) in self.fresh.iter_mut().zip(&mut self.fired).zip(&self.g0) {
            *fresh = *fired || *g == 0.0;
            *fired = false;
        }
        Ok(())
    }

    /// The step ended without an event: its end values are the next references.
    fn advance(&mut self) {
        std::mem::swap(&mut self.g0, &mut self.g1);
        for (fresh, g) in self.fresh.iter_mut().zip(&self.g0) {
            if *g != 0.0 {
                *fresh = false;
            }
        }
    }

    /// The earliest event in the step, if any: its time, the state there into `y_event`,
    /// and `fired` set for every index that has changed sign by then.
    fn scan(
        &mut self,
        step: &Step,
        events: &mut dyn Events,
        y_event: &mut [f64],
    ) -> Result<Option<f64>, OdeError> {
        if self.m == 0 {
            return Ok(None);
        }
        let (t0, t1) = (step.t0, step.t1);
        events.eval(t1, step.y1, &mut self.g1);
        if !all_finite(&self.g1) {
            return Err(OdeError::NotFinite { t: t0 });
        }
        // Bracket until the root is pinned to ~4 rounding units of t plus 1e-15 of the
        // step: far inside the "1e-13 relative" asked for, at a few extra g evaluations.
        let tol = 4.0 * f64::EPSILON * t0.abs().max(t1.abs()) + 1e-15 * (t1 - t0);
        // A restarted index's sign is read 1e-10 of the step (and well past the location
        // tolerance) after the start: a state reset at the event leaves g at ~0 on the far
        // side, and the spurious crossing back must not count as a new event.
        let t_look = t0 + (1e-10 * (t1 - t0) + 64.0 * tol);
        let look = t_look < t1 && self.fresh.iter().any(|&f| f);
        if look {
            step.at(t_look, &mut self.y_tmp);
            events.eval(t_look, &self.y_tmp, &mut self.g_look);
            if !all_finite(&self.g_look) {
                return Err(OdeError::NotFinite { t: t0 });
            }
        }
        let mut best: Option<(f64, usize)> = None;
        for (i, &gb) in self.g1.iter().enumerate() {
            let (a, ga) = if !self.fresh[i] {
                (t0, self.g0[i])
            } else if look {
                (t_look, self.g_look[i])
            } else {
                (t0, 0.0)
            };
            let changed = ga != 0.0 && (gb == 0.0 || (gb > 0.0) != (ga > 0.0));
            self.ref_t[i] = a;
            self.ref_g[i] = if changed { ga } else { 0.0 };
            if !changed {
                continue;
            }
            let (y_tmp, g_tmp) = (&mut self.y_tmp, &mut self.g_tmp);
            let mut g_of = |t: f64| {
                step.at(t, y_tmp);
                events.eval(t, y_tmp, g_tmp);
                g_tmp[i]
            };
            let root =
                locate(&mut g_of, a, ga, t1, gb, tol).map_err(|_| OdeError::NotFinite { t: t0 })?;
            if best.is_none_or(|(b, _)| root < b) {
                best = Some((root, i));
            }
        }
        let Some((te, first)) = best else {
            return Ok(None);
        };
        if te >= t1 {
            copy_into(y_event, step.y1);
            self.g_tmp.copy_from_slice(&self.g1);
        } else {
            step.at(te, y_event);
            events.eval(te, y_event, &mut self.g_tmp);
            if !all_finite(&self.g_tmp) {
                return Err(OdeError::NotFinite { t: t0 });
            }
        }
        // Every index that has left its sign by te fired with the first one: their roots
        // coincide to the location tolerance (simultaneous impacts, say).
        for i in 0..self.m {
            let (ga, gt) = (self.ref_g[i], self.g_tmp[i]);
            self.fired[i] = i == first
                || (ga != 0.0 && self.ref_t[i] < te && (gt == 0.0 || (gt > 0.0) != (ga > 0.0)));
        }
        Ok(Some(te))
    }
}

/// The crossing in (a, b] of f with f(a) = fa != 0 and f(b) = fb of the other sign or 0:
/// the right end of a bracket narrower than tol, so that the returned time is on or past
/// the crossing. Illinois regula falsi ([DJ71]), with a bisection whenever two iterations
/// fail to halve the bracket. Err(t) if f is not finite at t.
fn locate(
    f: &mut dyn FnMut(f64) -> f64,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    tol: f64,
) -> Result<f64, f64> {
    let positive = fa > 0.0;
    // Which end the last iterate replaced: +1 a, -1 b.
    let mut side = 0i8;
    let (mut w1, mut w2) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..200 {
        let w = b - a;
        if w <= tol {
            break;
        }
        let mut m = if w > 0.5 * w2 {
            0.5 * (a + b)
        } else {
            b - fb * (w / (fb - fa))
        };
        // Keep the iterate tol/2 inside the bracket: with f(b) = 0 the secant point is b
        // itself, and the first step then confirms the root by one sample just before b.
        let (lo, hi) = (a + 0.5 * tol, b - 0.5 * tol);
        if m.is_nan() || m < lo {
            m = lo;
        }
        if m > hi {
            m = hi;
        }
        if !(m > a && m < b) {
            break;
        }
        let fm = f(m);
        if !fm.is_finite() {
            return Err(m);
        }
        if fm != 0.0 && (fm > 0.0) == positive {
            a = m;
            fa = fm;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = m;
            fb = fm;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
        w2 = w1;
        w1 = w;
    }
    Ok(b)
}

// ---------------------------------------------------------------------------------------
// Dormand-Prince 5(4)
// ---------------------------------------------------------------------------------------

struct Dopri {
    k: [Vec<f64>; 7],
    ys: Vec<f64>,
    /// The step of the last attempt.
    h: f64,
    accepted: u64,
    stiff_hits: u32,
    calm_run: u32,
}

impl Scheme for Dopri {
    const ORDER: i32 = 5;

    fn new(n: usize) -> Dopri {
        Dopri {
            k: std::array::from_fn(|_| vec![0.0; n]),
            ys: vec![0.0; n],
            h: 0.0,
            accepted: 0,
            stiff_hits: 0,
            calm_run: 0,
        }
    }

    fn controller() -> Controller {
        // Hairer's DOPRI5 defaults: beta = 0.04, 0.2 <= h_new/h <= 10.
        Controller::pi(0.04, 0.2 - 0.75 * 0.04, 0.2, 10.0)
    }

    fn restart(&mut self, sys: &mut Counted, t: f64, y: &[f64]) -> bool {
        sys.rhs(t, y, &mut self.k[0]);
        all_finite(&self.k[0])
    }

    fn start_buffers(&mut self) -> (&[f64], &mut [f64], &mut [f64]) {
        let [k1, k2, ..] = &mut self.k;
        (k1, &mut self.ys, k2)
    }

    fn attempt(
        &mut self,
        sys: &mut Counted,
        t: f64,
        t1: f64,
        y: &[f64],
        y_new: &mut [f64],
        tol: &Tolerance,
    ) -> Attempt {
        let h = t1 - t;
        // Every vector re-sliced to the length of y: the compiler then sees that the loop
        // indices below are in bounds, drops the checks and vectorizes the loops.
        let n = y.len();
        let [k1, k2, k3, k4, k5, k6, k7] = self.k.each_mut().map(|k| &mut k[..n]);
        let ys = &mut self.ys[..n];
        let y_new = &mut y_new[..n];
        // The stages of [DP80] / [HNW I] table 5.2; the c = 1 stages take t1 itself so the
        // landing step evaluates at t_end exactly. Each stage's derivative enters the next
        // stage's argument with a nonzero weight, so flagging the arguments catches a NaN
        // or infinite rate before a rhs that drops NaN (max(NaN, 0) = 0) can hide it.
        let mut bad = 0u64;
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + h * (DP_A21 * k1[i]);
            bad |= nonfinite(*v);
        }
        sys.rhs(t + DP_C2 * h, ys, k2);
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + h * (DP_A31 * k1[i] + DP_A32 * k2[i]);
            bad |= nonfinite(*v);
        }
        sys.rhs(t + DP_C3 * h, ys, k3);
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + h * (DP_A41 * k1[i] + DP_A42 * k2[i] + DP_A43 * k3[i]);
            bad |= nonfinite(*v);
        }
        sys.rhs(t + DP_C4 * h, ys, k4);
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + h * (DP_A51 * k1[i] + DP_A52 * k2[i] + DP_A53 * k3[i] + DP_A54 * k4[i]);
            bad |= nonfinite(*v);
        }
        sys.rhs(t + DP_C5 * h, ys, k5);
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i]
                + h * (DP_A61 * k1[i]
                    + DP_A62 * k2[i]
                    + DP_A63 * k3[i]
                    + DP_A64 * k4[i]
                    + DP_A65 * k5[i]);
            bad |= nonfinite(*v);
        }
        sys.rhs(t1, ys, k6);
        for (i, v) in y_new.iter_mut().enumerate() {
            *v = y[i]
                + h * (DP_B1 * k1[i]
                    + DP_B3 * k3[i]
                    + DP_B4 * k4[i]
                    + DP_B5 * k5[i]
                    + DP_B6 * k6[i]);
            bad |= nonfinite(*v);
        }
        sys.rhs(t1, y_new, k7);
        // The scaled error components, into k2 (its weight in y1, e and the dense output
        // is zero, so it is free once y1 is formed); e also carries the check of k7.
        let (rtol, atol) = (tol.rtol, &tol.atol[..n]);
        for (i, w) in k2.iter_mut().enumerate() {
            let e = h
                * (DP_E1 * k1[i]
                    + DP_E3 * k3[i]
                    + DP_E4 * k4[i]
                    + DP_E5 * k5[i]
                    + DP_E6 * k6[i]
                    + DP_E7 * k7[i]);
            bad |= nonfinite(e);
            *w = e / (atol[i] + rtol * y[i].abs().max(y_new[i].abs()));
        }
        if bad != 0 {
            return Attempt::NotFinite;
        }
        self.h = h;
        Attempt::Done(max_norm(k2))
    }

    fn accept(&mut self, _sys: &mut Counted, _t1: f64, _y1: &[f64]) -> bool {
        // FSAL: f(t1, y1) is k7, already checked finite.
        self.k.swap(0, 6);
        true
    }

    fn dense(&self) -> Dense<'_> {
        let [k1, _, k3, k4, k5, k6, k7] = &self.k;
        Dense::Dopri([k1, k3, k4, k5, k6, k7])
    }

    fn stiff(&mut self, y1: &[f64]) -> bool {
        // As in Hairer's DOPRI5, test every few steps while calm and every step once a
        // verdict is pending: the test reads four vectors, a cost worth sparing.
        self.accepted += 1;
        if self.stiff_hits == 0 && !self.accepted.is_multiple_of(10) {
            return false;
        }
        // Stages 6 and 7 both sit at t1: |k7 - k6| / |y1 - y6| estimates the dominant
        // |lambda| ([HNW II] IV.2, stiffness detection in DOPRI5).
        let num = sum_sq_diff(&self.k[6], &self.k[5]);
        let den = sum_sq_diff(y1, &self.ys);
        let h_rho = if den > 0.0 {
            self.h * (num / den).sqrt()
        } else {
            0.0
        };
        // Hairer's DOPRI5 rule: h|lambda| beyond 3.25 (the real stability boundary is
        // ~3.3) fifteen times without six calm steps in between means stiff.
        if h_rho > 3.25 {
            self.calm_run = 0;
            self.stiff_hits += 1;
        } else {
            self.calm_run += 1;
            if self.calm_run == 6 {
                self.stiff_hits = 0;
            }
        }
        self.stiff_hits >= 15
    }
}

// ---------------------------------------------------------------------------------------
// RODAS4
// ---------------------------------------------------------------------------------------

struct Rodas {
    n: usize,
    f0: Vec<f64>,
    ft: Vec<f64>,
    fs: Vec<f64>,
    ys: Vec<f64>,
    u: [Vec<f64>; 6],
    jac: Vec<f64>,
    lu: Vec<f64>,
    piv: Vec<usize>,
    /// The Jacobian belongs to the current start point (kept across rejections).
    jac_ready: bool,
}

impl Rodas {
    /// dg/dy at (t, y): the system's, or forward differences column by column. False when
    /// it is not finite.
    fn jacobian(&mut self, sys: &mut Counted, t: f64, y: &[f64], tol: &Tolerance) -> bool {
        let n = self.n;
        sys.jacobians += 1;
        if !sys.sys.jacobian(t, y, &mut self.jac) {
            let root_eps = f64::EPSILON.sqrt();
            self.ys.copy_from_slice(y);
            for (j, (&yj, &atol)) in y.iter().zip(&tol.atol).enumerate() {
                // sqrt(eps) relative to |y_j|, or to the size below which the absolute
                // tolerance rules (atol_j / rtol) for a component near zero.
                let mut scale = yj.abs().max(atol / tol.rtol);
                if !(scale.is_finite() && scale > 0.0) {
                    scale = yj.abs().max(1.0);
                }
                self.ys[j] = yj + root_eps * scale;
                // The increment actually represented, so the quotient is consistent.
                let mut d = self.ys[j] - yj;
                sys.rhs(t, &self.ys, &mut self.fs);
                if !all_finite(&self.fs) {
                    // y at the edge of the model's domain: difference backwards instead.
                    self.ys[j] = yj - root_eps * scale;
                    d = self.ys[j] - yj;
                    sys.rhs(t, &self.ys, &mut self.fs);
                }
                self.ys[j] = yj;
                for (i, fi) in self.fs.iter().enumerate() {
                    self.jac[i * n + j] = (fi - self.f0[i]) / d;
                }
            }
        }
        all_finite(&self.jac)
    }

    /// dg/dt at (t, y): the system's, or the one-sided second-order difference
    /// (-3 g(t) + 4 g(t+d) - g(t+2d)) / (2d) (the three-point formula of numerical
    /// differentiation; no sample before t, where the model may not be defined) with
    /// d = eps^(1/3) h, the scale on which the step resolves the forcing.
    fn time_derivative(&mut self, sys: &mut Counted, t: f64, y: &[f64], h: f64) -> bool {
        if !sys.sys.time_derivative(t, y, &mut self.ft) {
            let d = (f64::EPSILON.cbrt() * h).max(64.0 * f64::EPSILON * t.abs());
            let d = (t + d) - t;
            if d.is_nan() || d <= 0.0 {
                return false;
            }
            sys.rhs(t + d, y, &mut self.fs);
            let far = &mut self.u[5];
            sys.rhs(t + 2.0 * d, y, far);
            for (i, v) in self.ft.iter_mut().enumerate() {
                // Differences first: a g that does not depend on t gives exactly 0 (-3 g +
                // 4 g - g need not vanish in floating point).
                *v = (4.0 * (self.fs[i] - self.f0[i]) - (far[i] - self.f0[i])) / (2.0 * d);
            }
        }
        all_finite(&self.ft)
    }
}

impl Scheme for Rodas {
    const ORDER: i32 = 4;

    fn new(n: usize) -> Rodas {
        Rodas {
            n,
            f0: vec![0.0; n],
            ft: vec![0.0; n],
            fs: vec![0.0; n],
            ys: vec![0.0; n],
            u: std::array::from_fn(|_| vec![0.0; n]),
            jac: vec![0.0; n * n],
            lu: vec![0.0; n * n],
            piv: vec![0; n],
            jac_ready: false,
        }
    }

    fn controller() -> Controller {
        // Hairer's RODAS defaults: 0.2 <= h_new/h <= 6, exponent 1/4 for the order-3
        // embedded estimate (err = O(h^4)).
        Controller::predictive(0.25, 0.2, 6.0)
    }

    fn restart(&mut self, sys: &mut Counted, t: f64, y: &[f64]) -> bool {
        self.jac_ready = false;
        sys.rhs(t, y, &mut self.f0);
        all_finite(&self.f0)
    }

    fn start_buffers(&mut self) -> (&[f64], &mut [f64], &mut [f64]) {
        (&self.f0, &mut self.ys, &mut self.fs)
    }

    fn attempt(
        &mut self,
        sys: &mut Counted,
        t: f64,
        t1: f64,
        y: &[f64],
        y_new: &mut [f64],
        tol: &Tolerance,
    ) -> Attempt {
        let n = self.n;
        let h = t1 - t;
        if !self.jac_ready {
            if !self.jacobian(sys, t, y, tol) {
                return Attempt::Fatal;
            }
            self.jac_ready = true;
        }
        if !self.time_derivative(sys, t, y, h) {
            return Attempt::NotFinite;
        }
        // E = I / (h gamma) - J.
        let diag = 1.0 / (h * RO_GAMMA);
        for (e, j) in self.lu.iter_mut().zip(&self.jac) {
            *e = -j;
        }
        for i in 0..n {
            self.lu[i * n + i] += diag;
        }
        if !lu_factor(&mut self.lu, n, &mut self.piv) {
            return Attempt::Singular;
        }
        let (lu, piv) = (&self.lu, &self.piv);
        // Re-sliced to n so the stage loops run without bounds checks (see `Dopri`).
        let (f0, ft) = (&self.f0[..n], &self.ft[..n]);
        let (fs, ys, y_new) = (&mut self.fs[..n], &mut self.ys[..n], &mut y_new[..n]);
        let [u1, u2, u3, u4, u5, u6] = self.u.each_mut().map(|u| &mut u[..n]);
        let y = &y[..n];
        let hinv = 1.0 / h;
        // u_j enters stage j+1's argument with a nonzero weight (and u6 enters y1): flagging
        // the arguments catches a non-finite increment wherever it arises (see `Dopri`).
        let mut bad = 0u64;
        // Stage 1.
        for (i, v) in u1.iter_mut().enumerate() {
            *v = f0[i] + h * RO_D1 * ft[i];
        }
        lu_solve(lu, n, piv, u1);
        // Stage 2.
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + RO_A21 * u1[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(t + RO_C2 * h, ys, fs);
        for (i, v) in u2.iter_mut().enumerate() {
            *v = fs[i] + hinv * (RO_C21 * u1[i]) + h * RO_D2 * ft[i];
        }
        lu_solve(lu, n, piv, u2);
        // Stage 3.
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + RO_A31 * u1[i] + RO_A32 * u2[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(t + RO_C3 * h, ys, fs);
        for (i, v) in u3.iter_mut().enumerate() {
            *v = fs[i] + hinv * (RO_C31 * u1[i] + RO_C32 * u2[i]) + h * RO_D3 * ft[i];
        }
        lu_solve(lu, n, piv, u3);
        // Stage 4.
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + RO_A41 * u1[i] + RO_A42 * u2[i] + RO_A43 * u3[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(t + RO_C4 * h, ys, fs);
        for (i, v) in u4.iter_mut().enumerate() {
            *v = fs[i]
                + hinv * (RO_C41 * u1[i] + RO_C42 * u2[i] + RO_C43 * u3[i])
                + h * RO_D4 * ft[i];
        }
        lu_solve(lu, n, piv, u4);
        // Stage 5, at t1 (d5 = 0).
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + RO_A51 * u1[i] + RO_A52 * u2[i] + RO_A53 * u3[i] + RO_A54 * u4[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(t1, ys, fs);
        for (i, v) in u5.iter_mut().enumerate() {
            *v = fs[i] + hinv * (RO_C51 * u1[i] + RO_C52 * u2[i] + RO_C53 * u3[i] + RO_C54 * u4[i]);
        }
        lu_solve(lu, n, piv, u5);
        // Stage 6 at the embedded solution (a6j = a5j, a65 = 1).
        for (v, du) in ys.iter_mut().zip(u5.iter()) {
            *v += du;
            bad |= nonfinite(*v);
        }
        sys.rhs(t1, ys, fs);
        for (i, v) in u6.iter_mut().enumerate() {
            *v = fs[i]
                + hinv
                    * (RO_C61 * u1[i]
                        + RO_C62 * u2[i]
                        + RO_C63 * u3[i]
                        + RO_C64 * u4[i]
                        + RO_C65 * u5[i]);
        }
        lu_solve(lu, n, piv, u6);
        // The scaled error components into fs, free once stage 6 has used it.
        let (rtol, atol) = (tol.rtol, &tol.atol[..n]);
        for (i, v) in y_new.iter_mut().enumerate() {
            *v = ys[i] + u6[i];
            bad |= nonfinite(*v);
            fs[i] = u6[i] / (atol[i] + rtol * y[i].abs().max(v.abs()));
        }
        if bad != 0 {
            return Attempt::NotFinite;
        }
        Attempt::Done(max_norm(fs))
    }

    fn accept(&mut self, sys: &mut Counted, t1: f64, y1: &[f64]) -> bool {
        self.restart(sys, t1, y1)
    }

    fn dense(&self) -> Dense<'_> {
        let [u1, u2, u3, u4, u5, _] = &self.u;
        Dense::Rodas([u1, u2, u3, u4, u5])
    }
}

/// In-place LU factorization with partial pivoting of the row-major n x n matrix `a`
/// ([GVL] Alg. 3.4.1, row-oriented so the inner loop runs along contiguous rows): L unit
/// lower below the diagonal, U on and above it, row k swapped with row piv[k] at step k.
/// False when a pivot column is zero or not finite.
fn lu_factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    for k in 0..n {
        let mut p = k;
        let mut big = a[k * n + k].abs();
        for i in k + 1..n {
            let v = a[i * n + k].abs();
            if v > big {
                big = v;
                p = i;
            }
        }
        if !(big > 0.0 && big.is_finite()) {
            return false;
        }
        piv[k] = p;
        if p != k {
            let (upper, lower) = a.split_at_mut(p * n);
            upper[k * n..(k + 1) * n].swap_with_slice(&mut lower[..n]);
        }
        let (done, rest) = a.split_at_mut((k + 1) * n);
        let row_k = &done[k * n..];
        let inv = 1.0 / row_k[k];
        for row in rest.chunks_exact_mut(n) {
            let l = row[k] * inv;
            row[k] = l;
            if l != 0.0 {
                for (x, u) in row[k + 1..].iter_mut().zip(&row_k[k + 1..]) {
                    *x -= l * u;
                }
            }
        }
    }
    true
}

/// Solve A x = b in place with the factors of `lu_factor`.
fn lu_solve(lu: &[f64], n: usize, piv: &[usize], b: &mut [f64]) {
    for (k, &p) in piv.iter().enumerate().take(n) {
        if p != k {
            b.swap(k, p);
        }
    }
    for i in 0..n {
        let row = &lu[i * n..i * n + i];
        let s: f64 = row.iter().zip(&b[..i]).map(|(l, x)| l * x).sum();
        b[i] -= s;
    }
    for i in (0..n).rev() {
        let row = &lu[i * n + i + 1..(i + 1) * n];
        let s: f64 = row.iter().zip(&b[i + 1..n]).map(|(u, x)| u * x).sum();
        b[i] = (b[i] - s) / lu[i * n + i];
    }
}

// ---------------------------------------------------------------------------------------
// Classical RK4
// ---------------------------------------------------------------------------------------

struct Rk4 {
    f0: Vec<f64>,
    f1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    ys: Vec<f64>,
}

impl Scheme for Rk4 {
    const ORDER: i32 = 4;

    fn new(n: usize) -> Rk4 {
        Rk4 {
            f0: vec![0.0; n],
            f1: vec![0.0; n],
            k2: vec![0.0; n],
            k3: vec![0.0; n],
            k4: vec![0.0; n],
            ys: vec![0.0; n],
        }
    }

    fn controller() -> Controller {
        // Never consulted: RK4 runs with fixed steps only.
        Controller::pi(0.0, 0.2, 0.2, 5.0)
    }

    fn restart(&mut self, sys: &mut Counted, t: f64, y: &[f64]) -> bool {
        sys.rhs(t, y, &mut self.f0);
        all_finite(&self.f0)
    }

    fn start_buffers(&mut self) -> (&[f64], &mut [f64], &mut [f64]) {
        (&self.f0, &mut self.ys, &mut self.k2)
    }

    fn attempt(
        &mut self,
        sys: &mut Counted,
        t: f64,
        t1: f64,
        y: &[f64],
        y_new: &mut [f64],
        _tol: &Tolerance,
    ) -> Attempt {
        let h = t1 - t;
        let tm = t + 0.5 * h;
        let n = y.len();
        let (k1, k2, k3) = (&self.f0[..n], &mut self.k2[..n], &mut self.k3[..n]);
        let (k4, ys, y_new) = (&mut self.k4[..n], &mut self.ys[..n], &mut y_new[..n]);
        // The classical 4-stage method of Kutta (1901), [HNW I] II.1, (1.9). Stage
        // arguments are flagged as in `Dopri`.
        let mut bad = 0u64;
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + 0.5 * h * k1[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(tm, ys, k2);
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + 0.5 * h * k2[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(tm, ys, k3);
        for (i, v) in ys.iter_mut().enumerate() {
            *v = y[i] + h * k3[i];
            bad |= nonfinite(*v);
        }
        sys.rhs(t1, ys, k4);
        for (i, v) in y_new.iter_mut().enumerate() {
            *v = y[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            bad |= nonfinite(*v);
        }
        // The end slope is the Hermite data and the next step's k1: one call, two uses.
        sys.rhs(t1, y_new, &mut self.f1);
        if bad != 0 || !all_finite(&self.f1) {
            return Attempt::NotFinite;
        }
        Attempt::Done(0.0)
    }

    fn accept(&mut self, _sys: &mut Counted, _t1: f64, _y1: &[f64]) -> bool {
        std::mem::swap(&mut self.f0, &mut self.f1);
        true
    }

    fn dense(&self) -> Dense<'_> {
        Dense::Hermite(&self.f0, &self.f1)
    }
}

// ---------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------

#[cfg(test)]
mod tests;
