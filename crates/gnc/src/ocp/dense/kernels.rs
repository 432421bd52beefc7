//! Dense kernels on nalgebra storage through faer (sequential): faer views, the matrix
//! products the SQP's condensing uses, and an unblocked Cholesky factorisation with the
//! triangular solve of CholeskyQR.

use faer::{MatMut, MatRef, Par};
use nalgebra::DMatrix;

/// faer view of a nalgebra matrix (both column-major and contiguous: no copy).
pub(crate) fn fref(m: &DMatrix<f64>) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols())
}

/// Mutable faer view of a nalgebra matrix.
pub(crate) fn fmut(m: &mut DMatrix<f64>) -> MatMut<'_, f64> {
    let (r, c) = m.shape();
    MatMut::from_column_major_slice_mut(m.as_mut_slice(), r, c)
}

/// dst = src (equal lengths) in 32-byte chunks. Not `copy_from_slice`: glibc's `memcpy` of
/// a few tens of kB (`rep movsb`) runs 10–15× slower on some x86 machines (measured on an AMD
/// EPYC: 12 µs instead of 0.8 µs for 32 kB) when the destination sits 8–24 bytes past the
/// source modulo 64, which two heap buffers can; fixed-size chunks compile to vector moves
/// that run at full speed at every offset.
pub(crate) fn copy(dst: &mut [f64], src: &[f64]) {
    assert_eq!(dst.len(), src.len(), "kernels::copy: lengths");
    let mut d = dst.chunks_exact_mut(4);
    let mut s = src.chunks_exact(4);
    for (a, b) in d.by_ref().zip(s.by_ref()) {
        a.copy_from_slice(b);
    }
    d.into_remainder().copy_from_slice(s.remainder());
}

/// Σ vᵢ² ([`dot`] of v with itself).
pub(crate) fn norm_squared(v: &[f64]) -> f64 {
    dot(v, v)
}

/// Σ aᵢbᵢ (equal lengths) in four interleaved partial sums: one running sum is a chain of
/// dependent adds, latency-bound; four independent ones vectorise and overlap.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "kernels::dot: lengths");
    let mut acc = [0.0f64; 4];
    let (mut ca, mut cb) = (a.chunks_exact(4), b.chunks_exact(4));
    for (x, y) in ca.by_ref().zip(cb.by_ref()) {
        for ((s, &xi), &yi) in acc.iter_mut().zip(x).zip(y) {
            *s += xi * yi;
        }
    }
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// dst = aᵀ b (faer's SIMD matmul, sequential).
pub(crate) fn gemm_tn(dst: &mut DMatrix<f64>, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    faer::linalg::matmul::matmul(
        fmut(dst),
        faer::Accum::Replace,
        fref(a).transpose(),
        fref(b),
        1.0,
        Par::Seq,
    );
}

/// dst = aᵀ a over the first `rows` rows of `a`.
pub(crate) fn gemm_tn_top(dst: &mut DMatrix<f64>, a: &DMatrix<f64>, rows: usize) {
    let top = MatRef::from_column_major_slice_with_stride(a.as_slice(), rows, a.ncols(), a.nrows());
    faer::linalg::matmul::matmul(fmut(dst), faer::Accum::Replace, top.transpose(), top, 1.0, Par::Seq);
}

/// dst = a bᵀ.
pub(crate) fn gemm_nt(dst: &mut DMatrix<f64>, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    faer::linalg::matmul::matmul(
        fmut(dst),
        faer::Accum::Replace,
        fref(a),
        fref(b).transpose(),
        1.0,
        Par::Seq,
    );
}

/// y = β y + α a x (faer's SIMD matrix–vector product, sequential; y and x contiguous).
pub(crate) fn gemv(y: &mut [f64], alpha: f64, a: &DMatrix<f64>, x: &[f64], beta: f64) {
    let (m, n) = a.shape();
    let yv = MatMut::from_column_major_slice_mut(y, m, 1);
    let xv = MatRef::from_column_major_slice(x, n, 1);
    let accum = if beta == 0.0 {
        faer::Accum::Replace
    } else {
        debug_assert!(beta == 1.0, "gemv accumulates with β = 1 only");
        faer::Accum::Add
    };
    faer::linalg::matmul::matmul(yv, accum, fref(a), xv, alpha, Par::Seq);
}

/// y = aᵀ x.
pub(crate) fn gemv_t(y: &mut [f64], a: &DMatrix<f64>, x: &[f64]) {
    let (m, n) = a.shape();
    let yv = MatMut::from_column_major_slice_mut(y, n, 1);
    let xv = MatRef::from_column_major_slice(x, m, 1);
    faer::linalg::matmul::matmul(yv, faer::Accum::Replace, fref(a).transpose(), xv, 1.0, Par::Seq);
}

