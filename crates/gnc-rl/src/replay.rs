//! A preallocated ring buffer of transitions (s, a, r, s′, done), sampled uniformly.
//!
//! Observations are stored raw (the normalisation is applied when a batch is drawn, with the
//! statistics of that moment); actions in the policy's normalised box [−1, 1]ⁿ.

use gnc::rng::Rng;
use rand::Rng as _;

/// The buffer.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    cap: usize,
    n_obs: usize,
    n_act: usize,
    len: usize,
    next: usize,
    pub(crate) obs: Vec<f32>,
    pub(crate) act: Vec<f32>,
    pub(crate) rew: Vec<f32>,
    pub(crate) next_obs: Vec<f32>,
    /// 1 where s′ is terminal (no bootstrap), else 0.
    pub(crate) done: Vec<f32>,
}

/// A drawn batch (row-major, one row per transition).
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// Observations, raw.
    pub obs: Vec<f64>,
    /// Actions, normalised.
    pub act: Vec<f32>,
    /// Rewards.
    pub rew: Vec<f32>,
    /// Next observations, raw.
    pub next_obs: Vec<f64>,
    /// 1 where the next state is terminal.
    pub done: Vec<f32>,
}

impl Replay {
    /// Room for `cap` transitions of `n_obs` observation and `n_act` action components, all
    /// allocated now.
    pub fn new(cap: usize, n_obs: usize, n_act: usize) -> Self {
        assert!(cap > 0, "Replay: capacity must be > 0");
        Self {
            cap,
            n_obs,
            n_act,
            len: 0,
            next: 0,
            obs: vec![0.0; cap * n_obs],
            act: vec![0.0; cap * n_act],
            rew: vec![0.0; cap],
            next_obs: vec![0.0; cap * n_obs],
            done: vec![0.0; cap],
        }
    }
    /// Transitions held.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Nothing held yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.cap
    }
    pub(crate) fn cursor(&self) -> (usize, usize) {
        (self.len, self.next)
    }
    pub(crate) fn set_cursor(&mut self, len: usize, next: usize) {
        self.len = len.min(self.cap);
        self.next = next % self.cap;
    }
    /// Store a transition (the oldest is overwritten when full).
    pub fn push(&mut self, obs: &[f64], act: &[f32], rew: f64, next_obs: &[f64], done: bool) {
        let (i, no, na) = (self.next, self.n_obs, self.n_act);
        self.obs[i * no..(i + 1) * no].iter_mut().zip(obs).for_each(|(d, &s)| *d = s as f32);
        self.next_obs[i * no..(i + 1) * no].iter_mut().zip(next_obs).for_each(|(d, &s)| *d = s as f32);
        self.act[i * na..(i + 1) * na].copy_from_slice(act);
        self.rew[i] = rew as f32;
        self.done[i] = if done { 1.0 } else { 0.0 };
        self.next = (i + 1) % self.cap;
        self.len = (self.len + 1).min(self.cap);
    }
    /// Draw `n` transitions uniformly with replacement into `b`.
    ///
    /// # Panics
    /// An empty buffer.
    pub fn sample(&self, n: usize, rng: &mut Rng, b: &mut Batch) {
        assert!(self.len > 0, "Replay::sample: empty buffer");
        let (no, na) = (self.n_obs, self.n_act);
        b.obs.resize(n * no, 0.0);
        b.next_obs.resize(n * no, 0.0);
        b.act.resize(n * na, 0.0);
        b.rew.resize(n, 0.0);
        b.done.resize(n, 0.0);
        for k in 0..n {
            let i = rng.random_range(0..self.len);
            for c in 0..no {
                b.obs[k * no + c] = f64::from(self.obs[i * no + c]);
                b.next_obs[k * no + c] = f64::from(self.next_obs[i * no + c]);
            }
            b.act[k * na..(k + 1) * na].copy_from_slice(&self.act[i * na..(i + 1) * na]);
            b.rew[k] = self.rew[i];
            b.done[k] = self.done[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_overwrites_the_oldest_and_samples_only_what_is_held() {
        let mut r = Replay::new(3, 1, 1);
        for k in 0..5 {
            r.push(&[k as f64], &[0.0], k as f64, &[0.0], k == 4);
        }
        assert_eq!(r.len(), 3);
        let mut rng = gnc::rng::stream(0, "replay.test");
        let mut b = Batch::default();
        r.sample(300, &mut rng, &mut b);
        let mut seen = [0usize; 5];
        b.obs.iter().for_each(|&o| seen[o as usize] += 1);
        assert_eq!(&seen[..2], &[0, 0]);
        assert!(seen[2..].iter().all(|&c| c > 60), "{seen:?}");
        for (o, d) in b.obs.iter().zip(&b.done) {
            assert_eq!(*d == 1.0, *o == 4.0);
        }
    }
}
