//! `gnc train ddpg|td3` is in [`crate::train_ac`].
//!
//! `gnc train qlearn [--episodes N] [--minutes M] [--seed S] [--out DIR] [--resume]
//! [--preset thesis|physical] [--fine] [--features thesis|quadratic|tiles] [--config FILE.toml]`: train a landing policy on starts
//! drawn over the thesis envelope (`gnc_rocket::cases::training_case`, never an evaluation
//! case), with a progress bar (mean return and landed fraction of the last 100 episodes), a
//! checkpoint every `--checkpoint-every` episodes written atomically (and a line of those figures
//! appended to `DIR/progress.csv`), and `--resume` that
//! continues bit for bit where the checkpoint left off. `gnc eval --controller qlearn --policy
//! DIR` evaluates the result.
//!
//! With `--episodes` a run is reproducible from its seed; `--minutes` stops on the clock (the
//! episode count then depends on the machine).

use crate::learned::rocket_features;
use gnc_rl::qlearn::{QLearner, QSettings};
use gnc_rocket::cases::{MAX_STEPS, training_case};
use gnc_rocket::env::{EnvConfig, ObservationMode, RocketEnv, TimeLimit};
use gnc_rocket::params::Preset;
use gnc_rocket::verdict::ThesisVerdict;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `gnc train`.
#[derive(Clone, Debug, PartialEq, clap::Args)]
pub struct TrainArgs {
    /// The learner: td3, ddpg (actor–critic networks) or qlearn (linear function
    /// approximation).
    pub algo: String,
    /// qlearn: episodes to train (in total, counting a resumed checkpoint's).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// ddpg/td3: environment steps to train (in total, counting a resumed checkpoint's).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Wall-time budget of this invocation, minutes.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Seed of the weights, the exploration and the training starts.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Folder of the policy (`DIR/<algo>.json`), the checkpoint and `progress.csv` (default
    /// `gnc-out/train-<algo>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue from the checkpoint in --out.
    #[arg(long)]
    pub resume: bool,
    /// Behaviour preset of the world: thesis or physical.
    #[arg(long, default_value = "thesis")]
    pub preset: String,
    /// The thesis's fine action set (120 actions) instead of the coarse one (30).
    #[arg(long)]
    pub fine: bool,
    /// Feature map: thesis (its 20 hand-made features), quadratic ([1, s] ⊗ [1, a, a²]), tiles
    /// (tile coding with its own action grid; --fine does not apply) or tiles:FILE.toml (a tile
    /// layout, see `learned::RocketTileSpec`).
    #[arg(long, default_value = "thesis")]
    pub features: String,
    /// Learning settings: a TOML file of `gnc_rl::qlearn::QSettings` or
    /// `gnc_rl::td3::AgentSettings` fields (the seed comes from --seed).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// qlearn: checkpoint every this many episodes.
    #[arg(long, default_value_t = 200)]
    pub checkpoint_every: u64,
    /// ddpg/td3: checkpoint at the first episode end after every this many steps.
    #[arg(long, default_value_t = 100_000)]
    pub checkpoint_steps: u64,
    /// ddpg/td3: check the policy on the held-out starts every this many steps (the best is
    /// kept).
    #[arg(long, default_value_t = 20_000)]
    pub eval_every: u64,
}

impl TrainArgs {
    /// The output folder.
    pub fn out_dir(&self) -> PathBuf {
        self.out.clone().unwrap_or_else(|| PathBuf::from(format!("gnc-out/train-{}", self.algo)))
    }
}

fn settings(a: &TrainArgs) -> Result<QSettings, String> {
    let mut s = match &a.config {
        None => QSettings::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            toml::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
    };
    s.seed = a.seed;
    s.validate().map_err(|e| format!("--config: {e}"))?;
    Ok(s)
}

/// Run `gnc train`: the exit code (0 trained; 1 training or writing failed; 2 bad arguments).
pub fn run(a: &TrainArgs) -> i32 {
    match train(a) {
        Ok(()) => 0,
        Err((code, msg)) => {
            eprintln!("error: {msg}");
            code
        }
    }
}

