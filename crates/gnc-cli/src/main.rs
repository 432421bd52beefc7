//! `gnc`: run scenarios and benchmarks of the gnc toolkit.
//!
//! Exit codes: 0 success; 1 a run failed; 2 bad input (scenario file, arguments).

mod bench;
mod cmd_replay;
mod cmd_train;
mod cmd_validate;
mod report;
mod suite;
mod train_ac;

// The jobs the Python package shares live in the library (src/lib.rs).
use gnc_cli::{cmd_eval, cmd_merge, cmd_montecarlo, cmd_solve, learned, scenario};

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "gnc", version, about = "Guidance, navigation and control toolkit")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario file or built-in scenario; with no argument, the whole built-in suite.
    Run {
        /// Scenario file path, or the name of a built-in scenario.
        scenario: Option<String>,
        /// Results folder (each scenario writes into `OUT/<name>/`).
        #[arg(long, default_value = "gnc-out")]
        out: PathBuf,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Skip scenarios whose results folder already holds a complete run of the same input
        /// (same scenario text and seed).
        #[arg(long)]
        resume: bool,
        /// Behaviour preset of the rocket scenarios' world (thesis or physical), overriding the
        /// files' `env.preset`.
        #[arg(long)]
        preset: Option<String>,
        /// Run a Monte Carlo campaign of N runs of the scenario (tether-retrieval) instead.
        #[arg(long, value_name = "N")]
        monte_carlo: Option<usize>,
        /// With --monte-carlo: run only shard i of n (runs k with k mod n = i).
        #[arg(long, value_name = "i/n", requires = "monte_carlo")]
        shard: Option<String>,
        /// No progress bars or table (errors are still printed).
        #[arg(long)]
        quiet: bool,
        /// Print one JSON summary object on stdout instead of the table: the suite's, or for one
        /// scenario (or a Monte Carlo campaign) its `summary.json` (metrics, counts, measured
        /// times, files; a campaign's terminal-error distribution).
        #[arg(long)]
        json: bool,
    },
    /// Rebuild the HTML report (`DIR/index.html` and its figures) from a results folder of
    /// `gnc run`.
    Report(report::ReportArgs),
    /// Combine the shard folders of a Monte Carlo campaign into the unsharded run's files.
    Merge(cmd_merge::MergeArgs),
    /// List the built-in scenarios.
    Scenarios,
    /// Solve an optimal-control benchmark problem (LGL pseudospectral, sparse SQP).
    Solve(cmd_solve::SolveArgs),
    /// Turn a saved rocket episode (replay.json) into an animated HTML page.
    Replay(cmd_replay::ReplayArgs),
    /// Evaluate a landing controller on the rocket cases (both verdicts, touchdown speeds, fuel,
    /// cost, control time), with a replay per case.
    Eval(cmd_eval::EvalArgs),
    /// Train a learned landing policy (qlearn), with checkpoints and --resume.
    Train(cmd_train::TrainArgs),
    /// Re-simulate a recorded trajectory and compare (e.g. the original thesis simulator's).
    #[command(subcommand)]
    Validate(cmd_validate::ValidateWhat),
    /// Measure the performance figures.
    Bench {
        /// Print one JSON object `{name: {median, unit, p99}}`.
        #[arg(long)]
        json: bool,
        /// Only figures whose name starts with this prefix.
        #[arg(long)]
        filter: Option<String>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { scenario, out, seed, monte_carlo: Some(n), shard, quiet, json, .. } => {
            let s = match scenario.as_deref().map(scenario::load) {
                Some(Ok(s)) => s,
                Some(Err(e)) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(2);
                }
                None => {
                    eprintln!("error: --monte-carlo needs a scenario (e.g. tether-retrieval)");
                    return ExitCode::from(2);
                }
            };
            let seed = seed.unwrap_or(s.seed);
            let print = cmd_montecarlo::Print { quiet, json };
            code(cmd_montecarlo::run(&s, &out, seed, n, shard.as_deref(), print))
        }
        Command::Merge(args) => code(cmd_merge::run(&args)),
        Command::Run { scenario, out, seed, resume, preset, quiet, json, .. } => {
            let preset = match preset.as_deref().map(gnc_rocket::params::Preset::parse).transpose() {
                Ok(p) => p,
                Err(e) => {
                    eprintln!("error: --{e}");
                    return ExitCode::from(2);
                }
            };
            match scenario {
                Some(arg) => run(&arg, &out, seed, resume, preset, Print { quiet, json }),
                None => code(suite::run(&suite::SuiteOptions { out, seed, resume, preset, quiet, json })),
            }
        }
        Command::Report(args) => code(report::run(&args)),
        Command::Solve(args) => code(cmd_solve::run(&args)),
        Command::Replay(args) => code(cmd_replay::run(&args)),
        Command::Validate(what) => code(cmd_validate::run(&what)),
        Command::Eval(args) => code(cmd_eval::run(&args)),
        Command::Train(args) => code(cmd_train::run(&args)),
        Command::Scenarios => {
            for (f, text) in scenario::BUILTIN {
                match scenario::parse(f, text) {
                    Ok(s) => println!("{:<24} {:<20} {}", s.name, s.kind.name(), s.description),
                    Err(e) => println!("{f}: {e}"),
                }
            }
            ExitCode::SUCCESS
        }
        Command::Bench { json, filter } => {
            let figs = bench::all(filter.as_deref());
            if json {
                let map: serde_json::Map<String, serde_json::Value> = figs
                    .iter()
                    .map(|f| (f.name.clone(), serde_json::to_value(f).expect("serialisable")))
                    .collect();
                println!("{}", serde_json::Value::Object(map));
            } else {
                for f in &figs {
                    let p99 = f.p99.map(|p| format!("  (p99 {p:.4})")).unwrap_or_default();
                    println!("{:<36} {:>14.4} {}{p99}", f.name, f.median, f.unit.as_str());
                }
            }
            ExitCode::SUCCESS
        }
    }
}

