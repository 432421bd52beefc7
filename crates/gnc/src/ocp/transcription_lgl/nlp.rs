//! The [`CondensedNlp`] interface of [`LglTranscription`]: values, first derivatives (one
//! dual-number pass per node and seed group), the factorised dynamics Jacobian J_y and the
//! element Hessians of the Lagrangian (hyper-duals).

use super::{Form, GRow, LglTranscription, LuState, eps, eps1, finite, seed, seed1, set_dir};
use crate::ocp::OcpError;
use crate::ocp::problem::{OcpCost, ParametricDynamics, PathConstraints};
use crate::ocp::sqp::CondensedNlp;
use crate::scalar::cst;
use nalgebra::{DMatrix, DVector, SVector};
use num_dual::{DualSVec64, HyperDual64};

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
        if let Some(u0) = &self.u0_fixed {
            lo[NX..NX + NU].copy_from_slice(u0.as_slice());
            hi[NX..NX + NU].copy_from_slice(u0.as_slice());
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
        self.residuals_from_nodes(y, w, c, g);
        checked_values(cost, c, g)
    }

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
        // The derivative pass's real parts are the values `eval` computes, operation for
        // operation: the same numbers without a second model evaluation.
        if !self.linearize(y, w, grad, jw, gjac)? {
            return Ok(None);
        }
        let mut cost = 0.0;
        for k in 0..=self.n {
            cost += self.h * self.lgl.weights()[k] * self.lag[k];
        }
        cost += self.mayer;
        self.residuals_from_nodes(y, w, c, g);
        checked_values(cost, c, g).map(Some)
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
        let p = self.node_p(w);
        grad.fill(0.0);
        gjac.as_mut_slice().fill(0.0);
        for k in 0..=self.n {
            let x = self.node_x(y, w, k);
            let u = self.node_u(w, k);
            self.node_xu_derivatives(k, x, u, p, grad);
            if NP > 0 {
                self.node_p_derivatives(k, x, u, p, grad);
            }
            if self.nt > 0 {
                self.node_tf_derivatives(k, x, u, p, grad);
            }
        }
        self.mayer_gradient(y, w, p, grad);
        finite(grad, "cost gradient")?;
        self.dynamics_jacobian(jw);
        self.constraint_jacobian(gjac);
        finite(jw.as_slice(), "dynamics Jacobian")?;
        match self.form {
            // J_y is I − h (Ī ⊗ ·) blockdiag(A_j): finite with the node Jacobians (h is).
            Form::Integral => {
                if !self.ak[1..].iter().all(|a| crate::ocp::all_finite(a.as_slice())) {
                    return Err(OcpError::NonFinite { what: "dynamics Jacobian" });
                }
            }
            Form::Differential => finite(self.jy.as_slice(), "dynamics Jacobian")?,
        }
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
        if self.form == Form::Integral {
            self.jy_transpose_mul_integral(v, out);
            return true;
        }
        let mut o = nalgebra::DVectorViewMut::from_slice(out, v.len());
        o.gemv_tr(1.0, &self.jy, &nalgebra::DVectorView::from_slice(v, v.len()), 0.0);
        true
    }

    fn gauss_newton_rows(&self) -> usize {
        // Residual gradients in x and u only: not with a free final time or parameters.
        if self.nt == 0 && NP == 0 { (self.n + 1) * C::RESIDUALS } else { 0 }
    }

    fn gauss_newton_pattern(&self) -> Vec<(usize, usize)> {
        // Row (k, i): node k's x and u (as `gauss_newton_values` writes them).
        let nr = C::RESIDUALS;
        let mut out = Vec::with_capacity((self.n + 1) * nr * (NX + NU));
        for k in 0..=self.n {
            for r in 0..nr {
                out.extend((0..NX).map(|l| (k * nr + r, self.xi(k, l))));
                out.extend((0..NU).map(|m| (k * nr + r, self.ui(k, m))));
            }
        }
        out
    }

    fn gauss_newton_values(
        &mut self,
        y: &[f64],
        w: &[f64],
        rows: &mut DMatrix<f64>,
        blocks: &mut [DMatrix<f64>],
    ) -> Result<(), OcpError> {
        // Row (k, i): √(2 h w_k) ∇r_i at node k (the quadrature of Σ_i r_i²), from the last
        // linearisation's dual passes.
        let nv = NX + NU;
        let nr = C::RESIDUALS;
        // The rows' nonzero pattern is fixed (node k's x and u): written in place, the rest
        // of `rows` stays zero as allocated.
        let mut ok = true;
        for k in 0..=self.n {
            let s = (2.0 * self.h * self.lgl.weights()[k]).sqrt();
            for r in 0..nr {
                let row = k * nr + r;
                let g = &self.res_grad[row * nv..(row + 1) * nv];
                for l in 0..NX {
                    let v = s * g[l];
                    ok &= v.is_finite();
                    rows[(row, self.xi(k, l))] = v;
                }
                for m in 0..NU {
                    let v = s * g[NX + m];
                    ok &= v.is_finite();
                    rows[(row, self.ui(k, m))] = v;
                }
            }
        }
        // (Only the entries written can be non-finite: the rest stay zero.)
        if !ok {
            return Err(OcpError::NonFinite { what: "Gauss–Newton rows" });
        }
        // The exact curvature of the Mayer term (x_N only): the rest of the blocks are zero.
        for blk in blocks.iter_mut() {
            blk.fill(0.0);
        }
        let n = self.n;
        let x = self.node_x(y, w, n);
        let (t, p) = (cst::<HyperDual64>(self.t[n]), self.node_p(w).map(HyperDual64::from_re));
        for a in 0..NX {
            for b in a..NX {
                let mut xh = x.map(HyperDual64::from_re);
                xh[a].eps1 = 1.0;
                xh[b].eps2 = 1.0;
                let v = self.ocp.cost.mayer_p(t, &xh, &p).eps1eps2;
                blocks[n][(a, b)] = v;
                blocks[n][(b, a)] = v;
            }
        }
        finite(blocks[n].as_slice(), "Mayer Hessian")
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
        let p = self.node_p(w);
        self.hessian_weights(lambda, mu);
        for (k, blk) in blocks.iter_mut().enumerate().take(self.n + 1) {
            self.node_hessian(k, y, w, p, blk);
            finite(blk.as_slice(), "Lagrangian Hessian")?;
        }
        Ok(())
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize>
    LglTranscription<M, C, P, NX, NU, NG, NP>
where
    M: ParametricDynamics<NX, NU, NP>,
    C: OcpCost<NX, NU, NP>,
    P: PathConstraints<NX, NU, NG, NP>,
{
    /// c and g at (y, w) from the node rates in `fk` (as `eval` and `linearize` leave them).
    fn residuals_from_nodes(&self, y: &[f64], w: &[f64], c: &mut [f64], g: &mut [f64]) {
        let n = self.n;
        match self.form {
            Form::Integral => {
                // s_k = Σ_j I[k−1, j] f_j by contiguous columns of I (column-major), each sum
                // in ascending j as the row-wise dot product would take it.
                let ims = self.lgl.int_matrix().as_slice();
                let c = &mut c[..n * NX];
                c.fill(0.0);
                for (j, icol) in ims.chunks_exact(n).enumerate() {
                    let fj = &self.fk[j];
                    for (blk, &ikj) in c.chunks_exact_mut(NX).zip(icol) {
                        for i in 0..NX {
                            blk[i] += ikj * fj[i];
                        }
                    }
                }
                for (v, cv) in c.iter_mut().enumerate() {
                    *cv = y[v] - w[v % NX] - self.h * *cv;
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
    }

    /// Node k's rates f_k, their Jacobians A_k = ∂f/∂x, B_k = ∂f/∂u, the quadrature's cost
    /// gradient in x_k and u_k, and the path constraints' Jacobians in x and u.
    fn node_xu_derivatives(
        &mut self,
        k: usize,
        x: SVector<f64, NX>,
        u: SVector<f64, NU>,
        p: SVector<f64, NP>,
        grad: &mut [f64],
    ) {
        let tk = self.t[k];
        let wk = self.h * self.lgl.weights()[k];
        // Seed x.
        let xd = seed(&x);
        let ul = u.map(DualSVec64::<NX>::from_re);
        let pl = p.map(DualSVec64::<NX>::from_re);
        let td: DualSVec64<NX> = cst(tk);
        let fx = self.ocp.model.f_p(td, &xd, &ul, &pl);
        let lx = self.ocp.cost.lagrange_with_rates(td, &xd, &ul, &pl, &fx);
        self.lag[k] = lx.re;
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
        let nv = NX + NU;
        for r in 0..C::RESIDUALS {
            let e = eps(&self.ocp.cost.residual_with_rates(r, td, &xd, &ul, &pl, &fx));
            let o = (k * C::RESIDUALS + r) * nv;
            self.res_grad[o..o + NX].copy_from_slice(e.as_slice());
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
        for r in 0..C::RESIDUALS {
            let e = eps(&self.ocp.cost.residual_with_rates(r, tu, &xl, &ud, &plu, &fu));
            let o = (k * C::RESIDUALS + r) * nv + NX;
            self.res_grad[o..o + NU].copy_from_slice(e.as_slice());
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
    }

    /// Node k's derivatives in the parameters p (rates, cost, path constraints).
    fn node_p_derivatives(
        &mut self,
        k: usize,
        x: SVector<f64, NX>,
        u: SVector<f64, NU>,
        p: SVector<f64, NP>,
        grad: &mut [f64],
    ) {
        let tk = self.t[k];
        let wk = self.h * self.lgl.weights()[k];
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

    /// Node k's derivatives in a free final time: t_k and h depend on it.
    fn node_tf_derivatives(
        &mut self,
        k: usize,
        x: SVector<f64, NX>,
        u: SVector<f64, NU>,
        p: SVector<f64, NP>,
        grad: &mut [f64],
    ) {
        let (tt, ht) = self.time_at(k, seed1(self.tf_now));
        let x1 = x.map(DualSVec64::<1>::from_re);
        let u1 = u.map(DualSVec64::<1>::from_re);
        let p1 = p.map(DualSVec64::<1>::from_re);
        let ft = self.ocp.model.f_p(tt, &x1, &u1, &p1);
        for i in 0..NX {
            self.ftk[k][i] = eps1(&(ft[i] * ht));
        }
        let lt = self.ocp.cost.lagrange_with_rates(tt, &x1, &u1, &p1, &ft) * ht * self.lgl.weights()[k];
        let z = self.z_tf();
        grad[z] += eps1(&lt);
        if NG > 0 {
            let gtv = self.ocp.path.g(tt, &x1, &u1, &p1);
            for r in 0..NG {
                self.path_jac[k].gt[r] = eps1(&gtv[r]);
            }
        }
    }

    /// The Mayer term's gradient in x_N, p and a free final time.
    fn mayer_gradient(&mut self, y: &[f64], w: &[f64], p: SVector<f64, NP>, grad: &mut [f64]) {
        let n = self.n;
        let xn = self.node_x(y, w, n);
        let td: DualSVec64<NX> = cst(self.t[n]);
        let phi = self.ocp.cost.mayer_p(td, &seed(&xn), &p.map(DualSVec64::<NX>::from_re));
        self.mayer = phi.re;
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

    /// J_w = ∂c/∂w and J_y = ∂c/∂y (kept for the factorisation) from the nodes' Jacobians.
    fn dynamics_jacobian(&mut self, jw: &mut DMatrix<f64>) {
        // Column-major slices: these loops run every iteration. The integral form writes
        // every entry of J_y (no clearing of its ny² entries first).
        if self.form == Form::Differential {
            jw.as_mut_slice().fill(0.0);
            self.jy.as_mut_slice().fill(0.0);
        }
        match self.form {
            Form::Integral => self.dynamics_jacobian_integral(jw),
            Form::Differential => self.dynamics_jacobian_differential(jw),
        }
    }

    /// J_y = I − h (Ī[:, 1..] ⊗ ·) blockdiag(A_1..A_n), densely (integral form): only for the
    /// full LU, the block elimination works from the node Jacobians.
    pub(super) fn dynamics_jacobian_y_integral(&mut self) {
        let (n, h) = (self.n, self.h);
        // Column (j, l) of ∂c/∂X_j holds −h I[k−1, j] A_j[:, l] in rows (k−1)·NX.., node j's
        // entries only: written, not accumulated (no clearing of its ny² entries first).
        let ny = n * NX;
        let ims = self.lgl.int_matrix().as_slice();
        let jys = self.jy.as_mut_slice();
        for j in 1..=n {
            for l in 0..NX {
                let v: [f64; NX] = std::array::from_fn(|i| -h * self.ak[j][(i, l)]);
                let col = &mut jys[((j - 1) * NX + l) * ny..][..ny];
                for (blk, &ikj) in col.chunks_exact_mut(NX).zip(&ims[j * n..(j + 1) * n]) {
                    for i in 0..NX {
                        blk[i] = ikj * v[i];
                    }
                }
            }
        }
        for r in 0..ny {
            jys[r * ny + r] += 1.0;
        }
    }

    /// out = J_yᵀ v from the structure (integral form): (J_yᵀ v)[(i, m)] = v[(i, m)]
    /// − h Σ_l A_i[l, m] Σ_k Ī[k−1, i] v[(k, l)].
    fn jy_transpose_mul_integral(&self, v: &[f64], out: &mut [f64]) {
        let (n, h) = (self.n, self.h);
        let ims = self.lgl.int_matrix().as_slice();
        for i in 1..=n {
            let ic = &ims[i * n..(i + 1) * n];
            let mut t = [0.0; NX];
            for (vk, &ik) in v.chunks_exact(NX).zip(ic) {
                for l in 0..NX {
                    t[l] += ik * vk[l];
                }
            }
            let a = &self.ak[i];
            for m in 0..NX {
                let mut s = 0.0;
                for l in 0..NX {
                    s += a[(l, m)] * t[l];
                }
                out[(i - 1) * NX + m] = v[(i - 1) * NX + m] - h * s;
            }
        }
    }

    fn dynamics_jacobian_integral(&mut self, jw: &mut DMatrix<f64>) {
        let (n, h) = (self.n, self.h);
        // Row block k − 1 of c is X_k − X_0 − h Σ_j I[k−1, j] f_j, so column (j, l) of
        // ∂c/∂X_j holds −h I[k−1, j] A_j[:, l] in rows (k−1)·NX.. (and −I in the X_0 columns
        // of J_w). J_y is built only when needed (`ensure_jy`).
        self.jy_current = false;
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
        // Columns of one node: written, not accumulated.
        let set = |col: &mut [f64], ic: &[f64], v: [f64; NX]| {
            for (blk, &ikj) in col.chunks_exact_mut(NX).zip(ic) {
                for i in 0..NX {
                    blk[i] = ikj * v[i];
                }
            }
        };
        // J_w's X_0 and control columns too (one node each); the final time's and the
        // parameters' columns sum over the nodes, from zero.
        let jws = jw.as_mut_slice();
        for l in 0..NX {
            let col = &mut jws[l * ny..][..ny];
            set(col, icol(0), std::array::from_fn(|i| -h * self.ak[0][(i, l)]));
            for blk in col.chunks_exact_mut(NX) {
                blk[l] -= 1.0;
            }
        }
        for j in 0..=n {
            for m in 0..NU {
                let v = std::array::from_fn(|i| -h * self.bk[j][(i, m)]);
                set(&mut jws[(NX + j * NU + m) * ny..][..ny], icol(j), v);
            }
        }
        jws[(NX + (n + 1) * NU) * ny..].fill(0.0);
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

    fn dynamics_jacobian_differential(&mut self, jw: &mut DMatrix<f64>) {
        let (n, h) = (self.n, self.h);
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

    /// ∂g/∂(y, w): the differential form's first row, terminal, path and state-box rows.
    fn constraint_jacobian(&self, gjac: &mut DMatrix<f64>) {
        let (n, h) = (self.n, self.h);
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
    }

    /// The weights ω_k of f at each node and μ_path of the path constraints in the
    /// Lagrangian, from λ (dynamics) and μ (general constraints).
    fn hessian_weights(&mut self, lambda: &[f64], mu: &[f64]) {
        let (n, h) = (self.n, self.h);
        let free = self.nt > 0;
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
    }

    /// The element Hessian of the Lagrangian on node k's variables (x_k, u_k, [tf], p), by
    /// hyper-dual evaluations of its terms.
    fn node_hessian(&self, k: usize, y: &[f64], w: &[f64], p: SVector<f64, NP>, blk: &mut DMatrix<f64>) {
        let (n, h, nt) = (self.n, self.h, self.nt);
        let free = nt > 0;
        let nv = NX + NU + nt + NP;
        let x = self.node_x(y, w, k);
        let u = self.node_u(w, k);
        let tk = self.t[k];
        let wk = h * self.lgl.weights()[k];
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
    }
}

/// The objective value once it, c and g are known finite (`eval` and `eval_linearize`).
fn checked_values(cost: f64, c: &[f64], g: &[f64]) -> Result<f64, OcpError> {
    if !cost.is_finite() {
        return Err(OcpError::NonFinite { what: "cost" });
    }
    finite(c, "dynamics")?;
    finite(g, "constraints")?;
    Ok(cost)
}
