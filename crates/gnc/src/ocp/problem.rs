//! The optimal-control problem: Bolza cost, dynamics, boundary conditions, path constraints,
//! box bounds on states and controls, a fixed or free final time and static parameters; built
//! by [`OcpBuilder`].
//!
//! # Free final time
//!
//! By default the horizon [t0, tf] is fixed. [`OcpBuilder::free_final_time`] makes tf a
//! decision variable with bounds t0 < tf_lo ≤ tf ≤ tf_hi (both finite); the horizon's tf is
//! then the initial guess. t0 always stays fixed.
//!
//! # Static parameters
//!
//! `NP` decision variables p that are constant over the horizon (default `NP = 0`: none). They
//! enter the dynamics through [`ParametricDynamics`], the cost through
//! [`OcpCost::lagrange_p`] / [`OcpCost::mayer_p`] and the path constraints through
//! [`PathConstraints::g`]; bounds and the initial guess are set by [`OcpBuilder::parameters`].
//!
//! The sizes are const generics like the state and control sizes, so with `NP = 0` every
//! parameter vector is zero-sized and the transcription skips the parameter passes at compile
//! time: problems without parameters pay nothing. [`crate::dynamics::Dynamics`] (shared with
//! the simulator and the estimators) and [`OcpCost`] (implemented by many problems) are left as
//! they are: every `Dynamics<NX, NU>` is a `ParametricDynamics<NX, NU, 0>` by a blanket
//! implementation, and the cost's parametric methods default to the plain ones.

use super::OcpError;
use crate::dynamics::Dynamics;
use crate::scalar::Scalar;
use nalgebra::SVector;

/// Dynamics ẋ = f(t, x, u, p) with `NP` static parameters p, written against [`Scalar`].
///
/// Every [`Dynamics<NX, NU>`](Dynamics) model is a `ParametricDynamics<NX, NU, 0>` (blanket
/// implementation), so a problem without parameters needs nothing more. Implement this trait
/// directly for a model whose parameters are decision variables. (A type that implements
/// both `Dynamics<NX, NU>` and `ParametricDynamics<NX, NU, NP>` for some `NP > 0` makes `NP`
/// ambiguous in [`Ocp::builder`]: name the problem's type then.)
pub trait ParametricDynamics<const NX: usize, const NU: usize, const NP: usize> {
    /// The state derivative at time t for parameters p. Must be a pure function of its
    /// arguments and `self`.
    fn f_p<S: Scalar>(
        &self,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        p: &SVector<S, NP>,
    ) -> SVector<S, NX>;
}

impl<M, const NX: usize, const NU: usize> ParametricDynamics<NX, NU, 0> for M
where
    M: Dynamics<NX, NU>,
{
    #[inline(always)]
    fn f_p<S: Scalar>(
        &self,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        _p: &SVector<S, 0>,
    ) -> SVector<S, NX> {
        self.f(t, x, u)
    }
}

/// A Bolza cost Φ(t_f, x_f, p) + ∫ L(t, x, u, p) dt, written against [`Scalar`] so the solver
/// gets exact derivatives. Every method has a default: [`lagrange`](Self::lagrange) and
/// [`mayer`](Self::mayer) are zero, and the parametric [`lagrange_p`](Self::lagrange_p) and
/// [`mayer_p`](Self::mayer_p) (the ones the transcription calls) ignore p and call them. A cost
/// without parameters implements the first two; a cost that depends on p overrides the `_p`
/// methods. `NP` defaults to 0.
pub trait OcpCost<const NX: usize, const NU: usize, const NP: usize = 0> {
    /// Running (Lagrange) cost L(t, x, u), per unit of time (default 0).
    fn lagrange<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>) -> S {
        let _ = (t, x, u);
        S::zero()
    }
    /// Terminal (Mayer) cost Φ(t_f, x_f) (default 0). With a free final time, t_f is a
    /// decision variable: Φ = t_f gives a minimum-time problem.
    fn mayer<S: Scalar>(&self, tf: S, xf: &SVector<S, NX>) -> S {
        let _ = (tf, xf);
        S::zero()
    }
    /// Running cost with the parameters, L(t, x, u, p) (default [`lagrange`](Self::lagrange)).
    fn lagrange_p<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>, p: &SVector<S, NP>) -> S {
        let _ = p;
        self.lagrange(t, x, u)
    }
    /// Running cost given the state rates ẋ = f(t, x, u, p) that the transcription has just
    /// evaluated at the same point (default [`lagrange_p`](Self::lagrange_p), ignoring them).
    /// Override it for a cost on the rates — an acceleration or a jerk penalty — so the model is
    /// not evaluated a second time inside the cost (in the Hessian that is once per pair of
    /// variables per node). It must equal `lagrange_p(t, x, u, p)` whenever `xdot` is the
    /// model's f there.
    fn lagrange_with_rates<S: Scalar>(
        &self,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        p: &SVector<S, NP>,
        xdot: &SVector<S, NX>,
    ) -> S {
        let _ = xdot;
        self.lagrange_p(t, x, u, p)
    }
    /// Terminal cost with the parameters, Φ(t_f, x_f, p) (default [`mayer`](Self::mayer)).
    fn mayer_p<S: Scalar>(&self, tf: S, xf: &SVector<S, NX>, p: &SVector<S, NP>) -> S {
        let _ = p;
        self.mayer(tf, xf)
    }
    /// The number of residuals r_i when the running cost is a sum of squares
    /// L = Σ_i r_i(t, x, u, p, ẋ)² (default 0: not declared one). A least-squares cost lets
    /// the real-time iteration use the Gauss–Newton Hessian 2 Σ_i ∇r_i ∇r_iᵀ, built from first
    /// derivatives ([`crate::ocp::SqpSettings::rti_hessian`]).
    const RESIDUALS: usize = 0;
    /// Residual i < [`RESIDUALS`](Self::RESIDUALS) of the running cost, given the state rates
    /// as [`lagrange_with_rates`](Self::lagrange_with_rates); Σ_i r_i² must equal
    /// `lagrange_with_rates` (default 0).
    fn residual_with_rates<S: Scalar>(
        &self,
        i: usize,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        p: &SVector<S, NP>,
        xdot: &SVector<S, NX>,
    ) -> S {
        let _ = (i, t, x, u, p, xdot);
        S::zero()
    }
}

