//! Scaled unscented Kalman filter (Wan & van der Merwe 2000), additive noise.
//!
//! λ = α²(n + κ) − n, 2n+1 sigma points x̂ and x̂ ± √(n+λ) S e_i; mean weights
//! W₀ᵐ = λ/(n+λ), covariance weight W₀ᶜ = W₀ᵐ + 1 − α² + β, Wᵢ = 1/(2(n+λ)). Process noise
//! enters as Q_d = G Q_c Gᵀ Δt, measurement noise as + R; the points are regenerated from the
//! predicted moments at every update.

use super::process::ProcessModel;
use super::sigma::{Images, Spread};
use super::state::{Estimate, Moments};
use super::{EstimateError, Filter, UpdateReport, covariance_form_accessors, sym};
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

    /// γ, Wᵢ and the centre weights (W₀ᵐ, W₀ᶜ) for dimension `n`.
    fn spread(&self, n: usize) -> Spread {
        let n = n as f64;
        let lambda = self.alpha * self.alpha * (n + self.kappa) - n;
        let wm0 = lambda / (n + lambda);
        let wc0 = wm0 + 1.0 - self.alpha * self.alpha + self.beta;
        Spread { gamma: (n + lambda).sqrt(), wi: 0.5 / (n + lambda), centre: Some((wm0, wc0)) }
    }
}

/// The scaled unscented Kalman filter.
#[derive(Clone, Debug)]
pub struct Ukf<M, const NX: usize, const NU: usize, const NV: usize> {
    process: ProcessModel<M, NX, NU, NV>,
    settings: UkfSettings,
    est: Estimate<NX>,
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
        Ok(Self { process, settings, est: Estimate::covariance_form(t0, x0, p0)? })
    }
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> Filter<NX, NU>
    for Ukf<M, NX, NU, NV>
{
    covariance_form_accessors!();

    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError> {
        let Some(dt) = self.est.interval(t_to, u)? else { return Ok(()) };
        let s = self.est.factor()?;
        let (t, pm) = (self.est.t, &self.process);
        let im = Images::new(&self.est.x, &s, self.settings.spread(NX), |x| pm.propagate_mean(t, dt, x, u));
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
        let im = Images::new(&self.est.x, &s, self.settings.spread(NX), |x| h.h(t, x, u));
        let m = Moments { yhat: im.mean, pyy: sym(&(im.cov + r)), pxy: im.cross(&s) };
        self.est.correct(y, &m)
    }
}
