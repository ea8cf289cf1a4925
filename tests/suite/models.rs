//! Every model under models/ through the real pipeline: its expects hold under `vib test`
//! (the numbers are asserted against textbook and closed-form values written in the files),
//! and its parsed AST and its report are snapshots, so a change in any stage shows in review.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;
use vib::syntax::ast::*;

fn model_files() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["models/examples", "models/textbook"] {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
        let mut files: Vec<PathBuf> = std::fs::read_dir(&root)
            .unwrap_or_else(|e| panic!("{}: {e}", root.display()))
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "vib"))
            .collect();
        files.sort();
        out.extend(files);
    }
    out
}

fn slug(p: &Path) -> String {
    let dir = p
        .parent()
        .and_then(|d| d.file_name())
        .map(|d| d.to_string_lossy().to_string())
        .unwrap_or_default();
    let stem = p
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_default();
    format!("{dir}__{}", stem.replace('.', "_"))
}

#[test]
fn every_model_passes_vib_test() {
    let files = model_files();
    assert!(files.len() >= 5, "no models found");
    let out = Command::new(env!("CARGO_BIN_EXE_vib"))
        .arg("test")
        .args(&files)
        .output()
        .expect("run vib");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "vib test failed:\n{stdout}\n{stderr}");
    assert!(
        stdout.contains(&format!("vib test: {} passed, 0 failed", files.len())),
        "{stdout}"
    );
}

