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
