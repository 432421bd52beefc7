//! Physics of the rapier world against closed-form results and the design model.

use gnc_rocket::model::DesignModel;
use gnc_rocket::params::{Preset, VehicleParams, WorldParams};
use gnc_rocket::world::{Actuation, RocketWorld, VehicleState};

fn world_at(preset: Preset, z: f64, vz: f64, theta: f64, gimbal: f64) -> RocketWorld {
    let mut w =
        RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), preset, 16.5, z).unwrap();
    w.set_vehicle_state(&VehicleState { x: 16.5, z, vx: 0.0, vz, theta, omega: 0.0 }, gimbal);
    w
}

#[test]
fn free_fall_is_semi_implicit_euler_as_box2d_integrates() {
    // One substep per 1/60 s: v⁺ = v − g dt, x⁺ = x + v⁺ dt, so after n steps
    // z = z₀ + n dt v₀ − g dt² n(n+1)/2 exactly (up to f32 rounding).
    for preset in [Preset::Thesis, Preset::Physical] {
        let wp = WorldParams::default();
        let mut w = RocketWorld::new(&wp, &VehicleParams::default(), preset, 16.5, 20.0).unwrap();
        let (z0, v0, x0) = (20.0, -5.0, 12.0);
        w.set_vehicle_state(&VehicleState { x: x0, z: z0, vx: 0.7, vz: v0, theta: 0.0, omega: 0.0 }, 0.0);
        let (g, dt) = (wp.gravity_m_s2, wp.dt_s);
        let mut n = 0u32;
        let mut worst: f64 = 0.0;
        loop {
            w.step(&Actuation::off());
            let c = w.contacts();
            if c.left_leg || c.right_leg || c.body || c.sea {
                break;
            }
            n += 1;
            let nf = f64::from(n);
            let s = w.vehicle_state();
            worst = worst.max((s.z - (z0 + nf * dt * v0 - g * dt * dt * nf * (nf + 1.0) / 2.0)).abs());
            worst = worst.max((s.x - (x0 + 0.7 * nf * dt)).abs());
            assert!((s.vz - (v0 - g * nf * dt)).abs() < 1e-4, "vz at step {n}");
        }
        assert!(n > 60, "only {n} steps before contact");
        assert!(worst < 2e-4, "{preset:?}: worst deviation {worst} m over {n} steps");
    }
}

#[test]
fn hover_thrust_is_weight_over_cos_phi() {
    let full = VehicleParams::default().main_thrust_n;
    // z̈ over one step at rest upright with gimbal φ (physical preset: continuous throttle).
    let accel = |a: f64, phi: f64| {
        let mut w = world_at(Preset::Physical, 15.0, 0.0, 0.0, phi);
        let s0 = w.vehicle_state();
        w.step(&Actuation { main: a, nozzle_rad: -phi, ..Actuation::off() });
        let s1 = w.vehicle_state();
        ((s1.vz - s0.vz) / w.world_params().dt_s, w.gimbal_angle_rad(), w.vehicle_mass().mass_kg)
    };
    for deg in [0.0f64, 5.0, 10.0, 15.0] {
        let phi = deg.to_radians();
        let (a1, _, _) = accel(0.4, phi);
        let (a2, phi_reached, m) = accel(0.8, phi);
        // z̈ is affine in the thrust: two steps give the thrust with z̈ = 0.
        let hover_n = (0.4 + (0.0 - a1) * (0.8 - 0.4) / (a2 - a1)) * full;
        let expect = m * 9.81 / phi_reached.cos();
        assert!((phi_reached - phi).abs() < 2e-3, "gimbal {phi_reached} vs {phi}");
        let rel = (hover_n - expect).abs() / expect;
        assert!(rel < 0.01, "φ = {deg}°: hover thrust {hover_n} N vs W/cos φ = {expect} N ({rel})");
    }
}

#[test]
fn side_pulse_angular_impulse_matches_design_model() {
    for preset in [Preset::Thesis, Preset::Physical] {
        let mut w = world_at(preset, 15.0, 0.0, 0.0, 0.0);
        let dm = DesignModel::from_world(&w);
        let vp = VehicleParams::default();
        let steps = 6;
        for _ in 0..steps {
            w.step(&Actuation { side: 1.0, ..Actuation::off() });
        }
        let s = w.vehicle_state();
        // Angular momentum of the assembly about its centre of mass against the design model's
        // angular impulse −l₂ F_S T, and the lateral momentum F_S T.
        let t = steps as f64 * w.world_params().dt_s;
        let predicted = -dm.l2_m * vp.side_thrust_n * t;
        let rel = (w.angular_momentum() - predicted).abs() / predicted.abs();
        assert!(rel < 0.02, "{preset:?}: angular impulse {} vs {predicted} ({rel})", w.angular_momentum());
        let p = dm.mass_kg * s.vx;
        let p_pred = vp.side_thrust_n * t;
        assert!((p - p_pred).abs() / p_pred < 0.02, "{preset:?}: lateral impulse {p} vs {p_pred}");
    }
}

