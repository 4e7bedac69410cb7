//! The two Climb domains' shared test fixture: the hand-built scene (a robot, a low and a high
//! target, one or two stairs), the spec constants the tests check against, and the assertions
//! their tests repeat. What differs between Climb-Measure and Climb-Transport is one [`Climb`]
//! row per domain, so a test can run over [`BOTH`].

use super::*;
use ivntr_compiler::builtins::wrap_angle;
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::state::{State, Task};
use ivntr_compiler::taskgen::generate;
pub use std::f64::consts::PI;

/// The robot of every scene.
pub const R: &str = "robot0";
/// The specs' `GROUND_Z`.
pub const GROUND_Z: f64 = -0.55;
/// The specs' `BODY_Z`: the body's height standing on the ground.
pub const BODY_Z: f64 = -0.05;
/// A 0.25 m stair's pose height on the ground (its pose is the centre of its top face).
pub const STAIR_Z: f64 = GROUND_Z + 0.25;
/// The arm's stowed joint angles.
pub const STOW: [f64; 6] = [0.0, -3.0, 3.0, 0.0, 0.0, 0.0];
/// The arm's joint angles while holding a stair.
pub const HOLD: [f64; 6] = [0.0, -1.8, 1.8, 0.0, 0.0, 0.0];
/// The moves' translation noise bound (metres).
pub const TRANS_NOISE: f64 = 0.02;
/// The moves' yaw noise bound (radians).
pub const ANGLE_NOISE: f64 = 0.03;
/// The seeds a noisy step is tried with.
pub const SEEDS: std::ops::Range<u64> = 0..20;

/// One step to take: a controller, its arguments and its parameters.
pub type Call<'a> = (&'a str, &'a [&'a str], &'a [f64]);

/// A predicate, its arguments and whether it should hold.
pub type Fact<'a> = (&'a str, &'a [&'a str], bool);

/// The arguments of the steps that bring stair0 to target1 and climb it there.
pub const STAIR0_TO_TARGET1: [&str; 3] = [R, "stair0", "target1"];

/// Climbing stair0 to view target1.
pub const CLIMB: Call = ("MoveToOnStairsHandViewObject", &STAIR0_TO_TARGET1, &[]);

/// What putting stair0 down in front of target1 leaves in both domains (their MoveToPlace
/// oracles' add effects): the hand empty, the stair in reach and near the target.
pub const STAIR0_PUT_BEFORE_TARGET1: [Fact; 3] = [
    ("HandEmpty", &[R], true),
    ("Reachable", &[R, "stair0"], true),
    ("Near", &["stair0", "target1"], true),
];

