//! The `tether-retrieval` scenario: the seed's Fig. 6/Fig. 7 closed loop on the harness — the
//! multibody elastic tether as truth, the three sensors of seed §3, the cubature Kalman filter
//! on the 3D rigid model, and the pseudospectral NMPC (`gnc::control::nmpc`) on the classic
//! retrieval problem of seed §5.4 ([`TransferProblem::retrieval`]).
//!
//! # The loop
//!
//! [`gnc::sim::harness::simulate`] wires [`MultibodyPlant`] (in tension mode), the sensors
//! [`TensionSensor`], [`ReelRateSensor`], [`GpsSensor`] (numbers 0, 1, 2), [`TetherEstimator`]
//! and the NMPC block. At each sample t_i = iΔ (Δ = `sample_time_s`) the NMPC block converts
//! the SI estimate [θ, θ̇, φ, φ̇, l, l̇, …] to the benchmark's nondimensional state
//! [θ, θ′, Λ, Λ′] (τ = n t, θ′ = θ̇/n, Λ = l/L_ref, Λ′ = l̇/(L_ref n)), updates the driver at
//! τ_i, and commands the tension T = u(τ_i) · m*_ref L_ref n² of the plan in force (held until
//! the next sample). The compute delay is modelled inside the driver (its
//! `ComputeDelay`): the measured wall time of each solve (default) or a fixed value; with
//! prediction a plan takes over at the next sample anyway, unless its solve took longer than a
//! sample (an overrun, counted).
//!
//! # Receding horizon and the end of the run (seed §5.2–5.3, Fig. 6)
//!
//! The seed imposes the terminal conditions at the end of a horizon "T = t_f − t" with T a
//! constant, and switches from the fixed final time to that fixed horizon length
//! T = t_f − t_crit at t_crit. Fig. 6 uses t_crit = ωt = 4 rad with t_f = 10, so from τ = 4 on
//! every plan ends T = 6 rad after its start; the figure's axes run ωt ∈ [0, 10] (≈ 8 840 samples
//! of 1 s), so the run ends at `tau_end` = 10 by default. The target is then still ahead of the
//! loop at τ = 10: the loop approaches Λ = 0.1 asymptotically and gets there later (set
//! `tau_end` larger to watch it).
//!
//! ```toml
//! name = "tether-retrieval"
//! seed = 1
//! [tether-retrieval]
//! sample_time_s = 1.0
//! t_crit_rad = 4.0
//! compute_delay = { kind = "measured" }
//! ```

use crate::harness::{MultibodyPlant, TetherEstimator, process_model, signal, to_nondim};
use crate::multibody::{InitialState, Multibody, MultibodySettings, ReelCommand, ReelMode};
use crate::params::TetherParams;
use crate::plot::{LinePlot, Series};
use crate::retrieval::{LengthAccelerationCost, TransferProblem, solve};
use crate::rigid::{ClassicTether, LengthInput};
use crate::scenario::{FilterKind, FilterSettings};
use crate::sensors::{GpsSensor, GpsSettings, ReelRateSensor, TensionSensor, WhiteSensorSettings};
use gnc::config::{InvalidField, check};
use gnc::control::nmpc::{self, IterationMode, Nmpc, NmpcSettings, NmpcStats, UpdateStrategy};
use gnc::estimate::{Ckf, CkfAdditive, Ekf, Filter, SrCkf, Ukf, UkfSettings};
use gnc::ocp::{LglSettings, NoPath, SqpSettings, Status};
use gnc::rng::{normal, stream};
use gnc::sim::harness::{self, Actuator, Controller, Plant, Sensor, SimSettings, simulate};
use gnc::sim::output::{OutputSet, RunSummary, TimeSeries};
use nalgebra::{SMatrix, SVector, Vector3, Vector4};
use serde::Deserialize;
use std::time::Instant;

/// The NMPC driver type of the loop (classic retrieval problem, tension control).
pub type RetrievalNmpc = Nmpc<ClassicTether, LengthAccelerationCost, NoPath, 4, 1, 0>;

