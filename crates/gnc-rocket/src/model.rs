//! The design model (spec §4): the vehicle as one rigid body, Newton–Euler, and its small-angle
//! form; and its linearisation three ways.
//!
//! State x = [x, z, ẋ, ż, θ, θ̇] (centre of mass, m, m/s, rad, rad/s; θ counter-clockwise),
//! input u = [F_E, F_S, φ] (main thrust N, side thrust N, gimbal rad; φ > 0 deflects the thrust
//! towards body +x, F_S > 0 pushes towards body +x):
//!
//! * nonlinear ([`DesignModel`]):
//!   m ẍ = F_E sin(φ − θ) + F_S cos θ, m z̈ = F_E cos(φ − θ) + F_S sin θ − m g,
//!   J θ̈ = F_E l₁ sin φ − F_S l₂;
//! * small-angle ([`SmallAngleModel`], sin a → a, cos a → 1, products of angles kept as the thesis):
//!   m ẍ = F_E (φ − θ) + F_S, m z̈ = F_E (1 + θ φ) + F_S θ − m g, J θ̈ = F_E l₁ φ − F_S l₂.
//!
//! The thrust acts at the nozzle exit along the nozzle axis, so its line of action passes
//! through the gimbal pivot and its lever about the centre of mass is l₁ (centre of mass to
//! pivot), not l₁ + l_n as in the thesis's equations (which treat the exit as fixed on the body
//! axis). The thesis's small-angle equations also mix sign conventions (θ clockwise in ẍ, z̈ and
//! counter-clockwise in θ̈); here one convention holds throughout. m, J, l₁ and l₂ are read from
//! the rapier bodies ([`DesignModel::from_world`]), never typed twice.
//!
//! Linearisations: [`linearize_ad`] (forward-mode AD of the nonlinear model),
//! [`linearize_small_angle`] (the analytic Jacobian of the small-angle form) and
//! [`linearize_physics_fd`] (the thesis's way: central differences through the physics, stepping
//! copies of the world once per perturbation).

use crate::world::actuators::{main_command_for, side_command_for};
use crate::world::{Actuation, RocketWorld, VehicleState};
use gnc::dynamics::{Dynamics, Linearization, linearize};
use gnc::scalar::{Scalar, cst};
use nalgebra::{SMatrix, SVector};

/// Parameters of the rigid-body design model.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DesignModel {
    /// Vehicle mass m, kg.
    pub mass_kg: f64,
    /// Moment of inertia J about the centre of mass, kg·m².
    pub inertia_kgm2: f64,
    /// l₁: centre of mass to the gimbal pivot along the body axis, m.
    pub l1_m: f64,
    /// l₂: centre of mass to the side thrusters along the body axis, m.
    pub l2_m: f64,
    /// l_n: gimbal pivot to the main force's point, m (0.333; reported for comparison with the
    /// thesis's 0.1892; it does not enter the torque, see the module docs).
    pub ln_m: f64,
    /// Gravity g, m/s².
    pub gravity_m_s2: f64,
}

impl DesignModel {
    /// Read m, J, l₁, l₂ from the world's bodies as they are now (fuel, legs, nozzle).
    pub fn from_world(w: &RocketWorld) -> Self {
        let m = w.vehicle_mass();
        let vp = w.vehicle_params();
        Self {
            mass_kg: m.mass_kg,
            inertia_kgm2: m.inertia_kgm2,
            // The pivot is the body-frame origin (base centre).
            l1_m: m.com_body[1],
            l2_m: vp.side_thruster_height_m - m.com_body[1],
            ln_m: vp.nozzle_pivot_m + vp.main_exit_offset_m,
            gravity_m_s2: w.world_params().gravity_m_s2,
        }
    }

    /// The equilibrium (hover) input upright (θ = 0, at rest): u = [m g, 0, 0].
    pub fn hover_input(&self) -> SVector<f64, 3> {
        SVector::<f64, 3>::new(self.mass_kg * self.gravity_m_s2, 0.0, 0.0)
    }
}

