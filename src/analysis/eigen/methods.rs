//! `analysis modes { method = iteration | stodola | highest | holzer | dunkerley | rayleigh }`:
//! the classical methods of `classical`, run on the model's K and M, each beside the exact
//! eigen-solution with its error, and with the iterates for a textbook's table.

use crate::analysis::error::AnalysisError;
use crate::analysis::options;
use crate::analysis::results::{Node, Quantities};
use crate::analysis::Context;
use crate::eval::{AnalysisDef, OptionValue, Value};
use crate::numerics::classical::{self, HolzerEnd, IterationOptions, IterationResult, Target};
use crate::units::Dim;
use faer::Mat;

#[derive(Clone, Debug)]
pub struct MethodReport {
    pub method: String,
    pub coordinates: Vec<String>,
    pub iteration: Option<IterationResult>,
    /// The matrix iterated (D = A M, or M^-1 K), for the book's table.
    pub iterated: Option<Mat<f64>>,
    pub holzer: Option<classical::HolzerResult>,
    /// The method's estimate of w, rad/s, and the exact value of the same mode.
    pub estimate: f64,
    pub exact: f64,
    pub mode: usize,
    pub trace: bool,
    /// For the second mode: the book's sweeping matrix (the constraint X1^T M u = 0 solved
    /// for u_1, Kelly SP 5.50) and the swept matrix D S it gives.
    pub book_sweep: Option<(Mat<f64>, Mat<f64>)>,
    /// Rayleigh-Ritz on a member (`eigen::ritz`): every estimate beside its exact value.
    pub ritz: Option<RitzReport>,
}

#[derive(Clone, Debug)]
pub struct RitzReport {
    pub member: String,
    /// The trial shapes in words.
    pub basis: String,
    /// Coordinates off the member in the Ritz space.
    pub extra: usize,
    /// w, rad/s, lowest first, and the exact w of the same mode.
    pub estimates: Vec<f64>,
    pub exacts: Vec<f64>,
}

impl RitzReport {
    /// (estimate - exact) / exact per mode; NaN where the exact frequency is 0.
    pub fn errors(&self) -> Vec<f64> {
        self.estimates
            .iter()
            .zip(&self.exacts)
            .map(|(e, x)| if *x > 0.0 { (e - x) / x } else { f64::NAN })
            .collect()
    }
}

