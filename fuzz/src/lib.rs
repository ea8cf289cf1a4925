//! What both fuzz targets share: one input through the whole pipeline under small limits
//! (`check`), and the token-level mutator of the `tokens` target (`mutate`).
//!
//! A finding is only what is vib's bug: a panic, a hang or excess time (libFuzzer's
//! `-timeout`), a stack overflow, or a run that ends in `vib::internal`. A user error
//! (any other diagnostic) is the right answer to a broken file.

use vib::driver::{run_source, Options};
use vib::limits::Limits;
use vib::report;

/// Run `data` as a model: parse, evaluate, build, assemble, every analysis it asks for
/// under `Limits::small()`, its expects, then the text report, the JSON and the
/// diagnostics, as `vib run` and `vib run --format json` would print them.
pub fn check(data: &[u8]) {
    // Bytes that are not UTF-8 are located by `driver::run_file` before any stage runs;
    // their lossy text (U+FFFD in place of each bad byte) still reaches the parser.
    let text = String::from_utf8_lossy(data);
    let opts = Options {
        limits: Limits::small(),
        ..Options::default()
    };
    let out = run_source("fuzz.vib", &text, None, &opts);
    let diagnostics = report::diagnostics::render_all(&out, &report::diagnostics::Style::plain());
    if out.internal() {
        panic!("vib::internal (a bug in vib):\n{diagnostics}");
    }
    let _ = report::text::render(&out);
    let _ = report::json::render(&out);
}

/// Words of the language a mutation may put in: statements, element kinds, analyses,
/// their keys and words, functions, units, and numbers at the edges of what is
/// representable.
const WORDS: &[&str] = &[
    "let",
    "model",
    "initial",
    "analysis",
    "constrain",
    "damping",
    "gravity",
    "expect",
    "within",
    "along",
    "between",
    "and",
    "on",
    "at",
    "ground",
    "t",
    "mass",
    "spring",
    "damper",
    "bar",
    "disk",
    "pendulum",
    "gear",
    "pulley",
    "cable",
    "pin",
    "beam_spring",
    "force",
    "torque",
    "support",
    "friction",
    "modes",
    "matrices",
    "static",
    "equivalent",
    "harmonic",
    "frf",
    "transient",
    "flexibility",
    "spectrum",
    "count",
    "method",
    "points",
    "from",
    "to",
    "until",
    "step",
    "input",
    "output",
    "frequency",
    "times",
    "zeta",
    "rayleigh",
    "solver",
    "sparse",
    "dense",
    "lanczos",
    "exact",
    "newmark",
    "rk4",
    "euler",
    "modal",
    "direct",
    "stodola",
    "holzer",
    "dunkerley",
    "motion",
    "free",
    "rolling",
    "ratio",
    "teeth",
    "sense",
    "pivot",
    "length",
    "radius",
    "harmonic(",
    "periodic(",
    "step(",
    "impulse(",
    "table(",
    "series(",
    "parallel(",
    "sqrt(",
    "sin(",
    "harmonics",
    "kg",
    "m",
    "s",
    "N",
    "N/m",
    "kN/m",
    "N*m/rad",
    "rad",
    "rad/s",
    "Hz",
    "rpm",
    "deg",
    "g",
    "lb",
    "lbf",
    "in",
    "ft",
    "%",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ",",
    "=",
    "@",
    ".",
    "*",
    "/",
    "^",
    "-",
    "+",
    "\n",
    "0",
    "-0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1e-308",
    "4.9e-324",
    "1e400",
    "1e12",
    "1e-12",
    "123456789012345678901234567890",
    "0.5",
    "2",
    "3.14159",
];

/// A small deterministic generator (splitmix64), seeded by libFuzzer's seed so a
/// mutation can be replayed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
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

/// The text cut into tokens: runs of word characters (names, numbers with their
/// exponents), runs of blanks, and single other characters. Concatenated they give the
/// text back, so a mutation changes only what it means to.
fn tokens(text: &str) -> Vec<&str> {
    let word = |c: char| c.is_alphanumeric() || c == '_' || c == '.';
    let mut out = Vec::new();
    let mut start = 0;
    let mut prev: Option<u8> = None;
    for (i, c) in text.char_indices() {
        let class = if word(c) {
            0
        } else if c == ' ' || c == '\t' {
            1
        } else {
            2
        };
        // A sign after an exponent's `e` stays in the number (`1e-9`).
        let exponent_sign = (c == '-' || c == '+')
            && prev == Some(0)
            && text[start..i].ends_with(['e', 'E'])
            && text[start..i].starts_with(|d: char| d.is_ascii_digit());
        let class = if exponent_sign { 0 } else { class };
        if prev.is_some() && (prev != Some(class) || class == 2) {
            out.push(&text[start..i]);
            start = i;
        }
        prev = Some(class);
    }
    if start < text.len() {
        out.push(&text[start..]);
    }
    out
}

