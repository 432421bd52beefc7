//! The receding-horizon helpers of [`LglSolver`]: a fixed first control
//! (`set_initial_control`, the continuity constraint of a predictive controller) and the warm
//! start that holds the end values past the previous horizon (`solve_warm_held`).

use gnc::dynamics::Dynamics;
use gnc::ocp::{
    LglSettings, LglSolver, NoPath, Ocp, OcpCost, OcpError, RtiBasis, RtiHessian, SqpSettings, Status,
};
use gnc::scalar::Scalar;
use nalgebra::{SVector, Vector1, Vector2};

/// Double integrator ẍ = u.
#[derive(Clone, Copy)]
struct Di;
impl Dynamics<2, 1> for Di {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0])
    }
}
/// ∫ u² dt.
#[derive(Clone, Copy)]
struct Energy;
impl OcpCost<2, 1> for Energy {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0]
    }
}

/// The same ∫ u² dt declared a sum of squares (r = u), for the Gauss–Newton Hessian.
#[derive(Clone, Copy)]
struct EnergyResidual;
impl OcpCost<2, 1> for EnergyResidual {
    const RESIDUALS: usize = 1;
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0]
    }
    fn residual_with_rates<S: Scalar>(
        &self,
        _i: usize,
        _t: S,
        _x: &SVector<S, 2>,
        u: &SVector<S, 1>,
        _p: &SVector<S, 0>,
        _xdot: &SVector<S, 2>,
    ) -> S {
        u[0]
    }
}

fn solver() -> LglSolver<Di, Energy, NoPath, 2, 1, 0> {
    solver_with(Energy, SqpSettings::default())
}

fn solver_with<C: OcpCost<2, 1>>(cost: C, sqp: SqpSettings) -> LglSolver<Di, C, NoPath, 2, 1, 0> {
    let ocp = Ocp::builder(Di, cost)
        .horizon(0.0, 1.0)
        .initial_state(Vector2::new(0.0, 0.0))
        .terminal_state(Vector2::new(1.0, 0.0))
        .build()
        .unwrap();
    LglSolver::new(ocp, LglSettings { nodes: 10, ..Default::default() }, sqp).unwrap()
}

#[test]
fn a_fixed_first_control_is_kept_and_can_be_freed_again() {
    let mut s = solver();
    // Free: the analytic optimum u = 6 − 12t, J = 12 (the transcription is exact here).
    let free = s.solve_cold().unwrap();
    assert_eq!(free.status, Status::Converged);
    assert!((free.cost - 12.0).abs() < 1e-9);
    for u0 in [3.0, 4.0] {
        s.set_initial_control(Some(&Vector1::new(u0))).unwrap();
        let sol = s.solve_warm(&free).unwrap();
        assert_eq!(sol.status, Status::Converged, "u0 = {u0}");
        assert_eq!(sol.u[0][0], u0);
        // One more constraint can only raise the optimum.
        assert!(sol.cost >= 12.0 - 1e-9, "u0 = {u0}: J = {}", sol.cost);
    }
    s.set_initial_control(None).unwrap();
    let again = s.solve_cold().unwrap();
    assert!((again.cost - 12.0).abs() < 1e-9);
    assert!(matches!(s.set_initial_control(Some(&Vector1::new(f64::NAN))), Err(OcpError::NonFinite { .. })));
}

#[test]
fn the_held_warm_start_equals_the_plain_one_inside_the_old_horizon() {
    let mut s = solver();
    let prev = s.solve_cold().unwrap();
    let x = prev.state_at(0.2);
    s.set_horizon(0.2, 1.0).unwrap();
    s.set_initial_state(&x).unwrap();
    let a = s.solve_warm(&prev).unwrap();
    let b = s.solve_warm_held(&prev).unwrap();
    assert_eq!(a.cost, b.cost);
    assert_eq!(a.u, b.u);
    // Past the old end the two guesses differ; both reach the same optimum.
    s.set_horizon(0.2, 1.3).unwrap();
    let c = s.solve_warm(&prev).unwrap();
    let d = s.solve_warm_held(&prev).unwrap();
    assert_eq!((c.status, d.status), (Status::Converged, Status::Converged));
    assert!((c.cost - d.cost).abs() <= 1e-9 * c.cost.abs().max(1.0));
}

#[test]
fn one_real_time_iteration_solves_a_linear_quadratic_problem_for_the_measured_state() {
    // Linear dynamics, quadratic cost: the prepared Newton step with the measured initial
    // state taken in at feedback is the exact optimum for that state — with the exact or the
    // Gauss–Newton Hessian (equal here) and either null-space basis (the same step).
    fn check<C: OcpCost<2, 1>>(mut s: LglSolver<Di, C, NoPath, 2, 1, 0>, what: &str) {
        let prev = s.solve_cold().unwrap();
        s.set_horizon(0.2, 1.0).unwrap();
        // Prepared for the expected state, fed back the measured one.
        s.set_initial_state(&prev.state_at(0.2)).unwrap();
        assert!(s.rti_prepare(&prev).unwrap(), "{what}");
        let measured = prev.state_at(0.2) + Vector2::new(0.05, -0.1);
        let rti = s.rti_feedback(&measured).unwrap();
        assert_eq!(rti.status, Status::MaxIterations, "{what}");
        assert_eq!(rti.x[0], measured, "{what}");
        let exact = s.solve_cold().unwrap();
        assert_eq!(exact.status, Status::Converged, "{what}");
        assert!((rti.cost - exact.cost).abs() <= 1e-9 * exact.cost, "{what}: {} vs {}", rti.cost, exact.cost);
        for (a, b) in rti.u.iter().zip(&exact.u) {
            assert!((a - b).amax() <= 1e-8 * exact.max_abs_u(), "{what}: {a} vs {b}");
        }
        assert!(rti.report.primal <= 1e-12, "{what}");
        // A feedback needs a preparation.
        assert!(matches!(s.rti_feedback(&measured), Err(OcpError::InvalidSettings { field: "rti", .. })));
    }
    for basis in [RtiBasis::Orthonormal, RtiBasis::Coordinate] {
        for hessian in [RtiHessian::Exact, RtiHessian::GaussNewton] {
            let sqp = SqpSettings { rti_basis: basis, rti_hessian: hessian, ..Default::default() };
            check(solver_with(Energy, sqp.clone()), &format!("{basis:?}, {hessian:?}, no residuals"));
            check(solver_with(EnergyResidual, sqp), &format!("{basis:?}, {hessian:?}, residuals"));
        }
    }
}

#[test]
fn a_gauss_newton_real_time_iteration_estimates_no_dynamics_multipliers() {
    let sqp = SqpSettings { rti_hessian: RtiHessian::GaussNewton, ..Default::default() };
    let mut s = solver_with(EnergyResidual, sqp);
    let prev = s.solve_cold().unwrap();
    assert!(!prev.lambda.is_empty());
    s.set_horizon(0.2, 1.0).unwrap();
    s.set_initial_state(&prev.state_at(0.2)).unwrap();
    assert!(s.rti_prepare(&prev).unwrap());
    let rti = s.rti_feedback(&prev.state_at(0.2)).unwrap();
    assert!(rti.lambda.is_empty());
    // A full solve warm-started from it estimates λ afresh and converges.
    let warm = s.solve_warm(&rti).unwrap();
    assert_eq!(warm.status, Status::Converged);
    assert_eq!(warm.lambda.len(), prev.lambda.len());
}
