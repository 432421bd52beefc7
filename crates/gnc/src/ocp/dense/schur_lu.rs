//! Block elimination for a square matrix whose rows and columns in an index set P form an
//! identity block: J = [[I, J_PV], [J_VP, J_VV]] (after a symmetric permutation). Then
//! J = [[I, 0], [J_VP, I]] · [[I, J_PV], [0, S]] with the Schur complement
//! S = J_VV − J_VP J_PV, and only S (|V| × |V|) is LU-factorised.
//!
//! This is the integral-form dynamics Jacobian of a model with kinematic rows: where
//! ∂f_i/∂x_l = 0 for all i, l ∈ P at every node (q̇ = v: the positions' rates do not depend on
//! the positions), J_y[P, P] = I exactly. For the 4-state tether half the rows are such: an LU of
//! half the size plus one product, about half the flops of the full LU, and the solves shrink
//! alike. det J = det S, so J is singular exactly when S is; the identity pivot block needs no
//! pivoting.

use super::kernels::{fref, gemm_sub};
use super::lu::DenseLu;
use nalgebra::{DMatrix, DVector};

/// The factorisation; see the [module documentation](self).
#[derive(Debug)]
pub struct SchurLu {
    p: Vec<usize>,
    v: Vec<usize>,
    jpv: DMatrix<f64>,
    jvp: DMatrix<f64>,
    s: DMatrix<f64>,
    lu: DenseLu,
    // Right-hand-side workspaces, column-major, grown to the most columns seen (the SQP
    // alternates between many columns and one: no reallocation per solve).
    bp: Vec<f64>,
    bv: Vec<f64>,
    tp: DVector<f64>,
    tv: DVector<f64>,
}

impl SchurLu {
    /// For n × n matrices with the identity block on the (sorted, distinct) indices `p`.
    pub fn new(n: usize, p: Vec<usize>) -> Self {
        let v: Vec<usize> = (0..n).filter(|i| p.binary_search(i).is_err()).collect();
        let (np, nv) = (p.len(), v.len());
        Self {
            jpv: DMatrix::zeros(np, nv),
            jvp: DMatrix::zeros(nv, np),
            s: DMatrix::zeros(nv, nv),
            lu: DenseLu::new(nv),
            bp: Vec::new(),
            bv: Vec::new(),
            tp: DVector::zeros(np),
            tv: DVector::zeros(nv),
            p,
            v,
        }
    }

    /// The index set P.
    pub fn p(&self) -> &[usize] {
        &self.p
    }

    /// Factorise `j`: `None` when j[P, P] is not exactly the identity (use a full LU then),
    /// else whether j is nonsingular (the test of [`DenseLu::factor`] on S).
    pub fn factor(&mut self, j: &DMatrix<f64>) -> Option<bool> {
        let n = j.nrows();
        let js = j.as_slice();
        let (np, nv) = (self.p.len(), self.v.len());
        for (b, &pb) in self.p.iter().enumerate() {
            let col = &js[pb * n..(pb + 1) * n];
            if !self.p.iter().enumerate().all(|(a, &pa)| col[pa] == if a == b { 1.0 } else { 0.0 }) {
                return None;
            }
            let dst = &mut self.jvp.as_mut_slice()[b * nv..(b + 1) * nv];
            for (d, &va) in dst.iter_mut().zip(&self.v) {
                *d = col[va];
            }
        }
        for (b, &vb) in self.v.iter().enumerate() {
            let col = &js[vb * n..(vb + 1) * n];
            for (d, &pa) in self.jpv.as_mut_slice()[b * np..(b + 1) * np].iter_mut().zip(&self.p) {
                *d = col[pa];
            }
            for (d, &va) in self.s.as_mut_slice()[b * nv..(b + 1) * nv].iter_mut().zip(&self.v) {
                *d = col[va];
            }
        }
        if self.v.is_empty() {
            return Some(true);
        }
        gemm_sub(&mut self.s, &self.jvp, &self.jpv);
        Some(self.lu.factor(&self.s))
    }

