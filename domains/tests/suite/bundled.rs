//! Every bundled spec compiles without errors or warnings.

use ivntr_compiler::{Style, compile, render};

#[test]
fn bundled_specs_compile_cleanly() {
    let natives = ivntr_domains::natives();
    for b in ivntr_domains::BUNDLED {
        let out = compile(b.source, &natives);
        let text = render(&out.diagnostics, b.file, b.source, Style::Plain);
        assert!(out.diagnostics.is_empty(), "{}:\n{text}", b.name);
        assert!(out.domain.is_some());
    }
}

/// Every bundled domain of the paper finds its Table I rows under its spec's domain name (what
/// run.json and the reports carry, `measure_mul`) as under its bundled name (`measure-mul`).
#[test]
fn table_i_is_found_under_the_specs_domain_name() {
    let natives = ivntr_domains::natives();
    for b in ivntr_domains::BUNDLED {
        let Some(row) = ivntr_domains::table_i(b.name) else {
            continue;
        };
        let domain = compile(b.source, &natives).domain.expect("compiles");
        let by_spec = ivntr_domains::table_i(&domain.name).map(|r| (r.train, r.test));
        assert_eq!(by_spec, Some((row.train, row.test)), "{}", domain.name);
        assert!(
            ivntr_domains::table_i_baseline(&domain.name, "gnn").is_some(),
            "{}",
            domain.name
        );
    }
}
