//! Adapters to the closed-loop harness [`gnc::sim::harness`]: the multibody truth as a
//! [`Plant`] and any [`Filter`] on the 9-state rigid + GPS-error model ([`GpsAugmented`]) as an
//! [`Estimator`]; the three sensors of seed §3 are the [`Sensor`](gnc::sim::harness::Sensor)s of
//! [`crate::sensors`]. A controller (e.g. the real-time MPC, or the open-loop reel schedule of
//! [`crate::scenario`]) closes the seed's Fig. 7 loop with `gnc::sim::harness::simulate`.
//!
//! Units at this boundary are SI (s, m, N, rad); the filter works nondimensionally inside.

use crate::estimation::{GpsAugmented, GpsRelative, ReelRate, TensionVector};
use crate::multibody::{Multibody, ReelCommand, ReelMode};
use crate::params::TetherParams;
use crate::rigid::{LengthInput, RigidTether};
use crate::sensors::GpsSettings;
use gnc::config::InvalidField;
use gnc::estimate::{EstimateError, Filter, ProcessModel, UpdateStatus};
use gnc::sim::harness::{Estimator, Plant, SimError, UpdateOutcome};
use nalgebra::{Matrix1, Matrix3, SMatrix, SVector, Vector1, Vector3};

/// Names of the signals [`MultibodyPlant`] exposes (its `state()`), in order; [`signal`] holds
/// the indices the sensors read.
pub const PLANT_SIGNALS: [&str; 18] = [
    "nu_rad",
    "theta_rad",
    "theta_rate_rad_s",
    "phi_rad",
    "phi_rate_rad_s",
    "length_m",
    "length_rate_m_s",
    "tension_x_n",
    "tension_y_n",
    "tension_z_n",
    "reel_rate_m_s",
    "rel_x_m",
    "rel_y_m",
    "rel_z_m",
    "mother_x_m",
    "mother_y_m",
    "mother_z_m",
    "beads",
];

/// Indices into [`PLANT_SIGNALS`] (the plant's `state()` slice).
pub mod signal {
    /// True anomaly ν (rad).
    pub const NU: usize = 0;
    /// First of θ, θ̇, φ, φ̇, l, l̇ (rad, rad/s, rad, rad/s, m, m/s), in that order.
    pub const THETA: usize = 1;
    /// First of the tension vector components `tension_{x,y,z}_n` (N, orbital frame).
    pub const TENSION_X: usize = 7;
    /// Reel rate l̇₀ at the deployer (m/s).
    pub const REEL_RATE: usize = 10;
    /// First of the relative position components subsatellite − mother `rel_{x,y,z}_m` (m).
    pub const RELATIVE_X: usize = 11;
    /// Number of beads of the multibody tether (a count, as f64).
    pub const BEADS: usize = 17;
}

/// The multibody tether as a harness plant with one input: the deployer command in the unit
/// of its [`ReelMode`] (N, m/s or m/s²).
pub struct MultibodyPlant {
    /// The truth model.
    pub model: Multibody,
    mode: ReelMode,
    exposed: Vec<f64>,
}

impl MultibodyPlant {
    /// Wrap a multibody model built in `mode`.
    pub fn new(model: Multibody, mode: ReelMode) -> Self {
        let mut p = Self { model, mode, exposed: vec![0.0; PLANT_SIGNALS.len()] };
        p.refresh();
        p
    }

    fn refresh(&mut self) {
        let m = &self.model;
        let (th, ph, l) = m.libration();
        let (thd, phd, ld) = m.libration_rates();
        let tv = m.tension_vector();
        let pos = m.positions();
        let rel = pos[pos.len() - 1] - pos[0];
        let v = [
            m.true_anomaly(),
            th,
            thd,
            ph,
            phd,
            l,
            ld,
            tv.x,
            tv.y,
            tv.z,
            m.reel_rate(),
            rel.x,
            rel.y,
            rel.z,
            pos[0].x,
            pos[0].y,
            pos[0].z,
            m.beads() as f64,
        ];
        self.exposed.copy_from_slice(&v);
    }
}

