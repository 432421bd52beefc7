//! State estimation: Kalman-filter family behind one trait (EKF, UKF, CKF, square-root CKF),
//! consistency tools (NEES, NIS).
//!
//! # The problem
//!
//! A continuous model ẋ = f(t, x, u) + G v (any [`Dynamics`](crate::dynamics::Dynamics)) with process noise v entering
//! through the noise-input matrix G (`NX×NV`), and measurements y = h(t, x, u) + w (any
//! [`MeasurementModel`], w ~ N(0, R)) arriving at their own times. The discrete process model is
//! one classic RK4 step of the continuous model between measurement times (seed §4.1, eq 38;
//! [`ProcessModel::max_step`] optionally splits long intervals into several RK4 sub-steps), with
//! the noise v held constant over the interval and of covariance Q_v = Q_c / Δt, Q_c the
//! power spectral density of the continuous white noise (units: state-derivative² · s). Every
//! filter implements [`Filter`]: [`Filter::predict`] to a time, [`Filter::update`] with one
//! sensor's model, sample and covariance (generic over the measurement size), applied when the
//! sample arrives.
//!
//! # The filters
//!
//! | type | method |
//! |---|---|
//! | [`Ckf`] | cubature Kalman filter with the noise augmented into the state (seed eqs 38–51): 2n_a equal-weight points x̂_a ± √n_a·(columns of √P_a); [`Ckf::step_seed`] is the seed's joint predict–update over x_a = [x; v; w] verbatim |
//! | [`CkfAdditive`] | the additive-noise CKF of Arasaratnam & Haykin (2009): 2n_x points, Q and R added |
//! | [`SrCkf`] | square-root form of [`Ckf`]: the Cholesky factor is propagated by QR (Givens) triangularisation, the update in Joseph form or by rank-1 Cholesky downdates, so P = S Sᵀ stays positive definite |
//! | [`Ukf`] | scaled unscented filter (α, β, κ) of Wan & van der Merwe, additive noise |
//! | [`Ekf`] | extended filter; the Jacobians of the RK4 step and of h by forward-mode AD |
//!
//! A measurement containing a non-finite value is rejected: the filter is left unchanged, its
//! [`Filter::rejected`] counter is incremented and the report says [`UpdateStatus::Rejected`].
//! Consistency: [`nees`], [`nis`] and the chi-square bounds of [`chi2_quantile`], [`Chi2Band`].
//!
//! Every per-step operation works on fixed-size `nalgebra` matrices on the stack; nothing
//! allocates after construction.
//!
//! ```
//! use gnc::dynamics::{Dynamics, MeasurementModel};
//! use gnc::estimate::{Ckf, Filter, ProcessModel};
//! use gnc::scalar::Scalar;
//! use nalgebra::{Matrix1, Matrix2, SMatrix, SVector, Vector1, Vector2};
//!
//! /// Constant-velocity point on a line, acceleration noise.
//! struct Cv;
//! impl Dynamics<2, 1> for Cv {
//!     fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
//!         SVector::<S, 2>::new(x[1], u[0])
//!     }
//! }
//! /// Position measurement.
//! struct Pos;
//! impl MeasurementModel<2, 1, 1> for Pos {
//!     fn h<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, _u: &SVector<S, 1>) -> SVector<S, 1> {
//!         SVector::<S, 1>::new(x[0])
//!     }
//! }
//! let process = ProcessModel::new(Cv, SMatrix::<f64, 2, 1>::new(0.0, 1.0), Matrix1::new(0.01)).unwrap();
//! let mut ckf = Ckf::new(process, 0.0, Vector2::new(0.0, 1.0), Matrix2::identity()).unwrap();
//! ckf.predict(1.0, &Vector1::new(0.0)).unwrap();
//! let report = ckf.update(&Pos, &Vector1::new(0.0), &Vector1::new(1.1), &Matrix1::new(0.04)).unwrap();
//! assert!(report.nis >= 0.0);
//! assert!((ckf.mean()[0] - 1.1).abs() < 0.1);
//! ```

// `!(x > 0.0)` is the NaN-rejecting test on purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod ckf;
mod ckf_additive;
mod consistency;
mod ekf;
mod process;
mod sigma;
mod sqrt;
mod srckf;
mod state;
mod ukf;

