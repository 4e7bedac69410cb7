//! Building states by hand and stepping controllers by name, for the dynamics tests.
#![allow(dead_code)]

use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::{Step, step};
use ivntr_compiler::state::{Objects, State};
use ivntr_compiler::value::ObjId;
use rand::SeedableRng;
use std::sync::Arc;

pub mod climb;

pub fn domain(name: &str) -> Domain {
    ivntr_domains::compile_bundled(name).expect("a bundled domain that compiles")
}

/// A state with `counts` objects per type name, all features zero.
pub fn state(d: &Domain, counts: &[(&str, usize)]) -> State {
    let mut n = vec![0; d.types.len()];
    for (t, k) in counts {
        n[d.type_id(t).expect("type")] = *k;
    }
    State::zeroed(Arc::new(Objects::new(d, &n)))
}

fn obj(s: &State, name: &str) -> ObjId {
    s.objects
        .by_name(name)
        .unwrap_or_else(|| panic!("no object {name}"))
}

fn offset(d: &Domain, s: &State, o: &str, f: &str) -> usize {
    let id = obj(s, o);
    let ty = &d.types[s.objects.types[id as usize]];
    s.objects.offsets[id as usize]
        + ty.feature(f)
            .unwrap_or_else(|| panic!("no feature {f}"))
            .offset
}

pub fn set(d: &Domain, s: &mut State, o: &str, features: &[(&str, f64)]) {
    for (f, v) in features {
        let i = offset(d, s, o, f);
        s.data[i] = *v;
    }
}

pub fn get(d: &Domain, s: &State, o: &str, f: &str) -> f64 {
    s.data[offset(d, s, o, f)]
}

pub fn run(d: &Domain, s: &State, ctrl: &str, args: &[&str], params: &[f64]) -> Step {
    run_seeded(d, s, ctrl, args, params, 0)
}

pub fn holds(d: &Domain, s: &State, pred: &str, args: &[&str]) -> bool {
    let mut m = Machine::new(d);
    let p = d
        .pred_id(pred)
        .unwrap_or_else(|| panic!("no predicate {pred}"));
    let args: Vec<ObjId> = args.iter().map(|a| obj(s, a)).collect();
    m.predicate(p, &args, s).expect("evaluates")
}

/// Writes a structured feature (a pose, a vector) component by component.
pub fn set_floats(d: &Domain, s: &mut State, o: &str, f: &str, v: &[f64]) {
    let i = offset(d, s, o, f);
    s.data[i..i + v.len()].copy_from_slice(v);
}

/// Reads `n` floats of a structured feature.
pub fn get_floats(d: &Domain, s: &State, o: &str, f: &str, n: usize) -> Vec<f64> {
    let i = offset(d, s, o, f);
    s.data[i..i + n].to_vec()
}

/// One object of a hand-built scene: its pose features and its other features.
pub struct Placed<'a> {
    /// The object's name (`robot0`, `target1`, …).
    pub name: &'a str,
    /// Pose features and their values.
    pub poses: &'a [(&'a str, [f64; 7])],
    /// Other features and their values.
    pub features: &'a [(&'a str, f64)],
}

/// A state with `counts` objects per type name, all features zero but those `placed` sets: a
/// scene written as a table.
pub fn scene_of(d: &Domain, counts: &[(&str, usize)], placed: &[Placed]) -> State {
    let mut s = state(d, counts);
    for p in placed {
        for (f, v) in p.poses {
            set_floats(d, &mut s, p.name, f, v);
        }
        set(d, &mut s, p.name, p.features);
    }
    s
}

/// A pose3 `[x y z qw qx qy qz]` with yaw `yaw` and pitch `pitch` (radians).
pub fn pose3(x: f64, y: f64, z: f64, pitch: f64, yaw: f64) -> [f64; 7] {
    let q = nalgebra::UnitQuaternion::from_euler_angles(0.0, pitch, yaw);
    [x, y, z, q.w, q.i, q.j, q.k]
}

/// A pose3 as an isometry.
pub fn iso(p: &[f64]) -> nalgebra::Isometry3<f64> {
    nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(p[0], p[1], p[2]),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            p[3], p[4], p[5], p[6],
        )),
    )
}

/// `run` with an explicit seed for the effect noise.
pub fn run_seeded(
    d: &Domain,
    s: &State,
    ctrl: &str,
    args: &[&str],
    params: &[f64],
    seed: u64,
) -> Step {
    let mut m = Machine::new(d);
    let c = d
        .controller_id(ctrl)
        .unwrap_or_else(|| panic!("no controller {ctrl}"));
    let args: Vec<ObjId> = args.iter().map(|a| obj(s, a)).collect();
    step(&mut m, s, c, &args, params, &mut Rng::seed_from_u64(seed)).expect("step")
}

/// Asserts that the step's guard failed: not applied, and the state is unchanged.
pub fn assert_noop(d: &Domain, s: &State, ctrl: &str, args: &[&str], params: &[f64], why: &str) {
    let r = run(d, s, ctrl, args, params);
    assert!(!r.applied, "{ctrl}{args:?} applied, though {why}");
    assert_eq!(
        r.state.data, s.data,
        "{ctrl}{args:?}: a no-op keeps the state"
    );
}

/// Asserts that `after` equals `before` outside the listed `(object, feature, width)` features:
/// an effect writes only what its controller names.
pub fn assert_changes_only(
    d: &Domain,
    before: &State,
    after: &State,
    changed: &[(&str, &str, usize)],
) {
    let mut expect = before.clone();
    for (o, f, n) in changed {
        let v = get_floats(d, after, o, f, *n);
        set_floats(d, &mut expect, o, f, &v);
    }
    assert_eq!(expect.data, after.data, "only {changed:?} may change");
}

/// The yaw of a pose3 `[x y z qw qx qy qz]`.
pub fn yaw_of(p: &[f64]) -> f64 {
    iso(p).rotation.euler_angles().2
}

/// Whether two poses agree within `tol` (metres, radians).
pub fn same_pose(a: &nalgebra::Isometry3<f64>, b: &nalgebra::Isometry3<f64>, tol: f64) -> bool {
    (a.translation.vector - b.translation.vector).norm() < tol
        && a.rotation.angle_to(&b.rotation) < tol
}

/// The specs' `look_at`: the x-axis from `eye` to `target`, the z-axis `up` made orthogonal to
/// it (not for views along `up`).
pub fn look_at(
    eye: nalgebra::Vector3<f64>,
    target: nalgebra::Vector3<f64>,
    up: nalgebra::Vector3<f64>,
) -> nalgebra::Isometry3<f64> {
    let x = (target - eye).normalize();
    let z = (up - x * up.dot(&x)).normalize();
    let r = nalgebra::Rotation3::from_basis_unchecked(&[x, z.cross(&x), z]);
    nalgebra::Isometry3::from_parts(
        eye.into(),
        nalgebra::UnitQuaternion::from_rotation_matrix(&r),
    )
}