/// Path constraints g(t, x, u, p) with `NG` components, bounded componentwise by the problem's
/// `g_lo ≤ g ≤ g_hi`, imposed at every node. p holds the `NP` static parameters (default
/// `NP = 0`: an empty vector to ignore).
pub trait PathConstraints<const NX: usize, const NU: usize, const NG: usize, const NP: usize = 0> {
    /// The constraint functions.
    fn g<S: Scalar>(
        &self,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        p: &SVector<S, NP>,
    ) -> SVector<S, NG>;
}

/// No path constraints (the default of [`OcpBuilder`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoPath;

impl<const NX: usize, const NU: usize, const NP: usize> PathConstraints<NX, NU, 0, NP> for NoPath {
    fn g<S: Scalar>(
        &self,
        _t: S,
        _x: &SVector<S, NX>,
        _u: &SVector<S, NU>,
        _p: &SVector<S, NP>,
    ) -> SVector<S, 0> {
        SVector::<S, 0>::zeros()
    }
}

/// A complete optimal-control problem on the horizon [t0, tf] (time units of the model), with
/// `NX` states, `NU` controls, `NG` path constraints and `NP` static parameters (default 0).
///
/// Bounds use ±∞ for "none"; equal lower and upper bounds make an equality.
#[derive(Clone, Debug)]
pub struct Ocp<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize = 0> {
    /// The dynamics ẋ = f(t, x, u, p).
    pub model: M,
    /// The Bolza cost.
    pub cost: C,
    /// The path constraints.
    pub path: P,
    /// Initial time (default 0); always fixed.
    pub t0: f64,
    /// Final time (default 1); must exceed `t0`. With a free final time
    /// ([`tf_bounds`](Self::tf_bounds) set), the initial guess of tf.
    pub tf: f64,
    /// `None` (the default): tf is fixed. `Some((lo, hi))`: tf is a decision variable with
    /// lo ≤ tf ≤ hi, both finite, t0 < lo ≤ hi, and the guess [`tf`](Self::tf) within them.
    pub tf_bounds: Option<(f64, f64)>,
    /// Lower bounds on x(t0) (default −∞).
    pub x0_lo: SVector<f64, NX>,
    /// Upper bounds on x(t0) (default +∞).
    pub x0_hi: SVector<f64, NX>,
    /// Lower bounds on x(tf) (default −∞).
    pub xf_lo: SVector<f64, NX>,
    /// Upper bounds on x(tf) (default +∞).
    pub xf_hi: SVector<f64, NX>,
    /// Lower state bounds on the whole horizon (default −∞).
    pub x_lo: SVector<f64, NX>,
    /// Upper state bounds on the whole horizon (default +∞).
    pub x_hi: SVector<f64, NX>,
    /// Lower control bounds (default −∞).
    pub u_lo: SVector<f64, NU>,
    /// Upper control bounds (default +∞).
    pub u_hi: SVector<f64, NU>,
    /// Lower path-constraint bounds (default −∞).
    pub g_lo: SVector<f64, NG>,
    /// Upper path-constraint bounds (default +∞).
    pub g_hi: SVector<f64, NG>,
    /// Lower parameter bounds (default −∞).
    pub p_lo: SVector<f64, NP>,
    /// Upper parameter bounds (default +∞).
    pub p_hi: SVector<f64, NP>,
    /// Initial guess of the parameters (default 0); must lie within the bounds.
    pub p_guess: SVector<f64, NP>,
}

