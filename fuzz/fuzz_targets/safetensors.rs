//! `safetensors`: see `ivntr_fuzz::safetensors` and docs/fuzzing.md.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ivntr_fuzz::safetensors(data));
