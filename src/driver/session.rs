//! A session: one model parsed once, run as often as asked with different bindings. The
//! command line runs a session once; a design study (or a test sweeping a parameter) binds
//! values and runs it again without parsing, and reads each `table` file once.

use super::{run_parsed, DiskFiles, Item, Options, Outcome};
use crate::eval::{Binding, Files};
use crate::syntax::{self, ast::StatementKind, Parsed};
use std::borrow::Cow;
use std::path::Path;

pub struct Session {
    name: String,
    source: String,
    parsed: Parsed,
    files: DiskFiles,
}

impl Session {
    /// Parse `source` (a leading UTF-8 byte-order mark dropped; named `name` in diagnostics; `table` paths relative to `base_dir`).
    pub fn new(name: &str, source: &str, base_dir: Option<&Path>) -> Session {
        // A byte-order mark is an editor's marker, not text of the model.
        let source = source.strip_prefix('\u{FEFF}').unwrap_or(source);
        Session {
            name: name.to_string(),
            source: source.to_string(),
            parsed: syntax::parse(source),
            files: DiskFiles::new(base_dir.map(Path::to_path_buf)),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn files(&self) -> &dyn Files {
        &self.files
    }

    /// Run the pipeline with these options. The pipeline recurses on nested input (bounded
    /// by `limits`), so it runs on a thread with a stack of its own
    /// (`limits::PIPELINE_STACK`): a caller's thread, however small its stack, never
    /// overflows. `opts.limits` hold on that thread for the run only.
    pub fn run(&self, opts: &Options) -> Outcome {
        on_pipeline_stack(|| crate::limits::with(opts.limits, || self.run_here(opts, None)))
    }

    /// Run once, the session's last run (the command line's): the parse is handed to the
    /// pipeline, which frees it as soon as it is evaluated instead of holding it to the
    /// end. A large model's AST is its largest structure (about 120 MB for 200,000
    /// statements), so this keeps it out of the run's peak memory.
    pub fn run_once(mut self, opts: &Options) -> Outcome {
        let file = std::mem::replace(
            &mut self.parsed.file,
            syntax::File {
                statements: Vec::new(),
            },
        );
        // Taken by whichever call runs the pipeline (the worker, or the fallback when no
        // thread can be had).
        let slot = std::sync::Mutex::new(Some(file));
        let this = &self;
        on_pipeline_stack(|| {
            let file = slot.lock().unwrap_or_else(|e| e.into_inner()).take();
            crate::limits::with(opts.limits, || this.run_here(opts, file))
        })
    }

    /// `owned`: the model's parse when the caller gave it up (`run_once`), else the
    /// session's is borrowed.
    fn run_here(&self, opts: &Options, owned: Option<syntax::File>) -> Outcome {
        // Text given beside the model (`vib matrices`' analysis, `--set` expressions) is
        // parsed on its own, with spans placed after the model's text, and shown there by
        // diagnostics; the model itself is not parsed again.
        let mut text = self.source.clone();
        let mut items: Vec<Item> = self.parsed.errors.iter().cloned().map(Item::new).collect();
        let mut extra = None;
        let mut extra_from = None;
        if let Some(statements) = &opts.extra_analysis {
            if !text.ends_with('\n') {
                text.push('\n');
            }
            extra_from = Some(text.len());
            let parsed = syntax::parse_at(statements, text.len());
            text.push_str(statements);
            text.push('\n');
            items.extend(parsed.errors.into_iter().map(Item::new));
            extra = Some(parsed.file);
        }
        let mut set_lines = Vec::new();
        let mut sets = Vec::new();
        if !opts.overrides.is_empty() {
            if !text.ends_with('\n') {
                text.push('\n');
            }
            text.push_str("# --set\n");
            for (k, v) in &opts.overrides {
                let line = format!("let {k} = {v}");
                sets.push(super::SetText {
                    at: text.len(),
                    name: k.clone(),
                    value: v.clone(),
                });
                let parsed = syntax::parse_at(&line, text.len());
                text.push_str(&line);
                text.push('\n');
                items.extend(parsed.errors.into_iter().map(Item::new));
                set_lines.push(parsed.file);
            }
        }
        let mut bindings: Vec<Binding> = set_lines
            .iter()
            .flat_map(|f| &f.statements)
            .filter_map(|st| match &st.kind {
                StatementKind::Let { name, value } => Some(Binding::Expr { name, value }),
                _ => None,
            })
            .collect();
        bindings.extend(opts.values.iter().map(|(name, value)| Binding::Value {
            name: name.clone(),
            value: value.clone(),
        }));
        // The model's statements with the extra ones after them: only `vib matrices` pays
        // for the copy (none when the parse was handed over).
        let file = match (extra, owned) {
            (Some(mut e), owned) => {
                let mut statements = match owned {
                    Some(f) => f.statements,
                    None => self.parsed.file.statements.clone(),
                };
                statements.append(&mut e.statements);
                Cow::Owned(syntax::File { statements })
            }
            (None, Some(f)) => Cow::Owned(f),
            (None, None) => Cow::Borrowed(&self.parsed.file),
        };
        let mut out = run_parsed(self, text, file, &bindings, extra_from, items, opts);
        out.sets = sets;
        out
    }
}

/// Run `f` on a thread with the pipeline's own stack. The pipeline recurses on nested
/// input (bounded by `limits`), so a caller's thread, however small its stack, never
/// overflows.
fn on_pipeline_stack(f: impl Fn() -> Outcome + Sync) -> Outcome {
    std::thread::scope(|scope| {
        let worker = std::thread::Builder::new()
            .name("vib pipeline".into())
            .stack_size(crate::limits::PIPELINE_STACK)
            .spawn_scoped(scope, &f);
        match worker {
            Ok(handle) => match handle.join() {
                Ok(out) => out,
                // A panic is a bug, not the user's: re-raise it where it can be seen.
                Err(panic) => std::panic::resume_unwind(panic),
            },
            // No thread to be had: run here, on the caller's stack.
            Err(_) => f(),
        }
    })
}
