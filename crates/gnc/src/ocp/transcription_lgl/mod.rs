//! LGL pseudospectral transcription of an [`Ocp`] into a
//! [`CondensedNlp`](crate::ocp::CondensedNlp), integral form (default) or differential form,
//! and the user-facing [`LglSolver`].
//!
//! Variables: x_k, u_k at the N+1 nodes, the final time t_f when it is free, and the static
//! parameters p. The dependent variables y are x_1..x_N (node-major), the independent
//! w = (x_0, u_0, …, u_N, \[t_f\], p) (t_f only when free; p has `NP` components, none by
//! default). The equations c that determine y are
//!
//! * integral form: c_k = x_k − x_0 − h Σ_j I_kj f(t_j, x_j, u_j, p), k = 1..N, h = (t_f−t₀)/2;
//! * differential form: c_k = Σ_j D_kj x_j − h f(t_k, x_k, u_k, p), k = 1..N, with the k = 0
//!   row of D X = h F imposed as NX general equality constraints.
//!
//! With a free final time the node times t_k = t₀ + (τ_k+1)(t_f−t₀)/2 and the scale h move
//! with t_f. Its derivatives are exact: each node's evaluation is repeated with t_f as the dual
//! seed (a one-direction dual for the first derivatives, hyper-duals for the Hessian), so
//! ∂/∂t_f of h·f(t_k(t_f), x_k, u_k, p), of h·w_k·L(t_k(t_f), …), of g(t_k(t_f), …) and of
//! Φ(t_f, x_N, p) come out of AD. Likewise p is seeded (a `NP`-direction dual) in a pass of its
//! own, skipped at compile time when `NP = 0`; a fixed-time problem without parameters runs
//! exactly the arithmetic it ran before these features existed.
//!
//! General constraints g: (differential form) the k = 0 row; terminal bounds on x_N; path
//! constraints at every node; state bounds at nodes 1..N (x_0's bounds are bounds on w).
//! The structure is derived once in [`LglTranscription::new`]: the Jacobian of c is dense in the
//! node blocks coupled by I (or D), the Lagrangian Hessian is the sum of one dense element
//! block per node on (x_k, u_k, \[t_f\], p) (block diagonal in (x_k, u_k); t_f and p couple
//! all nodes).
//!
//! J_y = ∂c/∂y is factorised once per iteration, lazily. In the integral form, the states P
//! whose rates do not depend on them (∂f_i/∂x_l = 0 for i, l ∈ P at every node, e.g. the
//! kinematic rows q̇ = v of a mechanical model) make J_y[P, P] = I exactly, and J_y is
//! factorised by block elimination on them: only the Schur complement on the other states is
//! LU-factorised (for the 4-state tether, 64 × 64 instead of 128 × 128). P is found from the
//! nonzero pattern of ∂f/∂x seen so far (grown at every factorisation, P re-chosen when it
//! grows), and the identity block is checked exactly before each use; otherwise, and in the
//! differential form, the full LU.

mod nlp;
mod solver;

pub use solver::{LglSolution, LglSolver};

use super::OcpError;
use super::dense::DenseLu;
use super::dense::kron_schur::{KronSchur, independent_states};
use super::lgl::Lgl;
use super::problem::{Ocp, OcpCost, ParametricDynamics, PathConstraints, check_tf_bounds};
use crate::scalar::cst;
use nalgebra::{DMatrix, SMatrix, SVector};
use num_dual::{Derivative, DualSVec64, HyperDual64};

/// The form of the discretised dynamics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Form {
    /// x_k = x₀ + h Σ_j I_kj f_j (seed eq 63; the default).
    #[default]
    Integral,
    /// D X = h F.
    Differential,
}

/// Settings of the LGL transcription.
#[derive(Clone, Debug, PartialEq)]
pub struct LglSettings {
    /// Polynomial degree N (N+1 nodes; default 32, accepted 2..=512).
    pub nodes: usize,
    /// Dynamics form (default [`Form::Integral`]).
    pub form: Form,
}

impl Default for LglSettings {
    fn default() -> Self {
        Self { nodes: 32, form: Form::Integral }
    }
}

