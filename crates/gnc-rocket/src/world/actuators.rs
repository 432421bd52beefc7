//! The actuator laws of the two presets: what an action makes the engines do, and the fuel it
//! burns. Pure functions of the command and the parameters, so each law is tested on its own.

use crate::params::{Preset, VehicleParams};

/// Engine levels and forces for one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EngineOutput {
    /// Main engine level: thesis m ∈ {0} ∪ [0.3, 0.6]; physical the throttle ∈ [0, 1] scaled by
    /// 0.6 so that the two presets report the same level at full thrust.
    pub main_level: f64,
    /// Main engine force, N (before any thrust-noise factor).
    pub main_n: f64,
    /// Side level: thesis s ∈ {0} ∪ [0.5, 1]; physical |a| ∈ [0, 1].
    pub side_level: f64,
    /// Side direction: +1 pushes the body towards its own +x, −1 towards −x, 0 off.
    pub side_dir: f64,
    /// Side force magnitude, N.
    pub side_n: f64,
    /// Fuel this step burns, kg.
    pub burn_kg: f64,
}

/// The engines' response to `main` and `side` commands under `preset`, with `fuel_kg` left.
///
/// Thesis: m = 0.3·(1 + clip(a, 0, 1)) for a > 0, else 0; F = (main_thrust_n/0.6)·m; the side
/// fires only for |a| > dead zone, at s = clip(|a|, dead zone, 1), F = side_thrust_n·s; the burn
/// is burn_main·m/0.6 + burn_side·s whatever the fuel left (the original never cuts the engines).
/// Physical: F = main_thrust_n·clip(a, 0, 1), side F = side_thrust_n·clip(|a|, 0, 1), burn in
/// proportion, and nothing fires without fuel.
pub fn engine_output(preset: Preset, vp: &VehicleParams, main: f64, side: f64, fuel_kg: f64) -> EngineOutput {
    let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
    let (main, side) = (fin(main), fin(side));
    match preset {
        Preset::Thesis => {
            let m = if main > 0.0 { 0.3 * (1.0 + main.clamp(0.0, 1.0)) } else { 0.0 };
            let dz = vp.side_dead_zone;
            let (s, dir) =
                if side.abs() > dz { (side.abs().clamp(dz, 1.0), side.signum()) } else { (0.0, 0.0) };
            EngineOutput {
                main_level: m,
                main_n: vp.main_thrust_n / 0.6 * m,
                side_level: s,
                side_dir: dir,
                side_n: vp.side_thrust_n * s,
                burn_kg: vp.burn_main_kg_step * m / 0.6 + vp.burn_side_kg_step * s,
            }
        }
        Preset::Physical => {
            if fuel_kg <= 0.0 {
                return EngineOutput::default();
            }
            let a = main.clamp(0.0, 1.0);
            let s = side.abs().min(1.0);
            let burn = vp.burn_main_kg_step * a + vp.burn_side_kg_step * s;
            EngineOutput {
                main_level: 0.6 * a,
                main_n: vp.main_thrust_n * a,
                side_level: s,
                side_dir: if s > 0.0 { side.signum() } else { 0.0 },
                side_n: vp.side_thrust_n * s,
                burn_kg: burn.min(fuel_kg),
            }
        }
    }
}

/// The main command that asks `preset`'s engine for `force_n` (the inverse of
/// [`engine_output`] where one exists): thesis, a = F/(0.3·F₁/0.6) − 1 clamped to [0, 1], so a
/// force below the 259 N jump gets the jump (or nothing for F ≤ 0); physical, a = F/F₁.
pub fn main_command_for(preset: Preset, vp: &VehicleParams, force_n: f64) -> f64 {
    if !(force_n > 0.0) || vp.main_thrust_n <= 0.0 {
        return 0.0;
    }
    match preset {
        Preset::Thesis => (force_n / (0.5 * vp.main_thrust_n) - 1.0).clamp(1e-9, 1.0),
        Preset::Physical => (force_n / vp.main_thrust_n).min(1.0),
    }
}

/// The side command that asks for the signed side force `force_n` (thesis: forces inside the
/// dead zone cannot be had and give 0).
pub fn side_command_for(vp: &VehicleParams, force_n: f64) -> f64 {
    if !force_n.is_finite() || vp.side_thrust_n <= 0.0 {
        return 0.0;
    }
    (force_n / vp.side_thrust_n).clamp(-1.0, 1.0)
}

