//! The dimensional parameter set of a tethered satellite system (spec §1 defaults), from which
//! the nondimensional rigid models ([`crate::rigid`]) and the multibody model
//! ([`crate::multibody`]) are built.

use gnc::config::{InvalidField, check};
use serde::Deserialize;

/// Physical parameters of the system and its orbit, SI units.
///
/// Defaults: circular orbit at 400 km altitude, μ = 3.986004418e14 m³/s², R_E = 6378.137 km,
/// L_ref = 20 km, m1₀ = 5000 kg, m2 = 100 kg, massless tether (ρ = 0; the "with tether mass"
/// set is [`TetherParams::with_tether_mass`], ρ = 0.25 kg/km).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TetherParams {
    /// Gravitational parameter μ (m³/s², default 3.986004418e14).
    pub mu_m3_s2: f64,
    /// Earth radius R_E (m, default 6 378 137).
    pub earth_radius_m: f64,
    /// Altitude of the semi-major axis above R_E: a = R_E + altitude (m, default 400 000).
    pub altitude_m: f64,
    /// Orbit eccentricity e ∈ [0, 1) (default 0).
    pub eccentricity: f64,
    /// Reference tether length L_ref, Λ = l / L_ref (m, default 20 000).
    pub l_ref_m: f64,
    /// Mother mass before deployment m1₀ (kg, default 5000).
    pub mother_mass_kg: f64,
    /// Subsatellite mass m2 (kg, default 100).
    pub sub_mass_kg: f64,
    /// Tether linear density ρ (kg/m, default 0; 0.25 kg/km = 2.5e-4 kg/m with tether mass).
    pub tether_density_kg_per_m: f64,
}

impl Default for TetherParams {
    fn default() -> Self {
        Self {
            mu_m3_s2: 3.986_004_418e14,
            earth_radius_m: 6_378_137.0,
            altitude_m: 400e3,
            eccentricity: 0.0,
            l_ref_m: 20e3,
            mother_mass_kg: 5000.0,
            sub_mass_kg: 100.0,
            tether_density_kg_per_m: 0.0,
        }
    }
}

impl TetherParams {
    /// The default set with the tether's mass, ρ = 0.25 kg/km.
    pub fn with_tether_mass() -> Self {
        Self { tether_density_kg_per_m: 0.25e-3, ..Self::default() }
    }

    /// Check that the set is physical.
    ///
    /// # Errors
    /// [`InvalidField`] naming the first bad field: a non-positive μ, R_E, altitude, L_ref or
    /// mass, a negative density, e outside [0, 1), a perigee below the Earth's surface, or a
    /// mother too light to hold L_ref of tether (ρ L_ref ≥ m1₀).
    pub fn validate(&self) -> Result<(), InvalidField> {
        let pos = |v: f64| v > 0.0 && v.is_finite();
        check(pos(self.mu_m3_s2), "mu_m3_s2", self.mu_m3_s2, "a finite number > 0")?;
        check(pos(self.earth_radius_m), "earth_radius_m", self.earth_radius_m, "a finite number > 0")?;
        check(pos(self.altitude_m), "altitude_m", self.altitude_m, "a finite number > 0")?;
        check(
            (0.0..1.0).contains(&self.eccentricity),
            "eccentricity",
            self.eccentricity,
            "a number in [0, 1) (closed orbit)",
        )?;
        let rp = self.semi_major_axis_m() * (1.0 - self.eccentricity);
        check(
            rp > self.earth_radius_m,
            "eccentricity",
            self.eccentricity,
            "an orbit whose perigee lies above the Earth's surface",
        )?;
        check(pos(self.l_ref_m), "l_ref_m", self.l_ref_m, "a finite length > 0")?;
        check(pos(self.mother_mass_kg), "mother_mass_kg", self.mother_mass_kg, "a finite mass > 0")?;
        check(pos(self.sub_mass_kg), "sub_mass_kg", self.sub_mass_kg, "a finite mass > 0")?;
        let rho = self.tether_density_kg_per_m;
        check(rho >= 0.0 && rho.is_finite(), "tether_density_kg_per_m", rho, "a finite density >= 0")?;
        check(
            rho * self.l_ref_m < self.mother_mass_kg,
            "tether_density_kg_per_m",
            rho,
            "a density with rho * l_ref_m < mother_mass_kg (the mother holds the tether)",
        )
    }

    /// Semi-major axis a = R_E + altitude (m).
    pub fn semi_major_axis_m(&self) -> f64 {
        self.earth_radius_m + self.altitude_m
    }
    /// Semi-latus rectum p = a (1 − e²) (m).
    pub fn semi_latus_rectum_m(&self) -> f64 {
        self.semi_major_axis_m() * (1.0 - self.eccentricity * self.eccentricity)
    }
    /// Mean motion n = √(μ/a³) (rad/s).
    pub fn mean_motion_rad_s(&self) -> f64 {
        (self.mu_m3_s2 / self.semi_major_axis_m().powi(3)).sqrt()
    }
    /// n_p = √(μ/p³) (rad/s): ν̇ = n_p (1 + e cos ν)²; equals n on a circular orbit.
    pub fn rate_scale_rad_s(&self) -> f64 {
        (self.mu_m3_s2 / self.semi_latus_rectum_m().powi(3)).sqrt()
    }
    /// Total mass m = m1₀ + m2 (kg, constant: the tether comes out of the mother).
    pub fn total_mass_kg(&self) -> f64 {
        self.mother_mass_kg + self.sub_mass_kg
    }
    /// The massless-tether reduced mass m*_ref = m1₀ m2 / m (kg): the scale of the
    /// nondimensional tension and distributed forces.
    pub fn reduced_mass_ref_kg(&self) -> f64 {
        self.mother_mass_kg * self.sub_mass_kg / self.total_mass_kg()
    }
    /// Tension scale T = ũ · m*_ref L_ref n_p² (N per unit of nondimensional tension).
    pub fn tension_scale_n(&self) -> f64 {
        self.reduced_mass_ref_kg() * self.l_ref_m * self.rate_scale_rad_s().powi(2)
    }
    /// Orbital period 2π/n (s).
    pub fn period_s(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.mean_motion_rad_s()
    }
}
