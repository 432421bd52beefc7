//! A sequential quadratic programming (SQP) solver for NLPs in *condensable* form, with
//! clarabel or a dense Goldfarb–Idnani active-set solver ([`super::qp_dense`]) as the QP
//! backend ([`QpBackend`]).
//!
//! # The NLP ([`CondensedNlp`])
//!
//! Variables z = (y, w): y ∈ ℝ^{ny} dependent (the states of a transcription), w ∈ ℝ^{nw}
//! independent (initial state, controls, …):
//!
//! minimise f(y, w) s.t. c(y, w) = 0 (ny equations with ∂c/∂y square and nonsingular),
//! g_L ≤ g(y, w) ≤ g_U, w_L ≤ w ≤ w_U.
//!
//! # One iteration
//!
//! 1. Linearise; with J_y = ∂c/∂y factorised ([`super::DenseLu`] for the LGL transcription), the steps satisfying c + J_y dy + J_w dw = 0 are
//!    dz = zp + Q d: Q an orthonormal basis (CholeskyQR of [S; I], S = −J_y⁻¹J_w restricted to
//!    the free components of w) of the null space of the linearised dynamics, zp the minimum-norm
//!    particular solution. Orthonormalising matters: for unstable dynamics S grows like the
//!    state-transition matrix and the plain reduced QP would be hopelessly ill-conditioned.
//! 2. Reduced Hessian H_r = Qᵀ∇²ℒ Q of the Lagrangian ℒ = f + λᵀc + μᵀg (dual numbers, element
//!    blocks): the objective's Hessian alone until the iterate is nearly feasible after a full
//!    step, then the exact one (the multipliers of a far-off iterate of an unstable problem can
//!    be huge); plus δI until a Cholesky factorisation succeeds (convexity for clarabel) and an
//!    adaptive proximal term that grows when the line search cuts the step.
//! 3. Elastic QP (clarabel): min ½dᵀH_r d + g_rᵀd + ρ_e Σ(p+n) s.t.
//!    g_L ≤ g + G zp + G Q d + p − n ≤ g_U, w_L ≤ w + zp_w + Q_w d ≤ w_U, p, n ≥ 0. Always
//!    feasible; slacks that stay positive at the elastic penalty ρ_e flag an infeasible
//!    linearisation.
//! 4. Multipliers: μ, ν from the QP, λ = −J_y⁻ᵀ(∇_y f + (∇²ℒ dz)_y + G_yᵀμ).
//! 5. ℓ1 merit φ = f + ρ(‖c‖₁ + Σ violations of g), ρ ≥ 1.5‖(λ, μ)‖∞ (and allowed back down
//!    when ten times too large); Armijo backtracking; on a rejected full step a second-order
//!    correction (the QP again with the constraint offsets c(z+dz) − J dz, g(z+dz) − G dz).
//!    After a cut step, a trust region on w bounds the next QPs
//!    ([`SqpSettings::trust_region`]).
//!
//! # Termination (defaults in [`SqpSettings`])
//!
//! Converged when, at the current iterate with the QP's multipliers: the primal residual
//! max(‖c‖∞, max violation of g and of the bounds) ≤ `tol_primal`; the dual residual
//! ‖Qᵀ(∇f + Gᵀμ + Eᵀν)‖∞ ≤ `tol_dual`·max(1, ‖∇f‖∞) (the reduced gradient; the c-part vanishes on Q);
//! and complementarity max |multiplier × distance to its bound| ≤ `tol_compl`·max(1, |f|).
//! The same test is first tried at each new iterate right after it is linearised, with the
//! multipliers of the step that led there (λ re-estimated from y-stationarity, the previous
//! iterate's Q): when it passes, the solve ends without condensing or a QP — the last,
//! confirming iteration of an SQP costs one linearisation.
//! Infeasible when the linearised violation cannot be reduced (stationary point of the ℓ1
//! infeasibility) on two consecutive iterations while the violation exceeds `tol_primal`.

use super::OcpError;
use super::dense_lu;
use super::qp_dense::{DenseQp, DenseQpSettings, QpStatus, RowKind};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::linalg::householder;
use nalgebra::{DMatrix, DVector, Reflection, Unit};

/// An NLP whose equality constraints c(y, w) = 0 determine the dependent variables y; see the
/// [module documentation](self). Implemented by [`super::LglTranscription`]; implement it for
/// other transcriptions (e.g. multiple shooting) to reuse the solver.
pub trait CondensedNlp {
    /// Number of dependent variables (and of equations c).
    fn ny(&self) -> usize;
    /// Number of independent variables.
    fn nw(&self) -> usize;
    /// Number of general constraints g.
    fn ng(&self) -> usize;
    /// Bounds on w (±∞ for none; equal for fixed).
    fn w_bounds(&self, lo: &mut [f64], hi: &mut [f64]);
    /// Bounds on g (±∞ for none; equal for equalities).
    fn g_bounds(&self, lo: &mut [f64], hi: &mut [f64]);
    /// Objective value; fills c (length ny) and g (length ng).
    ///
    /// # Errors
    /// A non-finite value.
    fn eval(&mut self, y: &[f64], w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<f64, OcpError>;
    /// First derivatives at (y, w): the objective gradient (length ny + nw, y first), J_w = ∂c/∂w
    /// (ny × nw) and ∂g/∂(y, w) (ng × (ny + nw)); J_y = ∂c/∂y is kept for
    /// [`solve_jy`](Self::solve_jy) (which may factorise it then, lazily). Returns `false` when
    /// J_y is known to be singular; a singular J_y found later makes the solves non-finite.
    ///
    /// # Errors
    /// A non-finite value.
    fn linearize(
        &mut self,
        y: &[f64],
        w: &[f64],
        grad: &mut [f64],
        jw: &mut DMatrix<f64>,
        gjac: &mut DMatrix<f64>,
    ) -> Result<bool, OcpError>;
    /// Overwrite `b` (ny × k) with J_y⁻¹ b, using the last factorisation.
    fn solve_jy(&mut self, b: &mut DMatrix<f64>);
    /// Overwrite `b` (length ny) with J_y⁻ᵀ b.
    fn solve_jy_t(&mut self, b: &mut DVector<f64>);
    /// out = J_yᵀ v at the last linearisation, if the implementation keeps J_y (returns
    /// `false`, the default, when it does not). Lets the solver certify a KKT point without
    /// factorising J_y.
    fn jy_transpose_mul(&self, v: &[f64], out: &mut [f64]) -> bool {
        let _ = (v, out);
        false
    }
    /// The Lagrangian Hessian's element structure: each block is a list of indices into
    /// z = (y, w) (y first); the Hessian is the sum of the dense blocks on these indices.
    fn hess_blocks(&self) -> Vec<Vec<usize>>;
    /// The element Hessians of ℒ = f + λᵀc + μᵀg at (y, w), one per block of
    /// [`hess_blocks`](Self::hess_blocks), written in place.
    ///
    /// # Errors
    /// A non-finite value.
    fn hess_values(
        &mut self,
        y: &[f64],
        w: &[f64],
        lambda: &[f64],
        mu: &[f64],
        blocks: &mut [DMatrix<f64>],
    ) -> Result<(), OcpError>;
}

/// The solver of the condensed elastic QP subproblem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum QpBackend {
    /// clarabel (interior point, sparse) on the slack formulation.
    Clarabel,
    /// The dense Goldfarb–Idnani dual active-set method of [`super::qp_dense`] on the same QP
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

/// The result of [`SqpSolver::solve`].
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
}

/// Row kinds of the elastic QP (for the multiplier bookkeeping).
#[derive(Clone, Copy, Debug)]
enum Row {
    WUp(usize),
    WLo(usize),
    GEq(usize),
    GUp(usize),
    GLo(usize),
    SlackP(usize),
    SlackN(usize),
}

