//! A nonlinear model predictive control (NMPC) driver around the LGL pseudospectral OCP
//! solver ([`crate::ocp::LglSolver`]), vehicle-agnostic: the real-time strategy of the seed's
//! sections 5.2–5.3 (spec §6).
//!
//! # The loop
//!
//! At each sample time t_i = t₀ + iΔ the driver receives the state estimate x̂(t_i) and
//! [`update`](Nmpc::update)s its plan; between updates [`control`](Nmpc::control)(t) reads the
//! plan in force like a time-indexed lookup table ([`Interpolation`]). An update
//!
//! 1. chooses the new plan's start: t_i from x̂(t_i) ([`UpdateStrategy::LatestInformation`],
//!    seed Fig. 3), or t_{i+1} from the prediction x̂(t_{i+1}) = x̂(t_i) + ∫ f(x, u_applied) dt
//!    (RK4) with the first control fixed to u_applied(t_{i+1}) ([`UpdateStrategy::Prediction`],
//!    seed Fig. 4, eqs 65–66: the control stays continuous);
//! 2. chooses the horizon: [start, t_f] (fixed final time) until t_crit; after it, by
//!    [`HorizonPolicy`], still [start, t_f] with soft terminal conditions (the default: the
//!    mission's final time is kept, the horizon shrinks, and updates stop once it is shorter
//!    than [`NmpcSettings::min_horizon`]) or the receding [start, start + T] with
//!    T = t_f − t_crit;
//! 3. re-solves warm ([`LglSolver::solve_warm_held`]) from the last accepted solution (the
//!    stored reference solution the first time): to convergence, or one SQP iteration
//!    ([`IterationMode::RealTimeIteration`]) whose preparation ran after the previous update
//!    and whose feedback phase takes in the new initial state;
//! 4. accepts the solution as the next plan, in force from t_i + Δt_i (latest information;
//!    Δt_i the compute delay, [`ComputeDelay`]) or from t_{i+1} (prediction; a solve longer than
//!    a sample is an overrun and is discarded). A failed solve keeps the plan in force — the
//!    last converged control — and is counted ([`NmpcStats`]).
//!
//! The terminal conditions are hard (the problem's equality terminal conditions) until t_crit
//! or until `n_crit` consecutive solves failed; then they become the soft penalty
//! (x(t_f) − x_f)ᵀ S (x(t_f) − x_f) of seed eq 67 ([`TerminalPenalty`]), for good.
//!
//! Times are compared with a tolerance of 10⁻⁶ sample times: a plan dated t_i + Δ takes over
//! at an update at t_{i+1} even when the caller's t_{i+1} is computed another way and lands an
//! ulp before it (an exact comparison left such a plan pending, so the plan before it stayed
//! in force for a whole sample and was then replaced unapplied — a stale plan).
//!
//! The two terminal variants (and, with prediction, the fixed first control) are different
//! NLP structures: the driver builds both solvers once, in [`Nmpc::new`], and switches.
//! Problems without static parameters (`NP = 0`) and with a fixed final time.

mod plan;
mod settings;
mod terminal;

pub use plan::Plan;
pub use settings::{ComputeDelay, HorizonPolicy, Interpolation, IterationMode, NmpcSettings, UpdateStrategy};
pub use terminal::TerminalPenalty;

use crate::ocp::{
    LglSettings, LglSolution, LglSolver, Ocp, OcpCost, OcpError, ParametricDynamics, PathConstraints,
    SqpSettings, Status,
};
use nalgebra::SVector;
use std::time::Instant;

/// Errors of the NMPC driver: bad settings or inputs, or an OCP error that is not a failed
/// solve (a failed solve is counted, not an error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NmpcError {
    /// A settings field is out of range.
    #[error("invalid NMPC setting `{field}`: {reason}")]
    InvalidSettings {
        /// The field name.
        field: &'static str,
        /// What is wrong and what is accepted.
        reason: String,
    },
    /// A non-finite state estimate or time.
    #[error("non-finite {what}")]
    NonFinite {
        /// What was passed.
        what: &'static str,
    },
    /// Update times must not decrease.
    #[error("update at t = {t} after an update at t = {last}: times must not decrease")]
    TimeReversed {
        /// The time passed.
        t: f64,
        /// The previous update's time.
        last: f64,
    },
    /// The optimal-control layer refused the problem or a setting.
    #[error(transparent)]
    Ocp(#[from] OcpError),
}