#[test]
fn thesis_fuel_burns_by_engine_level_and_never_cuts_the_engines() {
    let mut w = world_at(Preset::Thesis, 20.0, 0.0, 0.0, 0.0);
    let (f0, m0) = (w.fuel_kg(), w.body_mass_kg());
    assert!((f0 - 5.044444).abs() < 1e-5);
    for k in 1..=10 {
        let r = w.step(&Actuation { main: 0.5, side: -0.6, ..Actuation::off() });
        // 0.009·(50 m + s)/30 with m = 0.3·1.5 and s = 0.6.
        let burn = 0.009 * (50.0 * 0.45 + 0.6) / 30.0;
        assert!((r.fuel_burnt_kg - burn).abs() < 1e-15);
        assert!((w.fuel_kg() - (f0 - f64::from(k) * burn)).abs() < 1e-12);
        assert!((w.body_mass_kg() - (m0 - f64::from(k) * burn)).abs() < 1e-12);
    }
    // At zero fuel the original's engines keep full thrust and the body keeps losing mass.
    w.set_fuel_and_body_mass(0.0, 20.0);
    let r = w.step(&Actuation { main: 1.0, ..Actuation::off() });
    assert!((r.main_n - 518.857).abs() < 1e-3 && w.fuel_kg() == 0.0);
    assert!((w.body_mass_kg() - (20.0 - 0.009)).abs() < 1e-12);
}

#[test]
fn physical_thrust_stops_at_empty() {
    let mut w = world_at(Preset::Physical, 20.0, 0.0, 0.0, 0.0);
    w.set_fuel_kg(0.004);
    let r = w.step(&Actuation { main: 1.0, ..Actuation::off() });
    assert!(r.main_n > 0.0 && (r.fuel_burnt_kg - 0.004).abs() < 1e-12);
    assert_eq!(w.fuel_kg(), 0.0);
    let s0 = w.vehicle_state();
    let r = w.step(&Actuation { main: 1.0, side: 1.0, ..Actuation::off() });
    assert_eq!((r.main_n, r.side_n, r.fuel_burnt_kg), (0.0, 0.0, 0.0));
    let g = (w.vehicle_state().vz - s0.vz) / w.world_params().dt_s;
    assert!((g + 9.81).abs() < 1e-3, "free fall after burnout: {g}");
}

#[test]
fn mass_properties_follow_the_fuel_as_each_preset_says() {
    let vp = VehicleParams::default();
    let fuel0 = vp.initial_fuel_kg();
    let c = vp.body_height_m / 2.0;
    for preset in [Preset::Thesis, Preset::Physical] {
        let mut w = world_at(preset, 20.0, 0.0, 0.0, 0.0);
        let full = w.vehicle_mass();
        w.set_fuel_kg(0.5 * fuel0);
        let half = w.vehicle_mass();
        assert!((full.mass_kg - half.mass_kg - 0.5 * fuel0).abs() < 1e-4);
        // The body's own centre of mass stays at the box centre.
        assert!((half.body_com_body[1] - c).abs() < 1e-5);
        let d_full = DesignModel::from_world(&w);
        assert!(d_full.mass_kg < full.mass_kg - 2.0);
    }
    // Thesis: the body's inertia about its origin stays 482.2956 kg m², so about its centre of
    // mass it grows as fuel burns; physical: the central inertia scales with the mass.
    let central = |preset, frac: f64| {
        let mut w = world_at(preset, 20.0, 0.0, 0.0, 0.0);
        w.set_fuel_kg(frac * fuel0);
        let d = DesignModel::from_world(&w);
        (d.inertia_kgm2, w.body_mass_kg())
    };
    let (i1, _) = central(Preset::Thesis, 1.0);
    let (i0, _) = central(Preset::Thesis, 0.0);
    assert!(i0 > i1, "{i0} {i1}");
    let (p1, _) = central(Preset::Physical, 1.0);
    let (p0, _) = central(Preset::Physical, 0.0);
    assert!(p0 < p1, "{p0} {p1}");
}
