//! Point-cloud features as network inputs. A `cloud[n]` feature is `n` points, `3n` floats;
//! Engrave's blocks carry two (positions and their normals, 6 144 floats a block). Fed raw to
//! an MLP, every point index would be a column of its own, though a cloud's points are an
//! unordered sample of a surface, and the input would be thousands of floats wide for a fact
//! (a dent, which face is up) that a few dozen points carry.
//!
//! So in every classifier input an object's observed clouds leave its flat features and come
//! back twice:
//! - in the flat part, each cloud feature's centroid (3 floats): where the object is, and for
//!   normals the mean direction (which face most points look out of);
//! - as one **point set** per group of the type's cloud features with equal point counts
//!   (declaration order): [`POINTS`] points, each with 3 channels per feature of the set,
//!   centred on that feature's centroid, read by a PointNet ([`crate::pointnet`]). Features of
//!   one object with the same point count are taken as attributes of the same points (point
//!   `i` of `norm` is the normal at point `i` of `pcd`), which is how a cloud and its normals
//!   are generated.
//!
//! The points are a fixed, evenly strided subsample (point `⌊j·n/P⌋` for `j < P`; with fewer
//! than [`POINTS`] points they repeat, which a max-pool does not see), so an input is a pure
//! function of the state. Sets with fewer channels than the domain's widest are padded with
//! zeros, so that one point network reads every set of a group. Point sets go at the end of
//! the input, after every flat part ([`crate::labels::Encoder`]), so the flat part is a prefix.
//! Unobserved clouds are stripped like observed ones and give neither centroid nor points.

use ivntr_compiler::ir::Domain;
use ivntr_compiler::types::{FeatureKind, TypeId};

/// Points per point set: an evenly strided subsample of each cloud. Engrave's bump covers
/// about 3% of its top face's points, so 128 points (about 100 on the top face) miss it in
/// about 5% of clouds and 256 in 0.2%; 256 is the default for that reason, at twice the cost.
pub const POINTS: usize = 256;

/// One point set of a type: cloud features with the same point count.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PointSet {
    /// Offsets of its features in the object's flat floats, in declaration order.
    pub features: Vec<usize>,
    /// Points of each feature.
    pub points: usize,
}

/// The cloud features of every type of a domain.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CloudLayout {
    /// Per type, whether each flat float belongs to a cloud feature (observed or not).
    stripped: Vec<Vec<bool>>,
    /// Per type, its observed cloud features' point sets.
    sets: Vec<Vec<PointSet>>,
    /// Channels of every point set: 3 per feature of the widest set.
    channels: usize,
}

impl CloudLayout {
    /// The cloud features of `domain`'s types.
    pub fn new(domain: &Domain) -> Self {
        let mut stripped = Vec::new();
        let mut sets: Vec<Vec<PointSet>> = Vec::new();
        for t in &domain.types {
            let mut mask = vec![false; t.width];
            let mut own: Vec<PointSet> = Vec::new();
            for f in &t.features {
                let FeatureKind::Cloud(n) = f.kind else {
                    continue;
                };
                mask[f.offset..f.offset + 3 * n]
                    .iter_mut()
                    .for_each(|m| *m = true);
                if !f.observed {
                    continue;
                }
                match own.iter_mut().find(|s| s.points == n) {
                    Some(s) => s.features.push(f.offset),
                    None => own.push(PointSet {
                        features: vec![f.offset],
                        points: n,
                    }),
                }
            }
            stripped.push(mask);
            sets.push(own);
        }
        let channels = sets
            .iter()
            .flatten()
            .map(|s| 3 * s.features.len())
            .max()
            .unwrap_or(0);
        CloudLayout {
            stripped,
            sets,
            channels,
        }
    }

    /// Whether the domain has no cloud feature at all (every input is then as without this
    /// module).
    pub fn is_empty(&self) -> bool {
        self.stripped.iter().all(|m| !m.contains(&true))
    }

    /// Whether objects of `ty` have cloud features.
    pub fn has(&self, ty: TypeId) -> bool {
        self.stripped.get(ty).is_some_and(|m| m.contains(&true))
    }

    /// Channels of every point set.
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// Point sets of an object of `ty`.
    pub fn sets(&self, ty: TypeId) -> usize {
        self.sets.get(ty).map_or(0, Vec::len)
    }

    /// Floats of one point set in an input: [`POINTS`] × [`CloudLayout::channels`].
    pub fn set_width(&self) -> usize {
        POINTS * self.channels
    }

    /// Floats [`CloudLayout::flat`] writes for an object of `ty` whose flat features are
    /// `width` floats.
    pub fn flat_width(&self, ty: TypeId, width: usize) -> usize {
        let Some(mask) = self.stripped.get(ty) else {
            return width;
        };
        let kept = mask.iter().filter(|m| !**m).count();
        let centroids: usize = self.sets[ty].iter().map(|s| 3 * s.features.len()).sum();
        kept + centroids
    }

    /// Appends the flat part of an object of `ty`: `seen`, its flat floats as the network
    /// reads them ([`crate::ids::IdLayout::flat`]), without the cloud floats, then the
    /// centroid of each observed cloud feature (from the raw floats `raw`).
    pub fn flat(&self, ty: TypeId, seen: &[f32], raw: &[f64], out: &mut Vec<f32>) {
        let Some(mask) = self.stripped.get(ty) else {
            out.extend_from_slice(seen);
            return;
        };
        out.extend(seen.iter().zip(mask).filter(|(_, m)| !**m).map(|(x, _)| *x));
        for s in &self.sets[ty] {
            for &f in &s.features {
                out.extend(centroid(&raw[f..f + 3 * s.points]).map(|c| c as f32));
            }
        }
    }

