//! Settings, model data, statuses and errors of the linear MPC.

use super::*;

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

    pub(super) fn check(&self) -> Result<(usize, usize), MpcError> {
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
