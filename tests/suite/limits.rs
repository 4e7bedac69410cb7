//! Resource bounds: inputs and counts far beyond any experiment end in a clear error and exit 1,
//! never in an allocator abort or a machine out of memory.

use std::process::{Command, Output};

use crate::support::run as ivntr;

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "wanted `{needle}` in: {err}");
}

#[test]
fn a_2_gb_demonstrations_file_is_refused_before_it_is_read() {
    let dir = std::env::temp_dir().join(format!("ivntr-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let big = dir.join("big.json");
    // Sparse: two gigabytes of file, no disk used.
    std::fs::File::create(&big)
        .unwrap()
        .set_len(2 << 30)
        .unwrap();
    let b = big.to_str().unwrap();
    for args in [
        vec!["learn", "satellites", "--demos", b, "-o", "m"],
        vec!["invent", "satellites", "--demos", b, "-o", "p"],
        vec!["plan", "satellites", "--tasks", b],
        vec!["compile", "satellites", "--tasks", b, "-o", "out"],
        vec!["check", b],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_ivntr"))
            .args(&args)
            .current_dir(&dir)
            .output()
            .unwrap();
        refused(&out, "ivntr reads files of at most");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_billion_tasks_is_refused() {
    let n = "1000000000";
    refused(
        &ivntr(&["tasks", "satellites", "--dist", "train", "-n", n]),
        "at most 1000000",
    );
    refused(
        &ivntr(&["eval", "satellites", "--dist", "test", "-n", n]),
        "at most 1000000",
    );
    refused(
        &ivntr(&["demos", "satellites", "-n", n, "-o", "/dev/null"]),
        "at most 1000000",
    );
    refused(
        &ivntr(&[
            "run",
            "satellites",
            "--demos",
            n,
            "-o",
            "/nonexistent/never",
        ]),
        "at most 1000000",
    );
}
