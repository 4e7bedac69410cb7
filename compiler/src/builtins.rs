//! Builtin functions of the expression language: their names, type rules and pure semantics.
//!
//! Random draws (`uniform`, `normal`, `choice`, `randint`, `shuffle`) and `index` need the
//! evaluator's RNG or state and are evaluated in [`crate::eval`]; everything here is pure.

use crate::types::Ty;
use crate::value::{Value, VecVal};
use nalgebra::{
    Isometry2, Isometry3, Quaternion, Translation3, UnitComplex, UnitQuaternion, Vector2, Vector3,
};
use std::sync::Arc;

macro_rules! builtins {
    ($($variant:ident = $name:literal),* $(,)?) => {
        /// A builtin function.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum Builtin { $(#[doc = concat!("`", $name, "`")] $variant),* }

        impl Builtin {
            /// Every builtin, in documentation order.
            pub const ALL: &'static [Builtin] = &[$(Builtin::$variant),*];
            /// The name it is called by.
            pub fn name(self) -> &'static str {
                match self { $(Builtin::$variant => $name),* }
            }
            /// Looks a builtin up by name.
            pub fn by_name(name: &str) -> Option<Builtin> {
                match name { $($name => Some(Builtin::$variant),)* _ => None }
            }
        }
    };
}

builtins! {
    Abs = "abs", Min = "min", Max = "max", Clamp = "clamp", Sqrt = "sqrt", Sin = "sin",
    Cos = "cos", Tan = "tan", Asin = "asin", Acos = "acos", Atan = "atan", Atan2 = "atan2",
    Exp = "exp", Ln = "ln", Pow = "pow", Floor = "floor", Ceil = "ceil", Round = "round",
    Sign = "sign", WrapAngle = "wrap_angle",
    Vec2 = "vec2", Vec3 = "vec3", Dot = "dot", Cross = "cross", Norm = "norm", Dist = "dist",
    Normalize = "normalize", InTriangle = "in_triangle", AngleBetween = "angle_between",
    MakePose2 = "pose2", MakePose3 = "pose3", Compose = "compose", Inverse = "inverse",
    Transform = "transform", Position = "position", Yaw = "yaw", QuatFromRpy = "quat_from_rpy",
    XAxis = "x_axis", ZAxis = "z_axis", Planar = "planar", Lift = "lift", LookAt = "look_at",
    Centroid = "centroid", TranslateCloud = "translate_cloud", TransformCloud = "transform_cloud",
    Index = "index", Len = "len", Range = "range", Take = "take", Drop = "drop",
    Concat = "concat", Chunk = "chunk", Shuffle = "shuffle",
    Uniform = "uniform", Normal = "normal", Choice = "choice", Randint = "randint",
}

/// Names that are special forms taking a type name: `objects(T)`, `num(T)`.
pub const TYPE_FORMS: &[&str] = &["objects", "num"];

impl Builtin {
    /// Whether calling it draws from the random number generator.
    pub fn is_random(self) -> bool {
        matches!(
            self,
            Builtin::Uniform
                | Builtin::Normal
                | Builtin::Choice
                | Builtin::Randint
                | Builtin::Shuffle
        )
    }

