//! No command loses work: `-o` never replaces a directory that holds something else, a killed
//! `learn` leaves the old model loadable, an interrupted invention resumes from its checkpoint
//! to the same bytes, and `ivntr run --resume` recomputes only the seeds that did not finish.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::support::{SMALL, bin, run as ivntr};

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn refused(out: &Output, needle: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains(needle), "wanted `{needle}` in: {err}");
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ivntr-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn demos(dir: &Path, n: &str) -> PathBuf {
    let d = dir.join("demos.json");
    ok(ivntr(&[
        "demos",
        "satellites",
        "-n",
        n,
        "--quiet",
        "-o",
        s(&d),
    ]));
    d
}

fn learn_args<'a>(demos: &'a Path, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec![
        "learn",
        "satellites",
        "--demos",
        s(demos),
        "-o",
        s(out),
        "--quiet",
    ];
    a.extend_from_slice(extra);
    a
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().to_string(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Waits until `done` holds or `limit` passes; returns whether it held.
fn wait_for(limit: Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if done() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

fn spawn(args: &[&str]) -> Child {
    bin()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("starts")
}

fn leftovers(parent: &Path, name: &str) -> Vec<String> {
    std::fs::read_dir(parent)
        .unwrap()
        .filter_map(|e| {
            let n = e.ok()?.file_name().to_string_lossy().to_string();
            (n.starts_with(&format!(".{name}.tmp"))).then_some(n)
        })
        .collect()
}

#[test]
fn output_directories_that_hold_something_else_are_refused_and_left_intact() {
    let dir = scratch("foreign");
    let d = demos(&dir, "12");
    let foreign = dir.join("docs");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.md"), b"my notes").unwrap();
    let before = files(&foreign);
    refused(
        &ivntr(&learn_args(&d, &foreign, &SMALL)),
        "does not hold a model",
    );
    let mut inv = vec![
        "invent",
        "satellites",
        "--demos",
        s(&d),
        "-o",
        s(&foreign),
        "--quiet",
    ];
    inv.extend_from_slice(&SMALL);
    refused(&ivntr(&inv), "does not hold a predicate pool");
    refused(
        &ivntr(&[
            "run",
            "satellites",
            "--seeds",
            "0",
            "--demos",
            "5",
            "-o",
            s(&foreign),
        ]),
        "does not hold an `ivntr run`",
    );
    assert_eq!(files(&foreign), before, "the foreign directory changed");
    // A file where a directory would go.
    let file = dir.join("a-file");
    std::fs::write(&file, b"x").unwrap();
    refused(&ivntr(&learn_args(&d, &file, &SMALL)), "not a directory");
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
    // A model directory is replaced by a model; --force replaces anything.
    let model = dir.join("model");
    ok(ivntr(&learn_args(&d, &model, &SMALL)));
    ok(ivntr(&learn_args(&d, &model, &SMALL)));
    let mut forced = learn_args(&d, &foreign, &SMALL);
    forced.push("--force");
    ok(ivntr(&forced));
    assert!(foreign.join("model.json").exists() && !foreign.join("notes.md").exists());
    assert!(leftovers(&dir, "model").is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_killed_learn_leaves_the_old_model_and_resumes_to_the_same_bytes() {
    let dir = scratch("killed");
    let d = demos(&dir, "30");
    // The uninterrupted result, for comparison.
    let clean = dir.join("clean");
    let bigger = [
        "--unary-budget",
        "12",
        "--binary-budget",
        "6",
        "--binary-steps",
        "150",
    ];
    ok(ivntr(&learn_args(&d, &clean, &bigger)));
    // An old model, then a learn into the same directory, killed during invention once a
    // group has been checkpointed.
    let model = dir.join("model");
    ok(ivntr(&learn_args(&d, &model, &SMALL)));
    let old = files(&model);
    let checkpoint = dir.join(".model.checkpoint");
    let mut child = spawn(&learn_args(&d, &model, &bigger));
    let checkpointed = wait_for(Duration::from_secs(120), || {
        checkpoint.join("group-000.json").exists()
    });
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(checkpointed, "no group was checkpointed");
    assert_eq!(files(&model), old, "the old model changed");
    ok(ivntr(&[
        "eval",
        "satellites",
        "--approach",
        "ivntr",
        "--model",
        s(&model),
        "--dist",
        "train",
        "-n",
        "1",
        "--timeout",
        "2",
    ]));
    // Resuming continues from the checkpoint and gives the uninterrupted bytes.
    let out = ok(bin()
        .args(learn_args(&d, &model, &bigger))
        .output()
        .unwrap());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("resumed"), "{err}");
    assert_eq!(files(&model), files(&clean), "a resumed learn differs");
    assert!(
        !checkpoint.exists(),
        "the checkpoint is removed once the model is written"
    );
    assert!(leftovers(&dir, "model").is_empty(), "temporaries left");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_interrupted_learn_removes_its_temporaries_and_keeps_the_old_model() {
    let dir = scratch("sigint");
    let d = demos(&dir, "20");
    let model = dir.join("model");
    ok(ivntr(&learn_args(&d, &model, &SMALL)));
    let old = files(&model);
    let mut child = spawn(&learn_args(&d, &model, &["--binary-steps", "3000"]));
    std::thread::sleep(Duration::from_millis(1500));
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
    assert_eq!(files(&model), old);
    assert!(leftovers(&dir, "model").is_empty());
    std::fs::remove_dir_all(&dir).ok();
}

fn rows_without_timings(run_json: &Path) -> Vec<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(run_json).unwrap()).unwrap();
    v["seeds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let mut r = r.clone();
            let o = r.as_object_mut().unwrap();
            o.remove("seconds");
            // Where the kill fell inside an invention, the resumed seed says how many groups
            // its checkpoint gave: when, not what.
            o.remove("resumed_groups");
            for d in ["train", "test"] {
                let x = o[d].as_object_mut().unwrap();
                x.remove("median_plan_seconds");
                x.remove("max_plan_seconds");
            }
            r
        })
        .collect()
}

#[test]
fn run_resume_recomputes_only_the_unfinished_seeds() {
    let dir = scratch("resume");
    let run = |out: &Path, extra: &[&str]| {
        let n = if extra.contains(&"--other-n") {
            "3"
        } else {
            "2"
        };
        let extra: Vec<&str> = extra
            .iter()
            .copied()
            .filter(|x| *x != "--other-n")
            .collect();
        let mut a = vec![
            "run",
            "satellites",
            "--seeds",
            "1..3",
            "--demos",
            "15",
            "-n",
            n,
            "-o",
            s(out),
            "--quiet",
        ];
        a.extend_from_slice(&SMALL);
        a.extend_from_slice(&extra);
        a.iter().map(|x| x.to_string()).collect::<Vec<_>>()
    };
    let clean = dir.join("clean");
    ok(bin().args(run(&clean, &[])).output().unwrap());
    let killed = dir.join("killed");
    let mut child = bin()
        .args(run(&killed, &[]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let manifest = killed.join("run.json");
    let one_done = wait_for(Duration::from_secs(300), || {
        std::fs::read(&manifest)
            .ok()
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .is_some_and(|v| v["seeds"].as_array().is_some_and(|a| a.len() == 1))
    });
    // Killed, where the timing allows, once seed 2 has checkpointed a group, so that resuming
    // also takes groups from its checkpoint.
    wait_for(Duration::from_secs(30), || {
        killed.join(".seed2.checkpoint/group-000.json").exists()
    });
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(one_done, "the first seed did not finish");
    // The groups of seed 2 that were checkpointed when the kill came (a group's JSON is
    // written after its weights, so each one listed is whole).
    let checkpointed = std::fs::read_dir(killed.join(".seed2.checkpoint")).map_or(0, |d| {
        d.filter_map(Result::ok)
            .filter(|e| {
                let name = e.file_name().to_string_lossy().to_string();
                name.starts_with("group-") && name.ends_with(".json")
            })
            .count()
    });
    let first = files(&killed.join("model-seed1"));
    // Without --resume, a run with finished seeds is not thrown away.
    refused(&bin().args(run(&killed, &[])).output().unwrap(), "--resume");
    let out = ok(bin().args(run(&killed, &["--resume"])).output().unwrap());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("seed 1: finished earlier, kept"), "{err}");
    assert_eq!(
        files(&killed.join("model-seed1")),
        first,
        "seed 1 was recomputed"
    );
    assert_eq!(
        rows_without_timings(&killed.join("run.json")),
        rows_without_timings(&clean.join("run.json"))
    );
    // The resumed seed says how much of its invention the checkpoint gave, so that its
    // learning time is not read as a whole seed's.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&manifest).unwrap()).unwrap();
    let resumed = v["seeds"][1]["resumed_groups"].as_u64().unwrap_or(0);
    assert_eq!(resumed, checkpointed as u64, "{}", v["seeds"][1]);
    let report = std::fs::read_to_string(killed.join("report.md")).unwrap();
    assert_eq!(
        report.contains("invention groups from a checkpoint"),
        checkpointed > 0,
        "{checkpointed} groups checkpointed; {report}"
    );
    eprintln!("seed 2 resumed {checkpointed} groups from its checkpoint");
    // Settings that differ are not resumed.
    refused(
        &bin()
            .args(run(&killed, &["--resume", "--other-n"]))
            .output()
            .unwrap(),
        "other settings",
    );
    // Nor is a run with another selection (`--rehearse` chooses other predicates).
    refused(
        &bin()
            .args(run(&killed, &["--resume", "--rehearse"]))
            .output()
            .unwrap(),
        "other settings",
    );
    std::fs::remove_dir_all(&dir).ok();
}