pub fn run(
    ctx: &Context,
    def: &AnalysisDef,
    method: &str,
    exact: &[f64],
    labels: &[String],
) -> Result<(MethodReport, Quantities), AnalysisError> {
    let dynamic = ctx.dynamic()?;
    if !dynamic.first_order.is_empty() {
        return Err(AnalysisError::Option {
            span: def.span,
            message: format!("`method = {method}` needs inertia on every coordinate"),
            label: "a damper-held node".into(),
            help: None,
        });
    }
    let (k, m) = (&dynamic.k, &dynamic.m);
    let n = k.nrows();
    let fail = |message: String| AnalysisError::Failed {
        span: def.span,
        message,
    };
    let mut opts = IterationOptions::default();
    if let Some(OptionValue::Value(v)) = def.option("start") {
        if let Value::List(items) = &v.value {
            if items.len() != n {
                return Err(AnalysisError::Option {
                    span: v.span,
                    message: format!("`start` has {} values for {n} coordinates", items.len()),
                    label: "one per coordinate".into(),
                    help: None,
                });
            }
            opts.start = Some(items.iter().map(|q| q.value).collect());
        }
    }
    if let Some(OptionValue::Word(w)) = def.option("normalize") {
        if let Some(i) = labels.iter().position(|l| *l == w.text) {
            opts.normalize = i;
        }
    }
    let target_mode = options::count(def, "mode")?.map(|c| c.0);
    let options::Flag(trace) = options::choice(def, "trace", options::Flag(false))?;
    let mut report = MethodReport {
        method: method.to_string(),
        coordinates: labels.to_vec(),
        iteration: None,
        iterated: None,
        holzer: None,
        estimate: f64::NAN,
        exact: f64::NAN,
        mode: 1,
        trace,
        book_sweep: None,
        ritz: None,
    };
    let positive: Vec<f64> = exact.iter().copied().filter(|w| *w > 0.0).collect();
    match method {
        "iteration" | "stodola" | "highest" => {
            let target = match (method, target_mode) {
                ("highest", _) => Target::Highest,
                (_, Some(1) | None) => Target::Lowest,
                (_, Some(k)) => Target::Mode(k),
            };
            let result = if method == "stodola" {
                let a = classical::flexibility(k).map_err(|_| fail("Stodola's method needs the flexibility matrix, and K is singular (a rigid-body mode)".into()))?;
                report.iterated = Some(&a * m);
                classical::stodola(&a, m, &opts)
            } else {
                report.iterated = match target {
                    Target::Highest => crate::numerics::dense::inverse(m).map(|mi| &mi * k),
                    _ => classical::flexibility(k).ok().map(|a| &a * m),
                };
                classical::matrix_iteration(k, m, target, &opts)
            }
            .map_err(fail)?;
            report.mode = match target {
                Target::Highest => n,
                Target::Lowest => 1,
                Target::Mode(k) => k,
            };
            if let (Target::Mode(2), Some(d)) = (target, &report.iterated) {
                let eig = ctx.eigen(def.span)?;
                let phi1: Vec<f64> = (0..n).map(|i| eig.phi_full[(i, 0)]).collect();
                let s = classical::book_sweeping_matrix(m, &phi1);
                let q = d * &s;
                report.book_sweep = Some((s, q));
            }
            report.estimate = result.omega;
            report.exact = exact.get(report.mode - 1).copied().unwrap_or(f64::NAN);
            report.iteration = Some(result);
        }
        "holzer" => {
            // A chain in coordinate order: diagonal M, tridiagonal K, springs between
            // neighbours; the free end is taken as the start (reversed if it is the right).
            let diag_m = (0..n).all(|i| (0..n).all(|j| i == j || m[(i, j)] == 0.0));
            let tri = (0..n).all(|i| (0..n).all(|j| i.abs_diff(j) <= 1 || k[(i, j)] == 0.0));
            if !diag_m || !tri || n < 1 {
                return Err(AnalysisError::Option {
                    span: def.span,
                    message: "Holzer's method is for chains: one coordinate after another, each joined to the next".into(),
                    label: "not a chain".into(),
                    help: Some("use `method = iteration`, or the default eigen-solution".into()),
                });
            }
            let springs: Vec<f64> = (0..n.saturating_sub(1)).map(|i| -k[(i, i + 1)]).collect();
            let ground_left = k[(0, 0)] - springs.first().copied().unwrap_or(0.0);
            let ground_right = k[(n - 1, n - 1)] - if n > 1 { springs[n - 2] } else { 0.0 };
            let tol = 1e-9 * k.norm_max();
            let mut inertias: Vec<f64> = (0..n).map(|i| m[(i, i)]).collect();
            let mut ks = springs.clone();
            let right = if ground_left.abs() <= tol {
                if ground_right.abs() > tol {
                    ks.push(ground_right);
                    HolzerEnd::Fixed
                } else {
                    HolzerEnd::Free
                }
            } else if ground_right.abs() <= tol {
                inertias.reverse();
                ks.reverse();
                ks.push(ground_left);
                HolzerEnd::Fixed
            } else {
                return Err(AnalysisError::Option {
                    span: def.span,
                    message: "Holzer's method here starts from a free end, and both ends of this chain are held".into(),
                    label: "no free end".into(),
                    help: Some("use `method = iteration`".into()),
                });
            };
            let wmax = exact.iter().fold(0.0f64, |a, b| a.max(*b));
            let from = options::frequency(def, "from")?.map_or(0.0, |f| f.0);
            let to = options::frequency(def, "to")?.map_or(1.2 * wmax.max(1.0), |f| f.0);
            let points = options::count(def, "points")?.map_or(400, |c| c.0);
            let h = classical::holzer(&inertias, &ks, right, from, to, points).map_err(fail)?;
            report.estimate = h
                .roots
                .iter()
                .copied()
                .find(|w| *w > 0.0)
                .unwrap_or(f64::NAN);
            report.exact = positive.first().copied().unwrap_or(f64::NAN);
            report.holzer = Some(h);
        }
        "dunkerley" => {
            let a = classical::flexibility(k).map_err(|_| {
                fail("Dunkerley's estimate needs the flexibility matrix, and K is singular".into())
            })?;
            report.estimate = classical::dunkerley(&a, m);
            report.exact = positive.first().copied().unwrap_or(f64::NAN);
        }
        "rayleigh" => {
            let (w, _) = classical::rayleigh(k, m, opts.start.as_deref()).map_err(fail)?;
            report.estimate = w;
            report.exact = positive.first().copied().unwrap_or(f64::NAN);
        }
        "ritz" => return Err(AnalysisError::Option {
            span: def.span,
            message: "`method = ritz` takes trial shapes along a member, and the model has none"
                .into(),
            label: "no member".into(),
            help: Some(
                "on a lumped model, `method = rayleigh` takes a trial vector with `start = [...]`"
                    .into(),
            ),
        }),
        _ => {}
    }
    let q = quantities(&report);
    Ok((report, q))
}

