//! The NMPC as a harness block, and the closed-loop run ([`TetherRetrieval::simulate`]).

use super::{ControlInput, RetrievalRun, TetherRetrieval, UpdateRecord};
use crate::harness::{MultibodyPlant, TetherEstimator, process_model, signal, to_nondim};
use crate::multibody::{InitialState, Multibody, MultibodySettings, ReelCommand};
use crate::retrieval::TransferProblem;
use crate::rigid::LengthInput;
use crate::scenario::FilterKind;
use crate::sensors::{GpsSensor, ReelRateSensor, TensionSensor};
use gnc::control::nmpc::{IterationMode, Nmpc, NmpcError, NmpcSettings, NmpcStats, Plan, UpdateReport};
use gnc::estimate::{Ckf, CkfAdditive, Ekf, Filter, SrCkf, Ukf, UkfSettings};
use gnc::ocp::{OcpCost, ParametricDynamics, PathConstraints, Status};
use gnc::rng::{normal, stream};
use gnc::sim::harness::{self, Actuator, Controller, Plant, Sensor, SimSettings, simulate};
use nalgebra::{SMatrix, SVector, Vector4};
use std::time::Instant;

/// The retrieval NMPC behind one interface, whichever input it plans (tension or reel).
pub trait RetrievalDriver {
    /// [`Nmpc::update`].
    ///
    /// # Errors
    /// As [`Nmpc::update`].
    fn update(&mut self, tau: f64, x: &Vector4<f64>) -> Result<UpdateReport, NmpcError>;
    /// [`Nmpc::plan_at`].
    fn plan_at(&self, tau: f64) -> &Plan<4, 1>;
    /// [`Nmpc::settings`].
    fn settings(&self) -> &NmpcSettings<4>;
    /// [`Nmpc::stats`].
    fn stats(&self) -> &NmpcStats;
}

impl<M, C, P, const NG: usize> RetrievalDriver for Nmpc<M, C, P, 4, 1, NG>
where
    M: ParametricDynamics<4, 1, 0> + Clone,
    C: OcpCost<4, 1, 0> + Clone,
    P: PathConstraints<4, 1, NG, 0> + Clone,
{
    fn update(&mut self, tau: f64, x: &Vector4<f64>) -> Result<UpdateReport, NmpcError> {
        Nmpc::update(self, tau, x)
    }
    fn plan_at(&self, tau: f64) -> &Plan<4, 1> {
        Nmpc::plan_at(self, tau)
    }
    fn settings(&self) -> &NmpcSettings<4> {
        Nmpc::settings(self)
    }
    fn stats(&self) -> &NmpcStats {
        Nmpc::stats(self)
    }
}

/// The SI command at τ from the plan in force: the tension (N), the reel acceleration
/// l̈ = Λ″ L_ref n² (m/s²), or the reel rate that takes the plan's Λ from τ to τ + Δτ
/// (m/s; the plan's end state once past its horizon).
fn command(d: &dyn RetrievalDriver, control: ControlInput, tau: f64, n: f64, l_ref: f64, scale: f64) -> f64 {
    let plan = d.plan_at(tau);
    let u = plan.control(tau, d.settings().interpolation)[0];
    match control {
        ControlInput::Tension => u * scale,
        ControlInput::ReelAccel => u * l_ref * n * n,
        ControlInput::ReelRate => {
            let dtau = d.settings().sample_time;
            let lam = |t: f64| plan.state(t.clamp(plan.start(), plan.end()))[2];
            (lam(tau + dtau) - lam(tau)) / dtau * l_ref * n
        }
    }
}

/// The NMPC as a harness controller (SI in and out, nondimensional inside).
struct NmpcBlock<'a> {
    nmpc: Box<dyn RetrievalDriver>,
    control: ControlInput,
    n: f64,
    l_ref: f64,
    scale: f64,
    period: f64,
    records: &'a mut Vec<UpdateRecord>,
    errors: &'a mut u64,
}

