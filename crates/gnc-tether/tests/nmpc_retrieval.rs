//! The NMPC driver (`gnc::control::nmpc`) on the retrieval benchmark with the rigid tether as
//! truth: receding-horizon convergence, control continuity with prediction, the jump without
//! it, the keep-last-control fallback and the soft-terminal switch.

use gnc::control::nmpc::{
    ComputeDelay, HorizonPolicy, IterationMode, Nmpc, NmpcSettings, SoftReason, TerminalPenalty,
    UpdateStrategy,
};
use gnc::dynamics::Dynamics;
use gnc::ocp::{LglSettings, LglSolution, NoPath, SqpSettings, Status};
use gnc_tether::retrieval::{LengthAccelerationCost, TransferProblem, solve};
use gnc_tether::rigid::ClassicTether;
use nalgebra::Vector4;

type Driver = Nmpc<ClassicTether, LengthAccelerationCost, NoPath, 4, 1, 0>;

const NODES: usize = 24;

fn lgl() -> LglSettings {
    LglSettings { nodes: NODES, ..Default::default() }
}

fn reference(p: &TransferProblem) -> LglSolution<4, 1> {
    let sol = solve(p, lgl(), SqpSettings::default()).unwrap();
    assert_eq!(sol.status, Status::Converged);
    sol
}

fn driver(settings: NmpcSettings<4>, sqp: SqpSettings) -> Driver {
    let p = TransferProblem::retrieval();
    Nmpc::new(p.ocp().unwrap(), reference(&p), lgl(), sqp, settings).unwrap()
}

/// One sample of the truth (the rigid model) under the driver's control, RK4 with the
/// control read at the stage times.
fn advance(nmpc: &Driver, t: f64, x: &Vector4<f64>, dt: f64) -> Vector4<f64> {
    let steps = 8;
    let h = dt / steps as f64;
    let f = |s: f64, x: &Vector4<f64>| ClassicTether.f(s, x, &nmpc.control(s));
    let mut x = *x;
    for k in 0..steps {
        let s = t + k as f64 * h;
        let k1 = f(s, &x);
        let k2 = f(s + 0.5 * h, &(x + k1 * (0.5 * h)));
        let k3 = f(s + 0.5 * h, &(x + k2 * (0.5 * h)));
        let k4 = f(s + h, &(x + k3 * h));
        x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
    }
    x
}

/// Closed loop from x0 over [0, t_end] with sample time dt; returns the final state and the
/// largest control jump at the plan activations (old plan against new plan at that time).
fn run(nmpc: &mut Driver, x0: Vector4<f64>, dt: f64, t_end: f64) -> (Vector4<f64>, f64) {
    let (mut t, mut x) = (0.0, x0);
    let mut jump = 0.0f64;
    while t < t_end - 1e-9 {
        let before = nmpc.plan_at(t).clone();
        let r = nmpc.update(t, &x).unwrap();
        if let Some(at) = r.activation {
            let old = before.control(at, nmpc.settings().interpolation)[0];
            jump = jump.max((nmpc.control(at)[0] - old).abs());
        }
        x = advance(nmpc, t, &x, dt);
        t += dt;
    }
    (x, jump)
}

fn receding(mode: IterationMode) -> NmpcSettings<4> {
    NmpcSettings {
        sample_time: 0.1,
        t_crit: 4.0,
        mode,
        terminal_weight: nalgebra::Matrix4::identity() * 1e2,
        horizon: HorizonPolicy::Receding,
        ..Default::default()
    }
}

#[test]
fn fixed_final_time_after_t_crit_reaches_the_target_at_tf() {
    // The default horizon policy: soft terminal conditions from t_crit = 4 on, the plans still
    // end at t_f = 10, no re-solve in the last 0.05. The issue's band at t = t_f: Λ within 2 %
    // of 0.1, |θ| ≤ 0.05 rad (the rigid truth is the model, so it lands much closer).
    let settings = NmpcSettings {
        sample_time: 0.1,
        t_crit: 4.0,
        min_horizon: 0.05,
        mode: IterationMode::RealTimeIteration,
        ..Default::default()
    };
    let mut nmpc = driver(settings, SqpSettings::default());
    let (x, jump) = run(&mut nmpc, Vector4::new(THETA0, 0.0, 1.0, 0.0), 0.1, 10.0);
    println!("fixed final time: x(10) = {x:?}, {:?}", nmpc.stats());
    assert!((x[2] - 0.1).abs() <= 0.002, "Λ = {}", x[2]);
    assert!(x[0].abs() <= 0.05, "θ = {}", x[0]);
    assert_eq!(nmpc.stats().soft_reason, Some(SoftReason::CriticalTime));
    assert_eq!(nmpc.stats().fallbacks, 0);
    assert_eq!(jump, 0.0);
}