impl LglSettings {
    /// Check the fields.
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] for a degree outside 2..=512 (`nodes`).
    pub fn validate(&self) -> Result<(), OcpError> {
        if !(2..=super::lgl::MAX_DEGREE).contains(&self.nodes) {
            return Err(OcpError::InvalidSettings {
                field: "nodes",
                reason: format!("must be in 2..={}, got {}", super::lgl::MAX_DEGREE, self.nodes),
            });
        }
        Ok(())
    }
}

/// Whether the LU factors of J_y match the last linearisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LuState {
    Stale,
    Factored,
    Singular,
}

#[derive(Clone, Copy, Debug)]
enum GRow {
    Row0(usize),
    Terminal(usize),
    Path(usize, usize),
    StateBox(usize, usize),
}

/// Per-node path-constraint Jacobians (x, u, t_f, p).
#[derive(Clone, Debug)]
struct PathJac<const NX: usize, const NU: usize, const NG: usize, const NP: usize> {
    gx: SMatrix<f64, NG, NX>,
    gu: SMatrix<f64, NG, NU>,
    gt: SVector<f64, NG>,
    gp: SMatrix<f64, NG, NP>,
}

/// The transcribed NLP of an [`Ocp`] on LGL nodes.
pub struct LglTranscription<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize = 0> {
    ocp: Ocp<M, C, P, NX, NU, NG, NP>,
    lgl: Lgl,
    form: Form,
    n: usize,
    // Number of final-time variables (1 when free, else 0).
    nt: usize,
    // Augmented-Lagrangian curvature on the terminal equalities (`LglSettings`).
    // h = (tf − t0)/2 and the node times, at the current value of tf.
    h: f64,
    t: Vec<f64>,
    tf_now: f64,
    // The parameter values `pack` writes (the guess, or the warm-start values).
    p_now: SVector<f64, NP>,
    // The control at node 0, when fixed (`set_initial_control`): a continuity constraint.
    u0_fixed: Option<SVector<f64, NU>>,
    rows: Vec<GRow>,
    // Per-node first-derivative cache.
    fk: Vec<SVector<f64, NX>>,
    // The running cost's integrand at each node and the Mayer term, from the last
    // linearisation's derivative pass (its values: `eval_linearize`).
    lag: Vec<f64>,
    mayer: f64,
    ak: Vec<SMatrix<f64, NX, NX>>,
    bk: Vec<SMatrix<f64, NX, NU>>,
    // ∂(h f_k)/∂tf (free final time) and ∂f_k/∂p.
    ftk: Vec<SVector<f64, NX>>,
    pk: Vec<SMatrix<f64, NX, NP>>,
    path_jac: Vec<PathJac<NX, NU, NG, NP>>,
    // Hessian workspace: weights on f and path multipliers per node.
    omega: Vec<SVector<f64, NX>>,
    mu_path: Vec<SVector<f64, NG>>,
    // Least-squares costs (`OcpCost::RESIDUALS` > 0): ∂r_i/∂(x_k, u_k) per node, residual-major
    // (NX + NU values each), from the last linearisation (the Gauss–Newton factor's rows).
    res_grad: Vec<f64>,
    // LU factors of J_y, reused across iterations.
    lu: DenseLu,
    lu_state: LuState,
    // The dense J_y: always built in the differential form; in the integral form only when
    // the full LU is needed (`jy_current` when it matches the last linearisation).
    jy: DMatrix<f64>,
    jy_current: bool,
    // Integral form: the states whose rates do not depend on them (`independent_states`), from the
    // union of the nonzero patterns of ∂f/∂x seen so far, and J_y's block elimination on them
    // from the node Jacobians (`kron_schur`); `schur_on` when the current factors are the
    // block elimination's.
    a_pattern: Vec<bool>,
    schur: Option<KronSchur>,
    schur_on: bool,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize> std::fmt::Debug
    for LglTranscription<M, C, P, NX, NU, NG, NP>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LglTranscription").field("n", &self.n).field("form", &self.form).finish()
    }
}

