//! The bad-input corpus (issue 15): every file under `tests/bad/`, and a few too large to
//! commit made here, through the real binary (`vib run FILE`). Each must end with a
//! diagnostic and an exit code, never a panic, within 10 s; a run that prints numbers it
//! cannot stand behind must say so (exit 3 and an `untrusted` note). The snapshot of each
//! (`tests/suite/snapshots/suite__bad_inputs__NAME.snap`) holds the exit code and the
//! rendered diagnostics, and is an assertion that the message is right and helpful.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(10);

struct Ran {
    code: i32,
    stdout: String,
    stderr: String,
}

/// `vib run FILE` with a 10 s limit; the file's path is shown as its name alone.
fn vib_run(path: &Path) -> Ran {
    let mut child = Command::new(env!("CARGO_BIN_EXE_vib"))
        .arg("run")
        .arg(path)
        .env("VIB_NO_PROGRESS", "1")
        .env("NO_COLOR", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start vib");
    let (mut out, mut err) = (child.stdout.take().unwrap(), child.stderr.take().unwrap());
    let o = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let e = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for vib") {
            break s;
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            panic!("{} ran past {LIMIT:?}", path.display());
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let shown = path.display().to_string();
    let name = path.file_name().unwrap().to_string_lossy().to_string();
    let text = |b: Vec<u8>| String::from_utf8_lossy(&b).replace(&shown, &name);
    Ran {
        code: status.code().unwrap_or(-1),
        stdout: text(o.join().unwrap()),
        stderr: text(e.join().unwrap()),
    }
}

/// Run one input, check what every input must hold, and give its snapshot text.
fn check(path: &Path) -> String {
    let r = vib_run(path);
    let name = path.display();
    assert!(
        !r.stderr.contains("panicked") && !r.stderr.contains("overflowed its stack"),
        "{name} panicked:\n{}",
        r.stderr
    );
    assert!(
        [0, 1, 2, 3].contains(&r.code),
        "{name}: exit {} (70 is a bug in vib)\n{}",
        r.code,
        r.stderr
    );
    if r.code == 3 {
        assert!(
            r.stdout.contains("untrusted") || r.stderr.contains("untrusted"),
            "{name}: exit 3 without saying what is untrusted"
        );
    }
    assert!(
        r.stderr.len() < 20_000,
        "{name}: {} bytes on stderr",
        r.stderr.len()
    );
    let mut snap = format!("exit: {}\n--- stderr\n{}", r.code, r.stderr);
    // What a run that is accepted prints is part of the assertion: its first lines.
    if r.code == 0 || r.code == 3 {
        snap.push_str("--- stdout (first 30 lines)\n");
        for l in r.stdout.lines().take(30) {
            snap.push_str(l);
            snap.push('\n');
        }
    }
    snap
}

fn snapshot(name: &str, text: String) {
    let mut settings = insta::Settings::clone_current();
    settings.set_prepend_module_to_snapshot(true);
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!(name.to_string(), text));
}

#[test]
fn every_file_of_the_corpus_is_a_clean_diagnostic() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/bad")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "vib"))
        .collect();
    files.sort();
    assert!(files.len() >= 80, "{} files in the corpus", files.len());
    for f in &files {
        let stem = f.file_stem().unwrap().to_string_lossy().to_string();
        snapshot(&stem, check(f));
    }
}

/// Inputs too large to commit, written to a temporary file.
fn generated(name: &str, text: &[u8]) -> String {
    let dir = std::env::temp_dir().join(format!("vib-bad-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.vib"));
    std::fs::write(&path, text).unwrap();
    let snap = check(&path);
    let _ = std::fs::remove_dir_all(&dir);
    snap
}

const SDOF: &str = "mass m = 1 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n";

#[test]
fn huge_nesting_of_parentheses() {
    let src = format!(
        "let x = {}1{}\n{SDOF}",
        "(".repeat(100_000),
        ")".repeat(100_000)
    );
    snapshot("gen-nested-parens-1e5", generated("nested", src.as_bytes()));
}

#[test]
fn a_line_of_a_million_characters() {
    let src = format!("let x = 1 kg{} + 1 m\n{SDOF}", " + 1 kg".repeat(142_857));
    assert!(src.len() > 1_000_000);
    snapshot("gen-line-1e6", generated("line", src.as_bytes()));
}

#[test]
fn a_million_character_comment_and_name() {
    let src = format!(
        "# {}\nlet {} = 1\n{SDOF}",
        "x".repeat(1_000_000),
        "a".repeat(1_000_000)
    );
    snapshot(
        "gen-long-comment-and-name",
        generated("longname", src.as_bytes()),
    );
}

/// Two thousand syntax errors (10^4 take about 8 s in a debug build: error reporting is
/// not yet linear in the number of errors, issue 15 item 1).
#[test]
fn two_thousand_bad_lines() {
    // Each error is reported (no cap yet, item 1): the snapshot holds the count and the
    // first three.
    let src = format!("{SDOF}{}", "mass = = kg\n".repeat(2_000));
    let dir = std::env::temp_dir().join(format!("vib-bad-{}-badlines", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("badlines.vib");
    std::fs::write(&path, &src).unwrap();
    let r = vib_run(&path);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(r.code, 1);
    assert!(!r.stderr.contains("panicked"));
    let reports: Vec<&str> = r.stderr.split("vib::syntax::").skip(1).collect();
    let first: String = reports
        .iter()
        .take(3)
        .map(|d| format!("vib::syntax::{d}"))
        .collect();
    snapshot(
        "gen-bad-lines-2e3",
        format!(
            "exit: {}\nreports: {}\n--- first three\n{first}",
            r.code,
            reports.len()
        ),
    );
}

#[test]
fn a_flat_sum_of_ten_thousand_terms() {
    let src = format!(
        "mass m = 1 g{}\nspring k = 10 N/m between ground and m\n",
        " + 1 g".repeat(10_000)
    );
    snapshot("gen-flat-sum-1e4", generated("flatsum", src.as_bytes()));
}
