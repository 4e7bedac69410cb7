//! `spec_compile`: see `ivntr_fuzz::spec_compile` and docs/fuzzing.md.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ivntr_fuzz::spec_compile(data));
