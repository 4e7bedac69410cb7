//! Convex regions of the plane: the allowed areas of the Spot maps.
//!
//! A region is given as corner points in any order (the reference's map metadata lists hull
//! points unordered); it is the convex hull of those points. Membership is exact; projection
//! finds the nearest point of the region shrunk by a margin (the robot's footprint radius).
//!
//! Projection onto a convex polygon is a 2-D QP. Rather than calling an interior-point solver
//! (the planner projects parameters with clarabel), we solve it exactly by enumeration: the
//! optimum is the point itself, the foot of the perpendicular on one edge line, or a corner of
//! the shrunk polygon; we take the nearest feasible candidate. Exact, deterministic, and about
//! a hundred floating-point operations.

/// Why a region cannot be built or a point not projected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RegionError {
    /// A corner is NaN or infinite.
    #[error("region corners must be finite")]
    NonFinite,
    /// The corners are collinear or repeated.
    #[error("region corners span no area")]
    NoArea,
    /// The point or the margin is not finite.
    #[error("cannot project {point:?} with margin {margin}")]
    BadProjection {
        /// The point.
        point: [f64; 2],
        /// The margin.
        margin: f64,
    },
    /// The margin leaves nothing of the region.
    #[error("the region shrunk by {margin} is empty")]
    Empty {
        /// The margin.
        margin: f64,
    },
}

/// A convex polygon as half-planes `n · p ≤ c`, with unit outward normals `n`.
#[derive(Clone, Debug)]
pub struct ConvexRegion {
    half_planes: Vec<([f64; 2], f64)>,
}

/// Slack for membership and feasibility tests.
const EPS: f64 = 1e-9;

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

