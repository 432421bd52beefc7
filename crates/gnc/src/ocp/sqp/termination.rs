//! Termination and multipliers: the scaled primal, dual and complementarity residuals, the
//! convergence test (also tried at a freshly linearised iterate, before any condensing), the
//! infeasibility test, and the dynamics multipliers λ.

use super::globalisation::l1_violation;
use super::{CondensedNlp, IterationStats, SqpSettings, SqpSolver};

/// The residuals at an iterate (with the QP's multipliers).
#[derive(Clone, Copy, Debug)]
pub(super) struct Residuals {
    /// max(‖c‖∞, max violation of g and of the bounds on w).
    pub(super) primal: f64,
    /// ‖Qᵀ(∇f + Gᵀμ + Eᵀν)‖∞ / max(1, ‖∇f‖∞).
    pub(super) dual: f64,
    /// max |multiplier × distance to its bound| / max(1, |f|).
    pub(super) compl: f64,
    /// ‖c‖₁.
    pub(super) vc1: f64,
    /// ℓ1 violation of g.
    pub(super) vg1: f64,
}

impl Residuals {
    /// The ℓ1 constraint violation of the merit function, ‖c‖₁ + Σ violations of g.
    pub(super) fn violation(&self) -> f64 {
        self.vc1 + self.vg1
    }

    /// All three residuals within their tolerances.
    pub(super) fn converged(&self, s: &SqpSettings) -> bool {
        self.primal <= s.tol_primal && self.dual <= s.tol_dual && self.compl <= s.tol_compl
    }

    /// The iteration's statistics before its line search (α and the SOC flag unset).
    pub(super) fn stats(&self, f: f64, delta: f64, rho: f64, qp_iterations: u32) -> IterationStats {
        IterationStats {
            cost: f,
            primal: self.primal,
            dual: self.dual,
            compl: self.compl,
            alpha: 0.0,
            regularization: delta,
            penalty: rho,
            qp_iterations,
            soc: false,
        }
    }
}

impl SqpSolver {
    /// The residuals at the current iterate for the μ, ν of the QP just solved and its Q.
    pub(super) fn residuals(&mut self, f: f64) -> Residuals {
        let (ny, nw, ng) = (self.ny, self.nw, self.ng);
        let (vc1, mc) =
            (self.c.iter().map(|v| v.abs()).sum::<f64>(), self.c.iter().fold(0.0f64, |m, v| m.max(v.abs())));
        let (vg1, mg) = l1_violation(&self.g, &self.glo, &self.ghi);
        let (_, mw) = l1_violation(&self.w, &self.wlo, &self.whi);
        let primal = mc.max(mg).max(mw);
        let gscale = self.grad.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for v in 0..ny + nw {
            self.vtmp[v] = self.grad[v];
        }
        for r in 0..ng {
            if self.mu[r] != 0.0 {
                for v in 0..ny + nw {
                    self.vtmp[v] += self.gjac[(r, v)] * self.mu[r];
                }
            }
        }
        for j in 0..nw {
            self.vtmp[ny + j] += self.nu[j];
        }
        self.rtmp.gemv_tr(1.0, &self.qbasis, &self.vtmp, 0.0);
        let mut dual = self.rtmp.amax();
        dual /= gscale;
        let compl = self.complementarity(f);
        Residuals { primal, dual, compl, vc1, vg1 }
    }

    /// Infeasibility: the linearised violation `v_lin` cannot be reduced, on two consecutive
    /// iterations (counted in `stall`), while the iterate is infeasible. Not while a trust
    /// region limits the step: the violation may be reducible beyond it.
    pub(super) fn infeasibility_stalled(&self, res: &Residuals, v_lin: f64, stall: &mut usize) -> bool {
        let v0 = res.violation();
        if res.primal > self.settings.tol_primal
            && self.tr.is_infinite()
            && v_lin > 0.5 * self.settings.tol_primal * (self.ng.max(1) as f64)
            && v0 - v_lin <= 1e-6 * v0.max(1e-12)
        {
            *stall += 1;
            *stall >= 2
        } else {
            *stall = 0;
            false
        }
    }

