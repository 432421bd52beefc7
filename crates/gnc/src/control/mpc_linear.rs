//! Linear model predictive control on a condensed QP whose structure is built once.
//!
//! # The problem
//!
//! Discrete model x_{k+1} = A x_k + B u_k + c, horizon N, control horizon M ≤ N (the inputs
//! are held after M: u_k = u_{M−1} for k ≥ M). At each step, from the measured x₀:
//!
//! minimise ½Σ_{k=1}^{N−1} ‖x_k − r_k‖²_Q + ½‖x_N − r_N‖²_P + ½Σ_{k=0}^{N−1} ‖u_k − u_ref‖²_R
//!          + ½Σ_{k=0}^{M−1} ‖u_k − u_{k−1}‖²_S + Σ_j (ρ₁ s_j + ½ρ₂ s_j²)
//! subject to u_min ≤ u_k ≤ u_max, x_min − s ≤ x_k ≤ x_max + s (k = 1..N, soft), s ≥ 0,
//! and optionally x_N = r_N ([`Terminal::Equality`]),
//!
//! with u_{−1} the previous input (the Δu cost S), r_k the reference trajectory
//! ([`LinearMpc::set_reference`]) and one slack s_j per state component that has a finite soft
//! bound, shared by the whole horizon (so the QP grows by at most n_x variables), or one per
//! component and stage ([`SlackMode::PerStage`]; then s in the bound is the stage's own). P is the
//! terminal weight, e.g. the DARE solution ([`super::riccati::dare`]), which makes the
//! unconstrained MPC equal the LQR.
//!
//! # The formulation
//!
//! Condensed: the states are eliminated, X = Φx₀ + c̄ + ΓU, leaving z = (U, s) with
//! n_z = M·n_u + n_s variables. For an LTI model the Hessian H, the constraint matrix and the
//! gradient map ΓᵀQ̄ are computed once in [`LinearMpc::new`]; a step only forms the free
//! response, the gradient g and the right-hand sides b (O(N·n_x·(n_x + M·n_u)) flops) and
//! solves. [`LinearMpc::set_model`] replaces (A, B, c) for an LTV use (it rebuilds the
//! matrices: O(N²) work).
//!
//! The QP backend is chosen by [`MpcSolver`]: a Goldfarb–Idnani dual active-set solver
//! specialised for this QP (default: H factorised once, sparse rows, warm-started from the
//! previous step's active set shifted one stage), the general dense Goldfarb–Idnani solver of
//! [`crate::ocp::qp_dense`], or clarabel (interior point, data updated in place).
//!
//! # Why condensed, and this solver (measured)
//!
//! `benches/mpc_linear.rs`: one step (numbers updated + QP solved) of a 6-state, 3-input
//! system with input bounds and soft velocity bounds, M = N, over a 300-state closed-loop run
//! that starts saturated; per-step times on a 2-core machine shared with two other builds
//! (load 3–5), so the tails especially vary between runs:
//!
//! | backend | N = 10 median / p99 | N = 30 median / p99 |
//! |---|---|---|
//! | [`MpcSolver::CondensedActiveSet`] | 8 µs / 31 µs | 49 µs / 0.7–4.6 ms |
//! | [`MpcSolver::DenseActiveSet`] | 40–44 µs / 0.15–0.17 ms | 0.45–0.73 ms / 11–20 ms |
//! | [`MpcSolver::Clarabel`] | 0.8–0.9 ms / 5–8 ms | 13–17 ms / 25–31 ms |
//!
//! With [`LinearMpc::set_model`] before every step (LTV), the condensed backend takes ≈ 70 µs
//! at N = 10 and ≈ 0.6–1.3 ms at N = 30 (the rebuild of Γ, H and the factorisation dominates).
//!
//! The condensed QP has n_z = 33 or 93 variables; near the target few constraints are active
//! and an active-set step costs a few O(n_z²) updates, where the interior point pays its
//! ~10 iterations of a sparse KKT factorisation on a dense Hessian. The slow tail is the
//! saturated transient, where the active set holds most of the 93 variables' bounds and
//! velocity rows and every solve re-adds them (the warm start saves the scans, not the adds).
//!
//! A QP that fails (infeasible, iteration limit, numerical trouble) is not an error: the step
//! returns [`MpcStatus::Fallback`], applies the previous plan shifted by one step (the last
//! input repeated) and counts it ([`LinearMpc::fallbacks`]).
//!
//! ```
//! use gnc::control::mpc_linear::{LinearMpc, LinearMpcSettings, MpcModel, MpcStatus};
//! use nalgebra::{DMatrix, DVector};
//! // Double integrator at h = 0.1 s, |u| ≤ 1, from rest at x = 5 towards 0.
//! let h = 0.1;
//! let model = MpcModel {
//!     a: DMatrix::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]),
//!     b: DMatrix::from_row_slice(2, 1, &[0.5 * h * h, h]),
//!     q: DMatrix::identity(2, 2),
//!     r: DMatrix::identity(1, 1) * 0.1,
//!     u_min: DVector::from_element(1, -1.0),
//!     u_max: DVector::from_element(1, 1.0),
//!     ..MpcModel::zeros(2, 1)
//! };
//! let mut mpc = LinearMpc::new(model, LinearMpcSettings { horizon: 20, control_horizon: 20, ..Default::default() }).unwrap();
//! let (mut x, mut v) = (5.0, 0.0);
//! for _ in 0..200 {
//!     assert_eq!(mpc.step(&[x, v]).unwrap(), MpcStatus::Solved);
//!     let u = mpc.input()[0];
//!     assert!(u.abs() <= 1.0 + 1e-9);
//!     x += h * v + 0.5 * h * h * u;
//!     v += h * u;
//! }
//! assert!(x.abs() < 1e-3 && v.abs() < 1e-3);
//! ```

use super::mpc_qp::{CondensedQp, CqpStatus, SparseRows, cholesky_in_place};
use crate::config::{InvalidField, check};
use crate::ocp::{DenseQp, DenseQpSettings, QpStatus, RowKind};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

