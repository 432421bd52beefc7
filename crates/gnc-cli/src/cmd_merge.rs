//! `gnc merge DIR... [--out DIR]`: combine the shard folders of one Monte Carlo campaign
//! (written by `gnc run SCENARIO --monte-carlo N --shard i/n`) into the files the unsharded run
//! writes, byte for byte. Every shard of the campaign must be given once; their
//! `campaign.json` and `input.toml` must agree. Nothing is written on an error.

use crate::cmd_montecarlo::{self, Campaign};
use gnc_tether::retrieval_mc::{self, Shard};
use std::path::{Path, PathBuf};

/// Arguments of `gnc merge`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct MergeArgs {
    /// Shard folders (`…/monte-carlo-shard-<i>-of-<n>`).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder [default: `monte-carlo` beside the first shard folder, where the unsharded
    /// run writes].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn read(dir: &Path, name: &str) -> Result<String, String> {
    let p = dir.join(name);
    std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))
}

fn merge(args: &MergeArgs) -> Result<PathBuf, String> {
    let (mut campaign, mut text, mut count): (Option<Campaign>, Option<String>, Option<usize>) =
        (None, None, None);
    let (mut seen, mut rows) = (Vec::new(), Vec::new());
    for dir in &args.dirs {
        let c: Campaign = serde_json::from_str(&read(dir, "campaign.json")?)
            .map_err(|e| format!("{}: {e}", dir.join("campaign.json").display()))?;
        let s: Shard = serde_json::from_str(&read(dir, "shard.json")?)
            .map_err(|e| format!("{}: {e} (not a shard folder?)", dir.join("shard.json").display()))?;
        let t = read(dir, "input.toml")?;
        if campaign.as_ref().is_some_and(|c0| *c0 != c) || text.as_ref().is_some_and(|t0| *t0 != t) {
            return Err(format!("{}: another campaign than {}", dir.display(), args.dirs[0].display()));
        }
        if count.is_some_and(|n| n != s.count) {
            return Err(format!(
                "{}: shard of {} but the first is of {}",
                dir.display(),
                s.count,
                count.unwrap_or(0)
            ));
        }
        if seen.contains(&s.index) {
            return Err(format!("{}: shard {}/{} given twice", dir.display(), s.index, s.count));
        }
        let r = retrieval_mc::parse_rows_csv(&read(dir, "runs.csv")?)
            .map_err(|e| format!("{}: {e}", dir.join("runs.csv").display()))?;
        if let Some(bad) = r.iter().find(|row| row.run % s.count != s.index) {
            return Err(format!(
                "{}: run {} does not belong to shard {}/{}",
                dir.display(),
                bad.run,
                s.index,
                s.count
            ));
        }
        seen.push(s.index);
        rows.push(r);
        (campaign, text, count) = (Some(c), Some(t), Some(s.count));
    }
    let (Some(campaign), Some(text), Some(count)) = (campaign, text, count) else {
        return Err("no shard folders given".into());
    };
    if seen.len() != count {
        let missing: Vec<String> =
            (0..count).filter(|i| !seen.contains(i)).map(|i| format!("{i}/{count}")).collect();
        return Err(format!("shards missing: {}", missing.join(", ")));
    }
    let all = retrieval_mc::merge(rows, campaign.runs)?;
    let out = match &args.out {
        Some(o) => o.clone(),
        None => args.dirs[0].parent().unwrap_or(Path::new(".")).join("monte-carlo"),
    };
    cmd_montecarlo::output(&campaign, &text, &all, None)
        .commit(&out)
        .map_err(|e| format!("writing results: {e}"))?;
    cmd_montecarlo::print_summary(&retrieval_mc::summarize(&all), &out);
    Ok(out)
}

/// Run `gnc merge`: the exit code (0 success, 2 bad or inconsistent shard folders).
pub fn run(args: &MergeArgs) -> i32 {
    match merge(args) {
        Ok(_) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}
