//! LGL pseudospectral transcription of an [`Ocp`] into a [`CondensedNlp`], integral form
//! (default) or differential form, and the user-facing [`LglSolver`].
//!
//! Variables: x_k, u_k at the N+1 nodes. The dependent variables y are x_1..x_N (node-major),
//! the independent w = (x_0, u_0, …, u_N). The equations c that determine y are
//!
//! * integral form: c_k = x_k − x_0 − h Σ_j I_kj f(t_j, x_j, u_j), k = 1..N, h = (t_f−t₀)/2;
//! * differential form: c_k = Σ_j D_kj x_j − h f(t_k, x_k, u_k), k = 1..N, with the k = 0 row
//!   of D X = h F imposed as NX general equality constraints.
//!
//! General constraints g: (differential form) the k = 0 row; terminal bounds on x_N; path
//! constraints at every node; state bounds at nodes 1..N (x_0's bounds are bounds on w).
//! The structure is derived once in [`LglTranscription::new`]: the Jacobian of c is dense in the
//! node blocks coupled by I (or D), the Lagrangian Hessian is block diagonal with one
//! (NX+NU)×(NX+NU) block per node.

use super::OcpError;
use super::dense_lu::DenseLu;
use super::lgl::Lgl;
use super::problem::{Ocp, OcpCost, PathConstraints};
use super::sqp::{CondensedNlp, IterationStats, SqpReport, SqpSettings, SqpSolver, Status};
use crate::dynamics::Dynamics;
use crate::scalar::cst;
use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use num_dual::{DualSVec64, HyperDual64};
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
    /// [`OcpError::InvalidSettings`] for a degree outside 2..=512.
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

#[derive(Clone, Copy, Debug)]
enum GRow {
    Row0(usize),
    Terminal(usize),
    Path(usize, usize),
    StateBox(usize, usize),
}

