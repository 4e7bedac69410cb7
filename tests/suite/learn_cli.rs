//! `ivntr learn` and `--approach ivntr` end to end on a small, fast model: the model directory
//! is complete and deterministic, plans with it run, and a wrong spec, a truncated weights file
//! or a tampered manifest are refused with a message.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use crate::support::run as ivntr;

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A small Satellites model from `demos` into `out`, with `extra` arguments; its stdout.
fn learn(demos: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    learn_spec("satellites", demos, out, extra).stdout
}

/// `ivntr demos SPEC -n N` into `to`.
fn write_demos(spec: &str, n: u32, to: &Path) {
    let n = n.to_string();
    ok(ivntr(&[
        "demos",
        spec,
        "-n",
        &n,
        "--quiet",
        "-o",
        to.to_str().unwrap(),
    ]));
}

/// `ivntr learn SPEC` from `demos` into `out` on the tests' small invention budgets.
fn learn_spec(spec: &str, demos: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "learn",
        spec,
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
    ok(ivntr(&args))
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

/// The files of a model directory, every one of which must be the same bytes for the same
/// seed.
const MODEL_FILES: [&str; 4] = [
    "model.json",
    "classifiers.safetensors",
    "samplers.safetensors",
    "domain.pddl",
];

/// Asserts that the models in `a` and `b` are byte for byte the same, `what` saying how the two
/// were learned.
fn same_model(a: &Path, b: &Path, what: &str) {
    for f in MODEL_FILES {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between {what}"
        );
    }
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
    write_demos("satellites", 30, &demos);
    let (a, b) = (dir.join("a"), dir.join("b"));
    learn(&demos, &a, &[]);
    learn(&demos, &b, &[]);
    same_model(&a, &b, "two runs with the same seed");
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

    // The Random baseline shoots with the model's samplers; under a sample budget (which does
    // not depend on the machine's speed) the same seed gives the same outcomes.
    let random = || {
        let o = ok(ivntr(&[
            "eval",
            "satellites",
            "--dist",
            "train",
            "-n",
            "2",
            "--approach",
            "random",
            "--model",
            a.to_str().unwrap(),
            "--max-samples",
            "300",
            "--timeout",
            "60",
            "--json",
        ]));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
        assert_eq!(v["approach"], "random");
        (v["solved"].clone(), v["failures"].clone())
    };
    let first = random();
    assert_eq!(first, random());
    refused(
        &ivntr(&[
            "eval",
            "satellites",
            "--dist",
            "train",
            "--approach",
            "random",
        ]),
        "--approach random needs --model DIR",
    );

    // Reusing the pool skips invention and gives back the same classifiers; the samplers,
    // learned again from the same demonstrations and seed, are the same too.
    let r = dir.join("reused");
    let printed = learn(&demos, &r, &["--reuse-pool", a.to_str().unwrap(), "--json"]);
    // `--json` prints the manifest as written, with the stages' times and the advice.
    let mut report: serde_json::Value = serde_json::from_slice(&printed).expect("json");
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(r.join("model.json")).unwrap()).unwrap();
    assert!(
        report["seconds"]["selection"].as_f64().is_some(),
        "{report}"
    );
    assert!(report["advice"].is_array(), "{report}");
    let o = report.as_object_mut().unwrap();
    o.remove("seconds");
    o.remove("advice");
    assert_eq!(report, written);
    for f in ["classifiers.safetensors", "samplers.safetensors"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(r.join(f)).unwrap(),
            "{f} differs after --reuse-pool"
        );
    }
    // Ablations: the learning ones on the same pool, recorded in the model, which still plans
    // (what each changes is tested in the learner's `ablations` suite; this small model has
    // neither acceptors nor two arguments of one type).
    let ablated = dir.join("ablated");
    learn(
        &demos,
        &ablated,
        &[
            "--reuse-pool",
            a.to_str().unwrap(),
            "--ablate",
            "tolerant,acceptor,not-equal",
        ],
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ablated.join("model.json")).unwrap()).unwrap();
    assert_eq!(
        m["ablations"],
        serde_json::json!(["not-equal", "acceptor", "tolerant"])
    );
    assert!(written.get("ablations").is_none());
    for s in m["samplers"].as_array().unwrap() {
        assert!(s.is_null() || s["acceptor"].is_null(), "{s}");
    }
    for op in m["operators"].as_array().unwrap() {
        assert_eq!(op["distinct"], serde_json::json!([]), "{op}");
    }
    ok(eval_with("satellites", &ablated));
    // `--keep`: a set chosen by hand instead of the climb, scored all the same.
    let last = written["pool"]["candidates"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()["name"]
        .as_str()
        .unwrap()
        .to_string();
    let kept = dir.join("kept");
    learn(
        &demos,
        &kept,
        &["--reuse-pool", a.to_str().unwrap(), "--keep", &last],
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(kept.join("model.json")).unwrap()).unwrap();
    let invented: Vec<&str> = m["predicates"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["source"].get("pool").is_some())
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(invented, [last.as_str()]);
    assert!(m["selection"]["by_steps"].as_f64().is_some(), "{m}");
    // `--exclude`: the climb runs without the named candidates, and the model says so.
    let chosen: Vec<String> = written["predicates"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["source"].get("pool").is_some())
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    let first = chosen
        .first()
        .expect("the climb chose an invented predicate");
    let without = dir.join("without");
    learn(
        &demos,
        &without,
        &["--reuse-pool", a.to_str().unwrap(), "--exclude", first],
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(without.join("model.json")).unwrap()).unwrap();
    assert!(
        m["predicates"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["name"] != first.as_str()),
        "{m}"
    );
    assert_eq!(m["selection"]["excluded"], serde_json::json!([first]));
    assert!(written["selection"].get("excluded").is_none());
    // A name the pool does not have is refused by both.
    for flag in ["--keep", "--exclude"] {
        refused(
            &ivntr(&[
                "learn",
                "satellites",
                "--demos",
                demos.to_str().unwrap(),
                "-o",
                dir.join("named-unknown").to_str().unwrap(),
                "--reuse-pool",
                a.to_str().unwrap(),
                flag,
                "Nope",
            ]),
            "`Nope` is not a candidate of the pool",
        );
    }
    let both = ivntr(&[
        "learn",
        "satellites",
        "--demos",
        "d.json",
        "-o",
        "x",
        "--keep",
        "P1",
        "--exclude",
        "P2",
    ]);
    assert_eq!(both.status.code(), Some(2), "--keep and --exclude together");
    // The input encodings are invention's: each base records them.
    let inputs = dir.join("ablated-inputs");
    learn(&demos, &inputs, &["--ablate", "abs-differences,clamp"]);
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(inputs.join("model.json")).unwrap()).unwrap();
    let both = serde_json::json!(["abs-differences", "clamp"]);
    assert_eq!(m["ablations"], both);
    for b in m["pool"]["bases"].as_array().unwrap() {
        assert_eq!(b["ablations"], both, "{b}");
    }
    ok(eval_with("satellites", &inputs));
    let unknown = ivntr(&[
        "learn",
        "satellites",
        "--demos",
        "d.json",
        "-o",
        "x",
        "--ablate",
        "gravity",
    ]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("steps-distance"));
    // The pool of a model of another spec is refused.
    let demos_b = dir.join("demos-blocks.json");
    write_demos("blocks", 3, &demos_b);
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
    // The strict loader: each tampering is refused with a message naming what is wrong.
    let tamper = |name: &str, edit: &dyn Fn(&mut serde_json::Value), needle: &str| {
        let t = copy(&a, &dir.join(name));
        let mut j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(t.join("model.json")).unwrap()).unwrap();
        edit(&mut j);
        std::fs::write(t.join("model.json"), serde_json::to_vec(&j).unwrap()).unwrap();
        refused(&eval_with("satellites", &t), needle);
    };
    let given = |j: &serde_json::Value, n: &str| {
        j["predicates"]
            .as_array()
            .unwrap()
            .iter()
            .position(|p| p["source"]["spec"] == n)
            .unwrap()
    };
    tamper(
        "oracle",
        &|j| {
            let k = given(j, "HasCamera");
            j["predicates"][k]["source"]["spec"] = "IsCalibrated".into();
            j["predicates"][k]["name"] = "IsCalibrated".into();
        },
        "is an oracle predicate",
    );
    tamper(
        "unknown",
        &|j| j["predicates"][0]["source"]["spec"] = "Nope".into(),
        "has no predicate `Nope`",
    );
    tamper(
        "mistyped-pred",
        &|j| {
            let k = given(j, "HasCamera");
            j["predicates"][k]["types"] = serde_json::json!(["object"]);
        },
        "name and types",
    );
    tamper(
        "no-goal",
        &|j| {
            let k = given(j, "CameraReadingTaken");
            j["predicates"].as_array_mut().unwrap().remove(k);
        },
        "lacks the goal predicate `CameraReadingTaken`",
    );
    tamper(
        "vars",
        &|j| j["operators"][0]["vars"][0][1] = "object".into(),
        "do not match the arguments of controller",
    );
    tamper(
        "atom",
        &|j| {
            // HasCamera(satellite) applied to the operator's object variable.
            let k = given(j, "HasCamera");
            j["operators"][0]["pre"] = serde_json::json!([[k, [1]]]);
        },
        "does not fit",
    );
    tamper(
        "layout",
        &|j| j["feature_layout"][0]["width"] = 99.into(),
        "feature_layout",
    );
    tamper(
        "bounds",
        &|j| {
            let k = j["samplers"]
                .as_array()
                .unwrap()
                .iter()
                .position(|x| !x.is_null())
                .unwrap();
            j["samplers"][k]["bounds"] = serde_json::json!([[0.0, 2.0], [0.0, 1.0]]);
        },
        "parameter box",
    );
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

