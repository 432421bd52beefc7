//! The warm re-solve of `ocp.retrieval_n32_warm`, in a loop, for profilers: the bench figure's
//! exact setup without the bench harness, so `perf record` or
//! `valgrind --tool=callgrind --toggle-collect='*solve_warm*'` see nothing else.
//!
//! ```text
//! cargo run --release -p gnc-tether --example retrieval_resolve -- [REPS] [--stats] [--clarabel]
//! ```
//!
//! Prints the mean time per re-solve, its cost and SQP iterations; `--stats` adds the
//! per-iteration statistics, `--clarabel` uses clarabel for the QPs.

use gnc::ocp::{LglSettings, QpBackend, SqpSettings};
use gnc_tether::bench_ocp::{WARM_PERTURBATION, WARM_TAU0};
use gnc_tether::retrieval::TransferProblem;
use nalgebra::Vector4;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let reps: usize = match args.iter().find(|a| !a.starts_with("--")) {
        Some(a) => a.parse().map_err(|e| format!("REPS {a:?}: {e}"))?,
        None => 1000,
    };
    let mut settings = SqpSettings::default();
    if args.iter().any(|a| a == "--clarabel") {
        settings.qp_backend = QpBackend::Clarabel;
    }
    let p = TransferProblem::retrieval();
    let mut s = p.solver(LglSettings { nodes: 32, ..Default::default() }, settings)?;
    let (x, u) = p.guess();
    let prev = s.solve_from(x, u)?;
    let x0 = prev.state_at(WARM_TAU0) + Vector4::from(WARM_PERTURBATION);
    s.set_horizon(WARM_TAU0, p.tauf)?;
    s.set_initial_state(&x0)?;
    let t = std::time::Instant::now();
    for _ in 0..reps {
        s.solve_warm(&prev)?;
    }
    let per = t.elapsed().as_secs_f64() * 1e3 / reps.max(1) as f64;
    let r = s.solve_warm(&prev)?;
    if args.iter().any(|a| a == "--stats") {
        for st in &r.stats {
            println!("{st:?}");
        }
    }
    println!(
        "{per:.3} ms per re-solve ({reps}), {:?}, J = {:.15e}, {} iterations",
        r.status, r.cost, r.iterations
    );
    Ok(())
}
