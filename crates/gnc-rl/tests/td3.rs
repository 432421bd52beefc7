//! DDPG and TD3 against a known optimum, and exact resume from a checkpoint.
//!
//! The problem: a double integrator p̈ = u, sampled at dt = 0.1 s (exact zero-order hold),
//! cost per step xᵀQx + R u² with Q = diag(1, 0.1), R = 0.5, discount γ = 0.95, u ∈ [−1, 1].
//! From starts where the discounted LQR policy never saturates, that policy is optimal among
//! all bounded policies (it is the unconstrained optimum and it is feasible), so its cost is a
//! lower bound every learned policy must respect and the target it should approach.

use gnc::env::{BoxSpace, Env, Step, TimeLimit};
use gnc_rl::td3::episode::{eval_episode, train_episode};
use gnc_rl::td3::{Agent, AgentSettings, Algo, BoxPolicy};
use rand::Rng as _;

const A: [[f64; 2]; 2] = [[0.95, 0.5], [0.0, 0.9]];
const B: [f64; 2] = [0.125, 0.5];
const GAMMA: f64 = 0.9;
const Q: [f64; 2] = [1.0, 0.1];
const R: f64 = 0.5;

struct DoubleIntegrator {
    x: [f64; 2],
    rng: gnc::rng::Rng,
}

impl Env for DoubleIntegrator {
    type Obs = Vec<f64>;
    type Act = Vec<f64>;
    type Info = ();
    type Options = [f64; 2];
    type Error = std::convert::Infallible;
    fn reset(&mut self, seed: Option<u64>, start: Option<&[f64; 2]>) -> Result<(Vec<f64>, ()), Self::Error> {
        if let Some(s) = seed {
            self.rng = gnc::rng::stream(s, "di.start");
        }
        self.x = match start {
            Some(s) => *s,
            None => [self.rng.random_range(-1.0..=1.0), self.rng.random_range(-1.0..=1.0)],
        };
        Ok((self.x.to_vec(), ()))
    }
    fn step(&mut self, a: &Vec<f64>) -> Result<Step<Vec<f64>, ()>, Self::Error> {
        let u = a[0].clamp(-1.0, 1.0);
        let [p, v] = self.x;
        let cost = Q[0] * p * p + Q[1] * v * v + R * u * u;
        self.x = [A[0][0] * p + A[0][1] * v + B[0] * u, A[1][0] * p + A[1][1] * v + B[1] * u];
        Ok(Step { obs: self.x.to_vec(), reward: -cost, terminated: false, truncated: false, info: () })
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::new(vec![-1.0], vec![1.0]).unwrap()
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::unbounded(2)
    }
}

fn env(steps: u64) -> TimeLimit<DoubleIntegrator> {
    TimeLimit::new(DoubleIntegrator { x: [0.0; 2], rng: gnc::rng::stream(0, "di.start") }, steps)
}

/// The discounted Riccati solution P and gain K (u = −Kx), by value iteration to convergence.
fn lqr() -> ([[f64; 2]; 2], [f64; 2]) {
    let (a, b) = (A, B);
    let mut p = [[Q[0], 0.0], [0.0, Q[1]]];
    let mut k = [0.0; 2];
    for _ in 0..100_000 {
        // PA, BᵀPB, BᵀPA
        let pa = |i: usize, j: usize| (0..2).map(|l| p[i][l] * a[l][j]).sum::<f64>();
        let pb = [p[0][0] * b[0] + p[0][1] * b[1], p[1][0] * b[0] + p[1][1] * b[1]];
        let bpb = b[0] * pb[0] + b[1] * pb[1];
        let bpa = [b[0] * pa(0, 0) + b[1] * pa(1, 0), b[0] * pa(0, 1) + b[1] * pa(1, 1)];
        k = [GAMMA * bpa[0] / (R + GAMMA * bpb), GAMMA * bpa[1] / (R + GAMMA * bpb)];
        let mut next = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                let apa: f64 = (0..2).map(|l| a[l][i] * pa(l, j)).sum();
                next[i][j] = if i == j { Q[i] } else { 0.0 } + GAMMA * apa - GAMMA * bpa[i] * k[j];
            }
        }
        p = next;
    }
    (p, k)
}

const STARTS: [[f64; 2]; 6] = [[0.5, 0.0], [-0.5, 0.0], [0.0, 0.5], [0.3, -0.4], [-0.4, 0.2], [0.2, 0.3]];

/// Discounted cost over 300 steps (γ³⁰⁰ ≈ 2·10⁻¹⁴ of the rest is left out).
fn cost_of(mut policy: impl FnMut(&[f64]) -> f64) -> f64 {
    let mut e = env(300);
    STARTS
        .iter()
        .map(|s| {
            let (mut x, _) = e.reset(None, Some(s)).unwrap();
            let (mut c, mut g) = (0.0, 1.0);
            loop {
                let u = policy(&x);
                let st = e.step(&vec![u]).unwrap();
                c -= g * st.reward;
                g *= GAMMA;
                x = st.obs;
                if st.terminated || st.truncated {
                    return c;
                }
            }
        })
        .sum::<f64>()
        / STARTS.len() as f64
}

