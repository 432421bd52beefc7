//! Dense kernels of the optimal-control layer, apart from the algorithms that use them: the LU
//! factorisation of the dynamics Jacobian ([`lu`]) and its block elimination on an identity
//! block straight from the LGL integral form's structure (`kron_schur`), the matrix products and Cholesky factorisation of the
//! SQP's condensing (`kernels`), and the dense Goldfarb–Idnani QP solver ([`qp`]) of the
//! condensed subproblem.
//!
//! [`lu`] and [`qp`] are also reachable under their former paths `gnc::ocp::dense_lu` and
//! `gnc::ocp::qp_dense`.

pub(crate) mod kernels;
pub(crate) mod kron_schur;
pub mod lu;
pub mod qp;

pub use lu::DenseLu;
pub use qp::{DenseQp, DenseQpSettings, QpStatus, RowKind};
