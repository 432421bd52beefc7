//! Every filter on a linear-Gaussian model equals the Kalman filter of the same discrete model,
//! because the cubature/unscented rules integrate the (at most quadratic) moments exactly and the
//! EKF's AD Jacobians are the exact matrices. Also: bad input (non-finite samples, non-PD
//! covariances, backwards predicts) is refused or rejected without touching the filter.

use gnc::dynamics::{Dynamics, MeasurementModel};
use gnc::estimate::{
    Ckf, CkfAdditive, Ekf, EstimateError, Filter, ProcessModel, SrCkf, SrUpdate, Ukf, UkfSettings,
    UpdateStatus,
};
use gnc::linear::rk4_discretize;
use gnc::scalar::{Scalar, cst};
use nalgebra::{Matrix2, Matrix3, SMatrix, SVector, Vector1, Vector2, Vector3};

fn a_mat() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, -2.0, -0.3, 0.5, 0.0, 0.0, -0.1)
}
fn b_vec() -> Vector3<f64> {
    Vector3::new(0.0, 1.0, 0.2)
}
fn g_mat() -> SMatrix<f64, 3, 2> {
    SMatrix::<f64, 3, 2>::new(0.0, 0.0, 1.0, 0.0, 0.3, 1.0)
}

/// ẋ = A x + B u.
struct Lin;
impl Dynamics<3, 1> for Lin {
    fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, u: &SVector<S, 1>) -> SVector<S, 3> {
        let a = a_mat();
        let b = b_vec();
        SVector::<S, 3>::from_fn(|i, _| {
            let mut s = u[0] * cst::<S>(b[i]);
            for j in 0..3 {
                s += x[j] * cst::<S>(a[(i, j)]);
            }
            s
        })
    }
}

/// The same model with the noise as extra inputs, for an independent discretisation.
struct LinAug;
impl Dynamics<3, 3> for LinAug {
    fn f<S: Scalar>(&self, t: S, x: &SVector<S, 3>, u: &SVector<S, 3>) -> SVector<S, 3> {
        let g = g_mat();
        let mut xd = Lin.f(t, x, &SVector::<S, 1>::new(u[0]));
        for i in 0..3 {
            xd[i] += u[1] * cst::<S>(g[(i, 0)]) + u[2] * cst::<S>(g[(i, 1)]);
        }
        xd
    }
}

/// y = H x, two outputs.
struct H2;
impl MeasurementModel<3, 1, 2> for H2 {
    fn h<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, _u: &SVector<S, 1>) -> SVector<S, 2> {
        SVector::<S, 2>::new(x[0], x[2] * cst::<S>(0.5) - x[1])
    }
}
fn h2() -> SMatrix<f64, 2, 3> {
    SMatrix::<f64, 2, 3>::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.5)
}
/// y = x1 + x2.
struct H1;
impl MeasurementModel<3, 1, 1> for H1 {
    fn h<S: Scalar>(&self, _t: S, x: &SVector<S, 3>, _u: &SVector<S, 1>) -> SVector<S, 1> {
        SVector::<S, 1>::new(x[1] + x[2])
    }
}
fn h1() -> SMatrix<f64, 1, 3> {
    SMatrix::<f64, 1, 3>::new(0.0, 1.0, 1.0)
}

fn psd() -> Matrix2<f64> {
    Matrix2::new(0.04, 0.01, 0.01, 0.09)
}
fn process() -> ProcessModel<Lin, 3, 1, 2> {
    ProcessModel::new(Lin, g_mat(), psd()).unwrap()
}
fn x0() -> Vector3<f64> {
    Vector3::new(0.5, -0.2, 1.0)
}
fn p0() -> Matrix3<f64> {
    Matrix3::new(0.5, 0.1, 0.0, 0.1, 0.3, -0.05, 0.0, -0.05, 0.2)
}
fn r2() -> Matrix2<f64> {
    Matrix2::new(0.02, 0.005, 0.005, 0.03)
}
fn r1() -> SMatrix<f64, 1, 1> {
    SMatrix::<f64, 1, 1>::new(0.01)
}

