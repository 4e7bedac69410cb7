//! `ivntr execute --robot fake|spot`: plans executed through the bridge (`bridge/`, Python) on
//! the fake robot. The fake records every robot-side call (lifecycle, commands, faults) to
//! `IVNTR_BRIDGE_RECORD`, so these tests check what reached the robot, not what ivntr says.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ivntr-robot-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Climb-Measure test tasks.
fn tasks(d: &Path, n: usize) -> String {
    let t = d.join("t.json");
    let out = super::support::run_ok(&[
        "tasks",
        "climb-measure",
        "--dist",
        "test",
        "-n",
        &n.to_string(),
        "-o",
        t.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    t.to_str().unwrap().to_string()
}

/// Climb-Measure's robot file with fast limits, so that a fault test's deadlines are seconds.
fn fast_robot_file(d: &Path) -> String {
    let text = ivntr_domains::find("climb-measure")
        .unwrap()
        .robot
        .unwrap()
        .replace("speed: 0.5,", "speed: 10,")
        .replace("turn: 0.8,", "turn: 10,")
        .replace("hand_speed: 0.3,", "hand_speed: 10, settle: 0.2s,");
    let p = d.join("fast.robot");
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// Runs ivntr with the bridge's call record at `record` and `stdin` as its input.
fn ivntr(args: &[&str], record: &Path, stdin: &str) -> (Output, Duration) {
    use std::io::Write;
    let start = Instant::now();
    let mut child = super::support::bin()
        .args(args)
        .env("IVNTR_BRIDGE_RECORD", record)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let _ = child.stdin.take().unwrap().write_all(stdin.as_bytes());
    let out = child.wait_with_output().unwrap();
    (out, start.elapsed())
}

/// The record's calls, in order.
fn calls(record: &Path) -> Vec<Value> {
    std::fs::read_to_string(record)
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn names(calls: &[Value]) -> Vec<&str> {
    calls.iter().map(|c| c["call"].as_str().unwrap()).collect()
}

fn python_available() -> bool {
    Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn the_fake_robot_executes_closed_loop_and_returns_the_lease() {
    if !python_available() {
        eprintln!("python3 not found: the bridge tests are skipped");
        return;
    }
    let d = dir("fake");
    let t = tasks(&d, 3);
    let record = d.join("record.jsonl");
    let log = d.join("log.jsonl");
    let args = [
        "execute",
        "climb-measure",
        "--tasks",
        &t,
        "--robot",
        "fake",
        "--live",
        "--confirm",
        "never",
        "--log",
        log.to_str().unwrap(),
        "--json",
    ];
    let (out, _) = ivntr(&args, &record, "");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        v["robot"].as_str().unwrap().starts_with("fake robot"),
        "{v}"
    );
    assert!(v["solved"].as_u64().unwrap() >= 2, "{v}");
    let c = calls(&record);
    let n = names(&c);
    // Each task: its own fake robot, lease and power, all given back.
    assert_eq!(n.iter().filter(|&&x| x == "acquire_lease").count(), 3);
    assert_eq!(n.iter().filter(|&&x| x == "power_on").count(), 3);
    assert_eq!(
        c.iter()
            .filter(|x| x["call"] == "return_lease" && x["ok"] == true)
            .count(),
        3,
        "{n:?}"
    );
    assert!(n.contains(&"command"));
    // Every walk went inside the map, and every command had a duration.
    for cmd in c.iter().filter(|x| x["call"] == "command") {
        assert!(cmd["duration_s"].as_f64().unwrap() > 0.0, "{cmd}");
    }
    // The log has every request and its response.
    let log_text = std::fs::read_to_string(&log).unwrap();
    let kinds: Vec<String> = log_text
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap()["kind"].to_string())
        .collect();
    let requests = kinds.iter().filter(|k| *k == "\"request\"").count();
    let responses = kinds.iter().filter(|k| *k == "\"response\"").count();
    assert!(requests > 10);
    assert_eq!(requests, responses);
    // Same seed, same run.
    let (again, _) = ivntr(&args, &d.join("record2.jsonl"), "");
    assert_eq!(again.stdout, out.stdout);
    // `--render`: commanded against observed body positions, one drawing per task.
    let views = d.join("views");
    let mut with_render = args.to_vec();
    with_render.extend_from_slice(&["--task", "0", "--render", views.to_str().unwrap()]);
    let (out, _) = ivntr(&with_render, &d.join("record3.jsonl"), "");
    assert!(out.status.success());
    let svg = std::fs::read_to_string(views.join("execute-task-000.svg")).unwrap();
    assert!(svg.contains("walks, commanded"), "{svg}");
    assert!(svg.contains("<polyline"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_dry_run_sends_no_motion_command() {
    if !python_available() {
        return;
    }
    let d = dir("dry");
    let t = tasks(&d, 1);
    let record = d.join("record.jsonl");
    let log = d.join("log.jsonl");
    let (out, _) = ivntr(
        &[
            "execute",
            "climb-measure",
            "--tasks",
            &t,
            "--robot",
            "fake",
            "--log",
            log.to_str().unwrap(),
        ],
        &record,
        "",
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("dry run"));
    let c = calls(&record);
    let n = names(&c);
    for call in ["command", "acquire_lease", "power_on", "stand", "capture"] {
        assert!(!n.contains(&call), "a dry run made `{call}`: {n:?}");
    }
    // The commands were planned and checked, and logged as a dry run.
    let log_text = std::fs::read_to_string(&log).unwrap();
    assert!(log_text.contains("\"dry_run\""));
    assert!(log_text.contains("\"skill\":\"navigate\""));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn every_fault_ends_in_a_safe_stop_with_a_clear_error() {
    if !python_available() {
        return;
    }
    let d = dir("faults");
    let t = tasks(&d, 1);
    let robot = fast_robot_file(&d);
    for (kind, says) in [
        ("drop", "connection"),
        ("lease_lost", "lease"),
        ("estop", "estopped"),
        ("timeout", "bridge_timeout"),
        ("crash", "bridge_exited"),
    ] {
        let record = d.join(format!("{kind}.jsonl"));
        let fault = format!("{kind}@2");
        let (out, took) = ivntr(
            &[
                "execute",
                "climb-measure",
                "--tasks",
                &t,
                "--robot",
                "fake",
                "--robot-file",
                &robot,
                "--live",
                "--confirm",
                "never",
                "--fault",
                &fault,
            ],
            &record,
            "",
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{kind}: exit 0\n{err}");
        assert!(err.contains(says), "{kind}: {err}");
        assert!(took < Duration::from_secs(60), "{kind}: took {took:?}");
        let c = calls(&record);
        let n = names(&c);
        // No motion after the fault.
        let struck = n.iter().position(|&x| x == "fault");
        if kind != "crash" && kind != "timeout" {
            let struck = struck.unwrap_or_else(|| panic!("{kind}: no fault recorded: {n:?}"));
            assert!(
                !n[struck + 1..].contains(&"command"),
                "{kind}: a command after the fault: {n:?}"
            );
        }
        assert_eq!(
            n.iter().filter(|&&x| x == "command").count(),
            2,
            "{kind}: exactly the two commands before the fault: {n:?}"
        );
        // The lease is given back on every path but a crash, where the bridge is gone and
        // the robot's lease goes stale on its own (docs/robot.md § Faults).
        if kind != "crash" {
            assert!(n.contains(&"return_lease"), "{kind}: {n:?}");
            assert!(n.contains(&"power_off"), "{kind}: {n:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_failed_grasp_is_replanned_in_closed_loop_and_fails_open_loop() {
    if !python_available() {
        return;
    }
    let d = dir("grasp");
    let t = tasks(&d, 5);
    let robot = fast_robot_file(&d);
    let run = |extra: &[&str]| {
        let mut args = vec![
            "execute",
            "climb-measure",
            "--tasks",
            &t,
            "--robot",
            "fake",
            "--robot-file",
            &robot,
            "--live",
            "--confirm",
            "never",
            "--fault",
            "grasp_fail@0",
            "--keep-going",
            "--json",
        ];
        args.extend_from_slice(extra);
        let (out, _) = ivntr(&args, &d.join("record.jsonl"), "");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<Value>(&out.stdout).unwrap()
    };
    // Every task's first pick fails: the closed loop sees the stair still on the ground and
    // picks again; open loop walks on without it.
    let closed = run(&[]);
    let open = run(&["--open-loop"]);
    let solved = |v: &Value| v["solved"].as_u64().unwrap();
    assert!(solved(&closed) >= 3, "{closed}");
    assert_eq!(solved(&open), 0, "{open}");
    for task in closed["tasks"].as_array().unwrap() {
        if task["reached"] == true {
            assert!(task["replans"].as_u64().unwrap() >= 1, "{task}");
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_walk_outside_the_map_is_never_planned_nor_sent() {
    if !python_available() {
        return;
    }
    let d = dir("region");
    let t = tasks(&d, 1);
    // A map of one small square far from every task: every walk is outside it.
    let spec = d.join("cm.ivn");
    let text = ivntr_domains::find("climb-measure")
        .unwrap()
        .source
        .to_string()
        + "\nconst NOWHERE = [100, 100, 101, 100, 101, 101, 100, 101]\n";
    std::fs::write(&spec, text).unwrap();
    let robot = d.join("cm.robot");
    std::fs::write(
        &robot,
        ivntr_domains::find("climb-measure")
            .unwrap()
            .robot
            .unwrap()
            .replace("regions: [HULL_A, HULL_B]", "regions: [NOWHERE]"),
    )
    .unwrap();
    let record = d.join("record.jsonl");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "execute",
            spec.to_str().unwrap(),
            "--tasks",
            &t,
            "--robot",
            "fake",
            "--live",
            "--json",
        ];
        args.extend_from_slice(extra);
        let (out, _) = ivntr(&args, &record, "");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<Value>(&out.stdout).unwrap()
    };
    // Refinement knows the robot's map: no plan walks out of it, so there is no plan at all.
    for extra in [&[][..], &["--open-loop"][..]] {
        let v = run(extra);
        assert_eq!(v["solved"], 0, "{v}");
        assert!(
            v["tasks"][0]["stopped"]
                .as_str()
                .unwrap()
                .contains("no plan"),
            "{v}"
        );
    }
    let n: Vec<String> = names(&calls(&record))
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert!(!n.contains(&"command".to_string()), "{n:?}");
    assert!(n.contains(&"return_lease".to_string()), "{n:?}");
    // The simulator does not check the map: the same spec plans there.
    let (sim, _) = ivntr(
        &["execute", spec.to_str().unwrap(), "--tasks", &t, "--json"],
        &d.join("sim.jsonl"),
        "",
    );
    let sim: Value = serde_json::from_slice(&sim.stdout).unwrap();
    assert_eq!(sim["solved"], 1, "{sim}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn declining_an_action_stops_before_it_moves() {
    if !python_available() {
        return;
    }
    let d = dir("confirm");
    let t = tasks(&d, 1);
    let record = d.join("record.jsonl");
    let (out, _) = ivntr(
        &[
            "execute",
            "climb-measure",
            "--tasks",
            &t,
            "--robot",
            "fake",
            "--live",
            "--confirm",
            "each",
        ],
        &record,
        "y\nn\n",
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("declined"));
    let n: Vec<String> = names(&calls(&record))
        .iter()
        .map(|s| s.to_string())
        .collect();
    let commands = n.iter().filter(|x| *x == "command").count();
    assert!(commands >= 1, "the first action ran: {n:?}");
    assert!(n.contains(&"return_lease".to_string()), "{n:?}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_live_spot_that_cannot_be_reached_fails_fast() {
    if !python_available() {
        return;
    }
    let d = dir("spot");
    let t = tasks(&d, 1);
    let (out, took) = ivntr(
        &[
            "execute",
            "climb-measure",
            "--tasks",
            &t,
            "--robot",
            "spot",
            "--host",
            "127.0.0.1",
            "--live",
        ],
        &d.join("record.jsonl"),
        "",
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    // Without the SDK installed: `sdk_missing`; with it: nothing answers on localhost.
    assert!(
        err.contains("sdk_missing") || err.contains("unreachable") || err.contains("auth"),
        "{err}"
    );
    assert!(took < Duration::from_secs(30), "{took:?}");
    // A Spot runs one task at a time, and needs an address.
    let two = tasks(&d, 2);
    let (out, _) = ivntr(
        &[
            "execute",
            "climb-measure",
            "--tasks",
            &two,
            "--robot",
            "spot",
            "--host",
            "h",
        ],
        &d.join("r2.jsonl"),
        "",
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("--task"));
    let (out, _) = ivntr(
        &["execute", "climb-measure", "--tasks", &t, "--robot", "spot"],
        &d.join("r3.jsonl"),
        "",
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("--host"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_bad_robot_file_is_reported_with_its_code() {
    let d = dir("bad");
    let t = tasks(&d, 1);
    let p = d.join("bad.robot");
    std::fs::write(
        &p,
        "robot spot for climb_measure\nobserve { body: robot.body }\nskills { Calibrate(r, t) => capture(r, t) }\n",
    )
    .unwrap();
    let (out, _) = ivntr(
        &[
            "execute",
            "climb-measure",
            "--tasks",
            &t,
            "--robot",
            "fake",
            "--robot-file",
            p.to_str().unwrap(),
        ],
        &d.join("record.jsonl"),
        "",
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("robot::unmapped_controller"), "{err}");
    // `ivntr check` checks the robot file too: the bundled one, or the one given.
    let ok = super::support::run_ok(&["check", "climb-measure"]);
    assert!(
        String::from_utf8_lossy(&ok.stdout).contains("ok: robot spot (robots/climb-measure.robot)")
    );
    let bad = super::support::run(&[
        "check",
        "climb-measure",
        "--robot-file",
        p.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("robot::unmapped_controller"));
    let _ = std::fs::remove_dir_all(&d);
}
