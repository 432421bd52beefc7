//! Monte Carlo campaigns of the `tether-retrieval` closed loop: many runs of the Fig. 6 case
//! over sensor-noise seeds and initial-state dispersions, in parallel (rayon), splittable into
//! deterministic shards and merged back bit for bit.
//!
//! # A campaign
//!
//! Run k ∈ 0..N of a campaign with seed s has its own seed s_k, a function of s and k only
//! ([`run_seed`]); s_k seeds every random stream of the loop (the sensors' noise, the GPS
//! errors, the filter's initial error) and the draw of the truth's initial-state offset
//! ([`Dispersion`]: zero-mean Gaussian, independent per component). Shard i of n
//! ([`Shard`]) holds the runs with k mod n = i, so a job array splits a campaign without
//! coordination, and [`merge`] puts the rows back in order: the merged files are the unsharded
//! run's, byte for byte.
//!
//! A run is a function of its seed only when the compute delay is: the campaign replaces a
//! measured delay by a fixed one ([`McSettings::delay_s`]); with prediction (the default) a
//! delay shorter than the sample time does not change the loop anyway. No wall time enters the
//! rows or the summary.
//!
//! # Outputs
//!
//! `runs.csv` (one row per run, in k order, floats printed to round-trip exactly) and
//! `summary.json` ([`McSummary`]: the fraction of runs meeting the acceptance —
//! |Λ(τ_end) − 0.1| ≤ 0.002 and |θ(τ_end)| ≤ 0.05 rad — and the mean and p95 of both errors).
//! A run that stops with an error (e.g. the filter's covariance losing positive definiteness)
//! is kept as a failed row, counted and not accepted: one bad draw does not abort a campaign.

use crate::retrieval_loop::{DelayModel, TetherRetrieval};
use gnc::config::{InvalidField, check};
use gnc::rng::{normal, stream};
use rand::RngCore;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The target length of the retrieval and the acceptance band (issue 11): |Λ − 0.1| ≤ 2 % of
/// 0.1, |θ| ≤ 0.05 rad at the end of the run.
pub const LAMBDA_TARGET: f64 = 0.1;
/// Acceptance on |Λ(τ_end) − 0.1| (2 % of 0.1).
pub const LAMBDA_TOL: f64 = 0.002;
/// Acceptance on |θ(τ_end)| (rad).
pub const THETA_TOL: f64 = 0.05;

/// Standard deviations of the truth's initial-state offset from the benchmark's
/// x₀ = [0, 0, 1, 0] (nondimensional, as [θ, θ′, Λ, Λ′]). The defaults are of the order of the
/// filter's initial uncertainty: 0.02 rad, 0.005 per rad of orbit, 0.005 L_ref (100 m at
/// L_ref = 20 km), 0.002 L_ref per rad (≈ 0.05 m/s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Dispersion {
    /// σ of θ(0) (rad, default 0.02).
    pub theta_rad: f64,
    /// σ of θ′(0) (per rad of orbit, default 0.005).
    pub theta_rate: f64,
    /// σ of Λ(0) (default 0.005).
    pub lambda: f64,
    /// σ of Λ′(0) (per rad of orbit, default 0.002).
    pub lambda_rate: f64,
}

impl Default for Dispersion {
    fn default() -> Self {
        Self { theta_rad: 0.02, theta_rate: 0.005, lambda: 0.005, lambda_rate: 0.002 }
    }
}

/// Which slice of a campaign to run (moved to the core, [`gnc::sim::shard`], so the landing
/// evaluation shards the same way).
pub use gnc::sim::shard::Shard;

/// Settings of a campaign.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McSettings {
    /// Runs N in the whole campaign (≥ 1).
    pub runs: usize,
    /// Campaign seed s.
    pub seed: u64,
    /// The slice to run (default all).
    pub shard: Shard,
    /// Initial-state dispersion (default [`Dispersion::default`]).
    pub dispersion: Dispersion,
    /// The fixed compute delay that replaces a measured one (s, default 3e-4, about the
    /// measured update time).
    pub delay_s: f64,
}

impl McSettings {
    /// `runs` runs with campaign seed `seed`, all of them, default dispersion.
    pub fn new(runs: usize, seed: u64) -> Self {
        Self { runs, seed, shard: Shard::ALL, dispersion: Dispersion::default(), delay_s: 3e-4 }
    }

