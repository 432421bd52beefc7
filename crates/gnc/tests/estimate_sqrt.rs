//! The square-root CKF keeps P positive definite where the plain CKF's covariance, computed as
//! P⁻ − K P_yy Kᵀ, loses definiteness to rounding: near-perfect measurements (R ≪ ε‖P‖).
//! Where both are well conditioned they agree to rounding (see also `estimate_linear.rs`).

use gnc::dynamics::{Dynamics, MeasurementModel};
use gnc::estimate::{Ckf, EstimateError, Filter, ProcessModel, SrCkf};
use gnc::scalar::{Scalar, cst};
use nalgebra::{Matrix1, Matrix2, SMatrix, SVector, Vector1, Vector2};

/// Nonlinear pendulum-like oscillator: ẋ₀ = x₁, ẋ₁ = −sin x₀ + u.
struct Osc;
impl Dynamics<2, 1> for Osc {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[1], -x[0].sin() + u[0])
    }
}
/// A near-perfect sensor of x₀ + 0.999·x₁ (the direction the prior is uncertain along).
struct Lincomb;
impl MeasurementModel<2, 1, 1> for Lincomb {
    fn h<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, _u: &SVector<S, 1>) -> SVector<S, 1> {
        SVector::<S, 1>::new(x[0] + x[1] * cst::<S>(0.999))
    }
}
/// A measurement of x₀ alone.
struct First;
impl MeasurementModel<2, 1, 1> for First {
    fn h<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, _u: &SVector<S, 1>) -> SVector<S, 1> {
        SVector::<S, 1>::new(x[0])
    }
}

fn process(q: f64) -> ProcessModel<Osc, 2, 1, 1> {
    ProcessModel::new(Osc, SMatrix::<f64, 2, 1>::new(0.0, 1.0), Matrix1::new(q)).unwrap()
}

#[test]
fn srckf_matches_ckf_when_well_conditioned() {
    let p0 = Matrix2::new(0.3, 0.05, 0.05, 0.2);
    let x0 = Vector2::new(0.4, -0.1);
    let mut a = Ckf::new(process(1e-3), 0.0, x0, p0).unwrap();
    let mut b = SrCkf::new(process(1e-3), 0.0, x0, p0).unwrap();
    for k in 1..=50 {
        let t = 0.1 * k as f64;
        let u = Vector1::new(0.1 * (t).sin());
        a.predict(t, &u).unwrap();
        b.predict(t, &u).unwrap();
        let y = Vector1::new((0.5 * t).cos() * 0.4);
        a.update(&First, &u, &y, &Matrix1::new(0.01)).unwrap();
        b.update(&First, &u, &y, &Matrix1::new(0.01)).unwrap();
        assert!((a.mean() - b.mean()).amax() < 1e-9);
        assert!((a.covariance() - b.covariance()).amax() < 1e-9);
    }
}

fn min_eig(p: &Matrix2<f64>) -> f64 {
    p.symmetric_eigen().eigenvalues.min()
}

#[test]
fn srckf_stays_positive_definite_where_ckf_loses_definiteness() {
    // Prior with a large, strongly correlated uncertainty, no process noise, and a sensor with
    // R = 1e-22 ≪ ε·‖P‖ along two directions: the exact posterior P is ≈ R-sized in both, so
    // P⁻ − K P_yy Kᵀ is a difference of O(1) numbers whose rounding error (≈ 1e-16) dwarfs
    // the true result; the CKF's P stops being positive definite.
    let p0 = Matrix2::new(1.0, 0.999_999, 0.999_999, 1.0) * 100.0;
    let x0 = Vector2::new(0.2, 0.1);
    let mut truth = Vector2::new(0.25, 0.05);
    let r = Matrix1::new(1e-22);
    let mut ckf = Ckf::new(process(0.0), 0.0, x0, p0).unwrap();
    let mut sr = SrCkf::new(process(0.0), 0.0, x0, p0).unwrap();
    let u = Vector1::new(0.0);
    let mut ckf_failed = false;
    for k in 0..6 {
        let y1 = Vector1::new(truth[0] + 0.999 * truth[1]);
        let y2 = Vector1::new(truth[0]);
        sr.update(&Lincomb, &u, &y1, &r).unwrap();
        sr.update(&First, &u, &y2, &r).unwrap();
        let s = sr.sqrt_covariance();
        assert!(s[(0, 0)] > 0.0 && s[(1, 1)] > 0.0 && s[(0, 1)] == 0.0, "step {k}: S = {s}");
        // The square-root estimate is as good as the sensor allows.
        assert!((sr.mean() - truth).amax() < 1e-8, "step {k}: {}", sr.mean());
        if !ckf_failed {
            let r1 = ckf.update(&Lincomb, &u, &y1, &r);
            let r2 = r1.and_then(|_| ckf.update(&First, &u, &y2, &r));
            match r2 {
                Err(EstimateError::NotPositiveDefinite { .. }) => ckf_failed = true,
                Err(e) => panic!("unexpected {e}"),
                Ok(_) => ckf_failed |= min_eig(&ckf.covariance()) <= 0.0,
            }
        }
        let (t0, t1) = (0.01 * k as f64, 0.01 * (k + 1) as f64);
        truth = process(0.0).propagate_mean(t0, t1 - t0, &truth, &u);
        sr.predict(t1, &u).unwrap();
        if !ckf_failed {
            ckf_failed |= matches!(ckf.predict(t1, &u), Err(EstimateError::NotPositiveDefinite { .. }));
        }
    }
    assert!(ckf_failed, "the constructed case must break the plain CKF; P = {}", ckf.covariance());
}
