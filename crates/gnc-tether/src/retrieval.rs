//! The retrieval benchmark (spec §7, seed section 5.4) and its mirror, deployment, as optimal
//! control problems on [`ClassicTether`].
//!
//! Nondimensional, τ = n t, state [θ, θ′, Λ, Λ′], control u (tension):
//!
//! minimise J = ∫_{τ₀}^{τ_f} (Λ″)² dτ, with Λ″ = Λ[(θ′+1)² − 1 + 3cos²θ] − u from the model,
//! \[θ, θ′, Λ, Λ′\](τ₀) = \[0, 0, Λ₀, 0\], \[θ, θ′, Λ, Λ′\](τ_f) = \[0, 0, Λ_f, 0\], u_min ≤ u ≤ u_max.
//!
//! Retrieval: Λ 1 → 0.1; deployment: Λ 0.1 → 1; τ_f = 10, u ≥ 0.01 and no upper bound by
//! default (the seed's upper bound is lost in extraction).
//!
//! ```
//! use gnc_tether::retrieval::{TransferProblem, solve};
//! use gnc::ocp::{LglSettings, SqpSettings, Status};
//! let sol = solve(&TransferProblem::retrieval(), LglSettings { nodes: 16, ..Default::default() },
//!                 SqpSettings::default()).unwrap();
//! assert_eq!(sol.status, Status::Converged);
//! ```

use crate::rigid::{ClassicReelTether, ClassicTether};
use gnc::dynamics::Dynamics;
use gnc::ocp::{
    LglSettings, LglSolution, LglSolver, NoPath, Ocp, OcpCost, OcpError, PathConstraints, SqpSettings,
};
use gnc::scalar::Scalar;
use nalgebra::{SVector, Vector1, Vector4};

/// The running cost L = (Λ″)², Λ″ = f(x, u)\[3\] of [`ClassicTether`] (one model definition).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LengthAccelerationCost;

impl OcpCost<4, 1> for LengthAccelerationCost {
    fn lagrange<S: Scalar>(&self, t: S, x: &SVector<S, 4>, u: &SVector<S, 1>) -> S {
        let a = ClassicTether.f(t, x, u)[3];
        a * a
    }
    // The transcription has Λ″ = ẋ[3] in hand already.
    fn lagrange_with_rates<S: Scalar>(
        &self,
        _t: S,
        _x: &SVector<S, 4>,
        _u: &SVector<S, 1>,
        _p: &SVector<S, 0>,
        xdot: &SVector<S, 4>,
    ) -> S {
        xdot[3] * xdot[3]
    }
    // L = (Λ″)²: one residual, Λ″ itself.
    const RESIDUALS: usize = 1;
    fn residual_with_rates<S: Scalar>(
        &self,
        _i: usize,
        _t: S,
        _x: &SVector<S, 4>,
        _u: &SVector<S, 1>,
        _p: &SVector<S, 0>,
        xdot: &SVector<S, 4>,
    ) -> S {
        xdot[3]
    }
}

/// The running cost of the reel form ([`ClassicReelTether`]): the same L = (Λ″)², here the
/// input squared.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReelAccelerationCost;

impl OcpCost<4, 1> for ReelAccelerationCost {
    fn lagrange<S: Scalar>(&self, _t: S, _x: &SVector<S, 4>, u: &SVector<S, 1>) -> S {
        u[0] * u[0]
    }
    fn lagrange_with_rates<S: Scalar>(
        &self,
        _t: S,
        _x: &SVector<S, 4>,
        _u: &SVector<S, 1>,
        _p: &SVector<S, 0>,
        xdot: &SVector<S, 4>,
    ) -> S {
        xdot[3] * xdot[3]
    }
    // L = (Λ″)²: one residual, Λ″ itself.
    const RESIDUALS: usize = 1;
    fn residual_with_rates<S: Scalar>(
        &self,
        _i: usize,
        _t: S,
        _x: &SVector<S, 4>,
        _u: &SVector<S, 1>,
        _p: &SVector<S, 0>,
        xdot: &SVector<S, 4>,
    ) -> S {
        xdot[3]
    }
}