fn settings(algo: Algo) -> AgentSettings {
    AgentSettings {
        algo,
        hidden: vec![64, 64],
        gamma: GAMMA,
        batch: 128,
        buffer: 50_000,
        random_steps: 2_000,
        learning_starts: 1_000,
        actor_lr: 1e-3,
        critic_lr: 1e-3,
        policy_delay: if algo == Algo::Td3 { 2 } else { 1 },
        seed: 7,
        ..AgentSettings::default()
    }
}

fn train(algo: Algo, episodes: u64) -> Agent {
    let mut e = env(100);
    let mut agent = Agent::new(2, 1, settings(algo)).unwrap();
    let bounds = (&[-1.0][..], &[1.0][..]);
    for k in 0..episodes {
        train_episode(&mut agent, &mut e, bounds, Some(k), None).unwrap();
    }
    agent
}

#[test]
fn lqr_reference_is_feasible_from_the_test_starts() {
    let (p, k) = lqr();
    let mut worst: f64 = 0.0;
    let c = cost_of(|x| {
        let u = -(k[0] * x[0] + k[1] * x[1]);
        worst = worst.max(u.abs());
        u
    });
    assert!(worst < 1.0, "the LQR policy saturates ({worst}): the bound argument fails");
    // The simulated cost equals xᵀPx averaged over the starts.
    let v: f64 = STARTS
        .iter()
        .map(|x| p[0][0] * x[0] * x[0] + 2.0 * p[0][1] * x[0] * x[1] + p[1][1] * x[1] * x[1])
        .sum::<f64>()
        / STARTS.len() as f64;
    assert!((c - v).abs() < 1e-6 * v, "{c} vs {v}");
}

fn learned_cost(agent: &Agent) -> f64 {
    let mut pol = BoxPolicy::new(agent.policy(), vec![-1.0], vec![1.0], "test");
    let mut u = [0.0];
    cost_of(|x| {
        pol.act(x, &mut u);
        u[0]
    })
}

#[test]
fn td3_approaches_the_lqr_cost_on_the_double_integrator() {
    let (_, k) = lqr();
    let best = cost_of(|x| -(k[0] * x[0] + k[1] * x[1]));
    // 600 episodes (60 000 steps): 1.03 × the optimum here; the ratio still wanders by ±10 %
    // between neighbouring checkpoints, hence the margin.
    let c = learned_cost(&train(Algo::Td3, 600));
    assert!(c >= best * (1.0 - 1e-9), "below the optimum: {c} < {best}");
    assert!(c <= 1.10 * best, "TD3 cost {c} vs LQR {best}");
}

#[test]
fn ddpg_approaches_the_lqr_cost_on_the_double_integrator() {
    let (_, k) = lqr();
    let best = cost_of(|x| -(k[0] * x[0] + k[1] * x[1]));
    // DDPG (one critic, no smoothing) wanders more: 1.08 × here, 1.48 a hundred episodes earlier.
    let c = learned_cost(&train(Algo::Ddpg, 600));
    assert!(c >= best * (1.0 - 1e-9), "below the optimum: {c} < {best}");
    assert!(c <= 1.25 * best, "DDPG cost {c} vs LQR {best}");
}

#[test]
fn a_resumed_run_is_identical_to_one_that_never_stopped() {
    let bounds = (&[-1.0][..], &[1.0][..]);
    let mut e = env(100);
    let mut a = Agent::new(2, 1, AgentSettings { buffer: 3_000, ..settings(Algo::Td3) }).unwrap();
    for k in 0..30 {
        train_episode(&mut a, &mut e, bounds, Some(k), None).unwrap();
    }
    let bytes = a.checkpoint_bytes(serde_json::json!({"episode": 30}));
    let (mut b, user) = Agent::from_checkpoint_bytes(&bytes).unwrap();
    assert_eq!(user["episode"], 30);
    assert_eq!(a.checksums(), b.checksums());
    let mut e2 = env(100);
    for k in 30..45 {
        train_episode(&mut a, &mut e, bounds, Some(k), None).unwrap();
        train_episode(&mut b, &mut e2, bounds, Some(k), None).unwrap();
    }
    assert_eq!(a.checksums(), b.checksums());
    assert_eq!(a.checkpoint_bytes(serde_json::Value::Null), b.checkpoint_bytes(serde_json::Value::Null));
    // A truncated file is an error, not a half-loaded agent.
    assert!(Agent::from_checkpoint_bytes(&bytes[..bytes.len() - 3]).is_err());
}

#[test]
fn a_saved_policy_acts_as_the_agent_does() {
    let agent = train(Algo::Td3, 25);
    let pol = BoxPolicy::new(agent.policy(), vec![-1.0], vec![1.0], "td3");
    let dir = std::env::temp_dir().join(format!("gnc-rl-policy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("td3.json");
    pol.save(&f, serde_json::json!({"test": true})).unwrap();
    let mut back = BoxPolicy::load(&f).unwrap();
    let mut p2 = pol.clone();
    let mut e = env(50);
    let (a, _) = eval_episode(&mut p2, &mut e, Some(3), None).unwrap();
    let (b, _) = eval_episode(&mut back, &mut e, Some(3), None).unwrap();
    assert_eq!(a.episode_return, b.episode_return);
    std::fs::write(&f, "{\"format\": \"something else\"}").unwrap();
    assert!(BoxPolicy::load(&f).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
