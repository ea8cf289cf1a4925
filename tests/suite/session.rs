//! A session parses a model once and runs it as often as asked: typed bindings in place of
//! `let`s (no text), the caller's progress sink, and `--set` expressions parsed on their own.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use vib::driver::{Options, Session};
use vib::eval::Value;
use vib::units::{Dim, Quantity};

const MODEL: &str = "let m1 = 2 kg\nlet k1 = 800 N/m\nmass m = m1\nspring k = k1 between ground and m\nanalysis modes\n";

fn omega(out: &vib::driver::Outcome) -> f64 {
    let r = out.runs[0]
        .result::<vib::analysis::eigen::modes::ModesResult>()
        .expect("a modes result");
    r.modes[0].omega
}

fn stiffness(v: f64) -> Value {
    Value::Quantity(Quantity::new(v, Dim::new(1, 0, -2, 0)))
}

#[test]
fn one_parse_many_runs_with_typed_bindings() {
    let session = Session::new("m.vib", MODEL, None);
    // As written: w = sqrt(800 / 2) = 20 rad/s.
    let out = session.run(&Options::default());
    assert_eq!(out.errors(), 0);
    assert!((omega(&out) - 20.0).abs() < 1e-12);
    // A sweep of k1 by value, no text: w = sqrt(k / 2).
    for k in [200.0, 450.0, 1250.0, 5000.0] {
        let opts = Options {
            values: vec![("k1".into(), stiffness(k))],
            ..Options::default()
        };
        let out = session.run(&opts);
        assert_eq!(out.errors(), 0, "k = {k}");
        let want = (k / 2.0f64).sqrt();
        assert!((omega(&out) - want).abs() < 1e-12 * want, "k = {k}");
    }
}

#[test]
fn a_binding_of_a_name_the_file_does_not_let_is_an_error() {
    let session = Session::new("m.vib", MODEL, None);
    let opts = Options {
        values: vec![("k2".into(), stiffness(1.0))],
        ..Options::default()
    };
    let out = session.run(&opts);
    let codes: Vec<&str> = out.items.iter().map(|i| i.code.as_str()).collect();
    assert_eq!(codes, ["vib::eval::unknown_override"]);
}

#[test]
fn a_binding_of_the_wrong_unit_is_the_same_error_as_in_the_file() {
    let session = Session::new("m.vib", MODEL, None);
    let opts = Options {
        values: vec![("k1".into(), Value::Quantity(Quantity::new(3.0, Dim::MASS)))],
        ..Options::default()
    };
    let out = session.run(&opts);
    assert!(out.errors() > 0);
    assert!(
        out.items.iter().any(|i| i.code == "vib::units::mismatch"),
        "{:?}",
        out.items.iter().map(|i| &i.code).collect::<Vec<_>>()
    );
}

#[test]
fn set_expressions_see_the_files_parameters_and_point_at_their_own_text() {
    let session = Session::new("m.vib", MODEL, None);
    let opts = Options {
        overrides: vec![("k1".into(), "2 * m1 * 100 1/s^2".into())],
        ..Options::default()
    };
    let out = session.run(&opts);
    assert_eq!(out.errors(), 0);
    // k1 = 2 * 2 kg * 100 /s^2 = 400 N/m: w = sqrt(400 / 2).
    assert!((omega(&out) - 200f64.sqrt()).abs() < 1e-12);
    let bad = Options {
        overrides: vec![("k1".into(), "2 * mm1 * 100 1/s^2".into())],
        ..Options::default()
    };
    let out = session.run(&bad);
    let item = out.items.iter().find(|i| !i.warning).expect("an error");
    let at = item
        .report
        .labels()
        .and_then(|mut l| l.next())
        .map(|l| l.offset())
        .expect("a label");
    assert!(
        at >= MODEL.len(),
        "points into the --set text, not the model"
    );
    assert!(out.source[at..].starts_with("mm1"), "{}", &out.source[at..]);
}

struct Counting {
    bars: AtomicUsize,
    ticks: Arc<AtomicUsize>,
}

struct CountingBar(Arc<AtomicUsize>);

impl vib::progress::Bar for CountingBar {
    fn tick(&mut self, _done: usize) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
}

impl vib::progress::Sink for Counting {
    fn bar(&self, _label: &'static str, _total: usize) -> Box<dyn vib::progress::Bar> {
        self.bars.fetch_add(1, Ordering::Relaxed);
        Box::new(CountingBar(self.ticks.clone()))
    }
}

#[test]
fn progress_goes_to_the_callers_sink() {
    let src = "mass m = 1 kg\nspring k = 100 N/m between ground and m\ndamper c = 2 N*s/m between ground and m\nforce F = harmonic(amplitude = 1 N, frequency = 1 rad/s) on m\nanalysis frf { input = F, output = m, from = 1 rad/s, to = 30 rad/s, points = 50 }\n";
    let sink = Arc::new(Counting {
        bars: AtomicUsize::new(0),
        ticks: Arc::new(AtomicUsize::new(0)),
    });
    let opts = Options {
        progress: Some(sink.clone()),
        ..Options::default()
    };
    let out = Session::new("f.vib", src, None).run(&opts);
    assert_eq!(out.errors(), 0);
    assert_eq!(sink.bars.load(Ordering::Relaxed), 1);
    assert!(sink.ticks.load(Ordering::Relaxed) > 0);
}

/// A run's limits are its own (`Options::limits`): the fuzzer's small limits refuse 300 FRF
/// points that production takes, and a run after it, on the same session and thread, has
/// production limits again.
#[test]
fn small_limits_hold_for_their_run_only() {
    let text = "mass m = 1 kg\nspring k = 100 N/m between ground and m\n\
                damper c = 1 N*s/m between ground and m\n\
                force F = 1 N on m\n\
                analysis frf { input = F, output = m, points = 300 }\n";
    let session = Session::new("m.vib", text, None);
    let small = Options {
        limits: vib::limits::Limits::small(),
        ..Options::default()
    };
    let out = session.run(&small);
    assert!(out.errors() > 0, "the small limits took it");
    assert!(!out.internal());
    let out = session.run(&Options::default());
    assert_eq!(out.errors(), 0, "production refused it");
    assert_eq!(vib::limits::active(), vib::limits::Limits::PRODUCTION);
}
