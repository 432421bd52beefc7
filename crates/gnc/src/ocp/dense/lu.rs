//! Dense LU factorisation with partial pivoting for the dynamics Jacobian J_y (or the Schur
//! complement of its block elimination), unblocked and right-looking on contiguous columns:
//! the rank-1 updates and the triangular solves are axpys and dot products on column slices,
//! which the compiler vectorises. At the sizes of an SQP iteration (the retrieval's 64 × 64
//! Schur complement with 33 right-hand sides) this does about a third of the instructions of
//! faer's recursive blocked LU (its blocking and dispatch do not pay off below ~100).
//!
//! ```
//! use gnc::ocp::DenseLu;
//! use nalgebra::{DMatrix, DVector};
//! let a = DMatrix::from_row_slice(2, 2, &[0.0, 2.0, 1.0, 1.0]);
//! let mut lu = DenseLu::new(2);
//! assert!(lu.factor(&a));
//! let mut b = DMatrix::from_column_slice(2, 1, &[2.0, 3.0]);
//! lu.solve_mut(&mut b); // A x = b
//! assert!((b[(0, 0)] - 2.0).abs() < 1e-15 && (b[(1, 0)] - 1.0).abs() < 1e-15);
//! let mut c = DVector::from_column_slice(&[1.0, 3.0]);
//! lu.solve_transpose_mut(&mut c); // Aᵀ x = c
//! assert!((c[0] - 1.0).abs() < 1e-15 && (c[1] - 1.0).abs() < 1e-15);
//! ```

use nalgebra::{DMatrix, DVector};

/// A reusable LU factorisation P A = L U of an n × n matrix (the workspace is allocated once,
/// in [`new`](Self::new)).
pub struct DenseLu {
    n: usize,
    // Packed factors, column-major: unit lower L strictly below the diagonal, U on and above.
    lu: Vec<f64>,
    // Row k was swapped with row piv[k] ≥ k at step k (LAPACK's convention).
    piv: Vec<usize>,
    valid: bool,
}

impl std::fmt::Debug for DenseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu").field("n", &self.n).field("valid", &self.valid).finish()
    }
}

impl DenseLu {
    /// An empty factorisation for n × n matrices.
    pub fn new(n: usize) -> Self {
        Self { n, lu: vec![0.0; n * n], piv: vec![0; n], valid: false }
    }

