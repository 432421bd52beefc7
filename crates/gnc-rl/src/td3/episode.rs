//! One episode on an environment: training (explore, store, learn) or evaluation (the policy
//! alone).

use super::{Agent, BoxPolicy, UpdateStats, to_box};
use crate::RlError;
use gnc::env::{FromSlice, SliceEnv};

/// What one episode did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeFigures {
    /// Sum of rewards.
    pub episode_return: f64,
    /// Environment steps.
    pub steps: u64,
    /// Ended in a terminal state (not cut off).
    pub terminated: bool,
    /// The last gradient step's figures, if any was taken.
    pub last_update: Option<UpdateStats>,
}

/// Train for one episode on `env` (reset with `seed` and `options`): the agent acts with
/// exploration, every transition is stored, and the due gradient steps follow each step.
/// `low`/`high` is the environment's action box.
///
/// # Errors
/// The environment's errors, or a gradient step whose loss is not finite (the run diverged).
pub fn train_episode<E: SliceEnv>(
    agent: &mut Agent,
    env: &mut E,
    (low, high): (&[f64], &[f64]),
    seed: Option<u64>,
    options: Option<&E::Options>,
) -> Result<(EpisodeFigures, E::Info), RlError> {
    let env_err = |e: E::Error| RlError::Env(Box::new(e));
    let (o, _) = env.reset(seed, options).map_err(env_err)?;
    let mut obs = o.as_ref().to_vec();
    agent.start_episode();
    let mut a = vec![0.0f32; agent.n_act];
    let mut u = vec![0.0f64; agent.n_act];
    let mut fig = EpisodeFigures::default();
    let repeat = agent.settings().action_repeat;
    loop {
        agent.act(&obs, true, &mut a);
        to_box(&a, low, high, &mut u);
        let act = E::Act::from_slice(&u);
        let mut reward = 0.0;
        let mut st = env.step(&act).map_err(env_err)?;
        reward += st.reward;
        fig.steps += 1;
        for _ in 1..repeat {
            if st.terminated || st.truncated {
                break;
            }
            st = env.step(&act).map_err(env_err)?;
            reward += st.reward;
            fig.steps += 1;
        }
        let next = st.obs.as_ref();
        agent.observe(&obs, &a, reward, next, st.terminated);
        fig.episode_return += reward;
        for _ in 0..agent.updates_due() {
            let s = agent.update();
            if !(s.critic_loss.is_finite() && s.actor_loss.is_none_or(f64::is_finite)) {
                return Err(gnc::config::InvalidField::new(
                    "training",
                    format!(
                        "non-finite loss at update {} (critic {}, actor {:?})",
                        agent.updates, s.critic_loss, s.actor_loss
                    ),
                    "finite losses (lower the step sizes or set max_grad_norm)",
                )
                .into());
            }
            fig.last_update = Some(s);
        }
        obs.clear();
        obs.extend_from_slice(next);
        if st.terminated || st.truncated {
            fig.terminated = st.terminated;
            return Ok((fig, st.info));
        }
    }
}

/// Run `policy` alone for one episode.
///
/// # Errors
/// The environment's errors.
pub fn eval_episode<E: SliceEnv>(
    policy: &mut BoxPolicy,
    env: &mut E,
    seed: Option<u64>,
    options: Option<&E::Options>,
) -> Result<(EpisodeFigures, E::Info), RlError> {
    let env_err = |e: E::Error| RlError::Env(Box::new(e));
    let (o, _) = env.reset(seed, options).map_err(env_err)?;
    let mut obs = o.as_ref().to_vec();
    let mut u = vec![0.0f64; policy.low.len()];
    let mut fig = EpisodeFigures::default();
    loop {
        // A new action every `action_repeat` steps, held in between.
        if fig.steps % u64::from(policy.action_repeat) == 0 {
            policy.act(&obs, &mut u);
        }
        let st = env.step(&E::Act::from_slice(&u)).map_err(env_err)?;
        fig.episode_return += st.reward;
        fig.steps += 1;
        obs.clear();
        obs.extend_from_slice(st.obs.as_ref());
        if st.terminated || st.truncated {
            fig.terminated = st.terminated;
            return Ok((fig, st.info));
        }
    }
}