    /// The result type for these argument types, or what is wrong with them.
    pub fn check(self, args: &[Ty]) -> Result<Ty, String> {
        use Builtin::*;
        let real = |n: usize| -> Result<Ty, String> {
            if args.len() != n {
                return Err(arity(self, n, args.len()));
            }
            match args.iter().position(|a| !a.is_real()) {
                Some(i) => Err(format!(
                    "argument {} of `{}` must be a real",
                    i + 1,
                    self.name()
                )),
                None => Ok(Ty::Real),
            }
        };
        match self {
            Abs | Sqrt | Sin | Cos | Tan | Asin | Acos | Atan | Exp | Ln | Floor | Ceil | Round
            | Sign | WrapAngle => real(1),
            Min | Max | Atan2 | Pow | Uniform | Normal | Randint => real(2),
            Clamp => real(3),
            Vec2 => real(2).map(|_| Ty::Vec(2)),
            Vec3 => real(3).map(|_| Ty::Vec(3)),
            QuatFromRpy => real(3).map(|_| Ty::Vec(4)),
            MakePose2 => real(3).map(|_| Ty::Pose2),
            MakePose3 => real(7).map(|_| Ty::Pose3),
            Dot | Dist | AngleBetween => {
                expect_n(self, args, 2)?;
                let n = same_vecs(self, args)?;
                if self == AngleBetween && n == Some(1) {
                    return Err("`angle_between` needs vectors of at least 2 components".into());
                }
                Ok(Ty::Real)
            }
            Cross => {
                expect_n(self, args, 2)?;
                for a in args {
                    if !a.fits(&Ty::Vec(3)) {
                        return Err("`cross` takes two vec[3]".into());
                    }
                }
                Ok(Ty::Vec(3))
            }
            Norm | Normalize => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Vec(n) => Ok(if self == Norm { Ty::Real } else { Ty::Vec(*n) }),
                    Ty::Error => Ok(if self == Norm { Ty::Real } else { Ty::Error }),
                    _ => Err(format!("`{}` takes a vector", self.name())),
                }
            }
            InTriangle => {
                expect_n(self, args, 4)?;
                if args.iter().all(|a| a.fits(&Ty::Vec(2))) {
                    Ok(Ty::Bool)
                } else {
                    Err("`in_triangle(p, a, b, c)` takes four vec[2]".into())
                }
            }
            Compose => {
                expect_n(self, args, 2)?;
                match (&args[0], &args[1]) {
                    (Ty::Pose2, Ty::Pose2) => Ok(Ty::Pose2),
                    (Ty::Pose3, Ty::Pose3) => Ok(Ty::Pose3),
                    (Ty::Error, t) | (t, Ty::Error) => Ok(t.clone()),
                    _ => Err("`compose` takes two poses of the same kind".into()),
                }
            }
            Inverse => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    t @ (Ty::Pose2 | Ty::Pose3 | Ty::Error) => Ok(t.clone()),
                    _ => Err("`inverse` takes a pose".into()),
                }
            }
            Transform => {
                expect_n(self, args, 2)?;
                match (&args[0], &args[1]) {
                    (Ty::Pose2, v) if v.fits(&Ty::Vec(2)) => Ok(Ty::Vec(2)),
                    (Ty::Pose3, v) if v.fits(&Ty::Vec(3)) => Ok(Ty::Vec(3)),
                    (Ty::Error, _) => Ok(Ty::Error),
                    _ => Err("`transform(pose, point)` takes a pose2 and a vec[2], or a pose3 and a vec[3]".into()),
                }
            }
            Position => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Pose2 => Ok(Ty::Vec(2)),
                    Ty::Pose3 => Ok(Ty::Vec(3)),
                    Ty::Error => Ok(Ty::Error),
                    _ => Err("`position` takes a pose".into()),
                }
            }
            Yaw => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Pose2 | Ty::Pose3 | Ty::Error => Ok(Ty::Real),
                    _ => Err("`yaw` takes a pose".into()),
                }
            }
            XAxis | ZAxis => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Pose3 | Ty::Error => Ok(Ty::Vec(3)),
                    _ => Err(format!("`{}` takes a pose3", self.name())),
                }
            }
            Planar => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Pose3 | Ty::Error => Ok(Ty::Pose2),
                    _ => Err("`planar` takes a pose3".into()),
                }
            }
            Lift => {
                expect_n(self, args, 2)?;
                match (&args[0], &args[1]) {
                    (Ty::Pose2 | Ty::Error, z) if z.is_real() => Ok(Ty::Pose3),
                    _ => Err("`lift(pose, z)` takes a pose2 and a real".into()),
                }
            }
            LookAt => {
                expect_n(self, args, 3)?;
                if args.iter().all(|a| a.fits(&Ty::Vec(3))) {
                    Ok(Ty::Pose3)
                } else {
                    Err("`look_at(eye, target, up)` takes three vec[3]".into())
                }
            }
            Centroid => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Cloud(_) | Ty::Error => Ok(Ty::Vec(3)),
                    _ => Err("`centroid` takes a point cloud".into()),
                }
            }
            TranslateCloud | TransformCloud => {
                expect_n(self, args, 2)?;
                let (by, what) = match self {
                    TranslateCloud => (Ty::Vec(3), "a vec[3]"),
                    _ => (Ty::Pose3, "a pose3"),
                };
                match (&args[0], &args[1]) {
                    (c @ (Ty::Cloud(_) | Ty::Error), t) if t.fits(&by) => Ok(c.clone()),
                    _ => Err(format!(
                        "`{}(c, by)` takes a point cloud and {what}",
                        self.name()
                    )),
                }
            }
            Index => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Obj(_) | Ty::Error => Ok(Ty::Real),
                    _ => Err("`index` takes an object".into()),
                }
            }
            Len => {
                expect_n(self, args, 1)?;
                list_elem(self, &args[0]).map(|_| Ty::Real)
            }
            Range => real(2).map(|_| Ty::List(Box::new(Ty::Real))),
            Take | Drop => {
                expect_n(self, args, 2)?;
                if !args[1].is_real() {
                    return Err(format!("the count of `{}` must be a real", self.name()));
                }
                list_elem(self, &args[0]).map(|_| args[0].clone())
            }
            Concat => {
                expect_n(self, args, 2)?;
                list_elem(self, &args[0])?;
                list_elem(self, &args[1])?;
                if args[1].fits(&args[0]) {
                    Ok(args[0].clone())
                } else if args[0].fits(&args[1]) {
                    Ok(args[1].clone())
                } else {
                    Err("`concat` takes two lists of the same element type".into())
                }
            }
            Chunk => {
                expect_n(self, args, 2)?;
                if !args[1].is_real() {
                    return Err("the chunk size must be a real".into());
                }
                list_elem(self, &args[0]).map(|_| Ty::List(Box::new(args[0].clone())))
            }
            Shuffle => {
                expect_n(self, args, 1)?;
                list_elem(self, &args[0]).map(|_| args[0].clone())
            }
            Choice => {
                expect_n(self, args, 1)?;
                match &args[0] {
                    Ty::Vec(_) => Ok(Ty::Real),
                    t => list_elem(self, t),
                }
            }
        }
    }

    /// Evaluates a pure builtin. Random ones and `index` are the evaluator's.
    pub fn eval(self, a: &[Value]) -> Result<Value, String> {
        use Builtin::*;
        let n = |i: usize| a[i].num();
        Ok(match self {
            Abs => Value::Num(n(0).abs()),
            Min => Value::Num(n(0).min(n(1))),
            Max => Value::Num(n(0).max(n(1))),
            Clamp => Value::Num(n(0).max(n(1)).min(n(2))),
            Sqrt => Value::Num(n(0).sqrt()),
            Sin => Value::Num(n(0).sin()),
            Cos => Value::Num(n(0).cos()),
            Tan => Value::Num(n(0).tan()),
            Asin => Value::Num(n(0).asin()),
            Acos => Value::Num(n(0).acos()),
            Atan => Value::Num(n(0).atan()),
            Atan2 => Value::Num(n(0).atan2(n(1))),
            Exp => Value::Num(n(0).exp()),
            Ln => Value::Num(n(0).ln()),
            Pow => Value::Num(n(0).powf(n(1))),
            Floor => Value::Num(n(0).floor()),
            Ceil => Value::Num(n(0).ceil()),
            Round => Value::Num(n(0).round()),
            Sign => Value::Num(if n(0) > 0.0 {
                1.0
            } else if n(0) < 0.0 {
                -1.0
            } else {
                0.0
            }),
            WrapAngle => Value::Num(wrap_angle(n(0))),
            Vec2 => Value::Vec(VecVal::from_slice(&[n(0), n(1)])),
            Vec3 => Value::Vec(VecVal::from_slice(&[n(0), n(1), n(2)])),
            QuatFromRpy => {
                let q = UnitQuaternion::from_euler_angles(n(0), n(1), n(2));
                Value::Vec(VecVal::from_slice(&[q.w, q.i, q.j, q.k]))
            }
            MakePose2 => Value::Pose2([n(0), n(1), wrap_angle(n(2))]),
            MakePose3 => {
                let q = Quaternion::new(n(3), n(4), n(5), n(6));
                if q.norm() < 1e-12 {
                    return Err("pose3 needs a non-zero quaternion".into());
                }
                let q = UnitQuaternion::from_quaternion(q);
                Value::Pose3([n(0), n(1), n(2), q.w, q.i, q.j, q.k])
            }
            Dot => Value::Num(zip(a).map(|(x, y)| x * y).sum()),
            Dist => Value::Num(zip(a).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()),
            Norm => Value::Num(a[0].floats().iter().map(|x| x * x).sum::<f64>().sqrt()),
            Normalize => {
                let v = a[0].floats();
                let len = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                if len < 1e-12 {
                    return Err("cannot normalise a zero vector".into());
                }
                Value::Vec(v.iter().map(|x| x / len).collect())
            }
            Cross => {
                let (u, v) = (a[0].floats(), a[1].floats());
                Value::Vec(VecVal::from_slice(&[
                    u[1] * v[2] - u[2] * v[1],
                    u[2] * v[0] - u[0] * v[2],
                    u[0] * v[1] - u[1] * v[0],
                ]))
            }
            AngleBetween => {
                let dot: f64 = zip(a).map(|(x, y)| x * y).sum();
                let nu = a[0].floats().iter().map(|x| x * x).sum::<f64>().sqrt();
                let nv = a[1].floats().iter().map(|x| x * x).sum::<f64>().sqrt();
                if nu < 1e-12 || nv < 1e-12 {
                    return Err("the angle to a zero vector is undefined".into());
                }
                Value::Num((dot / (nu * nv)).clamp(-1.0, 1.0).acos())
            }
            InTriangle => {
                let p = a[0].floats();
                let (v1, v2, v3) = (a[1].floats(), a[2].floats(), a[3].floats());
                Value::Bool(in_triangle(
                    [p[0], p[1]],
                    [v1[0], v1[1]],
                    [v2[0], v2[1]],
                    [v3[0], v3[1]],
                ))
            }
            Compose => match (&a[0], &a[1]) {
                (Value::Pose2(p), Value::Pose2(q)) => pose2_value(iso2(p) * iso2(q)),
                (Value::Pose3(p), Value::Pose3(q)) => pose3_value(iso3(p) * iso3(q)),
                _ => return Err("compose of mismatched poses".into()),
            },
            Inverse => match &a[0] {
                Value::Pose2(p) => pose2_value(iso2(p).inverse()),
                Value::Pose3(p) => pose3_value(iso3(p).inverse()),
                _ => return Err("inverse of a non-pose".into()),
            },
            Transform => match &a[0] {
                Value::Pose2(p) => {
                    let v = a[1].floats();
                    let r = iso2(p) * nalgebra::Point2::new(v[0], v[1]);
                    Value::Vec(VecVal::from_slice(&[r.x, r.y]))
                }
                Value::Pose3(p) => {
                    let v = a[1].floats();
                    let r = iso3(p) * nalgebra::Point3::new(v[0], v[1], v[2]);
                    Value::Vec(VecVal::from_slice(&[r.x, r.y, r.z]))
                }
                _ => return Err("transform by a non-pose".into()),
            },
            Position => match &a[0] {
                Value::Pose2(p) => Value::Vec(VecVal::from_slice(&p[..2])),
                Value::Pose3(p) => Value::Vec(VecVal::from_slice(&p[..3])),
                _ => return Err("position of a non-pose".into()),
            },
            Yaw => match &a[0] {
                Value::Pose2(p) => Value::Num(p[2]),
                Value::Pose3(p) => Value::Num(iso3(p).rotation.euler_angles().2),
                _ => return Err("yaw of a non-pose".into()),
            },
            XAxis | ZAxis => match &a[0] {
                Value::Pose3(p) => {
                    let axis = if self == XAxis {
                        Vector3::x()
                    } else {
                        Vector3::z()
                    };
                    let v = iso3(p).rotation * axis;
                    Value::Vec(VecVal::from_slice(&[v.x, v.y, v.z]))
                }
                _ => return Err(format!("`{}` of a non-pose3", self.name())),
            },
            Planar => match &a[0] {
                Value::Pose3(p) => Value::Pose2([p[0], p[1], iso3(p).rotation.euler_angles().2]),
                _ => return Err("`planar` of a non-pose3".into()),
            },
            Lift => match &a[0] {
                Value::Pose2(p) => {
                    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, p[2]);
                    Value::Pose3([p[0], p[1], n(1), q.w, q.i, q.j, q.k])
                }
                _ => return Err("`lift` of a non-pose2".into()),
            },
            LookAt => {
                let (e, t, u) = (a[0].floats(), a[1].floats(), a[2].floats());
                look_at(
                    Vector3::new(e[0], e[1], e[2]),
                    Vector3::new(t[0], t[1], t[2]),
                    Vector3::new(u[0], u[1], u[2]),
                )?
            }
            Centroid => {
                let c = a[0].floats();
                let k = (c.len() / 3).max(1) as f64;
                let mut s = [0.0; 3];
                for p in c.chunks_exact(3) {
                    for i in 0..3 {
                        s[i] += p[i];
                    }
                }
                Value::Vec(s.iter().map(|x| x / k).collect())
            }
            TranslateCloud => {
                let d = a[1].floats();
                let moved: Vec<f64> = a[0]
                    .floats()
                    .chunks_exact(3)
                    .flat_map(|p| [p[0] + d[0], p[1] + d[1], p[2] + d[2]])
                    .collect();
                Value::Cloud(moved.into())
            }
            // Rotation, then translation, as `transform` does a point: a cloud of normals is
            // turned with a pose whose position is zero.
            TransformCloud => {
                let p = a[1].floats();
                let q = UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6]));
                let moved: Vec<f64> = a[0]
                    .floats()
                    .chunks_exact(3)
                    .flat_map(|x| {
                        let y = q * Vector3::new(x[0], x[1], x[2]);
                        [y.x + p[0], y.y + p[1], y.z + p[2]]
                    })
                    .collect();
                Value::Cloud(moved.into())
            }
            Len => Value::Num(a[0].list().len() as f64),
            Range => {
                let (lo, hi) = (n(0), n(1));
                if !(lo.is_finite() && hi.is_finite()) || hi - lo > 1e6 {
                    return Err(format!("range({lo}, {hi}) is not a small finite range"));
                }
                let (lo, hi) = (lo.ceil() as i64, hi.ceil() as i64);
                Value::List((lo..hi).map(|i| Value::Num(i as f64)).collect())
            }
            Take | Drop => {
                let l = a[0].list();
                let k = count_arg(n(1))?.min(l.len());
                let part = if self == Take { &l[..k] } else { &l[k..] };
                Value::List(Arc::from(part))
            }
            Concat => Value::List(a[0].list().iter().chain(a[1].list()).cloned().collect()),
            Chunk => {
                let k = count_arg(n(1))?;
                if k == 0 {
                    return Err("chunk size must be at least 1".into());
                }
                Value::List(
                    a[0].list()
                        .chunks(k)
                        .map(|c| Value::List(Arc::from(c)))
                        .collect(),
                )
            }
            Index | Shuffle | Uniform | Normal | Choice | Randint => {
                return Err(format!("`{}` is evaluated by the evaluator", self.name()));
            }
        })
    }
}

