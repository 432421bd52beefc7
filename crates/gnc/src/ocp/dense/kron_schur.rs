//! Block elimination of the LGL integral-form dynamics Jacobian straight from its structure:
//! J = I − h (M ⊗ ·) blockdiag(A_1, …, A_n), with M the n × n integration matrix (the nodes
//! 1..n of Ī) and A_j the node Jacobians ∂f/∂x (NX × NX), node-major (row k·NX + l is state l
//! at node k+1).
//!
//! For a set P of state components with A_j[P, P] = 0 at every node (the kinematic rows of a
//! mechanical model), J[P, P] = I exactly and J is eliminated on P (J = [[I, 0], [J_VP, I]] ·
//! [[I, J_PV], [0, S]], S = J_VV − J_VP J_PV, only S LU-factorised), without forming J: with V the other components,
//! J_PV = −h (M ⊗ ·) blockdiag(A_j[P, V]), J_VP = −h (M ⊗ ·) blockdiag(A_j[V, P]) and
//! J_VV = I − h (M ⊗ ·) blockdiag(A_j[V, V]), so
//!
//! (J_VP J_PV)[(k, a), (i, b)] = h² Σ_{p ∈ P} Σ_j M[k, j] A_j[a, p] M[j, i] A_i[p, b]
//! = h² Σ_p Y_ap[k, i] A_i[p, b],  Y_ap = (M diag_j A_j[a, p]) M:
//!
//! |V|·|P| products of n × n matrices (one (|V||P|n) × n × n matmul), half the flops of the
//! dense (|V|n)³ product, and no gather of J's blocks. The solves' products with J_VP and J_PV
//! are alike: node-wise NX-sized products, then one product with M (or Mᵀ).
//!
//! Everything internal is component-major — S's row (a, k) at a·n + k, the node Jacobians'
//! entries (i, l) as vectors over the nodes — so that S's assembly and the node-wise products
//! run over contiguous node vectors (they vectorise); only the right-hand sides' gather and
//! scatter touch the node-major order.

use super::kernels::fref;
use super::lu::DenseLu;
use faer::{Accum, MatMut, MatRef, Par};
use nalgebra::{DMatrix, DVector};

/// The factorisation; see the [module documentation](self).
#[derive(Debug)]
pub(crate) struct KronSchur {
    n: usize,
    nx: usize,
    pc: Vec<usize>,
    vc: Vec<usize>,
    m: DMatrix<f64>,
    h: f64,
    // A_j[i, l] over the nodes j: entry (i, l) at (i·NX + l)·n + j.
    an: Vec<f64>,
    // The stacked M diag_j A_j[a, p], block (a, p) at rows (a·|P| + p)·n, and Y = that · M.
    xs: Vec<f64>,
    ys: Vec<f64>,
    s: DMatrix<f64>,
    lu: DenseLu,
    // Right-hand-side workspaces (grown to the most columns seen).
    z: Vec<f64>,
    r: Vec<f64>,
    bv: Vec<f64>,
    tv: DVector<f64>,
    // The right-hand sides with b_P ≠ 0.
    packed: Vec<usize>,
}

impl KronSchur {
    /// For the n × n matrix `m` (M) and `nx` states, eliminating the (sorted, distinct)
    /// components `pc`.
    pub(crate) fn new(m: DMatrix<f64>, nx: usize, pc: Vec<usize>) -> Self {
        let n = m.nrows();
        assert_eq!(m.ncols(), n, "KronSchur: M must be square");
        let vc: Vec<usize> = (0..nx).filter(|i| pc.binary_search(i).is_err()).collect();
        let (np, nv) = (pc.len(), vc.len());
        Self {
            n,
            nx,
            m,
            h: 0.0,
            an: vec![0.0; nx * nx * n],
            xs: vec![0.0; nv * np * n * n],
            ys: vec![0.0; nv * np * n * n],
            s: DMatrix::zeros(nv * n, nv * n),
            lu: DenseLu::new(nv * n),
            z: Vec::new(),
            r: Vec::new(),
            bv: Vec::new(),
            tv: DVector::zeros(nv * n),
            packed: Vec::new(),
            pc,
            vc,
        }
    }

