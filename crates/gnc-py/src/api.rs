//! The CLI's jobs from Python: `gnc solve`, `gnc run`, `gnc eval`, and the shards and merges of
//! the campaigns, through the very functions the binary calls (the `gnc-cli` library). Results
//! cross as the JSON text the CLI prints (the Python side parses it), so a Python result is the
//! CLI's `--json` object value for value. The GIL is released while Rust computes.

use gnc::sim::shard::Shard;
use gnc_cli::cmd_eval::{self, EvalArgs};
use gnc_cli::cmd_montecarlo::{self, McError};
use gnc_cli::cmd_solve::{self, SolveArgs, SolveError, SolveForm, SolveProblem};
use gnc_cli::{cmd_merge, scenario};
use gnc_rocket::eval::EvalReport;
use gnc_tether::retrieval_mc;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

fn bad(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn failed(e: impl ToString) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

type Solution<'py> =
    (String, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// `gnc solve PROBLEM --json`: `(json, t, x, u)` with the node times τ, the states
/// [θ, θ′, Λ, Λ′] (one row per node) and the tension u. Writes `nodes.csv`/`dense.csv` to `out`
/// only when it is given.
#[pyfunction]
#[pyo3(signature = (problem="retrieval", nodes=32, tf=10.0, form="integral", umax=None, out=None))]
pub fn solve<'py>(
    py: Python<'py>,
    problem: &str,
    nodes: usize,
    tf: f64,
    form: &str,
    umax: Option<f64>,
    out: Option<PathBuf>,
) -> PyResult<Solution<'py>> {
    let problem = match problem {
        "retrieval" => SolveProblem::Retrieval,
        "deployment" => SolveProblem::Deployment,
        other => {
            return Err(bad(format!("bad argument: problem = {other:?}: expected retrieval or deployment")));
        }
    };
    let form = match form {
        "integral" => SolveForm::Integral,
        "differential" => SolveForm::Differential,
        other => {
            return Err(bad(format!("bad argument: form = {other:?}: expected integral or differential")));
        }
    };
    let write = out.is_some();
    let args = SolveArgs { problem, nodes, tf, form, umax, json: true, out };
    let s = py.detach(|| cmd_solve::execute(&args, write)).map_err(|e| match e {
        SolveError::BadInput(m) => bad(m),
        SolveError::Failed(m) => failed(m),
    })?;
    let sol = &s.solution;
    let x: Vec<f64> = sol.x.iter().flat_map(|r| r.iter().copied()).collect();
    let x = Array2::from_shape_vec((sol.x.len(), 4), x).map_err(failed)?;
    let u: Vec<f64> = sol.u.iter().map(|r| r[0]).collect();
    Ok((s.json.to_string(), PyArray1::from_slice(py, &sol.t), x.into_pyarray(py), u.into_pyarray(py)))
}

/// `gnc run SCENARIO`: the run's `summary.json` object as JSON text. `source` is a scenario
/// file, a built-in name, or TOML text. With `out`, the results folder `out/<name>/` is written
/// as the CLI writes it.
#[pyfunction]
#[pyo3(signature = (source, seed=None, out=None))]
pub fn run_scenario(
    py: Python<'_>,
    source: &str,
    seed: Option<u64>,
    out: Option<PathBuf>,
) -> PyResult<String> {
    // TOML text has a line break or an `=`; a path or a name has neither.
    let s = if source.contains('\n') || source.contains('=') {
        scenario::parse("<text>", source)
    } else {
        scenario::load(source)
    }
    .map_err(bad)?;
    let seed = seed.unwrap_or(s.seed);
    py.detach(|| {
        let (summary, files) = s.run_files(seed).map_err(failed)?;
        if let Some(o) = out {
            files.commit(&o.join(&s.name)).map_err(|e| failed(format!("writing results: {e}")))?;
        }
        Ok(serde_json::to_string(&summary).expect("serialisable"))
    })
}