fn count_arg(x: f64) -> Result<usize, String> {
    if x.is_finite() && x >= 0.0 {
        Ok(x as usize)
    } else {
        Err(format!("{x} is not a count"))
    }
}

fn zip(a: &[Value]) -> impl Iterator<Item = (f64, f64)> + '_ {
    a[0].floats()
        .iter()
        .copied()
        .zip(a[1].floats().iter().copied())
}

fn arity(b: Builtin, want: usize, got: usize) -> String {
    format!(
        "`{}` takes {want} argument{}, got {got}",
        b.name(),
        if want == 1 { "" } else { "s" }
    )
}

fn expect_n(b: Builtin, args: &[Ty], n: usize) -> Result<(), String> {
    if args.len() == n {
        Ok(())
    } else {
        Err(arity(b, n, args.len()))
    }
}

fn same_vecs(b: Builtin, args: &[Ty]) -> Result<Option<usize>, String> {
    let mut n = None;
    for a in args {
        match a {
            Ty::Vec(k) => {
                if n.is_some_and(|m| m != *k) {
                    return Err(format!(
                        "`{}` takes two vectors of the same length",
                        b.name()
                    ));
                }
                n = Some(*k);
            }
            Ty::Error => {}
            _ => return Err(format!("`{}` takes vectors", b.name())),
        }
    }
    Ok(n)
}

