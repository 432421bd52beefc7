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
//! Each sensor is a block of the closed-loop harness ([`gnc::sim::harness::Sensor`]) reading the
//! signals of [`MultibodyPlant`](crate::harness::MultibodyPlant); the harness samples it at its own rate and hands it the
//! random stream `gnc::rng::stream(seed, sensor.name())`, so runs are reproducible and the
//! sensors' noises independent.

use crate::harness::signal;
use gnc::config::{InvalidField, check};
use gnc::rng::{Rng, normal};
use gnc::sim::harness::Sensor;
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

/// The deployer tension vector (N, orbital frame) plus white noise σ per axis (seed eq 35),
/// read from the [`MultibodyPlant`](crate::harness::MultibodyPlant) signals `tension_{x,y,z}_n`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TensionSensor {
    /// Noise σ per axis (N).
    pub sigma_n: f64,
    /// Sample time (s).
    pub sample_time_s: f64,
}

impl TensionSensor {
    /// The sensor of these settings (σ in N).
    ///
    /// # Errors
    /// Invalid settings (keys `rate_hz`, `sigma`).
    pub fn new(s: &WhiteSensorSettings) -> Result<Self, InvalidField> {
        s.validate()?;
        Ok(Self { sigma_n: s.sigma, sample_time_s: 1.0 / s.rate_hz })
    }
}

impl Sensor for TensionSensor {
    fn name(&self) -> &str {
        "tension"
    }
    fn ny(&self) -> usize {
        3
    }
    fn sample_time(&self) -> f64 {
        self.sample_time_s
    }
    fn measure(&mut self, _t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]) {
        for (j, yj) in y.iter_mut().enumerate().take(3) {
            *yj = plant[signal::TENSION_X + j] + self.sigma_n * normal(rng);
        }
    }
}

/// The reel rate (m/s) plus white noise (seed eq 36), read from the [`MultibodyPlant`](crate::harness::MultibodyPlant) signal
/// `reel_rate_m_s`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReelRateSensor {
    /// Noise σ (m/s).
    pub sigma_m_s: f64,
    /// Sample time (s).
    pub sample_time_s: f64,
}

impl ReelRateSensor {
    /// The sensor of these settings (σ in m/s).
    ///
    /// # Errors
    /// Invalid settings (keys `rate_hz`, `sigma`).
    pub fn new(s: &WhiteSensorSettings) -> Result<Self, InvalidField> {
        s.validate()?;
        Ok(Self { sigma_m_s: s.sigma, sample_time_s: 1.0 / s.rate_hz })
    }
}

impl Sensor for ReelRateSensor {
    fn name(&self) -> &str {
        "reel_rate"
    }
    fn ny(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.sample_time_s
    }
    fn measure(&mut self, _t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]) {
        y[0] = plant[signal::REEL_RATE] + self.sigma_m_s * normal(rng);
    }
}

/// GPS of both bodies with Gauss–Markov errors (seed eq 37), reported as the relative position
/// subsatellite − mother (m, orbital frame), read from the [`MultibodyPlant`](crate::harness::MultibodyPlant) signals
/// `rel_{x,y,z}_m`.
///
/// The receivers' correlated errors start from their stationary distribution (zero for a
/// random walk) at the first sample and are propagated exactly between samples
/// ([`GpsSettings::gm_step`]).
#[derive(Clone, Debug, PartialEq)]
pub struct GpsSensor {
    settings: GpsSettings,
    delta: [Vector3<f64>; 2],
    last: Option<f64>,
}

impl GpsSensor {
    /// A sensor with these settings.
    ///
    /// # Errors
    /// Invalid settings (keys `gps.*`).
    pub fn new(settings: GpsSettings) -> Result<Self, InvalidField> {
        settings.validate().map_err(|e| e.within("gps"))?;
        Ok(Self { settings, delta: [Vector3::zeros(); 2], last: None })
    }

    /// The current relative correlated error δ_sub − δ_mother (m, zero before the first
    /// sample): the truth of the estimator's GPS-error states.
    pub fn relative_error(&self) -> Vector3<f64> {
        self.delta[1] - self.delta[0]
    }
}