/// The tension of the reel form as a path constraint, g = u_T(x, Λ″) (nondimensional): the
/// tension bounds of seed eq 70 when the reel, not the tension, is the input.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TensionPath;

impl PathConstraints<4, 1, 1, 0> for TensionPath {
    fn g<S: Scalar>(&self, _t: S, x: &SVector<S, 4>, u: &SVector<S, 1>, _p: &SVector<S, 0>) -> SVector<S, 1> {
        SVector::<S, 1>::new(ClassicReelTether::tension(x, u[0]))
    }
}

/// The reel form of the length transfer: input Λ″, tension bounds as a path constraint.
pub type ReelTransferOcp = Ocp<ClassicReelTether, ReelAccelerationCost, TensionPath, 4, 1, 1>;

/// The optimal-control problem type of retrieval and deployment.
pub type TransferOcp = Ocp<ClassicTether, LengthAccelerationCost, NoPath, 4, 1, 0>;

/// The solver type of retrieval and deployment.
pub type TransferSolver = LglSolver<ClassicTether, LengthAccelerationCost, NoPath, 4, 1, 0>;

/// Parameters of a length-transfer problem (all nondimensional).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferProblem {
    /// Initial time τ₀, rad of orbit (default 0).
    pub tau0: f64,
    /// Final time τ_f, rad of orbit (default 10).
    pub tauf: f64,
    /// Initial state [θ, θ′, Λ, Λ′] (retrieval default [0, 0, 1, 0]).
    pub x0: Vector4<f64>,
    /// Final state (retrieval default [0, 0, 0.1, 0]).
    pub xf: Vector4<f64>,
    /// Lower tension bound (default 0.01, seed eq 70).
    pub u_min: f64,
    /// Upper tension bound (default none).
    pub u_max: Option<f64>,
}

impl TransferProblem {
    /// Retrieval, Λ 1 → 0.1 over τ ∈ [0, 10].
    pub fn retrieval() -> Self {
        Self {
            tau0: 0.0,
            tauf: 10.0,
            x0: Vector4::new(0.0, 0.0, 1.0, 0.0),
            xf: Vector4::new(0.0, 0.0, 0.1, 0.0),
            u_min: 0.01,
            u_max: None,
        }
    }
    /// Deployment, Λ 0.1 → 1 over τ ∈ [0, 10].
    pub fn deployment() -> Self {
        Self {
            x0: Vector4::new(0.0, 0.0, 0.1, 0.0),
            xf: Vector4::new(0.0, 0.0, 1.0, 0.0),
            ..Self::retrieval()
        }
    }

