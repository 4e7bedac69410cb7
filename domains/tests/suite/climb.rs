//! What Climb-Measure and Climb-Transport share, checked in both: the walks, the hand view, the
//! stair pick and the generated layout, table-driven over [`BOTH`] with the hands each domain's
//! guards accept and refuse.

use crate::common::climb::*;
use crate::common::*;
use nalgebra::Vector3;

/// HandViewObject: the hand goes to `hand_view(t, d, theta, phi)` (d from the target at
/// elevation theta and azimuth phi, looking at it) exactly when the arm's IK reaches that pose
/// from the body, from every hand the domain lets view (Transport's holding a target too, whose
/// stale pose is used); only the hand changes. The domain's stopping hand (Measure: a closed
/// gripper; Transport: a stair in it) makes it a no-op even in reach.
#[test]
fn hand_view_goes_wherever_the_arm_reaches() {
    for c in BOTH {
        let (d, s) = c.scene();
        let m = before_target0(&d, &s);
        let froms = (c.free_hands)(&d, &m);
        let t = pose_of(&d, &m, "target0", "pose");
        let centre = t.translation.vector;
        let (mut reached, mut refused) = (0, 0);
        for dist in [0.15f64, 0.25, 0.35] {
            for theta in [-1.2f64, -0.6, 0.0, 0.6, 1.2] {
                for k in -4..4 {
                    let phi = k as f64 * PI / 4.0;
                    let dir = Vector3::new(
                        theta.cos() * phi.cos(),
                        theta.cos() * phi.sin(),
                        theta.sin(),
                    );
                    let want = look_at(centre + dist * dir, centre, t.rotation * Vector3::z());
                    let ik = ivntr_domains::spot_arm::reachable(&body(&d, &m), &want);
                    for from in &froms {
                        let params = [dist, theta, phi];
                        let r = run(&d, from, "HandViewObject", &[R, "target0"], &params);
                        assert_eq!(r.applied, ik, "{}: {params:?}", c.name);
                        if r.applied {
                            assert!(same_pose(&pose_of(&d, &r.state, R, "hand"), &want, 1e-9));
                            assert_changes_only(&d, from, &r.state, &[(R, "hand", 7)]);
                        } else {
                            assert_eq!(r.state.data, from.data);
                        }
                    }
                    if ik {
                        reached += 1;
                    } else {
                        refused += 1;
                    }
                }
            }
        }
        // Some of these views are out of the arm's reach and some in it, so the guard is
        // exercised both ways.
        assert!(
            reached > 0 && refused > 0,
            "{}: {reached} reached, {refused} refused",
            c.name
        );
        let (stopped, why) = (c.stopping_hand)(&d, &m);
        assert_noop(
            &d,
            &stopped,
            "HandViewObject",
            &[R, "target0"],
            &[0.25, 0.0, 0.0],
            why,
        );
    }
}

/// MoveToHandViewObject and MoveToReachObject: the body walks to its object's position plus
/// (dx, dy), facing the object turned by dyaw, on the ground, within the noise; the hand keeps
/// its pose relative to the body; only the body and hand change, so Transport's held target
/// stays held. The domain's stopping hand makes both no-ops.
#[test]
fn walks_to_view_and_reach_go_relative_to_their_object() {
    let (dx, dy, dyaw): (f64, f64, f64) = (0.5, -0.7, 0.2);
    let face = (-dy).atan2(-dx) + dyaw;
    for c in BOTH {
        let (d, s) = c.scene();
        let [[x0, y0, _], [x1, y1, _]] = [c.target0, c.target1];
        for (ctrl, obj, [x, y]) in [
            ("MoveToHandViewObject", "target0", [x0, y0]),
            ("MoveToHandViewObject", "target1", [x1, y1]),
            ("MoveToReachObject", "stair0", [3.0, 0.0]),
        ] {
            let call: Call = (ctrl, &[R, obj], &[dx, dy, dyaw]);
            for from in (c.free_hands)(&d, &s) {
                for seed in SEEDS {
                    assert_walk_carries_hand(&d, &from, call, seed, ([x + dx, y + dy], face), &[]);
                }
            }
            let (stopped, why) = (c.stopping_hand)(&d, &s);
            assert_refused(&d, &stopped, call, why);
        }
    }
}

/// PickObjectFromTop: from a reachable stair with an empty hand, the arm goes to the holding
/// joints, the gripper closes, the stair is held 0.2 m below the hand facing away from the
/// body; the body does not move and no noise is drawn. A no-op with the hand closed on
/// something else, or when the stair is not reachable: too far, faced 30° off, or lifted off
/// the ground.
#[test]
fn pick_from_top_needs_an_empty_hand_and_a_reachable_stair() {
    let pick = "PickObjectFromTop";
    let args = [R, "stair0"];
    for c in BOTH {
        let (d, s) = c.scene();
        let at = at_stair0(&d, &s);
        let p = run(&d, &at, pick, &args, &[]);
        assert!(p.applied, "{}", c.name);
        assert_eq!(
            p.state.data,
            run_seeded(&d, &at, pick, &args, &[], 7).state.data,
            "a pick draws no noise"
        );
        assert_hand_at_joints(&d, &p.state, &HOLD);
        assert_eq!(get(&d, &p.state, R, "gripper_open"), 0.0);
        assert_eq!(get(&d, &p.state, "stair0", "held"), 1.0);
        assert_stair0_below_hand(&d, &p.state);
        assert_changes_only(
            &d,
            &at,
            &p.state,
            &[
                (R, "hand", 7),
                (R, "gripper_open", 1),
                ("stair0", "held", 1),
                ("stair0", "pose", 7),
            ],
        );
        assert_facts(
            &d,
            &p.state,
            &[(c.holding, &args, true), ("Reachable", &args, false)],
        );

        let turned = run(&d, &s, "MoveToReachObject", &args, &[0.75, 0.0, PI / 6.0]);
        // Lifted 0.1 m, its top is above Reachable's ground band (0.3 m above the ground).
        let mut lifted = at.clone();
        let high = pose3(3.0, 0.0, STAIR_Z + 0.1, 0.0, 0.0);
        set_floats(&d, &mut lifted, "stair0", "pose", &high);
        for (from, why) in [
            (c.closed_hand)(&d, &at),
            (s, "the stair is 3.6 m away"),
            (turned.state, "the body faces 30° off the stair"),
            (lifted, "the stair is off the ground"),
        ] {
            assert_noop(&d, &from, pick, &args, &[], why);
        }
    }
}

/// Generated tasks (20 of each distribution): one stair at most in training and one or two in
/// testing, each stair's target high and applied to it, the other targets low and viewable
/// directly, the robot clear of the stairs with no target in view.
#[test]
fn tasks_have_high_targets_for_their_stairs() {
    for (c, seed) in [(&MEASURE, 3), (&TRANSPORT, 4)] {
        let d = domain(c.name);
        for (dist, t) in c.tasks(&d, seed) {
            c.assert_task_layout(&d, dist, &t);
        }
    }
}
