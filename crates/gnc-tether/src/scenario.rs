//! The `tether-estimation` scenario: the multibody truth under a reel-rate profile, the three
//! sensors of seed §3 at their own rates, and a Kalman filter (the augmented-noise CKF by
//! default) on the 3D rigid model with the GPS error states; CSV logs of truth, estimate,
//! error and ±3σ, NIS per sensor, and SVG plots.
//!
//! The loop is the closed-loop harness [`gnc::sim::harness::simulate`] wiring
//! [`MultibodyPlant`], the sensors [`TensionSensor`], [`ReelRateSensor`], [`GpsSensor`] (sensor
//! numbers 0, 1, 2; each draws from `gnc::rng::stream(seed, name)`) and [`TetherEstimator`].
//! The controller is open loop: it samples the [`ReelProfile`] at the tension sensor's period
//! and the plant holds that reel rate in between. The log (`estimate.csv`) is written at the
//! same period, after the measurements of that instant; `innovations.csv` has one row per
//! measurement (sensor number, NIS, 1 if applied); `tension.csv` one row per tension sample.
//! The summary's counts include the harness's counters (`measurements_rejected`, also as
//! `rejected_measurements`, `measurements_dropped`, `controller_fallbacks`, `controller_calls`)
//! and the plant's (bead insertions/removals, slack events, integrator steps).
//!
//! ```toml
//! name = "tether-estimation"
//! seed = 1
//! [tether-estimation]
//! duration_orbits = 1.0
//! reel = { kind = "constant_rate", rate_m_s = -2.0 }
//! ```

use crate::harness::{MultibodyPlant, PLANT_SIGNALS, TetherEstimator, nu_dot, signal, to_nondim};
use crate::multibody::{InitialState, Multibody, MultibodySettings, ReelCommand, ReelMode};
use crate::params::TetherParams;
use crate::rigid::LengthInput;
use crate::sensors::{GpsSensor, GpsSettings, ReelRateSensor, TensionSensor, WhiteSensorSettings};
use gnc::config::{InvalidField, check};
use gnc::estimate::{Ckf, CkfAdditive, Ekf, Filter, SrCkf, Ukf, UkfSettings, nees};
use gnc::plot::{LinePlot, Series};
use gnc::rng::{Rng, normal, stream};
use gnc::sim::harness::{
    Actuator, ComputeDelay, Controller, Estimator, Fault, Plant, Sensor, SimError, SimSettings,
    UpdateOutcome, simulate,
};
use gnc::sim::output::{OutputSet, RunSummary, TimeSeries};
use nalgebra::{SMatrix, SVector, Vector3};
use serde::Deserialize;

/// The deployer's reel-rate profile (the truth plant runs in reel-rate mode).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReelProfile {
    /// l̇₀ = constant (m/s; negative retrieves).
    ConstantRate {
        /// Reel rate (m/s).
        rate_m_s: f64,
    },
    /// Nominal exponential retrieval l(t) = l₀ e^{−c n t}: l̇₀ = −c n l(t).
    Exponential {
        /// c (per rad of orbit, > 0 retrieves).
        rate_per_rad: f64,
    },
}

impl ReelProfile {
    /// (l̇, l̈) of the nominal profile at time t (s), from initial length `l0` (m).
    fn at(&self, t: f64, l0: f64, n: f64) -> (f64, f64) {
        match *self {
            Self::ConstantRate { rate_m_s } => (rate_m_s, 0.0),
            Self::Exponential { rate_per_rad } => {
                let l = l0 * (-rate_per_rad * n * t).exp();
                (-rate_per_rad * n * l, (rate_per_rad * n).powi(2) * l)
            }
        }
    }
}

/// Which filter estimates the state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FilterKind {
    /// Augmented-noise CKF (seed eqs 38–51; default).
    #[default]
    Ckf,
    /// Additive-noise CKF.
    CkfAdditive,
    /// Square-root CKF.
    Srckf,
    /// Scaled UKF (α = 1, β = 2, κ = 0).
    Ukf,
    /// EKF with AD Jacobians.
    Ekf,
}

