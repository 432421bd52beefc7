//! Scaled unscented Kalman filter (Wan & van der Merwe 2000), additive noise.
//!
//! λ = α²(n + κ) − n, 2n+1 sigma points x̂ and x̂ ± √(n+λ) S e_i; mean weights
//! W₀ᵐ = λ/(n+λ), covariance weight W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(n+λ)). Process noise
//! enters as Q_d = G Q_c Gᵀ Δt, measurement noise as + R; the points are regenerated from the
//! predicted moments at every update.

use super::process::ProcessModel;
use super::sqrt::cholesky_lower;
use super::{
    EstimateError, Filter, UpdateReport, UpdateStatus, check_initial, check_predict, check_r, finite, gain,
    sym,
};
use crate::dynamics::{Dynamics, MeasurementModel};
use nalgebra::{SMatrix, SVector};

/// Sigma-point scaling of [`Ukf`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UkfSettings {
    /// Spread α > 0 (default 1).
    pub alpha: f64,
    /// Prior-distribution parameter β ≥ 0 (default 2, optimal for Gaussians).
    pub beta: f64,
    /// Secondary scaling κ, with n + κ > 0 (default 0).
    pub kappa: f64,
}

impl Default for UkfSettings {
    fn default() -> Self {
        Self { alpha: 1.0, beta: 2.0, kappa: 0.0 }
    }
}

impl UkfSettings {
    /// Check the ranges for a state of dimension `n`.
    ///
    /// # Errors
    /// α not > 0, β < 0 or non-finite, or α²(n + κ) not > 0.
    pub fn validate(&self, n: usize) -> Result<(), EstimateError> {
        if !(self.alpha > 0.0 && self.alpha.is_finite()) {
            return Err(EstimateError::InvalidSetting { field: "alpha", accepted: "a finite number > 0" });
        }
        if !(self.beta >= 0.0 && self.beta.is_finite()) {
            return Err(EstimateError::InvalidSetting { field: "beta", accepted: "a finite number >= 0" });
        }
        if !(n as f64 + self.kappa > 0.0 && self.kappa.is_finite()) {
            return Err(EstimateError::InvalidSetting {
                field: "kappa",
                accepted: "a number with n + kappa > 0",
            });
        }
        Ok(())
    }

    /// (γ, W₀ᵐ, W₀ᶜ, Wᵢ) for dimension `n`.
    fn weights(&self, n: usize) -> (f64, f64, f64, f64) {
        let n = n as f64;
        let lambda = self.alpha * self.alpha * (n + self.kappa) - n;
        let wm0 = lambda / (n + lambda);
        let wc0 = wm0 + 1.0 - self.alpha * self.alpha + self.beta;
        ((n + lambda).sqrt(), wm0, wc0, 0.5 / (n + lambda))
    }
}

/// The scaled unscented Kalman filter.
#[derive(Clone, Debug)]
pub struct Ukf<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    settings: UkfSettings,
    t: f64,
    x: SVector<f64, NX>,
    p: SMatrix<f64, NX, NX>,
    rejected: u64,
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Ukf<M, NX, NU, NV> {
    /// A filter at (t0, x̂0, P0).
    ///
    /// # Errors
    /// Invalid settings, non-finite values or P0 not positive definite.
    pub fn new(
        process: ProcessModel<M, NX, NU, NV>,
        settings: UkfSettings,
        t0: f64,
        x0: SVector<f64, NX>,
        p0: SMatrix<f64, NX, NX>,
    ) -> Result<Self, EstimateError> {
        settings.validate(NX)?;
        check_initial(t0, &x0, &p0)?;
        Ok(Self { process, settings, t: t0, x: x0, p: sym(&p0), rejected: 0 })
    }

    fn factor(&self) -> Result<SMatrix<f64, NX, NX>, EstimateError> {
        cholesky_lower(&self.p).ok_or(EstimateError::NotPositiveDefinite { what: "state covariance" })
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for Ukf<M, NX, NU, NV>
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
        let (gamma, wm0, wc0, wi) = self.settings.weights(NX);
        let x0 = self.process.propagate_mean(self.t, dt, &self.x, u);
        let mut xp = SMatrix::<f64, NX, NX>::zeros();
        let mut xm = SMatrix::<f64, NX, NX>::zeros();
        for i in 0..NX {
            let d = s.column(i) * gamma;
            xp.set_column(i, &self.process.propagate_mean(self.t, dt, &(self.x + d), u));
            xm.set_column(i, &self.process.propagate_mean(self.t, dt, &(self.x - d), u));
        }
        let mean = x0 * wm0 + (xp.column_sum() + xm.column_sum()) * wi;
        for mut col in xp.column_iter_mut().chain(xm.column_iter_mut()) {
            col -= mean;
        }
        let d0 = x0 - mean;
        let g = self.process.noise_input;
        let qd = g * self.process.noise_psd * g.transpose() * dt;
        let p = sym(&(d0 * d0.transpose() * wc0 + (xp * xp.transpose() + xm * xm.transpose()) * wi + qd));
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
        let (gamma, wm0, wc0, wi) = self.settings.weights(NX);
        let y0 = h.h(self.t, &self.x, u);
        let mut yp = SMatrix::<f64, NY, NX>::zeros();
        let mut ym = SMatrix::<f64, NY, NX>::zeros();
        for i in 0..NX {
            let d = s.column(i) * gamma;
            yp.set_column(i, &h.h(self.t, &(self.x + d), u));
            ym.set_column(i, &h.h(self.t, &(self.x - d), u));
        }
        let yhat = y0 * wm0 + (yp.column_sum() + ym.column_sum()) * wi;
        for mut col in yp.column_iter_mut().chain(ym.column_iter_mut()) {
            col -= yhat;
        }
        let d0 = y0 - yhat;
        let pyy = sym(&(d0 * d0.transpose() * wc0 + (yp * yp.transpose() + ym * ym.transpose()) * wi + r));
        // The centre point's x-deviation is zero (the points are symmetric about x̂).
        let pxy = s * (yp - ym).transpose() * (gamma * wi);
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
