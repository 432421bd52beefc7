//! The condensed MPC QP solver: a Goldfarb–Idnani dual active-set method like
//! [`crate::ocp::qp_dense`], specialised for MPC where the Hessian is fixed and the rows are
//! sparse:
//!
//! - H = LLᵀ is factorised once ([`CondensedQp::set_hessian`]) and J₀ = L⁻ᵀ kept, so a solve
//!   starts from a copy of J₀ (O(n²)) instead of an O(n³) factorisation;
//! - rows are stored sparse (CSR): a bound row costs O(1) to evaluate and O(n) to add;
//! - a warm start is a list of rows (the previous step's active set, shifted) that are added
//!   first, before the most-violated-row scan. GI reaches the same unique optimum from any
//!   order of additions (each keeps the iterate optimal on its active set, dual feasible), so a
//!   warm start changes the cost, never the solution.
//!
//! minimise ½xᵀHx + gᵀx subject to a_iᵀx = b_i (the first `n_eq` rows) and a_iᵀx ≤ b_i.
//!
//! Until `qp_dense` offers a pre-factorised Hessian, sparse rows and a warm start, this is
//! its MPC variant (crate-private).

use nalgebra::{DMatrix, DVector};

/// How a solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CqpStatus {
    Solved,
    Infeasible,
    MaxIterations,
}

/// Constraint rows in compressed sparse row form.
#[derive(Clone, Debug, Default)]
pub(crate) struct SparseRows {
    pub(crate) ptr: Vec<usize>,
    pub(crate) col: Vec<usize>,
    pub(crate) val: Vec<f64>,
}

impl SparseRows {
    fn dot(&self, i: usize, x: &DVector<f64>) -> f64 {
        (self.ptr[i]..self.ptr[i + 1]).map(|k| self.val[k] * x[self.col[k]]).sum()
    }
    fn rows(&self) -> usize {
        self.ptr.len().saturating_sub(1)
    }
}

/// Lower Cholesky factor of a symmetric positive definite matrix in place (the lower triangle
/// is read and overwritten; the strict upper triangle is left as it was); false when the
/// matrix is not positive definite or not finite. Left-looking by columns, so every inner
/// loop runs down a contiguous column of the column-major storage.
pub(crate) fn cholesky_in_place(l: &mut DMatrix<f64>) -> bool {
    let n = l.nrows();
    let data = l.as_mut_slice();
    for c in 0..n {
        let (done, rest) = data.split_at_mut(c * n);
        let col = &mut rest[..n];
        for k in 0..c {
            let lk = &done[k * n..(k + 1) * n];
            let coef = lk[c];
            if coef != 0.0 {
                for (x, &y) in col[c..].iter_mut().zip(&lk[c..]) {
                    *x -= coef * y;
                }
            }
        }
        let s = col[c];
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        let inv = 1.0 / s.sqrt();
        for x in &mut col[c..] {
            *x *= inv;
        }
    }
    true
}

/// Solver state and workspaces, sized once.
#[derive(Clone, Debug)]
pub(crate) struct CondensedQp {
    n: usize,
    j0: DMatrix<f64>,
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    x: DVector<f64>,
    d: DVector<f64>,
    z: DVector<f64>,
    rv: Vec<f64>,
    active: Vec<usize>,
    u: Vec<f64>,
    is_active: Vec<bool>,
    anorm: Vec<f64>,
    iterations: usize,
    max_iter: usize,
    feas_tol: f64,
}

impl CondensedQp {
    /// Workspaces for n variables and m rows.
    pub(crate) fn new(n: usize, m: usize, max_iter: usize) -> Self {
        Self {
            n,
            j0: DMatrix::zeros(n, n),
            j: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            x: DVector::zeros(n),
            d: DVector::zeros(n),
            z: DVector::zeros(n),
            rv: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            is_active: vec![false; m],
            anorm: vec![0.0; m],
            iterations: 0,
            max_iter,
            feas_tol: 1e-12,
        }
    }

