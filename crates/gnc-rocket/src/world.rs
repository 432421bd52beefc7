//! The physical world on rapier2d: body, legs, gimballed nozzle, engines, fuel, barge and sea.
//!
//! The vehicle is four rigid bodies: the body (origin at its bottom centre, fuel tank inside),
//! two legs on revolute joints near the base (angle limits, a spring-like position motor with a
//! torque cap that preloads them against their inner stop and lets them spread on touchdown) and
//! the nozzle on a revolute joint at the base centre, driven by a position servo whose reference
//! is rate limited (the gimbal is never teleported). The main engine's force acts at the nozzle
//! exit along the nozzle axis; the side thrusters push sideways 7.4 m up the body. Fuel burnt
//! each step leaves the body's tank (a column of fuel standing on the tank floor), so the body's
//! mass, centre of mass and inertia change through rapier's mass properties. The barge is a
//! kinematic body that can be moved and tilted during an episode; the sea is a fixed body.
//! Contacts and friction are rapier's.
//!
//! Conventions: x to the right, z up (rapier's y), angles counter-clockwise positive (rapier's).
//! The gimbal angle φ is positive when it deflects the thrust towards +x in the body frame (the
//! nozzle joint angle is −φ); a positive side thrust pushes the body towards its own +x.
//!
//! rapier2d runs in `f32`; the public boundary is `f64`. Measured with `f32` (tests/physics.rs):
//! free fall matches z₀ + v₀t − ½gt² to 2·10⁻⁵ m over 15 m of fall, the hover thrust matches
//! W/cos φ to 0.04 %, a side-thruster pulse's angular impulse matches the design model to 0.01 %,
//! the design model's accelerations match one physics step to 1 %; bit-for-bit determinism
//! holds. None of this needs `rapier2d-f64`, which would also cost speed, so `f32` stays.
//!
//! Rapier integrates each of its substeps by semi-implicit Euler, whose positions run half a
//! substep ahead of its velocities; the reported state is synchronised (see
//! [`RocketWorld::position_lead_s`]), which makes constant-acceleration motion exact.

use crate::params::{VehicleParams, WorldParams};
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

/// What the actuators are asked to do during one step (already clipped by the environment).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuation {
    /// Main engine throttle ∈ [0, 1] (fraction of full thrust; clamped).
    pub main_throttle: f64,
    /// Side thruster throttle ∈ [−1, 1] (signed; clamped).
    pub side_throttle: f64,
    /// Gimbal angle target φ, rad (clamped to the gimbal limit; reached at the rate limit).
    pub gimbal_target_rad: f64,
    /// Multiplier on the main engine's force (thrust noise; 1 = nominal; clamped to ≥ 0). Fuel
    /// burn follows the throttle, not this factor.
    pub main_thrust_factor: f64,
    /// External force on the vehicle, applied at its centre of mass, N (x, z).
    pub external_force_n: [f64; 2],
}

impl Actuation {
    /// Engines off, gimbal centred, no external force.
    pub fn off() -> Self {
        Self { main_thrust_factor: 1.0, ..Self::default() }
    }
}

/// Forces actually produced in the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ThrustReport {
    /// Main engine force magnitude, N.
    pub main_n: f64,
    /// Side thruster force (signed, body +x positive), N.
    pub side_n: f64,
    /// Fuel burnt during the step, kg.
    pub fuel_burnt_kg: f64,
}

/// Contact flags after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Contacts {
    /// Left leg touches the barge.
    pub left_leg: bool,
    /// Right leg touches the barge.
    pub right_leg: bool,
    /// The body or the nozzle touches the barge or the sea.
    pub body: bool,
    /// Any part touches the sea.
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
    legs: [RigidBodyHandle; 2],
    nozzle: RigidBodyHandle,
    barge: RigidBodyHandle,
    body_col: ColliderHandle,
    leg_cols: [ColliderHandle; 2],
    nozzle_col: ColliderHandle,
    barge_col: ColliderHandle,
    sea_col: ColliderHandle,
    nozzle_joint: ImpulseJointHandle,
}

