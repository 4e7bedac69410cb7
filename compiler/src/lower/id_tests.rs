//! `id` features: a feature kind that reads as a `real`, reserved as a type name, and only a
//! feature kind (not a value type).

use crate::natives::Natives;
use crate::types::FeatureKind;
use crate::{Severity, compile};

fn errors(src: &str) -> Vec<String> {
    compile(src, &Natives::new())
        .diagnostics
        .iter()
        .filter(|d| d.severity == Severity::Error)
        .map(|d| d.message.clone())
        .collect()
}

const SPEC: &str = "domain d
type robot { target_id: id, x: real }
type target { object_id: id }
static Aimed(r: robot, t: target) = abs(r.target_id - t.object_id) < 0.5
goal Far(r: robot) = r.x > 1
controller Push(r: robot, t: target) {
  guard Aimed(r, t)
  params { dx in [0, 1] }
  effect { r.x = r.x + dx + 0 * r.target_id }
  oracle { pre Aimed(r, t) add Far(r) sample { dx = uniform(0, 1) } }
}
tasks {
  train { robot: 1, target: 2 }
  test  { robot: 1, target: 3 }
  init {
    for r: robot { r.target_id = randint(0, num(target)) }
    for t: target { t.object_id = index(t) }
  }
  goal { for r: robot { achieve Far(r) } }
}
";

#[test]
fn an_id_feature_reads_as_a_real_and_keeps_its_kind() {
    let out = compile(SPEC, &Natives::new());
    let d = out
        .domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics));
    let robot = &d.types[d.type_id("robot").unwrap()];
    let kinds: Vec<FeatureKind> = robot.features.iter().map(|f| f.kind).collect();
    assert_eq!(kinds, [FeatureKind::Id, FeatureKind::Real]);
    assert_eq!(robot.width, 2);
}

#[test]
fn id_names_no_type_and_no_value() {
    let e = errors(&SPEC.replace("type target {", "type id { n: real }\ntype target {"));
    assert!(
        e.iter().any(|m| m.contains("`id` is a builtin type")),
        "{e:?}"
    );
    // A feature kind, not a value type: no parameter or function result is an `id`.
    let e = errors(&format!("{SPEC}fn f(x: id) -> real = x\n"));
    assert!(!e.is_empty(), "an `id` parameter must be refused");
}
