//! The `tether-estimation` scenario: the default run, determinism, fault rejection, bad input.

use gnc_tether::scenario::{FilterKind, ReelProfile, TetherEstimation};

fn short() -> TetherEstimation {
    TetherEstimation { duration_orbits: 0.25, ..Default::default() }
}

#[test]
fn default_scenario_runs_and_estimates_the_libration() {
    let s: TetherEstimation = toml::from_str("").unwrap();
    assert_eq!(s, TetherEstimation::default());
    let (sum, out) = short().run("t", 3).unwrap();
    assert_eq!(sum.kind, "tether-estimation");
    for f in
        ["estimate.csv", "innovations.csv", "theta.svg", "theta_error.svg", "length_error.svg", "tension.svg"]
    {
        assert!(sum.files.iter().any(|x| x == f), "{f} missing: {:?}", sum.files);
    }
    assert_eq!(out.names(), sum.files);
    let m = &sum.metrics;
    eprintln!("{:#?} {:#?}", sum.metrics, sum.counts);
    // GPS (≈ 1.4 m white, 2.4 m correlated relative error) and a 1 Hz tension vector
    // (σ 0.05 N on ≈ 9 N) fix the libration to ~1e-4 rad and the length to ~1 m.
    assert!(m["rms_theta_err_rad"] < 1e-3, "{}", m["rms_theta_err_rad"]);
    assert!(m["rms_length_err_m"] < 5.0, "{}", m["rms_length_err_m"]);
    // One run, time-correlated: a loose consistency check around the 9 degrees of freedom.
    assert!(m["mean_nees"] > 2.0 && m["mean_nees"] < 30.0, "{}", m["mean_nees"]);
    assert!(m["theta_within_3sigma_fraction"] > 0.9);
    assert_eq!(sum.counts["rejected_measurements"], 0);
    assert!(sum.counts["gps_updates"] > 0 && sum.counts["tension_updates"] > 0);
}

#[test]
fn same_seed_same_numbers_and_glitches_are_rejected() {
    let s = TetherEstimation { duration_orbits: 0.05, nan_every: 10, ..Default::default() };
    let (a, _) = s.run("a", 9).unwrap();
    let (b, _) = s.run("a", 9).unwrap();
    assert_eq!(a.metrics, b.metrics);
    let (c, _) = s.run("a", 10).unwrap();
    assert_ne!(a.metrics, c.metrics);
    let n_t = a.counts["tension_updates"];
    assert_eq!(a.counts["rejected_measurements"], n_t / 10);
    assert!(a.metrics["rms_theta_err_rad"] < 0.05);
}

#[test]
fn other_filters_and_profiles_run() {
    for kind in [FilterKind::Srckf, FilterKind::Ukf, FilterKind::Ekf, FilterKind::CkfAdditive] {
        let mut s = TetherEstimation { duration_orbits: 0.05, ..Default::default() };
        s.filter.kind = kind;
        s.reel = ReelProfile::Exponential { rate_per_rad: 0.1 };
        let (sum, _) = s.run("k", 2).unwrap();
        assert!(sum.metrics["rms_theta_err_rad"] < 0.05, "{kind:?}: {:?}", sum.metrics);
    }
}

#[test]
fn invalid_fields_are_refused_with_their_keys() {
    let cases = [
        ("duration_orbits = 0.0", "duration_orbits"),
        ("[params]\nmother_mass_kg = -5.0", "params.mother_mass_kg"),
        ("[params]\ntether_density_kg_per_m = 0.0", "params.tether_density_kg_per_m"),
        ("[params]\neccentricity = 1.0\ntether_density_kg_per_m = 2.5e-4", "params.eccentricity"),
        ("[gps]\nrate_hz = -1.0", "gps.rate_hz"),
        ("[multibody]\nmode = \"tension\"", "multibody.mode"),
        ("reel = { kind = \"constant_rate\", rate_m_s = -10.0 }", "reel"),
        ("[initial]\nlength_m = 0.0", "initial.length_m"),
    ];
    for (text, key) in cases {
        let s: TetherEstimation = toml::from_str(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        let e = s.validate().unwrap_err();
        assert_eq!(e.key, key, "{text}: {e}");
        assert!(s.run("x", 1).is_err());
    }
    assert!(toml::from_str::<TetherEstimation>("unknown = 1").is_err());
}
