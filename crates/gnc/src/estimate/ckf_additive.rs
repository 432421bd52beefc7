//! The additive-noise cubature Kalman filter (Arasaratnam & Haykin 2009, §V): 2n_x points
//! x̂ ± √n_x S e_i of weight 1/(2n_x); the process noise enters as the additive covariance
//! Q_d = G Q_c Gᵀ Δt (first order in Δt) and the measurement noise as + R.

use super::process::ProcessModel;
use super::sqrt::cholesky_lower;
use super::{
    EstimateError, Filter, UpdateReport, UpdateStatus, check_initial, check_predict, check_r, finite, gain,
    sym,
};
use crate::dynamics::{Dynamics, MeasurementModel};
use nalgebra::{SMatrix, SVector};

/// The additive-noise cubature Kalman filter.
#[derive(Clone, Debug)]
pub struct CkfAdditive<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    t: f64,
    x: SVector<f64, NX>,
    p: SMatrix<f64, NX, NX>,
    rejected: u64,
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> CkfAdditive<M, NX, NU, NV> {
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

    fn factor(&self) -> Result<SMatrix<f64, NX, NX>, EstimateError> {
        cholesky_lower(&self.p).ok_or(EstimateError::NotPositiveDefinite { what: "state covariance" })
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for CkfAdditive<M, NX, NU, NV>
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
        let s = self.factor()?;
        let c = (NX as f64).sqrt();
        let w = 1.0 / (2.0 * NX as f64);
        let mut xp = SMatrix::<f64, NX, NX>::zeros();
        let mut xm = SMatrix::<f64, NX, NX>::zeros();
        for i in 0..NX {
            let d = s.column(i) * c;
            xp.set_column(i, &self.process.propagate_mean(self.t, dt, &(self.x + d), u));
            xm.set_column(i, &self.process.propagate_mean(self.t, dt, &(self.x - d), u));
        }
        let mean = (xp.column_sum() + xm.column_sum()) * w;
        for mut col in xp.column_iter_mut().chain(xm.column_iter_mut()) {
            col -= mean;
        }
        let g = self.process.noise_input;
        let qd = g * self.process.noise_psd * g.transpose() * dt;
        let p = sym(&((xp * xp.transpose() + xm * xm.transpose()) * w + qd));
        if !finite(&mean) || !finite(&p) {
            return Err(EstimateError::NonFinite { what: "predicted state" });
        }
        self.t = t_to;
        self.x = mean;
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
        let s = self.factor()?;
        let c = (NX as f64).sqrt();
        let w = 1.0 / (2.0 * NX as f64);
        let mut yp = SMatrix::<f64, NY, NX>::zeros();
        let mut ym = SMatrix::<f64, NY, NX>::zeros();
        for i in 0..NX {
            let d = s.column(i) * c;
            yp.set_column(i, &h.h(self.t, &(self.x + d), u));
            ym.set_column(i, &h.h(self.t, &(self.x - d), u));
        }
        let yhat = (yp.column_sum() + ym.column_sum()) * w;
        for mut col in yp.column_iter_mut().chain(ym.column_iter_mut()) {
            col -= yhat;
        }
        let pyy = sym(&((yp * yp.transpose() + ym * ym.transpose()) * w + r));
        let pxy = s * (yp - ym).transpose() * (c * w);
        let innov = y - yhat;
        let (k, nis) = gain(&pxy, &pyy, &innov)?;
        let x_new = self.x + k * innov;
        let p_new = sym(&(self.p - k * pyy * k.transpose()));
        if !finite(&x_new) || !finite(&p_new) {
            return Err(EstimateError::NonFinite { what: "updated state" });
        }
        self.x = x_new;
        self.p = p_new;
        Ok(UpdateReport { status: UpdateStatus::Applied, innovation: innov, innovation_cov: pyy, nis })
    }
}
