//! Globalisation: the ℓ1 merit function φ = f + ρ(‖c‖₁ + Σ violations of g) and its penalty
//! ρ, Armijo backtracking with a second-order correction on a rejected full step, the trust
//! region on the step in w, and the adaptive proximal weight.

use super::termination::Residuals;
use super::{CondensedNlp, Progress, SqpSolver};
use crate::ocp::OcpError;

/// ℓ1 and ℓ∞ norms of the violation of lo ≤ v ≤ hi.
pub(super) fn l1_violation(v: &[f64], lo: &[f64], hi: &[f64]) -> (f64, f64) {
    let (mut s, mut m) = (0.0, 0.0f64);
    for i in 0..v.len() {
        let e = (lo[i] - v[i]).max(v[i] - hi[i]).max(0.0);
        s += e;
        m = m.max(e);
    }
    (s, m)
}

/// The outcome of a line search.
#[derive(Clone, Copy, Debug)]
pub(super) struct LineSearch {
    /// The last step length tried (the accepted one when `accepted`).
    pub(super) alpha: f64,
    /// A step satisfied the Armijo condition (the trial point holds it).
    pub(super) accepted: bool,
    /// The accepted step is the second-order-corrected full step.
    pub(super) soc: bool,
    /// Objective at the accepted point.
    pub(super) f: f64,
}

impl Progress {
    /// After a line search: remember whether the step was full and grow or shrink the
    /// proximal weight (it grows when the line search cuts the step).
    pub(super) fn after_line_search(&mut self, ls: &LineSearch, primal: f64) {
        self.last_full = ls.accepted && ls.alpha == 1.0;
        self.last_primal = primal;
        if ls.accepted && ls.alpha == 1.0 {
            self.prox = if self.prox < 1e-10 { 0.0 } else { self.prox * 0.1 };
        } else if !ls.accepted || ls.alpha < 0.5 {
            self.prox = (self.prox * 10.0).max(1e-6);
        }
    }
}

impl SqpSolver {
    /// The ℓ1 merit φ = f + ρ(‖c‖₁ + Σ violations of g) at a point.
    fn merit(&self, f: f64, c: &[f64], g: &[f64], rho: f64) -> f64 {
        let vc: f64 = c.iter().map(|v| v.abs()).sum();
        let (vg, _) = l1_violation(g, &self.glo, &self.ghi);
        f + rho * (vc + vg)
    }

    /// With a trust region in force, scale the particular solution zp into it: only the
    /// fraction θ of the linearised dynamics residual that fits is removed (Vardi /
    /// Byrd–Omojokun relaxation). Returns θ (1 without a trust region).
    pub(super) fn relax_into_trust_region(&mut self) -> f64 {
        let (ny, nw) = (self.ny, self.nw);
        let mut theta = 1.0;
        if self.settings.trust_region && self.tr.is_finite() {
            let zs = (0..ny + nw).fold(0.0f64, |m, v| {
                let z = if v < ny { self.y[v] } else { self.w[v - ny] };
                m.max(self.zp[v].abs() / (1.0 + z.abs()))
            });
            if zs > 0.8 * self.tr {
                theta = 0.8 * self.tr / zs;
                self.zp.scale_mut(theta);
            }
        }
        theta
    }

    /// The merit penalty for the step's multipliers: ρ ≥ 1.5‖(λ, μ)‖∞, and allowed back down
    /// when ten times too large.
    pub(super) fn updated_penalty(&self, rho: f64) -> f64 {
        let mult = self.lam_step.iter().chain(&self.mu).fold(0.0f64, |m, v| m.max(v.abs()));
        if rho < 1.5 * mult {
            (1.5 * mult).max(2.0 * rho)
        } else if rho > 10.0 * (1.5 * mult).max(self.settings.merit_penalty) {
            // Let a penalty inflated by transient multipliers come back down.
            (rho / 10.0).max(1.5 * mult).max(self.settings.merit_penalty)
        } else {
            rho
        }
    }

    /// The merit value φ₀ at the iterate and the model's directional derivative along dz
    /// (the violation the QP removes, less the part a trust region left, θ < 1).
    pub(super) fn merit_model(&self, pr: &Progress, res: &Residuals, v_lin: f64, theta: f64) -> (f64, f64) {
        let v0 = res.violation();
        let phi0 = pr.f + pr.rho * v0;
        let gdz: f64 = self.grad.iter().zip(&self.dz).map(|(a, b)| a * b).sum();
        let mut dphi = gdz - pr.rho * (v0 - v_lin - (1.0 - theta) * res.vc1);
        if dphi > 0.0 {
            dphi = -dphi.abs();
        }
        (phi0, dphi)
    }

