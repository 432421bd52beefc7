//! # gnc-rl — reinforcement learning over the core's [`gnc::env::Env`] trait
//!
//! Generic over any environment whose observations read as `&[f64]` and whose actions are
//! built from `&[f64]` ([`gnc::env::FromSlice`]); it knows no vehicle.
//!
//! * [`features`]: feature maps φ(s, a) for linear function approximation (dense ones, and
//!   sparse tile coding with one weight per tile and action), and discretised action sets.
//! * [`qlearn`]: Q-learning with linear function approximation, Q(s, a) = wᵀφ(s, a), ε-greedy
//!   with exponential decay, off-policy TD(0) (the thesis's Main Algorithm 3), optional action
//!   repeat; a sparse path for sparse maps; train, save, load, evaluate.
//!
//! * [`td3`]: DDPG and TD3 (actor–critic with target networks, replay, exploration noise,
//!   observation normalisation), checkpoints that resume bit for bit, saved policies.
//! * [`nn`]: the lean f32 MLP with hand-written backward passes and Adam that they train.
//! * [`replay`], [`noise`], [`normalize`]: the replay buffer, OU and Gaussian exploration
//!   noise, running observation statistics.
//!
//! # Example
//! ```
//! use gnc_rl::features::{ActionSet, FeatureMap, StateActionOneHot};
//! use gnc_rl::qlearn::{QLearner, QSettings};
//!
//! let actions = ActionSet::grid(&[vec![-1.0, 0.0, 1.0]]).unwrap();
//! let features = StateActionOneHot::new(2, actions.len());
//! let learner = QLearner::new(features, actions, QSettings::default()).unwrap();
//! assert_eq!(learner.weights().len(), 3 * 3); // (2 states + bias) × 3 actions
//! ```
#![deny(missing_docs)]

pub mod features;
pub mod nn;
pub mod noise;
pub mod normalize;
pub mod qlearn;
pub mod replay;
pub mod td3;

/// Errors of the learning code.
#[derive(Debug, thiserror::Error)]
pub enum RlError {
    /// An invalid setting or input.
    #[error(transparent)]
    Invalid(#[from] gnc::config::InvalidField),
    /// The environment failed.
    #[error("environment: {0}")]
    Env(Box<dyn std::error::Error + Send + Sync>),
    /// Reading or writing a policy file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A policy file is malformed or does not fit the learner.
    #[error("{path}: {msg}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        msg: String,
    },
}