/// The transcribed NLP of an [`Ocp`] on LGL nodes.
pub struct LglTranscription<M, C, P, const NX: usize, const NU: usize, const NG: usize> {
    ocp: Ocp<M, C, P, NX, NU, NG>,
    lgl: Lgl,
    form: Form,
    n: usize,
    h: f64,
    t: Vec<f64>,
    rows: Vec<GRow>,
    // Per-node first-derivative cache.
    fk: Vec<SVector<f64, NX>>,
    ak: Vec<SMatrix<f64, NX, NX>>,
    bk: Vec<SMatrix<f64, NX, NU>>,
    // LU factors of J_y, reused across iterations.
    lu: DenseLu,
    jy: DMatrix<f64>,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> std::fmt::Debug
    for LglTranscription<M, C, P, NX, NU, NG>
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

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> LglTranscription<M, C, P, NX, NU, NG>
where
    M: Dynamics<NX, NU>,
    C: OcpCost<NX, NU>,
    P: PathConstraints<NX, NU, NG>,
{
    /// Transcribe `ocp` with `settings`.
    ///
    /// # Errors
    /// Invalid settings or problem data (including empty intersections of initial and state
    /// bounds).
    pub fn new(ocp: Ocp<M, C, P, NX, NU, NG>, settings: &LglSettings) -> Result<Self, OcpError> {
        settings.validate()?;
        ocp.validate()?;
        let n = settings.nodes;
        let lgl = Lgl::new(n)?;
        let mut tr = Self {
            ocp,
            lgl,
            form: settings.form,
            n,
            h: 0.0,
            t: vec![0.0; n + 1],
            rows: Vec::new(),
            fk: vec![SVector::zeros(); n + 1],
            ak: vec![SMatrix::zeros(); n + 1],
            bk: vec![SMatrix::zeros(); n + 1],
            lu: DenseLu::new(n * NX),
            jy: DMatrix::zeros(n * NX, n * NX),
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

    /// Change the horizon (node times move with it).
    ///
    /// # Errors
    /// Non-finite or empty horizon.
    pub fn set_horizon(&mut self, t0: f64, tf: f64) -> Result<(), OcpError> {
        if !(t0.is_finite() && tf.is_finite() && tf > t0) {
            return Err(OcpError::InvalidSettings {
                field: "tf",
                reason: format!("need finite t0 < tf, got t0 = {t0}, tf = {tf}"),
            });
        }
        self.ocp.t0 = t0;
        self.ocp.tf = tf;
        self.h = 0.5 * (tf - t0);
        for (k, tau) in self.lgl.nodes().iter().enumerate() {
            self.t[k] = self.h * tau + 0.5 * (tf + t0);
        }
        self.t[0] = t0;
        self.t[self.n] = tf;
        Ok(())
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

    /// The problem.
    pub fn ocp(&self) -> &Ocp<M, C, P, NX, NU, NG> {
        &self.ocp
    }
    /// The LGL data.
    pub fn lgl(&self) -> &Lgl {
        &self.lgl
    }
    /// Node times t_k.
    pub fn times(&self) -> &[f64] {
        &self.t
    }
    /// The dynamics form.
    pub fn form(&self) -> Form {
        self.form
    }

    fn ny_(&self) -> usize {
        self.n * NX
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

    /// Pack nodal states and controls into (y, w).
    pub fn pack(&self, x: &[SVector<f64, NX>], u: &[SVector<f64, NU>], y: &mut [f64], w: &mut [f64]) {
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
                self.ocp.path.g(self.t[k], &x, &u)[r]
            }
            GRow::StateBox(k, i) => y[(k - 1) * NX + i],
        }
    }
}

fn finite(v: &[f64], what: &'static str) -> Result<(), OcpError> {
    if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(OcpError::NonFinite { what }) }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> CondensedNlp
    for LglTranscription<M, C, P, NX, NU, NG>
where
    M: Dynamics<NX, NU>,
    C: OcpCost<NX, NU>,
    P: PathConstraints<NX, NU, NG>,
{
    fn ny(&self) -> usize {
        self.ny_()
    }
    fn nw(&self) -> usize {
        NX + (self.n + 1) * NU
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
        let n = self.n;
        let mut cost = 0.0;
        for k in 0..=n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            self.fk[k] = self.ocp.model.f(self.t[k], &x, &u);
            cost += self.h * self.lgl.weights()[k] * self.ocp.cost.lagrange(self.t[k], &x, &u);
        }
        cost += self.ocp.cost.mayer(self.t[n], &self.node_x(y, w, n));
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
        let n = self.n;
        grad.iter_mut().for_each(|v| *v = 0.0);
        gjac.fill(0.0);
        let mut path_jac: Vec<(SMatrix<f64, NG, NX>, SMatrix<f64, NG, NU>)> = Vec::new();
        if NG > 0 {
            path_jac.reserve(n + 1);
        }
        for k in 0..=n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            let tk = self.t[k];
            let wk = self.h * self.lgl.weights()[k];
            // Seed x.
            let xd = seed(&x);
            let ul = u.map(DualSVec64::<NX>::from_re);
            let td: DualSVec64<NX> = cst(tk);
            let fx = self.ocp.model.f(td, &xd, &ul);
            let lx = self.ocp.cost.lagrange(td, &xd, &ul);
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
            let tu: DualSVec64<NU> = cst(tk);
            let fu = self.ocp.model.f(tu, &xl, &ud);
            let lu = self.ocp.cost.lagrange(tu, &xl, &ud);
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
                let gxv = self.ocp.path.g(td, &xd, &ul);
                let guv = self.ocp.path.g(tu, &xl, &ud);
                let mut gx = SMatrix::<f64, NG, NX>::zeros();
                let mut gu = SMatrix::<f64, NG, NU>::zeros();
                for r in 0..NG {
                    gx.set_row(r, &eps(&gxv[r]).transpose());
                    gu.set_row(r, &eps(&guv[r]).transpose());
                }
                path_jac.push((gx, gu));
            }
        }
        // Mayer term.
        {
            let xn = self.node_x(y, w, n);
            let td: DualSVec64<NX> = cst(self.t[n]);
            let phi = self.ocp.cost.mayer(td, &seed(&xn));
            let gp = eps(&phi);
            for l in 0..NX {
                grad[self.xi(n, l)] += gp[l];
            }
        }
        finite(grad, "cost gradient")?;
        // Dynamics Jacobians.
        jw.fill(0.0);
        self.jy.fill(0.0);
        let h = self.h;
        match self.form {
            Form::Integral => {
                let im = self.lgl.int_matrix();
                for k in 1..=n {
                    let r0 = (k - 1) * NX;
                    for i in 0..NX {
                        self.jy[(r0 + i, r0 + i)] += 1.0;
                        jw[(r0 + i, i)] -= 1.0;
                    }
                    for j in 0..=n {
                        let c = -h * im[(k - 1, j)];
                        for i in 0..NX {
                            for l in 0..NX {
                                let v = c * self.ak[j][(i, l)];
                                if j == 0 {
                                    jw[(r0 + i, l)] += v;
                                } else {
                                    self.jy[(r0 + i, (j - 1) * NX + l)] += v;
                                }
                            }
                            for m in 0..NU {
                                jw[(r0 + i, NX + j * NU + m)] += c * self.bk[j][(i, m)];
                            }
                        }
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
                }
                GRow::Terminal(i) => gjac[(r, self.xi(n, i))] = 1.0,
                GRow::StateBox(k, i) => gjac[(r, self.xi(k, i))] = 1.0,
                GRow::Path(k, q) => {
                    let (gx, gu) = &path_jac[k];
                    for l in 0..NX {
                        gjac[(r, self.xi(k, l))] = gx[(q, l)];
                    }
                    for m in 0..NU {
                        gjac[(r, self.ui(k, m))] = gu[(q, m)];
                    }
                }
            }
        }
        finite(jw.as_slice(), "dynamics Jacobian")?;
        finite(self.jy.as_slice(), "dynamics Jacobian")?;
        finite(gjac.as_slice(), "constraint Jacobian")?;
        Ok(self.lu.factor(&self.jy))
    }

    fn solve_jy(&mut self, b: &mut DMatrix<f64>) {
        self.lu.solve_mut(b);
    }

    fn solve_jy_t(&mut self, b: &mut DVector<f64>) {
        self.lu.solve_transpose_mut(b);
    }

    fn hess_blocks(&self) -> Vec<Vec<usize>> {
        (0..=self.n)
            .map(|k| (0..NX).map(|i| self.xi(k, i)).chain((0..NU).map(|j| self.ui(k, j))).collect())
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
        let n = self.n;
        let h = self.h;
        // Weights ω_j on f at node j.
        let mut omega = vec![SVector::<f64, NX>::zeros(); n + 1];
        match self.form {
            Form::Integral => {
                let im = self.lgl.int_matrix();
                for j in 0..=n {
                    for k in 1..=n {
                        let c = -h * im[(k - 1, j)];
                        for i in 0..NX {
                            omega[j][i] += c * lambda[(k - 1) * NX + i];
                        }
                    }
                }
            }
            Form::Differential => {
                for k in 1..=n {
                    for i in 0..NX {
                        omega[k][i] = -h * lambda[(k - 1) * NX + i];
                    }
                }
            }
        }
        let mut mu_path = vec![SVector::<f64, NG>::zeros(); if NG > 0 { n + 1 } else { 0 }];
        for (r, row) in self.rows.iter().enumerate() {
            match *row {
                GRow::Row0(i) => omega[0][i] += -h * mu[r],
                GRow::Path(k, q) => mu_path[k][q] += mu[r],
                _ => {}
            }
        }
        let nv = NX + NU;
        for k in 0..=n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            let tk = self.t[k];
            let wk = h * self.lgl.weights()[k];
            let blk = &mut blocks[k];
            for p in 0..nv {
                for q in p..nv {
                    let mut xh = x.map(HyperDual64::from_re);
                    let mut uh = u.map(HyperDual64::from_re);
                    let set = |xh: &mut SVector<HyperDual64, NX>,
                               uh: &mut SVector<HyperDual64, NU>,
                               v: usize,
                               first: bool| {
                        let e = if v < NX { &mut xh[v] } else { &mut uh[v - NX] };
                        if first {
                            e.eps1 = 1.0;
                        } else {
                            e.eps2 = 1.0;
                        }
                    };
                    set(&mut xh, &mut uh, p, true);
                    set(&mut xh, &mut uh, q, false);
                    let th: HyperDual64 = cst(tk);
                    let fv = self.ocp.model.f(th, &xh, &uh);
                    let mut s = self.ocp.cost.lagrange(th, &xh, &uh) * wk;
                    for i in 0..NX {
                        s += fv[i] * omega[k][i];
                    }
                    if NG > 0 {
                        let gv = self.ocp.path.g(th, &xh, &uh);
                        for r in 0..NG {
                            s += gv[r] * mu_path[k][r];
                        }
                    }
                    if k == n && p < NX && q < NX {
                        s += self.ocp.cost.mayer(th, &xh);
                    }
                    blk[(p, q)] = s.eps1eps2;
                    blk[(q, p)] = s.eps1eps2;
                }
            }
            finite(blk.as_slice(), "Lagrangian Hessian")?;
        }
        Ok(())
    }
}

