//! Pose features as network inputs. A `pose3` feature is stored as a position and a unit
//! quaternion (x y z qw qx qy qz); raw quaternion components, and their differences between two
//! objects, mean little to a network (q and −q are the same rotation, and a difference of
//! quaternions is no rotation at all). So every network input that holds pose features also
//! gets, after the raw features:
//!
//! - per pose feature of an object, its rotation's first two columns (the continuous 6-D
//!   representation of a rotation: x- and y-axes in the world frame);
//! - per pair of pose features of two different objects (a robot's `body` or `hand` against a
//!   target's `pose`, a stair's against a target's: every pair, so that "the hand sees the
//!   target" and "the body is near the stair" are both learnable without naming them):
//!   the second's position in the first's frame (3), its distance (1), the first's position in
//!   the second's frame (3) and the relative rotation `R₁ᵀ R₂`, first two columns (6).
//!
//! `pose2` features (x, y, θ) get the same treatment in the plane: (cos θ, sin θ) alone, and
//! per pair the second's position in the first's frame (2), the distance (1), the first's in
//! the second's (2) and the relative heading (cos, sin) (2).

use ivntr_compiler::ir::Domain;
use ivntr_compiler::types::{FeatureKind, TypeId};

/// Floats appended per pose feature of an object.
pub const POSE3_UNARY: usize = 6;
/// Floats appended per pair of pose3 features.
pub const POSE3_PAIR: usize = 13;
/// Floats appended per pose2 feature of an object.
pub const POSE2_UNARY: usize = 2;
/// Floats appended per pair of pose2 features.
pub const POSE2_PAIR: usize = 7;

/// A pose feature's kind and where it starts in its object's floats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PoseFeature {
    /// Offset in the object's flat features.
    pub offset: usize,
    /// Whether it is a pose3 (else a pose2).
    pub three_d: bool,
}

/// The pose features of every type of a domain.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PoseLayout {
    per_type: Vec<Vec<PoseFeature>>,
}

/// A rotation matrix, row-major.
type Mat = [[f64; 3]; 3];

fn rotation(q: &[f64]) -> Mat {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let (w, x, y, z) = if n > 1e-12 {
        (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    } else {
        (1.0, 0.0, 0.0, 0.0)
    };
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// `Rᵀ v`.
fn transpose_times(r: &Mat, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| r[k][i] * v[k]).sum())
}

/// `Aᵀ B`.
fn relative(a: &Mat, b: &Mat) -> Mat {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[k][i] * b[k][j]).sum()))
}

/// The first two columns of a rotation, column by column.
fn six(r: &Mat, out: &mut Vec<f32>) {
    for j in 0..2 {
        for row in r {
            out.push(row[j] as f32);
        }
    }
}

impl PoseLayout {
    /// The pose features of every type of `domain`, in declaration order.
    pub fn new(domain: &Domain) -> Self {
        PoseLayout {
            per_type: domain
                .types
                .iter()
                .map(|t| {
                    t.features
                        .iter()
                        .filter(|f| f.observed)
                        .filter_map(|f| match f.kind {
                            FeatureKind::Pose3 => Some(PoseFeature {
                                offset: f.offset,
                                three_d: true,
                            }),
                            FeatureKind::Pose2 => Some(PoseFeature {
                                offset: f.offset,
                                three_d: false,
                            }),
                            _ => None,
                        })
                        .collect()
                })
                .collect(),
        }
    }

    fn of(&self, ty: TypeId) -> &[PoseFeature] {
        self.per_type.get(ty).map_or(&[], Vec::as_slice)
    }

    /// Floats [`PoseLayout::unary`] appends for an object of `ty`.
    pub fn unary_width(&self, ty: TypeId) -> usize {
        self.of(ty)
            .iter()
            .map(|p| if p.three_d { POSE3_UNARY } else { POSE2_UNARY })
            .sum()
    }

    /// Floats [`PoseLayout::pair`] appends for objects of `a` and `b`.
    pub fn pair_width(&self, a: TypeId, b: TypeId) -> usize {
        let mut n = 0;
        for p in self.of(a) {
            for q in self.of(b) {
                if p.three_d == q.three_d {
                    n += if p.three_d { POSE3_PAIR } else { POSE2_PAIR };
                }
            }
        }
        n
    }

