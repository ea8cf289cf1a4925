//! The pipeline target with a grammar-aware mutator: the seed corpus is models/ (see
//! `seed.sh`), and most mutations work on tokens of the language (drop, duplicate, swap,
//! a keyword or unit put in, a number made extreme, a line dropped or repeated), so the
//! mutants stay near valid models and reach the analyses, not only the parser.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vib_fuzz::check(data);
});

libfuzzer_sys::fuzz_mutator!(|data: &mut [u8], size: usize, max_size: usize, seed: u32| {
    vib_fuzz::mutate(data, size, max_size, seed, |d, s, m| {
        libfuzzer_sys::fuzzer_mutate(d, s, m)
    })
});
