//! The actor–critic agent: acting (with exploration), storing transitions and one gradient
//! step of DDPG or TD3.

use super::settings::{AgentSettings, Algo};
use crate::RlError;
use crate::nn::adam::Adam;
use crate::nn::{Activation, Mlp, Tape, soft_update};
use crate::noise::Noise;
use crate::normalize::RunningNorm;
use crate::replay::{Batch, Replay};
use gnc::rng::{Rng, normal};
use rand::Rng as _;

/// A critic and its optimiser and target.
#[derive(Clone, Debug)]
pub(crate) struct Critic {
    pub(crate) p: Vec<f32>,
    pub(crate) target: Vec<f32>,
    pub(crate) opt: Adam,
}

/// Scratch of an update, kept so that no step allocates.
#[derive(Clone, Debug, Default)]
struct Work {
    batch: Batch,
    s: Vec<f32>,
    s2: Vec<f32>,
    sa: Vec<f32>,
    y: Vec<f32>,
    dq: Vec<f32>,
    dsa: Vec<f32>,
    da: Vec<f32>,
    grad: Vec<f32>,
    tape_a: Tape,
    tape_c: Tape,
    one: (Vec<f32>, Vec<f32>),
    obs_n: Vec<f32>,
}

/// What one gradient step measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// Mean squared TD error of the first critic.
    pub critic_loss: f64,
    /// Mean Q of the first critic over the batch.
    pub mean_q: f64,
    /// −mean Q(s, μ(s)) if the actor stepped.
    pub actor_loss: Option<f64>,
}

/// DDPG or TD3 over observations of `n_obs` and actions of `n_act` components; actions live in
/// the normalised box [−1, 1]ⁿ (the caller maps them onto the environment's box).
#[derive(Clone, Debug)]
pub struct Agent {
    pub(crate) settings: AgentSettings,
    pub(crate) n_obs: usize,
    pub(crate) n_act: usize,
    pub(crate) actor: Mlp,
    pub(crate) critic: Mlp,
    pub(crate) pa: Vec<f32>,
    pub(crate) pa_target: Vec<f32>,
    pub(crate) opt_a: Adam,
    pub(crate) critics: Vec<Critic>,
    pub(crate) replay: Replay,
    pub(crate) norm: RunningNorm,
    pub(crate) noise: Noise,
    pub(crate) rng: Rng,
    /// Environment steps observed.
    pub(crate) steps: u64,
    /// Gradient steps taken.
    pub(crate) updates: u64,
    work: Work,
}

