//! DDPG (Lillicrap et al., 2016) and TD3 (Fujimoto et al., 2018) over any [`SliceEnv`] with a
//! bounded action box.
//!
//! * [`settings`]: the hyper-parameters ([`AgentSettings`]; TD3 defaults, the thesis's DDPG in
//!   [`AgentSettings::ddpg_thesis`]).
//! * [`agent`]: acting with exploration, the replay buffer, one gradient step.
//! * [`checkpoint`]: the whole training state in one file, written atomically, read back bit
//!   for bit; checksums of its parts.
//! * [`episode`]: one training or evaluation episode on an environment.
//!
//! The networks are [`crate::nn`]'s: actor s ↦ tanh(…) ∈ [−1, 1]ⁿ, mapped affinely onto the
//! environment's action box; critics (s, a) ↦ ℝ. Observations are normalised by running
//! statistics ([`crate::normalize`]), which a saved [`Policy`] carries.
//!
//! # Example
//! ```
//! use gnc_rl::td3::{Agent, AgentSettings};
//!
//! let settings = AgentSettings { hidden: vec![16, 16], buffer: 1000, batch: 32, learning_starts: 32, ..AgentSettings::default() };
//! let mut agent = Agent::new(2, 1, settings).unwrap();
//! let mut a = [0.0f32];
//! for k in 0..40 {
//!     let s = [k as f64 * 0.1, 0.0];
//!     agent.act(&s, true, &mut a);
//!     agent.observe(&s, &a, -(s[0] * s[0]), &[s[0] + 0.1, 0.0], false);
//! }
//! assert_eq!(agent.updates_due(), 1);
//! let stats = agent.update();
//! assert!(stats.critic_loss.is_finite());
//! ```

pub mod agent;
pub mod checkpoint;
pub mod episode;
pub mod settings;

pub use agent::{Agent, UpdateStats};
pub use settings::{AgentSettings, Algo};

use crate::RlError;
use crate::nn::Mlp;
use crate::normalize::FrozenNorm;
use gnc::env::SliceEnv;
use serde::{Deserialize, Serialize};

/// A trained deterministic policy: the actor, its observation normaliser and the action box it
/// maps onto. Its JSON file is what `gnc eval` reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Policy {
    /// The actor's shape.
    pub actor: Mlp,
    /// The actor's parameters.
    pub params: Vec<f32>,
    /// Observation normalisation.
    pub norm: FrozenNorm,
}

/// The file format of a saved [`Policy`].
#[derive(Serialize, Deserialize)]
struct PolicyFile {
    format: String,
    algo: String,
    /// Lower bounds of the environment's action box.
    low: Vec<f64>,
    /// Upper bounds.
    high: Vec<f64>,
    /// Environment steps each action is held for.
    #[serde(default = "one")]
    action_repeat: u32,
    /// Free-form provenance (command, seed, steps).
    provenance: serde_json::Value,
    policy: Policy,
}

fn one() -> u32 {
    1
}

const POLICY_FORMAT: &str = "gnc-rl/actor-policy/1";

/// A policy as it acts on an environment: normalise, run the actor, map onto the box.
#[derive(Clone, Debug)]
pub struct BoxPolicy {
    /// The policy.
    pub policy: Policy,
    /// Action box, lower bounds.
    pub low: Vec<f64>,
    /// Action box, upper bounds.
    pub high: Vec<f64>,
    /// Which method trained it (`ddpg` or `td3`).
    pub algo: String,
    /// Environment steps each action is held for (what it was trained with).
    pub action_repeat: u32,
    scratch: (Vec<f32>, Vec<f32>),
    s: Vec<f32>,
    a: Vec<f32>,
}

impl BoxPolicy {
    /// `policy` acting on the box [low, high].
    pub fn new(policy: Policy, low: Vec<f64>, high: Vec<f64>, algo: &str) -> Self {
        let (no, na) = (policy.actor.input(), policy.actor.output());
        Self {
            policy,
            low,
            high,
            algo: algo.into(),
            action_repeat: 1,
            scratch: Default::default(),
            s: vec![0.0; no],
            a: vec![0.0; na],
        }
    }
    /// Hold each action for `k` environment steps (as the agent was trained).
    pub fn with_action_repeat(mut self, k: u32) -> Self {
        self.action_repeat = k.max(1);
        self
    }
    /// The action at `obs`, in the environment's units.
    pub fn act(&mut self, obs: &[f64], out: &mut [f64]) {
        self.policy.norm.apply(obs, &mut self.s);
        self.policy.actor.eval_one(&self.policy.params, &self.s, &mut self.scratch, &mut self.a);
        to_box(&self.a, &self.low, &self.high, out);
    }
    /// Write it as JSON to `path` (atomically: a temporary file, then a rename), with
    /// `provenance` recorded beside it.
    ///
    /// # Errors
    /// Writing failed.
    pub fn save(&self, path: &std::path::Path, provenance: serde_json::Value) -> Result<(), RlError> {
        let f = PolicyFile {
            format: POLICY_FORMAT.into(),
            algo: self.algo.clone(),
            low: self.low.clone(),
            high: self.high.clone(),
            action_repeat: self.action_repeat,
            provenance,
            policy: self.policy.clone(),
        };
        let text = serde_json::to_string(&f)
            .map_err(|e| RlError::Format { path: path.display().to_string(), msg: e.to_string() })?;
        checkpoint::write_atomic(path, text.as_bytes())
    }
    /// Read a policy written by [`save`](Self::save).
    ///
    /// # Errors
    /// The file cannot be read or is not a policy file.
    pub fn load(path: &std::path::Path) -> Result<Self, RlError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| RlError::Io { path: path.display().to_string(), source })?;
        Self::from_json(&text).map_err(|msg| RlError::Format { path: path.display().to_string(), msg })
    }
    /// Parse the JSON of a policy file.
    ///
    /// # Errors
    /// Not a policy file, or sizes that do not fit.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let f: PolicyFile = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if f.format != POLICY_FORMAT {
            return Err(format!("format {:?}, expected {POLICY_FORMAT:?}", f.format));
        }
        let p = &f.policy;
        if p.params.len() != p.actor.n_params()
            || p.norm.mean.len() != p.actor.input()
            || p.norm.std.len() != p.actor.input()
            || f.low.len() != p.actor.output()
            || f.high.len() != p.actor.output()
        {
            return Err("sizes of the actor, normaliser and action box do not fit".into());
        }
        if p.params.iter().any(|v| !v.is_finite()) || f.low.iter().chain(&f.high).any(|v| !v.is_finite()) {
            return Err("non-finite parameters or action bounds".into());
        }
        if f.action_repeat == 0 {
            return Err("action_repeat 0 (must be ≥ 1)".into());
        }
        Ok(Self::new(f.policy, f.low, f.high, &f.algo).with_action_repeat(f.action_repeat))
    }
}

/// a ∈ [−1, 1]ⁿ onto [low, high].
pub fn to_box(a: &[f32], low: &[f64], high: &[f64], out: &mut [f64]) {
    for (((o, &a), l), h) in out.iter_mut().zip(a).zip(low).zip(high) {
        *o = l + (f64::from(a) + 1.0) * 0.5 * (h - l);
    }
}

/// The action box of `env`, which must be bounded.
///
/// # Errors
/// An unbounded component.
pub fn action_box<E: SliceEnv>(env: &E) -> Result<(Vec<f64>, Vec<f64>), RlError> {
    let b = env.action_space();
    if !b.is_bounded() {
        return Err(gnc::config::InvalidField::new("action_space", format!("{b:?}"), "a bounded box").into());
    }
    Ok((b.low, b.high))
}
