//! Performance figures of the retrieval optimal-control solve for `gnc bench --json`.
//!
//! * `ocp.retrieval_n32_cold`: N = 32, integral form, from the linear-interpolation guess
//!   ([`TransferProblem::guess`]), multipliers reset; the solver object is reused (its
//!   transcription, QP pattern and symbolic factorisation are set up once, outside the timing).
//! * `ocp.retrieval_n32_warm`: the receding-horizon re-solve: horizon shifted to τ₀ = 0.5,
//!   initial state = the previous solution at τ = 0.5 perturbed by Δθ = 0.02, ΔΛ′ = −0.01,
//!   warm-started (primal resampled, multipliers kept) from the previous solution.
//! * `ocp.retrieval_n64_cold`: as the first with N = 64.

use crate::retrieval::TransferProblem;
use gnc::bench::{Figure, Unit, time_runs};
use gnc::ocp::{LglSettings, SqpSettings, Status};
use nalgebra::Vector4;

/// Time budget per figure, seconds.
const BUDGET_S: f64 = 1.5;

/// The warm-start scenario's shifted start time and initial-state perturbation.
pub const WARM_TAU0: f64 = 0.5;
/// Perturbation [Δθ, Δθ′, ΔΛ, ΔΛ′] added to the predicted state at [`WARM_TAU0`].
pub const WARM_PERTURBATION: [f64; 4] = [0.02, 0.0, 0.0, -0.01];

fn cold(name: &str, nodes: usize) -> Option<Figure> {
    let p = TransferProblem::retrieval();
    let mut s = p.solver(LglSettings { nodes, ..Default::default() }, SqpSettings::default()).ok()?;
    let (x, u) = p.guess();
    Some(time_runs(name, Unit::Ms, BUDGET_S, 5, || {
        let sol = s.solve_from(&x, &u);
        debug_assert!(matches!(sol, Ok(ref r) if r.status == Status::Converged));
        sol.map(|r| r.cost).unwrap_or(f64::NAN)
    }))
}

fn warm(name: &str, nodes: usize) -> Option<Figure> {
    let p = TransferProblem::retrieval();
    let mut s = p.solver(LglSettings { nodes, ..Default::default() }, SqpSettings::default()).ok()?;
    let (x, u) = p.guess();
    let prev = s.solve_from(x, u).ok()?;
    let x0 = prev.state_at(WARM_TAU0) + Vector4::from(WARM_PERTURBATION);
    s.set_horizon(WARM_TAU0, p.tauf).ok()?;
    s.set_initial_state(&x0).ok()?;
    Some(time_runs(name, Unit::Ms, BUDGET_S, 5, || {
        let sol = s.solve_warm(&prev);
        debug_assert!(matches!(sol, Ok(ref r) if r.status == Status::Converged));
        sol.map(|r| r.cost).unwrap_or(f64::NAN)
    }))
}

/// The figures `ocp.retrieval_n32_cold`, `ocp.retrieval_n32_warm`, `ocp.retrieval_n64_cold`
/// (milliseconds per solve; a figure whose setup fails is left out).
pub fn figures() -> Vec<Figure> {
    figures_where(&|_| true)
}

/// The figures whose name `keep` accepts (the others are not timed).
pub fn figures_where(keep: &dyn Fn(&str) -> bool) -> Vec<Figure> {
    let mut out = Vec::new();
    for (name, nodes, is_warm) in [
        ("ocp.retrieval_n32_cold", 32, false),
        ("ocp.retrieval_n32_warm", 32, true),
        ("ocp.retrieval_n64_cold", 64, false),
    ] {
        if keep(name) {
            out.extend(if is_warm { warm(name, nodes) } else { cold(name, nodes) });
        }
    }
    out
}
