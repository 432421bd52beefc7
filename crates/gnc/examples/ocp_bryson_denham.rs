//! The Bryson–Denham problem (Bryson & Ho): ẍ = u, x(0) = 0, ẋ(0) = 1, x(1) = 0, ẋ(1) = −1,
//! x ≤ l, minimise ½∫u². Analytic optimum for l ≤ 1/6: J* = 4/(9l).
//!
//! Solves it with the LGL transcription (integral form) and the SQP, printing the per-iteration
//! statistics. Run: `cargo run --release -p gnc --example ocp_bryson_denham [N] [l]`.

use gnc::dynamics::Dynamics;
use gnc::ocp::{LglSettings, LglSolver, Ocp, OcpCost, SqpSettings};
use gnc::scalar::{Scalar, cst};
use nalgebra::{SVector, Vector2};

struct DoubleIntegrator;
impl Dynamics<2, 1> for DoubleIntegrator {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], u[0])
    }
}

struct HalfEnergy;
impl OcpCost<2, 1> for HalfEnergy {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
        u[0] * u[0] * cst::<S>(0.5)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(40);
    let l: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1.0 / 9.0);
    let inf = f64::INFINITY;
    let ocp = Ocp::builder(DoubleIntegrator, HalfEnergy)
        .horizon(0.0, 1.0)
        .initial_state(Vector2::new(0.0, 1.0))
        .terminal_state(Vector2::new(0.0, -1.0))
        .state_bounds(Vector2::new(-inf, -inf), Vector2::new(l, inf))
        .build()?;
    let mut solver =
        LglSolver::new(ocp, LglSettings { nodes: n, ..Default::default() }, SqpSettings::default())?;
    let sol = solver.solve_cold()?;
    println!("iter  cost            primal     dual       compl      alpha     reg       qp_it soc");
    for (i, s) in sol.stats.iter().enumerate() {
        println!(
            "{i:4}  {:<14.9e}  {:.3e}  {:.3e}  {:.3e}  {:<8.3e}  {:.2e}  {:5} {}",
            s.cost, s.primal, s.dual, s.compl, s.alpha, s.regularization, s.qp_iterations, s.soc
        );
    }
    let exact = if l <= 1.0 / 6.0 { 4.0 / (9.0 * l) } else { f64::NAN };
    println!("status {}  J = {:.9}  (analytic {exact:.9})  {:.2} ms", sol.status, sol.cost, sol.solve_ms);
    Ok(())
}
