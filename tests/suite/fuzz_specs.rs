//! Fuzzing the whole front end and runtime with mutated specs: whatever the input, compiling,
//! rendering diagnostics, generating tasks and emitting PDDL must not panic, overflow the stack
//! or hang (the evaluator's step budget bounds every run).
//!
//! `cargo test --release --test suite fuzz_specs` runs a few hundred cases; set `IVNTR_FUZZ_CASES`
//! (e.g. 100000) for a long campaign. proptest prints a minimal failing input if one is found.

use crate::support::mutation::{self, Mutation};
use ivntr_compiler::ir::Dist;
use ivntr_compiler::{Style, compile, pddl, render, taskgen};
use proptest::prelude::*;

/// Fragments that steer mutations towards the interesting corners of the language.
const TOKENS: &[&str] = &[
    "(",
    ")",
    "{",
    "}",
    "[",
    "]",
    ",",
    ";",
    ".",
    ":",
    "=",
    "==",
    "=>",
    "||",
    "&&",
    "!",
    "-",
    "+",
    "*",
    "/",
    "%",
    "<",
    "<=",
    "let ",
    " in ",
    "if ",
    " then ",
    " else ",
    "forall ",
    "exists ",
    "count ",
    "min ",
    "argmin ",
    "sum ",
    "tries 100000000 ",
    "require false ",
    "achieve ",
    "for ",
    "x: ",
    "real",
    "bool",
    "pose3",
    "vec[3]",
    "cloud[1000000]",
    "list[",
    "uniform(0, 1)",
    "normal(0, 1)",
    "choice(",
    "range(0, 1000000)",
    "objects(block)",
    "num(object)",
    "index(",
    "1e308",
    "0",
    "-1",
    "NaN",
    "inf",
    "pi",
    "satellite",
    "object",
    "block",
    "robot",
    "x",
    "pose_z",
    "Sees",
    "On",
    "oracle ",
    "goal ",
    "static ",
    "given ",
    "controller ",
    "params { u in [0, 1] }",
    "guard ",
    "effect { ",
    "sample { ",
    "native fn ",
    "type t { }",
    "fn f(a: real) -> real = ",
    "\u{0}",
    "\u{feff}",
    "é",
    "🚀",
    "/*",
    "*/",
    "//",
    "\n",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0..1.0, 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (
            0.0..1.0,
            prop::collection::vec(prop::sample::select(TOKENS), 1..4)
        )
            .prop_map(|(at, t)| Mutation::Insert {
                at,
                text: t.concat()
            }),
        (0.0..1.0, 1usize..200, 0.0..1.0).prop_map(|(at, len, to)| Mutation::Duplicate {
            at,
            len,
            to
        }),
        (0.0..1.0, prop::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(at, bytes)| Mutation::Bytes { at, bytes }),
    ]
}

fn apply(src: &str, muts: &[Mutation]) -> String {
    let mut b = src.as_bytes().to_vec();
    mutation::apply(&mut b, muts);
    String::from_utf8_lossy(&b).into_owned()
}

fn seeds() -> Vec<String> {
    let mut v: Vec<String> = ivntr_domains::BUNDLED
        .iter()
        .map(|b| b.source.to_string())
        .collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diagnostics");
    let mut fixtures: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    fixtures.sort();
    v.extend(fixtures.iter().map(|p| std::fs::read_to_string(p).unwrap()));
    v
}

/// Everything a user can make the tool do with one spec.
fn exercise(src: &str) {
    let natives = ivntr_domains::natives();
    let out = compile(src, &natives);
    for d in &out.diagnostics {
        for l in &d.labels {
            assert!(
                l.span.start <= l.span.end && l.span.end <= src.len(),
                "label out of bounds: {d:?}"
            );
        }
    }
    let _ = render(&out.diagnostics, "fuzz.ivn", src, Style::Plain);
    let Some(domain) = out.domain else { return };
    let _ = pddl::domain_pddl(&domain);
    for dist in [Dist::Train, Dist::Test] {
        if let Ok(t) = taskgen::generate_one(&domain, dist, 0, 0) {
            let _ = pddl::problem_pddl(&domain, &t, "p");
        }
    }
}

fn cases() -> u32 {
    std::env::var("IVNTR_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_specs_never_panic(seed in 0usize..32, muts in prop::collection::vec(mutation(), 1..6)) {
        let seeds = seeds();
        let src = apply(&seeds[seed % seeds.len()], &muts);
        exercise(&src);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        exercise(&String::from_utf8_lossy(&bytes));
    }
}

#[test]
fn hostile_inputs_fail_cleanly() {
    let spec = |body: &str| {
        format!(
            "domain d\ntype t {{ x: real }}\n{body}\ntasks {{ train {{ t: 2 }} test {{ t: 2 }} init {{ for a: t {{ a.x = 0 }} }} goal {{ }} }}\n"
        )
    };
    for src in [
        String::new(),
        "\u{0}\u{1}\u{2}".repeat(1000),
        "domain".into(),
        format!("domain d\n{}", "type t { x: real }\n".repeat(5000)),
        spec("fn f(a: real) -> real = sum i in range(0, 1000000). sum j in range(0, 1000000). i * j\ngiven P(a: t) = f(1) > 0"),
        // Loops with empty bodies over huge lists: every iteration spends the budget.
        "domain d\ntype t { x: real }\ngoal G(a: t) = a.x > 0\ntasks { train { t: 1 } test { t: 1 } init { let l = range(0, 1000000) for a in l { for c in l { } } } goal { for a: t { achieve G(a) } } }\n".into(),
        // Retry loops nested inside retry loops: the step budget stops them.
        "domain d\ntype t { x: real }\ngoal G(a: t) = a.x > 0\ntasks { train { t: 3 } test { t: 3 } init tries 100000000 { for a: t tries 100000000 { a.x = uniform(0, 1); require false } } goal { for a: t { achieve G(a) } } }\n".into(),
    ] {
        exercise(&src);
    }
}
