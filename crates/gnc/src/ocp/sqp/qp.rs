//! The elastic QP subproblem: its rows, the bound rows screened in and out, the trust
//! region's box on w, the dense active-set backend (clarabel's is in `qp_clarabel`) and the
//! multipliers the QP returns.

use super::SqpSolver;
use crate::ocp::OcpError;
use crate::ocp::dense::qp::{DenseQp, QpStatus, RowKind};
use nalgebra::DMatrix;

/// Row kinds of the elastic QP (for the multiplier bookkeeping).
#[derive(Clone, Copy, Debug)]
pub(super) enum Row {
    WUp(usize),
    WLo(usize),
    GEq(usize),
    GUp(usize),
    GLo(usize),
    SlackP(usize),
    SlackN(usize),
}

/// The proximal weight, relative to the reduced Hessian's diagonal scale, that makes a QP
/// the dense solver found not strictly convex solvable (see `solve_qp_dense`).
const FLAT_FLOOR: f64 = 1e-4;

impl SqpSolver {
    /// Build the elastic QP's rows (zero cone first, then the nonnegative cone) for the bound
    /// rows currently screened in, its sparsity pattern, and drop the clarabel instance (its
    /// structure changed).
    pub(super) fn set_rows(&mut self) {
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
    pub(super) fn update_qp_bounds(&mut self) {
        for i in 0..self.nw {
            let r = self.tr * (1.0 + self.w[i].abs());
            self.qlo[i] = self.wlo[i].max(self.w[i] - r);
            self.qhi[i] = self.whi[i].min(self.w[i] + r);
        }
    }

    /// Screen the bound rows on w: keep those within `bound_screen`·(1 + |w_i|) of the
    /// iterate (all of them when screening is off). Rebuilds the rows if the set changed.
    pub(super) fn screen_bounds(&mut self) {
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
    pub(super) fn solve_qp_screened(&mut self, rho: f64) -> Result<Option<u32>, OcpError> {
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

    /// Fill and solve the elastic QP; returns the QP iterations, or `None` when the QP backend
    /// failed.
    fn solve_qp(&mut self, rho: f64) -> Result<Option<u32>, OcpError> {
        if self.dense.is_some()
            && let Some(it) = self.solve_qp_dense()?
        {
            return Ok(Some(it));
        }
        self.solve_qp_clarabel(rho)
    }

    /// Fill and solve the elastic QP with the dense active-set solver; `None` when it did not
    /// solve it (the caller falls back to clarabel). Fills `qp_x` (step and slacks) and `qp_z`
    /// (the duals of the clarabel rows) exactly as the clarabel path does.
    fn solve_qp_dense(&mut self) -> Result<Option<u32>, OcpError> {
        let Some(mut qp) = self.dense.take() else { return Ok(None) };
        let out = self.solve_qp_dense_with(&mut qp);
        self.dense = Some(qp);
        out
    }

    fn solve_qp_dense_with(&mut self, qp: &mut DenseQp) -> Result<Option<u32>, OcpError> {
        self.fill_dense_rows();
        let mut status = if self.qp_factored {
            qp.solve_factored(&self.gram, self.gr.as_slice(), &self.dq_a, &self.dq_b, &self.dq_kinds)?
        } else {
            qp.solve(&self.hr, self.gr.as_slice(), &self.dq_a, &self.dq_b, &self.dq_kinds)?
        };
        if status == QpStatus::NotConvex {
            self.qp_factored = false;
            self.hr_exact = false;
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
        self.duals_from_dense(qp.x(), qp.multipliers());
        Ok(Some(qp.iterations() as u32))
    }

    /// The dense backend's rows a d ≤ b from the QP rows (an elastic equality is two rows).
    fn fill_dense_rows(&mut self) {
        let (ny, nf) = (self.ny, self.nf);
        let rho_e = self.settings.elastic_penalty;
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
    }

    /// `qp_x` (step, slacks) and `qp_z` (duals per clarabel row) from the dense solution x and
    /// its multipliers per dense row.
    fn duals_from_dense(&mut self, x: &[f64], mu: &[f64]) {
        let (nf, ng) = (self.nf, self.ng);
        let rho_e = self.settings.elastic_penalty;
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
    }

    /// The linearised violation of g after the step: the sum of the QP's slacks.
    pub(super) fn linearised_violation(&self) -> f64 {
        self.qp_x[self.nf..].iter().map(|v| v.max(0.0)).sum()
    }

    /// Multipliers μ (of g) and ν (of the bounds on w) from the QP duals.
    pub(super) fn multipliers_from_qp(&mut self) {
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
    }
}
