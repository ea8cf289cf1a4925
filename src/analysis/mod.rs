//! Stage 5: the analyses. Each takes the assembled system and returns a result value with
//! units and labels; formatting lives in `report`.

pub mod eigen;
pub mod error;
pub mod expect;
pub mod frequency;
pub mod nonlinear;
pub mod options;
pub mod registry;
pub mod results;
pub mod sparse_routes;
pub mod structure;
pub mod study;
pub mod time;

pub use error::{AnalysisError, AnalysisWarning};
pub use results::{Node, Quantities};

use crate::assembly::{Assembled, AssemblyError, Dynamic};
use crate::eval::{AnalysisDef, AnalysisKind, Program};
use crate::model::Model;
use eigen::modes;
pub use registry::{AnalysisResult, Solved};
use std::cell::{OnceCell, RefCell};
use std::sync::Arc;

pub struct Context<'a> {
    pub program: &'a Program,
    pub model: &'a Model,
    pub assembled: &'a Assembled,
    pub dynamic: &'a Result<Dynamic, AssemblyError>,
    /// The caller's progress sink (a terminal bar, or nothing).
    progress: &'a dyn crate::progress::Sink,
    warnings: RefCell<Vec<AnalysisWarning>>,
    rigid_warned: RefCell<bool>,
    /// The undamped eigen-solution, solved once per run on first use: modes, harmonic,
    /// frf, transient, flexibility and the classical methods all need the same one.
    eigen: OnceCell<Result<modes::Eigen, String>>,
    /// How a study re-runs the file (the driver's session); none inside a trial.
    trials: Option<&'a dyn study::Trials>,
}

#[derive(Clone, Debug)]
pub struct Run {
    pub def: AnalysisDef,
    pub title: String,
    /// The analysis's result value; `result::<T>()` reads it as its type.
    pub output: Arc<dyn AnalysisResult>,
    pub quantities: Quantities,
    /// Why the numbers cannot be trusted, if they cannot.
    pub untrusted: Vec<String>,
}

impl Run {
    /// The result as `T`, if it is one (`run.result::<ModesResult>()`).
    pub fn result<T: 'static>(&self) -> Option<&T> {
        self.result_any().downcast_ref::<T>()
    }

    /// The result as `Any`, for renderers that try each type. (Not `self.output.as_any()`:
    /// the `Arc` is itself an `AnalysisResult`, and would answer for itself.)
    pub fn result_any(&self) -> &dyn std::any::Any {
        (*self.output).as_any()
    }
}

pub struct Outcome {
    pub runs: Vec<Run>,
    pub errors: Vec<AnalysisError>,
    pub warnings: Vec<AnalysisWarning>,
}

impl<'a> Context<'a> {
    pub fn new(
        program: &'a Program,
        model: &'a Model,
        assembled: &'a Assembled,
        dynamic: &'a Result<Dynamic, AssemblyError>,
        progress: &'a dyn crate::progress::Sink,
    ) -> Context<'a> {
        Context {
            program,
            model,
            assembled,
            dynamic,
            progress,
            warnings: RefCell::new(Vec::new()),
            rigid_warned: RefCell::new(false),
            eigen: OnceCell::new(),
            trials: None,
        }
    }

    /// The same context, with a way for studies to re-run the file.
    pub fn with_trials(mut self, trials: &'a dyn study::Trials) -> Context<'a> {
        self.trials = Some(trials);
        self
    }

    pub fn trials(&self) -> Option<&'a dyn study::Trials> {
        self.trials
    }

    /// The undamped modes of the dynamic system (see `modes::undamped`), computed once;
    /// a failure is reported against `span`, the analysis asking.
    pub fn eigen(&self, span: crate::syntax::Span) -> Result<&modes::Eigen, AnalysisError> {
        let dynamic = self.dynamic()?;
        self.eigen
            .get_or_init(|| modes::undamped(dynamic))
            .as_ref()
            .map_err(|what| AnalysisError::SingularMass {
                span,
                what: what.clone(),
            })
    }

    pub fn dynamic(&self) -> Result<&Dynamic, AnalysisError> {
        match self.dynamic {
            Ok(d) => Ok(d),
            Err(e) => Err(AnalysisError::Assembly(e.clone())),
        }
    }

    /// The names and kinds of the dynamic system's coordinates, in its order.
    pub fn kept_coordinates(
        &self,
        dynamic: &Dynamic,
    ) -> (Vec<String>, Vec<crate::model::CoordKind>) {
        dynamic
            .keep
            .iter()
            .map(|d| {
                let dof = &self.assembled.dofs[d.index()];
                (dof.name.clone(), dof.kind)
            })
            .unzip()
    }

    /// A progress bar from the caller's sink for a loop of `total` steps.
    pub fn progress(&self, label: &'static str, total: usize) -> Box<dyn crate::progress::Bar> {
        self.progress.bar(label, total)
    }

    pub fn warn(&self, w: AnalysisWarning) {
        self.warnings.borrow_mut().push(w);
    }

    pub fn warn_all(&self, ws: Vec<AnalysisWarning>) {
        self.warnings.borrow_mut().extend(ws);
    }

    /// Rigid-body and unstable modes are reported once per run of the model.
    pub(crate) fn modes_warnings(&self, def: &AnalysisDef, r: &modes::ModesResult) {
        if *self.rigid_warned.borrow() {
            return;
        }
        *self.rigid_warned.borrow_mut() = true;
        for (i, m) in r.modes.iter().enumerate() {
            if m.rigid {
                let largest = m.mass_shape.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                let mut parts: Vec<String> = r
                    .coordinates
                    .iter()
                    .zip(&m.mass_shape)
                    .filter(|(_, x)| x.abs() > 1e-9 * largest)
                    .map(|(c, x)| format!("{c} = {}", crate::units::format_sig(x / largest, 4)))
                    .collect();
                // A member mesh moves thousands of coordinates: the first and last few say
                // which motion it is (the full shape is in the report and the CSV).
                if parts.len() > 8 {
                    let more = parts.len() - 6;
                    let tail = parts.split_off(parts.len() - 2);
                    parts.truncate(4);
                    parts.push(format!("... ({more} more) ..."));
                    parts.extend(tail);
                }
                let idx = m
                    .mass_shape
                    .iter()
                    .position(|x| x.abs() >= largest * (1.0 - 1e-9))
                    .unwrap_or(0);
                let span = self
                    .assembled
                    .dofs
                    .iter()
                    .find(|d| d.name == r.coordinates[idx])
                    .map_or(def.span, |d| d.span);
                self.warn(AnalysisWarning::RigidBody {
                    span,
                    mode: format!("{} ({})", i + 1, parts.join(", ")),
                });
            }
            if let Some(g) = m.growth {
                self.warn(AnalysisWarning::Unstable {
                    span: def.span,
                    number: i + 1,
                    omega2: crate::units::format_sig(m.omega2, 4) + " rad^2/s^2",
                    growth: crate::units::format_sig(g, 4) + " 1/s",
                });
            }
        }
    }
}

