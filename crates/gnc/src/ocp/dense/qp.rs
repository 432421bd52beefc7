//! A dense dual active-set QP solver (Goldfarb–Idnani) for small strictly convex QPs with
//! hard and ℓ1-elastic constraints: the SQP's condensed subproblem.
//!
//! # The problem
//!
//! minimise ½xᵀHx + gᵀx + Σ_{elastic i} ρ_i·max(0, a_iᵀx − b_i)
//! subject to a_iᵀx = b_i (rows of kind [`RowKind::Eq`]) and a_iᵀx ≤ b_i ([`RowKind::Le`]),
//! H symmetric positive definite (n × n), A (m × n), one [`RowKind`] per row.
//!
//! An elastic row ([`RowKind::Elastic`]) is the slack formulation
//! a_iᵀx − s_i ≤ b_i, s_i ≥ 0, cost ρ_i s_i, with the slack eliminated: its multiplier is
//! confined to [0, ρ_i]. An elastic equality is two elastic rows (a, b) and (−a, −b).
//!
//! # The method
//!
//! Goldfarb & Idnani (1983), as in quadprog: start at the unconstrained minimiser −H⁻¹g, add
//! the equalities, then repeatedly add the most violated constraint (violation scaled by
//! ‖a_i‖), keeping the active constraints satisfied and their multipliers nonnegative,
//! dropping a constraint whose multiplier reaches zero. The factorisation J = L⁻ᵀQ,
//! N_A = Q [R; 0] with H = LLᵀ is updated by Givens rotations, so one iteration costs
//! O(n²) after the O(n³) Cholesky factorisation. Elastic rows extend the method to bounded
//! multipliers: when a multiplier reaches its bound ρ_i the row is flipped — its term
//! ρ_i a_i moves into the gradient and the row becomes −a_iᵀx ≤ −b_i with multiplier
//! ρ_i − μ_i ∈ [0, ρ_i] — which is the same dual problem in a new parametrisation, so the
//! dual objective still increases monotonically and the method terminates.
//!
//! Conventions: the multipliers μ (one per row, [`DenseQp::multipliers`]) satisfy
//! Hx + g + Aᵀμ = 0 at the solution, μ_i ≥ 0 for `Le`, μ_i ∈ [0, ρ_i] for `Elastic`, any sign
//! for `Eq`.
//!
//! Workspaces (Cholesky factor, J, R, step vectors) are allocated for n and reused; calls
//! with a different n reallocate them.

use crate::ocp::OcpError;
use nalgebra::{DMatrix, DVector};

/// The kind of one constraint row a_iᵀx ? b_i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RowKind {
    /// Hard equality a_iᵀx = b_i.
    Eq,
    /// Hard inequality a_iᵀx ≤ b_i.
    Le,
    /// ℓ1-elastic inequality: violation a_iᵀx − b_i > 0 allowed at cost ρ·violation
    /// (the value, > 0 and finite, in the objective's units per unit of a_iᵀx).
    Elastic(f64),
}

/// How a [`DenseQp::solve`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// Optimal (every row satisfied to the feasibility tolerance, multipliers dual feasible).
    Solved,
    /// The hard constraints are inconsistent (or dependent equalities conflict).
    Infeasible,
    /// The iteration limit was reached.
    MaxIterations,
    /// H is not positive definite (its Cholesky factorisation failed) or the data are not
    /// finite.
    NotConvex,
}

/// Settings of the dense QP solver.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseQpSettings {
    /// Iteration limit: constraint additions, drops and flips (default 500).
    pub max_iter: usize,
    /// Relative feasibility tolerance: row i counts as violated when
    /// a_iᵀx − b_i > tol·max(1, |b_i|, ‖a_i‖∞‖x‖∞) (default 1e-12).
    pub feas_tol: f64,
}

impl Default for DenseQpSettings {
    fn default() -> Self {
        Self { max_iter: 500, feas_tol: 1e-12 }
    }
}

impl DenseQpSettings {
    /// Check every field's range.
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), OcpError> {
        if self.max_iter == 0 {
            return Err(OcpError::InvalidSettings { field: "max_iter", reason: "must be ≥ 1".into() });
        }
        if !(self.feas_tol.is_finite() && self.feas_tol > 0.0) {
            return Err(OcpError::InvalidSettings {
                field: "feas_tol",
                reason: format!("must be finite and > 0, got {}", self.feas_tol),
            });
        }
        Ok(())
    }
}

