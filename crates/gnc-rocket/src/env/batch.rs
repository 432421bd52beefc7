//! Many environments stepped in parallel.

use super::{Env, EnvConfig, EnvError, Info, Obs, ResetOptions, RocketEnv, Step, TimeLimit};
use rayon::prelude::*;

/// Many environments stepped in parallel on a dedicated rayon pool. An environment whose
/// episode ends is reset at once (auto-reset) with the next seed of its sequence
/// (`base_seed + index + k·n` for its k-th episode) and the same reset options; the returned
/// [`Step`] holds the terminal observation, [`BatchEnv::observations`] the fresh one.
pub struct BatchEnv {
    envs: Vec<TimeLimit<RocketEnv>>,
    episodes: Vec<u64>,
    obs: Vec<Obs>,
    steps: Vec<Option<Result<Step<Obs, Info>, EnvError>>>,
    options: Vec<ResetOptions>,
    base_seed: u64,
    pool: rayon::ThreadPool,
}

impl BatchEnv {
    /// `options.len()` environments of `cfg`, capped at `max_steps` steps per episode, reset
    /// with seeds `base_seed + i`, stepped on `threads` threads.
    ///
    /// # Errors
    /// Invalid configuration or options, or a thread pool that cannot be built.
    pub fn new(
        cfg: &EnvConfig,
        options: Vec<ResetOptions>,
        max_steps: u64,
        base_seed: u64,
        threads: usize,
    ) -> Result<Self, EnvError> {
        let proto = RocketEnv::new(cfg.clone())?;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build().map_err(|e| {
            EnvError::Invalid(gnc::config::InvalidField::new(
                "threads",
                threads,
                format!("a usable count ({e})"),
            ))
        })?;
        let mut envs = Vec::with_capacity(options.len());
        let mut obs = Vec::with_capacity(options.len());
        for (i, o) in options.iter().enumerate() {
            let mut e = TimeLimit::new(proto.clone(), max_steps);
            obs.push(e.reset(Some(base_seed.wrapping_add(i as u64)), Some(o))?.0);
            envs.push(e);
        }
        let n = envs.len();
        Ok(Self {
            envs,
            episodes: vec![0; n],
            obs,
            steps: (0..n).map(|_| None).collect(),
            options,
            base_seed,
            pool,
        })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }
    /// True when the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }
    /// Current observations (after any auto-reset).
    pub fn observations(&self) -> &[Obs] {
        &self.obs
    }

    /// Step every environment with its action (`actions.len()` must equal [`Self::len`]).
    ///
    /// # Errors
    /// A wrong number of actions, or the first invalid action (by index order); on error no
    /// environment has been stepped.
    pub fn step(&mut self, actions: &[[f64; 3]]) -> Result<Vec<Step<Obs, Info>>, EnvError> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::WrongLength(actions.len()));
        }
        for a in actions {
            if let Some(i) = a.iter().position(|v| !v.is_finite()) {
                return Err(EnvError::NonFinite { index: i, value: a[i] });
            }
        }
        let n = self.envs.len() as u64;
        let base = self.base_seed;
        let Self { envs, episodes, obs, steps, options, pool, .. } = self;
        pool.install(|| {
            envs.par_iter_mut()
                .zip(episodes.par_iter_mut())
                .zip(obs.par_iter_mut())
                .zip(steps.par_iter_mut())
                .zip(options.par_iter())
                .zip(actions.par_iter())
                .enumerate()
                .for_each(|(i, (((((e, ep), o), st), opt), a))| {
                    let r = e.step(a).and_then(|s| {
                        *o = s.obs;
                        if s.terminated || s.truncated {
                            *ep += 1;
                            let seed = base.wrapping_add(i as u64).wrapping_add(*ep * n);
                            *o = e.reset(Some(seed), Some(opt))?.0;
                        }
                        Ok(s)
                    });
                    *st = Some(r);
                });
        });
        steps.iter_mut().map(|s| s.take().unwrap_or(Err(EnvError::EpisodeOver))).collect()
    }
}