/// Run every analysis in file order.
pub fn run_all(ctx: &Context) -> Outcome {
    let mut runs = Vec::new();
    let mut errors = Vec::new();
    let kinds_count = |k: AnalysisKind| ctx.program.analyses.iter().filter(|a| a.kind == k).count();
    // Harmonic response takes friction in as equivalent damping, transient as Coulomb
    // friction; the linear analyses leave it out, and say so.
    let mut ignoring: Vec<&str> = ctx
        .program
        .analyses
        .iter()
        .filter(|a| registry::find(a.kind.word()).is_some_and(|r| !r.takes_friction()))
        .map(|a| a.kind.word())
        .collect();
    // Each kind once, in file order (`modes, static, modes` names modes once).
    let mut seen = std::collections::HashSet::new();
    ignoring.retain(|k| seen.insert(*k));
    if ctx.assembled.has_friction && !ignoring.is_empty() {
        for (name, span) in &ctx.assembled.friction_names {
            ctx.warn(AnalysisWarning::FrictionIgnored {
                span: *span,
                name: name.clone(),
                analyses: ignoring.join(", "),
            });
        }
    }
    // A nonlinear model: the linear analyses run on its tangent at the static
    // equilibrium, and say so once.
    if let Some(first) = ctx.assembled.laws.first() {
        let mut linear: Vec<&str> = ctx
            .program
            .analyses
            .iter()
            .filter(|a| registry::find(a.kind.word()).is_some_and(|r| !r.takes_laws()))
            .map(|a| a.kind.word())
            .collect();
        let mut seen = std::collections::HashSet::new();
        linear.retain(|k| seen.insert(*k));
        if let (false, Some(Ok(_))) = (linear.is_empty(), &ctx.assembled.linearization) {
            let n = ctx.assembled.laws.len();
            ctx.warn(AnalysisWarning::Linearized {
                span: first.span,
                which: if n == 1 {
                    format!("`{}` is nonlinear", first.element)
                } else {
                    format!("`{}`, one of {n} nonlinear elements", first.element)
                },
                analyses: linear.join(", "),
            });
        }
    }
    for def in &ctx.program.analyses {
        let title = def.title(kinds_count(def.kind) > 1);
        let r =
            match registry::find(def.kind.word()) {
                Some(analysis) => options::check_words(def, &registry::all_keys(analysis))
                    .and_then(|()| match nonlinear::not_linearized(ctx.assembled, def) {
                        Some(e) if !analysis.takes_laws() => Err(e),
                        _ => analysis.run(ctx, def),
                    }),
                None => Err(AnalysisError::Internal {
                    span: def.kind_span,
                    message: format!("no analysis is registered as `{}`", def.kind.word()),
                }),
            };
        match r {
            Ok(Solved {
                result: output,
                quantities,
                untrusted,
            }) => {
                for u in &untrusted {
                    ctx.warn(AnalysisWarning::Untrusted {
                        span: def.span,
                        reason: u.clone(),
                    });
                }
                runs.push(Run {
                    def: def.clone(),
                    title,
                    output,
                    quantities,
                    untrusted,
                })
            }
            // One cause (an unheld node, say) fails every analysis: report it once.
            Err(e) => {
                if !errors.contains(&e) {
                    errors.push(e)
                }
            }
        }
    }
    Outcome {
        runs,
        errors,
        warnings: ctx.warnings.borrow().clone(),
    }
}
