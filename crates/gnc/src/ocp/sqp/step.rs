//! The step's linear algebra: condensing the linearised dynamics (null-space basis Q,
//! minimum-norm particular solution zp, reduced constraint Jacobian G Q) and the full step
//! dz = zp + Q d; products with the Lagrangian Hessian by its element blocks.

use super::{CondensedNlp, SqpSolver};
use crate::ocp::dense::kernels;
use nalgebra::linalg::householder;
use nalgebra::{Reflection, Unit};

impl SqpSolver {
    /// Condense the linearisation: S = −J_y⁻¹J_w on the free components of w, the orthonormal
    /// basis Q of the null space of J = [J_y J_w], the particular solution zp of J dz = −c
    /// (scaled into a trust region in force), g0 = g + G zp and G Q. Returns the fraction θ of
    /// the linearised dynamics residual that zp removes, `None` on non-finite factors (a
    /// singular J_y).
    pub(super) fn condense<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Option<f64> {
        let ny = self.ny;
        // Only the free columns of J_w enter S.
        {
            let (rs, jws) = (self.rhs.as_mut_slice(), self.jw.as_slice());
            rs[..ny].copy_from_slice(&self.c);
            for (dst, &j) in rs[ny..].chunks_exact_mut(ny).zip(&self.free) {
                dst.copy_from_slice(&jws[j * ny..(j + 1) * ny]);
            }
        }
        nlp.solve_jy(&mut self.rhs);
        // rhs column 0 = a = J_y⁻¹c, columns 1.. = −S (negated as they are copied into Z).
        // (The orthonormal basis is built from a checked Z; the coordinate basis is checked
        // as Q below — a non-finite column of S stays non-finite through the equilibration.)
        if !crate::ocp::all_finite(if self.coordinate_basis {
            &self.rhs.as_slice()[..ny]
        } else {
            self.rhs.as_slice()
        }) {
            return None;
        }
        // Orthonormal basis Q of the null space of J = [J_y J_w]: thin QR of Z = [S; I].
        // (Z itself is badly conditioned for unstable dynamics: S grows like the state
        // transition matrix; Q keeps the reduced QP well scaled.)
        // (The S rows are all overwritten: clear the E rows only.)
        // (A real-time iteration may take Z itself, `RtiBasis::Coordinate`.)
        let z = if self.coordinate_basis { &mut self.qbasis } else { &mut self.zfull };
        let ld = ny + self.nw;
        for (zc, sc) in z.as_mut_slice().chunks_exact_mut(ld).zip(self.rhs.as_slice()[ny..].chunks_exact(ny))
        {
            let (top, bottom) = zc.split_at_mut(ny);
            for (t, &v) in top.iter_mut().zip(sc) {
                *t = -v;
            }
            bottom.fill(0.0);
        }
        for (jf, &j) in self.free.iter().enumerate() {
            z[(ny + j, jf)] = 1.0;
        }
        let finite = if self.coordinate_basis {
            self.equilibrate_basis()
        } else {
            self.null_space_basis();
            crate::ocp::all_finite(self.qbasis.as_slice())
        };
        if !finite {
            return None;
        }
        // Minimum-norm particular solution zp of J dz = −c and the offsets g0 = g + G zp.
        for v in 0..ny {
            self.corr[(v, 0)] = self.rhs[(v, 0)];
        }
        self.offsets_from_corr();
        let theta = self.relax_into_trust_region();
        self.g0.copy_from_slice(&self.g);
        self.g0.gemv(1.0, &self.gjac, &self.zp, 1.0);
        self.reduce_constraint_jacobian();
        Some(theta)
    }

    /// From `corr` = J_y⁻¹·(residual) (overwritten by the solve), the minimum-norm particular
    /// solution zp = za − Q Qᵀ za with za = (−corr, 0); za itself with the coordinate basis.
    pub(super) fn offsets_from_corr(&mut self) {
        let (ny, nw) = (self.ny, self.nw);
        for v in 0..ny + nw {
            self.zp[v] = if v < ny { -self.corr[(v, 0)] } else { 0.0 };
        }
        if self.coordinate_basis {
            return;
        }
        kernels::gemv_t(self.rtmp.as_mut_slice(), &self.qbasis, self.zp.as_slice());
        kernels::gemv(self.zp.as_mut_slice(), -1.0, &self.qbasis, self.rtmp.as_slice(), 1.0);
    }

    /// dz = zp + Q d, d = the QP's step (`qp_x[..nf]`).
    pub(super) fn step_from_qp(&mut self) {
        self.dz.copy_from_slice(self.zp.as_slice());
        kernels::gemv(&mut self.dz, 1.0, &self.qbasis, &self.qp_x[..self.nf], 1.0);
    }

