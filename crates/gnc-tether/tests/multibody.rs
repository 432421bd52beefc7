//! The multibody tether: agreement with the rigid model for stiff segments, mass and momentum
//! through bead insertion/removal, tension never negative (slack segments), bad input refused.

use gnc::dynamics::Dynamics;
use gnc::integrate::{Dp54, Dp54Settings};
use gnc_tether::multibody::{
    InitialState, Multibody, MultibodyError, MultibodySettings, ReelCommand, ReelMode,
};
use gnc_tether::params::TetherParams;
use gnc_tether::rigid::RigidTetherReelRate;
use nalgebra::{SVector, Vector3};

fn slow_deployment() -> (TetherParams, MultibodySettings, InitialState, f64) {
    let p = TetherParams::with_tether_mass();
    let s = MultibodySettings { segment_length_m: 2000.0, ea_n: 1e5, ..Default::default() };
    let n = p.mean_motion_rad_s();
    let lam_rate = 0.02; // Λ' per rad: l̇ = 0.02 L n ≈ 0.45 m/s
    let ldot = lam_rate * p.l_ref_m * n;
    // Start at the quasi-equilibrium of constant Λ'/Λ: sin 2θ = −(4/3) Λ'/Λ.
    let theta0 = -0.5 * ((4.0 / 3.0) * lam_rate / 0.5f64).asin();
    let init = InitialState {
        nu: 0.0,
        theta: theta0,
        theta_dot: 0.0,
        phi: 0.0,
        phi_dot: 0.0,
        length: 10e3,
        length_dot: ldot,
    };
    (p, s, init, ldot)
}

/// With EA = 1e5 N and 4–5 beads, over one orbit of a reel-rate deployment from 10 km at
/// Λ' = 0.02, the chord's θ and Λ follow the rigid model (same ρ, same reel rate) within:
///
/// Λ: the elastic stretch ε = T/EA changes the chord by |Δε|·Λ + ε·ΔΛ_reel ≤ 2 T_max Λ_max/EA
///    (T_max from the rigid model's tension along the run); plus the chord shortening of the
///    bent line, Σ δ_k²/(2ℓ) for transverse bead offsets δ_k ≲ θ_max·ℓ·(reel lag), bounded
///    by N ℓ θ_max² / (2 L_ref);
/// θ: the error obeys the linearised libration δθ'' + 3 cos2θ δθ = η (damping 2κΛ'/Λ ≥ 0
///    only helps), so |δθ(ν)| ≤ ∫₀^ν |sin(√3(ν−s))/√3| |η| ds ≤ η_max ν/√3 = 3.63 η_max over
///    one orbit, with η the sum of (i) the third-order gravity torque of the dumbbell,
///    (l/R)((m1−m2)/m)|sinθ (15cos²θ − 3)/2| ≤ 6 (l_max/R) θ_max, and (ii) the lumped-versus-
///    uniform mass distribution in the Coriolis term 2κΛ'/Λ(1+θ'): |Δκ| ≤ m_t/m2, so
///    ≤ 2 (m_t/m2) Λ'/Λ_min · 1.1; plus the initial mismatch |δθ₀| (zero by construction).
#[test]
fn stiff_multibody_tracks_the_rigid_model_over_one_orbit_of_slow_deployment() {
    let (p, s, init, ldot) = slow_deployment();
    let mut mb = Multibody::new(&p, &s, &init, ReelCommand::ReelRate(ldot)).unwrap();
    let n = p.mean_motion_rad_s();
    let rigid = RigidTetherReelRate::new(&p).unwrap();
    let lam_rate = ldot / (p.l_ref_m * n);
    let u = Vector3::new(lam_rate, 0.0, 0.0);
    let x0 = SVector::<f64, 5>::from_column_slice(&[init.theta, 0.0, 0.0, 0.0, init.length / p.l_ref_m]);
    let f = |nu: f64, x: &SVector<f64, 5>| rigid.f(nu, x, &u);
    let mut ode =
        Dp54::new(0.0, x0, Dp54Settings { rtol: 1e-11, atol: 1e-12, ..Default::default() }).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    let (mut theta_max, mut lam_max, mut t_max) = (0.0f64, 0.0f64, 0.0f64);
    let tr =
        gnc_tether::rigid::RigidTether::new(&p, gnc_tether::rigid::LengthInput::ReelAcceleration).unwrap();
    let steps = 200;
    let period = p.period_s();
    for k in 1..=steps {
        let t = period * k as f64 / steps as f64;
        mb.advance(t, ReelCommand::ReelRate(ldot)).unwrap();
        ode.integrate_to(&f, n * t, &mut []).unwrap();
        let xr = *ode.y();
        let (th, _ph, l) = mb.libration();
        worst.0 = worst.0.max((th - xr[0]).abs());
        worst.1 = worst.1.max((l / p.l_ref_m - xr[4]).abs());
        theta_max = theta_max.max(xr[0].abs());
        lam_max = lam_max.max(xr[4]);
        let x6 = SVector::<f64, 6>::new(xr[0], xr[1], 0.0, 0.0, xr[4], lam_rate);
        t_max = t_max.max(tr.tension_for(n * t, &x6, 0.0) * p.tension_scale_n());
        assert!(mb.segment_tensions().iter().all(|&t| t >= 0.0));
    }
    assert!(mb.counts().insertions >= 1, "the run must cross a bead insertion");
    let mt = p.tether_density_kg_per_m * lam_max * p.l_ref_m;
    let r = p.semi_major_axis_m();
    let nb = mb.beads() as f64;
    let bound_lam =
        2.0 * t_max * lam_max / s.ea_n + nb * s.segment_length_m * theta_max.powi(2) / (2.0 * p.l_ref_m);
    let eta = 6.0 * lam_max * p.l_ref_m / r * theta_max + 2.0 * (mt / p.sub_mass_kg) * lam_rate / 0.5 * 1.1;
    let bound_theta = 2.0 * std::f64::consts::PI / 3f64.sqrt() * eta;
    eprintln!(
        "max |Δθ| = {:.3e} (bound {bound_theta:.3e}), max |ΔΛ| = {:.3e} (bound {bound_lam:.3e}); T_max = {t_max:.2} N, θ_max = {theta_max:.4}, beads {nb}, steps {}",
        worst.0,
        worst.1,
        mb.stats().accepted
    );
    assert!(worst.0 < bound_theta, "θ error {} above the bound {bound_theta}", worst.0);
    assert!(worst.1 < bound_lam, "Λ error {} above the bound {bound_lam}", worst.1);
}