/// One token-level mutation of `text`.
fn mutate_text(text: &str, rng: &mut Rng) -> String {
    let toks = tokens(text);
    if toks.is_empty() {
        return WORDS[rng.below(WORDS.len())].to_string();
    }
    let mut t: Vec<String> = toks.iter().map(|s| s.to_string()).collect();
    let i = rng.below(t.len());
    match rng.below(9) {
        // Drop a token.
        0 => {
            t.remove(i);
        }
        // Duplicate one.
        1 => {
            let w = t[i].clone();
            t.insert(i, w);
        }
        // Swap two.
        2 => {
            let j = rng.below(t.len());
            t.swap(i, j);
        }
        // A token of the same text put elsewhere (a name used where another was).
        3 => {
            let j = rng.below(t.len());
            t[i] = t[j].clone();
        }
        // A word of the language in place of a token, or before it.
        4 | 5 => {
            let w = WORDS[rng.below(WORDS.len())].to_string();
            if rng.below(2) == 0 {
                t[i] = w;
            } else {
                t.insert(i, format!("{w} "));
            }
        }
        // A number made extreme (or any token, if there is no number).
        6 => {
            let numbers: Vec<usize> = (0..t.len())
                .filter(|&k| t[k].starts_with(|c: char| c.is_ascii_digit()))
                .collect();
            let k = if numbers.is_empty() {
                i
            } else {
                numbers[rng.below(numbers.len())]
            };
            const EXTREME: &[&str] = &[
                "0",
                "1e308",
                "1e-308",
                "4.9e-324",
                "1e400",
                "1e12",
                "1e-12",
                "1e6",
                "1000000",
                "99999999999",
                "0.000000001",
                "2.5",
                "3",
            ];
            t[k] = EXTREME[rng.below(EXTREME.len())].to_string();
        }
        // Drop, repeat or move a whole line.
        _ => {
            let mut lines: Vec<&str> = text.split_inclusive('\n').collect();
            if lines.is_empty() {
                return text.to_string();
            }
            let a = rng.below(lines.len());
            match rng.below(3) {
                0 => {
                    lines.remove(a);
                }
                1 => {
                    let l = lines[a];
                    lines.insert(rng.below(lines.len() + 1), l);
                }
                _ => {
                    let b = rng.below(lines.len());
                    lines.swap(a, b);
                }
            }
            let mut s: String = lines.concat();
            if !s.ends_with('\n') && !s.is_empty() && rng.below(2) == 0 {
                s.push('\n');
            }
            return s;
        }
    }
    t.concat()
}

/// The `tokens` target's mutator: mostly one to three token-level mutations of the
/// input as text, sometimes libFuzzer's own byte-level mutation (`fallback`), so inputs
/// that are not text are still explored. Writes the result into `data`, returns its size.
pub fn mutate(
    data: &mut [u8],
    size: usize,
    max_size: usize,
    seed: u32,
    fallback: impl FnOnce(&mut [u8], usize, usize) -> usize,
) -> usize {
    let mut rng = Rng(u64::from(seed) ^ SALT);
    if rng.below(5) == 0 {
        return fallback(data, size, max_size);
    }
    let text = String::from_utf8_lossy(&data[..size]).into_owned();
    let mut m = mutate_text(&text, &mut rng);
    for _ in 0..rng.below(3) {
        m = mutate_text(&m, &mut rng);
    }
    let bytes = m.as_bytes();
    // Cut at max_size on a character boundary (libFuzzer's buffer is that large).
    let mut n = bytes.len().min(max_size).min(data.len());
    while n > 0 && n < bytes.len() && !m.is_char_boundary(n) {
        n -= 1;
    }
    data[..n].copy_from_slice(&bytes[..n]);
    n
}

/// The mutator's fixed salt, so seed 0 is not the generator's zero state.
const SALT: u64 = 0x5eed_f022;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_give_the_text_back() {
        let s = "spring k1 = 2.5e-3 kN/m between ground and m1@0.5 m\n";
        assert_eq!(tokens(s).concat(), s);
        assert!(tokens(s).contains(&"2.5e-3"));
    }

    #[test]
    fn mutations_stay_in_the_buffer() {
        let model = b"mass m = 1 kg\nspring k = 1 N/m between ground and m\nanalysis modes\n";
        for seed in 0..500 {
            let mut buf = vec![0u8; 64];
            let n = model.len().min(64);
            buf[..n].copy_from_slice(&model[..n]);
            let size = mutate(&mut buf, n, 64, seed, |_, s, _| s);
            assert!(size <= 64);
        }
    }
}