/// The solver and its workspace.
#[derive(Clone, Debug)]
pub struct DenseQp {
    settings: DenseQpSettings,
    n: usize,
    /// Cholesky factor, then J.
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    x: DVector<f64>,
    d: DVector<f64>,
    z: DVector<f64>,
    np: DVector<f64>,
    rv: Vec<f64>,
    active: Vec<usize>,
    u: Vec<f64>,
    sigma: Vec<f64>,
    is_active: Vec<bool>,
    anorm: Vec<f64>,
    // Aᵀ of the current solve (rows of A contiguous).
    at: Vec<f64>,
    mult: Vec<f64>,
    iterations: usize,
    // J not yet formed from the Cholesky factor held in R's storage ([`DenseQp::solve_factored`]).
    j_pending: bool,
}

/// Which step length limited a Goldfarb–Idnani step.
#[derive(Clone, Copy, PartialEq)]
enum Limit {
    Full,
    Drop(usize),
    FlipActive(usize),
    FlipNew,
}

/// H n × n with n = g.len(), A m × n with m = b.len(), one kind per row.
fn check_dims(
    h: &DMatrix<f64>,
    g: &[f64],
    a: &DMatrix<f64>,
    b: &[f64],
    kinds: &[RowKind],
) -> Result<(), OcpError> {
    let (n, m) = (g.len(), b.len());
    for (what, e, got) in [
        ("H rows", n, h.nrows()),
        ("H columns", n, h.ncols()),
        ("A columns", n, a.ncols()),
        ("A rows", m, a.nrows()),
        ("row kinds", m, kinds.len()),
    ] {
        if e != got {
            return Err(OcpError::Dimension { what, expected: e, got });
        }
    }
    Ok(())
}

/// g, A and b finite, and every elastic penalty finite and positive.
fn data_valid(g: &[f64], a: &DMatrix<f64>, b: &[f64], kinds: &[RowKind]) -> bool {
    [g, a.as_slice(), b].into_iter().all(crate::ocp::all_finite)
        && kinds.iter().all(|k| match *k {
            RowKind::Elastic(rho) => rho.is_finite() && rho > 0.0,
            _ => true,
        })
}

impl DenseQp {
    /// A solver for n variables.
    ///
    /// # Errors
    /// Invalid settings.
    pub fn new(n: usize, settings: DenseQpSettings) -> Result<Self, OcpError> {
        settings.validate()?;
        Ok(Self {
            settings,
            n,
            j: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            x: DVector::zeros(n),
            d: DVector::zeros(n),
            z: DVector::zeros(n),
            np: DVector::zeros(n),
            rv: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            sigma: Vec::new(),
            is_active: Vec::new(),
            anorm: Vec::new(),
            at: Vec::new(),
            mult: Vec::new(),
            iterations: 0,
            j_pending: false,
        })
    }

    /// The solution x of the last solve.
    pub fn x(&self) -> &[f64] {
        self.x.as_slice()
    }

    /// The multipliers of the last solve, one per row (Hx + g + Aᵀμ = 0).
    pub fn multipliers(&self) -> &[f64] {
        &self.mult
    }

    /// Iterations (additions, drops, flips) of the last solve.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// The objective ½xᵀHx + gᵀx + Σ ρ_i max(0, a_iᵀx − b_i) at the last solution.
    pub fn objective(
        &self,
        h: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        kinds: &[RowKind],
    ) -> f64 {
        let x = &self.x;
        let mut f = 0.5 * x.dot(&(h * x)) + g.iter().zip(x.iter()).map(|(p, q)| p * q).sum::<f64>();
        for (i, k) in kinds.iter().enumerate() {
            if let RowKind::Elastic(rho) = *k {
                f += rho * (a.row(i).transpose().dot(x) - b[i]).max(0.0);
            }
        }
        f
    }

    fn resize(&mut self, n: usize) {
        if n != self.n {
            self.n = n;
            self.j = DMatrix::zeros(n, n);
            self.r = DMatrix::zeros(n, n);
            self.x = DVector::zeros(n);
            self.d = DVector::zeros(n);
            self.z = DVector::zeros(n);
            self.np = DVector::zeros(n);
        }
    }

    /// Solve the QP (see the [module documentation](self)).
    ///
    /// # Errors
    /// [`OcpError::Dimension`] when H is not n × n with n = g.len(), or A, b, kinds disagree.
    pub fn solve(
        &mut self,
        h: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        kinds: &[RowKind],
    ) -> Result<QpStatus, OcpError> {
        check_dims(h, g, a, b, kinds)?;
        self.reset(a, g.len(), b.len());
        let finite = crate::ocp::all_finite(h.as_slice()) && data_valid(g, a, b, kinds);
        if !finite || !self.factorize(h) {
            self.x.fill(0.0);
            return Ok(QpStatus::NotConvex);
        }
        self.unconstrained_minimum(g);
        Ok(self.active_set(a, b, kinds))
    }

