//! Native builtins: geometry that is clearer, faster or more robust in Rust than in the
//! expression language. Each is registered with its signature; the compiler type-checks calls.

use crate::engrave_mesh::{self, Relief};
use crate::region::ConvexRegion;
use crate::spot_arm;
use ivntr_compiler::natives::{NativeSpec, Natives};
use ivntr_compiler::types::Ty;
use ivntr_compiler::value::{Value, VecVal};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// The natives every bundled spec may declare.
pub fn natives() -> Natives {
    let mut n = Natives::new();
    n.register(NativeSpec {
        name: "segment_distance",
        params: vec![Ty::Vec(2), Ty::Vec(2), Ty::Vec(2)],
        ret: Ty::Real,
        func: segment_distance,
        doc: "distance from point p to the segment a–b in the plane",
    });
    n.register(NativeSpec {
        name: "box_cloud",
        params: vec![Ty::Vec(3), Ty::Real],
        ret: Ty::Cloud(8),
        func: box_cloud,
        doc: "the 8 corners of an axis-aligned cube of edge `size` centred at `c`, as a point cloud",
    });
    n.register(NativeSpec {
        name: "engrave_cloud",
        params: vec![Ty::Vec(4), Ty::Real],
        ret: Ty::Cloud(engrave_mesh::POINTS),
        func: engrave_cloud,
        doc: "Engrave's block surface sampled face up around its centre: `relief` is x y h σ on the top face, `seed` picks the points",
    });
    n.register(NativeSpec {
        name: "engrave_normals",
        params: vec![Ty::Vec(4), Ty::Real],
        ret: Ty::Cloud(engrave_mesh::POINTS),
        func: engrave_normals,
        doc: "the unit normals of `engrave_cloud(relief, seed)`'s points, in the same order",
    });
    n.register(NativeSpec {
        name: "spot_fk",
        params: vec![Ty::Pose3, Ty::Vec(6)],
        ret: Ty::Pose3,
        func: spot_fk,
        doc: "the Spot hand pose (world) for a body pose (world) and six arm joint angles; error outside the joint limits",
    });
    n.register(NativeSpec {
        name: "spot_reachable",
        params: vec![Ty::Pose3, Ty::Pose3],
        ret: Ty::Bool,
        func: spot_reachable,
        doc: "whether the Spot arm's IK reaches the hand pose (world) from the body pose (world) within tolerance",
    });
    n.register(NativeSpec {
        name: "in_region4",
        params: vec![Ty::Vec(2), Ty::Vec(8)],
        ret: Ty::Bool,
        func: in_region4,
        doc: "whether point p lies in the convex hull of four corners `x0 y0 ... x3 y3` (any order)",
    });
    n.register(NativeSpec {
        name: "project_region4",
        params: vec![Ty::Vec(2), Ty::Vec(8), Ty::Real],
        ret: Ty::Vec(2),
        func: project_region4,
        doc: "the point nearest to p at least `margin` inside the convex hull of four corners",
    });
    n
}

