//! Square-root cubature Kalman filter (Arasaratnam & Haykin 2009, §VI), in the augmented-noise
//! form of [`Ckf`](super::Ckf): the same points, weights and moments, but the filter carries a
//! lower-triangular S with P = S Sᵀ and never forms P to factor it.
//!
//! - Predict: S⁻ = the triangular factor of the weighted point deviations, by QR (Givens
//!   rotations accumulating the deviations as rank-1 updates, [`chol_update`]).
//! - Update: S_yy likewise (with S_R for the noise points); K = P_xy S_yy⁻ᵀ S_yy⁻¹ by two
//!   triangular solves; then either the Joseph form S⁺ = tria([x-deviations − K·y-deviations,
//!   K S_R]) ([`SrUpdate::Joseph`], the default: a sum of outer products, positive semi-definite
//!   by construction whatever the rounding) or NY rank-1 downdates of S⁻ by the columns of
//!   K S_yy ([`SrUpdate::Downdate`], cheaper, and fails loudly rather than lose definiteness).

use super::ckf::{Measured, Propagated};
use super::process::ProcessModel;
use super::sqrt::{chol_downdate, chol_update};
use super::state::Estimate;
use super::{EstimateError, Filter, UpdateReport};
use crate::dynamics::{Dynamics, MeasurementModel};
use nalgebra::{SMatrix, SVector};

/// How [`SrCkf`] updates its square root with a measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SrUpdate {
    /// Joseph form by QR triangularisation (default).
    #[default]
    Joseph,
    /// Rank-1 Cholesky downdates by the columns of K S_yy.
    Downdate,
}

/// The square-root augmented-noise cubature Kalman filter.
#[derive(Clone, Debug)]
pub struct SrCkf<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    /// Time, mean and the lower-triangular square root S of P (in `cov`).
    est: Estimate<NX>,
    /// Measurement-update form (default [`SrUpdate::Joseph`]).
    pub update_form: SrUpdate,
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> SrCkf<M, NX, NU, NV> {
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
        Ok(Self { process, est: Estimate::sqrt_form(t0, x0, p0)?, update_form: SrUpdate::Joseph })
    }

    /// The lower-triangular square root S of P (P = S Sᵀ).
    pub fn sqrt_covariance(&self) -> SMatrix<f64, NX, NX> {
        self.est.cov
    }

    /// The process model.
    pub fn process(&self) -> &ProcessModel<M, NX, NU, NV> {
        &self.process
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for SrCkf<M, NX, NU, NV>
{
    fn time(&self) -> f64 {
        self.est.t
    }
    fn mean(&self) -> SVector<f64, NX> {
        self.est.x
    }
    fn covariance(&self) -> SMatrix<f64, NX, NX> {
        self.est.cov * self.est.cov.transpose()
    }
    fn rejected(&self) -> u64 {
        self.est.rejected
    }
    fn reset(&mut self, t: f64, x: SVector<f64, NX>, p: SMatrix<f64, NX, NX>) -> Result<(), EstimateError> {
        self.est.reset(Estimate::sqrt_form(t, x, p)?);
        Ok(())
    }

    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError> {
        let Some(dt) = self.est.interval(t_to, u)? else { return Ok(()) };
        let sq = self.process.noise_cov_root(dt);
        let pr = Propagated::new(&self.process, self.est.t, dt, &self.est.x, &self.est.cov, &sq, u, 0);
        self.est.predicted(t_to, pr.mean, pr.sqrt_cov())
    }

    fn update<H: MeasurementModel<NX, NU, NY>, const NY: usize>(
        &mut self,
        h: &H,
        u: &SVector<f64, NU>,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        let Some(sr) = self.est.screen(r, y)? else { return Ok(UpdateReport::rejected()) };
        let (x, s_minus) = (self.est.x, self.est.cov);
        let m = Measured::new(h, self.est.t, &x, &s_minus, u);
        let (dp, dm, d0) = m.devs();
        let sw = m.w.sqrt();
        let s0 = sw * ((2 * NY) as f64).sqrt();
        // S_yy by QR of the weighted measurement deviations and S_R.
        let mut syy = SMatrix::<f64, NY, NY>::zeros();
        for i in 0..NX {
            chol_update(&mut syy, &mut (dp.column(i) * sw));
            chol_update(&mut syy, &mut (dm.column(i) * sw));
        }
        chol_update(&mut syy, &mut (d0 * s0));
        for j in 0..NY {
            chol_update(&mut syy, &mut sr.column(j).into_owned());
        }
        let pxy = s_minus * (dp - dm).transpose() * (m.c * m.w);
        let nd = EstimateError::NotPositiveDefinite { what: "innovation covariance" };
        let z = syy.solve_lower_triangular(&pxy.transpose()).ok_or(nd.clone())?;
        let kt = syy.tr_solve_lower_triangular(&z).ok_or(nd.clone())?;
        let k = kt.transpose();
        let innov = y - m.yhat;
        let e = syy.solve_lower_triangular(&innov).ok_or(nd)?;
        let nis = e.norm_squared();
        let s_new = match self.update_form {
            SrUpdate::Joseph => {
                let mut s = SMatrix::<f64, NX, NX>::zeros();
                for i in 0..NX {
                    let xi = s_minus.column(i) * m.c;
                    chol_update(&mut s, &mut ((xi - k * dp.column(i)) * sw));
                    chol_update(&mut s, &mut ((-xi - k * dm.column(i)) * sw));
                }
                chol_update(&mut s, &mut (k * d0 * (-s0)));
                for j in 0..NY {
                    chol_update(&mut s, &mut (k * sr.column(j)));
                }
                s
            }
            SrUpdate::Downdate => {
                let mut s = s_minus;
                let ks = k * syy;
                for j in 0..NY {
                    if !chol_downdate(&mut s, &mut ks.column(j).into_owned()) {
                        return Err(EstimateError::NotPositiveDefinite { what: "downdated covariance" });
                    }
                }
                s
            }
        };
        let pyy = syy * syy.transpose();
        self.est.updated(x + k * innov, s_new, UpdateReport::applied(innov, pyy, nis))
    }
}
