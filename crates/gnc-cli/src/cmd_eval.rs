//! `gnc eval --controller pid|thesis-pid|lqr|mpc|qlearn|td3|ddpg [--policy PATH] [--cases thesis|dispersed:N[:SEED]]
//! [--preset thesis|physical] [--deck committed|wide] [--shard i/n] [--out DIR] [--json]`: run a
//! landing controller on the cases in parallel, print a table per case and a summary (or one
//! JSON object), and write a replay per case (`DIR/case-NN.json` and `.html`) and `eval.json`.
//! With `--shard i/n` only the cases at positions k with k mod n = i run, into
//! `eval-<controller>-<preset>-shard-<i>-of-<n>/`; `gnc merge` combines the shards.

use gnc::sim::output::OutputSet;
use gnc::sim::shard::Shard;
use gnc_rocket::controllers::{ControllerKind, Designs};
use gnc_rocket::eval::{CaseSet, Deck, EvalOptions, EvalReport, evaluate};
use gnc_rocket::params::Preset;
use gnc_rocket::replay::Episode;
use std::path::{Path, PathBuf};

/// Arguments of `gnc eval`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct EvalArgs {
    /// The controller: pid (designed by root locus), thesis-pid (the thesis's gains), lqr, mpc,
    /// or a learned policy: qlearn, td3 (the shipped policies, or --policy), ddpg (with
    /// --policy).
    #[arg(long, default_value = "mpc")]
    pub controller: String,
    /// The learned policy: a file, or the folder `gnc train` wrote (`DIR/<controller>.json`);
    /// without it, td3 uses the policy built into the binary and qlearn the repository's
    /// `crates/gnc-cli/policies/qlearn.json`.
    #[arg(long)]
    pub policy: Option<PathBuf>,
    /// The cases: `thesis` (the 24) or `dispersed:N[:SEED]` (N drawn over the thesis envelope).
    #[arg(long, default_value = "thesis")]
    pub cases: String,
    /// Behaviour preset of the world: thesis or physical.
    #[arg(long, default_value = "thesis")]
    pub preset: String,
    /// Barge deck: committed (0.35–0.65 W, the original's code) or wide (0.27–0.73 W).
    #[arg(long, default_value = "committed")]
    pub deck: String,
    /// Where the replays go (`OUT/eval-<controller>-<preset>/`); nothing is written with --no-replays.
    #[arg(long, default_value = "gnc-out")]
    pub out: PathBuf,
    /// Do not write replays.
    #[arg(long)]
    pub no_replays: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Designs of the designed controllers: a TOML file with tables `[pid]`, `[lqr]`, `[mpc]`
    /// (any field omitted keeps its default; see `gnc_rocket::controllers::Designs`).
    #[arg(long)]
    pub design: Option<PathBuf>,
    /// Run only shard i of n of the cases (positions k with k mod n = i).
    #[arg(long, value_name = "i/n")]
    pub shard: Option<String>,
}

/// The options of `gnc eval`'s arguments (the CLI's and the Python package's one parser).
///
/// # Errors
/// A bad argument, with the message the CLI prints.
pub fn parse(a: &EvalArgs) -> Result<EvalOptions, String> {
    let e = |e: gnc::config::InvalidField| format!("--{e}");
    let designs = match &a.design {
        None => Designs::default(),
        Some(p) => {
            let name = p.display();
            let text = std::fs::read_to_string(p).map_err(|e| format!("{name}: {e}"))?;
            toml::from_str(&text).map_err(|e| format!("{name}: {e}"))?
        }
    };
    let (controller, external) = match a.controller.as_str() {
        "qlearn" => {
            let p = a.policy.clone().unwrap_or_else(crate::learned::shipped_qlearn);
            (ControllerKind::Mpc, Some(crate::learned::qlearn_controller(&p)?))
        }
        algo @ ("td3" | "ddpg") => {
            let algo = if algo == "td3" { "td3" } else { "ddpg" };
            (ControllerKind::Mpc, Some(crate::learned::actor_controller(a.policy.as_deref(), algo)?))
        }
        name => {
            let kind = ControllerKind::parse(name).map_err(|err| format!("{}, qlearn, td3, ddpg", e(err)))?;
            (kind, None)
        }
    };
    Ok(EvalOptions {
        designs,
        controller,
        external,
        preset: Preset::parse(&a.preset).map_err(e)?,
        cases: CaseSet::parse(&a.cases).map_err(e)?,
        deck: Deck::parse(&a.deck).map_err(e)?,
        record: !a.no_replays,
        shard: a.shard.as_deref().map(Shard::parse).transpose()?.unwrap_or(Shard::ALL),
        ..EvalOptions::default()
    })
}

