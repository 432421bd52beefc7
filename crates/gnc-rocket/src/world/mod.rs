//! The physical world on rapier2d: body, legs, gimballed nozzle, engines, fuel, barge and sea.
//!
//! The vehicle is four rigid bodies with the original simulator's geometry and masses: the body
//! (a 0.667 × 7.567 m box whose origin is its bottom centre), two legs on revolute joints at
//! body-local (±0.3, 0) with 40°–45° limits and an inward motor of 0.3 rad/s capped at
//! 113.5 N·m (in flight the motor holds them on the inner stop, on touchdown they spread), and
//! the nozzle on a revolute joint at the body origin, hanging 0.2 m below it. The main engine's
//! force acts on the nozzle, on its axis 4/30 m beyond its origin, so its line of action passes
//! through the pivot; the side thrusters push along the body's x axis 7.4 m up it. The deck is a
//! slab whose top is the original's deck edge; the sea floor is the original's terrain.
//!
//! The two [`Preset`]s differ in the actuators ([`actuators`]), the fuel's effect on the mass and
//! the point where disturbances act; the geometry is one.
//!
//! Conventions: x to the right, z up (rapier's y), angles counter-clockwise positive (rapier's).
//! The nozzle angle ψ is counter-clockwise (the thrust points along (−sin ψ, cos ψ)); the design
//! model's gimbal φ = −(ψ − θ) deflects the thrust towards body +x.
//!
//! Integration: one rapier substep per 1/60 s step by default, semi-implicit Euler as Box2D's,
//! so positions after a step are x + dt·v⁺ exactly as the original reports them; rapier2d runs
//! in f32 as Box2D does.

pub mod actuators;
mod build;
mod place;

use crate::params::{Preset, VehicleParams, WorldParams};
use actuators::{engine_output, thesis_nozzle_angle};
use rapier2d::prelude::*;

/// A 2D rigid pose: position (m) and angle (rad, counter-clockwise).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose2d {
    /// x, m.
    pub x: f64,
    /// z (up), m.
    pub z: f64,
    /// Angle, rad.
    pub angle: f64,
}

/// The barge's configuration: horizontal position of the deck centre and the heights of the two
/// deck edges (unequal heights tilt the deck).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BargeState {
    /// Deck centre x, m.
    pub centre_x_m: f64,
    /// Height of the deck's left edge, m.
    pub left_height_m: f64,
    /// Height of the deck's right edge, m.
    pub right_height_m: f64,
}

impl BargeState {
    /// The level barge of `w`.
    pub fn level(w: &WorldParams) -> Self {
        Self {
            centre_x_m: w.deck_centre_x_m(),
            left_height_m: w.deck_height_m,
            right_height_m: w.deck_height_m,
        }
    }
    /// Deck centre height, m.
    pub fn centre_height_m(&self) -> f64 {
        0.5 * (self.left_height_m + self.right_height_m)
    }
    /// Deck angle for a deck of width `deck_w`, rad.
    pub fn angle_rad(&self, deck_w: f64) -> f64 {
        (self.right_height_m - self.left_height_m).atan2(deck_w)
    }
    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        self.centre_x_m.is_finite() && self.left_height_m.is_finite() && self.right_height_m.is_finite()
    }
}

/// What the actuators are asked to do during one step (the environment has checked it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuation {
    /// Main engine command a ∈ [0, 1] (clamped; see [`actuators::engine_output`]).
    pub main: f64,
    /// Side thruster command ∈ [−1, 1] (signed; clamped).
    pub side: f64,
    /// Nozzle command, rad, counter-clockwise: thesis, the nozzle's world angle is
    /// clip(θ + this, ±15°); physical, the servo's target angle to the body (clamped to ±15°,
    /// reached at the rate limit).
    pub nozzle_rad: f64,
    /// Multiplier on the main engine's force (thrust noise; 1 = nominal; clamped to ≥ 0).
    pub main_thrust_factor: f64,
    /// External force, N (x, z): thesis at the body's own centre of mass, physical at the
    /// vehicle's.
    pub external_force_n: [f64; 2],
}

impl Actuation {
    /// Engines off, nozzle straight, no external force.
    pub fn off() -> Self {
        Self { main_thrust_factor: 1.0, ..Self::default() }
    }
}

/// What the engines did in the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThrustReport {
    /// Main engine force magnitude, N.
    pub main_n: f64,
    /// Side thruster force (signed, body +x positive), N.
    pub side_n: f64,
    /// Main engine level (thesis m ∈ {0} ∪ [0.3, 0.6]).
    pub main_level: f64,
    /// Side level, signed by direction (thesis ±[0.5, 1]).
    pub side_level: f64,
    /// World angle the nozzle was set to (thesis) or reached (physical) for the step, rad.
    pub nozzle_angle_rad: f64,
    /// Fuel burnt during the step, kg.
    pub fuel_burnt_kg: f64,
}

