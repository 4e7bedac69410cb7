//! The limits every command is checked against before anything reaches the bridge: the body
//! stays inside the map's allowed regions, hand targets pass the arm's inverse kinematics, and
//! no command is given less time than the speed limits need or more than the timeout allows.

use super::wire::RobotFault;
use ivntr_compiler::robot::{Robot, Safety, inside};
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::Value;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

/// A pose `[x, y, z, qw, qx, qy, qz]` as an isometry.
pub fn iso(p: &[f64]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6])),
    )
}

/// An isometry as a pose `[x, y, z, qw, qx, qy, qz]`.
pub fn pose(i: &Isometry3<f64>) -> [f64; 7] {
    let q = i.rotation.quaternion();
    let t = i.translation.vector;
    [t.x, t.y, t.z, q.w, q.i, q.j, q.k]
}

/// `b` in the frame of `a`: `a⁻¹ ∘ b`.
pub fn relative(a: &[f64], b: &[f64]) -> [f64; 7] {
    pose(&(iso(a).inverse() * iso(b)))
}

/// The heading of a pose about the vertical.
fn yaw(p: &[f64]) -> f64 {
    iso(p).rotation.euler_angles().2
}

fn unsafe_(message: String) -> RobotFault {
    RobotFault::new(super::wire::REFUSED, message)
}

/// Checks a walk from `from` to `to` (map frame) and gives it its duration, seconds.
pub fn walk(s: &Safety, from: &[f64], to: &[f64]) -> Result<f64, RobotFault> {
    let p = [to[0], to[1]];
    if !s.regions.is_empty() && !s.regions.iter().any(|r| inside(r, p, s.margin)) {
        return Err(unsafe_(format!(
            "the body target ({:.3}, {:.3}) is outside the map's allowed regions{}",
            p[0],
            p[1],
            if s.margin > 0.0 {
                format!(" (by a margin of {:.3} m)", s.margin)
            } else {
                String::new()
            }
        )));
    }
    let d = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt();
    let turn = ivntr_compiler::builtins::wrap_angle(yaw(to) - yaw(from)).abs();
    bounded(s, (d / s.speed).max(turn / s.turn), "walk")
}

/// Checks a hand motion to `hand` (map frame) with the body at `body`, from the hand at
/// `from`, and gives it its duration. `reach`: whether the arm's IK must accept the target.
pub fn hand(
    s: &Safety,
    body: &[f64],
    from: &[f64],
    hand: &[f64],
    reach: bool,
) -> Result<f64, RobotFault> {
    if reach && let Some((name, f)) = &s.reach {
        let ok = f(&[Value::Pose3(as7(body)), Value::Pose3(as7(hand))]);
        match ok {
            Ok(Value::Bool(true)) => {}
            Ok(_) => {
                return Err(unsafe_(format!(
                    "the hand target ({:.3}, {:.3}, {:.3}) fails the arm's inverse kinematics (`{name}`)",
                    hand[0], hand[1], hand[2]
                )));
            }
            Err(e) => return Err(unsafe_(format!("`{name}` failed: {e}"))),
        }
    }
    let d =
        ((hand[0] - from[0]).powi(2) + (hand[1] - from[1]).powi(2) + (hand[2] - from[2]).powi(2))
            .sqrt();
    bounded(s, d / s.hand_speed, "hand motion")
}

/// The duration of a command that does not move the body or the hand far (grasp, release,
/// gripper, capture).
pub fn short(s: &Safety) -> Result<f64, RobotFault> {
    bounded(s, 1.0, "command")
}

fn bounded(s: &Safety, moving: f64, what: &str) -> Result<f64, RobotFault> {
    let t = moving + s.settle;
    if t > s.timeout {
        return Err(unsafe_(format!(
            "the {what} needs {t:.1} s within the speed limits, more than the {:.1} s timeout",
            s.timeout
        )));
    }
    Ok(t)
}

fn as7(p: &[f64]) -> [f64; 7] {
    let mut out = [0.0; 7];
    out.copy_from_slice(&p[..7]);
    out
}

/// Where a robot's body may stand, as refinement checks it: a step that moves the body out of
/// every region fails like a false guard, so the plans made for a robot are ones its safety
/// check will let through. (The simulator does not check the map, and neither do samplers,
/// learned or not: without this a plan can stand the robot outside the room.)
#[derive(Clone, Debug, PartialEq)]
pub struct StayIn {
    /// The robot's type.
    pub robot_type: TypeId,
    /// Offset of its body pose within its block.
    pub body: usize,
    /// The allowed regions, corners counter-clockwise.
    pub regions: Vec<Vec<[f64; 2]>>,
    /// How far inside a region the body's centre must stay.
    pub margin: f64,
}

impl StayIn {
    /// The body constraint of `robot`; `None` when its file names no region.
    pub fn of(robot: &Robot) -> Option<StayIn> {
        (!robot.safety.regions.is_empty()).then(|| StayIn {
            robot_type: robot.robot_type,
            body: robot.body,
            regions: robot.safety.regions.clone(),
            margin: robot.safety.margin,
        })
    }

    /// Whether the step from `before` to `after` keeps every robot's body where it may stand:
    /// a body the step did not move passes (a robot may start outside).
    pub fn allows(&self, before: &State, after: &State) -> bool {
        (0..after.objects.names.len())
            .filter(|&o| after.objects.types[o] == self.robot_type)
            .all(|o| {
                let at = after.objects.offsets[o] + self.body;
                let moved = after.data[at..at + 2] != before.data[at..at + 2];
                !moved
                    || self
                        .regions
                        .iter()
                        .any(|r| inside(r, [after.data[at], after.data[at + 1]], self.margin))
            })
    }
}
