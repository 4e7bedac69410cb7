//! `ivntr learn` and `--approach ivntr` end to end on a small, fast model: the model directory
//! is complete and deterministic, plans with it run, and a wrong spec, a truncated weights file
//! or a tampered manifest are refused with a message.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn ivntr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ivntr"))
        .args(args)
        .output()
        .expect("runs")
}

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A small Satellites model from `demos` into `out`, with `extra` arguments.
fn learn(demos: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "learn",
        "satellites",
        "--demos",
        demos.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--unary-budget",
        "6",
        "--binary-budget",
        "2",
        "--binary-steps",
        "150",
        "--quiet",
    ];
    args.extend_from_slice(extra);
    ok(ivntr(&args));
}

fn eval_with(spec: &str, model: &Path) -> Output {
    ivntr(&[
        "eval",
        spec,
        "--dist",
        "train",
        "-n",
        "2",
        "--approach",
        "ivntr",
        "--model",
        model.to_str().unwrap(),
        "--timeout",
        "2",
        "--json",
    ])
}

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "wanted `{needle}` in: {err}");
}

fn copy(from: &Path, to: &Path) -> PathBuf {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
    to.to_path_buf()
}

#[test]
fn learn_writes_a_deterministic_model_that_plans_and_refuses_bad_files() {
    let dir = std::env::temp_dir().join(format!("ivntr-learn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    ok(ivntr(&[
        "demos",
        "satellites",
        "-n",
        "30",
        "--quiet",
        "-o",
        demos.to_str().unwrap(),
    ]));
    let (a, b) = (dir.join("a"), dir.join("b"));
    learn(&demos, &a, &[]);
    learn(&demos, &b, &[]);
    for f in [
        "model.json",
        "classifiers.safetensors",
        "samplers.safetensors",
        "domain.pddl",
    ] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two runs with the same seed"
        );
    }
    let pddl = std::fs::read_to_string(a.join("domain.pddl")).unwrap();
    assert!(
        pddl.contains("(define (domain satellites-learned)"),
        "{pddl}"
    );
    assert!(pddl.contains("(:action Op"), "{pddl}");

    let v: serde_json::Value =
        serde_json::from_slice(&ok(eval_with("satellites", &a)).stdout).expect("json");
    assert_eq!(v["approach"], "ivntr");
    assert_eq!(v["tasks"], 2);

    // Reusing the pool skips invention and gives back the same classifiers; the samplers,
    // learned again from the same demonstrations and seed, are the same too.
    let r = dir.join("reused");
    learn(&demos, &r, &["--reuse-pool", a.to_str().unwrap()]);
    for f in ["classifiers.safetensors", "samplers.safetensors"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(r.join(f)).unwrap(),
            "{f} differs after --reuse-pool"
        );
    }
    // The pool of a model of another spec is refused.
    let demos_b = dir.join("demos-blocks.json");
    ok(ivntr(&[
        "demos",
        "blocks",
        "-n",
        "3",
        "--quiet",
        "-o",
        demos_b.to_str().unwrap(),
    ]));
    refused(
        &ivntr(&[
            "learn",
            "blocks",
            "--demos",
            demos_b.to_str().unwrap(),
            "-o",
            dir.join("nope").to_str().unwrap(),
            "--reuse-pool",
            a.to_str().unwrap(),
        ]),
        "different spec",
    );
    // A model of another spec.
    refused(&eval_with("blocks", &a), "different spec");
    // A truncated weights file.
    let t = copy(&a, &dir.join("truncated"));
    let w = std::fs::read(t.join("classifiers.safetensors")).unwrap();
    std::fs::write(t.join("classifiers.safetensors"), &w[..w.len() / 2]).unwrap();
    refused(&eval_with("satellites", &t), "classifiers.safetensors");
    // A tampered manifest: a network width that the weights do not have.
    let m = copy(&a, &dir.join("tampered"));
    let mut j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(m.join("model.json")).unwrap()).unwrap();
    j["pool"]["bases"][0]["hidden"] = serde_json::json!(999);
    std::fs::write(m.join("model.json"), serde_json::to_vec(&j).unwrap()).unwrap();
    refused(&eval_with("satellites", &m), "shape");
    // Not JSON at all.
    std::fs::write(m.join("model.json"), b"{ not json").unwrap();
    refused(&eval_with("satellites", &m), "not valid JSON");
    // No model directory.
    refused(
        &eval_with("satellites", &dir.join("missing")),
        "cannot read",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn run_reports_the_table_row_and_writes_the_report() {
    let dir = std::env::temp_dir().join(format!("ivntr-run-{}", std::process::id()));
    let out = ok(ivntr(&[
        "run",
        "satellites",
        "--seeds",
        "3..4",
        "--demos",
        "20",
        "-n",
        "2",
        "--unary-budget",
        "4",
        "--binary-budget",
        "2",
        "--binary-steps",
        "100",
        "-o",
        dir.to_str().unwrap(),
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["domain"], "satellites");
    let seeds = v["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 1);
    assert_eq!(seeds[0]["seed"], 3);
    for key in [
        "train_success",
        "test_success",
        "learn_seconds",
        "median_plan_seconds",
    ] {
        let x = seeds[0][key].as_f64().unwrap();
        assert!(x >= 0.0, "{key}: {x}");
    }
    assert!(seeds[0]["train_success"].as_f64().unwrap() <= 1.0);
    assert_eq!(v["paper"]["test"], 0.932);
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("IVNTR (paper, Table I)"), "{report}");
    let svg = std::fs::read_to_string(dir.join("success.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("seed 3"));
    assert!(dir.join("model-seed3/model.json").exists());
    refused(&ivntr(&["run", "satellites", "--seeds", "5..2"]), "--seeds");
    std::fs::remove_dir_all(&dir).ok();
}