/// What the two Climb domains' fixtures and guards differ in.
pub struct Climb {
    /// The bundled domain's name.
    pub name: &'static str,
    /// target0's position: low, viewed from the ground, applied to no stair.
    pub target0: [f64; 3],
    /// target1's position: high, out of the arm's reach from the ground, applied to stair0.
    pub target1: [f64; 3],
    /// The predicate that says the robot holds a stair.
    pub holding: &'static str,
    /// Generated low targets' height above the ground, `[lo, hi]`.
    pub low_z: [f64; 2],
    /// The hand closed on something other than a stair, and why that is not an empty hand.
    pub closed_hand: fn(&Domain, &State) -> (State, &'static str),
    /// Hands the walks and hand views accept: every one of them must be tried.
    pub free_hands: fn(&Domain, &State) -> Vec<State>,
    /// A hand that walks, hand views and away moves refuse, and why.
    pub stopping_hand: fn(&Domain, &State) -> (State, &'static str),
}

/// Climb-Measure: every move needs an empty hand (effects cannot move an unnamed held stair).
pub const MEASURE: Climb = Climb {
    name: "climb-measure",
    target0: [1.0, 1.0, 0.55],
    target1: [1.0, 3.0, 1.0],
    holding: "Holding",
    low_z: [1.0, 1.2],
    closed_hand: |d, s| (closed(d, s), "the hand is not empty"),
    free_hands: |_, s| vec![s.clone()],
    stopping_hand: |d, s| (closed(d, s), "the hand is not empty"),
};

/// Climb-Transport: moves may carry a grasped target, but no stair.
pub const TRANSPORT: Climb = Climb {
    name: "climb-transport",
    target0: [1.0, 1.0, 0.1],
    target1: [1.0, 3.5, 1.0],
    holding: "HoldingStair",
    low_z: [0.5, 0.7],
    closed_hand: |d, s| (holding_target0(d, s), "the hand holds target0"),
    free_hands: |d, s| vec![s.clone(), holding_target0(d, s)],
    stopping_hand: |d, s| (TRANSPORT.holding_stair(d, s, "stair0"), "a stair is held"),
};

/// Both domains, for the tests of what they share.
pub const BOTH: [&Climb; 2] = [&MEASURE, &TRANSPORT];

impl Climb {
    /// `scene_with_stairs(1)`.
    pub fn scene(&self) -> (Domain, State) {
        self.scene_with_stairs(1)
    }

    /// The robot at (0, -2) facing +x with its hand stowed ahead, its calibration (Measure) or
    /// grasp (Transport) target target0; target0 and target1 at the row's positions facing +x;
    /// stair0 on the ground at (3, 0), its x-axis along +x; with `stairs` = 2 also stair1,
    /// applied to no target, on the ground at (-1.5, 4).
    pub fn scene_with_stairs(&self, stairs: usize) -> (Domain, State) {
        assert!((1..=2).contains(&stairs), "the scene has one or two stairs");
        let d = domain(self.name);
        let [x0, y0, z0] = self.target0;
        let [x1, y1, z1] = self.target1;
        let placed = [
            Placed {
                name: R,
                poses: &[
                    ("body", pose3(0.0, -2.0, BODY_Z, 0.0, 0.0)),
                    ("hand", pose3(0.55, -2.0, 0.26, 0.0, 0.0)),
                ],
                features: &[("gripper_open", 1.0), ("calibration_obj_id", 0.0)],
            },
            Placed {
                name: "target0",
                poses: &[("pose", pose3(x0, y0, z0, 0.0, 0.0))],
                features: &[("object_id", 0.0), ("stair_id", -1.0)],
            },
            Placed {
                name: "target1",
                poses: &[("pose", pose3(x1, y1, z1, 0.0, 0.0))],
                features: &[("object_id", 1.0), ("stair_id", 0.0)],
            },
            Placed {
                name: "stair0",
                poses: &[("pose", pose3(3.0, 0.0, STAIR_Z, 0.0, 0.0))],
                features: &[("object_id", 0.0), ("height", 0.25)],
            },
            Placed {
                name: "stair1",
                poses: &[("pose", pose3(-1.5, 4.0, STAIR_Z, 0.0, 0.0))],
                features: &[("object_id", 1.0), ("height", 0.25)],
            },
        ];
        let s = scene_of(
            &d,
            &[("robot", 1), ("target", 2), ("stair", stairs)],
            &placed[..3 + stairs],
        );
        (d, s)
    }

    /// `s` with `stair` in the hand (held, gripper closed), wherever it stands.
    pub fn holding_stair(&self, d: &Domain, s: &State, stair: &str) -> State {
        let mut s = s.clone();
        set(d, &mut s, stair, &[("held", 1.0)]);
        set(d, &mut s, R, &[("gripper_open", 0.0)]);
        assert!(holds(d, &s, self.holding, &[R, stair]), "{}", self.name);
        s
    }

    /// `at_stair0` and a pick: stair0 in the hand.
    pub fn picked_stair0(&self, d: &Domain, s: &State) -> State {
        let pick: Call = ("PickObjectFromTop", &[R, "stair0"], &[]);
        let held = [(self.holding, &[R, "stair0"][..], true)];
        assert_step(d, &at_stair0(d, s), pick, &held)
    }

    /// Where stair0 goes when carried 1.4 m in front of target1 and put down 0.8 m ahead: 0.6 m
    /// in front of target1, its x-axis along +x.
    pub fn before_target1(&self) -> [f64; 2] {
        [self.target1[0] + 0.6, self.target1[1]]
    }

    /// `s` with stair0 on the ground 0.6 m in front of target1, its x-axis along +x (where
    /// carrying it 1.4 m in front of the target and putting it down puts it): Near holds.
    pub fn stair0_before_target1(&self, d: &Domain, s: &State) -> State {
        let [x, y] = self.before_target1();
        let mut s = s.clone();
        set_floats(d, &mut s, "stair0", "pose", &pose3(x, y, STAIR_Z, 0.0, 0.0));
        assert!(
            holds(d, &s, "Near", &["stair0", "target1"]),
            "{}",
            self.name
        );
        s
    }

    /// 20 generated tasks of each distribution from `seed`.
    pub fn tasks(&self, d: &Domain, seed: u64) -> Vec<(Dist, Task)> {
        [Dist::Train, Dist::Test]
            .into_iter()
            .flat_map(|dist| {
                generate(d, dist, 20, seed)
                    .unwrap()
                    .into_iter()
                    .map(move |t| (dist, t))
            })
            .collect()
    }

    /// Asserts the layout both specs draw: a train task has at most one stair, a test task one or
    /// two; the first `stairs` targets are high and each is its stair's, the rest are low and
    /// viewable directly; the robot starts clear of the stairs with no target in view.
    pub fn assert_task_layout(&self, d: &Domain, dist: Dist, t: &Task) {
        let names = &t.init.objects.names;
        let stairs = names.iter().filter(|n| n.starts_with("stair")).count();
        let (lo, hi) = if dist == Dist::Train { (0, 1) } else { (1, 2) };
        assert!(
            (lo..=hi).contains(&stairs),
            "{stairs} stairs in a {dist:?} task"
        );
        assert!(holds(d, &t.init, "SurroundingClear", &[R]));
        assert!(holds(d, &t.init, "ViewClear", &[R]));
        for i in 0..2 {
            let tn = format!("target{i}");
            let z = get_floats(d, &t.init, &tn, "pose", 7)[2];
            if i < stairs {
                assert!((GROUND_Z + 1.5..=GROUND_Z + 1.75).contains(&z), "high: {z}");
                let stair = format!("stair{i}");
                assert!(holds(d, &t.init, "AppliedTo", &[&stair, &tn]));
                assert!(!holds(d, &t.init, "DirectViewable", &[&tn]));
            } else {
                let [lo, hi] = self.low_z;
                assert!((GROUND_Z + lo..=GROUND_Z + hi).contains(&z), "low: {z}");
                assert!(holds(d, &t.init, "DirectViewable", &[&tn]));
            }
        }
    }
}

/// `s` with the gripper closed on nothing.
pub fn closed(d: &Domain, s: &State) -> State {
    let mut s = s.clone();
    set(d, &mut s, R, &[("gripper_open", 0.0)]);
    s
}

/// Climb-Transport's `s` with target0 in the hand (held, gripper closed), as after a Grasp.
pub fn holding_target0(d: &Domain, s: &State) -> State {
    let mut s = closed(d, s);
    set(d, &mut s, "target0", &[("held", 1.0)]);
    assert!(holds(d, &s, "HoldingTgt", &[R, "target0"]));
    s
}

/// A pose3 feature as an isometry.
pub fn pose_of(d: &Domain, s: &State, o: &str, f: &str) -> nalgebra::Isometry3<f64> {
    iso(&get_floats(d, s, o, f, 7))
}

/// The robot's body pose.
pub fn body(d: &Domain, s: &State) -> nalgebra::Isometry3<f64> {
    pose_of(d, s, R, "body")
}

/// The hand relative to the body (what a move that "carries the hand" keeps).
pub fn hand_in_body(d: &Domain, s: &State) -> nalgebra::Isometry3<f64> {
    body(d, s).inverse() * pose_of(d, s, R, "hand")
}

/// Asserts each `(predicate, arguments, expected)`: the facts a step must leave, as a table.
pub fn assert_facts(d: &Domain, s: &State, facts: &[Fact]) {
    for (pred, args, want) in facts {
        assert_eq!(holds(d, s, pred, args), *want, "{pred}{args:?}");
    }
}

/// Asserts the body stands at `xy` facing `yaw`, both within the move noise, at height `z`.
pub fn assert_body_at(d: &Domain, s: &State, xy: [f64; 2], yaw: f64, z: f64) {
    let b = get_floats(d, s, R, "body", 7);
    let off = (b[0] - xy[0]).hypot(b[1] - xy[1]);
    assert!(off <= TRANS_NOISE + 1e-9, "body {off} m from {xy:?}");
    let turn = wrap_angle(yaw_of(&b) - yaw);
    assert!(turn.abs() <= ANGLE_NOISE + 1e-9, "body yaw off by {turn}");
    assert!((b[2] - z).abs() < 1e-12, "body at height {}, not {z}", b[2]);
}

/// Asserts the hand is at the arm's forward kinematics for joint angles `q` from the body.
pub fn assert_hand_at_joints(d: &Domain, s: &State, q: &[f64; 6]) {
    let want = ivntr_domains::spot_arm::hand_in_world(&body(d, s), q);
    assert!(same_pose(&pose_of(d, s, R, "hand"), &want, 1e-9), "hand");
}

/// `assert_noop` for a [`Call`].
pub fn assert_refused(d: &Domain, s: &State, (ctrl, args, params): Call, why: &str) {
    assert_noop(d, s, ctrl, args, params, why);
}

/// Runs `call` from `s`, asserts that it applied and left `facts`, and returns the state it
/// reaches.
pub fn assert_step(d: &Domain, s: &State, (ctrl, args, params): Call, facts: &[Fact]) -> State {
    let r = run(d, s, ctrl, args, params);
    assert!(r.applied, "{ctrl}{args:?}");
    assert_facts(d, &r.state, facts);
    r.state
}

/// The robot 0.9 m in front of target0, facing it: its view pose is in the arm's reach.
pub fn before_target0(d: &Domain, s: &State) -> State {
    let view: Call = ("MoveToHandViewObject", &[R, "target0"], &[0.9, 0.0, 0.0]);
    assert_step(d, s, view, &[("ViewableArm", &[R, "target0"], true)])
}

/// `before_target0`, its hand viewing target0 from 0.25 m.
pub fn seeing_target0(d: &Domain, s: &State) -> State {
    let look: Call = ("HandViewObject", &[R, "target0"], &[0.25, 0.0, 0.0]);
    assert_step(
        d,
        &before_target0(d, s),
        look,
        &[("HandSees", &[R, "target0"], true)],
    )
}

/// The robot 0.75 m along stair0's x-axis, facing it: where a pick reaches it.
pub fn at_stair0(d: &Domain, s: &State) -> State {
    let m = run(d, s, "MoveToReachObject", &[R, "stair0"], &[0.75, 0.0, 0.0]);
    assert!(holds(d, &m.state, "Reachable", &[R, "stair0"]));
    m.state
}

/// Asserts `call` from `from` with `seed` walks the body to `xy` facing `yaw` on the ground
/// (within the noise), carrying the hand along, and changes nothing but the body, the hand and
/// `also`; returns the state it reaches.
pub fn assert_walk_carries_hand(
    d: &Domain,
    from: &State,
    (ctrl, args, params): Call,
    seed: u64,
    (xy, yaw): ([f64; 2], f64),
    also: &[(&str, &str, usize)],
) -> State {
    let r = run_seeded(d, from, ctrl, args, params, seed);
    assert!(r.applied, "{ctrl}");
    assert_body_at(d, &r.state, xy, yaw, BODY_Z);
    assert!(same_pose(
        &hand_in_body(d, &r.state),
        &hand_in_body(d, from),
        1e-9
    ));
    let mut changed = vec![(R, "body", 7), (R, "hand", 7)];
    changed.extend_from_slice(also);
    assert_changes_only(d, from, &r.state, &changed);
    r.state
}

/// Asserts stair0 is where a held stair goes: 0.2 m below the hand, facing away from the body.
pub fn assert_stair0_below_hand(d: &Domain, s: &State) {
    let hand = get_floats(d, s, R, "hand", 7);
    let sp = get_floats(d, s, "stair0", "pose", 7);
    assert!((sp[0] - hand[0]).abs() < 1e-12 && (sp[1] - hand[1]).abs() < 1e-12);
    assert!(
        (sp[2] - (hand[2] - 0.2)).abs() < 1e-12,
        "0.2 m below the hand"
    );
    let turn = wrap_angle(yaw_of(&sp) - yaw_of(&get_floats(d, s, R, "body", 7)) - PI);
    assert!(turn.abs() < 1e-9, "the stair faces away from the body");
}

/// Asserts stair0 was just put down: 0.8 m ahead of the body and facing it (within the noise),
/// on the ground, unheld, with the gripper open and the arm stowed.
pub fn assert_stair0_put_down_ahead(d: &Domain, s: &State) {
    let b = get_floats(d, s, R, "body", 7);
    let yaw = yaw_of(&b);
    let sp = get_floats(d, s, "stair0", "pose", 7);
    let off = (sp[0] - (b[0] + 0.8 * yaw.cos())).hypot(sp[1] - (b[1] + 0.8 * yaw.sin()));
    assert!(off <= TRANS_NOISE + 1e-9, "{off} m from 0.8 m ahead");
    let turn = wrap_angle(yaw_of(&sp) - yaw - PI);
    assert!(
        turn.abs() <= ANGLE_NOISE + 1e-9,
        "facing the body, off by {turn}"
    );
    assert!((sp[2] - STAIR_Z).abs() < 1e-12, "on the ground");
    assert_eq!(get(d, s, "stair0", "held"), 0.0);
    assert_eq!(get(d, s, R, "gripper_open"), 1.0);
    assert_hand_at_joints(d, s, &STOW);
}

/// Asserts MoveToOnStairsHandViewObject(stair0, target1) from `from`, for every seed, puts the
/// body on the stair (0.5 m above its top centre, facing back along its x-axis, within the
/// noise) with the hand stowed, changes only the body and hand, and brings target1 into the
/// arm's reach.
pub fn assert_climbs_onto_stair0(d: &Domain, from: &State) {
    let sp = get_floats(d, from, "stair0", "pose", 7);
    let (climb, args, params) = CLIMB;
    for seed in SEEDS {
        let up = run_seeded(d, from, climb, args, params, seed);
        assert!(up.applied);
        assert_body_at(d, &up.state, [sp[0], sp[1]], yaw_of(&sp) + PI, sp[2] + 0.5);
        assert_hand_at_joints(d, &up.state, &STOW);
        assert_changes_only(d, from, &up.state, &[(R, "body", 7), (R, "hand", 7)]);
        assert_facts(
            d,
            &up.state,
            &[
                ("OnStair", &[R, "stair0"], true),
                ("OnGround", &[R], false),
                ("ViewableArm", &[R, "target1"], true),
            ],
        );
    }
}

/// Asserts the climb needs the stair applied to the target: with target1 wanting a stair with id
/// 1, stair0 is still near it but `ready` cannot climb it.
pub fn assert_climb_needs_stair0_applied(d: &Domain, ready: &State) {
    let mut other = ready.clone();
    set(d, &mut other, "target1", &[("stair_id", 1.0)]);
    assert!(holds(d, &other, "Near", &["stair0", "target1"]));
    assert_refused(d, &other, CLIMB, "stair0 is not applied to target1");
}

/// Asserts the away move `call` from `from`, for every seed, puts the body at `xy` facing `yaw`
/// on the ground (within the noise) with the hand stowed, changes only the body and hand, and
/// leaves `facts`.
pub fn assert_walks_away(
    d: &Domain,
    from: &State,
    (ctrl, args, params): Call,
    (xy, yaw): ([f64; 2], f64),
    facts: &[Fact],
) {
    for seed in SEEDS {
        let r = run_seeded(d, from, ctrl, args, params, seed);
        assert!(r.applied, "{ctrl}");
        assert_body_at(d, &r.state, xy, yaw, BODY_Z);
        assert_hand_at_joints(d, &r.state, &STOW);
        assert_changes_only(d, from, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
        assert_facts(d, &r.state, facts);
    }
}

/// Asserts `call` draws its noise from the step's seed: `seed` twice gives one state, `seed + 1`
/// another.
pub fn assert_noise_follows_the_seed(d: &Domain, s: &State, (ctrl, args, params): Call, seed: u64) {
    let with = |seed| run_seeded(d, s, ctrl, args, params, seed).state.data;
    assert_eq!(with(seed), with(seed), "{ctrl}: one seed, one outcome");
    assert_ne!(
        with(seed),
        with(seed + 1),
        "{ctrl}: another seed, other noise"
    );
}