    /// Check the parameters.
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), OcpError> {
        let bad = |field: &'static str, reason: String| Err(OcpError::InvalidSettings { field, reason });
        if !(self.tau0.is_finite() && self.tauf.is_finite() && self.tauf > self.tau0) {
            return bad("tf", format!("need finite τ0 < τf, got τ0 = {}, τf = {}", self.tau0, self.tauf));
        }
        if self.x0.iter().chain(self.xf.iter()).any(|v| !v.is_finite())
            || self.x0[2] <= 0.0
            || self.xf[2] <= 0.0
        {
            return bad("x0", "states must be finite with tether length Λ > 0".into());
        }
        if !self.u_min.is_finite() {
            return bad("umin", format!("must be finite, got {}", self.u_min));
        }
        if let Some(m) = self.u_max
            && !(m.is_finite() && m > self.u_min)
        {
            return bad("umax", format!("must be finite and > umin = {}, got {m}", self.u_min));
        }
        Ok(())
    }

    /// The optimal-control problem.
    ///
    /// # Errors
    /// As [`validate`](Self::validate).
    pub fn ocp(&self) -> Result<TransferOcp, OcpError> {
        self.validate()?;
        Ocp::builder(ClassicTether, LengthAccelerationCost)
            .horizon(self.tau0, self.tauf)
            .initial_state(self.x0)
            .terminal_state(self.xf)
            .control_bounds(Vector1::new(self.u_min), Vector1::new(self.u_max.unwrap_or(f64::INFINITY)))
            .build()
    }

    /// The same problem with the reel acceleration Λ″ as the input ([`ClassicReelTether`]): the
    /// same cost and boundary conditions, the tension bounds u_min ≤ u_T(x, Λ″) ≤ u_max as a
    /// path constraint. Its optimum is the tension problem's, with Λ″ = Λ[(θ′+1)² − 1 +
    /// 3cos²θ] − u_T.
    ///
    /// # Errors
    /// As [`validate`](Self::validate).
    pub fn reel_ocp(&self) -> Result<ReelTransferOcp, OcpError> {
        self.validate()?;
        Ocp::builder(ClassicReelTether, ReelAccelerationCost)
            .horizon(self.tau0, self.tauf)
            .initial_state(self.x0)
            .terminal_state(self.xf)
            .path(TensionPath, Vector1::new(self.u_min), Vector1::new(self.u_max.unwrap_or(f64::INFINITY)))
            .build()
    }

    /// A solver for this problem.
    ///
    /// # Errors
    /// Invalid parameters or settings.
    pub fn solver(&self, lgl: LglSettings, sqp: SqpSettings) -> Result<TransferSolver, OcpError> {
        LglSolver::new(self.ocp()?, lgl, sqp)
    }

    /// The default initial guess: states linear from x0 to xf, and the tension that keeps
    /// Λ″ = 0 along that line, u = Λ[(θ′+1)² − 1 + 3cos²θ] (clamped to the bounds).
    pub fn guess(&self) -> (impl Fn(f64) -> Vector4<f64> + '_, impl Fn(f64) -> Vector1<f64> + '_) {
        let x = move |t: f64| self.x0 + (self.xf - self.x0) * ((t - self.tau0) / (self.tauf - self.tau0));
        let u = move |t: f64| {
            let s = x(t);
            let c = s[0].cos();
            let v = s[2] * ((s[1] + 1.0).powi(2) - 1.0 + 3.0 * c * c);
            Vector1::new(v.clamp(self.u_min, self.u_max.unwrap_or(f64::INFINITY)))
        };
        (x, u)
    }
}

/// Transcribe and solve `problem` cold from [`TransferProblem::guess`].
///
/// # Errors
/// Invalid parameters or settings, or non-finite values during the solve.
pub fn solve(
    problem: &TransferProblem,
    lgl: LglSettings,
    sqp: SqpSettings,
) -> Result<LglSolution<4, 1>, OcpError> {
    let mut s = problem.solver(lgl, sqp)?;
    let (x, u) = problem.guess();
    s.solve_from(x, u)
}

/// Transcribe and solve the reel form of `problem` ([`TransferProblem::reel_ocp`]) cold: the
/// states of [`TransferProblem::guess`], the reel acceleration that the guessed tension implies.
///
/// # Errors
/// Invalid parameters or settings, or non-finite values during the solve.
pub fn solve_reel(
    problem: &TransferProblem,
    lgl: LglSettings,
    sqp: SqpSettings,
) -> Result<LglSolution<4, 1>, OcpError> {
    let mut s = LglSolver::new(problem.reel_ocp()?, lgl, sqp)?;
    let (x, u) = problem.guess();
    s.solve_from(&x, |t: f64| Vector1::new(ClassicReelTether::tension(&x(t), u(t)[0])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn the_rate_form_of_the_cost_is_the_cost() {
        // lagrange_with_rates(x, u, f(x, u)) must be lagrange(x, u), values and derivatives.
        for k in 0..20 {
            let s = k as f64;
            let x = Vector4::new(0.3 * s.sin(), 0.2 * s.cos(), 0.1 + 0.05 * s, -0.1 * (0.7 * s).sin());
            let u = Vector1::new(0.5 + 0.1 * s);
            let xd = x.map(Dual64::from_re);
            let mut ud = u.map(Dual64::from_re);
            ud[0].eps = 1.0;
            let t = Dual64::from_re(0.0);
            let f = ClassicTether.f(t, &xd, &ud);
            let a = LengthAccelerationCost.lagrange(t, &xd, &ud);
            let b = LengthAccelerationCost.lagrange_with_rates(t, &xd, &ud, &SVector::zeros(), &f);
            assert_eq!(a.re, b.re);
            assert_eq!(a.eps, b.eps);
        }
    }
}
