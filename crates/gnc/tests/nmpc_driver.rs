//! The NMPC driver on a problem with a known answer: the double integrator's minimum-energy
//! transfer, whose optimal control u = 6 − 12t is linear, so the lookup-table control is
//! exact, RK4 integrates the cubic state exactly, and the closed loop must land on the target
//! to rounding.

use gnc::control::nmpc::{Interpolation, Nmpc, NmpcSettings, UpdateStrategy};
use gnc::dynamics::Dynamics;
use gnc::ocp::{LglSettings, LglSolver, NoPath, Ocp, OcpCost, SqpSettings, Status};
use gnc::scalar::Scalar;
use nalgebra::{SVector, Vector2};

#[derive(Clone, Copy)]
struct Di;
impl Dynamics<2, 1> for Di {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0])
    }
}
#[derive(Clone, Copy)]
struct Energy;
impl OcpCost<2, 1> for Energy {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0]
    }
}

fn ocp() -> Ocp<Di, Energy, NoPath, 2, 1, 0> {
    Ocp::builder(Di, Energy)
        .horizon(0.0, 1.0)
        .initial_state(Vector2::new(0.0, 0.0))
        .terminal_state(Vector2::new(1.0, 0.0))
        .build()
        .unwrap()
}

fn lgl() -> LglSettings {
    LglSettings { nodes: 8, ..Default::default() }
}

#[test]
fn the_lookup_table_is_linear_between_nodes_and_held_outside() {
    let reference = LglSolver::new(ocp(), lgl(), SqpSettings::default()).unwrap().solve_cold().unwrap();
    let n =
        Nmpc::new(ocp(), reference.clone(), lgl(), SqpSettings::default(), NmpcSettings::default()).unwrap();
    let (t, u) = (&reference.t, &reference.u);
    for k in 0..t.len() - 1 {
        let m = 0.5 * (t[k] + t[k + 1]);
        let want = 0.5 * (u[k][0] + u[k + 1][0]);
        assert!((n.control(m)[0] - want).abs() <= 1e-14 * want.abs().max(1.0));
        assert_eq!(n.control(t[k])[0], u[k][0]);
    }
    assert_eq!(n.control(-1.0)[0], u[0][0]);
    assert_eq!(n.control(2.0)[0], u[u.len() - 1][0]);
    // The polynomial reading agrees with the analytic optimum u = 6 − 12t everywhere.
    let s = NmpcSettings { interpolation: Interpolation::Polynomial, ..Default::default() };
    let p = Nmpc::new(ocp(), reference, lgl(), SqpSettings::default(), s).unwrap();
    assert!((p.control(0.37)[0] - (6.0 - 12.0 * 0.37)).abs() < 1e-9);
}

#[test]
fn the_closed_loop_on_the_exact_model_lands_on_the_target() {
    for strategy in [UpdateStrategy::LatestInformation, UpdateStrategy::Prediction] {
        let reference = LglSolver::new(ocp(), lgl(), SqpSettings::default()).unwrap().solve_cold().unwrap();
        let dt = 0.05;
        let settings = NmpcSettings { sample_time: dt, strategy, ..Default::default() };
        let mut n = Nmpc::new(ocp(), reference, lgl(), SqpSettings::default(), settings).unwrap();
        let (mut t, mut x) = (0.0, Vector2::new(0.0, 0.0));
        for _ in 0..20 {
            let r = n.update(t, &x).unwrap();
            assert!(r.status.is_none_or(|s| s == Status::Converged), "{strategy:?} at t = {t}: {r:?}");
            // One RK4 step per sample: exact for the cubic state under a linear control.
            let f = |s: f64, x: &Vector2<f64>| Di.f(s, x, &n.control(s));
            let k1 = f(t, &x);
            let k2 = f(t + 0.5 * dt, &(x + k1 * (0.5 * dt)));
            let k3 = f(t + 0.5 * dt, &(x + k2 * (0.5 * dt)));
            let k4 = f(t + dt, &(x + k3 * dt));
            x += (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
            t += dt;
        }
        assert!((x - Vector2::new(1.0, 0.0)).amax() < 1e-9, "{strategy:?}: {x:?}");
        assert_eq!(n.stats().fallbacks, 0);
    }
}
