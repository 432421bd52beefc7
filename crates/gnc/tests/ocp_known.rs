//! Optimal-control problems with known optimal solutions, solved by the LGL transcription and
//! the SQP: minimum-energy double integrator, a linear-quadratic regulator (Riccati), and the
//! Bryson–Denham state-constrained problem (Bryson & Ho).

use gnc::dynamics::Dynamics;
use gnc::ocp::{Form, LglSettings, LglSolver, Ocp, OcpCost, OcpError, SqpSettings, Status};
use gnc::scalar::{Scalar, cst};
use nalgebra::{SVector, Vector1, Vector2};

/// ẍ = u.
struct DoubleIntegrator;
impl Dynamics<2, 1> for DoubleIntegrator {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0])
    }
}

/// ½ u² (scale `k`).
struct Energy(f64);
impl OcpCost<2, 1> for Energy {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0] * cst::<S>(self.0)
    }
}

fn settings(n: usize, form: Form) -> LglSettings {
    LglSettings { nodes: n, form }
}

#[test]
fn min_energy_double_integrator_matches_analytic_solution() {
    // x(0) = (0,0), x(1) = (1,0): u* = 6 − 12t, J* = ∫u² = 12.
    for form in [Form::Integral, Form::Differential] {
        let ocp = Ocp::builder(DoubleIntegrator, Energy(1.0))
            .horizon(0.0, 1.0)
            .initial_state(Vector2::new(0.0, 0.0))
            .terminal_state(Vector2::new(1.0, 0.0))
            .build()
            .unwrap();
        let mut s = LglSolver::new(ocp, settings(12, form), SqpSettings::default()).unwrap();
        let sol = s.solve_cold().unwrap();
        assert_eq!(sol.status, Status::Converged, "{form:?}");
        assert!((sol.cost - 12.0).abs() < 1e-9, "{form:?}: J = {}", sol.cost);
        for (t, u) in sol.t.iter().zip(&sol.u) {
            assert!((u[0] - (6.0 - 12.0 * t)).abs() < 1e-7, "{form:?}: u({t}) = {}", u[0]);
        }
        for (t, x) in sol.t.iter().zip(&sol.x) {
            assert!((x[0] - (3.0 * t * t - 2.0 * t * t * t)).abs() < 1e-9);
        }
        // Linear-quadratic problem: a few iterations suffice (exact Newton on a QP).
        assert!(sol.iterations <= 4, "{form:?}: {} iterations", sol.iterations);
    }
}

/// ẋ = u, L = x² + u².
struct Scalar1;
impl Dynamics<1, 1> for Scalar1 {
    fn f<S: Scalar>(&self, _t: S, _x: &SVector<S, 1>, u: &SVector<S, 1>) -> SVector<S, 1> {
        SVector::<S, 1>::new(u[0])
    }
}
struct Quad;
impl OcpCost<1, 1> for Quad {
    fn lagrange<S: Scalar>(&self, _t: S, x: &SVector<S, 1>, u: &SVector<S, 1>) -> S {
        x[0] * x[0] + u[0] * u[0]
    }
    fn mayer<S: Scalar>(&self, _tf: S, xf: &SVector<S, 1>) -> S {
        xf[0] * xf[0] * cst::<S>(0.5)
    }
}

#[test]
fn lqr_matches_riccati_solution() {
    // V = P(t) x², Ṗ = P² − 1, P(T) = s = 0.5: P(t) = tanh(T − t + atanh(s)).
    // J* = P(0) x0², u* = −P x.
    let (tf, x0, s_t) = (2.0, 1.5, 0.5f64);
    let p = |t: f64| (tf - t + s_t.atanh()).tanh();
    let ocp = Ocp::builder(Scalar1, Quad).horizon(0.0, tf).initial_state(Vector1::new(x0)).build().unwrap();
    let mut s = LglSolver::new(ocp, settings(24, Form::Integral), SqpSettings::default()).unwrap();
    let sol = s.solve_cold().unwrap();
    assert_eq!(sol.status, Status::Converged);
    let exact = p(0.0) * x0 * x0;
    assert!((sol.cost - exact).abs() < 1e-10 * exact, "J = {} vs {exact}", sol.cost);
    for ((t, x), u) in sol.t.iter().zip(&sol.x).zip(&sol.u) {
        assert!((u[0] + p(*t) * x[0]).abs() < 1e-8, "feedback law at t = {t}");
    }
}

