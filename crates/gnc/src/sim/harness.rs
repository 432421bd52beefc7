//! The closed-loop harness: plant → sensors → estimator → controller → actuator, each block with
//! its own sample time, wired here and nowhere else (Drake's diagram, the seed's Simulink model).
//!
//! Timing model:
//! - Every block fires at integer multiples of its sample time, `k·T` (computed from the integer
//!   `k`, so there is no drift over long runs).
//! - Between events the plant is advanced with the input held (zero-order hold).
//! - At an event time the order is: plant reaches t → pending controls due at t are applied →
//!   due sensors sample (faults applied) → estimator predicts to t and absorbs each measurement →
//!   the controller, if due, computes from the estimate → the result is applied after the
//!   compute delay ([`ComputeDelay`]) → the log row is written.
//! - A controller error or a non-finite output keeps the last good control (the documented
//!   fallback) and is counted in [`SimResult::counts`].
//!
//! Blocks use slices so any vehicle fits; none of them allocates per step after construction.

use crate::rng::{Rng, stream};
use crate::sim::output::TimeSeries;
use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

/// Errors that stop a simulation (as opposed to faults the loop survives).
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The plant could not be advanced (integrator failure, non-finite state…).
    #[error("plant failed at t = {t} s: {reason}")]
    Plant {
        /// Simulation time.
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// The estimator failed irrecoverably.
    #[error("estimator failed at t = {t} s: {reason}")]
    Estimator {
        /// Simulation time.
        t: f64,
        /// What went wrong.
        reason: String,
    },
    /// The harness configuration is inconsistent.
    #[error("invalid simulation setup: {0}")]
    Config(String),
}

/// The truth model being simulated.
pub trait Plant {
    /// Names of the logged truth signals (the length of [`state`](Self::state)).
    fn state_names(&self) -> Vec<String>;
    /// The truth state (or whatever the plant exposes to sensors and the log).
    fn state(&self) -> &[f64];
    /// Number of inputs.
    fn nu(&self) -> usize;
    /// Advance from `t0` to `t1` (s) with the input `u` held.
    ///
    /// # Errors
    /// Any failure of the underlying model; the harness stops.
    fn advance(&mut self, t0: f64, t1: f64, u: &[f64]) -> Result<(), SimError>;
}

/// A sampled sensor.
pub trait Sensor {
    /// Name (used for the log columns and the sensor's random stream).
    fn name(&self) -> &str;
    /// Number of outputs.
    fn ny(&self) -> usize;
    /// Sample time (s).
    fn sample_time(&self) -> f64;
    /// Measure at `t` from the plant's exposed state into `y`, drawing noise from `rng`.
    fn measure(&mut self, t: f64, plant: &[f64], rng: &mut Rng, y: &mut [f64]);
}

/// What happened to a measurement offered to an estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdateOutcome {
    /// Used.
    Accepted,
    /// Refused (non-finite, gated…); the estimator's state is unchanged.
    Rejected,
}

/// A state estimator fed by the sensors.
pub trait Estimator {
    /// Names of the estimated signals.
    fn names(&self) -> Vec<String>;
    /// The current estimate.
    fn estimate(&self) -> &[f64];
    /// Standard deviations of the estimate, if the estimator has a covariance.
    fn std_dev(&self) -> Option<&[f64]> {
        None
    }
    /// Propagate to `t` (s) under the applied input `u`.
    ///
    /// # Errors
    /// A failure the estimator cannot recover from.
    fn predict(&mut self, t: f64, u: &[f64]) -> Result<(), SimError>;
    /// Absorb measurement `y` of sensor number `sensor` taken at `t`.
    ///
    /// # Errors
    /// A failure the estimator cannot recover from (a bad measurement is `Ok(Rejected)`).
    fn update(&mut self, t: f64, sensor: usize, y: &[f64]) -> Result<UpdateOutcome, SimError>;
}

/// A sampled control law.
pub trait Controller {
    /// Number of outputs.
    fn nu(&self) -> usize;
    /// Sample time (s).
    fn sample_time(&self) -> f64;
    /// Compute the control from the estimate at `t`.
    ///
    /// # Errors
    /// A failed computation (e.g. a solver that did not converge); the harness keeps the last
    /// good control and counts it.
    fn compute(&mut self, t: f64, estimate: &[f64], u: &mut [f64]) -> Result<(), String>;
}