/// The SQP solver and its workspace (allocated for one problem size, reused across solves:
/// the QP's sparsity pattern and clarabel's symbolic factorisation are built once).
pub struct SqpSolver {
    settings: SqpSettings,
    ny: usize,
    nw: usize,
    ng: usize,
    nf: usize,
    free: Vec<usize>,
    /// Dependent variables.
    pub y: Vec<f64>,
    /// Independent variables.
    pub w: Vec<f64>,
    /// Multipliers of c.
    pub lambda: Vec<f64>,
    /// Multipliers of g.
    pub mu: Vec<f64>,
    /// Multipliers of the bounds on w.
    pub nu: Vec<f64>,
    /// Per-iteration statistics of the last solve.
    pub stats: Vec<IterationStats>,
    have_duals: bool,
    warm: bool,
    wlo: Vec<f64>,
    whi: Vec<f64>,
    glo: Vec<f64>,
    ghi: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
    grad: Vec<f64>,
    jw: DMatrix<f64>,
    gjac: DMatrix<f64>,
    rhs: DMatrix<f64>,
    hr: DMatrix<f64>,
    gr: DVector<f64>,
    gred: DMatrix<f64>,
    zfull: DMatrix<f64>,
    // Householder scalars of the in-place QR of `zfull` (the fallback of CholeskyQR2).
    qr_diag: Vec<f64>,
    // Gram matrix / Cholesky factor of CholeskyQR2 (nf × nf).
    gram: DMatrix<f64>,
    // Qᵀ and (HQ)ᵀ (nf × (ny + nw)): rows of Q contiguous for the element-block products.
    qt: DMatrix<f64>,
    hqt: DMatrix<f64>,
    // The augmented reduced Hessian (nf × nf), workspace of `regularize`, and the weights ρ_r
    // of the equality rows in it (0 when not augmented).
    haug: DMatrix<f64>,
    aug_rho: Vec<f64>,
    qbasis: DMatrix<f64>,
    vtmp: DVector<f64>,
    rtmp: DVector<f64>,
    g0: DVector<f64>,
    zp: DVector<f64>,
    blocks_idx: Vec<Vec<usize>>,
    blocks: Vec<DMatrix<f64>>,
    hz: Vec<f64>,
    dz: Vec<f64>,
    zero_lambda: Vec<f64>,
    zero_mu: Vec<f64>,
    dz_main: Vec<f64>,
    zp_main: DVector<f64>,
    g0_main: DVector<f64>,
    gr_main: DVector<f64>,
    lam_rhs: DVector<f64>,
    yt: Vec<f64>,
    wt: Vec<f64>,
    ct: Vec<f64>,
    gt: Vec<f64>,
    corr: DMatrix<f64>,
    // QP data.
    rows: Vec<Row>,
    n_zero: usize,
    aq: DMatrix<f64>,
    a_pattern: Vec<(usize, usize)>,
    a_vals: Vec<f64>,
    p_vals: Vec<f64>,
    q_vals: Vec<f64>,
    b_vals: Vec<f64>,
    qp: Option<DefaultSolver<f64>>,
    up_in: Vec<bool>,
    lo_in: Vec<bool>,
    // The QP's bounds on w: the true bounds, intersected with the trust region's box
    // w ± tr·(1 + |w|) when it is active (`tr` finite).
    qlo: Vec<f64>,
    qhi: Vec<f64>,
    tr: f64,
    qp_x: Vec<f64>,
    qp_z: Vec<f64>,
    // Dense backend data: rows a d ≤ b (an elastic equality is two rows).
    dense: Option<DenseQp>,
    dq_a: DMatrix<f64>,
    dq_b: Vec<f64>,
    dq_kinds: Vec<RowKind>,
}

impl std::fmt::Debug for SqpSolver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SqpSolver").field("ny", &self.ny).field("nw", &self.nw).field("ng", &self.ng).finish()
    }
}

fn l1_violation(v: &[f64], lo: &[f64], hi: &[f64]) -> (f64, f64) {
    let (mut s, mut m) = (0.0, 0.0f64);
    for i in 0..v.len() {
        let e = (lo[i] - v[i]).max(v[i] - hi[i]).max(0.0);
        s += e;
        m = m.max(e);
    }
    (s, m)
}

/// The proximal weight, relative to the reduced Hessian's diagonal scale, that makes a QP
/// the dense solver found not strictly convex solvable (see `solve_qp_dense`).
const FLAT_FLOOR: f64 = 1e-4;

impl SqpSolver {
    /// A solver sized for `nlp`.
    ///
    /// # Errors
    /// Invalid settings.
    pub fn new<N: CondensedNlp + ?Sized>(nlp: &N, settings: SqpSettings) -> Result<Self, OcpError> {
        settings.validate()?;
        let (ny, nw, ng) = (nlp.ny(), nlp.nw(), nlp.ng());
        let mut wlo = vec![0.0; nw];
        let mut whi = vec![0.0; nw];
        let mut glo = vec![0.0; ng];
        let mut ghi = vec![0.0; ng];
        nlp.w_bounds(&mut wlo, &mut whi);
        nlp.g_bounds(&mut glo, &mut ghi);
        // Free independent variables (fixed ones, lo = hi, stay at their value: they do not
        // enter the null-space basis, so their curvature never needs regularising).
        let free: Vec<usize> = (0..nw).filter(|&i| wlo[i] < whi[i]).collect();
        let nf = free.len();
        let blocks_idx = nlp.hess_blocks();
        let blocks = blocks_idx.iter().map(|b| DMatrix::zeros(b.len(), b.len())).collect();
        let nq = nf + 2 * ng;
        let up_in = whi.iter().map(|v| v.is_finite()).collect();
        let lo_in = wlo.iter().map(|v| v.is_finite()).collect();
        let (qlo, qhi) = (wlo.clone(), whi.clone());
        let mut out = Self {
            settings,
            ny,
            nw,
            ng,
            nf,
            free,
            y: vec![0.0; ny],
            w: vec![0.0; nw],
            lambda: vec![0.0; ny],
            mu: vec![0.0; ng],
            nu: vec![0.0; nw],
            stats: Vec::new(),
            have_duals: false,
            warm: false,
            wlo,
            whi,
            glo,
            ghi,
            c: vec![0.0; ny],
            g: vec![0.0; ng],
            grad: vec![0.0; ny + nw],
            jw: DMatrix::zeros(ny, nw),
            gjac: DMatrix::zeros(ng, ny + nw),
            rhs: DMatrix::zeros(ny, nf + 1),
            hr: DMatrix::zeros(nf, nf),
            gr: DVector::zeros(nf),
            gred: DMatrix::zeros(ng, nf),
            zfull: DMatrix::zeros(ny + nw, nf),
            qr_diag: vec![0.0; nf],
            gram: DMatrix::zeros(nf, nf),
            qt: DMatrix::zeros(nf, ny + nw),
            hqt: DMatrix::zeros(nf, ny + nw),
            haug: DMatrix::zeros(nf, nf),
            aug_rho: vec![0.0; ng],
            qbasis: DMatrix::zeros(ny + nw, nf),
            vtmp: DVector::zeros(ny + nw),
            rtmp: DVector::zeros(nf),
            g0: DVector::zeros(ng),
            zp: DVector::zeros(ny + nw),
            blocks_idx,
            blocks,
            hz: vec![0.0; ny + nw],
            dz: vec![0.0; ny + nw],
            zero_lambda: vec![0.0; ny],
            zero_mu: vec![0.0; ng],
            dz_main: vec![0.0; ny + nw],
            zp_main: DVector::zeros(ny + nw),
            g0_main: DVector::zeros(ng),
            gr_main: DVector::zeros(nf),
            lam_rhs: DVector::zeros(ny),
            yt: vec![0.0; ny],
            wt: vec![0.0; nw],
            ct: vec![0.0; ny],
            gt: vec![0.0; ng],
            corr: DMatrix::zeros(ny, 1),
            rows: Vec::new(),
            n_zero: 0,
            aq: DMatrix::zeros(0, nq),
            a_pattern: Vec::new(),
            a_vals: Vec::new(),
            p_vals: vec![0.0; nf * (nf + 1) / 2],
            q_vals: vec![0.0; nq],
            b_vals: Vec::new(),
            qp: None,
            up_in,
            lo_in,
            qlo,
            qhi,
            tr: f64::INFINITY,
            qp_x: vec![0.0; nq],
            qp_z: Vec::new(),
            dense: None,
            dq_a: DMatrix::zeros(0, nf),
            dq_b: Vec::new(),
            dq_kinds: Vec::new(),
        };
        if out.settings.qp_backend == QpBackend::DenseActiveSet {
            out.dense = Some(DenseQp::new(nf, DenseQpSettings::default())?);
        }
        out.set_rows();
        Ok(out)
    }