    /// Solve the QP for H = LLᵀ given by its Cholesky factor `l` (n × n, lower triangle read:
    /// e.g. a factor the caller already has from checking H's definiteness). The Cholesky
    /// factorisation is skipped, and J = L⁻ᵀ is formed only when a constraint is to be added:
    /// a QP whose unconstrained minimiser −L⁻ᵀL⁻¹g satisfies every row costs two triangular
    /// solves. [`QpStatus::NotConvex`] when a diagonal entry of L is not positive or the
    /// data are not finite.
    ///
    /// # Errors
    /// As [`solve`](Self::solve), with L in the place of H.
    pub fn solve_factored(
        &mut self,
        l: &DMatrix<f64>,
        g: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        kinds: &[RowKind],
    ) -> Result<QpStatus, OcpError> {
        check_dims(l, g, a, b, kinds)?;
        self.reset(a, g.len(), b.len());
        let n = self.n;
        let finite = data_valid(g, a, b, kinds)
            && (0..n).all(|i| {
                let d = l[(i, i)];
                d > 0.0 && d.is_finite() && l.column(i).rows(i, n - i).iter().all(|v| v.is_finite())
            });
        if !finite {
            self.x.fill(0.0);
            return Ok(QpStatus::NotConvex);
        }
        // L into R's storage, where `form_j_if_pending` takes it from (it reads Lᵀ's upper
        // triangle: L's lower one only).
        let rs = self.r.as_mut_slice();
        super::kernels::copy(rs, l.as_slice());
        // x = −L⁻ᵀ(L⁻¹g): forward by columns (axpys), backward by dot products of columns.
        let x = self.x.as_mut_slice();
        x.copy_from_slice(g);
        for (c, col) in rs.chunks_exact(n.max(1)).enumerate().take(n) {
            let v = x[c] / col[c];
            x[c] = v;
            for (xi, &lic) in x[c + 1..].iter_mut().zip(&col[c + 1..]) {
                *xi -= lic * v;
            }
        }
        for c in (0..n).rev() {
            let col = &rs[c * n..(c + 1) * n];
            let s = x[c] - super::kernels::dot(&col[c + 1..], &x[c + 1..]);
            x[c] = s / col[c];
        }
        x.iter_mut().for_each(|v| *v = -*v);
        self.j_pending = true;
        Ok(self.active_set(a, b, kinds))
    }

    /// From the unconstrained minimiser: the equalities, then the most violated rows in turn.
    fn active_set(&mut self, a: &DMatrix<f64>, b: &[f64], kinds: &[RowKind]) -> QpStatus {
        if let Some(status) = self.add_equalities(a, b, kinds) {
            return status;
        }
        loop {
            let Some(p) = self.most_violated(b, kinds) else {
                return self.finish(QpStatus::Solved, kinds);
            };
            if let Some(status) = self.add_constraint(a, b, kinds, p) {
                return status;
            }
        }
    }

    /// Size the workspace for n variables and m rows, nothing active, and the rows' norms.
    fn reset(&mut self, a: &DMatrix<f64>, n: usize, m: usize) {
        self.resize(n);
        self.j_pending = false;
        self.iterations = 0;
        self.mult.clear();
        self.mult.resize(m, 0.0);
        self.active.clear();
        self.u.clear();
        self.sigma.clear();
        self.sigma.resize(m, 1.0);
        self.is_active.clear();
        self.is_active.resize(m, false);
        // Aᵀ: the rows of A contiguous, for the slacks of every pricing pass.
        self.at.clear();
        self.at.resize(m * n, 0.0);
        for (k, col) in a.as_slice().chunks_exact(m.max(1)).enumerate().take(n) {
            for (i, &v) in col.iter().enumerate() {
                self.at[i * n + k] = v;
            }
        }
        self.anorm.clear();
        for i in 0..m {
            self.anorm.push(self.at[i * n..(i + 1) * n].iter().fold(0.0f64, |s, v| s.max(v.abs())));
        }
    }

