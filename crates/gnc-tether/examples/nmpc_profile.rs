//! The bench loop of `nmpc.retrieval_update[_rti]` ([`gnc_tether::bench::Fig6Loop`]) for a
//! fixed number of updates, for instruction counts under callgrind:
//!
//! ```text
//! cargo build --release -p gnc-tether --example nmpc_profile
//! valgrind --tool=callgrind --toggle-collect='*Nmpc*update*' \
//!     target/release/examples/nmpc_profile [--rti] [UPDATES]
//! ```
//!
//! (collected instructions / UPDATES = instructions per update). Default 6000 updates, about
//! as many as the 1.5 s bench figure times (τ from 0 to 6.8, across the soft switch at 4).

use gnc::control::nmpc::IterationMode;
use gnc_tether::bench::Fig6Loop;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mode = if args.iter().any(|a| a == "--rti") {
        IterationMode::RealTimeIteration
    } else {
        IterationMode::FullConvergence
    };
    let updates = match args.iter().find(|a| !a.starts_with("--")) {
        Some(a) => a.parse::<usize>().map_err(|e| format!("UPDATES `{a}`: {e}"))?,
        None => 6000,
    };
    let mut lp = Fig6Loop::new(mode).ok_or("the Fig. 6 loop's setup failed")?;
    let mut iterations = 0;
    for _ in 0..updates {
        iterations += lp.step();
    }
    let (t, x) = lp.state();
    println!("{mode:?}: {updates} updates, {iterations} SQP iterations, τ = {t:.4}");
    println!("{:?}", lp.stats());
    println!("state [θ, θ′, Λ, Λ′] = {:?}", x.as_slice());
    Ok(())
}
