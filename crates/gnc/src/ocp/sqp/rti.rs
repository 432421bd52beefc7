//! The real-time iteration (Diehl's RTI, acados' `SQP_RTI`) as two phases of one SQP
//! iteration on the same parts as [`SqpSolver::solve`].
//!
//! The fixed components of w (an initial state) carry no column of the null-space basis Q, so
//! everything but the particular solution depends on them only through the point of
//! linearisation: the *preparation* linearises and condenses at the current guess and builds
//! the regularised reduced Hessian; the *feedback*, once the fixed components' new values are
//! known (bounds refreshed, e.g. a measured initial state), takes their change Δ into the
//! particular solution — zp solves J dz = −c with dz = Δ on the fixed components, one solve
//! with the factorised J_y — then the QP's offsets and linear term, the QP, and a full step.
//!
//! The Hessian is [`super::SqpSettings::rti_hessian`]'s: by default the Gauss–Newton one when
//! the NLP offers it (a least-squares running cost), which needs no multipliers (the
//! preparation estimates none) and reduces as (RQ)ᵀ(RQ); else the exact Lagrangian Hessian at
//! the multipliers in hand, as the full solve's exact phase.

use super::globalisation::l1_violation;
use super::{CondensedNlp, RtiBasis, RtiHessian, SqpReport, SqpSolver, Status};
use crate::ocp::OcpError;

impl SqpSolver {
    /// Preparation phase of a real-time iteration at the primal point in
    /// [`y`](Self::y), [`w`](Self::w) (w projected onto its current bounds) with the
    /// multipliers in hand: linearise, condense, reduced Hessian. Returns `false` when the
    /// linearisation cannot be used (singular dynamics Jacobian, regularisation limit); then
    /// no feedback is pending.
    ///
    /// # Errors
    /// Dimension mismatch or non-finite values from the callbacks.
    pub fn rti_prepare<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Result<bool, OcpError> {
        self.rti_ready = false;
        self.start_unevaluated(nlp)?;
        self.coordinate_basis = self.settings.rti_basis == RtiBasis::Coordinate;
        // Values and derivatives in one pass where the NLP can (`eval_linearize`).
        let Some(f) = nlp.eval_linearize(
            &self.y,
            &self.w,
            &mut self.c,
            &mut self.g,
            &mut self.grad,
            &mut self.jw,
            &mut self.gjac,
        )?
        else {
            return Ok(false);
        };
        let (mut pr, _) = self.progress_at(f);
        if self.condense(nlp).is_none() {
            return Ok(false);
        }
        let gauss_newton =
            self.settings.rti_hessian == RtiHessian::GaussNewton && nlp.gauss_newton_rows() > 0;
        self.exact_factor = true;
        let delta = if gauss_newton {
            // No multipliers in this Hessian: λ comes from the step (`rti_feedback`).
            self.reduced_hessian_gauss_newton(nlp)?
        } else {
            if !self.have_duals || self.settings.least_squares_multipliers {
                self.estimate_lambda(nlp);
                self.have_duals = true;
            }
            self.reduced_hessian(nlp, &mut pr)?
        };
        self.exact_factor = false;
        self.rti_ready = delta.is_some();
        // The feedback's QP takes H_r by the regularisation's Cholesky factor when that is
        // H_r's own (positive definite without any shift: the usual case); else the QP
        // factorises H_r itself and keeps its guard against directions of no curvature.
        self.qp_factored = self.rti_ready && self.hr_exact;
        Ok(self.rti_ready)
    }