    /// x = −H⁻¹g = −J Jᵀ g.
    fn unconstrained_minimum(&mut self, g: &[f64]) {
        let n = self.n;
        for (dk, jk) in self.d.iter_mut().zip(self.j.as_slice().chunks_exact(n.max(1))) {
            *dk = super::kernels::dot(jk, g);
        }
        self.x.gemv(-1.0, &self.j, &self.d, 0.0);
    }

    /// Add the equality rows (never dropped); `Some` when they are inconsistent.
    fn add_equalities(&mut self, a: &DMatrix<f64>, b: &[f64], kinds: &[RowKind]) -> Option<QpStatus> {
        for i in 0..b.len() {
            if kinds[i] != RowKind::Eq {
                continue;
            }
            self.form_j_if_pending();
            self.set_np(a, i);
            self.directions();
            let s = self.slack(b, i);
            let zn = self.z.dot(&self.np);
            let dd = self.d.norm_squared();
            if zn <= 1e-20 * dd {
                // Dependent on the equalities already active: consistent or not.
                if -s > self.tol(b, i, self.x.amax()) {
                    return Some(self.finish(QpStatus::Infeasible, kinds));
                }
                continue;
            }
            let t = -s / zn;
            self.x.axpy(t, &self.z, 1.0);
            for (uk, rk) in self.u.iter_mut().zip(&self.rv) {
                *uk -= t * rk;
            }
            self.add_active(i, t);
        }
        None
    }

    /// The most violated inactive row (in its current orientation), violation scaled by
    /// ‖a_i‖; `None` when every row is satisfied.
    fn most_violated(&self, b: &[f64], kinds: &[RowKind]) -> Option<usize> {
        let mut p = None;
        let mut worst = 0.0;
        let xmax = self.x.amax();
        for i in 0..b.len() {
            if self.is_active[i] || kinds[i] == RowKind::Eq {
                continue;
            }
            let s = self.slack(b, i);
            if -s > self.tol(b, i, xmax) {
                let v = -s / self.anorm[i].max(f64::MIN_POSITIVE);
                if v > worst {
                    worst = v;
                    p = Some(i);
                }
            }
        }
        p
    }

    /// Make row p satisfied: Goldfarb–Idnani steps until it is added (or flipped), dropping
    /// or flipping the active rows whose multipliers reach a bound. `Some` ends the solve.
    fn add_constraint(
        &mut self,
        a: &DMatrix<f64>,
        b: &[f64],
        kinds: &[RowKind],
        p: usize,
    ) -> Option<QpStatus> {
        let ub_p = match kinds[p] {
            RowKind::Elastic(rho) => rho,
            _ => f64::INFINITY,
        };
        let mut up = 0.0;
        self.form_j_if_pending();
        loop {
            self.iterations += 1;
            if self.iterations > self.settings.max_iter {
                return Some(self.finish(QpStatus::MaxIterations, kinds));
            }
            self.set_np(a, p);
            self.directions();
            let s = self.slack(b, p);
            let zn = self.z.dot(&self.np);
            let dd = self.d.norm_squared();
            let t2 = if zn > 1e-20 * dd { (-s / zn).max(0.0) } else { f64::INFINITY };
            let (t, limit) = self.step_length(kinds, t2, ub_p - up);
            if !t.is_finite() {
                return Some(self.finish(QpStatus::Infeasible, kinds));
            }
            let t = t.max(0.0);
            if t2.is_finite() {
                self.x.axpy(t, &self.z, 1.0);
            }
            for (uk, rk) in self.u.iter_mut().zip(&self.rv) {
                *uk -= t * rk;
            }
            up += t;
            match limit {
                Limit::Full => {
                    self.add_active(p, up);
                    return None;
                }
                Limit::FlipNew => {
                    self.sigma[p] = -self.sigma[p];
                    return None;
                }
                Limit::Drop(k) => {
                    self.drop_active(k);
                }
                Limit::FlipActive(k) => {
                    let row = self.active[k];
                    self.drop_active(k);
                    self.sigma[row] = -self.sigma[row];
                }
            }
        }
    }