/// Contact flags after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Contacts {
    /// The −x leg touches the barge or the sea floor (the original's `legs[1]`).
    pub left_leg: bool,
    /// The +x leg touches the barge or the sea floor (the original's `legs[0]`).
    pub right_leg: bool,
    /// The body touches the barge or the sea floor (the original's game over).
    pub body: bool,
    /// The nozzle touches the barge or the sea floor.
    pub nozzle: bool,
    /// Any part touches the sea floor.
    pub sea: bool,
}

/// Rigid-body state of the whole vehicle: its centre of mass (body, legs and nozzle together)
/// and the body's attitude, in world coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VehicleState {
    /// Centre of mass x, m.
    pub x: f64,
    /// Centre of mass z, m.
    pub z: f64,
    /// Centre-of-mass velocity x, m/s.
    pub vx: f64,
    /// Centre-of-mass velocity z, m/s.
    pub vz: f64,
    /// Body angle θ, rad (counter-clockwise, 0 = upright).
    pub theta: f64,
    /// Body angular velocity, rad/s.
    pub omega: f64,
}

impl VehicleState {
    /// As the 6-vector [x, z, ẋ, ż, θ, θ̇].
    pub fn to_array(&self) -> [f64; 6] {
        [self.x, self.z, self.vx, self.vz, self.theta, self.omega]
    }
    /// From the 6-vector [x, z, ẋ, ż, θ, θ̇].
    pub fn from_array(a: [f64; 6]) -> Self {
        Self { x: a[0], z: a[1], vx: a[2], vz: a[3], theta: a[4], omega: a[5] }
    }
}

/// One rigid body's state: the pose of its origin and the velocity of its centre of mass (the
/// quantities Box2D's `position`, `angle`, `linearVelocity` and `angularVelocity` report).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyState {
    /// Origin x, m.
    pub x: f64,
    /// Origin z, m.
    pub z: f64,
    /// Angle, rad.
    pub angle: f64,
    /// Centre-of-mass velocity x, m/s.
    pub vx: f64,
    /// Centre-of-mass velocity z, m/s.
    pub vz: f64,
    /// Angular velocity, rad/s.
    pub omega: f64,
}

impl BodyState {
    /// True when every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.x, self.z, self.angle, self.vx, self.vz, self.omega].iter().all(|v| v.is_finite())
    }
}

/// The full rigid-body state of the four vehicle bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VehicleBodies {
    /// The body (origin at its bottom centre).
    pub body: BodyState,
    /// The legs [−x, +x] (origins at their box centres).
    pub legs: [BodyState; 2],
    /// The nozzle (origin at its bottom centre).
    pub nozzle: BodyState,
}

/// Mass properties of the whole vehicle read from the rapier bodies, in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VehicleMass {
    /// Total mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the body frame (x lateral, z along the axis from the base), m.
    pub com_body: [f64; 2],
    /// Moment of inertia about the centre of mass, kg·m².
    pub inertia_kgm2: f64,
    /// Mass of the body alone (structure + fuel), kg.
    pub body_mass_kg: f64,
    /// Centre of mass of the body alone in the body frame, m.
    pub body_com_body: [f64; 2],
}

#[derive(Clone, Copy, Debug)]
struct Handles {
    body: RigidBodyHandle,
    /// [−x, +x].
    legs: [RigidBodyHandle; 2],
    nozzle: RigidBodyHandle,
    barge: RigidBodyHandle,
    nozzle_joint: ImpulseJointHandle,
}

/// The rapier world of one landing episode. Owns every rapier set; `Clone` gives an independent
/// copy (used to linearise by finite differences through the physics).
pub struct RocketWorld {
    wp: WorldParams,
    vp: VehicleParams,
    preset: Preset,
    gravity: Vector,
    ip: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad: DefaultBroadPhase,
    narrow: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    joints: ImpulseJointSet,
    multibody: MultibodyJointSet,
    soft: SoftBodySet,
    ccd: CCDSolver,
    h: Handles,
    fuel_kg: f64,
    fuel0_kg: f64,
    body_mass_kg: f64,
    /// The body's inertia about its origin at full tanks (kept as fuel burns in the thesis preset).
    inertia_origin0: f64,
    time_s: f64,
    gimbal_ref_rad: f64,
    gimbal_rate_ref: f64,
    barge: BargeState,
    last: ThrustReport,
    contacts: Contacts,
    /// Box2D's per-body sleep clocks (f32, as Box2D accumulates them), s.
    sleep_s: [f32; 4],
    /// A part was within the contact zone after the last step (the next one iterates more).
    near: bool,
    resting_steps: u32,
}

