//! The reduced Hessian H_r = Qᵀ∇²ℒQ: which Hessian (the objective's alone far from a solution,
//! the exact Lagrangian's near one), its reduction by the element blocks, and its
//! regularisation to positive definiteness (proximal term, equality-row augmentation, δI).

use super::qp::Row;
use super::{CondensedNlp, Progress, SqpSolver};
use crate::ocp::OcpError;
use crate::ocp::dense::kernels;

impl SqpSolver {
    /// The regularised reduced Hessian H_r and the QP's linear term g_r = Qᵀ(∇f + H zp) at the
    /// iterate; returns the regularisation δ, `None` past `max_regularization`.
    ///
    /// Far from a solution the multipliers of an unstable problem can be huge and make the
    /// exact Hessian strongly indefinite: the objective's Hessian alone (Gauss–Newton for
    /// least-squares costs) until the iterate is nearly feasible and the steps are full, then
    /// the exact Lagrangian Hessian (quadratic convergence).
    pub(super) fn reduced_hessian<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        pr: &mut Progress,
    ) -> Result<Option<f64>, OcpError> {
        if !pr.exact_phase && pr.last_primal <= self.settings.exact_hessian_primal && pr.last_full {
            pr.exact_phase = true;
        }
        self.gn_on = false;
        if pr.exact_phase {
            nlp.hess_values(&self.y, &self.w, &self.lambda, &self.mu, &mut self.blocks)?;
        } else {
            self.objective_hessian(nlp)?;
        }
        self.reduce_hessian();
        self.linear_term();
        let Some((mut delta, convexified)) = self.regularize(pr.prox) else { return Ok(None) };
        if pr.exact_phase && convexified && self.settings.indefinite_fallback {
            // The exact reduced Hessian is indefinite here (not yet in the region of
            // second-order sufficiency): take this step with the objective's Hessian.
            self.objective_hessian(nlp)?;
            self.reduce_hessian();
            self.linear_term();
            let Some((d, _)) = self.regularize(pr.prox) else { return Ok(None) };
            delta = d;
        }
        Ok(Some(delta))
    }

    /// The real-time iteration's regularised reduced Hessian with the Gauss–Newton Hessian
    /// RᵀR + Σ blocks of the NLP (`rti_hessian`): H_r = (RQ)ᵀ(RQ) (R by its structural
    /// nonzeros, [`CondensedNlp::gauss_newton_pattern`]) plus the reduction of the
    /// nonzero blocks alone; returns δ as [`reduced_hessian`](Self::reduced_hessian). Not
    /// g_r: the feedback forms it, once the fixed components' change (the particular
    /// solution) is known. The caller checks that the NLP offers it.
    pub(super) fn reduced_hessian_gauss_newton<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
    ) -> Result<Option<f64>, OcpError> {
        nlp.gauss_newton_values(&self.y, &self.w, &mut self.gn_rows, &mut self.blocks)?;
        self.gn_on = true;
        // R Q over R's structural nonzeros by rows (CSR), column by column of Q (contiguous),
        // then one product (RQ)ᵀ(RQ). (The interleaved list `gn_nz` serves H dz.)
        let nr = self.gn_rows.nrows();
        let rs = self.gn_rows.as_slice();
        for (val, &(r, v)) in self.gn_val.iter_mut().zip(&self.gn_nz) {
            *val = rs[r + v * nr];
        }
        let (ptr, cols) = (&self.gn_ptr, &self.gn_cols);
        for r in 0..nr {
            for t in ptr[r]..ptr[r + 1] {
                self.gn_csr_val[t] = rs[r + cols[t] * nr];
            }
        }
        let vals = &self.gn_csr_val;
        let ld = self.qbasis.nrows();
        let qs = self.qbasis.as_slice();
        let rq = self.gn_red.as_mut_slice();
        for (out, q) in rq.chunks_exact_mut(nr).zip(qs.chunks_exact(ld)) {
            for (r, o) in out.iter_mut().enumerate() {
                let (a, b) = (ptr[r], ptr[r + 1]);
                let mut s = 0.0;
                for (&c, &v) in vals[a..b].iter().zip(&cols[a..b]) {
                    s += c * q[v];
                }
                *o = s;
            }
        }
        kernels::gemm_tn(&mut self.hr, &self.gn_red, &self.gn_red);
        self.add_nonzero_blocks();
        self.symmetrise_hr();
        Ok(self.regularize(0.0).map(|(delta, _)| delta))
    }

    /// H_r += Q_bᵀ H_b Q_b for each element block H_b with a nonzero entry (Q_b: the rows of Q
    /// on its indices), for Hessians whose blocks are mostly zero; notes which are nonzero
    /// (`block_nz`, for the products with H).
    fn add_nonzero_blocks(&mut self) {
        let nf = self.nf;
        let ld = self.qbasis.nrows();
        let qs = self.qbasis.as_slice();
        for ((idx, h), nz) in self.blocks_idx.iter().zip(&self.blocks).zip(self.block_nz.iter_mut()) {
            *nz = h.iter().any(|&v| v != 0.0);
            if !*nz {
                continue;
            }
            for (a, &ia) in idx.iter().enumerate() {
                for (b, &ib) in idx.iter().enumerate() {
                    let c = h[(a, b)];
                    if c == 0.0 {
                        continue;
                    }
                    // H_r[i, j] += c Q[ia, i] Q[ib, j].
                    for j in 0..nf {
                        let cq = c * qs[ib + j * ld];
                        let col = &mut self.hr.as_mut_slice()[j * nf..(j + 1) * nf];
                        for (i, v) in col.iter_mut().enumerate() {
                            *v += qs[ia + i * ld] * cq;
                        }
                    }
                }
            }
        }
    }

    /// `qt` = Qᵀ (rows of Q contiguous).
    fn transpose_q(&mut self) {
        let nf = self.nf;
        let ld = self.qbasis.nrows();
        let qs = self.qbasis.as_slice();
        let qts = self.qt.as_mut_slice();
        for j in 0..nf {
            for (v, &q) in qs[j * ld..(j + 1) * ld].iter().enumerate() {
                qts[j + v * nf] = q;
            }
        }
    }

    /// Symmetrise H_r against rounding.
    fn symmetrise_hr(&mut self) {
        for i in 0..self.nf {
            for j in 0..i {
                let m = 0.5 * (self.hr[(i, j)] + self.hr[(j, i)]);
                self.hr[(i, j)] = m;
                self.hr[(j, i)] = m;
            }
        }
    }

    /// The element blocks of the objective's Hessian alone (zero multipliers).
    fn objective_hessian<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Result<(), OcpError> {
        self.zero_lambda.iter_mut().for_each(|v| *v = 0.0);
        self.zero_mu.iter_mut().for_each(|v| *v = 0.0);
        nlp.hess_values(&self.y, &self.w, &self.zero_lambda, &self.zero_mu, &mut self.blocks)
    }

    /// H_r = Qᵀ H Q: (HQ)ᵀ by the element blocks, as axpys of contiguous rows of Q (from Qᵀ),
    /// skipping the blocks' zero entries; then one matrix product Qᵀ (HQ).
    fn reduce_hessian(&mut self) {
        let nf = self.nf;
        self.transpose_q();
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
        kernels::gemm_nt(&mut self.hr, &self.qt, &self.hqt);
        self.symmetrise_hr();
    }

    /// Add δI to H_r until a Cholesky factorisation (of H_r + tiny·I) succeeds; returns δ.
    fn regularize(&mut self, prox: f64) -> Option<(f64, bool)> {
        let nw = self.nf;
        let scale = (0..nw).fold(1.0f64, |m, i| m.max(self.hr[(i, i)].abs()));
        let tiny = 1e-12 * scale;
        let base = prox * scale;
        // The unmodified Hessian (plus the proximal term) first: the usual case. (Exactly
        // unmodified first when its factor is to serve the QP, `exact_factor`.)
        self.hr_exact = false;
        let mut plain = None;
        if self.exact_factor {
            plain = self.shifted_cholesky(false, base);
            self.hr_exact = plain.is_some();
        }
        if plain.is_none() {
            plain = self.shifted_cholesky(false, base + tiny);
        }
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
                self.hr_exact = false;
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
        kernels::copy(
            self.gram.as_mut_slice(),
            if augmented { self.haug.as_slice() } else { self.hr.as_slice() },
        );
        for i in 0..self.nf {
            self.gram[(i, i)] += shift;
        }
        kernels::cholesky_lower(&mut self.gram)
    }

    /// H_r += v·I.
    fn add_to_diagonal(&mut self, v: f64) {
        if v != 0.0 {
            for i in 0..self.nf {
                self.hr[(i, i)] += v;
            }
        }
    }

    /// gr += Σ ρ_r (G_r Q)ᵀ e_r, e_r = g0_r − g_L,r: the linear part of the equality-row
    /// augmentation of [`regularize`](Self::regularize) (none when it is off).
    pub(super) fn add_augmented_linear_term(&mut self) {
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
}
