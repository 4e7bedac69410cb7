//! Kinematics of the Spot arm: the 6-DoF Denavit–Hartenberg model of the reference
//! (`SpotArmFK`), forward kinematics and a bounded inverse.
//!
//! Facts (shared reference, ivntr-reference §3.4): DH rows `[θ offset, d, a, α]`, joint limits,
//! the body→arm-base translation and the wrist→hand transform. Each DH link is
//! `Rz(q + θ) · Tz(d) · Tx(a) · Rx(α)`.
//!
//! The reference solves IK with scipy's SLSQP from two initial guesses and calls it a success
//! when ‖Δp‖ + ‖ΔR‖_F < 1e-2. We keep the guesses and the acceptance test but solve with damped
//! least squares (Levenberg–Marquardt on the geometric Jacobian) with the joints projected onto
//! their limits after every step and a trust region on the step: deterministic and
//! allocation-free, where SLSQP is slow and one of the reference's sources of nondeterminism
//! (its §6, item 16). A pose out of the arm's range is rejected in nanoseconds, a reachable one
//! solved in tens of microseconds, and an in-range unreachable one (every start fails) takes
//! some hundreds (`ik_timing` below prints the figures).

use nalgebra::{Isometry3, Matrix6, Rotation3, Translation3, UnitQuaternion, Vector3, Vector6};
use std::f64::consts::{FRAC_PI_2, PI};

/// Number of arm joints.
pub const JOINTS: usize = 6;

/// DH rows `[θ offset, d, a, α]`, shoulder to wrist.
const DH: [[f64; 4]; JOINTS] = [
    [0.0, 0.0, 0.0, -FRAC_PI_2],
    [0.0, 0.0, 0.3385, 0.0],
    [-FRAC_PI_2, 0.0, 0.073, -FRAC_PI_2],
    [-PI, 0.4033, 0.0, -FRAC_PI_2],
    [PI, 0.0, 0.0, -FRAC_PI_2],
    [FRAC_PI_2, 0.11745, 0.0, FRAC_PI_2],
];

/// Joint limits `(lo, hi)` in radians.
pub const LIMITS: [(f64, f64); JOINTS] = [
    (-5.0 * PI / 6.0, PI),
    (-PI, PI / 6.0),
    (0.0, PI),
    (-8.0 * PI / 9.0, 8.0 * PI / 9.0),
    (-7.0 * PI / 12.0, 7.0 * PI / 12.0),
    (-8.0 * PI / 9.0, 8.0 * PI / 9.0),
];

/// Success threshold on ‖Δp‖ + ‖ΔR‖_F, as in the reference.
pub const IK_TOLERANCE: f64 = 1e-2;

/// An upper bound on the hand's distance from the arm base: the sum of every link's length
/// (triangle inequality over the chain), the wrist-to-hand offset included.
const MAX_REACH: f64 = 0.3385 + 0.073 + 0.4033 + 0.11745 + 0.07557;

/// The longest joint step of one iteration, in radians.
const MAX_STEP: f64 = 1.0;

/// Steps over which a descent must gain 10% of its error to go on.
const STALL_WINDOW: usize = 10;

/// Iterations per initial guess. Converging solves take 5–20; the cap bounds unreachable poses.
const MAX_ITERS: usize = 100;

/// Elbow postures `(shoulder pitch, elbow)` to start from: the reference's two (folded, then
/// stretched, which is singular and so the worse start), then two in between.
const ELBOWS: [(f64, f64); 4] = [
    (-3.0 * PI / 4.0, 3.0 * PI / 4.0),
    (0.0, 0.0),
    (-PI / 4.0, PI / 2.0),
    (-PI / 2.0, PI / 4.0),
];

fn body_to_base() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.292, 0.0, 0.188),
        UnitQuaternion::identity(),
    )
}

fn wrist_to_hand() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.0, 0.07557, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, FRAC_PI_2),
    )
}

fn link(i: usize, q: f64) -> Isometry3<f64> {
    let [theta, d, a, alpha] = DH[i];
    let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q + theta);
    let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), alpha);
    Isometry3::from_parts(Translation3::identity(), rz)
        * Isometry3::from_parts(Translation3::new(a, 0.0, d), UnitQuaternion::identity())
        * Isometry3::from_parts(Translation3::identity(), rx)
}

