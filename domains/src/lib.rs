//! The domains that ship with ivntr, as `.ivn` specs embedded in the binary, and the native
//! builtins those specs may call.

pub mod engrave_mesh;
mod natives;
pub mod region;
pub mod spot_arm;

pub use natives::natives;

/// A bundled domain.
#[derive(Clone, Copy, Debug)]
pub struct Bundled {
    /// The name it is selected by (`ivntr check satellites`).
    pub name: &'static str,
    /// The file name shown in diagnostics.
    pub file: &'static str,
    /// The spec's source.
    pub source: &'static str,
    /// One line about it.
    pub summary: &'static str,
    /// Its robot file (`domains/robots/NAME.robot`), for the domains a Spot executes.
    pub robot: Option<&'static str>,
}

/// Every bundled domain.
pub const BUNDLED: &[Bundled] = &[
    Bundled {
        name: "satellites",
        file: "satellites.ivn",
        source: include_str!("../specs/satellites.ivn"),
        summary: "satellites calibrate, spray and read objects with three instruments",
        robot: None,
    },
    Bundled {
        name: "blocks",
        file: "blocks.ivn",
        source: include_str!("../specs/blocks.ivn"),
        summary: "a gripper packs pairs of cubes into two-level towers",
        robot: None,
    },
    Bundled {
        name: "measure-mul",
        file: "measure-mul.ivn",
        source: include_str!("../specs/measure-mul.ivn"),
        summary: "a Spot calibrates its hand camera on one target, then measures every target",
        robot: Some(include_str!("../robots/measure-mul.robot")),
    },
    Bundled {
        name: "climb-measure",
        file: "climb-measure.ivn",
        source: include_str!("../specs/climb-measure.ivn"),
        summary: "a Spot measures low targets from the ground and high ones from a stair it carries there",
        robot: Some(include_str!("../robots/climb-measure.robot")),
    },
    Bundled {
        name: "climb-transport",
        file: "climb-transport.ivn",
        source: include_str!("../specs/climb-transport.ivn"),
        summary: "a Spot picks its target and puts it onto the other, climbing stairs to high ones",
        robot: Some(include_str!("../robots/climb-transport.robot")),
    },
    Bundled {
        name: "engrave",
        file: "engrave.ivn",
        source: include_str!("../specs/engrave.ivn"),
        summary: "a gripper turns blocks over, stacks them and engraves matching reliefs, seen as point clouds",
        robot: None,
    },
];

/// Looks a bundled domain up by name.
pub fn find(name: &str) -> Option<&'static Bundled> {
    BUNDLED.iter().find(|b| b.name == name)
}

/// The bundled domain `name`, compiled with the native builtins; `None` if there is no such
/// domain. Every bundled spec compiles without errors (`tests/bundled.rs`).
pub fn compile_bundled(name: &str) -> Option<ivntr_compiler::ir::Domain> {
    ivntr_compiler::compile(find(name)?.source, &natives()).domain
}

/// One domain's IVNTR row of the paper's Table I: the success rates it published.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperRow {
    /// The domain's name (as its spec's `domain` line and `ivntr domains` spell it).
    pub domain: &'static str,
    /// Train-distribution success, percent.
    pub train: f64,
    /// Test-distribution success, percent.
    pub test: f64,
}

/// Table I's IVNTR row for each of the paper's six domains (Engrave is not bundled yet). These
/// are the paper's figures, printed beside ours; nothing is computed from them.
pub const TABLE_I: &[PaperRow] = &[
    PaperRow {
        domain: "satellites",
        train: 99.2,
        test: 93.2,
    },
    PaperRow {
        domain: "blocks",
        train: 100.0,
        test: 82.0,
    },
    PaperRow {
        domain: "measure-mul",
        train: 90.0,
        test: 88.4,
    },
    PaperRow {
        domain: "climb-measure",
        train: 91.6,
        test: 65.6,
    },
    PaperRow {
        domain: "climb-transport",
        train: 79.2,
        test: 53.2,
    },
    PaperRow {
        domain: "engrave",
        train: 98.4,
        test: 79.2,
    },
];