/// `gnc eval --json`: the report as JSON text. With `out`, the replays and `eval.json` are
/// written to `out/eval-<controller>-<preset>[-shard-<i>-of-<n>]/` as the CLI writes them.
/// With `dry_run` the arguments are only checked (and `""` returned).
#[pyfunction]
#[pyo3(signature = (controller="mpc", cases="thesis", preset="thesis", deck="committed", policy=None, design=None, shard=None, out=None, dry_run=false))]
pub fn eval_controller(
    py: Python<'_>,
    controller: &str,
    cases: &str,
    preset: &str,
    deck: &str,
    policy: Option<PathBuf>,
    design: Option<PathBuf>,
    shard: Option<String>,
    out: Option<PathBuf>,
    dry_run: bool,
) -> PyResult<String> {
    let args = EvalArgs {
        controller: controller.into(),
        policy,
        cases: cases.into(),
        preset: preset.into(),
        deck: deck.into(),
        no_replays: out.is_none(),
        out: out.unwrap_or_default(),
        json: true,
        design,
        shard,
    };
    let opts = cmd_eval::parse(&args).map_err(bad)?;
    if dry_run {
        return Ok(String::new());
    }
    py.detach(|| {
        let (report, replays) = gnc_rocket::eval::evaluate(&opts).map_err(failed)?;
        if opts.record {
            let dir = cmd_eval::folder(&args.out, &opts);
            cmd_eval::output(&report, &replays)
                .commit(&dir)
                .map_err(|e| failed(format!("writing results: {e}")))?;
        }
        Ok(serde_json::to_string(&report).expect("serialisable"))
    })
}

/// `gnc merge` of landing shards: the `--json` texts of every shard's report, merged into the
/// unsharded report's JSON text.
#[pyfunction]
pub fn merge_eval(reports: Vec<String>) -> PyResult<String> {
    let parsed = reports
        .iter()
        .enumerate()
        .map(|(i, t)| {
            serde_json::from_str::<EvalReport>(t)
                .map(|r| (format!("shard report {i}"), r))
                .map_err(|e| bad(format!("shard report {i}: {e}")))
        })
        .collect::<PyResult<Vec<_>>>()?;
    let merged = cmd_merge::merge_eval_reports(parsed).map_err(bad)?;
    Ok(serde_json::to_string(&merged).expect("serialisable"))
}

/// `gnc run SCENARIO --monte-carlo RUNS --shard i/n`: the shard's `runs.csv` text (with
/// `dry_run`, the arguments only checked and `""` returned).
#[pyfunction]
#[pyo3(signature = (scenario_name, runs, seed=None, shard="0/1", dry_run=false))]
pub fn monte_carlo_shard(
    py: Python<'_>,
    scenario_name: &str,
    runs: usize,
    seed: Option<u64>,
    shard: &str,
    dry_run: bool,
) -> PyResult<String> {
    let s = scenario::load(scenario_name).map_err(bad)?;
    let shard = Shard::parse(shard).map_err(bad)?;
    let seed = seed.unwrap_or(s.seed);
    if dry_run {
        cmd_montecarlo::settings(&s, seed, runs, shard).map_err(bad)?;
        return Ok(String::new());
    }
    py.detach(|| {
        let (_, rows) = cmd_montecarlo::rows(&s, seed, runs, shard, &|| {}).map_err(|e| match e {
            McError::BadInput(m) => bad(m),
            McError::Failed(m) => failed(m),
        })?;
        Ok(retrieval_mc::rows_csv(&rows))
    })
}

/// `gnc merge` of Monte Carlo shards: the shards' `runs.csv` texts merged into the whole
/// campaign's (`runs` rows, in run order).
#[pyfunction]
pub fn merge_monte_carlo(shards: Vec<String>, runs: usize) -> PyResult<String> {
    let rows = shards
        .iter()
        .enumerate()
        .map(|(i, t)| retrieval_mc::parse_rows_csv(t).map_err(|e| bad(format!("shard {i}: {e}"))))
        .collect::<PyResult<Vec<_>>>()?;
    let all = retrieval_mc::merge(rows, runs).map_err(bad)?;
    Ok(retrieval_mc::rows_csv(&all))
}
