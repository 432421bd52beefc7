//! The additive-noise cubature Kalman filter (Arasaratnam & Haykin 2009, §V): 2n_x points
//! x̂ ± √n_x S e_i of weight 1/(2n_x); the process noise enters as the additive covariance
//! Q_d = G Q_c Gᵀ Δt (first order in Δt) and the measurement noise as + R.

use super::process::ProcessModel;
use super::sigma::{Images, Spread};
use super::state::{Estimate, Moments};
use super::{EstimateError, Filter, UpdateReport, covariance_form_accessors, sym};
use crate::dynamics::{Dynamics, MeasurementModel};
use nalgebra::{SMatrix, SVector};

/// The additive-noise cubature Kalman filter.
#[derive(Clone, Debug)]
pub struct CkfAdditive<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    est: Estimate<NX>,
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
        Ok(Self { process, est: Estimate::covariance_form(t0, x0, p0)? })
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for CkfAdditive<M, NX, NU, NV>
{
    covariance_form_accessors!();

    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError> {
        let Some(dt) = self.est.interval(t_to, u)? else { return Ok(()) };
        let s = self.est.factor()?;
        let (t, pm) = (self.est.t, &self.process);
        let im = Images::new(&self.est.x, &s, Spread::cubature(NX), |x| pm.propagate_mean(t, dt, x, u));
        self.est.predicted(t_to, im.mean, sym(&(im.cov + pm.additive_cov(dt))))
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
        let s = self.est.factor()?;
        let t = self.est.t;
        let im = Images::new(&self.est.x, &s, Spread::cubature(NX), |x| h.h(t, x, u));
        let m = Moments { yhat: im.mean, pyy: sym(&(im.cov + r)), pxy: im.cross(&s) };
        self.est.correct(y, &m)
    }
}
