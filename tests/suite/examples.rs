//! The example domains for authors (`examples/*.ivn`): each compiles without a warning, the
//! oracle solves train and test tasks, and every controller occurs in the oracle's
//! demonstrations of training tasks.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Output;

use crate::support::run as ivntr;

fn json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("json")
}

/// Every `examples/*.ivn`, sorted.
fn examples() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut out: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("examples/ exists")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "ivn"))
        .collect();
    out.sort();
    out
}

#[test]
fn there_are_at_least_four_examples() {
    assert!(examples().len() >= 4, "{:?}", examples());
}

#[test]
fn every_example_compiles_without_warnings() {
    for path in examples() {
        let text = std::fs::read_to_string(&path).unwrap();
        let out = ivntr_compiler::compile(&text, &ivntr_domains::natives());
        assert!(
            out.diagnostics.is_empty(),
            "{}: {:?}",
            path.display(),
            out.diagnostics
                .iter()
                .map(|d| format!("{}: {}", d.code, d.message))
                .collect::<Vec<_>>()
        );
        let d = out.domain.expect("compiles");
        // The shape the examples promise: 2–4 types, 4–8 controllers, 3–6 oracle predicates
        // with a binary one, and one oracle operator per controller.
        assert!((2..=4).contains(&d.types.len()), "{}", path.display());
        assert!((4..=8).contains(&d.controllers.len()), "{}", path.display());
        let oracle: Vec<_> = d
            .predicates
            .iter()
            .filter(|p| p.role == ivntr_compiler::Role::Oracle)
            .collect();
        assert!((3..=6).contains(&oracle.len()), "{}", path.display());
        assert!(
            oracle.iter().any(|p| p.params.len() == 2),
            "{}",
            path.display()
        );
        assert_eq!(d.operators.len(), d.controllers.len(), "{}", path.display());
        // And the CLI agrees.
        let v = json(&ivntr(&["check", path.to_str().unwrap(), "--json"]));
        assert_eq!(v["errors"], 0, "{}", path.display());
        assert_eq!(v["warnings"], 0, "{}", path.display());
    }
}

/// Under a count budget, not the wall clock, so that a loaded machine cannot fail it (Drones'
/// test tasks take the oracle up to 0.5 s on an idle one, 100× the others).
#[test]
fn the_oracle_solves_train_and_test_tasks_of_every_example() {
    for path in examples() {
        for dist in ["train", "test"] {
            let v = json(&ivntr(&[
                "eval",
                path.to_str().unwrap(),
                "--dist",
                dist,
                "-n",
                "5",
                "--seed",
                "0",
                "--budget",
                "nodes:100000,samples:100000",
                "--json",
            ]));
            assert_eq!(v["solved"], 5, "{} {dist}: {v}", path.display());
        }
    }
}

#[test]
fn every_controller_occurs_in_the_demonstrations_of_every_example() {
    let dir = std::env::temp_dir().join(format!("ivntr-examples-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for path in examples() {
        let text = std::fs::read_to_string(&path).unwrap();
        let domain = ivntr_compiler::compile(&text, &ivntr_domains::natives())
            .domain
            .expect("compiles");
        let file = dir.join(format!(
            "{}.json",
            path.file_stem().unwrap().to_string_lossy()
        ));
        let out = ivntr(&[
            "demos",
            path.to_str().unwrap(),
            "-n",
            "100",
            "--seed",
            "0",
            "--quiet",
            "-o",
            file.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        assert_eq!(
            v["skipped"].as_array().map(Vec::len),
            Some(0),
            "{}",
            path.display()
        );
        let used: BTreeSet<String> = v["demos"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|d| d["actions"].as_array().unwrap().iter())
            .map(|a| a["controller"].as_str().unwrap().to_string())
            .collect();
        let all: BTreeSet<String> = domain.controllers.iter().map(|c| c.name.clone()).collect();
        assert_eq!(used, all, "{}", path.display());
        // Plans stay short: at most a dozen steps in training.
        for d in v["demos"].as_array().unwrap() {
            let n = d["actions"].as_array().unwrap().len();
            assert!(
                (2..=12).contains(&n),
                "{}: a plan of {n} steps",
                path.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_example_agrees_with_its_dynamics() {
    for path in examples() {
        let out = ivntr(&[
            "check",
            path.to_str().unwrap(),
            "--dynamics",
            "--tasks",
            "5",
        ]);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{}:\n{stdout}", path.display());
        assert!(stdout.contains("no discrepancy"), "{stdout}");
    }
}
