//! What a learning agent needs from the rocket, without this crate knowing the learner: the
//! thesis's hand-made Q-learning features and action sets, and [`FnController`], which turns any
//! policy closure into a [`LandingController`] for `gnc eval`.
//!
//! # The thesis's features (`function_approximation_q_learning.py`)
//!
//! Over the thesis observation s = [x_n, z_n, ẋ_n, ż_n, θ, θ̇_n, c₊, c₋] ([`crate::verdict`]) and
//! an action a = [main level, side level, nozzle rad], 20 features:
//! * the 8 observation values and a bias 1;
//! * 3 ternary indicators (−1, 0, 1) of ẋ_n, ż_n and θ beyond ±1, ±1 and ±0.09;
//! * 8 action-dependent ±1 indicators from the small-angle kinematics of the action
//!   (ẍ, z̈, θ̈ of the design model): θ > 0 ∧ F_S < 0, θ < 0 ∧ F_S > 0, θ > 0 ∧ ψ < 0 ∧ F_E > 0,
//!   θ < 0 ∧ ψ > 0 ∧ F_E > 0, θ > 0 ∧ θ̈ > 0, θ < 0 ∧ θ̈ < 0, x > 0 ∧ ẍ < 0, z̈ < 2.
//!
//! One difference on purpose: the thesis put the action's levels (0.6, −1, …) into the
//! kinematics as if they were newtons, which makes z̈ < 2 always true; here F_E and F_S are the
//! levels times the full thrusts. The thesis's state also carried the nozzle angle; the
//! environment's thesis observation does not, so there are 20 features, not 21.

use crate::controllers::design::DesignConstants;
use crate::controllers::{ControlInput, LandingController};
use crate::model::DesignModel;
use crate::params::VehicleParams;

/// Number of [`ThesisQFeatures`].
pub const THESIS_Q_FEATURES: usize = 20;

/// The thesis's Q-learning features (module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct ThesisQFeatures {
    main_n: f64,
    side_n: f64,
    model: DesignModel,
}

impl ThesisQFeatures {
    /// For the vehicle `vp` (its full thrusts), with the thesis's design constants.
    pub fn new(vp: &VehicleParams) -> Self {
        Self { main_n: vp.main_thrust_n, side_n: vp.side_thrust_n, model: DesignConstants::thesis_model() }
    }

    /// Write the [`THESIS_Q_FEATURES`] features of observation `s` (the thesis's 8 values) and
    /// action `a` into `out`.
    pub fn write(&self, s: &[f64], a: &[f64], out: &mut [f64]) {
        out[..8].copy_from_slice(&s[..8]);
        out[8] = 1.0;
        for (k, (v, lim)) in [(s[2], 1.0), (s[3], 1.0), (s[4], 0.09)].into_iter().enumerate() {
            out[9 + k] = if v > lim {
                1.0
            } else if v < -lim {
                -1.0
            } else {
                0.0
            };
        }
        let (theta, fe, fs, psi) = (s[4], a[0] * self.main_n, a[1] * self.side_n, a[2]);
        let m = &self.model;
        let ddx = (fe * theta + fe * psi + fs) / m.mass_kg;
        let ddz = (fe - fe * theta * psi - fs * theta - m.mass_kg * m.gravity_m_s2) / m.mass_kg;
        let ddtheta = (fe * psi * m.l1_m - m.l2_m * fs) / m.inertia_kgm2;
        let flags = [
            theta > 0.0 && fs < 0.0,
            theta < 0.0 && fs > 0.0,
            theta > 0.0 && psi < 0.0 && fe > 0.0,
            theta < 0.0 && psi > 0.0 && fe > 0.0,
            theta > 0.0 && ddtheta > 0.0,
            theta < 0.0 && ddtheta < 0.0,
            s[0] > 0.0 && ddx < 0.0,
            ddz < 2.0,
        ];
        for (o, f) in out[12..20].iter_mut().zip(flags) {
            *o = if f { 1.0 } else { -1.0 };
        }
    }
}

/// The thesis's discretised action levels [main, side, nozzle rad] (their grid is the action
/// set): coarse — main {0.6, 0.8}, side {−1, 0, 1}, nozzle {−5, −1.5, 0, 1.5, 5}° (30 actions);
/// fine — main {0.6, 0.7, 0.75, 0.8, 0.9}, side {−1, 0, 1}, nozzle −8° to 6° in 2° steps
/// (120 actions).
pub fn thesis_action_levels(fine: bool) -> [Vec<f64>; 3] {
    let deg = |v: f64| v.to_radians();
    if fine {
        [
            vec![0.6, 0.7, 0.75, 0.8, 0.9],
            vec![-1.0, 0.0, 1.0],
            (-4..4).map(|k| deg(2.0 * f64::from(k))).collect(),
        ]
    } else {
        [vec![0.6, 0.8], vec![-1.0, 0.0, 1.0], [-5.0, -1.5, 0.0, 1.5, 5.0].map(deg).to_vec()]
    }
}

/// A policy closure of the thesis observation as a [`LandingController`]; the engines are off
/// once a leg is down (as every controller here).
pub struct FnController<F> {
    name: &'static str,
    policy: F,
}

impl<F: FnMut(&[f64; 8]) -> [f64; 3] + Send> FnController<F> {
    /// The controller `name` acting by `policy(thesis observation)`.
    pub fn new(name: &'static str, policy: F) -> Self {
        Self { name, policy }
    }
}

impl<F: FnMut(&[f64; 8]) -> [f64; 3] + Send> LandingController for FnController<F> {
    fn name(&self) -> &'static str {
        self.name
    }
    fn reset(&mut self, _input: &ControlInput) {}
    fn act(&mut self, input: &ControlInput) -> [f64; 3] {
        if input.legs[0] || input.legs[1] {
            return [0.0; 3];
        }
        (self.policy)(&input.state_n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn features_follow_the_thesis_definitions() {
        let f = ThesisQFeatures::new(&VehicleParams::default());
        let mut out = [0.0; THESIS_Q_FEATURES];
        // Tilted right (θ > 0), drifting, side thrust −1, nozzle −5°, main 0.8.
        let s = [0.2, 0.5, 1.5, -2.0, 0.1, 0.0, 0.0, 0.0];
        f.write(&s, &[0.8, -1.0, -5f64.to_radians()], &mut out);
        assert_eq!(&out[..9], &[0.2, 0.5, 1.5, -2.0, 0.1, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(&out[9..12], &[1.0, -1.0, 1.0]);
        // θ > 0 ∧ F_S < 0 holds, θ < 0 ∧ F_S > 0 does not, θ > 0 ∧ ψ < 0 ∧ F_E > 0 holds.
        assert_eq!(&out[12..15], &[1.0, -1.0, 1.0]);
        assert_eq!(thesis_action_levels(false).iter().map(Vec::len).product::<usize>(), 30);
        assert_eq!(thesis_action_levels(true).iter().map(Vec::len).product::<usize>(), 120);
    }
}
