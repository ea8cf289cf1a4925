//! The code map's invariants that a grep can check (ARCHITECTURE.md): data flows one way
//! through the stages, so a module names only the stages before it, and the numerics layer
//! names none of the crate at all.

use std::path::{Path, PathBuf};

/// The pipeline in order; a module may use its own stage and any earlier one. The first
/// five are leaves that every stage may use.
const ORDER: &[&str] = &[
    "limits", "suggest", "progress", "units", "numerics", "syntax", "eval", "model", "assembly",
    "analysis", "driver", "report", "cli",
];

/// Modules that use no other part of the crate.
const SELF_CONTAINED: &[&str] = &["limits", "numerics", "suggest", "progress"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The stage a file belongs to: its folder under src/, or its file stem for src/X.rs.
fn stage_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel.components().next()?.as_os_str().to_str()?;
    Some(first.trim_end_matches(".rs").to_string())
}

/// Every `crate::NAME` the file mentions, with its line number.
fn crate_refs(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let tail = &rest[i + "crate::".len()..];
            let name: String = tail
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            out.push((n + 1, name));
            rest = tail;
        }
    }
    out
}

#[test]
fn stages_use_only_earlier_stages_and_numerics_uses_none() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "found {} files under src/", files.len());
    let rank = |s: &str| ORDER.iter().position(|x| *x == s);
    let mut bad = Vec::new();
    for f in &files {
        let Some(stage) = stage_of(&src, f) else {
            continue;
        };
        let Some(own) = rank(&stage) else {
            // lib.rs and main.rs wire the stages together.
            continue;
        };
        let text = std::fs::read_to_string(f).unwrap_or_default();
        for (line, name) in crate_refs(&text) {
            let used = rank(&name);
            let ok = if SELF_CONTAINED.contains(&stage.as_str()) {
                name == stage
            } else {
                used.is_some_and(|u| u <= own)
            };
            if !ok {
                bad.push(format!(
                    "{}:{line}: `{stage}` uses `crate::{name}`",
                    f.display()
                ));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "a stage reaches forward (or a self-contained module reaches out):\n{}",
        bad.join("\n")
    );
}

/// The stages before the driver touch no file system and no terminal: files come through
/// `eval::Files` and progress through the caller's `progress::Sink`, so a session (and a
/// design study running one hundreds of times) decides both.
#[test]
fn only_the_driver_and_later_read_files_or_make_progress_bars() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let early = [
        "syntax", "eval", "model", "assembly", "analysis", "numerics",
    ];
    let mut bad = Vec::new();
    for f in &files {
        let Some(stage) = stage_of(&src, f) else {
            continue;
        };
        if !early.contains(&stage.as_str()) {
            continue;
        }
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        // Unit tests may write scratch files; the code they test may not.
        let code = text.split("#[cfg(test)]").next().unwrap_or("");
        for (i, line) in code.lines().enumerate() {
            for needle in ["std::fs::", "Progress::new(", "progress::Terminal"] {
                if line.contains(needle) {
                    bad.push(format!("{}:{}: {needle}", f.display(), i + 1));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "a stage reads files or makes its own progress bar:\n{}",
        bad.join("\n")
    );
}
