//! Diagnostics: one test per situation a user can get wrong. Each states a small model and
//! asserts the codes produced (in source order), their severity, the exit code and the
//! rendered diagnostics (an insta snapshot, plain theme, width 100).
//!
//! A test marked `#[ignore = "bug: ..."]` asserts the behaviour the product should have and
//! does not have yet; it carries no snapshot, so the wrong output is not enshrined.

use vib::cli;
use vib::driver::{run_source, Options, Outcome, Stop};
use vib::report::diagnostics::{render_all, Style};

// ------------------------------------------------------------------ helpers

fn run(src: &str) -> Outcome {
    run_source("model.vib", src, None, &Options::default())
}

fn run_set(src: &str, sets: &[(&str, &str)]) -> Outcome {
    let opts = Options {
        overrides: sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
        ..Options::default()
    };
    run_source("model.vib", src, None, &opts)
}

/// Byte offset of a diagnostic's first label (0 when it has none).
fn offset(i: &vib::driver::Item) -> usize {
    i.report
        .labels()
        .and_then(|mut l| l.next())
        .map_or(0, |l| l.offset())
}

/// Every code, sorted by position in the source (stable for equal positions).
fn codes(out: &Outcome) -> Vec<String> {
    let mut items: Vec<_> = out.items.iter().collect();
    items.sort_by_key(|i| offset(i));
    items.iter().map(|i| i.code.clone()).collect()
}

/// The codes of the warnings only, by position.
fn warnings(out: &Outcome) -> Vec<String> {
    let mut items: Vec<_> = out.items.iter().filter(|i| i.warning).collect();
    items.sort_by_key(|i| offset(i));
    items.iter().map(|i| i.code.clone()).collect()
}

fn rendered(out: &Outcome) -> String {
    render_all(out, &Style::plain())
}

/// Exit code of `vib run` / `vib check`.
fn exit(out: &Outcome) -> i32 {
    cli::code(out, false, false)
}

/// Exit code of `vib test`.
fn exit_test(out: &Outcome) -> i32 {
    cli::code(out, false, true)
}

const NONE: [&str; 0] = [];

/// A one-DOF model to append situations to.
const SDOF: &str = "mass m = 1 kg\nspring k = 10 N/m between ground and m\n";

// ------------------------------------------------------------------ syntax

#[test]
fn syntax_unexpected_token_says_what_was_expected() {
    let out = run("mass m = 1 kg\nspring k = 10 N/m between ground m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::syntax::unexpected"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("expected `and`"), "{r}");
    insta::assert_snapshot!("syntax_unexpected_token", r);
}

#[test]
fn syntax_messages_never_name_grammar_rules() {
    // A spread of wrong statements: no message may leak a pest rule name.
    let cases = [
        "mass m == 1 kg\n",
        "let = 5\n",
        "mass m = 1 kg kg\n",
        "spring k = 10 N/m beteen ground and m\n",
        "spring k = 10 N/m between ground and\n",
        "analysis modes { count = }\n",
        "expect = 3\n",
        "constrain = a\n",
        "initial m { displacement }\n",
        "let x = 1 +* 2\n",
        "force F = on m\n",
        "gravity along\n",
    ];
    for src in cases {
        let out = run(src);
        assert!(out.errors() > 0, "no error for {src:?}");
        let r = rendered(&out);
        for rule in [
            "EOI",
            "Rule::",
            "_stmt",
            "expr_",
            "ident",
            "WHITESPACE",
            "primary",
            "_kw",
        ] {
            assert!(
                !r.contains(rule),
                "rule name `{rule}` in the message for {src:?}:\n{r}"
            );
        }
    }
}

#[test]
fn syntax_several_errors_in_one_run() {
    let out = run(
        "mass m = 1 kg +\nspring k = 10 N/m between ground m\nmas n = 1 kg\nanalysis modes {\n",
    );
    assert_eq!(
        codes(&out),
        [
            "vib::syntax::unexpected",
            "vib::syntax::unexpected",
            "vib::syntax::unknown_kind",
            "vib::syntax::unclosed"
        ]
    );
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_several_errors", rendered(&out));
}

