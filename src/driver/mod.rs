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
mod trials;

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
    /// Where each `--set NAME=EXPR` sits in `source` (as `let NAME = EXPR`), so a diagnostic
    /// about it is shown against the command line, not as an invented line of the file.
    pub sets: Vec<SetText>,
}

/// One `--set NAME=EXPR`: `source[at..]` holds it as `let NAME = EXPR`.
#[derive(Clone, Debug)]
pub struct SetText {
    pub at: usize,
    pub name: String,
    pub value: String,
}

impl SetText {
    /// The text as the user wrote it on the command line.
    pub fn shown(&self) -> String {
        format!("{}={}", self.name, self.value)
    }
    /// Where the `let` line ends in the source.
    pub fn end(&self) -> usize {
        self.at + "let ".len() + self.name.len() + " = ".len() + self.value.len()
    }
    /// A source offset inside this line, mapped into `shown()`.
    pub fn map(&self, o: usize) -> usize {
        let name_at = self.at + "let ".len();
        let value_at = name_at + self.name.len() + " = ".len();
        if o <= name_at {
            0
        } else if o <= name_at + self.name.len() {
            o - name_at
        } else if o < value_at {
            self.name.len()
        } else {
            (self.name.len() + 1 + (o - value_at)).min(self.name.len() + 1 + self.value.len())
        }
    }
}

impl Outcome {
    /// A run that stopped before parsing, with these diagnostics.
    pub fn failed(name: String, source: String, items: Vec<Item>) -> Outcome {
        Outcome {
            source,
            name,
            items,
            program: None,
            model: None,
            assembled: None,
            runs: Vec::new(),
            expects: Vec::new(),
            expect_failures: Vec::new(),
            stop: Stop::Failed,
            sets: Vec::new(),
        }
    }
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
    /// The work limits of this run (`limits::Limits`): production by default; the fuzzer
    /// asks for `Limits::small()`. A limit can be lowered here, never raised.
    pub limits: crate::limits::Limits,
}

pub fn run_file(path: &Path, opts: &Options) -> std::io::Result<Outcome> {
    let bytes = std::fs::read(path)?;
    let name = path.display().to_string();
    match String::from_utf8(bytes) {
        Ok(source) => Ok(run_source(&name, &source, path.parent(), opts)),
        // Not text: the first bad byte is located as a diagnostic (line and column), not an
        // I/O error with no place; nothing of the file is run.
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let byte = e.as_bytes().get(at).copied().unwrap_or(0);
            let source = String::from_utf8_lossy(e.as_bytes()).into_owned();
            // The lossy text equals the file up to `at`, so the span is exact there.
            let end = source[at..]
                .chars()
                .next()
                .map_or(at, |c| at + c.len_utf8());
            let err = syntax::SyntaxError::NotUtf8 {
                span: syntax::Span::new(at, end),
                byte,
            };
            Ok(Outcome::failed(name, source, vec![Item::new(err)]))
        }
    }
}

/// Run a model's text through the whole pipeline once (a `Session` used once).
pub fn run_source(name: &str, source: &str, base_dir: Option<&Path>, opts: &Options) -> Outcome {
    Session::new(name, source, base_dir).run_once(opts)
}

/// The pipeline after parsing: `file` is the session's parse of the model, `text` what
/// diagnostics are shown against (the model's text, then any `--set` and extra-analysis
/// text), `extra` the statements parsed from that extra text.
pub(crate) fn run_parsed(
    session: &Session,
    text: String,
    file: std::borrow::Cow<'_, syntax::File>,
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
        sets: Vec::new(),
    };
    let syntax_failed = !items.is_empty();
    out.items.append(&mut items);
    if syntax_failed {
        return out;
    }
    let ev = eval::evaluate(
        &file,
        &EvalOptions {
            files: session.files(),
            bindings,
            analyses: analysis::registry::schemas(),
        },
    );
    // The program owns what later stages need: a parse handed over (`Session::run_once`)
    // is freed here, not held to the end of the run, unless a study will re-run it (or a
    // convergence, whose meshes the same session builds).
    let has_study = ev
        .program
        .analyses
        .iter()
        .any(analysis::registry::uses_session);
    let file = if has_study {
        Some(file)
    } else {
        drop(file);
        None
    };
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
    let mut assembled = assembly::assemble(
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
    // A nonlinear model: its tangent at the static equilibrium, for the linear analyses.
    analysis::nonlinear::linearize(&mut assembled);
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
    let trials = file.as_deref().map(|file| trials::SessionTrials {
        session,
        file,
        bindings,
    });
    let mut ctx = Context::new(&program, &built.model, &assembled, &dynamic, sink);
    if let Some(t) = &trials {
        ctx = ctx.with_trials(t);
    }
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
            Item::new(crate::analysis::AnalysisError::ExpectFailed {
                span: e.span,
                path: e.path.clone(),
                actual: e.actual_shown(),
                expected: e.expected_shown(),
                tolerance: e.within_shown(),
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
