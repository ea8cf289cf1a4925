//! Stage 5: the analyses. Each takes the assembled system and returns a result value with
//! units and labels; formatting lives in `report`.

pub mod banded;
pub mod classical;
pub mod equivalent;
pub mod error;
pub mod expect;
pub mod expm;
pub mod frf;
pub mod harmonic;
pub mod influence;
pub mod linalg;
pub mod matrices;
pub mod methods;
pub mod modes;
pub mod options;
pub mod results;
pub mod sparse_modes;
pub mod sparse_routes;
pub mod spectrum;
pub mod statics;
pub mod superposition;
pub mod transient;

pub use error::{AnalysisError, AnalysisWarning};
pub use results::{Node, Quantities};

use crate::assembly::{Assembled, AssemblyError, Dynamic};
use crate::eval::{AnalysisDef, AnalysisKind, Program};
use crate::model::Model;
use std::cell::{OnceCell, RefCell};

pub struct Context<'a> {
    pub program: &'a Program,
    pub model: &'a Model,
    pub assembled: &'a Assembled,
    pub dynamic: &'a Result<Dynamic, AssemblyError>,
    warnings: RefCell<Vec<AnalysisWarning>>,
    rigid_warned: RefCell<bool>,
    /// The undamped eigen-solution, solved once per run on first use: modes, harmonic,
    /// frf, transient, flexibility and the classical methods all need the same one.
    eigen: OnceCell<Result<modes::Eigen, String>>,
}

/// One analysis's result. A run holds one per analysis statement, so the size spread of
/// the variants costs nothing worth boxing for.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Output {
    Modes(modes::ModesResult),
    Matrices(matrices::MatricesResult),
    Static(statics::StaticResult),
    Equivalent(equivalent::EquivalentResult),
    Harmonic(harmonic::HarmonicResult),
    Superposed(superposition::SuperposedResult),
    Frf(frf::FrfResult),
    Transient(transient::TransientResult),
    Flexibility(influence::FlexibilityResult),
    Spectrum(spectrum::SpectrumResult),
}

#[derive(Clone, Debug)]
pub struct Run {
    pub def: AnalysisDef,
    pub title: String,
    pub output: Output,
    pub quantities: Quantities,
    /// Why the numbers cannot be trusted, if they cannot.
    pub untrusted: Vec<String>,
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
    ) -> Context<'a> {
        Context {
            program,
            model,
            assembled,
            dynamic,
            warnings: RefCell::new(Vec::new()),
            rigid_warned: RefCell::new(false),
            eigen: OnceCell::new(),
        }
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

    pub fn warn(&self, w: AnalysisWarning) {
        self.warnings.borrow_mut().push(w);
    }

    pub fn warn_all(&self, ws: Vec<AnalysisWarning>) {
        self.warnings.borrow_mut().extend(ws);
    }

    /// Rigid-body and unstable modes are reported once per run of the model.
    fn modes_warnings(&self, def: &AnalysisDef, r: &modes::ModesResult) {
        if *self.rigid_warned.borrow() {
            return;
        }
        *self.rigid_warned.borrow_mut() = true;
        for (i, m) in r.modes.iter().enumerate() {
            if m.rigid {
                let largest = m.mass_shape.iter().fold(0.0f64, |a, x| a.max(x.abs()));
                let parts: Vec<String> = r
                    .coordinates
                    .iter()
                    .zip(&m.mass_shape)
                    .filter(|(_, x)| x.abs() > 1e-9 * largest)
                    .map(|(c, x)| format!("{c} = {}", crate::units::format_sig(x / largest, 4)))
                    .collect();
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
        .filter(|a| !matches!(a.kind, AnalysisKind::Harmonic | AnalysisKind::Transient))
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
    for def in &ctx.program.analyses {
        let title = def.title(kinds_count(def.kind) > 1);
        let r: Result<(Output, Quantities, Vec<String>), AnalysisError> = match def.kind {
            AnalysisKind::Modes => modes::run(ctx, def).map(|(r, q)| {
                let mut untrusted = r.untrusted.clone();
                if r.max_residual > modes::RESIDUAL_LIMIT {
                    untrusted.push(format!(
                        "eigen-residual {} exceeds {}",
                        crate::units::format_sig(r.max_residual, 2),
                        modes::RESIDUAL_LIMIT
                    ));
                }
                (Output::Modes(r), q, untrusted)
            }),
            AnalysisKind::Matrices => {
                matrices::run(ctx, def).map(|(r, q)| (Output::Matrices(r), q, Vec::new()))
            }
            AnalysisKind::Static => statics::run(ctx, def).map(|(r, q)| {
                let u = r.untrusted.clone();
                (Output::Static(r), q, u)
            }),
            AnalysisKind::Equivalent => {
                equivalent::run(ctx, def).map(|(r, q)| (Output::Equivalent(r), q, Vec::new()))
            }
            AnalysisKind::Harmonic => harmonic::run(ctx, def).map(|(r, q)| match r {
                harmonic::Output::Single(r) => {
                    let u = r.untrusted.clone();
                    (Output::Harmonic(r), q, u)
                }
                harmonic::Output::Superposed(r) => {
                    let u = r.untrusted.clone();
                    (Output::Superposed(r), q, u)
                }
            }),
            AnalysisKind::Frf => frf::run(ctx, def).map(|(r, q)| (Output::Frf(r), q, Vec::new())),
            AnalysisKind::Spectrum => {
                spectrum::run(ctx, def).map(|(r, q)| (Output::Spectrum(r), q, Vec::new()))
            }
            AnalysisKind::Flexibility => {
                influence::run(ctx, def).map(|(r, q)| (Output::Flexibility(r), q, Vec::new()))
            }
            AnalysisKind::Transient => transient::run(ctx, def).map(|(r, q)| {
                let u = r.untrusted.clone();
                (Output::Transient(r), q, u)
            }),
        };
        match r {
            Ok((output, quantities, untrusted)) => {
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