/// Why an MPC could not be built or stepped (bad data, never a failed QP).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MpcError {
    /// A setting is out of range.
    #[error("invalid MPC setting: {0}")]
    Settings(#[from] InvalidField),
    /// A matrix or vector has the wrong size.
    #[error("{what}: expected {expected} entries (or rows), got {got}")]
    Dimension {
        /// Which argument.
        what: &'static str,
        /// Size expected.
        expected: usize,
        /// Size given.
        got: usize,
    },
    /// A non-finite entry where a finite one is needed.
    #[error("non-finite entry in {0}")]
    NonFinite(&'static str),
    /// A bound pair with lower > upper, a NaN bound, or (when changing bounds) a bound whose
    /// finiteness differs from the one the controller was built with.
    #[error("bounds of {what}[{index}]: lower > upper, NaN, or finiteness changed")]
    Bounds {
        /// `u` or `x`.
        what: &'static str,
        /// Component.
        index: usize,
    },
    /// The condensed Hessian is not positive definite (R and S both singular, or a weight not
    /// PSD).
    #[error("the condensed Hessian is not positive definite: make R or S positive definite and Q, P PSD")]
    NotConvex,
    /// The QP backend refused its set-up.
    #[error("QP set-up: {0}")]
    Qp(String),
}

/// The terminal condition on x_N.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Terminal {
    /// Only the terminal weight P (default).
    Penalty,
    /// The hard equality x_N = r_N (with the weight P too). With M·n_u < n_x it may be
    /// unreachable: then the QP is infeasible and the step falls back.
    Equality,
}

/// How the soft state bounds are relaxed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SlackMode {
    /// One slack per softly bounded state component, shared by the whole horizon (default):
    /// at most n_x extra QP variables; the horizon's largest violation is what is paid for.
    Shared,
    /// One slack per softly bounded component and stage (N·n_s extra variables): each stage
    /// pays for its own violation.
    PerStage,
}

/// The QP solver behind [`LinearMpc`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MpcSolver {
    /// Goldfarb–Idnani dual active set specialised for the condensed MPC QP: the Hessian
    /// factorised once, sparse rows, warm start from the previous active set shifted by one
    /// stage (default; exact active set, the solution does not depend on the warm start).
    CondensedActiveSet,
    /// The general dense Goldfarb–Idnani solver of [`crate::ocp::qp_dense`]: refactorises H
    /// and starts cold every step.
    DenseActiveSet,
    /// Clarabel interior point on the same condensed QP, data updated in place.
    Clarabel,
}

/// Settings of [`LinearMpc`]; plain data with documented defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearMpcSettings {
    /// Prediction horizon N in steps (≥ 1; default 10).
    pub horizon: usize,
    /// Control horizon M in steps (1 ≤ M ≤ N; default 10).
    pub control_horizon: usize,
    /// Terminal condition (default [`Terminal::Penalty`]).
    pub terminal: Terminal,
    /// Linear slack penalty ρ₁ (cost units per unit of violation, ≥ 0; default 1e3).
    pub slack_linear: f64,
    /// Quadratic slack penalty ρ₂ (cost units per squared unit of violation, > 0; default 1e2).
    pub slack_quadratic: f64,
    /// Slack per component or per component and stage (default [`SlackMode::Shared`]).
    pub slack_mode: SlackMode,
    /// QP backend (default [`MpcSolver::CondensedActiveSet`]).
    pub solver: MpcSolver,
    /// Warm-start the QP from the previous step's active set, shifted one stage (default true;
    /// used by [`MpcSolver::CondensedActiveSet`] only: the other backends have no warm start).
    pub warm_start: bool,
    /// QP iteration limit (active-set changes or interior-point iterations; default 1000).
    pub qp_max_iter: usize,
}

impl Default for LinearMpcSettings {
    fn default() -> Self {
        Self {
            horizon: 10,
            control_horizon: 10,
            terminal: Terminal::Penalty,
            slack_linear: 1e3,
            slack_quadratic: 1e2,
            slack_mode: SlackMode::Shared,
            solver: MpcSolver::CondensedActiveSet,
            warm_start: true,
            qp_max_iter: 1000,
        }
    }
}

impl LinearMpcSettings {
    /// Check ranges.
    ///
    /// # Errors
    /// The first field out of range.
    pub fn validate(&self) -> Result<(), InvalidField> {
        check(self.horizon >= 1, "horizon", self.horizon, "an integer >= 1")?;
        check(
            self.control_horizon >= 1 && self.control_horizon <= self.horizon,
            "control_horizon",
            self.control_horizon,
            "an integer in [1, horizon]",
        )?;
        check(
            self.slack_linear.is_finite() && self.slack_linear >= 0.0,
            "slack_linear",
            self.slack_linear,
            "a finite number >= 0",
        )?;
        check(
            self.slack_quadratic.is_finite() && self.slack_quadratic > 0.0,
            "slack_quadratic",
            self.slack_quadratic,
            "a finite number > 0",
        )?;
        check(self.qp_max_iter >= 1, "qp_max_iter", self.qp_max_iter, "an integer >= 1")?;
        Ok(())
    }
}

/// The model, weights and bounds of a [`LinearMpc`] (units are the model's own).
#[derive(Clone, Debug, PartialEq)]
pub struct MpcModel {
    /// State matrix A (n_x × n_x).
    pub a: DMatrix<f64>,
    /// Input matrix B (n_x × n_u).
    pub b: DMatrix<f64>,
    /// Affine term c (n_x), e.g. gravity in a model linearised off equilibrium.
    pub c: DVector<f64>,
    /// State weight Q (n_x × n_x, symmetric PSD).
    pub q: DMatrix<f64>,
    /// Input weight R on u − u_ref (n_u × n_u, symmetric PSD).
    pub r: DMatrix<f64>,
    /// Input-change weight S on u_k − u_{k−1} (n_u × n_u, symmetric PSD). R or S must be
    /// positive definite.
    pub s: DMatrix<f64>,
    /// Terminal weight P (n_x × n_x, symmetric PSD); `None` uses Q.
    pub p: Option<DMatrix<f64>>,
    /// Input lower bounds (n_u; −∞ for none).
    pub u_min: DVector<f64>,
    /// Input upper bounds (n_u; +∞ for none).
    pub u_max: DVector<f64>,
    /// Soft state lower bounds (n_x; −∞ for none).
    pub x_min: DVector<f64>,
    /// Soft state upper bounds (n_x; +∞ for none).
    pub x_max: DVector<f64>,
}