/// The controlled input at the deployer. Only tension (the seed's benchmark) is built; reel
/// rate and reel acceleration (the seed's recommendation for the high-fidelity loop) are not
/// yet: they need the matching rigid OCP for the NMPC.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlInput {
    /// Tension T at the deployer (N; the NMPC plans the nondimensional u = T/(m*_ref L_ref n²)).
    #[default]
    Tension,
}

/// The update strategy of the NMPC (seed Figs. 3 and 4).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Strategy {
    /// Predict the state at the next sample and fix the first control (Fig. 4; default).
    #[default]
    Prediction,
    /// Solve from the latest estimate; the new plan takes over after the compute delay (Fig. 3).
    LatestInformation,
}

/// How far each update iterates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Iteration {
    /// SQP to convergence per update (default).
    #[default]
    Full,
    /// One real-time SQP iteration per update (prepared after the previous one).
    Rti,
}

/// The compute delay between starting an update and its plan being available.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DelayModel {
    /// The measured wall time of each solve (default; not reproducible bit for bit when it
    /// matters, i.e. with latest information or an overrun).
    #[default]
    Measured,
    /// A fixed delay (s, ≥ 0): the run is deterministic for a seed.
    Fixed {
        /// The delay (s).
        delay_s: f64,
    },
}

/// The `[tether-retrieval]` table. Every field has a default (the built-in scenario, the
/// seed's Fig. 6 case on the multibody truth).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TetherRetrieval {
    /// System and orbit (default: [`TetherParams::with_tether_mass`]; the truth's beads carry
    /// the tether's mass, the NMPC's classic model neglects it). Must be a circular orbit.
    pub params: TetherParams,
    /// Multibody truth settings; their `mode` is set from `input`.
    pub multibody: MultibodySettings,
    /// Controlled input (default tension).
    pub input: ControlInput,
    /// Control sample time Δ (s, default 1: the seed's Fig. 6).
    pub sample_time_s: f64,
    /// The retrieval's final time τ_f (rad of orbit, default 10).
    pub tau_f_rad: f64,
    /// t_crit: soft terminal conditions and the receding horizon T = τ_f − t_crit from here
    /// (rad, default 4; must be below τ_f).
    pub t_crit_rad: f64,
    /// End of the run (rad, default 10 = τ_f, the end of the seed's Fig. 6; at most 60).
    pub tau_end_rad: f64,
    /// LGL polynomial degree N of the NMPC (default 32; 8..=64).
    pub nodes: usize,
    /// Update strategy (default prediction with continuity).
    pub strategy: Strategy,
    /// Iteration mode (default full convergence).
    pub iteration: Iteration,
    /// Compute delay (default measured).
    pub compute_delay: DelayModel,
    /// n_crit: consecutive failed solves before the terminal conditions turn soft (default 3).
    pub n_crit: usize,
    /// Weight s of the soft terminal penalty S = s·I (default 1e3; > 0).
    pub terminal_weight: f64,
    /// SQP iteration limit per update (default 100; a tiny value forces failed solves).
    pub sqp_max_iter: usize,
    /// Initial in-plane libration of the truth (rad, default 0: the benchmark's x₀).
    pub initial_theta_rad: f64,
    /// Tension sensor (default 1 Hz, σ = 0.05 N per axis).
    pub tension: WhiteSensorSettings,
    /// Reel-rate sensor (default 1 Hz, σ = 0.005 m/s).
    pub reel_rate: WhiteSensorSettings,
    /// GPS receivers (defaults of [`GpsSettings`]).
    pub gps: GpsSettings,
    /// Filter (defaults of [`FilterSettings`]).
    pub filter: FilterSettings,
}

impl Default for TetherRetrieval {
    fn default() -> Self {
        Self {
            params: TetherParams::with_tether_mass(),
            multibody: MultibodySettings { mode: ReelMode::Tension, ..Default::default() },
            input: ControlInput::Tension,
            sample_time_s: 1.0,
            tau_f_rad: 10.0,
            t_crit_rad: 4.0,
            tau_end_rad: 10.0,
            nodes: 32,
            strategy: Strategy::Prediction,
            iteration: Iteration::Full,
            compute_delay: DelayModel::Measured,
            n_crit: 3,
            terminal_weight: 1e3,
            sqp_max_iter: SqpSettings::default().max_iter,
            initial_theta_rad: 0.0,
            tension: WhiteSensorSettings { rate_hz: 1.0, sigma: 0.05 },
            reel_rate: WhiteSensorSettings { rate_hz: 1.0, sigma: 0.005 },
            gps: GpsSettings::default(),
            filter: FilterSettings::default(),
        }
    }
}

