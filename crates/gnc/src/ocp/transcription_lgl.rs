//! LGL pseudospectral transcription of an [`Ocp`] into a [`CondensedNlp`], integral form
//! (default) or differential form, and the user-facing [`LglSolver`].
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

use super::OcpError;
use super::dense::DenseLu;
use super::dense::schur_lu::{SchurLu, independent_states};
use super::lgl::Lgl;
use super::problem::{Ocp, OcpCost, ParametricDynamics, PathConstraints, check_tf_bounds};
use super::sqp::{CondensedNlp, IterationStats, SqpReport, SqpSettings, SqpSolver, Status};
use crate::scalar::cst;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use num_dual::{Derivative, DualSVec64, HyperDual64};
use std::time::Instant;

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
    rows: Vec<GRow>,
    // Per-node first-derivative cache.
    fk: Vec<SVector<f64, NX>>,
    ak: Vec<SMatrix<f64, NX, NX>>,
    bk: Vec<SMatrix<f64, NX, NU>>,
    // ∂(h f_k)/∂tf (free final time) and ∂f_k/∂p.
    ftk: Vec<SVector<f64, NX>>,
    pk: Vec<SMatrix<f64, NX, NP>>,
    path_jac: Vec<PathJac<NX, NU, NG, NP>>,
    // Hessian workspace: weights on f and path multipliers per node.
    omega: Vec<SVector<f64, NX>>,
    mu_path: Vec<SVector<f64, NG>>,
    // LU factors of J_y, reused across iterations.
    lu: DenseLu,
    lu_state: LuState,
    jy: DMatrix<f64>,
    // Integral form: the states whose rates do not depend on them (`schur_lu`), from the
    // union of the nonzero patterns of ∂f/∂x seen so far, and J_y's block elimination on them;
    // `schur_on` when the current factors are the block elimination's.
    a_pattern: Vec<bool>,
    schur: Option<SchurLu>,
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
            rows: Vec::new(),
            fk: vec![SVector::zeros(); n + 1],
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
            lu: DenseLu::new(n * NX),
            lu_state: LuState::Stale,
            jy: DMatrix::zeros(n * NX, n * NX),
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
            if self.form == Form::Integral {
                self.update_schur();
            }
            let schur = self.schur.as_mut().and_then(|s| s.factor(&self.jy));
            self.schur_on = schur.is_some();
            let ok = schur.unwrap_or_else(|| self.lu.factor(&self.jy));
            self.lu_state = if ok { LuState::Factored } else { LuState::Singular };
        }
        self.lu_state == LuState::Factored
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
            let p: Vec<usize> = (0..self.n).flat_map(|k| comps.iter().map(move |&i| k * NX + i)).collect();
            let same = self.schur.as_ref().is_some_and(|s| s.p() == p.as_slice());
            if !same {
                self.schur = (!p.is_empty()).then(|| SchurLu::new(self.n * NX, p));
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

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize> CondensedNlp
    for LglTranscription<M, C, P, NX, NU, NG, NP>
where
    M: ParametricDynamics<NX, NU, NP>,
    C: OcpCost<NX, NU, NP>,
    P: PathConstraints<NX, NU, NG, NP>,
{
    fn ny(&self) -> usize {
        self.ny_()
    }
    fn nw(&self) -> usize {
        NX + (self.n + 1) * NU + self.nt + NP
    }
    fn ng(&self) -> usize {
        self.rows.len()
    }
    fn w_bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        for i in 0..NX {
            lo[i] = self.ocp.x0_lo[i].max(self.ocp.x_lo[i]);
            hi[i] = self.ocp.x0_hi[i].min(self.ocp.x_hi[i]);
        }
        for k in 0..=self.n {
            for j in 0..NU {
                lo[NX + k * NU + j] = self.ocp.u_lo[j];
                hi[NX + k * NU + j] = self.ocp.u_hi[j];
            }
        }
        if let Some((l, h)) = self.ocp.tf_bounds {
            lo[self.iw_tf()] = l;
            hi[self.iw_tf()] = h;
        }
        let i0 = self.iw_tf() + self.nt;
        lo[i0..i0 + NP].copy_from_slice(self.ocp.p_lo.as_slice());
        hi[i0..i0 + NP].copy_from_slice(self.ocp.p_hi.as_slice());
    }
    fn g_bounds(&self, lo: &mut [f64], hi: &mut [f64]) {
        for (r, row) in self.rows.iter().enumerate() {
            let (l, h) = match *row {
                GRow::Row0(_) => (0.0, 0.0),
                GRow::Terminal(i) => {
                    (self.ocp.xf_lo[i].max(self.ocp.x_lo[i]), self.ocp.xf_hi[i].min(self.ocp.x_hi[i]))
                }
                GRow::Path(_, q) => (self.ocp.g_lo[q], self.ocp.g_hi[q]),
                GRow::StateBox(_, i) => (self.ocp.x_lo[i], self.ocp.x_hi[i]),
            };
            lo[r] = l;
            hi[r] = h;
        }
    }

    fn eval(&mut self, y: &[f64], w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<f64, OcpError> {
        self.sync(w);
        let n = self.n;
        let p = self.node_p(w);
        let mut cost = 0.0;
        for k in 0..=n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            self.fk[k] = self.ocp.model.f_p(self.t[k], &x, &u, &p);
            cost += self.h
                * self.lgl.weights()[k]
                * self.ocp.cost.lagrange_with_rates(self.t[k], &x, &u, &p, &self.fk[k]);
        }
        cost += self.ocp.cost.mayer_p(self.t[n], &self.node_x(y, w, n), &p);
        match self.form {
            Form::Integral => {
                let im = self.lgl.int_matrix();
                for k in 1..=n {
                    for i in 0..NX {
                        let mut s = 0.0;
                        for j in 0..=n {
                            s += im[(k - 1, j)] * self.fk[j][i];
                        }
                        c[(k - 1) * NX + i] = y[(k - 1) * NX + i] - w[i] - self.h * s;
                    }
                }
            }
            Form::Differential => {
                let d = self.lgl.diff_matrix();
                for k in 1..=n {
                    for i in 0..NX {
                        let mut s = d[(k, 0)] * w[i];
                        for j in 1..=n {
                            s += d[(k, j)] * y[(j - 1) * NX + i];
                        }
                        c[(k - 1) * NX + i] = s - self.h * self.fk[k][i];
                    }
                }
            }
        }
        for (r, row) in self.rows.iter().enumerate() {
            g[r] = self.g_value(*row, y, w, &self.fk);
        }
        if !cost.is_finite() {
            return Err(OcpError::NonFinite { what: "cost" });
        }
        finite(c, "dynamics")?;
        finite(g, "constraints")?;
        Ok(cost)
    }

    fn linearize(
        &mut self,
        y: &[f64],
        w: &[f64],
        grad: &mut [f64],
        jw: &mut DMatrix<f64>,
        gjac: &mut DMatrix<f64>,
    ) -> Result<bool, OcpError> {
        self.sync(w);
        let n = self.n;
        let p = self.node_p(w);
        grad.fill(0.0);
        gjac.as_mut_slice().fill(0.0);
        for k in 0..=n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            let tk = self.t[k];
            let wk = self.h * self.lgl.weights()[k];
            // Seed x.
            let xd = seed(&x);
            let ul = u.map(DualSVec64::<NX>::from_re);
            let pl = p.map(DualSVec64::<NX>::from_re);
            let td: DualSVec64<NX> = cst(tk);
            let fx = self.ocp.model.f_p(td, &xd, &ul, &pl);
            let lx = self.ocp.cost.lagrange_with_rates(td, &xd, &ul, &pl, &fx);
            for i in 0..NX {
                self.fk[k][i] = fx[i].re;
                let e = eps(&fx[i]);
                for l in 0..NX {
                    self.ak[k][(i, l)] = e[l];
                }
            }
            let gl = eps(&lx);
            for l in 0..NX {
                grad[self.xi(k, l)] += wk * gl[l];
            }
            // Seed u.
            let xl = x.map(DualSVec64::<NU>::from_re);
            let ud = seed(&u);
            let plu = p.map(DualSVec64::<NU>::from_re);
            let tu: DualSVec64<NU> = cst(tk);
            let fu = self.ocp.model.f_p(tu, &xl, &ud, &plu);
            let lu = self.ocp.cost.lagrange_with_rates(tu, &xl, &ud, &plu, &fu);
            for i in 0..NX {
                let e = eps(&fu[i]);
                for m in 0..NU {
                    self.bk[k][(i, m)] = e[m];
                }
            }
            let gu = eps(&lu);
            for m in 0..NU {
                grad[self.ui(k, m)] += wk * gu[m];
            }
            if NG > 0 {
                let gxv = self.ocp.path.g(td, &xd, &ul, &pl);
                let guv = self.ocp.path.g(tu, &xl, &ud, &plu);
                let pj = &mut self.path_jac[k];
                for r in 0..NG {
                    pj.gx.set_row(r, &eps(&gxv[r]).transpose());
                    pj.gu.set_row(r, &eps(&guv[r]).transpose());
                }
            }
            // Seed p (skipped at compile time without parameters).
            if NP > 0 {
                let xp = x.map(DualSVec64::<NP>::from_re);
                let up = u.map(DualSVec64::<NP>::from_re);
                let pd = seed(&p);
                let tp: DualSVec64<NP> = cst(tk);
                let fp = self.ocp.model.f_p(tp, &xp, &up, &pd);
                for i in 0..NX {
                    self.pk[k].set_row(i, &eps(&fp[i]).transpose());
                }
                let gl = eps(&self.ocp.cost.lagrange_with_rates(tp, &xp, &up, &pd, &fp));
                for m in 0..NP {
                    grad[self.z_p(m)] += wk * gl[m];
                }
                if NG > 0 {
                    let gpv = self.ocp.path.g(tp, &xp, &up, &pd);
                    for r in 0..NG {
                        self.path_jac[k].gp.set_row(r, &eps(&gpv[r]).transpose());
                    }
                }
            }
            // Seed tf (free final time): t_k and h depend on it.
            if self.nt > 0 {
                let (tt, ht) = self.time_at(k, seed1(self.tf_now));
                let x1 = x.map(DualSVec64::<1>::from_re);
                let u1 = u.map(DualSVec64::<1>::from_re);
                let p1 = p.map(DualSVec64::<1>::from_re);
                let ft = self.ocp.model.f_p(tt, &x1, &u1, &p1);
                for i in 0..NX {
                    self.ftk[k][i] = eps1(&(ft[i] * ht));
                }
                let lt =
                    self.ocp.cost.lagrange_with_rates(tt, &x1, &u1, &p1, &ft) * ht * self.lgl.weights()[k];
                let z = self.z_tf();
                grad[z] += eps1(&lt);
                if NG > 0 {
                    let gtv = self.ocp.path.g(tt, &x1, &u1, &p1);
                    for r in 0..NG {
                        self.path_jac[k].gt[r] = eps1(&gtv[r]);
                    }
                }
            }
        }
        // Mayer term.
        {
            let xn = self.node_x(y, w, n);
            let td: DualSVec64<NX> = cst(self.t[n]);
            let phi = self.ocp.cost.mayer_p(td, &seed(&xn), &p.map(DualSVec64::<NX>::from_re));
            let gp = eps(&phi);
            for l in 0..NX {
                grad[self.xi(n, l)] += gp[l];
            }
            if NP > 0 {
                let tp: DualSVec64<NP> = cst(self.t[n]);
                let phi = self.ocp.cost.mayer_p(tp, &xn.map(DualSVec64::<NP>::from_re), &seed(&p));
                let gp = eps(&phi);
                for m in 0..NP {
                    grad[self.z_p(m)] += gp[m];
                }
            }
            if self.nt > 0 {
                let phi = self.ocp.cost.mayer_p(
                    seed1(self.tf_now),
                    &xn.map(DualSVec64::<1>::from_re),
                    &p.map(DualSVec64::<1>::from_re),
                );
                let z = self.z_tf();
                grad[z] += eps1(&phi);
            }
        }
        finite(grad, "cost gradient")?;
        // Dynamics Jacobians (column-major slices: these loops run every iteration).
        jw.as_mut_slice().fill(0.0);
        self.jy.as_mut_slice().fill(0.0);
        let h = self.h;
        match self.form {
            Form::Integral => {
                // Row block k − 1 of c is X_k − X_0 − h Σ_j I[k−1, j] f_j, so column (j, l) of
                // ∂c/∂X_j holds −h I[k−1, j] A_j[:, l] in rows (k−1)·NX.. (plus I on J_y's
                // diagonal and −I in the X_0 columns of J_w).
                let ny = n * NX;
                let ims = self.lgl.int_matrix().as_slice();
                let icol = |j: usize| &ims[j * n..(j + 1) * n];
                let fill = |col: &mut [f64], ic: &[f64], v: [f64; NX]| {
                    for (blk, &ikj) in col.chunks_exact_mut(NX).zip(ic) {
                        for i in 0..NX {
                            blk[i] += ikj * v[i];
                        }
                    }
                };
                let jys = self.jy.as_mut_slice();
                for j in 1..=n {
                    for l in 0..NX {
                        let v = std::array::from_fn(|i| -h * self.ak[j][(i, l)]);
                        fill(&mut jys[((j - 1) * NX + l) * ny..][..ny], icol(j), v);
                    }
                }
                for r in 0..ny {
                    jys[r * ny + r] += 1.0;
                }
                let jws = jw.as_mut_slice();
                for l in 0..NX {
                    let col = &mut jws[l * ny..][..ny];
                    fill(col, icol(0), std::array::from_fn(|i| -h * self.ak[0][(i, l)]));
                    for blk in col.chunks_exact_mut(NX) {
                        blk[l] -= 1.0;
                    }
                }
                for j in 0..=n {
                    for m in 0..NU {
                        let v = std::array::from_fn(|i| -h * self.bk[j][(i, m)]);
                        fill(&mut jws[(NX + j * NU + m) * ny..][..ny], icol(j), v);
                    }
                }
                let ip = self.iw_tf() + self.nt;
                for m in 0..NP {
                    for j in 0..=n {
                        let v = std::array::from_fn(|i| -h * self.pk[j][(i, m)]);
                        fill(&mut jws[(ip + m) * ny..][..ny], icol(j), v);
                    }
                }
                if self.nt > 0 {
                    let it = self.iw_tf();
                    for j in 0..=n {
                        let v = std::array::from_fn(|i| -self.ftk[j][i]);
                        fill(&mut jws[it * ny..][..ny], icol(j), v);
                    }
                }
            }
            Form::Differential => {
                let d = self.lgl.diff_matrix();
                for k in 1..=n {
                    let r0 = (k - 1) * NX;
                    for i in 0..NX {
                        jw[(r0 + i, i)] += d[(k, 0)];
                        for j in 1..=n {
                            self.jy[(r0 + i, (j - 1) * NX + i)] += d[(k, j)];
                        }
                        for l in 0..NX {
                            self.jy[(r0 + i, r0 + l)] -= h * self.ak[k][(i, l)];
                        }
                        for m in 0..NU {
                            jw[(r0 + i, NX + k * NU + m)] -= h * self.bk[k][(i, m)];
                        }
                        let ip = self.iw_tf() + self.nt;
                        for m in 0..NP {
                            jw[(r0 + i, ip + m)] -= h * self.pk[k][(i, m)];
                        }
                        if self.nt > 0 {
                            jw[(r0 + i, self.iw_tf())] -= self.ftk[k][i];
                        }
                    }
                }
            }
        }
        // Constraint Jacobian.
        for (r, row) in self.rows.iter().enumerate() {
            match *row {
                GRow::Row0(i) => {
                    let d = self.lgl.diff_matrix();
                    for j in 0..=n {
                        gjac[(r, self.xi(j, i))] += d[(0, j)];
                    }
                    for l in 0..NX {
                        gjac[(r, self.xi(0, l))] -= h * self.ak[0][(i, l)];
                    }
                    for m in 0..NU {
                        gjac[(r, self.ui(0, m))] -= h * self.bk[0][(i, m)];
                    }
                    for m in 0..NP {
                        gjac[(r, self.z_p(m))] -= h * self.pk[0][(i, m)];
                    }
                    if self.nt > 0 {
                        gjac[(r, self.z_tf())] -= self.ftk[0][i];
                    }
                }
                GRow::Terminal(i) => gjac[(r, self.xi(n, i))] = 1.0,
                GRow::StateBox(k, i) => gjac[(r, self.xi(k, i))] = 1.0,
                GRow::Path(k, q) => {
                    let pj = &self.path_jac[k];
                    for l in 0..NX {
                        gjac[(r, self.xi(k, l))] = pj.gx[(q, l)];
                    }
                    for m in 0..NU {
                        gjac[(r, self.ui(k, m))] = pj.gu[(q, m)];
                    }
                    for m in 0..NP {
                        gjac[(r, self.z_p(m))] = pj.gp[(q, m)];
                    }
                    if self.nt > 0 {
                        gjac[(r, self.z_tf())] = pj.gt[q];
                    }
                }
            }
        }
        finite(jw.as_slice(), "dynamics Jacobian")?;
        finite(self.jy.as_slice(), "dynamics Jacobian")?;
        finite(gjac.as_slice(), "constraint Jacobian")?;
        // Factorised on the first solve: a last, certifying linearisation needs none.
        self.lu_state = LuState::Stale;
        Ok(true)
    }

    fn solve_jy(&mut self, b: &mut DMatrix<f64>) {
        if self.factor_jy() {
            match self.schur.as_mut() {
                Some(s) if self.schur_on => s.solve_mut(b),
                _ => self.lu.solve_mut(b),
            }
        } else {
            b.fill(f64::NAN);
        }
    }

    fn solve_jy_t(&mut self, b: &mut DVector<f64>) {
        if self.factor_jy() {
            match self.schur.as_mut() {
                Some(s) if self.schur_on => s.solve_transpose_mut(b),
                _ => self.lu.solve_transpose_mut(b),
            }
        } else {
            b.fill(f64::NAN);
        }
    }

    fn jy_transpose_mul(&self, v: &[f64], out: &mut [f64]) -> bool {
        let mut o = nalgebra::DVectorViewMut::from_slice(out, v.len());
        o.gemv_tr(1.0, &self.jy, &nalgebra::DVectorView::from_slice(v, v.len()), 0.0);
        true
    }

    fn hess_blocks(&self) -> Vec<Vec<usize>> {
        (0..=self.n)
            .map(|k| {
                (0..NX)
                    .map(|i| self.xi(k, i))
                    .chain((0..NU).map(|j| self.ui(k, j)))
                    .chain((0..self.nt).map(|_| self.z_tf()))
                    .chain((0..NP).map(|m| self.z_p(m)))
                    .collect()
            })
            .collect()
    }

    fn hess_values(
        &mut self,
        y: &[f64],
        w: &[f64],
        lambda: &[f64],
        mu: &[f64],
        blocks: &mut [DMatrix<f64>],
    ) -> Result<(), OcpError> {
        self.sync(w);
        let n = self.n;
        let h = self.h;
        let nt = self.nt;
        let free = nt > 0;
        let p = self.node_p(w);
        // Weights ω_j on f at node j. With a fixed final time they include h; with a free one
        // h(tf) is applied inside the hyper-dual evaluation (it depends on tf).
        let hfac = if free { 1.0 } else { h };
        let omega = &mut self.omega;
        omega.iter_mut().for_each(|o| o.fill(0.0));
        match self.form {
            Form::Integral => {
                let im = self.lgl.int_matrix();
                for j in 0..=n {
                    for k in 1..=n {
                        let c = -hfac * im[(k - 1, j)];
                        for i in 0..NX {
                            omega[j][i] += c * lambda[(k - 1) * NX + i];
                        }
                    }
                }
            }
            Form::Differential => {
                for k in 1..=n {
                    for i in 0..NX {
                        omega[k][i] = -hfac * lambda[(k - 1) * NX + i];
                    }
                }
            }
        }
        self.mu_path.iter_mut().for_each(|m| m.fill(0.0));
        for (r, row) in self.rows.iter().enumerate() {
            match *row {
                GRow::Row0(i) => self.omega[0][i] += -hfac * mu[r],
                GRow::Path(k, q) => self.mu_path[k][q] += mu[r],
                _ => {}
            }
        }
        // Element variables of node k: (x_k, u_k, [tf], p).
        let nv = NX + NU + nt + NP;
        for k in 0..=n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            let tk = self.t[k];
            let wk = h * self.lgl.weights()[k];
            let blk = &mut blocks[k];
            for a in 0..nv {
                for b in a..nv {
                    let mut xh = x.map(HyperDual64::from_re);
                    let mut uh = u.map(HyperDual64::from_re);
                    let mut tfh = HyperDual64::from_re(self.tf_now);
                    let mut ph = p.map(HyperDual64::from_re);
                    set_dir(&mut xh, &mut uh, &mut tfh, &mut ph, nt, a, true);
                    set_dir(&mut xh, &mut uh, &mut tfh, &mut ph, nt, b, false);
                    let (th, hh) = if free { self.time_at(k, tfh) } else { (cst(tk), cst(h)) };
                    let fv = self.ocp.model.f_p(th, &xh, &uh, &ph);
                    let lag = self.ocp.cost.lagrange_with_rates(th, &xh, &uh, &ph, &fv);
                    let mut s = if free { lag * (hh * self.lgl.weights()[k]) } else { lag * wk };
                    for i in 0..NX {
                        if free {
                            s += fv[i] * (hh * self.omega[k][i]);
                        } else {
                            s += fv[i] * self.omega[k][i];
                        }
                    }
                    if NG > 0 {
                        let gv = self.ocp.path.g(th, &xh, &uh, &ph);
                        for r in 0..NG {
                            s += gv[r] * self.mu_path[k][r];
                        }
                    }
                    // Φ(tf, x_N, p) does not depend on u.
                    let is_u = |v: usize| (NX..NX + NU).contains(&v);
                    if k == n && !is_u(a) && !is_u(b) {
                        s += self.ocp.cost.mayer_p(if free { tfh } else { th }, &xh, &ph);
                    }
                    blk[(a, b)] = s.eps1eps2;
                    blk[(b, a)] = s.eps1eps2;
                }
            }
            finite(blk.as_slice(), "Lagrangian Hessian")?;
        }
        Ok(())
    }
}

