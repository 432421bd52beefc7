//! Q-learning with linear function approximation (the thesis's Main Algorithm 3).
//!
//! Q(s, a) = wᵀφ(s, a) over a [`FeatureMap`] and a finite [`ActionSet`]. Each step takes the
//! greedy action argmax_a Q(s, a) or, with probability ε, a uniformly random one; after the step
//! the off-policy TD(0) update
//!
//! δ = r + γ·max_a' Q(s', a') − Q(s, a),  w ← w + α·δ·φ(s, a)
//!
//! with no bootstrap from a terminal state (a truncated episode — a time limit — still
//! bootstraps: the state was not terminal). ε decays by a factor per episode down to a floor.
//!
//! With `action_repeat` k > 1 (frame skipping, as Mnih et al.'s DQN) a decision holds its action
//! for k environment steps (fewer if the episode ends first): r is the sum of their rewards and
//! γ is per decision, so credit travels k times faster in time; a policy run elsewhere must
//! hold each greedy action for k steps too ([`QLearner::action_repeat`]).
//!
//! Exploration draws come from a stream derived from the seed and the episode number, so a run
//! resumed from a saved file continues exactly as the uninterrupted one would.
//!
//! A sparse feature map ([`FeatureMap::is_sparse`], e.g. [`TileCoding`](crate::features::TileCoding))
//! is evaluated through its nonzero features: a step costs O(nonzeros × actions), not
//! O(dim × actions), and its weights are saved as the nonzero ones only. The sparse path gives
//! the same Q values and updates as the dense one (the products it skips are zeros).
//!
//! Differences from the thesis code, on purpose: its random action never picks the last action
//! of the set (`randint(0, n − 1)` excludes n − 1), and it bootstraps from terminal states; both
//! are fixed here. Its defaults are kept: α = 0.001, γ = 0.9, ε = 0.1 decaying ×0.999 per
//! episode, weights drawn uniformly in ±10.

use crate::RlError;
use crate::features::{ActionSet, FeatureMap, SparseFeatures};
use gnc::config::{InvalidField, check};
use gnc::env::{FromSlice, SliceEnv};
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// Learning settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QSettings {
    /// Learning rate α (> 0; default 0.001, the thesis's).
    pub alpha: f64,
    /// Discount γ ∈ [0, 1] (default 0.9).
    pub gamma: f64,
    /// Initial exploration probability ε ∈ [0, 1] (default 0.1).
    pub epsilon: f64,
    /// Factor on ε after each episode, in (0, 1] (default 0.999).
    pub epsilon_decay: f64,
    /// Floor of ε (default 0).
    pub epsilon_min: f64,
    /// Initial weights uniform in ±this (≥ 0; default 10, the thesis's optimistic start).
    pub init_weight_bound: f64,
    /// Clip |δ| to this (> 0; default none). Large features make plain TD(0) with linear
    /// approximation diverge; a clip bounds each update.
    pub td_clip: Option<f64>,
    /// Environment steps each decision's action is held for (≥ 1; default 1: a decision every
    /// step). γ is per decision.
    pub action_repeat: u32,
    /// Seed of the initial weights and of the exploration.
    pub seed: u64,
}

impl Default for QSettings {
    fn default() -> Self {
        Self {
            alpha: 0.001,
            gamma: 0.9,
            epsilon: 0.1,
            epsilon_decay: 0.999,
            epsilon_min: 0.0,
            init_weight_bound: 10.0,
            td_clip: None,
            action_repeat: 1,
            seed: 0,
        }
    }
}

