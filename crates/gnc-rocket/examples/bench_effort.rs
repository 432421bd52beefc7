//! Load-independent measure of the bench's work: the bench law (crates/gnc-rocket/src/bench.rs)
//! on the benchmark cases in turn, one episode per case, counting solver iterations, steps in
//! the contact zone and how each episode ends:
//! `cargo run --release -p gnc-rocket --example bench_effort [EPISODES]`.
use gnc_rocket::cases::{MAX_STEPS, benchmark_cases};
use gnc_rocket::env::{Env, EnvConfig, RocketEnv, TimeLimit};
use std::collections::BTreeMap;

fn main() -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let n_ep: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(24);
    let cases = benchmark_cases();
    let mut env = TimeLimit::new(RocketEnv::new(EnvConfig::default())?, MAX_STEPS);
    let (mut steps, mut pgs, mut zone, mut k) = (0u64, 0u64, 0u64, 0u64);
    let (mut zone_before, mut after, mut rest) = (0u64, 0u64, 0u64);
    let mut ends: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    let t0 = std::time::Instant::now();
    for e in 0..n_ep {
        let opts = cases[(e % cases.len() as u64) as usize].reset_options();
        let mut obs = env.reset(Some(e), Some(&opts))?.0;
        let mut n = 0u64;
        loop {
            k += 1;
            n += 1;
            let s = obs.as_slice();
            let a = [(0.16 - 0.1 * (s[3] + 3.0)).clamp(0.0, 1.0), 0.0, 0.05 * ((k as f64) * 0.05).sin()];
            let st = env.step(&a)?;
            let (p, q) = env.inner.world().last_solver_iterations();
            let it = (p + q) as u64;
            pgs += it;
            zone += u64::from(p > 4);
            rest += u64::from(q > p && p < 4);
            if st.info.touchdown.is_some() {
                after += 1;
            } else {
                zone_before += u64::from(p > 4);
            }
            obs = st.obs;
            if st.terminated || st.truncated {
                let key = format!("{:?}", st.info.end);
                let v = ends.entry(key).or_default();
                v.0 += 1;
                v.1 += n;
                break;
            }
        }
        steps += n;
    }
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "episodes {n_ep} steps {steps} mean solver iterations (PGS + stabilisation)/step {:.2} zone {:.1} % mean steps/episode {:.0} ({:.0} steps/s here)",
        pgs as f64 / steps as f64,
        100.0 * zone as f64 / steps as f64,
        steps as f64 / n_ep as f64,
        steps as f64 / dt
    );
    println!(
        "  resting (rest iteration counts) {:.1} %, zone steps before the first leg contact {:.1} %, steps from the first contact on {:.1} %",
        100.0 * rest as f64 / steps as f64,
        100.0 * zone_before as f64 / steps as f64,
        100.0 * after as f64 / steps as f64
    );
    for (k, (c, s)) in ends {
        println!("  end {k}: {c} episodes, mean {:.0} steps", s as f64 / c as f64);
    }
    Ok(())
}
