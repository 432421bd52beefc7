//! Extended Kalman filter. The Jacobians F = ∂x⁺/∂x and Γ = ∂x⁺/∂v of the RK4 process model
//! and H = ∂h/∂x come from forward-mode AD of the one model definition
//! ([`crate::dynamics::jacobian`], [`crate::dynamics::jacobian_h`]), so the EKF is linearised
//! consistently with the discrete model it propagates: P⁻ = F P Fᵀ + Γ Q_v Γᵀ. The update
//! uses the Joseph form P⁺ = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ.

use super::process::ProcessModel;
use super::state::Estimate;
use super::{EstimateError, Filter, UpdateReport, covariance_form_accessors, gain, sym};
use crate::dynamics::{Dynamics, MeasurementModel, jacobian, jacobian_h};
use crate::scalar::cst;
use nalgebra::{SMatrix, SVector};

/// The extended Kalman filter with AD Jacobians.
#[derive(Clone, Debug)]
pub struct Ekf<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    est: Estimate<NX>,
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Ekf<M, NX, NU, NV> {
    /// A filter at (t0, x̂0, P0).
    ///
    /// # Errors
    /// Non-finite values or P0 not positive definite.
    pub fn new(
        process: ProcessModel<M, NX, NU, NV>,
        t0: f64,
        x0: SVector<f64, NX>,
        p0: SMatrix<f64, NX, NX>,
    ) -> Result<Self, EstimateError> {
        Ok(Self { process, est: Estimate::covariance_form(t0, x0, p0)? })
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for Ekf<M, NX, NU, NV>
{
    covariance_form_accessors!();

    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError> {
        let Some(dt) = self.est.interval(t_to, u)? else { return Ok(()) };
        let (t, x, pm) = (self.est.t, self.est.x, &self.process);
        let (x1, f) = jacobian(|xd| pm.propagate(t, dt, xd, u, &SVector::<f64, NV>::zeros().map(cst)), &x);
        let (_, g) = jacobian(|vd| pm.propagate(t, dt, &x.map(cst), u, vd), &SVector::<f64, NV>::zeros());
        let p = sym(&(f * self.est.cov * f.transpose() + g * pm.noise_cov(dt) * g.transpose()));
        self.est.predicted(t_to, x1, p)
    }

    fn update<H: MeasurementModel<NX, NU, NY>, const NY: usize>(
        &mut self,
        h: &H,
        u: &SVector<f64, NU>,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        if self.est.screen(r, y)?.is_none() {
            return Ok(UpdateReport::rejected());
        }
        let (x, p) = (self.est.x, self.est.cov);
        let (y0, hm) = jacobian_h(h, self.est.t, &x, u);
        let pht = p * hm.transpose();
        let pyy = sym(&(hm * pht + r));
        let innov = y - y0;
        let (k, nis) = gain(&pht, &pyy, &innov)?;
        let ikh = SMatrix::<f64, NX, NX>::identity() - k * hm;
        let p_new = sym(&(ikh * p * ikh.transpose() + k * r * k.transpose()));
        self.est.updated(x + k * innov, p_new, UpdateReport::applied(innov, pyy, nis))
    }
}
