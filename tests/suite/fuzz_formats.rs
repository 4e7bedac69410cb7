//! Smoke runs of the cargo-fuzz harness (`fuzz/`, docs/fuzzing.md) in CI time: every committed
//! regression input and seed, then mutated seeds of every format, through exactly the entry
//! points the libFuzzer targets call (`fuzz/src/lib.rs`, included here by path). Whatever the
//! input, nothing may panic.
//!
//! `cargo test --release --test suite fuzz_formats` runs 1,500 mutated cases per format; set
//! `IVNTR_FUZZ_CASES` for more. `cargo test --release --test suite fuzz_formats -- --ignored
//! write_seeds` regenerates `fuzz/seeds/` (except the models, see docs/fuzzing.md).

#[path = "../../fuzz/src/lib.rs"]
mod harness;

use crate::support::mutation::{self, Mutation};
use ivntr_compiler::ir::Dist;
use ivntr_compiler::{taskgen, tasks_json};
use ivntr_planner::demos::{self, Demo, DemoFile};
use ivntr_planner::{OracleSampler, Outcome, Settings, SpecAbstraction};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// The targets, as (name, entry point).
/// A fuzz target's harness: decodes one input, panicking only on a bug.
type Harness = fn(&[u8]);

const TARGETS: &[(&str, Harness)] = &[
    ("spec_compile", harness::spec_compile),
    ("tasks_json", harness::tasks_json),
    ("demos_json", harness::demos_json),
    ("model_manifest", harness::model_manifest),
    ("pool_manifest", harness::pool_manifest),
    ("safetensors", harness::safetensors),
    ("fd_plan", harness::fd_plan),
    ("policy_manifest", harness::policy_manifest),
];

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// The files of `fuzz/<kind>/<target>/`, sorted (none if the folder does not exist).
fn inputs(kind: &str, target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = fuzz_dir().join(kind).join(target);
    let Ok(rd) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let mut paths: Vec<PathBuf> = rd
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect()
}

fn entry(target: &str) -> fn(&[u8]) {
    TARGETS.iter().find(|(n, _)| *n == target).unwrap().1
}

/// Whether a regression input is a crash whose fix has not landed yet (`open-*`): replayed
/// only with `IVNTR_FUZZ_OPEN=1`, so the suite stays green while its owner fixes it.
fn is_open(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with("open-"))
}

#[test]
fn regressions_and_seeds_never_panic() {
    let open = std::env::var_os("IVNTR_FUZZ_OPEN").is_some();
    let mut n = 0;
    for (target, run) in TARGETS {
        for kind in ["regressions", "seeds"] {
            for (path, bytes) in inputs(kind, target) {
                if is_open(&path) && !open {
                    eprintln!(
                        "skipping open {} (IVNTR_FUZZ_OPEN=1 replays it)",
                        path.display()
                    );
                    continue;
                }
                eprintln!("{}", path.display());
                run(&bytes);
                n += 1;
            }
        }
    }
    assert!(n > 0, "no seeds under fuzz/seeds");
}

