//! Environments with Gymnasium semantics, for any vehicle: the [`Env`] trait, its [`Step`], the
//! [`BoxSpace`] descriptors of actions and observations, the [`TimeLimit`] wrapper and a
//! determinism check.
//!
//! `reset(seed, options) -> (obs, info)` starts an episode; `step(action) -> Step { obs, reward,
//! terminated, truncated, info }` advances one control step. `terminated` is the task's own end
//! (a crash, a landing); `truncated` is a cut-off from outside (a time limit), which learning
//! code must not treat as terminal. Learning code (the `gnc-rl` crate) is generic over this trait and
//! knows no vehicle: it needs observations it can read as `&[f64]` ([`AsRef`]) and actions it can
//! build from `&[f64]` ([`FromSlice`]).
//!
//! # Example
//! ```
//! use gnc::env::{BoxSpace, Env, FromSlice, Step, TimeLimit};
//!
//! /// A point mass on a line pushed towards the origin (x, v; a ∈ [−1, 1] m/s²).
//! struct Line { x: [f64; 2] }
//! impl Env for Line {
//!     type Obs = [f64; 2];
//!     type Act = [f64; 1];
//!     type Info = ();
//!     type Options = ();
//!     type Error = std::convert::Infallible;
//!     fn reset(&mut self, _: Option<u64>, _: Option<&()>) -> Result<([f64; 2], ()), Self::Error> {
//!         self.x = [1.0, 0.0];
//!         Ok((self.x, ()))
//!     }
//!     fn step(&mut self, a: &[f64; 1]) -> Result<Step<[f64; 2], ()>, Self::Error> {
//!         let dt = 0.1;
//!         self.x = [self.x[0] + dt * self.x[1], self.x[1] + dt * a[0].clamp(-1.0, 1.0)];
//!         let done = self.x[0].abs() < 1e-2 && self.x[1].abs() < 1e-2;
//!         Ok(Step { obs: self.x, reward: -self.x[0].abs(), terminated: done, truncated: false, info: () })
//!     }
//!     fn action_space(&self) -> BoxSpace {
//!         BoxSpace::new(vec![-1.0], vec![1.0]).unwrap()
//!     }
//!     fn observation_space(&self) -> BoxSpace {
//!         BoxSpace::unbounded(2)
//!     }
//! }
//!
//! let mut env = TimeLimit::new(Line { x: [0.0; 2] }, 50);
//! env.reset(Some(1), None).unwrap();
//! let mut steps = 0;
//! loop {
//!     let s = env.step(&<[f64; 1]>::from_slice(&[-1.0])).unwrap();
//!     steps += 1;
//!     if s.terminated || s.truncated {
//!         assert!(s.truncated && steps == 50);
//!         break;
//!     }
//! }
//! assert_eq!(env.action_space().dim(), 1);
//! ```

use crate::config::InvalidField;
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

/// A box in ℝⁿ: per-component bounds (Gymnasium's `spaces.Box` with shape (n,)). Infinite bounds
/// mark unbounded components.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxSpace {
    /// Lower bounds, one per component (may be −∞).
    pub low: Vec<f64>,
    /// Upper bounds, one per component (may be +∞).
    pub high: Vec<f64>,
}

impl BoxSpace {
    /// The box [low, high].
    ///
    /// # Errors
    /// Lengths that differ, a NaN bound or a lower bound above its upper bound.
    pub fn new(low: Vec<f64>, high: Vec<f64>) -> Result<Self, InvalidField> {
        if low.len() != high.len() {
            return Err(InvalidField::new(
                "high",
                format!("{} bounds", high.len()),
                format!("as many bounds as low ({})", low.len()),
            ));
        }
        for (i, (l, h)) in low.iter().zip(&high).enumerate() {
            if l.is_nan() || h.is_nan() || l > h {
                return Err(InvalidField::new(
                    format!("low[{i}]/high[{i}]"),
                    format!("{l}/{h}"),
                    "numbers with low ≤ high",
                ));
            }
        }
        Ok(Self { low, high })
    }

    /// ℝⁿ.
    pub fn unbounded(n: usize) -> Self {
        Self { low: vec![f64::NEG_INFINITY; n], high: vec![f64::INFINITY; n] }
    }

    /// Number of components.
    pub fn dim(&self) -> usize {
        self.low.len()
    }

    /// `x` has the right length and lies in the box.
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter().zip(self.low.iter().zip(&self.high)).all(|(v, (l, h))| *v >= *l && *v <= *h)
    }

    /// Every bound is finite (a policy's output can be scaled onto the box).
    pub fn is_bounded(&self) -> bool {
        self.low.iter().chain(&self.high).all(|v| v.is_finite())
    }

    /// `x` clamped into the box, component by component.
    pub fn clamp(&self, x: &mut [f64]) {
        for (v, (l, h)) in x.iter_mut().zip(self.low.iter().zip(&self.high)) {
            *v = v.clamp(*l, *h);
        }
    }
}

/// An action type built from a slice (what a generic agent produces).
pub trait FromSlice {
    /// The action with the components of `a`. Missing components are zero, extra ones dropped.
    fn from_slice(a: &[f64]) -> Self;
}

impl<const N: usize> FromSlice for [f64; N] {
    fn from_slice(a: &[f64]) -> Self {
        std::array::from_fn(|i| a.get(i).copied().unwrap_or(0.0))
    }
}

impl FromSlice for Vec<f64> {
    fn from_slice(a: &[f64]) -> Self {
        a.to_vec()
    }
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

    /// The actions `step` accepts without clipping.
    fn action_space(&self) -> BoxSpace;

    /// The range of the observations.
    fn observation_space(&self) -> BoxSpace;
}

/// An environment a generic agent can drive: observations read as `&[f64]`, actions built
/// from `&[f64]` (every `Env` with such types is one).
pub trait SliceEnv: Env<Obs: AsRef<[f64]>, Act: FromSlice + Sized> {}

impl<E: Env<Obs: AsRef<[f64]>, Act: FromSlice + Sized>> SliceEnv for E {}

/// Check determinism: two fresh environments reset with `seed` and fed `actions` give identical
/// observations, rewards and flags (bit for bit). Returns the index of the first differing step
/// (0 for the reset), `None` if all agree.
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

    /// The cap, steps.
    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }

    /// Steps taken in the current episode.
    pub fn steps(&self) -> u64 {
        self.steps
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
    fn action_space(&self) -> BoxSpace {
        self.inner.action_space()
    }
    fn observation_space(&self) -> BoxSpace {
        self.inner.observation_space()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_space_checks_and_clamps() {
        assert!(BoxSpace::new(vec![0.0], vec![1.0, 2.0]).is_err());
        assert!(BoxSpace::new(vec![1.0], vec![0.0]).is_err());
        assert!(BoxSpace::new(vec![f64::NAN], vec![0.0]).is_err());
        let b = BoxSpace::new(vec![0.0, -1.0], vec![1.0, 1.0]).unwrap();
        assert!(b.contains(&[0.5, -1.0]) && !b.contains(&[1.5, 0.0]) && !b.contains(&[0.5]));
        assert!(b.is_bounded() && !BoxSpace::unbounded(3).is_bounded());
        let mut x = [2.0, -3.0];
        b.clamp(&mut x);
        assert_eq!(x, [1.0, -1.0]);
        assert_eq!(<[f64; 3]>::from_slice(&[1.0, 2.0]), [1.0, 2.0, 0.0]);
    }
}