#[test]
fn syntax_unclosed_bracket() {
    let out = run("mass m = (1 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::syntax::unclosed"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_unclosed_bracket", rendered(&out));
}

#[test]
fn syntax_mismatched_bracket() {
    let out = run("mass m = (1 kg]\nspring k = 10 N/m between ground and m\n");
    assert_eq!(codes(&out), ["vib::syntax::mismatched_bracket"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_mismatched_bracket", rendered(&out));
}

#[test]
fn syntax_unmatched_close() {
    let out = run("mass m = 1 kg)\nspring k = 10 N/m between ground and m\n");
    assert_eq!(codes(&out), ["vib::syntax::unmatched_close"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_unmatched_close", rendered(&out));
}

#[test]
fn syntax_unterminated_string() {
    let out = run(&format!("model \"abc\n{SDOF}"));
    assert_eq!(codes(&out), ["vib::syntax::unterminated_string"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_unterminated_string", rendered(&out));
}

#[test]
fn syntax_nesting_10000_deep_is_a_clean_error() {
    // On one line, as in the spec: a clean error, not a stack overflow (the test thread's
    // stack is the default 2 MiB).
    let src = format!(
        "let x = {}1{}\n{SDOF}",
        "(".repeat(10_000),
        ")".repeat(10_000)
    );
    let out = run(&src);
    assert_eq!(codes(&out), ["vib::syntax::too_deep"]);
    assert_eq!(exit(&out), 1);
    assert!(rendered(&out).contains("brackets nested more than 64 deep"));
    // The same on one bracket a line, so the snapshot shows where it stops.
    let src = format!(
        "let x = {}1{}\n{SDOF}",
        "(\n".repeat(10_000),
        ")".repeat(10_000)
    );
    let out = run(&src);
    assert_eq!(codes(&out), ["vib::syntax::too_deep"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_nesting_too_deep", rendered(&out));
}

#[test]
fn syntax_other_deep_nestings_are_clean_errors() {
    let deep = [
        format!("let x = {}1{}", "[".repeat(10_000), "]".repeat(10_000)),
        format!("let x = {}1{}", "sqrt(".repeat(10_000), ")".repeat(10_000)),
        format!("let x = {}1{}", "-(".repeat(10_000), ")".repeat(10_000)),
        format!("let x = {}1", "-".repeat(10_000)),
        format!("let x = 1{}", "[1]".repeat(10_000)),
    ];
    for src in deep {
        let out = run(&format!("{src}\n{SDOF}"));
        assert_eq!(codes(&out), ["vib::syntax::too_deep"], "{}", &src[..40]);
        assert_eq!(exit(&out), 1);
    }
    // A long flat chain is not deep: it is refused for its length, and says so.
    for src in [
        format!("let x = 1{}", "+1".repeat(10_000)),
        format!("let x = 1{}", "^1".repeat(10_000)),
    ] {
        let out = run(&format!("{src}\n{SDOF}"));
        assert_eq!(codes(&out), ["vib::syntax::too_long"], "{}", &src[..40]);
        assert_eq!(exit(&out), 1);
    }
    // Unclosed and too deep at once: both are said, nothing overflows.
    let out = run(&format!("let x = {}\n{SDOF}", "(".repeat(10_000)));
    assert!(
        codes(&out).contains(&"vib::syntax::too_deep".to_string()),
        "{:?}",
        codes(&out)
    );
    assert_eq!(exit(&out), 1);
}

#[test]
fn syntax_nesting_60_deep_is_fine() {
    let src = format!(
        "let x = {}1 kg{}\nmass m = x\nspring k = 10 N/m between ground and m\nanalysis modes\n",
        "(".repeat(60),
        ")".repeat(60)
    );
    let out = run(&src);
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn syntax_number_leading_point() {
    let out = run("mass m = .5 kg\nspring k = 10 N/m between ground and m\n");
    assert_eq!(codes(&out), ["vib::syntax::unexpected"]);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("help:") && r.contains("`0.5`"), "{r}");
    assert!(!r.contains("`\"`"), "{r}");
}

#[test]
fn syntax_number_trailing_point() {
    let out = run("mass m = 5. kg\nspring k = 10 N/m between ground and m\n");
    assert_eq!(codes(&out), ["vib::syntax::unexpected"]);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(!r.contains("unexpected ` `"), "{r}");
    // The label should be under `5.` (column 10) and the help offer `5.0` or `5`.
    assert!(r.contains("model.vib:1:10"), "{r}");
    assert!(r.contains("`5.0`") || r.contains("`5`"), "{r}");
}

#[test]
fn syntax_number_with_underscore_is_refused() {
    let out = run(&format!("let x = 1_000\n{SDOF}"));
    assert_eq!(exit(&out), 1);
    assert!(
        codes(&out).iter().all(|c| c.starts_with("vib::syntax::")),
        "{:?}",
        codes(&out)
    );
}

#[test]
fn syntax_number_out_of_range() {
    let out = run(&format!("let x = 1e999\n{SDOF}"));
    assert_eq!(codes(&out), ["vib::syntax::bad_number"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_number_out_of_range", rendered(&out));
}

#[test]
fn syntax_non_ascii() {
    let out = run(&format!("{SDOF}let θ = 30 deg\nanalysis modes\n"));
    assert_eq!(codes(&out), ["vib::syntax::non_ascii"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_non_ascii", rendered(&out));
}

#[test]
fn syntax_non_ascii_in_comment_and_string_is_fine() {
    let out = run(&format!(
        "model \"Schwingung θ\"  # Größe\n{SDOF}analysis modes\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn syntax_port_position_operator_needs_parentheses() {
    let out = run(
        "let L = 2 m\nbar AB { mass = 10 kg, length = L, pivot = 0 m }\nspring k = 1 kN/m between ground and AB@L/4\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::syntax::port_position"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`AB@(L/4)`"), "{r}");
    insta::assert_snapshot!("syntax_port_position", r);
}

#[test]
fn syntax_port_position_help_uses_the_written_text() {
    let out = run(
        "let a = 0.5 m\nbar AB { mass = 10 kg, length = 2 m, pivot = 0 m }\nspring k = 1 kN/m between ground and AB@a*2\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::syntax::port_position"]);
    let r = rendered(&out);
    assert!(r.contains("`AB@(a*2)`"), "{r}");
}

#[test]
fn syntax_unit_after_power() {
    let out = run(&format!(
        "let d = 40 mm\nlet A = d^2 m\n{SDOF}analysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::syntax::unit_after_power"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_unit_after_power", rendered(&out));
}

#[test]
fn syntax_unknown_element_kind_did_you_mean() {
    let out = run("mas m = 1 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::syntax::unknown_kind"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("did you mean `mass`?"), "{r}");
    insta::assert_snapshot!("syntax_unknown_kind", r);
}

#[test]
fn syntax_reserved_word_as_a_name() {
    let out = run("mass and = 1 kg\nspring k = 10 N/m between ground and m\n");
    assert_eq!(codes(&out), ["vib::syntax::unexpected"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_reserved_word_as_name", rendered(&out));
}

#[test]
fn syntax_two_blocks() {
    let out = run("bar AB { mass = 1 kg } { length = 1 m, pivot = 0 m }\nspring k = 10 N/m between ground and AB@1 m\n");
    assert_eq!(codes(&out), ["vib::syntax::two_blocks"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("syntax_two_blocks", rendered(&out));
}

// ------------------------------------------------------------------ names

#[test]
fn eval_unknown_name_did_you_mean() {
    let out = run("let stiffness = 10 N/m\nmass m = 1 kg\nspring k = stifness between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::unknown_name"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("did you mean `stiffness`?"), "{r}");
    insta::assert_snapshot!("eval_unknown_name", r);
}

#[test]
fn eval_duplicate_name() {
    let out = run(
        "mass m = 1 kg\nmass m = 2 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::eval::duplicate_name"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_duplicate_name", rendered(&out));
}

#[test]
fn eval_circular_let_names_the_chain() {
    let out = run("let a = b + 1 kg\nlet b = c\nlet c = a\nmass m = a\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::cycle"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`a` -> `b` -> `c` -> `a`"), "{r}");
    insta::assert_snapshot!("eval_circular_let", r);
}

#[test]
fn eval_builtin_cannot_be_redefined() {
    let out = run(&format!("let pi = 3\n{SDOF}"));
    assert_eq!(codes(&out), ["vib::eval::builtin"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_builtin_pi", rendered(&out));
}

#[test]
fn eval_g_may_be_shadowed() {
    let out = run(&format!("let g = 9.80665 m/s^2\n{SDOF}analysis modes\n"));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn eval_unknown_function_did_you_mean() {
    let out = run(&format!("let x = sqr(4)\n{SDOF}"));
    assert_eq!(codes(&out), ["vib::eval::unknown_function"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_unknown_function", rendered(&out));
}

#[test]
fn eval_bare_element_is_not_a_value() {
    let out = run(&format!("{SDOF}let x = k * 2\n"));
    assert_eq!(codes(&out), ["vib::eval::not_a_value"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_bare_element_not_a_value", rendered(&out));
}

#[test]
fn eval_unknown_element_property() {
    let out = run(&format!("{SDOF}let x = k.stiffnes\n"));
    assert_eq!(codes(&out), ["vib::eval::unknown_key"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_unknown_element_property", rendered(&out));
}

#[test]
fn eval_division_by_zero() {
    let out = run(&format!("let x = 1 m / 0\n{SDOF}"));
    assert_eq!(codes(&out), ["vib::eval::domain"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_division_by_zero", rendered(&out));
}

#[test]
fn eval_sqrt_of_negative() {
    let out = run(&format!("let x = sqrt(-1 m^2)\n{SDOF}"));
    assert_eq!(codes(&out), ["vib::eval::domain"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_sqrt_of_negative", rendered(&out));
}

#[test]
fn eval_table_file_missing() {
    let out = run(&format!(
        "{SDOF}force F = table(\"missing.csv\") on m\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::table"]);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("cannot read `missing.csv`"), "{r}");
}

// ------------------------------------------------------------------ units

#[test]
fn units_unknown_unit_run() {
    let out = run("let k = 3\nlet d = 20mm*k\nmass m = 1 kg\nspring s = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::unknown_unit"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("unknown unit `mm*k`"), "{r}");
    assert!(r.contains("`20 mm * k`"), "{r}");
}

#[test]
fn units_no_implicit_multiplication() {
    let out = run(&format!("let w = 2 pi\n{SDOF}analysis modes\n"));
    assert_eq!(codes(&out), ["vib::units::unknown_unit"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`2*pi`"), "{r}");
    insta::assert_snapshot!("units_no_implicit_multiplication", r);
}

#[test]
fn units_no_implicit_multiplication_help_uses_the_number() {
    let out = run(&format!("let w = 4 pi\n{SDOF}analysis modes\n"));
    assert_eq!(codes(&out), ["vib::units::unknown_unit"]);
    let r = rendered(&out);
    assert!(r.contains("`4*pi`"), "{r}");
}

#[test]
fn units_mismatch_spring_stiffness() {
    let out = run("mass m = 1 kg\nspring k = 2 kg between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_mismatch_spring", rendered(&out));
}

#[test]
fn units_mismatch_disk_inertia() {
    let out = run("disk J = 2 kg\nspring k = 10 N*m/rad between ground and J\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_mismatch_disk", rendered(&out));
}

#[test]
fn units_mismatch_in_a_sum() {
    let out = run(&format!("let x = 1 m + 1 s\n{SDOF}analysis modes\n"));
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_mismatch_sum", rendered(&out));
}

#[test]
fn units_mismatch_frequency_argument() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 1 N, frequency = 5 m) on m\nanalysis harmonic {{ frequency = 1 Hz }}\n"
    ));
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_mismatch_frequency", rendered(&out));
}

#[test]
fn units_mismatch_in_a_list() {
    let out = run(&format!(
        "{SDOF}damping {{ zeta = [0.1, 1 m] }}\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_mismatch_list", rendered(&out));
}

#[test]
fn units_phase_needs_an_angle_unit() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 1 N, frequency = 1 Hz, phase = 30) on m\nanalysis harmonic {{ frequency = 1 Hz }}\n"
    ));
    assert_eq!(codes(&out), ["vib::units::angle_required"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`30 deg`"), "{r}");
    insta::assert_snapshot!("units_phase_without_unit", r);
}

#[test]
fn units_phase_in_hz_is_a_mismatch() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 1 N, frequency = 1 Hz, phase = 1 Hz) on m\nanalysis harmonic {{ frequency = 1 Hz }}\n"
    ));
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_phase_in_hz", rendered(&out));
}

#[test]
fn units_initial_rotation_needs_an_angle_unit() {
    let out = run("disk J = 1 kg*m^2\nspring k = 100 N*m/rad between ground and J\ninitial J { displacement = 0.1 }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::angle_required"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("units_initial_rotation_without_angle", rendered(&out));
}

#[test]
fn units_weight_in_lb_for_a_mass() {
    let out = run("mass m = 100 lb\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::weight_for_mass"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("{ weight = ... }"), "{r}");
    insta::assert_snapshot!("units_weight_lb_for_mass", r);
}

#[test]
fn units_weight_in_newton_for_a_mass() {
    let out = run("mass m = 981 N\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::weight_for_mass"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("{ weight = ... }"), "{r}");
    insta::assert_snapshot!("units_weight_newton_for_mass", r);
}

#[test]
fn units_weight_block_is_accepted() {
    let out =
        run("mass m { weight = 981 N }\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn units_two_pi_times_hz_warns() {
    let out = run(&format!(
        "let f = 50 Hz\nlet w = 2*pi*f\n{SDOF}force F = harmonic(amplitude = 1 N, frequency = w) on m\nanalysis harmonic {{ frequency = 50 Hz }}\n"
    ));
    assert_eq!(codes(&out), ["vib::units::two_pi_hz"]);
    assert_eq!(warnings(&out), ["vib::units::two_pi_hz"]);
    assert_eq!(exit(&out), 0);
    assert_eq!(
        cli::code(&out, true, false),
        1,
        "--deny-warnings turns it into a failure"
    );
    insta::assert_snapshot!("units_two_pi_hz", rendered(&out));
}

#[test]
fn units_one_over_two_m_warns() {
    let out = run(&format!("let x = 1/2 m\n{SDOF}analysis modes\n"));
    assert_eq!(codes(&out), ["vib::units::unit_binds_to_number"]);
    assert_eq!(warnings(&out), ["vib::units::unit_binds_to_number"]);
    assert_eq!(exit(&out), 0);
    let r = rendered(&out);
    assert!(r.contains("1/(2 m)"), "{r}");
    insta::assert_snapshot!("units_one_over_two_m", r);
}

// ------------------------------------------------------------------ keys and blocks

#[test]
fn eval_unknown_key_did_you_mean() {
    let out = run("bar AB { mas = 1 kg, length = 1 m, pivot = 0 m }\nspring k = 10 N/m between ground and AB@1 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::unknown_key"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("did you mean `mass`?"), "{r}");
    insta::assert_snapshot!("eval_unknown_key", r);
}

#[test]
fn eval_unknown_analysis_option_did_you_mean() {
    let out = run(&format!("{SDOF}analysis modes {{ normalise = max }}\n"));
    assert_eq!(codes(&out), ["vib::eval::unknown_key"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_unknown_analysis_option", rendered(&out));
}

#[test]
fn eval_duplicate_key() {
    let out = run("bar AB { mass = 1 kg, length = 1 m, mass = 2 kg, pivot = 0 m }\nspring k = 10 N/m between ground and AB@1 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::duplicate_key"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_duplicate_key", rendered(&out));
}

#[test]
fn eval_unknown_analysis_kind_did_you_mean() {
    let out = run(&format!("{SDOF}analysis mode\n"));
    assert_eq!(codes(&out), ["vib::eval::unknown_analysis"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("did you mean `modes`?"), "{r}");
    insta::assert_snapshot!("eval_unknown_analysis", r);
}

#[test]
fn eval_duplicate_damping_statement() {
    let out = run(&format!(
        "{SDOF}damping {{ zeta = 0.05 }}\ndamping {{ zeta = 0.02 }}\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::duplicate_damping"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_duplicate_damping", rendered(&out));
}

#[test]
fn eval_option_word_shadows_parameter_warns() {
    let out = run(&format!(
        "{SDOF}damper c = 1 N*s/m between ground and m\nforce F = harmonic(amplitude = 1 N, frequency = 1 Hz) on m\nlet velocity = 1\nanalysis frf {{ input = F, output = m, from = 0.1 Hz, to = 10 Hz, points = 10, quantity = velocity }}\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::word_shadows_parameter"]);
    assert_eq!(warnings(&out), ["vib::eval::word_shadows_parameter"]);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("eval_word_shadows_parameter", rendered(&out));
}

#[test]
fn eval_normalize_word_shadows_parameter_warns() {
    let out = run(&format!(
        "let mass = 2 kg\n{SDOF}analysis modes {{ normalize = mass }}\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::word_shadows_parameter"]);
    assert_eq!(warnings(&out), ["vib::eval::word_shadows_parameter"]);
    assert_eq!(exit(&out), 0);
}

// ------------------------------------------------------------------ the equation graph

#[test]
fn model_zero_mass_is_an_error() {
    let out = run("mass m = 0 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::non_positive_mass"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_zero_mass", rendered(&out));
}

#[test]
fn model_negative_mass_is_an_error() {
    let out = run("mass m = -2 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::non_positive_mass"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_negative_mass", rendered(&out));
}

#[test]
fn model_negative_stiffness_warns_and_modes_report_unstable() {
    let out = run("mass m = 1 kg\nspring k = -10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(
        codes(&out),
        ["vib::model::non_positive_stiffness", "vib::modes::unstable"]
    );
    assert_eq!(
        warnings(&out),
        ["vib::model::non_positive_stiffness", "vib::modes::unstable"]
    );
    assert_eq!(out.stop, Stop::Done);
    assert_eq!(exit(&out), 0);
    assert_eq!(cli::code(&out, true, false), 1);
    let r = rendered(&out);
    assert!(r.contains("unstable"), "{r}");
    insta::assert_snapshot!("model_negative_stiffness", r);
}

#[test]
fn model_zero_stiffness_warns() {
    let out = run("mass m = 1 kg\nspring k = 0 N/m between ground and m\nspring k2 = 5 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::non_positive_stiffness"]);
    assert_eq!(warnings(&out), ["vib::model::non_positive_stiffness"]);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("model_zero_stiffness", rendered(&out));
}

#[test]
fn model_negative_damper_warns() {
    let out = run(&format!(
        "{SDOF}damper c = -1 N*s/m between ground and m\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::model::negative_damping"]);
    assert_eq!(warnings(&out), ["vib::model::negative_damping"]);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("model_negative_damper", rendered(&out));
}

#[test]
fn model_translation_spring_to_rotation_without_lever_arm() {
    let out = run(
        "mass m = 1 kg\ndisk J = 1 kg*m^2\nspring k = 10 N/m between m and J\nspring kg1 = 10 N/m between ground and m\nspring kt = 10 N*m/rad between ground and J\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::mixed_kinds"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_mixed_kinds", rendered(&out));
}

#[test]
fn model_dangling_node() {
    let out = run("mass m = 1 kg\nnode n\nspring k1 = 10 N/m between ground and m\nspring k2 = 10 N/m between m and n\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::dangling_node"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("node `n` has 1 connection"), "{r}");
    insta::assert_snapshot!("model_dangling_node", r);
}

#[test]
fn model_unconnected_node() {
    let out =
        run("mass m = 1 kg\nnode n\nspring k1 = 10 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::dangling_node"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("node `n` has 0 connections"), "{r}");
    insta::assert_snapshot!("model_unconnected_node", r);
}

#[test]
fn model_no_inertia() {
    let out = run("node n\nspring k1 = 10 N/m between ground and n\nspring k2 = 10 N/m between n and ground\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::no_inertia"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_no_inertia", rendered(&out));
}

#[test]
fn model_unknown_port_did_you_mean() {
    let out = run(&format!(
        "{SDOF}spring k2 = 10 N/m between m and m2\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::model::unknown_port"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_unknown_port", rendered(&out));
}

#[test]
fn model_element_is_not_a_port() {
    let out = run(&format!(
        "{SDOF}spring k2 = 10 N/m between m and k\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::model::not_a_port"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_not_a_port", rendered(&out));
}

#[test]
fn model_position_outside_bar() {
    let out = run("bar AB { mass = 10 kg, length = 2 m, pivot = 0 m }\nspring k = 1 kN/m between ground and AB@3 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::outside_bar"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_outside_bar", rendered(&out));
}

#[test]
fn model_bar_missing_length() {
    let out = run("bar AB { mass = 1 kg, pivot = 0 m }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::missing"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_bar_missing_length", rendered(&out));
}

#[test]
fn model_bad_bar_is_not_reported_again_at_its_ports() {
    let out = run("bar AB { mass = 1 m, length = 1 m, pivot = 0 m }\nspring k = 10 N/m between ground and AB@1 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    let out = run(
        "bar AB { mass = 1 kg }\nspring k = 10 N/m between ground and AB@1 m\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::missing"]);
}

#[test]
fn model_constraint_cycle() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 10 N/m between a and b\nconstrain a = b\nconstrain b = a\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::constraint_cycle"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`a` -> `b` -> `a`"), "{r}");
    insta::assert_snapshot!("model_constraint_cycle", r);
}

#[test]
fn model_constrained_twice() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nmass c = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 10 N/m between a and b\nspring k3 = 10 N/m between b and c\nconstrain a = b\nconstrain a = c\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::constrained_twice"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_constrained_twice", rendered(&out));
}

#[test]
fn model_initial_on_eliminated_coordinate() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 10 N/m between a and b\nconstrain b = a\ninitial b { displacement = 1 mm }\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::initial_on_eliminated"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`a` instead"), "{r}");
    insta::assert_snapshot!("model_initial_on_eliminated", r);
}

#[test]
fn model_friction_is_left_out_of_linear_analyses() {
    let out = run(&format!(
        "{SDOF}friction f {{ force = 1 N }} between ground and m\nanalysis modes\n"
    ));
    assert_eq!(warnings(&out).len(), 1);
    assert_eq!(out.errors(), 0);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("model_friction_left_out", rendered(&out));
}

/// Static friction below the sliding one would break away and re-stick without end: an
/// error at the `static` value, in both forms (a force, a coefficient).
#[test]
fn model_static_friction_below_sliding_friction() {
    let out = run(&format!(
        "{SDOF}friction f {{ force = 5 N, static = 2 N }} between ground and m\nanalysis transient {{ until = 1 s }}\n"
    ));
    assert_eq!(codes(&out), ["vib::model::static_below_kinetic"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("model_static_below_kinetic", rendered(&out));
    let out = run(&format!(
        "{SDOF}friction f {{ mu = 0.3, static = 0.2 }} between ground and m\nanalysis transient {{ until = 1 s }}\n"
    ));
    assert_eq!(codes(&out), ["vib::model::static_below_kinetic"]);
    let r = rendered(&out);
    assert!(
        r.contains("mu_s = 0.2000 is below the sliding friction mu = 0.3000"),
        "{r}"
    );
}

// ------------------------------------------------------------------ analyses

#[test]
fn modes_rigid_body_two_disks_on_a_shaft() {
    let out = run("disk J1 = 0.5 kg*m^2\ndisk J2 = 1.0 kg*m^2\nspring shaft = 1000 N*m/rad between J1 and J2\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::modes::rigid_body"]);
    assert_eq!(warnings(&out), ["vib::modes::rigid_body"]);
    assert_eq!(exit(&out), 0);
    let r = rendered(&out);
    assert!(
        r.contains("rigid-body mode 1 (J1 = 1.000, J2 = 1.000)"),
        "{r}"
    );
    insta::assert_snapshot!("modes_rigid_body_disks", r);
}

#[test]
fn modes_rigid_body_free_masses() {
    let out =
        run("mass a = 1 kg\nmass b = 2 kg\nspring k = 10 N/m between a and b\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::modes::rigid_body"]);
    assert_eq!(warnings(&out), ["vib::modes::rigid_body"]);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("modes_rigid_body_masses", rendered(&out));
}

#[test]
fn modes_count_above_dofs() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 10 N/m between a and b\nanalysis modes { count = 3 }\n",
    );
    assert_eq!(codes(&out), ["vib::modes::count_too_large"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("modes_count_too_large", rendered(&out));
}

#[test]
fn modes_count_above_one_dof_reads_singular() {
    let out = run(&format!("{SDOF}analysis modes {{ count = 3 }}\n"));
    assert_eq!(codes(&out), ["vib::modes::count_too_large"]);
    let r = rendered(&out);
    assert!(!r.contains("1 degrees"), "{r}");
}

#[test]
fn modes_notes_only_for_reported_modes() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nmass c = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 20 N/m between ground and b\nspring k3 = 40 N/m between ground and c\nanalysis modes { count = 1, normalize = a }\n",
    );
    assert_eq!(codes(&out), NONE, "{}", rendered(&out));
    assert_eq!(exit(&out), 0);
}

#[test]
fn modes_normalize_by_a_coordinate_a_mode_does_not_move() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 20 N/m between ground and b\nanalysis modes { normalize = a }\n",
    );
    assert_eq!(codes(&out), ["vib::analysis::note"]);
    assert_eq!(warnings(&out), ["vib::analysis::note"]);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("modes_normalize_coordinate_not_moved", rendered(&out));
}

#[test]
fn modes_count_zero() {
    let out = run(&format!("{SDOF}analysis modes {{ count = 0 }}\n"));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("modes_count_zero", rendered(&out));
}

#[test]
fn modes_normalize_unknown_word() {
    let out = run(&format!("{SDOF}analysis modes {{ normalize = maximum }}\n"));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("modes_normalize_unknown_word", rendered(&out));
}

#[test]
fn modes_normalize_max_on_mixed_coordinates() {
    let out = run(
        "bar AB { mass = 10 kg, length = 2 m }\nspring kA = 2 kN/m between ground and AB@0 m\nspring kB = 3 kN/m between ground and AB@2 m\nanalysis modes { normalize = max }\n",
    );
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`normalize = AB.x`"), "{r}");
    insta::assert_snapshot!("modes_normalize_max_mixed", r);
}

#[test]
fn modes_zeta_list_of_wrong_length() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 10 N/m between a and b\ndamping { zeta = [0.1, 0.2, 0.3] }\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("modes_zeta_list_length", rendered(&out));
}

#[test]
fn assembly_unheld_massless_nodes_are_named() {
    let out = run(&format!(
        "{SDOF}node a\nnode b\nspring s = 10 N/m between a and b\ndamper c = 1 N*s/m between a and b\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::assembly::unheld_massless"]);
    let r = rendered(&out);
    assert!(r.contains("a, b"), "{r}");
}

#[test]
fn static_on_an_unrestrained_model() {
    let out = run("mass a = 1 kg\nmass b = 1 kg\nspring k = 100 N/m between a and b\nforce F = step(amplitude = 1 N, start = 0 s) on a\nanalysis static\n");
    assert_eq!(codes(&out), ["vib::analysis::singular_stiffness"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("a = 1.000, b = 1.000"), "{r}");
    insta::assert_snapshot!("static_singular_stiffness", r);
}

/// A long free-free chain (no spring to ground) takes the banded static solve first; its
/// Cholesky meets the rigid-body mode's zero pivot, and the dense route names the mode.
#[test]
fn static_on_a_long_unrestrained_chain_names_the_rigid_body_mode() {
    let mut s = String::from("mass m1 = 1 kg\n");
    for i in 2..=30 {
        s += &format!(
            "mass m{i} = 1 kg\nspring k{i} = 100 N/m between m{} and m{i}\n",
            i - 1
        );
    }
    s += "force F = 1 N on m30\nanalysis static\n";
    let out = run(&s);
    assert_eq!(codes(&out), ["vib::analysis::singular_stiffness"]);
    let r = rendered(&out);
    assert!(
        r.contains("nothing holds the motion m1 = ") && r.contains("m30 = "),
        "{r}"
    );
}

#[test]
fn equivalent_on_two_dofs() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k1 = 10 N/m between ground and a\nspring k2 = 10 N/m between a and b\nanalysis equivalent\n",
    );
    assert_eq!(codes(&out), ["vib::analysis::not_one_dof"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("equivalent_not_one_dof", rendered(&out));
}

#[test]
fn transient_runs_from_initial_conditions() {
    let out = run(&format!(
        "{SDOF}initial m {{ displacement = 1 mm }}\nanalysis transient {{ until = 1 s }}\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn transient_with_forced_friction_runs() {
    let out = run(&format!(
        "{SDOF}friction f {{ force = 1 N }} between ground and m\nforce F = step(amplitude = 5 N) on m\nanalysis transient {{ until = 1 s }}\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn frf_runs_without_diagnostics() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 1 N, frequency = 1 Hz) on m\nanalysis frf {{ input = F, output = m, from = 0.1 Hz, to = 10 Hz, points = 100 }}\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn harmonic_without_frequency_uses_the_inputs_own() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 1 N, frequency = 1 Hz) on m\nanalysis harmonic\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
}

#[test]
fn not_available_analyses_pass_a_check() {
    // `vib check` does not solve: an analysis of a later version is not an error there.
    let opts = Options {
        check_only: true,
        ..Options::default()
    };
    let out = run_source(
        "model.vib",
        &format!("{SDOF}analysis transient {{ until = 1 s }}\n"),
        None,
        &opts,
    );
    assert_eq!(codes(&out), NONE);
    assert_eq!(out.stop, Stop::Checked);
    assert_eq!(exit(&out), 0);
}

// ------------------------------------------------------------------ expect

#[test]
fn expect_that_fails() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequency[1] = 11 rad/s within 0.1 %\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(out.failed_expects(), 1);
    assert_eq!(
        exit(&out),
        0,
        "`vib run` reports the expect but does not fail"
    );
    assert_eq!(exit_test(&out), 1, "`vib test` fails");
    // `vib test` shows a diagnostic for it, pointing at the expect's line.
    let failures: Vec<&str> = out
        .expect_failures
        .iter()
        .map(|i| i.code.as_str())
        .collect();
    assert_eq!(failures, ["vib::expect::failed"]);
    assert!(!out.expect_failures[0].warning);
    let e = &out.expects[0];
    insta::assert_snapshot!(
        "expect_fails",
        format!(
            "{} = {:.6} {}, expected {} within {}, passed = {}\n{}",
            e.path,
            e.actual,
            e.unit,
            e.expected,
            e.tolerance,
            e.passed,
            vib::report::diagnostics::render_items(&out, &out.expect_failures, &Style::plain())
        )
    );
}

#[test]
fn expect_that_holds() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequency[1] = 3.162 rad/s\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(out.failed_expects(), 0);
    assert_eq!(exit(&out), 0);
    assert_eq!(exit_test(&out), 0);
}

#[test]
fn expect_unknown_quantity_did_you_mean() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequncy[1] = 10 rad/s\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    assert_eq!(exit_test(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("did you mean `frequency`?"), "{r}");
    insta::assert_snapshot!("expect_unknown_quantity", r);
}

#[test]
fn expect_unknown_analysis_kind_did_you_mean() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect mode.frequency[1] = 1 rad/s\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_unknown_kind", rendered(&out));
}

#[test]
fn expect_several_analyses_of_one_kind_without_a_number() {
    let out = run(&format!("{SDOF}analysis modes\nanalysis modes {{ normalize = max }}\nexpect modes.frequency[1] = 10 rad/s\n"));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_ambiguous_analysis", rendered(&out));
}

#[test]
fn expect_analysis_number_out_of_range() {
    let out = run(&format!(
        "{SDOF}analysis modes\nanalysis modes\nexpect modes.3.frequency[1] = 1 rad/s\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_analysis_number_out_of_range", rendered(&out));
}

#[test]
fn expect_on_an_analysis_not_in_the_file() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect static.displacement[m] = 1 mm\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_missing_analysis", rendered(&out));
}

#[test]
fn expect_mode_index_out_of_range() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequency[5] = 10 rad/s\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_index_out_of_range", rendered(&out));
}

#[test]
fn expect_unknown_coordinate() {
    let out = run(&format!(
        "{SDOF}analysis static\nexpect static.displacement[q] = 1 mm\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::path"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_unknown_coordinate", rendered(&out));
}

#[test]
fn expect_value_in_the_wrong_unit() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequency[1] = 10 m\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::unit"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_wrong_unit", rendered(&out));
}

#[test]
fn expect_tolerance_in_the_wrong_unit() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequency[1] = 3.162 rad/s within 1 m\n"
    ));
    assert_eq!(codes(&out), ["vib::expect::unit"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("expect_tolerance_wrong_unit", rendered(&out));
}

// ------------------------------------------------------------------ --set

#[test]
fn set_unknown_name_did_you_mean() {
    let out = run_set(
        "let stiffness = 10 N/m\nmass m = 1 kg\nspring k = stiffness between ground and m\nanalysis modes\n",
        &[("stifness", "20 N/m")],
    );
    assert_eq!(codes(&out), ["vib::eval::unknown_override"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("did you mean `stiffness`?"), "{r}");
    insta::assert_snapshot!("set_unknown_name", r);
}

#[test]
fn set_value_with_a_unit_mismatch() {
    let out = run_set(
        "let stiffness = 10 N/m\nmass m = 1 kg\nspring k = stiffness between ground and m\nanalysis modes\n",
        &[("stiffness", "20 kg")],
    );
    assert_eq!(codes(&out), ["vib::units::mismatch"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("set_value_mismatch", rendered(&out));
}

#[test]
fn set_known_name_runs_clean() {
    let out = run_set(
        "let stiffness = 10 N/m\nmass m = 1 kg\nspring k = stiffness between ground and m\nanalysis modes\nexpect modes.frequency[1] = 4.472 rad/s\n",
        &[("stiffness", "20 N/m")],
    );
    assert_eq!(codes(&out), NONE);
    assert_eq!(out.failed_expects(), 0);
    assert_eq!(exit_test(&out), 0);
}

// ------------------------------------------------------------------ a clean model

#[test]
fn big_valid_model_gives_no_diagnostics() {
    let src = r#"model "Big valid model"
# a chain, a shaft and a lever, with every core analysis that runs today
let m = 1 kg
let k = 1 kN/m
let G = 80 GPa
let d = 40 mm
mass m1 = m
mass m2 = 2*m
mass m3 = 2*m
mass heavy { weight = 98.1 N }
spring k1 = k between ground and m1
spring k2 = 2*k between m1 and m2
spring k3 = k between m2 and m3
spring k4 = k between m3 and heavy
damper c1 = 5 N*s/m between ground and m1
disk J1 = 0.5 kg*m^2
disk J2 = 1.0 kg*m^2
spring shaft = G * pi * d^4 / 32 / 1.2 m between J1 and J2
spring t1 = 500 N*m/rad between ground and J1
bar AB { mass = 10 kg, length = 2 m, pivot = 0.5 m }
spring kA = 2 kN/m between ground and AB@0 m
spring kB = 3 kN/m between ground and AB@(2 m)
node n
spring kn1 = k between m3 and n
spring kn2 = k between n and ground
force F = harmonic(amplitude = 10 N, frequency = 2 Hz, phase = 30 deg) on m1
force U = unbalance(mass = 0.5 kg, eccentricity = 20 mm, speed = 1200 rpm) on m3
gravity along m1, m2, m3, heavy
show k1.value, AB.length
analysis modes
analysis modes "first three" { count = 3 }
analysis matrices
analysis static
analysis harmonic { frequency = 2 Hz }
expect modes.1.frequency[1] > 0 rad/s
"#;
    // The last line is not a form of the language; replace it with an expect that is.
    let src = src.replace(
        "expect modes.1.frequency[1] > 0 rad/s\n",
        "expect modes.\"first three\".frequency[1] = 1 rad/s within 1000 %\n",
    );
    let out = run(&src);
    assert_eq!(codes(&out), NONE, "{}", rendered(&out));
    assert_eq!(rendered(&out), "");
    assert_eq!(out.stop, Stop::Done);
    assert_eq!(out.failed_expects(), 0);
    assert_eq!(exit(&out), 0);
    assert_eq!(exit_test(&out), 0);
    assert_eq!(cli::code(&out, true, true), 0);
}

// ------------------------------------------------------------------ mechanisms

const GEARS: &str =
    "disk A = 1 kg*m^2\ndisk B = 2 kg*m^2\nspring s = 100 N*m/rad between ground and A\n";

#[test]
fn gear_without_a_ratio_says_how_to_give_one() {
    let out = run(&format!(
        "{GEARS}gear mesh between A and B\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::model::missing"]);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("teeth = [20, 60]"), "{r}");
    insta::assert_snapshot!("gear_without_ratio", r);
}

#[test]
fn gear_between_translations_is_refused() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k = 1 N/m between ground and a\n\
        gear mesh between a and b { ratio = 2 }\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::bad_port"]);
    insta::assert_snapshot!("gear_between_translations", rendered(&out));
}

#[test]
fn gear_with_a_wrong_sense_word_offers_the_words() {
    let out = run(&format!(
        "{GEARS}gear mesh between A and B {{ ratio = 2, sense = opposit }}\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::argument"]);
    let r = rendered(&out);
    assert!(r.contains("did you mean `opposite`?"), "{r}");
}

#[test]
fn pin_with_a_value_is_refused() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k = 1 N/m between ground and a\n\
        pin p = 5 N/m between a and b\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::bad_port"]);
    let r = rendered(&out);
    assert!(r.contains("an elastic one is a `spring`"), "{r}");
}

#[test]
fn cable_to_a_moving_support_is_not_available() {
    let out = run("mass a = 1 kg\nspring k = 1 N/m between ground and a\n\
        support base = harmonic(amplitude = 1 mm, frequency = 2 Hz)\n\
        cable c between base and a\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::not_available"]);
    insta::assert_snapshot!("cable_to_support", rendered(&out));
}

#[test]
fn a_tie_that_repeats_another_is_a_warning() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k = 1 N/m between ground and a\n\
        pin p between a and b\npin q between b and a\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::redundant_tie"]);
    assert_eq!(warnings(&out), ["vib::model::redundant_tie"]);
    assert_eq!(exit(&out), 0);
    insta::assert_snapshot!("redundant_tie", rendered(&out));
}

#[test]
fn rolling_disk_needs_its_radius() {
    let out = run("disk W { mass = 2 kg, motion = rolling }\nspring k = 1 N/m between ground and W\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::missing"]);
    insta::assert_snapshot!("rolling_disk_radius", rendered(&out));
}

#[test]
fn mass_on_a_turning_disk_asks_for_a_motion() {
    let out = run("disk W = 1 kg*m^2 { mass = 2 kg }\nspring k = 1 N*m/rad between ground and W\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::missing"]);
    let r = rendered(&out);
    assert!(r.contains("motion = free"), "{r}");
}

#[test]
fn free_disk_bare_name_is_ambiguous() {
    let out = run(
        "disk P = 0.01 kg*m^2 { mass = 1 kg, radius = 0.1 m, motion = free }\n\
        spring k = 1 N/m between ground and P\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::bad_port"]);
    let r = rendered(&out);
    assert!(r.contains("`P.x`"), "{r}");
}

#[test]
fn beam_spring_point_on_a_support_cannot_move() {
    let out = run("mass a = 1 kg\nbeam_spring B { EI = 1 N*m^2, length = 1 m, ends = simply_supported, points = [a], at = [0 m] }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::bad_port"]);
    insta::assert_snapshot!("beam_spring_on_support", rendered(&out));
}

#[test]
fn beam_spring_needs_one_position_per_point() {
    let out = run("mass a = 1 kg\nmass b = 1 kg\nbeam_spring B { EI = 1 N*m^2, length = 1 m, ends = fixed_fixed, points = [a, b], at = [0.5 m] }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::missing"]);
    insta::assert_snapshot!("beam_spring_positions", rendered(&out));
}

#[test]
fn beam_spring_wrong_ends_word_and_non_port_point() {
    let out = run("let z = 3 kg\nmass a = 1 kg\nbeam_spring B { EI = 1 N*m^2, length = 1 m, ends = clamped, points = [a], at = [0.5 m] }\n\
        beam_spring C { EI = 1 N*m^2, length = 1 m, ends = cantilever, points = [z], at = [0.5 m] }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::argument", "vib::eval::argument"]);
    let r = rendered(&out);
    assert!(
        r.contains("cantilever, simply_supported, fixed_fixed, fixed_pinned"),
        "{r}"
    );
    assert!(r.contains("a port is expected here"), "{r}");
}

#[test]
fn beam_spring_outside_the_beam() {
    let out = run("mass a = 1 kg\nbeam_spring B { EI = 1 N*m^2, length = 1 m, ends = cantilever, points = [a], at = [1.5 m] }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::outside_bar"]);
}

#[test]
fn initial_on_a_coordinate_a_cable_eliminates_names_the_cable() {
    let out = run(
        "disk P = 0.1 kg*m^2 { radius = 0.1 m }\nmass block = 10 kg\n\
        cable c between P@-0.1 m and block\nspring k = 1 kN/m between ground and P.rim\n\
        initial block { displacement = 1 mm }\nanalysis transient { until = 1 s }\n",
    );
    assert_eq!(codes(&out), ["vib::model::initial_on_eliminated"]);
    let r = rendered(&out);
    assert!(r.contains("which `cable c` eliminates"), "{r}");
    insta::assert_snapshot!("initial_on_tie_eliminated", r);
}

#[test]
fn an_element_named_g_says_g_is_gravity() {
    let out = run("mass g = 1 kg\nspring k = 1 N/m between ground and g\nanalysis modes\n");
    assert_eq!(codes(&out)[0], "vib::eval::builtin");
    let r = rendered(&out);
    assert!(
        r.contains("an element cannot be named `g`: in expressions it is gravity"),
        "{r}"
    );
}

#[test]
fn a_classical_method_count_is_capped() {
    let out = run("disk J1 = 1 kg*m^2\ndisk J2 = 2 kg*m^2\nspring s = 100 N*m/rad between J1 and J2\n\
        spring g1 = 50 N*m/rad between ground and J1\nanalysis modes { method = holzer, points = 1e12 }\n");
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert!(rendered(&out).contains("at most 1,000,000"));
}

#[test]
fn min_with_no_argument_says_one_or_more() {
    let out = run("let a = min()\nshow a\n");
    assert_eq!(codes(&out), ["vib::eval::argument"]);
    assert!(rendered(&out).contains("`min` takes 1 or more arguments"));
}

#[test]
fn friction_ignored_names_each_analysis_kind_once() {
    let out = run("mass m = 10 kg\nspring k = 1000 N/m between ground and m\n\
        friction f { force = 1 N } between ground and m\nanalysis modes\nanalysis static\nanalysis modes \"two\"\n");
    assert_eq!(warnings(&out), ["vib::analysis::friction_ignored"]);
    assert!(
        rendered(&out).contains("`analysis modes, static` leave `f` out"),
        "{}",
        rendered(&out)
    );
}

#[test]
fn spectrum_and_holzer_options_are_checked_not_ignored() {
    // A wrong unit or a huge count was read as the default (or allocated without end).
    let out = run(&format!(
        "{SDOF}force F = half_sine(amplitude = 1 N, duration = 0.1 s) on m\n\
         analysis spectrum {{ pulse = F, points = 1e12 }}\n"
    ));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert!(rendered(&out).contains("`points` is at most 1,000,000"));
    let out = run(&format!(
        "{SDOF}force F = half_sine(amplitude = 1 N, duration = 0.1 s) on m\n\
         analysis spectrum {{ pulse = F, from = 0.1 s }}\n"
    ));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert!(rendered(&out).contains("`from` is a ratio t0/Tn"));
    let out = run("disk J1 = 1 kg*m^2\ndisk J2 = 2 kg*m^2\nspring s = 100 N*m/rad between J1 and J2\n\
        spring g1 = 50 N*m/rad between ground and J1\nanalysis modes { method = holzer, to = 5 kg }\n");
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert!(rendered(&out).contains("`to` is a frequency"));
}

// ------------------------------------------------------------------ issue 17: no silent wrong number

/// A negative friction coefficient, force, static value or normal force would push along
/// the sliding velocity and feed energy in (a free "decay" that grows); a negative force
/// was silently made positive. Each is an error at its value.
#[test]
fn negative_friction_values_are_errors() {
    let out = run(&format!(
        "{SDOF}friction f1 {{ mu = -0.1 }} between ground and m\n\
         friction f2 {{ force = -1 N }} between ground and m\n\
         friction f3 {{ force = 1 N, static = -2 N }} between ground and m\n\
         friction f4 {{ mu = 0.1, normal = -3 N }} between ground and m\n\
         analysis transient {{ until = 1 s }}\n"
    ));
    assert_eq!(
        codes(&out),
        [
            "vib::model::negative_friction",
            "vib::model::negative_friction",
            "vib::model::negative_friction",
            "vib::model::negative_friction"
        ]
    );
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("negative_friction", rendered(&out));
}

/// Two `initial` statements on one coordinate merge; one key given twice is an error at
/// both values (the later one used to replace the whole earlier statement).
#[test]
fn an_initial_key_given_twice_is_an_error() {
    let out = run(&format!(
        "{SDOF}initial m {{ displacement = 1 mm }}\ninitial m {{ velocity = 1 m/s }}\n\
         initial m {{ displacement = 2 mm }}\nanalysis transient {{ until = 1 s }}\n"
    ));
    assert_eq!(codes(&out), ["vib::model::duplicate_initial"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(
        r.contains("first displacement") && r.contains("second displacement"),
        "{r}"
    );
    insta::assert_snapshot!("duplicate_initial", r);
}

/// A tie with both ends on one body relates that body to itself: `gear between J and J`
/// locked J (theta = -theta / n), `pin between AB@0 m and AB@1 m` locks a bar's rotation.
#[test]
fn a_tie_of_a_body_to_itself_is_an_error() {
    let out = run(
        "disk J = 1 kg*m^2\nspring k = 1 N*m/rad between ground and J\n\
        gear mesh between J and J\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::self_tie"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("self_tie", rendered(&out));
    let out = run("bar AB { mass = 1 kg, length = 2 m }\n\
        spring k = 1 N/m between ground and AB@0 m\n\
        pin p between AB@0 m and AB@1 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::self_tie"]);
}

/// `constrain b = 2*a` with `pin p between a and b` leaves 2a = a: a = b = 0, the system
/// is locked and the report said "0 coordinates". The error names the pin and, by a
/// second label, the constraint it contradicts.
#[test]
fn a_tie_that_locks_the_system_names_the_ties() {
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k = 1 N/m between ground and a\n\
        constrain b = 2*a\npin p between a and b\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::locked"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("with `constrain b`"), "{r}");
    insta::assert_snapshot!("locked_by_a_tie", r);
    // Two ties that contradict: b = a, then b = -a / 1 through a gear: a = 0.
    let out = run("disk a = 1 kg*m^2\ndisk b = 1 kg*m^2\nspring k = 1 N*m/rad between ground and a\n\
        gear g1 between a and b { ratio = 1, sense = same }\ngear g2 between a and b { ratio = 1 }\n\
        analysis modes\n");
    assert_eq!(codes(&out), ["vib::model::locked"]);
    assert!(
        rendered(&out).contains("with `gear g1`"),
        "{}",
        rendered(&out)
    );
    // A `constrain` whose terms cancel holds its coordinate at zero.
    let out = run(
        "mass a = 1 kg\nmass b = 1 kg\nspring k = 1 N/m between ground and a\n\
        spring k2 = 1 N/m between a and b\nconstrain b = a - a\nanalysis modes\n",
    );
    assert_eq!(codes(&out), ["vib::model::locked"]);
}

/// A pendulum hung from itself, or two hung from each other, have no pivot: each one's
/// pivot was read as fixed. One error per cycle, at the first pendulum written, and no
/// cascade (`no_inertia`).
#[test]
fn pendulums_hung_in_a_cycle_are_an_error() {
    let out = run("pendulum p { mass = 1 kg, length = 1 m } at p@0.5 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::pendulum_cycle"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("pendulum_hung_from_itself", rendered(&out));
    let out = run("pendulum p { mass = 1 kg, length = 1 m } at q@0.5 m\n\
        pendulum q { mass = 1 kg, length = 1 m } at p@1 m\n\
        pendulum r { mass = 1 kg, length = 1 m } at q@1 m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::model::pendulum_cycle"]);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`p` -> `q` -> `p`"), "{r}");
    insta::assert_snapshot!("pendulums_hung_from_each_other", r);
}

/// A pendulum's angle swings horizontally; its weight acts on it through the gravity
/// stiffness. Listing it in `gravity along` would add a second, wrong, gravity load.
#[test]
fn gravity_along_a_pendulum_angle_is_an_error() {
    let out = run("mass block = 1 kg\nspring k = 100 N/m between ground and block\n\
        pendulum p { mass = 1 kg, length = 1 m } at block\ngravity along block, p\nanalysis static\n");
    assert_eq!(codes(&out), ["vib::model::bad_port"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("gravity_along_pendulum", rendered(&out));
}

/// A point of a pendulum hung from a vertically moving block moves with the block
/// vertically and swings horizontally: a spring there would act along the sum of the two,
/// which is no line. Refused at the port.
#[test]
fn a_spring_on_a_pendulum_with_a_vertical_pivot_is_not_available() {
    let out = run(
        "mass block = 1 kg\nspring k = 100 N/m between ground and block\n\
        pendulum p { mass = 1 kg, length = 1 m } at block\n\
        spring s = 10 N/m between ground and p@1 m\ngravity along block\nanalysis static\n",
    );
    assert_eq!(codes(&out), ["vib::model::not_available"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("pendulum_point_on_vertical_pivot", rendered(&out));
}

#[test]
fn eval_not_finite_an_overflowing_mass() {
    // 1e200 kg * 1e200 was an infinite mass, reported as "condensed (massless)".
    let out =
        run("mass m = 1e200 kg * 1e200\nspring k = 1 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::not_finite"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(
        r.contains("overflows: beyond about 1.8e308 in SI units"),
        "{r}"
    );
    insta::assert_snapshot!("eval_not_finite_mass", r);
}

#[test]
fn eval_not_finite_at_the_expression_where_it_arises() {
    // The product overflows, not the sum around it nor the literal in it.
    let out = run("mass m = 1 kg\nlet k0 = 1e308 N/m\nspring k = (k0 * 10 + 1 N/m) between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::not_finite"]);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("`k0*10` is not a finite number"), "{r}");
    insta::assert_snapshot!("eval_not_finite_spring", r);
}

#[test]
fn eval_not_finite_in_radians_and_in_a_time_function() {
    // 1e308 Hz is finite in cycles but 6.3e308 rad/s where it binds.
    let out = run(&format!(
        "{SDOF}force F = harmonic(1 N, 1e308 Hz) on m\nanalysis harmonic\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::not_finite"]);
    assert!(
        rendered(&out).contains("overflows in radians"),
        "{}",
        rendered(&out)
    );
    // A constant factor times a time function's amplitude.
    let out = run(&format!(
        "{SDOF}force F = 1e200 * harmonic(1e200 N, 5 rad/s) on m\nanalysis harmonic\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::not_finite"]);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_not_finite_signal", rendered(&out));
}

#[test]
fn eval_domain_a_negative_quantity_to_a_fractional_power() {
    // (-4 m^2)^(1/2) was NaN m, silently.
    let out = run("let a = (-4 m^2)^(1/2)\nshow a\n");
    assert_eq!(codes(&out), ["vib::eval::domain"]);
    assert_eq!(exit(&out), 1);
    assert!(rendered(&out).contains("a negative quantity to a fractional power"));
}

#[test]
fn eval_domain_zero_gravity_for_a_mass_given_by_weight() {
    // m = W/g with g = 0 printed "= inf kg".
    let out = run("let g = 0 m/s^2\nmass m { weight = 10 N }\nspring k = 1 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::domain"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_zero_gravity_weight", rendered(&out));
    // Without a weight, g = 0 is a model without gravity and stays allowed.
    let out = run(
        "let g = 0 m/s^2\nmass m = 1 kg\nspring k = 1 N/m between ground and m\nanalysis modes\n",
    );
    assert_eq!(codes(&out), NONE);
}

#[test]
fn modes_an_eigen_solution_that_overflows_is_an_error() {
    // 1e300 N/m on 1e-300 kg: every value is finite, w^2 = 1e600 is not; it printed inf.
    let out =
        run("mass m = 1e-300 kg\nspring k = 1e300 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::analysis::failed"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("modes_not_finite", rendered(&out));
}

#[test]
fn eval_negative_modal_zeta() {
    // zeta = -5 % printed e^(--0.5000 t).
    let out = run(&format!(
        "{SDOF}damping {{ zeta = -5 % }}\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::negative"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("write `5 %`"), "{r}");
    insta::assert_snapshot!("eval_negative_zeta", r);
    // In a per-mode list the label is on the negative value.
    let out = run("mass a = 1 kg\nmass b = 1 kg\nspring k1 = 1 N/m between ground and a\nspring k2 = 1 N/m between a and b\ndamping { zeta = [0.02, -0.1] }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::negative"]);
    insta::assert_snapshot!("eval_negative_zeta_list", rendered(&out));
}

#[test]
fn eval_negative_rayleigh_coefficients() {
    let out = run(&format!(
        "{SDOF}damping {{ alpha = 0.1 1/s, beta = -1e-3 s }}\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::negative"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("eval_negative_rayleigh_beta", rendered(&out));
    let out = run(&format!(
        "{SDOF}damping {{ alpha = -0.1 1/s }}\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::negative"]);
    assert!(rendered(&out).contains("Rayleigh `alpha` is negative"));
}

#[test]
fn spectrum_negative_zeta_is_an_option_error() {
    let out = run(&format!(
        "{SDOF}force F = rectangular(amplitude = 1 N, duration = 0.12 s) on m\n\
         analysis spectrum {{ pulse = F, zeta = [0, -0.1] }}\n"
    ));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("spectrum_negative_zeta", rendered(&out));
    // A ratio with a unit was read as its number.
    let out = run(&format!(
        "{SDOF}force F = rectangular(amplitude = 1 N, duration = 0.12 s) on m\n\
         analysis spectrum {{ pulse = F, zeta = [0.1 s] }}\n"
    ));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert!(rendered(&out).contains("damping ratios (plain numbers)"));
}

#[test]
fn eval_negative_harmonic_frequency() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(1 N, -5 rad/s) on m\nanalysis harmonic\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::negative"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("write `5 rad/s`"), "{r}");
    insta::assert_snapshot!("eval_negative_frequency", r);
}

#[test]
fn frf_negative_frequency_bound_is_an_option_error() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(1 N, 5 rad/s) on m\n\
         analysis frf {{ input = F, output = m, from = -1 rad/s, to = 10 rad/s }}\n"
    ));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert!(rendered(&out).contains("`from` is a frequency, 0 or more"));
}

#[test]
fn eval_negative_expect_tolerance() {
    let out = run(&format!(
        "{SDOF}analysis modes\nexpect modes.frequency[1] = 3.162 rad/s within -1 %\n"
    ));
    assert_eq!(codes(&out), ["vib::eval::negative"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    let r = rendered(&out);
    assert!(r.contains("write `within 1 %`"), "{r}");
    insta::assert_snapshot!("eval_negative_tolerance", r);
}

#[test]
fn modes_an_eigen_solution_that_underflows_is_an_error() {
    // 1e-300 N/m on 1e300 kg: w^2 = 1e-600 underflows to 0, which printed as a computed w = 0.
    let out =
        run("mass m = 1e300 kg\nspring k = 1e-300 N/m between ground and m\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::analysis::failed"]);
    assert_eq!(warnings(&out), NONE);
    assert_eq!(exit(&out), 1);
    insta::assert_snapshot!("modes_underflow", rendered(&out));
}

/// `analysis harmonic { frequency = -5 rad/s }` was solved at -5 rad/s (the same amplitude,
/// a phase that means nothing); it is an option error now.
#[test]
fn harmonic_negative_frequency_is_refused() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(1 N, 5 rad/s) on m\nanalysis harmonic {{ frequency = -5 rad/s }}\n"
    ));
    assert_eq!(codes(&out), ["vib::analysis::option"]);
    assert_eq!(exit(&out), 1);
    assert!(rendered(&out).contains("positive frequency"));
}

/// `let g = -9.81 m/s^2` turned every weight and pendulum stiffness around (a pendulum
/// "hanging" upside down reported as stable); g is a size, its direction `gravity along`.
#[test]
fn eval_negative_g_is_refused() {
    let out =
        run("let g = -9.81 m/s^2\npendulum p { mass = 1 kg, length = 1 m }\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::eval::domain"]);
    assert_eq!(exit(&out), 1);
    assert!(rendered(&out).contains("not negative"));
}

#[test]
fn a_number_for_a_word_option_is_an_error_not_the_default() {
    // `hold = 3` once ran with the linear hold, and `trace = 2` on a plain `modes` was
    // ignored: every word option is checked against its analysis's schema before it runs.
    let base = "mass m = 1 kg\nspring k = 100 N/m between ground and m\ninitial m { displacement = 1 mm }\n";
    for (analysis, key) in [
        ("analysis transient { until = 1 s, hold = 3 }", "hold"),
        ("analysis transient { until = 1 s, method = 1 }", "method"),
        ("analysis modes { trace = 2 }", "trace"),
        ("let s = 2\nanalysis modes { trace = s }", "trace"),
    ] {
        let out = run(&format!("{base}{analysis}\n"));
        assert_eq!(codes(&out), ["vib::analysis::option"], "{analysis}");
        assert_eq!(exit(&out), 1, "{analysis}");
        let r = rendered(&out);
        assert!(r.contains(&format!("`{key}` is one of")), "{r}");
    }
    let out = run(&format!(
        "{base}analysis transient {{ until = 1 s, hold = 3 }}\n"
    ));
    insta::assert_snapshot!("analysis_word_option_given_a_number", rendered(&out));
}

// ------------------------------------------------------------------ issue 15: what a new user hit

/// Run a file through the real binary, as a user would.
fn vib_cli(args: &[&str], file: &[u8]) -> (i32, String, String) {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("vib-diag-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("f.vib");
    std::fs::write(&path, file).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vib"))
        .args(args)
        .arg(&path)
        .env("VIB_NO_PROGRESS", "1")
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let path = path.display().to_string();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).replace(&path, "f.vib"),
        String::from_utf8_lossy(&out.stderr).replace(&path, "f.vib"),
    )
}

#[test]
fn set_errors_point_at_the_command_line_not_past_the_file() {
    let src =
        "let mu = 0.1\nmass m = 1 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n";
    for (name, value, code) in [
        ("nosuch", "1", "vib::eval::unknown_override"),
        ("mu", "(0.1", "vib::syntax::unclosed"),
        ("g", "abc", "vib::eval::unknown_name"),
        ("mu", "1e999", "vib::syntax::bad_number"),
    ] {
        let out = run_set(src, &[(name, value)]);
        assert_eq!(codes(&out), [code]);
        let r = rendered(&out);
        assert!(r.contains("[--set:1:"), "{r}");
        assert!(r.contains(&format!(" 1 │ {name}={value}\n")), "{r}");
        assert!(
            !r.contains("let "),
            "the file's text or an invented line shown:\n{r}"
        );
        let code = code.rsplit("::").next().unwrap_or(code);
        insta::assert_snapshot!(format!("set_points_at_command_line_{name}_{code}"), r);
    }
}

#[test]
fn set_twice_or_with_a_line_break_is_a_usage_error() {
    let src = b"let mu = 0.1\nmass m = 1 kg\nspring k = 10 N/m between ground and m\n";
    let (code, _, err) = vib_cli(&["run", "--set", "mu=0.2", "--set", "mu=0.3"], src);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`mu` is given twice"), "{err}");
    let (code, _, err) = vib_cli(&["run", "--set", "mu=0.2\n+ 1"], src);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("line break"), "{err}");
}

#[test]
fn a_diagnostic_on_a_huge_line_shows_a_window() {
    let src = format!(
        "mass m = 1 kg\nlet x = {} 1 kg kg\nspring k = 10 N/m between ground and m\n",
        "1 kg + ".repeat(150_000)
    );
    let out = run(&src);
    assert_eq!(codes(&out), ["vib::syntax::unexpected"]);
    let r = rendered(&out);
    assert!(r.len() < 2_000, "{} bytes rendered", r.len());
    // The column is the file's, not the window's.
    assert!(r.contains("[model.vib:2:1050015]"), "{r}");
    insta::assert_snapshot!("huge_line_window", r);
}

#[test]
fn a_flat_sum_is_long_not_deep() {
    let sum = vec!["1 g"; 201].join(" + ");
    let out = run(&format!(
        "mass m = {sum}\nspring k = 10 N/m between ground and m\nanalysis modes\n"
    ));
    assert_eq!(codes(&out), NONE);
    assert_eq!(exit(&out), 0);
    // Too long is said as too long.
    let sum = vec!["1 g"; 1_001].join(" + ");
    let out = run(&format!(
        "mass m = {sum}\nspring k = 10 N/m between ground and m\n"
    ));
    assert_eq!(codes(&out), ["vib::syntax::too_long"]);
    assert!(rendered(&out).contains("more than 1000 terms"));
}

#[test]
fn a_byte_that_is_not_utf8_is_located() {
    let (code, _, err) = vib_cli(
        &["run"],
        b"mass m = 1 kg\n# caf\xe9 au lait\nspring k = 10 N/m between ground and m\n",
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("vib::syntax::not_utf8"), "{err}");
    assert!(err.contains("[f.vib:2:6]"), "{err}");
    insta::assert_snapshot!("not_utf8_located", err);
}

#[test]
fn a_byte_order_mark_is_accepted() {
    let (code, out, err) = vib_cli(
        &["run"],
        b"\xef\xbb\xbfmass m = 1 kg\nspring k = 10 N/m between ground and m\nanalysis modes\n",
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("== modes =="), "{out}");
}

#[test]
fn vib_test_says_why_a_file_failed_names_a_missing_one_and_says_no_expects() {
    let dir = std::env::temp_dir().join(format!("vib-test-cmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.vib");
    std::fs::write(
        &bad,
        "mass m = 0 kg\nspring k = 10 N/m between ground and m\nanalysis modes\nexpect modes.frequency[1] = 1 rad/s\n",
    )
    .unwrap();
    let none = dir.join("none.vib");
    std::fs::write(&none, format!("{SDOF}analysis modes\n")).unwrap();
    let missing = dir.join("missing.vib");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_vib"))
        .arg("test")
        .args([&bad, &none, &missing])
        .env("VIB_NO_PROGRESS", "1")
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains(
            "bad.vib: 1 error before any expect could be checked: a mass must be positive"
        ),
        "{text}"
    );
    assert!(text.contains("none.vib: no expects"), "{text}");
    assert!(
        text.contains("FAIL ") && text.contains("missing.vib: cannot be read"),
        "{text}"
    );
    assert!(text.contains("vib test: 1 passed, 2 failed"), "{text}");
}

#[test]
fn a_torsional_transmitted_force_is_a_moment_in_the_text_report() {
    let out = run("disk d = 1 kg*m^2\nspring s = 100 N*m/rad between ground and d\nmoment M = step(amplitude = 1 N*m, start = 0 s) on d\nanalysis transient { until = 1 s }\n");
    let text = vib::report::text::render(&out);
    assert!(
        text.contains("peak force into ground and supports: 2.000 N*m"),
        "{text}"
    );
}

#[test]
fn a_message_about_an_expression_in_t_reads_as_english() {
    let out = run("let a = t * 1 kg\nmass m = a\nspring k = 10 N/m between ground and m\n");
    let r = rendered(&out);
    assert!(
        r.contains("found an expression in t (a time function)"),
        "{r}"
    );
    assert!(!r.contains("a expression"), "{r}");
}

#[test]
fn a_gear_ratio_of_zero_is_a_ratio_error() {
    let out = run("disk a = 1 kg*m^2\ndisk b = 1 kg*m^2\nspring s = 10 N*m/rad between ground and a\ngear mesh between a and b { ratio = 0 }\n");
    assert_eq!(codes(&out), ["vib::model::non_positive_ratio"]);
    assert!(!rendered(&out).contains("inertia"));
}

#[test]
fn an_undamped_resonance_is_marked_untrusted() {
    let out = run(&format!(
        "{SDOF}force F = harmonic(amplitude = 1 N, frequency = sqrt(10) * 1 rad/s) on m\nanalysis harmonic\n"
    ));
    assert!(out.untrusted());
    assert_eq!(exit(&out), 3);
}

#[test]
fn massless_nodes_held_only_by_each_other_are_unheld() {
    let out = run("mass m = 1 kg\nnode a\nnode b\nspring k = 10 N/m between ground and m\nspring k1 = 10 N/m between a and b\nspring k2 = 10 N/m between b and a\nanalysis modes\n");
    assert_eq!(codes(&out), ["vib::assembly::unheld_massless"]);
    // A massless node between a stiff and a soft spring (ratio 1e12) is held.
    let out = run("mass m = 1 kg\nnode a\nnode b\nspring k = 1e12 N/m between ground and a\nspring k1 = 1 N/m between a and b\nspring k2 = 1e12 N/m between b and m\nanalysis modes\n");
    assert_eq!(out.errors(), 0, "{}", rendered(&out));
}

#[test]
fn a_brace_storm_gets_no_help_about_a_block_on_the_next_line() {
    let r = rendered(&run("{{{{}}}}\n"));
    assert!(!r.contains("own line"), "{r}");
    assert!(r.contains("a statement starts with a word"), "{r}");
    // A real block put on the next line keeps its help.
    let r = rendered(&run(&format!("{SDOF}analysis modes\n{{ count = 1 }}\n")));
    assert!(r.contains("opens on its statement's own line"), "{r}");
}
