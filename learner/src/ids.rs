//! `id` features as network inputs. An id names an object (`t.object_id = index(t)`, a robot's
//! `calibration_obj_id`): its value means nothing but which object it names, and its range
//! grows with the object count, so test tasks with more objects carry ids no training state
//! had. A network fed the raw value either learns a shortcut on it ("object 0 is the
//! calibration target") or, past the trained range, reads a new object's id as the largest one
//! it saw (the input clamp, [`crate::pairs::Normaliser::apply`]) and confuses the two.
//!
//! So in every network input an id feature's own float reads 0 (the layout keeps its column;
//! a constant column carries nothing), and every pair of id features of two different
//! argument objects gets one float: 1 where the two ids are equal, 0 otherwise. Equality is
//! what a spec does with ids (`abs(r.calibration_obj_id - t.object_id) < ID_TOL`), and it holds
//! the same way for object 7 as for object 0. Measure-Mul, dev seed 3: with raw ids, an
//! invented predicate over (robot, target) compared the two ids and read test target 3 as
//! target 2, so Measure was never applicable to it (test 72 %).

use ivntr_compiler::ir::Domain;
use ivntr_compiler::types::{FeatureKind, TypeId};

/// Ids closer than this are equal (ids are integers).
const SAME: f64 = 0.5;

/// The `id` features of every type of a domain, and the floats no network reads.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct IdLayout {
    /// Per type, the offsets of its observed id features in its flat features, in declaration
    /// order.
    per_type: Vec<Vec<usize>>,
    /// Per type, the floats of its `unobserved` features
    /// ([`ivntr_compiler::ir::Feature::observed`]), which read 0 like ids and are compared
    /// with nothing.
    unobserved: Vec<Vec<usize>>,
}

impl IdLayout {
    /// The id features of every type of `domain`.
    pub fn new(domain: &Domain) -> Self {
        IdLayout {
            per_type: domain
                .types
                .iter()
                .map(|t| {
                    t.features
                        .iter()
                        .filter(|f| f.kind == FeatureKind::Id && f.observed)
                        .map(|f| f.offset)
                        .collect()
                })
                .collect(),
            unobserved: domain
                .types
                .iter()
                .map(|t| {
                    t.observed_floats()
                        .iter()
                        .enumerate()
                        .filter(|(_, seen)| !**seen)
                        .map(|(i, _)| i)
                        .collect()
                })
                .collect(),
        }
    }

    fn of(&self, ty: TypeId) -> &[usize] {
        self.per_type.get(ty).map_or(&[], Vec::as_slice)
    }

    /// Appends an object's flat features `f` (of type `ty`) with its ids and its unobserved
    /// features read as 0.
    pub fn flat(&self, ty: TypeId, f: &[f64], out: &mut Vec<f32>) {
        let start = out.len();
        out.extend(f.iter().map(|&x| x as f32));
        for &o in self.of(ty) {
            out[start + o] = 0.0;
        }
        for &o in self.unobserved.get(ty).map_or(&[][..], Vec::as_slice) {
            out[start + o] = 0.0;
        }
    }

    /// Floats [`IdLayout::pair`] appends for objects of `a` and `b`.
    pub fn pair_width(&self, a: TypeId, b: TypeId) -> usize {
        self.of(a).len() * self.of(b).len()
    }

    /// Appends, for every id feature of the first object (type `a`, features `fa`) against
    /// every one of the second's, 1 where they are equal and 0 otherwise.
    pub fn pair(&self, a: TypeId, fa: &[f64], b: TypeId, fb: &[f64], out: &mut Vec<f32>) {
        for &i in self.of(a) {
            for &j in self.of(b) {
                out.push(if (fa[i] - fb[j]).abs() < SAME {
                    1.0
                } else {
                    0.0
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_read_zero_and_pairs_say_whether_they_are_equal() {
        // Type 0: [x, id]; type 1: [id, own, y].
        // Type 1's `y` is unobserved.
        let layout = IdLayout {
            per_type: vec![vec![1], vec![0, 1]],
            unobserved: vec![vec![], vec![2]],
        };
        let mut out = Vec::new();
        layout.flat(0, &[0.5, 3.0], &mut out);
        assert_eq!(out, [0.5, 0.0]);
        out.clear();
        layout.flat(1, &[3.0, 7.0, 9.0], &mut out);
        assert_eq!(out, [0.0, 0.0, 0.0]);
        out.clear();
        layout.pair(0, &[0.5, 3.0], 1, &[3.0, 7.0, 9.0], &mut out);
        assert_eq!(out, [1.0, 0.0]);
        assert_eq!(layout.pair_width(0, 1), 2);
        assert_eq!(layout.pair_width(0, 2), 0, "an unknown type has no ids");
    }

    #[test]
    fn unobserved_features_read_zero_and_unobserved_ids_pair_with_nothing() {
        let src = "domain u
            type a { x: real, unobserved h: real, k: id, unobserved j: id, unobserved: real }
            goal G(o: a) = o.x > o.h && o.k == o.j && o.unobserved > 0
            tasks { train { a: 1 } test { a: 1 } init { for o: a { o.x = 1 } } goal { achieve G(objects(a)[0]) } }";
        let out = ivntr_compiler::compile(src, &Default::default());
        let d = out.domain.expect("compiles");
        let ty = &d.types[0];
        let seen: Vec<bool> = ty.features.iter().map(|f| f.observed).collect();
        assert_eq!(seen, [true, false, true, false, true]);
        assert_eq!(ty.observed_floats(), [true, false, true, false, true]);
        let layout = IdLayout::new(&d);
        let mut out = Vec::new();
        layout.flat(0, &[1.0, 2.0, 3.0, 4.0, 5.0], &mut out);
        assert_eq!(
            out,
            [1.0, 0.0, 0.0, 0.0, 5.0],
            "ids and unobserved features read 0"
        );
        assert_eq!(layout.pair_width(0, 0), 1, "only the observed id pairs");
    }
}