#[test]
fn issue_11_stale_plan_an_update_an_ulp_early_still_promotes_the_due_plan() {
    // The driver dates a predicted plan t_i + Δ; a caller whose clock gives t_{i+1} an ulp
    // before that (n·t against an accumulated sum) must still get that plan, not the one
    // before it (an exact comparison kept the older plan in force for a whole sample).
    let settings = NmpcSettings { sample_time: 0.1, ..Default::default() };
    let mut nmpc = driver(settings, SqpSettings::default());
    let x0 = Vector4::new(THETA0, 0.0, 1.0, 0.0);
    let r = nmpc.update(0.0, &x0).unwrap();
    let due = r.activation.unwrap();
    assert_eq!(due, 0.1);
    let early = f64::from_bits(due.to_bits() - 1);
    assert!(early < due);
    assert_eq!(nmpc.plan_at(early).start(), due, "the plan due at t_1 is in force at t_1 − ulp");
    let x1 = advance(&nmpc, 0.0, &x0, 0.1);
    let r = nmpc.update(early, &x1).unwrap();
    assert!(r.prepared || nmpc.settings().mode == IterationMode::FullConvergence);
    // Until the next activation the plan in force is the one that was due at t_1.
    assert_eq!(nmpc.plan_at(early).start(), due);
}

/// The initial libration error the loop must remove (rad): the reference starts at θ = 0.
const THETA0: f64 = 0.03;

#[test]
fn receding_horizon_retrieval_converges_to_the_target() {
    for mode in [IterationMode::FullConvergence, IterationMode::RealTimeIteration] {
        let mut nmpc = driver(receding(mode), SqpSettings::default());
        // The receding horizon (T = 6 from t_crit = 4 on) keeps the target T ahead, so the
        // loop approaches it over a few horizon lengths, not by τ = 10.
        let (x, jump) = run(&mut nmpc, Vector4::new(THETA0, 0.0, 1.0, 0.0), 0.1, 30.0);
        let s = nmpc.stats();
        println!("{mode:?}: x = {x:?}, {s:?}, jump {jump:e}");
        // The issue's acceptance: Λ within 2 % of 0.1, |θ| ≤ 0.05 rad.
        assert!((x[2] - 0.1).abs() <= 0.002, "{mode:?}: Λ = {}", x[2]);
        assert!(x[0].abs() <= 0.05, "{mode:?}: θ = {}", x[0]);
        assert_eq!(s.soft_reason, Some(SoftReason::CriticalTime));
        assert!(s.soft_since.is_some_and(|t| (4.0..4.0 + 0.1 + 1e-9).contains(&t)));
        assert_eq!(s.fallbacks, 0, "{mode:?}");
        // Prediction with continuity: the first control of every plan is the control applied.
        assert_eq!(jump, 0.0, "{mode:?}");
    }
}

#[test]
fn latest_information_only_jumps_and_prediction_does_not() {
    let x0 = Vector4::new(THETA0, 0.0, 1.0, 0.0);
    let mut jumps = Vec::new();
    for strategy in [UpdateStrategy::LatestInformation, UpdateStrategy::Prediction] {
        let settings = NmpcSettings {
            sample_time: 0.1,
            strategy,
            // A third of a sample of compute delay, during which the old plan is applied.
            compute_delay: ComputeDelay::Fixed(0.03),
            ..Default::default()
        };
        let mut nmpc = driver(settings, SqpSettings::default());
        let (_, jump) = run(&mut nmpc, x0, 0.1, 3.0);
        assert_eq!(nmpc.stats().fallbacks, 0);
        jumps.push(jump);
    }
    println!("largest jump: latest information {:e}, prediction {:e}", jumps[0], jumps[1]);
    // Without prediction the first plan ignores the initial error (the reference starts at
    // θ = 0): the re-plan from the true state moves the tension by O(θ₀) = O(1e-2).
    assert!(jumps[0] > 1e-3, "latest information: {}", jumps[0]);
    assert_eq!(jumps[1], 0.0);
}

