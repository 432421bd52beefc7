//! Free final time: problems with known optima solved by the LGL transcription and the SQP,
//! warm starts that carry the final time over, and the input checks.

use gnc::dynamics::Dynamics;
use gnc::ocp::{Form, LglSettings, LglSolver, Ocp, OcpCost, OcpError, SqpSettings, Status};

/// The SQP settings of these tests (the defaults; bound screening on).
fn sqp() -> SqpSettings {
    SqpSettings::default()
}
use gnc::scalar::{Scalar, cst};
use nalgebra::{SVector, Vector1, Vector2};

/// ẍ = u.
struct DoubleIntegrator;
impl Dynamics<2, 1> for DoubleIntegrator {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0])
    }
}

/// J = w_t·t_f + ½∫u² dt.
struct TimeEnergy {
    time_weight: f64,
    energy_weight: f64,
}
impl OcpCost<2, 1> for TimeEnergy {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0] * cst::<S>(0.5 * self.energy_weight)
    }
    fn mayer<S: Scalar>(&self, tf: S, _xf: &SVector<S, 2>) -> S {
        tf * cst::<S>(self.time_weight)
    }
}

fn lgl(nodes: usize, form: Form) -> LglSettings {
    LglSettings { nodes, form }
}

/// Rest-to-rest from (x0, 0) to (0, 0), J = t_f + ½∫u², t_f ∈ [0.5, 10] from the guess 3.
fn time_energy(x0: f64) -> Ocp<DoubleIntegrator, TimeEnergy, gnc::ocp::NoPath, 2, 1, 0> {
    Ocp::builder(DoubleIntegrator, TimeEnergy { time_weight: 1.0, energy_weight: 1.0 })
        .horizon(0.0, 3.0)
        .free_final_time(0.5, 10.0)
        .initial_state(Vector2::new(x0, 0.0))
        .terminal_state(Vector2::new(0.0, 0.0))
        .build()
        .unwrap()
}

#[test]
fn time_plus_energy_matches_the_analytic_optimum() {
    // For a fixed t_f the optimum is the cubic x = x0(1 − 3s² + 2s³), s = t/t_f, so
    // u = x0(12s − 6)/t_f² and ½∫u² = 6x0²/t_f³: the LGL transcription is exact for every t_f
    // (cubic state, linear control, quadrature exact to degree 2N−1), hence
    // t_f* = (18x0²)^{1/4} and J* = t_f* + 6x0²/t_f*³ up to the solver's tolerance.
    for x0 in [1.0f64, 3.0] {
        let tf_star = (18.0 * x0 * x0).powf(0.25);
        let j_star = tf_star + 6.0 * x0 * x0 / tf_star.powi(3);
        for form in [Form::Integral, Form::Differential] {
            for n in [8, 16] {
                // t_f* is a minimum of J(t_f) with J'' = 72x0²/t_f⁵ ≈ 2/x0^{1/2}: the SQP stops when
                // the reduced gradient is below tol_dual, leaving |t_f − t_f*| ≈ tol_dual/J''
                // (6e-9 at N = 16 with the default 1e-8); 1e-10 keeps t_f well inside 1e-8.
                let settings = SqpSettings { tol_dual: 1e-10, ..sqp() };
                let mut s = LglSolver::new(time_energy(x0), lgl(n, form), settings).unwrap();
                let sol = s.solve_cold().unwrap();
                let tag = format!("x0 = {x0}, {form:?}, N = {n}");
                assert_eq!(sol.status, Status::Converged, "{tag}: after {} iterations", sol.iterations);
                println!("{tag}: t_f = {:.12}, {} iterations", sol.tf, sol.iterations);
                let (etf, ej) = ((sol.tf - tf_star).abs() / tf_star, (sol.cost - j_star).abs() / j_star);
                assert!(etf <= 1e-8, "{tag}: tf = {} vs {tf_star}, rel {etf:e}", sol.tf);
                assert!(ej <= 1e-8, "{tag}: J = {} vs {j_star}, rel {ej:e}", sol.cost);
                assert_eq!(sol.t.last().copied(), Some(sol.tf), "{tag}: the nodes end at t_f");
                assert_eq!(sol.t[0], 0.0);
                for (t, u) in sol.t.iter().zip(&sol.u) {
                    let exact = x0 * (12.0 * t / sol.tf - 6.0) / (sol.tf * sol.tf);
                    assert!((u[0] - exact).abs() < 1e-6 * x0, "{tag}: u({t}) = {} vs {exact}", u[0]);
                }
                // The dense output is the solution polynomial on the optimal horizon.
                let mid = 0.37 * sol.tf;
                let s_ = mid / sol.tf;
                let x_exact = x0 * (1.0 - 3.0 * s_ * s_ + 2.0 * s_ * s_ * s_);
                assert!((sol.state_at(mid)[0] - x_exact).abs() < 1e-7 * x0, "{tag}");
            }
        }
    }
}

