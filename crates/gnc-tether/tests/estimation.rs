//! CKF consistency on the tether: a 100-run Monte Carlo of the planar tether (truth drawn from
//! exactly the filter's stochastic model: RK4 steps with held Gaussian process noise, Gaussian
//! measurement noise, Gaussian initial error). For a consistent filter N·NEES̄ ~ χ²(N·n_x), so
//! the average NEES over the runs lies in the 95 % band with probability 0.95 at each time.

use gnc::dynamics::MeasurementModel;
use gnc::estimate::{Chi2Band, Ckf, Filter, SrCkf, nees};
use gnc::rng::{normal, stream};
use gnc_tether::estimation::{PlanarTensionReel, planar_process};
use nalgebra::{Matrix3, Matrix4, SVector, Vector1, Vector2, Vector3, Vector4};

const RUNS: usize = 100;
const STEPS: usize = 100;
const DT: f64 = 0.05;

fn gauss<const N: usize>(rng: &mut gnc::rng::Rng, root: &nalgebra::SMatrix<f64, N, N>) -> SVector<f64, N> {
    root * SVector::<f64, N>::from_fn(|_, _| normal(rng))
}

/// Average NEES over the runs at every step, for the split (trait) CKF, the seed single-pass
/// CKF and the SR-CKF.
fn campaign() -> ([Vec<f64>; 3], Vec<f64>) {
    let q = Vector2::new(1e-4, 1e-4);
    let process = planar_process(q[0], q[1]).unwrap();
    let sig = Vector3::new(0.02, 0.02, 2e-3);
    let r = Matrix3::from_diagonal(&sig.component_mul(&sig));
    let x0 = Vector4::new(0.1, 0.0, 1.0, 0.0);
    let p0 = Matrix4::from_diagonal(&Vector4::new(4e-3, 1e-3, 1e-3, 1e-4));
    let p0_root = p0.cholesky().unwrap().l();
    let mut sums = [vec![0.0; STEPS], vec![0.0; STEPS], vec![0.0; STEPS]];
    let mut nis = vec![0.0; STEPS];
    for run in 0..RUNS {
        let mut rng = stream(7, &format!("tether.mc.{run}"));
        let mut x = x0 + gauss(&mut rng, &p0_root);
        let mut a = Ckf::new(process.clone(), 0.0, x0, p0).unwrap();
        let mut b = Ckf::new(process.clone(), 0.0, x0, p0).unwrap();
        let mut c = SrCkf::new(process.clone(), 0.0, x0, p0).unwrap();
        for k in 0..STEPS {
            let t0 = k as f64 * DT;
            let u = Vector1::new(3.0 + 0.2 * (0.5 * t0).sin());
            let qv_root = process.noise_cov_root(DT);
            let v = gauss(&mut rng, &qv_root);
            x = process.propagate(t0, DT, &x, &u, &v);
            let y = PlanarTensionReel.h(t0 + DT, &x, &u) + gauss(&mut rng, &r.cholesky().unwrap().l());
            a.predict(t0 + DT, &u).unwrap();
            nis[k] += a.update(&PlanarTensionReel, &u, &y, &r).unwrap().nis / RUNS as f64;
            b.step_seed(t0 + DT, &u, &PlanarTensionReel, &y, &r).unwrap();
            c.predict(t0 + DT, &u).unwrap();
            c.update(&PlanarTensionReel, &u, &y, &r).unwrap();
            sums[0][k] += nees(&(x - a.mean()), &a.covariance()).unwrap() / RUNS as f64;
            sums[1][k] += nees(&(x - b.mean()), &b.covariance()).unwrap() / RUNS as f64;
            sums[2][k] += nees(&(x - c.mean()), &c.covariance()).unwrap() / RUNS as f64;
        }
    }
    (sums, nis)
}

#[test]
fn ckf_average_nees_lies_in_the_95_percent_band() {
    let band = Chi2Band::average(4.0, RUNS, 0.95);
    let ([split, seed, sr], anis) = campaign();
    for (name, anees) in [("ckf", &split), ("ckf seed form", &seed), ("sr-ckf", &sr)] {
        let last = *anees.last().unwrap();
        assert!(band.contains(last), "{name}: final ANEES {last} outside {band:?}");
        // At each time the band holds with probability 0.95 (correlated over time): demand 85 %.
        let inside = anees.iter().filter(|v| band.contains(**v)).count();
        assert!(inside as f64 >= 0.85 * STEPS as f64, "{name}: only {inside}/{STEPS} inside {band:?}");
        let mean: f64 = anees.iter().sum::<f64>() / STEPS as f64;
        eprintln!("{name}: final ANEES {last:.3}, time mean {mean:.3}, {inside}/{STEPS} in {band:?}");
        assert!((mean - 4.0).abs() < 0.4, "{name}: time-averaged ANEES {mean}");
    }
    // The innovations: average NIS against χ²(3).
    let band = Chi2Band::average(3.0, RUNS, 0.95);
    let inside = anis.iter().filter(|v| band.contains(**v)).count();
    assert!(inside as f64 >= 0.85 * STEPS as f64, "NIS: only {inside}/{STEPS} inside {band:?}");
    assert!(band.contains(*anis.last().unwrap()));
}