impl Plant for MultibodyPlant {
    fn state_names(&self) -> Vec<String> {
        PLANT_SIGNALS.iter().map(|s| (*s).to_string()).collect()
    }
    fn state(&self) -> &[f64] {
        &self.exposed
    }
    fn nu(&self) -> usize {
        1
    }
    fn advance(&mut self, _t0: f64, t1: f64, u: &[f64]) -> Result<(), SimError> {
        let cmd = match self.mode {
            ReelMode::Tension => ReelCommand::Tension(u[0].max(0.0)),
            ReelMode::ReelRate => ReelCommand::ReelRate(u[0]),
            ReelMode::ReelAcceleration => ReelCommand::ReelAcceleration(u[0]),
        };
        self.model.advance(t1, cmd).map_err(|e| SimError::Plant { t: t1, reason: e.to_string() })?;
        self.refresh();
        Ok(())
    }
}

/// True anomaly at time t (s) on the parameter set's orbit, from ν = 0 at t = 0 (Kepler's
/// equation by Newton's method; continuous across revolutions).
pub fn true_anomaly(p: &TetherParams, t: f64) -> f64 {
    let e = p.eccentricity;
    let m = p.mean_motion_rad_s() * t;
    if e == 0.0 {
        return m;
    }
    let mut ea = m;
    for _ in 0..50 {
        let d = (ea - e * ea.sin() - m) / (1.0 - e * ea.cos());
        ea -= d;
        if d.abs() < 1e-15 {
            break;
        }
    }
    let beta = e / (1.0 + (1.0 - e * e).sqrt());
    ea + 2.0 * (beta * ea.sin() / (1.0 - beta * ea.cos())).atan()
}

/// The nondimensional process model of the estimator: [`GpsAugmented`] with white
/// accelerations of density `q_accel` on θ'', φ'', Λ'' and the relative GPS error driven by
/// the two receivers' Gauss–Markov noise (density 2q/(L_ref² n)).
///
/// # Errors
/// Invalid parameters or a negative density.
pub fn process_model(
    params: &TetherParams,
    input: LengthInput,
    q_accel: f64,
    gps: &GpsSettings,
) -> Result<ProcessModel<GpsAugmented, 9, 3, 6>, Box<dyn std::error::Error + Send + Sync>> {
    let n = params.mean_motion_rad_s();
    let lr = params.l_ref_m;
    let rigid = RigidTether::new(params, input)?;
    let model = GpsAugmented { rigid, tau: gps.tau_s * n };
    let mut g = SMatrix::<f64, 9, 6>::zeros();
    for (i, row) in [1usize, 3, 5, 6, 7, 8].iter().enumerate() {
        g[(*row, i)] = 1.0;
    }
    let qg = 2.0 * gps.gm_psd_m2_s / (lr * lr * n);
    let psd = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::<f64, 6>::from_column_slice(&[
        q_accel, q_accel, q_accel, qg, qg, qg,
    ]));
    Ok(ProcessModel::new(model, g, psd)?)
}

/// Convert an SI estimator state [θ, θ̇, φ, φ̇, l, l̇, δx, δy, δz] (rad, rad/s, m, m/s, m) at true
/// anomaly ν to the filter's nondimensional state, and back ([`to_si`]).
pub fn to_nondim(p: &TetherParams, nu: f64, x: &SVector<f64, 9>) -> SVector<f64, 9> {
    let (lr, nud) = (p.l_ref_m, nu_dot(p, nu));
    SVector::<f64, 9>::from_fn(|i, _| match i {
        1 | 3 => x[i] / nud,
        4 | 6 | 7 | 8 => x[i] / lr,
        5 => x[i] / (lr * nud),
        _ => x[i],
    })
}

/// The inverse of [`to_nondim`].
pub fn to_si(p: &TetherParams, nu: f64, x: &SVector<f64, 9>) -> SVector<f64, 9> {
    let (lr, nud) = (p.l_ref_m, nu_dot(p, nu));
    SVector::<f64, 9>::from_fn(|i, _| match i {
        1 | 3 => x[i] * nud,
        4 | 6 | 7 | 8 => x[i] * lr,
        5 => x[i] * lr * nud,
        _ => x[i],
    })
}

/// The orbit's true-anomaly rate ν̇ = n_p (1 + e cos ν)² (rad/s) at true anomaly `nu` (rad).
pub fn nu_dot(p: &TetherParams, nu: f64) -> f64 {
    p.rate_scale_rad_s() * (1.0 + p.eccentricity * nu.cos()).powi(2)
}