impl Controller for NmpcBlock<'_> {
    fn nu(&self) -> usize {
        1
    }
    fn sample_time(&self) -> f64 {
        self.period
    }
    fn compute(&mut self, t: f64, est: &[f64], u: &mut [f64]) -> Result<(), String> {
        // τ = n t as the harness has it: the driver compares plan times with a tolerance.
        let tau = self.n * t;
        let mut x =
            Vector4::new(est[0], est[1] / self.n, est[4] / self.l_ref, est[5] / (self.l_ref * self.n));
        if self.control == ControlInput::ReelRate {
            // The reel rate is an input the deployer imposes, known exactly: each sample's rate
            // is the secant of the plan in force, so the plan's own Λ′ is the rate the commands
            // implement, and the NMPC takes Λ′ from it (θ, θ′ and Λ stay fed back). The filter's
            // Λ′ is not used: its model (Λ″ = 0 between samples) learns a rate step only
            // through the reel-rate sensor and lags it, and the loop turned that lag into a
            // retrieval far behind its plan (Λ = 0.70 at τ = 5 against the optimum's 0.54).
            let plan = self.nmpc.plan_at(tau);
            x[3] = plan.state(tau.clamp(plan.start(), plan.end()))[3];
        }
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
        let jump = r
            .activation
            .map_or(0.0, |at| self.nmpc.plan_at(at).control(at, how)[0] - before.control(at, how)[0]);
        let un = self.nmpc.plan_at(tau).control(tau, how)[0];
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
        u[0] = command(self.nmpc.as_ref(), self.control, tau, self.n, self.l_ref, self.scale);
        Ok(())
    }
}

impl TetherRetrieval {
    /// The NMPC driver of `control`, boxed.
    fn boxed_driver(&self) -> Result<Box<dyn RetrievalDriver>, Box<dyn std::error::Error + Send + Sync>> {
        Ok(match self.control {
            ControlInput::Tension => Box::new(self.driver()?),
            ControlInput::ReelRate | ControlInput::ReelAccel => Box::new(self.reel_driver()?),
        })
    }

    /// Run the closed loop and keep every record (the scenario's [`run`](Self::run) writes
    /// them out).
    ///
    /// # Errors
    /// Invalid fields, the reference solve failing, or a plant or filter failure.
    pub fn simulate(&self, seed: u64) -> Result<RetrievalRun, Box<dyn std::error::Error + Send + Sync>> {
        self.validate()?;
        let input = match self.control {
            ControlInput::Tension => LengthInput::Tension,
            ControlInput::ReelRate | ControlInput::ReelAccel => LengthInput::ReelAcceleration,
        };
        let process = process_model(&self.params, input, self.filter.q_accel, &self.gps)?;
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
        let nmpc = self.boxed_driver()?;
        let u0 = command(nmpc.as_ref(), self.control, 0.0, n, lr, scale);
        let mode = self.control.reel_mode();
        let x0 = TransferProblem::retrieval().x0;
        let init = InitialState {
            nu: 0.0,
            theta: self.initial_theta_rad,
            theta_dot: (x0[1] + self.initial_offset[0]) * n,
            phi: 0.0,
            phi_dot: 0.0,
            length: (x0[2] + self.initial_offset[1]) * lr,
            length_dot: (x0[3] + self.initial_offset[2]) * lr * n,
        };
        let mb_settings = MultibodySettings { mode, ..self.multibody };
        let cmd0 = match self.control {
            ControlInput::Tension => ReelCommand::Tension(u0),
            ControlInput::ReelRate => ReelCommand::ReelRate(u0),
            ControlInput::ReelAccel => ReelCommand::ReelAcceleration(u0),
        };
        let mb = Multibody::new(p, &mb_settings, &init, cmd0).map_err(|e| e.within("multibody"))?;
        let mut plant = MultibodyPlant::new(mb, mode);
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
            mode,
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
            actuator: match self.control {
                ControlInput::Tension => Actuator { lower: vec![0.0], upper: vec![f64::INFINITY] },
                _ => Actuator { lower: vec![f64::NEG_INFINITY], upper: vec![f64::INFINITY] },
            },
            faults: Vec::new(),
        };
        let (sim, stats) = {
            let mut block = NmpcBlock {
                nmpc,
                control: self.control,
                n,
                l_ref: lr,
                scale,
                period: self.sample_time_s,
                records: &mut records,
                errors: &mut errors,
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
}