fn code(c: i32) -> ExitCode {
    ExitCode::from(u8::try_from(c).unwrap_or(1))
}

/// What `gnc run SCENARIO` prints besides errors.
#[derive(Clone, Copy)]
struct Print {
    quiet: bool,
    json: bool,
}

fn run(
    arg: &str,
    out: &std::path::Path,
    seed: Option<u64>,
    resume: bool,
    preset: Option<gnc_rocket::params::Preset>,
    print: Print,
) -> ExitCode {
    // Load and validate first: a bad file leaves nothing behind.
    let mut s = match scenario::load(arg) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let Some(p) = preset
        && s.kind.set_preset(p)
    {
        s.text = format!("# preset override: {}\n{}", p.name(), s.text);
    }
    let seed = seed.unwrap_or(s.seed);
    let dir = out.join(&s.name);
    if resume && let Some(previous) = s.previous_run(&dir, seed) {
        if print.json {
            println!("{previous}");
        } else if !print.quiet {
            eprintln!("{} — already complete, skipped (--resume)", s.name);
            println!("{:<22} (unchanged since the last run: {})", s.name, dir.display());
        }
        return ExitCode::SUCCESS;
    }
    if !print.quiet && !print.json {
        eprintln!("{} ({}) …", s.name, s.kind.name());
    }
    let t0 = Instant::now();
    let summary = match s.execute(seed, &dir) {
        Ok(summary) => summary,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    if print.json {
        println!("{}", serde_json::to_string(&summary).expect("serialisable"));
        return ExitCode::SUCCESS;
    }
    if print.quiet {
        return ExitCode::SUCCESS;
    }
    println!("{:<22} {:<18} {:>8}  results", "scenario", "kind", "wall s");
    let metrics: Vec<String> = summary.metrics.iter().map(|(k, v)| format!("{k}={v:.4e}")).collect();
    println!(
        "{:<22} {:<18} {:>8.2}  {}",
        summary.scenario,
        summary.kind,
        t0.elapsed().as_secs_f64(),
        dir.display()
    );
    println!("    {}", metrics.join("  "));
    let counts: Vec<String> = summary.counts.iter().map(|(k, v)| format!("{k}={v}")).collect();
    println!("    {}", counts.join("  "));
    ExitCode::SUCCESS
}
