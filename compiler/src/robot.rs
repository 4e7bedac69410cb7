//! Robot files: how a domain's controllers become a robot's skills, what the robot observes
//! and the limits every command must respect. A robot file is compiled against a compiled
//! [`Domain`]; the result, a [`Robot`], is what `ivntr execute --robot fake|spot` drives.
//!
//! ```text
//! robot spot for climb_measure
//! observe { body: robot.body, hand: robot.hand, gripper: robot.gripper_open, held: held }
//! safety  { regions: [HULL_A, HULL_B], reach: spot_reachable, speed: 0.5, timeout: 30s }
//! skills  {
//!   MoveToReachObject(r, s) => navigate(r)
//!   PickObjectFromTop(r, s) => move_hand(r), grasp(r, s)
//!   ...
//! }
//! ```
//!
//! A skill's targets are not written here: they are read from the state the simulator predicts
//! for the action (the body pose a move lands at, the hand pose a view needs), so a controller's
//! geometry lives in one place, the spec.

use crate::diagnostic::{Diagnostic, did_you_mean};
use crate::ir::{CtrlId, Domain};
use crate::types::FeatureKind;
use crate::types::TypeId;
use crate::value::Value;
use ivntr_grammar::ast::{self, SettingValue, Span};

/// Diagnostic codes of robot files; documented in `docs/robot.md`.
pub mod codes {
    /// The text does not follow the grammar.
    pub const SYNTAX: &str = "robot::syntax";
    /// `robot NAME for DOMAIN` names another domain than the spec's.
    pub const WRONG_DOMAIN: &str = "robot::wrong_domain";
    /// An `observe` entry with an unknown key, type or feature, or a feature of the wrong kind.
    pub const OBSERVE: &str = "robot::invalid_observe";
    /// An unknown or ill-typed `safety` setting.
    pub const SAFETY: &str = "robot::invalid_safety";
    /// A skill line for a controller the domain does not declare.
    pub const UNKNOWN_CONTROLLER: &str = "robot::unknown_controller";
    /// A controller of the domain with no skill line.
    pub const UNMAPPED: &str = "robot::unmapped_controller";
    /// A skill line naming more or fewer arguments than its controller takes.
    pub const CONTROLLER_ARITY: &str = "robot::controller_arity";
    /// A skill the robot side does not know.
    pub const UNKNOWN_SKILL: &str = "robot::unknown_skill";
    /// A skill with the wrong number of arguments, an unbound name or an object of a type it
    /// cannot act on.
    pub const SKILL_ARGUMENTS: &str = "robot::skill_arguments";
    /// A controller mapped twice, or an `observe` key given twice.
    pub const DUPLICATE: &str = "robot::duplicate";

    /// Every code, for documentation and coverage tests.
    pub const ALL: &[&str] = &[
        SYNTAX,
        WRONG_DOMAIN,
        OBSERVE,
        SAFETY,
        UNKNOWN_CONTROLLER,
        UNMAPPED,
        CONTROLLER_ARITY,
        UNKNOWN_SKILL,
        SKILL_ARGUMENTS,
        DUPLICATE,
    ];
}

/// The skills a robot side performs (`docs/robot.md` § Skills). Arguments are indices into the
/// controller's object arguments; `robot` is always the observed robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Skill {
    /// The body walks to the pose the action leaves it at (absolute, map frame).
    Navigate {
        /// The robot.
        robot: usize,
    },
    /// The hand moves to the pose the action leaves it at (sent in the body frame).
    MoveHand {
        /// The robot.
        robot: usize,
    },
    /// The arm stows; the pose the action leaves the hand at is sent along for fake robots.
    Stow {
        /// The robot.
        robot: usize,
    },
    /// The gripper opens to the fraction the action leaves it at.
    Gripper {
        /// The robot.
        robot: usize,
    },
    /// The gripper closes on an object, which then moves with the hand.
    Grasp {
        /// The robot.
        robot: usize,
        /// What it grasps.
        object: usize,
    },
    /// The held object is put down where the action leaves it (sent in the body frame).
    Release {
        /// The robot.
        robot: usize,
        /// What it releases.
        object: usize,
    },
    /// An image of an object (calibrating, measuring): no motion.
    Capture {
        /// The robot.
        robot: usize,
        /// What it looks at.
        object: usize,
    },
}

