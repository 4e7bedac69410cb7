//! The whole learned pipeline through the CLI — demonstrations, invention, selection, operators
//! and samplers, then planning held-out tasks, every plan executed and its goal checked — with
//! a success floor: on a reduced budget for the bundled Satellites and for the same domain with
//! its declarations in other orders (oracle predicates first, given ones interleaved, goal
//! predicates last, types reversed); with the default settings for Measure-Mul; on fewer
//! demonstrations for Climb-Measure and Climb-Transport.
//!
//! Heavy (a few minutes on two cores): `#[ignore]`d in the default tier, run by `.ci/run` with
//! `cargo test --workspace --release -- --ignored heavy_`. The two Climb ones are long (6 to
//! 10 minutes each on two cores, and they doubled CI's time to 57 minutes): named `long_`,
//! they are run by hand before a change to invention or selection lands,
//! `cargo test --release --test suite -- --ignored long_`.

use std::path::Path;

use crate::support::run_ok as ivntr;

/// Learns `spec` from 60 demonstrations of seed 1 with 400 steps per binary candidate (the
/// other budgets are the defaults) and returns the tasks solved of 10 train and 10 test tasks.
fn learned_success(spec: &str, dir: &Path) -> (u64, u64) {
    learned_success_with(spec, dir, 60, 1, &["--binary-steps", "400"])
}

/// [`learned_success`] from `n_demos` demonstrations of `seed`, with `settings` for `learn`.
fn learned_success_with(
    spec: &str,
    dir: &Path,
    n_demos: u64,
    seed: u64,
    settings: &[&str],
) -> (u64, u64) {
    std::fs::create_dir_all(dir).unwrap();
    let (demos, model) = (dir.join("demos.json"), dir.join("model"));
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (n, seed) = (n_demos.to_string(), seed.to_string());
    ivntr(&[
        "demos",
        spec,
        "-n",
        &n,
        "--seed",
        &seed,
        "--quiet",
        "-o",
        &s(&demos),
    ]);
    let mut learn = vec![
        "learn".to_string(),
        spec.into(),
        "--demos".into(),
        s(&demos),
        "-o".into(),
        s(&model),
        "--seed".into(),
        seed.clone(),
        "--quiet".into(),
    ];
    learn.extend(settings.iter().map(|a| a.to_string()));
    ivntr(&learn.iter().map(String::as_str).collect::<Vec<_>>());
    let solved = |dist: &str| {
        let out = ivntr(&[
            "eval",
            spec,
            "--approach",
            "ivntr",
            "--model",
            &s(&model),
            "--dist",
            dist,
            "-n",
            "10",
            "--seed",
            &seed,
            "--json",
        ]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        eprintln!("{spec} {dist}: {v}");
        v["solved"].as_u64().unwrap()
    };
    (solved("train"), solved("test"))
}

#[test]
#[ignore = "heavy: learns two models"]
fn heavy_learned_satellites_plans_held_out_tasks_whatever_the_declaration_order() {
    let root = std::env::temp_dir().join(format!("ivntr-e2e-{}", std::process::id()));
    let reordered = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/reordered/satellites.ivn"
    );
    // Floors well under what these budgets reach (10/10 and 9/10 for both when written), far
    // above what a broken pipeline gets (0/10 with the goal read in the spec's predicate ids).
    for (spec, dir) in [("satellites", "bundled"), (reordered, "reordered")] {
        let (train, test) = learned_success(spec, &root.join(dir));
        assert!(train >= 8, "{dir}: {train}/10 train tasks");
        assert!(test >= 7, "{dir}: {test}/10 test tasks");
    }
    std::fs::remove_dir_all(&root).ok();
}

#[test]
#[ignore = "heavy: learns a Measure-Mul model with the default settings"]
fn heavy_measure_mul_learns_with_the_default_settings() {
    let dir = std::env::temp_dir().join(format!("ivntr-e2e-mm-{}", std::process::id()));
    // The default data and budgets: fewer demonstrations miss "the hand sees the target" (100
    // demonstrations of seed 1 solved 0/10), and that is the whole domain. Development seed 2
    // solved 50/50 train and test tasks; a broken invention or selection solves none.
    let (train, test) = learned_success_with("measure-mul", &dir, 500, 2, &[]);
    assert!(train >= 8, "{train}/10 train tasks");
    assert!(test >= 8, "{test}/10 test tasks");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
#[ignore = "long: learns a Climb-Measure model (run by hand, not by CI)"]
fn long_climb_measure_learns_from_fewer_demonstrations() {
    let dir = std::env::temp_dir().join(format!("ivntr-e2e-cm-{}", std::process::id()));
    // 200 demonstrations (the default is 500) and the default budgets: development seed 3
    // solved 10/10 train and 8/10 test tasks (the two others timed out); the whole test took
    // 379 s beside another learning run on two cores. At e684cd6, 10/10 and 4/10 (two
    // unreachable, four timeouts, evaluated beside a learning run): the test floor is at the
    // edge there. Floors well under that, far above a broken
    // invention or selection (0/10: without a predicate for "the hand sees the target",
    // Measure never becomes applicable).
    let (train, test) = learned_success_with("climb-measure", &dir, 200, 3, &[]);
    assert!(train >= 7, "{train}/10 train tasks");
    assert!(test >= 4, "{test}/10 test tasks");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
#[ignore = "long: learns a Climb-Transport model (run by hand, not by CI)"]
fn long_climb_transport_learns_from_fewer_demonstrations() {
    let dir = std::env::temp_dir().join(format!("ivntr-e2e-ct-{}", std::process::id()));
    // 200 demonstrations (the default is 500) and the default budgets: development seed 1
    // solved 10/10 train and 5/10 test tasks (four search-exhausted, one timeout; README § Climb
    // on the two-stair test tasks); the test took 614 s beside a learning run on two cores. A train
    // floor that needs the stair routines (about half the train tasks use a stair) and a test
    // floor under what it solved.
    let (train, test) = learned_success_with("climb-transport", &dir, 200, 1, &[]);
    assert!(train >= 7, "{train}/10 train tasks");
    assert!(test >= 3, "{test}/10 test tasks");
    std::fs::remove_dir_all(&dir).ok();
}
