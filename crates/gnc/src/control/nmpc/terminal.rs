//! The soft terminal penalty of seed eq 67 as a cost wrapper.

use crate::ocp::OcpCost;
use crate::scalar::{Scalar, cst};
use nalgebra::{SMatrix, SVector};

/// The user's cost plus, when `weight` is nonzero, the soft terminal penalty
/// (x(t_f) − x_f)ᵀ S (x(t_f) − x_f) in the Mayer term (seed eq 67). Every other term is the
/// inner cost's own (its `lagrange_with_rates`, its parametric forms).
#[derive(Clone, Debug, PartialEq)]
pub struct TerminalPenalty<C, const NX: usize> {
    /// The user's cost.
    pub inner: C,
    /// Target x_f (model units).
    pub target: SVector<f64, NX>,
    /// S (zero: no penalty, the hard-terminal problem).
    pub weight: SMatrix<f64, NX, NX>,
}

impl<C, const NX: usize> TerminalPenalty<C, NX> {
    /// The inner cost alone (S = 0).
    pub fn none(inner: C) -> Self {
        Self { inner, target: SVector::zeros(), weight: SMatrix::zeros() }
    }

    fn penalty<S: Scalar>(&self, xf: &SVector<S, NX>) -> S {
        let e = SVector::<S, NX>::from_fn(|i, _| xf[i] - cst::<S>(self.target[i]));
        let mut s = S::zero();
        for i in 0..NX {
            for j in 0..NX {
                let w = self.weight[(i, j)];
                if w != 0.0 {
                    s += e[i] * e[j] * cst::<S>(w);
                }
            }
        }
        s
    }
}

impl<C, const NX: usize, const NU: usize> OcpCost<NX, NU, 0> for TerminalPenalty<C, NX>
where
    C: OcpCost<NX, NU, 0>,
{
    fn lagrange<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>) -> S {
        self.inner.lagrange(t, x, u)
    }
    fn mayer<S: Scalar>(&self, tf: S, xf: &SVector<S, NX>) -> S {
        self.inner.mayer(tf, xf) + self.penalty(xf)
    }
    fn lagrange_p<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>, p: &SVector<S, 0>) -> S {
        self.inner.lagrange_p(t, x, u, p)
    }
    fn lagrange_with_rates<S: Scalar>(
        &self,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        p: &SVector<S, 0>,
        xdot: &SVector<S, NX>,
    ) -> S {
        self.inner.lagrange_with_rates(t, x, u, p, xdot)
    }
    fn mayer_p<S: Scalar>(&self, tf: S, xf: &SVector<S, NX>, p: &SVector<S, 0>) -> S {
        self.inner.mayer_p(tf, xf, p) + self.penalty(xf)
    }
    // The penalty is a Mayer term: the running cost, and so its residuals, are the inner's.
    const RESIDUALS: usize = C::RESIDUALS;
    fn residual_with_rates<S: Scalar>(
        &self,
        i: usize,
        t: S,
        x: &SVector<S, NX>,
        u: &SVector<S, NU>,
        p: &SVector<S, 0>,
        xdot: &SVector<S, NX>,
    ) -> S {
        self.inner.residual_with_rates(i, t, x, u, p, xdot)
    }
}