    /// Build the elastic QP's rows (zero cone first, then the nonnegative cone) for the bound
    /// rows currently screened in, its sparsity pattern, and drop the clarabel instance (its
    /// structure changed).
    fn set_rows(&mut self) {
        let (nw, ng, nf) = (self.nw, self.ng, self.nf);
        let mut rows = Vec::new();
        for r in 0..ng {
            if self.glo[r] == self.ghi[r] {
                rows.push(Row::GEq(r));
            }
        }
        let n_zero = rows.len();
        for i in 0..nw {
            if self.wlo[i] < self.whi[i] {
                if self.up_in[i] {
                    rows.push(Row::WUp(i));
                }
                if self.lo_in[i] {
                    rows.push(Row::WLo(i));
                }
            }
        }
        for r in 0..ng {
            if self.glo[r] < self.ghi[r] {
                if self.ghi[r].is_finite() {
                    rows.push(Row::GUp(r));
                }
                if self.glo[r].is_finite() {
                    rows.push(Row::GLo(r));
                }
            }
        }
        for r in 0..ng {
            rows.push(Row::SlackP(r));
            rows.push(Row::SlackN(r));
        }
        let nq = nf + 2 * ng;
        let m = rows.len();
        let mut a_pattern = Vec::new();
        for col in 0..nq {
            for (ri, row) in rows.iter().enumerate() {
                let nz = match *row {
                    Row::WUp(_) | Row::WLo(_) => col < nf,
                    Row::GEq(r) | Row::GUp(r) | Row::GLo(r) => {
                        col < nf || col == nf + r || col == nf + ng + r
                    }
                    Row::SlackP(r) => col == nf + r,
                    Row::SlackN(r) => col == nf + ng + r,
                };
                if nz {
                    a_pattern.push((ri, col));
                }
            }
        }
        self.rows = rows;
        self.n_zero = n_zero;
        self.a_pattern = a_pattern;
        self.aq = DMatrix::zeros(m, nq);
        self.b_vals = vec![0.0; m];
        self.qp_z = vec![0.0; m];
        self.qp = None;
        let md: usize = self
            .rows
            .iter()
            .map(|r| match r {
                Row::GEq(_) => 2,
                Row::SlackP(_) | Row::SlackN(_) => 0,
                _ => 1,
            })
            .sum();
        self.dq_a = DMatrix::zeros(md, nf);
        self.dq_b = vec![0.0; md];
        self.dq_kinds = vec![RowKind::Le; md];
    }

    /// The QP's bounds on w: the true bounds within the trust region's box.
    fn update_qp_bounds(&mut self) {
        for i in 0..self.nw {
            let r = self.tr * (1.0 + self.w[i].abs());
            self.qlo[i] = self.wlo[i].max(self.w[i] - r);
            self.qhi[i] = self.whi[i].min(self.w[i] + r);
        }
    }

    /// Screen the bound rows on w: keep those within `bound_screen`·(1 + |w_i|) of the
    /// iterate (all of them when screening is off). Rebuilds the rows if the set changed.
    fn screen_bounds(&mut self) {
        let mut changed = false;
        for i in 0..self.nw {
            let (up, lo) = match self.settings.bound_screen {
                None => (self.qhi[i].is_finite(), self.qlo[i].is_finite()),
                Some(r) => {
                    let reach = r * (1.0 + self.w[i].abs());
                    (self.qhi[i] - self.w[i] <= reach, self.w[i] - self.qlo[i] <= reach)
                }
            };
            if up != self.up_in[i] || lo != self.lo_in[i] {
                changed = true;
                self.up_in[i] = up;
                self.lo_in[i] = lo;
            }
        }
        if changed {
            self.set_rows();
        }
    }

    /// Solve the QP with the screened bound rows; if the step violates a bound left out, add
    /// it and solve again (the relaxed QP's solution is the full QP's solution once it
    /// satisfies every bound: the QP is convex).
    fn solve_qp_screened(&mut self, rho: f64) -> Result<Option<u32>, OcpError> {
        let (ny, nw, nf) = (self.ny, self.nw, self.nf);
        let mut total = 0;
        loop {
            let Some(it) = self.solve_qp(rho)? else {
                // A QP that fails with bounds left out may be unbounded only without them (a
                // direction of no curvature, e.g. a free final time at a cold start): retry
                // with every bound row.
                let all = (0..nw).all(|i| {
                    self.up_in[i] == self.qhi[i].is_finite() && self.lo_in[i] == self.qlo[i].is_finite()
                });
                if all {
                    return Ok(None);
                }
                for i in 0..nw {
                    self.up_in[i] = self.qhi[i].is_finite();
                    self.lo_in[i] = self.qlo[i].is_finite();
                }
                self.set_rows();
                continue;
            };
            total += it;
            let mut changed = false;
            for i in 0..nw {
                if self.up_in[i] && self.lo_in[i] {
                    continue;
                }
                let mut step = self.zp[ny + i];
                for j in 0..nf {
                    step += self.qbasis[(ny + i, j)] * self.qp_x[j];
                }
                let wi = self.w[i] + step;
                let tol = 1e-12 * (1.0 + self.w[i].abs());
                if !self.up_in[i] && self.qhi[i].is_finite() && wi > self.qhi[i] + tol {
                    self.up_in[i] = true;
                    changed = true;
                }
                if !self.lo_in[i] && self.qlo[i].is_finite() && wi < self.qlo[i] - tol {
                    self.lo_in[i] = true;
                    changed = true;
                }
            }
            if !changed {
                return Ok(Some(total));
            }
            self.set_rows();
        }
    }

