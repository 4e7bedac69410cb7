//! What the CLI integration tests share: running the binary, and the small learning budgets
//! that make a model in seconds.
#![allow(dead_code)] // each test binary uses its own part of this

pub mod mutation;

use std::process::{Command, Output};

/// The `ivntr` binary under test, with colour off so that outputs compare as text.
pub fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ivntr"));
    c.env("NO_COLOR", "1");
    c
}

/// Runs `ivntr args` and returns what it printed, whatever its exit status.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("runs")
}

/// Runs `ivntr args`, failing the test (with its stderr) unless it succeeds.
pub fn run_ok(args: &[&str]) -> Output {
    let out = run(args);
    assert!(
        out.status.success(),
        "ivntr {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Small, fast invention budgets: a model in seconds.
pub const SMALL: [&str; 6] = [
    "--unary-budget",
    "4",
    "--binary-budget",
    "2",
    "--binary-steps",
    "100",
];
