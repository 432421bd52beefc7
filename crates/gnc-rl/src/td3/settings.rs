//! Settings of DDPG and TD3, read from TOML (`crates/gnc-cli/policies/*.toml` hold the thesis's
//! DDPG and our TD3).

use crate::nn::Activation;
use crate::noise::NoiseKind;
use gnc::config::InvalidField;
use serde::{Deserialize, Serialize};

/// Which actor–critic method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Algo {
    /// Lillicrap et al. (2016): one critic, actor and targets updated every step.
    Ddpg,
    /// Fujimoto et al. (2018): twin critics (the smaller target value), target policy
    /// smoothing, delayed actor and target updates.
    Td3,
}

impl Algo {
    /// `ddpg` or `td3`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ddpg => "ddpg",
            Self::Td3 => "td3",
        }
    }
}

/// Everything an actor–critic run is set up with. Defaults are TD3's paper values with smaller
/// networks (see the fields); `ddpg-thesis.toml` holds the thesis's DDPG.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentSettings {
    /// DDPG or TD3.
    pub algo: Algo,
    /// Hidden layer widths of the actor and of each critic.
    pub hidden: Vec<usize>,
    /// Activation of each hidden layer (one per width).
    pub activations: Vec<Activation>,
    /// Actor's Adam step size.
    pub actor_lr: f32,
    /// Critics' Adam step size.
    pub critic_lr: f32,
    /// Discount factor per step.
    pub gamma: f64,
    /// Polyak factor of the target networks per update.
    pub tau: f32,
    /// Transitions per gradient step.
    pub batch: usize,
    /// Replay capacity, transitions.
    pub buffer: usize,
    /// Steps of uniformly random actions before the policy acts.
    pub random_steps: u64,
    /// Steps before the first gradient step.
    pub learning_starts: u64,
    /// Gradient steps per decision.
    pub updates_per_step: u32,
    /// Environment steps each action is held for (a decision every this many steps; the
    /// transition's reward is the sum over them and γ applies per decision). At 60 Hz and
    /// γ = 0.99 a decision per step looks ~1.7 s ahead, too short to see a landing.
    pub action_repeat: u32,
    /// Exploration noise (normalised action units).
    pub noise: NoiseKind,
    /// TD3: standard deviation of the target policy smoothing noise (normalised units).
    pub policy_noise: f64,
    /// TD3: the smoothing noise is clipped to ±this.
    pub noise_clip: f64,
    /// TD3: critic updates per actor (and target) update.
    pub policy_delay: u32,
    /// Largest gradient 2-norm; a larger gradient is scaled down to it (absent: no clipping).
    pub max_grad_norm: Option<f32>,
    /// Normalise observations by running statistics (off: as the environment gives them,
    /// clipped to ±`obs_clip`).
    pub normalize_obs: bool,
    /// Floor of the observation normaliser's standard deviation.
    pub obs_min_std: f64,
    /// Normalised observations are clipped to ±this.
    pub obs_clip: f64,
    /// Half-width of the uniform initialisation of the last layers.
    pub last_layer_init: f32,
    /// Seed of the weights, the noise and the replay sampling.
    pub seed: u64,
}

impl Default for AgentSettings {
    fn default() -> Self {
        Self {
            algo: Algo::Td3,
            hidden: vec![128, 128],
            activations: vec![Activation::Relu, Activation::Relu],
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            gamma: 0.99,
            tau: 0.005,
            batch: 128,
            buffer: 1_000_000,
            random_steps: 10_000,
            learning_starts: 5_000,
            updates_per_step: 1,
            action_repeat: 1,
            noise: NoiseKind::Gaussian { sigma: 0.1 },
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_delay: 2,
            max_grad_norm: None,
            normalize_obs: true,
            obs_min_std: 1e-2,
            obs_clip: 10.0,
            last_layer_init: 3e-3,
            seed: 0,
        }
    }
}

