//! Linear MPC: equivalence with LQR, constraints, soft constraints, Δu cost, control horizon,
//! warm starts, fallback on a failed QP, typed errors — on both QP backends.

use gnc::control::mpc_linear::{
    LinearMpc, LinearMpcSettings, MpcError, MpcModel, MpcSolver, MpcStatus, QpFailure, SlackMode, Terminal,
};
use gnc::control::riccati::{dare, dlqr_gain};
use nalgebra::{DMatrix, DVector};

const SOLVERS: [MpcSolver; 3] =
    [MpcSolver::CondensedActiveSet, MpcSolver::DenseActiveSet, MpcSolver::Clarabel];

/// Tolerance on a plan: the active set is exact; the interior point stops at its 1e-8 gaps.
fn tol(solver: MpcSolver) -> f64 {
    match solver {
        MpcSolver::CondensedActiveSet | MpcSolver::DenseActiveSet => 1e-8,
        MpcSolver::Clarabel => 1e-5,
    }
}

/// Double integrator at h = 0.1 s.
fn double_integrator() -> MpcModel {
    let h = 0.1;
    MpcModel {
        a: DMatrix::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]),
        b: DMatrix::from_row_slice(2, 1, &[0.5 * h * h, h]),
        q: DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 0.5])),
        r: DMatrix::identity(1, 1) * 0.1,
        ..MpcModel::zeros(2, 1)
    }
}

/// Three lightly coupled, damped double integrators at 60 Hz (6 states, 3 inputs).
fn six_by_three() -> MpcModel {
    let h = 1.0 / 60.0;
    let mut a = DMatrix::identity(6, 6);
    let mut b = DMatrix::zeros(6, 3);
    for i in 0..3 {
        a[(i, 3 + i)] = h;
        a[(3 + i, 3 + i)] = 1.0 - 0.1 * h;
        b[(i, i)] = 0.5 * h * h;
        b[(3 + i, i)] = h;
    }
    a[(3, 2)] = 0.2 * h;
    a[(4, 0)] = -0.1 * h;
    b[(5, 0)] = 0.05 * h;
    MpcModel {
        a,
        b,
        c: DVector::from_vec(vec![0.0, 0.0, 0.0, 0.0, 0.0, -9.81 / 60.0]),
        q: DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 10.0, 10.0, 1.0, 1.0, 1.0])),
        r: DMatrix::identity(3, 3) * 0.01,
        ..MpcModel::zeros(6, 3)
    }
}

/// The MPC objective evaluated by simulating the model directly (the test's oracle).
fn objective(
    model: &MpcModel,
    n: usize,
    m: usize,
    x0: &[f64],
    plan: &[f64],
    reference: &[f64],
    u_prev: &[f64],
) -> f64 {
    let (nx, nu) = (model.a.nrows(), model.b.ncols());
    let p = model.p.clone().unwrap_or_else(|| model.q.clone());
    let mut x = DVector::from_column_slice(x0);
    let mut up = DVector::from_column_slice(u_prev);
    let mut j = 0.0;
    for k in 0..n {
        let blk = k.min(m - 1);
        let u = DVector::from_column_slice(&plan[blk * nu..(blk + 1) * nu]);
        j += 0.5 * (u.transpose() * &model.r * &u)[0];
        if k < m {
            let du = &u - &up;
            j += 0.5 * (du.transpose() * &model.s * &du)[0];
        }
        up = u.clone();
        x = &model.a * &x + &model.b * &u + &model.c;
        let e = &x - DVector::from_column_slice(&reference[k * nx..(k + 1) * nx]);
        let w = if k == n - 1 { &p } else { &model.q };
        j += 0.5 * (e.transpose() * w * &e)[0];
    }
    j
}

/// ‖∇J‖∞ at the plan by central differences (exact for a quadratic, up to rounding).
fn gradient_norm(
    model: &MpcModel,
    n: usize,
    m: usize,
    x0: &[f64],
    plan: &[f64],
    reference: &[f64],
    u_prev: &[f64],
) -> f64 {
    let d = 1e-3;
    let mut worst: f64 = 0.0;
    for i in 0..plan.len() {
        let mut up = plan.to_vec();
        let mut dn = plan.to_vec();
        up[i] += d;
        dn[i] -= d;
        let g = (objective(model, n, m, x0, &up, reference, u_prev)
            - objective(model, n, m, x0, &dn, reference, u_prev))
            / (2.0 * d);
        worst = worst.max(g.abs());
    }
    worst
}

