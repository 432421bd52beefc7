//! The design model against the simulator, and the three linearisations against each other.

use gnc::dynamics::Dynamics;
use gnc_rocket::model::{
    DesignModel, FdSteps, SmallAngleModel, linearize_ad, linearize_physics_fd, linearize_small_angle,
    physics_rates,
};
use gnc_rocket::params::{Preset, VehicleParams, WorldParams};
use gnc_rocket::world::RocketWorld;
use nalgebra::SVector;

/// The physical preset: its continuous throttle and servo gimbal give every thrust and gimbal
/// angle of the grid (the thesis preset's engine cannot give less than 259 N).
fn world() -> RocketWorld {
    RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), Preset::Physical, 16.5, 15.0)
        .unwrap()
}

#[test]
fn parameters_are_read_from_the_rapier_bodies() {
    let w = world();
    let d = DesignModel::from_world(&w);
    let m = w.vehicle_mass();
    assert_eq!(d.mass_kg, m.mass_kg);
    assert_eq!(d.inertia_kgm2, m.inertia_kgm2);
    // The original's 30.58 kg: body 25.22, legs 2 × 1.89, nozzle 1.58.
    assert!((d.mass_kg - 30.582).abs() < 1e-3);
    // Centre of mass above the pivot, below the side thrusters at 7.4 m.
    assert!((d.l1_m + d.l2_m - 7.4).abs() < 1e-12);
    assert!(d.l1_m > 2.5 && d.l1_m < 3.8, "{}", d.l1_m);
    // J of a 30.6 kg assembly ~7.6 m long: between the body's own ml²/12 and twice it.
    let body_j = 25.222 * (7.567f64.powi(2) + 0.667f64.powi(2)) / 12.0;
    assert!(d.inertia_kgm2 > body_j && d.inertia_kgm2 < 2.0 * body_j, "{}", d.inertia_kgm2);
}

#[test]
fn design_model_accelerations_match_the_simulator_near_upright() {
    let w = world();
    let d = DesignModel::from_world(&w);
    let mut worst: f64 = 0.0;
    for th_deg in [-3.0f64, 0.0, 3.0] {
        for phi_deg in [-5.0f64, 0.0, 5.0] {
            for fe in [150.0, 300.0, 450.0] {
                for fs in [-20.0, 0.0, 20.0] {
                    let x = SVector::<f64, 6>::new(16.5, 15.0, 0.5, -2.0, th_deg.to_radians(), 0.02);
                    let u = SVector::<f64, 3>::new(fe, fs, phi_deg.to_radians());
                    let sim = physics_rates(&w, &x, &u);
                    let model = d.f(0.0, &x, &u);
                    // Relative to the sum of the magnitudes of the terms that make each
                    // acceleration (so cancelling terms do not make the reference vanish).
                    let (th, phi, m, j) = (x[4], u[2], d.mass_kg, d.inertia_kgm2);
                    let scale = [
                        (fe * (phi - th).sin().abs() + fs.abs()) / m,
                        (fe + fs.abs() * th.abs().sin()) / m + d.gravity_m_s2,
                        (fe * d.l1_m * phi.sin().abs() + fs.abs() * d.l2_m) / j,
                    ];
                    for (k, i) in [2usize, 3, 5].into_iter().enumerate() {
                        // Floor: the smallest control authority of the grid (150 N at 5°).
                        let s5 = 150.0 * 5f64.to_radians().sin();
                        let floor = [s5 / m, d.gravity_m_s2, s5 * d.l1_m / j][k];
                        let err = (sim[i] - model[i]).abs() / scale[k].max(floor);
                        worst = worst.max(err);
                        assert!(
                            err < 0.02,
                            "θ {th_deg}° φ {phi_deg}° F_E {fe} F_S {fs}: component {i} sim {} model {}",
                            sim[i],
                            model[i]
                        );
                    }
                    // Kinematic rows reproduce the state's velocities.
                    assert!((sim[0] - x[2]).abs() < 1e-5 && (sim[1] - x[3]).abs() < 1e-5);
                    assert!((sim[4] - x[5]).abs() < 1e-5);
                }
            }
        }
    }
    eprintln!("worst relative acceleration error {worst}");
}

