//! The multibody plant, the three sensors and the CKF wired by `gnc::sim::harness::simulate`
//! (the seed's Fig. 7 loop with a constant reel-rate "controller").

use gnc::estimate::Ckf;
use gnc::sim::harness::{Actuator, ComputeDelay, Controller, Sensor, SimSettings, simulate};
use gnc_tether::harness::{MultibodyPlant, TetherEstimator, process_model, to_nondim};
use gnc_tether::multibody::{InitialState, Multibody, MultibodySettings, ReelCommand, ReelMode};
use gnc_tether::params::TetherParams;
use gnc_tether::rigid::LengthInput;
use gnc_tether::scenario::TetherEstimation;
use gnc_tether::sensors::{GpsSensor, GpsSettings, ReelRateSensor, TensionSensor};
use nalgebra::{SMatrix, SVector};

struct ConstantRate(f64);
impl Controller for ConstantRate {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        10.0
    }
    fn compute(&mut self, _t: f64, _x: &[f64], u: &mut [f64]) -> Result<(), String> {
        u[0] = self.0;
        Ok(())
    }
}

#[test]
fn closed_loop_harness_estimates_the_multibody_truth() {
    let p = TetherParams::with_tether_mass();
    let rate = -2.0;
    let init = InitialState {
        nu: 0.0,
        theta: 0.05,
        theta_dot: 0.0,
        phi: 0.02,
        phi_dot: 0.0,
        length: 20e3,
        length_dot: rate,
    };
    let mb = Multibody::new(&p, &MultibodySettings::default(), &init, ReelCommand::ReelRate(rate)).unwrap();
    let mut plant = MultibodyPlant::new(mb, ReelMode::ReelRate);
    let gps = GpsSettings::default();
    let mut sensors: Vec<Box<dyn Sensor>> = vec![
        Box::new(TensionSensor { sigma_n: 0.05, sample_time_s: 1.0 }),
        Box::new(ReelRateSensor { sigma_m_s: 0.005, sample_time_s: 1.0 }),
        Box::new(GpsSensor::new(gps).unwrap()),
    ];
    let process = process_model(&p, LengthInput::ReelAcceleration, 1e-5, &gps).unwrap();
    // Initial estimate: the truth with 0.02 rad and 50 m errors.
    let n = p.mean_motion_rad_s();
    let x_si = SVector::<f64, 9>::from_column_slice(&[0.07, 0.0, 0.0, 0.0, 20.05e3, rate, 0.0, 0.0, 0.0]);
    let x0 = to_nondim(&p, 0.0, &x_si);
    let sig = SVector::<f64, 9>::from_column_slice(&[
        0.03,
        0.01,
        0.03,
        0.01,
        100.0 / p.l_ref_m,
        0.1 / (p.l_ref_m * n),
        1.7e-4,
        1.7e-4,
        1.7e-4,
    ]);
    let p0 = SMatrix::<f64, 9, 9>::from_diagonal(&sig.component_mul(&sig));
    let ckf = Ckf::new(process, 0.0, x0, p0).unwrap();
    let mut est = TetherEstimator::new(
        ckf,
        &p,
        ReelMode::ReelRate,
        (0.05f64.powi(2) + 0.3f64.powi(2)).sqrt(),
        0.005,
        1.0,
    )
    .unwrap();
    let settings = SimSettings {
        t_end: 1200.0,
        log_period: 10.0,
        delay: ComputeDelay::None,
        seed: 5,
        u0: vec![rate],
        actuator: Actuator { lower: vec![-5.0], upper: vec![5.0] },
        faults: vec![],
    };
    let res = simulate(&mut plant, &mut sensors, &mut est, &mut ConstantRate(rate), &settings).unwrap();
    let th = res.log.column("theta_rad").unwrap();
    let th_est = res.log.column("est_theta_rad").unwrap();
    let l = res.log.column("length_m").unwrap();
    let l_est = res.log.column("est_length_m").unwrap();
    let k = th.len() - 1;
    assert!((th[k] - th_est[k]).abs() < 2e-3, "θ {} vs {}", th[k], th_est[k]);
    assert!((l[k] - l_est[k]).abs() < 10.0, "l {} vs {}", l[k], l_est[k]);
    assert!((l[k] - (20e3 + rate * 1200.0)).abs() < 50.0, "retrieved length {}", l[k]);
    assert_eq!(res.measurements.len(), 3);
}

/// The scenario's files, committed to a scratch folder and read back.
fn scenario_files(s: &TetherEstimation, seed: u64, tag: &str) -> Vec<(String, Vec<u8>)> {
    let (sum, out) = s.run("det", seed).unwrap();
    let dir = std::env::temp_dir().join(format!("gnc-tether-det-{}-{tag}", std::process::id()));
    out.commit(&dir).unwrap();
    let files = sum.files.iter().map(|f| (f.clone(), std::fs::read(dir.join(f)).unwrap())).collect();
    std::fs::remove_dir_all(&dir).unwrap();
    files
}

#[test]
fn scenario_on_the_harness_is_reproducible_per_seed() {
    let s = TetherEstimation { duration_orbits: 0.02, nan_every: 7, ..Default::default() };
    let a = scenario_files(&s, 4, "a");
    let b = scenario_files(&s, 4, "b");
    let c = scenario_files(&s, 5, "c");
    assert_eq!(a, b, "same seed, different files");
    let csv = |f: &[(String, Vec<u8>)], name: &str| f.iter().find(|(n, _)| n == name).unwrap().1.clone();
    for name in ["estimate.csv", "innovations.csv", "tension.csv"] {
        assert!(!csv(&a, name).is_empty(), "{name} empty");
        assert_ne!(csv(&a, name), csv(&c, name), "{name}: another seed gave the same file");
    }
}
