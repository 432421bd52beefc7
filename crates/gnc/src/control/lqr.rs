//! Linear–quadratic regulators: the discrete algebraic Riccati equation by the structure-
//! preserving doubling algorithm (Chu, Fan & Lin 2005), and the resulting gain.
//!
//! P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q,  K = (R + BᵀPB)⁻¹ BᵀPA,  u = −K x.
//!
//! ```
//! use gnc::control::lqr::dlqr;
//! use nalgebra::Matrix1;
//! // Scalar x⁺ = 2x + u, Q = R = 1: P solves P = 4P − 4P²/(1+P) + 1, i.e. P² − 4P − 1 = 0.
//! let (k, p) = dlqr(&Matrix1::new(2.0), &Matrix1::new(1.0), &Matrix1::new(1.0), &Matrix1::new(1.0)).unwrap();
//! assert!((p[0] - (2.0 + 5f64.sqrt())).abs() < 1e-12);
//! assert!((2.0 - k[0]).abs() < 1.0); // closed loop stable
//! ```

use nalgebra::SMatrix;

/// Why a Riccati solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// A matrix that must be invertible was singular (R not positive definite, or the pair
    /// (A, B) not stabilisable / (A, Q) with unobservable modes on the unit circle).
    #[error("singular matrix in the Riccati iteration (check R > 0, (A, B) stabilisable)")]
    Singular,
    /// The doubling iteration did not converge in 100 steps.
    #[error("Riccati doubling did not converge")]
    NotConverged,
    /// A non-finite entry in the data.
    #[error("non-finite entry in A, B, Q or R")]
    NonFinite,
}

/// Solve the discrete algebraic Riccati equation for the stabilising P (symmetric, PSD).
///
/// # Errors
/// [`RiccatiError`] when the data are non-finite or the problem has no stabilising solution.
pub fn dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<SMatrix<f64, N, N>, RiccatiError> {
    if !(a.iter().chain(b.iter()).chain(q.iter()).chain(r.iter()).all(|v| v.is_finite())) {
        return Err(RiccatiError::NonFinite);
    }
    let rinv = r.try_inverse().ok_or(RiccatiError::Singular)?;
    let eye = SMatrix::<f64, N, N>::identity();
    // SDA: A_k, G_k = B R⁻¹ Bᵀ, H_k → P.
    let mut ak = *a;
    let mut gk = b * rinv * b.transpose();
    let mut hk = *q;
    for _ in 0..100 {
        let w = (eye + gk * hk).try_inverse().ok_or(RiccatiError::Singular)?;
        let a_next = ak * w * ak;
        let g_next = gk + ak * w * gk * ak.transpose();
        let h_next = hk + ak.transpose() * hk * w * ak;
        let delta = (h_next - hk).norm() / h_next.norm().max(1e-300);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if delta < 1e-14 {
            let p = (hk + hk.transpose()) * 0.5;
            return Ok(p);
        }
    }
    Err(RiccatiError::NotConverged)
}

/// Discrete LQR: the gain K (u = −K x) and the Riccati solution P.
///
/// # Errors
/// As [`dare`].
pub fn dlqr<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<(SMatrix<f64, M, N>, SMatrix<f64, N, N>), RiccatiError> {
    let p = dare(a, b, q, r)?;
    let s = r + b.transpose() * p * b;
    let k = s.try_inverse().ok_or(RiccatiError::Singular)? * b.transpose() * p * a;
    Ok((k, p))
}

/// True when the closed loop A − BK is Schur stable (spectral radius < 1), checked by repeated
/// squaring: ‖(A − BK)^(2¹²)‖ → 0 iff ρ < 1 (margins closer than ~1e-3 are reported unstable).
pub fn is_stabilising<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    k: &SMatrix<f64, M, N>,
) -> bool {
    let acl = a - b * k;
    let mut m = acl;
    // ‖Acl^(2^j)‖ → 0 iff ρ(Acl) < 1.
    for _ in 0..12 {
        m = m * m;
    }
    m.norm() < 1e-3
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dare_residual_vanishes_and_gain_stabilises() {
        // Discretised double integrator with an unstable extra mode.
        let h = 0.1;
        let a = SMatrix::<f64, 3, 3>::new(1.0, h, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.05);
        let b = SMatrix::<f64, 3, 2>::new(0.5 * h * h, 0.0, h, 0.0, 0.0, 0.3);
        let q = SMatrix::<f64, 3, 3>::from_diagonal(&nalgebra::Vector3::new(1.0, 0.5, 2.0));
        let r = SMatrix::<f64, 2, 2>::from_diagonal(&nalgebra::Vector2::new(0.1, 0.2));
        let (k, p) = dlqr(&a, &b, &q, &r).unwrap();
        let res = a.transpose() * p * a
            - a.transpose()
                * p
                * b
                * (r + b.transpose() * p * b).try_inverse().unwrap()
                * b.transpose()
                * p
                * a
            + q
            - p;
        assert!(res.norm() < 1e-10 * p.norm(), "residual {}", res.norm());
        assert!(p.symmetric_eigen().eigenvalues.min() > 0.0);
        assert!(is_stabilising(&a, &b, &k));
        assert!(!is_stabilising(&a, &b, &SMatrix::<f64, 2, 3>::zeros()));
    }
}