/// What one NMPC update did, in the loop's record (nondimensional unless named).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateRecord {
    /// Sample time τ_i (rad).
    pub tau: f64,
    /// The estimate handed to the NMPC, [θ, θ′, Λ, Λ′].
    pub estimate: Vector4<f64>,
    /// The nondimensional tension commanded over the next sample.
    pub u: f64,
    /// Wall time of the solve (ms; with RTI its feedback phase).
    pub solve_ms: f64,
    /// Wall time of the RTI preparation after the update (ms; 0 otherwise).
    pub prepare_ms: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// The solve converged (full) or its iteration succeeded (RTI).
    pub ok: bool,
    /// The solve had soft terminal conditions.
    pub soft: bool,
    /// The new plan's control at its activation minus the old plan's there (0 when unused).
    pub jump: f64,
}

/// The result of one closed-loop run.
#[derive(Clone, Debug)]
pub struct RetrievalRun {
    /// The harness's log (truth signals, estimate, σ, commanded and applied tension).
    pub sim: harness::SimResult,
    /// One record per NMPC update, in order.
    pub updates: Vec<UpdateRecord>,
    /// The driver's counters at the end.
    pub stats: NmpcStats,
    /// Updates refused with an error (the harness kept the last control).
    pub update_errors: u64,
    /// Wall time of the whole run (s).
    pub wall_s: f64,
    /// Final truth [θ (rad), Λ].
    pub final_theta: f64,
    /// Final nondimensional length Λ = l/L_ref of the truth.
    pub final_lambda: f64,
    /// Largest |θ| of the truth over the run (rad).
    pub max_abs_theta: f64,
}

/// The NMPC as a harness controller (SI in and out, nondimensional inside).
struct NmpcBlock<'a> {
    nmpc: RetrievalNmpc,
    n: f64,
    l_ref: f64,
    scale: f64,
    period: f64,
    records: &'a mut Vec<UpdateRecord>,
    errors: &'a mut u64,
    /// The previous update's τ.
    last_tau: Option<f64>,
}

impl Controller for NmpcBlock<'_> {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.period
    }
    fn compute(&mut self, t: f64, est: &[f64], u: &mut [f64]) -> Result<(), String> {
        // On the driver's own grid: it dates a predicted plan τ_i + Δτ, and n·t_{i+1} can land an
        // ulp before that, which would leave the plan due at τ_{i+1} pending past its time.
        let dtau = self.nmpc.settings().sample_time;
        let tau = match self.last_tau {
            Some(last) if (self.n * t - (last + dtau)).abs() <= 1e-6 * dtau => last + dtau,
            _ => self.n * t,
        };
        self.last_tau = Some(tau);
        let x = Vector4::new(est[0], est[1] / self.n, est[4] / self.l_ref, est[5] / (self.l_ref * self.n));
        // The plan in force before the update, to measure the control jump at the activation.
        let before = self.nmpc.plan_at(tau).clone();
        let r = match self.nmpc.update(tau, &x) {
            Ok(r) => r,
            Err(e) => {
                *self.errors += 1;
                return Err(e.to_string());
            }
        };
        let how = self.nmpc.settings().interpolation;
        let jump = r.activation.map_or(0.0, |at| self.nmpc.control(at)[0] - before.control(at, how)[0]);
        let un = self.nmpc.control(tau)[0];
        let ok = match r.status {
            Some(Status::Converged) => true,
            Some(Status::MaxIterations) => self.nmpc.settings().mode == IterationMode::RealTimeIteration,
            _ => false,
        } && r.activation.is_some();
        self.records.push(UpdateRecord {
            tau,
            estimate: x,
            u: un,
            solve_ms: r.solve_ms,
            prepare_ms: r.prepare_ms,
            iterations: r.iterations,
            ok,
            soft: r.soft,
            jump,
        });
        u[0] = un * self.scale;
        Ok(())
    }
}