impl AgentSettings {
    /// The thesis's DDPG (`control_and_ai/DDPG`): 400 ReLU – 300 sigmoid networks, Adam
    /// 10⁻⁴ (actor) and 10⁻³ (critic), γ 0.99, τ 0.001, batch 100, a 10⁶ buffer, and its
    /// exploration a ← a + 0.2(0 − a) + N(0, 0.4²) per step, which is an OU process with
    /// θ·dt = 0.2 and σ√dt = 0.4 (here sampled exactly: θ = 0.223, σ = 0.42 per step).
    pub fn ddpg_thesis() -> Self {
        // (1 − θdt) = e^{−θ} → θ = −ln 0.8; σ² (1 − e^{−2θ})/(2θ) = 0.16 → σ.
        let theta = -(0.8f64).ln();
        let sigma = (0.16 * 2.0 * theta / (1.0 - 0.64)).sqrt();
        Self {
            algo: Algo::Ddpg,
            hidden: vec![400, 300],
            activations: vec![Activation::Relu, Activation::Sigmoid],
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            tau: 0.001,
            batch: 100,
            random_steps: 0,
            learning_starts: 100,
            noise: NoiseKind::OrnsteinUhlenbeck { theta, sigma, dt: 1.0 },
            policy_delay: 1,
            ..Self::default()
        }
    }

    /// Check every field.
    ///
    /// # Errors
    /// The first field out of its range, by name.
    pub fn validate(&self) -> Result<(), InvalidField> {
        let bad = |f: &str, v: String, acc: &str| Err(InvalidField::new(f, v, acc));
        if self.hidden.is_empty() || self.hidden.contains(&0) {
            return bad("hidden", format!("{:?}", self.hidden), "at least one width, each > 0");
        }
        if self.activations.len() != self.hidden.len() {
            return bad("activations", format!("{} entries", self.activations.len()), "one per hidden layer");
        }
        for (f, v) in [
            ("actor_lr", self.actor_lr),
            ("critic_lr", self.critic_lr),
            ("last_layer_init", self.last_layer_init),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(f, v.to_string(), "a number > 0");
            }
        }
        if !(self.gamma > 0.0 && self.gamma < 1.0) {
            return bad("gamma", self.gamma.to_string(), "a number in (0, 1)");
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return bad("tau", self.tau.to_string(), "a number in (0, 1]");
        }
        if self.batch == 0 || self.buffer < self.batch {
            return bad("batch", format!("{} (buffer {})", self.batch, self.buffer), "> 0 and ≤ buffer");
        }
        if self.updates_per_step == 0 {
            return bad("updates_per_step", "0".into(), "≥ 1");
        }
        if self.action_repeat == 0 {
            return bad("action_repeat", "0".into(), "≥ 1");
        }
        if self.policy_delay == 0 {
            return bad("policy_delay", "0".into(), "≥ 1");
        }
        match self.noise {
            NoiseKind::Gaussian { sigma } if !(sigma >= 0.0 && sigma.is_finite()) => {
                return bad("noise.sigma", sigma.to_string(), "a number ≥ 0");
            }
            NoiseKind::OrnsteinUhlenbeck { theta, sigma, dt }
                if !(theta > 0.0 && sigma >= 0.0 && dt > 0.0 && (theta + sigma + dt).is_finite()) =>
            {
                return bad("noise", format!("θ {theta}, σ {sigma}, dt {dt}"), "θ > 0, σ ≥ 0, dt > 0");
            }
            _ => {}
        }
        for (f, v) in [("policy_noise", self.policy_noise), ("noise_clip", self.noise_clip)] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(f, v.to_string(), "a number ≥ 0");
            }
        }
        if let Some(g) = self.max_grad_norm.filter(|g| !(*g > 0.0 && g.is_finite())) {
            return bad("max_grad_norm", g.to_string(), "a number > 0 (leave it out for no clipping)");
        }
        if !(self.obs_min_std > 0.0 && self.obs_min_std.is_finite()) {
            return bad("obs_min_std", self.obs_min_std.to_string(), "a number > 0");
        }
        if !(self.obs_clip > 0.0) {
            return bad("obs_clip", self.obs_clip.to_string(), "a number > 0");
        }
        Ok(())
    }
}
