//! The `tether-retrieval` scenario: the seed's Fig. 6/Fig. 7 closed loop on the harness — the
//! multibody elastic tether as truth, the three sensors of seed §3, the cubature Kalman filter
//! on the 3D rigid model, and the pseudospectral NMPC (`gnc::control::nmpc`) on the classic
//! retrieval problem of seed §5.4 ([`TransferProblem::retrieval`]).
//!
//! # The loop
//!
//! [`gnc::sim::harness::simulate`] wires [`MultibodyPlant`](crate::harness::MultibodyPlant)
//! (in the mode of `control`), the sensors [`TensionSensor`](crate::sensors::TensionSensor),
//! [`ReelRateSensor`](crate::sensors::ReelRateSensor), [`GpsSensor`](crate::sensors::GpsSensor)
//! (numbers 0, 1, 2), [`TetherEstimator`](crate::harness::TetherEstimator) and the NMPC block. At each sample t_i = iΔ (Δ = `sample_time_s`) the NMPC block converts
//! the SI estimate [θ, θ̇, φ, φ̇, l, l̇, …] to the benchmark's nondimensional state
//! [θ, θ′, Λ, Λ′] (τ = n t, θ′ = θ̇/n, Λ = l/L_ref, Λ′ = l̇/(L_ref n)), updates the driver at
//! τ_i, and commands the input of the plan in force (held until the next sample; with tension
//! control T = u(τ_i) · m*_ref L_ref n²). The compute delay is modelled inside the driver (its
//! `ComputeDelay`): the measured wall time of each solve (default) or a fixed value; with
//! prediction a plan takes over at the next sample anyway, unless its solve took longer than a
//! sample (an overrun, counted).
//!
//! # The horizon after t_crit and the end of the run (seed §5.2–5.3, Fig. 6)
//!
//! Fig. 6 switches at t_crit = ωt = 4 rad of τ_f = 10 and its axes end at ωt = 10 (≈ 8 840
//! samples of 1 s), so the run ends at `tau_end` = τ_f by default. What happens after t_crit is
//! `horizon` ([`Horizon`]):
//!
//! - `fixed_final_time` (default): the plans keep ending at τ_f, with the soft terminal penalty
//!   of eq 67, and updates stop when less than `min_horizon_rad` is left (the last plan is played
//!   out). This is the seed's §5.3.3 case "the final time may be fixed by mission requirements":
//!   the benchmark (eqs 68–69) imposes x(τ_f) = x_f at a fixed τ_f, and the soft switch at
//!   t_crit exists precisely because the fixed-final-time problem degenerates as τ_f − τ₀ → 0;
//!   it is also the receding horizon of length T = τ_f − t_crit clamped at the mission's end,
//!   and standard shrinking-horizon MPC for a task with a deadline. The loop meets the target at
//!   τ_f (Λ within 2 % of 0.1, |θ| ≤ 0.05 rad).
//! - `receding`: the literal reading, every plan after t_crit ends T = 6 rad after its start.
//!   The target then stays T ahead of the loop and is reached only asymptotically, at τ ≈ 30
//!   (set `tau_end_rad` larger to watch it); at τ = 10 the tether is about a third retrieved
//!   (Λ ≈ 0.29).
//!
//! # Controlled input
//!
//! `control` ([`ControlInput`]): the deployer tension (the seed's benchmark; the NMPC plans the
//! nondimensional tension on [`ClassicTether`]), or the reel acceleration or the reel rate (the
//! seed's recommendation for the high-fidelity loop, since tension control drifts with model
//! error): the NMPC then plans the reel acceleration Λ″ on [`ClassicReelTether`], with the
//! tension bounds as a path constraint, and the truth's deployer is driven by l̈ = Λ″ L_ref n²
//! (held over the sample) or by the reel rate that takes the plan's Λ from its value at τ_i to
//! its value at τ_{i+1} (held over the sample).
//!
//! ```toml
//! name = "tether-retrieval"
//! seed = 1
//! [tether-retrieval]
//! sample_time_s = 1.0
//! t_crit_rad = 4.0
//! compute_delay = { kind = "measured" }
//! ```

