//! Tile coding and the learner's sparse path, with known answers: a single tiling reproduces a
//! piecewise-constant function exactly; n offset tilings of a tile resolve 1/n of a tile; the
//! sparse and dense paths give the same Q values and the same updates; a tabular tiling of the
//! corridor learns Q* (known in closed form); save, load and resume are exact with sparse files.

use gnc::env::{BoxSpace, Env, Step, TimeLimit};
use gnc_rl::features::{ActionSet, FeatureMap, SparseFeatures, TileCoding, TileGroup};
use gnc_rl::qlearn::{QLearner, QSettings};

/// A one-step problem: reset shows a point of [0, 1)² from a fixed sequence; any action ends the
/// episode with reward `f(point, action)`.
struct Bandit {
    k: u64,
    point: [f64; 2],
}

/// Piecewise constant on the 3 × 2 grid of [0, 1)²: 10·(column) + (row) − 3·(action index).
fn f(p: [f64; 2], action: f64) -> f64 {
    let (cx, cy) = ((p[0] * 3.0).floor(), (p[1] * 2.0).floor());
    10.0 * cx + cy - 3.0 * action
}

impl Env for Bandit {
    type Obs = [f64; 2];
    type Act = [f64; 1];
    type Info = ();
    type Options = ();
    type Error = std::convert::Infallible;
    fn reset(&mut self, _: Option<u64>, _: Option<&()>) -> Result<([f64; 2], ()), Self::Error> {
        // Roberts' R2 low-discrepancy sequence (steps 1/ρ and 1/ρ², ρ the plastic number): every
        // cell is visited early and often.
        self.k += 1;
        let k = self.k as f64;
        self.point =
            [(0.5 + k * 0.754_877_666_246_692_7).fract(), (0.5 + k * 0.569_840_290_998_053_3).fract()];
        Ok((self.point, ()))
    }
    fn step(&mut self, a: &[f64; 1]) -> Result<Step<[f64; 2], ()>, Self::Error> {
        Ok(Step {
            obs: self.point,
            reward: f(self.point, a[0]),
            terminated: true,
            truncated: false,
            info: (),
        })
    }
    fn action_space(&self) -> BoxSpace {
        BoxSpace::new(vec![0.0], vec![2.0]).unwrap()
    }
    fn observation_space(&self) -> BoxSpace {
        BoxSpace::new(vec![0.0, 0.0], vec![1.0, 1.0]).unwrap()
    }
}

fn group(dims: Vec<usize>, low: Vec<f64>, high: Vec<f64>, tiles: Vec<usize>, tilings: usize) -> TileGroup {
    TileGroup { dims, low, high, tiles, tilings }
}

#[test]
fn one_tiling_reproduces_a_piecewise_constant_function_exactly() {
    let actions = ActionSet::grid(&[vec![0.0, 1.0, 2.0]]).unwrap();
    let tiles =
        TileCoding::new(vec![group(vec![0, 1], vec![0.0; 2], vec![1.0; 2], vec![3, 2], 1)], 3).unwrap();
    // One tiling: one weight per (cell, action), so with α = 1 and γ = 0 a visit sets it to the
    // reward: w ← w + (r − w) = r exactly.
    assert_eq!(tiles.n_tiles(), 4 * 3);
    let s = QSettings {
        alpha: 1.0,
        gamma: 0.0,
        epsilon: 1.0,
        epsilon_decay: 1.0,
        init_weight_bound: 0.0,
        ..QSettings::default()
    };
    let mut q = QLearner::new(tiles, actions, s).unwrap();
    let mut env = Bandit { k: 0, point: [0.0; 2] };
    for _ in 0..300 {
        q.train_episode(&mut env, None, None).unwrap();
    }
    for i in 0..37 {
        let p = [(i as f64 * 0.137).fract(), (i as f64 * 0.291).fract()];
        assert_eq!(q.q_values(&p), vec![f(p, 0.0), f(p, 1.0), f(p, 2.0)], "at {p:?}");
    }
    // The greedy action is the one of the largest reward (action 0) everywhere.
    assert_eq!(q.greedy(&[0.9, 0.9]), 0);
}

