//! `analysis equilibria` (language rule 23): every equilibrium of the unforced model of one
//! or two coordinates in a stated range, r(q, 0) = f (the static loads, gravity and
//! constants kept), each with the eigenvalues of its linearization
//! M y'' + C_t y' + K_t y = 0 and its type. Roots by `numerics::equilibria` (2,000 samples
//! per coordinate; a 200 x 200 grid and Newton for two). A one-coordinate conservative
//! model also gets the potential energy at each equilibrium and the separatrix energy (the
//! lowest saddle's).

use super::system::{dense_mass, FreeMotion, NonlinearSystem};
use crate::analysis::error::AnalysisError;
use crate::analysis::registry::{Analysis, Needs, Solved, EXPRESSION};
use crate::analysis::results::{Node, Quantities};
use crate::analysis::structure::r#static::static_loads;
use crate::analysis::Context;
use crate::assembly::Assembled;
use crate::eval::{AnalysisDef, AnalysisKey, OptionValue, Value};
use crate::model::CoordKind;
use crate::numerics::equilibria::{
    classify, linearization_eigenvalues, roots_1d, roots_2d, EquilibriumType, Root,
};
use crate::numerics::ode::{dopri5, Flow, NoEvents, Settings, Step, Tolerance};
use crate::units::Dim;
use faer::Mat;
use std::f64::consts::PI;

#[derive(Clone, Debug)]
pub struct Equilibrium {
    pub position: Vec<f64>,
    pub eigenvalues: Vec<(f64, f64)>,
    pub kind: EquilibriumType,
    /// One end of a continuum of equilibria.
    pub continuum_end: bool,
    pub potential: Option<f64>,
}

#[derive(Clone, Debug)]
pub struct EquilibriaResult {
    pub coordinates: Vec<String>,
    pub kinds: Vec<CoordKind>,
    pub from: Vec<f64>,
    pub to: Vec<f64>,
    pub equilibria: Vec<Equilibrium>,
    pub separatrix_energy: Option<f64>,
    pub conservative: bool,
    /// One coordinate: the phase portrait (x, x') for `--out`.
    pub portrait: Option<Portrait>,
}

/// Trajectories from a grid of initial states (each forward and backward in time) and the
/// separatrices (the stable and unstable manifolds of each saddle), clipped to the box.
#[derive(Clone, Debug)]
pub struct Portrait {
    pub trajectories: Vec<Vec<(f64, f64)>>,
    pub separatrices: Vec<Vec<(f64, f64)>>,
    pub x: (f64, f64),
    pub v: (f64, f64),
}

pub struct Equilibria;

impl Analysis for Equilibria {
    fn word(&self) -> &'static str {
        "equilibria"
    }

    fn keys(&self) -> &'static [AnalysisKey] {
        &[("from", EXPRESSION), ("to", EXPRESSION)]
    }

    fn takes_laws(&self) -> bool {
        true
    }

    fn needs(&self, _assembled: &Assembled, _def: &AnalysisDef) -> Needs {
        Needs::Triplets
    }

    fn run(&self, ctx: &Context, def: &AnalysisDef) -> Result<Solved, AnalysisError> {
        let r = run(ctx, def)?;
        let q = quantities(&r);
        Ok(Solved::new(r, q))
    }
}