    /// The step length along the current direction: the full (primal) step t2, the new row's
    /// multiplier reaching its bound (`room` left below it), or an active multiplier reaching
    /// zero or its elastic bound — the smallest, and which one it was.
    fn step_length(&self, kinds: &[RowKind], t2: f64, room: f64) -> (f64, Limit) {
        let mut t = t2;
        let mut limit = Limit::Full;
        if room < t {
            t = room;
            limit = Limit::FlipNew;
        }
        for (k, &row) in self.active.iter().enumerate() {
            let rk = self.rv[k];
            match kinds[row] {
                RowKind::Eq => {}
                RowKind::Le => {
                    if rk > 0.0 && self.u[k] / rk < t {
                        t = self.u[k] / rk;
                        limit = Limit::Drop(k);
                    }
                }
                RowKind::Elastic(rho) => {
                    if rk > 0.0 && self.u[k] / rk < t {
                        t = self.u[k] / rk;
                        limit = Limit::Drop(k);
                    } else if rk < 0.0 && (rho - self.u[k]) / (-rk) < t {
                        t = (rho - self.u[k]) / (-rk);
                        limit = Limit::FlipActive(k);
                    }
                }
            }
        }
        (t, limit)
    }

    /// Row i's slack in its current orientation: σ_i(b_i − a_iᵀx) (≥ 0 when satisfied).
    fn slack(&self, b: &[f64], i: usize) -> f64 {
        // A's row i, kept contiguous by `reset`.
        let s = b[i] - super::kernels::dot(&self.at[i * self.n..(i + 1) * self.n], self.x.as_slice());
        self.sigma[i] * s
    }

    /// Row i's feasibility tolerance, with xmax = ‖x‖∞.
    fn tol(&self, b: &[f64], i: usize, xmax: f64) -> f64 {
        self.settings.feas_tol * 1.0f64.max(b[i].abs()).max(self.anorm[i] * xmax)
    }

    /// n_p = −σ_p a_p (the constraint as n_pᵀx ≥ β_p).
    fn set_np(&mut self, a: &DMatrix<f64>, p: usize) {
        for k in 0..self.n {
            self.np[k] = -self.sigma[p] * a[(p, k)];
        }
    }

    /// d = Jᵀn_p, the primal step z = J₂d₂ and the dual step r = R⁻¹d₁.
    fn directions(&mut self) {
        let (n, q) = (self.n, self.active.len());
        self.d.gemv_tr(1.0, &self.j, &self.np, 0.0);
        self.z.fill(0.0);
        // On J's contiguous columns (the same sums, in the same order, as by entries).
        let z = self.z.as_mut_slice();
        for (c, jc) in self.j.as_slice().chunks_exact(n).enumerate().skip(q) {
            let dc = self.d[c];
            for (zk, &jk) in z.iter_mut().zip(jc) {
                *zk += jk * dc;
            }
        }
        self.rv.clear();
        self.rv.resize(q, 0.0);
        for i in (0..q).rev() {
            let mut s = self.d[i];
            for c in i + 1..q {
                s -= self.r[(i, c)] * self.rv[c];
            }
            self.rv[i] = s / self.r[(i, i)];
        }
    }

    /// H = LLᵀ in place, then J = L⁻ᵀ; false when H is not positive definite.
    ///
    /// Both by columns (axpys on contiguous columns, vectorised) with every entry's sum taken
    /// in the same order as the dot-product forms L_ic = (H_ic − Σ_k L_ik L_ck)/L_cc and
    /// J_ki = (δ_ki − Σ_{c=k}^{i−1} L_ic J_kc)/L_ii: the same rounding.
    fn factorize(&mut self, h: &DMatrix<f64>) -> bool {
        let n = self.n;
        super::kernels::copy(self.r.as_mut_slice(), h.as_slice());
        // The lower factor, temporarily in R's storage.
        let l = self.r.as_mut_slice();
        for c in 0..n {
            let (done, rest) = l.split_at_mut(c * n);
            let col = &mut rest[c..n];
            for k in 0..c {
                let lk = &done[k * n + c..(k + 1) * n];
                let lck = lk[0];
                for (v, &x) in col.iter_mut().zip(lk) {
                    *v -= x * lck;
                }
            }
            let s = col[0];
            if !(s > 0.0) || !s.is_finite() {
                return false;
            }
            let dcc = s.sqrt();
            col[0] = dcc;
            for v in &mut col[1..] {
                *v /= dcc;
            }
        }
        self.form_j();
        true
    }