impl Sensor for GpsSensor {
    fn name(&self) -> &str {
        "gps"
    }
    fn ny(&self) -> usize {
        3
    }
    fn sample_time(&self) -> f64 {
        1.0 / self.settings.rate_hz
    }
    fn measure(&mut self, t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]) {
        let mut draw = |s: f64| Vector3::new(normal(rng), normal(rng), normal(rng)) * s;
        match self.last {
            None => {
                let s0 = if self.settings.tau_s.is_finite() {
                    (0.5 * self.settings.gm_psd_m2_s * self.settings.tau_s).sqrt()
                } else {
                    0.0
                };
                self.delta = [draw(s0), draw(s0)];
            }
            Some(t0) => {
                let (a, var) = self.settings.gm_step(t - t0);
                let sd = var.sqrt();
                for d in &mut self.delta {
                    *d = *d * a + draw(sd);
                }
            }
        }
        self.last = Some(t);
        let ws = self.settings.white_sigma_m;
        let e = self.delta[1] - self.delta[0] + draw(ws) - draw(ws);
        for (j, yj) in y.iter_mut().enumerate().take(3) {
            *yj = plant[signal::RELATIVE_X + j] + e[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::PLANT_SIGNALS;
    use gnc::rng::stream;

    fn mean_var(v: &[f64]) -> (f64, f64) {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (m, v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64)
    }

    #[test]
    fn gps_errors_have_the_stationary_and_white_variances() {
        // τ equal to the sample time: successive correlated errors correlate by e⁻¹ only.
        let g = GpsSettings { rate_hz: 0.2, white_sigma_m: 1.0, gm_psd_m2_s: 0.02, tau_s: 5.0 };
        let mut s = GpsSensor::new(g).unwrap();
        let mut plant = vec![0.0; PLANT_SIGNALS.len()];
        plant[signal::RELATIVE_X..signal::RELATIVE_X + 3].copy_from_slice(&[10.0, -20.0, 30.0]);
        let mut rng = stream(3, s.name());
        let (mut d, mut w) = (Vec::new(), Vec::new());
        let mut y = [0.0; 3];
        for k in 0..20_000 {
            s.measure(k as f64 * s.sample_time(), &plant, &mut rng, &mut y);
            let e = s.relative_error();
            for j in 0..3 {
                d.push(e[j]);
                w.push(y[j] - plant[signal::RELATIVE_X + j] - e[j]);
            }
        }
        // 60 000 components: the sample variances are within ~1 % (1σ) of qτ (two receivers of
        // qτ/2 each) and 2σ_w²; the white mean within 0.006 m (1σ).
        let (md, vd) = mean_var(&d);
        let (mw, vw) = mean_var(&w);
        assert!((vd / (0.02 * 5.0) - 1.0).abs() < 0.05, "correlated variance {vd}");
        assert!(md.abs() < 0.02, "correlated mean {md}");
        assert!((vw / 2.0 - 1.0).abs() < 0.05, "white variance {vw}");
        assert!(mw.abs() < 0.05, "white mean {mw}");
    }

    #[test]
    fn white_sensors_read_their_signals_with_their_noise() {
        let mut t = TensionSensor::new(&WhiteSensorSettings { rate_hz: 2.0, sigma: 0.1 }).unwrap();
        let mut r = ReelRateSensor::new(&WhiteSensorSettings { rate_hz: 1.0, sigma: 0.01 }).unwrap();
        assert_eq!((t.sample_time(), r.sample_time()), (0.5, 1.0));
        assert!(TensionSensor::new(&WhiteSensorSettings { rate_hz: 0.0, sigma: 0.1 }).is_err());
        let mut plant = vec![0.0; PLANT_SIGNALS.len()];
        plant[signal::TENSION_X..signal::TENSION_X + 3].copy_from_slice(&[1.0, 2.0, 3.0]);
        plant[signal::REEL_RATE] = -2.0;
        let (mut rt, mut rr) = (stream(1, t.name()), stream(1, r.name()));
        let (mut et, mut er) = (Vec::new(), Vec::new());
        let (mut yt, mut yr) = ([0.0; 3], [0.0; 1]);
        for _ in 0..10_000 {
            t.measure(0.0, &plant, &mut rt, &mut yt);
            r.measure(0.0, &plant, &mut rr, &mut yr);
            et.extend((0..3).map(|j| (yt[j] - plant[signal::TENSION_X + j]) / 0.1));
            er.push((yr[0] + 2.0) / 0.01);
        }
        // Normalised errors: mean 0 (σ 0.006 and 0.01), variance 1 (σ ≈ 0.008 and 0.014).
        for (name, e) in [("tension", &et), ("reel rate", &er)] {
            let (m, v) = mean_var(e);
            assert!(m.abs() < 0.05 && (v - 1.0).abs() < 0.07, "{name}: mean {m}, variance {v}");
        }
    }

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