fn settings(n: usize, m: usize, solver: MpcSolver) -> LinearMpcSettings {
    LinearMpcSettings { horizon: n, control_horizon: m, solver, ..Default::default() }
}

#[test]
fn unconstrained_mpc_with_dare_terminal_equals_lqr() {
    for solver in SOLVERS {
        let mut model = six_by_three();
        model.c.fill(0.0);
        let p = dare(&model.a, &model.b, &model.q, &model.r).unwrap();
        let k = dlqr_gain(&model.a, &model.b, &model.r, &p).unwrap();
        model.p = Some(p);
        for n in [1, 5, 30] {
            let mut mpc = LinearMpc::new(model.clone(), settings(n, n, solver)).unwrap();
            let x0 = [1.0, -2.0, 0.5, 0.3, 0.0, -1.0];
            assert_eq!(mpc.step(&x0).unwrap(), MpcStatus::Solved);
            let u_lqr = -(&k * DVector::from_column_slice(&x0));
            let err = (DVector::from_column_slice(mpc.input()) - &u_lqr).amax();
            assert!(err < tol(solver) * u_lqr.amax().max(1.0), "{solver:?} N = {n}: {err}");
        }
    }
}

#[test]
fn unconstrained_optimum_with_delta_u_reference_affine_and_control_horizon() {
    // ∇J = 0 at the plan, J simulated directly: covers Δu, the held inputs after M, the
    // reference trajectory and the affine term.
    for solver in SOLVERS {
        for (m, s_weight, r_weight) in [(30, 0.0, 0.01), (30, 1.0, 0.0), (4, 0.5, 0.01), (1, 0.0, 0.01)] {
            let mut model = six_by_three();
            model.s = DMatrix::identity(3, 3) * s_weight;
            model.r = DMatrix::identity(3, 3) * r_weight;
            let n = 30;
            let mut mpc = LinearMpc::new(model.clone(), settings(n, m, solver)).unwrap();
            let reference: Vec<f64> =
                (0..n).flat_map(|k| [1.0, 0.01 * k as f64, -0.5, 0.0, 0.6, 0.0]).collect();
            mpc.set_reference(&reference).unwrap();
            let u_prev = [0.3, -0.2, 9.0];
            mpc.set_previous_input(&u_prev).unwrap();
            let x0 = [0.1, 0.2, -0.1, 0.0, 0.5, -0.3];
            assert_eq!(mpc.step(&x0).unwrap(), MpcStatus::Solved);
            assert_eq!(mpc.plan().len(), m * 3);
            let g = gradient_norm(&model, n, m, &x0, mpc.plan(), &reference, &u_prev);
            let scale = 1.0 + objective(&model, n, m, &x0, mpc.plan(), &reference, &u_prev);
            assert!(g < 1e3 * tol(solver) * scale, "{solver:?} M = {m}, S = {s_weight}: ∇J {g}");
        }
    }
}

#[test]
fn delta_u_cost_smooths_the_moves() {
    // A large S keeps the first move near the previous input and the plan smooth, compared
    // with the same problem without it.
    let run = |s_weight: f64| {
        let mut model = double_integrator();
        model.r = DMatrix::identity(1, 1) * 0.01;
        model.s = DMatrix::identity(1, 1) * s_weight;
        let mut mpc = LinearMpc::new(model, settings(20, 20, MpcSolver::DenseActiveSet)).unwrap();
        mpc.set_previous_input(&[0.7]).unwrap();
        mpc.step(&[1.0, 0.0]).unwrap();
        let plan = mpc.plan().to_vec();
        let jump = (plan[0] - 0.7).abs();
        let roughness = plan.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
        (jump, roughness)
    };
    let (jump0, rough0) = run(0.0);
    let (jump1, rough1) = run(100.0);
    assert!(jump1 < 0.25 * jump0, "first move: {jump1} vs {jump0} without Δu cost");
    assert!(rough1 < 0.25 * rough0, "largest change: {rough1} vs {rough0}");
}