/// The seeds are valid files (else the fuzzer would only explore error paths): regenerate them
/// with `write_seeds` (and the models as docs/fuzzing.md says) when a format or a bundled spec
/// changes.
#[test]
fn seeds_are_valid_inputs() {
    let fx = harness::fixtures();
    let body = |b: &[u8]| std::str::from_utf8(&b[1..]).unwrap().to_string();
    let dom = |b: &[u8]| harness::pick(b[0], fx.domains.len());
    for (p, b) in inputs("seeds", "tasks_json") {
        tasks_json::parse(&fx.domains[dom(&b)], &body(&b))
            .unwrap_or_else(|e| panic!("{}: {e}; regenerate the seeds", p.display()));
    }
    for (p, b) in inputs("seeds", "demos_json") {
        demos::parse(&fx.domains[dom(&b)], &body(&b))
            .unwrap_or_else(|e| panic!("{}: {e}; regenerate the seeds", p.display()));
    }
    for (p, b) in inputs("seeds", "fd_plan") {
        let d = dom(&b);
        let task = fx.grounded[d].as_ref().unwrap();
        let plan =
            ivntr_planner::fast_downward::parse_plan(&body(&b), task, &fx.tasks[d].init.objects)
                .unwrap_or_else(|e| panic!("{}: {e}; regenerate the seeds", p.display()));
        assert!(!plan.is_empty(), "{}", p.display());
    }
    for m in &fx.models {
        let d = m.domain;
        ivntr_learner::model_file::decode(
            &fx.domains[d],
            fx.sources[d],
            m.manifest,
            m.classifiers,
            m.samplers,
        )
        .unwrap_or_else(|e| {
            panic!(
                "fuzz/models/{}: {e}; learn the model again (docs/fuzzing.md)",
                fx.names[d]
            )
        });
    }
    for p in &fx.policies {
        let d = p.domain;
        ivntr_learner::policy::policy_file::decode(
            &fx.domains[d],
            fx.sources[d],
            p.manifest,
            p.weights,
        )
        .unwrap_or_else(|e| panic!("fuzz/policies: {e}; train the policy again (docs/fuzzing.md)"));
    }
    for p in &fx.pools {
        let d = p.domain;
        ivntr_learner::pool_file::read(&fx.domains[d], fx.sources[d], p.manifest, p.weights)
            .unwrap_or_else(|e| {
                panic!(
                    "fuzz/pools/{}: {e}; invent the pool again (docs/fuzzing.md)",
                    fx.names[d]
                )
            });
    }
}

/// Fragments that steer mutations of the JSON formats.
const JSON_TOKENS: &[&str] = &[
    "{",
    "}",
    "[",
    "]",
    ",",
    ":",
    "\"",
    "\\",
    "\\u0000",
    "\\ud800",
    "null",
    "true",
    "false",
    "0",
    "-0",
    "1",
    "-1",
    "1e999",
    "-1e999",
    "1e-400",
    "18446744073709551616",
    "4294967296",
    "9007199254740993",
    "0.5",
    "NaN",
    "\"\"",
    "[]",
    "{}",
    "[[]]",
    "\"schema\"",
    "\"domain\"",
    "\"tasks\"",
    "\"objects\"",
    "\"features\"",
    "\"goal\"",
    "\"args\"",
    "\"predicate\"",
    "\"type\"",
    "\"name\"",
    "\"states\"",
    "\"actions\"",
    "\"controller\"",
    "\"params\"",
    "\"demos\"",
    "\"pool\"",
    "\"bases\"",
    "\"candidates\"",
    "\"hidden\"",
    "\"types\"",
    "\"binding\"",
    "\"effects\"",
    "\"operators\"",
    "\"vars\"",
    "\"pre\"",
    "\"add\"",
    "\"del\"",
    "\"distinct\"",
    "\"samplers\"",
    "\"acceptor\"",
    "\"node_dim\"",
    "\"edge_dim\"",
    "\"slots\"",
    "\"depth\"",
    "\"approach\"",
    "\"gnn\"",
    "\"transformer\"",
    "\"source\"",
    "\"quantified\"",
    "\"forall\"",
    "\"exists\"",
    "\"base\"",
    "\"spec\"",
    "\"none\"",
    "\"delete\"",
    "\"satellite\"",
    "\"object\"",
    "\"block\"",
    "\"robot\"",
    "é",
    "🚀",
    "\u{0}",
];

