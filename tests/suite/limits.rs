//! Limits that protect the process, not the model: deep inputs give diagnostics on any
//! thread, never a stack overflow.

use vib::driver::{run_source, Options};

/// A chain of `n` lets, each referring to the next one written (so evaluating the first
/// in file order needs all the others first): an on-demand evaluator recurses n deep.
fn let_chain(n: usize) -> String {
    let mut s = String::new();
    for i in 0..n - 1 {
        s += &format!("let a{i} = a{} + 0 kg\n", i + 1);
    }
    s += &format!("let a{} = 1 kg\n", n - 1);
    s += "mass m = a0\nspring k = 1 N/m between ground and m\nanalysis modes\n";
    s
}

#[test]
fn a_long_let_chain_on_an_ordinary_thread_is_not_a_stack_overflow() {
    // 2 MiB is the default stack of a spawned thread (and of a test's thread).
    let src = let_chain(100_000);
    let h = std::thread::Builder::new()
        .stack_size(2 * 1024 * 1024)
        .spawn(move || {
            let out = run_source("t.vib", &src, None, &Options::default());
            out.items.iter().map(|i| i.code.clone()).collect::<Vec<_>>()
        })
        .expect("spawn");
    let codes = h.join().expect("the evaluation overflowed its stack");
    // One diagnostic for the chain, however many of its lets start it again.
    assert_eq!(codes, ["vib::eval::too_deep"]);
}

#[test]
fn a_chain_within_the_limit_evaluates_on_an_ordinary_thread() {
    let src = let_chain(1_500);
    let h = std::thread::Builder::new()
        .stack_size(2 * 1024 * 1024)
        .spawn(move || {
            let out = run_source("t.vib", &src, None, &Options::default());
            (out.errors(), out.runs.len())
        })
        .expect("spawn");
    let (errors, runs) = h.join().expect("the evaluation overflowed its stack");
    assert_eq!((errors, runs), (0, 1));
}

/// A chain of `links` lets, each `body(next)`: the expression shapes whose evaluation
/// recurses deepest per level.
fn shaped_chain(links: usize, body: impl Fn(&str) -> String) -> String {
    let mut s = String::new();
    for i in 0..links - 1 {
        s += &format!("let a{i} = {}\n", body(&format!("a{}", i + 1)));
    }
    s += &format!("let a{} = 1\n", links - 1);
    s += "mass m = a0 * 1 kg\nspring k = 1 N/m between ground and m\nanalysis modes\n";
    s
}

#[test]
fn long_expressions_through_a_let_chain_are_a_diagnostic_not_a_stack_overflow() {
    // Each shape at 2,000 links nests far more than limits::MAX_EVAL_DEPTH levels: a long
    // sum with the next let innermost, nested function calls, nested negations, a product
    // of powers. The evaluation must stop at the limit with one diagnostic in every case,
    // in a debug build too, where frames are largest.
    type Shape = Box<dyn Fn(&str) -> String>;
    let shapes: Vec<(&str, Shape)> = vec![
        ("sum", Box::new(|n| format!("{n}{}", " + 1".repeat(199)))),
        (
            "calls",
            Box::new(|n| format!("{}{n}{}", "abs(".repeat(60), ")".repeat(60))),
        ),
        (
            "negations",
            Box::new(|n| format!("{}{n}{}", "-(".repeat(60), ")".repeat(60))),
        ),
        (
            "powers",
            Box::new(|n| format!("{n}{}", " * 1^1".repeat(100))),
        ),
    ];
    for (what, body) in shapes {
        let out = run_source(
            "t.vib",
            &shaped_chain(2_000, body),
            None,
            &Options::default(),
        );
        let codes: Vec<String> = out.items.iter().map(|i| i.code.clone()).collect();
        assert_eq!(codes, ["vib::eval::too_deep"], "{what}");
    }
}