/// The thesis nozzle: its world angle is clip(θ + a, ±limit), set directly every step.
pub fn thesis_nozzle_angle(body_angle_rad: f64, a_nozzle_rad: f64, limit_rad: f64) -> f64 {
    let a = if a_nozzle_rad.is_finite() { a_nozzle_rad } else { 0.0 };
    (body_angle_rad + a).clamp(-limit_rad, limit_rad)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_main_engine_jumps_to_0_3_and_burns_by_level() {
        let vp = VehicleParams::default();
        let off = engine_output(Preset::Thesis, &vp, 0.0, 0.0, 5.0);
        assert_eq!(off, EngineOutput::default());
        let low = engine_output(Preset::Thesis, &vp, 1e-9, 0.0, 5.0);
        assert!((low.main_level - 0.3).abs() < 1e-8 && (low.main_n - 259.4286).abs() < 1e-3);
        let full = engine_output(Preset::Thesis, &vp, 1.0, 0.0, 0.0);
        assert!((full.main_n - 518.857142857).abs() < 1e-6, "works with no fuel");
        assert!((full.burn_kg - 0.009).abs() < 1e-15);
        let half = engine_output(Preset::Thesis, &vp, 0.5, 0.0, 5.0);
        assert!((half.burn_kg - 0.00675).abs() < 1e-15 && (half.main_n - 389.142857).abs() < 1e-5);
    }

    #[test]
    fn thesis_side_thrusters_have_a_dead_zone() {
        let vp = VehicleParams::default();
        assert_eq!(engine_output(Preset::Thesis, &vp, 0.0, 0.5, 5.0).side_n, 0.0);
        let s = engine_output(Preset::Thesis, &vp, 0.0, -0.6, 5.0);
        assert_eq!((s.side_level, s.side_dir), (0.6, -1.0));
        let full = engine_output(Preset::Thesis, &vp, 0.0, 3.0, 5.0);
        assert!((full.side_n - 43.238095).abs() < 1e-5 && (full.burn_kg - 0.0003).abs() < 1e-15);
    }

    #[test]
    fn physical_throttle_is_continuous_and_stops_without_fuel() {
        let vp = VehicleParams::default();
        let a = engine_output(Preset::Physical, &vp, 0.156, 0.2, 5.0);
        assert!((a.main_n - 0.156 * vp.main_thrust_n).abs() < 1e-9);
        assert!((a.side_n - 0.2 * vp.side_thrust_n).abs() < 1e-9);
        assert_eq!(engine_output(Preset::Physical, &vp, 1.0, 1.0, 0.0), EngineOutput::default());
        assert!((engine_output(Preset::Physical, &vp, 1.0, 0.0, 0.004).burn_kg - 0.004).abs() < 1e-15);
    }

    #[test]
    fn commands_for_forces_invert_the_laws() {
        let vp = VehicleParams::default();
        for p in [Preset::Thesis, Preset::Physical] {
            for f in [300.0, 389.142857, 518.857] {
                let a = main_command_for(p, &vp, f);
                assert!((engine_output(p, &vp, a, 0.0, 5.0).main_n - f).abs() < 1e-3, "{p:?} {f}");
            }
        }
        assert!(
            (engine_output(Preset::Thesis, &vp, main_command_for(Preset::Thesis, &vp, 100.0), 0.0, 5.0)
                .main_n
                - 259.4286)
                .abs()
                < 1e-3
        );
        assert_eq!(main_command_for(Preset::Thesis, &vp, 0.0), 0.0);
        let s = side_command_for(&vp, -30.0);
        assert!((engine_output(Preset::Thesis, &vp, 0.0, s, 5.0).side_n - 30.0).abs() < 1e-9);
    }

    #[test]
    fn thesis_nozzle_clip_is_in_the_world_frame() {
        let lim = 15f64.to_radians();
        assert_eq!(thesis_nozzle_angle(0.0, 0.5, lim), lim);
        // Beyond 15° of tilt the nozzle cannot follow the body.
        assert_eq!(thesis_nozzle_angle(0.4, 0.0, lim), lim);
        assert!((thesis_nozzle_angle(0.1, -0.05, lim) - 0.05).abs() < 1e-15);
    }
}