impl MpcModel {
    /// A model of the given sizes with zero matrices and no bounds (fill in the fields).
    pub fn zeros(nx: usize, nu: usize) -> Self {
        Self {
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nu),
            c: DVector::zeros(nx),
            q: DMatrix::zeros(nx, nx),
            r: DMatrix::zeros(nu, nu),
            s: DMatrix::zeros(nu, nu),
            p: None,
            u_min: DVector::from_element(nu, f64::NEG_INFINITY),
            u_max: DVector::from_element(nu, f64::INFINITY),
            x_min: DVector::from_element(nx, f64::NEG_INFINITY),
            x_max: DVector::from_element(nx, f64::INFINITY),
        }
    }

    fn check(&self) -> Result<(usize, usize), MpcError> {
        let (nx, nu) = (self.a.nrows(), self.b.ncols());
        let dims: [(&'static str, usize, usize); 15] = [
            ("A columns", nx, self.a.ncols()),
            ("B rows", nx, self.b.nrows()),
            ("c", nx, self.c.len()),
            ("Q rows", nx, self.q.nrows()),
            ("Q columns", nx, self.q.ncols()),
            ("R rows", nu, self.r.nrows()),
            ("R columns", nu, self.r.ncols()),
            ("S rows", nu, self.s.nrows()),
            ("S columns", nu, self.s.ncols()),
            ("P rows", nx, self.p.as_ref().map_or(nx, |p| p.nrows())),
            ("P columns", nx, self.p.as_ref().map_or(nx, |p| p.ncols())),
            ("u_min", nu, self.u_min.len()),
            ("u_max", nu, self.u_max.len()),
            ("x_min", nx, self.x_min.len()),
            ("x_max", nx, self.x_max.len()),
        ];
        for (what, expected, got) in dims {
            if expected != got {
                return Err(MpcError::Dimension { what, expected, got });
            }
        }
        for (what, m) in [("A", &self.a), ("B", &self.b), ("Q", &self.q), ("R", &self.r), ("S", &self.s)] {
            if !m.iter().all(|v| v.is_finite()) {
                return Err(MpcError::NonFinite(what));
            }
        }
        if !self.c.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("c"));
        }
        if let Some(p) = &self.p
            && !p.iter().all(|v| v.is_finite())
        {
            return Err(MpcError::NonFinite("P"));
        }
        for i in 0..nu {
            if !(self.u_min[i] <= self.u_max[i]) || self.u_min[i] == f64::INFINITY {
                return Err(MpcError::Bounds { what: "u", index: i });
            }
        }
        for i in 0..nx {
            if !(self.x_min[i] <= self.x_max[i]) || self.x_min[i] == f64::INFINITY {
                return Err(MpcError::Bounds { what: "x", index: i });
            }
        }
        Ok((nx, nu))
    }
}

/// How a [`LinearMpc::step`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MpcStatus {
    /// The QP was solved; [`LinearMpc::input`] is its first input.
    Solved,
    /// The QP failed; the previous plan, shifted, is applied.
    Fallback(QpFailure),
}

/// Why the QP of a step failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpFailure {
    /// The hard constraints (input bounds, terminal equality) are inconsistent.
    Infeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// The solver reported numerical trouble.
    Numerical,
}

/// One row of the condensed constraints a·z ≤ b (or = b), for the per-step right-hand side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Row {
    /// x_N,i = r_N,i.
    Terminal(usize),
    /// u_j,i ≤ u_max,i.
    UMax(usize, usize),
    /// −u_j,i ≤ −u_min,i.
    UMin(usize, usize),
    /// x_k,i − s ≤ x_max,i (k from 1).
    XMax(usize, usize),
    /// −x_k,i − s ≤ −x_min,i.
    XMin(usize, usize),
    /// −s_j ≤ 0.
    Slack(usize),
}

impl Row {
    /// The same row one stage earlier (how the previous active set maps onto this step's QP);
    /// the last stage's rows also stay (the held input, the horizon's end).
    fn shifted(self, n: usize, m: usize) -> [Option<Row>; 2] {
        match self {
            Row::UMax(j, i) | Row::UMin(j, i) => {
                let make = |j| if matches!(self, Row::UMax(..)) { Row::UMax(j, i) } else { Row::UMin(j, i) };
                [(j >= 1).then(|| make(j - 1)), (j == m - 1).then_some(self)]
            }
            Row::XMax(k, i) | Row::XMin(k, i) => {
                let make = |k| if matches!(self, Row::XMax(..)) { Row::XMax(k, i) } else { Row::XMin(k, i) };
                [(k >= 2).then(|| make(k - 1)), (k == n).then_some(self)]
            }
            Row::Terminal(_) | Row::Slack(_) => [Some(self), None],
        }
    }
}

enum Backend {
    Condensed(Box<CondensedBackend>),
    Dense(Box<DenseQp>),
    Clarabel(Box<ClarabelQp>),
}

/// The specialised active-set solver, its sparse rows and the warm-start bookkeeping.
struct CondensedBackend {
    qp: CondensedQp,
    rows: SparseRows,
    /// For each row, the rows it maps to one step later (at most two).
    shift: Vec<[usize; 2]>,
    warm: Vec<usize>,
}

/// Clarabel on the condensed QP: pattern fixed at construction, values updated in place.
struct ClarabelQp {
    solver: DefaultSolver<f64>,
    p_vals: Vec<f64>,
    q_vals: Vec<f64>,
    a_pattern: Vec<(usize, usize)>,
    a_vals: Vec<f64>,
}

/// A linear MPC (see the [module documentation](self)).
pub struct LinearMpc {
    settings: LinearMpcSettings,
    model: MpcModel,
    nx: usize,
    nu: usize,
    /// State component of each slack.
    soft: Vec<usize>,
    nz: usize,
    /// Γ (N·n_x × M·n_u): effect of the control moves on the stacked states.
    gamma: DMatrix<f64>,
    /// One block row of Γ (n_x × M·n_u), workspace of its recursion.
    gamma_tmp: DMatrix<f64>,
    /// Cholesky workspace (n_z × n_z) for the definiteness check.
    h_work: DMatrix<f64>,
    /// The previous (A, B, c) while [`LinearMpc::set_model`] tries new ones.
    backup: (DMatrix<f64>, DMatrix<f64>, DVector<f64>),
    /// Workspaces of the adjoint recursion [`adjoint`] (3 × n_x).
    adj: Vec<f64>,
    h: DMatrix<f64>,
    ain: DMatrix<f64>,
    rows: Vec<Row>,
    kinds: Vec<RowKind>,
    n_eq: usize,
    bvec: Vec<f64>,
    gvec: DVector<f64>,
    /// Free response minus reference, stacked (N·n_x).
    dev: DVector<f64>,
    /// Free response (N·n_x).
    free: DVector<f64>,
    x0: DVector<f64>,
    reference: DVector<f64>,
    u_ref: DVector<f64>,
    r_uref: DVector<f64>,
    u_prev: DVector<f64>,
    s_uprev: DVector<f64>,
    plan: Vec<f64>,
    slack: Vec<f64>,
    has_plan: bool,
    fallbacks: usize,
    qp_iterations: usize,
    backend: Backend,
}

