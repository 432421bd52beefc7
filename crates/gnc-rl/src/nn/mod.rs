//! A lean multilayer perceptron in `f32` with hand-written backward passes, for the actor and
//! critic networks of [`crate::td3`].
//!
//! The network's shape ([`Mlp`]) is separate from its parameters (one flat `Vec<f32>`), so a
//! target network is one more parameter vector, a soft update is one axpy, and the optimiser,
//! the checkpoint and the checksum each see a single slice. A batch runs as row-major matrix
//! products ([`mod@gemm`]); the forward pass keeps every layer's output in a [`Tape`] for the
//! backward pass, which reads each activation's derivative from its output (ReLU: a > 0,
//! tanh: 1 − a², sigmoid: a(1 − a)).
//!
//! Gradients are checked against central differences in f64 arithmetic on the same formulas
//! (tests below).

pub mod adam;
pub mod gemm;

use gemm::{Op, gemm};
use rand::Rng as _;
use serde::{Deserialize, Serialize};

/// A layer's activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// a = z.
    Identity,
    /// a = max(z, 0).
    Relu,
    /// a = tanh z.
    Tanh,
    /// a = 1 / (1 + e^−z).
    Sigmoid,
}

impl Activation {
    fn apply(self, z: &mut [f32]) {
        match self {
            Self::Identity => {}
            Self::Relu => z.iter_mut().for_each(|v| *v = v.max(0.0)),
            Self::Tanh => z.iter_mut().for_each(|v| *v = v.tanh()),
            Self::Sigmoid => z.iter_mut().for_each(|v| *v = 1.0 / (1.0 + (-*v).exp())),
        }
    }
    /// g ← g ⊙ a'(z), with a'(z) read from the output a.
    fn backprop(self, a: &[f32], g: &mut [f32]) {
        match self {
            Self::Identity => {}
            Self::Relu => g.iter_mut().zip(a).for_each(|(g, &a)| {
                if a <= 0.0 {
                    *g = 0.0;
                }
            }),
            Self::Tanh => g.iter_mut().zip(a).for_each(|(g, &a)| *g *= 1.0 - a * a),
            Self::Sigmoid => g.iter_mut().zip(a).for_each(|(g, &a)| *g *= a * (1.0 - a)),
        }
    }
}

/// The shape of a fully connected network: layer widths and activations. Parameters are laid
/// out layer by layer, each as its weight matrix W (out × in, row-major) then its bias.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    sizes: Vec<usize>,
    acts: Vec<Activation>,
}

/// What the forward pass keeps for the backward pass, and the backward pass's scratch.
#[derive(Clone, Debug, Default)]
pub struct Tape {
    /// Layer outputs a₀ = x, a₁, …, a_L, each batch × width, row-major.
    outs: Vec<Vec<f32>>,
    batch: usize,
    g: Vec<f32>,
    g_prev: Vec<f32>,
}

impl Tape {
    /// The network's output of the last forward pass (batch × output width, row-major).
    pub fn output(&self) -> &[f32] {
        self.outs.last().map_or(&[], |v| v.as_slice())
    }
}

