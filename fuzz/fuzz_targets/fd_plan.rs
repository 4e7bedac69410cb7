//! `fd_plan`: see `ivntr_fuzz::fd_plan` and docs/fuzzing.md.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ivntr_fuzz::fd_plan(data));