/// `from` or `to`: one value for every coordinate, or one per coordinate; an angle's
/// default is -pi or pi, a translation's must be given.
fn bound(
    def: &AnalysisDef,
    key: &str,
    kinds: &[CoordKind],
    names: &[String],
    sign: f64,
) -> Result<Vec<f64>, AnalysisError> {
    let n = kinds.len();
    let values = match def.option(key) {
        None => None,
        Some(OptionValue::Value(v)) => Some((
            match &v.value {
                Value::List(items) => items.clone(),
                Value::Quantity(q) => vec![*q; n],
                _ => Vec::new(),
            },
            v.span,
        )),
        Some(_) => Some((Vec::new(), def.span)),
    };
    match values {
        None => kinds
            .iter()
            .zip(names)
            .map(|(k, name)| match k {
                CoordKind::Rotation => Ok(sign * PI),
                CoordKind::Translation => Err(AnalysisError::Option {
                    span: def.span,
                    message: format!(
                        "the search range of the translation `{name}` needs `from` and `to`"
                    ),
                    label: format!("no `{key}`"),
                    help: Some("e.g. `analysis equilibria { from = -0.1 m, to = 0.1 m }` (an angle's range is -pi to pi unless given)".into()),
                }),
            })
            .collect(),
        Some((items, span)) => {
            if items.len() != n {
                return Err(AnalysisError::Option {
                    span,
                    message: format!(
                        "`{key}` is one value, or a list of one per coordinate ({n})"
                    ),
                    label: format!("{} given", items.len()),
                    help: None,
                });
            }
            items
                .iter()
                .zip(kinds)
                .map(|(q, k)| {
                    q.bind(k.dim()).map_err(|_| AnalysisError::Option {
                        span,
                        message: format!(
                            "`{key}` of a {} is {}",
                            if *k == CoordKind::Rotation {
                                "rotation"
                            } else {
                                "translation"
                            },
                            crate::eval::unit_label(k.dim())
                        ),
                        label: "wrong unit".into(),
                        help: None,
                    })
                })
                .collect()
        }
    }
}

fn run(ctx: &Context, def: &AnalysisDef) -> Result<EquilibriaResult, AnalysisError> {
    let a = ctx.assembled;
    let n = a.dofs.len();
    if n == 0 || n > 2 {
        return Err(AnalysisError::Option {
            span: def.kind_span,
            message: format!(
                "`analysis equilibria` searches models of one or two coordinates; this one has {n}"
            ),
            label: "one or two coordinates".into(),
            help: Some("`analysis static` finds the static equilibrium of any model".into()),
        });
    }
    let names: Vec<String> = a.dofs.iter().map(|d| d.name.clone()).collect();
    let kinds: Vec<CoordKind> = a.dofs.iter().map(|d| d.kind).collect();
    let from = bound(def, "from", &kinds, &names, -1.0)?;
    let to = bound(def, "to", &kinds, &names, 1.0)?;
    if from
        .iter()
        .zip(&to)
        .any(|(f, t)| f.partial_cmp(t) != Some(std::cmp::Ordering::Less))
    {
        return Err(AnalysisError::Option {
            span: def.span,
            message: "the search range runs from `from` up to `to`".into(),
            label: "an empty range".into(),
            help: None,
        });
    }
    let loads = static_loads(a);
    let sys = NonlinearSystem::new(a);
    let mass = dense_mass(a);
    let m: Vec<f64> = (0..n * n).map(|k| mass[(k / n, k % n)]).collect();
    let zeros = vec![0.0; n];
    let y = &loads.y;
    let residual = |q: &[f64]| -> Vec<f64> {
        let mut r = vec![0.0; n];
        sys.internal(q, &zeros, y, &[], &mut Vec::new(), &mut r);
        r.iter().zip(&loads.f).map(|(a, b)| a - b).collect()
    };
    let roots = if n == 1 {
        let f = |x: f64| residual(&[x])[0];
        let df = |x: f64| sys.tangent_k(&[x], &[0.0], y, &[])[0];
        roots_1d(&f, &df, from[0], to[0], 2000)
    } else {
        let f = |q: [f64; 2]| {
            let r = residual(&q);
            [r[0], r[1]]
        };
        let jac = |q: [f64; 2]| {
            let j = sys.tangent_k(&q, &[0.0, 0.0], y, &[]);
            [j[0], j[1], j[2], j[3]]
        };
        roots_2d(&f, &jac, [from[0], from[1]], [to[0], to[1]], 200)
    };
    let conservative = n == 1 && sys.is_conservative();
    let work_of_loads = |q: &[f64]| -> f64 { q.iter().zip(&loads.f).map(|(a, b)| a * b).sum() };
    let at = |q: Vec<f64>, continuum_end: bool| -> Result<Equilibrium, AnalysisError> {
        let k = sys.tangent_k(&q, &zeros, y, &[]);
        let c = sys.tangent_c(&q, &zeros, y, &[]);
        let eigenvalues =
            linearization_eigenvalues(n, &m, &c, &k).map_err(|message| AnalysisError::Failed {
                span: def.span,
                message,
            })?;
        let kind = if continuum_end {
            EquilibriumType::Degenerate
        } else {
            classify(&eigenvalues)
        };
        let potential = conservative.then(|| sys.potential(&q, y) - work_of_loads(&q));
        Ok(Equilibrium {
            position: q,
            eigenvalues,
            kind,
            continuum_end,
            potential,
        })
    };
    let mut equilibria = Vec::new();
    for r in roots {
        match r {
            Root::Point(q) => equilibria.push(at(q, false)?),
            Root::Continuum { from, to } => {
                equilibria.push(at(from, true)?);
                equilibria.push(at(to, true)?);
            }
        }
    }
    let separatrix_energy = equilibria
        .iter()
        .filter(|e| e.kind == EquilibriumType::Saddle)
        .filter_map(|e| e.potential)
        .reduce(f64::min);
    let portrait = if n == 1 {
        Some(portrait(
            &sys,
            &mass,
            loads.f[0],
            y,
            from[0],
            to[0],
            &equilibria,
        ))
    } else {
        None
    };
    Ok(EquilibriaResult {
        portrait,
        coordinates: names,
        kinds,
        from,
        to,
        equilibria,
        separatrix_energy,
        conservative,
    })
}

