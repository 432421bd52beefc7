//! Estimation models of the tether (seed §3–4) for the filters of [`gnc::estimate`].
//!
//! - The planar benchmark setup: [`ClassicTether`] with process noise on θ'' and Λ''
//!   ([`planar_process`]) and the three measurements of [`PlanarTensionReel`] (the tension
//!   vector at the deployer, seed eq 35 with φ = 0, and the reel rate, eq 36).
//! - The 3D setup used by the `tether-estimation` scenario: the rigid model in reel-acceleration
//!   form with the GPS error states appended ([`GpsAugmented`], 9 states), the tension vector
//!   ([`TensionVector`]), the reel rate ([`ReelRate`]) and the GPS relative position
//!   ([`GpsRelative`]).
//!
//! All quantities are nondimensional: time ν (rad of orbit), lengths in L_ref, tension in
//! m*_ref L_ref n_p² (see [`crate::params::TetherParams`]).

use crate::rigid::{ClassicTether, LengthInput, RigidTether};
use gnc::dynamics::{Dynamics, MeasurementModel};
use gnc::estimate::{EstimateError, ProcessModel};
use gnc::scalar::Scalar;
use nalgebra::{SMatrix, SVector};

/// The planar tension-vector and reel-rate measurement of [`ClassicTether`]:
/// y = [u cosθ, u sinθ, Λ'] (the input u is the tension the deployer applies).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanarTensionReel;

impl MeasurementModel<4, 1, 3> for PlanarTensionReel {
    fn h<S: Scalar>(&self, _t: S, x: &SVector<S, 4>, u: &SVector<S, 1>) -> SVector<S, 3> {
        SVector::<S, 3>::new(u[0] * x[0].cos(), u[0] * x[0].sin(), x[3])
    }
}

/// [`ClassicTether`] with white acceleration noise on θ'' and Λ'' of spectral densities
/// `q_theta`, `q_lambda` (nondimensional, per rad of orbit).
///
/// # Errors
/// A negative or non-finite density.
pub fn planar_process(
    q_theta: f64,
    q_lambda: f64,
) -> Result<ProcessModel<ClassicTether, 4, 1, 2>, EstimateError> {
    let g = SMatrix::<f64, 4, 2>::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    ProcessModel::new(ClassicTether, g, SMatrix::<f64, 2, 2>::new(q_theta, 0.0, 0.0, q_lambda))
}

/// The 3D rigid tether in reel-acceleration form with the relative GPS error δ appended:
/// state `[θ, θ', φ, φ', Λ, Λ', δx, δy, δz]` (δ in L_ref), input `[Λ'', Q̃_θ, Q̃_φ]`;
/// δ' = −δ/τ (first-order Gauss–Markov, τ in rad of orbit; τ = ∞ gives a random walk).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsAugmented {
    /// The rigid model (reel-acceleration or tension input).
    pub rigid: RigidTether,
    /// GPS error correlation time τ (rad of orbit; `f64::INFINITY` for a random walk).
    pub tau: f64,
}

impl Dynamics<9, 3> for GpsAugmented {
    fn f<S: Scalar>(&self, nu: S, x: &SVector<S, 9>, u: &SVector<S, 3>) -> SVector<S, 9> {
        let xr = SVector::<S, 6>::from_fn(|i, _| x[i]);
        let fr = self.rigid.f(nu, &xr, u);
        let decay = if self.tau.is_finite() { 1.0 / self.tau } else { 0.0 };
        SVector::<S, 9>::from_fn(|i, _| if i < 6 { fr[i] } else { -x[i] * decay })
    }
}

/// Unit vector of the tether in the orbital frame (x radial, y along-track, z orbit normal):
/// (cosθ cosφ, sinθ cosφ, sinφ).
#[inline]
pub fn tether_direction<S: Scalar>(theta: S, phi: S) -> [S; 3] {
    let cp = phi.cos();
    [theta.cos() * cp, theta.sin() * cp, phi.sin()]
}

/// The tension vector at the deployer (seed eq 35): T̃ (cosθ cosφ, sinθ cosφ, sinφ), with T̃
/// the commanded tension u₀ when the rigid model is tension-driven, or the tension its length
/// equation needs for the commanded reel acceleration u₀ otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TensionVector {
    /// The rigid model.
    pub rigid: RigidTether,
}

impl MeasurementModel<9, 3, 3> for TensionVector {
    fn h<S: Scalar>(&self, nu: S, x: &SVector<S, 9>, u: &SVector<S, 3>) -> SVector<S, 3> {
        let xr = SVector::<S, 6>::from_fn(|i, _| x[i]);
        let t = match self.rigid.input {
            LengthInput::ReelAcceleration => self.rigid.tension_for(nu, &xr, u[0]),
            LengthInput::Tension => u[0],
        };
        let d = tether_direction(x[0], x[2]);
        SVector::<S, 3>::new(t * d[0], t * d[1], t * d[2])
    }
}

/// The reel rate Λ' (seed eq 36).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReelRate;

impl MeasurementModel<9, 3, 1> for ReelRate {
    fn h<S: Scalar>(&self, _nu: S, x: &SVector<S, 9>, _u: &SVector<S, 3>) -> SVector<S, 1> {
        SVector::<S, 1>::new(x[5])
    }
}

/// GPS relative position of the subsatellite with respect to the mother (seed eq 37):
/// Λ (cosθ cosφ, sinθ cosφ, sinφ) + δ, in L_ref.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GpsRelative;

impl MeasurementModel<9, 3, 3> for GpsRelative {
    fn h<S: Scalar>(&self, _nu: S, x: &SVector<S, 9>, _u: &SVector<S, 3>) -> SVector<S, 3> {
        let d = tether_direction(x[0], x[2]);
        SVector::<S, 3>::new(x[4] * d[0] + x[6], x[4] * d[1] + x[7], x[4] * d[2] + x[8])
    }
}