/// The solution of an LGL solve: nodal values, the final time and parameters, and the
/// solver's report.
#[derive(Clone, Debug)]
pub struct LglSolution<const NX: usize, const NU: usize, const NP: usize = 0> {
    /// How the SQP ended.
    pub status: Status,
    /// Objective J.
    pub cost: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Wall-clock solve time, in milliseconds.
    pub solve_ms: f64,
    /// The SQP's final residuals.
    pub report: SqpReport,
    /// Node times t_k (time units of the model).
    pub t: Vec<f64>,
    /// The final time (time units of the model): the optimal one when it is free, else the
    /// fixed one; equal to the last node time.
    pub tf: f64,
    /// The static parameters (optimal values; empty when `NP = 0`).
    pub p: SVector<f64, NP>,
    /// States at the nodes.
    pub x: Vec<SVector<f64, NX>>,
    /// Controls at the nodes.
    pub u: Vec<SVector<f64, NU>>,
    /// Per-iteration statistics.
    pub stats: Vec<IterationStats>,
    /// Multipliers of the dynamics equations (x_1..x_N node-major).
    pub lambda: Vec<f64>,
    /// Multipliers of the general constraints (terminal, path, state bounds).
    pub mu: Vec<f64>,
    /// Multipliers of the bounds on w = (x_0, u_0..u_N, \[t_f\], p).
    pub nu: Vec<f64>,
    bary: Vec<f64>,
}