    /// The dynamics multipliers of the step, λ = −J_y⁻ᵀ(∇_y f + (∇²ℒ dz)_y + G_yᵀμ), into
    /// `lam_step` (needs `dz`).
    pub(super) fn step_multipliers<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) {
        self.hess_times_dz();
        for k in 0..self.ny {
            let mut s = self.grad[k] + self.hz[k];
            for r in 0..self.ng {
                s += self.gjac[(r, k)] * self.mu[r];
            }
            self.lam_rhs[k] = -s;
        }
        nlp.solve_jy_t(&mut self.lam_rhs);
        self.lam_step.copy_from_slice(self.lam_rhs.as_slice());
    }

    /// Scaled complementarity max |multiplier × distance to its bound| / max(1, |f|) at the
    /// iterate, for the current μ, ν.
    pub(super) fn complementarity(&self, f: f64) -> f64 {
        let mut compl = 0.0f64;
        for r in 0..self.ng {
            if self.glo[r] < self.ghi[r] {
                let m = self.mu[r];
                let dist = if m > 0.0 { self.ghi[r] - self.g[r] } else { self.g[r] - self.glo[r] };
                if dist.is_finite() {
                    compl = compl.max((m * dist).abs());
                }
            }
        }
        for i in 0..self.nw {
            if self.wlo[i] < self.whi[i] {
                let m = self.nu[i];
                let dist = if m > 0.0 { self.whi[i] - self.w[i] } else { self.w[i] - self.wlo[i] };
                if dist.is_finite() {
                    compl = compl.max((m * dist).abs());
                }
            }
        }
        compl / f.abs().max(1.0)
    }

    /// The termination test at a freshly linearised iterate with the μ, ν in hand (those of
    /// the QP whose step led here), before any condensing: primal residual, complementarity,
    /// and the dual residual as the main test's reduced gradient, Qᵀr with
    /// r = ∇f + Jᵀλ + Gᵀμ + Eᵀν. λ is the step's own multiplier when the NLP offers J_yᵀ
    /// products ([`CondensedNlp::jy_transpose_mul`]: no factorisation needed), else
    /// λ̂ = −J_y⁻ᵀ(∇_y f + G_yᵀμ) (then r_y = 0). Q is the previous iterate's basis, which differs
    /// from the current one by the size of the step — tiny when this test can pass. On success
    /// λ is kept and the iterate's statistics are returned.
    pub(super) fn kkt_at_iterate<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        f: f64,
    ) -> Option<IterationStats> {
        let (ny, ng) = (self.ny, self.ng);
        let mc = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (_, mg) = l1_violation(&self.g, &self.glo, &self.ghi);
        let (_, mw) = l1_violation(&self.w, &self.wlo, &self.whi);
        let primal = mc.max(mg).max(mw);
        if !(primal <= self.settings.tol_primal) {
            return None;
        }
        let compl = self.complementarity(f);
        if !(compl <= self.settings.tol_compl) {
            return None;
        }
        for k in 0..ny {
            let mut s = self.grad[k];
            for r in 0..ng {
                s += self.gjac[(r, k)] * self.mu[r];
            }
            self.lam_rhs[k] = -s;
        }
        let gscale = self.grad.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        // With J_yᵀ products: r_y = ∇_y f + G_yᵀμ + J_yᵀλ for the λ of the step that led here
        // (no factorisation); the test passes only if that λ is already good enough.
        self.vtmp.fill(0.0);
        if nlp.jy_transpose_mul(&self.lambda, self.hz.as_mut_slice()) {
            for k in 0..ny {
                self.vtmp[k] = self.hz[k] - self.lam_rhs[k];
            }
            self.lam_rhs.copy_from_slice(&self.lambda);
        } else {
            nlp.solve_jy_t(&mut self.lam_rhs);
        }
        // r_w = ∇_w f + J_wᵀλ + G_wᵀμ + ν, then Q_prevᵀ r.
        for &j in &self.free {
            let mut r = self.grad[ny + j] + self.nu[j] + self.jw.column(j).dot(&self.lam_rhs);
            for q in 0..ng {
                r += self.gjac[(q, ny + j)] * self.mu[q];
            }
            self.vtmp[ny + j] = r;
        }
        self.rtmp.gemv_tr(1.0, &self.qbasis, &self.vtmp, 0.0);
        let mut dual = self.rtmp.amax();
        dual /= gscale;
        if !(dual <= self.settings.tol_dual) {
            return None;
        }
        self.lambda.copy_from_slice(self.lam_rhs.as_slice());
        Some(IterationStats {
            cost: f,
            primal,
            dual,
            compl,
            alpha: 0.0,
            regularization: 0.0,
            penalty: 0.0,
            qp_iterations: 0,
            soc: false,
        })
    }

    /// λ = −J_y⁻ᵀ(∇_y f + G_yᵀμ) (the y-stationarity estimate; needs a current factorisation).
    pub(super) fn estimate_lambda<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) {
        for k in 0..self.ny {
            let mut s = self.grad[k];
            for r in 0..self.ng {
                s += self.gjac[(r, k)] * self.mu[r];
            }
            self.lam_rhs[k] = -s;
        }
        nlp.solve_jy_t(&mut self.lam_rhs);
        if self.lam_rhs.iter().all(|v| v.is_finite()) {
            self.lambda.copy_from_slice(self.lam_rhs.as_slice());
        }
    }
}
