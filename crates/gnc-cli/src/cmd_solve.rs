//! `gnc solve retrieval|deployment`: one LGL pseudospectral optimal-control solve of the tether
//! length-transfer benchmark (spec §7), with a summary (or one JSON object) and CSV results.
//!
//! Exit codes: 0 converged; 3 infeasible or not converged; 2 bad arguments or unwritable output.

use clap::{Args, ValueEnum};
use gnc::ocp::{Form, LglSettings, LglSolution, SqpSettings, Status};
use gnc::sim::output::{OutputSet, TimeSeries};
use gnc_tether::retrieval::{TransferProblem, solve};
use std::path::PathBuf;

/// Which benchmark problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolveProblem {
    /// Retrieval: Λ 1 → 0.1.
    Retrieval,
    /// Deployment: Λ 0.1 → 1.
    Deployment,
}

/// The dynamics form of the transcription.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolveForm {
    /// x_k = x_0 + h Σ I_kj f_j (default).
    Integral,
    /// D X = h F.
    Differential,
}

/// Arguments of `gnc solve`.
#[derive(Args, Debug, Clone)]
pub struct SolveArgs {
    /// The problem to solve.
    #[arg(value_enum)]
    pub problem: SolveProblem,
    /// LGL polynomial degree N (N+1 nodes), 2..=512.
    #[arg(long, default_value_t = 32)]
    pub nodes: usize,
    /// Final time τ_f (rad of orbit), > 0.
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    pub tf: f64,
    /// Dynamics form.
    #[arg(long, value_enum, default_value_t = SolveForm::Integral)]
    pub form: SolveForm,
    /// Upper tension bound (nondimensional); none by default.
    #[arg(long, allow_hyphen_values = true)]
    pub umax: Option<f64>,
    /// Print one JSON object instead of the text summary.
    #[arg(long)]
    pub json: bool,
    /// Results folder (default `gnc-out/solve-<problem>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Samples of the dense resampling written to `dense.csv`.
const DENSE_SAMPLES: usize = 1001;

fn csv(sol: &LglSolution<4, 1>) -> (String, String) {
    let names = ["tau", "theta", "dtheta", "lambda", "dlambda", "u"];
    let mut nodes = TimeSeries::new(names);
    for ((t, x), u) in sol.t.iter().zip(&sol.x).zip(&sol.u) {
        nodes.push(&[*t, x[0], x[1], x[2], x[3], u[0]]);
    }
    let mut dense = TimeSeries::new(names);
    dense.reserve(DENSE_SAMPLES);
    let (t0, tf) = (sol.t[0], sol.t[sol.t.len() - 1]);
    for i in 0..DENSE_SAMPLES {
        let t = t0 + (tf - t0) * i as f64 / (DENSE_SAMPLES - 1) as f64;
        let x = sol.state_at(t);
        let u = sol.control_at(t);
        dense.push(&[t, x[0], x[1], x[2], x[3], u[0]]);
    }
    (nodes.to_csv(), dense.to_csv())
}

fn fail(json: bool, msg: &str) -> i32 {
    if json {
        println!("{}", serde_json::json!({ "status": "error", "error": msg }));
    } else {
        eprintln!("gnc solve: {msg}");
    }
    2
}

/// Why a solve produced no solution.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SolveError {
    /// Bad arguments (`bad argument: …`).
    BadInput(String),
    /// The solver failed, or the results could not be written.
    Failed(String),
}

impl std::fmt::Display for SolveError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadInput(m) | Self::Failed(m) => f.write_str(m),
        }
    }
}

/// A finished solve: the object `gnc solve --json` prints and the solution.
pub struct Solved {
    /// The `--json` object (`out` is null when nothing was written).
    pub json: serde_json::Value,
    /// The solution (node times, states, controls).
    pub solution: LglSolution<4, 1>,
}

/// The problem's name (`retrieval` or `deployment`).
pub fn problem_name(p: SolveProblem) -> &'static str {
    match p {
        SolveProblem::Retrieval => "retrieval",
        SolveProblem::Deployment => "deployment",
    }
}

/// Solve as `gnc solve` does (the one code path of the CLI and the Python package), writing
/// `nodes.csv` and `dense.csv` to the results folder when `write`.
///
/// # Errors
/// Bad arguments, a solver error, or unwritable results.
pub fn execute(args: &SolveArgs, write: bool) -> Result<Solved, SolveError> {
    let base = match args.problem {
        SolveProblem::Retrieval => TransferProblem::retrieval(),
        SolveProblem::Deployment => TransferProblem::deployment(),
    };
    let problem = TransferProblem { tauf: args.tf, u_max: args.umax, ..base };
    problem.validate().map_err(|e| SolveError::BadInput(format!("bad argument: {e}")))?;
    let lgl = LglSettings {
        nodes: args.nodes,
        form: match args.form {
            SolveForm::Integral => Form::Integral,
            SolveForm::Differential => Form::Differential,
        },
    };
    lgl.validate().map_err(|e| SolveError::BadInput(format!("bad argument: {e}")))?;
    let sol = solve(&problem, lgl, SqpSettings::default()).map_err(|e| SolveError::Failed(e.to_string()))?;
    let name = problem_name(args.problem);
    let dir = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("gnc-out/solve-{name}")));
    if write {
        let (nodes, dense) = csv(&sol);
        let mut out = OutputSet::new();
        out.add("nodes.csv", nodes);
        out.add("dense.csv", dense);
        out.commit(&dir).map_err(|e| SolveError::Failed(format!("cannot write results: {e}")))?;
    }
    let json = serde_json::json!({
        "problem": name,
        "status": sol.status.to_string(),
        "cost": sol.cost,
        "iterations": sol.iterations,
        "solve_ms": sol.solve_ms,
        "kkt": sol.kkt(),
        "primal": sol.report.primal,
        "dual": sol.report.dual,
        "compl": sol.report.compl,
        "max_u": sol.max_abs_u(),
        "nodes": args.nodes,
        "tf": args.tf,
        "umax": args.umax,
        "out": write.then(|| dir.display().to_string()),
    });
    Ok(Solved { json, solution: sol })
}

/// Run `gnc solve`; returns the process exit code (0 converged, 3 infeasible or not
/// converged, 2 bad arguments or output errors).
pub fn run(args: &SolveArgs) -> i32 {
    let Solved { json, solution: sol } = match execute(args, true) {
        Ok(s) => s,
        Err(e) => return fail(args.json, &e.to_string()),
    };
    if args.json {
        println!("{json}");
    } else {
        let dir = json["out"].as_str().unwrap_or_default();
        println!(
            "problem      {} (N = {}, τf = {}, {:?} form)",
            problem_name(args.problem),
            args.nodes,
            args.tf,
            args.form
        );
        println!("status       {}", sol.status);
        println!("cost J       {:.12e}", sol.cost);
        println!("iterations   {}", sol.iterations);
        println!("solve time   {:.3} ms", sol.solve_ms);
        println!("max KKT res. {:.3e}", sol.kkt());
        println!("max |u|      {:.6}", sol.max_abs_u());
        println!("results      {dir}/nodes.csv, dense.csv");
    }
    if sol.status == Status::Converged { 0 } else { 3 }
}
