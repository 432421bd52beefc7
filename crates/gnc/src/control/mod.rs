//! Control laws: PID ([`pid`]); LQR, linear MPC and the real-time NMPC driver arrive with their
//! issues.

pub mod lqr;
pub mod nmpc;
pub mod pid;