#[test]
fn three_linearisations_agree() {
    let w = world();
    let d = DesignModel::from_world(&w);
    let x = SVector::<f64, 6>::new(16.5, 15.0, 0.0, 0.0, 0.0, 0.0);
    let u = d.hover_input();
    let ad = linearize_ad(&d, &x, &u);
    let an = linearize_small_angle(&d, &x, &u);
    // At upright hover the small-angle Jacobian is exact.
    assert!((ad.a - an.a).abs().max() < 1e-12, "{}\n{}", ad.a, an.a);
    assert!((ad.b - an.b).abs().max() < 1e-12, "{}\n{}", ad.b, an.b);
    assert!(ad.f0.abs().max() < 1e-12, "hover is an equilibrium: {}", ad.f0);
    // The small-angle form's AD Jacobian equals its hand-written one everywhere.
    let x2 = SVector::<f64, 6>::new(10.0, 12.0, 1.0, -3.0, 0.05, 0.1);
    let u2 = SVector::<f64, 3>::new(280.0, 12.0, -0.08);
    let sa = gnc::dynamics::linearize(&SmallAngleModel(d), 0.0, &x2, &u2);
    let an2 = linearize_small_angle(&d, &x2, &u2);
    assert!((sa.a - an2.a).abs().max() < 1e-12 && (sa.b - an2.b).abs().max() < 1e-12);
    // Through the physics (thesis method, large input steps): each row predicts the same
    // acceleration change for typical deviations (1 m, 1 m/s, 0.1 rad, 0.1 rad/s, 100 N, 20 N,
    // 0.1 rad) within 3 % of that row's typical magnitude.
    let fd = linearize_physics_fd(&w, &x, &u, &FdSteps::default());
    let dx = [1.0, 1.0, 1.0, 1.0, 0.1, 0.1];
    let du = [100.0, 20.0, 0.1];
    for r in 0..6 {
        let size: f64 = (0..6).map(|c| ad.a[(r, c)].abs() * dx[c]).sum::<f64>()
            + (0..3).map(|c| ad.b[(r, c)].abs() * du[c]).sum::<f64>();
        let diff: f64 = (0..6).map(|c| (ad.a[(r, c)] - fd.a[(r, c)]).abs() * dx[c]).sum::<f64>()
            + (0..3).map(|c| (ad.b[(r, c)] - fd.b[(r, c)]).abs() * du[c]).sum::<f64>();
        assert!(
            diff <= 0.03 * size,
            "row {r}: AD vs physics FD differ by {diff} (row size {size})\nAD A {}\nFD A {}\nAD B {}\nFD B {}",
            ad.a,
            fd.a,
            ad.b,
            fd.b
        );
    }
    // Key entries, explicitly.
    let j = d.inertia_kgm2;
    assert!((fd.b[(2, 2)] - u[0] / d.mass_kg).abs() / (u[0] / d.mass_kg) < 0.03);
    assert!((fd.b[(5, 2)] - u[0] * d.l1_m / j).abs() / (u[0] * d.l1_m / j) < 0.03);
    assert!((fd.b[(5, 1)] + d.l2_m / j).abs() / (d.l2_m / j) < 0.03);
    assert!((fd.a[(2, 4)] + u[0] / d.mass_kg).abs() / (u[0] / d.mass_kg) < 0.03);
}

#[test]
fn physics_fd_steps_over_the_thesis_engines_discontinuities() {
    // The thesis preset at its thrust floor with the side thrusters off: a plain central
    // difference would step through the floor (0 below F₁/2) and inside the dead zone (no
    // thrust) and measure the jumps. The secants are moved where the engines respond smoothly,
    // so the input columns are the flight gains: ∂z̈/∂F_E = 1/m upright, the side thrust's push and
    // torque −l₂/J, the gimbal's F_E/m and F_E l₁/J — each within 3 % of the AD Jacobian.
    let w = RocketWorld::new(&WorldParams::default(), &VehicleParams::default(), Preset::Thesis, 16.5, 15.0)
        .unwrap();
    let d = DesignModel::from_world(&w);
    let floor = 0.5 * w.vehicle_params().main_thrust_n;
    let x = SVector::<f64, 6>::new(16.5, 15.0, 0.0, 0.0, 0.0, 0.0);
    let u = SVector::<f64, 3>::new(floor, 0.0, 0.0);
    let ad = linearize_ad(&d, &x, &u);
    let fd = linearize_physics_fd(&w, &x, &u, &FdSteps::default());
    for (r, c) in [(3, 0), (2, 1), (5, 1), (2, 2), (5, 2)] {
        let rel = (fd.b[(r, c)] - ad.b[(r, c)]).abs() / ad.b[(r, c)].abs();
        assert!(rel < 0.03, "B[{r},{c}]: physics FD {} AD {}", fd.b[(r, c)], ad.b[(r, c)]);
    }
}
