//! Sensor models of seed §3, sampling the multibody truth ([`crate::multibody::Multibody`]).
//!
//! - Tension at the deployer (eq 35): the force of the first segment on the mother in the
//!   orbital frame, T (cosθ cosφ, sinθ cosφ, sinφ), plus white Gaussian noise (σ per axis).
//! - Reel rate (eq 36): l̇₀ at the deployer plus white Gaussian noise.
//! - GPS (eq 37): the positions of the mother and the subsatellite, each with a time-correlated
//!   error per axis, first-order Gauss–Markov δ̇ = −δ/τ + w (w white, spectral density q;
//!   τ = ∞ is a random walk), propagated exactly between samples
//!   (δ⁺ = e^{−Δt/τ} δ + N(0, qτ/2 (1 − e^{−2Δt/τ}))), plus white noise; the processed
//!   measurement is the relative position subsatellite − mother.
//!
//! Each sensor has its own sample rate and draws from its own stream
//! `gnc::rng::stream(seed, "sensor.<name>")`, so runs are reproducible and independent.

use crate::multibody::Multibody;
use gnc::config::{InvalidField, check};
use gnc::rng::{Rng, normal, stream};
use nalgebra::Vector3;
use serde::Deserialize;

/// A white-noise sensor: sample rate and noise standard deviation.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WhiteSensorSettings {
    /// Sample rate (Hz).
    pub rate_hz: f64,
    /// Noise standard deviation per component (sensor units: N for tension, m/s for reel rate).
    pub sigma: f64,
}

impl WhiteSensorSettings {
    /// Check the ranges.
    ///
    /// # Errors
    /// Rate not > 0 or σ not > 0.
    pub fn validate(&self) -> Result<(), InvalidField> {
        check(self.rate_hz > 0.0 && self.rate_hz.is_finite(), "rate_hz", self.rate_hz, "a rate > 0")?;
        check(self.sigma > 0.0 && self.sigma.is_finite(), "sigma", self.sigma, "a standard deviation > 0")
    }
}

/// GPS receiver settings (both receivers alike).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpsSettings {
    /// Sample rate (Hz, default 0.2).
    pub rate_hz: f64,
    /// White position noise σ per axis and receiver (m, default 1).
    pub white_sigma_m: f64,
    /// Spectral density q of the Gauss–Markov driving noise per axis (m²/s, default 0.01).
    pub gm_psd_m2_s: f64,
    /// Correlation time τ (s, default 600; `inf` for a random walk).
    pub tau_s: f64,
}

impl Default for GpsSettings {
    fn default() -> Self {
        Self { rate_hz: 0.2, white_sigma_m: 1.0, gm_psd_m2_s: 0.01, tau_s: 600.0 }
    }
}

impl GpsSettings {
    /// Check the ranges.
    ///
    /// # Errors
    /// A non-positive rate, σ or τ, or a negative density.
    pub fn validate(&self) -> Result<(), InvalidField> {
        check(self.rate_hz > 0.0 && self.rate_hz.is_finite(), "rate_hz", self.rate_hz, "a rate > 0")?;
        check(
            self.white_sigma_m > 0.0 && self.white_sigma_m.is_finite(),
            "white_sigma_m",
            self.white_sigma_m,
            "a standard deviation > 0",
        )?;
        check(
            self.gm_psd_m2_s >= 0.0 && self.gm_psd_m2_s.is_finite(),
            "gm_psd_m2_s",
            self.gm_psd_m2_s,
            "a density >= 0",
        )?;
        check(self.tau_s > 0.0, "tau_s", self.tau_s, "a time > 0 (inf for a random walk)")
    }

    /// The exact discrete Gauss–Markov step over `dt`: (decay e^{−Δt/τ}, driving variance).
    pub fn gm_step(&self, dt: f64) -> (f64, f64) {
        if self.tau_s.is_finite() {
            let a = (-dt / self.tau_s).exp();
            // 1 − a² by expm1: exact for τ ≫ Δt (the random-walk limit).
            (a, -0.5 * self.gm_psd_m2_s * self.tau_s * (-2.0 * dt / self.tau_s).exp_m1())
        } else {
            (1.0, self.gm_psd_m2_s * dt)
        }
    }
}

/// One sensor's sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// Tension vector at the deployer (N, orbital frame).
    Tension(Vector3<f64>),
    /// Reel rate (m/s).
    ReelRate(f64),
    /// Relative GPS position subsatellite − mother (m, orbital frame).
    Gps(Vector3<f64>),
}

/// A white-noise sensor's state: its rate, noise and random stream.
struct White {
    period: f64,
    sigma: f64,
    next: f64,
    rng: Rng,
}

impl White {
    fn new(s: &WhiteSensorSettings, seed: u64, name: &str) -> Self {
        Self { period: 1.0 / s.rate_hz, sigma: s.sigma, next: 0.0, rng: stream(seed, name) }
    }
}