/// Fragments for plans and safetensors headers.
const OTHER_TOKENS: &[&str] = &[
    "(",
    ")",
    " ",
    "\n",
    "\r\n",
    "\t",
    ";",
    "; cost = 1 (unit cost)",
    "moveto",
    "calibrate",
    "satellite0",
    "object0",
    "block0",
    "robot0",
    "stack",
    "unstack",
    "spot",
    "\u{0}",
    "{\"dtype\":\"F32\",\"shape\":[",
    "],\"data_offsets\":[0,",
    "\"F64\"",
    "\"BF16\"",
    "\"__metadata__\"",
    "\u{ff}\u{ff}\u{ff}\u{ff}",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    let tokens: Vec<&'static str> = JSON_TOKENS.iter().chain(OTHER_TOKENS).copied().collect();
    prop_oneof![
        (0.0..1.0, 1usize..64).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (
            0.0..1.0,
            prop::collection::vec(prop::sample::select(tokens), 1..4)
        )
            .prop_map(|(at, t)| Mutation::Insert {
                at,
                text: t.concat()
            }),
        (0.0..1.0, 1usize..400, 0.0..1.0).prop_map(|(at, len, to)| Mutation::Duplicate {
            at,
            len,
            to
        }),
        (0.0..1.0, prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, bytes)| Mutation::Bytes { at, bytes }),
        (0.0..1.0, prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, bytes)| Mutation::Overwrite { at, bytes }),
    ]
}

/// Applies mutations to everything after the selector byte (`keep` = 1), or to all of it.
fn apply(input: &[u8], keep: usize, muts: &[Mutation]) -> Vec<u8> {
    let keep = keep.min(input.len());
    let (head, tail) = input.split_at(keep);
    let mut b = tail.to_vec();
    mutation::apply(&mut b, muts);
    let mut out = head.to_vec();
    out.extend(b);
    out
}

fn cases() -> u32 {
    std::env::var("IVNTR_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1500)
}

/// One mutated seed of `target` (seed chosen by `which`) through its entry point.
fn mutated(target: &str, which: usize, muts: &[Mutation]) {
    let seeds = inputs("seeds", target);
    assert!(!seeds.is_empty(), "no seeds for {target}");
    let keep = usize::from(target != "spec_compile");
    let input = apply(&seeds[which % seeds.len()].1, keep, muts);
    entry(target)(&input);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_tasks_files_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("tasks_json", w, &muts);
    }

    #[test]
    fn mutated_demos_files_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("demos_json", w, &muts);
    }

    #[test]
    fn mutated_model_manifests_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("model_manifest", w, &muts);
    }

    #[test]
    fn mutated_pool_manifests_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("pool_manifest", w, &muts);
    }

    #[test]
    fn mutated_safetensors_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..4)) {
        mutated("safetensors", w, &muts);
    }

    #[test]
    fn mutated_fd_plans_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("fd_plan", w, &muts);
    }

    #[test]
    fn mutated_policy_manifests_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("policy_manifest", w, &muts);
    }

    #[test]
    fn mutated_specs_through_the_harness_never_panic(w in 0usize..64, muts in prop::collection::vec(mutation(), 1..6)) {
        mutated("spec_compile", w, &muts);
    }

    #[test]
    fn any_bytes_never_panic(t in 0usize..TARGETS.len(), sel in any::<u8>(), bytes in prop::collection::vec(any::<u8>(), 0..256)) {
        let mut input = vec![sel];
        input.extend(bytes);
        TARGETS[t].1(&input);
    }
}