fn seed<const N: usize>(v: &SVector<f64, N>) -> SVector<DualSVec64<N>, N> {
    SVector::<DualSVec64<N>, N>::from_fn(|i, _| {
        let mut e = SVector::<f64, N>::zeros();
        e[i] = 1.0;
        DualSVec64::<N>::new(v[i], num_dual::Derivative::some(e))
    })
}

fn eps<const K: usize>(d: &DualSVec64<K>) -> SVector<f64, K> {
    d.eps.0.unwrap_or_else(SVector::<f64, K>::zeros)
}

/// A one-direction dual seeded with derivative 1 (the final time's seed).
fn seed1(v: f64) -> DualSVec64<1> {
    DualSVec64::<1>::new(v, Derivative::some(SVector::<f64, 1>::new(1.0)))
}

/// The derivative part of a one-direction dual.
fn eps1(d: &DualSVec64<1>) -> f64 {
    d.eps.0.map_or(0.0, |e| e[0])
}

/// Set the first (`first`) or second hyper-dual direction on variable `v` of the ordering
/// (x, u, [tf], p) used by the Hessian element blocks.
fn set_dir<const NX: usize, const NU: usize, const NP: usize>(
    xh: &mut SVector<HyperDual64, NX>,
    uh: &mut SVector<HyperDual64, NU>,
    tfh: &mut HyperDual64,
    ph: &mut SVector<HyperDual64, NP>,
    nt: usize,
    v: usize,
    first: bool,
) {
    let e = if v < NX {
        &mut xh[v]
    } else if v < NX + NU {
        &mut uh[v - NX]
    } else if v < NX + NU + nt {
        tfh
    } else {
        &mut ph[v - NX - NU - nt]
    };
    if first {
        e.eps1 = 1.0;
    } else {
        e.eps2 = 1.0;
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize>
    LglTranscription<M, C, P, NX, NU, NG, NP>
where
    M: ParametricDynamics<NX, NU, NP>,
    C: OcpCost<NX, NU, NP>,
    P: PathConstraints<NX, NU, NG, NP>,
{
    /// Transcribe `ocp` with `settings`.
    ///
    /// # Errors
    /// Invalid settings or problem data (including empty intersections of initial and state
    /// bounds).
    pub fn new(ocp: Ocp<M, C, P, NX, NU, NG, NP>, settings: &LglSettings) -> Result<Self, OcpError> {
        settings.validate()?;
        ocp.validate()?;
        let n = settings.nodes;
        let lgl = Lgl::new(n)?;
        let nt = usize::from(ocp.is_final_time_free());
        let p_now = ocp.p_guess;
        let tf_now = ocp.tf;
        let np_nodes = if NG > 0 { n + 1 } else { 0 };
        let mut tr = Self {
            ocp,
            lgl,
            form: settings.form,
            n,
            nt,
            h: 0.0,
            t: vec![0.0; n + 1],
            tf_now,
            p_now,
            u0_fixed: None,
            rows: Vec::new(),
            fk: vec![SVector::zeros(); n + 1],
            lag: vec![0.0; n + 1],
            mayer: 0.0,
            ak: vec![SMatrix::zeros(); n + 1],
            bk: vec![SMatrix::zeros(); n + 1],
            ftk: vec![SVector::zeros(); if nt > 0 { n + 1 } else { 0 }],
            pk: vec![SMatrix::zeros(); if NP > 0 { n + 1 } else { 0 }],
            path_jac: vec![
                PathJac {
                    gx: SMatrix::zeros(),
                    gu: SMatrix::zeros(),
                    gt: SVector::zeros(),
                    gp: SMatrix::zeros()
                };
                np_nodes
            ],
            omega: vec![SVector::zeros(); n + 1],
            mu_path: vec![SVector::zeros(); np_nodes],
            res_grad: vec![0.0; (n + 1) * C::RESIDUALS * (NX + NU)],
            lu: DenseLu::new(n * NX),
            lu_state: LuState::Stale,
            jy: DMatrix::zeros(n * NX, n * NX),
            jy_current: false,
            a_pattern: vec![false; NX * NX],
            schur: None,
            schur_on: false,
        };
        tr.set_horizon(tr.ocp.t0, tr.ocp.tf)?;
        if tr.form == Form::Differential {
            tr.rows.extend((0..NX).map(GRow::Row0));
        }
        for i in 0..NX {
            if tr.ocp.xf_lo[i].is_finite() || tr.ocp.xf_hi[i].is_finite() {
                tr.rows.push(GRow::Terminal(i));
            }
        }
        for k in 0..=n {
            for r in 0..NG {
                if tr.ocp.g_lo[r].is_finite() || tr.ocp.g_hi[r].is_finite() {
                    tr.rows.push(GRow::Path(k, r));
                }
            }
        }
        for k in 1..=n {
            for i in 0..NX {
                if tr.ocp.x_lo[i].is_finite() || tr.ocp.x_hi[i].is_finite() {
                    tr.rows.push(GRow::StateBox(k, i));
                }
            }
        }
        tr.check_x0_bounds()?;
        Ok(tr)
    }

    fn check_x0_bounds(&self) -> Result<(), OcpError> {
        for i in 0..NX {
            let lo = self.ocp.x0_lo[i].max(self.ocp.x_lo[i]);
            let hi = self.ocp.x0_hi[i].min(self.ocp.x_hi[i]);
            if lo > hi {
                return Err(OcpError::InvalidSettings {
                    field: "x0",
                    reason: format!("component {i}: initial bounds [{lo}, {hi}] outside the state bounds"),
                });
            }
        }
        Ok(())
    }

    /// Change the horizon (node times move with it). With a free final time, `tf` is the new
    /// initial guess of the final time: it must lie within the final-time bounds, and t0 must
    /// stay below their lower end (move the bounds first with
    /// [`set_final_time_bounds`](Self::set_final_time_bounds) to shift t0 past it).
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`]: a non-finite or empty horizon (`tf`), t0 ≥ tf_lo
    /// (`tf_bounds`) or a guess outside the final-time bounds (`tf`).
    pub fn set_horizon(&mut self, t0: f64, tf: f64) -> Result<(), OcpError> {
        if !(t0.is_finite() && tf.is_finite() && tf > t0) {
            return Err(OcpError::InvalidSettings {
                field: "tf",
                reason: format!("need finite t0 < tf, got t0 = {t0}, tf = {tf}"),
            });
        }
        if let Some((lo, hi)) = self.ocp.tf_bounds {
            check_tf_bounds(t0, lo, hi, Some(tf))?;
        }
        self.ocp.t0 = t0;
        self.ocp.tf = tf;
        self.set_times(tf);
        Ok(())
    }

    /// Change the bounds of a free final time (the guess `ocp().tf` is clamped into them).
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] (`tf_bounds`) when the final time is fixed in this
    /// problem, or for bounds that are not finite with t0 < lo ≤ hi.
    pub fn set_final_time_bounds(&mut self, lo: f64, hi: f64) -> Result<(), OcpError> {
        if self.nt == 0 {
            return Err(OcpError::InvalidSettings {
                field: "tf_bounds",
                reason: "the final time is fixed in this problem (build it with `free_final_time`)".into(),
            });
        }
        check_tf_bounds(self.ocp.t0, lo, hi, None)?;
        self.ocp.tf_bounds = Some((lo, hi));
        self.ocp.tf = self.ocp.tf.clamp(lo, hi);
        Ok(())
    }

    /// Node times for the final time `tf` (t0 fixed).
    fn set_times(&mut self, tf: f64) {
        let t0 = self.ocp.t0;
        self.tf_now = tf;
        self.h = 0.5 * (tf - t0);
        for (k, tau) in self.lgl.nodes().iter().enumerate() {
            self.t[k] = self.h * tau + 0.5 * (tf + t0);
        }
        self.t[0] = t0;
        self.t[self.n] = tf;
    }

    /// Move the node times to the final time held in w (free final time only).
    #[inline]
    fn sync(&mut self, w: &[f64]) {
        if self.nt > 0 {
            let tf = w[self.iw_tf()];
            if tf != self.tf_now {
                self.set_times(tf);
            }
        }
    }

    /// Reset the values `pack` writes for tf and p to the problem's guesses.
    fn reset_guess(&mut self) {
        if self.nt > 0 {
            self.set_times(self.ocp.tf);
        }
        self.p_now = self.ocp.p_guess;
    }

    /// Set the values `pack` writes for tf (free final time only; clamped to its bounds) and
    /// p (clamped to its bounds).
    fn set_guess(&mut self, tf: f64, p: &SVector<f64, NP>) {
        if let Some((lo, hi)) = self.ocp.tf_bounds {
            self.set_times(tf.clamp(lo, hi));
        }
        self.p_now = SVector::<f64, NP>::from_fn(|i, _| p[i].clamp(self.ocp.p_lo[i], self.ocp.p_hi[i]));
    }

    /// The node time t_k(tf) and h(tf) = (tf − t0)/2 in any scalar type (for derivatives
    /// with respect to a free final time); the same arithmetic as `set_times`.
    #[inline]
    fn time_at<S: crate::scalar::Scalar>(&self, k: usize, tf: S) -> (S, S) {
        let t0 = cst::<S>(self.ocp.t0);
        let h = (tf - t0) * cst::<S>(0.5);
        let t = if k == 0 {
            t0
        } else if k == self.n {
            tf
        } else {
            h * cst::<S>(self.lgl.nodes()[k]) + (tf + t0) * cst::<S>(0.5)
        };
        (t, h)
    }

    /// Fix the initial state x(t0) = x0 (for receding-horizon re-solves).
    ///
    /// # Errors
    /// A non-finite x0 or one outside the state bounds.
    pub fn set_initial_state(&mut self, x0: &SVector<f64, NX>) -> Result<(), OcpError> {
        if x0.iter().any(|v| !v.is_finite()) {
            return Err(OcpError::NonFinite { what: "initial state" });
        }
        self.ocp.x0_lo = *x0;
        self.ocp.x0_hi = *x0;
        self.check_x0_bounds()
    }

    /// Fix the control at the first node, u(t0) = u0 (clamped to the control bounds), or free
    /// it again with `None` — the continuity constraint of a predictive controller that
    /// re-plans from a future time at which the control is already decided. Fixing or freeing
    /// changes the NLP's structure (which components of w are free); changing a fixed value
    /// does not.
    ///
    /// # Errors
    /// [`OcpError::NonFinite`] for a non-finite u0.
    pub fn set_initial_control(&mut self, u0: Option<&SVector<f64, NU>>) -> Result<(), OcpError> {
        if let Some(u) = u0 {
            if u.iter().any(|v| !v.is_finite()) {
                return Err(OcpError::NonFinite { what: "initial control" });
            }
            self.u0_fixed =
                Some(SVector::<f64, NU>::from_fn(|j, _| u[j].clamp(self.ocp.u_lo[j], self.ocp.u_hi[j])));
        } else {
            self.u0_fixed = None;
        }
        Ok(())
    }

    /// The fixed control at the first node, if any ([`set_initial_control`](Self::set_initial_control)).
    pub fn initial_control(&self) -> Option<&SVector<f64, NU>> {
        self.u0_fixed.as_ref()
    }

    /// The problem (with a free final time, `ocp().tf` is the guess of tf).
    pub fn ocp(&self) -> &Ocp<M, C, P, NX, NU, NG, NP> {
        &self.ocp
    }
    /// The LGL data.
    pub fn lgl(&self) -> &Lgl {
        &self.lgl
    }
    /// Node times t_k at the current final time (see [`final_time`](Self::final_time)).
    pub fn times(&self) -> &[f64] {
        &self.t
    }
    /// The current final time: the fixed one, or with a free final time the value of the last
    /// evaluated point (after a solve, the solution's; before, the guess).
    pub fn final_time(&self) -> f64 {
        self.tf_now
    }
    /// The index of the final time in w, when it is free.
    pub fn final_time_index(&self) -> Option<usize> {
        (self.nt > 0).then(|| self.iw_tf())
    }
    /// The index in w of the first of the `NP` parameters (they are contiguous).
    pub fn parameter_index(&self) -> usize {
        self.iw_tf() + self.nt
    }
    /// The dynamics form.
    pub fn form(&self) -> Form {
        self.form
    }

    /// Factorise J_y if the last linearisation has not been; `false` when it is singular.
    fn factor_jy(&mut self) -> bool {
        if self.lu_state == LuState::Stale {
            let mut schur = None;
            if self.form == Form::Integral {
                self.update_schur();
                if let Some(s) = self.schur.as_mut() {
                    let ak = &self.ak;
                    schur = s.factor(self.h, |j, i, l| ak[j + 1][(i, l)]);
                }
            }
            self.schur_on = schur.is_some();
            let ok = schur.unwrap_or_else(|| {
                self.ensure_jy();
                self.lu.factor(&self.jy)
            });
            self.lu_state = if ok { LuState::Factored } else { LuState::Singular };
        }
        self.lu_state == LuState::Factored
    }

    /// Build the dense J_y of the last linearisation if it is not (integral form; the
    /// differential form builds it in every linearisation).
    fn ensure_jy(&mut self) {
        if self.form == Form::Integral && !self.jy_current {
            self.dynamics_jacobian_y_integral();
            self.jy_current = true;
        }
    }

    /// Grow the pattern of ∂f/∂x by the current nodes' Jacobians and, when it grew, choose the
    /// block elimination's states again (none: no elimination).
    fn update_schur(&mut self) {
        let mut grew = false;
        for a in &self.ak[1..] {
            for i in 0..NX {
                for l in 0..NX {
                    if a[(i, l)] != 0.0 && !self.a_pattern[i * NX + l] {
                        self.a_pattern[i * NX + l] = true;
                        grew = true;
                    }
                }
            }
        }
        if grew || self.schur.is_none() {
            let comps = independent_states(&self.a_pattern, NX);
            let same = self.schur.as_ref().is_some_and(|s| s.components() == comps.as_slice());
            if !same {
                let m = self.lgl.int_matrix().columns(1, self.n).into_owned();
                self.schur = (!comps.is_empty()).then(|| KronSchur::new(m, NX, comps));
            }
        }
    }

    fn ny_(&self) -> usize {
        self.n * NX
    }
    /// Index into w of the final time (when free) — the parameters follow it.
    #[inline]
    fn iw_tf(&self) -> usize {
        NX + (self.n + 1) * NU
    }
    /// Index into z of the final time (when free).
    #[inline]
    fn z_tf(&self) -> usize {
        self.ny_() + self.iw_tf()
    }
    /// Index into z of parameter m.
    #[inline]
    fn z_p(&self, m: usize) -> usize {
        self.ny_() + self.iw_tf() + self.nt + m
    }
    fn node_p(&self, w: &[f64]) -> SVector<f64, NP> {
        let i0 = self.iw_tf() + self.nt;
        SVector::<f64, NP>::from_column_slice(&w[i0..i0 + NP])
    }
    /// Index into z = (y, w) of state component i at node k.
    #[inline]
    fn xi(&self, k: usize, i: usize) -> usize {
        if k == 0 { self.ny_() + i } else { (k - 1) * NX + i }
    }
    /// Index into z of control component j at node k.
    #[inline]
    fn ui(&self, k: usize, j: usize) -> usize {
        self.ny_() + NX + k * NU + j
    }
    fn node_x(&self, y: &[f64], w: &[f64], k: usize) -> SVector<f64, NX> {
        if k == 0 {
            SVector::<f64, NX>::from_column_slice(&w[..NX])
        } else {
            SVector::<f64, NX>::from_column_slice(&y[(k - 1) * NX..k * NX])
        }
    }
    fn node_u(&self, w: &[f64], k: usize) -> SVector<f64, NU> {
        SVector::<f64, NU>::from_column_slice(&w[NX + k * NU..NX + (k + 1) * NU])
    }

    /// Pack nodal states and controls into (y, w), with the current final time
    /// ([`final_time`](Self::final_time), when free) and parameter values (the guess, or the
    /// previous solution's after a warm start).
    pub fn pack(&self, x: &[SVector<f64, NX>], u: &[SVector<f64, NU>], y: &mut [f64], w: &mut [f64]) {
        if self.nt > 0 {
            w[self.iw_tf()] = self.tf_now;
        }
        let i0 = self.iw_tf() + self.nt;
        w[i0..i0 + NP].copy_from_slice(self.p_now.as_slice());
        w[..NX].copy_from_slice(x[0].as_slice());
        for k in 1..=self.n {
            y[(k - 1) * NX..k * NX].copy_from_slice(x[k].as_slice());
        }
        for k in 0..=self.n {
            w[NX + k * NU..NX + (k + 1) * NU].copy_from_slice(u[k].as_slice());
        }
    }

    /// Unpack (y, w) into nodal states and controls.
    pub fn unpack(&self, y: &[f64], w: &[f64]) -> (Vec<SVector<f64, NX>>, Vec<SVector<f64, NU>>) {
        let x = (0..=self.n).map(|k| self.node_x(y, w, k)).collect();
        let u = (0..=self.n).map(|k| self.node_u(w, k)).collect();
        (x, u)
    }

    /// The final time held in w (the fixed one when it is not free).
    pub fn final_time_of(&self, w: &[f64]) -> f64 {
        if self.nt > 0 { w[self.iw_tf()] } else { self.ocp.tf }
    }

    /// The parameters held in w.
    pub fn parameters_of(&self, w: &[f64]) -> SVector<f64, NP> {
        self.node_p(w)
    }

    fn g_value(&self, row: GRow, y: &[f64], w: &[f64], fvals: &[SVector<f64, NX>]) -> f64 {
        match row {
            GRow::Row0(i) => {
                let d = self.lgl.diff_matrix();
                let mut s = -self.h * fvals[0][i];
                for j in 0..=self.n {
                    let xj = if j == 0 { w[i] } else { y[(j - 1) * NX + i] };
                    s += d[(0, j)] * xj;
                }
                s
            }
            GRow::Terminal(i) => y[(self.n - 1) * NX + i],
            GRow::Path(k, r) => {
                let x = self.node_x(y, w, k);
                let u = self.node_u(w, k);
                self.ocp.path.g(self.t[k], &x, &u, &self.node_p(w))[r]
            }
            GRow::StateBox(k, i) => y[(k - 1) * NX + i],
        }
    }
}

fn finite(v: &[f64], what: &'static str) -> Result<(), OcpError> {
    if super::all_finite(v) { Ok(()) } else { Err(OcpError::NonFinite { what }) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::ocp::sqp::{CondensedNlp, SqpSettings, Status};
    use crate::scalar::Scalar;
    use nalgebra::{DVector, Vector1, Vector3};

    /// θ̇ = ω, ω̇ = −sin θ − 0.1ω + u, ṡ = ω cos θ + sθ: θ's rate depends on neither θ
    /// nor s, but ṡ on both and ω̇ on ω, so the largest independent set is P = {θ}.
    struct Model;
    impl Dynamics<3, 1> for Model {
        fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, u: &SVector<S, 1>) -> SVector<S, 3> {
            let (th, om, s) = (x[0], x[1], x[2]);
            SVector::<S, 3>::new(om, -th.sin() - cst::<S>(0.1) * om + u[0], om * th.cos() + s * th)
        }
    }
    struct Energy;
    impl OcpCost<3, 1> for Energy {
        fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 3>, u: &SVector<S, 1>) -> S {
            u[0] * u[0]
        }
    }

    fn linearised(form: Form) -> LglTranscription<Model, Energy, super::super::NoPath, 3, 1, 0> {
        let ocp = Ocp::builder(Model, Energy)
            .horizon(0.0, 2.0)
            .initial_state(Vector3::new(0.3, 0.0, 0.1))
            .terminal_state(Vector3::zeros())
            .build()
            .unwrap();
        let mut tr = LglTranscription::new(ocp, &LglSettings { nodes: 9, form }).unwrap();
        let n = 9;
        let x: Vec<_> =
            (0..=n).map(|k| Vector3::new(0.3 + 0.1 * k as f64, 0.2 - 0.05 * k as f64, 0.1)).collect();
        let u: Vec<_> = (0..=n).map(|k| Vector1::new((k as f64).sin())).collect();
        let (mut y, mut w) = (vec![0.0; tr.ny()], vec![0.0; tr.nw()]);
        tr.pack(&x, &u, &mut y, &mut w);
        let mut grad = vec![0.0; tr.ny() + tr.nw()];
        let mut jw = DMatrix::zeros(tr.ny(), tr.nw());
        let mut gjac = DMatrix::zeros(tr.ng(), tr.ny() + tr.nw());
        assert!(tr.linearize(&y, &w, &mut grad, &mut jw, &mut gjac).unwrap());
        tr
    }

    #[test]
    fn block_elimination_solves_as_the_full_lu() {
        // θ̇ = ω depends on neither θ nor s; ṡ depends on s: P = {θ}, the Schur complement is
        // on (ω, s) at every node.
        let mut tr = linearised(Form::Integral);
        let ny = tr.ny();
        let mut b = DMatrix::from_fn(ny, 3, |i, j| ((i * 7 + j * 3) as f64).sin());
        let b0 = b.clone();
        tr.solve_jy(&mut b);
        assert!(tr.schur_on, "the block elimination was not used");
        assert_eq!(tr.schur.as_ref().unwrap().components(), [0]);
        assert!(!tr.jy_current, "the dense J_y was built on the block elimination's path");
        tr.ensure_jy();
        let mut full = DenseLu::new(ny);
        assert!(full.factor(&tr.jy));
        let mut x = b0.clone();
        full.solve_mut(&mut x);
        assert!((&b - &x).norm() <= 1e-12 * x.norm(), "{}", (&b - &x).norm());
        let c = DVector::from_fn(ny, |i, _| (i as f64).cos());
        let mut xt = c.clone();
        tr.solve_jy_t(&mut xt);
        assert!((tr.jy.transpose() * &xt - &c).norm() <= 1e-12 * c.norm());
        // J_yᵀ v from the structure, as the dense product.
        let mut out = vec![0.0; ny];
        assert!(tr.jy_transpose_mul(c.as_slice(), &mut out));
        assert!((DVector::from_vec(out) - tr.jy.transpose() * &c).norm() <= 1e-14 * ny as f64 * c.norm());
        // The differential form keeps the full LU.
        let mut tr = linearised(Form::Differential);
        let mut b = b0;
        tr.solve_jy(&mut b);
        assert!(!tr.schur_on);
    }

    /// ẋ = u.
    struct Integrator;
    impl Dynamics<1, 1> for Integrator {
        fn f<S: Scalar>(&self, _t: S, _x: &SVector<S, 1>, u: &SVector<S, 1>) -> SVector<S, 1> {
            SVector::<S, 1>::new(u[0])
        }
    }
    struct Effort;
    impl OcpCost<1, 1> for Effort {
        fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 1>, u: &SVector<S, 1>) -> S {
            u[0] * u[0]
        }
    }

    #[test]
    fn a_state_independent_model_leaves_no_schur_complement() {
        // ẋ = u: J_y = I, every state is in P and the complement is empty. x 1 → 0 over [0, 1]
        // with J = ∫u²: u = −1, J = 1.
        let ocp = Ocp::builder(Integrator, Effort)
            .horizon(0.0, 1.0)
            .initial_state(Vector1::new(1.0))
            .terminal_state(Vector1::new(0.0))
            .build()
            .unwrap();
        let mut s =
            LglSolver::new(ocp, LglSettings { nodes: 6, form: Form::Integral }, SqpSettings::default())
                .unwrap();
        let sol = s.solve_cold().unwrap();
        assert_eq!(sol.status, Status::Converged);
        assert!((sol.cost - 1.0).abs() < 1e-10, "J = {}", sol.cost);
        assert!(sol.u.iter().all(|u| (u[0] + 1.0).abs() < 1e-9));
        let tr = s.transcription();
        assert!(tr.schur_on && tr.schur.as_ref().unwrap().components() == [0]);
    }
}