    /// The settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Forget the dual variables (the next solve estimates λ from stationarity and starts with
    /// μ = ν = 0).
    pub fn reset_duals(&mut self) {
        self.have_duals = false;
        self.warm = false;
        self.mu.iter_mut().for_each(|v| *v = 0.0);
        self.nu.iter_mut().for_each(|v| *v = 0.0);
        self.lambda.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Keep μ and ν from the last solve but re-estimate λ on the next one (for a warm start
    /// after the problem moved, e.g. a shifted horizon); the next solve counts as warm (exact
    /// Hessian from the first iteration).
    pub fn reset_lambda(&mut self) {
        self.have_duals = false;
        self.warm = true;
        self.lambda.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Use the multipliers now in [`lambda`](Self::lambda), [`mu`](Self::mu),
    /// [`nu`](Self::nu) as they are on the next solve (a warm start).
    pub fn keep_duals(&mut self) {
        self.have_duals = true;
        self.warm = true;
    }

    /// Re-read the bounds on w and g from `nlp` (after changing e.g. the initial state).
    ///
    /// # Errors
    /// [`OcpError::Dimension`] when the set of fixed components of w changes (build a new
    /// solver for a problem with a different structure).
    pub fn refresh_bounds<N: CondensedNlp + ?Sized>(&mut self, nlp: &N) -> Result<(), OcpError> {
        let (mut wlo, mut whi) = (self.wlo.clone(), self.whi.clone());
        let (mut glo, mut ghi) = (self.glo.clone(), self.ghi.clone());
        nlp.w_bounds(&mut wlo, &mut whi);
        nlp.g_bounds(&mut glo, &mut ghi);
        let free: Vec<usize> = (0..self.nw).filter(|&i| wlo[i] < whi[i]).collect();
        let same_kind = |lo: &[f64], hi: &[f64], lo0: &[f64], hi0: &[f64]| {
            (0..lo.len()).all(|i| {
                (lo[i] == hi[i]) == (lo0[i] == hi0[i])
                    && lo[i].is_finite() == lo0[i].is_finite()
                    && hi[i].is_finite() == hi0[i].is_finite()
            })
        };
        if free != self.free
            || !same_kind(&wlo, &whi, &self.wlo, &self.whi)
            || !same_kind(&glo, &ghi, &self.glo, &self.ghi)
        {
            return Err(OcpError::Dimension { what: "bound structure", expected: self.nf, got: free.len() });
        }
        self.qlo.clone_from(&wlo);
        self.qhi.clone_from(&whi);
        self.wlo = wlo;
        self.whi = whi;
        self.glo = glo;
        self.ghi = ghi;
        Ok(())
    }

    fn check_dims<N: CondensedNlp + ?Sized>(&self, nlp: &N) -> Result<(), OcpError> {
        for (what, e, g) in [("ny", self.ny, nlp.ny()), ("nw", self.nw, nlp.nw()), ("ng", self.ng, nlp.ng())]
        {
            if e != g {
                return Err(OcpError::Dimension { what, expected: e, got: g });
            }
        }
        Ok(())
    }

    fn merit(&self, f: f64, c: &[f64], g: &[f64], rho: f64) -> f64 {
        let vc: f64 = c.iter().map(|v| v.abs()).sum();
        let (vg, _) = l1_violation(g, &self.glo, &self.ghi);
        f + rho * (vc + vg)
    }

    /// Solve from the primal point in [`y`](Self::y), [`w`](Self::w) (w is first projected
    /// onto its bounds) and, if a previous solve left them, the multipliers (warm start).
    ///
    /// # Errors
    /// Dimension mismatch, non-finite values from the callbacks, or a QP setup failure.
    pub fn solve<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Result<SqpReport, OcpError> {
        self.check_dims(nlp)?;
        if self.y.iter().chain(&self.w).any(|v| !v.is_finite()) {
            return Err(OcpError::NonFinite { what: "initial guess" });
        }
        let (ny, nw, ng, nf) = (self.ny, self.nw, self.ng, self.nf);
        for i in 0..nw {
            self.w[i] = self.w[i].clamp(self.wlo[i], self.whi[i]);
        }
        self.stats.clear();
        self.stats.reserve(self.settings.max_iter + 1);
        self.tr = f64::INFINITY;
        let mut rho = self.settings.merit_penalty;
        let mut f = nlp.eval(&self.y, &self.w, &mut self.c, &mut self.g)?;
        let mut stall = 0usize;
        // Adaptive proximal weight (relative to the reduced Hessian's diagonal scale): grows
        // when the line search cuts the step, shrinks when full steps are accepted.
        let mut prox = 0.0f64;
        // A warm start (multipliers from a previous solve) uses the exact Hessian at once.
        let mut exact_phase = !self.settings.objective_hessian_start || self.warm;
        let mut last_primal = f64::INFINITY;
        let mut last_full = false;
        let mut qp_total = 0u32;
        let mut report = SqpReport {
            status: Status::MaxIterations,
            iterations: 0,
            cost: f,
            primal: f64::INFINITY,
            dual: f64::INFINITY,
            compl: f64::INFINITY,
            qp_iterations: 0,
        };
        for iter in 0..self.settings.max_iter {
            // 1. Linearise and condense.
            if !nlp.linearize(&self.y, &self.w, &mut self.grad, &mut self.jw, &mut self.gjac)? {
                report.status = Status::NumericalError;
                break;
            }
            // A KKT point already, with the multipliers of the step that led here? (Saves the
            // condensing, the Hessian and the QP of a last, confirming iteration.)
            if self.have_duals
                && let Some(st) = self.kkt_at_iterate(nlp, f)
            {
                report.iterations = iter;
                report.cost = f;
                report.primal = st.primal;
                report.dual = st.dual;
                report.compl = st.compl;
                report.qp_iterations = qp_total;
                report.status = Status::Converged;
                self.stats.push(st);
                self.warm = true;
                return Ok(report);
            }
            // Only the free columns of J_w enter S.
            self.rhs.column_mut(0).copy_from_slice(&self.c);
            for (jf, &j) in self.free.iter().enumerate() {
                self.rhs.column_mut(jf + 1).copy_from(&self.jw.column(j));
            }
            nlp.solve_jy(&mut self.rhs);
            // rhs column 0 = −a, columns 1.. = −S.
            self.rhs.as_mut_slice().iter_mut().for_each(|v| *v = -*v);
            if !super::all_finite(self.rhs.as_slice()) {
                report.status = Status::NumericalError;
                break;
            }
            // Orthonormal basis Q of the null space of J = [J_y J_w]: thin QR of Z = [S; I].
            // (Z itself is badly conditioned for unstable dynamics: S grows like the state
            // transition matrix; Q keeps the reduced QP well scaled.)
            self.zfull.as_mut_slice().fill(0.0);
            self.zfull.view_mut((0, 0), (ny, nf)).copy_from(&self.rhs.columns(1, nf));
            for (jf, &j) in self.free.iter().enumerate() {
                self.zfull[(ny + j, jf)] = 1.0;
            }
            self.null_space_basis();
            if !super::all_finite(self.qbasis.as_slice()) {
                report.status = Status::NumericalError;
                break;
            }
            // Minimum-norm particular solution zp of J dz = −c and the offsets g0 = g + G zp.
            for v in 0..ny {
                self.corr[(v, 0)] = -self.rhs[(v, 0)];
            }
            self.offsets_from_corr();
            // With a trust region, only the fraction θ of the linearised dynamics residual that
            // fits in it is removed (Vardi / Byrd–Omojokun relaxation).
            let mut theta = 1.0;
            if self.settings.trust_region && self.tr.is_finite() {
                let zs = (0..ny + nw).fold(0.0f64, |m, v| {
                    let z = if v < ny { self.y[v] } else { self.w[v - ny] };
                    m.max(self.zp[v].abs() / (1.0 + z.abs()))
                });
                if zs > 0.8 * self.tr {
                    theta = 0.8 * self.tr / zs;
                    self.zp.scale_mut(theta);
                }
            }
            self.g0.copy_from_slice(&self.g);
            self.g0.gemv(1.0, &self.gjac, &self.zp, 1.0);
            self.reduce_constraint_jacobian();
            // First-iteration multiplier estimate from y-stationarity.
            if !self.have_duals || self.settings.least_squares_multipliers {
                self.estimate_lambda(nlp);
                self.have_duals = true;
            }
            // 2. Exact Lagrangian Hessian blocks and the reduced Hessian.
            // Far from a solution the multipliers of an unstable problem can be huge and make
            // the exact Hessian strongly indefinite: use the objective's Hessian alone
            // (Gauss–Newton for least-squares costs) until the iterate is nearly feasible and
            // the steps are full, then the exact Lagrangian Hessian (quadratic convergence).
            if !exact_phase && last_primal <= self.settings.exact_hessian_primal && last_full {
                exact_phase = true;
            }
            if exact_phase {
                nlp.hess_values(&self.y, &self.w, &self.lambda, &self.mu, &mut self.blocks)?;
            } else {
                self.zero_lambda.iter_mut().for_each(|v| *v = 0.0);
                self.zero_mu.iter_mut().for_each(|v| *v = 0.0);
                nlp.hess_values(&self.y, &self.w, &self.zero_lambda, &self.zero_mu, &mut self.blocks)?;
            }
            self.reduce_hessian();
            self.linear_term();
            let Some((mut delta, mut convexified)) = self.regularize(prox) else {
                report.status = Status::NumericalError;
                break;
            };
            if exact_phase && convexified && self.settings.indefinite_fallback {
                // The exact reduced Hessian is indefinite here (not yet in the region of
                // second-order sufficiency): take this step with the objective's Hessian.
                self.zero_lambda.iter_mut().for_each(|v| *v = 0.0);
                self.zero_mu.iter_mut().for_each(|v| *v = 0.0);
                nlp.hess_values(&self.y, &self.w, &self.zero_lambda, &self.zero_mu, &mut self.blocks)?;
                self.reduce_hessian();
                self.linear_term();
                let Some(r) = self.regularize(prox) else {
                    report.status = Status::NumericalError;
                    break;
                };
                (delta, convexified) = r;
            }
            let _ = convexified;
            // 3. The elastic QP.
            self.update_qp_bounds();
            self.screen_bounds();
            let qp_iters = match self.solve_qp_screened(rho)? {
                Some(it) => it,
                None => {
                    report.status = Status::NumericalError;
                    break;
                }
            };
            qp_total += qp_iters;
            // The slacks' linearised violation (the step in w is qp_x[..nf]).
            let v_lin: f64 = self.qp_x[nf..].iter().map(|v| v.max(0.0)).sum();
            // Multipliers μ, ν from the QP duals.
            self.mu.iter_mut().for_each(|v| *v = 0.0);
            self.nu.iter_mut().for_each(|v| *v = 0.0);
            for (ri, row) in self.rows.iter().enumerate() {
                let z = self.qp_z[ri];
                match *row {
                    Row::WUp(i) => self.nu[i] += z,
                    Row::WLo(i) => self.nu[i] -= z,
                    Row::GEq(r) | Row::GUp(r) => self.mu[r] += z,
                    Row::GLo(r) => self.mu[r] -= z,
                    Row::SlackP(_) | Row::SlackN(_) => {}
                }
            }
            // Residuals at the current iterate.
            let (vc1, mc) = (
                self.c.iter().map(|v| v.abs()).sum::<f64>(),
                self.c.iter().fold(0.0f64, |m, v| m.max(v.abs())),
            );
            let (vg1, mg) = l1_violation(&self.g, &self.glo, &self.ghi);
            let (_, mw) = l1_violation(&self.w, &self.wlo, &self.whi);
            let primal = mc.max(mg).max(mw);
            let gscale = self.grad.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for v in 0..ny + nw {
                self.vtmp[v] = self.grad[v];
            }
            for r in 0..ng {
                if self.mu[r] != 0.0 {
                    for v in 0..ny + nw {
                        self.vtmp[v] += self.gjac[(r, v)] * self.mu[r];
                    }
                }
            }
            for j in 0..nw {
                self.vtmp[ny + j] += self.nu[j];
            }
            self.rtmp.gemv_tr(1.0, &self.qbasis, &self.vtmp, 0.0);
            let mut dual = self.rtmp.amax();
            dual /= gscale;
            let compl = self.complementarity(f);
            let mut st = IterationStats {
                cost: f,
                primal,
                dual,
                compl,
                alpha: 0.0,
                regularization: delta,
                penalty: rho,
                qp_iterations: qp_iters,
                soc: false,
            };
            report.iterations = iter + 1;
            report.cost = f;
            report.primal = primal;
            report.dual = dual;
            report.compl = compl;
            report.qp_iterations = qp_total;
            if primal <= self.settings.tol_primal
                && dual <= self.settings.tol_dual
                && compl <= self.settings.tol_compl
            {
                self.estimate_lambda(nlp);
                self.stats.push(st);
                report.status = Status::Converged;
                self.warm = true;
                return Ok(report);
            }
            // Infeasibility: the linearised violation cannot be reduced.
            let v0 = vc1 + vg1;
            // (Not while a trust region limits the step: the violation may be reducible
            // beyond it.)
            if primal > self.settings.tol_primal
                && self.tr.is_infinite()
                && v_lin > 0.5 * self.settings.tol_primal * (ng.max(1) as f64)
                && v0 - v_lin <= 1e-6 * v0.max(1e-12)
            {
                stall += 1;
                if stall >= 2 {
                    self.stats.push(st);
                    report.status = Status::Infeasible;
                    return Ok(report);
                }
            } else {
                stall = 0;
            }
            // 4. Full step dz = zp + Q d and the dynamics multipliers.
            self.step_from_qp();
            self.hess_times_dz();
            for k in 0..ny {
                let mut s = self.grad[k] + self.hz[k];
                for r in 0..ng {
                    s += self.gjac[(r, k)] * self.mu[r];
                }
                self.lam_rhs[k] = -s;
            }
            nlp.solve_jy_t(&mut self.lam_rhs);
            let lam_new = self.lam_rhs.as_slice().to_vec();
            // 5. Merit penalty and line search.
            let mult = lam_new.iter().chain(&self.mu).fold(0.0f64, |m, v| m.max(v.abs()));
            if rho < 1.5 * mult {
                rho = (1.5 * mult).max(2.0 * rho);
            } else if rho > 10.0 * (1.5 * mult).max(self.settings.merit_penalty) {
                // Let a penalty inflated by transient multipliers come back down.
                rho = (rho / 10.0).max(1.5 * mult).max(self.settings.merit_penalty);
            }
            st.penalty = rho;
            let phi0 = f + rho * v0;
            let gdz: f64 = self.grad.iter().zip(&self.dz).map(|(a, b)| a * b).sum();
            let mut dphi = gdz - rho * (v0 - v_lin - (1.0 - theta) * vc1);
            if dphi > 0.0 {
                dphi = -dphi.abs();
            }
            let mut alpha = 1.0;
            let mut accepted = false;
            while alpha >= self.settings.min_step {
                for v in 0..ny {
                    self.yt[v] = self.y[v] + alpha * self.dz[v];
                }
                for j in 0..nw {
                    self.wt[j] = (self.w[j] + alpha * self.dz[ny + j]).clamp(self.wlo[j], self.whi[j]);
                }
                let ft = nlp.eval(&self.yt, &self.wt, &mut self.ct, &mut self.gt);
                let phit = match ft {
                    Ok(ft) => Some((ft, self.merit(ft, &self.ct, &self.gt, rho))),
                    Err(OcpError::NonFinite { .. }) => None,
                    Err(e) => return Err(e),
                };
                if let Some((ft, phit)) = phit {
                    if phit <= phi0 + self.settings.armijo * alpha * dphi {
                        f = ft;
                        accepted = true;
                    } else if alpha == 1.0 && self.settings.second_order_correction {
                        // Second-order correction: the QP again with the constraints' offsets
                        // c(z+dz) − J dz = c(z+dz) + c(z) and g(z+dz) − G dz.
                        if let Some(fs) = self.second_order_correction(nlp, rho, phi0, dphi)? {
                            f = fs;
                            accepted = true;
                            st.soc = true;
                        }
                    }
                }
                if accepted {
                    break;
                }
                alpha *= 0.5;
            }
            if self.settings.trust_region {
                // The relative w-step taken; a cut step sets the radius to what was accepted,
                // full steps let it grow back.
                let full =
                    (0..nw).fold(0.0f64, |m, j| m.max(self.dz[ny + j].abs() / (1.0 + self.w[j].abs())));
                if !accepted {
                    self.tr = 0.1 * full.min(self.tr);
                } else if alpha < 1.0 {
                    // Halve a radius that was in force; else the step that was accepted.
                    self.tr = if self.tr.is_finite() {
                        (alpha * full).max(0.5 * self.tr)
                    } else {
                        (alpha * full).max(1e-8)
                    };
                } else if self.tr.is_finite() {
                    self.tr = if self.tr > 1e3 { f64::INFINITY } else { 2.0 * self.tr };
                }
            }
            st.alpha = if accepted { alpha } else { 0.0 };
            last_full = accepted && alpha == 1.0;
            last_primal = primal;
            if accepted && alpha == 1.0 {
                prox = if prox < 1e-10 { 0.0 } else { prox * 0.1 };
            } else if !accepted || alpha < 0.5 {
                prox = (prox * 10.0).max(1e-6);
            }
            self.stats.push(st);
            if !accepted {
                // With a trust region: try again from the same point with a smaller one.
                if self.settings.trust_region && self.tr > 1e-8 {
                    continue;
                }
                report.status = Status::NumericalError;
                break;
            }
            std::mem::swap(&mut self.y, &mut self.yt);
            std::mem::swap(&mut self.w, &mut self.wt);
            std::mem::swap(&mut self.c, &mut self.ct);
            std::mem::swap(&mut self.g, &mut self.gt);
            self.lambda.copy_from_slice(&lam_new);
            report.cost = f;
        }
        Ok(report)
    }

    /// From `corr` = J_y⁻¹·(residual) (overwritten by the solve), the minimum-norm particular
    /// solution zp = za − Q Qᵀ za with za = (−corr, 0).
    fn offsets_from_corr(&mut self) {
        let (ny, nw) = (self.ny, self.nw);
        for v in 0..ny + nw {
            self.zp[v] = if v < ny { -self.corr[(v, 0)] } else { 0.0 };
        }
        self.rtmp.gemv_tr(1.0, &self.qbasis, &self.zp, 0.0);
        self.zp.gemv(-1.0, &self.qbasis, &self.rtmp, 1.0);
    }

    /// Scaled complementarity max |multiplier × distance to its bound| / max(1, |f|) at the
    /// iterate, for the current μ, ν.
    fn complementarity(&self, f: f64) -> f64 {
        let mut compl = 0.0f64;
        for r in 0..self.ng {
            if self.glo[r] < self.ghi[r] {
                let m = self.mu[r];
                let dist = if m > 0.0 { self.ghi[r] - self.g[r] } else { self.g[r] - self.glo[r] };
                if dist.is_finite() {
                    compl = compl.max((m * dist).abs());
                }
            }
        }
        for i in 0..self.nw {
            if self.wlo[i] < self.whi[i] {
                let m = self.nu[i];
                let dist = if m > 0.0 { self.whi[i] - self.w[i] } else { self.w[i] - self.wlo[i] };
                if dist.is_finite() {
                    compl = compl.max((m * dist).abs());
                }
            }
        }
        compl / f.abs().max(1.0)
    }

    /// The termination test at a freshly linearised iterate with the μ, ν in hand (those of
    /// the QP whose step led here), before any condensing: primal residual, complementarity,
    /// and the dual residual as the main test's reduced gradient, Qᵀr with
    /// r = ∇f + Jᵀλ + Gᵀμ + Eᵀν. λ is the step's own multiplier when the NLP offers J_yᵀ
    /// products ([`CondensedNlp::jy_transpose_mul`]: no factorisation needed), else
    /// λ̂ = −J_y⁻ᵀ(∇_y f + G_yᵀμ) (then r_y = 0). Q is the previous iterate's basis, which differs
    /// from the current one by the size of the step — tiny when this test can pass. On success
    /// λ is kept and the iterate's statistics are returned.
    fn kkt_at_iterate<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N, f: f64) -> Option<IterationStats> {
        let (ny, ng) = (self.ny, self.ng);
        let mc = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (_, mg) = l1_violation(&self.g, &self.glo, &self.ghi);
        let (_, mw) = l1_violation(&self.w, &self.wlo, &self.whi);
        let primal = mc.max(mg).max(mw);
        if !(primal <= self.settings.tol_primal) {
            return None;
        }
        let compl = self.complementarity(f);
        if !(compl <= self.settings.tol_compl) {
            return None;
        }
        for k in 0..ny {
            let mut s = self.grad[k];
            for r in 0..ng {
                s += self.gjac[(r, k)] * self.mu[r];
            }
            self.lam_rhs[k] = -s;
        }
        let gscale = self.grad.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        // With J_yᵀ products: r_y = ∇_y f + G_yᵀμ + J_yᵀλ for the λ of the step that led here
        // (no factorisation); the test passes only if that λ is already good enough.
        self.vtmp.fill(0.0);
        if nlp.jy_transpose_mul(&self.lambda, self.hz.as_mut_slice()) {
            for k in 0..ny {
                self.vtmp[k] = self.hz[k] - self.lam_rhs[k];
            }
            self.lam_rhs.copy_from_slice(&self.lambda);
        } else {
            nlp.solve_jy_t(&mut self.lam_rhs);
        }
        // r_w = ∇_w f + J_wᵀλ + G_wᵀμ + ν, then Q_prevᵀ r.
        for &j in &self.free {
            let mut r = self.grad[ny + j] + self.nu[j] + self.jw.column(j).dot(&self.lam_rhs);
            for q in 0..ng {
                r += self.gjac[(q, ny + j)] * self.mu[q];
            }
            self.vtmp[ny + j] = r;
        }
        self.rtmp.gemv_tr(1.0, &self.qbasis, &self.vtmp, 0.0);
        let mut dual = self.rtmp.amax();
        dual /= gscale;
        if !(dual <= self.settings.tol_dual) {
            return None;
        }
        self.lambda.copy_from_slice(self.lam_rhs.as_slice());
        Some(IterationStats {
            cost: f,
            primal,
            dual,
            compl,
            alpha: 0.0,
            regularization: 0.0,
            penalty: 0.0,
            qp_iterations: 0,
            soc: false,
        })
    }

    /// gr += Σ ρ_r (G_r Q)ᵀ e_r, e_r = g0_r − g_L,r: the linear part of the equality-row
    /// augmentation of [`regularize`](Self::regularize) (none when it is off).
    fn add_augmented_linear_term(&mut self) {
        for r in 0..self.ng {
            let rho = self.aug_rho[r];
            if rho != 0.0 {
                let e = self.g0[r] - self.glo[r];
                for j in 0..self.nf {
                    self.gr[j] += rho * self.gred[(r, j)] * e;
                }
            }
        }
    }

    /// dz = zp + Q d, d = the QP's step (`qp_x[..nf]`).
    fn step_from_qp(&mut self) {
        self.dz.copy_from_slice(self.zp.as_slice());
        let mut dz = nalgebra::DVectorViewMut::from_slice(&mut self.dz, self.ny + self.nw);
        dz.gemv(1.0, &self.qbasis, &nalgebra::DVectorView::from_slice(&self.qp_x[..self.nf], self.nf), 1.0);
    }

    /// gr = Qᵀ(∇f + H zp) (overwrites `dz` and `hz`).
    fn linear_term(&mut self) {
        self.dz.copy_from_slice(self.zp.as_slice());
        self.hess_times_dz();
        for v in 0..self.ny + self.nw {
            self.vtmp[v] = self.grad[v] + self.hz[v];
        }
        self.gr.gemv_tr(1.0, &self.qbasis, &self.vtmp, 0.0);
    }

    /// Try the second-order-corrected full step; on success the trial point (yt, wt, ct, gt)
    /// holds it and its objective is returned. Restores `dz` either way.
    fn second_order_correction<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        rho: f64,
        phi0: f64,
        dphi: f64,
    ) -> Result<Option<f64>, OcpError> {
        let (ny, nw) = (self.ny, self.nw);
        self.dz_main.copy_from_slice(&self.dz);
        for v in 0..ny {
            self.corr[(v, 0)] = self.ct[v] + self.c[v];
        }
        nlp.solve_jy(&mut self.corr);
        // The main step's zp, g0, gr are kept in the `_main` buffers and swapped back below.
        self.zp_main.copy_from(&self.zp);
        self.g0_main.copy_from(&self.g0);
        self.gr_main.copy_from(&self.gr);
        self.offsets_from_corr();
        // g offset: g(z+dz) − G dz + G zp_soc.
        for r in 0..self.ng {
            let mut s = self.gt[r];
            for v in 0..ny + nw {
                s += self.gjac[(r, v)] * (self.zp[v] - self.dz_main[v]);
            }
            self.g0[r] = s;
        }
        self.linear_term();
        self.add_augmented_linear_term();
        let mut out = None;
        if self.solve_qp_screened(rho)?.is_some() {
            self.step_from_qp();
            for v in 0..ny {
                self.yt[v] = self.y[v] + self.dz[v];
            }
            for j in 0..nw {
                self.wt[j] = (self.w[j] + self.dz[ny + j]).clamp(self.wlo[j], self.whi[j]);
            }
            match nlp.eval(&self.yt, &self.wt, &mut self.ct, &mut self.gt) {
                Ok(fs) => {
                    if self.merit(fs, &self.ct, &self.gt, rho) <= phi0 + self.settings.armijo * dphi {
                        out = Some(fs);
                    }
                }
                Err(OcpError::NonFinite { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        std::mem::swap(&mut self.zp, &mut self.zp_main);
        std::mem::swap(&mut self.g0, &mut self.g0_main);
        std::mem::swap(&mut self.gr, &mut self.gr_main);
        self.dz.copy_from_slice(&self.dz_main);
        Ok(out)
    }

    /// λ = −J_y⁻ᵀ(∇_y f + G_yᵀμ) (the y-stationarity estimate; needs a current factorisation).
    fn estimate_lambda<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) {
        for k in 0..self.ny {
            let mut s = self.grad[k];
            for r in 0..self.ng {
                s += self.gjac[(r, k)] * self.mu[r];
            }
            self.lam_rhs[k] = -s;
        }
        nlp.solve_jy_t(&mut self.lam_rhs);
        if self.lam_rhs.iter().all(|v| v.is_finite()) {
            self.lambda.copy_from_slice(self.lam_rhs.as_slice());
        }
    }

    /// hz = H dz by the element blocks.
    fn hess_times_dz(&mut self) {
        self.hz.iter_mut().for_each(|v| *v = 0.0);
        for (idx, h) in self.blocks_idx.iter().zip(&self.blocks) {
            for (a, &ia) in idx.iter().enumerate() {
                let mut s = 0.0;
                for (b, &ib) in idx.iter().enumerate() {
                    s += h[(a, b)] * self.dz[ib];
                }
                self.hz[ia] += s;
            }
        }
    }

    /// `qbasis` = an orthonormal basis of the range of `zfull` = [S; E] (E: the free
    /// components of w, so ZᵀZ = SᵀS + I and σ_min(Z) ≥ 1). CholeskyQR: Q = Z L⁻ᵀ with
    /// L Lᵀ = ZᵀZ, all matrix products. Q is orthonormal to ε·cond(Z)²; a second pass (on Q)
    /// when that exceeds ~1e-6 (the pivots of L spread by more than 1e5) restores it to rounding
    /// (CholeskyQR2). Any basis of the null space gives the same SQP step; orthonormality only
    /// keeps the reduced QP well scaled. Beyond cond(Z) ≈ 1e7 (Gram matrix numerically
    /// singular) the Householder QR of `zfull`, in place (`zfull` is overwritten).
    fn null_space_basis(&mut self) {
        let ny = self.ny;
        self.qbasis.copy_from(&self.zfull);
        // Gram matrix SᵀS + I from the S rows only.
        dense_lu::gemm_tn_top(&mut self.gram, &self.zfull, ny);
        for i in 0..self.nf {
            self.gram[(i, i)] += 1.0;
        }
        let ok = match dense_lu::cholesky_lower(&mut self.gram) {
            Some(ratio) if ratio > 1e-7 => {
                dense_lu::right_solve_lower_t(&mut self.qbasis, &self.gram);
                ratio > 1e-5 || {
                    dense_lu::gemm_tn(&mut self.gram, &self.qbasis, &self.qbasis);
                    let again = dense_lu::cholesky_lower(&mut self.gram).is_some();
                    if again {
                        dense_lu::right_solve_lower_t(&mut self.qbasis, &self.gram);
                    }
                    again
                }
            }
            _ => false,
        };
        if ok {
            return;
        }
        let nf = self.zfull.ncols().min(self.zfull.nrows());
        for i in 0..nf {
            self.qr_diag[i] = householder::clear_column_unchecked(&mut self.zfull, i, 0, None);
        }
        self.qbasis.fill_with_identity();
        for i in (0..nf).rev() {
            let axis = self.zfull.view_range(i.., i);
            let refl = Reflection::new(Unit::new_unchecked(axis), 0.0);
            let mut rows = self.qbasis.view_range_mut(i.., i..);
            refl.reflect_with_sign(&mut rows, self.qr_diag[i].signum());
        }
    }

    /// `gred` = G Q over the nonzeros of G only (its rows are mostly bounds and terminal
    /// conditions: a few entries each).
    fn reduce_constraint_jacobian(&mut self) {
        let (ng, nf) = (self.ng, self.nf);
        let ld = self.qbasis.nrows();
        let gs = self.gjac.as_slice();
        let qs = self.qbasis.as_slice();
        let out = self.gred.as_mut_slice();
        out.fill(0.0);
        for v in 0..ld {
            for (r, &a) in gs[v * ng..(v + 1) * ng].iter().enumerate() {
                if a != 0.0 {
                    for j in 0..nf {
                        out[r + j * ng] += a * qs[v + j * ld];
                    }
                }
            }
        }
    }

    /// H_r = Qᵀ H Q: (HQ)ᵀ by the element blocks, as axpys of contiguous rows of Q (from Qᵀ),
    /// skipping the blocks' zero entries; then one matrix product Qᵀ (HQ).
    fn reduce_hessian(&mut self) {
        let nf = self.nf;
        let ld = self.qbasis.nrows();
        {
            let qs = self.qbasis.as_slice();
            let qts = self.qt.as_mut_slice();
            for j in 0..nf {
                for (v, &q) in qs[j * ld..(j + 1) * ld].iter().enumerate() {
                    qts[j + v * nf] = q;
                }
            }
        }
        let qts = self.qt.as_slice();
        let hqs = self.hqt.as_mut_slice();
        hqs.fill(0.0);
        for (idx, h) in self.blocks_idx.iter().zip(&self.blocks) {
            for (a, &ia) in idx.iter().enumerate() {
                let dst = &mut hqs[ia * nf..(ia + 1) * nf];
                for (b, &ib) in idx.iter().enumerate() {
                    let c = h[(a, b)];
                    if c != 0.0 {
                        for (d, &q) in dst.iter_mut().zip(&qts[ib * nf..(ib + 1) * nf]) {
                            *d += c * q;
                        }
                    }
                }
            }
        }
        dense_lu::gemm_nt(&mut self.hr, &self.qt, &self.hqt);
        // Symmetrise against rounding.
        for i in 0..nf {
            for j in 0..i {
                let m = 0.5 * (self.hr[(i, j)] + self.hr[(j, i)]);
                self.hr[(i, j)] = m;
                self.hr[(j, i)] = m;
            }
        }
    }

    /// Add δI to H_r until a Cholesky factorisation (of H_r + tiny·I) succeeds; returns δ.
    fn regularize(&mut self, prox: f64) -> Option<(f64, bool)> {
        let nw = self.nf;
        let scale = (0..nw).fold(1.0f64, |m, i| m.max(self.hr[(i, i)].abs()));
        let tiny = 1e-12 * scale;
        let base = prox * scale;
        // The unmodified Hessian (plus the proximal term) first: the usual case.
        let plain = self.shifted_cholesky(false, base + tiny);
        // Indefinite on the equality rows' directions only? Add ½ Σ ρ_r (G_r Q d + e_r)² over
        // the equality rows of g (e_r their linearised residual at d = 0): zero with zero
        // gradient on the QP's feasible set, so neither the step nor the multipliers change,
        // and the reduced Hessian becomes positive definite whenever it is on the null space of
        // those rows (Finsler). ρ_r makes each term's diagonal `scale` times 1, 10, 100, 1000;
        // only then δI. Also when nearly singular (cond ≳ 1e10): e.g. no curvature along a
        // free final time that only the terminal rows tie down.
        self.aug_rho.iter_mut().for_each(|v| *v = 0.0);
        if self.settings.equality_augmentation && self.n_zero > 0 && plain.is_none_or(|ratio| ratio < 1e-5) {
            self.haug.copy_from(&self.hr);
            for inc in [1.0, 9.0, 90.0, 900.0] {
                for ri in 0..self.n_zero {
                    let Row::GEq(r) = self.rows[ri] else { continue };
                    // Rows (numerically) without a component in the null space carry no
                    // curvature to fix (and a huge ρ_r would wreck the QP's scaling).
                    let nrm2 = self.gred.row(r).norm_squared();
                    if !(nrm2 > 1e-16 * scale) {
                        continue;
                    }
                    let rho = inc * scale / nrm2;
                    self.aug_rho[r] += rho;
                    let g = self.gred.row(r).transpose();
                    self.haug.ger(rho, &g, &g, 1.0);
                }
                if self.shifted_cholesky(true, base + tiny).is_some() {
                    self.hr.copy_from(&self.haug);
                    self.add_to_diagonal(base);
                    self.add_augmented_linear_term();
                    return Some((base, false));
                }
            }
            self.aug_rho.iter_mut().for_each(|v| *v = 0.0);
        }
        let mut delta = base;
        let mut convexified = false;
        if plain.is_none() {
            loop {
                convexified = true;
                delta = if delta <= base { base + 1e-8 * scale } else { base + (delta - base) * 4.0 };
                if delta > self.settings.max_regularization {
                    return None;
                }
                if self.shifted_cholesky(false, delta + tiny).is_some() {
                    break;
                }
            }
        }
        self.add_to_diagonal(delta);
        Some((delta, convexified))
    }

    /// Cholesky factorisation (into `gram`) of the reduced Hessian — the augmented one in
    /// `haug` if `augmented` — plus `shift`·I; the ratio of its extreme pivots, `None` when not
    /// positive definite.
    fn shifted_cholesky(&mut self, augmented: bool, shift: f64) -> Option<f64> {
        self.gram.copy_from(if augmented { &self.haug } else { &self.hr });
        for i in 0..self.nf {
            self.gram[(i, i)] += shift;
        }
        dense_lu::cholesky_lower(&mut self.gram)
    }

    /// H_r += v·I.
    fn add_to_diagonal(&mut self, v: f64) {
        if v != 0.0 {
            for i in 0..self.nf {
                self.hr[(i, i)] += v;
            }
        }
    }

    /// Fill and solve the elastic QP with the dense active-set solver; `None` when it did not
    /// solve it (the caller falls back to clarabel). Fills `qp_x` (step and slacks) and `qp_z`
    /// (the duals of the clarabel rows) exactly as the clarabel path does.
    fn solve_qp_dense(&mut self) -> Result<Option<u32>, OcpError> {
        let (ny, nf, ng) = (self.ny, self.nf, self.ng);
        let rho_e = self.settings.elastic_penalty;
        let Some(qp) = self.dense.as_mut() else { return Ok(None) };
        let mut k = 0;
        for row in &self.rows {
            match *row {
                Row::WUp(i) => {
                    for j in 0..nf {
                        self.dq_a[(k, j)] = self.qbasis[(ny + i, j)];
                    }
                    self.dq_b[k] = self.qhi[i] - self.w[i] - self.zp[ny + i];
                    self.dq_kinds[k] = RowKind::Le;
                    k += 1;
                }
                Row::WLo(i) => {
                    for j in 0..nf {
                        self.dq_a[(k, j)] = -self.qbasis[(ny + i, j)];
                    }
                    self.dq_b[k] = self.w[i] + self.zp[ny + i] - self.qlo[i];
                    self.dq_kinds[k] = RowKind::Le;
                    k += 1;
                }
                Row::GEq(r) | Row::GUp(r) | Row::GLo(r) => {
                    let (sign, b) = match *row {
                        Row::GUp(_) => (1.0, self.ghi[r] - self.g0[r]),
                        _ => (-1.0, self.g0[r] - self.glo[r]),
                    };
                    let pair = if matches!(row, Row::GEq(_)) { 2 } else { 1 };
                    for (q, sg) in [(0, sign), (1, -sign)].into_iter().take(pair) {
                        for j in 0..nf {
                            self.dq_a[(k, j)] = sg * self.gred[(r, j)];
                        }
                        self.dq_b[k] = if q == 0 { b } else { -b };
                        self.dq_kinds[k] = RowKind::Elastic(rho_e);
                        k += 1;
                    }
                }
                Row::SlackP(_) | Row::SlackN(_) => {}
            }
        }
        let mut status = qp.solve(&self.hr, self.gr.as_slice(), &self.dq_a, &self.dq_b, &self.dq_kinds)?;
        if status == QpStatus::NotConvex {
            // Positive definite only through the rounding-level shift of `regularize`: no
            // curvature along some directions (a control that enters linearly, a linear cost).
            // A proximal term keeps the QP strictly convex and the step finite; the line
            // search and the next, exact linearisation take it from there.
            let nf = self.nf;
            let scale = (0..nf).fold(1.0f64, |m, i| m.max(self.hr[(i, i)].abs()));
            for i in 0..nf {
                self.hr[(i, i)] += FLAT_FLOOR * scale;
            }
            status = qp.solve(&self.hr, self.gr.as_slice(), &self.dq_a, &self.dq_b, &self.dq_kinds)?;
        }
        if status != QpStatus::Solved {
            return Ok(None);
        }
        let x = qp.x();
        let mu = qp.multipliers();
        self.qp_x[..nf].copy_from_slice(x);
        // Slacks p, n of g0 + G d + p − n ∈ [g_L, g_U]: the violation on either side.
        for r in 0..ng {
            let mut v = self.g0[r];
            for j in 0..nf {
                v += self.gred[(r, j)] * x[j];
            }
            self.qp_x[nf + r] = (self.glo[r] - v).max(0.0);
            self.qp_x[nf + ng + r] = (v - self.ghi[r]).max(0.0);
        }
        // Duals per clarabel row (Px + q + Aᵀz = 0 there): z of the g rows first, then the
        // slack bounds' duals from the slacks' stationarity.
        let mut k = 0;
        let mut zg = vec![0.0; ng];
        for (ri, row) in self.rows.iter().enumerate() {
            match *row {
                Row::WUp(_) | Row::WLo(_) => {
                    self.qp_z[ri] = mu[k];
                    k += 1;
                }
                Row::GEq(r) => {
                    // Row (−G, g0 − g_L) first, then (G, g_L − g0): z = μ₂ − μ₁.
                    self.qp_z[ri] = mu[k + 1] - mu[k];
                    zg[r] += self.qp_z[ri];
                    k += 2;
                }
                Row::GUp(r) => {
                    self.qp_z[ri] = mu[k];
                    zg[r] += mu[k];
                    k += 1;
                }
                Row::GLo(r) => {
                    self.qp_z[ri] = mu[k];
                    zg[r] -= mu[k];
                    k += 1;
                }
                Row::SlackP(r) => self.qp_z[ri] = rho_e + zg[r],
                Row::SlackN(r) => self.qp_z[ri] = rho_e - zg[r],
            }
        }
        Ok(Some(qp.iterations() as u32))
    }

    /// Fill and solve the elastic QP; returns the QP iterations, or `None` when the QP backend
    /// failed.
    fn solve_qp(&mut self, _rho: f64) -> Result<Option<u32>, OcpError> {
        if self.dense.is_some()
            && let Some(it) = self.solve_qp_dense()?
        {
            return Ok(Some(it));
        }
        let (ny, nw, ng) = (self.ny, self.nf, self.ng);
        let nq = nw + 2 * ng;
        let rho_e = self.settings.elastic_penalty;
        // P (upper triangle of H_r, column-major).
        let mut k = 0;
        for j in 0..nw {
            for i in 0..=j {
                self.p_vals[k] = self.hr[(i, j)];
                k += 1;
            }
        }
        for j in 0..nw {
            self.q_vals[j] = self.gr[j];
        }
        for j in nw..nq {
            self.q_vals[j] = rho_e;
        }
        self.aq.as_mut_slice().fill(0.0);
        for (ri, row) in self.rows.iter().enumerate() {
            let (sign, b) = match *row {
                Row::WUp(i) => {
                    for j in 0..nw {
                        self.aq[(ri, j)] = self.qbasis[(ny + i, j)];
                    }
                    (0.0, self.qhi[i] - self.w[i] - self.zp[ny + i])
                }
                Row::WLo(i) => {
                    for j in 0..nw {
                        self.aq[(ri, j)] = -self.qbasis[(ny + i, j)];
                    }
                    (0.0, self.w[i] + self.zp[ny + i] - self.qlo[i])
                }
                Row::GEq(r) => (1.0, self.glo[r] - self.g0[r]),
                Row::GUp(r) => (1.0, self.ghi[r] - self.g0[r]),
                Row::GLo(r) => (-1.0, self.g0[r] - self.glo[r]),
                Row::SlackP(r) => {
                    self.aq[(ri, nw + r)] = -1.0;
                    (0.0, 0.0)
                }
                Row::SlackN(r) => {
                    self.aq[(ri, nw + ng + r)] = -1.0;
                    (0.0, 0.0)
                }
            };
            if sign != 0.0 {
                let r = match *row {
                    Row::GEq(r) | Row::GUp(r) | Row::GLo(r) => r,
                    _ => unreachable!("only g rows carry a sign"),
                };
                for j in 0..nw {
                    self.aq[(ri, j)] = sign * self.gred[(r, j)];
                }
                self.aq[(ri, nw + r)] = sign;
                self.aq[(ri, nw + ng + r)] = -sign;
            }
            self.b_vals[ri] = b;
        }
        self.a_vals.clear();
        for &(r, c) in &self.a_pattern {
            self.a_vals.push(self.aq[(r, c)]);
        }
        if self
            .p_vals
            .iter()
            .chain(&self.q_vals)
            .chain(&self.a_vals)
            .chain(&self.b_vals)
            .any(|v| !v.is_finite())
        {
            return Ok(None);
        }
        if let Some(qp) = self.qp.as_mut() {
            qp.update_P(&self.p_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
            qp.update_q(&self.q_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
            qp.update_A(&self.a_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
            qp.update_b(&self.b_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
        } else {
            let mut colptr = vec![0usize; nq + 1];
            let mut rowval = Vec::with_capacity(self.p_vals.len());
            for j in 0..nq {
                if j < nw {
                    rowval.extend(0..=j);
                }
                colptr[j + 1] = rowval.len();
            }
            let p = CscMatrix::new(nq, nq, colptr, rowval, self.p_vals.clone());
            let mut acol = vec![0usize; nq + 1];
            let mut arow = Vec::with_capacity(self.a_pattern.len());
            for &(r, c) in &self.a_pattern {
                arow.push(r);
                acol[c + 1] += 1;
            }
            for j in 0..nq {
                acol[j + 1] += acol[j];
            }
            let a = CscMatrix::new(self.rows.len(), nq, acol, arow, self.a_vals.clone());
            let cones = [
                SupportedConeT::ZeroConeT(self.n_zero),
                SupportedConeT::NonnegativeConeT(self.rows.len() - self.n_zero),
            ];
            let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
                .verbose(false)
                .presolve_enable(false)
                .input_sparse_dropzeros(false)
                .equilibrate_enable(self.settings.qp_equilibrate)
                .max_iter(self.settings.qp_max_iter)
                .tol_gap_abs(self.settings.qp_tol)
                .tol_gap_rel(self.settings.qp_tol)
                .tol_feas(self.settings.qp_tol)
                .tol_ktratio(1e-8)
                .build()
                .map_err(|e| OcpError::Qp(e.to_string()))?;
            let s = DefaultSolver::new(&p, &self.q_vals, &a, &self.b_vals, &cones, settings)
                .map_err(|e| OcpError::Qp(e.to_string()))?;
            self.qp = Some(s);
        }
        let qp = self.qp.as_mut().expect("created above");
        qp.solve();
        match qp.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.qp_x.copy_from_slice(&qp.solution.x);
                self.qp_z.copy_from_slice(&qp.solution.z);
                Ok(Some(qp.solution.iterations))
            }
            _ => Ok(None),
        }
    }
}