impl Skill {
    /// The skill's name in robot files and on the wire.
    pub fn name(&self) -> &'static str {
        match self {
            Skill::Navigate { .. } => "navigate",
            Skill::MoveHand { .. } => "move_hand",
            Skill::Stow { .. } => "stow",
            Skill::Gripper { .. } => "gripper",
            Skill::Grasp { .. } => "grasp",
            Skill::Release { .. } => "release",
            Skill::Capture { .. } => "capture",
        }
    }
    /// Whether it moves the robot (and so needs `--live`).
    pub fn moves(&self) -> bool {
        !matches!(self, Skill::Capture { .. })
    }
}

/// Skill names with their arity (robot first, then an object for the two-argument ones).
const SKILLS: &[(&str, usize)] = &[
    ("navigate", 1),
    ("move_hand", 1),
    ("stow", 1),
    ("gripper", 1),
    ("grasp", 2),
    ("release", 2),
    ("capture", 2),
];

/// Keys of `safety { ... }`.
pub const SAFETY_KEYS: &[&str] = &[
    "regions",
    "margin",
    "reach",
    "speed",
    "turn",
    "hand_speed",
    "timeout",
    "settle",
];

/// Keys of `observe { ... }`.
pub const OBSERVE_KEYS: &[&str] = &["body", "hand", "gripper", "held"];

/// Limits every command is checked against before it reaches the robot side.
#[derive(Clone, Debug)]
pub struct Safety {
    /// Where the body may stand: convex polygons of the map, corners counter-clockwise. Empty:
    /// anywhere (a robot file for a fake robot).
    pub regions: Vec<Vec<[f64; 2]>>,
    /// How far inside a region the body's centre must stay, metres.
    pub margin: f64,
    /// The spec's native `fn(body: pose3, hand: pose3) -> bool` that says whether the arm
    /// reaches a hand pose (inverse kinematics); `None`: hand targets are not checked.
    pub reach: Option<(String, crate::natives::NativeFn)>,
    /// Body speed limit, m/s: a walk is given at least distance / speed seconds.
    pub speed: f64,
    /// Turning speed limit, rad/s.
    pub turn: f64,
    /// Hand speed limit, m/s.
    pub hand_speed: f64,
    /// Longest any one command may take, seconds; a longer one is refused.
    pub timeout: f64,
    /// Time added to every command for the robot to settle, seconds.
    pub settle: f64,
}

impl Default for Safety {
    fn default() -> Self {
        Safety {
            regions: Vec::new(),
            margin: 0.0,
            reach: None,
            speed: 0.5,
            turn: 0.8,
            hand_speed: 0.3,
            timeout: 30.0,
            settle: 2.0,
        }
    }
}

/// A compiled robot file.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The robot's name (`robot NAME for ...`).
    pub name: String,
    /// The type whose object is the robot.
    pub robot_type: TypeId,
    /// Offset (within the robot's block) of the body pose the robot reports.
    pub body: usize,
    /// Offset of the hand pose the robot reports.
    pub hand: Option<usize>,
    /// Offset of the gripper opening (0 closed, 1 open) the robot reports.
    pub gripper: Option<usize>,
    /// A `real` feature that marks an object as held (1) or not (0), set from what the robot
    /// reports holding, on every type that declares it.
    pub held: Option<String>,
    /// The limits.
    pub safety: Safety,
    /// The skills of each controller, by controller id, in the order they are sent.
    pub skills: Vec<Vec<Skill>>,
}

/// The result of compiling a robot file: the robot when there was no error, and every
/// diagnostic.
pub struct CompiledRobot {
    /// `None` when any diagnostic is an error.
    pub robot: Option<Robot>,
    /// Errors and warnings, in source order.
    pub diagnostics: Vec<Diagnostic>,
}

/// Compiles a robot file against `domain`.
pub fn compile_robot(source: &str, domain: &Domain) -> CompiledRobot {
    let file = match ivntr_grammar::parse_robot(source) {
        Ok(f) => f,
        Err(e) => {
            return CompiledRobot {
                robot: None,
                diagnostics: vec![Diagnostic::error(codes::SYNTAX, e.message, e.span, e.label)],
            };
        }
    };
    let mut cx = Checker {
        domain,
        diags: Vec::new(),
    };
    let robot = cx.file(&file);
    let mut diagnostics = cx.diags;
    diagnostics.sort_by_key(|d| (d.primary_span().start, d.severity));
    let ok = !diagnostics.iter().any(|d| d.is_error());
    CompiledRobot {
        robot: if ok { robot } else { None },
        diagnostics,
    }
}

struct Checker<'d> {
    domain: &'d Domain,
    diags: Vec<Diagnostic>,
}

