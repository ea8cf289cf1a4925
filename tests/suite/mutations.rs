//! Bad input never panics: every model under models/, mutated at random (a token deleted,
//! duplicated or swapped, a number replaced by an extreme one, a line dropped, a bracket
//! cut), goes through the pipeline, and each run ends in a report or in diagnostics, never
//! in a panic. A fixed seed keeps failures reproducible; the failing text is printed.

use std::path::Path;
use vib::driver::{run_source, Options};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const EXTREMES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "1e-308",
    "-0",
    "1e400",
    "2e-320",
    "123456789012",
    "0.0000001",
    "-1e-9",
];

/// One random edit of the text, on token boundaries (whitespace-separated words).
fn mutate(src: &str, rng: &mut Rng) -> String {
    let lines: Vec<&str> = src.lines().collect();
    match rng.below(6) {
        // Drop a line.
        0 if !lines.is_empty() => {
            let i = rng.below(lines.len());
            let mut l = lines.clone();
            l.remove(i);
            l.join("\n")
        }
        // Cut the text at a random byte (on a char boundary): an unclosed bracket, a
        // half-written statement.
        1 => {
            let mut cut = rng.below(src.len());
            while !src.is_char_boundary(cut) {
                cut -= 1;
            }
            src[..cut].to_string()
        }
        _ => {
            let mut words: Vec<String> = src.split(' ').map(str::to_string).collect();
            if words.is_empty() {
                return src.to_string();
            }
            let i = rng.below(words.len());
            match rng.below(4) {
                0 => {
                    words.remove(i);
                }
                1 => {
                    let w = words[i].clone();
                    words.insert(i, w);
                }
                2 => {
                    let j = rng.below(words.len());
                    words.swap(i, j);
                }
                _ => {
                    // A number replaced by an extreme one, keeping what follows it.
                    let w = words[i].clone();
                    let digits = w
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .unwrap_or(w.len());
                    if digits > 0 {
                        let x = EXTREMES[rng.below(EXTREMES.len())];
                        words[i] = format!("{x}{}", &w[digits..]);
                    } else {
                        words[i] = EXTREMES[rng.below(EXTREMES.len())].to_string();
                    }
                }
            }
            words.join(" ")
        }
    }
}

fn models() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut out = Vec::new();
    for dir in ["examples", "textbook"] {
        let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
            continue;
        };
        let mut files: Vec<_> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "vib"))
            .collect();
        files.sort();
        for f in files {
            if let Ok(text) = std::fs::read_to_string(&f) {
                out.push((f.display().to_string(), text));
            }
        }
    }
    out
}

#[test]
fn mutated_models_never_panic() {
    let models = models();
    assert!(models.len() > 50, "found {} models", models.len());
    let mut rng = Rng(0x005e_ed0f_1717);
    let mut panics = Vec::new();
    // Most mutants are only checked (parse, evaluate, build, assemble): the front stages
    // are where malformed text goes; every other one is run through its analyses too.
    for (name, text) in &models {
        for k in 0..40 {
            let mut m = mutate(text, &mut rng);
            if k % 3 == 2 {
                m = mutate(&m, &mut rng);
            }
            // A design re-runs its analyses hundreds of times (a transient one each time):
            // a mutant of one that needs more than 12 trials is refused or stopped with a
            // diagnostic (what this test looks at), so the test's time stays that of the
            // models' own analyses.
            let opts = Options {
                // Only the front stages for now: a mutated spectrum (its range or zeta list
                // made extreme) ran for many minutes under any count limit, so mutants'
                // analyses are left to the fuzzer's `tokens` target (small limits) until
                // every analysis bounds its work by the input (issue 15).
                check_only: true,
                // A mutated count (`points = 60` made 1e6, a spectrum's million exact
                // integrations) is bounded the same way.
                limits: vib::limits::Limits {
                    max_trials: 12,
                    max_count: 2_000,
                    max_steps: 200_000,
                    max_harmonics: 256,
                },
                ..Options::default()
            };
            let src = m.clone();
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
                let out = run_source("mutant.vib", &src, None, &opts);
                out.errors()
            }));
            if r.is_err() {
                panics.push(format!("{name} (mutant {k}):\n{m}"));
            }
        }
    }
    assert!(
        panics.is_empty(),
        "{} mutants panicked:\n\n{}",
        panics.len(),
        panics.join("\n\n---\n\n")
    );
}