    /// The eliminated components P.
    pub(crate) fn components(&self) -> &[usize] {
        &self.pc
    }

    /// A_j[i, l] over the nodes j (after [`factor`](Self::factor)).
    fn entry(&self, i: usize, l: usize) -> &[f64] {
        let n = self.n;
        &self.an[(i * self.nx + l) * n..(i * self.nx + l + 1) * n]
    }

    /// Factorise J for the scale `h` and the node Jacobians, `a(j, i, l)` = A_{j+1}[i, l]
    /// (j = 0..n). `None` when some A_j[P, P] ≠ 0 (J[P, P] is not the identity: use a full LU),
    /// else whether J is nonsingular (the test of [`DenseLu::factor`] on S; det J = det S).
    pub(crate) fn factor(&mut self, h: f64, a: impl Fn(usize, usize, usize) -> f64) -> Option<bool> {
        let (n, nx, np, nv) = (self.n, self.nx, self.pc.len(), self.vc.len());
        for j in 0..n {
            for i in 0..nx {
                for l in 0..nx {
                    self.an[(i * nx + l) * n + j] = a(j, i, l);
                }
            }
        }
        for &p in &self.pc {
            for &q in &self.pc {
                if self.entry(p, q).iter().any(|&v| v != 0.0) {
                    return None;
                }
            }
        }
        self.h = h;
        if nv == 0 {
            return Some(true);
        }
        // X (stacked), column j: M[:, j] A_j[a, p] per block (a, p).
        let rows = nv * np * n;
        let ms = self.m.as_slice();
        for (ai, &va) in self.vc.iter().enumerate() {
            for (pi, &p) in self.pc.iter().enumerate() {
                let q = ai * np + pi;
                let c = &self.an[(va * nx + p) * n..(va * nx + p + 1) * n];
                for (j, &cj) in c.iter().enumerate() {
                    let blk = &mut self.xs[j * rows + q * n..j * rows + (q + 1) * n];
                    for (x, &mk) in blk.iter_mut().zip(&ms[j * n..(j + 1) * n]) {
                        *x = mk * cj;
                    }
                }
            }
        }
        faer::linalg::matmul::matmul(
            MatMut::from_column_major_slice_mut(&mut self.ys, rows, n),
            Accum::Replace,
            MatRef::from_column_major_slice(&self.xs, rows, n),
            fref(&self.m),
            1.0,
            Par::Seq,
        );
        // S column (b, i), block a (rows a·n + k):
        // δ − h M[k, i] A_i[a, b] − h² Σ_p Y_ap[k, i] A_i[p, b].
        let h2 = h * h;
        let ny_v = nv * n;
        let (an, ys) = (&self.an, &self.ys);
        let ss = self.s.as_mut_slice();
        for (bi, &b) in self.vc.iter().enumerate() {
            for i in 0..n {
                let mi = &ms[i * n..(i + 1) * n];
                let yi = &ys[i * rows..(i + 1) * rows];
                let col = &mut ss[(bi * n + i) * ny_v..(bi * n + i + 1) * ny_v];
                for (ai, (&va, blk)) in self.vc.iter().zip(col.chunks_exact_mut(n)).enumerate() {
                    let hab = h * an[(va * nx + b) * n + i];
                    for (s, &mk) in blk.iter_mut().zip(mi) {
                        *s = -mk * hab;
                    }
                    for (pi, &p) in self.pc.iter().enumerate() {
                        let c = h2 * an[(p * nx + b) * n + i];
                        let y = &yi[(ai * np + pi) * n..(ai * np + pi + 1) * n];
                        for (s, &yk) in blk.iter_mut().zip(y) {
                            *s -= yk * c;
                        }
                    }
                }
                col[bi * n + i] += 1.0;
            }
        }
        Some(self.lu.factor(&self.s))
    }

