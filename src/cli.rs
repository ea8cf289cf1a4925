//! The command line: `vib run | check | test | matrices | graph`.

use crate::driver::{self, Options, Outcome, Stop};
use crate::report::{self, diagnostics::Style};
use clap::{Parser, Subcommand, ValueEnum};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// Exit codes: 0 ok, 1 model errors (or a failed expect under `vib test`), 2 usage or I/O,
/// 3 ran but a result cannot be trusted.
pub mod exit {
    pub const OK: i32 = 0;
    pub const MODEL: i32 = 1;
    pub const USAGE: i32 = 2;
    pub const UNTRUSTED: i32 = 3;
    /// A bug in vib (`vib::internal`), never the model's fault: EX_SOFTWARE of sysexits.
    pub const INTERNAL: i32 = 70;
}

#[derive(Parser, Debug)]
#[command(
    name = "vib",
    version,
    about = "Run .vib vibration models: modes, matrices, static and harmonic response, with units"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Format {
    Text,
    Json,
}

#[derive(clap::Args, Debug, Clone)]
pub struct Common {
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Override a `let` (or `g`) for a what-if run: NAME=EXPR, with units.
    #[arg(long = "set", value_name = "NAME=EXPR")]
    pub set: Vec<String>,
    /// Treat warnings as errors (exit 1).
    #[arg(long)]
    pub deny_warnings: bool,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run every analysis of a model and print the report.
    Run {
        file: PathBuf,
        #[command(flatten)]
        common: Common,
        /// Write every table as CSV and every curve as SVG into this directory.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Parse, evaluate, build the equation graph and report problems, without solving.
    Check {
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Run models and evaluate every `expect`; exit 1 if one does not hold.
    Test {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        common: Common,
    },
    /// Print the assembled M, C, K (and T) of a model.
    Matrices {
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
    /// Print the equation graph as Graphviz DOT.
    Graph {
        file: PathBuf,
        #[command(flatten)]
        common: Common,
    },
}

/// `--set NAME=EXPR` as given: a name set twice, or a value with a line break in it (whose
/// rest the one-line `let` would not see), is a usage error, never silently merged.
fn parse_sets(sets: &[String]) -> Result<Vec<(String, String)>, String> {
    let mut out: Vec<(String, String)> = Vec::new();
    for s in sets {
        let (k, v) = match s.split_once('=') {
            Some((k, v)) if !k.trim().is_empty() && !v.trim().is_empty() => (k.trim(), v.trim()),
            _ => return Err(format!("--set takes NAME=EXPR, got `{s}`")),
        };
        if s.contains(['\n', '\r']) {
            return Err(format!(
                "--set `{k}`: the value has a line break in it; give one expression on one line"
            ));
        }
        if out.iter().any(|(n, _)| n == k) {
            return Err(format!("--set `{k}` is given twice; give each name once"));
        }
        out.push((k.to_string(), v.to_string()));
    }
    Ok(out)
}

fn style() -> Style {
    let color = std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none();
    let width = if color { 120 } else { 100 };
    Style { color, width }
}

fn load(
    file: &std::path::Path,
    common: &Common,
    check_only: bool,
    extra: Option<String>,
) -> Result<Outcome, i32> {
    let overrides = parse_sets(&common.set).map_err(|e| {
        eprintln!("error: {e}");
        exit::USAGE
    })?;
    let opts = Options {
        overrides,
        check_only,
        extra_analysis: extra,
        progress: Some(std::sync::Arc::new(crate::progress::Terminal)),
        ..Options::default()
    };
    driver::run_file(file, &opts).map_err(|e| {
        eprintln!("error: cannot read `{}`: {e}", file.display());
        exit::USAGE
    })
}

fn finish(out: &Outcome, common: &Common, body: Option<String>, test_mode: bool) -> i32 {
    let diags = report::diagnostics::render_all(out, &style());
    let mut stdout = std::io::stdout().lock();
    match common.format {
        Format::Json => {
            // Streamed: the report of a large model is hundreds of megabytes.
            let mut w = std::io::BufWriter::new(&mut stdout);
            let _ = report::json::write(out, &mut w).and_then(|()| writeln!(w));
            let _ = w.flush();
            if !diags.is_empty() {
                eprint!("{diags}");
            }
        }
        Format::Text => {
            if let Some(b) = body {
                let _ = write!(stdout, "{b}");
            }
            if !diags.is_empty() {
                eprint!("{diags}");
            }
        }
    }
    code(out, common.deny_warnings, test_mode)
}

pub fn code(out: &Outcome, deny_warnings: bool, test_mode: bool) -> i32 {
    if out.internal() {
        return exit::INTERNAL;
    }
    if out.errors() > 0 || out.stop == Stop::Failed {
        return exit::MODEL;
    }
    if deny_warnings && out.warnings() > 0 {
        return exit::MODEL;
    }
    if test_mode && out.failed_expects() > 0 {
        return exit::MODEL;
    }
    // Under `vib test` the file's own assertions decide: a result marked untrusted whose
    // expects all hold (a textbook's coarse classroom scheme reproduced on purpose) passes;
    // the untrusted note is still printed.
    if test_mode && out.expects() > 0 {
        return exit::OK;
    }
    if out.untrusted() {
        return exit::UNTRUSTED;
    }
    exit::OK
}

pub fn main_with(cli: Cli) -> i32 {
    match cli.command {
        Command::Run {
            file,
            common,
            out: dir,
        } => match load(&file, &common, false, None) {
            Ok(out) => {
                let mut body = report::text::render(&out);
                if let Some(dir) = &dir {
                    match report::files::write(&out, dir) {
                        Ok(paths) => {
                            body.push_str(&format!(
                                "\nwrote {} file{} to {}\n",
                                paths.len(),
                                if paths.len() == 1 { "" } else { "s" },
                                dir.display()
                            ));
                        }
                        Err(e) => {
                            eprintln!("error: cannot write to `{}`: {e}", dir.display());
                            return exit::USAGE;
                        }
                    }
                }
                let code = finish(&out, &common, Some(body), false);
                // The process ends here: freeing a large model's outcome piece by piece
                // (tens of millions of small allocations at 100,000 coordinates) is time the
                // user waits for and the operating system does at exit anyway.
                std::mem::forget(out);
                code
            }
            Err(c) => c,
        },
        Command::Check { file, common } => match load(&file, &common, true, None) {
            Ok(out) => {
                let body = if out.stop == Stop::Checked {
                    let a = out.assembled.as_ref();
                    let n = a.map_or(0, |a| a.dofs.len());
                    let analyses = out.program.as_ref().map_or(0, |p| p.analyses.len());
                    Some(format!(
                        "{}: ok, {n} coordinate{}, {analyses} analys{}, {} warning{}\n",
                        out.name,
                        if n == 1 { "" } else { "s" },
                        if analyses == 1 { "is" } else { "es" },
                        out.warnings(),
                        if out.warnings() == 1 { "" } else { "s" }
                    ))
                } else {
                    None
                };
                finish(&out, &common, body, false)
            }
            Err(c) => c,
        },
        Command::Test { files, common } => {
            let mut worst = exit::OK;
            let (mut passed, mut failed) = (0usize, 0usize);
            for f in &files {
                match load(f, &common, false, None) {
                    Ok(out) => {
                        let c = code(&out, common.deny_warnings, true);
                        let mut diags = report::diagnostics::render_all(&out, &style());
                        diags.push_str(&report::diagnostics::render_items(
                            &out,
                            &out.expect_failures,
                            &style(),
                        ));
                        let n_fail = out.failed_expects();
                        let n_ok = out.expects.len() - n_fail;
                        let ok = c == exit::OK;
                        if ok {
                            passed += 1;
                        } else {
                            failed += 1;
                        }
                        if common.format == Format::Json {
                            let mut w = std::io::BufWriter::new(std::io::stdout().lock());
                            let _ = report::json::write(&out, &mut w).and_then(|()| writeln!(w));
                            let _ = w.flush();
                        } else {
                            // Say why a file failed, or that it had nothing to check: a
                            // count of 0 of 0 says neither.
                            let status = if ok { "ok  " } else { "FAIL" };
                            let errors = out.errors();
                            if errors > 0 || (out.stop == Stop::Failed && out.expects.is_empty()) {
                                let first = out
                                    .items
                                    .iter()
                                    .find(|i| !i.warning)
                                    .map_or(String::new(), |i| format!(": {}", i.report));
                                println!(
                                    "{status} {}: {errors} error{} before any expect could be checked{first}",
                                    out.name,
                                    if errors == 1 { "" } else { "s" },
                                );
                            } else if out.expects.is_empty() {
                                println!("{status} {}: no expects", out.name);
                            } else {
                                println!(
                                    "{status} {}: {n_ok} of {} expects hold",
                                    out.name,
                                    out.expects.len()
                                );
                            }
                            for e in out.expects.iter().filter(|e| !e.passed) {
                                if e.text.is_some() {
                                    println!(
                                        "       {} = {}, expected {}",
                                        e.path,
                                        e.actual_shown(),
                                        e.expected_shown()
                                    );
                                    continue;
                                }
                                println!(
                                    "       {} = {} {}, expected {} within {}",
                                    e.path,
                                    crate::units::format_sig(e.actual, 6),
                                    e.unit,
                                    crate::units::format_sig(e.expected, 6),
                                    e.tolerance
                                );
                            }
                        }
                        if !ok && !diags.is_empty() {
                            eprint!("{diags}");
                        }
                        worst = worst.max(c);
                    }
                    Err(c) => {
                        failed += 1;
                        worst = worst.max(c);
                        if common.format == Format::Text {
                            println!("FAIL {}: cannot be read", f.display());
                        }
                    }
                }
            }
            if common.format == Format::Text {
                println!("vib test: {passed} passed, {failed} failed");
            }
            worst
        }
        Command::Matrices { file, common } => match load(
            &file,
            &common,
            false,
            Some("analysis matrices \"vib matrices\"".into()),
        ) {
            Ok(out) => {
                let mut body = String::new();
                let text = report::text::render(&out);
                // Keep the header and the matrices section only.
                if let Some(pos) = text.find("== matrices \"vib matrices\" ==") {
                    body.push_str(
                        text.lines()
                            .take_while(|l| !l.starts_with("==") && !l.is_empty())
                            .map(|l| format!("{l}\n"))
                            .collect::<String>()
                            .as_str(),
                    );
                    let rest = &text[pos..];
                    let end = rest[3..].find("\n==").map_or(rest.len(), |e| e + 3);
                    body.push('\n');
                    body.push_str(&rest[..end]);
                    if !body.ends_with('\n') {
                        body.push('\n');
                    }
                } else {
                    body = text;
                }
                finish(&out, &common, Some(body), false)
            }
            Err(c) => c,
        },
        Command::Graph { file, common } => match load(&file, &common, true, None) {
            Ok(out) => {
                let body = out.model.as_ref().map(|m| {
                    report::dot::render(m, out.program.as_ref().and_then(|p| p.title.as_deref()))
                });
                finish(&out, &common, body, false)
            }
            Err(c) => c,
        },
    }
}