/// The three sensors of seed §3 with their schedules.
pub struct Sensors {
    tension: White,
    reel: White,
    gps: GpsSettings,
    gps_next: f64,
    gps_last: f64,
    gps_rng: Rng,
    /// Gauss–Markov errors of the mother's and the subsatellite's receivers (m).
    delta: [Vector3<f64>; 2],
}

impl Sensors {
    /// Sensors sampling from t = 0 with the scenario `seed`.
    ///
    /// # Errors
    /// Invalid settings (keys `tension.*`, `reel_rate.*`, `gps.*`).
    pub fn new(
        tension: &WhiteSensorSettings,
        reel_rate: &WhiteSensorSettings,
        gps: &GpsSettings,
        seed: u64,
    ) -> Result<Self, InvalidField> {
        tension.validate().map_err(|e| e.within("tension"))?;
        reel_rate.validate().map_err(|e| e.within("reel_rate"))?;
        gps.validate().map_err(|e| e.within("gps"))?;
        let mut gps_rng = stream(seed, "sensor.gps");
        // Stationary initial errors (zero for a random walk).
        let s0 = if gps.tau_s.is_finite() { (0.5 * gps.gm_psd_m2_s * gps.tau_s).sqrt() } else { 0.0 };
        let mut draw = || Vector3::new(normal(&mut gps_rng), normal(&mut gps_rng), normal(&mut gps_rng)) * s0;
        let delta = [draw(), draw()];
        Ok(Self {
            tension: White::new(tension, seed, "sensor.tension"),
            reel: White::new(reel_rate, seed, "sensor.reel_rate"),
            gps: *gps,
            gps_next: 0.0,
            gps_last: 0.0,
            gps_rng,
            delta,
        })
    }

    /// The earliest time (s) at which some sensor is due.
    pub fn next_time(&self) -> f64 {
        self.tension.next.min(self.reel.next).min(self.gps_next)
    }

    /// The samples due at the plant's current time (call after advancing the plant to
    /// [`next_time`](Self::next_time)); each sensor then schedules its next sample.
    pub fn sample(&mut self, truth: &Multibody, reel_rate_m_s: f64) -> Vec<Sample> {
        let t = truth.time();
        let tol = 1e-9 * t.abs().max(1.0);
        let mut out = Vec::with_capacity(3);
        if self.tension.next <= t + tol {
            let s = self.tension.sigma;
            let r = &mut self.tension.rng;
            let w = Vector3::new(normal(r), normal(r), normal(r)) * s;
            out.push(Sample::Tension(truth.tension_vector() + w));
            self.tension.next += self.tension.period;
        }
        if self.reel.next <= t + tol {
            out.push(Sample::ReelRate(reel_rate_m_s + self.reel.sigma * normal(&mut self.reel.rng)));
            self.reel.next += self.reel.period;
        }
        if self.gps_next <= t + tol {
            let (a, var) = self.gps.gm_step(t - self.gps_last);
            let sd = var.sqrt();
            let r = &mut self.gps_rng;
            for d in &mut self.delta {
                *d = *d * a + Vector3::new(normal(r), normal(r), normal(r)) * sd;
            }
            let ws = self.gps.white_sigma_m;
            let wm = Vector3::new(normal(r), normal(r), normal(r)) * ws;
            let wsub = Vector3::new(normal(r), normal(r), normal(r)) * ws;
            let p = truth.positions();
            let rel = (p[p.len() - 1] + self.delta[1] + wsub) - (p[0] + self.delta[0] + wm);
            out.push(Sample::Gps(rel));
            self.gps_last = t;
            self.gps_next += 1.0 / self.gps.rate_hz;
        }
        out
    }

    /// The current relative GPS error δ_sub − δ_mother (m): the truth of the filter's δ states.
    pub fn gps_relative_error(&self) -> Vector3<f64> {
        self.delta[1] - self.delta[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_markov_step_is_exact_and_random_walk_is_its_limit() {
        let g = GpsSettings { tau_s: 100.0, gm_psd_m2_s: 0.02, ..Default::default() };
        let (a, v) = g.gm_step(10.0);
        assert!((a - (-0.1f64).exp()).abs() < 1e-15);
        // Stationary variance qτ/2 is preserved: a² σ² + v = σ².
        let s2 = 0.5 * 0.02 * 100.0;
        assert!((a * a * s2 + v - s2).abs() < 1e-14);
        let rw = GpsSettings { tau_s: f64::INFINITY, gm_psd_m2_s: 0.02, ..Default::default() };
        assert_eq!(rw.gm_step(10.0), (1.0, 0.2));
        let (_, v_long) = GpsSettings { tau_s: 1e12, gm_psd_m2_s: 0.02, ..Default::default() }.gm_step(10.0);
        assert!((v_long - 0.2).abs() < 1e-9);
        assert!(GpsSettings { tau_s: 0.0, ..Default::default() }.validate().is_err());
    }
}
