//! Evaluation of a landing controller on a set of cases (`gnc eval`): the thesis's loop (reset
//! with the case, then one controller action per step until the episode ends or the step cap),
//! run over the cases in parallel (rayon), with both verdicts, the touchdown speeds, fuel, final
//! cost, steps, fallbacks and the controller's compute time per step.
//!
//! Every number but the compute times depends only on the options (the controllers and the
//! world are deterministic); the times are kept in their own fields.
//!
//! ```no_run
//! use gnc_rocket::controllers::ControllerKind;
//! use gnc_rocket::eval::{CaseSet, EvalOptions, evaluate};
//! let opts = EvalOptions { controller: ControllerKind::Mpc, cases: CaseSet::Thesis, ..EvalOptions::default() };
//! let (report, _replays) = evaluate(&opts).unwrap();
//! println!("{} / {} landed (strict)", report.summary.strict_landed, report.cases.len());
//! ```

use crate::cases::{BenchmarkCase, MAX_STEPS, benchmark_cases, envelope_cases};
use crate::controllers::{ControlInput, ControllerError, ControllerKind, Designs, LandingController};
use crate::env::{Env, EnvConfig, EnvError, RocketEnv, TimeLimit};
use crate::params::Preset;
use crate::replay::Episode;
use crate::verdict::{StrictFailure, StrictVerdict, ThesisVerdict};
use gnc::sim::shard::Shard;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which cases to run.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CaseSet {
    /// The thesis's 24 cases.
    Thesis,
    /// `n` cases over the thesis envelope ([`envelope_cases`]) from `seed`.
    Dispersed {
        /// Number of cases.
        n: usize,
        /// Seed of the draw.
        seed: u64,
    },
}

impl CaseSet {
    /// From `thesis` or `dispersed:N[:SEED]` (seed 1 by default).
    ///
    /// # Errors
    /// Anything else, or N outside 1..=100000.
    pub fn parse(s: &str) -> Result<Self, gnc::config::InvalidField> {
        let bad = || {
            gnc::config::InvalidField::new("cases", s, "thesis or dispersed:N[:SEED] with N in 1..=100000")
        };
        if s == "thesis" {
            return Ok(Self::Thesis);
        }
        let rest = s.strip_prefix("dispersed:").ok_or_else(bad)?;
        let mut it = rest.split(':');
        let n: usize =
            it.next().and_then(|v| v.parse().ok()).filter(|n| (1..=100_000).contains(n)).ok_or_else(bad)?;
        let seed = match it.next() {
            Some(v) => v.parse().map_err(|_| bad())?,
            None => 1,
        };
        if it.next().is_some() {
            return Err(bad());
        }
        Ok(Self::Dispersed { n, seed })
    }

    /// The cases.
    pub fn cases(&self) -> Vec<BenchmarkCase> {
        match *self {
            Self::Thesis => benchmark_cases(),
            Self::Dispersed { n, seed } => envelope_cases(seed, n),
        }
    }

    /// `thesis` or `dispersed:N:SEED`.
    pub fn name(&self) -> String {
        match self {
            Self::Thesis => "thesis".into(),
            Self::Dispersed { n, seed } => format!("dispersed:{n}:{seed}"),
        }
    }
}

/// The barge deck's extent.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Deck {
    /// 0.35–0.65 W, as the original's code is committed (default).
    #[default]
    Committed,
    /// 0.27–0.73 W, the commented-out constants the thesis's stored results match.
    Wide,
}

impl Deck {
    /// From `committed` or `wide`.
    ///
    /// # Errors
    /// Any other name.
    pub fn parse(s: &str) -> Result<Self, gnc::config::InvalidField> {
        match s {
            "committed" => Ok(Self::Committed),
            "wide" => Ok(Self::Wide),
            _ => Err(gnc::config::InvalidField::new("deck", s, "committed or wide")),
        }
    }

    /// The deck's (left, right) ends as fractions of the world width.
    pub fn fractions(self) -> (f64, f64) {
        match self {
            Self::Committed => (0.35, 0.65),
            Self::Wide => (0.27, 0.73),
        }
    }
}

/// What to evaluate.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalOptions {
    /// The controller (default MPC).
    pub controller: ControllerKind,
    /// The world's behaviour preset (default thesis).
    pub preset: Preset,
    /// The cases (default the thesis's 24).
    pub cases: CaseSet,
    /// The deck (default as committed).
    pub deck: Deck,
    /// Step cap per case (default [`MAX_STEPS`]).
    pub max_steps: u64,
    /// Keep a replay of every case (default false).
    pub record: bool,
    /// Threads (0 = rayon's default).
    pub threads: usize,
    /// The controllers' designs (default: their defaults).
    pub designs: Designs,
    /// A controller built outside this crate (a learned policy); when set it is evaluated
    /// instead of `controller`.
    pub external: Option<ExternalController>,
    /// Run only this shard of the cases: case position k (0-based, in case order) with
    /// k mod count = index (default all).
    pub shard: Shard,
}