impl Clone for RocketWorld {
    fn clone(&self) -> Self {
        Self {
            wp: self.wp.clone(),
            vp: self.vp.clone(),
            preset: self.preset,
            gravity: self.gravity,
            ip: self.ip,
            pipeline: PhysicsPipeline::new(),
            islands: self.islands.clone(),
            broad: self.broad.clone(),
            narrow: self.narrow.clone(),
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            joints: self.joints.clone(),
            multibody: self.multibody.clone(),
            soft: self.soft.clone(),
            ccd: CCDSolver::new(),
            h: self.h,
            fuel_kg: self.fuel_kg,
            fuel0_kg: self.fuel0_kg,
            body_mass_kg: self.body_mass_kg,
            inertia_origin0: self.inertia_origin0,
            time_s: self.time_s,
            gimbal_ref_rad: self.gimbal_ref_rad,
            gimbal_rate_ref: self.gimbal_rate_ref,
            barge: self.barge,
            last: self.last,
            contacts: self.contacts,
            sleep_s: self.sleep_s,
            near: self.near,
            resting_steps: self.resting_steps,
        }
    }
}

/// A point relative to the deck and the sea floor (see `RocketWorld::clearance`).
#[derive(Clone, Copy, Debug)]
struct Clearance {
    /// Along the deck from its centre and height above its surface, m.
    deck: [f64; 2],
    /// Height above the sea floor, m.
    sea_m: f64,
}

impl Clearance {
    /// True when the point is within `d` above the deck surface, over the deck widened by `d`
    /// each side and not below the slab (of thickness `thickness`) by more than `d`.
    fn deck_within(&self, d: f64, half_width: f64, thickness: f64) -> bool {
        let u = self.deck;
        u[0].abs() <= half_width + d && u[1] >= -(thickness + d) && u[1] <= d
    }
}

pub(crate) fn v2(x: f64, z: f64) -> Vector {
    Vector::new(x as f32, z as f32)
}

