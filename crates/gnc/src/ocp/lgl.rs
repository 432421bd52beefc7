//! Legendre–Gauss–Lobatto (LGL) machinery on the reference interval τ ∈ [−1, 1].
//!
//! With N the polynomial degree there are N+1 nodes: τ₀ = −1, τ_N = 1 and the N−1 zeros of
//! P_N′ (P_N the Legendre polynomial of degree N). This module computes
//!
//! * the nodes, by Newton's method on (1−τ²)P_N′(τ) from Chebyshev–Gauss–Lobatto guesses
//!   −cos(πk/N);
//! * the quadrature weights w_k = 2 / (N(N+1) P_N(τ_k)²), exact for polynomials of degree ≤ 2N−1;
//! * the differentiation matrix D_kj = ℓ_j′(τ_k), exact for polynomials of degree ≤ N;
//! * the N×(N+1) integration matrix I_kj = ∫_{−1}^{τ_k} ℓ_j(τ) dτ (rows k = 1..N), computed
//!   exactly from the Legendre expansion of the Lagrange basis ℓ_j and the antiderivatives
//!   ∫_{−1}^{τ} P_n = (P_{n+1} − P_{n−1})/(2n+1);
//! * barycentric interpolation of nodal values.
//!
//! ```
//! use gnc::ocp::lgl::Lgl;
//! let lgl = Lgl::new(4).unwrap();
//! // ∫_{-1}^{1} τ⁶ dτ = 2/7 (degree 6 ≤ 2N−1 = 7).
//! let q: f64 = lgl.nodes().iter().zip(lgl.weights()).map(|(t, w)| w * t.powi(6)).sum();
//! assert!((q - 2.0 / 7.0).abs() < 1e-15);
//! ```

use super::OcpError;
use nalgebra::DMatrix;

/// Legendre polynomial P_n(x) and its derivative P_n′(x) by the three-term recurrence.
pub fn legendre(n: usize, x: f64) -> (f64, f64) {
    if n == 0 {
        return (1.0, 0.0);
    }
    let (mut p0, mut p1) = (1.0, x);
    let (mut d0, mut d1) = (0.0, 1.0);
    for k in 1..n {
        let kf = k as f64;
        let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) / (kf + 1.0);
        // P'_{k+1} = P'_{k-1} + (2k+1) P_k
        let d2 = d0 + (2.0 * kf + 1.0) * p1;
        p0 = p1;
        p1 = p2;
        d0 = d1;
        d1 = d2;
    }
    (p1, d1)
}

/// All Legendre values P_0(x)..P_n(x) into `out` (length n+1).
fn legendre_all(x: f64, out: &mut [f64]) {
    let n = out.len();
    if n == 0 {
        return;
    }
    out[0] = 1.0;
    if n > 1 {
        out[1] = x;
    }
    for k in 1..n.saturating_sub(1) {
        let kf = k as f64;
        out[k + 1] = ((2.0 * kf + 1.0) * x * out[k] - kf * out[k - 1]) / (kf + 1.0);
    }
}

/// The LGL nodes, weights, differentiation and integration matrices for degree N.
#[derive(Clone, Debug)]
pub struct Lgl {
    n: usize,
    nodes: Vec<f64>,
    weights: Vec<f64>,
    bary: Vec<f64>,
    d: DMatrix<f64>,
    i: DMatrix<f64>,
}

/// Largest supported degree (the Newton iteration and the Legendre recurrence stay accurate
/// to ~1e-15 well beyond this; the limit bounds the dense matrices' size).
pub const MAX_DEGREE: usize = 512;

impl Lgl {
    /// Nodes, weights, D and I for degree `n` (n+1 nodes).
    ///
    /// # Errors
    /// [`OcpError::InvalidSettings`] when `n < 2` or `n > MAX_DEGREE`.
    pub fn new(n: usize) -> Result<Self, OcpError> {
        if !(2..=MAX_DEGREE).contains(&n) {
            return Err(OcpError::InvalidSettings {
                field: "nodes",
                reason: format!("LGL degree must be in 2..={MAX_DEGREE}, got {n}"),
            });
        }
        let nodes = lgl_nodes(n);
        let nf = n as f64;
        let weights: Vec<f64> =
            nodes.iter().map(|&t| 2.0 / (nf * (nf + 1.0) * legendre(n, t).0.powi(2))).collect();
        // Barycentric weights 1/ω'(τ_j) with ω(τ) ∝ (1−τ²)P_N'(τ); Legendre's equation gives
        // ((1−τ²)P_N')' = −N(N+1)P_N, so λ_j ∝ 1/P_N(τ_j) at every node, ends included.
        let mut bary: Vec<f64> = nodes.iter().map(|&t| 1.0 / legendre(n, t).0).collect();
        let scale = bary.iter().fold(0.0f64, |m, b| m.max(b.abs()));
        for b in &mut bary {
            *b /= scale;
        }
        // Differentiation matrix, off-diagonal from barycentric weights, diagonal by the
        // negative-sum trick (rows of D annihilate constants exactly).
        let mut d = DMatrix::<f64>::zeros(n + 1, n + 1);
        for k in 0..=n {
            let mut s = 0.0;
            for j in 0..=n {
                if j != k {
                    let v = bary[j] / bary[k] / (nodes[k] - nodes[j]);
                    d[(k, j)] = v;
                    s += v;
                }
            }
            d[(k, k)] = -s;
        }
        // Integration matrix from the Legendre expansion of ℓ_j:
        // ℓ_j(τ) = Σ_{m=0}^{N} c_{jm} P_m(τ), c_{jm} = w_j P_m(τ_j) / γ_m,
        // γ_m = 2/(2m+1) for m < N and γ_N = 2/N (the discrete LGL norm of P_N).
        // ∫_{−1}^{τ} P_0 = τ + 1, ∫_{−1}^{τ} P_m = (P_{m+1} − P_{m−1})/(2m+1), m ≥ 1.
        let mut pj = vec![0.0; n + 1];
        let mut c = DMatrix::<f64>::zeros(n + 1, n + 1); // c[(j, m)]
        for j in 0..=n {
            legendre_all(nodes[j], &mut pj);
            for m in 0..=n {
                let gamma = if m < n { 2.0 / (2.0 * m as f64 + 1.0) } else { 2.0 / nf };
                c[(j, m)] = weights[j] * pj[m] / gamma;
            }
        }
        let mut pk = vec![0.0; n + 2];
        let mut anti = vec![0.0; n + 1];
        let mut i = DMatrix::<f64>::zeros(n, n + 1);
        for k in 1..=n {
            let t = nodes[k];
            legendre_all(t, &mut pk);
            anti[0] = t + 1.0;
            for m in 1..=n {
                anti[m] = (pk[m + 1] - pk[m - 1]) / (2.0 * m as f64 + 1.0);
            }
            for j in 0..=n {
                let mut s = 0.0;
                for m in 0..=n {
                    s += c[(j, m)] * anti[m];
                }
                i[(k - 1, j)] = s;
            }
        }
        Ok(Self { n, nodes, weights, bary, d, i })
    }

