//! The report's sections that need figures: the landing comparison (table, x–z trajectories,
//! control-time histograms), the OCP benchmark and the NMPC update times.

use super::data::{Manifest, input, json};
use super::{Fig, Link, ReportError, csv, field, num, plot_err};
use gnc::plot::{Histogram, LinePlot, Series};
use gnc::sim::output::OutputSet;
use serde::Serialize;
use serde_json::Value;
use std::path::Path;

/// Figure size, px.
const W: u32 = 720;
const H: u32 = 380;

/// One controller's row of the comparison table.
#[derive(Serialize)]
pub(crate) struct ControllerRow {
    name: String,
    cases: usize,
    thesis: usize,
    strict: usize,
    mean_abs_vz: String,
    max_abs_vz: String,
    mean_abs_vx: String,
    fuel: String,
    cost: String,
    fallbacks: u64,
    us_median: String,
    us_p99: String,
    files: Vec<Link>,
}

/// One case under one controller.
#[derive(Serialize)]
pub(crate) struct Cell {
    thesis: bool,
    strict: bool,
    why: String,
    vz: String,
    link: String,
}

/// One case's row: a cell per controller.
#[derive(Serialize)]
pub(crate) struct CaseRow {
    case: u32,
    cells: Vec<Cell>,
}

/// The landing section.
#[derive(Serialize)]
pub(crate) struct Landing {
    controllers: Vec<ControllerRow>,
    cases: Vec<CaseRow>,
    case_set: String,
    preset: String,
    xz: Vec<Fig>,
    control_hist: Vec<Fig>,
}

fn mean(v: &[f64]) -> f64 {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if f.is_empty() { f64::NAN } else { f.iter().sum::<f64>() / f.len() as f64 }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().copied().filter(|x| x.is_finite()).map(f64::abs).fold(f64::NAN, f64::max)
}

fn abs(v: Vec<f64>) -> Vec<f64> {
    v.into_iter().map(f64::abs).collect()
}

pub(crate) fn landing(
    dir: &Path,
    m: &Manifest,
    figs: &mut OutputSet,
) -> Result<Option<Landing>, ReportError> {
    if m.landing.is_empty() {
        return Ok(None);
    }
    let mut controllers = Vec::new();
    let mut columns: Vec<Vec<Cell>> = Vec::new();
    let (mut xz, mut control_hist) = (Vec::new(), Vec::new());
    let mut case_ids: Vec<u32> = Vec::new();
    let mut case_set = String::new();
    for name in &m.landing {
        let base = format!("landing/{name}");
        let epath = dir.join(&base).join("eval.json");
        let eval: Value = json(&epath)?;
        case_set = field(&eval, "case_set", &epath)?.as_str().unwrap_or_default().to_string();
        let (cases, cpath) = csv(dir, &format!("{base}/cases.csv"))?;
        let col = |n: &str| cases.column(n, &cpath);
        let (ids, thesis, strict) = (col("case")?, col("thesis_landed")?, col("strict_landed")?);
        let (vz, vx) = (col("touchdown_vz_m_s")?, col("touchdown_vx_m_s")?);
        let (fuel, cost, fb) = (col("fuel_kg")?, col("final_cost")?, col("fallbacks")?);
        let measured = field(&eval, "measured", &epath)?;
        let us = |k: &str| measured.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
        let why: Vec<String> = field(&eval, "cases", &epath)?
            .as_array()
            .map(|a| a.iter().map(|c| c["strict_failure"].as_str().unwrap_or("").replace('_', " ")).collect())
            .unwrap_or_default();
        controllers.push(ControllerRow {
            name: name.clone(),
            cases: ids.len(),
            thesis: thesis.iter().filter(|v| **v == 1.0).count(),
            strict: strict.iter().filter(|v| **v == 1.0).count(),
            mean_abs_vz: num(mean(&abs(vz.clone()))),
            max_abs_vz: num(max_abs(&vz)),
            mean_abs_vx: num(mean(&abs(vx))),
            fuel: num(mean(&fuel)),
            cost: num(mean(&cost)),
            fallbacks: fb.iter().sum::<f64>() as u64,
            us_median: num(us("control_us_median")),
            us_p99: num(us("control_us_p99")),
            files: ["eval.json", "cases.csv", "trajectories.csv", "control_us.csv"]
                .iter()
                .map(|f| Link::new(format!("{base}/{f}")))
                .collect(),
        });
        case_ids = ids.iter().map(|c| *c as u32).collect();
        columns.push(
            (0..ids.len())
                .map(|i| Cell {
                    thesis: thesis[i] == 1.0,
                    strict: strict[i] == 1.0,
                    why: why.get(i).cloned().unwrap_or_default(),
                    vz: num(vz[i]),
                    link: format!("replays/case-{:02}.html#{name}", ids[i] as u32),
                })
                .collect(),
        );
        // x–z trajectories of every case, the deck as a thick line.
        let (traj, tpath) = csv(dir, &format!("{base}/trajectories.csv"))?;
        let (tc, x, z) =
            (traj.column("case", &tpath)?, traj.column("x_m", &tpath)?, traj.column("z_m", &tpath)?);
        let mut plot = LinePlot::new(format!("{name}: body base x–z, all cases"), "x (m)", "z (m)");
        let mut start = 0;
        while start < tc.len() {
            let end = (start..tc.len()).find(|&k| tc[k] != tc[start]).unwrap_or(tc.len());
            plot = plot
                .series(Series::new("", x[start..end].to_vec(), z[start..end].to_vec()).color(0).width(1));
            start = end;
        }
        if let (Some(d), Some(w)) = (eval.get("deck_m"), eval.get("world_m")) {
            let g = |v: &Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
            plot = plot
                .series(
                    Series::new("deck", vec![g(d, "x0"), g(d, "x1")], vec![g(d, "z"), g(d, "z")])
                        .color(5)
                        .width(4),
                )
                .x_range(0.0, g(w, "width"))
                .y_range(0.0, g(w, "height"));
        }
        let file = format!("xz_{name}.svg");
        figs.add(&file, plot.to_svg(W, H).map_err(plot_err)?);
        xz.push(Fig {
            src: format!("report/{file}"),
            caption: format!("{name}: trajectories of the {} cases", ids.len()),
        });
        let (ct, ctpath) = csv(dir, &format!("{base}/control_us.csv"))?;
        let file = format!("control_us_{name}.svg");
        let hist = Histogram::new(format!("{name}: compute time per control step"), "µs (measured)", 40)
            .data(name.as_str(), ct.column("control_us", &ctpath)?)
            .clip_quantile(0.995);
        figs.add(&file, hist.to_svg(W, H).map_err(plot_err)?);
        control_hist.push(Fig {
            src: format!("report/{file}"),
            caption: format!("{name}: controller compute time per step in flight"),
        });
    }
    let cases = case_ids
        .iter()
        .enumerate()
        .map(|(i, c)| CaseRow {
            case: *c,
            cells: columns.iter_mut().map(|col| std::mem::replace(&mut col[i], Cell::empty())).collect(),
        })
        .collect();
    Ok(Some(Landing { controllers, cases, case_set, preset: m.preset.clone(), xz, control_hist }))
}