/// The curve from `start` for `time` (forward or backward), sampled 8 times a step from
/// the dense output, until it leaves the box (widened by a fifth on each side).
fn trace(
    plane: &mut FreeMotion,
    start: [f64; 2],
    time: f64,
    x: (f64, f64),
    v: (f64, f64),
) -> Vec<(f64, f64)> {
    let (wx, wv) = (0.2 * (x.1 - x.0), 0.2 * (v.1 - v.0));
    let inside =
        |p: &[f64]| p[0] >= x.0 - wx && p[0] <= x.1 + wx && p[1] >= v.0 - wv && p[1] <= v.1 + wv;
    let mut points = vec![(start[0], start[1])];
    let tol = Tolerance {
        rtol: 1e-8,
        atol: vec![1e-10 * (x.1 - x.0), 1e-10 * (v.1 - v.0)],
    };
    let mut settings = Settings::new(tol);
    settings.max_steps = 20_000;
    settings.h_max = time / 200.0;
    let mut buf = [0.0; 2];
    let _ = dopri5(
        plane,
        0.0,
        &start,
        time,
        &settings,
        &mut NoEvents,
        &mut |s: &Step| {
            for k in 1..=8 {
                let t = s.t0() + (s.t1() - s.t0()) * k as f64 / 8.0;
                s.at(t, &mut buf);
                points.push((buf[0], buf[1]));
                if !inside(&buf) {
                    return Flow::Stop;
                }
            }
            Flow::Continue
        },
    );
    points
}