/// Why the terminal conditions became soft.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SoftReason {
    /// The plan start reached t_crit.
    CriticalTime,
    /// `n_crit` consecutive solves failed.
    ConsecutiveFailures,
}

/// Counters of a run of the driver.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct NmpcStats {
    /// Updates (calls of [`Nmpc::update`] that ran a solve).
    pub updates: usize,
    /// Solves that failed: not converged (full convergence), a failed iteration (RTI), or
    /// non-finite values.
    pub failed_solves: usize,
    /// Prediction-mode solves that took longer than a sample time (result discarded).
    pub overruns: usize,
    /// Updates whose result was not used, so the plan in force was kept: failed solves plus
    /// overruns.
    pub fallbacks: usize,
    /// Largest number of consecutive failed solves.
    pub max_consecutive_failures: usize,
    /// The plan start time at which the terminal conditions became soft, if they did.
    pub soft_since: Option<f64>,
    /// Why they did.
    pub soft_reason: Option<SoftReason>,
    /// Total SQP iterations.
    pub sqp_iterations: usize,
}

/// What one update did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateReport {
    /// The update time t_i.
    pub t: f64,
    /// The new plan's start (t_i, or t_{i+1} with prediction).
    pub plan_start: f64,
    /// The horizon end of the solve.
    pub horizon_end: f64,
    /// The solver's status (`None`: no solve, the horizon had run out).
    pub status: Option<Status>,
    /// SQP iterations of the solve.
    pub iterations: usize,
    /// Wall-clock time of the solve (ms).
    pub solve_ms: f64,
    /// The compute delay charged, in model time units.
    pub delay: f64,
    /// Wall-clock time of the preparation of the next real-time iteration, done after this
    /// update's plan was accepted (ms; 0 outside [`IterationMode::RealTimeIteration`]). Not
    /// part of the compute delay: it runs while the plan is applied.
    pub prepare_ms: f64,
    /// This update's real-time iteration was prepared after the previous update (only its
    /// feedback phase ran here, and only that counts in the compute delay).
    pub prepared: bool,
    /// When the new plan takes over (`None`: the result was not used).
    pub activation: Option<f64>,
    /// The solve had soft terminal conditions.
    pub soft: bool,
}

/// The solver type the driver runs.
type Solver<M, C, P, const NX: usize, const NU: usize, const NG: usize> =
    LglSolver<M, TerminalPenalty<C, NX>, P, NX, NU, NG>;

/// The NMPC driver; see the [module documentation](self).
pub struct Nmpc<M, C, P, const NX: usize, const NU: usize, const NG: usize> {
    settings: NmpcSettings<NX>,
    hard: Solver<M, C, P, NX, NU, NG>,
    soft: Solver<M, C, P, NX, NU, NG>,
    model: M,
    /// The fixed final time of the first phase, and the receding horizon's length.
    tf: f64,
    horizon: f64,
    /// The warm start of the next solve: the last accepted solution.
    warm: LglSolution<NX, NU>,
    plan: Plan<NX, NU>,
    pending: Option<(f64, Plan<NX, NU>)>,
    /// A real-time iteration prepared for this plan start, on the soft (true) or hard solver.
    prepared: Option<(f64, bool)>,
    soft_on: bool,
    consecutive: usize,
    last_t: f64,
    stats: NmpcStats,
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> std::fmt::Debug
    for Nmpc<M, C, P, NX, NU, NG>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Nmpc").field("settings", &self.settings).field("stats", &self.stats).finish()
    }
}