#[test]
fn bryson_denham_state_constraint() {
    // ẍ = u, x(0) = 0, v(0) = 1, x(1) = 0, v(1) = −1, x ≤ l, minimise ½∫u².
    // Unconstrained optimum (l ≥ 1/4): J = 2. With l = 1/9 ≤ 1/6: J* = 4/(9l) = 4.
    let base = || {
        Ocp::builder(DoubleIntegrator, Energy(0.5))
            .horizon(0.0, 1.0)
            .initial_state(Vector2::new(0.0, 1.0))
            .terminal_state(Vector2::new(0.0, -1.0))
    };
    let free = base().build().unwrap();
    let mut s = LglSolver::new(free, settings(16, Form::Integral), SqpSettings::default()).unwrap();
    let sol = s.solve_cold().unwrap();
    assert_eq!(sol.status, Status::Converged);
    assert!((sol.cost - 2.0).abs() < 1e-9);

    let l = 1.0 / 9.0;
    let inf = f64::INFINITY;
    let con = base().state_bounds(Vector2::new(-inf, -inf), Vector2::new(l, inf)).build().unwrap();
    let mut s = LglSolver::new(con, settings(40, Form::Integral), SqpSettings::default()).unwrap();
    let sol = s.solve_cold().unwrap();
    assert_eq!(sol.status, Status::Converged);
    // The optimal control has corners (a boundary arc on [3l, 1−3l]); the polynomial
    // approximation converges only algebraically: 1 % at N = 40.
    assert!((sol.cost - 4.0).abs() < 0.04, "J = {}", sol.cost);
    assert!(sol.x.iter().all(|x| x[0] <= l + 1e-8));
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    let bad = Ocp::builder(DoubleIntegrator, Energy(1.0)).horizon(1.0, 0.0).build();
    assert!(matches!(bad, Err(OcpError::InvalidSettings { field: "tf", .. })));
    let ocp = Ocp::builder(DoubleIntegrator, Energy(1.0)).build().unwrap();
    assert!(LglSolver::new(ocp, settings(1, Form::Integral), SqpSettings::default()).is_err());
    let ocp = Ocp::builder(DoubleIntegrator, Energy(1.0)).build().unwrap();
    let bad_sqp = SqpSettings { tol_primal: -1.0, ..Default::default() };
    assert!(LglSolver::new(ocp, settings(8, Form::Integral), bad_sqp).is_err());
    // NaN initial guess.
    let ocp = Ocp::builder(DoubleIntegrator, Energy(1.0)).build().unwrap();
    let mut s = LglSolver::new(ocp, settings(8, Form::Integral), SqpSettings::default()).unwrap();
    let r = s.solve_from(|_| Vector2::new(f64::NAN, 0.0), |_| Vector1::new(0.0));
    assert!(matches!(r, Err(OcpError::NonFinite { .. })));
}

#[test]
fn infeasible_bounds_are_reported() {
    // Reach x = 1 in unit time from rest with |u| ≤ 1: impossible (max reach 0.5).
    let ocp = Ocp::builder(DoubleIntegrator, Energy(1.0))
        .horizon(0.0, 1.0)
        .initial_state(Vector2::new(0.0, 0.0))
        .terminal_state(Vector2::new(1.0, 0.0))
        .control_bounds(Vector1::new(-1.0), Vector1::new(1.0))
        .build()
        .unwrap();
    let mut s = LglSolver::new(ocp, settings(16, Form::Integral), SqpSettings::default()).unwrap();
    let sol = s.solve_cold().unwrap();
    assert_eq!(sol.status, Status::Infeasible, "iterations {}", sol.iterations);
}

#[test]
fn bound_screening_gives_the_unscreened_solution() {
    // u ≤ 5 cuts the unconstrained optimum u = 6 − 12t near t = 0: the bound is active, and
    // far (distance 5) from the initial guess u = 0, so screening first leaves it out.
    let build = || {
        Ocp::builder(DoubleIntegrator, Energy(1.0))
            .horizon(0.0, 1.0)
            .initial_state(Vector2::new(0.0, 0.0))
            .terminal_state(Vector2::new(1.0, 0.0))
            .control_bounds(Vector1::new(-f64::INFINITY), Vector1::new(5.0))
            .build()
            .unwrap()
    };
    let mut a = LglSolver::new(build(), settings(20, Form::Integral), SqpSettings::default()).unwrap();
    let sa = a.solve_cold().unwrap();
    let full = SqpSettings { bound_screen: None, ..Default::default() };
    let mut b = LglSolver::new(build(), settings(20, Form::Integral), full).unwrap();
    let sb = b.solve_cold().unwrap();
    assert_eq!(sa.status, Status::Converged);
    assert_eq!(sb.status, Status::Converged);
    assert!(sa.u.iter().all(|u| u[0] <= 5.0 + 1e-9));
    assert!(sa.u.iter().any(|u| u[0] > 5.0 - 1e-7), "bound should be active");
    assert!(sa.cost > 12.0 + 1e-3, "the bound must cost something: {}", sa.cost);
    assert!((sa.cost - sb.cost).abs() < 1e-10 * sb.cost, "{} vs {}", sa.cost, sb.cost);
}
