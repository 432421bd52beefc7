//! `gnc bench`: the performance figures of every crate, by dotted name.

use gnc::bench::{Figure, Unit, time_per_call};
use gnc::integrate::{Dp54, Dp54Settings, rk4_step};
use nalgebra::SVector;

/// Three-dimensional two-body problem, μ = 1: the 6-state model of the integrator figures.
fn kepler6(_t: f64, y: &SVector<f64, 6>) -> SVector<f64, 6> {
    let r2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2];
    let k = -1.0 / (r2 * r2.sqrt());
    SVector::<f64, 6>::new(y[3], y[4], y[5], k * y[0], k * y[1], k * y[2])
}

fn kepler_start() -> SVector<f64, 6> {
    SVector::<f64, 6>::new(0.5, 0.0, 0.0, 0.0, 1.6, 0.3)
}

/// The core crate's figures whose name `keep` accepts.
pub fn core_figures(keep: &dyn Fn(&str) -> bool) -> Vec<Figure> {
    let mut out = Vec::new();
    if keep("integrate.rk4_step_6") {
        let mut y = kepler_start();
        let mut t = 0.0;
        out.push(time_per_call("integrate.rk4_step_6", Unit::Ns, 1.0, || {
            y = rk4_step(&kepler6, t, &y, 1e-3);
            t += 1e-3;
            if t > 100.0 {
                (t, y) = (0.0, kepler_start());
            }
            y[0]
        }));
    }
    if keep("integrate.dp54_step_6") {
        let settings = Dp54Settings { rtol: 1e-9, atol: 1e-12, ..Default::default() };
        let mut ode = Dp54::new(0.0, kepler_start(), settings.clone()).expect("valid settings");
        out.push(time_per_call("integrate.dp54_step_6", Unit::Ns, 1.0, || {
            if ode.step(&kepler6, f64::INFINITY).is_err() || ode.t() > 1e4 {
                ode = Dp54::new(0.0, kepler_start(), settings.clone()).expect("valid settings");
            }
            ode.t()
        }));
    }
    out
}

/// An agent with `hidden` networks and batch `batch` whose replay holds 10⁴ random rocket-sized
/// transitions (8 observations, 3 actions), every update a critic and an actor step.
fn filled_agent(hidden: Vec<usize>, batch: usize) -> gnc_rl::td3::Agent {
    use rand::Rng as _;
    let s = gnc_rl::td3::AgentSettings {
        activations: vec![gnc_rl::nn::Activation::Relu; hidden.len()],
        hidden,
        batch,
        policy_delay: 1,
        buffer: 10_000,
        learning_starts: 0,
        ..gnc_rl::td3::AgentSettings::default()
    };
    let mut agent = gnc_rl::td3::Agent::new(8, 3, s).expect("valid settings");
    let mut rng = gnc::rng::stream(0, "bench.rl");
    for _ in 0..10_000 {
        let o: Vec<f64> = (0..8).map(|_| rng.random_range(-1.0..1.0)).collect();
        let a: Vec<f32> = (0..3).map(|_| rng.random_range(-1.0..1.0)).collect();
        agent.observe(&o, &a, rng.random_range(-1.0..1.0), &o, false);
    }
    agent
}

/// The learners' figures: one TD3 gradient step (twin critics and the actor) at the anchor's
/// size (256-256, batch 256) and at the shipped policy's (64-64, batch 128), and training
/// throughput on the rocket (environment steps per second of `gnc train td3` with
/// `policies/td3.toml`, a decision and a gradient step every 4 environment steps).
pub fn rl_figures(keep: &dyn Fn(&str) -> bool) -> Vec<Figure> {
    let mut out = Vec::new();
    if keep("rl.td3_update") {
        let mut a = filled_agent(vec![256, 256], 256);
        out.push(time_per_call("rl.td3_update", Unit::Us, 2.0, || a.update().critic_loss));
    }
    if keep("rl.td3_update_64") {
        let mut a = filled_agent(vec![64, 64], 128);
        out.push(time_per_call("rl.td3_update_64", Unit::Us, 2.0, || a.update().critic_loss));
    }
    if keep("rl.train_steps_per_s") {
        use gnc_rocket::env::{EnvConfig, ObservationMode, RocketEnv, TimeLimit};
        let cfg = EnvConfig { observation: ObservationMode::Thesis, ..EnvConfig::default() };
        let mut env = TimeLimit::new(RocketEnv::new(cfg).expect("default env"), gnc_rocket::cases::MAX_STEPS);
        let (low, high) = gnc_rl::td3::action_box(&env).expect("bounded actions");
        let shipped: gnc_rl::td3::AgentSettings =
            toml::from_str(include_str!("../policies/td3.toml")).expect("the shipped settings parse");
        let s = gnc_rl::td3::AgentSettings { random_steps: 0, learning_starts: 256, ..shipped };
        let mut agent = gnc_rl::td3::Agent::new(8, 3, s).expect("valid settings");
        // Learning from the start (no random phase): the steady rate of a run.
        let t0 = std::time::Instant::now();
        let (mut k, mut steps) = (0, 0);
        while t0.elapsed().as_secs_f64() < 3.0 {
            let case = gnc_rocket::cases::training_case(0, k);
            let (fig, _) = gnc_rl::td3::episode::train_episode(
                &mut agent,
                &mut env,
                (&low, &high),
                Some(k),
                Some(&case.reset_options()),
            )
            .expect("training runs");
            steps += fig.steps;
            k += 1;
        }
        out.push(gnc::bench::throughput("rl.train_steps_per_s", steps, t0.elapsed()));
    }
    out
}

/// Every figure, optionally only those whose name starts with `filter` (the others are not
/// timed).
pub fn all(filter: Option<&str>) -> Vec<Figure> {
    type Source = fn(&dyn Fn(&str) -> bool) -> Vec<Figure>;
    let sources: &[Source] = &[
        core_figures,
        gnc_tether::bench::figures_where,
        gnc_tether::bench_ocp::figures_where,
        gnc_rocket::bench::figures_where,
        rl_figures,
    ];
    let keep = |name: &str| filter.is_none_or(|p| name.starts_with(p));
    sources.iter().flat_map(|f| f(&keep)).collect()
}