impl<const NX: usize, const NU: usize, const NP: usize> LglSolution<NX, NU, NP> {
    /// The largest KKT residual (primal, dual, complementarity).
    pub fn kkt(&self) -> f64 {
        self.report.kkt()
    }
    /// Largest |u| component over the nodes.
    pub fn max_abs_u(&self) -> f64 {
        self.u.iter().flat_map(|u| u.iter()).fold(0.0f64, |m, v| m.max(v.abs()))
    }
    fn weights_at(&self, t: f64) -> Option<Vec<f64>> {
        if let Some(k) = self.t.iter().position(|&tk| tk == t) {
            let mut e = vec![0.0; self.t.len()];
            e[k] = 1.0;
            return Some(e);
        }
        let mut v: Vec<f64> = self.t.iter().zip(&self.bary).map(|(tk, b)| b / (t - tk)).collect();
        let s: f64 = v.iter().sum();
        if !s.is_finite() || s == 0.0 {
            return None;
        }
        v.iter_mut().for_each(|x| *x /= s);
        Some(v)
    }
    /// The state polynomial at time t (barycentric interpolation; t may be outside the
    /// horizon, where it extrapolates).
    pub fn state_at(&self, t: f64) -> SVector<f64, NX> {
        let l = self.weights_at(t).unwrap_or_else(|| vec![0.0; self.t.len()]);
        self.x.iter().zip(&l).fold(SVector::zeros(), |acc, (x, w)| acc + x * *w)
    }
    /// The control polynomial at time t (barycentric interpolation).
    pub fn control_at(&self, t: f64) -> SVector<f64, NU> {
        let l = self.weights_at(t).unwrap_or_else(|| vec![0.0; self.t.len()]);
        self.u.iter().zip(&l).fold(SVector::zeros(), |acc, (u, w)| acc + u * *w)
    }
}