/// The estimator that trusts its sensors: the estimate is the latest measurement of each signal
/// (sample-and-hold), mapped by `layout[sensor] = first estimate index` of that sensor's outputs.
pub struct HoldEstimator {
    names: Vec<String>,
    x: Vec<f64>,
    layout: Vec<usize>,
}

impl HoldEstimator {
    /// Signals `names`, initial values `x0`; sensor `i` writes its outputs starting at `layout[i]`.
    pub fn new(names: Vec<String>, x0: Vec<f64>, layout: Vec<usize>) -> Self {
        Self { names, x: x0, layout }
    }
}

impl Estimator for HoldEstimator {
    fn names(&self) -> Vec<String> {
        self.names.clone()
    }
    fn estimate(&self) -> &[f64] {
        &self.x
    }
    fn predict(&mut self, _t: f64, _u: &[f64]) -> Result<(), SimError> {
        Ok(())
    }
    fn update(&mut self, _t: f64, sensor: usize, y: &[f64]) -> Result<UpdateOutcome, SimError> {
        if !y.iter().all(|v| v.is_finite()) {
            return Ok(UpdateOutcome::Rejected);
        }
        let s = self.layout[sensor];
        self.x[s..s + y.len()].copy_from_slice(y);
        Ok(UpdateOutcome::Accepted)
    }
}

/// How long the controller's computation takes in simulated time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ComputeDelay {
    /// The control is applied at the instant it is computed.
    None,
    /// A fixed delay (s).
    Fixed(f64),
    /// The measured wall-clock time of the `compute` call, times a factor (to emulate a slower
    /// flight computer). Not reproducible bit for bit, by nature.
    Measured {
        /// Multiplier on the measured time.
        factor: f64,
    },
}

/// Actuator limits and rate limits.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Actuator {
    /// Lower bound per channel (`-inf` if none).
    pub lower: Vec<f64>,
    /// Upper bound per channel (`+inf` if none).
    pub upper: Vec<f64>,
}

/// Faults injected by the harness.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    /// Sensor `sensor` returns nothing in [from, to) s.
    SensorDropout {
        /// Sensor index.
        sensor: usize,
        /// Start (s).
        from: f64,
        /// End (s).
        to: f64,
    },
    /// Sensor `sensor` returns NaN in [from, to) s.
    SensorNonFinite {
        /// Sensor index.
        sensor: usize,
        /// Start (s).
        from: f64,
        /// End (s).
        to: f64,
    },
    /// Actuator channel stuck at the value it had at `from` s, until `to`.
    ActuatorStuck {
        /// Channel.
        channel: usize,
        /// Start (s).
        from: f64,
        /// End (s).
        to: f64,
    },
    /// Actuator channel saturated at `value` in [from, to) s.
    ActuatorSaturated {
        /// Channel.
        channel: usize,
        /// Forced value.
        value: f64,
        /// Start (s).
        from: f64,
        /// End (s).
        to: f64,
    },
}

/// Settings of one closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSettings {
    /// Final time (s).
    pub t_end: f64,
    /// Logging period (s).
    pub log_period: f64,
    /// Controller compute-delay model (default none).
    pub delay: ComputeDelay,
    /// Seed of the scenario; each sensor draws from `stream(seed, sensor.name())`.
    pub seed: u64,
    /// Initial control, applied until the first computed control arrives.
    pub u0: Vec<f64>,
    /// Actuator limits.
    pub actuator: Actuator,
    /// Injected faults.
    pub faults: Vec<Fault>,
}

/// Everything a run produced.
#[derive(Clone, Debug, PartialEq)]
pub struct SimResult {
    /// Time series: `t`, truth, estimate, (std devs), commanded and applied controls.
    pub log: TimeSeries,
    /// Per-sensor measurement logs: `t` and the outputs.
    pub measurements: Vec<TimeSeries>,
    /// Counters: `controller_fallbacks`, `measurements_rejected`, `measurements_dropped`, ….
    pub counts: BTreeMap<String, u64>,
    /// Wall-clock time of each controller call (s), for real-time studies.
    pub compute_times_s: Vec<f64>,
}

/// Block times within this relative distance of the current event are due now: `k·T` computed
/// for different periods lands a few ulps apart, and a separate event per ulp would split the
/// plant's integration for nothing.
fn due(tk: f64, t: f64) -> bool {
    tk <= t + 1e-12 * t.abs().max(1.0)
}

