//! Model traits: continuous dynamics ẋ = f(t, x, u; p) and measurements y = h(t, x, u; p).
//!
//! A model is a struct whose fields are its parameters `p` (plain `f64`, SI units unless the type
//! says it is nondimensional). Its equations are written once, generic over [`Scalar`], with
//! compile-time state, input and output sizes. Derivatives come from forward-mode automatic
//! differentiation of that one definition ([`linearize`], [`jacobian_h`], [`hessian_lagrangian`]).
//!
//! ```
//! use gnc::dynamics::{Dynamics, linearize};
//! use gnc::scalar::{Scalar, cst};
//! use nalgebra::{SVector, Vector2, Vector1};
//!
//! /// Pendulum: θ̈ = −(g/l) sin θ + u.
//! struct Pendulum { g_over_l: f64 }
//! impl Dynamics<2, 1> for Pendulum {
//!     fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
//!         SVector::<S, 2>::new(x[1], -cst::<S>(self.g_over_l) * x[0].sin() + u[0])
//!     }
//! }
//! let lin = linearize(&Pendulum { g_over_l: 9.81 }, 0.0, &Vector2::new(0.0, 0.0), &Vector1::new(0.0));
//! assert!((lin.a[(1, 0)] + 9.81).abs() < 1e-12);
//! assert_eq!(lin.b[(1, 0)], 1.0);
//! ```

use crate::scalar::{Scalar, cst};
use nalgebra::{SMatrix, SVector};
use num_dual::{Dual2SVec64, DualSVec64, DualStruct};

/// Continuous-time dynamics ẋ = f(t, x, u) with `NX` states and `NU` inputs.
pub trait Dynamics<const NX: usize, const NU: usize> {
    /// The state derivative. Must be a pure function of its arguments and `self`.
    fn f<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>) -> SVector<S, NX>;
}

/// A measurement model y = h(t, x, u) with `NY` outputs.
pub trait MeasurementModel<const NX: usize, const NU: usize, const NY: usize> {
    /// The noise-free measurement.
    fn h<S: Scalar>(&self, t: S, x: &SVector<S, NX>, u: &SVector<S, NU>) -> SVector<S, NY>;
}

/// A first-order expansion f(t, x, u) ≈ f0 + A (x − x̄) + B (u − ū) at a point.
#[derive(Clone, Debug, PartialEq)]
pub struct Linearization<const NX: usize, const NU: usize> {
    /// f(t, x̄, ū).
    pub f0: SVector<f64, NX>,
    /// ∂f/∂x at the point.
    pub a: SMatrix<f64, NX, NX>,
    /// ∂f/∂u at the point.
    pub b: SMatrix<f64, NX, NU>,
}

fn lift<const N: usize, const K: usize>(v: &SVector<f64, N>) -> SVector<DualSVec64<K>, N> {
    v.map(DualSVec64::<K>::from_re)
}

/// Lift `v` with the identity as derivative part: the seed of a forward-mode Jacobian.
fn seed<const N: usize>(v: &SVector<f64, N>) -> SVector<DualSVec64<N>, N> {
    let mut out = lift::<N, N>(v);
    for (i, xi) in out.iter_mut().enumerate() {
        let mut e = SVector::<f64, N>::zeros();
        e[i] = 1.0;
        *xi = DualSVec64::<N>::new(v[i], num_dual::Derivative::some(e));
    }
    out
}

fn eps_rows<const M: usize, const K: usize>(y: &SVector<DualSVec64<K>, M>) -> SMatrix<f64, M, K> {
    let mut j = SMatrix::<f64, M, K>::zeros();
    for r in 0..M {
        if let Some(e) = y[r].eps.0.as_ref() {
            for c in 0..K {
                j[(r, c)] = e[c];
            }
        }
    }
    j
}

/// Linearise `model` at (t, x, u): value, ∂f/∂x and ∂f/∂u by forward-mode AD (exact to rounding).
pub fn linearize<M: Dynamics<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    t: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
) -> Linearization<NX, NU> {
    let ya = model.f(cst(t), &seed(x), &lift::<NU, NX>(u));
    let yb = model.f(cst(t), &lift::<NX, NU>(x), &seed(u));
    Linearization { f0: ya.map(|v| v.re()), a: eps_rows(&ya), b: eps_rows(&yb) }
}

/// Value and Jacobian ∂h/∂x of a measurement model at (t, x, u), by forward-mode AD.
pub fn jacobian_h<M: MeasurementModel<NX, NU, NY>, const NX: usize, const NU: usize, const NY: usize>(
    model: &M,
    t: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
) -> (SVector<f64, NY>, SMatrix<f64, NY, NX>) {
    let y = model.h(cst(t), &seed(x), &u.map(DualSVec64::<NX>::from_re));
    (y.map(|v| v.re()), eps_rows(&y))
}

/// Value and Jacobian of any vector function written against [`Scalar`].
pub fn jacobian<const N: usize, const M: usize>(
    g: impl FnOnce(&SVector<DualSVec64<N>, N>) -> SVector<DualSVec64<N>, M>,
    x: &SVector<f64, N>,
) -> (SVector<f64, M>, SMatrix<f64, M, N>) {
    let y = g(&seed(x));
    (y.map(|v| v.re()), eps_rows(&y))
}