/// The LGL pseudospectral solver: a transcription plus an SQP workspace, reusable for
/// repeated (warm-started) solves.
pub struct LglSolver<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize = 0> {
    tr: LglTranscription<M, C, P, NX, NU, NG, NP>,
    sqp: SqpSolver,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize> std::fmt::Debug
    for LglSolver<M, C, P, NX, NU, NG, NP>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LglSolver").field("tr", &self.tr).field("sqp", &self.sqp).finish()
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize>
    LglSolver<M, C, P, NX, NU, NG, NP>
where
    M: ParametricDynamics<NX, NU, NP>,
    C: OcpCost<NX, NU, NP>,
    P: PathConstraints<NX, NU, NG, NP>,
{
    /// Transcribe `ocp` and allocate the solver.
    ///
    /// # Errors
    /// Invalid settings or problem data.
    pub fn new(
        ocp: Ocp<M, C, P, NX, NU, NG, NP>,
        lgl: LglSettings,
        sqp: SqpSettings,
    ) -> Result<Self, OcpError> {
        let tr = LglTranscription::new(ocp, &lgl)?;
        let sqp = SqpSolver::new(&tr, sqp)?;
        Ok(Self { tr, sqp })
    }

    /// The transcription.
    pub fn transcription(&self) -> &LglTranscription<M, C, P, NX, NU, NG, NP> {
        &self.tr
    }

    /// Change the horizon (keeps the current primal values per node; multipliers are
    /// re-estimated on the next solve unless the horizon is changed back). With a free final
    /// time, `tf` is the guess for [`solve_cold`](Self::solve_cold) and
    /// [`solve_from`](Self::solve_from) (it must lie within the final-time bounds, and t0 below
    /// them); [`solve_warm`](Self::solve_warm) starts from the previous solution's tf instead.
    ///
    /// # Errors
    /// As [`LglTranscription::set_horizon`].
    pub fn set_horizon(&mut self, t0: f64, tf: f64) -> Result<(), OcpError> {
        self.tr.set_horizon(t0, tf)
    }

    /// Change the bounds of a free final time (both finite, t0 < lo < hi; the guess is clamped
    /// into them).
    ///
    /// # Errors
    /// As [`LglTranscription::set_final_time_bounds`]; [`OcpError::Dimension`] when lo = hi
    /// would fix a final time that was free (build a new solver for that).
    pub fn set_final_time_bounds(&mut self, lo: f64, hi: f64) -> Result<(), OcpError> {
        let (old, old_tf) = (self.tr.ocp.tf_bounds, self.tr.ocp.tf);
        self.tr.set_final_time_bounds(lo, hi)?;
        let r = self.sqp.refresh_bounds(&self.tr);
        if r.is_err() {
            self.tr.ocp.tf_bounds = old;
            self.tr.ocp.tf = old_tf;
        }
        r
    }

    /// Fix a new initial state.
    ///
    /// # Errors
    /// Non-finite values or a state outside the bounds.
    pub fn set_initial_state(&mut self, x0: &SVector<f64, NX>) -> Result<(), OcpError> {
        self.tr.set_initial_state(x0)?;
        self.sqp.refresh_bounds(&self.tr)
    }

    /// Solve from the default guess: states linearly interpolated between the initial and the
    /// terminal conditions (midpoints of finite bounds, else the initial value), controls at
    /// the midpoint of their bounds or, with an infinite side, 0 clamped to the bounds; a free
    /// final time at the problem's guess `tf`, the parameters at their guess.
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_cold(&mut self) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        let o = self.tr.ocp();
        let mid = |lo: f64, hi: f64, other: f64| {
            if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else if lo.is_finite() {
                lo.max(other)
            } else if hi.is_finite() {
                hi.min(other)
            } else {
                other
            }
        };
        let x0 = SVector::<f64, NX>::from_fn(|i, _| mid(o.x0_lo[i], o.x0_hi[i], 0.0));
        let xf = SVector::<f64, NX>::from_fn(|i, _| mid(o.xf_lo[i], o.xf_hi[i], x0[i]));
        let u = SVector::<f64, NU>::from_fn(|j, _| mid(o.u_lo[j], o.u_hi[j], 0.0));
        let (t0, tf) = (o.t0, o.tf);
        self.solve_from(|t| x0 + (xf - x0) * ((t - t0) / (tf - t0)), |_| u)
    }

