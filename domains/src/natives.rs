//! Native builtins: geometry that is clearer, faster or more robust in Rust than in the
//! expression language. Each is registered with its signature; the compiler type-checks calls.

use ivntr_compiler::natives::{NativeSpec, Natives};
use ivntr_compiler::types::Ty;
use ivntr_compiler::value::Value;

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
    n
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

#[cfg(test)]
mod tests {
    use super::*;
    use ivntr_compiler::value::VecVal;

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