    /// Check the fields.
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        check(self.runs >= 1, "runs", self.runs, "a count >= 1")?;
        check(
            self.shard.count >= 1 && self.shard.index < self.shard.count,
            "shard",
            format!("{}/{}", self.shard.index, self.shard.count),
            "i/n with 0 <= i < n",
        )?;
        let d = &self.dispersion;
        for (k, v) in [
            ("dispersion.theta_rad", d.theta_rad),
            ("dispersion.theta_rate", d.theta_rate),
            ("dispersion.lambda", d.lambda),
            ("dispersion.lambda_rate", d.lambda_rate),
        ] {
            check(v.is_finite() && (0.0..0.05).contains(&v), k, v, "a standard deviation in [0, 0.05)")?;
        }
        check(self.delay_s.is_finite() && self.delay_s >= 0.0, "delay_s", self.delay_s, "a delay >= 0 s")
    }
}

/// The seed of run `k` of a campaign with seed `campaign`: a function of the two only.
pub fn run_seed(campaign: u64, k: usize) -> u64 {
    stream(campaign, &format!("monte_carlo.run.{k}")).next_u64()
}

/// One run's outcome.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct McRow {
    /// Run number k.
    pub run: usize,
    /// Its seed s_k.
    pub seed: u64,
    /// The truth's initial offset [θ (rad), θ′, Λ, Λ′] from x₀.
    pub offset: [f64; 4],
    /// Λ of the truth at the end of the run.
    pub final_lambda: f64,
    /// θ of the truth at the end of the run (rad).
    pub final_theta: f64,
    /// Largest |θ| over the run (rad).
    pub max_abs_theta: f64,
    /// Failed solves.
    pub failed_solves: usize,
    /// Fallbacks (the plan in force kept).
    pub fallbacks: usize,
    /// The run stopped with an error (a plant or estimator failure, e.g. a filter covariance
    /// that lost positive definiteness): its final values are NaN and it is not accepted.
    pub run_failed: bool,
}

impl McRow {
    /// The run meets the acceptance band.
    pub fn ok(&self) -> bool {
        (self.final_lambda - LAMBDA_TARGET).abs() <= LAMBDA_TOL && self.final_theta.abs() <= THETA_TOL
    }
}

const HEADER: &str = "run,seed,theta0_rad,theta_rate0,lambda0,lambda_rate0,final_lambda,final_theta_rad,\
max_abs_theta_rad,failed_solves,fallbacks,run_failed,ok";

/// The CSV of `rows` (header, then one line per row; floats in Rust's shortest round-trip form).
pub fn rows_csv(rows: &[McRow]) -> String {
    let mut s = String::from(HEADER);
    s.push('\n');
    for r in rows {
        let o = r.offset;
        s.push_str(&format!(
            "{},{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{},{},{},{}\n",
            r.run,
            r.seed,
            o[0],
            o[1],
            o[2],
            o[3],
            r.final_lambda,
            r.final_theta,
            r.max_abs_theta,
            r.failed_solves,
            r.fallbacks,
            u8::from(r.run_failed),
            u8::from(r.ok())
        ));
    }
    s
}

/// Parse a `runs.csv` written by [`rows_csv`].
///
/// # Errors
/// A wrong header or a malformed line, with its line number.
pub fn parse_rows_csv(text: &str) -> Result<Vec<McRow>, String> {
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err("not a Monte Carlo runs.csv (unexpected header)".into());
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let bad = |what: &str| format!("line {}: {what}: `{line}`", i + 2);
        let c: Vec<&str> = line.split(',').collect();
        if c.len() != 13 {
            return Err(bad("expected 13 fields"));
        }
        let f = |j: usize| c[j].parse::<f64>().map_err(|_| bad("not a number"));
        let u = |j: usize| c[j].parse::<usize>().map_err(|_| bad("not a count"));
        rows.push(McRow {
            run: u(0)?,
            seed: c[1].parse().map_err(|_| bad("not a seed"))?,
            offset: [f(2)?, f(3)?, f(4)?, f(5)?],
            final_lambda: f(6)?,
            final_theta: f(7)?,
            max_abs_theta: f(8)?,
            failed_solves: u(9)?,
            fallbacks: u(10)?,
            run_failed: u(11)? != 0,
        });
    }
    Ok(rows)
}