    /// Factorise H (n × n, symmetric positive definite) and keep J₀ = L⁻ᵀ; false if H is not
    /// positive definite. In place, in the solver's workspaces.
    pub(crate) fn set_hessian(&mut self, h: &DMatrix<f64>) -> bool {
        let n = self.n;
        let l = &mut self.r; // the factor, temporarily in R's storage
        l.copy_from(h);
        if !cholesky_in_place(l) {
            return false;
        }
        // Row k of J₀ = L⁻ᵀ is column k of L⁻¹: forward substitution L y = e_k by columns of L
        // (contiguous), y in J's storage as scratch, then copied into row k of J₀.
        self.j0.fill(0.0);
        let ls = l.as_slice();
        let y = self.j.as_mut_slice();
        for k in 0..n {
            let y = &mut y[..n];
            y.fill(0.0);
            y[k] = 1.0;
            for c in k..n {
                let lc = &ls[c * n..(c + 1) * n];
                let yc = y[c] / lc[c];
                y[c] = yc;
                if yc != 0.0 {
                    for (yi, &li) in y[c + 1..].iter_mut().zip(&lc[c + 1..]) {
                        *yi -= yc * li;
                    }
                }
            }
            for i in k..n {
                self.j0[(k, i)] = y[i];
            }
        }
        self.r.fill(0.0);
        true
    }

    /// Row norms ‖a_i‖∞ for the scaled violation; call after the rows change.
    pub(crate) fn set_rows(&mut self, rows: &SparseRows) {
        for i in 0..rows.rows() {
            self.anorm[i] = (rows.ptr[i]..rows.ptr[i + 1]).fold(0.0f64, |s, k| s.max(rows.val[k].abs()));
        }
    }

    pub(crate) fn x(&self) -> &[f64] {
        self.x.as_slice()
    }

    pub(crate) fn active(&self) -> &[usize] {
        &self.active
    }

    pub(crate) fn iterations(&self) -> usize {
        self.iterations
    }

    fn violation_tol(&self, b: &[f64], i: usize, xmax: f64) -> f64 {
        self.feas_tol * 1.0f64.max(b[i].abs()).max(self.anorm[i] * xmax)
    }

    /// Solve; `warm` lists rows to try first (any order, duplicates and equalities ignored).
    pub(crate) fn solve(
        &mut self,
        g: &DVector<f64>,
        rows: &SparseRows,
        b: &[f64],
        n_eq: usize,
        warm: &[usize],
    ) -> CqpStatus {
        let m = rows.rows();
        self.iterations = 0;
        self.active.clear();
        self.u.clear();
        self.is_active[..m].fill(false);
        self.j.copy_from(&self.j0);
        self.r.fill(0.0);
        // x = −J Jᵀ g.
        self.d.gemv_tr(1.0, &self.j, g, 0.0);
        self.x.gemv(-1.0, &self.j, &self.d, 0.0);
        for i in 0..n_eq {
            self.directions(rows, i);
            let s = b[i] - rows.dot(i, &self.x);
            let zn = self.zn(rows, i);
            if zn <= 1e-20 * self.d.norm_squared() {
                if s.abs() > self.violation_tol(b, i, self.x.amax()) {
                    return CqpStatus::Infeasible;
                }
                continue;
            }
            // n_p = −a_p: the step t z moves a_pᵀx by −t·zn; t = −s/zn reaches the row.
            let t = -s / zn;
            self.x.axpy(t, &self.z, 1.0);
            for (uk, rk) in self.u.iter_mut().zip(&self.rv) {
                *uk -= t * rk;
            }
            self.add_active(i, t);
        }
        let mut w = 0;
        loop {
            // Next row: from the warm list while it lasts, then the most violated (scaled).
            let mut p = usize::MAX;
            let xmax = self.x.amax();
            while w < warm.len() && p == usize::MAX {
                let i = warm[w];
                w += 1;
                if i >= n_eq
                    && i < m
                    && !self.is_active[i]
                    && b[i] - rows.dot(i, &self.x) < -self.violation_tol(b, i, xmax)
                {
                    p = i;
                }
            }
            if p == usize::MAX {
                let mut worst = 0.0;
                for i in n_eq..m {
                    if self.is_active[i] {
                        continue;
                    }
                    let s = b[i] - rows.dot(i, &self.x);
                    if -s > self.violation_tol(b, i, xmax) {
                        let v = -s / self.anorm[i].max(f64::MIN_POSITIVE);
                        if v > worst {
                            worst = v;
                            p = i;
                        }
                    }
                }
            }
            if p == usize::MAX {
                return CqpStatus::Solved;
            }
            let mut up = 0.0;
            loop {
                self.iterations += 1;
                if self.iterations > self.max_iter {
                    return CqpStatus::MaxIterations;
                }
                self.directions(rows, p);
                let s = b[p] - rows.dot(p, &self.x);
                let zn = self.zn(rows, p);
                let t2 = if zn > 1e-20 * self.d.norm_squared() { (-s / zn).max(0.0) } else { f64::INFINITY };
                let (mut t, mut drop) = (t2, None);
                for (k, &row) in self.active.iter().enumerate() {
                    let rk = self.rv[k];
                    if row >= n_eq && rk > 0.0 && self.u[k] / rk < t {
                        t = self.u[k] / rk;
                        drop = Some(k);
                    }
                }
                if !t.is_finite() {
                    return CqpStatus::Infeasible;
                }
                if t2.is_finite() {
                    self.x.axpy(t, &self.z, 1.0);
                }
                for (uk, rk) in self.u.iter_mut().zip(&self.rv) {
                    *uk -= t * rk;
                }
                up += t;
                match drop {
                    None => {
                        self.add_active(p, up);
                        break;
                    }
                    Some(k) => self.drop_active(k),
                }
            }
        }
    }

