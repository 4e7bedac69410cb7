//! The bundled specs parse, and syntax errors point at the offending token.

use ivntr_grammar::{MAX_DEPTH, parse};

#[test]
fn bundled_specs_parse() {
    for src in [
        include_str!("../../domains/specs/satellites.ivn"),
        include_str!("../../domains/specs/blocks.ivn"),
    ] {
        if let Err(e) = parse(src) {
            panic!(
                "{e:?} at {:?}",
                &src[e.span.start..(e.span.start + 30).min(src.len())]
            );
        }
    }
}

#[test]
fn syntax_error_points_at_token() {
    let src = "domain d\nconst A = 1 +\ntype t { x: real }";
    let e = parse(src).unwrap_err();
    assert_eq!(&src[e.span.start..e.span.end], "type");
    assert!(
        e.message.contains("expected an expression"),
        "{}",
        e.message
    );
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let deep = format!(
        "domain d\nconst A = {}1{}",
        "(".repeat(100_000),
        ")".repeat(100_000)
    );
    assert!(parse(&deep).unwrap_err().message.contains("nesting"));
    let chain = format!("domain d\nconst A = 1{}", " + 1".repeat(MAX_DEPTH * 4));
    assert!(parse(&chain).unwrap_err().message.contains("nesting"));
    let lets = format!(
        "domain d\nconst A = {}1",
        "let a = 1 in ".repeat(MAX_DEPTH * 2)
    );
    assert!(parse(&lets).unwrap_err().message.contains("nesting"));
    let nots = format!("domain d\nconst A = {}true", "!".repeat(MAX_DEPTH * 2));
    assert!(parse(&nots).unwrap_err().message.contains("nesting"));
}

#[test]
fn oversized_input_is_rejected() {
    let big = format!("domain d\n{}", "// filler\n".repeat(30_000));
    assert!(parse(&big).unwrap_err().message.contains("larger than"));
}

#[test]
fn worst_case_keyword_nesting_fits_the_parser_stack() {
    // Unbracketed nesting up to the size limit: rejected as too deep, without overflowing.
    let unit = "let a = 1 in ";
    let n = (ivntr_grammar::MAX_SOURCE_BYTES - 40) / unit.len();
    let lets = format!("domain d\nconst A = {}1", unit.repeat(n));
    assert!(parse(&lets).unwrap_err().message.contains("nesting"));
    let unit = "if true then 1 else ";
    let n = (ivntr_grammar::MAX_SOURCE_BYTES - 40) / unit.len();
    let ifs = format!("domain d\nconst A = {}1", unit.repeat(n));
    let e = parse(&ifs).unwrap_err();
    assert!(e.message.contains("nesting"), "{e:?}");
}
