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

/// One diagnostic from any stage, with what reports need to know of it.
/// The code of every internal error, whatever the stage.
pub const INTERNAL_CODE: &str = "vib::internal";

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

#[derive(Default, Clone)]
pub struct Options {
    /// `--set NAME=EXPR` overrides.
    pub overrides: Vec<(String, String)>,
    /// Parse, evaluate, build and assemble; do not solve.
    pub check_only: bool,
    /// Analyses to run in place of the file's (for `vib matrices`).
    pub extra_analysis: Option<String>,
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

/// Run a model's text through the whole pipeline. The pipeline recurses on nested input
/// (bounded by `limits`), so it runs on a thread with a stack of its own
/// (`limits::PIPELINE_STACK`): a caller's thread, however small its stack, never overflows.
pub fn run_source(name: &str, source: &str, base_dir: Option<&Path>, opts: &Options) -> Outcome {
    std::thread::scope(|scope| {
        let worker = std::thread::Builder::new()
            .name("vib pipeline".into())
            .stack_size(crate::limits::PIPELINE_STACK)
            .spawn_scoped(scope, || run_source_here(name, source, base_dir, opts));
        match worker {
            Ok(handle) => match handle.join() {
                Ok(out) => out,
                // A panic is a bug, not the user's: re-raise it where it can be seen.
                Err(panic) => std::panic::resume_unwind(panic),
            },
            // No thread to be had: run here, on the caller's stack.
            Err(_) => run_source_here(name, source, base_dir, opts),
        }
    })
}

fn run_source_here(name: &str, source: &str, base_dir: Option<&Path>, opts: &Options) -> Outcome {
    // Overrides and extra statements go after the file's text, so their spans point at
    // text the diagnostics can show.
    let mut text = source.to_string();
    let mut overrides_from = None;
    let mut extra_from = None;
    if let Some(extra) = &opts.extra_analysis {
        if !text.ends_with('\n') {
            text.push('\n');
        }
        extra_from = Some(text.len());
        text.push_str(extra);
        text.push('\n');
    }
    if !opts.overrides.is_empty() {
        if !text.ends_with('\n') {
            text.push('\n');
        }
        text.push_str("# --set\n");
        overrides_from = Some(text.len());
        for (k, v) in &opts.overrides {
            text.push_str(&format!("let {k} = {v}\n"));
        }
    }
    let mut out = Outcome {
        source: text.clone(),
        name: name.to_string(),
        items: Vec::new(),
        program: None,
        model: None,
        assembled: None,
        runs: Vec::new(),
        expects: Vec::new(),
        expect_failures: Vec::new(),
        stop: Stop::Failed,
    };
    let parsed = syntax::parse(&text);
    let syntax_failed = !parsed.errors.is_empty();
    out.items.extend(parsed.errors.into_iter().map(Item::new));
    if syntax_failed {
        return out;
    }
    let ev = eval::evaluate(
        &parsed.file,
        &EvalOptions {
            base_dir: base_dir.map(|p| p.to_path_buf()),
            overrides_from,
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
    let ctx = Context::new(&program, &built.model, &assembled, &dynamic);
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
