//! Dense LU factorisation with partial pivoting for the dynamics Jacobian J_y, on faer's
//! blocked, SIMD kernels (sequential: an SQP iteration is too small to split across threads,
//! and a control loop must not contend with its own plant). About 3× nalgebra's unblocked LU
//! plus solve at the retrieval's 128 × 128 with 38 right-hand sides.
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

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{MatMut, MatRef, Par, Spec};
use nalgebra::{DMatrix, DVector};

/// A reusable LU factorisation P A = L U of an n × n matrix (the workspace is allocated once,
/// in [`new`](Self::new), and grown only for more right-hand sides than seen before).
pub struct DenseLu {
    n: usize,
    // Packed factors: unit lower L strictly below the diagonal, U on and above it.
    lu: Vec<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    buf: MemBuffer,
    buf_cols: usize,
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
        let mut s = Self {
            n,
            lu: vec![0.0; n * n],
            perm: vec![0; n],
            perm_inv: vec![0; n],
            buf: MemBuffer::new(StackReq::EMPTY),
            buf_cols: 0,
            valid: false,
        };
        s.reserve(1);
        s
    }

    fn reserve(&mut self, cols: usize) {
        if cols <= self.buf_cols {
            return;
        }
        let req = StackReq::any_of(&[
            factor::lu_in_place_scratch::<usize, f64>(self.n, self.n, Par::Seq, Spec::default()),
            solve::solve_in_place_scratch::<usize, f64>(self.n, cols, Par::Seq),
            solve::solve_transpose_in_place_scratch::<usize, f64>(self.n, cols, Par::Seq),
        ]);
        self.buf = MemBuffer::new(req);
        self.buf_cols = cols;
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
        super::kernels::copy(&mut self.lu, a.as_slice());
        let m = MatMut::from_column_major_slice_mut(&mut self.lu, n, n);
        let stack = MemStack::new(&mut self.buf);
        let _ = factor::lu_in_place(m, &mut self.perm, &mut self.perm_inv, Par::Seq, stack, Spec::default());
        self.valid = true;
        let (mut dmax, mut dmin) = (0.0f64, f64::INFINITY);
        for i in 0..n {
            let d = self.lu[i * n + i].abs();
            dmax = dmax.max(d);
            dmin = dmin.min(d);
        }
        dmin > n as f64 * f64::EPSILON * dmax && dmax.is_finite()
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
        self.reserve(k);
        let lu = MatRef::from_column_major_slice(&self.lu, n, n);
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let rhs = MatMut::from_column_major_slice_mut(b, n, k);
        solve::solve_in_place(lu, lu, perm, rhs, Par::Seq, MemStack::new(&mut self.buf));
    }

    /// Overwrite `b` (length n) with A⁻ᵀ b. Does nothing before the first
    /// [`factor`](Self::factor).
    pub fn solve_transpose_mut(&mut self, b: &mut DVector<f64>) {
        if !self.valid {
            return;
        }
        let n = self.n;
        assert_eq!(b.nrows(), n, "DenseLu::solve_transpose_mut: rows");
        let lu = MatRef::from_column_major_slice(&self.lu, n, n);
        let perm = PermRef::new_checked(&self.perm, &self.perm_inv, n);
        let rhs = MatMut::from_column_major_slice_mut(b.as_mut_slice(), n, 1);
        solve::solve_transpose_in_place(lu, lu, perm, rhs, Par::Seq, MemStack::new(&mut self.buf));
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
