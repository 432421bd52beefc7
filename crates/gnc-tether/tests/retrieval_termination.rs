//! The SQP's termination test at a freshly linearised iterate (before condensing): a solve
//! restarted at its own optimum ends there with no QP, and a cold solve's last iterate is
//! certified by it with residuals inside the documented tolerances.

use gnc::ocp::{LglSettings, SqpSettings, Status};
use gnc_tether::retrieval::TransferProblem;

#[test]
fn restart_at_the_optimum_needs_no_qp() {
    let p = TransferProblem::retrieval();
    let set = SqpSettings::default();
    let mut s = p.solver(LglSettings { nodes: 32, ..Default::default() }, set.clone()).unwrap();
    let (x, u) = p.guess();
    let first = s.solve_from(x, u).unwrap();
    assert_eq!(first.status, Status::Converged);
    let last = first.stats.last().unwrap();
    // Certified by the early test: no QP at the last iterate, residuals within tolerance.
    assert_eq!(last.qp_iterations, 0);
    assert!(last.primal <= set.tol_primal && last.dual <= set.tol_dual && last.compl <= set.tol_compl);
    let again = s.solve_warm(&first).unwrap();
    assert_eq!(again.status, Status::Converged);
    assert_eq!(again.iterations, 0, "{:?}", again.stats);
    assert!((again.cost - first.cost).abs() <= 1e-14 * first.cost);
    for (a, b) in again.lambda.iter().zip(&first.lambda) {
        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "λ {a} vs {b}");
    }
}
