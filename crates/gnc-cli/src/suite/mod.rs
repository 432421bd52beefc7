//! `gnc run` with no argument: the built-in benchmark suite, its results and its report.
//!
//! The jobs, in order:
//! 1. every built-in scenario (`gnc scenarios`), as `gnc run NAME` runs it, into `OUT/<name>/`
//!    — with one change: the tether retrieval's measured compute delay becomes the fixed
//!    delay of the Monte Carlo campaigns (`McSettings::delay_s`), so the suite reproduces bit
//!    for bit (the change is written at the top of its `input.toml`);
//! 2. the optimal-control benchmark ([`ocp`]) into `OUT/ocp/`;
//! 3. the landing comparison ([`landing`]) into `OUT/landing/<controller>/`, and one replay
//!    page per case with every controller's run (`OUT/replays/case-NN.html`);
//! 4. the report, `OUT/index.html` with its figures in `OUT/report/` ([`crate::report`]).
//!
//! `OUT/suite.json` lists what was run and where. Every result file is the same byte for
//! byte in two runs with the same seed, except the measured times: the files listed in
//! `measured_files` and the values under the JSON key `measured`. The report (`index.html`,
//! `report/`) shows measured times too; `gnc report OUT` rebuilds it from the results.

pub mod landing;
pub mod ocp;

use crate::scenario::{self, Kind, Scenario};
use gnc::sim::output::OutputSet;
use gnc_rocket::params::Preset;
use gnc_tether::retrieval_loop::DelayModel;
use gnc_tether::retrieval_mc::McSettings;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The options of the suite (the flags of `gnc run`).
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteOptions {
    /// Results folder.
    pub out: PathBuf,
    /// Override every scenario's seed (the landing cases and the OCP benchmark draw nothing).
    pub seed: Option<u64>,
    /// Skip scenarios whose folder holds a complete run of the same input.
    pub resume: bool,
    /// Rocket world preset of the rocket scenarios and the landing comparison (default thesis).
    pub preset: Option<Preset>,
    /// No progress bars and no table.
    pub quiet: bool,
    /// One JSON summary object on stdout instead of the table.
    pub json: bool,
}

/// Format version of `suite.json`.
pub const FORMAT: u32 = 1;

/// The suite's scenarios: the built-ins with the suite's changes (preset override, fixed delay).
///
/// # Errors
/// A built-in that does not parse (a build defect).
pub fn scenarios(preset: Option<Preset>) -> Result<Vec<Scenario>, String> {
    let mut v = Vec::new();
    for (f, text) in scenario::BUILTIN {
        let mut s = scenario::parse(&format!("<built-in {f}>"), text).map_err(|e| e.to_string())?;
        if let Some(p) = preset
            && s.kind.set_preset(p)
        {
            s.text = format!("# preset override: {}\n{}", p.name(), s.text);
        }
        if let Kind::TetherRetrieval(r) = &mut s.kind
            && r.compute_delay == DelayModel::Measured
        {
            let delay_s = McSettings::new(1, 0).delay_s;
            r.compute_delay = DelayModel::Fixed { delay_s };
            s.text = format!(
                "# gnc run suite: compute_delay = {{ kind = \"fixed\", delay_s = {delay_s} }} instead of the measured delay, for reproducible results\n{}",
                s.text
            );
        }
        v.push(s);
    }
    Ok(v)
}

/// A progress bar on stderr (hidden when quiet).
fn bar(quiet: bool, len: u64, prefix: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    let style = ProgressStyle::with_template("{prefix:>22} [{bar:28}] {pos:>2}/{len:2} {elapsed:>4} {msg}")
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_prefix(prefix.to_string());
    pb.enable_steady_tick(Duration::from_millis(200));
    pb
}

/// One line per finished job on stderr (kept when the bars are redrawn).
fn done(pb: &ProgressBar, msg: String) {
    pb.finish_with_message(msg);
}

