//! Settings of the SQP solver ([`SqpSettings`], [`QpBackend`]) and what a solve reports
//! ([`Status`], [`IterationStats`], [`SqpReport`]).

use crate::ocp::OcpError;

/// The solver of the condensed elastic QP subproblem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum QpBackend {
    /// clarabel (interior point, sparse) on the slack formulation.
    Clarabel,
    /// The dense Goldfarb–Idnani dual active-set method of [`crate::ocp::dense::qp`] on the same QP
    /// with the slacks eliminated (elastic rows with multipliers bounded by the elastic
    /// penalty). A reduced Hessian it finds not positive definite (no curvature along some
    /// directions: a control entering linearly with a linear cost) gets a proximal term of
    /// 1e-4 times its diagonal scale and one more try; a QP it still does not solve goes to
    /// clarabel. The default: the condensed QP is small and dense, and an
    /// active-set method re-solves it in a few pivots where an interior point needs its full
    /// iteration count (the retrieval's warm re-solve, N = 32: 4 active-set iterations per QP
    /// against clarabel's 17; 0.78 ms against 5.1 ms for the whole re-solve).
    #[default]
    DenseActiveSet,
}

/// The Hessian of a real-time iteration ([`super::SqpSolver::rti_prepare`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RtiHessian {
    /// The exact Lagrangian Hessian (hyper-dual element blocks at the multipliers in hand),
    /// as the full solve's exact phase.
    Exact,
    /// Gauss–Newton when the NLP offers it ([`super::CondensedNlp::gauss_newton_rows`]: a
    /// running cost declared a sum of squares, [`crate::ocp::OcpCost::RESIDUALS`]): RᵀR from
    /// the residuals' first derivatives plus the exact curvature of the Mayer term, no
    /// constraint curvature — positive semidefinite, no multipliers needed, and its reduction
    /// RQ, (RQ)ᵀ(RQ) is rank-(N + 1) work instead of the full reduced product (acados' RTI
    /// default). The exact Hessian otherwise. The default.
    #[default]
    GaussNewton,
}

/// The null-space basis of a real-time iteration's condensed QP
/// ([`super::SqpSolver::rti_prepare`]). Both span the null space of J = [J_y J_w], so the
/// step is the same up to rounding whenever the reduced Hessian needs no regularisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RtiBasis {
    /// An orthonormal basis Q (CholeskyQR2 of Z, as the full solve uses): the reduced QP as
    /// well scaled as the Hessian itself.
    Orthonormal,
    /// Z = [−J_y⁻¹J_w; E] (E: the free components of w) with its columns scaled to unit
    /// norm, and the particular solution with zero change in w: the QP's variables are the
    /// (scaled) changes of the free independent variables — acados' full condensing. No
    /// orthonormalisation (a Gram product, its Cholesky, a triangular solve and the
    /// projections of the particular solution saved), and the bounds on w are coordinate
    /// rows. The column scaling removes the spread of the sensitivities' sizes, most of
    /// cond(Z): on the tether retrieval the reduced Hessian then needs the equality-row
    /// augmentation as rarely as with the orthonormal basis (without it, in two samples of
    /// three). The default.
    #[default]
    Coordinate,
}

