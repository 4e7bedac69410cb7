//! `policy_manifest`: see `ivntr_fuzz::policy_manifest` and docs/fuzzing.md.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| ivntr_fuzz::policy_manifest(data));
