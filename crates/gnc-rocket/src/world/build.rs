//! Construction of the world: the four vehicle bodies and their joints, the barge and the sea.

use super::{BargeState, Contacts, Handles, RocketWorld, ThrustReport, rotate, v2};
use crate::params::{Preset, SEA_PROFILE_M, VehicleParams, WorldParams};
use rapier2d::prelude::*;

const VEHICLE: Group = Group::GROUP_1;
const SCENERY: Group = Group::GROUP_2;

/// A velocity motor as stiff as Box2D's (whose motor is a hard velocity constraint up to its
/// torque cap).
const HARD_MOTOR: f32 = 1.0e4;

/// Box2D mixes friction as √(f₁f₂); rapier's product rule on √f gives exactly that.
fn friction(c: ColliderBuilder, f: f64) -> ColliderBuilder {
    c.friction(f.sqrt() as f32).friction_combine_rule(CoefficientCombineRule::Multiply)
}

impl RocketWorld {
    /// Build the world with the vehicle upright in its flight configuration (legs on their inner
    /// stops, nozzle straight), its body origin (the base centre) at (`origin_x`, `origin_z`), at
    /// rest, tanks full, the barge level.
    ///
    /// # Errors
    /// An invalid parameter.
    pub fn new(
        wp: &WorldParams,
        vp: &VehicleParams,
        preset: Preset,
        origin_x: f64,
        origin_z: f64,
    ) -> Result<Self, gnc::config::InvalidField> {
        wp.validate().map_err(|e| e.within("world"))?;
        vp.validate().map_err(|e| e.within("vehicle"))?;
        let mut ip = IntegrationParameters { dt: wp.dt_s as f32, ..IntegrationParameters::default() };
        ip.num_solver_iterations = wp.solver_substeps;
        ip.num_internal_pgs_iterations = wp.pgs_iterations;
        ip.warmstart_joints = true;

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = ImpulseJointSet::new();
        let vg = InteractionGroups::new(VEHICLE, SCENERY, InteractionTestMode::And);
        let sg = InteractionGroups::new(SCENERY, VEHICLE, InteractionTestMode::And);
        // Continuous collision for the legs, which meet the deck first and fast (23 m/s in the
        // free falls: 0.4 m a step against a 0.2 m slab).
        let dynamic = |ccd: bool| RigidBodyBuilder::dynamic().can_sleep(false).ccd_enabled(ccd);

        // Body: its collider carries no mass; the mass properties are set from the fuel state.
        let (bw, bh) = (vp.body_width_m, vp.body_height_m);
        let body = bodies.insert(dynamic(false).translation(v2(origin_x, origin_z)).build());
        colliders.insert_with_parent(
            friction(ColliderBuilder::cuboid((bw / 2.0) as f32, (bh / 2.0) as f32), vp.body_friction)
                .translation(v2(0.0, bh / 2.0))
                .density(0.0)
                .collision_groups(vg)
                .build(),
            body,
            &mut bodies,
        );

        // Legs [−x, +x]: joint angle q = leg − body − ref with ref = ∓reference for the ±x leg.
        // Box2D stops a joint at its limits but corrects positions only beyond the limit plus
        // its slop: the original's legs, created 2° inside the inner stop, fly there. Rapier has
        // no slop, so the inner limit is the flight angle and the outer one the true stop.
        let (lw, ll) = (vp.leg_width_m, vp.leg_length_m);
        let mut legs = [body; 2];
        for (i, s) in [-1.0f64, 1.0].into_iter().enumerate() {
            let reference = -s * vp.leg_reference_rad;
            let q = s * (vp.leg_angle_min_rad - vp.joint_slop_rad);
            let alpha = q + reference;
            let hinge = [s * vp.leg_hinge_x_m, vp.leg_hinge_z_m];
            let anchor = [-s * vp.leg_anchor_x_m, vp.leg_anchor_z_m];
            let ra = rotate(alpha, anchor);
            let c = [hinge[0] - ra[0], hinge[1] - ra[1]];
            let leg = bodies.insert(
                dynamic(true)
                    .translation(v2(origin_x + c[0], origin_z + c[1]))
                    .rotation(alpha as f32)
                    .build(),
            );
            colliders.insert_with_parent(
                friction(ColliderBuilder::cuboid((lw / 2.0) as f32, (ll / 2.0) as f32), vp.leg_friction)
                    .density(vp.density_kg_m2 as f32)
                    .collision_groups(vg)
                    .build(),
                leg,
                &mut bodies,
            );
            let (lo, hi) = (vp.leg_angle_min_rad - vp.joint_slop_rad, vp.leg_angle_max_rad);
            let lim = if s < 0.0 { [-hi as f32, -lo as f32] } else { [lo as f32, hi as f32] };
            let mut j = RevoluteJointBuilder::new()
                .limits(lim)
                .motor_model(MotorModel::AccelerationBased)
                .motor_velocity((-s * vp.leg_motor_speed_rad_s) as f32, HARD_MOTOR)
                .motor_max_force(vp.leg_max_torque_nm as f32)
                .contacts_enabled(false)
                .build();
            j.data.set_local_frame1(Pose::new(v2(hinge[0], hinge[1]), reference as f32));
            j.data.set_local_frame2(Pose::new(v2(anchor[0], anchor[1]), 0.0));
            joints.insert(body, leg, j, true);
            legs[i] = leg;
        }

        // Nozzle: origin at its base, pivot `nozzle_pivot_m` up it at the body origin.
        let (nw, nl, np) = (vp.nozzle_width_m, vp.nozzle_length_m, vp.nozzle_pivot_m);
        let nozzle = bodies.insert(dynamic(false).translation(v2(origin_x, origin_z - np)).build());
        colliders.insert_with_parent(
            friction(ColliderBuilder::cuboid((nw / 2.0) as f32, (nl / 2.0) as f32), vp.body_friction)
                .translation(v2(0.0, nl / 2.0))
                .density(vp.density_kg_m2 as f32)
                .collision_groups(vg)
                .build(),
            nozzle,
            &mut bodies,
        );
        let builder = RevoluteJointBuilder::new()
            .local_anchor1(v2(0.0, 0.0))
            .local_anchor2(v2(0.0, np))
            .motor_model(MotorModel::ForceBased)
            .motor_max_force(vp.nozzle_max_torque_nm as f32)
            .contacts_enabled(false);
        // Thesis: the nozzle is set every step and a motor at zero speed holds it (no limit: the
        // original's limit lets it rest at the clip); physical: a position servo within limits.
        let nj = match preset {
            Preset::Thesis => builder.motor_velocity(0.0, HARD_MOTOR).build(),
            Preset::Physical => {
                let lim = vp.gimbal_limit_rad as f32;
                builder
                    .limits([-lim, lim])
                    .motor(0.0, 0.0, vp.gimbal_stiffness_nm_rad as f32, vp.gimbal_damping_nms_rad as f32)
                    .build()
            }
        };
        let nozzle_joint = joints.insert(body, nozzle, nj, true);

        // Barge: kinematic, origin at the deck centre on its surface; a slab below the surface.
        let barge_state = BargeState::level(wp);
        let th = wp.deck_thickness_m;
        let barge = bodies.insert(
            RigidBodyBuilder::kinematic_position_based()
                .translation(v2(barge_state.centre_x_m, barge_state.centre_height_m()))
                .build(),
        );
        colliders.insert_with_parent(
            friction(
                ColliderBuilder::cuboid((wp.deck_width_m() / 2.0) as f32, (th / 2.0) as f32),
                wp.deck_friction,
            )
            .translation(v2(0.0, -th / 2.0))
            .collision_groups(sg)
            .build(),
            barge,
            &mut bodies,
        );
        // Sea floor: the original's terrain, stretched to the world's width.
        let sx = wp.width_m / 33.0;
        let pts: Vec<Vector> = SEA_PROFILE_M.iter().map(|p| v2(p[0] * sx, p[1])).collect();
        let sea = bodies.insert(RigidBodyBuilder::fixed().build());
        colliders.insert_with_parent(
            friction(ColliderBuilder::polyline(pts, None), wp.sea_friction).collision_groups(sg).build(),
            sea,
            &mut bodies,
        );

        let fuel0 = vp.initial_fuel_kg();
        let m0 = vp.body_mass_kg();
        let mut w = Self {
            wp: wp.clone(),
            vp: vp.clone(),
            preset,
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
            h: Handles { body, legs, nozzle, barge, nozzle_joint },
            fuel_kg: fuel0,
            fuel0_kg: fuel0,
            body_mass_kg: m0,
            inertia_origin0: m0 * (bw * bw + bh * bh) / 12.0 + m0 * (bh / 2.0).powi(2),
            time_s: 0.0,
            gimbal_ref_rad: 0.0,
            gimbal_rate_ref: 0.0,
            barge: barge_state,
            last: ThrustReport::default(),
            contacts: Contacts::default(),
            sleep_s: [0.0; 4],
            near: false,
            resting_steps: 0,
        };
        w.set_body_mass(m0);
        Ok(w)
    }
}