use crate::multibody::{MultibodySettings, ReelMode};
use crate::params::TetherParams;
use crate::retrieval::{
    LengthAccelerationCost, ReelAccelerationCost, TensionPath, TransferProblem, solve, solve_reel,
};
use crate::rigid::{ClassicReelTether, ClassicTether};
use crate::scenario::FilterSettings;
use crate::sensors::{GpsSettings, WhiteSensorSettings};
use gnc::config::{InvalidField, check};
use gnc::control::nmpc::{self, HorizonPolicy, IterationMode, Nmpc, NmpcSettings, NmpcStats, UpdateStrategy};
use gnc::ocp::{LglSettings, LglSolution, NoPath, SqpSettings, Status};
use gnc::sim::harness;
use nalgebra::{SMatrix, Vector4};
use serde::Deserialize;

mod block;
mod output;

pub use block::RetrievalDriver;

/// The NMPC driver type of the loop with tension control (classic retrieval problem).
pub type RetrievalNmpc = Nmpc<ClassicTether, LengthAccelerationCost, NoPath, 4, 1, 0>;

/// The NMPC driver type of the loop with reel-rate or reel-acceleration control (the reel form
/// of the retrieval problem, [`TransferProblem::reel_ocp`]).
pub type ReelRetrievalNmpc = Nmpc<ClassicReelTether, ReelAccelerationCost, TensionPath, 4, 1, 1>;

/// The controlled input at the deployer (`control` in the table).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlInput {
    /// Tension T at the deployer (N; the NMPC plans the nondimensional u = T/(m*_ref L_ref n²);
    /// the seed's benchmark; the default).
    #[default]
    Tension,
    /// Reel rate l̇ at the deployer (m/s; the NMPC plans Λ″ on the reel model).
    ReelRate,
    /// Reel acceleration l̈ at the deployer (m/s²; the NMPC plans Λ″ on the reel model).
    #[serde(alias = "reel_acceleration")]
    ReelAccel,
}

impl ControlInput {
    /// The multibody deployer's mode for this input.
    pub fn reel_mode(self) -> ReelMode {
        match self {
            ControlInput::Tension => ReelMode::Tension,
            ControlInput::ReelRate => ReelMode::ReelRate,
            ControlInput::ReelAccel => ReelMode::ReelAcceleration,
        }
    }
}

