//! Closed forms beside the integration: the peaks of pulse responses (Duhamel), the one-DOF free response, and Coulomb free decay.

// The run's shared types and the imports of `transient` (not every file needs each).
#[allow(unused_imports)]
use super::*;

/// The peak of a one-DOF response from rest to a standard input, by the convolution
/// (Duhamel) integral in closed form (capabilities, pulse catalogue): a step F0 gives
/// (F0/k)(1 + e^(-zeta pi / sqrt(1 - zeta^2))); an undamped rectangular pulse 2 F0/k for
/// t0 >= Tn/2, else 2 (F0/k) sin(pi t0/Tn); an impulse I, undamped, I/(m w_n).
pub(super) fn duhamel_peak(
    m: f64,
    c: f64,
    k: f64,
    sig: &Signal,
    scale: f64,
) -> Option<(f64, String)> {
    use crate::eval::signal::PulseShape;
    let (sig, scale) = match sig {
        Signal::Scaled { factor, signal } => (signal.as_ref(), scale * factor),
        other => (other, scale),
    };
    if m <= 0.0 || k <= 0.0 {
        return None;
    }
    let wn = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let tn = 2.0 * PI / wn;
    match sig {
        Signal::Step { amplitude, .. } if zeta < 1.0 => {
            let f0 = (amplitude * scale).abs();
            let over = (-zeta * PI / (1.0 - zeta * zeta).sqrt()).exp();
            Some((
                f0 / k * (1.0 + over),
                "step: (F0/k)(1 + e^(-zeta pi/sqrt(1 - zeta^2)))".into(),
            ))
        }
        Signal::Pulse {
            shape: PulseShape::Rectangular,
            amplitude,
            duration,
            ..
        } if zeta == 0.0 => {
            let f0 = (amplitude * scale).abs();
            let a = duration / tn;
            if a >= 0.5 {
                Some((2.0 * f0 / k, "rectangular pulse, t0 >= Tn/2: 2 F0/k".into()))
            } else {
                Some((
                    2.0 * f0 / k * (PI * a).sin(),
                    "rectangular pulse, t0 < Tn/2: 2 (F0/k) sin(pi t0/Tn)".into(),
                ))
            }
        }
        Signal::Pulse {
            shape: shape @ (PulseShape::HalfSine | PulseShape::Triangular),
            amplitude,
            duration,
            ..
        } if zeta == 0.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            let (peak, how) = if *shape == PulseShape::HalfSine {
                (
                    half_sine_peak(wn, *duration),
                    "half-sine pulse: the larger of the in-pulse maximum and the residual \
                     2 r |cos(pi/2r)| / |1 - r^2| (F0/k), r = Tn/(2 t0)",
                )
            } else {
                (
                    triangle_peak(wn, *duration),
                    "symmetric triangular pulse: three ramps superposed (Duhamel), the larger \
                     of the in-pulse maximum and the residual amplitude",
                )
            };
            Some((f0 / k * peak, how.into()))
        }
        Signal::Pulse {
            shape: PulseShape::Rectangular,
            amplitude,
            duration,
            ..
        } if zeta > 0.0 && zeta < 1.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            Some((
                f0 / k * rectangle_damped_peak(wn, zeta, *duration),
                "rectangular pulse, damped: the step response g(t) less g(t - t0), at its \
                 first overshoot inside the pulse and its first extremum after it"
                    .into(),
            ))
        }
        Signal::Pulse {
            shape: shape @ (PulseShape::HalfSine | PulseShape::Triangular),
            amplitude,
            duration,
            ..
        } if zeta > 0.0 && zeta < 1.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            let (peak, how) = if *shape == PulseShape::HalfSine {
                (
                    half_sine_damped_peak(wn, zeta, *duration),
                    "half-sine pulse, damped: the steady harmonic X sin(W t - phi) plus the free \
                     motion that starts it from rest, then the free decay; extrema where x' = 0",
                )
            } else {
                (
                    ramps_damped_peak(
                        wn,
                        zeta,
                        *duration,
                        &[
                            (Unit::Ramp, 2.0 / duration, 0.0),
                            (Unit::Ramp, -4.0 / duration, 0.5 * duration),
                            (Unit::Ramp, 2.0 / duration, *duration),
                        ],
                    ),
                    "symmetric triangular pulse, damped: three ramps superposed (Duhamel), \
                     then the free decay; extrema where x' = 0",
                )
            };
            Some((f0 / k * peak, how.into()))
        }
        Signal::Pulse {
            shape: PulseShape::DecayingTriangle,
            amplitude,
            duration,
            ..
        } if zeta < 1.0 && *duration > 0.0 => {
            let f0 = (amplitude * scale).abs();
            // F0 (1 - t/t0) = a step less a ramp, and a ramp at t0 that ends the load.
            let peak = ramps_damped_peak(
                wn,
                zeta,
                *duration,
                &[
                    (Unit::Step, 1.0, 0.0),
                    (Unit::Ramp, -1.0 / duration, 0.0),
                    (Unit::Ramp, 1.0 / duration, *duration),
                ],
            );
            Some((
                f0 / k * peak,
                "decaying triangular pulse: a step less a ramp, a ramp at t0 ending it \
                 (Duhamel), then the free decay; extrema where x' = 0"
                    .into(),
            ))
        }
        Signal::Impulse { magnitude, .. } if zeta == 0.0 => Some((
            (magnitude * scale).abs() / (m * wn),
            "impulse: I/(m w_n)".into(),
        )),
        Signal::Impulse { magnitude, .. } if zeta < 1.0 => {
            // x = I/(m w_d) e^(-zeta w_n t) sin(w_d t), largest where tan(w_d t) = w_d/(zeta w_n).
            let s = (1.0 - zeta * zeta).sqrt();
            let peak = (-zeta / s * s.atan2(zeta)).exp();
            Some((
                (magnitude * scale).abs() / (m * wn) * peak,
                "impulse, damped: (I/(m w_n)) e^(-zeta/sqrt(1 - zeta^2) atan(sqrt(1 - zeta^2)/zeta))"
                    .into(),
            ))
        }
        _ => None,
    }
}

