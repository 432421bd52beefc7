//! Algebraic Riccati equations by structure-preserving doubling (SDA), on dynamically sized
//! matrices; [`super::lqr`] wraps them for fixed sizes.
//!
//! Discrete (DARE), G = B R⁻¹ Bᵀ:
//! P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q = Aᵀ P (I + G P)⁻¹ A + Q.
//!
//! Continuous (CARE): AᵀP + PA − P G P + Q = 0.
//!
//! The DARE is solved by the doubling iteration of Chu, Fan & Lin (2005): from A₀ = A, G₀ = G,
//! H₀ = Q, with W = (I + G_k H_k)⁻¹,
//! A_{k+1} = A_k W A_k, G_{k+1} = G_k + A_k W G_k A_kᵀ, H_{k+1} = H_k + A_kᵀ H_k W A_k,
//! H_k → P quadratically (after k steps the error is of order ρ^(2^k), ρ the closed loop's
//! spectral radius squared). The CARE is first mapped to a DARE with the same stabilising
//! solution by a Cayley transform with γ > 0 (Chu, Fan, Lin & Wang 2004, SDA-II):
//! A_γ = A − γI, W_γ = A_γ + G A_γ⁻ᵀ Q, A₀ = I + 2γ W_γ⁻¹, G₀ = 2γ W_γ⁻¹ G A_γ⁻ᵀ,
//! H₀ = 2γ W_γ⁻ᵀ Q A_γ⁻¹ (from (H + γI)[I; P] = (H − γI)[I; P]·S, S having the eigenvalues
//! (λ + γ)/(λ − γ) of the stable closed loop, all inside the unit circle); γ is taken above A's Gershgorin bound so that A_γ is nonsingular
//! (and then W_γ = A_γ(I + A_γ⁻¹GA_γ⁻ᵀQ) is nonsingular too, the product of two PSD matrices
//! having no negative eigenvalue).
//!
//! Doubling converges to the stabilising solution when (Q, A) is also detectable; when it is
//! not (e.g. Q = 0 with an unstable A) the doubling limit is a non-stabilising solution, and the
//! solver falls back on Newton's iteration (Kleinman for the CARE, Hewer for the DARE) started
//! from the stabilising gain of the problem with Q + δI, which converges to the stabilising
//! solution whenever one exists.
//!
//! Newton steps from the doubling result polish it (one or two steps, stopping when the change
//! stagnates at rounding level). Every solution is checked: finite, and the closed loop A − B K stable (eigenvalues of
//! A − GP in the open left half-plane, or of A − B(R + BᵀPB)⁻¹BᵀPA inside the unit circle);
//! otherwise the pair (A, B) is not stabilisable (or (Q, A) has unobservable modes on the
//! stability boundary) and a typed error says so.
//!
//! ```
//! use gnc::control::riccati::care;
//! use nalgebra::DMatrix;
//! // Double integrator, Q = I, R = 1: P = [√3 1; 1 √3].
//! let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
//! let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
//! let p = care(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap();
//! assert!((p[(0, 0)] - 3f64.sqrt()).abs() < 1e-12 && (p[(0, 1)] - 1.0).abs() < 1e-12);
//! ```

use nalgebra::DMatrix;

/// Why a Riccati solve failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// A matrix has the wrong shape.
    #[error("{what}: expected {expected_rows}×{expected_cols}, got {rows}×{cols}")]
    Dimension {
        /// Which matrix.
        what: &'static str,
        /// Rows expected.
        expected_rows: usize,
        /// Columns expected.
        expected_cols: usize,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
    },
    /// A non-finite entry in the data.
    #[error("non-finite entry in A, B, Q or R")]
    NonFinite,
    /// R is not symmetric positive definite.
    #[error("R is not symmetric positive definite")]
    NotPositiveDefinite,
    /// Q is not symmetric positive semidefinite.
    #[error("Q is not symmetric positive semidefinite")]
    NotSemidefinite,
    /// A matrix that must be invertible was singular during the iteration.
    #[error("singular matrix in the Riccati iteration (check R > 0, (A, B) stabilisable)")]
    Singular,
    /// No stabilising solution: (A, B) not stabilisable, or (Q, A) has an unobservable mode on
    /// the imaginary axis (continuous) or the unit circle (discrete).
    #[error("no stabilising solution: (A, B) not stabilisable or (Q, A) has unobservable boundary modes")]
    NotStabilisable,
    /// The doubling iteration did not converge in its iteration limit.
    #[error("Riccati doubling did not converge")]
    NotConverged,
}