#[test]
fn active_input_bounds_are_respected_and_both_backends_agree() {
    let mut model = double_integrator();
    model.u_min = DVector::from_element(1, -0.5);
    model.u_max = DVector::from_element(1, 0.8);
    let mut plans = Vec::new();
    for solver in SOLVERS {
        let mut mpc = LinearMpc::new(model.clone(), settings(20, 10, solver)).unwrap();
        assert_eq!(mpc.step(&[5.0, 0.0]).unwrap(), MpcStatus::Solved);
        let plan = mpc.plan().to_vec();
        assert!(plan.iter().all(|&u| (-0.5 - 1e-9..=0.8 + 1e-9).contains(&u)), "{plan:?}");
        assert!((plan[0] + 0.5).abs() < 1e-7, "the lower bound is active first: {}", plan[0]);
        plans.push(plan);
        // Tighter bounds at run time: only the right-hand sides change.
        mpc.set_input_bounds(&[-0.25], &[0.8]).unwrap();
        assert_eq!(mpc.step(&[5.0, 0.0]).unwrap(), MpcStatus::Solved);
        assert!((mpc.plan()[0] + 0.25).abs() < 1e-7, "{solver:?}: new bound active: {}", mpc.plan()[0]);
        assert!(matches!(mpc.set_input_bounds(&[-0.25], &[f64::INFINITY]), Err(MpcError::Bounds { .. })));
        assert!(matches!(mpc.set_state_bounds(&[0.0], &[1.0]), Err(MpcError::Dimension { .. })));
    }
    for other in &plans[1..] {
        let diff = plans[0].iter().zip(other).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(diff < 1e-5, "backends differ by {diff}");
    }
}

#[test]
fn soft_state_constraints_hold_when_feasible_and_relax_when_not() {
    for solver in SOLVERS {
        let mut model = double_integrator();
        model.u_min = DVector::from_element(1, -1.0);
        model.u_max = DVector::from_element(1, 1.0);
        model.x_max = DVector::from_vec(vec![f64::INFINITY, 0.5]);
        model.x_min = DVector::from_vec(vec![f64::NEG_INFINITY, -0.5]);
        let mut mpc = LinearMpc::new(model.clone(), settings(30, 30, solver)).unwrap();
        assert_eq!(mpc.soft_components(), &[1]);
        // Feasible: going from x = −5 to 0 wants |v| > 0.5; the exact (ℓ1) penalty keeps v ≤ 0.5.
        assert_eq!(mpc.step(&[-5.0, 0.0]).unwrap(), MpcStatus::Solved);
        let vmax = mpc.predicted_states().chunks(2).map(|x| x[1]).fold(f64::NEG_INFINITY, f64::max);
        assert!(vmax <= 0.5 + 1e2 * tol(solver), "{solver:?}: v reaches {vmax}");
        assert!(mpc.slacks()[0] < 1e2 * tol(solver), "{solver:?}: slack {}", mpc.slacks()[0]);
        // Infeasible as hard constraints: v₀ = 2 with |u| ≤ 1 cannot be below 0.5 at once
        // (v₁ ≥ 1.9). The slack takes the largest violation over the horizon, v₁ − 0.5 = 1.4.
        let mut mpc = LinearMpc::new(model, settings(30, 30, solver)).unwrap();
        assert_eq!(mpc.step(&[0.0, 2.0]).unwrap(), MpcStatus::Solved);
        let states = mpc.predicted_states();
        let worst = states.chunks(2).map(|x| x[1] - 0.5).fold(f64::NEG_INFINITY, f64::max);
        assert!((worst - 1.4).abs() < 1e2 * tol(solver), "{solver:?}: worst violation {worst}");
        assert!((mpc.slacks()[0] - worst).abs() < 1e2 * tol(solver), "{solver:?}: slack {}", mpc.slacks()[0]);
        assert!((mpc.input()[0] + 1.0).abs() < 1e2 * tol(solver), "{solver:?}: brakes fully");
    }
}

