//! LQR on the design model linearised about hover (spec §4: "a stepping stone, no
//! constraints"): u = u_hover + m·a_ref − K (x − r), with r the descent reference
//! ([`DescentProfile`]) a lead time ahead of the current state and a_ref its acceleration
//! (feed-forward on the main thrust), K from the discrete Riccati equation of the zero-order-hold
//! model at the control sample (default) or from the continuous one. The gain is recomputed
//! when the mass has changed by more than 2 % since the last design (fuel burns ≈ 15 %).
//! The inputs are scaled by their full ranges in R. Saturation is the actuators' business.

use super::actuation::Actuators;
use super::design::DesignConstants;
use super::guidance::{DescentProfile, touchdown_height_m};
use super::{ControlInput, ControllerError, LandingController};
use crate::env::EnvConfig;
use crate::model::{DesignModel, linearize_ad};
use gnc::control::lqr::{dlqr, lqr};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Design parameters of [`LandingLqr`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrDesign {
    /// State weights Q (diagonal) on [x, z, ẋ, ż, θ, θ̇] errors, per unit².
    pub q: [f64; 6],
    /// Input weights R (diagonal) in units of each input's full range.
    pub r: [f64; 3],
    /// Discrete Riccati at the control sample (default true) or continuous.
    pub discrete: bool,
    /// How far ahead of the current state the reference is taken, s (default 0.3).
    pub lead_s: f64,
    /// The lateral position and speed errors fed to the gain are clamped to ± this (m, m/s;
    /// default 1).
    pub max_lateral_error_m: f64,
    /// Design constants (default measured).
    pub constants: DesignConstants,
    /// The descent reference.
    pub profile: DescentProfile,
}

impl Default for LqrDesign {
    fn default() -> Self {
        Self {
            q: [0.5, 2.0, 2.0, 4.0, 40.0, 4.0],
            r: [1.0, 1.0, 4.0],
            discrete: true,
            lead_s: 0.3,
            max_lateral_error_m: 1.0,
            constants: DesignConstants::Measured,
            profile: DescentProfile::default(),
        }
    }
}

/// The landing LQR (module docs).
pub struct LandingLqr {
    design: LqrDesign,
    act: Actuators,
    scale: [f64; 3],
    dt_s: f64,
    gain: SMatrix<f64, 3, 6>,
    designed_mass_kg: f64,
    h_td_m: f64,
}

impl LandingLqr {
    /// A landing LQR for environments of `cfg`.
    ///
    /// # Errors
    /// Non-positive weights or lead time.
    pub fn new(design: LqrDesign, cfg: &EnvConfig) -> Result<Self, ControllerError> {
        use gnc::config::check;
        check(
            design.q.iter().all(|v| v.is_finite() && *v >= 0.0),
            "q",
            format!("{:?}", design.q),
            "numbers >= 0",
        )?;
        check(
            design.r.iter().all(|v| v.is_finite() && *v > 0.0),
            "r",
            format!("{:?}", design.r),
            "numbers > 0",
        )?;
        check(design.lead_s.is_finite() && design.lead_s >= 0.0, "lead_s", design.lead_s, "a number >= 0")?;
        let m = design.max_lateral_error_m;
        check(m > 0.0, "max_lateral_error_m", m, "a number > 0")?;
        design.profile.validate().map_err(|e| e.within("profile"))?;
        let act = Actuators::new(cfg.preset, &cfg.vehicle);
        let scale = [act.main_full_n(), act.side_full_n(), cfg.vehicle.gimbal_limit_rad];
        Ok(Self {
            design,
            act,
            scale,
            dt_s: cfg.world.dt_s,
            gain: SMatrix::zeros(),
            designed_mass_kg: 0.0,
            h_td_m: 0.0,
        })
    }

    /// The current gain K (physical input units per state unit).
    pub fn gain(&self) -> &SMatrix<f64, 3, 6> {
        &self.gain
    }

    /// Design K for the model `d` about hover.
    ///
    /// # Errors
    /// No stabilising Riccati solution.
    pub fn design_gain(&mut self, d: &DesignModel) -> Result<(), ControllerError> {
        let x = SVector::<f64, 6>::zeros();
        let lin = linearize_ad(d, &x, &d.hover_input());
        let mut b = lin.b;
        for j in 0..3 {
            b.set_column(j, &(lin.b.column(j) * self.scale[j]));
        }
        let q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(self.design.q));
        let r = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::from(self.design.r));
        let k = if self.design.discrete {
            let (ad, bd) = gnc::linear::zoh(&lin.a, &b, self.dt_s);
            dlqr(&ad, &bd, &q, &r).map_err(|e| ControllerError::Design(e.to_string()))?.0
        } else {
            lqr(&lin.a, &b, &q, &r).map_err(|e| ControllerError::Design(e.to_string()))?.0
        };
        // Back to physical input units.
        self.gain = SMatrix::<f64, 3, 6>::from_fn(|i, j| k[(i, j)] * self.scale[i]);
        self.designed_mass_kg = d.mass_kg;
        Ok(())
    }
}

impl LandingController for LandingLqr {
    fn name(&self) -> &'static str {
        "lqr"
    }

    fn reset(&mut self, input: &ControlInput) {
        self.h_td_m = touchdown_height_m(input.world);
        self.designed_mass_kg = 0.0;
    }

    fn act(&mut self, input: &ControlInput) -> [f64; 3] {
        if input.legs[0] || input.legs[1] {
            return [0.0; 3];
        }
        let d = self.design.constants.model(input);
        if (d.mass_kg - self.designed_mass_kg).abs() > 0.02 * d.mass_kg {
            // A hover linearisation always has a stabilising solution for positive weights; if
            // it somehow fails the previous gain is kept.
            let _ = self.design_gain(&d);
        }
        let p = &self.design.profile;
        let r = p.reference(&input.state, self.h_td_m, self.design.lead_s);
        let a = p.acceleration(&input.state, self.h_td_m, self.design.lead_s);
        // Saturated position and speed errors (a standard guard for an unconstrained law): far
        // from the target the LQR asks for a bounded tilt instead of a tumble.
        let lim = [
            self.design.max_lateral_error_m,
            f64::INFINITY,
            self.design.max_lateral_error_m,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
        ];
        let e = SVector::<f64, 6>::from_fn(|i, _| (input.state[i] - r[i]).clamp(-lim[i], lim[i]));
        let du = -(self.gain * e);
        let th = input.state[4];
        let u = [
            (d.mass_kg * (d.gravity_m_s2 + a[1]) + du[0]) / th.cos().max(0.5),
            d.mass_kg * a[0] + du[1],
            du[2],
        ];
        let (lo, hi) = self.act.bounds(th);
        self.act.action(&[u[0].clamp(lo[0], hi[0]), u[1].clamp(lo[1], hi[1]), u[2].clamp(lo[2], hi[2])])
    }
}