/// Writes `fuzz/seeds/<target>/`: the bundled specs; train and test tasks, one oracle
/// demonstration and one oracle plan per bundled domain; and, with selector bytes, the
/// embedded model and pool files (`fuzz/models/`, `fuzz/pools/`, made by `ivntr learn` and
/// `ivntr invent` as docs/fuzzing.md says).
#[test]
#[ignore]
fn write_seeds() {
    let fx = harness::fixtures();
    let seeds = fuzz_dir().join("seeds");
    let write = |target: &str, name: &str, sel: Option<u8>, body: &[u8]| {
        let dir = seeds.join(target);
        std::fs::create_dir_all(&dir).unwrap();
        let mut bytes: Vec<u8> = sel.into_iter().collect();
        bytes.extend_from_slice(body);
        std::fs::write(dir.join(name), bytes).unwrap();
    };
    for b in ivntr_domains::BUNDLED {
        write("spec_compile", b.file, None, b.source.as_bytes());
    }
    for (i, d) in fx.domains.iter().enumerate() {
        let sel = Some(b'0' + i as u8);
        let name = fx.names[i];
        for (dist, n) in [(Dist::Train, 2), (Dist::Test, 1)] {
            let tasks = taskgen::generate(d, dist, n, 0).unwrap();
            let file = tasks_json::to_file(d, &tasks, Some(dist), Some(0));
            let text = serde_json::to_string_pretty(&file).unwrap() + "\n";
            let dn = if dist == Dist::Train { "train" } else { "test" };
            write(
                "tasks_json",
                &format!("{name}-{dn}.json"),
                sel,
                text.as_bytes(),
            );
        }
        let task = &fx.tasks[i];
        let r = ivntr_planner::plan(
            d,
            &mut SpecAbstraction::new(d),
            &SpecAbstraction::oracle_operators(d),
            &mut OracleSampler::new(d),
            task,
            &Settings::from_domain(d, 0),
        )
        .unwrap();
        assert_eq!(r.outcome, Outcome::Solved, "{name}");
        let demo = Demo {
            task: task.clone(),
            states: r.states.clone(),
            actions: r.actions.clone(),
        };
        let file = DemoFile {
            schema: demos::SCHEMA.into(),
            domain: d.name.clone(),
            seed: Some(0),
            tasks_tried: 1,
            skipped: Vec::new(),
            demos: vec![demos::to_json(d, Some(0), &demo)],
        };
        let text = serde_json::to_string(&file).unwrap() + "\n";
        write("demos_json", &format!("{name}.json"), sel, text.as_bytes());
        let mut plan: String = r
            .skeleton
            .iter()
            .map(|s| format!("({})\n", s.to_lowercase()))
            .collect();
        plan.push_str(&format!("; cost = {} (unit cost)\n", r.skeleton.len()));
        write("fd_plan", &format!("{name}.plan"), sel, plan.as_bytes());
    }
    for (k, m) in fx.models.iter().enumerate() {
        let name = fx.names[m.domain];
        let n = fx.models.len() as u8;
        let valid = Some(b'0' + k as u8);
        let empty = Some(b'0' + n + k as u8);
        write(
            "model_manifest",
            &format!("{name}.json"),
            valid,
            m.manifest.as_bytes(),
        );
        write(
            "model_manifest",
            &format!("{name}-empty-tensors.json"),
            empty,
            m.manifest.as_bytes(),
        );
        write(
            "safetensors",
            &format!("{name}-classifiers.safetensors"),
            valid,
            m.classifiers,
        );
        write(
            "safetensors",
            &format!("{name}-samplers.safetensors"),
            empty,
            m.samplers,
        );
    }
    for (k, p) in fx.pools.iter().enumerate() {
        let name = fx.names[p.domain];
        let n = fx.pools.len() as u8;
        let valid = Some(b'0' + k as u8);
        let empty = Some(b'0' + n + k as u8);
        write(
            "pool_manifest",
            &format!("{name}.json"),
            valid,
            p.manifest.as_bytes(),
        );
        write(
            "pool_manifest",
            &format!("{name}-empty-weights.json"),
            empty,
            p.manifest.as_bytes(),
        );
        let sel = Some(b'0' + 2 * fx.models.len() as u8 + k as u8);
        write(
            "safetensors",
            &format!("{name}-pool.safetensors"),
            sel,
            p.weights,
        );
    }
    for (k, p) in fx.policies.iter().enumerate() {
        let n = fx.policies.len() as u8;
        let name = ["satellites-gnn", "satellites-transformer"][k];
        write(
            "policy_manifest",
            &format!("{name}.json"),
            Some(b'0' + k as u8),
            p.manifest.as_bytes(),
        );
        write(
            "policy_manifest",
            &format!("{name}-empty-weights.json"),
            Some(b'0' + n + k as u8),
            p.manifest.as_bytes(),
        );
    }
}