impl Mlp {
    /// Layers of widths `sizes` (input first, output last) with `acts[l]` after layer l
    /// (`acts.len() == sizes.len() − 1`).
    ///
    /// # Panics
    /// Fewer than two sizes, a zero width or a count of activations that does not fit.
    pub fn new(sizes: &[usize], acts: &[Activation]) -> Self {
        assert!(sizes.len() >= 2 && sizes.iter().all(|&s| s > 0), "Mlp: widths must be > 0");
        assert_eq!(acts.len(), sizes.len() - 1, "Mlp: one activation per layer");
        Self { sizes: sizes.to_vec(), acts: acts.to_vec() }
    }
    /// Hidden layers `hidden` with activation `hidden_act`, then a linear output layer followed
    /// by `out_act`.
    pub fn with_hidden(
        input: usize,
        hidden: &[usize],
        output: usize,
        hidden_act: Activation,
        out_act: Activation,
    ) -> Self {
        let sizes: Vec<usize> =
            std::iter::once(input).chain(hidden.iter().copied()).chain([output]).collect();
        let mut acts = vec![hidden_act; hidden.len()];
        acts.push(out_act);
        Self::new(&sizes, &acts)
    }
    /// Input width.
    pub fn input(&self) -> usize {
        self.sizes[0]
    }
    /// Output width.
    pub fn output(&self) -> usize {
        *self.sizes.last().expect("at least two sizes")
    }
    /// Layer widths, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }
    /// Activations, one per layer.
    pub fn activations(&self) -> &[Activation] {
        &self.acts
    }
    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.sizes.windows(2).map(|w| w[1] * (w[0] + 1)).sum()
    }
    /// Offsets of layer l's weights and bias in the parameter vector.
    fn offsets(&self, l: usize) -> (usize, usize) {
        let w: usize = self.sizes[..l + 1].windows(2).map(|w| w[1] * (w[0] + 1)).sum();
        (w, w + self.sizes[l + 1] * self.sizes[l])
    }

    /// Parameters drawn as PyTorch's `nn.Linear` does, U(−1/√fan_in, 1/√fan_in) for weights
    /// and biases, except the last layer's, drawn from U(−`last`, `last`) (DDPG's 3·10⁻³ keeps
    /// the first actions and values near zero).
    pub fn init(&self, rng: &mut gnc::rng::Rng, last: f32) -> Vec<f32> {
        let mut p = vec![0.0; self.n_params()];
        let nl = self.sizes.len() - 1;
        for l in 0..nl {
            let (wo, bo) = self.offsets(l);
            let end = bo + self.sizes[l + 1];
            let lim = if l + 1 == nl { last } else { 1.0 / (self.sizes[l] as f32).sqrt() };
            for v in &mut p[wo..end] {
                *v = rng.random_range(-lim..=lim);
            }
        }
        p
    }

    /// Forward pass of a batch: `x` is batch × input (row-major); the output is
    /// [`Tape::output`].
    ///
    /// # Panics
    /// `x` or `p` of the wrong length.
    pub fn forward(&self, p: &[f32], x: &[f32], batch: usize, tape: &mut Tape) {
        assert_eq!(p.len(), self.n_params(), "Mlp::forward: parameter count");
        assert_eq!(x.len(), batch * self.input(), "Mlp::forward: input size");
        let nl = self.sizes.len() - 1;
        tape.outs.resize_with(nl + 1, Vec::new);
        tape.batch = batch;
        tape.outs[0].clear();
        tape.outs[0].extend_from_slice(x);
        for l in 0..nl {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let (wo, bo) = self.offsets(l);
            let (prev, rest) = tape.outs.split_at_mut(l + 1);
            let out = &mut rest[0];
            out.resize(batch * n_out, 0.0);
            let bias = &p[bo..bo + n_out];
            for row in out.chunks_exact_mut(n_out) {
                row.copy_from_slice(bias);
            }
            // Z = A Wᵀ + 1 bᵀ
            gemm(1.0, Op::n(&prev[l], batch, n_in), Op::t(&p[wo..bo], n_out, n_in), 1.0, out);
            self.acts[l].apply(out);
        }
    }

    /// Backward pass of the last [`forward`](Self::forward): with `dy` = ∂L/∂output (batch ×
    /// output), adds ∂L/∂p into `grad` when given and writes ∂L/∂x (batch × input) into `dx`
    /// when given.
    ///
    /// # Panics
    /// Sizes that do not fit the tape.
    pub fn backward(
        &self,
        p: &[f32],
        tape: &mut Tape,
        dy: &[f32],
        mut grad: Option<&mut [f32]>,
        dx: Option<&mut [f32]>,
    ) {
        let nl = self.sizes.len() - 1;
        let batch = tape.batch;
        assert_eq!(dy.len(), batch * self.output(), "Mlp::backward: dy size");
        let Tape { outs, g, g_prev, .. } = tape;
        g.clear();
        g.extend_from_slice(dy);
        let need_dx = dx.is_some();
        for l in (0..nl).rev() {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let (wo, bo) = self.offsets(l);
            self.acts[l].backprop(&outs[l + 1], g);
            if let Some(gr) = grad.as_deref_mut() {
                // dW += Dᵀ A_{l−1}; db += Σ_rows D
                gemm(1.0, Op::t(g, batch, n_out), Op::n(&outs[l], batch, n_in), 1.0, &mut gr[wo..bo]);
                let db = &mut gr[bo..bo + n_out];
                for row in g.chunks_exact(n_out) {
                    db.iter_mut().zip(row).for_each(|(d, r)| *d += r);
                }
            }
            if l > 0 || need_dx {
                g_prev.resize(batch * n_in, 0.0);
                // G_{l−1} = D W
                gemm(1.0, Op::n(g, batch, n_out), Op::n(&p[wo..bo], n_out, n_in), 0.0, g_prev);
                std::mem::swap(g, g_prev);
            }
        }
        if let Some(dx) = dx {
            dx.copy_from_slice(&g[..batch * self.input()]);
        }
    }

    /// One input's output, without a tape (the policy at run time); `scratch` is reused.
    pub fn eval_one(&self, p: &[f32], x: &[f32], scratch: &mut (Vec<f32>, Vec<f32>), out: &mut [f32]) {
        let (a, b) = scratch;
        a.clear();
        a.extend_from_slice(x);
        for l in 0..self.sizes.len() - 1 {
            let (n_in, n_out) = (self.sizes[l], self.sizes[l + 1]);
            let (wo, bo) = self.offsets(l);
            b.clear();
            b.extend_from_slice(&p[bo..bo + n_out]);
            for (j, bj) in b.iter_mut().enumerate() {
                let w = &p[wo + j * n_in..wo + (j + 1) * n_in];
                *bj += w.iter().zip(a.iter()).map(|(w, x)| w * x).sum::<f32>();
            }
            self.acts[l].apply(b);
            std::mem::swap(a, b);
        }
        out.copy_from_slice(&a[..self.output()]);
    }
}