fn print_table(r: &EvalReport) {
    println!("{} on {} cases, {} preset, {:?} deck", r.controller, r.case_set, r.preset, r.deck);
    println!(
        "{:>4} {:>8} {:>7} {:<16} {:>7} {:>7} {:>6} {:>7} {:>5} {:>6} {:>4} {:>8}",
        "case",
        "thesis",
        "strict",
        "why not",
        "td vz",
        "td vx",
        "fuel",
        "cost",
        "steps",
        "x",
        "fb",
        "µs/step"
    );
    let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
    for c in &r.cases {
        let verdict = serde_json::to_value(c.thesis_verdict).ok().and_then(|v| v.as_str().map(String::from));
        let why = c
            .strict_failure
            .and_then(|w| serde_json::to_value(w).ok())
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default();
        println!(
            "{:>4} {:>8} {:>7} {:<16} {:>7} {:>7} {:>6.3} {:>7.3} {:>5} {:>6.2} {:>4} {:>8.1}",
            c.case,
            verdict.unwrap_or_default(),
            if c.strict_landed { "landed" } else { "no" },
            why,
            f(c.touchdown_vz),
            f(c.touchdown_vx),
            c.fuel,
            c.final_cost,
            c.steps,
            c.final_x_m,
            c.fallbacks,
            c.control_us_median
        );
    }
    let s = &r.summary;
    println!(
        "landed: thesis verdict {}/{}, strict {}/{}; fallbacks {}; control time per step median {:.1} µs, p99 {:.1} µs",
        s.thesis_landed,
        s.cases,
        s.strict_landed,
        s.cases,
        s.fallbacks,
        s.control_us_median,
        s.control_us_p99
    );
}

/// The results folder of an evaluation: `OUT/eval-<controller>-<preset>[-shard-<i>-of-<n>]`.
pub fn folder(out: &Path, opts: &EvalOptions) -> PathBuf {
    let shard = match opts.shard {
        Shard::ALL => String::new(),
        s => format!("-shard-{}-of-{}", s.index, s.count),
    };
    out.join(format!("eval-{}-{}{shard}", opts.controller_name(), opts.preset.name()))
}

/// The files of an evaluation's results folder: a replay per case and `eval.json`.
pub fn output(report: &EvalReport, replays: &[Episode]) -> OutputSet {
    let mut files = OutputSet::new();
    for (c, ep) in report.cases.iter().zip(replays) {
        files.add(format!("case-{:02}.json", c.case), ep.to_json());
        files.add(format!("case-{:02}.html", c.case), gnc_rocket::replay::to_html(ep));
    }
    files.add("eval.json", serde_json::to_string_pretty(report).expect("serialisable") + "\n");
    files
}

/// Run `gnc eval`: the exit code (0 evaluated; 1 a case could not run; 2 bad arguments).
pub fn run(a: &EvalArgs) -> i32 {
    let opts = match parse(a) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let n = opts.shard.runs(opts.cases.cases().len()).count();
    if !a.json {
        eprintln!("evaluating {} on {n} cases …", opts.controller_name());
    }
    let (report, replays) = match evaluate(&opts) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return 1;
        }
    };
    if opts.record {
        let dir = folder(&a.out, &opts);
        if let Err(e) = output(&report, &replays).commit(&dir) {
            eprintln!("error: writing results: {e}");
            return 1;
        }
        if !a.json {
            eprintln!("replays and eval.json in {}", dir.display());
        }
    }
    if a.json {
        println!("{}", serde_json::to_string(&report).expect("serialisable"));
    } else {
        print_table(&report);
    }
    0
}