/// The reference Kalman filter of the RK4 discrete model.
struct Kf {
    x: Vector3<f64>,
    p: Matrix3<f64>,
    /// Additive first-order Q_d = G Q_c Gᵀ Δt instead of Γ Q_v Γᵀ.
    additive_q: bool,
}
impl Kf {
    fn predict(&mut self, dt: f64, u: f64) {
        let xa = SVector::<f64, 3>::zeros();
        let (_, f, gam) = rk4_discretize(&LinAug, 0.0, &xa, &xa, dt);
        let gu = gam.column(0).into_owned();
        let gv = gam.fixed_columns::<2>(1).into_owned();
        self.x = f * self.x + gu * u;
        let q = if self.additive_q {
            g_mat() * psd() * g_mat().transpose() * dt
        } else {
            gv * (psd() / dt) * gv.transpose()
        };
        self.p = f * self.p * f.transpose() + q;
    }
    fn update<const NY: usize>(
        &mut self,
        h: &SMatrix<f64, NY, 3>,
        y: &SVector<f64, NY>,
        r: &SMatrix<f64, NY, NY>,
    ) {
        let s = h * self.p * h.transpose() + r;
        let k = self.p * h.transpose() * s.try_inverse().unwrap();
        self.x += k * (y - h * self.x);
        self.p = (Matrix3::identity() - k * h) * self.p;
        self.p = (self.p + self.p.transpose()) * 0.5;
    }
}

/// A fixed pseudo-random measurement schedule.
fn ys(k: usize) -> (Vector2<f64>, Vector1<f64>, f64) {
    let s = k as f64;
    (
        Vector2::new((0.7 * s).sin(), 0.3 * (1.3 * s).cos()),
        Vector1::new(0.2 * (0.4 * s).sin() + 0.1),
        (0.9 * s).cos(),
    )
}

fn run_filter<F: Filter<3, 1>>(f: &mut F, kf: &mut Kf) -> f64 {
    let mut worst = 0.0f64;
    let mut t = 0.0;
    for k in 0..40 {
        let dt = 0.1 + 0.05 * (k % 3) as f64;
        let (y2, y1, u) = ys(k);
        t += dt;
        f.predict(t, &Vector1::new(u)).unwrap();
        kf.predict(dt, u);
        assert_eq!(f.update(&H2, &Vector1::new(u), &y2, &r2()).unwrap().status, UpdateStatus::Applied);
        kf.update(&h2(), &y2, &r2());
        if k % 2 == 0 {
            f.update(&H1, &Vector1::new(u), &y1, &r1()).unwrap();
            kf.update(&h1(), &y1, &r1());
        }
        worst = worst.max((f.mean() - kf.x).amax()).max((f.covariance() - kf.p).amax());
    }
    worst
}

#[test]
fn ckf_equals_kalman_filter_on_linear_gaussian_model() {
    let mut kf = Kf { x: x0(), p: p0(), additive_q: false };
    let mut ckf = Ckf::new(process(), 0.0, x0(), p0()).unwrap();
    let e = run_filter(&mut ckf, &mut kf);
    assert!(e < 1e-9, "CKF vs KF: {e:e}");
}

#[test]
fn seed_single_pass_ckf_equals_kalman_filter() {
    let mut kf = Kf { x: x0(), p: p0(), additive_q: false };
    let mut ckf = Ckf::new(process(), 0.0, x0(), p0()).unwrap();
    let mut t = 0.0;
    for k in 0..40 {
        let (y2, _, u) = ys(k);
        t += 0.2;
        let rep = ckf.step_seed(t, &Vector1::new(u), &H2, &y2, &r2()).unwrap();
        kf.predict(0.2, u);
        let innov = y2 - h2() * kf.x;
        kf.update(&h2(), &y2, &r2());
        assert!((rep.innovation - innov).amax() < 1e-9);
        assert!((ckf.mean() - kf.x).amax() < 1e-9, "{k}");
        assert!((ckf.covariance() - kf.p).amax() < 1e-9, "{k}");
    }
}

#[test]
fn srckf_and_ekf_equal_kalman_filter() {
    let mut kf = Kf { x: x0(), p: p0(), additive_q: false };
    let mut sr = SrCkf::new(process(), 0.0, x0(), p0()).unwrap();
    assert!(run_filter(&mut sr, &mut kf) < 1e-9);
    let mut kf = Kf { x: x0(), p: p0(), additive_q: false };
    let mut sr = SrCkf::new(process(), 0.0, x0(), p0()).unwrap();
    sr.update_form = SrUpdate::Downdate;
    assert!(run_filter(&mut sr, &mut kf) < 1e-9);
    let mut kf = Kf { x: x0(), p: p0(), additive_q: false };
    let mut ekf = Ekf::new(process(), 0.0, x0(), p0()).unwrap();
    assert!(run_filter(&mut ekf, &mut kf) < 1e-9);
}