/// Hessian of the weighted sum λᵀ f(t, x, u) with respect to x (`NX×NX`), the block an SQP
/// needs for the dynamics' contribution to the Lagrangian Hessian; second-order duals, one pass.
///
/// Derivatives with respect to `u` are obtained by writing the model with the input folded into
/// the state (see [`hessian`] for arbitrary stacked variables).
pub fn hessian_lagrangian<M: Dynamics<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    t: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    lambda: &SVector<f64, NX>,
) -> SMatrix<f64, NX, NX> {
    hessian(
        |xd| {
            let fx = model.f(cst(t), xd, &u.map(Dual2SVec64::<NX>::from_re));
            let mut s = Dual2SVec64::<NX>::from_re(0.0);
            for i in 0..NX {
                s += fx[i] * lambda[i];
            }
            s
        },
        x,
    )
    .2
}

/// Value, gradient and Hessian of a scalar function written against [`Scalar`].
pub fn hessian<const N: usize>(
    g: impl Fn(&SVector<Dual2SVec64<N>, N>) -> Dual2SVec64<N>,
    x: &SVector<f64, N>,
) -> (f64, SVector<f64, N>, SMatrix<f64, N, N>) {
    let (v, gr, h) = num_dual::hessian(|xd: SVector<Dual2SVec64<N>, N>| g(&xd), x);
    (v, gr, h)
}

/// Central finite-difference Jacobian of `g` (a test oracle, and the thesis's way of linearising
/// through a simulator). `step` is the absolute perturbation per component.
pub fn jacobian_fd<const N: usize, const M: usize>(
    mut g: impl FnMut(&SVector<f64, N>) -> SVector<f64, M>,
    x: &SVector<f64, N>,
    step: f64,
) -> SMatrix<f64, M, N> {
    let mut j = SMatrix::<f64, M, N>::zeros();
    for c in 0..N {
        let mut xp = *x;
        let mut xm = *x;
        xp[c] += step;
        xm[c] -= step;
        let d = (g(&xp) - g(&xm)) / (2.0 * step);
        j.set_column(c, &d);
    }
    j
}

/// Evaluate `model.f` at plain `f64` values (convenience for simulators).
#[inline]
pub fn eval<M: Dynamics<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    t: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
) -> SVector<f64, NX> {
    model.f(t, x, u)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deliberately nonlinear 3-state, 2-input model (coupled, trigonometric, rational, exp).
    struct Nonlinear;
    impl Dynamics<3, 2> for Nonlinear {
        fn f<S: Scalar>(&self, t: S, x: &SVector<S, 3>, u: &SVector<S, 2>) -> SVector<S, 3> {
            SVector::<S, 3>::new(
                x[1] * x[2].sin() + u[0] * t,
                (x[0] * x[0] + cst::<S>(1.0)).ln() - x[2] / (cst::<S>(2.0) + x[1] * x[1]),
                (x[0] * u[1]).exp() * x[1].cos() + u[0] * u[1] * x[2],
            )
        }
    }

    #[test]
    fn ad_jacobians_match_central_differences() {
        let x = SVector::<f64, 3>::new(0.7, -1.3, 0.4);
        let u = SVector::<f64, 2>::new(0.9, -0.6);
        let t = 1.7;
        let lin = linearize(&Nonlinear, t, &x, &u);
        let fa = jacobian_fd(|xx| Nonlinear.f(t, xx, &u), &x, 1e-5);
        let fb = jacobian_fd(|uu| Nonlinear.f(t, &x, uu), &u, 1e-5);
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1.0);
        for (a, b) in lin.a.iter().zip(fa.iter()) {
            assert!(rel(*a, *b) < 1e-6, "A: ad {a} fd {b}");
        }
        for (a, b) in lin.b.iter().zip(fb.iter()) {
            assert!(rel(*a, *b) < 1e-6, "B: ad {a} fd {b}");
        }
        assert_eq!(lin.f0, Nonlinear.f(t, &x, &u));
    }

    #[test]
    fn lagrangian_hessian_matches_differenced_jacobians() {
        let x = SVector::<f64, 3>::new(0.2, 0.5, -0.8);
        let u = SVector::<f64, 2>::new(0.3, 1.1);
        let lam = SVector::<f64, 3>::new(1.5, -0.4, 0.7);
        let h = hessian_lagrangian(&Nonlinear, 0.3, &x, &u, &lam);
        let grad = |xx: &SVector<f64, 3>| linearize(&Nonlinear, 0.3, xx, &u).a.transpose() * lam;
        let hfd = jacobian_fd(grad, &x, 1e-5);
        for (a, b) in h.iter().zip(hfd.iter()) {
            assert!((a - b).abs() < 1e-6 * b.abs().max(1.0), "{a} vs {b}");
        }
        assert!((h - h.transpose()).norm() < 1e-12);
    }
}