#[test]
fn n_offset_tilings_resolve_one_nth_of_a_tile() {
    // 2 tiles across [0, 1] and 4 tilings shifted by 1/4 tile: the active set changes exactly at
    // the multiples of 1/8 (each tiling has 3 tiles: the shift uncovers one).
    let t = TileCoding::new(vec![group(vec![0], vec![0.0], vec![1.0], vec![2], 4)], 1).unwrap();
    assert_eq!((t.n_tiles(), t.n_active(), t.dim()), (12, 4, 12));
    let active = |x: f64| {
        let mut v = vec![];
        t.for_each_tile(&[x], |i| v.push(i));
        v
    };
    for j in 0..8 {
        let (a, b) = (j as f64 / 8.0 + 0.01, (j + 1) as f64 / 8.0 - 0.01);
        assert_eq!(active(a), active(b), "constant on [{j}/8, {}/8)", j + 1);
        assert_eq!(active(a).len(), 4);
        assert!(active(a).windows(2).all(|w| w[0] < w[1]), "increasing");
        if j > 0 {
            assert_ne!(active(a), active(a - 0.02), "changes at {j}/8");
        }
    }
    // Outside the range: the edge tiles; NaN: the low edge.
    assert_eq!(active(-5.0), active(0.0));
    assert_eq!(active(7.0), active(1.0));
    assert_eq!(active(f64::NAN), active(0.0));
    // Two components: the second is shifted by 3/n per tiling (Sutton & Barto's odd
    // displacements), so the tilings' cells differ along both axes.
    let t2 = TileCoding::new(vec![group(vec![0, 1], vec![0.0; 2], vec![1.0; 2], vec![1, 1], 4)], 2).unwrap();
    assert_eq!(t2.n_tiles(), 4 * 4);
    let mut cells = vec![];
    t2.for_each_tile(&[0.3, 0.3], |i| cells.push(i % 4));
    // u = 0.3: tiling k's cell along each axis is floor(0.3 + shift): x shifts 0, ¼, ½, ¾ give
    // 0, 0, 0, 1; y shifts 0, ¾, ½, ¼ give 0, 1, 0, 0; cell = x + 2y.
    assert_eq!(cells, vec![0, 2, 0, 1]);
}

#[test]
fn invalid_tilings_are_refused_with_the_field() {
    let bad = [
        (group(vec![], vec![], vec![], vec![], 1), "dims"),
        (group(vec![0], vec![0.0, 1.0], vec![1.0], vec![2], 1), "low"),
        (group(vec![0], vec![1.0], vec![1.0], vec![2], 1), "high[0]"),
        (group(vec![0], vec![0.0], vec![f64::NAN], vec![2], 1), "high[0]"),
        (group(vec![0], vec![0.0], vec![1.0], vec![0], 1), "tiles[0]"),
        (group(vec![0], vec![0.0], vec![1.0], vec![2], 0), "tilings"),
    ];
    for (g, field) in bad {
        let err = TileCoding::new(vec![g], 2).err().unwrap().to_string();
        assert!(err.contains(field), "{field}: {err}");
    }
    assert!(TileCoding::new(vec![], 2).is_err());
    assert!(TileCoding::new(vec![group(vec![0], vec![0.0], vec![1.0], vec![2], 1)], 0).is_err());
}

/// The tile coding seen only through its dense method (is_sparse false, the default sparse list).
struct DenseOnly(TileCoding);

impl FeatureMap for DenseOnly {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn features(&self, obs: &[f64], index: usize, a: &[f64], out: &mut [f64]) {
        self.0.features(obs, index, a, out);
    }
    fn name(&self) -> String {
        self.0.name()
    }
}

mod common;
use common::{Corridor, N};

fn corridor() -> TimeLimit<Corridor> {
    TimeLimit::new(Corridor { x: 0 }, 200)
}

fn lr() -> ActionSet {
    ActionSet::grid(&[vec![-1.0, 1.0]]).unwrap()
}