/// Filter tuning: process noise and initial uncertainty.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FilterSettings {
    /// Filter type (default `ckf`).
    pub kind: FilterKind,
    /// Spectral density of the white accelerations on θ'', φ'', Λ'' (nondimensional, default 1e-5).
    pub q_accel: f64,
    /// Model-error σ added to the tension sensor's σ in the filter (N per axis, default 0.3):
    /// the rigid model's tension differs from the multibody's (third-order gravity, tether
    /// oscillations), seed §3.1.
    pub tension_model_sigma_n: f64,
    /// Initial σ of θ and φ (rad, default 0.03).
    pub sigma0_angle_rad: f64,
    /// Initial σ of θ' and φ' (rad per rad of orbit, default 0.01).
    pub sigma0_angle_rate: f64,
    /// Initial σ of the length (m, default 100).
    pub sigma0_length_m: f64,
    /// Initial σ of the length rate (m/s, default 0.1).
    pub sigma0_length_rate_m_s: f64,
}

impl Default for FilterSettings {
    fn default() -> Self {
        Self {
            kind: FilterKind::Ckf,
            q_accel: 1e-5,
            tension_model_sigma_n: 0.3,
            sigma0_angle_rad: 0.03,
            sigma0_angle_rate: 0.01,
            sigma0_length_m: 100.0,
            sigma0_length_rate_m_s: 0.1,
        }
    }
}

/// The initial libration of the truth.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InitialSettings {
    /// Length (m, default 20 000).
    pub length_m: f64,
    /// θ (rad, default 0.05).
    pub theta_rad: f64,
    /// φ (rad, default 0.02).
    pub phi_rad: f64,
}

impl Default for InitialSettings {
    fn default() -> Self {
        Self { length_m: 20e3, theta_rad: 0.05, phi_rad: 0.02 }
    }
}

/// The `[tether-estimation]` table. Every field has a default (the built-in scenario).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TetherEstimation {
    /// System and orbit (default: [`TetherParams::with_tether_mass`]).
    pub params: TetherParams,
    /// Multibody truth settings (must use `mode = "reel_rate"`).
    pub multibody: MultibodySettings,
    /// Reel profile (default constant −2 m/s: retrieval from 20 km to ≈ 9 km in one orbit).
    pub reel: ReelProfile,
    /// Initial condition.
    pub initial: InitialSettings,
    /// Simulated duration (orbits, default 1).
    pub duration_orbits: f64,
    /// Tension sensor (default 1 Hz, σ = 0.05 N per axis).
    pub tension: WhiteSensorSettings,
    /// Reel-rate sensor (default 1 Hz, σ = 0.005 m/s).
    pub reel_rate: WhiteSensorSettings,
    /// GPS receivers (defaults of [`GpsSettings`]).
    pub gps: GpsSettings,
    /// Filter.
    pub filter: FilterSettings,
    /// Make every n-th tension sample non-finite (a sensor glitch the filter must reject,
    /// injected as the harness's [`Fault::SensorNonFinite`] around that sample; default 0 = none).
    pub nan_every: u32,
}

impl Default for TetherEstimation {
    fn default() -> Self {
        Self {
            params: TetherParams::with_tether_mass(),
            multibody: MultibodySettings::default(),
            reel: ReelProfile::ConstantRate { rate_m_s: -2.0 },
            initial: InitialSettings::default(),
            duration_orbits: 1.0,
            tension: WhiteSensorSettings { rate_hz: 1.0, sigma: 0.05 },
            reel_rate: WhiteSensorSettings { rate_hz: 1.0, sigma: 0.005 },
            gps: GpsSettings::default(),
            filter: FilterSettings::default(),
            nan_every: 0,
        }
    }
}

/// The open-loop reel schedule as the harness's controller: at each sample it outputs the
/// profile's nominal reel rate l̇₀(t) (m/s), ignoring the estimate (no feedback); the plant
/// holds it until the next sample (zero-order hold).
struct ReelSchedule {
    profile: ReelProfile,
    l0: f64,
    n: f64,
    period: f64,
}

impl Controller for ReelSchedule {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.period
    }
    fn compute(&mut self, t: f64, _estimate: &[f64], u: &mut [f64]) -> Result<(), String> {
        u[0] = self.profile.at(t, self.l0, self.n).0;
        Ok(())
    }
}