/// Peak |x| / (F0/k) of an underdamped one-DOF system from rest under a rectangular pulse
/// F0 for 0 <= t <= t0 (Duhamel's integral as superposed steps): x = g(t) - g(t - t0),
/// g(t) = 1 - e^(-zeta w_n t) (cos w_d t + zeta/sqrt(1 - zeta^2) sin w_d t) the unit step
/// response. In the pulse g rises to its first overshoot at pi/w_d (or to t0, before it).
/// After it x' = 0 where e^(-zeta w_n t) sin w_d t = e^(-zeta w_n (t - t0)) sin w_d (t - t0),
/// i.e. tan(w_d t) = -E sin(w_d t0) / (1 - E cos(w_d t0)), E = e^(zeta w_n t0); the first
/// such t after t0 is the largest residual extremum, the motion decaying after it.
pub(super) fn rectangle_damped_peak(wn: f64, zeta: f64, t0: f64) -> f64 {
    let s = (1.0 - zeta * zeta).sqrt();
    let wd = wn * s;
    let g = |t: f64| {
        if t <= 0.0 {
            0.0
        } else {
            1.0 - (-zeta * wn * t).exp() * ((wd * t).cos() + zeta / s * (wd * t).sin())
        }
    };
    let x = |t: f64| g(t) - g(t - t0);
    let inside = g((PI / wd).min(t0));
    let e = (zeta * wn * t0).exp();
    let theta = wd * t0;
    // w_d t = phi + n pi; the first root past t0.
    let phi = (-e * theta.sin()).atan2(1.0 - e * theta.cos());
    let mut t = phi / wd;
    while t <= t0 * (1.0 + 1e-12) {
        t += PI / wd;
    }
    inside.max(x(t).abs())
}

/// A unit load's response from rest in units of F0/k (k = 1, m = 1/w_n^2): a unit step or
/// a ramp of unit slope.
#[derive(Clone, Copy)]
pub(super) enum Unit {
    Step,
    Ramp,
}