/// Any [`Filter`] on [`GpsAugmented`] as a harness estimator. Sensor numbers: 0 tension vector
/// (N), 1 reel rate (m/s), 2 GPS relative position (m) — the order of the sensors slice.
/// The estimate is reported in SI: [θ, θ̇, φ, φ̇, l, l̇, δx, δy, δz].
pub struct TetherEstimator<F> {
    /// The filter (nondimensional).
    pub filter: F,
    params: TetherParams,
    mode: ReelMode,
    tension_model: TensionVector,
    r_tension: Matrix3<f64>,
    sigma_reel_m_s: f64,
    r_gps: Matrix3<f64>,
    u: Vector3<f64>,
    est: Vec<f64>,
    sd: Vec<f64>,
    last_nis: Option<f64>,
}

impl<F: Filter<9, 3>> TetherEstimator<F> {
    /// Wrap `filter` (built on [`process_model`] with the input matching `mode`: tension for
    /// [`ReelMode::Tension`], reel acceleration otherwise). `tension_sigma_n` should include
    /// the rigid model's tension error; `gps_white_sigma_m` is per receiver.
    ///
    /// # Errors
    /// Invalid parameters.
    pub fn new(
        filter: F,
        params: &TetherParams,
        mode: ReelMode,
        tension_sigma_n: f64,
        reel_sigma_m_s: f64,
        gps_white_sigma_m: f64,
    ) -> Result<Self, InvalidField> {
        let input =
            if mode == ReelMode::Tension { LengthInput::Tension } else { LengthInput::ReelAcceleration };
        let rigid = RigidTether::new(params, input)?;
        let ts = params.tension_scale_n();
        let lr = params.l_ref_m;
        let mut e = Self {
            filter,
            params: *params,
            mode,
            tension_model: TensionVector { rigid },
            r_tension: Matrix3::identity() * (tension_sigma_n / ts).powi(2),
            sigma_reel_m_s: reel_sigma_m_s,
            r_gps: Matrix3::identity() * (2.0 * gps_white_sigma_m.powi(2) / (lr * lr)),
            u: Vector3::zeros(),
            est: vec![0.0; 9],
            sd: vec![0.0; 9],
            last_nis: None,
        };
        e.refresh();
        Ok(e)
    }

    fn refresh(&mut self) {
        let nu = self.filter.time();
        let x = to_si(&self.params, nu, &self.filter.mean());
        let p = self.filter.covariance();
        let sd = to_si(&self.params, nu, &SVector::<f64, 9>::from_fn(|i, _| p[(i, i)].max(0.0).sqrt()));
        self.est.copy_from_slice(x.as_slice());
        self.sd.copy_from_slice(sd.as_slice());
    }

    /// The normalised innovation squared of the latest update (0 for a rejected measurement;
    /// `None` before the first): χ²(ny) when the filter is consistent.
    pub fn last_nis(&self) -> Option<f64> {
        self.last_nis
    }

    fn est_err(t: f64, e: EstimateError) -> SimError {
        SimError::Estimator { t, reason: e.to_string() }
    }
}