/// The planning budget of the run and table tests, instead of the spec's 5 s timeout. The
/// baselines fail most tasks of their tiny models, and at the timeout each failure cost 5 s (the
/// run test took 75 s; 14 s with the budget). A budget also makes every outcome independent of
/// the machine's load, so the run's train figure is always compared with `eval`'s.
const BUDGET: &str = "nodes:1000,samples:1000";

/// `ivntr run SPEC` on seed 3 with 20 demonstrations, 2 tasks per distribution, a small
/// invention (`extra` adds to it) and [`BUDGET`], into `dir`, `--json`: its output.
fn reduced_run(spec: &str, dir: &Path, extra: &[&str]) -> Output {
    ok(ivntr(&reduced_args(spec, dir, extra)))
}

/// The arguments of [`reduced_run`].
fn reduced_args<'a>(spec: &'a str, dir: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "run",
        spec,
        "--seeds",
        "3..4",
        "--demos",
        "20",
        "-n",
        "2",
        "--unary-budget",
        "4",
        "--budget",
        BUDGET,
        "-o",
        dir.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    args
}

#[test]
fn run_reports_the_table_row_and_writes_the_report() {
    let dir = std::env::temp_dir().join(format!("ivntr-run-{}", std::process::id()));
    let out = reduced_run(
        "satellites",
        &dir,
        &[
            "--binary-budget",
            "2",
            "--binary-steps",
            "100",
            "--approach",
            "random,gnn,fosae,grammar",
            "--gnn-steps",
            "20",
        ],
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["domain"], "satellites");
    // The baselines ran on the same tasks, each with the paper's row beside it.
    let means: Vec<&str> = (v["baselines"].as_array().unwrap().iter())
        .map(|b| b["approach"].as_str().unwrap())
        .collect();
    assert_eq!(means, ["random", "gnn", "fosae", "grammar"]);
    assert_eq!(v["baselines"][1]["paper"]["test"], 0.06);
    assert_eq!(v["baselines"][2]["paper"]["test"], 0.348);
    assert_eq!(v["baselines"][3]["paper"]["test"], 0.0);
    let seeds = v["seeds"].as_array().unwrap();
    assert_eq!(seeds.len(), 1);
    let row = &seeds[0];
    assert_eq!(row["seed"], 3);
    assert!(row["demos"].as_u64().unwrap() >= 19, "{row}");
    assert!(row["heldout_demos"].as_u64().unwrap() >= 1);
    for d in ["train", "test"] {
        assert_eq!(row[d]["tasks"], 2, "{row}");
        let solved = row[d]["solved"].as_u64().unwrap();
        let failed: u64 = row[d]["failures"]
            .as_object()
            .unwrap()
            .values()
            .map(|x| x.as_u64().unwrap())
            .sum();
        assert_eq!(
            solved + failed,
            2,
            "every task is solved or has an outcome: {row}"
        );
    }
    // Every oracle predicate of Satellites has a recovery row, with a pool match on held-out
    // states whose accuracy is a fraction.
    let rec = row["recovery"].as_array().unwrap();
    let names: Vec<&str> = rec.iter().map(|r| r["oracle"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        ["Sees", "ViewClear", "IsCalibrated", "HasChemX", "HasChemY"]
    );
    for r in rec {
        if let Some(a) = r["pool_heldout"]["accuracy"].as_f64() {
            assert!((0.0..=1.0).contains(&a), "{r}");
        }
    }
    for (b, name) in row["baselines"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["random", "gnn", "fosae", "grammar"])
    {
        assert_eq!(b["approach"], name, "{b}");
        for d in ["train", "test"] {
            let failed: u64 = (b[d]["failures"].as_object().unwrap().values())
                .map(|x| x.as_u64().unwrap())
                .sum();
            assert_eq!(b[d]["solved"].as_u64().unwrap() + failed, 2, "{b}");
        }
    }
    let policy: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("gnn-seed3/policy.json")).unwrap()).unwrap();
    assert_eq!(policy["training"]["steps"], 20);
    let fosae: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("fosae-seed3/policy.json")).unwrap())
            .unwrap();
    assert_eq!(fosae["approach"], "fosae");
    // The policy directory carries the seed's model, so it alone replays the baseline's row.
    assert_eq!(
        std::fs::read(dir.join("gnn-seed3/samplers.safetensors")).unwrap(),
        std::fs::read(dir.join("model-seed3/samplers.safetensors")).unwrap()
    );
    let replay: serde_json::Value = serde_json::from_slice(
        &ok(ivntr(&[
            "eval",
            "satellites",
            "--dist",
            "train",
            "--seed",
            "3",
            "-n",
            "2",
            "--budget",
            BUDGET,
            "--approach",
            "gnn",
            "--model",
            dir.join("gnn-seed3").to_str().unwrap(),
            "--json",
        ]))
        .stdout,
    )
    .expect("json");
    let mut outcomes = serde_json::Map::new();
    for f in replay["failures"].as_array().unwrap() {
        let n = outcomes
            .entry(f["outcome"].as_str().unwrap())
            .or_insert(serde_json::json!(0));
        *n = serde_json::json!(n.as_u64().unwrap() + 1);
    }
    let ran = &row["baselines"][1]["train"];
    assert_eq!(
        (&replay["solved"], &serde_json::Value::Object(outcomes)),
        (&ran["solved"], &ran["failures"]),
        "{replay}"
    );
    // Train success far below the oracle's on the same tasks is the learned abstraction's
    // failure, and the run says so exactly then.
    let percent = |n: &serde_json::Value| 100.0 * n.as_f64().unwrap() / 2.0;
    let far = percent(&row["train"]["solved"]) + ivntr_learner::pipeline::FAR_BELOW
        < percent(&row["oracle_train_solved"]);
    let warned = (row["advice"].as_array().unwrap().iter()).any(|a| {
        a.as_str()
            .unwrap()
            .contains("of train tasks where the oracle solves")
    });
    assert_eq!(far, warned, "{row}");
    // The Grammar baseline's own model, a model directory like the learned one.
    let grammar: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("grammar-seed3/model.json")).unwrap())
            .unwrap();
    assert_eq!(grammar["schema"], "ivntr.model/5");
    assert!(row["seconds"]["invention"].as_f64().unwrap() > 0.0);
    assert!(
        row["seconds"]["learning"].as_f64().unwrap()
            >= row["seconds"]["invention"].as_f64().unwrap()
    );
    assert_eq!(v["paper"]["test"], 0.932);
    // The run's train figure is what `ivntr eval` gives with the model it wrote, on the same
    // tasks, seed and budget.
    let model = dir.join("model-seed3");
    let e: serde_json::Value = serde_json::from_slice(
        &ok(ivntr(&[
            "eval",
            "satellites",
            "--approach",
            "ivntr",
            "--model",
            model.to_str().unwrap(),
            "--dist",
            "train",
            "-n",
            "2",
            "--seed",
            "3",
            "--budget",
            BUDGET,
            "--json",
        ]))
        .stdout,
    )
    .unwrap();
    assert_eq!(e["solved"], row["train"]["solved"], "{e} vs {row}");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("IVNTR (paper, Table I)"), "{report}");
    assert!(
        report.contains("| GNN (paper, Table I) | 74.0 | 6.0 |") && report.contains("## Baselines"),
        "{report}"
    );
    assert!(
        report.contains("## Recovered predicates") && report.contains("| 3 | Sees |"),
        "{report}"
    );
    let svg = std::fs::read_to_string(dir.join("success.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("seed 3"));
    assert!(dir.join("model-seed3/model.json").exists());
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(manifest["schema"], "ivntr.run/1");
    // `ivntr table` reads the run back: a row per approach it ran, each beside the paper's.
    let table = String::from_utf8(ok(ivntr(&["table", dir.to_str().unwrap()])).stdout).unwrap();
    for line in [
        "| approach | satellites |",
        "| IVNTR (paper, Table I) | 99.2 / 93.2 / 0.06 |",
        "| GNN (paper, Table I) | 74.0 / 6.0 / 0.92 |",
        "| Random (paper, Table I) | 0.0 / 0.0 / — |",
        "| Grammar (paper, Table I) | 0.0 / 0.0 / — |",
    ] {
        assert!(table.contains(line), "wanted `{line}` in:\n{table}");
    }
    assert!(
        table.contains("| gnn (ours) |") && table.contains("(satellites: 3)"),
        "{table}"
    );
    refused(
        &ivntr(&["table", dir.join("model-seed3").to_str().unwrap()]),
        "cannot read",
    );
    refused(&ivntr(&["run", "satellites", "--seeds", "5..2"]), "--seeds");
    // Baselines added to a finished run (`--resume` with more approaches) give what the run
    // gave that asked for them from the start, without learning the seed again; its tasks
    // planned two at a time (`--eval-threads`) give what one thread gave.
    let later = dir.with_extension("later");
    let small = [
        "--binary-budget",
        "2",
        "--binary-steps",
        "100",
        "--gnn-steps",
        "20",
        "--eval-threads",
        "2",
    ];
    let with = |approaches: &'static str, resume: bool| {
        let mut v = small.to_vec();
        v.extend(["--approach", approaches]);
        if resume {
            v.push("--resume");
        }
        v
    };
    let alone: serde_json::Value =
        serde_json::from_slice(&reduced_run("satellites", &later, &with("random", false)).stdout)
            .expect("json");
    for d in ["train", "test"] {
        let (a, b) = (&row[d], &alone["seeds"][0][d]);
        assert_eq!(
            (&a["solved"], &a["failures"]),
            (&b["solved"], &b["failures"]),
            "{a} vs {b}"
        );
    }
    let learned = dir.join("model-seed3/classifiers.safetensors");
    let kept = later.join("model-seed3/classifiers.safetensors");
    assert_eq!(
        std::fs::read(&kept).unwrap(),
        std::fs::read(&learned).unwrap()
    );
    let stamp = std::fs::metadata(&kept).unwrap().modified().unwrap();
    // Asked for fewer approaches than the run has, resuming is refused.
    refused(
        &ivntr(&reduced_args("satellites", &later, &with("gnn", true))),
        "resume with at least those",
    );
    let added = reduced_run(
        "satellites",
        &later,
        &with("random,gnn,fosae,grammar", true),
    );
    // Not learned again: the model is the one written first.
    assert_eq!(std::fs::metadata(&kept).unwrap().modified().unwrap(), stamp);
    let v2: serde_json::Value = serde_json::from_slice(&added.stdout).expect("json");
    let row2 = &v2["seeds"][0];
    for (a, b) in
        (row["baselines"].as_array().unwrap().iter()).zip(row2["baselines"].as_array().unwrap())
    {
        assert_eq!(a["approach"], b["approach"]);
        for d in ["train", "test"] {
            assert_eq!(
                (&a[d]["solved"], &a[d]["failures"]),
                (&b[d]["solved"], &b[d]["failures"]),
                "{a} vs {b}"
            );
        }
    }
    assert_eq!(row2["baselines"].as_array().unwrap().len(), 4, "{row2}");
    for f in [
        "gnn-seed3/policy.safetensors",
        "grammar-seed3/classifiers.safetensors",
    ] {
        assert_eq!(
            std::fs::read(later.join(f)).unwrap(),
            std::fs::read(dir.join(f)).unwrap(),
            "{f}"
        );
    }
    std::fs::remove_dir_all(&later).ok();
    std::fs::remove_dir_all(&dir).ok();
}