/// Median and nearest-rank quantile q of `v` (NaN when empty).
fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

impl TetherRetrieval {
    /// The scenario kind name.
    pub const KIND: &'static str = "tether-retrieval";

    /// Check every field (keys relative to the `[tether-retrieval]` table).
    ///
    /// # Errors
    /// The first invalid field.
    pub fn validate(&self) -> Result<(), InvalidField> {
        self.params.validate().map_err(|e| e.within("params"))?;
        let mut mb = self.multibody;
        mb.mode = ReelMode::Tension;
        mb.validate().map_err(|e| e.within("multibody"))?;
        check(
            self.params.eccentricity == 0.0,
            "params.eccentricity",
            self.params.eccentricity,
            "0 (the retrieval benchmark's model is on a circular orbit)",
        )?;
        check(
            self.params.tether_density_kg_per_m > 0.0,
            "params.tether_density_kg_per_m",
            self.params.tether_density_kg_per_m,
            "a density > 0 (the multibody beads carry the tether's mass)",
        )?;
        let fin = |v: f64| v.is_finite();
        check(
            fin(self.sample_time_s) && self.sample_time_s > 0.0 && self.sample_time_s <= 120.0,
            "sample_time_s",
            self.sample_time_s,
            "a sample time in (0, 120] s",
        )?;
        check(
            fin(self.tau_f_rad) && self.tau_f_rad > 1.0 && self.tau_f_rad <= 30.0,
            "tau_f_rad",
            self.tau_f_rad,
            "a final time in (1, 30] rad",
        )?;
        check(
            fin(self.t_crit_rad) && self.t_crit_rad > 0.0 && self.t_crit_rad < self.tau_f_rad,
            "t_crit_rad",
            self.t_crit_rad,
            "a time in (0, tau_f_rad)",
        )?;
        check(
            fin(self.tau_end_rad) && self.tau_end_rad > 0.0 && self.tau_end_rad <= 60.0,
            "tau_end_rad",
            self.tau_end_rad,
            "an end time in (0, 60] rad",
        )?;
        check((8..=64).contains(&self.nodes), "nodes", self.nodes, "a degree in 8..=64")?;
        if let DelayModel::Fixed { delay_s } = self.compute_delay {
            check(fin(delay_s) && delay_s >= 0.0, "compute_delay.delay_s", delay_s, "a delay >= 0 s")?;
        }
        check(self.n_crit >= 1, "n_crit", self.n_crit, "a count >= 1")?;
        check(
            fin(self.terminal_weight) && self.terminal_weight > 0.0,
            "terminal_weight",
            self.terminal_weight,
            "a weight > 0",
        )?;
        check(self.sqp_max_iter >= 1, "sqp_max_iter", self.sqp_max_iter, "a count >= 1")?;
        check(
            self.initial_theta_rad.abs() < 1.0,
            "initial_theta_rad",
            self.initial_theta_rad,
            "|θ| < 1 rad",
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

    /// The NMPC driver of this scenario, its first plan the retrieval solved cold (the stored
    /// reference solution of seed §5.3.1).
    ///
    /// # Errors
    /// Invalid fields, or the reference solve failing.
    pub fn driver(&self) -> Result<RetrievalNmpc, Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let n = self.params.mean_motion_rad_s();
        let problem = TransferProblem { tauf: self.tau_f_rad, ..TransferProblem::retrieval() };
        let lgl = LglSettings { nodes: self.nodes, ..Default::default() };
        let sqp = SqpSettings { max_iter: self.sqp_max_iter, ..Default::default() };
        // The stored reference is solved with the default iteration limit: a tiny limit is
        // meant to make the loop's updates fail, not the reference.
        let reference = solve(&problem, lgl.clone(), SqpSettings::default())?;
        if reference.status != Status::Converged {
            return Err(format!("the reference retrieval did not converge ({:?})", reference.status).into());
        }
        let settings = NmpcSettings {
            sample_time: self.sample_time_s * n,
            strategy: match self.strategy {
                Strategy::Prediction => UpdateStrategy::Prediction,
                Strategy::LatestInformation => UpdateStrategy::LatestInformation,
            },
            mode: match self.iteration {
                Iteration::Full => IterationMode::FullConvergence,
                Iteration::Rti => IterationMode::RealTimeIteration,
            },
            t_crit: self.t_crit_rad,
            n_crit: self.n_crit,
            terminal_weight: SMatrix::<f64, 4, 4>::identity() * self.terminal_weight,
            compute_delay: match self.compute_delay {
                DelayModel::Measured => nmpc::ComputeDelay::Measured { model_time_per_second: n },
                DelayModel::Fixed { delay_s } => nmpc::ComputeDelay::Fixed(delay_s * n),
            },
            ..Default::default()
        };
        Ok(Nmpc::new(problem.ocp()?, reference, lgl, sqp, settings)?)
    }

    /// Run the closed loop and keep every record (the scenario's [`run`](Self::run) writes
    /// them out).
    ///
    /// # Errors
    /// Invalid fields, the reference solve failing, or a plant or filter failure.
    pub fn simulate(&self, seed: u64) -> Result<RetrievalRun, Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let process = process_model(&self.params, LengthInput::Tension, self.filter.q_accel, &self.gps)?;
        match self.filter.kind {
            FilterKind::Ckf => self.run_with(seed, |x, p0| Ckf::new(process.clone(), 0.0, x, p0)),
            FilterKind::CkfAdditive => {
                self.run_with(seed, |x, p0| CkfAdditive::new(process.clone(), 0.0, x, p0))
            }
            FilterKind::Srckf => self.run_with(seed, |x, p0| SrCkf::new(process.clone(), 0.0, x, p0)),
            FilterKind::Ukf => {
                self.run_with(seed, |x, p0| Ukf::new(process.clone(), UkfSettings::default(), 0.0, x, p0))
            }
            FilterKind::Ekf => self.run_with(seed, |x, p0| Ekf::new(process.clone(), 0.0, x, p0)),
        }
    }