    /// Appends an object's flat part as every network input reads it: its flat floats with
    /// ids and unobserved features read 0 ([`crate::ids::IdLayout::flat`]) and, for a type
    /// with clouds, [`CloudLayout::flat`]'s centroids in place of the clouds.
    pub fn object(&self, ids: &crate::ids::IdLayout, ty: TypeId, raw: &[f64], out: &mut Vec<f32>) {
        if self.has(ty) {
            let mut seen = Vec::with_capacity(raw.len());
            ids.flat(ty, raw, &mut seen);
            self.flat(ty, &seen, raw, out);
        } else {
            ids.flat(ty, raw, out);
        }
    }

    /// Appends the point sets of an object of `ty` (raw floats `raw`): per set, [`POINTS`]
    /// points of [`CloudLayout::channels`] floats, each feature centred on its centroid.
    pub fn points(&self, ty: TypeId, raw: &[f64], out: &mut Vec<f32>) {
        for s in self.sets.get(ty).map_or(&[][..], Vec::as_slice) {
            let centres: Vec<[f64; 3]> = s
                .features
                .iter()
                .map(|&f| centroid(&raw[f..f + 3 * s.points]))
                .collect();
            for j in 0..POINTS {
                let i = if s.points >= POINTS {
                    j * s.points / POINTS
                } else {
                    j % s.points.max(1)
                };
                for (&f, c) in s.features.iter().zip(&centres) {
                    let p = &raw[f + 3 * i..f + 3 * i + 3];
                    out.extend((0..3).map(|k| (p[k] - c[k]) as f32));
                }
                out.extend(std::iter::repeat_n(
                    0.0,
                    self.channels - 3 * s.features.len(),
                ));
            }
        }
    }
}

/// The mean of a cloud's points (`3n` floats); the origin for an empty cloud.
fn centroid(cloud: &[f64]) -> [f64; 3] {
    let n = cloud.len() / 3;
    let mut c = [0.0; 3];
    if n == 0 {
        return c;
    }
    for p in cloud.chunks_exact(3) {
        for k in 0..3 {
            c[k] += p[k];
        }
    }
    c.map(|x| x / n as f64)
}

/// Where an input's point sets lie: after a flat prefix of `flat` floats, `sets` sets of
/// `points` × `channels` floats. What a point network needs to read an input row.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CloudShape {
    /// Floats before the first point set.
    pub flat: usize,
    /// Point sets.
    pub sets: usize,
    /// Points per set.
    pub points: usize,
    /// Channels per point.
    pub channels: usize,
}

impl CloudShape {
    /// The input width: the flat prefix and every set.
    pub fn width(&self) -> usize {
        self.flat + self.sets * self.points * self.channels
    }

    /// Whether the input has no point set.
    pub fn is_empty(&self) -> bool {
        self.sets == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn domain() -> Domain {
        let src = "domain c
            type b { x: real, pcd: cloud[4], k: real, norm: cloud[4], unobserved h: cloud[2] }
            goal G(o: b) = o.x > 0
            tasks { train { b: 1 } test { b: 1 } init { for o: b { o.x = 1 } } goal { achieve G(objects(b)[0]) } }";
        ivntr_compiler::compile(src, &Default::default())
            .domain
            .expect("compiles")
    }

    #[test]
    fn clouds_leave_the_flat_part_as_centroids_and_return_as_centred_points() {
        let d = domain();
        let layout = CloudLayout::new(&d);
        assert!(layout.has(0) && !layout.is_empty());
        assert_eq!(layout.sets(0), 1, "pcd and norm share their point count");
        assert_eq!(layout.channels(), 6);
        // x, pcd (4 points), k, norm (4 points), h (2 points): 1 + 12 + 1 + 12 + 6 = 32.
        let mut raw = vec![0.0; 32];
        raw[0] = 7.0;
        for i in 0..4 {
            raw[1 + 3 * i] = i as f64; // pcd x: 0 1 2 3, centroid 1.5
            raw[1 + 3 * i + 2] = 10.0; // pcd z: 10
        }
        raw[13] = 5.0;
        for i in 0..4 {
            raw[14 + 3 * i + 2] = 1.0; // every normal (0, 0, 1)
        }
        let seen: Vec<f32> = raw.iter().map(|&x| x as f32).collect();
        let mut flat = Vec::new();
        layout.flat(0, &seen, &raw, &mut flat);
        assert_eq!(flat, [7.0, 5.0, 1.5, 0.0, 10.0, 0.0, 0.0, 1.0]);
        assert_eq!(layout.flat_width(0, 32), flat.len());
        let mut pts = Vec::new();
        layout.points(0, &raw, &mut pts);
        assert_eq!(pts.len(), layout.set_width());
        // Fewer points than POINTS: they repeat; the first four are the cloud's, centred.
        assert_eq!(&pts[..6], &[-1.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(&pts[6..12], &[-0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(&pts[24..30], &pts[..6], "point 4 is point 0 again");
    }

    #[test]
    fn a_domain_without_clouds_is_unchanged() {
        let src = "domain n
            type a { x: real }
            goal G(o: a) = o.x > 0
            tasks { train { a: 1 } test { a: 1 } init { for o: a { o.x = 1 } } goal { achieve G(objects(a)[0]) } }";
        let d = ivntr_compiler::compile(src, &Default::default())
            .domain
            .expect("compiles");
        let layout = CloudLayout::new(&d);
        assert!(layout.is_empty() && !layout.has(0));
        let mut out = Vec::new();
        layout.flat(0, &[3.0], &[3.0], &mut out);
        assert_eq!(out, [3.0]);
        assert_eq!(layout.sets(0), 0);
    }
}