    /// Feedback phase: the step of the prepared iteration for the fixed components' current
    /// bounds (refreshed after [`rti_prepare`](Self::rti_prepare)), taken in full. The report
    /// has one iteration, status [`Status::MaxIterations`] (a real-time iteration certifies
    /// nothing; [`Status::NumericalError`] when the QP fails), the objective and primal
    /// residual at the new point; the dual and complementarity residuals are not evaluated
    /// (+∞). With the Gauss–Newton Hessian no dynamics multipliers are estimated
    /// ([`lambda_estimated`](SqpSolver::lambda_estimated) is `false` after it).
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] (`rti`) without a prepared iteration; non-finite values
    /// at the new point.
    pub fn rti_feedback<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) -> Result<SqpReport, OcpError> {
        if !self.rti_ready {
            return Err(OcpError::InvalidSettings {
                field: "rti",
                reason: "rti_feedback needs a successful rti_prepare first".into(),
            });
        }
        self.rti_ready = false;
        let mut report = SqpReport {
            status: Status::NumericalError,
            iterations: 1,
            cost: f64::NAN,
            primal: f64::INFINITY,
            dual: f64::INFINITY,
            compl: f64::INFINITY,
            qp_iterations: 0,
        };
        self.particular_solution_with_fixed_change(nlp);
        self.g0.copy_from_slice(&self.g);
        self.g0.gemv(1.0, &self.gjac, &self.zp, 1.0);
        self.linear_term();
        self.add_augmented_linear_term();
        self.update_qp_bounds();
        self.screen_bounds();
        let qp = self.solve_qp_screened(0.0);
        self.qp_factored = false;
        let Some(qp_iters) = qp? else { return Ok(report) };
        self.multipliers_from_qp();
        self.step_from_qp();
        // The Gauss–Newton Hessian needs no λ, so none is estimated (a J_yᵀ solve saved);
        // the exact one takes λ of the step into the next preparation.
        let gauss_newton = self.gn_on;
        if gauss_newton {
            self.lam_step.iter_mut().for_each(|v| *v = 0.0);
        } else {
            self.step_multipliers(nlp);
        }
        let (ny, nw) = (self.ny, self.nw);
        for v in 0..ny {
            self.yt[v] = self.y[v] + self.dz[v];
        }
        for j in 0..nw {
            self.wt[j] = (self.w[j] + self.dz[ny + j]).clamp(self.wlo[j], self.whi[j]);
        }
        let f = nlp.eval(&self.yt, &self.wt, &mut self.ct, &mut self.gt)?;
        self.accept_trial();
        if gauss_newton {
            self.have_duals = false;
            self.lambda_estimated = false;
        }
        let mc = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let (_, mg) = l1_violation(&self.g, &self.glo, &self.ghi);
        let (_, mw) = l1_violation(&self.w, &self.wlo, &self.whi);
        report.status = Status::MaxIterations;
        report.cost = f;
        report.primal = mc.max(mg).max(mw);
        report.qp_iterations = qp_iters;
        self.stats.clear();
        self.stats.push(super::IterationStats {
            cost: f,
            primal: report.primal,
            dual: f64::INFINITY,
            compl: f64::INFINITY,
            alpha: 1.0,
            regularization: 0.0,
            penalty: 0.0,
            qp_iterations: qp_iters,
            soc: false,
        });
        self.warm = true;
        Ok(report)
    }

    /// zp: the minimum-norm solution of J dz = −c on (y, free w) with dz = Δ on the fixed
    /// components, Δ = (their bound) − w (Q has no rows there, so Δ passes the projection
    /// unchanged).
    fn particular_solution_with_fixed_change<N: CondensedNlp + ?Sized>(&mut self, nlp: &mut N) {
        let (ny, nw) = (self.ny, self.nw);
        for v in 0..ny {
            self.corr[(v, 0)] = self.c[v];
        }
        for j in 0..nw {
            if self.wlo[j] == self.whi[j] {
                let d = self.wlo[j] - self.w[j];
                if d != 0.0 {
                    for v in 0..ny {
                        self.corr[(v, 0)] += self.jw[(v, j)] * d;
                    }
                }
            }
        }
        nlp.solve_jy(&mut self.corr);
        self.offsets_from_corr();
        for j in 0..nw {
            if self.wlo[j] == self.whi[j] {
                self.zp[ny + j] = self.wlo[j] - self.w[j];
            }
        }
    }
}