impl<M, C, P, const NX: usize, const NU: usize, const NG: usize> Nmpc<M, C, P, NX, NU, NG>
where
    M: ParametricDynamics<NX, NU, 0> + Clone,
    C: OcpCost<NX, NU, 0> + Clone,
    P: PathConstraints<NX, NU, NG, 0> + Clone,
{
    /// A driver for `ocp` (fixed final time t_f, the horizon of the first phase), transcribed
    /// with `lgl` and solved with `sqp`, starting from the stored `reference` solution (its
    /// plan is in force until the first update's plan takes over).
    ///
    /// # Errors
    /// Invalid settings, a free final time, t_crit ≥ t_f, a reference with non-finite values,
    /// or the OCP layer refusing the problem.
    pub fn new(
        ocp: Ocp<M, C, P, NX, NU, NG>,
        reference: LglSolution<NX, NU>,
        lgl: LglSettings,
        sqp: SqpSettings,
        settings: NmpcSettings<NX>,
    ) -> Result<Self, NmpcError> {
        settings.validate()?;
        if ocp.tf_bounds.is_some() {
            return Err(NmpcError::InvalidSettings {
                field: "ocp",
                reason: "the NMPC driver needs a fixed final time".into(),
            });
        }
        if settings.t_crit.is_finite() && settings.t_crit >= ocp.tf {
            return Err(NmpcError::InvalidSettings {
                field: "t_crit",
                reason: format!("must be below the final time {}, got {}", ocp.tf, settings.t_crit),
            });
        }
        let finite = |v: &[f64]| v.iter().all(|e| e.is_finite());
        if reference.t.is_empty()
            || !finite(&reference.t)
            || !reference.x.iter().all(|v| finite(v.as_slice()))
            || !reference.u.iter().all(|v| finite(v.as_slice()))
        {
            return Err(NmpcError::NonFinite { what: "reference solution" });
        }
        let (tf, model) = (ocp.tf, ocp.model.clone());
        let horizon = if settings.t_crit.is_finite() { tf - settings.t_crit } else { tf - ocp.t0 };
        let soft_ocp = soften(&ocp, &settings);
        let hard_ocp = with_cost(&ocp, TerminalPenalty::none(ocp.cost.clone()), ocp.xf_lo, ocp.xf_hi);
        let mut hard = LglSolver::new(hard_ocp, lgl.clone(), sqp.clone())?;
        let mut soft = LglSolver::new(soft_ocp, lgl, sqp)?;
        if settings.strategy == UpdateStrategy::Prediction {
            // The continuity constraint's structure, set up once (its value changes per update).
            let u0 = reference.u[0];
            hard.set_initial_control(Some(&u0))?;
            soft.set_initial_control(Some(&u0))?;
        }
        let t0 = reference.t[0];
        Ok(Self {
            settings,
            hard,
            soft,
            model,
            tf,
            horizon,
            plan: Plan { solution: reference.clone() },
            warm: reference,
            pending: None,
            prepared: None,
            soft_on: false,
            consecutive: 0,
            last_t: t0,
            stats: NmpcStats::default(),
        })
    }

    /// The settings.
    pub fn settings(&self) -> &NmpcSettings<NX> {
        &self.settings
    }

    /// The counters so far.
    pub fn stats(&self) -> &NmpcStats {
        &self.stats
    }

    /// The terminal conditions are soft now.
    pub fn is_soft(&self) -> bool {
        self.soft_on
    }

    /// The plan in force at time t (a pending plan once its activation time has come).
    pub fn plan_at(&self, t: f64) -> &Plan<NX, NU> {
        match &self.pending {
            Some((at, p)) if self.due(t, *at) => p,
            _ => &self.plan,
        }
    }

    /// The control to apply at time t (model time units): the plan in force, interpolated.
    pub fn control(&self, t: f64) -> SVector<f64, NU> {
        self.plan_at(t).control(t, self.settings.interpolation)
    }

    /// One update at sample time `t` with the state estimate `x`; see the
    /// [module documentation](self). A failed solve is not an error: it is counted and the
    /// plan in force is kept.
    ///
    /// # Errors
    /// A non-finite or decreasing `t`, a non-finite `x`, or an OCP error that is not a failed
    /// solve (e.g. a state outside the problem's state bounds).
    pub fn update(&mut self, t: f64, x: &SVector<f64, NX>) -> Result<UpdateReport, NmpcError> {
        if !t.is_finite() {
            return Err(NmpcError::NonFinite { what: "update time" });
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(NmpcError::NonFinite { what: "state estimate" });
        }
        if t < self.last_t {
            return Err(NmpcError::TimeReversed { t, last: self.last_t });
        }
        self.last_t = t;
        self.promote(t);
        let (start, x0, u0) = match self.settings.strategy {
            UpdateStrategy::LatestInformation => (t, *x, None),
            UpdateStrategy::Prediction => {
                let t1 = t + self.settings.sample_time;
                (t1, self.predict(t, x, t1), Some(self.control(t1)))
            }
        };
        if start >= self.settings.t_crit && !self.soft_on {
            self.go_soft(start, SoftReason::CriticalTime);
        }
        let end = self.horizon_end(start);
        let mut report = UpdateReport {
            t,
            plan_start: start,
            horizon_end: end,
            status: None,
            iterations: 0,
            solve_ms: 0.0,
            delay: 0.0,
            activation: None,
            prepare_ms: 0.0,
            prepared: self.is_prepared(start),
            soft: self.soft_on,
        };
        // The horizon has run out (or is below the shortest solved): hold the plan in force.
        if !self.solvable(start, end) {
            return Ok(report);
        }
        let clock = Instant::now();
        let outcome = match self.settings.mode {
            IterationMode::FullConvergence => self.solve(start, end, &x0, u0.as_ref())?,
            IterationMode::RealTimeIteration => self.solve_rti(start, end, &x0, u0.as_ref())?,
        };
        report.solve_ms = clock.elapsed().as_secs_f64() * 1e3;
        report.delay = match self.settings.compute_delay {
            ComputeDelay::Fixed(d) => d,
            ComputeDelay::Measured { model_time_per_second } => {
                report.solve_ms * 1e-3 * model_time_per_second
            }
        };
        self.stats.updates += 1;
        if let Some(sol) = &outcome {
            report.status = Some(sol.status);
            report.iterations = sol.iterations;
            self.stats.sqp_iterations += sol.iterations;
        }
        self.accept(outcome, &mut report);
        if self.settings.mode == IterationMode::RealTimeIteration && report.activation.is_some() {
            let clock = Instant::now();
            self.prepare_next(start + self.settings.sample_time);
            report.prepare_ms = clock.elapsed().as_secs_f64() * 1e3;
        }
        Ok(report)
    }

    /// Time `t` has reached `at` (within 10⁻⁶ sample times; see the module docs).
    fn due(&self, t: f64, at: f64) -> bool {
        t >= at - 1e-6 * self.settings.sample_time
    }

    /// A real-time iteration was prepared for a plan starting at `start` (within the time
    /// tolerance) on the terminal variant in use.
    fn is_prepared(&self, start: f64) -> bool {
        self.prepared.is_some_and(|(s, soft)| {
            soft == self.soft_on && (s - start).abs() <= 1e-6 * self.settings.sample_time
        })
    }

    /// The horizon [start, end] is long enough to solve (positive and ≥ `min_horizon`).
    fn solvable(&self, start: f64, end: f64) -> bool {
        end - start > (1e-9 * end.abs().max(1.0)).max(self.settings.min_horizon)
    }

    /// Make a pending plan whose time has come the plan in force.
    fn promote(&mut self, t: f64) {
        if self.pending.as_ref().is_some_and(|(at, _)| self.due(t, *at))
            && let Some((_, p)) = self.pending.take()
        {
            self.plan = p;
        }
    }

    /// x(t1) from x(t) under the control being applied (RK4, `prediction_steps` steps).
    fn predict(&self, t: f64, x: &SVector<f64, NX>, t1: f64) -> SVector<f64, NX> {
        let n = self.settings.prediction_steps;
        let h = (t1 - t) / n as f64;
        let p = SVector::<f64, 0>::zeros();
        let f = |s: f64, x: &SVector<f64, NX>| self.model.f_p(s, x, &self.control(s), &p);
        let mut x = *x;
        for k in 0..n {
            let s = t + k as f64 * h;
            let k1 = f(s, &x);
            let k2 = f(s + 0.5 * h, &(x + k1 * (0.5 * h)));
            let k3 = f(s + 0.5 * h, &(x + k2 * (0.5 * h)));
            let k4 = f(s + h, &(x + k3 * h));
            x += (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
        }
        x
    }

    /// The warm re-solve on [start, end] from x0 (with the first control fixed to u0);
    /// `None` for a non-finite failure inside the solve.
    fn solve(
        &mut self,
        start: f64,
        end: f64,
        x0: &SVector<f64, NX>,
        u0: Option<&SVector<f64, NU>>,
    ) -> Result<Option<LglSolution<NX, NU>>, NmpcError> {
        let s = if self.soft_on { &mut self.soft } else { &mut self.hard };
        s.set_horizon(start, end)?;
        s.set_initial_state(x0)?;
        if u0.is_some() {
            s.set_initial_control(u0)?;
        }
        match s.solve_warm_held(&self.warm) {
            Ok(sol) => Ok(Some(sol)),
            // A wild iterate is a failed solve, not an error of the caller's.
            Err(OcpError::NonFinite { .. }) => Ok(None),
            Err(e) => Err(e.into()),
        }
    }

    /// The horizon end for a plan starting at `start`: t_f until t_crit, then t_f or start + T
    /// ([`HorizonPolicy`]).
    fn horizon_end(&self, start: f64) -> f64 {
        match self.settings.horizon {
            HorizonPolicy::Receding if start >= self.settings.t_crit => start + self.horizon,
            _ => self.tf,
        }
    }

    /// One real-time iteration on [start, end] from x0 (first control u0): the feedback phase
    /// of the iteration prepared after the last update when it was prepared for this start
    /// and terminal variant, else preparation and feedback now. `None`: the iteration failed.
    fn solve_rti(
        &mut self,
        start: f64,
        end: f64,
        x0: &SVector<f64, NX>,
        u0: Option<&SVector<f64, NU>>,
    ) -> Result<Option<LglSolution<NX, NU>>, NmpcError> {
        let ready = self.is_prepared(start);
        self.prepared = None;
        let s = if self.soft_on { &mut self.soft } else { &mut self.hard };
        if !ready {
            s.set_horizon(start, end)?;
            s.set_initial_state(x0)?;
            if u0.is_some() {
                s.set_initial_control(u0)?;
            }
            match s.rti_prepare(&self.warm) {
                Ok(true) => {}
                Ok(false) | Err(OcpError::NonFinite { .. }) => return Ok(None),
                Err(e) => return Err(e.into()),
            }
        } else if u0.is_some() {
            // The first control enters at feedback like the state: a fixed component of w.
            s.set_initial_control(u0)?;
        }
        match s.rti_feedback(x0) {
            Ok(sol) => Ok(Some(sol)),
            Err(OcpError::NonFinite { .. }) => Ok(None),
            Err(e) => Err(e.into()),
        }
    }

    /// Prepare the next real-time iteration for a plan starting at `start`, from the plan just
    /// accepted: its state (and control) there as the expected initial values. A preparation
    /// that fails leaves none (the next update prepares again).
    fn prepare_next(&mut self, start: f64) {
        let soft = self.soft_on || start >= self.settings.t_crit;
        let end = self.horizon_end(start);
        if !self.solvable(start, end) {
            return;
        }
        let Some((_, plan)) = &self.pending else { return };
        let x0 = plan.state(start);
        let u0 = (self.settings.strategy == UpdateStrategy::Prediction)
            .then(|| plan.control(start, self.settings.interpolation));
        let s = if soft { &mut self.soft } else { &mut self.hard };
        let ok = s.set_horizon(start, end).is_ok()
            && s.set_initial_state(&x0).is_ok()
            && (u0.is_none() || s.set_initial_control(u0.as_ref()).is_ok())
            && matches!(s.rti_prepare(&self.warm), Ok(true));
        self.prepared = ok.then_some((start, soft));
    }

    /// Use a solve's result as the next plan, or count the failure and keep the plan in force.
    fn accept(&mut self, outcome: Option<LglSolution<NX, NU>>, report: &mut UpdateReport) {
        let usable = |s: &LglSolution<NX, NU>| match self.settings.mode {
            IterationMode::FullConvergence => s.status == Status::Converged,
            IterationMode::RealTimeIteration => s.status == Status::MaxIterations,
        };
        let Some(sol) = outcome.filter(|s| usable(s) && s.u.iter().all(|u| u.iter().all(|v| v.is_finite())))
        else {
            self.stats.failed_solves += 1;
            self.stats.fallbacks += 1;
            self.consecutive += 1;
            self.stats.max_consecutive_failures = self.stats.max_consecutive_failures.max(self.consecutive);
            if self.consecutive >= self.settings.n_crit && !self.soft_on {
                self.go_soft(report.plan_start, SoftReason::ConsecutiveFailures);
            }
            return;
        };
        self.consecutive = 0;
        let activation = match self.settings.strategy {
            UpdateStrategy::LatestInformation => report.t + report.delay,
            UpdateStrategy::Prediction => {
                if report.delay > self.settings.sample_time {
                    // Not ready when it was due: the control at t_{i+1} is already the old plan's.
                    self.stats.overruns += 1;
                    self.stats.fallbacks += 1;
                    self.warm = sol;
                    return;
                }
                report.plan_start
            }
        };
        report.activation = Some(activation);
        self.warm = sol.clone();
        self.pending = Some((activation, Plan { solution: sol }));
    }

    fn go_soft(&mut self, at: f64, why: SoftReason) {
        self.soft_on = true;
        self.stats.soft_since = Some(at);
        self.stats.soft_reason = Some(why);
    }
}

/// The soft-terminal variant of `ocp`: equality terminal conditions become the penalty with
/// weight S restricted to them (others keep their bounds).
fn soften<M: Clone, C: Clone, P: Clone, const NX: usize, const NU: usize, const NG: usize>(
    ocp: &Ocp<M, C, P, NX, NU, NG>,
    settings: &NmpcSettings<NX>,
) -> Ocp<M, TerminalPenalty<C, NX>, P, NX, NU, NG> {
    let eq = |i: usize| ocp.xf_lo[i] == ocp.xf_hi[i];
    let mut weight = settings.terminal_weight;
    let mut target = SVector::<f64, NX>::zeros();
    let (mut lo, mut hi) = (ocp.xf_lo, ocp.xf_hi);
    for i in 0..NX {
        if eq(i) {
            target[i] = ocp.xf_lo[i];
            lo[i] = f64::NEG_INFINITY;
            hi[i] = f64::INFINITY;
        } else {
            for j in 0..NX {
                weight[(i, j)] = 0.0;
                weight[(j, i)] = 0.0;
            }
        }
    }
    with_cost(ocp, TerminalPenalty { inner: ocp.cost.clone(), target, weight }, lo, hi)
}

/// `ocp` with another cost and terminal bounds.
fn with_cost<M: Clone, C, C2, P: Clone, const NX: usize, const NU: usize, const NG: usize>(
    ocp: &Ocp<M, C, P, NX, NU, NG>,
    cost: C2,
    xf_lo: SVector<f64, NX>,
    xf_hi: SVector<f64, NX>,
) -> Ocp<M, C2, P, NX, NU, NG> {
    Ocp {
        model: ocp.model.clone(),
        cost,
        path: ocp.path.clone(),
        t0: ocp.t0,
        tf: ocp.tf,
        tf_bounds: ocp.tf_bounds,
        x0_lo: ocp.x0_lo,
        x0_hi: ocp.x0_hi,
        xf_lo,
        xf_hi,
        x_lo: ocp.x_lo,
        x_hi: ocp.x_hi,
        u_lo: ocp.u_lo,
        u_hi: ocp.u_hi,
        g_lo: ocp.g_lo,
        g_hi: ocp.g_hi,
        p_lo: ocp.p_lo,
        p_hi: ocp.p_hi,
        p_guess: ocp.p_guess,
    }
}
