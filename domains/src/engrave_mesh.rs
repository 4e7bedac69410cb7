//! Engrave's block surface: a cube whose top face carries one Gaussian relief, and the point
//! cloud with normals sampled from it (facts: ivntr-reference §3.6).
//!
//! The reference builds the mesh in PyTorch3D and samples it with `sample_points_from_meshes`:
//! a cube of side 0.1 whose top face is a 20×20 grid displaced by one Gaussian bump of height
//! `h` (+0.04 a relief, −0.04 a dent) at face coordinates `(x, y)` with width `σ`, 80% of the
//! points drawn from the top face and 20% from the other five, each area-weighted over the
//! triangles, every point with its triangle's outward normal. Ours draws the same way from a
//! seeded ChaCha stream, so a block's cloud is a pure function of its relief and its seed: a
//! controller regenerates it rather than storing how it was drawn.
//!
//! Two choices the facts leave open, made here: the grid is 20×20 quads (21×21 vertices, two
//! triangles each), and the cloud is centred on the cube's centre, not on the points' mean, so
//! that a relief does not shift the cloud and a flipped block's points stay over its pose.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The cube's edge (`blocks_engrave_block_size`).
pub const SIZE: f64 = 0.1;
/// Points per cloud (`blocks_engrave_num_points`).
pub const POINTS: usize = 1024;
/// Quads along each side of the top face's grid.
pub const GRID: usize = 20;
/// Points drawn from the top face: 80% of [`POINTS`], rounded down (819).
pub const TOP_POINTS: usize = POINTS * 4 / 5;

/// One relief on the top face, in face coordinates (`0..SIZE` along x and y).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relief {
    /// Centre along the face's x.
    pub x: f64,
    /// Centre along the face's y.
    pub y: f64,
    /// Height: positive a bump, negative a dent.
    pub h: f64,
    /// Width (standard deviation) of the Gaussian.
    pub sigma: f64,
}

impl Relief {
    /// Whether every number is finite and the width positive.
    pub fn check(&self) -> Result<(), String> {
        if ![self.x, self.y, self.h, self.sigma]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(format!("relief {self:?} is not finite"));
        }
        if self.sigma <= 0.0 {
            return Err(format!("relief width {} is not positive", self.sigma));
        }
        Ok(())
    }

    /// The top face's height above the flat face at face coordinates `(u, v)`.
    pub fn height(&self, u: f64, v: f64) -> f64 {
        let d2 = (u - self.x).powi(2) + (v - self.y).powi(2);
        self.h * (-d2 / (2.0 * self.sigma * self.sigma)).exp()
    }
}

/// A triangle of the mesh, centred on the cube's centre.
type Triangle = [Vector3<f64>; 3];

/// A sampled point and its unit normal.
pub type Point = (Vector3<f64>, Vector3<f64>);

/// The top face's triangles: the relief displaces the grid's vertices along +z.
fn top_triangles(relief: &Relief) -> Vec<Triangle> {
    let h = SIZE / 2.0;
    let step = SIZE / GRID as f64;
    let vertex = |i: usize, j: usize| {
        let (u, v) = (i as f64 * step, j as f64 * step);
        Vector3::new(u - h, v - h, h + relief.height(u, v))
    };
    let mut out = Vec::with_capacity(2 * GRID * GRID);
    for i in 0..GRID {
        for j in 0..GRID {
            let (a, b, c, d) = (
                vertex(i, j),
                vertex(i + 1, j),
                vertex(i + 1, j + 1),
                vertex(i, j + 1),
            );
            // Counter-clockwise seen from above, so the normal points up (outward).
            out.push([a, b, c]);
            out.push([a, c, d]);
        }
    }
    out
}

/// The five flat faces other than the top, two triangles each, wound outward.
fn other_triangles() -> Vec<Triangle> {
    let h = SIZE / 2.0;
    let corner = |x: f64, y: f64, z: f64| Vector3::new(x * h, y * h, z * h);
    // Each face as four corners counter-clockwise seen from outside.
    let faces = [
        [
            corner(-1., -1., -1.),
            corner(-1., 1., -1.),
            corner(1., 1., -1.),
            corner(1., -1., -1.),
        ], // bottom
        [
            corner(1., -1., -1.),
            corner(1., 1., -1.),
            corner(1., 1., 1.),
            corner(1., -1., 1.),
        ], // +x
        [
            corner(-1., -1., -1.),
            corner(-1., -1., 1.),
            corner(-1., 1., 1.),
            corner(-1., 1., -1.),
        ], // -x
        [
            corner(-1., 1., -1.),
            corner(-1., 1., 1.),
            corner(1., 1., 1.),
            corner(1., 1., -1.),
        ], // +y
        [
            corner(-1., -1., -1.),
            corner(1., -1., -1.),
            corner(1., -1., 1.),
            corner(-1., -1., 1.),
        ], // -y
    ];
    faces
        .iter()
        .flat_map(|[a, b, c, d]| [[*a, *b, *c], [*a, *c, *d]])
        .collect()
}

