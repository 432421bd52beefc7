//! The NMPC loop of the bench figures `nmpc.retrieval_update[_rti]` (the seed's Fig. 6 case on
//! the rigid model), run once over τ ∈ [0, 10] with per-update statistics:
//!
//! ```text
//! cargo run --release -p gnc-tether --example nmpc_fig6 -- [--rti] [--latest]
//! ```
//!
//! Prints the update-time distribution (with RTI: split into feedback and preparation), SQP
//! iterations, failures and the final state.

use gnc::control::nmpc::{IterationMode, Nmpc, NmpcSettings, UpdateStrategy};
use gnc::dynamics::Dynamics;
use gnc::ocp::{LglSettings, SqpSettings};
use gnc_tether::bench_ocp::WARM_PERTURBATION;
use gnc_tether::params::TetherParams;
use gnc_tether::retrieval::{TransferProblem, solve};
use gnc_tether::rigid::ClassicTether;
use nalgebra::Vector4;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = if args.iter().any(|a| a == "--rti") {
        IterationMode::RealTimeIteration
    } else {
        IterationMode::FullConvergence
    };
    let strategy = if args.iter().any(|a| a == "--latest") {
        UpdateStrategy::LatestInformation
    } else {
        UpdateStrategy::Prediction
    };
    let p = TransferProblem::retrieval();
    let lgl = LglSettings { nodes: 32, ..Default::default() };
    let reference = solve(&p, lgl.clone(), SqpSettings::default())?;
    let dt = TetherParams::default().mean_motion_rad_s();
    let settings = NmpcSettings { sample_time: dt, t_crit: 4.0, mode, strategy, ..Default::default() };
    let mut nmpc = Nmpc::new(p.ocp()?, reference, lgl, SqpSettings::default(), settings)?;
    let (mut t, mut x) = (0.0, p.x0 + Vector4::from(WARM_PERTURBATION));
    let (mut ms, mut iters, mut feedback, mut prepare) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    while t < p.tauf {
        let start = std::time::Instant::now();
        let r = nmpc.update(t, &x)?;
        ms.push(start.elapsed().as_secs_f64() * 1e3);
        iters.push(r.iterations);
        feedback.push(r.solve_ms);
        prepare.push(r.prepare_ms);
        let f = |s: f64, x: &Vector4<f64>| ClassicTether.f(s, x, &nmpc.control(s));
        let k1 = f(t, &x);
        let k2 = f(t + 0.5 * dt, &(x + k1 * (0.5 * dt)));
        let k3 = f(t + 0.5 * dt, &(x + k2 * (0.5 * dt)));
        let k4 = f(t + dt, &(x + k3 * dt));
        x += (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0);
        t += dt;
    }
    let median = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let mut sorted = ms.clone();
    sorted.sort_by(f64::total_cmp);
    let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
    let mut hist = [0usize; 6];
    for &i in &iters {
        hist[i.min(5)] += 1;
    }
    println!("{mode:?} {strategy:?}: {} updates over τ ∈ [0, {}]", ms.len(), p.tauf);
    println!(
        "update ms: median {:.3}, p90 {:.3}, p99 {:.3}, max {:.3}; total {:.2} s",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0),
        ms.iter().sum::<f64>() * 1e-3
    );
    println!(
        "of which solve (RTI: feedback) median {:.3} ms, RTI preparation of the next update median {:.3} ms",
        median(&feedback),
        median(&prepare)
    );
    println!("SQP iterations per update (0, 1, 2, 3, 4, ≥5): {hist:?}");
    println!("{:?}", nmpc.stats());
    println!("final state [θ, θ′, Λ, Λ′] = {:?}", x.as_slice());
    Ok(())
}
