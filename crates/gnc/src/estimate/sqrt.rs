//! Matrix square roots and rank-1 Cholesky modifications for the square-root filters.
//!
//! All factors are lower triangular, P = S Sᵀ. [`chol_update`] applies Givens rotations
//! (S ← the factor of S Sᵀ + x xᵀ); it works from S = 0, so accumulating the rows of a matrix
//! Aᵀ with it is the QR triangularisation of Aᵀ — the R factor's transpose S with S Sᵀ = A Aᵀ —
//! without ever forming A Aᵀ. [`chol_downdate`] applies hyperbolic rotations
//! (S Sᵀ − x xᵀ) and fails if the result would not be positive definite.

use nalgebra::{SMatrix, SVector};

/// Lower Cholesky factor of a symmetric positive-definite matrix (`None` otherwise).
#[inline]
pub fn cholesky_lower<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let mut l = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 0.0) || !d.is_finite() {
            return None;
        }
        let djj = d.sqrt();
        l[(j, j)] = djj;
        for i in j + 1..N {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / djj;
        }
    }
    Some(l)
}

/// A square root B (B Bᵀ = A) of a symmetric positive semi-definite matrix: the Cholesky factor
/// when A is positive definite, else V·diag(√λ) from the symmetric eigen-decomposition.
/// `None` when an eigenvalue is below −1e-12·‖A‖ (not semi-definite). Meant for
/// construction time (process noise densities that may be singular; allocates for the eigen-solver).
pub fn psd_sqrt<const N: usize>(a: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let s = (a + a.transpose()) * 0.5;
    if let Some(l) = cholesky_lower(&s) {
        return Some(l);
    }
    if s.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let eig = nalgebra::DMatrix::from_fn(N, N, |i, j| s[(i, j)]).symmetric_eigen();
    let scale = s.abs().max().max(f64::MIN_POSITIVE);
    let mut b = SMatrix::<f64, N, N>::zeros();
    for (j, &lam) in eig.eigenvalues.iter().enumerate() {
        if lam < -1e-12 * scale || !lam.is_finite() {
            return None;
        }
        let r = lam.max(0.0).sqrt();
        for i in 0..N {
            b[(i, j)] = eig.eigenvectors[(i, j)] * r;
        }
    }
    Some(b)
}

/// Rank-1 update in place: S ← chol(S Sᵀ + x xᵀ), by Givens rotations; `x` is consumed as
/// workspace. Works for any lower-triangular S with non-negative diagonal, including zero.
#[inline]
pub fn chol_update<const N: usize>(s: &mut SMatrix<f64, N, N>, x: &mut SVector<f64, N>) {
    for k in 0..N {
        let xk = x[k];
        if xk == 0.0 {
            continue;
        }
        let skk = s[(k, k)];
        let r = skk.hypot(xk);
        let (c, sn) = (skk / r, xk / r);
        s[(k, k)] = r;
        for i in k + 1..N {
            let (a, b) = (s[(i, k)], x[i]);
            s[(i, k)] = c * a + sn * b;
            x[i] = c * b - sn * a;
        }
    }
}

/// Rank-1 downdate in place: S ← chol(S Sᵀ − x xᵀ), by hyperbolic rotations; `x` is consumed.
/// Returns `false` (S then partially modified; keep a copy) when the result would not be
/// positive definite.
#[inline]
pub fn chol_downdate<const N: usize>(s: &mut SMatrix<f64, N, N>, x: &mut SVector<f64, N>) -> bool {
    for k in 0..N {
        let skk = s[(k, k)];
        let r2 = (skk - x[k]) * (skk + x[k]);
        if !(r2 > 0.0) || skk == 0.0 {
            return false;
        }
        let r = r2.sqrt();
        let c = r / skk;
        let sn = x[k] / skk;
        s[(k, k)] = r;
        for i in k + 1..N {
            let sik = (s[(i, k)] - sn * x[i]) / c;
            s[(i, k)] = sik;
            x[i] = c * x[i] - sn * sik;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    fn spd() -> Matrix3<f64> {
        let a = Matrix3::new(2.0, 0.3, -0.4, 0.1, 1.5, 0.2, -0.3, 0.7, 1.1);
        a * a.transpose() + Matrix3::identity() * 0.1
    }

    #[test]
    fn cholesky_matches_nalgebra_and_rejects_indefinite() {
        let p = spd();
        let l = cholesky_lower(&p).unwrap();
        assert!((l * l.transpose() - p).norm() < 1e-13);
        assert!((l - nalgebra::Cholesky::new(p).unwrap().l()).norm() < 1e-13);
        assert!(cholesky_lower(&Matrix3::from_diagonal(&Vector3::new(1.0, -1e-9, 1.0))).is_none());
    }

    #[test]
    fn update_from_zero_is_qr_and_downdate_inverts_update() {
        let rows = [Vector3::new(1.0, 2.0, -0.5), Vector3::new(0.0, -1.0, 3.0), Vector3::new(0.7, 0.1, 0.2)];
        let mut s = Matrix3::zeros();
        let mut p = Matrix3::zeros();
        for r in rows {
            p += r * r.transpose();
            let mut x = r;
            chol_update(&mut s, &mut x);
        }
        assert!((s * s.transpose() - p).norm() < 1e-13);
        assert!(s.upper_triangle().norm() - s.diagonal().norm() < 1e-15);
        let mut x = Vector3::new(0.3, -0.2, 0.4);
        let s0 = s;
        chol_update(&mut s, &mut x.clone());
        assert!(chol_downdate(&mut s, &mut x));
        assert!((s - s0).norm() < 1e-12);
        // A downdate that removes more than is there fails.
        let mut big = Vector3::new(10.0, 0.0, 0.0);
        assert!(!chol_downdate(&mut s.clone(), &mut big));
    }

    #[test]
    fn psd_sqrt_handles_singular() {
        let v = Vector3::new(1.0, 2.0, 3.0);
        let a = v * v.transpose();
        let b = psd_sqrt(&a).unwrap();
        assert!((b * b.transpose() - a).norm() < 1e-12);
        assert!(psd_sqrt(&(-a)).is_none());
    }
}