/// A pose3 value as an isometry (the compiler normalises quaternions when it builds poses).
fn isometry(v: &Value) -> Result<Isometry3<f64>, String> {
    let p = v.floats();
    if p.len() != 7 || p.iter().any(|x| !x.is_finite()) {
        return Err(format!("{p:?} is not a finite pose3"));
    }
    let q = Quaternion::new(p[3], p[4], p[5], p[6]);
    if q.norm() < 1e-12 {
        return Err("pose3 with a zero quaternion".into());
    }
    Ok(Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

fn pose3_value(i: &Isometry3<f64>) -> Value {
    let (t, q) = (i.translation.vector, i.rotation);
    Value::Pose3([t.x, t.y, t.z, q.w, q.i, q.j, q.k])
}

fn spot_fk(a: &[Value]) -> Result<Value, String> {
    let body = isometry(&a[0])?;
    let q: [f64; spot_arm::JOINTS] = a[1]
        .floats()
        .try_into()
        .map_err(|_| "spot_fk takes six joint angles".to_string())?;
    if !spot_arm::within_limits(&q) {
        return Err(format!(
            "arm joints {q:?} lie outside the Spot joint limits"
        ));
    }
    Ok(pose3_value(&spot_arm::hand_in_world(&body, &q)))
}

fn spot_reachable(a: &[Value]) -> Result<Value, String> {
    Ok(Value::Bool(spot_arm::reachable(
        &isometry(&a[0])?,
        &isometry(&a[1])?,
    )))
}

/// A planar point argument.
fn point(v: &Value) -> Result<[f64; 2], String> {
    v.floats()
        .try_into()
        .map_err(|_| "a region point is a vec[2]".to_string())
}

fn in_region4(a: &[Value]) -> Result<Value, String> {
    let p = point(&a[0])?;
    Ok(Value::Bool(
        ConvexRegion::from_flat(a[1].floats())
            .map_err(|e| e.to_string())?
            .contains(p),
    ))
}

fn project_region4(a: &[Value]) -> Result<Value, String> {
    let p = point(&a[0])?;
    let q = ConvexRegion::from_flat(a[1].floats())
        .and_then(|r| r.project(p, a[2].num()))
        .map_err(|e| e.to_string())?;
    Ok(Value::Vec(VecVal::from_slice(&q)))
}

fn segment_distance(a: &[Value]) -> Result<Value, String> {
    let (p, s, e) = (a[0].floats(), a[1].floats(), a[2].floats());
    let (dx, dy) = (e[0] - s[0], e[1] - s[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - s[0]) * dx + (p[1] - s[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (cx, cy) = (s[0] + t * dx - p[0], s[1] + t * dy - p[1]);
    Ok(Value::Num((cx * cx + cy * cy).sqrt()))
}

fn box_cloud(a: &[Value]) -> Result<Value, String> {
    let (c, size) = (a[0].floats(), a[1].num());
    if !(size.is_finite() && size >= 0.0) {
        return Err(format!("size {size} is not a non-negative length"));
    }
    let h = size / 2.0;
    let mut pts = Vec::with_capacity(24);
    for i in 0..8 {
        for (axis, bit) in [(0, 1), (1, 2), (2, 4)] {
            pts.push(c[axis] + if i & bit == 0 { -h } else { h });
        }
    }
    Ok(Value::Cloud(pts.into()))
}

/// The relief and seed arguments of the Engrave natives.
fn engrave_args(a: &[Value]) -> Result<(Relief, u64), String> {
    let r = a[0].floats();
    let relief = Relief {
        x: r[0],
        y: r[1],
        h: r[2],
        sigma: r[3],
    };
    let seed = a[1].num();
    // Seeds are drawn in a spec as reals; any integer a double holds exactly is one.
    if !(seed.is_finite() && (0.0..9.007_199_254_740_992e15).contains(&seed)) {
        return Err(format!(
            "seed {seed} is not a non-negative integer below 2^53"
        ));
    }
    Ok((relief, seed.floor() as u64))
}

fn engrave_cloud(a: &[Value]) -> Result<Value, String> {
    let (relief, seed) = engrave_args(a)?;
    let pts = engrave_mesh::cloud(&relief, seed)?;
    Ok(Value::Cloud(
        pts.iter().flat_map(|(p, _)| [p.x, p.y, p.z]).collect(),
    ))
}

fn engrave_normals(a: &[Value]) -> Result<Value, String> {
    let (relief, seed) = engrave_args(a)?;
    let pts = engrave_mesh::cloud(&relief, seed)?;
    Ok(Value::Cloud(
        pts.iter().flat_map(|(_, n)| [n.x, n.y, n.z]).collect(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v2(x: f64, y: f64) -> Value {
        Value::Vec(VecVal::from_slice(&[x, y]))
    }

    #[test]
    fn segment_distance_clamps_to_the_segment() {
        let d = |p| {
            segment_distance(&[p, v2(0.0, 0.0), v2(1.0, 0.0)])
                .unwrap()
                .num()
        };
        assert!((d(v2(0.5, 2.0)) - 2.0).abs() < 1e-12);
        assert!((d(v2(-3.0, 4.0)) - 5.0).abs() < 1e-12);
        assert!((d(v2(2.0, 0.0)) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn box_cloud_has_the_cube_corners() {
        let c = box_cloud(&[
            Value::Vec(VecVal::from_slice(&[1.0, 2.0, 3.0])),
            Value::Num(2.0),
        ])
        .unwrap();
        let f = c.floats();
        assert_eq!(f.len(), 24);
        assert_eq!(&f[..3], &[0.0, 1.0, 2.0]);
        assert_eq!(&f[21..], &[2.0, 3.0, 4.0]);
        assert!(box_cloud(&[Value::Vec(VecVal::from_slice(&[0.0; 3])), Value::Num(-1.0)]).is_err());
    }
}