/// The GPS sensor, recording after each sample the truth of the filter's GPS-error states
/// (t s, δ_sub − δ_mother m).
struct GpsTruth<'a> {
    gps: GpsSensor,
    errors: &'a mut Vec<(f64, Vector3<f64>)>,
}

impl Sensor for GpsTruth<'_> {
    fn name(&self) -> &str {
        self.gps.name()
    }
    fn ny(&self) -> usize {
        self.gps.ny()
    }
    fn sample_time(&self) -> f64 {
        self.gps.sample_time()
    }
    fn measure(&mut self, t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]) {
        self.gps.measure(t, plant, rng, y);
        self.errors.push((t, self.gps.relative_error()));
    }
}

/// The filter's (nondimensional) mean and covariance after the last operation at time `t` (s).
struct Posterior {
    t: f64,
    mean: SVector<f64, 9>,
    cov: SMatrix<f64, 9, 9>,
}

/// The tether estimator, recording its posterior at each operation time (for the NEES against
/// the truth) and each update's innovation row [t, sensor, NIS, applied].
struct Recorder<F> {
    inner: TetherEstimator<F>,
    posteriors: Vec<Posterior>,
    innovations: Vec<[f64; 4]>,
}

impl<F: Filter<9, 3>> Recorder<F> {
    fn snap(&mut self, t: f64) {
        let post = Posterior { t, mean: self.inner.filter.mean(), cov: self.inner.filter.covariance() };
        match self.posteriors.last_mut() {
            Some(last) if last.t == t => *last = post,
            _ => self.posteriors.push(post),
        }
    }
}

impl<F: Filter<9, 3>> Estimator for Recorder<F> {
    fn names(&self) -> Vec<String> {
        self.inner.names()
    }
    fn estimate(&self) -> &[f64] {
        self.inner.estimate()
    }
    fn std_dev(&self) -> Option<&[f64]> {
        self.inner.std_dev()
    }
    fn predict(&mut self, t: f64, u: &[f64]) -> Result<(), SimError> {
        self.inner.predict(t, u)?;
        self.snap(t);
        Ok(())
    }
    fn update(&mut self, t: f64, sensor: usize, y: &[f64]) -> Result<UpdateOutcome, SimError> {
        let outcome = self.inner.update(t, sensor, y)?;
        let applied = f64::from(u8::from(outcome == UpdateOutcome::Accepted));
        self.innovations.push([t, sensor as f64, self.inner.last_nis().unwrap_or(0.0), applied]);
        self.snap(t);
        Ok(outcome)
    }
}

/// The SI truth of the estimator's state [θ, θ̇, φ, φ̇, l, l̇, δ] from the plant's signals and the
/// GPS error `d` (m).
fn truth_si(signals: &[f64], d: &Vector3<f64>) -> SVector<f64, 9> {
    let mut x = SVector::<f64, 9>::zeros();
    x.fixed_rows_mut::<6>(0).copy_from_slice(&signals[signal::THETA..signal::THETA + 6]);
    x.fixed_rows_mut::<3>(6).copy_from(d);
    x
}

const STATES: [&str; 9] =
    ["theta", "theta_rate", "phi", "phi_rate", "length", "length_rate", "gps_dx", "gps_dy", "gps_dz"];

impl TetherEstimation {
    /// The scenario kind name.
    pub const KIND: &'static str = "tether-estimation";

