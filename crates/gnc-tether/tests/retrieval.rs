//! The retrieval benchmark (spec §7): convergence in N, re-integration defects, the
//! infeasible variant, deployment, and the warm-started receding-horizon re-solve.

use gnc::dynamics::Dynamics;
use gnc::integrate::{Dp54, Dp54Settings};
use gnc::ocp::{LglSettings, LglSolution, SqpSettings, Status};
use gnc_tether::bench_ocp::{WARM_PERTURBATION, WARM_TAU0};
use gnc_tether::retrieval::{TransferProblem, solve};
use gnc_tether::rigid::ClassicTether;
use nalgebra::{DVector, Vector1, Vector4};

fn lgl(n: usize) -> LglSettings {
    LglSettings { nodes: n, ..Default::default() }
}

fn retrieval(n: usize) -> LglSolution<4, 1> {
    let sol = solve(&TransferProblem::retrieval(), lgl(n), SqpSettings::default()).unwrap();
    assert_eq!(
        sol.status,
        Status::Converged,
        "N = {n}: {:?} after {} iterations",
        sol.status,
        sol.iterations
    );
    sol
}

#[test]
fn cost_converges_with_n() {
    let j32 = retrieval(32).cost;
    let j64 = retrieval(64).cost;
    let rel = (j32 - j64).abs() / j64;
    assert!(rel < 1e-8, "J32 = {j32}, J64 = {j64}, rel {rel:e}");
    // The coarse solution is visibly different (the test can fail): N = 8 is not converged.
    let j8 = retrieval(8).cost;
    assert!((j8 - j64).abs() / j64 > 1e-8, "J8 = {j8}");
}

#[test]
fn boundary_conditions_and_bounds_hold() {
    let sol = retrieval(32);
    let p = TransferProblem::retrieval();
    assert!((sol.x[0] - p.x0).amax() < 1e-12);
    assert!((sol.x[32] - p.xf).amax() < 1e-8);
    assert!(sol.u.iter().all(|u| u[0] >= p.u_min - 1e-9));
    assert!(sol.kkt() < 1e-8);
}

/// Integrate from each node state to the next node with the interpolated control.
fn max_defect(sol: &LglSolution<4, 1>) -> f64 {
    let settings = Dp54Settings { rtol: 1e-12, atol: 1e-14, ..Default::default() };
    let f = |t: f64, x: &DVector<f64>| {
        let xs = Vector4::new(x[0], x[1], x[2], x[3]);
        let u: Vector1<f64> = sol.control_at(t);
        let d = ClassicTether.f(t, &xs, &u);
        DVector::from_column_slice(d.as_slice())
    };
    let mut worst = 0.0f64;
    for k in 0..sol.t.len() - 1 {
        let mut ode =
            Dp54::new(sol.t[k], DVector::from_column_slice(sol.x[k].as_slice()), settings.clone()).unwrap();
        ode.integrate_to(&f, sol.t[k + 1], &mut []).unwrap();
        let e = (ode.y() - DVector::from_column_slice(sol.x[k + 1].as_slice())).amax();
        worst = worst.max(e);
    }
    worst
}

#[test]
fn reintegration_defects_are_small_at_n32() {
    let sol = retrieval(32);
    let d = max_defect(&sol);
    assert!(d < 1e-6, "max local defect {d:e}");
    // At N = 8 the polynomial cannot carry the solution: the defects are large (can fail).
    let coarse = retrieval(8);
    assert!(max_defect(&coarse) > 1e-6);
}

