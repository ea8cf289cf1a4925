//! Big results stay small: all modes of a long chain through the real pipeline, in both
//! report formats. The mode shapes are n^2 numbers; they are stored as one matrix, streamed
//! to JSON and left out of the text report, and `expect` still reads them.
//!
//! 800 masses keep the debug test short (the 2,000-mass figures are in benches/README.md).

use crate::common;

use vib::driver::{run_source, Options};

const N: usize = 800;

fn source() -> String {
    // Masses 0.9-1.1 kg and springs 900-1100 N/m, varied so no two modes coincide.
    let mut s = common::chain(
        N,
        |i| 1.0 + 0.1 * (1.7 * i as f64).sin(),
        |i| 1000.0 + 100.0 * (2.3 * i as f64).cos(),
    );
    s += "analysis modes\n";
    // Absolute tolerances wide enough to hold: the outcome records the value the path read.
    s += "expect modes.shape[3][m17] = 0 within 1e3\n";
    s += &format!("expect modes.shape[{N}][m{N}] = 0 within 1e3\n");
    s += "expect modes.frequency[1] = 0 rad/s within 1e3 rad/s\n";
    s
}

#[test]
fn all_modes_of_a_long_chain_report_in_both_formats() {
    let out = common::run(&source());
    assert_eq!(out.expects.len(), 3);
    assert!(out.expects.iter().all(|e| e.passed), "{:?}", out.expects);

    // JSON: the whole result, addressable as before (a list of shapes keyed by coordinate).
    let json = vib::report::json::render(&out);
    let doc: serde_json::Value = serde_json::from_str(&json).expect("the report parses");
    assert_eq!(doc["schema"], "vib/1");
    let q = &doc["analyses"][0]["quantities"];
    let freq = q["frequency"].as_array().expect("frequencies");
    assert_eq!(freq.len(), N);
    assert_eq!(freq[0]["unit"], "rad/s");
    let shape = q["shape"].as_array().expect("shapes");
    assert_eq!(shape.len(), N);
    assert!(shape
        .iter()
        .all(|row| row.as_object().map(|o| o.len()) == Some(N)));
    let at = |mode: usize, c: &str| {
        shape[mode - 1][c]["value"]
            .as_f64()
            .expect("a shape entry has a value")
    };
    assert_eq!(shape[2]["m17"]["unit"], "");
    // What `expect` read is what JSON reports, and what the test helper reads.
    assert_eq!(out.expects[0].actual, at(3, "m17"));
    assert_eq!(out.expects[1].actual, at(N, &format!("m{N}")));
    assert_eq!(common::get(&out, 0, "shape", &["3", "m17"]), at(3, "m17"));
    assert_eq!(out.expects[2].actual, freq[0]["value"].as_f64().unwrap());
    // Mass-normalized: phi_1^T M phi_1 = 1 (a real shape, not zeros).
    let norm: f64 = (1..=N)
        .map(|i| (1.0 + 0.1 * (1.7 * i as f64).sin()) * at(1, &format!("m{i}")).powi(2))
        .sum();
    assert!((norm - 1.0).abs() < 1e-9, "{norm}");

    // Text: the frequency table, and one line saying where the shapes are.
    let text = vib::report::text::render(&out);
    assert!(text.len() < 200_000, "{} bytes", text.len());
    assert!(
        text.contains(&format!("{N} modes of {N} coordinates, left out")),
        "{text}"
    );
    assert!(text.contains("--out DIR"));
    // Every mode keeps its row in the frequency table.
    assert!(text.lines().count() > N, "{text}");
}

#[test]
fn a_wrong_shape_path_still_fails_with_its_reason() {
    let mut s = common::chain(3, |_| 1.0, |_| 1000.0);
    s += "analysis modes\nexpect modes.shape[4][m1] = 0 within 1\nexpect modes.shape[1] = 0 within 1\n";
    let out = run_source("chain.vib", &s, None, &Options::default());
    let messages: Vec<String> = out
        .items
        .iter()
        .filter(|i| !i.warning)
        .map(|i| i.report.to_string())
        .collect();
    assert!(
        messages
            .iter()
            .any(|m| m.contains("index 4 is out of range 1..3")),
        "{messages:?}"
    );
    assert!(
        messages
            .iter()
            .any(|m| m.contains("a list of 3; add an index")),
        "{messages:?}"
    );
}