    /// Check every field (keys relative to the `[tether-estimation]` table).
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        self.params.validate().map_err(|e| e.within("params"))?;
        self.multibody.validate().map_err(|e| e.within("multibody"))?;
        check(
            self.multibody.mode == ReelMode::ReelRate,
            "multibody.mode",
            format!("{:?}", self.multibody.mode),
            "reel_rate (the scenario commands a reel-rate profile)",
        )?;
        check(
            self.params.tether_density_kg_per_m > 0.0,
            "params.tether_density_kg_per_m",
            self.params.tether_density_kg_per_m,
            "a density > 0 (the multibody beads carry the tether's mass)",
        )?;
        match self.reel {
            ReelProfile::ConstantRate { rate_m_s } => {
                check(rate_m_s.is_finite(), "reel.rate_m_s", rate_m_s, "a finite rate")?
            }
            ReelProfile::Exponential { rate_per_rad } => {
                check(rate_per_rad.is_finite(), "reel.rate_per_rad", rate_per_rad, "a finite rate")?
            }
        }
        let i = &self.initial;
        check(i.length_m > 0.0 && i.length_m.is_finite(), "initial.length_m", i.length_m, "a length > 0")?;
        check(i.theta_rad.abs() < 1.2, "initial.theta_rad", i.theta_rad, "|θ| < 1.2 rad")?;
        check(i.phi_rad.abs() < 1.2, "initial.phi_rad", i.phi_rad, "|φ| < 1.2 rad")?;
        check(
            self.duration_orbits > 0.0 && self.duration_orbits <= 5.0,
            "duration_orbits",
            self.duration_orbits,
            "a number in (0, 5]",
        )?;
        // The profile must not reel in the whole tether.
        let n = self.params.mean_motion_rad_s();
        let t_end = self.duration_orbits * self.params.period_s();
        let l_end = match self.reel {
            ReelProfile::ConstantRate { rate_m_s } => i.length_m + rate_m_s * t_end,
            ReelProfile::Exponential { rate_per_rad } => i.length_m * (-rate_per_rad * n * t_end).exp(),
        };
        check(
            l_end > 2.0 * self.multibody.segment_length_m,
            "reel",
            format!("{l_end:.0} m at the end"),
            "a profile that keeps more than two segment lengths deployed",
        )?;
        self.tension.validate().map_err(|e| e.within("tension"))?;
        self.reel_rate.validate().map_err(|e| e.within("reel_rate"))?;
        self.gps.validate().map_err(|e| e.within("gps"))?;
        let f = &self.filter;
        let pos = |k: &str, v: f64| check(v > 0.0 && v.is_finite(), k, v, "a number > 0");
        check(f.q_accel >= 0.0 && f.q_accel.is_finite(), "filter.q_accel", f.q_accel, "a number >= 0")?;
        check(
            f.tension_model_sigma_n >= 0.0 && f.tension_model_sigma_n.is_finite(),
            "filter.tension_model_sigma_n",
            f.tension_model_sigma_n,
            "a number >= 0",
        )?;
        pos("filter.sigma0_angle_rad", f.sigma0_angle_rad)?;
        pos("filter.sigma0_angle_rate", f.sigma0_angle_rate)?;
        pos("filter.sigma0_length_m", f.sigma0_length_m)?;
        pos("filter.sigma0_length_rate_m_s", f.sigma0_length_rate_m_s)
    }

    /// Run the scenario (writes nothing to disk; the CLI commits the returned files).
    ///
    /// # Errors
    /// Invalid fields, or a plant or filter failure.
    pub fn run(
        &self,
        name: &str,
        seed: u64,
    ) -> Result<(RunSummary, OutputSet), Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let p = &self.params;
        let process =
            crate::harness::process_model(p, LengthInput::ReelAcceleration, self.filter.q_accel, &self.gps)?;
        match self.filter.kind {
            FilterKind::Ckf => self.run_with(name, seed, |x, p0| Ckf::new(process.clone(), 0.0, x, p0)),
            FilterKind::CkfAdditive => {
                self.run_with(name, seed, |x, p0| CkfAdditive::new(process.clone(), 0.0, x, p0))
            }
            FilterKind::Srckf => self.run_with(name, seed, |x, p0| SrCkf::new(process.clone(), 0.0, x, p0)),
            FilterKind::Ukf => self
                .run_with(name, seed, |x, p0| Ukf::new(process.clone(), UkfSettings::default(), 0.0, x, p0)),
            FilterKind::Ekf => self.run_with(name, seed, |x, p0| Ekf::new(process.clone(), 0.0, x, p0)),
        }
    }

    fn run_with<F: Filter<9, 3>>(
        &self,
        name: &str,
        seed: u64,
        make: impl FnOnce(SVector<f64, 9>, SMatrix<f64, 9, 9>) -> Result<F, gnc::estimate::EstimateError>,
    ) -> Result<(RunSummary, OutputSet), Box<dyn std::error::Error + Send + Sync>> {
        let p = &self.params;
        let n = p.mean_motion_rad_s();
        let lr = p.l_ref_m;
        let l0 = self.initial.length_m;
        let (ld0, _) = self.reel.at(0.0, l0, n);
        // Start at the libration quasi-equilibrium's rates (θ̇ = φ̇ = 0), length moving with the reel.
        let init = InitialState {
            nu: 0.0,
            theta: self.initial.theta_rad,
            theta_dot: 0.0,
            phi: self.initial.phi_rad,
            phi_dot: 0.0,
            length: l0,
            length_dot: ld0,
        };
        let mb = Multibody::new(p, &self.multibody, &init, ReelCommand::ReelRate(ld0))
            .map_err(|e| e.within("multibody"))?;
        let mut plant = MultibodyPlant::new(mb, ReelMode::ReelRate);
        let t_end = self.duration_orbits * p.period_s();
        // Initial estimate: truth + a draw from N(0, P0) for the libration and length states;
        // the GPS-error states start at their prior mean 0 (the truth is a draw from the
        // stationary prior of σ √(qτ), made by the GPS sensor at its first sample).
        let f = &self.filter;
        let nud0 = nu_dot(p, 0.0);
        let s_gps = if self.gps.tau_s.is_finite() {
            (self.gps.gm_psd_m2_s * self.gps.tau_s).sqrt() / lr
        } else {
            1e-3 / lr
        };
        let sig0 = SVector::<f64, 9>::from_column_slice(&[
            f.sigma0_angle_rad,
            f.sigma0_angle_rate,
            f.sigma0_angle_rad,
            f.sigma0_angle_rate,
            f.sigma0_length_m / lr,
            f.sigma0_length_rate_m_s / (lr * nud0),
            s_gps,
            s_gps,
            s_gps,
        ]);
        let p0 = SMatrix::<f64, 9, 9>::from_diagonal(&sig0.component_mul(&sig0));
        let mut rng = stream(seed, "filter.initial_error");
        let mut x_hat0 = to_nondim(p, 0.0, &truth_si(plant.state(), &Vector3::zeros()));
        for i in 0..6 {
            x_hat0[i] += sig0[i] * normal(&mut rng);
        }
        let tension_sigma = self.tension.sigma.hypot(self.filter.tension_model_sigma_n);
        let estimator = TetherEstimator::new(
            make(x_hat0, p0)?,
            p,
            ReelMode::ReelRate,
            tension_sigma,
            self.reel_rate.sigma,
            self.gps.white_sigma_m,
        )?;
        let mut recorder = Recorder { inner: estimator, posteriors: Vec::new(), innovations: Vec::new() };
        // The loop is logged (and the reel schedule sampled) at the tension sensor's period.
        let period = 1.0 / self.tension.rate_hz;
        let mut schedule = ReelSchedule { profile: self.reel, l0, n, period };
        let mut faults = Vec::new();
        if self.nan_every > 0 {
            // Every n-th tension sample (k = n−1, 2n−1, … from t = 0) reads NaN.
            let every = u64::from(self.nan_every);
            let mut k = every - 1;
            while k as f64 * period <= t_end {
                let tk = k as f64 * period;
                faults.push(Fault::SensorNonFinite {
                    sensor: 0,
                    from: tk - 0.5 * period,
                    to: tk + 0.5 * period,
                });
                k += every;
            }
        }
        let settings = SimSettings {
            t_end,
            log_period: period,
            delay: ComputeDelay::None,
            seed,
            u0: vec![ld0],
            actuator: Actuator::default(),
            faults,
        };
        let mut gps_errors = Vec::new();
        let res = {
            let mut sensors: Vec<Box<dyn Sensor + '_>> = vec![
                Box::new(TensionSensor::new(&self.tension).map_err(|e| e.within("tension"))?),
                Box::new(ReelRateSensor::new(&self.reel_rate).map_err(|e| e.within("reel_rate"))?),
                Box::new(GpsTruth { gps: GpsSensor::new(self.gps)?, errors: &mut gps_errors }),
            ];
            simulate(&mut plant, &mut sensors, &mut recorder, &mut schedule, &settings)?
        };
        // Logs: truth from the plant's log and the GPS sensor, estimate and covariance from the
        // filter's record, both at the harness's log times.
        let mut cols = vec!["t_s".to_string(), "nu_rad".to_string()];
        for s in STATES {
            for suffix in ["true", "est", "err", "3sigma"] {
                cols.push(format!("{s}_{suffix}"));
            }
        }
        cols.push("nees".into());
        let mut log = TimeSeries::new(cols);
        let (mut nees_sum, mut rows, mut in3) = (0.0, 0u64, 0u64);
        let names = res.log.names();
        let first_signal =
            names.iter().position(|c| c == PLANT_SIGNALS[0]).ok_or("plant signals not logged")?;
        let (mut jg, mut jp) = (0usize, 0usize);
        let mut row = Vec::with_capacity(log.names().len());
        for i in 0..res.log.len() {
            let r = res.log.row(i);
            let t = r[0];
            let signals = &r[first_signal..first_signal + PLANT_SIGNALS.len()];
            let nu = signals[signal::NU];
            let nud = nu_dot(p, nu);
            let tol = 1e-9 * t.abs().max(1.0);
            while jg + 1 < gps_errors.len() && gps_errors[jg + 1].0 <= t + tol {
                jg += 1;
            }
            let d = gps_errors.get(jg).filter(|e| e.0 <= t + tol).map_or(Vector3::zeros(), |e| e.1);
            while jp + 1 < recorder.posteriors.len() && recorder.posteriors[jp + 1].t <= t + tol {
                jp += 1;
            }
            let post = recorder.posteriors.get(jp).ok_or("no estimate recorded")?;
            let xt = to_nondim(p, nu, &truth_si(signals, &d));
            let (xe, pc) = (&post.mean, &post.cov);
            let err = xe - xt;
            let ne = nees(&err, pc).unwrap_or(f64::NAN);
            row.clear();
            row.extend_from_slice(&[t, nu]);
            // Dimensional logging: lengths in m, length rate in m/s, GPS in m; rates per rad.
            for i in 0..9 {
                let scale = match i {
                    4 | 6 | 7 | 8 => lr,
                    5 => lr * nud,
                    _ => 1.0,
                };
                let sd = pc[(i, i)].max(0.0).sqrt();
                row.extend_from_slice(&[xt[i] * scale, xe[i] * scale, err[i] * scale, 3.0 * sd * scale]);
            }
            row.push(ne);
            log.push(&row);
            nees_sum += ne;
            rows += 1;
            if err[0].abs() <= 3.0 * pc[(0, 0)].sqrt() {
                in3 += 1;
            }
        }
        let mut innov = TimeSeries::new(["t_s", "sensor", "nis", "applied"]);
        for v in &recorder.innovations {
            innov.push(v);
        }
        // Tension: each sample against the truth logged at the same time.
        let mut tension_log = TimeSeries::new(["t_s", "tension_true_n", "tension_measured_n", "beads"]);
        let meas = &res.measurements[0];
        let mut jl = 0usize;
        for i in 0..meas.len() {
            let m = meas.row(i);
            let tol = 1e-9 * m[0].abs().max(1.0);
            while jl + 1 < res.log.len() && res.log.row(jl + 1)[0] <= m[0] + tol {
                jl += 1;
            }
            let s = &res.log.row(jl)[first_signal..first_signal + PLANT_SIGNALS.len()];
            let tv = Vector3::from_column_slice(&s[signal::TENSION_X..signal::TENSION_X + 3]);
            let measured = Vector3::new(m[1], m[2], m[3]);
            tension_log.push(&[m[0], tv.norm(), measured.norm(), s[signal::BEADS]]);
        }
        let mb = &plant.model;
        // Summary.
        let col = |s: &str| log.column(s).unwrap_or_default();
        let rms = |s: &str| {
            let v = col(s);
            (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
        };
        let mut summary =
            RunSummary { scenario: name.into(), kind: Self::KIND.into(), seed, ..Default::default() };
        let m = &mut summary.metrics;
        m.insert("rms_theta_err_rad".into(), rms("theta_err"));
        m.insert("rms_phi_err_rad".into(), rms("phi_err"));
        m.insert("rms_length_err_m".into(), rms("length_err"));
        m.insert("rms_length_rate_err_m_s".into(), rms("length_rate_err"));
        m.insert("final_theta_err_rad".into(), col("theta_err").last().copied().unwrap_or(f64::NAN));
        m.insert("final_length_err_m".into(), col("length_err").last().copied().unwrap_or(f64::NAN));
        m.insert("mean_nees".into(), nees_sum / rows.max(1) as f64);
        m.insert("nees_dof".into(), 9.0);
        m.insert("theta_within_3sigma_fraction".into(), in3 as f64 / rows.max(1) as f64);
        m.insert("final_length_m".into(), mb.libration().2);
        let c = &mut summary.counts;
        let mc = mb.counts();
        // The harness's counters (controller_calls, controller_fallbacks, measurements_dropped,
        // measurements_rejected), the latter also under its earlier name.
        c.extend(res.counts.iter().map(|(k, v)| (k.clone(), *v)));
        c.insert("rejected_measurements".into(), res.counts["measurements_rejected"]);
        c.insert("tension_updates".into(), res.measurements[0].len() as u64);
        c.insert("reel_rate_updates".into(), res.measurements[1].len() as u64);
        c.insert("gps_updates".into(), res.measurements[2].len() as u64);
        c.insert("bead_insertions".into(), mc.insertions);
        c.insert("bead_removals".into(), mc.removals);
        c.insert("slack_events".into(), mc.slack_events);
        c.insert("plant_steps_accepted".into(), mb.stats().accepted as u64);
        c.insert("plant_steps_rejected".into(), mb.stats().rejected as u64);
        let mut out = OutputSet::new();
        out.add("estimate.csv", log.to_csv());
        out.add("innovations.csv", innov.to_csv());
        out.add("tension.csv", tension_log.to_csv());
        let t = col("t_s");
        let pair = |title: &str, unit: &str, s: &str| {
            LinePlot::new(title, "t (s)", unit)
                .series(Series::new("truth", t.clone(), col(&format!("{s}_true"))))
                .series(Series::new("estimate", t.clone(), col(&format!("{s}_est"))).dashed())
                .to_svg(720, 360)
        };
        let band = |title: &str, unit: &str, s: &str| {
            let sig = col(&format!("{s}_3sigma"));
            let neg: Vec<f64> = sig.iter().map(|v| -v).collect();
            LinePlot::new(title, "t (s)", unit)
                .series(Series::new("error", t.clone(), col(&format!("{s}_err"))))
                .series(Series::new("+3σ", t.clone(), sig).dashed().color(1))
                .series(Series::new("−3σ", t.clone(), neg).dashed().color(1))
                .to_svg(720, 360)
        };
        out.add("theta.svg", pair("In-plane libration θ", "rad", "theta")?);
        out.add("phi.svg", pair("Out-of-plane libration φ", "rad", "phi")?);
        out.add("length.svg", pair("Tether length l", "m", "length")?);
        out.add("theta_error.svg", band("θ error and ±3σ", "rad", "theta")?);
        out.add("phi_error.svg", band("φ error and ±3σ", "rad", "phi")?);
        out.add("length_error.svg", band("Length error and ±3σ", "m", "length")?);
        out.add("length_rate_error.svg", band("Length-rate error and ±3σ", "m/s", "length_rate")?);
        out.add(
            "tension.svg",
            LinePlot::new("Deployer tension", "t (s)", "N")
                .series(Series::new(
                    "measured",
                    tension_log.column("t_s").unwrap_or_default(),
                    tension_log.column("tension_measured_n").unwrap_or_default(),
                ))
                .series(Series::new(
                    "truth",
                    tension_log.column("t_s").unwrap_or_default(),
                    tension_log.column("tension_true_n").unwrap_or_default(),
                ))
                .to_svg(720, 360)?,
        );
        summary.files = out.names();
        Ok((summary, out))
    }
}