#[test]
fn additive_forms_equal_kalman_filter_with_first_order_q() {
    let mut kf = Kf { x: x0(), p: p0(), additive_q: true };
    let mut ckf = CkfAdditive::new(process(), 0.0, x0(), p0()).unwrap();
    assert!(run_filter(&mut ckf, &mut kf) < 1e-9);
    for settings in [UkfSettings::default(), UkfSettings { alpha: 0.5, beta: 2.0, kappa: 1.0 }] {
        let mut kf = Kf { x: x0(), p: p0(), additive_q: true };
        let mut ukf = Ukf::new(process(), settings, 0.0, x0(), p0()).unwrap();
        let e = run_filter(&mut ukf, &mut kf);
        assert!(e < 1e-9, "UKF {settings:?}: {e:e}");
    }
}

fn check_rejection<F: Filter<3, 1>>(f: &mut F) {
    f.predict(0.3, &Vector1::new(0.1)).unwrap();
    let (x, p) = (f.mean(), f.covariance());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let rep = f.update(&H2, &Vector1::new(0.1), &Vector2::new(0.2, bad), &r2()).unwrap();
        assert_eq!(rep.status, UpdateStatus::Rejected);
    }
    assert_eq!(f.rejected(), 3);
    assert_eq!(f.mean(), x);
    assert_eq!(f.covariance(), p);
    // A good sample is then applied.
    let rep = f.update(&H2, &Vector1::new(0.1), &Vector2::new(0.2, 0.1), &r2()).unwrap();
    assert_eq!(rep.status, UpdateStatus::Applied);
    assert!(rep.nis >= 0.0);
    assert_eq!(f.rejected(), 3);
    // Bad covariances and times are errors, and leave the filter as it was.
    let (x, p) = (f.mean(), f.covariance());
    let neg = Matrix2::new(-1.0, 0.0, 0.0, 1.0);
    assert!(matches!(
        f.update(&H2, &Vector1::new(0.1), &Vector2::new(0.2, 0.1), &neg),
        Err(EstimateError::NotPositiveDefinite { .. })
    ));
    assert!(matches!(f.predict(0.1, &Vector1::new(0.0)), Err(EstimateError::Backwards { .. })));
    assert!(matches!(f.predict(1.0, &Vector1::new(f64::NAN)), Err(EstimateError::NonFinite { .. })));
    assert_eq!(f.mean(), x);
    assert_eq!(f.covariance(), p);
    assert!(f.reset(0.0, x0(), -p0()).is_err());
}

#[test]
fn non_finite_measurements_are_rejected_and_counted() {
    check_rejection(&mut Ckf::new(process(), 0.0, x0(), p0()).unwrap());
    check_rejection(&mut CkfAdditive::new(process(), 0.0, x0(), p0()).unwrap());
    check_rejection(&mut SrCkf::new(process(), 0.0, x0(), p0()).unwrap());
    check_rejection(&mut Ukf::new(process(), UkfSettings::default(), 0.0, x0(), p0()).unwrap());
    check_rejection(&mut Ekf::new(process(), 0.0, x0(), p0()).unwrap());
    // The seed form keeps the prediction and counts the rejection.
    let mut ckf = Ckf::new(process(), 0.0, x0(), p0()).unwrap();
    let rep = ckf.step_seed(0.5, &Vector1::new(0.0), &H2, &Vector2::new(f64::NAN, 0.0), &r2()).unwrap();
    assert_eq!(rep.status, UpdateStatus::Rejected);
    assert_eq!(ckf.rejected(), 1);
    assert_eq!(ckf.time(), 0.5);
}

#[test]
fn invalid_construction_is_refused() {
    assert!(Ckf::new(process(), 0.0, x0(), Matrix3::zeros()).is_err());
    assert!(Ckf::new(process(), 0.0, Vector3::new(f64::NAN, 0.0, 0.0), p0()).is_err());
    assert!(ProcessModel::new(Lin, g_mat(), -psd()).is_err());
    assert!(process().with_max_step(0.0).is_err());
    let bad = UkfSettings { alpha: 0.0, ..Default::default() };
    assert!(Ukf::new(process(), bad, 0.0, x0(), p0()).is_err());
    // A singular (semi-definite) spectral density is fine.
    assert!(ProcessModel::new(Lin, g_mat(), Matrix2::new(1.0, 1.0, 1.0, 1.0)).is_ok());
}
