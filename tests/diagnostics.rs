//! Fixture suite: one spec per diagnostic code, its rendering pinned by a snapshot.
//!
//! A fixture named `compiler__unknown_type.ivn` must produce `compiler::unknown_type`.
//! Update snapshots with `INSTA_UPDATE=always cargo test --test diagnostics` and review the diff.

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
    insta::glob!("fixtures/diagnostics/*.ivn", |path| {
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
