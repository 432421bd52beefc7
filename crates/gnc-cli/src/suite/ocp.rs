//! The suite's optimal-control benchmark: the tether length transfer of spec §7 (retrieval
//! Λ 1 → 0.1 and deployment 0.1 → 1, τ_f = 10) by the LGL pseudospectral SQP at N = 16, 32,
//! 64 from the linear guess, and the receding-horizon re-solve of `gnc bench`
//! (`ocp.retrieval_n32_warm`: τ₀ = 0.5, perturbed start, warm-started). Each case is solved
//! [`REPEATS`] times: the solution of the first is the result, the wall times of all are the
//! measured solve-time sample.
//!
//! Files in `ocp/`: `results.json` (per case: status, cost, iterations, KKT residual, max |u|;
//! a `measured` object with the median solve times), `<case>.csv` (the solution at the nodes:
//! τ, θ, θ′, Λ, Λ′, u), `solve_ms.csv` (measured: case, repeat, solve_ms).

use gnc::ocp::{LglSettings, LglSolution, SqpSettings};
use gnc::sim::output::{OutputSet, TimeSeries};
use gnc_tether::bench_ocp::{WARM_PERTURBATION, WARM_TAU0};
use gnc_tether::retrieval::TransferProblem;
use nalgebra::Vector4;
use serde::Serialize;

/// Solves per case (the solve-time sample).
pub const REPEATS: usize = 20;

/// One case of the benchmark.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OcpCase {
    /// Case name (`retrieval_n32_cold`, …).
    pub name: String,
    /// `retrieval` or `deployment`.
    pub problem: String,
    /// LGL degree N (N + 1 nodes).
    pub nodes: usize,
    /// `cold` (from the linear guess) or `warm` (the receding-horizon re-solve).
    pub start: String,
    /// How the SQP ended.
    pub status: String,
    /// Cost J = ∫ (Λ″)² dτ (nondimensional).
    pub cost: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Largest KKT residual at the end.
    pub kkt: f64,
    /// Largest |u| at the nodes (nondimensional tension).
    pub max_abs_u: f64,
}

/// The benchmark's result: the cases and each case's measured solve times (ms).
pub struct OcpRun {
    /// The cases in order.
    pub cases: Vec<OcpCase>,
    /// Per case, the wall time of every repeat, ms (measured).
    pub solve_ms: Vec<Vec<f64>>,
}

fn case(name: &str, problem: &str, nodes: usize, start: &str, sol: &LglSolution<4, 1>) -> OcpCase {
    OcpCase {
        name: name.into(),
        problem: problem.into(),
        nodes,
        start: start.into(),
        status: sol.status.to_string(),
        cost: sol.cost,
        iterations: sol.iterations,
        kkt: sol.kkt(),
        max_abs_u: sol.max_abs_u(),
    }
}

fn nodes_csv(sol: &LglSolution<4, 1>) -> String {
    let mut s = TimeSeries::new(["tau", "theta", "dtheta", "lambda", "dlambda", "u"]);
    for ((t, x), u) in sol.t.iter().zip(&sol.x).zip(&sol.u) {
        s.push(&[*t, x[0], x[1], x[2], x[3], u[0]]);
    }
    s.to_csv()
}

/// Run the benchmark, calling `tick` after each case.
///
/// # Errors
/// A solver that cannot be set up or a solve that returns an error (a non-converged solve is a
/// result, with its status).
pub fn run(tick: &dyn Fn(&str)) -> Result<(OcpRun, OutputSet), String> {
    let mut out = OutputSet::new();
    let mut cases = Vec::new();
    let mut times = Vec::new();
    let mut record = |c: OcpCase, sol: &LglSolution<4, 1>, ms: Vec<f64>, out: &mut OutputSet| {
        out.add(format!("{}.csv", c.name), nodes_csv(sol));
        tick(&c.name);
        cases.push(c);
        times.push(ms);
    };
    fn e(name: &str) -> impl Fn(gnc::ocp::OcpError) -> String + '_ {
        move |err| format!("ocp benchmark {name}: {err}")
    }
    for (problem, p) in
        [("retrieval", TransferProblem::retrieval()), ("deployment", TransferProblem::deployment())]
    {
        for nodes in [16, 32, 64] {
            let name = format!("{problem}_n{nodes}_cold");
            let lgl = LglSettings { nodes, ..LglSettings::default() };
            let mut s = p.solver(lgl, SqpSettings::default()).map_err(e(&name))?;
            let (x, u) = p.guess();
            let mut first = None;
            let mut ms = Vec::with_capacity(REPEATS);
            for _ in 0..REPEATS {
                let sol = s.solve_from(&x, &u).map_err(e(&name))?;
                ms.push(sol.solve_ms);
                first.get_or_insert(sol);
            }
            let sol = first.expect("REPEATS > 0");
            record(case(&name, problem, nodes, "cold", &sol), &sol, ms, &mut out);
        }
    }
    // The receding-horizon re-solve.
    let (name, p) = ("retrieval_n32_warm", TransferProblem::retrieval());
    let mut s = p
        .solver(LglSettings { nodes: 32, ..LglSettings::default() }, SqpSettings::default())
        .map_err(e(name))?;
    let (x, u) = p.guess();
    let prev = s.solve_from(x, u).map_err(e(name))?;
    s.set_horizon(WARM_TAU0, p.tauf).map_err(e(name))?;
    s.set_initial_state(&(prev.state_at(WARM_TAU0) + Vector4::from(WARM_PERTURBATION))).map_err(e(name))?;
    let mut first = None;
    let mut ms = Vec::with_capacity(REPEATS);
    for _ in 0..REPEATS {
        let sol = s.solve_warm(&prev).map_err(e(name))?;
        ms.push(sol.solve_ms);
        first.get_or_insert(sol);
    }
    let sol = first.expect("REPEATS > 0");
    record(case(name, "retrieval", 32, "warm", &sol), &sol, ms, &mut out);

    let mut csv = TimeSeries::new(["case", "repeat", "solve_ms"]);
    for (k, ms) in times.iter().enumerate() {
        for (r, v) in ms.iter().enumerate() {
            csv.push(&[k as f64, r as f64, *v]);
        }
    }
    out.add("solve_ms.csv", csv.to_csv());
    let median = |v: &[f64]| {
        let mut s = v.to_vec();
        s.sort_by(f64::total_cmp);
        s[s.len() / 2]
    };
    let measured: serde_json::Map<String, serde_json::Value> =
        cases.iter().zip(&times).map(|(c, ms)| (c.name.clone(), serde_json::json!(median(ms)))).collect();
    let json = serde_json::json!({
        "problem": "tether length transfer (spec §7), LGL pseudospectral, condensed SQP",
        "repeats": REPEATS,
        "cases": cases,
        "measured": { "solve_ms_median": measured },
    });
    out.add("results.json", serde_json::to_string_pretty(&json).expect("serialisable") + "\n");
    Ok((OcpRun { cases, solve_ms: times }, out))
}
