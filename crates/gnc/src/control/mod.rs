//! Control laws: PID ([`pid`]); LQR ([`lqr`], fixed sizes) on the algebraic Riccati solvers of
//! [`riccati`]; linear MPC on a condensed QP ([`mpc_linear`]). The real-time NMPC driver
//! arrives with its issue.

pub mod lqr;
pub mod mpc_linear;
mod mpc_qp;
pub mod pid;
pub mod riccati;
