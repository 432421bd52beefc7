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
//!
//! # Layout
//!
//! One file per role, the solve loop in this one: [`settings`] (settings and status), `step`
//! (condensing: the null-space basis, the particular solution, the reduced constraint
//! Jacobian and the full step), `hessian` (the reduced Hessian, its phase and its
//! regularisation), `qp` and `qp_clarabel` (the elastic QP, its bound screening and its two
//! backends), `globalisation` (merit function, penalty, line search, second-order correction,
//! trust region), `termination` (residuals, multipliers, convergence and infeasibility) and
//! `rti` (one iteration split into preparation and feedback phases, [`SqpSolver::rti_prepare`],
//! [`SqpSolver::rti_feedback`]).

mod globalisation;
mod hessian;
mod qp;
mod qp_clarabel;
mod rti;
pub mod settings;
mod step;
mod termination;

pub use settings::{IterationStats, QpBackend, RtiBasis, RtiHessian, SqpReport, SqpSettings, Status};

use crate::ocp::OcpError;
use crate::ocp::dense::qp::{DenseQp, DenseQpSettings, RowKind};
use clarabel::solver::DefaultSolver;
use nalgebra::{DMatrix, DVector};
use qp::Row;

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
    /// [`eval`](Self::eval) and [`linearize`](Self::linearize) at the same point in one call:
    /// the objective value, or `None` when `linearize` returns `false` (then c and g may be
    /// left unset). The default calls the two in turn; an implementation whose derivative
    /// pass yields the values too (forward-mode AD) can skip the second model evaluation.
    ///
    /// # Errors
    /// A non-finite value.
    #[allow(clippy::too_many_arguments)]
    fn eval_linearize(
        &mut self,
        y: &[f64],
        w: &[f64],
        c: &mut [f64],
        g: &mut [f64],
        grad: &mut [f64],
        jw: &mut DMatrix<f64>,
        gjac: &mut DMatrix<f64>,
    ) -> Result<Option<f64>, OcpError> {
        let f = self.eval(y, w, c, g)?;
        Ok(self.linearize(y, w, grad, jw, gjac)?.then_some(f))
    }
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
    /// Rows of the Gauss–Newton factor R of [`gauss_newton_values`](Self::gauss_newton_values)
    /// (0, the default: not offered, e.g. a cost that is not a sum of squares).
    fn gauss_newton_rows(&self) -> usize {
        0
    }
    /// A Gauss–Newton approximation of the Lagrangian Hessian at the last
    /// [`linearize`](Self::linearize)d point (y, w): ∇²ℒ ≈ RᵀR + Σ blocks, R (the
    /// `gauss_newton_rows()` × (ny + nw) matrix `rows`) the weighted gradients of the running
    /// cost's residuals, and the element blocks (on [`hess_blocks`](Self::hess_blocks)) the
    /// exact curvature of the terms that are not least squares (e.g. a Mayer term); the
    /// constraints' curvature is dropped. Only called when `gauss_newton_rows() > 0`. R's
    /// nonzero pattern must not change between calls: entries outside it may be left as they
    /// are (the solver allocates `rows` zeroed).
    ///
    /// # Errors
    /// A non-finite value.
    fn gauss_newton_values(
        &mut self,
        y: &[f64],
        w: &[f64],
        rows: &mut DMatrix<f64>,
        blocks: &mut [DMatrix<f64>],
    ) -> Result<(), OcpError> {
        let _ = (y, w, rows, blocks);
        Ok(())
    }
    /// The structural nonzeros (row, index into z = (y, w)) of
    /// [`gauss_newton_values`](Self::gauss_newton_values)' R, each once: the solver reads and
    /// multiplies by these entries only. The default is every entry (correct for any R, and
    /// slow); entries that are numerically zero at some point may be listed.
    fn gauss_newton_pattern(&self) -> Vec<(usize, usize)> {
        let nz = self.ny() + self.nw();
        (0..self.gauss_newton_rows()).flat_map(|r| (0..nz).map(move |v| (r, v))).collect()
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

/// The SQP solver and its workspace (allocated for one problem size, reused across solves:
/// the QP's sparsity pattern and clarabel's symbolic factorisation are built once).
pub struct SqpSolver {
    settings: SqpSettings,
    ny: usize,
    nw: usize,
    ng: usize,
    nf: usize,
    free: Vec<usize>,
    // Workspace of `refresh_bounds`: w's and g's lower and upper bounds.
    bounds_scratch: [Vec<f64>; 4],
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
    // Whether `lambda` holds multipliers of the last solve (not after a Gauss–Newton
    // real-time iteration, which estimates none).
    lambda_estimated: bool,
    // The null-space basis in use is Z itself (`RtiBasis::Coordinate`, real-time iterations
    // only), not an orthonormal one.
    coordinate_basis: bool,
    warm: bool,
    // A real-time iteration prepared and awaiting its feedback phase (`rti`).
    rti_ready: bool,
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
    // Gram matrix / Cholesky factor of CholeskyQR2 (nf × nf); after `regularize`, the
    // Cholesky factor it tested H_r by.
    gram: DMatrix<f64>,
    // `regularize` tests H_r's definiteness without the rounding-level shift first, so that
    // its factor is H_r's own (real-time iterations: the QP reuses it) ...
    exact_factor: bool,
    // ... and `gram` holds the Cholesky factor of the current H_r itself, entry for entry
    // the dense QP's own factorisation of it.
    hr_exact: bool,
    // The dense QP takes H_r by `gram` (its Cholesky factorisation saved).
    qp_factored: bool,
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
    // Gauss–Newton Hessian RᵀR + Σ blocks (`rti_hessian`): R, RQ, and whether the Hessian in
    // use is this one (then `blocks` hold only the rest).
    gn_rows: DMatrix<f64>,
    // R's structural nonzeros (row, z index), interleaved across rows, and their values at
    // the last linearisation.
    gn_nz: Vec<(usize, usize)>,
    gn_val: Vec<f64>,
    // R's pattern by rows: row r's entries at gn_ptr[r]..gn_ptr[r + 1], columns `gn_cols`
    // (ascending), values `gn_csr_val`.
    gn_ptr: Vec<usize>,
    gn_cols: Vec<usize>,
    gn_csr_val: Vec<f64>,
    gn_red: DMatrix<f64>,
    gn_tmp: Vec<f64>,
    gn_on: bool,
    block_nz: Vec<bool>,
    hz: Vec<f64>,
    dz: Vec<f64>,
    zero_lambda: Vec<f64>,
    zero_mu: Vec<f64>,
    dz_main: Vec<f64>,
    zp_main: DVector<f64>,
    g0_main: DVector<f64>,
    gr_main: DVector<f64>,
    lam_rhs: DVector<f64>,
    // The dynamics multipliers of the step being tried (λ of the next iterate).
    lam_step: Vec<f64>,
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

/// What one SQP iteration carries to the next.
#[derive(Clone, Copy, Debug)]
struct Progress {
    /// Objective at the iterate.
    f: f64,
    /// ℓ1 merit penalty ρ.
    rho: f64,
    /// Adaptive proximal weight (relative to the reduced Hessian's diagonal scale): grows
    /// when the line search cuts the step, shrinks when full steps are accepted.
    prox: f64,
    /// The exact Lagrangian Hessian is in use (else the objective's alone).
    exact_phase: bool,
    /// Primal residual of the previous iterate.
    last_primal: f64,
    /// The previous step was accepted in full.
    last_full: bool,
    /// Consecutive iterations whose linearised violation could not be reduced.
    stall: usize,
    /// QP iterations so far.
    qp_total: u32,
}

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
        let nr = nlp.gauss_newton_rows();
        let nb = blocks_idx.len();
        let up_in = whi.iter().map(|v| v.is_finite()).collect();
        let lo_in = wlo.iter().map(|v| v.is_finite()).collect();
        let (qlo, qhi) = (wlo.clone(), whi.clone());
        let mut gn_nz = if nr > 0 { nlp.gauss_newton_pattern() } else { Vec::new() };
        if let Some(&(r, v)) = gn_nz.iter().find(|&&(r, v)| r >= nr || v >= ny + nw) {
            return Err(OcpError::Dimension {
                what: "gauss_newton_pattern entry",
                expected: nr.max(ny + nw),
                got: r.max(v),
            });
        }
        // Interleaved: the first entry of every row, then the second, … — consecutive products
        // go to different rows, so the sums R Q and R dz form no dependency chain.
        gn_nz.sort_unstable();
        gn_nz.dedup();
        // The same pattern by rows (CSR, columns ascending): R Q row by row, each row's sum in
        // a register.
        let mut gn_ptr = vec![0usize; nr + 1];
        for &(r, _) in &gn_nz {
            gn_ptr[r + 1] += 1;
        }
        for r in 0..nr {
            gn_ptr[r + 1] += gn_ptr[r];
        }
        let gn_cols: Vec<usize> = gn_nz.iter().map(|&(_, v)| v).collect();
        let mut seen = vec![0usize; nr];
        let mut keyed: Vec<(usize, (usize, usize))> = gn_nz
            .iter()
            .map(|&(r, v)| {
                seen[r] += 1;
                (seen[r], (r, v))
            })
            .collect();
        keyed.sort_unstable();
        let gn_nz: Vec<(usize, usize)> = keyed.into_iter().map(|(_, e)| e).collect();
        let mut out = Self {
            settings,
            ny,
            nw,
            ng,
            nf,
            free,
            bounds_scratch: Default::default(),
            y: vec![0.0; ny],
            w: vec![0.0; nw],
            lambda: vec![0.0; ny],
            mu: vec![0.0; ng],
            nu: vec![0.0; nw],
            stats: Vec::new(),
            have_duals: false,
            lambda_estimated: true,
            coordinate_basis: false,
            warm: false,
            rti_ready: false,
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
            exact_factor: false,
            hr_exact: false,
            qp_factored: false,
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
            gn_rows: DMatrix::zeros(nr, ny + nw),
            gn_val: vec![0.0; gn_nz.len()],
            gn_csr_val: vec![0.0; gn_nz.len()],
            gn_ptr,
            gn_cols,
            gn_nz,
            gn_red: DMatrix::zeros(nr, nf),
            gn_tmp: vec![0.0; nr],
            gn_on: false,
            block_nz: vec![true; nb],
            hz: vec![0.0; ny + nw],
            dz: vec![0.0; ny + nw],
            zero_lambda: vec![0.0; ny],
            zero_mu: vec![0.0; ng],
            dz_main: vec![0.0; ny + nw],
            zp_main: DVector::zeros(ny + nw),
            g0_main: DVector::zeros(ng),
            gr_main: DVector::zeros(nf),
            lam_rhs: DVector::zeros(ny),
            lam_step: vec![0.0; ny],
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

    /// The settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Whether [`lambda`](Self::lambda) holds the dynamics multipliers of the last solve:
    /// `false` after a real-time iteration with the Gauss–Newton Hessian, which needs and
    /// estimates none (`lambda` is zero then).
    pub fn lambda_estimated(&self) -> bool {
        self.lambda_estimated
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
        // The new bounds into the scratch vectors (their allocations reused: a control loop
        // refreshes bounds several times per sample), swapped in when the structure holds.
        let mut b = std::mem::take(&mut self.bounds_scratch);
        {
            let [wlo, whi, glo, ghi] = &mut b;
            wlo.clone_from(&self.wlo);
            whi.clone_from(&self.whi);
            glo.clone_from(&self.glo);
            ghi.clone_from(&self.ghi);
            nlp.w_bounds(wlo, whi);
            nlp.g_bounds(glo, ghi);
        }
        let same_kind = |lo: &[f64], hi: &[f64], lo0: &[f64], hi0: &[f64]| {
            (0..lo.len()).all(|i| {
                (lo[i] == hi[i]) == (lo0[i] == hi0[i])
                    && lo[i].is_finite() == lo0[i].is_finite()
                    && hi[i].is_finite() == hi0[i].is_finite()
            })
        };
        // The same free components of w, in order (as `free`), and the same kinds of bounds.
        let mut free = (0..self.nw).filter(|&i| b[0][i] < b[1][i]);
        let same_free = self.free.iter().all(|&i| free.next() == Some(i)) && free.next().is_none();
        let ok = same_free
            && same_kind(&b[0], &b[1], &self.wlo, &self.whi)
            && same_kind(&b[2], &b[3], &self.glo, &self.ghi);
        if !ok {
            let free = (0..self.nw).filter(|&i| b[0][i] < b[1][i]).count();
            self.bounds_scratch = b;
            return Err(OcpError::Dimension { what: "bound structure", expected: self.nf, got: free });
        }
        let [wlo, whi, glo, ghi] = &mut b;
        self.qlo.clone_from(wlo);
        self.qhi.clone_from(whi);
        std::mem::swap(&mut self.wlo, wlo);
        std::mem::swap(&mut self.whi, whi);
        std::mem::swap(&mut self.glo, glo);
        std::mem::swap(&mut self.ghi, ghi);
        self.bounds_scratch = b;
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

    /// Solve from the primal point in [`y`](Self::y), [`w`](Self::w) (w is first projected
    /// onto its bounds) and, if a previous solve left them, the multipliers (warm start).
    ///
    /// # Errors
    /// Dimension mismatch, non-finite values from the callbacks, or a QP setup failure.
    pub fn solve<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Result<SqpReport, OcpError> {
        let (mut progress, mut report) = self.start(nlp)?;
        for iter in 0..self.settings.max_iter {
            if let Some(status) = self.iteration(nlp, iter, &mut progress, &mut report)? {
                report.status = status;
                if status == Status::Converged {
                    self.warm = true;
                }
                return Ok(report);
            }
        }
        Ok(report)
    }

    /// Check the start, project w onto its bounds, evaluate there and set up the loop.
    fn start<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Result<(Progress, SqpReport), OcpError> {
        self.start_unevaluated(nlp)?;
        let f = nlp.eval(&self.y, &self.w, &mut self.c, &mut self.g)?;
        Ok(self.progress_at(f))
    }

    /// The part of [`start`](Self::start) before the first evaluation: dimensions, a finite
    /// guess projected onto the bounds, fresh statistics.
    fn start_unevaluated<N: CondensedNlp + ?Sized>(&mut self, nlp: &N) -> Result<(), OcpError> {
        self.check_dims(nlp)?;
        if self.y.iter().chain(&self.w).any(|v| !v.is_finite()) {
            return Err(OcpError::NonFinite { what: "initial guess" });
        }
        for i in 0..self.nw {
            self.w[i] = self.w[i].clamp(self.wlo[i], self.whi[i]);
        }
        self.stats.clear();
        self.stats.reserve(self.settings.max_iter + 1);
        self.lambda_estimated = true;
        self.coordinate_basis = false;
        self.exact_factor = false;
        self.hr_exact = false;
        self.qp_factored = false;
        self.tr = f64::INFINITY;
        self.gn_on = false;
        Ok(())
    }

    /// The progress record and report of a solve starting at objective value f.
    fn progress_at(&self, f: f64) -> (Progress, SqpReport) {
        let progress = Progress {
            f,
            rho: self.settings.merit_penalty,
            prox: 0.0,
            // A warm start (multipliers from a previous solve) uses the exact Hessian at once.
            exact_phase: !self.settings.objective_hessian_start || self.warm,
            last_primal: f64::INFINITY,
            last_full: false,
            stall: 0,
            qp_total: 0,
        };
        let report = SqpReport {
            status: Status::MaxIterations,
            iterations: 0,
            cost: f,
            primal: f64::INFINITY,
            dual: f64::INFINITY,
            compl: f64::INFINITY,
            qp_iterations: 0,
        };
        (progress, report)
    }

    /// One SQP iteration from the current iterate: linearise, condense, reduced Hessian, QP,
    /// termination tests, step, line search. `Some(status)` ends the solve.
    fn iteration<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        iter: usize,
        pr: &mut Progress,
        report: &mut SqpReport,
    ) -> Result<Option<Status>, OcpError> {
        // 1. Linearise; a KKT point already, with the multipliers of the step that led here?
        // (Saves the condensing, the Hessian and the QP of a last, confirming iteration.)
        if !nlp.linearize(&self.y, &self.w, &mut self.grad, &mut self.jw, &mut self.gjac)? {
            return Ok(Some(Status::NumericalError));
        }
        if self.have_duals
            && let Some(st) = self.kkt_at_iterate(nlp, pr.f)
        {
            report.record(iter, pr.f, &st, pr.qp_total);
            self.stats.push(st);
            return Ok(Some(Status::Converged));
        }
        // Condense: null-space basis Q, particular solution zp (θ: the fraction of the
        // dynamics residual it removes).
        let Some(theta) = self.condense(nlp) else { return Ok(Some(Status::NumericalError)) };
        // First-iteration multiplier estimate from y-stationarity.
        if !self.have_duals || self.settings.least_squares_multipliers {
            self.estimate_lambda(nlp);
            self.have_duals = true;
        }
        // 2. The reduced Hessian, regularised.
        let Some(delta) = self.reduced_hessian(nlp, pr)? else { return Ok(Some(Status::NumericalError)) };
        // 3. The elastic QP and its multipliers.
        self.update_qp_bounds();
        self.screen_bounds();
        let Some(qp_iters) = self.solve_qp_screened(pr.rho)? else { return Ok(Some(Status::NumericalError)) };
        pr.qp_total += qp_iters;
        let v_lin = self.linearised_violation();
        self.multipliers_from_qp();
        // Termination at the current iterate.
        let res = self.residuals(pr.f);
        let mut st = res.stats(pr.f, delta, pr.rho, qp_iters);
        report.record(iter + 1, pr.f, &st, pr.qp_total);
        if res.converged(&self.settings) {
            self.estimate_lambda(nlp);
            self.stats.push(st);
            return Ok(Some(Status::Converged));
        }
        if self.infeasibility_stalled(&res, v_lin, &mut pr.stall) {
            self.stats.push(st);
            return Ok(Some(Status::Infeasible));
        }
        // 4. Full step dz = zp + Q d and the dynamics multipliers.
        self.step_from_qp();
        self.step_multipliers(nlp);
        // 5. Merit penalty, line search, trust region.
        pr.rho = self.updated_penalty(pr.rho);
        st.penalty = pr.rho;
        let (phi0, dphi) = self.merit_model(pr, &res, v_lin, theta);
        let ls = self.line_search(nlp, pr.rho, phi0, dphi)?;
        st.soc = ls.soc;
        self.update_trust_region(&ls);
        st.alpha = if ls.accepted { ls.alpha } else { 0.0 };
        pr.after_line_search(&ls, res.primal);
        self.stats.push(st);
        if !ls.accepted {
            // With a trust region: try again from the same point with a smaller one.
            if self.settings.trust_region && self.tr > 1e-8 {
                return Ok(None);
            }
            return Ok(Some(Status::NumericalError));
        }
        pr.f = ls.f;
        self.accept_trial();
        report.cost = pr.f;
        Ok(None)
    }

    /// Make the trial point of the line search (and its multipliers) the iterate.
    fn accept_trial(&mut self) {
        std::mem::swap(&mut self.y, &mut self.yt);
        std::mem::swap(&mut self.w, &mut self.wt);
        std::mem::swap(&mut self.c, &mut self.ct);
        std::mem::swap(&mut self.g, &mut self.gt);
        self.lambda.copy_from_slice(&self.lam_step);
    }
}
