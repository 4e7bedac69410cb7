//! The oracle approach end to end through the CLI: eval, plan, demos.

use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::simulator::step;
use rand::SeedableRng;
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

#[test]
fn oracle_solves_every_evaluated_task() {
    for d in ["satellites", "blocks"] {
        for dist in ["train", "test"] {
            let v = json(&ivntr(&[
                "eval", d, "--dist", dist, "-n", "15", "--seed", "1", "--json",
            ]));
            assert_eq!(v["tasks"], 15);
            assert_eq!(v["solved"], 15, "{d} {dist}: {v}");
            assert_eq!(v["success_rate"], 1.0);
            assert!(
                v["median_plan_seconds"].as_f64().unwrap()
                    <= v["max_plan_seconds"].as_f64().unwrap()
            );
        }
    }
}

#[test]
fn tasks_replay_what_eval_evaluates() {
    let dir = std::env::temp_dir().join(format!("ivntr-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("t.json");
    assert!(
        ivntr(&[
            "tasks",
            "blocks",
            "--dist",
            "test",
            "-n",
            "4",
            "--seed",
            "3",
            "-o",
            file.to_str().unwrap()
        ])
        .status
        .success()
    );
    let plans = json(&ivntr(&[
        "plan",
        "blocks",
        "--tasks",
        file.to_str().unwrap(),
        "--seed",
        "3",
        "--json",
    ]));
    let eval = json(&ivntr(&[
        "eval", "blocks", "--dist", "test", "-n", "4", "--seed", "3", "--json",
    ]));
    assert_eq!(plans.as_array().unwrap().len(), 4);
    for p in plans.as_array().unwrap() {
        assert_eq!(p["outcome"], "solved");
        assert_eq!(p["goal_reached"], true);
    }
    assert_eq!(eval["solved"], 4);
    // One task alone gives the same plan as within the file.
    let one = json(&ivntr(&[
        "plan",
        "blocks",
        "--tasks",
        file.to_str().unwrap(),
        "--task",
        "2",
        "--seed",
        "3",
        "--json",
    ]));
    assert_eq!(one[0]["actions"], plans[2]["actions"]);
    let bad = ivntr(&[
        "plan",
        "blocks",
        "--tasks",
        file.to_str().unwrap(),
        "--task",
        "9",
    ]);
    assert_eq!(bad.status.code(), Some(1));
}

#[test]
fn demos_are_deterministic_and_replay_in_the_simulator() {
    let dir = std::env::temp_dir().join(format!("ivntr-demos-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for d in ["satellites", "blocks"] {
        let (a, b) = (
            dir.join(format!("{d}-a.json")),
            dir.join(format!("{d}-b.json")),
        );
        for f in [&a, &b] {
            let out = ivntr(&[
                "demos",
                d,
                "-n",
                "8",
                "--seed",
                "2",
                "-o",
                f.to_str().unwrap(),
                "--quiet",
            ]);
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let text = std::fs::read_to_string(&a).unwrap();
        assert_eq!(
            text,
            std::fs::read_to_string(&b).unwrap(),
            "same seed, same bytes"
        );
        let src = ivntr_domains::find(d).unwrap().source;
        let domain = ivntr_compiler::compile(src, &ivntr_domains::natives())
            .domain
            .unwrap();
        let demos = ivntr_planner::demos::parse(&domain, &text).unwrap();
        assert_eq!(demos.len(), 8);
        let mut m = Machine::new(&domain);
        for demo in &demos {
            let mut s = demo.states[0].clone();
            for (i, act) in demo.actions.iter().enumerate() {
                let r = step(
                    &mut m,
                    &s,
                    act.controller,
                    &act.objects,
                    &act.params,
                    &mut Rng::seed_from_u64(0),
                )
                .unwrap();
                assert!(r.applied);
                assert_eq!(
                    r.state,
                    demo.states[i + 1],
                    "recorded states are the simulator's"
                );
                s = r.state;
            }
            m.refuel();
            assert!(ivntr_compiler::abstraction::goal_holds(&mut m, &s, &demo.task.goal).unwrap());
        }
    }
}

#[test]
fn malformed_demonstrations_are_rejected_with_a_reason() {
    let out = ivntr(&[
        "demos",
        "blocks",
        "-n",
        "1",
        "--seed",
        "0",
        "-o",
        "/dev/stdout",
        "--quiet",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let src = ivntr_domains::find("blocks").unwrap().source;
    let domain = ivntr_compiler::compile(src, &ivntr_domains::natives())
        .domain
        .unwrap();
    let parsed = ivntr_planner::demos::parse(&domain, &text).unwrap();
    assert_eq!(parsed.len(), 1);
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["schema"], "ivntr.demos/2");
    // Version 1, every state in full, reads as the same demonstrations.
    let mut v1 = v.clone();
    v1["schema"] = "ivntr.demos/1".into();
    let d0 = v1["demos"][0].as_object_mut().unwrap();
    d0.remove("init");
    d0.insert(
        "states".into(),
        parsed[0]
            .states
            .iter()
            .map(|s| s.data.clone())
            .collect::<Vec<_>>()
            .into(),
    );
    for a in d0["actions"].as_array_mut().unwrap() {
        a.as_object_mut().unwrap().remove("changes");
    }
    assert_eq!(
        ivntr_planner::demos::parse(&domain, &v1.to_string()).unwrap(),
        parsed
    );
    let mut short = v1.clone();
    short["demos"][0]["states"].as_array_mut().unwrap().pop();
    assert!(
        ivntr_planner::demos::parse(&domain, &short.to_string())
            .unwrap_err()
            .to_string()
            .contains("one more state")
    );
    let mut mixed = v1.clone();
    mixed["demos"][0]["init"] = v["demos"][0]["init"].clone();
    assert!(
        ivntr_planner::demos::parse(&domain, &mixed.to_string())
            .unwrap_err()
            .to_string()
            .contains("`init` and `changes` are ivntr.demos/2's")
    );
    let tamper = |f: &dyn Fn(&mut serde_json::Value)| {
        let mut w = v.clone();
        f(&mut w);
        ivntr_planner::demos::parse(&domain, &w.to_string())
            .unwrap_err()
            .to_string()
    };
    assert!(tamper(&|w| w["schema"] = "ivntr.demos/0".into()).contains("schema"));
    assert!(
        tamper(&|w| {
            w["demos"][0]["actions"][0]
                .as_object_mut()
                .unwrap()
                .remove("changes");
        })
        .contains("action 0 has no `changes`")
    );
    assert!(
        tamper(&|w| w["demos"][0]["actions"][0]["changes"][0]["at"] = 1_000_000.into())
            .contains("runs past the layout")
    );
    assert!(tamper(&|w| w["demos"][0]["states"] = serde_json::json!([])).contains("`states` is"));
    assert!(
        tamper(&|w| w["demos"][0]["actions"][0]["controller"] = "Fly".into())
            .contains("unknown controller")
    );
    assert!(
        tamper(&|w| {
            w["demos"][0]["actions"][0]["objects"]
                .as_array_mut()
                .unwrap()
                .pop();
        })
        .contains("takes")
    );
    assert!(
        tamper(&|w| w["demos"][0]["goal"][0]["predicate"] = "On".into()).contains("goal predicate")
    );
    assert!(
        tamper(&|w| {
            w["demos"][0]["init"].as_array_mut().unwrap().pop();
        })
        .contains("floats")
    );
    v["domain"] = "satellites".into();
    assert!(
        ivntr_planner::demos::parse(&domain, &v.to_string())
            .unwrap_err()
            .to_string()
            .contains("for domain")
    );
}

/// Engrave's `render { side: block }`: every state from the side, each block as its cloud's
/// points (one path of 1024 squares) under its name.
#[test]
fn render_draws_engrave_blocks_from_the_side() {
    let dir = std::env::temp_dir().join(format!("ivntr-render-side-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tasks = dir.join("t.json");
    let t = tasks.to_str().unwrap();
    assert!(
        ivntr(&["tasks", "engrave", "--dist", "train", "-n", "1", "-o", t])
            .status
            .success()
    );
    let views = dir.join("views");
    let plans = json(&ivntr(&[
        "plan",
        "engrave",
        "--tasks",
        t,
        "--json",
        "--render",
        views.to_str().unwrap(),
    ]));
    let steps = plans[0]["actions"].as_array().unwrap().len();
    assert_eq!(std::fs::read_dir(&views).unwrap().count(), steps + 1);
    let first = std::fs::read_to_string(views.join("task-000-00.svg")).unwrap();
    let blocks = first.matches(">block").count();
    assert!((3..=4).contains(&blocks), "train tasks have 3–4 blocks");
    assert_eq!(
        first.matches("<path").count(),
        blocks,
        "one cloud per block"
    );
    assert_eq!(first.matches("h1.5v1.5h-1.5z").count(), 1024 * blocks);
    for b in 0..blocks {
        assert!(first.contains(&format!(">block{b}</text>")));
    }
    let last = std::fs::read_to_string(views.join(format!("task-000-{steps:02}.svg"))).unwrap();
    assert!(
        last.contains("AchieveGoal("),
        "the caption names the last step"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn render_draws_every_executed_state_of_a_spot_plan() {
    let dir = std::env::temp_dir().join(format!("ivntr-render-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tasks = dir.join("t.json");
    let out = ivntr(&[
        "tasks",
        "climb-measure",
        "--dist",
        "test",
        "-n",
        "1",
        "-o",
        tasks.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let views = dir.join("views");
    let plans = json(&ivntr(&[
        "plan",
        "climb-measure",
        "--tasks",
        tasks.to_str().unwrap(),
        "--json",
        "--render",
        views.to_str().unwrap(),
    ]));
    let steps = plans[0]["actions"].as_array().unwrap().len();
    let mut files: Vec<_> = std::fs::read_dir(&views)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    assert_eq!(files.len(), steps + 1, "{files:?}");
    assert_eq!(files[0], "task-000-00.svg");
    let first = std::fs::read_to_string(views.join(&files[0])).unwrap();
    assert!(first.starts_with("<svg") && first.trim_end().ends_with("</svg>"));
    // The map's two hulls, the robot, both targets and every stair are drawn and labelled.
    assert_eq!(first.matches("fill=\"#eef5ea\"").count(), 2);
    for name in ["robot0", "target0", "target1", "stair0"] {
        assert!(first.contains(name), "{name} missing");
    }
    let last = std::fs::read_to_string(views.join(files.last().unwrap())).unwrap();
    assert!(last.contains("Measure("), "the caption names the last step");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn noisy_demonstrations_are_deterministic_per_seed() {
    // Climb-Measure's moves add pose noise: the same seed must give the same demonstrations
    // (states included), byte for byte, and another seed other ones.
    let dir = std::env::temp_dir().join(format!("ivntr-noisy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |seed: &str, name: &str| {
        let path = dir.join(name);
        let out = ivntr(&[
            "demos",
            "climb-measure",
            "-n",
            "3",
            "--seed",
            seed,
            "-o",
            path.to_str().unwrap(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(path).unwrap()
    };
    let (a, b, c) = (run("5", "a.json"), run("5", "b.json"), run("6", "c.json"));
    assert_eq!(a, b);
    assert_ne!(a, c);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A spec's `learn { demos: N }` is how many demonstrations `ivntr demos` collects when `-n`
/// does not say; `-n` overrides it.
#[test]
fn the_spec_states_its_default_number_of_demonstrations() {
    let dir = std::env::temp_dir().join(format!("ivntr-demos-default-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("push.ivn");
    std::fs::write(
        &spec,
        "domain push
type ball { x: real }
goal Far(b: ball) = b.x > 1
controller Push(b: ball) {
  params { dx in [0, 1] }
  effect { b.x = b.x + 1 + dx }
  oracle { add Far(b) sample { dx = uniform(0, 1) } }
}
tasks {
  train { ball: 1 }
  test  { ball: 2 }
  init { for b: ball { b.x = uniform(0, 1) } }
  goal { for b: ball { achieve Far(b) } }
}
learn { demos: 7 }
",
    )
    .unwrap();
    let count = |extra: &[&str]| {
        let out_file = dir.join("d.json");
        let mut args = vec![
            "demos",
            spec.to_str().unwrap(),
            "-o",
            out_file.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        args.push("--quiet");
        let out = ivntr(&args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out_file).unwrap()).unwrap();
        v["demos"].as_array().unwrap().len()
    };
    assert_eq!(count(&[]), 7);
    assert_eq!(count(&["-n", "3"]), 3);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_count_budget_bounds_planning_instead_of_the_clock() {
    let eval = |extra: &[&str]| {
        let mut args = vec![
            "eval",
            "satellites",
            "--dist",
            "test",
            "-n",
            "3",
            "--seed",
            "2",
            "--json",
        ];
        args.extend_from_slice(extra);
        ivntr(&args)
    };
    let tight = json(&eval(&["--budget", "nodes:2,samples:100"]));
    assert_eq!(tight["solved"], 0, "{tight}");
    for f in tight["failures"].as_array().unwrap() {
        assert_eq!(f["outcome"], "node-budget", "{tight}");
    }
    let ample = json(&eval(&["--budget", "samples:20000,nodes:200000"]));
    assert_eq!(ample["solved"], 3, "{ample}");
    // The reference's search (no duplicate detection) needs more nodes for the same tasks.
    let reference = json(&eval(&[
        "--budget",
        "nodes:300,samples:20000",
        "--no-duplicate-detection",
    ]));
    let ours = json(&eval(&["--budget", "nodes:300,samples:20000"]));
    assert!(
        reference["solved"].as_u64() < ours["solved"].as_u64(),
        "{reference} against {ours}"
    );
    for bad in ["nodes:5", "nodes:x,samples:1", "time:3"] {
        let out = eval(&["--budget", bad]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("nodes:N,samples:M"), "{bad}: {err}");
    }
}

/// `eval` says why each unsolved task failed, as `plan` does, in its JSON and its listing: a
/// count budget makes the failure deterministic.
#[test]
fn eval_names_why_each_failed_task_failed() {
    let args = [
        "eval",
        "climb-measure",
        "--dist",
        "test",
        "-n",
        "4",
        "--seed",
        "2",
        "--budget",
        "nodes:20000,samples:30",
    ];
    let mut with_json = args.to_vec();
    with_json.push("--json");
    let v = json(&ivntr(&with_json));
    let failures = v["failures"].as_array().unwrap();
    assert!(
        !failures.is_empty() && v["solved"].as_u64() > Some(0),
        "{v}"
    );
    let detail = failures[0]["detail"].as_str().unwrap_or_default();
    assert!(
        detail.starts_with("refinement failures: step ") && detail.contains("does not hold"),
        "{v}"
    );
    let out = ivntr(&args);
    let text = String::from_utf8_lossy(&out.stdout);
    let task = failures[0]["task"].as_u64().unwrap();
    assert!(
        text.lines()
            .any(|l| l.starts_with(&format!("  task {task}: ")) && l.contains(detail)),
        "{text}"
    );
}

/// Tasks planned side by side (`--threads`) give, under a count budget, exactly what one
/// thread gives: each task's randomness is its index's, and results are reported in task order.
#[test]
fn tasks_planned_on_several_threads_give_what_one_thread_gives() {
    let eval = |threads: &str| {
        json(&ivntr(&[
            "eval",
            "satellites",
            "--dist",
            "test",
            "-n",
            "8",
            "--seed",
            "2",
            "--budget",
            "nodes:300,samples:20000",
            "--no-duplicate-detection",
            "--threads",
            threads,
            "--json",
        ]))
    };
    let (one, three) = (eval("1"), eval("3"));
    let failures = one["failures"].as_array().unwrap();
    // A mix, so that the order of solved and failed tasks is checked.
    assert!(
        !failures.is_empty() && one["solved"].as_u64() > Some(0),
        "{one}"
    );
    for key in ["solved", "failures", "tasks"] {
        assert_eq!(one[key], three[key], "{one} against {three}");
    }
    let zero = ivntr(&["eval", "satellites", "--dist", "test", "--threads", "0"]);
    assert!(!zero.status.success());
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--threads must be at least 1"));
}

/// `ivntr execute`: the simulator closed loop reaches what `eval` reaches; the fake robot runs
/// both loops; bad options are refused with a reason.
#[test]
fn execute_runs_closed_and_open_loop_on_the_simulator_and_the_drifting_robot() {
    let dir = std::env::temp_dir().join(format!("ivntr-execute-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tasks = dir.join("t.json");
    let t = tasks.to_str().unwrap();
    assert!(
        ivntr(&["tasks", "measure-mul", "--dist", "test", "-n", "3", "-o", t])
            .status
            .success()
    );
    let sim = json(&ivntr(&["execute", "measure-mul", "--tasks", t, "--json"]));
    assert_eq!(sim["mode"], "closed loop");
    assert_eq!(sim["solved"], 3, "{sim}");
    for task in sim["tasks"].as_array().unwrap() {
        assert_eq!(
            task["replans"], 0,
            "nothing diverges in the simulator: {task}"
        );
    }
    for extra in [&[][..], &["--open-loop"][..]] {
        let mut args = vec![
            "execute",
            "measure-mul",
            "--tasks",
            t,
            "--robot",
            "drift",
            "--json",
        ];
        args.extend_from_slice(extra);
        let v = json(&ivntr(&args));
        assert_eq!(v["tasks"].as_array().unwrap().len(), 3);
        assert!(v["robot"].as_str().unwrap().contains("drift 0.02 m"));
        // Same seed, same run.
        assert_eq!(json(&ivntr(&args)), v);
    }
    let bad = ivntr(&["execute", "measure-mul", "--tasks", t, "--drift", "2cm"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("METRES,DEGREES"));
    let bad = ivntr(&["execute", "measure-mul", "--tasks", t, "--task", "9"]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("the file has 3 tasks"));
    let _ = std::fs::remove_dir_all(&dir);
}