impl std::fmt::Debug for LinearMpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinearMpc")
            .field("settings", &self.settings)
            .field("nx", &self.nx)
            .field("nu", &self.nu)
            .field("nz", &self.nz)
            .field("rows", &self.rows.len())
            .field("fallbacks", &self.fallbacks)
            .finish_non_exhaustive()
    }
}

impl LinearMpc {
    /// Build the controller: validate, condense, set the QP backend up. The reference starts
    /// at zero, the input reference at zero, the previous input at zero.
    ///
    /// # Errors
    /// [`MpcError`] for bad settings, sizes, non-finite data, crossed bounds or a Hessian that
    /// is not positive definite.
    pub fn new(model: MpcModel, settings: LinearMpcSettings) -> Result<Self, MpcError> {
        settings.validate()?;
        let (nx, nu) = model.check()?;
        // The cost uses the symmetric parts of the weights (½eᵀWe = ½eᵀsym(W)e), and the
        // condensing relies on symmetry.
        let mut model = model;
        for w in [&mut model.q, &mut model.r, &mut model.s] {
            *w = (&*w + w.transpose()) * 0.5;
        }
        if let Some(p) = model.p.as_mut() {
            *p = (&*p + p.transpose()) * 0.5;
        }
        let (n, m) = (settings.horizon, settings.control_horizon);
        let soft: Vec<usize> =
            (0..nx).filter(|&i| model.x_min[i].is_finite() || model.x_max[i].is_finite()).collect();
        let n_slack = match settings.slack_mode {
            SlackMode::Shared => soft.len(),
            SlackMode::PerStage => n * soft.len(),
        };
        let nz = m * nu + n_slack;
        let mut rows = Vec::new();
        if settings.terminal == Terminal::Equality {
            rows.extend((0..nx).map(Row::Terminal));
        }
        let n_eq = rows.len();
        for j in 0..m {
            for i in 0..nu {
                if model.u_max[i].is_finite() {
                    rows.push(Row::UMax(j, i));
                }
                if model.u_min[i].is_finite() {
                    rows.push(Row::UMin(j, i));
                }
            }
        }
        for k in 1..=n {
            for &i in &soft {
                if model.x_max[i].is_finite() {
                    rows.push(Row::XMax(k, i));
                }
                if model.x_min[i].is_finite() {
                    rows.push(Row::XMin(k, i));
                }
            }
        }
        rows.extend((0..n_slack).map(Row::Slack));
        let kinds = rows
            .iter()
            .map(|r| if matches!(r, Row::Terminal(_)) { RowKind::Eq } else { RowKind::Le })
            .collect();
        let nrows = rows.len();
        // Clarabel and the condensed solver are created by `rebuild` once the matrices exist.
        let size = if settings.solver == MpcSolver::DenseActiveSet { nz } else { 0 };
        let backend = Backend::Dense(Box::new(
            DenseQp::new(size, DenseQpSettings { max_iter: settings.qp_max_iter, ..Default::default() })
                .map_err(|e| MpcError::Qp(e.to_string()))?,
        ));
        let mut mpc = Self {
            nx,
            nu,
            nz,
            gamma: DMatrix::zeros(n * nx, m * nu),
            gamma_tmp: DMatrix::zeros(nx, m * nu),
            h_work: DMatrix::zeros(nz, nz),
            backup: (model.a.clone(), model.b.clone(), model.c.clone()),
            adj: vec![0.0; 3 * nx],
            h: DMatrix::zeros(nz, nz),
            ain: DMatrix::zeros(nrows, nz),
            rows,
            kinds,
            n_eq,
            bvec: vec![0.0; nrows],
            gvec: DVector::zeros(nz),
            dev: DVector::zeros(n * nx),
            free: DVector::zeros(n * nx),
            x0: DVector::zeros(nx),
            reference: DVector::zeros(n * nx),
            u_ref: DVector::zeros(nu),
            r_uref: DVector::zeros(nu),
            u_prev: DVector::zeros(nu),
            s_uprev: DVector::zeros(nu),
            plan: vec![0.0; m * nu],
            slack: vec![0.0; n_slack],
            soft,
            has_plan: false,
            fallbacks: 0,
            qp_iterations: 0,
            backend,
            settings,
            model,
        };
        mpc.rebuild()?;
        Ok(mpc)
    }