#[test]
fn per_stage_slacks_pay_each_stage_violation() {
    // v₀ = 2 above the soft bound 0.5 with |u| ≤ 1: full braking, and each stage's slack is its
    // own violation max(0, v_k − 0.5), vanishing once v is back under the bound.
    for solver in SOLVERS {
        let mut model = double_integrator();
        model.u_min = DVector::from_element(1, -1.0);
        model.u_max = DVector::from_element(1, 1.0);
        model.x_max = DVector::from_vec(vec![f64::INFINITY, 0.5]);
        let s = LinearMpcSettings { slack_mode: SlackMode::PerStage, ..settings(30, 30, solver) };
        let mut mpc = LinearMpc::new(model, s).unwrap();
        assert_eq!(mpc.qp_size().0, 30 + 30);
        assert_eq!(mpc.step(&[0.0, 2.0]).unwrap(), MpcStatus::Solved);
        let states = mpc.predicted_states();
        let slacks = mpc.slacks();
        assert_eq!(slacks.len(), 30);
        for (k, x) in states.chunks(2).enumerate() {
            let violation = (x[1] - 0.5).max(0.0);
            assert!(
                (slacks[k] - violation).abs() < 1e2 * tol(solver),
                "{solver:?} stage {}: {} vs {violation}",
                k + 1,
                slacks[k]
            );
        }
        assert!((slacks[0] - 1.4).abs() < 1e2 * tol(solver));
        assert!(slacks[29] < 1e2 * tol(solver), "{solver:?}: back under the bound by the end");
    }
}

#[test]
fn terminal_equality_is_met_and_failure_falls_back_on_the_shifted_plan() {
    for solver in SOLVERS {
        let mut model = double_integrator();
        model.u_min = DVector::from_element(1, -1.0);
        model.u_max = DVector::from_element(1, 1.0);
        let s = LinearMpcSettings { terminal: Terminal::Equality, ..settings(20, 20, solver) };
        let mut mpc = LinearMpc::new(model, s).unwrap();
        assert_eq!(mpc.step(&[0.5, 0.0]).unwrap(), MpcStatus::Solved);
        let xn = &mpc.predicted_states()[38..40];
        assert!(xn[0].abs() < 1e2 * tol(solver) && xn[1].abs() < 1e2 * tol(solver), "{solver:?}: x_N {xn:?}");
        let prev = mpc.plan().to_vec();
        // From x = 50 the origin is out of reach in 2 s with |u| ≤ 1: infeasible.
        let st = mpc.step(&[50.0, 0.0]).unwrap();
        assert_eq!(st, MpcStatus::Fallback(QpFailure::Infeasible), "{solver:?}");
        assert_eq!(mpc.fallbacks(), 1);
        assert_eq!(&mpc.plan()[..19], &prev[1..], "{solver:?}: shifted plan");
        assert_eq!(mpc.plan()[19], prev[19]);
        // It recovers when the state comes back.
        assert_eq!(mpc.step(&[0.4, 0.0]).unwrap(), MpcStatus::Solved);
        assert_eq!(mpc.fallbacks(), 1);
    }
}

#[test]
fn a_receding_horizon_run_reproduces_cold_solves() {
    // Whatever the controller carries from step to step (warm start, previous plan) must not
    // change the solution: each step equals a fresh controller's cold solve (warm start off)
    // at the same state. The run starts far off, so input bounds and the soft velocity bounds
    // are active over much of the horizon early on.
    for solver in SOLVERS {
        // Clarabel at N = 30 takes ~10 ms a step: N = 10 covers it.
        let horizons: &[usize] = if solver == MpcSolver::Clarabel { &[10] } else { &[10, 30] };
        for &n in horizons {
            let mut model = six_by_three();
            model.u_min = DVector::from_vec(vec![-15.0, -15.0, 0.0]);
            model.u_max = DVector::from_vec(vec![15.0, 15.0, 25.0]);
            model.x_max = DVector::from_vec(vec![f64::INFINITY, f64::INFINITY, f64::INFINITY, 2.0, 2.0, 3.0]);
            model.x_min = -model.x_max.clone();
            model.s = DMatrix::identity(3, 3) * 0.01;
            let set = settings(n, n, solver);
            let cold_set = LinearMpcSettings { warm_start: false, ..set.clone() };
            let hover = [0.0, 0.0, 9.81];
            let target = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0];
            let mut mpc = LinearMpc::new(model.clone(), set.clone()).unwrap();
            mpc.set_reference_constant(&target).unwrap();
            mpc.set_input_reference(&hover).unwrap();
            let mut x = DVector::from_vec(vec![-4.0, 3.0, 6.0, 0.0, 1.5, -2.0]);
            let mut saturated_steps = 0;
            for step in 0..600 {
                let u_prev = mpc.plan()[..3].to_vec();
                assert_eq!(mpc.step(x.as_slice()).unwrap(), MpcStatus::Solved);
                if mpc.plan().iter().any(|u| u.abs() > 15.0 - 1e-6) {
                    saturated_steps += 1;
                }
                if step % 10 == 0 {
                    let mut cold = LinearMpc::new(model.clone(), cold_set.clone()).unwrap();
                    cold.set_reference_constant(&target).unwrap();
                    cold.set_input_reference(&hover).unwrap();
                    cold.set_previous_input(&u_prev).unwrap();
                    cold.step(x.as_slice()).unwrap();
                    let diff =
                        mpc.plan().iter().zip(cold.plan()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                    assert!(diff < 1e2 * tol(solver), "{solver:?} N = {n} step {step}: {diff}");
                }
                let u = DVector::from_column_slice(mpc.input());
                x = &model.a * &x + &model.b * &u + &model.c;
            }
            assert!(saturated_steps > 20, "{solver:?} N = {n}: the run never saturates ({saturated_steps})");
            assert!((0..3).all(|i| (x[i] - 1.0).abs() < 0.2), "{solver:?} N = {n}: did not converge: {x}");
        }
    }
}