/// Whether every joint lies within its limits.
pub fn within_limits(q: &[f64; JOINTS]) -> bool {
    q.iter()
        .zip(LIMITS)
        .all(|(v, (lo, hi))| *v >= lo - 1e-12 && *v <= hi + 1e-12)
}

/// The hand pose in the body frame for joint angles `q` (limits are not checked).
pub fn fk(q: &[f64; JOINTS]) -> Isometry3<f64> {
    let mut t = body_to_base();
    for (i, qi) in q.iter().enumerate() {
        t *= link(i, *qi);
    }
    t * wrist_to_hand()
}

/// The hand pose and the geometric Jacobian (rows: linear, then angular velocity; both in the
/// body frame) at `q`.
fn fk_jacobian(q: &[f64; JOINTS]) -> (Isometry3<f64>, Matrix6<f64>) {
    let mut t = body_to_base();
    let mut axes = [Vector3::zeros(); JOINTS];
    let mut origins = [Vector3::zeros(); JOINTS];
    for (i, qi) in q.iter().enumerate() {
        // Joint i turns about the z-axis of the frame before its link.
        axes[i] = t.rotation * Vector3::z();
        origins[i] = t.translation.vector;
        t *= link(i, *qi);
    }
    let hand = t * wrist_to_hand();
    let p = hand.translation.vector;
    let mut j = Matrix6::zeros();
    for i in 0..JOINTS {
        let lin = axes[i].cross(&(p - origins[i]));
        for r in 0..3 {
            j[(r, i)] = lin[r];
            j[(r + 3, i)] = axes[i][r];
        }
    }
    (hand, j)
}

/// The reference's error: ‖Δp‖ + ‖ΔR‖_F.
fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> f64 {
    let dp = (a.translation.vector - b.translation.vector).norm();
    let ra = a.rotation.to_rotation_matrix();
    let rb = b.rotation.to_rotation_matrix();
    dp + (ra.matrix() - rb.matrix()).norm()
}

/// The twist that moves `current` towards `target`: position difference and rotation vector.
fn twist(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr: Rotation3<f64> = (target.rotation * current.rotation.inverse()).to_rotation_matrix();
    let w = dr.scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, w.x, w.y, w.z)
}

fn clamp_to_limits(q: &mut [f64; JOINTS]) {
    for (v, (lo, hi)) in q.iter_mut().zip(LIMITS) {
        *v = v.clamp(lo, hi);
    }
}

/// One bounded damped-least-squares descent from `q0`; the best joints and their error.
fn descend(target: &Isometry3<f64>, q0: [f64; JOINTS]) -> ([f64; JOINTS], f64) {
    let mut q = q0;
    clamp_to_limits(&mut q);
    let (mut hand, mut jac) = fk_jacobian(&q);
    let mut err = pose_error(&hand, target);
    let mut lambda = 1e-2;
    let mut window_err = err;
    for it in 0..MAX_ITERS {
        if err < IK_TOLERANCE * 0.1 {
            break;
        }
        // A descent that is converging halves its error within a few steps; one that has not
        // gained 10% over the last STALL_WINDOW steps sits in a local minimum (or the pose is
        // out of reach), and another start is the better use of time.
        if it > 0 && it % STALL_WINDOW == 0 {
            if err > 0.9 * window_err {
                break;
            }
            window_err = err;
        }
        let e = twist(&hand, target);
        let jt = jac.transpose();
        let a = jac * jt + Matrix6::identity() * (lambda * lambda);
        let Some(y) = a.cholesky().map(|c| c.solve(&e)) else {
            lambda *= 10.0;
            continue;
        };
        let mut dq = jt * y;
        // A trust region on the joints: a linearisation is good for about a radian, and longer
        // steps overshoot into the limits and get rejected.
        let longest = dq.amax();
        if longest > MAX_STEP {
            dq *= MAX_STEP / longest;
        }
        let mut trial = q;
        for (v, d) in trial.iter_mut().zip(dq.iter()) {
            *v += d;
        }
        clamp_to_limits(&mut trial);
        let (h, jn) = fk_jacobian(&trial);
        let e_new = pose_error(&h, target);
        if e_new < err {
            q = trial;
            hand = h;
            jac = jn;
            err = e_new;
            lambda = (lambda * 0.5).max(1e-4);
        } else {
            // A worse step: damp harder, which shortens it towards the gradient direction.
            lambda *= 4.0;
            if lambda > 1e2 {
                break;
            }
        }
    }
    (q, err)
}