/// (x, x') of `unit` at u (zero for u <= 0), underdamped: with s = zeta w_n and w_d =
/// w_n sqrt(1 - zeta^2), the step gives 1 - e^(-s u)(cos w_d u + (s/w_d) sin w_d u) and the
/// ramp u - 2 zeta/w_n + e^(-s u)((2 zeta/w_n) cos w_d u + ((2 zeta^2 - 1)/w_d) sin w_d u)
/// (the particular (u - c/k) plus the free motion that starts it from rest).
pub(super) fn unit_response(unit: Unit, wn: f64, zeta: f64, u: f64) -> (f64, f64) {
    if u <= 0.0 {
        return (0.0, 0.0);
    }
    let (s, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    let (e, (sn, cs)) = ((-s * u).exp(), (wd * u).sin_cos());
    // e^(-s u)(a cos + b sin) and its rate e^(-s u)((w_d b - s a) cos - (s b + w_d a) sin).
    let free = |a: f64, b: f64| {
        (
            e * (a * cs + b * sn),
            e * ((wd * b - s * a) * cs - (s * b + wd * a) * sn),
        )
    };
    match unit {
        Unit::Step => {
            let (x, v) = free(-1.0, -s / wd);
            (1.0 + x, v)
        }
        Unit::Ramp => {
            let (x, v) = free(2.0 * zeta / wn, (2.0 * zeta * zeta - 1.0) / wd);
            (u - 2.0 * zeta / wn + x, 1.0 + v)
        }
    }
}

/// The largest |x| of a one-DOF response from rest given in closed form, (x, x') on the
/// load's span [0, t0], then the free decay: inside, at every zero of x' (bracketed on a
/// grid of 64 points a damped period and a load scale, refined by bisection) and at t0;
/// after, the free motion e^(-s tau)(a cos w_d tau + b sin w_d tau) from x(t0), x'(t0) has
/// its first extremum where tan(w_d tau) = (w_d b - s a)/(s b + w_d a), and decays after it.
pub(super) fn closed_form_peak(
    wn: f64,
    zeta: f64,
    t0: f64,
    scale: f64,
    xv: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let (s, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    let h = (2.0 * PI / wd).min(scale) / 64.0;
    let steps = ((t0 / h).ceil() as usize).clamp(64, 1_000_000);
    let dt = t0 / steps as f64;
    let (x1, v1) = xv(t0);
    let mut best = x1.abs();
    let mut prev = (0.0, xv(0.0).1);
    for i in 1..=steps {
        let t = i as f64 * dt;
        let (x, v) = xv(t);
        best = best.max(x.abs());
        if prev.1 * v < 0.0 {
            let (mut lo, mut hi) = (prev.0, t);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if xv(mid).1 * prev.1 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            best = best.max(xv(0.5 * (lo + hi)).0.abs());
        }
        prev = (t, v);
    }
    let (a, b) = (x1, (v1 + s * x1) / wd);
    let mut phase = (wd * b - s * a).atan2(s * b + wd * a);
    if phase < 0.0 {
        phase += PI;
    }
    let tau = phase / wd;
    let after = (-s * tau).exp() * (a * (wd * tau).cos() + b * (wd * tau).sin());
    best.max(after.abs())
}

/// Peak |x| / (F0/k) from rest under a load made of shifted steps and ramps,
/// sum weight * unit(t - shift), that vanishes after t0.
pub(super) fn ramps_damped_peak(wn: f64, zeta: f64, t0: f64, parts: &[(Unit, f64, f64)]) -> f64 {
    closed_form_peak(wn, zeta, t0, t0, |t| {
        parts.iter().fold((0.0, 0.0), |(x, v), &(unit, w, shift)| {
            let (ux, uv) = unit_response(unit, wn, zeta, t - shift);
            (x + w * ux, v + w * uv)
        })
    })
}

/// Peak |x| / (F0/k) of an underdamped one-DOF system from rest under F0 sin(W t),
/// W = pi/t0, for 0 <= t <= t0: the steady harmonic X sin(W t - phi), with
/// X = 1/sqrt((1 - r^2)^2 + (2 zeta r)^2), tan phi = 2 zeta r/(1 - r^2) and r = W/w_n, plus
/// the free motion from
/// x(0) = X sin phi, x'(0) = -X W cos phi that cancels it at the start.
pub(super) fn half_sine_damped_peak(wn: f64, zeta: f64, t0: f64) -> f64 {
    let w = PI / t0;
    let r = w / wn;
    let (s, wd) = (zeta * wn, wn * (1.0 - zeta * zeta).sqrt());
    let amp = 1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt();
    let phi = (2.0 * zeta * r).atan2(1.0 - r * r);
    let a = amp * phi.sin();
    let b = (s * a - amp * w * phi.cos()) / wd;
    closed_form_peak(wn, zeta, t0, t0, |t| {
        let (e, (sn, cs)) = ((-s * t).exp(), (wd * t).sin_cos());
        (
            amp * (w * t - phi).sin() + e * (a * cs + b * sn),
            amp * w * (w * t - phi).cos() + e * ((wd * b - s * a) * cs - (s * b + wd * a) * sn),
        )
    })
}

/// Peak |x| / (F0/k) of an undamped one-DOF system from rest under a half-sine pulse
/// F0 sin(pi t / t0), 0 <= t <= t0 (Duhamel's integral; e.g. Rao, Mechanical Vibrations,
/// the half-sine shock spectrum). With W = pi/t0 and r = W/w_n = Tn/(2 t0), in the pulse
/// x = (sin W t - r sin w_n t)/(1 - r^2), whose rate vanishes where cos W t = cos w_n t,
/// i.e. t = 2 pi n/(w_n + W) or 2 pi n/|w_n - W|; after it the residual amplitude is
/// 2 r |cos(pi/(2r))| / |1 - r^2|. At r = 1, x = (sin w t - w t cos w t)/2 rises to pi/2.
pub(super) fn half_sine_peak(wn: f64, t0: f64) -> f64 {
    let w = PI / t0;
    let r = w / wn;
    if (r - 1.0).abs() < 1e-9 {
        return PI / 2.0;
    }
    let x = |t: f64| ((w * t).sin() - r * (wn * t).sin()) / (1.0 - r * r);
    let mut best = x(t0).abs();
    for rate in [wn + w, (wn - w).abs()] {
        let period = 2.0 * PI / rate;
        let mut n = 1.0;
        while n * period <= t0 {
            best = best.max(x(n * period).abs());
            n += 1.0;
        }
    }
    let residual = 2.0 * r * (PI / (2.0 * r)).cos().abs() / (1.0 - r * r).abs();
    best.max(residual)
}

/// Peak |x| / (F0/k) of an undamped one-DOF system from rest under a symmetric triangular
/// pulse of duration t0 (apex F0 at t0/2). The load is three ramps, (2 F0/t0)(t - 2 (t -
/// t0/2)+ + (t - t0)+), and a ramp of slope s gives x = (s/k)(t - sin(w t)/w), so
/// x k/F0 = (2/t0)(r(t) - 2 r(t - t0/2) + r(t - t0)), r(u) = u - sin(w u)/w for u > 0.
/// On the rise x grows monotonically; on the fall its rate vanishes where
/// (2 cos b - 1) cos wt + 2 sin b sin wt = 1, b = w t0/2; after the pulse the residual
/// amplitude is sqrt(x(t0)^2 + (x'(t0)/w)^2).
pub(super) fn triangle_peak(wn: f64, t0: f64) -> f64 {
    let ramp = |u: f64| {
        if u > 0.0 {
            u - (wn * u).sin() / wn
        } else {
            0.0
        }
    };
    let rate = |u: f64| if u > 0.0 { 1.0 - (wn * u).cos() } else { 0.0 };
    let half = 0.5 * t0;
    let x = |t: f64| 2.0 / t0 * (ramp(t) - 2.0 * ramp(t - half) + ramp(t - t0));
    let v = |t: f64| 2.0 / t0 * (rate(t) - 2.0 * rate(t - half) + rate(t - t0));
    let mut best = x(half).abs().max(x(t0).abs());
    let b = wn * half;
    let (p, q) = (2.0 * b.cos() - 1.0, 2.0 * b.sin());
    let r = p.hypot(q);
    if r >= 1.0 {
        let phi = q.atan2(p);
        let spread = (1.0 / r).acos();
        for base in [phi + spread, phi - spread] {
            // wt = base + 2 pi n inside the fall (half, t0).
            let first = ((wn * half - base) / (2.0 * PI)).ceil();
            let mut n = first;
            loop {
                let t = (base + 2.0 * PI * n) / wn;
                if t >= t0 {
                    break;
                }
                if t > half {
                    best = best.max(x(t).abs());
                }
                n += 1.0;
            }
        }
    }
    let residual = (x(t0).powi(2) + (v(t0) / wn).powi(2)).sqrt();
    best.max(residual)
}

pub fn free_response(m: f64, c: f64, k: f64, x0: f64, v0: f64, unit: Dim) -> FreeResponse {
    let wn = if m > 0.0 && k > 0.0 {
        (k / m).sqrt()
    } else {
        0.0
    };
    let zeta = if wn > 0.0 {
        c / (2.0 * (k * m).sqrt())
    } else {
        0.0
    };
    let form = if (zeta - 1.0).abs() < 1e-9 {
        FreeForm::Critical {
            omega: wn,
            c0: x0,
            c1: v0 + wn * x0,
        }
    } else if zeta > 1.0 {
        let r = (zeta * zeta - 1.0).sqrt();
        let (s1, s2) = (wn * (zeta - r), wn * (zeta + r));
        FreeForm::Overdamped {
            a1: (v0 + s2 * x0) / (s2 - s1),
            s1,
            a2: -(v0 + s1 * x0) / (s2 - s1),
            s2,
        }
    } else {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        let decay = zeta * wn;
        let amplitude = if wd > 0.0 {
            (x0 * x0 + ((v0 + decay * x0) / wd).powi(2)).sqrt()
        } else {
            x0.abs()
        };
        let phase = (x0 * wd).atan2(v0 + decay * x0);
        FreeForm::Oscillating {
            amplitude,
            decay,
            omega: wd,
            phase,
        }
    };
    FreeResponse {
        form,
        omega_n: wn,
        zeta,
        x0,
        v0,
        unit,
    }
}

impl FreeResponse {
    pub fn at(&self, t: f64) -> f64 {
        match self.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                if omega == 0.0 {
                    self.x0 + self.v0 * t
                } else {
                    amplitude * (-decay * t).exp() * (omega * t + phase).sin()
                }
            }
            FreeForm::Critical { omega, c0, c1 } => (-omega * t).exp() * (c0 + c1 * t),
            FreeForm::Overdamped { a1, s1, a2, s2 } => a1 * (-s1 * t).exp() + a2 * (-s2 * t).exp(),
        }
    }

    pub fn velocity(&self, t: f64) -> f64 {
        match self.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                if omega == 0.0 {
                    self.v0
                } else {
                    amplitude
                        * (-decay * t).exp()
                        * (omega * (omega * t + phase).cos() - decay * (omega * t + phase).sin())
                }
            }
            FreeForm::Critical { omega, c0, c1 } => {
                (-omega * t).exp() * (c1 - omega * (c0 + c1 * t))
            }
            FreeForm::Overdamped { a1, s1, a2, s2 } => {
                -a1 * s1 * (-s1 * t).exp() - a2 * s2 * (-s2 * t).exp()
            }
        }
    }

    /// The formula with its numbers, as a textbook writes it.
    pub fn formula(&self) -> String {
        let u = crate::units::unit_string(self.unit);
        let n = |x: f64| format_sig(x, 4);
        match self.form {
            FreeForm::Oscillating {
                amplitude,
                decay,
                omega,
                phase,
            } => {
                if omega == 0.0 {
                    format!("x(t) = {} + {} t", n(self.x0), n(self.v0))
                } else if decay == 0.0 {
                    format!(
                        "x(t) = {} {u} sin({} t + {})",
                        n(amplitude),
                        n(omega),
                        n(phase)
                    )
                } else {
                    format!(
                        "x(t) = {} {u} e^(-{} t) sin({} t + {})",
                        n(amplitude),
                        n(decay),
                        n(omega),
                        n(phase)
                    )
                }
            }
            FreeForm::Critical { omega, c0, c1 } => {
                format!("x(t) = e^(-{} t) ({} + {} t) {u}", n(omega), n(c0), n(c1))
            }
            FreeForm::Overdamped { a1, s1, a2, s2 } => format!(
                "x(t) = {} {u} e^(-{} t) + {} {u} e^(-{} t)",
                n(a1),
                n(s1),
                n(a2),
                n(s2)
            ),
        }
    }

    /// Logarithmic decrement 2 pi zeta / sqrt(1 - zeta^2) (underdamped).
    pub fn log_decrement(&self) -> Option<f64> {
        if self.zeta > 0.0 && self.zeta < 1.0 {
            Some(2.0 * PI * self.zeta / (1.0 - self.zeta * self.zeta).sqrt())
        } else {
            None
        }
    }
}