#[test]
fn mass_is_conserved_and_tension_never_negative_through_reeling() {
    // Pay out fast from rest (segment 0 goes slack, then snaps taut), then reel in past
    // several bead removals.
    let p = TetherParams::with_tether_mass();
    let s = MultibodySettings { segment_length_m: 1000.0, ..Default::default() };
    let init = InitialState {
        nu: 0.0,
        theta: 0.1,
        theta_dot: 0.0,
        phi: 0.02,
        phi_dot: 0.0,
        length: 5e3,
        length_dot: 0.0,
    };
    let mut mb = Multibody::new(&p, &s, &init, ReelCommand::ReelRate(3.0)).unwrap();
    let m0 = mb.total_mass();
    let deployed0 = mb.deployed_length();
    assert!((m0 - p.total_mass_kg()).abs() < 1e-9);
    let mut t = 0.0;
    let mut min_tension = f64::INFINITY;
    for (rate, dur) in [(3.0, 600.0), (-3.0, 1800.0)] {
        let end = t + dur;
        while t < end {
            t += 5.0;
            mb.advance(t, ReelCommand::ReelRate(rate)).unwrap();
            let ts = mb.segment_tensions();
            min_tension = min_tension.min(ts.iter().copied().fold(f64::INFINITY, f64::min));
            assert!((mb.total_mass() - m0).abs() < 1e-9 * m0, "mass changed at t = {t}");
            assert!(mb.masses().iter().all(|&m| m > 0.0));
        }
    }
    let c = mb.counts();
    assert!(c.insertions >= 1 && c.removals >= 3, "{c:?}");
    assert!(c.slack_events >= 1, "the fast payout must slacken segment 0: {c:?}");
    assert!(min_tension >= 0.0 && min_tension == 0.0, "min tension {min_tension} (slack expected)");
    // Reeled length is the commanded history (exact: l̇₀ is prescribed).
    let expected = deployed0 + 3.0 * 600.0 - 3.0 * 1800.0;
    assert!((mb.deployed_length() - expected).abs() < 1e-6, "{} vs {expected}", mb.deployed_length());
}

