//! What every filter carries between steps (time, mean, second moment, rejection count) and the
//! bookkeeping their predicts and updates share: validation of the initial estimate, the checks
//! before a result is committed (so a failed step leaves the filter unchanged), the rejection of
//! non-finite samples and the Kalman correction from predicted-measurement moments.

use super::sqrt::cholesky_lower;
use super::{EstimateError, UpdateReport, check_initial, check_predict, check_r, finite, gain, sym};
use nalgebra::{SMatrix, SVector};

/// A filter's estimate at one time.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Estimate<const NX: usize> {
    /// Time of the estimate (the model's time unit).
    pub t: f64,
    /// Mean x̂.
    pub x: SVector<f64, NX>,
    /// The covariance P; the square-root filter keeps its lower-triangular factor S
    /// (P = S Sᵀ) here instead.
    pub cov: SMatrix<f64, NX, NX>,
    /// Number of non-finite samples rejected so far.
    pub rejected: u64,
}

/// The predicted-measurement moments of one update.
pub(crate) struct Moments<const NX: usize, const NY: usize> {
    /// Predicted measurement ŷ⁻.
    pub yhat: SVector<f64, NY>,
    /// Innovation covariance P_yy (R included).
    pub pyy: SMatrix<f64, NY, NY>,
    /// State–measurement cross covariance P_xy.
    pub pxy: SMatrix<f64, NX, NY>,
}

impl<const NX: usize> Estimate<NX> {
    /// A covariance-form estimate at (t, x̂, P), P symmetrised.
    #[inline]
    pub fn covariance_form(
        t: f64,
        x: SVector<f64, NX>,
        p: SMatrix<f64, NX, NX>,
    ) -> Result<Self, EstimateError> {
        check_initial(t, &x, &p)?;
        Ok(Self { t, x, cov: sym(&p), rejected: 0 })
    }

    /// A square-root-form estimate at (t, x̂, P): `cov` holds the lower Cholesky factor of P.
    #[inline]
    pub fn sqrt_form(t: f64, x: SVector<f64, NX>, p: SMatrix<f64, NX, NX>) -> Result<Self, EstimateError> {
        let s = check_initial(t, &x, &p)?;
        Ok(Self { t, x, cov: s, rejected: 0 })
    }

    /// Take the time, mean and second moment of `fresh`, keeping the rejection count.
    #[inline]
    pub fn reset(&mut self, fresh: Self) {
        self.t = fresh.t;
        self.x = fresh.x;
        self.cov = fresh.cov;
    }

    /// The lower Cholesky factor of a covariance-form `cov`.
    #[inline]
    pub fn factor(&self) -> Result<SMatrix<f64, NX, NX>, EstimateError> {
        cholesky_lower(&self.cov).ok_or(EstimateError::NotPositiveDefinite { what: "state covariance" })
    }

    /// The checked predict interval Δt to `t_to`; `None` when it is zero (nothing to do).
    #[inline]
    pub fn interval<const NU: usize>(
        &self,
        t_to: f64,
        u: &SVector<f64, NU>,
    ) -> Result<Option<f64>, EstimateError> {
        let dt = check_predict(self.t, t_to, u)?;
        Ok((dt != 0.0).then_some(dt))
    }

    /// Commit a prediction to `t` if its mean and second moment are finite.
    #[inline]
    pub fn predicted(
        &mut self,
        t: f64,
        x: SVector<f64, NX>,
        cov: SMatrix<f64, NX, NX>,
    ) -> Result<(), EstimateError> {
        if !finite(&x) || !finite(&cov) {
            return Err(EstimateError::NonFinite { what: "predicted state" });
        }
        self.t = t;
        self.x = x;
        self.cov = cov;
        Ok(())
    }

    /// The front of every update: the lower square root of R, or `None` when the sample has a
    /// non-finite component (then it is counted as rejected and nothing else changes).
    #[inline]
    pub fn screen<const NY: usize>(
        &mut self,
        r: &SMatrix<f64, NY, NY>,
        y: &SVector<f64, NY>,
    ) -> Result<Option<SMatrix<f64, NY, NY>>, EstimateError> {
        let sr = check_r(r)?;
        if !finite(y) {
            self.rejected += 1;
            return Ok(None);
        }
        Ok(Some(sr))
    }

    /// Commit an update if its mean and second moment are finite, returning `report`.
    #[inline]
    pub fn updated<const NY: usize>(
        &mut self,
        x: SVector<f64, NX>,
        cov: SMatrix<f64, NX, NX>,
        report: UpdateReport<NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        if !finite(&x) || !finite(&cov) {
            return Err(EstimateError::NonFinite { what: "updated state" });
        }
        self.x = x;
        self.cov = cov;
        Ok(report)
    }

    /// The Kalman correction of a covariance-form estimate: ν = y − ŷ⁻, K = P_xy P_yy⁻¹,
    /// x̂⁺ = x̂ + K ν, P⁺ = P − K P_yy Kᵀ.
    #[inline]
    pub fn correct<const NY: usize>(
        &mut self,
        y: &SVector<f64, NY>,
        m: &Moments<NX, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError> {
        let innov = y - m.yhat;
        let (k, nis) = gain(&m.pxy, &m.pyy, &innov)?;
        let x_new = self.x + k * innov;
        let p_new = sym(&(self.cov - k * m.pyy * k.transpose()));
        self.updated(x_new, p_new, UpdateReport::applied(innov, m.pyy, nis))
    }
}