/// The factory of an [`ExternalController`]: one controller per case, for environments of the
/// given configuration.
pub type ControllerFactory =
    dyn Fn(&EnvConfig) -> Result<Box<dyn LandingController>, ControllerError> + Send + Sync;

/// A controller this crate does not know (a learned policy from `gnc-rl`, wired in by the
/// CLI): its name in the reports and a factory.
#[derive(Clone)]
pub struct ExternalController {
    /// Name in the reports (e.g. `qlearn`).
    pub name: String,
    /// Builds one controller per case.
    pub build: std::sync::Arc<ControllerFactory>,
}

impl std::fmt::Debug for ExternalController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ExternalController({})", self.name)
    }
}

impl PartialEq for ExternalController {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && std::sync::Arc::ptr_eq(&self.build, &other.build)
    }
}

impl EvalOptions {
    /// The name of the controller evaluated.
    pub fn controller_name(&self) -> &str {
        self.external.as_ref().map_or(self.controller.name(), |e| e.name.as_str())
    }
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            controller: ControllerKind::Mpc,
            preset: Preset::Thesis,
            cases: CaseSet::Thesis,
            deck: Deck::Committed,
            max_steps: MAX_STEPS,
            record: false,
            threads: 0,
            designs: Designs::default(),
            external: None,
            shard: Shard::ALL,
        }
    }
}

impl EvalOptions {
    /// The environment configuration of these options.
    pub fn env_config(&self) -> EnvConfig {
        let mut cfg = EnvConfig { preset: self.preset, ..EnvConfig::default() };
        (cfg.world.deck_left_frac, cfg.world.deck_right_frac) = self.deck.fractions();
        cfg
    }
}

/// The result of one case (the fields of `gnc eval --json`'s `cases`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CaseResult {
    /// Case number (1-based).
    pub case: u32,
    /// The thesis verdict (both legs down / one / none).
    pub thesis_verdict: ThesisVerdict,
    /// The strict verdict holds.
    pub strict_landed: bool,
    /// The first strict condition that failed, if any.
    pub strict_failure: Option<StrictFailure>,
    /// ż at first leg contact, m/s (None if no leg touched).
    pub touchdown_vz: Option<f64>,
    /// ẋ at first leg contact, m/s.
    pub touchdown_vx: Option<f64>,
    /// Fuel used, kg.
    pub fuel: f64,
    /// The thesis's final-state cost (lower is better).
    pub final_cost: f64,
    /// Steps run.
    pub steps: u64,
    /// Why the episode ended (`None`: the step cap).
    pub end: Option<String>,
    /// Control steps that kept the last good control.
    pub fallbacks: u64,
    /// Final x of the centre of mass relative to the deck centre, m.
    pub final_x_m: f64,
    /// Median controller compute time per step in flight, µs (measured: varies between runs).
    pub control_us_median: f64,
}

/// The summary of an evaluation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    /// Cases run.
    pub cases: usize,
    /// Cases landed by the thesis verdict.
    pub thesis_landed: usize,
    /// Cases landed by the strict verdict.
    pub strict_landed: usize,
    /// Fallback steps over all cases.
    pub fallbacks: u64,
    /// Median controller compute time per step over all steps, µs (measured).
    pub control_us_median: f64,
    /// 99th percentile of the same, µs (measured).
    pub control_us_p99: f64,
}

/// The result of `gnc eval` (its `--json` object).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Controller name.
    pub controller: String,
    /// Preset name.
    pub preset: String,
    /// Case set name.
    pub case_set: String,
    /// Deck.
    pub deck: Deck,
    /// Per case, in case order.
    pub cases: Vec<CaseResult>,
    /// Summary.
    pub summary: EvalSummary,
    /// The shard evaluated (absent for the whole case set).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