impl Cell {
    fn empty() -> Self {
        Self { thesis: false, strict: false, why: String::new(), vz: String::new(), link: String::new() }
    }
}

/// One OCP case's row.
#[derive(Serialize)]
pub(crate) struct OcpRow {
    name: String,
    status: String,
    cost: String,
    iterations: u64,
    kkt: String,
    max_abs_u: String,
    ms_median: String,
}

/// The OCP section.
#[derive(Serialize)]
pub(crate) struct Ocp {
    rows: Vec<OcpRow>,
    repeats: u64,
    hist: Vec<Fig>,
    files: Vec<Link>,
}

pub(crate) fn ocp(dir: &Path, m: &Manifest, figs: &mut OutputSet) -> Result<Option<Ocp>, ReportError> {
    let Some(base) = &m.ocp else { return Ok(None) };
    let rpath = dir.join(base).join("results.json");
    let r: Value = json(&rpath)?;
    let cases =
        field(&r, "cases", &rpath)?.as_array().ok_or_else(|| input(&rpath, "`cases` is not a list"))?;
    let medians = &r["measured"]["solve_ms_median"];
    let (times, tpath) = csv(dir, &format!("{base}/solve_ms.csv"))?;
    let (tc, tms) = (times.column("case", &tpath)?, times.column("solve_ms", &tpath)?);
    let mut rows = Vec::new();
    let mut by_problem: Vec<(String, Histogram)> = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let name = c["name"].as_str().unwrap_or_default().to_string();
        let f = |key: &str| num(c[key].as_f64().unwrap_or(f64::NAN));
        rows.push(OcpRow {
            name: name.clone(),
            status: c["status"].as_str().unwrap_or_default().to_string(),
            cost: f("cost"),
            iterations: c["iterations"].as_u64().unwrap_or(0),
            kkt: f("kkt"),
            max_abs_u: f("max_abs_u"),
            ms_median: num(medians[&name].as_f64().unwrap_or(f64::NAN)),
        });
        let problem = c["problem"].as_str().unwrap_or_default().to_string();
        let sample: Vec<f64> =
            tc.iter().zip(&tms).filter(|(i, _)| **i == k as f64).map(|(_, v)| *v).collect();
        let idx = match by_problem.iter().position(|(p, _)| *p == problem) {
            Some(i) => i,
            None => {
                let h = Histogram::new(format!("{problem}: solve time per OCP solve"), "ms (measured)", 40);
                by_problem.push((problem.clone(), h));
                by_problem.len() - 1
            }
        };
        let h = std::mem::take(&mut by_problem[idx].1);
        by_problem[idx].1 = h.data(name, sample);
    }
    let mut hist = Vec::new();
    for (problem, h) in by_problem {
        let file = format!("ocp_solve_ms_{problem}.svg");
        figs.add(&file, h.to_svg(W, H).map_err(plot_err)?);
        hist.push(Fig {
            src: format!("report/{file}"),
            caption: format!("{problem}: solve times of each case"),
        });
    }
    let mut files =
        vec![Link::new(format!("{base}/results.json")), Link::new(format!("{base}/solve_ms.csv"))];
    files.extend(rows.iter().map(|r| Link::new(format!("{base}/{}.csv", r.name))));
    Ok(Some(Ocp { rows, repeats: r["repeats"].as_u64().unwrap_or(0), hist, files }))
}

pub(crate) fn nmpc(dir: &Path, m: &Manifest, figs: &mut OutputSet) -> Result<Vec<Fig>, ReportError> {
    if !m.scenarios.iter().any(|s| s == "tether-retrieval") {
        return Ok(Vec::new());
    }
    let (t, p) = csv(dir, "tether-retrieval/solve_times.csv")?;
    let h = Histogram::new("Fig. 6 loop: NMPC update time per sample", "ms (measured)", 50)
        .data("update (wall)", t.column("update_ms", &p)?)
        .clip_quantile(0.995);
    figs.add("nmpc_update_ms.svg", h.to_svg(W, H).map_err(plot_err)?);
    Ok(vec![Fig {
        src: "report/nmpc_update_ms.svg".into(),
        caption: "Distribution of the NMPC update times of the Fig. 6 loop".into(),
    }])
}
