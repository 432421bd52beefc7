//! Parameters of the world and the vehicle, and the behaviour preset (spec §1).
//!
//! All lengths in metres, masses in kilograms, forces in newtons, angles in radians, times in
//! seconds. The defaults are the original simulator's (arex18/rocket-lander at its 2017 thesis
//! commit, Box2D 2.3), read off its live objects (`shared/data/rocket-reference/facts.json`): a
//! 1:30 Falcon 9 first stage of 25.22 kg (body with full tanks), two 1.89 kg legs and a 1.58 kg
//! nozzle (30.58 kg), a 519 N main engine and 43 N side thrusters.
//!
//! One vehicle, two behaviours ([`Preset`]): `thesis` reproduces the original's actuators and
//! rules, quirks included; `physical` gives the same vehicle the actuators a real one has.

use gnc::config::{InvalidField, check};
use serde::{Deserialize, Serialize};

/// Which behaviour the world and the environment reproduce.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The original 2017 simulator: the nozzle set each step to clip(θ + a, ±15°) in the world
    /// frame (no rate limit), main engine level 0.3·(1 + a) (jumping from 0 to 0.3 just above
    /// a = 0), side thrusters dead below |a| = 0.5, the whole action zeroed after the first leg
    /// contact, the engines working at zero fuel, burning fuel keeping the inertia about the body
    /// origin, disturbances at the body's own centre of mass, the thesis reset protocol, the
    /// observation of the body origin and the thesis end rules and final cost.
    #[default]
    Thesis,
    /// The same vehicle with a real vehicle's actuators: the gimbal relative to the body through
    /// a rate-limited servo, continuous throttle (0 to full), continuous side thrust, thrust
    /// stopping when the fuel is gone, the central inertia scaled with the mass, disturbances at
    /// the vehicle's centre of mass and a rigid start at the requested state.
    Physical,
}

impl Preset {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Thesis => "thesis",
            Self::Physical => "physical",
        }
    }
    /// Parse `thesis` or `physical`.
    ///
    /// # Errors
    /// Any other name (the error names what is accepted).
    pub fn parse(s: &str) -> Result<Self, InvalidField> {
        match s {
            "thesis" => Ok(Self::Thesis),
            "physical" => Ok(Self::Physical),
            _ => Err(InvalidField::new("preset", s, "\"thesis\" or \"physical\"")),
        }
    }
}

/// The original's sea-floor profile (15 edges at x = 0, 2.2, …, 33 m; terrain seed 0), m. Only a
/// vehicle that falls past the barge reaches it.
pub const SEA_PROFILE_M: [[f64; 2]; 16] = [
    [0.0, 3.821117639541626],
    [2.2, 3.736086368560791],
    [4.4, 3.814764976501465],
    [6.6, 4.056886196136475],
    [8.8, 3.7341434955596924],
    [11.0, 3.364396333694458],
    [13.2, 3.0562491416931152],
    [15.4, 3.2174999713897705],
    [17.6, 3.2174999713897705],
    [19.8, 3.2174999713897705],
    [22.0, 3.4574551582336426],
    [24.2, 3.58302640914917],
    [26.4, 3.603102684020996],
    [28.6, 3.436385154724121],
    [30.8, 3.3658699989318848],
    [33.0, 3.5923166275024414],
];