impl QSettings {
    /// Check the fields.
    ///
    /// # Errors
    /// The first field out of its range.
    pub fn validate(&self) -> Result<(), InvalidField> {
        check(self.alpha.is_finite() && self.alpha > 0.0, "alpha", self.alpha, "a number > 0")?;
        let unit = |v: f64| (0.0..=1.0).contains(&v);
        check(unit(self.gamma), "gamma", self.gamma, "a number in [0, 1]")?;
        check(unit(self.epsilon), "epsilon", self.epsilon, "a number in [0, 1]")?;
        let d = self.epsilon_decay;
        check(d > 0.0 && d <= 1.0, "epsilon_decay", d, "a number in (0, 1]")?;
        check(unit(self.epsilon_min), "epsilon_min", self.epsilon_min, "a number in [0, 1]")?;
        let b = self.init_weight_bound;
        check(b.is_finite() && b >= 0.0, "init_weight_bound", b, "a number >= 0")?;
        let c = self.td_clip.unwrap_or(1.0);
        check(c.is_finite() && c > 0.0, "td_clip", c, "a number > 0")?;
        check(self.action_repeat >= 1, "action_repeat", self.action_repeat, "at least 1")
    }
}

/// What one episode did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// Sum of rewards.
    pub episode_return: f64,
    /// Steps.
    pub steps: u64,
    /// Ended in a terminal state (not cut off).
    pub terminated: bool,
    /// ε used in the episode.
    pub epsilon: f64,
}

/// A linear-FA Q-learner (module docs).
#[derive(Clone)]
pub struct QLearner<F> {
    features: F,
    actions: ActionSet,
    settings: QSettings,
    w: Vec<f64>,
    epsilon: f64,
    episodes: u64,
    // The map is evaluated through its nonzero features (FeatureMap::is_sparse).
    sparse: bool,
    // Scratch (no allocation per step): φ(s, a) for every action of the current state, and of
    // the action taken — dense (phi, phi_sa) or sparse (sf, sf_sa) as the map is.
    phi: Vec<f64>,
    phi_sa: Vec<f64>,
    sf: SparseFeatures,
    sf_sa: Vec<(usize, f64)>,
}

impl<F: FeatureMap> QLearner<F> {
    /// A learner with fresh weights.
    ///
    /// # Errors
    /// Invalid settings or a feature map of dimension 0.
    pub fn new(features: F, actions: ActionSet, settings: QSettings) -> Result<Self, InvalidField> {
        settings.validate()?;
        let d = features.dim();
        check(d > 0, "features", d, "at least one feature")?;
        let mut rng = gnc::rng::stream(settings.seed, "qlearn-init");
        let b = settings.init_weight_bound;
        let w = (0..d).map(|_| if b > 0.0 { rng.random_range(-b..=b) } else { 0.0 }).collect();
        let sparse = features.is_sparse();
        // The dense scratch is d × actions values: not allocated for a sparse map (whose d may be
        // large).
        let (phi, phi_sa) =
            if sparse { (vec![], vec![]) } else { (vec![0.0; d * actions.len()], vec![0.0; d]) };
        Ok(Self {
            epsilon: settings.epsilon,
            features,
            actions,
            settings,
            w,
            episodes: 0,
            sparse,
            phi,
            phi_sa,
            sf: SparseFeatures::new(),
            sf_sa: vec![],
        })
    }

    /// The weights w.
    pub fn weights(&self) -> &[f64] {
        &self.w
    }

    /// The action set.
    pub fn actions(&self) -> &ActionSet {
        &self.actions
    }

    /// Episodes trained so far.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The current ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// Environment steps a decision holds its action for (`QSettings::action_repeat`): a greedy
    /// policy run outside [`QLearner::run_greedy`] must hold each action this long.
    pub fn action_repeat(&self) -> u32 {
        self.settings.action_repeat
    }

    /// The settings.
    pub fn settings(&self) -> &QSettings {
        &self.settings
    }

