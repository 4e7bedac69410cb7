//! Invention in shards: `ivntr invent --shard I/N` on each shard, then `ivntr pool merge`,
//! writes the pool one `ivntr invent` run writes, byte for byte — run one after the other, and
//! side by side under GNU parallel as `docs/` shows; and a merge refuses what it cannot merge.

use std::path::{Path, PathBuf};

use crate::support::{SMALL, run, run_ok};

struct Setup {
    dir: PathBuf,
    demos: PathBuf,
}

fn setup(name: &str) -> Setup {
    let dir = std::env::temp_dir().join(format!("ivntr-shard-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let demos = dir.join("demos.json");
    run_ok(&[
        "demos",
        "satellites",
        "-n",
        "30",
        "--quiet",
        "-o",
        demos.to_str().unwrap(),
    ]);
    Setup { dir, demos }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `ivntr invent satellites --demos D` with the small budgets and `extra`.
fn invent_args<'a>(demos: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["invent", "satellites", "--demos", s(demos), "--quiet"];
    a.extend_from_slice(&SMALL);
    a.extend_from_slice(extra);
    a
}

fn merge_args<'a>(demos: &'a Path, out: &'a Path, shards: &[&'a Path]) -> Vec<&'a str> {
    let mut a = vec![
        "pool",
        "merge",
        "satellites",
        "--demos",
        s(demos),
        "-o",
        s(out),
        "--quiet",
    ];
    a.extend_from_slice(&SMALL);
    a.extend(shards.iter().map(|p| s(p)));
    a
}

fn assert_same_pool(a: &Path, b: &Path) {
    for f in ["pool.json", "pool.safetensors"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn merged_shards_are_the_pool_of_one_run() {
    let t = setup("merge");
    let one = t.dir.join("one");
    run_ok(&invent_args(&t.demos, &["-o", s(&one)]));
    let shards: Vec<PathBuf> = (0..3).map(|i| t.dir.join(format!("s{i}"))).collect();
    for (i, dir) in shards.iter().enumerate() {
        let shard = format!("{i}/3");
        run_ok(&invent_args(&t.demos, &["-o", s(dir), "--shard", &shard]));
        let m: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("shard.json")).unwrap()).unwrap();
        assert_eq!(m["schema"], "ivntr.shard/1");
        assert_eq!(m["complete"], true);
        // Round robin: shard i holds the groups i, i + 3, …
        for g in m["groups"].as_array().unwrap() {
            assert_eq!(g.as_u64().unwrap() % 3, i as u64, "{m}");
        }
    }
    // In any order.
    let merged = t.dir.join("merged");
    let order = [&shards[2], &shards[0], &shards[1]].map(|p| p.as_path());
    run_ok(&merge_args(&t.demos, &merged, &order));
    assert_same_pool(&one, &merged);

    // A shard run again resumes every group and changes nothing.
    let before = std::fs::read(shards[1].join("shard.json")).unwrap();
    let again = run_ok(&invent_args(
        &t.demos,
        &["-o", s(&shards[1]), "--shard", "1/3"],
    ));
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("resumed"),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    assert_eq!(before, std::fs::read(shards[1].join("shard.json")).unwrap());
}

#[test]
fn a_merge_refuses_missing_foreign_and_duplicate_shards() {
    let t = setup("refuse");
    let (a, b) = (t.dir.join("a"), t.dir.join("b"));
    run_ok(&invent_args(&t.demos, &["-o", s(&a), "--shard", "0/2"]));
    run_ok(&invent_args(&t.demos, &["-o", s(&b), "--shard", "1/2"]));
    let out = t.dir.join("out");
    let fails = |args: &[&str], needle: &str| {
        let o = run(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: expected `{needle}` in: {err}"
        );
        assert!(!out.exists(), "a refused merge writes nothing");
    };
    fails(&merge_args(&t.demos, &out, &[&a]), "missing shard 1/2");
    fails(&merge_args(&t.demos, &out, &[&a, &a]), "given twice");
    // Other settings than the shards ran with.
    let mut other = merge_args(&t.demos, &out, &[&a, &b]);
    other.extend(["--seed", "1"]);
    fails(&other, "other inputs");
    // A group's results gone: the merge names the shard to run again.
    let group = std::fs::read_dir(&b)
        .unwrap()
        .filter_map(|e| e.ok())
        .find(|e| e.file_name().to_string_lossy().ends_with(".safetensors"))
        .expect("a group's weights");
    std::fs::remove_file(group.path()).unwrap();
    fails(
        &merge_args(&t.demos, &out, &[&a, &b]),
        "run that shard again",
    );
    // Not a shard at all; a malformed shard argument.
    fails(
        &merge_args(&t.demos, &out, &[&a, &t.dir]),
        "not a shard directory",
    );
    let bad = run(&invent_args(&t.demos, &["-o", s(&out), "--shard", "2/2"]));
    assert_eq!(bad.status.code(), Some(2), "a usage error");
    assert!(String::from_utf8_lossy(&bad.stderr).contains("expected I/N"));
}

/// The one-machine recipe of docs/invention.md: GNU parallel runs the shards side by side.
/// Skipped when GNU parallel is not installed (CI installs it).
#[test]
fn gnu_parallel_runs_the_shards_side_by_side() {
    let have = std::process::Command::new("parallel")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !have {
        assert!(
            std::env::var_os("IVNTR_REQUIRE_PARALLEL").is_none(),
            "GNU parallel is required (IVNTR_REQUIRE_PARALLEL) but not installed"
        );
        eprintln!("skipped: GNU parallel is not installed");
        return;
    }
    let t = setup("parallel");
    let one = t.dir.join("one");
    run_ok(&invent_args(&t.demos, &["-o", s(&one)]));
    let bin = env!("CARGO_BIN_EXE_ivntr");
    let small = SMALL.join(" ");
    let script = format!(
        "parallel --halt now,fail=1 '{bin} invent satellites --demos {demos} --quiet {small} \
         --threads 1 --shard {{}}/3 -o {dir}/shard-{{}}' ::: 0 1 2 && \
         {bin} pool merge satellites --demos {demos} --quiet {small} -o {dir}/merged {dir}/shard-*",
        demos = s(&t.demos),
        dir = s(&t.dir),
    );
    let o = std::process::Command::new("bash")
        .args(["-c", &script])
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_same_pool(&one, &t.dir.join("merged"));
}