fn train(a: &TrainArgs) -> Result<(), (i32, String)> {
    let bad = |m: String| (2, m);
    if let Some(m) = a.minutes.filter(|m| !(m.is_finite() && *m > 0.0)) {
        return Err(bad(format!("--minutes: {m} is not a number > 0")));
    }
    match a.algo.as_str() {
        "qlearn" => train_qlearn(a),
        "td3" => crate::train_ac::train(a, gnc_rl::td3::Algo::Td3),
        "ddpg" => crate::train_ac::train(a, gnc_rl::td3::Algo::Ddpg),
        other => Err(bad(format!("train: unknown learner {other:?} (accepted: td3, ddpg, qlearn)"))),
    }
}

fn train_qlearn(a: &TrainArgs) -> Result<(), (i32, String)> {
    let bad = |m: String| (2, m);
    let out = a.out_dir();
    if a.episodes.is_none() && a.minutes.is_none() {
        return Err(bad("train: give --episodes N or --minutes M".into()));
    }
    let preset = Preset::parse(&a.preset).map_err(|e| bad(format!("--{e}")))?;
    let cfg = EnvConfig { preset, observation: ObservationMode::Thesis, ..EnvConfig::default() };
    let file = out.join("qlearn.json");
    let mut q = if a.resume {
        let f = rocket_features(&a.features, &cfg.vehicle).map_err(bad)?;
        QLearner::load(f, &file).map_err(|e| (1, e.to_string()))?
    } else {
        let f = rocket_features(&a.features, &cfg.vehicle).map_err(bad)?;
        let actions = f.actions(a.fine);
        QLearner::new(f, actions, settings(a).map_err(bad)?).map_err(|e| bad(e.to_string()))?
    };
    std::fs::create_dir_all(&out).map_err(|e| (1, format!("{}: {e}", out.display())))?;
    let mut env = TimeLimit::new(RocketEnv::new(cfg).map_err(|e| bad(e.to_string()))?, MAX_STEPS);
    let target = a.episodes.unwrap_or(u64::MAX);
    let bar = indicatif::ProgressBar::new(a.episodes.map_or(0, |n| n.saturating_sub(q.episodes())));
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} episodes  {msg}")
            .expect("valid template"),
    );
    let (t0, mut recent) = (Instant::now(), VecDeque::<(f64, bool)>::with_capacity(100));
    let out_of_time = || a.minutes.is_some_and(|m| t0.elapsed().as_secs_f64() >= 60.0 * m);
    while q.episodes() < target && !out_of_time() {
        let k = q.episodes();
        let case = training_case(a.seed, k);
        let (st, info) = q
            .train_episode(&mut env, Some(a.seed.wrapping_add(k)), Some(&case.reset_options()))
            .map_err(|e| (1, format!("episode {k}: {e}")))?;
        if recent.len() == 100 {
            recent.pop_front();
        }
        recent.push_back((st.episode_return, info.thesis_verdict == ThesisVerdict::Landed));
        let n = recent.len() as f64;
        bar.set_message(format!(
            "return {:.1}, landed {:.0} % (last {n}), ε {:.3}",
            recent.iter().map(|r| r.0).sum::<f64>() / n,
            100.0 * recent.iter().filter(|r| r.1).count() as f64 / n,
            q.epsilon()
        ));
        bar.inc(1);
        if q.episodes() % a.checkpoint_every.max(1) == 0 {
            q.save(&file).map_err(|e| (1, e.to_string()))?;
            // One progress line per checkpoint (the bar is hidden when stderr is not a terminal).
            let line = format!(
                "{},{:.3},{:.3},{:.5}\n",
                q.episodes(),
                recent.iter().map(|r| r.0).sum::<f64>() / n,
                recent.iter().filter(|r| r.1).count() as f64 / n,
                q.epsilon()
            );
            append(&out.join("progress.csv"), "episodes,mean_return_100,landed_100,epsilon\n", &line)
                .map_err(|e| (1, e))?;
        }
    }
    bar.finish();
    q.save(&file).map_err(|e| (1, e.to_string()))?;
    eprintln!(
        "{} episodes in {:.1} s; policy in {} (gnc eval --controller qlearn --policy {})",
        q.episodes(),
        t0.elapsed().as_secs_f64(),
        file.display(),
        out.display()
    );
    Ok(())
}

/// Append `line` to `path`, with the line `head` first if the file is new.
pub fn append(path: &std::path::Path, head: &str, line: &str) -> Result<(), String> {
    use std::io::Write;
    let new = !path.exists();
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let head = if new { head } else { "" };
    f.write_all(format!("{head}{line}").as_bytes()).map_err(|e| format!("{}: {e}", path.display()))
}