    /// b ← J⁻¹ b (after a successful [`factor`](Self::factor)): x_V = S⁻¹(b_V − J_VP b_P),
    /// x_P = b_P − J_PV x_V.
    pub fn solve_mut(&mut self, b: &mut DMatrix<f64>) {
        let (np, nv, k) = (self.p.len(), self.v.len(), b.ncols());
        if self.bp.len() < np * k {
            self.bp.resize(np * k, 0.0);
        }
        if self.bv.len() < nv * k {
            self.bv.resize(nv * k, 0.0);
        }
        let (bp, bv) = (&mut self.bp[..np * k], &mut self.bv[..nv * k]);
        for c in 0..k {
            let col = b.column(c);
            for (d, &i) in bp[c * np..(c + 1) * np].iter_mut().zip(&self.p) {
                *d = col[i];
            }
            for (d, &i) in bv[c * nv..(c + 1) * nv].iter_mut().zip(&self.v) {
                *d = col[i];
            }
        }
        if nv > 0 {
            // dst (r × k) −= a src (rs × k).
            let sub = |dst: &mut [f64], r, a: &DMatrix<f64>, src: &[f64], rs| {
                let dst = faer::MatMut::from_column_major_slice_mut(dst, r, k);
                let src = faer::MatRef::from_column_major_slice(src, rs, k);
                faer::linalg::matmul::matmul(dst, faer::Accum::Add, fref(a), src, -1.0, faer::Par::Seq);
            };
            // b_V −= J_VP b_P over the columns from the first with b_P ≠ 0 on (the dynamics
            // Jacobian's control columns come first in the SQP's right-hand sides only after
            // the residual: their b_P is zero when the kinematic rows do not depend on u).
            let first = (0..k).find(|&c| bp[c * np..(c + 1) * np].iter().any(|&v| v != 0.0));
            let last = (0..k).rev().find(|&c| bp[c * np..(c + 1) * np].iter().any(|&v| v != 0.0));
            if let (Some(c0), Some(c1)) = (first, last) {
                let kk = c1 + 1 - c0;
                let dst = faer::MatMut::from_column_major_slice_mut(&mut bv[c0 * nv..(c1 + 1) * nv], nv, kk);
                let src = faer::MatRef::from_column_major_slice(&bp[c0 * np..(c1 + 1) * np], np, kk);
                faer::linalg::matmul::matmul(
                    dst,
                    faer::Accum::Add,
                    fref(&self.jvp),
                    src,
                    -1.0,
                    faer::Par::Seq,
                );
            }
            self.lu.solve_columns(bv, k);
            sub(bp, np, &self.jpv, bv, nv);
        }
        for c in 0..k {
            let mut col = b.column_mut(c);
            for (&d, &i) in bp[c * np..(c + 1) * np].iter().zip(&self.p) {
                col[i] = d;
            }
            for (&d, &i) in bv[c * nv..(c + 1) * nv].iter().zip(&self.v) {
                col[i] = d;
            }
        }
    }

    /// b ← J⁻ᵀ b: Sᵀ x_V = b_V − J_PVᵀ b_P, x_P = b_P − J_VPᵀ x_V.
    pub fn solve_transpose_mut(&mut self, b: &mut DVector<f64>) {
        for (t, &i) in self.tp.iter_mut().zip(&self.p) {
            *t = b[i];
        }
        for (t, &i) in self.tv.iter_mut().zip(&self.v) {
            *t = b[i];
        }
        if !self.v.is_empty() {
            self.tv.gemv_tr(-1.0, &self.jpv, &self.tp, 1.0);
            self.lu.solve_transpose_mut(&mut self.tv);
            self.tp.gemv_tr(-1.0, &self.jvp, &self.tv, 1.0);
        }
        for (&t, &i) in self.tp.iter().zip(&self.p) {
            b[i] = t;
        }
        for (&t, &i) in self.tv.iter().zip(&self.v) {
            b[i] = t;
        }
    }
}