/// The phase portrait of one coordinate: 7 x 4 starting states over the box (the range
/// searched, and velocities to +-w (to - from) / 2 with w the fastest linearization's),
/// each traced both ways for four of the slowest linearization's periods; from each saddle
/// its four separatrix branches, started 1e-6 of the box along its eigenvectors.
fn portrait(
    sys: &NonlinearSystem,
    mass: &Mat<f64>,
    f: f64,
    y: &[f64],
    from: f64,
    to: f64,
    equilibria: &[Equilibrium],
) -> Portrait {
    let m = mass[(0, 0)];
    let rates: Vec<f64> = equilibria
        .iter()
        .flat_map(|e| e.eigenvalues.iter().map(|l| l.0.hypot(l.1)))
        .filter(|r| *r > 0.0 && r.is_finite())
        .collect();
    let w_fast = rates.iter().copied().fold(0.0, f64::max);
    let w_slow = rates.iter().copied().fold(f64::INFINITY, f64::min);
    let (w_fast, w_slow) = if w_fast > 0.0 {
        (w_fast, w_slow)
    } else {
        let k = sys.tangent_k(&[0.5 * (from + to)], &[0.0], y, &[])[0];
        let w = (k.abs() / m).sqrt().max(1e-6);
        (w, w)
    };
    let vmax = 0.5 * (to - from) * w_fast;
    let (xb, vb) = ((from, to), (-vmax, vmax));
    let time = 4.0 * std::f64::consts::TAU / w_slow;
    let Some(mut plane) = FreeMotion::new(sys, mass, vec![f], y) else {
        return Portrait {
            trajectories: Vec::new(),
            separatrices: Vec::new(),
            x: (from, to),
            v: (0.0, 0.0),
        };
    };
    let mut trajectories = Vec::new();
    for i in 0..7 {
        for j in 0..4 {
            let x0 = from + (to - from) * (i as f64 + 0.5) / 7.0;
            let v0 = -vmax + 2.0 * vmax * (j as f64 + 0.5) / 4.0;
            for sign in [1.0, -1.0] {
                plane.sign = sign;
                trajectories.push(trace(&mut plane, [x0, v0], time, xb, vb));
            }
        }
    }
    let mut separatrices = Vec::new();
    let eps = 1e-6 * (to - from);
    for e in equilibria
        .iter()
        .filter(|e| e.kind == EquilibriumType::Saddle)
    {
        for l in &e.eigenvalues {
            // Direction (1, lambda) in (x, v); forward along the unstable one, backward
            // along the stable one.
            let norm = (1.0 + l.0 * l.0).sqrt();
            plane.sign = if l.0 > 0.0 { 1.0 } else { -1.0 };
            for side in [1.0, -1.0] {
                let start = [e.position[0] + side * eps / norm, side * eps * l.0 / norm];
                separatrices.push(trace(&mut plane, start, 2.0 * time, xb, vb));
            }
        }
    }
    Portrait {
        trajectories,
        separatrices,
        x: xb,
        v: vb,
    }
}

fn quantities(r: &EquilibriaResult) -> Quantities {
    let mut q = Quantities::default();
    let dims: Vec<Dim> = r.kinds.iter().map(|k| k.dim()).collect();
    let per_second = Dim::new(0, 0, -1, 0);
    q.push("count", Node::value(r.equilibria.len() as f64, Dim::NONE));
    q.push(
        "position",
        Node::list(
            r.equilibria
                .iter()
                .map(|e| Node::labelled_values(&r.coordinates, &e.position, &dims))
                .collect(),
        ),
    );
    q.push(
        "type",
        Node::list(
            r.equilibria
                .iter()
                .map(|e| Node::Text(e.kind.word().into()))
                .collect(),
        ),
    );
    for (name, pick) in [("eigenvalue_real", 0usize), ("eigenvalue_imag", 1usize)] {
        q.push(
            name,
            Node::list(
                r.equilibria
                    .iter()
                    .map(|e| {
                        Node::list(
                            e.eigenvalues
                                .iter()
                                .map(|l| Node::value(if pick == 0 { l.0 } else { l.1 }, per_second))
                                .collect(),
                        )
                    })
                    .collect(),
            ),
        );
    }
    if r.conservative {
        let energy = Dim::new(1, 2, -2, 0);
        q.push(
            "potential",
            Node::list(
                r.equilibria
                    .iter()
                    .map(|e| Node::value(e.potential.unwrap_or(f64::NAN), energy))
                    .collect(),
            ),
        );
        if let Some(e) = r.separatrix_energy {
            q.push("separatrix_energy", Node::value(e, energy));
        }
    }
    q
}
