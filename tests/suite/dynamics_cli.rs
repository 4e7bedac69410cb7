//! `ivntr check SPEC --dynamics`: exit 0 and "no discrepancy" for a spec whose oracle agrees
//! with its controllers, exit 1 with a readable report for one that does not.

use std::path::PathBuf;

use crate::support::run as ivntr;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Blocks with Stack's `del Clear(o)` dropped, written to a temporary file.
fn blocks_without_a_delete(name: &str) -> PathBuf {
    let src = ivntr_domains::find("blocks").unwrap().source;
    let from = "del Holding(r, b), Clear(o)";
    assert_eq!(src.matches(from).count(), 1);
    let dir = std::env::temp_dir().join(format!("ivntr-dyn-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("blocks-mutated.ivn");
    std::fs::write(&path, src.replace(from, "del Holding(r, b)")).unwrap();
    path
}

#[test]
fn a_clean_spec_passes() {
    let out = ivntr(&["check", "blocks", "--dynamics", "--tasks", "3"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.starts_with("ok: blocks"), "{stdout}");
    assert!(
        stdout.contains("dynamics of blocks (seed 0): 3 train + 3 test tasks"),
        "{stdout}"
    );
    assert!(stdout.contains("no discrepancy"), "{stdout}");
}

#[test]
fn a_dropped_delete_effect_fails_with_a_report() {
    let path = blocks_without_a_delete("text");
    let out = ivntr(&[
        "check",
        path.to_str().unwrap(),
        "--dynamics",
        "--tasks",
        "2",
        "--seed",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("Stack")
            && stdout.contains("missing delete effect (became false): Clear(o)"),
        "{stdout}"
    );
    assert!(stdout.contains("before: "), "{stdout}");
    assert!(stdout.contains("1 discrepancy in 1 operator"), "{stdout}");
    assert!(
        text(&out.stderr).contains("disagrees with its dynamics"),
        "{}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}

#[test]
fn json_carries_the_report() {
    let path = blocks_without_a_delete("json");
    let out = ivntr(&[
        "check",
        path.to_str().unwrap(),
        "--dynamics",
        "--tasks",
        "2",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["ok"], true, "the spec itself compiles");
    let ops = v["dynamics"]["operators"].as_array().unwrap();
    let stack = ops.iter().find(|o| o["operator"] == "Stack").unwrap();
    let d = &stack["discrepancies"][0];
    assert_eq!(d["kind"], "missing-delete");
    assert_eq!(d["atom"], "Clear(o)");
    assert!(d["count"].as_u64().unwrap() > 0);
    assert!(!d["example"]["before"].as_array().unwrap().is_empty());
    let _ = std::fs::remove_dir_all(path.parent().unwrap());
}

#[test]
fn dynamics_options_need_dynamics() {
    let out = ivntr(&["check", "blocks", "--tasks", "3"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
}
