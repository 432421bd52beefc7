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

mod build;
mod settings;
mod update;

use build::adjoint;
pub use settings::{
    LinearMpcSettings, MpcError, MpcModel, MpcSolver, MpcStatus, QpFailure, SlackMode, Terminal,
};

use crate::config::{InvalidField, check};
use crate::control::mpc_qp::{CondensedQp, CqpStatus, SparseRows, cholesky_in_place};
use crate::ocp::{DenseQp, DenseQpSettings, QpStatus, RowKind};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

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