/// 4 tilings of 3 tiles over the corridor (coarse: a tile spans about 3 cells).
fn coarse_tiles() -> TileCoding {
    TileCoding::new(vec![group(vec![0], vec![0.0], vec![1.0], vec![3], 4)], 2).unwrap()
}

#[test]
fn sparse_and_dense_paths_agree_bit_for_bit() {
    // The same features either way.
    let t = coarse_tiles();
    let (mut fast, mut slow) = (SparseFeatures::new(), SparseFeatures::new());
    for x in [0.0, 0.3, 0.55, 1.0] {
        t.sparse_features(&[x], &lr(), &mut fast);
        DenseOnly(coarse_tiles()).sparse_features(&[x], &lr(), &mut slow);
        assert_eq!(fast, slow, "x = {x}");
        assert_eq!(fast.n_actions(), 2);
        assert_eq!(fast.action(1).len(), 4);
    }
    // Random initial weights (so every product matters) and exploration: the same learning.
    let s = QSettings {
        alpha: 0.05,
        gamma: 0.9,
        epsilon: 0.5,
        init_weight_bound: 1.0,
        seed: 11,
        ..QSettings::default()
    };
    let mut sparse = QLearner::new(coarse_tiles(), lr(), s.clone()).unwrap();
    let mut dense = QLearner::new(DenseOnly(coarse_tiles()), lr(), s).unwrap();
    assert_eq!(sparse.weights(), dense.weights());
    assert_eq!(sparse.q_values(&[0.4]), dense.q_values(&[0.4]));
    let (mut e1, mut e2) = (corridor(), corridor());
    for _ in 0..60 {
        let (a, _) = sparse.train_episode(&mut e1, None, None).unwrap();
        let (b, _) = dense.train_episode(&mut e2, None, None).unwrap();
        assert_eq!(a, b);
    }
    assert_eq!(sparse.weights(), dense.weights());
    for x in 0..=N {
        let o = [x as f64 / N as f64];
        assert_eq!(sparse.q_values(&o), dense.q_values(&o));
    }
}

#[test]
fn a_tabular_tiling_learns_the_corridors_q_star() {
    // One tiling of N + 1 tiles centred on the cells: a table. Q*(x, +1) = −(1 − γ^(N−x))/(1 − γ)
    // and Q*(x, −1) = −1 + γ·V*(max(x − 1, 0)), V*(x) = Q*(x, +1).
    let gamma: f64 = 0.9;
    let h = 0.5 / N as f64;
    let table =
        TileCoding::new(vec![group(vec![0], vec![-h], vec![1.0 + h], vec![N as usize + 1], 1)], 2).unwrap();
    let s = QSettings {
        alpha: 0.5,
        gamma,
        epsilon: 1.0,
        epsilon_decay: 0.99,
        epsilon_min: 0.3,
        init_weight_bound: 0.0,
        seed: 2,
        ..QSettings::default()
    };
    let mut q = QLearner::new(table, lr(), s).unwrap();
    let mut e = corridor();
    for _ in 0..600 {
        q.train_episode(&mut e, None, None).unwrap();
    }
    let v = |x: i64| -(1.0 - gamma.powi((N - x) as i32)) / (1.0 - gamma);
    for x in 0..N {
        let got = q.q_values(&[x as f64 / N as f64]);
        let want = [-1.0 + gamma * v((x - 1).max(0)), v(x)];
        for k in 0..2 {
            assert!((got[k] - want[k]).abs() < 1e-6, "cell {x} action {k}: {} vs {}", got[k], want[k]);
        }
    }
    let (st, _) = q.run_greedy(&mut e, None, None).unwrap();
    assert_eq!((st.steps, st.terminated), (N as u64, true));
    // Coarse, overlapping tiles generalise across cells and still find the shortest path.
    let s = QSettings {
        alpha: 0.05,
        gamma,
        epsilon: 1.0,
        epsilon_decay: 0.98,
        init_weight_bound: 0.0,
        seed: 4,
        ..QSettings::default()
    };
    let mut q = QLearner::new(coarse_tiles(), lr(), s).unwrap();
    for _ in 0..300 {
        q.train_episode(&mut e, None, None).unwrap();
    }
    let (st, _) = q.run_greedy(&mut e, None, None).unwrap();
    assert_eq!((st.steps, st.terminated), (N as u64, true));
}