    /// Armijo backtracking on the merit function along dz (w clamped to its bounds), with the
    /// second-order correction tried once on a rejected full step. The trial point
    /// (yt, wt, ct, gt) holds the accepted step.
    pub(super) fn line_search<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        rho: f64,
        phi0: f64,
        dphi: f64,
    ) -> Result<LineSearch, OcpError> {
        let (ny, nw) = (self.ny, self.nw);
        let mut ls = LineSearch { alpha: 1.0, accepted: false, soc: false, f: 0.0 };
        while ls.alpha >= self.settings.min_step {
            let alpha = ls.alpha;
            for v in 0..ny {
                self.yt[v] = self.y[v] + alpha * self.dz[v];
            }
            for j in 0..nw {
                self.wt[j] = (self.w[j] + alpha * self.dz[ny + j]).clamp(self.wlo[j], self.whi[j]);
            }
            let ft = nlp.eval(&self.yt, &self.wt, &mut self.ct, &mut self.gt);
            let phit = match ft {
                Ok(ft) => Some((ft, self.merit(ft, &self.ct, &self.gt, rho))),
                Err(OcpError::NonFinite { .. }) => None,
                Err(e) => return Err(e),
            };
            if let Some((ft, phit)) = phit {
                if phit <= phi0 + self.settings.armijo * alpha * dphi {
                    ls.f = ft;
                    ls.accepted = true;
                } else if alpha == 1.0 && self.settings.second_order_correction {
                    // Second-order correction: the QP again with the constraints' offsets
                    // c(z+dz) − J dz = c(z+dz) + c(z) and g(z+dz) − G dz.
                    if let Some(fs) = self.second_order_correction(nlp, rho, phi0, dphi)? {
                        ls.f = fs;
                        ls.accepted = true;
                        ls.soc = true;
                    }
                }
            }
            if ls.accepted {
                break;
            }
            ls.alpha *= 0.5;
        }
        Ok(ls)
    }

    /// Try the second-order-corrected full step; on success the trial point (yt, wt, ct, gt)
    /// holds it and its objective is returned. Restores `dz` either way.
    fn second_order_correction<N: CondensedNlp + ?Sized>(
        &mut self,
        nlp: &mut N,
        rho: f64,
        phi0: f64,
        dphi: f64,
    ) -> Result<Option<f64>, OcpError> {
        let (ny, nw) = (self.ny, self.nw);
        self.dz_main.copy_from_slice(&self.dz);
        for v in 0..ny {
            self.corr[(v, 0)] = self.ct[v] + self.c[v];
        }
        nlp.solve_jy(&mut self.corr);
        // The main step's zp, g0, gr are kept in the `_main` buffers and swapped back below.
        self.zp_main.copy_from(&self.zp);
        self.g0_main.copy_from(&self.g0);
        self.gr_main.copy_from(&self.gr);
        self.offsets_from_corr();
        // g offset: g(z+dz) − G dz + G zp_soc.
        for r in 0..self.ng {
            let mut s = self.gt[r];
            for v in 0..ny + nw {
                s += self.gjac[(r, v)] * (self.zp[v] - self.dz_main[v]);
            }
            self.g0[r] = s;
        }
        self.linear_term();
        self.add_augmented_linear_term();
        let mut out = None;
        if self.solve_qp_screened(rho)?.is_some() {
            self.step_from_qp();
            for v in 0..ny {
                self.yt[v] = self.y[v] + self.dz[v];
            }
            for j in 0..nw {
                self.wt[j] = (self.w[j] + self.dz[ny + j]).clamp(self.wlo[j], self.whi[j]);
            }
            match nlp.eval(&self.yt, &self.wt, &mut self.ct, &mut self.gt) {
                Ok(fs) => {
                    if self.merit(fs, &self.ct, &self.gt, rho) <= phi0 + self.settings.armijo * dphi {
                        out = Some(fs);
                    }
                }
                Err(OcpError::NonFinite { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        std::mem::swap(&mut self.zp, &mut self.zp_main);
        std::mem::swap(&mut self.g0, &mut self.g0_main);
        std::mem::swap(&mut self.gr, &mut self.gr_main);
        self.dz.copy_from_slice(&self.dz_main);
        Ok(out)
    }

    /// The trust region after a line search: a cut step sets the radius to the relative
    /// w-step accepted (a radius in force is at most halved), full steps let it grow back
    /// (doubling, lifted beyond 1e3), a rejected step retries with a tenth.
    pub(super) fn update_trust_region(&mut self, ls: &LineSearch) {
        if !self.settings.trust_region {
            return;
        }
        let (ny, nw) = (self.ny, self.nw);
        let (alpha, accepted) = (ls.alpha, ls.accepted);
        // The relative w-step taken; a cut step sets the radius to what was accepted,
        // full steps let it grow back.
        let full = (0..nw).fold(0.0f64, |m, j| m.max(self.dz[ny + j].abs() / (1.0 + self.w[j].abs())));
        if !accepted {
            self.tr = 0.1 * full.min(self.tr);
        } else if alpha < 1.0 {
            // Halve a radius that was in force; else the step that was accepted.
            self.tr = if self.tr.is_finite() {
                (alpha * full).max(0.5 * self.tr)
            } else {
                (alpha * full).max(1e-8)
            };
        } else if self.tr.is_finite() {
            self.tr = if self.tr > 1e3 { f64::INFINITY } else { 2.0 * self.tr };
        }
    }
}
