//! The domains that ship with ivntr, as `.ivn` specs embedded in the binary, and the native
//! builtins those specs may call.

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
}

/// Every bundled domain.
pub const BUNDLED: &[Bundled] = &[
    Bundled {
        name: "satellites",
        file: "satellites.ivn",
        source: include_str!("../specs/satellites.ivn"),
        summary: "satellites calibrate, spray and read objects with three instruments",
    },
    Bundled {
        name: "blocks",
        file: "blocks.ivn",
        source: include_str!("../specs/blocks.ivn"),
        summary: "a gripper packs pairs of cubes into two-level towers",
    },
    Bundled {
        name: "measure-mul",
        file: "measure-mul.ivn",
        source: include_str!("../specs/measure-mul.ivn"),
        summary: "a Spot calibrates its hand camera on one target, then measures every target",
    },
    Bundled {
        name: "climb-measure",
        file: "climb-measure.ivn",
        source: include_str!("../specs/climb-measure.ivn"),
        summary: "a Spot measures low targets from the ground and high ones from a stair it carries there",
    },
    Bundled {
        name: "climb-transport",
        file: "climb-transport.ivn",
        source: include_str!("../specs/climb-transport.ivn"),
        summary: "a Spot picks its target and puts it onto the other, climbing stairs to high ones",
    },
];

/// Looks a bundled domain up by name.
pub fn find(name: &str) -> Option<&'static Bundled> {
    BUNDLED.iter().find(|b| b.name == name)
}
