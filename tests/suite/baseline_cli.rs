//! `ivntr baseline --approach gnn|transformer|fosae` and `--approach gnn` end to end on a
//! small policy: the policy directory is deterministic, shooting with it is reproducible under
//! a sample budget, and a missing flag, a policy of another spec, a tampered manifest or truncated weights are
//! refused with a message.

use crate::support::{SMALL, run as ivntr, run_ok};
use std::path::Path;
use std::process::Output;

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "wanted `{needle}` in: {err}");
}

fn train(spec: &str, demos: &Path, out: &Path) -> Output {
    train_as("gnn", spec, demos, out)
}

fn train_as(approach: &str, spec: &str, demos: &Path, out: &Path) -> Output {
    run_ok(&[&baseline_args(approach, spec, demos, out)[..], &["--json"]].concat())
}

/// `ivntr baseline`'s arguments for a small policy (30 steps, width 16).
fn baseline_args<'a>(
    approach: &'a str,
    spec: &'a str,
    demos: &'a Path,
    out: &'a Path,
) -> Vec<&'a str> {
    vec![
        "baseline",
        spec,
        "--approach",
        approach,
        "--demos",
        demos.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--steps",
        "30",
        "--hidden",
        "16",
    ]
}

fn eval(policy: &Path, model: &Path) -> Output {
    eval_as("gnn", policy, model)
}

fn eval_as(approach: &str, policy: &Path, model: &Path) -> Output {
    shoot_with(approach, &["--policy", policy.to_str().unwrap()], model)
}

/// `ivntr eval` of two Satellites train tasks under a sample budget, with `policy_args`.
fn shoot_with(approach: &str, policy_args: &[&str], model: &Path) -> Output {
    let mut args = vec![
        "eval",
        "satellites",
        "--dist",
        "train",
        "-n",
        "2",
        "--approach",
        approach,
    ];
    args.extend_from_slice(policy_args);
    args.extend([
        "--model",
        model.to_str().unwrap(),
        "--max-samples",
        "300",
        "--timeout",
        "60",
        "--json",
    ]);
    ivntr(&args)
}