    fn run_with<F: Filter<9, 3>>(
        &self,
        seed: u64,
        make: impl FnOnce(SVector<f64, 9>, SMatrix<f64, 9, 9>) -> Result<F, gnc::estimate::EstimateError>,
    ) -> Result<RetrievalRun, Box<dyn std::error::Error + Send + Sync>> {
        let clock = Instant::now();
        let p = &self.params;
        let (n, lr) = (p.mean_motion_rad_s(), p.l_ref_m);
        let scale = p.tension_scale_n();
        let nmpc = self.driver()?;
        let u0 = nmpc.control(0.0)[0] * scale;
        let x0 = TransferProblem::retrieval().x0;
        let init = InitialState {
            nu: 0.0,
            theta: self.initial_theta_rad,
            theta_dot: x0[1] * n,
            phi: 0.0,
            phi_dot: 0.0,
            length: x0[2] * lr,
            length_dot: x0[3] * lr * n,
        };
        let mb_settings = MultibodySettings { mode: ReelMode::Tension, ..self.multibody };
        let mb = Multibody::new(p, &mb_settings, &init, ReelCommand::Tension(u0))
            .map_err(|e| e.within("multibody"))?;
        let mut plant = MultibodyPlant::new(mb, ReelMode::Tension);
        // Initial estimate: truth + a draw from N(0, P0) of the libration and length states
        // (as the tether-estimation scenario); GPS-error states at their prior mean 0.
        let f = &self.filter;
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
            f.sigma0_length_rate_m_s / (lr * n),
            s_gps,
            s_gps,
            s_gps,
        ]);
        let p0 = SMatrix::<f64, 9, 9>::from_diagonal(&sig0.component_mul(&sig0));
        let mut rng = stream(seed, "filter.initial_error");
        let truth0 = SVector::<f64, 9>::from_fn(|i, _| match i {
            0..6 => plant.state()[signal::THETA + i],
            _ => 0.0,
        });
        let mut x_hat0 = to_nondim(p, 0.0, &truth0);
        for i in 0..6 {
            x_hat0[i] += sig0[i] * normal(&mut rng);
        }
        let tension_sigma = self.tension.sigma.hypot(f.tension_model_sigma_n);
        let mut estimator = TetherEstimator::new(
            make(x_hat0, p0)?,
            p,
            ReelMode::Tension,
            tension_sigma,
            self.reel_rate.sigma,
            self.gps.white_sigma_m,
        )?;
        let (mut records, mut errors) = (Vec::new(), 0u64);
        let t_end = self.tau_end_rad / n;
        let settings = SimSettings {
            t_end,
            log_period: self.sample_time_s,
            // The driver charges the compute delay itself (plan activation times).
            delay: harness::ComputeDelay::None,
            seed,
            u0: vec![u0],
            actuator: Actuator { lower: vec![0.0], upper: vec![f64::INFINITY] },
            faults: Vec::new(),
        };
        let (sim, stats) = {
            let mut block = NmpcBlock {
                nmpc,
                n,
                l_ref: lr,
                scale,
                period: self.sample_time_s,
                records: &mut records,
                errors: &mut errors,
                last_tau: None,
            };
            let mut sensors: Vec<Box<dyn Sensor + '_>> = vec![
                Box::new(TensionSensor::new(&self.tension).map_err(|e| e.within("tension"))?),
                Box::new(ReelRateSensor::new(&self.reel_rate).map_err(|e| e.within("reel_rate"))?),
                Box::new(GpsSensor::new(self.gps).map_err(|e| e.within("gps"))?),
            ];
            let sim = simulate(&mut plant, &mut sensors, &mut estimator, &mut block, &settings)?;
            (sim, *block.nmpc.stats())
        };
        let first = 1; // the log's column 0 is t; the plant's signals follow
        let (mut max_abs_theta, mut last) = (0.0f64, [0.0; 2]);
        for i in 0..sim.log.len() {
            let r = &sim.log.row(i)[first..];
            max_abs_theta = max_abs_theta.max(r[signal::THETA].abs());
            last = [r[signal::THETA], r[signal::THETA + 4] / lr];
        }
        Ok(RetrievalRun {
            sim,
            updates: records,
            stats,
            update_errors: errors,
            wall_s: clock.elapsed().as_secs_f64(),
            final_theta: last[0],
            final_lambda: last[1],
            max_abs_theta,
        })
    }

    /// Run the scenario (writes nothing to disk; the CLI commits the returned files):
    /// `retrieval.csv` (truth, estimate and tension per sample), `solve_times.csv` (per update),
    /// and the four panels of the seed's Fig. 6 as SVG — `theta.svg`, `lambda.svg`,
    /// `tension.svg` against ωt, `cpu_time.svg` against the sample number.
    ///
    /// # Errors
    /// As [`simulate`](Self::simulate).
    pub fn run(
        &self,
        name: &str,
        seed: u64,
    ) -> Result<(RunSummary, OutputSet), Box<dyn std::error::Error + Send + Sync>> {
        let run = self.simulate(seed)?;
        let p = &self.params;
        let (n, lr) = (p.mean_motion_rad_s(), p.l_ref_m);
        let mut series = TimeSeries::new([
            "t_s",
            "tau_rad",
            "theta_true_rad",
            "theta_est_rad",
            "theta_rate_true",
            "lambda_true",
            "lambda_est",
            "lambda_rate_true",
            "phi_true_rad",
            "u_nd",
            "tension_cmd_n",
            "tension_true_n",
            "beads",
        ]);
        let log = &run.sim.log;
        let names = log.names();
        let col = |s: &str| names.iter().position(|c| c == s).ok_or_else(|| format!("log has no column {s}"));
        let (i_est, i_ucmd) = (col("est_theta_rad")?, col("u_cmd_0")?);
        let scale = p.tension_scale_n();
        for i in 0..log.len() {
            let r = log.row(i);
            let s = &r[1..];
            let tv = Vector3::from_column_slice(&s[signal::TENSION_X..signal::TENSION_X + 3]);
            series.push(&[
                r[0],
                n * r[0],
                s[signal::THETA],
                r[i_est],
                s[signal::THETA + 1] / n,
                s[signal::THETA + 4] / lr,
                r[i_est + 4] / lr,
                s[signal::THETA + 5] / (lr * n),
                s[signal::THETA + 2],
                r[i_ucmd] / scale,
                r[i_ucmd],
                tv.norm(),
                s[signal::BEADS],
            ]);
        }
        let mut times = TimeSeries::new([
            "sample",
            "tau_rad",
            "update_ms",
            "solve_ms",
            "prepare_ms",
            "iterations",
            "ok",
            "soft",
            "jump_u",
        ]);
        for (k, u) in run.updates.iter().enumerate() {
            let wall = run.sim.compute_times_s.get(k).map_or(f64::NAN, |s| s * 1e3);
            times.push(&[
                k as f64,
                u.tau,
                wall,
                u.solve_ms,
                u.prepare_ms,
                u.iterations as f64,
                f64::from(u8::from(u.ok)),
                f64::from(u8::from(u.soft)),
                u.jump,
            ]);
        }
        let ms: Vec<f64> = run.sim.compute_times_s.iter().map(|s| s * 1e3).collect();
        let solve: Vec<f64> = run.updates.iter().map(|u| u.solve_ms).collect();
        let mut summary =
            RunSummary { scenario: name.into(), kind: Self::KIND.into(), seed, ..Default::default() };
        let m = &mut summary.metrics;
        m.insert("final_lambda".into(), run.final_lambda);
        m.insert("final_theta".into(), run.final_theta);
        m.insert("max_abs_theta".into(), run.max_abs_theta);
        m.insert("final_lambda_error_frac".into(), (run.final_lambda - 0.1).abs() / 0.1);
        m.insert("update_ms_median".into(), quantile(&ms, 0.5));
        m.insert("update_ms_p99".into(), quantile(&ms, 0.99));
        m.insert("update_ms_max".into(), quantile(&ms, 1.0));
        m.insert("solve_ms_median".into(), quantile(&solve, 0.5));
        m.insert("max_control_jump".into(), run.updates.iter().map(|u| u.jump.abs()).fold(0.0, f64::max));
        m.insert("soft_since_rad".into(), run.stats.soft_since.unwrap_or(f64::NAN));
        m.insert("tau_end_rad".into(), self.tau_end_rad);
        m.insert("wall_s".into(), run.wall_s);
        let c = &mut summary.counts;
        c.extend(run.sim.counts.iter().map(|(k, v)| (k.clone(), *v)));
        c.insert("updates".into(), run.stats.updates as u64);
        c.insert("failed_solves".into(), run.stats.failed_solves as u64);
        c.insert("fallbacks".into(), run.stats.fallbacks as u64);
        c.insert("overruns".into(), run.stats.overruns as u64);
        c.insert("update_errors".into(), run.update_errors);
        c.insert("sqp_iterations".into(), run.stats.sqp_iterations as u64);
        c.insert("soft_switch".into(), u64::from(run.stats.soft_since.is_some()));
        c.insert(
            "soft_by_failures".into(),
            u64::from(run.stats.soft_reason == Some(nmpc::SoftReason::ConsecutiveFailures)),
        );
        let mut out = OutputSet::new();
        out.add("retrieval.csv", series.to_csv());
        out.add("solve_times.csv", times.to_csv());
        let tau = series.column("tau_rad").unwrap_or_default();
        let get = |s: &str| series.column(s).unwrap_or_default();
        let panel = |title: &str, unit: &str, truth: &str, est: &str| {
            LinePlot::new(title, "ωt (rad)", unit)
                .series(Series::new("truth", tau.clone(), get(truth)))
                .series(Series::new("estimate", tau.clone(), get(est)).dashed())
                .to_svg(720, 360)
        };
        out.add("theta.svg", panel("In-plane libration θ", "rad", "theta_true_rad", "theta_est_rad"));
        out.add("lambda.svg", panel("Tether length Λ = l/L_ref", "Λ", "lambda_true", "lambda_est"));
        out.add(
            "tension.svg",
            LinePlot::new("Control tension u", "ωt (rad)", "u (nondimensional)")
                .series(Series::new("commanded", tau.clone(), get("u_nd")))
                .to_svg(720, 360),
        );
        out.add(
            "cpu_time.svg",
            LinePlot::new("CPU time per sample", "sample number", "ms")
                .series(Series::new("update", times.column("sample").unwrap_or_default(), ms))
                .to_svg(720, 360),
        );
        summary.files = out.names();
        Ok((summary, out))
    }
}