    /// Replace the model matrices (LTV use: a new linearisation each step). Rebuilds Γ, H, the
    /// constraint matrix and the solver's factorisation in their workspaces (the matrix
    /// products may allocate packing buffers inside nalgebra): O(N³·n_u²·n_x + n_z³) flops.
    /// Measured with one step after it (bench `mpc_ltv_step_*`, shared machine): ≈ 65 µs at
    /// N = 10 and ≈ 1.2 ms at N = 30 — for a model linearised once (about a trim), prefer
    /// [`LinearMpc::set_affine`], which costs nothing.
    ///
    /// # Errors
    /// Wrong sizes, non-finite entries or a Hessian that is not positive definite; the
    /// controller then keeps its previous model.
    pub fn set_model(
        &mut self,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        c: &DVector<f64>,
    ) -> Result<(), MpcError> {
        let (nx, nu) = (self.nx, self.nu);
        for (what, exp, got) in [
            ("A rows", nx, a.nrows()),
            ("A columns", nx, a.ncols()),
            ("B rows", nx, b.nrows()),
            ("B columns", nu, b.ncols()),
            ("c", nx, c.len()),
        ] {
            if exp != got {
                return Err(MpcError::Dimension { what, expected: exp, got });
            }
        }
        if !a.iter().chain(b.iter()).chain(c.iter()).all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("A, B or c"));
        }
        std::mem::swap(&mut self.model.a, &mut self.backup.0);
        std::mem::swap(&mut self.model.b, &mut self.backup.1);
        std::mem::swap(&mut self.model.c, &mut self.backup.2);
        self.model.a.copy_from(a);
        self.model.b.copy_from(b);
        self.model.c.copy_from(c);
        if let Err(e) = self.rebuild() {
            std::mem::swap(&mut self.model.a, &mut self.backup.0);
            std::mem::swap(&mut self.model.b, &mut self.backup.1);
            std::mem::swap(&mut self.model.c, &mut self.backup.2);
            self.rebuild()?;
            return Err(e);
        }
        Ok(())
    }

    /// Replace only the affine term c (cheap: only the free response depends on it).
    ///
    /// # Errors
    /// Wrong size or non-finite entries.
    pub fn set_affine(&mut self, c: &[f64]) -> Result<(), MpcError> {
        if c.len() != self.nx {
            return Err(MpcError::Dimension { what: "c", expected: self.nx, got: c.len() });
        }
        if !c.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("c"));
        }
        self.model.c.as_mut_slice().copy_from_slice(c);
        Ok(())
    }

    /// Γ, ΓᵀQ̄, H and the constraint matrix from the model; (re)creates clarabel's data.
    fn rebuild(&mut self) -> Result<(), MpcError> {
        let (nx, nu) = (self.nx, self.nu);
        let (n, m) = (self.settings.horizon, self.settings.control_horizon);
        let mu = m * nu;
        let md = &self.model;
        // Γ_k = A Γ_{k−1} + B E_{min(k−1, M−1)}; in place through one block of workspace.
        // Block row k sees only the moves of stages < k, its first min(k, M)·n_u columns:
        // every product below is restricted to them (≈ 3× fewer flops in H at N = M).
        let seen = |k: usize| k.min(m) * nu;
        self.gamma.fill(0.0);
        for k in 1..=n {
            if k > 1 {
                let cols = seen(k - 1);
                self.gamma_tmp
                    .columns_mut(0, cols)
                    .copy_from(&self.gamma.view(((k - 2) * nx, 0), (nx, cols)));
                self.gamma.view_mut(((k - 1) * nx, 0), (nx, cols)).gemm(
                    1.0,
                    &md.a,
                    &self.gamma_tmp.columns(0, cols),
                    0.0,
                );
            }
            let j = (k - 1).min(m - 1);
            let mut blk = self.gamma.view_mut(((k - 1) * nx, j * nu), (nx, nu));
            blk += &md.b;
        }
        // H_uu = ΓᵀQ̄Γ, column by column through the adjoint recursion (O(N·n_x²) a column,
        // where the product with a stored ΓᵀQ̄ costs O(N·n_x·M·n_u)).
        self.h.fill(0.0);
        // Column c (move block j) has Γ_{k,j} = 0 for k ≤ j: the lower triangle (blocks ≥ j)
        // needs the recursion from stage j + 1 only; the upper one is mirrored below.
        for c in 0..mu {
            let (col, hcol) =
                (self.gamma.column(c), &mut self.h.as_mut_slice()[c * self.nz..c * self.nz + mu]);
            adjoint(md, n, m, c / nu + 1, col.as_slice(), &mut self.adj, hcol);
        }
        for j in 0..m {
            let mult = if j == m - 1 { (n - m + 1) as f64 } else { 1.0 };
            let sd = if j == m - 1 { 1.0 } else { 2.0 };
            for a in 0..nu {
                for b in 0..nu {
                    self.h[(j * nu + a, j * nu + b)] += mult * md.r[(a, b)] + sd * md.s[(a, b)];
                    if j + 1 < m {
                        self.h[(j * nu + a, (j + 1) * nu + b)] -= md.s[(a, b)];
                        self.h[((j + 1) * nu + a, j * nu + b)] -= md.s[(a, b)];
                    }
                }
            }
        }
        for s in mu..self.nz {
            self.h[(s, s)] = self.settings.slack_quadratic;
        }
        // The upper triangle from the lower (which the adjoint recursion computed).
        for c in 0..self.nz {
            for r in c + 1..self.nz {
                self.h[(c, r)] = self.h[(r, c)];
            }
        }
        self.ain.fill(0.0);
        for (ri, row) in self.rows.iter().enumerate() {
            match *row {
                Row::Terminal(i) => {
                    for c in 0..mu {
                        self.ain[(ri, c)] = self.gamma[((n - 1) * nx + i, c)];
                    }
                }
                Row::UMax(j, i) => self.ain[(ri, j * nu + i)] = 1.0,
                Row::UMin(j, i) => self.ain[(ri, j * nu + i)] = -1.0,
                Row::XMax(k, i) | Row::XMin(k, i) => {
                    let sign = if matches!(row, Row::XMax(..)) { 1.0 } else { -1.0 };
                    for c in 0..mu {
                        self.ain[(ri, c)] = sign * self.gamma[((k - 1) * nx + i, c)];
                    }
                    let s = self.soft.iter().position(|&q| q == i).expect("soft component");
                    let col = match self.settings.slack_mode {
                        SlackMode::Shared => mu + s,
                        SlackMode::PerStage => mu + (k - 1) * self.soft.len() + s,
                    };
                    self.ain[(ri, col)] = -1.0;
                }
                Row::Slack(s) => self.ain[(ri, mu + s)] = -1.0,
            }
        }
        match self.settings.solver {
            MpcSolver::Clarabel => {
                self.check_definite()?;
                self.setup_clarabel()?;
            }
            // Its factorisation of H is the definiteness check.
            MpcSolver::CondensedActiveSet => self.setup_condensed()?,
            MpcSolver::DenseActiveSet => self.check_definite()?,
        }
        Ok(())
    }

    /// H positive definite, by a Cholesky factorisation in the preallocated workspace.
    fn check_definite(&mut self) -> Result<(), MpcError> {
        self.h_work.copy_from(&self.h);
        if cholesky_in_place(&mut self.h_work) { Ok(()) } else { Err(MpcError::NotConvex) }
    }

    /// A row's structural pattern: a state row at stage k sees the moves of stages < k
    /// (whatever their values, so an LTV update keeps the pattern); other rows their nonzeros.
    fn row_pattern(&self, ri: usize) -> impl Iterator<Item = usize> + '_ {
        let (n, m, nu) = (self.settings.horizon, self.settings.control_horizon, self.nu);
        let seen = match self.rows[ri] {
            Row::Terminal(_) => n.min(m) * nu,
            Row::XMax(k, _) | Row::XMin(k, _) => k.min(m) * nu,
            _ => 0,
        };
        (0..self.nz).filter(move |&c| c < seen || self.ain[(ri, c)] != 0.0)
    }

    fn setup_condensed(&mut self) -> Result<(), MpcError> {
        if let Backend::Condensed(cb) = &mut self.backend {
            // Same pattern (it depends on the sizes only): refresh the values in place.
            for ri in 0..self.rows.len() {
                for k in cb.rows.ptr[ri]..cb.rows.ptr[ri + 1] {
                    cb.rows.val[k] = self.ain[(ri, cb.rows.col[k])];
                }
            }
            if !cb.qp.set_hessian(&self.h) {
                return Err(MpcError::NotConvex);
            }
            cb.qp.set_rows(&cb.rows);
            cb.warm.clear();
            return Ok(());
        }
        let mut rows = SparseRows::default();
        rows.ptr.push(0);
        for ri in 0..self.rows.len() {
            for c in self.row_pattern(ri) {
                rows.col.push(c);
                rows.val.push(self.ain[(ri, c)]);
            }
            rows.ptr.push(rows.col.len());
        }
        let (n, m) = (self.settings.horizon, self.settings.control_horizon);
        let index: std::collections::HashMap<Row, usize> =
            self.rows.iter().enumerate().map(|(i, r)| (*r, i)).collect();
        let shift = self
            .rows
            .iter()
            .map(|r| {
                let [a, b] = r.shifted(n, m);
                let pick = |x: Option<Row>| x.and_then(|x| index.get(&x).copied()).unwrap_or(usize::MAX);
                [pick(a), pick(b)]
            })
            .collect();
        let mut qp = CondensedQp::new(self.nz, self.rows.len(), self.settings.qp_max_iter);
        if !qp.set_hessian(&self.h) {
            return Err(MpcError::NotConvex);
        }
        qp.set_rows(&rows);
        // At most two shifted rows per active row: no reallocation in `step`.
        let warm = Vec::with_capacity(2 * (self.rows.len() + self.nz));
        self.backend = Backend::Condensed(Box::new(CondensedBackend { qp, rows, shift, warm }));
        Ok(())
    }

    fn setup_clarabel(&mut self) -> Result<(), MpcError> {
        let nz = self.nz;
        let mu = self.settings.control_horizon * self.nu;
        if let Backend::Clarabel(cq) = &mut self.backend {
            // Same patterns: refresh the values in place (no allocation).
            let mut k = 0;
            for j in 0..nz {
                for i in 0..=j {
                    if j < mu || i == j {
                        cq.p_vals[k] = self.h[(i, j)];
                        k += 1;
                    }
                }
            }
            for (v, &(r, c)) in cq.a_vals.iter_mut().zip(&cq.a_pattern) {
                *v = self.ain[(r, c)];
            }
            cq.solver.update_P(&cq.p_vals).map_err(|e| MpcError::Qp(e.to_string()))?;
            cq.solver.update_A(&cq.a_vals).map_err(|e| MpcError::Qp(e.to_string()))?;
            return Ok(());
        }
        let nz = self.nz;
        let m = self.settings.control_horizon;
        let nu = self.nu;
        let mut p_vals = Vec::with_capacity(nz * (nz + 1) / 2);
        let mut colptr = vec![0usize; nz + 1];
        let mut rowval = Vec::new();
        for j in 0..nz {
            for i in 0..=j {
                // Dense upper triangle of the U block; the slack block is diagonal.
                if j < m * nu || i == j {
                    rowval.push(i);
                    p_vals.push(self.h[(i, j)]);
                }
            }
            colptr[j + 1] = rowval.len();
        }
        let mut a_pattern = Vec::new();
        for ri in 0..self.rows.len() {
            a_pattern.extend(self.row_pattern(ri).map(|c| (ri, c)));
        }
        a_pattern.sort_by_key(|&(r, c)| (c, r));
        a_pattern.dedup();
        let mut acol = vec![0usize; nz + 1];
        let mut arow = Vec::with_capacity(a_pattern.len());
        let mut a_vals = Vec::with_capacity(a_pattern.len());
        for &(r, c) in &a_pattern {
            arow.push(r);
            a_vals.push(self.ain[(r, c)]);
            acol[c + 1] += 1;
        }
        for j in 0..nz {
            acol[j + 1] += acol[j];
        }
        let p = CscMatrix::new(nz, nz, colptr, rowval, p_vals.clone());
        let a = CscMatrix::new(self.rows.len(), nz, acol, arow, a_vals.clone());
        let cones = [
            SupportedConeT::ZeroConeT(self.n_eq),
            SupportedConeT::NonnegativeConeT(self.rows.len() - self.n_eq),
        ];
        let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(self.settings.qp_max_iter as u32)
            .build()
            .map_err(|e| MpcError::Qp(e.to_string()))?;
        let q0 = vec![0.0; nz];
        let solver = DefaultSolver::new(&p, &q0, &a, &self.bvec, &cones, settings)
            .map_err(|e| MpcError::Qp(e.to_string()))?;
        self.backend =
            Backend::Clarabel(Box::new(ClarabelQp { solver, p_vals, q_vals: q0, a_pattern, a_vals }));
        Ok(())
    }

    /// Set the reference trajectory r_1..r_N: `r` holds N·n_x numbers, stage after stage.
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_reference(&mut self, r: &[f64]) -> Result<(), MpcError> {
        if r.len() != self.reference.len() {
            return Err(MpcError::Dimension {
                what: "reference",
                expected: self.reference.len(),
                got: r.len(),
            });
        }
        if !r.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("reference"));
        }
        self.reference.as_mut_slice().copy_from_slice(r);
        Ok(())
    }

    /// Set the same reference state (n_x numbers) at every stage.
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_reference_constant(&mut self, r: &[f64]) -> Result<(), MpcError> {
        if r.len() != self.nx {
            return Err(MpcError::Dimension { what: "reference state", expected: self.nx, got: r.len() });
        }
        if !r.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("reference"));
        }
        for chunk in self.reference.as_mut_slice().chunks_exact_mut(self.nx) {
            chunk.copy_from_slice(r);
        }
        Ok(())
    }

    /// Set the input reference u_ref (n_u numbers) that R weighs against (e.g. a trim input).
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_input_reference(&mut self, u: &[f64]) -> Result<(), MpcError> {
        if u.len() != self.nu {
            return Err(MpcError::Dimension { what: "input reference", expected: self.nu, got: u.len() });
        }
        if !u.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("input reference"));
        }
        self.u_ref.as_mut_slice().copy_from_slice(u);
        Ok(())
    }

    /// Change the input bounds (n_u numbers each, input units). Which bounds are finite is
    /// fixed at construction (it decides the QP's rows): a bound that was infinite must stay
    /// infinite and a finite one finite. Cheap: only the right-hand sides change.
    ///
    /// # Errors
    /// Wrong lengths, a change of finiteness, or lower > upper.
    pub fn set_input_bounds(&mut self, u_min: &[f64], u_max: &[f64]) -> Result<(), MpcError> {
        Self::check_bounds("u", &self.model.u_min, &self.model.u_max, u_min, u_max)?;
        self.model.u_min.as_mut_slice().copy_from_slice(u_min);
        self.model.u_max.as_mut_slice().copy_from_slice(u_max);
        Ok(())
    }

    /// Change the soft state bounds (n_x numbers each, state units), under the same rule as
    /// [`LinearMpc::set_input_bounds`].
    ///
    /// # Errors
    /// Wrong lengths, a change of finiteness, or lower > upper.
    pub fn set_state_bounds(&mut self, x_min: &[f64], x_max: &[f64]) -> Result<(), MpcError> {
        Self::check_bounds("x", &self.model.x_min, &self.model.x_max, x_min, x_max)?;
        self.model.x_min.as_mut_slice().copy_from_slice(x_min);
        self.model.x_max.as_mut_slice().copy_from_slice(x_max);
        Ok(())
    }

    fn check_bounds(
        what: &'static str,
        old_lo: &DVector<f64>,
        old_hi: &DVector<f64>,
        lo: &[f64],
        hi: &[f64],
    ) -> Result<(), MpcError> {
        for v in [lo, hi] {
            if v.len() != old_lo.len() {
                return Err(MpcError::Dimension { what, expected: old_lo.len(), got: v.len() });
            }
        }
        for i in 0..lo.len() {
            let same =
                lo[i].is_finite() == old_lo[i].is_finite() && hi[i].is_finite() == old_hi[i].is_finite();
            if !same || !(lo[i] <= hi[i]) || lo[i] == f64::INFINITY || hi[i] == f64::NEG_INFINITY {
                return Err(MpcError::Bounds { what, index: i });
            }
        }
        Ok(())
    }

    /// Set the previous input u_{−1} (for the Δu cost) when the applied input differs from
    /// [`LinearMpc::input`] (after saturation downstream, say). [`LinearMpc::step`] sets it to
    /// its own output otherwise.
    ///
    /// # Errors
    /// Wrong length or non-finite entries.
    pub fn set_previous_input(&mut self, u: &[f64]) -> Result<(), MpcError> {
        if u.len() != self.nu {
            return Err(MpcError::Dimension { what: "previous input", expected: self.nu, got: u.len() });
        }
        if !u.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("previous input"));
        }
        self.u_prev.as_mut_slice().copy_from_slice(u);
        Ok(())
    }

    /// One control step from the measured state x₀ (n_x numbers): update the QP's numbers,
    /// solve, and store the plan. No allocation after the first step with the dense backend.
    ///
    /// # Errors
    /// Wrong length or non-finite x₀ (a failed QP is a [`MpcStatus::Fallback`], not an error).
    pub fn step(&mut self, x0: &[f64]) -> Result<MpcStatus, MpcError> {
        let (nx, nu) = (self.nx, self.nu);
        let (n, m) = (self.settings.horizon, self.settings.control_horizon);
        let mu = m * nu;
        if x0.len() != nx {
            return Err(MpcError::Dimension { what: "x0", expected: nx, got: x0.len() });
        }
        if !x0.iter().all(|v| v.is_finite()) {
            return Err(MpcError::NonFinite("x0"));
        }
        self.x0.as_mut_slice().copy_from_slice(x0);
        // Free response f_k = A f_{k−1} + c, f_0 = x₀.
        for k in 0..n {
            for i in 0..nx {
                let mut v = self.model.c[i];
                for j in 0..nx {
                    let prev = if k == 0 { self.x0[j] } else { self.free[(k - 1) * nx + j] };
                    v += self.model.a[(i, j)] * prev;
                }
                self.free[k * nx + i] = v;
            }
        }
        self.dev.copy_from(&self.free);
        self.dev -= &self.reference;
        // g = ΓᵀQ̄(f − r) − R̄ u_ref − S u_prev (first block); ρ₁ on the slacks.
        adjoint(
            &self.model,
            n,
            m,
            1,
            self.dev.as_slice(),
            &mut self.adj,
            &mut self.gvec.as_mut_slice()[..mu],
        );
        self.r_uref.gemv(1.0, &self.model.r, &self.u_ref, 0.0);
        self.s_uprev.gemv(1.0, &self.model.s, &self.u_prev, 0.0);
        for j in 0..m {
            let mult = if j == m - 1 { (n - m + 1) as f64 } else { 1.0 };
            for i in 0..nu {
                self.gvec[j * nu + i] -= mult * self.r_uref[i];
            }
        }
        for i in 0..nu {
            self.gvec[i] -= self.s_uprev[i];
        }
        for s in mu..self.nz {
            self.gvec[s] = self.settings.slack_linear;
        }
        for (ri, row) in self.rows.iter().enumerate() {
            self.bvec[ri] = match *row {
                Row::Terminal(i) => self.reference[(n - 1) * nx + i] - self.free[(n - 1) * nx + i],
                Row::UMax(_, i) => self.model.u_max[i],
                Row::UMin(_, i) => -self.model.u_min[i],
                Row::XMax(k, i) => self.model.x_max[i] - self.free[(k - 1) * nx + i],
                Row::XMin(k, i) => self.free[(k - 1) * nx + i] - self.model.x_min[i],
                Row::Slack(_) => 0.0,
            };
        }
        // Finite inputs can still overflow (|x₀| ~ 1e300): no solver is handed non-finite data.
        let finite = self.gvec.iter().chain(&self.bvec).all(|v| v.is_finite());
        let outcome = if finite { self.solve_qp()? } else { Some(QpFailure::Numerical) };
        let status = match outcome {
            None => MpcStatus::Solved,
            Some(f) => {
                self.fallbacks += 1;
                self.fallback_plan();
                MpcStatus::Fallback(f)
            }
        };
        self.u_prev.as_mut_slice().copy_from_slice(&self.plan[..nu]);
        Ok(status)
    }

    /// Run the backend; on success copy the plan and slacks. `Some(reason)` on failure.
    fn solve_qp(&mut self) -> Result<Option<QpFailure>, MpcError> {
        let mu = self.settings.control_horizon * self.nu;
        match &mut self.backend {
            Backend::Condensed(cb) => {
                if !self.settings.warm_start {
                    cb.warm.clear();
                }
                let st = cb.qp.solve(&self.gvec, &cb.rows, &self.bvec, self.n_eq, &cb.warm);
                self.qp_iterations = cb.qp.iterations();
                cb.warm.clear();
                match st {
                    CqpStatus::Solved => {
                        let x = cb.qp.x();
                        self.plan.copy_from_slice(&x[..mu]);
                        self.slack.copy_from_slice(&x[mu..]);
                        self.has_plan = true;
                        for &a in cb.qp.active() {
                            cb.warm.extend(cb.shift[a].iter().copied().filter(|&t| t != usize::MAX));
                        }
                        Ok(None)
                    }
                    CqpStatus::Infeasible => Ok(Some(QpFailure::Infeasible)),
                    CqpStatus::MaxIterations => Ok(Some(QpFailure::MaxIterations)),
                }
            }
            Backend::Dense(qp) => {
                let st = qp
                    .solve(&self.h, self.gvec.as_slice(), &self.ain, &self.bvec, &self.kinds)
                    .map_err(|e| MpcError::Qp(e.to_string()))?;
                self.qp_iterations = qp.iterations();
                match st {
                    QpStatus::Solved => {
                        let x = qp.x();
                        self.plan.copy_from_slice(&x[..mu]);
                        self.slack.copy_from_slice(&x[mu..]);
                        self.has_plan = true;
                        Ok(None)
                    }
                    QpStatus::Infeasible => Ok(Some(QpFailure::Infeasible)),
                    QpStatus::MaxIterations => Ok(Some(QpFailure::MaxIterations)),
                    QpStatus::NotConvex => Ok(Some(QpFailure::Numerical)),
                }
            }
            Backend::Clarabel(cq) => {
                cq.q_vals.copy_from_slice(self.gvec.as_slice());
                cq.solver.update_q(&cq.q_vals).map_err(|e| MpcError::Qp(e.to_string()))?;
                cq.solver.update_b(&self.bvec).map_err(|e| MpcError::Qp(e.to_string()))?;
                cq.solver.solve();
                self.qp_iterations = cq.solver.solution.iterations as usize;
                match cq.solver.solution.status {
                    SolverStatus::Solved | SolverStatus::AlmostSolved => {
                        let x = &cq.solver.solution.x;
                        self.plan.copy_from_slice(&x[..mu]);
                        self.slack.copy_from_slice(&x[mu..]);
                        self.has_plan = true;
                        Ok(None)
                    }
                    SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                        Ok(Some(QpFailure::Infeasible))
                    }
                    SolverStatus::MaxIterations | SolverStatus::MaxTime => Ok(Some(QpFailure::MaxIterations)),
                    _ => Ok(Some(QpFailure::Numerical)),
                }
            }
        }
    }

    /// Shift the previous plan by one step (last move repeated); without one, u_ref clamped
    /// to the bounds.
    fn fallback_plan(&mut self) {
        let nu = self.nu;
        if self.has_plan {
            let len = self.plan.len();
            self.plan.copy_within(nu..len, 0);
        } else {
            for j in 0..self.settings.control_horizon {
                for i in 0..nu {
                    self.plan[j * nu + i] = self.u_ref[i].clamp(self.model.u_min[i], self.model.u_max[i]);
                }
            }
        }
        self.slack.fill(0.0);
    }

    /// The input to apply now, u₀ (n_u numbers).
    pub fn input(&self) -> &[f64] {
        &self.plan[..self.nu]
    }

    /// The planned moves u₀..u_{M−1}, stage after stage (M·n_u numbers).
    pub fn plan(&self) -> &[f64] {
        &self.plan
    }

    /// The slacks of the last solved step (state units): one per softly bounded component
    /// ([`SlackMode::Shared`]) or, per stage 1..N, one per component ([`SlackMode::PerStage`],
    /// stage after stage).
    pub fn slacks(&self) -> &[f64] {
        &self.slack
    }

    /// The state components that carry a slack, in [`LinearMpc::slacks`] order.
    pub fn soft_components(&self) -> &[usize] {
        &self.soft
    }

    /// The predicted states x₁..x_N of the current plan from the last x₀, stage after stage
    /// (N·n_x numbers). Allocates: for inspection, not the control loop.
    pub fn predicted_states(&self) -> Vec<f64> {
        let u = DVector::from_column_slice(&self.plan);
        (&self.free + &self.gamma * u).as_slice().to_vec()
    }

    /// Steps whose QP failed so that the shifted previous plan was applied.
    pub fn fallbacks(&self) -> usize {
        self.fallbacks
    }

    /// The QP solver's iterations in the last step.
    pub fn qp_iterations(&self) -> usize {
        self.qp_iterations
    }

    /// The number of QP variables n_z = M·n_u + n_s and constraint rows.
    pub fn qp_size(&self) -> (usize, usize) {
        (self.nz, self.rows.len())
    }

    /// The settings.
    pub fn settings(&self) -> &LinearMpcSettings {
        &self.settings
    }
}