    /// gr = Qᵀ(∇f + H zp) (overwrites `dz` and `hz`).
    pub(super) fn linear_term(&mut self) {
        self.dz.copy_from_slice(self.zp.as_slice());
        self.hess_times_dz();
        for v in 0..self.ny + self.nw {
            self.vtmp[v] = self.grad[v] + self.hz[v];
        }
        kernels::gemv_t(self.gr.as_mut_slice(), &self.qbasis, self.vtmp.as_slice());
    }

    /// hz = H dz by the element blocks (plus Rᵀ(R dz) for the Gauss–Newton Hessian).
    pub(super) fn hess_times_dz(&mut self) {
        self.hz.iter_mut().for_each(|v| *v = 0.0);
        if self.gn_on {
            // Rᵀ(R dz) over R's structural nonzeros (values from the last Hessian).
            self.gn_tmp.iter_mut().for_each(|v| *v = 0.0);
            for (&c, &(r, v)) in self.gn_val.iter().zip(&self.gn_nz) {
                self.gn_tmp[r] += c * self.dz[v];
            }
            for (&c, &(r, v)) in self.gn_val.iter().zip(&self.gn_nz) {
                self.hz[v] += c * self.gn_tmp[r];
            }
        }
        for ((idx, h), &nz) in self.blocks_idx.iter().zip(&self.blocks).zip(&self.block_nz) {
            // (The Gauss–Newton Hessian's blocks are mostly zero: those are skipped.)
            if self.gn_on && !nz {
                continue;
            }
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
        kernels::gemm_tn_top(&mut self.gram, &self.zfull, ny);
        for i in 0..self.nf {
            self.gram[(i, i)] += 1.0;
        }
        let ok = match kernels::cholesky_lower(&mut self.gram) {
            Some(ratio) if ratio > 1e-7 => {
                kernels::right_solve_lower_t(&mut self.qbasis, &self.gram);
                ratio > 1e-5 || {
                    kernels::gemm_tn(&mut self.gram, &self.qbasis, &self.qbasis);
                    let again = kernels::cholesky_lower(&mut self.gram).is_some();
                    if again {
                        kernels::right_solve_lower_t(&mut self.qbasis, &self.gram);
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

    /// Scale each column of the coordinate basis Z to unit norm (Z D, D diagonal: still a
    /// basis of the null space). The columns' norms — the sensitivities of the whole
    /// trajectory to each free variable — spread over orders of magnitude (an early control
    /// moves every later state), and that spread, not the angles between the columns, is most
    /// of cond(Z): equilibrated, the reduced Hessian keeps the conditioning of the orthonormal
    /// basis's at a fraction of its cost. Returns whether Z is finite (a finite norm is; else
    /// the column is checked entry by entry).
    fn equilibrate_basis(&mut self) -> bool {
        let ld = self.qbasis.nrows();
        let mut finite = true;
        for col in self.qbasis.as_mut_slice().chunks_exact_mut(ld) {
            let nrm = kernels::norm_squared(col).sqrt();
            if nrm > 0.0 && nrm.is_finite() {
                let inv = 1.0 / nrm;
                col.iter_mut().for_each(|v| *v *= inv);
            } else if !nrm.is_finite() {
                finite &= crate::ocp::all_finite(col);
            }
        }
        finite
    }

    /// `gred` = G Q over the nonzeros of G only (its rows are mostly bounds and terminal
    /// conditions: a few entries each).
    fn reduce_constraint_jacobian(&mut self) {
        sparse_times(&self.gjac, &self.qbasis, &mut self.gred);
    }
}

/// out = a q over the nonzeros of a only (a's rows are sparse: bounds, terminal conditions, a
/// node's residual gradient), column by column of a in the order of q's rows.
pub(super) fn sparse_times(
    a: &nalgebra::DMatrix<f64>,
    q: &nalgebra::DMatrix<f64>,
    out: &mut nalgebra::DMatrix<f64>,
) {
    let (m, nf) = (a.nrows(), q.ncols());
    let ld = q.nrows();
    let gs = a.as_slice();
    let qs = q.as_slice();
    let out = out.as_mut_slice();
    out.fill(0.0);
    for v in 0..ld {
        for (r, &c) in gs[v * m..(v + 1) * m].iter().enumerate() {
            if c != 0.0 {
                for j in 0..nf {
                    out[r + j * m] += c * qs[v + j * ld];
                }
            }
        }
    }
}
