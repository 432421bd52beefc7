//! Linear-FA Q-learning on a corridor whose optimal policy and values are known: the TD(0) update
//! by hand, learning the shortest path, determinism, save/load and exact resume.

use gnc::env::{BoxSpace, Env, Step, TimeLimit};
use gnc_rl::features::{ActionSet, FnFeatures, StateActionOneHot};
use gnc_rl::qlearn::{QLearner, QSettings};

mod common;
use common::{Corridor, N};

/// Reset gives `start`; every step gives `next` with reward `reward`, terminated or not.
struct Scripted {
    start: f64,
    next: f64,
    reward: f64,
    terminated: bool,
}

impl Env for Scripted {
    type Obs = [f64; 1];
    type Act = [f64; 1];
    type Info = ();
    type Options = ();
    type Error = std::convert::Infallible;
    fn reset(&mut self, _: Option<u64>, _: Option<&()>) -> Result<([f64; 1], ()), Self::Error> {
        Ok(([self.start], ()))
    }
    fn step(&mut self, _: &[f64; 1]) -> Result<Step<[f64; 1], ()>, Self::Error> {
        Ok(Step {
            obs: [self.next],
            reward: self.reward,
            terminated: self.terminated,
            truncated: false,
            info: (),
        })
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::unbounded(1)
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::unbounded(1)
    }
}

fn actions() -> ActionSet {
    ActionSet::grid(&[vec![-1.0, 1.0]]).unwrap()
}

fn env() -> TimeLimit<Corridor> {
    TimeLimit::new(Corridor { x: 0 }, 200)
}

fn settings(seed: u64) -> QSettings {
    // Explore fully at first (a random walk reaches the far end in about N² steps), then decay.
    QSettings {
        alpha: 0.05,
        gamma: 0.9,
        epsilon: 1.0,
        epsilon_decay: 0.98,
        init_weight_bound: 0.0,
        seed,
        ..QSettings::default()
    }
}

#[test]
fn one_td_update_by_hand() {
    // One cell from the goal: a single step +1 terminates with r = −1. From w = 0:
    // δ = r − Q(s, a) = −1 (no bootstrap from the terminal state), w ← α δ φ(s, a).
    let mut one_step = Scripted { start: 0.5, next: 1.0, reward: -1.0, terminated: true };
    let s = QSettings { alpha: 0.1, epsilon: 0.0, init_weight_bound: 0.0, ..QSettings::default() };
    let mut q = QLearner::new(StateActionOneHot::new(1, 2), actions(), s).unwrap();
    let (st, ()) = q.train_episode(&mut one_step, None, None).unwrap();
    assert_eq!((st.steps, st.terminated, st.episode_return), (1, true, -1.0));
    // All Q are 0, so the greedy pick is action 0: its block (x = 0.5, bias 1) moved by −0.1.
    assert_eq!(q.weights(), &[-0.05, -0.1, 0.0, 0.0]);
}

#[test]
fn learns_the_shortest_path() {
    let mut q = QLearner::new(StateActionOneHot::new(1, 2), actions(), settings(7)).unwrap();
    let mut e = env();
    for _ in 0..300 {
        q.train_episode(&mut e, None, None).unwrap();
    }
    let (st, _) = q.run_greedy(&mut e, None, None).unwrap();
    assert!(st.terminated && st.steps == N as u64, "greedy episode: {st:?}");
    // The learned Q prefers +1 in every cell.
    for x in 0..N {
        let v = q.q_values(&[x as f64 / N as f64]);
        assert!(v[1] > v[0], "cell {x}: {v:?}");
    }
}

#[test]
fn same_seed_same_weights_and_resume_is_exact() {
    let dir = std::env::temp_dir().join(format!("gnc-rl-qlearn-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("q.json");
    let run = |episodes: usize| {
        let mut q = QLearner::new(StateActionOneHot::new(1, 2), actions(), settings(3)).unwrap();
        let mut e = env();
        for _ in 0..episodes {
            q.train_episode(&mut e, None, None).unwrap();
        }
        q
    };
    let full = run(40);
    assert_eq!(full.weights(), run(40).weights());
    assert_ne!(full.weights(), run(39).weights());
    // 20 episodes, save, load, 20 more: bit for bit the 40-episode run.
    run(20).save(&path).unwrap();
    let mut q = QLearner::load(StateActionOneHot::new(1, 2), &path).unwrap();
    assert_eq!(q.episodes(), 20);
    let mut e = env();
    for _ in 0..20 {
        q.train_episode(&mut e, None, None).unwrap();
    }
    assert_eq!(q.weights(), full.weights());
    assert_eq!(q.epsilon().to_bits(), full.epsilon().to_bits());
    // A file written for another feature map is refused, naming both.
    let other = FnFeatures::new("other", 4, |_: &[f64], _: &[f64], out: &mut [f64]| out.fill(0.0));
    let err = QLearner::load(other, &path).err().unwrap().to_string();
    assert!(err.contains("state-action-one-hot") && err.contains("other"), "{err}");
    // A missing file names the path.
    let err = QLearner::load(StateActionOneHot::new(1, 2), &dir.join("none.json")).err().unwrap().to_string();
    assert!(err.contains("none.json"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn divergence_is_an_error_not_nan_weights() {
    // The textbook divergence of off-policy TD with linear features: a state with φ = 1 leads,
    // reward 0, to one with φ = 2, and the episode is cut there (truncated: it bootstraps). With
    // γ = 1 each update is w ← w + α(2w − w) = 2w (α = 1): w doubles until it overflows.
    let phi = FnFeatures::new("obs", 1, |o: &[f64], _: &[f64], out: &mut [f64]| out[0] = o[0]);
    let s =
        QSettings { alpha: 1.0, epsilon: 0.0, init_weight_bound: 1.0, gamma: 1.0, ..QSettings::default() };
    let mut q = QLearner::new(phi, actions(), s).unwrap();
    let mut e = TimeLimit::new(Scripted { start: 1.0, next: 2.0, reward: 0.0, terminated: false }, 1);
    let n = (0..2000).position(|_| q.train_episode(&mut e, None, None).is_err()).expect("diverges");
    // |w₀| ≤ 1 doubles per episode: overflow after about 1024 episodes.
    assert!(n > 900 && n < 1100, "diverged after {n} episodes");
    let err = q.train_episode(&mut e, None, None).err().unwrap().to_string();
    assert!(err.contains("weights"), "{err}");
    assert!(QSettings { alpha: 0.0, ..QSettings::default() }.validate().is_err());
}
