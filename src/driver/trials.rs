//! The session's side of a study: the file run again from its parse with values bound to
//! its `let`s, as often as a design or sweep asks (`analysis::study::Trials`).

use super::Session;
use crate::analysis::study::{Trial, Trials};
use crate::analysis::{self, Context};
use crate::assembly;
use crate::eval::{self, AnalysisDef, Binding, EvalOptions, Program, Value};
use crate::model;
use crate::model::member::Mesh;
use crate::syntax::{self, Span};
use miette::Diagnostic;

pub(super) struct SessionTrials<'a> {
    pub session: &'a Session,
    pub file: &'a syntax::File,
    /// The run's own bindings (`--set`), under the trial's values.
    pub bindings: &'a [Binding<'a>],
}

fn codes<D: Diagnostic>(errors: impl IntoIterator<Item = D>) -> Vec<String> {
    errors
        .into_iter()
        .map(|e| e.code().map(|c| c.to_string()).unwrap_or_default())
        .collect()
}

impl Trials for SessionTrials<'_> {
    fn run(&self, values: &[(String, Value)], keep: &[Span]) -> Trial {
        let mut bindings: Vec<Binding> = self.bindings.to_vec();
        bindings.extend(values.iter().map(|(name, value)| Binding::Value {
            name: name.clone(),
            value: value.clone(),
        }));
        let ev = eval::evaluate(
            self.file,
            &EvalOptions {
                files: self.session.files(),
                bindings: &bindings,
                analyses: analysis::registry::schemas(),
            },
        );
        if !ev.errors.is_empty() {
            return Trial {
                program: None,
                runs: Vec::new(),
                errors: codes(ev.errors),
            };
        }
        let program = ev.program;
        // The trial runs only the kept analyses (never a study: `study::selected` keeps
        // none), and checks no expect.
        let mut run = program.clone();
        run.analyses.retain(|a| keep.contains(&a.span));
        run.expects.clear();
        let built = model::build(&run);
        finish(Some(program), run, built, None)
    }

    fn meshed(
        &self,
        program: &Program,
        mesh: Mesh,
        analyses: &dyn Fn(usize) -> Vec<AnalysisDef>,
    ) -> Trial {
        let mut run = program.clone();
        run.expects.clear();
        // Built with none of the file's analyses: their ports would cut the mesh.
        run.analyses.clear();
        let built = model::build_meshed(&run, mesh);
        // The caller holds the program: no copy of it comes back.
        finish(None, run, built, Some(analyses))
    }
}

/// Assemble and run a trial's model (the analyses `analyses` gives for its coordinate
/// count, when given); `program` is what the trial hands back.
fn finish(
    program: Option<Program>,
    mut run: Program,
    built: model::Built,
    analyses: Option<&dyn Fn(usize) -> Vec<AnalysisDef>>,
) -> Trial {
    if !built.errors.is_empty() {
        return Trial {
            program,
            runs: Vec::new(),
            errors: codes(built.errors),
        };
    }
    let assembled = assembly::assemble(
        &built.model,
        run.modal_damping.as_ref(),
        run.rayleigh.as_ref(),
    );
    if let Some(f) = analyses {
        run.analyses = f(assembled.dofs.len());
    }
    let dynamic = if analysis::registry::needs_dense(&assembled, &run.analyses) {
        assembly::dynamic(&assembled)
    } else {
        Err(assembly::AssemblyError::TooLarge { n: 0, limit: 0 })
    };
    let silent = crate::progress::Silent;
    let ctx = Context::new(&run, &built.model, &assembled, &dynamic, &silent);
    let result = analysis::run_all(&ctx);
    Trial {
        program,
        runs: result.runs,
        errors: codes(result.errors),
    }
}
