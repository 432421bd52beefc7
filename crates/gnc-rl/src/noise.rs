//! Exploration noise for continuous actions: the Ornstein–Uhlenbeck process of DDPG and
//! independent Gaussian noise (TD3's choice).

use gnc::rng::{Rng, normal};
use serde::{Deserialize, Serialize};

/// Exploration noise, added to the policy's action in the normalised action box [−1, 1]ⁿ.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum NoiseKind {
    /// dX = −θX dt + σ dW, sampled exactly on a grid of `dt`: temporally correlated, with
    /// stationary mean 0 and variance σ²/(2θ) ([`OrnsteinUhlenbeck`]).
    OrnsteinUhlenbeck {
        /// Mean reversion rate, 1/time.
        theta: f64,
        /// Diffusion, 1/√time.
        sigma: f64,
        /// Step, time (1 = one control step).
        dt: f64,
    },
    /// Independent N(0, σ²) per component and step.
    Gaussian {
        /// Standard deviation.
        sigma: f64,
    },
}

/// An Ornstein–Uhlenbeck process per action component, stepped exactly:
/// X_{k+1} = μ + (X_k − μ)e^{−θ dt} + σ√((1 − e^{−2θ dt})/(2θ)) ξ, ξ ~ N(0, 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrnsteinUhlenbeck {
    mu: f64,
    theta: f64,
    sigma: f64,
    dt: f64,
    x: Vec<f64>,
}

impl OrnsteinUhlenbeck {
    /// `n` components started at the mean `mu`.
    pub fn new(n: usize, mu: f64, theta: f64, sigma: f64, dt: f64) -> Self {
        Self { mu, theta, sigma, dt, x: vec![mu; n] }
    }
    /// Back to the mean (at an episode start).
    pub fn reset(&mut self) {
        self.x.iter_mut().for_each(|x| *x = self.mu);
    }
    /// The next sample.
    pub fn sample(&mut self, rng: &mut Rng) -> &[f64] {
        let decay = (-self.theta * self.dt).exp();
        let sd = self.sigma * ((1.0 - decay * decay) / (2.0 * self.theta)).sqrt();
        for x in &mut self.x {
            *x = self.mu + (*x - self.mu) * decay + sd * normal(rng);
        }
        &self.x
    }
    /// Variance of the stationary distribution, σ²/(2θ).
    pub fn stationary_variance(&self) -> f64 {
        self.sigma * self.sigma / (2.0 * self.theta)
    }
}

/// The noise of one run: the process state (OU) or nothing (Gaussian).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Noise {
    kind: NoiseKind,
    ou: Option<OrnsteinUhlenbeck>,
    buf: Vec<f64>,
}

impl Noise {
    /// Noise of `kind` for `n` action components.
    pub fn new(kind: NoiseKind, n: usize) -> Self {
        let ou = match kind {
            NoiseKind::OrnsteinUhlenbeck { theta, sigma, dt } => {
                Some(OrnsteinUhlenbeck::new(n, 0.0, theta, sigma, dt))
            }
            NoiseKind::Gaussian { .. } => None,
        };
        Self { kind, ou, buf: vec![0.0; n] }
    }
    /// The process state (OU: one value per component; Gaussian: none).
    pub fn state(&self) -> &[f64] {
        self.ou.as_ref().map_or(&[], |o| o.x.as_slice())
    }
    pub(crate) fn set_state(&mut self, x: &[f64]) {
        if let Some(ou) = &mut self.ou {
            ou.x.copy_from_slice(x);
        }
    }
    /// At an episode start.
    pub fn reset(&mut self) {
        if let Some(ou) = &mut self.ou {
            ou.reset();
        }
    }
    /// The next sample, one value per action component.
    pub fn sample(&mut self, rng: &mut Rng) -> &[f64] {
        match (&mut self.ou, self.kind) {
            (Some(ou), _) => ou.sample(rng),
            (None, NoiseKind::Gaussian { sigma }) => {
                self.buf.iter_mut().for_each(|b| *b = sigma * normal(rng));
                &self.buf
            }
            (None, NoiseKind::OrnsteinUhlenbeck { .. }) => unreachable!("OU noise has its process"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ou_has_the_stationary_mean_and_variance() {
        let mut ou = OrnsteinUhlenbeck::new(1, 0.5, 0.15, 0.3, 0.1);
        let mut rng = gnc::rng::stream(1, "ou.test");
        // Burn in 10 relaxation times, then average over 4·10⁵ samples (correlation time
        // 1/(θ dt) ≈ 67 samples, so ~6 000 effective samples: σ of the mean ≈ 0.6/77 ≈ 0.008).
        for _ in 0..700 {
            ou.sample(&mut rng);
        }
        let n = 400_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = ou.sample(&mut rng)[0];
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!((mean - 0.5).abs() < 0.04, "mean {mean}");
        assert!(
            (var / ou.stationary_variance() - 1.0).abs() < 0.08,
            "var {var} vs {}",
            ou.stationary_variance()
        );
    }

    #[test]
    fn ou_lag_one_autocorrelation_is_exp_minus_theta_dt() {
        let mut ou = OrnsteinUhlenbeck::new(1, 0.0, 1.0, 1.0, 0.5);
        let mut rng = gnc::rng::stream(2, "ou.test");
        let n = 200_000;
        let (mut prev, mut sxy, mut sxx) = (ou.sample(&mut rng)[0], 0.0, 0.0);
        for _ in 0..n {
            let x = ou.sample(&mut rng)[0];
            sxy += prev * x;
            sxx += prev * prev;
            prev = x;
        }
        let rho = sxy / sxx;
        assert!((rho - (-0.5f64).exp()).abs() < 0.01, "ρ {rho}");
    }
}