    /// dst (n × cols, column-major) = M src, or Mᵀ src.
    fn m_mul(m: &DMatrix<f64>, transpose: bool, dst: &mut [f64], src: &[f64], cols: usize) {
        let n = m.nrows();
        let mv = if transpose { fref(m).transpose() } else { fref(m) };
        faer::linalg::matmul::matmul(
            MatMut::from_column_major_slice_mut(dst, n, cols),
            Accum::Replace,
            mv,
            MatRef::from_column_major_slice(src, n, cols),
            1.0,
            Par::Seq,
        );
    }

    /// out[j] = Σ_t coef_t[j] x_t[j] over the node vectors coef_t = A_·[row, cols[t]] and
    /// x_t = `x[t·n..]` (a node-wise product with one row of the node Jacobians).
    fn nodewise(&self, row: usize, cols: &[usize], x: &[f64], out: &mut [f64]) {
        let n = self.n;
        out.fill(0.0);
        for (t, &l) in cols.iter().enumerate() {
            for ((o, &c), &xv) in out.iter_mut().zip(self.entry(row, l)).zip(&x[t * n..(t + 1) * n]) {
                *o += c * xv;
            }
        }
    }

    /// b ← J⁻¹ b (after a successful [`factor`](Self::factor)), b node-major (n·NX rows):
    /// x_V = S⁻¹(b_V − J_VP b_P), x_P = b_P − J_PV x_V.
    pub(crate) fn solve_mut(&mut self, b: &mut DMatrix<f64>) {
        let (n, nx, np, nv, k) = (self.n, self.nx, self.pc.len(), self.vc.len(), b.ncols());
        assert_eq!(b.nrows(), n * nx, "KronSchur::solve_mut: rows");
        if nv == 0 {
            return;
        }
        let width = np.max(nv) * k;
        for w in [&mut self.z, &mut self.r] {
            if w.len() < n * width {
                w.resize(n * width, 0.0);
            }
        }
        if self.bv.len() < nv * n * k {
            self.bv.resize(nv * n * k, 0.0);
        }
        let ny = n * nx;
        let mut bv = std::mem::take(&mut self.bv);
        let (mut z, mut r) = (std::mem::take(&mut self.z), std::mem::take(&mut self.r));
        let bs = b.as_mut_slice();
        // Gather b_V (component-major) and b_P (into r); −J_VP b_P = h M z with
        // z_a = Σ_p A_·[a, p] b_p node-wise, for the columns with b_P ≠ 0 only (the SQP's
        // control columns have b_P = 0 when the kinematic rows do not depend on u), packed.
        let mut packed = std::mem::take(&mut self.packed);
        packed.clear();
        for (c, (col, dst)) in bs.chunks_exact(ny).zip(bv.chunks_exact_mut(nv * n)).enumerate() {
            for (&v, d) in self.vc.iter().zip(dst.chunks_exact_mut(n)) {
                for (dj, node) in d.iter_mut().zip(col.chunks_exact(nx)) {
                    *dj = node[v];
                }
            }
            let nz =
                self.pc.iter().any(|&p| col.chunks_exact(nx).fold(false, |o, node| o | (node[p] != 0.0)));
            if nz {
                let slot = packed.len();
                let bp = &mut r[slot * np * n..(slot + 1) * np * n];
                for (&p, d) in self.pc.iter().zip(bp.chunks_exact_mut(n)) {
                    for (dj, node) in d.iter_mut().zip(col.chunks_exact(nx)) {
                        *dj = node[p];
                    }
                }
                packed.push(c);
            }
        }
        if !packed.is_empty() {
            let kk = packed.len();
            for slot in 0..kk {
                for (ai, &va) in self.vc.iter().enumerate() {
                    let (bp, za) = (&r[slot * np * n..(slot + 1) * np * n], &mut z[(slot * nv + ai) * n..]);
                    self.nodewise(va, &self.pc, bp, &mut za[..n]);
                }
            }
            let q = &mut r[..n * nv * kk];
            Self::m_mul(&self.m, false, q, &z[..n * nv * kk], nv * kk);
            let h = self.h;
            for (slot, &c) in packed.iter().enumerate() {
                let dst = &mut bv[c * nv * n..(c + 1) * nv * n];
                for (d, &qv) in dst.iter_mut().zip(&q[slot * nv * n..(slot + 1) * nv * n]) {
                    *d += h * qv;
                }
            }
        }
        self.lu.solve_columns(&mut bv[..nv * n * k], k);
        // x_P = b_P + h M w, w_p = Σ_b A_·[p, b] x_b node-wise.
        for c in 0..k {
            for (pi, &p) in self.pc.iter().enumerate() {
                let (xv, wp) = (&bv[c * nv * n..(c + 1) * nv * n], &mut z[(c * np + pi) * n..]);
                self.nodewise(p, &self.vc, xv, &mut wp[..n]);
            }
        }
        let q = &mut r[..n * np * k];
        Self::m_mul(&self.m, false, q, &z[..n * np * k], np * k);
        let h = self.h;
        for ((col, qc), xv) in
            bs.chunks_exact_mut(ny).zip(q.chunks_exact(np * n)).zip(bv.chunks_exact(nv * n))
        {
            for (&p, qp) in self.pc.iter().zip(qc.chunks_exact(n)) {
                for (node, &qv) in col.chunks_exact_mut(nx).zip(qp) {
                    node[p] += h * qv;
                }
            }
            for (&v, xa) in self.vc.iter().zip(xv.chunks_exact(n)) {
                for (node, &x) in col.chunks_exact_mut(nx).zip(xa) {
                    node[v] = x;
                }
            }
        }
        self.bv = bv;
        self.z = z;
        self.r = r;
        self.packed = packed;
    }

