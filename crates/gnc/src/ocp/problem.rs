//! The optimal-control problem: Bolza cost, dynamics, boundary conditions, path constraints,
//! box bounds on states and controls, fixed horizon; built by [`OcpBuilder`].

use super::OcpError;
use crate::dynamics::Dynamics;
use crate::scalar::Scalar;
use nalgebra::SVector;

/// A Bolza cost Φ(t_f, x_f) + ∫ L(t, x, u) dt, written against [`Scalar`] so the solver gets
/// exact derivatives. Both terms default to zero.
pub trait OcpCost<const NX: usize, const NU: usize> {
    /// Running (Lagrange) cost L(t, x, u), per unit of time.
    fn lagrange<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>) -> S {
        let _ = (t, x, u);
        S::zero()
    }
    /// Terminal (Mayer) cost Φ(t_f, x_f).
    fn mayer<S: Scalar>(&self, tf: S, xf: &SVector<S, NX>) -> S {
        let _ = (tf, xf);
        S::zero()
    }
}

/// Path constraints g(t, x, u) with `NG` components, bounded componentwise by the problem's
/// `g_lo ≤ g ≤ g_hi`, imposed at every node.
pub trait PathConstraints<const NX: usize, const NU: usize, const NG: usize> {
    /// The constraint functions.
    fn g<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>) -> SVector<S, NG>;
}

/// No path constraints (the default of [`OcpBuilder`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoPath;

impl<const NX: usize, const NU: usize> PathConstraints<NX, NU, 0> for NoPath {
    fn g<S: Scalar>(&self, _t: S, _x: &SVector<S, NX>, _u: &SVector<S, NU>) -> SVector<S, 0> {
        SVector::<S, 0>::zeros()
    }
}

/// A complete optimal-control problem on a fixed horizon [t0, tf] (time units of the model).
///
/// Bounds use ±∞ for "none"; equal lower and upper bounds make an equality.
#[derive(Clone, Debug)]
pub struct Ocp<M, C, P, const NX: usize, const NU: usize, const NG: usize> {
    /// The dynamics ẋ = f(t, x, u).
    pub model: M,
    /// The Bolza cost.
    pub cost: C,
    /// The path constraints.
    pub path: P,
    /// Initial time (default 0).
    pub t0: f64,
    /// Final time (default 1); must exceed `t0`.
    pub tf: f64,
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
}

impl<M, C, const NX: usize, const NU: usize> Ocp<M, C, NoPath, NX, NU, 0>
where
    M: Dynamics<NX, NU>,
    C: OcpCost<NX, NU>,
{
    /// Start building a problem from its dynamics and cost; every other field has the default
    /// documented on [`Ocp`].
    pub fn builder(model: M, cost: C) -> OcpBuilder<M, C, NoPath, NX, NU, 0> {
        let inf = SVector::<f64, NX>::repeat(f64::INFINITY);
        let uinf = SVector::<f64, NU>::repeat(f64::INFINITY);
        OcpBuilder {
            ocp: Ocp {
                model,
                cost,
                path: NoPath,
                t0: 0.0,
                tf: 1.0,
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
            },
        }
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> Ocp<M, C, P, NX, NU, NG> {
    /// Check the horizon and every bound pair.
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] naming the first bad field.
    pub fn validate(&self) -> Result<(), OcpError> {
        if !(self.t0.is_finite() && self.tf.is_finite() && self.tf > self.t0) {
            return Err(OcpError::InvalidSettings {
                field: "tf",
                reason: format!("need finite t0 < tf, got t0 = {}, tf = {}", self.t0, self.tf),
            });
        }
        fn pairs(lo: &[f64], hi: &[f64], field: &'static str) -> Result<(), OcpError> {
            for (i, (l, h)) in lo.iter().zip(hi).enumerate() {
                if l.is_nan() || h.is_nan() || l > h || *l == f64::INFINITY || *h == f64::NEG_INFINITY {
                    return Err(OcpError::InvalidSettings {
                        field,
                        reason: format!("component {i}: need lo ≤ hi, got [{l}, {h}]"),
                    });
                }
            }
            Ok(())
        }
        pairs(self.x0_lo.as_slice(), self.x0_hi.as_slice(), "x0")?;
        pairs(self.xf_lo.as_slice(), self.xf_hi.as_slice(), "xf")?;
        pairs(self.x_lo.as_slice(), self.x_hi.as_slice(), "x")?;
        pairs(self.u_lo.as_slice(), self.u_hi.as_slice(), "u")?;
        pairs(self.g_lo.as_slice(), self.g_hi.as_slice(), "g")?;
        Ok(())
    }
}

/// Builder of an [`Ocp`]; see the field defaults there.
#[derive(Clone, Debug)]
#[must_use]
pub struct OcpBuilder<M, C, P, const NX: usize, const NU: usize, const NG: usize> {
    ocp: Ocp<M, C, P, NX, NU, NG>,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> OcpBuilder<M, C, P, NX, NU, NG> {
    /// The fixed horizon [t0, tf].
    pub fn horizon(mut self, t0: f64, tf: f64) -> Self {
        self.ocp.t0 = t0;
        self.ocp.tf = tf;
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
    /// Add path constraints `lo ≤ g(t, x, u) ≤ hi` (replaces any previous ones).
    pub fn path<P2, const NG2: usize>(
        self,
        path: P2,
        lo: SVector<f64, NG2>,
        hi: SVector<f64, NG2>,
    ) -> OcpBuilder<M, C, P2, NX, NU, NG2>
    where
        P2: PathConstraints<NX, NU, NG2>,
    {
        let o = self.ocp;
        OcpBuilder {
            ocp: Ocp {
                model: o.model,
                cost: o.cost,
                path,
                t0: o.t0,
                tf: o.tf,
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
            },
        }
    }
    /// Validate and return the problem.
    ///
    /// # Errors
    /// As [`Ocp::validate`].
    pub fn build(self) -> Result<Ocp<M, C, P, NX, NU, NG>, OcpError> {
        self.ocp.validate()?;
        Ok(self.ocp)
    }
}