impl Checker<'_> {
    fn error(&mut self, code: &'static str, message: impl Into<String>, span: Span, label: &str) {
        self.diags
            .push(Diagnostic::error(code, message, span, label.to_string()));
    }

    fn error_help(
        &mut self,
        code: &'static str,
        message: impl Into<String>,
        span: Span,
        label: &str,
        help: Option<String>,
    ) {
        let mut d = Diagnostic::error(code, message, span, label.to_string());
        d.help = help;
        self.diags.push(d);
    }

    fn file(&mut self, f: &ast::RobotFile) -> Option<Robot> {
        if f.domain.name != self.domain.name {
            self.error(
                codes::WRONG_DOMAIN,
                format!(
                    "this robot file is for `{}`, the spec is `{}`",
                    f.domain.name, self.domain.name
                ),
                f.domain.span,
                "another domain",
            );
        }
        let observed = self.observe(f);
        let safety = self.safety(&f.safety);
        let (robot_type, body, hand, gripper, held) = observed?;
        let skills = self.skills(f, robot_type);
        self.observed_enough(f, hand, gripper);
        Some(Robot {
            name: f.name.name.clone(),
            robot_type,
            body,
            hand,
            gripper,
            held,
            safety,
            skills,
        })
    }

    /// A skill that moves the hand or the gripper needs the robot to report it: the closed loop
    /// would otherwise compare a prediction with nothing.
    fn observed_enough(&mut self, f: &ast::RobotFile, hand: Option<usize>, gripper: Option<usize>) {
        for line in &f.skills {
            for s in &line.skills {
                let needs = match s.name.name.as_str() {
                    "move_hand" | "stow" | "grasp" if hand.is_none() => "hand",
                    "gripper" if gripper.is_none() => "gripper",
                    _ => continue,
                };
                self.error(
                    codes::OBSERVE,
                    format!(
                        "`{}` needs the robot to report its {needs}: add `{needs}: TYPE.FEATURE` to `observe`",
                        s.name.name
                    ),
                    s.name.span,
                    "not observed",
                );
            }
        }
    }

    /// The observe block: body (required), hand, gripper on one robot type; `held` a feature.
    #[allow(clippy::type_complexity)]
    fn observe(
        &mut self,
        f: &ast::RobotFile,
    ) -> Option<(TypeId, usize, Option<usize>, Option<usize>, Option<String>)> {
        let mut robot_type: Option<(TypeId, Span)> = None;
        let mut found: Vec<(&str, usize)> = Vec::new();
        let mut held = None;
        let mut seen: Vec<&str> = Vec::new();
        let mut bad = false;
        for item in &f.observe {
            let key = item.key.name.as_str();
            if seen.contains(&key) {
                self.error(
                    codes::DUPLICATE,
                    format!("`{key}` is observed twice"),
                    item.key.span,
                    "again here",
                );
                continue;
            }
            seen.push(key);
            match key {
                "held" => {
                    let name = item.feature.as_ref().unwrap_or(&item.first);
                    let declared = self.domain.types.iter().any(|t| {
                        t.feature(&name.name)
                            .is_some_and(|x| x.kind == FeatureKind::Real)
                    });
                    if item.feature.is_some() || !declared {
                        self.error(
                            codes::OBSERVE,
                            "`held` names a `real` feature of the held objects' types, `held: NAME`",
                            item.span,
                            "no type has such a real feature",
                        );
                        bad = true;
                    } else {
                        held = Some(name.name.clone());
                    }
                }
                "body" | "hand" | "gripper" => {
                    let Some(feature) = &item.feature else {
                        self.error(
                            codes::OBSERVE,
                            format!(
                                "`{key}` names a feature of the robot's type, `{key}: TYPE.FEATURE`"
                            ),
                            item.span,
                            "no type",
                        );
                        bad = true;
                        continue;
                    };
                    let Some(t) = self.domain.type_id(&item.first.name) else {
                        let help = did_you_mean(
                            &item.first.name,
                            self.domain.types.iter().map(|t| t.name.as_str()),
                        );
                        self.error_help(
                            codes::OBSERVE,
                            format!("no type `{}`", item.first.name),
                            item.first.span,
                            "not a declared type",
                            help,
                        );
                        bad = true;
                        continue;
                    };
                    if let Some((other, span)) = robot_type
                        && other != t
                    {
                        self.diags.push(
                            Diagnostic::error(
                                codes::OBSERVE,
                                "the body, hand and gripper must be features of one type",
                                item.first.span,
                                "another type",
                            )
                            .with_label(span, "the robot's type"),
                        );
                        bad = true;
                        continue;
                    }
                    robot_type = Some((t, item.first.span));
                    let ty = &self.domain.types[t];
                    let want = if key == "gripper" {
                        FeatureKind::Real
                    } else {
                        FeatureKind::Pose3
                    };
                    match ty.feature(&feature.name) {
                        Some(x) if x.kind == want => found.push((key, x.offset)),
                        Some(x) => {
                            self.error(
                                codes::OBSERVE,
                                format!(
                                    "`{key}` must be a `{}` feature; `{}.{}` is a {:?}",
                                    if want == FeatureKind::Real {
                                        "real"
                                    } else {
                                        "pose3"
                                    },
                                    ty.name,
                                    feature.name,
                                    x.kind
                                ),
                                feature.span,
                                "wrong kind",
                            );
                            bad = true;
                        }
                        None => {
                            let help = did_you_mean(
                                &feature.name,
                                ty.features.iter().map(|x| x.name.as_str()),
                            );
                            self.error_help(
                                codes::OBSERVE,
                                format!("type `{}` has no feature `{}`", ty.name, feature.name),
                                feature.span,
                                "no such feature",
                                help,
                            );
                            bad = true;
                        }
                    }
                }
                _ => {
                    let help = did_you_mean(key, OBSERVE_KEYS.iter().copied());
                    self.error_help(
                        codes::OBSERVE,
                        format!(
                            "unknown observed quantity `{key}` (one of {})",
                            OBSERVE_KEYS.join(", ")
                        ),
                        item.key.span,
                        "unknown key",
                        help,
                    );
                    bad = true;
                }
            }
        }
        let get = |k: &str| found.iter().find(|(n, _)| *n == k).map(|&(_, o)| o);
        let Some(body) = get("body") else {
            if !bad {
                let span = f.name.span;
                self.error(
                    codes::OBSERVE,
                    "the robot file does not say which feature is the robot's body pose",
                    span,
                    "add `observe { body: TYPE.FEATURE }`",
                );
            }
            return None;
        };
        if bad {
            return None;
        }
        let (t, _) = robot_type?;
        Some((t, body, get("hand"), get("gripper"), held))
    }

    fn safety(&mut self, entries: &[ast::Setting]) -> Safety {
        let mut s = Safety::default();
        let mut seen: Vec<&str> = Vec::new();
        for e in entries {
            let key = e.key.name.as_str();
            if seen.contains(&key) {
                self.error(
                    codes::DUPLICATE,
                    format!("`{key}` is set twice"),
                    e.key.span,
                    "again here",
                );
                continue;
            }
            seen.push(key);
            match key {
                "regions" => {
                    let SettingValue::Names(names) = &e.value else {
                        self.error(
                            codes::SAFETY,
                            "`regions` names constants of polygon corners, `[A, B]`",
                            e.value_span,
                            "not a list of constants",
                        );
                        continue;
                    };
                    for n in names {
                        match self.polygon(n) {
                            Some(p) => s.regions.push(p),
                            None => self.error(
                                codes::SAFETY,
                                format!(
                                    "`regions`: `{n}` is not a constant of three or more corners `[x0, y0, x1, y1, ...]`"
                                ),
                                e.value_span,
                                "invalid value",
                            ),
                        }
                    }
                }
                "reach" => {
                    let SettingValue::Name(n) = &e.value else {
                        self.error(
                            codes::SAFETY,
                            "`reach` names a native of the spec, `fn(body: pose3, hand: pose3) -> bool`",
                            e.value_span,
                            "not a name",
                        );
                        continue;
                    };
                    match self.domain.natives.iter().find(|x| &x.name == n) {
                        // The signature is checked by calling it once: the compiled domain
                        // keeps natives as function pointers.
                        Some(x)
                            if matches!(
                                (x.func)(&[identity(), identity()]),
                                Ok(Value::Bool(_))
                            ) =>
                        {
                            s.reach = Some((x.name.clone(), x.func))
                        }
                        Some(_) => self.error(
                            codes::SAFETY,
                            format!(
                                "`reach`: `{n}` is not a `fn(body: pose3, hand: pose3) -> bool`"
                            ),
                            e.value_span,
                            "wrong signature",
                        ),
                        None => {
                            let help = did_you_mean(
                                n,
                                self.domain.natives.iter().map(|x| x.name.as_str()),
                            );
                            self.error_help(
                                codes::SAFETY,
                                format!("`reach`: the spec declares no native `{n}`"),
                                e.value_span,
                                "not a native of the spec",
                                help,
                            )
                        }
                    }
                }
                key @ ("margin" | "speed" | "turn" | "hand_speed" | "timeout" | "settle") => {
                    let x = match &e.value {
                        SettingValue::Number(x) if key != "timeout" && key != "settle" => Some(*x),
                        SettingValue::Seconds(x) if key == "timeout" || key == "settle" => Some(*x),
                        SettingValue::Name(n) => self.number(n),
                        _ => None,
                    };
                    let positive = key != "margin" && key != "settle";
                    match x {
                        Some(x) if x.is_finite() && (x > 0.0 || (!positive && x >= 0.0)) => {
                            match key {
                                "margin" => s.margin = x,
                                "speed" => s.speed = x,
                                "turn" => s.turn = x,
                                "hand_speed" => s.hand_speed = x,
                                "timeout" => s.timeout = x,
                                _ => s.settle = x,
                            }
                        }
                        _ => self.error(
                            codes::SAFETY,
                            if key == "timeout" || key == "settle" {
                                format!("`{key}` must be a duration such as `30s`")
                            } else {
                                format!(
                                    "`{key}` must be a {} number or a constant holding one",
                                    if positive { "positive" } else { "non-negative" }
                                )
                            },
                            e.value_span,
                            "invalid value",
                        ),
                    }
                }
                _ => {
                    let help = did_you_mean(key, SAFETY_KEYS.iter().copied());
                    self.error_help(
                        codes::SAFETY,
                        format!(
                            "unknown safety setting `{key}` (one of {})",
                            SAFETY_KEYS.join(", ")
                        ),
                        e.key.span,
                        "unknown key",
                        help,
                    );
                }
            }
        }
        s
    }

    fn number(&self, name: &str) -> Option<f64> {
        self.domain.constants.iter().find_map(|(n, v)| match v {
            Value::Num(x) if n == name => Some(*x),
            _ => None,
        })
    }

    /// The corners of constant `name`, counter-clockwise about their centre, when it holds at
    /// least three finite points.
    fn polygon(&self, name: &str) -> Option<Vec<[f64; 2]>> {
        let c = self.domain.constants.iter().find_map(|(n, v)| match v {
            Value::Vec(c) if n == name && c.len() >= 6 && c.len() % 2 == 0 => Some(c.clone()),
            _ => None,
        })?;
        if !c.iter().all(|x| x.is_finite()) {
            return None;
        }
        let mut pts: Vec<[f64; 2]> = c.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
        counter_clockwise(&mut pts);
        Some(pts)
    }

    fn skills(&mut self, f: &ast::RobotFile, robot_type: TypeId) -> Vec<Vec<Skill>> {
        let mut out: Vec<Option<Vec<Skill>>> = vec![None; self.domain.controllers.len()];
        for line in &f.skills {
            let Some(c) = self.domain.controller_id(&line.controller.name) else {
                let help = did_you_mean(
                    &line.controller.name,
                    self.domain.controllers.iter().map(|c| c.name.as_str()),
                );
                self.error_help(
                    codes::UNKNOWN_CONTROLLER,
                    format!("the domain has no controller `{}`", line.controller.name),
                    line.controller.span,
                    "not a controller",
                    help,
                );
                continue;
            };
            if out[c].is_some() {
                self.error(
                    codes::DUPLICATE,
                    format!("`{}` is mapped twice", line.controller.name),
                    line.controller.span,
                    "again here",
                );
                continue;
            }
            let want = self.domain.controllers[c].args.len();
            if line.params.len() != want {
                self.error(
                    codes::CONTROLLER_ARITY,
                    format!(
                        "`{}` takes {want} object argument(s), the line names {}",
                        line.controller.name,
                        line.params.len()
                    ),
                    line.controller.span,
                    "wrong number of arguments",
                );
                continue;
            }
            let skills = line
                .skills
                .iter()
                .filter_map(|s| self.skill(c, line, s, robot_type))
                .collect();
            out[c] = Some(skills);
        }
        let mut skills = Vec::new();
        for (c, s) in out.into_iter().enumerate() {
            match s {
                Some(s) => skills.push(s),
                None => {
                    let name = &self.domain.controllers[c].name;
                    if !f.skills.iter().any(|l| &l.controller.name == name) {
                        // The `skills` keyword, not the whole block.
                        let span = f
                            .skills_spans
                            .first()
                            .map(|s| Span::new(s.start, s.start + "skills".len()))
                            .unwrap_or(f.name.span);
                        self.error(
                            codes::UNMAPPED,
                            format!("controller `{name}` has no skills on this robot"),
                            span,
                            "add a line for it here",
                        );
                    }
                    skills.push(Vec::new());
                }
            }
        }
        skills
    }

    fn skill(
        &mut self,
        c: CtrlId,
        line: &ast::SkillMap,
        s: &ast::SkillCall,
        robot_type: TypeId,
    ) -> Option<Skill> {
        let Some(&(_, arity)) = SKILLS.iter().find(|(n, _)| *n == s.name.name) else {
            let help = did_you_mean(&s.name.name, SKILLS.iter().map(|(n, _)| *n));
            self.error_help(
                codes::UNKNOWN_SKILL,
                format!(
                    "unknown skill `{}` (one of {})",
                    s.name.name,
                    SKILLS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                s.name.span,
                "not a skill",
                help,
            );
            return None;
        };
        if s.args.len() != arity {
            self.error(
                codes::SKILL_ARGUMENTS,
                format!(
                    "`{}` takes {} ({}), got {}",
                    s.name.name,
                    if arity == 1 {
                        "1 argument"
                    } else {
                        "2 arguments"
                    },
                    if arity == 1 {
                        "the robot"
                    } else {
                        "the robot and an object"
                    },
                    s.args.len()
                ),
                s.span,
                "wrong number of arguments",
            );
            return None;
        }
        let mut idx = Vec::new();
        for a in &s.args {
            match line.params.iter().position(|p| p.name == a.name) {
                Some(i) => idx.push(i),
                None => {
                    self.error(
                        codes::SKILL_ARGUMENTS,
                        format!("`{}` is not an argument of this line", a.name),
                        a.span,
                        "unbound name",
                    );
                    return None;
                }
            }
        }
        let ctrl = &self.domain.controllers[c];
        let robot = idx[0];
        if ctrl.args[robot].1 != robot_type {
            self.error(
                codes::SKILL_ARGUMENTS,
                format!(
                    "the first argument of `{}` must be the robot (a `{}`); `{}` is a `{}`",
                    s.name.name,
                    self.domain.types[robot_type].name,
                    s.args[0].name,
                    self.domain.types[ctrl.args[robot].1].name
                ),
                s.args[0].span,
                "not the robot",
            );
            return None;
        }
        if arity == 1 {
            return Some(match s.name.name.as_str() {
                "navigate" => Skill::Navigate { robot },
                "move_hand" => Skill::MoveHand { robot },
                "stow" => Skill::Stow { robot },
                _ => Skill::Gripper { robot },
            });
        }
        let object = idx[1];
        let t = &self.domain.types[ctrl.args[object].1];
        let has_pose = t.features.iter().any(|x| x.kind == FeatureKind::Pose3);
        if !has_pose && s.name.name != "capture" {
            self.error(
                codes::SKILL_ARGUMENTS,
                format!(
                    "`{}` moves an object by its pose, and type `{}` has no `pose3` feature",
                    s.name.name, t.name
                ),
                s.args[1].span,
                "no pose to move",
            );
            return None;
        }
        Some(match s.name.name.as_str() {
            "grasp" => Skill::Grasp { robot, object },
            "release" => Skill::Release { robot, object },
            _ => Skill::Capture { robot, object },
        })
    }
}

fn identity() -> Value {
    Value::Pose3([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
}

/// Sorts the corners of a convex polygon counter-clockwise about their centre, whatever order
/// a spec's constant lists them in.
pub(crate) fn counter_clockwise(pts: &mut [[f64; 2]]) {
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    pts.sort_by(|a, b| {
        (a[1] - cy)
            .atan2(a[0] - cx)
            .total_cmp(&(b[1] - cy).atan2(b[0] - cx))
    });
}

/// Whether `p` lies at least `margin` inside the convex polygon `corners` (counter-clockwise).
pub fn inside(corners: &[[f64; 2]], p: [f64; 2], margin: f64) -> bool {
    let n = corners.len();
    (0..n).all(|i| {
        let a = corners[i];
        let b = corners[(i + 1) % n];
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = (ex * ex + ey * ey).sqrt();
        // The signed distance of p to the edge's line, positive on the inner (left) side.
        len > 0.0 && (ex * (p[1] - a[1]) - ey * (p[0] - a[0])) / len >= margin
    })
}
