//! Linear–quadratic regulators on fixed-size matrices: the continuous and discrete algebraic
//! Riccati equations (solved by [`super::riccati`]: structure-preserving doubling, with a
//! Cayley transform for the continuous one) and the resulting gains, u = −K x.
//!
//! Continuous: AᵀP + PA − PBR⁻¹BᵀP + Q = 0, K = R⁻¹BᵀP.
//! Discrete: P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q, K = (R + BᵀPB)⁻¹ BᵀPA.
//!
//! ```
//! use gnc::control::lqr::{dlqr, lqr};
//! use nalgebra::Matrix1;
//! // Scalar x⁺ = 2x + u, Q = R = 1: P solves P = 4P − 4P²/(1+P) + 1, i.e. P² − 4P − 1 = 0.
//! let (k, p) = dlqr(&Matrix1::new(2.0), &Matrix1::new(1.0), &Matrix1::new(1.0), &Matrix1::new(1.0)).unwrap();
//! assert!((p[0] - (2.0 + 5f64.sqrt())).abs() < 1e-12);
//! assert!((2.0 - k[0]).abs() < 1.0); // closed loop stable
//! // Scalar ẋ = x + u, Q = R = 1: 2P − P² + 1 = 0, P = 1 + √2, K = P.
//! let (k, _) = lqr(&Matrix1::new(1.0), &Matrix1::new(1.0), &Matrix1::new(1.0), &Matrix1::new(1.0)).unwrap();
//! assert!((k[0] - (1.0 + 2f64.sqrt())).abs() < 1e-12);
//! ```

pub use super::riccati::RiccatiError;
use super::riccati::{self, spectral_abscissa, spectral_radius};
use nalgebra::{DMatrix, SMatrix};

fn dyn_of<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn fixed_of<const R: usize, const C: usize>(m: &DMatrix<f64>) -> SMatrix<f64, R, C> {
    SMatrix::<f64, R, C>::from_column_slice(m.as_slice())
}

/// The stabilising solution P of the discrete algebraic Riccati equation (symmetric, PSD).
///
/// # Errors
/// [`RiccatiError`] when the data are non-finite, R is not positive definite, Q is not PSD, or
/// the problem has no stabilising solution.
pub fn dare<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<SMatrix<f64, N, N>, RiccatiError> {
    riccati::dare(&dyn_of(a), &dyn_of(b), &dyn_of(q), &dyn_of(r)).map(|p| fixed_of(&p))
}

/// The stabilising solution P of the continuous algebraic Riccati equation (symmetric, PSD).
///
/// # Errors
/// As [`dare`].
pub fn care<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<SMatrix<f64, N, N>, RiccatiError> {
    riccati::care(&dyn_of(a), &dyn_of(b), &dyn_of(q), &dyn_of(r)).map(|p| fixed_of(&p))
}

/// Discrete LQR: the gain K = (R + BᵀPB)⁻¹BᵀPA (u = −K x) and the DARE solution P.
///
/// # Errors
/// As [`dare`].
pub fn dlqr<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<(SMatrix<f64, M, N>, SMatrix<f64, N, N>), RiccatiError> {
    let (ad, bd, rd) = (dyn_of(a), dyn_of(b), dyn_of(r));
    let p = riccati::dare(&ad, &bd, &dyn_of(q), &rd)?;
    let k = riccati::dlqr_gain(&ad, &bd, &rd, &p)?;
    Ok((fixed_of(&k), fixed_of(&p)))
}

/// Continuous LQR: the gain K = R⁻¹BᵀP (u = −K x) and the CARE solution P.
///
/// # Errors
/// As [`dare`].
pub fn lqr<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<(SMatrix<f64, M, N>, SMatrix<f64, N, N>), RiccatiError> {
    let (bd, rd) = (dyn_of(b), dyn_of(r));
    let p = riccati::care(&dyn_of(a), &bd, &dyn_of(q), &rd)?;
    let k = riccati::lqr_gain(&bd, &rd, &p)?;
    Ok((fixed_of(&k), fixed_of(&p)))
}

/// True when the discrete closed loop A − BK is Schur stable (every eigenvalue strictly inside
/// the unit circle).
pub fn is_stabilising<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    k: &SMatrix<f64, M, N>,
) -> bool {
    spectral_radius(&dyn_of(&(a - b * k))) < 1.0
}

/// True when the continuous closed loop A − BK is Hurwitz (every eigenvalue in the open left
/// half-plane).
pub fn is_stabilising_continuous<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    k: &SMatrix<f64, M, N>,
) -> bool {
    spectral_abscissa(&dyn_of(&(a - b * k))) < 0.0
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

    #[test]
    fn continuous_double_integrator() {
        // Q = I, R = 1: P = [√3 1; 1 √3], K = [1 √3], closed-loop poles s² + √3 s + 1.
        let a = SMatrix::<f64, 2, 2>::new(0.0, 1.0, 0.0, 0.0);
        let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
        let (k, p) = lqr(&a, &b, &SMatrix::identity(), &SMatrix::identity()).unwrap();
        let s3 = 3f64.sqrt();
        assert!((p - SMatrix::<f64, 2, 2>::new(s3, 1.0, 1.0, s3)).norm() < 1e-12);
        assert!((k - SMatrix::<f64, 1, 2>::new(1.0, s3)).norm() < 1e-12);
        assert!(is_stabilising_continuous(&a, &b, &k));
        assert!(!is_stabilising_continuous(&a, &b, &SMatrix::<f64, 1, 2>::zeros()));
        assert!((care(&a, &b, &SMatrix::identity(), &SMatrix::identity()).unwrap() - p).norm() == 0.0);
    }
}