fn list_elem(b: Builtin, t: &Ty) -> Result<Ty, String> {
    match t {
        Ty::List(e) => Ok((**e).clone()),
        Ty::EmptyList | Ty::Error => Ok(Ty::Error),
        _ => Err(format!("`{}` takes a list", b.name())),
    }
}

/// Wraps an angle into (-π, π].
pub fn wrap_angle(x: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut y = (x + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI;
    if y <= -std::f64::consts::PI {
        y += tau;
    }
    y
}

/// Whether `p` lies in the triangle `a b c`: the three edge cross products agree in sign
/// (all positive, or all non-positive), as in the reference's `Triangle.contains_point`.
pub fn in_triangle(p: [f64; 2], a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    let side = |u: [f64; 2], v: [f64; 2]| {
        (v[0] - u[0]) * (p[1] - u[1]) - (v[1] - u[1]) * (p[0] - u[0]) > 0.0
    };
    let (s1, s2, s3) = (side(a, b), side(b, c), side(c, a));
    s1 == s2 && s2 == s3
}

/// The pose at `eye` whose x-axis points at `target` and whose z-axis is `up` with its
/// component along x removed: a camera looking at a point, kept upright. An error when `eye`
/// and `target` coincide, where no view direction is defined.
fn look_at(eye: Vector3<f64>, target: Vector3<f64>, up: Vector3<f64>) -> Result<Value, String> {
    let x = target - eye;
    if x.norm() < 1e-12 {
        return Err("`look_at` needs an eye apart from its target".into());
    }
    let x = x.normalize();
    let mut z = up - x * up.dot(&x);
    if z.norm() < 1e-9 {
        // Looking along `up`: any upright is as good as another, so take the world axis least
        // aligned with the view (deterministic, and a learned sampler may propose this pose).
        let axis = (0..3)
            .min_by(|&i, &j| x[i].abs().total_cmp(&x[j].abs()))
            .unwrap_or(2);
        let w = Vector3::ith(axis, 1.0);
        z = w - x * w.dot(&x);
    }
    let z = z.normalize();
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_basis_unchecked(&[x, y, z]);
    let q = UnitQuaternion::from_rotation_matrix(&r);
    Ok(Value::Pose3([eye.x, eye.y, eye.z, q.w, q.i, q.j, q.k]))
}

fn iso2(p: &[f64; 3]) -> Isometry2<f64> {
    Isometry2::from_parts(Vector2::new(p[0], p[1]).into(), UnitComplex::new(p[2]))
}

fn pose2_value(i: Isometry2<f64>) -> Value {
    Value::Pose2([i.translation.x, i.translation.y, i.rotation.angle()])
}

fn iso3(p: &[f64; 7]) -> Isometry3<f64> {
    let q = UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6]));
    Isometry3::from_parts(Translation3::from(Vector3::new(p[0], p[1], p[2])), q)
}