    /// The degree N (there are N+1 nodes).
    pub fn degree(&self) -> usize {
        self.n
    }
    /// The N+1 nodes τ_k in [−1, 1], ascending.
    pub fn nodes(&self) -> &[f64] {
        &self.nodes
    }
    /// The N+1 quadrature weights (sum 2).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// The (N+1)×(N+1) differentiation matrix D_kj = ℓ_j′(τ_k).
    pub fn diff_matrix(&self) -> &DMatrix<f64> {
        &self.d
    }
    /// The N×(N+1) integration matrix: row k−1 holds I_kj = ∫_{−1}^{τ_k} ℓ_j(τ) dτ, k = 1..N.
    pub fn int_matrix(&self) -> &DMatrix<f64> {
        &self.i
    }
    /// Barycentric weights of the nodes (normalised to max |λ_j| = 1).
    pub fn bary_weights(&self) -> &[f64] {
        &self.bary
    }

    /// The Lagrange basis values ℓ_j(τ), j = 0..N, at any τ (barycentric formula), into `out`.
    ///
    /// # Panics
    /// If `out.len() != N + 1` (a programming error).
    pub fn basis(&self, tau: f64, out: &mut [f64]) {
        assert_eq!(out.len(), self.n + 1, "basis output must have N+1 entries");
        if let Some(k) = self.nodes.iter().position(|&t| t == tau) {
            out.iter_mut().for_each(|v| *v = 0.0);
            out[k] = 1.0;
            return;
        }
        let mut s = 0.0;
        for j in 0..=self.n {
            let v = self.bary[j] / (tau - self.nodes[j]);
            out[j] = v;
            s += v;
        }
        for v in out.iter_mut() {
            *v /= s;
        }
    }

    /// Interpolate nodal values `values[j]` (j = 0..N) at τ by the barycentric formula.
    ///
    /// # Panics
    /// If `values.len() != N + 1`.
    pub fn interpolate(&self, tau: f64, values: &[f64]) -> f64 {
        assert_eq!(values.len(), self.n + 1, "need one value per node");
        if let Some(k) = self.nodes.iter().position(|&t| t == tau) {
            return values[k];
        }
        let (mut num, mut den) = (0.0, 0.0);
        for j in 0..=self.n {
            let v = self.bary[j] / (tau - self.nodes[j]);
            num += v * values[j];
            den += v;
        }
        num / den
    }
}

/// The N+1 LGL nodes by Newton on q(τ) = (1−τ²)P_N′(τ) from Chebyshev–Gauss–Lobatto guesses.
fn lgl_nodes(n: usize) -> Vec<f64> {
    let nf = n as f64;
    let mut x = vec![0.0; n + 1];
    x[0] = -1.0;
    x[n] = 1.0;
    for k in 1..n {
        let mut t = -(std::f64::consts::PI * k as f64 / nf).cos();
        for _ in 0..100 {
            let (p, dp) = legendre(n, t);
            // Interior zeros of P_N': Newton on P_N' with P_N'' from Legendre's equation.
            let d2p = (2.0 * t * dp - nf * (nf + 1.0) * p) / (1.0 - t * t);
            let step = dp / d2p;
            t -= step;
            if step.abs() <= 1e-16 * (1.0 + t.abs()) {
                break;
            }
        }
        x[k] = t;
    }
    // Enforce the exact symmetry of the node set.
    for k in 0..=n / 2 {
        let a = 0.5 * (x[n - k] - x[k]);
        x[k] = -a;
        x[n - k] = a;
    }
    if n.is_multiple_of(2) {
        x[n / 2] = 0.0;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legendre_matches_closed_forms() {
        let x = 0.37;
        assert!((legendre(2, x).0 - 0.5 * (3.0 * x * x - 1.0)).abs() < 1e-15);
        assert!((legendre(3, x).1 - 0.5 * (15.0 * x * x - 3.0)).abs() < 1e-14);
    }

    #[test]
    fn degree_is_validated() {
        assert!(Lgl::new(1).is_err());
        assert!(Lgl::new(MAX_DEGREE + 1).is_err());
    }
}