/// out = ΓᵀQ̄d for a stacked state-space vector d = (d₁..d_N) (N·n_x numbers), out M·n_u
/// numbers, without forming Γ: the adjoint recursion v_k = W_k d_k + Aᵀv_{k+1} (v_{N+1} = 0,
/// W_k = Q, W_N = P, both symmetric) gives out_i = Bᵀv_{i+1} for the free moves i < M − 1 and
/// out_{M−1} = Bᵀ Σ_{t=M}^{N} v_t for the held one. The recursion stops at stage `k_min`
/// (d_k = 0 below it), so only the moves i ≥ k_min − 1 are written. `work`: 3·n_x numbers.
fn adjoint(md: &MpcModel, n: usize, m: usize, k_min: usize, d: &[f64], work: &mut [f64], out: &mut [f64]) {
    let (nx, nu) = (md.a.nrows(), md.b.ncols());
    let (v, rest) = work.split_at_mut(nx);
    let (tmp, vsum) = rest.split_at_mut(nx);
    v.fill(0.0);
    vsum.fill(0.0);
    let (a, b) = (md.a.as_slice(), md.b.as_slice());
    let pterm = md.p.as_ref().unwrap_or(&md.q);
    for k in (k_min.max(1)..=n).rev() {
        let w = if k == n { pterm.as_slice() } else { md.q.as_slice() };
        let dk = &d[(k - 1) * nx..k * nx];
        // Column i of A is row i of Aᵀ; W is symmetric: contiguous columns throughout.
        for i in 0..nx {
            let (ai, wi) = (&a[i * nx..(i + 1) * nx], &w[i * nx..(i + 1) * nx]);
            tmp[i] = ai.iter().zip(v.iter()).map(|(x, y)| x * y).sum::<f64>()
                + wi.iter().zip(dk).map(|(x, y)| x * y).sum::<f64>();
        }
        v.copy_from_slice(tmp);
        if k >= m {
            for (s, x) in vsum.iter_mut().zip(v.iter()) {
                *s += x;
            }
        } else {
            // Move i = k − 1 < M − 1.
            for c in 0..nu {
                out[(k - 1) * nu + c] =
                    b[c * nx..(c + 1) * nx].iter().zip(v.iter()).map(|(x, y)| x * y).sum();
            }
        }
    }
    for c in 0..nu {
        out[(m - 1) * nu + c] = b[c * nx..(c + 1) * nx].iter().zip(vsum.iter()).map(|(x, y)| x * y).sum();
    }
}
