//! The thesis's three PID loops, designed (spec §4): main thrust on altitude, side thrust on the
//! lateral error, gimbal on attitude — each on its decoupled second-order plant of the design
//! model, designed by root locus, discretised for the control sample with anti-windup
//! ([`gnc::control::pid`]).
//!
//! # Design
//!
//! Every loop's plant is a double integrator b/s² (altitude: z̈ = ΔF_E/m; lateral: ẍ = F_S/m;
//! attitude: θ̈ = F_E l₁ φ / J at the hover thrust). Under PD control k_p + k_d s the root locus
//! of b(k_d s + k_p)/s² is a circle about the zero −k_p/k_d; the closed loop
//! b(k_d s + k_p)/(s² + b k_d s + b k_p) has ω_n² = b k_p and 2ζω_n = b k_d, so its step
//! response depends on ζ alone in time ω_n t. [`design_pd`] picks the point of the locus that
//! meets the specification with the zero included: ζ by bisection for the overshoot, then ω_n
//! for the 0→90 % rise time (2 s). Without the zero 4.5 % is ζ = 0.70; the PD zero adds
//! overshoot (13.5 % at ζ = 1), so the specification puts the poles on the real axis of the
//! locus, ζ ≈ 2.07, one of them near the zero. The attitude loop's derivative acts on the
//! measurement (its reference jumps with the side thrusters' dead zone), so it has no zero and
//! is designed as the textbook second-order loop (ζ = 0.70).
//! The altitude loop adds a slow integral (T_i = 4 t_r) against model error, with
//! back-calculation anti-windup.
//!
//! The three loops are decoupled the way the thesis's are: the main thrust divides by cos θ
//! (the lateral coupling) and adds m(g + z̈_ref); what the side thrusters cannot give of the
//! lateral command is asked of a tilt θ_ref = −(m a_x − F_S)/F_E (within ±θ_max), which the
//! attitude loop tracks; the gimbal also cancels the side thrust's torque F_S l₂. References
//! come from the descent profile anchored at the episode's start ([`DescentProfile`]).

use super::actuation::Actuators;
use super::design::DesignConstants;
use super::guidance::{DescentProfile, lateral_from_rest_of_error, touchdown_height_m};
use super::{ControlInput, ControllerError, LandingController};
use crate::env::EnvConfig;
use gnc::control::pid::{AntiWindup, DerivativeOn, Pid, PidSettings};
use serde::{Deserialize, Serialize};

/// Closed-loop step response at ω_n = 1 and damping ζ of b(k_d s + k_p)/(s² + b k_d s + b k_p)
/// (`with_zero`: the derivative acts on the error) or of b k_p/(s² + b k_d s + b k_p) (on the
/// measurement): (peak overshoot, 0→90 % rise time in units of 1/ω_n). RK4 at 1e-3.
pub fn pd_step_metrics(zeta: f64, with_zero: bool) -> (f64, f64) {
    // y'' + 2ζ y' + y = c r' + r with r = 1(t), c = 2ζ or 0: state (y, y' − c r) avoids the
    // impulse.
    let c = if with_zero { 2.0 * zeta } else { 0.0 };
    let f = |s: [f64; 2]| [s[1] + c, 1.0 - s[0] - 2.0 * zeta * (s[1] + c)];
    let (h, mut s, mut t) = (1e-3, [0.0f64, 0.0f64], 0.0);
    let (mut peak, mut rise) = (0.0f64, f64::NAN);
    while t < 40.0 {
        let k1 = f(s);
        let k2 = f([s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1]]);
        let k3 = f([s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1]]);
        let k4 = f([s[0] + h * k3[0], s[1] + h * k3[1]]);
        let prev = s[0];
        for i in 0..2 {
            s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += h;
        if rise.is_nan() && s[0] >= 0.9 {
            rise = t - h * (s[0] - 0.9) / (s[0] - prev);
        }
        peak = peak.max(s[0]);
    }
    (peak - 1.0, rise)
}

