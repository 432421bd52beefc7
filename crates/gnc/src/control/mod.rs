//! Control laws: PID ([`pid`]); LQR ([`lqr`], fixed sizes) on the algebraic Riccati solvers of
//! [`riccati`]; linear MPC on a condensed QP ([`mpc_linear`]); the nonlinear MPC driver around
//! the pseudospectral OCP solver, with warm starts, prediction, soft terminal constraints and
//! real-time iteration ([`nmpc`]).

pub mod lqr;
pub mod mpc_linear;
mod mpc_qp;
pub mod nmpc;
pub mod pid;
pub mod riccati;