/// Doubling steps allowed; each squares the error, so 64 covers any contraction above 1 − 1e-17.
const MAX_DOUBLING: usize = 64;

/// Check shapes, finiteness and definiteness; returns G = B R⁻¹ Bᵀ.
fn prepare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a.nrows();
    let m = b.ncols();
    for (what, mat, er, ec) in [("A", a, n, n), ("B", b, n, m), ("Q", q, n, n), ("R", r, m, m)] {
        if mat.nrows() != er || mat.ncols() != ec {
            return Err(RiccatiError::Dimension {
                what,
                expected_rows: er,
                expected_cols: ec,
                rows: mat.nrows(),
                cols: mat.ncols(),
            });
        }
    }
    if !(a.iter().chain(b.iter()).chain(q.iter()).chain(r.iter()).all(|v| v.is_finite())) {
        return Err(RiccatiError::NonFinite);
    }
    let sym_tol = |mat: &DMatrix<f64>| 1e-12 * mat.amax().max(f64::MIN_POSITIVE);
    if (r - r.transpose()).amax() > sym_tol(r) {
        return Err(RiccatiError::NotPositiveDefinite);
    }
    if (q - q.transpose()).amax() > sym_tol(q) {
        return Err(RiccatiError::NotSemidefinite);
    }
    let rs = (r + r.transpose()) * 0.5;
    let chol = rs.cholesky().ok_or(RiccatiError::NotPositiveDefinite)?;
    let qs = (q + q.transpose()) * 0.5;
    if n > 0 && qs.clone().symmetric_eigen().eigenvalues.min() < -1e-12 * qs.amax().max(f64::MIN_POSITIVE) {
        return Err(RiccatiError::NotSemidefinite);
    }
    let rinv_bt = chol.solve(&b.transpose());
    let g = b * rinv_bt;
    Ok((&g + g.transpose()) * 0.5)
}

/// The doubling iteration from (A₀, G₀, H₀); returns lim H_k.
fn doubling(
    mut ak: DMatrix<f64>,
    mut gk: DMatrix<f64>,
    mut hk: DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let n = ak.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    for _ in 0..MAX_DOUBLING {
        let lu = (&eye + &gk * &hk).lu();
        let w_a = lu.solve(&ak).ok_or(RiccatiError::Singular)?; // (I + GH)⁻¹ A
        let w_g = lu.solve(&gk).ok_or(RiccatiError::Singular)?; // (I + GH)⁻¹ G (symmetric)
        let h_next = &hk + ak.transpose() * &hk * &w_a;
        let g_next = &gk + &ak * &w_g * ak.transpose();
        let a_next = &ak * &w_a;
        let h_next = (&h_next + h_next.transpose()) * 0.5;
        let delta = (&h_next - &hk).norm();
        let scale = h_next.norm();
        if !(delta.is_finite() && scale.is_finite() && a_next.iter().all(|v| v.is_finite())) {
            // H_k diverges when the stable subspace has no graph form [I; P].
            return Err(RiccatiError::NotStabilisable);
        }
        ak = a_next;
        gk = (&g_next + g_next.transpose()) * 0.5;
        hk = h_next;
        if delta <= 1e-15 * scale.max(f64::MIN_POSITIVE) || (scale == 0.0 && ak.amax() < 1e-300) {
            return Ok(hk);
        }
        // A_k → 0 at the same rate; once it is negligible H has converged to rounding.
        if ak.norm() < 1e-17 && delta <= 1e-12 * scale {
            return Ok(hk);
        }
    }
    Err(RiccatiError::NotConverged)
}

/// The stabilising solution P of the DARE (symmetric, PSD); A n×n, B n×m, Q n×n symmetric PSD,
/// R m×m symmetric positive definite.
///
/// # Errors
/// [`RiccatiError`]: bad shapes, non-finite data, R not positive definite, Q not PSD, or no
/// stabilising solution.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let g = prepare(a, b, q, r)?;
    let q = (q + q.transpose()) * 0.5;
    let p = doubling(a.clone(), g.clone(), q.clone());
    if let Ok(p) = &p {
        let k = dlqr_gain(a, b, r, p)?;
        if spectral_radius(&(a - b * &k)) < 1.0 {
            // Newton steps polish the doubling result on ill-conditioned problems.
            return newton(a, b, &q, r, k, false);
        }
    }
    // (Q, A) not detectable: doubling found a non-stabilising solution (or none). A stabilising
    // gain from Q + δI starts Newton's (Hewer's) iteration, which converges to the stabilising
    // solution whenever one exists.
    let delta = 1e-6 * (q.norm() + g.norm()).max(1.0);
    let qd = &q + DMatrix::identity(a.nrows(), a.nrows()) * delta;
    let p0 = doubling(a.clone(), g, qd)?;
    let k0 = dlqr_gain(a, b, r, &p0)?;
    if !(spectral_radius(&(a - b * &k0)) < 1.0) {
        return Err(RiccatiError::NotStabilisable);
    }
    newton(a, b, &q, r, k0, false)
}

