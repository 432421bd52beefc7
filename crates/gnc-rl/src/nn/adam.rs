//! Adam (Kingma & Ba, 2015) over one flat parameter vector, with optional clipping of the
//! gradient's global 2-norm.

use serde::{Deserialize, Serialize};

/// Adam's state: first and second moment estimates and the step count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adam {
    /// Step size.
    pub lr: f32,
    /// Decay of the first moment.
    pub beta1: f32,
    /// Decay of the second moment.
    pub beta2: f32,
    /// Added to √v̂ (keeps the step finite where the gradient has been zero).
    pub eps: f32,
    /// Largest global 2-norm of a gradient; a larger one is scaled down to it (∞: no clipping).
    pub max_grad_norm: f32,
    pub(crate) m: Vec<f32>,
    pub(crate) v: Vec<f32>,
    pub(crate) t: u64,
}

impl Adam {
    /// Adam for `n` parameters with step size `lr` (β₁ 0.9, β₂ 0.999, ε 10⁻⁸ as the paper).
    pub fn new(n: usize, lr: f32, max_grad_norm: f32) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            max_grad_norm,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.t
    }

    /// One descent step on `p` along the gradient `g` (clipped first if its norm is too large).
    /// Returns the gradient's norm before clipping.
    ///
    /// # Panics
    /// Lengths that differ from the optimiser's.
    pub fn step(&mut self, p: &mut [f32], g: &[f32]) -> f32 {
        assert!(p.len() == self.m.len() && g.len() == self.m.len(), "Adam::step: length");
        let norm = g.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>().sqrt() as f32;
        let scale = if norm > self.max_grad_norm { self.max_grad_norm / norm } else { 1.0 };
        self.t += 1;
        let t = self.t as i32;
        let (b1, b2) = (self.beta1, self.beta2);
        // Bias corrections folded into the step size (the paper's efficient form).
        let a = self.lr * (1.0 - b2.powi(t)).sqrt() / (1.0 - b1.powi(t));
        for (((p, &g), m), v) in p.iter_mut().zip(g).zip(&mut self.m).zip(&mut self.v) {
            let g = g * scale;
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= a * *m / (v.sqrt() + self.eps);
        }
        norm
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_the_step_size() {
        // With m̂ = g and v̂ = g², the first step is −lr·sign(g) whatever |g| is.
        let mut a = Adam::new(3, 0.1, f32::INFINITY);
        let mut p = vec![0.0, 1.0, -1.0];
        a.step(&mut p, &[5.0, -0.01, 2.0]);
        for (x, w) in p.iter().zip([-0.1, 1.1, -1.1]) {
            // ε = 1e-8 against √v = 3e-4 at |g| = 0.01: a relative 3e-5 of the step.
            assert!((x - w).abs() < 1e-5, "{x} vs {w}");
        }
    }

    #[test]
    fn minimises_a_quadratic_and_clips() {
        let mut a = Adam::new(2, 0.05, 1.0);
        let mut p = vec![3.0, -2.0];
        for _ in 0..2000 {
            let g = [2.0 * (p[0] - 1.0), 20.0 * (p[1] + 0.5)];
            a.step(&mut p, &g);
        }
        assert!((p[0] - 1.0).abs() < 1e-3 && (p[1] + 0.5).abs() < 1e-3, "{p:?}");
        assert!(a.step(&mut p, &[30.0, 40.0]) == 50.0);
    }
}