impl<F: Filter<9, 3>> Estimator for TetherEstimator<F> {
    fn names(&self) -> Vec<String> {
        [
            "theta_rad",
            "theta_rate_rad_s",
            "phi_rad",
            "phi_rate_rad_s",
            "length_m",
            "length_rate_m_s",
            "gps_dx_m",
            "gps_dy_m",
            "gps_dz_m",
        ]
        .iter()
        .map(|s| (*s).to_string())
        .collect()
    }
    fn estimate(&self) -> &[f64] {
        &self.est
    }
    fn std_dev(&self) -> Option<&[f64]> {
        Some(&self.sd)
    }
    fn predict(&mut self, t: f64, u: &[f64]) -> Result<(), SimError> {
        let p = &self.params;
        let nu = true_anomaly(p, t);
        let nud = nu_dot(p, nu);
        let e = p.eccentricity;
        let nudd = -2.0 * p.rate_scale_rad_s() * e * nu.sin() * (1.0 + e * nu.cos()) * nud;
        let lr = p.l_ref_m;
        // The filter's input: Λ'' = (l̈ − (ν̈/ν̇) l̇)/(L ν̇²), or the nondimensional tension.
        let u0 = match self.mode {
            ReelMode::Tension => u[0].max(0.0) / p.tension_scale_n(),
            ReelMode::ReelRate => -nudd / nud * u[0] / (lr * nud * nud),
            ReelMode::ReelAcceleration => (u[0] - nudd / nud * self.est[5]) / (lr * nud * nud),
        };
        self.u = Vector3::new(u0, 0.0, 0.0);
        if nu > self.filter.time() {
            self.filter.predict(nu, &self.u).map_err(|err| Self::est_err(t, err))?;
        }
        self.refresh();
        Ok(())
    }
    fn update(&mut self, t: f64, sensor: usize, y: &[f64]) -> Result<UpdateOutcome, SimError> {
        let p = &self.params;
        let nud = nu_dot(p, self.filter.time());
        let lr = p.l_ref_m;
        let rep = match sensor {
            0 => {
                let v = Vector3::new(y[0], y[1], y[2]) / p.tension_scale_n();
                self.filter
                    .update(&self.tension_model, &self.u, &v, &self.r_tension)
                    .map(|r| (r.status, r.nis))
            }
            1 => {
                let r = Matrix1::new((self.sigma_reel_m_s / (lr * nud)).powi(2));
                let v = Vector1::new(y[0] / (lr * nud));
                self.filter.update(&ReelRate, &self.u, &v, &r).map(|r| (r.status, r.nis))
            }
            2 => {
                let v = Vector3::new(y[0], y[1], y[2]) / lr;
                self.filter.update(&GpsRelative, &self.u, &v, &self.r_gps).map(|r| (r.status, r.nis))
            }
            _ => return Err(SimError::Config(format!("tether estimator has no sensor {sensor}"))),
        }
        .map_err(|err| Self::est_err(t, err))?;
        let (status, nis) = rep;
        self.last_nis = Some(nis);
        self.refresh();
        Ok(if status == UpdateStatus::Applied { UpdateOutcome::Accepted } else { UpdateOutcome::Rejected })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kepler_true_anomaly_is_continuous_and_correct() {
        let p = TetherParams { eccentricity: 0.1, altitude_m: 3000e3, ..TetherParams::default() };
        let n = p.mean_motion_rad_s();
        // At half a period ν = π; after one period 2π.
        let half = std::f64::consts::PI / n;
        assert!((true_anomaly(&p, half) - std::f64::consts::PI).abs() < 1e-12);
        assert!((true_anomaly(&p, 2.0 * half) - 2.0 * std::f64::consts::PI).abs() < 1e-12);
        // dν/dt = n_p (1 + e cos ν)².
        let t = 0.3 * half;
        let d = (true_anomaly(&p, t + 1e-3) - true_anomaly(&p, t - 1e-3)) / 2e-3;
        assert!((d - nu_dot(&p, true_anomaly(&p, t))).abs() < 1e-9 * d);
        let c = TetherParams::default();
        assert_eq!(true_anomaly(&c, 100.0), c.mean_motion_rad_s() * 100.0);
    }

    #[test]
    fn signal_indices_name_the_plant_signals() {
        assert_eq!(PLANT_SIGNALS[signal::NU], "nu_rad");
        assert_eq!(PLANT_SIGNALS[signal::THETA..signal::THETA + 6], PLANT_SIGNALS[1..7]);
        assert_eq!(PLANT_SIGNALS[signal::THETA], "theta_rad");
        assert_eq!(PLANT_SIGNALS[signal::THETA + 5], "length_rate_m_s");
        assert_eq!(PLANT_SIGNALS[signal::TENSION_X], "tension_x_n");
        assert_eq!(PLANT_SIGNALS[signal::REEL_RATE], "reel_rate_m_s");
        assert_eq!(PLANT_SIGNALS[signal::RELATIVE_X], "rel_x_m");
        assert_eq!(PLANT_SIGNALS[signal::BEADS], "beads");
    }

    #[test]
    fn si_conversion_round_trips() {
        let p = TetherParams { eccentricity: 0.05, ..TetherParams::default() };
        let x = SVector::<f64, 9>::from_fn(|i, _| 0.1 * i as f64 + 0.3);
        assert!((to_si(&p, 0.7, &to_nondim(&p, 0.7, &x)) - x).amax() < 1e-12);
    }
}