impl<M, C, const NX: usize, const NU: usize, const NP: usize> Ocp<M, C, NoPath, NX, NU, 0, NP>
where
    M: ParametricDynamics<NX, NU, NP>,
    C: OcpCost<NX, NU, NP>,
{
    /// Start building a problem from its dynamics and cost; every other field has the default
    /// documented on [`Ocp`]. The number of parameters `NP` comes from the model (0 for a
    /// [`Dynamics`] model).
    pub fn builder(model: M, cost: C) -> OcpBuilder<M, C, NoPath, NX, NU, 0, NP> {
        let inf = SVector::<f64, NX>::repeat(f64::INFINITY);
        let uinf = SVector::<f64, NU>::repeat(f64::INFINITY);
        let pinf = SVector::<f64, NP>::repeat(f64::INFINITY);
        OcpBuilder {
            ocp: Ocp {
                model,
                cost,
                path: NoPath,
                t0: 0.0,
                tf: 1.0,
                tf_bounds: None,
                x0_lo: -inf,
                x0_hi: inf,
                xf_lo: -inf,
                xf_hi: inf,
                x_lo: -inf,
                x_hi: inf,
                u_lo: -uinf,
                u_hi: uinf,
                g_lo: SVector::zeros(),
                g_hi: SVector::zeros(),
                p_lo: -pinf,
                p_hi: pinf,
                p_guess: SVector::zeros(),
            },
        }
    }
}

fn bad(field: &'static str, reason: String) -> OcpError {
    OcpError::InvalidSettings { field, reason }
}

/// Check that t0 < tf_lo ≤ tf_hi, both finite, and (when given) that the guess lies within.
pub(crate) fn check_tf_bounds(t0: f64, lo: f64, hi: f64, guess: Option<f64>) -> Result<(), OcpError> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(bad("tf_bounds", format!("need finite bounds, got [{lo}, {hi}]")));
    }
    if lo > hi {
        return Err(bad("tf_bounds", format!("need lo ≤ hi, got [{lo}, {hi}]")));
    }
    if lo <= t0 {
        return Err(bad("tf_bounds", format!("need t0 < lo, got t0 = {t0}, lo = {lo}")));
    }
    if let Some(tf) = guess
        && !(lo..=hi).contains(&tf)
    {
        return Err(bad("tf", format!("the guess tf = {tf} is outside the bounds [{lo}, {hi}]")));
    }
    Ok(())
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize>
    Ocp<M, C, P, NX, NU, NG, NP>
{
    /// Whether the final time is a decision variable.
    pub fn is_final_time_free(&self) -> bool {
        self.tf_bounds.is_some()
    }

    /// Check the horizon and every bound pair.
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] naming the first bad field: `tf` (horizon, or a free-time
    /// guess outside its bounds), `tf_bounds`, `x0`, `xf`, `x`, `u`, `g`, `p` (parameter
    /// bounds) or `p_guess`.
    pub fn validate(&self) -> Result<(), OcpError> {
        if !(self.t0.is_finite() && self.tf.is_finite() && self.tf > self.t0) {
            return Err(bad("tf", format!("need finite t0 < tf, got t0 = {}, tf = {}", self.t0, self.tf)));
        }
        if let Some((lo, hi)) = self.tf_bounds {
            check_tf_bounds(self.t0, lo, hi, Some(self.tf))?;
        }
        fn pairs(lo: &[f64], hi: &[f64], field: &'static str) -> Result<(), OcpError> {
            for (i, (l, h)) in lo.iter().zip(hi).enumerate() {
                if l.is_nan() || h.is_nan() || l > h || *l == f64::INFINITY || *h == f64::NEG_INFINITY {
                    return Err(bad(field, format!("component {i}: need lo ≤ hi, got [{l}, {h}]")));
                }
            }
            Ok(())
        }
        pairs(self.x0_lo.as_slice(), self.x0_hi.as_slice(), "x0")?;
        pairs(self.xf_lo.as_slice(), self.xf_hi.as_slice(), "xf")?;
        pairs(self.x_lo.as_slice(), self.x_hi.as_slice(), "x")?;
        pairs(self.u_lo.as_slice(), self.u_hi.as_slice(), "u")?;
        pairs(self.g_lo.as_slice(), self.g_hi.as_slice(), "g")?;
        pairs(self.p_lo.as_slice(), self.p_hi.as_slice(), "p")?;
        for i in 0..NP {
            let (l, h, v) = (self.p_lo[i], self.p_hi[i], self.p_guess[i]);
            if !(v.is_finite() && l <= v && v <= h) {
                return Err(bad(
                    "p_guess",
                    format!("component {i}: the guess {v} is not finite within [{l}, {h}]"),
                ));
            }
        }
        Ok(())
    }
}

