//! The general rigid tether: limits (ρ → 0, e = 0 and φ = 0), invariants over 10 orbits,
//! agreement of the ν-domain and time-domain forms, AD, and refusal of non-physical parameters.

use gnc::dynamics::{Dynamics, jacobian_fd, linearize};
use gnc::integrate::{Dp54, Dp54Settings};
use gnc_tether::params::TetherParams;
use gnc_tether::rigid::{ClassicTether, LengthInput, RigidTether, RigidTetherReelRate, RigidTetherTime};
use nalgebra::{SVector, Vector1, Vector3, Vector4, Vector6};

/// The massless equations exactly as spec §1 writes them (independent of the crate's code).
fn massless(e: f64, nu: f64, x: &Vector6<f64>, u: &Vector3<f64>) -> Vector6<f64> {
    let (th, dth, ph, dph, lam, dlam) = (x[0], x[1], x[2], x[3], x[4], x[5]);
    let eps = 1.0 + e * nu.cos();
    let es = e * nu.sin() / eps;
    let w = dth + 1.0;
    let e4 = eps.powi(4);
    let ddth = 2.0 * w * (es + dph * ph.tan() - dlam / lam) - 3.0 * th.sin() * th.cos() / eps
        + u[1] / (lam * lam * e4 * ph.cos().powi(2));
    let ddph = 2.0 * (es - dlam / lam) * dph - (w * w + 3.0 * th.cos().powi(2) / eps) * ph.sin() * ph.cos()
        + u[2] / (lam * lam * e4);
    let ddl = 2.0 * es * dlam
        + lam * (dph * dph + w * w * ph.cos().powi(2) + (3.0 * (th.cos() * ph.cos()).powi(2) - 1.0) / eps)
        - u[0] / e4;
    Vector6::new(dth, ddth, dph, ddph, dlam, ddl)
}

fn states() -> Vec<(f64, Vector6<f64>, Vector3<f64>)> {
    let mut v = Vec::new();
    for k in 0..25 {
        let s = k as f64;
        v.push((
            0.37 * s,
            Vector6::new(
                0.9 * (0.3 * s).sin(),
                0.4 * (0.7 * s).cos(),
                0.5 * (1.1 * s).sin(),
                0.2 * (0.5 * s).cos(),
                0.2 + 0.05 * s,
                0.1 * (0.9 * s).sin(),
            ),
            Vector3::new(2.0 + (0.2 * s).sin(), 0.1 * (0.4 * s).cos(), -0.05 * s.sin()),
        ));
    }
    v
}

#[test]
fn massless_limit_equals_the_massless_equations() {
    for e in [0.0, 0.05, 0.3] {
        let p0 = TetherParams { eccentricity: e, altitude_m: 3000e3, ..TetherParams::default() };
        let exact = RigidTether::new(&p0, LengthInput::Tension).unwrap();
        for (nu, x, u) in states() {
            let d = exact.f(nu, &x, &u) - massless(e, nu, &x, &u);
            assert!(d.amax() < 1e-12, "rho = 0, e = {e}: {d}");
        }
        // ρ → 0: the difference vanishes linearly in ρ.
        let mut prev = f64::INFINITY;
        for rho in [1e-3, 1e-5, 1e-7, 1e-9, 1e-18] {
            let m =
                RigidTether::new(&TetherParams { tether_density_kg_per_m: rho, ..p0 }, LengthInput::Tension)
                    .unwrap();
            let worst = states()
                .iter()
                .map(|(nu, x, u)| (m.f(*nu, x, u) - massless(e, *nu, x, u)).amax())
                .fold(0.0, f64::max);
            assert!(worst < prev, "not converging at rho = {rho}");
            // |Δf| ≤ C ρ L_ref / m2 with C = O(10) for these states.
            assert!(worst < 50.0 * rho * p0.l_ref_m / p0.sub_mass_kg + 1e-12, "rho = {rho}: {worst}");
            prev = worst;
        }
        assert!(prev < 1e-12);
    }
}

