//! `gnc report DIR`: the HTML report of a results folder of `gnc run` — `DIR/index.html` from
//! a minijinja template, with its figures (plotters SVG through [`gnc::plot`]) in
//! `DIR/report/`. Everything is read from the result files, so `gnc run` and `gnc report`
//! give the same page for the same results; the page links only files inside `DIR` (it works
//! offline, from the file system).

mod data;
mod figures;

pub use data::ReportError;
use data::{Csv, Manifest, input};
use gnc::sim::output::OutputSet;
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Arguments of `gnc report`.
#[derive(Clone, Debug, PartialEq, Eq, clap::Args)]
pub struct ReportArgs {
    /// A results folder written by `gnc run` (holding `suite.json`).
    pub dir: PathBuf,
}

/// Run `gnc report`: the exit code (0 written; 2 the folder is not a complete results folder;
/// 1 the report could not be written).
pub fn run(a: &ReportArgs) -> i32 {
    match build(&a.dir) {
        Ok(p) => {
            println!("wrote {}", p.display());
            0
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                ReportError::Input { .. } => 2,
                ReportError::Write(_) => 1,
            }
        }
    }
}

/// The template, embedded.
const TEMPLATE: &str = include_str!("templates/index.html");

/// A figure on the page: its file (relative to the results folder) and caption.
#[derive(Clone, Debug, Serialize)]
pub(crate) struct Fig {
    pub src: String,
    pub caption: String,
}

/// A link to a result file: its path relative to the results folder and its file name.
#[derive(Clone, Debug, Serialize)]
pub(crate) struct Link {
    pub href: String,
    pub name: String,
}

impl Link {
    pub(crate) fn new(href: String) -> Self {
        let name = href.rsplit('/').next().unwrap_or(&href).to_string();
        Self { href, name }
    }
}

/// One scenario's row.
#[derive(Serialize)]
struct ScenarioRow {
    name: String,
    kind: String,
    seed: Value,
    metrics: Vec<(String, String)>,
    counts: Vec<(String, u64)>,
    measured: Vec<(String, String)>,
    files: Vec<Link>,
}

/// A number for the page: 4 significant digits, or "–".
pub(crate) fn num(v: f64) -> String {
    if !v.is_finite() {
        "–".into()
    } else if v == 0.0 {
        "0".into()
    } else if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        format!("{v:.3e}")
    } else {
        let digits = (3 - v.abs().log10().floor().max(-3.0) as i32).clamp(0, 6) as usize;
        format!("{v:.digits$}")
    }
}

fn scenario_rows(dir: &Path, m: &Manifest) -> Result<Vec<ScenarioRow>, ReportError> {
    let mut rows = Vec::new();
    for name in &m.scenarios {
        let path = dir.join(name).join("summary.json");
        let s: Value = data::json(&path)?;
        let pairs = |k: &str| -> Vec<(String, String)> {
            s[k].as_object()
                .map(|o| o.iter().map(|(k, v)| (k.clone(), v.as_f64().map_or("–".into(), num))).collect())
                .unwrap_or_default()
        };
        rows.push(ScenarioRow {
            name: name.clone(),
            kind: s["kind"].as_str().unwrap_or_default().to_string(),
            seed: s["seed"].clone(),
            metrics: pairs("metrics"),
            counts: s["counts"]
                .as_object()
                .map(|o| o.iter().map(|(k, v)| (k.clone(), v.as_u64().unwrap_or(0))).collect())
                .unwrap_or_default(),
            measured: pairs("measured"),
            files: s["files"]
                .as_array()
                .map(|a| {
                    a.iter().filter_map(Value::as_str).map(|f| Link::new(format!("{name}/{f}"))).collect()
                })
                .unwrap_or_default(),
        });
    }
    Ok(rows)
}

/// Existing figures of a scenario folder, by file name and caption.
fn scenario_figs(dir: &Path, m: &Manifest, name: &str, files: &[(&str, &str)]) -> Vec<Fig> {
    if !m.scenarios.iter().any(|s| s == name) {
        return Vec::new();
    }
    files
        .iter()
        .filter(|(f, _)| dir.join(name).join(f).is_file())
        .map(|(f, c)| Fig { src: format!("{name}/{f}"), caption: (*c).to_string() })
        .collect()
}