#[test]
fn failed_solves_keep_the_last_control_and_turn_the_terminal_soft() {
    // One SQP iteration cannot converge a re-solve from a perturbed state: every update fails.
    let sqp = SqpSettings { max_iter: 1, ..Default::default() };
    let settings = NmpcSettings { sample_time: 0.1, n_crit: 2, ..Default::default() };
    let p = TransferProblem::retrieval();
    let refsol = reference(&p);
    let mut nmpc = Nmpc::new(p.ocp().unwrap(), refsol.clone(), lgl(), sqp, settings.clone()).unwrap();
    let mut x = Vector4::new(THETA0, 0.0, 1.0, 0.0);
    let mut t = 0.0;
    for i in 0..5 {
        let r = nmpc.update(t, &x).unwrap();
        assert_eq!(r.activation, None, "update {i}");
        assert_eq!(r.status, Some(Status::MaxIterations));
        // The soft terminal from the n_crit-th consecutive failure on.
        assert_eq!(nmpc.is_soft(), i + 1 >= 2, "update {i}");
        x = advance(&nmpc, t, &x, 0.1);
        t += 0.1;
        // Still the reference plan (the last converged control).
        let u = nmpc.control(t)[0];
        let uref = nmpc.plan_at(t).control(t, settings.interpolation)[0];
        assert_eq!(u, uref);
        assert_eq!(nmpc.plan_at(t).solution.cost, refsol.cost);
    }
    let s = nmpc.stats();
    assert_eq!((s.updates, s.failed_solves, s.fallbacks, s.overruns), (5, 5, 5, 0));
    assert_eq!(s.max_consecutive_failures, 5);
    assert_eq!(s.soft_reason, Some(SoftReason::ConsecutiveFailures));
    // With room to converge again, the next update succeeds and resets the count.
    let mut ok = Nmpc::new(p.ocp().unwrap(), refsol, lgl(), SqpSettings::default(), settings).unwrap();
    let r = ok.update(0.0, &x).unwrap();
    assert_eq!(r.status, Some(Status::Converged));
    assert!(r.activation.is_some());
}

#[test]
fn soft_terminal_penalty_is_the_weighted_squared_error() {
    use gnc::ocp::OcpCost;
    let c = TerminalPenalty {
        inner: LengthAccelerationCost,
        target: Vector4::new(0.0, 0.0, 0.1, 0.0),
        weight: nalgebra::Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, 3.0, 4.0)),
    };
    let xf = Vector4::new(0.1, -0.2, 0.4, 0.5);
    let e = xf - c.target;
    let expect = e.dot(&(c.weight * e));
    let got = <TerminalPenalty<_, 4> as OcpCost<4, 1>>::mayer(&c, 0.0, &xf);
    assert!((got - expect).abs() <= 1e-15 * expect);
}

#[test]
fn bad_settings_and_inputs_are_errors() {
    let p = TransferProblem::retrieval();
    let refsol = reference(&p);
    let make =
        |s: NmpcSettings<4>| Nmpc::new(p.ocp().unwrap(), refsol.clone(), lgl(), SqpSettings::default(), s);
    for (s, field) in [
        (NmpcSettings { sample_time: 0.0, ..Default::default() }, "sample_time"),
        (NmpcSettings { t_crit: 10.0, ..Default::default() }, "t_crit"),
        (NmpcSettings { n_crit: 0, ..Default::default() }, "n_crit"),
        (
            NmpcSettings { terminal_weight: -nalgebra::Matrix4::identity(), ..Default::default() },
            "terminal_weight",
        ),
        (NmpcSettings { compute_delay: ComputeDelay::Fixed(-1.0), ..Default::default() }, "compute_delay"),
        (NmpcSettings { prediction_steps: 0, ..Default::default() }, "prediction_steps"),
    ] {
        match make(s) {
            Err(gnc::control::nmpc::NmpcError::InvalidSettings { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let mut n = make(NmpcSettings::default()).unwrap();
    assert!(n.update(f64::NAN, &Vector4::zeros()).is_err());
    assert!(n.update(0.0, &Vector4::new(f64::NAN, 0.0, 1.0, 0.0)).is_err());
    n.update(1.0, &Vector4::new(0.0, 0.0, 1.0, 0.0)).unwrap();
    assert!(matches!(
        n.update(0.5, &Vector4::new(0.0, 0.0, 1.0, 0.0)),
        Err(gnc::control::nmpc::NmpcError::TimeReversed { .. })
    ));
}

#[test]
fn real_time_iterations_are_prepared_one_update_ahead() {
    for strategy in [UpdateStrategy::LatestInformation, UpdateStrategy::Prediction] {
        let settings = NmpcSettings {
            sample_time: 0.1,
            strategy,
            mode: IterationMode::RealTimeIteration,
            t_crit: 4.0,
            ..Default::default()
        };
        let mut nmpc = driver(settings, SqpSettings::default());
        let (mut t, mut x) = (0.0, Vector4::new(THETA0, 0.0, 1.0, 0.0));
        for i in 0..60 {
            let r = nmpc.update(t, &x).unwrap();
            assert_eq!(r.status, Some(Status::MaxIterations), "{strategy:?} {i}");
            // Only the first update (no plan of its own yet) prepares and feeds back at once,
            // across the switch to the soft, receding phase too.
            assert_eq!(r.prepared, i > 0, "{strategy:?} {i}");
            assert!(r.activation.is_some());
            x = advance(&nmpc, t, &x, 0.1);
            t += 0.1;
        }
        assert!(nmpc.is_soft());
        assert_eq!(nmpc.stats().fallbacks, 0);
    }
}
