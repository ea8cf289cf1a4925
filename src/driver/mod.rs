//! The pipeline run end to end on one file: syntax -> eval -> model -> assembly -> analyses
//! -> expects. Each stage's diagnostics are collected; a stage with errors stops the run
//! before the next (so one cause is not reported as a cascade).

use crate::analysis::{self, expect::ExpectOutcome, Context, Run};
use crate::assembly::{self, Assembled};
use crate::eval::{self, EvalOptions, Program};
use crate::model::{self, Model};
use crate::syntax;
use miette::Diagnostic;
use std::path::Path;
use std::sync::Arc;

mod files;
mod session;

pub use files::DiskFiles;
pub use session::Session;

/// The code of every internal error, whatever the stage.
pub const INTERNAL_CODE: &str = "vib::internal";

/// One diagnostic from any stage, with what reports need to know of it.
pub struct Item {
    pub report: miette::Report,
    pub warning: bool,
    pub code: String,
}

impl Item {
    fn new<D: Diagnostic + Send + Sync + 'static>(d: D) -> Item {
        let warning = matches!(d.severity(), Some(miette::Severity::Warning));
        let code = d.code().map(|c| c.to_string()).unwrap_or_default();
        Item {
            report: miette::Report::new(d),
            warning,
            code,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Stop {
    /// Everything ran.
    Done,
    /// Stopped after checking (no solving asked).
    Checked,
    /// A stage reported errors.
    Failed,
}

pub struct Outcome {
    pub source: String,
    pub name: String,
    pub items: Vec<Item>,
    pub program: Option<Program>,
    pub model: Option<Model>,
    pub assembled: Option<Assembled>,
    pub runs: Vec<Run>,
    pub expects: Vec<ExpectOutcome>,
    /// A diagnostic for each failed expect, pointing at its line (shown by `vib test`).
    pub expect_failures: Vec<Item>,
    pub stop: Stop,
}

impl Outcome {
    pub fn errors(&self) -> usize {
        self.items.iter().filter(|i| !i.warning).count()
    }
    pub fn warnings(&self) -> usize {
        self.items.iter().filter(|i| i.warning).count()
    }
    /// Whether vib broke one of its own promises (`vib::internal`): a bug, not the model's.
    pub fn internal(&self) -> bool {
        self.items.iter().any(|i| i.code == INTERNAL_CODE)
    }
    pub fn untrusted(&self) -> bool {
        self.runs.iter().any(|r| !r.untrusted.is_empty())
    }
    pub fn failed_expects(&self) -> usize {
        self.expects.iter().filter(|e| !e.passed).count()
    }
    pub fn expects(&self) -> usize {
        self.expects.len()
    }
}

#[derive(Clone, Default)]
pub struct Options {
    /// `--set NAME=EXPR` overrides, as the user wrote them.
    pub overrides: Vec<(String, String)>,
    /// Values bound to the file's `let`s without any text (a design study's trials).
    pub values: Vec<(String, crate::eval::Value)>,
    /// Parse, evaluate, build and assemble; do not solve.
    pub check_only: bool,
    /// Analyses to run in place of the file's (for `vib matrices`).
    pub extra_analysis: Option<String>,
    /// Where long analyses report progress; none shown when `None`.
    pub progress: Option<Arc<dyn crate::progress::Sink>>,
}

pub fn run_file(path: &Path, opts: &Options) -> std::io::Result<Outcome> {
    let source = std::fs::read_to_string(path)?;
    Ok(run_source(
        &path.display().to_string(),
        &source,
        path.parent(),
        opts,
    ))
}

/// Run a model's text through the whole pipeline once (a `Session` used once).
pub fn run_source(name: &str, source: &str, base_dir: Option<&Path>, opts: &Options) -> Outcome {
    Session::new(name, source, base_dir).run(opts)
}

/// The pipeline after parsing: `file` is the session's parse of the model, `text` what
/// diagnostics are shown against (the model's text, then any `--set` and extra-analysis
/// text), `extra` the statements parsed from that extra text.
pub(crate) fn run_parsed(
    session: &Session,
    text: String,
    file: &syntax::File,
    bindings: &[eval::Binding],
    extra_from: Option<usize>,
    mut items: Vec<Item>,
    opts: &Options,
) -> Outcome {
    let mut out = Outcome {
        source: text,
        name: session.name().to_string(),
        items: Vec::new(),
        program: None,
        model: None,
        assembled: None,
        runs: Vec::new(),
        expects: Vec::new(),
        expect_failures: Vec::new(),
        stop: Stop::Failed,
    };
    let syntax_failed = !items.is_empty();
    out.items.append(&mut items);
    if syntax_failed {
        return out;
    }
    let ev = eval::evaluate(
        file,
        &EvalOptions {
            files: session.files(),
            bindings,
            analyses: analysis::registry::schemas(),
        },
    );
    let eval_failed = !ev.errors.is_empty();
    out.items.extend(ev.errors.into_iter().map(Item::new));
    out.items.extend(ev.warnings.into_iter().map(Item::new));
    if eval_failed {
        out.program = Some(ev.program);
        return out;
    }
    let mut program = ev.program;
    // `vib matrices`: the appended analysis runs in place of the file's, whose expects
    // (about those analyses) are not checked.
    if let Some(from) = extra_from {
        program.analyses.retain(|a| a.span.start >= from);
        program.expects.clear();
    }
    let built = model::build(&program);
    let model_failed = !built.errors.is_empty();
    out.items.extend(built.errors.into_iter().map(Item::new));
    out.items.extend(built.warnings.into_iter().map(Item::new));
    if model_failed {
        out.program = Some(program);
        return out;
    }
    let assembled = assembly::assemble(
        &built.model,
        program.modal_damping.as_ref(),
        program.rayleigh.as_ref(),
    );
    if opts.check_only {
        out.program = Some(program);
        out.model = Some(built.model);
        out.assembled = Some(assembled);
        out.stop = Stop::Checked;
        return out;
    }
    // The sparse modes route reads the triplets only: no dense system for it.
    let needs_dynamic = analysis::registry::needs_dense(&assembled, &program.analyses);
    let dynamic = if needs_dynamic {
        assembly::dynamic(&assembled)
    } else {
        Err(assembly::AssemblyError::TooLarge { n: 0, limit: 0 })
    };
    let silent = crate::progress::Silent;
    let sink: &dyn crate::progress::Sink = match &opts.progress {
        Some(s) => s.as_ref(),
        None => &silent,
    };
    let ctx = Context::new(&program, &built.model, &assembled, &dynamic, sink);
    let result = analysis::run_all(&ctx);
    let analysis_failed = !result.errors.is_empty();
    out.items.extend(result.errors.into_iter().map(Item::new));
    out.items.extend(result.warnings.into_iter().map(Item::new));
    let (expects, errs) = analysis::expect::check(&program, &result.runs);
    let expect_errors = !errs.is_empty();
    out.items.extend(errs.into_iter().map(Item::new));
    out.expect_failures = expects
        .iter()
        .filter(|e| !e.passed)
        .map(|e| {
            let q = |v: f64| crate::units::format_quantity(crate::units::Quantity::new(v, e.dim));
            Item::new(crate::analysis::AnalysisError::ExpectFailed {
                span: e.span,
                path: e.path.clone(),
                actual: q(e.actual),
                expected: q(e.expected),
                tolerance: e.tolerance.clone(),
            })
        })
        .collect();
    out.runs = result.runs;
    out.expects = expects;
    out.program = Some(program);
    out.model = Some(built.model);
    out.assembled = Some(assembled);
    out.stop = if analysis_failed || expect_errors {
        Stop::Failed
    } else {
        Stop::Done
    };
    out
}
