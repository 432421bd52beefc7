//! Parameters of the world and the vehicle (defaults = the thesis configuration, spec §1).
//!
//! All lengths in metres, masses in kilograms, forces in newtons, angles in radians, times in
//! seconds. The scaled (1:30) Falcon 9 first stage of the thesis: a 25.2 kg body, two 1.89 kg legs
//! and a 1.58 kg gimballed nozzle (30.6 kg), a 519 N main engine and 43 N cold-gas side thrusters.

use gnc::config::{InvalidField, check};
use serde::{Deserialize, Serialize};

/// The world, the barge and the sea.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldParams {
    /// World width W, m (default 33).
    pub width_m: f64,
    /// World height H, m (default 26).
    pub height_m: f64,
    /// Gravitational acceleration, m/s² (default 9.81).
    pub gravity_m_s2: f64,
    /// Physics and control step, s (default 1/60).
    pub dt_s: f64,
    /// Rapier solver substeps per step (default 4, rapier's default).
    pub solver_substeps: usize,
    /// Barge deck left end as a fraction of W (default 0.35).
    pub deck_left_frac: f64,
    /// Barge deck right end as a fraction of W (default 0.65).
    pub deck_right_frac: f64,
    /// Barge deck height above the world floor, m (default 5.2 = 1.6·H/8).
    pub deck_height_m: f64,
    /// Sea surface height, m (default 3.25 = H/8); the barge hull reaches down to it.
    pub sea_level_m: f64,
    /// Friction coefficient of the deck (default 2).
    pub deck_friction: f64,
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
            solver_substeps: 4,
            deck_left_frac: 0.35,
            deck_right_frac: 0.65,
            deck_height_m: 5.2,
            sea_level_m: 3.25,
            deck_friction: 2.0,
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
        check(pos(self.width_m), "width_m", self.width_m, "a number > 0")?;
        check(pos(self.height_m), "height_m", self.height_m, "a number > 0")?;
        check(
            self.gravity_m_s2.is_finite() && self.gravity_m_s2 >= 0.0,
            "gravity_m_s2",
            self.gravity_m_s2,
            "a number >= 0",
        )?;
        check(pos(self.dt_s) && self.dt_s <= 0.1, "dt_s", self.dt_s, "a number in (0, 0.1]")?;
        check(
            (1..=64).contains(&self.solver_substeps),
            "solver_substeps",
            self.solver_substeps,
            "an integer in [1, 64]",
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
        check(
            self.sea_level_m.is_finite() && self.sea_level_m > 0.0,
            "sea_level_m",
            self.sea_level_m,
            "a number > 0",
        )?;
        check(
            self.deck_height_m.is_finite()
                && self.deck_height_m > self.sea_level_m
                && self.deck_height_m < self.height_m,
            "deck_height_m",
            self.deck_height_m,
            "a number in (sea_level_m, height_m)",
        )?;
        check(
            self.deck_friction.is_finite() && self.deck_friction >= 0.0,
            "deck_friction",
            self.deck_friction,
            "a number >= 0",
        )?;
        check(
            self.pad_fraction.is_finite() && self.pad_fraction > 0.0 && self.pad_fraction <= 1.0,
            "pad_fraction",
            self.pad_fraction,
            "a number in (0, 1]",
        )
    }
}

/// The vehicle: body, legs, nozzle, engines and fuel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Body width, m (default 0.667).
    pub body_width_m: f64,
    /// Body height, m (default 7.567); the body's origin is its bottom centre.
    pub body_height_m: f64,
    /// Areal density of every part (body with full tanks, legs, nozzle), kg/m² (default 5).
    pub density_kg_m2: f64,
    /// Initial fuel as a fraction of the body's initial mass (default 0.2, as the thesis code).
    pub fuel_fraction: f64,
    /// Leg width, m (default 0.2).
    pub leg_width_m: f64,
    /// Leg length, m (default 1.89).
    pub leg_length_m: f64,
    /// Height of the leg hinges above the body's base, m (default 0.2); hinges at x = ±body_width/2.
    pub leg_hinge_height_m: f64,
    /// Inner limit of the leg angle from the body axis, rad (default 40°): the rest position.
    pub leg_angle_min_rad: f64,
    /// Outer limit of the leg angle from the body axis, rad (default 45°): the hard stop.
    pub leg_angle_max_rad: f64,
    /// Leg spring target angle, rad (default 35°, inside the inner limit: a preload that holds
    /// the leg on its inner stop in flight).
    pub leg_spring_target_rad: f64,
    /// Leg spring stiffness, N·m/rad (default 400).
    pub leg_spring_stiffness_nm_rad: f64,
    /// Leg spring damping (the legs' shock absorbers), N·m·s/rad (default 150).
    pub leg_spring_damping_nms_rad: f64,
    /// Maximum leg motor torque, N·m (default 113).
    pub leg_max_torque_nm: f64,
    /// Nozzle width, m (default 0.333).
    pub nozzle_width_m: f64,
    /// Nozzle length, m (default 0.946); the pivot is its top end, at the base centre.
    pub nozzle_length_m: f64,
    /// Gimbal limit |φ|, rad (default 15°).
    pub gimbal_limit_rad: f64,
    /// Gimbal rate limit, rad/s (default 3): the servo's reference moves at most this fast.
    pub gimbal_rate_rad_s: f64,
    /// Gimbal servo stiffness, N·m/rad (default 450).
    pub gimbal_stiffness_nm_rad: f64,
    /// Gimbal servo damping, N·m·s/rad (default 30).
    pub gimbal_damping_nms_rad: f64,
    /// Maximum gimbal servo torque, N·m (default 500).
    pub gimbal_max_torque_nm: f64,
    /// Main engine full thrust, N (default 519).
    pub main_thrust_n: f64,
    /// Side thruster full thrust, N (default 43).
    pub side_thrust_n: f64,
    /// Height of the side thrusters above the base, m (default 7.4).
    pub side_thruster_height_m: f64,
    /// Lateral offset of the side thrusters from the axis, m (default 0.333).
    pub side_thruster_offset_m: f64,
    /// Fuel burnt per step at full main throttle and no side thrust, kg (default 0.009·50/30).
    /// Burn per step = `burn_main_kg_step`·throttle_main + `burn_side_kg_step`·|throttle_side|.
    pub burn_main_kg_step: f64,
    /// Fuel burnt per step at full side throttle, kg (default 0.009/30).
    pub burn_side_kg_step: f64,
    /// Body friction coefficient (default 0.5).
    pub body_friction: f64,
    /// Leg friction coefficient (default 1).
    pub leg_friction: f64,
}