#[test]
fn circular_planar_massless_case_is_the_classic_model() {
    let m = RigidTether::new(&TetherParams::default(), LengthInput::Tension).unwrap();
    for (nu, x, u) in states() {
        let x6 = Vector6::new(x[0], x[1], 0.0, 0.0, x[4], x[5]);
        let f6 = m.f(nu, &x6, &Vector3::new(u[0], 0.0, 0.0));
        let f4 = ClassicTether.f(nu, &Vector4::new(x[0], x[1], x[4], x[5]), &Vector1::new(u[0]));
        let d = Vector4::new(f6[0] - f4[0], f6[1] - f4[1], f6[4] - f4[2], f6[5] - f4[3]);
        assert!(d.amax() < 1e-12, "{d}");
        assert_eq!((f6[2], f6[3]), (0.0, 0.0));
    }
}

fn integrate6(
    m: &RigidTether,
    x0: Vector6<f64>,
    nu_end: f64,
    u: Vector3<f64>,
    every: f64,
) -> Vec<Vector6<f64>> {
    let f = |nu: f64, x: &Vector6<f64>| m.f(nu, x, &u);
    let settings = Dp54Settings { rtol: 1e-12, atol: 1e-13, ..Default::default() };
    let mut ode = Dp54::new(0.0, x0, settings).unwrap();
    let mut out = vec![x0];
    let mut t = 0.0;
    while t < nu_end - 1e-9 {
        t = (t + every).min(nu_end);
        ode.integrate_to(&f, t, &mut []).unwrap();
        out.push(*ode.y());
    }
    out
}

#[test]
fn libration_energy_is_conserved_at_constant_length_over_ten_orbits() {
    // Reel acceleration 0 and Λ' = 0 hold Λ constant; then θ'' = −3 sinθ cosθ.
    let m = RigidTether::new(&TetherParams::default(), LengthInput::ReelAcceleration).unwrap();
    let x0 = Vector6::new(0.6, 0.3, 0.0, 0.0, 0.8, 0.0);
    let energy = |x: &Vector6<f64>| 0.5 * x[1] * x[1] + 1.5 * x[0].sin().powi(2);
    let e0 = energy(&x0);
    let traj = integrate6(&m, x0, 20.0 * std::f64::consts::PI, Vector3::zeros(), 0.5);
    let drift = traj.iter().map(|x| (energy(x) - e0).abs()).fold(0.0, f64::max);
    // rtol 1e-12 per step, ~10⁴ steps: the drift is bounded by ~steps·tol·|E|.
    assert!(drift < 1e-9 * e0.max(1.0), "energy drift {drift:e}");
    assert!(traj.iter().all(|x| (x[4] - 0.8).abs() < 1e-12 && x[2] == 0.0));
}

#[test]
fn jacobi_integral_is_conserved_with_free_length_over_ten_orbits() {
    // Free length motion (zero tension): the CW bounded ellipse x = cos ν, y = −2 sin ν
    // (Λ from 1 to 2, θ circulating), with out-of-plane motion; with and without tether mass.
    for params in [TetherParams::default(), TetherParams::with_tether_mass()] {
        let m = RigidTether::new(&params, LengthInput::Tension).unwrap();
        let x0 = Vector6::new(0.0, -2.0, 0.05, 0.01, 1.0, 0.0);
        let j0 = m.jacobi_integral(&x0);
        let traj = integrate6(&m, x0, 20.0 * std::f64::consts::PI, Vector3::zeros(), 0.5);
        let drift = traj.iter().map(|x| (m.jacobi_integral(x) - j0).abs()).fold(0.0, f64::max);
        let scale = traj.iter().map(|x| x[4] * x[4]).fold(0.0, f64::max);
        assert!(
            drift < 1e-9 * scale,
            "rho = {}: drift {drift:e} (scale {scale})",
            params.tether_density_kg_per_m
        );
        assert!(traj.iter().all(|x| x[4] > 0.5 && x[4] < 3.0), "bounded motion expected");
    }
    // Under a constant tension u₀ its rate is the tension's power: J(ν) − J(0) = −u₀ (Λ(ν) − Λ(0)).
    for params in [TetherParams::default(), TetherParams::with_tether_mass()] {
        let m = RigidTether::new(&params, LengthInput::Tension).unwrap();
        let x0 = Vector6::new(0.1, -0.5, 0.05, 0.01, 1.0, 0.0);
        let u0 = 2.5;
        let traj = integrate6(&m, x0, 6.0, Vector3::new(u0, 0.0, 0.0), 0.5);
        for x in &traj {
            let dj = m.jacobi_integral(x) - m.jacobi_integral(&x0);
            assert!((dj + u0 * (x[4] - x0[4])).abs() < 1e-9, "{dj} vs {}", -u0 * (x[4] - x0[4]));
        }
        assert!((traj.last().unwrap()[4] - x0[4]).abs() > 0.01);
    }
}