fn pose3_value(i: Isometry3<f64>) -> Value {
    let t = i.translation.vector;
    let q = i.rotation;
    Value::Pose3([t.x, t.y, t.z, q.w, q.i, q.j, q.k])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v3(x: f64, y: f64, z: f64) -> Value {
        Value::Vec(VecVal::from_slice(&[x, y, z]))
    }

    fn pose3(x: f64, y: f64, z: f64, roll: f64, pitch: f64, yaw: f64) -> Value {
        let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
        Value::Pose3([x, y, z, q.w, q.i, q.j, q.k])
    }

    fn close(a: &Value, b: &[f64]) {
        let a = a.floats();
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-9, "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn compose_and_inverse_cancel() {
        let p = pose3(1.0, 2.0, 0.5, 0.2, -0.4, 2.5);
        let q = pose3(-0.3, 0.7, 1.1, -1.0, 0.3, -2.0);
        let pq = Builtin::Compose.eval(&[p.clone(), q.clone()]).unwrap();
        let inv = Builtin::Inverse.eval(&[p]).unwrap();
        let back = Builtin::Compose.eval(&[inv, pq]).unwrap();
        let (b, q) = (back.floats(), q.floats());
        // Quaternions double-cover rotations: compare up to sign.
        let s = if b[3] * q[3] + b[4] * q[4] + b[5] * q[5] + b[6] * q[6] < 0.0 {
            -1.0
        } else {
            1.0
        };
        for i in 0..7 {
            let f = if i < 3 { 1.0 } else { s };
            assert!((b[i] - f * q[i]).abs() < 1e-9, "{b:?} vs {q:?}");
        }
    }

    #[test]
    fn axes_of_a_rotated_pose() {
        let p = pose3(0.0, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
        close(
            &Builtin::XAxis.eval(std::slice::from_ref(&p)).unwrap(),
            &[0.0, 1.0, 0.0],
        );
        close(&Builtin::ZAxis.eval(&[p]).unwrap(), &[0.0, 0.0, 1.0]);
        let pitched = pose3(0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0);
        close(&Builtin::XAxis.eval(&[pitched]).unwrap(), &[0.0, 0.0, -1.0]);
    }

    #[test]
    fn planar_and_lift_round_trip_the_se2_part() {
        let p = pose3(1.0, -2.0, 0.9, 0.0, 0.0, -2.8);
        let s = Builtin::Planar.eval(std::slice::from_ref(&p)).unwrap();
        close(&s, &[1.0, -2.0, -2.8]);
        let l = Builtin::Lift.eval(&[s, Value::Num(0.9)]).unwrap();
        close(&l, p.floats());
        // Roll and pitch are dropped by `planar`; yaw survives.
        let tilted = pose3(0.0, 0.0, 0.0, 0.3, 0.2, 1.0);
        let y = Builtin::Planar.eval(&[tilted]).unwrap().floats()[2];
        assert!((y - 1.0).abs() < 1e-9);
    }

    #[test]
    fn look_at_points_x_at_the_target_and_keeps_z_up() {
        let eye = v3(1.0, 0.0, 1.0);
        let p = Builtin::LookAt
            .eval(&[eye, v3(0.0, 0.0, 1.0), v3(0.0, 0.0, 1.0)])
            .unwrap();
        close(
            &Builtin::XAxis.eval(std::slice::from_ref(&p)).unwrap(),
            &[-1.0, 0.0, 0.0],
        );
        close(
            &Builtin::ZAxis.eval(std::slice::from_ref(&p)).unwrap(),
            &[0.0, 0.0, 1.0],
        );
        close(&Builtin::Position.eval(&[p]).unwrap(), &[1.0, 0.0, 1.0]);
        // Looking straight down still gives a frame; looking at itself does not.
        let down = Builtin::LookAt
            .eval(&[v3(0.0, 0.0, 1.0), v3(0.0, 0.0, 0.0), v3(0.0, 0.0, 1.0)])
            .unwrap();
        close(&Builtin::XAxis.eval(&[down]).unwrap(), &[0.0, 0.0, -1.0]);
        assert!(
            Builtin::LookAt
                .eval(&[v3(1.0, 1.0, 1.0), v3(1.0, 1.0, 1.0), v3(0.0, 0.0, 1.0)])
                .is_err()
        );
    }

    #[test]
    fn new_pose_builtins_check_their_types() {
        assert_eq!(Builtin::XAxis.check(&[Ty::Pose3]), Ok(Ty::Vec(3)));
        assert!(Builtin::XAxis.check(&[Ty::Pose2]).is_err());
        assert_eq!(Builtin::Lift.check(&[Ty::Pose2, Ty::Real]), Ok(Ty::Pose3));
        assert!(Builtin::Lift.check(&[Ty::Pose3, Ty::Real]).is_err());
        assert_eq!(Builtin::Planar.check(&[Ty::Pose3]), Ok(Ty::Pose2));
        assert!(
            Builtin::LookAt
                .check(&[Ty::Vec(3), Ty::Vec(2), Ty::Vec(3)])
                .is_err()
        );
    }
}