pub use ckf::Ckf;
pub use ckf_additive::CkfAdditive;
pub use consistency::{
    Chi2Band, chi2_cdf, chi2_quantile, ln_gamma, nees, nis, normal_quantile, regularized_gamma_p,
};
pub use ekf::Ekf;
pub use process::ProcessModel;
pub use sqrt::{chol_downdate, chol_update, cholesky_lower, psd_sqrt};
pub use srckf::{SrCkf, SrUpdate};
pub use ukf::{Ukf, UkfSettings};

use crate::dynamics::MeasurementModel;
use nalgebra::{SMatrix, SVector};
use thiserror::Error;

/// Why a filter operation failed. The filter is left unchanged by a failed operation.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum EstimateError {
    /// A covariance (or its factor) is not symmetric positive definite.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
    },
    /// A non-finite number in an input (initial state, covariance, control) or in the result.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where.
        what: &'static str,
    },
    /// A predict to an earlier time than the filter's.
    #[error("cannot predict backwards from t = {from} to t = {to}")]
    Backwards {
        /// Filter time.
        from: f64,
        /// Requested time.
        to: f64,
    },
    /// A setting out of range.
    #[error("invalid setting `{field}`: expected {accepted}")]
    InvalidSetting {
        /// Field name.
        field: &'static str,
        /// What is accepted.
        accepted: &'static str,
    },
}

/// Whether a measurement was used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdateStatus {
    /// The measurement updated the state.
    Applied,
    /// The measurement held a non-finite value and was ignored (state unchanged).
    Rejected,
}

/// The result of one measurement update.
#[derive(Clone, Debug, PartialEq)]
pub struct UpdateReport<const NY: usize> {
    /// Applied or rejected.
    pub status: UpdateStatus,
    /// Innovation y − ŷ⁻ (zero when rejected), in the measurement's units.
    pub innovation: SVector<f64, NY>,
    /// Innovation covariance P_yy (zero when rejected).
    pub innovation_cov: SMatrix<f64, NY, NY>,
    /// Normalised innovation squared νᵀ P_yy⁻¹ ν (0 when rejected); χ²(NY) when consistent.
    pub nis: f64,
}

impl<const NY: usize> UpdateReport<NY> {
    pub(crate) fn applied(
        innovation: SVector<f64, NY>,
        innovation_cov: SMatrix<f64, NY, NY>,
        nis: f64,
    ) -> Self {
        Self { status: UpdateStatus::Applied, innovation, innovation_cov, nis }
    }

    pub(crate) fn rejected() -> Self {
        Self {
            status: UpdateStatus::Rejected,
            innovation: SVector::zeros(),
            innovation_cov: SMatrix::zeros(),
            nis: 0.0,
        }
    }
}

/// A recursive state estimator of an `NX`-state, `NU`-input model.
///
/// The process model (dynamics, noise input and spectral density) is fixed at construction;
/// [`predict`](Self::predict) advances the estimate to a later time under a held input, and
/// [`update`](Self::update) fuses one sensor's sample taken at the filter's current time.
pub trait Filter<const NX: usize, const NU: usize> {
    /// The time of the estimate (the model's time unit).
    fn time(&self) -> f64;
    /// The state estimate x̂.
    fn mean(&self) -> SVector<f64, NX>;
    /// The estimate covariance P.
    fn covariance(&self) -> SMatrix<f64, NX, NX>;
    /// Number of measurements rejected so far (non-finite samples).
    fn rejected(&self) -> u64;
    /// Reinitialise at (t, x̂, P).
    ///
    /// # Errors
    /// Non-finite values or a covariance that is not positive definite.
    fn reset(&mut self, t: f64, x: SVector<f64, NX>, p: SMatrix<f64, NX, NX>) -> Result<(), EstimateError>;
    /// Propagate the estimate to `t_to` ≥ [`time`](Self::time) with the input `u` held.
    ///
    /// # Errors
    /// `t_to` earlier than the filter time, a non-finite input or result, or a covariance that
    /// lost positive definiteness; the filter is unchanged on error.
    fn predict(&mut self, t_to: f64, u: &SVector<f64, NU>) -> Result<(), EstimateError>;
    /// Fuse a measurement y = h(t, x, u) + w, w ~ N(0, R), taken at the filter's time.
    ///
    /// A sample with a non-finite component is rejected (status
    /// [`UpdateStatus::Rejected`], counter incremented, state unchanged).
    ///
    /// # Errors
    /// `R` or the innovation covariance not positive definite, or a non-finite prediction.
    fn update<H: MeasurementModel<NX, NU, NY>, const NY: usize>(
        &mut self,
        h: &H,
        u: &SVector<f64, NU>,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) -> Result<UpdateReport<NY>, EstimateError>;
}

