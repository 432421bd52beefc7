//! Row-major matrix products on `f32` slices, through nalgebra's strided views so that the
//! product runs in `matrixmultiply`'s packed, SIMD kernels (runtime AVX/FMA detection, one
//! thread). A transposed operand is only a view with swapped strides: nothing is copied.

use nalgebra::{Dyn, MatrixView, MatrixViewMut};

type View<'a> = MatrixView<'a, f32, Dyn, Dyn, Dyn, Dyn>;

/// An operand: a row-major `rows × cols` matrix in `data`, used as it is or transposed.
#[derive(Clone, Copy, Debug)]
pub struct Op<'a> {
    /// The row-major entries.
    pub data: &'a [f32],
    /// Rows of the stored matrix.
    pub rows: usize,
    /// Columns of the stored matrix.
    pub cols: usize,
    /// Use the transpose.
    pub t: bool,
}

impl<'a> Op<'a> {
    /// The stored matrix.
    pub fn n(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, t: false }
    }
    /// Its transpose.
    pub fn t(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self { data, rows, cols, t: true }
    }
    fn shape(&self) -> (usize, usize) {
        if self.t { (self.cols, self.rows) } else { (self.rows, self.cols) }
    }
    fn view(&self) -> View<'a> {
        let data = &self.data[..self.rows * self.cols];
        if self.t {
            View::from_slice_with_strides_generic(
                data,
                Dyn(self.cols),
                Dyn(self.rows),
                Dyn(1),
                Dyn(self.cols),
            )
        } else {
            View::from_slice_with_strides_generic(
                data,
                Dyn(self.rows),
                Dyn(self.cols),
                Dyn(self.cols),
                Dyn(1),
            )
        }
    }
}

/// C ← α·op(A)·op(B) + β·C, with C row-major `m × n` in `c`.
///
/// # Panics
/// Shapes that do not fit.
pub fn gemm(alpha: f32, a: Op<'_>, b: Op<'_>, beta: f32, c: &mut [f32]) {
    let (m, k) = a.shape();
    let (k2, n) = b.shape();
    assert_eq!(k, k2, "gemm: inner dimensions differ");
    assert!(c.len() >= m * n, "gemm: output too small");
    // nalgebra hands only products with every dimension > 5 to matrixmultiply; its fallback
    // for the others trips a debug precondition on strided views, and these products are small.
    if m <= 5 || n <= 5 || k <= 5 {
        small(alpha, a, b, beta, &mut c[..m * n], (m, k, n));
        return;
    }
    let mut cv = MatrixViewMut::<f32, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
        &mut c[..m * n],
        Dyn(m),
        Dyn(n),
        Dyn(n),
        Dyn(1),
    );
    cv.gemm(alpha, &a.view(), &b.view(), beta);
}

/// Element (i, j) of op(X).
fn at(x: &Op<'_>, i: usize, j: usize) -> f32 {
    if x.t { x.data[j * x.cols + i] } else { x.data[i * x.cols + j] }
}

fn small(alpha: f32, a: Op<'_>, b: Op<'_>, beta: f32, c: &mut [f32], (m, k, n): (usize, usize, usize)) {
    // β = 0 overwrites (C may hold anything), as BLAS defines it.
    if beta == 0.0 {
        c.fill(0.0);
    } else if beta != 1.0 {
        c.iter_mut().for_each(|v| *v *= beta);
    }
    if !b.t {
        // Rows of B are contiguous: C[i, :] += α·A(i, l)·B[l, :] (an output layer's backward).
        for (i, crow) in c.chunks_exact_mut(n).enumerate() {
            for l in 0..k {
                let s = alpha * at(&a, i, l);
                crow.iter_mut().zip(&b.data[l * n..(l + 1) * n]).for_each(|(c, b)| *c += s * b);
            }
        }
    } else if !a.t {
        // B = Xᵀ with X's rows contiguous: C[i, j] += α·⟨A[i, :], X[j, :]⟩ (an output layer's
        // forward).
        for (i, crow) in c.chunks_exact_mut(n).enumerate() {
            let ar = &a.data[i * k..(i + 1) * k];
            for (j, cij) in crow.iter_mut().enumerate() {
                let xr = &b.data[j * k..(j + 1) * k];
                *cij += alpha * ar.iter().zip(xr).map(|(a, x)| a * x).sum::<f32>();
            }
        }
    } else {
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] += alpha * (0..k).map(|l| at(&a, i, l) * at(&b, l, j)).sum::<f32>();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], at: bool, b: &[f32], bt: bool, m: usize, k: usize, n: usize) -> Vec<f32> {
        let ga = |i: usize, j: usize| if at { a[j * m + i] } else { a[i * k + j] };
        let gb = |i: usize, j: usize| if bt { b[j * k + i] } else { b[i * n + j] };
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|l| ga(i, l) * gb(l, j)).sum();
            }
        }
        c
    }

    #[test]
    fn all_four_transpose_combinations_match_the_definition() {
        for (m, k, n) in [(7, 9, 6), (7, 9, 1), (3, 8, 7), (6, 2, 6)] {
            check_shape(m, k, n);
        }
    }

    fn check_shape(m: usize, k: usize, n: usize) {
        let a: Vec<f32> = (0..m * k).map(|i| ((i * 37 % 11) as f32 - 5.0) / 3.0).collect();
        let b: Vec<f32> = (0..k * n).map(|i| ((i * 53 % 13) as f32 - 6.0) / 4.0).collect();
        for (at, bt) in [(false, false), (true, false), (false, true), (true, true)] {
            let oa = if at { Op::t(&a, k, m) } else { Op::n(&a, m, k) };
            let ob = if bt { Op::t(&b, n, k) } else { Op::n(&b, k, n) };
            let mut c = vec![1.0; m * n];
            gemm(2.0, oa, ob, 0.5, &mut c);
            let want = naive(&a, at, &b, bt, m, k, n);
            for (x, w) in c.iter().zip(&want) {
                assert!((x - (2.0 * w + 0.5)).abs() < 1e-4, "{at} {bt}: {x} vs {w}");
            }
        }
    }
}
