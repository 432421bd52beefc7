//! The scalar abstraction: one model definition serves `f64` and forward-mode dual numbers.

use num_dual::DualNum;

/// A real scalar usable inside model equations: `f64`, or any `num-dual` dual type over `f64`
/// (first-order [`num_dual::DualSVec64`], second-order [`num_dual::Dual2SVec64`],
/// [`num_dual::HyperDual64`], …).
///
/// Model code is written once against this bound; values come from `S = f64`, Jacobians from
/// `S = DualSVec64<N>` and Hessians from `S = Dual2SVec64<N>`. Constants enter through [`cst`].
pub trait Scalar: DualNum<Primitive = f64> + nalgebra::RealField + Copy {}

impl<T: DualNum<Primitive = f64> + nalgebra::RealField + Copy> Scalar for T {}

/// Lift an `f64` constant into any [`Scalar`] (a dual with zero derivative part).
///
/// ```
/// use gnc::scalar::cst;
/// let two: f64 = cst(2.0);
/// assert_eq!(two, 2.0);
/// ```
#[inline(always)]
pub fn cst<S: Scalar>(x: f64) -> S {
    <S as From<f64>>::from(x)
}

/// The real (value) part of any [`Scalar`].
#[inline(always)]
pub fn re<S: Scalar>(x: S) -> f64 {
    x.re()
}