impl Default for VehicleParams {
    fn default() -> Self {
        Self {
            body_width_m: 0.667,
            body_height_m: 7.567,
            density_kg_m2: 5.0,
            fuel_fraction: 0.2,
            leg_width_m: 0.2,
            leg_length_m: 1.89,
            leg_hinge_height_m: 0.2,
            leg_angle_min_rad: 40f64.to_radians(),
            leg_angle_max_rad: 45f64.to_radians(),
            leg_spring_target_rad: 40f64.to_radians(),
            leg_spring_stiffness_nm_rad: 400.0,
            leg_spring_damping_nms_rad: 150.0,
            leg_max_torque_nm: 113.0,
            nozzle_width_m: 0.333,
            nozzle_length_m: 0.946,
            gimbal_limit_rad: 15f64.to_radians(),
            gimbal_rate_rad_s: 3.0,
            gimbal_stiffness_nm_rad: 450.0,
            gimbal_damping_nms_rad: 30.0,
            gimbal_max_torque_nm: 500.0,
            main_thrust_n: 519.0,
            side_thrust_n: 43.0,
            side_thruster_height_m: 7.4,
            side_thruster_offset_m: 0.333,
            burn_main_kg_step: 0.009 * 50.0 / 30.0,
            burn_side_kg_step: 0.009 / 30.0,
            body_friction: 0.5,
            leg_friction: 1.0,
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
            ("gimbal_max_torque_nm", self.gimbal_max_torque_nm),
            ("leg_max_torque_nm", self.leg_max_torque_nm),
        ] {
            check(pos(v), k, v, "a number > 0")?;
        }
        for (k, v) in [
            ("leg_hinge_height_m", self.leg_hinge_height_m),
            ("leg_spring_stiffness_nm_rad", self.leg_spring_stiffness_nm_rad),
            ("leg_spring_damping_nms_rad", self.leg_spring_damping_nms_rad),
            ("gimbal_damping_nms_rad", self.gimbal_damping_nms_rad),
            ("main_thrust_n", self.main_thrust_n),
            ("side_thrust_n", self.side_thrust_n),
            ("side_thruster_offset_m", self.side_thruster_offset_m),
            ("burn_main_kg_step", self.burn_main_kg_step),
            ("burn_side_kg_step", self.burn_side_kg_step),
            ("body_friction", self.body_friction),
            ("leg_friction", self.leg_friction),
        ] {
            check(nonneg(v), k, v, "a number >= 0")?;
        }
        check(
            self.fuel_fraction.is_finite() && (0.0..1.0).contains(&self.fuel_fraction),
            "fuel_fraction",
            self.fuel_fraction,
            "a number in [0, 1)",
        )?;
        check(
            self.leg_angle_min_rad.is_finite() && self.leg_angle_min_rad > 0.0,
            "leg_angle_min_rad",
            self.leg_angle_min_rad,
            "a number in (0, leg_angle_max_rad)",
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
            self.leg_spring_target_rad.is_finite() && self.leg_spring_target_rad.abs() < 1.5,
            "leg_spring_target_rad",
            self.leg_spring_target_rad,
            "a finite angle below 1.5 rad",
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
            self.side_thruster_height_m.is_finite()
                && self.side_thruster_height_m >= 0.0
                && self.side_thruster_height_m <= self.body_height_m,
            "side_thruster_height_m",
            self.side_thruster_height_m,
            "a number in [0, body_height_m]",
        )?;
        check(
            self.leg_hinge_height_m <= self.body_height_m,
            "leg_hinge_height_m",
            self.leg_hinge_height_m,
            "a number in [0, body_height_m]",
        )
    }
}