/// Build `DIR/report/` and `DIR/index.html` from the results in `dir`; the page's path.
///
/// # Errors
/// [`ReportError::Input`] naming a missing or malformed file (nothing written), or
/// [`ReportError::Write`].
pub fn build(dir: &Path) -> Result<PathBuf, ReportError> {
    let m = data::manifest(dir)?;
    let mut figs = OutputSet::new();
    let scenarios = scenario_rows(dir, &m)?;
    let landing = figures::landing(dir, &m, &mut figs)?;
    let ocp = figures::ocp(dir, &m, &mut figs)?;
    let nmpc = figures::nmpc(dir, &m, &mut figs)?;
    let fig6 = scenario_figs(
        dir,
        &m,
        "tether-retrieval",
        &[
            ("theta.svg", "In-plane libration θ against ωt: truth (multibody) and the CKF's estimate"),
            ("lambda.svg", "Tether length Λ = l/L_ref against ωt"),
            ("tension.svg", "Control tension u against ωt: truth and commanded"),
            ("cpu_time.svg", "CPU time per sample of the NMPC update (measured on this machine)"),
        ],
    );
    let estimation = scenario_figs(
        dir,
        &m,
        "tether-estimation",
        &[
            ("theta_error.svg", "In-plane libration θ: estimation error and ±3σ of the CKF"),
            ("phi_error.svg", "Out-of-plane libration φ: error and ±3σ"),
            ("length_error.svg", "Tether length: error and ±3σ"),
            ("length_rate_error.svg", "Tether length rate: error and ±3σ"),
            ("theta.svg", "θ: truth and estimate"),
            ("length.svg", "Tether length: truth and estimate"),
        ],
    );
    let retrieval_metrics = scenarios.iter().find(|s| s.name == "tether-retrieval").map(|s| &s.metrics);
    let mut env = minijinja::Environment::new();
    env.add_template("index.html", TEMPLATE).map_err(|e| ReportError::Write(format!("template: {e}")))?;
    let html = env
        .get_template("index.html")
        .and_then(|t| {
            t.render(minijinja::context! {
                seed => m.seed,
                preset => m.preset,
                total_wall_s => num(m.measured.total_wall_s),
                wall_s => m.measured.wall_s.iter().map(|(k, v)| (k.clone(), num(*v))).collect::<Vec<_>>(),
                measured_files => m.measured_files,
                scenarios => scenarios,
                landing => landing,
                ocp => ocp,
                nmpc => nmpc,
                fig6 => fig6,
                retrieval_metrics => retrieval_metrics,
                estimation => estimation,
                replays => m.replays,
            })
        })
        .map_err(|e| ReportError::Write(format!("template: {e}")))?;
    figs.commit(&dir.join("report")).map_err(|e| ReportError::Write(e.to_string()))?;
    let index = dir.join("index.html");
    gnc::sim::output::write_atomic(&index, html.as_bytes()).map_err(|e| ReportError::Write(e.to_string()))?;
    Ok(index)
}

/// Read a CSV of the results folder (path relative to it).
pub(crate) fn csv(dir: &Path, rel: &str) -> Result<(Csv, PathBuf), ReportError> {
    let p = dir.join(rel);
    Csv::read(&p).map(|c| (c, p))
}

/// A plot error as a write error of its figure.
pub(crate) fn plot_err(e: gnc::plot::PlotError) -> ReportError {
    ReportError::Write(e.to_string())
}

/// The JSON value at `key`, or an input error naming `path`.
pub(crate) fn field<'a>(v: &'a Value, key: &str, path: &Path) -> Result<&'a Value, ReportError> {
    v.get(key).ok_or_else(|| input(path, format!("no field `{key}`")))
}

#[cfg(test)]
mod tests {
    use super::num;

    #[test]
    fn numbers_have_four_significant_digits() {
        assert_eq!(num(1.23456), "1.235");
        assert_eq!(num(123.456), "123.5");
        assert_eq!(num(0.0123456), "0.01235");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(2.5e-5), "2.500e-5");
        assert_eq!(num(f64::NAN), "–");
    }
}