#[test]
fn bad_input_is_refused() {
    let (p, s, init, ldot) = slow_deployment();
    assert!(
        Multibody::new(&TetherParams::default(), &s, &init, ReelCommand::ReelRate(ldot)).is_err(),
        "ρ = 0"
    );
    let bad = MultibodySettings { remove_ratio: 0.6, ..s };
    assert_eq!(
        Multibody::new(&p, &bad, &init, ReelCommand::ReelRate(ldot)).err().unwrap().key,
        "multibody.remove_ratio"
    );
    let bad_init = InitialState { length: 0.0, ..init };
    assert!(Multibody::new(&p, &s, &bad_init, ReelCommand::ReelRate(ldot)).is_err());
    let mut mb = Multibody::new(&p, &s, &init, ReelCommand::ReelRate(ldot)).unwrap();
    assert!(matches!(mb.advance(10.0, ReelCommand::Tension(1.0)), Err(MultibodyError::ModeMismatch { .. })));
    assert!(matches!(
        mb.advance(10.0, ReelCommand::ReelRate(f64::NAN)),
        Err(MultibodyError::InvalidInput(_))
    ));
    mb.advance(10.0, ReelCommand::ReelRate(ldot)).unwrap();
    assert!(matches!(mb.advance(5.0, ReelCommand::ReelRate(ldot)), Err(MultibodyError::InvalidInput(_))));
    // The other control modes run.
    for (mode, cmd) in [
        (ReelMode::Tension, ReelCommand::Tension(3.0)),
        (ReelMode::ReelAcceleration, ReelCommand::ReelAcceleration(0.0)),
    ] {
        let s2 = MultibodySettings { mode, ..s };
        let mut mb = Multibody::new(&p, &s2, &init, cmd).unwrap();
        mb.advance(200.0, cmd).unwrap();
        let tv = mb.tension_vector();
        assert!(tv.norm() > 0.0 && tv.x > 0.0, "{mode:?}: {tv}");
        if mode == ReelMode::Tension {
            assert!((tv.norm() - 3.0).abs() < 1e-12);
        }
    }
}

/// On an eccentric reference orbit (e = 0.1) at constant length the libration is forced by the
/// orbit (θ'' = 2(θ'+1) e sinν/ε − 3 sinθ cosθ/ε, independent of the masses), which exercises
/// the frame terms Ṙ, ω̇ of the multibody equations. With Λ' = 0 the only error source of the
/// bound above is the third-order gravity, η ≤ 6 (l/R_p) θ_max (R_p the perigee radius), so
/// |δθ| ≤ (2π/√3) η over one orbit; Λ moves only by the stretch change, ≤ 2 T_max Λ/EA.
#[test]
fn eccentric_reference_orbit_forced_libration_matches_the_rigid_model() {
    let p = TetherParams { eccentricity: 0.1, altitude_m: 3000e3, ..TetherParams::with_tether_mass() };
    let s = MultibodySettings { segment_length_m: 2500.0, ..Default::default() };
    let init = InitialState {
        nu: 0.0,
        theta: 0.0,
        theta_dot: 0.0,
        phi: 0.0,
        phi_dot: 0.0,
        length: 10e3,
        length_dot: 0.0,
    };
    let mut mb = Multibody::new(&p, &s, &init, ReelCommand::ReelRate(0.0)).unwrap();
    let rigid = RigidTetherReelRate::new(&p).unwrap();
    let u = Vector3::zeros();
    let f = |nu: f64, x: &SVector<f64, 5>| rigid.f(nu, x, &u);
    let x0 = SVector::<f64, 5>::from_column_slice(&[0.0, 0.0, 0.0, 0.0, 0.5]);
    let mut ode =
        Dp54::new(0.0, x0, Dp54Settings { rtol: 1e-11, atol: 1e-12, ..Default::default() }).unwrap();
    let (mut worst, mut worst_l, mut theta_max) = (0.0f64, 0.0f64, 0.0f64);
    let period = p.period_s();
    for k in 1..=100 {
        mb.advance(period * k as f64 / 100.0, ReelCommand::ReelRate(0.0)).unwrap();
        ode.integrate_to(&f, mb.true_anomaly(), &mut []).unwrap();
        let (th, _, l) = mb.libration();
        worst = worst.max((th - ode.y()[0]).abs());
        worst_l = worst_l.max((l / p.l_ref_m - 0.5).abs());
        theta_max = theta_max.max(ode.y()[0].abs());
    }
    assert!(
        (mb.true_anomaly() - 2.0 * std::f64::consts::PI).abs() < 1e-6,
        "ν after one period {}",
        mb.true_anomaly()
    );
    let rp = p.semi_major_axis_m() * (1.0 - p.eccentricity);
    let bound = 2.0 * std::f64::consts::PI / 3f64.sqrt() * 6.0 * (10e3 / rp) * theta_max;
    // T ≤ 4 m* n_p² (1+e)⁴ l: the stretch bound on Λ.
    let t_max =
        4.0 * p.reduced_mass_ref_kg() * p.rate_scale_rad_s().powi(2) * (1.0 + p.eccentricity).powi(4) * 10e3;
    let bound_l = 2.0 * t_max * 0.5 / s.ea_n;
    eprintln!(
        "eccentric: |Δθ| {worst:.3e} (bound {bound:.3e}, θ_max {theta_max:.3}), |ΔΛ| {worst_l:.2e} (bound {bound_l:.2e})"
    );
    assert!(theta_max > 0.05, "the orbit must force a libration");
    assert!(worst < bound && worst_l < bound_l);
}
