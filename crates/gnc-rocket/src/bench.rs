//! Performance figures for `gnc bench --json`.
//!
//! * `rocket.env_steps_per_s`: one environment (thesis preset) on one thread, engine on (a
//!   throttle law that brings the sink rate to 3 m/s, so episodes fly, touch down and come to
//!   rest, and a swept nozzle), no rendering; episodes reset when they end or reach 1000 steps
//!   (the reset cost is included).
//! * `rocket.env_batch_steps_per_s`: a [`BatchEnv`] of 64 environments on 2 threads, same law.

use crate::cases::{MAX_STEPS, benchmark_cases};
use crate::env::{BatchEnv, Env, EnvConfig, Obs, ResetOptions, RocketEnv, TimeLimit};
use gnc::bench::{Figure, Unit, throughput, time_per_call};
use std::time::Instant;

fn law(o: &Obs, k: u64) -> [f64; 3] {
    let s = o.as_slice();
    // Hover is a ≈ 0.16 in the thesis preset; s[3] is the sink rate ż (m/s, full observation).
    [(0.16 - 0.1 * (s[3] + 3.0)).clamp(0.0, 1.0), 0.0, 0.05 * ((k as f64) * 0.05).sin()]
}

/// Steps per second of one environment on this thread (median and low tail over ~1 ms batches).
pub fn env_steps_per_s(budget_s: f64) -> Figure {
    let cases = benchmark_cases();
    let mut env =
        TimeLimit::new(RocketEnv::new(EnvConfig::default()).expect("default config is valid"), MAX_STEPS);
    let mut episode = 0u64;
    let opts = |e: u64| cases[(e % cases.len() as u64) as usize].reset_options();
    let mut obs = env.reset(Some(0), Some(&opts(0))).expect("valid options").0;
    let mut k = 0u64;
    time_per_call("rocket.env_steps_per_s", Unit::StepsPerS, budget_s, || {
        k += 1;
        match env.step(&law(&obs, k)) {
            Ok(s) if !(s.terminated || s.truncated) => obs = s.obs,
            _ => {
                episode += 1;
                if let Ok((o, _)) = env.reset(Some(episode), Some(&opts(episode))) {
                    obs = o;
                }
            }
        }
    })
}

/// Steps per second of a 64-environment batch on `threads` threads.
pub fn env_batch_steps_per_s(budget_s: f64, threads: usize) -> Figure {
    let cases = benchmark_cases();
    let opts: Vec<ResetOptions> = (0..64).map(|i| cases[i % cases.len()].reset_options()).collect();
    let name = "rocket.env_batch_steps_per_s";
    let Ok(mut batch) = BatchEnv::new(&EnvConfig::default(), opts, MAX_STEPS, 0, threads) else {
        return throughput(name, 0, std::time::Duration::from_secs(1));
    };
    let mut acts = vec![[0.0; 3]; batch.len()];
    let mut k = 0u64;
    let mut run = |n: usize, steps: &mut u64| {
        for _ in 0..n {
            k += 1;
            for (a, o) in acts.iter_mut().zip(batch.observations()) {
                *a = law(o, k);
            }
            if batch.step(&acts).is_ok() {
                *steps += acts.len() as u64;
            }
        }
    };
    let mut warm = 0;
    run(20, &mut warm);
    let mut steps = 0;
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < budget_s {
        run(10, &mut steps);
    }
    throughput(name, steps, t0.elapsed())
}

/// The crate's figures (about 1.5 s each).
pub fn figures() -> Vec<Figure> {
    figures_where(&|_| true)
}

/// The figures whose name `keep` accepts (the others are not timed).
pub fn figures_where(keep: &dyn Fn(&str) -> bool) -> Vec<Figure> {
    let mut out = Vec::new();
    if keep("rocket.env_steps_per_s") {
        out.push(env_steps_per_s(1.5));
    }
    if keep("rocket.env_batch_steps_per_s") {
        out.push(env_batch_steps_per_s(1.5, 2));
    }
    out
}