fn active(t: f64, from: f64, to: f64) -> bool {
    t >= from && t < to
}

/// Run the closed loop from t = 0 to `settings.t_end`.
///
/// # Errors
/// Inconsistent dimensions or sample times, or a plant/estimator failure.
pub fn simulate(
    plant: &mut dyn Plant,
    sensors: &mut [Box<dyn Sensor + '_>],
    estimator: &mut dyn Estimator,
    controller: &mut dyn Controller,
    settings: &SimSettings,
) -> Result<SimResult, SimError> {
    let nu = plant.nu();
    if controller.nu() != nu || settings.u0.len() != nu {
        return Err(SimError::Config(format!(
            "plant has {nu} inputs, controller {} and u0 {}",
            controller.nu(),
            settings.u0.len()
        )));
    }
    let bad_time = |x: f64| !(x.is_finite() && x > 0.0);
    if bad_time(settings.t_end) || bad_time(settings.log_period) || bad_time(controller.sample_time()) {
        return Err(SimError::Config("t_end, log_period and the controller sample time must be > 0".into()));
    }
    if let Some(s) = sensors.iter().find(|s| bad_time(s.sample_time())) {
        return Err(SimError::Config(format!("sensor `{}` has a non-positive sample time", s.name())));
    }
    let lo = |i: usize| settings.actuator.lower.get(i).copied().unwrap_or(f64::NEG_INFINITY);
    let hi = |i: usize| settings.actuator.upper.get(i).copied().unwrap_or(f64::INFINITY);

    // Log layout.
    let mut names = vec!["t".to_string()];
    names.extend(plant.state_names());
    names.extend(estimator.names().into_iter().map(|n| format!("est_{n}")));
    let has_sd = estimator.std_dev().is_some();
    if has_sd {
        names.extend(estimator.names().into_iter().map(|n| format!("sd_{n}")));
    }
    names.extend((0..nu).map(|i| format!("u_cmd_{i}")));
    names.extend((0..nu).map(|i| format!("u_{i}")));
    let mut log = TimeSeries::new(names);
    let n_log = (settings.t_end / settings.log_period).floor() as u64 + 1;
    log.reserve(n_log as usize);
    let mut meas_logs: Vec<TimeSeries> = sensors
        .iter()
        .map(|s| {
            let mut cols = vec!["t".to_string()];
            cols.extend((0..s.ny()).map(|i| format!("{}_{i}", s.name())));
            TimeSeries::new(cols)
        })
        .collect();
    let mut rngs: Vec<Rng> = sensors.iter().map(|s| stream(settings.seed, s.name())).collect();
    let mut ybuf: Vec<Vec<f64>> = sensors.iter().map(|s| vec![0.0; s.ny()]).collect();
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for k in ["controller_fallbacks", "measurements_rejected", "measurements_dropped", "controller_calls"] {
        counts.insert(k.into(), 0);
    }
    let mut compute_times = Vec::new();

    let mut u_cmd = settings.u0.clone(); // last good commanded control
    let mut u_applied: Vec<f64> = (0..nu).map(|i| settings.u0[i].clamp(lo(i), hi(i))).collect();
    let mut u_new = vec![0.0; nu];
    // Controls computed but not yet applied (compute delay), in order; buffers are recycled.
    let mut pending: VecDeque<(f64, Vec<f64>)> = VecDeque::new();
    let mut spare: Vec<Vec<f64>> = Vec::new();
    let mut stuck: Vec<Option<f64>> = vec![None; nu];
    let mut row = Vec::with_capacity(log.names().len());

    let ts_c = controller.sample_time();
    let mut k_sensor: Vec<u64> = vec![0; sensors.len()];
    let mut k_ctrl: u64 = 0;
    let mut k_log: u64 = 0;
    let mut t = 0.0;

    // Applied input after actuator limits and faults.
    let actuate = |cmd: &[f64], t: f64, stuck: &mut Vec<Option<f64>>, prev: &[f64], out: &mut Vec<f64>| {
        out.clear();
        for i in 0..cmd.len() {
            let mut v = cmd[i].clamp(lo(i), hi(i));
            let mut is_stuck = false;
            for f in &settings.faults {
                match *f {
                    Fault::ActuatorStuck { channel, from, to } if channel == i && active(t, from, to) => {
                        v = *stuck[i].get_or_insert(prev[i]);
                        is_stuck = true;
                    }
                    Fault::ActuatorSaturated { channel, value, from, to }
                        if channel == i && active(t, from, to) =>
                    {
                        v = value;
                    }
                    _ => {}
                }
            }
            if !is_stuck {
                stuck[i] = None;
            }
            out.push(v);
        }
    };
    let mut scratch = Vec::with_capacity(nu);

    loop {
        // Next event time.
        let mut t_next = settings.t_end;
        for (i, s) in sensors.iter().enumerate() {
            t_next = t_next.min(k_sensor[i] as f64 * s.sample_time());
        }
        t_next = t_next.min(k_ctrl as f64 * ts_c).min(k_log as f64 * settings.log_period);
        if let Some((ta, _)) = pending.front() {
            t_next = t_next.min(*ta);
        }
        if t_next > t {
            plant.advance(t, t_next, &u_applied)?;
            t = t_next;
        }
        // Pending controls whose computation has finished by now.
        while pending.front().is_some_and(|(ta, _)| due(*ta, t)) {
            let (_, u) = pending.pop_front().expect("checked");
            u_cmd.copy_from_slice(&u);
            spare.push(u);
        }
        actuate(&u_cmd, t, &mut stuck, &u_applied, &mut scratch);
        u_applied.copy_from_slice(&scratch);
        // Sensors.
        for (i, s) in sensors.iter_mut().enumerate() {
            if due(k_sensor[i] as f64 * s.sample_time(), t) {
                k_sensor[i] += 1;
                s.measure(t, plant.state(), &mut rngs[i], &mut ybuf[i]);
                let mut dropped = false;
                for f in &settings.faults {
                    match *f {
                        Fault::SensorDropout { sensor, from, to } if sensor == i && active(t, from, to) => {
                            dropped = true
                        }
                        Fault::SensorNonFinite { sensor, from, to } if sensor == i && active(t, from, to) => {
                            ybuf[i].iter_mut().for_each(|v| *v = f64::NAN)
                        }
                        _ => {}
                    }
                }
                if dropped {
                    *counts.get_mut("measurements_dropped").expect("key") += 1;
                    continue;
                }
                row.clear();
                row.push(t);
                row.extend_from_slice(&ybuf[i]);
                meas_logs[i].push(&row);
                estimator.predict(t, &u_applied)?;
                if estimator.update(t, i, &ybuf[i])? == UpdateOutcome::Rejected {
                    *counts.get_mut("measurements_rejected").expect("key") += 1;
                }
            }
        }
        // Controller.
        if due(k_ctrl as f64 * ts_c, t) {
            k_ctrl += 1;
            estimator.predict(t, &u_applied)?;
            let wall = Instant::now();
            let res = controller.compute(t, estimator.estimate(), &mut u_new);
            let elapsed = wall.elapsed().as_secs_f64();
            compute_times.push(elapsed);
            *counts.get_mut("controller_calls").expect("key") += 1;
            let ok = res.is_ok() && u_new.iter().all(|v| v.is_finite());
            if ok {
                let delay = match settings.delay {
                    ComputeDelay::None => 0.0,
                    ComputeDelay::Fixed(d) => d,
                    ComputeDelay::Measured { factor } => elapsed * factor,
                };
                if delay <= 0.0 {
                    u_cmd.copy_from_slice(&u_new);
                    actuate(&u_cmd, t, &mut stuck, &u_applied, &mut scratch);
                    u_applied.copy_from_slice(&scratch);
                } else {
                    let mut buf = spare.pop().unwrap_or_else(|| vec![0.0; nu]);
                    buf.copy_from_slice(&u_new);
                    pending.push_back((t + delay, buf));
                }
            } else {
                *counts.get_mut("controller_fallbacks").expect("key") += 1;
            }
        }
        // Log.
        if due(k_log as f64 * settings.log_period, t) {
            k_log += 1;
            row.clear();
            row.push(t);
            row.extend_from_slice(plant.state());
            row.extend_from_slice(estimator.estimate());
            if has_sd {
                row.extend_from_slice(estimator.std_dev().expect("has covariance"));
            }
            row.extend_from_slice(&u_cmd);
            row.extend_from_slice(&u_applied);
            log.push(&row);
        }
        if t >= settings.t_end {
            break;
        }
    }
    Ok(SimResult { log, measurements: meas_logs, counts, compute_times_s: compute_times })
}