/// Settings of the SQP solver (all fields documented with their default).
#[derive(Clone, Debug, PartialEq)]
pub struct SqpSettings {
    /// Maximum SQP iterations (default 100).
    pub max_iter: usize,
    /// Primal tolerance: constraint violation, in the constraints' units (default 1e-9).
    pub tol_primal: f64,
    /// Dual tolerance, relative to max(1, ‖∇f‖∞) (default 1e-8).
    pub tol_dual: f64,
    /// Complementarity tolerance, relative to max(1, |f|) (default 1e-8).
    pub tol_compl: f64,
    /// Penalty on the elastic slacks in the QP (default 1e6); must exceed the optimal
    /// multipliers' magnitude for the elastic QP to be exact.
    pub elastic_penalty: f64,
    /// Initial ℓ1 merit penalty and the floor it may come back down to (default 0.1); raised to
    /// 1.5·‖multipliers‖∞ as needed. A floor large against the cost makes the merit function
    /// reject good steps from feasible points (a parameter fit from p = 0: 87 iterations at 10,
    /// 6 at 0.1).
    pub merit_penalty: f64,
    /// Armijo sufficient-decrease constant (default 1e-4).
    pub armijo: f64,
    /// Smallest line-search step before giving up with `NumericalError` (default 1e-10).
    pub min_step: f64,
    /// Use the second-order correction of the dynamics on a rejected full step (default true).
    pub second_order_correction: bool,
    /// Largest Hessian regularisation δ before giving up (default 1e10).
    pub max_regularization: f64,
    /// QP (clarabel) feasibility and gap tolerance (default 1e-10).
    pub qp_tol: f64,
    /// QP (clarabel) iteration limit (default 100).
    pub qp_max_iter: u32,
    /// Let clarabel equilibrate the QP (scaling computed on the first QP, default true).
    pub qp_equilibrate: bool,
    /// Use first-order (least-squares) multiplier estimates λ = −J_y⁻ᵀ(∇_y f + G_yᵀμ) at
    /// each iterate for the Hessian instead of the previous QP's multipliers (the QP multipliers of a long step on unstable dynamics can be orders of magnitude off
    /// and make the Hessian needlessly indefinite; both agree at a KKT point). Default false.
    pub least_squares_multipliers: bool,
    /// Start with the Hessian of the objective alone (no constraint curvature) and switch to
    /// the exact Lagrangian Hessian once the primal residual is below
    /// [`exact_hessian_primal`](Self::exact_hessian_primal) after a full step (default true).
    pub objective_hessian_start: bool,
    /// Primal residual below which the exact Hessian is used (default 1e-3).
    pub exact_hessian_primal: f64,
    /// Bound screening: only bounds on w within this relative distance, r·(1 + |w_i|), of the
    /// iterate enter the QP, plus any bound a QP step would violate (added and the QP solved
    /// again, so the step is the full QP's). `None` keeps every bound row (default Some(0.5)).
    pub bound_screen: Option<f64>,
    /// In the exact-Hessian phase, when the exact reduced Hessian needs convexifying, take
    /// that step with the objective's Hessian instead (default false). Slower on problems
    /// where the convexified exact step works (the integral-form retrieval: 26 instead of 11
    /// iterations); before [`equality_augmentation`](Self::equality_augmentation) it was what
    /// made the differential-form retrieval converge (43 iterations; now 10 without it).
    pub indefinite_fallback: bool,
    /// The QP backend (default [`QpBackend::DenseActiveSet`]).
    pub qp_backend: QpBackend,
    /// When the reduced Hessian is indefinite or nearly singular, first add the
    /// augmented-Lagrangian term ½ Σ ρ_r (G_r Q d + e_r)² over the equality rows of g (zero
    /// with zero gradient on the QP's feasible set, so step and multipliers are the
    /// exact-Hessian ones) and only then δI (default true). This is what
    /// makes problems whose equality rows carry negative curvature converge at the Newton rate:
    /// the differential form's first defect row, terminal conditions with a free final time.
    pub equality_augmentation: bool,
    /// A trust region on the step in w, for starts far from a solution (default true). After
    /// a line search that cuts the step, the next QPs bound every free w_i to
    /// w_i ± r·(1 + |w_i|), r the relative step that was accepted (while a radius is in force,
    /// a cut at most halves it); each full step doubles r, and beyond 1e3 the region is lifted.
    /// The minimum-norm correction of the dynamics residual is scaled to fit (only the fraction
    /// θ of the linearised residual is removed, Vardi's relaxation; the merit model counts the
    /// rest), a rejected step retries from the same point with a tenth of the radius, and
    /// infeasibility is not declared while a radius is in force. It never activates while full
    /// steps are accepted (the retrieval from its default guess and every warm start run
    /// exactly as without it). From poor guesses it keeps steps where the linearisation holds:
    /// the retrieval at N = 16, 32, 64 from three poor guesses converges in all 9 cases
    /// (9–42 iterations) against 5 of 9 without it; the differential form's retrieval takes
    /// 12 iterations instead of 10.
    pub trust_region: bool,
    /// The Hessian of a real-time iteration (default [`RtiHessian::GaussNewton`]); a full
    /// solve always uses the exact one after its objective-Hessian start.
    pub rti_hessian: RtiHessian,
    /// The null-space basis of a real-time iteration (default [`RtiBasis::Coordinate`]); a
    /// full solve always uses the orthonormal one.
    pub rti_basis: RtiBasis,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_primal: 1e-9,
            tol_dual: 1e-8,
            tol_compl: 1e-8,
            elastic_penalty: 1e6,
            merit_penalty: 0.1,
            armijo: 1e-4,
            min_step: 1e-10,
            second_order_correction: true,
            max_regularization: 1e10,
            qp_tol: 1e-10,
            qp_max_iter: 100,
            qp_equilibrate: true,
            least_squares_multipliers: false,
            objective_hessian_start: true,
            exact_hessian_primal: 1e-3,
            bound_screen: Some(0.5),
            indefinite_fallback: false,
            qp_backend: QpBackend::default(),
            equality_augmentation: true,
            trust_region: true,
            rti_hessian: RtiHessian::default(),
            rti_basis: RtiBasis::default(),
        }
    }
}