    /// zᵀn_p with n_p = −a_p.
    fn zn(&self, rows: &SparseRows, p: usize) -> f64 {
        -(rows.ptr[p]..rows.ptr[p + 1]).map(|k| rows.val[k] * self.z[rows.col[k]]).sum::<f64>()
    }

    /// d = Jᵀn_p (n_p = −a_p, sparse), the primal step z = J₂d₂ and the dual step r = R⁻¹d₁.
    /// Column-wise on the column-major J (contiguous slices: no strided access).
    fn directions(&mut self, rows: &SparseRows, p: usize) {
        let (n, q) = (self.n, self.active.len());
        let (lo, hi) = (rows.ptr[p], rows.ptr[p + 1]);
        let (cols, vals) = (&rows.col[lo..hi], &rows.val[lo..hi]);
        let js = self.j.as_slice();
        for (i, col) in js.chunks_exact(n).enumerate() {
            self.d[i] = -cols.iter().zip(vals).map(|(&c, &v)| v * col[c]).sum::<f64>();
        }
        let z = self.z.as_mut_slice();
        z.fill(0.0);
        for (c, col) in js.chunks_exact(n).enumerate().skip(q) {
            let dc = self.d[c];
            if dc != 0.0 {
                for (zk, &jk) in z.iter_mut().zip(col) {
                    *zk += jk * dc;
                }
            }
        }
        self.rv.clear();
        self.rv.resize(q, 0.0);
        let rs = self.r.as_slice();
        for i in (0..q).rev() {
            let mut s = self.d[i];
            for c in i + 1..q {
                s -= rs[c * n + i] * self.rv[c];
            }
            self.rv[i] = s / rs[i * n + i];
        }
    }

    /// Rotate columns a < b of J: (a, b) ← (c·a + s·b, s·a − c·b).
    fn rotate_j(&mut self, a: usize, b: usize, cc: f64, ss: f64) {
        let n = self.n;
        let (left, right) = self.j.as_mut_slice().split_at_mut(b * n);
        let ca = &mut left[a * n..(a + 1) * n];
        let cb = &mut right[..n];
        for (x, y) in ca.iter_mut().zip(cb.iter_mut()) {
            let (t1, t2) = (*x, *y);
            *x = cc * t1 + ss * t2;
            *y = ss * t1 - cc * t2;
        }
    }

    /// Add row p with multiplier u: Givens rotations zero d below position q.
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
            self.rotate_j(c - 1, c, cc, ss);
        }
        for i in 0..=q {
            self.r[(i, q)] = self.d[i];
        }
        self.active.push(p);
        self.u.push(u);
        self.is_active[p] = true;
    }

    /// Remove the k-th active row; Givens rotations restore R's triangle.
    fn drop_active(&mut self, k: usize) {
        let n = self.n;
        let q = self.active.len();
        let row = self.active.remove(k);
        self.u.remove(k);
        self.is_active[row] = false;
        let rs = self.r.as_mut_slice();
        rs.copy_within((k + 1) * n..q * n, k * n);
        rs[(q - 1) * n..q * n].fill(0.0);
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
            self.rotate_j(c, c + 1, cc, ss);
        }
    }
}
