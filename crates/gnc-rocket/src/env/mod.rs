//! The landing environment with Gymnasium semantics, its disturbances and a parallel batch.
//!
//! [`Env`] is the small generic interface (`reset(seed, options) -> (obs, info)`,
//! `step(action) -> Step { obs, reward, terminated, truncated, info }`); [`RocketEnv`] implements
//! it on a [`RocketWorld`](crate::world::RocketWorld); [`TimeLimit`] is the step-cap wrapper
//! (truncation is not env code); [`BatchEnv`] steps many environments in parallel on its own
//! rayon pool.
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

use serde::{Deserialize, Serialize};

/// One step's outcome (Gymnasium's 5-tuple as a struct).
#[derive(Clone, Debug, PartialEq)]
pub struct Step<O, I> {
    /// Observation after the step.
    pub obs: O,
    /// Reward of the step.
    pub reward: f64,
    /// The task reached a terminal state.
    pub terminated: bool,
    /// The episode was cut off (time limit) without a terminal state.
    pub truncated: bool,
    /// Typed diagnostics.
    pub info: I,
}

/// An environment with Gymnasium semantics.
pub trait Env {
    /// Observation type.
    type Obs: Clone;
    /// Action type.
    type Act: ?Sized;
    /// Typed diagnostics returned with each observation.
    type Info: Clone;
    /// Options of `reset`.
    type Options;
    /// Error of bad input (actions, options).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Start an episode. `seed` re-seeds every random stream; `None` continues the streams.
    ///
    /// # Errors
    /// Invalid options.
    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Self::Options>,
    ) -> Result<(Self::Obs, Self::Info), Self::Error>;

    /// Advance one control step.
    ///
    /// # Errors
    /// An invalid action (it never reaches the simulation).
    fn step(&mut self, action: &Self::Act) -> Result<Step<Self::Obs, Self::Info>, Self::Error>;
}

/// Check determinism: two fresh environments reset with `seed` and fed `actions` give identical
/// observations, rewards and flags (bit for bit). Returns the index of the first differing step.
///
/// # Errors
/// Any error of the environment.
pub fn check_determinism<E: Env>(
    mut make: impl FnMut() -> E,
    seed: u64,
    options: Option<&E::Options>,
    actions: &[&E::Act],
) -> Result<Option<usize>, E::Error>
where
    E::Obs: PartialEq,
{
    let (mut a, mut b) = (make(), make());
    let (oa, _) = a.reset(Some(seed), options)?;
    let (ob, _) = b.reset(Some(seed), options)?;
    if oa != ob {
        return Ok(Some(0));
    }
    for (k, act) in actions.iter().enumerate() {
        let sa = a.step(act)?;
        let sb = b.step(act)?;
        if sa.obs != sb.obs
            || sa.reward.to_bits() != sb.reward.to_bits()
            || sa.terminated != sb.terminated
            || sa.truncated != sb.truncated
        {
            return Ok(Some(k + 1));
        }
        if sa.terminated || sa.truncated {
            break;
        }
    }
    Ok(None)
}

/// Wrapper that truncates episodes after `max_steps` steps.
#[derive(Clone, Debug)]
pub struct TimeLimit<E> {
    /// The wrapped environment.
    pub inner: E,
    max_steps: u64,
    steps: u64,
}

impl<E> TimeLimit<E> {
    /// Wrap `inner` with a cap of `max_steps` steps per episode.
    pub fn new(inner: E, max_steps: u64) -> Self {
        Self { inner, max_steps, steps: 0 }
    }
}

impl<E: Env> Env for TimeLimit<E> {
    type Obs = E::Obs;
    type Act = E::Act;
    type Info = E::Info;
    type Options = E::Options;
    type Error = E::Error;
    fn reset(
        &mut self,
        seed: Option<u64>,
        options: Option<&Self::Options>,
    ) -> Result<(Self::Obs, Self::Info), Self::Error> {
        self.steps = 0;
        self.inner.reset(seed, options)
    }
    fn step(&mut self, action: &Self::Act) -> Result<Step<Self::Obs, Self::Info>, Self::Error> {
        let mut s = self.inner.step(action)?;
        self.steps += 1;
        if self.steps >= self.max_steps && !s.terminated {
            s.truncated = true;
        }
        Ok(s)
    }
}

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
