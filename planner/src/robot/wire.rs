//! The `ivntr.bridge/1` protocol: newline-delimited JSON over the bridge's stdin and stdout,
//! one response per request, in order (`docs/robot.md` § Protocol).

use serde_json::{Map, Value};
use std::fmt;

/// The protocol version both sides must speak.
pub const PROTOCOL: &str = "ivntr.bridge/1";

/// The code of a command refused by the safety limits before anything was sent: the robot has
/// not moved, so the closed loop may plan again instead of stopping.
pub const REFUSED: &str = "unsafe";

/// Why the robot side stopped: a code (the bridge's, or one of this side's: `bridge_start`,
/// `bridge_exited`, `bridge_timeout`, `bridge_protocol`, `unsafe`, `declined`, `robot_file`)
/// and words for a person.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RobotFault {
    /// A stable code (`docs/robot.md` § Errors).
    pub code: String,
    /// What happened.
    pub message: String,
}

impl RobotFault {
    /// A fault with `code` and `message`.
    pub fn new(code: &str, message: impl Into<String>) -> Self {
        RobotFault {
            code: code.to_string(),
            message: message.into(),
        }
    }
}

impl fmt::Display for RobotFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "robot stopped ({}): {}", self.code, self.message)
    }
}

impl std::error::Error for RobotFault {}

/// What the robot reports of itself (`observe`).
#[derive(Clone, Debug, PartialEq)]
pub struct Observation {
    /// The body pose in the map frame, `[x, y, z, qw, qx, qy, qz]`.
    pub body: [f64; 7],
    /// The hand pose in the map frame.
    pub hand: Option<[f64; 7]>,
    /// The gripper's opening, 0 closed to 1 open.
    pub gripper: Option<f64>,
    /// The object in the gripper, by name.
    pub held: Option<String>,
    /// Poses of objects the robot has put down, by name.
    pub objects: Vec<(String, [f64; 7])>,
}

/// A pose from JSON: seven finite numbers.
pub fn pose(v: &Value) -> Option<[f64; 7]> {
    let a = v.as_array()?;
    if a.len() != 7 {
        return None;
    }
    let mut out = [0.0; 7];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64().filter(|x| x.is_finite())?;
    }
    Some(out)
}

/// A pose as JSON.
pub fn pose_json(p: &[f64]) -> Value {
    Value::Array(p.iter().map(|&x| Value::from(x)).collect())
}

impl Observation {
    /// Reads an `observe` response; `None` when the body is missing or a pose is malformed.
    pub fn parse(m: &Map<String, Value>) -> Option<Observation> {
        let opt_pose = |k: &str| match m.get(k) {
            None | Some(Value::Null) => Some(None),
            Some(v) => pose(v).map(Some),
        };
        let mut objects = Vec::new();
        if let Some(o) = m.get("objects").and_then(Value::as_object) {
            for (name, p) in o {
                objects.push((name.clone(), pose(p)?));
            }
        }
        Some(Observation {
            body: pose(m.get("body")?)?,
            hand: opt_pose("hand")?,
            gripper: match m.get("gripper") {
                None | Some(Value::Null) => None,
                Some(v) => Some(v.as_f64().filter(|x| x.is_finite())?),
            },
            held: m.get("held").and_then(Value::as_str).map(str::to_string),
            objects,
        })
    }
}