    /// Fill the scratch with φ(obs, a) for every action; return the Q values' argmax and max.
    fn evaluate_all(&mut self, obs: &[f64]) -> (usize, f64) {
        if self.sparse {
            self.features.sparse_features(obs, &self.actions, &mut self.sf);
            let (mut best, mut qmax) = (0, f64::NEG_INFINITY);
            for i in 0..self.actions.len() {
                let q = sparse_dot(self.sf.action(i), &self.w);
                if q > qmax {
                    (best, qmax) = (i, q);
                }
            }
            return (best, qmax);
        }
        let d = self.w.len();
        let (mut best, mut qmax) = (0, f64::NEG_INFINITY);
        for (i, a) in self.actions.iter().enumerate() {
            let phi = &mut self.phi[i * d..(i + 1) * d];
            self.features.features(obs, i, a, phi);
            let q: f64 = phi.iter().zip(&self.w).map(|(p, w)| p * w).sum();
            if q > qmax {
                (best, qmax) = (i, q);
            }
        }
        (best, qmax)
    }

    /// Q(obs, a) for every action.
    pub fn q_values(&mut self, obs: &[f64]) -> Vec<f64> {
        self.evaluate_all(obs);
        if self.sparse {
            return (0..self.actions.len()).map(|i| sparse_dot(self.sf.action(i), &self.w)).collect();
        }
        let d = self.w.len();
        (0..self.actions.len())
            .map(|i| self.phi[i * d..(i + 1) * d].iter().zip(&self.w).map(|(p, w)| p * w).sum())
            .collect()
    }

    /// The greedy action's index for `obs`.
    pub fn greedy(&mut self, obs: &[f64]) -> usize {
        self.evaluate_all(obs).0
    }

    /// Train one episode on `env` (reset with `seed` and `options`): ε-greedy actions, a TD(0)
    /// update after every step, then ε decays. Returns the episode's figures and the last info.
    ///
    /// # Errors
    /// The environment's errors, or weights that became non-finite (the update diverged: lower
    /// α or set `td_clip`).
    pub fn train_episode<E>(
        &mut self,
        env: &mut E,
        seed: Option<u64>,
        options: Option<&E::Options>,
    ) -> Result<(EpisodeStats, E::Info), RlError>
    where
        E: SliceEnv,
    {
        let env_err = |e: E::Error| RlError::Env(Box::new(e));
        let mut rng = gnc::rng::stream(self.settings.seed ^ self.episodes.rotate_left(32), "qlearn-explore");
        let (obs, _) = env.reset(seed, options).map_err(env_err)?;
        let mut obs = obs.as_ref().to_vec();
        let d = self.w.len();
        let mut stats =
            EpisodeStats { episode_return: 0.0, steps: 0, terminated: false, epsilon: self.epsilon };
        let mut greedy = self.evaluate_all(&obs).0;
        loop {
            let i = if rng.random::<f64>() < self.epsilon {
                rng.random_range(0..self.actions.len())
            } else {
                greedy
            };
            let q_sa = if self.sparse {
                self.sf_sa.clear();
                self.sf_sa.extend_from_slice(self.sf.action(i));
                sparse_dot(&self.sf_sa, &self.w)
            } else {
                self.phi_sa.copy_from_slice(&self.phi[i * d..(i + 1) * d]);
                self.phi_sa.iter().zip(&self.w).map(|(p, w)| p * w).sum()
            };
            let st = self.take_step(env, i, &mut obs, &mut stats)?;
            let (next_greedy, q_next) = self.evaluate_all(&obs);
            let target = st.reward + if st.terminated { 0.0 } else { self.settings.gamma * q_next };
            let clip = self.settings.td_clip.unwrap_or(f64::INFINITY);
            let delta = (target - q_sa).clamp(-clip, clip);
            let step = self.settings.alpha * delta;
            let finite = if self.sparse {
                // Only the active weights move: only they need checking.
                for &(j, p) in &self.sf_sa {
                    self.w[j] += step * p;
                }
                self.sf_sa.iter().all(|&(j, _)| self.w[j].is_finite())
            } else {
                for (w, p) in self.w.iter_mut().zip(&self.phi_sa) {
                    *w += step * p;
                }
                self.w.iter().all(|w| w.is_finite())
            };
            if !step.is_finite() || !finite {
                return Err(InvalidField::new(
                    "weights",
                    format!("non-finite at episode {} step {}", self.episodes, stats.steps),
                    "finite weights (lower alpha or set td_clip)",
                )
                .into());
            }
            if st.terminated || st.truncated {
                stats.terminated = st.terminated;
                self.episodes += 1;
                self.epsilon = (self.epsilon * self.settings.epsilon_decay).max(self.settings.epsilon_min);
                return Ok((stats, st.info));
            }
            // The weights changed: the greedy choice for the new state uses them.
            greedy = if step == 0.0 { next_greedy } else { self.evaluate_all(&obs).0 };
        }
    }