/// Newton–Kleinman (continuous) or Hewer (discrete) iteration from a stabilising gain K₀:
/// solve the closed loop's Lyapunov (Stein) equation for P_j, then K_{j+1} from P_j. Each P_j
/// stabilises, the sequence decreases monotonically to the stabilising solution, quadratically.
/// The Lyapunov equations are solved by their Kronecker form (n² unknowns: n ≤ 12 is cheap).
fn newton(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    mut k: DMatrix<f64>,
    continuous: bool,
) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut p_old: Option<DMatrix<f64>> = None;
    let mut last_delta = f64::INFINITY;
    for _ in 0..MAX_DOUBLING {
        let acl = a - b * &k;
        let rhs = q + k.transpose() * r * &k;
        let act = acl.transpose();
        // Column-major vec: vec(XPY) = (Yᵀ ⊗ X) vec(P).
        let op = if continuous {
            eye.kronecker(&act) + act.kronecker(&eye)
        } else {
            DMatrix::identity(n * n, n * n) - act.kronecker(&act)
        };
        let sign = if continuous { -1.0 } else { 1.0 };
        let v = DMatrix::from_column_slice(n * n, 1, rhs.as_slice()) * sign;
        let sol = op.lu().solve(&v).ok_or(RiccatiError::Singular)?;
        let p = DMatrix::from_column_slice(n, n, sol.as_slice());
        let p = (&p + p.transpose()) * 0.5;
        if !p.iter().all(|x| x.is_finite()) {
            return Err(RiccatiError::NotStabilisable);
        }
        k = if continuous { lqr_gain(b, r, &p)? } else { dlqr_gain(a, b, r, &p)? };
        if let Some(po) = &p_old {
            let delta = (&p - po).norm();
            // Converged, or stagnating at rounding level (quadratic convergence has stopped).
            if delta <= 1e-14 * p.norm().max(f64::MIN_POSITIVE) || delta >= last_delta {
                return Ok(p);
            }
            last_delta = delta;
        }
        p_old = Some(p);
    }
    p_old.ok_or(RiccatiError::NotConverged)
}

/// The stabilising solution P of the CARE (symmetric, PSD); shapes as [`dare`].
///
/// # Errors
/// As [`dare`].
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let g = prepare(a, b, q, r)?;
    let n = a.nrows();
    let q = (q + q.transpose()) * 0.5;
    // γ above every Gershgorin disc of A (so A − γI is nonsingular), plus the problem's scale
    // so the Cayley map spreads the Hamiltonian's eigenvalues well inside/outside the circle.
    let gersh = (0..n)
        .map(|i| a[(i, i)] + (0..n).filter(|&j| j != i).map(|j| a[(i, j)].abs()).sum::<f64>())
        .fold(0.0f64, f64::max);
    let mut scale = (g.norm() * q.norm()).sqrt();
    if !(scale > 0.0) {
        scale = a.norm().max(1.0);
    }
    let gamma = gersh + scale;
    let (a0, g0, h0) = cayley(a, &g, &q, gamma)?;
    if let Ok(p) = doubling(a0, g0, h0)
        && spectral_abscissa(&(a - &g * &p)) < 0.0
    {
        // Newton steps polish the doubling result on ill-conditioned problems.
        return newton(a, b, &q, r, lqr_gain(b, r, &p)?, true);
    }
    // (Q, A) not detectable: as in [`dare`], Newton–Kleinman from the gain of Q + δI.
    let delta = 1e-6 * (q.norm() + g.norm()).max(1.0);
    let qd = &q + DMatrix::identity(n, n) * delta;
    let (a0, g0, h0) = cayley(a, &g, &qd, gamma)?;
    let p0 = doubling(a0, g0, h0)?;
    let k0 = lqr_gain(b, r, &p0)?;
    if !(spectral_abscissa(&(a - b * &k0)) < 0.0) {
        return Err(RiccatiError::NotStabilisable);
    }
    newton(a, b, &q, r, k0, true)
}