pub fn quantities(r: &MethodReport) -> Quantities {
    let mut q = Quantities::default();
    let w = Dim::new(0, 0, -1, 1);
    if let Some(rz) = &r.ritz {
        // `estimate` is the first, `estimate[i]` the i-th (sketch-2 rule 15).
        let errors = rz.errors();
        q.push(
            "estimate",
            Node::Solutions {
                values: rz.estimates.clone(),
                dim: w,
            },
        );
        q.push(
            "exact",
            Node::Solutions {
                values: rz.exacts.clone(),
                dim: w,
            },
        );
        q.push(
            "estimate_error",
            Node::Solutions {
                values: errors,
                dim: Dim::NONE,
            },
        );
        return q;
    }
    q.push("estimate", Node::value(r.estimate, w));
    q.push("exact", Node::value(r.exact, w));
    q.push(
        "estimate_error",
        Node::value((r.estimate - r.exact) / r.exact, Dim::NONE),
    );
    let dims = vec![Dim::NONE; r.coordinates.len()];
    let mat =
        |m: &Mat<f64>| Node::matrix(&r.coordinates, &r.coordinates, |i, j| (m[(i, j)], dims[j]));
    if let Some(it) = &r.iteration {
        q.push(
            "iterate",
            Node::list(
                it.iterates
                    .iter()
                    .map(|i| Node::labelled_values(&r.coordinates, &i.vector, &dims))
                    .collect(),
            ),
        );
        q.push(
            "scale",
            Node::values(
                &it.iterates.iter().map(|i| i.scale).collect::<Vec<_>>(),
                Dim::NONE,
            ),
        );
        q.push(
            "estimate_shape",
            Node::labelled_values(&r.coordinates, &it.shape, &dims),
        );
        q.push("eigenvalue", Node::value(it.eigenvalue, Dim::NONE));
        if let Some(d) = &r.iterated {
            q.push("iterated_matrix", mat(d));
        }
        if let Some(s) = &it.sweep {
            q.push("sweeping_matrix", mat(s));
        }
        if let Some(s) = &it.swept {
            q.push("swept_matrix", mat(s));
        }
    }
    if let Some((s, sw)) = &r.book_sweep {
        q.push("book_sweeping_matrix", mat(s));
        q.push("book_swept_matrix", mat(sw));
    }
    if let Some(h) = &r.holzer {
        q.push("holzer_root", Node::values(&h.roots, w));
    }
    q
}
