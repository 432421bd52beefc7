//! Optimal control: problem definition, Legendre–Gauss–Lobatto pseudospectral transcription,
//! and the condensed SQP solver.
//!
//! # The problem (Bolza form)
//!
//! minimise Φ(t_f, x(t_f), p) + ∫_{t₀}^{t_f} L(t, x, u, p) dt subject to ẋ = f(t, x, u, p),
//! x(t₀) ∈ [x0_lo, x0_hi], x(t_f) ∈ [xf_lo, xf_hi] (equalities when the bounds coincide),
//! g_L ≤ g(t, x, u, p) ≤ g_U (path constraints), x_lo ≤ x ≤ x_hi, u_lo ≤ u ≤ u_hi, with t₀
//! fixed, t_f fixed (the default) or free in [tf_lo, tf_hi] ([`OcpBuilder::free_final_time`]),
//! and `NP` static parameters p_lo ≤ p ≤ p_hi ([`OcpBuilder::parameters`]; `NP = 0` by
//! default). The dynamics come from [`crate::dynamics::Dynamics`] (or [`ParametricDynamics`]
//! when they depend on p), the costs from [`OcpCost`] and the path constraints from
//! [`PathConstraints`], all written once against [`crate::Scalar`], so exact first and second
//! derivatives — with respect to t_f and p too — come from forward-mode dual numbers.
//! [`problem`] explains how the parameters are typed (a const generic defaulting to 0, zero
//! cost for problems without them).
//!
//! # The transcription ([`lgl`], [`transcription_lgl`])
//!
//! N+1 LGL nodes τ_k, t = (t_f−t₀)/2·τ + (t_f+t₀)/2, variables x_k, u_k at every node (and
//! t_f when free, and p), cost Φ(t_f, x_N, p) + (t_f−t₀)/2 Σ w_k L_k and the dynamics either in
//! integral form x_k = x₀ + (t_f−t₀)/2 Σ_j I_kj f_j, k = 1..N (the default) or in
//! differential form Σ_j D_kj x_j = (t_f−t₀)/2 f_k, k = 0..N. With a free final time the node
//! times move with t_f; [`LglSolution::tf`] and [`LglSolution::p`] report the optimum.
//!
//! # The NLP solver ([`sqp`])
//!
//! A sequential quadratic programming method on the transcribed NLP: exact Jacobians and
//! Lagrangian Hessians (dual numbers), the dynamics' linearisation eliminated in each QP
//! through an orthonormal null-space basis (a condensed, well-scaled QP), QP subproblems solved
//! in an elastic form (ℓ1-penalised slacks on every other constraint, so every QP is
//! feasible and an infeasible problem is detected) by clarabel or by the dense Goldfarb–Idnani
//! dual active-set solver of [`dense::qp`] ([`SqpSettings::qp_backend`]), bounds far from the iterate screened out
//! of the QP (and re-added when a step would cross them), an ℓ1 merit function with
//! backtracking and a QP-based second-order correction, Hessian regularisation to positive
//! definiteness with an adaptive proximal term, and termination on scaled primal, dual and
//! complementarity residuals ([`SqpSettings`] documents every tolerance).
//!
//! Warm starts: [`LglSolver::solve_warm`] resamples a previous solution on the current nodes
//! (after [`LglSolver::set_horizon`] / [`LglSolver::set_initial_state`]), starts from its
//! final time and parameters, and reuses its multipliers; [`LglSolver::solve_warm_held`] holds
//! the end values past the previous horizon (a receding horizon). For predictive control,
//! [`LglSolver::set_initial_control`] fixes the first control (continuity), and
//! [`LglSolver::rti_prepare`] / [`LglSolver::rti_feedback`] run one real-time iteration in a
//! preparation and a feedback phase ([`crate::control::nmpc`] drives all of these).
//!
//! The dense kernels (LU of J_y and its block elimination, the condensing's matrix products
//! and Cholesky factorisation, the dense QP) live in [`dense`].
//!
//! ```
//! use gnc::ocp::{Ocp, LglSolver, LglSettings, SqpSettings, Status, OcpCost};
//! use gnc::dynamics::Dynamics;
//! use gnc::scalar::Scalar;
//! use nalgebra::{SVector, Vector1, Vector2};
//!
//! /// Double integrator ẍ = u.
//! struct Di;
//! impl Dynamics<2, 1> for Di {
//!     fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
//!         SVector::<S, 2>::new(x[1], u[0])
//!     }
//! }
//! /// Minimum energy ∫ u² dt.
//! struct Energy;
//! impl OcpCost<2, 1> for Energy {
//!     fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
//!         u[0] * u[0]
//!     }
//! }
//! let ocp = Ocp::builder(Di, Energy)
//!     .horizon(0.0, 1.0)
//!     .initial_state(Vector2::new(0.0, 0.0))
//!     .terminal_state(Vector2::new(1.0, 0.0))
//!     .build()
//!     .unwrap();
//! let mut solver = LglSolver::new(ocp, LglSettings { nodes: 10, ..Default::default() },
//!                                 SqpSettings::default()).unwrap();
//! let sol = solver.solve_cold().unwrap();
//! assert_eq!(sol.status, Status::Converged);
//! // Analytic optimum: u = 6 − 12 t, J = 12.
//! assert!((sol.cost - 12.0).abs() < 1e-9);
//! ```
//!
//! A free final time: the same double integrator from rest at x = 1 to rest at 0, trading
//! time against energy, J = t_f + ½∫u² dt. For a given t_f the best control costs
//! ½∫u² = 6/t_f³, so t_f* = 18^{1/4} (the transcription is exact here: cubic state).
//!
//! ```
//! use gnc::ocp::{Ocp, LglSolver, LglSettings, SqpSettings, Status, OcpCost};
//! use gnc::dynamics::Dynamics;
//! use gnc::scalar::{Scalar, cst};
//! use nalgebra::{SVector, Vector2};
//!
//! struct Di;
//! impl Dynamics<2, 1> for Di {
//!     fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
//!         SVector::<S, 2>::new(x[1], u[0])
//!     }
//! }
//! /// J = t_f + ½∫u² dt (the Mayer term receives the final time).
//! struct TimeEnergy;
//! impl OcpCost<2, 1> for TimeEnergy {
//!     fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 2>, u: &SVector<S, 1>) -> S {
//!         u[0] * u[0] * cst::<S>(0.5)
//!     }
//!     fn mayer<S: Scalar>(&self, tf: S, _xf: &SVector<S, 2>) -> S {
//!         tf
//!     }
//! }
//! let ocp = Ocp::builder(Di, TimeEnergy)
//!     .horizon(0.0, 3.0)               // t_f = 3 is the initial guess ...
//!     .free_final_time(0.5, 10.0)      // ... of a final time free in [0.5, 10]
//!     .initial_state(Vector2::new(1.0, 0.0))
//!     .terminal_state(Vector2::new(0.0, 0.0))
//!     .build()
//!     .unwrap();
//! let sqp = SqpSettings::default();
//! let mut solver = LglSolver::new(ocp, LglSettings { nodes: 8, ..Default::default() }, sqp).unwrap();
//! let sol = solver.solve_cold().unwrap();
//! assert_eq!(sol.status, Status::Converged);
//! let tf_star = 18f64.powf(0.25);
//! assert!((sol.tf - tf_star).abs() < 1e-7 * tf_star);
//! assert!((sol.cost - (tf_star + 6.0 / tf_star.powi(3))).abs() < 1e-9);
//! assert_eq!(*sol.t.last().unwrap(), sol.tf);
//! ```