/// The Cayley transform of the CARE data to SDA form (A₀, G₀, H₀) (module docs).
fn cayley(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    gamma: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>), RiccatiError> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let a_g = a - &eye * gamma;
    let ainv = a_g.clone().lu().try_inverse().ok_or(RiccatiError::Singular)?;
    let w = &a_g + g * ainv.transpose() * q;
    let winv = w.lu().try_inverse().ok_or(RiccatiError::Singular)?;
    let a0 = &eye + &winv * (2.0 * gamma);
    let g0 = &winv * g * ainv.transpose() * (2.0 * gamma);
    let h0 = winv.transpose() * q * &ainv * (2.0 * gamma);
    Ok((a0, (&g0 + g0.transpose()) * 0.5, (&h0 + h0.transpose()) * 0.5))
}

/// Continuous LQR gain K = R⁻¹BᵀP (u = −K x).
///
/// # Errors
/// [`RiccatiError::NotPositiveDefinite`] when R has no Cholesky factor.
pub fn lqr_gain(b: &DMatrix<f64>, r: &DMatrix<f64>, p: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let chol = r.clone().cholesky().ok_or(RiccatiError::NotPositiveDefinite)?;
    Ok(chol.solve(&(b.transpose() * p)))
}

/// Discrete LQR gain K = (R + BᵀPB)⁻¹BᵀPA (u = −K x).
///
/// # Errors
/// [`RiccatiError::NotPositiveDefinite`] when R + BᵀPB has no Cholesky factor.
pub fn dlqr_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let s = r + b.transpose() * p * b;
    let s = (&s + s.transpose()) * 0.5;
    let chol = s.cholesky().ok_or(RiccatiError::NotPositiveDefinite)?;
    Ok(chol.solve(&(b.transpose() * p * a)))
}

/// The spectral radius max |λ_i(M)| of a square matrix (0 for an empty one).
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    if m.nrows() == 0 {
        return 0.0;
    }
    m.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max)
}