pub(super) fn friction_decay(
    ctx: &Context,
    dynamic: &crate::assembly::Dynamic,
    x0: f64,
    until: f64,
    coordinates: &[String],
    kinds: &[CoordKind],
    times: &[f64],
) -> TransientResult {
    let a = ctx.assembled;
    let m = dynamic.m[(0, 0)];
    let k = dynamic.k[(0, 0)];
    // The friction force acting on the coordinate: the element force times its lever factor.
    let fk: f64 = a
        .frictions
        .iter()
        .map(|f| f.kinetic * f.delta.terms.iter().map(|(_, c)| c.abs()).sum::<f64>())
        .sum();
    let fs: f64 = a
        .frictions
        .iter()
        .map(|f| f.static_force * f.delta.terms.iter().map(|(_, c)| c.abs()).sum::<f64>())
        .sum();
    let wn = (k / m).sqrt();
    let half = PI / wn;
    let delta = fk / k;
    let mut turning = vec![x0];
    let mut xt = x0;
    let mut t = 0.0;
    let mut history = vec![(0.0, vec![x0], vec![0.0])];
    // Motion starts only if the spring overcomes static friction.
    while (k * xt).abs() > fs && turning.len() < 100_000 {
        // Moving towards the origin: friction opposes the velocity, so the motion is a half
        // cosine about the centre c = sign(x) * Delta.
        let centre = xt.signum() * delta;
        let next = 2.0 * centre - xt;
        for s in 1..=20 {
            let tau = half * s as f64 / 20.0;
            let x = centre + (xt - centre) * (wn * tau).cos();
            let v = -(xt - centre) * wn * (wn * tau).sin();
            if t + tau <= until {
                history.push((t + tau, vec![x], vec![v]));
            }
        }
        t += half;
        xt = next;
        turning.push(xt);
        if (xt - centre).abs() < 1e-15 {
            break;
        }
    }
    let peak = turning.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let samples = times
        .iter()
        .map(|&tq| {
            // Locate the half cycle containing tq.
            let i = ((tq / half).floor() as usize).min(turning.len().saturating_sub(1));
            let (x, v) = if i + 1 < turning.len() {
                let xt = turning[i];
                let centre = xt.signum() * delta;
                let tau = tq - i as f64 * half;
                (
                    centre + (xt - centre) * (wn * tau).cos(),
                    -(xt - centre) * wn * (wn * tau).sin(),
                )
            } else {
                (*turning.last().unwrap_or(&x0), 0.0)
            };
            Sample {
                t: tq,
                x: vec![x],
                v: vec![v],
                a: vec![0.0],
            }
        })
        .collect();
    let rest = *turning.last().unwrap_or(&x0);
    TransientResult {
        closed_form: None,
        force_peaks: Vec::new(),
        transmitted_peak: None,
        coordinates: coordinates.to_vec(),
        kinds: kinds.to_vec(),
        method: Method::Exact,
        hold: Hold::Linear,
        step: half / 20.0,
        until,
        steps: history.len(),
        peak: vec![peak],
        peak_time: vec![0.0],
        samples,
        history,
        trace: None,
        free: None,
        friction_decay: Some(FrictionDecay {
            delta,
            turning_points: turning,
            half_period: half,
            rest,
            stop_time: t,
        }),
        inputs: Vec::new(),
        notes: a
            .frictions
            .iter()
            .filter_map(|f| f.normal_note.clone())
            .collect(),
        energy_drift: None,
        untrusted: Vec::new(),
        step_reason: "given by the closed form (no time stepping)".into(),
        self_check: None,
    }
}
