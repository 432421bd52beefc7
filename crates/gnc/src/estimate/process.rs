//! The discrete process model shared by every filter: RK4 of ẋ = f(t, x, u) + G v.

use super::{EstimateError, psd_sqrt};
use crate::dynamics::Dynamics;
use crate::scalar::{Scalar, cst};
use nalgebra::{SMatrix, SVector};

/// A continuous model with additive process noise, discretised by RK4 between filter times.
///
/// ẋ = f(t, x, u) + G v, v held constant over a predict interval Δt with covariance
/// Q_v = Q_c / Δt (the interval average of white noise of spectral density Q_c), so the state
/// covariance it adds is ≈ G Q_c Gᵀ Δt for short intervals.
#[derive(Clone, Debug)]
pub struct ProcessModel<M, const NX: usize, const NU: usize, const NV: usize> {
    /// The continuous dynamics.
    pub model: M,
    /// Noise input matrix G (state-derivative units per unit of v).
    pub noise_input: SMatrix<f64, NX, NV>,
    /// Spectral density Q_c of v (v-units² · time unit); symmetric positive semi-definite.
    pub noise_psd: SMatrix<f64, NV, NV>,
    /// Longest RK4 sub-step (model time units; default ∞ = one RK4 step per predict, as the
    /// seed). Longer intervals are split into ⌈Δt / max_step⌉ equal sub-steps.
    pub max_step: f64,
    /// A square root of `noise_psd` (lower triangular when positive definite).
    pub(crate) psd_root: SMatrix<f64, NV, NV>,
}

impl<M: Dynamics<NX, NU>, const NX: usize, const NU: usize, const NV: usize> ProcessModel<M, NX, NU, NV> {
    /// A process model with one RK4 step per predict.
    ///
    /// # Errors
    /// A non-finite G or Q_c, or Q_c not symmetric positive semi-definite.
    pub fn new(
        model: M,
        noise_input: SMatrix<f64, NX, NV>,
        noise_psd: SMatrix<f64, NV, NV>,
    ) -> Result<Self, EstimateError> {
        if !super::finite(&noise_input) || !super::finite(&noise_psd) {
            return Err(EstimateError::NonFinite { what: "process noise" });
        }
        let psd_root = psd_sqrt(&noise_psd)
            .ok_or(EstimateError::NotPositiveDefinite { what: "process noise spectral density" })?;
        Ok(Self { model, noise_input, noise_psd, max_step: f64::INFINITY, psd_root })
    }

    /// The same model with RK4 sub-steps no longer than `max_step`.
    ///
    /// # Errors
    /// `max_step` not > 0.
    pub fn with_max_step(mut self, max_step: f64) -> Result<Self, EstimateError> {
        if !(max_step > 0.0) {
            return Err(EstimateError::InvalidSetting { field: "max_step", accepted: "a number > 0" });
        }
        self.max_step = max_step;
        Ok(self)
    }

    /// Number of RK4 sub-steps for an interval of length `dt`.
    #[inline]
    pub fn substeps(&self, dt: f64) -> usize {
        if self.max_step.is_finite() { ((dt / self.max_step).ceil() as usize).max(1) } else { 1 }
    }

    /// Covariance of the held noise over an interval `dt` > 0: Q_c / Δt.
    pub fn noise_cov(&self, dt: f64) -> SMatrix<f64, NV, NV> {
        self.noise_psd / dt
    }

    /// The additive-noise approximation of the state covariance the noise adds over `dt`:
    /// Q_d = G Q_c Gᵀ Δt (first order in Δt).
    pub(crate) fn additive_cov(&self, dt: f64) -> SMatrix<f64, NX, NX> {
        let g = self.noise_input;
        g * self.noise_psd * g.transpose() * dt
    }

    /// A square root of [`noise_cov`](Self::noise_cov)`(dt)`.
    #[inline]
    pub fn noise_cov_root(&self, dt: f64) -> SMatrix<f64, NV, NV> {
        self.psd_root / dt.sqrt()
    }

    /// The discrete process model x(t0 + dt) of ẋ = f(t, x, u) + G v by RK4 (sub-stepped per
    /// [`max_step`](Self::max_step)), generic over the scalar so it can be differentiated.
    #[inline]
    pub fn propagate<S: Scalar>(
        &self,
        t0: f64,
        dt: f64,
        x: &SVector<S, NX>,
        u: &SVector<f64, NU>,
        v: &SVector<S, NV>,
    ) -> SVector<S, NX> {
        let us: SVector<S, NU> = u.map(cst);
        let mut gv = SVector::<S, NX>::from_element(cst(0.0));
        for i in 0..NX {
            for j in 0..NV {
                gv[i] += v[j] * self.noise_input[(i, j)];
            }
        }
        let n = self.substeps(dt);
        let h = dt / n as f64;
        let (hs, half, sixth): (S, S, S) = (cst(h), cst(0.5 * h), cst(h / 6.0));
        let two: S = cst(2.0);
        let mut y = *x;
        for k in 0..n {
            let t = t0 + k as f64 * h;
            let k1 = self.model.f(cst(t), &y, &us) + gv;
            let k2 = self.model.f(cst(t + 0.5 * h), &(y + k1 * half), &us) + gv;
            let k3 = self.model.f(cst(t + 0.5 * h), &(y + k2 * half), &us) + gv;
            let k4 = self.model.f(cst(t + h), &(y + k3 * hs), &us) + gv;
            y += (k1 + (k2 + k3) * two + k4) * sixth;
        }
        y
    }

    /// [`propagate`](Self::propagate) at f64 with v = 0.
    #[inline]
    pub fn propagate_mean(
        &self,
        t0: f64,
        dt: f64,
        x: &SVector<f64, NX>,
        u: &SVector<f64, NU>,
    ) -> SVector<f64, NX> {
        self.propagate(t0, dt, x, u, &SVector::zeros())
    }
}