    /// Factorise `a` (n × n). Returns `false` when `a` is numerically singular: the smallest
    /// pivot |U_ii| is below n·ε times the largest (the size rounding leaves of an exactly zero
    /// pivot), or a factor is not finite; the factors are kept either way.
    ///
    /// # Panics
    /// When `a` is not n × n.
    pub fn factor(&mut self, a: &DMatrix<f64>) -> bool {
        let n = self.n;
        assert!(a.nrows() == n && a.ncols() == n, "DenseLu::factor: expected {n} × {n}");
        self.lu.copy_from_slice(a.as_slice());
        let lu = &mut self.lu;
        for k in 0..n {
            // Pivot: the largest |entry| of column k on and below the diagonal.
            let col = &lu[k * n..(k + 1) * n];
            let mut p = k;
            let mut best = col[k].abs();
            for (i, v) in col.iter().enumerate().skip(k + 1) {
                if v.abs() > best {
                    best = v.abs();
                    p = i;
                }
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    lu.swap(j * n + k, j * n + p);
                }
            }
            let d = lu[k * n + k];
            if d == 0.0 {
                continue;
            }
            let (done, rest) = lu.split_at_mut((k + 1) * n);
            let l = &mut done[k * n + k + 1..];
            for v in l.iter_mut() {
                *v /= d;
            }
            // Trailing update A[k+1.., j] −= l · A[k, j], column by column.
            for cj in rest.chunks_exact_mut(n) {
                let ukj = cj[k];
                if ukj != 0.0 {
                    for (c, &li) in cj[k + 1..].iter_mut().zip(l.iter()) {
                        *c -= li * ukj;
                    }
                }
            }
        }
        self.valid = true;
        let (mut dmax, mut dmin) = (0.0f64, f64::INFINITY);
        for i in 0..n {
            let d = self.lu[i * n + i].abs();
            dmax = dmax.max(d);
            dmin = dmin.min(d);
        }
        dmin > n as f64 * f64::EPSILON * dmax && dmax.is_finite() && self.lu.iter().all(|v| v.is_finite())
    }

    /// Overwrite `b` (n × k) with A⁻¹ b. Does nothing before the first [`factor`](Self::factor).
    pub fn solve_mut(&mut self, b: &mut DMatrix<f64>) {
        if !self.valid {
            return;
        }
        assert_eq!(b.nrows(), self.n, "DenseLu::solve_mut: rows");
        let k = b.ncols();
        self.solve_columns(b.as_mut_slice(), k);
    }

    /// `b` (n × k, column-major) ← A⁻¹ b; does nothing before the first factorisation.
    pub(crate) fn solve_columns(&mut self, b: &mut [f64], k: usize) {
        if !self.valid {
            return;
        }
        let n = self.n;
        let lu = &self.lu;
        for x in b[..n * k].chunks_exact_mut(n) {
            for (i, &p) in self.piv.iter().enumerate() {
                if p != i {
                    x.swap(i, p);
                }
            }
            // L y = P b (unit lower), then U x = y, as axpys of L's and U's columns.
            for j in 0..n {
                let xj = x[j];
                if xj != 0.0 {
                    for (xi, &l) in x[j + 1..].iter_mut().zip(&lu[j * n + j + 1..(j + 1) * n]) {
                        *xi -= l * xj;
                    }
                }
            }
            for j in (0..n).rev() {
                let xj = x[j] / lu[j * n + j];
                x[j] = xj;
                if xj != 0.0 {
                    for (xi, &u) in x[..j].iter_mut().zip(&lu[j * n..j * n + j]) {
                        *xi -= u * xj;
                    }
                }
            }
        }
    }

    /// Overwrite `b` (length n) with A⁻ᵀ b. Does nothing before the first
    /// [`factor`](Self::factor).
    pub fn solve_transpose_mut(&mut self, b: &mut DVector<f64>) {
        if !self.valid {
            return;
        }
        let n = self.n;
        assert_eq!(b.nrows(), n, "DenseLu::solve_transpose_mut: rows");
        let lu = &self.lu;
        let x = b.as_mut_slice();
        // Aᵀ = Uᵀ Lᵀ P: Uᵀ y = b, Lᵀ z = y (dot products with U's and L's columns), x = Pᵀ z.
        for j in 0..n {
            let mut s = x[j];
            for (&u, &xi) in lu[j * n..j * n + j].iter().zip(&x[..j]) {
                s -= u * xi;
            }
            x[j] = s / lu[j * n + j];
        }
        for j in (0..n).rev() {
            let mut s = x[j];
            for (&l, &xi) in lu[j * n + j + 1..(j + 1) * n].iter().zip(&x[j + 1..]) {
                s -= l * xi;
            }
            x[j] = s;
        }
        for i in (0..n).rev() {
            let p = self.piv[i];
            if p != i {
                x.swap(i, p);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random(n: usize, m: usize, seed: u64) -> DMatrix<f64> {
        let mut r = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
        DMatrix::from_fn(n, m, |_, _| r.random_range(-1.0..1.0))
    }

    #[test]
    fn solves_match_the_definition() {
        for &n in &[1usize, 7, 64, 130] {
            let a = random(n, n, n as u64);
            let mut lu = DenseLu::new(n);
            assert!(lu.factor(&a));
            let b = random(n, 9, 100 + n as u64);
            let mut x = b.clone();
            lu.solve_mut(&mut x);
            // Backward stable: residual ≲ n ε ‖A‖ ‖x‖.
            let bound = 1e-13 * (n as f64) * a.norm() * x.norm();
            assert!((&a * &x - &b).norm() <= bound, "n = {n}");
            let c = DVector::from_iterator(n, (0..n).map(|i| (i as f64).sin()));
            let mut y = c.clone();
            lu.solve_transpose_mut(&mut y);
            assert!((a.transpose() * &y - &c).norm() <= 1e-13 * (n as f64) * a.norm() * y.norm(), "n = {n}");
        }
    }

    #[test]
    fn singular_is_reported() {
        let mut a = random(20, 20, 3);
        for i in 0..20 {
            a[(i, 5)] = 2.0 * a[(i, 11)];
        }
        let mut lu = DenseLu::new(20);
        assert!(!lu.factor(&a));
        assert!(!lu.factor(&DMatrix::zeros(20, 20)));
        assert!(lu.factor(&DMatrix::identity(20, 20)));
    }
}
