//! Arbitrary bytes through the whole pipeline (parse, evaluate, build, assemble, every
//! analysis, expects, the text and JSON reports and the diagnostics) under the small
//! limits. A finding is a panic, a hang, a stack overflow or `vib::internal`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    vib_fuzz::check(data);
});
