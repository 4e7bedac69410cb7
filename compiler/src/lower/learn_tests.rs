//! The `learn` block: values reach the compiled domain; unknown keys and bad values are errors.

use crate::natives::Natives;
use crate::{Severity, compile};

const SPEC: &str = "domain d
type ball { x: real }
goal Far(b: ball) = b.x > 1
controller Push(b: ball) {
  params { dx in [0, 1] }
  effect { b.x = b.x + dx }
  oracle { add Far(b) sample { dx = uniform(0, 1) } }
}
tasks {
  train { ball: 1 }
  test  { ball: 2 }
  init { for b: ball { b.x = uniform(0, 1) } }
  goal { for b: ball { achieve Far(b) } }
}
";

fn with(learn: &str) -> crate::Compiled {
    compile(&format!("{SPEC}{learn}\n"), &Natives::new())
}

#[test]
fn learn_settings_reach_the_domain() {
    let out = with(
        "learn { demos: 2000, binary_budget: 64, unary_steps: 200, guidance: 0.05, loss: 0.01 }",
    );
    assert!(out.diagnostics.is_empty(), "{:?}", out.diagnostics);
    let l = out.domain.unwrap().learn;
    assert_eq!(l.demos, Some(2000));
    assert_eq!(l.binary_budget, Some(64));
    assert_eq!(l.unary_steps, Some(200));
    assert_eq!(l.guidance, Some(0.05));
    assert_eq!(l.loss, Some(0.01));
    assert_eq!(l.unary_budget, None);
}

#[test]
fn bad_learn_settings_are_errors() {
    for (block, needle) in [
        (
            "learn { binary_budgt: 3 }",
            "unknown learn setting `binary_budgt`",
        ),
        (
            "learn { binary_budget: 0 }",
            "must be a positive whole number",
        ),
        (
            "learn { unary_steps: 2.5 }",
            "must be a positive whole number",
        ),
        ("learn { loss: 0 }", "must be a positive number"),
        ("learn { max_level: 2, max_level: 3 }", "twice"),
    ] {
        let out = with(block);
        let errors: Vec<_> = out
            .diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error)
            .collect();
        assert!(
            errors.iter().any(|d| d.message.contains(needle)),
            "{block}: {:?}",
            out.diagnostics
        );
        assert!(out.domain.is_none(), "{block}");
    }
}
