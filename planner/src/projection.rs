//! Projecting sampled parameters onto a controller's feasible set: the box and the linear
//! constraints. Samplers may propose freely; the nearest feasible point is what gets executed.
//!
//! Without linear constraints the projection is a clamp (exact). With them it is the QP
//! `min ½‖x − p‖²  s.t.  lo ≤ x ≤ hi,  A x ≤ b`, solved by clarabel; its interior-point
//! solution sits a hair inside or outside active bounds, so the result is clamped to the box
//! and checked against the constraints within [`TOLERANCE`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use ivntr_compiler::ir::{LinearConstraint, ParamBound};

/// Slack allowed on linear constraints after projection.
pub const TOLERANCE: f64 = 1e-6;

/// Why no feasible point exists.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProjectionError {
    /// The box and constraints have no common point.
    #[error("the parameter constraints are infeasible")]
    Infeasible,
    /// The proposal has the wrong length or is not finite.
    #[error("the proposal {0:?} is not a finite point of the right dimension")]
    BadProposal(Vec<f64>),
}

fn feasible(x: &[f64], bounds: &[ParamBound], constraints: &[LinearConstraint]) -> bool {
    x.iter().zip(bounds).all(|(v, b)| *v >= b.lo && *v <= b.hi)
        && constraints
            .iter()
            .all(|c| c.coeffs.iter().zip(x).map(|(a, v)| a * v).sum::<f64>() <= c.rhs + TOLERANCE)
}

/// The feasible point nearest to `p`.
pub fn project(
    p: &[f64],
    bounds: &[ParamBound],
    constraints: &[LinearConstraint],
) -> Result<Vec<f64>, ProjectionError> {
    if p.len() != bounds.len() || p.iter().any(|v| !v.is_finite()) {
        return Err(ProjectionError::BadProposal(p.to_vec()));
    }
    let clamped: Vec<f64> = p
        .iter()
        .zip(bounds)
        .map(|(v, b)| v.clamp(b.lo, b.hi))
        .collect();
    // The clamp is the exact projection onto the box; when it also meets the constraints it is
    // the projection onto their intersection too (the intersection lies inside the box).
    if feasible(&clamped, bounds, constraints) {
        return Ok(clamped);
    }
    let n = p.len();
    // Rows: x ≤ hi, −x ≤ −lo, then a·x ≤ rhs; every slack in the non-negative cone.
    let m = 2 * n + constraints.len();
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(m);
    for (i, bound) in bounds.iter().enumerate() {
        rows.push(i);
        cols.push(i);
        vals.push(1.0);
        b.push(bound.hi);
    }
    for (i, bound) in bounds.iter().enumerate() {
        rows.push(n + i);
        cols.push(i);
        vals.push(-1.0);
        b.push(-bound.lo);
    }
    for (k, c) in constraints.iter().enumerate() {
        for (i, a) in c.coeffs.iter().enumerate() {
            if *a != 0.0 {
                rows.push(2 * n + k);
                cols.push(i);
                vals.push(*a);
            }
        }
        b.push(c.rhs);
    }
    let a = CscMatrix::new_from_triplets(m, n, rows, cols, vals);
    let pm = CscMatrix::identity(n);
    let q: Vec<f64> = p.iter().map(|v| -v).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .map_err(|_| ProjectionError::Infeasible)?;
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &[NonnegativeConeT(m)], settings)
        .map_err(|_| ProjectionError::Infeasible)?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        _ => return Err(ProjectionError::Infeasible),
    }
    let x: Vec<f64> = solver
        .solution
        .x
        .iter()
        .zip(bounds)
        .map(|(v, bd)| v.clamp(bd.lo, bd.hi))
        .collect();
    if feasible(&x, bounds, constraints) {
        Ok(x)
    } else {
        Err(ProjectionError::Infeasible)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(n: usize) -> Vec<ParamBound> {
        (0..n)
            .map(|i| ParamBound {
                name: format!("x{i}"),
                lo: 0.0,
                hi: 1.0,
            })
            .collect()
    }

    #[test]
    fn box_only_is_a_clamp() {
        assert_eq!(
            project(&[2.0, -3.0, 0.5], &unit_box(3), &[]).unwrap(),
            vec![1.0, 0.0, 0.5]
        );
        assert_eq!(
            project(&[0.2, 0.7], &unit_box(2), &[]).unwrap(),
            vec![0.2, 0.7]
        );
    }

    #[test]
    fn linear_constraints_project_to_the_nearest_feasible_point() {
        // Onto {0 ≤ x ≤ 1, x0 + x1 + x2 ≤ 1.5} from (2, −3, 0.5): the clamp (1, 0, 0.5) is on the
        // plane already, so it is the answer.
        let sum = LinearConstraint {
            coeffs: vec![1.0, 1.0, 1.0],
            rhs: 1.5,
        };
        let x = project(&[2.0, -3.0, 0.5], &unit_box(3), std::slice::from_ref(&sum)).unwrap();
        for (a, b) in x.iter().zip([1.0, 0.0, 0.5]) {
            assert!((a - b).abs() < 1e-4, "{x:?}");
        }
        // From (1, 1, 1): the nearest point of the plane is (0.5, 0.5, 0.5).
        let x = project(&[1.0, 1.0, 1.0], &unit_box(3), &[sum]).unwrap();
        for a in &x {
            assert!((a - 0.5).abs() < 1e-4, "{x:?}");
        }
        // A feasible proposal is returned unchanged.
        let diag = LinearConstraint {
            coeffs: vec![1.0, -1.0],
            rhs: 0.0,
        };
        assert_eq!(
            project(&[0.2, 0.6], &unit_box(2), std::slice::from_ref(&diag)).unwrap(),
            vec![0.2, 0.6]
        );
        // Onto x0 ≤ x1 from (0.8, 0.2): the midpoint (0.5, 0.5).
        let x = project(&[0.8, 0.2], &unit_box(2), &[diag]).unwrap();
        assert!(
            (x[0] - 0.5).abs() < 1e-4 && (x[1] - 0.5).abs() < 1e-4 && x[0] <= x[1] + TOLERANCE,
            "{x:?}"
        );
    }

    #[test]
    fn infeasible_sets_and_bad_proposals_are_errors() {
        let impossible = LinearConstraint {
            coeffs: vec![1.0, 1.0],
            rhs: -1.0,
        };
        assert_eq!(
            project(&[0.5, 0.5], &unit_box(2), &[impossible]),
            Err(ProjectionError::Infeasible)
        );
        assert!(matches!(
            project(&[f64::NAN, 0.0], &unit_box(2), &[]),
            Err(ProjectionError::BadProposal(_))
        ));
        assert!(matches!(
            project(&[0.0], &unit_box(2), &[]),
            Err(ProjectionError::BadProposal(_))
        ));
    }
}