/// The world, the barge and the sea.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldParams {
    /// World width W, m (default 33 = int(1000/30)).
    pub width_m: f64,
    /// World height H, m (default 26 = int(800/30)).
    pub height_m: f64,
    /// Gravitational acceleration, m/s² (default 9.81).
    pub gravity_m_s2: f64,
    /// Physics and control step, s (default 1/60).
    pub dt_s: f64,
    /// Rapier solver substeps per step (default 1: one semi-implicit Euler step per 1/60 s, as
    /// Box2D integrates; more substeps move positions away from the original's by about
    /// 0.4·a·dt² per step).
    pub solver_substeps: usize,
    /// Rapier's internal PGS iterations per substep in free flight (default 4).
    pub pgs_iterations: usize,
    /// Rapier's internal PGS iterations per substep when a part is within
    /// `contact_zone_m` of the deck or the sea floor (default 48: the joints then hold as
    /// Box2D's 180 iterations hold them, so a one-leg touchdown tips the vehicle over instead of
    /// folding the leg).
    pub contact_pgs_iterations: usize,
    /// Rapier's stabilisation iterations per substep near contact (default 4: removes the
    /// correction velocities so a landed vehicle comes to rest and sleeps, as Box2D's
    /// position-only correction leaves it; 1 in free flight).
    pub stabilization_iterations: usize,
    /// Distance from the deck or sea floor within which the contact iteration counts apply, m
    /// (default 1).
    pub contact_zone_m: f64,
    /// PGS iterations per substep once the vehicle rests on both legs (default 1; see
    /// `rest_stabilization_iterations`).
    pub rest_pgs_iterations: usize,
    /// Stabilisation (bias-free) iterations per substep once the vehicle rests on both legs
    /// (default 24). At rest the positions are already consistent (contact depths within
    /// rapier's allowed error, joints closed), so the biased pass has little to correct, while
    /// whether the bodies are still is decided by the bias-free velocity solve, as in Box2D,
    /// whose velocity iterations carry no position correction. 1 + 24 iterations cost half of
    /// 48 + 4 and leave the landed vehicle stiller on the whole: of the thesis PID's 24 tests 5
    /// instead of 8 run to the 1001-step cap without falling asleep (two that slept before now
    /// do not), and none of 240 benchmark-law episodes does (4 before).
    pub rest_stabilization_iterations: usize,
    /// Speed below which every vehicle body must be for the vehicle to count as resting: the
    /// linear speed in m/s and the angular speed in rad/s (default 0.05).
    pub rest_speed: f64,
    /// Consecutive steps on both legs below `rest_speed` before the rest iteration counts apply
    /// (default 10: the touchdown transient, when the legs spread onto their stops, is over).
    pub rest_steps: u32,
    /// Barge deck left end as a fraction of W (default 0.35; the thesis's saved results match 0.27).
    pub deck_left_frac: f64,
    /// Barge deck right end as a fraction of W (default 0.65; the thesis's saved results match 0.73).
    pub deck_right_frac: f64,
    /// Barge deck height above the world floor, m (default 5.2 = 1.6·H/8).
    pub deck_height_m: f64,
    /// Thickness of the deck slab below its surface, m (default 0.2; the original's deck is a
    /// bare edge, a slab keeps fast feet from tunnelling through it).
    pub deck_thickness_m: f64,
    /// Nominal sea level, m (default 3.25 = H/8; the sea floor profile is [`SEA_PROFILE_M`]).
    pub sea_level_m: f64,
    /// Friction coefficient of the deck (default 1, the original's barge friction). Friction
    /// coefficients mix as √(f₁f₂), as Box2D mixes them: 0.447 between a leg (0.2) and the deck.
    pub deck_friction: f64,
    /// Friction coefficient of the sea floor (default 0.1).
    pub sea_friction: f64,
    /// Landing pad: the middle fraction of the deck (default 0.6).
    pub pad_fraction: f64,
}

impl Default for WorldParams {
    fn default() -> Self {
        Self {
            width_m: 33.0,
            height_m: 26.0,
            gravity_m_s2: 9.81,
            dt_s: 1.0 / 60.0,
            solver_substeps: 1,
            pgs_iterations: 4,
            contact_pgs_iterations: 48,
            stabilization_iterations: 4,
            contact_zone_m: 1.0,
            rest_pgs_iterations: 1,
            rest_stabilization_iterations: 24,
            rest_speed: 0.05,
            rest_steps: 10,
            deck_left_frac: 0.35,
            deck_right_frac: 0.65,
            deck_height_m: 5.2,
            deck_thickness_m: 0.2,
            sea_level_m: 3.25,
            deck_friction: 1.0,
            sea_friction: 0.1,
            pad_fraction: 0.6,
        }
    }
}

impl WorldParams {
    /// Deck width, m.
    pub fn deck_width_m(&self) -> f64 {
        (self.deck_right_frac - self.deck_left_frac) * self.width_m
    }
    /// Deck centre x, m (the landing target).
    pub fn deck_centre_x_m(&self) -> f64 {
        0.5 * (self.deck_right_frac + self.deck_left_frac) * self.width_m
    }

