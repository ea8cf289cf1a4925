//! A session: one model parsed once, run as often as asked with different bindings. The
//! command line runs a session once; a design study (or a test sweeping a parameter) binds
//! values and runs it again without parsing, and reads each `table` file once.

use super::{run_parsed, DiskFiles, Item, Options, Outcome};
use crate::eval::{Binding, Files};
use crate::syntax::{self, ast::StatementKind, Parsed};
use std::path::Path;

pub struct Session {
    name: String,
    source: String,
    parsed: Parsed,
    files: DiskFiles,
}

impl Session {
    /// Parse `source` (named `name` in diagnostics; `table` paths relative to `base_dir`).
    pub fn new(name: &str, source: &str, base_dir: Option<&Path>) -> Session {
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
    /// overflows.
    pub fn run(&self, opts: &Options) -> Outcome {
        std::thread::scope(|scope| {
            let worker = std::thread::Builder::new()
                .name("vib pipeline".into())
                .stack_size(crate::limits::PIPELINE_STACK)
                .spawn_scoped(scope, || self.run_here(opts));
            match worker {
                Ok(handle) => match handle.join() {
                    Ok(out) => out,
                    // A panic is a bug, not the user's: re-raise it where it can be seen.
                    Err(panic) => std::panic::resume_unwind(panic),
                },
                // No thread to be had: run here, on the caller's stack.
                Err(_) => self.run_here(opts),
            }
        })
    }

    fn run_here(&self, opts: &Options) -> Outcome {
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
        if !opts.overrides.is_empty() {
            if !text.ends_with('\n') {
                text.push('\n');
            }
            text.push_str("# --set\n");
            for (k, v) in &opts.overrides {
                let line = format!("let {k} = {v}");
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
        // for the copy.
        let joined;
        let file = match extra {
            Some(mut e) => {
                let mut statements = self.parsed.file.statements.clone();
                statements.append(&mut e.statements);
                joined = syntax::File { statements };
                &joined
            }
            None => &self.parsed.file,
        };
        run_parsed(self, text, file, &bindings, extra_from, items, opts)
    }
}