#[test]
fn time_domain_form_agrees_with_true_anomaly_form() {
    for input in [LengthInput::Tension, LengthInput::ReelAcceleration] {
        let p = TetherParams { eccentricity: 0.1, altitude_m: 3000e3, ..TetherParams::with_tether_mass() };
        let mn = RigidTether::new(&p, input).unwrap();
        let mt = RigidTetherTime::new(&p, input).unwrap();
        let np = p.rate_scale_rad_s();
        let l = p.l_ref_m;
        // Nondimensional inputs, constant in the ν domain: u₀, Q̃.
        let un = Vector3::new(2.5, 0.02, -0.01);
        let x0n = Vector6::new(0.2, -0.05, 0.1, 0.02, 0.7, 0.01);
        // Time domain: same initial state at ν0 = 0 (ν̇ = n_p (1+e)²).
        let nud0 = np * (1.0 + p.eccentricity).powi(2);
        let x0t = SVector::<f64, 7>::from_column_slice(&[
            0.0,
            x0n[0],
            x0n[1] * nud0,
            x0n[2],
            x0n[3] * nud0,
            x0n[4] * l,
            x0n[5] * l * nud0,
        ]);
        // Dimensional inputs that equal the nondimensional ones at every instant depend on ν
        // (ν̇ changes); integrate both to the same ν with inputs recomputed along the way.
        let ms = p.reduced_mass_ref_kg();
        let ut = |x: &SVector<f64, 7>| {
            let eps = 1.0 + p.eccentricity * x[0].cos();
            let nud2 = (np * eps * eps).powi(2);
            let u0 = match input {
                LengthInput::Tension => un[0] * ms * l * np * np,
                // l̈ = L(ν̇² Λ'' + ν̈ Λ')
                LengthInput::ReelAcceleration => {
                    let nudd = -2.0 * np * p.eccentricity * x[0].sin() * eps * np * eps * eps;
                    l * (nud2 * un[0] + nudd * x[6] / (l * np * eps * eps))
                }
            };
            Vector3::new(u0, un[1] * ms * l * l * np * np, un[2] * ms * l * l * np * np)
        };
        let f = |t: f64, x: &SVector<f64, 7>| mt.f(t, x, &ut(x));
        let settings = Dp54Settings { rtol: 1e-12, atol: 1e-12, ..Default::default() };
        let mut ode = Dp54::new(0.0, x0t, settings.clone()).unwrap();
        let nu_end = 2.0;
        let mut ev = [gnc::integrate::Event::new(move |_t, x: &SVector<f64, 7>| x[0] - nu_end)];
        ode.integrate_to(&f, 10.0 * p.period_s(), &mut ev).unwrap();
        let xt = *ode.y();
        let traj = integrate6(&mn, x0n, xt[0], un, 0.5);
        let xn = traj.last().unwrap();
        let eps = 1.0 + p.eccentricity * xt[0].cos();
        let nud = np * eps * eps;
        let back = Vector6::new(xt[1], xt[2] / nud, xt[3], xt[4] / nud, xt[5] / l, xt[6] / (l * nud));
        assert!((back - xn).amax() < 1e-7, "{input:?}: {back} vs {xn}");
    }
}

