//! `gnc merge DIR... [--out DIR]`: combine the shards of one campaign into the files the
//! unsharded run writes. Every shard must be given once; nothing is written on an error.
//!
//! * Tether Monte Carlo shard folders (written by `gnc run SCENARIO --monte-carlo N --shard i/n`):
//!   their `campaign.json` and `input.toml` must agree; the merged files are the unsharded
//!   run's, byte for byte.
//! * Landing evaluation shards (`gnc eval --shard i/n`): their folders (with `eval.json` and the
//!   replays) or their `--json` output files; controller, preset, case set and deck must agree.
//!   The merged `eval.json` is the unsharded run's, case by case, apart from the measured
//!   compute times of its summary: those are quantiles over every step of every case, which the
//!   shards do not keep, so the merged median is the median of the cases' medians and the
//!   merged p99 the largest of the shards' p99s. The replays are carried over.

use crate::cmd_montecarlo::{self, Campaign};
use gnc_rocket::eval::{CaseSet, EvalReport, EvalSummary};
use gnc_rocket::verdict::ThesisVerdict;
use gnc_tether::retrieval_mc::{self, Shard};
use std::path::{Path, PathBuf};

/// Arguments of `gnc merge`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct MergeArgs {
    /// Shard folders (`…/monte-carlo-shard-<i>-of-<n>`, `…/eval-<controller>-<preset>-shard-<i>-of-<n>`)
    /// or the `--json` output files of `gnc eval --shard`.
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

/// Combine the reports of every shard of one evaluation, each with a label for the errors
/// (e.g. its file), into the unsharded report (cases in case order; the summary's compute times
/// as the module doc says).
///
/// # Errors
/// Reports of different evaluations, a report that is not of a shard, a shard given twice or
/// missing, or a shard without the cases it should hold.
pub fn merge_eval_reports(reports: Vec<(String, EvalReport)>) -> Result<EvalReport, String> {
    let (l0, first) = reports.first().ok_or("no shard reports given")?;
    let key = |r: &EvalReport| (r.controller.clone(), r.preset.clone(), r.case_set.clone(), r.deck);
    let k0 = key(first);
    let count = first.shard.ok_or_else(|| format!("{l0}: not of a shard (no `shard` field)"))?.count;
    let total = CaseSet::parse(&first.case_set).map_err(|e| format!("{l0}: {e}"))?.cases().len();
    let mut by_index: Vec<Option<&EvalReport>> = vec![None; count];
    for (l, r) in &reports {
        if key(r) != k0 {
            return Err(format!(
                "{l}: another evaluation than {l0} ({} {} {})",
                r.controller, r.preset, r.case_set
            ));
        }
        let s = r.shard.ok_or_else(|| format!("{l}: not of a shard (no `shard` field)"))?;
        if s.count != count {
            return Err(format!("{l}: shard of {} but {l0} is of {count}", s.count));
        }
        if by_index[s.index].replace(r).is_some() {
            return Err(format!("{l}: shard {}/{count} given twice", s.index));
        }
        let want = s.runs(total).count();
        if r.cases.len() != want {
            return Err(format!(
                "{l}: shard {}/{count} has {} cases, expected {want}",
                s.index,
                r.cases.len()
            ));
        }
    }
    let missing: Vec<String> =
        (0..count).filter(|i| by_index[*i].is_none()).map(|i| format!("{i}/{count}")).collect();
    if !missing.is_empty() {
        return Err(format!("shards missing: {}", missing.join(", ")));
    }
    let shards: Vec<&EvalReport> = by_index.into_iter().flatten().collect();
    let cases: Vec<_> = (0..total).map(|k| shards[k % count].cases[k / count].clone()).collect();
    let mut medians: Vec<f64> = cases.iter().map(|c| c.control_us_median).collect();
    medians.sort_by(f64::total_cmp);
    let summary = EvalSummary {
        cases: cases.len(),
        thesis_landed: cases.iter().filter(|c| c.thesis_verdict == ThesisVerdict::Landed).count(),
        strict_landed: cases.iter().filter(|c| c.strict_landed).count(),
        fallbacks: cases.iter().map(|c| c.fallbacks).sum(),
        control_us_median: medians[(medians.len() - 1) / 2],
        control_us_p99: shards.iter().map(|r| r.summary.control_us_p99).fold(0.0, f64::max),
    };
    Ok(EvalReport { cases, summary, shard: None, ..first.clone() })
}

/// A landing shard: a folder holding `eval.json`, or a `--json` file.
fn is_landing(p: &Path) -> bool {
    p.is_file() || p.join("eval.json").is_file()
}

fn merge_landing(args: &MergeArgs) -> Result<PathBuf, String> {
    let mut reports = Vec::new();
    for p in &args.dirs {
        let file = if p.is_dir() { p.join("eval.json") } else { p.clone() };
        let text = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        let r: EvalReport = serde_json::from_str(&text)
            .map_err(|e| format!("{}: {e} (not a gnc eval report?)", file.display()))?;
        reports.push((p.display().to_string(), r));
    }
    let merged = merge_eval_reports(reports)?;
    let out = match &args.out {
        Some(o) => o.clone(),
        None => args.dirs[0]
            .parent()
            .unwrap_or(Path::new("."))
            .join(format!("eval-{}-{}", merged.controller, merged.preset)),
    };
    let mut files = gnc::sim::output::OutputSet::new();
    // The replays of folder shards, carried over.
    for p in args.dirs.iter().filter(|p| p.is_dir()) {
        for c in &merged.cases {
            for ext in ["json", "html"] {
                let name = format!("case-{:02}.{ext}", c.case);
                if let Ok(body) = std::fs::read_to_string(p.join(&name)) {
                    files.add(name, body);
                }
            }
        }
    }
    files.add("eval.json", serde_json::to_string_pretty(&merged).expect("serialisable") + "\n");
    files.commit(&out).map_err(|e| format!("writing results: {e}"))?;
    let s = &merged.summary;
    println!(
        "{} on {}: thesis verdict {}/{} landed, strict {}/{} → {}",
        merged.controller,
        merged.case_set,
        s.thesis_landed,
        s.cases,
        s.strict_landed,
        s.cases,
        out.display()
    );
    Ok(out)
}

/// Run `gnc merge`: the exit code (0 success, 2 bad or inconsistent shard folders).
pub fn run(args: &MergeArgs) -> i32 {
    let all_landing = args.dirs.iter().all(|p| is_landing(p));
    if !all_landing && args.dirs.iter().any(|p| is_landing(p)) {
        eprintln!("error: landing evaluation shards and Monte Carlo shard folders mixed");
        return 2;
    }
    match if all_landing { merge_landing(args) } else { merge(args) } {
        Ok(_) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            2
        }
    }
}