/// Builder of an [`Ocp`]; see the field defaults there.
#[derive(Clone, Debug)]
#[must_use]
pub struct OcpBuilder<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize = 0> {
    ocp: Ocp<M, C, P, NX, NU, NG, NP>,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize, const NP: usize>
    OcpBuilder<M, C, P, NX, NU, NG, NP>
{
    /// The horizon [t0, tf] (default [0, 1]); with a free final time, tf is the initial guess.
    pub fn horizon(mut self, t0: f64, tf: f64) -> Self {
        self.ocp.t0 = t0;
        self.ocp.tf = tf;
        self
    }
    /// Make the final time a decision variable with `tf_lo ≤ tf ≤ tf_hi` (both finite,
    /// t0 < tf_lo); the horizon's tf (see [`horizon`](Self::horizon)) is the initial guess and
    /// must lie within. Default: fixed final time.
    pub fn free_final_time(mut self, tf_lo: f64, tf_hi: f64) -> Self {
        self.ocp.tf_bounds = Some((tf_lo, tf_hi));
        self
    }
    /// Bounds and initial guess of the static parameters (default: unbounded, guess 0). The
    /// guess must lie within the bounds.
    pub fn parameters(mut self, lo: SVector<f64, NP>, hi: SVector<f64, NP>, guess: SVector<f64, NP>) -> Self {
        self.ocp.p_lo = lo;
        self.ocp.p_hi = hi;
        self.ocp.p_guess = guess;
        self
    }
    /// Fix x(t0) = x0.
    pub fn initial_state(mut self, x0: SVector<f64, NX>) -> Self {
        self.ocp.x0_lo = x0;
        self.ocp.x0_hi = x0;
        self
    }
    /// Bound x(t0) componentwise.
    pub fn initial_bounds(mut self, lo: SVector<f64, NX>, hi: SVector<f64, NX>) -> Self {
        self.ocp.x0_lo = lo;
        self.ocp.x0_hi = hi;
        self
    }
    /// Fix x(tf) = xf.
    pub fn terminal_state(mut self, xf: SVector<f64, NX>) -> Self {
        self.ocp.xf_lo = xf;
        self.ocp.xf_hi = xf;
        self
    }
    /// Bound x(tf) componentwise (±∞ leaves a component free).
    pub fn terminal_bounds(mut self, lo: SVector<f64, NX>, hi: SVector<f64, NX>) -> Self {
        self.ocp.xf_lo = lo;
        self.ocp.xf_hi = hi;
        self
    }
    /// Bounds on the state over the whole horizon.
    pub fn state_bounds(mut self, lo: SVector<f64, NX>, hi: SVector<f64, NX>) -> Self {
        self.ocp.x_lo = lo;
        self.ocp.x_hi = hi;
        self
    }
    /// Bounds on the control over the whole horizon.
    pub fn control_bounds(mut self, lo: SVector<f64, NU>, hi: SVector<f64, NU>) -> Self {
        self.ocp.u_lo = lo;
        self.ocp.u_hi = hi;
        self
    }
    /// Add path constraints `lo ≤ g(t, x, u, p) ≤ hi` (replaces any previous ones).
    pub fn path<P2, const NG2: usize>(
        self,
        path: P2,
        lo: SVector<f64, NG2>,
        hi: SVector<f64, NG2>,
    ) -> OcpBuilder<M, C, P2, NX, NU, NG2, NP>
    where
        P2: PathConstraints<NX, NU, NG2, NP>,
    {
        let o = self.ocp;
        OcpBuilder {
            ocp: Ocp {
                model: o.model,
                cost: o.cost,
                path,
                t0: o.t0,
                tf: o.tf,
                tf_bounds: o.tf_bounds,
                x0_lo: o.x0_lo,
                x0_hi: o.x0_hi,
                xf_lo: o.xf_lo,
                xf_hi: o.xf_hi,
                x_lo: o.x_lo,
                x_hi: o.x_hi,
                u_lo: o.u_lo,
                u_hi: o.u_hi,
                g_lo: lo,
                g_hi: hi,
                p_lo: o.p_lo,
                p_hi: o.p_hi,
                p_guess: o.p_guess,
            },
        }
    }
    /// Validate and return the problem.
    ///
    /// # Errors
    /// As [`Ocp::validate`].
    pub fn build(self) -> Result<Ocp<M, C, P, NX, NU, NG, NP>, OcpError> {
        self.ocp.validate()?;
        Ok(self.ocp)
    }
}