    /// Check every field.
    ///
    /// # Errors
    /// The first field out of range (key relative to this table).
    pub fn validate(&self) -> Result<(), InvalidField> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        check(pos(self.width_m), "width_m", self.width_m, "a number > 0")?;
        check(pos(self.height_m), "height_m", self.height_m, "a number > 0")?;
        check(nonneg(self.gravity_m_s2), "gravity_m_s2", self.gravity_m_s2, "a number >= 0")?;
        check(pos(self.dt_s) && self.dt_s <= 0.1, "dt_s", self.dt_s, "a number in (0, 0.1]")?;
        check(
            (1..=64).contains(&self.solver_substeps),
            "solver_substeps",
            self.solver_substeps,
            "an integer in [1, 64]",
        )?;
        check(
            (1..=64).contains(&self.stabilization_iterations),
            "stabilization_iterations",
            self.stabilization_iterations,
            "an integer in [1, 64]",
        )?;
        check(
            (1..=64).contains(&self.rest_stabilization_iterations),
            "rest_stabilization_iterations",
            self.rest_stabilization_iterations,
            "an integer in [1, 64]",
        )?;
        check(
            self.rest_speed.is_finite() && self.rest_speed >= 0.0,
            "rest_speed",
            self.rest_speed,
            "a number >= 0",
        )?;
        for (k, v) in [
            ("pgs_iterations", self.pgs_iterations),
            ("contact_pgs_iterations", self.contact_pgs_iterations),
            ("rest_pgs_iterations", self.rest_pgs_iterations),
        ] {
            check((1..=256).contains(&v), k, v, "an integer in [1, 256]")?;
        }
        check(
            self.contact_zone_m.is_finite() && self.contact_zone_m >= 0.0,
            "contact_zone_m",
            self.contact_zone_m,
            "a number >= 0",
        )?;
        check(
            self.deck_left_frac.is_finite() && self.deck_left_frac > 0.0 && self.deck_left_frac < 1.0,
            "deck_left_frac",
            self.deck_left_frac,
            "a number in (0, 1)",
        )?;
        check(
            self.deck_right_frac.is_finite()
                && self.deck_right_frac > self.deck_left_frac
                && self.deck_right_frac < 1.0,
            "deck_right_frac",
            self.deck_right_frac,
            "a number in (deck_left_frac, 1)",
        )?;
        check(pos(self.sea_level_m), "sea_level_m", self.sea_level_m, "a number > 0")?;
        check(
            self.deck_height_m.is_finite()
                && self.deck_height_m > self.sea_level_m
                && self.deck_height_m < self.height_m,
            "deck_height_m",
            self.deck_height_m,
            "a number in (sea_level_m, height_m)",
        )?;
        check(pos(self.deck_thickness_m), "deck_thickness_m", self.deck_thickness_m, "a number > 0")?;
        check(nonneg(self.deck_friction), "deck_friction", self.deck_friction, "a number >= 0")?;
        check(nonneg(self.sea_friction), "sea_friction", self.sea_friction, "a number >= 0")?;
        check(
            self.pad_fraction.is_finite() && self.pad_fraction > 0.0 && self.pad_fraction <= 1.0,
            "pad_fraction",
            self.pad_fraction,
            "a number in (0, 1]",
        )
    }
}

