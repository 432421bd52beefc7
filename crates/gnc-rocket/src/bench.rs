//! Performance figures for `gnc bench --json`.
//!
//! * `rocket.env_steps_per_s`: one environment (thesis preset) on one thread, engine on (a
//!   throttle law that brings the sink rate to 3 m/s, so episodes fly, touch down and come to
//!   rest, and a swept nozzle), no rendering; episodes reset when they end or reach 1000 steps
//!   (the reset cost is included).
//! * `rocket.env_batch_steps_per_s`: a [`BatchEnv`] of 64 environments on 2 threads, same law.
//! * `rocket.mpc_step_h10`, `rocket.mpc_step_h30`: one step of the landing MPC (linearise,
//!   update the QP, solve) at horizons 10 and 30, timed call by call over closed-loop landings
//!   of the 24 thesis cases (thesis preset), in flight only; `rocket.pid_step`,
//!   `rocket.lqr_step`: the same for the designed PID and the LQR.

use crate::cases::{MAX_STEPS, benchmark_cases};
use crate::controllers::mpc::{LandingMpc, MpcDesign};
use crate::controllers::{ControlInput, ControllerKind, LandingController};
use crate::env::{BatchEnv, Env, EnvConfig, Obs, ResetOptions, RocketEnv, TimeLimit};
use gnc::bench::{Figure, Unit, from_samples, throughput, time_per_call};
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

/// Per-call times (s) of `ctl.act` in flight over closed-loop landings of the thesis cases,
/// for at least one pass and until `budget_s` is spent.
fn control_times(ctl: &mut dyn LandingController, budget_s: f64) -> Vec<f64> {
    let cases = benchmark_cases();
    let Ok(env) = RocketEnv::new(EnvConfig::default()) else { return Vec::new() };
    let mut env = TimeLimit::new(env, MAX_STEPS);
    let mut samples = Vec::new();
    let t0 = Instant::now();
    for (k, case) in cases.iter().cycle().enumerate() {
        if k >= cases.len() && t0.elapsed().as_secs_f64() > budget_s {
            break;
        }
        let Ok((_, mut info)) = env.reset(Some(0), Some(&case.reset_options())) else { break };
        ctl.reset(&ControlInput::new(env.inner.world(), &info));
        while !(info.contacts.left_leg || info.contacts.right_leg) {
            let t = Instant::now();
            let a = ctl.act(&ControlInput::new(env.inner.world(), &info));
            samples.push(t.elapsed().as_secs_f64());
            match env.step(&a) {
                Ok(s) if !(s.terminated || s.truncated) => info = s.info,
                _ => break,
            }
        }
    }
    samples
}

fn mpc_figure(name: &str, horizon: usize, budget_s: f64) -> Figure {
    let design = MpcDesign { horizon, control_horizon: horizon.min(10), ..MpcDesign::default() };
    match LandingMpc::new(design, &EnvConfig::default()) {
        Ok(mut c) => from_samples(name, Unit::Us, control_times(&mut c, budget_s)),
        Err(_) => from_samples(name, Unit::Us, Vec::new()),
    }
}

fn controller_figure(name: &str, kind: ControllerKind, budget_s: f64) -> Figure {
    match kind.build(&EnvConfig::default()) {
        Ok(mut c) => from_samples(name, Unit::Us, control_times(c.as_mut(), budget_s)),
        Err(_) => from_samples(name, Unit::Us, Vec::new()),
    }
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
    if keep("rocket.mpc_step_h10") {
        out.push(mpc_figure("rocket.mpc_step_h10", 10, 1.5));
    }
    if keep("rocket.mpc_step_h30") {
        out.push(mpc_figure("rocket.mpc_step_h30", 30, 1.5));
    }
    if keep("rocket.pid_step") {
        out.push(controller_figure("rocket.pid_step", ControllerKind::Pid, 1.0));
    }
    if keep("rocket.lqr_step") {
        out.push(controller_figure("rocket.lqr_step", ControllerKind::Lqr, 1.0));
    }
    out
}