#[test]
fn ltv_model_update_equals_a_fresh_controller() {
    let model = six_by_three();
    let mut other = model.clone();
    other.a[(0, 1)] = 0.05;
    other.b[(2, 1)] = 0.01;
    other.c[3] = 0.2;
    for solver in SOLVERS {
        let mut mpc = LinearMpc::new(model.clone(), settings(10, 5, solver)).unwrap();
        mpc.step(&[1.0; 6]).unwrap();
        mpc.set_model(&other.a, &other.b, &other.c).unwrap();
        mpc.set_previous_input(&[0.0; 3]).unwrap();
        mpc.step(&[1.0; 6]).unwrap();
        let mut fresh = LinearMpc::new(other.clone(), settings(10, 5, solver)).unwrap();
        fresh.step(&[1.0; 6]).unwrap();
        let diff = mpc.plan().iter().zip(fresh.plan()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(diff < 1e2 * tol(solver), "{solver:?}: {diff}");
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let model = double_integrator();
    let bad = LinearMpcSettings { horizon: 5, control_horizon: 6, ..Default::default() };
    assert!(
        matches!(LinearMpc::new(model.clone(), bad), Err(MpcError::Settings(e)) if e.key == "control_horizon")
    );
    // No weight on anything: H = 0.
    let mut singular = model.clone();
    singular.r = DMatrix::zeros(1, 1);
    singular.q = DMatrix::zeros(2, 2);
    assert_eq!(LinearMpc::new(singular, LinearMpcSettings::default()).unwrap_err(), MpcError::NotConvex);
    let mut crossed = model.clone();
    crossed.u_min = DVector::from_element(1, 1.0);
    crossed.u_max = DVector::from_element(1, -1.0);
    assert_eq!(
        LinearMpc::new(crossed, LinearMpcSettings::default()).unwrap_err(),
        MpcError::Bounds { what: "u", index: 0 }
    );
    let mut wrong = model.clone();
    wrong.q = DMatrix::identity(3, 3);
    assert!(matches!(LinearMpc::new(wrong, LinearMpcSettings::default()), Err(MpcError::Dimension { .. })));
    let mut mpc = LinearMpc::new(model, LinearMpcSettings::default()).unwrap();
    assert!(matches!(mpc.step(&[1.0]), Err(MpcError::Dimension { what: "x0", .. })));
    assert_eq!(mpc.step(&[f64::NAN, 0.0]), Err(MpcError::NonFinite("x0")));
    assert!(mpc.set_reference(&[0.0; 3]).is_err());
    // Finite but overflowing: a numerical fallback, not a NaN plan.
    for solver in SOLVERS {
        let mut mpc = LinearMpc::new(double_integrator(), settings(10, 10, solver)).unwrap();
        assert_eq!(mpc.step(&[1e308, 1e308]).unwrap(), MpcStatus::Fallback(QpFailure::Numerical));
        assert!(mpc.input().iter().all(|u| u.is_finite()));
    }
}
