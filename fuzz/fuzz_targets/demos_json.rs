//! `demos_json`: see `ivntr_fuzz::demos_json` and docs/fuzzing.md.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ivntr_fuzz::demos_json(data));