fn area_normal(t: &Triangle) -> Vector3<f64> {
    (t[1] - t[0]).cross(&(t[2] - t[0]))
}

/// `n` points drawn area-weighted from `tris`, each with its triangle's unit normal.
fn sample(
    tris: &[Triangle],
    n: usize,
    rng: &mut ChaCha8Rng,
    out: &mut Vec<(Vector3<f64>, Vector3<f64>)>,
) {
    let mut cumulative = Vec::with_capacity(tris.len());
    let mut total = 0.0;
    for t in tris {
        total += area_normal(t).norm();
        cumulative.push(total);
    }
    for _ in 0..n {
        let r = rng.random::<f64>() * total;
        let k = cumulative.partition_point(|&c| c <= r).min(tris.len() - 1);
        let t = &tris[k];
        // Uniform in the triangle: the square-root warp of two uniforms.
        let (s, w) = (rng.random::<f64>().sqrt(), rng.random::<f64>());
        let p = t[0] * (1.0 - s) + t[1] * (s * (1.0 - w)) + t[2] * (s * w);
        out.push((p, area_normal(t).normalize()));
    }
}

/// The block's points and normals, face up and centred on the cube's centre: [`TOP_POINTS`]
/// from the top face, the rest from the other five, in that order. Deterministic per `seed`.
pub fn cloud(relief: &Relief, seed: u64) -> Result<Vec<Point>, String> {
    relief.check()?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(POINTS);
    sample(&top_triangles(relief), TOP_POINTS, &mut rng, &mut out);
    sample(&other_triangles(), POINTS - TOP_POINTS, &mut rng, &mut out);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn relief(h: f64) -> Relief {
        Relief {
            x: 0.03,
            y: 0.06,
            h,
            sigma: 0.005,
        }
    }

    #[test]
    fn a_cloud_has_its_points_on_the_faces_in_proportion() {
        let pts = cloud(&relief(0.04), 7).unwrap();
        assert_eq!(pts.len(), POINTS);
        let h = SIZE / 2.0;
        let top = pts[..TOP_POINTS]
            .iter()
            .filter(|(p, _)| p.z >= h - 1e-12)
            .count();
        assert_eq!(top, TOP_POINTS, "the top face's points lie at or above it");
        for (p, n) in &pts[TOP_POINTS..] {
            let on_face = [p.x.abs(), p.y.abs(), p.z.abs()]
                .iter()
                .any(|c| (c - h).abs() < 1e-9);
            assert!(on_face && p.z <= h + 1e-12, "{p:?} off the flat faces");
            assert!((n.norm() - 1.0).abs() < 1e-9);
            assert!(n.dot(p) > 0.0, "normals point outward");
        }
        // The other five faces share their 205 points about equally (41 expected each).
        let bottom = pts[TOP_POINTS..].iter().filter(|(_, n)| n.z < -0.5).count();
        assert!((20..=65).contains(&bottom), "{bottom}");
    }

    #[test]
    fn the_relief_rises_to_its_height_at_its_centre() {
        for h in [0.04, -0.04] {
            let pts = cloud(&relief(h), 3).unwrap();
            let top = &pts[..TOP_POINTS];
            let extreme = top
                .iter()
                .map(|(p, _)| p.z - SIZE / 2.0)
                .fold(0.0f64, |m, z| if z.abs() > m.abs() { z } else { m });
            assert!(
                extreme * h > 0.0 && extreme.abs() <= 0.04 + 1e-12,
                "{extreme}"
            );
            assert!(
                extreme.abs() > 0.02,
                "some point lies high on the relief: {extreme}"
            );
            // The point farthest out lies near the relief's centre (face coordinates).
            let off = |p: &Vector3<f64>| (p.z - SIZE / 2.0).abs();
            let (p, _) = top
                .iter()
                .max_by(|a, b| off(&a.0).total_cmp(&off(&b.0)))
                .unwrap();
            let (u, v) = (p.x + SIZE / 2.0, p.y + SIZE / 2.0);
            assert!(
                (u - 0.03).abs() < 0.01 && (v - 0.06).abs() < 0.01,
                "{u} {v}"
            );
            // Away from it, the face is flat.
            let far = top
                .iter()
                .filter(|(p, _)| (p.x + SIZE / 2.0 - 0.03).abs() > 0.03);
            assert!(
                far.into_iter()
                    .all(|(p, n)| (p.z - SIZE / 2.0).abs() < 1e-6 && n.z > 0.999)
            );
        }
    }

    #[test]
    fn the_same_seed_draws_the_same_cloud() {
        assert_eq!(
            cloud(&relief(0.04), 11).unwrap(),
            cloud(&relief(0.04), 11).unwrap()
        );
        assert_ne!(
            cloud(&relief(0.04), 11).unwrap(),
            cloud(&relief(0.04), 12).unwrap()
        );
        assert!(
            cloud(
                &Relief {
                    sigma: 0.0,
                    ..relief(0.04)
                },
                1
            )
            .is_err()
        );
        assert!(
            cloud(
                &Relief {
                    x: f64::NAN,
                    ..relief(0.04)
                },
                1
            )
            .is_err()
        );
    }
}