    /// J = L⁻ᵀ when [`solve_factored`](Self::solve_factored) left it pending: by faer's
    /// blocked SIMD triangular solve LᵀJ = I (several times faster than the entry-order
    /// [`form_j`](Self::form_j) at these sizes; the factored path does not promise the
    /// rounding of [`solve`](Self::solve)); R cleared.
    fn form_j_if_pending(&mut self) {
        if !self.j_pending {
            return;
        }
        self.j_pending = false;
        let n = self.n;
        let js = self.j.as_mut_slice();
        js.fill(0.0);
        js.iter_mut().step_by(n + 1).for_each(|v| *v = 1.0);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            super::kernels::fref(&self.r).transpose(),
            super::kernels::fmut(&mut self.j),
            faer::Par::Seq,
        );
        self.r.fill(0.0);
    }

    /// J = L⁻ᵀ from the lower Cholesky factor L in R's storage; R cleared.
    fn form_j(&mut self) {
        let n = self.n;
        self.j_pending = false;
        let l = self.r.as_slice();
        // J = L⁻ᵀ (upper triangular): column i from the columns before it.
        self.j.fill(0.0);
        let js = self.j.as_mut_slice();
        for i in 0..n {
            let (done, rest) = js.split_at_mut(i * n);
            let v = &mut rest[..=i];
            v[i] = 1.0;
            for c in 0..i {
                let lic = l[c * n + i];
                for (vk, &jk) in v.iter_mut().zip(&done[c * n..=c * n + c]) {
                    *vk -= lic * jk;
                }
            }
            let lii = l[i * n + i];
            for vk in v.iter_mut() {
                *vk /= lii;
            }
        }
        self.r.fill(0.0);
    }

    /// Add row p (multiplier u) to the active set: Givens rotations zero d below position q.
    fn add_active(&mut self, p: usize, u: f64) {
        let (n, q) = (self.n, self.active.len());
        for c in (q + 1..n).rev() {
            let (cc, ss) = (self.d[c - 1], self.d[c]);
            let hyp = cc.hypot(ss);
            if hyp == 0.0 {
                continue;
            }
            let (cc, ss) = (cc / hyp, ss / hyp);
            self.d[c - 1] = hyp;
            self.d[c] = 0.0;
            // Columns c − 1 and c of J as slices (vectorised; the same arithmetic).
            let (left, right) = self.j.as_mut_slice().split_at_mut(c * n);
            let (a, b) = (&mut left[(c - 1) * n..], &mut right[..n]);
            for (t1, t2) in a.iter_mut().zip(b.iter_mut()) {
                let (v1, v2) = (*t1, *t2);
                *t1 = cc * v1 + ss * v2;
                *t2 = ss * v1 - cc * v2;
            }
        }
        for i in 0..=q {
            self.r[(i, q)] = self.d[i];
        }
        self.active.push(p);
        self.u.push(u);
        self.is_active[p] = true;
    }

    /// Remove the k-th active constraint; restore R to triangular form by Givens rotations.
    fn drop_active(&mut self, k: usize) {
        let n = self.n;
        let q = self.active.len();
        let row = self.active.remove(k);
        self.u.remove(k);
        self.is_active[row] = false;
        for c in k..q - 1 {
            for i in 0..n {
                self.r[(i, c)] = self.r[(i, c + 1)];
            }
        }
        for i in 0..n {
            self.r[(i, q - 1)] = 0.0;
        }
        let q = q - 1;
        for c in k..q {
            let (cc, ss) = (self.r[(c, c)], self.r[(c + 1, c)]);
            let hyp = cc.hypot(ss);
            if hyp == 0.0 {
                continue;
            }
            let (cc, ss) = (cc / hyp, ss / hyp);
            self.r[(c, c)] = hyp;
            self.r[(c + 1, c)] = 0.0;
            for col in c + 1..q {
                let (t1, t2) = (self.r[(c, col)], self.r[(c + 1, col)]);
                self.r[(c, col)] = cc * t1 + ss * t2;
                self.r[(c + 1, col)] = ss * t1 - cc * t2;
            }
            let (left, right) = self.j.as_mut_slice().split_at_mut((c + 1) * n);
            let (a, b) = (&mut left[c * n..], &mut right[..n]);
            for (t1, t2) in a.iter_mut().zip(b.iter_mut()) {
                let (v1, v2) = (*t1, *t2);
                *t1 = cc * v1 + ss * v2;
                *t2 = ss * v1 - cc * v2;
            }
        }
    }

    /// Multipliers in the rows' original orientation.
    fn finish(&mut self, status: QpStatus, kinds: &[RowKind]) -> QpStatus {
        for i in 0..self.mult.len() {
            self.mult[i] = match kinds[i] {
                RowKind::Elastic(rho) if self.sigma[i] < 0.0 => rho,
                _ => 0.0,
            };
        }
        for (k, &row) in self.active.iter().enumerate() {
            let u = self.u[k];
            self.mult[row] = match kinds[row] {
                RowKind::Elastic(rho) if self.sigma[row] < 0.0 => rho - u,
                _ => u,
            };
        }
        status
    }
}