/// Why an evaluation could not run.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// The controller could not be built.
    #[error(transparent)]
    Controller(#[from] ControllerError),
    /// The environment refused a case or a step.
    #[error("case {case}: {source}")]
    Env {
        /// The case.
        case: u32,
        /// The environment's error.
        source: EnvError,
    },
    /// The thread pool could not be built.
    #[error("thread pool: {0}")]
    Threads(String),
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Run one case: the result, the per-step compute times (µs) and the replay if asked.
///
/// # Errors
/// A controller that cannot be built or an environment error.
pub fn run_case(
    opts: &EvalOptions,
    cfg: &EnvConfig,
    case: &BenchmarkCase,
) -> Result<(CaseResult, Vec<f64>, Option<Episode>), EvalError> {
    let env_err = |source| EvalError::Env { case: case.id, source };
    let mut ctl = match &opts.external {
        Some(e) => (e.build)(cfg)?,
        None => opts.controller.build_with(cfg, &opts.designs)?,
    };
    let mut env = TimeLimit::new(RocketEnv::new(cfg.clone()).map_err(env_err)?, opts.max_steps);
    let (_, mut info) = env.reset(Some(u64::from(case.id)), Some(&case.reset_options())).map_err(env_err)?;
    ctl.reset(&ControlInput::new(env.inner.world(), &info));
    let mut replay = opts.record.then(|| Episode::new(env.inner.world()));
    let mut times = Vec::with_capacity(opts.max_steps as usize);
    loop {
        let flying = !(info.contacts.left_leg || info.contacts.right_leg);
        let t0 = Instant::now();
        let a = ctl.act(&ControlInput::new(env.inner.world(), &info));
        // Only the steps that compute a control count (after touchdown the engines are off).
        if flying {
            times.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        let st = env.step(&a).map_err(env_err)?;
        if let Some(r) = replay.as_mut() {
            r.record(env.inner.world());
        }
        info = st.info;
        if st.terminated || st.truncated {
            break;
        }
    }
    let (strict_landed, strict_failure) = match info.strict_verdict {
        StrictVerdict::Landed => (true, None),
        StrictVerdict::NotLanded(f) => (false, Some(f)),
    };
    if let Some(r) = replay.as_mut() {
        r.label = format!(
            "case {} — {}: thesis {:?}, strict {}",
            case.id,
            ctl.name(),
            info.thesis_verdict,
            if strict_landed { "landed".to_string() } else { format!("{strict_failure:?}") }
        );
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let res = CaseResult {
        case: case.id,
        thesis_verdict: info.thesis_verdict,
        strict_landed,
        strict_failure,
        touchdown_vz: info.touchdown.map(|t| t.vz_m_s),
        touchdown_vx: info.touchdown.map(|t| t.vx_m_s),
        fuel: info.fuel_used_kg,
        final_cost: info.final_cost,
        steps: info.steps,
        end: info.end.map(|e| e.name().to_string()),
        fallbacks: ctl.fallbacks(),
        final_x_m: info.state[0],
        control_us_median: quantile(&sorted, 0.5),
    };
    Ok((res, times, replay))
}

/// Evaluate: every case of `opts.cases` (of `opts.shard`), in parallel; the report and the replays (empty unless
/// `opts.record`).
///
/// # Errors
/// The first case (in case order) that could not run.
pub fn evaluate(opts: &EvalOptions) -> Result<(EvalReport, Vec<Episode>), EvalError> {
    let run = evaluate_each(opts, &|_| {})?;
    Ok((run.report, run.replays))
}

/// Everything an evaluation produced ([`evaluate_each`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EvalRun {
    /// The report (as [`evaluate`]'s).
    pub report: EvalReport,
    /// The replays in case order (empty unless `record`).
    pub replays: Vec<Episode>,
    /// Per case, in case order, the controller's compute time of every step in flight, µs
    /// (measured: varies between runs).
    pub control_us: Vec<Vec<f64>>,
}

/// [`evaluate`], calling `on_case` as each case finishes (from the worker threads, in any
/// order; e.g. to advance a progress bar) and keeping the per-step compute times.
///
/// # Errors
/// The first case (in case order) that could not run.
pub fn evaluate_each(
    opts: &EvalOptions,
    on_case: &(dyn Fn(&CaseResult) + Sync),
) -> Result<EvalRun, EvalError> {
    let cfg = opts.env_config();
    let cases: Vec<BenchmarkCase> = opts
        .cases
        .cases()
        .into_iter()
        .enumerate()
        .filter(|(k, _)| opts.shard.holds(*k))
        .map(|(_, c)| c)
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| EvalError::Threads(e.to_string()))?;
    let runs: Vec<_> = pool.install(|| {
        cases
            .par_iter()
            .map(|c| {
                let r = run_case(opts, &cfg, c);
                if let Ok((res, _, _)) = &r {
                    on_case(res);
                }
                r
            })
            .collect()
    });
    let mut results = Vec::with_capacity(runs.len());
    let mut control_us = Vec::with_capacity(runs.len());
    let mut replays = Vec::new();
    for r in runs {
        let (res, t, rep) = r?;
        results.push(res);
        control_us.push(t);
        replays.extend(rep);
    }
    let mut times: Vec<f64> = control_us.iter().flatten().copied().collect();
    times.sort_by(f64::total_cmp);
    let summary = EvalSummary {
        cases: results.len(),
        thesis_landed: results.iter().filter(|r| r.thesis_verdict == ThesisVerdict::Landed).count(),
        strict_landed: results.iter().filter(|r| r.strict_landed).count(),
        fallbacks: results.iter().map(|r| r.fallbacks).sum(),
        control_us_median: quantile(&times, 0.5),
        control_us_p99: quantile(&times, 0.99),
    };
    let report = EvalReport {
        controller: opts.controller_name().into(),
        preset: opts.preset.name().into(),
        case_set: opts.cases.name(),
        deck: opts.deck,
        cases: results,
        summary,
        shard: (opts.shard != Shard::ALL).then_some(opts.shard),
    };
    Ok(EvalRun { report, replays, control_us })
}