/// The distribution of the terminal errors over a campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McSummary {
    /// Runs summarised.
    pub runs: usize,
    /// Runs that stopped with an error (not accepted; left out of the error statistics).
    pub failed_runs: usize,
    /// Runs meeting the acceptance band.
    pub accepted: usize,
    /// accepted / runs.
    pub fraction_accepted: f64,
    /// Mean of |Λ(τ_end) − 0.1|.
    pub lambda_error_mean: f64,
    /// 95th percentile (nearest rank) of |Λ(τ_end) − 0.1|.
    pub lambda_error_p95: f64,
    /// Largest |Λ(τ_end) − 0.1|.
    pub lambda_error_max: f64,
    /// Mean of |θ(τ_end)| (rad).
    pub theta_error_mean: f64,
    /// 95th percentile (nearest rank) of |θ(τ_end)| (rad).
    pub theta_error_p95: f64,
    /// Largest |θ(τ_end)| (rad).
    pub theta_error_max: f64,
    /// Failed solves over all runs.
    pub failed_solves: usize,
    /// Fallbacks over all runs.
    pub fallbacks: usize,
}

/// Mean and nearest-rank p95 and maximum of `v` (NaN when empty).
fn stats(mut v: Vec<f64>) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    // Summed in sorted order, so the mean does not depend on the order the runs came in.
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let p95 = v[((v.len() as f64 * 0.95).ceil() as usize).clamp(1, v.len()) - 1];
    (mean, p95, v[v.len() - 1])
}

/// Summarise `rows` (in any order).
pub fn summarize(rows: &[McRow]) -> McSummary {
    let done = || rows.iter().filter(|r| !r.run_failed);
    let (lm, lp, lx) = stats(done().map(|r| (r.final_lambda - LAMBDA_TARGET).abs()).collect());
    let (tm, tp, tx) = stats(done().map(|r| r.final_theta.abs()).collect());
    let accepted = rows.iter().filter(|r| r.ok()).count();
    McSummary {
        runs: rows.len(),
        failed_runs: rows.iter().filter(|r| r.run_failed).count(),
        accepted,
        fraction_accepted: accepted as f64 / rows.len().max(1) as f64,
        lambda_error_mean: lm,
        lambda_error_p95: lp,
        lambda_error_max: lx,
        theta_error_mean: tm,
        theta_error_p95: tp,
        theta_error_max: tx,
        failed_solves: rows.iter().map(|r| r.failed_solves).sum(),
        fallbacks: rows.iter().map(|r| r.fallbacks).sum(),
    }
}

/// The file set of a campaign (or a shard): `runs.csv` and `summary.json`, as (name, text).
pub fn files(rows: &[McRow]) -> Vec<(&'static str, String)> {
    let summary = serde_json::to_string_pretty(&summarize(rows)).expect("serialisable") + "\n";
    vec![("runs.csv", rows_csv(rows)), ("summary.json", summary)]
}

/// Put shards' rows together: sorted by run number, each of 0..`runs` exactly once.
///
/// # Errors
/// A run missing, duplicated or out of range.
pub fn merge(shards: Vec<Vec<McRow>>, runs: usize) -> Result<Vec<McRow>, String> {
    let mut all: Vec<McRow> = shards.into_iter().flatten().collect();
    all.sort_by_key(|r| r.run);
    for (k, r) in all.iter().enumerate() {
        if r.run != k {
            return Err(if r.run < k {
                format!("run {} appears twice", r.run)
            } else {
                format!("run {k} is missing")
            });
        }
    }
    if all.len() != runs {
        return Err(format!("{} runs found, the campaign has {runs}", all.len()));
    }
    Ok(all)
}

