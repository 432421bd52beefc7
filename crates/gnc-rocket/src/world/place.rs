//! Placing the vehicle: rigidly at a state, body by body from a recording, and the original's
//! lander-only adjustment of its reset protocol.

use super::{BodyState, RocketWorld, VehicleBodies, VehicleState, rotate, v2};
use rapier2d::prelude::*;

impl RocketWorld {
    /// The flight configuration in the body frame: for the body, legs [−x, +x] and nozzle, the
    /// position of each origin and the angle to the body, with the nozzle at angle `psi_rel`.
    fn flight_configuration(&self, psi_rel: f64) -> [([f64; 2], f64); 4] {
        let vp = &self.vp;
        let mut cfg = [([0.0, 0.0], 0.0); 4];
        for (i, s) in [-1.0f64, 1.0].into_iter().enumerate() {
            let alpha = s * (vp.leg_angle_min_rad - vp.joint_slop_rad) - s * vp.leg_reference_rad;
            let ra = rotate(alpha, [-s * vp.leg_anchor_x_m, vp.leg_anchor_z_m]);
            cfg[i + 1] = ([s * vp.leg_hinge_x_m - ra[0], vp.leg_hinge_z_m - ra[1]], alpha);
        }
        cfg[3] = (rotate(psi_rel, [0.0, -vp.nozzle_pivot_m]), psi_rel);
        cfg
    }

    /// Place the whole vehicle rigidly in its flight configuration: body origin at
    /// (`origin_x`, `origin_z`) at angle θ, nozzle at `psi_rel` to the body, every part moving
    /// with the rigid velocity field whose centre-of-mass velocity is (vx, vz) and whose angular
    /// velocity is ω. Forces, sleep clocks and contacts are cleared; the gimbal servo's set
    /// point is the nozzle angle.
    pub fn place_rigid(&mut self, origin: [f64; 2], theta: f64, v_com: [f64; 2], omega: f64, psi_rel: f64) {
        let cfg = self.flight_configuration(psi_rel);
        let hs = self.vehicle_handles();
        // Centre of mass of the configuration in the body frame.
        let mut m_tot = 0.0;
        let mut c = [0.0; 2];
        let mut coms = [[0.0; 2]; 4];
        for (k, (o, a)) in cfg.iter().enumerate() {
            let mp = self.bodies[hs[k]].mass_properties().local_mprops;
            let lc = rotate(*a, [f64::from(mp.local_com.x), f64::from(mp.local_com.y)]);
            coms[k] = [o[0] + lc[0], o[1] + lc[1]];
            let m = f64::from(mp.mass());
            m_tot += m;
            c[0] += m * coms[k][0];
            c[1] += m * coms[k][1];
        }
        c = [c[0] / m_tot, c[1] / m_tot];
        for (k, (o, a)) in cfg.iter().enumerate() {
            let ro = rotate(theta, *o);
            let r = rotate(theta, [coms[k][0] - c[0], coms[k][1] - c[1]]);
            let b = &mut self.bodies[hs[k]];
            b.set_position(Pose::new(v2(origin[0] + ro[0], origin[1] + ro[1]), (theta + a) as f32), true);
            b.set_linvel(v2(v_com[0] - omega * r[1], v_com[1] + omega * r[0]), true);
            b.set_angvel(omega as f32, true);
            b.reset_forces(true);
            b.reset_torques(true);
        }
        self.after_placement(psi_rel);
    }

    fn after_placement(&mut self, psi_rel: f64) {
        self.gimbal_ref_rad = psi_rel;
        self.gimbal_rate_ref = 0.0;
        // The thesis nozzle is held by a zero-speed motor, not a servo.
        if self.preset == crate::params::Preset::Physical {
            self.set_gimbal_servo();
        }
        self.sleep_s = [0.0; 4];
        self.resting_steps = 0;
        // Contacts as Box2D would see them at the placement; the zone decides the next step.
        (_, self.near) = self.read_contacts();
        self.contacts = Default::default();
    }

    /// Place the vehicle rigidly with its centre of mass at the state `s` (velocity of the centre
    /// of mass, body angle and rate) and the gimbal at φ (nozzle at −φ to the body). Use this to
    /// linearise and in tests, not to steer during an episode.
    pub fn set_vehicle_state(&mut self, s: &VehicleState, gimbal_rad: f64) {
        let lim = self.vp.gimbal_limit_rad;
        let psi_rel = -gimbal_rad.clamp(-lim, lim);
        // The centre of mass relative to the origin does not depend on where the vehicle is.
        self.place_rigid([0.0, 0.0], s.theta, [0.0, 0.0], 0.0, psi_rel);
        let c = self.vehicle_state();
        self.place_rigid([s.x - c.x, s.z - c.z], s.theta, [s.vx, s.vz], s.omega, psi_rel);
    }

    /// Set every vehicle body's pose and velocity (a recorded state, e.g. row 0 of a reference
    /// file). Non-finite states are ignored. Forces, sleep clocks and contacts are cleared.
    pub fn set_bodies_state(&mut self, s: &VehicleBodies) {
        let hs = self.vehicle_handles();
        let states = [s.body, s.legs[0], s.legs[1], s.nozzle];
        if !states.iter().all(BodyState::is_finite) {
            return;
        }
        for (h, st) in hs.into_iter().zip(states) {
            let b = &mut self.bodies[h];
            b.set_position(Pose::new(v2(st.x, st.z), st.angle as f32), true);
            b.set_linvel(v2(st.vx, st.vz), true);
            b.set_angvel(st.omega as f32, true);
            b.reset_forces(true);
            b.reset_torques(true);
        }
        self.after_placement(s.nozzle.angle - s.body.angle);
    }

    /// The original's `adjust_dynamics`: give the body alone (not the legs or the nozzle) the
    /// velocity (vx, vz), angle θ (turning it about its origin) and rate ω, each only when it is
    /// non-zero (the original skips zero values). The next step's joints pull the legs and the
    /// nozzle along and share the momentum, as the original's do (row 0 of its reference files
    /// is reproduced to 0.011 m/s).
    pub fn adjust_body_only(&mut self, vx: f64, vz: f64, theta: f64, omega: f64) {
        let hb = self.h.body;
        if theta != 0.0 && theta.is_finite() {
            let o = self.body_pose();
            let d = theta - o.angle;
            let b = &mut self.bodies[hb];
            b.set_position(Pose::new(v2(o.x, o.z), (o.angle + d) as f32), true);
        }
        let b = &mut self.bodies[hb];
        let v = b.linvel();
        let nv = [
            if vx != 0.0 && vx.is_finite() { vx } else { f64::from(v.x) },
            if vz != 0.0 && vz.is_finite() { vz } else { f64::from(v.y) },
        ];
        b.set_linvel(v2(nv[0], nv[1]), true);
        if omega != 0.0 && omega.is_finite() {
            b.set_angvel(omega as f32, true);
        }
    }

    /// One world step with no engine force, no fuel burnt and no nozzle setting (the original's
    /// extra step after `adjust_dynamics`).
    pub fn step_passive(&mut self) {
        for h in self.vehicle_handles() {
            let b = &mut self.bodies[h];
            b.reset_forces(false);
            b.reset_torques(false);
        }
        self.physics_step();
        self.last = Default::default();
    }
}
