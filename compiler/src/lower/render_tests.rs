//! The `render` block: hints reach the compiled domain checked against the spec's types,
//! features and constants; anything else is an error naming what is wrong.

use crate::natives::Natives;
use crate::{Severity, compile};

const SPEC: &str = "domain d
const SIDE = 0.4
const FLOOR = [0, 0, 2, 0, 2, 2, 0, 2]
const ORIGIN = [0, 0]
type robot { gripper: real, body: pose2, hand: pose2 }
type parcel { pose: pose2, carried: real, delivered: real }
type tag { x: real, scan: cloud[4] }
goal Delivered(c: parcel) = c.delivered > 0.5
controller Drop(r: robot, c: parcel, t: tag) {
  effect { c.delivered = 1 + 0 * r.gripper + 0 * c.carried + 0 * t.x + 0 * r.body.x + 0 * r.hand.x + 0 * c.pose.x + 0 * t.scan[0].x }
  oracle { add Delivered(c) }
}
tasks {
  train { robot: 1, parcel: 1, tag: 1 }
  test  { robot: 1, parcel: 2, tag: 1 }
  init { for c: parcel { c.delivered = 0 } }
  goal { for c: parcel { achieve Delivered(c) } }
}
";

fn with(render: &str) -> crate::Compiled {
    compile(&format!("{SPEC}{render}\n"), &Natives::new())
}

#[test]
fn render_hints_reach_the_domain() {
    let out = with(
        "render { legged: robot, platform: parcel, platform_size: SIDE, done: delivered, held: [carried], regions: [FLOOR] }",
    );
    let errors: Vec<_> = out
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
    let d = out.domain.unwrap();
    let r = &d.render;
    assert_eq!(r.legged, d.type_id("robot"));
    assert_eq!(r.platform, d.type_id("parcel"));
    assert_eq!(r.platform_size, 0.4);
    assert_eq!(r.done, ["delivered"]);
    assert_eq!(r.held, ["carried"]);
    // The corners, counter-clockwise from the one at the lowest angle about the centre.
    assert_eq!(
        r.regions,
        [[[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]]
    );
    assert_eq!(r.side, None);
    let side = with("render { side: tag }").domain.unwrap();
    assert_eq!(side.render.side, side.type_id("tag"));
    // No block: nothing but plain objects.
    let plain = with("").domain.unwrap().render;
    assert_eq!(plain, crate::ir::RenderHints::default());
}

#[test]
fn bad_render_hints_are_errors() {
    for (block, needle) in [
        ("render { legged: robbot }", "no type `robbot`"),
        ("render { platform: tag }", "no pose feature"),
        ("render { legged: [robot, parcel] }", "must name one type"),
        ("render { platform_size: 0 }", "positive number"),
        ("render { platform_size: FLOOR }", "positive number"),
        (
            "render { done: [colour] }",
            "no type has a feature `colour`",
        ),
        (
            "render { regions: [ORIGIN] }",
            "not a constant of four corners",
        ),
        ("render { regions: 3 }", "must name constants"),
        (
            "render { side: parcel }",
            "no cloud feature to draw from the side",
        ),
        ("render { side: crate }", "no type `crate`"),
        ("render { scale: 2 }", "unknown render setting `scale`"),
        ("render { done: delivered, done: carried }", "defined twice"),
    ] {
        let out = with(block);
        assert!(
            out.diagnostics
                .iter()
                .any(|d| d.severity == Severity::Error && d.message.contains(needle)),
            "{block}: {:?}",
            out.diagnostics
        );
    }
}