#[test]
fn reel_rate_form_and_tension_output_are_consistent() {
    let p = TetherParams { eccentricity: 0.05, ..TetherParams::with_tether_mass() };
    let m = RigidTether::new(&p, LengthInput::Tension).unwrap();
    let ma = RigidTether::new(&p, LengthInput::ReelAcceleration).unwrap();
    let mr = RigidTetherReelRate::new(&p).unwrap();
    for (nu, x, u) in states() {
        let f = m.f(nu, &x, &u);
        let x5 = SVector::<f64, 5>::from_column_slice(&[x[0], x[1], x[2], x[3], x[4]]);
        let f5 = mr.f(nu, &x5, &Vector3::new(x[5], u[1], u[2]));
        for (i, j) in [(0, 0), (1, 1), (2, 2), (3, 3), (4, 4)] {
            assert!((f[i] - f5[j]).abs() < 1e-13);
        }
        // The reel-acceleration model driven by the tension model's Λ'' reproduces it, and
        // the tension output recovers the tension.
        let fa = ma.f(nu, &x, &Vector3::new(f[5], u[1], u[2]));
        assert!((fa - f).amax() < 1e-13);
        assert!((ma.tension_for(nu, &x, f[5]) - u[0]).abs() < 1e-10 * u[0].abs().max(1.0));
    }
}

#[test]
fn jacobians_by_ad_match_finite_differences() {
    let p = TetherParams { eccentricity: 0.1, altitude_m: 3000e3, ..TetherParams::with_tether_mass() };
    let m = RigidTether::new(&p, LengthInput::Tension).unwrap();
    for (nu, x, u) in states().into_iter().take(5) {
        let lin = linearize(&m, nu, &x, &u);
        let fd = jacobian_fd(|xx| m.f(nu, xx, &u), &x, 1e-6);
        assert!((lin.a - fd).amax() < 1e-6 * fd.amax().max(1.0), "{}", (lin.a - fd).amax());
        let fdu = jacobian_fd(|uu| m.f(nu, &x, uu), &u, 1e-6);
        assert!((lin.b - fdu).amax() < 1e-6 * fdu.amax().max(1.0));
    }
}

#[test]
fn non_physical_parameters_are_refused() {
    let d = TetherParams::default();
    let cases = [
        (TetherParams { mother_mass_kg: -1.0, ..d }, "mother_mass_kg"),
        (TetherParams { sub_mass_kg: 0.0, ..d }, "sub_mass_kg"),
        (TetherParams { l_ref_m: 0.0, ..d }, "l_ref_m"),
        (TetherParams { eccentricity: 1.0, ..d }, "eccentricity"),
        (TetherParams { eccentricity: 1.5, ..d }, "eccentricity"),
        (TetherParams { eccentricity: 0.5, ..d }, "eccentricity"), // perigee inside the Earth
        (TetherParams { tether_density_kg_per_m: -1e-4, ..d }, "tether_density_kg_per_m"),
        (TetherParams { altitude_m: f64::NAN, ..d }, "altitude_m"),
    ];
    for (p, key) in cases {
        let e = RigidTether::new(&p, LengthInput::Tension).unwrap_err();
        assert_eq!(e.key, key, "{e}");
        assert!(RigidTetherTime::new(&p, LengthInput::Tension).is_err());
        assert!(!e.to_string().is_empty());
    }
    // Parsed from a scenario table: defaults fill the rest, unknown keys are errors.
    let p: TetherParams = toml::from_str("eccentricity = 0.01").unwrap();
    assert_eq!(p.l_ref_m, 20e3);
    assert!(toml::from_str::<TetherParams>("mass = 1").is_err());
}