impl SqpSettings {
    /// Check every field's range.
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), OcpError> {
        let pos = |v: f64, field: &'static str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(OcpError::InvalidSettings { field, reason: format!("must be finite and > 0, got {v}") })
            }
        };
        if self.max_iter == 0 {
            return Err(OcpError::InvalidSettings { field: "max_iter", reason: "must be ≥ 1".into() });
        }
        pos(self.tol_primal, "tol_primal")?;
        pos(self.tol_dual, "tol_dual")?;
        pos(self.tol_compl, "tol_compl")?;
        pos(self.elastic_penalty, "elastic_penalty")?;
        pos(self.merit_penalty, "merit_penalty")?;
        pos(self.min_step, "min_step")?;
        pos(self.max_regularization, "max_regularization")?;
        pos(self.qp_tol, "qp_tol")?;
        pos(self.exact_hessian_primal, "exact_hessian_primal")?;
        if let Some(r) = self.bound_screen {
            pos(r, "bound_screen")?;
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return Err(OcpError::InvalidSettings {
                field: "armijo",
                reason: format!("must be in (0, 0.5), got {}", self.armijo),
            });
        }
        if self.qp_max_iter == 0 {
            return Err(OcpError::InvalidSettings { field: "qp_max_iter", reason: "must be ≥ 1".into() });
        }
        Ok(())
    }
}

/// How an SQP solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// The termination tests passed.
    Converged,
    /// `max_iter` iterations without convergence.
    MaxIterations,
    /// The constraints cannot be satisfied (a stationary point of the ℓ1 infeasibility).
    Infeasible,
    /// Line search failure, singular dynamics Jacobian, regularisation limit or QP failure.
    NumericalError,
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max_iterations",
            Status::Infeasible => "infeasible",
            Status::NumericalError => "numerical_error",
        })
    }
}

/// Statistics of one SQP iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct IterationStats {
    /// Objective at the iterate.
    pub cost: f64,
    /// Primal residual (constraint violation).
    pub primal: f64,
    /// Scaled dual residual.
    pub dual: f64,
    /// Scaled complementarity residual.
    pub compl: f64,
    /// Accepted step length (0 on the last, converged iterate).
    pub alpha: f64,
    /// Hessian regularisation δ used.
    pub regularization: f64,
    /// Merit penalty ρ.
    pub penalty: f64,
    /// Interior-point iterations of the QP.
    pub qp_iterations: u32,
    /// The second-order correction was accepted.
    pub soc: bool,
}

/// The result of [`super::SqpSolver::solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct SqpReport {
    /// How the solve ended.
    pub status: Status,
    /// SQP iterations (QPs solved).
    pub iterations: usize,
    /// Objective at the returned point.
    pub cost: f64,
    /// Final primal residual.
    pub primal: f64,
    /// Final scaled dual residual.
    pub dual: f64,
    /// Final scaled complementarity residual.
    pub compl: f64,
    /// Total QP interior-point iterations.
    pub qp_iterations: u32,
}

impl SqpReport {
    /// The largest of the three KKT residuals.
    pub fn kkt(&self) -> f64 {
        self.primal.max(self.dual).max(self.compl)
    }

    /// Record the iterations so far, the cost and residuals of an iterate and the QP total.
    pub(super) fn record(&mut self, iterations: usize, cost: f64, st: &IterationStats, qp_total: u32) {
        self.iterations = iterations;
        self.cost = cost;
        self.primal = st.primal;
        self.dual = st.dual;
        self.compl = st.compl;
        self.qp_iterations = qp_total;
    }
}