/// target ← (1 − τ)·target + τ·source (Polyak averaging of a target network).
pub fn soft_update(target: &mut [f32], source: &[f32], tau: f32) {
    target.iter_mut().zip(source).for_each(|(t, s)| *t += tau * (s - *t));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same network in f64, written independently (per sample, no matrices), for central
    /// differences without f32 round-off.
    fn forward64(m: &Mlp, p: &[f64], x: &[f64]) -> Vec<f64> {
        let mut a = x.to_vec();
        let mut off = 0;
        for l in 0..m.sizes.len() - 1 {
            let (n_in, n_out) = (m.sizes[l], m.sizes[l + 1]);
            let w = &p[off..off + n_in * n_out];
            let b = &p[off + n_in * n_out..off + n_in * n_out + n_out];
            off += n_out * (n_in + 1);
            a = (0..n_out)
                .map(|j| {
                    let z = b[j] + (0..n_in).map(|i| w[j * n_in + i] * a[i]).sum::<f64>();
                    match m.acts[l] {
                        Activation::Identity => z,
                        Activation::Relu => z.max(0.0),
                        Activation::Tanh => z.tanh(),
                        Activation::Sigmoid => 1.0 / (1.0 + (-z).exp()),
                    }
                })
                .collect();
        }
        a
    }

    fn check(acts: &[Activation]) {
        let m = Mlp::new(&[5, 7, 6, 3], acts);
        let mut rng = gnc::rng::stream(3, "nn.test");
        let p = m.init(&mut rng, 0.5);
        let batch = 4;
        let x: Vec<f32> = (0..batch * 5).map(|_| rng.random_range(-1.0..1.0)).collect();
        let c: Vec<f32> = (0..batch * 3).map(|_| rng.random_range(-1.0..1.0)).collect();
        // L = Σ c ⊙ y, so ∂L/∂y = c.
        let mut tape = Tape::default();
        m.forward(&p, &x, batch, &mut tape);
        let mut grad = vec![0.0; p.len()];
        let mut dx = vec![0.0; x.len()];
        m.backward(&p, &mut tape, &c, Some(&mut grad), Some(&mut dx));
        let p64: Vec<f64> = p.iter().map(|&v| f64::from(v)).collect();
        let x64: Vec<f64> = x.iter().map(|&v| f64::from(v)).collect();
        let loss = |p: &[f64], x: &[f64]| -> f64 {
            (0..batch)
                .map(|b| {
                    let y = forward64(&m, p, &x[b * 5..b * 5 + 5]);
                    y.iter().zip(&c[b * 3..b * 3 + 3]).map(|(y, c)| y * f64::from(*c)).sum::<f64>()
                })
                .sum()
        };
        let h = 1e-6;
        let scale = grad.iter().map(|g| g.abs()).fold(0.0f32, f32::max);
        for i in 0..p.len() {
            let (mut a, mut b) = (p64.clone(), p64.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (loss(&a, &x64) - loss(&b, &x64)) / (2.0 * h);
            // f32 products of O(1) terms: relative error ~1e-6 of the largest gradient.
            assert!(
                (f64::from(grad[i]) - fd).abs() <= 1e-4 * f64::from(scale).max(1.0),
                "param {i}: {} vs {fd}",
                grad[i]
            );
        }
        for i in 0..x.len() {
            let (mut a, mut b) = (x64.clone(), x64.clone());
            a[i] += h;
            b[i] -= h;
            let fd = (loss(&p64, &a) - loss(&p64, &b)) / (2.0 * h);
            assert!((f64::from(dx[i]) - fd).abs() <= 1e-4, "input {i}: {} vs {fd}", dx[i]);
        }
        // eval_one agrees with the batch forward.
        let mut out = [0.0f32; 3];
        let mut s = Default::default();
        m.eval_one(&p, &x[5..10], &mut s, &mut out);
        for (o, t) in out.iter().zip(&tape.outs.last().unwrap()[3..6]) {
            assert!((o - t).abs() < 1e-5);
        }
    }

    #[test]
    fn gradients_match_central_differences() {
        use Activation::*;
        check(&[Tanh, Sigmoid, Identity]);
        check(&[Relu, Relu, Tanh]);
        check(&[Sigmoid, Tanh, Sigmoid]);
    }

    #[test]
    fn soft_update_is_polyak_averaging() {
        let mut t = vec![1.0, 2.0];
        soft_update(&mut t, &[3.0, 0.0], 0.25);
        assert_eq!(t, vec![1.5, 1.5]);
    }
}