/// Joint angles within the limits that put the hand at `target` (in the body frame), or `None`
/// when no initial guess converges below [`IK_TOLERANCE`].
pub fn ik(target: &Isometry3<f64>) -> Option<[f64; JOINTS]> {
    let t = target.translation.vector - body_to_base().translation.vector;
    // Beyond the summed link lengths no posture reaches: most poses classifiers ask about (a
    // target across the room) are rejected here without a descent.
    if t.norm() > MAX_REACH + IK_TOLERANCE {
        return None;
    }
    let azimuth = t.y.atan2(t.x);
    // The base turned towards the target first (three in four random reachable poses succeed
    // from the first start), then the reference's own guesses unturned; wrist rolls of ±π/2
    // cover what local descent cannot cross from zero roll.
    for turn in [azimuth, 0.0] {
        for roll in [0.0, FRAC_PI_2, -FRAC_PI_2] {
            for (pitch, elbow) in ELBOWS {
                let q0 = [turn, pitch, elbow, roll, 0.0, -roll];
                let (q, err) = descend(target, q0);
                if err < IK_TOLERANCE {
                    return Some(q);
                }
            }
        }
    }
    None
}

/// The hand pose in the world for a body pose in the world and joint angles `q`.
pub fn hand_in_world(body: &Isometry3<f64>, q: &[f64; JOINTS]) -> Isometry3<f64> {
    body * fk(q)
}