pub mod dense;
pub mod lgl;
pub mod problem;
pub mod sqp;
pub mod transcription_lgl;

/// The dense LU of the dynamics Jacobian, at its former path (now [`dense::lu`]).
pub use dense::lu as dense_lu;
/// The dense active-set QP solver, at its former path (now [`dense::qp`]).
pub use dense::qp as qp_dense;

pub use dense::DenseLu;

/// Every value finite. No early exit, so the loop vectorises: the solver checks whole
/// matrices every iteration.
pub(crate) fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

pub use dense::{DenseQp, DenseQpSettings, QpStatus, RowKind};
pub use problem::{NoPath, Ocp, OcpBuilder, OcpCost, ParametricDynamics, PathConstraints};
pub use sqp::{
    CondensedNlp, IterationStats, QpBackend, RtiBasis, RtiHessian, SqpReport, SqpSettings, SqpSolver, Status,
};
pub use transcription_lgl::{Form, LglSettings, LglSolution, LglSolver, LglTranscription};

/// Errors of the optimal-control layer: bad settings or problem data, non-finite values from a
/// callback, or a QP backend failure that is not a solver status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OcpError {
    /// A settings or problem field is out of range.
    #[error("invalid setting `{field}`: {reason}")]
    InvalidSettings {
        /// The field name.
        field: &'static str,
        /// What is wrong and what is accepted.
        reason: String,
    },
    /// Array dimensions do not match the problem.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    Dimension {
        /// What was being passed.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Received length.
        got: usize,
    },
    /// A model, cost or constraint callback returned NaN or ±∞.
    #[error("non-finite value in {what}")]
    NonFinite {
        /// Where it appeared.
        what: &'static str,
    },
    /// The QP backend could not be set up.
    #[error("QP backend error: {0}")]
    Qp(String),
}
