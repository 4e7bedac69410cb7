//! Fixture suite: one spec per diagnostic code, its rendering pinned by a snapshot.
//!
//! A fixture named `compiler__unknown_type.ivn` must produce `compiler::unknown_type`.
//! Update snapshots with `INSTA_UPDATE=always cargo test --release --test suite diagnostics` and review the diff.

use ivntr_compiler::{Style, codes, compile, render};
use std::path::Path;

fn rendered(path: &Path) -> (String, Vec<&'static str>) {
    let src = std::fs::read_to_string(path).expect("fixture");
    let out = compile(&src, &ivntr_domains::natives());
    let name = path.file_name().unwrap().to_string_lossy();
    (
        render(&out.diagnostics, &name, &src, Style::Plain),
        out.diagnostics.iter().map(|d| d.code).collect(),
    )
}

#[test]
fn each_fixture_renders_as_its_snapshot() {
    insta::glob!("..", "fixtures/diagnostics/*.ivn", |path| {
        let (text, found) = rendered(path);
        let stem = path
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .replace("__", "::");
        if stem != "many_errors" {
            assert!(
                found.contains(&stem.as_str()),
                "{stem} not among {found:?}:\n{text}"
            );
        }
        insta::assert_snapshot!(text);
    });
}

#[test]
fn every_code_has_a_fixture() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diagnostics");
    for code in codes::ALL {
        let file = dir.join(format!("{}.ivn", code.replace("::", "__")));
        assert!(file.exists(), "no fixture for {code}");
    }
}

#[test]
fn all_errors_of_a_file_are_reported() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/diagnostics");
    let (_, found) = rendered(&dir.join("many_errors.ivn"));
    for code in [
        codes::UNKNOWN_TYPE,
        codes::NON_BOOLEAN,
        codes::UNKNOWN_FEATURE,
        codes::UNKNOWN_NAME,
        codes::UNKNOWN_PREDICATE,
    ] {
        assert!(found.contains(&code), "{code} missing from {found:?}");
    }
}

/// Which cycle a spec with several is reported by, and where, does not change between runs
/// (each compile builds its maps anew, with new hash seeds): the search starts from the
/// declarations in order.
#[test]
fn mutual_recursion_is_reported_the_same_way_every_time() {
    let src = "domain d
type ball { x: real }
fn f(v: real) -> real = if v < 1 then 0 else g(v - 1)
fn g(v: real) -> real = if v < 1 then 0 else h(v - 1)
fn h(v: real) -> real = if v < 1 then 0 else f(v - 1)
fn p(v: real) -> real = if v < 1 then 0 else q(v - 1)
fn q(v: real) -> real = if v < 1 then 0 else p(v - 1)
goal Far(b: ball) = f(b.x) + p(b.x) > 1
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
    let first = compile(src, &ivntr_domains::natives());
    let text = render(&first.diagnostics, "cycles.ivn", src, Style::Plain);
    assert!(text.contains("`f` calls itself"), "{text}");
    for _ in 0..32 {
        let again = compile(src, &ivntr_domains::natives());
        assert_eq!(
            render(&again.diagnostics, "cycles.ivn", src, Style::Plain),
            text
        );
    }
}
