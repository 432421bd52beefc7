//! Linear models: discretisation of a continuous linearisation.
//!
//! - Zero-order hold: for ẋ = A x + B u with u held over [0, T],
//!   x⁺ = Φ x + Γ u with `exp([[A, B], [0, 0]] T) = [[Φ, Γ], [0, I]]` (Van Loan).
//! - RK4-consistent: the exact Jacobians of one RK4 step of the nonlinear model (u held), by AD,
//!   so a discrete filter or MPC that propagates with RK4 is linearised consistently.
//!
//! ```
//! use gnc::linear::zoh;
//! use nalgebra::Matrix1;
//! // ẋ = −x + u: Φ = e^{−T}, Γ = 1 − e^{−T}.
//! let (phi, gamma) = zoh(&Matrix1::new(-1.0), &Matrix1::new(1.0), 0.5);
//! assert!((phi[0] - (-0.5f64).exp()).abs() < 1e-14);
//! assert!((gamma[0] - (1.0 - (-0.5f64).exp())).abs() < 1e-14);
//! ```

use crate::dynamics::{Dynamics, jacobian};
use crate::scalar::{Scalar, cst};
use nalgebra::{DMatrix, SMatrix, SVector};

/// Zero-order-hold discretisation (Φ, Γ) of (A, B) over sample time `t_s` (s).
pub fn zoh<const NX: usize, const NU: usize>(
    a: &SMatrix<f64, NX, NX>,
    b: &SMatrix<f64, NX, NU>,
    t_s: f64,
) -> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>) {
    let n = NX + NU;
    let mut m = DMatrix::<f64>::zeros(n, n);
    m.view_mut((0, 0), (NX, NX)).copy_from(&(a * t_s));
    m.view_mut((0, NX), (NX, NU)).copy_from(&(b * t_s));
    let e = m.exp();
    let phi = SMatrix::<f64, NX, NX>::from_fn(|i, j| e[(i, j)]);
    let gamma = SMatrix::<f64, NX, NU>::from_fn(|i, j| e[(i, NX + j)]);
    (phi, gamma)
}

/// One RK4 step of a model with the input held, generic over the scalar (so it can be
/// differentiated): the discrete process model the seed's filter uses.
pub fn rk4_model_step<M: Dynamics<NX, NU>, S: Scalar, const NX: usize, const NU: usize>(
    model: &M,
    t: f64,
    x: &SVector<S, NX>,
    u: &SVector<S, NU>,
    h: f64,
) -> SVector<S, NX> {
    let hs: S = cst(h);
    let half: S = cst(0.5 * h);
    let k1 = model.f(cst(t), x, u);
    let k2 = model.f(cst(t + 0.5 * h), &(x + k1 * half), u);
    let k3 = model.f(cst(t + 0.5 * h), &(x + k2 * half), u);
    let k4 = model.f(cst(t + h), &(x + k3 * hs), u);
    x + (k1 + (k2 + k3) * cst::<S>(2.0) + k4) * cst::<S>(h / 6.0)
}

/// The RK4-consistent discrete linearisation: x⁺ ≈ x⁺(x̄, ū) + F (x − x̄) + G (u − ū),
/// with F, G the exact derivatives of [`rk4_model_step`] by forward-mode AD.
pub fn rk4_discretize<M: Dynamics<NX, NU>, const NX: usize, const NU: usize>(
    model: &M,
    t: f64,
    x: &SVector<f64, NX>,
    u: &SVector<f64, NU>,
    h: f64,
) -> (SVector<f64, NX>, SMatrix<f64, NX, NX>, SMatrix<f64, NX, NU>) {
    let (x1, f) = jacobian(|xd| rk4_model_step(model, t, xd, &u.map(cst), h), x);
    let (_, g) = jacobian(|ud| rk4_model_step(model, t, &x.map(cst), ud, h), u);
    (x1, f, g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::linearize;

    struct Osc;
    impl Dynamics<2, 1> for Osc {
        fn f<S: Scalar>(&self, _t: S, x: &SVector<S, 2>, u: &SVector<S, 1>) -> SVector<S, 2> {
            SVector::<S, 2>::new(x[1], -x[0] * cst::<S>(4.0) - x[1] * cst::<S>(0.3) + u[0])
        }
    }

    #[test]
    fn zoh_and_rk4_agree_for_a_linear_model_at_small_steps() {
        let lin = linearize(&Osc, 0.0, &SVector::zeros(), &SVector::zeros());
        let h = 1e-2;
        let (phi, gamma) = zoh(&lin.a, &lin.b, h);
        let (_, f, g) = rk4_discretize(&Osc, 0.0, &SVector::zeros(), &SVector::zeros(), h);
        // RK4 matches the exponential to O(h^5) per step.
        assert!((phi - f).norm() < 1e-10, "{}", (phi - f).norm());
        assert!((gamma - g).norm() < 1e-10);
        // Φ is the flow: a state advanced by Φ twice equals Φ(2h).
        let (phi2, _) = zoh(&lin.a, &lin.b, 2.0 * h);
        assert!((phi * phi - phi2).norm() < 1e-14);
    }
}