#[test]
fn equality_augmentation_keeps_the_newton_rate() {
    // With a free t_f the reduced Hessian is negative in directions that leave the terminal
    // manifold. The SQP's equality-row augmentation (constant on the QP's feasible set) makes
    // it positive definite without moving the step; without it the SQP must add δI and
    // crawls. Same optimum either way where both converge.
    let tf_star = 18f64.powf(0.25);
    let on = SqpSettings { tol_dual: 1e-10, ..sqp() };
    let mut s = LglSolver::new(time_energy(1.0), lgl(10, Form::Integral), on.clone()).unwrap();
    let a = s.solve_cold().unwrap();
    assert_eq!(a.status, Status::Converged);
    assert!(a.iterations <= 30, "{} iterations", a.iterations);
    assert!((a.tf - tf_star).abs() < 1e-8 * tf_star, "t_f = {}", a.tf);
    let off = SqpSettings { equality_augmentation: false, ..on };
    let mut s = LglSolver::new(time_energy(1.0), lgl(10, Form::Integral), off).unwrap();
    let b = s.solve_cold().unwrap();
    println!("augmentation on: {} iterations, off: {:?} after {}", a.iterations, b.status, b.iterations);
    assert!(b.status != Status::Converged || b.iterations > 2 * a.iterations, "{} iterations", b.iterations);
    if b.status == Status::Converged {
        assert!((b.tf - a.tf).abs() < 1e-8 * tf_star);
    }
}

/// Minimum time, |u| ≤ 1, from (x0, 0) to rest at the origin: bang-bang u = −1 then +1,
/// switching at t_f/2, t_f* = 2√x0.
fn min_time(x0: f64) -> Ocp<DoubleIntegrator, TimeEnergy, gnc::ocp::NoPath, 2, 1, 0> {
    Ocp::builder(DoubleIntegrator, TimeEnergy { time_weight: 1.0, energy_weight: 0.0 })
        .horizon(0.0, 3.0)
        .free_final_time(0.1, 10.0)
        .initial_state(Vector2::new(x0, 0.0))
        .terminal_state(Vector2::new(0.0, 0.0))
        .control_bounds(Vector1::new(-1.0), Vector1::new(1.0))
        .build()
        .unwrap()
}

#[test]
fn minimum_time_bang_bang() {
    // The control is discontinuous, so the global polynomial converges only algebraically:
    // the state's second derivative jumps at the switch, and the interpolant of a function
    // with a jump in its second derivative converges like N^{-2}. Measured (integral form):
    // relative t_f errors 1.2e-2, 3.1e-3, 7.8e-4 at N = 8, 16, 32, i.e. ≈ 0.8/N², always
    // above t_f* (the bounds hold at the nodes only, but the polynomial state must still
    // reach the target). The differential form: 3.7e-2, 7.6e-3, 1.6e-3, i.e. ≈ 1.9/N². The
    // test asserts error < 1/N² (integral) and < 4/N² (differential), and the N^{-2} rate (a
    // ratio > 3 per doubling) for both. Its first QPs have no curvature along u (linear in the
    // dynamics and absent from J = t_f): the dense QP's proximal fallback solves them.
    let x0 = 1.0f64;
    let tf_star = 2.0 * x0.sqrt();
    let mut last = [f64::INFINITY; 2];
    for (form, n, tol) in [
        (Form::Integral, 8, 1.0 / 64.0),
        (Form::Integral, 16, 1.0 / 256.0),
        (Form::Integral, 32, 1.0 / 1024.0),
        (Form::Differential, 8, 4.0 / 64.0),
        (Form::Differential, 16, 4.0 / 256.0),
        (Form::Differential, 32, 4.0 / 1024.0),
    ] {
        {
            let mut s = LglSolver::new(min_time(x0), lgl(n, form), sqp()).unwrap();
            let sol = s.solve_cold().unwrap();
            let err = (sol.tf - tf_star).abs() / tf_star;
            println!(
                "{form:?} N = {n:2}: t_f = {:.10}, rel err {err:.2e}, {} iterations",
                sol.tf, sol.iterations
            );
            assert_eq!(sol.status, Status::Converged, "{form:?} N = {n}: {} iterations", sol.iterations);
            assert!(err < tol, "{form:?} N = {n}: t_f = {} vs {tf_star}", sol.tf);
            assert!(sol.tf > tf_star, "{form:?} N = {n}");
            let last = &mut last[usize::from(form == Form::Differential)];
            assert!(err < *last / 3.0, "{form:?} N = {n}: {err:e} after {last:e}");
            *last = err;
            assert!((sol.cost - sol.tf).abs() < 1e-12);
            assert!(sol.u.iter().all(|u| u[0].abs() <= 1.0 + 1e-9));
            // Bang-bang: u = −1 at the start, +1 at the end.
            assert!((sol.u[0][0] + 1.0).abs() < 1e-6 && (sol.u[n][0] - 1.0).abs() < 1e-6, "{form:?} N = {n}");
        }
    }
}