    /// Step `env` with action `i`, `action_repeat` times or until the episode ends; add to the
    /// episode's figures; the new observation into `obs`. The step returned is the last one with
    /// the sum of the rewards.
    fn take_step<E>(
        &self,
        env: &mut E,
        i: usize,
        obs: &mut Vec<f64>,
        stats: &mut EpisodeStats,
    ) -> Result<gnc::env::Step<E::Obs, E::Info>, RlError>
    where
        E: SliceEnv,
    {
        let act = E::Act::from_slice(self.actions.get(i));
        let mut reward = 0.0;
        let mut k = 0;
        let mut st = loop {
            let st = env.step(&act).map_err(|e| RlError::Env(Box::new(e)))?;
            stats.episode_return += st.reward;
            stats.steps += 1;
            // The first reward as is (a one-step decision's reward bit for bit).
            reward = if k == 0 { st.reward } else { reward + st.reward };
            k += 1;
            if st.terminated || st.truncated || k >= self.settings.action_repeat {
                break st;
            }
        };
        st.reward = reward;
        obs.clear();
        obs.extend_from_slice(st.obs.as_ref());
        Ok(st)
    }

    /// Run one greedy episode without learning.
    ///
    /// # Errors
    /// The environment's errors.
    pub fn run_greedy<E>(
        &mut self,
        env: &mut E,
        seed: Option<u64>,
        options: Option<&E::Options>,
    ) -> Result<(EpisodeStats, E::Info), RlError>
    where
        E: SliceEnv,
    {
        let env_err = |e: E::Error| RlError::Env(Box::new(e));
        let (obs, _) = env.reset(seed, options).map_err(env_err)?;
        let mut obs = obs.as_ref().to_vec();
        let mut stats = EpisodeStats { episode_return: 0.0, steps: 0, terminated: false, epsilon: 0.0 };
        loop {
            let i = self.greedy(&obs);
            let st = self.take_step(env, i, &mut obs, &mut stats)?;
            if st.terminated || st.truncated {
                stats.terminated = st.terminated;
                return Ok((stats, st.info));
            }
        }
    }