/// The solution of an LGL solve: nodal values and the solver's report.
#[derive(Clone, Debug)]
pub struct LglSolution<const NX: usize, const NU: usize> {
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
    /// Multipliers of the bounds on (x_0, u_0..u_N).
    pub nu: Vec<f64>,
    bary: Vec<f64>,
}

impl<const NX: usize, const NU: usize> LglSolution<NX, NU> {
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
pub struct LglSolver<M, C, P, const NX: usize, const NU: usize, const NG: usize> {
    tr: LglTranscription<M, C, P, NX, NU, NG>,
    sqp: SqpSolver,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> std::fmt::Debug
    for LglSolver<M, C, P, NX, NU, NG>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LglSolver").field("tr", &self.tr).field("sqp", &self.sqp).finish()
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> LglSolver<M, C, P, NX, NU, NG>
where
    M: Dynamics<NX, NU>,
    C: OcpCost<NX, NU>,
    P: PathConstraints<NX, NU, NG>,
{
    /// Transcribe `ocp` and allocate the solver.
    ///
    /// # Errors
    /// Invalid settings or problem data.
    pub fn new(ocp: Ocp<M, C, P, NX, NU, NG>, lgl: LglSettings, sqp: SqpSettings) -> Result<Self, OcpError> {
        let tr = LglTranscription::new(ocp, &lgl)?;
        let sqp = SqpSolver::new(&tr, sqp)?;
        Ok(Self { tr, sqp })
    }

    /// The transcription.
    pub fn transcription(&self) -> &LglTranscription<M, C, P, NX, NU, NG> {
        &self.tr
    }

    /// Change the horizon (keeps the current primal values per node; multipliers are
    /// re-estimated on the next solve unless the horizon is changed back).
    ///
    /// # Errors
    /// Non-finite or empty horizon.
    pub fn set_horizon(&mut self, t0: f64, tf: f64) -> Result<(), OcpError> {
        self.tr.set_horizon(t0, tf)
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
    /// the midpoint of their bounds or, with an infinite side, 0 clamped to the bounds.
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_cold(&mut self) -> Result<LglSolution<NX, NU>, OcpError> {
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

    /// Solve from a guess given as functions of time (multipliers reset).
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_from(
        &mut self,
        x: impl Fn(f64) -> SVector<f64, NX>,
        u: impl Fn(f64) -> SVector<f64, NU>,
    ) -> Result<LglSolution<NX, NU>, OcpError> {
        let xs: Vec<_> = self.tr.times().iter().map(|&t| x(t)).collect();
        let us: Vec<_> = self.tr.times().iter().map(|&t| u(t)).collect();
        self.tr.pack(&xs, &us, &mut self.sqp.y, &mut self.sqp.w);
        self.sqp.reset_duals();
        self.run()
    }

    /// Warm start from a previous solution: primal values resampled at the current nodes by
    /// its interpolating polynomials, its multipliers μ, ν (and λ when the nodes are the same;
    /// else λ is re-estimated). Then solve.
    ///
    /// # Errors
    /// As [`SqpSolver::solve`].
    pub fn solve_warm(&mut self, prev: &LglSolution<NX, NU>) -> Result<LglSolution<NX, NU>, OcpError> {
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

    fn run(&mut self) -> Result<LglSolution<NX, NU>, OcpError> {
        let start = Instant::now();
        let report = self.sqp.solve(&mut self.tr)?;
        let solve_ms = start.elapsed().as_secs_f64() * 1e3;
        let (x, u) = self.tr.unpack(&self.sqp.y, &self.sqp.w);
        Ok(LglSolution {
            status: report.status,
            cost: report.cost,
            iterations: report.iterations,
            solve_ms,
            report,
            t: self.tr.times().to_vec(),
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
