//! State estimation: Kalman-filter family behind one trait (EKF, UKF, CKF, square-root CKF),
//! consistency tools (NEES, NIS).