/// Same seed, same model bytes: alone with one thread, or with two threads while another
/// learner loads the machine. No decision of learning reads a clock (selection counts expanded
/// nodes), and every network's initialisation and mini-batches have their own seeded stream.
/// With no candidate vectors at all the learned model has only the given predicates and plans
/// nothing, while the oracle solves the same train tasks: `ivntr run` says the learned
/// abstraction is what fails (in the report's advice).
#[test]
fn run_warns_when_train_success_is_far_below_the_oracles() {
    let dir = std::env::temp_dir().join(format!("ivntr-run-far-{}", std::process::id()));
    let out = ok(ivntr(&[
        "run",
        "satellites",
        "--seeds",
        "0",
        "--demos",
        "10",
        "-n",
        "2",
        "--unary-budget",
        "0",
        "--binary-budget",
        "0",
        "--budget",
        "nodes:300,samples:300",
        "-o",
        dir.to_str().unwrap(),
        "--quiet",
        "--json",
    ]));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let row = &v["seeds"][0];
    assert_eq!(
        (
            row["train"]["solved"].as_u64(),
            row["oracle_train_solved"].as_u64()
        ),
        (Some(0), Some(2)),
        "{row}"
    );
    let warning = "solves 0% of train tasks where the oracle solves 100%";
    assert!(
        (row["advice"].as_array().unwrap().iter()).any(|a| a.as_str().unwrap().contains(warning)),
        "{row}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn same_seed_same_model_bytes_busy_or_idle_at_any_thread_count() {
    let dir = std::env::temp_dir().join(format!("ivntr-determinism-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    write_demos("satellites", 40, &demos);
    let (idle, busy) = (dir.join("idle"), dir.join("busy"));
    learn(&demos, &idle, &["--threads", "1"]);
    // Another learner beside it, on the other spec.
    let blocks = dir.join("blocks.json");
    write_demos("blocks", 30, &blocks);
    let mut load = Command::new(env!("CARGO_BIN_EXE_ivntr"))
        .args([
            "learn",
            "blocks",
            "--demos",
            blocks.to_str().unwrap(),
            "-o",
            dir.join("load").to_str().unwrap(),
            "--quiet",
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    learn(&demos, &busy, &["--threads", "2"]);
    let _ = load.kill();
    let _ = load.wait();
    same_model(&idle, &busy, "an idle 1-thread and a busy 2-thread run");
    std::fs::remove_dir_all(&dir).ok();
}

/// Blocks has larger tasks (six blocks, where training has four or five), so learning plans
/// them with the learned model ([`ivntr_learner::repair`]) and may climb again: that check
/// plans under a count budget, and the model's bytes and the check's report are the same at
/// one thread and at two.
#[test]
fn the_check_on_the_larger_tasks_gives_the_same_model_at_any_thread_count() {
    let dir = std::env::temp_dir().join(format!("ivntr-check-threads-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    write_demos("blocks", 30, &demos);
    let learn_blocks = |out: &Path, threads: &str| {
        let o = learn_spec("blocks", &demos, out, &["--threads", threads]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let checks: Vec<String> = err
            .lines()
            .filter(|l| l.starts_with("check on the larger tasks"))
            .map(str::to_owned)
            .collect();
        assert!(!checks.is_empty(), "no check reported: {err}");
        checks
    };
    let (one, two) = (dir.join("one"), dir.join("two"));
    assert_eq!(learn_blocks(&one, "1"), learn_blocks(&two, "2"));
    same_model(&one, &two, "a 1-thread and a 2-thread run");
    std::fs::remove_dir_all(&dir).ok();
}

/// `ivntr table --domains`: one `ivntr run` per domain and seed under `-o DIR`, kept and not
/// recomputed when asked again; `--jobs` lists the unfinished cells' commands and `--collect`
/// assembles the same table from the cells.
#[test]
fn table_runs_its_cells_once_and_lists_the_rest() {
    let dir = std::env::temp_dir().join(format!("ivntr-table-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let d = dir.to_str().unwrap();
    let args = |seeds: &'static str, extra: &[&'static str]| {
        let mut v = vec![
            "table",
            "--domains",
            "satellites",
            "--seeds",
            seeds,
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
            "--baselines",
            "random",
            "--budget",
            BUDGET,
            "--quiet",
            "-o",
            d,
        ];
        v.extend_from_slice(extra);
        v
    };
    let first = ok(ivntr(&args("3", &[])));
    let table = String::from_utf8(first.stdout).unwrap();
    assert!(table.contains("| random (ours) |"), "{table}");
    assert!(table.contains("(satellites: 3)"), "{table}");
    let model = dir.join("satellites/seed3/model-seed3/model.json");
    let written = std::fs::read(&model).unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("table.md")).unwrap(),
        table
    );
    let svg = std::fs::read_to_string(dir.join("table-satellites.svg"))
        .unwrap()
        .replace('\n', "");
    for label in ["ivntr", "ivntr (paper)", "random", "random (paper)"] {
        assert!(
            svg.contains(&format!(">{label}<")),
            "{label} missing from the chart"
        );
    }
    // Asked again, the finished cell is kept: the same table, the model not rewritten.
    let again = ok(ivntr(&args("3", &[])));
    assert!(String::from_utf8_lossy(&again.stderr).contains("finished earlier, kept"));
    assert_eq!(String::from_utf8(again.stdout).unwrap(), table);
    assert_eq!(std::fs::read(&model).unwrap(), written);
    // The cells of seeds 3 and 4 still to run: only seed 4's, as one command each.
    let jobs = String::from_utf8(ok(ivntr(&args("3..5", &["--jobs"]))).stdout).unwrap();
    let lines: Vec<&str> = jobs.lines().collect();
    assert_eq!(lines.len(), 1, "{jobs}");
    assert!(
        lines[0].starts_with("ivntr table --domains satellites --seeds 4 -n 2 --demos 20"),
        "{jobs}"
    );
    assert!(
        lines[0].contains("--approach random")
            && lines[0].contains(&format!("--budget {BUDGET}"))
            && lines[0].ends_with(d),
        "{jobs}"
    );
    // Asked for one more approach, the finished cell is listed too (it resumes, adding it).
    let more = String::from_utf8(ok(ivntr(&args("3..5", &["--jobs", "--approach", "gnn"]))).stdout)
        .unwrap();
    let lines: Vec<&str> = more.lines().collect();
    assert_eq!(lines.len(), 2, "{more}");
    assert!(
        lines[0].contains("--seeds 3 ") && lines[0].contains("--approach random,gnn"),
        "{more}"
    );
    let collected = String::from_utf8(ok(ivntr(&["table", "--collect", d])).stdout).unwrap();
    assert_eq!(collected, table);
    // `--json`, for scripts: the same cells as fractions, with the paper's beside them.
    let v: serde_json::Value =
        serde_json::from_slice(&ok(ivntr(&["table", "--collect", d, "--json"])).stdout).unwrap();
    let column = &v["domains"][0];
    assert_eq!(column["domain"], "satellites", "{v}");
    let approaches = column["approaches"].as_array().unwrap();
    assert_eq!(approaches[0]["approach"], "ivntr", "{v}");
    assert_eq!(approaches[0]["paper"]["test"], 0.932, "{v}");
    assert_eq!(approaches[1]["approach"], "random", "{v}");
    assert_eq!(approaches[1]["seeds"], serde_json::json!([3]), "{v}");
    let percent = |a: &serde_json::Value| format!("{:.1}", 100.0 * a.as_f64().unwrap());
    assert!(
        table.contains(&format!(
            "| random (ours) | {} / {} ",
            percent(&approaches[1]["mean_train_success"]),
            percent(&approaches[1]["mean_test_success"])
        )),
        "{v}\n{table}"
    );
    // Two run directories of one domain make one column: IVNTR over the seeds of both, a
    // baseline over the seeds that have it, and the table says which those are.
    let cell: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("satellites/seed3/run.json")).unwrap())
            .unwrap();
    let (a, b) = (dir.join("only-ivntr"), dir.join("with-random"));
    let mut without = cell.clone();
    without["seeds"][0]["baselines"] = serde_json::json!([]);
    let mut other_seed = cell.clone();
    other_seed["seeds"][0]["seed"] = serde_json::json!(4);
    for (path, v) in [(&a, &without), (&b, &other_seed)] {
        std::fs::create_dir_all(path).unwrap();
        std::fs::write(path.join("run.json"), serde_json::to_vec(v).unwrap()).unwrap();
    }
    let merged =
        String::from_utf8(ok(ivntr(&["table", a.to_str().unwrap(), b.to_str().unwrap()])).stdout)
            .unwrap();
    assert_eq!(merged.matches("| random (ours) |").count(), 1, "{merged}");
    assert!(
        merged.contains("(satellites: 3, 4, random only 4)"),
        "{merged}"
    );
    assert_eq!(
        merged.lines().next(),
        Some("| approach | satellites |"),
        "one column: {merged}"
    );
    refused(
        &ivntr(&["table", "--domains", "satellites"]),
        "needs -o DIR",
    );
    refused(&ivntr(&["table"]), "give run directories");
    std::fs::remove_dir_all(&dir).ok();
}

/// A rehearsed selection (`--rehearse`: its larger tasks refined, and after a charged
/// rehearsal the climb again, scored on worker threads) gives the same bytes at 1 and 2
/// threads, records that it rehearsed, and plans. Blocks, whose training counts vary, has
/// larger tasks to rehearse on (Satellites' are fixed).
#[test]
fn a_rehearsed_selection_is_the_same_at_any_thread_count() {
    let dir = std::env::temp_dir().join(format!("ivntr-rehearse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    write_demos("blocks", 20, &demos);
    let rehearsed = |threads: &str| {
        let out = dir.join(format!("rehearsed-{threads}"));
        let o = ok(ivntr(&[
            "learn",
            "blocks",
            "--demos",
            demos.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--unary-budget",
            "4",
            "--binary-budget",
            "4",
            "--binary-steps",
            "150",
            "--rehearse",
            "--threads",
            threads,
            "--quiet",
        ]));
        (out, String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let ((one, said), (two, _)) = (rehearsed("1"), rehearsed("2"));
    assert!(said.contains("rehearsal on the larger tasks"), "{said}");
    same_model(&one, &two, "rehearsed selections at 1 and 2 threads");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("model.json")).unwrap()).unwrap();
    assert_eq!(m["selection"]["rehearsed"], true, "{}", m["selection"]);
    ok(eval_with("blocks", &one));
    std::fs::remove_dir_all(&dir).ok();
}

/// `ivntr run --rehearse` says what the rehearsals did: a line per rehearsal in each seed's
/// row of run.json and in report.md, which also names the experimental setting.
#[test]
fn a_rehearsed_run_reports_its_rehearsals() {
    let dir = std::env::temp_dir().join(format!("ivntr-run-rehearsed-{}", std::process::id()));
    let out = reduced_run(
        "blocks",
        &dir,
        &[
            "--binary-budget",
            "4",
            "--binary-steps",
            "150",
            "--rehearse",
        ],
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let lines: Vec<&str> = v["seeds"][0]["rehearsals"]
        .as_array()
        .unwrap_or_else(|| panic!("no rehearsals in {}", v["seeds"][0]))
        .iter()
        .map(|l| l.as_str().unwrap())
        .collect();
    assert!(
        lines
            .first()
            .is_some_and(|l| l.starts_with("rehearsal on the larger tasks: ")),
        "{lines:?}"
    );
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("## Rehearsals\n\n- seed 3: rehearsal on the larger tasks: "),
        "{report}"
    );
    assert!(
        report.contains("--rehearse (selection rehearses"),
        "{report}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