/// Run the suite: the exit code (0 done; 1 a job failed or the results could not be written;
/// the report is still written for the jobs that finished).
pub fn run(o: &SuiteOptions) -> i32 {
    let quiet = o.quiet || o.json;
    let t_all = Instant::now();
    let scenarios = match scenarios(o.preset) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return 2;
        }
    };
    let mut failed = false;
    let mut wall = serde_json::Map::new();
    let mut measured_files: Vec<String> = Vec::new();
    let mut summaries = serde_json::Map::new();
    let mut scenario_names = Vec::new();
    // 1. The scenarios.
    for s in &scenarios {
        let seed = o.seed.unwrap_or(s.seed);
        let dir = o.out.join(&s.name);
        let pb = bar(quiet, 1, &s.name);
        pb.set_message(s.kind.name());
        let t0 = Instant::now();
        let summary = match (o.resume, s.previous_run(&dir, seed)) {
            (true, Some(prev)) => {
                done(&pb, "unchanged since the last run (--resume)".into());
                Some(prev)
            }
            _ => match s.execute(seed, &dir) {
                Ok(sum) => {
                    pb.inc(1);
                    done(&pb, format!("{:.1} s", t0.elapsed().as_secs_f64()));
                    Some(serde_json::to_value(&sum).expect("serialisable"))
                }
                Err(e) => {
                    pb.abandon_with_message("failed");
                    eprintln!("error: {e}");
                    failed = true;
                    None
                }
            },
        };
        if let Some(sum) = summary {
            if let Some(files) = sum.get("measured_files").and_then(Value::as_array) {
                measured_files
                    .extend(files.iter().filter_map(Value::as_str).map(|f| format!("{}/{f}", s.name)));
            }
            wall.insert(s.name.clone(), json!(t0.elapsed().as_secs_f64()));
            scenario_names.push(s.name.clone());
            summaries.insert(s.name.clone(), sum);
        }
    }
    // 2. The OCP benchmark.
    let t0 = Instant::now();
    let pb = bar(quiet, 7, "ocp benchmark");
    let ocp = match ocp::run(&|name| {
        pb.set_message(name.to_string());
        pb.inc(1);
    })
    .and_then(|(run, files)| commit(&files, &o.out.join("ocp")).map(|()| run))
    {
        Ok(run) => {
            let conv = run.cases.iter().filter(|c| c.status == "converged").count();
            done(&pb, format!("{conv}/{} converged, {:.1} s", run.cases.len(), t0.elapsed().as_secs_f64()));
            measured_files.push("ocp/solve_ms.csv".into());
            wall.insert("ocp".into(), json!(t0.elapsed().as_secs_f64()));
            Some(run)
        }
        Err(e) => {
            pb.abandon_with_message("failed");
            eprintln!("error: {e}");
            failed = true;
            None
        }
    };
    // 3. The landing comparison.
    let preset = o.preset.unwrap_or(Preset::Thesis);
    let mut landing = Vec::new();
    for ctl in landing::controllers() {
        let t0 = Instant::now();
        let pb = bar(quiet, 24, &format!("landing {ctl}"));
        let dir = o.out.join("landing").join(&ctl);
        match landing::run(&ctl, preset, &|| pb.inc(1))
            .and_then(|(run, files)| commit(&files, &dir).map(|()| run))
        {
            Ok(run) => {
                let s = &run.report.summary;
                done(
                    &pb,
                    format!(
                        "landed {}/{} (thesis), {}/{} (strict), {:.1} s",
                        s.thesis_landed,
                        s.cases,
                        s.strict_landed,
                        s.cases,
                        t0.elapsed().as_secs_f64()
                    ),
                );
                measured_files.extend(landing::MEASURED_FILES.iter().map(|f| format!("landing/{ctl}/{f}")));
                wall.insert(format!("landing/{ctl}"), json!(t0.elapsed().as_secs_f64()));
                landing.push((ctl, run));
            }
            Err(e) => {
                pb.abandon_with_message("failed");
                eprintln!("error: {e}");
                failed = true;
            }
        }
    }
    // The replay pages: one per case, every controller's run of it.
    let t0 = Instant::now();
    if !landing.is_empty() {
        let mut pages = OutputSet::new();
        let n = landing[0].1.replays.len();
        for k in 0..n {
            let runs: Vec<(&str, &gnc_rocket::replay::Episode)> =
                landing.iter().filter_map(|(c, r)| r.replays.get(k).map(|e| (c.as_str(), e))).collect();
            pages.add(format!("case-{:02}.html", k + 1), gnc_rocket::replay::to_html_runs(&runs));
        }
        if let Err(e) = commit(&pages, &o.out.join("replays")) {
            eprintln!("error: {e}");
            failed = true;
        }
    }
    wall.insert("replays".into(), json!(t0.elapsed().as_secs_f64()));
    let landing_names: Vec<&str> = landing.iter().map(|(c, _)| c.as_str()).collect();
    let manifest = json!({
        "format": FORMAT,
        "seed": o.seed,
        "preset": preset.name(),
        "scenarios": scenario_names,
        "ocp": ocp.as_ref().map(|_| "ocp"),
        "landing": landing_names,
        "replays": if landing.is_empty() { Value::Null } else { json!("replays") },
        "measured_files": measured_files,
        "measured": { "wall_s": wall, "total_wall_s": t_all.elapsed().as_secs_f64() },
    });
    let write = gnc::sim::output::write_atomic(
        &o.out.join("suite.json"),
        (serde_json::to_string_pretty(&manifest).expect("serialisable") + "\n").as_bytes(),
    );
    if let Err(e) = write {
        eprintln!("error: {e}");
        return 1;
    }
    // 4. The report.
    let index = match crate::report::build(&o.out) {
        Ok(p) => Some(p),
        Err(e) => {
            eprintln!("error: report: {e}");
            failed = true;
            None
        }
    };
    let total = t_all.elapsed().as_secs_f64();
    if o.json {
        let landing_json: serde_json::Map<String, Value> = landing
            .iter()
            .map(|(c, r)| (c.clone(), serde_json::to_value(&r.report.summary).expect("serialisable")))
            .collect();
        let obj = json!({
            "out": o.out.display().to_string(),
            "index": index.as_ref().map(|p| p.display().to_string()),
            "ok": !failed,
            "scenarios": summaries,
            "ocp": ocp.as_ref().map(|r| &r.cases),
            "landing": landing_json,
            "measured": { "total_wall_s": total, "wall_s": manifest["measured"]["wall_s"] },
        });
        println!("{obj}");
    } else if !o.quiet {
        print_table(&landing, ocp.as_ref(), &summaries, total, index.as_deref());
    }
    i32::from(failed)
}