    /// Solve from a guess given as functions of time on the guessed horizon (multipliers
    /// reset; a free final time at the problem's guess `tf`, the parameters at their guess).
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_from(
        &mut self,
        x: impl Fn(f64) -> SVector<f64, NX>,
        u: impl Fn(f64) -> SVector<f64, NU>,
    ) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        self.tr.reset_guess();
        let xs: Vec<_> = self.tr.times().iter().map(|&t| x(t)).collect();
        let us: Vec<_> = self.tr.times().iter().map(|&t| u(t)).collect();
        self.tr.pack(&xs, &us, &mut self.sqp.y, &mut self.sqp.w);
        self.sqp.reset_duals();
        self.run()
    }

    /// Warm start from a previous solution: its final time (when free) and parameters
    /// (clamped to their bounds), primal values resampled at the resulting nodes by its
    /// interpolating polynomials, its multipliers μ, ν (and λ when the nodes are the same;
    /// else λ is re-estimated). Then solve.
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_warm(
        &mut self,
        prev: &LglSolution<NX, NU, NP>,
    ) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        self.tr.set_guess(prev.tf, &prev.p);
        let same = prev.t.len() == self.tr.times().len()
            && prev.t.first() == self.tr.times().first()
            && prev.t.last() == self.tr.times().last();
        let xs: Vec<_> = self.tr.times().iter().map(|&t| prev.state_at(t)).collect();
        let us: Vec<_> = self.tr.times().iter().map(|&t| prev.control_at(t)).collect();
        self.tr.pack(&xs, &us, &mut self.sqp.y, &mut self.sqp.w);
        // Multipliers from the previous solution: μ and ν always (same structure); λ as well
        // when the nodes did not move, else re-estimated on the first iteration.
        if prev.mu.len() == self.sqp.mu.len() && prev.nu.len() == self.sqp.nu.len() {
            self.sqp.mu.copy_from_slice(&prev.mu);
            self.sqp.nu.copy_from_slice(&prev.nu);
        }
        if same && prev.lambda.len() == self.sqp.lambda.len() {
            self.sqp.lambda.copy_from_slice(&prev.lambda);
            self.sqp.keep_duals();
        } else {
            self.sqp.reset_lambda();
        }
        self.run()
    }

    fn run(&mut self) -> Result<LglSolution<NX, NU, NP>, OcpError> {
        let start = Instant::now();
        let report = self.sqp.solve(&mut self.tr)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3;
        // Node times at the solution's final time; the parameters it found.
        self.tr.sync(&self.sqp.w);
        let p = self.tr.node_p(&self.sqp.w);
        self.tr.p_now = p;
        let (x, u) = self.tr.unpack(&self.sqp.y, &self.sqp.w);
        Ok(LglSolution {
            status: report.status,
            cost: report.cost,
            iterations: report.iterations,
            solve_ms,
            report,
            t: self.tr.times().to_vec(),
            tf: self.tr.final_time(),
            p,
            x,
            u,
            stats: self.sqp.stats.clone(),
            lambda: self.sqp.lambda.clone(),
            mu: self.sqp.mu.clone(),
            nu: self.sqp.nu.clone(),
            bary: self.tr.lgl().bary_weights().to_vec(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::Dynamics;
    use crate::scalar::Scalar;
    use nalgebra::{Vector1, Vector3};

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
        assert_eq!(tr.schur.as_ref().unwrap().p(), (0..9).map(|k| 3 * k).collect::<Vec<_>>().as_slice());
        let mut full = DenseLu::new(ny);
        assert!(full.factor(&tr.jy));
        let mut x = b0.clone();
        full.solve_mut(&mut x);
        assert!((&b - &x).norm() <= 1e-12 * x.norm(), "{}", (&b - &x).norm());
        let c = DVector::from_fn(ny, |i, _| (i as f64).cos());
        let mut xt = c.clone();
        tr.solve_jy_t(&mut xt);
        assert!((tr.jy.transpose() * &xt - &c).norm() <= 1e-12 * c.norm());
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
        assert!(tr.schur_on && tr.schur.as_ref().unwrap().p().len() == 6);
    }
}