/// Whether the hand can reach `hand` (world) from `body` (world).
pub fn reachable(body: &Isometry3<f64>, hand: &Isometry3<f64>) -> bool {
    ik(&(body.inverse() * hand)).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_joints(rng: &mut rand_chacha::ChaCha8Rng) -> [f64; JOINTS] {
        let mut q = [0.0; JOINTS];
        for (v, (lo, hi)) in q.iter_mut().zip(LIMITS) {
            *v = rng.random_range(lo..hi);
        }
        q
    }

    #[test]
    fn zero_posture_stretches_the_arm_forward() {
        let h = fk(&[0.0; JOINTS]);
        let p = h.translation.vector;
        // Shoulder at x 0.292; the links add 0.3385 + 0.4033 + 0.11745 + the hand offset.
        assert!(p.x > 1.0, "hand at {p:?}");
        assert!(p.y.abs() < 1e-9, "hand at {p:?}");
    }

    #[test]
    fn ik_recovers_fk_poses() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut solved, n) = (0, 200);
        for _ in 0..n {
            let q = random_joints(&mut rng);
            let target = fk(&q);
            if let Some(s) = ik(&target) {
                assert!(within_limits(&s));
                assert!(pose_error(&fk(&s), &target) < IK_TOLERANCE);
                solved += 1;
            }
        }
        // Random joint draws include folded postures far from every start; local descent from
        // the starts must still find nine in ten of them.
        assert!(solved * 10 >= n * 9, "solved {solved} of {n}");
    }

    #[test]
    fn ik_rejects_poses_out_of_reach() {
        let far =
            Isometry3::from_parts(Translation3::new(3.0, 0.0, 0.2), UnitQuaternion::identity());
        assert!(ik(&far).is_none());
        let behind = Isometry3::from_parts(
            Translation3::new(-1.5, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, PI),
        );
        assert!(ik(&behind).is_none());
    }

    /// `cargo test --release -p ivntr-domains ik_timing -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn ik_timing() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let targets: Vec<_> = (0..2000).map(|_| fk(&random_joints(&mut rng))).collect();
        let (mut ok, mut missed) = (Vec::new(), Vec::new());
        for t in &targets {
            let start = std::time::Instant::now();
            let solved = ik(t).is_some();
            let dt = start.elapsed();
            if solved { ok.push(dt) } else { missed.push(dt) }
        }
        let median = |v: &mut Vec<std::time::Duration>| {
            v.sort();
            v.get(v.len() / 2).copied().unwrap_or_default()
        };
        println!(
            "poses drawn by FK: {} of {} solved, median {:?} per solve; {} missed, median {:?}",
            ok.len(),
            targets.len(),
            median(&mut ok),
            missed.len(),
            median(&mut missed)
        );
        let far: Vec<_> = (0..200)
            .map(|i| {
                Isometry3::from_parts(
                    Translation3::new(2.0 + 0.01 * i as f64, 0.5, 0.3),
                    UnitQuaternion::identity(),
                )
            })
            .collect();
        let start = std::time::Instant::now();
        assert!(far.iter().all(|t| ik(t).is_none()));
        println!(
            "out-of-range poses: {:?} per call",
            start.elapsed() / far.len() as u32
        );
        // Within range of the base but behind the body, where no posture reaches: the full
        // descent from every start runs.
        let behind: Vec<_> = (0..200)
            .map(|i| {
                Isometry3::from_parts(
                    Translation3::new(-0.3 - 0.001 * i as f64, 0.0, -0.1),
                    UnitQuaternion::identity(),
                )
            })
            .collect();
        let start = std::time::Instant::now();
        let n = behind.iter().filter(|t| ik(t).is_none()).count();
        println!(
            "in-range unreachable poses: {n}/{} rejected, {:?} per call",
            behind.len(),
            start.elapsed() / behind.len() as u32
        );
    }

    #[test]
    fn ik_is_deterministic() {
        let target = fk(&[0.3, -1.2, 1.5, 0.2, -0.4, 0.1]);
        assert_eq!(ik(&target), ik(&target));
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let q = [0.3, -1.0, 1.2, 0.5, -0.3, 0.7];
        let (h, j) = fk_jacobian(&q);
        for i in 0..JOINTS {
            let mut qp = q;
            qp[i] += 1e-6;
            let hp = fk(&qp);
            let dp = (hp.translation.vector - h.translation.vector) / 1e-6;
            let dw = (hp.rotation * h.rotation.inverse()).scaled_axis() / 1e-6;
            for r in 0..3 {
                assert!((dp[r] - j[(r, i)]).abs() < 1e-4, "joint {i} row {r}");
                assert!(
                    (dw[r] - j[(r + 3, i)]).abs() < 1e-4,
                    "joint {i} row {}",
                    r + 3
                );
            }
        }
    }

    /// Prints which hand positions (body frame) the IK reaches, looking forward and looking
    /// down: the map the Climb specs' standing distances and heights were chosen from.
    /// `cargo test --release -p ivntr-domains workspace_map -- --ignored --nocapture`
    #[test]
    #[ignore]
    fn workspace_map() {
        let h = fk(&[0.0; JOINTS]);
        println!(
            "q=0: p {:?} x-axis {:?}",
            h.translation.vector,
            h.rotation * Vector3::x()
        );
        let s = fk(&[0.0, -3.0, 3.0, 0.0, 0.0, 0.0]);
        println!(
            "stowish: p {:?} x-axis {:?}",
            s.translation.vector,
            s.rotation * Vector3::x()
        );
        for z in [-0.3, -0.2, -0.1, 0.0] {
            let mut row = String::new();
            for x in [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2] {
                let t = Isometry3::from_parts(
                    Translation3::new(x, 0.0, z),
                    UnitQuaternion::from_euler_angles(0.0, FRAC_PI_2, 0.0),
                );
                row.push(if ik(&t).is_some() { '#' } else { '.' });
            }
            println!("down z {z:.1}: {row}");
        }
        for z in [0.0, 0.2, 0.4, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1] {
            let mut row = String::new();
            for x in [0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2] {
                let t =
                    Isometry3::from_parts(Translation3::new(x, 0.0, z), UnitQuaternion::identity());
                row.push(if ik(&t).is_some() { '#' } else { '.' });
            }
            println!("z {z:.1}: {row}");
        }
    }
}