/// The largest set P of state components with ∂f_i/∂x_l = 0 for all i, l ∈ P (an independent
/// set, self-loops excluded, of the graph i → l when `pattern[i * nx + l]`): exhaustive up to
/// 12 states, greedy (fewest edges first) beyond. Sorted.
pub(crate) fn independent_states(pattern: &[bool], nx: usize) -> Vec<usize> {
    let edge = |i: usize, l: usize| pattern[i * nx + l] || pattern[l * nx + i];
    let ok = |set: &[usize]| set.iter().all(|&i| set.iter().all(|&l| !edge(i, l)));
    if nx <= 12 {
        let mut best: Vec<usize> = Vec::new();
        for mask in 1u32..(1 << nx) {
            if (mask.count_ones() as usize) <= best.len() {
                continue;
            }
            let set: Vec<usize> = (0..nx).filter(|&i| mask & (1 << i) != 0).collect();
            if ok(&set) {
                best = set;
            }
        }
        return best;
    }
    let mut order: Vec<usize> = (0..nx).collect();
    order.sort_by_key(|&i| (0..nx).filter(|&l| edge(i, l)).count());
    let mut set = Vec::new();
    for i in order {
        set.push(i);
        if !ok(&set) {
            set.pop();
        }
    }
    set.sort_unstable();
    set
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A matrix with the identity block on `p` and random entries elsewhere.
    fn structured(n: usize, p: &[usize], seed: u64) -> DMatrix<f64> {
        let mut r = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
        let mut j = DMatrix::from_fn(n, n, |_, _| r.random_range(-1.0..1.0));
        for &a in p {
            for &b in p {
                j[(a, b)] = if a == b { 1.0 } else { 0.0 };
            }
        }
        for i in 0..n {
            j[(i, i)] += 3.0;
        }
        for &a in p {
            j[(a, a)] = 1.0;
        }
        j
    }

    #[test]
    fn solves_agree_with_the_full_lu() {
        let n = 24;
        let p: Vec<usize> = (0..n).filter(|i| i % 4 == 0 || i % 4 == 2).collect();
        let j = structured(n, &p, 5);
        let mut s = SchurLu::new(n, p);
        assert_eq!(s.factor(&j), Some(true));
        let mut full = DenseLu::new(n);
        assert!(full.factor(&j));
        let mut r = rand_chacha::ChaCha12Rng::seed_from_u64(6);
        let b = DMatrix::from_fn(n, 7, |_, _| r.random_range(-1.0..1.0));
        let (mut x, mut y) = (b.clone(), b.clone());
        s.solve_mut(&mut x);
        full.solve_mut(&mut y);
        // Both backward stable on a well-conditioned J: agreement to rounding.
        assert!((&x - &y).norm() <= 1e-13 * y.norm(), "{}", (&x - &y).norm());
        assert!((&j * &x - &b).norm() <= 1e-13 * b.norm());
        let c = DVector::from_iterator(n, (0..n).map(|i| (i as f64).cos()));
        let mut xt = c.clone();
        s.solve_transpose_mut(&mut xt);
        assert!((j.transpose() * &xt - &c).norm() <= 1e-13 * c.norm());
    }

    #[test]
    fn wrong_structure_and_singularity_are_reported() {
        let n = 8;
        let p = vec![1, 5];
        let mut j = structured(n, &p, 7);
        let mut s = SchurLu::new(n, p.clone());
        j[(1, 5)] = 1e-300;
        assert_eq!(s.factor(&j), None);
        let mut j = structured(n, &p, 7);
        // Column 3 = column 0 (P rows included: they are off the identity block): singular.
        for i in 0..n {
            j[(i, 3)] = j[(i, 0)];
        }
        assert_eq!(s.factor(&j), Some(false));
        // All of J the identity block: solves are the identity.
        let mut s = SchurLu::new(3, vec![0, 1, 2]);
        assert_eq!(s.factor(&DMatrix::identity(3, 3)), Some(true));
        let mut b = DMatrix::from_element(3, 2, 2.5);
        s.solve_mut(&mut b);
        assert!(b.iter().all(|&v| v == 2.5));
    }

    #[test]
    fn independent_states_of_a_mechanical_pattern() {
        // [θ, θ′, Λ, Λ′]: θ̇ = θ′, Λ̇ = Λ′, the accelerations depend on everything.
        let t = true;
        let f = false;
        let pat = [f, t, f, f, t, t, t, t, f, f, f, t, t, t, t, t];
        assert_eq!(independent_states(&pat, 4), vec![0, 2]);
        // No structure: nothing to split.
        assert!(independent_states(&[true; 9], 3).is_empty());
        // Greedy beyond 12 states: 13 decoupled double integrators' positions.
        let nx = 26;
        let mut pat = vec![false; nx * nx];
        for i in 0..13 {
            pat[(2 * i) * nx + 2 * i + 1] = true;
            pat[(2 * i + 1) * nx + 2 * i + 1] = true;
        }
        let set = independent_states(&pat, nx);
        assert_eq!(set.len(), 13);
        assert!(set.iter().all(|&i| !pat[i * nx + i]));
    }
}