#[test]
fn warm_start_carries_the_final_time_over() {
    let x0 = 1.0;
    let mut s = LglSolver::new(time_energy(x0), lgl(12, Form::Integral), sqp()).unwrap();
    let sol = s.solve_cold().unwrap();
    assert_eq!(sol.status, Status::Converged);
    // Same problem, warm: starts at the optimum.
    let again = s.solve_warm(&sol).unwrap();
    assert_eq!(again.status, Status::Converged);
    assert!(again.iterations <= 1, "{} iterations", again.iterations);
    assert!((again.tf - sol.tf).abs() < 1e-10);
    // Receding horizon: restart at t0 = 0.4 from the optimal trajectory. J = t_f + ∫L is
    // additive, so the tail of the optimum is optimal (same t_f) and a warm start (which takes
    // t_f from the previous solution, not from set_horizon's guess) finds it quickly.
    let t0 = 0.4;
    s.set_horizon(t0, 4.0).unwrap();
    s.set_initial_state(&sol.state_at(t0)).unwrap();
    let tail = s.solve_warm(&sol).unwrap();
    assert_eq!(tail.status, Status::Converged);
    assert!((tail.tf - sol.tf).abs() < 1e-8 * sol.tf, "tf {} vs {}", tail.tf, sol.tf);
    assert_eq!(tail.t[0], t0);
    // A cold solve of the shifted problem starts from set_horizon's guess (t_f = 4) and agrees.
    let cold = s.solve_cold().unwrap();
    assert_eq!(cold.status, Status::Converged);
    assert!((cold.tf - sol.tf).abs() < 1e-8 * sol.tf);
    assert!(tail.iterations < cold.iterations, "warm {} cold {}", tail.iterations, cold.iterations);
    // The bounds can move (MPC): a tighter upper bound becomes active.
    s.set_final_time_bounds(0.6, 1.8).unwrap();
    let capped = s.solve_warm(&tail).unwrap();
    assert_eq!(capped.status, Status::Converged);
    assert!((capped.tf - 1.8).abs() < 1e-9, "tf = {}", capped.tf);
    // ... and past t0 they cannot.
    assert!(matches!(
        s.set_final_time_bounds(0.4, 2.0),
        Err(OcpError::InvalidSettings { field: "tf_bounds", .. })
    ));
}

#[test]
fn free_final_time_input_errors_name_the_field() {
    let base = || {
        Ocp::builder(DoubleIntegrator, TimeEnergy { time_weight: 1.0, energy_weight: 1.0 })
            .horizon(1.0, 3.0)
            .initial_state(Vector2::new(1.0, 0.0))
    };
    let field = |r: Result<_, OcpError>| match r {
        Err(OcpError::InvalidSettings { field, .. }) => field,
        Err(e) => panic!("wrong error {e}"),
        Ok(_) => panic!("accepted"),
    };
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    assert_eq!(field(base().free_final_time(1.0, 5.0).build()), "tf_bounds", "tf_lo = t0");
    assert_eq!(field(base().free_final_time(0.5, 5.0).build()), "tf_bounds", "tf_lo < t0");
    assert_eq!(field(base().free_final_time(nan, 5.0).build()), "tf_bounds");
    assert_eq!(field(base().free_final_time(2.0, inf).build()), "tf_bounds");
    assert_eq!(field(base().free_final_time(2.0, nan).build()), "tf_bounds");
    assert_eq!(field(base().free_final_time(4.0, 2.0).build()), "tf_bounds", "lo > hi");
    assert_eq!(field(base().free_final_time(3.5, 5.0).build()), "tf", "guess below the bounds");
    assert_eq!(field(base().free_final_time(1.5, 2.5).build()), "tf", "guess above the bounds");
    // lo = hi is a (degenerate but valid) fixed final time.
    assert!(base().free_final_time(3.0, 3.0).build().is_ok());
    // The solver's setters check the same things.
    let ocp = base().free_final_time(2.0, 5.0).terminal_state(Vector2::zeros()).build().unwrap();
    let mut s = LglSolver::new(ocp, lgl(8, Form::Integral), sqp()).unwrap();
    assert!(matches!(s.set_horizon(1.0, 6.0), Err(OcpError::InvalidSettings { field: "tf", .. })));
    assert!(matches!(s.set_horizon(2.5, 3.0), Err(OcpError::InvalidSettings { field: "tf_bounds", .. })));
    assert!(matches!(
        s.set_final_time_bounds(3.0, 2.0),
        Err(OcpError::InvalidSettings { field: "tf_bounds", .. })
    ));
    // Fixing a free final time changes the NLP's structure: refused, solver unchanged.
    assert!(matches!(s.set_final_time_bounds(3.0, 3.0), Err(OcpError::Dimension { .. })));
    assert_eq!(s.transcription().ocp().tf_bounds, Some((2.0, 5.0)));
    assert_eq!(s.solve_cold().unwrap().status, Status::Converged);
    // A fixed-time problem has no final-time bounds to move.
    let fixed = base().build().unwrap();
    let mut s = LglSolver::new(fixed, lgl(8, Form::Integral), SqpSettings::default()).unwrap();
    assert!(matches!(
        s.set_final_time_bounds(2.0, 5.0),
        Err(OcpError::InvalidSettings { field: "tf_bounds", .. })
    ));
    assert_eq!(s.transcription().final_time_index(), None);
}
