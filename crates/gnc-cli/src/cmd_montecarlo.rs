//! `gnc run SCENARIO --monte-carlo N [--shard i/n]`: a Monte Carlo campaign of a
//! `tether-retrieval` scenario ([`gnc_tether::retrieval_mc`]), in parallel with a progress bar.
//!
//! The whole campaign writes `OUT/<name>/monte-carlo/`; shard i of n writes
//! `OUT/<name>/monte-carlo-shard-<i>-of-<n>/` with its rows only and a `shard.json`, and
//! `gnc merge` ([`crate::cmd_merge`]) turns the shard folders into the whole campaign's files.
//! Files: `campaign.json` (what was run), `input.toml` (the scenario text), `runs.csv` (one row
//! per run), `summary.json` (the terminal-error distribution of the rows present).

use crate::scenario::{Kind, Scenario};
use gnc::sim::output::OutputSet;
use gnc_tether::retrieval_loop::TetherRetrieval;
use gnc_tether::retrieval_mc::{self, Dispersion, McSettings, Shard};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// What a campaign ran: identical in every shard of it and in the merged result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Campaign {
    /// Scenario name.
    pub scenario: String,
    /// Campaign seed.
    pub seed: u64,
    /// Runs in the whole campaign.
    pub runs: usize,
    /// Initial-state dispersion (σ per component).
    pub dispersion: Dispersion,
    /// The fixed compute delay that replaced a measured one (s).
    pub delay_s: f64,
}

/// The folder of a campaign (`shard` = None) or of one shard of it.
pub fn folder(out: &Path, name: &str, shard: Option<Shard>) -> PathBuf {
    match shard {
        None => out.join(name).join("monte-carlo"),
        Some(s) => out.join(name).join(format!("monte-carlo-shard-{}-of-{}", s.index, s.count)),
    }
}

/// The campaign's files, ready to commit (shared by the run and by `gnc merge`).
pub fn output(
    campaign: &Campaign,
    text: &str,
    rows: &[retrieval_mc::McRow],
    shard: Option<Shard>,
) -> OutputSet {
    let mut out = OutputSet::new();
    out.add("campaign.json", serde_json::to_string_pretty(campaign).expect("serialisable") + "\n");
    out.add("input.toml", text.to_string());
    for (name, body) in retrieval_mc::files(rows) {
        out.add(name, body);
    }
    if let Some(s) = shard {
        out.add("shard.json", serde_json::to_string_pretty(&s).expect("serialisable") + "\n");
    }
    out
}

/// Why a campaign did not run: bad arguments, or a failed run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum McError {
    /// Bad arguments (exit code 2).
    BadInput(String),
    /// The campaign failed (exit code 1).
    Failed(String),
}

impl std::fmt::Display for McError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadInput(m) | Self::Failed(m) => f.write_str(m),
        }
    }
}

/// The settings of a campaign (or of one shard of it) of scenario `s`, checked, with its
/// tether-retrieval scenario.
///
/// # Errors
/// A scenario that is not a tether retrieval, or bad settings.
pub fn settings(
    s: &Scenario,
    seed: u64,
    runs: usize,
    shard: Shard,
) -> Result<(&TetherRetrieval, McSettings), McError> {
    let Kind::TetherRetrieval(sc) = &s.kind else {
        return Err(McError::BadInput(format!(
            "--monte-carlo: scenario `{}` is a {}, only tether-retrieval has campaigns",
            s.name,
            s.kind.name()
        )));
    };
    let settings = McSettings { shard, ..McSettings::new(runs, seed) };
    settings.validate().map_err(|e| McError::BadInput(format!("--monte-carlo: {e}")))?;
    Ok((sc, settings))
}

/// The rows of a campaign, or of one shard of it (the CLI's and the Python package's one code
/// path), with what was run; `done` is called after each run.
///
/// # Errors
/// As [`settings`], or a failed campaign.
pub fn rows(
    s: &Scenario,
    seed: u64,
    runs: usize,
    shard: Shard,
    done: &(dyn Fn() + Sync),
) -> Result<(Campaign, Vec<retrieval_mc::McRow>), McError> {
    let (sc, settings) = settings(s, seed, runs, shard)?;
    let rows = sc
        .monte_carlo(&settings, done)
        .map_err(|e| McError::Failed(format!("scenario `{}` Monte Carlo failed: {e}", s.name)))?;
    let campaign = Campaign {
        scenario: s.name.clone(),
        seed,
        runs,
        dispersion: settings.dispersion,
        delay_s: settings.delay_s,
    };
    Ok((campaign, rows))
}

/// What a campaign prints besides its files.
#[derive(Clone, Copy, Debug, Default)]
pub struct Print {
    /// No progress bar and no summary paragraph (errors are still printed).
    pub quiet: bool,
    /// The summary as one JSON object (the contents of `summary.json`) instead of the
    /// paragraph; no progress bar.
    pub json: bool,
}

/// Run the campaign; returns the exit code (2 bad arguments, 1 a failed run or write).
pub fn run(s: &Scenario, out: &Path, seed: u64, runs: usize, shard: Option<&str>, print: Print) -> i32 {
    let shard = match shard.map(Shard::parse).transpose() {
        Ok(v) => v,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let mine = shard.unwrap_or(Shard::ALL).runs(runs).count();
    let bar = if print.quiet || print.json {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(mine as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed} (eta {eta})")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_message(format!("{} Monte Carlo", s.name));
    let (campaign, rows) = match rows(s, seed, runs, shard.unwrap_or(Shard::ALL), &|| bar.inc(1)) {
        Ok(r) => r,
        Err(e) => {
            bar.abandon();
            eprintln!("error: {e}");
            return if matches!(e, McError::BadInput(_)) { 2 } else { 1 };
        }
    };
    bar.finish();
    let dir = folder(out, &s.name, shard);
    if let Err(e) = output(&campaign, &s.text, &rows, shard).commit(&dir) {
        eprintln!("error: writing results: {e}");
        return 1;
    }
    let summary = retrieval_mc::summarize(&rows);
    if print.json {
        println!("{}", serde_json::to_string(&summary).expect("serialisable"));
    } else if !print.quiet {
        print_summary(&summary, &dir);
    }
    0
}

/// One paragraph on stdout.
pub fn print_summary(m: &retrieval_mc::McSummary, dir: &Path) {
    println!(
        "{} runs, {} ({:.1} %) within |Λ−0.1| ≤ 0.002 and |θ| ≤ 0.05 rad; |Λ−0.1| mean {:.2e} p95 {:.2e} max {:.2e}; \
         |θ| mean {:.2e} p95 {:.2e} max {:.2e} rad; failed runs {}, failed solves {}, fallbacks {} → {}",
        m.runs,
        m.accepted,
        100.0 * m.fraction_accepted,
        m.lambda_error_mean,
        m.lambda_error_p95,
        m.lambda_error_max,
        m.theta_error_mean,
        m.theta_error_p95,
        m.theta_error_max,
        m.failed_runs,
        m.failed_solves,
        m.fallbacks,
        dir.display()
    );
}
