//! Extended Kalman filter. The Jacobians F = ∂x⁺/∂x and Γ = ∂x⁺/∂v of the RK4 process model
//! and H = ∂h/∂x come from forward-mode AD of the one model definition
//! ([`crate::dynamics::jacobian`], [`crate::dynamics::jacobian_h`]), so the EKF is linearised
//! consistently with the discrete model it propagates: P⁻ = F P Fᵀ + Γ Q_v Γᵀ. The update
//! uses the Joseph form P⁺ = (I − KH) P⁻ (I − KH)ᵀ + K R Kᵀ.

use super::process::ProcessModel;
use super::{
    EstimateError, Filter, UpdateReport, UpdateStatus, check_initial, check_predict, check_r, finite, gain,
    sym,
};
use crate::dynamics::{Dynamics, MeasurementModel, jacobian, jacobian_h};
use crate::scalar::cst;
use nalgebra::{SMatrix, SVector};

/// The extended Kalman filter with AD Jacobians.
#[derive(Clone, Debug)]
pub struct Ekf<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    t: f64,
    x: SVector<f64, NX>,
    p: SMatrix<f64, NX, NX>,
    rejected: u64,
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
        check_initial(t0, &x0, &p0)?;
        Ok(Self { process, t: t0, x: x0, p: sym(&p0), rejected: 0 })
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for Ekf<M, NX, NU, NV>
{
    fn time(&self) -> f64 {
        self.t
    }
    fn mean(&self) -> SVector<f64, NX> {
        self.x
    }
    fn covariance(&self) -> SMatrix<f64, NX, NX> {
        self.p
    }
    fn rejected(&self) -> u64 {
        self.rejected
    }
    fn reset(&mut self, t: f64, x: SVector<f64, NX>, p: SMatrix<f64, NX, NX>) -> Result<(), EstimateError> {
        check_initial(t, &x, &p)?;
        self.t = t;
        self.x = x;
        self.p = sym(&p);
        Ok(())
    }

    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError> {
        let dt = check_predict(self.t, t_to, u)?;
        if dt == 0.0 {
            return Ok(());
        }
        let (t, x, pm) = (self.t, self.x, &self.process);
        let (x1, f) = jacobian(|xd| pm.propagate(t, dt, xd, u, &SVector::<f64, NV>::zeros().map(cst)), &x);
        let (_, g) = jacobian(|vd| pm.propagate(t, dt, &x.map(cst), u, vd), &SVector::<f64, NV>::zeros());
        let p = sym(&(f * self.p * f.transpose() + g * pm.noise_cov(dt) * g.transpose()));
        if !finite(&x1) || !finite(&p) {
            return Err(EstimateError::NonFinite { what: "predicted state" });
        }
        self.t = t_to;
        self.x = x1;
        self.p = p;
        Ok(())
    }

    fn update<H: MeasurementModel<NX, NU, NY>, const NY: usize>(
        &mut self,
        h: &H,
        u: &SVector<f64, NU>,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        check_r(r)?;
        if !finite(y) {
            self.rejected += 1;
            return Ok(UpdateReport::rejected());
        }
        let (y0, hm) = jacobian_h(h, self.t, &self.x, u);
        let pht = self.p * hm.transpose();
        let pyy = sym(&(hm * pht + r));
        let innov = y - y0;
        let (k, nis) = gain(&pht, &pyy, &innov)?;
        let ikh = SMatrix::<f64, NX, NX>::identity() - k * hm;
        let p_new = sym(&(ikh * self.p * ikh.transpose() + k * r * k.transpose()));
        let x_new = self.x + k * innov;
        if !finite(&x_new) || !finite(&p_new) {
            return Err(EstimateError::NonFinite { what: "updated state" });
        }
        self.x = x_new;
        self.p = p_new;
        Ok(UpdateReport { status: UpdateStatus::Applied, innovation: innov, innovation_cov: pyy, nis })
    }
}