impl Agent {
    /// A fresh agent (weights drawn from the settings' seed).
    ///
    /// # Errors
    /// Invalid settings or zero sizes.
    pub fn new(n_obs: usize, n_act: usize, settings: AgentSettings) -> Result<Self, RlError> {
        settings.validate()?;
        if n_obs == 0 || n_act == 0 {
            return Err(gnc::config::InvalidField::new(
                "sizes",
                format!("{n_obs} obs, {n_act} act"),
                "> 0 each",
            )
            .into());
        }
        let s = &settings;
        let actor = Mlp::new(&widths(n_obs, &s.hidden, n_act), &acts(&s.activations, Activation::Tanh));
        let critic =
            Mlp::new(&widths(n_obs + n_act, &s.hidden, 1), &acts(&s.activations, Activation::Identity));
        let mut init = gnc::rng::stream(s.seed, "rl.init");
        let pa = actor.init(&mut init, s.last_layer_init);
        let clip = s.max_grad_norm.unwrap_or(f32::INFINITY);
        let n_critics = if s.algo == Algo::Td3 { 2 } else { 1 };
        let critics = (0..n_critics)
            .map(|_| {
                let p = critic.init(&mut init, s.last_layer_init);
                Critic { target: p.clone(), opt: Adam::new(p.len(), s.critic_lr, clip), p }
            })
            .collect();
        Ok(Self {
            n_obs,
            n_act,
            opt_a: Adam::new(pa.len(), s.actor_lr, clip),
            pa_target: pa.clone(),
            pa,
            critics,
            replay: Replay::new(s.buffer, n_obs, n_act),
            norm: RunningNorm::new(n_obs, s.obs_min_std, s.obs_clip),
            noise: Noise::new(s.noise, n_act),
            rng: gnc::rng::stream(s.seed, "rl.train"),
            steps: 0,
            updates: 0,
            work: Work::default(),
            actor,
            critic,
            settings,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &AgentSettings {
        &self.settings
    }
    /// Environment steps observed.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Gradient steps taken.
    pub fn updates(&self) -> u64 {
        self.updates
    }
    /// The replay buffer.
    pub fn replay(&self) -> &Replay {
        &self.replay
    }
    /// The actor's shape and parameters and the observation normaliser: what acting needs.
    pub fn policy(&self) -> super::Policy {
        super::Policy { actor: self.actor.clone(), params: self.pa.clone(), norm: self.norm.frozen() }
    }

    /// The first critic's value Q(obs, act) (act in [−1, 1]ⁿ).
    pub fn q_value(&mut self, obs: &[f64], act: &[f32]) -> f64 {
        let mut x = vec![0.0f32; self.n_obs];
        self.norm.frozen().apply(obs, &mut x);
        x.extend_from_slice(act);
        let mut q = [0.0f32];
        self.critic.eval_one(&self.critics[0].p, &x, &mut self.work.one, &mut q);
        f64::from(q[0])
    }

    /// The target actor (the Polyak average of the actor's recent parameters) as a policy: a
    /// smoother candidate than the actor itself, whose checkpoints swing.
    pub fn target_policy(&self) -> super::Policy {
        super::Policy { actor: self.actor.clone(), params: self.pa_target.clone(), norm: self.norm.frozen() }
    }

    /// At an episode start (resets the OU process).
    pub fn start_episode(&mut self) {
        self.noise.reset();
    }

    /// The action to take at `obs`, in [−1, 1]ⁿ: uniform during the first `random_steps`
    /// steps, then μ(s) plus exploration noise, clipped; the policy's own action without
    /// `explore`.
    pub fn act(&mut self, obs: &[f64], explore: bool, out: &mut [f32]) {
        if explore && self.steps < self.settings.random_steps {
            out.iter_mut().for_each(|a| *a = self.rng.random_range(-1.0..=1.0));
            return;
        }
        let mut s = std::mem::take(&mut self.work.obs_n);
        s.resize(self.n_obs, 0.0);
        self.norm.apply(obs, &mut s);
        self.actor.eval_one(&self.pa, &s, &mut self.work.one, out);
        self.work.obs_n = s;
        if explore {
            let n = self.noise.sample(&mut self.rng);
            out.iter_mut().zip(n).for_each(|(a, n)| *a = (*a + *n as f32).clamp(-1.0, 1.0));
        }
    }

    /// Store the transition (obs, act, reward, next obs, terminated) and count the step; the
    /// normaliser sees `obs`. `terminated` (not a time limit) stops the bootstrap.
    pub fn observe(&mut self, obs: &[f64], act: &[f32], reward: f64, next_obs: &[f64], terminated: bool) {
        if self.settings.normalize_obs {
            self.norm.update(obs);
        }
        self.replay.push(obs, act, reward, next_obs, terminated);
        self.steps += 1;
    }

    /// Gradient steps due after the latest observed step (none before `learning_starts`).
    pub fn updates_due(&self) -> u32 {
        if self.steps >= self.settings.learning_starts && self.replay.len() >= self.settings.batch {
            self.settings.updates_per_step
        } else {
            0
        }
    }

    /// One gradient step: the critic(s) on a drawn batch, then (every `policy_delay` steps)
    /// the actor and the targets.
    pub fn update(&mut self) -> UpdateStats {
        let (no, na, b) = (self.n_obs, self.n_act, self.settings.batch);
        let (gamma, tau) = (self.settings.gamma as f32, self.settings.tau);
        let td3 = self.settings.algo == Algo::Td3;
        let frozen = self.norm.frozen();
        let w = &mut self.work;
        self.replay.sample(b, &mut self.rng, &mut w.batch);
        w.s.resize(b * no, 0.0);
        w.s2.resize(b * no, 0.0);
        for k in 0..b {
            frozen.apply(&w.batch.obs[k * no..(k + 1) * no], &mut w.s[k * no..(k + 1) * no]);
            frozen.apply(&w.batch.next_obs[k * no..(k + 1) * no], &mut w.s2[k * no..(k + 1) * no]);
        }

        // Target: y = r + γ(1 − d)·min_i Q'_i(s′, μ'(s′) + clipped noise).
        self.actor.forward(&self.pa_target, &w.s2, b, &mut w.tape_a);
        let mut a2 = w.tape_a.output().to_vec();
        if td3 {
            let (sd, c) = (self.settings.policy_noise, self.settings.noise_clip);
            for a in &mut a2 {
                let e = (sd * normal(&mut self.rng)).clamp(-c, c) as f32;
                *a = (*a + e).clamp(-1.0, 1.0);
            }
        }
        concat(&w.s2, &a2, no, na, &mut w.sa);
        w.y.clear();
        w.y.resize(b, f32::INFINITY);
        for c in &self.critics {
            self.critic.forward(&c.target, &w.sa, b, &mut w.tape_c);
            w.y.iter_mut().zip(w.tape_c.output()).for_each(|(y, q)| *y = y.min(*q));
        }
        for k in 0..b {
            w.y[k] = w.batch.rew[k] + gamma * (1.0 - w.batch.done[k]) * w.y[k];
        }

        // Critics: minimise mean (Q(s, a) − y)².
        concat(&w.s, &w.batch.act, no, na, &mut w.sa);
        let mut stats = UpdateStats::default();
        for (i, c) in self.critics.iter_mut().enumerate() {
            self.critic.forward(&c.p, &w.sa, b, &mut w.tape_c);
            let q = w.tape_c.output();
            w.dq.clear();
            w.dq.extend(q.iter().zip(&w.y).map(|(q, y)| 2.0 * (q - y) / b as f32));
            if i == 0 {
                stats.critic_loss =
                    q.iter().zip(&w.y).map(|(q, y)| f64::from(q - y).powi(2)).sum::<f64>() / b as f64;
                stats.mean_q = q.iter().map(|&q| f64::from(q)).sum::<f64>() / b as f64;
            }
            w.grad.clear();
            w.grad.resize(c.p.len(), 0.0);
            self.critic.backward(&c.p, &mut w.tape_c, &w.dq, Some(&mut w.grad), None);
            c.opt.step(&mut c.p, &w.grad);
        }
        self.updates += 1;

        if self.updates.is_multiple_of(u64::from(self.settings.policy_delay)) {
            // Actor: ascend Q₁(s, μ(s)); the critic passes ∂Q/∂a back, its weights stay.
            stats.actor_loss = Some(self.actor_gradient());
            let w = &mut self.work;
            self.opt_a.step(&mut self.pa, &w.grad);
            soft_update(&mut self.pa_target, &self.pa, tau);
            for c in &mut self.critics {
                soft_update(&mut c.target, &c.p, tau);
            }
        }
        stats
    }
}

impl Agent {
    /// ∂/∂θ of the actor loss −mean Q₁(s, μ_θ(s)) over the normalised states in the work
    /// buffer, into `work.grad`; returns the loss.
    fn actor_gradient(&mut self) -> f64 {
        let (no, na, b) = (self.n_obs, self.n_act, self.work.s.len() / self.n_obs);
        let w = &mut self.work;
        self.actor.forward(&self.pa, &w.s, b, &mut w.tape_a);
        let a = w.tape_a.output().to_vec();
        concat(&w.s, &a, no, na, &mut w.sa);
        let c0 = &self.critics[0];
        self.critic.forward(&c0.p, &w.sa, b, &mut w.tape_c);
        let loss = -w.tape_c.output().iter().map(|&q| f64::from(q)).sum::<f64>() / b as f64;
        w.dq.clear();
        w.dq.resize(b, -1.0 / b as f32);
        w.dsa.resize(b * (no + na), 0.0);
        self.critic.backward(&c0.p, &mut w.tape_c, &w.dq, None, Some(&mut w.dsa));
        w.da.clear();
        for k in 0..b {
            w.da.extend_from_slice(&w.dsa[k * (no + na) + no..(k + 1) * (no + na)]);
        }
        w.grad.clear();
        w.grad.resize(self.pa.len(), 0.0);
        self.actor.backward(&self.pa, &mut w.tape_a, &w.da, Some(&mut w.grad), None);
        loss
    }
}

fn widths(input: usize, hidden: &[usize], output: usize) -> Vec<usize> {
    std::iter::once(input).chain(hidden.iter().copied()).chain([output]).collect()
}

fn acts(hidden: &[Activation], out: Activation) -> Vec<Activation> {
    hidden.iter().copied().chain([out]).collect()
}

/// Rows [s | a] of the critic's input.
fn concat(s: &[f32], a: &[f32], no: usize, na: usize, out: &mut Vec<f32>) {
    out.clear();
    for (sr, ar) in s.chunks_exact(no).zip(a.chunks_exact(na)) {
        out.extend_from_slice(sr);
        out.extend_from_slice(ar);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actor_gradient_matches_central_differences_of_the_actor_loss() {
        let s = AgentSettings { hidden: vec![8, 6], last_layer_init: 0.3, ..AgentSettings::default() };
        let mut ag = Agent::new(3, 2, s).unwrap();
        let mut rng = gnc::rng::stream(5, "agent.test");
        let b = 16;
        ag.work.s = (0..b * 3).map(|_| rng.random_range(-1.0f32..1.0)).collect();
        let loss = |ag: &mut Agent| {
            let g = ag.work.grad.clone();
            let l = ag.actor_gradient();
            ag.work.grad = g;
            l
        };
        ag.actor_gradient();
        let grad = ag.work.grad.clone();
        let h = 1e-2f32;
        let scale = grad.iter().fold(0.0f32, |m, g| m.max(g.abs()));
        for i in 0..ag.pa.len() {
            let p0 = ag.pa[i];
            ag.pa[i] = p0 + h;
            let lp = loss(&mut ag);
            ag.pa[i] = p0 - h;
            let lm = loss(&mut ag);
            ag.pa[i] = p0;
            let fd = (lp - lm) / (2.0 * f64::from(h));
            // f32 forward passes: the difference quotient carries ~1e-7/1e-2 of round-off and
            // O(h²) curvature terms.
            assert!(
                (fd - f64::from(grad[i])).abs() < 2e-3 + 2e-2 * f64::from(scale),
                "param {i}: {} vs {fd}",
                grad[i]
            );
        }
    }
}