impl TetherRetrieval {
    /// Run k of a campaign: the scenario with the truth's initial state dispersed and every
    /// stream seeded from [`run_seed`]; a measured compute delay becomes `settings.delay_s`.
    ///
    /// A run that stops with an error after validation (a plant or estimator failure) is a
    /// row with [`McRow::run_failed`] set, not an error of the campaign.
    ///
    /// # Errors
    /// Invalid fields.
    pub fn monte_carlo_run(
        &self,
        settings: &McSettings,
        k: usize,
    ) -> Result<McRow, Box<dyn std::error::Error + Send + Sync>> {
        let seed = run_seed(settings.seed, k);
        let mut rng = stream(seed, "monte_carlo.dispersion");
        let d = &settings.dispersion;
        let offset = [d.theta_rad, d.theta_rate, d.lambda, d.lambda_rate].map(|s| s * normal(&mut rng));
        let mut s = self.clone();
        s.initial_theta_rad += offset[0];
        for i in 0..3 {
            s.initial_offset[i] += offset[i + 1];
        }
        if s.compute_delay == DelayModel::Measured {
            s.compute_delay = DelayModel::Fixed { delay_s: settings.delay_s };
        }
        let run = match s.simulate(seed) {
            Ok(run) => run,
            // The fields were validated: an error now is this run's failure, counted.
            Err(_) => {
                return Ok(McRow {
                    run: k,
                    seed,
                    offset,
                    final_lambda: f64::NAN,
                    final_theta: f64::NAN,
                    max_abs_theta: f64::NAN,
                    failed_solves: 0,
                    fallbacks: 0,
                    run_failed: true,
                });
            }
        };
        Ok(McRow {
            run: k,
            seed,
            offset,
            final_lambda: run.final_lambda,
            final_theta: run.final_theta,
            max_abs_theta: run.max_abs_theta,
            failed_solves: run.stats.failed_solves,
            fallbacks: run.stats.fallbacks,
            run_failed: false,
        })
    }

    /// The runs of `settings.shard` in parallel (rayon's pool), rows in run order; `done` is
    /// called once per finished run (e.g. to advance a progress bar).
    ///
    /// # Errors
    /// Invalid settings or fields, or the first failed run (by run number).
    pub fn monte_carlo(
        &self,
        settings: &McSettings,
        done: &(dyn Fn() + Sync),
    ) -> Result<Vec<McRow>, Box<dyn std::error::Error + Send + Sync>> {
        settings.validate()?;
        self.validate()?;
        let ks: Vec<usize> = settings.shard.runs(settings.runs).collect();
        let out: Vec<_> = ks
            .par_iter()
            .map(|&k| {
                let r = self.monte_carlo_run(settings, k).map_err(|e| format!("run {k}: {e}"));
                done();
                r
            })
            .collect();
        Ok(out.into_iter().collect::<Result<Vec<_>, _>>()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_campaign() {
        let mut all: Vec<usize> = (0..3).flat_map(|i| Shard { index: i, count: 3 }.runs(10)).collect();
        all.sort_unstable();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert_eq!(Shard::parse("2/4"), Ok(Shard { index: 2, count: 4 }));
        assert!(Shard::parse("4/4").is_err() && Shard::parse("1").is_err() && Shard::parse("0/0").is_err());
        assert_eq!(run_seed(7, 3), run_seed(7, 3));
        assert_ne!(run_seed(7, 3), run_seed(7, 4));
    }

    #[test]
    fn rows_round_trip_through_the_csv_exactly() {
        let r = McRow {
            run: 3,
            seed: u64::MAX,
            offset: [0.1 + 0.2, -1e-300, 1.0 / 3.0, f64::MIN_POSITIVE],
            final_lambda: 0.1 + 1e-17,
            final_theta: -0.0,
            max_abs_theta: 0.5,
            failed_solves: 2,
            fallbacks: 3,
            run_failed: true,
        };
        let back = parse_rows_csv(&rows_csv(&[r])).unwrap();
        assert_eq!(back.len(), 1);
        assert_eq!(rows_csv(&back), rows_csv(&[r]));
        assert_eq!(back[0].offset.map(f64::to_bits), r.offset.map(f64::to_bits));
        assert!(merge(vec![vec![r]], 4).is_err(), "runs 0..3 missing");
    }

    #[test]
    fn summary_counts_the_band() {
        let row = |k: usize, l: f64, t: f64| McRow {
            run: k,
            seed: 0,
            offset: [0.0; 4],
            final_lambda: l,
            final_theta: t,
            max_abs_theta: 0.0,
            failed_solves: 0,
            fallbacks: 0,
            run_failed: false,
        };
        let mut nan = row(4, f64::NAN, f64::NAN);
        nan.run_failed = true;
        let rows = [row(0, 0.1, 0.0), row(1, 0.1019, 0.049), row(2, 0.103, 0.0), row(3, 0.1, 0.06), nan];
        let s = summarize(&rows);
        assert_eq!((s.runs, s.accepted, s.failed_runs), (5, 2, 1));
        assert!((s.lambda_error_max - 0.003).abs() < 1e-12);
        assert_eq!(s.theta_error_p95, 0.06);
    }
}