    /// b ← J⁻ᵀ b: Sᵀ x_V = b_V − J_PVᵀ b_P, x_P = b_P − J_VPᵀ x_V.
    pub(crate) fn solve_transpose_mut(&mut self, b: &mut DVector<f64>) {
        let (n, nx, np, nv) = (self.n, self.nx, self.pc.len(), self.vc.len());
        assert_eq!(b.nrows(), n * nx, "KronSchur::solve_transpose_mut: rows");
        if nv == 0 {
            return;
        }
        let width = np.max(nv);
        for w in [&mut self.z, &mut self.r] {
            if w.len() < n * width {
                w.resize(n * width, 0.0);
            }
        }
        let (mut z, mut r) = (std::mem::take(&mut self.z), std::mem::take(&mut self.r));
        let mut tv = std::mem::take(&mut self.tv);
        let h = self.h;
        // t_p = Mᵀ b_p; b_V − J_PVᵀ b_P = b_V + h Σ_p A_·[p, b] t_p node-wise.
        for (pi, &p) in self.pc.iter().enumerate() {
            for j in 0..n {
                z[pi * n + j] = b[j * nx + p];
            }
        }
        Self::m_mul(&self.m, true, &mut r[..n * np], &z[..n * np], np);
        let ts = tv.as_mut_slice();
        for (bi, &v) in self.vc.iter().enumerate() {
            let tb = &mut ts[bi * n..(bi + 1) * n];
            tb.fill(0.0);
            for (pi, &p) in self.pc.iter().enumerate() {
                for ((t, &c), &tp) in tb.iter_mut().zip(self.entry(p, v)).zip(&r[pi * n..(pi + 1) * n]) {
                    *t += c * tp;
                }
            }
            for (j, t) in tb.iter_mut().enumerate() {
                *t = b[j * nx + v] + h * *t;
            }
        }
        self.lu.solve_transpose_mut(&mut tv);
        // u_a = Mᵀ x_a; x_P = b_P + h Σ_a A_·[a, p] u_a node-wise.
        let ts = tv.as_slice();
        Self::m_mul(&self.m, true, &mut r[..n * nv], ts, nv);
        for &p in &self.pc {
            for (ai, &va) in self.vc.iter().enumerate() {
                for (j, (&c, &u)) in self.entry(va, p).iter().zip(&r[ai * n..(ai + 1) * n]).enumerate() {
                    b[j * nx + p] += h * c * u;
                }
            }
        }
        for (ai, &v) in self.vc.iter().enumerate() {
            for j in 0..n {
                b[j * nx + v] = ts[ai * n + j];
            }
        }
        self.z = z;
        self.r = r;
        self.tv = tv;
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

    /// Random M (n × n) and node Jacobians (nx × nx each) with A_j[P, P] = 0.
    fn data(n: usize, nx: usize, pc: &[usize], seed: u64) -> (DMatrix<f64>, Vec<DMatrix<f64>>) {
        let mut r = rand_chacha::ChaCha12Rng::seed_from_u64(seed);
        let m = DMatrix::from_fn(n, n, |_, _| r.random_range(-0.3..0.3));
        let a = (0..n)
            .map(|_| {
                DMatrix::from_fn(nx, nx, |i, l| {
                    if pc.contains(&i) && pc.contains(&l) { 0.0 } else { r.random_range(-1.0..1.0) }
                })
            })
            .collect();
        (m, a)
    }

    /// J = I − h (M ⊗ ·) blockdiag(A_j), densely.
    fn dense(m: &DMatrix<f64>, a: &[DMatrix<f64>], h: f64) -> DMatrix<f64> {
        let (n, nx) = (m.nrows(), a[0].nrows());
        DMatrix::from_fn(n * nx, n * nx, |r, c| {
            let (k, l, i, q) = (r / nx, r % nx, c / nx, c % nx);
            f64::from(u8::from(r == c)) - h * m[(k, i)] * a[i][(l, q)]
        })
    }

    #[test]
    fn structured_solves_agree_with_the_dense_full_lu() {
        let (n, nx, h) = (9, 4, 0.7);
        let pc = vec![0, 2];
        let (m, a) = data(n, nx, &pc, 11);
        let j = dense(&m, &a, h);
        let mut ks = KronSchur::new(m, nx, pc);
        assert_eq!(ks.factor(h, |jn, i, l| a[jn][(i, l)]), Some(true));
        let mut full = DenseLu::new(n * nx);
        assert!(full.factor(&j));
        let mut r = rand_chacha::ChaCha12Rng::seed_from_u64(12);
        let mut b = DMatrix::from_fn(n * nx, 6, |_, _| r.random_range(-1.0..1.0));
        // Columns 0 and 5 with b_P = 0: the J_VP b_P product skips them.
        for c in [0, 5] {
            for k in 0..n {
                b[(k * nx, c)] = 0.0;
                b[(k * nx + 2, c)] = 0.0;
            }
        }
        let (mut x, mut y) = (b.clone(), b.clone());
        ks.solve_mut(&mut x);
        full.solve_mut(&mut y);
        // Both backward stable on a well-conditioned J: agreement to rounding.
        assert!((&x - &y).norm() <= 1e-13 * y.norm(), "{}", (&x - &y).norm());
        assert!((&j * &x - &b).norm() <= 1e-13 * b.norm());
        let c = DVector::from_fn(n * nx, |i, _| (i as f64).cos());
        let (mut xt, mut yt) = (c.clone(), c.clone());
        ks.solve_transpose_mut(&mut xt);
        full.solve_transpose_mut(&mut yt);
        assert!((&xt - &yt).norm() <= 1e-13 * yt.norm());
        assert!((j.transpose() * &xt - &c).norm() <= 1e-13 * c.norm());
    }

    #[test]
    fn wrong_structure_and_empty_complement() {
        let (n, nx, h) = (5, 3, 0.4);
        let (m, mut a) = data(n, nx, &[0, 1], 3);
        let mut ks = KronSchur::new(m.clone(), nx, vec![0, 1]);
        a[3][(1, 0)] = 1e-300;
        assert_eq!(ks.factor(h, |j, i, l| a[j][(i, l)]), None);
        // All components in P (ẋ independent of x): J = I.
        let mut ks = KronSchur::new(m, 1, vec![0]);
        assert_eq!(ks.factor(h, |_, _, _| 0.0), Some(true));
        let mut b = DMatrix::from_element(n, 2, 2.5);
        ks.solve_mut(&mut b);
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
