//! The landing environment with Gymnasium semantics, its disturbances and a parallel batch.
//!
//! [`Env`] is the core's generic interface ([`gnc::env`]: `reset(seed, options) -> (obs, info)`,
//! `step(action) -> Step { obs, reward, terminated, truncated, info }`, action and observation
//! spaces); [`RocketEnv`] implements it on a [`RocketWorld`](crate::world::RocketWorld);
//! [`TimeLimit`] is the step-cap wrapper (truncation is not env code); [`BatchEnv`] steps many
//! environments in parallel on its own rayon pool.
//!
//! # Actions
//! `[main, side, nozzle]` as the original's: main ∈ [0, 1], side ∈ [−1, 1], nozzle in radians,
//! counter-clockwise (clipped to ±15°). Every component must be finite, else the step is an error
//! and nothing reaches the physics. What the engines make of a command depends on the
//! [`Preset`](crate::params::Preset) ([`crate::world::actuators`]). A clipped step is flagged in
//! [`Info::clipped`].
//!
//! # Episode end (thesis rules, both presets)
//! With s the thesis observation ([`crate::verdict::thesis_observation`]): terminated when the
//! body touches anything (physical: the body or nozzle, or any part the sea floor), |s0| ≥ 1,
//! s1 < 0, s1 > 1.3, |θ| > 35°, or every vehicle body has been still for 0.5 s (Box2D's sleep).

mod batch;
mod config;
mod rocket;

pub use batch::BatchEnv;
pub use config::{
    BargeKeyframe, BargeMotion, Disturbances, EnvConfig, ForcePulse, Gusts, InitialState, RecordedStart,
    ResetOptions,
};
pub use rocket::{EndReason, Info, RocketEnv, Touchdown};

/// The core's environment interface, re-exported (it lives in [`gnc::env`]).
pub use gnc::env::{BoxSpace, Env, FromSlice, SliceEnv, Step, TimeLimit, check_determinism};

use serde::{Deserialize, Serialize};

/// Errors of the rocket environment.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EnvError {
    /// The action does not have 3 components.
    #[error("action has {0} components, expected 3 ([main, side, gimbal])")]
    WrongLength(usize),
    /// An action component is NaN or infinite.
    #[error("action component {index} is not finite ({value})")]
    NonFinite {
        /// Which component.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Invalid configuration or options.
    #[error(transparent)]
    Invalid(#[from] gnc::config::InvalidField),
    /// `step` after the episode ended, before `reset`.
    #[error("step called on a finished episode; call reset first")]
    EpisodeOver,
}

/// Which observation the environment returns.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationMode {
    /// [x, z, ẋ, ż, θ, θ̇] relative to the target (m, m/s, rad, rad/s), left and right contact
    /// (0/1), fuel (kg), mass (kg): 10 values.
    #[default]
    Full,
    /// The thesis's normalised 8-vector (see [`crate::verdict`]).
    Thesis,
}

/// An observation: up to 10 values, stored inline (no allocation per step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obs {
    data: [f64; 10],
    len: usize,
}

impl Obs {
    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.data[..self.len]
    }
    /// Number of values (10 full, 8 thesis).
    pub fn len(&self) -> usize {
        self.len
    }
    /// Always false (an observation has at least 8 values).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}
