//! Robot files: one fixture per diagnostic code (compiled against Climb-Measure), its rendering
//! pinned by a snapshot; the bundled robot files compile clean against their domains.
//!
//! A fixture named `robot__unknown_skill.robot` must produce `robot::unknown_skill`.

use ivntr_compiler::robot::{Skill, codes, compile_robot};
use ivntr_compiler::{Style, render};
use std::path::Path;

fn rendered(path: &Path) -> (String, Vec<&'static str>) {
    let src = std::fs::read_to_string(path).expect("fixture");
    let domain = ivntr_domains::compile_bundled("climb-measure").expect("bundled");
    let out = compile_robot(&src, &domain);
    let name = path.file_name().unwrap().to_string_lossy();
    (
        render(&out.diagnostics, &name, &src, Style::Plain),
        out.diagnostics.iter().map(|d| d.code).collect(),
    )
}

#[test]
fn each_robot_fixture_renders_as_its_snapshot() {
    insta::glob!("..", "fixtures/robots/*.robot", |path| {
        let (text, found) = rendered(path);
        let stem = path
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .replace("__", "::");
        assert!(
            found.contains(&stem.as_str()),
            "{stem} not among {found:?}:\n{text}"
        );
        insta::assert_snapshot!(text);
    });
}

#[test]
fn every_robot_code_has_a_fixture() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/robots");
    for code in codes::ALL {
        let file = dir.join(format!("{}.robot", code.replace("::", "__")));
        assert!(file.exists(), "no fixture for {code}");
    }
}

#[test]
fn bundled_robot_files_compile_clean_and_map_every_controller() {
    let mut seen = 0;
    for b in ivntr_domains::BUNDLED {
        let Some(text) = b.robot else { continue };
        seen += 1;
        let domain = ivntr_domains::compile_bundled(b.name).unwrap();
        let out = compile_robot(text, &domain);
        assert!(
            out.diagnostics.is_empty(),
            "{}: {}",
            b.name,
            render(&out.diagnostics, b.name, text, Style::Plain)
        );
        let robot = out.robot.expect("compiled");
        assert_eq!(robot.skills.len(), domain.controllers.len());
        for (c, skills) in robot.skills.iter().enumerate() {
            assert!(
                !skills.is_empty(),
                "{}: {} maps to no skill",
                b.name,
                domain.controllers[c].name
            );
        }
        // The map regions came through (every Spot domain has one).
        assert!(!robot.safety.regions.is_empty(), "{}", b.name);
    }
    assert_eq!(seen, 3, "Measure-Mul, Climb-Measure and Climb-Transport");
    // One mapping, read back: Climb-Measure's pick is a hand motion, then a grasp of the stair.
    let domain = ivntr_domains::compile_bundled("climb-measure").unwrap();
    let robot = compile_robot(
        ivntr_domains::find("climb-measure").unwrap().robot.unwrap(),
        &domain,
    )
    .robot
    .unwrap();
    let pick = domain.controller_id("PickObjectFromTop").unwrap();
    assert_eq!(
        robot.skills[pick],
        vec![
            Skill::MoveHand { robot: 0 },
            Skill::Grasp {
                robot: 0,
                object: 1
            }
        ]
    );
    assert!(robot.safety.reach.is_some());
}

#[test]
fn a_hand_skill_needs_an_observed_hand() {
    let domain = ivntr_domains::compile_bundled("climb-measure").unwrap();
    let text = ivntr_domains::find("climb-measure")
        .unwrap()
        .robot
        .unwrap()
        .replace("hand: robot.hand, ", "");
    let out = compile_robot(&text, &domain);
    assert!(out.robot.is_none());
    let found: Vec<&str> = out.diagnostics.iter().map(|d| d.message.as_str()).collect();
    assert!(
        found
            .iter()
            .any(|m| m.contains("`move_hand` needs the robot to report its hand")),
        "{found:?}"
    );
    assert!(out.diagnostics.iter().all(|d| d.code == codes::OBSERVE));
}

#[test]
fn map_regions_contain_points_by_margin() {
    use ivntr_compiler::robot::inside;
    let square = [[0.0, 0.0], [8.0, 0.0], [8.0, 8.0], [0.0, 8.0]];
    assert!(inside(&square, [4.0, 4.0], 0.0));
    assert!(inside(&square, [0.5, 4.0], 0.4));
    assert!(!inside(&square, [0.3, 4.0], 0.4));
    assert!(!inside(&square, [-0.1, 4.0], 0.0));
    assert!(!inside(&square, [4.0, 8.2], 0.0));
}