impl Dynamics<6, 3> for DesignModel {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 6>, u: &SVector<S, 3>) -> SVector<S, 6> {
        let m = cst::<S>(self.mass_kg);
        let (th, fe, fs, phi) = (x[4], u[0], u[1], u[2]);
        let ax = (fe * (phi - th).sin() + fs * th.cos()) / m;
        let az = (fe * (phi - th).cos() + fs * th.sin()) / m - cst::<S>(self.gravity_m_s2);
        let al =
            (fe * cst::<S>(self.l1_m) * phi.sin() - fs * cst::<S>(self.l2_m)) / cst::<S>(self.inertia_kgm2);
        SVector::<S, 6>::new(x[2], x[3], ax, az, x[5], al)
    }
}

/// The small-angle form of [`DesignModel`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmallAngleModel(pub DesignModel);

impl Dynamics<6, 3> for SmallAngleModel {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 6>, u: &SVector<S, 3>) -> SVector<S, 6> {
        let p = &self.0;
        let m = cst::<S>(p.mass_kg);
        let (th, fe, fs, phi) = (x[4], u[0], u[1], u[2]);
        let ax = (fe * (phi - th) + fs) / m;
        let az = (fe * (cst::<S>(1.0) + th * phi) + fs * th) / m - cst::<S>(p.gravity_m_s2);
        let al = (fe * cst::<S>(p.l1_m) * phi - fs * cst::<S>(p.l2_m)) / cst::<S>(p.inertia_kgm2);
        SVector::<S, 6>::new(x[2], x[3], ax, az, x[5], al)
    }
}

/// Linearise the nonlinear design model by forward-mode AD.
pub fn linearize_ad(m: &DesignModel, x: &SVector<f64, 6>, u: &SVector<f64, 3>) -> Linearization<6, 3> {
    linearize(m, 0.0, x, u)
}

/// The analytic Jacobian of the small-angle model (hand-derived from its three equations).
pub fn linearize_small_angle(
    m: &DesignModel,
    x: &SVector<f64, 6>,
    u: &SVector<f64, 3>,
) -> Linearization<6, 3> {
    let (th, fe, fs, phi) = (x[4], u[0], u[1], u[2]);
    let (mm, j) = (m.mass_kg, m.inertia_kgm2);
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    let mut b = SMatrix::<f64, 6, 3>::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(4, 5)] = 1.0;
    a[(2, 4)] = -fe / mm;
    a[(3, 4)] = (fe * phi + fs) / mm;
    b[(2, 0)] = (phi - th) / mm;
    b[(2, 1)] = 1.0 / mm;
    b[(2, 2)] = fe / mm;
    b[(3, 0)] = (1.0 + th * phi) / mm;
    b[(3, 1)] = th / mm;
    b[(3, 2)] = fe * th / mm;
    b[(5, 0)] = m.l1_m * phi / j;
    b[(5, 1)] = -m.l2_m / j;
    b[(5, 2)] = fe * m.l1_m / j;
    Linearization { f0: SmallAngleModel(*m).f(0.0, x, u), a, b }
}

/// Perturbation sizes of [`linearize_physics_fd`] (central differences).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FdSteps {
    /// Position, m (default 0.1).
    pub position_m: f64,
    /// Velocity, m/s (default 0.1).
    pub velocity_m_s: f64,
    /// Angle, rad (default 0.01).
    pub angle_rad: f64,
    /// Angular rate, rad/s (default 0.01).
    pub rate_rad_s: f64,
    /// Main thrust, N (default 50, the thesis's large step).
    pub main_n: f64,
    /// Side thrust, N (default 5).
    pub side_n: f64,
    /// Gimbal, rad (default 0.01).
    pub gimbal_rad: f64,
}

impl Default for FdSteps {
    fn default() -> Self {
        Self {
            position_m: 0.1,
            velocity_m_s: 0.1,
            angle_rad: 0.01,
            rate_rad_s: 0.01,
            main_n: 50.0,
            side_n: 5.0,
            gimbal_rad: 0.01,
        }
    }
}