/// Where the NMPC's horizon ends after t_crit (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Horizon {
    /// Keep the final time τ_f, soft terminal conditions (default).
    #[default]
    FixedFinalTime,
    /// A receding horizon of length T = τ_f − t_crit.
    Receding,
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
    /// Multibody truth settings; their `mode` is set from `control`.
    pub multibody: MultibodySettings,
    /// Controlled input (default tension; `input` is accepted as the old name).
    #[serde(alias = "input")]
    pub control: ControlInput,
    /// Control sample time Δ (s, default 1: the seed's Fig. 6).
    pub sample_time_s: f64,
    /// The retrieval's final time τ_f (rad of orbit, default 10).
    pub tau_f_rad: f64,
    /// t_crit: soft terminal conditions from here, and the horizon policy `horizon` (rad,
    /// default 4; must be below τ_f).
    pub t_crit_rad: f64,
    /// The horizon after t_crit (default fixed final time).
    pub horizon: Horizon,
    /// With the fixed final time: no re-solve once less than this is left to τ_f; the last
    /// plan runs out (rad, default 0.02 ≈ 18 s at 400 km; ≥ 0, below τ_f − t_crit).
    pub min_horizon_rad: f64,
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
    /// Offset of the truth's initial [θ′, Λ, Λ′] from the benchmark's x₀ = [·, 0, 1, 0]
    /// (nondimensional: per rad of orbit, L_ref, L_ref per rad; default 0; |each| < 0.2).
    /// The Monte Carlo campaign disperses it with the initial θ.
    pub initial_offset: [f64; 3],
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
            control: ControlInput::Tension,
            sample_time_s: 1.0,
            tau_f_rad: 10.0,
            t_crit_rad: 4.0,
            horizon: Horizon::FixedFinalTime,
            min_horizon_rad: 0.02,
            tau_end_rad: 10.0,
            nodes: 32,
            strategy: Strategy::Prediction,
            iteration: Iteration::Full,
            compute_delay: DelayModel::Measured,
            n_crit: 3,
            terminal_weight: 1e3,
            sqp_max_iter: SqpSettings::default().max_iter,
            initial_theta_rad: 0.0,
            initial_offset: [0.0; 3],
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
    /// The plan's input at τ_i: the nondimensional tension, or Λ″ with a reel input.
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
        mb.mode = self.control.reel_mode();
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
        check(
            fin(self.min_horizon_rad)
                && self.min_horizon_rad >= 0.0
                && self.min_horizon_rad < self.tau_f_rad - self.t_crit_rad,
            "min_horizon_rad",
            self.min_horizon_rad,
            "a horizon in [0, tau_f_rad - t_crit_rad) rad",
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
        for (i, v) in self.initial_offset.iter().enumerate() {
            check(
                v.is_finite() && v.abs() < 0.2,
                ["initial_offset[0]", "initial_offset[1]", "initial_offset[2]"][i],
                *v,
                "an offset of magnitude < 0.2",
            )?;
        }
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

    /// The NMPC settings of this scenario (nondimensional times).
    fn nmpc_settings(&self) -> NmpcSettings<4> {
        let n = self.params.mean_motion_rad_s();
        NmpcSettings {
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
            horizon: match self.horizon {
                Horizon::FixedFinalTime => HorizonPolicy::FixedFinalTime,
                Horizon::Receding => HorizonPolicy::Receding,
            },
            min_horizon: match self.horizon {
                Horizon::FixedFinalTime => self.min_horizon_rad,
                Horizon::Receding => 0.0,
            },
            ..Default::default()
        }
    }

    fn problem(&self) -> TransferProblem {
        TransferProblem { tauf: self.tau_f_rad, ..TransferProblem::retrieval() }
    }

    fn lgl_sqp(&self) -> (LglSettings, SqpSettings) {
        let lgl = LglSettings { nodes: self.nodes, ..Default::default() };
        (lgl, SqpSettings { max_iter: self.sqp_max_iter, ..Default::default() })
    }

    /// The stored reference solution (seed §5.3.1), solved with the default iteration limit: a
    /// tiny limit is meant to make the loop's updates fail, not the reference.
    fn checked(
        reference: Result<LglSolution<4, 1>, gnc::ocp::OcpError>,
    ) -> Result<LglSolution<4, 1>, Box<dyn std::error::Error + Send + Sync>> {
        let reference = reference?;
        if reference.status != Status::Converged {
            return Err(format!("the reference retrieval did not converge ({:?})", reference.status).into());
        }
        Ok(reference)
    }

    /// The NMPC driver of this scenario with tension control, its first plan the retrieval
    /// solved cold (the stored reference solution of seed §5.3.1).
    ///
    /// # Errors
    /// Invalid fields, or the reference solve failing.
    pub fn driver(&self) -> Result<RetrievalNmpc, Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let (problem, (lgl, sqp)) = (self.problem(), self.lgl_sqp());
        let reference = Self::checked(solve(&problem, lgl.clone(), SqpSettings::default()))?;
        Ok(Nmpc::new(problem.ocp()?, reference, lgl, sqp, self.nmpc_settings())?)
    }

    /// The NMPC driver with a reel input (reel rate or acceleration): the reel form of the
    /// retrieval ([`TransferProblem::reel_ocp`]), its reference solved cold.
    ///
    /// # Errors
    /// Invalid fields, or the reference solve failing.
    pub fn reel_driver(&self) -> Result<ReelRetrievalNmpc, Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let (problem, (lgl, sqp)) = (self.problem(), self.lgl_sqp());
        let reference = Self::checked(solve_reel(&problem, lgl.clone(), SqpSettings::default()))?;
        Ok(Nmpc::new(problem.reel_ocp()?, reference, lgl, sqp, self.nmpc_settings())?)
    }
}