/// The vehicle: body, legs, nozzle, engines and fuel (the original's geometry for both presets).
///
/// Frames: the body's origin is the bottom centre of its box (z up the axis); a leg's origin is
/// its box centre; the nozzle's origin is the bottom centre of its box. The leg on the +x side
/// is the original's `legs[0]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Body width, m (default 2/3).
    pub body_width_m: f64,
    /// Body height, m (default 227/30 = 7.567).
    pub body_height_m: f64,
    /// Areal density of every part (body with full tanks, legs, nozzle), kg/m² (default 5).
    pub density_kg_m2: f64,
    /// Initial fuel as a fraction of the body's initial mass (default 0.2).
    pub fuel_fraction: f64,
    /// Body friction coefficient (default 0.1).
    pub body_friction: f64,
    /// Leg width, m (default 0.2).
    pub leg_width_m: f64,
    /// Leg length, m (default 1.8917).
    pub leg_length_m: f64,
    /// Leg friction coefficient (default 0.2).
    pub leg_friction: f64,
    /// Lateral offset of the leg hinges on the body (at body z = `leg_hinge_z_m`), m (default 0.3).
    pub leg_hinge_x_m: f64,
    /// Height of the leg hinges above the body origin, m (default 0).
    pub leg_hinge_z_m: f64,
    /// The hinge on the leg, leg frame: (∓`leg_anchor_x_m`, `leg_anchor_z_m`) for the ±x leg, m
    /// (default 0.5).
    pub leg_anchor_x_m: f64,
    /// See `leg_anchor_x_m`, m (default 0.3).
    pub leg_anchor_z_m: f64,
    /// Joint reference angle: the ±x leg's joint angle is leg − body ± this, rad (default 0.05,
    /// the original legs' creation angle).
    pub leg_reference_rad: f64,
    /// Inner limit of the leg joint angle (the motor pushes the leg onto it), rad (default 40°).
    pub leg_angle_min_rad: f64,
    /// Outer limit of the leg joint angle, rad (default 45°).
    pub leg_angle_max_rad: f64,
    /// How far Box2D lets a joint rest beyond its limit (its angular slop), rad (default 2°): the
    /// legs fly at 38° and spread to 47°.
    pub joint_slop_rad: f64,
    /// Leg motor speed (inwards), rad/s (default 0.3).
    pub leg_motor_speed_rad_s: f64,
    /// Maximum leg motor torque, N·m (default 113.5).
    pub leg_max_torque_nm: f64,
    /// Nozzle width, m (default 1/3).
    pub nozzle_width_m: f64,
    /// Nozzle length, m (default 0.9458).
    pub nozzle_length_m: f64,
    /// Height of the gimbal pivot above the nozzle's base, m (default 0.2): the nozzle reaches
    /// this far below the body origin.
    pub nozzle_pivot_m: f64,
    /// Maximum torque of the nozzle joint's holding motor, N·m (default 500).
    pub nozzle_max_torque_nm: f64,
    /// Gimbal limit, rad (default 15°): thesis, the nozzle's world angle; physical, its angle to
    /// the body.
    pub gimbal_limit_rad: f64,
    /// Gimbal rate limit of the physical preset's servo, rad/s (default 3).
    pub gimbal_rate_rad_s: f64,
    /// Gimbal servo stiffness (physical preset), N·m/rad (default 450).
    pub gimbal_stiffness_nm_rad: f64,
    /// Gimbal servo damping (physical preset), N·m·s/rad (default 30).
    pub gimbal_damping_nms_rad: f64,
    /// Main engine force at a = 1, N (default 518.857 = 864.762·0.6).
    pub main_thrust_n: f64,
    /// Distance of the main force's point beyond the nozzle origin along the nozzle axis, m
    /// (default 4/30).
    pub main_exit_offset_m: f64,
    /// Side thruster force at |a| = 1, N (default 43.238).
    pub side_thrust_n: f64,
    /// Height of the side thrusters above the body origin, m (default 7.4).
    pub side_thruster_height_m: f64,
    /// Lateral offset of the side thrusters from the axis, m (default 1/3).
    pub side_thruster_offset_m: f64,
    /// Thesis side-thruster dead zone: no force for |a| ≤ this (default 0.5).
    pub side_dead_zone: f64,
    /// Fuel burnt per step at full main thrust, kg (default 0.009).
    pub burn_main_kg_step: f64,
    /// Fuel burnt per step at full side thrust, kg (default 0.0003).
    pub burn_side_kg_step: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            body_width_m: 2.0 / 3.0,
            body_height_m: 227.0 / 30.0,
            density_kg_m2: 5.0,
            fuel_fraction: 0.2,
            body_friction: 0.1,
            leg_width_m: 0.2,
            leg_length_m: 2.0 * 0.945_833_3,
            leg_friction: 0.2,
            leg_hinge_x_m: 0.3,
            leg_hinge_z_m: 0.0,
            leg_anchor_x_m: 0.5,
            leg_anchor_z_m: 0.3,
            leg_reference_rad: 0.05,
            leg_angle_min_rad: 40f64.to_radians(),
            leg_angle_max_rad: 45f64.to_radians(),
            joint_slop_rad: 2f64.to_radians(),
            leg_motor_speed_rad_s: 0.3,
            leg_max_torque_nm: 113.5,
            nozzle_width_m: 1.0 / 3.0,
            nozzle_length_m: 0.945_833_3,
            nozzle_pivot_m: 0.2,
            nozzle_max_torque_nm: 500.0,
            gimbal_limit_rad: 15f64.to_radians(),
            gimbal_rate_rad_s: 3.0,
            gimbal_stiffness_nm_rad: 450.0,
            gimbal_damping_nms_rad: 30.0,
            main_thrust_n: 0.6 * (4.0 / 30.0) * 6485.714285714285,
            main_exit_offset_m: 4.0 / 30.0,
            side_thrust_n: (10.0 / 30.0) * 129.7142857142857,
            side_thruster_height_m: 7.4,
            side_thruster_offset_m: 1.0 / 3.0,
            side_dead_zone: 0.5,
            burn_main_kg_step: 0.009,
            burn_side_kg_step: 0.0003,
        }
    }
}

impl VehicleParams {
    /// The body's initial (full-tank) mass, kg.
    pub fn body_mass_kg(&self) -> f64 {
        self.density_kg_m2 * self.body_width_m * self.body_height_m
    }
    /// Initial fuel mass, kg.
    pub fn initial_fuel_kg(&self) -> f64 {
        self.fuel_fraction * self.body_mass_kg()
    }

