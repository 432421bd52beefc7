//! The suite's landing comparison: every landing controller available — the designed PID,
//! the thesis's PID, LQR, linear MPC and the shipped learned policies (Q-learning, TD3) — on
//! the thesis's 24 cases, same world, same step cap, same verdicts.
//!
//! Files in `landing/<controller>/`: `eval.json` (the `gnc eval --json` object with the
//! measured control times moved into a `measured` object, and the deck's extent for the
//! plots), `cases.csv` (one row per case), `trajectories.csv` (per case and step: t, body
//! base x and z, angle, main and side force, fuel) and `control_us.csv` (measured: the
//! controller's compute time of every step in flight). The replays of the cases go into the
//! suite's per-case replay pages (`replays/case-NN.html`).

use gnc::sim::output::{OutputSet, TimeSeries};
use gnc_rocket::controllers::ControllerKind;
use gnc_rocket::eval::{EvalOptions, EvalRun, evaluate_each};
use gnc_rocket::params::Preset;
use gnc_rocket::replay::Episode;
use gnc_rocket::verdict::ThesisVerdict;

/// The controllers compared, in table order.
pub fn controllers() -> Vec<String> {
    let mut v: Vec<String> = ControllerKind::ALL.iter().map(|k| k.name().to_string()).collect();
    v.extend(["qlearn".to_string(), "td3".to_string()]);
    v
}

/// The evaluation options of `controller` (a designed kind, or a shipped learned policy).
///
/// # Errors
/// An unknown name or a policy that cannot be loaded.
pub fn options(controller: &str, preset: Preset) -> Result<EvalOptions, String> {
    let (kind, external) = match controller {
        "qlearn" => {
            (ControllerKind::Mpc, Some(crate::learned::qlearn_controller(&crate::learned::shipped_qlearn())?))
        }
        "td3" => (ControllerKind::Mpc, Some(crate::learned::actor_controller(None, "td3")?)),
        name => (ControllerKind::parse(name).map_err(|e| e.to_string())?, None),
    };
    Ok(EvalOptions { controller: kind, external, preset, record: true, ..EvalOptions::default() })
}

/// Evaluate `controller`, calling `tick` after each case; the run and its files.
///
/// # Errors
/// As [`options`], or a case that could not run.
pub fn run(
    controller: &str,
    preset: Preset,
    tick: &(dyn Fn() + Sync),
) -> Result<(EvalRun, OutputSet), String> {
    let opts = options(controller, preset)?;
    let run = evaluate_each(&opts, &|_| tick()).map_err(|e| format!("{controller}: {e}"))?;
    let files = files(&run)?;
    Ok((run, files))
}

/// Remove `key` from a JSON object and return it.
fn take(v: &mut serde_json::Value, key: &str) -> serde_json::Value {
    v.as_object_mut().and_then(|o| o.remove(key)).unwrap_or(serde_json::Value::Null)
}

fn files(run: &EvalRun) -> Result<OutputSet, String> {
    let r = &run.report;
    let mut out = OutputSet::new();
    let mut json = serde_json::to_value(r).map_err(|e| e.to_string())?;
    // The compute times are measured: they go to their own object.
    let mut per_case = Vec::new();
    if let Some(cases) = json.get_mut("cases").and_then(|c| c.as_array_mut()) {
        for c in cases {
            per_case.push(take(c, "control_us_median"));
        }
    }
    let summary = json.get_mut("summary").ok_or("eval report without summary")?;
    let med = take(summary, "control_us_median");
    let p99 = take(summary, "control_us_p99");
    json["measured"] = serde_json::json!({
        "control_us_median": med,
        "control_us_p99": p99,
        "case_control_us_median": per_case,
    });
    if let Some(first) = run.replays.first().and_then(|e| e.frames.first().map(|f| (e, f))) {
        let (e, f) = first;
        let half = e.geometry.deck_width_m / 2.0;
        json["deck_m"] =
            serde_json::json!({ "x0": f.barge.x - half, "x1": f.barge.x + half, "z": f.barge.z });
        json["world_m"] = serde_json::json!({ "width": e.geometry.width_m, "height": e.geometry.height_m });
    }
    out.add("eval.json", serde_json::to_string_pretty(&json).map_err(|e| e.to_string())? + "\n");

    let mut cases = TimeSeries::new([
        "case",
        "thesis_landed",
        "strict_landed",
        "touchdown_vz_m_s",
        "touchdown_vx_m_s",
        "fuel_kg",
        "final_cost",
        "steps",
        "final_x_m",
        "fallbacks",
    ]);
    for c in &r.cases {
        cases.push(&[
            f64::from(c.case),
            f64::from(u8::from(c.thesis_verdict == ThesisVerdict::Landed)),
            f64::from(u8::from(c.strict_landed)),
            c.touchdown_vz.unwrap_or(f64::NAN),
            c.touchdown_vx.unwrap_or(f64::NAN),
            c.fuel,
            c.final_cost,
            c.steps as f64,
            c.final_x_m,
            c.fallbacks as f64,
        ]);
    }
    out.add("cases.csv", cases.to_csv());
    let mut traj = TimeSeries::new(["case", "t_s", "x_m", "z_m", "angle_rad", "main_n", "side_n", "fuel_kg"]);
    for (c, e) in r.cases.iter().zip(&run.replays) {
        trajectory_rows(&mut traj, c.case, e);
    }
    out.add("trajectories.csv", traj.to_csv());
    let mut us = TimeSeries::new(["case", "step", "control_us"]);
    for (c, t) in r.cases.iter().zip(&run.control_us) {
        for (k, v) in t.iter().enumerate() {
            us.push(&[f64::from(c.case), k as f64, *v]);
        }
    }
    out.add("control_us.csv", us.to_csv());
    Ok(out)
}

fn trajectory_rows(traj: &mut TimeSeries, case: u32, e: &Episode) {
    for f in &e.frames {
        traj.push(&[f64::from(case), f.t, f.body.x, f.body.z, f.body.angle, f.main_n, f.side_n, f.fuel_kg]);
    }
}

/// The files of `landing/<controller>/` that hold measured times.
pub const MEASURED_FILES: &[&str] = &["control_us.csv"];