#[test]
fn every_example_runs_with_exit_zero() {
    for f in model_files()
        .iter()
        .filter(|p| p.to_string_lossy().contains("examples"))
    {
        let out = Command::new(env!("CARGO_BIN_EXE_vib"))
            .arg("run")
            .arg(f)
            .output()
            .expect("run vib");
        assert!(
            out.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

#[test]
fn ast_snapshots() {
    for f in model_files() {
        let src = std::fs::read_to_string(&f).expect("read");
        let parsed = vib::syntax::parse(&src);
        assert!(
            parsed.errors.is_empty(),
            "{}: {:?}",
            f.display(),
            parsed.errors
        );
        let mut text = String::new();
        for s in &parsed.file.statements {
            text.push_str(&statement(s, &src));
            text.push('\n');
        }
        insta::assert_snapshot!(format!("ast__{}", slug(&f)), text);
    }
}

#[test]
fn report_snapshots() {
    for f in model_files() {
        // A relative name, so snapshots do not depend on where the checkout lives.
        let src = std::fs::read_to_string(&f).expect("read");
        let rel = f
            .strip_prefix(env!("CARGO_MANIFEST_DIR"))
            .unwrap_or(&f)
            .display()
            .to_string();
        let out = vib::driver::run_source(&rel, &src, f.parent(), &vib::driver::Options::default());
        let mut text = vib::report::text::render(&out);
        let diags =
            vib::report::diagnostics::render_all(&out, &vib::report::diagnostics::Style::plain());
        if !diags.is_empty() {
            text.push_str("\n-- diagnostics --\n");
            text.push_str(&diags);
        }
        insta::assert_snapshot!(format!("report__{}", slug(&f)), text);
    }
}

#[test]
fn json_report_has_schema_and_units() {
    let f = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/examples/chain-3dof.vib");
    let out = Command::new(env!("CARGO_BIN_EXE_vib"))
        .args(["run", "--format", "json"])
        .arg(&f)
        .output()
        .expect("run vib");
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["schema"], "vib/1");
    let w = &v["analyses"][0]["quantities"]["frequency"][0];
    assert_eq!(w["unit"], "rad/s");
    // 0.3594 rad/s (language sketch, example 1), full precision in JSON.
    let x = w["value"].as_f64().unwrap();
    assert!((x - 0.359_4).abs() < 5e-5, "{x}");
    assert_ne!(format!("{x}"), "0.3594");
}

// ------------------------------------------------------------------ a compact AST printer

fn statement(s: &Statement, src: &str) -> String {
    let at = line_of(src, s.span.start);
    let body = match &s.kind {
        StatementKind::Model { title } => format!("(model {title:?})"),
        StatementKind::Let { name, value } => format!("(let {} {})", name.text, expr(value)),
        StatementKind::Show { values } => format!(
            "(show {})",
            values.iter().map(expr).collect::<Vec<_>>().join(" ")
        ),
        StatementKind::Element(e) => {
            let mut s = format!("({} {}", e.kind.text, e.name.text);
            if let Some(v) = &e.value {
                s += &format!(" = {}", expr(v));
            }
            if let Some(c) = &e.connection {
                s += &match c {
                    Connection::Between { from, to, .. } => {
                        format!(" (between {} {})", port(from), port(to))
                    }
                    Connection::On {
                        port: p,
                        range: None,
                        ..
                    } => format!(" (on {})", port(p)),
                    Connection::On {
                        port: p,
                        range: Some(r),
                        ..
                    } => format!(
                        " (on {} (from {}) (to {}))",
                        port(p),
                        expr(&r.0),
                        expr(&r.1)
                    ),
                    Connection::At { port: p, .. } => format!(" (at {})", port(p)),
                };
            }
            s += &block(&e.block);
            s + ")"
        }
        StatementKind::Constrain { coordinate, value } => {
            format!("(constrain {} {})", port(coordinate), expr(value))
        }
        StatementKind::Damping { block: b } => format!("(damping{})", block(b)),
        StatementKind::Gravity { along } => format!(
            "(gravity {})",
            along.iter().map(port).collect::<Vec<_>>().join(" ")
        ),
        StatementKind::Initial {
            coordinate,
            block: b,
        } => {
            format!("(initial {}{})", port(coordinate), block(b))
        }
        StatementKind::Analysis {
            kind,
            label,
            block: b,
        } => format!(
            "(analysis {}{}{})",
            kind.text,
            label
                .as_ref()
                .map(|l| format!(" {l:?}"))
                .unwrap_or_default(),
            block(b)
        ),
        StatementKind::Expect {
            path,
            value,
            tolerance,
        } => format!(
            "(expect {} {}{})",
            path_text(path),
            expr(value),
            tolerance
                .as_ref()
                .map(|t| format!(" (within {})", expr(t)))
                .unwrap_or_default()
        ),
    };
    format!("{at:>3}: {body}")
}

fn line_of(src: &str, offset: usize) -> usize {
    src[..offset].matches('\n').count() + 1
}

fn block(b: &Block) -> String {
    b.pairs
        .iter()
        .map(|p| format!(" ({} {})", p.key.text, expr(&p.value)))
        .collect()
}

fn port(p: &Port) -> String {
    let base = match &p.base {
        PortBase::Ground => "ground".to_string(),
        PortBase::Named(n) => n.text.clone(),
    };
    match &p.access {
        PortAccess::Whole => base,
        PortAccess::Field { field } => format!("{base}.{}", field.text),
        PortAccess::At { position, negative } => {
            format!(
                "{base}@{}{}",
                if *negative { "-" } else { "" },
                expr(position)
            )
        }
        PortAccess::FieldAt {
            field,
            position,
            negative,
        } => format!(
            "{base}.{}@{}{}",
            field.text,
            if *negative { "-" } else { "" },
            expr(position)
        ),
        PortAccess::SubField { field, sub } => format!("{base}.{}.{}", field.text, sub.text),
    }
}

fn path_text(p: &vib::syntax::Path) -> String {
    let mut s = p.root.text.clone();
    for seg in &p.segments {
        s += &match seg {
            PathSegment::Field(f) => format!(".{}", f.text),
            PathSegment::Number(n, _) => format!(".{n}"),
            PathSegment::Label(l, _) => format!(".{l:?}"),
            PathSegment::IndexNumber(n, _) => format!("[{n}]"),
            PathSegment::IndexName(i) => format!("[{}]", i.text),
            PathSegment::IndexLabel(l, _) => format!("[{l:?}]"),
            PathSegment::IndexPort(p, _) => format!("[{}]", port(p)),
            PathSegment::IndexQuantity(v, u, _) => format!("[{v} {u}]"),
        };
    }
    s
}

fn expr(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number { text, unit, .. } => match unit {
            Some(u) => format!("{text}[{}]", u.text),
            None => text.clone(),
        },
        ExprKind::Name(n) => n.text.clone(),
        ExprKind::Time => "t".into(),
        ExprKind::Str(s) => format!("{s:?}"),
        ExprKind::Neg(a) => format!("(- {})", expr(a)),
        ExprKind::Binary { op, lhs, rhs } => {
            format!("({} {} {})", op.symbol(), expr(lhs), expr(rhs))
        }
        ExprKind::Call { function, args } => format!(
            "({}{})",
            function.text,
            args.iter()
                .map(|a| match &a.name {
                    Some(n) => format!(" {}={}", n.text, expr(&a.value)),
                    None => format!(" {}", expr(&a.value)),
                })
                .collect::<String>()
        ),
        ExprKind::Field { base, field } => format!("{}.{}", expr(base), field.text),
        ExprKind::Index { base, index } => format!("{}[{}]", expr(base), expr(index)),
        ExprKind::List(items) => {
            format!("[{}]", items.iter().map(expr).collect::<Vec<_>>().join(" "))
        }
        ExprKind::Port(p) => port(p),
        ExprKind::Condition(c) => {
            let range = match &c.range {
                None => String::new(),
                Some(r) => match &r.values {
                    vib::syntax::ForValues::Range { from, to } => {
                        format!(" for {} in {} .. {}", r.name.text, expr(from), expr(to))
                    }
                    vib::syntax::ForValues::List { items } => format!(
                        " for {} in [{}]",
                        r.name.text,
                        items.iter().map(expr).collect::<Vec<_>>().join(" ")
                    ),
                },
            };
            format!(
                "({} {} {}{range})",
                c.compare.symbol(),
                path_text(&c.path),
                expr(&c.value)
            )
        }
    }
}

/// `vib matrices` runs its own analysis in place of the file's: a file whose expect fails
/// and whose transient would take long still prints its matrices and exits 0.
#[test]
fn vib_matrices_runs_only_the_matrices() {
    let dir = std::env::temp_dir().join(format!("vib-matrices-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("m.vib");
    std::fs::write(
        &file,
        "mass m = 2 kg\nspring k = 800 N/m between ground and m\n\
         force F = harmonic(amplitude = 1 N, frequency = 3 rad/s) on m\n\
         analysis transient { until = 1000 s, step = 1e-5 s }\n\
         expect transient.peak[m] = 1 km within 1 %\n",
    )
    .expect("write model");
    let out = Command::new(env!("CARGO_BIN_EXE_vib"))
        .arg("matrices")
        .arg(&file)
        .output()
        .expect("run vib");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("== matrices \"vib matrices\" =="),
        "{stdout}"
    );
    assert!(stdout.contains("800"), "{stdout}");
    assert!(!stdout.contains("transient"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A large model's report header names its first twelve and last four coordinates and
/// counts the rest, instead of one line of thousands; a small one lists them all.
#[test]
fn a_large_models_header_is_abbreviated() {
    let chain = |n: usize| {
        let s = common::chain(n, |_| 1.0, |_| 1.0);
        let out = vib::driver::run_source("t.vib", &s, None, &vib::driver::Options::default());
        vib::report::text::render(&out)
            .lines()
            .next()
            .unwrap_or_default()
            .to_string()
    };
    let small = chain(24);
    assert!(small.starts_with("24 coordinates: m1 (translation), m2 (translation)"));
    assert!(small.ends_with("m23 (translation), m24 (translation)") && !small.contains("more"));
    let large = chain(100);
    assert_eq!(
        large,
        format!(
            "100 coordinates: {}, ... (84 more) ..., m97 (translation), m98 (translation), m99 (translation), m100 (translation)",
            (1..=12)
                .map(|i| format!("m{i} (translation)"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    );
}