#[test]
fn upper_tension_bound_three_is_infeasible() {
    let p = TransferProblem { u_max: Some(3.0), ..TransferProblem::retrieval() };
    let t = std::time::Instant::now();
    let sol = solve(&p, lgl(32), SqpSettings::default()).unwrap();
    assert_eq!(sol.status, Status::Infeasible, "{:?} after {} iterations", sol.status, sol.iterations);
    assert!(sol.iterations < SqpSettings::default().max_iter);
    assert!(t.elapsed().as_secs_f64() < 30.0);
    // A generous bound is feasible and inactive: the same optimum.
    let p = TransferProblem { u_max: Some(10.0), ..TransferProblem::retrieval() };
    let loose = solve(&p, lgl(32), SqpSettings::default()).unwrap();
    assert_eq!(loose.status, Status::Converged);
    let free = retrieval(32);
    assert!((loose.cost - free.cost).abs() < 1e-9 * free.cost);
}

#[test]
fn deployment_converges() {
    let a = solve(&TransferProblem::deployment(), lgl(32), SqpSettings::default()).unwrap();
    assert_eq!(a.status, Status::Converged, "after {} iterations", a.iterations);
    let b = solve(&TransferProblem::deployment(), lgl(48), SqpSettings::default()).unwrap();
    assert_eq!(b.status, Status::Converged);
    assert!((a.cost - b.cost).abs() < 1e-8 * b.cost, "{} vs {}", a.cost, b.cost);
    assert!((a.x[32][2] - 1.0).abs() < 1e-8);
}

#[test]
fn warm_started_receding_horizon_resolve() {
    let p = TransferProblem::retrieval();
    let mut s = p.solver(lgl(32), SqpSettings::default()).unwrap();
    let (x, u) = p.guess();
    let prev = s.solve_from(x, u).unwrap();
    assert_eq!(prev.status, Status::Converged);
    let x0 = prev.state_at(WARM_TAU0) + Vector4::from(WARM_PERTURBATION);
    s.set_horizon(WARM_TAU0, p.tauf).unwrap();
    s.set_initial_state(&x0).unwrap();
    let warm = s.solve_warm(&prev).unwrap();
    assert_eq!(warm.status, Status::Converged);
    // Same answer as a cold solve of the shifted problem, in fewer iterations.
    let q = TransferProblem { tau0: WARM_TAU0, x0, ..p };
    let cold = solve(&q, lgl(32), SqpSettings::default()).unwrap();
    assert_eq!(cold.status, Status::Converged);
    assert!((warm.cost - cold.cost).abs() < 1e-8 * cold.cost, "{} vs {}", warm.cost, cold.cost);
    assert!(warm.iterations < cold.iterations, "warm {} cold {}", warm.iterations, cold.iterations);
    assert!((warm.x[0] - x0).amax() < 1e-12);
}

#[test]
fn receding_horizon_sequence_stays_warm() {
    // The MPC pattern: every 0.5 rad the horizon start moves on, the plant has drifted from the
    // plan (the bench's perturbation, alternating in sign), and the re-solve starts from the
    // last solution. Each must converge in a few Newton steps and start at the new state.
    let p = TransferProblem::retrieval();
    let mut s = p.solver(lgl(32), SqpSettings::default()).unwrap();
    let (x, u) = p.guess();
    let mut prev = s.solve_from(x, u).unwrap();
    for step in 1..=10 {
        let tau0 = 0.5 * step as f64;
        let sign = if step % 2 == 0 { -1.0 } else { 1.0 };
        let x0 = prev.state_at(tau0) + sign * Vector4::from(WARM_PERTURBATION);
        s.set_horizon(tau0, p.tauf).unwrap();
        s.set_initial_state(&x0).unwrap();
        let sol = s.solve_warm(&prev).unwrap();
        assert_eq!(sol.status, Status::Converged, "τ0 = {tau0}: {} iterations", sol.iterations);
        assert!(sol.iterations <= 5, "τ0 = {tau0}: {} iterations", sol.iterations);
        assert!((sol.x[0] - x0).amax() < 1e-12);
        assert!(sol.kkt() < 1e-8, "τ0 = {tau0}: KKT {}", sol.kkt());
        println!("τ0 = {tau0}: J = {:.6e}, {} iterations", sol.cost, sol.iterations);
        prev = sol;
    }
}