/// Rotate body-frame (x, z) by angle `a`.
pub(crate) fn rotate(a: f64, p: [f64; 2]) -> [f64; 2] {
    let (s, c) = a.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

/// Box2D's sleep tolerances (b2_linearSleepTolerance, b2_angularSleepTolerance, b2_timeToSleep).
const SLEEP_LIN_M_S: f32 = 0.01;
const SLEEP_ANG_RAD_S: f32 = 2.0 * std::f32::consts::PI / 180.0;
const TIME_TO_SLEEP_S: f32 = 0.5;

impl RocketWorld {
    /// World parameters.
    pub fn world_params(&self) -> &WorldParams {
        &self.wp
    }
    /// Vehicle parameters.
    pub fn vehicle_params(&self) -> &VehicleParams {
        &self.vp
    }
    /// The behaviour preset.
    pub fn preset(&self) -> Preset {
        self.preset
    }
    /// Simulated time since construction, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }
    /// Fuel left, kg.
    pub fn fuel_kg(&self) -> f64 {
        self.fuel_kg
    }
    /// Fuel at full tanks, kg.
    pub fn initial_fuel_kg(&self) -> f64 {
        self.fuel0_kg
    }
    /// Mass of the body (structure and fuel), kg. In the thesis preset it keeps falling at zero
    /// fuel, as the original's did.
    pub fn body_mass_kg(&self) -> f64 {
        self.body_mass_kg
    }
    /// Forces produced in the last step.
    pub fn last_thrust(&self) -> ThrustReport {
        self.last
    }
    /// Contacts after the last step.
    pub fn contacts(&self) -> Contacts {
        self.contacts
    }
    /// The barge's current configuration.
    pub fn barge(&self) -> BargeState {
        self.barge
    }
    /// Current gimbal servo set point (physical preset), nozzle angle to the body, rad.
    pub fn gimbal_reference_rad(&self) -> f64 {
        self.gimbal_ref_rad
    }
    /// Solver iterations per substep that the last step used: (PGS iterations with the
    /// position bias, bias-free stabilisation iterations). A load-independent measure of the
    /// solver's effort (each iteration visits every joint and contact once).
    pub fn last_solver_iterations(&self) -> (usize, usize) {
        (self.ip.num_internal_pgs_iterations, self.ip.num_internal_stabilization_iterations)
    }
    /// True when every vehicle body has been still (|v| ≤ 0.01 m/s, |ω| ≤ 2°/s) for 0.5 s:
    /// Box2D's sleep rule, which ends a thesis episode.
    pub fn asleep(&self) -> bool {
        self.sleep_s.iter().all(|&t| t >= TIME_TO_SLEEP_S)
    }

    /// Set the fuel left (clamped to [0, full]); the body's mass follows (structure + fuel).
    pub fn set_fuel_kg(&mut self, fuel_kg: f64) {
        if fuel_kg.is_finite() {
            self.fuel_kg = fuel_kg.clamp(0.0, self.fuel0_kg);
            let structure = self.vp.body_mass_kg() - self.fuel0_kg;
            self.set_body_mass(structure + self.fuel_kg);
        }
    }

    /// Set the fuel left and the body's mass independently (a recorded state of the original,
    /// whose mass keeps falling at zero fuel). Non-finite or non-positive values are ignored.
    pub fn set_fuel_and_body_mass(&mut self, fuel_kg: f64, body_mass_kg: f64) {
        if fuel_kg.is_finite() && fuel_kg >= 0.0 {
            self.fuel_kg = fuel_kg;
        }
        if body_mass_kg.is_finite() && body_mass_kg > 0.0 {
            self.set_body_mass(body_mass_kg);
        }
    }

    /// The body's mass properties for a mass `m`: centre of mass at the box centre; central
    /// inertia I₀ − m c² (thesis: the inertia about the origin is kept, as pybox2d's mass setter
    /// does) or I_c0·m/m₀ (physical: the fuel spread through the body).
    fn set_body_mass(&mut self, m: f64) {
        self.body_mass_kg = m;
        let c = 0.5 * self.vp.body_height_m;
        let m0 = self.vp.body_mass_kg();
        let inertia = match self.preset {
            Preset::Thesis => self.inertia_origin0 - m * c * c,
            Preset::Physical => (self.inertia_origin0 - m0 * c * c) * m / m0,
        };
        let props = MassProperties::new(v2(0.0, c), m as f32, inertia.max(1e-6) as f32);
        let colliders = &self.colliders;
        let b = &mut self.bodies[self.h.body];
        b.set_additional_mass_properties(props, true);
        b.recompute_mass_properties_from_colliders(colliders);
    }

    fn pose_of(&self, h: RigidBodyHandle) -> Pose2d {
        let b = &self.bodies[h];
        let t = b.translation();
        Pose2d { x: f64::from(t.x), z: f64::from(t.y), angle: f64::from(b.rotation().angle()) }
    }

    fn body_state_of(&self, h: RigidBodyHandle) -> BodyState {
        let p = self.pose_of(h);
        let b = &self.bodies[h];
        let v = b.linvel();
        BodyState {
            x: p.x,
            z: p.z,
            angle: p.angle,
            vx: f64::from(v.x),
            vz: f64::from(v.y),
            omega: f64::from(b.angvel()),
        }
    }

    /// Pose of the body (origin at its bottom centre).
    pub fn body_pose(&self) -> Pose2d {
        self.pose_of(self.h.body)
    }
    /// Poses of the legs [−x, +x] (origin at each leg's box centre).
    pub fn leg_poses(&self) -> [Pose2d; 2] {
        [self.pose_of(self.h.legs[0]), self.pose_of(self.h.legs[1])]
    }
    /// Pose of the nozzle (origin at its bottom centre).
    pub fn nozzle_pose(&self) -> Pose2d {
        self.pose_of(self.h.nozzle)
    }
    /// Pose of the barge (origin at the deck centre, on the deck surface).
    pub fn barge_pose(&self) -> Pose2d {
        self.pose_of(self.h.barge)
    }
    /// The state of the body alone (origin at its bottom centre, velocity of its own centre of
    /// mass).
    pub fn body_state(&self) -> BodyState {
        self.body_state_of(self.h.body)
    }
    /// The full state of the four vehicle bodies.
    pub fn bodies_state(&self) -> VehicleBodies {
        VehicleBodies {
            body: self.body_state_of(self.h.body),
            legs: [self.body_state_of(self.h.legs[0]), self.body_state_of(self.h.legs[1])],
            nozzle: self.body_state_of(self.h.nozzle),
        }
    }
    /// The body's own centre of mass in the world (the original's `lander.worldCenter`), m.
    pub fn body_com(&self) -> [f64; 2] {
        let c = self.bodies[self.h.body].center_of_mass();
        [f64::from(c.x), f64::from(c.y)]
    }

    /// The gimbal angle φ = −(ψ − θ) (positive deflects the thrust towards body +x), rad.
    pub fn gimbal_angle_rad(&self) -> f64 {
        -(self.nozzle_pose().angle - self.body_pose().angle)
    }

    /// Leg joint angles from the body axis, outward positive [−x, +x], rad (≈ 35° in flight).
    pub fn leg_angles_rad(&self) -> [f64; 2] {
        let th = self.body_pose().angle;
        let l = self.leg_poses();
        [-(l[0].angle - th), l[1].angle - th]
    }

    /// World positions of the two feet [−x, +x] (the bottom inner corner of each leg box, its
    /// lowest point in flight), m.
    pub fn feet(&self) -> [[f64; 2]; 2] {
        let (hw, hl) = (0.5 * self.vp.leg_width_m, 0.5 * self.vp.leg_length_m);
        let l = self.leg_poses();
        [-1.0, 1.0].map(|s: f64| {
            let p = l[usize::from(s > 0.0)];
            let d = rotate(p.angle, [-s * hw, -hl]);
            [p.x + d[0], p.z + d[1]]
        })
    }

    /// Mass properties of the vehicle read from the rapier bodies, in the body frame, with the
    /// legs and nozzle where they are now.
    pub fn vehicle_mass(&self) -> VehicleMass {
        let bp = self.body_pose();
        let mut m_tot = 0.0;
        let mut c = [0.0; 2];
        let mut parts = [(0.0, [0.0; 2], 0.0); 4];
        for (k, h) in self.vehicle_handles().into_iter().enumerate() {
            let b = &self.bodies[h];
            let mp = b.mass_properties().local_mprops;
            let wc = b.center_of_mass();
            let rel = rotate(-bp.angle, [f64::from(wc.x) - bp.x, f64::from(wc.y) - bp.z]);
            let m = f64::from(mp.mass());
            parts[k] = (m, rel, f64::from(mp.principal_inertia()));
            m_tot += m;
            c[0] += m * rel[0];
            c[1] += m * rel[1];
        }
        c[0] /= m_tot;
        c[1] /= m_tot;
        let inertia =
            parts.iter().map(|(m, r, i)| i + m * ((r[0] - c[0]).powi(2) + (r[1] - c[1]).powi(2))).sum();
        VehicleMass {
            mass_kg: m_tot,
            com_body: c,
            inertia_kgm2: inertia,
            body_mass_kg: parts[0].0,
            body_com_body: parts[0].1,
        }
    }

    /// Total mass of the four vehicle bodies, kg.
    pub fn vehicle_mass_kg(&self) -> f64 {
        self.vehicle_handles().iter().map(|h| f64::from(self.bodies[*h].mass())).sum()
    }

    fn vehicle_handles(&self) -> [RigidBodyHandle; 4] {
        [self.h.body, self.h.legs[0], self.h.legs[1], self.h.nozzle]
    }

    /// Rigid-body state of the vehicle's centre of mass (mass-weighted over the four bodies),
    /// with the body's angle and angular velocity.
    pub fn vehicle_state(&self) -> VehicleState {
        let mut m_tot = 0.0;
        let mut s = [0.0; 4];
        for h in self.vehicle_handles() {
            let b = &self.bodies[h];
            let m = f64::from(b.mass());
            let c = b.center_of_mass();
            let v = b.linvel();
            m_tot += m;
            s[0] += m * f64::from(c.x);
            s[1] += m * f64::from(c.y);
            s[2] += m * f64::from(v.x);
            s[3] += m * f64::from(v.y);
        }
        let b = &self.bodies[self.h.body];
        VehicleState {
            x: s[0] / m_tot,
            z: s[1] / m_tot,
            vx: s[2] / m_tot,
            vz: s[3] / m_tot,
            theta: f64::from(b.rotation().angle()),
            omega: f64::from(b.angvel()),
        }
    }

    /// Angular momentum of the whole vehicle about its centre of mass, kg·m²/s (counter-clockwise):
    /// Σ Iᵢ ωᵢ + mᵢ (rᵢ − r_c) × (vᵢ − v_c). Internal joint forces do not change it, so its rate
    /// is the external torque.
    pub fn angular_momentum(&self) -> f64 {
        let s = self.vehicle_state();
        let mut l = 0.0;
        for h in self.vehicle_handles() {
            let b = &self.bodies[h];
            let mp = b.mass_properties().local_mprops;
            let c = b.center_of_mass();
            let v = b.linvel();
            let (rx, rz) = (f64::from(c.x) - s.x, f64::from(c.y) - s.z);
            let (vx, vz) = (f64::from(v.x) - s.vx, f64::from(v.y) - s.vz);
            l += f64::from(mp.principal_inertia()) * f64::from(b.angvel())
                + f64::from(mp.mass()) * (rx * vz - rz * vx);
        }
        l
    }

    /// Move the barge. With `smooth` the kinematic body is driven there during the next step
    /// (contacts see its velocity); otherwise it is placed at once.
    pub fn set_barge(&mut self, state: BargeState, smooth: bool) {
        if !state.is_finite() {
            return;
        }
        self.barge = state;
        let pose = Pose::new(
            v2(state.centre_x_m, state.centre_height_m()),
            state.angle_rad(self.wp.deck_width_m()) as f32,
        );
        let b = &mut self.bodies[self.h.barge];
        if smooth {
            b.set_next_kinematic_position(pose);
        } else {
            b.set_position(pose, true);
            b.set_next_kinematic_position(pose);
        }
    }

    fn set_gimbal_servo(&mut self) {
        let vp = &self.vp;
        let (k, c) = (vp.gimbal_stiffness_nm_rad as f32, vp.gimbal_damping_nms_rad as f32);
        let (r, rd) = (self.gimbal_ref_rad, self.gimbal_rate_ref);
        if let Some(j) = self.joints.get_mut(self.h.nozzle_joint, false) {
            j.data.set_motor(JointAxis::AngX, r as f32, rd as f32, k, c);
        }
    }

    /// Set the nozzle's world angle ψ by turning it about the pivot (the body origin), keeping
    /// its velocity: the original sets `nozzle.angle` directly every step.
    fn teleport_nozzle(&mut self, psi: f64) {
        let bp = self.body_pose();
        let o = rotate(psi, [0.0, -self.vp.nozzle_pivot_m]);
        let b = &mut self.bodies[self.h.nozzle];
        b.set_position(Pose::new(v2(bp.x + o[0], bp.z + o[1]), psi as f32), true);
    }

    /// Advance the world by one step (1/60 s by default) under `act`. Non-finite fields of `act`
    /// are treated as zero (the environment rejects them before they get here).
    pub fn step(&mut self, act: &Actuation) -> ThrustReport {
        let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
        let vp = &self.vp;
        let (lim, rate) = (vp.gimbal_limit_rad, vp.gimbal_rate_rad_s);
        let (exit_m, side_off_m, side_h_m) =
            (vp.main_exit_offset_m, vp.side_thruster_offset_m, vp.side_thruster_height_m);
        let dt = self.wp.dt_s;
        let theta = self.body_pose().angle;
        // Nozzle first: the main force's direction and point follow its new angle.
        let psi = match self.preset {
            Preset::Thesis => {
                let psi = thesis_nozzle_angle(theta, fin(act.nozzle_rad), lim);
                self.teleport_nozzle(psi);
                psi
            }
            Preset::Physical => {
                let target = fin(act.nozzle_rad).clamp(-lim, lim);
                let max_d = rate * dt;
                let d = (target - self.gimbal_ref_rad).clamp(-max_d, max_d);
                self.gimbal_ref_rad += d;
                self.gimbal_rate_ref = d / dt;
                self.set_gimbal_servo();
                self.nozzle_pose().angle
            }
        };
        let out = engine_output(self.preset, &self.vp, fin(act.main), fin(act.side), self.fuel_kg);
        let factor = if act.main_thrust_factor.is_finite() { act.main_thrust_factor.max(0.0) } else { 1.0 };
        let f_main = out.main_n * factor;
        // User forces persist in rapier: clear them every step.
        for h in self.vehicle_handles() {
            let b = &mut self.bodies[h];
            b.reset_forces(false);
            b.reset_torques(false);
        }
        if f_main > 0.0 {
            let np = self.nozzle_pose();
            let axis = rotate(psi, [0.0, 1.0]);
            let at = rotate(psi, [0.0, -exit_m]);
            self.bodies[self.h.nozzle].add_force_at_point(
                v2(f_main * axis[0], f_main * axis[1]),
                v2(np.x + at[0], np.z + at[1]),
                true,
            );
        }
        if out.side_n > 0.0 {
            let bp = self.body_pose();
            let f = rotate(bp.angle, [out.side_dir * out.side_n, 0.0]);
            let at = rotate(bp.angle, [-out.side_dir * side_off_m, side_h_m]);
            self.bodies[self.h.body].add_force_at_point(v2(f[0], f[1]), v2(bp.x + at[0], bp.z + at[1]), true);
        }
        let ext = [fin(act.external_force_n[0]), fin(act.external_force_n[1])];
        if ext != [0.0, 0.0] {
            match self.preset {
                Preset::Thesis => self.bodies[self.h.body].add_force(v2(ext[0], ext[1]), true),
                Preset::Physical => {
                    let s = self.vehicle_state();
                    self.bodies[self.h.body].add_force_at_point(v2(ext[0], ext[1]), v2(s.x, s.z), true);
                }
            }
        }
        // The original burns the fuel before its world step, so the step sees the new mass.
        if out.burn_kg > 0.0 {
            self.fuel_kg = (self.fuel_kg - out.burn_kg).max(0.0);
            self.set_body_mass(self.body_mass_kg - out.burn_kg);
        }
        self.physics_step();
        self.last = ThrustReport {
            main_n: f_main,
            side_n: out.side_dir * out.side_n,
            main_level: out.main_level,
            side_level: out.side_dir * out.side_level,
            nozzle_angle_rad: psi,
            fuel_burnt_kg: out.burn_kg,
        };
        self.last
    }

    /// One rapier step with whatever forces are set, then contacts, the rest count and sleep
    /// clocks. Near the deck or the sea floor the solver iterates more (see
    /// [`WorldParams::contact_pgs_iterations`]); resting on both legs it shifts its iterations
    /// to the bias-free pass (see [`WorldParams::rest_stabilization_iterations`]).
    fn physics_step(&mut self) {
        let wp = &self.wp;
        (self.ip.num_internal_pgs_iterations, self.ip.num_internal_stabilization_iterations) =
            if self.resting_steps >= wp.rest_steps {
                (wp.rest_pgs_iterations, wp.rest_stabilization_iterations)
            } else if self.near {
                (wp.contact_pgs_iterations, wp.stabilization_iterations)
            } else {
                (wp.pgs_iterations, 1)
            };
        // Continuous collision only where there is something to meet (0 substeps switches all
        // of rapier's sweeps off): the zone flag is set at least two steps before a part can
        // reach the deck or the sea floor (1 m against 0.4 m a step at the 23 m/s of the free
        // falls), and farther away the sweeps can find nothing.
        self.ip.max_ccd_substeps = usize::from(self.near);
        self.pipeline.step(
            self.gravity,
            &self.ip,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.joints,
            &mut self.multibody,
            &mut self.soft,
            &mut self.ccd,
            &(),
            &(),
        );
        self.time_s += self.wp.dt_s;
        (self.contacts, self.near) = self.read_contacts();
        let v_rest = self.wp.rest_speed as f32;
        let slow = self.vehicle_handles().iter().all(|h| {
            let b = &self.bodies[*h];
            b.linvel().length() < v_rest && b.angvel().abs() < v_rest
        });
        self.resting_steps = if self.contacts.left_leg && self.contacts.right_leg && slow {
            self.resting_steps + 1
        } else {
            0
        };
        let h = self.wp.dt_s as f32;
        for (k, hb) in self.vehicle_handles().into_iter().enumerate() {
            let b = &self.bodies[hb];
            let v = b.linvel();
            let w = b.angvel();
            let moving =
                w * w > SLEEP_ANG_RAD_S * SLEEP_ANG_RAD_S || v.dot(v) > SLEEP_LIN_M_S * SLEEP_LIN_M_S;
            self.sleep_s[k] = if moving { 0.0 } else { self.sleep_s[k] + h };
        }
    }

    /// Corners of a vehicle part's box in the world: the part's body pose, its box half-extents
    /// and the box centre in the part's frame.
    fn corners(&self, h: RigidBodyHandle, half: [f64; 2], centre: [f64; 2]) -> [[f64; 2]; 4] {
        let b = &self.bodies[h];
        let (t, r) = (b.translation(), b.rotation());
        let (c, s) = (f64::from(r.cos()), f64::from(r.sin()));
        [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]].map(|[sx, sz]| {
            let p = [centre[0] + sx * half[0], centre[1] + sz * half[1]];
            [f64::from(t.x) + c * p[0] - s * p[1], f64::from(t.y) + s * p[0] + c * p[1]]
        })
    }

    /// Where a point is relative to the deck and the sea floor: its coordinates in the deck's
    /// frame (along the deck from its centre, height above its surface) and its height above the
    /// sea floor, m. `deck` is the barge's pose as (x, z, cos, sin).
    fn clearance(&self, q: [f64; 2], deck: [f64; 4]) -> Clearance {
        let (dx, dz) = (q[0] - deck[0], q[1] - deck[1]);
        let u = [deck[2] * dx + deck[3] * dz, -deck[3] * dx + deck[2] * dz];
        let sx = self.wp.width_m / 33.0;
        let prof = &crate::params::SEA_PROFILE_M;
        let x = (q[0] / sx).clamp(0.0, 33.0);
        let i = prof.iter().rposition(|p| p[0] <= x).unwrap_or(0).min(prof.len() - 2);
        let (a, b) = (prof[i], prof[i + 1]);
        let y = a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]);
        Clearance { deck: u, sea_m: q[1] - y }
    }

    /// Contacts after a step, from the geometry at the step's end, and whether any part is
    /// within `contact_zone_m` of the deck or the sea floor. A part touches when a corner of its
    /// box is within Box2D's skin (two polygon radii, 0.02 m) of the deck slab or the sea floor:
    /// rapier's contact pairs are found at the start of the next step, while Box2D flags a
    /// contact found during the step by its continuous collision at once.
    fn read_contacts(&self) -> (Contacts, bool) {
        const SKIN: f64 = 0.02;
        let vp = &self.vp;
        let zone = self.wp.contact_zone_m.max(SKIN);
        let leg_half = [0.5 * vp.leg_width_m, 0.5 * vp.leg_length_m];
        let parts = [
            self.corners(self.h.legs[0], leg_half, [0.0, 0.0]),
            self.corners(self.h.legs[1], leg_half, [0.0, 0.0]),
            self.corners(
                self.h.body,
                [0.5 * vp.body_width_m, 0.5 * vp.body_height_m],
                [0.0, 0.5 * vp.body_height_m],
            ),
            self.corners(
                self.h.nozzle,
                [0.5 * vp.nozzle_width_m, 0.5 * vp.nozzle_length_m],
                [0.0, 0.5 * vp.nozzle_length_m],
            ),
        ];
        let b = &self.bodies[self.h.barge];
        let (t, r) = (b.translation(), b.rotation());
        let deck = [f64::from(t.x), f64::from(t.y), f64::from(r.cos()), f64::from(r.sin())];
        let (half_w, th) = (0.5 * self.wp.deck_width_m(), self.wp.deck_thickness_m);
        let mut hit = [[false; 2]; 4];
        let mut near = false;
        for (k, cs) in parts.iter().enumerate() {
            for q in cs {
                let c = self.clearance(*q, deck);
                hit[k][0] |= c.deck_within(SKIN, half_w, th);
                hit[k][1] |= c.sea_m <= SKIN;
                near |= c.deck_within(zone, half_w, th) || c.sea_m <= zone;
            }
        }
        let any = |k: usize| hit[k][0] || hit[k][1];
        let c = Contacts {
            left_leg: any(0),
            right_leg: any(1),
            body: any(2),
            nozzle: any(3),
            sea: hit.iter().any(|h| h[1]),
        };
        (c, near)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> RocketWorld {
        RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), Preset::Thesis, 16.5, 15.0)
            .unwrap()
    }

    #[test]
    fn masses_and_geometry_are_the_originals() {
        let w = world();
        let m = w.vehicle_mass();
        // facts.json: lander 25.2222, legs 1.89167, nozzle 1.57639 → 30.5819 kg.
        assert!((m.body_mass_kg - 25.222223).abs() < 1e-4, "{}", m.body_mass_kg);
        assert!((m.mass_kg - 30.581945).abs() < 1e-3, "{}", m.mass_kg);
        // In flight: legs at ±35.135° to the body, feet 0.7886 m below the origin, nozzle origin
        // 0.2 m below it, system centre of mass 3.1396 m up the axis.
        let a = w.leg_angles_rad();
        for x in a {
            assert!((x.to_degrees() - 35.135).abs() < 0.01, "{a:?}");
        }
        let feet = w.feet();
        let o = w.body_pose();
        for f in feet {
            assert!(((o.z - f[1]) - 0.78864).abs() < 1e-3, "{feet:?}");
        }
        assert!((o.z - w.nozzle_pose().z - 0.2).abs() < 1e-5);
        assert!((m.com_body[1] - 3.13959).abs() < 2e-3, "{:?}", m.com_body);
        assert!(m.com_body[0].abs() < 1e-5);
    }

    #[test]
    fn a_vehicle_resting_on_its_legs_uses_the_rest_iterations_and_falls_asleep() {
        // Upright with the feet 5 cm above the deck centre, at rest, engines off.
        let mut w = world();
        let lift = 0.05 + (w.body_pose().z - w.feet()[0][1]);
        w.place_rigid([16.5, 5.2 + lift], 0.0, [0.0, 0.0], 0.0, 0.0);
        let (mut first_rest, mut asleep) = (None, None);
        for k in 0..600 {
            w.step(&Actuation::off());
            let c = w.contacts();
            if first_rest.is_none() && w.last_solver_iterations() == (1, 24) {
                // The rest counts apply only on both legs, after the touchdown transient.
                assert!(c.left_leg && c.right_leg && k > w.wp.rest_steps as usize);
                first_rest = Some(k);
            }
            if w.asleep() {
                asleep = Some(k);
                break;
            }
        }
        assert!(first_rest.is_some(), "never counted as resting");
        // Box2D's rule (every body below 0.01 m/s and 2°/s for 0.5 s) within 10 s.
        assert!(asleep.is_some(), "rested from step {first_rest:?} but never fell asleep");
        let s = w.vehicle_state();
        assert!(s.theta.abs() < 0.01 && (s.x - 16.5).abs() < 0.01, "{s:?}");
    }

    #[test]
    fn thesis_fuel_burn_keeps_the_inertia_about_the_origin() {
        let mut w = world();
        let c = 0.5 * w.vp.body_height_m;
        let before = w.bodies[w.h.body].mass_properties().local_mprops;
        let i0 = f64::from(before.principal_inertia()) + f64::from(before.mass()) * c * c;
        assert!((i0 - 482.2956).abs() < 2e-3, "{i0}");
        w.step(&Actuation { main: 1.0, ..Actuation::off() });
        let after = w.bodies[w.h.body].mass_properties().local_mprops;
        let i1 = f64::from(after.principal_inertia()) + f64::from(after.mass()) * c * c;
        assert!((f64::from(after.mass()) - (25.222223 - 0.009)).abs() < 1e-4);
        assert!((i1 - i0).abs() < 2e-3, "{i0} -> {i1}");
    }
}