/// The rapier world of one landing episode. Owns every rapier set; `Clone` gives an independent
/// copy (used to linearise by finite differences through the physics).
pub struct RocketWorld {
    wp: WorldParams,
    vp: VehicleParams,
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
    time_s: f64,
    gimbal_ref_rad: f64,
    gimbal_rate_ref: f64,
    barge: BargeState,
    last: ThrustReport,
    contacts: Contacts,
}

impl Clone for RocketWorld {
    fn clone(&self) -> Self {
        Self {
            wp: self.wp.clone(),
            vp: self.vp.clone(),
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
            time_s: self.time_s,
            gimbal_ref_rad: self.gimbal_ref_rad,
            gimbal_rate_ref: self.gimbal_rate_ref,
            barge: self.barge,
            last: self.last,
            contacts: self.contacts,
        }
    }
}

const VEHICLE: Group = Group::GROUP_1;
const SCENERY: Group = Group::GROUP_2;

fn v2(x: f64, z: f64) -> Vector {
    Vector::new(x as f32, z as f32)
}

fn rot(a: f64) -> (f64, f64) {
    (a.cos(), a.sin())
}

/// Rotate body-frame (x, z) by angle `a`.
fn rotate(a: f64, p: [f64; 2]) -> [f64; 2] {
    let (c, s) = rot(a);
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

impl RocketWorld {
    /// Build the world with the vehicle upright, its base at (x, z) = (`base_x`, `base_z`), at rest,
    /// tanks full, gimbal centred, the barge level.
    ///
    /// # Errors
    /// An invalid parameter.
    pub fn new(
        wp: &WorldParams,
        vp: &VehicleParams,
        base_x: f64,
        base_z: f64,
    ) -> Result<Self, gnc::config::InvalidField> {
        wp.validate().map_err(|e| e.within("world"))?;
        vp.validate().map_err(|e| e.within("vehicle"))?;
        let mut ip = IntegrationParameters { dt: wp.dt_s as f32, ..IntegrationParameters::default() };
        ip.num_solver_iterations = wp.solver_substeps;
        ip.warmstart_joints = true;
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = ImpulseJointSet::new();
        let vg = InteractionGroups::new(VEHICLE, SCENERY, InteractionTestMode::And);
        let sg = InteractionGroups::new(SCENERY, VEHICLE, InteractionTestMode::And);

        // Body with its tank: structure density (1 − fuel fraction)·ρ, fuel as additional mass.
        let (bw, bh) = (vp.body_width_m, vp.body_height_m);
        let body = bodies
            .insert(RigidBodyBuilder::dynamic().translation(v2(base_x, base_z)).can_sleep(false).build());
        let body_col = colliders.insert_with_parent(
            ColliderBuilder::cuboid((bw / 2.0) as f32, (bh / 2.0) as f32)
                .translation(v2(0.0, bh / 2.0))
                .density(((1.0 - vp.fuel_fraction) * vp.density_kg_m2) as f32)
                .friction(vp.body_friction as f32)
                .collision_groups(vg)
                .build(),
            body,
            &mut bodies,
        );

        // Legs: leg-local origin at the leg's centre, hinge at its top end (0, L/2).
        let (lw, ll) = (vp.leg_width_m, vp.leg_length_m);
        let mut legs = [body; 2];
        let mut leg_cols = [body_col; 2];
        for (i, s) in [-1.0f64, 1.0].into_iter().enumerate() {
            let beta = s * vp.leg_angle_min_rad;
            let hinge = [s * bw / 2.0, vp.leg_hinge_height_m];
            let c = [hinge[0] + 0.5 * ll * beta.sin(), hinge[1] - 0.5 * ll * beta.cos()];
            let leg = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(v2(base_x + c[0], base_z + c[1]))
                    .rotation(beta as f32)
                    .can_sleep(false)
                    .build(),
            );
            leg_cols[i] = colliders.insert_with_parent(
                ColliderBuilder::cuboid((lw / 2.0) as f32, (ll / 2.0) as f32)
                    .density(vp.density_kg_m2 as f32)
                    .friction(vp.leg_friction as f32)
                    .collision_groups(vg)
                    .build(),
                leg,
                &mut bodies,
            );
            let (lo, hi) = if s < 0.0 {
                (-vp.leg_angle_max_rad, -vp.leg_angle_min_rad)
            } else {
                (vp.leg_angle_min_rad, vp.leg_angle_max_rad)
            };
            let j = RevoluteJointBuilder::new()
                .local_anchor1(v2(hinge[0], hinge[1]))
                .local_anchor2(v2(0.0, ll / 2.0))
                .limits([lo as f32, hi as f32])
                .motor_model(MotorModel::ForceBased)
                .motor_position(
                    (s * vp.leg_spring_target_rad) as f32,
                    vp.leg_spring_stiffness_nm_rad as f32,
                    vp.leg_spring_damping_nms_rad as f32,
                )
                .motor_max_force(vp.leg_max_torque_nm as f32)
                .contacts_enabled(false)
                .build();
            joints.insert(body, leg, j, true);
            legs[i] = leg;
        }

        // Nozzle: nozzle-local origin at its centre, pivot at its top end (0, Ln/2).
        let (nw, nl) = (vp.nozzle_width_m, vp.nozzle_length_m);
        let nozzle = bodies.insert(
            RigidBodyBuilder::dynamic().translation(v2(base_x, base_z - nl / 2.0)).can_sleep(false).build(),
        );
        let nozzle_col = colliders.insert_with_parent(
            ColliderBuilder::cuboid((nw / 2.0) as f32, (nl / 2.0) as f32)
                .density(vp.density_kg_m2 as f32)
                .friction(vp.body_friction as f32)
                .collision_groups(vg)
                .build(),
            nozzle,
            &mut bodies,
        );
        let lim = vp.gimbal_limit_rad as f32;
        let nj = RevoluteJointBuilder::new()
            .local_anchor1(v2(0.0, 0.0))
            .local_anchor2(v2(0.0, nl / 2.0))
            .limits([-lim, lim])
            .motor_model(MotorModel::ForceBased)
            .motor(0.0, 0.0, vp.gimbal_stiffness_nm_rad as f32, vp.gimbal_damping_nms_rad as f32)
            .motor_max_force(vp.gimbal_max_torque_nm as f32)
            .contacts_enabled(false)
            .build();
        let nozzle_joint = joints.insert(body, nozzle, nj, true);

        // Barge (kinematic, origin at the deck centre) and sea (fixed).
        let barge_state = BargeState::level(wp);
        let hull_h = wp.deck_height_m - wp.sea_level_m;
        let barge = bodies.insert(
            RigidBodyBuilder::kinematic_position_based()
                .translation(v2(barge_state.centre_x_m, barge_state.centre_height_m()))
                .build(),
        );
        let barge_col = colliders.insert_with_parent(
            ColliderBuilder::cuboid((wp.deck_width_m() / 2.0) as f32, (hull_h / 2.0) as f32)
                .translation(v2(0.0, -hull_h / 2.0))
                .friction(wp.deck_friction as f32)
                .collision_groups(sg)
                .build(),
            barge,
            &mut bodies,
        );
        let sea = bodies.insert(RigidBodyBuilder::fixed().build());
        let sea_col = colliders.insert_with_parent(
            ColliderBuilder::cuboid((1.5 * wp.width_m) as f32, (0.5 * wp.sea_level_m + 5.0) as f32)
                .translation(v2(0.5 * wp.width_m, 0.5 * wp.sea_level_m - 5.0))
                .friction(0.5)
                .collision_groups(sg)
                .build(),
            sea,
            &mut bodies,
        );

        let fuel0 = vp.initial_fuel_kg();
        let mut w = Self {
            wp: wp.clone(),
            vp: vp.clone(),
            gravity: Vector::new(0.0, -(wp.gravity_m_s2 as f32)),
            ip,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad: DefaultBroadPhase::default(),
            narrow: NarrowPhase::new(),
            bodies,
            colliders,
            joints,
            multibody: MultibodyJointSet::new(),
            soft: SoftBodySet::default(),
            ccd: CCDSolver::new(),
            h: Handles {
                body,
                legs,
                nozzle,
                barge,
                body_col,
                leg_cols,
                nozzle_col,
                barge_col,
                sea_col,
                nozzle_joint,
            },
            fuel_kg: fuel0,
            fuel0_kg: fuel0,
            time_s: 0.0,
            gimbal_ref_rad: 0.0,
            gimbal_rate_ref: 0.0,
            barge: barge_state,
            last: ThrustReport::default(),
            contacts: Contacts::default(),
        };
        w.update_fuel_mass();
        w.settle();
        Ok(w)
    }

    /// Let the joints find their equilibrium (leg springs against their stops, gimbal servo)
    /// without gravity, then put the vehicle back where it was, at rest, clock at zero.
    fn settle(&mut self) {
        let s = self.vehicle_state();
        let g = self.gravity;
        self.gravity = Vector::ZERO;
        for _ in 0..120 {
            self.step(&Actuation::off());
        }
        self.gravity = g;
        self.set_vehicle_state(&VehicleState { vx: 0.0, vz: 0.0, omega: 0.0, ..s }, 0.0);
        self.time_s = 0.0;
        self.fuel_kg = self.fuel0_kg;
        self.last = ThrustReport::default();
        self.contacts = Contacts::default();
        self.update_fuel_mass();
    }

    /// World parameters.
    pub fn world_params(&self) -> &WorldParams {
        &self.wp
    }
    /// Vehicle parameters.
    pub fn vehicle_params(&self) -> &VehicleParams {
        &self.vp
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
    /// Current gimbal reference (the rate-limited servo set point) φ_ref, rad.
    pub fn gimbal_reference_rad(&self) -> f64 {
        self.gimbal_ref_rad
    }

    /// Set the fuel left (clamped to [0, full]) and update the body's mass properties.
    pub fn set_fuel_kg(&mut self, fuel_kg: f64) {
        self.fuel_kg = if fuel_kg.is_finite() { fuel_kg.clamp(0.0, self.fuel0_kg) } else { self.fuel_kg };
        self.update_fuel_mass();
    }

    /// The fuel as a column of the tank's width standing on the tank floor (the body's base):
    /// height ∝ fuel left, so the centre of mass and inertia move as it burns.
    fn update_fuel_mass(&mut self) {
        let (bw, bh) = (self.vp.body_width_m, self.vp.body_height_m);
        let level = if self.fuel0_kg > 0.0 { bh * self.fuel_kg / self.fuel0_kg } else { 0.0 };
        let m = self.fuel_kg;
        let inertia = m * (bw * bw + level * level) / 12.0;
        let props = MassProperties::new(v2(0.0, level / 2.0), m as f32, inertia as f32);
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

    /// Pose of the body (origin at its bottom centre).
    pub fn body_pose(&self) -> Pose2d {
        self.pose_of(self.h.body)
    }
    /// Poses of the legs [left, right] (origin at each leg's centre; the leg lies along its local z).
    pub fn leg_poses(&self) -> [Pose2d; 2] {
        [self.pose_of(self.h.legs[0]), self.pose_of(self.h.legs[1])]
    }
    /// Pose of the nozzle (origin at its centre).
    pub fn nozzle_pose(&self) -> Pose2d {
        self.pose_of(self.h.nozzle)
    }
    /// Pose of the barge (origin at the deck centre).
    pub fn barge_pose(&self) -> Pose2d {
        self.pose_of(self.h.barge)
    }

    /// The gimbal angle φ actually reached (nozzle relative to body; positive deflects the
    /// thrust towards body +x), rad.
    pub fn gimbal_angle_rad(&self) -> f64 {
        -(self.nozzle_pose().angle - self.body_pose().angle)
    }

    /// Leg angles from the body axis (outward positive) [left, right], rad.
    pub fn leg_angles_rad(&self) -> [f64; 2] {
        let th = self.body_pose().angle;
        let l = self.leg_poses();
        [-(l[0].angle - th), l[1].angle - th]
    }

    /// World positions of the two feet (bottom centre of each leg), m.
    pub fn feet(&self) -> [[f64; 2]; 2] {
        let ll = self.vp.leg_length_m;
        self.leg_poses().map(|p| {
            let d = rotate(p.angle, [0.0, -ll / 2.0]);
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
        for (k, h) in [self.h.body, self.h.legs[0], self.h.legs[1], self.h.nozzle].into_iter().enumerate() {
            let b = &self.bodies[h];
            let mp = b.mass_properties().local_mprops;
            let p = self.pose_of(h);
            let lc = mp.local_com;
            let wc = rotate(p.angle, [f64::from(lc.x), f64::from(lc.y)]);
            // Centre of this part in the body frame.
            let rel = rotate(-bp.angle, [p.x + wc[0] - bp.x, p.z + wc[1] - bp.z]);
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

    /// Rigid-body state of the vehicle's centre of mass (mass-weighted over the four bodies).
    pub fn vehicle_state(&self) -> VehicleState {
        let mut m_tot = 0.0;
        let mut s = [0.0; 4];
        for h in [self.h.body, self.h.legs[0], self.h.legs[1], self.h.nozzle] {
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
        let (vx, vz, omega) = (s[2] / m_tot, s[3] / m_tot, f64::from(b.angvel()));
        let lead = self.position_lead_s();
        VehicleState {
            x: s[0] / m_tot - lead * vx,
            z: s[1] / m_tot - lead * vz,
            vx,
            vz,
            theta: f64::from(b.rotation().angle()) - lead * omega,
            omega,
        }
    }

    /// Angular momentum of the whole vehicle about its centre of mass, kg·m²/s (counter-clockwise):
    /// Σ Iᵢ ωᵢ + mᵢ (rᵢ − r_c) × (vᵢ − v_c). Internal joint forces do not change it, so its rate
    /// is the external torque: L / J is the rigid-equivalent angular rate of the assembly.
    pub fn angular_momentum(&self) -> f64 {
        let s = self.vehicle_state();
        let lead = self.position_lead_s();
        let (cx, cz) = (s.x + lead * s.vx, s.z + lead * s.vz);
        let mut l = 0.0;
        for h in [self.h.body, self.h.legs[0], self.h.legs[1], self.h.nozzle] {
            let b = &self.bodies[h];
            let mp = b.mass_properties().local_mprops;
            let c = b.center_of_mass();
            let v = b.linvel();
            let (rx, rz) = (f64::from(c.x) - cx, f64::from(c.y) - cz);
            let (vx, vz) = (f64::from(v.x) - s.vx, f64::from(v.y) - s.vz);
            l += f64::from(mp.principal_inertia()) * f64::from(b.angvel())
                + f64::from(mp.mass()) * (rx * vz - rz * vx);
        }
        l
    }

    /// How far rapier's positions lead its velocities, s: half a solver substep.
    ///
    /// Rapier integrates each substep h = dt/substeps by semi-implicit Euler (v += a h, then
    /// x += v h), so its positions are those of the exact motion half a substep later than its
    /// velocities: for a constant acceleration, x_rapier − (h/2) v is exactly
    /// x₀ + v₀ t + ½ a t². [`Self::vehicle_state`] reports that synchronised state and
    /// [`Self::set_vehicle_state`] places the bodies accordingly; the contact geometry is
    /// rapier's own (the lead is at most |v|·h/2, 2 cm at 20 m/s).
    pub fn position_lead_s(&self) -> f64 {
        0.5 * self.wp.dt_s / self.wp.solver_substeps as f64
    }

    /// Place the whole vehicle rigidly: centre of mass at (x, z) with velocity (vx, vz), body
    /// angle θ and angular velocity ω; legs where they are relative to the body (on their inner
    /// stops in a settled world), nozzle at gimbal φ (its servo reference set there too). Forces
    /// are cleared. Use this to start episodes and to linearise, not to steer during one.
    pub fn set_vehicle_state(&mut self, s: &VehicleState, gimbal_rad: f64) {
        let vp = self.vp.clone();
        let phi = gimbal_rad.clamp(-vp.gimbal_limit_rad, vp.gimbal_limit_rad);
        // Configuration in the body frame: (handle, centre of the body's origin, relative angle).
        let nl = vp.nozzle_length_m;
        // Legs keep their current configuration relative to the body (the settled deflection of
        // their spring against the stop), so a placement starts without a joint transient.
        let bp = self.body_pose();
        let mut cfg = [(self.h.body, [0.0, 0.0], 0.0); 4];
        for i in 0..2 {
            let lp = self.pose_of(self.h.legs[i]);
            let o = rotate(-bp.angle, [lp.x - bp.x, lp.z - bp.z]);
            cfg[i + 1] = (self.h.legs[i], o, lp.angle - bp.angle);
        }
        let psi = -phi;
        cfg[3] = (self.h.nozzle, [0.5 * nl * psi.sin(), -0.5 * nl * psi.cos()], psi);
        // Centre of mass of that configuration in the body frame.
        let mut m_tot = 0.0;
        let mut c = [0.0; 2];
        let mut coms = [[0.0; 2]; 4];
        for (k, (h, o, a)) in cfg.iter().enumerate() {
            let mp = self.bodies[*h].mass_properties().local_mprops;
            let lc = rotate(*a, [f64::from(mp.local_com.x), f64::from(mp.local_com.y)]);
            coms[k] = [o[0] + lc[0], o[1] + lc[1]];
            let m = f64::from(mp.mass());
            m_tot += m;
            c[0] += m * coms[k][0];
            c[1] += m * coms[k][1];
        }
        c = [c[0] / m_tot, c[1] / m_tot];
        // Rapier's positions lead its velocities by half a substep (see `position_lead_s`).
        let lead = self.position_lead_s();
        let th = s.theta + lead * s.omega;
        let rc = rotate(th, c);
        let base = [s.x + lead * s.vx - rc[0], s.z + lead * s.vz - rc[1]];
        for (k, (h, o, a)) in cfg.iter().enumerate() {
            let ro = rotate(th, *o);
            let r = rotate(th, [coms[k][0] - c[0], coms[k][1] - c[1]]);
            let b = &mut self.bodies[*h];
            b.set_position(Pose::new(v2(base[0] + ro[0], base[1] + ro[1]), (th + a) as f32), true);
            b.set_linvel(v2(s.vx - s.omega * r[1], s.vz + s.omega * r[0]), true);
            b.set_angvel(s.omega as f32, true);
            b.reset_forces(true);
            b.reset_torques(true);
        }
        self.gimbal_ref_rad = phi;
        self.gimbal_rate_ref = 0.0;
        self.set_gimbal_servo();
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
            j.data.set_motor(JointAxis::AngX, -r as f32, -rd as f32, k, c);
        }
    }

    /// Advance the world by one step (1/60 s by default) under `act`. Non-finite fields of `act`
    /// are treated as zero (the environment rejects them before they get here).
    pub fn step(&mut self, act: &Actuation) -> ThrustReport {
        let fin = |v: f64| if v.is_finite() { v } else { 0.0 };
        let vp = self.vp.clone();
        let dt = self.wp.dt_s;
        let mut main = fin(act.main_throttle).clamp(0.0, 1.0);
        let mut side = fin(act.side_throttle).clamp(-1.0, 1.0);
        if self.fuel_kg <= 0.0 {
            main = 0.0;
            side = 0.0;
        }
        let factor = if act.main_thrust_factor.is_finite() { act.main_thrust_factor.max(0.0) } else { 1.0 };
        let f_main = main * vp.main_thrust_n * factor;
        let f_side = side * vp.side_thrust_n;

        // Gimbal servo: the reference moves towards the target at most at the rate limit.
        let target = fin(act.gimbal_target_rad).clamp(-vp.gimbal_limit_rad, vp.gimbal_limit_rad);
        let max_d = vp.gimbal_rate_rad_s * dt;
        let d = (target - self.gimbal_ref_rad).clamp(-max_d, max_d);
        self.gimbal_ref_rad += d;
        self.gimbal_rate_ref = d / dt;
        self.set_gimbal_servo();

        let (nl, side_h, side_off) =
            (vp.nozzle_length_m, vp.side_thruster_height_m, vp.side_thruster_offset_m);
        // User forces persist in rapier: clear them every step.
        for h in [self.h.body, self.h.legs[0], self.h.legs[1], self.h.nozzle] {
            let b = &mut self.bodies[h];
            b.reset_forces(false);
            b.reset_torques(false);
        }
        // Main engine at the nozzle exit along the nozzle axis.
        if f_main > 0.0 {
            let np = self.nozzle_pose();
            let axis = rotate(np.angle, [0.0, 1.0]);
            let exit = rotate(np.angle, [0.0, -nl / 2.0]);
            self.bodies[self.h.body].add_force_at_point(
                v2(f_main * axis[0], f_main * axis[1]),
                v2(np.x + exit[0], np.z + exit[1]),
                true,
            );
        }
        // Side thrusters: sideways, at the thruster station, on the side opposite the push.
        if f_side != 0.0 {
            let bp = self.body_pose();
            let dir = rotate(bp.angle, [1.0, 0.0]);
            let at = rotate(bp.angle, [-side_off * f_side.signum(), side_h]);
            self.bodies[self.h.body].add_force_at_point(
                v2(f_side * dir[0], f_side * dir[1]),
                v2(bp.x + at[0], bp.z + at[1]),
                true,
            );
        }
        // External disturbance at the vehicle's centre of mass (no torque on the assembly).
        let ext = [fin(act.external_force_n[0]), fin(act.external_force_n[1])];
        if ext != [0.0, 0.0] {
            let s = self.vehicle_state();
            self.bodies[self.h.body].add_force_at_point(v2(ext[0], ext[1]), v2(s.x, s.z), true);
        }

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
        self.time_s += dt;

        // Fuel: burn ∝ throttle; the body's mass properties follow.
        let burn = (vp.burn_main_kg_step * main + vp.burn_side_kg_step * side.abs()).min(self.fuel_kg);
        if burn > 0.0 {
            self.fuel_kg -= burn;
            if self.fuel_kg < 1e-12 {
                self.fuel_kg = 0.0;
            }
            self.update_fuel_mass();
        }
        self.contacts = self.read_contacts();
        self.last = ThrustReport { main_n: f_main, side_n: f_side, fuel_burnt_kg: burn };
        self.last
    }

    fn touching(&self, a: ColliderHandle, b: ColliderHandle) -> bool {
        self.narrow.contact_pair(a, b).is_some_and(|p| p.has_any_active_contact())
    }

    fn read_contacts(&self) -> Contacts {
        let (barge, sea) = (self.h.barge_col, self.h.sea_col);
        let l = self.h.leg_cols;
        Contacts {
            left_leg: self.touching(l[0], barge),
            right_leg: self.touching(l[1], barge),
            body: [self.h.body_col, self.h.nozzle_col]
                .iter()
                .any(|c| self.touching(*c, barge) || self.touching(*c, sea)),
            sea: [self.h.body_col, self.h.nozzle_col, l[0], l[1]].iter().any(|c| self.touching(*c, sea)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_masses_match_the_thesis() {
        let w = RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), 16.5, 15.0).unwrap();
        let m = w.vehicle_mass();
        // 25.24 + 2·1.89 + 1.575 kg.
        assert!((m.body_mass_kg - 25.239).abs() < 1e-2, "{}", m.body_mass_kg);
        assert!((m.mass_kg - 30.594).abs() < 2e-2, "{}", m.mass_kg);
        assert!(m.com_body[0].abs() < 1e-5);
    }
}
