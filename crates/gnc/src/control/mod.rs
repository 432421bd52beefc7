//! Control laws: PID ([`pid`]); LQR ([`lqr`], fixed sizes) on the algebraic Riccati solvers of
//! [`riccati`]. Linear MPC and the real-time NMPC driver arrive with their issues.

pub mod lqr;
pub mod pid;
pub mod riccati;