/// The largest real part of the eigenvalues of a square matrix (−∞ for an empty one).
pub fn spectral_abscissa(m: &DMatrix<f64>) -> f64 {
    if m.nrows() == 0 {
        return f64::NEG_INFINITY;
    }
    m.complex_eigenvalues().iter().map(|l| l.re).fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    fn care_residual(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        p: &DMatrix<f64>,
    ) -> (f64, f64) {
        let g = b * r.clone().try_inverse().unwrap() * b.transpose();
        let res = a.transpose() * p + p * a - p * &g * p + q;
        let scale = q.norm() + 2.0 * (a.transpose() * p).norm() + (p * &g * p).norm();
        (res.norm(), scale)
    }

    fn dare_residual(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        p: &DMatrix<f64>,
    ) -> (f64, f64) {
        let s = r + b.transpose() * p * b;
        let t = a.transpose() * p * b * s.try_inverse().unwrap() * b.transpose() * p * a;
        let apa = a.transpose() * p * a;
        let res = &apa - &t + q - p;
        (res.norm(), q.norm() + apa.norm() + t.norm() + p.norm())
    }

    #[test]
    fn scalar_closed_forms() {
        for &(a, b, q, r) in
            &[(1.0f64, 1.0, 1.0, 1.0), (-2.0, 0.5, 3.0, 0.1), (0.0, 2.0, 1.0, 4.0), (5.0, 1.0, 0.0, 1.0)]
        {
            // CARE 2aP − b²P²/r + q = 0: P = r(a + √(a² + b²q/r))/b².
            let pc = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            let p = care(&m(1, 1, &[a]), &m(1, 1, &[b]), &m(1, 1, &[q]), &m(1, 1, &[r])).unwrap();
            assert!((p[0] - pc).abs() < 1e-12 * pc.max(1.0), "care {a} {b} {q} {r}: {} vs {pc}", p[0]);
            // DARE b²P² + (r(1 − a²) − q b²)P − q r = 0, positive root.
            let c1 = r * (1.0 - a * a) - q * b * b;
            let pd = (-c1 + (c1 * c1 + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
            let p = dare(&m(1, 1, &[a]), &m(1, 1, &[b]), &m(1, 1, &[q]), &m(1, 1, &[r])).unwrap();
            assert!((p[0] - pd).abs() < 1e-12 * pd.max(1.0), "dare {a} {b} {q} {r}: {} vs {pd}", p[0]);
        }
    }

    #[test]
    fn double_integrator_analytic_and_discrete_limit() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let (q1, q2, r) = (4.0, 1.0, 0.5);
        let q = m(2, 2, &[q1, 0.0, 0.0, q2]);
        let rm = m(1, 1, &[r]);
        // p12 = √(q1 r), p22 = √(r(2 p12 + q2)), p11 = p12 p22 / r.
        let p12 = (q1 * r).sqrt();
        let p22 = (r * (2.0 * p12 + q2)).sqrt();
        let p11 = p12 * p22 / r;
        let p = care(&a, &b, &q, &rm).unwrap();
        let exact = m(2, 2, &[p11, p12, p12, p22]);
        assert!((&p - &exact).norm() < 1e-12 * exact.norm(), "{p} vs {exact}");
        // Discretised with sample time h and cost h·(xᵀQx + uᵀRu): P_h → P with error O(h).
        for h in [1e-2, 1e-3] {
            let ad = m(2, 2, &[1.0, h, 0.0, 1.0]);
            let bd = m(2, 1, &[0.5 * h * h, h]);
            let pd = dare(&ad, &bd, &(&q * h), &(&rm * h)).unwrap();
            let (res, scale) = dare_residual(&ad, &bd, &(&q * h), &(&rm * h), &pd);
            assert!(res < 1e-11 * scale, "residual {res} of {scale}");
            assert!((&pd - &exact).norm() < 5.0 * h * exact.norm(), "h {h}: {pd}");
        }
    }

    #[test]
    fn random_stabilisable_systems() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for trial in 0..40 {
            let (n, mm) = (1 + trial % 7, 1 + trial % 3);
            let mut rnd = |r: usize, c: usize, s: f64| {
                DMatrix::from_fn(r, c, |_, _| s * (rng.random::<f64>() * 2.0 - 1.0))
            };
            let a = rnd(n, n, 1.5);
            let b = rnd(n, mm, 1.0);
            let c = rnd(n, n, 1.0);
            let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
            let e = rnd(mm, mm, 1.0);
            let r = e.transpose() * &e + DMatrix::identity(mm, mm) * 0.1;
            let p = care(&a, &b, &q, &r).unwrap();
            let (res, scale) = care_residual(&a, &b, &q, &r, &p);
            assert!(res < 1e-10 * scale, "trial {trial} care residual {res} of {scale}");
            let k = lqr_gain(&b, &r, &p).unwrap();
            assert!(spectral_abscissa(&(&a - &b * &k)) < 0.0);
            assert!(p.clone().symmetric_eigen().eigenvalues.min() > 0.0);
            let p = dare(&a, &b, &q, &r).unwrap();
            let (res, scale) = dare_residual(&a, &b, &q, &r, &p);
            assert!(res < 1e-10 * scale, "trial {trial} dare residual {res} of {scale}");
            let k = dlqr_gain(&a, &b, &r, &p).unwrap();
            assert!(spectral_radius(&(&a - &b * &k)) < 1.0);
        }
    }

    #[test]
    fn typed_errors() {
        // An unstable mode the input cannot reach.
        let a = m(2, 2, &[2.0, 0.0, 0.0, 0.5]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(matches!(
            dare(&a, &b, &q, &r),
            Err(RiccatiError::NotStabilisable | RiccatiError::NotConverged)
        ));
        assert!(matches!(
            care(&a, &b, &q, &r),
            Err(RiccatiError::NotStabilisable | RiccatiError::NotConverged)
        ));
        let nan = m(2, 2, &[f64::NAN, 0.0, 0.0, 0.5]);
        assert_eq!(dare(&nan, &b, &q, &r), Err(RiccatiError::NonFinite));
        assert_eq!(care(&a, &b, &q, &m(1, 1, &[0.0])), Err(RiccatiError::NotPositiveDefinite));
        assert_eq!(care(&a, &b, &m(2, 2, &[-1.0, 0.0, 0.0, 1.0]), &r), Err(RiccatiError::NotSemidefinite));
        assert!(matches!(
            dare(&a, &m(3, 1, &[0.0, 1.0, 0.0]), &q, &r),
            Err(RiccatiError::Dimension { what: "B", .. })
        ));
    }
}
