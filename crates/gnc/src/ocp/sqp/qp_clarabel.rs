//! The clarabel backend of the elastic QP: the slack formulation
//! min ½dᵀH_r d + g_rᵀd + ρ_e Σ(p+n) s.t. g_L ≤ g0 + G Q d + p − n ≤ g_U, bounds on w, p, n ≥ 0,
//! with its sparsity pattern and symbolic factorisation built once per row set.

use super::SqpSolver;
use super::qp::Row;
use crate::ocp::OcpError;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

impl SqpSolver {
    /// Fill and solve the elastic QP with clarabel; `None` when the data are not finite or
    /// clarabel did not solve it.
    pub(super) fn solve_qp_clarabel(&mut self, _rho: f64) -> Result<Option<u32>, OcpError> {
        if !self.fill_clarabel_data() {
            return Ok(None);
        }
        if let Some(qp) = self.qp.as_mut() {
            qp.update_P(&self.p_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
            qp.update_q(&self.q_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
            qp.update_A(&self.a_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
            qp.update_b(&self.b_vals).map_err(|e| OcpError::Qp(e.to_string()))?;
        } else {
            self.qp = Some(self.new_clarabel()?);
        }
        let Some(qp) = self.qp.as_mut() else { return Ok(None) };
        qp.solve();
        match qp.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.qp_x.copy_from_slice(&qp.solution.x);
                self.qp_z.copy_from_slice(&qp.solution.z);
                Ok(Some(qp.solution.iterations))
            }
            _ => Ok(None),
        }
    }

    /// P (upper triangle of H_r), q, A (values on the pattern) and b of the slack
    /// formulation; `false` when a value is not finite.
    fn fill_clarabel_data(&mut self) -> bool {
        let (ny, nw, ng) = (self.ny, self.nf, self.ng);
        let nq = nw + 2 * ng;
        let rho_e = self.settings.elastic_penalty;
        // P (upper triangle of H_r, column-major).
        let mut k = 0;
        for j in 0..nw {
            for i in 0..=j {
                self.p_vals[k] = self.hr[(i, j)];
                k += 1;
            }
        }
        for j in 0..nw {
            self.q_vals[j] = self.gr[j];
        }
        for j in nw..nq {
            self.q_vals[j] = rho_e;
        }
        self.aq.as_mut_slice().fill(0.0);
        for (ri, row) in self.rows.iter().enumerate() {
            let (sign, b) = match *row {
                Row::WUp(i) => {
                    for j in 0..nw {
                        self.aq[(ri, j)] = self.qbasis[(ny + i, j)];
                    }
                    (0.0, self.qhi[i] - self.w[i] - self.zp[ny + i])
                }
                Row::WLo(i) => {
                    for j in 0..nw {
                        self.aq[(ri, j)] = -self.qbasis[(ny + i, j)];
                    }
                    (0.0, self.w[i] + self.zp[ny + i] - self.qlo[i])
                }
                Row::GEq(r) => (1.0, self.glo[r] - self.g0[r]),
                Row::GUp(r) => (1.0, self.ghi[r] - self.g0[r]),
                Row::GLo(r) => (-1.0, self.g0[r] - self.glo[r]),
                Row::SlackP(r) => {
                    self.aq[(ri, nw + r)] = -1.0;
                    (0.0, 0.0)
                }
                Row::SlackN(r) => {
                    self.aq[(ri, nw + ng + r)] = -1.0;
                    (0.0, 0.0)
                }
            };
            if sign != 0.0 {
                let r = match *row {
                    Row::GEq(r) | Row::GUp(r) | Row::GLo(r) => r,
                    _ => unreachable!("only g rows carry a sign"),
                };
                for j in 0..nw {
                    self.aq[(ri, j)] = sign * self.gred[(r, j)];
                }
                self.aq[(ri, nw + r)] = sign;
                self.aq[(ri, nw + ng + r)] = -sign;
            }
            self.b_vals[ri] = b;
        }
        self.a_vals.clear();
        for &(r, c) in &self.a_pattern {
            self.a_vals.push(self.aq[(r, c)]);
        }
        self.p_vals.iter().chain(&self.q_vals).chain(&self.a_vals).chain(&self.b_vals).all(|v| v.is_finite())
    }

    /// A clarabel instance on the current rows (symbolic factorisation once per row set).
    fn new_clarabel(&self) -> Result<DefaultSolver<f64>, OcpError> {
        let (nw, ng) = (self.nf, self.ng);
        let nq = nw + 2 * ng;
        let mut colptr = vec![0usize; nq + 1];
        let mut rowval = Vec::with_capacity(self.p_vals.len());
        for j in 0..nq {
            if j < nw {
                rowval.extend(0..=j);
            }
            colptr[j + 1] = rowval.len();
        }
        let p = CscMatrix::new(nq, nq, colptr, rowval, self.p_vals.clone());
        let mut acol = vec![0usize; nq + 1];
        let mut arow = Vec::with_capacity(self.a_pattern.len());
        for &(r, c) in &self.a_pattern {
            arow.push(r);
            acol[c + 1] += 1;
        }
        for j in 0..nq {
            acol[j + 1] += acol[j];
        }
        let a = CscMatrix::new(self.rows.len(), nq, acol, arow, self.a_vals.clone());
        let cones = [
            SupportedConeT::ZeroConeT(self.n_zero),
            SupportedConeT::NonnegativeConeT(self.rows.len() - self.n_zero),
        ];
        let settings: DefaultSettings<f64> = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .equilibrate_enable(self.settings.qp_equilibrate)
            .max_iter(self.settings.qp_max_iter)
            .tol_gap_abs(self.settings.qp_tol)
            .tol_gap_rel(self.settings.qp_tol)
            .tol_feas(self.settings.qp_tol)
            .tol_ktratio(1e-8)
            .build()
            .map_err(|e| OcpError::Qp(e.to_string()))?;
        DefaultSolver::new(&p, &self.q_vals, &a, &self.b_vals, &cones, settings)
            .map_err(|e| OcpError::Qp(e.to_string()))
    }
}