#[test]
fn differential_form_reaches_the_same_optimum() {
    use gnc::ocp::Form;
    // With the default settings (the SQP's equality-row augmentation handles the negative
    // curvature on the differential form's first defect row) and with the objective-Hessian
    // fallback: the same optimum.
    let i = retrieval(40);
    for sqp in [SqpSettings::default(), SqpSettings { indefinite_fallback: true, ..Default::default() }] {
        let d =
            solve(&TransferProblem::retrieval(), LglSettings { nodes: 40, form: Form::Differential }, sqp)
                .unwrap();
        assert_eq!(d.status, Status::Converged, "after {} iterations", d.iterations);
        assert!((d.cost - i.cost).abs() < 1e-8 * i.cost, "differential {} vs integral {}", d.cost, i.cost);
    }
}

#[test]
fn converges_from_poor_guesses() {
    // Guesses far from the optimum (the default linear interpolation converges in 8
    // iterations at N = 32): the trust region of the SQP keeps the steps where the
    // linearisation holds. Without it (measured) only 5 of these 9 converge within 100
    // iterations. (θ = 1 rad constant along the horizon still does not converge at any N.)
    let p = TransferProblem::retrieval();
    type Guess = (&'static str, fn(f64) -> Vector4<f64>, fn(f64) -> Vector1<f64>);
    let guesses: [Guess; 3] = [
        ("constant x0, u = 0", |_| Vector4::new(0.0, 0.0, 1.0, 0.0), |_| Vector1::new(0.0)),
        ("constant xf, u = 1", |_| Vector4::new(0.0, 0.0, 0.1, 0.0), |_| Vector1::new(1.0)),
        (
            "swinging θ, u = 3",
            |t| Vector4::new(0.5 * t.sin(), 0.5 * t.cos(), 1.0 - 0.09 * t, -0.09),
            |_| Vector1::new(3.0),
        ),
    ];
    for n in [16, 32, 64] {
        let reference = retrieval(n).cost;
        for (name, x, u) in guesses {
            let mut s = p.solver(lgl(n), SqpSettings::default()).unwrap();
            let sol = s.solve_from(x, u).unwrap();
            println!("N = {n} {name}: {:?}, {} iterations", sol.status, sol.iterations);
            assert_eq!(sol.status, Status::Converged, "N = {n} {name}: {} iterations", sol.iterations);
            assert!((sol.cost - reference).abs() < 1e-8 * reference, "N = {n} {name}: J = {}", sol.cost);
        }
    }
    // From the default guess the region never activates: the same iterates without it.
    let (x, u) = p.guess();
    let with = p.solver(lgl(32), SqpSettings::default()).unwrap().solve_from(&x, &u).unwrap();
    let set = SqpSettings { trust_region: false, ..Default::default() };
    let without = p.solver(lgl(32), set).unwrap().solve_from(&x, &u).unwrap();
    assert_eq!((with.iterations, with.cost), (without.iterations, without.cost));
}

#[test]
fn the_reel_form_has_the_tension_forms_optimum() {
    // Same problem, the input changed by Λ″ = Λ[(θ′+1)² − 1 + 3cos²θ] − u_T: same J*, same
    // states, and the reel form's implied tension is the tension form's control. Both solves
    // converge to the SQP's tolerances, so they agree to about those (1e-6 relative on J*).
    use gnc_tether::retrieval::solve_reel;
    use gnc_tether::rigid::ClassicReelTether;
    let p = TransferProblem::retrieval();
    let a = retrieval(32);
    let b = solve_reel(&p, lgl(32), SqpSettings::default()).unwrap();
    assert_eq!(b.status, Status::Converged);
    assert!((a.cost - b.cost).abs() <= 1e-6 * a.cost, "J {} vs {}", a.cost, b.cost);
    for k in 0..a.t.len() {
        assert!((a.x[k] - b.x[k]).amax() < 1e-5, "node {k}");
        assert!((ClassicReelTether::tension(&b.x[k], b.u[k][0]) - a.u[k][0]).abs() < 1e-4, "node {k}");
    }
}