#[test]
fn a_gnn_policy_trains_deterministically_shoots_reproducibly_and_refuses_bad_files() {
    let dir = std::env::temp_dir().join(format!("ivntr-baseline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    let d = demos.to_str().unwrap();
    run_ok(&["demos", "satellites", "-n", "20", "--quiet", "-o", d]);
    let model = dir.join("model");
    let mut learn = vec![
        "learn",
        "satellites",
        "--demos",
        d,
        "-o",
        model.to_str().unwrap(),
        "--quiet",
    ];
    learn.extend_from_slice(&SMALL);
    run_ok(&learn);

    let (a, b) = (dir.join("a"), dir.join("b"));
    let printed = train("satellites", &demos, &a);
    train("satellites", &demos, &b);
    for f in ["policy.json", "policy.safetensors"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs between two runs with the same seed"
        );
    }
    let v: serde_json::Value = serde_json::from_slice(&printed.stdout).expect("json");
    assert_eq!(v["schema"], "ivntr.policy/1");
    assert_eq!(
        (v["hidden"].as_u64(), v["depth"].as_u64()),
        (Some(16), Some(3))
    );
    assert!(v["seconds"].as_f64().is_some(), "{v}");
    let t = &v["training"];
    assert!(t["examples"].as_u64().unwrap() > 0 && t["validation"].as_u64().unwrap() > 0);

    let shoot = || {
        let v: serde_json::Value =
            serde_json::from_slice(&run_ok_out(eval(&a, &model)).stdout).expect("json");
        assert_eq!(v["approach"], "gnn");
        assert_eq!(v["tasks"], 2);
        (v["solved"].clone(), v["failures"].clone())
    };
    let first = shoot();
    assert_eq!(first, shoot());

    // With `--model`, the policy directory carries the model's files and `--model DIR` alone
    // names everything the shooting needs: the same policy bytes, the same outcome.
    let with = dir.join("with-model");
    run_ok(
        &[
            &baseline_args("gnn", "satellites", &demos, &with)[..],
            &["--model", model.to_str().unwrap()],
        ]
        .concat(),
    );
    for f in ["policy.json", "policy.safetensors"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(with.join(f)).unwrap(),
            "{f}: --model changed the policy"
        );
    }
    for f in ["model.json", "samplers.safetensors"] {
        assert_eq!(
            std::fs::read(model.join(f)).unwrap(),
            std::fs::read(with.join(f)).unwrap(),
            "{f} is not the model's"
        );
    }
    let alone: serde_json::Value =
        serde_json::from_slice(&run_ok_out(shoot_with("gnn", &[], &with)).stdout).expect("json");
    assert_eq!(first, (alone["solved"].clone(), alone["failures"].clone()));
    // It holds a model, but `learn` does not take it for one to replace.
    refused(
        &ivntr(&[
            "learn",
            "satellites",
            "--demos",
            d,
            "-o",
            with.to_str().unwrap(),
        ]),
        "holds a baseline policy",
    );
    assert!(with.join("policy.json").exists());

    // The Transformer trains, shoots and reports under its own name; a GNN policy is not one.
    let tf = dir.join("tf");
    let printed = train_as("transformer", "satellites", &demos, &tf);
    let t: serde_json::Value = serde_json::from_slice(&printed.stdout).expect("json");
    assert_eq!(
        (t["approach"].as_str(), t["depth"].as_u64()),
        (Some("transformer"), Some(2))
    );
    let e: serde_json::Value =
        serde_json::from_slice(&run_ok_out(eval_as("transformer", &tf, &model)).stdout)
            .expect("json");
    assert_eq!(
        (e["approach"].as_str(), e["tasks"].as_u64()),
        (Some("transformer"), Some(2))
    );
    refused(
        &eval_as("transformer", &a, &model),
        "holds a gnn policy, not a transformer one",
    );

    // FOSAE: the autoencoder's sizes in the manifest, its bits in the global row; it shoots
    // under its own name, and a GNN policy is not one (nor the other way round).
    let fo = dir.join("fosae");
    let printed = train_as("fosae", "satellites", &demos, &fo);
    let f: serde_json::Value = serde_json::from_slice(&printed.stdout).expect("json");
    assert_eq!(f["approach"], "fosae");
    assert_eq!(f["sae"]["units"].as_u64(), Some(8), "{f}");
    assert!(f["training"]["sae"]["loss"].as_f64().is_some(), "{f}");
    assert_eq!(
        f["global_dim"].as_u64().unwrap(),
        v["global_dim"].as_u64().unwrap() + 64
    );
    let e: serde_json::Value =
        serde_json::from_slice(&run_ok_out(eval_as("fosae", &fo, &model)).stdout).expect("json");
    assert_eq!(
        (e["approach"].as_str(), e["tasks"].as_u64()),
        (Some("fosae"), Some(2))
    );
    refused(
        &eval_as("fosae", &a, &model),
        "holds a gnn policy, not a fosae one",
    );
    refused(
        &eval_as("gnn", &fo, &model),
        "holds a fosae policy, not a gnn one",
    );

    // Flags.
    let base = ["eval", "satellites", "--dist", "train", "--approach"];
    let m = model.to_str().unwrap();
    let p = a.to_str().unwrap();
    refused(
        &ivntr(&[&base[..], &["gnn", "--model", m]].concat()),
        "--approach gnn needs --policy DIR",
    );
    refused(
        &ivntr(
            &[
                &baseline_args("gnn", "satellites", &demos, &dir.join("never"))[..],
                &["--model", dir.join("missing").to_str().unwrap()],
            ]
            .concat(),
        ),
        "missing",
    );
    assert!(
        !dir.join("never").exists(),
        "a wrong --model left an output behind"
    );
    refused(
        &ivntr(&[
            "baseline",
            "satellites",
            "--approach",
            "grammar",
            "--demos",
            d,
            "-o",
            dir.join("never").to_str().unwrap(),
            "--model",
            m,
        ]),
        "the grammar learns its own model",
    );
    refused(
        &ivntr(&[&base[..], &["gnn", "--policy", p]].concat()),
        "--approach gnn needs --model DIR",
    );
    refused(
        &ivntr(&[&base[..], &["ivntr", "--model", m, "--policy", p]].concat()),
        "--policy is only used with --approach gnn, transformer or fosae",
    );

    // A policy of another spec.
    let blocks_demos = dir.join("blocks.json");
    run_ok(&[
        "demos",
        "blocks",
        "-n",
        "5",
        "--quiet",
        "-o",
        blocks_demos.to_str().unwrap(),
    ]);
    let other = dir.join("other");
    train("blocks", &blocks_demos, &other);
    refused(&eval(&other, &model), "made from a different spec");

    // A tampered manifest: the graphs' width no longer matches the spec's.
    let tampered = dir.join("tampered");
    std::fs::create_dir_all(&tampered).unwrap();
    let manifest = std::fs::read_to_string(a.join("policy.json")).unwrap();
    let node_dim = v["node_dim"].as_u64().unwrap();
    std::fs::write(
        tampered.join("policy.json"),
        manifest.replace(
            &format!("\"node_dim\": {node_dim}"),
            &format!("\"node_dim\": {}", node_dim + 1),
        ),
    )
    .unwrap();
    std::fs::copy(
        a.join("policy.safetensors"),
        tampered.join("policy.safetensors"),
    )
    .unwrap();
    refused(&eval(&tampered, &model), "node_dim");

    // Truncated weights.
    let weights = std::fs::read(a.join("policy.safetensors")).unwrap();
    std::fs::write(
        tampered.join("policy.json"),
        std::fs::read(a.join("policy.json")).unwrap(),
    )
    .unwrap();
    std::fs::write(
        tampered.join("policy.safetensors"),
        &weights[..weights.len() / 2],
    )
    .unwrap();
    refused(&eval(&tampered, &model), "policy.safetensors");

    // An output directory holding something else is not replaced.
    let foreign = dir.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let out = ivntr(&[
        "baseline",
        "satellites",
        "--approach",
        "gnn",
        "--demos",
        d,
        "-o",
        foreign.to_str().unwrap(),
        "--steps",
        "1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn run_ok_out(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The Sorting example's spec.
const SORTING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/sorting.ivn");

/// 40 Sorting demonstrations (seed 1) in `dir`, which is created: the file.
fn sorting_demos(dir: &Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let demos = dir.join("demos.json");
    let d = demos.to_str().unwrap();
    run_ok(&[
        "demos", SORTING, "-n", "40", "--seed", "1", "--quiet", "-o", d,
    ]);
    demos
}

/// The grammar baseline learned on Sorting from `demos` (seed 1) into `out`.
fn sorting_grammar(spec: &str, demos: &str, out: &Path) -> Output {
    run_ok(&[
        "baseline",
        spec,
        "--approach",
        "grammar",
        "--demos",
        demos,
        "--seed",
        "1",
        "-o",
        out.to_str().unwrap(),
    ])
}

/// How many of ten Sorting train tasks `approach` solves with the samplers (and dummy
/// operators) of `model`, and `policy` where it needs one, under a budget of nodes and samples,
/// so that the count is the same on any machine.
fn sorting_solved(spec: &str, approach: &str, model: &Path, policy: Option<&Path>) -> u64 {
    let mut args = vec![
        "eval",
        spec,
        "--approach",
        approach,
        "--model",
        model.to_str().unwrap(),
        "--dist",
        "train",
        "-n",
        "10",
        "--seed",
        "1",
        "--budget",
        "nodes:5000,samples:500",
        "--json",
    ];
    if let Some(p) = policy {
        args.extend(["--policy", p.to_str().unwrap()]);
    }
    let v: serde_json::Value = serde_json::from_slice(&run_ok(&args).stdout).unwrap();
    assert_eq!(v["approach"], approach);
    v["solved"].as_u64().unwrap()
}

/// `ivntr baseline sorting --approach grammar` on few demonstrations: the model is the same
/// bytes twice, plans as `--approach grammar`, beats Random on its own dummy operators, and
/// refuses the networks' options.
#[test]
fn a_grammar_model_learns_deterministically_and_beats_random() {
    let dir = std::env::temp_dir().join(format!("ivntr-grammar-{}", std::process::id()));
    let (spec, demos) = (SORTING, sorting_demos(&dir));
    let d = demos.to_str().unwrap();
    let learn = |out: &Path| sorting_grammar(spec, d, out);
    let (a, b) = (dir.join("a"), dir.join("b"));
    learn(&a);
    learn(&b);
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
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("model.json")).unwrap()).unwrap();
    // Grammar predicates are unary inequalities, their negations and their quantifications.
    for c in m["pool"]["candidates"].as_array().unwrap() {
        assert!(c["types"].as_array().unwrap().len() <= 1, "{c}");
    }
    let solved = |approach: &str| sorting_solved(spec, approach, &a, None);
    let (grammar, random) = (solved("grammar"), solved("random"));
    assert!(
        grammar >= 8 && grammar > random,
        "grammar {grammar}/10, random {random}/10"
    );
    refused(
        &ivntr(&[
            "baseline",
            spec,
            "--approach",
            "grammar",
            "--demos",
            d,
            "-o",
            dir.join("c").to_str().unwrap(),
            "--steps",
            "5",
        ]),
        "the grammar trains no network",
    );
}

/// Each cloned policy (GNN, Transformer, FOSAE), trained briefly on few Sorting
/// demonstrations, solves more of ten train tasks than Random does with the same samplers
/// (a grammar model's) and dummy operators, and at least six: a real floor. The budget of
/// samples makes the outcomes the same on any machine (measured when written: GNN 10,
/// Transformer 8, FOSAE 8, Random 0).
#[test]
fn the_cloned_policies_beat_random_on_sorting() {
    let dir = std::env::temp_dir().join(format!("ivntr-clones-{}", std::process::id()));
    let (spec, demos) = (SORTING, sorting_demos(&dir));
    let d = demos.to_str().unwrap();
    let samplers = dir.join("grammar");
    sorting_grammar(spec, d, &samplers);
    let solved =
        |approach: &str, policy: Option<&Path>| sorting_solved(spec, approach, &samplers, policy);
    let random = solved("random", None);
    for approach in ["gnn", "transformer", "fosae"] {
        let policy = dir.join(approach);
        run_ok(&[
            "baseline",
            spec,
            "--approach",
            approach,
            "--demos",
            d,
            "--seed",
            "1",
            "--steps",
            "300",
            "--hidden",
            "32",
            "-o",
            policy.to_str().unwrap(),
        ]);
        let n = solved(approach, Some(&policy));
        assert!(
            n >= 6 && n > random,
            "{approach} solves {n}/10, random {random}/10"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