    /// Appends the orientation encodings of an object of `ty` with flat features `f`.
    pub fn unary(&self, ty: TypeId, f: &[f64], out: &mut Vec<f32>) {
        for p in self.of(ty) {
            let o = p.offset;
            if p.three_d {
                six(&rotation(&f[o + 3..o + 7]), out);
            } else {
                out.push(f[o + 2].cos() as f32);
                out.push(f[o + 2].sin() as f32);
            }
        }
    }

    /// Appends the relative poses of every pose feature of the first object (type `a`,
    /// features `fa`) against every one of the second's of the same kind.
    pub fn pair(&self, a: TypeId, fa: &[f64], b: TypeId, fb: &[f64], out: &mut Vec<f32>) {
        for p in self.of(a) {
            for q in self.of(b) {
                if p.three_d != q.three_d {
                    continue;
                }
                let (i, j) = (p.offset, q.offset);
                if p.three_d {
                    let (pa, pb) = ([fa[i], fa[i + 1], fa[i + 2]], [fb[j], fb[j + 1], fb[j + 2]]);
                    let (ra, rb) = (rotation(&fa[i + 3..i + 7]), rotation(&fb[j + 3..j + 7]));
                    let ab = transpose_times(&ra, std::array::from_fn(|k| pb[k] - pa[k]));
                    let ba = transpose_times(&rb, std::array::from_fn(|k| pa[k] - pb[k]));
                    out.extend(ab.iter().map(|&x| x as f32));
                    out.push(ab.iter().map(|x| x * x).sum::<f64>().sqrt() as f32);
                    out.extend(ba.iter().map(|&x| x as f32));
                    six(&relative(&ra, &rb), out);
                } else {
                    let (ta, tb) = (fa[i + 2], fb[j + 2]);
                    let (dx, dy) = (fb[j] - fa[i], fb[j + 1] - fa[i + 1]);
                    let (ca, sa, cb, sb) = (ta.cos(), ta.sin(), tb.cos(), tb.sin());
                    out.push((ca * dx + sa * dy) as f32);
                    out.push((-sa * dx + ca * dy) as f32);
                    out.push((dx * dx + dy * dy).sqrt() as f32);
                    out.push((-(cb * dx + sb * dy)) as f32);
                    out.push((sb * dx - cb * dy) as f32);
                    out.push((tb - ta).cos() as f32);
                    out.push((tb - ta).sin() as f32);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_ahead_in_the_frame_of_a_turned_pose() {
        // Pose A at the origin turned +90° about z; B one metre along world y: B is straight
        // ahead of A (its x-axis), at distance 1; A is behind B's frame... as B is unrotated,
        // A sits at (0, -1, 0) in it.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let a = [0.0, 0.0, 0.0, s, 0.0, 0.0, s];
        let b = [0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let layout = PoseLayout {
            per_type: vec![vec![PoseFeature {
                offset: 0,
                three_d: true,
            }]],
        };
        let mut out = Vec::new();
        layout.pair(0, &a, 0, &b, &mut out);
        assert_eq!(out.len(), POSE3_PAIR);
        let close = |x: f32, y: f64| (x as f64 - y).abs() < 1e-6;
        assert!(
            close(out[0], 1.0) && close(out[1], 0.0) && close(out[2], 0.0),
            "{out:?}"
        );
        assert!(close(out[3], 1.0));
        assert!(close(out[4], 0.0) && close(out[5], -1.0));
        // R_Aᵀ R_B: B's x-axis is A's −y, B's y-axis is A's +x.
        assert!(
            close(out[7], 0.0) && close(out[8], -1.0) && close(out[10], 1.0),
            "{out:?}"
        );
        // −q is the same rotation: the same encoding.
        let neg = [0.0, 0.0, 0.0, -s, 0.0, 0.0, -s];
        let mut again = Vec::new();
        layout.pair(0, &neg, 0, &b, &mut again);
        assert!(out.iter().zip(&again).all(|(x, y)| (x - y).abs() < 1e-6));
    }
}