    /// Check every field.
    ///
    /// # Errors
    /// The first field out of range (key relative to this table).
    pub fn validate(&self) -> Result<(), InvalidField> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        for (k, v) in [
            ("body_width_m", self.body_width_m),
            ("body_height_m", self.body_height_m),
            ("density_kg_m2", self.density_kg_m2),
            ("leg_width_m", self.leg_width_m),
            ("leg_length_m", self.leg_length_m),
            ("nozzle_width_m", self.nozzle_width_m),
            ("nozzle_length_m", self.nozzle_length_m),
            ("gimbal_rate_rad_s", self.gimbal_rate_rad_s),
            ("gimbal_stiffness_nm_rad", self.gimbal_stiffness_nm_rad),
            ("leg_max_torque_nm", self.leg_max_torque_nm),
            ("nozzle_max_torque_nm", self.nozzle_max_torque_nm),
        ] {
            check(pos(v), k, v, "a number > 0")?;
        }
        for (k, v) in [
            ("body_friction", self.body_friction),
            ("leg_friction", self.leg_friction),
            ("leg_hinge_x_m", self.leg_hinge_x_m),
            ("leg_anchor_x_m", self.leg_anchor_x_m),
            ("leg_anchor_z_m", self.leg_anchor_z_m),
            ("joint_slop_rad", self.joint_slop_rad),
            ("leg_motor_speed_rad_s", self.leg_motor_speed_rad_s),
            ("nozzle_pivot_m", self.nozzle_pivot_m),
            ("gimbal_damping_nms_rad", self.gimbal_damping_nms_rad),
            ("main_thrust_n", self.main_thrust_n),
            ("main_exit_offset_m", self.main_exit_offset_m),
            ("side_thrust_n", self.side_thrust_n),
            ("side_thruster_offset_m", self.side_thruster_offset_m),
            ("burn_main_kg_step", self.burn_main_kg_step),
            ("burn_side_kg_step", self.burn_side_kg_step),
        ] {
            check(nonneg(v), k, v, "a number >= 0")?;
        }
        check(self.leg_hinge_z_m.is_finite(), "leg_hinge_z_m", self.leg_hinge_z_m, "a finite number")?;
        check(
            self.leg_reference_rad.is_finite() && self.leg_reference_rad.abs() < 1.0,
            "leg_reference_rad",
            self.leg_reference_rad,
            "a number in (-1, 1)",
        )?;
        check(
            self.fuel_fraction.is_finite() && (0.0..1.0).contains(&self.fuel_fraction),
            "fuel_fraction",
            self.fuel_fraction,
            "a number in [0, 1)",
        )?;
        check(
            self.leg_angle_min_rad.is_finite() && self.leg_angle_min_rad > self.joint_slop_rad,
            "leg_angle_min_rad",
            self.leg_angle_min_rad,
            "a number in (joint_slop_rad, leg_angle_max_rad)",
        )?;
        check(
            self.leg_angle_max_rad.is_finite()
                && self.leg_angle_max_rad > self.leg_angle_min_rad
                && self.leg_angle_max_rad < std::f64::consts::FRAC_PI_2,
            "leg_angle_max_rad",
            self.leg_angle_max_rad,
            "a number in (leg_angle_min_rad, π/2)",
        )?;
        check(
            self.nozzle_pivot_m < self.nozzle_length_m,
            "nozzle_pivot_m",
            self.nozzle_pivot_m,
            "a number in [0, nozzle_length_m)",
        )?;
        check(
            self.gimbal_limit_rad.is_finite()
                && self.gimbal_limit_rad > 0.0
                && self.gimbal_limit_rad < std::f64::consts::FRAC_PI_2,
            "gimbal_limit_rad",
            self.gimbal_limit_rad,
            "a number in (0, π/2)",
        )?;
        check(
            self.side_dead_zone.is_finite() && (0.0..1.0).contains(&self.side_dead_zone),
            "side_dead_zone",
            self.side_dead_zone,
            "a number in [0, 1)",
        )?;
        check(
            self.side_thruster_height_m.is_finite(),
            "side_thruster_height_m",
            self.side_thruster_height_m,
            "a finite number",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_originals_constants() {
        let v = VehicleParams::default();
        assert!((v.body_mass_kg() - 25.222223).abs() < 1e-5);
        assert!((v.initial_fuel_kg() - 5.044445).abs() < 1e-5);
        assert!((v.main_thrust_n - 518.857142857).abs() < 1e-6);
        assert!((v.side_thrust_n - 43.238095238).abs() < 1e-6);
        assert!(WorldParams::default().validate().is_ok());
        assert!(v.validate().is_ok());
        assert_eq!(Preset::parse("physical").unwrap(), Preset::Physical);
        assert!(Preset::parse("box2d").unwrap_err().to_string().contains("thesis"));
    }
}