impl ConvexRegion {
    /// The convex hull of `points`; an error when they span no area.
    pub fn hull(points: &[[f64; 2]]) -> Result<Self, RegionError> {
        if points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(RegionError::NonFinite);
        }
        let mut pts = points.to_vec();
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
        pts.dedup();
        // Andrew's monotone chain, counter-clockwise.
        let mut hull: Vec<[f64; 2]> = Vec::with_capacity(pts.len() * 2);
        for pass in 0..2 {
            let start = hull.len();
            let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
                Box::new(pts.iter())
            } else {
                Box::new(pts.iter().rev())
            };
            for p in iter {
                while hull.len() >= start + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], *p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(*p);
            }
            hull.pop();
        }
        if hull.len() < 3 {
            return Err(RegionError::NoArea);
        }
        let half_planes = (0..hull.len())
            .map(|i| {
                let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
                let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
                let len = (dx * dx + dy * dy).sqrt();
                // Counter-clockwise order: the outward normal is the edge turned clockwise.
                let n = [dy / len, -dx / len];
                (n, n[0] * a[0] + n[1] * a[1])
            })
            .collect();
        Ok(Self { half_planes })
    }

    /// The region read from a flat list of corners `x0 y0 x1 y1 ...`.
    pub fn from_flat(corners: &[f64]) -> Result<Self, RegionError> {
        let pts: Vec<[f64; 2]> = corners.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
        Self::hull(&pts)
    }

    /// Signed distance-like margin: how far `p` lies inside every edge (negative outside).
    pub fn depth(&self, p: [f64; 2]) -> f64 {
        self.half_planes
            .iter()
            .map(|(n, c)| c - (n[0] * p[0] + n[1] * p[1]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether `p` lies in the region (boundary included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.depth(p) >= -EPS
    }

    /// The point nearest to `p` that lies at least `margin` inside every edge; an error when
    /// the shrunk region is empty.
    pub fn project(&self, p: [f64; 2], margin: f64) -> Result<[f64; 2], RegionError> {
        if !(p[0].is_finite() && p[1].is_finite() && margin.is_finite()) {
            return Err(RegionError::BadProjection { point: p, margin });
        }
        if self.depth(p) >= margin - EPS {
            return Ok(p);
        }
        let shrunk: Vec<([f64; 2], f64)> = self
            .half_planes
            .iter()
            .map(|(n, c)| (*n, c - margin))
            .collect();
        let feasible = |q: [f64; 2]| {
            shrunk
                .iter()
                .all(|(n, c)| n[0] * q[0] + n[1] * q[1] <= c + 1e-7)
        };
        let mut best: Option<([f64; 2], f64)> = None;
        let mut consider = |q: [f64; 2]| {
            if feasible(q) {
                let d = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
                if best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((q, d));
                }
            }
        };
        for (i, (n, c)) in shrunk.iter().enumerate() {
            let excess = n[0] * p[0] + n[1] * p[1] - c;
            consider([p[0] - excess * n[0], p[1] - excess * n[1]]);
            for (m, d) in &shrunk[i + 1..] {
                let det = n[0] * m[1] - n[1] * m[0];
                if det.abs() > 1e-12 {
                    consider([(c * m[1] - n[1] * d) / det, (n[0] * d - c * m[0]) / det]);
                }
            }
        }
        best.map(|(q, _)| q).ok_or(RegionError::Empty { margin })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> ConvexRegion {
        // Corners deliberately out of order, as in the map files.
        ConvexRegion::hull(&[[0.0, 0.0], [8.0, 8.0], [8.0, 0.0], [0.0, 8.0]]).unwrap()
    }

    #[test]
    fn membership_of_the_square() {
        let s = square();
        assert!(s.contains([4.0, 4.0]));
        assert!(s.contains([0.0, 8.0]));
        assert!(!s.contains([-0.01, 4.0]));
        assert!(!s.contains([4.0, 8.5]));
    }

    #[test]
    fn projection_is_the_nearest_point_inside_the_margin() {
        let s = square();
        assert_eq!(s.project([4.0, 4.0], 0.5).unwrap(), [4.0, 4.0]);
        let q = s.project([-1.0, 3.0], 0.5).unwrap();
        assert!(
            (q[0] - 0.5).abs() < 1e-9 && (q[1] - 3.0).abs() < 1e-9,
            "{q:?}"
        );
        let q = s.project([9.0, 10.0], 0.5).unwrap();
        assert!(
            (q[0] - 7.5).abs() < 1e-9 && (q[1] - 7.5).abs() < 1e-9,
            "{q:?}"
        );
        assert_eq!(
            s.project([1.0, 1.0], 5.0),
            Err(RegionError::Empty { margin: 5.0 })
        );
    }

    #[test]
    fn projection_onto_a_skewed_hull() {
        // The first allowed hull of the Climb map.
        let h = ConvexRegion::hull(&[[-0.28, -3.8], [0.81, 4.8], [3.1, -3.6], [3.7, 4.4]]).unwrap();
        for p in [[-3.0, 0.0], [5.0, 1.0], [1.0, -6.0], [2.0, 7.0], [1.5, 0.5]] {
            let q = h.project(p, 0.3).unwrap();
            assert!(h.depth(q) >= 0.3 - 1e-6, "{p:?} -> {q:?}");
            // No point of the shrunk region on a fine grid is nearer than the projection.
            let dq = (q[0] - p[0]).hypot(q[1] - p[1]);
            for i in 0..60 {
                for j in 0..100 {
                    let g = [-0.5 + 0.075 * i as f64, -4.0 + 0.1 * j as f64];
                    if h.depth(g) >= 0.3 {
                        assert!((g[0] - p[0]).hypot(g[1] - p[1]) >= dq - 1e-9);
                    }
                }
            }
        }
    }

    #[test]
    fn degenerate_corners_are_an_error() {
        assert_eq!(
            ConvexRegion::hull(&[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [1.0, 1.0]]).unwrap_err(),
            RegionError::NoArea
        );
        assert_eq!(
            ConvexRegion::hull(&[[f64::NAN, 0.0], [1.0, 0.0], [0.0, 1.0]]).unwrap_err(),
            RegionError::NonFinite
        );
    }
}