#[test]
fn sparse_files_hold_the_nonzero_weights_and_resume_exactly() {
    let dir = std::env::temp_dir().join(format!("gnc-rl-tiles-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("q.json");
    let s = QSettings {
        alpha: 0.05,
        gamma: 0.9,
        epsilon: 1.0,
        epsilon_decay: 0.98,
        init_weight_bound: 0.0,
        seed: 9,
        ..QSettings::default()
    };
    // Many more tiles than the corridor visits: most weights stay exactly zero.
    let big = || TileCoding::new(vec![group(vec![0], vec![0.0], vec![1.0], vec![400], 8)], 2).unwrap();
    let run = |episodes: usize| {
        let mut q = QLearner::new(big(), lr(), s.clone()).unwrap();
        let mut e = corridor();
        for _ in 0..episodes {
            q.train_episode(&mut e, None, None).unwrap();
        }
        q
    };
    let full = run(30);
    run(15).save(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("\"nonzero_weights\"") && !text.contains("\"weights\""), "sparse file");
    let nonzero = full.weights().iter().filter(|w| **w != 0.0).count();
    assert!(nonzero < full.weights().len() / 10, "{nonzero} of {}", full.weights().len());
    let mut q = QLearner::load(big(), &path).unwrap();
    assert_eq!(q.episodes(), 15);
    let mut e = corridor();
    for _ in 0..15 {
        q.train_episode(&mut e, None, None).unwrap();
    }
    assert_eq!(q.weights(), full.weights());
    // A file for other tilings is refused.
    assert!(QLearner::load(coarse_tiles(), &path).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn action_repeat_holds_each_decision_and_discounts_per_decision() {
    // Each decision moves two cells (one if the goal comes first) for −2 (−1): with the table of
    // the corridor, Q*(x, +1) = −1 at N − 1, −2 at N − 2, −2 + γ·Q*(x + 2, +1) below, and
    // Q*(x, −1) = −2 + γ·Q*(max(x − 2, 0), +1).
    let gamma: f64 = 0.9;
    let h = 0.5 / N as f64;
    let table =
        TileCoding::new(vec![group(vec![0], vec![-h], vec![1.0 + h], vec![N as usize + 1], 1)], 2).unwrap();
    let s = QSettings {
        alpha: 0.5,
        gamma,
        epsilon: 1.0,
        epsilon_decay: 0.99,
        epsilon_min: 0.3,
        init_weight_bound: 0.0,
        action_repeat: 2,
        seed: 5,
        ..QSettings::default()
    };
    let mut q = QLearner::new(table, lr(), s).unwrap();
    assert_eq!(q.action_repeat(), 2);
    let mut e = corridor();
    for _ in 0..600 {
        q.train_episode(&mut e, None, None).unwrap();
    }
    fn v(x: i64, gamma: f64) -> f64 {
        match N - x {
            1 => -1.0,
            2 => -2.0,
            _ => -2.0 + gamma * v(x + 2, gamma),
        }
    }
    // Decisions start at cell 0 and move by two: the even cells (and the walls) are the ones
    // visited under either action.
    for x in (0..N).step_by(2) {
        let got = q.q_values(&[x as f64 / N as f64]);
        let want = [-2.0 + gamma * v((x - 2).max(0), gamma), v(x, gamma)];
        for k in 0..2 {
            assert!((got[k] - want[k]).abs() < 1e-6, "cell {x} action {k}: {} vs {}", got[k], want[k]);
        }
    }
    // The greedy episode: N environment steps (the figures count steps, not decisions).
    let (st, _) = q.run_greedy(&mut e, None, None).unwrap();
    assert_eq!((st.steps, st.terminated, st.episode_return), (N as u64, true, -(N as f64)));
    assert!(QSettings { action_repeat: 0, ..QSettings::default() }.validate().is_err());
}