/// One baseline's row of the paper's Table I for one domain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperBaseline {
    /// The domain's name.
    pub domain: &'static str,
    /// The method, as `--approach` spells it (`gnn`, `transformer`, `fosae`, `grammar`,
    /// `random`).
    pub method: &'static str,
    /// Train-distribution success, percent.
    pub train: f64,
    /// Test-distribution success, percent.
    pub test: f64,
}

/// Table I's baseline rows (the paper's figures, printed beside ours; nothing is computed from
/// them). Grammar has no Engrave figure.
pub const TABLE_I_BASELINES: &[PaperBaseline] = &{
    const D: [&str; 6] = [
        "satellites",
        "blocks",
        "measure-mul",
        "climb-measure",
        "climb-transport",
        "engrave",
    ];
    const fn row(d: usize, method: &'static str, train: f64, test: f64) -> PaperBaseline {
        PaperBaseline {
            domain: D[d],
            method,
            train,
            test,
        }
    }
    [
        row(0, "gnn", 74.0, 6.0),
        row(1, "gnn", 82.4, 24.0),
        row(2, "gnn", 2.4, 1.2),
        row(3, "gnn", 20.8, 0.7),
        row(4, "gnn", 48.0, 2.0),
        row(5, "gnn", 0.0, 0.0),
        row(0, "transformer", 46.8, 1.2),
        row(1, "transformer", 24.4, 7.6),
        row(2, "transformer", 10.0, 2.4),
        row(3, "transformer", 29.2, 0.0),
        row(4, "transformer", 10.4, 0.8),
        row(5, "transformer", 0.0, 0.0),
        row(0, "fosae", 100.0, 34.8),
        row(1, "fosae", 2.4, 0.4),
        row(2, "fosae", 3.6, 1.2),
        row(3, "fosae", 21.2, 0.0),
        row(4, "fosae", 45.6, 0.8),
        row(5, "fosae", 0.0, 0.0),
        row(0, "grammar", 0.0, 0.0),
        row(1, "grammar", 0.0, 0.0),
        row(2, "grammar", 0.0, 0.0),
        row(3, "grammar", 0.0, 0.0),
        row(4, "grammar", 0.0, 0.0),
        row(0, "random", 0.0, 0.0),
        row(1, "random", 10.6, 1.2),
        row(2, "random", 0.0, 0.0),
        row(3, "random", 0.0, 0.0),
        row(4, "random", 0.0, 0.0),
        row(5, "random", 0.0, 0.0),
    ]
};

/// How Table I names a method that `--approach` spells `method` (`gnn` → `GNN`), if it has it.
pub fn paper_method_name(method: &str) -> Option<&'static str> {
    Some(match method {
        "ivntr" => "IVNTR",
        "gnn" => "GNN",
        "transformer" => "Transformer",
        "fosae" => "FOSAE",
        "grammar" => "Grammar",
        "random" => "Random",
        _ => return None,
    })
}

/// Table I's row of baseline `method` for the domain named `domain`, if the paper has one.
pub fn table_i_baseline(domain: &str, method: &str) -> Option<&'static PaperBaseline> {
    let domain = paper_domain(domain);
    TABLE_I_BASELINES
        .iter()
        .find(|r| r.domain == domain && r.method == method)
}

/// A domain's name as Table I's rows spell it: a spec's domain name (`measure_mul`, as run.json
/// and the reports carry it) or the bundled file's (`measure-mul`).
fn paper_domain(domain: &str) -> String {
    domain.replace('_', "-")
}

/// Table I's IVNTR row for the domain named `domain`, if the paper has one.
pub fn table_i(domain: &str) -> Option<&'static PaperRow> {
    let domain = paper_domain(domain);
    TABLE_I.iter().find(|r| r.domain == domain)
}