fn commit(files: &OutputSet, dir: &Path) -> Result<(), String> {
    files.commit(dir).map_err(|e| format!("writing results: {e}"))
}

fn print_table(
    landing: &[(String, gnc_rocket::eval::EvalRun)],
    ocp: Option<&ocp::OcpRun>,
    summaries: &serde_json::Map<String, Value>,
    total: f64,
    index: Option<&Path>,
) {
    println!("scenarios:");
    for (name, s) in summaries {
        let metrics = s["metrics"].as_object().map(|m| m.len()).unwrap_or(0);
        println!("  {name:<22} {:<18} {metrics} metrics in summary.json", s["kind"].as_str().unwrap_or(""));
    }
    if let Some(run) = ocp {
        println!("optimal control (LGL + SQP), median of {} solves:", ocp::REPEATS);
        for (c, ms) in run.cases.iter().zip(&run.solve_ms) {
            let mut v = ms.clone();
            v.sort_by(f64::total_cmp);
            println!(
                "  {:<22} {:<10} J = {:.6e}  {:>3} it  {:>8.3} ms",
                c.name,
                c.status,
                c.cost,
                c.iterations,
                v[v.len() / 2]
            );
        }
    }
    println!("landing, {} cases each:", landing.first().map_or(0, |(_, r)| r.report.cases.len()));
    println!(
        "  {:<11} {:>7} {:>7} {:>9} {:>9} {:>8} {:>8} {:>10}",
        "controller", "thesis", "strict", "|vz| m/s", "|vx| m/s", "fuel kg", "cost", "µs/step"
    );
    for (c, r) in landing {
        let rows = &r.report.cases;
        let mean = |f: &dyn Fn(&gnc_rocket::eval::CaseResult) -> Option<f64>| {
            let v: Vec<f64> = rows.iter().filter_map(f).collect();
            if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
        };
        let s = &r.report.summary;
        println!(
            "  {c:<11} {:>7} {:>7} {:>9.2} {:>9.2} {:>8.2} {:>8.2} {:>10.1}",
            format!("{}/{}", s.thesis_landed, s.cases),
            format!("{}/{}", s.strict_landed, s.cases),
            mean(&|x| x.touchdown_vz.map(f64::abs)),
            mean(&|x| x.touchdown_vx.map(f64::abs)),
            mean(&|x| Some(x.fuel)),
            mean(&|x| Some(x.final_cost)),
            s.control_us_median
        );
    }
    println!("suite wall time {total:.1} s");
    if let Some(p) = index {
        println!("report: {}", p.display());
    }
}
