//! The limits that keep a run inside the machine, in one place: how deep the input may
//! nest, how large a dense system may be, how many steps a run may take, and the stack the
//! pipeline runs on. Each is a diagnostic when exceeded, never a crash.

/// Brackets nested deeper than this are `vib::syntax::nesting_too_deep`.
pub const MAX_NESTING: usize = 64;

/// Expressions nested deeper than this are a syntax error (the parser recurses per level).
pub const MAX_EXPR_DEPTH: usize = 200;

/// The most operands in one chain of operators (`1 g + 1 g + ...`): a chain is one level of
/// nesting, but the tree it becomes is as deep as it is long, and evaluation recurses over it.
pub const MAX_EXPR_TERMS: usize = 1_000;

/// `let`s (and element keys) that each need the next one evaluated first, deeper than this,
/// are `vib::eval::too_deep`: evaluation is on demand and recurses once per link.
pub const MAX_LET_DEPTH: usize = 2_000;

/// The most expressions evaluated one inside another at once, counted across the `let`s an
/// expression needs (a chain of `let`s each a long sum of the next): evaluation recurses per
/// level, and this bound, not the product of the two limits above, is what the stack holds.
pub const MAX_EVAL_DEPTH: usize = 20_000;

/// The stack the pipeline runs on (a thread of its own, so a library caller's thread size
/// does not matter): MAX_EVAL_DEPTH levels of evaluation fit in it in a debug build
/// (tests/suite/limits.rs). Reserved address space, touched only as deep as a run goes.
pub const PIPELINE_STACK: usize = 512 * 1024 * 1024;

/// The largest system the dense routes build (n x n matrices).
pub const DENSE_LIMIT: usize = 6000;

/// The most steps a transient run takes (its self-check at half the step takes twice as
/// many).
pub const MAX_STEPS: usize = 5_000_000;

/// Trial runs one design or sweep may make: each re-runs the file's analyses, so this
/// bounds a study's work (201 points x 41 range points is about 8,000; 200,000 trials of
/// a small model take about 8 s).
pub const MAX_TRIALS: usize = 200_000;

/// The work limits one run is held to, beyond the constants above: how large a count
/// (`points`, `count`, a `mode` number), how many Fourier terms of a `periodic` input, how
/// many transient steps. A run has the production values unless its caller asks for less
/// (`driver::Options::limits`): the fuzzer (`fuzz/`) runs every input under
/// `Limits::small()`, so each analysis it reaches does bounded, small work and a slow
/// input is a hang in vib, not a large request honoured. Never larger than production.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The largest count an analysis option takes (`points`, `count`, `mode`).
    pub max_count: usize,
    /// The most Fourier terms of a `periodic(shape, period, harmonics)` input.
    pub max_harmonics: usize,
    /// The most steps of a transient run (its half-step self-check takes twice as many).
    pub max_steps: usize,
    /// The most trial runs of one `design` or `sweep` (`MAX_TRIALS` in production).
    pub max_trials: usize,
}

impl Limits {
    /// What every run has unless its caller asks for less.
    pub const PRODUCTION: Limits = Limits {
        max_count: 1_000_000,
        max_harmonics: 100_000,
        max_steps: MAX_STEPS,
        max_trials: MAX_TRIALS,
    };

    /// Small limits for the fuzzer: a few hundred points or terms, 20,000 steps, 50 trial
    /// runs of a study.
    pub const fn small() -> Limits {
        Limits {
            max_count: 200,
            max_harmonics: 64,
            max_steps: 20_000,
            max_trials: 50,
        }
    }

    /// Each limit the smaller of the two: a caller can lower a limit, never raise it.
    pub fn at_most_production(self) -> Limits {
        let p = Limits::PRODUCTION;
        Limits {
            max_count: self.max_count.min(p.max_count),
            max_harmonics: self.max_harmonics.min(p.max_harmonics),
            max_steps: self.max_steps.min(p.max_steps),
            max_trials: self.max_trials.min(p.max_trials),
        }
    }
}

impl Default for Limits {
    fn default() -> Limits {
        Limits::PRODUCTION
    }
}

thread_local! {
    /// The limits of the run on this thread. The pipeline runs on a thread of its own
    /// (`driver::Session::run`), so the limits are the run's, not the process's: a test
    /// or a library caller running other models beside the fuzzer is not affected.
    static ACTIVE: std::cell::Cell<Limits> = const { std::cell::Cell::new(Limits::PRODUCTION) };
}

/// The limits of the run on this thread (production unless `with` set others).
pub fn active() -> Limits {
    ACTIVE.with(|a| a.get())
}

/// Run `f` under `limits` (capped at production) on this thread, restoring the previous
/// limits afterwards, even if `f` panics.
pub fn with<R>(limits: Limits, f: impl FnOnce() -> R) -> R {
    struct Restore(Limits);
    impl Drop for Restore {
        fn drop(&mut self) {
            ACTIVE.with(|a| a.set(self.0));
        }
    }
    let _restore = Restore(ACTIVE.with(|a| a.replace(limits.at_most_production())));
    f()
}

/// A count as the messages show it: 1000000 as 1,000,000.
pub fn grouped(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    // A comma before each digit with a multiple of three digits after it.
    let lead = digits.len() % 3;
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && i % 3 == lead {
            out.push(',');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_are_per_thread_and_never_above_production() {
        assert_eq!(active(), Limits::PRODUCTION);
        let big = Limits {
            max_count: usize::MAX,
            max_harmonics: 1,
            max_steps: usize::MAX,
            max_trials: usize::MAX,
        };
        with(big, || {
            assert_eq!(active().max_count, Limits::PRODUCTION.max_count);
            assert_eq!(active().max_harmonics, 1);
            // Another thread keeps production.
            let other = std::thread::spawn(active).join().unwrap();
            assert_eq!(other, Limits::PRODUCTION);
        });
        assert_eq!(active(), Limits::PRODUCTION);
        assert_eq!(grouped(1_000_000), "1,000,000");
        assert_eq!(grouped(200), "200");
        assert_eq!(grouped(20_000), "20,000");
    }
}
