//! Physics of the rapier world against closed-form results and the design model.

use gnc_rocket::model::DesignModel;
use gnc_rocket::params::{VehicleParams, WorldParams};
use gnc_rocket::world::{Actuation, RocketWorld, VehicleState};

fn world_at(z: f64, vz: f64, theta: f64, gimbal: f64) -> RocketWorld {
    let mut w = RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), 16.5, z).unwrap();
    w.set_vehicle_state(&VehicleState { x: 16.5, z, vx: 0.0, vz, theta, omega: 0.0 }, gimbal);
    w
}

#[test]
fn free_fall_follows_the_parabola_until_contact() {
    for substeps in [1, 2, 4] {
        let wp = WorldParams { solver_substeps: substeps, ..WorldParams::default() };
        let mut w = RocketWorld::new(&wp, &VehicleParams::default(), 16.5, 20.0).unwrap();
        let (z0, v0, x0) = (20.0, -5.0, 12.0);
        w.set_vehicle_state(&VehicleState { x: x0, z: z0, vx: 0.7, vz: v0, theta: 0.0, omega: 0.0 }, 0.0);
        let g = wp.gravity_m_s2;
        let mut n = 0;
        let mut worst: f64 = 0.0;
        loop {
            w.step(&Actuation::off());
            let c = w.contacts();
            if c.left_leg || c.right_leg || c.body || c.sea {
                break;
            }
            n += 1;
            let t = n as f64 * wp.dt_s;
            let s = w.vehicle_state();
            worst = worst.max((s.z - (z0 + v0 * t - 0.5 * g * t * t)).abs());
            worst = worst.max((s.x - (x0 + 0.7 * t)).abs());
            assert!((s.vz - (v0 - g * t)).abs() < 1e-3, "vz at step {n}");
        }
        // Fell about 15 m to the deck.
        assert!(n > 60, "only {n} steps before contact");
        eprintln!("free fall substeps {substeps}: worst {worst} m, {n} steps");
        assert!(worst < 1e-3, "substeps {substeps}: worst deviation {worst} m over {n} steps");
    }
}

/// Vertical acceleration of the vehicle over one step at rest upright with gimbal φ.
fn vertical_accel(throttle: f64, phi: f64) -> (f64, f64, f64) {
    let mut w = world_at(15.0, 0.0, 0.0, phi);
    let s0 = w.vehicle_state();
    w.step(&Actuation { main_throttle: throttle, gimbal_target_rad: phi, ..Actuation::off() });
    let s1 = w.vehicle_state();
    let dt = w.world_params().dt_s;
    ((s1.vz - s0.vz) / dt, w.gimbal_angle_rad(), w.vehicle_mass().mass_kg * w.world_params().gravity_m_s2)
}

#[test]
fn hover_thrust_is_weight_over_cos_phi() {
    let full = VehicleParams::default().main_thrust_n;
    for deg in [0.0f64, 5.0, 10.0, 15.0] {
        let phi = deg.to_radians();
        // z̈ is affine in the thrust: two steps give the thrust with z̈ = 0.
        let (a1, _, _) = vertical_accel(0.4, phi);
        let (a2, phi_reached, weight) = vertical_accel(0.8, phi);
        let t_zero = 0.4 + (0.0 - a1) * (0.8 - 0.4) / (a2 - a1);
        let hover_n = t_zero * full;
        let expect = weight / phi_reached.cos();
        assert!((phi_reached - phi).abs() < 2e-3, "gimbal {phi_reached} vs {phi}");
        let rel = (hover_n - expect).abs() / expect;
        eprintln!("hover φ={deg}: {hover_n} vs {expect} rel {rel}");
        assert!(rel < 0.01, "φ = {deg}°: hover thrust {hover_n} N vs W/cos φ = {expect} N ({rel})");
    }
}