/// Checks shared by the filters' constructors and `reset`.
pub(crate) fn check_initial<const NX: usize>(
    t: f64,
    x: &SVector<f64, NX>,
    p: &SMatrix<f64, NX, NX>,
) -> Result<SMatrix<f64, NX, NX>, EstimateError> {
    if !t.is_finite() || x.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::NonFinite { what: "initial state" });
    }
    if p.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::NonFinite { what: "initial covariance" });
    }
    cholesky_lower(&sym(p)).ok_or(EstimateError::NotPositiveDefinite { what: "initial covariance" })
}

/// Checks shared by the predict implementations: returns Δt (may be 0).
pub(crate) fn check_predict<const NU: usize>(
    t: f64,
    t_to: f64,
    u: &SVector<f64, NU>,
) -> Result<f64, EstimateError> {
    if !t_to.is_finite() || u.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::NonFinite { what: "predict time or input" });
    }
    if t_to < t {
        return Err(EstimateError::Backwards { from: t, to: t_to });
    }
    Ok(t_to - t)
}

/// Square root of a measurement covariance (`None`: not PD or non-finite).
pub(crate) fn check_r<const NY: usize>(
    r: &SMatrix<f64, NY, NY>,
) -> Result<SMatrix<f64, NY, NY>, EstimateError> {
    if r.iter().any(|v| !v.is_finite()) {
        return Err(EstimateError::NonFinite { what: "measurement covariance" });
    }
    cholesky_lower(&sym(r)).ok_or(EstimateError::NotPositiveDefinite { what: "measurement covariance" })
}

/// (A + Aᵀ)/2.
#[inline]
pub(crate) fn sym<const N: usize>(a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (a + a.transpose()) * 0.5
}

/// Gain K = P_xy P_yy⁻¹, the NIS and the Cholesky factor of P_yy.
#[inline]
pub(crate) fn gain<const NX: usize, const NY: usize>(
    pxy: &SMatrix<f64, NX, NY>,
    pyy: &SMatrix<f64, NY, NY>,
    innov: &SVector<f64, NY>,
) -> Result<(SMatrix<f64, NX, NY>, f64), EstimateError> {
    let ch = nalgebra::Cholesky::new(sym(pyy))
        .ok_or(EstimateError::NotPositiveDefinite { what: "innovation covariance" })?;
    let k = ch.solve(&pxy.transpose()).transpose();
    let nis = innov.dot(&ch.solve(innov));
    Ok((k, nis))
}

/// The [`Filter`] accessors and `reset` of a filter that keeps its covariance-form
/// [`Estimate`](state::Estimate) in a field `est`.
macro_rules! covariance_form_accessors {
    () => {
        fn time(&self) -> f64 {
            self.est.t
        }
        fn mean(&self) -> ::nalgebra::SVector<f64, NX> {
            self.est.x
        }
        fn covariance(&self) -> ::nalgebra::SMatrix<f64, NX, NX> {
            self.est.cov
        }
        fn rejected(&self) -> u64 {
            self.est.rejected
        }
        fn reset(
            &mut self,
            t: f64,
            x: ::nalgebra::SVector<f64, NX>,
            p: ::nalgebra::SMatrix<f64, NX, NX>,
        ) -> Result<(), $crate::estimate::EstimateError> {
            self.est.reset($crate::estimate::state::Estimate::covariance_form(t, x, p)?);
            Ok(())
        }
    };
}
pub(crate) use covariance_form_accessors;

/// True when every component is finite.
#[inline]
pub(crate) fn finite<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> bool {
    m.iter().all(|v| v.is_finite())
}