/// PD gains (k_p, k_d) on the plant b/s² for a closed-loop 0→90 % rise time `rise_s` and
/// overshoot `overshoot` (fraction), with the PD zero in the loop (`with_zero`, derivative on
/// the error) or not (derivative on the measurement) (module docs).
///
/// # Errors
/// Non-positive b or rise time, or an overshoot outside (0.001, 0.5).
pub fn design_pd(
    b: f64,
    rise_s: f64,
    overshoot: f64,
    with_zero: bool,
) -> Result<(f64, f64), gnc::config::InvalidField> {
    use gnc::config::check;
    check(b.is_finite() && b > 0.0, "plant_gain", b, "a number > 0")?;
    check(rise_s.is_finite() && rise_s > 0.0, "rise_s", rise_s, "a number > 0")?;
    check(overshoot > 0.001 && overshoot < 0.5, "overshoot", overshoot, "a fraction in (0.001, 0.5)")?;
    // Overshoot falls with ζ (the zero keeps some at every ζ); bisection on [0.05, 5].
    let (mut lo, mut hi) = (0.05, 5.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if pd_step_metrics(mid, with_zero).0 > overshoot {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let zeta = 0.5 * (lo + hi);
    let wn = pd_step_metrics(zeta, with_zero).1 / rise_s;
    Ok((wn * wn / b, 2.0 * zeta * wn / b))
}

/// Design parameters of [`DesignedPid`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidDesign {
    /// 0→90 % rise time of the altitude and lateral loops, s (default 2, the thesis's).
    pub rise_s: f64,
    /// Overshoot of every loop (default 0.045, the thesis's).
    pub overshoot: f64,
    /// Rise time of the attitude loop, s (default 0.5: inside the lateral loop it must be
    /// faster than it).
    pub attitude_rise_s: f64,
    /// Largest tilt the lateral loop may ask for, rad (default 0.1: in the thesis preset the
    /// nozzle's world clip leaves the gimbal only 15° − |θ| to hold the attitude against the
    /// side thrust's torque).
    pub max_tilt_rad: f64,
    /// Design constants (default measured).
    pub constants: DesignConstants,
    /// The descent reference (default [`PidDesign::default_profile`]; fields left out of a
    /// `[pid.profile]` table take [`DescentProfile::default`]'s values, not the PID's).
    pub profile: DescentProfile,
}

impl PidDesign {
    /// The PID's descent reference: the shared profile with a faster lateral convergence
    /// (τ_x 1 s), a smaller height hold (k = 1, k_v = 1 s) and a faster descent (τ 1.5 s).
    /// Unlike the MPC and the LQR, which re-anchor the profile at the state every step, the PID
    /// tracks one reference anchored at the start, so its hold does not follow the error; a
    /// sweep of τ_x ∈ {1, 1.5, 2, 2.5} s, k ∈ {1, 2, 3}, k_v ∈ {1, …, 4} s, τ ∈ {1.5, 1.8, 2.2} s
    /// on the thesis preset's 24 cases and 200 dispersed ones chose these (24 cases: 22 landed,
    /// 12 strict; dispersed: 128/200 and 32/200, against 21/13 and 117/17 with the shared
    /// profile).
    pub fn default_profile() -> DescentProfile {
        DescentProfile {
            time_constant_s: 1.5,
            lateral_time_constant_s: 1.0,
            lateral_hold: 1.0,
            lateral_speed_hold_s: 1.0,
            ..DescentProfile::default()
        }
    }
}

impl Default for PidDesign {
    fn default() -> Self {
        Self {
            rise_s: 2.0,
            overshoot: 0.045,
            attitude_rise_s: 0.5,
            max_tilt_rad: 0.1,
            constants: DesignConstants::Measured,
            profile: Self::default_profile(),
        }
    }
}

/// The designed three-loop PID (module docs).
pub struct DesignedPid {
    design: PidDesign,
    act: Actuators,
    altitude: Pid,
    lateral: Pid,
    attitude: Pid,
    start: [f64; 6],
    h_td_m: f64,
}

impl DesignedPid {
    /// The loops for environments of `cfg`, designed on the hover plant of the thesis's
    /// constants or the measured vehicle (full tanks, the default world).
    ///
    /// # Errors
    /// An invalid design.
    pub fn new(design: PidDesign, cfg: &EnvConfig) -> Result<Self, ControllerError> {
        design.profile.validate().map_err(|e| e.within("profile"))?;
        let d = match design.constants {
            DesignConstants::Thesis => DesignConstants::thesis_model(),
            DesignConstants::Measured => {
                let w = crate::world::RocketWorld::new(
                    &cfg.world,
                    &cfg.vehicle,
                    cfg.preset,
                    0.5 * cfg.world.width_m,
                    0.5 * cfg.world.height_m,
                )
                .map_err(|e| ControllerError::Design(e.to_string()))?;
                crate::model::DesignModel::from_world(&w)
            }
        };
        let h = cfg.world.dt_s;
        let loop_of = |b: f64, rise: f64, integral: bool, on: DerivativeOn| -> Result<Pid, ControllerError> {
            let (kp, kd) = design_pd(b, rise, design.overshoot, on == DerivativeOn::Error)?;
            // The loops output accelerations (m/s², rad/s²); b is folded into the plant maps.
            let (kp, kd) = (kp * b, kd * b);
            Ok(Pid::new(PidSettings {
                kp,
                ki: if integral { kp / (4.0 * rise) } else { 0.0 },
                kd,
                tf_s: 2.0 * h,
                sample_time_s: h,
                anti_windup: AntiWindup::BackCalculation { tt_s: None },
                derivative_on: on,
                ..PidSettings::default()
            })?)
        };
        let hover = d.mass_kg * d.gravity_m_s2;
        Ok(Self {
            // The altitude and lateral references are smooth (derivative on the error tracks
            // their rates); the attitude reference jumps with the side thrusters' dead zone,
            // so its derivative acts on the measurement (no kick).
            altitude: loop_of(1.0 / d.mass_kg, design.rise_s, true, DerivativeOn::Error)?,
            lateral: loop_of(1.0 / d.mass_kg, design.rise_s, false, DerivativeOn::Error)?,
            attitude: loop_of(
                hover * d.l1_m / d.inertia_kgm2,
                design.attitude_rise_s,
                false,
                DerivativeOn::Measurement,
            )?,
            act: Actuators::new(cfg.preset, &cfg.vehicle),
            design,
            start: [0.0; 6],
            h_td_m: 0.0,
        })
    }

    /// The (k_p, k_i, k_d) of the altitude, lateral and attitude loops, in acceleration units.
    pub fn gains(&self) -> [[f64; 3]; 3] {
        [&self.altitude, &self.lateral, &self.attitude].map(|p| {
            let s = p.settings();
            [s.kp, s.ki, s.kd]
        })
    }
}

impl LandingController for DesignedPid {
    fn name(&self) -> &'static str {
        "pid"
    }

    fn reset(&mut self, input: &ControlInput) {
        self.start = input.state;
        self.h_td_m = touchdown_height_m(input.world);
        for p in [&mut self.altitude, &mut self.lateral, &mut self.attitude] {
            p.reset();
        }
    }

    fn act(&mut self, input: &ControlInput) -> [f64; 3] {
        if input.legs[0] || input.legs[1] {
            return [0.0; 3];
        }
        let d = self.design.constants.model(input);
        let s = &input.state;
        let p = &self.design.profile;
        let r = p.reference(&self.start, self.h_td_m, input.time_s);
        let a = p.acceleration(&self.start, self.h_td_m, input.time_s);
        let (lo, hi) = self.act.bounds(s[4]);
        // Altitude: the loop's limits are the thrust range in acceleration units.
        let cos = s[4].cos().max(0.5);
        self.altitude.set_limits(
            lo[0] * cos / d.mass_kg - d.gravity_m_s2 - a[1],
            hi[0] * cos / d.mass_kg - d.gravity_m_s2 - a[1],
        );
        let az = self.altitude.update(r[1], s[1]);
        let fe = (d.mass_kg * (d.gravity_m_s2 + a[1] + az) / cos).clamp(lo[0], hi[0]);
        // Lateral: side thrust first, the rest by tilting. The gimbal that cancels the side
        // thrust's torque deflects F_E by φ = F_S l₂/(F_E l₁), which pushes sideways too: the
        // side thrust moves the vehicle with F_S (1 + l₂/l₁).
        let (xr, _, axr) =
            lateral_from_rest_of_error(self.start[0], self.start[2], p.lateral_time_constant_s, input.time_s);
        let ax = axr + self.lateral.update(xr, s[0]);
        let gain = 1.0 + d.l2_m / d.l1_m;
        // What the thrusters will really give (the thesis's dead zone rounds small requests):
        // the tilt and the gimbal's torque cancellation must use that, not the request.
        let fs = self.act.applied(&[fe, (d.mass_kg * ax / gain).clamp(lo[1], hi[1]), 0.0], s[4])[1];
        let theta_ref = (-(d.mass_kg * ax - gain * fs) / fe.max(1.0))
            .clamp(-self.design.max_tilt_rad, self.design.max_tilt_rad);
        // Attitude: the gimbal, with the side thrust's torque cancelled.
        let alpha = self.attitude.update(theta_ref, s[4]);
        let fe_l1 = fe.max(1.0) * d.l1_m;
        let phi = (d.inertia_kgm2 * alpha + fs * d.l2_m) / fe_l1;
        let phi_sat = phi.clamp(lo[2], hi[2]);
        // Attitude before position once the tilt is past what the lateral loop may ask for and
        // the gimbal saturates (in the thesis preset its world clip leaves 15° − |θ|): the side
        // thrusters then give the rest of the torque instead of the lateral push, whose torque
        // F_S l₂ would tip the vehicle further.
        let fs = if phi == phi_sat || s[4].abs() <= self.design.max_tilt_rad {
            fs
        } else {
            let want = ((fe_l1 * phi_sat - d.inertia_kgm2 * alpha) / d.l2_m).clamp(lo[1], hi[1]);
            self.act.applied(&[fe, want, 0.0], s[4])[1]
        };
        self.act.action(&[fe, fs, phi_sat])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_locus_design_meets_the_specification() {
        // At ζ = 1 the response is 1 − e^{−t} + t e^{−t}: peak 1 + e^{−2} at t = 2 (13.5 %).
        let (os1, _) = pd_step_metrics(1.0, true);
        assert!((os1 - (-2f64).exp()).abs() < 1e-6, "{os1}");
        // So 4.5 % needs real poles (ζ > 1).
        let (kp, kd) = design_pd(1.0 / 30.0, 2.0, 0.045, true).unwrap();
        let (b, wn2) = (1.0 / 30.0, kp / 30.0);
        let zeta = b * kd / (2.0 * wn2.sqrt());
        assert!(zeta > 1.5 && zeta < 2.5, "ζ = {zeta}");
        let (os, rise) = pd_step_metrics(zeta, true);
        assert!((os - 0.045).abs() < 1e-4, "overshoot {os}");
        assert!((rise / wn2.sqrt() - 2.0).abs() < 1e-3, "rise {}", rise / wn2.sqrt());
        // Without the zero, the textbook: overshoot e^{−πζ/√(1−ζ²)}, so 4.5 % is ζ = 0.70.
        let (os5, _) = pd_step_metrics(0.5, false);
        assert!((os5 - (-std::f64::consts::PI * 0.5 / 0.75f64.sqrt()).exp()).abs() < 1e-5, "{os5}");
        let (kp, kd) = design_pd(2.0, 0.5, 0.045, false).unwrap();
        let zeta = 2.0 * kd / (2.0 * (2.0 * kp).sqrt());
        assert!((zeta - 0.7025).abs() < 2e-3, "ζ = {zeta}");
        assert!(pd_step_metrics(0.5, true).0 > os5);
    }
}