/// In-place Cholesky A = L Lᵀ of a symmetric matrix (lower triangle read, L written there, the
/// strict upper triangle zeroed). Returns the ratio min L_ii / max L_ii, or `None` when A is
/// not numerically positive definite (the matrix is then partly overwritten).
///
/// Left-looking by columns: column j of L is A's column j minus L_jk times column k of L for
/// k = 0, 1, …, j−1 in turn — each entry's sum in the same order as the dot-product form
/// A_ij − Σ_k L_ik L_jk, so the same rounding, but as axpys on contiguous columns (independent
/// chains the compiler vectorises instead of one latency-bound chain per entry).
pub(crate) fn cholesky_lower(a: &mut DMatrix<f64>) -> Option<f64> {
    let n = a.nrows();
    let (mut dmin, mut dmax) = (f64::INFINITY, 0.0f64);
    let s = a.as_mut_slice();
    for j in 0..n {
        let (done, rest) = s.split_at_mut(j * n);
        let (upper, col) = rest[..n].split_at_mut(j);
        for k in 0..j {
            let lk = &done[k * n + j..(k + 1) * n];
            let ljk = lk[0];
            for (c, &l) in col.iter_mut().zip(lk) {
                *c -= l * ljk;
            }
        }
        let d = col[0];
        if !(d > 0.0) {
            return None;
        }
        let d = d.sqrt();
        col[0] = d;
        dmin = dmin.min(d);
        dmax = dmax.max(d);
        for c in &mut col[1..] {
            *c /= d;
        }
        upper.fill(0.0);
    }
    Some(if n == 0 { 1.0 } else { dmin / dmax })
}

/// q ← q L⁻ᵀ for lower-triangular L (solves L qᵀ_new = qᵀ).
pub(crate) fn right_solve_lower_t(q: &mut DMatrix<f64>, l: &DMatrix<f64>) {
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        fref(l),
        fmut(q).transpose_mut(),
        Par::Seq,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random(n: usize, m: usize, seed: u64) -> DMatrix<f64> {
        let mut r = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
        DMatrix::from_fn(n, m, |_, _| r.random_range(-1.0..1.0))
    }

    /// The dot-product form of the Cholesky factorisation, entry by entry.
    fn cholesky_reference(a: &DMatrix<f64>) -> DMatrix<f64> {
        let n = a.nrows();
        let mut l = DMatrix::zeros(n, n);
        for j in 0..n {
            let mut d = a[(j, j)];
            for k in 0..j {
                d -= l[(j, k)] * l[(j, k)];
            }
            let d = d.sqrt();
            l[(j, j)] = d;
            for i in j + 1..n {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * l[(j, k)];
                }
                l[(i, j)] = s / d;
            }
        }
        l
    }

    #[test]
    fn cholesky_rounds_as_the_dot_product_form() {
        let b = random(23, 17, 3);
        let a = b.transpose() * &b + DMatrix::identity(17, 17);
        let mut l = a.clone();
        cholesky_lower(&mut l).unwrap();
        assert_eq!(l, cholesky_reference(&a));
    }

    #[test]
    fn cholesky_qr_of_a_null_space_basis() {
        // Z = [S; I] with ‖S‖ ~ 1e4, as the SQP's unstable-dynamics bases.
        let (ny, nf) = (40, 9);
        let mut z = DMatrix::zeros(ny + nf, nf);
        let s = random(ny, nf, 9) * 1e4;
        z.view_mut((0, 0), (ny, nf)).copy_from(&s);
        z.view_mut((ny, 0), (nf, nf)).fill_with_identity();
        let mut g = DMatrix::zeros(nf, nf);
        gemm_tn_top(&mut g, &z, ny);
        assert!((&g - s.transpose() * &s).norm() <= 1e-14 * g.norm());
        for i in 0..nf {
            g[(i, i)] += 1.0;
        }
        let g0 = g.clone();
        let ratio = cholesky_lower(&mut g).unwrap();
        assert!(ratio > 0.0 && ratio < 1.0);
        assert!((&g * g.transpose() - &g0).norm() <= 1e-14 * g0.norm());
        let mut q = z.clone();
        right_solve_lower_t(&mut q, &g);
        // One pass: orthonormal to ~ε·cond(Z)²; a second pass to rounding.
        let mut qtq = DMatrix::zeros(nf, nf);
        gemm_tn(&mut qtq, &q, &q);
        let cond2 = 1.0 / (ratio * ratio);
        assert!((&qtq - DMatrix::identity(nf, nf)).norm() <= 1e3 * f64::EPSILON * cond2);
        gemm_tn(&mut g, &q, &q);
        cholesky_lower(&mut g).unwrap();
        right_solve_lower_t(&mut q, &g);
        gemm_tn(&mut qtq, &q, &q);
        assert!((&qtq - DMatrix::identity(nf, nf)).norm() <= 1e-13);
        // Same range: Q = Z R⁻¹, so Z = Q (QᵀZ).
        let mut qtz = DMatrix::zeros(nf, nf);
        gemm_tn(&mut qtz, &q, &z);
        assert!((&q * qtz - &z).norm() <= 1e-12 * z.norm());
        assert!(cholesky_lower(&mut DMatrix::from_element(3, 3, 1.0)).is_none());
    }
}
