//! End-to-end tests of the `ivntr` binary: exit codes, outputs, and robustness to bad input.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::support::run as ivntr;

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ivntr-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn check_passes_on_bundled_domains() {
    for d in ["satellites", "blocks"] {
        let out = ivntr(&["check", d]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        assert!(text(&out.stdout).starts_with(&format!("ok: {d}")));
        let json = ivntr(&["check", d, "--json"]);
        let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
        assert_eq!(v["ok"], true);
        assert_eq!(v["errors"], 0);
    }
}

/// Engrave's blocks are point clouds: `eval` plans the domain with its oracle (the learner's
/// point-cloud classifiers are tested in the learner's suite, `clouds`).
#[test]
fn engrave_plans_with_its_oracle() {
    let out = ivntr(&[
        "eval", "engrave", "--dist", "test", "-n", "3", "--seed", "5",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("3/3 solved"),
        "{}",
        text(&out.stdout)
    );
}

#[test]
fn check_reports_errors_with_code_and_exit_1() {
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diagnostics/many_errors.ivn");
    let out = ivntr(&["check", fixture.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("compiler::unknown_type") && err.contains("compiler::unknown_predicate"),
        "{err}"
    );
    assert!(err.contains("error: 5 errors"), "{err}");
    let json = ivntr(&["check", fixture.to_str().unwrap(), "--json"]);
    assert_eq!(json.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(v["ok"], false);
    assert!(
        v["diagnostics"]
            .as_array()
            .unwrap()
            .iter()
            .any(|d| d["code"] == "compiler::non_boolean_classifier")
    );
}

#[test]
fn bad_inputs_are_user_errors_not_crashes() {
    let dir = tmp("bad");
    let big = "// padding\n".repeat(1_000_000); // 11 MB
    let truncated = &ivntr_domains::find("blocks").unwrap().source[..2000];
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty.ivn", Vec::new()),
        (
            "junk.ivn",
            (0..4096u32)
                .map(|i| (i.wrapping_mul(2654435761) >> 24) as u8)
                .collect(),
        ),
        ("truncated.ivn", truncated.as_bytes().to_vec()),
        ("big.ivn", big.into_bytes()),
        ("nul.ivn", b"domain d\0".to_vec()),
    ];
    for (name, bytes) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        for cmd in [&["check"][..], &["compile"], &["tasks", "--dist", "train"]] {
            let mut args = cmd.to_vec();
            args.insert(1, path.to_str().unwrap());
            let out = ivntr(&args);
            assert_eq!(
                out.status.code(),
                Some(1),
                "{name} {cmd:?}: {}",
                text(&out.stderr)
            );
            assert!(!text(&out.stderr).contains("panicked"));
        }
    }
}

#[test]
fn unknown_spec_suggests_a_bundled_domain() {
    let out = ivntr(&["check", "satelites"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("did you mean `satellites`?"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn a_directory_named_like_a_bundled_domain_does_not_hide_it() {
    let dir = tmp("shadow");
    let check_in = |spec: &str| {
        Command::new(env!("CARGO_BIN_EXE_ivntr"))
            .args(["check", spec])
            .current_dir(&dir)
            .env("NO_COLOR", "1")
            .output()
            .unwrap()
    };
    std::fs::create_dir_all(dir.join("blocks")).unwrap();
    let out = check_in("blocks");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    // Any other directory is still an error, not a silent fallback.
    std::fs::create_dir_all(dir.join("mine")).unwrap();
    let out = check_in("mine");
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("mine"), "{}", text(&out.stderr));
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(
        ivntr(&["tasks", "blocks", "--dist", "middle"])
            .status
            .code(),
        Some(2)
    );
    assert_eq!(ivntr(&["frobnicate"]).status.code(), Some(2));
    assert_eq!(ivntr(&["check"]).status.code(), Some(2));
    let help = ivntr(&["--help"]);
    assert_eq!(help.status.code(), Some(0));
    for sub in ["check", "compile", "tasks", "layout", "domains"] {
        assert!(text(&help.stdout).contains(sub), "--help lists {sub}");
    }
}

#[test]
fn tasks_are_deterministic_and_sized() {
    let a = ivntr(&[
        "tasks",
        "satellites",
        "--dist",
        "test",
        "-n",
        "5",
        "--seed",
        "3",
    ]);
    let b = ivntr(&[
        "tasks",
        "satellites",
        "--dist",
        "test",
        "-n",
        "5",
        "--seed",
        "3",
    ]);
    assert_eq!(a.status.code(), Some(0));
    assert_eq!(a.stdout, b.stdout, "same seed, same bytes");
    let v: serde_json::Value = serde_json::from_slice(&a.stdout).unwrap();
    assert_eq!(v["schema"], "ivntr.tasks/1");
    for t in v["tasks"].as_array().unwrap() {
        let objs = t["objects"].as_array().unwrap();
        assert_eq!(objs.iter().filter(|o| o["type"] == "satellite").count(), 3);
        assert_eq!(objs.iter().filter(|o| o["type"] == "object").count(), 3);
    }
    let c = ivntr(&[
        "tasks",
        "satellites",
        "--dist",
        "test",
        "-n",
        "5",
        "--seed",
        "4",
    ]);
    assert_ne!(a.stdout, c.stdout);
}

#[test]
fn compile_writes_domain_and_problems_deterministically() {
    let dir = tmp("pddl");
    let tasks = dir.join("tasks.json");
    let out = ivntr(&[
        "tasks",
        "blocks",
        "--dist",
        "test",
        "-n",
        "3",
        "--seed",
        "1",
        "-o",
        tasks.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    let mut runs = Vec::new();
    for k in 0..2 {
        let o = dir.join(format!("out{k}"));
        let out = ivntr(&[
            "compile",
            "blocks",
            "--emit",
            "pddl",
            "-o",
            o.to_str().unwrap(),
            "--tasks",
            tasks.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let files: Vec<String> = [
            "domain.pddl",
            "problem-000.pddl",
            "problem-001.pddl",
            "problem-002.pddl",
        ]
        .iter()
        .map(|f| std::fs::read_to_string(o.join(f)).unwrap())
        .collect();
        runs.push(files);
    }
    assert_eq!(runs[0], runs[1]);
    assert!(runs[0][0].contains("(:action Unstack"));
    assert!(runs[0][1].contains("(:goal (and (GoalAchieved"));
    // Without -o the domain goes to stdout.
    let out = ivntr(&["compile", "blocks"]);
    assert_eq!(text(&out.stdout), runs[0][0]);
    // A tasks file for another domain is refused.
    let out = ivntr(&[
        "compile",
        "satellites",
        "-o",
        dir.join("x").to_str().unwrap(),
        "--tasks",
        tasks.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("for domain `blocks`"));
}

#[test]
fn layout_lists_every_column() {
    let out = ivntr(&["layout", "satellites", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["types"][0]["type"], "satellite");
    assert_eq!(v["types"][0]["width"], 9);
    assert_eq!(v["types"][1]["columns"][0], "id");
    assert_eq!(v["types"][0]["unobserved"], serde_json::json!([]));
    let engrave: serde_json::Value =
        serde_json::from_slice(&ivntr(&["layout", "engrave", "--json"]).stdout).unwrap();
    assert_eq!(
        engrave["types"][0]["unobserved"],
        serde_json::json!(["irr_x", "irr_y", "irr_h", "sigma", "cloud_seed", "faceup"])
    );
    let text = String::from_utf8(ivntr(&["layout", "engrave"]).stdout).unwrap();
    assert!(
        text.lines()
            .any(|l| l.contains("faceup") && l.contains("unobserved"))
    );
    assert!(
        !text
            .lines()
            .any(|l| l.contains(" pcd ") && l.contains("unobserved"))
    );
}

#[test]
fn writing_to_a_device_or_symlink_writes_through_it() {
    let dir = tmp("link");
    let target = dir.join("real.json");
    std::fs::write(&target, "").unwrap();
    let link = dir.join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let out = ivntr(&[
        "tasks",
        "blocks",
        "--dist",
        "train",
        "-n",
        "1",
        "-o",
        link.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink(),
        "the link survives"
    );
    assert!(
        std::fs::read_to_string(&target)
            .unwrap()
            .contains("ivntr.tasks/1")
    );
}

/// Stable outputs an author or a script reads, pinned as snapshots (`tests/snapshots`): the
/// feature layout, `check --json`, and the exported PDDL of a bundled domain and of an example.
#[test]
fn stable_outputs_match_their_snapshots() {
    let stdout = |args: &[&str]| {
        let out = ivntr(args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{args:?}: {}",
            text(&out.stderr)
        );
        text(&out.stdout)
    };
    let rooms = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/rooms.ivn");
    insta::assert_snapshot!("layout_satellites", stdout(&["layout", "satellites"]));
    // The check's wall time is the one field that changes from run to run.
    let mut check: serde_json::Value =
        serde_json::from_str(&stdout(&["check", "blocks", "--json"])).unwrap();
    check["seconds"] = serde_json::Value::Null;
    insta::assert_snapshot!("check_json_blocks", check.to_string());
    insta::assert_snapshot!("pddl_blocks", stdout(&["compile", "blocks"]));
    insta::assert_snapshot!("pddl_rooms", stdout(&["compile", rooms]));
}