#[test]
fn side_pulse_angular_impulse_matches_design_model() {
    let mut w = world_at(15.0, 0.0, 0.0, 0.0);
    let dm = DesignModel::from_world(&w);
    let vp = VehicleParams::default();
    let steps = 6;
    for _ in 0..steps {
        w.step(&Actuation { side_throttle: 1.0, ..Actuation::off() });
    }
    let s = w.vehicle_state();
    // Angular momentum of the assembly (body, legs, nozzle) about its centre of mass against the
    // design model's angular impulse −l₂ F_S T.
    let predicted = -dm.l2_m * vp.side_thrust_n * steps as f64 * w.world_params().dt_s;
    let measured = w.angular_momentum();
    // The body itself turns at the rigid-equivalent rate to within a few per cent (the legs'
    // springs take up the load).
    assert!((dm.inertia_kgm2 * s.omega - predicted).abs() / predicted.abs() < 0.05);
    let rel = (measured - predicted).abs() / predicted.abs();
    eprintln!("side pulse: {measured} vs {predicted} rel {rel}");
    assert!(rel < 0.02, "angular impulse {measured} vs {predicted} ({rel})");
    // And the lateral momentum F_S T (the pulse is sideways at the thruster station).
    let p = dm.mass_kg * s.vx;
    let p_pred = vp.side_thrust_n * steps as f64 * w.world_params().dt_s;
    assert!((p - p_pred).abs() / p_pred < 0.02, "lateral impulse {p} vs {p_pred}");
}

#[test]
fn fuel_burns_as_specified_and_thrust_stops_at_empty() {
    let vp = VehicleParams::default();
    let mut w = world_at(20.0, 0.0, 0.0, 0.0);
    let f0 = w.fuel_kg();
    assert!((f0 - 0.2 * vp.body_mass_kg()).abs() < 1e-12);
    for k in 1..=10 {
        let r = w.step(&Actuation { main_throttle: 0.5, side_throttle: -0.4, ..Actuation::off() });
        let burn = 0.009 * (50.0 * 0.5 + 0.4) / 30.0;
        assert!((r.fuel_burnt_kg - burn).abs() < 1e-15);
        assert!((w.fuel_kg() - (f0 - k as f64 * burn)).abs() < 1e-12);
    }
    // Nearly empty: one more step empties the tank, then no thrust at all.
    w.set_fuel_kg(0.004);
    let r = w.step(&Actuation { main_throttle: 1.0, ..Actuation::off() });
    assert!(r.main_n > 0.0 && (r.fuel_burnt_kg - 0.004).abs() < 1e-12);
    assert_eq!(w.fuel_kg(), 0.0);
    let s0 = w.vehicle_state();
    let r = w.step(&Actuation { main_throttle: 1.0, side_throttle: 1.0, ..Actuation::off() });
    assert_eq!((r.main_n, r.side_n, r.fuel_burnt_kg), (0.0, 0.0, 0.0));
    let s1 = w.vehicle_state();
    let g = (s1.vz - s0.vz) / w.world_params().dt_s;
    assert!((g + 9.81).abs() < 1e-3, "free fall after burnout: {g}");
}

#[test]
fn mass_and_centre_of_mass_follow_the_fuel() {
    let vp = VehicleParams::default();
    let mut w = world_at(20.0, 0.0, 0.0, 0.0);
    let m_full = w.vehicle_mass();
    let (bh, fuel0) = (vp.body_height_m, vp.initial_fuel_kg());
    let dry = vp.body_mass_kg() - fuel0;
    for frac in [1.0, 0.75, 0.5, 0.1, 0.0] {
        w.set_fuel_kg(frac * fuel0);
        let m = w.vehicle_mass();
        let fuel = frac * fuel0;
        assert!((m.mass_kg - (m_full.mass_kg - (fuel0 - fuel))).abs() < 1e-4, "mass at {frac}");
        // Body: dry rectangle (centre h/2) plus a fuel column of height h·frac (centre h·frac/2).
        let com = (dry * bh / 2.0 + fuel * bh * frac / 2.0) / (dry + fuel);
        assert!((m.body_com_body[1] - com).abs() < 1e-4, "body CoM {} vs {com}", m.body_com_body[1]);
    }
    // Burning moves the vehicle's centre of mass and changes the design model.
    w.set_fuel_kg(fuel0);
    let d_full = DesignModel::from_world(&w);
    w.set_fuel_kg(0.5 * fuel0);
    let d_half = DesignModel::from_world(&w);
    assert!(d_half.mass_kg < d_full.mass_kg - 2.0);
    assert!(d_half.l1_m < d_full.l1_m - 0.1, "{} {}", d_half.l1_m, d_full.l1_m);
}