    /// Write the learner to `path` as JSON, atomically (a temporary file renamed over it). A
    /// sparse map's weights are written as the nonzero ones (`nonzero_weights`: [index, value]
    /// pairs, with `dim`), a dense map's as the full list (`weights`).
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn save(&self, path: &std::path::Path) -> Result<(), RlError> {
        let (format, weights, nonzero_weights, dim) = if self.sparse {
            // Exact zeros (never-visited tiles, with zero initial weights) are left out.
            let nz = self.w.iter().enumerate().filter(|(_, w)| **w != 0.0).map(|(j, w)| (j, *w)).collect();
            (FORMAT_SPARSE, None, Some(nz), Some(self.w.len()))
        } else {
            (FORMAT, Some(self.w.clone()), None, None)
        };
        let file = SavedQ {
            format: format.into(),
            feature_map: self.features.name(),
            actions: self.actions.clone(),
            settings: self.settings.clone(),
            weights,
            dim,
            nonzero_weights,
            epsilon: self.epsilon,
            episodes: self.episodes,
        };
        let io = |source| RlError::Io { path: path.display().to_string(), source };
        let text = serde_json::to_string(&file).map_err(|e| io(e.into()))?;
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, text).map_err(io)?;
        std::fs::rename(&tmp, path).map_err(io)
    }

    /// Read a learner saved by [`QLearner::save`] with the same feature map.
    ///
    /// # Errors
    /// The file cannot be read, is malformed, or was written with another feature map.
    pub fn load(features: F, path: &std::path::Path) -> Result<Self, RlError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| RlError::Io { path: p.clone(), source })?;
        let f: SavedQ = serde_json::from_str(&text)
            .map_err(|e| RlError::Format { path: p.clone(), msg: e.to_string() })?;
        let bad = |msg: String| RlError::Format { path: p.clone(), msg };
        let weights = match (f.format.as_str(), f.weights, f.dim, f.nonzero_weights) {
            (FORMAT, Some(w), None, None) => w,
            (FORMAT_SPARSE, None, Some(dim), Some(nz)) => {
                if dim != features.dim() {
                    return Err(bad(format!(
                        "written for feature map {:?} with {dim} weights, not {:?} with {}",
                        f.feature_map,
                        features.name(),
                        features.dim()
                    )));
                }
                let mut w = vec![0.0; dim];
                for (j, v) in nz {
                    *w.get_mut(j).ok_or_else(|| bad(format!("weight index {j} beyond dim {dim}")))? = v;
                }
                w
            }
            (FORMAT | FORMAT_SPARSE, ..) => {
                return Err(bad("weights: expected `weights`, or `dim` and `nonzero_weights`".into()));
            }
            (other, ..) => {
                return Err(bad(format!("format {other:?}, expected {FORMAT:?} or {FORMAT_SPARSE:?}")));
            }
        };
        if f.feature_map != features.name() || weights.len() != features.dim() {
            return Err(bad(format!(
                "written for feature map {:?} with {} weights, not {:?} with {}",
                f.feature_map,
                weights.len(),
                features.name(),
                features.dim()
            )));
        }
        f.settings.validate().map_err(|e| bad(e.to_string()))?;
        if weights.iter().any(|w| !w.is_finite()) {
            return Err(bad("non-finite weight".into()));
        }
        let mut q = Self::new(features, f.actions, f.settings).map_err(|e| bad(e.to_string()))?;
        q.w = weights;
        q.epsilon = f.epsilon;
        q.episodes = f.episodes;
        Ok(q)
    }
}

/// The name of the feature map a file saved by [`QLearner::save`] was written with (to pick the
/// map before [`QLearner::load`]).
///
/// # Errors
/// The file cannot be read or is not such a file.
pub fn saved_feature_map(path: &std::path::Path) -> Result<String, RlError> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| RlError::Io { path: p.clone(), source })?;
    let f: SavedQ =
        serde_json::from_str(&text).map_err(|e| RlError::Format { path: p, msg: e.to_string() })?;
    Ok(f.feature_map)
}

/// Σ value · w[index] over a sparse feature list (the dense dot product's order and products).
fn sparse_dot(phi: &[(usize, f64)], w: &[f64]) -> f64 {
    phi.iter().map(|&(j, p)| p * w[j]).sum()
}

/// A dense map's file: every weight in `weights`.
const FORMAT: &str = "gnc-rl/linear-q/1";
/// A sparse map's file: `dim` and the nonzero weights as [index, value] pairs.
const FORMAT_SPARSE: &str = "gnc-rl/linear-q/2";

#[derive(Serialize, Deserialize)]
struct SavedQ {
    format: String,
    feature_map: String,
    actions: ActionSet,
    settings: QSettings,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    weights: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    dim: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    nonzero_weights: Option<Vec<(usize, f64)>>,
    epsilon: f64,
    episodes: u64,
}
