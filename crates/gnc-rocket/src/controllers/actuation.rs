//! From the design model's physical input u = [F_E N, F_S N, φ rad] to the environment's action
//! [main, side, nozzle rad], and the input bounds a controller must respect, per preset.
//!
//! * thesis: the main engine gives 0 or [F₁/2, F₁] (the level jumps to 0.3 just above a = 0), so
//!   in flight F_E ∈ [F₁/2, F₁]; the side thrusters give 0 or [dz·F_S1, F_S1] (dead zone dz):
//!   a request inside the dead zone is rounded to 0 or to the smallest thrust, whichever is
//!   nearer; the nozzle's world angle is clip(θ + a, ±15°) with a = −φ, so φ ∈ [θ − 15°, θ + 15°].
//! * physical: F_E ∈ [0, F₁] and F_S ∈ [−F_S1, F_S1] continuous, φ ∈ ±gimbal limit relative to
//!   the body (the servo's rate limit is left to feedback).

use crate::params::{Preset, VehicleParams};
use crate::world::actuators::{main_command_for, side_command_for};

/// The actuator map of one preset (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Actuators {
    /// The preset whose laws apply.
    pub preset: Preset,
    /// The vehicle's actuator parameters.
    pub vehicle: VehicleParams,
}

impl Actuators {
    /// The map for `preset` and the vehicle `vp`.
    pub fn new(preset: Preset, vp: &VehicleParams) -> Self {
        Self { preset, vehicle: vp.clone() }
    }

    /// Full main thrust F₁, N.
    pub fn main_full_n(&self) -> f64 {
        self.vehicle.main_thrust_n
    }

    /// Full side thrust, N.
    pub fn side_full_n(&self) -> f64 {
        self.vehicle.side_thrust_n
    }

    /// Bounds (lower, upper) of u = [F_E, F_S, φ] in flight at body angle `theta_rad`.
    pub fn bounds(&self, theta_rad: f64) -> ([f64; 3], [f64; 3]) {
        let (f1, fs, lim) = (self.main_full_n(), self.side_full_n(), self.vehicle.gimbal_limit_rad);
        match self.preset {
            Preset::Thesis => {
                // The world clip keeps the nozzle within ±lim of the vertical; with a tilt
                // beyond the limit the interval stays 2·lim wide on the reachable side.
                let th = theta_rad.clamp(-2.0 * lim, 2.0 * lim);
                ([0.5 * f1, -fs, th - lim], [f1, fs, th + lim])
            }
            Preset::Physical => ([0.0, -fs, -lim], [f1, fs, lim]),
        }
    }

    /// The environment action that asks for `u` = [F_E, F_S, φ] (clamped to what the engines
    /// can give; see the module docs for the thesis's dead zone).
    pub fn action(&self, u: &[f64; 3]) -> [f64; 3] {
        let vp = &self.vehicle;
        let side = match self.preset {
            Preset::Thesis => {
                let min = vp.side_dead_zone * vp.side_thrust_n;
                if u[1].abs() < 0.5 * min {
                    0.0
                } else {
                    // Just outside the dead zone, so the thruster fires at its smallest level.
                    let f = u[1].abs().max(min * (1.0 + 1e-9));
                    side_command_for(vp, f.copysign(u[1]))
                }
            }
            Preset::Physical => side_command_for(vp, u[1]),
        };
        // φ deflects the thrust towards body +x: the nozzle turns by −φ.
        [main_command_for(self.preset, vp, u[0]), side, -u[2]]
    }

    /// The input the engines really produce for `u` at body angle `theta_rad` (after the
    /// thrust jump, the dead zone and the nozzle clip): what a controller with memory of its
    /// last input should remember.
    pub fn applied(&self, u: &[f64; 3], theta_rad: f64) -> [f64; 3] {
        let a = self.action(u);
        let vp = &self.vehicle;
        let out = crate::world::actuators::engine_output(self.preset, vp, a[0], a[1], 1.0);
        let phi = match self.preset {
            Preset::Thesis => {
                let psi = crate::world::actuators::thesis_nozzle_angle(theta_rad, a[2], vp.gimbal_limit_rad);
                theta_rad - psi
            }
            Preset::Physical => u[2].clamp(-vp.gimbal_limit_rad, vp.gimbal_limit_rad),
        };
        [out.main_n, out.side_dir * out.side_n, phi]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_map_rounds_the_dead_zone_and_clips_in_the_world_frame() {
        let act = Actuators::new(Preset::Thesis, &VehicleParams::default());
        let fs = act.side_full_n();
        // Inside the dead zone: nearer to 0 → off; nearer to the smallest thrust → on at 0.5.
        assert_eq!(act.applied(&[300.0, 0.2 * fs, 0.0], 0.0)[1], 0.0);
        assert!((act.applied(&[300.0, -0.3 * fs, 0.0], 0.0)[1] + 0.5 * fs).abs() < 1e-6);
        assert!((act.applied(&[300.0, 0.8 * fs, 0.0], 0.0)[1] - 0.8 * fs).abs() < 1e-6);
        // Below the jump the engine gives F₁/2.
        assert!((act.applied(&[100.0, 0.0, 0.0], 0.0)[0] - 0.5 * act.main_full_n()).abs() < 1e-3);
        // φ within [θ − 15°, θ + 15°] is applied as asked; beyond, the world clip holds.
        let lim = 15f64.to_radians();
        let th = 0.1;
        assert!((act.applied(&[300.0, 0.0, 0.2], th)[2] - 0.2).abs() < 1e-12);
        assert!((act.applied(&[300.0, 0.0, -0.3], th)[2] - (th - lim)).abs() < 1e-12);
        let (lo, hi) = act.bounds(th);
        assert!((lo[2] - (th - lim)).abs() < 1e-15 && (hi[2] - (th + lim)).abs() < 1e-15);
    }

    #[test]
    fn physical_map_is_continuous() {
        let act = Actuators::new(Preset::Physical, &VehicleParams::default());
        let u = [250.0, -7.0, 0.05];
        let got = act.applied(&u, 0.3);
        for i in 0..3 {
            assert!((got[i] - u[i]).abs() < 1e-9, "{i}: {got:?}");
        }
    }
}
