//! `tasks_json`: see `ivntr_fuzz::tasks_json` and docs/fuzzing.md.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ivntr_fuzz::tasks_json(data));