/// ẋ = f(x, u) as measured by one physics step of a copy of `world` placed at state `x`
/// (absolute world coordinates) with input `u` = [F_E, F_S, φ].
///
/// Linear accelerations are (v⁺ − v)/dt of the vehicle's centre of mass (total momentum over
/// mass); the angular acceleration is (L⁺ − L)/(J dt) with L the angular momentum of the whole
/// assembly about its centre of mass and J its inertia — the rigid-body quantities of the design
/// model, unaffected by the internal joint forces between body, legs and nozzle (the body's own
/// ω jitters by a few per cent in the first step after a placement while the legs and the gimbal
/// servo take up the load). Position rates are the start-of-step velocities. Thrusts become
/// throttles of the world's engines (clamped to their ranges).
pub fn physics_rates(world: &RocketWorld, x: &SVector<f64, 6>, u: &SVector<f64, 3>) -> SVector<f64, 6> {
    let mut w = world.clone();
    let vp = w.vehicle_params().clone();
    let dt = w.world_params().dt_s;
    let s0 = VehicleState::from_array([x[0], x[1], x[2], x[3], x[4], x[5]]);
    w.set_vehicle_state(&s0, u[2]);
    let act = Actuation {
        main: main_command_for(w.preset(), &vp, u[0]),
        side: side_command_for(&vp, u[1]),
        // φ deflects the thrust towards body +x: the nozzle turns by −φ.
        nozzle_rad: -u[2],
        ..Actuation::off()
    };
    let a = w.vehicle_state();
    let (l0, j) = (w.angular_momentum(), w.vehicle_mass().inertia_kgm2);
    w.step(&act);
    let b = w.vehicle_state();
    let l1 = w.angular_momentum();
    SVector::<f64, 6>::new(a.vx, a.vz, (b.vx - a.vx) / dt, (b.vz - a.vz) / dt, a.omega, (l1 - l0) / (j * dt))
}

/// The two values of input `c` between which [`linearize_physics_fd`] takes its secant: u ± h,
/// kept where the engines respond smoothly. A step through the thesis engine's thrust floor
/// (0 below F₁/2) or into the side thrusters' dead zone measures the discontinuity, not the
/// gain: the points are moved inside [F₁/2, F₁], across the dead zone (so the secant spans
/// both sides at thrust), and inside the nozzle's range at body angle `theta`.
fn input_secant(world: &RocketWorld, theta: f64, c: usize, u: f64, h: f64) -> (f64, f64) {
    let vp = world.vehicle_params();
    let thesis = world.preset() == crate::params::Preset::Thesis;
    let (lo, hi) = match c {
        0 if thesis => (0.5 * vp.main_thrust_n, vp.main_thrust_n),
        0 => (0.0, vp.main_thrust_n),
        1 => (-vp.side_thrust_n, vp.side_thrust_n),
        _ if thesis => (theta - vp.gimbal_limit_rad, theta + vp.gimbal_limit_rad),
        _ => (-vp.gimbal_limit_rad, vp.gimbal_limit_rad),
    };
    if c == 1 && thesis {
        let dz = vp.side_dead_zone * vp.side_thrust_n;
        if u.abs() < dz + h {
            return (dz + h, -(dz + h));
        }
    }
    let (mut p, mut m) = ((u + h).min(hi), (u - h).max(lo));
    if p - m < h {
        // At a bound: one-sided, the full step inside.
        (p, m) = if p >= hi { (hi, hi - 2.0 * h) } else { (lo + 2.0 * h, lo) };
    }
    (p, m)
}

/// Linearise through the physics: central differences of [`physics_rates`] over each state and
/// input component (the thesis's method), at `x` in absolute world coordinates; the input
/// secants are kept where the engines respond smoothly (`input_secant`).
pub fn linearize_physics_fd(
    world: &RocketWorld,
    x: &SVector<f64, 6>,
    u: &SVector<f64, 3>,
    h: &FdSteps,
) -> Linearization<6, 3> {
    let hx = [h.position_m, h.position_m, h.velocity_m_s, h.velocity_m_s, h.angle_rad, h.rate_rad_s];
    let hu = [h.main_n, h.side_n, h.gimbal_rad];
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    let mut b = SMatrix::<f64, 6, 3>::zeros();
    for c in 0..6 {
        let (mut xp, mut xm) = (*x, *x);
        xp[c] += hx[c];
        xm[c] -= hx[c];
        a.set_column(c, &((physics_rates(world, &xp, u) - physics_rates(world, &xm, u)) / (2.0 * hx[c])));
    }
    for c in 0..3 {
        let (p, m) = input_secant(world, x[4], c, u[c], hu[c]);
        let (mut up, mut um) = (*u, *u);
        up[c] = p;
        um[c] = m;
        b.set_column(c, &((physics_rates(world, x, &up) - physics_rates(world, x, &um)) / (p - m)));
    }
    Linearization { f0: physics_rates(world, x, u), a, b }
}
